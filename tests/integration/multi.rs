//! The multi-hypothesis mode (`[tracker] mode = "multi"`, issue 22):
//! repeatable outputs, the lag's frame numbers, and its accuracy on the
//! recorded sequences.
//!
//! The accuracy floors sit below the lowest value measured over sampler
//! seeds 0-3 (the default seed 0 is what the configs give; other seeds show
//! how much of a score is the sampler's luck), so that a change that loses
//! identities fails here while a change of seed does not. Measured with
//! the defaults at the commit that added this file (GIoU unless "ground"):
//!
//! | boxes | seed 0 | seeds 1-3 |
//! |---|---|---|
//! | CMC1 FairMOT | 99.54 / 99.77 | same |
//! | CMC1 Faster R-CNN | 98.78 / 99.39 | same |
//! | CMC2 FairMOT | 98.27 / 87.27 | 98.55-98.75 / 87.46-89.79 |
//! | CMC2 Faster R-CNN | 93.74 / 78.08 | 92.82-93.35 / 65.27-69.47 |
//! | CMC2 Faster R-CNN, ground | 96.58 / 85.28 | 96.44-97.35 / 77.29-78.68 |
//! | Shelf (PCP) | 96.35 | |

use std::path::{Path, PathBuf};
use track::app::config::Config;
use track::app::pipeline::{self, RunOptions};
use track::eval::{mot, pose};

use super::paths::{root, shared};

/// `configs/<name>.toml` in multi mode with `overrides`, detections swapped
/// for `detections` when given, tracks (and poses) written into `dir`.
fn config(name: &str, dir: &Path, detections: Option<Vec<PathBuf>>, overrides: &[&str]) -> Config {
    let mut set = vec!["tracker.mode=\"multi\"".to_string()];
    set.extend(overrides.iter().map(|s| s.to_string()));
    let mut cfg = Config::load_with(&root().join(format!("configs/{name}.toml")), &set).unwrap();
    if let Some(paths) = detections {
        cfg.detections.paths = paths;
    }
    std::fs::create_dir_all(dir).unwrap();
    cfg.output.tracks = Some(dir.join("tracks.csv"));
    if cfg.output.poses.is_some() {
        cfg.output.poses = Some(dir.join("poses.csv"));
    }
    cfg.output.health = None;
    cfg
}

fn temp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("track-multi-{tag}-{}", std::process::id()))
}

/// Runs `cfg` on a rayon pool of `threads` threads.
fn run_on(cfg: &Config, threads: usize) -> pipeline::RunSummary {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let opts = RunOptions {
        progress: false,
        shared_pool: true,
        health_warnings: false,
    };
    pool.install(|| pipeline::run(cfg, &opts)).unwrap()
}

#[test]
fn the_same_inputs_give_byte_identical_tracks_with_1_or_2_threads() {
    // CMC2 ships in data/: no shared data needed.
    let dir = temp("threads");
    let mut texts = Vec::new();
    for threads in [1, 2, 2] {
        let cfg = config("cmc2", &dir.join(format!("t{threads}")), None, &[]);
        let s = run_on(&cfg, threads);
        assert!(s.tracks_started >= 10, "{s:?}");
        texts.push(std::fs::read(dir.join(format!("t{threads}/tracks.csv"))).unwrap());
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(texts[0] == texts[1], "1 and 2 threads differ");
    assert!(texts[1] == texts[2], "two runs on 2 threads differ");
}

#[test]
fn a_lag_writes_every_frame_once_under_its_own_number() {
    let dir = temp("lag");
    let frames_of = |lag: usize| {
        let out = dir.join(format!("lag{lag}"));
        let cfg = config("cmc2", &out, None, &[&format!("tracker.lag={lag}")]);
        let s = run_on(&cfg, 1);
        let text = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
        let mut frames: Vec<i64> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        let sorted = frames.windows(2).all(|w| w[0] <= w[1]);
        frames.dedup();
        (s, frames, sorted)
    };
    let (online, online_frames, sorted0) = frames_of(0);
    let (lagged, lagged_frames, sorted8) = frames_of(8);
    std::fs::remove_dir_all(&dir).ok();
    assert!(sorted0 && sorted8, "frames out of order");
    // The same frames (none lost at the end, none shifted by the lag) and
    // about the same rows: hindsight changes decisions, not the timeline.
    assert_eq!(online_frames, lagged_frames);
    let (a, b) = (online.rows_output as f64, lagged.rows_output as f64);
    assert!((a - b).abs() < 0.05 * a, "rows {a} online, {b} with lag 8");
}

/// MOTA / IDF1 of `configs/<name>.toml` in multi mode on `seq`'s ground
/// truth with each of `distances`, detections from `det` (a folder of
/// `Cam_k.txt`) or the config's own; `None` without `../shared`.
fn scores(
    seq: &str,
    name: &str,
    det: Option<&str>,
    distances: &[mot::Distance],
    test: &str,
) -> Option<Vec<(f64, f64)>> {
    let gt = shared(&format!("data/cmc/{seq}/gt_world.txt"), test)?;
    let detections = match det {
        Some(d) => {
            let folder = shared(&format!("data/cmc/{seq}/{d}"), test)?;
            Some(
                (1..=4)
                    .map(|k| folder.join(format!("Cam_{k}.txt")))
                    .collect(),
            )
        }
        None => None,
    };
    let dir = temp(&format!("{name}-{}", det.unwrap_or("own")));
    let cfg = config(name, &dir, detections, &[]);
    run_on(&cfg, 2);
    let gt = mot::read_boxes(&gt).unwrap();
    let est = mot::read_boxes(&dir.join("tracks.csv")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    Some(
        distances
            .iter()
            .map(|&d| {
                // The protocols' thresholds: GIoU 0.5, floor distance 1 m.
                let threshold = match d {
                    mot::Distance::Ground => 1.0,
                    _ => 0.5,
                };
                let s = mot::evaluate(&gt, &est, d, threshold);
                eprintln!(
                    "{seq} {} {d:?}: MOTA {:.2} IDF1 {:.2}",
                    det.unwrap_or("FairMOT"),
                    s.mota,
                    s.idf1
                );
                (s.mota, s.idf1)
            })
            .collect(),
    )
}

fn at_least(what: &str, got: (f64, f64), floor: (f64, f64)) {
    assert!(
        got.0 >= floor.0 && got.1 >= floor.1,
        "{what}: MOTA {:.2} IDF1 {:.2}, floors {floor:?}",
        got.0,
        got.1
    );
}

#[test]
fn multi_holds_identities_with_faster_rcnn_boxes() {
    let test = "multi_holds_identities_with_faster_rcnn_boxes";
    let giou = mot::Distance::Giou;
    let ground = mot::Distance::Ground;
    let Some(cmc2) = scores("CMC2", "cmc2", Some("det_frcnn"), &[giou, ground], test) else {
        return;
    };
    // The single mode measures 76.54 / 47.23 (84.34 / 59.03 ground) here.
    at_least("CMC2 Faster R-CNN", cmc2[0], (91.0, 63.0));
    at_least("CMC2 Faster R-CNN ground", cmc2[1], (95.0, 75.0));
    let Some(cmc1) = scores("CMC1", "cmc1", Some("det_frcnn"), &[giou], test) else {
        return;
    };
    at_least("CMC1 Faster R-CNN", cmc1[0], (98.0, 99.0));
}

#[test]
fn multi_keeps_the_fairmot_sequences() {
    let test = "multi_keeps_the_fairmot_sequences";
    let giou = [mot::Distance::Giou];
    let Some(cmc1) = scores("CMC1", "cmc1", None, &giou, test) else {
        return;
    };
    at_least("CMC1 FairMOT", cmc1[0], (99.3, 99.6));
    let Some(cmc2) = scores("CMC2", "cmc2", None, &giou, test) else {
        return;
    };
    // Below the single mode's 99.04 / 99.52: one crossing at frame 82 swaps
    // two people 0.25 m apart (docs/mht.md); the floor keeps it at one.
    at_least("CMC2 FairMOT", cmc2[0], (97.5, 85.0));
}

#[test]
fn multi_counts_people_on_cmc5_without_ground_truth() {
    // CMC5 ships in data/: 7 people, of whom some fall and jump. The single
    // mode starts 13 identities; multi 11.
    let dir = temp("cmc5");
    let cfg = config("cmc5", &dir, None, &[]);
    let s = run_on(&cfg, 2);
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        (7..=13).contains(&s.tracks_output),
        "{} identities for 7 people",
        s.tracks_output
    );
}

#[test]
fn multi_tracks_shelf_poses() {
    let Some(data) = shared("data/shelf", "multi_tracks_shelf_poses") else {
        return;
    };
    let dir = temp("shelf");
    let cfg = config("shelf", &dir, None, &[]);
    run_on(&cfg, 2);
    let gt = pose::read_poses(&data.join("gt_pose3d.csv")).unwrap();
    let est = pose::read_poses(&dir.join("poses.csv")).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let s = pose::evaluate_shelf(&gt, &est, pose::JointSet::Body25);
    eprintln!("Shelf multi:\n{}", pose::format_table(&s));
    // Measured 96.35 (single 96.52).
    assert!(s.pcp_average >= 95.5, "average PCP {}", s.pcp_average);
}

/// Online (lag 0), `track run` gives the multi mode's tracks to the batch
/// pass. Its pool must hold each identity once per frame, also when a
/// hypothesis that kept a departed track becomes the best again. The
/// batch history refused the run otherwise: CMC5 ("track id 5 appears
/// twice in frame 55") and CMC2 with Faster R-CNN boxes (id 12, frame 238).
#[test]
fn online_multi_runs_feed_the_batch_pass_each_identity_once() {
    let dir = temp("cmc5-lag0");
    let cfg = config("cmc5", &dir, None, &["tracker.lag=0"]);
    pipeline::run(&cfg, &pipeline::RunOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let test = "online_multi_runs_feed_the_batch_pass_each_identity_once";
    let Some(folder) = shared("data/cmc/CMC2/det_frcnn", test) else {
        return;
    };
    let dir = temp("cmc2-frcnn-lag0");
    let paths = (1..=4)
        .map(|k| folder.join(format!("Cam_{k}.txt")))
        .collect();
    let cfg = config("cmc2", &dir, Some(paths), &["tracker.lag=0"]);
    pipeline::run(&cfg, &pipeline::RunOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
}

/// The batch pass takes a lagged multi run (issue 22 with issue 23): the
/// tracker keeps the states of the frames its lag holds back, and the pass
/// records each frame when it is output. Were a frame's states recorded
/// against another frame, the smoothed rows would sit a frame's walk away
/// from the online ones, and the checks of
/// `batch::the_batch_pass_keeps_every_online_row_and_moves_it_little` fail.
#[test]
fn lagged_multi_runs_get_the_batch_pass() {
    for name in ["cmc2", "cmc5", "shelf"] {
        if name == "shelf" && shared("data/shelf", "lagged_multi_runs_get_the_batch_pass").is_none()
        {
            continue;
        }
        let dir = temp(&format!("{name}-batch"));
        let mut cfg = config(name, &dir, None, &[]);
        // Unset: a batch run's default lag (4 frames) applies.
        assert!(cfg.tracker.lag.is_none());
        super::batch::all_on(&mut cfg);
        super::batch::keeps_every_online_row(name, &cfg, &dir);
        std::fs::remove_dir_all(&dir).ok();
    }
}
