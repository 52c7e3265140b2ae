//! Per-camera data association: the cost matrix of tracks against one
//! camera's detections, its gates, and the assignment.
//!
//! The cost of a pair is `-ln N(b; z_hat, S)` with `z_hat`, `S` from the
//! unscented transform of the track's kinematic block through the box
//! projection. The innovation depends on the track and the camera only, so it
//! is computed once per (track, camera) and handed on to the update.

use crate::model::camera::Camera;
use crate::model::frame::Detection;
use crate::numeric::elementary::{exp, ln};
use crate::numeric::lap;
use crate::tracker::appearance::{inverse_norm, overlapping};
use crate::tracker::measurement::{
    box_measurement, project_box, BoxSigmaPoints, BoxVector, BOX_STATE,
};
use crate::tracker::state::{Gaussian, Track, KIN_DIM, SHAPE};
use crate::tracker::ukf::{unscented_innovation_marginal_slr, Innovation, Weights};
use nalgebra::{Matrix4, Matrix4x6, Matrix6x4, Vector2, Vector6};

/// Innovation of a track's box in one camera.
pub type BoxInnovation = Innovation<KIN_DIM, 4>;

/// A detection ready for association: the detection, its measurement vector
/// and the floor point under its bottom centre.
#[derive(Debug, Clone)]
pub struct Candidate<'a> {
    /// The detection.
    pub det: &'a Detection,
    /// Index of the detection in its camera's list.
    pub index: usize,
    /// `[left, top, ln w, ln h]`.
    pub z: BoxVector,
    /// Back-projected bottom centre.
    pub floor: Vector2<f64>,
    /// Std (m) of that floor point along its worst direction, from the box
    /// noise of its bottom centre: a far person seen at a grazing angle
    /// lands metres from where a near one would for the same pixel error.
    pub floor_std: f64,
    /// `1 / |embedding|` of the detection's appearance embedding, 0 without
    /// one (see [`crate::tracker::appearance`]).
    pub appearance_scale: f32,
}

/// Gates and noise of the box association.
#[derive(Debug, Clone, Copy)]
pub struct AssocParams {
    /// Ground-plane gate (m).
    pub tau_g: f64,
    /// The ground gate widens by this many floor-point stds of the detection.
    pub floor_sigmas: f64,
    /// Cost gate at the nominal detection probability.
    pub tau_c: f64,
    /// Gate on the squared Mahalanobis distance of a box (4 dof).
    pub gate_mahalanobis: f64,
    /// Nominal detection probability of a visible person.
    pub p_detect: f64,
    /// Floor of the detection probability of an occluded person.
    pub p_detect_min: f64,
    /// Lower the detection probability of tracks hidden by nearer ones.
    pub occlusion: bool,
    /// Std of the log half-axes added in the shape-change mode (0: off).
    pub shape_jump_std: f64,
    /// Prior probability of a shape change in a frame.
    pub shape_jump_prob: f64,
    /// Std of `[left, top, ln w, ln h]`, left and top as fractions of the
    /// predicted box height.
    pub box_std: [f64; 4],
    /// Std of each box edge in pixels, added to the relative noise (0: none).
    pub box_std_px: f64,
}

/// A track paired with a detection. The innovation that scored it stays in
/// the camera's [`AssocScratch`] ([`AssocScratch::innovation`]) until the
/// camera's next association, so it is not copied around.
#[derive(Debug, Clone, Copy)]
pub struct Match {
    /// Index into the track list.
    pub track: usize,
    /// Index into the candidate list.
    pub candidate: usize,
    /// Whether the pair was scored under the shape-change mode: the update
    /// must then start from the track's state with that mode's covariance.
    pub shape_jump: bool,
    /// Whether geometry alone left no choice: the pair was the only feasible
    /// one of both its track and its detection. Only computed when the
    /// association had an appearance term (false otherwise).
    pub unambiguous: bool,
}

/// Buffers of one camera's association, kept between frames so the hot
/// loop does not allocate (allocation was a tenth of CMC1's instructions).
#[derive(Debug, Default)]
pub struct AssocScratch {
    solver: lap::Solver,
    cost: Vec<f64>,
    jumped: Vec<bool>,
    near: Vec<usize>,
    /// Feasible pairs per track and per candidate (with appearance only).
    per_track: Vec<u32>,
    per_candidate: Vec<u32>,
    innovations: Vec<[Option<BoxInnovation>; 2]>,
    mean_boxes: Vec<Option<(BoxVector, f64)>>,
}

impl AssocScratch {
    /// A scratch holding an association made elsewhere (the multi mode's
    /// best hypothesis), so that what reads an association (camera health,
    /// the trace) reads this one alike: per track its innovations in both
    /// modes, its mean box, and its feasible `(candidate, cost)` pairs over
    /// `candidates` candidates.
    pub fn of_association(
        tracks: impl Iterator<Item = ([Option<BoxInnovation>; 2], Option<(BoxVector, f64)>)>,
        feasible: &[Vec<(usize, f64)>],
        candidates: usize,
    ) -> AssocScratch {
        let mut s = AssocScratch::default();
        for (inn, mean_box) in tracks {
            s.innovations.push(inn);
            s.mean_boxes.push(mean_box);
        }
        let n = s.innovations.len();
        let cols = candidates + n;
        s.cost.resize(n * cols, f64::INFINITY);
        for (i, pairs) in feasible.iter().enumerate().take(n) {
            for &(j, c) in pairs.iter().filter(|(j, _)| *j < candidates) {
                s.cost[i * cols + j] = c;
            }
        }
        s
    }

    /// The innovation that scored `m` in the last association through this
    /// scratch (`None` for a match it did not produce).
    pub fn innovation(&self, m: &Match) -> Option<&BoxInnovation> {
        self.innovations.get(m.track)?[m.shape_jump as usize].as_ref()
    }

    /// Whether track `track`'s predicted box (the box of its mean) in the
    /// last association through this scratch overlaps `camera`'s image.
    pub fn mean_box_in_image(&self, track: usize, camera: &Camera) -> bool {
        self.mean_boxes
            .get(track)
            .and_then(Option::as_ref)
            .is_some_and(|(z, _)| box_overlaps_image(z, camera))
    }

    /// The feasible pairs of track `track` in the last association through
    /// this scratch, over `candidates` candidates: `(candidate, cost)`
    /// with the cost the assignment saw (appearance included).
    pub fn feasible(&self, track: usize, candidates: usize) -> Vec<(usize, f64)> {
        let cols = candidates + self.innovations.len();
        let row = track * cols;
        (0..candidates)
            .filter_map(|j| {
                let c = *self.cost.get(row + j)?;
                c.is_finite().then_some((j, c))
            })
            .collect()
    }
}

/// Result of one camera's association.
#[derive(Debug, Clone, Default)]
pub struct Association {
    /// Assigned pairs.
    pub matches: Vec<Match>,
    /// Candidates that no track took (indices into the candidate list).
    pub unmatched: Vec<usize>,
}

/// Box measurement noise for a predicted box: positional noise grows with
/// the box's size, as a detector's does. Depending on the prediction, not on
/// the detection, keeps `S` detection-independent.
///
/// A detector also has an error of a few pixels whatever the box's size (the
/// stride of its feature map, the blur of a small person): `box_std_px` per
/// edge, added in variance. An edge's `px^2` adds `px^2` to left and top and,
/// since a width is the difference of two edges, `2 px^2 / w^2` to `ln w`
/// (`2 px^2 / h^2` to `ln h`). It is what matters for small, far boxes, whose
/// relative noise would otherwise be taken as a fraction of a pixel.
pub fn box_noise(z_hat: &BoxVector, p: &AssocParams) -> Matrix4<f64> {
    let h = exp(z_hat[3]);
    let [l, t, w, hh] = p.box_std;
    let mut d = nalgebra::Vector4::new((l * h).powi(2), (t * h).powi(2), w * w, hh * hh);
    if p.box_std_px > 0.0 {
        let px2 = p.box_std_px * p.box_std_px;
        let width = exp(z_hat[2]);
        d += nalgebra::Vector4::new(px2, px2, 2.0 * px2 / (width * width), 2.0 * px2 / (h * h));
    }
    Matrix4::from_diagonal(&d)
}

/// Innovation of `track` in `camera`, or `None` when the track is not
/// visible there (behind the camera or its box fully outside the image).
pub fn box_innovation(
    kin: &Gaussian<KIN_DIM>,
    camera: &Camera,
    weights: &Weights,
    p: &AssocParams,
) -> Option<BoxInnovation> {
    let sigma = BoxSigmaPoints::new(kin, weights)?;
    let z0 = sigma.project(camera, 0)?;
    let mut out = None;
    box_prediction(kin, &sigma, &z0, camera, weights, p, &mut out);
    out
}

/// [`box_innovation`] from the track's box sigma points and the box `z0` of
/// their mean, written to `out` (left `None` when the box cannot be
/// predicted); returns the box's regression Jacobian on [`BOX_STATE`].
pub(crate) fn box_prediction(
    kin: &Gaussian<KIN_DIM>,
    sigma: &BoxSigmaPoints,
    z0: &BoxVector,
    camera: &Camera,
    weights: &Weights,
    p: &AssocParams,
    out: &mut Option<BoxInnovation>,
) -> Option<Matrix4x6<f64>> {
    if !box_overlaps_image(z0, camera) {
        return None;
    }
    let r = box_noise(z0, p);
    let boxes = sigma.project_all(camera, z0)?;
    unscented_innovation_marginal_slr(kin, &BOX_STATE, &sigma.points, weights, &r, out, |i| {
        Some(boxes[i])
    })
}

/// The innovation under the shape-change mode, from the normal one: the
/// mode adds `extra` (a diagonal over [`BOX_STATE`], see
/// [`shape_jump_extra`]) to the state covariance, which through the
/// regression Jacobian `J` adds `J extra J^T` to `S` and `extra J^T` to the
/// cross covariance. No second unscented transform: this halved the cost of
/// association at no measurable loss on CMC.
pub fn jump_innovation(
    normal: &BoxInnovation,
    jac: &Matrix4x6<f64>,
    extra: &Vector6<f64>,
) -> Option<BoxInnovation> {
    let e_jt = Matrix6x4::from_fn(|i, j| extra[i] * jac[(j, i)]);
    let s = normal.s + jac * e_jt;
    let mut pxz = normal.pxz;
    for (i, &row) in BOX_STATE.iter().enumerate() {
        for j in 0..4 {
            pxz[(row, j)] += e_jt[(i, j)];
        }
    }
    BoxInnovation::from_parts(normal.z_hat, s, pxz)
}

/// The extra variance the shape-change mode adds to [`BOX_STATE`]: `std^2`
/// on the log half-axes and the matching spread of the centre height (see
/// [`crate::tracker::motion::shape_jump`]).
pub fn shape_jump_extra(kin: &Gaussian<KIN_DIM>, std: f64) -> Vector6<f64> {
    let half_z = exp(kin.mean[SHAPE + 2]);
    Vector6::new(
        0.0,
        0.0,
        (std * half_z).powi(2),
        std * std,
        std * std,
        std * std,
    )
}

fn box_overlaps_image(z: &BoxVector, camera: &Camera) -> bool {
    let (l, t, w, h) = (z[0], z[1], exp(z[2]), exp(z[3]));
    l < camera.width && t < camera.height && l + w > 0.0 && t + h > 0.0
}

/// Associates `tracks` with one camera's candidates: the single best
/// assignment hypothesis of this camera, where each track either takes one
/// detection or is missed.
///
/// Taking detection `j` costs `-ln(P_D g_ij / kappa)`, missing costs
/// `-ln(1 - P_D)`; only their difference matters, so the cost of a pair is
/// `nll_ij - tau_i` with `tau_i = tau_C + logit(P_D,i) - logit(P_D)`: at the
/// nominal detection probability a pair is worth taking below `tau_C`, and a
/// track hidden behind a nearer one (lower `P_D,i`) needs a better match.
/// Solved as a rectangular assignment with one "missed" column per track.
/// `sigmas[i]` are track `i`'s box sigma points ([`BoxSigmaPoints::new`] of
/// its kinematic state; `None`: the track cannot be predicted).
/// `appearance(i, j)`, when given, is added to the cost of every feasible
/// pair: minus the appearance log likelihood ratio of track `i` and
/// candidate `j` ([`crate::tracker::appearance`]).
#[allow(clippy::too_many_arguments)]
pub fn associate(
    tracks: &[Track],
    sigmas: &[Option<BoxSigmaPoints>],
    camera: &Camera,
    candidates: &[Candidate],
    weights: &Weights,
    p: &AssocParams,
    appearance: Option<&dyn Fn(usize, usize) -> f64>,
    scratch: &mut AssocScratch,
) -> Association {
    let (n, m) = (tracks.len(), candidates.len());
    let cols = m + n;
    let AssocScratch {
        solver,
        cost,
        jumped,
        near,
        per_track,
        per_candidate,
        innovations,
        mean_boxes,
    } = scratch;
    mean_boxes.clear();
    mean_boxes.extend(tracks.iter().zip(sigmas).map(|(t, sigma)| {
        let z0 = match sigma {
            Some(sigma) => sigma.project(camera, 0),
            None => project_box(camera, &t.kin.mean),
        };
        z0.map(|z| (z, camera.depth(&t.kin.centre())))
    }));
    let pd = detection_probabilities(mean_boxes, p);
    cost.clear();
    cost.resize(n * cols, f64::INFINITY);
    jumped.clear();
    jumped.resize(n * cols, false);
    innovations.clear();
    let jump_penalty = -p.shape_jump_prob.ln();
    for (i, track) in tracks.iter().enumerate() {
        cost[i * cols + m + i] = 0.0;
        let c = track.kin.centre();
        let centre = Vector2::new(c.x, c.y);
        near.clear();
        near.extend((0..m).filter(|&j| passes_ground_gate(centre, &candidates[j], p)));
        // The innovations are written where they are kept: moving them
        // (600 bytes each) was a twentieth of CMC1's instructions.
        innovations.push([None, None]);
        let [normal, jumped_inn] = innovations.last_mut().expect("just pushed");
        // The unscented transform is the expensive part: skip it for tracks
        // that no detection of this camera passes the ground gate for.
        let jac = match (&sigmas[i], &mean_boxes[i]) {
            (Some(sigma), Some((z0, _))) if !near.is_empty() => {
                box_prediction(&track.kin, sigma, z0, camera, weights, p, normal)
            }
            _ => None,
        };
        let tau = p.tau_c + logit(pd[i]) - logit(p.p_detect);
        let pair_cost = |inn: &BoxInnovation, z: &BoxVector, penalty: f64| {
            let m2 = inn.mahalanobis2(z);
            let c = inn.nll_at(m2) + penalty - tau;
            (c < 0.0 && m2 <= p.gate_mahalanobis).then_some(c)
        };
        if let Some(inn) = normal.as_ref() {
            for &j in near.iter() {
                if let Some(c) = pair_cost(inn, &candidates[j].z, 0.0) {
                    cost[i * cols + j] = c;
                }
            }
        }
        // Shape-change mode (a fall, a jump, a crouch): every pair is scored
        // under both modes and takes the cheaper. Scoring it only when the
        // normal mode explains nothing was half the cost but let a neighbour's
        // box pass for the changed person's (CMC5: 20 identities instead of 15).
        if let (Some(inn), Some(jac)) = (normal.as_ref(), &jac) {
            if p.shape_jump_std > 0.0 {
                *jumped_inn =
                    jump_innovation(inn, jac, &shape_jump_extra(&track.kin, p.shape_jump_std));
            }
        }
        if let Some(jinn) = jumped_inn.as_ref() {
            for &j in near.iter() {
                if let Some(c) = pair_cost(jinn, &candidates[j].z, jump_penalty) {
                    if c < cost[i * cols + j] {
                        cost[i * cols + j] = c;
                        jumped[i * cols + j] = true;
                    }
                }
            }
        }
    }
    // Geometry's feasible pairs per track and per candidate, counted before
    // the appearance term (which changes costs, never feasibility).
    per_track.clear();
    per_candidate.clear();
    if appearance.is_some() {
        per_track.resize(n, 0);
        per_candidate.resize(m, 0);
        for i in 0..n {
            for j in 0..m {
                if cost[i * cols + j].is_finite() {
                    per_track[i] += 1;
                    per_candidate[j] += 1;
                }
            }
        }
    }
    let unambiguous =
        |i: usize, j: usize| per_track.get(i) == Some(&1) && per_candidate.get(j) == Some(&1);
    if let Some(look) = appearance {
        // Against a miss (the box is clutter or someone else) the ratio
        // speaks too: a false box looks like nobody in particular, which
        // is what the "different" distribution describes.
        for i in 0..n {
            for j in 0..m {
                let c = &mut cost[i * cols + j];
                if c.is_finite() {
                    *c += look(i, j);
                }
            }
        }
    }
    let assignment = solver.solve(cost, n, cols);
    let mut taken = vec![false; m];
    let mut matches = Vec::new();
    for (i, &a) in assignment.iter().enumerate() {
        if let Some(j) = a.filter(|&j| j < m) {
            let shape_jump = jumped[i * cols + j];
            if innovations[i][shape_jump as usize].is_some() {
                taken[j] = true;
                matches.push(Match {
                    track: i,
                    candidate: j,
                    shape_jump,
                    unambiguous: unambiguous(i, j),
                });
            }
        }
    }
    let unmatched = (0..m).filter(|&j| !taken[j]).collect();
    Association { matches, unmatched }
}

/// Whether candidate `c`'s floor point is within the ground gate of a track
/// whose floor position is `centre`: `tau_g`, widened by `floor_sigmas`
/// of the floor point's std.
pub fn passes_ground_gate(centre: Vector2<f64>, c: &Candidate, p: &AssocParams) -> bool {
    (c.floor - centre).norm() <= p.tau_g + p.floor_sigmas * c.floor_std
}

pub(crate) fn logit(p: f64) -> f64 {
    ln(p / (1.0 - p))
}

/// Detection probability of each track in a camera: nominal, reduced by the
/// share of its predicted box covered by the box of a nearer track.
/// `boxes[i]` is track `i`'s predicted box in the camera and its depth
/// (`None`: not in front of the camera).
pub fn detection_probabilities(boxes: &[Option<(BoxVector, f64)>], p: &AssocParams) -> Vec<f64> {
    if !p.occlusion {
        return vec![p.p_detect; boxes.len()];
    }
    // Corners once per track, not once per pair (two exponentials each).
    let boxes: Vec<Option<([f64; 4], f64)>> = boxes
        .iter()
        .map(|b| b.as_ref().map(|(z, depth)| (corners(z), *depth)))
        .collect();
    boxes
        .iter()
        .map(|bi| {
            let Some((bi, di)) = bi else {
                return p.p_detect;
            };
            let covered = boxes
                .iter()
                .flatten()
                .filter(|(_, dk)| *dk < *di)
                .map(|(bk, _)| covered_share(bi, bk))
                .fold(0.0, f64::max);
            (p.p_detect * (1.0 - covered)).max(p.p_detect_min)
        })
        .collect()
}

/// `[left, top, right, bottom]` of a `[l, t, ln w, ln h]` box.
pub(crate) fn corners(b: &BoxVector) -> [f64; 4] {
    [b[0], b[1], b[0] + exp(b[2]), b[1] + exp(b[3])]
}

/// Share of box `a`'s area inside box `b`, both given by their corners.
pub(crate) fn covered_share(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let iw = a[2].min(b[2]) - a[0].max(b[0]);
    let ih = a[3].min(b[3]) - a[1].max(b[1]);
    if iw <= 0.0 || ih <= 0.0 {
        return 0.0;
    }
    iw * ih / ((a[2] - a[0]) * (a[3] - a[1]))
}

/// Worst-direction std of the floor point of `det`'s bottom centre: the box
/// noise of that pixel (`u = l + w/2`, `v = t + h`) pushed through the
/// floor homography's Jacobian (by finite differences of one pixel).
fn floor_std(
    camera: &Camera,
    det: &Detection,
    floor: Vector2<f64>,
    box_std: &[f64; 4],
    box_std_px: f64,
) -> f64 {
    let h = det.bbox[3];
    let [sl, st, sw, sh] = *box_std;
    // The bottom centre `(l + r) / 2` has half an edge's pixel variance, the
    // bottom edge a whole one (see `box_noise`).
    let px2 = box_std_px * box_std_px;
    let su = ((sl * h).powi(2) + (0.5 * det.bbox[2] * sw).powi(2) + 0.5 * px2).sqrt();
    let sv = ((st * h).powi(2) + (h * sh).powi(2) + px2).sqrt();
    let [u, v] = det.foot();
    let (Some(du), Some(dv)) = (
        camera.floor_point(u + 1.0, v),
        camera.floor_point(u, v + 1.0),
    ) else {
        return f64::INFINITY;
    };
    // Covariance J diag(su^2, sv^2) J^T; its largest eigenvalue.
    let (a, b) = ((du - floor) * su, (dv - floor) * sv);
    let c = a * a.transpose() + b * b.transpose();
    let (tr, det2) = (c[(0, 0)] + c[(1, 1)], c.determinant());
    (0.5 * tr + (0.25 * tr * tr - det2).max(0.0).sqrt()).sqrt()
}

/// Builds the candidates of one camera: detections scoring at least
/// `min_score` whose floor point exists and lies in the area. Returns them and
/// the number dropped for being outside the area (or above the horizon).
pub fn candidates<'a>(
    dets: &'a [Detection],
    camera: &Camera,
    min_score: f64,
    box_std: &[f64; 4],
    box_std_px: f64,
    inside: impl Fn(f64, f64) -> bool,
) -> (Vec<Candidate<'a>>, usize) {
    let mut out = Vec::with_capacity(dets.len());
    let mut outside = 0;
    for (index, det) in dets.iter().enumerate() {
        if det.score < min_score {
            continue;
        }
        let [u, v] = det.foot();
        match camera.floor_point(u, v) {
            Some(floor) if inside(floor.x, floor.y) => out.push(Candidate {
                det,
                index,
                z: box_measurement(det),
                floor,
                floor_std: floor_std(camera, det, floor, box_std, box_std_px),
                appearance_scale: inverse_norm(&det.embedding),
            }),
            _ => outside += 1,
        }
    }
    if out.iter().any(|c| c.appearance_scale > 0.0) {
        // A box overlapping another shows part of that person too: its
        // embedding describes a mixture, which the appearance model (learnt
        // on boxes of one person) cannot score. CMC2, FairMOT embeddings:
        // scoring them cost 12-17 IDF1 points, skipping them cost none.
        let boxes: Vec<[f64; 4]> = dets
            .iter()
            .filter(|d| d.score >= min_score)
            .map(|d| d.bbox)
            .collect();
        let shared = overlapping(&boxes);
        let mut used = dets
            .iter()
            .enumerate()
            .filter(|(_, d)| d.score >= min_score);
        let mut k = 0;
        for c in &mut out {
            // Candidates are in detection order, a subset of `boxes`.
            for (index, _) in used.by_ref() {
                k += 1;
                if index == c.index {
                    break;
                }
            }
            if shared[k - 1] {
                c.appearance_scale = 0.0;
            }
        }
    }
    (out, outside)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::params::TrackerParams;

    #[test]
    fn pixel_noise_adds_per_edge_variance_and_is_nothing_at_zero() {
        let mut p = TrackerParams::default().assoc_params();
        // A far person: 10 x 30 px.
        let z = BoxVector::new(100.0, 50.0, 10f64.ln(), 30f64.ln());
        let relative = box_noise(&z, &p);
        let [l, t, w, h] = p.box_std;
        let expected = [(l * 30.0).powi(2), (t * 30.0).powi(2), w * w, h * h];
        for (k, e) in expected.iter().enumerate() {
            assert!((relative[(k, k)] - e).abs() < 1e-9 * e, "{k}");
        }
        p.box_std_px = 4.0;
        let with = box_noise(&z, &p);
        let added = [16.0, 16.0, 2.0 * 16.0 / 100.0, 2.0 * 16.0 / 900.0];
        for (k, a) in added.iter().enumerate() {
            assert!((with[(k, k)] - relative[(k, k)] - a).abs() < 1e-9, "{k}");
        }
        // Four pixels on a 10 px wide box: ln w noise 0.58, not 0.13.
        assert!(
            (with[(2, 2)].sqrt() - 0.58).abs() < 0.01,
            "{}",
            with[(2, 2)].sqrt()
        );
    }
}
