//! The progress bar's ETA needs the frame total up front: readers that know
//! it report it through `size_hint`, the streaming reader does not.

use std::io::Cursor;
use std::path::{Path, PathBuf};
use track::app::progress::known_length;
use track::io::{self, DetectionFormat, ReadOptions};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/io")
        .join(rel)
}

#[test]
fn readers_that_know_their_length_report_it() {
    let cams = io::load_cameras(&fixture("cameras.json")).unwrap();
    let opts = ReadOptions::default();
    // Frames 1..=5 over both MOTChallenge files.
    let mot = io::open_detections(
        DetectionFormat::MotChallenge,
        &[fixture("mot/A.txt"), fixture("mot/B.txt")],
        &cams,
        &opts,
    )
    .unwrap();
    assert_eq!(known_length(&mot), Some(5));
    assert_eq!(mot.count(), 5);
    // OpenPose files for frames 10, 11, 12.
    let mut op = io::open_detections(
        DetectionFormat::OpenPose,
        &[fixture("openpose/good/A"), fixture("openpose/good/B")],
        &cams,
        &opts,
    )
    .unwrap();
    assert_eq!(known_length(&op), Some(3));
    op.next();
    assert_eq!(known_length(&op), Some(2));
    let text = std::fs::read(fixture("native.jsonl")).unwrap();
    let jsonl = io::frames_from_reader(Cursor::new(text), Path::new("<test>"), &cams);
    assert_eq!(known_length(&jsonl), None);
}

/// Every reader of a whole recording knows its frame count (the progress
/// line shows the total and an ETA); JSON Lines only when it is a file.
#[test]
fn every_file_reader_reports_an_exact_length() {
    let cams = io::load_cameras(&fixture("cameras.json")).unwrap();
    let formats = |rel: &str| {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/formats")
            .join(rel)
    };
    let cases = [
        (
            DetectionFormat::AlphaPose,
            ["alphapose_A.json", "alphapose_B.json"],
            3,
        ),
        (
            DetectionFormat::MmPose,
            ["mmpose_A.json", "mmpose_B.json"],
            2,
        ),
        (
            DetectionFormat::EasyMocap,
            ["easymocap/A", "easymocap/B"],
            2,
        ),
    ];
    for (format, paths, n) in cases {
        let paths = paths.map(formats);
        let mut frames =
            io::open_detections(format, &paths, &cams, &ReadOptions::default()).unwrap();
        assert_eq!(known_length(&frames), Some(n), "{format}");
        frames.next();
        assert_eq!(frames.size_hint(), (n - 1, Some(n - 1)), "{format}");
        assert_eq!(frames.count(), n - 1, "{format}");
    }
    // An MMPose folder of per-image files (the easymocap fixture's layout
    // is not MMPose's, so make one).
    let dir = std::env::temp_dir().join(format!("track-progress-{}", std::process::id()));
    for (cam, frames) in [("A", [1, 2, 3]), ("B", [2, 3, 4])] {
        std::fs::create_dir_all(dir.join(cam)).unwrap();
        for f in frames {
            std::fs::write(dir.join(cam).join(format!("{f:06}.json")), "[]").unwrap();
        }
    }
    let mm = io::open_detections(
        DetectionFormat::MmPose,
        &[dir.join("A"), dir.join("B")],
        &cams,
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(known_length(&mm), Some(4));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_jsonl_file_is_counted_but_a_stream_is_not() {
    let cams = io::load_cameras(&fixture("cameras.json")).unwrap();
    let path = fixture("native.jsonl");
    let expected = io::open_detections(
        DetectionFormat::Jsonl,
        std::slice::from_ref(&path),
        &cams,
        &ReadOptions::default(),
    )
    .unwrap()
    .count();
    let mut frames = io::open_detections(
        DetectionFormat::Jsonl,
        &[path],
        &cams,
        &ReadOptions::default(),
    )
    .unwrap();
    assert!(expected > 1);
    assert_eq!(known_length(&frames), Some(expected));
    frames.next().unwrap().unwrap();
    assert_eq!(frames.size_hint(), (expected - 1, Some(expected - 1)));
}
