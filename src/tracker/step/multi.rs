//! The multi-hypothesis step ([`crate::tracker::mht`]): predict every entry,
//! see it in every camera, merge the clusters whose tracks may claim the
//! same detection, update each cluster (joint assignments, weights, pruning,
//! the states of the surviving children, lifecycle), start births from what
//! the hypotheses leave unexplained, split clusters that no longer
//! interact, and emit the estimates of the best hypotheses, `lag` frames
//! late.

use super::observe::{claims, unambiguous, Claims, Seen};
use super::*;
use crate::numeric::hash::{fx_hash, FastMap, FastSet};
use crate::numeric::lap;
use crate::numeric::rng::Rng;
use crate::tracker::associate::logit;
use crate::tracker::lifecycle::{explained_by, iou_3d, is_lost, one_body, triangulated_joints};
use crate::tracker::mht::gibbs::{self, JointProblem, DEAD, MISS};
use crate::tracker::mht::hypothesis::{components, Cluster, Hypothesis, Labelled};
use crate::tracker::mht::joint::{self, ModePrior, View};
use crate::tracker::mht::{coverage, merge_key, occluder, remembered, Entry, Occluder};
use crate::tracker::state::KinMatrix;
use crate::tracker::ukf::ukf_update;
use crate::tracker::update::update_through;
use std::collections::VecDeque;

/// Hypotheses (the likeliest) whose draws start from each camera's optimal
/// assignment; the rest start from a greedy one. CMC2, 64 hypotheses: the
/// assignment problems were a sixth of the step, and the outputs are the
/// same with 4 exact starts as with 64.
const EXACT_STARTS: usize = 4;

/// The multi-hypothesis tracker's state between frames.
#[derive(Debug, Default)]
pub(super) struct Multi {
    clusters: Vec<Cluster<Entry>>,
    /// Tracks dead in their cluster's best hypothesis, kept as lost tracks
    /// (their `misses` counting on) for re-identification by a birth.
    departed: Vec<Track>,
    /// Numbers of the frames stepped and not yet output, oldest first.
    pending: VecDeque<i64>,
    /// The frame the last step's estimates belong to (`None` while the
    /// first `lag` frames fill the window).
    output: Option<i64>,
    /// The states of that frame when they are kept.
    output_states: Vec<Track>,
}

impl Multi {
    /// The frame the last step's estimates belong to.
    pub(super) fn output_frame(&self) -> Option<i64> {
        self.output
    }

    /// The states of [`Multi::output_frame`]'s frame, when kept.
    pub(super) fn output_states(&self) -> &[Track] {
        &self.output_states
    }

    /// The kept states of `back` frames ago of every cluster's best
    /// hypothesis, by id.
    pub(super) fn states(&self, back: usize) -> Vec<Track> {
        let mut out: Vec<Track> = (self.clusters.iter())
            .flat_map(|c| c.best().entries.iter().map(|&e| &c.entries[e as usize]))
            .filter_map(|e| e.state(back).cloned())
            .collect();
        out.sort_by_key(|t| t.id);
        out
    }
}

/// One cluster's work in a frame.
struct Work {
    cluster: Cluster<Entry>,
    /// Per entry its prediction (`None` for a dead entry).
    predicted: Vec<Option<Track>>,
    /// Per entry and camera its view (empty for a dead entry).
    views: Vec<Vec<View>>,
}

/// A child entry before its state is computed: which entry it continues and
/// its picks in every camera (all [`DEAD`]: it died now; empty: an entry
/// that was already dead, carried on for the lagged output).
#[derive(Debug, Clone)]
struct Child {
    label: u64,
    parent: u32,
    picks: Vec<u32>,
    /// Shape-change mode of the update (0 normal, 1 changed).
    mode: usize,
    /// Its pick history ([`Entry::history`]).
    history: Vec<u64>,
}

impl Child {
    /// Whether it is alive after this frame.
    fn alive(&self) -> bool {
        !self.picks.is_empty() && self.picks.iter().any(|&p| p != DEAD)
    }
}

impl Labelled for Child {
    fn label(&self) -> u64 {
        self.label
    }
}

/// The per-frame constants of the weights.
struct Weighing {
    /// `ln kappa`: the clutter density of a detection.
    ln_kappa: f64,
    /// The shape-change mode's prior.
    modes: ModePrior,
}

/// What updating one cluster gives back.
struct Updated {
    cluster: Cluster<Entry>,
    /// `(camera, candidate, probability)` that some track took it.
    assigned: Vec<(usize, u32, f64)>,
    /// Label pairs that may claim the same detection.
    edges: Vec<(u64, u64)>,
    /// The live tracks of its best hypothesis, as the update saw them, and
    /// their predictions.
    best: Vec<(Track, Seen)>,
}

impl Tracker {
    /// [`Tracker::step`] in the multi-hypothesis mode.
    pub(super) fn step_multi(&mut self, frame: &Frame) -> Vec<TrackEstimate> {
        self.stats.frames += 1;
        self.frame = frame.number;
        let mut views = self.candidates(frame);
        if views.iter().all(Option::is_none) {
            self.stats.frames_all_cameras_off += 1;
        }
        self.shifts = self.camera_shifts(frame, &views);
        for e in &mut self.clocks {
            e.time_passes(1.0 / self.params.fps);
        }
        self.health.begin_frame(frame);
        // A camera its health sets aside takes no part in the hypotheses.
        let aside: Vec<(usize, Vec<Candidate>)> = (0..views.len())
            .filter(|&c| !self.health.usable(c))
            .filter_map(|c| Some((c, views[c].take()?)))
            .collect();
        let mut multi = self.multi.take().unwrap_or_default();
        // The last frame's live tracks, to tell which of them left the best
        // hypotheses now.
        let mut before = std::mem::take(&mut self.tracks);
        before.retain(|t| !multi.departed.iter().any(|d| d.id == t.id));
        let works = self.predict_and_see(std::mem::take(&mut multi.clusters), &views);
        let works = merge_interacting(works, self.params.hypotheses);
        let external = best_occluders(&works, views.len());
        let w = self.weighing();
        let one = |(k, work): (usize, Work)| self.update_cluster(work, k, &external, &views, &w);
        let mut updated: Vec<Updated> =
            if works.len() > 1 && works.iter().map(|w| w.predicted.len()).sum::<usize>() > 8 {
                works.into_par_iter().enumerate().map(one).collect()
            } else {
                works.into_iter().enumerate().map(one).collect()
            };
        let mut assigned: FastMap<(usize, u32), f64> = FastMap::default();
        let mut edges = Vec::new();
        let mut best = Vec::new();
        for u in &mut updated {
            for &(c, j, p) in &u.assigned {
                *assigned.entry((c, j)).or_default() += p;
            }
            edges.extend(u.edges.iter().copied());
            best.append(&mut u.best);
        }
        multi.clusters = updated.into_iter().map(|u| u.cluster).collect();
        let (predicted, mut seen): (Vec<Track>, Vec<Seen>) = best.into_iter().unzip();
        self.observe_best(&views, &aside, predicted, &mut seen, w.ln_kappa);
        self.health.end_frame();
        if !self.clocks.is_empty() {
            self.update_applied();
        }
        self.collect_departed(&mut multi, &before);
        self.tracks = best_tracks(&multi);
        self.birth_multi(&mut multi, frame.number, &views, &assigned);
        multi.clusters = split(
            std::mem::take(&mut multi.clusters),
            &edges,
            self.params.cluster_distance,
        );
        let out = self.lagged_estimates(&mut multi, frame.number);
        self.tracks = best_tracks(&multi);
        self.refresh_appearance();
        self.multi = Some(multi);
        out
    }

    /// The weights' per-frame constants.
    fn weighing(&self) -> Weighing {
        let p = &self.assoc;
        Weighing {
            // The single mode takes a pair below `tau_c` at the nominal P_D:
            // P_D g / kappa > 1 - P_D there, so kappa is its break-even.
            ln_kappa: logit(p.p_detect) - p.tau_c,
            modes: ModePrior::of(p),
        }
    }

    /// Predicts every live entry of every cluster and sees it in every camera.
    fn predict_and_see(
        &self,
        clusters: Vec<Cluster<Entry>>,
        views: &[Option<Vec<Candidate>>],
    ) -> Vec<Work> {
        let see = |cluster: Cluster<Entry>| {
            let predicted: Vec<Option<Track>> = cluster
                .entries
                .iter()
                .map(|e| {
                    e.alive().then(|| {
                        let mut t = e.track.clone();
                        self.predict_track(&mut t);
                        t
                    })
                })
                .collect();
            let seen = predicted
                .iter()
                .map(|t| match t {
                    Some(t) => self.views_of(t, views),
                    None => Vec::new(),
                })
                .collect();
            Work {
                cluster,
                predicted,
                views: seen,
            }
        };
        let entries: usize = clusters.iter().map(|c| c.entries.len()).sum();
        if clusters.len() > 1 && entries * views.len() >= parallel_from() {
            clusters.into_par_iter().map(see).collect()
        } else {
            clusters.into_iter().map(see).collect()
        }
    }

    /// The views of one predicted track in every camera (an empty view for
    /// a camera that is off).
    fn views_of(&self, t: &Track, views: &[Option<Vec<Candidate>>]) -> Vec<View> {
        let sigma = BoxSigmaPoints::new(&t.kin, &self.kin_weights);
        let modes = ModePrior::of(&self.assoc);
        views
            .iter()
            .enumerate()
            .map(|(c, v)| {
                let Some(cands) = v else {
                    return View::default();
                };
                // A camera whose image was taken later sees the track where
                // it has moved to by then.
                let later = self.shifted(&t.kin, c);
                let later_sigma;
                let (kin, sigma) = match &later {
                    Some((k, _)) => {
                        later_sigma = BoxSigmaPoints::new(k, &self.kin_weights);
                        (k, later_sigma.as_ref())
                    }
                    None => (&t.kin, sigma.as_ref()),
                };
                let look = |j: usize| {
                    let k = &cands[j];
                    t.appearance
                        .reference(c)
                        .and_then(|r| cosine_distance(r, &k.det.embedding, k.appearance_scale))
                        .map_or(0.0, |d| self.appearance.log_ratio(d))
                };
                joint::view(
                    kin,
                    sigma,
                    &self.cameras[c],
                    cands,
                    &self.kin_weights,
                    &self.assoc,
                    &modes,
                    &look,
                )
            })
            .collect()
    }

    /// Per camera, how much later than the frame's earliest image its image
    /// was taken: its time (the frame's nominal time without one) plus the
    /// applied offset of its clock, minus the earliest. Empty when no camera
    /// has a time and no offset is estimated: every camera is then taken at
    /// the frame's time, as the frames say nothing else. The tracks stay at
    /// the frame's earliest image, and advance by the frame period.
    fn camera_shifts(&self, frame: &Frame, views: &[Option<Vec<Candidate>>]) -> Vec<f64> {
        if frame.times.is_empty() && self.clocks.is_empty() {
            return Vec::new();
        }
        let nominal = frame.number as f64 / self.params.fps;
        let times: Vec<Option<f64>> = (0..views.len())
            .map(|c| {
                views[c]
                    .as_ref()
                    .map(|_| self.camera_time(frame, c, nominal))
            })
            .collect();
        let Some(first) = times.iter().flatten().copied().reduce(f64::min) else {
            return Vec::new();
        };
        times.iter().map(|t| t.map_or(0.0, |t| t - first)).collect()
    }

    /// `kin` predicted to camera `c`'s image of this frame, with the
    /// transition matrix of that prediction; `None` when the image is of
    /// the state's own time.
    fn shifted(&self, kin: &Gaussian<KIN_DIM>, c: usize) -> Option<(Gaussian<KIN_DIM>, KinMatrix)> {
        let dt = self.shifts.get(c).copied().filter(|&dt| dt > 0.0)?;
        let motion = self.motion.for_dt(dt);
        let mut later = kin.clone();
        motion.predict_kin(&mut later);
        Some((later, motion.kin_transition().0))
    }

    /// `[ln P_S, ln (1 - P_S)]` of a track predicted to `t`.
    fn survival(&self, t: &Track) -> [f64; 2] {
        let c = t.kin.centre();
        let inside = self.area.as_ref().is_none_or(|a| a.contains(c.x, c.y));
        let rate = if inside {
            self.params.death_rate
        } else {
            self.params.death_rate_outside
        };
        let ln_s = -rate / self.params.fps;
        [ln_s, (-(ln_s.exp_m1())).ln()]
    }

    /// Updates one cluster: per hypothesis its joint assignments, their
    /// weights, pruning, the surviving children's states, lifecycle.
    fn update_cluster(
        &self,
        work: Work,
        index: usize,
        external: &[Vec<(usize, Occluder)>],
        views: &[Option<Vec<Candidate>>],
        w: &Weighing,
    ) -> Updated {
        let cams = views.len();
        let counts: Vec<usize> = views
            .iter()
            .map(|v| v.as_ref().map_or(0, Vec::len))
            .collect();
        let Work {
            cluster,
            mut predicted,
            views: mut seen,
        } = work;
        let survive: Vec<[f64; 2]> = predicted
            .iter()
            .map(|t| t.as_ref().map_or([0.0, 0.0], |t| self.survival(t)))
            .collect();
        // Per entry and camera: its occluder and the coverage by other
        // clusters' best tracks.
        let occ: Vec<Vec<Option<Occluder>>> = seen
            .iter()
            .map(|v| {
                v.iter()
                    .map(|v| v.mean_box.as_ref().map(occluder))
                    .collect()
            })
            .collect();
        let ext: Vec<Vec<f64>> = occ
            .iter()
            .map(|o| {
                o.iter()
                    .enumerate()
                    .map(|(c, o)| {
                        o.as_ref().map_or(0.0, |o| {
                            coverage(
                                o,
                                external[c]
                                    .iter()
                                    .filter(|(k, _)| *k != index)
                                    .map(|(_, b)| b),
                            )
                        })
                    })
                    .collect()
            })
            .collect();
        let visible: Vec<Vec<f64>> = occ
            .iter()
            .map(|o| {
                o.iter()
                    .enumerate()
                    .map(|(c, o)| o.as_ref().map_or(0.0, |o| self.in_image(c, &o.0)))
                    .collect()
            })
            .collect();
        let label_min = cluster.labels().first().copied().unwrap_or(0);
        let sqrt_w: Vec<f64> = cluster.hyps.iter().map(|h| (0.5 * h.log_w).exp()).collect();
        let total_sqrt: f64 = sqrt_w.iter().sum();
        let frames = self.params.history_frames;
        let mut solver = lap::Solver::new();
        let mut children = Children::default();
        let ctx = ChildContext {
            cluster: &cluster,
            seen: &seen,
            predicted: &predicted,
            views,
            w,
            frames,
        };
        let mut hyps: Vec<Hypothesis> = Vec::new();
        for (r, h) in cluster.hyps.iter().enumerate() {
            let alive = alive_entries(&cluster.entries, &h.entries);
            let carried: Vec<u32> = h
                .entries
                .iter()
                .copied()
                .filter(|&e| !cluster.entries[e as usize].alive())
                .collect();
            // Occlusion within the hypothesis.
            let pd: Vec<Vec<f64>> = alive
                .iter()
                .map(|&e| {
                    let e = e as usize;
                    (0..cams)
                        .map(|c| {
                            let Some(o) = &occ[e][c] else {
                                return 0.0;
                            };
                            let own = coverage(
                                o,
                                alive
                                    .iter()
                                    .filter(|&&k| k as usize != e)
                                    .filter_map(|&k| occ[k as usize][c].as_ref()),
                            );
                            self.detection_probability(own.max(ext[e][c]), visible[e][c])
                        })
                        .collect()
                })
                .collect();
            let mut problem = JointProblem::new(counts.clone());
            for (i, &e) in alive.iter().enumerate() {
                let e = e as usize;
                problem.push_track(survive[e]);
                for (c, v) in seen[e].iter().enumerate() {
                    let p = pd[i][c];
                    if views[c].is_none() || p <= 0.0 {
                        problem.push_camera(0.0, []);
                        continue;
                    }
                    let take = p.ln() - w.ln_kappa;
                    problem.push_camera(
                        (-p).ln_1p(),
                        v.pairs
                            .iter()
                            .map(|q| (q.candidate, take + q.log_likelihood)),
                    );
                }
            }
            // The per-camera terms of the weights, once per hypothesis.
            let terms: Vec<[f64; 2]> = pd
                .iter()
                .flat_map(|row| {
                    row.iter().enumerate().map(|(c, &q)| {
                        if views[c].is_none() || q <= 0.0 {
                            [0.0, 0.0]
                        } else {
                            [(-q).ln_1p(), q.ln() - w.ln_kappa]
                        }
                    })
                })
                .collect();
            // The likeliest hypotheses start from each camera's optimum;
            // the others, whose children seldom survive, from a greedy pick.
            let start = if r < EXACT_STARTS {
                gibbs::best_by_camera(&problem, &mut solver)
            } else {
                gibbs::greedy_by_camera(&problem)
            };
            let sweeps =
                (self.params.gibbs_sweeps as f64 * sqrt_w[r] / total_sqrt).round() as usize;
            let mut rng = Rng::stream(
                self.params.seed,
                (self.frame as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    ^ label_min.rotate_left(29)
                    ^ r as u64,
            );
            // The joint likelihood's departure from the per-camera ones,
            // for the sampler's conditionals; each combination it scores is
            // interned, so the weights below find them.
            let mut correction = |i: usize, picks: &[u32]| -> f64 {
                if picks.iter().filter(|&&j| j != MISS && j != DEAD).count() < 2 {
                    return 0.0;
                }
                let k = self.child(&mut children, &ctx, alive[i], picks);
                children.correction[k as usize]
            };
            let draws = gibbs::sample(&problem, &start, sweeps, &mut rng, &mut correction);
            for draw in draws {
                let mut log_w = h.log_w;
                let mut entries: Vec<u32> = Vec::with_capacity(h.entries.len());
                for &e in &carried {
                    entries.push(self.child(&mut children, &ctx, e, &[]));
                }
                for (i, &e) in alive.iter().enumerate() {
                    let picks = &draw[i * cams..(i + 1) * cams];
                    let eu = e as usize;
                    if picks.iter().all(|&p| p == DEAD) {
                        log_w += survive[eu][1];
                    } else {
                        log_w += survive[eu][0];
                        for (c, &p) in picks.iter().enumerate() {
                            log_w += terms[i * cams + c][usize::from(p != MISS)];
                        }
                    }
                    let k = self.child(&mut children, &ctx, e, picks);
                    log_w += children.log_likelihood[k as usize];
                    entries.push(k);
                }
                if log_w.is_finite() {
                    hyps.push(Hypothesis { log_w, entries });
                }
            }
        }
        let claims = claims(cluster.entries.iter().map(Labelled::label), &seen);
        let edges = shared_detections(&claims);
        let mut next = Cluster {
            entries: children.list,
            hyps,
        };
        if next.hyps.is_empty() {
            // Every draw was impossible (non-finite weights): nobody survives.
            next = Cluster {
                entries: Vec::new(),
                hyps: vec![Hypothesis {
                    log_w: 0.0,
                    entries: Vec::new(),
                }],
            };
        }
        next.merge_equivalent(|c| merge_key(c.label, c.alive(), &c.history));
        next.prune(self.params.hypotheses, self.params.hypothesis_ratio.ln());
        // Each detection's probability of being some track's, each track
        // counted given that it exists: a newborn whose existence is still
        // in doubt claims its boxes too, so they do not start it again
        // under a new label while the evidence for it accumulates.
        let mut alive: FastMap<u64, f64> = FastMap::default();
        let mut taken: FastMap<(u64, usize, u32), f64> = FastMap::default();
        for h in &next.hyps {
            let p = h.log_w.exp();
            for &k in &h.entries {
                let ch = &next.entries[k as usize];
                if !ch.alive() {
                    continue;
                }
                *alive.entry(ch.label).or_default() += p;
                for (c, &j) in ch.picks.iter().enumerate() {
                    if j != MISS && j != DEAD {
                        *taken.entry((ch.label, c, j)).or_default() += p;
                    }
                }
            }
        }
        let mut assigned: Vec<(usize, u32, f64)> = taken
            .into_iter()
            .map(|((label, c, j), p)| (c, j, p / alive[&label]))
            .collect();
        assigned.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
        let entries = self.materialise(
            &next.entries,
            &cluster.entries,
            &predicted,
            &seen,
            views,
            &claims,
        );
        // A label stands once in a hypothesis, so each parent of the best
        // one's children is taken once: its prediction and views move out.
        let best = next.hyps[0]
            .entries
            .iter()
            .map(|&k| &next.entries[k as usize])
            .filter(|ch| ch.alive())
            .filter_map(|ch| {
                let e = ch.parent as usize;
                let unambiguous = (ch.picks.iter().enumerate())
                    .map(|(c, &j)| unambiguous(&claims, ch.label, &seen[e][c], c, j))
                    .collect();
                let seen = Seen {
                    views: std::mem::take(&mut seen[e]),
                    picks: ch.picks.clone(),
                    mode: ch.mode,
                    unambiguous,
                };
                Some((predicted[e].take()?, seen))
            })
            .collect();
        let mut cluster = Cluster {
            entries,
            hyps: next.hyps,
        };
        self.lifecycle(&mut cluster);
        Updated {
            cluster,
            assigned,
            edges,
            best,
        }
    }

    /// The child of entry `e` with `picks` (one per camera; empty: an
    /// entry already dead, carried on), interned in `children` with its
    /// joint likelihood when new.
    fn child(&self, children: &mut Children, ctx: &ChildContext, e: u32, picks: &[u32]) -> u32 {
        if let Some(k) = children.find(e, picks) {
            return k;
        }
        let eu = e as usize;
        let (ll, mode, correction) = if picks.iter().all(|&p| p == DEAD) {
            // Dead, or carried: no boxes.
            (0.0, 0, 0.0)
        } else {
            let (ll, mode) = self.joint_likelihood(
                &ctx.seen[eu],
                ctx.predicted[eu].as_ref(),
                picks,
                ctx.views,
                ctx.w,
            );
            let singles: f64 = picks
                .iter()
                .enumerate()
                .filter(|(_, &j)| j != MISS && j != DEAD)
                .filter_map(|(c, &j)| ctx.seen[eu][c].pair(j))
                .map(|q| q.log_likelihood)
                .sum();
            (ll, mode, ll - singles)
        };
        let parent = &ctx.cluster.entries[eu];
        children.insert(
            Child {
                label: parent.label(),
                parent: e,
                history: remembered(&parent.history, picks, ctx.frames),
                picks: picks.to_vec(),
                mode,
            },
            ll,
            correction,
        )
    }

    /// The detection probability of a track whose predicted box is `covered`
    /// by nearer tracks and lies `visible` inside the image.
    fn detection_probability(&self, covered: f64, visible: f64) -> f64 {
        let p = &self.assoc;
        let pd = if p.occlusion {
            (p.p_detect * (1.0 - covered)).max(p.p_detect_min)
        } else {
            p.p_detect
        };
        pd * visible
    }

    /// The share of a box (corners) inside camera `c`'s image.
    fn in_image(&self, c: usize, b: &[f64; 4]) -> f64 {
        let cam = &self.cameras[c];
        let w = (b[2].min(cam.width) - b[0].max(0.0)).max(0.0);
        let h = (b[3].min(cam.height) - b[1].max(0.0)).max(0.0);
        let area = (b[2] - b[0]) * (b[3] - b[1]);
        if area > 0.0 {
            (w * h / area).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// `ln p` of the boxes `picks` gives a track across the cameras (the
    /// mode mixture, appearance included) and the likelier mode.
    fn joint_likelihood(
        &self,
        seen: &[View],
        predicted: Option<&Track>,
        picks: &[u32],
        views: &[Option<Vec<Candidate>>],
        w: &Weighing,
    ) -> (f64, usize) {
        let taken: Vec<(usize, &joint::Pair)> = picks
            .iter()
            .enumerate()
            .filter(|(_, &j)| j != MISS && j != DEAD)
            .filter_map(|(c, &j)| Some((c, seen[c].pair(j)?)))
            .collect();
        if taken.is_empty() {
            return (0.0, 0);
        }
        let appearance: f64 = taken.iter().map(|(_, q)| q.appearance).sum();
        let mut per_mode = [f64::NEG_INFINITY; 2];
        if taken.len() == 1 {
            per_mode = taken[0].1.log_g;
        } else if let Some(t) = predicted {
            let p6 = joint::box_cov(&t.kin);
            let boxes: Option<Vec<(&joint::LinearBox, &crate::tracker::measurement::BoxVector)>> =
                taken
                    .iter()
                    .map(|&(c, q)| {
                        let z = &views[c].as_ref()?[q.candidate as usize].z;
                        Some((seen[c].linear.as_ref()?, z))
                    })
                    .collect();
            if let Some(boxes) = boxes {
                for (mode, l) in per_mode.iter_mut().enumerate() {
                    if taken
                        .iter()
                        .any(|(_, q)| q.log_g[mode] == f64::NEG_INFINITY)
                    {
                        continue;
                    }
                    let cov = if mode == 0 {
                        p6
                    } else {
                        p6 + joint::jump_cov(&t.kin, self.assoc.shape_jump_std)
                    };
                    *l = joint::joint_log_likelihood(&cov, &boxes);
                }
            }
        }
        let (ll, mode) = w.modes.mix(per_mode);
        (ll + appearance, mode)
    }

    /// The states of the children: each updated from its prediction with
    /// its boxes, camera after camera (a newly dead child keeps its last
    /// state; a carried one is copied).
    fn materialise(
        &self,
        children: &[Child],
        parents: &[Entry],
        predicted: &[Option<Track>],
        seen: &[Vec<View>],
        views: &[Option<Vec<Candidate>>],
        claims: &Claims,
    ) -> Vec<Entry> {
        let lag = self.params.lag();
        let one = |ch: &Child| -> Entry {
            let parent = &parents[ch.parent as usize];
            if ch.picks.is_empty() {
                let mut e = parent.clone();
                e.record(None, None, lag);
                return e;
            }
            if ch.picks.iter().all(|&p| p == DEAD) {
                let mut e = parent.clone();
                e.track.misses += 1;
                e.died = Some(self.frame);
                e.record(None, None, lag);
                return e;
            }
            let mut t = predicted[ch.parent as usize]
                .clone()
                .expect("a live entry has a prediction");
            if ch.mode == 1 {
                t.kin = shape_jump(&t.kin, self.assoc.shape_jump_std);
            }
            let mut first = true;
            let mut detected = false;
            for (c, &j) in ch.picks.iter().enumerate() {
                if j == MISS || j == DEAD {
                    continue;
                }
                let Some(cand) = views[c].as_ref().and_then(|v| v.get(j as usize)) else {
                    continue;
                };
                let camera = &self.cameras[c];
                let scored = if first {
                    seen[ch.parent as usize][c].innovation[ch.mode].as_ref()
                } else {
                    None
                };
                let update = |kin: &mut Gaussian<KIN_DIM>| match scored {
                    Some(inn) => ukf_update(kin, inn, &cand.z),
                    None => {
                        if let Some(inn) =
                            box_innovation(kin, camera, &self.kin_weights, &self.assoc)
                        {
                            ukf_update(kin, &inn, &cand.z);
                        }
                    }
                };
                // A later image updates the state at its own time, carried
                // back to the state's.
                match self.shifted(&t.kin, c) {
                    None => update(&mut t.kin),
                    Some((prior, f)) => {
                        let mut posterior = prior.clone();
                        update(&mut posterior);
                        update_through(&mut t.kin, &f, &prior, &posterior);
                    }
                }
                first = false;
                detected = true;
                let view = &seen[ch.parent as usize][c];
                if cand.appearance_scale > 0.0 && unambiguous(claims, ch.label, view, c, j) {
                    t.appearance
                        .update(c, &cand.det.embedding, cand.appearance_scale);
                }
                update_keypoints(&mut t, camera, cand.det, &self.kp_weights, &self.keypoint);
                for kp in t.keypoints.iter_mut().filter(|kp| kp.measured) {
                    kp.measured = false;
                    kp.seen_by(c, self.frame);
                }
            }
            if detected {
                t.misses = 0;
                t.hits += 1;
            } else {
                t.misses += 1;
            }
            let estimate = self.estimate_of(&t);
            let state = self.keep_states.then(|| t.clone());
            let mut e = Entry {
                track: t,
                recent: parent.recent.clone(),
                died: None,
                duplicate: false,
                history: ch.history.clone(),
            };
            e.record(estimate, state, lag);
            e
        };
        let keypoints = parents.first().map_or(0, |e| e.track.keypoints.len());
        if children.len() * (1 + keypoints / KEYPOINTS_PER_TRANSFORM) >= parallel_from() {
            children.par_iter().map(one).collect()
        } else {
            children.iter().map(one).collect()
        }
    }

    /// Lifecycle within each hypothesis: a track missed too long, with a
    /// state that is no longer finite, or a duplicate of another track of
    /// the hypothesis (the younger of two overlapping boxes or skeletons; of
    /// two tracks showing one body, the one with fewer triangulated joints)
    /// dies there.
    fn lifecycle(&self, cluster: &mut Cluster<Entry>) {
        let since = self.support_since();
        let mut dead_of: FastMap<u32, u32> = FastMap::default();
        let mut pair_cache: FastMap<(u32, u32), Option<u32>> = FastMap::default();
        let mut changed = false;
        let lost = |t: &Track| is_lost(t, self.max_misses);
        let hyps = std::mem::take(&mut cluster.hyps);
        let mut out = Vec::with_capacity(hyps.len());
        for mut h in hyps {
            let mut kill: Vec<u32> = Vec::new();
            let alive = alive_entries(&cluster.entries, &h.entries);
            for &e in &alive {
                if lost(&cluster.entries[e as usize].track) {
                    kill.push(e);
                }
            }
            for (a, &i) in alive.iter().enumerate() {
                for &j in &alive[a + 1..] {
                    if kill.contains(&i) || kill.contains(&j) {
                        continue;
                    }
                    let victim = *pair_cache
                        .entry((i, j))
                        .or_insert_with(|| self.duplicate(&cluster.entries, i, j, since));
                    if let Some(v) = victim {
                        kill.push(v);
                    }
                }
            }
            for v in kill {
                changed = true;
                let d = *dead_of.entry(v).or_insert_with(|| {
                    let mut e = cluster.entries[v as usize].clone();
                    e.died = Some(self.frame);
                    e.duplicate = !lost(&e.track);
                    if let Some(last) = e.recent.last_mut() {
                        *last = Default::default();
                    }
                    cluster.entries.push(e);
                    (cluster.entries.len() - 1) as u32
                });
                for x in &mut h.entries {
                    if *x == v {
                        *x = d;
                    }
                }
            }
            out.push(h);
        }
        cluster.hyps = out;
        if changed {
            cluster.normalise();
            cluster.compact();
        }
    }

    /// Which of entries `i` and `j` dies as the other's duplicate, if any.
    fn duplicate(&self, entries: &[Entry], i: u32, j: u32, since: i64) -> Option<u32> {
        let (a, b) = (&entries[i as usize].track, &entries[j as usize].track);
        if a.id == b.id {
            return None;
        }
        let older_a = (a.born, a.id) <= (b.born, b.id);
        let younger = if older_a { j } else { i };
        let p = &self.params;
        if one_body(
            iou_3d(a, b),
            a,
            b,
            p.duplicate_iou,
            p.duplicate_keypoint_distance,
        ) {
            return Some(younger);
        }
        if self.params.duplicate_view_fraction > 0.0
            && !a.keypoints.is_empty()
            && !b.keypoints.is_empty()
        {
            let min_cameras = self.params.joint_min_cameras;
            let (sa, sb) = (
                triangulated_joints(a, since, min_cameras),
                triangulated_joints(b, since, min_cameras),
            );
            let (keep, drop) = if sa > sb || (sa == sb && older_a) {
                (i, j)
            } else {
                (j, i)
            };
            let min_shared = self.pose_min_shared();
            if explained_by(
                &entries[keep as usize].track,
                &entries[drop as usize].track,
                &self.cameras,
                since,
                min_shared,
                self.params.duplicate_view_fraction,
            ) {
                return Some(drop);
            }
        }
        None
    }

    /// Files the tracks of the last frame's best hypotheses (`before`) that
    /// are not alive in this frame's under `departed`, and ages and forgets
    /// the departed. A track leaves the best hypotheses by dying in them,
    /// or because a hypothesis without it (one where it died earlier, or
    /// never existed) became the best: its last state is then its state in
    /// `before`, missed once more.
    fn collect_departed(&mut self, multi: &mut Multi, before: &[Track]) {
        let mut alive: FastSet<u64> = FastSet::default();
        let mut died: FastMap<u64, &Entry> = FastMap::default();
        for c in &multi.clusters {
            for &e in &c.best().entries {
                let e = &c.entries[e as usize];
                if e.alive() {
                    alive.insert(e.label());
                } else if e.died == Some(self.frame) {
                    died.insert(e.label(), e);
                }
            }
        }
        // A departed track whose label is alive again (a hypothesis that
        // kept it became the best) is no longer departed.
        multi.departed.retain(|t| !alive.contains(&t.id));
        for t in &mut multi.departed {
            t.misses += 1;
        }
        let max = self.max_misses;
        // The departed that age out stay recognisable by appearance.
        let oldest = self.reid_since();
        archive_lost(&mut self.archive, oldest, self.frame, max, &multi.departed);
        multi.departed.retain(|t| t.misses <= max);
        for t in before {
            if alive.contains(&t.id) || multi.departed.iter().any(|d| d.id == t.id) {
                continue;
            }
            let (track, duplicate) = match died.get(&t.id) {
                Some(e) => (e.track.clone(), e.duplicate),
                None => {
                    let mut t = t.clone();
                    t.misses += 1;
                    (t, false)
                }
            };
            if let Some(trace) = self.trace.as_mut() {
                trace.push(TraceEvent::Death {
                    frame: self.frame,
                    track: t.id,
                    reason: if duplicate {
                        Reason::Duplicate
                    } else {
                        Reason::Lost
                    },
                });
            }
            if duplicate {
                self.stats.tracks_deleted_duplicate += 1;
            } else {
                self.stats.tracks_deleted_lost += 1;
            }
            multi.departed.push(track);
        }
    }

    /// Births from the detections the hypotheses leave unexplained: the
    /// single mode's mean-shift on the floor, each newborn a cluster of its
    /// own whose existence is weighed by its boxes against clutter.
    fn birth_multi(
        &mut self,
        multi: &mut Multi,
        frame: i64,
        views: &[Option<Vec<Candidate>>],
        assigned: &FastMap<(usize, u32), f64>,
    ) {
        let min = self.params.birth_min_score;
        let threshold = self.params.birth_unassigned;
        let mut points = Vec::new();
        for (c, v) in views.iter().enumerate() {
            let Some(cands) = v else { continue };
            for (j, k) in cands.iter().enumerate() {
                let taken = assigned.get(&(c, j as u32)).copied().unwrap_or(0.0);
                if k.det.score >= min && 1.0 - taken >= threshold {
                    points.push(BirthPoint {
                        floor: k.floor,
                        camera: c,
                        candidate: j,
                    });
                }
            }
        }
        let floors: Vec<Vector2<f64>> = points.iter().map(|p| p.floor).collect();
        let w = self.weighing();
        for group in mean_shift(&floors, self.params.birth_bandwidth) {
            if distinct_cameras(&points, &group) < self.params.birth_min_cameras {
                continue;
            }
            let chosen = one_per_camera(&points, &group);
            let Some((kin, keypoints, log_likelihood)) = self.new_person(&chosen, views) else {
                continue;
            };
            let centre = Vector2::new(kin.mean[CENTRE], kin.mean[CENTRE + 1]);
            let lost = self
                .lost_near(centre)
                .map(|i| (self.tracks[i].id, Identity::LostNearby));
            let recognised = match lost {
                Some(l) => Some(l),
                None => self.recognised(centre, &chosen, views).map(|r| {
                    let id = match r {
                        Recognised::Lost(i) => self.tracks[i].id,
                        Recognised::Departed(i) => self.archive[i].id,
                    };
                    (id, Identity::Appearance)
                }),
            };
            let mut appearance = Appearance::default();
            let identity = recognised.map_or(Identity::New, |(_, i)| i);
            let (id, born, hits, recent) = match recognised {
                Some((id, identity)) => {
                    match identity {
                        Identity::LostNearby => self.stats.tracks_reidentified += 1,
                        _ => self.stats.tracks_reidentified_by_appearance += 1,
                    }
                    let old = take_label(multi, id);
                    if let Some(i) = self.archive.iter().position(|d| d.id == id) {
                        let d = self.archive.swap_remove(i);
                        appearance = d.appearance;
                    }
                    match old {
                        Some(e) => {
                            appearance = e.track.appearance.clone();
                            (id, e.track.born, e.track.hits, e.recent)
                        }
                        None => (id, frame, 0, Vec::new()),
                    }
                }
                None => {
                    self.next_id += 1;
                    self.stats.tracks_started += 1;
                    (self.next_id - 1, frame, 0, Vec::new())
                }
            };
            self.trace_birth(frame, id, centre, &chosen, views, identity);
            for p in &chosen {
                if let Some(k) = views[p.camera].as_ref().map(|v| &v[p.candidate]) {
                    appearance.update(p.camera, &k.det.embedding, k.appearance_scale);
                }
            }
            let track = Track {
                id,
                kin,
                keypoints,
                born,
                misses: 0,
                hits: hits + 1,
                appearance,
            };
            let estimate = self.estimate_of(&track);
            let mut entry = Entry {
                track: track.clone(),
                recent,
                died: None,
                duplicate: false,
                history: remembered(&[], &[], self.params.history_frames),
            };
            let state = self.keep_states.then(|| track.clone());
            entry.record(estimate, state, self.params.lag());
            // Each box of the newborn after the first replaces a clutter
            // detection with one that agrees with the others.
            let odds = (self.params.birth_probability / (1.0 - self.params.birth_probability)).ln()
                + self.assoc.p_detect.ln()
                + (chosen.len() - 1) as f64 * (self.assoc.p_detect.ln() - w.ln_kappa)
                + log_likelihood;
            // Kept above the pruning floor: the next frame's boxes, which
            // the newborn's state predicts far better than its prior did
            // these, decide whether it exists.
            let odds = odds.max(self.params.hypothesis_ratio.ln() + 1.0);
            let mut c = Cluster {
                entries: vec![entry],
                hyps: vec![
                    Hypothesis {
                        log_w: odds,
                        entries: vec![0],
                    },
                    Hypothesis {
                        log_w: 0.0,
                        entries: Vec::new(),
                    },
                ],
            };
            c.normalise();
            multi.clusters.push(c);
            self.tracks.retain(|t| t.id != id);
            self.tracks.push(track);
        }
    }

    /// The estimates of the frame `lag` frames back (as the best hypotheses
    /// see it now), once that many frames have been stepped; drops the dead
    /// entries no later output needs.
    fn lagged_estimates(&mut self, multi: &mut Multi, number: i64) -> Vec<TrackEstimate> {
        let lag = self.params.lag();
        multi.pending.push_back(number);
        multi.output = None;
        let mut out = Vec::new();
        if multi.pending.len() > lag {
            multi.output = multi.pending.pop_front();
            out = best_estimates(multi, lag);
            if self.keep_states {
                multi.output_states = multi.states(lag);
            }
        }
        drop_spent(multi, self.frame + 1 - lag as i64);
        out
    }

    /// Ends a run with `lag`: the estimates of the frames still held back,
    /// oldest first, as the best hypotheses see them now. The tracker then
    /// goes on as after a fresh start of its output window.
    pub(super) fn flush_multi(&mut self) -> Vec<(i64, Vec<TrackEstimate>, Vec<Track>)> {
        let Some(mut multi) = self.multi.take() else {
            return Vec::new();
        };
        let pending: Vec<i64> = multi.pending.drain(..).collect();
        let n = pending.len();
        let out = pending
            .into_iter()
            .enumerate()
            .map(|(i, frame)| {
                let back = n - 1 - i;
                (frame, best_estimates(&multi, back), multi.states(back))
            })
            .collect();
        multi.output = None;
        drop_spent(&mut multi, self.frame + 1);
        self.multi = Some(multi);
        out
    }
}

/// The indices among `picked` of the entries that are alive.
fn alive_entries(entries: &[Entry], picked: &[u32]) -> Vec<u32> {
    picked
        .iter()
        .copied()
        .filter(|&e| entries[e as usize].alive())
        .collect()
}

/// The estimates `back` frames ago of the best hypotheses' entries, sorted
/// by id.
fn best_estimates(multi: &Multi, back: usize) -> Vec<TrackEstimate> {
    let mut out = Vec::new();
    for c in &multi.clusters {
        for &e in &c.best().entries {
            if let Some(est) = c.entries[e as usize].estimate(back) {
                out.push(est.clone());
            }
        }
    }
    out.sort_by_key(|e| e.id);
    out
}

/// Drops the dead entries whose estimates are all of frames before `first`
/// (the oldest frame not yet output), and the clusters left empty.
fn drop_spent(multi: &mut Multi, first: i64) {
    for c in &mut multi.clusters {
        let entries = &c.entries;
        let mut changed = false;
        for h in &mut c.hyps {
            let before = h.entries.len();
            h.entries
                .retain(|&e| entries[e as usize].died.is_none_or(|d| d > first));
            changed |= h.entries.len() != before;
        }
        if changed {
            c.normalise();
            c.compact();
        }
    }
    multi.clusters.retain(|c| !c.entries.is_empty());
}

/// The children of one cluster in one frame, interned by parent and picks.
#[derive(Default)]
struct Children {
    list: Vec<Child>,
    index: FastMap<(u32, u64), u32>,
    /// Per child, `ln p` of its boxes across the cameras (0 without boxes).
    log_likelihood: Vec<f64>,
    /// Per child, that minus the sum of its boxes' single-camera
    /// likelihoods: what the cameras' agreement adds.
    correction: Vec<f64>,
}

impl Children {
    /// The child of `parent` with `picks`, if interned.
    fn find(&self, parent: u32, picks: &[u32]) -> Option<u32> {
        let mut h = fx_hash(picks);
        while let Some(&k) = self.index.get(&(parent, h)) {
            if self.list[k as usize].picks == picks {
                return Some(k);
            }
            h = h.wrapping_add(1);
        }
        None
    }

    /// Interns a new child.
    fn insert(&mut self, child: Child, log_likelihood: f64, correction: f64) -> u32 {
        let k = self.list.len() as u32;
        let mut h = fx_hash(&child.picks);
        // A collision of two picks' hashes is resolved by probing on.
        while self.index.contains_key(&(child.parent, h)) {
            h = h.wrapping_add(1);
        }
        self.index.insert((child.parent, h), k);
        self.list.push(child);
        self.log_likelihood.push(log_likelihood);
        self.correction.push(correction);
        k
    }
}

/// What scoring a child needs of its cluster's frame.
struct ChildContext<'a> {
    cluster: &'a Cluster<Entry>,
    seen: &'a [Vec<View>],
    predicted: &'a [Option<Track>],
    views: &'a [Option<Vec<Candidate<'a>>>],
    w: &'a Weighing,
    frames: usize,
}

/// Merges the clusters whose entries may claim the same detection of a
/// camera (their predictions and views concatenated, their hypotheses
/// multiplied), keeping at most `max` hypotheses each.
fn merge_interacting(works: Vec<Work>, max: usize) -> Vec<Work> {
    if works.len() < 2 {
        return works;
    }
    // (camera, candidate) -> first cluster that may take it.
    let mut owner: FastMap<(usize, u32), usize> = FastMap::default();
    let mut parent: Vec<usize> = (0..works.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (k, w) in works.iter().enumerate() {
        for v in &w.views {
            for (c, view) in v.iter().enumerate() {
                for q in &view.pairs {
                    match owner.get(&(c, q.candidate)) {
                        Some(&o) => {
                            let (a, b) = (root(&mut parent, o), root(&mut parent, k));
                            if a != b {
                                parent[a.max(b)] = a.min(b);
                            }
                        }
                        None => {
                            owner.insert((c, q.candidate), k);
                        }
                    }
                }
            }
        }
    }
    let mut out: Vec<Work> = Vec::new();
    let mut at: FastMap<usize, usize> = FastMap::default();
    for (k, w) in works.into_iter().enumerate() {
        let r = root(&mut parent, k);
        match at.get(&r) {
            Some(&i) => {
                let a = &mut out[i];
                let cluster = std::mem::replace(
                    &mut a.cluster,
                    Cluster {
                        entries: Vec::new(),
                        hyps: Vec::new(),
                    },
                );
                // `merge` appends the other table whole: the predictions and
                // views beside it are appended alike.
                a.cluster = cluster.merge(w.cluster, max);
                a.predicted.extend(w.predicted);
                a.views.extend(w.views);
            }
            None => {
                at.insert(r, out.len());
                out.push(w);
            }
        }
    }
    out
}

/// Per camera, the predicted boxes of every cluster's best hypothesis
/// (with the cluster's index), for the occlusion of tracks by other
/// clusters' tracks.
fn best_occluders(works: &[Work], cameras: usize) -> Vec<Vec<(usize, Occluder)>> {
    let mut out = vec![Vec::new(); cameras];
    for (k, w) in works.iter().enumerate() {
        let Some(best) = w.cluster.hyps.first() else {
            continue;
        };
        for &e in &best.entries {
            for (c, v) in w.views[e as usize].iter().enumerate() {
                if let Some(b) = &v.mean_box {
                    out[c].push((k, occluder(b)));
                }
            }
        }
    }
    out
}

/// Label pairs that may take the same detection.
fn shared_detections(claims: &Claims) -> Vec<(u64, u64)> {
    let mut edges = Vec::new();
    for labels in claims.values() {
        for w in labels.windows(2) {
            edges.push((w[0], w[1]));
        }
    }
    edges
}

/// Splits each cluster into the groups of labels that interact: they may
/// take the same detection, or some of their entries stand within
/// `distance` of each other on the floor.
fn split(
    clusters: Vec<Cluster<Entry>>,
    edges: &[(u64, u64)],
    distance: f64,
) -> Vec<Cluster<Entry>> {
    let mut out = Vec::new();
    for c in clusters {
        let labels = c.labels();
        if labels.len() < 2 {
            out.push(c);
            continue;
        }
        let mut e: Vec<(u64, u64)> = edges.to_vec();
        for (i, a) in c.entries.iter().enumerate() {
            for b in &c.entries[i + 1..] {
                if a.label() != b.label() {
                    let (pa, pb) = (a.track.kin.centre(), b.track.kin.centre());
                    if (pa.x - pb.x).hypot(pa.y - pb.y) < distance {
                        e.push((a.label(), b.label()));
                    }
                }
            }
        }
        let groups = components(&labels, &e);
        out.extend(c.split(&groups));
    }
    out
}

/// Removes `label` from whichever cluster holds it; returns its entry in
/// that cluster's best hypothesis.
fn take_label(multi: &mut Multi, label: u64) -> Option<Entry> {
    multi.departed.retain(|t| t.id != label);
    for c in &mut multi.clusters {
        if c.entries.iter().any(|e| e.label() == label) {
            let best = c.remove_label(label);
            return best;
        }
    }
    None
}

/// The live tracks of every cluster's best hypothesis, then the departed.
fn best_tracks(multi: &Multi) -> Vec<Track> {
    let mut out: Vec<Track> = multi
        .clusters
        .iter()
        .flat_map(|c| {
            c.best()
                .entries
                .iter()
                .map(|&e| &c.entries[e as usize])
                .filter(|e| e.alive())
                .map(|e| e.track.clone())
        })
        .collect();
    out.extend(multi.departed.iter().cloned());
    out
}
