//! Per-camera data association: the cost matrix of tracks against one
//! camera's detections, its gates, and the assignment.
//!
//! The cost of a pair is `-ln N(b; z_hat, S)` with `z_hat`, `S` from the
//! unscented transform of the track's kinematic block through the box
//! projection. The innovation depends on the track and the camera only, so it
//! is computed once per (track, camera) and handed on to the update.

use crate::camera::Camera;
use crate::frame::Detection;
use crate::lap;
use crate::measurement::{box_measurement, project_box, BoxVector};
use crate::state::{Track, KIN_DIM};
use crate::ukf::{unscented_innovation, Innovation, Weights};
use nalgebra::{Matrix4, Vector2};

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
}

/// Gates and noise of the box association.
#[derive(Debug, Clone, Copy)]
pub struct AssocParams {
    /// Ground-plane gate (m).
    pub tau_g: f64,
    /// Cost gate.
    pub tau_c: f64,
    /// Std of left/top as a fraction of the predicted box height.
    pub box_pos_std: f64,
    /// Std of ln w, ln h.
    pub box_size_std: f64,
}

/// A track paired with a detection, carrying the innovation that scored it.
#[derive(Debug, Clone)]
pub struct Match {
    /// Index into the track list.
    pub track: usize,
    /// Index into the candidate list.
    pub candidate: usize,
    /// The innovation, reused by the update.
    pub innovation: BoxInnovation,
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
pub fn box_noise(z_hat: &BoxVector, p: &AssocParams) -> Matrix4<f64> {
    let pos = p.box_pos_std * z_hat[3].exp();
    let size = p.box_size_std;
    Matrix4::from_diagonal(&nalgebra::Vector4::new(
        pos * pos,
        pos * pos,
        size * size,
        size * size,
    ))
}

/// Innovation of `track` in `camera`, or `None` when the track is not
/// visible there (behind the camera or its box fully outside the image).
pub fn box_innovation(
    track: &Track,
    camera: &Camera,
    weights: &Weights,
    p: &AssocParams,
) -> Option<BoxInnovation> {
    let z0 = project_box(camera, &track.kin.mean)?;
    if !box_overlaps_image(&z0, camera) {
        return None;
    }
    let r = box_noise(&z0, p);
    unscented_innovation(&track.kin, weights, &r, |x| project_box(camera, x))
}

fn box_overlaps_image(z: &BoxVector, camera: &Camera) -> bool {
    let (l, t, w, h) = (z[0], z[1], z[2].exp(), z[3].exp());
    l < camera.width && t < camera.height && l + w > 0.0 && t + h > 0.0
}

/// Associates `tracks` with one camera's candidates.
pub fn associate(
    tracks: &[Track],
    camera: &Camera,
    candidates: &[Candidate],
    weights: &Weights,
    p: &AssocParams,
) -> Association {
    let (n, m) = (tracks.len(), candidates.len());
    let mut cost = vec![f64::INFINITY; n * m];
    let mut innovations: Vec<Option<BoxInnovation>> = Vec::with_capacity(n);
    for (i, track) in tracks.iter().enumerate() {
        let c = track.kin.centre();
        let centre = Vector2::new(c.x, c.y);
        let near: Vec<usize> = (0..m)
            .filter(|&j| (candidates[j].floor - centre).norm() <= p.tau_g)
            .collect();
        // The unscented transform is the expensive part: skip it for tracks
        // that no detection of this camera passes the ground gate for.
        let inn = if near.is_empty() {
            None
        } else {
            box_innovation(track, camera, weights, p)
        };
        if let Some(inn) = &inn {
            for j in near {
                let c = inn.nll(&candidates[j].z);
                if c <= p.tau_c {
                    cost[i * m + j] = c;
                }
            }
        }
        innovations.push(inn);
    }
    let assignment = lap::solve(&cost, n, m);
    let mut taken = vec![false; m];
    let mut matches = Vec::new();
    for (i, a) in assignment.into_iter().enumerate() {
        if let (Some(j), Some(inn)) = (a, innovations[i].take()) {
            taken[j] = true;
            matches.push(Match {
                track: i,
                candidate: j,
                innovation: inn,
            });
        }
    }
    let unmatched = (0..m).filter(|&j| !taken[j]).collect();
    Association { matches, unmatched }
}

/// Builds the candidates of one camera: detections scoring at least
/// `min_score` whose floor point exists and lies in the area. Returns them and
/// the number dropped for being outside the area (or above the horizon).
pub fn candidates<'a>(
    dets: &'a [Detection],
    camera: &Camera,
    min_score: f64,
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
            }),
            _ => outside += 1,
        }
    }
    (out, outside)
}
