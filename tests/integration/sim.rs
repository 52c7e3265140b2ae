//! Integration tests of the scene simulator: determinism, consistency of the
//! ground truth with the detections, plausible motion, and the dataset files.

use std::path::Path;

use nalgebra::{Matrix3x4, Vector3};
use track::model::skeleton::Skeleton;
use track::sim::sensor::ellipsoid_box;
use track::sim::{ring_cameras, simulate, write_dataset, SimConfig, SimFrame, Truth};
use track::Camera;

fn quiet(people: usize, frames: usize) -> SimConfig {
    SimConfig {
        people,
        frames,
        seed: 11,
        miss: 0.0,
        false_positives: 0.0,
        box_noise: 0.0,
        keypoint_noise: 0.0,
        skeleton: Some(Skeleton::body25()),
        area: [0.0, 6.0, 0.0, 6.0],
        ..SimConfig::default()
    }
}

fn inside_image(cam: &Camera, b: &[f64; 4]) -> bool {
    b[0] >= 0.0 && b[1] >= 0.0 && b[0] + b[2] <= cam.width && b[1] + b[3] <= cam.height
}

fn intersects(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3]
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

#[test]
fn same_seed_same_output_different_seed_different() {
    let cams = ring_cameras(4, 6.0, 6.0);
    let cfg = SimConfig {
        people: 5,
        frames: 120,
        seed: 7,
        skeleton: Some(Skeleton::coco17()),
        ..SimConfig::default()
    };
    let a: Vec<SimFrame> = simulate(&cams, &cfg).collect();
    let b: Vec<SimFrame> = simulate(&cams, &cfg).collect();
    assert_eq!(a.len(), 120);
    assert_eq!(a, b);
    let c: Vec<SimFrame> = simulate(
        &cams,
        &SimConfig {
            seed: 8,
            ..cfg.clone()
        },
    )
    .collect();
    assert_ne!(a, c);
    // The motion has its own random stream: detector settings leave it alone.
    let d: Vec<SimFrame> = simulate(&cams, &SimConfig { miss: 0.5, ..cfg }).collect();
    assert!(a.iter().zip(&d).all(|(x, y)| x.truth == y.truth));
}

#[test]
fn noise_free_detections_match_the_truth_exactly() {
    let cams = ring_cameras(4, 6.0, 6.0);
    let mut matched = 0;
    for sf in simulate(&cams, &quiet(4, 150)) {
        for (cam, view) in cams.iter().zip(&sf.frame.views) {
            let dets = view.as_ref().expect("all cameras on");
            let boxes: Vec<[f64; 4]> = sf
                .truth
                .iter()
                .map(|t| ellipsoid_box(cam, t.centre, t.half).unwrap())
                .collect();
            for (k, (t, b)) in sf.truth.iter().zip(&boxes).enumerate() {
                let alone = boxes
                    .iter()
                    .enumerate()
                    .all(|(m, o)| m == k || !intersects(b, o));
                let det = dets.iter().find(|d| close(&d.bbox, b, 1e-6));
                if inside_image(cam, b) && alone {
                    assert!(
                        det.is_some(),
                        "frame {}: {:?} not detected",
                        sf.frame.number,
                        t.id
                    );
                }
                if let Some(d) = det {
                    matched += 1;
                    check_keypoints(cam, t, &d.keypoints, &boxes, k);
                }
            }
            // No false positives: every detection is some person's box.
            for d in dets {
                assert!(boxes
                    .iter()
                    .any(|b| close(&d.bbox, b, 1e-6) || !inside_image(cam, b)));
                assert!((0.6..=0.99).contains(&d.score));
            }
        }
    }
    assert!(matched > 150 * 4 * 2, "only {matched} matches");
}

fn check_keypoints(cam: &Camera, t: &Truth, kps: &[[f64; 3]], boxes: &[[f64; 4]], me: usize) {
    assert_eq!(kps.len(), 25);
    for (j, k) in t.joints.iter().zip(kps) {
        let px = cam.project(&Vector3::from(*j)).unwrap();
        if k[2] > 0.0 {
            assert!(close(&k[..2], &[px.x, px.y], 1e-6), "{k:?} vs {px:?}");
            assert!((0.6..=0.95).contains(&k[2]));
        } else {
            let outside = px.x < 0.0 || px.y < 0.0 || px.x >= cam.width || px.y >= cam.height;
            let hidden = boxes.iter().enumerate().any(|(m, b)| {
                m != me
                    && px.x >= b[0]
                    && px.x <= b[0] + b[2]
                    && px.y >= b[1]
                    && px.y <= b[1] + b[3]
            });
            assert!(outside || hidden, "keypoint dropped without reason");
        }
    }
}

#[test]
fn people_stay_inside_walk_plausibly_and_keep_apart() {
    let area = [0.0, 8.0, 0.0, 6.0];
    let cfg = SimConfig {
        people: 8,
        frames: 2000,
        seed: 3,
        area,
        ..quiet(0, 0)
    };
    // No cameras: the motion alone.
    let frames: Vec<SimFrame> = simulate(&[], &cfg).collect();
    let (mut pairs, mut close_pairs) = (0usize, 0usize);
    let mut path = vec![0.0; cfg.people];
    let mut lowest = f64::INFINITY;
    for (f, sf) in frames.iter().enumerate() {
        assert_eq!(sf.truth.len(), 8);
        for (i, t) in sf.truth.iter().enumerate() {
            let [x, y, z] = t.centre;
            assert!(x >= area[0] && x <= area[1] && y >= area[2] && y <= area[3]);
            assert!((t.half[2] - z).abs() < 1e-12 && t.half[0] == 0.3);
            lowest = lowest.min(2.0 * z);
            if f > 0 {
                let p = frames[f - 1].truth[i].centre;
                let step = (x - p[0]).hypot(y - p[1]);
                assert!(step * cfg.fps < 2.2, "speed {} m/s", step * cfg.fps);
                path[i] += step;
            }
            for u in &sf.truth[i + 1..] {
                pairs += 1;
                if (x - u.centre[0]).hypot(y - u.centre[1]) <= 0.3 {
                    close_pairs += 1;
                }
            }
        }
    }
    assert!(
        close_pairs * 100 < pairs,
        "{close_pairs} of {pairs} pairs collide"
    );
    // 80 s at 1-1.5 m/s with stops: everybody covers real ground.
    assert!(path.iter().all(|&d| d > 30.0 && d < 125.0), "{path:?}");
    assert!(lowest < 1.4, "nobody crouched (lowest height {lowest})");
}

#[test]
fn camera_off_gives_none_over_its_range_only() {
    let cams = ring_cameras(3, 6.0, 6.0);
    let cfg = SimConfig {
        camera_off: vec![(1, 5, 10)],
        ..quiet(2, 15)
    };
    for sf in simulate(&cams, &cfg) {
        let n = sf.frame.number;
        assert_eq!(sf.frame.views.len(), 3);
        assert_eq!(
            sf.frame.views[1].is_none(),
            (5..=10).contains(&n),
            "frame {n}"
        );
        assert!(sf.frame.views[0].is_some() && sf.frame.views[2].is_some());
    }
}

#[test]
fn write_dataset_produces_parseable_files() {
    let dir = std::env::temp_dir().join(format!("track-sim-test-{}", std::process::id()));
    let cams = ring_cameras(3, 6.0, 6.0);
    let cfg = SimConfig {
        people: 2,
        frames: 20,
        seed: 5,
        skeleton: Some(Skeleton::body25()),
        camera_off: vec![(0, 3, 4)],
        ..SimConfig::default()
    };
    write_dataset(&cams, &cfg, &dir).unwrap();

    let jsonl = std::fs::read_to_string(dir.join("detections.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = jsonl
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3 * 20 - 2);
    assert!(lines
        .iter()
        .all(|l| l["frame"].as_i64().unwrap() >= 1 && l["camera"].is_string()));
    let dets: Vec<&serde_json::Value> = lines
        .iter()
        .flat_map(|l| l["detections"].as_array().unwrap())
        .collect();
    assert!(!dets.is_empty());
    assert!(dets.iter().all(|d| d["box"].as_array().unwrap().len() == 4
        && d["keypoints"].as_array().unwrap().len() == 25));

    let world = std::fs::read_to_string(dir.join("gt_world.txt")).unwrap();
    let rows: Vec<Vec<f64>> = world
        .lines()
        .map(|l| l.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 2 * 20);
    assert!(rows
        .iter()
        .all(|r| r.len() == 13 && r[2] == -1.0 && r[10] == 0.3));

    let pose = std::fs::read_to_string(dir.join("gt_pose3d.csv")).unwrap();
    let mut pose_lines = pose.lines();
    assert_eq!(pose_lines.next(), Some("frame,actor,joint,name,x,y,z"));
    assert_eq!(pose_lines.count(), 2 * 20 * 25);

    let cameras = read_cameras(&dir.join("cameras.json"));
    assert_eq!(cameras.len(), 3);
    let x = Vector3::new(1.0, 2.0, 1.0);
    let a = cameras[2].project(&x).unwrap();
    let b = cams[2].project(&x).unwrap();
    assert!((a - b).norm() < 1e-6);
    let toml = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    assert!(toml.contains("file = \"cameras.json\"") && toml.contains("[output]"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn invalid_config_is_reported() {
    let dir = std::env::temp_dir().join("track-sim-never-written");
    let cfg = SimConfig {
        miss: 1.5,
        ..SimConfig::default()
    };
    let err = write_dataset(&[], &cfg, &dir).unwrap_err();
    assert!(err.to_string().contains("miss"), "{err}");
}

/// Cameras from our `cameras.json` format.
fn read_cameras(path: &Path) -> Vec<Camera> {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["cameras"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let p: Vec<Vec<f64>> = serde_json::from_value(c["P"].clone()).unwrap();
            let m = Matrix3x4::from_fn(|r, k| p[r][k]);
            let (w, h) = (c["width"].as_f64().unwrap(), c["height"].as_f64().unwrap());
            Camera::from_projection(c["name"].as_str().unwrap(), w, h, m).unwrap()
        })
        .collect()
}

#[test]
fn person_at_cmc1_room_centre_is_seen_by_all_cameras() {
    let path = super::paths::data("cmc/CMC1/cameras.json");
    let cams = read_cameras(&path);
    assert_eq!(cams.len(), 4);
    let (cx, cy) = (7.67 / 2.0, 3.41 / 2.0);
    let cfg = SimConfig {
        area: [cx - 0.2, cx + 0.2, cy - 0.2, cy + 0.2],
        ..quiet(1, 10)
    };
    for sf in simulate(&cams, &cfg) {
        for (cam, view) in cams.iter().zip(&sf.frame.views) {
            let dets = view.as_ref().unwrap();
            assert_eq!(dets.len(), 1, "{} at frame {}", cam.name, sf.frame.number);
            assert!(dets[0].keypoints.iter().filter(|k| k[2] > 0.0).count() >= 20);
        }
    }
}

#[test]
fn ring_cameras_see_the_whole_area() {
    let (ax, ay) = (10.0, 4.0);
    let cams = ring_cameras(5, ax, ay);
    assert_eq!(cams.len(), 5);
    for cam in &cams {
        assert!(
            cam.centre.z > 3.0 - 1e-9 && cam.centre.z < 6.0,
            "{}",
            cam.centre.z
        );
        assert!(cam.width == 1920.0 && cam.height == 1080.0);
        for &(x, y) in &[
            (0.0, 0.0),
            (ax, 0.0),
            (0.0, ay),
            (ax, ay),
            (ax / 2.0, ay / 2.0),
        ] {
            for z in [0.0, 1.8] {
                let px = cam.project(&Vector3::new(x, y, z)).expect("in front");
                assert!(px.x > 0.0 && px.x < 1920.0 && px.y > 0.0 && px.y < 1080.0);
            }
        }
    }
}
