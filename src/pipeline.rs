//! The batch driver: config in, tracker over every frame, outputs written
//! atomically, summary out. Timing covers the per-frame tracker step only.

use crate::camera::Camera;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::frame::{Frame, TrackEstimate};
use crate::io::{self, DetectionFormat, ReadOptions};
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
    frames: impl Iterator<Item = Result<Frame>> + Send,
    source: &Path,
    opts: &RunOptions,
    each: impl FnMut(i64, &[TrackEstimate]) + Send,
) -> Result<RunSummary> {
    // The whole loop runs on the pool's threads (see `frame_loop_pool`).
    let pool = crate::tracker::frame_loop_pool()?;
    pool.install(|| track_frames_here(cfg, cameras, frames, source, opts, each))
}

/// [`track_frames`] on the calling thread.
fn track_frames_here(
    cfg: &Config,
    cameras: Vec<Camera>,
    frames: impl Iterator<Item = Result<Frame>>,
    source: &Path,
    opts: &RunOptions,
    mut each: impl FnMut(i64, &[TrackEstimate]),
) -> Result<RunSummary> {
    let start = Instant::now();
    let schedule = camera_off_schedule(cfg, &cameras)?;
    let expected = cfg.detections.keypoints.count();
    let (mut tracks_out, mut poses_out) = io::create_writers(
        cfg.output.format,
        cfg.output.tracks.as_deref(),
        cfg.output.poses.as_deref(),
    )?;
    let mut tracker = Tracker::from_config(cfg, cameras);
    let mut progress = Progress::new(opts.progress, known_length(&frames));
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

/// A one-line progress display on stderr, for runs longer than a second:
/// frames done, frames/s, and with a known total the share done and an ETA.
struct Progress {
    enabled: bool,
    total: Option<usize>,
    start: Instant,
    last: Instant,
    shown: bool,
}

impl Progress {
    /// `total` is the frame count when the input knows it up front.
    fn new(wanted: bool, total: Option<usize>) -> Progress {
        let now = Instant::now();
        Progress {
            // A log file or a pipe would fill with carriage-return lines.
            enabled: wanted && std::io::stderr().is_terminal(),
            total,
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
        eprint!("\r{}   ", progress_line(frames, self.total, elapsed));
    }

    fn finish(&self) {
        if self.shown {
            eprintln!();
        }
    }
}

/// The frame total an input announces through `size_hint`, when it is exact.
/// Readers that know their length up front (MOTChallenge's frame range,
/// OpenPose's file list, the simulator's frame count) report it; a stream
/// (JSON Lines) does not, and gets no ETA.
pub fn known_length<I: Iterator + ?Sized>(frames: &I) -> Option<usize> {
    match frames.size_hint() {
        (lo, Some(hi)) if lo == hi && lo > 0 => Some(lo),
        _ => None,
    }
}

/// The progress text after `done` frames in `elapsed` seconds, e.g.
/// `1200/3000 frames (40%), 410 frames/s, ETA 0:04`.
pub fn progress_line(done: usize, total: Option<usize>, elapsed: f64) -> String {
    let rate = if elapsed > 0.0 {
        done as f64 / elapsed
    } else {
        0.0
    };
    match total {
        Some(total) if total >= done && total > 0 => {
            let left = (total - done) as f64;
            let eta = if rate > 0.0 {
                format_eta(left / rate)
            } else {
                "?".to_string()
            };
            format!(
                "{done}/{total} frames ({:.0}%), {rate:.0} frames/s, ETA {eta}",
                100.0 * done as f64 / total as f64
            )
        }
        _ => format!("{done} frames, {rate:.0} frames/s"),
    }
}

/// Seconds as `M:SS`, or `H:MM:SS` from an hour on (rounded up, so the ETA
/// never reads 0:00 while work is left).
pub fn format_eta(seconds: f64) -> String {
    if !seconds.is_finite() || seconds < 0.0 {
        return "?".to_string();
    }
    let s = seconds.ceil().min(1e9) as u64;
    let (h, m, s) = (s / 3600, (s / 60) % 60, s % 60);
    if h > 0 {
        format!("{h}:{m:02}:{s:02}")
    } else {
        format!("{m}:{s:02}")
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

#[cfg(test)]
mod progress_tests {
    use super::*;

    #[test]
    fn eta_is_minutes_and_seconds_then_hours() {
        assert_eq!(format_eta(0.0), "0:00");
        assert_eq!(format_eta(4.2), "0:05");
        assert_eq!(format_eta(65.0), "1:05");
        assert_eq!(format_eta(3600.0 + 62.0), "1:01:02");
        assert_eq!(format_eta(f64::NAN), "?");
        assert_eq!(format_eta(f64::INFINITY), "?");
    }

    #[test]
    fn progress_line_has_an_eta_only_with_a_total() {
        assert_eq!(
            progress_line(1200, Some(3000), 3.0),
            "1200/3000 frames (40%), 400 frames/s, ETA 0:05"
        );
        assert_eq!(progress_line(1200, None, 3.0), "1200 frames, 400 frames/s");
        // A total that turned out too small is ignored, not shown as -5%.
        assert_eq!(progress_line(10, Some(5), 1.0), "10 frames, 10 frames/s");
        assert_eq!(
            progress_line(0, Some(5), 0.0),
            "0/5 frames (0%), 0 frames/s, ETA ?"
        );
    }

    #[test]
    fn only_exact_lengths_count() {
        assert_eq!(known_length(&(1..=300)), Some(300));
        assert_eq!(known_length(&(1..=300).filter(|_| true)), None);
        assert_eq!(known_length(&std::iter::empty::<i32>()), None);
    }
}
