//! Pinhole camera model: projection of 3D points and back-projection of pixels
//! onto the floor (`z = 0`).
//!
//! Every calibration format is converted to one 3x4 projection matrix `P`
//! normalised so that the third row gives a positive depth in front of the
//! camera. Back-projection to the floor uses the floor homography
//! `H = [p1 p2 p4]` (columns of `P`), inverted once at construction.

use nalgebra::{Matrix3, Matrix3x4, Vector2, Vector3};

/// Smallest depth (in the units of `P`'s third row) accepted as "in front".
const MIN_DEPTH: f64 = 1e-6;

/// A calibrated camera.
#[derive(Debug, Clone)]
pub struct Camera {
    /// Name as in the calibration file (detections refer to it).
    pub name: String,
    /// Image width in pixels.
    pub width: f64,
    /// Image height in pixels.
    pub height: f64,
    /// World (metres) -> homogeneous pixel projection, positive depth in front.
    pub p: Matrix3x4<f64>,
    /// Inverse of the floor homography: pixel -> homogeneous floor point.
    floor_inv: Matrix3<f64>,
    /// Optical centre in world coordinates.
    pub centre: Vector3<f64>,
}

impl Camera {
    /// Builds a camera from a projection matrix. Fails (with a reason) when
    /// `P` is not finite, its left 3x3 block is singular, or the floor is seen
    /// edge-on (no back-projection possible).
    pub fn from_projection(
        name: &str,
        width: f64,
        height: f64,
        p: Matrix3x4<f64>,
    ) -> Result<Camera, String> {
        if !p.iter().all(|v| v.is_finite()) {
            return Err("projection matrix has a non-finite entry".into());
        }
        if !(width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0) {
            return Err(format!("image size {width}x{height} is not positive"));
        }
        let m = p.fixed_view::<3, 3>(0, 0).into_owned();
        let det = m.determinant();
        let scale = m.norm();
        if scale == 0.0 || det.abs() < 1e-12 * scale.powi(3) {
            return Err("projection matrix is singular (its left 3x3 block has no inverse)".into());
        }
        // Scale so that the depth row is a unit vector and det(M) > 0: then the
        // third homogeneous coordinate is the metric depth along the axis.
        let depth_norm = p.fixed_view::<1, 3>(2, 0).norm();
        let p = p * (det.signum() / depth_norm);
        let m = p.fixed_view::<3, 3>(0, 0).into_owned();
        let m_inv = m
            .try_inverse()
            .ok_or("projection matrix is singular (its left 3x3 block has no inverse)")?;
        let centre = -(m_inv * p.column(3));
        let floor = Matrix3::from_columns(&[p.column(0), p.column(1), p.column(3)]);
        let floor_inv = floor
            .try_inverse()
            .ok_or("the floor plane z = 0 passes through the camera centre")?;
        Ok(Camera {
            name: name.to_string(),
            width,
            height,
            p,
            floor_inv,
            centre,
        })
    }

    /// Builds a camera from intrinsics `K` and the world -> camera rotation
    /// `R` and translation `t` (`x_cam = R X + t`).
    pub fn from_krt(
        name: &str,
        width: f64,
        height: f64,
        k: &Matrix3<f64>,
        r: &Matrix3<f64>,
        t: &Vector3<f64>,
    ) -> Result<Camera, String> {
        if !(k.iter().chain(r.iter()).chain(t.iter())).all(|v| v.is_finite()) {
            return Err("K, R or t has a non-finite entry".into());
        }
        let rtr = r.transpose() * r;
        if (rtr - Matrix3::identity()).abs().max() > 1e-3 {
            return Err(
                "R is not a rotation matrix (R^T R differs from I by more than 1e-3)".into(),
            );
        }
        let mut rt = Matrix3x4::zeros();
        rt.fixed_view_mut::<3, 3>(0, 0).copy_from(r);
        rt.set_column(3, t);
        Camera::from_projection(name, width, height, k * rt)
    }

    /// Homogeneous projection `P [x; 1]`.
    #[inline]
    pub fn project_h(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.p.fixed_view::<3, 3>(0, 0) * x + self.p.column(3)
    }

    /// Pixel of a 3D point, or `None` when it is behind (or at) the camera.
    #[inline]
    pub fn project(&self, x: &Vector3<f64>) -> Option<Vector2<f64>> {
        let h = self.project_h(x);
        (h.z > MIN_DEPTH).then(|| Vector2::new(h.x / h.z, h.y / h.z))
    }

    /// Depth of a point along the optical axis (negative behind the camera).
    #[inline]
    pub fn depth(&self, x: &Vector3<f64>) -> f64 {
        self.project_h(x).z
    }

    /// Floor point `(x, y)` seen at pixel `(u, v)`, or `None` when that ray
    /// does not meet the floor in front of the camera (pixel above the horizon).
    pub fn floor_point(&self, u: f64, v: f64) -> Option<Vector2<f64>> {
        let g = self.floor_inv * Vector3::new(u, v, 1.0);
        if g.z.abs() < 1e-12 {
            return None;
        }
        let xy = Vector2::new(g.x / g.z, g.y / g.z);
        // The homography also maps pixels above the horizon to floor points
        // behind the camera: reject those by checking the depth.
        (self.depth(&Vector3::new(xy.x, xy.y, 0.0)) > MIN_DEPTH).then_some(xy)
    }

    /// Unit viewing direction (optical axis) in world coordinates.
    pub fn axis(&self) -> Vector3<f64> {
        self.p.fixed_view::<1, 3>(2, 0).transpose().normalize()
    }
}

/// Linear least-squares triangulation of one point seen at `pixel` in each
/// camera (at least two). Returns `None` when the rays are (nearly) parallel
/// or the point lands behind a camera.
pub fn triangulate(views: &[(&Camera, Vector2<f64>)]) -> Option<Vector3<f64>> {
    if views.len() < 2 {
        return None;
    }
    // Each view gives two linear equations in X: (u p3 - p1) . [X; 1] = 0,
    // (v p3 - p2) . [X; 1] = 0. Solve their normal equations.
    let mut ata = Matrix3::zeros();
    let mut atb = Vector3::zeros();
    for (cam, px) in views {
        let p = &cam.p;
        for (coord, row) in [(px.x, 0), (px.y, 1)] {
            let a = (p.row(2) * coord - p.row(row)).transpose();
            let a3 = Vector3::new(a[0], a[1], a[2]);
            ata += a3 * a3.transpose();
            atb -= a3 * a[3];
        }
    }
    let x = ata.cholesky()?.solve(&atb);
    let in_front = views.iter().all(|(cam, _)| cam.depth(&x) > MIN_DEPTH);
    (x.iter().all(|v| v.is_finite()) && in_front).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A camera 3 m up at (0, -5), looking along +y and tilted down.
    pub(crate) fn test_camera() -> Camera {
        let k = Matrix3::new(1000.0, 0.0, 960.0, 0.0, 1000.0, 540.0, 0.0, 0.0, 1.0);
        // Camera axes in world: x_c = +x, y_c = down-ish, z_c = forward-down.
        let tilt: f64 = 0.3;
        let z_c = Vector3::new(0.0, tilt.cos(), -tilt.sin());
        let x_c = Vector3::new(1.0, 0.0, 0.0);
        let y_c = z_c.cross(&x_c);
        let r = Matrix3::from_rows(&[x_c.transpose(), y_c.transpose(), z_c.transpose()]);
        let c = Vector3::new(0.0, -5.0, 3.0);
        let t = -(r * c);
        Camera::from_krt("test", 1920.0, 1080.0, &k, &r, &t).unwrap()
    }

    #[test]
    fn centre_is_recovered_from_p() {
        let cam = test_camera();
        assert!((cam.centre - Vector3::new(0.0, -5.0, 3.0)).norm() < 1e-9);
    }

    #[test]
    fn projection_survives_scaling_of_p_by_negative_factor() {
        let cam = test_camera();
        let flipped = Camera::from_projection("f", 1920.0, 1080.0, cam.p * -3.7).unwrap();
        let x = Vector3::new(0.5, 2.0, 1.0);
        let a = cam.project(&x).unwrap();
        let b = flipped.project(&x).unwrap();
        assert!((a - b).norm() < 1e-9);
        assert!(flipped.depth(&x) > 0.0);
    }

    #[test]
    fn floor_point_inverts_projection() {
        let cam = test_camera();
        for &(x, y) in &[(0.0, 0.0), (1.5, 2.0), (-2.0, 6.0)] {
            let px = cam.project(&Vector3::new(x, y, 0.0)).unwrap();
            let g = cam.floor_point(px.x, px.y).unwrap();
            assert!((g - Vector2::new(x, y)).norm() < 1e-9, "{g:?} vs {x},{y}");
        }
    }

    #[test]
    fn triangulation_recovers_a_point_seen_by_two_cameras() {
        let a = test_camera();
        // A second camera 90 degrees around, looking along +x.
        let k = Matrix3::new(800.0, 0.0, 500.0, 0.0, 800.0, 400.0, 0.0, 0.0, 1.0);
        let r = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        let c = Vector3::new(-6.0, 1.0, 1.5);
        let b = Camera::from_krt("b", 1000.0, 800.0, &k, &r, &(-(r * c))).unwrap();
        let x = Vector3::new(0.3, 1.2, 1.1);
        let views = [(&a, a.project(&x).unwrap()), (&b, b.project(&x).unwrap())];
        assert!((triangulate(&views).unwrap() - x).norm() < 1e-9);
        assert!(triangulate(&views[..1]).is_none());
    }

    #[test]
    fn point_behind_camera_does_not_project() {
        let cam = test_camera();
        assert!(cam.project(&Vector3::new(0.0, -10.0, 3.0)).is_none());
    }

    #[test]
    fn pixel_above_horizon_has_no_floor_point() {
        let cam = test_camera();
        assert!(cam.floor_point(960.0, -2000.0).is_none());
    }

    #[test]
    fn singular_and_non_finite_matrices_are_rejected() {
        assert!(Camera::from_projection("s", 10.0, 10.0, Matrix3x4::zeros()).is_err());
        let mut p = test_camera().p;
        p[(0, 0)] = f64::NAN;
        assert!(Camera::from_projection("n", 10.0, 10.0, p).is_err());
    }
}
