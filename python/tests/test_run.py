"""``track.run``: a config run in-process gives the command line's tracks,
poses and summary."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import track
from conftest import ROOT, cli, cli_json

CMC1 = ROOT / "configs" / "cmc1.toml"

#: Summary keys that measure time, not the run.
TIMING = {"tracker_seconds", "fps_tracker", "total_seconds"}


def csv_rows(path):
    """A tracks or poses CSV as (header, float array)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2)
    return header, data


def assert_tracks_equal(table, path, tol=1e-4):
    """The table has the rows of the CSV at `path`, to `tol` metres."""
    header, data = csv_rows(path)
    assert list(table.columns) == header
    assert len(table) == len(data)
    np.testing.assert_array_equal(table["frame"], data[:, 0])
    np.testing.assert_array_equal(table["id"], data[:, 1])
    np.testing.assert_allclose(table.array(header[2:]), data[:, 2:], rtol=0, atol=tol)


def test_cmc1_equals_the_golden_tracks():
    # The golden file is the online output (docs/batch.md).
    res = track.run(CMC1, set={"output.batch": False}, outputs=False)
    assert res.tracks.columns == track.TRACK_COLUMNS
    assert res.tracks["frame"].dtype == np.int64
    assert res.tracks["x"].dtype == np.float64
    assert res.poses is None
    assert len(res.tracks) == res.summary["rows_output"] > 500
    assert_tracks_equal(res.tracks, ROOT / "data" / "golden" / "cmc1_tracks.csv")


def test_cmc1_equals_the_command_lines_tracks_and_summary(track_bin, tmp_path):
    csv = tmp_path / "cmc1.csv"
    expected = cli_json(track_bin, "run", "--config", CMC1, "--tracks", csv, "-q")
    res = track.run(str(CMC1), set={"output.tracks": str(tmp_path / "py.csv")})
    assert_tracks_equal(res.tracks, csv)
    # The file written is the command line's, byte for byte.
    assert (tmp_path / "py.csv").read_text() == csv.read_text()
    got = dict(res.summary)
    assert set(got) == set(expected)
    for key in TIMING | {"tracks_file"}:
        got.pop(key), expected.pop(key)
    # The batch pass reports its own time.
    for summary in (got, expected):
        summary["batch"].pop("seconds")
    assert got == expected


def test_optional_columns_follow_the_config(track_bin, tmp_path):
    csv = tmp_path / "v.csv"
    on = ["output.velocity=true", "output.covariance=true"]
    cli(track_bin, "run", "--config", CMC1, "--tracks", csv, "-q",
        *[a for o in on for a in ("--set", o)])
    res = track.run(CMC1, set=on, outputs=False)
    assert res.tracks.columns[8:] == ("vx", "vy", "vz", "std_x", "std_y", "std_z")
    assert_tracks_equal(res.tracks, csv)


def test_outputs_false_writes_nothing(tmp_path):
    out = tmp_path / "t.csv"
    res = track.run(CMC1, set=[f"output.tracks={str(out)!r}"], outputs=False)
    assert not out.exists()
    assert res.summary["tracks_file"] is None
    assert len(res.tracks) > 0


def test_simulated_keypoints_give_poses_like_the_command_line(simulated, track_bin, tmp_path):
    config = simulated / "config.toml"
    cli(track_bin, "run", "--config", config, "--tracks", tmp_path / "t.csv",
        "--poses", tmp_path / "p.csv", "-q")
    res = track.run(config, outputs=False)
    assert_tracks_equal(res.tracks, tmp_path / "t.csv")
    header, data = csv_rows(tmp_path / "p.csv")
    assert res.poses.columns == tuple(header) == track.POSE_COLUMNS
    assert len(res.poses) == 25 * len(res.tracks) == len(data)
    p = res.poses
    np.testing.assert_array_equal(p.array(["frame", "id", "joint"]), data[:, :3])
    np.testing.assert_array_equal(p["observed"], data[:, 6] == 1)
    # A joint without a position is an empty field, read as NaN, in both.
    np.testing.assert_array_equal(np.isnan(p["x"]), np.isnan(data[:, 3]))
    np.testing.assert_allclose(p.array(["x", "y", "z"]), data[:, 3:6], atol=1e-4)


def test_a_simulated_config_carries_its_scores():
    res = track.run(ROOT / "configs" / "demo.toml", set={"simulation": {"frames": 50}})
    assert res.summary["frames"] == 50
    assert res.summary["scores"]["MOTA"] > 50
    assert res.summary["ok"] is True


def test_errors_are_the_command_lines(track_bin, tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        track.run(tmp_path / "missing.toml")
    assert "missing.toml" in str(e.value)
    with pytest.raises(ValueError) as e:
        track.run(CMC1, set={"tracker.tau_g": -1})
    done = cli(track_bin, "run", "--config", CMC1, "--set", "tracker.tau_g=-1", "-q")
    assert done.returncode == 2
    assert done.stderr.strip() == f"error: {e.value}"
    with pytest.raises(ValueError, match="set: give a dict"):
        track.run(CMC1, set=3)


def test_the_gil_is_released_while_a_run_tracks():
    """While a long run is in the library, this thread keeps running Python
    code: had the run held the GIL, no tick could fall inside it."""
    span = {}

    def work():
        span["start"] = time.perf_counter()
        track.run(ROOT / "configs" / "demo.toml", set={"simulation.frames": 1500},
                  outputs=False)
        span["end"] = time.perf_counter()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while worker.is_alive():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = span["start"], span["end"]
    middle = [t for t in ticks if start + 0.25 * (end - start) < t < end - 0.25 * (end - start)]
    assert end - start > 0.02, "the run was too short to tell"
    assert len(middle) > 10, (len(ticks), end - start)
