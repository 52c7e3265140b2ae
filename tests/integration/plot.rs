//! `track plot` end to end: simulate a small dataset, track it with the
//! binary, draw it, and check the pictures are well-formed SVG with one
//! trajectory per track id.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_track");

fn track(args: &[&str]) -> Output {
    let out = Command::new(BIN).args(args).output().expect("run track");
    assert!(
        out.status.success(),
        "track {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("track-plot-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Well-formed enough for a viewer: one `<svg>` root, closed, every element
/// opened is closed (the backend writes no CDATA or comments).
fn assert_well_formed(svg: &str, file: &Path) {
    assert!(
        svg.trim_start().starts_with("<svg"),
        "{}: no <svg> root",
        file.display()
    );
    assert!(
        svg.trim_end().ends_with("</svg>"),
        "{}: not closed",
        file.display()
    );
    let mut stack: Vec<String> = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find('<') {
        let end = rest[i..].find('>').expect("unterminated tag") + i;
        let tag = &rest[i + 1..end];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "{}",
                file.display()
            );
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            stack.push(tag.split_whitespace().next().unwrap_or("").to_string());
        }
        rest = &rest[end + 1..];
    }
    assert!(stack.is_empty(), "{}: unclosed {stack:?}", file.display());
}

fn polylines_of_width(svg: &str, width: u32) -> usize {
    let needle = format!("stroke-width=\"{width}\"");
    svg.split("<polyline")
        .skip(1)
        .filter(|s| s.split("/>").next().unwrap_or("").contains(&needle))
        .count()
}

fn track_ids(csv: &Path) -> BTreeSet<u64> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(1)?.parse().ok())
        .collect()
}

#[test]
fn plot_draws_one_path_per_track_and_the_extras() {
    let dir = scratch("sim");
    let d = |name: &str| dir.join(name).to_string_lossy().into_owned();
    track(&[
        "simulate",
        "--ring",
        "4",
        "--area",
        "6x6",
        "--people",
        "3",
        "--frames",
        "60",
        "--seed",
        "3",
        "--keypoints",
        "body25",
        "--out",
        &d(""),
    ]);
    track(&["--config", &d("config.toml"), "--quiet"]);
    // The tracker's poses.csv may hold no rows yet (pose estimation is not
    // always on); the simulated 3D poses in the estimate layout stand in.
    let gt_pose = std::fs::read_to_string(dir.join("gt_pose3d.csv")).unwrap();
    let mut poses = String::from("frame,id,joint,x,y,z,observed\n");
    for line in gt_pose.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        poses.push_str(&format!(
            "{},{},{},{},{},{},1\n",
            f[0], f[1], f[2], f[4], f[5], f[6]
        ));
    }
    std::fs::write(dir.join("poses_in.csv"), poses).unwrap();
    let out = dir.join("plots");
    track(&[
        "plot",
        "--tracks",
        &d("tracks.csv"),
        "--poses",
        &d("poses_in.csv"),
        "--cameras",
        &d("cameras.json"),
        "--gt",
        &d("gt_world.txt"),
        "--ospa",
        "--area",
        "0,6,0,6",
        "--frames",
        "10,50",
        "--out",
        &out.to_string_lossy(),
    ]);
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "birds_eye.svg",
            "ospa.svg",
            "skeleton_10.svg",
            "skeleton_50.svg"
        ],
        "no temporary file may be left behind"
    );
    for name in &names {
        let file = out.join(name);
        assert_well_formed(&std::fs::read_to_string(&file).unwrap(), &file);
    }
    // BODY_25 people: 3 people x 24 limbs, drawn 2 wide (the axes are 1).
    let skeleton = std::fs::read_to_string(out.join("skeleton_10.svg")).unwrap();
    assert_eq!(polylines_of_width(&skeleton, 2), 3 * 24);
    let ids = track_ids(&dir.join("tracks.csv"));
    assert!(!ids.is_empty());
    let svg = std::fs::read_to_string(out.join("birds_eye.svg")).unwrap();
    assert_eq!(
        polylines_of_width(&svg, track::app::plot::TRACK_WIDTH),
        ids.len(),
        "one trajectory per track id"
    );
    // Cameras: a dot and a label each (ring cameras are sim1..sim4).
    assert_eq!(svg.matches("<circle").count(), 4);
    for cam in ["sim1", "sim4"] {
        assert!(
            svg.contains(&format!("\n{cam}\n")),
            "camera {cam} is labelled"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plot_rejects_bad_arguments_with_exit_code_2() {
    let dir = scratch("bad");
    let cams = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/io/cameras.json");
    let tracks = dir.join("tracks.csv");
    std::fs::write(
        &tracks,
        "frame,id,x,y,z,half_x,half_y,half_z\n1,1,0,0,0.9,0.3,0.3,0.9\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "plot".to_string(),
            "--tracks".into(),
            tracks.to_string_lossy().into_owned(),
            "--cameras".into(),
            cams.to_string_lossy().into_owned(),
            "--out".into(),
            dir.join("out").to_string_lossy().into_owned(),
        ];
        args.extend(extra.iter().map(|s| s.to_string()));
        Command::new(BIN).args(&args).output().unwrap()
    };
    let bad_area = run(&["--area", "1,2,3"]);
    assert_eq!(bad_area.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad_area.stderr).contains("--area"));
    let no_poses = run(&["--poses", &tracks.to_string_lossy()]);
    assert_eq!(
        no_poses.status.code(),
        Some(2),
        "a tracks file is not a poses file"
    );
    let ok = run(&[]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plot_takes_the_config_a_frame_window_and_keeps_labels_on_the_canvas() {
    let dir = scratch("config");
    let d = |name: &str| dir.join(name).to_string_lossy().into_owned();
    track(&[
        "simulate",
        "--ring",
        "4",
        "--area",
        "6x6",
        "--people",
        "3",
        "--frames",
        "60",
        "--out",
        &d(""),
    ]);
    // An [area] with only x bounded: the outline spans the scene in y.
    let cfg = std::fs::read_to_string(dir.join("config.toml")).unwrap();
    std::fs::write(
        dir.join("config.toml"),
        format!("{cfg}\n[area]\nx = [1.0, 5.0]\n"),
    )
    .unwrap();
    track(&["--config", &d("config.toml"), "-q"]);
    let out = dir.join("plots");
    track(&[
        "plot",
        "--config",
        &d("config.toml"),
        "--from",
        "10",
        "--to",
        "20",
        "--out",
        &out.to_string_lossy(),
        "-q",
    ]);
    let svg = std::fs::read_to_string(out.join("birds_eye.svg")).unwrap();
    assert_well_formed(&svg, &out.join("birds_eye.svg"));
    assert!(svg.contains("frames 10-20"), "the caption names the window");
    // The area is shaded (a filled polygon), the cameras named.
    assert!(svg.contains("<polygon"), "no area outline");
    for cam in ["sim1", "sim2", "sim3", "sim4"] {
        assert!(svg.contains(&format!("\n{cam}\n")), "{cam} not labelled");
    }
    // Every text anchored right sits left of its point: no label starts
    // within 30 px of the right edge.
    let width: f64 = svg
        .split("width=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    for text in svg.split("<text").skip(1) {
        let attr = |name: &str| -> Option<f64> {
            text.split(&format!(" {name}=\""))
                .nth(1)?
                .split('"')
                .next()?
                .parse()
                .ok()
        };
        if let Some(x) = attr("x") {
            let anchored_end = text
                .split('>')
                .next()
                .unwrap()
                .contains("text-anchor=\"end\"");
            assert!(
                anchored_end || x < width - 30.0,
                "label at x = {x} of {width}: {text}"
            );
        }
    }
    // Only the frames in the window are drawn: fewer points than all 60.
    let all = dir.join("all");
    track(&[
        "plot",
        "--config",
        &d("config.toml"),
        "--out",
        &all.to_string_lossy(),
        "-q",
    ]);
    let full = std::fs::read_to_string(all.join("birds_eye.svg")).unwrap();
    assert!(svg.len() < full.len());
    // A config given as --cameras says to use --config.
    let out = Command::new(BIN)
        .args([
            "plot",
            "--cameras",
            &d("config.toml"),
            "--tracks",
            &d("tracks.csv"),
            "--out",
            &d("x"),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--config"), "{err}");
}

#[test]
fn plot_png_is_the_svg_rendered_at_its_size() {
    let dir = scratch("png");
    let d = |name: &str| dir.join(name).to_string_lossy().into_owned();
    track(&[
        "simulate",
        "--ring",
        "3",
        "--people",
        "2",
        "--frames",
        "20",
        "--out",
        &d(""),
    ]);
    track(&["--config", &d("config.toml"), "-q"]);
    let out = dir.join("plots");
    track(&[
        "plot",
        "--config",
        &d("config.toml"),
        "--png",
        "--out",
        &out.to_string_lossy(),
        "-q",
    ]);
    let svg = std::fs::read_to_string(out.join("birds_eye.svg")).unwrap();
    let png = std::fs::read(out.join("birds_eye.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian, at bytes 16..24.
    let (w, h) = (
        u32::from_be_bytes(png[16..20].try_into().unwrap()),
        u32::from_be_bytes(png[20..24].try_into().unwrap()),
    );
    let attr = |name: &str| -> u32 {
        svg.split(&format!("{name}=\""))
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert_eq!((w, h), (attr("width"), attr("height")));
    assert!(
        png.len() > 5_000,
        "a blank picture compresses to almost nothing"
    );
}
