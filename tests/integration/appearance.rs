//! Appearance embeddings: no harm when they carry no information, identities
//! kept across an absence when they do (simulated), and the recorded CMC1-2
//! sequences with FairMOT's embeddings at the level of geometry alone.

use track::app::config::Config;
use track::app::demo::truth_row;
use track::app::pipeline;
use track::eval::mot::{self, BoxRow, Distance};
use track::sim::{ring_cameras, simulate, SimConfig, SimFrame};
use track::{Frame, Tracker, TrackerParams};

use super::paths;

/// A scene whose people all leave for 8 s (cameras on, nobody seen: longer
/// than `max_missed_seconds`, so their tracks are deleted) and come back.
fn absence_scene(separability: Option<f64>) -> Vec<SimFrame> {
    let cfg = SimConfig {
        people: 6,
        frames: 500,
        seed: 3,
        absent: Some((201, 400)),
        embeddings: if separability.is_some() { 32 } else { 0 },
        separability: separability.unwrap_or(0.0),
        ..SimConfig::default()
    };
    simulate(&ring_cameras(4, 6.0, 6.0), &cfg).collect()
}

/// Tracks `frames` with the default parameters; (rows, stats).
fn track_scene(frames: &[SimFrame]) -> (Vec<BoxRow>, track::tracker::Stats) {
    track_scene_with(frames, &TrackerParams::default())
}

/// [`track_scene`] with `params`.
fn track_scene_with(
    frames: &[SimFrame],
    params: &TrackerParams,
) -> (Vec<BoxRow>, track::tracker::Stats) {
    let mut tracker = Tracker::new(params, 0.5, ring_cameras(4, 6.0, 6.0), None);
    let mut rows = Vec::new();
    for f in frames {
        let n = f.frame.number;
        rows.extend(
            tracker
                .step(&f.frame)
                .iter()
                .map(|t| BoxRow::of_estimate(n, t)),
        );
    }
    (rows, tracker.stats().clone())
}

fn truth(frames: &[SimFrame]) -> Vec<BoxRow> {
    frames
        .iter()
        .flat_map(|f| f.truth.iter().map(|t| truth_row(f.frame.number, t)))
        .collect()
}

fn score(gt: &[BoxRow], est: &[BoxRow]) -> mot::MotScores {
    mot::evaluate(gt, est, Distance::Giou, Distance::Giou.default_threshold())
}

#[test]
fn informative_embeddings_bring_people_back_under_their_identity() {
    people_come_back_under_their_identity(&TrackerParams::default());
}

/// The same in the multi-hypothesis mode: its hypotheses learn the
/// appearance model from their unambiguous picks, and the tracks that
/// leave its best hypotheses are recognised when they come back.
#[test]
fn the_multi_mode_brings_people_back_by_appearance() {
    let params = TrackerParams {
        mode: track::tracker::params::Mode::Multi,
        ..TrackerParams::default()
    };
    people_come_back_under_their_identity(&params);
}

fn people_come_back_under_their_identity(params: &TrackerParams) {
    let boxes = absence_scene(None);
    let gt = truth(&boxes);
    let (rows, stats) = track_scene_with(&boxes, params);
    let without = score(&gt, &rows);
    assert_eq!(stats.tracks_reidentified_by_appearance, 0);
    let with = absence_scene(Some(3.0));
    // The embeddings come from streams of their own: the boxes are the same.
    for (a, b) in boxes.iter().zip(&with) {
        let strip = |f: &Frame| {
            let mut f = f.clone();
            f.views
                .iter_mut()
                .flatten()
                .flatten()
                .for_each(|d| d.embedding.clear());
            f
        };
        assert_eq!(a.frame, strip(&b.frame));
    }
    let (rows, stats) = track_scene_with(&with, params);
    let scores = score(&gt, &rows);
    eprintln!(
        "absence scene: without embeddings MOTA {:.2} IDF1 {:.2} ({} identities), with (S = 3) MOTA {:.2} IDF1 {:.2} ({} identities, {} re-identified by appearance)",
        without.mota, without.idf1, without.est_ids, scores.mota, scores.idf1, scores.est_ids,
        stats.tracks_reidentified_by_appearance
    );
    assert!(stats.appearance_informative, "{stats:?}");
    // Six people come back; most of them are recognised.
    assert!(stats.tracks_reidentified_by_appearance >= 4, "{stats:?}");
    // Every identity lost to the absence costs IDF1 without embeddings.
    assert!(
        scores.idf1 > without.idf1 + 10.0,
        "IDF1 {:.2} with embeddings, {:.2} without",
        scores.idf1,
        without.idf1
    );
    // Appearance also keeps the false boxes of the empty room off the
    // lost tracks: MOTA may gain, it must not lose.
    assert!(scores.mota >= without.mota - 0.5);
}

#[test]
fn embeddings_without_information_do_no_harm() {
    let boxes = absence_scene(None);
    let gt = truth(&boxes);
    let (rows, _) = track_scene(&boxes);
    let without = score(&gt, &rows);
    let (rows, stats) = track_scene(&absence_scene(Some(0.0)));
    let noise = score(&gt, &rows);
    eprintln!(
        "absence scene: IDF1 {:.2} without embeddings, {:.2} with S = 0 ({} same / {} different samples, informative {})",
        without.idf1, noise.idf1, stats.appearance_same_samples, stats.appearance_different_samples,
        stats.appearance_informative
    );
    assert_eq!(stats.tracks_reidentified_by_appearance, 0, "{stats:?}");
    assert!(
        noise.idf1 >= without.idf1 - 0.5,
        "IDF1 {:.2} with noise embeddings, {:.2} without",
        noise.idf1,
        without.idf1
    );
}

/// `configs/<seq>.toml` (outputs off) reading FairMOT's embeddings, or
/// `None` (skipped) without the shared recordings.
fn with_embeddings(seq: &str, test: &str) -> Option<Config> {
    let dir = paths::shared(&format!("data/cmc/{seq}/det_fairmot_reid"), test)?;
    let mut cfg =
        Config::load(&paths::root().join(format!("configs/{}.toml", seq.to_lowercase()))).unwrap();
    cfg.output = Default::default();
    cfg.detections.format = "deepsort".into();
    for (k, p) in cfg.detections.paths.iter_mut().enumerate() {
        *p = dir.join(format!("Cam_{}.npy", k + 1));
    }
    Some(cfg)
}

/// Runs `cfg`'s sequence, its embeddings shuffled between all boxes when
/// `shuffle`; scored against the ground truth.
fn run_recorded(cfg: &Config, seq: &str, shuffle: bool) -> mot::MotScores {
    let (cameras, mut frames) = track::app::source::load_sequence(cfg).unwrap();
    if shuffle {
        assert!(frames
            .iter()
            .flat_map(|f| f.views.iter().flatten().flatten())
            .all(|d| d.embedding.len() == 128));
        track::sim::shuffle_embeddings(&mut frames, 13);
    }
    let (rows, _) = pipeline::track_rows(cfg, cameras, frames).unwrap();
    let gt = mot::read_boxes(&paths::root().join(format!("../shared/data/cmc/{seq}/gt_world.txt")))
        .unwrap();
    score(&gt, &rows)
}

/// CMC1 and CMC2 with FairMOT's embeddings: the floors (CMC1 99.3 /
/// 99.6, CMC2 98.5 / 99.3, MOTA / IDF1) with today's results a few tenths
/// above them (CMC1 99.39 / 99.70, CMC2 99.04 / 99.52), and shuffled
/// embeddings within 0.5 IDF1 of the boxes alone.
#[test]
fn recorded_cmc_with_fairmot_embeddings() {
    for (seq, mota, idf1) in [("CMC1", 99.3, 99.6), ("CMC2", 98.5, 99.3)] {
        let test = "recorded_cmc_with_fairmot_embeddings";
        let Some(cfg) = with_embeddings(seq, test) else {
            return;
        };
        let real = run_recorded(&cfg, seq, false);
        assert!(
            real.mota >= mota && real.idf1 >= idf1,
            "{seq} with embeddings: MOTA {:.2}, IDF1 {:.2}",
            real.mota,
            real.idf1
        );
        let mut boxes_only =
            Config::load(&paths::root().join(format!("configs/{}.toml", seq.to_lowercase())))
                .unwrap();
        boxes_only.output = Default::default();
        let base = run_recorded(&boxes_only, seq, false);
        let shuffled = run_recorded(&cfg, seq, true);
        eprintln!(
            "{seq}: boxes only {:.2} / {:.2}, FairMOT embeddings {:.2} / {:.2}, shuffled {:.2} / {:.2} (MOTA / IDF1)",
            base.mota, base.idf1, real.mota, real.idf1, shuffled.mota, shuffled.idf1
        );
        assert!(
            shuffled.idf1 >= base.idf1 - 0.5,
            "{seq}: IDF1 {:.2} with shuffled embeddings, {:.2} without",
            shuffled.idf1,
            base.idf1
        );
    }
}
