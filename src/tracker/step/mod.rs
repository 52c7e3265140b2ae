//! The tracker: a pool of tracks and the per-frame step that runs the
//! pipeline stages in order.

use crate::model::area::Area;
use crate::model::camera::Camera;
use crate::model::frame::{Frame, TrackEstimate};
use crate::model::skeleton::Skeleton;
use crate::tracker::appearance::{
    cosine_distance, Appearance, AppearanceModel, DIFFERENT_PER_MATCH,
};
use crate::tracker::associate::{
    associate, box_innovation, candidates, passes_ground_gate, AssocParams, AssocScratch,
    Association, Candidate, Match,
};
use crate::tracker::birth::{distinct_cameras, mean_shift, one_per_camera, BirthPoint, BirthPrior};
use crate::tracker::clock::OffsetEstimator;
use crate::tracker::health::{CameraHealth, Health};
use crate::tracker::keypoints::{
    apply_body_prior, enough_joints, initial_keypoints, output_joints, KeypointInit,
};
use crate::tracker::lifecycle::{
    delete_lost, merge_view_duplicates, remove_duplicates, ViewDuplicates,
};
use crate::tracker::measurement::BoxSigmaPoints;
use crate::tracker::motion::{shape_jump, MotionModel};
use crate::tracker::params::TrackerParams;
use crate::tracker::state::{Gaussian, Keypoint, Track, CENTRE, KIN_DIM, KP_DIM};
use crate::tracker::trace::{Identity, Pair, Reason, TraceEvent};
use crate::tracker::ukf::Weights;
use crate::tracker::update::{update_box, update_floor_contact, update_keypoints, KeypointParams};
use nalgebra::Vector2;
use rayon::prelude::*;

mod multi;
mod observe;

/// Work, in box unscented transforms (about 1 us each), from which a stage
/// runs in parallel when `step` is called from outside any rayon pool: then
/// every parallel stage puts the calling thread to sleep and wakes it again,
/// tens of microseconds on a shared 2-core machine. CMC1 (3 people, 4
/// cameras) ran at 44-48 k frames/s on one thread but 31-47 k when its
/// frames with 4 tracks went parallel.
const PARALLEL_TRANSFORMS: usize = 24;

/// The same threshold when `step` runs on a rayon worker (see
/// [`frame_loop_pool`]): handing work to the other workers is a work steal.
/// CMC2 (10 people, 40 transforms a frame): 9.4-11.3 k frames/s at 24 and
/// 12.5-13.9 k at 6, inside a pool. CMC1 (12-16 a frame) gains nothing from
/// going parallel even there: 38 k at 16 against 44 k on one thread.
const PARALLEL_TRANSFORMS_IN_POOL: usize = 20;

/// The parallel threshold for the calling thread.
fn parallel_from() -> usize {
    if rayon::current_thread_index().is_some() {
        PARALLEL_TRANSFORMS_IN_POOL
    } else {
        PARALLEL_TRANSFORMS
    }
}

/// A thread pool to run a whole frame loop in (`pool.install(|| ...)`): the
/// tracker's parallel stages then hand work to the pool's other workers by
/// work stealing instead of waking a sleeping caller twice per stage. Its
/// size is rayon's default (`RAYON_NUM_THREADS`, else the number of cores).
pub fn frame_loop_pool() -> crate::Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .thread_name(|i| format!("track-{i}"))
        .build()
        .map_err(|e| crate::Error::Internal(format!("cannot start the tracker's threads: {e}")))
}

/// Keypoint updates that cost about one box transform.
const KEYPOINTS_PER_TRANSFORM: usize = 8;

/// A match waiting for its track's update.
struct PendingUpdate<'a> {
    camera: usize,
    candidate: &'a Candidate<'a>,
    assigned: Match,
}

/// Indices of pending updates grouped by track, each group in the order
/// the updates were filed: track `t`'s are `order[start[t]..start[t + 1]]`.
struct ByTrack {
    start: Vec<usize>,
    order: Vec<usize>,
}

/// Counting sort of `pending` by track (stable).
fn group_by_track(pending: &[PendingUpdate], tracks: usize) -> ByTrack {
    let mut start = vec![0; tracks + 1];
    for u in pending {
        start[u.assigned.track + 1] += 1;
    }
    for t in 0..tracks {
        start[t + 1] += start[t];
    }
    let mut next = start.clone();
    let mut order = vec![0; pending.len()];
    for (i, u) in pending.iter().enumerate() {
        order[next[u.assigned.track]] = i;
        next[u.assigned.track] += 1;
    }
    ByTrack { start, order }
}

/// Counters of everything the run did not treat as an error.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Frames processed.
    pub frames: usize,
    /// Tracks born.
    pub tracks_started: usize,
    /// Lost (tentative) tracks taken up again by a birth near them.
    pub tracks_reidentified: usize,
    /// Births that took up the identity of a track lost for longer (or
    /// further away) than geometry alone allows, because their appearance
    /// matched it (see `reid_seconds`).
    pub tracks_reidentified_by_appearance: usize,
    /// Pairs the appearance model learnt its "same person" distance
    /// distribution from (unambiguous matches of boxes overlapping no other).
    pub appearance_same_samples: usize,
    /// Pairs it learnt its "different people" distribution from.
    pub appearance_different_samples: usize,
    /// Whether the two distributions differed beyond chance at the last
    /// frame, so that appearance was in use.
    pub appearance_informative: bool,
    /// Tracks deleted after too many missed frames.
    pub tracks_deleted_lost: usize,
    /// Tracks deleted as duplicates of an older track.
    pub tracks_deleted_duplicate: usize,
    /// Detections below the score threshold.
    pub low_score: usize,
    /// Detections whose floor point is outside the area (or above the horizon).
    pub outside_area: usize,
    /// Detections that updated a track.
    pub associated: usize,
    /// Used detections whose box reaches past the image border (kept, and
    /// counted so a user sees how often people are cut by the border).
    pub boxes_partly_outside_image: usize,
    /// Keypoints of used detections with score 0 (not found; skipped).
    pub keypoints_not_found: usize,
    /// Frames in which every camera was off.
    pub frames_all_cameras_off: usize,
    /// Keypoint measurements rejected by the innovation gate.
    pub keypoints_gated: usize,
}

/// An online multi-camera tracker.
pub struct Tracker {
    params: TrackerParams,
    min_score: f64,
    cameras: Vec<Camera>,
    area: Option<Area>,
    motion: MotionModel,
    kin_weights: Weights,
    kp_weights: Weights,
    assoc: AssocParams,
    keypoint: KeypointParams,
    prior: BirthPrior,
    skeleton: Option<Skeleton>,
    kp_init: KeypointInit,
    tracks: Vec<Track>,
    /// Association buffers, one per camera.
    scratch: Vec<AssocScratch>,
    max_misses: usize,
    next_id: u64,
    /// Number of the frame being processed.
    frame: i64,
    stats: Stats,
    /// Per-camera health, from the residuals of the associations.
    health: Health,
    /// The appearance likelihood ratio, learnt from this sequence.
    appearance: AppearanceModel,
    /// Deleted tracks that appearance may still re-identify.
    archive: Vec<Departed>,
    /// With times: the time (s) the tracks were last predicted to.
    time: Option<f64>,
    /// Per camera its clock offset estimate; empty unless
    /// `estimate_offsets`.
    clocks: Vec<OffsetEstimator>,
    /// Per camera the correction (s) added to its times: its estimate
    /// minus the reference camera's, once that difference is confident.
    applied: Vec<Option<f64>>,
    /// The decisions of the frames since the last [`Tracker::take_trace`]
    /// (`None`: not tracing).
    trace: Option<Vec<TraceEvent>>,
    /// Multi mode: per camera, how much later than the frame's earliest
    /// image its image of this frame was taken (seconds, corrected by the
    /// applied clock offsets); empty when every camera is taken at the
    /// frame's time.
    shifts: Vec<f64>,
    /// Multi mode: whether each entry keeps its states of the lagged
    /// frames beside their estimates ([`Tracker::keep_lagged_states`]).
    keep_states: bool,
    /// The hypotheses of the multi-hypothesis mode (`None` in the single
    /// mode).
    multi: Option<multi::Multi>,
}

/// One camera's clock as the tracker sees it at the end of the run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClockEstimate {
    /// Camera name.
    pub name: String,
    /// Estimated offset (s) added to the camera's times, relative to the
    /// first camera's clock.
    pub offset_s: f64,
    /// Its standard deviation (s); 0 for the reference camera.
    pub offset_std_s: f64,
    /// Whether the estimate is applied to the camera's times (it was
    /// confident).
    pub applied: bool,
    /// Matches that measured it.
    pub matches: usize,
}

/// Who a birth turned out to be.
#[derive(Debug, Clone, Copy)]
enum Recognised {
    /// A lost (tentative) track of the pool, by index.
    Lost(usize),
    /// A deleted track of the archive, by index.
    Departed(usize),
}

/// A track deleted as lost, kept for re-identification by appearance for
/// `reid_seconds` after it was last seen.
#[derive(Debug, Clone)]
struct Departed {
    id: u64,
    born: i64,
    floor: Vector2<f64>,
    last_seen: i64,
    appearance: Appearance,
}

impl Tracker {
    /// A tracker over `cameras`; detections below `min_score` are ignored.
    pub fn new(
        params: &TrackerParams,
        min_score: f64,
        cameras: Vec<Camera>,
        area: Option<Area>,
    ) -> Tracker {
        let ut = params.ut_params();
        let cameras_len = cameras.len();
        Tracker {
            params: params.clone(),
            min_score,
            cameras,
            area,
            motion: MotionModel::new(&params.motion_noise(), 1.0 / params.fps),
            kin_weights: Weights::new(KIN_DIM, &ut),
            kp_weights: Weights::new(KP_DIM, &ut),
            assoc: params.assoc_params(),
            keypoint: params.keypoint_params(),
            prior: params.birth_prior(),
            skeleton: None,
            kp_init: params.keypoint_init(),
            tracks: Vec::new(),
            scratch: Vec::new(),
            max_misses: (params.max_missed_seconds * params.fps).round() as usize,
            next_id: 1,
            frame: 0,
            stats: Stats::default(),
            appearance: AppearanceModel::default(),
            archive: Vec::new(),
            health: Health::new(cameras_len, params.health_params()),
            time: None,
            clocks: if params.estimate_offsets {
                (0..cameras_len)
                    .map(|_| params.offset_estimator())
                    .collect()
            } else {
                Vec::new()
            },
            applied: Vec::new(),
            trace: None,
            shifts: Vec::new(),
            keep_states: false,
            multi: (params.mode == crate::tracker::params::Mode::Multi).then(multi::Multi::default),
        }
    }

    /// The clock offset estimates, per camera (empty unless
    /// `estimate_offsets`); the first camera is the reference.
    pub fn clock_estimates(&self) -> Vec<ClockEstimate> {
        self.clocks
            .iter()
            .zip(&self.cameras)
            .enumerate()
            .map(|(c, (e, cam))| {
                let (offset_s, offset_std_s) = self.relative_offset(c);
                ClockEstimate {
                    name: cam.name.clone(),
                    offset_s,
                    offset_std_s,
                    applied: self.applied.get(c).is_some_and(Option::is_some),
                    matches: e.used(),
                }
            })
            .collect()
    }

    /// Camera `c`'s offset estimate relative to the reference camera (the
    /// first), with its std; `(0, 0)` for the reference itself.
    fn relative_offset(&self, c: usize) -> (f64, f64) {
        match (self.clocks.get(c), self.clocks.first()) {
            (Some(e), Some(r)) if c > 0 => (
                e.offset() - r.offset(),
                (e.std().powi(2) + r.std().powi(2)).sqrt(),
            ),
            _ => (0.0, 0.0),
        }
    }

    /// When camera `c`'s image of `frame` was taken: its time (`nominal`
    /// without one) corrected by the applied offset of its clock.
    fn camera_time(&self, frame: &Frame, c: usize, nominal: f64) -> f64 {
        frame.time(c).unwrap_or(nominal) + self.applied.get(c).copied().flatten().unwrap_or(0.0)
    }

    /// Applies every camera's relative offset that is confident (once
    /// confident, it stays applied and follows the estimate).
    fn update_applied(&mut self) {
        self.applied.resize(self.clocks.len(), None);
        for c in 0..self.clocks.len() {
            let (offset, std) = self.relative_offset(c);
            if c == 0 || self.applied[c].is_some() || std < self.params.offset_confident_std {
                self.applied[c] = Some(offset);
            }
        }
    }

    /// Tracks keypoints of this convention too (`None`: boxes only).
    pub fn with_skeleton(mut self, skeleton: Option<Skeleton>) -> Tracker {
        self.set_skeleton(skeleton);
        self
    }

    /// The keypoint convention tracked (`None`: boxes only): the config's,
    /// or the one the first detections settled.
    pub fn skeleton(&self) -> Option<&Skeleton> {
        self.skeleton.as_ref()
    }

    /// [`Tracker::with_skeleton`] in place (before any track exists).
    pub fn set_skeleton(&mut self, skeleton: Option<Skeleton>) {
        self.skeleton = skeleton;
    }

    /// The cameras, in calibration order.
    pub fn cameras(&self) -> &[Camera] {
        &self.cameras
    }

    /// Counters so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// The per-camera health as of the last frame.
    pub fn health(&self) -> Vec<CameraHealth> {
        self.health.report(&self.cameras)
    }

    /// Cameras whose health changed in the last frame.
    pub fn health_changed(&self) -> &[usize] {
        self.health.changed()
    }

    /// The current track pool (active and tentative).
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The frame the last [`Tracker::step`]'s estimates belong to: that
    /// frame itself, or with `[tracker] lag` (multi-hypothesis mode) the
    /// frame `lag` steps earlier; `None` before the first step and while
    /// the first `lag` frames fill the window (their estimates come later).
    pub fn output_frame(&self) -> Option<i64> {
        match &self.multi {
            Some(m) => m.output_frame(),
            None => (self.stats.frames > 0).then_some(self.frame),
        }
    }

    /// Frames of hindsight: how many frames [`Tracker::step`]'s output
    /// trails its input by (0 unless `[tracker] lag` in multi mode).
    pub fn output_lag(&self) -> usize {
        if self.multi.is_some() {
            self.params.lag()
        } else {
            0
        }
    }

    /// The estimates of the frames a lag still holds back, oldest first,
    /// each with its frame number; call it at the end of a run (or of a
    /// stretch the caller will not step through). Empty without a lag.
    pub fn flush(&mut self) -> Vec<(i64, Vec<TrackEstimate>)> {
        (self.flush_multi().into_iter())
            .map(|(n, estimates, _)| (n, estimates))
            .collect()
    }

    /// From now on, keep the tracks' states of the frames a lag holds back,
    /// so that [`Tracker::output_states`] and
    /// [`Tracker::flush_with_states`] can give them (a batch pass records
    /// them). Costs a copy of every track per frame and hypothesis entry;
    /// without a lag nothing is held back, the output frame's tracks are
    /// the pool's, and nothing is copied.
    pub fn keep_lagged_states(&mut self) {
        self.keep_states = self.output_lag() > 0;
    }

    /// The tracks as they were after the frame [`Tracker::output_frame`]
    /// names: [`Tracker::tracks`] without a lag; with one, the states the
    /// best hypotheses hold for that frame (empty unless
    /// [`Tracker::keep_lagged_states`] was called before).
    pub fn output_states(&self) -> &[Track] {
        match &self.multi {
            Some(m) if self.output_lag() > 0 => m.output_states(),
            _ => &self.tracks,
        }
    }

    /// [`Tracker::flush`] with each frame's [`Tracker::output_states`].
    pub fn flush_with_states(&mut self) -> Vec<(i64, Vec<TrackEstimate>, Vec<Track>)> {
        self.flush_multi()
    }

    /// Processes one frame and returns the estimates of new and active
    /// tracks, sorted by id, of the frame [`Tracker::output_frame`] names
    /// (this one unless `[tracker] lag`). Call it for every frame, even an
    /// empty one.
    pub fn step(&mut self, frame: &Frame) -> Vec<TrackEstimate> {
        if self.multi.is_some() {
            return self.step_multi(frame);
        }
        if !frame.times.is_empty() || !self.clocks.is_empty() {
            return self.step_timed(frame);
        }
        self.stats.frames += 1;
        self.frame = frame.number;
        self.predict();
        self.health.begin_frame(frame);
        let views = self.candidates(frame);
        let (detected, births) = self.associate_and_update(&views);
        self.health.end_frame();
        let any_camera_on = views.iter().any(Option::is_some);
        if !any_camera_on {
            self.stats.frames_all_cameras_off += 1;
        }
        self.mark_missed(&detected, any_camera_on);
        self.birth(frame.number, &views, &births);
        self.retire();
        self.refresh_appearance();
        self.estimates()
    }

    /// One likelihood ratio serves a whole frame, whatever the order in
    /// which its cameras taught the model: it is refreshed between frames.
    fn refresh_appearance(&mut self) {
        self.appearance.refresh();
        (
            self.stats.appearance_same_samples,
            self.stats.appearance_different_samples,
        ) = self.appearance.samples();
        self.stats.appearance_informative = self.appearance.informative();
    }

    /// [`Tracker::step`] for cameras on their own clocks: the cameras of
    /// the frame are taken in the order of their (corrected) times, and
    /// before each the tracks are predicted from the time of the last one
    /// to its time, so every update sees the tracks where they were when
    /// its image was taken. A camera without a time takes the frame's
    /// nominal `number / fps`. The estimates are the tracks predicted back
    /// to the frame's earliest image (the time the frame opens), so that a
    /// frame's output does not run ahead by the spread of its cameras.
    fn step_timed(&mut self, frame: &Frame) -> Vec<TrackEstimate> {
        self.stats.frames += 1;
        self.frame = frame.number;
        let views = self.candidates(frame);
        let nominal = frame.number as f64 / self.params.fps;
        let mut order: Vec<(f64, usize)> = views
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_some())
            .map(|(c, _)| (self.camera_time(frame, c, nominal), c))
            .collect();
        // Stable: cameras with equal times stay in calibration order.
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut detected = vec![false; self.tracks.len()];
        let mut births = Vec::new();
        let mut pending = Vec::new();
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(views.len(), AssocScratch::default);
        self.health.begin_frame(frame);
        for (k, &(t, c)) in order.iter().enumerate() {
            self.predict_to(t, k == 0);
            let Some(cands) = &views[c] else { continue };
            let sigmas = self.box_sigma_points();
            let assoc = self.associate(&sigmas, c, cands, &mut scratch[c]);
            if !self.clocks.is_empty() {
                self.observe_clock(c, cands, &assoc, 0.0);
            }
            self.trace_association(c, cands, &assoc, &scratch[c]);
            self.collect(c, cands, assoc, &mut pending, &mut detected, &mut births);
            self.apply_updates(&pending, &scratch, true);
            pending.clear();
        }
        self.scratch = scratch;
        self.health.end_frame();
        if !self.clocks.is_empty() {
            self.update_applied();
        }
        if order.is_empty() {
            self.stats.frames_all_cameras_off += 1;
        }
        self.mark_missed(&detected, !order.is_empty());
        self.birth(frame.number, &views, &births);
        self.retire();
        self.refresh_appearance();
        match (order.first(), self.time) {
            (Some(&(first, _)), Some(now)) if first != now => {
                let back = self.motion.for_dt(first - now);
                let mut tracks = self.tracks.clone();
                for tr in &mut tracks {
                    back.predict_kin(&mut tr.kin);
                    for kp in &mut tr.keypoints {
                        back.predict_keypoint(&mut kp.state);
                    }
                }
                self.estimates_of(&tracks)
            }
            _ => self.estimates(),
        }
    }

    /// Predicts every track from the tracker's time to `t` (the first call
    /// only sets the time); `first` applies the once-a-frame floor contact
    /// and body prior as [`Tracker::predict`] does.
    fn predict_to(&mut self, t: f64, first: bool) {
        let dt = self.time.map_or(0.0, |last| t - last);
        self.time = Some(t);
        for e in &mut self.clocks {
            e.time_passes(dt);
        }
        let motion = self.motion.for_dt(dt);
        for tr in &mut self.tracks {
            if dt != 0.0 {
                motion.predict_kin(&mut tr.kin);
                for kp in &mut tr.keypoints {
                    motion.predict_keypoint(&mut kp.state);
                }
            }
            if first {
                if self.params.floor_std > 0.0 {
                    update_floor_contact(tr, self.params.floor_std, &self.kin_weights);
                }
                if let Some(sk) = &self.skeleton {
                    apply_body_prior(tr, sk, &self.kp_init);
                }
            }
        }
    }

    /// Feeds camera `c`'s matches of active tracks to its clock estimate:
    /// the floor residual of each box against the track predicted to the
    /// camera's time, with the track's floor velocity ([`crate::tracker::clock`]).
    /// The tracks are at the camera's time, or `later` seconds before it
    /// (they are moved on by their velocity).
    fn observe_clock(&mut self, c: usize, cands: &[Candidate], assoc: &Association, later: f64) {
        let applied = self.applied.get(c).copied().flatten().unwrap_or(0.0);
        for m in &assoc.matches {
            let t = &self.tracks[m.track];
            if !t.is_active() {
                continue;
            }
            let (v, cov) = (t.kin.velocity(), &t.kin.cov);
            let p = t.kin.centre() + later * v;
            let floor = cands[m.candidate].floor;
            let var = cands[m.candidate].floor_std.powi(2)
                + 0.5 * (cov[(CENTRE, CENTRE)] + cov[(CENTRE + 1, CENTRE + 1)]);
            self.clocks[c].observe([v.x, v.y], [floor.x - p.x, floor.y - p.y], var, applied);
        }
    }

    /// Associates every camera that is on and updates the matched tracks;
    /// returns which tracks were detected and the unassigned detections.
    fn associate_and_update<'a>(
        &mut self,
        views: &'a [Option<Vec<Candidate<'a>>>],
    ) -> (Vec<bool>, Vec<BirthPoint>) {
        let n = self.tracks.len();
        let mut detected = vec![false; n];
        let mut births = Vec::new();
        let mut pending = Vec::new();
        // The buffers are taken out of `self` while `self` is borrowed.
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(views.len(), AssocScratch::default);
        if self.params.sequential_cameras {
            for (c, view) in views.iter().enumerate() {
                if let Some(cands) = view {
                    let sigmas = self.box_sigma_points();
                    let assoc = self.associate(&sigmas, c, cands, &mut scratch[c]);
                    self.observe_health(c, cands, &assoc, &scratch[c]);
                    self.trace_association(c, cands, &assoc, &scratch[c]);
                    self.collect(c, cands, assoc, &mut pending, &mut detected, &mut births);
                    // Each camera was scored against the state the cameras
                    // before it left: its innovations are current.
                    self.apply_updates(&pending, &scratch, true);
                    pending.clear();
                }
            }
            self.scratch = scratch;
            return (detected, births);
        }
        // The cameras' assignments are independent: spread them over the
        // cores when there is enough work to pay for the hand-off.
        let work = views.iter().flatten().count() * self.tracks.len();
        // Every camera scores a track from the same prediction: its sigma
        // points are computed once here, not once per camera.
        let sigmas = self.box_sigma_points();
        let one = |(c, (v, scratch)): (usize, (&Option<Vec<Candidate>>, &mut AssocScratch))| {
            v.as_ref()
                .map(|cands| self.associate(&sigmas, c, cands, scratch))
        };
        let assocs: Vec<_> = if work >= parallel_from() {
            views
                .par_iter()
                .zip(&mut scratch)
                .enumerate()
                .map(one)
                .collect()
        } else {
            views
                .iter()
                .zip(&mut scratch)
                .enumerate()
                .map(one)
                .collect()
        };
        for (c, (view, assoc)) in views.iter().zip(assocs).enumerate() {
            if let (Some(cands), Some(assoc)) = (view, assoc) {
                self.observe_health(c, cands, &assoc, &scratch[c]);
                self.trace_association(c, cands, &assoc, &scratch[c]);
                self.collect(c, cands, assoc, &mut pending, &mut detected, &mut births);
            }
        }
        self.apply_updates(&pending, &scratch, false);
        self.scratch = scratch;
        (detected, births)
    }

    /// Deletes lost tracks and duplicates, counting both.
    fn retire(&mut self) {
        let before = self.tracks.len();
        let since = self.support_since();
        self.archive_departing();
        let ids = self.trace_ids();
        delete_lost(&mut self.tracks, self.max_misses);
        let ids = self.trace_deaths(ids, Reason::Lost);
        let lost = before - self.tracks.len();
        remove_duplicates(
            &mut self.tracks,
            self.params.duplicate_iou,
            self.params.duplicate_keypoint_distance,
            since,
        );
        if self.params.duplicate_view_fraction > 0.0 && self.skeleton.is_some() {
            let p = ViewDuplicates {
                since,
                min_cameras: self.params.joint_min_cameras,
                min_shared: self.pose_min_shared(),
                fraction: self.params.duplicate_view_fraction,
            };
            merge_view_duplicates(&mut self.tracks, &self.cameras, &p);
        }
        self.trace_deaths(ids, Reason::Duplicate);
        self.stats.tracks_deleted_lost += lost;
        self.stats.tracks_deleted_duplicate += before - lost - self.tracks.len();
    }

    /// Joints two poses must share for one to be judged a view of the
    /// other (`pose_min_joints` of the skeleton's joint count).
    fn pose_min_shared(&self) -> usize {
        self.params
            .pose_min_joints(self.skeleton.as_ref().map_or(0, |s| s.template.len()))
    }

    /// The ids of the pool, when tracing (empty otherwise).
    fn trace_ids(&self) -> Vec<u64> {
        if self.trace.is_none() {
            return Vec::new();
        }
        self.tracks.iter().map(|t| t.id).collect()
    }

    /// Traces the deaths of the tracks of `ids` no longer in the pool;
    /// returns the pool's ids now.
    fn trace_deaths(&mut self, ids: Vec<u64>, reason: Reason) -> Vec<u64> {
        let now = self.trace_ids();
        if let Some(trace) = self.trace.as_mut() {
            let frame = self.frame;
            trace.extend(ids.iter().filter(|id| !now.contains(id)).map(|&track| {
                TraceEvent::Death {
                    frame,
                    track,
                    reason,
                }
            }));
        }
        now
    }

    /// Traces a birth of `id` at `centre` from the detections `chosen`.
    fn trace_birth(
        &mut self,
        frame: i64,
        id: u64,
        centre: Vector2<f64>,
        chosen: &[BirthPoint],
        views: &[Option<Vec<Candidate>>],
        identity: Identity,
    ) {
        let Some(trace) = self.trace.as_mut() else {
            return;
        };
        let cameras = &self.cameras;
        let detections = chosen
            .iter()
            .filter_map(|p| {
                let k = views[p.camera].as_ref()?.get(p.candidate)?;
                Some((cameras[p.camera].name.clone(), k.index))
            })
            .collect();
        trace.push(TraceEvent::Birth {
            frame,
            track: id,
            floor: [centre.x, centre.y],
            detections,
            identity,
        });
    }

    /// Traces camera `c`'s association: every track's gates, costs and
    /// pick, and the detections left over (or that the camera was set
    /// aside).
    fn trace_association(
        &mut self,
        c: usize,
        cands: &[Candidate],
        assoc: &Association,
        scratch: &AssocScratch,
    ) {
        let usable = self.health.usable(c);
        let Some(trace) = self.trace.as_mut() else {
            return;
        };
        let (frame, camera) = (self.frame, &self.cameras[c].name);
        let mut took = vec![None; self.tracks.len()];
        for m in &assoc.matches {
            took[m.track] = Some(m);
        }
        for (i, t) in self.tracks.iter().enumerate() {
            let centre = t.kin.centre();
            let centre = Vector2::new(centre.x, centre.y);
            let in_ground_gate = cands
                .iter()
                .filter(|k| passes_ground_gate(centre, k, &self.assoc))
                .count();
            if in_ground_gate == 0 && took[i].is_none() {
                continue;
            }
            let feasible = scratch
                .feasible(i, cands.len())
                .into_iter()
                .map(|(j, cost)| Pair {
                    detection: cands[j].index,
                    cost,
                })
                .collect();
            trace.push(TraceEvent::Assign {
                frame,
                camera: camera.clone(),
                track: t.id,
                in_ground_gate,
                feasible,
                took: took[i].map(|m| cands[m.candidate].index),
                shape_change: took[i].is_some_and(|m| m.shape_jump),
            });
        }
        trace.push(if usable {
            TraceEvent::Unassigned {
                frame,
                camera: camera.clone(),
                detections: assoc.unmatched.iter().map(|&j| cands[j].index).collect(),
            }
        } else {
            TraceEvent::SetAside {
                frame,
                camera: camera.clone(),
            }
        });
    }

    /// Tracing from now on: the decisions of each frame are kept until
    /// [`Tracker::take_trace`].
    pub fn with_trace(mut self, on: bool) -> Tracker {
        self.trace = on.then(Vec::new);
        self
    }

    /// The decisions recorded since the last call (empty unless
    /// [`Tracker::with_trace`]).
    pub fn take_trace(&mut self) -> Vec<TraceEvent> {
        self.trace.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Keeps the tracks about to be deleted as lost (with an appearance) for
    /// re-identification, and forgets those lost for longer than
    /// `reid_seconds`.
    fn archive_departing(&mut self) {
        let oldest = self.reid_since();
        archive_lost(
            &mut self.archive,
            oldest,
            self.frame,
            self.max_misses,
            &self.tracks,
        );
    }

    /// The first frame a lost track may have been last seen in to be still
    /// re-identified (`reid_seconds` ago).
    fn reid_since(&self) -> i64 {
        self.frame - (self.params.reid_seconds * self.params.fps).round() as i64
    }

    /// First frame of the window in which a joint's measurements count as
    /// support (`joint_support_seconds`).
    fn support_since(&self) -> i64 {
        self.frame - self.params.joint_support_frames() + 1
    }

    fn predict(&mut self) {
        let mut tracks = std::mem::take(&mut self.tracks);
        for t in &mut tracks {
            self.predict_track(t);
        }
        self.tracks = tracks;
    }

    /// Predicts one track a frame ahead: motion, then the once-a-frame floor
    /// contact and body prior.
    fn predict_track(&self, t: &mut Track) {
        self.motion.predict_kin(&mut t.kin);
        if self.params.floor_std > 0.0 {
            update_floor_contact(t, self.params.floor_std, &self.kin_weights);
        }
        for kp in &mut t.keypoints {
            self.motion.predict_keypoint(&mut kp.state);
        }
        if let Some(sk) = &self.skeleton {
            apply_body_prior(t, sk, &self.kp_init);
        }
    }

    /// Per camera, the usable detections (`None` for a camera that is off).
    fn candidates<'a>(&mut self, frame: &'a Frame) -> Vec<Option<Vec<Candidate<'a>>>> {
        let area = self.area.as_ref();
        let inside = |x: f64, y: f64| area.is_none_or(|a| a.contains(x, y));
        let mut out = Vec::with_capacity(self.cameras.len());
        for (c, camera) in self.cameras.iter().enumerate() {
            let Some(Some(dets)) = frame.views.get(c) else {
                out.push(None);
                continue;
            };
            let (cands, outside) = candidates(
                dets,
                camera,
                self.min_score,
                &self.params.box_std,
                self.params.box_std_px,
                inside,
            );
            self.stats.low_score += dets.len() - cands.len() - outside;
            self.stats.outside_area += outside;
            for c in &cands {
                let [l, t, w, h] = c.det.bbox;
                if l < 0.0 || t < 0.0 || l + w > camera.width || t + h > camera.height {
                    self.stats.boxes_partly_outside_image += 1;
                }
                self.stats.keypoints_not_found +=
                    c.det.keypoints.iter().filter(|k| k[2] <= 0.0).count();
            }
            out.push(Some(cands));
        }
        out
    }

    /// Associates camera `c`'s candidates with the tracks whose box sigma
    /// points are `sigmas`.
    fn associate(
        &self,
        sigmas: &[Option<BoxSigmaPoints>],
        c: usize,
        cands: &[Candidate],
        scratch: &mut AssocScratch,
    ) -> Association {
        let (tracks, model) = (&self.tracks, &self.appearance);
        // Minus the appearance log likelihood ratio; 0 where the track has
        // no appearance yet.
        let look = |i: usize, j: usize| {
            let k = &cands[j];
            tracks[i]
                .appearance
                .reference(c)
                .and_then(|r| cosine_distance(r, &k.det.embedding, k.appearance_scale))
                .map_or(0.0, |d| -model.log_ratio(d))
        };
        let with_embeddings = cands.iter().any(|k| k.appearance_scale > 0.0);

        associate(
            tracks,
            sigmas,
            &self.cameras[c],
            cands,
            &self.kin_weights,
            &self.assoc,
            with_embeddings.then_some(&look as &dyn Fn(usize, usize) -> f64),
            scratch,
        )
    }

    /// The box sigma points of every track's current state.
    fn box_sigma_points(&self) -> Vec<Option<BoxSigmaPoints>> {
        self.tracks
            .iter()
            .map(|t| BoxSigmaPoints::new(&t.kin, &self.kin_weights))
            .collect()
    }

    /// Scores camera `c`'s association for its health, before any update.
    fn observe_health(
        &mut self,
        c: usize,
        cands: &[Candidate],
        assoc: &Association,
        scratch: &AssocScratch,
    ) {
        let camera = &self.cameras[c];
        self.health
            .observe(c, camera, &self.tracks, cands, assoc, scratch);
    }

    /// Files camera `c`'s matches under their tracks and its unmatched
    /// candidates as birth points; a camera set aside by its health
    /// (not `ok`, with `health_protect`) files nothing.
    fn collect<'a>(
        &mut self,
        c: usize,
        cands: &'a [Candidate<'a>],
        assoc: Association,
        pending: &mut Vec<PendingUpdate<'a>>,
        detected: &mut [bool],
        births: &mut Vec<BirthPoint>,
    ) {
        if !self.health.usable(c) {
            return;
        }
        self.stats.associated += assoc.matches.len();
        self.learn_appearance(c, cands, &assoc.matches);
        for m in assoc.matches {
            detected[m.track] = true;
            pending.push(PendingUpdate {
                camera: c,
                candidate: &cands[m.candidate],
                assigned: m,
            });
        }
        let min = self.params.birth_min_score;
        births.extend(
            assoc
                .unmatched
                .iter()
                .filter(|&&j| cands[j].det.score >= min)
                .map(|&j| BirthPoint {
                    floor: cands[j].floor,
                    camera: c,
                    candidate: j,
                }),
        );
    }

    /// Teaches the appearance model camera `c`'s unambiguous matches: the
    /// track's appearance against its own box (same person) and against the
    /// view's other boxes (other people); then moves those tracks'
    /// appearance towards their boxes. Ambiguous matches teach nothing.
    fn learn_appearance(&mut self, c: usize, cands: &[Candidate], matches: &[Match]) {
        self.learn_appearance_model(c, cands, matches);
        for m in matches.iter().filter(|m| m.unambiguous) {
            let k = &cands[m.candidate];
            let t = &mut self.tracks[m.track];
            t.appearance.update(c, &k.det.embedding, k.appearance_scale);
        }
    }

    /// The part of [`Tracker::learn_appearance`] that teaches the model
    /// (the multi mode moves each hypothesis' tracks towards their boxes
    /// itself).
    fn learn_appearance_model(&mut self, c: usize, cands: &[Candidate], matches: &[Match]) {
        for m in matches.iter().filter(|m| m.unambiguous) {
            let Some(r) = self.tracks[m.track].appearance.reference(c) else {
                continue;
            };
            let d = |k: &Candidate| cosine_distance(r, &k.det.embedding, k.appearance_scale);
            if let Some(same) = d(&cands[m.candidate]) {
                self.appearance.learn_same(same);
            }
            let others = cands.iter().enumerate().filter(|&(j, _)| j != m.candidate);
            for (_, k) in others.take(DIFFERENT_PER_MATCH) {
                if let Some(different) = d(k) {
                    self.appearance.learn_different(different);
                }
            }
        }
    }

    /// Updates every track from its pending matches (in camera order), whose
    /// innovations are in `scratch`. With `current` false only a track's
    /// first match was scored against its current state; the later ones were
    /// scored against the prediction, which the earlier cameras' updates have
    /// changed, so their box is predicted again. Tracks do not interact here,
    /// so they are updated in parallel when there is enough work.
    fn apply_updates(
        &mut self,
        pending: &[PendingUpdate],
        scratch: &[AssocScratch],
        current: bool,
    ) {
        let Tracker {
            tracks,
            cameras,
            kin_weights,
            kp_weights,
            assoc,
            keypoint,
            stats,
            frame,
            ..
        } = self;
        let frame = *frame;
        let by_track = group_by_track(pending, tracks.len());
        let one = |(t, track): (usize, &mut Track)| -> usize {
            let mut gated = 0;
            for (k, &u) in by_track.order[by_track.start[t]..by_track.start[t + 1]]
                .iter()
                .enumerate()
            {
                let u = &pending[u];
                let camera = &cameras[u.camera];
                let m = &u.assigned;
                if m.shape_jump {
                    track.kin = shape_jump(&track.kin, assoc.shape_jump_std);
                }
                let scored = scratch[u.camera].innovation(m);
                match scored {
                    Some(inn) if current || k == 0 => update_box(track, inn, &u.candidate.z),
                    _ => {
                        if let Some(inn) = box_innovation(&track.kin, camera, kin_weights, assoc) {
                            update_box(track, &inn, &u.candidate.z);
                        }
                    }
                }
                gated += update_keypoints(track, camera, u.candidate.det, kp_weights, keypoint);
                for kp in track.keypoints.iter_mut().filter(|kp| kp.measured) {
                    kp.measured = false;
                    kp.seen_by(u.camera, frame);
                }
            }
            gated
        };
        // Every match but a track's first predicts its box again, and every
        // match updates the keypoints.
        let keypoints = tracks.first().map_or(0, |t| t.keypoints.len());
        let matched = by_track.start.windows(2).filter(|w| w[1] > w[0]).count();
        let again = if current { 0 } else { pending.len() - matched };
        let work = again + pending.len() * keypoints / KEYPOINTS_PER_TRANSFORM;
        stats.keypoints_gated += if work >= parallel_from() {
            tracks.par_iter_mut().enumerate().map(one).sum::<usize>()
        } else {
            tracks.iter_mut().enumerate().map(one).sum::<usize>()
        };
    }

    fn mark_missed(&mut self, detected: &[bool], any_camera_on: bool) {
        for (t, &d) in self.tracks.iter_mut().zip(detected) {
            if d {
                t.misses = 0;
                t.hits += 1;
            } else if any_camera_on {
                t.misses += 1;
            }
        }
    }

    /// Starts a track for every mean-shift group seen by enough cameras and
    /// far enough from existing tracks, refined by the group's boxes.
    fn birth(&mut self, frame: i64, views: &[Option<Vec<Candidate>>], points: &[BirthPoint]) {
        let floors: Vec<Vector2<f64>> = points.iter().map(|p| p.floor).collect();
        for group in mean_shift(&floors, self.params.birth_bandwidth) {
            if distinct_cameras(points, &group) < self.params.birth_min_cameras {
                continue;
            }
            let chosen = one_per_camera(points, &group);
            let Some((kin, keypoints, _)) = self.new_person(&chosen, views) else {
                continue;
            };
            let centre = Vector2::new(kin.mean[CENTRE], kin.mean[CENTRE + 1]);
            // A person appearing where a track was recently lost is that
            // person again: re-identify instead of starting a new identity.
            if let Some(lost) = self.lost_near(centre) {
                let t = &mut self.tracks[lost];
                t.kin = kin;
                t.keypoints = keypoints;
                t.misses = 0;
                t.hits += 1;
                self.stats.tracks_reidentified += 1;
                let id = t.id;
                self.trace_birth(frame, id, centre, &chosen, views, Identity::LostNearby);
                continue;
            }
            let recognised = self.recognised(centre, &chosen, views);
            let identity = if recognised.is_some() {
                self.stats.tracks_reidentified_by_appearance += 1;
                Identity::Appearance
            } else {
                Identity::New
            };
            let (id, mut appearance, born) = match recognised {
                Some(Recognised::Lost(i)) => {
                    // The lost track's record goes; the person goes on under
                    // its identity from the new state.
                    let t = self.tracks.swap_remove(i);
                    (t.id, t.appearance, t.born)
                }
                Some(Recognised::Departed(i)) => {
                    let d = self.archive.swap_remove(i);
                    (d.id, d.appearance, d.born)
                }
                None => {
                    self.next_id += 1;
                    self.stats.tracks_started += 1;
                    (self.next_id - 1, Appearance::default(), frame)
                }
            };
            for p in &chosen {
                if let Some(k) = views[p.camera].as_ref().map(|v| &v[p.candidate]) {
                    appearance.update(p.camera, &k.det.embedding, k.appearance_scale);
                }
            }
            self.trace_birth(frame, id, centre, &chosen, views, identity);
            self.tracks.push(Track {
                id,
                kin,
                keypoints,
                born,
                misses: 0,
                hits: 1,
                appearance,
            });
        }
    }

    /// The state of a person seen by the birth points `chosen` (one per
    /// camera), or `None` when they are not a new person: too few of the
    /// cameras that see the spot agree, or the spot (before or after the
    /// boxes refine it) is an active track's.
    /// Also returns the log-likelihood of its boxes after the first, each
    /// from the state the boxes before it left: how well the cameras agree
    /// on one person (the first box only places the person, which a clutter
    /// box does as well).
    fn new_person(
        &self,
        chosen: &[BirthPoint],
        views: &[Option<Vec<Candidate>>],
    ) -> Option<(Gaussian<KIN_DIM>, Vec<Keypoint>, f64)> {
        let centre = chosen.iter().map(|p| p.floor).sum::<Vector2<f64>>() / chosen.len() as f64;
        let agreeing = chosen.len() as f64;
        if agreeing < self.params.birth_min_fraction * self.seeing(centre, views) as f64
            || self.near_active(centre)
        {
            return None;
        }
        let detections: Vec<(&Camera, &Candidate)> = chosen
            .iter()
            .filter_map(|p| {
                Some((
                    &self.cameras[p.camera],
                    &views[p.camera].as_ref()?[p.candidate],
                ))
            })
            .collect();
        let prior = self.prior.kinematics(centre);
        let (mut kin, mut log_likelihood) = self.fit_birth(prior.clone(), &detections);
        // The multi-hypothesis mode weighs a newborn by how well its boxes
        // agree, so a person who is down must not be scored as a standing
        // one: the shape-change mode's prior competes.
        if self.params.mode == crate::tracker::params::Mode::Multi
            && self.assoc.shape_jump_std > 0.0
        {
            let (k, l) = self.fit_birth(shape_jump(&prior, self.assoc.shape_jump_std), &detections);
            let l = l + self.assoc.shape_jump_prob.ln();
            if l > log_likelihood {
                (kin, log_likelihood) = (k, l);
            }
        }
        // The boxes can move the new track onto an existing one: then the
        // group was that person's leftovers, not a new person.
        if self.near_active(Vector2::new(kin.mean[CENTRE], kin.mean[CENTRE + 1])) {
            return None;
        }
        let keypoints = match &self.skeleton {
            Some(sk) => {
                let dets: Vec<_> = detections.iter().map(|(cam, c)| (*cam, c.det)).collect();
                let mut keypoints = initial_keypoints(sk, &kin.mean, &dets, &self.kp_init);
                // A triangulated joint was measured by every chosen camera
                // that found it.
                let min = self.kp_init.min_score;
                for (j, kp) in keypoints.iter_mut().enumerate().filter(|(_, k)| k.observed) {
                    for p in chosen {
                        let found = views[p.camera]
                            .as_ref()
                            .and_then(|v| v[p.candidate].det.keypoints.get(j))
                            .is_some_and(|k| k[2] >= min && k[2] > 0.0);
                        if found {
                            kp.seen_by(p.camera, self.frame);
                        }
                    }
                }
                keypoints
            }
            None => Vec::new(),
        };
        Some((kin, keypoints, log_likelihood))
    }

    /// Updates the birth prior `kin` with the boxes of `detections` in turn;
    /// returns it and the log-likelihood of the boxes after the first.
    fn fit_birth(
        &self,
        mut kin: Gaussian<KIN_DIM>,
        detections: &[(&Camera, &Candidate)],
    ) -> (Gaussian<KIN_DIM>, f64) {
        let mut log_likelihood = 0.0;
        for (k, (camera, cand)) in detections.iter().enumerate() {
            if let Some(inn) = box_innovation(&kin, camera, &self.kin_weights, &self.assoc) {
                if k > 0 {
                    log_likelihood -= inn.nll(&cand.z);
                }
                crate::tracker::ukf::ukf_update(&mut kin, &inn, &cand.z);
            }
        }
        (kin, log_likelihood)
    }

    /// Cameras that are on and would see a standing person at `floor`
    /// (their centre projects into the image).
    fn seeing(&self, floor: Vector2<f64>, views: &[Option<Vec<Candidate>>]) -> usize {
        let centre = nalgebra::Vector3::new(floor.x, floor.y, self.params.birth_half[2]);
        self.cameras
            .iter()
            .zip(views)
            .filter(|(cam, view)| {
                view.is_some()
                    && cam.project(&centre).is_some_and(|px| {
                        px.x >= 0.0 && px.y >= 0.0 && px.x < cam.width && px.y < cam.height
                    })
            })
            .count()
    }

    fn floor_distance(t: &Track, floor: Vector2<f64>) -> f64 {
        let c = t.kin.centre();
        (Vector2::new(c.x, c.y) - floor).norm()
    }

    fn near_active(&self, floor: Vector2<f64>) -> bool {
        self.tracks
            .iter()
            .any(|t| t.is_active() && Self::floor_distance(t, floor) < self.params.birth_exclusion)
    }

    /// The tentative track that best explains a birth at `floor`: within its
    /// re-identification radius, which grows with the time it has been lost
    /// (its person kept walking while the track stood still), and closest
    /// relative to that radius.
    fn lost_near(&self, floor: Vector2<f64>) -> Option<usize> {
        let dt = 1.0 / self.params.fps;
        self.tracks
            .iter()
            .enumerate()
            .filter(|(_, t)| !t.is_active())
            .map(|(i, t)| {
                let radius =
                    self.params.reid_radius + self.params.reid_speed * dt * t.misses as f64;
                (i, Self::floor_distance(t, floor) / radius)
            })
            .filter(|&(_, ratio)| ratio < 1.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The lost or departed track whose appearance the birth boxes `chosen`
    /// show, if one is more likely than a new person and than all the others
    /// together (posterior above 1/2, a uniform prior over "new" and every
    /// candidate). Candidates are the tracks lost for at most `reid_seconds`
    /// that could have walked to `floor` since: within `reid_radius` plus
    /// `reid_max_speed` times the time since they were last seen.
    fn recognised(
        &self,
        floor: Vector2<f64>,
        chosen: &[BirthPoint],
        views: &[Option<Vec<Candidate>>],
    ) -> Option<Recognised> {
        if !self.appearance.informative() {
            return None;
        }
        let reachable = |at: Vector2<f64>, last_seen: i64| {
            let seconds = (self.frame - last_seen) as f64 / self.params.fps;
            (at - floor).norm() <= self.params.reid_radius + self.params.reid_max_speed * seconds
        };
        let evidence = |a: &Appearance| -> f64 {
            chosen
                .iter()
                .filter_map(|p| {
                    let k = &views[p.camera].as_ref()?[p.candidate];
                    let r = a.reference(p.camera)?;
                    cosine_distance(r, &k.det.embedding, k.appearance_scale)
                })
                .map(|d| self.appearance.log_ratio(d))
                .sum()
        };
        let lost = self.tracks.iter().enumerate().filter_map(|(i, t)| {
            let c = t.kin.centre();
            let seen = self.frame - t.misses as i64;
            (!t.is_active() && !t.appearance.is_empty() && reachable(Vector2::new(c.x, c.y), seen))
                .then(|| (Recognised::Lost(i), evidence(&t.appearance)))
        });
        let departed = (self.archive.iter().enumerate())
            .filter(|(_, d)| reachable(d.floor, d.last_seen))
            .map(|(i, d)| (Recognised::Departed(i), evidence(&d.appearance)));
        let scored: Vec<(Recognised, f64)> = lost.chain(departed).collect();
        let total: f64 = scored.iter().map(|(_, l)| l.exp()).sum();
        let (best, l) = scored.into_iter().max_by(|a, b| a.1.total_cmp(&b.1))?;
        // e^l > 1 + (sum of the others' e^l).
        (2.0 * l.exp() > 1.0 + total).then_some(best)
    }

    /// The estimates of this frame: active tracks, and with keypoints only
    /// those with enough triangulated joints ([`enough_joints`]), their
    /// joints as [`output_joints`] gives them; sorted by id.
    fn estimates(&self) -> Vec<TrackEstimate> {
        self.estimates_of(&self.tracks)
    }

    /// [`Tracker::estimates`] of `tracks` (the pool, or a copy of it
    /// predicted to another time).
    fn estimates_of(&self, tracks: &[Track]) -> Vec<TrackEstimate> {
        let mut out: Vec<TrackEstimate> =
            tracks.iter().filter_map(|t| self.estimate_of(t)).collect();
        out.sort_by_key(|e| e.id);
        out
    }

    /// The estimate of one track this frame: an active track, and with
    /// keypoints one with enough triangulated joints.
    fn estimate_of(&self, t: &Track) -> Option<TrackEstimate> {
        if !t.is_active() {
            return None;
        }
        let keypoints = output_joints(t, self.support_since(), self.params.joint_min_cameras);
        if !enough_joints(&keypoints, self.params.pose_min_joints(keypoints.len())) {
            return None;
        }
        let (c, h) = (t.kin.centre(), t.kin.half_axes());
        let (v, p) = (t.kin.velocity(), &t.kin.cov);
        Some(TrackEstimate {
            id: t.id,
            centre: [c.x, c.y, c.z],
            half: [h.x, h.y, h.z],
            keypoints,
            velocity: [v.x, v.y, v.z],
            centre_std: [0, 1, 2].map(|i| p[(i, i)].max(0.0).sqrt()),
        })
    }
}

/// Forgets the archived tracks last seen before frame `oldest` and files
/// those of `tracks` missed more than `max_misses` times (with an
/// appearance) as of frame `now`.
fn archive_lost<'a>(
    archive: &mut Vec<Departed>,
    oldest: i64,
    now: i64,
    max_misses: usize,
    tracks: impl IntoIterator<Item = &'a Track>,
) {
    archive.retain(|d| d.last_seen >= oldest);
    for t in tracks {
        if t.misses > max_misses && !t.appearance.is_empty() {
            let c = t.kin.centre();
            archive.push(Departed {
                id: t.id,
                born: t.born,
                floor: Vector2::new(c.x, c.y),
                last_seen: now - t.misses as i64,
                appearance: t.appearance.clone(),
            });
        }
    }
}
