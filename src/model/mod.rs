//! The plain data every layer shares: calibrated cameras, the frames of
//! detections they deliver and the tracker's estimates, keypoint
//! conventions (skeletons), and the floor area of interest.

pub mod area;
pub mod camera;
pub mod frame;
pub mod skeleton;

pub use area::Area;
pub use camera::{Camera, Distortion};
pub use frame::{Detection, Frame, TrackEstimate};
pub use skeleton::Skeleton;
