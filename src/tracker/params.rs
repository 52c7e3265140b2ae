//! `[tracker]`: every parameter of the method, with its documented
//! default and range check, and the per-stage parameter sets built from it.

use crate::tracker::associate::AssocParams;
use crate::tracker::birth::BirthPrior;
use crate::tracker::health::HealthParams;
use crate::tracker::keypoints::KeypointInit;
use crate::tracker::motion::MotionNoise;
use crate::tracker::ukf::UtParams;
use crate::tracker::update::KeypointParams;
use serde::Deserialize;

/// `[tracker]`: every parameter of the method. Units are SI (metres,
/// seconds); `fps` converts frames to seconds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerParams {
    /// Frame rate of the input (frames per second). Default 25.
    pub fps: f64,
    /// Acceleration std of the centre in x and y (m/s^2). Default by mode
    /// (`accel_xy()`): 1.2 in `multi`, whose hypotheses carry the
    /// manoeuvres a smoother motion would miss, 2.4 in `single` (0.15
    /// m/frame^2 at 4 fps: one assignment must follow people who turn and
    /// stop within a second).
    pub accel_xy: Option<f64>,
    /// Time constant (s) with which the velocity reverts to zero; 0: pure
    /// constant velocity. Default by mode (`velocity_decay()`): 3 in
    /// `multi`, 1 in `single`: a lost track stops within seconds instead of
    /// walking off, so re-detection finds it; the hypotheses of `multi`
    /// keep a coasting person's heading through a crossing longer.
    pub velocity_decay: Option<f64>,
    /// Acceleration std of the centre in z (m/s^2). Default 0.5.
    pub accel_z: f64,
    /// Random-walk std of the log half-axes (1/sqrt(s)). Default by mode
    /// (`shape_noise()`): 0.05 in `multi`, 0.2 in `single`. A person's size
    /// drifts slowly, and falls and jumps go through the shape-change mode
    /// (`shape_jump_std`). A looser shape lets a box in one camera trade
    /// depth for size; in `single` chosen by leave-one-out over CMC1/CMC2
    /// with FairMOT and Faster R-CNN boxes (0.2 in every fold; 0.3 lost
    /// CMC2-FairMOT identities when 6 % of its boxes were dropped: IDF1 55
    /// vs 80), see docs/frcnn_diagnosis.md; in `multi`, where the joint
    /// likelihood weighs cameras that disagree, a stiffer shape keeps depth
    /// from trading for size (docs/mht.md).
    pub shape_noise: Option<f64>,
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
    /// Std (pixels) of each box edge on top of `box_std`, whatever the box's
    /// size: a detector's error does not shrink below a few pixels for
    /// small, far people. Default 0 (off): on CMC 1-4 px changed nothing
    /// with FairMOT boxes and cost CMC2 Faster R-CNN IDF1 (47 -> 34-38).
    /// `track simulate` writes its own pixel noise here: on 100 simulated
    /// people x 16 cameras (boxes of 10 x 29 px at the median) the
    /// relative noise alone took far boxes as precise, collapsed shapes and
    /// started ghosts (124 estimates per frame; 92 with it), see
    /// docs/benchmarks.md.
    pub box_std_px: f64,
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
    /// Estimate each camera's clock offset online from its matched boxes
    /// and the tracks' velocities, relative to the first camera, and apply
    /// it once confident (`src/tracker/clock.rs`, `docs/clocks.md`).
    /// Turns on the time-ordered step even for input without times.
    /// Default false.
    pub estimate_offsets: bool,
    /// An offset estimate is applied once its std is below this (s).
    /// Default 0.01 (1.5 cm at walking speed).
    pub offset_confident_std: f64,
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
    /// With appearance embeddings: a track lost for up to this long
    /// (seconds, counted from when it was last seen; deleted tracks
    /// included) keeps its identity when a birth's boxes look like it and
    /// it could have walked there (`reid_max_speed`). Default 30: a person
    /// stepping out of the room and back; longer asks more of embeddings
    /// that change with light and pose.
    pub reid_seconds: f64,
    /// Fastest plausible walk (m/s) between where a lost track was last
    /// seen and a birth that re-identifies it by appearance. Default 2.0, a
    /// brisk walk (1.4 m/s is typical).
    pub reid_max_speed: f64,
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
    /// View duplicates (tracks with keypoints): a track each of whose recent
    /// views shows another track's body, the two tracks' recently measured
    /// joints projecting within this share of the person's image height on
    /// average (at least as many shared joints per view as a pose needs
    /// triangulated, `pose_min_joint_share`), is that
    /// body seen at a wrong depth; the track with fewer triangulated joints
    /// goes. Default 0.1 (a tenth of a person's height: a hand's length),
    /// far more than the few pixels of keypoint noise and far less than the
    /// offset between two people side by side. 0 switches it off.
    pub duplicate_view_fraction: f64,
    /// A joint is supported by the cameras that measured it in the last
    /// this many seconds (at least the current frame). Default 0.1: joints
    /// accelerate with std `accel_keypoint` = 20 m/s^2, so a position fixed
    /// by a triangulation is about 1/2 a t^2 = 0.1 m stale after 0.1 s, the
    /// size of a joint; older measurements no longer fix it.
    pub joint_support_seconds: f64,
    /// Cameras a joint needs in that window to count as triangulated (fixed
    /// in 3D, and `observed` = 1 in the poses). Default 2: one view fixes a
    /// ray, not a point.
    pub joint_min_cameras: usize,
    /// A track with keypoints is output only when at least this share of
    /// its skeleton's joints (rounded up) is triangulated. Default 1/3
    /// (9 of BODY_25's 25 joints, 6 of COCO's 17): an upper body seen by two
    /// cameras passes (13 of BODY_25's joints), a stray limb or a face
    /// (3-6 joints) does not, nor does a track that only one camera keeps
    /// alive, which has no triangulated joints at all.
    pub pose_min_joint_share: f64,
    /// Unscented transform alpha. Default 1.
    pub ut_alpha: f64,
    /// Unscented transform beta. Default 2.
    pub ut_beta: f64,
    /// Unscented transform kappa. Default 2.
    pub ut_kappa: f64,
    /// Camera health: samples (matches; visible tracks for the matched
    /// fraction) of the exponential window of every health statistic.
    /// Default 100: about 4 s of CMC (4 fps, 4-10 people) and under a second
    /// of a 25 fps scene with 6 people, so a bumped camera shows within a
    /// second or two.
    pub health_window: f64,
    /// A camera differs from the other cameras when its statistic is this
    /// many standard errors beyond their median (it leaves the state below
    /// half of it). Default 5: one chance in 3.5 million per test of a
    /// normal deviate, and the statistics are far from normal on real data.
    pub health_sigmas: f64,
    /// Ignore the boxes of a camera that is not `ok` (it goes on being
    /// scored, and comes back when it recovers). Default true.
    pub health_protect: bool,
    /// The association: `"multi"` keeps weighted hypotheses of joint
    /// assignments across all cameras (`src/tracker/mht/`); `"single"` keeps
    /// one best assignment, solved camera by camera (the fastest, for
    /// extreme scale). Default `"single"`: `multi` still loses one pair of
    /// identities on plain CMC2 FairMOT (docs/mht.md).
    pub mode: Mode,
    /// Multi-hypothesis: most hypotheses kept per cluster of interacting
    /// tracks. Default 64.
    pub hypotheses: usize,
    /// Multi-hypothesis: Gibbs sweeps per cluster and frame, shared among
    /// its hypotheses by the square root of their weights (each hypothesis
    /// also yields its camera-by-camera best assignment). Default 64.
    pub gibbs_sweeps: usize,
    /// Multi-hypothesis: hypotheses less likely than the best by more than
    /// this factor are dropped. Default 1e-4.
    pub hypothesis_ratio: f64,
    /// Multi-hypothesis: seed of the Gibbs sampler (the same inputs and seed
    /// give the same outputs, whatever the number of threads). Default 0.
    pub seed: u64,
    /// Multi-hypothesis: frames of hindsight. The estimates of frame `k`
    /// come from the best hypothesis at frame `k + lag`, written `lag`
    /// frames late. Default by use (`lag()`): [`BATCH_LAG`] in `track run`,
    /// which has the whole sequence, 0 (online) in `track stream` and for a
    /// library's stepped tracker.
    pub lag: Option<usize>,
    /// Multi-hypothesis: rate (1/s) at which a person inside `[area]` (or
    /// anywhere without one) leaves the scene; the survival probability per
    /// frame is `exp(-rate / fps)`. Default 1e-6: inside the area people
    /// disappear only by going unseen.
    pub death_rate: f64,
    /// Multi-hypothesis: the same rate outside `[area]`. Default 2.8.
    pub death_rate_outside: f64,
    /// Multi-hypothesis: prior probability that a group of unexplained
    /// detections seen by enough cameras is a new person. Default 0.5: the
    /// next frames' boxes decide.
    pub birth_probability: f64,
    /// Multi-hypothesis: a detection may start a track when the hypotheses
    /// leave it unassigned with at least this probability. Default 0.9.
    pub birth_unassigned: f64,
    /// Multi-hypothesis: tracks whose floor positions are within this
    /// distance (m) stay in one cluster. Default 1.0.
    pub cluster_distance: f64,
    /// Multi-hypothesis: hypotheses whose tracks took the same detections
    /// in the last this many frames are one hypothesis (weights summed,
    /// the likelier one's states kept). Default 2.
    pub history_frames: usize,
}

/// The `lag` of a batch run (`track run`) when the config sets none: 4
/// frames gained 1.3 MOTA points on CMC2 Faster R-CNN and 0.3 with FairMOT
/// boxes dropped, and cost nothing elsewhere; 8 gained no more
/// (docs/mht.md).
pub const BATCH_LAG: usize = 4;

/// How the tracker associates detections with tracks (`[tracker] mode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Weighted hypotheses of joint assignments across cameras.
    Multi,
    /// One best assignment per camera and frame.
    Single,
}

impl Mode {
    /// The config's name of the mode.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Multi => "multi",
            Mode::Single => "single",
        }
    }
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            fps: 25.0,
            accel_xy: None,
            velocity_decay: None,
            accel_z: 0.5,
            shape_noise: None,
            floor_std: 0.0,
            accel_keypoint: 20.0,
            box_std: [0.06, 0.03, 0.13, 0.06],
            box_std_px: 0.0,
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
            estimate_offsets: false,
            offset_confident_std: 0.01,
            birth_bandwidth: 0.4,
            birth_min_cameras: 2,
            birth_min_fraction: 0.35,
            birth_min_score: 0.5,
            birth_exclusion: 0.5,
            reid_radius: 1.5,
            reid_speed: 0.5,
            reid_seconds: 30.0,
            reid_max_speed: 2.0,
            birth_half: [0.3, 0.3, 0.85],
            birth_pos_std: [0.3, 0.3, 0.1],
            birth_vel_std: 1.0,
            birth_shape_std: 0.2,
            max_missed_seconds: 6.0,
            duplicate_iou: 0.7,
            duplicate_keypoint_distance: 0.25,
            duplicate_view_fraction: 0.1,
            joint_support_seconds: 0.1,
            joint_min_cameras: 2,
            pose_min_joint_share: 1.0 / 3.0,
            ut_alpha: 1.0,
            ut_beta: 2.0,
            ut_kappa: 2.0,
            health_window: 100.0,
            health_sigmas: 5.0,
            health_protect: true,
            mode: Mode::Single,
            hypotheses: 64,
            gibbs_sweeps: 64,
            hypothesis_ratio: 1e-4,
            seed: 0,
            lag: None,
            death_rate: 1e-6,
            death_rate_outside: 2.8,
            birth_probability: 0.5,
            birth_unassigned: 0.9,
            cluster_distance: 1.0,
            history_frames: 2,
        }
    }
}

/// Largest keypoint noise (std, m or px; acceleration, m/s^2) accepted.
pub const MAX_KEYPOINT_NOISE: f64 = 1e6;

/// Smallest entry of `box_std` accepted (a fraction of the box height).
pub const MIN_BOX_STD: f64 = 1e-3;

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
            ("health_sigmas", self.health_sigmas),
            ("offset_confident_std", self.offset_confident_std),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((k.into(), format!("must be a positive number, got {v}")));
            }
        }
        let non_negative = [
            ("accel_xy", self.accel_xy()),
            ("accel_z", self.accel_z),
            ("shape_noise", self.shape_noise()),
            ("accel_keypoint", self.accel_keypoint),
            ("floor_std", self.floor_std),
            ("box_std_px", self.box_std_px),
            ("velocity_decay", self.velocity_decay()),
            ("shape_jump_std", self.shape_jump_std),
            ("shape_jump_rate", self.shape_jump_rate),
            ("birth_exclusion", self.birth_exclusion),
            ("reid_radius", self.reid_radius),
            ("reid_speed", self.reid_speed),
            ("reid_seconds", self.reid_seconds),
            ("reid_max_speed", self.reid_max_speed),
            (
                "duplicate_keypoint_distance",
                self.duplicate_keypoint_distance,
            ),
            ("tau_g_sigmas", self.tau_g_sigmas),
            ("max_missed_seconds", self.max_missed_seconds),
            ("joint_support_seconds", self.joint_support_seconds),
            ("duplicate_view_fraction", self.duplicate_view_fraction),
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
            ("pose_min_joint_share", self.pose_min_joint_share),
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
        if !(self.health_window.is_finite() && self.health_window >= 1.0) {
            return Err((
                "health_window".into(),
                format!("must be at least 1 sample, got {}", self.health_window),
            ));
        }
        if self.hypotheses == 0 {
            return Err(("hypotheses".into(), "must be at least 1".into()));
        }
        if !(self.hypothesis_ratio > 0.0 && self.hypothesis_ratio <= 1.0) {
            return Err((
                "hypothesis_ratio".into(),
                format!("must be in (0, 1], got {}", self.hypothesis_ratio),
            ));
        }
        for (k, v) in [
            ("death_rate", self.death_rate),
            ("death_rate_outside", self.death_rate_outside),
            ("cluster_distance", self.cluster_distance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k.into(), format!("must be >= 0, got {v}")));
            }
        }
        for (k, v) in [
            ("birth_probability", self.birth_probability),
            ("birth_unassigned", self.birth_unassigned),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err((
                    k.into(),
                    format!("must be strictly between 0 and 1, got {v}"),
                ));
            }
        }
        if self.joint_min_cameras == 0 {
            return Err(("joint_min_cameras".into(), "must be at least 1".into()));
        }
        if self.birth_min_cameras == 0 {
            return Err(("birth_min_cameras".into(), "must be at least 1".into()));
        }
        // The keypoint noises enter squared and multiplied in the filter:
        // 1e300 overflowed to NaN keypoints, so they stop at 1e6 (metres or
        // pixels: far beyond any use).
        let keypoint_noises: [(&str, &[f64]); 6] = [
            ("keypoint_std", &[self.keypoint_std]),
            ("keypoint_template_std", &[self.keypoint_template_std]),
            (
                "keypoint_triangulated_std",
                &[self.keypoint_triangulated_std],
            ),
            ("keypoint_vel_std", &[self.keypoint_vel_std]),
            ("accel_keypoint", &[self.accel_keypoint]),
            ("keypoint_body_std", &self.keypoint_body_std),
        ];
        for (k, a) in keypoint_noises {
            if a.iter().any(|v| *v > MAX_KEYPOINT_NOISE) {
                return Err((k.into(), format!("must be at most {MAX_KEYPOINT_NOISE:e}")));
            }
        }
        // A box std below a thousandth of the box's height made the box
        // update singular (NaN tracks on CMC1 at 1e-10); no detector is
        // that precise.
        if self.box_std.iter().any(|v| *v < MIN_BOX_STD) {
            return Err((
                "box_std".into(),
                format!("every entry must be at least {MIN_BOX_STD}"),
            ));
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

/// The stage parameters, each built from the one parameter tree.
impl TrackerParams {
    /// A camera's clock offset estimator: prior std 0.2 s (clocks that
    /// disagree by more are a configuration error, not jitter), a random
    /// walk of 0.2 ms per sqrt(s) (a quartz clock drifts by 0.01-0.1 ms/s;
    /// the walk also lets the estimate follow its own correction), and
    /// matches slower than 0.3 m/s unused (their residual is box noise and
    /// sway, not lag).
    pub fn offset_estimator(&self) -> crate::tracker::clock::OffsetEstimator {
        crate::tracker::clock::OffsetEstimator::new(0.2, 0.0002, 0.3)
    }

    /// `lag` as set, else 0 (online).
    pub fn lag(&self) -> usize {
        self.lag.unwrap_or(0)
    }

    /// `accel_xy` as set, else the mode's default.
    pub fn accel_xy(&self) -> f64 {
        self.accel_xy.unwrap_or(match self.mode {
            Mode::Multi => 1.2,
            Mode::Single => 2.4,
        })
    }

    /// `velocity_decay` as set, else the mode's default.
    pub fn velocity_decay(&self) -> f64 {
        self.velocity_decay.unwrap_or(match self.mode {
            Mode::Multi => 3.0,
            Mode::Single => 1.0,
        })
    }

    /// `shape_noise` as set, else the mode's default.
    pub fn shape_noise(&self) -> f64 {
        self.shape_noise.unwrap_or(match self.mode {
            Mode::Multi => 0.05,
            Mode::Single => 0.2,
        })
    }

    /// Process noise of the motion model.
    pub fn motion_noise(&self) -> MotionNoise {
        MotionNoise {
            accel_xy: self.accel_xy(),
            accel_z: self.accel_z,
            shape: self.shape_noise(),
            accel_keypoint: self.accel_keypoint,
            velocity_decay: self.velocity_decay(),
        }
    }

    /// Parameters of the camera health checks.
    pub fn health_params(&self) -> HealthParams {
        HealthParams {
            window: self.health_window,
            sigmas: self.health_sigmas,
            protect: self.health_protect,
            fps: self.fps,
        }
    }

    /// Unscented-transform scaling.
    pub fn ut_params(&self) -> UtParams {
        UtParams {
            alpha: self.ut_alpha,
            beta: self.ut_beta,
            kappa: self.ut_kappa,
        }
    }

    /// Gates and noise of the box association.
    pub fn assoc_params(&self) -> AssocParams {
        AssocParams {
            tau_g: self.tau_g,
            floor_sigmas: self.tau_g_sigmas,
            tau_c: self.tau_c,
            gate_mahalanobis: self.gate_mahalanobis,
            p_detect: self.p_detect,
            p_detect_min: self.p_detect_min,
            occlusion: self.occlusion,
            shape_jump_std: self.shape_jump_std,
            shape_jump_prob: 1.0 - (-self.shape_jump_rate / self.fps).exp(),
            box_std: self.box_std,
            box_std_px: self.box_std_px,
        }
    }

    /// Keypoint update parameters.
    pub fn keypoint_params(&self) -> KeypointParams {
        KeypointParams {
            std: self.keypoint_std,
            min_score: self.keypoint_min_score,
            gate: self.keypoint_gate,
        }
    }

    /// Keypoint initialisation and body prior.
    pub fn keypoint_init(&self) -> KeypointInit {
        KeypointInit {
            min_score: self.keypoint_min_score,
            template_std: self.keypoint_template_std,
            triangulated_std: self.keypoint_triangulated_std,
            vel_std: self.keypoint_vel_std,
            body_std: self.keypoint_body_std,
        }
    }

    /// Frames a joint's support reaches back: the current frame and the
    /// ones within `joint_support_seconds`.
    pub fn joint_support_frames(&self) -> i64 {
        ((self.joint_support_seconds * self.fps).round() as i64).max(1)
    }

    /// Triangulated joints a pose of `joints` joints needs to be output.
    pub fn pose_min_joints(&self, joints: usize) -> usize {
        ((self.pose_min_joint_share * joints as f64) - 1e-9)
            .ceil()
            .max(0.0) as usize
    }

    /// Prior of a newborn track.
    pub fn birth_prior(&self) -> BirthPrior {
        BirthPrior {
            half: self.birth_half,
            pos_std: self.birth_pos_std,
            vel_std: self.birth_vel_std,
            shape_std: self.birth_shape_std,
        }
    }
}
