//! Reproduces the independently computed scores in `../shared/fixtures/`
//! (py-motmetrics 1.4.0 for CLEAR MOT and IDF1, an independent OSPA(2), and
//! the Shelf PCP / MPJPE protocol). Expected numbers are read at test time.

use std::path::PathBuf;

use serde_json::Value;
use track::eval::mot::{self, Distance};
use track::eval::pose::{self, JointSet};

/// `../shared/fixtures/<rel>` relative to the crate root.
fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/fixtures")
        .join(rel)
}

fn expected(rel: &str) -> Value {
    let path = fixture(rel);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn number(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("expected.json: `{key}` missing or not a number in {v}"))
}

/// Checks `got` against `want` to half a unit of the printed precision.
fn close(failures: &mut Vec<String>, what: String, got: f64, want: f64, tolerance: f64) {
    if (got - want).abs() > tolerance {
        failures.push(format!("{what}: got {got:.4}, expected {want}"));
    }
}

#[test]
fn mot_fixture_scores_reproduce() {
    let all = expected("mot/expected.json");
    let gt = mot::read_boxes(&fixture("mot/gt.txt")).unwrap();
    let mut failures = Vec::new();
    let files = all.as_object().expect("expected.json is an object");
    assert!(!files.is_empty());
    for (file, protocols) in files {
        let est = mot::read_boxes(&fixture(&format!("mot/{file}"))).unwrap();
        for (name, want) in protocols.as_object().unwrap() {
            let distance: Distance = name.parse().unwrap();
            let got = mot::evaluate(&gt, &est, distance, distance.default_threshold());
            let got_json = serde_json::to_value(&got).unwrap();
            let tag = |key: &str| format!("{file} {name} {key}");
            for key in ["MOTA", "IDF1"] {
                close(
                    &mut failures,
                    tag(key),
                    number(&got_json, key),
                    number(want, key),
                    0.005,
                );
            }
            close(
                &mut failures,
                tag("OSPA2"),
                got.ospa2,
                number(want, "OSPA2"),
                0.0005,
            );
            for key in ["FP", "FN", "IDs", "frames"] {
                if got_json[key] != want[key] {
                    failures.push(format!(
                        "{}: got {}, expected {}",
                        tag(key),
                        got_json[key],
                        want[key]
                    ));
                }
            }
            eprintln!("{file} {name}\n{}", mot::format_table(&got));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `../shared/data/<rel>` relative to the crate root.
fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(rel)
}

#[test]
fn pose_fixture_scores_reproduce() {
    let want = expected("pose/expected.json");
    let gt = pose::read_poses(&data("shelf/gt_pose3d.csv")).unwrap();
    let est = pose::read_poses(&fixture("pose/est_shelf15.csv")).unwrap();
    let got = pose::evaluate_shelf(&gt, &est, JointSet::Shelf15);
    eprintln!("{}", pose::format_table(&got));
    let got_json = serde_json::to_value(&got).unwrap();
    let mut failures = Vec::new();
    close(
        &mut failures,
        "pcp_average".into(),
        number(&got_json, "pcp_average"),
        number(&want, "pcp_average"),
        0.005,
    );
    for (group, tolerance) in [
        ("pcp_per_actor", 0.005),
        ("pcp_per_limb", 0.005),
        ("mpjpe_mm_per_actor", 0.05),
    ] {
        let keys = want[group]
            .as_object()
            .expect("expected.json group is an object");
        assert!(!keys.is_empty());
        for key in keys.keys() {
            close(
                &mut failures,
                format!("{group} {key}"),
                number(&got_json[group], key),
                number(&want[group], key),
                tolerance,
            );
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `tests/data/eval/<rel>` relative to the crate root.
fn eval_data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/eval")
        .join(rel)
}

/// Checks HOTA, DetA, AssA, LocA (to 0.01 percent) and MT, PT, ML, Frag
/// (exactly) of every estimate in `group` of `tests/data/eval/hota_expected.json`
/// (TrackEval 1.3.0 and py-motmetrics 1.4.0, see `tests/scripts/hota_expected.py`)
/// against `gt`, reading estimate `file` from `folder(file)`.
fn hota_group_reproduces(group: &str, gt: &std::path::Path, folder: impl Fn(&str) -> PathBuf) {
    let path = eval_data("hota_expected.json");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let all: Value = serde_json::from_str(&text).unwrap();
    let gt = mot::read_boxes(gt).unwrap();
    let files = all[group].as_object().expect("group is an object");
    assert!(!files.is_empty());
    let mut failures = Vec::new();
    for (file, protocols) in files {
        let est = mot::read_boxes(&folder(file)).unwrap();
        for (name, want) in protocols.as_object().unwrap() {
            let distance: Distance = name.parse().unwrap();
            let threshold = number(&all["thresholds"], name);
            let got = mot::evaluate(&gt, &est, distance, threshold);
            let got_json = serde_json::to_value(&got).unwrap();
            let tag = |key: &str| format!("{group} {file} {name} {key}");
            for key in ["HOTA", "DetA", "AssA", "LocA"] {
                close(
                    &mut failures,
                    tag(key),
                    number(&got_json, key),
                    number(want, key),
                    0.01,
                );
            }
            for key in ["MT", "PT", "ML", "Frag", "IDs", "FP", "FN"] {
                if got_json[key] != want[key] {
                    failures.push(format!(
                        "{}: got {}, expected {}",
                        tag(key),
                        got_json[key],
                        want[key]
                    ));
                }
            }
            eprintln!("{file} {name}\n{}", mot::format_table(&got));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn hota_fixture_scores_reproduce() {
    if !fixture("mot").is_dir() {
        println!("skipped: ../shared/fixtures/mot is missing");
        return;
    }
    hota_group_reproduces("fixtures", &fixture("mot/gt.txt"), |f| {
        fixture(&format!("mot/{f}"))
    });
}

#[test]
fn hota_synthetic_scores_reproduce() {
    hota_group_reproduces("synthetic", &eval_data("synth_gt.txt"), eval_data);
}
