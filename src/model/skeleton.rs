//! Keypoint conventions: joint order, limbs and a standing-pose template.
//!
//! Two detector conventions are built in (OpenPose BODY_25 and COCO-17), plus
//! a generic one for detectors whose joints we know only by count. The
//! template is what the tracker places at a new track before any keypoint has
//! been measured, so it must be anatomically plausible rather than exact.

/// Height (metres) of the person the templates are drawn for.
pub const TEMPLATE_HEIGHT: f64 = 1.75;

/// Joint names of OpenPose BODY_25, in output order.
const BODY25_JOINTS: [&str; 25] = [
    "Nose",
    "Neck",
    "RShoulder",
    "RElbow",
    "RWrist",
    "LShoulder",
    "LElbow",
    "LWrist",
    "MidHip",
    "RHip",
    "RKnee",
    "RAnkle",
    "LHip",
    "LKnee",
    "LAnkle",
    "REye",
    "LEye",
    "REar",
    "LEar",
    "LBigToe",
    "LSmallToe",
    "LHeel",
    "RBigToe",
    "RSmallToe",
    "RHeel",
];

/// BODY_25 standing pose for a 1.75 m person: x forward, y to the person's
/// left, z up, origin on the floor under the body centre. Shoulders 0.38 m
/// apart, hips 0.25 m, knees at 0.28 of the height, arms hanging.
const BODY25_TEMPLATE: [[f64; 3]; 25] = [
    [0.10, 0.0, 1.62],    // Nose
    [0.0, 0.0, 1.50],     // Neck
    [0.0, -0.19, 1.45],   // RShoulder
    [0.0, -0.21, 1.16],   // RElbow
    [0.03, -0.22, 0.89],  // RWrist
    [0.0, 0.19, 1.45],    // LShoulder
    [0.0, 0.21, 1.16],    // LElbow
    [0.03, 0.22, 0.89],   // LWrist
    [0.0, 0.0, 0.95],     // MidHip
    [0.0, -0.125, 0.93],  // RHip
    [0.01, -0.115, 0.49], // RKnee
    [0.0, -0.11, 0.08],   // RAnkle
    [0.0, 0.125, 0.93],   // LHip
    [0.01, 0.115, 0.49],  // LKnee
    [0.0, 0.11, 0.08],    // LAnkle
    [0.08, -0.035, 1.66], // REye
    [0.08, 0.035, 1.66],  // LEye
    [0.0, -0.075, 1.63],  // REar
    [0.0, 0.075, 1.63],   // LEar
    [0.18, 0.13, 0.02],   // LBigToe
    [0.16, 0.17, 0.02],   // LSmallToe
    [-0.05, 0.11, 0.03],  // LHeel
    [0.18, -0.13, 0.02],  // RBigToe
    [0.16, -0.17, 0.02],  // RSmallToe
    [-0.05, -0.11, 0.03], // RHeel
];

/// OpenPose's BODY_25 limb pairs (its part-affinity order, minus the
/// ear-shoulder links that are not limbs).
const BODY25_LIMBS: [(usize, usize); 24] = [
    (1, 8),
    (1, 2),
    (1, 5),
    (2, 3),
    (3, 4),
    (5, 6),
    (6, 7),
    (8, 9),
    (9, 10),
    (10, 11),
    (8, 12),
    (12, 13),
    (13, 14),
    (1, 0),
    (0, 15),
    (15, 17),
    (0, 16),
    (16, 18),
    (14, 19),
    (19, 20),
    (14, 21),
    (11, 22),
    (22, 23),
    (11, 24),
];

/// COCO-17 joint names, in output order.
const COCO17_JOINTS: [&str; 17] = [
    "nose",
    "left_eye",
    "right_eye",
    "left_ear",
    "right_ear",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "left_ankle",
    "right_ankle",
];

/// For each COCO-17 joint, the BODY_25 joint at the same body part: one
/// anatomical table then serves both conventions.
const COCO17_FROM_BODY25: [usize; 17] =
    [0, 16, 15, 18, 17, 5, 2, 6, 3, 7, 4, 12, 9, 13, 10, 14, 11];

/// The usual COCO-17 skeleton (as drawn by the COCO API), 0-based.
const COCO17_LIMBS: [(usize, usize); 19] = [
    (15, 13),
    (13, 11),
    (16, 14),
    (14, 12),
    (11, 12),
    (5, 11),
    (6, 12),
    (5, 6),
    (5, 7),
    (6, 8),
    (7, 9),
    (8, 10),
    (1, 2),
    (0, 1),
    (0, 2),
    (1, 3),
    (2, 4),
    (3, 5),
    (4, 6),
];

/// A keypoint convention.
#[derive(Debug, Clone, PartialEq)]
pub struct Skeleton {
    /// Convention name: `body25`, `coco17` or `generic`.
    pub name: String,
    /// Joint names in the detector's output order.
    pub joints: Vec<String>,
    /// Pairs of joint indices connected by a rigid limb.
    pub limbs: Vec<(usize, usize)>,
    /// Standing pose of a [`TEMPLATE_HEIGHT`] person in metres: x forward,
    /// y left, z up, relative to the floor point under the body centre.
    pub template: Vec<[f64; 3]>,
}

impl Skeleton {
    /// OpenPose BODY_25.
    pub fn body25() -> Self {
        Skeleton {
            name: "body25".into(),
            joints: BODY25_JOINTS.iter().map(|s| s.to_string()).collect(),
            limbs: BODY25_LIMBS.to_vec(),
            template: BODY25_TEMPLATE.to_vec(),
        }
    }

    /// COCO-17 (as output by most top-down pose detectors).
    pub fn coco17() -> Self {
        Skeleton {
            name: "coco17".into(),
            joints: COCO17_JOINTS.iter().map(|s| s.to_string()).collect(),
            limbs: COCO17_LIMBS.to_vec(),
            template: COCO17_FROM_BODY25
                .iter()
                .map(|&i| BODY25_TEMPLATE[i])
                .collect(),
        }
    }

    /// `count` joints of unknown meaning: no limbs, template points spread
    /// on a vertical line through the body so a new track still has a start.
    pub fn generic(count: usize) -> Self {
        let template = (0..count)
            .map(|i| {
                let t = if count > 1 {
                    i as f64 / (count - 1) as f64
                } else {
                    0.5
                };
                [0.0, 0.0, TEMPLATE_HEIGHT * (0.05 + 0.9 * t)]
            })
            .collect();
        Skeleton {
            name: "generic".into(),
            joints: (0..count).map(|i| format!("j{i}")).collect(),
            limbs: Vec::new(),
            template,
        }
    }

    /// A built-in convention by name: `body25` or `coco17`.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "body25" => Some(Skeleton::body25()),
            "coco17" => Some(Skeleton::coco17()),
            _ => None,
        }
    }

    /// Number of joints.
    pub fn count(&self) -> usize {
        self.joints.len()
    }

    /// For each joint of this convention, the BODY_25 joint it corresponds
    /// to; `None` when the convention is not anatomical (generic).
    pub fn body25_indices(&self) -> Option<Vec<usize>> {
        match self.name.as_str() {
            "body25" if self.count() == 25 => Some((0..25).collect()),
            "coco17" if self.count() == 17 => Some(COCO17_FROM_BODY25.to_vec()),
            _ => None,
        }
    }

    /// The template scaled to `height` metres, turned to face `heading`
    /// (radians from +x towards +y) and standing on the floor at `ground_xy`.
    pub fn template_at(&self, ground_xy: [f64; 2], heading: f64, height: f64) -> Vec<[f64; 3]> {
        let scale = height / TEMPLATE_HEIGHT;
        self.template
            .iter()
            .map(|p| place(p, scale, ground_xy, heading))
            .collect()
    }
}

/// Scales a body-frame point, rotates it by `heading` about z and moves it to
/// `ground_xy`.
pub(crate) fn place(p: &[f64; 3], scale: f64, ground_xy: [f64; 2], heading: f64) -> [f64; 3] {
    let (s, c) = heading.sin_cos();
    let (x, y) = (p[0] * scale, p[1] * scale);
    [
        ground_xy[0] + c * x - s * y,
        ground_xy[1] + s * x + c * y,
        p[2] * scale,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all() -> Vec<Skeleton> {
        vec![Skeleton::body25(), Skeleton::coco17(), Skeleton::generic(5)]
    }

    #[test]
    fn counts_match_conventions() {
        assert_eq!(Skeleton::body25().count(), 25);
        assert_eq!(Skeleton::coco17().count(), 17);
        assert_eq!(Skeleton::generic(7).count(), 7);
        assert_eq!(Skeleton::generic(7).template.len(), 7);
        assert!(Skeleton::by_name("coco17").is_some());
        assert!(Skeleton::by_name("halpe").is_none());
        for s in all() {
            assert_eq!(s.template.len(), s.count());
        }
    }

    #[test]
    fn limbs_are_in_range_and_not_degenerate() {
        for s in all() {
            for &(a, b) in &s.limbs {
                assert!(a < s.count() && b < s.count() && a != b, "{}", s.name);
            }
        }
    }

    #[test]
    fn template_feet_on_floor_and_head_near_height() {
        for s in [Skeleton::body25(), Skeleton::coco17()] {
            let h = 1.6;
            let pts = s.template_at([2.0, -1.0], 0.7, h);
            let zmin = pts.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
            let zmax = pts.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
            assert!(zmin < 0.1, "{}: feet at {zmin}", s.name);
            assert!(zmax > 0.9 * h && zmax < h, "{}: head at {zmax}", s.name);
        }
    }

    #[test]
    fn template_faces_heading_and_keeps_sides() {
        let s = Skeleton::body25();
        // Facing +y, the person's right is +x.
        let pts = s.template_at([0.0, 0.0], std::f64::consts::FRAC_PI_2, 1.75);
        assert!(pts[0][1] > 0.05, "nose forward: {:?}", pts[0]);
        assert!(pts[2][0] > 0.1 && pts[5][0] < -0.1);
        let width = (pts[2][0] - pts[5][0]).abs();
        assert!((width - 0.38).abs() < 0.01);
    }

    #[test]
    fn coco_maps_onto_body25_parts() {
        let c = Skeleton::coco17();
        let idx = c.body25_indices().unwrap();
        let b = Skeleton::body25();
        assert_eq!(b.joints[idx[5]], "LShoulder");
        assert_eq!(b.joints[idx[16]], "RAnkle");
        assert!(Skeleton::generic(3).body25_indices().is_none());
    }
}
