//! Rauch-Tung-Striebel smoothing of one block of a track's state (the
//! kinematics, or one joint) over a run of consecutive frames.
//!
//! The filter's prediction is linear (`x -> F x`, `P -> F P F^T + Q`,
//! [`crate::tracker::motion::MotionModel`]); everything else it does in a
//! frame is an update that can only shrink the covariance: the box and
//! keypoint UKF updates, and the two pseudo-measurements applied at predict
//! time (floor contact on the kinematics, the body prior on each joint).
//! For the smoother those pseudo-measurements are measurements like the
//! others: the smoother needs only each frame's filtered Gaussian (after
//! every update) and the linear model between frames, and the unscented
//! smoother of a filter with linear dynamics is exactly this
//! Rauch-Tung-Striebel recursion on the filtered moments.
//!
//! A frame whose filtered covariance is *not* below the prediction from
//! the frame before was not an update of it. Either the tracker added the
//! spread of its shape-change mode (`tracker.shape_jump_std`, on the shape
//! and the centre height) when a match took that mode: then the frame is
//! smoothed with that spread in its transition ([`rts_with_jumps`]). Or it
//! replaced the state (a re-identified track starts again from its birth
//! boxes, a duplicate hands over a joint): the smoother does not smooth
//! across such a frame, the frames before it are smoothed as if the run
//! ended there (a *break*).

use crate::numeric::linalg::spd_solve;
use crate::tracker::state::Gaussian;
use nalgebra::SMatrix;

/// A linear-Gaussian transition `x' = F x + w`, `w ~ N(0, Q)`.
///
/// The motion models' `F` is the identity but for a few couplings
/// (position from velocity, a velocity's decay): products with `F` run
/// over its non-zero entries only, a ninth of a dense 9x9 product's work.
#[derive(Debug, Clone, PartialEq)]
pub struct Linear<const N: usize> {
    /// Transition matrix `F`.
    pub f: SMatrix<f64, N, N>,
    /// Process noise `Q`.
    pub q: SMatrix<f64, N, N>,
    /// `F`'s diagonal.
    diagonal: [f64; N],
    /// `F`'s non-zero entries off the diagonal: (row, column, value).
    off: Vec<(usize, usize, f64)>,
}

impl<const N: usize> Linear<N> {
    /// The transition with matrix `f` and noise `q`.
    pub fn new(f: SMatrix<f64, N, N>, q: SMatrix<f64, N, N>) -> Linear<N> {
        let mut off = Vec::new();
        for i in 0..N {
            for j in (0..N).filter(|&j| j != i && f[(i, j)] != 0.0) {
                off.push((i, j, f[(i, j)]));
            }
        }
        Linear {
            f,
            q,
            diagonal: std::array::from_fn(|i| f[(i, i)]),
            off,
        }
    }

    /// `F a`.
    pub fn times(&self, a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        let mut out = *a;
        for i in 0..N {
            let d = self.diagonal[i];
            if d != 1.0 {
                for j in 0..N {
                    out[(i, j)] *= d;
                }
            }
        }
        for &(i, k, v) in &self.off {
            for j in 0..N {
                out[(i, j)] += v * a[(k, j)];
            }
        }
        out
    }

    /// The prediction of `g` one step ahead.
    pub fn predict(&self, g: &Gaussian<N>) -> Gaussian<N> {
        self.predict_from(g, &self.times(&g.cov))
    }

    /// [`Linear::predict`] of `g` given `fp = F P` (the smoother needs
    /// that product again for its gain).
    fn predict_from(&self, g: &Gaussian<N>, fp: &SMatrix<f64, N, N>) -> Gaussian<N> {
        // F P F^T = F (F P)^T, as F P F^T is symmetric.
        let fpf = self.times(&fp.transpose());
        Gaussian {
            mean: self.f * g.mean,
            cov: symmetric(fpf + self.q),
        }
    }
}

/// A Cholesky factor `L` (`L L^T = A`) in nalgebra's column-major arrays
/// (`l[column][row]`, only the lower triangle meaningful), and the
/// reciprocals of its diagonal.
///
/// The smoother runs one such factor per joint and frame (25 joints on a
/// BODY_25 pose): column-oriented loops over fixed-size arrays, which the
/// compiler unrolls and vectorises, cost a fraction of indexed ones.
struct Factor<const N: usize> {
    l: [[f64; N]; N],
    inv_diag: [f64; N],
}

impl<const N: usize> Factor<N> {
    /// The factor of a symmetric `a`; `None` when `a` is not positive
    /// definite (also for a NaN pivot).
    fn of(a: &SMatrix<f64, N, N>) -> Option<Factor<N>> {
        let mut l = a.data.0;
        let mut inv_diag = [0.0; N];
        for j in 0..N {
            let (done, rest) = l.split_at_mut(j);
            let column = &mut rest[0];
            for earlier in done.iter() {
                let ljk = earlier[j];
                for (v, e) in column[j..].iter_mut().zip(&earlier[j..]) {
                    *v -= e * ljk;
                }
            }
            let d = column[j];
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            let r = 1.0 / d.sqrt();
            inv_diag[j] = r;
            for v in &mut column[j..] {
                *v *= r;
            }
        }
        Some(Factor { l, inv_diag })
    }

    /// `A^-1 b` in place: forward substitution with `L`, back substitution
    /// with `L^T`.
    fn solve(&self, x: &mut [f64; N]) {
        let l = &self.l;
        for k in 0..N {
            x[k] *= self.inv_diag[k];
            let xk = x[k];
            for i in k + 1..N {
                x[i] -= l[k][i] * xk;
            }
        }
        for i in (0..N).rev() {
            let mut s = x[i];
            for k in i + 1..N {
                s -= l[i][k] * x[k];
            }
            x[i] = s * self.inv_diag[i];
        }
    }

    /// `A^-1 B`, column by column.
    fn solve_columns(&self, b: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        let mut x = *b;
        for column in x.data.0.iter_mut() {
            self.solve(column);
        }
        x
    }
}

/// Relative slack of the test "the filtered covariance is below the
/// prediction": an update leaves `P_pred - P_filt = K S K^T`, positive
/// semi-definite but singular, and the tracker's rounding puts its zero
/// eigenvalues a little either side of zero.
const BELOW_SLACK: f64 = 1e-6;

/// Whether `filtered` can be an update of `predicted`: `predicted -
/// filtered` is positive semi-definite (up to `BELOW_SLACK` of the
/// prediction's diagonal).
pub fn is_update_of<const N: usize>(
    filtered: &SMatrix<f64, N, N>,
    predicted: &SMatrix<f64, N, N>,
) -> bool {
    let mut d = predicted - filtered;
    for i in 0..N {
        d[(i, i)] += BELOW_SLACK * predicted[(i, i)].abs() + f64::MIN_POSITIVE;
    }
    Factor::of(&d).is_some()
}

/// The smoothed Gaussians of `filtered` (consecutive frames, each the
/// filter's state after that frame's updates) under `model`, and the
/// number of breaks (see the module doc). The last frame keeps its filtered
/// state; every other frame `k`, with `x_p = F x_k`, `P_p = F P_k F^T + Q`
/// and the gain `C = P_k F^T P_p^-1`:
/// `x_k' = x_k + C (x_{k+1}' - x_p)`, `P_k' = P_k + C (P_{k+1}' - P_p) C^T`.
pub fn rts<const N: usize>(
    filtered: &[Gaussian<N>],
    model: &Linear<N>,
) -> (Vec<Gaussian<N>>, usize) {
    rts_with_jumps(filtered, model, None)
}

/// Most spreads of a jump mode tried on one frame: the tracker adds the
/// spread once per camera whose match took the mode.
pub const MAX_JUMPS: usize = 8;

/// A jump mode: adds the mode's spread to a prediction.
pub type Jump<'a, const N: usize> = &'a dyn Fn(&Gaussian<N>) -> Gaussian<N>;

/// [`rts`] for a filter with a jump mode: `jump` adds the mode's spread to
/// a prediction (the tracker's shape-change mode,
/// [`crate::tracker::motion::shape_jump`], once per camera that took it).
/// A frame whose filtered covariance is not below the prediction is tried
/// with one, two, ... [`MAX_JUMPS`] spreads added, and smoothed with the
/// first prediction it is below: the transition of that frame had the
/// mode's noise. Only when none fits is it a break.
pub fn rts_with_jumps<const N: usize>(
    filtered: &[Gaussian<N>],
    model: &Linear<N>,
    jump: Option<Jump<N>>,
) -> (Vec<Gaussian<N>>, usize) {
    let mut out = filtered.to_vec();
    let breaks = rts_in_place(&mut out, model, jump);
    (out, breaks)
}

/// [`rts_with_jumps`] in place: `chain` holds the filtered Gaussians and
/// comes out smoothed; returns the number of breaks.
pub fn rts_in_place<const N: usize>(
    chain: &mut [Gaussian<N>],
    model: &Linear<N>,
    jump: Option<Jump<N>>,
) -> usize {
    let mut breaks = 0;
    let Some(last) = chain.last() else {
        return 0;
    };
    // The filtered covariance of frame k + 1, kept before it is smoothed.
    let mut next_filtered = last.cov;
    for k in (0..chain.len() - 1).rev() {
        let (head, tail) = chain.split_at_mut(k + 1);
        let (now, next) = (&mut head[k], &tail[0]);
        let fp = model.times(&now.cov);
        let mut pred = model.predict_from(now, &fp);
        let mut fits = is_update_of(&next_filtered, &pred.cov);
        if let Some(jump) = jump {
            for _ in 0..MAX_JUMPS {
                if fits {
                    break;
                }
                pred = jump(&pred);
                fits = is_update_of(&next_filtered, &pred.cov);
            }
        }
        next_filtered = now.cov;
        // C^T = P_p^-1 (F P_k), as P_p and P_k are symmetric.
        let factor = fits.then(|| Factor::of(&pred.cov)).flatten();
        let Some(factor) = factor else {
            breaks += 1;
            continue;
        };
        let gain_t = factor.solve_columns(&fp);
        now.mean += gain_t.tr_mul(&(next.mean - pred.mean));
        now.cov = symmetric(now.cov + gain_t.tr_mul(&((next.cov - pred.cov) * gain_t)));
    }
    breaks
}

/// `(a + a^T) / 2`: products of symmetric matrices drift by rounding.
fn symmetric<const N: usize>(a: SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (a + a.transpose()) * 0.5
}

/// The Gaussians of a gap bridged between `start` (the state at the frame
/// before the gap) and `end` (an independent estimate of the state at the
/// frame after it, `gap + 1` steps later): `start` is predicted through the
/// gap, `end` is fused with the prediction as a measurement of the whole
/// state, and the smoother runs back over the gap. Returns the `gap`
/// Gaussians in between, or `None` when the fusion fails (a covariance not
/// positive definite).
pub fn bridge<const N: usize>(
    start: &Gaussian<N>,
    end: &Gaussian<N>,
    gap: usize,
    model: &Linear<N>,
) -> Option<Vec<Gaussian<N>>> {
    let mut chain = Vec::with_capacity(gap + 2);
    chain.push(start.clone());
    for _ in 0..=gap {
        let next = model.predict(chain.last()?);
        chain.push(next);
    }
    let pred = chain.last()?.clone();
    // K = P_p (P_p + R)^-1 with R the end's covariance: K^T = S^-1 P_p.
    let gain_t = spd_solve(&(pred.cov + end.cov), &pred.cov)?;
    let gain = gain_t.transpose();
    let fused = Gaussian {
        mean: pred.mean + gain * (end.mean - pred.mean),
        cov: symmetric(pred.cov - gain * pred.cov),
    };
    *chain.last_mut()? = fused;
    let (smoothed, _) = rts(&chain, model);
    Some(smoothed[1..=gap].to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// A 1D constant-velocity model, dt = 1, continuous white acceleration
    /// of density `s^2` (its `Q` is invertible, as the information form of
    /// the reference solution needs; the tracker's piecewise-constant `Q`
    /// is singular).
    fn cv(s: f64) -> Linear<2> {
        Linear::new(
            Matrix2::new(1.0, 1.0, 0.0, 1.0),
            Matrix2::new(1.0 / 3.0, 0.5, 0.5, 1.0) * (s * s),
        )
    }

    /// A Kalman filter over position measurements `z` (std `r`) from the
    /// prior `p0`: the filtered Gaussians.
    fn filter(z: &[Option<f64>], r: f64, p0: &Gaussian<2>, m: &Linear<2>) -> Vec<Gaussian<2>> {
        let mut out = Vec::new();
        let mut g = p0.clone();
        for (k, zk) in z.iter().enumerate() {
            if k > 0 {
                g = m.predict(&g);
            }
            if let Some(zk) = zk {
                let s = g.cov[(0, 0)] + r * r;
                let gain = g.cov.column(0) / s;
                g.mean += gain * (zk - g.mean[0]);
                g.cov -= gain * g.cov.row(0);
                g.cov = symmetric(g.cov);
            }
            out.push(g.clone());
        }
        out
    }

    fn prior() -> Gaussian<2> {
        Gaussian {
            mean: Vector2::new(0.0, 0.0),
            cov: Matrix2::new(4.0, 0.0, 0.0, 1.0),
        }
    }

    /// The textbook answer, computed independently: the joint Gaussian of
    /// all states and measurements in information form (a dense linear
    /// solve), whose marginals are the smoothed estimates.
    fn batch_least_squares(
        z: &[Option<f64>],
        r: f64,
        p0: &Gaussian<2>,
        m: &Linear<2>,
    ) -> Vec<Gaussian<2>> {
        let n = z.len();
        let dim = 2 * n;
        let mut h = nalgebra::DMatrix::<f64>::zeros(dim, dim);
        let mut b = nalgebra::DVector::<f64>::zeros(dim);
        let p0_inv = p0.cov.try_inverse().unwrap();
        h.view_mut((0, 0), (2, 2)).add_assign(&p0_inv);
        b.rows_mut(0, 2).add_assign(&(p0_inv * p0.mean));
        let q_inv = m.q.try_inverse().unwrap();
        for k in 0..n - 1 {
            // (x_{k+1} - F x_k)^T Q^-1 (x_{k+1} - F x_k)
            let a = -m.f;
            let (i, j) = (2 * k, 2 * k + 2);
            h.view_mut((i, i), (2, 2))
                .add_assign(&(a.transpose() * q_inv * a));
            h.view_mut((i, j), (2, 2))
                .add_assign(&(a.transpose() * q_inv));
            h.view_mut((j, i), (2, 2)).add_assign(&(q_inv * a));
            h.view_mut((j, j), (2, 2)).add_assign(&q_inv);
        }
        for (k, zk) in z.iter().enumerate() {
            if let Some(zk) = zk {
                h[(2 * k, 2 * k)] += 1.0 / (r * r);
                b[2 * k] += zk / (r * r);
            }
        }
        let cov = h.clone().try_inverse().unwrap();
        let mean = &cov * b;
        (0..n)
            .map(|k| Gaussian {
                mean: Vector2::new(mean[2 * k], mean[2 * k + 1]),
                cov: cov.fixed_view::<2, 2>(2 * k, 2 * k).into_owned(),
            })
            .collect()
    }

    use std::ops::AddAssign;

    fn measurements() -> Vec<Option<f64>> {
        vec![
            Some(0.1),
            Some(1.2),
            Some(1.9),
            None,
            None,
            Some(5.3),
            Some(5.8),
            Some(7.2),
        ]
    }

    #[test]
    fn the_sparse_products_equal_the_dense_ones() {
        let noise = crate::tracker::motion::MotionNoise {
            accel_xy: 2.0,
            accel_z: 0.5,
            shape: 0.2,
            accel_keypoint: 20.0,
            velocity_decay: 1.0,
        };
        let motion = crate::tracker::motion::MotionModel::new(&noise, 0.04);
        let (f, q) = motion.kin_transition();
        let m = Linear::new(f, q);
        let a = SMatrix::<f64, 9, 9>::from_fn(|i, j| ((i * 5 + j * 7) % 11) as f64 * 0.1 - 0.4);
        let g = Gaussian {
            mean: nalgebra::SVector::<f64, 9>::from_fn(|i, _| i as f64 - 3.0),
            cov: a * a.transpose(),
        };
        assert!((m.times(&a) - f * a).norm() < 1e-12);
        let p = m.predict(&g);
        assert!((p.cov - (f * g.cov * f.transpose() + q)).norm() < 1e-12);
        // The tracker's own structured prediction agrees.
        let mut t = g.clone();
        motion.predict_kin(&mut t);
        assert!((p.cov - t.cov).norm() < 1e-12 && (p.mean - t.mean).norm() < 1e-12);
    }

    #[test]
    fn rts_on_a_linear_model_equals_the_batch_least_squares_solution() {
        let m = cv(0.5);
        let z = measurements();
        let f = filter(&z, 0.3, &prior(), &m);
        let (s, breaks) = rts(&f, &m);
        assert_eq!(breaks, 0);
        let want = batch_least_squares(&z, 0.3, &prior(), &m);
        for (k, (a, b)) in s.iter().zip(&want).enumerate() {
            assert!((a.mean - b.mean).norm() < 1e-9, "frame {k}: {a:?} {b:?}");
            assert!((a.cov - b.cov).norm() < 1e-9, "frame {k}: {a:?} {b:?}");
        }
        // The last frame has no future: smoothed = filtered.
        assert_eq!(s.last(), f.last());
    }

    #[test]
    fn smoothing_never_increases_the_covariance() {
        let m = cv(2.0);
        let z = measurements();
        let f = filter(&z, 0.5, &prior(), &m);
        let (s, _) = rts(&f, &m);
        for (a, b) in s.iter().zip(&f) {
            // P_filtered - P_smoothed is positive semi-definite.
            assert!(is_update_of(&a.cov, &b.cov), "{a:?} {b:?}");
            assert!(a.cov[(0, 0)] <= b.cov[(0, 0)] + 1e-12);
        }
        // And strictly shrinks where the future carries information: in the
        // gap, far more.
        assert!(s[3].cov[(0, 0)] < 0.5 * f[3].cov[(0, 0)]);
    }

    #[test]
    fn a_replaced_state_breaks_the_smoothing() {
        let m = cv(0.5);
        let z = measurements();
        let mut f = filter(&z, 0.3, &prior(), &m);
        // Frame 5 restarts from a vague prior far away, as a re-identified
        // track's birth would.
        f[5] = Gaussian {
            mean: Vector2::new(30.0, 0.0),
            cov: Matrix2::identity() * 100.0,
        };
        let (s, breaks) = rts(&f, &m);
        assert_eq!(breaks, 1);
        // Frames before the break are smoothed on their own: frame 4 keeps
        // its filtered state, frame 0 is not pulled towards 30.
        assert_eq!(s[4], f[4]);
        assert!(s[0].mean[0].abs() < 1.0);
    }

    #[test]
    fn a_frame_with_the_jump_modes_spread_is_smoothed_with_it() {
        // The filter took a jump mode at frame 5 (velocity spread +4), as
        // the tracker's shape-change mode adds spread to the shape.
        let m = cv(0.5);
        let jump = |g: &Gaussian<2>| {
            let mut g = g.clone();
            g.cov[(1, 1)] += 4.0;
            g
        };
        let z = measurements();
        let mut f = filter(&z[..5], 0.3, &prior(), &m);
        let mut g = jump(&m.predict(f.last().unwrap()));
        for zk in z[5..].iter().flatten() {
            let s = g.cov[(0, 0)] + 0.09;
            let gain = g.cov.column(0) / s;
            g.mean += gain * (zk - g.mean[0]);
            g.cov -= gain * g.cov.row(0);
            g.cov = symmetric(g.cov);
            f.push(g.clone());
            g = m.predict(&g);
        }
        assert_eq!(rts(&f, &m).1, 1);
        let (s, breaks) = rts_with_jumps(&f, &m, Some(&jump));
        assert_eq!(breaks, 0);
        // Frame 4 by hand: the RTS step with Q + J.
        let pred = jump(&m.predict(&f[4]));
        let gain: Matrix2<f64> = f[4].cov * m.f.transpose() * pred.cov.try_inverse().unwrap();
        let want: Vector2<f64> = f[4].mean + gain * (s[5].mean - pred.mean);
        assert!((s[4].mean - want).norm() < 1e-9, "{:?} {want:?}", s[4]);
    }

    #[test]
    fn a_bridge_interpolates_between_two_estimates() {
        let m = cv(0.5);
        let start = Gaussian {
            mean: Vector2::new(0.0, 1.0),
            cov: Matrix2::identity() * 0.01,
        };
        let end = Gaussian {
            mean: Vector2::new(4.0, 1.0),
            cov: Matrix2::identity() * 0.01,
        };
        let gap = bridge(&start, &end, 3, &m).unwrap();
        assert_eq!(gap.len(), 3);
        // Walking at 1 m/step from 0 to 4: 1, 2, 3 in between.
        for (k, g) in gap.iter().enumerate() {
            assert!((g.mean[0] - (k + 1) as f64).abs() < 0.05, "{k}: {g:?}");
        }
        // Most uncertain in the middle of the gap.
        assert!(gap[1].cov[(0, 0)] > gap[0].cov[(0, 0)]);
        assert!(gap[1].cov[(0, 0)] > gap[2].cov[(0, 0)]);
    }
}
