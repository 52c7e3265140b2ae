//! The plain data that flows through the tracker: detections in, estimates out.

/// One 2D person detection in one camera image.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// `[left, top, width, height]` in pixels; width and height are positive.
    pub bbox: [f64; 4],
    /// Detector confidence, usually in [0, 1].
    pub score: f64,
    /// `[x, y, score]` per keypoint in the input convention; empty when the
    /// detector gives boxes only. A keypoint that was not found has score 0.
    pub keypoints: Vec<[f64; 3]>,
}

impl Detection {
    /// Bottom centre of the box in pixels: where the feet touch the floor.
    pub fn foot(&self) -> [f64; 2] {
        [
            self.bbox[0] + 0.5 * self.bbox[2],
            self.bbox[1] + self.bbox[3],
        ]
    }
}

/// All cameras' detections at one time step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Frame {
    /// Frame number as in the input files.
    pub number: i64,
    /// One entry per camera, in the order of the calibration file. `None`
    /// means the camera was off (it says nothing); `Some(vec![])` means it saw
    /// nobody.
    pub views: Vec<Option<Vec<Detection>>>,
}

/// The estimate of one track at one frame, as written to the outputs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackEstimate {
    /// Stable positive identity.
    pub id: u64,
    /// Ellipsoid centre in metres.
    pub centre: [f64; 3],
    /// Ellipsoid half-lengths in metres.
    pub half: [f64; 3],
    /// 3D keypoints `(position, observed)`: `observed` is false for joints
    /// that were never measured and still sit where the template put them.
    pub keypoints: Vec<([f64; 3], bool)>,
    /// Velocity of the centre, metres per second.
    pub velocity: [f64; 3],
    /// Standard deviation of the centre along x, y, z (square roots of the
    /// diagonal of its covariance), metres.
    pub centre_std: [f64; 3],
}
