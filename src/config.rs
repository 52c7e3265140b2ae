//! The parameter tree: one TOML file per sequence, with documented defaults,
//! validated once at start-up.
//!
//! Unknown keys are errors (a typo must not silently fall back to a default).
//! Relative paths resolve against the folder of the config file.

use crate::error::{Error, Result};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A whole run: inputs, outputs and tracker parameters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Calibration. Required unless `[simulation]` is given (which then
    /// uses a ring of virtual cameras when `file` is left out).
    #[serde(default)]
    pub cameras: CamerasConfig,
    /// Detection sources. `format` and `paths` are required unless
    /// `[simulation]` is given, which generates the detections in memory.
    #[serde(default)]
    pub detections: DetectionsConfig,
    /// Simulated input: the scene simulator replaces the detection files and
    /// supplies the ground truth that the run is scored against.
    #[serde(default)]
    pub simulation: Option<SimulationConfig>,
    /// Output files.
    #[serde(default)]
    pub output: OutputConfig,
    /// Area of interest on the floor; detections whose floor point falls
    /// outside are ignored (and counted). None: everywhere.
    #[serde(default)]
    pub area: Option<Area>,
    /// Cameras switched off for frame ranges (reconfiguration experiments).
    #[serde(default)]
    pub camera_off: Vec<CameraOff>,
    /// Tracker parameters.
    #[serde(default)]
    pub tracker: TrackerParams,
    /// Folder of the config file; relative paths were resolved against it.
    #[serde(skip)]
    pub base: PathBuf,
    /// Path of the config file itself (for error messages).
    #[serde(skip)]
    pub source: PathBuf,
}

/// `[cameras]`: the calibration file and how to read it (see
/// [`crate::io::calibrations`] and `docs/formats.md`).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CamerasConfig {
    /// The calibration: our JSON, an EasyMocap folder or `intri.yml`, an
    /// anipose `calibration.toml`, a Panoptic or VoxelPose JSON. Empty when
    /// not given (allowed only with `[simulation]`).
    #[serde(default)]
    pub file: PathBuf,
    /// `json`, `opencv`, `anipose`, `panoptic` or `voxelpose`. Default:
    /// detected from the file.
    #[serde(default)]
    pub format: Option<crate::io::CalibrationFormat>,
    /// Metres per unit of the file's world. Default: the format's (Panoptic
    /// 0.01, VoxelPose 0.001, others 1).
    #[serde(default)]
    pub scale: Option<f64>,
    /// Our x, y, z axes in the file's signed axes, e.g. `"x,z,-y"`.
    /// Default: the format's (Panoptic `"x,z,-y"`, others `"x,y,z"`).
    #[serde(default)]
    pub axes: Option<String>,
    /// `[width, height]` in pixels for formats that do not store it.
    /// Default: twice the principal point.
    #[serde(default)]
    pub image_size: Option<[f64; 2]>,
    /// Cameras to use, in this order. Default: all, in the file's order.
    #[serde(default)]
    pub names: Vec<String>,
}

impl CamerasConfig {
    /// The reader options these keys describe; fails on bad `axes`.
    pub fn options(&self) -> std::result::Result<crate::io::CalibrationOptions, (String, String)> {
        let axes = self
            .axes
            .as_deref()
            .map(crate::io::calibrations::parse_axes)
            .transpose()
            .map_err(|m| ("cameras.axes".to_string(), m))?;
        if let Some(s) = self.scale {
            if !(s.is_finite() && s > 0.0) {
                return Err((
                    "cameras.scale".into(),
                    format!("{s} is not a positive number of metres per unit"),
                ));
            }
        }
        if let Some([w, h]) = self.image_size {
            if !(w.is_finite() && h.is_finite() && w > 0.0 && h > 0.0) {
                return Err((
                    "cameras.image_size".into(),
                    "must be [width, height] in positive pixels".into(),
                ));
            }
        }
        Ok(crate::io::CalibrationOptions {
            format: self.format,
            scale: self.scale,
            axes,
            image_size: self.image_size,
            names: self.names.clone(),
        })
    }

    /// Loads the calibration these keys describe.
    pub fn load(&self, source: &Path) -> Result<Vec<crate::camera::Camera>> {
        let opts = self
            .options()
            .map_err(|(k, m)| Error::config(source, k, m))?;
        crate::io::load_calibration(&self.file, &opts)
    }
}

/// `[detections]`: where detections come from and what is kept.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionsConfig {
    /// `motchallenge` (one file per camera), `openpose` (one folder per
    /// camera) or `jsonl` (one file for all cameras). Empty when not given
    /// (allowed only with `[simulation]`).
    #[serde(default)]
    pub format: String,
    /// Files or folders, one per camera in calibration order (`jsonl`: one).
    #[serde(default)]
    pub paths: Vec<PathBuf>,
    /// Detections scoring below this are dropped. Default 0.5: FairMOT's
    /// low-score boxes on CMC are mostly duplicates and background.
    #[serde(default = "default_min_score")]
    pub min_score: f64,
    /// Keypoint convention: `body25`, `coco17`, `none`, or a joint count
    /// (any other convention). Default: `none` (boxes only).
    #[serde(default)]
    pub keypoints: KeypointSpec,
    /// OpenPose: people with fewer found keypoints are dropped. Default 5.
    #[serde(default = "default_min_keypoints")]
    pub min_keypoints: usize,
    /// AlphaPose, MMPose, EasyMocap: added to every frame number read.
    /// Default 0 (numbers as in the files); MMPose's inferencer counts
    /// `frame_id` from 0, its demo from 1.
    #[serde(default)]
    pub frame_offset: i64,
    /// AlphaPose: `"digits"` (the last digits of `image_id`, `000300.jpg`
    /// -> 300) or `"order"` (0-based order of first appearance). Default
    /// `"digits"`.
    #[serde(default)]
    pub frame_rule: crate::io::FrameRule,
}

impl Default for DetectionsConfig {
    /// No source, and the documented defaults of the filters.
    fn default() -> Self {
        DetectionsConfig {
            format: String::new(),
            paths: Vec::new(),
            min_score: default_min_score(),
            keypoints: KeypointSpec::default(),
            min_keypoints: default_min_keypoints(),
            frame_offset: 0,
            frame_rule: crate::io::FrameRule::default(),
        }
    }
}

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
        if self.frames == 0 {
            return fail("frames", "must be at least 1");
        }
        if self.ring == Some(0) {
            return fail("ring", "must be at least 1");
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
        Ok(())
    }
}

/// The keypoint convention of the input.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(untagged)]
pub enum KeypointSpec {
    /// A named convention (`body25`, `coco17`) or `none`.
    Named(String),
    /// Any other convention, by joint count.
    Count(usize),
    /// Any other convention with its skeleton:
    /// `keypoints = { count = 18, limbs = [[0, 1], ...], template = [[x, y, z], ...] }`.
    Custom(CustomSkeleton),
    /// No keypoints.
    #[default]
    #[serde(skip)]
    None,
}

/// A keypoint convention given in the config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CustomSkeleton {
    /// Number of joints per detection.
    pub count: usize,
    /// Pairs of joint indices drawn as limbs (plots); optional.
    #[serde(default)]
    pub limbs: Vec<[usize; 2]>,
    /// Standing pose of a 1.75 m person, metres, relative to the floor point
    /// under the body centre, facing +x, z up: where a new track's joints
    /// start and what the body prior pulls them towards. Optional: without
    /// it, joints start on a vertical line through the body.
    pub template: Option<Vec<[f64; 3]>>,
}

impl KeypointSpec {
    /// The skeleton of this convention (`None` for box-only input).
    pub fn skeleton(&self) -> Option<crate::skeleton::Skeleton> {
        match self {
            KeypointSpec::Named(n) => crate::skeleton::Skeleton::by_name(n),
            KeypointSpec::Count(n) => Some(crate::skeleton::Skeleton::generic(*n)),
            KeypointSpec::Custom(c) => {
                let mut sk = crate::skeleton::Skeleton::generic(c.count);
                sk.name = "custom".into();
                sk.limbs = c.limbs.iter().map(|&[a, b]| (a, b)).collect();
                if let Some(t) = &c.template {
                    sk.template = t.clone();
                }
                Some(sk)
            }
            KeypointSpec::None => None,
        }
    }

    /// Joints per detection, when the convention says.
    pub fn count(&self) -> Option<usize> {
        match self {
            KeypointSpec::Named(n) => crate::skeleton::Skeleton::by_name(n).map(|s| s.count()),
            KeypointSpec::Count(n) => Some(*n),
            KeypointSpec::Custom(c) => Some(c.count),
            KeypointSpec::None => None,
        }
    }
}

/// Checks a custom skeleton: limbs within the joints, one template point per joint.
fn validate_custom(c: &CustomSkeleton) -> std::result::Result<(), String> {
    if c.count == 0 {
        return Err("count must be at least 1".into());
    }
    if let Some([a, b]) = c.limbs.iter().find(|l| l[0] >= c.count || l[1] >= c.count) {
        return Err(format!(
            "limb [{a}, {b}] names a joint beyond count = {}",
            c.count
        ));
    }
    match &c.template {
        Some(t) if t.len() != c.count => Err(format!(
            "template has {} points for {} joints",
            t.len(),
            c.count
        )),
        Some(t) if t.iter().flatten().any(|v| !v.is_finite()) => {
            Err("template has a non-finite coordinate".into())
        }
        _ => Ok(()),
    }
}

/// `[output]`: files written at the end of a batch run (atomically).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Tracks: CSV `frame,id,x,y,z,half_x,half_y,half_z`, or with `format =
    /// "mot"` the MOT world layout.
    pub tracks: Option<PathBuf>,
    /// Poses: CSV `frame,id,joint,x,y,z,observed`, or with `format =
    /// "easymocap"` a folder of `<frame:06d>.json` keypoints3d files.
    pub poses: Option<PathBuf>,
    /// `"csv"`, `"mot"` or `"easymocap"` (see [`crate::io::exports`]).
    /// Default `"csv"`.
    #[serde(default)]
    pub format: crate::io::OutputFormat,
}

/// `[area]`: a rectangle (`x`, `y`) or a polygon (`polygon`) on the floor.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Area {
    /// `[x_min, x_max]` in metres.
    pub x: Option<[f64; 2]>,
    /// `[y_min, y_max]` in metres.
    pub y: Option<[f64; 2]>,
    /// Polygon vertices `[[x, y], ...]` in order.
    pub polygon: Option<Vec<[f64; 2]>>,
}

impl Area {
    /// Whether a floor point lies inside the area.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        if let Some(poly) = &self.polygon {
            return point_in_polygon(poly, x, y);
        }
        let inside = |r: &Option<[f64; 2]>, v: f64| r.is_none_or(|[lo, hi]| v >= lo && v <= hi);
        inside(&self.x, x) && inside(&self.y, y)
    }
}

/// Even-odd rule.
fn point_in_polygon(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut inside = false;
    let mut j = poly.len().wrapping_sub(1);
    for i in 0..poly.len() {
        let ([xi, yi], [xj, yj]) = (poly[i], poly[j]);
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// `[[camera_off]]`: camera `camera` gives nothing from `from` to `to`
/// (inclusive frame numbers).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraOff {
    /// Camera name as in the calibration.
    pub camera: String,
    /// First frame off.
    pub from: i64,
    /// Last frame off.
    pub to: i64,
}

/// `[tracker]`: every parameter of the method. Units are SI (metres,
/// seconds); `fps` converts frames to seconds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerParams {
    /// Frame rate of the input (frames per second). Default 25.
    pub fps: f64,
    /// Acceleration std of the centre in x and y (m/s^2). Default 2.4
    /// (0.15 m/frame^2 at 4 fps: people turn and stop within a second).
    pub accel_xy: f64,
    /// Time constant (s) with which the velocity reverts to zero; 0: pure
    /// constant velocity. Default 1.0: a lost track stops within a second or
    /// two instead of walking off, so re-detection finds it.
    pub velocity_decay: f64,
    /// Acceleration std of the centre in z (m/s^2). Default 0.5.
    pub accel_z: f64,
    /// Random-walk std of the log half-axes (1/sqrt(s)). Default 0.3, so a
    /// fall (half-height 0.85 -> 0.4 m in a second) stays within reach.
    pub shape_noise: f64,
    /// Std (m) of the "feet on the floor" pseudo-measurement that ties the
    /// centre height to the half-height each frame; 0 switches it off.
    /// Default 0 (off): on CMC2 it cost identity switches (IDF1 96 -> 72-80
    /// at 0.05-0.2), since it lets height errors move the centre.
    pub floor_std: f64,
    /// Acceleration std of keypoints (m/s^2). Default 20: limbs swing fast.
    pub accel_keypoint: f64,
    /// Std of the box measurement `[left, top, ln w, ln h]`; left and top as
    /// fractions of the box height (a detector's pixel error grows with the
    /// person's size). Default [0.06, 0.03, 0.13, 0.06]: the spread of
    /// FairMOT boxes around the projected CMC ground truth; edges along the
    /// body (top, height) are much steadier than across it (left, width).
    pub box_std: [f64; 4],
    /// Std of a 2D keypoint in pixels. Default 8.
    pub keypoint_std: f64,
    /// Keypoints scoring below this are not used. Default 0.3.
    pub keypoint_min_score: f64,
    /// Gate on a keypoint's squared Mahalanobis innovation (chi-square,
    /// 2 dof). Default 13.8 (p = 0.001): outlier joints (a limb given to the
    /// wrong person) are skipped.
    pub keypoint_gate: f64,
    /// Position std (m) of a new keypoint placed from the template. Default 0.3.
    pub keypoint_template_std: f64,
    /// Position std (m) of a new keypoint triangulated at birth. Default 0.05.
    pub keypoint_triangulated_std: f64,
    /// Velocity std (m/s) of a new keypoint. Default 0.5.
    pub keypoint_vel_std: f64,
    /// Body prior: spread (m) of a keypoint around the body centre plus its
    /// template height, in x/y and in z. Default [0.4, 0.5]: about a body's
    /// reach; see `keypoints.rs`.
    pub keypoint_body_std: [f64; 2],
    /// Ground-plane gate tau_G (m): track centre vs. back-projected box
    /// bottom centre. Default 1.0.
    pub tau_g: f64,
    /// The ground gate widens by this many stds of each detection's floor
    /// point (see `associate::Candidate::floor_std`): `tau_g + k std`.
    /// Default 1.5. Without it, far people seen at grazing angles in a large
    /// scene fail the gate, stay unassigned and start ghost tracks (20
    /// simulated people, 8 cameras, 20 x 20 m: MOTA -33 at 0, 61 at 1.5, 76
    /// at 3); above 1.5 CMC2 loses 1.3 MOTA points to false positives.
    pub tau_g_sigmas: f64,
    /// Cost gate tau_C on -ln N(b; z_hat, S), at the nominal detection
    /// probability. Default 16: correct pairs on CMC cost 8-13 (the
    /// normalising term of a 400-pixel box alone is about 8), a newborn
    /// track's wide covariance costs more.
    pub tau_c: f64,
    /// Gate on the squared Mahalanobis distance of a box (4 dof). Default
    /// 25 (chi-square 4 dof: p = 4e-5): unlike `tau_c` it does not depend on
    /// the box's size.
    pub gate_mahalanobis: f64,
    /// Detection probability of a visible person. Default 0.95.
    pub p_detect: f64,
    /// Detection probability of a person fully hidden by a nearer one.
    /// Default 0.4: detectors often still find half-hidden people, and a
    /// lower floor starves hidden tracks until they die (CMC2: IDF1 74 at
    /// 0.2, 86 at 0.4).
    pub p_detect_min: f64,
    /// Lower the detection probability of tracks whose predicted box is
    /// covered by a nearer track's. Default true.
    pub occlusion: bool,
    /// Shape-change mode: extra std of the log half-axes when a track's
    /// boxes no longer fit its shape (falls, jumps, crouches); 0 switches it
    /// off. Default 0.5 (CMC5, people falling: 13-14 identities for 7
    /// people over 0.45-0.55 and rates 0.8-1.2; 0.3 gives 14-15, 0 gives 23).
    pub shape_jump_std: f64,
    /// Rate of such changes per person (1/s); the per-frame prior is
    /// `1 - exp(-rate / fps)`. Default 1.0 (0.22 per frame at CMC's 4 fps).
    pub shape_jump_rate: f64,
    /// Associate camera after camera, each against the state updated by the
    /// cameras before it (true), or every camera against the prediction, as
    /// the method's independent per-camera assignments do (false). Default false:
    /// on CMC2 a wrong pick in one camera no longer drags the others along.
    pub sequential_cameras: bool,
    /// Mean-shift bandwidth of birth (m). Default 0.4.
    pub birth_bandwidth: f64,
    /// Distinct cameras that must see a new person before a track is born.
    /// Default 2: one camera alone cannot place a person in depth reliably,
    /// and single-view false positives are common.
    pub birth_min_cameras: usize,
    /// And at least this fraction of the cameras that are on and see the
    /// spot. Default 0.35: with 4 or 5 cameras it changes nothing; with 16 around
    /// a large area, two of twelve cameras agreeing is more often two
    /// leftovers of people already tracked than a new person (50 simulated
    /// people, 16 cameras: MOTA -31 at 0, 75 at 0.25, 88 at 0.35).
    pub birth_min_fraction: f64,
    /// Detections need at least this score to start a track. Default 0.5.
    pub birth_min_score: f64,
    /// No birth within this ground distance of an existing track (m). Default 0.5.
    pub birth_exclusion: f64,
    /// A birth within this ground distance (m) of a tentative (lost) track,
    /// plus `reid_speed` times the time it has been lost, re-identifies that
    /// track instead of starting a new one. Default 1.5 (CMC5: 13 identities
    /// for 7 people; 1.0 gives 16).
    pub reid_radius: f64,
    /// Growth of the re-identification radius (m/s): how far a lost person
    /// may have walked. Default 0.5, a slow walk.
    pub reid_speed: f64,
    /// Standard person: ellipsoid half-axes at birth (m). Default [0.3, 0.3, 0.85].
    pub birth_half: [f64; 3],
    /// Birth position std in x, y and z (m). Default [0.3, 0.3, 0.1].
    pub birth_pos_std: [f64; 3],
    /// Birth velocity std (m/s). Default 1.0.
    pub birth_vel_std: f64,
    /// Birth std of the log half-axes. Default 0.2.
    pub birth_shape_std: f64,
    /// Tentative tracks missed for longer than this (seconds) are deleted.
    /// Default 6: long enough for a person lying unseen on the floor, or
    /// hidden in a crowd, to keep their identity; lost tracks stop moving
    /// (see `velocity_decay`), so a late re-detection still finds them.
    pub max_missed_seconds: f64,
    /// Duplicate removal: 3D IoU above this removes the younger track. Default 0.7.
    pub duplicate_iou: f64,
    /// Duplicate removal with keypoints: two tracks whose jointly observed
    /// keypoints (at least 5) lie within this mean distance (m) are one
    /// person, whatever their boxes say. Default 0.25 (Shelf: 4.1 tracks
    /// output per frame without it, 3.6 with it, PCP unchanged).
    pub duplicate_keypoint_distance: f64,
    /// Unscented transform alpha. Default 1.
    pub ut_alpha: f64,
    /// Unscented transform beta. Default 2.
    pub ut_beta: f64,
    /// Unscented transform kappa. Default 2.
    pub ut_kappa: f64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            fps: 25.0,
            accel_xy: 2.4,
            velocity_decay: 1.0,
            accel_z: 0.5,
            shape_noise: 0.3,
            floor_std: 0.0,
            accel_keypoint: 20.0,
            box_std: [0.06, 0.03, 0.13, 0.06],
            keypoint_std: 8.0,
            keypoint_min_score: 0.3,
            keypoint_gate: 13.8,
            keypoint_template_std: 0.3,
            keypoint_triangulated_std: 0.05,
            keypoint_vel_std: 0.5,
            keypoint_body_std: [0.4, 0.5],
            tau_g: 1.0,
            tau_g_sigmas: 1.5,
            tau_c: 16.0,
            gate_mahalanobis: 25.0,
            p_detect: 0.95,
            p_detect_min: 0.4,
            occlusion: true,
            shape_jump_std: 0.5,
            shape_jump_rate: 1.0,
            sequential_cameras: false,
            birth_bandwidth: 0.4,
            birth_min_cameras: 2,
            birth_min_fraction: 0.35,
            birth_min_score: 0.5,
            birth_exclusion: 0.5,
            reid_radius: 1.5,
            reid_speed: 0.5,
            birth_half: [0.3, 0.3, 0.85],
            birth_pos_std: [0.3, 0.3, 0.1],
            birth_vel_std: 1.0,
            birth_shape_std: 0.2,
            max_missed_seconds: 6.0,
            duplicate_iou: 0.7,
            duplicate_keypoint_distance: 0.25,
            ut_alpha: 1.0,
            ut_beta: 2.0,
            ut_kappa: 2.0,
        }
    }
}

fn default_min_score() -> f64 {
    0.5
}
fn default_min_keypoints() -> usize {
    5
}

impl Config {
    /// Reads, parses and validates a config file; relative paths are
    /// resolved against its folder.
    pub fn load(path: &Path) -> Result<Config> {
        // Bad UTF-8 is the user's input (exit 2), not an I/O failure (exit 1).
        let text = crate::io::read_text(path)?;
        Config::from_toml(&text, path)
    }

    /// Parses and validates config text that came from `path`.
    pub fn from_toml(text: &str, path: &Path) -> Result<Config> {
        Config::from_toml_with(text, path, &[])
    }

    /// Like [`Config::load`], with `key=value` overrides (dotted keys, TOML
    /// values, e.g. `tracker.tau_c=10`) applied before validation.
    pub fn load_with(path: &Path, overrides: &[String]) -> Result<Config> {
        // Bad UTF-8 is the user's input (exit 2), not an I/O failure (exit 1).
        let text = crate::io::read_text(path)?;
        Config::from_toml_with(&text, path, overrides)
    }

    /// Parses config text from `path`, applies `key=value` overrides, validates.
    pub fn from_toml_with(text: &str, path: &Path, overrides: &[String]) -> Result<Config> {
        let mut cfg: Config = if overrides.is_empty() {
            toml::from_str(text).map_err(|e| toml_error(path, text, e))?
        } else {
            let mut table: toml::Table =
                toml::from_str(text).map_err(|e| toml_error(path, text, e))?;
            for o in overrides {
                apply_override(&mut table, o)?;
            }
            table
                .try_into()
                .map_err(|e: toml::de::Error| Error::input(path, None, e.message().to_string()))?
        };
        cfg.source = path.to_path_buf();
        cfg.base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        cfg.resolve_paths();
        cfg.validate()?;
        Ok(cfg)
    }

    fn resolve_paths(&mut self) {
        let base = self.base.clone();
        let resolve = |p: &mut PathBuf| {
            // An empty path means "not given" and must stay empty; `-` is
            // standard input, not a file beside the config.
            if p.is_relative() && !p.as_os_str().is_empty() && p.as_os_str() != "-" {
                *p = base.join(&*p);
            }
        };
        resolve(&mut self.cameras.file);
        self.detections.paths.iter_mut().for_each(resolve);
        if let Some(p) = self.output.tracks.as_mut() {
            resolve(p);
        }
        if let Some(p) = self.output.poses.as_mut() {
            resolve(p);
        }
    }

    /// Checks every value once, naming the key that is wrong.
    pub fn validate(&self) -> Result<()> {
        let err = |key: &str, msg: &str| Err(Error::config(&self.source, key, msg));
        if let Some(sim) = &self.simulation {
            self.validate_simulated(sim)?;
        } else {
            if self.cameras.file.as_os_str().is_empty() {
                return err(
                    "cameras.file",
                    "missing: name the calibration file (only a config with [simulation] may leave it out)",
                );
            }
            if self.detections.format.is_empty() {
                return err(
                    "detections.format",
                    "missing: give \"motchallenge\", \"openpose\", \"jsonl\", \"alphapose\", \"mmpose\" or \"easymocap\" (only a config with [simulation] may leave it out)",
                );
            }
            if let Err(m) = self.detections.format.parse::<crate::io::DetectionFormat>() {
                return err("detections.format", &m);
            }
            if self.detections.paths.is_empty() {
                return err("detections.paths", "lists no file");
            }
        }
        if let Err((k, m)) = self.cameras.options() {
            return err(&k, &m);
        }
        if !(0.0..=1.0).contains(&self.detections.min_score) {
            return err("detections.min_score", "must be in [0, 1]");
        }
        if let KeypointSpec::Named(n) = &self.detections.keypoints {
            if !["body25", "coco17", "none"].contains(&n.as_str()) {
                return err(
                    "detections.keypoints",
                    "must be \"body25\", \"coco17\", \"none\", a joint count, or { count, limbs, template }",
                );
            }
        }
        if let KeypointSpec::Custom(c) = &self.detections.keypoints {
            validate_custom(c).or_else(|m| err("detections.keypoints", &m))?;
        }
        if let Some(area) = &self.area {
            validate_area(area).or_else(|m| err("area", &m))?;
        }
        for (i, off) in self.camera_off.iter().enumerate() {
            if off.to < off.from {
                return err(&format!("camera_off[{i}].to"), "is before `from`");
            }
        }
        self.tracker
            .validate()
            .or_else(|(k, m)| err(&format!("tracker.{k}"), &m))
    }
}

impl Config {
    /// With `[simulation]`, the simulator is the only detection source: a
    /// file source as well would be silently ignored, so it is an error.
    fn validate_simulated(&self, sim: &SimulationConfig) -> Result<()> {
        let err = |key: &str, msg: &str| Err(Error::config(&self.source, key, msg));
        let replaced = "conflicts with [simulation], which generates the detections: remove it";
        if !self.detections.format.is_empty() {
            return err("detections.format", replaced);
        }
        if !self.detections.paths.is_empty() {
            return err("detections.paths", replaced);
        }
        if self.detections.keypoints != KeypointSpec::None {
            return err(
                "detections.keypoints",
                "conflicts with [simulation]: set simulation.keypoints instead",
            );
        }
        let has_file = !self.cameras.file.as_os_str().is_empty();
        if has_file && sim.ring.is_some() {
            return err(
                "simulation.ring",
                "conflicts with [cameras] file: give one or the other",
            );
        }
        if !has_file && sim.area.len() != 2 {
            return err(
                "simulation.area",
                "ring cameras surround [0, width] x [0, depth]: give area = [width, depth]",
            );
        }
        sim.validate()
            .or_else(|(k, m)| err(&format!("simulation.{k}"), &m))
    }
}

fn validate_area(area: &Area) -> std::result::Result<(), String> {
    let ordered =
        |r: &Option<[f64; 2]>| r.is_none_or(|[a, b]| a.is_finite() && b.is_finite() && a < b);
    if !ordered(&area.x) || !ordered(&area.y) {
        return Err("x and y must be [min, max] with min < max".into());
    }
    match &area.polygon {
        Some(_) if area.x.is_some() || area.y.is_some() => {
            Err("give either x/y or polygon, not both".into())
        }
        Some(p) if p.len() < 3 => Err("polygon needs at least 3 vertices".into()),
        Some(p) if p.iter().flatten().any(|v| !v.is_finite()) => {
            Err("polygon has a non-finite vertex".into())
        }
        _ => Ok(()),
    }
}

impl TrackerParams {
    /// Range checks; on failure, the key (without `tracker.`) and the reason.
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        let positive = [
            ("fps", self.fps),
            ("keypoint_std", self.keypoint_std),
            ("tau_g", self.tau_g),
            ("birth_bandwidth", self.birth_bandwidth),
            ("gate_mahalanobis", self.gate_mahalanobis),
            ("keypoint_gate", self.keypoint_gate),
            ("keypoint_template_std", self.keypoint_template_std),
            ("keypoint_triangulated_std", self.keypoint_triangulated_std),
            ("keypoint_vel_std", self.keypoint_vel_std),
            ("birth_vel_std", self.birth_vel_std),
            ("birth_shape_std", self.birth_shape_std),
            ("ut_alpha", self.ut_alpha),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((k.into(), format!("must be a positive number, got {v}")));
            }
        }
        let non_negative = [
            ("accel_xy", self.accel_xy),
            ("accel_z", self.accel_z),
            ("shape_noise", self.shape_noise),
            ("accel_keypoint", self.accel_keypoint),
            ("floor_std", self.floor_std),
            ("velocity_decay", self.velocity_decay),
            ("shape_jump_std", self.shape_jump_std),
            ("shape_jump_rate", self.shape_jump_rate),
            ("birth_exclusion", self.birth_exclusion),
            ("reid_radius", self.reid_radius),
            ("reid_speed", self.reid_speed),
            (
                "duplicate_keypoint_distance",
                self.duplicate_keypoint_distance,
            ),
            ("tau_g_sigmas", self.tau_g_sigmas),
            ("max_missed_seconds", self.max_missed_seconds),
            ("ut_beta", self.ut_beta),
            ("ut_kappa", self.ut_kappa),
        ];
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k.into(), format!("must be >= 0, got {v}")));
            }
        }
        if !self.tau_c.is_finite() {
            return Err(("tau_c".into(), "must be finite".into()));
        }
        let unit = [
            ("keypoint_min_score", self.keypoint_min_score),
            ("birth_min_score", self.birth_min_score),
            ("birth_min_fraction", self.birth_min_fraction),
            ("duplicate_iou", self.duplicate_iou),
        ];
        for (k, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return Err((k.into(), format!("must be in [0, 1], got {v}")));
            }
        }
        for (k, v) in [
            ("p_detect", self.p_detect),
            ("p_detect_min", self.p_detect_min),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err((
                    k.into(),
                    format!("must be strictly between 0 and 1, got {v}"),
                ));
            }
        }
        if self.p_detect_min > self.p_detect {
            return Err((
                "p_detect_min".into(),
                format!("must not exceed p_detect ({})", self.p_detect),
            ));
        }
        if self.birth_min_cameras == 0 {
            return Err(("birth_min_cameras".into(), "must be at least 1".into()));
        }
        let arrays: [(&str, &[f64]); 4] = [
            ("birth_half", &self.birth_half),
            ("birth_pos_std", &self.birth_pos_std),
            ("box_std", &self.box_std),
            ("keypoint_body_std", &self.keypoint_body_std),
        ];
        for (k, a) in arrays {
            if a.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err((k.into(), "every entry must be a positive number".into()));
            }
        }
        Ok(())
    }
}

/// Sets one dotted `key=value` in a TOML table; the value is parsed as TOML
/// (so `3`, `true`, `[1, 2]`, `"text"`), or taken as a string if it is not.
fn apply_override(table: &mut toml::Table, spec: &str) -> Result<()> {
    let bad = |m: &str| Error::config("<command line>", spec, m);
    let (key, value) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected key=value"))?;
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let parts: Vec<&str> = key.trim().split('.').collect();
    let (last, parents) = parts.split_last().ok_or_else(|| bad("empty key"))?;
    let mut t = table;
    for p in parents {
        t = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| bad(&format!("`{p}` is not a table")))?;
    }
    t.insert(last.to_string(), value);
    Ok(())
}

/// Turns a TOML parse error into one naming file, line and the key.
fn toml_error(path: &Path, text: &str, e: toml::de::Error) -> Error {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    Error::input(path, line, e.message().to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
[cameras]
file = "cams.json"
[detections]
format = "motchallenge"
paths = ["a.txt", "/abs/b.txt"]
"#;

    #[test]
    fn minimal_config_gets_defaults_and_resolved_paths() {
        let cfg = Config::from_toml(MINIMAL, Path::new("/x/configs/c.toml")).unwrap();
        assert_eq!(cfg.cameras.file, PathBuf::from("/x/configs/cams.json"));
        assert_eq!(cfg.detections.paths[1], PathBuf::from("/abs/b.txt"));
        assert_eq!(cfg.tracker, TrackerParams::default());
        assert_eq!(cfg.detections.min_score, 0.5);
    }

    #[test]
    fn unknown_key_is_an_error_with_its_line() {
        let text = format!("{MINIMAL}[tracker]\ntau_cc = 3\n");
        let e = Config::from_toml(&text, Path::new("c.toml")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("tau_cc"), "{msg}");
        assert!(msg.starts_with("c.toml:8:"), "{msg}");
        assert_eq!(e.exit_code(), 2);
    }

    #[test]
    fn out_of_range_value_names_the_key() {
        let text = format!("{MINIMAL}[tracker]\ntau_g = -1\n");
        let msg = Config::from_toml(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("tracker.tau_g"), "{msg}");
    }

    #[test]
    fn custom_keypoint_convention_with_limbs_and_template() {
        let text = format!(
            "{MINIMAL}keypoints = {{ count = 3, limbs = [[0, 1], [1, 2]], template = [[0, 0, 1.6], [0, 0, 1.0], [0, 0, 0.1]] }}\n"
        );
        let cfg = Config::from_toml(&text, Path::new("c.toml")).unwrap();
        let sk = cfg.detections.keypoints.skeleton().unwrap();
        assert_eq!(sk.count(), 3);
        assert_eq!(sk.limbs, vec![(0, 1), (1, 2)]);
        assert_eq!(sk.template[0], [0.0, 0.0, 1.6]);
        let bad = format!("{MINIMAL}keypoints = {{ count = 2, limbs = [[0, 2]] }}\n");
        let msg = Config::from_toml(&bad, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("detections.keypoints") && msg.contains("[0, 2]"),
            "{msg}"
        );
    }

    #[test]
    fn area_rectangle_and_polygon() {
        let rect = Area {
            x: Some([2.0, 6.0]),
            y: None,
            polygon: None,
        };
        assert!(rect.contains(3.0, 100.0));
        assert!(!rect.contains(1.5, 1.0));
        let tri = Area {
            x: None,
            y: None,
            polygon: Some(vec![[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]]),
        };
        assert!(tri.contains(1.0, 1.0));
        assert!(!tri.contains(3.0, 3.0));
    }
}
