//! Long-run robustness: 100,000 simulated frames (an hour of video at
//! 25 fps) through one tracker instance.
//!
//! Short tests cannot catch slow failures: a covariance that loses positive
//! definiteness after thousands of updates, a NaN that appears once in a
//! blue moon and then spreads, or a track pool that creeps upwards because
//! false positives and dropouts leave tracks behind. This test runs a small
//! scene long enough for those to show, with misses, false boxes and camera
//! dropouts, and checks every output of every frame.
//!
//! No timing is asserted (the machine is shared and the tracker is being
//! optimised); it finishes in a few seconds in the test profile.

use track::app::config::TrackerParams;
use track::model::frame::TrackEstimate;
use track::model::skeleton::Skeleton;
use track::sim::{ring_cameras, simulate, SimConfig};
use track::tracker::Tracker;

const FRAMES: usize = 100_000;
const PEOPLE: usize = 4;
const CAMERAS: usize = 4;

/// Camera dropouts: each camera in turn is off for 200 frames out of every
/// 2,500; and every 20,000 frames all cameras are off for 25 frames
/// together (a second of nothing: tracks must coast, then recover).
fn dropouts() -> Vec<(usize, i64, i64)> {
    let mut off = Vec::new();
    for start in (1_000..FRAMES as i64).step_by(2_500) {
        let camera = (start / 2_500) as usize % CAMERAS;
        off.push((camera, start, start + 199));
    }
    for start in (10_000..FRAMES as i64).step_by(20_000) {
        for camera in 0..CAMERAS {
            off.push((camera, start, start + 24));
        }
    }
    off
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Panics naming the frame and the track when an estimate is not finite.
fn check_estimate(frame: i64, e: &TrackEstimate) {
    assert!(
        finite(&e.centre),
        "frame {frame}: track {} centre {:?}",
        e.id,
        e.centre
    );
    assert!(
        finite(&e.half) && e.half.iter().all(|&h| h > 0.0),
        "frame {frame}: track {} half {:?}",
        e.id,
        e.half
    );
    for (j, (p, _)) in e
        .keypoints
        .iter()
        .enumerate()
        .filter_map(|(j, k)| Some((j, k.as_ref()?)))
    {
        assert!(
            finite(p),
            "frame {frame}: track {} keypoint {j} {:?}",
            e.id,
            p
        );
    }
}

#[test]
fn hundred_thousand_frames_stay_finite_and_bounded() {
    let cams = ring_cameras(CAMERAS, 6.0, 6.0);
    let cfg = SimConfig {
        people: PEOPLE,
        frames: FRAMES,
        seed: 2024,
        miss: 0.2,
        false_positives: 0.5,
        skeleton: Some(Skeleton::body25()),
        area: [0.0, 6.0, 0.0, 6.0],
        camera_off: dropouts(),
        ..SimConfig::default()
    };
    let params = TrackerParams {
        fps: cfg.fps,
        ..TrackerParams::default()
    };
    let mut tracker = Tracker::new(&params, 0.5, cams.clone(), None);
    let (mut max_pool, mut frames_with_output, mut keypoint_values) = (0, 0usize, 0usize);
    for sf in simulate(&cams, &cfg) {
        let n = sf.frame.number;
        let out = tracker.step(&sf.frame);
        for e in &out {
            check_estimate(n, e);
            keypoint_values += e.keypoints.len();
        }
        frames_with_output += usize::from(!out.is_empty());
        let pool = tracker.tracks().len();
        max_pool = max_pool.max(pool);
        assert!(
            pool <= 3 * PEOPLE,
            "frame {n}: {pool} tracks in the pool for {PEOPLE} people"
        );
    }
    let stats = tracker.stats();
    assert_eq!(stats.frames, FRAMES);
    assert_eq!(stats.frames_all_cameras_off, 5 * 25);
    // Not a quality bar, only proof that the run exercised the tracker: a
    // tracker that never outputs anything would pass the checks above.
    assert!(
        frames_with_output > FRAMES / 2,
        "only {frames_with_output} of {FRAMES} frames had any estimate"
    );
    println!(
        "long run: {} frames, {} tracks started, max pool {max_pool}, \
         {frames_with_output} frames with output, {keypoint_values} keypoint estimates, {:?}",
        stats.frames, stats.tracks_started, stats
    );
}
