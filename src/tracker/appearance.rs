//! Appearance: re-identification embeddings as a likelihood ratio whose two
//! distributions are learnt from the sequence itself.
//!
//! How much an embedding says about who a box is depends on the detector and
//! the scene (FairMOT's on CMC: the nearest neighbour in the next frame is
//! the same box only 64-75 % of the time), so no weight is set by hand. The
//! cosine distance `d` between a track's appearance and a box's embedding
//! enters the association cost as `-ln(p_same(d) / p_different(d))`, both
//! densities histograms learnt online from what geometry alone is sure of:
//! a match that was the only feasible pair of both its track and its box
//! (an *unambiguous* match). Its box gives a `same` sample, every other box
//! of that camera and frame a `different` one, all measured from the same
//! reference (the track's appearance before the match), so the two share
//! one scale. Only unambiguous matches move a track's appearance: a swap in
//! a crowd cannot teach the track the wrong person, which would otherwise
//! lock the swap in (measured: CMC2 IDF1 99.5 without embeddings, 73.6 with
//! every match learnt from and averaged in).
//!
//! Embeddings that carry no information must do no harm. The ratio is used
//! only once the two distributions differ beyond chance: the area under
//! their ROC curve must exceed 1/2 by [`SIGNIFICANCE_Z`] standard errors of
//! its null distribution (Mann-Whitney). Shuffled embeddings give two
//! samples of one distribution, so the ratio stays exactly 1. Each bin's
//! log ratio is further shrunk by its evidence, `n / (n + EVIDENCE_HALF)`.
//!
//! A track keeps one appearance per camera (views differ: front and back)
//! and an overall one used where a camera has none yet; each is an
//! exponential moving average of unit embeddings ([`MOMENTUM`] 0.9, as
//! MV-GLMB-AB).

/// Histogram bins over the cosine distance `[0, MAX_DISTANCE]`.
pub const BINS: usize = 40;

/// Distances beyond this share the last bin (unit vectors: at most 2, but
/// embeddings of people are rarely further apart than orthogonal).
pub const MAX_DISTANCE: f64 = 1.0;

/// Pseudo-count per bin of both histograms (Laplace smoothing).
pub const PRIOR_PER_BIN: f64 = 0.5;

/// Samples in a bin (both histograms) at which its log ratio gets half its
/// weight: a bin with little data says little, whatever its ratio.
pub const EVIDENCE_HALF: f64 = 20.0;

/// Standard errors by which the ROC area must exceed 1/2 before the ratio
/// is used (one-sided, p < 1e-4 under "no information").
pub const SIGNIFICANCE_Z: f64 = 4.0;

/// Relative growth of the samples that triggers a new log ratio table.
pub const REFRESH_GROWTH: f64 = 1.0 / 32.0;

/// Weight of the old appearance in the moving average.
pub const MOMENTUM: f32 = 0.9;

/// At most this many `different` samples per match: a crowd gives plenty,
/// and all boxes would cost `n^2` per camera and frame.
pub const DIFFERENT_PER_MATCH: usize = 8;

/// `a . b` over the common length, in eight independent partial sums so
/// the loop vectorises (a single running sum cannot be reordered).
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    const LANES: usize = 8;
    let mut acc = [0.0f32; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        let (x, y): (&[f32; LANES], &[f32; LANES]) = match (x.try_into(), y.try_into()) {
            (Ok(x), Ok(y)) => (x, y),
            _ => unreachable!("chunks_exact gives chunks of LANES"),
        };
        for k in 0..LANES {
            acc[k] += x[k] * y[k];
        }
    }
    let tail: f32 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    acc.iter().sum::<f32>() + tail
}

/// `1 / |e|` for a usable embedding, 0 for an empty or zero one.
pub fn inverse_norm(e: &[f32]) -> f32 {
    let norm = dot(e, e).sqrt();
    if norm > 0.0 && norm.is_finite() {
        1.0 / norm
    } else {
        0.0
    }
}

/// Which of the boxes `[left, top, width, height]` overlap another one
/// (touching edges do not count). A sweep over the boxes sorted by left
/// edge: `O(n log n)` plus the overlapping pairs.
pub fn overlapping(boxes: &[[f64; 4]]) -> Vec<bool> {
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    order.sort_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
    let mut out = vec![false; boxes.len()];
    for (k, &a) in order.iter().enumerate() {
        let [l, t, w, h] = boxes[a];
        for &b in &order[k + 1..] {
            let [l2, t2, _, h2] = boxes[b];
            if l2 >= l + w {
                break;
            }
            if t2 < t + h && t < t2 + h2 {
                out[a] = true;
                out[b] = true;
            }
        }
    }
    out
}

/// Cosine distance `1 - a.b * scale` of a unit vector `a` and an embedding
/// `b` whose inverse norm is `scale`, in `[0, 2]`; `None` when the
/// dimensions differ or either is empty.
pub fn cosine_distance(a: &[f32], b: &[f32], scale: f32) -> Option<f64> {
    if a.is_empty() || a.len() != b.len() || scale == 0.0 {
        return None;
    }
    Some((1.0 - (dot(a, b) * scale) as f64).clamp(0.0, 2.0))
}

/// A histogram of distances with a uniform prior.
#[derive(Debug, Clone)]
struct Histogram {
    counts: [f64; BINS],
    samples: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            counts: [0.0; BINS],
            samples: 0.0,
        }
    }
}

impl Histogram {
    fn bin(d: f64) -> usize {
        ((d / MAX_DISTANCE * BINS as f64) as usize).min(BINS - 1)
    }

    fn add(&mut self, d: f64) {
        self.counts[Self::bin(d)] += 1.0;
        self.samples += 1.0;
    }

    /// Smoothed probability of bin `b` (up to the bin width, which cancels
    /// in a ratio).
    fn probability(&self, b: usize) -> f64 {
        (self.counts[b] + PRIOR_PER_BIN) / (self.samples + PRIOR_PER_BIN * BINS as f64)
    }
}

/// Area under the ROC curve of "smaller distance means the same person":
/// `P(d_same < d_different)`, ties counted half.
fn roc_area(same: &Histogram, different: &Histogram) -> f64 {
    if same.samples == 0.0 || different.samples == 0.0 {
        return 0.5;
    }
    let mut above = different.samples;
    let mut area = 0.0;
    for b in 0..BINS {
        above -= different.counts[b];
        area += same.counts[b] * (above + 0.5 * different.counts[b]);
    }
    area / (same.samples * different.samples)
}

/// The two distance distributions of one sequence, and the log ratio table
/// they give.
#[derive(Debug, Clone)]
pub struct AppearanceModel {
    same: Histogram,
    different: Histogram,
    /// `ln(p_same / p_different)` per bin, weighted; all 0 while the two
    /// distributions are not told apart.
    table: [f64; BINS],
    /// Samples (both kinds) when `table` was computed.
    refreshed_at: f64,
    /// Whether the distributions differed beyond chance then.
    informative: bool,
}

impl Default for AppearanceModel {
    fn default() -> Self {
        AppearanceModel {
            same: Histogram::default(),
            different: Histogram::default(),
            table: [0.0; BINS],
            refreshed_at: 0.0,
            informative: false,
        }
    }
}

impl AppearanceModel {
    /// `ln(p_same(d) / p_different(d))` as of the last [`Self::refresh`]:
    /// positive where `d` is typical of the same person, 0 where nothing has
    /// been learnt or the embeddings carry no information.
    pub fn log_ratio(&self, d: f64) -> f64 {
        self.table[Histogram::bin(d)]
    }

    /// A distance between one person's appearance and their own box.
    pub fn learn_same(&mut self, d: f64) {
        self.same.add(d);
    }

    /// A distance between one person's appearance and another's box.
    pub fn learn_different(&mut self, d: f64) {
        self.different.add(d);
    }

    /// Whether the two distributions differed beyond chance at the last
    /// [`Self::refresh`].
    pub fn informative(&self) -> bool {
        self.informative
    }

    /// Whether the two distributions differ beyond chance now.
    fn significant(&self) -> bool {
        let (n1, n2) = (self.same.samples, self.different.samples);
        if n1 < 1.0 || n2 < 1.0 {
            return false;
        }
        let se = ((n1 + n2 + 1.0) / (12.0 * n1 * n2)).sqrt();
        roc_area(&self.same, &self.different) - 0.5 > SIGNIFICANCE_Z * se
    }

    /// Recomputes the log ratio table from the samples learnt so far, once
    /// they have grown by [`REFRESH_GROWTH`] since the last time: the table
    /// changes little from one sample to the next, and 2 x [`BINS`]
    /// logarithms every frame were a tenth of the appearance's cost.
    pub fn refresh(&mut self) {
        let n = self.same.samples + self.different.samples;
        if n == self.refreshed_at || n < self.refreshed_at * (1.0 + REFRESH_GROWTH) {
            return;
        }
        self.refreshed_at = n;
        self.informative = self.significant();
        if !self.informative {
            self.table = [0.0; BINS];
            return;
        }
        for b in 0..BINS {
            let n = self.same.counts[b] + self.different.counts[b];
            let weight = n / (n + EVIDENCE_HALF);
            self.table[b] =
                weight * (self.same.probability(b).ln() - self.different.probability(b).ln());
        }
    }

    /// Samples learnt so far: (same, different).
    pub fn samples(&self) -> (usize, usize) {
        (self.same.samples as usize, self.different.samples as usize)
    }
}

/// A track's appearance: per camera and overall, unit vectors (empty where
/// none has been seen).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Appearance {
    /// One per camera, in calibration order.
    pub cameras: Vec<Vec<f32>>,
    /// Over all cameras.
    pub overall: Vec<f32>,
}

impl Appearance {
    /// What a box of `camera` is compared with: that camera's appearance, or
    /// the overall one before the camera has learnt one.
    pub fn reference(&self, camera: usize) -> Option<&[f32]> {
        match self.cameras.get(camera) {
            Some(a) if !a.is_empty() => Some(a),
            _ => (!self.overall.is_empty()).then_some(self.overall.as_slice()),
        }
    }

    /// Moves camera `camera`'s and the overall appearance towards the
    /// embedding `e` of inverse norm `scale` (0: nothing to learn).
    pub fn update(&mut self, camera: usize, e: &[f32], scale: f32) {
        if scale == 0.0 || e.is_empty() {
            return;
        }
        if self.cameras.len() <= camera {
            self.cameras.resize(camera + 1, Vec::new());
        }
        blend(&mut self.cameras[camera], e, scale);
        blend(&mut self.overall, e, scale);
    }

    /// Whether any appearance has been learnt.
    pub fn is_empty(&self) -> bool {
        self.overall.is_empty()
    }
}

/// `a = unit(MOMENTUM a + (1 - MOMENTUM) e scale)`, or `e scale` when `a`
/// is empty or of another dimension.
fn blend(a: &mut Vec<f32>, e: &[f32], scale: f32) {
    if a.len() != e.len() {
        a.clear();
        a.extend(e.iter().map(|v| v * scale));
        return;
    }
    for (x, y) in a.iter_mut().zip(e) {
        *x = MOMENTUM * *x + (1.0 - MOMENTUM) * y * scale;
    }
    let inv = inverse_norm(a);
    a.iter_mut().for_each(|x| *x *= inv);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(e: &[f32]) -> Vec<f32> {
        let s = inverse_norm(e);
        e.iter().map(|v| v * s).collect()
    }

    #[test]
    fn the_ratio_is_one_until_learnt_and_follows_the_data() {
        let mut m = AppearanceModel::default();
        m.refresh();
        assert_eq!(m.log_ratio(0.1), 0.0);
        for _ in 0..200 {
            m.learn_same(0.1);
            m.learn_different(0.9);
        }
        // Learnt but not yet refreshed: still neutral.
        assert_eq!(m.log_ratio(0.1), 0.0);
        m.refresh();
        assert!(m.informative());
        assert!(m.log_ratio(0.1) > 2.0 && m.log_ratio(0.9) < -2.0);
        // Where neither distribution has data the ratio stays 1.
        assert_eq!(m.log_ratio(0.6), 0.0);
        assert_eq!(m.samples(), (200, 200));
    }

    #[test]
    fn uninformative_distances_give_a_ratio_of_exactly_one() {
        // Both from one distribution, as shuffled embeddings give, with
        // different sample sizes and some sampling noise.
        let mut m = AppearanceModel::default();
        for k in 0..3000u64 {
            let d = ((k * 7919) % 1000) as f64 / 1000.0;
            if k % 3 == 0 {
                m.learn_same(d);
            } else {
                m.learn_different(d);
            }
        }
        m.refresh();
        assert!(!m.informative());
        for b in 0..BINS {
            assert_eq!(m.log_ratio(b as f64 * MAX_DISTANCE / BINS as f64), 0.0);
        }
    }

    #[test]
    fn a_weak_but_real_difference_is_found_with_enough_samples() {
        let mut m = AppearanceModel::default();
        for k in 0..2000u64 {
            let u = ((k * 7919) % 1000) as f64 / 1000.0;
            m.learn_same(0.3 + 0.4 * u);
            m.learn_different(0.35 + 0.4 * u);
        }
        m.refresh();
        assert!(m.informative());
        assert!(m.log_ratio(0.32) > 0.0 && m.log_ratio(0.73) < 0.0);
    }

    #[test]
    fn the_table_follows_the_samples_in_steps() {
        let mut m = AppearanceModel::default();
        for _ in 0..100 {
            m.learn_same(0.1);
            m.learn_different(0.9);
        }
        m.refresh();
        let first = m.log_ratio(0.1);
        // One more sample of 200 is below the growth that recomputes.
        m.learn_same(0.1);
        m.refresh();
        assert_eq!(m.log_ratio(0.1), first);
        for _ in 0..10 {
            m.learn_same(0.1);
        }
        m.refresh();
        assert!(m.log_ratio(0.1) > first);
    }

    #[test]
    fn dot_products_of_any_length() {
        let a: Vec<f32> = (0..19).map(|k| k as f32).collect();
        let expected: f32 = a.iter().map(|x| x * x).sum();
        assert_eq!(dot(&a, &a), expected);
        assert_eq!(dot(&a[..3], &a[..3]), 5.0);
        assert_eq!(dot(&[], &[]), 0.0);
    }

    #[test]
    fn roc_area_of_separated_and_equal_samples() {
        let (mut a, mut b) = (Histogram::default(), Histogram::default());
        a.add(0.1);
        b.add(1.0);
        assert_eq!(roc_area(&a, &b), 1.0);
        assert_eq!(roc_area(&b, &a), 0.0);
        assert_eq!(roc_area(&a, &a), 0.5);
        assert_eq!(roc_area(&a, &Histogram::default()), 0.5);
    }

    #[test]
    fn appearance_averages_unit_vectors_per_camera() {
        let mut a = Appearance::default();
        assert_eq!(a.reference(0), None);
        a.update(1, &[2.0, 0.0], 0.5);
        assert_eq!(a.reference(0), Some(&[1.0, 0.0][..]));
        a.update(1, &[0.0, 3.0], 1.0 / 3.0);
        let r = a.reference(1).unwrap().to_vec();
        assert!((r[0] * r[0] + r[1] * r[1] - 1.0).abs() < 1e-6 && r[0] > r[1]);
        let d = |b: &[f32]| cosine_distance(&r, b, inverse_norm(b)).unwrap();
        assert!(d(&[1.0, 0.0]) < d(&[0.0, 1.0]));
        let before = a.clone();
        a.update(1, &[], 0.0);
        a.update(1, &[0.0, 0.0], 0.0);
        assert_eq!(a, before);
    }

    #[test]
    fn overlapping_boxes_are_found_by_the_sweep() {
        let boxes = [
            [0.0, 0.0, 10.0, 10.0],
            [100.0, 0.0, 10.0, 10.0],
            [5.0, 5.0, 10.0, 10.0],
            [10.0, 20.0, 5.0, 5.0],
            [15.0, 0.0, 5.0, 30.0],
        ];
        // 0 and 2 overlap; 3 is below both; 4 touches 2's right edge only.
        assert_eq!(overlapping(&boxes), [true, false, true, false, false]);
        assert!(overlapping(&[]).is_empty());
    }

    #[test]
    fn distances_need_matching_dimensions() {
        let a = unit(&[1.0, 0.0]);
        assert_eq!(cosine_distance(&a, &[1.0, 0.0, 0.0], 1.0), None);
        assert_eq!(cosine_distance(&[], &[], 1.0), None);
        assert_eq!(cosine_distance(&a, &[0.0, 0.0], 0.0), None);
        assert!((cosine_distance(&a, &[-2.0, 0.0], 0.5).unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(inverse_norm(&[f32::NAN]), 0.0);
    }
}
