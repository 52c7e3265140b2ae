//! EasyMocap 2D annotations: one folder per camera (`annots/<camera>/`), one
//! file per frame `<frame:06d>.json`:
//! `{"filename", "height", "width", "annots": [{"personID", "bbox": [l, t,
//! r, b, conf], "keypoints": [[x, y, c], ...]}]}`.
//!
//! - Frame number: the last run of digits in the file name (`000300.json`
//!   -> 300), plus [`ReadOptions::frame_offset`]. Other files are ignored;
//!   two files with one number in a folder are an error.
//! - Frames: the union over the folders; a camera without the file of a
//!   frame is off (`None`), a file with an empty `annots` saw nobody.
//! - Box: corners `l, t, r, b` -> `[l, t, r - l, b - t]`; score: `conf`
//!   (the fifth entry), else the mean keypoint score. EasyMocap writes a
//!   zero-size box for people it only has keypoints of: those take the
//!   padded keypoint extent, as for OpenPose.
//! - `keypoints` is optional; its count must be the same for the sequence.
//!
//! Files are parsed only when their frame is reached (the stream holds file
//! names only). Unknown keys are ignored.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::openpose::person_detection;
use super::{
    check_box, check_keypoints, check_one_path_per_camera, json_error, last_digits, offset_frame,
    read_text, FrameStream, ReadOptions,
};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::frame::{Detection, Frame};

#[derive(Deserialize)]
struct RawFile {
    annots: Vec<RawAnnot>,
}

#[derive(Deserialize)]
struct RawAnnot {
    bbox: Option<Vec<f64>>,
    #[serde(default)]
    keypoints: Vec<Vec<f64>>,
}

/// Opens one EasyMocap annotation folder per camera.
pub fn open(paths: &[PathBuf], cameras: &[Camera], opts: &ReadOptions) -> Result<FrameStream> {
    check_one_path_per_camera(paths, cameras, "EasyMocap annotation folders")?;
    let mut files = Vec::with_capacity(paths.len());
    for dir in paths {
        files.push(list_numbered(
            dir,
            ".json",
            opts,
            "EasyMocap annots/<camera>",
        )?);
    }
    let opts = opts.clone();
    let mut first_k = None;
    Ok(folder_stream(files, move |path| {
        read_frame_file(path, &opts, &mut first_k)
    }))
}

/// Lists the files ending in `suffix` of one folder by frame number (last
/// digits of the name plus the offset); `what` says what the folder should
/// be, for the error when it is empty.
pub(crate) fn list_numbered(
    dir: &Path,
    suffix: &str,
    opts: &ReadOptions,
    what: &str,
) -> Result<BTreeMap<i64, PathBuf>> {
    if !dir.is_dir() {
        if !dir.exists() {
            return Err(Error::io(
                dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such folder"),
            ));
        }
        return Err(Error::input(
            dir,
            None,
            format!("is not a folder: expected a {what} folder"),
        ));
    }
    let mut files = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let Some(name) = entry.file_name().to_str().map(str::to_owned) else {
            continue;
        };
        if !name.ends_with(suffix) || name.starts_with('.') {
            continue;
        }
        let path = entry.path();
        let number = last_digits(&name)
            .ok_or_else(|| {
                Error::input(&path, None, "no frame number: expected digits in the name")
            })?
            .and_then(|n| offset_frame(n, opts))
            .map_err(|m| Error::input(&path, None, m))?;
        if let Some(other) = files.insert(number, path.clone()) {
            return Err(Error::input(
                &path,
                None,
                format!(
                    "frame {number} is also given by {}: one file per frame and camera",
                    other.display()
                ),
            ));
        }
    }
    if files.is_empty() {
        return Err(Error::input(
            dir,
            None,
            format!("no *{suffix} files in this folder (expected a {what} folder)"),
        ));
    }
    Ok(files)
}

/// A lazy stream over per-frame files, one map per camera: a camera without
/// a file for a frame is off. `read` parses one file.
pub(crate) fn folder_stream<F>(files: Vec<BTreeMap<i64, PathBuf>>, mut read: F) -> FrameStream
where
    F: FnMut(&Path) -> Result<Vec<Detection>> + Send + 'static,
{
    let mut numbers: Vec<i64> = files.iter().flat_map(|m| m.keys().copied()).collect();
    numbers.sort_unstable();
    numbers.dedup();
    let mut files = files;
    let mut numbers = numbers.into_iter();
    let mut failed = false;
    Box::new(std::iter::from_fn(move || {
        if failed {
            return None;
        }
        let number = numbers.next()?;
        let mut views = Vec::with_capacity(files.len());
        for m in files.iter_mut() {
            let view = match m.remove(&number) {
                None => None,
                Some(path) => match read(&path) {
                    Ok(d) => Some(d),
                    Err(e) => {
                        failed = true;
                        return Some(Err(e));
                    }
                },
            };
            views.push(view);
        }
        Some(Ok(Frame { number, views }))
    }))
}

/// Parses one annotation file.
fn read_frame_file(
    path: &Path,
    opts: &ReadOptions,
    first_k: &mut Option<(usize, String)>,
) -> Result<Vec<Detection>> {
    let text = read_text(path)?;
    let raw: RawFile =
        serde_json::from_str(&text).map_err(|e| json_error(path, "EasyMocap annots", &e))?;
    let mut dets = Vec::with_capacity(raw.annots.len());
    for (i, a) in raw.annots.into_iter().enumerate() {
        let at = |m: String| Error::input(path, None, format!("annots[{i}]: {m}"));
        let mut kps = Vec::with_capacity(a.keypoints.len());
        for (j, k) in a.keypoints.iter().enumerate() {
            let &[x, y, c] = k.as_slice() else {
                return Err(at(format!(
                    "`keypoints`[{j}] has {} values, expected [x, y, c]",
                    k.len()
                )));
            };
            kps.push([x, y, c]);
        }
        if !kps.is_empty() {
            check_keypoints(&kps, first_k, &path.display().to_string())
                .map_err(|m| at(format!("`keypoints` {m}")))?;
        }
        let mean_kp = || kps.iter().map(|k| k[2]).sum::<f64>() / kps.len().max(1) as f64;
        let det = match a.bbox {
            Some(b) => {
                let (l, t, r, bo, conf) = match *b.as_slice() {
                    [l, t, r, bo] => (l, t, r, bo, None),
                    [l, t, r, bo, c] => (l, t, r, bo, Some(c)),
                    _ => {
                        return Err(at(format!(
                            "`bbox` has {} values, expected [left, top, right, bottom, conf]",
                            b.len()
                        )))
                    }
                };
                let bbox = [l, t, r - l, bo - t];
                if bbox.iter().all(|v| v.is_finite()) && (bbox[2] <= 0.0 || bbox[3] <= 0.0) {
                    person_detection(kps, opts)
                } else {
                    check_box(&bbox, "`bbox`").map_err(at)?;
                    let score = conf.unwrap_or_else(mean_kp);
                    if !score.is_finite() {
                        return Err(at(format!("`bbox` confidence is {score}")));
                    }
                    Some(Detection {
                        bbox,
                        score,
                        keypoints: kps,
                    })
                }
            }
            None if !kps.is_empty() => person_detection(kps, opts),
            None => return Err(at("has neither `bbox` nor `keypoints`".into())),
        };
        dets.extend(det);
    }
    Ok(dets)
}
