//! Unscented transform and the UKF measurement update, for any fixed state
//! dimension `N` and measurement dimension `M`.
//!
//! The innovation of a track in a camera (`z_hat`, `S`, `P_xz`) does not depend
//! on the detection, so [`unscented_innovation`] computes it once; the same
//! [`Innovation`] scores every candidate detection ([`Innovation::nll`]) and
//! then updates the track ([`ukf_update`]).

use crate::numeric::elementary::ln;
use crate::numeric::linalg::{cholesky, lower_inverse, solve_lower_transpose};
use crate::tracker::state::Gaussian;
use nalgebra::{SMatrix, SVector};

/// Scaling parameters of the unscented transform.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UtParams {
    /// Spread of the sigma points around the mean.
    pub alpha: f64,
    /// Prior knowledge of the distribution (2 is optimal for Gaussians).
    pub beta: f64,
    /// Secondary scaling.
    pub kappa: f64,
}

impl Default for UtParams {
    /// The method's values: alpha = 1, beta = 2, kappa = 2.
    fn default() -> Self {
        UtParams {
            alpha: 1.0,
            beta: 2.0,
            kappa: 2.0,
        }
    }
}

/// Sigma-point weights for one dimension `L` (2L+1 points).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// The dimension `L` the weights were made for.
    pub dim: usize,
    /// Scale of the covariance square root: `sqrt(L + lambda)`.
    pub gamma: f64,
    /// Mean weight of the central point.
    pub wm0: f64,
    /// Covariance weight of the central point.
    pub wc0: f64,
    /// Mean and covariance weight of each of the 2L other points.
    pub wi: f64,
}

impl Weights {
    /// Weights of the scaled unscented transform in dimension `l`.
    pub fn new(l: usize, p: &UtParams) -> Weights {
        let l = l as f64;
        let lambda = p.alpha * p.alpha * (l + p.kappa) - l;
        let wm0 = lambda / (l + lambda);
        Weights {
            dim: l as usize,
            gamma: (l + lambda).sqrt(),
            wm0,
            wc0: wm0 + 1.0 - p.alpha * p.alpha + p.beta,
            wi: 0.5 / (l + lambda),
        }
    }
}

/// Predicted measurement of a Gaussian through a measurement function,
/// with everything the score and the update need.
#[derive(Debug, Clone)]
pub struct Innovation<const N: usize, const M: usize> {
    /// Predicted measurement mean.
    pub z_hat: SVector<f64, M>,
    /// Innovation covariance `P_zz + R`.
    pub s: SMatrix<f64, M, M>,
    /// Inverse `W` of the lower Cholesky factor of `S`, so `S^-1 = W^T W`:
    /// the Mahalanobis distance is `|W d|^2` and the update needs no inverse
    /// of `S` itself.
    pub s_root_inv: SMatrix<f64, M, M>,
    /// `0.5 * ln det(2 pi S)`: the normalising part of the negative log-likelihood.
    pub half_log_det: f64,
    /// State-measurement cross covariance.
    pub pxz: SMatrix<f64, N, M>,
}

impl<const N: usize, const M: usize> Innovation<N, M> {
    /// Completes an innovation from its mean, covariance and cross
    /// covariance; `None` when `s` is not positive definite.
    pub fn from_parts(
        z_hat: SVector<f64, M>,
        s: SMatrix<f64, M, M>,
        pxz: SMatrix<f64, N, M>,
    ) -> Option<Self> {
        let s = (s + s.transpose()) * 0.5;
        let l = cholesky(&s)?;
        // One logarithm of the product rather than one per diagonal entry.
        let half_log_det = ln(l.diagonal().iter().product::<f64>())
            + 0.5 * M as f64 * (2.0 * std::f64::consts::PI).ln();
        Some(Innovation {
            z_hat,
            s,
            s_root_inv: lower_inverse(&l),
            half_log_det,
            pxz,
        })
    }

    /// Squared Mahalanobis distance of `z` from the prediction.
    #[inline]
    pub fn mahalanobis2(&self, z: &SVector<f64, M>) -> f64 {
        (self.s_root_inv * (z - self.z_hat)).norm_squared()
    }

    /// Negative log-likelihood `-ln N(z; z_hat, S)`.
    #[inline]
    pub fn nll(&self, z: &SVector<f64, M>) -> f64 {
        self.nll_at(self.mahalanobis2(z))
    }

    /// The negative log-likelihood of a measurement at squared Mahalanobis
    /// distance `m2` (when the caller needs both and computes `m2` once).
    #[inline]
    pub fn nll_at(&self, m2: f64) -> f64 {
        0.5 * m2 + self.half_log_det
    }
}

/// Lower Cholesky factor of a covariance, after symmetrising it; when rounding
/// has made it indefinite, retries with growing diagonal jitter.
pub fn robust_cholesky<const N: usize>(cov: &SMatrix<f64, N, N>) -> Option<SMatrix<f64, N, N>> {
    let sym = (cov + cov.transpose()) * 0.5;
    if let Some(l) = cholesky(&sym) {
        return Some(l);
    }
    let scale = (0..N)
        .map(|i| sym[(i, i)].abs())
        .fold(0.0, f64::max)
        .max(1e-12);
    let mut jitter = scale * 1e-10;
    for _ in 0..8 {
        let j = sym + SMatrix::<f64, N, N>::identity() * jitter;
        if let Some(l) = cholesky(&j) {
            return Some(l);
        }
        jitter *= 100.0;
    }
    None
}

/// The sigma points of a Gaussian over `K` coordinates: the mean and
/// `mean +- gamma L e_j` for the columns of the covariance's lower Cholesky
/// factor `L`. Computing them once lets several measurement functions (one
/// per camera) share the factorisation and whatever the caller derives from
/// the points.
#[derive(Debug, Clone)]
pub struct SigmaPoints<const K: usize> {
    /// The mean (point 0).
    pub mean: SVector<f64, K>,
    /// Lower Cholesky factor `L` of the covariance.
    pub root: SMatrix<f64, K, K>,
    /// `gamma L`: column `j` is the offset of points `2j + 1` (+) and `2j + 2` (-).
    pub spread: SMatrix<f64, K, K>,
}

impl<const K: usize> SigmaPoints<K> {
    /// Number of points, `2K + 1`.
    pub const COUNT: usize = 2 * K + 1;

    /// The sigma points of `g`; `None` when its covariance has no square root.
    pub fn new(g: &Gaussian<K>, w: &Weights) -> Option<Self> {
        let root = robust_cholesky(&g.cov)?;
        Some(SigmaPoints {
            mean: g.mean,
            root,
            spread: root * w.gamma,
        })
    }

    /// The sigma points of the marginal of `g` over the coordinates `idx`.
    pub fn marginal<const N: usize>(
        g: &Gaussian<N>,
        idx: &[usize; K],
        w: &Weights,
    ) -> Option<Self> {
        SigmaPoints::new(&marginal(g, idx), w)
    }

    /// The offset of point `i` from the mean (zero for `i = 0`).
    #[inline]
    pub fn offset(&self, i: usize) -> SVector<f64, K> {
        match i {
            0 => SVector::zeros(),
            _ if i % 2 == 1 => self.spread.column(i / 2).into_owned(),
            _ => -self.spread.column(i / 2 - 1),
        }
    }

    /// Point `i`: the mean, then `+` and `-` along each column in turn.
    #[inline]
    pub fn point(&self, i: usize) -> SVector<f64, K> {
        self.mean + self.offset(i)
    }
}

/// The marginal of `g` over the coordinates `idx`.
fn marginal<const N: usize, const K: usize>(g: &Gaussian<N>, idx: &[usize; K]) -> Gaussian<K> {
    Gaussian {
        mean: SVector::<f64, K>::from_fn(|i, _| g.mean[idx[i]]),
        cov: SMatrix::<f64, K, K>::from_fn(|i, j| g.cov[(idx[i], idx[j])]),
    }
}

/// Unscented transform of `g` through `h`, plus measurement noise `r`.
///
/// Returns `None` when the covariance has no square root or `h` is undefined
/// at any sigma point (e.g. a point behind the camera): then the measurement
/// cannot be predicted and the pair is not scored.
pub fn unscented_innovation<const N: usize, const M: usize, F>(
    g: &Gaussian<N>,
    w: &Weights,
    r: &SMatrix<f64, M, M>,
    mut h: F,
) -> Option<Innovation<N, M>>
where
    F: FnMut(&SVector<f64, N>) -> Option<SVector<f64, M>>,
{
    let sp = SigmaPoints::new(g, w)?;
    moments(&sp, w, r, |i| h(&sp.point(i))).map(|(inn, _)| inn)
}

/// Mean, covariance (plus `r`) and cross covariance of the images of the
/// sigma points `sp`, `image(i)` being the measurement at point `i`
/// (`None` at any point: the measurement cannot be predicted). Also returns
/// `D`, whose row `j` is the difference of the images of the two points of
/// column `j` (`P_xz = w_i gamma L D`), which gives the regression on the
/// state without a second triangular solve.
fn moments<const K: usize, const M: usize, F>(
    sp: &SigmaPoints<K>,
    w: &Weights,
    r: &SMatrix<f64, M, M>,
    mut image: F,
) -> Option<(Innovation<K, M>, SMatrix<f64, K, M>)>
where
    F: FnMut(usize) -> Option<SVector<f64, M>>,
{
    debug_assert!(
        K <= w.dim,
        "weights of dimension {} for a {K}-dim state",
        w.dim
    );
    let z0 = image(0)?;
    // Accumulate around z0 rather than around the unknown mean: the
    // covariance is then corrected by the mean shift (a single pass).
    // Row j: the image of point 2j+1 (offset +col j) or 2j+2 (-col j)
    // minus z0. Kept as matrices so that the sums below run down their
    // columns, which vectorises.
    let mut plus = SMatrix::<f64, K, M>::zeros();
    let mut minus = SMatrix::<f64, K, M>::zeros();
    for j in 0..K {
        plus.set_row(j, &(image(2 * j + 1)? - z0).transpose());
        minus.set_row(j, &(image(2 * j + 2)? - z0).transpose());
    }
    let sum_dz = (plus.row_sum() + minus.row_sum()).transpose();
    let pzz = plus.tr_mul(&plus) + minus.tr_mul(&minus);
    let diff = plus - minus;
    // Mean and covariances with weights wm0 for the centre, wi for the rest.
    let mean_dz = sum_dz * w.wi;
    let z_hat = z0 + mean_dz;
    // sum_i w_i (dz_i - m)(dz_i - m)^T + wc0 (0 - m)(0 - m)^T, expanded.
    // Weights of a larger dimension than K stand for a state whose other
    // coordinates the measurement ignores (see `unscented_innovation_marginal`):
    // their sigma points map to z0 exactly and only enter through this count.
    let wsum = 2.0 * w.dim as f64 * w.wi;
    let pzz = pzz * w.wi - (mean_dz * sum_dz.transpose() + sum_dz * mean_dz.transpose()) * w.wi
        + mean_dz * mean_dz.transpose() * (wsum + w.wc0);
    // Sum of dx over the symmetric pairs is zero, so P_xz needs no correction.
    let pxz = sp.spread * diff * w.wi;
    Some((Innovation::from_parts(z_hat, pzz + r, pxz)?, diff))
}

/// Unscented transform of `g` through a measurement that depends only on
/// the coordinates `idx` of the state: exactly the full `N`-dimensional
/// transform with the square root of the covariance taken with those
/// coordinates first, but evaluating `h` at `2K + 1` points instead of
/// `2N + 1`. With that square root the sigma points along the other
/// coordinates leave the measured ones unchanged, so they map to `h(mean)`;
/// they count in the weights (`w` must be for dimension `N`) and their cross
/// covariance is the regression `C[:, idx] C[idx, idx]^-1 P_xz[idx]`.
pub fn unscented_innovation_marginal<const N: usize, const K: usize, const M: usize, F>(
    g: &Gaussian<N>,
    idx: &[usize; K],
    w: &Weights,
    r: &SMatrix<f64, M, M>,
    mut h: F,
) -> Option<Innovation<N, M>>
where
    F: FnMut(&SVector<f64, K>) -> Option<SVector<f64, M>>,
{
    let sp = SigmaPoints::marginal(g, idx, w)?;
    let mut out = None;
    unscented_innovation_marginal_slr(g, idx, &sp, w, r, &mut out, |i| h(&sp.point(i)));
    out
}

/// [`unscented_innovation_marginal`] from the marginal's sigma points `sp`
/// (made by [`SigmaPoints::marginal`] with the same `idx` and `w`), `image(i)`
/// being the measurement at point `i`. Writes the innovation to `out`
/// (`None` when it cannot be predicted; in place, as a caller keeping many
/// of them would otherwise copy each) and returns the statistical linear
/// regression of the measurement on the coordinates `idx`:
/// `J = P_zx[idx] C[idx, idx]^-1` (M x K), the best linear fit of `h` over
/// the sigma points. It predicts how the innovation changes when the state
/// covariance of those coordinates grows, without new sigma points.
pub fn unscented_innovation_marginal_slr<const N: usize, const K: usize, const M: usize, F>(
    g: &Gaussian<N>,
    idx: &[usize; K],
    sp: &SigmaPoints<K>,
    w: &Weights,
    r: &SMatrix<f64, M, M>,
    out: &mut Option<Innovation<N, M>>,
    image: F,
) -> Option<SMatrix<f64, M, K>>
where
    F: FnMut(usize) -> Option<SVector<f64, M>>,
{
    *out = None;
    let (inn, diff) = moments(sp, w, r, image)?;
    // C^-1 P_xz = (L L^T)^-1 w_i gamma L D = w_i gamma L^-T D: one solve.
    let gain = solve_lower_transpose(&sp.root, &(diff * (w.wi * w.gamma)));
    // The rows of the measured coordinates are the marginal's own cross
    // covariance (C[idx, idx] C[idx, idx]^-1 P_xz); only the others need the
    // regression.
    let mut pxz = SMatrix::<f64, N, M>::zeros();
    let mut measured = [false; N];
    for (j, &row) in idx.iter().enumerate() {
        measured[row] = true;
        pxz.set_row(row, &inn.pxz.row(j));
    }
    for row in (0..N).filter(|&row| !measured[row]) {
        for c in 0..M {
            pxz[(row, c)] = (0..K).map(|j| g.cov[(row, idx[j])] * gain[(j, c)]).sum();
        }
    }
    *out = Some(Innovation {
        z_hat: inn.z_hat,
        s: inn.s,
        s_root_inv: inn.s_root_inv,
        half_log_det: inn.half_log_det,
        pxz,
    });
    Some(gain.transpose())
}

/// Kalman update of `g` with measurement `z` and its innovation:
/// `K = P_xz S^-1`, `mu += K (z - z_hat)`, `P -= K S K^T`, computed through
/// `A = P_xz W^T` (`S^-1 = W^T W`): `K = A W` and `K S K^T = A A^T`, which is
/// symmetric by construction.
pub fn ukf_update<const N: usize, const M: usize>(
    g: &mut Gaussian<N>,
    inn: &Innovation<N, M>,
    z: &SVector<f64, M>,
) {
    let a = inn.pxz * inn.s_root_inv.transpose();
    g.mean += a * (inn.s_root_inv * (z - inn.z_hat));
    // P - A A^T on the lower triangle only, then mirrored: the result is
    // symmetric whatever rounding did to the upper triangle before.
    for j in 0..N {
        for i in j..N {
            let mut d = 0.0;
            for k in 0..M {
                d += a[(i, k)] * a[(j, k)];
            }
            let v = g.cov[(i, j)] - d;
            g.cov[(i, j)] = v;
            g.cov[(j, i)] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

    fn gaussian3() -> Gaussian<3> {
        let a = Matrix3::new(1.0, 0.2, 0.0, 0.3, 0.8, 0.1, -0.2, 0.4, 0.5);
        Gaussian {
            mean: Vector3::new(0.5, -1.0, 2.0),
            cov: a * a.transpose() + Matrix3::identity() * 0.1,
        }
    }

    #[test]
    fn weights_sum_to_one() {
        for l in [1, 3, 6, 9] {
            let w = Weights::new(l, &UtParams::default());
            assert!((w.wm0 + 2.0 * l as f64 * w.wi - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn linear_function_gives_exact_gaussian() {
        let g = gaussian3();
        let a = Matrix2x3::new(1.0, 2.0, -1.0, 0.5, 0.0, 3.0);
        let b = Vector2::new(4.0, -2.0);
        let r = Matrix2::new(0.3, 0.1, 0.1, 0.2);
        let w = Weights::new(3, &UtParams::default());
        let inn = unscented_innovation(&g, &w, &r, |x| Some(a * x + b)).unwrap();
        assert!((inn.z_hat - (a * g.mean + b)).norm() < 1e-10);
        assert!((inn.s - (a * g.cov * a.transpose() + r)).norm() < 1e-10);
        assert!((inn.pxz - g.cov * a.transpose()).norm() < 1e-10);
    }

    #[test]
    fn ukf_on_linear_model_equals_kalman_filter() {
        let mut g = gaussian3();
        let h = Matrix2x3::new(1.0, 0.0, 1.0, 0.0, 1.0, 0.0);
        let r = Matrix2::identity() * 0.5;
        let z = Vector2::new(3.0, 0.0);
        // Textbook Kalman filter.
        let s = h * g.cov * h.transpose() + r;
        let k = g.cov * h.transpose() * s.try_inverse().unwrap();
        let mean_kf = g.mean + k * (z - h * g.mean);
        let cov_kf = (Matrix3::identity() - k * h) * g.cov;
        let w = Weights::new(3, &UtParams::default());
        let inn = unscented_innovation(&g, &w, &r, |x| Some(h * x)).unwrap();
        ukf_update(&mut g, &inn, &z);
        assert!((g.mean - mean_kf).norm() < 1e-10);
        assert!((g.cov - cov_kf).norm() < 1e-10);
    }

    #[test]
    fn nll_is_the_gaussian_density() {
        let g = gaussian3();
        let r = Matrix2::identity() * 0.0;
        let a = Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let w = Weights::new(3, &UtParams::default());
        let inn = unscented_innovation(&g, &w, &r, |x| Some(a * x)).unwrap();
        let z = Vector2::new(0.7, -0.4);
        let s = inn.s;
        let d = z - inn.z_hat;
        let density = (-0.5 * (d.transpose() * s.try_inverse().unwrap() * d)[(0, 0)]).exp()
            / (2.0 * std::f64::consts::PI * s.determinant().sqrt());
        assert!((inn.nll(&z) + density.ln()).abs() < 1e-10);
    }

    #[test]
    fn marginal_transform_of_a_linear_function_is_exact_for_the_whole_state() {
        let g = gaussian3();
        // Measures coordinates 0 and 2 only; coordinate 1 is correlated with
        // them, so its cross covariance must come out right too.
        let a = Matrix2::new(1.0, 2.0, -0.5, 3.0);
        let full = Matrix2x3::new(1.0, 0.0, 2.0, -0.5, 0.0, 3.0);
        let r = Matrix2::identity() * 0.1;
        let w = Weights::new(3, &UtParams::default());
        let inn = unscented_innovation_marginal(&g, &[0, 2], &w, &r, |x| Some(a * x)).unwrap();
        assert!((inn.z_hat - full * g.mean).norm() < 1e-10);
        assert!((inn.s - (full * g.cov * full.transpose() + r)).norm() < 1e-10);
        assert!((inn.pxz - g.cov * full.transpose()).norm() < 1e-10);
    }

    #[test]
    fn marginal_transform_equals_full_transform_on_a_nonlinear_function() {
        // Same sigma points as the full transform when the covariance's
        // square root takes the measured coordinates first: with a block-
        // diagonal covariance the two square roots coincide.
        let mut g = gaussian3();
        g.cov[(0, 1)] = 0.0;
        g.cov[(1, 0)] = 0.0;
        g.cov[(1, 2)] = 0.0;
        g.cov[(2, 1)] = 0.0;
        let r = Matrix2::identity() * 0.1;
        let w = Weights::new(3, &UtParams::default());
        let h2 = |x: &Vector2<f64>| Some(Vector2::new(x.x.exp(), x.x * x.y));
        let h3 = |x: &Vector3<f64>| Some(Vector2::new(x.x.exp(), x.x * x.z));
        let m = unscented_innovation_marginal(&g, &[0, 2], &w, &r, h2).unwrap();
        let f = unscented_innovation(&g, &w, &r, h3).unwrap();
        assert!((m.z_hat - f.z_hat).norm() < 1e-10);
        assert!((m.s - f.s).norm() < 1e-10);
        assert!((m.pxz - f.pxz).norm() < 1e-10);
    }

    #[test]
    fn regression_jacobian_of_a_linear_function_is_its_matrix() {
        let g = gaussian3();
        let a = Matrix2::new(1.0, 2.0, -0.5, 3.0);
        let w = Weights::new(3, &UtParams::default());
        let r = Matrix2::identity();
        let sp = SigmaPoints::marginal(&g, &[0, 2], &w).unwrap();
        let mut inn = None;
        let j = unscented_innovation_marginal_slr(&g, &[0, 2], &sp, &w, &r, &mut inn, |i| {
            Some(a * sp.point(i))
        })
        .unwrap();
        assert!((j - a).norm() < 1e-10);
        // The innovation it wrote is the linear model's exact one.
        let inn = inn.unwrap();
        let h = nalgebra::Matrix2x3::new(a[(0, 0)], 0.0, a[(0, 1)], a[(1, 0)], 0.0, a[(1, 1)]);
        assert!((inn.s - (h * g.cov * h.transpose() + r)).norm() < 1e-10);
        assert!((inn.pxz - g.cov * h.transpose()).norm() < 1e-10);
    }

    #[test]
    fn undefined_measurement_gives_none() {
        let g = gaussian3();
        let w = Weights::new(3, &UtParams::default());
        let r = Matrix2::identity();
        let inn = unscented_innovation(&g, &w, &r, |x: &Vector3<f64>| {
            (x.x < 1.0).then(|| Vector2::new(x.x, x.y))
        });
        assert!(inn.is_none());
    }

    #[test]
    fn cholesky_recovers_from_slightly_indefinite_matrix() {
        let mut m = Matrix3::new(1.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        m[(1, 1)] -= 1e-14;
        let l = robust_cholesky(&m).unwrap();
        assert!((l * l.transpose() - m).norm() < 1e-6);
    }
}
