//! The batch driver: config in, tracker over every frame, outputs written
//! atomically, summary out. Timing covers the per-frame tracker step only.

use crate::camera::Camera;
use crate::config::{Config, KeypointSpec};
use crate::error::{Error, Result};
use crate::frame::{Frame, TrackEstimate};
use crate::io::{self, DetectionFormat, ReadOptions};
use crate::skeleton::Skeleton;
use crate::tracker::{Stats, Tracker};
use std::collections::BTreeSet;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Machine-readable summary of a run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// Frames processed.
    pub frames: usize,
    /// Tracks born.
    pub tracks_started: usize,
    /// Distinct track ids written to the output.
    pub tracks_output: usize,
    /// Output rows (track-frames).
    pub rows_output: usize,
    /// Seconds spent in the per-frame tracker step (no file I/O).
    pub tracker_seconds: f64,
    /// `frames / tracker_seconds`.
    pub fps_tracker: f64,
    /// Wall-clock seconds of the whole run.
    pub total_seconds: f64,
    /// Counters of non-fatal oddities.
    pub stats: Stats,
    /// Tracks output file, if written.
    pub tracks_file: Option<PathBuf>,
    /// Poses output file, if written.
    pub poses_file: Option<PathBuf>,
}

/// Options of a batch run that are not part of the config.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Show a progress line on stderr (only when it is a terminal).
    pub progress: bool,
}

/// The format named by the config.
pub fn detection_format(cfg: &Config) -> Result<DetectionFormat> {
    cfg.detections
        .format
        .parse()
        .map_err(|e: String| Error::config(&cfg.source, "detections.format", e))
}

/// Reader options derived from the config.
pub fn read_options(cfg: &Config) -> ReadOptions {
    ReadOptions {
        min_keypoints: cfg.detections.min_keypoints,
        keypoint_min_score: cfg.tracker.keypoint_min_score,
        frame_offset: cfg.detections.frame_offset,
        frame_rule: cfg.detections.frame_rule,
        ..ReadOptions::default()
    }
}

/// Camera-off schedule as (camera index, from, to); unknown names are errors.
pub fn camera_off_schedule(cfg: &Config, cameras: &[Camera]) -> Result<Vec<(usize, i64, i64)>> {
    cfg.camera_off
        .iter()
        .enumerate()
        .map(|(i, off)| {
            let c = cameras
                .iter()
                .position(|c| c.name == off.camera)
                .ok_or_else(|| {
                    let names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
                    Error::config(
                        &cfg.source,
                        format!("camera_off[{i}].camera"),
                        format!(
                            "no camera named `{}` (known: {})",
                            off.camera,
                            names.join(", ")
                        ),
                    )
                })?;
            Ok((c, off.from, off.to))
        })
        .collect()
}

/// Moves every detection of `frame` into its camera's ideal pinhole image
/// ([`Camera::undistort_detection`]); cameras without distortion are
/// untouched.
pub fn undistort_frame(frame: &mut Frame, cameras: &[Camera]) {
    for (cam, view) in cameras.iter().zip(frame.views.iter_mut()) {
        if cam.distortion.is_none() {
            continue;
        }
        for det in view.iter_mut().flatten() {
            cam.undistort_detection(det);
        }
    }
}

/// Switches off the scheduled cameras in `frame`.
pub fn apply_camera_off(frame: &mut Frame, schedule: &[(usize, i64, i64)]) {
    for &(c, from, to) in schedule {
        if (from..=to).contains(&frame.number) {
            if let Some(v) = frame.views.get_mut(c) {
                *v = None;
            }
        }
    }
}

/// Runs the whole sequence of `cfg`: its detection files, or with
/// `[simulation]` the simulated scene (see [`crate::demo::run`] for the
/// scores as well).
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunSummary> {
    if cfg.simulation.is_some() {
        return crate::demo::run(cfg, opts).map(|d| d.run);
    }
    let cameras = cfg.cameras.load(&cfg.source)?;
    let format = detection_format(cfg)?;
    let frames = io::open_detections(format, &cfg.detections.paths, &cameras, &read_options(cfg))?;
    let source = cfg.detections.paths[0].clone();
    track_frames(cfg, cameras, frames, &source, opts, |_, _| {})
}

/// Number of keypoints per detection that the config's convention implies;
/// `None` when it does not say (boxes only, or no convention given).
pub fn expected_keypoints(spec: &KeypointSpec) -> Option<usize> {
    match spec {
        KeypointSpec::Named(n) => Skeleton::by_name(n).map(|s| s.count()),
        KeypointSpec::Count(n) => Some(*n),
        KeypointSpec::None => None,
    }
}

/// Rejects a detection whose keypoint count contradicts
/// `detections.keypoints`: the readers only check that the count is
/// consistent, not that it is the convention the config promises.
pub fn check_keypoints(
    frame: &Frame,
    expected: Option<usize>,
    cameras: &[Camera],
    source: &Path,
) -> Result<()> {
    let Some(k) = expected else { return Ok(()) };
    for (cam, view) in cameras.iter().zip(&frame.views) {
        let Some(dets) = view else { continue };
        // Boxes without keypoints are allowed: a pose detector may fail on
        // a person it still boxes.
        if let Some(j) = dets
            .iter()
            .position(|d| !d.keypoints.is_empty() && d.keypoints.len() != k)
        {
            return Err(Error::input(
                source,
                None,
                format!(
                    "frame {}, camera `{}`, detection {j}: {} keypoints, but \
                     detections.keypoints promises {k}",
                    frame.number,
                    cam.name,
                    dets[j].keypoints.len()
                ),
            ));
        }
    }
    Ok(())
}

/// The batch loop shared by file and simulated input: tracks every frame of
/// `frames`, streams the estimates to the `[output]` files (committed only
/// once the whole sequence went through) and to `each(frame, tracks)`.
/// `source` names the input in errors about the sequence as a whole.
pub fn track_frames(
    cfg: &Config,
    cameras: Vec<Camera>,
    frames: impl Iterator<Item = Result<Frame>>,
    source: &Path,
    opts: &RunOptions,
    mut each: impl FnMut(i64, &[TrackEstimate]),
) -> Result<RunSummary> {
    let start = Instant::now();
    let schedule = camera_off_schedule(cfg, &cameras)?;
    let expected = expected_keypoints(&cfg.detections.keypoints);
    let (mut tracks_out, mut poses_out) = io::create_writers(
        cfg.output.format,
        cfg.output.tracks.as_deref(),
        cfg.output.poses.as_deref(),
    )?;
    let mut tracker = Tracker::new(
        &cfg.tracker,
        cfg.detections.min_score,
        cameras,
        cfg.area.clone(),
    );
    let mut progress = Progress::new(opts.progress);
    let mut ids = BTreeSet::new();
    let (mut rows, mut busy) = (0usize, Duration::ZERO);
    for frame in frames {
        let mut frame = frame?;
        // Detections come in the real (distorted) image; the tracker's
        // camera model is a pure pinhole, so undistort them first.
        undistort_frame(&mut frame, tracker.cameras());
        check_keypoints(&frame, expected, tracker.cameras(), source)?;
        apply_camera_off(&mut frame, &schedule);
        let t0 = Instant::now();
        let estimates = tracker.step(&frame);
        busy += t0.elapsed();
        rows += estimates.len();
        ids.extend(estimates.iter().map(|e| e.id));
        if let Some(w) = tracks_out.as_mut() {
            w.write_frame(frame.number, &estimates)?;
        }
        if let Some(w) = poses_out.as_mut() {
            w.write_frame(frame.number, &estimates)?;
        }
        each(frame.number, &estimates);
        progress.tick(tracker.stats().frames);
    }
    progress.finish();
    let stats = tracker.stats().clone();
    if stats.frames == 0 {
        return Err(Error::input(source, None, "the sequence has no frames"));
    }
    // Commit only after the whole sequence went through: a failed run leaves
    // no half-written file and never replaces a good one.
    if let Some(w) = tracks_out {
        w.finish()?;
    }
    if let Some(w) = poses_out {
        w.finish()?;
    }
    let secs = busy.as_secs_f64();
    Ok(RunSummary {
        frames: stats.frames,
        tracks_started: stats.tracks_started,
        tracks_output: ids.len(),
        rows_output: rows,
        tracker_seconds: secs,
        fps_tracker: if secs > 0.0 {
            stats.frames as f64 / secs
        } else {
            f64::INFINITY
        },
        total_seconds: start.elapsed().as_secs_f64(),
        stats,
        tracks_file: cfg.output.tracks.clone(),
        poses_file: cfg.output.poses.clone(),
    })
}

/// A one-line progress display on stderr, for runs longer than a second.
struct Progress {
    enabled: bool,
    start: Instant,
    last: Instant,
    shown: bool,
}

impl Progress {
    fn new(wanted: bool) -> Progress {
        let now = Instant::now();
        Progress {
            enabled: wanted && std::io::stderr().is_terminal(),
            start: now,
            last: now,
            shown: false,
        }
    }

    fn tick(&mut self, frames: usize) {
        if !self.enabled || self.last.elapsed() < Duration::from_millis(200) {
            return;
        }
        let elapsed = self.start.elapsed().as_secs_f64();
        if elapsed < 1.0 {
            return;
        }
        self.last = Instant::now();
        self.shown = true;
        eprint!(
            "\r{frames} frames, {:.0} frames/s   ",
            frames as f64 / elapsed
        );
    }

    fn finish(&self) {
        if self.shown {
            eprintln!();
        }
    }
}

/// Converts the detections of `cfg` (any format, or the simulated ones) to
/// native JSON Lines at `out`, written atomically. Returns the number of
/// frames.
pub fn convert(cfg: &Config, out: &Path) -> Result<usize> {
    let (cameras, frames): (Vec<Camera>, Box<dyn Iterator<Item = Result<Frame>>>) =
        if cfg.simulation.is_some() {
            let (cameras, frames) = crate::demo::frames(cfg)?;
            (cameras, Box::new(frames))
        } else {
            let cameras = cfg.cameras.load(&cfg.source)?;
            let format = detection_format(cfg)?;
            let frames =
                io::open_detections(format, &cfg.detections.paths, &cameras, &read_options(cfg))?;
            (cameras, frames)
        };
    let names = cameras.iter().map(|c| c.name.clone()).collect();
    let mut writer = io::JsonlWriter::create(out, names)?;
    let mut n = 0;
    for frame in frames {
        writer.write_frame(&frame?)?;
        n += 1;
    }
    writer.finish()?;
    Ok(n)
}
