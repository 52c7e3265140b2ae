//! The robustness experiments of the method's paper, on the library's public
//! API only:
//!
//! - `miss`: delete 20%, 30% and 50% of the detections of every camera at
//!   random (5 seeds each, plus the untouched input) on Shelf (PCP, MPJPE)
//!   and on a simulated scene (MOTA, IDF1, OSPA(2), MPJPE);
//! - `reconfig`: switch cameras off on CMC1 and CMC2 with the paper's
//!   five-part schedule and compare with the all-cameras run (MOTA, IDF1,
//!   OSPA(2), and an OSPA(2)-over-time chart).
//!
//! ```sh
//! cargo run --release --example robustness -- miss [--out docs/robustness]
//! cargo run --release --example robustness -- reconfig [--out docs/robustness]
//! cargo run --release --example robustness -- all
//! ```
//!
//! Each experiment prints markdown tables and writes them to
//! `OUT/<experiment>.md` (charts as `OUT/*.svg`). The real sequences are read
//! from `../shared/data` beside the project, as the configs say.

mod common;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use common::{load_sequence, machine, root};
use std::time::Instant;

use track::app::config::{CameraOff, Config, KeypointSpec};
use track::app::demo::truth_row;
use track::app::pipeline::{self, RunOptions};
use track::eval::mot::{self, BoxRow, Distance};
use track::eval::pose::{self, JointSet, PoseRow};
use track::sim::{self, rng::Rng};
use track::{Camera, Frame, TrackEstimate};

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Shares of detections deleted (besides 0, which is run once).
const RATES: [f64; 3] = [0.2, 0.3, 0.5];
/// Seeds of the deletions at each rate.
const SEEDS: [u64; 5] = [1, 2, 3, 4, 5];
/// Seed that picks the camera left out in the "3 random cameras" part.
const RECONFIG_SEED: u64 = 2024;
/// OSPA(2) window of the charts, frames.
const OSPA_WINDOW: usize = 10;

fn main() -> Res<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut experiment = None;
    let mut out = root().join("docs/robustness");
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--out" => out = PathBuf::from(it.next().ok_or("--out needs a folder")?),
            "-h" | "--help" => {
                println!("usage: robustness <miss|reconfig|all> [--out DIR]");
                return Ok(());
            }
            e if experiment.is_none() && !e.starts_with('-') => experiment = Some(e.to_string()),
            other => return Err(format!("unexpected argument `{other}`").into()),
        }
    }
    let experiment = experiment.ok_or("usage: robustness <miss|reconfig|all> [--out DIR]")?;
    let which: Vec<&str> = match experiment.as_str() {
        "all" => vec!["miss", "reconfig"],
        "miss" => vec!["miss"],
        "reconfig" => vec!["reconfig"],
        other => return Err(format!("unknown experiment `{other}` (miss, reconfig, all)").into()),
    };
    std::fs::create_dir_all(&out)?;
    for name in which {
        let start = Instant::now();
        let body = match name {
            "miss" => miss()?,
            _ => reconfig(&out)?,
        };
        let text = format!(
            "<!-- written by `cargo run --release --example robustness -- {name}` -->\n\
             Machine: {}; {:.1} s wall-clock for this experiment.\n\n{body}",
            machine(),
            start.elapsed().as_secs_f64()
        );
        println!("{text}");
        std::fs::write(out.join(format!("{name}.md")), text)?;
    }
    Ok(())
}

/// A config from `configs/`, with its output files switched off.
fn load_config(name: &str) -> Res<Config> {
    let mut cfg = Config::load(&root().join("configs").join(name))?;
    cfg.output = Default::default();
    Ok(cfg)
}

/// Every frame's estimates of one tracker run.
type Estimates = Vec<(i64, Vec<TrackEstimate>)>;

/// Tracks `frames` with `cfg` through the batch loop (camera-off schedule,
/// undistortion and keypoint checks included).
fn track(cfg: &Config, cameras: &[Camera], frames: Vec<Frame>) -> Res<Estimates> {
    let mut est = Vec::with_capacity(frames.len());
    pipeline::track_frames(
        cfg,
        cameras.to_vec(),
        frames.into_iter().map(Ok),
        &cfg.source,
        &RunOptions::default(),
        |n, tracks| est.push((n, tracks.to_vec())),
    )?;
    Ok(est)
}

fn boxes(est: &Estimates) -> Vec<BoxRow> {
    est.iter()
        .flat_map(|(n, tracks)| tracks.iter().map(move |t| BoxRow::of_estimate(*n, t)))
        .collect()
}

fn poses(est: &Estimates) -> Vec<PoseRow> {
    est.iter()
        .flat_map(|(n, tracks)| {
            tracks.iter().flat_map(move |t| {
                t.keypoints
                    .iter()
                    .enumerate()
                    .map(move |(j, joint)| PoseRow {
                        frame: *n,
                        id: t.id,
                        joint: j,
                        position: joint.map(|(p, _)| p),
                        observed: joint.is_some_and(|(_, o)| o),
                    })
            })
        })
        .collect()
}

/// `frames` with the share `rate` of each camera's detections deleted: the
/// detections of a camera over the whole sequence are shuffled with
/// `Rng::stream(seed, camera)` and the first `round(rate * n)` dropped.
/// Returns the frames and the number of detections deleted.
fn delete_detections(frames: &[Frame], rate: f64, seed: u64) -> (Vec<Frame>, usize) {
    let mut out = frames.to_vec();
    let cameras = out.iter().map(|f| f.views.len()).max().unwrap_or(0);
    let mut deleted = 0;
    for c in 0..cameras {
        let mut all: Vec<(usize, usize)> = out
            .iter()
            .enumerate()
            .flat_map(|(k, f)| {
                let n = f.views.get(c).and_then(|v| v.as_ref()).map_or(0, Vec::len);
                (0..n).map(move |d| (k, d))
            })
            .collect();
        Rng::stream(seed, c as u64).shuffle(&mut all);
        let n = (rate * all.len() as f64).round() as usize;
        let mut drop: Vec<Vec<bool>> = out
            .iter()
            .map(|f| {
                let n = f.views.get(c).and_then(|v| v.as_ref()).map_or(0, Vec::len);
                vec![false; n]
            })
            .collect();
        for &(k, d) in &all[..n] {
            drop[k][d] = true;
        }
        for (f, flags) in out.iter_mut().zip(&drop) {
            if let Some(Some(dets)) = f.views.get_mut(c) {
                let mut flag = flags.iter();
                dets.retain(|_| !flag.next().copied().unwrap_or(false));
            }
        }
        deleted += n;
    }
    (out, deleted)
}

/// Mean and sample standard deviation (0 for a single value).
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// `mean ± std` of `v` with `d` decimals; a single run shows its value only.
fn cell(v: &[f64], d: usize) -> String {
    let (m, s) = mean_std(v);
    if v.len() == 1 {
        format!("{m:.d$}")
    } else {
        format!("{m:.d$} ± {s:.d$}")
    }
}

/// The rates of the ablation with the seeds of each: 0 once, the rest 5 times.
fn ablation() -> Vec<(f64, Vec<u64>)> {
    std::iter::once((0.0, vec![0]))
        .chain(RATES.iter().map(|&r| (r, SEEDS.to_vec())))
        .collect()
}

fn miss() -> Res<String> {
    let mut md = String::new();
    writeln!(
        md,
        "Deleted at random: the given share of each camera's detections over the \
         whole sequence (`Rng::stream(seed, camera)`, seeds {SEEDS:?}); cells are \
         mean ± sample standard deviation over the seeds.\n"
    )?;
    md += &miss_shelf()?;
    md += &miss_sim()?;
    Ok(md)
}

fn miss_shelf() -> Res<String> {
    let cfg = load_config("shelf.toml")?;
    let (cameras, frames) = load_sequence(&cfg)?;
    let gt = pose::read_poses(&root().join("../shared/data/shelf/gt_pose3d.csv"))?;
    let mut md = String::new();
    writeln!(
        md,
        "### Shelf (`configs/shelf.toml`, 5 cameras, OpenPose BODY_25, frames 300-600)\n\n\
         Shelf protocol (`eval::pose::evaluate_shelf`, `JointSet::Body25`): PCP of actors \
         0-2 and their average; MPJPE over the actor-frames whose closest estimate is \
         within 500 mm.\n"
    )?;
    writeln!(
        md,
        "| deleted | runs | PCP avg % | PCP actor 0 | PCP actor 1 | PCP actor 2 | MPJPE mm | MPJPE 0 | MPJPE 1 | MPJPE 2 | tracks output |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (rate, seeds) in ablation() {
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 9];
        for &seed in &seeds {
            let (input, _) = delete_detections(&frames, rate, seed);
            let est = track(&cfg, &cameras, input)?;
            let s = pose::evaluate_shelf(&gt, &poses(&est), JointSet::Body25);
            let started = est
                .iter()
                .flat_map(|(_, t)| t.iter().map(|e| e.id))
                .collect::<std::collections::BTreeSet<_>>()
                .len() as f64;
            let vals = [
                s.pcp_average,
                s.pcp_per_actor["0"],
                s.pcp_per_actor["1"],
                s.pcp_per_actor["2"],
                s.mpjpe_mm,
                s.mpjpe_mm_per_actor["0"],
                s.mpjpe_mm_per_actor["1"],
                s.mpjpe_mm_per_actor["2"],
                started,
            ];
            for (c, v) in cols.iter_mut().zip(vals) {
                c.push(v);
            }
        }
        let d = [2, 2, 2, 2, 1, 1, 1, 1, 1];
        let cells: Vec<String> = cols.iter().zip(d).map(|(c, d)| cell(c, d)).collect();
        writeln!(
            md,
            "| {:.0}% | {} | {} |",
            100.0 * rate,
            seeds.len(),
            cells.join(" | ")
        )?;
    }
    md.push('\n');
    Ok(md)
}

/// Mean per-joint error (mm) of the closest estimate to each true person in
/// each frame, over the person-frames whose closest estimate is within
/// 500 mm (as the Shelf protocol gates MPJPE); with the share of
/// person-frames that had one.
fn sim_mpjpe(truth: &[(i64, Vec<sim::Truth>)], est: &Estimates) -> (f64, f64) {
    let (mut sum, mut n, mut all) = (0.0, 0usize, 0usize);
    for ((_, people), (_, tracks)) in truth.iter().zip(est) {
        for person in people {
            all += 1;
            let best = tracks
                .iter()
                .filter(|t| t.keypoints.len() == person.joints.len() && !person.joints.is_empty())
                .map(|t| {
                    // Joints written as missing are left out of the mean.
                    let errors: Vec<f64> = t
                        .keypoints
                        .iter()
                        .zip(&person.joints)
                        .filter_map(|(k, q)| {
                            let (p, _) = k.as_ref()?;
                            Some(
                                ((p[0] - q[0]).powi(2)
                                    + (p[1] - q[1]).powi(2)
                                    + (p[2] - q[2]).powi(2))
                                .sqrt(),
                            )
                        })
                        .collect();
                    if errors.is_empty() {
                        f64::INFINITY
                    } else {
                        errors.iter().sum::<f64>() / errors.len() as f64
                    }
                })
                .fold(f64::INFINITY, f64::min);
            if best <= 0.5 {
                sum += best;
                n += 1;
            }
        }
    }
    (
        if n == 0 {
            f64::NAN
        } else {
            1000.0 * sum / n as f64
        },
        100.0 * n as f64 / all.max(1) as f64,
    )
}

fn miss_sim() -> Res<String> {
    let overrides: Vec<String> = [
        "simulation.people=6",
        "simulation.frames=600",
        "simulation.keypoints=body25",
        "simulation.ring=4",
        "simulation.seed=1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let mut cfg = track::app::demo::default_config(&overrides)?;
    let simc = cfg
        .simulation
        .clone()
        .ok_or("demo config without [simulation]")?;
    let cameras = track::app::source::cameras(&cfg)?;
    let sc = track::app::source::sim_config(&simc, cfg.tracker.fps);
    let mut frames = Vec::new();
    let mut truth = Vec::new();
    for sf in sim::simulate(&cameras, &sc) {
        truth.push((sf.frame.number, sf.truth));
        frames.push(sf.frame);
    }
    let gt: Vec<BoxRow> = truth
        .iter()
        .flat_map(|(n, people)| people.iter().map(move |t| truth_row(*n, t)))
        .collect();
    // The frames are generated here, so the tracker runs them as file
    // input: the simulation section goes, the keypoint convention stays.
    cfg.simulation = None;
    cfg.detections.keypoints = KeypointSpec::Named(simc.keypoints.clone());
    let mut md = String::new();
    writeln!(
        md,
        "### Simulated scene (`sim::simulate`)\n\n\
         {} people, {} frames at {} fps, a ring of {} 1920x1080 cameras around an \
         {} x {} m area (`sim::ring_cameras`), BODY_25 keypoints, scene seed {}. The \
         simulated detector already misses {:.0}% of visible people and adds {} \
         false boxes per camera and frame (box noise {} px, keypoint noise {} px); \
         the deletions come on top. Scores against the simulator's truth: CLEAR MOT, \
         IDF1 and OSPA(2) with `0.5 * (1 - GIoU)`, threshold 0.5, cut-off 1 \
         (`eval::mot::evaluate`); MPJPE over the 25 joints of the closest estimate \
         within 500 mm, with the share of person-frames that had one.\n",
        simc.people,
        simc.frames,
        cfg.tracker.fps,
        cameras.len(),
        simc.area[0],
        simc.area[1],
        simc.seed,
        100.0 * simc.miss,
        simc.false_positives,
        simc.box_noise,
        simc.keypoint_noise,
    )?;
    writeln!(
        md,
        "| deleted | runs | MOTA % | IDF1 % | OSPA(2) | FP | FN | IDs | tracks | MPJPE mm | posed % |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    for (rate, seeds) in ablation() {
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); 9];
        for &seed in &seeds {
            let (input, _) = delete_detections(&frames, rate, seed);
            let est = track(&cfg, &cameras, input)?;
            let s = mot::evaluate(
                &gt,
                &boxes(&est),
                Distance::Giou,
                Distance::Giou.default_threshold(),
            );
            let (mpjpe, posed) = sim_mpjpe(&truth, &est);
            let vals = [
                s.mota,
                s.idf1,
                s.ospa2,
                s.fp as f64,
                s.fn_ as f64,
                s.ids as f64,
                s.est_ids as f64,
                mpjpe,
                posed,
            ];
            for (c, v) in cols.iter_mut().zip(vals) {
                c.push(v);
            }
        }
        let d = [2, 2, 3, 1, 1, 1, 1, 1, 2];
        let cells: Vec<String> = cols.iter().zip(d).map(|(c, d)| cell(c, d)).collect();
        writeln!(
            md,
            "| {:.0}% | {} | {} |",
            100.0 * rate,
            seeds.len(),
            cells.join(" | ")
        )?;
    }
    md.push('\n');
    Ok(md)
}

/// The paper's schedule: which cameras (0-based) are on in each fifth; the
/// third part's cameras are drawn per frame (`None` here).
fn schedule() -> [Option<Vec<usize>>; 5] {
    [
        Some(vec![0, 1, 2, 3]),
        Some(vec![1, 2, 3]),
        None,
        Some(vec![0, 2]),
        Some(vec![1, 3]),
    ]
}

/// Cameras on in a part, for the tables.
fn part_label(on: &Option<Vec<usize>>) -> String {
    on.as_ref()
        .map_or_else(|| "3 of 4, drawn per frame".to_string(), |c| names(c))
}

/// Cameras as 1-based numbers, `1, 3`.
fn names(cams: &[usize]) -> String {
    cams.iter()
        .map(|c| (c + 1).to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

fn reconfig(out: &Path) -> Res<String> {
    let mut md = String::new();
    let mut rng = Rng::new(RECONFIG_SEED);
    writeln!(
        md,
        "Each sequence is cut into five equal parts of its detection frames; the \
         cameras on in each part follow the paper: all 4; cameras 2-4; 3 random \
         cameras (in every frame of the part one camera, drawn with \
         `Rng::new({RECONFIG_SEED}).below(4)`, is off; the draws continue from CMC1 \
         into CMC2); cameras 1 and 3; cameras 2 and 4. The others are switched off with `[[camera_off]]` entries \
         (`Config::camera_off`), applied by the batch loop. Scores: CLEAR MOT, IDF1 \
         and OSPA(2) with `0.5 * (1 - GIoU)`, threshold 0.5, cut-off 1, against \
         `gt_world.txt`.\n"
    )?;
    let mut whole = String::from(
        "| sequence | run | MOTA % | IDF1 % | OSPA(2) | FP | FN | IDs | tracks |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut parts_md = String::from(
        "| sequence | part | frames | cameras on | MOTA % baseline | MOTA % reconf. | IDF1 % baseline | IDF1 % reconf. | OSPA(2) baseline | OSPA(2) reconf. |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for seq in ["CMC1", "CMC2"] {
        let cfg = load_config(&format!("{}.toml", seq.to_lowercase()))?;
        let (cameras, frames) = load_sequence(&cfg)?;
        if cameras.len() != 4 {
            return Err(format!("{seq}: expected 4 cameras, got {}", cameras.len()).into());
        }
        let gt = mot::read_boxes(&root().join(format!("../shared/data/cmc/{seq}/gt_world.txt")))?;
        let numbers: Vec<i64> = frames.iter().map(|f| f.number).collect();
        let n = numbers.len();
        let bounds: Vec<(i64, i64)> = (0..5)
            .map(|k| (numbers[k * n / 5], numbers[(k + 1) * n / 5 - 1]))
            .collect();
        let on = schedule();
        let mut off = Vec::new();
        let mut random_offs = [0usize; 4];
        for (&(from, to), on) in bounds.iter().zip(&on) {
            match on {
                Some(on) => off.extend((0..4).filter(|c| !on.contains(c)).map(|c| (c, from, to))),
                None => {
                    for f in numbers.iter().filter(|&&f| (from..=to).contains(&f)) {
                        let c = rng.below(4);
                        random_offs[c] += 1;
                        off.push((c, *f, *f));
                    }
                }
            }
        }
        let mut off_cfg = cfg.clone();
        off_cfg.camera_off = off
            .iter()
            .map(|&(c, from, to)| CameraOff {
                camera: cameras[c].name.clone(),
                from,
                to,
            })
            .collect();
        let base = boxes(&track(&cfg, &cameras, frames.clone())?);
        let reco = boxes(&track(&off_cfg, &cameras, frames)?);
        let score = |est: &[BoxRow], range: Option<(i64, i64)>| {
            let keep = |r: &&BoxRow| range.is_none_or(|(a, b)| (a..=b).contains(&r.frame));
            let g: Vec<BoxRow> = gt.iter().filter(keep).copied().collect();
            let e: Vec<BoxRow> = est.iter().filter(keep).copied().collect();
            mot::evaluate(&g, &e, Distance::Giou, Distance::Giou.default_threshold())
        };
        for (label, est) in [("all 4 cameras (baseline)", &base), ("reconfigured", &reco)] {
            let s = score(est, None);
            writeln!(
                whole,
                "| {seq} | {label} | {:.2} | {:.2} | {:.3} | {} | {} | {} | {} |",
                s.mota, s.idf1, s.ospa2, s.fp, s.fn_, s.ids, s.est_ids
            )?;
        }
        for (k, (&(from, to), on)) in bounds.iter().zip(&on).enumerate() {
            let (b, r) = (
                score(&base, Some((from, to))),
                score(&reco, Some((from, to))),
            );
            writeln!(
                parts_md,
                "| {seq} | {} | {from}-{to} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} |",
                k + 1,
                part_label(on),
                b.mota,
                r.mota,
                b.idf1,
                r.idf1,
                b.ospa2,
                r.ospa2
            )?;
        }
        let series = vec![
            (
                "all 4 cameras".to_string(),
                mot::ospa2_per_frame(&gt, &base, Distance::Giou, mot::OSPA_CUTOFF, OSPA_WINDOW),
            ),
            (
                "reconfigured".to_string(),
                mot::ospa2_per_frame(&gt, &reco, Distance::Giou, mot::OSPA_CUTOFF, OSPA_WINDOW),
            ),
        ];
        let marks: Vec<i64> = bounds.iter().skip(1).map(|b| b.0).collect();
        let svg = track::app::plot::lines_svg(
            &format!(
                "{seq}: OSPA(2) over a {OSPA_WINDOW}-frame window; cameras on per part: {}",
                on.iter()
                    .map(|c| c
                        .as_ref()
                        .map_or("3 random".into(), |c| names(c).replace(", ", "")))
                    .collect::<Vec<_>>()
                    .join(" | ")
            ),
            "OSPA(2), GIoU distance, cut-off 1",
            &series,
            &marks,
            1.0,
        )?;
        let file = out.join(format!("reconfig_{}_ospa.svg", seq.to_lowercase()));
        std::fs::write(&file, svg)?;
        writeln!(
            md,
            "- {seq}: {n} frames {}-{}; in part 3 the camera off was camera 1, 2, 3, 4 \
             in {:?} frames; chart `{}`.",
            numbers[0],
            numbers[n - 1],
            random_offs,
            file.file_name().unwrap_or_default().to_string_lossy()
        )?;
    }
    writeln!(
        md,
        "\nWhole sequence:\n\n{whole}\nPer part (each part scored alone, so \
         an identity switch at a part boundary is not counted):\n\n{parts_md}"
    )?;
    Ok(md)
}
