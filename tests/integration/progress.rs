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
