//! The per-frame camera health CSV (`[output] health`):
//! `frame,camera,status,nis_mean,nis_others,nis_sigmas,residual_x_px,residual_y_px,shift_x_px,shift_y_px,shift_scatter,shift_sigmas,matched_fraction,lag_s,lag_sigmas`,
//! one row per frame and camera, written atomically like the other outputs.
//! A statistic without enough samples yet is left empty.

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::io::files::AtomicFile;
use crate::tracker::health::CameraHealth;

/// The header of the health CSV.
pub const HEALTH_HEADER: &str = "frame,camera,status,nis_mean,nis_others,nis_sigmas,residual_x_px,residual_y_px,shift_x_px,shift_y_px,shift_scatter,shift_sigmas,matched_fraction,lag_s,lag_sigmas";

/// Writes the health CSV frame by frame; nothing appears until
/// [`HealthCsvWriter::finish`].
pub struct HealthCsvWriter {
    out: AtomicFile,
}

/// A value with `decimals` decimals, or nothing when it is not a number.
fn cell(v: f64, decimals: usize) -> String {
    if v.is_finite() {
        format!("{v:.decimals$}")
    } else {
        String::new()
    }
}

impl HealthCsvWriter {
    /// Starts the file at `path` (a hidden temporary until finished).
    pub fn create(path: &Path) -> Result<HealthCsvWriter> {
        let mut out = AtomicFile::create(path)?;
        writeln!(out, "{HEALTH_HEADER}").map_err(|e| Error::io(path, e))?;
        Ok(HealthCsvWriter { out })
    }

    /// One row per camera for `frame`.
    pub fn write_frame(&mut self, frame: i64, cameras: &[CameraHealth]) -> Result<()> {
        for c in cameras {
            writeln!(
                self.out,
                "{frame},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                c.name,
                c.status.name(),
                cell(c.nis_mean, 3),
                cell(c.nis_others, 3),
                cell(c.nis_sigmas, 2),
                cell(c.residual_px[0], 2),
                cell(c.residual_px[1], 2),
                cell(c.shift_px[0], 2),
                cell(c.shift_px[1], 2),
                cell(c.shift_scatter, 3),
                cell(c.shift_sigmas, 2),
                cell(c.matched_fraction, 3),
                cell(c.lag_s, 4),
                cell(c.lag_sigmas, 2),
            )
            .map_err(|e| Error::io(self.out.path(), e))?;
        }
        Ok(())
    }

    /// Makes the file appear.
    pub fn finish(self) -> Result<()> {
        self.out.commit()
    }
}
