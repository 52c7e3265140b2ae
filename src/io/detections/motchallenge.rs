//! MOTChallenge `det.txt` boxes: one file per camera, in camera order.
//!
//! Rows are `frame,id,left,top,width,height,score,...`: at least 7
//! comma-separated columns, frame numbers 1-based (negative ones are
//! rejected), pixels; the id and any extra columns are ignored. Rows may come
//! in any order. All rows are kept whatever their score: filtering is the
//! tracker's job.
//!
//! The stream of [`open`] covers every frame from the smallest to the largest
//! frame number found in any file. In this format a camera that has no row
//! for a frame saw nobody, so every view is `Some`. [`open_sparse`] gives
//! only the frames that have a row in some file: a frame number missing
//! between two of them is a frame in which every camera saw nobody, which a
//! consumer can fill in as far as it needs (the batch pipeline stops once the
//! tracker is idle, so a gap of 10^15 frames costs nothing). Files are read
//! whole up front: they hold at most a few thousand rows.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::io::detections::common::{
    check_box, check_one_path_per_camera, grouped_stream, FrameStream,
};
use crate::io::files::{first_path, read_text};
use crate::model::camera::Camera;
use crate::model::frame::Detection;

/// One camera's detections grouped by frame number.
type ByFrame = BTreeMap<i64, Vec<Detection>>;

/// Opens one MOTChallenge file per camera, every frame number from the first
/// to the last (see the module documentation).
pub fn open(paths: &[PathBuf], cameras: &[Camera]) -> Result<FrameStream> {
    let mut per_camera = read_all(paths, cameras)?;
    let first = per_camera
        .iter()
        .filter_map(|m| m.keys().next())
        .min()
        .copied();
    let last = per_camera
        .iter()
        .filter_map(|m| m.keys().next_back())
        .max()
        .copied();
    let (Some(first), Some(last)) = (first, last) else {
        return Err(empty_sequence(paths));
    };
    Ok(Box::new((first..=last).map(move |number| {
        let views = per_camera
            .iter_mut()
            .map(|m| Some(m.remove(&number).unwrap_or_default()))
            .collect();
        Ok(crate::model::frame::Frame { number, views })
    })))
}

/// Opens one MOTChallenge file per camera: only the frames with a row in
/// some file (see the module documentation).
pub fn open_sparse(paths: &[PathBuf], cameras: &[Camera]) -> Result<FrameStream> {
    let per_camera = read_all(paths, cameras)?;
    if per_camera.iter().all(ByFrame::is_empty) {
        return Err(empty_sequence(paths));
    }
    Ok(grouped_stream(per_camera))
}

/// Every camera's file, grouped by frame.
fn read_all(paths: &[PathBuf], cameras: &[Camera]) -> Result<Vec<ByFrame>> {
    check_one_path_per_camera(paths, cameras, "MOTChallenge files")?;
    paths.iter().map(|p| read_file(p)).collect()
}

/// The error for files without a single row.
fn empty_sequence(paths: &[PathBuf]) -> Error {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    Error::input(
        first_path(paths),
        None,
        format!(
            "empty sequence: no detection rows in any of {}",
            names.join(", ")
        ),
    )
}

/// Reads one file into detections grouped by frame, keeping file order
/// within a frame.
fn read_file(path: &Path) -> Result<ByFrame> {
    let text = read_text(path)?;
    let mut by_frame = ByFrame::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let (frame, det) = parse_row(line).map_err(|msg| Error::input(path, Some(line_no), msg))?;
        by_frame.entry(frame).or_default().push(det);
    }
    Ok(by_frame)
}

/// Column names, for error messages.
const COLUMNS: [&str; 7] = ["frame", "id", "left", "top", "width", "height", "score"];

/// Parses one non-empty row into its frame number and detection.
fn parse_row(line: &str) -> std::result::Result<(i64, Detection), String> {
    let fields: Vec<&str> = line.split(',').map(str::trim).collect();
    if fields.len() < COLUMNS.len() {
        return Err(format!(
            "{} columns, expected at least 7: {}",
            fields.len(),
            COLUMNS.join(",")
        ));
    }
    let mut v = [0.0f64; 7];
    for (k, slot) in v.iter_mut().enumerate() {
        // The id column is ignored, whatever it holds.
        if k == 1 {
            continue;
        }
        let text = fields.get(k).copied().unwrap_or("");
        let x: f64 = text.parse().map_err(|_| {
            format!(
                "column {} `{}`: `{text}` is not a number",
                k + 1,
                COLUMNS[k]
            )
        })?;
        if !x.is_finite() {
            return Err(format!(
                "column {} `{}` is {x} (not finite)",
                k + 1,
                COLUMNS[k]
            ));
        }
        *slot = x;
    }
    // Some tools write frame numbers as `12.0`; accept any integral value.
    let frame = v[0];
    if frame.fract() != 0.0 || frame.abs() > 1e15 {
        return Err(format!("column 1 `frame`: {frame} is not a frame number"));
    }
    if frame < 0.0 {
        return Err(format!(
            "column 1 `frame`: {frame} is negative (frames are 1-based)"
        ));
    }
    let bbox = [v[2], v[3], v[4], v[5]];
    check_box(&bbox, "box")?;
    Ok((
        frame as i64,
        Detection {
            bbox,
            score: v[6],
            keypoints: Vec::new(),
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::files::testutil::temp_file;
    use nalgebra::Matrix3x4;

    fn cams(n: usize) -> Vec<Camera> {
        let p = Matrix3x4::new(
            100.0, 0.0, 50.0, 0.0, 0.0, 100.0, 40.0, 0.0, 0.0, 0.0, 1.0, 5.0,
        );
        (0..n)
            .map(|i| Camera::from_projection(&format!("c{i}"), 100.0, 80.0, p).unwrap())
            .collect()
    }

    #[test]
    fn rows_are_grouped_and_gaps_filled() {
        let a = temp_file(
            "a.txt",
            "3,-1,1,2,3,4,0.5,-1,-1,-1\n1,-1,5,6,7,8,0.1\n\n3,7,0,0,1,1,0.9\n",
        );
        let b = temp_file("b.txt", "5, -1, 1, 1, 2, 2, 0.3\n");
        let frames: Vec<crate::model::frame::Frame> = open(&[a, b], &cams(2))
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
        assert_eq!(
            frames.iter().map(|f| f.number).collect::<Vec<_>>(),
            [1, 2, 3, 4, 5]
        );
        assert_eq!(
            frames[0].views[0].as_ref().unwrap()[0].bbox,
            [5.0, 6.0, 7.0, 8.0]
        );
        assert_eq!(frames[1].views, vec![Some(vec![]), Some(vec![])]);
        let f3 = frames[2].views[0].as_ref().unwrap();
        assert_eq!(f3.len(), 2);
        assert_eq!(f3[0].score, 0.5);
        assert_eq!(f3[1].score, 0.9);
        assert_eq!(
            frames[4].views[1].as_ref().unwrap()[0].bbox,
            [1.0, 1.0, 2.0, 2.0]
        );
    }

    #[test]
    fn bad_rows_name_file_line_and_column() {
        for (row, needle) in [
            ("1,-1,1,2,3,4", "7"),
            ("1,-1,1,2,0,4,0.5", "width"),
            ("1,-1,1,2,3,-4,0.5", "height"),
            ("1,-1,nan,2,3,4,0.5", "left"),
            ("1,-1,1,2,3,4,x", "score"),
            ("1.5,-1,1,2,3,4,0.5", "frame"),
            ("-2,-1,1,2,3,4,0.5", "negative"),
        ] {
            let path = temp_file("bad.txt", &format!("1,-1,1,2,3,4,0.5\n{row}\n"));
            let e = open(&[path], &cams(1)).err().expect(row);
            let msg = e.to_string();
            assert_eq!(e.exit_code(), 2);
            assert!(
                msg.contains("bad.txt:2:") && msg.contains(needle),
                "{row}: {msg}"
            );
        }
    }

    #[test]
    fn wrong_file_count_and_empty_sequence_are_errors() {
        let a = temp_file("a.txt", "");
        let msg = open(std::slice::from_ref(&a), &cams(2))
            .err()
            .unwrap()
            .to_string();
        assert!(
            msg.contains("1 MOTChallenge files given for 2 cameras"),
            "{msg}"
        );
        let msg = open(&[a], &cams(1)).err().unwrap().to_string();
        assert!(msg.contains("empty sequence"), "{msg}");
    }
}
