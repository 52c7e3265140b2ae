//! Regressions on the recorded CMC inputs shipped in `data/` (FairMOT boxes
//! and calibrations, no ground truth): they run on every clone, without
//! `../shared`.
//!
//! Two checks per sequence, through the same library path as `track
//! --config configs/cmcN.toml`:
//! - identities: at least one per person of the sequence (people are not
//!   merged) and at most today's count plus about a fifth (people who jump,
//!   fall or hide keep their identity);
//! - the tracks written equal the committed golden file
//!   `data/golden/cmcN_tracks.csv` row for row, to 1e-4 m (the CSV's last
//!   digit, room for other platforms' rounding, none for a changed
//!   decision): the online output, with the batch pass off; and
//!   `data/golden/cmcN_batch_tracks.csv`, what `track run` writes with
//!   every part of the batch pass on (docs/batch.md; by default the box
//!   parts but the square footprint are off, so a boxes-only run writes
//!   the online centres). A change that alters the tracker's output on purpose
//!   rewrites them with `TRACK_BLESS=1 cargo test recorded` and says why in
//!   its commit.

use std::path::Path;
use track::app::config::Config;
use track::app::pipeline::{self, RunOptions};

use super::paths;

/// (config, people in the sequence, most identities accepted). CMC1 and
/// CMC2 started 3 and 10, CMC3-5 17, 4 and 12 when the limits were set
/// (16, 4 and 13 with `shape_noise` 0.2).
const SEQUENCES: [(&str, usize, usize); 5] = [
    ("cmc1", 3, 3),
    ("cmc2", 10, 12),
    ("cmc3", 15, 20),
    ("cmc4", 3, 5),
    ("cmc5", 7, 14),
];

/// Tolerance on every coordinate and half-axis, metres.
const TOLERANCE: f64 = 1e-4;

/// Runs `configs/<name>.toml` writing its tracks into `dir/<file>`, online
/// (the batch pass off: the tracker's own output) or with every part of
/// the batch pass on;
/// returns (identities started, identities output).
fn run(name: &str, dir: &Path, file: &str, batch: bool) -> (usize, usize) {
    let mut cfg = Config::load(&paths::root().join(format!("configs/{name}.toml"))).unwrap();
    if batch {
        super::batch::all_on(&mut cfg);
    } else {
        super::batch::online(&mut cfg);
    }
    cfg.output.tracks = Some(dir.join(file));
    cfg.output.poses = None;
    let s = pipeline::run(&cfg, &RunOptions::default()).unwrap();
    (s.tracks_started, s.tracks_output)
}

/// The rows of a tracks CSV as (frame, id, values).
fn rows(path: &Path) -> Vec<(i64, u64, Vec<f64>)> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let values = f[2..].iter().map(|v| v.parse().unwrap()).collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap(), values)
        })
        .collect()
}

/// The first difference between two track files beyond [`TOLERANCE`].
fn first_difference(got: &Path, want: &Path) -> Option<String> {
    let (g, w) = (rows(got), rows(want));
    for (i, (a, b)) in g.iter().zip(&w).enumerate() {
        let same_key = a.0 == b.0 && a.1 == b.1;
        let close = a.2.len() == b.2.len()
            && a.2
                .iter()
                .zip(&b.2)
                .all(|(x, y)| (x - y).abs() <= TOLERANCE);
        if !(same_key && close) {
            return Some(format!("row {}: got {a:?}, golden {b:?}", i + 1));
        }
    }
    (g.len() != w.len()).then(|| format!("{} rows, golden has {}", g.len(), w.len()))
}

#[test]
fn recorded_sequences_keep_their_identities_and_tracks() {
    let bless = std::env::var_os("TRACK_BLESS").is_some();
    let dir = std::env::temp_dir().join(format!("track-recorded-{}", std::process::id()));
    let mut failures = Vec::new();
    for (name, people, most) in SEQUENCES {
        let out = dir.join(name);
        std::fs::create_dir_all(&out).unwrap();
        for (file, batch) in [("tracks.csv", false), ("batch_tracks.csv", true)] {
            let (started, output) = run(name, &out, file, batch);
            eprintln!("{name} {file}: {started} identities started, {output} output");
            if output < people || started > most {
                failures.push(format!(
                    "{name} {file}: {started} started / {output} output for {people} people (at most {most})"
                ));
            }
            let golden = paths::data(&format!("golden/{name}_{file}"));
            if bless {
                std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
                std::fs::copy(out.join(file), &golden).unwrap();
            } else if let Some(d) = first_difference(&out.join(file), &golden) {
                failures.push(format!(
                    "{name}: {file} differs from {}: {d} (an intended change re-blesses with TRACK_BLESS=1)",
                    golden.display()
                ));
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn golden_comparison_sees_a_moved_track() {
    let dir = std::env::temp_dir().join(format!("track-golden-self-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let header = "frame,id,x,y,z,half_x,half_y,half_z\n";
    let a = dir.join("a.csv");
    let b = dir.join("b.csv");
    std::fs::write(&a, format!("{header}1,1,2.00000,1.0,0.9,0.3,0.3,0.9\n")).unwrap();
    std::fs::write(&b, format!("{header}1,1,2.00005,1.0,0.9,0.3,0.3,0.9\n")).unwrap();
    assert_eq!(first_difference(&a, &b), None);
    std::fs::write(&b, format!("{header}1,1,2.00100,1.0,0.9,0.3,0.3,0.9\n")).unwrap();
    assert!(first_difference(&a, &b).is_some());
    std::fs::write(&b, format!("{header}1,2,2.00000,1.0,0.9,0.3,0.3,0.9\n")).unwrap();
    assert!(first_difference(&a, &b).is_some());
    std::fs::write(&b, header).unwrap();
    assert!(first_difference(&a, &b).is_some());
    std::fs::remove_dir_all(&dir).ok();
}
