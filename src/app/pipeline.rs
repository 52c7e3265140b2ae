//! The batch driver: config in, tracker over every frame, outputs written
//! atomically, summary out. Timing covers the per-frame tracker step only.

use crate::app::advice::Advice;
use crate::app::config::Config;
use crate::app::health_csv::HealthCsvWriter;
use crate::app::progress::{known_length, Progress};
use crate::app::source;
use crate::batch::{BatchParams, BatchSummary, Models, TrackHistory};
use crate::error::{printable, Error, Result, MAX_ECHO};
use crate::io;
use crate::io::files::{AtomicFile, OutputKind};
use crate::model::camera::Camera;
use crate::model::frame::{Frame, TrackEstimate};
use crate::tracker::health::CameraHealth;
use crate::tracker::motion::MotionModel;
use crate::tracker::state::Track;
use crate::tracker::Stats;
use std::collections::BTreeSet;
use std::io::Write;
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
    #[serde(serialize_with = "crate::io::files::serialize_opt_path")]
    pub tracks_file: Option<PathBuf>,
    /// Poses output file, if written.
    #[serde(serialize_with = "crate::io::files::serialize_opt_path")]
    pub poses_file: Option<PathBuf>,
    /// Per-camera health as of the last frame, with every change of state.
    pub cameras: Vec<CameraHealth>,
    /// Camera health CSV, if written.
    #[serde(serialize_with = "crate::io::files::serialize_opt_path")]
    pub health_file: Option<PathBuf>,
    /// Per camera the clock offset estimate at the end of the run (with
    /// `tracker.estimate_offsets`; absent otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub clocks: Vec<crate::tracker::ClockEstimate>,
    /// What the run could not use as given, in words (absent when nothing):
    /// the warnings of [`crate::app::advice`], also printed on stderr with
    /// [`RunOptions::health_warnings`].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    /// What the batch pass did (`[output]` smooth, bones, fill_joints,
    /// fill_gaps, stitch; docs/batch.md); absent when every part is off or
    /// the cameras run on their own clocks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batch: Option<BatchSummary>,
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
    /// Print the run's warnings on stderr as they arise: one line whenever a
    /// camera's health changes, and the input warnings of
    /// [`crate::app::advice`] (also in [`RunSummary::warnings`] either way).
    pub health_warnings: bool,
}

/// Runs the whole sequence of `cfg`: its detection files, or with
/// `[simulation]` the simulated scene (unscored here: see
/// [`crate::app::demo::run`] for the scores).
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunSummary> {
    run_each(cfg, opts, |_, _| {})
}

/// [`run`], handing every frame's estimates to `each(frame, tracks)` as
/// well (the Python package keeps them in memory).
pub fn run_each(
    cfg: &Config,
    opts: &RunOptions,
    each: impl FnMut(i64, &[TrackEstimate]) + Send,
) -> Result<RunSummary> {
    let cfg = source::tracked_config(cfg);
    let (cameras, frames) = source::open(&cfg)?;
    track_frames(&cfg, cameras, frames, source::name(&cfg), opts, each)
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

/// Tracks the in-memory `frames` with `cfg` through the batch loop and
/// returns every estimate as an evaluation row, with the run's summary: for
/// experiments and tests that score a run without files.
pub fn track_rows(
    cfg: &Config,
    cameras: Vec<Camera>,
    frames: Vec<Frame>,
) -> Result<(Vec<crate::eval::mot::BoxRow>, RunSummary)> {
    let mut rows = Vec::new();
    let summary = track_frames(
        cfg,
        cameras,
        frames.into_iter().map(Ok),
        &cfg.source,
        &RunOptions::default(),
        |n, tracks| {
            rows.extend(
                tracks
                    .iter()
                    .map(|t| crate::eval::mot::BoxRow::of_estimate(n, t)),
            )
        },
    )?;
    Ok((rows, summary))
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
    source::check_outputs(cfg, &[])?;
    let schedule = source::camera_off_schedule(cfg, &cameras)?;
    let clocks = source::clocks(cfg, &cameras)?;
    let (tracks, poses) = io::create_writers_with(
        cfg.output.format,
        cfg.output.tracks.as_deref(),
        cfg.output.poses.as_deref(),
        cfg.output.track_columns(),
    )?;
    let mut tracker = cfg
        .batch_tracker(cameras)
        .with_trace(cfg.output.trace.is_some());
    let mut advice = Advice::new(cfg, tracker.cameras(), opts.health_warnings);
    let mut expected = advice.keypoint_count();
    let mut health = Health {
        csv: cfg
            .output
            .health
            .as_deref()
            .map(HealthCsvWriter::create)
            .transpose()?,
        trace: cfg
            .output
            .trace
            .as_deref()
            .map(AtomicFile::create)
            .transpose()?,
        warnings: opts.health_warnings,
        input,
    };
    // The batch pass records each output frame's tracks with its
    // estimates; with a lag (multi mode) the tracker keeps the states of
    // the frames it holds back.
    let mut batch = cfg
        .output
        .batch_params(cfg.tracker.fps)
        .map(|params| Batch {
            params,
            history: TrackHistory::new(),
            online: Vec::new(),
            timed: !cfg.clock.is_empty() || cfg.tracker.estimate_offsets,
            support_frames: cfg.tracker.joint_support_frames(),
            min_cameras: cfg.tracker.joint_min_cameras,
        });
    if batch.is_some() {
        tracker.keep_lagged_states();
    }
    let mut progress = Progress::new(opts.progress, known_length(&frames));
    let mut sink = Sink {
        tracks,
        poses,
        each: &mut each,
        rows: 0,
        ids: BTreeSet::new(),
    };
    let mut busy = Duration::ZERO;
    let gaps = source::gaps_are_empty(cfg);
    let cameras = tracker.cameras().len();
    // Frames of a gap that were not stepped: the tracker was idle, so they
    // would have changed nothing.
    let mut skipped = 0usize;
    let mut last: Option<i64> = None;
    let mut read = 0usize;
    for frame in frames {
        let frame = frame?;
        read += 1;
        // A missing frame number is a frame in which every camera saw
        // nobody: step through it while some track can still change, then
        // jump (an idle tracker stays idle on an empty frame), so the work
        // never grows with the length of a gap.
        let mut n = last.and_then(|l| l.checked_add(1)).filter(|_| gaps);
        let mut stepped = 0usize;
        while let Some(number) = n.filter(|&k| k < frame.number) {
            // Tracks age on every empty frame with a camera on, so this
            // ends within `max_misses` steps, unless every camera is off
            // through the gap: bounded all the same.
            if stepped >= MAX_GAP_STEPS {
                return Err(Error::input(
                    input,
                    None,
                    format!(
                        "frames {} to {}: more than {MAX_GAP_STEPS} frames without detections while tracks are alive (every camera off?): shorten the gap or the [[camera_off]] ranges",
                        last.unwrap_or(number),
                        frame.number
                    ),
                ));
            }
            stepped += 1;
            if tracker.tracks().is_empty() {
                let to = frame.number - 1;
                // The lag's frames first: the skipped ones come after them.
                match batch.as_mut() {
                    Some(b) => {
                        b.flush(&mut tracker);
                        b.skip(number, to);
                    }
                    None => {
                        sink.flush(&mut tracker)?;
                        sink.skip(number, to)?;
                    }
                }
                skipped =
                    skipped.saturating_add(usize::try_from(to - number + 1).unwrap_or(usize::MAX));
                break;
            }
            let empty = Frame::new(number, vec![Some(Vec::new()); cameras]);
            busy += step_one(
                empty,
                &mut tracker,
                &mut sink,
                batch.as_mut(),
                expected,
                (&schedule, &clocks),
                &mut health,
            )?;
            n = number.checked_add(1);
        }
        last = Some(frame.number);
        // The first detections settle a keypoint convention the config
        // leaves out (no track exists before them).
        if let Some(skeleton) = advice.frame(&frame) {
            tracker = tracker.with_skeleton(Some(skeleton));
        }
        expected = advice.keypoint_count();
        busy += step_one(
            frame,
            &mut tracker,
            &mut sink,
            batch.as_mut(),
            expected,
            (&schedule, &clocks),
            &mut health,
        )?;
        // The progress counts the frames of the stream (its known length).
        progress.tick(read);
    }
    let mut batch_summary = None;
    match batch.as_mut() {
        Some(b) => b.flush(&mut tracker),
        None => sink.flush(&mut tracker)?,
    }
    if let Some(b) = batch {
        let motion = MotionModel::new(&cfg.tracker.motion_noise(), 1.0 / cfg.tracker.fps);
        // The convention tracked: the config's, or the one the first
        // detections settled when the config leaves it out.
        let models = Models::new(
            &motion,
            cfg.tracker.shape_jump_std,
            tracker.skeleton().map(|s| (s.count(), s.limbs.as_slice())),
        );
        batch_summary = b.finish(&models, &mut sink)?;
    }
    progress.finish();
    let mut stats = tracker.stats().clone();
    stats.frames += skipped;
    if stats.frames == 0 {
        return Err(Error::input(input, None, "the sequence has no frames"));
    }
    advice.finish(&stats);
    // Commit only after the whole sequence went through: a failed run leaves
    // no half-written file and never replaces a good one.
    if let Some(w) = sink.tracks {
        w.finish()?;
    }
    if let Some(w) = sink.poses {
        w.finish()?;
    }
    if let Some(w) = health.csv {
        w.finish()?;
    }
    if let Some(w) = health.trace {
        w.commit()?;
    }
    let secs = busy.as_secs_f64();
    Ok(RunSummary {
        frames: stats.frames,
        tracks_started: stats.tracks_started,
        tracks_output: sink.ids.len(),
        rows_output: sink.rows,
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
        cameras: tracker.health(),
        health_file: cfg.output.health.clone(),
        clocks: tracker.clock_estimates(),
        warnings: advice.into_warnings(),
        batch: batch_summary,
    })
}

/// Most empty frames of one gap the tracker steps through (it steps only
/// while some track is alive; see [`track_frames`]).
pub const MAX_GAP_STEPS: usize = 10_000_000;

/// Where the cameras' health and the tracker's decisions go, frame by
/// frame.
struct Health<'a> {
    /// `[output] health`.
    csv: Option<HealthCsvWriter>,
    /// `[output] trace`.
    trace: Option<AtomicFile>,
    /// One stderr line per change of state.
    warnings: bool,
    /// The input, to name it in the warnings.
    input: &'a Path,
}

impl Health<'_> {
    /// The health and decisions of the frame just stepped.
    fn frame(&mut self, frame: i64, tracker: &mut crate::tracker::Tracker) -> Result<()> {
        if let Some(out) = self.trace.as_mut() {
            for event in tracker.take_trace() {
                let line = serde_json::to_string(&event)
                    .map_err(|e| Error::Internal(format!("trace event: {e}")))?;
                writeln!(out, "{line}").map_err(|e| Error::io(out.path(), e))?;
            }
        }
        if self.warnings && !tracker.health_changed().is_empty() {
            let report = tracker.health();
            for &c in tracker.health_changed() {
                let h = &report[c];
                // Names and paths are the user's: echoed printable, as
                // errors echo them (a terminal escape must not reach the
                // terminal).
                crate::io::files::stderr_line(&format!(
                    "warning: {}: camera {} is {} from frame {frame} (NIS {:.1}, others {:.1}; residual {:+.1},{:+.1} px; matched {:.0}%; lag {:+.3} s)",
                    printable(&self.input.display().to_string(), MAX_ECHO),
                    printable(&h.name, MAX_ECHO),
                    h.status.name(),
                    h.nis_mean,
                    h.nis_others,
                    h.residual_px[0],
                    h.residual_px[1],
                    100.0 * h.matched_fraction,
                    h.lag_s,
                ));
            }
        }
        if let Some(w) = self.csv.as_mut() {
            w.write_frame(frame, &tracker.health())?;
        }
        Ok(())
    }
}

/// Where the estimates go, frame by frame, and what was written.
struct Sink<F> {
    tracks: Option<io::output::BoxedWriter>,
    poses: Option<io::output::BoxedWriter>,
    each: F,
    rows: usize,
    ids: BTreeSet<u64>,
}

impl<F: FnMut(i64, &[TrackEstimate])> Sink<F> {
    /// Writes the estimates of frame `number`.
    fn write(&mut self, number: i64, estimates: &[TrackEstimate]) -> Result<()> {
        if let Some(w) = self.tracks.as_mut() {
            w.write_frame(number, estimates)?;
        }
        if let Some(w) = self.poses.as_mut() {
            w.write_frame(number, estimates)?;
        }
        (self.each)(number, estimates);
        self.rows += estimates.len();
        self.ids.extend(estimates.iter().map(|e| e.id));
        Ok(())
    }

    /// Frames `from..=to` have no estimates.
    fn skip(&mut self, from: i64, to: i64) -> Result<()> {
        for w in [self.tracks.as_mut(), self.poses.as_mut()]
            .into_iter()
            .flatten()
        {
            w.skip_empty(from, to)?;
        }
        Ok(())
    }

    /// Writes the frames a lag still holds back.
    fn flush(&mut self, tracker: &mut crate::tracker::Tracker) -> Result<()> {
        for (number, estimates) in tracker.flush() {
            self.write(number, &estimates)?;
        }
        Ok(())
    }
}

/// A run's batch pass: the record it fills frame by frame, and the online
/// estimates, written instead when the pass cannot take the run.
struct Batch {
    params: BatchParams,
    history: TrackHistory,
    online: Vec<Online>,
    /// Whether some camera runs on its own clock: the tracker's states are
    /// then at each frame's last image, not one frame period apart, and the
    /// pass (which assumes the period) is not run.
    timed: bool,
    /// `tracker.joint_support_seconds` in frames.
    support_frames: i64,
    /// `tracker.joint_min_cameras`.
    min_cameras: usize,
}

/// One frame of the online output: its estimates, or a gap without any.
enum Online {
    Frame(i64, Vec<TrackEstimate>),
    Gap(i64, i64),
}

impl Batch {
    /// Records output frame `number`: the tracks as they were after it,
    /// and the estimates the tracker gave of it.
    fn record(&mut self, number: i64, tracks: &[Track], estimates: Vec<TrackEstimate>) {
        let since = number - self.support_frames + 1;
        let keep_missed = usize::try_from(self.params.gap_ticks).unwrap_or(usize::MAX);
        self.history.record(
            number,
            tracks,
            &estimates,
            (since, self.min_cameras),
            keep_missed,
        );
        self.online.push(Online::Frame(number, estimates));
    }

    /// Records the frames a lag still holds back.
    fn flush(&mut self, tracker: &mut crate::tracker::Tracker) {
        for (number, estimates, tracks) in tracker.flush_with_states() {
            self.record(number, &tracks, estimates);
        }
    }

    /// Frames `from..=to` went by without a step.
    fn skip(&mut self, from: i64, to: i64) {
        self.history.skip(from, to);
        self.online.push(Online::Gap(from, to));
    }

    /// Runs the pass and writes its estimates (or, for cameras on their own
    /// clocks, the online ones) to `sink` and `each`.
    fn finish(
        self,
        models: &Models,
        sink: &mut Sink<impl FnMut(i64, &[TrackEstimate])>,
    ) -> Result<Option<BatchSummary>> {
        if self.timed {
            for o in self.online {
                match o {
                    Online::Frame(n, e) => sink.write(n, &e)?,
                    Online::Gap(from, to) => sink.skip(from, to)?,
                }
            }
            return Ok(None);
        }
        drop(self.online);
        let (estimates, summary) = crate::batch::run(&self.history, &self.params, models);
        let mut rows = estimates.into_iter().peekable();
        for slot in self.history.slots() {
            let end = slot.tick + slot.len;
            if slot.stepped {
                let e = match rows.next_if(|(t, _)| *t < end) {
                    Some((_, e)) => e,
                    None => Vec::new(),
                };
                sink.write(slot.frame, &e)?;
                continue;
            }
            // A gap the tracker skipped: rows a bridge put into it are
            // written, the frames around them skipped.
            let mut next = slot.tick;
            while let Some((t, e)) = rows.next_if(|(t, _)| *t < end) {
                let frame = |t: u64| slot.frame + (t - slot.tick) as i64;
                if t > next {
                    sink.skip(frame(next), frame(t) - 1)?;
                }
                sink.write(frame(t), &e)?;
                next = t + 1;
            }
            if next < end {
                let frame = |t: u64| slot.frame + (t - slot.tick) as i64;
                sink.skip(frame(next), frame(end - 1))?;
            }
        }
        Ok(Some(summary))
    }
}

/// Prepares one frame, steps the tracker and writes the estimates it
/// returns (of this frame, or with a lag of an earlier one), or records
/// them for the batch pass; returns the time the step took.
fn step_one(
    mut frame: Frame,
    tracker: &mut crate::tracker::Tracker,
    sink: &mut Sink<impl FnMut(i64, &[TrackEstimate])>,
    batch: Option<&mut Batch>,
    expected: Option<usize>,
    (schedule, clocks): (&[(usize, i64, i64)], &[source::Clock]),
    health: &mut Health,
) -> Result<Duration> {
    source::prepare(
        &mut frame,
        tracker.cameras(),
        expected,
        schedule,
        clocks,
        health.input,
    )?;
    let (estimates, busy) = timed_step(tracker, &frame);
    health.frame(frame.number, tracker)?;
    let number = tracker.output_frame();
    match batch {
        Some(b) => {
            b.timed |= !frame.times.is_empty();
            if let Some(number) = number {
                b.record(number, tracker.output_states(), estimates);
            }
        }
        None => {
            if let Some(number) = number {
                sink.write(number, &estimates)?;
            }
        }
    }
    Ok(busy)
}

/// The tracker's step through `frame`, and its time: what `tracker_seconds`
/// counts (the step alone, without reading, preparing or writing), in a
/// batch run and in [`crate::app::online::Online`].
pub(crate) fn timed_step(
    tracker: &mut crate::tracker::Tracker,
    frame: &Frame,
) -> (Vec<TrackEstimate>, Duration) {
    let t0 = Instant::now();
    let estimates = tracker.step(frame);
    (estimates, t0.elapsed())
}

/// Most frames `convert` writes for one gap of MOTChallenge input (a native
/// JSON Lines file needs a line for each frame in which nobody was seen).
pub const MAX_CONVERTED_GAP: i64 = 1_000_000;

/// Converts the detections of `cfg` (any format, or the simulated ones) to
/// native JSON Lines at `out`, written atomically. Returns the number of
/// frames.
pub fn convert(cfg: &Config, out: &Path) -> Result<usize> {
    // Only `out` is written here, not the config's `[output]` files.
    let mut only_inputs = cfg.clone();
    only_inputs.output = Default::default();
    source::check_outputs(&only_inputs, &[("converted", out, OutputKind::File)])?;
    let (cameras, frames) = source::open(cfg)?;
    // The converted file carries the times `[[clock]]` gives.
    let clocks = source::clocks(cfg, &cameras)?;
    let names = cameras.iter().map(|c| c.name.clone()).collect();
    let cameras = cameras.len();
    let mut writer = io::JsonlWriter::create(out, names)?;
    let gaps = source::gaps_are_empty(cfg);
    let mut n = 0;
    let mut last: Option<i64> = None;
    for frame in frames {
        let frame = frame?;
        if let Some(l) = last.filter(|_| gaps) {
            let missing = frame.number.saturating_sub(l).saturating_sub(1);
            if missing > MAX_CONVERTED_GAP {
                return Err(Error::input(
                    source::name(cfg),
                    None,
                    format!(
                        "frames {} to {} have no detections: JSON Lines would need a line for each of these {missing} frames (at most {MAX_CONVERTED_GAP} in a row); renumber the frames",
                        l + 1,
                        frame.number - 1
                    ),
                ));
            }
            for number in l + 1..frame.number {
                let mut empty = Frame::new(number, vec![Some(Vec::new()); cameras]);
                source::apply_clocks(&mut empty, &clocks);
                writer.write_frame(&empty)?;
                n += 1;
            }
        }
        last = Some(frame.number);
        let mut frame = frame;
        source::apply_clocks(&mut frame, &clocks);
        writer.write_frame(&frame)?;
        n += 1;
    }
    writer.finish()?;
    Ok(n)
}
