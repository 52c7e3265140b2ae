//! Online estimation of a camera's constant clock offset from its matched
//! boxes.
//!
//! A camera whose times say `t` but whose image was really taken at
//! `t + delta` shows a walking person where the track will be `delta`
//! later: the floor point of its box sits at `p(t) + v delta`, with `p` and
//! `v` the track's floor position and velocity predicted to `t`. So every
//! match gives a scalar measurement of the offset, the floor residual
//! regressed on the velocity:
//!
//! ```text
//! y = applied + (v . r) / |v|^2,   var(y) = var(r) / |v|^2
//! ```
//!
//! where `r` is the residual (box floor point minus predicted track floor
//! position) at the corrected time `t + applied`. [`OffsetEstimator`] fuses
//! them with a scalar Kalman filter: the offset is a constant with a small
//! random walk (so the estimate can follow what the correction itself
//! changes: once applied, the track absorbs the camera's boxes differently).
//! Slow tracks say little (`var(y)` grows as `1 / |v|^2`), a standing person
//! nothing, and matches slower than `min_speed` are not used at all (their
//! residual is mostly box noise and body sway).
//!
//! Only offsets between cameras are observable: a clock offset common to
//! all cameras moves every box and every track alike, and so does a lag of
//! the tracks themselves (a filter whose velocity decays trails a walking
//! person, which makes every camera look late). So every camera is
//! estimated, and the tracker applies and reports each camera's estimate
//! minus the reference camera's (the first of the calibration): the common
//! part cancels. The caller says which correction was in effect for each
//! measurement (`applied`), so the estimator itself holds no policy.

/// The running estimate of one camera's clock offset (seconds).
#[derive(Debug, Clone, PartialEq)]
pub struct OffsetEstimator {
    mean: f64,
    var: f64,
    /// Random-walk variance per second of the offset (s^2 / s).
    drift: f64,
    /// Matches slower than this (m/s) are not used.
    min_speed: f64,
    /// Measurements used.
    used: usize,
}

impl OffsetEstimator {
    /// An estimate with prior `N(0, prior_std^2)`, a random walk of
    /// `drift_std` s per sqrt(s), ignoring matches slower than `min_speed`
    /// m/s.
    pub fn new(prior_std: f64, drift_std: f64, min_speed: f64) -> Self {
        OffsetEstimator {
            mean: 0.0,
            var: prior_std * prior_std,
            drift: drift_std * drift_std,
            min_speed,
            used: 0,
        }
    }

    /// Lets `seconds` of time pass: the offset may have drifted.
    pub fn time_passes(&mut self, seconds: f64) {
        self.var += self.drift * seconds.abs();
    }

    /// One match: `velocity` and `residual` on the floor (m/s, m), the
    /// residual taken at the camera's time corrected by `applied` seconds,
    /// `residual_var` its variance per axis (m^2). Returns whether it was
    /// used.
    pub fn observe(
        &mut self,
        velocity: [f64; 2],
        residual: [f64; 2],
        residual_var: f64,
        applied: f64,
    ) -> bool {
        let v2 = velocity[0] * velocity[0] + velocity[1] * velocity[1];
        // NaN fails both comparisons and is ignored too.
        let fast = v2 >= self.min_speed * self.min_speed;
        if !fast || residual_var.is_nan() || residual_var <= 0.0 {
            return false;
        }
        let y = applied + (velocity[0] * residual[0] + velocity[1] * residual[1]) / v2;
        let r = residual_var / v2;
        if !y.is_finite() || !r.is_finite() {
            return false;
        }
        let k = self.var / (self.var + r);
        self.mean += k * (y - self.mean);
        self.var *= 1.0 - k;
        self.used += 1;
        true
    }

    /// The estimated offset (s): add it to the camera's times.
    pub fn offset(&self) -> f64 {
        self.mean
    }

    /// Its standard deviation (s).
    pub fn std(&self) -> f64 {
        self.var.sqrt()
    }

    /// Matches used so far.
    pub fn used(&self) -> usize {
        self.used
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (the simulator's lives a layer up).
    struct Rng(u64);

    impl Rng {
        fn uniform(&mut self) -> f64 {
            // xorshift64*
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.uniform()
        }
        fn gauss(&mut self) -> f64 {
            let (u, v) = (self.uniform().max(1e-300), self.uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    /// Residuals of a camera `delta` late, with floor noise `noise` (m), at
    /// random walking velocities; the estimate is applied as the tracker
    /// applies it.
    fn run(delta: f64, noise: f64, n: usize) -> OffsetEstimator {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut e = OffsetEstimator::new(0.2, 0.001, 0.3);
        for _ in 0..n {
            let (speed, heading) = (rng.range(0.0, 1.5), rng.range(-3.2, 3.2));
            let v = [speed * heading.cos(), speed * heading.sin()];
            // Applied once confident, as the tracker does.
            let applied = if e.std() < 0.005 { e.offset() } else { 0.0 };
            let left = delta - applied;
            let r = [
                v[0] * left + noise * rng.gauss(),
                v[1] * left + noise * rng.gauss(),
            ];
            e.observe(v, r, noise * noise, applied);
            e.time_passes(0.04);
        }
        e
    }

    #[test]
    fn converges_to_the_offset_within_its_std() {
        let e = run(0.06, 0.05, 2000);
        assert!((e.offset() - 0.06).abs() < 3.0 * e.std() + 1e-3, "{e:?}");
        assert!(e.std() < 0.005, "{e:?}");
        let e = run(-0.03, 0.05, 2000);
        assert!((e.offset() + 0.03).abs() < 3.0 * e.std() + 1e-3, "{e:?}");
    }

    #[test]
    fn no_offset_stays_near_zero() {
        let e = run(0.0, 0.05, 2000);
        assert!(e.offset().abs() < 3.0 * e.std() + 1e-3, "{e:?}");
    }

    #[test]
    fn slow_tracks_and_bad_values_are_ignored() {
        let mut e = OffsetEstimator::new(0.2, 0.0, 0.3);
        assert!(!e.observe([0.1, 0.1], [0.5, 0.5], 0.01, 0.0));
        assert!(!e.observe([1.0, 0.0], [f64::NAN, 0.0], 0.01, 0.0));
        assert!(!e.observe([1.0, 0.0], [0.1, 0.0], 0.0, 0.0));
        assert_eq!(e.used(), 0);
        // One match 0.1 s late moves the estimate towards 0.1 s.
        assert!(e.observe([1.0, 0.0], [0.1, 0.0], 0.01, 0.0));
        assert!(e.offset() > 0.0 && e.offset() < 0.1 && e.std() < 0.2);
        // With 0.1 s applied, a zero residual says 0.1 s too.
        let mut f = OffsetEstimator::new(0.2, 0.0, 0.3);
        f.observe([0.0, 1.0], [0.0, 0.0], 0.01, 0.1);
        assert!((f.offset() - e.offset()).abs() < 1e-12);
        let before = e.std();
        e.time_passes(1.0);
        assert_eq!(e.std(), before, "no drift configured");
    }
}
