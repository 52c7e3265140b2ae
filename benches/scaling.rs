//! Scaling of the per-frame cost with the number of people and cameras, on
//! simulated scenes (`sim::simulate` with `sim::ring_cameras`), with boxes
//! only and with BODY_25 keypoints.
//!
//! Grid: people 5, 10, 20, 50, 100, 200 x cameras 2, 4, 8, 16, 32 x
//! {boxes, body25}. The floor is a square of side `3 * sqrt(people)` m, so
//! every person has about 9 m^2 whatever the crowd size. Each point runs a
//! fresh tracker for 50 warm-up frames (so tracks exist), then times the
//! next `TRACK_BENCH_FRAMES` (default 300) steps one by one.
//!
//! This is a plain timing harness, not criterion: a tracker's state carries
//! from one frame to the next, so a point is one long run rather than many
//! repetitions of the same call, and a large point takes seconds per run;
//! criterion's repeated sampling would make the grid take hours. What comes
//! out is a markdown table and a least-squares fit of
//! `ln t = a + b ln people + c ln cameras` per keypoint setting: `b` and `c`
//! are the growth exponents.
//!
//! Frames are simulated lazily between timed steps (the largest points
//! would not fit in memory pre-generated); only `Tracker::step` is timed.
//!
//! Run:
//! - `cargo bench --bench scaling`: the default subset (people 5, 20, 50 x
//!   cameras 2, 8 x both keypoint settings), about a minute.
//! - `TRACK_BENCH_FULL=1 cargo bench --bench scaling`: the whole grid (long:
//!   the 200-people points take minutes each).
//! - `cargo bench --bench scaling -- 20p`: only points whose label contains
//!   `20p` (labels look like `20p_8c_body25`).
//! - Under `cargo test --benches` (no `--bench` flag) it runs one tiny point
//!   as a smoke test.

use std::hint::black_box;
use std::time::{Duration, Instant};

use nalgebra::{Matrix3, Vector3};
use track::app::config::TrackerParams;
use track::model::skeleton::Skeleton;
use track::sim::{ring_cameras, simulate, SimConfig};
use track::tracker::Tracker;

const PEOPLE: [usize; 6] = [5, 10, 20, 50, 100, 200];
const CAMERAS: [usize; 5] = [2, 4, 8, 16, 32];
const PEOPLE_SUBSET: [usize; 3] = [5, 20, 50];
const CAMERAS_SUBSET: [usize; 2] = [2, 8];
/// Frames run before timing starts, so the pool holds real tracks.
const WARM_UP: usize = 50;

/// One grid point.
#[derive(Debug, Clone, Copy)]
struct Point {
    people: usize,
    cameras: usize,
    keypoints: bool,
}

impl Point {
    fn label(&self) -> String {
        let kp = if self.keypoints { "body25" } else { "boxes" };
        format!("{}p_{}c_{kp}", self.people, self.cameras)
    }
}

/// What one point measured.
#[derive(Debug, Clone)]
struct Measured {
    point: Point,
    frames: usize,
    /// Mean time per step.
    mean: Duration,
    /// Median time per step: robust to the other engineers' jobs on the
    /// shared cores.
    median: Duration,
    /// Mean number of estimates output per timed frame.
    estimates: f64,
}

fn run_point(point: Point, frames: usize) -> Measured {
    let side = 3.0 * (point.people as f64).sqrt();
    let cams = ring_cameras(point.cameras, side, side);
    let cfg = SimConfig {
        people: point.people,
        frames: WARM_UP + frames,
        seed: 1,
        skeleton: point.keypoints.then(Skeleton::body25),
        area: [0.0, side, 0.0, side],
        ..SimConfig::default()
    };
    let params = TrackerParams {
        fps: cfg.fps,
        ..TrackerParams::default()
    };
    let mut tracker = Tracker::new(&params, 0.5, cams.clone(), None);
    let mut times = Vec::with_capacity(frames);
    let mut estimates = 0usize;
    for (k, sf) in simulate(&cams, &cfg).enumerate() {
        let t0 = Instant::now();
        let out = black_box(tracker.step(&sf.frame));
        let dt = t0.elapsed();
        if k >= WARM_UP {
            times.push(dt);
            estimates += out.len();
        }
    }
    let total: Duration = times.iter().sum();
    let n = times.len().max(1);
    times.sort_unstable();
    Measured {
        point,
        frames: times.len(),
        mean: total / n as u32,
        median: times.get(times.len() / 2).copied().unwrap_or_default(),
        estimates: estimates as f64 / n as f64,
    }
}

fn grid(full: bool) -> Vec<Point> {
    let (people, cameras): (&[usize], &[usize]) = if full {
        (&PEOPLE, &CAMERAS)
    } else {
        (&PEOPLE_SUBSET, &CAMERAS_SUBSET)
    };
    let mut out = Vec::new();
    for keypoints in [false, true] {
        for &p in people {
            for &c in cameras {
                out.push(Point {
                    people: p,
                    cameras: c,
                    keypoints,
                });
            }
        }
    }
    out
}

/// Least-squares fit of `ln t = a + b ln people + c ln cameras`, with `t`
/// picked from each row by `time`. An axis that does not vary over `rows`
/// (a filtered run) is left out of the fit and reported as `None`; `None`
/// overall when nothing can be fitted.
fn fit(
    rows: &[&Measured],
    time: impl Fn(&Measured) -> Duration,
) -> Option<(f64, Option<f64>, Option<f64>)> {
    let people_vary = rows
        .windows(2)
        .any(|w| w[0].point.people != w[1].point.people);
    let cameras_vary = rows
        .windows(2)
        .any(|w| w[0].point.cameras != w[1].point.cameras);
    if !people_vary && !cameras_vary {
        return None;
    }
    // Columns: intercept, then the axes that vary; unused ones are fixed to
    // an identity row so the 3x3 system stays regular.
    let mut ata = Matrix3::<f64>::zeros();
    let mut atb = Vector3::<f64>::zeros();
    for m in rows {
        let x = Vector3::new(
            1.0,
            if people_vary {
                (m.point.people as f64).ln()
            } else {
                0.0
            },
            if cameras_vary {
                (m.point.cameras as f64).ln()
            } else {
                0.0
            },
        );
        let y = time(m).as_secs_f64().ln();
        ata += x * x.transpose();
        atb += x * y;
    }
    for (k, vary) in [(1, people_vary), (2, cameras_vary)] {
        if !vary {
            ata[(k, k)] = 1.0;
        }
    }
    let coef = ata.cholesky()?.solve(&atb);
    Some((
        coef[0],
        people_vary.then_some(coef[1]),
        cameras_vary.then_some(coef[2]),
    ))
}

/// Which time of a [`Measured`] a fit uses.
type TimeOf = fn(&Measured) -> Duration;

fn print_table(results: &[Measured]) {
    println!();
    println!("| people | cameras | keypoints | frames | frames/s | us/frame (mean) | us/frame (median) | estimates/frame |");
    println!("|---:|---:|:---|---:|---:|---:|---:|---:|");
    for m in results {
        let us = m.mean.as_secs_f64() * 1e6;
        println!(
            "| {} | {} | {} | {} | {:.0} | {:.1} | {:.1} | {:.1} |",
            m.point.people,
            m.point.cameras,
            if m.point.keypoints { "body25" } else { "none" },
            m.frames,
            1e6 / us,
            us,
            m.median.as_secs_f64() * 1e6,
            m.estimates,
        );
    }
    println!();
    println!("Fit ln t = a + b ln(people) + c ln(cameras), t = seconds per frame:");
    println!();
    println!("| keypoints | t | points | b (people) | c (cameras) | t(10 people, 4 cameras) |");
    println!("|:---|:---|---:|---:|---:|---:|");
    for keypoints in [false, true] {
        let rows: Vec<&Measured> = results
            .iter()
            .filter(|m| m.point.keypoints == keypoints)
            .collect();
        let name = if keypoints { "body25" } else { "none" };
        // The median is reported beside the mean because the mean also
        // carries other users' load on the shared cores.
        let stats: [(&str, TimeOf); 2] = [("mean", |m| m.mean), ("median", |m| m.median)];
        for (stat, time) in stats {
            match fit(&rows, time) {
                Some((a, b, c)) => {
                    let show = |e: Option<f64>| e.map_or("-".to_string(), |e| format!("{e:.2}"));
                    // Only meaningful when both axes were fitted.
                    let t10_4 = match (b, c) {
                        (Some(b), Some(c)) => {
                            format!("{:.1} us", (a + b * 10f64.ln() + c * 4f64.ln()).exp() * 1e6)
                        }
                        _ => "-".to_string(),
                    };
                    println!(
                        "| {name} | {stat} | {} | {} | {} | {t10_4} |",
                        rows.len(),
                        show(b),
                        show(c)
                    );
                }
                None => println!("| {name} | {stat} | {} | - | - | - |", rows.len()),
            }
        }
    }
}

fn env_usize(key: &str) -> Option<usize> {
    std::env::var(key).ok()?.parse().ok()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `cargo bench` passes `--bench`; `cargo test --benches` does not, and
    // then one tiny point checks that the harness works.
    if !args.iter().any(|a| a == "--bench") {
        let m = run_point(
            Point {
                people: 5,
                cameras: 2,
                keypoints: true,
            },
            10,
        );
        assert_eq!(m.frames, 10);
        println!("scaling: smoke test ok ({})", m.point.label());
        return;
    }
    let filter = args.iter().find(|a| !a.starts_with('-')).cloned();
    let full = std::env::var("TRACK_BENCH_FULL").is_ok_and(|v| v == "1");
    let frames = env_usize("TRACK_BENCH_FRAMES").unwrap_or(300);
    let points: Vec<Point> = grid(full)
        .into_iter()
        .filter(|p| filter.as_deref().is_none_or(|f| p.label().contains(f)))
        .collect();
    println!(
        "scaling: {} points ({}), {WARM_UP} warm-up + {frames} timed frames each",
        points.len(),
        if full {
            "full grid"
        } else {
            "subset; TRACK_BENCH_FULL=1 for all"
        },
    );
    let mut results = Vec::new();
    for p in points {
        let t0 = Instant::now();
        let m = run_point(p, frames);
        println!(
            "{:<18} {:>10.1} us/frame  {:>8.0} frames/s  ({:.1} s with simulation)",
            p.label(),
            m.mean.as_secs_f64() * 1e6,
            1.0 / m.mean.as_secs_f64(),
            t0.elapsed().as_secs_f64()
        );
        results.push(m);
    }
    print_table(&results);
}
