//! A tracker stepped one frame at a time by its caller, with the
//! preparation its config gives every frame: what `track stream` runs per
//! frame of its input and what the Python package's `Tracker` wraps.
//!
//! The caller hands over frames in order, one per time step (frames are
//! not invented between two it gives, as in the native JSON Lines); each is
//! prepared as the batch pipeline prepares it ([`source::prepare`]:
//! undistortion, the keypoint convention's check, `[[clock]]`,
//! `[[camera_off]]`) and then stepped, so the estimates are those of a
//! batch run on the same frames.

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::app::advice::Advice;
use crate::app::config::Config;
use crate::app::pipeline;
use crate::app::source::{self, Clock};
use crate::error::{Error, Result};
use crate::model::frame::{Frame, TrackEstimate};
use crate::tracker::Tracker;

/// A [`Tracker`] with its config's per-frame preparation.
///
/// ```no_run
/// use track::app::online::Online;
/// use track::{Config, Detection, Frame};
/// # fn main() -> track::Result<()> {
/// let cfg = Config::load("configs/cmc1.toml".as_ref())?;
/// let mut online = Online::from_config(&cfg, "my detector".as_ref())?;
/// let seen = Detection { bbox: [900.0, 300.0, 80.0, 240.0], score: 0.9, ..Default::default() };
/// // Frame 1: the first camera sees one person, the others nobody.
/// let mut views = vec![Some(Vec::new()); online.tracker().cameras().len()];
/// views[0] = Some(vec![seen]);
/// let estimates = online.step(Frame::new(1, views))?;
/// # let _ = estimates;
/// # Ok(())
/// # }
/// ```
pub struct Online {
    tracker: Tracker,
    /// `[[camera_off]]` as (camera, from, to).
    schedule: Vec<(usize, i64, i64)>,
    /// `[[clock]]`, per camera (empty without).
    clocks: Vec<Clock>,
    /// The input's warnings, and the keypoint convention when the config
    /// leaves it to the first detections.
    advice: Advice,
    /// Names the input in errors.
    source: PathBuf,
    /// The number of the last frame stepped.
    last: Option<i64>,
    /// Time spent in [`Tracker::step`] so far.
    busy: Duration,
}

impl Online {
    /// The tracker of `cfg`: its cameras (the calibration, or with
    /// `[simulation]` and no file the simulator's ring), parameters,
    /// `min_score`, `[area]`, keypoint convention, `[[camera_off]]` and
    /// `[[clock]]`. Errors about the frames name `input`.
    pub fn from_config(cfg: &Config, input: &Path) -> Result<Online> {
        let cameras = source::cameras(cfg)?;
        Ok(Online {
            schedule: source::camera_off_schedule(cfg, &cameras)?,
            clocks: source::clocks(cfg, &cameras)?,
            advice: Advice::new(cfg, &cameras, false),
            tracker: cfg.tracker(cameras),
            source: input.to_path_buf(),
            last: None,
            busy: Duration::ZERO,
        })
    }

    /// The estimates a `[tracker] lag` still holds back, oldest first, each
    /// with its frame number (see [`Tracker::flush`]); call it at the end.
    pub fn flush(&mut self) -> Vec<(i64, Vec<TrackEstimate>)> {
        self.tracker.flush()
    }

    /// Ends the run: the warnings about its input (those of
    /// [`crate::app::advice`]).
    pub fn finish(mut self) -> Vec<String> {
        self.advice.finish(self.tracker.stats());
        self.advice.into_warnings()
    }

    /// The tracker (its cameras, tracks, statistics and camera health).
    pub fn tracker(&self) -> &Tracker {
        &self.tracker
    }

    /// Seconds spent in the tracker's step so far, timed as a batch run
    /// times its `tracker_seconds` (the step alone, not the frame's
    /// preparation): `frames / tracker_seconds` is the `fps_tracker` of
    /// `track run --json`.
    pub fn tracker_seconds(&self) -> f64 {
        self.busy.as_secs_f64()
    }

    /// Prepares `frame` and steps the tracker through it; returns the
    /// frame's estimates, sorted by id. Frame numbers must increase from
    /// call to call. A refused frame (a number that does not increase,
    /// keypoints that break the convention) leaves everything as it was.
    pub fn step(&mut self, mut frame: Frame) -> Result<Vec<TrackEstimate>> {
        if let Some(last) = self.last.filter(|&l| frame.number <= l) {
            return Err(Error::input(
                &self.source,
                None,
                format!(
                    "frame {} after frame {last}: frame numbers must increase",
                    frame.number
                ),
            ));
        }
        // The first detections settle a keypoint convention the config
        // leaves out (no track exists before them).
        if let Some(skeleton) = self.advice.frame(&frame) {
            self.tracker.set_skeleton(Some(skeleton));
        }
        source::prepare(
            &mut frame,
            self.tracker.cameras(),
            self.advice.keypoint_count(),
            &self.schedule,
            &self.clocks,
            &self.source,
        )?;
        self.last = Some(frame.number);
        let (estimates, busy) = pipeline::timed_step(&mut self.tracker, &frame);
        self.busy += busy;
        Ok(estimates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stepping_gives_the_batch_runs_estimates_and_refuses_going_back() {
        let over = ["simulation.frames=40".to_string()];
        let mut cfg = crate::app::demo::default_config(&over).unwrap();
        // The stepper is causal: it equals the run without the batch pass
        // (which writes square footprints by default, docs/batch.md).
        cfg.output.batch = false;
        let (cameras, frames) = source::simulated_frames(&cfg).unwrap();
        let frames: Vec<Frame> = frames.map(|f| f.unwrap()).collect();
        let (batch, _) = pipeline::track_rows(&cfg, cameras, frames.clone()).unwrap();
        let mut online = Online::from_config(&cfg, Path::new("test")).unwrap();
        let mut stepped = Vec::new();
        for f in &frames {
            let n = f.number;
            let estimates = online.step(f.clone()).unwrap();
            stepped.extend(
                estimates
                    .iter()
                    .map(|e| crate::eval::mot::BoxRow::of_estimate(n, e)),
            );
        }
        assert!(batch.len() > 100, "{}", batch.len());
        assert_eq!(stepped, batch);
        let busy = online.tracker_seconds();
        assert!(busy > 0.0, "{busy}");
        let e = online.step(frames[3].clone()).unwrap_err();
        assert!(e.to_string().contains("frame numbers must increase"), "{e}");
        assert_eq!(e.exit_code(), 2);
        // A refused frame is not stepped: no time is added.
        assert_eq!(online.tracker_seconds(), busy);
    }
}
