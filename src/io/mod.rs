//! Reading calibrations and detections, writing results.
//!
//! Every reader turns its format into one stream of [`Frame`]s with one view
//! per camera in calibration order, and rejects bad input with an
//! [`Error::Input`] that names the file, the line (or frame/camera) and the
//! field. Recoverable oddities (a box partly outside the image, a keypoint
//! that was not found) pass through untouched: judging them is the tracker's
//! business, not the reader's.
//!
//! - [`calibration`]: every calibration format, detected or named (ours,
//!   OpenCV FileStorage / EasyMocap, anipose, Panoptic, VoxelPose).
//! - [`detections`]: the detection readers (MOTChallenge, OpenPose,
//!   AlphaPose, MMPose, EasyMocap, native JSON Lines).
//! - [`output`]: the result writers (our CSV, MOT, EasyMocap) and the choice
//!   between them.
//! - [`files`]: what all of them read and write through (text files, JSON
//!   errors at their line, atomic output files).
//!
//! [`Frame`]: crate::model::frame::Frame
//! [`Error::Input`]: crate::error::Error::Input

pub mod calibration;
pub mod detections;
pub mod files;
pub mod output;

pub use calibration::{load_calibration, load_cameras, CalibrationFormat, CalibrationOptions};
pub use detections::jsonl::{frames_from_reader, JsonlWriter};
pub use detections::{open_detections, DetectionFormat, FrameRule, FrameStream, ReadOptions};
pub(crate) use files::read_text;
pub use files::AtomicFile;
pub use output::csv::{PoseCsvWriter, TrackColumns, TrackCsvWriter};
pub use output::{create_writers, create_writers_with, OutputFormat, ResultWriter};
