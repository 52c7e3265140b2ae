//! `track._track`: the native module of the Python package `track`.
//!
//! A thin layer over the library: every function here converts Python
//! values (paths, dicts, numpy arrays) into the library's types, calls the
//! library's own entry point (the ones `track` the command line uses), and
//! converts the result back. No tracking, reading or scoring logic lives
//! here. The Python side (`python/track/__init__.py`) adds the result
//! classes and the conversions of tables into arrays.
//!
//! Three rules hold for every call:
//! - errors become `ValueError` (bad input or configuration), `OSError`
//!   (the operating system; `FileNotFoundError` and the like by `errno`)
//!   or `RuntimeError` (a bug), with the message `track` prints;
//! - the GIL is released while the library works ([`Python::detach`]);
//! - no panic crosses into Python: the work runs under
//!   [`track::error::catch_panic`], and a tracker whose step panicked
//!   refuses to go on.

use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};

use numpy::ndarray::{Array1, Dimension, IntoDimension};
use numpy::{
    Element, IntoPyArray, PyArray, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods,
    PyReadonlyArrayDyn, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBool, PyDict, PyList, PyString, PyTuple};

use track::app::config::Config;
use track::app::many;
use track::app::online::Online;
use track::app::pipeline::RunOptions;
use track::app::report::{self, SequenceLine};
use track::error::catch_panic;
use track::eval::mot::{self, Distance, MotReport};
use track::eval::pose::{self, JointSet, PoseFile, Protocol};
use track::eval::pose_match::MatchOptions;
use track::io::detections::memory::MemoryFrames;
use track::{Detection, Error, TrackEstimate};

/// What names the arrays handed to `Tracker.step` in its errors.
const STEP: &str = "Tracker.step";

/// What names the parameters of `Tracker(cameras, params)` in its errors.
const PARAMS: &str = "<Tracker params>";

/// The Python exception for a library error, with the message `track`
/// prints: `ValueError` for the user's input or configuration, `OSError`
/// for the machine (given the `errno`, so Python picks the subclass, e.g.
/// `FileNotFoundError`), `RuntimeError` for a bug.
fn py_error(e: Error) -> PyErr {
    let text = e.to_string();
    match &e {
        Error::Input { .. } | Error::Config { .. } => PyValueError::new_err(text),
        Error::Io { source, .. } => match source.raw_os_error().or_else(|| errno(source.kind())) {
            Some(code) => PyOSError::new_err((code, text)),
            None => PyOSError::new_err(text),
        },
        Error::Internal(_) => PyRuntimeError::new_err(text),
    }
}

/// The `errno` of the I/O errors the library makes up itself (a folder
/// that is not there, say), so that Python still raises the right
/// subclass. The numbers are the same on Linux and macOS.
fn errno(kind: std::io::ErrorKind) -> Option<i32> {
    use std::io::ErrorKind as K;
    match kind {
        K::NotFound => Some(2),
        K::PermissionDenied => Some(13),
        K::AlreadyExists => Some(17),
        K::NotADirectory => Some(20),
        K::IsADirectory => Some(21),
        _ => None,
    }
}

/// `f` without the GIL and without unwinding: the library's result, or its
/// panic as an internal error.
fn without_gil<T: Send>(
    py: Python<'_>,
    f: impl FnOnce() -> track::Result<T> + Send,
) -> PyResult<T> {
    py.detach(|| catch_panic(AssertUnwindSafe(f)))
        .map_err(py_error)
}

/// A `ValueError` about argument `what`.
fn bad(what: &str, message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("{what}: {message}"))
}

/// A Python value as a TOML value (`key` names it in errors): bool, int,
/// float, str, path, list / tuple / numpy array, dict.
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(toml_table(d, key)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<toml::Value>> = v
            .try_iter()?
            .enumerate()
            .map(|(i, item)| toml_value(&item?, &format!("{key}[{i}]")))
            .collect();
        return Ok(toml::Value::Array(items?));
    }
    // numpy integers have `__index__`, numpy floats `__float__`, arrays
    // and numpy scalars `tolist`.
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    if let Ok(p) = v.extract::<PathBuf>() {
        return Ok(toml::Value::String(p.to_string_lossy().into_owned()));
    }
    if v.hasattr("tolist")? {
        return toml_value(&v.call_method0("tolist")?, key);
    }
    Err(bad(
        key,
        format!(
            "a {} is not a config value (bool, int, float, str, list or dict)",
            v.get_type().name()?
        ),
    ))
}

/// A dict as a TOML table; a dotted key (`"tracker.fps"`) is a path of
/// nested tables, merged with the others.
fn toml_table(d: &Bound<'_, PyDict>, prefix: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| bad(prefix, "the keys are config keys (str)"))?;
        let full = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        let value = toml_value(&v, &full)?;
        let mut parts: Vec<&str> = key.split('.').collect();
        let last = parts.pop().unwrap_or_default();
        let mut t = &mut table;
        for p in parts {
            let entry = t
                .entry(p.to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = entry
                .as_table_mut()
                .ok_or_else(|| bad(&full, format!("`{p}` is not a table")))?;
        }
        merge(t, last, value);
    }
    Ok(table)
}

/// Sets `key` of `t` to `value`, merging tables into tables.
fn merge(t: &mut toml::Table, key: &str, value: toml::Value) {
    match (t.get_mut(key), value) {
        (Some(toml::Value::Table(old)), toml::Value::Table(new)) => {
            for (k, v) in new {
                merge(old, &k, v);
            }
        }
        (_, value) => {
            t.insert(key.to_owned(), value);
        }
    }
}

/// `set` of `track.run` as the command line's `--set key=value` list: a
/// dict (nested dicts are dotted keys, so they change single keys, not
/// whole tables) or a list of `key=value` strings.
fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(set) = set.filter(|s| !s.is_none()) else {
        return Ok(Vec::new());
    };
    if let Ok(d) = set.cast::<PyDict>() {
        let mut out = Vec::new();
        flatten("", &toml::Value::Table(toml_table(d, "set")?), &mut out);
        return Ok(out);
    }
    set.extract::<Vec<String>>().map_err(|_| {
        bad(
            "set",
            "give a dict of config keys, or a list of \"key=value\" strings",
        )
    })
}

/// `key=value` for every leaf of `v` (tables are walked, not replaced).
fn flatten(key: &str, v: &toml::Value, out: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, v) in t {
                let k = if key.is_empty() {
                    k.clone()
                } else {
                    format!("{key}.{k}")
                };
                flatten(&k, v, out);
            }
        }
        v => out.push(format!("{key}={v}")),
    }
}

/// A JSON text as Python objects (`json.loads`).
fn loads<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}

/// A value serialised as JSON, then loaded as Python objects.
fn to_python<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: JSON encoding: {e}")))?;
    loads(py, &text)
}

/// `v` as a C-contiguous numpy array of `T`: `v` itself when it already is
/// one (no copy, no Python call), else `numpy.ascontiguousarray(v, dtype)`
/// of anything numpy takes (lists, other dtypes, strided views); `what`
/// names it in errors. The read borrow keeps other Rust code from writing
/// the array while its numbers are read.
fn numbers<'py, T: Element>(
    v: &Bound<'py, PyAny>,
    what: impl Fn() -> String,
) -> PyResult<PyReadonlyArrayDyn<'py, T>> {
    let py = v.py();
    let array = match v.cast::<PyArrayDyn<T>>() {
        Ok(a) if a.is_c_contiguous() => a.clone(),
        _ => {
            static CONTIGUOUS: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
            CONTIGUOUS
                .import(py, "numpy", "ascontiguousarray")?
                .call1((v, numpy::dtype::<T>(py)))
                .and_then(|a| Ok(a.cast_into::<PyArrayDyn<T>>()?))
                .map_err(|e| bad(&what(), format!("not an array of numbers ({e})")))?
        }
    };
    array
        .try_readonly()
        .map_err(|e| bad(&what(), format!("cannot be read ({e})")))
}

/// The tracks (and poses) of a run, column by column, as `track run`
/// writes them (`frame,id,x,y,z,half_x,half_y,half_z` and the optional
/// columns; `frame,id,joint,x,y,z,observed`).
#[derive(Default)]
struct Columns {
    velocity: bool,
    covariance: bool,
    /// Joints per pose; `None`: boxes only.
    joints: Option<usize>,
    frame: Vec<i64>,
    id: Vec<i64>,
    values: Vec<[f64; 12]>,
    pose_frame: Vec<i64>,
    pose_id: Vec<i64>,
    pose_joint: Vec<i64>,
    pose_xyz: Vec<[f64; 3]>,
    pose_observed: Vec<bool>,
}

impl Columns {
    fn push(&mut self, frame: i64, tracks: &[TrackEstimate]) {
        for t in tracks {
            // Ids count up from 1: far below i64::MAX.
            let id = t.id as i64;
            self.frame.push(frame);
            self.id.push(id);
            let mut v = [0.0; 12];
            v[..3].copy_from_slice(&t.centre);
            v[3..6].copy_from_slice(&t.half);
            v[6..9].copy_from_slice(&t.velocity);
            v[9..].copy_from_slice(&t.centre_std);
            self.values.push(v);
            // Boxes-only estimates have no keypoints.
            for (j, joint) in t.keypoints.iter().enumerate() {
                self.pose_frame.push(frame);
                self.pose_id.push(id);
                self.pose_joint.push(j as i64);
                let (xyz, observed) = joint.unwrap_or(([f64::NAN; 3], false));
                self.pose_xyz.push(xyz);
                self.pose_observed.push(observed);
            }
        }
    }

    /// The tracks as a dict of column name to numpy array.
    fn tracks<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("frame", std::mem::take(&mut self.frame).into_pyarray(py))?;
        d.set_item("id", std::mem::take(&mut self.id).into_pyarray(py))?;
        let mut names = vec!["x", "y", "z", "half_x", "half_y", "half_z"];
        let mut from = vec![0, 1, 2, 3, 4, 5];
        if self.velocity {
            names.extend(["vx", "vy", "vz"]);
            from.extend([6, 7, 8]);
        }
        if self.covariance {
            names.extend(["std_x", "std_y", "std_z"]);
            from.extend([9, 10, 11]);
        }
        for (name, k) in names.into_iter().zip(from) {
            let col: Vec<f64> = self.values.iter().map(|v| v[k]).collect();
            d.set_item(name, col.into_pyarray(py))?;
        }
        Ok(d)
    }

    /// The poses as a dict of column name to numpy array, if keypoints
    /// were tracked.
    fn poses<'py>(&mut self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        if self.joints.is_none() {
            return Ok(None);
        }
        let d = PyDict::new(py);
        d.set_item(
            "frame",
            std::mem::take(&mut self.pose_frame).into_pyarray(py),
        )?;
        d.set_item("id", std::mem::take(&mut self.pose_id).into_pyarray(py))?;
        d.set_item(
            "joint",
            std::mem::take(&mut self.pose_joint).into_pyarray(py),
        )?;
        for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
            let col: Vec<f64> = self.pose_xyz.iter().map(|v| v[k]).collect();
            d.set_item(name, col.into_pyarray(py))?;
        }
        let observed = Array1::from(std::mem::take(&mut self.pose_observed));
        d.set_item("observed", observed.into_pyarray(py))?;
        Ok(Some(d))
    }
}

/// `track.run` without its result classes: runs `config` like `track run`
/// (with `--set` overrides, writing the config's `[output]` files only when
/// `outputs`), and returns the tracks' columns, the poses' columns (`None`
/// without keypoints) and the `--json` summary.
#[pyfunction]
#[pyo3(signature = (config, set=None, outputs=true))]
fn run<'py>(
    py: Python<'py>,
    config: PathBuf,
    set: Option<&Bound<'py, PyAny>>,
    outputs: bool,
) -> PyResult<RunParts<'py>> {
    let overrides = overrides(set)?;
    let (mut columns, summary) = without_gil(py, || {
        let opts = RunOptions {
            progress: false,
            shared_pool: false,
            // The health of every camera, and its changes, are in the
            // summary's `cameras`: no lines on the process's stderr.
            health_warnings: false,
        };
        let mut shape = (None, false, false);
        let edit = |cfg: &mut Config| {
            if !outputs {
                cfg.output.tracks = None;
                cfg.output.poses = None;
                cfg.output.health = None;
                cfg.output.trace = None;
            }
            let joints = track::app::source::tracked_config(cfg)
                .detections
                .keypoints
                .count();
            shape = (joints, cfg.output.velocity, cfg.output.covariance);
        };
        let mut columns = Columns::default();
        let outcome = many::run_one_each(&config, &overrides, &opts, edit, |n, tracks| {
            columns.push(n, tracks)
        });
        let summary = report::json(&SequenceLine::new(&config, &outcome))?;
        outcome?;
        (columns.joints, columns.velocity, columns.covariance) = shape;
        Ok((columns, summary))
    })?;
    Ok((
        columns.tracks(py)?,
        columns.poses(py)?,
        loads(py, &summary)?,
    ))
}

/// What [`run`] returns: tracks, poses and summary.
type RunParts<'py> = (
    Bound<'py, PyDict>,
    Option<Bound<'py, PyDict>>,
    Bound<'py, PyAny>,
);

/// Scores of `track eval --json` (as a dict) for `gt` against `tracks`,
/// each a path or an `(N, 8)` array `frame, id, x, y, z, half_x, half_y,
/// half_z`, and the warning `track eval` prints when their frames hardly
/// overlap.
#[pyfunction]
#[pyo3(signature = (gt, tracks, distance="giou", threshold=None))]
fn evaluate<'py>(
    py: Python<'py>,
    gt: &Bound<'py, PyAny>,
    tracks: &Bound<'py, PyAny>,
    distance: &str,
    threshold: Option<f64>,
) -> PyResult<(Bound<'py, PyAny>, Option<String>)> {
    let distance: Distance = distance.parse().map_err(|m| bad("distance", m))?;
    let threshold = threshold.unwrap_or(distance.default_threshold());
    mot::check_threshold(threshold).map_err(|m| bad("threshold", m))?;
    let gt = Source::of(gt, "gt", &[8], BOX_COLUMNS)?;
    let est = Source::of(tracks, "tracks", &[8], BOX_COLUMNS)?;
    let (text, warning) = without_gil(py, || {
        let (gt_name, gt) = gt.boxes()?;
        mot::check_ground_truth(&gt, &gt_name)?;
        let (_, est) = est.boxes()?;
        let warning = mot::overlap_warning(&gt, &est);
        let scores = mot::evaluate(&gt, &est, distance, threshold);
        let report = MotReport {
            distance,
            threshold,
            scores: &scores,
        };
        Ok((report::json(&report)?, warning))
    })?;
    Ok((loads(py, &text)?, warning))
}

/// Boxes or poses to score: a file, or rows of numbers.
enum Source {
    Path(PathBuf),
    /// The argument's name and its rows.
    Rows(&'static str, Vec<Vec<f64>>),
}

impl Source {
    /// `v` as a path (str or `os.PathLike`) or an `(N, W)` array with `W`
    /// one of `widths` (`columns` says what they are); `what` names the
    /// argument.
    fn of(
        v: &Bound<'_, PyAny>,
        what: &'static str,
        widths: &[usize],
        columns: &str,
    ) -> PyResult<Source> {
        if let Ok(p) = v.extract::<PathBuf>() {
            return Ok(Source::Path(p));
        }
        let a = numbers::<f64>(v, || what.to_string())?;
        let a = a.as_array();
        match a.shape() {
            [_, w] if widths.contains(w) => {}
            [0] => return Ok(Source::Rows(what, Vec::new())),
            s => {
                return Err(bad(
                    what,
                    format!("expected a path or an {columns} array, got shape {s:?}"),
                ))
            }
        }
        let rows = a.rows().into_iter().map(|r| r.to_vec()).collect();
        Ok(Source::Rows(what, rows))
    }

    /// The name its errors give: the path, or `<what>`.
    fn name(&self) -> PathBuf {
        match self {
            Source::Path(p) => p.clone(),
            Source::Rows(what, _) => PathBuf::from(format!("<{what}>")),
        }
    }

    /// The boxes, with the name their errors give.
    fn boxes(&self) -> track::Result<(PathBuf, Vec<mot::BoxRow>)> {
        let name = self.name();
        let boxes = match self {
            Source::Path(p) => mot::read_boxes(p)?,
            Source::Rows(_, rows) => {
                let rows: Vec<[f64; 8]> =
                    rows.iter().map(|r| std::array::from_fn(|k| r[k])).collect();
                mot::boxes_from_values(&rows, &name)?
            }
        };
        Ok((name, boxes))
    }

    /// The poses as `protocol` reads them, with the name their errors give.
    fn poses(&self, protocol: Protocol) -> track::Result<(PathBuf, PoseFile)> {
        let name = self.name();
        let file = match self {
            Source::Path(p) => protocol.read(p)?,
            Source::Rows(_, rows) => pose::poses_from_values(rows, &name, protocol)?,
        };
        Ok((name, file))
    }
}

/// What box sources hold.
const BOX_COLUMNS: &str = "(N, 8) array of frame, id, x, y, z, half_x, half_y, half_z";

/// What pose sources hold.
const POSE_COLUMNS: &str = "(N, 6) or (N, 7) array of frame, id, joint, x, y, z[, observed]";

/// Scores of `track eval-pose --json` (as a dict) for `poses` against
/// `gt`, each a path or an array of rows.
#[pyfunction]
#[pyo3(signature = (gt, poses, protocol="shelf", joints=None, match_mm=500.0, pck_mm=150.0))]
fn evaluate_poses<'py>(
    py: Python<'py>,
    gt: &Bound<'py, PyAny>,
    poses: &Bound<'py, PyAny>,
    protocol: &str,
    joints: Option<&str>,
    match_mm: f64,
    pck_mm: f64,
) -> PyResult<Bound<'py, PyAny>> {
    let opts = MatchOptions { match_mm, pck_mm };
    opts.validate().map_err(|(key, m)| bad(key, m))?;
    let protocol: Protocol = protocol.parse().map_err(|m| bad("protocol", m))?;
    let joints = joints
        .map(|name| {
            JointSet::ALL
                .into_iter()
                .find(|j| j.name() == name)
                .ok_or_else(|| {
                    let known: Vec<&str> = JointSet::ALL.iter().map(|j| j.name()).collect();
                    bad(
                        "joints",
                        format!("unknown convention `{name}` (known: {})", known.join(", ")),
                    )
                })
        })
        .transpose()?;
    let gt = Source::of(gt, "gt", &[6, 7], POSE_COLUMNS)?;
    let est = Source::of(poses, "poses", &[6, 7], POSE_COLUMNS)?;
    let text = without_gil(py, || {
        let (gt_name, gt) = gt.poses(protocol)?;
        let (est_name, est) = est.poses(protocol)?;
        let (scores, _) =
            pose::evaluate_protocol(protocol, (&gt, &gt_name), (&est, &est_name), joints, &opts)?;
        report::json(&scores)
    })?;
    loads(py, &text)
}

thread_local! {
    /// Per Python thread that steps trackers, a rayon pool of which that
    /// thread is itself a worker, so that a step runs as in the batch
    /// pipeline's frame loop (`track::tracker::frame_loop_pool`): on the
    /// calling thread, its parallel stages stealing onto the pool's other
    /// threads. Called from outside any pool, every parallel stage would
    /// hand its work to another thread and wait for it, and handing the
    /// whole step to a pool costs two thread switches per frame: on CMC2
    /// (2 cores, loaded) 4800 frames/s against 3100 and 2500 that way.
    /// A thread already in another pool (`Err`) steps without one. rayon
    /// never frees such a pool (it leaks its registry and its other
    /// threads): one per Python thread that steps, for the process's life.
    static STEP_POOL: Result<rayon::ThreadPool, rayon::ThreadPoolBuildError> =
        rayon::ThreadPoolBuilder::new()
            .thread_name(|i| format!("track-step-{i}"))
            .use_current_thread()
            .build();
}

/// The tracker, stepped frame by frame with a detector's output as numpy
/// arrays.
///
/// Make one with `Tracker.from_config(path, set=None)` (the config's
/// cameras, parameters, `min_score`, `[area]`, keypoint convention,
/// `[[camera_off]]` and `[[clock]]`) or `Tracker(cameras, params=None)` (a
/// calibration file, and the tables of a config file as a dict). Then call
/// `step(frame, detections)` for every frame, in order. See
/// docs/python.md.
#[pyclass(module = "track", name = "Tracker")]
struct PyTracker {
    online: Online,
    frames: MemoryFrames,
    /// Camera name (a Python `str`) to calibration index: a `detections`
    /// key is looked up by its own cached hash, without making a Rust
    /// string of it.
    index: Py<PyDict>,
    /// Joints per pose (0: boxes only).
    joints: usize,
    /// The estimates of the last step.
    last: Vec<TrackEstimate>,
    /// Why the tracker cannot go on (a step panicked).
    broken: Option<String>,
}

impl PyTracker {
    fn of_config(py: Python<'_>, cfg: &Config) -> PyResult<PyTracker> {
        let online = Online::from_config(cfg, Path::new(STEP)).map_err(py_error)?;
        // This thread's step pool starts now, not in the first step, as a
        // run starts its pool before its first frame: a fresh interpreter's
        // first step took 0.9-13 ms with the pool's start in it, 0.3-4.8 ms
        // without (CMC2, Shelf; loaded 2-core machine). A tracker stepped
        // from another thread leaves this pool idle.
        STEP_POOL.with(|_| ());
        let frames = MemoryFrames::new(online.tracker().cameras(), Path::new(STEP));
        let index = PyDict::new(py);
        for (c, name) in frames.names().iter().enumerate() {
            index.set_item(name, c)?;
        }
        Ok(PyTracker {
            joints: cfg.detections.keypoints.count().unwrap_or(0),
            online,
            frames,
            index: index.unbind(),
            last: Vec::new(),
            broken: None,
        })
    }

    /// The calibration index of the camera that `key` of the dict `what`
    /// names, or the error naming the known cameras.
    fn camera(&self, key: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
        if let Some(c) = self.index.bind(key.py()).get_item(key)? {
            return c.extract();
        }
        let name: String = key
            .extract()
            .map_err(|_| bad(what, "the keys are camera names (str)"))?;
        self.frames.camera(&name).map_err(py_error)
    }
}

/// Names the entry `key` of the argument `dict` in errors:
/// `detections["Cam_1"]`.
fn entry(dict: &str, key: &Bound<'_, PyAny>) -> String {
    match key.extract::<String>() {
        Ok(name) => format!("{dict}[{name:?}]"),
        Err(_) => format!("{dict}[{key}]"),
    }
}

/// `d[key]`, with `None` for a missing key and for a `None` value.
fn item<'py>(
    d: Option<&Bound<'py, PyDict>>,
    key: &Bound<'py, PyAny>,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    Ok(d.map(|d| d.get_item(key))
        .transpose()?
        .flatten()
        .filter(|v| !v.is_none()))
}

/// An array's numbers, one row of `width` per box.
struct Rows<'a, T> {
    values: &'a [T],
    width: usize,
}

impl<'a, T> Rows<'a, T> {
    /// Row `i`.
    fn row(&self, i: usize) -> &'a [T] {
        &self.values[i * self.width..(i + 1) * self.width]
    }
}

/// The rows of `a` (C-contiguous): `n` of them, with the shape `(n, K,
/// last)` when `last > 0`, else `(n, D)`; an empty array of any shape when
/// `n` is 0. `what` and `columns` name the array and its numbers in errors.
fn rows<'a, T: Element>(
    a: &'a PyReadonlyArrayDyn<'_, T>,
    n: usize,
    last: usize,
    what: impl Fn() -> String,
    columns: &str,
) -> PyResult<Rows<'a, T>> {
    let shape = a.shape();
    let ok = match (shape, last) {
        ([m, _, l], l2) if l2 > 0 => *m == n && *l == l2,
        ([m, _], 0) => *m == n,
        (s, _) => n == 0 && s.contains(&0),
    };
    if !ok {
        let expected = if last > 0 {
            format!("(N, K, {last})")
        } else {
            "(N, D)".to_string()
        };
        return Err(bad(
            &what(),
            format!(
                "expected a {expected} array of {columns} with N = {n} (one row per box), got shape {shape:?}"
            ),
        ));
    }
    let values = a
        .as_slice()
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: {e}")))?;
    Ok(Rows {
        values,
        width: values.len().checked_div(n).unwrap_or(0),
    })
}

/// An embeddings array as it came: float32 as it is, anything else as
/// float64 (the detection keeps float32).
enum Embeddings<'py> {
    F32(PyReadonlyArrayDyn<'py, f32>),
    F64(PyReadonlyArrayDyn<'py, f64>),
}

/// The detections of one camera (the dicts' entry `key`) from its boxes,
/// keypoints and embeddings, read straight from the arrays' memory.
fn camera_detections(
    key: &Bound<'_, PyAny>,
    boxes: &Bound<'_, PyAny>,
    keypoints: Option<&Bound<'_, PyAny>>,
    embeddings: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<Detection>> {
    let b = numbers::<f64>(boxes, || entry("detections", key))?;
    let (n, width) = match b.shape() {
        [n, w @ (4 | 5)] => (*n, *w),
        s if s.contains(&0) && s.len() <= 2 => (0, 5),
        s => {
            return Err(bad(
                &entry("detections", key),
                format!(
                    "expected an (N, 5) array of left, top, width, height, score (pixels), got shape {s:?}"
                ),
            ))
        }
    };
    let b = b
        .as_slice()
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: {e}")))?;
    let k = keypoints
        .map(|k| numbers::<f64>(k, || entry("keypoints", key)))
        .transpose()?;
    let k = k
        .as_ref()
        .map(|k| rows(k, n, 3, || entry("keypoints", key), "x, y, score"))
        .transpose()?;
    let e = embeddings
        .map(|e| match e.cast::<PyArrayDyn<f32>>() {
            Ok(a) if a.is_c_contiguous() => {
                numbers::<f32>(e, || entry("embeddings", key)).map(Embeddings::F32)
            }
            _ => numbers::<f64>(e, || entry("embeddings", key)).map(Embeddings::F64),
        })
        .transpose()?;
    let what = || entry("embeddings", key);
    let (e32, e64) = match &e {
        Some(Embeddings::F32(a)) => (Some(rows(a, n, 0, what, "values")?), None),
        Some(Embeddings::F64(a)) => (None, Some(rows(a, n, 0, what, "values")?)),
        None => (None, None),
    };
    Ok(b.chunks_exact(width.max(1))
        .take(n)
        .enumerate()
        .map(|(i, r)| Detection {
            bbox: [r[0], r[1], r[2], r[3]],
            // As in the native JSON Lines: no score is score 1.
            score: if width == 5 { r[4] } else { 1.0 },
            keypoints: k.as_ref().map_or_else(Vec::new, |k| {
                k.row(i)
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect()
            }),
            embedding: match (&e32, &e64) {
                (Some(e), _) => e.row(i).to_vec(),
                (_, Some(e)) => e.row(i).iter().map(|&v| v as f32).collect(),
                _ => Vec::new(),
            },
        })
        .collect())
}

/// A new float64 array of shape `dims`, its numbers written by `fill` in
/// C order.
fn filled<'py, D: Dimension>(
    py: Python<'py>,
    dims: impl IntoDimension<Dim = D>,
    fill: impl FnOnce(&mut [f64]),
) -> PyResult<Bound<'py, PyArray<f64, D>>> {
    let a = PyArray::<f64, D>::zeros(py, dims, false);
    // SAFETY: the array was made just now and nothing else refers to it
    // yet, so this is the only view of its memory.
    let values = unsafe { a.as_slice_mut() }
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: {e}")))?;
    fill(values);
    Ok(a)
}
#[pymethods]
impl PyTracker {
    /// A tracker over the cameras of the calibration file `cameras` (any
    /// format `track` reads), with `params`: the tables of a config file
    /// as a dict, nested (`{"tracker": {"fps": 25.0}}`) or with dotted keys
    /// (`{"detections.min_score": 0.3}`). Keys only a run on files uses
    /// (`[output]`, `[simulation]`, `detections.paths`) are refused.
    #[new]
    #[pyo3(signature = (cameras, params=None))]
    fn new(
        py: Python<'_>,
        cameras: PathBuf,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyTracker> {
        let table = match params {
            Some(d) => toml_table(d, "")?,
            None => toml::Table::new(),
        };
        let cfg = Config::for_tracker(&cameras, table, Path::new(PARAMS)).map_err(py_error)?;
        PyTracker::of_config(py, &cfg)
    }

    /// The tracker of the config file `config`, with `set` overrides as
    /// `track run --set` takes them (a dict of dotted keys, or a list of
    /// `"key=value"`). Its `[detections]` files and `[output]` are not
    /// used.
    #[staticmethod]
    #[pyo3(signature = (config, set=None))]
    fn from_config(
        py: Python<'_>,
        config: PathBuf,
        set: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTracker> {
        let overrides = overrides(set)?;
        let cfg = Config::load_with(&config, &overrides).map_err(py_error)?;
        // With `[simulation]`, the simulator's keypoint convention, as a
        // run of the config tracks it.
        PyTracker::of_config(py, &track::app::source::tracked_config(&cfg))
    }

    /// Camera names, in calibration order.
    #[getter]
    fn camera_names(&self) -> Vec<String> {
        self.frames.names().to_vec()
    }

    /// Joints per pose of the keypoint convention (0: boxes only).
    #[getter]
    fn keypoint_count(&self) -> usize {
        self.joints
    }

    /// Tracks one frame and returns its estimates: an `(M, 7)` float64
    /// array `id, x, y, z, half_x, half_y, half_z` (metres), one row per
    /// track, sorted by id (the rows `tracks.csv` has for this frame).
    ///
    /// `frame`: the frame number; numbers must increase, and every frame
    /// wants its call, also when nobody was seen. `detections`: camera
    /// name to an `(N, 5)` array `left, top, width, height, score` in
    /// pixels (`(N, 4)`: score 1); a camera left out, or `None`, is off
    /// this frame, and an empty array means it saw nobody. `keypoints`:
    /// camera name to an `(N, K, 3)` array `x, y, score` for the same boxes
    /// (score 0: not found). `embeddings`: camera name to an `(N, D)`
    /// appearance embedding per box. After the call, `poses` and `motion`
    /// describe the same rows.
    #[pyo3(signature = (frame, detections, keypoints=None, embeddings=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        frame: i64,
        detections: &Bound<'py, PyDict>,
        keypoints: Option<&Bound<'py, PyDict>>,
        embeddings: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if let Some(why) = &self.broken {
            return Err(PyRuntimeError::new_err(format!(
                "this tracker failed in an earlier step ({why}) and cannot go on: make a new one"
            )));
        }
        let mut views: Vec<Option<Vec<Detection>>> = vec![None; self.frames.names().len()];
        for (k, v) in detections.iter() {
            let c = self.camera(&k, "detections")?;
            if v.is_none() {
                continue;
            }
            let (kp, emb) = (item(keypoints, &k)?, item(embeddings, &k)?);
            views[c] = Some(camera_detections(&k, &v, kp.as_ref(), emb.as_ref())?);
        }
        for (what, extra) in [("keypoints", keypoints), ("embeddings", embeddings)] {
            for (k, v) in extra.into_iter().flat_map(|d| d.iter()) {
                let c = self.camera(&k, what)?;
                if views[c].is_none() && !v.is_none() {
                    return Err(bad(
                        what,
                        format!(
                            "camera `{}` has no boxes in `detections` (it is off)",
                            self.frames.names()[c]
                        ),
                    ));
                }
            }
        }
        let frame = self.frames.frame(frame, views).map_err(py_error)?;
        let online = &mut self.online;
        let stepped = without_gil(py, || {
            STEP_POOL.with(|pool| match pool {
                // This thread is the pool's worker: `install` runs the step
                // here, and its parallel stages hand work to the pool's
                // other threads by work stealing.
                Ok(pool) => pool.install(|| online.step(frame)),
                Err(_) => online.step(frame),
            })
        });
        match stepped {
            Ok(estimates) => self.last = estimates,
            Err(e) => {
                if e.is_instance_of::<PyRuntimeError>(py) {
                    self.broken = Some(e.value(py).to_string());
                }
                return Err(e);
            }
        }
        filled(py, (self.last.len(), 7), |values| {
            for (row, t) in values.chunks_exact_mut(7).zip(&self.last) {
                row[0] = t.id as f64;
                row[1..4].copy_from_slice(&t.centre);
                row[4..].copy_from_slice(&t.half);
            }
        })
    }

    /// The poses of the last step's estimates, row for row: an `(M, K, 4)`
    /// array `x, y, z, observed` (NaN `x, y, z` for a joint no camera
    /// measured recently; `observed` 1 for a joint triangulated from recent
    /// views, else 0). `K` is `keypoint_count` (0: boxes only).
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let k = self.joints;
        filled(py, (self.last.len(), k, 4), |values| {
            // Boxes only (k = 0): nothing to write.
            for (rows, t) in values.chunks_exact_mut(4 * k.max(1)).zip(&self.last) {
                for (j, row) in rows.chunks_exact_mut(4).enumerate() {
                    let (p, observed) = t
                        .keypoints
                        .get(j)
                        .copied()
                        .flatten()
                        .unwrap_or(([f64::NAN; 3], false));
                    row[..3].copy_from_slice(&p);
                    row[3] = if observed { 1.0 } else { 0.0 };
                }
            }
        })
    }

    /// The velocities and centre standard deviations of the last step's
    /// estimates, as an `(M, 6)` array `vx, vy, vz, std_x, std_y, std_z`.
    #[getter]
    fn motion<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        filled(py, (self.last.len(), 6), |values| {
            for (row, t) in values.chunks_exact_mut(6).zip(&self.last) {
                row[..3].copy_from_slice(&t.velocity);
                row[3..].copy_from_slice(&t.centre_std);
            }
        })
    }

    /// Seconds spent in the tracker's step so far, timed as `track run`
    /// times the summary's `tracker_seconds` (the step alone, without the
    /// arrays' conversion and checks or the frame's preparation): steps
    /// over this are the tracker's `fps_tracker`.
    #[getter]
    fn tracker_seconds(&self) -> f64 {
        self.online.tracker_seconds()
    }

    /// The run's counters so far (the summary's `stats`).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, self.online.tracker().stats())
    }

    /// Per camera its health as of the last step (the summary's
    /// `cameras`).
    #[getter]
    fn health<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &self.online.tracker().health())
    }

    fn __repr__(&self) -> String {
        format!(
            "Tracker(cameras={:?}, keypoints={}, tracks={})",
            self.frames.names(),
            self.joints,
            self.online.tracker().tracks().len()
        )
    }
}

/// The native module; `import track` re-exports it.
#[pymodule]
fn _track(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", report::VERSION)?;
    m.add_class::<PyTracker>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_poses, m)?)?;
    Ok(())
}
