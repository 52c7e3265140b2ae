//! `[output]`: the files a batch run writes.

use serde::Deserialize;
use std::path::PathBuf;

/// `[output]`: files written at the end of a batch run (atomically).
#[derive(Debug, Clone, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// Tracks: CSV `frame,id,x,y,z,half_x,half_y,half_z`, or with `format =
    /// "mot"` the MOT world layout.
    pub tracks: Option<PathBuf>,
    /// Poses: CSV `frame,id,joint,x,y,z,observed`, or with `format =
    /// "easymocap"` a folder of `<frame:06d>.json` keypoints3d files.
    pub poses: Option<PathBuf>,
    /// `"csv"`, `"mot"` or `"easymocap"` (see [`crate::io::output`]).
    /// Default `"csv"`.
    #[serde(default)]
    pub format: crate::io::OutputFormat,
}
