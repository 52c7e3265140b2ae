//! What every calibration reader produces and the conversions they share:
//! a camera in the file's own units and axes ([`RawCamera`]), the map of
//! the file's world to ours ([`WorldTransform`], [`parse_axes`]), and the
//! small matrix constructors with errors that name the field.

use nalgebra::{Matrix3, Matrix3x4, Rotation3, Vector3};

use crate::model::camera::Distortion;

/// Maps the file's world to ours: `X_ours = scale * axes * X_file`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldTransform {
    /// Metres per file unit (0.01 for centimetres, 0.001 for millimetres).
    pub scale: f64,
    /// A rotation that is a signed permutation of the axes.
    pub axes: Matrix3<f64>,
}

impl Default for WorldTransform {
    /// The identity: metres, same axes.
    fn default() -> Self {
        WorldTransform {
            scale: 1.0,
            axes: Matrix3::identity(),
        }
    }
}

impl WorldTransform {
    /// World -> camera `R`, `t` of the file to ours.
    pub fn apply_rt(&self, r: &Matrix3<f64>, t: &Vector3<f64>) -> (Matrix3<f64>, Vector3<f64>) {
        (r * self.axes.transpose(), t * self.scale)
    }

    /// A projection matrix of the file to ours (`P [A^T X / s; 1]`, times `s`).
    pub fn apply_p(&self, p: &Matrix3x4<f64>) -> Matrix3x4<f64> {
        let mut out = Matrix3x4::zeros();
        let m = p.fixed_view::<3, 3>(0, 0) * self.axes.transpose();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
        out.set_column(3, &(p.column(3) * self.scale));
        out
    }
}

/// Parses `"x,z,-y"`: our x, y and z axes in terms of the file's signed axes.
/// Fails unless it is a right-handed signed permutation (a mirror would turn
/// people inside out without any other symptom).
pub fn parse_axes(text: &str) -> std::result::Result<Matrix3<f64>, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let bad = || {
        format!(
            "`{text}` is not three signed axes such as \"x,z,-y\" (our x, y, z in the file's axes)"
        )
    };
    if parts.len() != 3 {
        return Err(bad());
    }
    let mut a = Matrix3::zeros();
    for (row, part) in parts.iter().enumerate() {
        let (sign, axis) = match part.strip_prefix('-') {
            Some(rest) => (-1.0, rest),
            None => (1.0, part.strip_prefix('+').unwrap_or(part)),
        };
        let col = match axis {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return Err(bad()),
        };
        a[(row, col)] = sign;
    }
    if (a.transpose() * a - Matrix3::identity()).abs().max() > 0.0 {
        return Err(format!("`{text}` uses an axis twice"));
    }
    if a.determinant() < 0.0 {
        return Err(format!(
            "`{text}` is a mirror image (left-handed): flip the sign of one axis"
        ));
    }
    Ok(a)
}

/// One camera as a reader found it, in the file's units and axes.
#[derive(Debug, Clone)]
pub(crate) struct RawCamera {
    /// Name (detections refer to it).
    pub name: String,
    /// `[width, height]` when the file gives it.
    pub size: Option<[f64; 2]>,
    /// Intrinsics.
    pub k: Matrix3<f64>,
    /// World -> camera rotation.
    pub r: Matrix3<f64>,
    /// World -> camera translation, file units.
    pub t: Vector3<f64>,
    /// Lens distortion, if any.
    pub dist: Option<Distortion>,
}

/// A 3x3 matrix from 9 row-major numbers, naming `field` otherwise.
pub(crate) fn mat3(values: &[f64], field: &str) -> std::result::Result<Matrix3<f64>, String> {
    if values.len() != 9 {
        return Err(format!(
            "`{field}` has {} entries, expected 9 (3x3)",
            values.len()
        ));
    }
    Ok(Matrix3::from_row_slice(values))
}

/// A 3-vector, naming `field` otherwise.
pub(crate) fn vec3(values: &[f64], field: &str) -> std::result::Result<Vector3<f64>, String> {
    match values {
        &[a, b, c] => Ok(Vector3::new(a, b, c)),
        _ => Err(format!(
            "`{field}` has {} entries, expected 3",
            values.len()
        )),
    }
}

/// The rotation matrix of a Rodrigues (axis * angle) vector, as
/// `cv::Rodrigues` computes it.
pub fn rodrigues(v: &Vector3<f64>) -> Matrix3<f64> {
    Rotation3::new(*v).into_inner()
}
