//! Camera health end to end (issue 14): faults injected by `track simulate
//! --fault` are found by the camera they hit, within the frames the issue
//! asks for, the tracks keep their accuracy, and the recorded sequences
//! (CMC1-5 here, Shelf from `../shared`) raise no alarm at all.
//!
//! The simulated scene is the issue's: `--ring 4 --people 6 --frames 300
//! --seed 1`. Measured (release build, docs/health.md): rotate -> drifted
//! at 118, lag -> lagging at 124, freeze -> frozen at 52, dead -> dead at 56.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use track::app::config::Config;
use track::app::pipeline::{self, RunOptions};
use track::eval::mot;

use super::paths::{root, shared};

const BIN: &str = env!("CARGO_BIN_EXE_track");

/// A fresh folder for one scene, removed when the test passes.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn scratch(tag: &str) -> Scratch {
    let dir = std::env::temp_dir().join(format!("track-health-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

fn track(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// What one run of a simulated scene said and scored.
struct Run {
    summary: Value,
    stderr: String,
    mota: f64,
}

impl Run {
    /// The summary's entry of camera `name`.
    fn camera(&self, name: &str) -> &Value {
        self.summary["cameras"]
            .as_array()
            .expect("cameras in the summary")
            .iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("no camera {name} in {}", self.summary))
    }

    fn status(&self, name: &str) -> (String, i64) {
        let c = self.camera(name);
        (
            c["status"].as_str().unwrap().to_string(),
            c["since_frame"].as_i64().unwrap(),
        )
    }

    /// Every camera other than `name` is `ok` without a single event.
    fn others_clean(&self, name: &str) {
        for c in self.summary["cameras"].as_array().unwrap() {
            if c["name"] != name {
                assert_eq!(c["status"], "ok", "{c}");
                assert_eq!(c["events"].as_array().unwrap().len(), 0, "{c}");
            }
        }
    }
}

/// Simulates the scene with `fault` (none: `None`) into `dir` and
/// runs its config with `--json` and `extra` arguments; scores the tracks
/// against the scene's ground truth (CLEAR MOT, GIoU 0.5).
fn scene(dir: &Path, fault: Option<&str>, extra: &[&str]) -> Run {
    scene_in(dir, fault, "6x6", 1, extra)
}

/// [`scene`] in `area` with `seed`.
fn scene_in(dir: &Path, fault: Option<&str>, area: &str, seed: u64, extra: &[&str]) -> Run {
    let d = dir.to_str().unwrap();
    let seed = seed.to_string();
    let mut args = vec![
        "simulate", "--ring", "4", "--people", "6", "--frames", "300", "--seed", &seed, "--area",
        area, "--out", d, "-q",
    ];
    if let Some(f) = fault {
        args.extend(["--fault", f]);
    }
    let out = track(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let config = dir.join("config.toml");
    let mut args = vec!["--config", config.to_str().unwrap(), "--json", "-q"];
    args.extend(extra);
    let out = track(&args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    let summary: Value = serde_json::from_slice(&out.stdout).unwrap();
    let gt = mot::read_boxes(&dir.join("gt_world.txt")).unwrap();
    let est = mot::read_boxes(&dir.join("tracks.csv")).unwrap();
    let mota = mot::evaluate(&gt, &est, mot::Distance::Giou, 0.5).mota;
    Run {
        summary,
        stderr,
        mota,
    }
}

/// MOTA of the scene without any fault (computed once per test).
fn clean_mota(tag: &str) -> f64 {
    let dir = scratch(&format!("{tag}-clean"));
    let run = scene(&dir.0, None, &[]);
    run.others_clean("");
    run.mota
}

#[test]
fn a_bumped_camera_is_drifted_within_30_frames_and_the_tracks_hold() {
    let dir = scratch("rotate");
    let run = scene(&dir.0, Some("sim2:rotate:100:1.0"), &[]);
    let (status, since) = run.status("sim2");
    assert_eq!(status, "drifted", "{}", run.summary);
    assert!((100..=130).contains(&since), "drifted since {since}");
    run.others_clean("sim2");
    let clean = clean_mota("rotate");
    assert!(
        (run.mota - clean).abs() <= 1.0,
        "MOTA {} with the fault, {clean} without",
        run.mota
    );
    // One warning line for the one change, naming the camera and the frame.
    let warnings: Vec<&str> = run
        .stderr
        .lines()
        .filter(|l| l.starts_with("warning:"))
        .collect();
    assert_eq!(warnings.len(), 1, "{}", run.stderr);
    assert!(
        warnings[0].contains("camera sim2 is drifted from frame"),
        "{}",
        warnings[0]
    );
}

#[test]
fn a_late_camera_is_lagging_by_frame_130() {
    let dir = scratch("lag");
    let run = scene(&dir.0, Some("sim3:lag:100:2"), &[]);
    let (status, since) = run.status("sim3");
    assert_eq!(status, "lagging", "{}", run.summary);
    assert!((100..=130).contains(&since), "lagging since {since}");
    run.others_clean("sim3");
    // Two frames at 25 fps: the fit says tens of milliseconds late.
    let lag = run.camera("sim3")["lag_s"].as_f64().unwrap();
    assert!(lag > 0.04 && lag < 0.2, "lag {lag} s");
}

#[test]
fn a_frozen_camera_is_frozen_by_frame_60_and_set_aside() {
    let dir = scratch("freeze");
    let run = scene(&dir.0, Some("sim1:freeze:50"), &[]);
    let (status, since) = run.status("sim1");
    assert_eq!(status, "frozen", "{}", run.summary);
    assert!((50..=60).contains(&since), "frozen since {since}");
    run.others_clean("sim1");
    // Its stale boxes would hold tracks where people were: without the
    // protection the scene loses about 11 points of MOTA (88.4 measured).
    let clean = clean_mota("freeze");
    assert!(run.mota >= clean - 1.0, "MOTA {} vs {clean}", run.mota);
    let dir = scratch("freeze-unprotected");
    let open = scene(
        &dir.0,
        Some("sim1:freeze:50"),
        &["--set", "tracker.health_protect=false"],
    );
    assert_eq!(open.status("sim1").0, "frozen");
    assert!(
        open.mota < run.mota - 5.0,
        "protection should matter: {} unprotected vs {}",
        open.mota,
        run.mota
    );
}

/// The multi-hypothesis mode shows its best hypotheses' associations to
/// camera health: a dead and a bumped camera are found as in the single
/// mode (the same frames as the single mode's tests), the other cameras
/// stay clean, and the tracks hold.
#[test]
fn the_multi_mode_finds_a_dead_and_a_bumped_camera() {
    let multi = ["--set", "tracker.mode=\"multi\""];
    for (fault, camera, status, first, last) in [
        ("sim4:dead:50", "sim4", "dead", 50, 60),
        ("sim2:rotate:100:1.0", "sim2", "drifted", 100, 130),
    ] {
        let dir = scratch(&format!("multi-{status}"));
        let run = scene(&dir.0, Some(fault), &multi);
        let (got, since) = run.status(camera);
        assert_eq!(got, status, "{fault}: {}", run.summary);
        assert!(
            (first..=last).contains(&since),
            "{fault}: {status} since {since}"
        );
        run.others_clean(camera);
        assert!(run.mota >= 95.0, "{fault}: MOTA {}", run.mota);
    }
}

#[test]
fn a_dead_camera_is_dead_by_frame_60() {
    let dir = scratch("dead");
    let run = scene(&dir.0, Some("sim4:dead:50"), &[]);
    let (status, since) = run.status("sim4");
    assert_eq!(status, "dead", "{}", run.summary);
    assert!((50..=60).contains(&since), "dead since {since}");
    run.others_clean("sim4");
    let m = run.camera("sim4")["matched_fraction"].as_f64().unwrap();
    assert!(m < 0.1, "a dead camera matched {m} of what the others see");
}

#[test]
fn health_csv_has_a_row_per_frame_and_camera_and_plots() {
    let dir = scratch("csv");
    let csv = dir.0.join("health.csv");
    let set = format!("output.health=\"{}\"", csv.display());
    let run = scene(&dir.0, Some("sim2:rotate:100:1.0"), &["--set", &set]);
    assert_eq!(run.summary["health_file"], csv.to_str().unwrap());
    let rows = track::app::health_csv::read_health(&csv).unwrap();
    assert_eq!(rows.len(), 300 * 4);
    let drifted = rows
        .iter()
        .find(|r| r.camera == "sim2" && r.status == "drifted")
        .expect("sim2 drifted in the CSV");
    assert_eq!(
        drifted.frame,
        run.status("sim2").1,
        "the CSV and the summary agree on the frame"
    );
    let out_dir = dir.0.join("plot");
    let config = dir.0.join("config.toml");
    let out = track(&[
        "plot",
        "--config",
        config.to_str().unwrap(),
        "--health",
        csv.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "-q",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(out_dir.join("health.svg")).unwrap();
    assert!(
        svg.contains("sim2: drifted@"),
        "the legend names the change"
    );
}

#[test]
fn a_bad_fault_is_a_usage_error_naming_the_flag() {
    let dir = scratch("bad");
    for (fault, needle) in [
        ("sim9:dead:5", "unknown camera `sim9`"),
        ("sim1:melt:5", "unknown fault kind `melt`"),
        ("sim1:rotate:5", "needs an AMOUNT"),
        ("sim1:lag:x:2", "FROM `x`"),
    ] {
        let out = track(&[
            "simulate",
            "--ring",
            "4",
            "--frames",
            "10",
            "--out",
            dir.0.join("d").to_str().unwrap(),
            "--fault",
            fault,
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{fault}: {err}");
        assert!(err.contains("--fault") && err.contains(needle), "{err}");
        assert!(!dir.0.join("d").exists(), "nothing written for {fault}");
    }
}

/// Runs a committed config with its outputs in a temp folder; every camera
/// must end `ok` with no event.
fn no_alarm(name: &str) {
    let dir = scratch(&format!("real-{name}"));
    let mut cfg = Config::load(&root().join(format!("configs/{name}.toml"))).unwrap();
    cfg.output.tracks = Some(dir.0.join("tracks.csv"));
    if cfg.output.poses.is_some() {
        cfg.output.poses = Some(dir.0.join("poses.csv"));
    }
    let summary = pipeline::run(&cfg, &RunOptions::default()).unwrap();
    assert_eq!(summary.cameras.len(), summary_cameras(&cfg));
    for c in &summary.cameras {
        assert!(
            c.status == track::tracker::health::CameraStatus::Ok && c.events.is_empty(),
            "{name}: camera {} is {:?} with events {:?}",
            c.name,
            c.status,
            c.events
        );
    }
}

fn summary_cameras(cfg: &Config) -> usize {
    track::app::source::cameras(cfg).unwrap().len()
}

#[test]
fn no_alarm_on_cmc1_to_5() {
    for name in ["cmc1", "cmc2", "cmc3", "cmc4", "cmc5"] {
        no_alarm(name);
    }
}

#[test]
fn no_alarm_on_shelf() {
    if shared("data/shelf", "no_alarm_on_shelf").is_none() {
        return;
    }
    no_alarm("shelf");
}

/// Issue 25, item 16: a protection that costs accuracy is worse than none.
/// Representative cases of the sweep in docs/health.md
/// (`examples/health_sweep.rs`): the two faults the issue found (3 degrees;
/// 5 degrees in an 8 x 8 m area), a large turn, a long lag and a frozen
/// camera. In each, every healthy camera of the protected (default) run ends
/// `ok`, and the protected run's MOTA is at most 0.5 below the unprotected
/// one's.
#[test]
fn protection_never_costs_accuracy_and_healthy_cameras_end_ok() {
    for (fault, area, seed) in [
        ("sim2:rotate:100:3", "6x6", 1),
        ("sim2:rotate:100:5", "8x8", 1),
        ("sim2:rotate:100:10", "6x6", 2),
        ("sim3:lag:100:5", "6x6", 3),
        ("sim1:freeze:50", "8x8", 2),
    ] {
        let faulty = fault.split(':').next().unwrap();
        let dir = scratch(&format!("sweep-{}", fault.replace(':', "_")));
        let protected = scene_in(&dir.0, Some(fault), area, seed, &[]);
        let dir = scratch(&format!("sweep-open-{}", fault.replace(':', "_")));
        let open = scene_in(
            &dir.0,
            Some(fault),
            area,
            seed,
            &["--set", "tracker.health_protect=false"],
        );
        // The default (protected) run; left in use, a camera turned by 10
        // degrees wrecks the tracks and with them the other cameras'
        // associations (MOTA 63 in that case), which is why it is set aside.
        for c in protected.summary["cameras"].as_array().unwrap() {
            if c["name"] != faulty {
                assert_eq!(c["status"], "ok", "{fault} {area} seed {seed}: {c}");
            }
        }
        assert!(
            protected.mota >= open.mota - 0.5,
            "{fault} {area} seed {seed}: MOTA {} protected, {} unprotected",
            protected.mota,
            open.mota
        );
    }
}
