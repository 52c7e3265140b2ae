//! Measurement models: what a camera sees of a track.
//!
//! A box is `[left, top, ln width, ln height]`, taken from the six extreme
//! points of the track's ellipsoid (`centre +- a_i e_i`) projected into the
//! image: their pixel min/max. Logs make the size noise multiplicative, as a
//! detector's is. A keypoint is its pixel `(u, v)`.

use crate::camera::Camera;
use crate::frame::Detection;
use crate::state::{KinVector, KpVector, CENTRE, SHAPE};
use nalgebra::{Vector2, Vector3, Vector4, Vector6};

/// Box measurement vector `[left, top, ln w, ln h]`.
pub type BoxVector = Vector4<f64>;

/// The state coordinates a box depends on: centre and log half-axes (the
/// velocity does not show in one image).
pub const BOX_STATE: [usize; 6] = [CENTRE, CENTRE + 1, CENTRE + 2, SHAPE, SHAPE + 1, SHAPE + 2];

/// The box a camera would see of an ellipsoid state; `None` when any extreme
/// point is behind the camera.
#[inline]
pub fn project_box(camera: &Camera, x: &KinVector) -> Option<BoxVector> {
    project_box_of(camera, &Vector6::from_fn(|i, _| x[BOX_STATE[i]]))
}

/// [`project_box`] of the coordinates [`BOX_STATE`] alone:
/// `[x, y, z, ln a_x, ln a_y, ln a_z]`.
#[inline]
pub fn project_box_of(camera: &Camera, x: &Vector6<f64>) -> Option<BoxVector> {
    let c = Vector3::new(x[0], x[1], x[2]);
    // The projection is affine in the point before the division, so project
    // the centre and the three axis offsets once and combine.
    let hc = camera.project_h(&c);
    let m = camera.p.fixed_view::<3, 3>(0, 0);
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for axis in 0..3 {
        let a = x[3 + axis].exp();
        let off = m.column(axis) * a;
        for h in [hc + off, hc - off] {
            if h.z <= 1e-6 {
                return None;
            }
            let (u, v) = (h.x / h.z, h.y / h.z);
            umin = umin.min(u);
            umax = umax.max(u);
            vmin = vmin.min(v);
            vmax = vmax.max(v);
        }
    }
    let (w, h) = (umax - umin, vmax - vmin);
    (w > 0.0 && h > 0.0).then(|| Vector4::new(umin, vmin, w.ln(), h.ln()))
}

/// The measurement vector of a detection's box.
#[inline]
pub fn box_measurement(d: &Detection) -> BoxVector {
    Vector4::new(d.bbox[0], d.bbox[1], d.bbox[2].ln(), d.bbox[3].ln())
}

/// The keypoint state coordinates a pixel depends on: the position.
pub const KEYPOINT_POSITION: [usize; 3] = [0, 1, 2];

/// Pixel of a keypoint state; `None` behind the camera.
#[inline]
pub fn project_keypoint(camera: &Camera, x: &KpVector) -> Option<Vector2<f64>> {
    camera.project(&Vector3::new(x[0], x[1], x[2]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3x4;

    /// A camera looking straight down the +y axis from (0, -10, 1), image
    /// axes u = x, v = -z.
    fn camera() -> Camera {
        let p = Matrix3x4::new(
            1000.0, 500.0, 0.0, 5000.0, //
            0.0, 500.0, -1000.0, 6000.0, //
            0.0, 1.0, 0.0, 10.0,
        );
        Camera::from_projection("c", 1000.0, 1000.0, p).unwrap()
    }

    #[test]
    fn box_of_ellipsoid_facing_camera() {
        let cam = camera();
        let mut x = KinVector::zeros();
        x[CENTRE + 2] = 1.0;
        x[SHAPE] = 0.3f64.ln();
        x[SHAPE + 1] = 0.3f64.ln();
        x[SHAPE + 2] = 0.9f64.ln();
        let b = project_box(&cam, &x).unwrap();
        // Depth 10, focal 1000: 0.3 m is 30 px.
        let near = 0.3 * 1000.0 / 10.0;
        assert!((b[0] - (500.0 - near)).abs() < 1e-9);
        assert!((b[2].exp() - 2.0 * near).abs() < 1e-9);
        let top = 500.0 + (1.0 - 1.9) * 1000.0 / 10.0;
        assert!((b[1] - top).abs() < 1e-9);
        assert!((b[3].exp() - 180.0).abs() < 1e-9);
    }

    #[test]
    fn box_behind_camera_is_none() {
        let cam = camera();
        let mut x = KinVector::zeros();
        x[CENTRE + 1] = -20.0;
        assert!(project_box(&cam, &x).is_none());
    }
}
