//! The ecosystem's formats: detection readers (AlphaPose, MMPose,
//! EasyMocap), calibration readers (OpenCV/EasyMocap, anipose, Panoptic,
//! VoxelPose, ours), lens distortion, and the MOT / EasyMocap exports.
//! Fixtures in `tests/data/formats/` were written by hand from the format
//! descriptions; the Shelf equivalence test uses `../shared/data` when present.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Vector3};
use track::io::{self, CalibrationFormat, CalibrationOptions, DetectionFormat, ReadOptions};
use track::model::camera::Distortion;
use track::{Camera, Frame, Result, TrackEstimate};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/formats")
        .join(rel)
}

fn temp_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("track-formats-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Cameras `A` and `B` of the io fixtures.
fn two_cameras() -> Vec<Camera> {
    io::load_cameras(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/io/cameras.json"))
        .unwrap()
}

fn read(format: DetectionFormat, paths: &[PathBuf], opts: &ReadOptions) -> Result<Vec<Frame>> {
    io::open_detections(format, paths, &two_cameras(), opts)?.collect()
}

fn assert_error<T: std::fmt::Debug>(r: Result<T>, needles: &[&str]) {
    let e = r.expect_err("an error");
    assert_eq!(e.exit_code(), 2, "{e}");
    let m = e.to_string();
    for n in needles {
        assert!(m.contains(n), "`{n}` not in: {m}");
    }
}

// ---------- detections ----------

#[test]
fn alphapose_good_and_broken() {
    let paths = [fixture("alphapose_A.json"), fixture("alphapose_B.json")];
    let frames = read(DetectionFormat::AlphaPose, &paths, &ReadOptions::default()).unwrap();
    let numbers: Vec<i64> = frames.iter().map(|f| f.number).collect();
    assert_eq!(numbers, [12, 13, 14]);
    let a12 = frames[0].views[0].as_ref().unwrap();
    assert_eq!(a12.len(), 2);
    assert_eq!(a12[0].bbox, [80.0, 40.0, 40.0, 170.0]);
    assert_eq!(a12[0].score, 2.61);
    assert_eq!(a12[0].keypoints[1], [110.0, 150.0, 0.8]);
    // AlphaPose cannot say "off": a camera without entries saw nobody.
    assert_eq!(frames[0].views[1], Some(vec![]));
    // Frame rule and offset.
    let opts = ReadOptions {
        frame_rule: io::FrameRule::Order,
        frame_offset: 100,
        ..ReadOptions::default()
    };
    let frames = read(DetectionFormat::AlphaPose, &paths, &opts).unwrap();
    let numbers: Vec<i64> = frames.iter().map(|f| f.number).collect();
    assert_eq!(numbers, [100, 101]);

    let bad = [fixture("alphapose_bad.json"), fixture("alphapose_B.json")];
    assert_error(
        read(DetectionFormat::AlphaPose, &bad, &ReadOptions::default()),
        &[
            "alphapose_bad.json",
            "record 1",
            "000013.jpg",
            "`keypoints`",
            "5 values",
        ],
    );
}

#[test]
fn mmpose_good_and_broken() {
    let paths = [fixture("mmpose_A.json"), fixture("mmpose_B.json")];
    let frames = read(DetectionFormat::MmPose, &paths, &ReadOptions::default()).unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].number, 1);
    let a = &frames[0].views[0].as_ref().unwrap()[0];
    assert_eq!(a.bbox, [80.0, 40.0, 40.0, 170.0]);
    assert_eq!(a.score, 0.95);
    assert_eq!(a.keypoints[2], [90.0, 200.0, 0.7]);
    assert_eq!(frames[0].views[1].as_ref().unwrap()[0].score, 0.9);
    assert_eq!(frames[1].views[0], Some(vec![]));
    // No bbox: the padded keypoint extent, scored by the keypoints' mean.
    let b2 = &frames[1].views[1].as_ref().unwrap();
    assert!(b2.is_empty(), "3 keypoints are fewer than min_keypoints 5");
    let lax = ReadOptions {
        min_keypoints: 3,
        frame_offset: -1,
        ..ReadOptions::default()
    };
    let frames = read(DetectionFormat::MmPose, &paths, &lax).unwrap();
    assert_eq!(frames[0].number, 0);
    let d = &frames[1].views[1].as_ref().unwrap()[0];
    assert!((d.score - 0.8).abs() < 1e-12 && d.bbox[3] > 150.0);

    let bad = [fixture("mmpose_A.json"), fixture("mmpose_bad.json")];
    assert_error(
        read(DetectionFormat::MmPose, &bad, &ReadOptions::default()),
        &[
            "mmpose_bad.json",
            "frame record 0",
            "instance 0",
            "`keypoint_scores`",
        ],
    );
}

#[test]
fn easymocap_good_and_broken() {
    let paths = [fixture("easymocap/A"), fixture("easymocap/B")];
    let frames = read(DetectionFormat::EasyMocap, &paths, &ReadOptions::default()).unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[0].number, 5);
    let a = &frames[0].views[0].as_ref().unwrap()[0];
    assert_eq!(a.bbox, [80.0, 40.0, 40.0, 170.0]);
    assert_eq!(a.score, 0.93);
    // No file for B at frame 5: off. An empty `annots`: saw nobody.
    assert_eq!(frames[0].views[1], None);
    assert_eq!(frames[1].views[0], Some(vec![]));
    assert_eq!(frames[1].views[1].as_ref().unwrap().len(), 1);

    let bad = [fixture("easymocap_bad/A"), fixture("easymocap_bad/B")];
    assert_error(
        read(DetectionFormat::EasyMocap, &bad, &ReadOptions::default()),
        &["000005.json", "annots[0]", "`bbox`", "3 values"],
    );
}

// ---------- calibrations ----------

/// Fixture camera `A`: at (0, -5, 1.5) looking along +y, 500 px focal
/// length, radial distortion k1 = -0.1, k2 = 0.01.
fn reference_a() -> Camera {
    let k = Matrix3::new(500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0);
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    Camera::from_krt("A", 640.0, 480.0, &k, &r, &Vector3::new(0.0, 1.5, 5.0))
        .unwrap()
        .with_distortion(Distortion::radial_tangential(&[-0.1, 0.01]).unwrap())
        .unwrap()
}

fn test_points() -> Vec<Vector3<f64>> {
    let mut v = Vec::new();
    for x in [-1.5, 0.0, 1.2] {
        for y in [-1.0, 0.5, 3.0] {
            for z in [0.0, 0.9, 1.8] {
                v.push(Vector3::new(x, y, z));
            }
        }
    }
    v
}

/// Asserts that two cameras put every test point on the same (distorted)
/// pixel within 1e-6 px.
fn assert_same_pixels(a: &Camera, b: &Camera, what: &str) {
    for x in test_points() {
        let (pa, pb) = (a.project_distorted(&x), b.project_distorted(&x));
        match (pa, pb) {
            (Some(pa), Some(pb)) => {
                assert!((pa - pb).norm() < 1e-6, "{what}: {x:?}: {pa:?} vs {pb:?}")
            }
            (None, None) => {}
            _ => panic!("{what}: {x:?} visible in one only"),
        }
    }
}

#[test]
fn fixture_calibrations_agree_and_broken_ones_name_the_field() {
    let reference = reference_a();
    for (file, format, name) in [
        ("emc_calib", CalibrationFormat::OpenCv, "A"),
        ("emc_calib/intri.yml", CalibrationFormat::OpenCv, "A"),
        ("anipose.toml", CalibrationFormat::Anipose, "A"),
        ("panoptic.json", CalibrationFormat::Panoptic, "00_00"),
        ("voxelpose.json", CalibrationFormat::VoxelPose, "0"),
    ] {
        let path = fixture(file);
        assert_eq!(
            io::calibration::detect_format(&path).unwrap(),
            format,
            "{file}"
        );
        let cams = io::load_cameras(&path).unwrap();
        assert_eq!(cams.len(), 1, "{file}");
        assert_eq!(cams[0].name, name);
        assert!(
            (cams[0].centre - Vector3::new(0.0, -5.0, 1.5)).norm() < 1e-9,
            "{file}"
        );
        assert_same_pixels(&reference, &cams[0], file);
    }
    for (file, needles) in [
        (
            "emc_calib_bad",
            &["extri.yml", "`T_A`", "2 data entries"][..],
        ),
        (
            "anipose_bad.toml",
            &["anipose_bad.toml", "[cam_0]", "`matrix`", "6 entries"],
        ),
        (
            "panoptic_bad.json",
            &["panoptic_bad.json", "`00_00`", "`resolution`"],
        ),
        (
            "voxelpose_bad.json",
            &["voxelpose_bad.json", "camera `0`", "`fy`"],
        ),
    ] {
        assert_error(io::load_cameras(&fixture(file)), needles);
    }
}

/// Shelf's Camera0 (numbers copied from `shared/data/shelf/cameras.json`,
/// `R` re-orthonormalised so that its Rodrigues vector describes exactly
/// the same rotation), with a made-up lens so the distortion terms are
/// exercised too.
fn shelf_camera0() -> (Matrix3<f64>, Matrix3<f64>, Vector3<f64>, [f64; 5]) {
    let k = Matrix3::new(
        1063.5121, 0.0, 511.73825, 0.0, 1071.8636, 350.08829, 0.0, 0.0, 1.0,
    );
    let r = Matrix3::new(
        0.65097713,
        -0.7587173,
        0.02402735,
        -0.01886197,
        -0.04781039,
        -0.99867845,
        0.758863,
        0.649664,
        -0.045434,
    );
    let r = Rotation3::from_matrix(&r).into_inner();
    let t = Vector3::new(-0.5942785, 0.9719739, 2.624511);
    (k, r, t, [-0.21, 0.04, 0.0007, -0.0004, 0.003])
}

fn list(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
    format!("[{}]", items.join(", "))
}

fn rows(m: &Matrix3<f64>) -> String {
    let r: Vec<String> = (0..3)
        .map(|i| list(&[m[(i, 0)], m[(i, 1)], m[(i, 2)]]))
        .collect();
    format!("[{}]", r.join(", "))
}

#[test]
fn one_camera_in_every_format_projects_the_same() {
    let (k, r, t, d) = shelf_camera0();
    let reference = Camera::from_krt("Camera0", 1032.0, 776.0, &k, &r, &t)
        .unwrap()
        .with_distortion(Distortion::radial_tangential(&d).unwrap())
        .unwrap();
    let dir = temp_dir("roundtrip");
    let rvec = Rotation3::from_matrix_unchecked(r).scaled_axis();
    let kf: Vec<f64> = k.transpose().iter().copied().collect();
    let rf: Vec<f64> = r.transpose().iter().copied().collect();
    let mut files: Vec<(PathBuf, CalibrationOptions)> = Vec::new();

    let ours = dir.join("ours.json");
    std::fs::write(
        &ours,
        format!(
            r#"{{"cameras": [{{"name": "Camera0", "width": 1032, "height": 776, "K": {}, "R": {}, "t": {}, "dist": {}}}]}}"#,
            rows(&k),
            rows(&r),
            list(t.as_slice()),
            list(&d)
        ),
    )
    .unwrap();
    files.push((ours, CalibrationOptions::default()));

    let emc = dir.join("emc");
    std::fs::create_dir_all(&emc).unwrap();
    let m = |rows: usize, cols: usize, v: &[f64]| {
        let items: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        format!(
            "!!opencv-matrix\n  rows: {rows}\n  cols: {cols}\n  dt: d\n  data: [ {} ]\n",
            items.join(",\n      ")
        )
    };
    std::fs::write(
        emc.join("intri.yml"),
        format!(
            "%YAML:1.0\n---\nnames:\n  - \"Camera0\"\nK_Camera0: {}dist_Camera0: {}H_Camera0: 776\nW_Camera0: 1032\n",
            m(3, 3, &kf),
            m(1, 5, &d)
        ),
    )
    .unwrap();
    // Rodrigues vector and matrix both given: R_ wins, as in EasyMocap.
    std::fs::write(
        emc.join("extri.yml"),
        format!(
            "%YAML:1.0\n---\nnames: [ \"Camera0\" ]\nR_Camera0: {}Rot_Camera0: {}T_Camera0: {}",
            m(3, 1, rvec.as_slice()),
            m(3, 3, &rf),
            m(3, 1, t.as_slice())
        ),
    )
    .unwrap();
    files.push((emc.clone(), CalibrationOptions::default()));
    // Rot_ alone.
    let emc2 = dir.join("emc_rot");
    std::fs::create_dir_all(&emc2).unwrap();
    std::fs::copy(emc.join("intri.yml"), emc2.join("intri.yml")).unwrap();
    std::fs::write(
        emc2.join("extri.yml"),
        format!(
            "%YAML:1.0\n---\nnames:\n  - Camera0\nRot_Camera0: {}T_Camera0: {}",
            m(3, 3, &rf),
            m(3, 1, t.as_slice())
        ),
    )
    .unwrap();
    files.push((emc2, CalibrationOptions::default()));

    let ani = dir.join("calibration.toml");
    std::fs::write(
        &ani,
        format!(
            "[cam_0]\nname = \"Camera0\"\nsize = [1032.0, 776.0]\nmatrix = {}\ndistortions = {}\nrotation = {}\ntranslation = {}\nfisheye = false\n\n[metadata]\nerror = 0.1\n",
            rows(&k),
            list(&d),
            list(rvec.as_slice()),
            list(t.as_slice())
        ),
    )
    .unwrap();
    files.push((ani, CalibrationOptions::default()));

    // Panoptic: centimetres, y down (our z = -their y, our y = their z).
    let axes = io::calibration::parse_axes("x,z,-y").unwrap();
    let rp = r * axes; // x_cam = R X_ours = R A X_file
    let tp = t * 100.0;
    let pan = dir.join("calibration_seq.json");
    std::fs::write(
        &pan,
        format!(
            r#"{{"cameras": [{{"name": "Camera0", "type": "hd", "resolution": [1032, 776], "K": {}, "distCoef": {}, "R": {}, "t": [[{:?}], [{:?}], [{:?}]]}}]}}"#,
            rows(&k),
            list(&d),
            rows(&rp),
            tp.x,
            tp.y,
            tp.z
        ),
    )
    .unwrap();
    files.push((pan, CalibrationOptions::default()));

    // VoxelPose: T is the centre in millimetres; p in VoxelPose order.
    let c = -(r.transpose() * t) * 1000.0;
    let vox = dir.join("calibration_shelf.json");
    std::fs::write(
        &vox,
        format!(
            r#"{{"Camera0": {{"k": [[{:?}], [{:?}], [{:?}]], "p": [[{:?}], [{:?}]], "R": {}, "T": [[{:?}], [{:?}], [{:?}]], "fx": {:?}, "fy": {:?}, "cx": {:?}, "cy": {:?}}}}}"#,
            d[0], d[1], d[4], d[2], d[3], rows(&r), c.x, c.y, c.z,
            k[(0, 0)], k[(1, 1)], k[(0, 2)], k[(1, 2)]
        ),
    )
    .unwrap();
    files.push((vox, CalibrationOptions::default()));

    for (path, opts) in &files {
        let cams =
            io::load_calibration(path, opts).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(cams.len(), 1);
        assert_same_pixels(&reference, &cams[0], &path.display().to_string());
        assert!((cams[0].centre - reference.centre).norm() < 1e-9);
    }
    // An explicit format and unit override: VoxelPose read as if in metres
    // puts the camera 1000 times farther out.
    let opts = CalibrationOptions {
        format: Some(CalibrationFormat::VoxelPose),
        scale: Some(1.0),
        ..CalibrationOptions::default()
    };
    let far = io::load_calibration(&files[5].0, &opts).unwrap();
    assert!((far[0].centre - reference.centre * 1000.0).norm() < 1e-6);
    let report = track::app::camera_report::report(&far);
    assert!(!report[0].warnings.is_empty());
    assert!(
        track::app::camera_report::report(std::slice::from_ref(&reference))[0]
            .warnings
            .is_empty()
    );
}

// ---------- lens distortion ----------

/// Reference pixels from OpenCV's published formulas (the
/// `cv::projectPoints` and `cv::fisheye::projectPoints` model equations in
/// the OpenCV docs), evaluated in double precision by a short Python script
/// for K = [800 0 640; 0 780 360; 0 0 1] and camera-frame points (0.5, 0.3,
/// 2) and (-1.2, 0.8, 3):
/// radial-tangential k1 = -0.28, k2 = 0.07, p1 = 0.0012, p2 = -0.0008,
/// k3 = 0.01; fisheye k1 = 0.05, k2 = -0.01, k3 = 0.002, k4 = -0.0005.
#[test]
fn distortion_matches_opencv_and_round_trips() {
    let k = Matrix3::new(800.0, 0.0, 640.0, 0.0, 780.0, 360.0, 0.0, 0.0, 1.0);
    // R = I, t = (0, 0, 10): camera-frame point x_c is world point x_c - t
    // (a camera at the origin would have the floor through its centre).
    let t = Vector3::new(0.0, 0.0, 10.0);
    let cam = |d: Distortion| {
        Camera::from_krt("c", 1280.0, 720.0, &k, &Matrix3::identity(), &t)
            .unwrap()
            .with_distortion(d)
            .unwrap()
    };
    let rt = cam(Distortion::radial_tangential(&[-0.28, 0.07, 0.0012, -0.0008, 0.01]).unwrap());
    let fe = cam(Distortion::fisheye(&[0.05, -0.01, 0.002, -0.0005]).unwrap());
    let cases = [
        (
            Vector3::new(0.5, 0.3, 2.0),
            (835.27997825, 474.35017127624997),
            (835.3765298404207, 474.29526995664617),
        ),
        (
            Vector3::new(-1.2, 0.8, 3.0),
            (338.91410650425246, 555.8260085500137),
            (338.83308598697846, 555.758494108464),
        ),
    ];
    for (x, want_rt, want_fe) in cases {
        let x = x - t;
        for (c, want) in [(&rt, want_rt), (&fe, want_fe)] {
            let p = c.project_distorted(&x).unwrap();
            assert!(
                (p.x - want.0).abs() < 1e-9 && (p.y - want.1).abs() < 1e-9,
                "{p:?} vs {want:?}"
            );
            let ideal = c.project(&x).unwrap();
            let (u, v) = c.undistort_pixel(p.x, p.y);
            assert!((u - ideal.x).abs() < 1e-6 && (v - ideal.y).abs() < 1e-6);
        }
    }
    // distort(undistort(p)) over the whole image, corners included.
    for c in [&rt, &fe] {
        for u in (0..=1280).step_by(160) {
            for v in (0..=720).step_by(90) {
                let (uu, vv) = c.undistort_pixel(u as f64, v as f64);
                let (u2, v2) = c.distort_pixel(uu, vv);
                assert!(
                    (u2 - u as f64).abs() < 1e-6 && (v2 - v as f64).abs() < 1e-6,
                    "({u}, {v}) -> ({u2}, {v2})"
                );
            }
        }
    }
    // A detection's keypoints and box move into the pinhole image.
    let mut det = track::Detection {
        bbox: [900.0, 500.0, 100.0, 200.0],
        score: 0.9,
        keypoints: vec![[950.0, 520.0, 0.8], [0.0, 0.0, 0.0]],
        embedding: Vec::new(),
    };
    rt.undistort_detection(&mut det);
    let (u, v) = rt.undistort_pixel(950.0, 520.0);
    assert_eq!(det.keypoints[0], [u, v, 0.8]);
    assert_eq!(det.keypoints[1], [0.0, 0.0, 0.0]);
    let (_, foot_v) = rt.undistort_pixel(950.0, 700.0);
    assert!(det.bbox[1] + det.bbox[3] >= foot_v - 1e-9);
    assert!(det.bbox[0] > 900.0, "barrel distortion is undone outwards");
}

// ---------- exports ----------

#[test]
fn mot_and_easymocap_exports() {
    let dir = temp_dir("exports");
    let t = |id: u64| TrackEstimate {
        id,
        centre: [1.0, 2.0, 0.9],
        half: [0.3, 0.3, 0.9],
        keypoints: vec![
            Some(([1.0, 2.0, 1.7], true)),
            Some(([1.0, 2.0, 0.1], false)),
            None,
        ],
        ..TrackEstimate::default()
    };
    let kp_dir = dir.join("keypoints3d");
    std::fs::create_dir_all(&kp_dir).unwrap();
    std::fs::write(kp_dir.join("stale.json"), "old").unwrap();
    // A folder this tool did not write is never replaced ...
    let refused = io::create_writers(
        io::OutputFormat::EasyMocap,
        Some(&dir.join("tracks.csv")),
        Some(&kp_dir),
    );
    assert_eq!(refused.err().map(|e| e.exit_code()), Some(2));
    // ... one of an earlier run (its marker) is, as a whole.
    std::fs::write(kp_dir.join(track::io::files::OUTPUT_MARKER), "").unwrap();
    let (w1, w2) = io::create_writers(
        io::OutputFormat::EasyMocap,
        Some(&dir.join("tracks.csv")),
        Some(&kp_dir),
    )
    .unwrap();
    let (mut w1, mut w2) = (w1.unwrap(), w2.unwrap());
    for f in [7, 8] {
        w1.write_frame(f, &[t(2), t(1)]).unwrap();
        w2.write_frame(f, &[t(2), t(1)]).unwrap();
    }
    w2.write_frame(9, &[]).unwrap();
    // Nothing appears before finish.
    assert!(kp_dir.join("stale.json").exists() && !kp_dir.join("000007.json").exists());
    w1.finish().unwrap();
    w2.finish().unwrap();
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(kp_dir.join("000007.json")).unwrap())
            .unwrap();
    assert_eq!(v[0]["id"], 1);
    assert_eq!(
        v[0]["keypoints3d"][1],
        serde_json::json!([1.0, 2.0, 0.1, 0.0])
    );
    assert_eq!(v[1]["keypoints3d"][0][3], 1.0);
    // A joint no camera measured recently is EasyMocap's "no joint".
    assert_eq!(
        v[0]["keypoints3d"][2],
        serde_json::json!([0.0, 0.0, 0.0, 0.0])
    );
    assert_eq!(
        std::fs::read_to_string(kp_dir.join("000009.json")).unwrap(),
        "[]"
    );
    assert!(!kp_dir.join("stale.json").exists());
    let hidden: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with('.')
        })
        .collect();
    assert!(hidden.is_empty(), "temporary folders left: {hidden:?}");

    let (w, _) = io::create_writers(io::OutputFormat::Mot, Some(&dir.join("t.txt")), None).unwrap();
    let mut w = w.unwrap();
    w.write_frame(3, &[t(5)]).unwrap();
    w.finish().unwrap();
    assert_eq!(
        std::fs::read_to_string(dir.join("t.txt")).unwrap(),
        "3 5 -1 -1 -1 -1 -1 1.00000 2.00000 0.90000 0.30000 0.30000 0.90000\n"
    );
    // `track eval` reads what the MOT writer wrote.
    let boxes = track::eval::mot::read_boxes(&dir.join("t.txt")).unwrap();
    assert!(!boxes.is_empty());
}

// ---------- Shelf through other layouts ----------

/// Shelf's OpenPose files converted to AlphaPose and EasyMocap layouts give
/// the same frames (same detections) as the OpenPose files themselves.
#[test]
fn shelf_in_alphapose_and_easymocap_layouts_reads_the_same() {
    let Some(root) = super::paths::shared(
        "data/shelf",
        "shelf_in_alphapose_and_easymocap_layouts_reads_the_same",
    ) else {
        return;
    };
    let cams = io::load_cameras(&root.join("cameras.json")).unwrap();
    let op_paths: Vec<PathBuf> = cams
        .iter()
        .map(|c| root.join("openpose").join(&c.name))
        .collect();
    let opts = ReadOptions::default();
    let reference: Vec<Frame> =
        io::open_detections(DetectionFormat::OpenPose, &op_paths, &cams, &opts)
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
    assert!(reference.len() > 100);
    assert!(reference
        .iter()
        .all(|f| f.views.iter().all(Option::is_some)));

    let dir = temp_dir("shelf-layouts");
    let mut ap_paths = Vec::new();
    let mut em_paths = Vec::new();
    for (ci, cam) in cams.iter().enumerate() {
        let mut entries = Vec::new();
        let em_dir = dir.join("annots").join(&cam.name);
        std::fs::create_dir_all(&em_dir).unwrap();
        for f in &reference {
            let dets = f.views[ci].as_ref().unwrap();
            let mut annots = Vec::new();
            for (i, d) in dets.iter().enumerate() {
                let flat: Vec<f64> = d.keypoints.iter().flatten().copied().collect();
                entries.push(serde_json::json!({
                    "image_id": format!("{:06}.jpg", f.number),
                    "category_id": 1, "keypoints": flat, "score": d.score,
                    "box": d.bbox, "idx": [i],
                }));
                let [l, t, w, h] = d.bbox;
                annots.push(serde_json::json!({
                    "personID": i, "bbox": [l, t, l + w, t + h, d.score],
                    "keypoints": d.keypoints,
                }));
            }
            std::fs::write(
                em_dir.join(format!("{:06}.json", f.number)),
                serde_json::json!({"filename": "x.jpg", "height": 776, "width": 1032, "annots": annots}).to_string(),
            )
            .unwrap();
        }
        let ap = dir.join(format!("{}-alphapose-results.json", cam.name));
        std::fs::write(&ap, serde_json::Value::Array(entries).to_string()).unwrap();
        ap_paths.push(ap);
        em_paths.push(em_dir);
    }
    let alpha: Vec<Frame> =
        io::open_detections(DetectionFormat::AlphaPose, &ap_paths, &cams, &opts)
            .unwrap()
            .collect::<Result<_>>()
            .unwrap();
    let emc: Vec<Frame> = io::open_detections(DetectionFormat::EasyMocap, &em_paths, &cams, &opts)
        .unwrap()
        .collect::<Result<_>>()
        .unwrap();
    // AlphaPose writes nothing for a frame without people anywhere: compare
    // the frames it has, and check that the missing ones were empty.
    let mut ai = alpha.iter().peekable();
    for f in &reference {
        if ai.peek().map(|a| a.number) == Some(f.number) {
            assert_same_frame(ai.next().unwrap(), f, "alphapose");
        } else {
            assert!(f.views.iter().flatten().all(Vec::is_empty));
        }
    }
    assert_eq!(emc.len(), reference.len());
    for (a, b) in emc.iter().zip(&reference) {
        assert_same_frame(a, b, "easymocap");
    }
    // And the tracker makes the same tracks and poses of them.
    let cfg = track::app::config::Config::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/shelf.toml"),
    )
    .unwrap();
    let run = |frames: &[Frame]| -> Vec<Vec<track::TrackEstimate>> {
        let mut tracker = cfg.tracker(cams.clone());
        frames.iter().map(|f| tracker.step(f)).collect()
    };
    let expected = run(&reference);
    assert!(
        expected.iter().map(Vec::len).sum::<usize>() > 300,
        "Shelf tracked nobody"
    );
    let mut layouts = vec![("easymocap", run(&emc))];
    // AlphaPose has every Shelf frame (someone is always in view), so its
    // frames step the tracker exactly as the reference's do.
    assert_eq!(alpha.len(), reference.len());
    layouts.push(("alphapose", run(&alpha)));
    for (what, got) in layouts {
        assert_same_tracks(&got, &expected, what);
    }
}

/// Same ids per frame, positions and keypoints within 1e-6 m (the inputs
/// agree to 1e-9 px).
fn assert_same_tracks(
    a: &[Vec<track::TrackEstimate>],
    b: &[Vec<track::TrackEstimate>],
    what: &str,
) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (fa, fb) in a.iter().zip(b) {
        let ids = |f: &[track::TrackEstimate]| f.iter().map(|e| e.id).collect::<Vec<_>>();
        assert_eq!(ids(fa), ids(fb), "{what}: different tracks");
        for (ea, eb) in fa.iter().zip(fb) {
            let near =
                |x: &[f64; 3], y: &[f64; 3]| x.iter().zip(y).all(|(p, q)| (p - q).abs() < 1e-6);
            assert!(
                near(&ea.centre, &eb.centre) && near(&ea.half, &eb.half),
                "{what}"
            );
            for (ka, kb) in ea.keypoints.iter().zip(&eb.keypoints) {
                let same = match (ka, kb) {
                    (Some(a), Some(b)) => near(&a.0, &b.0) && a.1 == b.1,
                    (None, None) => true,
                    _ => false,
                };
                assert!(same, "{what}: keypoints differ");
            }
        }
    }
}

/// Same frame number, views, detection counts and keypoints; numbers equal
/// to 1e-9. Exact equality is too strict: serde_json's default float parser
/// may be one ulp off the written shortest representation, and the EasyMocap
/// box goes through its corners (`l + w - l`).
fn assert_same_frame(a: &Frame, b: &Frame, what: &str) {
    let close = |x: f64, y: f64| (x - y).abs() < 1e-9;
    assert_eq!(a.number, b.number, "{what}");
    assert_eq!(a.views.len(), b.views.len());
    for (va, vb) in a.views.iter().zip(&b.views) {
        let (va, vb) = (va.as_ref().unwrap(), vb.as_ref().unwrap());
        assert_eq!(va.len(), vb.len(), "{what} frame {}", a.number);
        for (da, db) in va.iter().zip(vb) {
            assert!(close(da.score, db.score), "{what} frame {}", a.number);
            assert!(da.bbox.iter().zip(db.bbox).all(|(x, y)| close(*x, y)));
            assert_eq!(da.keypoints.len(), db.keypoints.len());
            for (ka, kb) in da.keypoints.iter().zip(&db.keypoints) {
                assert!(ka.iter().zip(kb).all(|(x, y)| close(*x, *y)), "{what}");
            }
        }
    }
}

// ---------- config keys ----------

#[test]
fn config_keys_for_formats_parse_and_bad_values_are_named() {
    let text = r#"
[cameras]
file = "panoptic.json"
format = "panoptic"
scale = 0.01
axes = "x,z,-y"
names = ["00_00"]
[detections]
format = "alphapose"
paths = ["a.json"]
frame_offset = 1
frame_rule = "order"
[output]
format = "mot"
tracks = "t.txt"
"#;
    let path = fixture("config.toml");
    let cfg = track::app::config::Config::from_toml(text, &path).unwrap();
    assert_eq!(cfg.output.format, io::OutputFormat::Mot);
    assert_eq!(cfg.detections.frame_offset, 1);
    assert_eq!(cfg.cameras.format, Some(CalibrationFormat::Panoptic));
    let cams = cfg.cameras.load(&cfg.source).unwrap();
    assert!((cams[0].centre - Vector3::new(0.0, -5.0, 1.5)).norm() < 1e-9);
    let opts = track::app::source::read_options(&cfg);
    assert_eq!(
        (opts.frame_offset, opts.frame_rule),
        (1, io::FrameRule::Order)
    );

    for (from, to, key) in [
        ("axes = \"x,z,-y\"", "axes = \"x,z,y\"", "cameras.axes"),
        ("scale = 0.01", "scale = -1", "cameras.scale"),
        (
            "format = \"alphapose\"",
            "format = \"alphapos\"",
            "detections.format",
        ),
        ("format = \"mot\"", "format = \"motx\"", "format"),
        ("frame_offset = 1", "frame_ofset = 1", "frame_ofset"),
    ] {
        let e = track::app::config::Config::from_toml(&text.replace(from, to), &path).unwrap_err();
        assert!(e.to_string().contains(key), "{e}");
    }
}
