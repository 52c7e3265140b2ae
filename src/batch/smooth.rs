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
    #[inline(always)]
    pub fn times(&self, a: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
        let mut out = *a;
        let columns = &mut out.data.0;
        let a = &a.data.0;
        for (i, &d) in self.diagonal.iter().enumerate() {
            if d != 1.0 {
                for column in columns.iter_mut() {
                    column[i] *= d;
                }
            }
        }
        for &(i, k, v) in &self.off {
            for (column, source) in columns.iter_mut().zip(a) {
                column[i] += v * source[k];
            }
        }
        out
    }

    /// `a F^T`, by columns: column `i` is `F[i][i]` times `a`'s column `i`
    /// plus `F[i][k]` times its column `k` for each of `F`'s entries off
    /// the diagonal (the transpose of [`Linear::times`] of `a^T`, entry by
    /// entry).
    #[inline(always)]
    fn times_transposed(&self, a: &SMatrix<f64, N, N>) -> [[f64; N]; N] {
        let a = &a.data.0;
        let mut out = *a;
        for (column, &d) in out.iter_mut().zip(&self.diagonal) {
            if d != 1.0 {
                column.iter_mut().for_each(|v| *v *= d);
            }
        }
        for &(i, k, v) in &self.off {
            for (o, s) in out[i].iter_mut().zip(&a[k]) {
                *o += v * s;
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
    #[inline(always)]
    fn predict_from(&self, g: &Gaussian<N>, fp: &SMatrix<f64, N, N>) -> Gaussian<N> {
        // F P F^T = (F P) F^T = G, symmetrised with Q added:
        // ((G^T + Q) + (G^T + Q)^T) / 2 entry by entry, one triangle.
        let g_cols = self.times_transposed(fp);
        let q = &self.q.data.0;
        let mut cov = SMatrix::<f64, N, N>::zeros();
        let c = &mut cov.data.0;
        for j in 0..N {
            for i in j..N {
                // (G^T + Q)(i, j) = G(j, i) + Q(i, j); G(j, i) = g_cols[i][j].
                let v = ((g_cols[i][j] + q[j][i]) + (g_cols[j][i] + q[i][j])) * 0.5;
                c[j][i] = v;
                c[i][j] = v;
            }
        }
        Gaussian {
            mean: self.f * g.mean,
            cov,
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
    #[inline(always)]
    fn of(a: &SMatrix<f64, N, N>) -> Option<Factor<N>> {
        let mut l = a.data.0;
        let mut ok = true;
        let inv_diag = cholesky(
            &mut l,
            |v, e, ljk| *v -= e * ljk,
            |v, r| *v *= r,
            |d| {
                ok &= !(d.is_nan() || *d <= 0.0);
                1.0 / d.sqrt()
            },
        );
        ok.then_some(Factor { l, inv_diag })
    }

    /// `A^-1 B` for `B` given by columns, by rows (`x[row][column]`)
    /// into `x`: forward substitution with `L`, back
    /// substitution with `L^T`, on every column at once (a row is
    /// contiguous).
    #[inline(always)]
    fn solve_rows(&self, b: &SMatrix<f64, N, N>, x: &mut [[f64; N]; N]) {
        let l = &self.l;
        for (r, row) in x.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = b.data.0[c][r];
            }
        }
        substitute(x, l, &self.inv_diag, |v, d| *v *= d, |v, l, w| *v -= l * w);
    }
}

/// `A^-1 X` in place for `X` by rows (`x[row][column]`), `A = L L^T` with
/// `L` by columns (`l[column][row]`, the lower triangle) and the
/// reciprocals of its diagonal: forward substitution with `L`, back
/// substitution with `L^T`, a whole row at a time. The elements are numbers
/// or lanes of numbers ([`rts_columns`]); `mul` is `v *= d`, `sub` is
/// `v -= l w`.
#[inline(always)]
fn substitute<T: Copy, const N: usize>(
    x: &mut [[T; N]; N],
    l: &[[T; N]; N],
    inv_diag: &[T; N],
    mul: impl Fn(&mut T, &T),
    sub: impl Fn(&mut T, &T, &T),
) {
    for k in 0..N {
        x[k].iter_mut().for_each(|v| mul(v, &inv_diag[k]));
        let (done, rest) = x.split_at_mut(k + 1);
        let xk = &done[k];
        for (i, xi) in (k + 1..N).zip(rest.iter_mut()) {
            for (v, w) in xi.iter_mut().zip(xk) {
                sub(v, &l[k][i], w);
            }
        }
    }
    for i in (0..N).rev() {
        let (head, later) = x.split_at_mut(i + 1);
        let xi = &mut head[i];
        for (k, xk) in (i + 1..N).zip(later.iter()) {
            for (v, w) in xi.iter_mut().zip(xk) {
                sub(v, &l[i][k], w);
            }
        }
        xi.iter_mut().for_each(|v| mul(v, &inv_diag[i]));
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
#[inline(always)]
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
///
/// One step costs two Cholesky factors and four `N x N` products, and on a
/// BODY_25 pose it runs 25 times a frame: most of the batch pass. So the
/// step works on the covariances' column arrays (the prediction over `F`'s
/// non-zero entries and one triangle, the gain's solves on all columns at
/// once, every product as a sum of columns), and on a CPU with AVX2 runs
/// four lanes wide ([`crate::numeric::simd`]). Each entry's arithmetic,
/// and so its rounding, is that of the plain matrix formulas in the order
/// nalgebra's products take: the results are the same to the bit.
pub fn rts_in_place<const N: usize>(
    chain: &mut [Gaussian<N>],
    model: &Linear<N>,
    jump: Option<Jump<N>>,
) -> usize {
    #[cfg(target_arch = "x86_64")]
    if crate::numeric::simd::has_avx2() {
        // SAFETY: the CPU has AVX2, checked just above.
        return unsafe { rts_avx2(chain, model, jump) };
    }
    rts_here(chain, model, jump)
}

/// [`rts_in_place`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rts_avx2<const N: usize>(
    chain: &mut [Gaussian<N>],
    model: &Linear<N>,
    jump: Option<Jump<N>>,
) -> usize {
    rts_here(chain, model, jump)
}

/// [`rts_in_place`] for whatever instruction set its caller is compiled
/// for.
#[inline(always)]
fn rts_here<const N: usize>(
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
    let mut gain_t = [[0.0; N]; N];
    let mut spread = [[0.0; N]; N];
    let mut product = [[0.0; N]; N];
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
        let factor = fits.then(|| Factor::of(&pred.cov)).flatten();
        let Some(factor) = factor else {
            breaks += 1;
            continue;
        };
        // C^T = P_p^-1 (F P_k), as P_p and P_k are symmetric; by rows.
        factor.solve_rows(&fp, &mut gain_t);
        let mut diff = [0.0; N];
        for (i, d) in diff.iter_mut().enumerate() {
            *d = next.mean[i] - pred.mean[i];
        }
        let mut step = [0.0; N];
        rows_tr_mul_vector(&gain_t, &diff, &mut step);
        for (m, s) in now.mean.iter_mut().zip(step) {
            *m += s;
        }
        // P_k' = P_k + C (P_{k+1}' - P_p) C^T.
        let d = (next.cov - pred.cov).data.0;
        columns_mul_rows(&d, &gain_t, &mut product);
        for (column, p) in spread.iter_mut().zip(&product) {
            rows_tr_mul_vector(&gain_t, p, column);
        }
        let p = &mut now.cov.data.0;
        for j in 0..N {
            for i in j..N {
                // (P + X)(i, j) + (P + X)(j, i), X(i, j) = spread[j][i].
                let v = ((p[j][i] + spread[j][i]) + (p[i][j] + spread[i][j])) * 0.5;
                p[j][i] = v;
                p[i][j] = v;
            }
        }
    }
    breaks
}

/// Chains smoothed side by side by [`rts_columns`]: four `f64` lanes, one
/// AVX2 register.
pub const LANES: usize = 4;

/// One number of each of [`LANES`] chains.
type Lanes = [f64; LANES];

/// An `N x N` matrix of each chain, by columns (`m[column][row][lane]`).
type LaneMatrix<const N: usize> = [[Lanes; N]; N];

/// [`rts_in_place`] (without a jump mode) of several chains of the same
/// length under the same model, e.g. every joint of one track; returns the
/// breaks summed over the chains.
///
/// The chains go through the recursion [`LANES`] at a time, each number of
/// the step held for every chain of the group side by side, so that every
/// operation of the step is one vector operation over the group (on a
/// BODY_25 pose: 25 chains, seven groups). Every chain's arithmetic is
/// that of [`rts_in_place`], operation for operation: the results are the
/// same to the bit. A chain whose step breaks keeps its filtered state
/// there, as alone. For `N >= 8` (whose products [`rts_in_place`] adds in
/// nalgebra's dot-product order) the chains go one by one.
pub fn rts_columns<const N: usize>(chains: &mut [Vec<Gaussian<N>>], model: &Linear<N>) -> usize {
    let same_length = chains.windows(2).all(|w| w[0].len() == w[1].len());
    if N >= 8 || !same_length {
        return chains
            .iter_mut()
            .map(|c| rts_in_place(c, model, None))
            .sum();
    }
    let mut breaks = 0;
    for group in chains.chunks_mut(LANES) {
        if group.len() < LANES - 1 {
            // A group step costs what three chains alone do.
            breaks += group
                .iter_mut()
                .map(|c| rts_in_place(c, model, None))
                .sum::<usize>();
            continue;
        }
        #[cfg(target_arch = "x86_64")]
        if crate::numeric::simd::has_avx2() {
            // SAFETY: the CPU has AVX2, checked just above.
            breaks += unsafe { rts_lanes_avx2(group, model) };
            continue;
        }
        breaks += rts_lanes(group, model);
    }
    breaks
}

/// [`rts_lanes`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rts_lanes_avx2<const N: usize>(group: &mut [Vec<Gaussian<N>>], model: &Linear<N>) -> usize {
    rts_lanes(group, model)
}

/// The recursion of [`rts_in_place`] over at most [`LANES`] chains of one
/// length (a missing lane repeats the first chain and is not written).
///
/// A group step costs about three times a chain's own step
/// ([`rts_in_place`]): the lanes save the loop and address arithmetic
/// that a 6-long column spends around every vector operation.
#[inline(always)]
fn rts_lanes<const N: usize>(group: &mut [Vec<Gaussian<N>>], model: &Linear<N>) -> usize {
    let lanes = group.len().min(LANES);
    let len = group.first().map_or(0, Vec::len);
    if len < 2 {
        return 0;
    }
    let chain = |l: usize| if l < lanes { l } else { 0 };
    let zero = [[[0.0; LANES]; N]; N];
    // The smoothed state of frame k + 1 (filtered where a chain broke) and
    // the filtered covariance of frame k + 1.
    let mut next_mean = [[0.0; LANES]; N];
    let mut next_cov = zero;
    for l in 0..LANES {
        let g = &group[chain(l)][len - 1];
        to_lane(&g.mean.data.0[0], &mut next_mean, l);
        for (lanes, column) in next_cov.iter_mut().zip(&g.cov.data.0) {
            to_lane(column, lanes, l);
        }
    }
    let mut next_filtered = next_cov;
    let (mut now_mean, mut now_cov) = (next_mean, zero);
    let mut pred_mean = next_mean;
    let (mut pred, mut gain_t) = (zero, zero);
    let (mut low, mut product, mut spread) = (zero, zero, zero);
    let mut breaks = 0;
    for k in (0..len - 1).rev() {
        for l in 0..LANES {
            let g = &group[chain(l)][k];
            let mean = model.f * g.mean;
            to_lane(&g.mean.data.0[0], &mut now_mean, l);
            to_lane(&mean.data.0[0], &mut pred_mean, l);
            for (lanes, column) in now_cov.iter_mut().zip(&g.cov.data.0) {
                to_lane(column, lanes, l);
            }
        }
        // F P, then (F P) F^T symmetrised with Q (Linear::predict_from).
        let mut fp = now_cov;
        for (i, &d) in model.diagonal.iter().enumerate() {
            if d != 1.0 {
                for column in fp.iter_mut() {
                    scale(&mut column[i], d);
                }
            }
        }
        for &(i, k, v) in &model.off {
            for (column, source) in fp.iter_mut().zip(&now_cov) {
                add_scaled(&mut column[i], v, &source[k]);
            }
        }
        let mut g_cols = fp;
        for (column, &d) in g_cols.iter_mut().zip(&model.diagonal) {
            if d != 1.0 {
                column.iter_mut().for_each(|x| scale(x, d));
            }
        }
        for &(i, k, v) in &model.off {
            for r in 0..N {
                let s = fp[k][r];
                add_scaled(&mut g_cols[i][r], v, &s);
            }
        }
        let q = &model.q.data.0;
        for j in 0..N {
            for i in j..N {
                let v: Lanes = std::array::from_fn(|l| {
                    ((g_cols[i][j][l] + q[j][i]) + (g_cols[j][i][l] + q[i][j])) * 0.5
                });
                pred[j][i] = v;
                pred[i][j] = v;
            }
        }
        // is_update_of(next_filtered, pred), and the factor of pred.
        for c in 0..N {
            for r in c..N {
                low[c][r] = std::array::from_fn(|l| pred[c][r][l] - next_filtered[c][r][l]);
            }
            for l in 0..LANES {
                low[c][c][l] += BELOW_SLACK * pred[c][c][l].abs() + f64::MIN_POSITIVE;
            }
        }
        let (fits, _) = lane_factor(&mut low);
        let mut low_pred = pred;
        let (factored, inv_diag) = lane_factor(&mut low_pred);
        next_filtered = now_cov;
        let ok: [bool; LANES] = std::array::from_fn(|l| fits[l] && factored[l]);
        // C^T = P_p^-1 (F P) by rows (Factor::solve_rows).
        for (r, row) in gain_t.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = fp[c][r];
            }
        }
        substitute(&mut gain_t, &low_pred, &inv_diag, mul_lanes, sub_product);
        // The mean: x + C^T^T (x' - x_p), sums from 0 in order of k.
        let mut step = [[0.0; LANES]; N];
        for (k, row) in gain_t.iter().enumerate() {
            let diff: Lanes = std::array::from_fn(|l| next_mean[k][l] - pred_mean[k][l]);
            for (o, v) in step.iter_mut().zip(row) {
                add_product(o, v, &diff);
            }
        }
        // The covariance: P + C (P' - P_p) C^T, symmetrised.
        let mut d = zero;
        for c in 0..N {
            for r in 0..N {
                d[c][r] = std::array::from_fn(|l| next_cov[c][r][l] - pred[c][r][l]);
            }
        }
        for (j, column) in product.iter_mut().enumerate() {
            for (x, v) in column.iter_mut().zip(&d[0]) {
                *x = std::array::from_fn(|l| v[l] * gain_t[0][j][l]);
            }
            for k in 1..N {
                let bk = gain_t[k][j];
                for (x, v) in column.iter_mut().zip(&d[k]) {
                    add_product(x, v, &bk);
                }
            }
        }
        for (column, p) in spread.iter_mut().zip(&product) {
            *column = [[0.0; LANES]; N];
            for (ak, xk) in gain_t.iter().zip(p) {
                for (o, v) in column.iter_mut().zip(ak) {
                    add_product(o, v, xk);
                }
            }
        }
        for l in 0..LANES {
            if !ok[l] {
                // As alone: this frame keeps its filtered state.
                for i in 0..N {
                    next_mean[i][l] = now_mean[i][l];
                }
                for c in 0..N {
                    for r in 0..N {
                        next_cov[c][r][l] = now_cov[c][r][l];
                    }
                }
                continue;
            }
            for i in 0..N {
                next_mean[i][l] = now_mean[i][l] + step[i][l];
            }
            let p = &now_cov;
            for j in 0..N {
                for i in j..N {
                    let v = ((p[j][i][l] + spread[j][i][l]) + (p[i][j][l] + spread[i][j][l])) * 0.5;
                    next_cov[j][i][l] = v;
                    next_cov[i][j][l] = v;
                }
            }
        }
        for l in 0..lanes {
            if !ok[l] {
                breaks += 1;
                continue;
            }
            let g = &mut group[l][k];
            from_lane(&next_mean, &mut g.mean.data.0[0], l);
            for (lanes, column) in next_cov.iter().zip(&mut g.cov.data.0) {
                from_lane(lanes, column, l);
            }
        }
    }
    breaks
}

/// [`Factor::of`] of every lane in place (the lower triangle of `l`
/// becomes the factor): per lane whether it is positive definite, and the
/// reciprocals of the diagonal. A lane that is not goes on with
/// meaningless numbers, as the lanes share every operation.
#[inline(always)]
fn lane_factor<const N: usize>(l: &mut LaneMatrix<N>) -> ([bool; LANES], [Lanes; N]) {
    let mut ok = [true; LANES];
    let inv_diag = cholesky(l, sub_product, mul_lanes, |d| {
        for (ok, d) in ok.iter_mut().zip(d) {
            *ok &= !(d.is_nan() || *d <= 0.0);
        }
        std::array::from_fn(|lane| 1.0 / d[lane].sqrt())
    });
    (ok, inv_diag)
}

/// The Cholesky factor `L` of the symmetric matrix in `l` (by columns, its
/// lower triangle) in place, column by column; returns the reciprocals of
/// its diagonal, `pivot(d)` of each pivot `d` (which also judges it). The
/// elements are numbers or lanes of numbers; `sub` is `v -= e l`, `mul` is
/// `v *= r`. A pivot judged bad does not stop the factor: its numbers go
/// on meaningless.
#[inline(always)]
fn cholesky<T: Copy + Default, const N: usize>(
    l: &mut [[T; N]; N],
    sub: impl Fn(&mut T, &T, &T),
    mul: impl Fn(&mut T, &T),
    mut pivot: impl FnMut(&T) -> T,
) -> [T; N] {
    let mut inv_diag = [T::default(); N];
    for j in 0..N {
        let (done, rest) = l.split_at_mut(j);
        let column = &mut rest[0];
        for earlier in done.iter() {
            let ljk = earlier[j];
            for (v, e) in column[j..].iter_mut().zip(&earlier[j..]) {
                sub(v, e, &ljk);
            }
        }
        let r = pivot(&column[j]);
        inv_diag[j] = r;
        for v in &mut column[j..] {
            mul(v, &r);
        }
    }
    inv_diag
}

/// Lane `l` of `lanes` set to `values`.
#[inline(always)]
fn to_lane<const N: usize>(values: &[f64; N], lanes: &mut [Lanes; N], l: usize) {
    for (x, v) in lanes.iter_mut().zip(values) {
        x[l] = *v;
    }
}

/// `values` set to lane `l` of `lanes`.
#[inline(always)]
fn from_lane<const N: usize>(lanes: &[Lanes; N], values: &mut [f64; N], l: usize) {
    for (v, x) in values.iter_mut().zip(lanes) {
        *v = x[l];
    }
}

#[inline(always)]
fn scale(a: &mut Lanes, d: f64) {
    a.iter_mut().for_each(|v| *v *= d);
}

/// `a += v b`.
#[inline(always)]
fn add_scaled(a: &mut Lanes, v: f64, b: &Lanes) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += v * y;
    }
}

#[inline(always)]
fn mul_lanes(a: &mut Lanes, b: &Lanes) {
    for (x, y) in a.iter_mut().zip(b) {
        *x *= y;
    }
}

/// `a += b c`.
#[inline(always)]
fn add_product(a: &mut Lanes, b: &Lanes, c: &Lanes) {
    for l in 0..LANES {
        a[l] += b[l] * c[l];
    }
}

/// `a -= b c`.
#[inline(always)]
fn sub_product(a: &mut Lanes, b: &Lanes, c: &Lanes) {
    for l in 0..LANES {
        a[l] -= b[l] * c[l];
    }
}

/// `A B` for `A` by columns (`a[column][row]`) and `B` by rows
/// (`b[row][column]`), into `out` by columns: column `j` is the sum over
/// `k` of column `k` of `A` times `B[k][j]`, the first term a plain product
/// (as nalgebra's product adds them).
#[inline(always)]
fn columns_mul_rows<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N], out: &mut [[f64; N]; N]) {
    for (j, column) in out.iter_mut().enumerate() {
        let b0 = b[0][j];
        for (c, v) in column.iter_mut().zip(&a[0]) {
            *c = v * b0;
        }
        for k in 1..N {
            let bk = b[k][j];
            for (c, v) in column.iter_mut().zip(&a[k]) {
                *c += v * bk;
            }
        }
    }
}

/// `A^T x` for `A` by rows, into `out`: `0 + sum_k A[k][i] x[k]` in order
/// of `k`, all `i` at once; from 8 rows on, in the order of nalgebra's dot
/// product (eight running sums over the first multiple of 8 terms, then the
/// rest).
#[inline(always)]
fn rows_tr_mul_vector<const N: usize>(a: &[[f64; N]; N], x: &[f64; N], out: &mut [f64; N]) {
    if N >= 8 {
        for (i, o) in out.iter_mut().enumerate() {
            *o = nalgebra_dot::<N>(|k| a[k][i] * x[k]);
        }
        return;
    }
    *out = [0.0; N];
    for (ak, &xk) in a.iter().zip(x) {
        for (o, v) in out.iter_mut().zip(ak) {
            *o += v * xk;
        }
    }
}

/// The sum of `term(0..N)` as nalgebra's `dot` adds the products of two
/// `N`-vectors.
#[inline(always)]
fn nalgebra_dot<const N: usize>(term: impl Fn(usize) -> f64) -> f64 {
    let mut acc = [0.0; 8];
    let mut i = 0;
    while N - i >= 8 {
        for (m, a) in acc.iter_mut().enumerate() {
            *a += term(i + m);
        }
        i += 8;
    }
    let mut sum = 0.0;
    for m in 0..4 {
        sum += acc[m] + acc[m + 4];
    }
    for k in i..N {
        sum += term(k);
    }
    sum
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

    /// The tracker's motion model at 25 frames/s, with `velocity_decay`.
    fn motion(velocity_decay: f64) -> crate::tracker::motion::MotionModel {
        let noise = crate::tracker::motion::MotionNoise {
            accel_xy: 2.0,
            accel_z: 0.5,
            shape: 0.2,
            accel_keypoint: 20.0,
            velocity_decay,
        };
        crate::tracker::motion::MotionModel::new(&noise, 0.04)
    }

    #[test]
    fn the_sparse_products_equal_the_dense_ones() {
        let motion = motion(1.0);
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

    /// A joint's filtered chain as a keypoint filter would leave it: `len`
    /// frames of a person's joint measured by cameras whose updates couple
    /// the axes (dense covariances), one frame in `miss` not measured.
    fn joint_chain(seed: u64, len: usize, miss: usize, m: &Linear<6>) -> Vec<Gaussian<6>> {
        let mut rng = crate::numeric::rng::Rng::new(seed);
        let mut g = Gaussian {
            mean: nalgebra::SVector::<f64, 6>::zeros(),
            cov: SMatrix::<f64, 6, 6>::identity() * 0.01,
        };
        let mut out = Vec::new();
        for k in 0..len {
            g = m.predict(&g);
            if k % miss != 0 {
                // A position measurement along a random direction pair.
                let h = SMatrix::<f64, 2, 6>::from_fn(|r, c| {
                    if c < 3 {
                        rng.normal() + if r == c { 1.0 } else { 0.0 }
                    } else {
                        0.0
                    }
                });
                let z = nalgebra::SVector::<f64, 2>::new(rng.normal(), rng.normal()) * 0.02;
                let s = h * g.cov * h.transpose() + SMatrix::<f64, 2, 2>::identity() * 1e-4;
                let gain = g.cov * h.transpose() * s.try_inverse().unwrap();
                g.mean += gain * (z - h * g.mean);
                g.cov = symmetric(g.cov - gain * h * g.cov);
            }
            out.push(g.clone());
        }
        out
    }

    #[test]
    fn chains_smoothed_side_by_side_equal_each_alone_to_the_bit() {
        let (f, q) = motion(0.9).keypoint_transition();
        let m = Linear::new(f, q);
        // Seven chains: a group of four, and three (a group with a lane
        // repeated); chain 2 has a replaced state (a break).
        let mut chains: Vec<Vec<Gaussian<6>>> = (0..7)
            .map(|c| joint_chain(c + 1, 40, 3 + c as usize, &m))
            .collect();
        chains[2][20] = Gaussian {
            mean: nalgebra::SVector::<f64, 6>::repeat(3.0),
            cov: SMatrix::<f64, 6, 6>::identity(),
        };
        let alone: Vec<(Vec<Gaussian<6>>, usize)> = chains.iter().map(|c| rts(c, &m)).collect();
        let breaks = rts_columns(&mut chains, &m);
        assert_eq!(breaks, alone.iter().map(|a| a.1).sum::<usize>());
        assert!(alone[2].1 >= 1);
        for (together, (each, _)) in chains.iter().zip(&alone) {
            assert_eq!(together, each);
        }
        // Two chains only (below a group's worth): the same, one by one.
        let mut two = vec![joint_chain(9, 30, 4, &m), joint_chain(10, 30, 5, &m)];
        let alone: Vec<_> = two.iter().map(|c| rts(c, &m).0).collect();
        rts_columns(&mut two, &m);
        assert_eq!(two, alone);
    }
}
