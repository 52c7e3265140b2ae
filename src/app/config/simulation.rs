//! `[simulation]`: the scene simulator as a detection source.

use serde::Deserialize;

/// `[simulation]`: track a simulated scene instead of detection files, and
/// score the result against the simulator's ground truth. The frame rate is
/// `tracker.fps`, camera outages are `[[camera_off]]`, and the cameras are
/// `[cameras] file` when given, else a ring of `ring` virtual cameras.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationConfig {
    /// People in the scene, all present for the whole sequence. Default 6.
    pub people: usize,
    /// Frames to simulate (at least 1). Default 300 (12 s at 25 fps).
    pub frames: usize,
    /// Random seed: the scene is a pure function of it. Default 1.
    pub seed: u64,
    /// Number of ring cameras around the area (when `[cameras] file` is not
    /// given). Default 4.
    pub ring: Option<usize>,
    /// Where people walk, metres: `[width, depth]` from the origin, or
    /// `[x0, x1, y0, y1]` (only with a calibration file: the ring surrounds
    /// `[0, width] x [0, depth]`). Default `[8, 8]`.
    pub area: Vec<f64>,
    /// Keypoint convention of the detections: `body25`, `coco17` or `none`
    /// (boxes only). Default `none`.
    pub keypoints: String,
    /// Probability that a visible person is not detected. Default 0.1.
    pub miss: f64,
    /// Mean false boxes per camera and frame (Poisson). Default 0.5.
    pub false_positives: f64,
    /// Std of each box edge in pixels. Default 4.
    pub box_noise: f64,
    /// Std of each keypoint coordinate in pixels. Default 3.
    pub keypoint_noise: f64,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        SimulationConfig {
            people: 6,
            frames: 300,
            seed: 1,
            ring: None,
            area: vec![8.0, 8.0],
            keypoints: "none".into(),
            miss: 0.1,
            false_positives: 0.5,
            box_noise: 4.0,
            keypoint_noise: 3.0,
        }
    }
}

impl SimulationConfig {
    /// Ring cameras used when no calibration file is given.
    pub const DEFAULT_RING: usize = 4;

    /// The walking area as `[x0, x1, y0, y1]`.
    pub fn floor_area(&self) -> [f64; 4] {
        match self.area[..] {
            [w, d] => [0.0, w, 0.0, d],
            [x0, x1, y0, y1] => [x0, x1, y0, y1],
            _ => [f64::NAN; 4],
        }
    }

    /// Range checks; on failure, the key (without `simulation.`) and the reason.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let fail = |k: &str, m: &str| Err((k.to_string(), m.to_string()));
        use crate::sim::{MAX_COORDINATE, MAX_EXTENT, MAX_FALSE_POSITIVES, MAX_FRAMES};
        use crate::sim::{MAX_PEOPLE, MAX_RING};
        if self.frames == 0 {
            return fail("frames", "must be at least 1");
        }
        if self.frames > MAX_FRAMES {
            return Err(("frames".into(), format!("must be at most {MAX_FRAMES}")));
        }
        if self.people > MAX_PEOPLE {
            return Err(("people".into(), format!("must be at most {MAX_PEOPLE}")));
        }
        if self.ring == Some(0) {
            return fail("ring", "must be at least 1");
        }
        if self.ring.is_some_and(|r| r > MAX_RING) {
            return Err(("ring".into(), format!("must be at most {MAX_RING} cameras")));
        }
        if !matches!(self.area.len(), 2 | 4) {
            return fail(
                "area",
                "must be [width, depth] or [x0, x1, y0, y1] in metres",
            );
        }
        let [x0, x1, y0, y1] = self.floor_area();
        if ![x0, x1, y0, y1].iter().all(|v| v.is_finite()) || x1 <= x0 || y1 <= y0 {
            return fail("area", "must be a non-empty rectangle of finite numbers");
        }
        if [x0, x1, y0, y1].iter().any(|v| v.abs() > MAX_COORDINATE)
            || x1 - x0 > MAX_EXTENT
            || y1 - y0 > MAX_EXTENT
        {
            return fail(
                "area",
                "must lie within 100 km of the origin and be at most 10 km across",
            );
        }
        if !["body25", "coco17", "none"].contains(&self.keypoints.as_str()) {
            return fail("keypoints", "must be \"body25\", \"coco17\" or \"none\"");
        }
        if !(0.0..=1.0).contains(&self.miss) {
            return fail("miss", "must be a probability in [0, 1]");
        }
        let non_negative = [
            ("false_positives", self.false_positives),
            ("box_noise", self.box_noise),
            ("keypoint_noise", self.keypoint_noise),
        ];
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k.into(), format!("must be >= 0, got {v}")));
            }
        }
        if self.false_positives > MAX_FALSE_POSITIVES {
            return fail(
                "false_positives",
                "must be at most 1000 per camera and frame",
            );
        }
        Ok(())
    }
}
