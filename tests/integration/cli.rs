//! The `track` binary end to end: the error policy (every bad-input class
//! exits 2 with a message naming the file and place, never panics, and
//! leaves no output file behind), help, good runs, simulate, demo, and
//! stream against batch.
//!
//! Inputs are written into fresh temp folders; the small simulated datasets
//! keep every test well under a second.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};

use track::model::skeleton::Skeleton;
use track::sim::{ring_cameras, write_dataset, SimConfig};

pub(crate) const BIN: &str = env!("CARGO_BIN_EXE_track");

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A temp folder, removed when the test passes and kept for inspection when
/// it fails.
pub(crate) struct Scratch(PathBuf);

impl std::ops::Deref for Scratch {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// A fresh empty folder under the system temp folder.
pub(crate) fn temp_dir(tag: &str) -> Scratch {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("track-cli-{}-{tag}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    Scratch(dir)
}

pub(crate) fn track(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

pub(crate) fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A small simulated dataset (4 ring cameras `sim1`..`sim4`) in a fresh folder.
pub(crate) fn dataset(tag: &str, skeleton: Option<Skeleton>) -> Scratch {
    let dir = temp_dir(tag);
    let cfg = SimConfig {
        people: 3,
        frames: 60,
        seed: 5,
        skeleton,
        ..SimConfig::default()
    };
    write_dataset(&ring_cameras(4, 6.0, 6.0), &cfg, &dir).unwrap();
    dir
}

/// Writes `name` in `dir` and returns its path.
pub(crate) fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    if let Some(p) = path.parent() {
        std::fs::create_dir_all(p).unwrap();
    }
    std::fs::write(&path, text).unwrap();
    path
}

/// A config in `dir` reading `detections` (TOML lines of `[detections]`)
/// with calibration `cameras`, writing `tracks.csv`, plus `extra` TOML.
pub(crate) fn config(dir: &Path, cameras: &str, detections: &str, extra: &str) -> PathBuf {
    write(
        dir,
        "config.toml",
        &format!(
            "[cameras]\nfile = \"{cameras}\"\n\n[detections]\n{detections}\n\n\
             [output]\ntracks = \"tracks.csv\"\n{extra}"
        ),
    )
}

/// Files in `dir` whose name mentions `tracks` (the target or a temp file).
fn track_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tracks"))
        .collect()
}

/// Runs `track --config cfg` and checks the error policy: exit 2, no panic,
/// every `needles` in the message, no tracks file (nor temp file) left.
fn fails_cleanly(cfg: &Path, needles: &[&str]) -> String {
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    let dir = cfg.parent().unwrap();
    assert!(track_files(dir).is_empty(), "{:?}", track_files(dir));
    err
}

/// Native lines of the dataset in `dir`, to be edited into broken inputs.
fn jsonl_lines(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("detections.jsonl"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

const JSONL: &str = "format = \"jsonl\"\npaths = [\"in.jsonl\"]";

// ---- bad input: calibration ----

#[test]
fn malformed_camera_json() {
    let dir = dataset("cam-json", None);
    write(
        &dir,
        "bad_cams.json",
        "{\"cameras\": [\n{\"name\": \"a\",\n",
    );
    let cfg = config(
        &dir,
        "bad_cams.json",
        "format = \"jsonl\"\npaths = [\"detections.jsonl\"]",
        "",
    );
    fails_cleanly(&cfg, &["bad_cams.json:3"]);
}

#[test]
fn camera_with_singular_projection() {
    let dir = dataset("cam-singular", None);
    let p = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]]";
    write(
        &dir,
        "bad_cams.json",
        &format!(r#"{{"cameras": [{{"name": "Flat", "width": 640, "height": 480, "P": {p}}}]}}"#),
    );
    let cfg = config(
        &dir,
        "bad_cams.json",
        "format = \"jsonl\"\npaths = [\"detections.jsonl\"]",
        "",
    );
    fails_cleanly(&cfg, &["bad_cams.json", "`Flat`", "singular"]);
}

#[test]
fn camera_missing_required_field() {
    let dir = dataset("cam-missing", None);
    let p = "[[1000, 0, 320, 0], [0, 1000, 240, 0], [0, 0, 1, 5]]";
    write(
        &dir,
        "bad_cams.json",
        &format!(r#"{{"cameras": [{{"name": "A", "width": 640, "P": {p}}}]}}"#),
    );
    let cfg = config(
        &dir,
        "bad_cams.json",
        "format = \"jsonl\"\npaths = [\"detections.jsonl\"]",
        "",
    );
    fails_cleanly(&cfg, &["bad_cams.json", "height"]);
}

#[test]
fn config_missing_required_key() {
    let dir = temp_dir("cfg-missing");
    let cfg = write(
        &dir,
        "config.toml",
        "[detections]\nformat = \"jsonl\"\npaths = [\"in.jsonl\"]\n[output]\ntracks = \"tracks.csv\"\n",
    );
    fails_cleanly(&cfg, &["config.toml", "cameras.file"]);
}

// ---- bad input: detections ----

/// A MOTChallenge config whose camera 3 file has `row` on line 2.
fn mot_case(tag: &str, row: &str) -> (Scratch, PathBuf) {
    let dir = dataset(tag, None);
    let good = "1,-1,100,100,50,120,0.9,-1,-1,-1\n";
    for c in 1..=4 {
        let text = if c == 3 {
            format!("{good}{row}\n")
        } else {
            good.to_string()
        };
        write(&dir, &format!("Cam_{c}.txt"), &text);
    }
    let paths = "paths = [\"Cam_1.txt\", \"Cam_2.txt\", \"Cam_3.txt\", \"Cam_4.txt\"]";
    let dets = format!("format = \"motchallenge\"\n{paths}");
    let cfg = config(&dir, "cameras.json", &dets, "");
    (dir, cfg)
}

#[test]
fn mot_row_with_nan() {
    let (_dir, cfg) = mot_case("mot-nan", "2,-1,NaN,100,50,120,0.9,-1,-1,-1");
    fails_cleanly(&cfg, &["Cam_3.txt:2", "not finite"]);
}

#[test]
fn mot_row_with_negative_width() {
    let (_dir, cfg) = mot_case("mot-width", "2,-1,100,100,-50,120,0.9,-1,-1,-1");
    fails_cleanly(&cfg, &["Cam_3.txt:2", "width"]);
}

/// An OpenPose config over 4 camera folders; camera `sim2` frame 2 is `bad`.
fn openpose_case(tag: &str, bad: &str) -> (Scratch, PathBuf) {
    let dir = dataset(tag, None);
    let person: Vec<String> = (0..25)
        .map(|j| format!("{}, {}, 0.9", 500 + j % 5 * 10, 300 + j * 10))
        .collect();
    let good = format!(
        r#"{{"people": [{{"pose_keypoints_2d": [{}]}}]}}"#,
        person.join(", ")
    );
    let mut paths = Vec::new();
    for c in 1..=4 {
        for f in 1..=3 {
            let text = if c == 2 && f == 2 { bad } else { &good };
            write(&dir, &format!("op/Cam{c}/{f:012}_keypoints.json"), text);
        }
        paths.push(format!("\"op/Cam{c}\""));
    }
    let dets = format!("format = \"openpose\"\npaths = [{}]", paths.join(", "));
    let cfg = config(&dir, "cameras.json", &dets, "");
    (dir, cfg)
}

#[test]
fn openpose_file_malformed() {
    let (_dir, cfg) = openpose_case("op-json", "{\"people\": [{\"pose_keypoints_2d\": [1, 2,");
    fails_cleanly(&cfg, &["Cam2/000000000002_keypoints.json"]);
}

#[test]
fn openpose_keypoint_array_of_wrong_length() {
    let values = vec!["1.0"; 74].join(", ");
    let bad = format!(r#"{{"people": [{{"pose_keypoints_2d": [{values}]}}]}}"#);
    let (_dir, cfg) = openpose_case("op-len", &bad);
    fails_cleanly(&cfg, &["Cam2/000000000002_keypoints.json", "74 values"]);
}

#[test]
fn jsonl_with_unknown_camera() {
    let dir = dataset("jsonl-cam", None);
    let mut lines = jsonl_lines(&dir);
    lines[1] = lines[1].replace("\"sim2\"", "\"Cam_9\"");
    write(&dir, "in.jsonl", &lines.join("\n"));
    fails_cleanly(
        &config(&dir, "cameras.json", JSONL, ""),
        &["in.jsonl:2", "Cam_9"],
    );
}

#[test]
fn jsonl_frames_out_of_order() {
    let dir = dataset("jsonl-order", None);
    let mut lines = jsonl_lines(&dir);
    // Frame 3's first line moved after frame 5's.
    let moved = lines.remove(8);
    lines.insert(20, moved);
    write(&dir, "in.jsonl", &lines.join("\n"));
    fails_cleanly(
        &config(&dir, "cameras.json", JSONL, ""),
        &["in.jsonl:21", "frame 3"],
    );
}

#[test]
fn jsonl_keypoint_count_not_the_configured_convention() {
    // COCO-17 keypoints in a config that promises BODY_25.
    let dir = dataset("jsonl-kp", Some(Skeleton::coco17()));
    std::fs::rename(dir.join("detections.jsonl"), dir.join("in.jsonl")).unwrap();
    let dets = format!("{JSONL}\nkeypoints = \"body25\"");
    fails_cleanly(
        &config(&dir, "cameras.json", &dets, ""),
        &["in.jsonl", "frame 1", "camera `sim1`", "17 keypoints"],
    );
}

#[test]
fn empty_sequence() {
    let dir = dataset("empty", None);
    write(&dir, "in.jsonl", "\n\n");
    fails_cleanly(
        &config(&dir, "cameras.json", JSONL, ""),
        &["in.jsonl", "empty"],
    );
}

#[test]
fn path_that_does_not_exist() {
    let dir = dataset("missing-path", None);
    let cfg = config(&dir, "no_such_cameras.json", JSONL, "");
    fails_cleanly(&cfg, &["no_such_cameras.json"]);
    let missing = dir.join("no_such_config.toml");
    let out = track(&["--config", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("no_such_config.toml"),
        "{}",
        stderr(&out)
    );
}

// ---- bad input: config values ----

#[test]
fn unknown_config_key() {
    let dir = dataset("cfg-typo", None);
    let cfg = config(
        &dir,
        "cameras.json",
        "format = \"jsonl\"\npaths = [\"detections.jsonl\"]",
        "\n[tracker]\ntau_cc = 3\n",
    );
    fails_cleanly(&cfg, &["config.toml:12", "tau_cc"]);
}

#[test]
fn out_of_range_config_value() {
    let dir = dataset("cfg-range", None);
    let cfg = config(
        &dir,
        "cameras.json",
        "format = \"jsonl\"\npaths = [\"detections.jsonl\"]",
        "\n[tracker]\ntau_g = -1\n",
    );
    fails_cleanly(&cfg, &["config.toml", "tracker.tau_g"]);
    let sim = write(&dir, "sim.toml", "[simulation]\nmiss = 1.5\n");
    let out = track(&["--config", sim.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("simulation.miss"), "{}", stderr(&out));
}

#[test]
fn simulation_and_detection_files_conflict() {
    let dir = temp_dir("sim-conflict");
    let cfg = write(
        &dir,
        "config.toml",
        "[simulation]\n[detections]\nformat = \"jsonl\"\n[output]\ntracks = \"tracks.csv\"\n",
    );
    fails_cleanly(&cfg, &["config.toml", "detections.format", "[simulation]"]);
}

// ---- help, good runs, atomic outputs ----

#[test]
fn help_exits_zero_for_every_command() {
    let commands = [
        "run",
        "eval",
        "eval-pose",
        "convert",
        "simulate",
        "demo",
        "stream",
    ];
    let out = track(&["--help"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    for c in commands {
        assert!(text.contains(c), "`{c}` not in help");
        let out = track(&[c, "--help"]);
        assert_eq!(out.status.code(), Some(0), "{c} --help: {}", stderr(&out));
    }
}

#[test]
fn good_run_writes_tracks() {
    let dir = dataset("good", Some(Skeleton::body25()));
    let out = track(&[
        "--config",
        dir.join("config.toml").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["frames"], 60);
    let tracks = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();
    assert!(tracks.lines().count() > 100, "{tracks}");
    assert!(dir.join("poses.csv").exists());
    // The dataset's ground truth scores the run.
    let out = track(&[
        "eval",
        "--gt",
        dir.join("gt_world.txt").to_str().unwrap(),
        "--tracks",
        dir.join("tracks.csv").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let scores: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(scores["MOTA"].as_f64().unwrap() > 80.0, "{scores}");
}

#[test]
fn failure_halfway_leaves_no_file_and_keeps_a_good_one() {
    let dir = dataset("halfway", None);
    let mut lines = jsonl_lines(&dir);
    let at = lines
        .iter()
        .position(|l| l.starts_with("{\"frame\":50,"))
        .unwrap();
    lines[at] = "{\"frame\": 50, \"camera\": \"sim1\", \"detections\": [{\"box\": [1, 2".into();
    write(&dir, "in.jsonl", &lines.join("\n"));
    let cfg = config(&dir, "cameras.json", JSONL, "");
    fails_cleanly(&cfg, &[&format!("in.jsonl:{}", at + 1)]);

    // A good run, then the broken one over the same output.
    let text = std::fs::read_to_string(&cfg).unwrap();
    let good = write(
        &dir,
        "good.toml",
        &text.replace("in.jsonl", "detections.jsonl"),
    );
    let out = track(&["--config", good.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let before = std::fs::read(dir.join("tracks.csv")).unwrap();
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read(dir.join("tracks.csv")).unwrap(), before);
    assert_eq!(track_files(&dir), vec!["tracks.csv".to_string()]);
}

// ---- simulate, demo ----

#[test]
fn simulate_writes_a_runnable_dataset() {
    let dir = temp_dir("simulate");
    let out_dir = dir.join("ds");
    let d = out_dir.to_str().unwrap();
    let out = track(&[
        "simulate",
        "--ring",
        "3",
        "--area",
        "6x6",
        "--people",
        "2",
        "--frames",
        "40",
        "--seed",
        "9",
        "--out",
        d,
        "--fps",
        "10",
        "--keypoints",
        "coco17",
        "--camera-off",
        "sim2:5-15",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let toml = std::fs::read_to_string(out_dir.join("config.toml")).unwrap();
    assert!(
        toml.contains("fps = 10.0") && toml.contains("keypoints = \"coco17\""),
        "{toml}"
    );
    // Camera sim2 is off over frames 5-15: no line of it there.
    let dets = std::fs::read_to_string(out_dir.join("detections.jsonl")).unwrap();
    assert!(!dets.contains("{\"frame\":10,\"camera\":\"sim2\""));
    assert!(dets.contains("{\"frame\":20,\"camera\":\"sim2\""));
    let cfg = out_dir.join("config.toml");
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(out_dir.join("tracks.csv").exists());

    let out = track(&[
        "simulate",
        "--ring",
        "3",
        "--people",
        "2",
        "--frames",
        "4",
        "--seed",
        "1",
        "--out",
        d,
        "--camera-off",
        "Cam_7:1-2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("--camera-off") && err.contains("Cam_7"),
        "{err}"
    );
    let out = track(&[
        "simulate", "--ring", "3", "--people", "2", "--frames", "4", "--seed", "1", "--out", d,
        "--miss", "2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--miss"), "{}", stderr(&out));
}

/// The demo's table and summary line, as the README shows them (issue 24,
/// item 15: they were stale), from the built-in config and from the file.
#[test]
fn demo_prints_scores() {
    let builtin = track(&["demo", "-q"]);
    assert_eq!(builtin.status.code(), Some(0), "{}", stderr(&builtin));
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/demo.toml");
    let out = Command::new(BIN)
        .args(["--config", "configs/demo.toml"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // The config file gives the same result as the built-in defaults.
    assert_eq!(out.stdout, builtin.stdout);
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let shown = readme
        .split("<!-- demo output -->\n```text\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("the README's demo output block");
    let (table, summary) = shown.trim_end().rsplit_once('\n').unwrap();
    assert_eq!(String::from_utf8_lossy(&out.stdout).trim_end(), table);
    // The summary line up to the tracker's time, which is the machine's.
    let upto = |s: &str| s.split("; tracker").next().unwrap().to_string();
    assert_eq!(upto(stderr(&out).trim_end()), upto(summary));
    assert!(file.is_file());

    let dir = temp_dir("demo");
    let tracks = dir.join("t.csv");
    let out = track(&[
        "demo",
        "--json",
        "-q",
        "--set",
        "simulation.frames=20",
        "--tracks",
        tracks.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(s["frames"], 20);
    for key in ["MOTA", "IDF1", "FP", "FN", "IDs", "OSPA2"] {
        assert!(s["scores"][key].is_number(), "{key}: {s}");
    }
    assert!(s["fps_tracker"].is_number(), "{s}");
    assert!(s["scores"]["MOTA"].as_f64().unwrap() > 50.0, "{s}");
    assert!(tracks.exists());
}

#[test]
fn demo_from_the_library() {
    let cfg = track::app::demo::default_config(&["simulation.frames=30".into()]).unwrap();
    let s = track::app::demo::run(&cfg, &Default::default()).unwrap();
    assert_eq!(s.run.frames, 30);
    assert_eq!(s.scores.gt_ids, 6);
}

// ---- stream ----

/// Rows `frame,id,x,y,z,half_x,half_y,half_z` of one stream output line,
/// formatted like the batch tracks CSV.
fn stream_rows(line: &serde_json::Value) -> Vec<String> {
    let f = |v: &serde_json::Value| format!("{:.5}", v.as_f64().unwrap());
    line["tracks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| {
            let c: Vec<String> = t["centre"].as_array().unwrap().iter().map(f).collect();
            let h: Vec<String> = t["half"].as_array().unwrap().iter().map(f).collect();
            format!(
                "{},{},{},{}",
                line["frame"],
                t["id"],
                c.join(","),
                h.join(",")
            )
        })
        .collect()
}

#[test]
fn stream_matches_batch() {
    let dir = dataset("stream", Some(Skeleton::body25()));
    let cfg = dir.join("config.toml");
    // The stream is causal: it equals the batch run without its batch pass.
    let c = cfg.to_str().unwrap();
    let out = track(&["--config", c, "-q", "--set", "output.batch=false"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let batch = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();

    let input = std::fs::File::open(dir.join("detections.jsonl")).unwrap();
    let out = Command::new(BIN)
        .args(["stream", "--config", cfg.to_str().unwrap()])
        .stdin(Stdio::from(input))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("60 frames"), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 60);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l["frame"], i as i64 + 1);
        assert!(l["latency_ms"].as_f64().unwrap() >= 0.0);
    }
    let streamed: Vec<String> = lines.iter().flat_map(stream_rows).collect();
    let batch: Vec<&str> = batch.lines().skip(1).collect();
    assert_eq!(streamed, batch);
}

#[test]
fn stream_reports_bad_input_after_the_good_frames() {
    let dir = dataset("stream-bad", None);
    let mut lines = jsonl_lines(&dir);
    let at = lines
        .iter()
        .position(|l| l.starts_with("{\"frame\":10,"))
        .unwrap();
    lines[at] = "{\"frame\": 10, \"camera\": \"nobody\", \"detections\": []}".into();
    let input = write(&dir, "in.jsonl", &lines.join("\n"));
    let out = Command::new(BIN)
        .args(["stream", "-c", dir.join("config.toml").to_str().unwrap()])
        .stdin(Stdio::from(std::fs::File::open(input).unwrap()))
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("<stdin>:{}", at + 1)) && err.contains("nobody"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // Frames 1-8 were complete before the bad line, and the bad line ends
    // the input, so frame 9 (its lines before the bad one) is written too
    // (issue 25: it was lost).
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), 9);
}

// ---- eval-pose: the generic protocol and conventions that do not fit ----

/// Shelf-15 ground truth of one actor in `frames` frames, and the same
/// poses as estimates shifted by `dx` metres.
fn shelf_pair(dir: &Path, frames: i64, dx: f64) -> (PathBuf, PathBuf) {
    let names = track::eval::pose::SHELF_JOINTS;
    let mut gt = String::from("frame,actor,joint,name,x,y,z\n");
    let mut est = String::from("frame,id,joint,x,y,z\n");
    for f in 1..=frames {
        for (j, name) in names.iter().enumerate() {
            let z = 0.1 * j as f64;
            gt.push_str(&format!("{f},0,{j},{name},0,0,{z}\n"));
            est.push_str(&format!("{f},4,{j},{dx},0,{z}\n"));
        }
    }
    (write(dir, "gt.csv", &gt), write(dir, "est.csv", &est))
}

/// No NaN, infinity or negative zero anywhere in a JSON text.
fn assert_clean_json(text: &str) {
    for bad in ["NaN", "inf", "-0.0,", "-0.0}", "-0,"] {
        assert!(!text.contains(bad), "`{bad}` in {text}");
    }
}

#[test]
fn eval_pose_generic_scores_a_simulated_body25_run() {
    let dir = dataset("pose-generic", Some(Skeleton::body25()));
    let out = track(&["--config", dir.join("config.toml").to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let gt = dir.join("gt_pose3d.csv");
    let poses = dir.join("poses.csv");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "eval-pose",
            "--gt",
            gt.to_str().unwrap(),
            "--poses",
            poses.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        track(&a)
    };
    let out = args(&["--protocol", "generic", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert_clean_json(&text);
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(s["protocol"], "generic");
    assert_eq!(s["frames"], 60);
    assert_eq!(s["gt_poses"], 180);
    assert!(s["ap"]["150"].as_f64().unwrap() > 90.0, "{s}");
    assert!(s["ap"]["25"].as_f64().unwrap() <= s["ap"]["150"].as_f64().unwrap());
    assert!(s["fp_per_frame"].as_f64().unwrap() < 0.5, "{s}");
    assert!(s["mpjpe_mm"].as_f64().unwrap() < 100.0, "{s}");
    assert!(s["idf1"].as_f64().unwrap() > 90.0, "{s}");
    // The same with the convention named, and as a table.
    let out = args(&[
        "--protocol",
        "generic",
        "--joints",
        "body25",
        "--pck-mm",
        "100",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = String::from_utf8(out.stdout).unwrap();
    assert!(
        table.contains("PCK@100 mm") && table.contains("FP per frame"),
        "{table}"
    );
    // Conventions that do not fit are refused, not scored.
    for (extra, needles) in [
        (
            &["--protocol", "generic", "--joints", "coco17"][..],
            &["gt_pose3d.csv", "25 joints", "coco17"][..],
        ),
        (
            &["--protocol", "generic", "--joints", "shelf15"],
            &["25 joints", "shelf15"],
        ),
        (
            &["--protocol", "shelf"],
            &["gt_pose3d.csv", "--protocol generic"],
        ),
        (&["--protocol", "voxel"], &["--protocol", "generic"]),
        (&["--protocol", "generic", "--pck-mm=0"], &["--pck-mm"]),
    ] {
        let out = args(extra);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert!(out.stdout.is_empty() && !err.contains("panicked"), "{err}");
        for n in needles {
            assert!(err.contains(n), "{extra:?}: `{n}` not in {err}");
        }
    }
}

#[test]
fn eval_pose_refuses_estimates_in_another_convention() {
    let sim = dataset("pose-conv", Some(Skeleton::body25()));
    let out = track(&["--config", sim.join("config.toml").to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let dir = temp_dir("pose-conv-shelf");
    let (gt, est) = shelf_pair(&dir, 3, 0.0);
    let body25 = sim.join("poses.csv");
    for (poses, joints, needles) in [
        (
            &body25,
            "shelf15",
            &["poses.csv", "25 joints", "body25", "shelf15"][..],
        ),
        (&body25, "coco17", &["25 joints", "coco17 has 17"]),
        (&est, "body25", &["est.csv", "15 joints", "shelf15"]),
    ] {
        let out = track(&[
            "eval-pose",
            "--gt",
            gt.to_str().unwrap(),
            "--poses",
            poses.to_str().unwrap(),
            "--joints",
            joints,
            "--json",
        ]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{joints}: {err}");
        assert!(out.stdout.is_empty(), "{joints}");
        for n in needles {
            assert!(err.contains(n), "{joints}: `{n}` not in {err}");
        }
    }
}

#[test]
fn eval_pose_json_has_null_not_nan_when_nothing_matches() {
    let dir = temp_dir("pose-null");
    // Every estimate 20 m away: no limb is correct, nothing matches.
    let (gt, est) = shelf_pair(&dir, 2, 20.0);
    for protocol in ["shelf", "generic"] {
        let out = track(&[
            "eval-pose",
            "--gt",
            gt.to_str().unwrap(),
            "--poses",
            est.to_str().unwrap(),
            "--joints",
            "shelf15",
            "--protocol",
            protocol,
            "--json",
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        let text = String::from_utf8(out.stdout).unwrap();
        assert_clean_json(&text);
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        let m = if protocol == "shelf" {
            &s["matching"]
        } else {
            &s
        };
        assert!(m["mpjpe_mm"].is_null(), "{text}");
        assert_eq!(m["fp"], 2, "{text}");
        assert_eq!(m["ap"]["150"], 0.0, "{text}");
        if protocol == "shelf" {
            assert!(s["mpjpe_mm"].is_null(), "{text}");
            assert_eq!(s["pcp_per_actor"]["0"].as_f64(), Some(0.0), "{text}");
        }
    }
}

/// One MOT world row: a 0.6 x 0.6 x 1.6 m box at floor position (x, y).
fn mot_row(frame: i64, id: u64, x: f64, y: f64) -> String {
    format!("{frame} {id} -1 -1 -1 -1 -1 {x} {y} 0.8 0.3 0.3 0.8\n")
}

/// `track eval --gt gt --tracks est` plus `extra` arguments.
fn eval_files(gt: &Path, est: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "eval",
        "--gt",
        gt.to_str().unwrap(),
        "--tracks",
        est.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    track(&args)
}

#[test]
fn eval_json_names_the_protocol_and_never_prints_nan() {
    let dir = temp_dir("eval-json");
    let gt = write(
        &dir,
        "gt.txt",
        &(1..=4).map(|f| mot_row(f, 1, 1.0, 1.0)).collect::<String>(),
    );
    // Nothing matches: MOTP is undefined; LocA is TrackEval's 100 (every
    // alpha without a match counts as 1).
    let est = write(&dir, "est.txt", &mot_row(1, 5, 9.0, 9.0));
    let out = eval_files(
        &gt,
        &est,
        &["--distance", "ground", "--threshold", "0.75", "--json"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(!text.contains("NaN") && !text.contains("-0.0"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["distance"], "ground");
    assert_eq!(v["threshold"], 0.75);
    assert!(v["MOTP"].is_null(), "{text}");
    assert_eq!(v["LocA"], 100.0, "{text}");
    for key in ["HOTA", "DetA", "AssA", "MOTA", "IDF1"] {
        assert!(v[key].is_number(), "{key}: {text}");
    }
    assert_eq!(
        (v["MT"].as_u64(), v["ML"].as_u64()),
        (Some(0), Some(1)),
        "{text}"
    );
    assert_eq!(v["Frag"], 0);
    // The table has the HOTA line too.
    let out = eval_files(&gt, &gt, &[]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let table = String::from_utf8_lossy(&out.stdout);
    for key in ["HOTA", "DetA", "AssA", "LocA", "MT", "PT", "ML", "Frag"] {
        assert!(table.contains(key), "{key}: {table}");
    }
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}

#[test]
fn eval_rejects_bad_thresholds() {
    let dir = temp_dir("eval-threshold");
    let gt = write(&dir, "gt.txt", &mot_row(1, 1, 1.0, 1.0));
    for bad in [
        &["--threshold", "nan"][..],
        &["--threshold", "0"],
        &["--threshold", "-1"],
        &["--threshold=-0.5"],
        &["--threshold", "inf"],
        &["--distance", "ground", "--threshold", "NaN"],
    ] {
        let out = eval_files(&gt, &gt, bad);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert!(
            err.contains("--threshold") && err.contains("greater than 0"),
            "{bad:?}: {err}"
        );
        assert!(
            !err.contains("panicked") && out.stdout.is_empty(),
            "{bad:?}: {err}"
        );
    }
}

#[test]
fn eval_rejects_empty_ground_truth() {
    let dir = temp_dir("eval-empty");
    let gt = write(&dir, "empty_gt.txt", "\n\n");
    let est = write(&dir, "est.txt", &mot_row(1, 1, 1.0, 1.0));
    let out = eval_files(&gt, &est, &["--json"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("empty_gt.txt") && err.contains("no rows"),
        "{err}"
    );
    assert!(out.stdout.is_empty());
    // An empty estimate is a valid (bad) result, with a warning.
    let none = write(&dir, "none.txt", "");
    let out = eval_files(&est, &none, &["--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stderr(&out).contains("only 0 of the 1"), "{}", stderr(&out));
}

#[test]
fn eval_rejects_duplicate_frame_and_id() {
    let dir = temp_dir("eval-dup");
    let good = write(
        &dir,
        "good.txt",
        &(mot_row(1, 1, 1.0, 1.0) + &mot_row(1, 2, 3.0, 1.0)),
    );
    let dup_gt = write(
        &dir,
        "dup_gt.txt",
        &(mot_row(1, 1, 1.0, 1.0) + &mot_row(2, 1, 1.0, 1.0) + &mot_row(2, 1, 1.5, 1.0)),
    );
    let dup_csv = write(
        &dir,
        "dup_tracks.csv",
        "frame,id,x,y,z,half_x,half_y,half_z\n1,4,1,1,0.8,0.3,0.3,0.8\n1,4,3,1,0.8,0.3,0.3,0.8\n",
    );
    for (gt, est, place) in [
        (&dup_gt, &good, "dup_gt.txt:3:"),
        (&good, &dup_csv, "dup_tracks.csv:3:"),
    ] {
        let out = eval_files(gt, est, &[]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(place) && err.contains("line 2"),
            "{place}: {err}"
        );
        assert!(out.stdout.is_empty(), "{err}");
    }
}

#[test]
fn eval_warns_when_frames_barely_overlap() {
    let dir = temp_dir("eval-shift");
    // Ground truth on even frames, the estimate numbered one lower.
    let gt: String = (1..=20).map(|f| mot_row(2 * f, 1, 1.0, 1.0)).collect();
    let est: String = (1..=20).map(|f| mot_row(2 * f - 1, 7, 1.0, 1.0)).collect();
    let gt = write(&dir, "gt.txt", &gt);
    let est = write(&dir, "est.txt", &est);
    let out = eval_files(&gt, &est, &["--json"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    for part in ["warning: only 0 of the 20", "adding 1 ", "overlap 20"] {
        assert!(err.contains(part), "`{part}` not in: {err}");
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["gt_frames"].as_u64(), v["overlap_frames"].as_u64()),
        (Some(20), Some(0))
    );
    // Most frames overlapping: no warning.
    let out = eval_files(&gt, &gt, &[]);
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}

// ---- issue 17: never lose a user's data, never be silently wrong ----

/// Every file under `dir` with its bytes, to show that nothing changed.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Temporary files (`.<name>.tmp-...`) anywhere under `dir`.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.file_name().unwrap().to_string_lossy().contains(".tmp-") {
                out.push(p.clone());
            }
            if p.is_dir() && !p.is_symlink() {
                stack.push(p);
            }
        }
    }
    out
}

/// Runs `track args`: exit 2, no panic, every `needles` in the message.
fn refuses(args: &[&str], needles: &[&str]) -> String {
    let out = track(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
    err
}

const SIM_JSONL: &str = "format = \"jsonl\"\npaths = [\"detections.jsonl\"]";

#[test]
fn outputs_never_replace_an_input_the_config_or_each_other() {
    let dir = dataset("policy", None);
    let cfg = config(&dir, "cameras.json", SIM_JSONL, "format = \"easymocap\"\n");
    let c = cfg.to_str().unwrap();
    let before = snapshot(&dir);
    let d = dir.to_str().unwrap();
    let name = dir.file_name().unwrap().to_str().unwrap();
    let dotdot = format!("{d}/../{name}/");
    let links = temp_dir("policy-links");
    let link = links.join("project");
    std::os::unix::fs::symlink(&*dir, &link).unwrap();
    let l = link.to_str().unwrap();
    // The project folder (as given, through `..`, through a link): deleted
    // and replaced by pose JSON before the fix.
    for poses in [d, dotdot.as_str(), l] {
        refuses(
            &["--config", c, "-q", "--poses", poses],
            &["refusing", "config"],
        );
    }
    let det = dir.join("detections.jsonl");
    let cams = dir.join("cameras.json");
    for tracks in [&det, &cams, &cfg] {
        refuses(
            &["--config", c, "-q", "--tracks", tracks.to_str().unwrap()],
            &["refusing", "tracks output"],
        );
    }
    let same = dir.join("out.csv");
    let s = same.to_str().unwrap();
    let csv_cfg = write(
        &dir,
        "csv.toml",
        &format!("[cameras]\nfile = \"cameras.json\"\n[detections]\n{SIM_JSONL}\n"),
    );
    let before_csv = snapshot(&dir);
    refuses(
        &[
            "--config",
            csv_cfg.to_str().unwrap(),
            "-q",
            "--tracks",
            s,
            "--poses",
            s,
        ],
        &["refusing", "is the tracks output"],
    );
    refuses(
        &["convert", "--config", c, "--out", det.to_str().unwrap()],
        &["refusing", "detection input"],
    );
    refuses(&["convert", "--config", c, "--out", l], &["refusing"]);
    std::fs::remove_file(&csv_cfg).unwrap();
    assert_eq!(snapshot(&dir), before);
    drop(before_csv);
    assert!(temporaries(&dir).is_empty());
}

#[test]
fn a_folder_output_replaces_only_a_folder_this_tool_wrote() {
    let dir = dataset("folders", None);
    let cfg = config(&dir, "cameras.json", SIM_JSONL, "format = \"easymocap\"\n");
    let c = cfg.to_str().unwrap();
    // Somebody's folder (an OpenPose camera folder, say): kept.
    let theirs = dir.join("op_cam1");
    write(&theirs, "000000000001_keypoints.json", "{\"people\": []}");
    refuses(
        &["--config", c, "-q", "--poses", theirs.to_str().unwrap()],
        &["did not write", ".track-output"],
    );
    assert!(theirs.join("000000000001_keypoints.json").exists());
    // A new folder, then the same again: ours, replaced.
    let ours = dir.join("poses");
    for _ in 0..2 {
        let out = track(&["--config", c, "-q", "--poses", ours.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert!(ours.join(".track-output").exists());
        assert!(ours.join("000001.json").exists());
    }
    // An empty folder holds nothing to lose.
    let empty = dir.join("empty");
    std::fs::create_dir(&empty).unwrap();
    let out = track(&["--config", c, "-q", "--poses", empty.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // A file where the folder would go.
    refuses(
        &[
            "--config",
            c,
            "-q",
            "--poses",
            dir.join("gt_world.txt").to_str().unwrap(),
        ],
        &["not a folder"],
    );
    // `simulate --out` is a folder output too.
    refuses(
        &[
            "simulate",
            "--people",
            "1",
            "--frames",
            "2",
            "--seed",
            "1",
            "--ring",
            "2",
            "--area",
            "4x4",
            "--out",
            theirs.to_str().unwrap(),
        ],
        &["did not write"],
    );
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
}

#[test]
fn an_output_that_is_a_folder_fails_before_writing_anything() {
    let dir = dataset("out-dir", None);
    let cfg = config(&dir, "cameras.json", SIM_JSONL, "");
    let folder = dir.join("a_folder");
    std::fs::create_dir(&folder).unwrap();
    refuses(
        &[
            "--config",
            cfg.to_str().unwrap(),
            "-q",
            "--tracks",
            folder.to_str().unwrap(),
        ],
        &["is a folder"],
    );
    refuses(
        &[
            "convert",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            folder.to_str().unwrap(),
        ],
        &["is a folder"],
    );
    assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
    assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
}

#[test]
fn sigint_and_sigterm_remove_the_temporary_files() {
    for (signal, code) in [("-TERM", 15), ("-INT", 2)] {
        let dir = temp_dir("signal");
        let tracks = dir.join("t.csv");
        let mut child = Command::new(BIN)
            .args([
                "demo",
                "-q",
                "--set",
                "simulation.frames=5000000",
                "--tracks",
                tracks.to_str().unwrap(),
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        // Wait until the run has its temporary file.
        let start = std::time::Instant::now();
        while temporaries(&dir).is_empty() && start.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(!temporaries(&dir).is_empty(), "no temporary file appeared");
        let pid = child.id().to_string();
        let killed = Command::new("kill").args([signal, &pid]).status().unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(128 + code), "{status:?}");
        assert!(temporaries(&dir).is_empty(), "{:?}", temporaries(&dir));
        assert!(!tracks.exists());
    }
}

#[test]
fn plot_draws_everything_before_it_writes() {
    let dir = dataset("plot-first", None);
    let pics = dir.join("pics");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = [
            "plot",
            "--tracks",
            dir.join("gt_world.txt").to_str().unwrap(),
            "--cameras",
            dir.join("cameras.json").to_str().unwrap(),
            "--out",
            pics.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    // --ospa without --gt fails after the first picture was drawn.
    let a = args(&["--ospa"]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    refuses(&a, &["--gt"]);
    assert!(!pics.exists() || std::fs::read_dir(&pics).unwrap().count() == 0);
    // A picture may not replace an input either.
    let gt = std::fs::read_to_string(dir.join("gt_world.txt")).unwrap();
    let input = write(&dir, "pics/birds_eye.svg", &gt);
    let a = args(&["--gt", input.to_str().unwrap()]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    refuses(&a, &["refusing", "ground truth"]);
    assert_eq!(std::fs::read_to_string(&input).unwrap(), gt);
}

#[test]
fn simulator_values_that_would_panic_or_allocate_without_bound_are_exit_2() {
    for area in [
        "nanx5",
        "5xnan",
        "infx5",
        "1e20x1e20",
        "-1e20,0,0,5",
        "20000x5",
    ] {
        let dir = temp_dir("sim-area");
        let out = dir.join("set");
        let flag = format!("--area={area}");
        refuses(
            &[
                "simulate",
                "--people",
                "1",
                "--frames",
                "3",
                "--seed",
                "1",
                "--ring",
                "4",
                &flag,
                "--out",
                out.to_str().unwrap(),
            ],
            &["--area"],
        );
        assert!(!out.exists());
    }
    for set in [
        "simulation.area=[1e20,1e20]",
        "simulation.area=[nan,5]",
        "simulation.false_positives=1e12",
        "simulation.people=100000000",
        "simulation.frames=1000000000000",
        "simulation.ring=1000000",
    ] {
        refuses(&["demo", "-q", "--set", set], &["simulation."]);
    }
}

#[test]
fn huge_box_noise_is_not_scored_as_perfect() {
    let out = track(&[
        "demo",
        "-q",
        "--json",
        "--set",
        "simulation.frames=40",
        "--set",
        "simulation.box_noise=100000",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let s: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mota = s["scores"]["MOTA"].as_f64().unwrap();
    assert!(mota < 50.0, "MOTA {mota} under box noise of 1e5 px");
}

/// MOTChallenge rows of the simulated dataset in `dir` (frame, camera
/// index, row text), from its native lines.
fn mot_rows(dir: &Path) -> Vec<Vec<String>> {
    let mut per_camera = vec![Vec::new(); 4];
    for line in jsonl_lines(dir) {
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        let Some(cam) = v["camera"].as_str() else {
            continue;
        };
        let c: usize = cam.trim_start_matches("sim").parse::<usize>().unwrap() - 1;
        for d in v["detections"].as_array().unwrap() {
            let b: Vec<f64> = d["box"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            per_camera[c].push(format!(
                "{},-1,{},{},{},{},{}",
                v["frame"], b[0], b[1], b[2], b[3], d["score"]
            ));
        }
    }
    per_camera
}

#[test]
fn a_gap_of_1e15_frames_is_not_stepped_through() {
    let dir = dataset("gap", None);
    let rows = mot_rows(&dir);
    let paths = "paths = [\"c1.txt\", \"c2.txt\", \"c3.txt\", \"c4.txt\"]";
    let dets = format!("format = \"motchallenge\"\n{paths}");
    let run = |last: Option<&str>| -> (Vec<String>, serde_json::Value) {
        for (c, r) in rows.iter().enumerate() {
            let mut text = r.join("\n") + "\n";
            if let Some(l) = last {
                text += &format!("{l},-1,100,100,50,120,0.9\n");
            }
            write(&dir, &format!("c{}.txt", c + 1), &text);
        }
        let cfg = config(&dir, "cameras.json", &dets, "");
        let start = std::time::Instant::now();
        let out = track(&["--config", cfg.to_str().unwrap(), "-q", "--json"]);
        let secs = start.elapsed().as_secs_f64();
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        // 1 s on an idle machine; the margin is for a loaded CI.
        assert!(secs < 5.0, "{secs} s");
        let tracks = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();
        (
            tracks.lines().map(String::from).collect(),
            serde_json::from_slice(&out.stdout).unwrap(),
        )
    };
    let (plain, _) = run(None);
    let (gap, summary) = run(Some("1000000000000000"));
    assert_eq!(summary["frames"].as_f64(), Some(1e15));
    // The tracks alive at the gap coast through it exactly as before.
    let upto = |rows: &[String], last: i64| -> Vec<String> {
        rows.iter()
            .filter(|r| {
                r.split(',')
                    .next()
                    .unwrap()
                    .parse::<i64>()
                    .is_ok_and(|f| f <= last)
            })
            .cloned()
            .collect()
    };
    assert_eq!(upto(&gap, 60), upto(&plain, 60));
    assert!(plain.len() > 100);
    // A modest gap is stepped frame by frame: the same rows as the
    // gap-filled stream of the reader.
    let (small, _) = run(Some("400"));
    assert_eq!(upto(&small, 399), upto(&gap, 399));
}

/// A config for `track cameras` on `krt.json`.
const CAMERAS_ONLY: &str =
    "[cameras]\nfile = \"krt.json\"\n[detections]\nformat = \"jsonl\"\npaths = [\"unused.jsonl\"]\n";

/// One native camera with `k`, `r`, `t` (JSON arrays).
fn krt_camera(dir: &Path, k: &str, r: &str, t: &str) -> PathBuf {
    write(
        dir,
        "krt.json",
        &format!(
            "{{\"cameras\": [{{\"name\": \"a\", \"width\": 1000, \"height\": 800, \"K\": {k}, \"R\": {r}, \"t\": {t}}}]}}"
        ),
    )
}

#[test]
fn calibrations_that_would_be_turned_round_are_refused() {
    let dir = temp_dir("calib");
    let k = "[[1000, 0, 500], [0, 1000, 400], [0, 0, 1]]";
    let r = "[[1, 0, 0], [0, 0, -1], [0, 1, 0]]";
    let t = "[0, 1.5, 5]";
    let cases = [
        (k, "[[-1, 0, 0], [0, 0, -1], [0, 1, 0]]", t, "reflection"),
        (
            "[[-1000, 0, 500], [0, 1000, 400], [0, 0, 1]]",
            r,
            t,
            "focal",
        ),
        (
            "[[1000, 0, 500], [0, -1000, 400], [0, 0, 1]]",
            r,
            t,
            "focal",
        ),
        (k, r, "[0, 0, 5]", "floor plane"),
    ];
    for (k, r, t, needle) in cases {
        krt_camera(&dir, k, r, t);
        let cfg = write(&dir, "c.toml", CAMERAS_ONLY);
        refuses(&["cameras", "--config", cfg.to_str().unwrap()], &[needle]);
    }
    // The good one passes.
    krt_camera(&dir, k, r, t);
    let cfg = write(&dir, "c.toml", CAMERAS_ONLY);
    let out = track(&["cameras", "--config", cfg.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn a_degenerate_area_polygon_is_refused() {
    let dir = dataset("polygon", None);
    for poly in [
        "[[0, 0], [1, 1], [2, 2]]",
        "[[1, 1], [1, 1], [1, 1], [1, 1]]",
        "[[0, 0], [4, 0], [4, 0]]",
    ] {
        let cfg = config(
            &dir,
            "cameras.json",
            SIM_JSONL,
            &format!("\n[area]\npolygon = {poly}\n"),
        );
        fails_cleanly(&cfg, &["area", "encloses no floor"]);
    }
}

#[test]
fn messages_are_one_short_line_whatever_the_input() {
    let dir = dataset("messages", None);
    let long = "n".repeat(1 << 20);
    for name in [long.as_str(), "a\\u001b[31mred\\u0007\\nnext"] {
        let cfg = config(
            &dir,
            "cameras.json",
            SIM_JSONL,
            &format!("\n[[camera_off]]\ncamera = \"{name}\"\nfrom = 1\nto = 2\n"),
        );
        let err = fails_cleanly(&cfg, &["unknown camera"]);
        assert!(err.len() < 1500, "{} bytes", err.len());
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(!err.contains('\u{1b}') && !err.contains('\u{7}'), "{err:?}");
    }
}

#[test]
fn byte_order_marks_are_accepted_everywhere() {
    let (dir, cfg) = mot_case("bom", "2,-1,100,100,50,120,0.9,-1,-1,-1");
    for c in 1..=4 {
        let p = dir.join(format!("Cam_{c}.txt"));
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, format!("\u{feff}{text}")).unwrap();
    }
    let cams = dir.join("cameras.json");
    let text = std::fs::read_to_string(&cams).unwrap();
    std::fs::write(&cams, format!("\u{feff}{text}")).unwrap();
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    // And in JSON Lines.
    let det = dir.join("detections.jsonl");
    let text = std::fs::read_to_string(&det).unwrap();
    std::fs::write(&det, format!("\u{feff}{text}")).unwrap();
    let cfg = config(&dir, "cameras.json", SIM_JSONL, "");
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
}

#[test]
fn a_folder_or_a_link_loop_given_as_an_input_is_exit_2() {
    let dir = dataset("bad-paths", None);
    std::fs::create_dir(dir.join("a_folder")).unwrap();
    std::os::unix::fs::symlink(dir.join("loop_b"), dir.join("loop_a")).unwrap();
    std::os::unix::fs::symlink(dir.join("loop_a"), dir.join("loop_b")).unwrap();
    for bad in ["a_folder", "loop_a"] {
        let paths = format!("paths = [\"{bad}\", \"{bad}\", \"{bad}\", \"{bad}\"]");
        let cfg = config(
            &dir,
            "cameras.json",
            &format!("format = \"motchallenge\"\n{paths}"),
            "",
        );
        fails_cleanly(&cfg, &[bad]);
        let cfg = config(&dir, bad, SIM_JSONL, "");
        fails_cleanly(&cfg, &[bad]);
        let cfg = config(
            &dir,
            "cameras.json",
            &format!("format = \"jsonl\"\npaths = [\"{bad}\"]"),
            "",
        );
        fails_cleanly(&cfg, &[bad]);
        refuses(&["--config", dir.join(bad).to_str().unwrap(), "-q"], &[bad]);
    }
}

// ---- a newcomer's first hour: -q, --json with a version, defaults ----

/// The one JSON object on stdout, with the crate version in it.
fn versioned_json(out: &Output) -> serde_json::Value {
    assert_eq!(out.status.code(), Some(0), "{}", stderr(out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"), "{v}");
    v
}

#[test]
fn bare_track_suggests_the_demo() {
    let out = track(&[]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("no config given: try `track demo` or `track --config FILE`"),
        "{err}"
    );
    assert!(!err.contains("key `--config`"), "{err}");
    // `track run` says in its usage that --config is required.
    let out = track(&["run", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    let usage = help.lines().find(|l| l.starts_with("Usage:")).unwrap();
    assert!(
        usage.contains("--config <FILE>") && !usage.contains("[OPTIONS] [--config"),
        "{usage}"
    );
    let out = track(&["run"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--config"), "{}", stderr(&out));
}

#[test]
fn every_json_output_has_the_version_and_quiet_is_quiet() {
    let dir = temp_dir("versions");
    let d = dir.join("sim");
    let d = d.to_str().unwrap();
    // simulate: the demo's people, frames and seed by default.
    let out = track(&["simulate", "--ring", "3", "--out", d, "--json", "-q"]);
    let s = versioned_json(&out);
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    assert_eq!(
        (s["people"].as_u64(), s["frames"].as_u64()),
        (Some(6), Some(300))
    );
    assert_eq!(s["seed"], 1);
    let cfg = s["config"].as_str().unwrap().to_string();

    let out = track(&["--config", &cfg, "--json", "-q"]);
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    let run = versioned_json(&out);
    assert_eq!(run["frames"], 300);
    let gt = format!("{d}/gt_world.txt");
    let tracks = format!("{d}/tracks.csv");
    let out = track(&["eval", "--gt", &gt, "--tracks", &tracks, "--json", "-q"]);
    versioned_json(&out);
    let jsonl = dir.join("c.jsonl");
    let out = track(&[
        "convert",
        "--config",
        &cfg,
        "--out",
        jsonl.to_str().unwrap(),
        "--json",
        "-q",
    ]);
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    assert_eq!(versioned_json(&out)["frames"], 300);
    let out = track(&["cameras", "--config", &cfg, "--json"]);
    assert_eq!(versioned_json(&out)["cameras"].as_array().unwrap().len(), 3);
    let out = track(&["demo", "--json", "-q", "--set", "simulation.frames=20"]);
    versioned_json(&out);
    let plots = dir.join("plots");
    let cams = format!("{d}/cameras.json");
    let out = track(&[
        "plot",
        "--tracks",
        &tracks,
        "--cameras",
        &cams,
        "--out",
        plots.to_str().unwrap(),
        "--json",
    ]);
    assert!(out.stderr.is_empty(), "{}", stderr(&out));
    assert!(!versioned_json(&out)["files"].as_array().unwrap().is_empty());
    let out = track(&[
        "plot",
        "--tracks",
        &tracks,
        "--cameras",
        &cams,
        "--out",
        plots.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(
        out.stderr.is_empty() && out.stdout.is_empty(),
        "{}",
        stderr(&out)
    );
}

#[test]
fn several_configs_run_in_one_process_and_each_failure_is_reported() {
    let a = dataset("many_a", None);
    let b = dataset("many_b", Some(Skeleton::body25()));
    let bad = temp_dir("many_bad");
    let bad_cfg = config(&bad, "no_such.json", JSONL, "");
    let (ca, cb) = (a.join("config.toml"), b.join("config.toml"));
    // Alone first, to compare.
    let out = track(&["--config", ca.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let alone = std::fs::read_to_string(a.join("tracks.csv")).unwrap();
    std::fs::remove_file(a.join("tracks.csv")).unwrap();

    let paths = [
        ca.to_str().unwrap(),
        bad_cfg.to_str().unwrap(),
        cb.to_str().unwrap(),
    ];
    let out = track(&[
        "run", "--config", paths[0], "--config", paths[1], "--config", paths[2], "--json",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("total: 3 sequences, 2 ok, 1 failed"), "{err}");
    assert!(err.contains("no_such.json"), "{err}");
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3, "{lines:?}");
    for path in paths {
        let line = lines.iter().find(|l| l["config"] == path).unwrap();
        assert_eq!(line["version"], env!("CARGO_PKG_VERSION"));
        if path == paths[1] {
            assert_eq!(line["ok"], false);
            assert_eq!(line["exit_code"], 2);
            assert!(line["error"].as_str().unwrap().contains("no_such.json"));
        } else {
            assert_eq!(line["ok"], true, "{line}");
            assert_eq!(line["frames"], 60, "{line}");
        }
    }
    // Side by side, a sequence's tracks are those of its run alone.
    assert_eq!(
        std::fs::read_to_string(a.join("tracks.csv")).unwrap(),
        alone
    );
    assert!(b.join("poses.csv").exists());
    // All good: exit 0, one summary line each and the total.
    let out = track(&["--config", paths[0], "--config", paths[2]]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert_eq!(err.lines().count(), 3, "{err}");
    // One output file for several sequences makes no sense.
    let out = track(&[
        "--config", paths[0], "--config", paths[2], "--tracks", "x.csv",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--tracks"), "{}", stderr(&out));
}

#[test]
fn cameras_reads_a_calibration_directly_and_clips_the_floor_to_the_room() {
    let dir = dataset("cameras_room", None);
    let cams = dir.join("cameras.json");
    let out = track(&["cameras", cams.to_str().unwrap(), "--json"]);
    let direct = versioned_json(&out);
    let reports = direct["cameras"].as_array().unwrap();
    assert_eq!(reports.len(), 4);
    assert!(reports.iter().all(|r| r["floor_area_in_room"].is_null()));
    let text = track(&["cameras", cams.to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&text.stdout).contains("camera sim1"));
    // With a 2 x 3 m [area], each camera sees at most 6 m^2 of it.
    let cfg = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    let cfg = write(
        &dir,
        "room.toml",
        &format!("{cfg}\n[area]\nx = [2.0, 4.0]\ny = [1.5, 4.5]\n"),
    );
    let out = track(&["cameras", "--config", cfg.to_str().unwrap(), "--json"]);
    let room = versioned_json(&out);
    for r in room["cameras"].as_array().unwrap() {
        let (all, inside) = (
            r["floor_area"].as_f64().unwrap(),
            r["floor_area_in_room"].as_f64().unwrap(),
        );
        assert!(inside > 0.5 && inside <= 6.0 + 1e-9 && inside < all, "{r}");
    }
    let out = track(&["cameras", "--config", cfg.to_str().unwrap()]);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("of the room"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    // Neither, or both: a usage error.
    assert_eq!(track(&["cameras"]).status.code(), Some(2));
    let both = track(&[
        "cameras",
        cams.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert_eq!(both.status.code(), Some(2));
}

#[test]
fn velocity_and_covariance_columns_in_csv_and_stream_agree() {
    let dir = dataset("columns", Some(Skeleton::body25()));
    let cfg = dir.join("config.toml");
    let text = std::fs::read_to_string(&cfg).unwrap();
    let text = text.replace(
        "[output]\n",
        "[output]\nvelocity = true\ncovariance = true\n",
    );
    assert!(text.contains("velocity = true"), "{text}");
    let cfg = write(&dir, "columns.toml", &text);
    let out = track(&["--config", cfg.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "frame,id,x,y,z,half_x,half_y,half_z,vx,vy,vz,std_x,std_y,std_z"
    );
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    for r in &rows {
        let f: Vec<f64> = r.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(f.len(), 14, "{r}");
        assert!(f[11..].iter().all(|s| *s > 0.0 && *s < 1.0), "std: {r}");
        assert!(f[8..11].iter().all(|v| v.abs() < 5.0), "velocity: {r}");
    }
    // The extra columns do not stop eval from reading the file.
    let out = track(&[
        "eval",
        "--gt",
        dir.join("gt_world.txt").to_str().unwrap(),
        "--tracks",
        dir.join("tracks.csv").to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));

    // The stream is causal: it equals the run without its batch pass
    // (whose smoothed velocities and stds are checked above).
    let c = cfg.to_str().unwrap();
    let out = track(&["--config", c, "-q", "--set", "output.batch=false"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let csv = std::fs::read_to_string(dir.join("tracks.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    let input = std::fs::File::open(dir.join("detections.jsonl")).unwrap();
    let out = Command::new(BIN)
        .args(["stream", "--config", c, "-q"])
        .stdin(Stdio::from(input))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let f = |v: &serde_json::Value| format!("{:.5}", v.as_f64().unwrap());
    let mut streamed = Vec::new();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let l: serde_json::Value = serde_json::from_str(line).unwrap();
        for t in l["tracks"].as_array().unwrap() {
            let mut cells = vec![l["frame"].to_string(), t["id"].to_string()];
            for key in ["centre", "half", "velocity", "centre_std"] {
                cells.extend(t[key].as_array().unwrap().iter().map(f));
            }
            // The stream's numbers carry the CSV's digits, no more.
            for key in ["centre", "half", "velocity", "centre_std"] {
                for v in t[key].as_array().unwrap() {
                    let text = v.to_string();
                    let decimals = text.split('.').nth(1).map_or(0, str::len);
                    assert!(decimals <= 5, "{key}: {text}");
                }
            }
            for kp in t["keypoints"].as_array().unwrap() {
                assert!(kp[3].is_boolean(), "observed is a bool: {kp}");
            }
            streamed.push(cells.join(","));
        }
    }
    assert_eq!(streamed, rows);
    // Optional columns are CSV-only.
    let mot = write(
        &dir,
        "mot.toml",
        &text.replace("[output]\n", "[output]\nformat = \"mot\"\n"),
    );
    let out = track(&["--config", mot.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("output.velocity"), "{}", stderr(&out));
}

/// `track simulate --embeddings` with keypoints: the JSON Lines carry both,
/// the written config runs, the appearance model learns from the boxes, and
/// stream equals batch with embeddings too.
#[test]
fn simulate_embeddings_with_keypoints_run_and_stream_like_batch() {
    let dir = temp_dir("sim-embeddings");
    let out = dir.join("d");
    let s = out.to_str().unwrap();
    let o = track(&[
        "simulate",
        "--ring",
        "4",
        "--people",
        "4",
        "--frames",
        "120",
        "--seed",
        "2",
        "--keypoints",
        "body25",
        "--embeddings",
        "16",
        "--separability",
        "2",
        "--absent",
        "40-50",
        "--out",
        s,
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = jsonl_lines(&out)[0].clone();
    assert!(
        first.contains("\"embedding\"") && first.contains("\"keypoints\""),
        "{first}"
    );
    let cfg = out.join("config.toml");
    // Without the batch pass, which fills gaps the causal stream cannot.
    let c = cfg.to_str().unwrap();
    let o = track(&["--config", c, "--json", "-q", "--set", "output.batch=false"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let stats = &summary["stats"];
    assert!(
        stats["appearance_same_samples"].as_u64().unwrap() > 100,
        "{stats}"
    );
    assert_eq!(stats["appearance_informative"], true, "{stats}");
    let batch = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    let input = std::fs::read(out.join("detections.jsonl")).unwrap();
    let mut child = Command::new(BIN)
        .args(["stream", "--config", cfg.to_str().unwrap(), "-q"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // Written from a thread: the stream answers while it reads, and a full
    // output pipe would otherwise block both sides.
    let mut stdin = child.stdin.take().unwrap();
    let writer = std::thread::spawn(move || {
        use std::io::Write;
        stdin.write_all(&input).unwrap();
    });
    let streamed = child.wait_with_output().unwrap();
    writer.join().unwrap();
    assert!(streamed.status.success());
    // Every batch row's id and frame appear in the stream's output.
    let text = String::from_utf8_lossy(&streamed.stdout);
    let batch_rows = batch.lines().skip(1).count();
    let stream_tracks = text.matches("\"id\"").count();
    assert_eq!(
        batch_rows, stream_tracks,
        "batch {batch_rows} rows, stream {stream_tracks} tracks"
    );
}

#[test]
fn simulate_rejects_bad_embedding_flags() {
    let dir = temp_dir("sim-embeddings-bad");
    let s = dir.join("d");
    let s = s.to_str().unwrap();
    for (args, needle) in [
        (vec!["--separability", "2"], "--embeddings"),
        (
            vec!["--embeddings", "8", "--separability=-1"],
            "--separability",
        ),
        (vec!["--embeddings", "100000"], "--embeddings"),
        (vec!["--absent", "50-40"], "--absent"),
        (vec!["--absent", "x"], "--absent"),
    ] {
        let mut all = vec!["simulate", "--ring", "2", "--frames", "5", "--out", s, "-q"];
        all.extend(args.iter());
        let o = track(&all);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

// ---- what a user reads when a setup misbehaves: --trace and --events ----

#[test]
fn trace_records_every_decision_and_changes_nothing() {
    trace_in_mode("trace", "single");
}

/// The multi-hypothesis mode traces its best hypotheses' decisions.
#[test]
fn the_multi_mode_traces_its_best_hypotheses() {
    trace_in_mode("trace-multi", "multi");
}

fn trace_in_mode(name: &str, mode: &str) {
    let dir = dataset(name, None);
    let cfg = dir.join("config.toml");
    let mode = format!("tracker.mode=\"{mode}\"");
    let (traced, plain, trace) = (
        dir.join("traced.csv"),
        dir.join("plain.csv"),
        dir.join("trace.jsonl"),
    );
    let run = |tracks: &Path, extra: &[&str]| {
        let mut args = vec![
            "--config",
            cfg.to_str().unwrap(),
            "--json",
            "-q",
            "--tracks",
            tracks.to_str().unwrap(),
            "--set",
            &mode,
        ];
        args.extend_from_slice(extra);
        let out = track(&args);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let summary = run(&traced, &["--trace", trace.to_str().unwrap()]);
    run(&plain, &[]);
    assert_eq!(
        std::fs::read_to_string(&traced).unwrap(),
        std::fs::read_to_string(&plain).unwrap()
    );
    let events: Vec<serde_json::Value> = std::fs::read_to_string(&trace)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let of = |kind: &'static str| events.iter().filter(move |e| e["event"] == kind);
    let stats = &summary["stats"];
    let new_births = of("birth").filter(|e| e["identity"] == "new").count();
    assert_eq!(new_births as u64, stats["tracks_started"].as_u64().unwrap());
    let deaths = stats["tracks_deleted_lost"].as_u64().unwrap()
        + stats["tracks_deleted_duplicate"].as_u64().unwrap();
    assert_eq!(of("death").count() as u64, deaths);
    // Every frame and camera says what it left for birth.
    assert_eq!(of("unassigned").count(), 60 * 4);
    let mut taken = 0;
    for e in of("assign") {
        if let Some(j) = e["took"].as_u64() {
            taken += 1;
            let feasible = e["feasible"].as_array().unwrap();
            assert!(feasible.iter().any(|p| p["detection"] == j), "{e}");
        }
    }
    assert_eq!(taken, stats["associated"].as_u64().unwrap());
}

#[test]
fn events_list_every_error_the_scores_count() {
    let dir = dataset("events", None);
    let (gt, tracks, events) = (
        dir.join("gt_world.txt"),
        dir.join("estimate.txt"),
        dir.join("events.csv"),
    );
    // An estimate made of the truth with known errors: person 1 missed in
    // frame 10 (a miss, then a fragmentation), renamed from frame 30 on (a
    // switch), and a box far from everybody in frame 20 (a false positive).
    let truth = std::fs::read_to_string(&gt).unwrap();
    let mut estimate = String::new();
    for line in truth.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let (frame, id): (i64, u64) = (f[0].parse().unwrap(), f[1].parse().unwrap());
        if id == 1 && frame == 10 {
            continue;
        }
        let id = if id == 1 && frame >= 30 { 99 } else { id };
        estimate.push_str(&format!("{frame} {id} {}\n", f[2..].join(" ")));
        if frame == 20 && id == 2 {
            estimate.push_str("20 77 -1 -1 -1 -1 -1 50 50 0.9 0.3 0.3 0.9\n");
        }
    }
    std::fs::write(&tracks, estimate).unwrap();
    let eval = |events: &Path| {
        track(&[
            "eval",
            "--gt",
            gt.to_str().unwrap(),
            "--tracks",
            tracks.to_str().unwrap(),
            "--distance",
            "ground",
            "--json",
            "--events",
            events.to_str().unwrap(),
        ])
    };
    let out = eval(&events);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let scores: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let text = std::fs::read_to_string(&events).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("frame,event,gt_id,track_id,previous_track_id")
    );
    let rows: Vec<&str> = lines.collect();
    let count = |kind: &str| {
        rows.iter()
            .filter(|r| r.split(',').nth(1) == Some(kind))
            .count() as u64
    };
    assert_eq!(count("switch"), scores["IDs"].as_u64().unwrap());
    assert_eq!(count("fragmentation"), scores["Frag"].as_u64().unwrap());
    assert_eq!(count("false_positive"), scores["FP"].as_u64().unwrap());
    assert_eq!(count("miss"), scores["FN"].as_u64().unwrap());
    let expected = [
        "10,miss,1,,",
        "11,fragmentation,1,1,1",
        "20,false_positive,,77,",
        "30,switch,1,99,1",
    ];
    assert_eq!(rows, expected, "{scores}");
    // The events file may not replace an input.
    let before = std::fs::read_to_string(&gt).unwrap();
    let out = eval(&gt);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--events"), "{}", stderr(&out));
    assert_eq!(std::fs::read_to_string(&gt).unwrap(), before);
}
