"""``track.Tracker``: stepped frame by frame from numpy arrays, it gives the
tracks of a run on the same detections."""

from __future__ import annotations

import time

import numpy as np
import pytest

import track
from conftest import ROOT
from frames import det_txt_frames, jsonl_frames

CMC1 = ROOT / "configs" / "cmc1.toml"
CMC1_DATA = ROOT / "data" / "cmc" / "CMC1"


def cmc1_frames(names):
    return det_txt_frames(
        [CMC1_DATA / "det_fairmot" / f"{n}.txt" for n in names], names
    )


def step_all(tracker, frames):
    """Steps every frame; returns the rows ``frame, id, x, ..., half_z`` and
    the poses of each step."""
    rows, poses = [], []
    for n, boxes, keypoints in frames:
        out = tracker.step(n, boxes, keypoints or None)
        assert out.shape == (len(out), 7) and out.dtype == np.float64
        # The command line's row order: by id within a frame.
        assert np.all(np.diff(out[:, 0]) > 0)
        rows.append(np.column_stack([np.full(len(out), n), out]))
        poses.append(tracker.poses)
    return np.concatenate(rows), poses


def test_stepping_cmc1_from_det_files_gives_the_runs_tracks():
    tracker = track.Tracker.from_config(CMC1)
    assert tracker.camera_names == ["Cam_1", "Cam_2", "Cam_3", "Cam_4"]
    assert tracker.keypoint_count == 0
    assert tracker.tracker_seconds == 0
    frames = cmc1_frames(tracker.camera_names)
    t0 = time.perf_counter()
    rows, poses = step_all(tracker, frames)
    loop_seconds = time.perf_counter() - t0
    # The stepped tracker is online: the run without its batch pass (whose
    # boxes have square footprints by default).
    res = track.run(CMC1, set={"output.batch": False}, outputs=False)
    expected = res.tracks.array()
    assert rows.shape == expected.shape
    np.testing.assert_array_equal(rows[:, :2], expected[:, :2])
    # The same numbers from the same library code: no tolerance needed
    # beyond the last bit.
    np.testing.assert_allclose(rows[:, 2:], expected[:, 2:], rtol=0, atol=1e-12)
    assert all(p.shape == (len(p), 0, 4) for p in poses)
    assert tracker.stats["frames"] == res.summary["stats"]["frames"]
    assert [c["name"] for c in tracker.health] == tracker.camera_names
    # Timed as the run times it; the step alone, inside the loop's time.
    assert 0 < tracker.tracker_seconds < loop_seconds


def test_a_tracker_from_cameras_and_params_is_the_configs():
    params = {
        "tracker": {"fps": 4.0},
        "detections.min_score": 0.5,
        "area": {"x": [2.03, 6.3], "y": np.array([0.0, 3.41])},
    }
    tracker = track.Tracker(CMC1_DATA / "cameras.json", params)
    assert tracker.camera_names == ["Cam_1", "Cam_2", "Cam_3", "Cam_4"]
    frames = cmc1_frames(tracker.camera_names)
    rows, _ = step_all(tracker, frames)
    same, _ = step_all(track.Tracker.from_config(CMC1), frames)
    np.testing.assert_array_equal(rows, same)
    # Without the area and the score threshold the tracks differ.
    other, _ = step_all(track.Tracker(str(CMC1_DATA / "cameras.json")), frames)
    assert other.shape != rows.shape or not np.array_equal(other, rows)


def test_stepping_keypoints_gives_the_runs_tracks_and_poses(simulated):
    config = simulated / "config.toml"
    tracker = track.Tracker.from_config(config)
    assert tracker.keypoint_count == 25
    rows, poses = step_all(tracker, jsonl_frames(simulated / "detections.jsonl"))
    # The stepped tracker is online: the run without its batch pass.
    res = track.run(config, set={"output.batch": False}, outputs=False)
    np.testing.assert_allclose(rows, res.tracks.array(), rtol=0, atol=1e-12)
    stacked = np.concatenate(poses)
    assert stacked.shape == (len(rows), 25, 4)
    p = res.poses
    np.testing.assert_allclose(
        stacked[:, :, :3].reshape(-1, 3), p.array(["x", "y", "z"]), rtol=0, atol=1e-12
    )
    np.testing.assert_array_equal(stacked[:, :, 3].reshape(-1) == 1, p["observed"])
    motion = tracker.motion
    assert motion.shape == (len(poses[-1]), 6)


def test_a_simulated_config_gives_the_simulators_cameras_and_keypoints():
    demo = ROOT / "configs" / "demo.toml"
    tracker = track.Tracker.from_config(demo, set={"simulation.keypoints": "body25"})
    assert tracker.keypoint_count == 25
    assert len(tracker.camera_names) == 4


def test_a_frame_without_cameras_and_with_lists():
    tracker = track.Tracker.from_config(CMC1)
    assert tracker.step(1, {}).shape == (0, 7)
    # Lists are arrays too; (N, 4) boxes score 1, as in the JSON Lines.
    box = [1479.59, 213.92, 280.66, 644.76]
    out = tracker.step(2, {n: [box] for n in tracker.camera_names[:1]})
    assert out.shape[1] == 7
    tracker.step(3, {"Cam_1": np.empty((0, 5)), "Cam_2": [], "Cam_3": None})


def test_bad_input_raises_the_readers_messages():
    tracker = track.Tracker.from_config(CMC1)
    ok = np.array([[100.0, 100.0, 50.0, 150.0, 0.9]])
    with pytest.raises(ValueError, match=r"unknown camera `Cam_9`: the calibration has Cam_1, Cam_2, Cam_3, Cam_4"):
        tracker.step(1, {"Cam_9": ok})
    with pytest.raises(ValueError, match=r"expected an \(N, 5\) array"):
        tracker.step(1, {"Cam_1": np.zeros((2, 3))})
    with pytest.raises(ValueError, match=r"detection 0: `box`: width 0 and height 150 must both be positive"):
        tracker.step(1, {"Cam_1": [[1.0, 2.0, 0.0, 150.0, 0.9]]})
    with pytest.raises(ValueError, match=r"`score` is NaN \(not finite\)"):
        tracker.step(1, {"Cam_1": [[1.0, 2.0, 3.0, 150.0, np.nan]]})
    with pytest.raises(ValueError, match="not an array of numbers"):
        tracker.step(1, {"Cam_1": "boxes"})
    with pytest.raises(ValueError, match="camera `Cam_2` has no boxes"):
        tracker.step(1, {"Cam_1": ok}, {"Cam_2": np.zeros((1, 25, 3))})
    with pytest.raises(ValueError, match=r"\(N, K, 3\) array of x, y, score with N = 1"):
        tracker.step(1, {"Cam_1": ok}, {"Cam_1": np.zeros((2, 25, 3))})
    tracker.step(5, {"Cam_1": ok})
    with pytest.raises(ValueError, match="frame 5 after frame 5: frame numbers must increase"):
        tracker.step(5, {"Cam_1": ok})
    # A refused frame changed nothing: the next one goes through.
    assert tracker.step(6, {"Cam_1": ok}).shape[1] == 7


def test_keypoint_counts_are_checked():
    tracker = track.Tracker(CMC1_DATA / "cameras.json", {"detections.keypoints": "body25"})
    assert tracker.keypoint_count == 25
    ok = np.array([[100.0, 100.0, 50.0, 150.0, 0.9]])
    kp = np.full((1, 25, 3), 0.5)
    tracker.step(1, {"Cam_1": ok}, {"Cam_1": kp})
    with pytest.raises(ValueError, match="`keypoints` has 17 entries, but frame 1 has 25"):
        tracker.step(2, {"Cam_1": ok}, {"Cam_1": np.full((1, 17, 3), 0.5)})
    kp[0, 3, 0] = np.inf
    with pytest.raises(ValueError, match=r"`keypoints`\[3\] is not finite"):
        tracker.step(2, {"Cam_1": ok}, {"Cam_1": kp})


def test_bad_params_name_the_key():
    cams = CMC1_DATA / "cameras.json"
    with pytest.raises(ValueError, match="<Tracker params>: key `tracker.tau_g`"):
        track.Tracker(cams, {"tracker": {"tau_g": -1}})
    with pytest.raises(ValueError, match="tau_cc"):
        track.Tracker(cams, {"tracker.tau_cc": 1})
    with pytest.raises(ValueError, match="key `output`: is for runs on files"):
        track.Tracker(cams, {"output": {"tracks": "t.csv"}})
    with pytest.raises(ValueError, match="key `detections.paths`"):
        track.Tracker(cams, {"detections": {"paths": ["a.txt"]}})
    with pytest.raises(ValueError, match="not a config value"):
        track.Tracker(cams, {"tracker.fps": object()})
    with pytest.raises(FileNotFoundError):
        track.Tracker(ROOT / "no_such_cameras.json")


def strided(a):
    """The same numbers in memory the fast path cannot read as it is: a
    Fortran-ordered copy, or for 1-D a view of every second element."""
    return np.asfortranarray(a) if a.ndim > 1 else np.repeat(a, 2)[::2]


def test_any_layout_or_dtype_of_the_arrays_gives_the_same_tracks(simulated):
    """Arrays are read straight from their memory when they are
    C-contiguous float64 (embeddings: float32); Fortran order, strided
    views, lists and other dtypes are converted by numpy first. Either way
    the tracker sees the same numbers."""
    config = simulated / "config.toml"
    frames = list(jsonl_frames(simulated / "detections.jsonl"))
    rng = np.random.default_rng(1)
    embeddings = [
        {c: rng.standard_normal((len(b), 16)).astype(np.float32) for c, b in boxes.items()}
        for _, boxes, _ in frames
    ]
    fast, other = track.Tracker.from_config(config), track.Tracker.from_config(config)
    for (n, boxes, keypoints), emb in zip(frames, embeddings):
        a = fast.step(n, boxes, keypoints or None, emb)
        b = other.step(
            n,
            {c: strided(x) if k % 2 else x.tolist() for k, (c, x) in enumerate(boxes.items())},
            {c: strided(x) for c, x in keypoints.items()} or None,
            {c: x.astype(np.float64) for c, x in emb.items()},
        )
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(fast.poses, other.poses)
    assert fast.stats == other.stats
    assert fast.stats["appearance_same_samples"] > 0


@pytest.mark.parametrize(
    "layout", [lambda a: a, np.asfortranarray, lambda a: a.astype(np.float32), lambda a: a.tolist()]
)
def test_each_array_layout_reads_each_row_and_column_where_it_is(layout):
    """A bad number at row 1, column j of any array is reported there,
    whichever way the array is read."""
    tracker = track.Tracker(CMC1_DATA / "cameras.json", {"detections.keypoints": "body25"})
    boxes = np.array([[100.0, 100.0, 50.0, 150.0, 0.9], [300.0, 100.0, 50.0, 150.0, 0.8]])
    kp = np.full((2, 25, 3), 0.5)
    emb = np.ones((2, 8))
    bad_box = boxes.copy()
    bad_box[1, 3] = -1.0
    with pytest.raises(ValueError, match="detection 1: `box`: width 50 and height -1 must"):
        tracker.step(1, {"Cam_2": layout(bad_box)})
    bad_score = boxes.copy()
    bad_score[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"detection 1: `score` is NaN"):
        tracker.step(1, {"Cam_2": layout(bad_score)})
    bad_kp = kp.copy()
    bad_kp[1, 3, 1] = np.inf
    with pytest.raises(ValueError, match=r"detection 1: `keypoints`\[3\] is not finite"):
        tracker.step(1, {"Cam_2": boxes}, {"Cam_2": layout(bad_kp)})
    bad_emb = emb.copy()
    bad_emb[1, 5] = np.nan
    with pytest.raises(ValueError, match="detection 1: embedding entry 5 is NaN"):
        tracker.step(1, {"Cam_2": boxes}, {"Cam_2": kp}, {"Cam_2": layout(bad_emb)})
    assert tracker.step(1, {"Cam_2": layout(boxes)}, {"Cam_2": layout(kp)}, {"Cam_2": layout(emb)}).shape[1] == 7
