//! The multi-hypothesis association (`[tracker] mode = "multi"`): a
//! labelled multi-object posterior kept as weighted hypotheses, in the
//! spirit of the multi-sensor GLMB filter.
//!
//! Each cluster of interacting tracks ([`hypothesis`]) keeps weighted
//! hypotheses; each hypothesis is a set of track entries (a track's state
//! under one history of associations). Per frame and hypothesis, joint
//! assignments of every track to at most one detection per camera, or to a
//! miss, or to death, are drawn by Gibbs sampling ([`gibbs`]) from the
//! occlusion-aware per-camera weights; each distinct draw is weighed with
//! the joint likelihood of each track's boxes across the cameras
//! ([`joint`]), so that boxes that disagree in 3D lose weight. The children
//! are pruned to a budget; births come from detections that the hypotheses
//! leave unexplained; estimates come from each cluster's best hypothesis,
//! `lag` frames late when the caller allows hindsight.
//!
//! The per-frame loop that calls these pieces is
//! `Tracker::step_multi` (`src/tracker/step/multi.rs`).

pub mod gibbs;
pub mod hypothesis;
pub mod joint;

use crate::model::frame::TrackEstimate;
use crate::numeric::hash::fx_hash;
use crate::tracker::associate::{corners, covered_share};
use crate::tracker::measurement::BoxVector;
use crate::tracker::state::Track;
use hypothesis::Labelled;
use std::sync::Arc;

/// One track's state under one history of associations.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The track (its `id` is the label).
    pub track: Track,
    /// The last frames, oldest first, at most `lag + 1`.
    pub recent: Vec<Past>,
    /// The frame in which the track died, for an entry that only carries
    /// its recent estimates to the lagged output.
    pub died: Option<i64>,
    /// Whether it died as another track's duplicate (else it was lost).
    pub duplicate: bool,
    /// Hashes of its picks in the last frames, oldest first: entries of one
    /// label with the same recent associations stand for the same present
    /// (see [`hypothesis::Cluster::merge_equivalent`]).
    pub history: Vec<u64>,
}

impl Labelled for Entry {
    fn label(&self) -> u64 {
        self.track.id
    }
}

impl Entry {
    /// The key under which hypotheses are merged: the label, and its recent
    /// associations (all dead entries of a label alike).
    pub fn key(&self) -> u64 {
        merge_key(self.track.id, self.alive(), &self.history)
    }

    /// Whether the track is alive in the hypotheses that hold this entry.
    pub fn alive(&self) -> bool {
        self.died.is_none()
    }

    /// Appends this frame's estimate and, when `state` is given, a copy of
    /// the track's state; keeps the last `lag + 1`.
    pub fn record(&mut self, estimate: Option<TrackEstimate>, state: Option<Track>, lag: usize) {
        self.recent.push(Past {
            estimate: estimate.map(Arc::new),
            state: state.map(Arc::new),
        });
        let excess = self.recent.len().saturating_sub(lag + 1);
        self.recent.drain(..excess);
    }

    /// The frame of `back` frames ago (0: this frame's).
    fn past(&self, back: usize) -> Option<&Past> {
        let n = self.recent.len();
        (back < n).then(|| &self.recent[n - 1 - back])
    }

    /// The estimate of `back` frames ago (0: this frame's).
    pub fn estimate(&self, back: usize) -> Option<&TrackEstimate> {
        self.past(back)?.estimate.as_deref()
    }

    /// The state of `back` frames ago, if it was kept.
    pub fn state(&self, back: usize) -> Option<&Track> {
        self.past(back)?.state.as_deref()
    }
}

/// One frame of an entry's past, held for the lagged output.
#[derive(Debug, Clone, Default)]
pub struct Past {
    /// Its estimate (`None`: the track was not output in that frame).
    pub estimate: Option<Arc<TrackEstimate>>,
    /// Its state after that frame, kept only when the caller asks for the
    /// lagged frames' states (a batch pass records them).
    pub state: Option<Arc<Track>>,
}

/// The merge key of an entry of `label` with pick history `history` (see
/// [`Entry::key`]).
pub fn merge_key(label: u64, alive: bool, history: &[u64]) -> u64 {
    if alive {
        fx_hash(&(label, history))
    } else {
        fx_hash(&(label, u64::MAX))
    }
}

/// `history` with the hash of this frame's `picks` appended, keeping the
/// last `frames`.
pub fn remembered(history: &[u64], picks: &[u32], frames: usize) -> Vec<u64> {
    let mut out = history.to_vec();
    out.push(fx_hash(picks));
    let excess = out.len().saturating_sub(frames);
    out.drain(..excess);
    out
}

/// A predicted box in one camera, for the occlusion model: corners and the
/// depth of the track's centre.
pub type Occluder = ([f64; 4], f64);

/// The occluder of a predicted mean box.
pub fn occluder(mean_box: &(BoxVector, f64)) -> Occluder {
    (corners(&mean_box.0), mean_box.1)
}

/// The largest share of `target`'s box covered by one of `occluders` nearer
/// the camera than it.
pub fn coverage<'a>(target: &Occluder, occluders: impl Iterator<Item = &'a Occluder>) -> f64 {
    occluders
        .filter(|(_, d)| *d < target.1)
        .map(|(b, _)| covered_share(&target.0, b))
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coverage_counts_only_nearer_boxes() {
        let target = ([0.0, 0.0, 10.0, 10.0], 5.0);
        let near = ([5.0, 0.0, 15.0, 10.0], 3.0);
        let far = ([0.0, 0.0, 10.0, 10.0], 8.0);
        assert!((coverage(&target, [near, far].iter()) - 0.5).abs() < 1e-12);
        assert_eq!(coverage(&target, [far].iter()), 0.0);
    }
}
