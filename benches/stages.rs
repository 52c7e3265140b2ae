//! Stage micro-benchmarks: the pieces a tracker step is made of, each on
//! realistic inputs, so a change to one stage shows up here before it is
//! diluted in a whole-sequence number.
//!
//! - `box_innovation`: unscented transform of one track's 9-D kinematic
//!   block through the box projection of one camera (19 sigma points).
//! - `update_keypoint`: one keypoint's 6-D UKF update from one 2D point.
//! - `predict_kin`: one track's kinematic prediction (for scale).
//! - `lap/solve/RxC`: the assignment on random `R x C` cost matrices, through
//!   the allocating [`lap::solve`] the tracker calls today, and the reusable
//!   [`lap::Solver`] next to it.
//! - `associate`: one camera's whole association (gates, innovations, LAP).
//! - `step/*`: one whole [`Tracker::step`] on a simulated frame, at steady
//!   state (tracks exist).
//!
//! Run: `cargo bench --bench stages` (add `-- --measurement-time 1` while
//! developing, or a filter such as `-- lap`).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use nalgebra::{Matrix2, Vector2, Vector3};
use track::app::config::TrackerParams;
use track::model::frame::Frame;
use track::model::skeleton::Skeleton;
use track::numeric::lap;
use track::sim::rng::Rng;
use track::sim::{ring_cameras, simulate, SimConfig};
use track::tracker::associate::{associate, box_innovation, candidates, AssocParams, AssocScratch};
use track::tracker::birth::BirthPrior;
use track::tracker::measurement::BoxSigmaPoints;
use track::tracker::motion::MotionModel;
use track::tracker::state::{Gaussian, Keypoint, KpMatrix, KpVector, Track, KIN_DIM, KP_DIM};
use track::tracker::ukf::{UtParams, Weights};
use track::tracker::Tracker;
use track::Camera;

/// The tracker's defaults, so the stages see the same noise and gates.
fn params() -> TrackerParams {
    TrackerParams::default()
}

fn assoc_params(p: &TrackerParams) -> AssocParams {
    p.assoc_params()
}

fn ut(p: &TrackerParams) -> UtParams {
    p.ut_params()
}

fn motion(p: &TrackerParams) -> MotionModel {
    MotionModel::new(&p.motion_noise(), 1.0 / p.fps)
}

/// A freshly born track at `(x, y)`, predicted one frame: the covariance is
/// then full (velocity coupled to position), as in the steady state.
fn track_at(p: &TrackerParams, x: f64, y: f64) -> Track {
    let prior = BirthPrior {
        half: p.birth_half,
        pos_std: p.birth_pos_std,
        vel_std: p.birth_vel_std,
        shape_std: p.birth_shape_std,
    };
    let mut kin = prior.kinematics(Vector2::new(x, y));
    motion(p).predict_kin(&mut kin);
    Track {
        id: 1,
        kin,
        keypoints: Vec::new(),
        born: 1,
        misses: 0,
        hits: 1,
        appearance: Default::default(),
    }
}

/// A 6 x 6 m scene seen by four ring cameras.
fn scene_cameras() -> Vec<Camera> {
    ring_cameras(4, 6.0, 6.0)
}

fn stage_ukf(c: &mut Criterion) {
    let p = params();
    let cams = scene_cameras();
    let kin_w = Weights::new(KIN_DIM, &ut(&p));
    let kp_w = Weights::new(KP_DIM, &ut(&p));
    let ap = assoc_params(&p);
    let track = track_at(&p, 3.0, 3.0);
    let mut g = c.benchmark_group("stage");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));

    g.bench_function("box_innovation", |b| {
        b.iter(|| box_innovation(black_box(&track.kin), &cams[0], &kin_w, &ap).unwrap())
    });

    // A wrist-height joint near the person, 5 cm std, with a measurement a
    // few pixels off its projection so the gate passes and the update runs.
    let point = Vector3::new(3.1, 2.9, 1.1);
    let mut mean = KpVector::zeros();
    mean.fixed_rows_mut::<3>(0).copy_from(&point);
    let mut diag = KpVector::repeat(0.05 * 0.05);
    diag.fixed_rows_mut::<3>(3).fill(0.5 * 0.5);
    let kp = Keypoint {
        state: Gaussian {
            mean,
            cov: KpMatrix::from_diagonal(&diag),
        },
        observed: false,
        measured: false,
        seen: Vec::new(),
    };
    let z = cams[0].project(&point).unwrap() + Vector2::new(3.0, -2.0);
    let r = Matrix2::identity() * (p.keypoint_std * p.keypoint_std);
    g.bench_function("update_keypoint", |b| {
        b.iter_batched_ref(
            || kp.clone(),
            |k| {
                assert!(track::tracker::update::update_keypoint(
                    k, &cams[0], z, &r, &kp_w, 13.8
                ))
            },
            criterion::BatchSize::SmallInput,
        )
    });

    let m = motion(&p);
    g.bench_function("predict_kin", |b| {
        b.iter_batched_ref(
            || track.kin.clone(),
            |k| m.predict_kin(k),
            criterion::BatchSize::SmallInput,
        )
    });
    g.finish();
}

/// Uniform costs in [0, 1) with about 30 % infeasible pairs, as gating
/// leaves in a crowded camera.
fn random_costs(rows: usize, cols: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    (0..rows * cols)
        .map(|_| {
            if rng.chance(0.3) {
                f64::INFINITY
            } else {
                rng.uniform()
            }
        })
        .collect()
}

fn stage_lap(c: &mut Criterion) {
    let mut g = c.benchmark_group("lap");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    for (rows, cols) in [(5, 5), (20, 25), (100, 120)] {
        let cost = random_costs(rows, cols, 42 + rows as u64);
        let id = format!("{rows}x{cols}");
        g.bench_with_input(BenchmarkId::new("solve", &id), &cost, |b, cost| {
            b.iter(|| lap::solve(black_box(cost), rows, cols))
        });
        let mut solver = lap::Solver::new();
        g.bench_with_input(BenchmarkId::new("solver_reused", &id), &cost, |b, cost| {
            b.iter(|| solver.solve(black_box(cost), rows, cols).len())
        });
    }
    g.finish();
}

/// Simulated scene: `people` in a 6 x 6 m area, four ring cameras, 25 fps.
fn sim_config(people: usize, frames: usize, skeleton: Option<Skeleton>) -> SimConfig {
    SimConfig {
        people,
        frames,
        seed: 3,
        skeleton,
        area: [0.0, 6.0, 0.0, 6.0],
        ..SimConfig::default()
    }
}

fn stage_associate(c: &mut Criterion) {
    // Ten people: a fresh tracker run for 50 frames supplies the tracks, and
    // the next frame's first camera the candidates.
    let p = params();
    let cams = scene_cameras();
    let frames: Vec<Frame> = simulate(&cams, &sim_config(10, 51, None))
        .map(|s| s.frame)
        .collect();
    let mut tracker = Tracker::new(&p, 0.5, cams.clone(), None);
    for f in &frames[..50] {
        tracker.step(f);
    }
    let dets = frames[50].views[0].as_ref().expect("camera 0 is on");
    let (cands, _) = candidates(
        dets,
        &cams[0],
        0.5,
        &params().box_std,
        params().box_std_px,
        |_, _| true,
    );
    let w = Weights::new(KIN_DIM, &ut(&p));
    let ap = assoc_params(&p);
    let mut g = c.benchmark_group("stage");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    let id = format!("{}tracks_{}dets", tracker.tracks().len(), cands.len());
    g.bench_function(BenchmarkId::new("associate", id), |b| {
        let sigmas: Vec<_> = tracker
            .tracks()
            .iter()
            .map(|t| BoxSigmaPoints::new(&t.kin, &w))
            .collect();
        let mut scratch = AssocScratch::default();
        b.iter(|| {
            associate(
                black_box(tracker.tracks()),
                &sigmas,
                &cams[0],
                &cands,
                &w,
                &ap,
                None,
                &mut scratch,
            )
        })
    });
    g.finish();
}

/// Steady-state `Tracker::step`: frames are consumed in order from a long
/// pre-generated buffer (a step changes the tracker, so it cannot be
/// repeated on the same frame); when the buffer runs out, a fresh tracker is
/// warmed up again outside the timed region.
fn stage_step(c: &mut Criterion) {
    const WARM_UP: usize = 50;
    const BUFFER: usize = 2000;
    let p = params();
    let cams = scene_cameras();
    let mut g = c.benchmark_group("step");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(2));
    g.throughput(Throughput::Elements(1));
    for (name, skeleton) in [
        ("5p_4c_boxes", None),
        ("5p_4c_body25", Some(Skeleton::body25())),
    ] {
        let frames: Vec<Frame> = simulate(&cams, &sim_config(5, WARM_UP + BUFFER, skeleton))
            .map(|s| s.frame)
            .collect();
        let fresh = || {
            let mut t = Tracker::new(&p, 0.5, cams.clone(), None);
            for f in &frames[..WARM_UP] {
                t.step(f);
            }
            t
        };
        let mut tracker = fresh();
        let mut next = WARM_UP;
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut busy = Duration::ZERO;
                for _ in 0..iters {
                    if next == frames.len() {
                        tracker = fresh();
                        next = WARM_UP;
                    }
                    let t0 = Instant::now();
                    black_box(tracker.step(&frames[next]));
                    busy += t0.elapsed();
                    next += 1;
                }
                busy
            })
        });
    }
    g.finish();
}

criterion_group!(benches, stage_ukf, stage_lap, stage_associate, stage_step);
criterion_main!(benches);
