//! Reproduces the independently computed scores in `../shared/fixtures/`
//! (py-motmetrics 1.4.0 for CLEAR MOT and IDF1, an independent OSPA(2), and
//! the Shelf PCP / MPJPE protocol). Expected numbers are read at test time;
//! without `../shared` the tests say `skipped:` and pass.

use std::path::{Path, PathBuf};

use serde_json::Value;
use track::eval::mot::{self, Distance};
use track::eval::pose::{self, JointSet};

/// `../shared/fixtures/<rel>`, or `None` (after saying `skipped:`) when the
/// shared fixtures are not beside the project.
fn fixture(rel: &str, test: &str) -> Option<PathBuf> {
    super::paths::shared(&format!("fixtures/{rel}"), test)
}

fn expected(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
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
    let Some(dir) = fixture("mot", "mot_fixture_scores_reproduce") else {
        return;
    };
    let all = expected(&dir.join("expected.json"));
    let gt = mot::read_boxes(&dir.join("gt.txt")).unwrap();
    let mut failures = Vec::new();
    let files = all.as_object().expect("expected.json is an object");
    assert!(!files.is_empty());
    for (file, protocols) in files {
        let est = mot::read_boxes(&dir.join(file)).unwrap();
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

#[test]
fn pose_fixture_scores_reproduce() {
    let test = "pose_fixture_scores_reproduce";
    let (Some(dir), Some(gt)) = (
        fixture("pose", test),
        super::paths::shared("data/shelf/gt_pose3d.csv", test),
    ) else {
        return;
    };
    let want = expected(&dir.join("expected.json"));
    let gt = pose::read_poses(&gt).unwrap();
    let est = pose::read_poses(&dir.join("est_shelf15.csv")).unwrap();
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

/// `tests/data/eval/pose_ap_reference.json`: AP@25-150, recall, precision,
/// FP per frame, MPJPE, PCK and identity scores of the generic protocol, as
/// computed by the independent scorer `tests/scripts/pose_ap_expected.py`
/// (numpy, scipy). Cases whose files are under `../shared` are skipped when
/// it is missing.
#[test]
fn generic_pose_scores_reproduce_the_python_scorer() {
    const COUNTS: [&str; 7] = [
        "frames",
        "gt_poses",
        "est_poses",
        "matched",
        "fp",
        "fn",
        "id_switches",
    ];
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let path = root.join("tests/data/eval/pose_ap_reference.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let all: Value = serde_json::from_str(&text).unwrap();
    let cases = all["cases"].as_object().expect("`cases` is an object");
    assert!(cases.len() >= 2);
    let mut failures = Vec::new();
    let mut scored = 0;
    for (name, case) in cases {
        let gt_path = root.join(case["gt"].as_str().unwrap());
        let est_path = root.join(case["est"].as_str().unwrap());
        if !gt_path.exists() || !est_path.exists() {
            eprintln!(
                "skipped: {name}: {} or {} missing",
                gt_path.display(),
                est_path.display()
            );
            continue;
        }
        let (gt, est, joints) = pose::read_generic_pair(&gt_path, &est_path, None).unwrap();
        let got = pose::evaluate_generic(
            &gt.rows,
            &est.rows,
            joints,
            &track::eval::pose_match::MatchOptions::default(),
        );
        eprintln!("{name}\n{}", track::eval::pose_match::format_table(&got));
        let got = serde_json::to_value(&got).unwrap();
        let want = &case["scores"];
        for (key, w) in want.as_object().unwrap() {
            let values: Vec<(String, &Value, &Value)> = match w {
                Value::Object(m) => m
                    .iter()
                    .map(|(k, v)| (format!("{key} {k}"), &got[key][k], v))
                    .collect(),
                _ => vec![(key.clone(), &got[key], w)],
            };
            let count = COUNTS.contains(&key.as_str());
            for (what, g, w) in values {
                let tag = format!("{name} {what}");
                match (g.as_f64(), w.as_f64()) {
                    (Some(g), Some(w)) if !count => close(&mut failures, tag, g, w, 0.01),
                    _ if g == w => {}
                    _ => failures.push(format!("{tag}: got {g}, expected {w}")),
                }
            }
        }
        scored += 1;
    }
    assert!(scored >= 1, "no case scored");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `tests/data/eval/<rel>` relative to the crate root.
fn eval_data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/eval")
        .join(rel)
}

/// Checks HOTA, DetA, AssA, LocA (to 0.01 percent) and MT, PT, ML, Frag
/// (exactly) of every estimate in `group` of `tests/data/eval/hota_reference.json`
/// (TrackEval 1.3.0 and py-motmetrics 1.4.0, see `tests/scripts/hota_expected.py`)
/// against `gt`, reading estimate `file` from `folder(file)`.
fn hota_group_reproduces(group: &str, gt: &std::path::Path, folder: impl Fn(&str) -> PathBuf) {
    let path = eval_data("hota_reference.json");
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
    let Some(dir) = fixture("mot", "hota_fixture_scores_reproduce") else {
        return;
    };
    hota_group_reproduces("fixtures", &dir.join("gt.txt"), |f| dir.join(f));
}

#[test]
fn hota_synthetic_scores_reproduce() {
    hota_group_reproduces("synthetic", &eval_data("synth_gt.txt"), eval_data);
}
