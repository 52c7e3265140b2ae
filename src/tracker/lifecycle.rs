//! Lifecycle: which tracks are missed, deleted, or duplicates of others.

use crate::tracker::state::Track;
use nalgebra::Vector3;

/// Axis-aligned 3D IoU of the boxes `centre +- half` of two tracks.
pub fn iou_3d(a: &Track, b: &Track) -> f64 {
    iou_of(&extent(a), &extent(b))
}

/// A track's box: centre and half-axes.
type Extent = (Vector3<f64>, Vector3<f64>);

fn extent(t: &Track) -> Extent {
    (t.kin.centre(), t.kin.half_axes())
}

/// IoU of two boxes given as centre and half-axes.
fn iou_of((ca, ha): &Extent, (cb, hb): &Extent) -> f64 {
    let mut inter = 1.0;
    for k in 0..3 {
        let lo = (ca[k] - ha[k]).max(cb[k] - hb[k]);
        let hi = (ca[k] + ha[k]).min(cb[k] + hb[k]);
        if hi <= lo {
            return 0.0;
        }
        inter *= hi - lo;
    }
    let vol = |h: &Vector3<f64>| 8.0 * h.x * h.y * h.z;
    inter / (vol(ha) + vol(hb) - inter)
}

/// Removes tracks missed for more than `max_misses` frames in a row, and
/// tracks whose state is no longer finite.
pub fn delete_lost(tracks: &mut Vec<Track>, max_misses: usize) {
    tracks.retain(|t| t.misses <= max_misses && t.kin.mean.iter().all(|v| v.is_finite()));
}

/// Mean distance between the keypoints two tracks have both observed, or
/// `None` when they share fewer than `min_shared`.
pub fn shared_keypoint_distance(a: &Track, b: &Track, min_shared: usize) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for (ka, kb) in a.keypoints.iter().zip(&b.keypoints) {
        if ka.observed && kb.observed {
            sum += (ka.position() - kb.position()).norm();
            n += 1;
        }
    }
    (n >= min_shared.max(1)).then(|| sum / n as f64)
}

/// Removes the younger of every pair of tracks that are one person: their
/// boxes overlap with 3D IoU above `iou`, or (with keypoints) the joints both
/// have observed lie within `keypoint_distance` of each other on average —
/// two people's skeletons cannot coincide, while the boxes of two tracks of
/// one person fitted from different cameras can disagree enough to keep the
/// IoU low. Older = born earlier; ties keep the lower id.
pub fn remove_duplicates(tracks: &mut Vec<Track>, iou: f64, keypoint_distance: f64) {
    let n = tracks.len();
    let mut dead = vec![false; n];
    // The half-axes are exponentials of the state: once per track, not per pair.
    let extents: Vec<Extent> = tracks.iter().map(extent).collect();
    for i in 0..n {
        for j in (i + 1)..n {
            if dead[i] || dead[j] {
                continue;
            }
            let (a, b) = (&tracks[i], &tracks[j]);
            let same_skeleton =
                || shared_keypoint_distance(a, b, 5).is_some_and(|d| d < keypoint_distance);
            if iou_of(&extents[i], &extents[j]) <= iou && !same_skeleton() {
                continue;
            }
            let older_i = (tracks[i].born, tracks[i].id) <= (tracks[j].born, tracks[j].id);
            dead[if older_i { j } else { i }] = true;
        }
    }
    let mut k = 0;
    tracks.retain(|_| {
        k += 1;
        !dead[k - 1]
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::birth::BirthPrior;
    use nalgebra::Vector2;

    fn track(id: u64, born: i64, x: f64) -> Track {
        let prior = BirthPrior {
            half: [0.3, 0.3, 0.85],
            pos_std: [0.1; 3],
            vel_std: 0.1,
            shape_std: 0.1,
        };
        Track {
            id,
            kin: prior.kinematics(Vector2::new(x, 0.0)),
            keypoints: vec![],
            born,
            misses: 0,
            hits: 1,
        }
    }

    #[test]
    fn iou_of_identical_and_disjoint_boxes() {
        assert!((iou_3d(&track(1, 0, 0.0), &track(2, 0, 0.0)) - 1.0).abs() < 1e-12);
        assert_eq!(iou_3d(&track(1, 0, 0.0), &track(2, 0, 1.0)), 0.0);
        // Shifted by half a width: overlap 0.3 of 0.6 -> IoU 1/3.
        assert!((iou_3d(&track(1, 0, 0.0), &track(2, 0, 0.3)) - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn duplicate_removal_keeps_the_older_track() {
        let mut tracks = vec![track(5, 10, 0.0), track(2, 3, 0.05), track(7, 1, 2.0)];
        remove_duplicates(&mut tracks, 0.7, 0.15);
        let ids: Vec<u64> = tracks.iter().map(|t| t.id).collect();
        assert_eq!(ids, vec![2, 7]);
    }

    #[test]
    fn people_side_by_side_are_not_duplicates() {
        let mut tracks = vec![track(1, 0, 0.0), track(2, 0, 0.4)];
        remove_duplicates(&mut tracks, 0.7, 0.15);
        assert_eq!(tracks.len(), 2);
    }

    #[test]
    fn lost_tracks_are_deleted() {
        let mut tracks = vec![track(1, 0, 0.0), track(2, 0, 3.0)];
        tracks[1].misses = 13;
        delete_lost(&mut tracks, 12);
        assert_eq!(tracks.len(), 1);
    }
}
