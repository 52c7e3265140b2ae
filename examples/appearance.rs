//! Appearance embeddings on the recorded sequences: each CMC sequence
//! tracked from FairMOT's boxes without embeddings, with FairMOT's
//! re-identification embeddings (`det_fairmot_reid/*.npy`, deep_sort layout)
//! and with the same embeddings shuffled between the boxes (what embeddings
//! that carry no information look like).
//!
//! ```sh
//! cargo run --release --example appearance [-- --out docs/appearance.md]
//! ```
//!
//! Scores: CLEAR MOT and IDF1 with `0.5 * (1 - GIoU)`, threshold 0.5, against
//! `gt_world.txt` where the sequence has one (CMC1, CMC2); identities started
//! and re-identifications for all. Inputs are read from `../shared/data`.
//!
//! Then simulated scenes (4 ring cameras around 6 x 6 m) with embeddings of
//! several separabilities: six people who all leave for 8 s and come back,
//! and a crowd of 15 with noisy boxes.

mod common;

use std::fmt::Write as _;
use std::path::PathBuf;

use common::{load_sequence, root};

use track::app::config::Config;
use track::app::demo::truth_row;
use track::app::pipeline;
use track::eval::mot::{self, BoxRow, Distance};
use track::sim::{ring_cameras, simulate, SimConfig};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Seed of the shuffle.
const SHUFFLE_SEED: u64 = 13;

/// What the boxes carry.
#[derive(Clone, Copy, PartialEq)]
enum Input {
    Boxes,
    Embeddings,
    Shuffled,
}

impl Input {
    fn label(self) -> &'static str {
        match self {
            Input::Boxes => "boxes only",
            Input::Embeddings => "FairMOT embeddings",
            Input::Shuffled => "embeddings shuffled",
        }
    }
}

/// `configs/<seq>.toml`, outputs off, reading the embeddings' `.npy` files
/// for `Embeddings` and `Shuffled`.
fn config(seq: &str, input: Input) -> Res<Config> {
    let mut cfg = Config::load(&root().join(format!("configs/{}.toml", seq.to_lowercase())))?;
    cfg.output = Default::default();
    if input != Input::Boxes {
        cfg.detections.format = "deepsort".into();
        for (k, p) in cfg.detections.paths.iter_mut().enumerate() {
            *p = root().join(format!(
                "../shared/data/cmc/{seq}/det_fairmot_reid/Cam_{}.npy",
                k + 1
            ));
        }
    }
    Ok(cfg)
}

struct Outcome {
    rows: Vec<BoxRow>,
    started: usize,
    reidentified: usize,
    by_appearance: usize,
}

fn run(seq: &str, input: Input) -> Res<Outcome> {
    let cfg = config(seq, input)?;
    let (cameras, mut frames) = load_sequence(&cfg)?;
    if input == Input::Shuffled {
        track::sim::shuffle_embeddings(&mut frames, SHUFFLE_SEED);
    }
    let (rows, summary) = pipeline::track_rows(&cfg, cameras, frames)?;
    Ok(Outcome {
        rows,
        started: summary.stats.tracks_started,
        reidentified: summary.stats.tracks_reidentified,
        by_appearance: summary.stats.tracks_reidentified_by_appearance,
    })
}

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = match args.as_slice() {
        [] => None,
        [flag, path] if flag == "--out" => Some(PathBuf::from(path)),
        _ => return Err("usage: appearance [--out FILE]".into()),
    };
    let mut md = String::from(
        "| sequence | input | MOTA % | IDF1 % | IDs | FP | FN | identities | re-identified (appearance) |\n\
         |---|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for seq in ["CMC1", "CMC2", "CMC3", "CMC4", "CMC5"] {
        let gt_path = root().join(format!("../shared/data/cmc/{seq}/gt_world.txt"));
        let gt = gt_path
            .exists()
            .then(|| mot::read_boxes(&gt_path))
            .transpose()?;
        for input in [Input::Boxes, Input::Embeddings, Input::Shuffled] {
            let o = run(seq, input)?;
            let scores = gt.as_ref().map(|gt| {
                let d = Distance::Giou;
                mot::evaluate(gt, &o.rows, d, d.default_threshold())
            });
            let cells = match &scores {
                Some(s) => format!(
                    "{:.2} | {:.2} | {} | {} | {}",
                    s.mota, s.idf1, s.ids, s.fp, s.fn_
                ),
                None => "- | - | - | - | -".into(),
            };
            writeln!(
                md,
                "| {seq} | {} | {cells} | {} | {} ({}) |",
                input.label(),
                o.started,
                o.reidentified,
                o.by_appearance
            )?;
        }
    }
    md.push_str(&simulated()?);
    print!("{md}");
    if let Some(out) = out {
        std::fs::write(out, md)?;
    }
    Ok(())
}

/// The simulated scenes at several separabilities, as a markdown table.
fn simulated() -> Res<String> {
    let mut md = String::from(
        "\n| scene | embeddings | MOTA % | IDF1 % | IDs | identities | re-identified by appearance |\n\
         |---|---|---:|---:|---:|---:|---:|\n",
    );
    let absence = SimConfig {
        people: 6,
        frames: 500,
        seed: 3,
        absent: Some((201, 400)),
        ..SimConfig::default()
    };
    let crowd = SimConfig {
        people: 15,
        frames: 500,
        seed: 5,
        box_noise: 8.0,
        miss: 0.2,
        ..SimConfig::default()
    };
    for (name, cfg) in [
        ("6 people, all away frames 201-400", absence),
        ("15 people, box noise 8 px, 20 % missed", crowd),
    ] {
        for s in [None, Some(0.0), Some(0.5), Some(1.0), Some(2.0), Some(3.0)] {
            let cfg = SimConfig {
                embeddings: if s.is_some() { 32 } else { 0 },
                separability: s.unwrap_or(0.0),
                ..cfg.clone()
            };
            let cameras = ring_cameras(4, 6.0, 6.0);
            let mut tracker =
                track::Tracker::new(&track::TrackerParams::default(), 0.5, cameras.clone(), None);
            let (mut gt, mut est) = (Vec::new(), Vec::new());
            for f in simulate(&cameras, &cfg) {
                let n = f.frame.number;
                gt.extend(f.truth.iter().map(|t| truth_row(n, t)));
                est.extend(
                    tracker
                        .step(&f.frame)
                        .iter()
                        .map(|t| BoxRow::of_estimate(n, t)),
                );
            }
            let d = Distance::Giou;
            let sc = mot::evaluate(&gt, &est, d, d.default_threshold());
            let label = s.map_or("none".to_string(), |s| format!("32-D, separability {s}"));
            writeln!(
                md,
                "| {name} | {label} | {:.2} | {:.2} | {} | {} | {} |",
                sc.mota,
                sc.idf1,
                sc.ids,
                sc.est_ids,
                tracker.stats().tracks_reidentified_by_appearance
            )?;
        }
    }
    Ok(md)
}
