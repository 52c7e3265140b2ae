//! The batch driver: config in, tracker over every frame, outputs written
//! atomically, summary out. Timing covers the per-frame tracker step only.

use crate::app::config::Config;
use crate::app::progress::{known_length, Progress};
use crate::app::source;
use crate::error::{Error, Result};
use crate::io;
use crate::model::camera::Camera;
use crate::model::frame::{Frame, TrackEstimate};
use crate::tracker::Stats;
use std::collections::BTreeSet;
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
    /// Run the frame loop on the calling thread (inside the caller's rayon
    /// pool, if any) instead of a pool of its own: for many sequences run
    /// side by side ([`crate::app::many`]).
    pub shared_pool: bool,
}

/// Runs the whole sequence of `cfg`: its detection files, or with
/// `[simulation]` the simulated scene (unscored here: see
/// [`crate::app::demo::run`] for the scores).
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunSummary> {
    let cfg = source::tracked_config(cfg);
    let (cameras, frames) = source::open(&cfg)?;
    track_frames(&cfg, cameras, frames, source::name(&cfg), opts, |_, _| {})
}

/// The batch loop shared by file and simulated input: tracks every frame of
/// `frames`, streams the estimates to the `[output]` files (committed only
/// once the whole sequence went through) and to `each(frame, tracks)`.
/// `input` names the input in errors about the sequence as a whole.
pub fn track_frames(
    cfg: &Config,
    cameras: Vec<Camera>,
    frames: impl Iterator<Item = Result<Frame>> + Send,
    input: &Path,
    opts: &RunOptions,
    each: impl FnMut(i64, &[TrackEstimate]) + Send,
) -> Result<RunSummary> {
    if opts.shared_pool {
        return track_frames_here(cfg, cameras, frames, input, opts, each);
    }
    // The whole loop runs on the pool's threads (see `frame_loop_pool`).
    let pool = crate::tracker::frame_loop_pool()?;
    pool.install(|| track_frames_here(cfg, cameras, frames, input, opts, each))
}

/// [`track_frames`] on the calling thread.
fn track_frames_here(
    cfg: &Config,
    cameras: Vec<Camera>,
    frames: impl Iterator<Item = Result<Frame>>,
    input: &Path,
    opts: &RunOptions,
    mut each: impl FnMut(i64, &[TrackEstimate]),
) -> Result<RunSummary> {
    let start = Instant::now();
    let schedule = source::camera_off_schedule(cfg, &cameras)?;
    let expected = cfg.detections.keypoints.count();
    let (mut tracks_out, mut poses_out) = io::create_writers_with(
        cfg.output.format,
        cfg.output.tracks.as_deref(),
        cfg.output.poses.as_deref(),
        cfg.output.track_columns(),
    )?;
    let mut tracker = cfg.tracker(cameras);
    let mut progress = Progress::new(opts.progress, known_length(&frames));
    let mut ids = BTreeSet::new();
    let (mut rows, mut busy) = (0usize, Duration::ZERO);
    for frame in frames {
        let mut frame = frame?;
        source::prepare(&mut frame, tracker.cameras(), expected, &schedule, input)?;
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
        return Err(Error::input(input, None, "the sequence has no frames"));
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

/// Converts the detections of `cfg` (any format, or the simulated ones) to
/// native JSON Lines at `out`, written atomically. Returns the number of
/// frames.
pub fn convert(cfg: &Config, out: &Path) -> Result<usize> {
    let (cameras, frames) = source::open(cfg)?;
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
