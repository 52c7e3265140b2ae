//! Per-camera health, online and causal, from the tracker's own residuals:
//! is a camera's calibration still right (`drifted`), are its boxes late
//! (`lagging`), does it repeat itself (`frozen`), does it still see the
//! people the other cameras see (`dead`)?
//!
//! Every statistic is exponentially forgotten per sample with a window of
//! `health_window` samples (matches for the residuals, visible tracks for
//! the matched fraction), so it holds about the same evidence whatever the
//! frame rate and the crowd; the residuals and partner angles come from
//! frames on a time budget (`SAMPLE_PERIOD`: every second frame at 25
//! fps), each sample standing for the frames since the last. Real
//! detections never fit the measurement
//! model exactly (CMC's normalised innovations average far from the
//! chi-square's 4, and differ between cameras), so a camera is compared with
//! the median of the other cameras, which see the same people through the
//! same tracks in the same frames: the test statistic is the difference in
//! standard errors of the camera's own windowed mean, and a camera must also
//! differ by a clear factor (a persistent small difference between real
//! cameras is not a fault, however many samples make it "significant").
//! See docs/health.md for the statistics, the thresholds and their tests.

use crate::model::camera::Camera;
use crate::model::frame::Frame;
use crate::numeric::elementary::exp;
#[cfg(test)]
use crate::numeric::median;
use crate::tracker::associate::{AssocScratch, Association, Candidate};
use crate::tracker::state::Track;

/// The state of a camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraStatus {
    /// Nothing wrong seen.
    Ok,
    /// Its boxes no longer fit the tracks (the calibration is off: bumped).
    Drifted,
    /// Its boxes trail the tracks along their motion (late frames).
    Lagging,
    /// Its detections repeat exactly from frame to frame.
    Frozen,
    /// On, but it matches none of the tracks it should see.
    Dead,
}

impl CameraStatus {
    /// The lowercase name used in the outputs.
    pub fn name(self) -> &'static str {
        match self {
            CameraStatus::Ok => "ok",
            CameraStatus::Drifted => "drifted",
            CameraStatus::Lagging => "lagging",
            CameraStatus::Frozen => "frozen",
            CameraStatus::Dead => "dead",
        }
    }
}

/// A change of a camera's state.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HealthEvent {
    /// The frame at which the new state was decided.
    pub frame: i64,
    /// The new state.
    pub status: CameraStatus,
}

/// Parameters of the health checks (from [`crate::tracker::TrackerParams`]).
#[derive(Debug, Clone, Copy)]
pub struct HealthParams {
    /// Samples of the exponential window.
    pub window: f64,
    /// A camera is flagged when it differs from the others by this many
    /// standard errors (and by the factor of its test).
    pub sigmas: f64,
    /// Ignore the boxes of a camera that is not `ok`.
    pub protect: bool,
    /// Frames per second (lags are reported in seconds).
    pub fps: f64,
}

/// A camera is `drifted` when its mean NIS is at least this many times the
/// others' median. Real cameras differ a lot here (CMC3's Cam_2 sits at 2.3
/// times the others for a while, Shelf's Camera2 at 2.8), so this only
/// catches gross misfits; a bump shows first in the residual shift.
const DRIFT_RATIO: f64 = 8.0;
/// It is `ok` again below this ratio (hysteresis).
const DRIFT_RATIO_OFF: f64 = 5.0;
/// Or when its mean box residual moved away from its own long-run mean by
/// at least this fraction of its residuals' scatter: a calibration that
/// fitted and no longer does. (Image shifts of different cameras are not
/// comparable, so this is the camera against its own history only.)
const SHIFT_SCATTER: f64 = 0.45;
/// It is `ok` again below this fraction (hysteresis).
const SHIFT_SCATTER_OFF: f64 = 0.25;
/// Largest angle sample taken (rad): an occluded box's foot point can land
/// metres away, and one such sample must not move a mean much.
const AGREE_MAX: f64 = 0.3;
/// Two cameras' floor points of one track are compared only within this
/// distance (m) plus [`PAIR_GATE_SIGMAS`] of their combined std: farther
/// apart they are of two people (a wrong association), not a bump (a bump
/// of 10 degrees moves a point 0.9 m at 5 m).
const PAIR_GATE_M: f64 = 0.5;
/// See [`PAIR_GATE_M`].
const PAIR_GATE_SIGMAS: f64 = 3.0;
/// Smallest variance (m^2) of a pair of floor points taken: a point's std
/// is never below a few centimetres (the person's own sway).
const MIN_FLOOR_VAR: f64 = 0.05 * 0.05;
/// Most partners a camera is compared with (the first cameras that saw
/// the same people): as good as all of them, and a scene of thousands of
/// cameras costs their number, not its square.
const MAX_PARTNERS: usize = 16;
/// A camera that matches almost none of the tracks it should see is
/// `drifted`, not `dead`, when it gave at least this many boxes per such
/// track over that run of frames: its boxes are there but fit nobody.
const MISFIT_BOXES: f64 = 0.5;
/// The long-run residual mean forgets this many times slower than the
/// window, and learns only while the camera is `ok`.
const BASELINE_WINDOWS: f64 = 10.0;
/// A camera is `lagging` when its boxes trail most of its partners' by at
/// least this many frames (a 2-frame lag in the simulator reads 1.5 frames
/// against each healthy partner within a second or two).
const LAG_FRAMES: f64 = 1.5;
/// The lag's standard error treats the samples as independent, but a
/// person's boxes and velocity persist over many frames, so its z
/// overstates the evidence. The lag test asks for this many times
/// `health_sigmas`.
const LAG_SIGMAS_FACTOR: f64 = 1.6;
/// Tracks younger than this (s) do not enter the lag fit: their velocity is
/// still mostly the prior's.
const LAG_MIN_AGE: f64 = 1.0;
/// A lag is only measured while people move: the RMS of the fitted image
/// velocities about their mean must reach this (box heights per second,
/// about 0.3 m/s of walking across the view). Shelf's people mostly stand
/// at a table, and a fit on their jitter reads lags of seconds.
const LAG_MIN_SPEED: f64 = 0.15;
/// The same for a partner's lag fit: the RMS of the people's angular
/// velocities about the camera (rad/s: 0.3 m/s across the view at 6 m).
const PAIR_MIN_SPEED: f64 = 0.05;
/// The partner tests' confirmation: a move of the angle counts only when
/// more than half of the partners see it with its sign by this many
/// standard errors each, and a lag against the tracks only when the camera
/// trails most of its partners, by this many standard errors together. A
/// camera pulling the tracks (one turned on its mount, in use) makes the
/// others' residuals against them move, but not their floor points against
/// each other's.
const CONFIRM_SIGMAS: f64 = 2.0;
/// Seconds between the frames whose residuals and partner angles are
/// sampled (and their tests decided), at least, by elapsed time: every
/// second frame at 25 fps, every frame at 4 or 10 fps. Faults last
/// seconds, and neighbouring frames of a fast camera hold nearly the same
/// evidence, so a sample stands for the frames since the last
/// ([`Forget::repeated`]): the windows hold the same time and weight as
/// with every frame. Chosen over the sweep of docs/health.md (issue 25):
/// at 0.08 s no case's protected MOTA moves by more than 0.4 and most
/// detections by at most a frame; at 0.1 s two large bumps were released
/// as `lagging` (12.8 and 8.2 MOTA points lost), at 0.2 s three cases fail.
const SAMPLE_PERIOD: f64 = 0.08;

/// Identical non-empty detection lists in a row that make a camera `frozen`:
/// a real detector's boxes never repeat to the bit, but a video may hold a
/// duplicated frame or two.
const FROZEN_REPEATS: usize = 3;
/// Chernoff bound on the chance of a camera matching so few of the tracks
/// the others see, below which it is `dead`.
const DEAD_CHANCE: f64 = 1e-9;
/// And the run of such frames must last this many frames and at least
/// [`DEAD_SECONDS`], with at least three tracks to see in one of them (one
/// or two people can hide behind furniture: Shelf's Camera3 misses two for
/// several frames).
const DEAD_FRAMES: usize = 3;
/// See [`DEAD_FRAMES`].
const DEAD_SECONDS: f64 = 0.25;
/// The others' matched fraction used in the dead test is at most this: a
/// camera is not dead for missing what near-perfect cameras would find.
const DEAD_P_MAX: f64 = 0.9;
/// Consecutive frames in which a dead camera matches at least half of what
/// the others see before it is `ok` again.
const ALIVE_FRAMES: usize = 3;
/// Fewest effective samples before a statistic is compared at all.
const MIN_SAMPLES: f64 = 10.0;
/// Fewest other cameras with data to compare with: with one other camera
/// there is no telling which of the two went wrong.
const MIN_OTHERS: usize = 2;

/// `P(X <= k)` for `X ~ Binomial(n, p)` is below `exp(-n D(k/n || p))`
/// (Chernoff) when `k/n < p`; this is that bound (1 otherwise).
fn chernoff_below(k: f64, n: f64, p: f64) -> f64 {
    if n <= 0.0 || k >= n * p {
        return 1.0;
    }
    let q = k / n;
    let term = |a: f64, b: f64| if a > 0.0 { a * (a / b).ln() } else { 0.0 };
    (-n * (term(q, p) + term(1.0 - q, 1.0 - p))).exp()
}

/// The forgetting of one sample that stands for `g` samples in a row
/// (itself repeated: the frames between two sampled frames, see
/// [`SAMPLE_PERIOD`]): a sum becomes `l * sum + a * x` and a sum of
/// squared weights `l2 * sum + b * weight^2`, with `l = lambda^g`, `a` and
/// `b` the sums of `lambda^i` and `lambda^(2i)` over `i < g`. For one
/// sample (`g = 1`) it is `lambda * sum + x` to the bit.
#[derive(Debug, Clone, Copy)]
struct Forget {
    l: f64,
    l2: f64,
    a: f64,
    b: f64,
}

impl Forget {
    /// One sample forgetting by `lambda`.
    fn per_sample(lambda: f64) -> Forget {
        Forget {
            l: lambda,
            l2: lambda * lambda,
            a: 1.0,
            b: 1.0,
        }
    }

    /// One sample standing for `g` of them.
    fn repeated(lambda: f64, g: f64) -> Forget {
        if g <= 1.0 {
            return Forget::per_sample(lambda);
        }
        let l = lambda.powf(g);
        let sum = |q: f64, qg: f64| if q < 1.0 { (1.0 - qg) / (1.0 - q) } else { g };
        Forget {
            l,
            l2: l * l,
            a: sum(lambda, l),
            b: sum(lambda * lambda, l * l),
        }
    }
}

/// Exponentially weighted moments of a scalar.
#[derive(Debug, Clone, Copy, Default)]
struct Moments {
    /// Sum of weights.
    w: f64,
    /// Sum of squared weights (for the standard error of the mean).
    w2: f64,
    s: f64,
    s2: f64,
}

impl Moments {
    fn add(&mut self, x: f64, f: Forget) {
        self.add_weighted(x, 1.0, f);
    }

    /// A sample of weight `weight` (the inverse of its variance, up to a
    /// common factor).
    fn add_weighted(&mut self, x: f64, weight: f64, f: Forget) {
        self.w = f.l * self.w + weight * f.a;
        self.w2 = f.l2 * self.w2 + weight * weight * f.b;
        self.s = f.l * self.s + weight * x * f.a;
        self.s2 = f.l * self.s2 + weight * x * x * f.a;
    }

    fn mean(&self) -> f64 {
        if self.w > 0.0 {
            self.s / self.w
        } else {
            f64::NAN
        }
    }

    /// Effective number of samples, `w^2 / w2`.
    fn samples(&self) -> f64 {
        effective_samples(self.w, self.w2)
    }

    /// Standard error of the weighted mean.
    fn std_error(&self) -> f64 {
        let m = self.mean();
        let var = (self.s2 / self.w - m * m).max(0.0);
        (var / self.samples().max(1.0)).sqrt()
    }
}

/// Exponentially weighted least squares of a camera's angle to its
/// partner's floor point `r` (rad, [`Partner`]) on the person's angular
/// velocity about the camera `v` (rad/s), with an intercept: `r = b + lag v
/// + e`. A camera whose images are `lag` seconds late puts people where
/// they were: behind its partner's point by `lag v`.
#[derive(Debug, Clone, Copy, Default)]
struct PairLag {
    w: f64,
    w2: f64,
    sv: f64,
    sr: f64,
    svv: f64,
    srv: f64,
    srr: f64,
}

impl PairLag {
    fn add(&mut self, r: f64, v: f64, f: Forget) {
        self.w = f.l * self.w + f.a;
        self.w2 = f.l2 * self.w2 + f.b;
        self.sv = f.l * self.sv + v * f.a;
        self.sr = f.l * self.sr + r * f.a;
        self.svv = f.l * self.svv + v * v * f.a;
        self.srv = f.l * self.srv + r * v * f.a;
        self.srr = f.l * self.srr + r * r * f.a;
    }

    fn samples(&self) -> f64 {
        effective_samples(self.w, self.w2)
    }

    /// The lag (seconds, positive: late) and its standard error; NaN
    /// without enough samples or motion.
    fn lag(&self) -> (f64, f64) {
        if self.samples() < MIN_SAMPLES {
            return (f64::NAN, f64::NAN);
        }
        // Centred sums: the intercept takes the pair's constant bias, so
        // only motion-correlated angles make a lag.
        let vv = self.svv - self.sv * self.sv / self.w;
        let rv = self.srv - self.sr * self.sv / self.w;
        let rr = self.srr - self.sr * self.sr / self.w;
        if vv <= PAIR_MIN_SPEED * PAIR_MIN_SPEED * self.w {
            return (f64::NAN, f64::NAN);
        }
        let lag = rv / vv;
        // Residual variance per unit weight (weighted mean square,
        // corrected for the two fitted numbers); with forgetting,
        // Var(lag) = sigma^2 w / (vv n) for n effective samples (exactly
        // sigma^2 / vv without forgetting, where w = n).
        let n = self.samples();
        let dof = (n - 2.0).max(1.0);
        let sigma2 = ((rr - rv * rv / vv) / dof).max(0.0) * n / self.w;
        let se = (sigma2 * self.w / (vv * n)).sqrt();
        (lag, se)
    }
}

/// The effective number of samples of a forgetting sum with weight `w`
/// and squared weight `w2` (Kish): `w^2 / w2`, 0 when empty.
fn effective_samples(w: f64, w2: f64) -> f64 {
    if w2 > 0.0 {
        w * w / w2
    } else {
        0.0
    }
}

/// Exponentially weighted least squares of the box centre residual `r` on
/// the track centre's image velocity `v` (both in box heights) with an
/// intercept: `r = b - lag v + e`. Against the tracks, so a bumped camera's
/// pull on them moves it too: its evidence counts only when the camera
/// also trails its partners ([`PairLag`]).
#[derive(Debug, Clone, Copy, Default)]
struct ImageLag {
    w: f64,
    w2: f64,
    sv: [f64; 2],
    sr: [f64; 2],
    svv: f64,
    srv: f64,
    srr: f64,
}

impl ImageLag {
    fn add(&mut self, r: [f64; 2], v: [f64; 2], weight: f64, f: Forget) {
        self.w = f.l * self.w + weight * f.a;
        self.w2 = f.l2 * self.w2 + weight * weight * f.b;
        for k in 0..2 {
            self.sv[k] = f.l * self.sv[k] + weight * v[k] * f.a;
            self.sr[k] = f.l * self.sr[k] + weight * r[k] * f.a;
        }
        self.svv = f.l * self.svv + weight * (v[0] * v[0] + v[1] * v[1]) * f.a;
        self.srv = f.l * self.srv + weight * (r[0] * v[0] + r[1] * v[1]) * f.a;
        self.srr = f.l * self.srr + weight * (r[0] * r[0] + r[1] * r[1]) * f.a;
    }

    fn samples(&self) -> f64 {
        effective_samples(self.w, self.w2)
    }

    /// The lag (seconds, positive: late) and its standard error.
    fn lag(&self) -> (f64, f64) {
        if self.w <= 0.0 {
            return (f64::NAN, f64::NAN);
        }
        let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
        // Centred sums: the intercept takes a constant offset (a bumped
        // camera's), so only motion-correlated residuals make a lag.
        let vv = self.svv - dot(self.sv, self.sv) / self.w;
        let rv = self.srv - dot(self.sr, self.sv) / self.w;
        let rr = self.srr - dot(self.sr, self.sr) / self.w;
        if vv <= LAG_MIN_SPEED * LAG_MIN_SPEED * self.w {
            return (f64::NAN, f64::NAN);
        }
        let lag = -rv / vv;
        // Residual variance per coordinate and unit weight (weighted mean
        // square, corrected for the three fitted numbers); with forgetting,
        // Var(lag) = sigma^2 w / (vv n) for n effective samples (exactly
        // sigma^2 / vv without forgetting, where w = n).
        let n = self.samples().max(1.0);
        let dof = (2.0 * n - 3.0).max(1.0);
        let sigma2 = ((rr - rv * rv / vv) / dof).max(0.0) * n / self.w;
        let se = (sigma2 * self.w / (vv * n)).sqrt();
        (lag, se)
    }
}

/// Health bookkeeping of one camera.
#[derive(Debug, Clone, Default)]
struct CameraState {
    status: Option<CameraStatus>,
    since: i64,
    events: Vec<HealthEvent>,
    nis: Moments,
    res_x: Moments,
    res_y: Moments,
    lag: ImageLag,
    matched: Moments,
    /// Identical detection lists in a row.
    repeats: usize,
    /// `[left, top, width, height, score]` of last frame's detections.
    last: Vec<[f64; 5]>,
    /// Long-run residual means (the camera's own normal), learnt while `ok`.
    base_x: Moments,
    base_y: Moments,
    /// Per partner camera, where its boxes put people against where the
    /// partner's boxes put them ([`Health::agreement`]).
    partners: Vec<Partner>,
    /// Detections of the camera in this frame, and over the current run of
    /// frames in which it matched under a quarter of what it could see.
    dets_now: usize,
    run_dets: f64,
    /// Whether the camera is `drifted` because its boxes fit no track at
    /// all (it has boxes, unlike a dead camera).
    misfit: bool,
    /// Tracks the others saw in the current run of frames in which this
    /// camera matched under a quarter of them, and how many it matched.
    run_seen: f64,
    run_hits: f64,
    /// Frames of that run, and the most tracks to see in one of them.
    run_frames: usize,
    run_most: usize,
    /// Frames in a row in which the camera matched at least half of what
    /// the others saw (to leave `dead`).
    alive_frames: usize,
    /// Whether the camera was on in this frame.
    on: bool,
    /// This frame's windowed NIS mean, lag and matched fraction (NaN
    /// without enough samples), computed once per frame for every test.
    now: [f64; 3],
    /// This frame's lag and its standard error.
    lag_now: (f64, f64),
}

impl CameraState {
    /// Whether a frame without new samples may change the camera's state:
    /// when it is not `ok`, or its detections repeat, or it is in a run of
    /// frames matching under a quarter of what it could see (the frozen
    /// and dead tests count every frame).
    fn may_change(&self) -> bool {
        self.on
            && (self.status.is_some_and(|st| st != CameraStatus::Ok)
                || self.repeats > 0
                || self.run_frames > 0)
    }

    /// Whether the camera is in good standing (`ok` or `lagging`, whose
    /// boxes are of the right people, only late): only such cameras serve
    /// as the others that a camera is compared with.
    fn judges(&self) -> bool {
        self.status
            .is_none_or(|st| matches!(st, CameraStatus::Ok | CameraStatus::Lagging))
    }

    /// The camera against its partners in good standing: how many have
    /// enough samples, how many disagree on the angle (entering, staying)
    /// and how many it trails by a lag; the median move of the angle (rad)
    /// and the median lag (s). The report's; a frame's decisions take
    /// [`CameraState::shift_votes`] and, only when the lag test needs them,
    /// [`CameraState::lag_votes`], without the medians.
    fn disagreement(
        &self,
        cameras: &[CameraState],
        t: Thresholds,
        buf: &mut [Vec<f64>; 3],
    ) -> Disagreement {
        let mut out = Disagreement::default();
        self.shift_votes(cameras, t, buf, &mut out);
        let [moves, _, lags] = buf;
        moves.sort_by(f64::total_cmp);
        out.median_move = median_without(moves, None);
        self.lag_votes(cameras, lags, &mut out);
        lags.sort_by(f64::total_cmp);
        out.median_lag = median_without(lags, None);
        out
    }

    /// The partners in good standing that a camera is compared with.
    fn judged<'a>(&'a self, cameras: &'a [CameraState]) -> impl Iterator<Item = &'a Partner> {
        self.partners.iter().filter(|p| {
            cameras
                .get(p.camera as usize)
                .is_some_and(CameraState::judges)
        })
    }

    /// The angle part of [`CameraState::disagreement`] (`compared`,
    /// `entering`, `staying`, `sigmas`, `scatter`), one pass over the
    /// partners; `buf` is left holding the partners' moves (rad), their
    /// sizes in scatters and their z.
    fn shift_votes(
        &self,
        cameras: &[CameraState],
        t: Thresholds,
        buf: &mut [Vec<f64>; 3],
        out: &mut Disagreement,
    ) {
        for v in buf.iter_mut() {
            v.clear();
        }
        let [moves, sizes, zs] = buf;
        let mut z_sum = 0.0;
        for p in self.judged(cameras) {
            if let Some((d, se, scatter)) = p.shift() {
                out.compared += 1;
                let z = d / se.max(1e-12);
                z_sum += z;
                zs.push(z);
                moves.push(d);
                sizes.push(d / scatter.max(1e-12));
            }
        }
        // The evidence of all partners together (Stouffer's z, the mean
        // move in scatters), and how many partners see the move with its
        // sign clearly: a healthy camera has one partner that moved (the
        // bumped one), a bumped camera has them all.
        if out.compared > 0 {
            let n = out.compared as f64;
            out.sigmas = z_sum / n.sqrt();
            out.scatter = sizes.iter().sum::<f64>() / n;
            // `sign * z` is `sign * d / se` to the bit: the sign is +-1
            // (or NaN, which fails both tests either way).
            let sign = out.scatter.signum();
            for z in zs.iter().map(|z| sign * z) {
                out.entering += usize::from(z > t.confirm);
                out.staying += usize::from(z > 0.5 * t.confirm);
            }
        } else {
            (out.sigmas, out.scatter) = (f64::NAN, f64::NAN);
        }
    }

    /// The lag part of [`CameraState::disagreement`] (`timed`, `late`,
    /// `lag_sigmas`); `lags` is left holding the partners' lags (s).
    fn lag_votes(&self, cameras: &[CameraState], lags: &mut Vec<f64>, out: &mut Disagreement) {
        lags.clear();
        let mut lag_z_sum = 0.0;
        for p in self.judged(cameras) {
            let (l, se) = p.lag.lag();
            if l.is_finite() {
                out.timed += 1;
                lag_z_sum += l / se.max(1e-12);
                lags.push(l);
                out.late += usize::from(l > 0.0);
            }
        }
        out.lag_sigmas = match out.timed {
            0 => f64::NAN,
            n => lag_z_sum / (n as f64).sqrt(),
        };
    }

    /// How far the windowed mean box residual moved from the camera's own
    /// long-run mean (px, x and y), its standard error and the scatter of a
    /// single residual; `None` until both have enough samples.
    fn shift(&self) -> Option<([f64; 2], f64, f64)> {
        let enough = |m: &Moments, k: f64| m.samples() >= k * MIN_SAMPLES;
        if !(enough(&self.res_x, 1.0) && enough(&self.base_x, 3.0)) {
            return None;
        }
        let d = [
            self.res_x.mean() - self.base_x.mean(),
            self.res_y.mean() - self.base_y.mean(),
        ];
        let se = |a: &Moments, b: &Moments| a.std_error().hypot(b.std_error());
        let se = se(&self.res_x, &self.base_x).max(se(&self.res_y, &self.base_y));
        let scatter = |m: &Moments| (m.s2 / m.w - m.mean().powi(2)).max(0.0).sqrt();
        let scatter = scatter(&self.base_x).hypot(scatter(&self.base_y));
        Some((d, se, scatter))
    }
}

/// One partner of a camera: the angle, about the camera, from the floor
/// point of the camera's box to the floor point of the partner's box of the
/// same person, windowed and long-run (learnt while the camera is `ok` and
/// the partner in good standing). Each floor point is biased (a box's
/// bottom edge is the near side of a person, so its point sits towards its
/// camera), but a pair's bias stays while neither camera moves: a camera
/// turned on its mount shifts the angle against every partner, a healthy
/// camera only against the turned one.
#[derive(Debug, Clone)]
struct Partner {
    camera: u32,
    now: Moments,
    base: Moments,
    lag: PairLag,
}

impl Partner {
    /// The move of the windowed mean from the long-run mean, its standard
    /// error and the scatter of one sample; `None` without enough samples.
    fn shift(&self) -> Option<(f64, f64, f64)> {
        if self.now.samples() < MIN_SAMPLES || self.base.samples() < 3.0 * MIN_SAMPLES {
            return None;
        }
        let d = self.now.mean() - self.base.mean();
        let se = self.now.std_error().hypot(self.base.std_error());
        let b = &self.base;
        let scatter = (b.s2 / b.w - b.mean().powi(2)).max(0.0).sqrt();
        Some((d, se, scatter))
    }
}

/// A camera against its partners ([`CameraState::disagreement`]).
#[derive(Debug, Clone, Copy, Default)]
struct Disagreement {
    /// Partners in good standing with enough samples of the angle.
    compared: usize,
    /// Of those, how many see the move, with the sign of the mean move, by
    /// [`Thresholds::confirm`] standard errors (entering) or half of it
    /// (staying).
    entering: usize,
    staying: usize,
    /// The move of all partners together: Stouffer's z, and the mean move
    /// over the scatter of one sample (NaN without partners).
    sigmas: f64,
    scatter: f64,
    /// The median move of the angle (rad).
    median_move: f64,
    /// Partners with a lag fit, how many it trails, Stouffer's z of the
    /// lags (NaN without partners), and their median (s).
    timed: usize,
    late: usize,
    lag_sigmas: f64,
    median_lag: f64,
}

/// The thresholds of the partner tests ([`CameraState::disagreement`]).
#[derive(Debug, Clone, Copy)]
struct Thresholds {
    /// Standard errors to enter and to stay (the image lag test).
    lag_z: (f64, f64),
    /// Smallest lag that counts (s).
    min_lag: f64,
    /// Standard errors by which a single partner confirms a move.
    confirm: f64,
}

/// One camera's health as of the last frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CameraHealth {
    /// Camera name.
    pub name: String,
    /// State.
    pub status: CameraStatus,
    /// First frame of the current state (the first frame seen when it never
    /// changed).
    pub since_frame: i64,
    /// Windowed mean normalised innovation squared of its matched boxes
    /// (expected 4, the box measurement's dimension, for a perfect model).
    pub nis_mean: f64,
    /// The others' median of `nis_mean`.
    pub nis_others: f64,
    /// Windowed mean box residual (detection minus prediction, pixels) of the
    /// box centre, horizontal and vertical: the mean of its edges' residuals.
    pub residual_px: [f64; 2],
    /// Fraction of the visible tracks (predicted box overlapping the image)
    /// that it matched, windowed.
    pub matched_fraction: f64,
    /// How late its boxes are relative to the tracks (s), from the
    /// regression of the box residual on the track's image velocity; the
    /// others' median subtracted.
    pub lag_s: f64,
    /// How late its boxes are against its partner cameras in good standing
    /// (s): per partner, the regression of the angle from its floor point
    /// to the partner's on the person's angular velocity about it; the lag
    /// that most partners see (more than half see at least this). A lag
    /// against the tracks makes a camera `lagging` only with this one.
    pub partner_lag_s: f64,
    /// `partner_lag_s` in standard errors (the z most partners see).
    pub partner_lag_sigmas: f64,
    /// How far its mean box residual moved from its own long-run mean (px,
    /// x and y).
    pub shift_px: [f64; 2],
    /// That move's length over the scatter of a single residual.
    pub shift_scatter: f64,
    /// That move's length in standard errors.
    pub shift_sigmas: f64,
    /// How far, about the camera, the angle between where its boxes put
    /// people on the floor and where its partner cameras' boxes put them
    /// moved from its long-run value: the median over its partners in good
    /// standing (degrees). This, not `shift_px`, is what finds a bumped
    /// camera: it is free of the camera's own pull on the tracks.
    pub agreement_deg: f64,
    /// The move of that angle that most of those partners see (more than
    /// half of them see at least this), over the scatter of one sample.
    pub agreement_scatter: f64,
    /// And in standard errors.
    pub agreement_sigmas: f64,
    /// Its partners in good standing with enough samples, and how many of
    /// them disagree with it (`drifted` takes more than half).
    pub partners_disagreeing: [usize; 2],
    /// `nis_mean - nis_others` in standard errors of `nis_mean`.
    pub nis_sigmas: f64,
    /// `lag_s` in standard errors.
    pub lag_sigmas: f64,
    /// Every change of state, in order.
    pub events: Vec<HealthEvent>,
}

/// Per-camera health of a tracker.
#[derive(Debug, Clone)]
pub struct Health {
    params: HealthParams,
    lambda: f64,
    cameras: Vec<CameraState>,
    /// Cameras whose state changed in the last frame.
    changed: Vec<usize>,
    /// Per camera and track of this frame: bit 1 visible to the camera
    /// (detected last frame, predicted box in its image), bit 2 matched.
    seen: Vec<u8>,
    /// Tracks in this frame.
    tracks: usize,
    /// Minimum track age (frames) for the lag fit.
    lag_min_hits: usize,
    /// The matches of this frame where a box put a person on the floor,
    /// for [`Health::agreement`].
    floor: Vec<FloorMatch>,
    /// The cameras' NIS means, lags and matched fractions of this frame,
    /// sorted (see [`Pool`]); kept between frames so the per-frame
    /// decision does not allocate.
    pools: [Pool; 3],
    /// Scratch of [`Health::count_matches`].
    xs: Vec<f64>,
    /// Scratch of the partner tests ([`CameraState::disagreement`]) and of
    /// [`Health::agreement`] (which cameras judge).
    votes: [Vec<f64>; 3],
    judges: Vec<bool>,
    frame: i64,
    first: Option<i64>,
    /// Frames between sampled frames, at least: [`SAMPLE_PERIOD`] at the
    /// frame rate ([`Health::begin_frame`]).
    stride: f64,
    /// The last sampled frame, and whether this frame is one.
    sampled_at: Option<i64>,
    sampling: bool,
    /// This sampled frame's forgetting of the windowed and of the
    /// long-run sums (each sample stands for the frames since the last).
    forget: [Forget; 2],
}

/// Where a camera's matched box puts a person on the floor.
#[derive(Debug, Clone, Copy)]
struct FloorMatch {
    track: u32,
    camera: u32,
    /// The back-projected bottom centre of the box.
    floor: [f64; 2],
    /// Its std along its worst direction (m).
    std: f64,
    /// The camera's centre on the floor.
    from: [f64; 2],
    /// The person's angular velocity about the camera (rad/s, from the
    /// track), NaN for a track too young for its velocity to be its own.
    spin: f64,
}

/// Whether two floor points `d` apart (m), of stds `a` and `b`, are of two
/// people: `|d| > PAIR_GATE_M + PAIR_GATE_SIGMAS * hypot(a, b)`, with both
/// lengths as `hypot` gives them. A `hypot` costs some 50 instructions, a
/// square root one, and every pair of every frame asks (issue 25: two of
/// them per pair were an eighth of the partner tests' cost on CMC1), so
/// the lengths are square roots of sums of squares, within a few units in
/// the last place of `hypot`'s; only when the two sides are within a
/// relative 1e-9 of each other (or not finite) does `hypot` decide, so the
/// answer is `hypot`'s, to the bit.
fn two_people(d: [f64; 2], a: f64, b: f64) -> bool {
    // The gate is at least PAIR_GATE_M, so squares too small to be normal
    // (a gap or std under 1e-154) move either side by nothing it can see.
    const MARGIN: f64 = 1e-9;
    let gap = (d[0] * d[0] + d[1] * d[1]).sqrt();
    let limit = PAIR_GATE_M + PAIR_GATE_SIGMAS * (a * a + b * b).sqrt();
    if gap.is_finite() && limit.is_finite() {
        if gap > limit * (1.0 + MARGIN) {
            return true;
        }
        if gap < limit * (1.0 - MARGIN) {
            return false;
        }
    }
    d[0].hypot(d[1]) > PAIR_GATE_M + PAIR_GATE_SIGMAS * a.hypot(b)
}

/// `y.atan2(x)` where it is at most [`SMALL_ANGLE_TAN`] in tangent, in a
/// third of the instructions (about 40 against 134 on CMC1): `atan(y / x)`
/// by the polynomial of fdlibm's `atan` (Sun Microsystems, 1993:
/// "Permission to use, copy, modify, and distribute this software is
/// freely granted, provided that this notice is preserved"), which may
/// round a result a unit in the last place away from the C library's
/// `atan2`. Larger angles, and anything not finite, go to `atan2`: the
/// partner angles are clamped at [`AGREE_MAX`] and nearly all are small,
/// and the `atan2` of every pair of every frame was a sixth of the
/// partner tests' cost on CMC1 (issue 25).
fn small_angle(y: f64, x: f64) -> f64 {
    // fdlibm s_atan.c, aT[0..=10], by their bits as fdlibm gives them.
    const AT: [f64; 11] = [
        f64::from_bits(0x3FD5_5555_5555_550D),
        f64::from_bits(0xBFC9_9999_9998_EBC4),
        f64::from_bits(0x3FC2_4924_9200_83FF),
        f64::from_bits(0xBFBC_71C6_FE23_1671),
        f64::from_bits(0x3FB7_45CD_C54C_206E),
        f64::from_bits(0xBFB3_B0F2_AF74_9A6D),
        f64::from_bits(0x3FB1_0D66_A0D0_3D51),
        f64::from_bits(0xBFAD_DE2D_52DE_FD9A),
        f64::from_bits(0x3FA9_7B4B_2476_0DEB),
        f64::from_bits(0xBFA2_B444_2C6A_6C2F),
        f64::from_bits(0x3F90_AD3A_E322_DA11),
    ];
    if !(x > 0.0 && y.abs() <= SMALL_ANGLE_TAN * x) {
        return y.atan2(x);
    }
    let t = y / x;
    if t.abs() < 2f64.powi(-27) {
        // atan(t) = t to the last bit (and a signed zero keeps its sign).
        return t;
    }
    let z = t * t;
    let w = z * z;
    let s1 = z * (AT[0] + w * (AT[2] + w * (AT[4] + w * (AT[6] + w * (AT[8] + w * AT[10])))));
    let s2 = w * (AT[1] + w * (AT[3] + w * (AT[5] + w * (AT[7] + w * AT[9]))));
    t - t * (s1 + s2)
}

/// Largest tangent [`small_angle`] takes itself: fdlibm's polynomial
/// holds to 7/16 (about 0.41 rad, beyond [`AGREE_MAX`]).
const SMALL_ANGLE_TAN: f64 = 7.0 / 16.0;

/// The median of the sorted values `sorted` with one copy of `own` left
/// out (when given; it must be one of them): the others' median of each
/// camera from one sort of all cameras' values, so a frame's decisions
/// cost `C log C` for `C` cameras instead of `C^2 log C`. NaN when nothing
/// is left.
fn median_without(sorted: &[f64], own: Option<f64>) -> f64 {
    let skip = own.map(|v| sorted.partition_point(|x| x.total_cmp(&v).is_lt()));
    let n = sorted.len() - usize::from(skip.is_some());
    if n == 0 {
        return f64::NAN;
    }
    let at = |k: usize| match skip {
        Some(r) if k >= r => sorted[k + 1],
        _ => sorted[k],
    };
    if n % 2 == 1 {
        at(n / 2)
    } else {
        0.5 * (at(n / 2 - 1) + at(n / 2))
    }
}

/// One statistic of every camera that has it, sorted, for the others'
/// medians ([`median_without`]).
#[derive(Debug, Clone, Default)]
struct Pool {
    sorted: Vec<f64>,
}

impl Pool {
    /// Fills the pool with `stat` of the cameras it gives a finite value.
    fn fill<'a>(&mut self, values: impl Iterator<Item = Option<f64>> + 'a) {
        self.sorted.clear();
        self.sorted
            .extend(values.flatten().filter(|x| x.is_finite()));
        self.sorted.sort_by(f64::total_cmp);
    }

    /// The median of the others: of every value but `own` (the camera's
    /// own, when it is in the pool); `None` when fewer than `min` others.
    fn others(&self, own: Option<f64>, min: usize) -> Option<f64> {
        let own = own.filter(|x| x.is_finite());
        let n = self.sorted.len() - usize::from(own.is_some());
        (n >= min).then(|| median_without(&self.sorted, own))
    }
}

impl Health {
    /// Health of `cameras` cameras, all `ok`.
    pub fn new(cameras: usize, params: HealthParams) -> Health {
        Health {
            lambda: 1.0 - 1.0 / params.window.max(1.0),
            params,
            cameras: vec![CameraState::default(); cameras],
            changed: Vec::new(),
            seen: Vec::new(),
            tracks: 0,
            lag_min_hits: (LAG_MIN_AGE * params.fps).ceil() as usize,
            floor: Vec::new(),
            pools: Default::default(),
            xs: Vec::new(),
            votes: Default::default(),
            judges: Vec::new(),
            frame: 0,
            first: None,
            stride: SAMPLE_PERIOD * params.fps,
            sampled_at: None,
            sampling: true,
            forget: [Forget::per_sample(0.0); 2],
        }
    }

    /// Whether camera `c`'s boxes may update tracks and start new ones. A
    /// `lagging` camera stays in use: its boxes are of the right people,
    /// only late, and setting it aside cost more than its lag (cameras on
    /// clocks 0-700 ms apart, times removed: MOTA 80.50 with the two
    /// lagging cameras set aside, 96.28 with them kept).
    #[inline]
    pub fn usable(&self, c: usize) -> bool {
        !self.params.protect
            || self.cameras.get(c).is_none_or(|s| {
                s.status
                    .is_none_or(|st| matches!(st, CameraStatus::Ok | CameraStatus::Lagging))
            })
    }

    /// Cameras whose state changed in the last frame.
    pub fn changed(&self) -> &[usize] {
        &self.changed
    }

    /// Starts a frame: notes which cameras are on, whether their
    /// detections repeat last frame's exactly, and whether the frame's
    /// residuals are sampled (by elapsed time since the last sampled one).
    pub fn begin_frame(&mut self, frame: &Frame) {
        self.frame = frame.number;
        self.first.get_or_insert(frame.number);
        // By elapsed time (frame numbers at the frame rate), so that the
        // samples come at the same rate whatever the fps; a frame number
        // that went back starts again.
        let gap = self
            .sampled_at
            .map(|at| (frame.number as f64) - (at as f64));
        self.sampling = gap.is_none_or(|g| !(0.0..self.stride - 1e-9).contains(&g));
        if self.sampling {
            self.sampled_at = Some(frame.number);
            // A sample stands for the frames since the last sampled one,
            // no more than the stride (a gap in the frames held none).
            let g = gap.unwrap_or(1.0).clamp(1.0, self.stride.ceil().max(1.0));
            self.forget = [
                Forget::repeated(self.lambda, g),
                Forget::repeated(self.baseline_lambda(), g),
            ];
        }
        self.changed.clear();
        self.seen.clear();
        self.floor.clear();
        self.tracks = 0;
        for (c, s) in self.cameras.iter_mut().enumerate() {
            let view = frame.views.get(c).and_then(Option::as_ref);
            s.on = view.is_some();
            s.dets_now = view.map_or(0, Vec::len);
            let Some(dets) = view else { continue };
            let same = !dets.is_empty()
                && dets.len() == s.last.len()
                && dets.iter().zip(&s.last).all(|(d, l)| {
                    d.bbox[0] == l[0]
                        && d.bbox[1] == l[1]
                        && d.bbox[2] == l[2]
                        && d.bbox[3] == l[3]
                        && d.score == l[4]
                });
            s.repeats = if same { s.repeats + 1 } else { 0 };
            if !same {
                s.last.clear();
                s.last.extend(dets.iter().map(|d| {
                    let b = d.bbox;
                    [b[0], b[1], b[2], b[3], d.score]
                }));
            }
        }
    }

    /// Scores camera `c`'s association of this frame: the NIS and residuals
    /// of its matches with tracks that were detected last frame (their
    /// prediction is good), and which visible tracks it matched. Call it
    /// before the matches update the tracks.
    pub fn observe(
        &mut self,
        c: usize,
        camera: &Camera,
        tracks: &[Track],
        cands: &[Candidate],
        assoc: &Association,
        scratch: &AssocScratch,
    ) {
        let [lambda, base] = self.forget;
        let n = tracks.len();
        if self.seen.len() != self.cameras.len() * n {
            self.seen.clear();
            self.seen.resize(self.cameras.len() * n, 0);
            self.tracks = n;
        }
        let Some(s) = self.cameras.get_mut(c) else {
            return;
        };
        let seen = &mut self.seen[c * n..(c + 1) * n];
        for (i, t) in tracks.iter().enumerate() {
            if t.is_active() && scratch.mean_box_in_image(i, camera) {
                seen[i] = 1;
            }
        }
        let learn = s.status.is_none_or(|st| st == CameraStatus::Ok);
        for m in &assoc.matches {
            let track = &tracks[m.track];
            if !track.is_active() {
                continue;
            }
            let Some(inn) = scratch.innovation(m) else {
                continue;
            };
            seen[m.track] |= 2;
            // Between sampled frames only what the `dead` test counts.
            if !self.sampling {
                continue;
            }
            let cand = &cands[m.candidate];
            if cand.floor.iter().all(|v| v.is_finite()) {
                let from = [camera.centre.x, camera.centre.y];
                let spin = if track.hits >= self.lag_min_hits {
                    let (p, v) = (track.kin.centre(), track.kin.velocity());
                    let d = [p.x - from[0], p.y - from[1]];
                    (d[0] * v.y - d[1] * v.x) / (d[0] * d[0] + d[1] * d[1])
                } else {
                    f64::NAN
                };
                self.floor.push(FloorMatch {
                    track: m.track as u32,
                    camera: c as u32,
                    floor: [cand.floor.x, cand.floor.y],
                    std: cand.floor_std,
                    from,
                    spin,
                });
            }
            let z = &cand.z;
            s.nis.add(inn.mahalanobis2(z), lambda);
            // Centre residual of the box: the mean of its edges' residuals.
            let (w, h) = (exp(z[2]), exp(z[3]));
            let (wh, hh) = (exp(inn.z_hat[2]), exp(inn.z_hat[3]));
            let rx = (z[0] + 0.5 * w) - (inn.z_hat[0] + 0.5 * wh);
            let ry = (z[1] + 0.5 * h) - (inn.z_hat[1] + 0.5 * hh);
            s.res_x.add(rx, lambda);
            s.res_y.add(ry, lambda);
            if learn {
                s.base_x.add(rx, base);
                s.base_y.add(ry, base);
            }
            if track.hits < self.lag_min_hits {
                continue;
            }
            // The image velocity of the track's centre, by projecting where
            // it will be a tenth of a second on; residual and velocity in
            // predicted box heights, so near and far people weigh alike (a
            // box's noise grows with its size).
            let (p, v) = (track.kin.centre(), track.kin.velocity());
            let (Some(a), Some(b)) = (camera.project(&p), camera.project(&(p + 0.1 * v))) else {
                continue;
            };
            let scale = 1.0 / hh.max(1.0);
            let r = [rx * scale, ry * scale];
            let vi = [(b.x - a.x) * 10.0 * scale, (b.y - a.y) * 10.0 * scale];
            s.lag.add(r, vi, 1.0, lambda);
        }
    }

    /// The matched fraction and the `dead` run of every camera that was on,
    /// counted over the tracks that it could see and another camera matched.
    fn count_matches(&mut self) {
        let (n, lambda) = (self.tracks, Forget::per_sample(self.lambda));
        let cams = self.cameras.len();
        if n == 0 || self.seen.len() < cams * n {
            return;
        }
        // How many cameras matched each track: "another camera matched it"
        // is then that count without the camera's own match, so the whole
        // count costs cameras x tracks.
        let mut matched_by = std::mem::take(&mut self.xs);
        matched_by.clear();
        matched_by.resize(n, 0.0);
        for c in 0..cams {
            for (i, m) in matched_by.iter_mut().enumerate() {
                *m += f64::from(self.seen[c * n + i] >> 1 & 1);
            }
        }
        for c in 0..cams {
            if !self.cameras[c].on {
                continue;
            }
            let (mut to_see, mut hits) = (0usize, 0usize);
            for (i, by) in matched_by.iter().enumerate() {
                let mine = self.seen[c * n + i];
                let hit = mine >> 1 & 1;
                if mine & 1 != 0 && *by - f64::from(hit) > 0.0 {
                    to_see += 1;
                    hits += usize::from(hit);
                    self.cameras[c].matched.add(f64::from(hit), lambda);
                }
            }
            let s = &mut self.cameras[c];
            if to_see == 0 {
                continue;
            }
            if 4 * hits < to_see {
                s.run_seen += to_see as f64;
                s.run_hits += hits as f64;
                s.run_dets += s.dets_now as f64;
                s.run_frames += 1;
                s.run_most = s.run_most.max(to_see);
            } else {
                s.run_seen = 0.0;
                s.run_hits = 0.0;
                s.run_dets = 0.0;
                s.run_frames = 0;
                s.run_most = 0;
            }
            s.alive_frames = if 2 * hits >= to_see {
                s.alive_frames + 1
            } else {
                0
            };
        }
        self.xs = matched_by;
    }

    /// Each camera against its partners: for every track that two cameras
    /// matched this frame, the angle about the first camera from its floor
    /// point to the second's ([`Partner`]). Unlike a residual against the
    /// tracks, this is free of the camera's own influence: a bumped camera
    /// pulls the tracks, so the healthy cameras' residuals against the
    /// tracks move too (and they were set aside: issue 25), but their floor
    /// points still agree with each other's.
    fn agreement(&mut self) {
        let mut floor = std::mem::take(&mut self.floor);
        floor.sort_unstable_by_key(|m| (m.track, m.camera));
        let [lambda, base] = self.forget;
        let mut judges = std::mem::take(&mut self.judges);
        judges.clear();
        judges.extend(self.cameras.iter().map(CameraState::judges));
        for group in floor.chunk_by(|a, b| a.track == b.track) {
            for m in group {
                let Some(s) = self.cameras.get_mut(m.camera as usize) else {
                    continue;
                };
                let learn_self = s.status.is_none_or(|st| st == CameraStatus::Ok);
                let (p, c) = (m.floor, m.from);
                let dp = [p[0] - c[0], p[1] - c[1]];
                // New partners first, in the group's order while there is
                // room; then every partner that matched this track, found
                // in the group (sorted by camera). A camera is compared
                // with at most MAX_PARTNERS others, so a track matched by
                // `k` cameras costs `k` searches, not `k^2` comparisons.
                for o in group.iter().filter(|o| o.camera != m.camera) {
                    if s.partners.len() >= MAX_PARTNERS {
                        break;
                    }
                    if !s.partners.iter().any(|q| q.camera == o.camera) {
                        s.partners.push(Partner {
                            camera: o.camera,
                            now: Moments::default(),
                            base: Moments::default(),
                            lag: PairLag::default(),
                        });
                    }
                }
                for k in 0..s.partners.len() {
                    let Ok(i) = group.binary_search_by_key(&s.partners[k].camera, |g| g.camera)
                    else {
                        continue;
                    };
                    let o = &group[i];
                    // Two boxes given to one track by two cameras need not
                    // be of one person (a wrong association): points this
                    // far apart are not compared.
                    if two_people([o.floor[0] - p[0], o.floor[1] - p[1]], m.std, o.std) {
                        continue;
                    }
                    let dq = [o.floor[0] - c[0], o.floor[1] - c[1]];
                    let angle =
                        small_angle(dp[0] * dq[1] - dp[1] * dq[0], dp[0] * dq[0] + dp[1] * dq[1]);
                    if !angle.is_finite() {
                        continue;
                    }
                    let sample = angle.clamp(-AGREE_MAX, AGREE_MAX);
                    // Weighted by the inverse variance of the angle: the
                    // two floor points' stds over the range (a far or
                    // grazing person's point says little).
                    let range2 = dp[0] * dp[0] + dp[1] * dp[1];
                    let var = (m.std * m.std + o.std * o.std).max(MIN_FLOOR_VAR) / range2.max(1e-6);
                    let weight = 1.0 / var.max(1e-12);
                    let pair = &mut s.partners[k];
                    pair.now.add_weighted(sample, weight, lambda);
                    if m.spin.is_finite() {
                        pair.lag.add(sample, m.spin, lambda);
                    }
                    if learn_self && judges.get(o.camera as usize).copied().unwrap_or(false) {
                        pair.base.add_weighted(sample, weight, base);
                    }
                }
            }
        }
        floor.clear();
        self.floor = floor;
        self.judges = judges;
    }

    /// The forgetting factor of the long-run means.
    fn baseline_lambda(&self) -> f64 {
        1.0 - 1.0 / (BASELINE_WINDOWS * self.params.window.max(1.0))
    }

    /// Decides every camera's state at the end of the frame.
    pub fn end_frame(&mut self) {
        self.count_matches();
        if self.sampling {
            self.agreement();
        } else if !self.cameras.iter().any(CameraState::may_change) {
            // No new residuals or angles, and nothing the frozen and dead
            // tests count moved: every state stays.
            return;
        }
        let frame = self.frame;
        for s in self.cameras.iter_mut().filter(|s| s.on) {
            let enough = |m: &Moments| m.samples() >= MIN_SAMPLES;
            s.lag_now = if s.lag.samples() >= MIN_SAMPLES {
                s.lag.lag()
            } else {
                (f64::NAN, f64::NAN)
            };
            s.now = [
                if enough(&s.nis) {
                    s.nis.mean()
                } else {
                    f64::NAN
                },
                s.lag_now.0,
                if enough(&s.matched) {
                    s.matched.mean()
                } else {
                    f64::NAN
                },
            ];
        }
        // One sort per statistic over the cameras that are on and in good
        // standing (`ok` or `lagging`: a camera found wrong is judged, it
        // does not judge, so a bumped camera's own misfit is not the
        // yardstick of the others); each camera's reference is the median
        // of the others (itself left out).
        for (k, pool) in self.pools.iter_mut().enumerate() {
            pool.fill(
                self.cameras
                    .iter()
                    .filter(|s| s.on && s.judges())
                    .map(|s| Some(s.now[k])),
            );
        }
        let (z_on, z_off) = (self.params.sigmas, 0.5 * self.params.sigmas);
        let dead_frames = DEAD_FRAMES.max((DEAD_SECONDS * self.params.fps).ceil() as usize);
        let thresholds = self.thresholds();
        let mut buf = std::mem::take(&mut self.votes);
        for c in 0..self.cameras.len() {
            let s = &self.cameras[c];
            if !s.on {
                continue;
            }
            let own = |k: usize| s.judges().then_some(s.now[k]);
            let [nis_ref, lag_ref, matched_ref] =
                std::array::from_fn(|k| self.pools[k].others(own(k), MIN_OTHERS));
            let current = s.status.unwrap_or(CameraStatus::Ok);
            // Each test: (entering, staying).
            let frozen = (s.repeats >= FROZEN_REPEATS, s.repeats > 0);
            // Matching almost nothing the others see: dead when the camera
            // has hardly any boxes, drifted when it has boxes enough for
            // those people but none fits (a camera turned far off).
            let unmatched = match matched_ref {
                Some(p) => {
                    let p = p.clamp(0.05, DEAD_P_MAX);
                    let chance = chernoff_below(s.run_hits, s.run_seen, p);
                    chance < DEAD_CHANCE && s.run_frames >= dead_frames && s.run_most >= 3
                }
                None => false,
            };
            let has_boxes = s.run_dets >= MISFIT_BOXES * s.run_seen;
            let not_alive = s.alive_frames < ALIVE_FRAMES;
            let dead = (
                unmatched && !has_boxes,
                match matched_ref {
                    Some(_) => not_alive && !s.misfit,
                    None => current == CameraStatus::Dead,
                },
            );
            let misfit = (unmatched && has_boxes, s.misfit && not_alive);
            // The partner tests: a camera is bumped (or late) when it
            // disagrees with (or trails) most of its partners in good
            // standing, at least two, where a healthy camera disagrees only
            // with the bumped (or late) one.
            let mut votes = Disagreement::default();
            s.shift_votes(&self.cameras, thresholds, &mut buf, &mut votes);
            let most = |n: usize, of: usize| of >= MIN_OTHERS && 2 * n > of;
            let min_lag = thresholds.min_lag;
            let (lag_on, lag_off) = thresholds.lag_z;
            // The partners' lag fits only when the lag against the tracks
            // would make the camera `lagging`: they decide nothing else.
            let mut confirmed = || {
                s.lag_votes(&self.cameras, &mut buf[2], &mut votes);
                most(votes.late, votes.timed) && votes.lag_sigmas > CONFIRM_SIGMAS
            };
            let lagging = match (lag_ref, s.lag_now.0.is_finite()) {
                (Some(r), true) => {
                    let (l, se) = s.lag_now;
                    let d = l - r;
                    let z = d / se.max(1e-9);
                    (
                        z > lag_on && d > min_lag && confirmed(),
                        z > lag_off && d > 0.5 * min_lag,
                    )
                }
                _ => (false, current == CameraStatus::Lagging),
            };
            let nis_test = match (nis_ref, s.nis.samples() >= MIN_SAMPLES) {
                (Some(r), true) => {
                    let m = s.nis.mean();
                    let z = (m - r) / s.nis.std_error().max(1e-9);
                    (
                        z > z_on && m > DRIFT_RATIO * r,
                        z > z_off && m > DRIFT_RATIO_OFF * r,
                    )
                }
                _ => (false, false),
            };
            let shift_test = (
                votes.sigmas.abs() > z_on
                    && votes.scatter.abs() > SHIFT_SCATTER
                    && most(votes.entering, votes.compared),
                votes.sigmas.abs() > z_off
                    && votes.scatter.abs() > SHIFT_SCATTER_OFF
                    && most(votes.staying, votes.compared),
            );
            let drifted = (
                nis_test.0 || shift_test.0 || misfit.0,
                nis_test.1
                    || shift_test.1
                    || misfit.1
                    || (current == CameraStatus::Drifted && nis_ref.is_none()),
            );
            let tests = [
                (CameraStatus::Frozen, frozen),
                (CameraStatus::Dead, dead),
                (CameraStatus::Lagging, lagging),
                (CameraStatus::Drifted, drifted),
            ];
            let stays = tests.iter().any(|(st, (_, stay))| *st == current && *stay);
            let next = if stays {
                current
            } else {
                tests
                    .iter()
                    .find(|(_, (enter, _))| *enter)
                    .map_or(CameraStatus::Ok, |(st, _)| *st)
            };
            let s = &mut self.cameras[c];
            if s.status.is_none() {
                s.status = Some(CameraStatus::Ok);
                s.since = frame;
            }
            if next != current {
                s.misfit = next == CameraStatus::Drifted && misfit.0;
                s.status = Some(next);
                s.since = frame;
                s.events.push(HealthEvent {
                    frame,
                    status: next,
                });
                self.changed.push(c);
            } else if next != CameraStatus::Drifted {
                s.misfit = false;
            }
        }
        self.votes = buf;
    }

    /// The thresholds of the partner tests.
    fn thresholds(&self) -> Thresholds {
        let z = self.params.sigmas;
        Thresholds {
            lag_z: (LAG_SIGMAS_FACTOR * z, LAG_SIGMAS_FACTOR * 0.5 * z),
            min_lag: LAG_FRAMES / self.params.fps,
            confirm: CONFIRM_SIGMAS,
        }
    }

    /// Every camera's health as of the last frame, named after `cameras`.
    /// The others' medians come from one sort per statistic over every
    /// camera, so the report costs `C log C` for `C` cameras.
    pub fn report(&self, cameras: &[Camera]) -> Vec<CameraHealth> {
        let nis = |s: &CameraState| (s.nis.samples() >= MIN_SAMPLES).then(|| s.nis.mean());
        let lag = |s: &CameraState| (s.lag.samples() >= MIN_SAMPLES).then(|| s.lag.lag().0);
        let (mut nis_pool, mut lag_pool) = (Pool::default(), Pool::default());
        nis_pool.fill(self.cameras.iter().map(nis));
        lag_pool.fill(self.cameras.iter().map(lag));
        let thresholds = self.thresholds();
        self.cameras
            .iter()
            .zip(cameras)
            .map(|(s, cam)| {
                let lag_ref = lag_pool.others(lag(s), 1).unwrap_or(0.0);
                let nis_ref = nis_pool.others(nis(s), 1).unwrap_or(f64::NAN);
                let (l, lag_se) = s.lag.lag();
                let (shift, scatter, shift_se) = match s.shift() {
                    Some((d, se, sc)) => (d, sc, se),
                    None => ([f64::NAN; 2], f64::NAN, f64::NAN),
                };
                let size = shift[0].hypot(shift[1]);
                let votes = s.disagreement(&self.cameras, thresholds, &mut Default::default());
                CameraHealth {
                    shift_px: shift,
                    shift_scatter: size / scatter,
                    shift_sigmas: size / shift_se,
                    agreement_deg: votes.median_move.to_degrees(),
                    partners_disagreeing: [votes.entering, votes.compared],
                    nis_sigmas: (s.nis.mean() - nis_ref) / s.nis.std_error(),
                    lag_sigmas: (l - lag_ref) / lag_se,
                    partner_lag_s: votes.median_lag,
                    partner_lag_sigmas: votes.lag_sigmas,
                    agreement_scatter: votes.scatter,
                    agreement_sigmas: votes.sigmas,
                    name: cam.name.clone(),
                    status: s.status.unwrap_or(CameraStatus::Ok),
                    since_frame: if s.status.is_some() {
                        s.since
                    } else {
                        self.first.unwrap_or(0)
                    },
                    nis_mean: s.nis.mean(),
                    nis_others: nis_ref,
                    residual_px: [s.res_x.mean(), s.res_y.mean()],
                    matched_fraction: s.matched.mean(),
                    lag_s: l - lag_ref,
                    events: s.events.clone(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_of_a_constant_have_no_error() {
        let mut m = Moments::default();
        for _ in 0..50 {
            m.add(3.0, Forget::per_sample(0.99));
        }
        assert!((m.mean() - 3.0).abs() < 1e-12);
        assert!(m.std_error() < 1e-6);
        // Fifty samples in a window of 100: close to 50 effective ones.
        assert!((40.0..=50.0).contains(&m.samples()), "{}", m.samples());
    }

    #[test]
    fn an_image_lag_fit_finds_the_slope_and_ignores_an_offset() {
        let mut f = ImageLag::default();
        let mut rng = crate::numeric::rng::Rng::new(7);
        let mut uniform = move || rng.uniform() - 0.5;
        for _ in 0..500 {
            let v = [2.0 * uniform(), 2.0 * uniform()];
            // 80 ms late, 30 cm off to the side, ~2 cm noise.
            let r = [
                0.3 - 0.08 * v[0] + 0.07 * uniform(),
                -0.08 * v[1] + 0.07 * uniform(),
            ];
            f.add(r, v, 1.0, Forget::per_sample(0.99));
        }
        let (lag, se) = f.lag();
        assert!((lag - 0.08).abs() < 4.0 * se, "lag {lag} se {se}");
        assert!(se > 1e-4 && se < 0.01, "se {se}");
    }

    #[test]
    fn a_partner_lag_fit_finds_the_slope_and_ignores_an_offset() {
        let mut f = PairLag::default();
        let mut rng = crate::numeric::rng::Rng::new(7);
        let mut uniform = move || rng.uniform() - 0.5;
        for _ in 0..500 {
            // 80 ms late against its partner, a constant bias of 0.3 rad,
            // noise of 0.07 rad; angular velocities up to 1 rad/s.
            let v = 2.0 * uniform();
            let r = 0.3 + 0.08 * v + 0.07 * uniform();
            f.add(r, v, Forget::per_sample(0.99));
        }
        let (lag, se) = f.lag();
        assert!((lag - 0.08).abs() < 4.0 * se, "lag {lag} se {se}");
        assert!(se > 1e-4 && se < 0.01, "se {se}");
    }

    #[test]
    fn leave_one_out_medians_are_the_others_medians() {
        let mut state = 7u64;
        let mut next = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) % 50) as f64
        };
        for n in 1..12 {
            let values: Vec<f64> = (0..n).map(|_| next()).collect();
            let mut pool = Pool::default();
            pool.fill(values.iter().map(|v| Some(*v)));
            for (i, v) in values.iter().enumerate() {
                let mut others: Vec<f64> = values
                    .iter()
                    .enumerate()
                    .filter(|&(k, _)| k != i)
                    .map(|(_, x)| *x)
                    .collect();
                let want = median(&mut others);
                match pool.others(Some(*v), 1) {
                    Some(got) => assert_eq!(got, want, "{values:?} without {i}"),
                    None => assert!(others.is_empty()),
                }
            }
            // A camera without a value: the median of all.
            let mut all = values.clone();
            assert_eq!(pool.others(None, 1), Some(median(&mut all)));
        }
        assert_eq!(Pool::default().others(None, 1), None);
    }

    #[test]
    fn the_pair_gate_without_hypot_answers_as_hypot_does() {
        let reference = |d: [f64; 2], a: f64, b: f64| {
            d[0].hypot(d[1]) > PAIR_GATE_M + PAIR_GATE_SIGMAS * a.hypot(b)
        };
        let mut rng = crate::numeric::rng::Rng::new(11);
        let mut cases: Vec<([f64; 2], f64, f64)> = Vec::new();
        for _ in 0..20_000 {
            let (a, b) = (0.5 * rng.uniform(), 0.5 * rng.uniform());
            let limit = PAIR_GATE_M + PAIR_GATE_SIGMAS * a.hypot(b);
            let turn = std::f64::consts::TAU * rng.uniform();
            // Gaps anywhere, and gaps at the gate to the last few bits,
            // where the square roots and `hypot` may round apart.
            let gap = if rng.uniform() < 0.5 {
                3.0 * limit * rng.uniform()
            } else {
                let ulps = (rng.uniform() * 16.0).floor() - 8.0;
                limit * (1.0 + ulps * f64::EPSILON)
            };
            cases.push(([gap * turn.cos(), gap * turn.sin()], a, b));
        }
        let odd = [0.0, -0.0, 1e-170, -1e-300, 1e200, f64::INFINITY, f64::NAN];
        for &x in &odd {
            for &y in &odd {
                cases.push(([x, y], 0.1, 0.2));
                cases.push(([0.3, 0.4], x, y));
                cases.push(([x, 0.6], y, 0.0));
            }
        }
        for (d, a, b) in cases {
            assert_eq!(two_people(d, a, b), reference(d, a, b), "{d:?} {a} {b}");
        }
    }

    /// A camera with partners of every kind: too few samples, moved, not
    /// moved, lagging, and in and out of good standing.
    fn cameras_with_partners(seed: u64) -> Vec<CameraState> {
        let mut rng = crate::numeric::rng::Rng::new(seed);
        let mut cameras = vec![CameraState::default(); 8];
        cameras[3].status = Some(CameraStatus::Drifted);
        cameras[5].status = Some(CameraStatus::Lagging);
        for k in 1..8u32 {
            let mut p = Partner {
                camera: k,
                now: Moments::default(),
                base: Moments::default(),
                lag: PairLag::default(),
            };
            let samples = (rng.uniform() * 200.0) as usize;
            let (moved, late) = (0.05 * rng.normal(), 0.2 * rng.normal());
            for i in 0..samples {
                let spin = rng.normal();
                let x = 0.02 * rng.normal() + if i > samples / 2 { moved } else { 0.0 };
                let weight = 0.5 + rng.uniform();
                p.now.add_weighted(x, weight, Forget::per_sample(0.99));
                p.base.add_weighted(x, weight, Forget::per_sample(0.999));
                p.lag.add(x + late * spin, spin, Forget::per_sample(0.99));
            }
            cameras[0].partners.push(p);
        }
        cameras
    }

    /// The partner votes as one loop computed them before they were split
    /// (issue 25's version, with the second pass over the partners).
    fn votes_in_two_passes(
        s: &CameraState,
        cameras: &[CameraState],
        t: Thresholds,
    ) -> Disagreement {
        let mut out = Disagreement::default();
        let (mut moves, mut sizes, mut lags) = (Vec::new(), Vec::new(), Vec::new());
        let (mut z_sum, mut lag_z_sum) = (0.0, 0.0);
        let judged = |p: &&Partner| cameras[p.camera as usize].judges();
        for p in s.partners.iter().filter(judged) {
            if let Some((d, se, scatter)) = p.shift() {
                out.compared += 1;
                z_sum += d / se.max(1e-12);
                moves.push(d);
                sizes.push(d / scatter.max(1e-12));
            }
            let (l, se) = p.lag.lag();
            if l.is_finite() {
                out.timed += 1;
                lag_z_sum += l / se.max(1e-12);
                lags.push(l);
                out.late += usize::from(l > 0.0);
            }
        }
        if out.compared > 0 {
            let n = out.compared as f64;
            out.sigmas = z_sum / n.sqrt();
            out.scatter = sizes.iter().sum::<f64>() / n;
            let sign = out.scatter.signum();
            for p in s.partners.iter().filter(judged) {
                if let Some((d, se, _)) = p.shift() {
                    let z = sign * d / se.max(1e-12);
                    out.entering += usize::from(z > t.confirm);
                    out.staying += usize::from(z > 0.5 * t.confirm);
                }
            }
        } else {
            (out.sigmas, out.scatter) = (f64::NAN, f64::NAN);
        }
        out.lag_sigmas = match out.timed {
            0 => f64::NAN,
            n => lag_z_sum / (n as f64).sqrt(),
        };
        out.median_move = median(&mut moves);
        out.median_lag = median(&mut lags);
        out
    }

    #[test]
    fn split_partner_votes_equal_the_two_pass_votes() {
        let t = Thresholds {
            lag_z: (8.0, 4.0),
            min_lag: 0.06,
            confirm: CONFIRM_SIGMAS,
        };
        let bits = |d: &Disagreement| {
            let f = [
                d.sigmas,
                d.scatter,
                d.median_move,
                d.lag_sigmas,
                d.median_lag,
            ];
            let n = [d.compared, d.entering, d.staying, d.timed, d.late];
            (f.map(f64::to_bits), n)
        };
        let mut buf = Default::default();
        let mut voted = 0;
        for seed in 0..200 {
            let cameras = cameras_with_partners(seed);
            let want = votes_in_two_passes(&cameras[0], &cameras, t);
            let got = cameras[0].disagreement(&cameras, t, &mut buf);
            assert_eq!(bits(&got), bits(&want), "seed {seed}: {got:?} {want:?}");
            // And the frame's decision, which takes the angle votes alone.
            let mut shift = Disagreement::default();
            cameras[0].shift_votes(&cameras, t, &mut buf, &mut shift);
            assert_eq!(
                (shift.compared, shift.entering, shift.staying),
                (want.compared, want.entering, want.staying)
            );
            assert_eq!(shift.sigmas.to_bits(), want.sigmas.to_bits());
            voted += usize::from(want.entering > 0 && want.timed > 0);
        }
        // The cases exercise the votes, not only empty partners.
        assert!(voted > 20, "{voted}");
    }

    #[test]
    fn small_angles_are_atan2_to_a_unit_in_the_last_place() {
        let mut rng = crate::numeric::rng::Rng::new(5);
        let mut worst = 0.0f64;
        for _ in 0..200_000 {
            let x = 10f64.powf(6.0 * rng.uniform() - 3.0);
            let t = SMALL_ANGLE_TAN * (2.0 * rng.uniform() - 1.0);
            let y = t * x;
            let (got, want) = (small_angle(y, x), y.atan2(x));
            let ulp = f64::from_bits(want.abs().to_bits() + 1) - want.abs();
            worst = worst.max((got - want).abs() / ulp);
        }
        assert!(worst <= 1.0, "{worst} units in the last place");
        // Outside its range it is atan2 itself.
        for (y, x) in [
            (1.0, 1.0),
            (-1.0, 0.5),
            (0.1, -1.0),
            (0.0, -0.0),
            (-0.0, 0.0),
            (-0.0, 2.0),
        ] {
            assert_eq!(small_angle(y, x).to_bits(), y.atan2(x).to_bits(), "{y} {x}");
        }
        for (y, x) in [(f64::NAN, 1.0), (1.0, f64::NAN), (f64::INFINITY, 1.0)] {
            let (got, want) = (small_angle(y, x), y.atan2(x));
            assert!(got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()));
        }
    }

    #[test]
    fn a_repeated_sample_is_the_sample_added_that_many_times() {
        for lambda in [0.0, 0.5, 0.99, 0.999] {
            for g in 1..=6u32 {
                let (mut once, mut each) = (Moments::default(), Moments::default());
                let (mut lag_once, mut lag_each) = (PairLag::default(), PairLag::default());
                let repeated = Forget::repeated(lambda, f64::from(g));
                for (k, x) in [0.3, -1.2, 2.5, 0.7].into_iter().enumerate() {
                    let weight = 0.5 + k as f64;
                    once.add_weighted(x, weight, repeated);
                    lag_once.add(x, 2.0 * x + 1.0, repeated);
                    for _ in 0..g {
                        each.add_weighted(x, weight, Forget::per_sample(lambda));
                        lag_each.add(x, 2.0 * x + 1.0, Forget::per_sample(lambda));
                    }
                }
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
                let (a, b) = (once, each);
                assert!(
                    close(a.w, b.w) && close(a.w2, b.w2) && close(a.s, b.s) && close(a.s2, b.s2),
                    "lambda {lambda} g {g}: {a:?} {b:?}"
                );
                let (a, b) = (lag_once, lag_each);
                assert!(
                    close(a.w2, b.w2) && close(a.srv, b.srv) && close(a.svv, b.svv),
                    "lambda {lambda} g {g}: {a:?} {b:?}"
                );
            }
        }
        // One sample forgets as the plain update does, to the bit.
        let mut m = Moments::default();
        let (mut w, mut w2, mut sum) = (0.0f64, 0.0f64, 0.0f64);
        for x in [0.25, 1.5, -3.0] {
            m.add_weighted(x, 0.7, Forget::repeated(0.99, 1.0));
            w = 0.99 * w + 0.7;
            w2 = 0.99 * 0.99 * w2 + 0.7 * 0.7;
            sum = 0.99 * sum + 0.7 * x;
        }
        assert_eq!(
            [m.w, m.w2, m.s].map(f64::to_bits),
            [w, w2, sum].map(f64::to_bits)
        );
    }

    #[test]
    fn frames_are_sampled_by_elapsed_time() {
        let sampled = |fps: f64, numbers: &[i64]| {
            let params = HealthParams {
                window: 100.0,
                sigmas: 5.0,
                protect: true,
                fps,
            };
            let mut h = Health::new(2, params);
            let mut out = Vec::new();
            for &n in numbers {
                h.begin_frame(&Frame::new(n, vec![None, None]));
                if h.sampling {
                    out.push((n, h.forget[0].a));
                }
                h.end_frame();
            }
            out
        };
        let every = |fps: f64| -> Vec<i64> {
            let frames: Vec<i64> = (0..10).collect();
            sampled(fps, &frames).iter().map(|s| s.0).collect()
        };
        // At 25 fps every second frame (0.08 s apart), at 30 fps every
        // third (0.1 s), at 4 or 10 fps every one.
        assert_eq!(every(25.0), [0, 2, 4, 6, 8]);
        assert_eq!(every(30.0), [0, 3, 6, 9]);
        assert_eq!(every(4.0), (0..10).collect::<Vec<_>>());
        assert_eq!(every(10.0), (0..10).collect::<Vec<_>>());
        // A sample stands for the frames since the last, at most a stride's
        // (three at 30 fps), and one after a frame number that went back.
        let lambda: f64 = 0.99;
        let three = 1.0 + lambda + lambda * lambda;
        let got = sampled(30.0, &[0, 1, 2, 3, 40, 41, 43, 7]);
        assert_eq!(
            got.iter().map(|s| s.0).collect::<Vec<_>>(),
            [0, 3, 40, 43, 7]
        );
        for (s, want) in got.iter().zip([1.0, three, three, three, 1.0]) {
            assert!((s.1 - want).abs() < 1e-12, "{got:?}");
        }
    }

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
