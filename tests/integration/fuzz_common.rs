//! What the fuzz tests (`tests/integration/fuzz.rs`) and the regression corpus
//! (`tests/fuzz_regressions.rs`) share: the seeds, the mutations, and one
//! function per reader that feeds it a file's bytes.
//!
//! Readers are fed through files (not strings) so that the whole path a user
//! hits is covered, including UTF-8 decoding of the raw bytes.
#![allow(dead_code)]

use std::io::Cursor;
use std::path::{Path, PathBuf};

use track::app::config::Config;
use track::eval::{mot, pose};
use track::io::{self, DetectionFormat, ReadOptions};
use track::{Camera, Error, Result};

/// Every reader under test; the name is also the corpus folder under
/// `tests/data/fuzz/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reader {
    /// `io::load_cameras`.
    Cameras,
    /// MOTChallenge `det.txt` (camera A's file).
    MotChallenge,
    /// One OpenPose keypoint file (camera A, frame 10).
    OpenPose,
    /// Native JSON Lines through `io::frames_from_reader`.
    Jsonl,
    /// A TOML config through `Config::load`.
    Config,
    /// `eval::mot::read_boxes` (MOT world layout or our tracks CSV).
    Boxes,
    /// `eval::pose::read_poses` (ground truth or estimates).
    Poses,
}

impl Reader {
    /// All readers.
    pub const ALL: [Reader; 7] = [
        Reader::Cameras,
        Reader::MotChallenge,
        Reader::OpenPose,
        Reader::Jsonl,
        Reader::Config,
        Reader::Boxes,
        Reader::Poses,
    ];

    /// Folder name of the corpus.
    pub fn name(self) -> &'static str {
        match self {
            Reader::Cameras => "cameras",
            Reader::MotChallenge => "motchallenge",
            Reader::OpenPose => "openpose",
            Reader::Jsonl => "jsonl",
            Reader::Config => "config",
            Reader::Boxes => "boxes",
            Reader::Poses => "poses",
        }
    }

    /// Valid small files that the mutations start from.
    pub fn seeds(self) -> Vec<&'static str> {
        match self {
            Reader::Cameras => vec![include_str!("../data/io/cameras.json")],
            Reader::MotChallenge => vec![include_str!("../data/io/mot/A.txt"), MOT_B],
            Reader::OpenPose => vec![include_str!(
                "../data/io/openpose/good/A/000010_keypoints.json"
            )],
            Reader::Jsonl => vec![include_str!("../data/io/native.jsonl")],
            Reader::Config => vec![CONFIG_FILES, include_str!("../../configs/demo.toml")],
            Reader::Boxes => vec![BOXES_MOT, BOXES_CSV],
            Reader::Poses => vec![POSES_GT, POSES_EST],
        }
    }
}

/// Camera B's MOTChallenge file, left intact while A's is mutated.
const MOT_B: &str = include_str!("../data/io/mot/B.txt");

const CONFIG_FILES: &str = r#"
[cameras]
file = "cameras.json"

[detections]
format = "motchallenge"
paths = ["a.txt", "b.txt"]
min_score = 0.5

[output]
tracks = "out/tracks.csv"

[area]
x = [0.0, 4.0]
y = [0.0, 4.0]

[tracker]
fps = 25.0
tau_c = 10
"#;

const BOXES_MOT: &str = "1 1 -1 -1 -1 -1 -1 1.5 2.0 0.9 0.3 0.3 0.9\n\
                         1 2 -1 -1 -1 -1 -1 3.0 1.0 0.8 0.25 0.25 0.8\n\
                         2 1 -1 -1 -1 -1 -1 1.6 2.1 0.9 0.3 0.3 0.9\n";

const BOXES_CSV: &str = "frame,id,x,y,z,half_x,half_y,half_z\n\
                         1,7,1.5,2.0,0.9,0.3,0.3,0.9\n\
                         2,7,1.55,2.02,0.9,0.3,0.3,0.9\n";

const POSES_GT: &str = "frame,actor,joint,name,x,y,z\n\
                        1,0,0,right_ankle,0.1,0.2,0.0\n\
                        1,0,1,right_knee,0.1,0.2,0.5\n";

const POSES_EST: &str = "frame,id,joint,x,y,z,observed\n\
                         1,3,0,0.1,0.2,0.0,1\n\
                         1,3,1,0.1,0.2,0.5,0\n";

/// The calibration the detection readers are checked against (cameras A, B).
pub fn cameras() -> Vec<Camera> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/io/cameras.json");
    io::load_cameras(&path).expect("fixture calibration loads")
}

/// A fresh folder for one test's files.
pub fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("track-fuzz-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp folder");
    dir
}

/// More frames than any seed has: a stream that goes on past this is cut
/// (a mutated frame number can open a range of 10^15 empty frames, which is
/// legal input, just long).
const MAX_FRAMES: usize = 2_000;

/// Feeds `bytes` to `reader`, using `dir` for files, and drains any frame
/// stream. `Ok` when the input was accepted.
pub fn feed(reader: Reader, bytes: &[u8], dir: &Path, cams: &[Camera]) -> Result<()> {
    let write = |name: &str, data: &[u8]| -> PathBuf {
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).expect("temp folder");
        }
        std::fs::write(&path, data).expect("temp file");
        path
    };
    match reader {
        Reader::Cameras => io::load_cameras(&write("cameras.json", bytes)).map(drop),
        Reader::MotChallenge => {
            let paths = [write("A.txt", bytes), write("B.txt", MOT_B.as_bytes())];
            drain(io::open_detections(
                DetectionFormat::MotChallenge,
                &paths,
                cams,
                &ReadOptions::default(),
            )?)
        }
        Reader::OpenPose => {
            write("op/A/000010_keypoints.json", bytes);
            write(
                "op/B/000011_keypoints.json",
                include_bytes!("../data/io/openpose/good/B/000011_keypoints.json"),
            );
            let paths = [dir.join("op/A"), dir.join("op/B")];
            drain(io::open_detections(
                DetectionFormat::OpenPose,
                &paths,
                cams,
                &ReadOptions::default(),
            )?)
        }
        Reader::Jsonl => drain(io::frames_from_reader(
            Cursor::new(bytes.to_vec()),
            Path::new("<fuzz>"),
            cams,
        )),
        Reader::Config => Config::load(&write("config.toml", bytes)).map(drop),
        Reader::Boxes => mot::read_boxes(&write("boxes.txt", bytes)).map(drop),
        Reader::Poses => pose::read_poses(&write("poses.csv", bytes)).map(drop),
    }
}

fn drain(frames: io::FrameStream) -> Result<()> {
    for frame in frames.take(MAX_FRAMES) {
        frame?;
    }
    Ok(())
}

/// `None` when the outcome is acceptable (accepted, or rejected as bad
/// input with exit code 2), else what is wrong.
pub fn judge(outcome: &Result<()>) -> Option<String> {
    match outcome {
        Ok(()) => None,
        Err(e) if e.exit_code() == 2 => {
            let text = e.to_string();
            // An error must say where: a path, or a stream name.
            (text.is_empty()).then(|| "empty error message".to_string())
        }
        Err(e) => Some(format!("exit code {} for bad input: {e} ({e:?})", exit(e))),
    }
}

fn exit(e: &Error) -> i32 {
    e.exit_code()
}

/// Replacement texts for numbers: non-finite, extreme, signed zero, integer
/// overflow, junk.
pub const NUMBERS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e309",
    "-0",
    "-0.0",
    "0",
    "-1",
    "1e-320",
    "99999999999999999999",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "1e15",
    "4.5",
    "",
    "x",
    "\"1\"",
    "[]",
    "null",
];

/// Bytes that matter to JSON, CSV and TOML.
pub const STRUCTURAL: &[u8] = b"{}[],:\"\n=.-e#\\ \t\r\0";

/// One mutation. Indices are taken modulo what they index, so any value is
/// valid and shrinking towards 0 means "the first such place".
#[derive(Debug, Clone)]
pub enum Op {
    /// Flip bit `.1` of byte `.0`.
    Flip(usize, u8),
    /// Keep only the first `.0` bytes.
    Truncate(usize),
    /// Replace number token `.0` by `NUMBERS[.1]`.
    Number(usize, usize),
    /// Delete field `.0` (text between two of `,\n{}[`), with its delimiter.
    Delete(usize),
    /// Repeat line `.0` (repeated frames, duplicate names).
    Duplicate(usize),
    /// Swap line `.0` with the next (frames out of order).
    Swap(usize),
    /// Insert `STRUCTURAL[.1]` at byte `.0`.
    Insert(usize, usize),
}

/// Applies `ops` in order to `seed`.
pub fn mutate(seed: &[u8], ops: &[Op]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for op in ops {
        apply(&mut b, op);
    }
    b
}

fn apply(b: &mut Vec<u8>, op: &Op) {
    let n = b.len();
    match *op {
        Op::Flip(i, bit) if n > 0 => b[i % n] ^= 1 << (bit % 8),
        Op::Truncate(len) => b.truncate(len % (n + 1)),
        Op::Number(i, k) => {
            let spans = number_spans(b);
            if !spans.is_empty() {
                let (s, e) = spans[i % spans.len()];
                let text = NUMBERS[k % NUMBERS.len()].as_bytes();
                b.splice(s..e, text.iter().copied());
            }
        }
        Op::Delete(i) => {
            let spans = field_spans(b);
            if !spans.is_empty() {
                let (s, e) = spans[i % spans.len()];
                b.drain(s..(e + 1).min(b.len()));
            }
        }
        Op::Duplicate(i) => {
            let lines = line_spans(b);
            if !lines.is_empty() {
                let (s, e) = lines[i % lines.len()];
                let mut line = b[s..e].to_vec();
                line.push(b'\n');
                b.splice(s..s, line);
            }
        }
        Op::Swap(i) => {
            let lines = line_spans(b);
            if lines.len() >= 2 {
                let k = i % (lines.len() - 1);
                let ((s0, e0), (s1, e1)) = (lines[k], lines[k + 1]);
                let (first, second) = (b[s0..e0].to_vec(), b[s1..e1].to_vec());
                let mut joined = second;
                joined.extend_from_slice(&b[e0..s1]);
                joined.extend_from_slice(&first);
                b.splice(s0..e1, joined);
            }
        }
        Op::Insert(i, k) => b.insert(i % (n + 1), STRUCTURAL[k % STRUCTURAL.len()]),
        Op::Flip(..) => {}
    }
}

/// Byte ranges of number-looking tokens.
fn number_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let is_num = |c: u8| c.is_ascii_digit() || matches!(c, b'.' | b'e' | b'E' | b'+' | b'-');
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() || (b[i] == b'-' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            let s = i;
            while i < b.len() && is_num(b[i]) {
                i += 1;
            }
            spans.push((s, i));
        } else {
            i += 1;
        }
    }
    spans
}

/// Byte ranges between delimiters (a delimiter ends each range).
fn field_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if matches!(c, b',' | b'\n' | b'{' | b'}' | b'[') {
            if i > s {
                spans.push((s, i));
            }
            s = i + 1;
        }
    }
    if b.len() > s {
        spans.push((s, b.len()));
    }
    spans
}

/// Byte ranges of lines, without their newline.
fn line_spans(b: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut s = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            spans.push((s, i));
            s = i + 1;
        }
    }
    if b.len() > s {
        spans.push((s, b.len()));
    }
    spans
}
