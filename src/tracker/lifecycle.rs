//! Lifecycle: which tracks are missed, deleted, or duplicates of others.

use crate::model::camera::Camera;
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
    tracks.retain(|t| !is_lost(t, max_misses));
}

/// Whether `t` is lost: missed for more than `max_misses` frames in a row,
/// or with a state that is no longer finite.
pub fn is_lost(t: &Track, max_misses: usize) -> bool {
    t.misses > max_misses || !t.kin.mean.iter().all(|v| v.is_finite())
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

/// Merges every pair of tracks that are one person: their boxes overlap
/// with 3D IoU above `iou`, or (with keypoints) the joints both have
/// observed lie within `keypoint_distance` of each other on average — two
/// people's skeletons cannot coincide, while the boxes of two tracks of one
/// person fitted from different cameras can disagree enough to keep the IoU
/// low. The older track stays (born earlier; ties keep the lower id) and
/// takes each joint the younger one has measured from more cameras since
/// frame `since`: both describe the same body in the same place, so the
/// better-supported joint is the better estimate.
pub fn remove_duplicates(tracks: &mut Vec<Track>, iou: f64, keypoint_distance: f64, since: i64) {
    let n = tracks.len();
    let mut dead = vec![false; n];
    // The half-axes are exponentials of the state: once per track, not per pair.
    let extents: Vec<Extent> = tracks.iter().map(extent).collect();
    for i in 0..n {
        for j in (i + 1)..n {
            if dead[i] || dead[j] {
                continue;
            }
            let overlap = iou_of(&extents[i], &extents[j]);
            if !one_body(overlap, &tracks[i], &tracks[j], iou, keypoint_distance) {
                continue;
            }
            let older_i = (tracks[i].born, tracks[i].id) <= (tracks[j].born, tracks[j].id);
            let (keep, drop) = if older_i { (i, j) } else { (j, i) };
            dead[drop] = true;
            for jt in 0..tracks[keep]
                .keypoints
                .len()
                .min(tracks[drop].keypoints.len())
            {
                let better = tracks[drop].keypoints[jt].cameras_since(since)
                    > tracks[keep].keypoints[jt].cameras_since(since);
                if better {
                    let kp = tracks[drop].keypoints[jt].clone();
                    tracks[keep].keypoints[jt] = kp;
                }
            }
        }
    }
    let mut k = 0;
    tracks.retain(|_| {
        k += 1;
        !dead[k - 1]
    });
}

/// Whether two tracks whose boxes overlap by `overlap` (3D IoU) are one
/// body: more overlap than `iou`, or skeletons closer than
/// `keypoint_distance` (the skeleton is compared only when the boxes do not
/// already decide).
pub fn one_body(overlap: f64, a: &Track, b: &Track, iou: f64, keypoint_distance: f64) -> bool {
    overlap > iou || shared_keypoint_distance(a, b, 5).is_some_and(|d| d < keypoint_distance)
}

/// Joints of a track that some camera measured in frame `since` or later.
fn recent_joints(t: &Track, since: i64) -> impl Iterator<Item = (usize, Vector3<f64>)> + '_ {
    t.keypoints
        .iter()
        .enumerate()
        .filter(move |(_, k)| k.cameras_since(since) > 0)
        .map(|(j, k)| (j, k.position()))
}

/// Whether track `b` shows nothing that track `a` does not: in every camera
/// that measured `b`'s joints in frame `since` or later, the joints both
/// have measured recently (at least `min_shared`) project on average within
/// `fraction` of `b`'s height in that image of `a`'s. Then every view of `b`
/// is a view of `a`'s body, and `b` sits elsewhere only along those views'
/// rays: one camera fixes a ray, not a depth, so a track fed by one camera
/// can drift along it, away from the track that triangulates the person. Two
/// people cannot coincide in every view of one of them unless that one has
/// a single view in which the other hides it, and such a track has no
/// triangulated joints to be output with.
pub fn explained_by(
    a: &Track,
    b: &Track,
    cameras: &[Camera],
    since: i64,
    min_shared: usize,
    fraction: f64,
) -> bool {
    let a_joints: Vec<Option<Vector3<f64>>> = {
        let mut v = vec![None; a.keypoints.len()];
        for (j, p) in recent_joints(a, since) {
            v[j] = Some(p);
        }
        v
    };
    let mut views = 0;
    for (c, camera) in cameras.iter().enumerate() {
        let seen_here = b
            .keypoints
            .iter()
            .any(|k| k.seen.get(c).is_some_and(|&f| f >= since));
        if !seen_here {
            continue;
        }
        views += 1;
        let (mut sum, mut n) = (0.0, 0usize);
        let (mut top, mut bottom) = (f64::INFINITY, f64::NEG_INFINITY);
        for (j, pb) in recent_joints(b, since) {
            let Some(ub) = camera.project(&pb) else {
                continue;
            };
            top = top.min(ub.y);
            bottom = bottom.max(ub.y);
            let Some(ua) = a_joints
                .get(j)
                .copied()
                .flatten()
                .and_then(|p| camera.project(&p))
            else {
                continue;
            };
            sum += (ua - ub).norm();
            n += 1;
        }
        let height = bottom - top;
        if n < min_shared.max(1)
            || height.is_nan()
            || height <= 0.0
            || sum / n as f64 > fraction * height
        {
            return false;
        }
    }
    views > 0
}

/// Number of a track's joints measured by at least `min_cameras` cameras
/// in frame `since` or later.
pub fn triangulated_joints(t: &Track, since: i64, min_cameras: usize) -> usize {
    t.keypoints
        .iter()
        .filter(|k| k.cameras_since(since) >= min_cameras)
        .count()
}

/// What [`merge_view_duplicates`] needs.
#[derive(Debug, Clone, Copy)]
pub struct ViewDuplicates {
    /// First frame of the support window.
    pub since: i64,
    /// Cameras a joint needs in the window to count as triangulated.
    pub min_cameras: usize,
    /// Joints two tracks must share, per view.
    pub min_shared: usize,
    /// Mean pixel distance, as a share of the person's height in the image.
    pub fraction: f64,
}

/// Merges every pair of tracks with keypoints of which one (the one with
/// fewer triangulated joints; on a tie, the younger) is [`explained_by`] the
/// other: the pair is one body, and only the better-supported track, with
/// its state and identity, is kept (the other's depth along its views is
/// the error). Returns how many were merged away.
pub fn merge_view_duplicates(
    tracks: &mut Vec<Track>,
    cameras: &[Camera],
    p: &ViewDuplicates,
) -> usize {
    let n = tracks.len();
    let support: Vec<usize> = tracks
        .iter()
        .map(|t| triangulated_joints(t, p.since, p.min_cameras))
        .collect();
    let mut dead = vec![false; n];
    for i in 0..n {
        for j in (i + 1)..n {
            if dead[i]
                || dead[j]
                || tracks[i].keypoints.is_empty()
                || tracks[j].keypoints.is_empty()
            {
                continue;
            }
            let older_i = (tracks[i].born, tracks[i].id) <= (tracks[j].born, tracks[j].id);
            // The better-supported track keeps its state.
            let (keep, drop) = if support[i] > support[j] || (support[i] == support[j] && older_i) {
                (i, j)
            } else {
                (j, i)
            };
            if !explained_by(
                &tracks[keep],
                &tracks[drop],
                cameras,
                p.since,
                p.min_shared,
                p.fraction,
            ) {
                continue;
            }
            dead[drop] = true;
        }
    }
    let merged = dead.iter().filter(|&&d| d).count();
    let mut k = 0;
    tracks.retain(|_| {
        k += 1;
        !dead[k - 1]
    });
    merged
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
            appearance: Default::default(),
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
        remove_duplicates(&mut tracks, 0.7, 0.15, 0);
        let ids: Vec<u64> = tracks.iter().map(|t| t.id).collect();
        assert_eq!(ids, vec![2, 7]);
    }

    #[test]
    fn people_side_by_side_are_not_duplicates() {
        let mut tracks = vec![track(1, 0, 0.0), track(2, 0, 0.4)];
        remove_duplicates(&mut tracks, 0.7, 0.15, 0);
        assert_eq!(tracks.len(), 2);
    }

    #[test]
    fn lost_tracks_are_deleted() {
        let mut tracks = vec![track(1, 0, 0.0), track(2, 0, 3.0)];
        tracks[1].misses = 13;
        delete_lost(&mut tracks, 12);
        assert_eq!(tracks.len(), 1);
    }

    /// A camera at `centre` looking at (0, 0, 1).
    fn camera(centre: Vector3<f64>) -> Camera {
        use nalgebra::Matrix3;
        let k = Matrix3::new(1000.0, 0.0, 640.0, 0.0, 1000.0, 360.0, 0.0, 0.0, 1.0);
        let z = (Vector3::new(0.0, 0.0, 1.0) - centre).normalize();
        let x = z.cross(&Vector3::z()).normalize();
        let y = z.cross(&x);
        let r = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
        Camera::from_krt("c", 1280.0, 720.0, &k, &r, &(-(r * centre))).unwrap()
    }

    /// A track whose 10 joints stand on a vertical line at `at`, measured
    /// in frame 10 by `cameras`.
    fn body(id: u64, at: Vector3<f64>, cameras: &[usize]) -> Track {
        use crate::tracker::state::{Gaussian, Keypoint, KpMatrix, KpVector};
        let mut t = track(id, 0, at.x);
        t.keypoints = (0..10)
            .map(|j| {
                let mut mean = KpVector::zeros();
                mean.fixed_rows_mut::<3>(0)
                    .copy_from(&(at + Vector3::new(0.0, 0.0, 0.17 * j as f64)));
                let mut kp = Keypoint {
                    state: Gaussian {
                        mean,
                        cov: KpMatrix::identity() * 1e-4,
                    },
                    observed: true,
                    measured: false,
                    seen: Vec::new(),
                };
                for &c in cameras {
                    kp.seen_by(c, 10);
                }
                kp
            })
            .collect();
        t
    }

    #[test]
    fn a_track_seen_by_one_camera_at_a_wrong_depth_is_merged_away() {
        let cams = [
            camera(Vector3::new(-4.0, 0.0, 2.0)),
            camera(Vector3::new(0.0, -4.0, 2.0)),
        ];
        let person = Vector3::new(0.0, 0.0, 0.0);
        let ghost = Vector3::new(1.0, 0.0, 0.0);
        // The same body, each joint 25 % further along camera 0's ray.
        let along_rays = |mut t: Track| {
            let c = Vector3::new(-4.0, 0.0, 2.0);
            for k in &mut t.keypoints {
                let p = c + (k.position() - c) * 1.25;
                k.state.mean.fixed_rows_mut::<3>(0).copy_from(&p);
            }
            t
        };
        let p = ViewDuplicates {
            since: 8,
            min_cameras: 2,
            min_shared: 4,
            fraction: 0.1,
        };
        let mut tracks = vec![along_rays(body(1, person, &[0])), body(2, person, &[0, 1])];
        assert!(explained_by(&tracks[1], &tracks[0], &cams, 8, 4, 0.1));
        assert_eq!(merge_view_duplicates(&mut tracks, &cams, &p), 1);
        // The triangulated track stays, though it is younger.
        assert_eq!(tracks.iter().map(|t| t.id).collect::<Vec<_>>(), [2]);
        // Side by side across camera 0's view: two people.
        let mut tracks = vec![
            body(1, Vector3::new(0.0, 0.6, 0.0), &[0]),
            body(2, person, &[0, 1]),
        ];
        assert_eq!(merge_view_duplicates(&mut tracks, &cams, &p), 0);
        // Both triangulated, in different places: two people.
        let mut tracks = vec![body(1, ghost, &[0, 1]), body(2, person, &[0, 1])];
        assert_eq!(merge_view_duplicates(&mut tracks, &cams, &p), 0);
    }
}
