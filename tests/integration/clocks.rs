//! Cameras on their own clocks (`docs/clocks.md`): simulated scenes whose
//! cameras take their images at `k / fps + offset` with honest times in the
//! JSON Lines, tracked with the times, without them, and with the offsets
//! estimated online.
//!
//! Scenes: 4 ring cameras, 6 people walking (1-1.5 m/s) in 6 x 6 m, 25 fps,
//! seed 1, as `track simulate`'s defaults. Offsets of 0-100 ms, the issue's
//! range, move a walking person by at most 15 cm: the tracker's 1 m ground
//! gate and box noise absorb that, so ignoring the times costs well under
//! 2 MOTA points there (measured: 99.89 with times, 99.44 without, 99.56
//! synchronous). Offsets of 0-700 ms (unsynchronised network cameras whose
//! frames are grouped by arrival) move them by up to a metre, and there
//! ignoring the times does lose (94.06 against 99.89 with them).

use std::path::{Path, PathBuf};

use track::app::config::Config;
use track::app::pipeline::{self, RunOptions, RunSummary};
use track::eval::mot::{evaluate, read_boxes, Distance};
use track::sim::{camera_offsets, ring_cameras, write_dataset, SimConfig};

/// A fresh folder for `tag`.
fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("track-clocks-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn scene(frames: usize, max_offset_s: f64) -> SimConfig {
    SimConfig {
        people: 6,
        frames,
        seed: 1,
        max_offset_s,
        ..SimConfig::default()
    }
}

/// Writes the scene to a fresh folder; `strip` removes the times.
fn write(tag: &str, cfg: &SimConfig, strip: bool) -> PathBuf {
    let d = dir(tag);
    write_dataset(&ring_cameras(4, 6.0, 6.0), cfg, &d).unwrap();
    if strip {
        let path = d.join("detections.jsonl");
        let text = std::fs::read_to_string(&path).unwrap();
        let mut out = String::new();
        for line in text.lines() {
            let mut v: serde_json::Value = serde_json::from_str(line).unwrap();
            v.as_object_mut().unwrap().remove("t");
            out.push_str(&v.to_string());
            out.push('\n');
        }
        std::fs::write(&path, out).unwrap();
    }
    d
}

/// Tracks the dataset in `d` (with `extra` config text and `--set`
/// overrides) and returns the summary and the MOTA against its truth.
fn run(d: &Path, extra: &str, set: &[&str]) -> (RunSummary, f64) {
    let path = d.join("config.toml");
    let text = std::fs::read_to_string(&path).unwrap() + extra;
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let cfg = Config::from_toml_with(&text, &path, &set).unwrap();
    let summary = pipeline::run(&cfg, &RunOptions::default()).unwrap();
    let gt = read_boxes(&d.join("gt_world.txt")).unwrap();
    let est = read_boxes(&d.join("tracks.csv")).unwrap();
    let mota = evaluate(&gt, &est, Distance::Giou, 0.5).mota;
    (summary, mota)
}

#[test]
fn timestamps_keep_the_synchronous_accuracy() {
    let sync = write("sync", &scene(300, 0.0), false);
    let timed = write("timed", &scene(300, 0.1), false);
    let stripped = write("stripped", &scene(300, 0.1), true);
    let (_, m_sync) = run(&sync, "", &[]);
    let (_, m_timed) = run(&timed, "", &[]);
    let (_, m_stripped) = run(&stripped, "", &[]);
    eprintln!("0-100 ms: MOTA sync {m_sync:.2}, with times {m_timed:.2}, without {m_stripped:.2}");
    assert!(m_sync > 95.0, "{m_sync}");
    assert!(
        m_timed >= m_sync - 0.5,
        "with times {m_timed} vs sync {m_sync}"
    );
    for d in [sync, timed, stripped] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn ignoring_large_offsets_loses_accuracy_that_the_times_keep() {
    large_offsets("single");
}

/// The multi mode takes each camera's image at its own time too: each
/// track is seen, and updated, where it is when that image was taken.
#[test]
fn the_multi_mode_keeps_the_accuracy_that_the_times_keep() {
    large_offsets("multi");
}

fn large_offsets(mode: &str) {
    let m = format!("tracker.mode=\"{mode}\"");
    let sync = write(&format!("sync-700-{mode}"), &scene(300, 0.0), false);
    let timed = write(&format!("timed-700-{mode}"), &scene(300, 0.7), false);
    let stripped = write(&format!("stripped-700-{mode}"), &scene(300, 0.7), true);
    let (_, m_sync) = run(&sync, "", &[&m]);
    let (_, m_timed) = run(&timed, "", &[&m]);
    let (_, m_stripped) = run(&stripped, "", &[&m]);
    eprintln!(
        "{mode}, 0-700 ms: MOTA sync {m_sync:.2}, with times {m_timed:.2}, without {m_stripped:.2}"
    );
    assert!(
        m_timed >= m_sync - 0.5,
        "with times {m_timed} vs sync {m_sync}"
    );
    assert!(
        m_stripped < m_timed - 2.0,
        "without times {m_stripped} vs with {m_timed}"
    );
    for d in [sync, timed, stripped] {
        let _ = std::fs::remove_dir_all(d);
    }
}

/// The true offsets of the scene relative to the first camera, and the
/// estimates of a run.
fn check_estimates(summary: &RunSummary, truth: &[f64]) {
    assert_eq!(summary.clocks.len(), truth.len());
    for (c, (e, t)) in summary.clocks.iter().zip(truth).enumerate() {
        let err = e.offset_s - t;
        eprintln!(
            "{}: estimated {:.4} +- {:.4} s, true {t:.4} s, applied {}",
            e.name, e.offset_s, e.offset_std_s, e.applied
        );
        if c == 0 {
            assert_eq!((e.offset_s, e.offset_std_s), (0.0, 0.0));
            continue;
        }
        // Converged: applied (its std was below `offset_confident_std`,
        // 10 ms, and the random walk of the offset keeps it near there),
        // and within 3 of its own stds (plus 2 ms for the tracks' lag that
        // the difference to the reference does not cancel exactly).
        assert!(e.offset_std_s < 0.015 && e.applied, "{e:?}");
        assert!(err.abs() < 3.0 * e.offset_std_s + 0.002, "{e:?} vs {t}");
    }
}

#[test]
fn offsets_are_estimated_without_times() {
    estimated_without_times("single");
}

/// The multi mode estimates the offsets from its best hypotheses'
/// matches, and applies them.
#[test]
fn the_multi_mode_estimates_offsets_without_times() {
    estimated_without_times("multi");
}

fn estimated_without_times(mode: &str) {
    // No times: every camera's images are taken at k / fps as far as the
    // tracker knows; the estimator finds the offsets between them.
    let m = format!("tracker.mode=\"{mode}\"");
    let cfg = scene(750, 0.1);
    let d = write(&format!("estimate-none-{mode}"), &cfg, true);
    let offsets = camera_offsets(&cfg, 4);
    let truth: Vec<f64> = offsets.iter().map(|o| o - offsets[0]).collect();
    let (summary, mota) = run(&d, "", &["tracker.estimate_offsets=true", &m]);
    check_estimates(&summary, &truth);
    assert!(mota > 95.0, "{mota}");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn a_wrong_configured_offset_is_found() {
    // Honest times, but the config claims sim3's clock is 60 ms slow: the
    // estimate must take the 60 ms back out.
    let cfg = scene(750, 0.1);
    let d = write("estimate-wrong", &cfg, false);
    let wrong = "\n[[clock]]\ncamera = \"sim3\"\noffset_s = 0.06\n";
    let (summary, _) = run(&d, wrong, &["tracker.estimate_offsets=true"]);
    check_estimates(&summary, &[0.0, 0.0, -0.06, 0.0]);
    // Without estimation, nothing is reported.
    let (plain, _) = run(&d, wrong, &[]);
    assert!(plain.clocks.is_empty());
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn stream_equals_batch_with_times() {
    // The time-ordered step is the same online as in a batch run.
    let d = write("stream", &scene(80, 0.1), false);
    let path = d.join("config.toml");
    let cfg = Config::load(&path).unwrap();
    let batch = pipeline::run(&cfg, &RunOptions::default()).unwrap();
    let input = std::io::BufReader::new(std::fs::File::open(d.join("detections.jsonl")).unwrap());
    let mut out = Vec::new();
    let s = track::app::stream::run(&cfg, input, Path::new("detections.jsonl"), &mut out).unwrap();
    assert_eq!(s.frames, batch.frames);
    // Same rows, frame by frame, at the CSV's precision.
    let csv = std::fs::read_to_string(d.join("tracks.csv")).unwrap();
    let mut rows = Vec::new();
    for line in String::from_utf8(out).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        for t in v["tracks"].as_array().unwrap() {
            let c = t["centre"].as_array().unwrap();
            let h = t["half"].as_array().unwrap();
            rows.push(format!(
                "{},{},{:.5},{:.5},{:.5},{:.5},{:.5},{:.5}",
                v["frame"],
                t["id"],
                c[0].as_f64().unwrap(),
                c[1].as_f64().unwrap(),
                c[2].as_f64().unwrap(),
                h[0].as_f64().unwrap(),
                h[1].as_f64().unwrap(),
                h[2].as_f64().unwrap()
            ));
        }
    }
    let batch_rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(!rows.is_empty());
    assert_eq!(rows, batch_rows);
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn clock_config_errors_name_the_key() {
    let d = write("config-errors", &scene(5, 0.0), false);
    let path = d.join("config.toml");
    let base = std::fs::read_to_string(&path).unwrap();
    for (extra, key) in [
        (
            "[[clock]]\ncamera = \"sim1\"\noffset_s = nan\n",
            "clock[0].offset_s",
        ),
        ("[[clock]]\ncamera = \"sim1\"\nfps = 0\n", "clock[0].fps"),
        (
            "[[clock]]\ncamera = \"sim1\"\n[[clock]]\ncamera = \"sim1\"\n",
            "clock[1].camera",
        ),
    ] {
        let e = Config::from_toml(&format!("{base}\n{extra}"), &path).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
    let cfg = Config::from_toml(&format!("{base}\n[[clock]]\ncamera = \"nope\"\n"), &path).unwrap();
    let e = pipeline::run(&cfg, &RunOptions::default()).unwrap_err();
    assert!(e.to_string().contains("clock[0].camera"), "{e}");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn convert_keeps_times_and_writes_those_of_clock() {
    // Times in: the converted file has them as they were.
    let d = write("convert", &scene(10, 0.1), false);
    let path = d.join("config.toml");
    let out = d.join("converted.jsonl");
    let cfg = Config::load(&path).unwrap();
    pipeline::convert(&cfg, &out).unwrap();
    let times = |p: &Path| -> Vec<Option<f64>> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["t"].as_f64())
            .collect()
    };
    let given: Vec<f64> = times(&d.join("detections.jsonl"))
        .into_iter()
        .flatten()
        .collect();
    let kept: Vec<f64> = times(&out).into_iter().flatten().collect();
    assert_eq!(kept, given);
    // No times in, `[[clock]]`: frame n of sim2 at n / 25 + 0.05, the
    // others at n / 25.
    let d2 = write("convert-clock", &scene(10, 0.0), false);
    let path = d2.join("config.toml");
    let text = std::fs::read_to_string(&path).unwrap()
        + "\n[[clock]]\ncamera = \"sim2\"\noffset_s = 0.05\n";
    let cfg = Config::from_toml(&text, &path).unwrap();
    let out = d2.join("converted.jsonl");
    pipeline::convert(&cfg, &out).unwrap();
    for line in std::fs::read_to_string(&out).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let Some(camera) = v["camera"].as_str() else {
            continue;
        };
        let n = v["frame"].as_f64().unwrap();
        let expected = n / 25.0 + if camera == "sim2" { 0.05 } else { 0.0 };
        assert!(
            (v["t"].as_f64().unwrap() - expected).abs() < 1e-12,
            "{line}"
        );
    }
    for d in [d, d2] {
        let _ = std::fs::remove_dir_all(d);
    }
}
