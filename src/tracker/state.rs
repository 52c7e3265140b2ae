//! Track state: the layout of the kinematic block, keypoint blocks, and the
//! `Track` record the lifecycle works on.
//!
//! The kinematic block is `[centre (3), velocity (3), log half-axes (3)]`: the
//! person is an axis-aligned ellipsoid whose centre moves with constant
//! velocity and whose log half-axes follow a random walk. Each keypoint has its
//! own independent `[position (3), velocity (3)]` Gaussian: the joint
//! covariance would be `9 + 6P` square, but the method never couples keypoints
//! with each other or with the body, so independent 6x6 blocks are exact for
//! it and keep the cost linear in P.

use nalgebra::{SMatrix, SVector, Vector3};

/// Dimension of the kinematic + shape block.
pub const KIN_DIM: usize = 9;
/// First index of the centre `(x, y, z)` in the kinematic block.
pub const CENTRE: usize = 0;
/// First index of the velocity `(vx, vy, vz)` in the kinematic block.
pub const VELOCITY: usize = 3;
/// First index of the log half-axes `(log a_x, log a_y, log a_z)`.
pub const SHAPE: usize = 6;
/// Dimension of one keypoint block: position and velocity.
pub const KP_DIM: usize = 6;

/// Mean of the kinematic block.
pub type KinVector = SVector<f64, KIN_DIM>;
/// Covariance of the kinematic block.
pub type KinMatrix = SMatrix<f64, KIN_DIM, KIN_DIM>;
/// Mean of a keypoint block.
pub type KpVector = SVector<f64, KP_DIM>;
/// Covariance of a keypoint block.
pub type KpMatrix = SMatrix<f64, KP_DIM, KP_DIM>;

/// A Gaussian over a fixed-size vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian<const N: usize> {
    /// Mean.
    pub mean: SVector<f64, N>,
    /// Covariance (symmetric positive definite).
    pub cov: SMatrix<f64, N, N>,
}

/// Accessors of the kinematic block, so no caller spells an offset.
impl Gaussian<KIN_DIM> {
    /// Ellipsoid centre.
    pub fn centre(&self) -> Vector3<f64> {
        self.mean.fixed_rows::<3>(CENTRE).into_owned()
    }
    /// Centre velocity (metres per second).
    pub fn velocity(&self) -> Vector3<f64> {
        self.mean.fixed_rows::<3>(VELOCITY).into_owned()
    }
    /// Ellipsoid half-axes in metres (exp of the log-shape state).
    pub fn half_axes(&self) -> Vector3<f64> {
        self.mean
            .fixed_rows::<3>(SHAPE)
            .map(crate::numeric::elementary::exp)
    }
}

/// One 3D keypoint of a track.
#[derive(Debug, Clone, PartialEq)]
pub struct Keypoint {
    /// Position and velocity.
    pub state: Gaussian<KP_DIM>,
    /// Whether any camera has ever measured it (else it is the template's).
    pub observed: bool,
    /// Set by a measurement update, cleared when the tracker files it under
    /// its camera in `seen`.
    pub measured: bool,
    /// Per camera (calibration order), the last frame in which that camera
    /// measured this keypoint; shorter than the camera list (or
    /// [`NEVER_SEEN`]) for cameras that never did.
    pub seen: Vec<i64>,
}

/// The frame number of "never" in [`Keypoint::seen`].
pub const NEVER_SEEN: i64 = i64::MIN;

impl Keypoint {
    /// Position of the keypoint.
    pub fn position(&self) -> Vector3<f64> {
        self.state.mean.fixed_rows::<3>(0).into_owned()
    }

    /// Files a measurement by `camera` in `frame`.
    pub fn seen_by(&mut self, camera: usize, frame: i64) {
        if self.seen.len() <= camera {
            self.seen.resize(camera + 1, NEVER_SEEN);
        }
        self.seen[camera] = frame;
    }

    /// Distinct cameras that measured this keypoint in frame `since` or later.
    pub fn cameras_since(&self, since: i64) -> usize {
        self.seen.iter().filter(|&&f| f >= since).count()
    }
}

/// One tracked person.
#[derive(Debug, Clone)]
pub struct Track {
    /// Stable identity, unique within a tracker instance, starting at 1.
    pub id: u64,
    /// Centre, velocity and shape.
    pub kin: Gaussian<KIN_DIM>,
    /// 3D keypoints in the input convention (empty for box-only input).
    pub keypoints: Vec<Keypoint>,
    /// Frame number at which the track was born.
    pub born: i64,
    /// Frames in a row without any detection (0 when detected this frame).
    pub misses: usize,
    /// Frames with at least one detection since birth.
    pub hits: usize,
    /// What the track looked like to each camera (empty without
    /// embeddings).
    pub appearance: crate::tracker::appearance::Appearance,
}

impl Track {
    /// Whether the track was detected in the current frame.
    pub fn is_active(&self) -> bool {
        self.misses == 0
    }
}
