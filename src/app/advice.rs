//! What a run tells its user about input it cannot use as given: the
//! warnings of a batch or stream run that would otherwise end with exit 0
//! and nothing useful.
//!
//! - At the start: a calibration whose numbers look like the wrong units or
//!   axes (the checks of `track cameras`), fewer cameras than a birth needs.
//! - At the first frame with a detection: keypoints in the input that the
//!   config does not mention. Their convention is inferred from their count
//!   when that is unambiguous (25: BODY_25, 17: COCO-17), and they are
//!   tracked; any other count is ignored, with a word.
//! - At the end: cameras that never had a detection, cameras numbered from 0
//!   beside cameras numbered from 1, a poses output left with only its
//!   header, and, when not a single track started, the likely reasons.
//!
//! The warnings go to [`crate::app::pipeline::RunSummary::warnings`] (and
//! the stream's summary) and, when asked, to stderr as they arise.

use std::path::PathBuf;

use crate::app::camera_report;
use crate::app::config::{Config, KeypointSpec};
use crate::error::hints::count;
use crate::error::printable;
use crate::model::camera::Camera;
use crate::model::frame::Frame;
use crate::model::skeleton::Skeleton;
use crate::tracker::Stats;

/// Most cameras named one by one in a warning; the rest are counted.
const NAMED: usize = 8;

/// Where the keypoint convention stands.
#[derive(Debug, Clone, PartialEq)]
enum Keypoints {
    /// The config names it (or `"none"`), or the simulator owns it.
    Given,
    /// Not given, and no detection seen yet.
    Undecided,
    /// Not given, and the first detections had keypoints of this count:
    /// tracked when it names a convention ([`inferred`]), else ignored.
    Inferred(usize),
    /// Not given, and the first detections had none: boxes only.
    Boxes,
    /// Not given, boxes only, and keypoints that appeared later were
    /// reported once.
    Reported,
}

/// The observations of one run and the warnings drawn from them.
#[derive(Debug)]
pub struct Advice {
    /// Names the run (its config) in the warnings printed on stderr.
    input: PathBuf,
    /// Print each warning on stderr as it arises.
    print: bool,
    warnings: Vec<String>,
    names: Vec<String>,
    /// Per camera: detections seen, and the first frame with one.
    detections: Vec<usize>,
    first: Vec<Option<i64>>,
    keypoints: Keypoints,
    /// The keypoint count the tracker tracks (given or inferred).
    tracked: Option<usize>,
    birth_min_cameras: usize,
    min_score: f64,
    poses: Option<PathBuf>,
    /// The calibration's unit and axis warnings, for the end-of-run reasons.
    calibration: Vec<String>,
    has_area: bool,
}

impl Advice {
    /// Starts watching a run of `cfg` on `cameras` (the config as the tracker
    /// sees it: a simulated one carries its keypoint convention), with the
    /// start-of-run warnings. `print` prints each warning on stderr as it
    /// arises, after the config's name.
    pub fn new(cfg: &Config, cameras: &[Camera], print: bool) -> Advice {
        let keypoints = match (&cfg.detections.keypoints, &cfg.simulation) {
            (KeypointSpec::None, None) => Keypoints::Undecided,
            _ => Keypoints::Given,
        };
        let mut advice = Advice {
            input: cfg.source.clone(),
            print,
            warnings: Vec::new(),
            names: cameras.iter().map(|c| c.name.clone()).collect(),
            detections: vec![0; cameras.len()],
            first: vec![None; cameras.len()],
            keypoints,
            tracked: cfg.detections.keypoints.count(),
            birth_min_cameras: cfg.tracker.birth_min_cameras,
            min_score: cfg.detections.min_score,
            poses: cfg.output.poses.clone(),
            calibration: Vec::new(),
            has_area: cfg.area.is_some(),
        };
        advice.calibration = calibration_warnings(cameras);
        for w in advice.calibration.clone() {
            advice.warn(w);
        }
        if cameras.len() < advice.birth_min_cameras {
            advice.warn(format!(
                "{} in the calibration, but a track is born only where tracker.birth_min_cameras = {} cameras see a person: no track can start (one view cannot place a person in depth reliably; set tracker.birth_min_cameras = 1 to try anyway)",
                count(cameras.len(), "camera", "cameras"),
                advice.birth_min_cameras
            ));
        }
        advice
    }

    /// Records one frame as read (before its preparation); returns the
    /// skeleton the tracker must take from now on when this frame settles
    /// an inferred keypoint convention (at the first frame with any
    /// detection, before any track exists: nothing tracked so far depends
    /// on it).
    pub fn frame(&mut self, frame: &Frame) -> Option<Skeleton> {
        let mut any = false;
        for (c, view) in frame.views.iter().enumerate().take(self.detections.len()) {
            let Some(dets) = view else { continue };
            if !dets.is_empty() {
                any = true;
                self.detections[c] += dets.len();
                self.first[c].get_or_insert(frame.number);
            }
        }
        if !any {
            return None;
        }
        let found = frame
            .views
            .iter()
            .flatten()
            .flatten()
            .map(|d| d.keypoints.len())
            .find(|&k| k > 0);
        match (&self.keypoints, found) {
            (Keypoints::Undecided, None) => {
                self.keypoints = Keypoints::Boxes;
                None
            }
            (Keypoints::Undecided, Some(k)) => {
                let skeleton = inferred(k);
                let config = "detections.keypoints";
                match &skeleton {
                    Some(sk) => {
                        self.warn(format!(
                            "frame {}: the detections carry {k} keypoints and {config} is not set: tracking them as `{}` (set {config} = \"{}\" to say so, or \"none\" for boxes only)",
                            frame.number, sk.name, sk.name
                        ));
                        self.tracked = Some(k);
                    }
                    None => {
                        self.warn(format!(
                            "frame {}: the detections carry {k} keypoints, but {config} is not set and {k} joints name no convention: the keypoints are ignored (set {config} = {k}, or a table with limbs and a template, to track them)",
                            frame.number
                        ));
                    }
                }
                self.keypoints = Keypoints::Inferred(k);
                skeleton
            }
            (Keypoints::Boxes, Some(k)) => {
                self.warn(format!(
                    "frame {}: detections with {k} keypoints, but the first detections had none and detections.keypoints is not set: the keypoints are ignored (set detections.keypoints to track them)",
                    frame.number
                ));
                self.keypoints = Keypoints::Reported;
                None
            }
            _ => None,
        }
    }

    /// The keypoint count the tracker now tracks (`None`: boxes only).
    pub fn keypoint_count(&self) -> Option<usize> {
        self.tracked
    }

    /// The end-of-run warnings, given the tracker's counters.
    pub fn finish(&mut self, stats: &Stats) {
        let silent: Vec<&str> = self
            .names
            .iter()
            .zip(&self.detections)
            .filter(|(_, &n)| n == 0)
            .map(|(name, _)| name.as_str())
            .collect();
        let seen = self.names.len() - silent.len();
        if !silent.is_empty() && seen > 0 {
            self.warn(format!(
                "{} never had a detection (an empty file, or a camera that never appears in the input){}",
                named("camera", "cameras", &silent),
                if seen < self.birth_min_cameras {
                    format!(
                        "; only {} had any, and a birth needs tracker.birth_min_cameras = {}",
                        count(seen, "camera", "cameras"),
                        self.birth_min_cameras
                    )
                } else {
                    String::new()
                }
            ));
        }
        if let Some(w) = self.numbering() {
            self.warn(w);
        }
        if let Some(poses) = self.poses.clone() {
            if self.tracked.is_none() && stats.frames > 0 {
                let why = match self.keypoints {
                    Keypoints::Given => "detections.keypoints is \"none\"",
                    Keypoints::Inferred(_) | Keypoints::Reported => {
                        "the detections' keypoints were ignored, as said above"
                    }
                    Keypoints::Undecided | Keypoints::Boxes => "the detections carry none",
                };
                self.warn(format!(
                    "the poses output {} holds only its header: no keypoints were tracked ({why})",
                    printable(&poses.display().to_string(), 120)
                ));
            }
        }
        if stats.tracks_started == 0 && stats.frames > 0 {
            let reasons = self.no_track_reasons(stats);
            self.warn(format!(
                "no track was started in {}: {}",
                count(stats.frames, "frame", "frames"),
                reasons.join("; ")
            ));
        }
    }

    /// Every warning so far, in order.
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The warnings, for a summary.
    pub fn into_warnings(self) -> Vec<String> {
        self.warnings
    }

    fn warn(&mut self, message: String) {
        if self.print {
            eprintln!(
                "warning: {}: {message}",
                printable(&self.input.display().to_string(), 200)
            );
        }
        self.warnings.push(message);
    }

    /// Cameras whose first detection is in frame 0 beside cameras whose
    /// first is in frame 1: numbered from 0 and from 1, so one is shifted by
    /// a frame against the others.
    fn numbering(&self) -> Option<String> {
        let starting = |n: i64| -> Vec<&str> {
            self.names
                .iter()
                .zip(&self.first)
                .filter(|(_, f)| **f == Some(n))
                .map(|(name, _)| name.as_str())
                .collect()
        };
        let (zero, one) = (starting(0), starting(1));
        if zero.is_empty() || one.is_empty() {
            return None;
        }
        Some(format!(
            "the detections of {} start at frame 0, those of {} at frame 1: if the files count frames from 0 and from 1, one side is a frame off against the other (MOTChallenge counts from 1); renumber one side so that the same number is the same moment",
            named("camera", "cameras", &zero),
            named("camera", "cameras", &one)
        ))
    }

    /// Why a run may have started no track, from what it saw.
    fn no_track_reasons(&self, stats: &Stats) -> Vec<String> {
        let total: usize = self.detections.iter().sum();
        let seen = self.detections.iter().filter(|&&n| n > 0).count();
        let mut reasons = Vec::new();
        if total == 0 {
            reasons.push("no camera had a single detection".to_string());
            return reasons;
        }
        if seen < self.birth_min_cameras {
            reasons.push(format!(
                "a birth needs tracker.birth_min_cameras = {} cameras to see a person, and only {} had detections",
                self.birth_min_cameras,
                count(seen, "camera", "cameras")
            ));
        }
        reasons.extend(self.calibration.iter().cloned());
        if stats.low_score >= total {
            reasons.push(format!(
                "every detection scores below detections.min_score = {}",
                self.min_score
            ));
        } else if stats.low_score * 2 > total {
            reasons.push(format!(
                "{} of {} detections score below detections.min_score = {}",
                stats.low_score, total, self.min_score
            ));
        }
        if stats.outside_area * 2 > total {
            reasons.push(format!(
                "{} of {} detections stand {}above the horizon, where their feet meet no floor (check the calibration's units and axes with `track cameras`)",
                stats.outside_area,
                total,
                if self.has_area { "outside [area] or " } else { "" }
            ));
        }
        if let Some(w) = self.numbering() {
            reasons.push(w);
        }
        if reasons.is_empty() {
            reasons.push(format!(
                "the cameras' detections never met on the floor (tracker.birth_bandwidth) in {} at once: check the calibration with `track cameras` and that the same frame number is the same moment in every camera",
                count(self.birth_min_cameras, "camera", "cameras")
            ));
        }
        reasons
    }
}

/// The convention a keypoint count names without doubt among the ones we
/// know, as the tracker takes it.
fn inferred(k: usize) -> Option<Skeleton> {
    [Skeleton::body25(), Skeleton::coco17()]
        .into_iter()
        .find(|s| s.count() == k)
}

/// What the checks of `track cameras` say about the calibration as a
/// whole, grouped: cameras kilometres up (millimetres or centimetres read
/// as metres, with the scale that would fix it), cameras below the floor
/// and cameras that see no floor (both: the axes).
fn calibration_warnings(cameras: &[Camera]) -> Vec<String> {
    let reports = camera_report::report(cameras);
    let mut out = Vec::new();
    // A camera this high or this far is not in a room measured in metres.
    let far = |r: &camera_report::CameraReport| {
        r.centre[2] > 100.0 || r.centre.iter().map(|v| v * v).sum::<f64>().sqrt() > 1000.0
    };
    let high: Vec<&camera_report::CameraReport> = reports.iter().filter(|r| far(r)).collect();
    if !high.is_empty() {
        let heights: Vec<f64> = high.iter().map(|r| r.centre[2]).collect();
        let lo = heights.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let names: Vec<&str> = high.iter().map(|r| r.name.as_str()).collect();
        // Cameras hang 2-4 m up: the power of ten that brings them there.
        let scale = if lo > 500.0 {
            "0.001 (millimetres)"
        } else {
            "0.01 (centimetres)"
        };
        out.push(format!(
            "{} {:.0}{} m above the floor: the calibration's units are not metres; set [cameras] scale = {scale}",
            with_verb(&names, "is", "are"),
            lo,
            if hi > lo + 0.5 { format!("-{hi:.0}") } else { String::new() },
        ));
    }
    let below = names_where(&reports, |r| r.centre[2] < 0.0);
    if !below.is_empty() {
        out.push(format!(
            "{} below the floor (z < 0): is the vertical axis z? (set [cameras] axes, e.g. \"x,z,-y\")",
            with_verb(&below, "is", "are")
        ));
    }
    let blind = names_where(&reports, |r| {
        r.floor_polygon.is_empty() && !far(r) && r.centre[2] >= 0.0
    });
    if !blind.is_empty() {
        out.push(format!(
            "{} no floor (z = 0): it looks up or sideways; check [cameras] axes",
            with_verb(&blind, "sees", "see")
        ));
    }
    out.iter()
        .map(|w| {
            format!("{w} (`track cameras --config FILE` shows each camera's position and view)")
        })
        .collect()
}

/// The names of the cameras whose report satisfies `keep`.
fn names_where(
    reports: &[camera_report::CameraReport],
    keep: impl Fn(&camera_report::CameraReport) -> bool,
) -> Vec<&str> {
    reports
        .iter()
        .filter(|r| keep(r))
        .map(|r| r.name.as_str())
        .collect()
}

/// `camera A is` / `cameras A, B are`.
fn with_verb(names: &[&str], one: &str, many: &str) -> String {
    let verb = if names.len() == 1 { one } else { many };
    format!("{} {verb}", named("camera", "cameras", names))
}

/// `camera A` / `cameras A, B and 3 more`.
fn named(one: &str, many: &str, names: &[&str]) -> String {
    let shown: Vec<String> = names.iter().take(NAMED).map(|n| printable(n, 80)).collect();
    let rest = names.len().saturating_sub(NAMED);
    let list = if rest > 0 {
        format!("{} and {rest} more", shown.join(", "))
    } else {
        shown.join(", ")
    };
    if names.len() == 1 {
        format!("{one} {list}")
    } else {
        format!("{many} {list}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_listed_then_counted() {
        assert_eq!(named("camera", "cameras", &["a"]), "camera a");
        assert_eq!(named("camera", "cameras", &["a", "b"]), "cameras a, b");
        let many: Vec<String> = (0..10).map(|i| format!("c{i}")).collect();
        let refs: Vec<&str> = many.iter().map(String::as_str).collect();
        assert!(named("camera", "cameras", &refs).ends_with("c7 and 2 more"));
    }

    #[test]
    fn only_unambiguous_counts_are_inferred() {
        assert_eq!(inferred(25).unwrap().name, "body25");
        assert_eq!(inferred(17).unwrap().name, "coco17");
        assert!(inferred(18).is_none());
    }
}
