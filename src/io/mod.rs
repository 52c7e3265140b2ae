//! Reading calibrations and detections, writing results.
//!
//! Every reader turns its format into one stream of [`Frame`]s with one view
//! per camera in calibration order, and rejects bad input with an
//! [`Error::Input`] that names the file, the line (or frame/camera) and the
//! field. Recoverable oddities (a box partly outside the image, a keypoint
//! that was not found) pass through untouched: judging them is the tracker's
//! business, not the reader's.
//!
//! - [`calibrations`]: every calibration format, detected or named;
//!   [`cameras`] (ours: `P`, or `K`, `R`, `t`) and [`opencv_yaml`]
//!   (OpenCV FileStorage, EasyMocap) are two of them.
//! - [`motchallenge`]: MOTChallenge `det.txt` boxes, one file per camera.
//! - [`openpose`]: OpenPose `*_keypoints.json`, one folder per camera.
//! - [`alphapose`]: AlphaPose `alphapose-results.json`, one file per camera.
//! - [`mmpose`]: MMPose / RTMPose prediction JSON, one file or folder per camera.
//! - [`easymocap`]: EasyMocap `annots/<camera>/<frame>.json`, one folder per camera.
//! - [`jsonl`]: the native line-per-camera-frame format (files and stdin),
//!   and its writer.
//! - [`output`]: atomic output files and the CSV result writers;
//!   [`exports`]: the MOT and EasyMocap result writers, and the choice
//!   between them.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::frame::{Detection, Frame};

pub mod alphapose;
pub mod calibrations;
pub mod cameras;
pub mod easymocap;
pub mod exports;
pub mod jsonl;
pub mod mmpose;
pub mod motchallenge;
pub mod opencv_yaml;
pub mod openpose;
pub mod output;

pub use calibrations::{load_calibration, load_cameras, CalibrationFormat, CalibrationOptions};
pub use exports::{create_writers, OutputFormat, ResultWriter};
pub use jsonl::{frames_from_reader, JsonlWriter};
pub use output::{AtomicFile, PoseCsvWriter, TrackCsvWriter};

/// The detection file formats [`open_detections`] understands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectionFormat {
    /// MOTChallenge `det.txt` rows, one file per camera.
    MotChallenge,
    /// OpenPose `*_keypoints.json` files, one folder per camera.
    OpenPose,
    /// The native JSON-lines format, one file for all cameras.
    Jsonl,
    /// AlphaPose `alphapose-results.json`, one file per camera.
    AlphaPose,
    /// MMPose / RTMPose predictions, one file or folder per camera.
    MmPose,
    /// EasyMocap `annots/<camera>` folders, one per camera.
    EasyMocap,
}

impl DetectionFormat {
    /// The name used on the command line and in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            DetectionFormat::MotChallenge => "motchallenge",
            DetectionFormat::OpenPose => "openpose",
            DetectionFormat::Jsonl => "jsonl",
            DetectionFormat::AlphaPose => "alphapose",
            DetectionFormat::MmPose => "mmpose",
            DetectionFormat::EasyMocap => "easymocap",
        }
    }

    /// Every format, in the order they are listed to users.
    pub const ALL: [DetectionFormat; 6] = [
        DetectionFormat::MotChallenge,
        DetectionFormat::OpenPose,
        DetectionFormat::Jsonl,
        DetectionFormat::AlphaPose,
        DetectionFormat::MmPose,
        DetectionFormat::EasyMocap,
    ];
}

impl fmt::Display for DetectionFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DetectionFormat {
    type Err = String;

    /// Parses a [`DetectionFormat::name`] (exact, lower case, like the serde
    /// names, so the command line and config files agree).
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        DetectionFormat::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = DetectionFormat::ALL.iter().map(|f| f.name()).collect();
                format!(
                    "unknown detection format `{s}`: expected one of {}",
                    names.join(", ")
                )
            })
    }
}

/// How keypoint-only detections become boxes, and which people are kept.
///
/// The defaults are chosen for OpenPose BODY_25 (see [`ReadOptions::default`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReadOptions {
    /// OpenPose (and any keypoint-only source): people with fewer found
    /// keypoints are dropped.
    pub min_keypoints: usize,
    /// Padding above the keypoint extent box, as a fraction of its height.
    pub pad_top: f64,
    /// Padding below the keypoint extent box, as a fraction of its height.
    pub pad_bottom: f64,
    /// Padding on each side of the keypoint extent box, as a fraction of its
    /// width.
    pub pad_side: f64,
    /// Keypoints with score below this count as not found when building the
    /// box (a score of 0 is never found, whatever this is).
    pub keypoint_min_score: f64,
    /// AlphaPose, MMPose, EasyMocap: added to every frame number read, e.g.
    /// 1 to number MMPose's 0-based `frame_id` like 1-based sources.
    pub frame_offset: i64,
    /// AlphaPose: how a frame number comes from `image_id`.
    pub frame_rule: FrameRule,
}

/// How AlphaPose's `image_id` becomes a frame number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameRule {
    /// The last run of decimal digits in the name without its extension
    /// (`000300.jpg` -> 300, `cam2_frame12.png` -> 12); an integer id is
    /// taken as it is. A name without digits is an error.
    #[default]
    Digits,
    /// The 0-based position of the id among the file's distinct ids in
    /// order of first appearance (for names that carry no frame number).
    Order,
}

impl Default for ReadOptions {
    /// - `min_keypoints = 5`: fewer points are usually a stray limb or a
    ///   half-assembled person, and give a box of unreliable height.
    /// - `pad_top = 0.10`: the highest BODY_25 points are the eyes and ears;
    ///   the top of the skull is about half a head (6-8 % of the extent)
    ///   above them, rounded up so a box is not shorter than the person.
    /// - `pad_bottom = 0.03`: BODY_25 has heel and toe points that sit almost
    ///   on the sole; the bottom edge is the foot point projected onto the
    ///   floor, so padding more would push people below the floor. (Sources
    ///   without feet, where the ankle is lowest, want about 0.05.)
    /// - `pad_side = 0.10`: shoulders and hips are joint centres; the body's
    ///   outline and the arms' flesh lie outside them.
    /// - `keypoint_min_score = 0.1`: OpenPose's own part-grouping threshold;
    ///   weaker peaks are often on the background and would stretch the box.
    fn default() -> Self {
        ReadOptions {
            min_keypoints: 5,
            pad_top: 0.10,
            pad_bottom: 0.03,
            pad_side: 0.10,
            keypoint_min_score: 0.1,
            frame_offset: 0,
            frame_rule: FrameRule::Digits,
        }
    }
}

impl ReadOptions {
    /// Checks the ranges; on failure returns the offending field name and
    /// what is allowed, so the caller can report it against its config file.
    pub fn validate(&self) -> std::result::Result<(), (&'static str, String)> {
        for (key, v) in [
            ("pad_top", self.pad_top),
            ("pad_bottom", self.pad_bottom),
            ("pad_side", self.pad_side),
        ] {
            if !(v.is_finite() && (0.0..=10.0).contains(&v)) {
                return Err((key, format!("{v} is not a fraction in [0, 10]")));
            }
        }
        let s = self.keypoint_min_score;
        if !(s.is_finite() && s >= 0.0) {
            return Err((
                "keypoint_min_score",
                format!("{s} is not a finite non-negative score"),
            ));
        }
        Ok(())
    }
}

/// A stream of frames in increasing frame order, one `Frame` per time step,
/// `views.len() == cameras.len()`. After the first `Err` the stream ends.
pub type FrameStream = Box<dyn Iterator<Item = Result<Frame>> + Send>;

/// Opens detections in `format` for `cameras` (in calibration order).
///
/// - `MotChallenge`: `paths` is one file per camera, in camera order.
/// - `OpenPose`: `paths` is one folder per camera, in camera order.
/// - `Jsonl`: `paths` is exactly one file (`-` for stdin); cameras are
///   matched by name.
///
/// Errors about the whole input (wrong number of paths, missing files, an
/// empty sequence) come from this call; errors inside a frame come from the
/// stream when that frame is reached.
pub fn open_detections(
    format: DetectionFormat,
    paths: &[PathBuf],
    cameras: &[Camera],
    opts: &ReadOptions,
) -> Result<FrameStream> {
    if let Err((key, message)) = opts.validate() {
        return Err(Error::config("<read options>", key, message));
    }
    if cameras.is_empty() {
        return Err(Error::input(
            first_path(paths),
            None,
            "no cameras given: detections need a calibration",
        ));
    }
    match format {
        DetectionFormat::MotChallenge => motchallenge::open(paths, cameras),
        DetectionFormat::OpenPose => openpose::open(paths, cameras, opts),
        DetectionFormat::Jsonl => jsonl::open(paths, cameras),
        DetectionFormat::AlphaPose => alphapose::open(paths, cameras, opts),
        DetectionFormat::MmPose => mmpose::open(paths, cameras, opts),
        DetectionFormat::EasyMocap => easymocap::open(paths, cameras, opts),
    }
}

/// One camera's detections grouped by frame number.
pub(crate) type ByFrame = std::collections::BTreeMap<i64, Vec<Detection>>;

/// A stream over the union of the frame numbers of whole-file readers, in
/// which every camera is on (these formats cannot say "camera off": a frame
/// without entries is a frame in which the detector found nobody).
pub(crate) fn grouped_stream(mut per_camera: Vec<ByFrame>) -> FrameStream {
    let mut numbers: Vec<i64> = per_camera.iter().flat_map(|m| m.keys().copied()).collect();
    numbers.sort_unstable();
    numbers.dedup();
    Box::new(numbers.into_iter().map(move |number| {
        let views = per_camera
            .iter_mut()
            .map(|m| Some(m.remove(&number).unwrap_or_default()))
            .collect();
        Ok(Frame { number, views })
    }))
}

/// The last run of decimal digits in `name` (without its extension):
/// `None` when it has none, `Some(Err)` when it overflows.
pub(crate) fn last_digits(name: &str) -> Option<std::result::Result<i64, String>> {
    let stem = match name.rfind('.') {
        Some(i) if i > 0 => &name[..i],
        _ => name,
    };
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    Some(
        stem[start..end]
            .parse::<i64>()
            .map_err(|_| format!("frame number `{}` is too large", &stem[start..end])),
    )
}

/// The path an error about a list of input paths is reported against: the
/// first one, or `-` (standard input) when the list is empty.
pub(crate) fn first_path(paths: &[PathBuf]) -> &Path {
    paths.first().map_or(Path::new("-"), PathBuf::as_path)
}

/// Adds the configured offset to a frame number, failing on overflow.
pub(crate) fn offset_frame(number: i64, opts: &ReadOptions) -> std::result::Result<i64, String> {
    number.checked_add(opts.frame_offset).ok_or_else(|| {
        format!(
            "frame {number} + frame_offset {} overflows",
            opts.frame_offset
        )
    })
}

/// Checks `[x, y, score]` keypoints for finiteness and the sequence-wide
/// count; `first` remembers the first count and where it came from.
pub(crate) fn check_keypoints(
    kps: &[[f64; 3]],
    first: &mut Option<(usize, String)>,
    here: &str,
) -> std::result::Result<(), String> {
    if let Some(j) = kps.iter().position(|k| !k.iter().all(|v| v.is_finite())) {
        return Err(format!("keypoint {j} is not finite"));
    }
    match first {
        None => *first = Some((kps.len(), here.to_string())),
        Some((k, at)) if *k != kps.len() => {
            return Err(format!(
            "has {} keypoints, but {at} has {k}: the count must be the same for the whole sequence",
            kps.len()
        ))
        }
        Some(_) => {}
    }
    Ok(())
}

/// Checks that one path was given per camera, naming both counts.
pub(crate) fn check_one_path_per_camera(
    paths: &[PathBuf],
    cameras: &[Camera],
    what: &str,
) -> Result<()> {
    if paths.len() == cameras.len() {
        return Ok(());
    }
    let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
    Err(Error::input(
        first_path(paths),
        None,
        format!(
            "{} {what} given for {} cameras ({}): give one per camera, in calibration order",
            paths.len(),
            cameras.len(),
            names.join(", ")
        ),
    ))
}

/// Validates a box `[left, top, width, height]`; the message names `field`.
pub(crate) fn check_box(b: &[f64; 4], field: &str) -> std::result::Result<(), String> {
    if let Some(i) = b.iter().position(|v| !v.is_finite()) {
        let part = ["left", "top", "width", "height"][i];
        return Err(format!("{field}: {part} is {} (not finite)", b[i]));
    }
    if b[2] <= 0.0 || b[3] <= 0.0 {
        return Err(format!(
            "{field}: width {} and height {} must both be positive",
            b[2], b[3]
        ));
    }
    Ok(())
}

/// Reads a whole text file; missing files are I/O errors, bad UTF-8 is input.
pub(crate) fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|e| {
        Error::input(
            path,
            None,
            format!(
                "not UTF-8 text (bad byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Turns a serde_json error into an input error at its line, prefixed with
/// `context` (what was being read) so the user knows which field is wrong.
pub(crate) fn json_error(path: &Path, context: &str, e: &serde_json::Error) -> Error {
    let line = (e.line() > 0).then_some(e.line());
    Error::input(path, line, json_message(context, e))
}

/// The message of a serde_json error without its " at line L column C"
/// suffix (the line goes into the error's own slot), keeping the column.
pub(crate) fn json_message(context: &str, e: &serde_json::Error) -> String {
    let text = e.to_string();
    let text = match text.rfind(" at line ") {
        Some(i) => &text[..i],
        None => text.as_str(),
    };
    if context.is_empty() {
        format!("{text} (column {})", e.column())
    } else {
        format!("{context}: {text} (column {})", e.column())
    }
}

/// Helpers shared by the unit tests of the readers.
#[cfg(test)]
pub(crate) mod testutil {
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicUsize, Ordering};

    static COUNTER: AtomicUsize = AtomicUsize::new(0);

    /// A fresh empty folder under the system temp folder.
    pub fn temp_dir(tag: &str) -> PathBuf {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let dir =
            std::env::temp_dir().join(format!("track-io-unit-{}-{tag}-{n}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Writes `text` to `name` in a fresh temp folder and returns its path.
    pub fn temp_file(name: &str, text: &str) -> PathBuf {
        let path = temp_dir(name).join(name);
        std::fs::write(&path, text).unwrap();
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_round_trip() {
        for f in DetectionFormat::ALL {
            assert_eq!(f.to_string().parse::<DetectionFormat>(), Ok(f));
            let json = serde_json::to_string(&f).unwrap();
            assert_eq!(json, format!("\"{}\"", f.name()));
            assert_eq!(serde_json::from_str::<DetectionFormat>(&json).unwrap(), f);
        }
        assert!("MOT".parse::<DetectionFormat>().is_err());
    }

    #[test]
    fn default_options_are_valid_and_bad_ones_are_named() {
        assert!(ReadOptions::default().validate().is_ok());
        let bad = ReadOptions {
            pad_side: f64::NAN,
            ..ReadOptions::default()
        };
        assert_eq!(bad.validate().unwrap_err().0, "pad_side");
        let bad = ReadOptions {
            keypoint_min_score: -1.0,
            ..ReadOptions::default()
        };
        assert_eq!(bad.validate().unwrap_err().0, "keypoint_min_score");
    }

    #[test]
    fn options_deserialise_with_defaults_and_reject_unknown_keys() {
        let o: ReadOptions = toml::from_str("min_keypoints = 3").unwrap();
        assert_eq!(o.min_keypoints, 3);
        assert_eq!(o.pad_top, ReadOptions::default().pad_top);
        assert!(toml::from_str::<ReadOptions>("pad_tpo = 0.2").is_err());
    }

    #[test]
    fn boxes_are_checked() {
        assert!(check_box(&[-5.0, 0.0, 1.0, 1.0], "box").is_ok());
        assert!(check_box(&[0.0, 0.0, 0.0, 1.0], "box").is_err());
        assert!(check_box(&[0.0, 0.0, 1.0, -1.0], "box").is_err());
        let e = check_box(&[0.0, f64::INFINITY, 1.0, 1.0], "box").unwrap_err();
        assert!(e.contains("top"), "{e}");
    }
}
