//! The keypoint blocks of a track: where they start, and the weak prior
//! that keeps every keypoint with its person.
//!
//! A new track's keypoints start from the skeleton's standing template
//! placed at the track, then each keypoint seen by two or more of the birth
//! group's cameras is triangulated. Every frame, a pseudo-measurement says
//! "keypoint j lies near the body centre plus the template's height offset
//! for j", with a spread of a body's size: a keypoint measured every frame
//! hardly feels it (its own covariance is far tighter), while one that is
//! unobserved, or was dragged off by an outlier, is pulled back into the
//! body instead of drifting away. This is what keeps a keypoint from ever
//! leaving its person, without clamps or re-seeding rules.

use crate::model::camera::{triangulate, Camera};
use crate::model::frame::Detection;
use crate::model::skeleton::{Skeleton, TEMPLATE_HEIGHT};
use crate::tracker::state::{
    Gaussian, Keypoint, KinVector, KpMatrix, KpVector, Track, CENTRE, SHAPE,
};
use nalgebra::{Matrix3, Vector2, Vector3};

/// Parameters of keypoint initialisation and of the body prior.
#[derive(Debug, Clone, Copy)]
pub struct KeypointInit {
    /// Keypoints scoring below this are not used.
    pub min_score: f64,
    /// Position std of a template keypoint (m).
    pub template_std: f64,
    /// Position std of a triangulated keypoint (m).
    pub triangulated_std: f64,
    /// Velocity std of a new keypoint (m/s).
    pub vel_std: f64,
    /// Body prior spread: std in x/y and in z (m) around the template offset.
    pub body_std: [f64; 2],
}

/// Template offset of every joint from the body centre, for a body whose
/// centre height is `centre_z` (the half-height): only the vertical part,
/// since the heading is unknown.
fn vertical_offsets(skeleton: &Skeleton, half_height: f64) -> impl Iterator<Item = f64> + '_ {
    let scale = 2.0 * half_height / TEMPLATE_HEIGHT;
    skeleton
        .template
        .iter()
        .map(move |p| (p[2] - 0.5 * TEMPLATE_HEIGHT) * scale)
}

fn new_keypoint(position: Vector3<f64>, pos_std: f64, vel_std: f64, observed: bool) -> Keypoint {
    let mut mean = KpVector::zeros();
    mean.fixed_rows_mut::<3>(0).copy_from(&position);
    let mut cov = KpMatrix::zeros();
    for i in 0..3 {
        cov[(i, i)] = pos_std * pos_std;
        cov[(i + 3, i + 3)] = vel_std * vel_std;
    }
    Keypoint {
        state: Gaussian { mean, cov },
        observed,
        measured: false,
        seen: Vec::new(),
    }
}

/// Keypoints of a new track with kinematics `kin`, from the template and,
/// where two or more of `views` (camera, detection) found a joint, by
/// triangulation — kept only if it lands inside the body's reach.
pub fn initial_keypoints(
    skeleton: &Skeleton,
    kin: &KinVector,
    views: &[(&Camera, &Detection)],
    p: &KeypointInit,
) -> Vec<Keypoint> {
    let centre = Vector3::new(kin[CENTRE], kin[CENTRE + 1], kin[CENTRE + 2]);
    let half_z = kin[SHAPE + 2].exp();
    vertical_offsets(skeleton, half_z)
        .enumerate()
        .map(|(j, dz)| {
            let template = centre + Vector3::new(0.0, 0.0, dz);
            let seen: Vec<(&Camera, Vector2<f64>)> = views
                .iter()
                .filter_map(|(cam, det)| {
                    let [u, v, s] = *det.keypoints.get(j)?;
                    (s >= p.min_score && s > 0.0).then(|| (*cam, Vector2::new(u, v)))
                })
                .collect();
            match triangulate(&seen) {
                Some(x) if within_reach(&x, &centre, half_z) => {
                    let std = p.triangulated_std.max(reprojection_spread(&seen, &x));
                    new_keypoint(x, std, p.vel_std, true)
                }
                _ => new_keypoint(template, p.template_std, p.vel_std, false),
            }
        })
        .collect()
}

/// How far apart, in metres at the point, the views of a triangulation
/// disagree: the root mean square over the views of the reprojection error
/// of `x`, each converted to metres at `x`'s distance from that camera.
/// Views of one joint agree to a few pixels (millimetres to a centimetre);
/// views that mix two joints or two people disagree by decimetres, and
/// then the triangulated point must not start as certain as a good one,
/// or it resists the measurements that would correct it.
fn reprojection_spread(views: &[(&Camera, Vector2<f64>)], x: &Vector3<f64>) -> f64 {
    const STEP: f64 = 0.01;
    let mut sum = 0.0;
    for (cam, z) in views {
        let Some(u) = cam.project(x) else {
            return f64::INFINITY;
        };
        // Pixels per metre at x: a small step across the optical axis.
        let axis = cam.axis();
        let across = axis.cross(&Vector3::z());
        let across = if across.norm() > 1e-6 {
            across.normalize()
        } else {
            Vector3::x()
        };
        let Some(v) = cam.project(&(x + across * STEP)) else {
            return f64::INFINITY;
        };
        let pixels_per_metre = (v - u).norm() / STEP;
        if pixels_per_metre.is_nan() || pixels_per_metre <= 0.0 {
            return f64::INFINITY;
        }
        sum += ((u - z).norm() / pixels_per_metre).powi(2);
    }
    (sum / views.len() as f64).sqrt()
}

/// Whether a point is plausibly part of a body centred at `centre`.
fn within_reach(x: &Vector3<f64>, centre: &Vector3<f64>, half_z: f64) -> bool {
    let d = x - centre;
    d.x.hypot(d.y) < 1.2 && d.z.abs() < 1.5 * half_z + 0.3
}

/// The joints of `track` as output: a joint no camera measured in frame
/// `since` or later is `None` (its position is only the motion model's and
/// the body prior's guess); the others carry whether at least `min_cameras`
/// distinct cameras measured them since then (triangulated).
pub fn output_joints(
    track: &Track,
    since: i64,
    min_cameras: usize,
) -> Vec<Option<([f64; 3], bool)>> {
    track
        .keypoints
        .iter()
        .map(|k| {
            let cameras = k.cameras_since(since);
            (cameras > 0).then(|| {
                let p = k.position();
                ([p.x, p.y, p.z], cameras >= min_cameras)
            })
        })
        .collect()
}

/// The emission rule for a track with keypoints: at least `min_joints` of
/// its output joints triangulated. A track without keypoints (boxes only)
/// always passes.
pub fn enough_joints(joints: &[Option<([f64; 3], bool)>], min_joints: usize) -> bool {
    let triangulated = joints.iter().flatten().filter(|(_, t)| *t).count();
    joints.is_empty() || triangulated >= min_joints
}

/// Applies the body prior to every keypoint of `track` (see the module doc):
/// a linear Kalman update of each keypoint's position towards the body
/// centre plus its template height offset.
pub fn apply_body_prior(track: &mut Track, skeleton: &Skeleton, p: &KeypointInit) {
    let centre = track.kin.centre();
    let half_z = track.kin.half_axes().z;
    let centre_cov: Matrix3<f64> = track
        .kin
        .cov
        .fixed_view::<3, 3>(CENTRE, CENTRE)
        .into_owned();
    let spread = Matrix3::from_diagonal(&Vector3::new(
        p.body_std[0].powi(2),
        p.body_std[0].powi(2),
        p.body_std[1].powi(2),
    ));
    let r = centre_cov + spread;
    for (kp, dz) in track
        .keypoints
        .iter_mut()
        .zip(vertical_offsets(skeleton, half_z))
    {
        let z = centre + Vector3::new(0.0, 0.0, dz);
        position_update(&mut kp.state, &z, &r);
    }
}

/// Kalman update of a keypoint block with a direct measurement `z` of its
/// position, noise `r`.
fn position_update(g: &mut Gaussian<6>, z: &Vector3<f64>, r: &Matrix3<f64>) {
    let pxx = g.cov.fixed_view::<3, 3>(0, 0).into_owned();
    let Some(s_inv) = (pxx + r).try_inverse() else {
        return;
    };
    let pxz = g.cov.fixed_view::<6, 3>(0, 0).into_owned();
    let k = pxz * s_inv;
    let innovation = z - g.mean.fixed_rows::<3>(0);
    g.mean += k * innovation;
    let cov = g.cov - k * pxz.transpose();
    g.cov = (cov + cov.transpose()) * 0.5;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::birth::BirthPrior;

    fn params() -> KeypointInit {
        KeypointInit {
            min_score: 0.3,
            template_std: 0.3,
            triangulated_std: 0.05,
            vel_std: 0.5,
            body_std: [0.4, 0.4],
        }
    }

    fn track(skeleton: &Skeleton) -> Track {
        let prior = BirthPrior {
            half: [0.3, 0.3, 0.875],
            pos_std: [0.1; 3],
            vel_std: 0.1,
            shape_std: 0.1,
        };
        let kin = prior.kinematics(Vector2::new(1.0, 2.0));
        let keypoints = initial_keypoints(skeleton, &kin.mean, &[], &params());
        Track {
            id: 1,
            kin,
            keypoints,
            born: 0,
            misses: 0,
            hits: 1,
            appearance: Default::default(),
        }
    }

    #[test]
    fn template_keypoints_stand_at_the_track() {
        let sk = Skeleton::body25();
        let t = track(&sk);
        assert_eq!(t.keypoints.len(), 25);
        assert!(t.keypoints.iter().all(|k| !k.observed));
        // Nose near the top, ankles near the floor, all above (1, 2).
        let nose = t.keypoints[0].position();
        let ankle = t.keypoints[11].position();
        assert!(nose.z > 1.5 && ankle.z < 0.2, "{nose:?} {ankle:?}");
        assert!((nose.x - 1.0).abs() < 1e-12 && (nose.y - 2.0).abs() < 1e-12);
    }

    #[test]
    fn body_prior_pulls_a_drifted_keypoint_back() {
        let sk = Skeleton::body25();
        let mut t = track(&sk);
        t.keypoints[4].state.mean[0] += 50.0;
        t.keypoints[4].state.cov *= 1e4;
        for _ in 0..5 {
            apply_body_prior(&mut t, &sk, &params());
        }
        let d = t.keypoints[4].position() - t.kin.centre();
        assert!(d.x.hypot(d.y) < 1.0, "{d:?}");
    }

    #[test]
    fn body_prior_barely_moves_a_well_measured_keypoint() {
        let sk = Skeleton::body25();
        let mut t = track(&sk);
        t.keypoints[4].state.mean[0] += 0.3;
        t.keypoints[4].state.cov = KpMatrix::identity() * 1e-4;
        let before = t.keypoints[4].position();
        apply_body_prior(&mut t, &sk, &params());
        assert!((t.keypoints[4].position() - before).norm() < 0.001);
    }

    #[test]
    fn only_recently_measured_joints_are_output_and_two_views_triangulate() {
        let sk = Skeleton::body25();
        let mut t = track(&sk);
        // Joint 0: cameras 0 and 2 in frames 9 and 10; joint 1: camera 1
        // only; joint 2: two cameras, but in frame 5; the rest never.
        t.keypoints[0].seen_by(0, 9);
        t.keypoints[0].seen_by(2, 10);
        t.keypoints[1].seen_by(1, 10);
        t.keypoints[2].seen_by(0, 5);
        t.keypoints[2].seen_by(1, 5);
        let joints = output_joints(&t, 8, 2);
        assert!(matches!(joints[0], Some((_, true))));
        assert!(matches!(joints[1], Some((_, false))));
        assert_eq!(joints[2], None);
        assert!(joints[3..].iter().all(Option::is_none));
        assert!(enough_joints(&joints, 1));
        assert!(!enough_joints(&joints, 2));
        // Boxes only: nothing to check.
        assert!(enough_joints(&[], 9));
    }

    #[test]
    fn a_triangulation_whose_views_disagree_starts_uncertain() {
        use crate::model::camera::Camera;
        let k = Matrix3::new(1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0);
        let cam = |c: Vector3<f64>| {
            let z = (Vector3::new(0.0, 0.0, 1.0) - c).normalize();
            let x = z.cross(&Vector3::z()).normalize();
            let y = z.cross(&x);
            let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
            Camera::from_krt("c", 1280.0, 720.0, &k, &r, &(-(r * c))).unwrap()
        };
        let (a, b) = (
            cam(Vector3::new(-4.0, 0.0, 2.0)),
            cam(Vector3::new(0.0, -4.0, 2.0)),
        );
        let x = Vector3::new(0.1, 0.1, 1.0);
        let good = [(&a, a.project(&x).unwrap()), (&b, b.project(&x).unwrap())];
        let bad = [
            (&a, a.project(&x).unwrap()),
            (&b, b.project(&(x + Vector3::new(0.4, 0.0, 0.0))).unwrap()),
        ];
        let spread =
            |v: &[(&Camera, Vector2<f64>)]| reprojection_spread(v, &triangulate(v).unwrap());
        assert!(spread(&good) < 1e-6, "{}", spread(&good));
        // One view 0.4 m off: the rays miss each other by centimetres.
        assert!(spread(&bad) > 0.02, "{}", spread(&bad));
    }
}
