//! The simulated detector: what one camera reports about the true people.
//!
//! A person's box is the image extent of their ground-truth ellipsoid (the
//! same quantity the tracker predicts), so a noise-free simulation is exactly
//! consistent with the tracker's measurement model. On top of that the
//! detector misses people, loses those mostly hidden behind nearer people or
//! outside the image, jitters box edges and keypoints, and invents false
//! boxes.

use nalgebra::Vector3;

use super::appearance::Identities;
use super::rng::Rng;
use super::{SimConfig, Truth};
use crate::model::camera::Camera;
use crate::model::frame::Detection;

/// Drop a person whose box is covered more than this by nearer people.
const MAX_COVERAGE: f64 = 0.6;
/// Drop a person with less than this fraction of the box inside the image.
const MIN_INSIDE: f64 = 0.5;
/// Samples per box side when measuring coverage.
const COVERAGE_GRID: usize = 12;

/// `[left, top, width, height]` of the image extent of the axis-aligned
/// ellipsoid `centre +- half`: the min/max over its six extreme points.
/// `None` when any of them is behind the camera.
pub fn ellipsoid_box(camera: &Camera, centre: [f64; 3], half: [f64; 3]) -> Option<[f64; 4]> {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut p = Vector3::from(centre);
            p[axis] += sign * half[axis];
            let px = camera.project(&p)?;
            lo = [lo[0].min(px.x), lo[1].min(px.y)];
            hi = [hi[0].max(px.x), hi[1].max(px.y)];
        }
    }
    Some([lo[0], lo[1], hi[0] - lo[0], hi[1] - lo[1]])
}

/// A person this camera could see, before occlusion and misses.
struct Candidate<'a> {
    truth: &'a Truth,
    bbox: [f64; 4],
    depth: f64,
}

/// Everything one camera detects at one frame, in random order.
pub(crate) fn observe(
    camera: &Camera,
    truths: &[Truth],
    cfg: &SimConfig,
    rng: &mut Rng,
    identities: &Identities,
    embedding_rng: &mut Rng,
) -> Vec<Detection> {
    let mut seen: Vec<Candidate> = truths.iter().filter_map(|t| candidate(camera, t)).collect();
    // Nearest first, so each person is checked against those in front.
    seen.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let mut out = Vec::new();
    for (k, c) in seen.iter().enumerate() {
        let nearer: Vec<[f64; 4]> = seen[..k].iter().map(|n| n.bbox).collect();
        let coverage = coverage(&c.bbox, &nearer);
        if coverage > MAX_COVERAGE || rng.chance(cfg.miss) {
            continue;
        }
        out.extend(
            true_detection(camera, c, &nearer, coverage, cfg, rng).map(|mut d| {
                d.embedding = identities.embedding(Some(c.truth.id), embedding_rng);
                d
            }),
        );
    }
    let keypoints = cfg.skeleton.as_ref().map_or(0, |s| s.count());
    for _ in 0..rng.poisson(cfg.false_positives) {
        let mut d = false_detection(camera, keypoints, rng);
        d.embedding = identities.embedding(None, embedding_rng);
        out.push(d);
    }
    rng.shuffle(&mut out);
    out
}

/// The person's projected box, when it is in front and mostly in the image.
fn candidate<'a>(camera: &Camera, truth: &'a Truth) -> Option<Candidate<'a>> {
    let bbox = ellipsoid_box(camera, truth.centre, truth.half)?;
    let area = bbox[2] * bbox[3];
    let inside = clip(&bbox, camera).map_or(0.0, |b| b[2] * b[3]);
    (area > 0.0 && inside >= MIN_INSIDE * area).then(|| Candidate {
        truth,
        bbox,
        depth: camera.depth(&Vector3::from(truth.centre)),
    })
}

/// A noisy detection of a visible person; `None` (a miss) when the noise
/// moved the box out of the image altogether: a detector cannot report it,
/// and the exact true box in its place would score huge noise as perfect.
fn true_detection(
    camera: &Camera,
    c: &Candidate,
    nearer: &[[f64; 4]],
    coverage: f64,
    cfg: &SimConfig,
    rng: &mut Rng,
) -> Option<Detection> {
    let b = c.bbox;
    let noisy = [
        b[0] + rng.gauss(0.0, cfg.box_noise),
        b[1] + rng.gauss(0.0, cfg.box_noise),
        b[0] + b[2] + rng.gauss(0.0, cfg.box_noise),
        b[1] + b[3] + rng.gauss(0.0, cfg.box_noise),
    ];
    let raw = [
        noisy[0],
        noisy[1],
        (noisy[2] - noisy[0]).max(1.0),
        (noisy[3] - noisy[1]).max(1.0),
    ];
    // Real detectors never report pixels outside the image.
    let bbox = clip(&raw, camera);
    let keypoints = c
        .truth
        .joints
        .iter()
        .map(|j| keypoint(camera, j, nearer, cfg.keypoint_noise, rng))
        .collect();
    // Partly hidden people get less confident detections.
    let score = (0.99 - 0.25 * coverage - 0.15 * rng.uniform()).clamp(0.6, 0.99);
    // Decided only after every draw, so the random stream (and with it the
    // rest of the scene) does not depend on it.
    Some(Detection {
        bbox: bbox?,
        score,
        keypoints,
        embedding: Vec::new(),
    })
}

/// One keypoint: `[0, 0, 0]` when outside the image or behind a nearer
/// person's box.
fn keypoint(
    camera: &Camera,
    j: &[f64; 3],
    nearer: &[[f64; 4]],
    noise: f64,
    rng: &mut Rng,
) -> [f64; 3] {
    let Some(px) = camera.project(&Vector3::from(*j)) else {
        return [0.0; 3];
    };
    let in_image = px.x >= 0.0 && px.y >= 0.0 && px.x < camera.width && px.y < camera.height;
    if !in_image || nearer.iter().any(|b| contains(b, px.x, px.y)) {
        return [0.0; 3];
    }
    [
        px.x + rng.gauss(0.0, noise),
        px.y + rng.gauss(0.0, noise),
        rng.range(0.6, 0.95),
    ]
}

/// A person-sized box anywhere in the image, with random keypoints in it.
fn false_detection(camera: &Camera, keypoints: usize, rng: &mut Rng) -> Detection {
    let h = rng.range(0.08, 0.6) * camera.height;
    let w = (h * rng.range(0.3, 0.5)).min(camera.width);
    let l = rng.range(0.0, camera.width - w);
    let t = rng.range(0.0, camera.height - h);
    let keypoints = (0..keypoints)
        .map(|_| {
            [
                l + rng.range(0.0, w),
                t + rng.range(0.0, h),
                rng.range(0.05, 0.5),
            ]
        })
        .collect();
    Detection {
        bbox: [l, t, w, h],
        score: rng.range(0.3, 0.7),
        keypoints,
        embedding: Vec::new(),
    }
}

/// `b` cut to the image, or `None` when nothing of it is inside.
fn clip(b: &[f64; 4], camera: &Camera) -> Option<[f64; 4]> {
    let l = b[0].max(0.0);
    let t = b[1].max(0.0);
    let r = (b[0] + b[2]).min(camera.width);
    let bt = (b[1] + b[3]).min(camera.height);
    (r > l && bt > t).then_some([l, t, r - l, bt - t])
}

fn contains(b: &[f64; 4], u: f64, v: f64) -> bool {
    u >= b[0] && u <= b[0] + b[2] && v >= b[1] && v <= b[1] + b[3]
}

/// Fraction of `b` covered by the union of `others`, on a sample grid (the
/// union of several boxes has no cheap exact area).
fn coverage(b: &[f64; 4], others: &[[f64; 4]]) -> f64 {
    let overlapping: Vec<&[f64; 4]> = others.iter().filter(|o| intersects(b, o)).collect();
    if overlapping.is_empty() {
        return 0.0;
    }
    let n = COVERAGE_GRID;
    let mut covered = 0;
    for i in 0..n {
        let u = b[0] + b[2] * (i as f64 + 0.5) / n as f64;
        for k in 0..n {
            let v = b[1] + b[3] * (k as f64 + 0.5) / n as f64;
            if overlapping.iter().any(|o| contains(o, u, v)) {
                covered += 1;
            }
        }
    }
    covered as f64 / (n * n) as f64
}

fn intersects(a: &[f64; 4], b: &[f64; 4]) -> bool {
    a[0] < b[0] + b[2] && b[0] < a[0] + a[2] && a[1] < b[1] + b[3] && b[1] < a[1] + a[3]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::ring_cameras;

    fn person(id: u64, x: f64, y: f64) -> Truth {
        Truth {
            id,
            centre: [x, y, 0.85],
            half: [0.3, 0.3, 0.85],
            joints: Vec::new(),
        }
    }

    fn quiet() -> SimConfig {
        SimConfig {
            miss: 0.0,
            false_positives: 0.0,
            box_noise: 0.0,
            keypoint_noise: 0.0,
            ..SimConfig::default()
        }
    }

    #[test]
    fn box_contains_projected_centre_and_floor_point() {
        let cam = &ring_cameras(1, 6.0, 6.0)[0];
        let b = ellipsoid_box(cam, [3.0, 3.0, 0.85], [0.3, 0.3, 0.85]).unwrap();
        let c = cam.project(&Vector3::new(3.0, 3.0, 0.85)).unwrap();
        assert!(contains(&b, c.x, c.y));
        let f = cam.project(&Vector3::new(3.0, 3.0, 0.0)).unwrap();
        assert!((f.y - (b[1] + b[3])).abs() < 5.0, "feet at the box bottom");
    }

    #[test]
    fn person_hidden_behind_another_is_dropped() {
        let cam = &ring_cameras(1, 6.0, 6.0)[0];
        // Put two people on the camera's line of sight through the centre.
        let c = cam.centre;
        let d = (Vector3::new(3.0, 3.0, 0.0) - Vector3::new(c.x, c.y, 0.0)).normalize();
        let near = person(1, 3.0, 3.0);
        let far = person(2, 3.0 + 0.8 * d.x, 3.0 + 0.8 * d.y);
        let mut rng = Rng::new(1);
        let dets = observe(
            cam,
            &[far.clone(), near.clone()],
            &quiet(),
            &mut rng,
            &Identities::default(),
            &mut Rng::new(0),
        );
        assert_eq!(dets.len(), 1);
        let b = ellipsoid_box(cam, near.centre, near.half).unwrap();
        assert!((dets[0].bbox[0] - b[0]).abs() < 1e-9);
    }

    #[test]
    fn coverage_of_union() {
        let b = [0.0, 0.0, 10.0, 10.0];
        assert_eq!(coverage(&b, &[]), 0.0);
        let halves = [[0.0, 0.0, 5.0, 10.0], [5.0, 0.0, 5.0, 10.0]];
        assert!((coverage(&b, &halves) - 1.0).abs() < 1e-12);
        assert!((coverage(&b, &halves[..1]) - 0.5).abs() < 1e-12);
    }
}
