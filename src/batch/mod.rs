//! The batch pass: what a run over a whole recording can do that an online
//! tracker cannot, because it knows every frame's future.
//!
//! It works on a [`TrackHistory`] (per identity and frame, the filtered
//! Gaussians and what the online output wrote) and returns the estimates
//! to write, frame by frame, in the online output's format:
//!
//! 1. [`smooth`]: a Rauch-Tung-Striebel pass back over each track, centre,
//!    shape and every joint, with the filter's own covariances and motion
//!    model.
//! 2. [`stitch`]: fragments of one person joined by one global assignment
//!    (motion over the gap, appearance when there are embeddings).
//! 3. Gaps: frames inside one identity's output that the online output did
//!    not write (a person missed by every camera, or the pose rule
//!    withholding a frame), and the frames between joined fragments, up to
//!    `gap_ticks` long and no longer than the written runs on both sides,
//!    are written from the smoother; between two fragments the smoother
//!    bridges from one's end to the other's start.
//! 4. [`bones`]: each person's bone lengths as a soft constraint on every
//!    pose, and joints the online output withheld written where the
//!    smoothed neighbours and the bones place them within `fill_std`;
//!    [`shape`]: each person's size held in every frame.
//!
//! Honest flags: a joint the online output did not triangulate in that
//! frame is written with `observed` 0, and every joint of a frame the
//! online output did not write (a filled frame) too.
//!
//! The pass sees only the record, never the tracker: any association mode
//! that fills a [`TrackHistory`] gets the same pass.

pub mod bones;
pub mod history;
pub mod shape;
pub mod smooth;
pub mod stitch;

pub use history::{Sample, Slot, TrackHistory, TrackRecord};

use crate::model::frame::TrackEstimate;
use crate::tracker::motion::{shape_jump, MotionModel};
use crate::tracker::state::{Gaussian, KIN_DIM, KP_DIM};
use bones::{Bone, Tree};
use nalgebra::{Matrix3, Vector3};
use rayon::prelude::*;
use smooth::Linear;
use std::collections::BTreeMap;

/// What the batch pass does, and its constants.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchParams {
    /// Smooth every pose's joints (else: the filtered states).
    pub smooth: bool,
    /// Smooth every box too: centre, velocity, shape.
    pub smooth_boxes: bool,
    /// Hold each person's bone lengths in every pose.
    pub bones: bool,
    /// Hold each person's size (the median half-axes) in every frame.
    pub keep_size: bool,
    /// Write every box with a square footprint: both horizontal half-axes
    /// the geometric mean of the two.
    pub square_footprint: bool,
    /// Write joints the online output withheld where they are placed
    /// within `fill_std`.
    pub fill_joints: bool,
    /// Write the frames of gaps inside one identity (and between joined
    /// fragments), up to `gap_ticks` long.
    pub fill_gaps: bool,
    /// Join fragments of one person.
    pub stitch: bool,
    /// Longest gap written, in frames.
    pub gap_ticks: u64,
    /// Longest time between two fragments joined, in frames.
    pub stitch_ticks: u64,
    /// How much the distance of two keypoints of one bone changes as a
    /// person moves (m).
    pub bone_std: f64,
    /// Largest posterior std (m) of a joint written though the online
    /// output withheld it.
    pub fill_std: f64,
    /// How much a walking person's half-axes truly change (log units).
    pub size_std: f64,
}

impl BatchParams {
    /// Whether the pass changes anything at all.
    pub fn any(&self) -> bool {
        self.smooth
            || self.smooth_boxes
            || self.bones
            || self.keep_size
            || self.square_footprint
            || self.fill_joints
            || self.fill_gaps
            || self.stitch
    }
}

/// The models the pass needs from the tracker: its motion, and the
/// skeleton's limbs.
#[derive(Debug, Clone)]
pub struct Models {
    /// The kinematic block's transition.
    pub kin: Linear<KIN_DIM>,
    /// A joint's transition.
    pub joint: Linear<KP_DIM>,
    /// The skeleton's limbs as a tree (`None`: boxes only).
    pub tree: Option<Tree>,
    /// The std of the tracker's shape-change mode
    /// (`tracker.shape_jump_std`; 0: none).
    pub shape_jump_std: f64,
}

impl Models {
    /// The models of a tracker that predicts with `motion` (one frame
    /// period), whose shape-change mode has std `shape_jump_std` (0: none),
    /// and that tracks the joints of a skeleton with `limbs` (`None`: boxes
    /// only).
    pub fn new(
        motion: &MotionModel,
        shape_jump_std: f64,
        skeleton: Option<(usize, &[(usize, usize)])>,
    ) -> Models {
        let (f, q) = motion.kin_transition();
        let (fj, qj) = motion.keypoint_transition();
        Models {
            kin: Linear::new(f, q),
            joint: Linear::new(fj, qj),
            tree: skeleton.map(|(joints, limbs)| Tree::new(joints, limbs)),
            shape_jump_std,
        }
    }
}

/// What the pass did, for the run's summary.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct BatchSummary {
    /// Fragments joined to an earlier fragment of the same person.
    pub joins: usize,
    /// Rows written for frames the online output did not write (gaps).
    pub gap_rows: usize,
    /// Joints written that the online output withheld.
    pub filled_joints: usize,
    /// Frames across which a track was not smoothed because the tracker
    /// replaced its state there (summed over the state's blocks).
    pub smoothing_breaks: usize,
    /// Seconds the pass took.
    pub seconds: f64,
}

/// The estimates of every frame that has any, by tick, sorted by id.
pub type Estimates = BTreeMap<u64, Vec<TrackEstimate>>;

/// The states of consecutive ticks, block by block: the kinematics, and
/// each joint's column (a smoother runs down one block at a time).
struct States {
    kin: Vec<Gaussian<KIN_DIM>>,
    /// `[joint][tick]`.
    joints: Vec<Vec<Gaussian<KP_DIM>>>,
}

/// One identity's run of consecutive ticks, from its first to its last
/// written sample, smoothed.
struct Piece<'a> {
    id: u64,
    record: &'a TrackRecord,
    samples: &'a [Sample],
    states: States,
    breaks: usize,
}

impl Piece<'_> {
    fn first_tick(&self) -> u64 {
        self.samples[0].tick
    }
    fn last_tick(&self) -> u64 {
        self.samples[self.samples.len() - 1].tick
    }
}

/// The runs of consecutive ticks of `r`, each trimmed to its first and last
/// emitted sample (runs never emitted are dropped).
fn runs(r: &TrackRecord) -> Vec<&[Sample]> {
    let mut out = Vec::new();
    let mut start = 0;
    for k in 1..=r.samples.len() {
        if k == r.samples.len() || r.samples[k].tick != r.samples[k - 1].tick + 1 {
            let run = &r.samples[start..k];
            if let (Some(a), Some(b)) = (
                run.iter().position(|s| s.emitted),
                run.iter().rposition(|s| s.emitted),
            ) {
                out.push(&run[a..=b]);
            }
            start = k;
        }
    }
    out
}

/// Smooths one run: its joints with `p.smooth`, its boxes with
/// `p.smooth_boxes` (else it copies their filtered states).
fn piece<'a>(
    record: &'a TrackRecord,
    samples: &'a [Sample],
    p: &BatchParams,
    m: &Models,
) -> Piece<'a> {
    let mut states = States {
        kin: samples.iter().map(|s| s.kin.clone()).collect(),
        joints: (0..samples[0].joints.len())
            .map(|j| samples.iter().map(|s| s.joints[j].clone()).collect())
            .collect(),
    };
    let mut breaks = 0;
    if p.smooth_boxes {
        let jump = |g: &Gaussian<KIN_DIM>| shape_jump(g, m.shape_jump_std);
        let jump: Option<smooth::Jump<KIN_DIM>> = (m.shape_jump_std > 0.0).then_some(&jump);
        breaks += smooth::rts_in_place(&mut states.kin, &m.kin, jump);
    }
    if p.smooth {
        // The joints are independent: on a pose track they are most of the
        // pass, and a run has few tracks to spread over the cores.
        breaks += states
            .joints
            .par_chunks_mut(smooth::LANES)
            .map(|group| smooth::rts_columns(group, &m.joint))
            .sum::<usize>();
    }
    Piece {
        id: record.id,
        record,
        samples,
        states,
        breaks,
    }
}

/// One row to write: the `k`-th state of `states`, and per joint its
/// support in the online output (`None` also for every joint of a bridge).
struct Row<'a> {
    tick: u64,
    states: &'a States,
    k: usize,
    support: &'a [Option<bool>],
    /// Whether the online output wrote this frame.
    emitted: bool,
}

impl Row<'_> {
    fn kin(&self) -> &Gaussian<KIN_DIM> {
        &self.states.kin[self.k]
    }
    fn joint(&self, j: usize) -> &Gaussian<KP_DIM> {
        &self.states.joints[j][self.k]
    }
    fn joint_count(&self) -> usize {
        self.states.joints.len()
    }
}

/// One identity's output: its rows by tick, the gap rows among them and
/// the joints filled.
type Emitted = (Vec<(u64, TrackEstimate)>, usize, usize);

/// The joints of a row as [`TrackEstimate::keypoints`] holds them.
type Joints = Vec<Option<([f64; 3], bool)>>;

/// Runs the batch pass over `history`.
pub fn run(history: &TrackHistory, p: &BatchParams, m: &Models) -> (Estimates, BatchSummary) {
    let start = std::time::Instant::now();
    let runs: Vec<(&TrackRecord, &[Sample])> = history
        .records()
        .iter()
        .flat_map(|r| runs(r).into_iter().map(move |s| (r, s)))
        .collect();
    let pieces: Vec<Piece> = runs.par_iter().map(|&(r, s)| piece(r, s, p, m)).collect();
    let mut summary = BatchSummary {
        smoothing_breaks: pieces.iter().map(|q| q.breaks).sum(),
        ..BatchSummary::default()
    };
    let chains = chains(&pieces, p, m, &mut summary);
    let outputs: Vec<Emitted> = chains
        .par_iter()
        .map(|chain| emit(chain, &pieces, p, m))
        .collect();
    let mut frames = Estimates::new();
    for (rows, gaps, filled) in outputs {
        summary.gap_rows += gaps;
        summary.filled_joints += filled;
        for (tick, e) in rows {
            frames.entry(tick).or_default().push(e);
        }
    }
    for v in frames.values_mut() {
        v.sort_by_key(|e| e.id);
    }
    summary.seconds = start.elapsed().as_secs_f64();
    (frames, summary)
}

/// The pieces of each output identity, in tick order: one identity's
/// pieces, and with `stitch` those of identities joined to it.
fn chains(
    pieces: &[Piece],
    p: &BatchParams,
    m: &Models,
    summary: &mut BatchSummary,
) -> Vec<Vec<usize>> {
    let mut by_id: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, q) in pieces.iter().enumerate() {
        by_id.entry(q.id).or_default().push(i);
    }
    let mut chains: Vec<Vec<usize>> = by_id.into_values().collect();
    // Pieces of one identity interleave with no other of its pieces: they
    // came from one record in tick order.
    if !p.stitch || chains.len() < 2 {
        return chains;
    }
    let end = |i: usize, first: bool| {
        let q = &pieces[i];
        let k = if first { 0 } else { q.samples.len() - 1 };
        let tick = q.samples[k].tick;
        stitch::End {
            tick,
            kin: q.states.kin[k].clone(),
            look: q.record.look_at(tick).to_vec(),
        }
    };
    let fragments: Vec<stitch::Fragment> = chains
        .iter()
        .map(|c| stitch::Fragment {
            first: end(c[0], true),
            last: end(c[c.len() - 1], false),
        })
        .collect();
    let joins = stitch::joins(&fragments, &m.kin, p.stitch_ticks);
    summary.joins = joins.len();
    let mut next = vec![None; chains.len()];
    let mut joined = vec![false; chains.len()];
    for &(a, b) in &joins {
        next[a] = Some(b);
        joined[b] = true;
    }
    let mut out = Vec::new();
    for head in (0..chains.len()).filter(|&c| !joined[c]) {
        let mut chain = Vec::new();
        let mut c = Some(head);
        while let Some(k) = c {
            chain.extend_from_slice(&chains[k]);
            c = next[k];
        }
        out.push(chain);
    }
    chains = out;
    chains
}

/// The rows of one chain, as `(tick, estimate)`, with the number of gap
/// rows and of filled joints.
fn emit(chain: &[usize], pieces: &[Piece], p: &BatchParams, m: &Models) -> Emitted {
    let id = pieces[chain[0]].id;
    // Bridges between consecutive pieces: the states of the gap's ticks.
    let mut bridges: Vec<Option<States>> = Vec::new();
    for w in chain.windows(2) {
        let (a, b) = (&pieces[w[0]], &pieces[w[1]]);
        let gap = b.first_tick().saturating_sub(a.last_tick() + 1);
        let written = |s: &mut dyn Iterator<Item = &Sample>| s.take_while(|s| s.emitted).count();
        let supported = written(&mut a.samples.iter().rev()).min(written(&mut b.samples.iter()));
        bridges.push(
            (p.fill_gaps && gap > 0 && gap <= p.gap_ticks && supported as u64 >= gap)
                .then(|| bridge(a, b, gap as usize, m))
                .flatten(),
        );
    }
    let none: Vec<Option<bool>> = vec![None; pieces[chain[0]].states.joints.len()];
    let mut rows: Vec<Row> = Vec::new();
    for (k, &i) in chain.iter().enumerate() {
        let q = &pieces[i];
        if let Some(Some(b)) = k.checked_sub(1).map(|k| &bridges[k]) {
            let start = pieces[chain[k - 1]].last_tick() + 1;
            rows.extend((0..b.kin.len()).map(|g| Row {
                tick: start + g as u64,
                states: b,
                k: g,
                support: &none,
                emitted: false,
            }));
        }
        let mut s = 0;
        while s < q.samples.len() {
            if q.samples[s].emitted {
                rows.push(q_row(q, s));
                s += 1;
                continue;
            }
            // A run of frames the online output did not write; pieces end
            // on written frames, so it lies inside the piece.
            let e = (s..q.samples.len())
                .find(|&e| q.samples[e].emitted)
                .unwrap_or(q.samples.len());
            if p.fill_gaps && (e - s) as u64 <= p.gap_ticks {
                rows.extend((s..e).map(|k| q_row(q, k)));
            }
            s = e;
        }
    }
    keep_supported_gaps(&mut rows);
    let bones = match (&m.tree, p.bones) {
        (Some(tree), true) => Some((tree, person_bones(tree, &rows, p.bone_std))),
        _ => None,
    };
    let size = p
        .keep_size
        .then(|| shape::median_shape(rows.iter().filter(|r| r.emitted).map(|r| r.kin())))
        .flatten();
    let gaps = rows.iter().filter(|r| !r.emitted).count();
    let joints = joints_of(&rows, bones.as_ref().map(|(t, b)| (*t, b.as_slice())), p);
    let done: Vec<((u64, TrackEstimate), usize)> = rows
        .iter()
        .zip(joints)
        .map(|(r, (keypoints, filled))| {
            let mut e = match &size {
                Some(m) => estimate(id, &shape::keep_size(r.kin(), m, p.size_std), keypoints),
                None => estimate(id, r.kin(), keypoints),
            };
            if p.square_footprint {
                shape::square_footprint(&mut e.half);
            }
            ((r.tick, e), filled)
        })
        .collect();
    let filled = done.iter().map(|(_, f)| f).sum();
    (done.into_iter().map(|(e, _)| e).collect(), gaps, filled)
}

/// Drops the gaps (runs of rows the online output did not write) that the
/// rows around them do not support: a gap stays only when the identity was
/// written, right before it and right after it, for at least as many
/// frames in a row as the gap is long. A person missed for a frame or two
/// inside a steady track is filled; a track written one frame in five (a
/// ghost on a shelf, a track lingering after its person left) is not
/// padded out into a steady one.
fn keep_supported_gaps(rows: &mut Vec<Row>) {
    let n = rows.len();
    let contiguous = |a: usize, b: usize| rows[b].tick == rows[a].tick + 1;
    let mut keep = vec![true; n];
    let mut s = 0;
    while s < n {
        if rows[s].emitted {
            s += 1;
            continue;
        }
        let mut e = s + 1;
        while e < n && !rows[e].emitted && contiguous(e - 1, e) {
            e += 1;
        }
        let gap = e - s;
        let mut before = 0;
        while before < s && rows[s - 1 - before].emitted && contiguous(s - 1 - before, s - before) {
            before += 1;
        }
        let mut after = 0;
        while e + after < n && rows[e + after].emitted && contiguous(e + after - 1, e + after) {
            after += 1;
        }
        if before < gap || after < gap {
            keep[s..e].iter_mut().for_each(|k| *k = false);
        }
        s = e;
    }
    let mut k = keep.into_iter();
    rows.retain(|_| k.next().unwrap_or(true));
}

fn q_row<'a>(q: &'a Piece, k: usize) -> Row<'a> {
    let s = &q.samples[k];
    Row {
        tick: s.tick,
        states: &q.states,
        k,
        support: &s.support,
        emitted: s.emitted,
    }
}

/// The states of the `gap` frames between piece `a`'s end and piece `b`'s
/// start ([`smooth::bridge`] of the kinematics and of every joint); `None`
/// when a bridge fails.
fn bridge(a: &Piece, b: &Piece, gap: usize, m: &Models) -> Option<States> {
    let (x, y) = (&a.states, &b.states);
    let last = x.kin.len() - 1;
    let kin = smooth::bridge(&x.kin[last], &y.kin[0], gap, &m.kin)?;
    let joints = x
        .joints
        .iter()
        .zip(&y.joints)
        .map(|(ja, jb)| smooth::bridge(&ja[last], &jb[0], gap, &m.joint))
        .collect::<Option<Vec<_>>>()?;
    Some(States { kin, joints })
}

/// The person's bones over `rows`: per joint of `tree`, its bone to its
/// parent from the frames where the online output triangulated both.
fn person_bones(tree: &Tree, rows: &[Row], bone_std: f64) -> Vec<Bone> {
    let n = tree.parent.len();
    let mut lengths = vec![Vec::new(); n];
    for r in rows.iter().filter(|r| r.emitted && r.joint_count() == n) {
        for (j, parent) in tree.parent.iter().enumerate() {
            let Some(p) = *parent else { continue };
            if r.support[j] == Some(true) && r.support[p] == Some(true) {
                lengths[j].push((position(r.joint(j)) - position(r.joint(p))).norm());
            }
        }
    }
    bones::bones(tree, &mut lengths, bone_std)
}

fn position(g: &Gaussian<KP_DIM>) -> Vector3<f64> {
    g.mean.fixed_rows::<3>(0).into_owned()
}

fn position_cov(g: &Gaussian<KP_DIM>) -> Matrix3<f64> {
    g.cov.fixed_view::<3, 3>(0, 0).into_owned()
}

/// The joints of each row as written, and how many of them the online
/// output had withheld.
fn joints_of(
    rows: &[Row],
    bones: Option<(&Tree, &[Bone])>,
    p: &BatchParams,
) -> Vec<(Joints, usize)> {
    let mut poses: Vec<bones::Pose> = rows
        .iter()
        .map(|r| bones::Pose {
            means: (0..r.joint_count()).map(|j| position(r.joint(j))).collect(),
            covs: (0..r.joint_count())
                .map(|j| position_cov(r.joint(j)))
                .collect(),
            // The marginals decide only whether a withheld joint is written.
            marginals: p.fill_joints
                && (0..r.joint_count()).any(|j| r.support.get(j).copied().flatten().is_none()),
        })
        .collect();
    if let Some((tree, b)) = bones {
        // Rows of one length (a person's pose) side by side.
        let mut k = 0;
        while k < poses.len() {
            let n = poses[k].means.len();
            let e = (k..poses.len())
                .find(|&e| poses[e].means.len() != n)
                .unwrap_or(poses.len());
            if tree.parent.len() == n {
                bones::constrain_poses(tree, b, &mut poses[k..e]);
            }
            k = e;
        }
    }
    rows.iter()
        .zip(poses)
        .map(|(r, pose)| {
            let mut filled = 0;
            let joints = pose
                .means
                .iter()
                .zip(&pose.covs)
                .enumerate()
                .map(|(j, (x, cov))| {
                    let support = r.support.get(j).copied().flatten();
                    let at = [x.x, x.y, x.z];
                    match support {
                        // A filled frame is not observed.
                        Some(triangulated) => Some((at, triangulated && r.emitted)),
                        None if p.fill_joints && bones::largest_std(cov) <= p.fill_std => {
                            filled += 1;
                            Some((at, false))
                        }
                        None => None,
                    }
                })
                .collect();
            (joints, filled)
        })
        .collect()
}

/// A row's estimate, as the online output builds it.
fn estimate(id: u64, kin: &Gaussian<KIN_DIM>, keypoints: Joints) -> TrackEstimate {
    let (c, h, v) = (kin.centre(), kin.half_axes(), kin.velocity());
    TrackEstimate {
        id,
        centre: [c.x, c.y, c.z],
        half: [h.x, h.y, h.z],
        keypoints,
        velocity: [v.x, v.y, v.z],
        centre_std: [0, 1, 2].map(|i| kin.cov[(i, i)].max(0.0).sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::motion::MotionNoise;
    use crate::tracker::state::{
        KinMatrix, KinVector, KpMatrix, KpVector, CENTRE, SHAPE, VELOCITY,
    };

    fn models() -> Models {
        let noise = MotionNoise {
            accel_xy: 2.4,
            accel_z: 0.5,
            shape: 0.2,
            accel_keypoint: 20.0,
            velocity_decay: 1.0,
        };
        Models::new(&MotionModel::new(&noise, 0.04), 0.5, Some((2, &[(0, 1)])))
    }

    fn params() -> BatchParams {
        BatchParams {
            smooth: true,
            smooth_boxes: true,
            bones: true,
            keep_size: true,
            square_footprint: true,
            fill_joints: true,
            fill_gaps: true,
            stitch: true,
            gap_ticks: 10,
            stitch_ticks: 50,
            bone_std: 0.02,
            fill_std: 0.05,
            size_std: 0.05,
        }
    }

    /// A person walking along x at 1 m/s (25 frames/s), as a filter that
    /// had converged would hold it; two joints 0.3 m apart, both
    /// triangulated when `emitted`.
    fn sample(tick: u64, x0: f64, emitted: bool) -> Sample {
        let x = x0 + 0.04 * tick as f64;
        let mut mean = KinVector::zeros();
        mean[CENTRE] = x;
        mean[CENTRE + 2] = 0.9;
        mean[VELOCITY] = 1.0;
        mean[SHAPE + 2] = 0.9f64.ln();
        let kin = Gaussian {
            mean,
            cov: KinMatrix::identity() * if emitted { 0.001 } else { 0.01 },
        };
        let joint = |z: f64| Gaussian {
            mean: KpVector::new(x, 0.0, z, 1.0, 0.0, 0.0),
            cov: KpMatrix::identity() * 1e-4,
        };
        Sample {
            tick,
            kin,
            joints: vec![joint(1.5), joint(1.2)],
            support: vec![emitted.then_some(true); 2],
            detected: emitted,
            emitted,
        }
    }

    fn history(tracks: &[(u64, f64, &str)]) -> TrackHistory {
        // Each track: id, start x, and per tick '#' written, '.' not
        // written, ' ' absent.
        let ticks = tracks.iter().map(|t| t.2.len()).max().unwrap_or(0);
        let mut h = TrackHistory::new();
        for tick in 0..ticks {
            h.begin_frame(100 + tick as i64);
            for &(id, x0, pattern) in tracks {
                match pattern.as_bytes().get(tick) {
                    Some(b'#') => h.push(id, sample(tick as u64, x0, true), &[]),
                    Some(b'.') => h.push(id, sample(tick as u64, x0, false), &[]),
                    _ => {}
                }
            }
        }
        h
    }

    /// Ticks written per id.
    fn written(e: &Estimates) -> BTreeMap<u64, Vec<u64>> {
        let mut out: BTreeMap<u64, Vec<u64>> = BTreeMap::new();
        for (&t, v) in e {
            for est in v {
                out.entry(est.id).or_default().push(t);
            }
        }
        out
    }

    #[test]
    fn a_short_gap_inside_a_steady_track_is_filled_and_not_observed() {
        let h = history(&[(1, 0.0, "######..######")]);
        let (e, s) = run(&h, &params(), &models());
        assert_eq!(written(&e)[&1], (0..14).collect::<Vec<_>>());
        assert_eq!(s.gap_rows, 2);
        // The filled frames' joints are placed, and not observed.
        for t in [6, 7] {
            let j = &e[&t][0].keypoints;
            assert!(j.iter().all(|j| matches!(j, Some((_, false)))), "{j:?}");
            // Walking on at 1 m/s: x = 0.04 t.
            assert!((e[&t][0].centre[0] - 0.04 * t as f64).abs() < 0.01);
        }
        assert!(matches!(e[&5][0].keypoints[0], Some((_, true))));
    }

    #[test]
    fn a_track_written_one_frame_in_four_is_not_padded() {
        let h = history(&[(1, 0.0, "#...#...#...#")]);
        let (e, s) = run(&h, &params(), &models());
        assert_eq!(written(&e)[&1], vec![0, 4, 8, 12]);
        assert_eq!(s.gap_rows, 0);
        // Too long a gap for gap_ticks is not filled either.
        let long = format!("{}{}{}", "#".repeat(20), ".".repeat(11), "#".repeat(20));
        let (e, _) = run(&history(&[(1, 0.0, &long)]), &params(), &models());
        assert_eq!(written(&e)[&1].len(), 40);
    }

    #[test]
    fn every_part_off_writes_the_online_rows() {
        let h = history(&[(1, 0.0, "####..####"), (2, 3.0, "  ########")]);
        let off = BatchParams {
            smooth: false,
            smooth_boxes: false,
            bones: false,
            keep_size: false,
            square_footprint: false,
            fill_joints: false,
            fill_gaps: false,
            stitch: false,
            ..params()
        };
        let (e, s) = run(&h, &off, &models());
        assert_eq!(
            s,
            BatchSummary {
                seconds: s.seconds,
                ..Default::default()
            }
        );
        for r in h.records() {
            for smp in r.samples.iter().filter(|s| s.emitted) {
                let est = e[&smp.tick].iter().find(|x| x.id == r.id).unwrap();
                assert_eq!(est.centre[0], smp.kin.mean[CENTRE]);
                assert_eq!(
                    est.keypoints[1],
                    Some(([smp.joints[1].mean[0], 0.0, 1.2], true))
                );
            }
        }
        assert_eq!(written(&e)[&1], vec![0, 1, 2, 3, 6, 7, 8, 9]);
    }

    #[test]
    fn a_fragment_continuing_anothers_walk_is_joined_and_its_gap_filled() {
        // Track 1 walks from x = 0 and is lost after tick 11; track 2
        // takes the walk up at tick 14 where track 1 would be; track 3
        // stands 4 m away all along.
        let h = history(&[
            (1, 0.0, "############"),
            (2, 0.0, "              ############"),
            (3, 4.0, "##########################"),
        ]);
        let (e, s) = run(&h, &params(), &models());
        assert_eq!(s.joins, 1);
        let w = written(&e);
        assert_eq!(w.keys().copied().collect::<Vec<_>>(), vec![1, 3]);
        assert_eq!(w[&1], (0..26).collect::<Vec<_>>());
        assert_eq!(s.gap_rows, 2);
        let no_stitch = BatchParams {
            stitch: false,
            ..params()
        };
        assert_eq!(run(&h, &no_stitch, &models()).1.joins, 0);
    }
}
