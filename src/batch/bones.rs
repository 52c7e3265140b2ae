//! A body that keeps its shape: each person's bone lengths, estimated over
//! the whole track, as a soft constraint on every smoothed pose.
//!
//! A pose's joints have independent Gaussians from the smoother (the filter
//! never couples them). With the person's bone lengths `L_b`, the pose is
//! the maximum a posteriori estimate of
//!
//! `sum_j |x_j - m_j|^2_(P_j^-1) + sum_b (|x_a - x_b| - L_b)^2 / s_b^2`
//!
//! found by Newton's method (the curvature across a bone kept only where
//! it pulls, so that every system stays positive definite). The bones of a skeleton form a tree (BODY_25's
//! limbs do; a limb that would close a cycle, as COCO's shoulder-shoulder
//! and hip-hip links, is left out), so each Newton system is solved
//! exactly by eliminating the joints from the leaves to the root and back,
//! in time linear in the number of joints; the same two passes give each
//! joint's posterior covariance, which says how confidently the smoothed
//! neighbours and the bones place a joint that no camera saw.
//!
//! A bone's length is the median, over the frames in which both its joints
//! were triangulated, of the distance of their smoothed positions; its
//! spread `s_b^2 = bone_std^2 + var(median)`: `bone_std` is how much the
//! distance of two keypoints really changes as a person moves (keypoints
//! are not rigid joint centres), the second term how well the track knows
//! the length.

use crate::numeric::median;
use nalgebra::{Matrix3, Vector3};

/// A spanning forest of a skeleton's limbs: each joint's parent (`None`
/// for a root) and an order in which every parent comes before its
/// children.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Per joint, its parent.
    pub parent: Vec<Option<usize>>,
    /// Every joint, parents before children.
    pub order: Vec<usize>,
}

impl Tree {
    /// The breadth-first spanning forest of `limbs` over `joints` joints,
    /// rooted at the lowest-numbered joint of each component; limbs that
    /// would close a cycle, and limbs naming a joint out of range, are left
    /// out.
    pub fn new(joints: usize, limbs: &[(usize, usize)]) -> Tree {
        let mut adjacent = vec![Vec::new(); joints];
        for &(a, b) in limbs {
            if a < joints && b < joints && a != b {
                adjacent[a].push(b);
                adjacent[b].push(a);
            }
        }
        let mut parent = vec![None; joints];
        let mut seen = vec![false; joints];
        let mut order = Vec::with_capacity(joints);
        for root in 0..joints {
            if seen[root] {
                continue;
            }
            seen[root] = true;
            let start = order.len();
            order.push(root);
            let mut next = start;
            while next < order.len() {
                let j = order[next];
                next += 1;
                for &k in &adjacent[j] {
                    if !seen[k] {
                        seen[k] = true;
                        parent[k] = Some(j);
                        order.push(k);
                    }
                }
            }
        }
        Tree { parent, order }
    }
}

/// One bone's length and the variance of the constraint (m, m^2).
pub type Bone = Option<(f64, f64)>;

/// Fewest frames with both joints triangulated for a bone's length to be
/// estimated: a median of fewer is one frame's noise.
pub const MIN_BONE_FRAMES: usize = 5;

/// Each joint's bone to its parent in `tree` (`None` for roots and for
/// bones with fewer than [`MIN_BONE_FRAMES`] frames in `lengths`), from the
/// per-joint lists of the bone's length in the frames where both of its
/// joints were triangulated.
pub fn bones(tree: &Tree, lengths: &mut [Vec<f64>], bone_std: f64) -> Vec<Bone> {
    tree.parent
        .iter()
        .zip(lengths.iter_mut())
        .map(|(parent, l)| {
            if parent.is_none() || l.len() < MIN_BONE_FRAMES {
                return None;
            }
            let median = median(l);
            let mut dev: Vec<f64> = l.iter().map(|x| (x - median).abs()).collect();
            // The robust std, and the variance of a median of n samples
            // (pi / 2 that of a mean).
            let std = 1.4826 * self::median(&mut dev);
            let var_median = std::f64::consts::FRAC_PI_2 * std * std / l.len() as f64;
            // A floor of (0.1 mm)^2: a length known exactly (bone_std 0,
            // identical samples) must not divide by zero.
            Some((median, (bone_std * bone_std + var_median).max(1e-8)))
        })
        .collect()
}

/// Newton iterations at most: the bones are short and the residuals small,
/// so two or three steps converge to a millimetre.
const ITERATIONS: usize = 8;

/// Stop when no joint moved more than this in an iteration (m): a
/// millimetre, far below the keypoints' errors (centimetres).
const CONVERGED: f64 = 1e-3;

/// Precision given to a joint whose covariance cannot be inverted
/// (1/m^2): it follows its bones alone.
const VAGUE_PRECISION: f64 = 1e-6;

/// One pose for [`constrain_poses`]: the smoothed joint positions (moved
/// in place to the constrained ones), their covariances, and whether the
/// marginal covariances are asked for.
#[derive(Debug, Clone)]
pub struct Pose {
    /// Joint positions.
    pub means: Vec<Vector3<f64>>,
    /// Joint covariances; with `marginals`, replaced by the posterior ones.
    pub covs: Vec<Matrix3<f64>>,
    /// Whether to compute the posterior covariances.
    pub marginals: bool,
}

/// Constrains one pose: `means` (the smoothed joint positions, moved in
/// place to the constrained ones) with covariances `covs`, and `bones` as
/// [`bones`] gives them. Returns each joint's posterior covariance at the
/// constrained positions; with `marginals` false they are not computed
/// (the pass stops a step earlier, within the convergence tolerance) and
/// `covs` comes back as given.
pub fn constrain(
    tree: &Tree,
    bones: &[Bone],
    means: &mut [Vector3<f64>],
    covs: &[Matrix3<f64>],
    marginals: bool,
) -> Vec<Matrix3<f64>> {
    let mut pose = [Pose {
        means: means.to_vec(),
        covs: covs.to_vec(),
        marginals,
    }];
    constrain_poses(tree, bones, &mut pose);
    let [pose] = pose;
    means.copy_from_slice(&pose.means);
    pose.covs
}

/// Poses solved side by side by [`constrain_poses`]: four `f64` lanes.
pub const LANES: usize = 4;

/// One number of each pose of a group.
type Lanes = [f64; LANES];

/// [`constrain`] of several poses of one person (one tree, one set of
/// bones), in place.
///
/// The poses go through the Newton iterations [`LANES`] at a time, each
/// number of the solve held for every pose of the group side by side, so
/// that each operation is one vector operation over the group; on a CPU
/// with AVX2 four lanes wide ([`crate::numeric::simd`]). A pose whose
/// iterations end (converged, or its system singular) keeps its point
/// while the others go on: every pose's arithmetic is that of its own
/// solve.
pub fn constrain_poses(tree: &Tree, bones: &[Bone], poses: &mut [Pose]) {
    if bones.iter().all(Option::is_none) {
        return;
    }
    for group in poses.chunks_mut(LANES) {
        #[cfg(target_arch = "x86_64")]
        if crate::numeric::simd::has_avx2() {
            // SAFETY: the CPU has AVX2, checked just above.
            unsafe { solve_avx2(tree, bones, group) };
            continue;
        }
        solve(tree, bones, group);
    }
}

/// [`solve`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_avx2(tree: &Tree, bones: &[Bone], group: &mut [Pose]) {
    solve(tree, bones, group)
}

/// The Newton iterations of at most [`LANES`] poses (a missing lane
/// repeats the first pose and is not written).
#[inline(always)]
fn solve(tree: &Tree, bones: &[Bone], group: &mut [Pose]) {
    let lanes = group.len().min(LANES);
    let n = group[0].means.len();
    let pose = |l: usize| &group[if l < lanes { l } else { 0 }];
    let lanes_of = |f: &dyn Fn(&Pose) -> f64| -> Lanes { std::array::from_fn(|l| f(pose(l))) };
    let prior: Vec<[Lanes; 3]> = (0..n)
        .map(|j| std::array::from_fn(|a| lanes_of(&|q| q.means[j][a])))
        .collect();
    let precision: Vec<[Lanes; 6]> = (0..n)
        .map(|j| {
            let each: [Sym; LANES] = std::array::from_fn(|l| {
                pose(l).covs[j]
                    .try_inverse()
                    .filter(|p| p.iter().all(|v| v.is_finite()))
                    .map_or(
                        [
                            VAGUE_PRECISION,
                            0.0,
                            0.0,
                            VAGUE_PRECISION,
                            0.0,
                            VAGUE_PRECISION,
                        ],
                        |p| sym_of(&p),
                    )
            });
            std::array::from_fn(|k| std::array::from_fn(|l| each[l][k]))
        })
        .collect();
    let marginals: [bool; LANES] = std::array::from_fn(|l| pose(l).marginals);
    let mut x = prior.clone();
    // The Newton system, solved on the tree. Every block is a symmetric
    // 3x3 (six numbers); a bone's Hessian block is `alpha u u^T + beta I`
    // (the coupling with its parent is minus that), kept as (alpha, beta,
    // u) so that folding a joint into its parent and the step back take a
    // few vector products instead of 3x3 matrix products. A bone too short
    // to have a direction in a pose adds nothing there (`has` false).
    let zero3 = [[0.0; LANES]; 3];
    let mut h = vec![[[0.0; LANES]; 6]; n];
    let mut g = vec![zero3; n];
    let mut coupling: Vec<Coupling> = vec![Coupling::default(); n];
    let mut inv = vec![[[0.0; LANES]; 6]; n];
    let mut step = vec![zero3; n];
    // Per lane: still iterating, and the marginals computed at its end.
    let mut active = [true; LANES];
    let mut marginal: Vec<Option<Vec<Matrix3<f64>>>> = vec![None; LANES];
    // The last pass only computes the marginals at the final point: its
    // step is below the tolerance, or the iterations are spent.
    for pass in 0..=ITERATIONS {
        if !active.iter().any(|&a| a) {
            break;
        }
        for j in 0..n {
            h[j] = precision[j];
            let d = sub3(&x[j], &prior[j]);
            g[j] = sym_mul(&precision[j], &d);
            coupling[j] = Coupling::default();
        }
        for j in 0..n {
            let (Some(p), Some((length, var))) = (tree.parent[j], bones[j]) else {
                continue;
            };
            let d = sub3(&x[j], &x[p]);
            let norm = dot3(&d, &d).map(f64::sqrt);
            // Branch-free over the lanes: a lane whose bone has no
            // direction gets zeros, which add nothing.
            let has: [bool; LANES] = std::array::from_fn(|l| norm[l] >= 1e-9 || norm[l].is_nan());
            let keep =
                |v: Lanes| -> Lanes { std::array::from_fn(|l| if has[l] { v[l] } else { 0.0 }) };
            let u: [Lanes; 3] =
                std::array::from_fn(|a| keep(std::array::from_fn(|l| d[a][l] / norm[l])));
            let residual: Lanes = std::array::from_fn(|l| norm[l] - length);
            // The Hessian of (|d| - L)^2 / 2 var: u u^T / var, plus the
            // curvature of |d| across the bone, (I - u u^T) (|d| - L) /
            // (|d| var), where it pulls (a stretched bone; a compressed
            // one's would make the system indefinite).
            let across: Lanes = std::array::from_fn(|l| residual[l].max(0.0) / norm[l]);
            let alpha = keep(std::array::from_fn(|l| (1.0 - across[l]) / var));
            let beta = keep(std::array::from_fn(|l| across[l] / var));
            let r = keep(std::array::from_fn(|l| residual[l] / var));
            let block = rank_one_lanes(&alpha, &u, &beta);
            for k in 0..6 {
                for l in 0..LANES {
                    h[j][k][l] += block[k][l];
                    h[p][k][l] += block[k][l];
                }
            }
            for a in 0..3 {
                for l in 0..LANES {
                    g[j][a][l] += u[a][l] * r[l];
                    g[p][a][l] -= u[a][l] * r[l];
                }
            }
            coupling[j] = Coupling {
                alpha,
                beta,
                u,
                has,
            };
        }
        // Leaves to roots: fold each joint into its parent (the Schur
        // complement with the coupling -B: H_p - B H^-1 B, g_p + B H^-1 g;
        // zero where a lane has no bone, its inverse being finite).
        for &j in tree.order.iter().rev() {
            let (i, ok) = sym_inverse(&h[j]);
            for l in 0..LANES {
                if !ok[l] && active[l] {
                    // As alone: the pose keeps its point and its covariances.
                    active[l] = false;
                }
            }
            inv[j] = i;
            let Some(p) = tree.parent[j] else { continue };
            let c = &coupling[j];
            let (u, alpha, beta) = (&c.u, &c.alpha, &c.beta);
            let w = sym_mul(&i, u);
            let ig = sym_mul(&i, &g[j]);
            let uw = dot3(u, &w);
            let uig = dot3(u, &ig);
            let a2: Lanes = std::array::from_fn(|l| alpha[l] * alpha[l] * uw[l]);
            let ab: Lanes = std::array::from_fn(|l| alpha[l] * beta[l]);
            let b2: Lanes = std::array::from_fn(|l| beta[l] * beta[l]);
            let mut k = 0;
            for r in 0..3 {
                for col in r..3 {
                    for l in 0..LANES {
                        h[p][k][l] -= a2[l] * u[r][l] * u[col][l]
                            + ab[l] * (u[r][l] * w[col][l] + w[r][l] * u[col][l])
                            + b2[l] * i[k][l];
                    }
                    k += 1;
                }
            }
            let aug: Lanes = std::array::from_fn(|l| alpha[l] * uig[l]);
            for r in 0..3 {
                for l in 0..LANES {
                    g[p][r][l] += aug[l] * u[r][l] + beta[l] * ig[r][l];
                }
            }
        }
        // Roots to leaves: the step, H^-1 (B s_parent - g).
        let mut moved = [0.0f64; LANES];
        for &j in &tree.order {
            let mut pull = g[j].map(|v| v.map(|x| -x));
            if let Some(p) = tree.parent[j] {
                let c = &coupling[j];
                let sp = step[p];
                let us = dot3(&c.u, &sp);
                for r in 0..3 {
                    for l in 0..LANES {
                        let v = c.alpha[l] * us[l] * c.u[r][l] + c.beta[l] * sp[r][l] - g[j][r][l];
                        pull[r][l] = if c.has[l] { v } else { pull[r][l] };
                    }
                }
            }
            let s = sym_mul(&inv[j], &pull);
            let size = dot3(&s, &s);
            for l in 0..LANES {
                moved[l] = moved[l].max(size[l].sqrt());
            }
            step[j] = s;
        }
        for l in 0..LANES {
            if !active[l] {
                continue;
            }
            let last = moved[l] < CONVERGED || pass == ITERATIONS;
            if last {
                if marginals[l] {
                    marginal[l] = Some(marginals_of(tree, &inv, &coupling, &pose(l).covs, l));
                }
                active[l] = false;
                continue;
            }
            for (x, s) in x.iter_mut().zip(&step) {
                for a in 0..3 {
                    x[a][l] += s[a][l];
                }
            }
            if !marginals[l] && moved[l] < 10.0 * CONVERGED {
                // The next step would be below the tolerance: this point
                // is the answer, and its marginals are not asked for.
                active[l] = false;
            }
        }
    }
    for (l, q) in group.iter_mut().enumerate().take(lanes) {
        for (m, x) in q.means.iter_mut().zip(&x) {
            *m = Vector3::new(x[0][l], x[1][l], x[2][l]);
        }
        if let Some(m) = marginal[l].take() {
            q.covs = m;
        }
    }
}

/// A bone's Hessian block `alpha u u^T + beta I` in each lane, where `has`.
#[derive(Debug, Clone, Copy, Default)]
struct Coupling {
    alpha: Lanes,
    beta: Lanes,
    u: [Lanes; 3],
    has: [bool; LANES],
}

/// Each joint's marginal covariance of lane `l` at the final point of its
/// solve, from its inverses and couplings (`covs`: where the solve has
/// none, the prior's).
fn marginals_of(
    tree: &Tree,
    inv: &[[Lanes; 6]],
    coupling: &[Coupling],
    covs: &[Matrix3<f64>],
    l: usize,
) -> Vec<Matrix3<f64>> {
    let mut marginal = covs.to_vec();
    for &j in &tree.order {
        let i = matrix_of(&inv[j].map(|v| v[l]));
        let c = &coupling[j];
        let m = match tree.parent[j] {
            Some(p) if c.has[l] => {
                let u = c.u.map(|v| v[l]);
                let k = i * matrix_of(&rank_one(c.alpha[l], &u, c.beta[l]));
                i + k * marginal[p] * k.transpose()
            }
            _ => i,
        };
        marginal[j] = (m + m.transpose()) * 0.5;
    }
    marginal
}

/// `alpha u u^T + beta I` in every lane.
#[inline(always)]
fn rank_one_lanes(alpha: &Lanes, u: &[Lanes; 3], beta: &Lanes) -> [Lanes; 6] {
    let e = |r: usize, c: usize, diagonal: bool| -> Lanes {
        std::array::from_fn(|l| {
            let v = alpha[l] * u[r][l] * u[c][l];
            if diagonal {
                v + beta[l]
            } else {
                v
            }
        })
    };
    [
        e(0, 0, true),
        e(0, 1, false),
        e(0, 2, false),
        e(1, 1, true),
        e(1, 2, false),
        e(2, 2, true),
    ]
}

#[inline(always)]
fn sub3(a: &[Lanes; 3], b: &[Lanes; 3]) -> [Lanes; 3] {
    std::array::from_fn(|k| std::array::from_fn(|l| a[k][l] - b[k][l]))
}

#[inline(always)]
fn dot3(a: &[Lanes; 3], b: &[Lanes; 3]) -> Lanes {
    std::array::from_fn(|l| a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l])
}

/// `A v` in every lane.
#[inline(always)]
fn sym_mul(a: &[Lanes; 6], v: &[Lanes; 3]) -> [Lanes; 3] {
    let row = |x: usize, y: usize, z: usize| -> Lanes {
        std::array::from_fn(|l| a[x][l] * v[0][l] + a[y][l] * v[1][l] + a[z][l] * v[2][l])
    };
    [row(0, 1, 2), row(1, 3, 4), row(2, 4, 5)]
}

/// The inverse by cofactors in every lane, and per lane whether the
/// determinant is not zero.
#[inline(always)]
fn sym_inverse(a: &[Lanes; 6]) -> ([Lanes; 6], [bool; LANES]) {
    let minor = |p: usize, q: usize, r: usize, t: usize| -> Lanes {
        std::array::from_fn(|l| a[p][l] * a[q][l] - a[r][l] * a[t][l])
    };
    let (c00, c01, c02) = (minor(3, 5, 4, 4), minor(2, 4, 1, 5), minor(1, 4, 2, 3));
    let det: Lanes =
        std::array::from_fn(|l| a[0][l] * c00[l] + a[1][l] * c01[l] + a[2][l] * c02[l]);
    let r: Lanes = det.map(|d| 1.0 / d);
    let times = |c: Lanes| -> Lanes { std::array::from_fn(|l| c[l] * r[l]) };
    let out = [
        times(c00),
        times(c01),
        times(c02),
        times(minor(0, 5, 2, 2)),
        times(minor(1, 2, 0, 4)),
        times(minor(0, 3, 1, 1)),
    ];
    (out, det.map(|d| d != 0.0))
}

/// A 3-vector.
type V3 = [f64; 3];

/// A symmetric 3x3 matrix by its upper triangle: `[a00, a01, a02, a11,
/// a12, a22]`.
type Sym = [f64; 6];

/// `alpha u u^T + beta I`.
fn rank_one(alpha: f64, u: &V3, beta: f64) -> Sym {
    [
        alpha * u[0] * u[0] + beta,
        alpha * u[0] * u[1],
        alpha * u[0] * u[2],
        alpha * u[1] * u[1] + beta,
        alpha * u[1] * u[2],
        alpha * u[2] * u[2] + beta,
    ]
}

/// The symmetric part of `m` (its mean with its transpose).
fn sym_of(m: &Matrix3<f64>) -> Sym {
    let s = |r: usize, c: usize| 0.5 * (m[(r, c)] + m[(c, r)]);
    [s(0, 0), s(0, 1), s(0, 2), s(1, 1), s(1, 2), s(2, 2)]
}

fn matrix_of(a: &Sym) -> Matrix3<f64> {
    Matrix3::new(a[0], a[1], a[2], a[1], a[3], a[4], a[2], a[4], a[5])
}

/// The largest standard deviation of a 3x3 covariance (m): the square root
/// of its largest eigenvalue.
pub fn largest_std(cov: &Matrix3<f64>) -> f64 {
    cov.symmetric_eigenvalues().max().max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body25_limbs_are_a_tree_and_coco_loses_its_cycles() {
        let b = crate::model::skeleton::Skeleton::body25();
        let t = Tree::new(25, &b.limbs);
        assert_eq!(t.parent.iter().filter(|p| p.is_none()).count(), 1);
        assert_eq!(b.limbs.len(), 24);
        let c = crate::model::skeleton::Skeleton::coco17();
        let t = Tree::new(17, &c.limbs);
        // One component, 16 bones of COCO's 19 limbs.
        assert_eq!(t.parent.iter().filter(|p| p.is_some()).count(), 16);
        // Parents come first.
        for (k, &j) in t.order.iter().enumerate() {
            if let Some(p) = t.parent[j] {
                assert!(t.order[..k].contains(&p));
            }
        }
    }

    #[test]
    fn bone_lengths_are_robust_medians() {
        let t = Tree::new(2, &[(0, 1)]);
        let mut lengths = vec![vec![], vec![0.30, 0.31, 0.29, 0.30, 0.95, 0.30]];
        let b = bones(&t, &mut lengths, 0.02);
        assert_eq!(b[0], None);
        let (l, var) = b[1].unwrap();
        assert!((l - 0.30).abs() < 1e-12, "{l}");
        assert!((0.02 * 0.02..0.0005).contains(&var), "{var}");
        let mut few = vec![vec![], vec![0.3; MIN_BONE_FRAMES - 1]];
        assert_eq!(bones(&t, &mut few, 0.02)[1], None);
    }

    /// Two joints 0.4 m apart whose bone is 0.3 m: equally certain, both
    /// move 5 cm towards each other; a certain and a vague one: the vague
    /// one moves.
    #[test]
    fn a_stretched_bone_is_shortened_by_the_less_certain_joint() {
        let t = Tree::new(2, &[(0, 1)]);
        let bones = vec![None, Some((0.3, 1e-6))];
        let start = [Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.4, 0.0, 1.0)];
        let mut m = start;
        let same = [Matrix3::identity() * 0.01; 2];
        constrain(&t, &bones, &mut m, &same, true);
        assert!(
            (m[0].x - 0.05).abs() < 1e-3 && (m[1].x - 0.35).abs() < 1e-3,
            "{m:?}"
        );
        let mut m = start;
        let covs = [Matrix3::identity() * 1e-4, Matrix3::identity() * 1.0];
        let post = constrain(&t, &bones, &mut m, &covs, true);
        assert!(m[0].x.abs() < 1e-3 && (m[1].x - 0.3).abs() < 1e-3, "{m:?}");
        // The vague joint is now certain along the bone; across it, the
        // tension of the bone (its prior pulls it back with 0.1 / 1 m^2)
        // adds 0.1 / 0.3 to its precision of 1: variance 0.75.
        assert!(post[1][(0, 0)] < 1e-3, "{post:?}");
        assert!((post[1][(1, 1)] - 0.75).abs() < 1e-3, "{post:?}");
        assert!((largest_std(&post[1]) - post[1][(1, 1)].sqrt()).abs() < 1e-9);
    }

    /// The dense Newton system (Hessian, gradient) of the objective at
    /// `x`, built term by term as the module doc states it.
    fn dense_system(
        t: &Tree,
        bones: &[Bone],
        prior: &[Vector3<f64>],
        covs: &[Matrix3<f64>],
        x: &nalgebra::DVector<f64>,
    ) -> (nalgebra::DMatrix<f64>, nalgebra::DVector<f64>) {
        let n = prior.len();
        let mut h = nalgebra::DMatrix::<f64>::zeros(3 * n, 3 * n);
        let mut g = nalgebra::DVector::<f64>::zeros(3 * n);
        for j in 0..n {
            let p = covs[j].try_inverse().unwrap();
            h.view_mut((3 * j, 3 * j), (3, 3)).copy_from(&p);
            let r = p * (x.fixed_rows::<3>(3 * j) - prior[j]);
            g.rows_mut(3 * j, 3).copy_from(&r);
        }
        for (j, bone) in bones.iter().enumerate().take(n) {
            let (Some(p), Some((l, var))) = (t.parent[j], *bone) else {
                continue;
            };
            let d = x.fixed_rows::<3>(3 * j) - x.fixed_rows::<3>(3 * p);
            let u = d / d.norm();
            let res = d.norm() - l;
            let across = Matrix3::identity() - u * u.transpose();
            let uu = (u * u.transpose() + across * (res.max(0.0) / d.norm())) / var;
            let r = u * res / var;
            for (a, b, s) in [(j, j, 1.0), (p, p, 1.0), (j, p, -1.0), (p, j, -1.0)] {
                let mut v = h.view_mut((3 * a, 3 * b), (3, 3));
                v += uu * s;
            }
            let mut gj = g.rows_mut(3 * j, 3);
            gj += r;
            let mut gp = g.rows_mut(3 * p, 3);
            gp -= r;
        }
        (h, g)
    }

    /// The tree solve equals a dense Newton solve on a chain of three
    /// joints (a dense 9x9 system from the same terms): the same minimum,
    /// and the same posterior covariances (the inverse Hessian).
    #[test]
    fn the_tree_solve_equals_a_dense_solve() {
        let t = Tree::new(3, &[(0, 1), (1, 2)]);
        let bones = vec![None, Some((0.3, 0.001)), Some((0.25, 0.002))];
        let prior = [
            Vector3::new(0.0, 0.0, 1.5),
            Vector3::new(0.05, 0.32, 1.45),
            Vector3::new(0.1, 0.5, 1.2),
        ];
        let covs = [
            Matrix3::new(0.01, 0.002, 0.0, 0.002, 0.02, 0.0, 0.0, 0.0, 0.01),
            Matrix3::identity() * 0.004,
            Matrix3::new(0.05, 0.0, 0.01, 0.0, 0.03, 0.0, 0.01, 0.0, 0.02),
        ];
        let mut m = prior;
        let post = constrain(&t, &bones, &mut m, &covs, true);
        let stack = |v: &[Vector3<f64>]| {
            nalgebra::DVector::<f64>::from_iterator(9, v.iter().flat_map(|p| p.iter().copied()))
        };
        let mut x = stack(&prior);
        for _ in 0..50 {
            let (h, g) = dense_system(&t, &bones, &prior, &covs, &x);
            x += h.cholesky().unwrap().solve(&(-g));
        }
        // The tree's posterior is the dense inverse Hessian at its point.
        let (h, _) = dense_system(&t, &bones, &prior, &covs, &stack(&m));
        let cov = h.try_inverse().unwrap();
        for j in 0..3 {
            let dense = x.fixed_rows::<3>(3 * j).into_owned();
            // Within the convergence tolerance of the exact minimum.
            assert!(
                (m[j] - dense).norm() < CONVERGED,
                "{j}: {:?} {dense:?}",
                m[j]
            );
            let dense_cov = cov.fixed_view::<3, 3>(3 * j, 3 * j).into_owned();
            assert!(
                (post[j] - dense_cov).norm() < 1e-12,
                "{j}: {:?} {dense_cov:?}",
                post[j]
            );
        }
        // The bones hold their lengths to within their spreads.
        assert!(((m[1] - m[0]).norm() - 0.3).abs() < 0.03);
    }

    /// Poses solved side by side equal each solved alone, to the bit:
    /// five poses (a group of four and one), one with a bone too short to
    /// have a direction, marginals asked for some.
    #[test]
    fn poses_side_by_side_equal_each_alone_to_the_bit() {
        let t = Tree::new(4, &[(0, 1), (1, 2), (1, 3)]);
        let bones = vec![
            None,
            Some((0.3, 0.001)),
            Some((0.25, 0.002)),
            Some((0.2, 0.004)),
        ];
        let pose = |k: usize| {
            let s = k as f64 * 0.01;
            let mut means = vec![
                Vector3::new(0.0, 0.0, 1.5),
                Vector3::new(0.05 + s, 0.34, 1.45),
                Vector3::new(0.1, 0.55 - s, 1.2),
                Vector3::new(-0.1, 0.3, 1.3 + s),
            ];
            if k == 3 {
                means[3] = means[1];
            }
            let covs = vec![
                Matrix3::new(0.01, 0.002, 0.0, 0.002, 0.02, 0.0, 0.0, 0.0, 0.01),
                Matrix3::identity() * (0.004 + 0.001 * s),
                Matrix3::new(0.05, 0.0, 0.01, 0.0, 0.03, 0.0, 0.01, 0.0, 0.02),
                Matrix3::identity() * 0.5,
            ];
            Pose {
                means,
                covs,
                marginals: k.is_multiple_of(2),
            }
        };
        let mut poses: Vec<Pose> = (0..5).map(pose).collect();
        let alone: Vec<Pose> = (0..5)
            .map(|k| {
                let mut p = pose(k);
                let mut one = [p.clone()];
                solve(&t, &bones, &mut one);
                p.means = one[0].means.clone();
                p.covs = one[0].covs.clone();
                p
            })
            .collect();
        constrain_poses(&t, &bones, &mut poses);
        for (k, (a, b)) in poses.iter().zip(&alone).enumerate() {
            assert_eq!(a.means, b.means, "pose {k}");
            assert_eq!(a.covs, b.covs, "pose {k}");
        }
        // The solve moved them, and gave marginals only where asked.
        assert_ne!(poses[0].means, pose(0).means);
        assert_ne!(poses[0].covs, pose(0).covs);
        assert_eq!(poses[1].covs, pose(1).covs);
    }
}
