//! The batch pass (issue 23, `docs/batch.md`): what `track run` writes
//! after seeing the whole sequence, against the online output of the same
//! run and against ground truth.
//!
//! Thresholds sit a little below what the pass measured when they were set
//! (numbers in each test's comment), so a change that loses what the pass
//! gains fails here; the online numbers they improve on are those of
//! `regression.rs`. Tests that need `../shared` skip without it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use track::app::config::Config;
use track::app::pipeline::{self, RunOptions, RunSummary};
use track::eval::{mot, pose};

use super::paths::{root, shared};

/// The batch pass off: the online output, written as it comes.
pub fn online(cfg: &mut Config) {
    cfg.output.batch = false;
}

/// The box parts on, off by default because they cost accuracy with
/// Faster R-CNN boxes (`batch_defaults_cost_no_accuracy_with_frcnn_boxes`).
pub fn all_on(cfg: &mut Config) {
    let o = &mut cfg.output;
    (o.smooth_boxes, o.keep_size, o.fill_gaps) = (true, true, true);
}

/// A fresh temp folder for `test`.
fn temp(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("track-batch-{test}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `cfg` into `dir` (tracks, and poses when the config writes them),
/// online or with the batch pass.
fn run(cfg: &Config, dir: &Path, batch: bool) -> RunSummary {
    let mut cfg = cfg.clone();
    if !batch {
        online(&mut cfg);
    }
    let tag = if batch { "batch" } else { "online" };
    cfg.output.tracks = Some(dir.join(format!("{tag}_tracks.csv")));
    if cfg.output.poses.is_some() {
        cfg.output.poses = Some(dir.join(format!("{tag}_poses.csv")));
    }
    pipeline::run(&cfg, &RunOptions::default()).unwrap()
}

fn config(name: &str) -> Config {
    Config::load(&root().join(format!("configs/{name}.toml"))).unwrap()
}

/// Tracks CSV rows: (frame, id) -> centre.
fn tracks(path: &Path) -> BTreeMap<(i64, u64), [f64; 3]> {
    mot::read_boxes(path)
        .unwrap()
        .into_iter()
        .map(|r| ((r.frame, r.id), r.centre))
        .collect()
}

#[test]
fn every_part_off_writes_the_online_output_byte_for_byte() {
    let dir = temp("off");
    let golden = std::fs::read(super::paths::data("golden/cmc1_tracks.csv")).unwrap();
    let mut cfg = config("cmc1");
    online(&mut cfg);
    assert!(cfg.output.batch_params(cfg.tracker.fps).is_none());
    let s = run(&cfg, &dir, true);
    assert!(s.batch.is_none());
    assert_eq!(std::fs::read(dir.join("batch_tracks.csv")).unwrap(), golden);
    // Each part off one by one: the same as the master switch.
    let mut cfg = config("cmc1");
    let o = &mut cfg.output;
    (o.smooth, o.smooth_boxes, o.bones) = (false, false, false);
    (o.keep_size, o.square_footprint) = (false, false);
    (o.fill_joints, o.fill_gaps, o.stitch) = (false, false, false);
    assert!(cfg.output.batch_params(cfg.tracker.fps).is_none());
    run(&cfg, &dir, true);
    assert_eq!(std::fs::read(dir.join("batch_tracks.csv")).unwrap(), golden);
    std::fs::remove_dir_all(dir).ok();
}

/// On every recorded CMC sequence (no ground truth needed), every part on:
/// the batch pass never loses a row the online output wrote (it only adds gap frames),
/// moves its centres by centimetres (smoothing, not relocation), and
/// writes no more identities than the online output (joins only merge).
#[test]
fn the_batch_pass_keeps_every_online_row_and_moves_it_little() {
    let dir = temp("keeps");
    for name in ["cmc1", "cmc2", "cmc3", "cmc4", "cmc5"] {
        let mut cfg = config(name);
        all_on(&mut cfg);
        keeps_every_online_row(name, &cfg, &dir);
    }
    std::fs::remove_dir_all(dir).ok();
}

/// Runs `cfg` online and with the batch pass into `dir` and checks that
/// the pass kept every online row and moved it little (see
/// [`the_batch_pass_keeps_every_online_row_and_moves_it_little`]).
pub fn keeps_every_online_row(name: &str, cfg: &Config, dir: &Path) {
    let on = run(cfg, dir, false);
    let b = run(cfg, dir, true);
    let summary = b.batch.clone().unwrap();
    let online = tracks(&dir.join("online_tracks.csv"));
    let batch = tracks(&dir.join("batch_tracks.csv"));
    // A joined identity's rows carry the id of its first fragment: the
    // online row's batch row is the nearest of its frame.
    let mut by_frame: BTreeMap<i64, Vec<[f64; 3]>> = BTreeMap::new();
    for (&(f, _), c) in &batch {
        by_frame.entry(f).or_default().push(*c);
    }
    let mut moved: Vec<f64> = online
        .iter()
        .map(|(&(f, _), c)| {
            let floor = |b: &[f64; 3]| (b[0] - c[0]).hypot(b[1] - c[1]);
            let near = by_frame.get(&f).into_iter().flatten().map(floor);
            near.fold(f64::INFINITY, f64::min)
        })
        .collect();
    moved.sort_by(f64::total_cmp);
    let q = |p: f64| moved[((moved.len() - 1) as f64 * p) as usize];
    eprintln!(
        "{name}: moved median {:.3} p99 {:.3} max {:.3} m",
        q(0.5),
        q(0.99),
        q(1.0)
    );
    // Measured: medians 2-3 cm, 99th percentiles 0.08-0.29 m, largest
    // 0.18-0.47 m on CMC1-4 and 0.78 m on CMC5 (a track that jumped 0.5 m
    // in one frame and back, smoothed out).
    assert!(q(0.5) < 0.05 && q(0.99) < 0.35 && q(1.0) < 1.0, "{name}");
    assert_eq!(
        batch.len(),
        online.len() + summary.gap_rows,
        "{name}: rows are the online ones plus the gap rows"
    );
    assert!(
        b.tracks_output + summary.joins == on.tracks_output,
        "{name}"
    );
    assert_eq!(b.rows_output, batch.len(), "{name}");
    eprintln!("{name}: {summary:?}");
}

/// CMC1 and CMC2 against ground truth, with the defaults and with the box
/// parts on: OSPA(2) at most issue 23's 0.25 (online 0.296 and 0.290;
/// defaults measured 0.241 and 0.231, the square footprint's doing; box
/// parts on 0.238 and 0.224), MOTA / IDF1 kept (CMC1 99.39 / 99.70 online
/// and batch; CMC2 99.04 / 99.52 online and defaults, 99.23 / 99.61 with
/// the box parts on).
#[test]
fn batch_cmc_lowers_ospa_and_keeps_mota_and_idf1() {
    let test = "batch_cmc_lowers_ospa_and_keeps_mota_and_idf1";
    let floors = [("CMC1", 99.39, 99.70), ("CMC2", 99.0, 99.5)];
    for (seq, mota, idf1) in floors {
        let Some(gt) = shared(&format!("data/cmc/{seq}/gt_world.txt"), test) else {
            return;
        };
        let gt = mot::read_boxes(&gt).unwrap();
        let dir = temp(seq);
        for box_parts in [false, true] {
            let mut cfg = config(&seq.to_lowercase());
            if box_parts {
                all_on(&mut cfg);
            }
            run(&cfg, &dir, true);
            let est = mot::read_boxes(&dir.join("batch_tracks.csv")).unwrap();
            let s = mot::evaluate(&gt, &est, mot::Distance::Giou, 0.5);
            eprintln!(
                "{seq} batch (box parts {box_parts}):\n{}",
                mot::format_table(&s)
            );
            assert!(s.ospa2 <= 0.25, "{seq} {box_parts}: OSPA(2) {}", s.ospa2);
            // As the table prints them (CMC1's IDF1 is 99.696).
            let two = |v: f64| (v * 100.0).round() / 100.0;
            assert!(
                two(s.mota) >= mota && two(s.idf1) >= idf1,
                "{seq} {box_parts}: MOTA {} IDF1 {}",
                s.mota,
                s.idf1
            );
        }
        std::fs::remove_dir_all(dir).ok();
    }
}

/// Shelf: PCP and MPJPE of the batch poses (online 96.52 / 52.5 mm; batch
/// measured 96.87 / 50.4 mm), at most four poses a frame, and honest
/// flags: with the fragments left unjoined (so ids match the online
/// output), a joint marked observed in the batch output was triangulated
/// online in that frame, and every joint of a frame the online output did
/// not write is unobserved.
#[test]
fn batch_shelf_poses_are_better_and_their_flags_honest() {
    let test = "batch_shelf_poses_are_better_and_their_flags_honest";
    let Some(data) = shared("data/shelf", test) else {
        return;
    };
    let dir = temp("shelf");
    let gt = pose::read_poses(&data.join("gt_pose3d.csv")).unwrap();
    // Gaps filled too (off by default), so that their flags are checked.
    let mut cfg = config("shelf");
    all_on(&mut cfg);
    let b = run(&cfg, &dir, true);
    let est = pose::read_poses(&dir.join("batch_poses.csv")).unwrap();
    let s = pose::evaluate_shelf(&gt, &est, pose::JointSet::Body25);
    eprintln!("Shelf batch:\n{}", pose::format_table(&s));
    assert!(s.pcp_average >= 96.7, "PCP {}", s.pcp_average);
    assert!(s.mpjpe_mm <= 51.0, "MPJPE {}", s.mpjpe_mm);
    let mut per_frame: BTreeMap<i64, BTreeSet<u64>> = BTreeMap::new();
    for r in &est {
        per_frame.entry(r.frame).or_default().insert(r.id);
    }
    assert!(per_frame.values().all(|ids| ids.len() <= 4));
    assert!(b.batch.as_ref().unwrap().gap_rows > 0);

    let mut unjoined = cfg.clone();
    unjoined.output.stitch = false;
    run(&unjoined, &dir, true);
    run(&cfg, &dir, false);
    let online: BTreeMap<(i64, u64, usize), bool> = pose::read_poses(&dir.join("online_poses.csv"))
        .unwrap()
        .into_iter()
        .filter(|r| r.position.is_some())
        .map(|r| ((r.frame, r.id, r.joint), r.observed))
        .collect();
    let written: BTreeSet<(i64, u64)> = online.keys().map(|&(f, id, _)| (f, id)).collect();
    let mut filled = 0;
    for r in pose::read_poses(&dir.join("batch_poses.csv")).unwrap() {
        let key = (r.frame, r.id, r.joint);
        if r.observed {
            assert_eq!(
                online.get(&key),
                Some(&true),
                "{key:?} observed only in batch"
            );
        }
        if !written.contains(&(r.frame, r.id)) {
            assert!(!r.observed, "{key:?}: a filled frame is not observed");
        }
        filled += usize::from(r.position.is_some() && !online.contains_key(&key));
    }
    assert!(filled > 0, "no joint was filled");
    std::fs::remove_dir_all(dir).ok();
}

/// The default batch pass with Faster R-CNN boxes, where the online
/// tracker swaps identities (CMC2: 83 switches): MOTA and IDF1 under both
/// protocols are not below the online output's (measured: CMC1 96.34 /
/// 98.20 both; CMC2 GIoU 76.54 / 47.23 online, 77.02 / 47.85 batch, the
/// square footprint's doing; CMC2 ground 84.34 / 59.03 both; with the box
/// parts on CMC1 fell to 96.04 / 98.06 and CMC2 ground to 83.86 / 58.55).
#[test]
fn batch_defaults_cost_no_accuracy_with_frcnn_boxes() {
    let test = "batch_defaults_cost_no_accuracy_with_frcnn_boxes";
    for seq in ["CMC1", "CMC2"] {
        let (Some(gt), Some(boxes)) = (
            shared(&format!("data/cmc/{seq}/gt_world.txt"), test),
            shared(&format!("data/cmc/{seq}/det_frcnn"), test),
        ) else {
            return;
        };
        let dir = temp(&format!("frcnn-{seq}"));
        let mut cfg = config(&seq.to_lowercase());
        for p in &mut cfg.detections.paths {
            *p = boxes.join(p.file_name().unwrap());
        }
        run(&cfg, &dir, false);
        run(&cfg, &dir, true);
        let gt = mot::read_boxes(&gt).unwrap();
        for distance in [mot::Distance::Giou, mot::Distance::Ground] {
            let score = |tag: &str| {
                let est = mot::read_boxes(&dir.join(format!("{tag}_tracks.csv"))).unwrap();
                mot::evaluate(&gt, &est, distance, distance.default_threshold())
            };
            let (on, b) = (score("online"), score("batch"));
            eprintln!(
                "{seq} {distance:?}: online {:.2} / {:.2}, batch {:.2} / {:.2}",
                on.mota, on.idf1, b.mota, b.idf1
            );
            assert!(b.mota >= on.mota && b.idf1 >= on.idf1, "{seq} {distance:?}");
        }
        std::fs::remove_dir_all(dir).ok();
    }
}

/// A simulated BODY_25 scene, where every error is noise the smoother can
/// average (no convention gap between the keypoints and the truth): the
/// batch poses are far closer (online 29.9 mm, batch 16.2 mm at 6 people,
/// 300 frames, seed 1).
/// Writes a simulated BODY_25 dataset (4 ring cameras around 8 x 8 m) into
/// `dir`, with its config.
fn simulate_body25(dir: &Path, people: usize, frames: usize, seed: u64) {
    let sim = track::sim::SimConfig {
        people,
        frames,
        seed,
        skeleton: Some(track::model::skeleton::Skeleton::body25()),
        area: [0.0, 8.0, 0.0, 8.0],
        ..track::sim::SimConfig::default()
    };
    let cameras = track::sim::ring_cameras(4, 8.0, 8.0);
    track::sim::write_dataset(&cameras, &sim, dir).unwrap();
}

#[test]
fn batch_halves_the_simulated_pose_error() {
    let dir = temp("sim");
    simulate_body25(&dir, 6, 300, 1);
    let cfg = Config::load(&dir.join("config.toml")).unwrap();
    let gt = pose::read_generic(&dir.join("gt_pose3d.csv")).unwrap();
    let mut mpjpe = Vec::new();
    for batch in [false, true] {
        run(&cfg, &dir, batch);
        let tag = if batch { "batch" } else { "online" };
        let est = pose::read_generic(&dir.join(format!("{tag}_poses.csv"))).unwrap();
        let s = pose::evaluate_generic(&gt.rows, &est.rows, 25, &Default::default());
        mpjpe.push(s.mpjpe_mm.unwrap());
    }
    eprintln!(
        "simulated MPJPE online {:.1} mm, batch {:.1} mm",
        mpjpe[0], mpjpe[1]
    );
    assert!(mpjpe[1] <= 0.65 * mpjpe[0], "{mpjpe:?}");
    std::fs::remove_dir_all(dir).ok();
}

/// A keypoint convention the config leaves to the detections (inferred
/// from their keypoint count, with a warning) is the one the batch pass
/// constrains the bones of: the poses equal those of a config that names it.
#[test]
fn an_inferred_keypoint_convention_gets_the_same_batch_pass() {
    let dir = temp("inferred");
    simulate_body25(&dir, 3, 60, 2);
    let named = Config::load(&dir.join("config.toml")).unwrap();
    let text = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    let left_out: String = text
        .lines()
        .filter(|l| !l.starts_with("keypoints ="))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(left_out, text, "the simulator's config names its keypoints");
    let inferred = Config::from_toml(&left_out, &dir.join("config.toml")).unwrap();
    let poses = |cfg: &Config, tag: &str| {
        let out = dir.join(tag);
        std::fs::create_dir_all(&out).unwrap();
        run(cfg, &out, true);
        std::fs::read(out.join("batch_poses.csv")).unwrap()
    };
    let (a, b) = (poses(&named, "named"), poses(&inferred, "inferred"));
    std::fs::remove_dir_all(dir).ok();
    assert!(!a.is_empty());
    assert!(a == b, "the inferred convention's poses differ");
}
