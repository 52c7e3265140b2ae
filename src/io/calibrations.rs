//! Calibration files of other tools, detected from the file or named in the
//! config, all converted to the one internal [`Camera`] (world -> camera
//! `R`, `t` in metres, `K`, lens distortion).
//!
//! | format      | file                                   | file units, axes          |
//! |-------------|----------------------------------------|---------------------------|
//! | `json`      | ours (`P`, or `K`/`R`/`t`)             | metres, z up              |
//! | `opencv`    | EasyMocap `intri.yml` + `extri.yml`    | as calibrated (metres)    |
//! | `anipose`   | anipose / Pose2Sim `calibration.toml`  | as calibrated             |
//! | `panoptic`  | CMU Panoptic `calibration_<seq>.json`  | centimetres, y down       |
//! | `voxelpose` | VoxelPose Shelf/Campus `calibration_*.json` | millimetres, z up    |
//!
//! The file's world is mapped to ours by a [`WorldTransform`]: `X_ours =
//! scale * A X_file`, `A` a signed axis permutation. Each format has a
//! default (Panoptic: `scale = 0.01`, `axes = "x,z,-y"`, which puts its
//! floor, the plane `y = 0`, at our `z = 0` with z up; VoxelPose: `scale =
//! 0.001`; the others 1 and the identity), which the config can override.
//! Pixels do not depend on the camera frame's unit, so a camera given by
//! `x_cam = R X_file + t` becomes `x_cam = (R A^T) X_ours + scale t`.
//!
//! Detection (when `[cameras] format` is not given): a folder or a `.yml` /
//! `.yaml` file is OpenCV FileStorage (EasyMocap); `.toml` is anipose; a
//! `.json` with a `cameras` list whose entries have `resolution` or
//! `distCoef` is Panoptic, one whose top level maps names to objects with
//! `fx` is VoxelPose, anything else is ours.
//!
//! Formats that do not store the image size (VoxelPose, older EasyMocap
//! files without `H_<n>`/`W_<n>`) take `[cameras] image_size`, or else
//! `2 cx x 2 cy` (principal point at the image centre), which only the
//! visibility checks and the sanity report use.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Matrix3x4, Rotation3, Vector3};
use serde::Deserialize;

use super::{json_error, read_text};
use crate::camera::{Camera, Distortion};
use crate::error::{Error, Result};

/// The calibration formats [`load_calibration`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CalibrationFormat {
    /// Ours: `{"cameras": [{"name", "width", "height", "P" | "K","R","t"}]}`.
    Json,
    /// OpenCV FileStorage YAML as EasyMocap writes it (`intri.yml`, `extri.yml`).
    OpenCv,
    /// anipose / Pose2Sim `calibration.toml`.
    Anipose,
    /// CMU Panoptic `calibration_<seq>.json`.
    Panoptic,
    /// VoxelPose Shelf / Campus `calibration_*.json`.
    VoxelPose,
}

impl CalibrationFormat {
    /// The name used in config files.
    pub fn name(self) -> &'static str {
        match self {
            CalibrationFormat::Json => "json",
            CalibrationFormat::OpenCv => "opencv",
            CalibrationFormat::Anipose => "anipose",
            CalibrationFormat::Panoptic => "panoptic",
            CalibrationFormat::VoxelPose => "voxelpose",
        }
    }

    /// The format's world units and axes, when the config does not say.
    pub fn default_transform(self) -> WorldTransform {
        match self {
            CalibrationFormat::Panoptic => WorldTransform {
                scale: 0.01,
                axes: parse_axes("x,z,-y").expect("valid axes"),
            },
            CalibrationFormat::VoxelPose => WorldTransform {
                scale: 0.001,
                axes: Matrix3::identity(),
            },
            _ => WorldTransform::default(),
        }
    }
}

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

/// How to read a calibration: everything is optional.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CalibrationOptions {
    /// The format; `None`: detect it from the file.
    pub format: Option<CalibrationFormat>,
    /// Metres per file unit; `None`: the format's default.
    pub scale: Option<f64>,
    /// Axis map (see [`parse_axes`]); `None`: the format's default.
    pub axes: Option<Matrix3<f64>>,
    /// Image size `[width, height]` for formats that do not store it.
    pub image_size: Option<[f64; 2]>,
    /// Cameras to keep, in this order; empty: all, in the file's order.
    pub names: Vec<String>,
}

/// Reads a calibration in any format with default options (detected format,
/// the format's units and axes, all cameras).
pub fn load_cameras(path: &Path) -> Result<Vec<Camera>> {
    load_calibration(path, &CalibrationOptions::default())
}

/// Guesses the format of `path` (see the module documentation).
pub fn detect_format(path: &Path) -> Result<CalibrationFormat> {
    if path.is_dir() {
        return Ok(CalibrationFormat::OpenCv);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("yml" | "yaml") => return Ok(CalibrationFormat::OpenCv),
        Some("xml") => {
            return Err(Error::input(
                path,
                None,
                "OpenCV FileStorage XML is not supported: save the calibration as YAML (.yml)",
            ))
        }
        Some("toml") => return Ok(CalibrationFormat::Anipose),
        _ => {}
    }
    let text = read_text(path)?;
    let Ok(value) = serde_json::from_str::<serde_json::Value>(&text) else {
        // Let our reader report the syntax error with its line.
        return Ok(CalibrationFormat::Json);
    };
    if let Some(first) = value
        .get("cameras")
        .and_then(|c| c.as_array())
        .and_then(|c| c.first())
    {
        if first.get("resolution").is_some() || first.get("distCoef").is_some() {
            return Ok(CalibrationFormat::Panoptic);
        }
        return Ok(CalibrationFormat::Json);
    }
    if let Some(map) = value.as_object() {
        if !map.is_empty() && map.values().all(|v| v.get("fx").is_some()) {
            return Ok(CalibrationFormat::VoxelPose);
        }
    }
    Ok(CalibrationFormat::Json)
}

/// Reads the calibration at `path` as `opts` says (see the module
/// documentation). Errors name the file, the camera and the field.
pub fn load_calibration(path: &Path, opts: &CalibrationOptions) -> Result<Vec<Camera>> {
    let format = match opts.format {
        Some(f) => f,
        None => detect_format(path)?,
    };
    let mut world = format.default_transform();
    if let Some(s) = opts.scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::config(
                "<calibration options>",
                "cameras.scale",
                format!("{s} is not a positive number of metres per unit"),
            ));
        }
        world.scale = s;
    }
    if let Some(a) = opts.axes {
        world.axes = a;
    }
    let cameras = match format {
        CalibrationFormat::Json => super::cameras::load_json_with(path, &world)?,
        other => {
            let raw = match other {
                CalibrationFormat::OpenCv => super::opencv_yaml::read_easymocap(path)?,
                CalibrationFormat::Anipose => read_anipose(path)?,
                CalibrationFormat::Panoptic => read_panoptic(path)?,
                CalibrationFormat::VoxelPose => read_voxelpose(path)?,
                CalibrationFormat::Json => unreachable!("handled above"),
            };
            build(&raw.0, raw.1, &world, opts.image_size)?
        }
    };
    select(path, cameras, &opts.names)
}

/// Keeps the cameras named in `names`, in that order (all when empty).
fn select(path: &Path, cameras: Vec<Camera>, names: &[String]) -> Result<Vec<Camera>> {
    if names.is_empty() {
        return Ok(cameras);
    }
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let Some(c) = cameras.iter().find(|c| &c.name == n) else {
            let known: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
            return Err(Error::input(
                path,
                None,
                format!(
                    "no camera named `{n}` (cameras.names; known: {})",
                    known.join(", ")
                ),
            ));
        };
        if out.iter().any(|o: &Camera| &o.name == n) {
            return Err(Error::input(
                path,
                None,
                format!("cameras.names lists `{n}` twice"),
            ));
        }
        out.push(c.clone());
    }
    Ok(out)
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

/// Converts raw cameras to ours; `file` names the source in errors.
fn build(
    raw: &[RawCamera],
    file: PathBuf,
    world: &WorldTransform,
    image_size: Option<[f64; 2]>,
) -> Result<Vec<Camera>> {
    if raw.is_empty() {
        return Err(Error::input(&file, None, "no camera in this calibration"));
    }
    let mut out: Vec<Camera> = Vec::with_capacity(raw.len());
    for (i, rc) in raw.iter().enumerate() {
        let at = |m: String| Error::input(&file, None, format!("camera {i} (`{}`): {m}", rc.name));
        if out.iter().any(|c| c.name == rc.name) {
            return Err(at("the name is used by an earlier camera".into()));
        }
        let [w, h] = rc
            .size
            .or(image_size)
            .unwrap_or([2.0 * rc.k[(0, 2)], 2.0 * rc.k[(1, 2)]]);
        let (r, t) = world.apply_rt(&rc.r, &rc.t);
        let cam = Camera::from_krt(&rc.name, w, h, &rc.k, &r, &t).map_err(at)?;
        let cam = match rc.dist {
            Some(d) => cam.with_distortion(d).map_err(at)?,
            None => cam,
        };
        out.push(cam);
    }
    Ok(out)
}

/// Flattens a JSON number or (nested) list of numbers, e.g. `[[1], [2]]`.
fn numbers(v: &serde_json::Value, field: &str) -> std::result::Result<Vec<f64>, String> {
    fn walk(v: &serde_json::Value, out: &mut Vec<f64>) -> bool {
        match v {
            serde_json::Value::Number(n) => n.as_f64().map(|x| out.push(x)).is_some(),
            serde_json::Value::Array(a) => a.iter().all(|x| walk(x, out)),
            _ => false,
        }
    }
    let mut out = Vec::new();
    if !walk(v, &mut out) {
        return Err(format!("`{field}` is not a number or a list of numbers"));
    }
    if let Some(x) = out.iter().find(|x| !x.is_finite()) {
        return Err(format!("`{field}` has a non-finite entry {x}"));
    }
    Ok(out)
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

/// Sorts names like `cam_2` before `cam_10` (digit runs compared as numbers).
fn natural_key(s: &str) -> (String, u64) {
    let digits: String = s.chars().rev().take_while(|c| c.is_ascii_digit()).collect();
    let digits: String = digits.chars().rev().collect();
    let stem = s[..s.len() - digits.len()].to_string();
    (stem, digits.parse().unwrap_or(0))
}

/// anipose / Pose2Sim `calibration.toml`: one table per camera (any name
/// except `metadata`), in natural order of the table names (`cam_2` before
/// `cam_10`), with `name`, `size` `[w, h]`, `matrix` (3x3), `distortions`,
/// `rotation` (Rodrigues), `translation`, optional `fisheye` (default false).
fn read_anipose(path: &Path) -> Result<(Vec<RawCamera>, PathBuf)> {
    let text = read_text(path)?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        Error::input(path, line, format!("calibration TOML: {}", e.message()))
    })?;
    let mut keys: Vec<&String> = table
        .iter()
        .filter(|(k, v)| k.as_str() != "metadata" && v.is_table())
        .map(|(k, _)| k)
        .collect();
    keys.sort_by_key(|k| natural_key(k));
    let mut out = Vec::new();
    for key in keys {
        let cam = table[key.as_str()].as_table().expect("filtered tables");
        let at = |m: String| Error::input(path, None, format!("[{key}]: {m}"));
        let nums = |field: &str| -> std::result::Result<Vec<f64>, String> {
            let v = cam
                .get(field)
                .ok_or_else(|| format!("`{field}` is missing"))?;
            let json = serde_json::to_value(v).map_err(|e| format!("`{field}`: {e}"))?;
            numbers(&json, field)
        };
        let name = match cam.get("name") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(toml::Value::Integer(i)) => i.to_string(),
            Some(_) => return Err(at("`name` is not a string".into())),
            None => key.clone(),
        };
        let size = nums("size").map_err(at)?;
        let &[w, h] = size.as_slice() else {
            return Err(at(format!(
                "`size` has {} entries, expected [width, height]",
                size.len()
            )));
        };
        let k = mat3(&nums("matrix").map_err(at)?, "matrix").map_err(at)?;
        let rvec = vec3(&nums("rotation").map_err(at)?, "rotation").map_err(at)?;
        let t = vec3(&nums("translation").map_err(at)?, "translation").map_err(at)?;
        let fisheye = match cam.get("fisheye") {
            None => false,
            Some(toml::Value::Boolean(b)) => *b,
            Some(_) => return Err(at("`fisheye` is not true or false".into())),
        };
        let d = match cam.get("distortions") {
            None => Vec::new(),
            Some(_) => nums("distortions").map_err(at)?,
        };
        let dist = if fisheye {
            Distortion::fisheye(&d)
        } else {
            Distortion::radial_tangential(&d)
        }
        .map_err(|m| at(format!("`distortions`: {m}")))?;
        out.push(RawCamera {
            name,
            size: Some([w, h]),
            k,
            r: rodrigues(&rvec),
            t,
            dist: Some(dist),
        });
    }
    Ok((out, path.to_path_buf()))
}

/// CMU Panoptic: `{"cameras": [{"name", "resolution": [w, h], "K", "distCoef"
/// (k1 k2 p1 p2 k3), "R", "t" ([[x], [y], [z]], centimetres)}]}`.
fn read_panoptic(path: &Path) -> Result<(Vec<RawCamera>, PathBuf)> {
    let text = read_text(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| json_error(path, "Panoptic calibration", &e))?;
    let Some(list) = value.get("cameras").and_then(|c| c.as_array()) else {
        return Err(Error::input(path, None, "`cameras` list is missing"));
    };
    let mut out = Vec::with_capacity(list.len());
    for (i, cam) in list.iter().enumerate() {
        let name = cam
            .get("name")
            .and_then(|n| n.as_str())
            .map(str::to_owned)
            .ok_or_else(|| Error::input(path, None, format!("camera {i}: `name` is missing")))?;
        let at = |m: String| Error::input(path, None, format!("camera {i} (`{name}`): {m}"));
        let field = |f: &str| -> std::result::Result<Vec<f64>, String> {
            numbers(cam.get(f).ok_or_else(|| format!("`{f}` is missing"))?, f)
        };
        let res = field("resolution").map_err(at)?;
        let &[w, h] = res.as_slice() else {
            return Err(at(format!(
                "`resolution` has {} entries, expected [width, height]",
                res.len()
            )));
        };
        let dist = match cam.get("distCoef") {
            None => None,
            Some(_) => Some(
                Distortion::radial_tangential(&field("distCoef").map_err(at)?)
                    .map_err(|m| at(format!("`distCoef`: {m}")))?,
            ),
        };
        out.push(RawCamera {
            size: Some([w, h]),
            k: mat3(&field("K").map_err(at)?, "K").map_err(at)?,
            r: mat3(&field("R").map_err(at)?, "R").map_err(at)?,
            t: vec3(&field("t").map_err(at)?, "t").map_err(at)?,
            dist,
            name,
        });
    }
    Ok((out, path.to_path_buf()))
}

/// VoxelPose Shelf / Campus: `{"0": {"R", "T" (camera centre, mm), "fx",
/// "fy", "cx", "cy", "k" ([[k1], [k2], [k3]]), "p" ([[p1], [p2]])}, ...}`,
/// `x_cam = R (X - T)`. Cameras are named by their key, in numeric order.
///
/// VoxelPose's `project_point_radial` writes the tangential terms as
/// `x (radial + 2 (p[0] y + p[1] x)) + p[1] r2`; expanded this is OpenCV's
/// model with `p1 = p[0]`, `p2 = p[1]`.
fn read_voxelpose(path: &Path) -> Result<(Vec<RawCamera>, PathBuf)> {
    let text = read_text(path)?;
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| json_error(path, "VoxelPose calibration", &e))?;
    let Some(map) = value.as_object() else {
        return Err(Error::input(
            path,
            None,
            "expected an object of cameras by name",
        ));
    };
    let mut keys: Vec<&String> = map.keys().collect();
    keys.sort_by_key(|k| natural_key(k));
    let mut out = Vec::with_capacity(keys.len());
    for key in keys {
        let cam = &map[key.as_str()];
        let at = |m: String| Error::input(path, None, format!("camera `{key}`: {m}"));
        let field = |f: &str| -> std::result::Result<Vec<f64>, String> {
            numbers(cam.get(f).ok_or_else(|| format!("`{f}` is missing"))?, f)
        };
        let scalar = |f: &str| -> std::result::Result<f64, String> {
            match field(f)?.as_slice() {
                &[v] => Ok(v),
                v => Err(format!(
                    "`{f}` has {} entries, expected one number",
                    v.len()
                )),
            }
        };
        let k = Matrix3::new(
            scalar("fx").map_err(at)?,
            0.0,
            scalar("cx").map_err(at)?,
            0.0,
            scalar("fy").map_err(at)?,
            scalar("cy").map_err(at)?,
            0.0,
            0.0,
            1.0,
        );
        let r = mat3(&field("R").map_err(at)?, "R").map_err(at)?;
        let centre = vec3(&field("T").map_err(at)?, "T").map_err(at)?;
        let radial = if cam.get("k").is_some() {
            field("k").map_err(at)?
        } else {
            Vec::new()
        };
        let tangential = if cam.get("p").is_some() {
            field("p").map_err(at)?
        } else {
            Vec::new()
        };
        if radial.len() > 3 || tangential.len() > 2 {
            return Err(at(format!(
                "`k` has {} and `p` {} entries: expected at most 3 and 2",
                radial.len(),
                tangential.len()
            )));
        }
        let c = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(0.0);
        let dist = Distortion::radial_tangential(&[
            c(&radial, 0),
            c(&radial, 1),
            c(&tangential, 0),
            c(&tangential, 1),
            c(&radial, 2),
        ])
        .map_err(at)?;
        out.push(RawCamera {
            name: key.clone(),
            size: None,
            k,
            t: -(r * centre),
            r,
            dist: Some(dist),
        });
    }
    Ok((out, path.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_parse_and_reject_mirrors() {
        let a = parse_axes("x, z, -y").unwrap();
        assert_eq!(
            a * Vector3::new(1.0, 2.0, 3.0),
            Vector3::new(1.0, 3.0, -2.0)
        );
        assert!(parse_axes("x,z,y").unwrap_err().contains("mirror"));
        assert!(parse_axes("x,x,z").unwrap_err().contains("twice"));
        assert!(parse_axes("x,y").is_err());
        assert!(parse_axes("x,y,w").is_err());
    }

    #[test]
    fn natural_order() {
        let mut v = vec!["cam_10", "cam_2", "cam_1"];
        v.sort_by_key(|k| natural_key(k));
        assert_eq!(v, ["cam_1", "cam_2", "cam_10"]);
    }

    #[test]
    fn transform_keeps_pixels() {
        let w = CalibrationFormat::Panoptic.default_transform();
        let r = rodrigues(&Vector3::new(0.1, -0.2, 0.3));
        let t = Vector3::new(10.0, -20.0, 300.0);
        let (r2, t2) = w.apply_rt(&r, &t);
        let x_file = Vector3::new(30.0, -150.0, 80.0);
        let x_ours = w.axes * x_file * w.scale;
        let a = r * x_file + t;
        let b = (r2 * x_ours + t2) / w.scale;
        assert!((a - b).norm() < 1e-9);
    }
}
