//! What the multi-hypothesis step tells the rest of the tracker: each
//! cluster's best hypothesis read as one association per camera, so that
//! camera health, the appearance model and the trace see the multi mode's
//! decisions through the same interface as the single mode's.

use super::*;
use crate::numeric::hash::FastMap;
use crate::tracker::mht::gibbs::{DEAD, MISS};
use crate::tracker::mht::joint::View;

/// Per `(camera, candidate)` the labels of a cluster whose entries may take
/// that detection, each once, in entry order.
pub(super) type Claims = FastMap<(usize, u32), Vec<u64>>;

/// The claims of the entries of a cluster, whose labels are `labels` and
/// views `seen`.
pub(super) fn claims(labels: impl Iterator<Item = u64>, seen: &[Vec<View>]) -> Claims {
    let mut by_detection = Claims::default();
    for (label, v) in labels.zip(seen) {
        for (c, view) in v.iter().enumerate() {
            for q in &view.pairs {
                let l = by_detection.entry((c, q.candidate)).or_default();
                if !l.contains(&label) {
                    l.push(label);
                }
            }
        }
    }
    by_detection
}

/// Whether the track `label`, whose view in camera `c` is `view`, took
/// candidate `j` without a choice: it was the track's only feasible
/// detection there and no other track of the cluster could take it. Only
/// such picks teach appearance, as in the single mode.
pub(super) fn unambiguous(claims: &Claims, label: u64, view: &View, c: usize, j: u32) -> bool {
    view.pairs.len() == 1
        && view.pairs[0].candidate == j
        && claims
            .get(&(c, j))
            .is_some_and(|l| l.len() == 1 && l[0] == label)
}

/// A live track of a cluster's best hypothesis, as this frame's update saw
/// it (its prediction beside it).
pub(super) struct Seen {
    /// Its view in every camera.
    pub views: Vec<View>,
    /// Its pick in every camera ([`MISS`] or a candidate).
    pub picks: Vec<u32>,
    /// The shape-change mode of its update.
    pub mode: usize,
    /// Per camera whether the pick was unambiguous ([`unambiguous`]).
    pub unambiguous: Vec<bool>,
}

/// Camera `c`'s association in the best hypotheses of `seen` over its
/// `candidates` candidates, and the scratch that holds its innovations.
/// The cost of a feasible pair is minus the log of its weight against
/// clutter (`ln P_D g / kappa` at the nominal `P_D`, appearance included).
/// The innovations move from the views into the scratch (each is read by
/// one camera only, and a copy was most of what this cost).
fn association_of(
    seen: &mut [Seen],
    c: usize,
    candidates: usize,
    ln_kappa: f64,
    p_detect: f64,
) -> (Association, AssocScratch) {
    let mut taken = vec![false; candidates];
    let mut matches = Vec::new();
    for (i, s) in seen.iter().enumerate() {
        let j = s.picks.get(c).copied().unwrap_or(MISS);
        if j == MISS || j == DEAD || j as usize >= candidates {
            continue;
        }
        taken[j as usize] = true;
        matches.push(Match {
            track: i,
            candidate: j as usize,
            shape_jump: s.mode == 1,
            unambiguous: s.unambiguous.get(c).copied().unwrap_or(false),
        });
    }
    let feasible: Vec<Vec<(usize, f64)>> = seen
        .iter()
        .map(|s| {
            s.views.get(c).map_or_else(Vec::new, |v| {
                v.pairs
                    .iter()
                    .map(|q| {
                        let cost = ln_kappa - p_detect.ln() - q.log_likelihood;
                        (q.candidate as usize, cost)
                    })
                    .collect()
            })
        })
        .collect();
    let scratch = AssocScratch::of_association(
        seen.iter_mut().map(|s| {
            s.views.get_mut(c).map_or(([None, None], None), |v| {
                (std::mem::take(&mut v.innovation), v.mean_box)
            })
        }),
        &feasible,
        candidates,
    );
    let unmatched = (0..candidates).filter(|&j| !taken[j]).collect();
    (Association { matches, unmatched }, scratch)
}

impl Tracker {
    /// Shows the best hypotheses' associations of this frame (`seen`, on
    /// the cameras of `views`, with the tracks' predictions `predicted`) to
    /// camera health, the trace and the appearance model; the cameras set
    /// aside by their health (`aside`), which the hypotheses did not use,
    /// are associated the single mode's way so that their health is still
    /// observed. Leaves the predictions in the pool; the caller replaces
    /// them.
    pub(super) fn observe_best(
        &mut self,
        views: &[Option<Vec<Candidate>>],
        aside: &[(usize, Vec<Candidate>)],
        predicted: Vec<Track>,
        seen: &mut [Seen],
        ln_kappa: f64,
    ) {
        self.tracks = predicted;
        for (c, v) in views.iter().enumerate() {
            let Some(cands) = v else { continue };
            let (assoc, scratch) =
                association_of(seen, c, cands.len(), ln_kappa, self.assoc.p_detect);
            self.observe_health(c, cands, &assoc, &scratch);
            if !self.clocks.is_empty() {
                let later = self.shifts.get(c).copied().unwrap_or(0.0);
                self.observe_clock(c, cands, &assoc, later);
            }
            self.trace_association(c, cands, &assoc, &scratch);
            self.stats.associated += assoc.matches.len();
            self.learn_appearance_model(c, cands, &assoc.matches);
        }
        if aside.is_empty() {
            return;
        }
        let sigmas = self.box_sigma_points();
        let mut scratch = AssocScratch::default();
        for (c, cands) in aside {
            let assoc = self.associate(&sigmas, *c, cands, &mut scratch);
            self.observe_health(*c, cands, &assoc, &scratch);
            self.trace_association(*c, cands, &assoc, &scratch);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::mht::joint::Pair as JointPair;

    fn view(candidates: &[u32]) -> View {
        View {
            pairs: candidates
                .iter()
                .map(|&candidate| JointPair {
                    candidate,
                    log_g: [0.0, f64::NEG_INFINITY],
                    appearance: 0.0,
                    log_likelihood: -1.0,
                })
                .collect(),
            ..View::default()
        }
    }

    #[test]
    fn a_pick_is_unambiguous_only_when_nobody_else_could_take_it() {
        // Camera 0: label 1 may take 0; label 2 may take 1 or 2; label 3 may
        // take 2. Label 1 twice (two entries of one track) is one claim.
        let seen = vec![
            vec![view(&[0])],
            vec![view(&[0])],
            vec![view(&[1, 2])],
            vec![view(&[2])],
        ];
        let cl = claims([1, 1, 2, 3].into_iter(), &seen);
        assert!(unambiguous(&cl, 1, &seen[0][0], 0, 0));
        // Two feasible detections: a choice.
        assert!(!unambiguous(&cl, 2, &seen[2][0], 0, 1));
        // Detection 2 is claimed by labels 2 and 3.
        assert!(!unambiguous(&cl, 3, &seen[3][0], 0, 2));
        // A pick that is not the feasible one.
        assert!(!unambiguous(&cl, 1, &seen[0][0], 0, 5));
    }

    #[test]
    fn the_association_of_the_best_hypotheses_lists_picks_and_leftovers() {
        let mut seen = vec![
            Seen {
                views: vec![view(&[0, 1]), View::default()],
                picks: vec![1, MISS],
                mode: 1,
                unambiguous: vec![false, false],
            },
            Seen {
                views: vec![view(&[2]), view(&[0])],
                picks: vec![MISS, 0],
                mode: 0,
                unambiguous: vec![false, true],
            },
        ];
        let (a, s) = association_of(&mut seen, 0, 3, 0.0, 1.0);
        assert_eq!(a.matches.len(), 1);
        assert_eq!((a.matches[0].track, a.matches[0].candidate), (0, 1));
        assert!(a.matches[0].shape_jump);
        assert_eq!(a.unmatched, vec![0, 2]);
        assert_eq!(s.feasible(0, 3), vec![(0, 1.0), (1, 1.0)]);
        assert_eq!(s.feasible(1, 3), vec![(2, 1.0)]);
        let (b, _) = association_of(&mut seen, 1, 1, 0.0, 1.0);
        assert_eq!((b.matches[0].track, b.matches[0].unambiguous), (1, true));
        assert!(b.unmatched.is_empty());
    }
}
