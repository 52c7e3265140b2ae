//! Measurement update of a track from one camera's detection: the box first
//! (centre, velocity, shape), then each keypoint that was found.

use crate::model::camera::Camera;
use crate::model::frame::Detection;
use crate::tracker::associate::BoxInnovation;
use crate::tracker::measurement::{BoxVector, KEYPOINT_POSITION};
use crate::tracker::state::{Gaussian, Keypoint, KinMatrix, Track, CENTRE, KIN_DIM, SHAPE};
use crate::tracker::ukf::{ukf_update, unscented_innovation_marginal, Weights};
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

/// Carries an update made at a later time back to the kinematic state
/// `kin`: `prior` is `kin` predicted `x -> F x + w` to that time (`f` its
/// `F`) and `posterior` the update there. With `J = P F^T prior.P^-1`, the
/// state becomes `m + J (posterior.m - prior.m)`, `P + J (posterior.P -
/// prior.P) J^T`: the Rauch-Tung-Striebel relation, exact for a linear
/// motion model. It lets a camera whose image was taken later than the
/// state's time update the state at its own time. Returns false (and
/// leaves `kin`) when `prior`'s covariance is not positive definite.
pub fn update_through(
    kin: &mut Gaussian<KIN_DIM>,
    f: &KinMatrix,
    prior: &Gaussian<KIN_DIM>,
    posterior: &Gaussian<KIN_DIM>,
) -> bool {
    let Some(chol) = prior.cov.cholesky() else {
        return false;
    };
    // J^T = prior.P^-1 F P, as P is symmetric.
    let j = chol.solve(&(f * kin.cov)).transpose();
    kin.mean += j * (posterior.mean - prior.mean);
    let p = kin.cov + j * (posterior.cov - prior.cov) * j.transpose();
    kin.cov = 0.5 * (p + p.transpose());
    true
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
    kp.measured = true;
    true
}

/// Pseudo-measurement "the person touches the floor": the ellipsoid's
/// bottom `z - a_z` is observed as 0 with std `std` (metres). Without it
/// nothing ties the centre height to the half-height, and a person who falls
/// or crouches drifts below the floor instead of shrinking. A jump is a
/// short excursion well inside a few `std`.
///
/// The bottom depends on two coordinates only, so the transform runs on
/// their marginal (5 sigma points, not 19).
pub fn update_floor_contact(track: &mut Track, std: f64, weights: &Weights) {
    let r = nalgebra::Matrix1::new(std * std);
    let bottom = |x: &Vector2<f64>| Some(nalgebra::Vector1::new(x[0] - x[1].exp()));
    if let Some(inn) = unscented_innovation_marginal(&track.kin, &BOTTOM_STATE, weights, &r, bottom)
    {
        ukf_update(&mut track.kin, &inn, &nalgebra::Vector1::zeros());
    }
}

/// The state coordinates the ellipsoid's bottom depends on: centre height
/// and log half-height.
const BOTTOM_STATE: [usize; 2] = [CENTRE + 2, SHAPE + 2];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::state::{Gaussian, KpMatrix, KpVector};
    use crate::tracker::ukf::UtParams;
    use nalgebra::{Matrix3, Vector3};

    fn camera(centre: Vector3<f64>, look_at: Vector3<f64>) -> Camera {
        let k = Matrix3::new(1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0);
        let z = (look_at - centre).normalize();
        let x = z.cross(&Vector3::z()).normalize();
        let y = z.cross(&x);
        let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
        Camera::from_krt("c", 1280.0, 720.0, &k, &r, &(-(r * centre))).unwrap()
    }

    #[test]
    fn keypoint_seen_by_two_cameras_converges_to_its_true_position() {
        let truth = Vector3::new(0.4, -0.3, 1.2);
        let cams = [
            camera(Vector3::new(-4.0, 0.0, 2.5), Vector3::new(0.0, 0.0, 1.0)),
            camera(Vector3::new(0.0, -4.0, 2.5), Vector3::new(0.0, 0.0, 1.0)),
        ];
        // Start 0.5 m off with a vague prior, as a template keypoint would.
        let mut mean = KpVector::zeros();
        mean.fixed_rows_mut::<3>(0)
            .copy_from(&(truth + Vector3::new(0.3, 0.3, -0.3)));
        let mut kp = Keypoint {
            state: Gaussian {
                mean,
                cov: KpMatrix::identity() * 0.25,
            },
            observed: false,
            measured: false,
            seen: Vec::new(),
        };
        let w = Weights::new(6, &UtParams::default());
        let r = Matrix2::identity() * 4.0;
        // Without process noise the first, most nonlinear step's error is
        // only averaged out, as 1/n: it must keep shrinking, to below 1 mm.
        let mut last = f64::INFINITY;
        for _ in 0..100 {
            for cam in &cams {
                let z = cam.project(&truth).unwrap();
                assert!(update_keypoint(&mut kp, cam, z, &r, &w, 1e9));
            }
            let err = (kp.position() - truth).norm();
            assert!(err < last, "error grew to {err}");
            last = err;
        }
        assert!(kp.observed);
        assert!((kp.position() - truth).norm() < 1e-3, "{:?}", kp.position());
    }

    #[test]
    fn floor_contact_puts_the_ellipsoid_on_the_floor() {
        use crate::tracker::birth::BirthPrior;
        let prior = BirthPrior {
            half: [0.3, 0.3, 0.85],
            pos_std: [0.1, 0.1, 0.3],
            vel_std: 0.1,
            shape_std: 0.1,
        };
        let mut track = Track {
            id: 1,
            kin: prior.kinematics(Vector2::new(0.0, 0.0)),
            keypoints: vec![],
            born: 0,
            misses: 0,
            hits: 1,
            appearance: Default::default(),
        };
        // A centre 0.4 m too low: the bottom is 0.4 m under the floor.
        track.kin.mean[CENTRE + 2] -= 0.4;
        let w = Weights::new(9, &UtParams::default());
        for _ in 0..20 {
            update_floor_contact(&mut track, 0.02, &w);
        }
        let bottom = track.kin.centre().z - track.kin.half_axes().z;
        assert!(bottom.abs() < 0.01, "bottom at {bottom}");
    }

    #[test]
    fn keypoint_measurement_far_outside_the_gate_is_skipped() {
        let cam = camera(Vector3::new(-4.0, 0.0, 2.5), Vector3::new(0.0, 0.0, 1.0));
        let mut kp = Keypoint {
            state: Gaussian {
                mean: KpVector::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
                cov: KpMatrix::identity() * 0.01,
            },
            observed: false,
            measured: false,
            seen: Vec::new(),
        };
        let before = kp.state.clone();
        let w = Weights::new(6, &UtParams::default());
        let z = cam.project(&Vector3::new(0.0, 0.0, 1.0)).unwrap() + Vector2::new(400.0, 0.0);
        assert!(!update_keypoint(
            &mut kp,
            &cam,
            z,
            &(Matrix2::identity() * 64.0),
            &w,
            13.8
        ));
        assert_eq!(kp.state, before);
        assert!(!kp.observed);
    }

    /// A linear update made at a later time and carried back equals the
    /// update of the joint Gaussian of both times, done directly.
    #[test]
    fn an_update_carried_back_equals_the_joint_update() {
        use crate::tracker::state::KinVector;
        let mut cov = KinMatrix::identity() * 0.2;
        for i in 0..KIN_DIM {
            for j in 0..KIN_DIM {
                if i != j {
                    cov[(i, j)] = 0.01 * ((i + 2 * j) % 5) as f64 - 0.02;
                }
            }
        }
        let cov = 0.5 * (cov + cov.transpose());
        let kin = Gaussian {
            mean: KinVector::from_fn(|i, _| 0.1 * i as f64),
            cov,
        };
        let mut f = KinMatrix::identity();
        for a in 0..3 {
            f[(CENTRE + a, CENTRE + 3 + a)] = 0.05;
        }
        let q = KinMatrix::identity() * 0.01;
        let prior = Gaussian {
            mean: f * kin.mean,
            cov: f * kin.cov * f.transpose() + q,
        };
        // Observe x_later[0] = 1.3 with variance 0.04 (a linear update).
        let h = nalgebra::SMatrix::<f64, 1, KIN_DIM>::from_fn(|_, j| f64::from(j == 0));
        let (z, r) = (1.3, 0.04);
        let s = (h * prior.cov * h.transpose())[0] + r;
        let k = prior.cov * h.transpose() / s;
        let posterior = Gaussian {
            mean: prior.mean + k * (z - (h * prior.mean)[0]),
            cov: prior.cov - k * h * prior.cov,
        };
        let mut carried = kin.clone();
        assert!(update_through(&mut carried, &f, &prior, &posterior));
        // Directly: observe (H F) x with noise H Q H^T + r.
        let hf = h * f;
        let s2 = (hf * kin.cov * hf.transpose())[0] + (h * q * h.transpose())[0] + r;
        let k2 = kin.cov * hf.transpose() / s2;
        let mean = kin.mean + k2 * (z - (hf * kin.mean)[0]);
        let cov = kin.cov - k2 * hf * kin.cov;
        assert!(
            (carried.mean - mean).norm() < 1e-12,
            "{} vs {}",
            carried.mean,
            mean
        );
        assert!((carried.cov - cov).norm() < 1e-12);
    }
}
