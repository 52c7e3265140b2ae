//! Birth: unassigned detections of all cameras are back-projected to the
//! floor and grouped by mean-shift; a group seen by enough distinct cameras
//! starts a track at its centroid.

use crate::tracker::state::{Gaussian, KinMatrix, KinVector, CENTRE, SHAPE, VELOCITY};
use nalgebra::Vector2;

/// A floor point of an unassigned detection, with where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BirthPoint {
    /// Floor position (m).
    pub floor: Vector2<f64>,
    /// Camera index.
    pub camera: usize,
    /// Index of the candidate in that camera's list.
    pub candidate: usize,
}

/// Groups points by mean-shift with a Gaussian kernel of `bandwidth`:
/// every point climbs to its density mode; points whose modes lie within half
/// a bandwidth share a group. Returns groups of indices into `points`.
pub fn mean_shift(points: &[Vector2<f64>], bandwidth: f64) -> Vec<Vec<usize>> {
    let modes: Vec<Vector2<f64>> = points
        .iter()
        .map(|p| climb(points, *p, bandwidth))
        .collect();
    let mut centres: Vec<Vector2<f64>> = Vec::new();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, m) in modes.iter().enumerate() {
        match centres
            .iter()
            .position(|c| (c - m).norm() < 0.5 * bandwidth)
        {
            Some(g) => groups[g].push(i),
            None => {
                centres.push(*m);
                groups.push(vec![i]);
            }
        }
    }
    groups
}

/// Follows the mean-shift vector from `start` to a mode.
fn climb(points: &[Vector2<f64>], start: Vector2<f64>, bandwidth: f64) -> Vector2<f64> {
    let inv = 1.0 / (2.0 * bandwidth * bandwidth);
    let mut x = start;
    for _ in 0..100 {
        let (mut sum, mut wsum) = (Vector2::zeros(), 0.0);
        for p in points {
            let d2 = (p - x).norm_squared();
            // Beyond 3 bandwidths the weight is below 1e-4: skip it.
            if d2 < 9.0 * bandwidth * bandwidth {
                let w = (-d2 * inv).exp();
                sum += p * w;
                wsum += w;
            }
        }
        let next = sum / wsum;
        let step = (next - x).norm();
        x = next;
        if step < 1e-4 * bandwidth {
            break;
        }
    }
    x
}

/// Prior of a new track: standing person of standard size at `floor`,
/// zero velocity.
#[derive(Debug, Clone, Copy)]
pub struct BirthPrior {
    /// Half-axes (m).
    pub half: [f64; 3],
    /// Position std in x, y, z (m).
    pub pos_std: [f64; 3],
    /// Velocity std (m/s).
    pub vel_std: f64,
    /// Std of the log half-axes.
    pub shape_std: f64,
}

impl BirthPrior {
    /// The kinematic Gaussian of a track born at `floor`.
    pub fn kinematics(&self, floor: Vector2<f64>) -> Gaussian<9> {
        let mut mean = KinVector::zeros();
        mean[CENTRE] = floor.x;
        mean[CENTRE + 1] = floor.y;
        mean[CENTRE + 2] = self.half[2];
        let mut cov = KinMatrix::zeros();
        for axis in 0..3 {
            mean[SHAPE + axis] = self.half[axis].ln();
            cov[(CENTRE + axis, CENTRE + axis)] = self.pos_std[axis].powi(2);
            cov[(VELOCITY + axis, VELOCITY + axis)] = self.vel_std.powi(2);
            cov[(SHAPE + axis, SHAPE + axis)] = self.shape_std.powi(2);
        }
        // People rarely float: vertical velocity starts much tighter.
        cov[(VELOCITY + 2, VELOCITY + 2)] = (0.1 * self.vel_std).powi(2);
        Gaussian { mean, cov }
    }
}

/// Number of distinct cameras among the points of a group.
pub fn distinct_cameras(points: &[BirthPoint], group: &[usize]) -> usize {
    let mut cams: Vec<usize> = group.iter().map(|&i| points[i].camera).collect();
    cams.sort_unstable();
    cams.dedup();
    cams.len()
}

/// For each camera of a group, the point closest to the group centroid: a
/// camera contributes one detection per person.
pub fn one_per_camera(points: &[BirthPoint], group: &[usize]) -> Vec<BirthPoint> {
    let centroid = centroid(points, group);
    let mut best: Vec<BirthPoint> = Vec::new();
    for &i in group {
        let p = points[i];
        match best.iter_mut().find(|b| b.camera == p.camera) {
            Some(b) if (p.floor - centroid).norm() < (b.floor - centroid).norm() => *b = p,
            Some(_) => {}
            None => best.push(p),
        }
    }
    best.sort_by_key(|b| b.camera);
    best
}

/// Mean floor position of a group.
pub fn centroid(points: &[BirthPoint], group: &[usize]) -> Vector2<f64> {
    group.iter().map(|&i| points[i].floor).sum::<Vector2<f64>>() / group.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_shift_separates_two_people() {
        let pts = vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(0.1, 0.05),
            Vector2::new(-0.05, 0.1),
            Vector2::new(2.0, 2.0),
            Vector2::new(2.1, 1.95),
        ];
        let mut groups = mean_shift(&pts, 0.4);
        groups.sort();
        assert_eq!(groups, vec![vec![0, 1, 2], vec![3, 4]]);
    }

    #[test]
    fn mean_shift_of_nothing_is_nothing() {
        assert!(mean_shift(&[], 0.4).is_empty());
    }

    #[test]
    fn one_point_per_camera_keeps_the_closest() {
        let p = |x: f64, camera| BirthPoint {
            floor: Vector2::new(x, 0.0),
            camera,
            candidate: 0,
        };
        let points = vec![p(0.0, 0), p(0.5, 0), p(0.1, 1)];
        let best = one_per_camera(&points, &[0, 1, 2]);
        assert_eq!(best.len(), 2);
        assert_eq!(best[0].floor.x, 0.0);
        assert_eq!(distinct_cameras(&points, &[0, 1, 2]), 2);
    }
}
