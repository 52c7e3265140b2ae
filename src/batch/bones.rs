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
    let n = means.len();
    let prior: Vec<Vector3<f64>> = means.to_vec();
    let precision: Vec<Matrix3<f64>> = covs
        .iter()
        .map(|c| {
            c.try_inverse()
                .filter(|p| p.iter().all(|v| v.is_finite()))
                .unwrap_or_else(|| Matrix3::identity() * VAGUE_PRECISION)
        })
        .collect();
    let mut marginal = covs.to_vec();
    if bones.iter().all(Option::is_none) {
        return marginal;
    }
    let mut h = vec![Matrix3::zeros(); n];
    let mut g = vec![Vector3::zeros(); n];
    // Per joint: the coupling block with its parent.
    let mut couple = vec![Matrix3::zeros(); n];
    let mut inv = vec![Matrix3::zeros(); n];
    // The last pass only computes the marginals at the final point: its
    // step is below the tolerance, or the iterations are spent.
    for pass in 0..=ITERATIONS {
        for j in 0..n {
            h[j] = precision[j];
            g[j] = precision[j] * (means[j] - prior[j]);
            couple[j] = Matrix3::zeros();
        }
        for j in 0..n {
            let (Some(p), Some((length, var))) = (tree.parent[j], bones[j]) else {
                continue;
            };
            let d = means[j] - means[p];
            let norm = d.norm();
            if norm < 1e-9 {
                continue;
            }
            let u = d / norm;
            let residual = norm - length;
            // The Hessian of (|d| - L)^2 / 2 var: u u^T / var, plus the
            // curvature of |d| across the bone where it pulls (a stretched
            // bone; a compressed one's would make the system indefinite).
            let across = Matrix3::identity() - u * u.transpose();
            let block = (u * u.transpose() + across * (residual.max(0.0) / norm)) / var;
            let r = residual / var;
            h[j] += block;
            h[p] += block;
            couple[j] = -block;
            g[j] += u * r;
            g[p] -= u * r;
        }
        // Leaves to roots: fold each joint into its parent.
        for &j in tree.order.iter().rev() {
            let Some(i) = h[j].try_inverse() else {
                return marginal;
            };
            inv[j] = i;
            if let Some(p) = tree.parent[j] {
                let b = couple[j];
                h[p] -= b * i * b;
                let folded = b * (i * g[j]);
                g[p] -= folded;
            }
        }
        // Roots to leaves: the step.
        let mut step = vec![Vector3::zeros(); n];
        let mut moved = 0.0f64;
        for &j in &tree.order {
            let s = match tree.parent[j] {
                None => -(inv[j] * g[j]),
                Some(p) => -(inv[j] * g[j]) - inv[j] * couple[j] * step[p],
            };
            step[j] = s;
            moved = moved.max(s.norm());
        }
        let last = moved < CONVERGED || pass == ITERATIONS;
        if last && marginals {
            // Each joint's marginal covariance, at this (the final) point
            // only: a pass that moves on would discard them.
            for &j in &tree.order {
                let m = match tree.parent[j] {
                    None => inv[j],
                    Some(p) => {
                        let k = inv[j] * couple[j];
                        inv[j] + k * marginal[p] * k.transpose()
                    }
                };
                marginal[j] = (m + m.transpose()) * 0.5;
            }
        }
        if last {
            break;
        }
        for j in 0..n {
            means[j] += step[j];
        }
        if !marginals && moved < 10.0 * CONVERGED {
            // The next step would be below the tolerance: this point is
            // the answer, and its marginals are not asked for.
            break;
        }
    }
    marginal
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
}
