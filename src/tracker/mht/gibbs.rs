//! Joint assignments of every track of one hypothesis across every camera,
//! drawn by Gibbs sampling.
//!
//! A joint assignment gives each track either death or, in each camera,
//! one detection or a miss, with no detection taken by two tracks of one
//! camera. Its (unnormalised) probability is the product over tracks of
//! `1 - P_S` (dead) or `P_S` times, per camera, the weight of its pick:
//! `1 - P_D` for a miss and `P_D g(z) / kappa` for a detection, `g` the
//! detection's likelihood from the track's prediction in that camera.
//!
//! The sampler visits the tracks in turn and draws each one's whole
//! multi-camera pick from its exact conditional given every other track's
//! picks (the multi-sensor sampler of Vo, Vo and Beard, 2019): the
//! conditional factorises over cameras once the track is alive, so it is
//! drawn camera by camera without enumerating combinations. Weights of the
//! draws are not used here: the caller scores each distinct draw with the
//! joint likelihood of its boxes across cameras, which this proposal does not
//! know (boxes that disagree in 3D lose weight there).

use crate::numeric::hash::FastSet;
use crate::numeric::lap;
use crate::numeric::rng::Rng;

/// A miss in one camera.
pub const MISS: u32 = u32::MAX;
/// The track died (every camera of a dead track holds this).
pub const DEAD: u32 = u32::MAX - 1;

/// The joint assignment problem of one hypothesis.
#[derive(Debug, Clone, Default)]
pub struct JointProblem {
    /// Tracks of the hypothesis.
    pub tracks: usize,
    /// Cameras.
    pub cameras: usize,
    /// Detections of each camera.
    pub detections: Vec<usize>,
    /// Per track `[ln P_S, ln (1 - P_S)]`.
    pub survive: Vec<[f64; 2]>,
    /// Per (track, camera), `i * cameras + s`: the range of its options in
    /// [`JointProblem::options`]; `tracks * cameras + 1` entries.
    pub start: Vec<u32>,
    /// `(detection or MISS, log weight)`, the miss first in every range.
    pub options: Vec<(u32, f64)>,
}

impl JointProblem {
    /// An empty problem over `cameras` cameras with these detection counts.
    pub fn new(detections: Vec<usize>) -> JointProblem {
        JointProblem {
            cameras: detections.len(),
            detections,
            start: vec![0],
            ..JointProblem::default()
        }
    }

    /// Adds a track with survival log weights `[ln P_S, ln (1 - P_S)]`;
    /// its options follow through [`JointProblem::push_camera`], one call
    /// per camera in order.
    pub fn push_track(&mut self, survive: [f64; 2]) {
        self.tracks += 1;
        self.survive.push(survive);
    }

    /// The options of the last track in the next camera: the log weight of a
    /// miss and `(detection, log weight)` for every detection it may take.
    pub fn push_camera(&mut self, miss: f64, takes: impl IntoIterator<Item = (u32, f64)>) {
        self.options.push((MISS, miss));
        self.options.extend(takes);
        self.start.push(self.options.len() as u32);
    }

    /// The options of track `i` in camera `s`.
    pub fn options_of(&self, i: usize, s: usize) -> &[(u32, f64)] {
        let k = i * self.cameras + s;
        &self.options[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// Log weight of `a` under this problem's (per camera) weights; `None`
    /// when it takes a detection twice in one camera or an option the
    /// problem does not have.
    pub fn log_weight(&self, a: &[u32]) -> Option<f64> {
        let mut used: Vec<FastSet<u32>> = vec![FastSet::default(); self.cameras];
        let mut total = 0.0;
        for i in 0..self.tracks {
            let picks = &a[i * self.cameras..(i + 1) * self.cameras];
            if picks.iter().all(|&p| p == DEAD) {
                total += self.survive[i][1];
                continue;
            }
            total += self.survive[i][0];
            for (s, &p) in picks.iter().enumerate() {
                let (_, w) = self.options_of(i, s).iter().find(|o| o.0 == p)?;
                if p != MISS && !used[s].insert(p) {
                    return None;
                }
                total += w;
            }
        }
        Some(total)
    }
}

/// The best joint assignment when every camera is solved on its own: each
/// camera's optimal assignment of the tracks (its pick against its miss),
/// then death for a track that took nothing and would rather die. Row-major
/// `tracks x cameras`.
pub fn best_by_camera(p: &JointProblem, solver: &mut lap::Solver) -> Vec<u32> {
    let (n, cams) = (p.tracks, p.cameras);
    let mut out = vec![MISS; n * cams];
    let mut cost = Vec::new();
    let mut rows: Vec<usize> = Vec::new();
    let mut cols: Vec<u32> = Vec::new();
    for s in 0..cams {
        // Only the tracks with a pair worth more than their miss, and only
        // the detections of those pairs, enter the camera's assignment.
        rows.clear();
        cols.clear();
        for i in 0..n {
            let opts = p.options_of(i, s);
            let mut any = false;
            for &(j, w) in &opts[1..] {
                if w > opts[0].1 {
                    any = true;
                    cols.push(j);
                }
            }
            if any {
                rows.push(i);
            }
        }
        if rows.is_empty() {
            continue;
        }
        cols.sort_unstable();
        cols.dedup();
        let (r, m) = (rows.len(), cols.len());
        let width = m + r;
        cost.clear();
        cost.resize(r * width, f64::INFINITY);
        for (a, &i) in rows.iter().enumerate() {
            let opts = p.options_of(i, s);
            let miss = opts[0].1;
            cost[a * width + m + a] = 0.0;
            for &(j, w) in &opts[1..] {
                if w > miss {
                    let c = cols.binary_search(&j).expect("collected above");
                    cost[a * width + c] = miss - w;
                }
            }
        }
        for (a, col) in solver.solve(&cost, r, width).iter().enumerate() {
            if let Some(c) = col.filter(|&c| c < m) {
                out[rows[a] * cams + s] = cols[c];
            }
        }
    }
    die_if_likelier(p, &mut out);
    out
}

/// Death for each track of `out` that takes nothing and would rather die.
fn die_if_likelier(p: &JointProblem, out: &mut [u32]) {
    let cams = p.cameras;
    for i in 0..p.tracks {
        let picks = &mut out[i * cams..(i + 1) * cams];
        if picks.iter().all(|&x| x == MISS) {
            let alive: f64 =
                p.survive[i][0] + (0..cams).map(|s| p.options_of(i, s)[0].1).sum::<f64>();
            if p.survive[i][1] > alive {
                picks.fill(DEAD);
            }
        }
    }
}

/// A good joint assignment without solving assignment problems: each
/// camera's pairs taken greedily, the most valuable (against the track's
/// miss) first; then death as in [`best_by_camera`]. Cheap starts for the
/// many hypotheses of low weight, whose children rarely survive.
pub fn greedy_by_camera(p: &JointProblem) -> Vec<u32> {
    let (n, cams) = (p.tracks, p.cameras);
    let mut out = vec![MISS; n * cams];
    let mut gains: Vec<(f64, usize, u32)> = Vec::new();
    let mut used: FastSet<u32> = FastSet::default();
    for s in 0..cams {
        gains.clear();
        used.clear();
        for i in 0..n {
            let opts = p.options_of(i, s);
            gains.extend(
                opts[1..]
                    .iter()
                    .filter(|o| o.1 > opts[0].1)
                    .map(|&(j, w)| (w - opts[0].1, i, j)),
            );
        }
        gains.sort_by(|a, b| b.0.total_cmp(&a.0).then((a.1, a.2).cmp(&(b.1, b.2))));
        for &(_, i, j) in &gains {
            if out[i * cams + s] == MISS && used.insert(j) {
                out[i * cams + s] = j;
            }
        }
    }
    die_if_likelier(p, &mut out);
    out
}

/// Draws joint assignments by Gibbs sampling from `start` (a valid joint
/// assignment, e.g. [`best_by_camera`]): `sweeps` passes over the tracks,
/// one draw kept after each. Returns the distinct assignments seen, `start`
/// first, in the order first seen: a deterministic function of the problem,
/// `start`, `sweeps`, the generator's state and `correction`.
///
/// `correction(i, picks)` is what track `i`'s weight with these picks
/// (one per camera) has beyond the sum of its per-camera option weights:
/// for boxes, the joint likelihood across cameras against the product of
/// the single ones. Each camera's pick is drawn from its conditional with
/// the correction, so the draws gather where the cameras agree; whether
/// the track is alive is drawn from the per-camera weights alone (the
/// correction's normaliser over every combination is not at hand), which
/// only shapes the proposal: the caller weighs each draw exactly.
pub fn sample(
    p: &JointProblem,
    start: &[u32],
    sweeps: usize,
    rng: &mut Rng,
    correction: &mut dyn FnMut(usize, &[u32]) -> f64,
) -> Vec<Vec<u32>> {
    let (n, cams) = (p.tracks, p.cameras);
    let mut seen: FastSet<Vec<u32>> = FastSet::default();
    let mut out = vec![start.to_vec()];
    seen.insert(start.to_vec());
    if n == 0 {
        return out;
    }
    // Which track holds each detection of each camera (or none).
    let offsets: Vec<usize> = std::iter::once(0)
        .chain(p.detections.iter().scan(0, |acc, &m| {
            *acc += m;
            Some(*acc)
        }))
        .collect();
    let mut holder = vec![u32::MAX; offsets[cams]];
    let mut state = start.to_vec();
    for i in 0..n {
        for s in 0..cams {
            let j = state[i * cams + s];
            if j != MISS && j != DEAD {
                holder[offsets[s] + j as usize] = i as u32;
            }
        }
    }
    // Each (track, camera)'s option weights relative to its best, so that
    // the alive draw sums without exponentials: `lin = exp(w - top)`.
    let top: Vec<f64> = (0..n * cams)
        .map(|k| {
            p.options[p.start[k] as usize..p.start[k + 1] as usize]
                .iter()
                .map(|o| o.1)
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let lin: Vec<f64> = (0..n * cams)
        .flat_map(|k| {
            let t = top[k];
            p.options[p.start[k] as usize..p.start[k + 1] as usize]
                .iter()
                .map(move |o| (o.1 - t).exp())
        })
        .collect();
    let mut sums = vec![0.0; cams];
    let mut picks = vec![MISS; cams];
    let mut weights: Vec<f64> = Vec::new();
    let mut exps: Vec<f64> = Vec::new();
    for _ in 0..sweeps {
        for i in 0..n {
            // Release the track's own picks; what stays held is the others'.
            for s in 0..cams {
                let j = state[i * cams + s];
                if j != MISS && j != DEAD {
                    holder[offsets[s] + j as usize] = u32::MAX;
                }
            }
            let free = |holder: &[u32], s: usize, j: u32| {
                j == MISS || holder[offsets[s] + j as usize] == u32::MAX
            };
            // ln of the track's weight alive: P_S times, per camera, the sum
            // over the options the others leave free.
            let mut alive = p.survive[i][0];
            let mut product = 1.0;
            for (s, sum) in sums.iter_mut().enumerate() {
                let k = i * cams + s;
                let range = p.start[k] as usize..p.start[k + 1] as usize;
                *sum = p.options[range.clone()]
                    .iter()
                    .zip(&lin[range])
                    .filter(|(o, _)| free(&holder, s, o.0))
                    .map(|(_, l)| l)
                    .sum();
                alive += top[k];
                product *= *sum;
            }
            alive += if product.is_normal() {
                product.ln()
            } else {
                sums.iter().map(|s| s.ln()).sum()
            };
            let dead = p.survive[i][1];
            // P(alive) = 1 / (1 + e^(dead - alive)).
            let p_alive = 1.0 / (1.0 + (dead - alive).exp());
            if rng.uniform() >= p_alive {
                state[i * cams..(i + 1) * cams].fill(DEAD);
                continue;
            }
            // The picks, camera by camera, each given the others.
            for (s, pick) in picks.iter_mut().enumerate() {
                let j = state[i * cams + s];
                *pick = if j == DEAD { MISS } else { j };
            }
            for s in 0..cams {
                let k = i * cams + s;
                let options = &p.options[p.start[k] as usize..p.start[k + 1] as usize];
                // One free option (the miss, at least, always is) leaves no
                // choice: its weight is not needed. The draw is taken all
                // the same, so that the stream does not depend on it.
                let mut free_options = options.iter().filter(|o| free(&holder, s, o.0));
                let only = match (free_options.next(), free_options.next()) {
                    (Some(&(j, _)), None) => Some(j),
                    _ => None,
                };
                if let Some(j) = only {
                    rng.uniform();
                    picks[s] = j;
                    continue;
                }
                weights.clear();
                let mut best = f64::NEG_INFINITY;
                for &(j, w) in options {
                    let v = if free(&holder, s, j) {
                        picks[s] = j;
                        w + correction(i, &picks)
                    } else {
                        f64::NEG_INFINITY
                    };
                    best = best.max(v);
                    weights.push(v);
                }
                // Each weight's exponential once, for the sum and the pick.
                exps.clear();
                exps.extend(weights.iter().map(|v| (v - best).exp()));
                let total: f64 = exps.iter().sum();
                let mut u = rng.uniform() * total;
                let mut chosen = MISS;
                for ((&(j, _), &v), &e) in options.iter().zip(&weights).zip(&exps) {
                    if v == f64::NEG_INFINITY {
                        continue;
                    }
                    chosen = j;
                    u -= e;
                    if u < 0.0 {
                        break;
                    }
                }
                picks[s] = chosen;
            }
            for (s, &j) in picks.iter().enumerate() {
                state[i * cams + s] = j;
                if j != MISS {
                    holder[offsets[s] + j as usize] = i as u32;
                }
            }
        }
        if !seen.contains(&state) {
            seen.insert(state.clone());
            out.push(state.clone());
        }
    }
    out
}

/// `ln sum exp(x)` of a non-empty sequence (`-inf` for an empty one).
pub fn log_sum_exp(xs: impl Iterator<Item = f64> + Clone) -> f64 {
    let max = xs.clone().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return max;
    }
    max + xs.map(|x| (x - max).exp()).sum::<f64>().ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Two tracks, two cameras with two detections each; track 0 prefers
    /// detection 0, track 1 detection 1, with a real alternative.
    fn problem() -> JointProblem {
        let mut p = JointProblem::new(vec![2, 2]);
        p.push_track([(0.9f64).ln(), (0.1f64).ln()]);
        p.push_camera((0.1f64).ln(), [(0, 2.0), (1, 0.5)]);
        p.push_camera((0.1f64).ln(), [(0, 1.0)]);
        p.push_track([(0.95f64).ln(), (0.05f64).ln()]);
        p.push_camera((0.2f64).ln(), [(0, 1.5), (1, 1.8)]);
        p.push_camera((0.3f64).ln(), [(0, 0.2), (1, 1.1)]);
        p
    }

    /// Every valid joint assignment of `p` with its probability.
    fn exact(p: &JointProblem) -> HashMap<Vec<u32>, f64> {
        let per_track: Vec<Vec<Vec<u32>>> = (0..p.tracks)
            .map(|i| {
                let mut all: Vec<Vec<u32>> = vec![vec![DEAD; p.cameras]];
                let mut combos: Vec<Vec<u32>> = vec![vec![]];
                for s in 0..p.cameras {
                    combos = combos
                        .into_iter()
                        .flat_map(|c| {
                            p.options_of(i, s).iter().map(move |o| {
                                let mut c = c.clone();
                                c.push(o.0);
                                c
                            })
                        })
                        .collect();
                }
                all.extend(combos);
                all
            })
            .collect();
        let mut joint: Vec<Vec<u32>> = vec![vec![]];
        for t in &per_track {
            joint = joint
                .into_iter()
                .flat_map(|a| {
                    t.iter().map(move |b| {
                        let mut a = a.clone();
                        a.extend(b);
                        a
                    })
                })
                .collect();
        }
        let weights: Vec<(Vec<u32>, f64)> = joint
            .into_iter()
            .filter_map(|a| p.log_weight(&a).map(|w| (a, w.exp())))
            .collect();
        let total: f64 = weights.iter().map(|w| w.1).sum();
        weights.into_iter().map(|(a, w)| (a, w / total)).collect()
    }

    #[test]
    fn draws_follow_the_joint_distribution() {
        let p = problem();
        let truth = exact(&p);
        let start = best_by_camera(&p, &mut lap::Solver::new());
        assert!(p.log_weight(&start).is_some());
        // Count every draw (not only the distinct ones) over a long chain.
        let mut rng = Rng::new(11);
        let mut counts: HashMap<Vec<u32>, usize> = HashMap::new();
        let mut state = start.clone();
        let n = 60_000;
        for _ in 0..n {
            let draws = sample(&p, &state, 1, &mut rng, &mut |_, _| 0.0);
            // One sweep returns `[state]` when it drew `state` again, else
            // `[state, draw]`: the draw is the last either way.
            state = draws.last().unwrap().clone();
            *counts.entry(state.clone()).or_default() += 1;
        }
        for (a, &prob) in &truth {
            let got = *counts.get(a).unwrap_or(&0) as f64 / n as f64;
            assert!(
                (got - prob).abs() < 0.01 + 0.05 * prob,
                "{a:?}: sampled {got:.4}, exact {prob:.4}"
            );
        }
    }

    #[test]
    fn no_detection_is_taken_twice_and_the_start_comes_first() {
        let p = problem();
        let start = best_by_camera(&p, &mut lap::Solver::new());
        let draws = sample(&p, &start, 200, &mut Rng::new(3), &mut |_, _| 0.0);
        assert_eq!(draws[0], start);
        let distinct: std::collections::HashSet<&Vec<u32>> = draws.iter().collect();
        assert_eq!(distinct.len(), draws.len());
        assert!(draws.len() > 3, "{}", draws.len());
        for d in &draws {
            assert!(p.log_weight(d).is_some(), "{d:?}");
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_draws() {
        let p = problem();
        let start = best_by_camera(&p, &mut lap::Solver::new());
        let a = sample(&p, &start, 50, &mut Rng::new(9), &mut |_, _| 0.0);
        let b = sample(&p, &start, 50, &mut Rng::new(9), &mut |_, _| 0.0);
        assert_eq!(a, b);
    }

    #[test]
    fn best_by_camera_takes_the_optimum_of_each_camera() {
        let p = problem();
        let best = best_by_camera(&p, &mut lap::Solver::new());
        // Camera 0: (0,0)+(1,1) = 3.8 beats (0,1)+(1,0) = 2.0; camera 1:
        // track 0 takes 0 and track 1 takes 1.
        assert_eq!(best, vec![0, 0, 1, 1]);
    }

    #[test]
    fn greedy_takes_the_most_valuable_pairs_first() {
        let p = problem();
        // Camera 0: (0,0) gains 2 - ln 0.1 = 4.3, (1,1) 1.8 - ln 0.2 = 3.4;
        // the same choice as the optimum here.
        assert_eq!(
            greedy_by_camera(&p),
            best_by_camera(&p, &mut lap::Solver::new())
        );
    }

    #[test]
    fn a_track_that_takes_nothing_dies_when_death_is_likelier() {
        let mut p = JointProblem::new(vec![0]);
        p.push_track([(0.5f64).ln(), (0.5f64).ln()]);
        p.push_camera((0.05f64).ln(), []);
        assert_eq!(best_by_camera(&p, &mut lap::Solver::new()), vec![DEAD]);
    }

    #[test]
    fn log_sum_exp_is_stable() {
        let v = [1000.0, 1000.0];
        assert!((log_sum_exp(v.iter().copied()) - (1000.0 + 2f64.ln())).abs() < 1e-12);
        assert_eq!(log_sum_exp([].iter().copied()), f64::NEG_INFINITY);
    }
}
