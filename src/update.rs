//! Measurement update of a track from one camera's detection: the box first
//! (centre, velocity, shape), then each keypoint that was found.

use crate::associate::BoxInnovation;
use crate::camera::Camera;
use crate::frame::Detection;
use crate::measurement::{BoxVector, KEYPOINT_POSITION};
use crate::state::{Keypoint, KinVector, Track, CENTRE, SHAPE};
use crate::ukf::{ukf_update, unscented_innovation, unscented_innovation_marginal, Weights};
use nalgebra::{Matrix2, Vector2};

/// Parameters of the keypoint update.
#[derive(Debug, Clone, Copy)]
pub struct KeypointParams {
    /// Pixel std of a keypoint measurement.
    pub std: f64,
    /// Keypoints scoring below this are skipped.
    pub min_score: f64,
    /// Innovation gate: squared Mahalanobis distance (chi-square, 2 dof).
    pub gate: f64,
}

/// Updates the kinematic block from a box, reusing the association's innovation.
pub fn update_box(track: &mut Track, innovation: &BoxInnovation, z: &BoxVector) {
    ukf_update(&mut track.kin, innovation, z);
}

/// Updates every keypoint of `track` that `det` found, each with its own
/// small UKF; returns how many were rejected by the gate.
pub fn update_keypoints(
    track: &mut Track,
    camera: &Camera,
    det: &Detection,
    weights: &Weights,
    p: &KeypointParams,
) -> usize {
    let r = Matrix2::identity() * (p.std * p.std);
    let mut rejected = 0;
    for (kp, &[u, v, score]) in track.keypoints.iter_mut().zip(&det.keypoints) {
        if score < p.min_score || score <= 0.0 {
            continue;
        }
        if !update_keypoint(kp, camera, Vector2::new(u, v), &r, weights, p.gate) {
            rejected += 1;
        }
    }
    rejected
}

/// One keypoint's UKF update; false when the measurement failed the gate
/// (or could not be predicted) and was not used.
pub fn update_keypoint(
    kp: &mut Keypoint,
    camera: &Camera,
    z: Vector2<f64>,
    r: &Matrix2<f64>,
    weights: &Weights,
    gate: f64,
) -> bool {
    let Some(inn) = unscented_innovation_marginal(&kp.state, &KEYPOINT_POSITION, weights, r, |x| {
        camera.project(x)
    }) else {
        return false;
    };
    if inn.mahalanobis2(&z) > gate {
        return false;
    }
    ukf_update(&mut kp.state, &inn, &z);
    kp.observed = true;
    true
}

/// Pseudo-measurement "the person touches the floor": the ellipsoid's
/// bottom `z - a_z` is observed as 0 with std `std` (metres). Without it
/// nothing ties the centre height to the half-height, and a person who falls
/// or crouches drifts below the floor instead of shrinking. A jump is a
/// short excursion well inside a few `std`.
pub fn update_floor_contact(track: &mut Track, std: f64, weights: &Weights) {
    let r = nalgebra::Matrix1::new(std * std);
    let bottom = |x: &KinVector| Some(nalgebra::Vector1::new(x[CENTRE + 2] - x[SHAPE + 2].exp()));
    if let Some(inn) = unscented_innovation(&track.kin, weights, &r, bottom) {
        ukf_update(&mut track.kin, &inn, &nalgebra::Vector1::zeros());
    }
}
