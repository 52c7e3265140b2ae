//! `track`: online multi-camera 3D multi-person tracking and 3D pose estimation.
//!
//! The tracker is a single-hypothesis, per-camera-assignment approximation of
//! the multi-sensor GLMB filter.
pub mod camera;
pub mod camera_report;
pub mod elementary;
pub mod error;
pub mod eval;
pub mod frame;
pub mod io;
pub mod lap;
pub mod linalg;
pub mod sim;
pub mod simd;
pub mod skeleton;

pub use camera::Camera;
pub use error::{Error, Result};
pub use frame::{Detection, Frame, TrackEstimate};
pub mod associate;
pub mod birth;
pub mod config;
pub mod demo;
pub mod keypoints;
pub mod lifecycle;
pub mod measurement;
pub mod motion;
pub mod pipeline;
pub mod plot;
pub mod state;
pub mod stream;
pub mod tracker;
pub mod ukf;
pub mod update;
