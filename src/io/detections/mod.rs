//! Detection readers: every format becomes one stream of
//! [`Frame`]s with one
//! view per camera in calibration order ([`open_detections`]).
//!
//! - [`motchallenge`]: MOTChallenge `det.txt` boxes, one file per camera.
//! - [`deepsort`]: deep_sort `.npy` boxes with appearance embeddings, one
//!   file per camera.
//! - [`openpose`]: OpenPose `*_keypoints.json`, one folder per camera.
//! - [`alphapose`]: AlphaPose `alphapose-results.json`, one file per camera.
//! - [`mmpose`]: MMPose / RTMPose prediction JSON, one file or folder per camera.
//! - [`easymocap`]: EasyMocap `annots/<camera>/<frame>.json`, one folder per camera.
//! - [`jsonl`]: the native line-per-camera-frame format (files and stdin),
//!   and its writer.
//! - [`memory`]: detections handed over in memory frame by frame, checked
//!   as the native format checks them (the Python package).
//!
//! [`common`] holds what they share (options, frame numbering, checks).

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use std::collections::HashMap;

use crate::error::{printable, Error, Result, MAX_ECHO};
use crate::io::files::first_path;
use crate::model::camera::Camera;
use crate::model::frame::{Detection, Frame, MAX_FRAME_NUMBER};

pub mod alphapose;
pub mod common;
pub mod deepsort;
pub mod easymocap;
pub mod jsonl;
pub mod memory;
pub mod mmpose;
pub mod motchallenge;
pub mod openpose;

pub use common::{FrameRule, FrameStream, ReadOptions};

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
    /// deep_sort `.npy` boxes with appearance embeddings, one file per camera.
    DeepSort,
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
            DetectionFormat::DeepSort => "deepsort",
        }
    }

    /// Every format, in the order they are listed to users.
    pub const ALL: [DetectionFormat; 7] = [
        DetectionFormat::MotChallenge,
        DetectionFormat::OpenPose,
        DetectionFormat::Jsonl,
        DetectionFormat::AlphaPose,
        DetectionFormat::MmPose,
        DetectionFormat::EasyMocap,
        DetectionFormat::DeepSort,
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
                crate::error::hints::unknown_name("detection format", s, &names)
            })
    }
}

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
    check_open(paths, cameras, opts)?;
    let frames = match format {
        DetectionFormat::MotChallenge => motchallenge::open(paths, cameras),
        DetectionFormat::OpenPose => openpose::open(paths, cameras, opts),
        DetectionFormat::Jsonl => jsonl::open(paths, cameras),
        DetectionFormat::AlphaPose => alphapose::open(paths, cameras, opts),
        DetectionFormat::MmPose => mmpose::open(paths, cameras, opts),
        DetectionFormat::EasyMocap => easymocap::open(paths, cameras, opts),
        DetectionFormat::DeepSort => deepsort::open(paths, cameras),
    }?;
    Ok(check_frames(frames, first_path(paths), cameras))
}

/// The checks every reader needs: valid options, some cameras.
fn check_open(paths: &[PathBuf], cameras: &[Camera], opts: &ReadOptions) -> Result<()> {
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
    Ok(())
}

/// Like [`open_detections`], but where
/// [`DetectionFormat::gaps_are_empty`] the stream may skip frame numbers in
/// which no camera has a detection; the consumer fills them in as far as it
/// needs to ([`open_detections`] fills them all).
pub fn open_sparse(
    format: DetectionFormat,
    paths: &[PathBuf],
    cameras: &[Camera],
    opts: &ReadOptions,
) -> Result<FrameStream> {
    let frames = match format {
        DetectionFormat::MotChallenge => {
            check_open(paths, cameras, opts)?;
            motchallenge::open_sparse(paths, cameras)?
        }
        DetectionFormat::DeepSort => {
            check_open(paths, cameras, opts)?;
            deepsort::open_sparse(paths, cameras)?
        }
        _ => return open_detections(format, paths, cameras, opts),
    };
    Ok(check_frames(frames, first_path(paths), cameras))
}

/// Frames in a row in which two cameras' detections are identical before
/// the input is refused: distinct cameras never see the same boxes, a file
/// copied for two cameras always does.
const IDENTICAL_FRAMES: usize = 3;

/// `frames` (named `source` in errors) with the checks every format needs,
/// applied by [`open_detections`] and [`open_sparse`] and by `track
/// stream`: frame numbers within
/// [`MAX_FRAME_NUMBER`], no detection given twice in one view (repeated
/// rows), and no two cameras with identical detections in
/// `IDENTICAL_FRAMES` (3) frames in a row (one file given for two cameras).
pub fn check_frames(frames: FrameStream, source: &Path, cameras: &[Camera]) -> FrameStream {
    Box::new(Checked {
        inner: frames,
        names: cameras.iter().map(|c| c.name.clone()).collect(),
        source: source.to_path_buf(),
        runs: HashMap::new(),
        failed: false,
    })
}

/// The stream of [`check_frames`]; its length is its input's (the
/// progress line needs it).
struct Checked {
    inner: FrameStream,
    names: Vec<String>,
    source: PathBuf,
    runs: HashMap<(usize, usize), usize>,
    failed: bool,
}

impl Iterator for Checked {
    type Item = Result<Frame>;

    fn next(&mut self) -> Option<Result<Frame>> {
        if self.failed {
            return None;
        }
        let result = self.inner.next()?.and_then(|f| {
            check_frame(&f, &self.names, &mut self.runs)
                .map_err(|m| Error::input(&self.source, None, m))
                .map(|()| f)
        });
        self.failed = result.is_err();
        Some(result)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        self.inner.size_hint()
    }
}

/// The checks of [`check_frames`] on one frame; `runs` holds the pairs of
/// cameras identical in the frames before, with the length of their run.
fn check_frame(
    frame: &Frame,
    names: &[String],
    runs: &mut HashMap<(usize, usize), usize>,
) -> std::result::Result<(), String> {
    let name = |c: usize| printable(&names[c], MAX_ECHO);
    if frame.number.unsigned_abs() > MAX_FRAME_NUMBER.unsigned_abs() {
        return Err(format!(
            "frame {} is beyond the frame numbers `track` takes (at most 10^15 either side of 0)",
            frame.number
        ));
    }
    // Views by a hash of their boxes, so the cross-camera comparison costs
    // the number of cameras, not its square.
    let mut by_hash: HashMap<u64, Vec<usize>> = HashMap::new();
    for (c, view) in frame.views.iter().enumerate() {
        let Some(dets) = view.as_ref().filter(|d| !d.is_empty()) else {
            continue;
        };
        if let Some((a, b)) = motchallenge::repeated(dets) {
            return Err(format!(
                "frame {}, camera `{}`: detections {a} and {b} have the same box and score (a detector never gives one box twice: rows repeated?)",
                frame.number,
                name(c)
            ));
        }
        by_hash.entry(view_hash(dets)).or_default().push(c);
    }
    let mut now = HashMap::new();
    for group in by_hash.values().filter(|g| g.len() > 1) {
        for (i, &a) in group.iter().enumerate() {
            for &b in &group[i + 1..] {
                if frame.views[a] != frame.views[b] {
                    continue;
                }
                let run = runs.get(&(a, b)).copied().unwrap_or(0) + 1;
                if run >= IDENTICAL_FRAMES {
                    return Err(format!(
                        "cameras `{}` and `{}` have identical detections in frames {} to {}: is one file given for both?",
                        name(a),
                        name(b),
                        frame.number - run as i64 + 1,
                        frame.number
                    ));
                }
                now.insert((a, b), run);
            }
        }
    }
    *runs = now;
    Ok(())
}

/// A hash of a view's boxes and scores.
fn view_hash(dets: &[Detection]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for d in dets {
        d.bbox.map(f64::to_bits).hash(&mut h);
        d.score.to_bits().hash(&mut h);
    }
    h.finish()
}

impl DetectionFormat {
    /// Whether a frame number this format does not list is a frame in which
    /// every camera saw nobody (MOTChallenge, deep_sort), so that a stream of
    /// [`open_sparse`] may leave it out; other formats list every frame
    /// they have.
    pub fn gaps_are_empty(self) -> bool {
        matches!(
            self,
            DetectionFormat::MotChallenge | DetectionFormat::DeepSort
        )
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
}
