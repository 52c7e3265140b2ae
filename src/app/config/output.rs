//! `[output]`: the files a batch run writes.

use serde::Deserialize;
use std::path::PathBuf;

/// `[output]`: files written at the end of a batch run (atomically).
#[derive(Debug, Clone, Deserialize)]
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
    /// Add the centre's velocity `vx,vy,vz` (m/s) to the tracks (CSV and
    /// `track stream`). Default false.
    #[serde(default)]
    pub velocity: bool,
    /// Add the centre's standard deviations `std_x,std_y,std_z` (m, the
    /// square roots of its covariance's diagonal) to the tracks. Default
    /// false.
    #[serde(default)]
    pub covariance: bool,
    /// Camera health per frame and camera: CSV
    /// `frame,camera,status,nis_mean,nis_others,nis_sigmas,residual_x_px,residual_y_px,shift_x_px,shift_y_px,shift_scatter,shift_sigmas,matched_fraction,lag_s,lag_sigmas,partner_lag_s,partner_lag_sigmas,agreement_deg,agreement_scatter,agreement_sigmas,partners,partners_disagreeing`
    /// (see docs/health.md). Default: not written.
    #[serde(default)]
    pub health: Option<PathBuf>,
    /// The tracker's decisions, JSON Lines: per frame, camera and track the
    /// gates, costs and pick; births and deaths (see
    /// `src/tracker/trace.rs`). Default: not written.
    #[serde(default)]
    pub trace: Option<PathBuf>,
    /// The batch pass of `track run` (docs/batch.md); false writes the
    /// online output as it comes, exactly what `track stream` writes, and
    /// turns every part below off. Default true.
    #[serde(default = "yes")]
    pub batch: bool,
    /// Batch pass: smooth every pose's joints back over the whole run
    /// (Rauch-Tung-Striebel, docs/batch.md). Default true.
    #[serde(default = "yes")]
    pub smooth: bool,
    /// Batch pass: smooth the boxes too (centre, velocity, shape). Default
    /// false: on CMC2 with Faster R-CNN boxes it costs MOTA under the
    /// ground protocol (docs/batch.md).
    #[serde(default)]
    pub smooth_boxes: bool,
    /// Batch pass: hold each person's bone lengths in every pose. Default
    /// true.
    #[serde(default = "yes")]
    pub bones: bool,
    /// Batch pass: hold each person's size (the median half-axes over the
    /// track) in every frame, within `size_std`. Default false: on CMC2
    /// with Faster R-CNN boxes it costs MOTA under the ground protocol
    /// (docs/batch.md).
    #[serde(default)]
    pub keep_size: bool,
    /// Batch pass: write every box with a square footprint (both
    /// horizontal half-axes the geometric mean of the two, the footprint's
    /// area kept). Default true (docs/batch.md).
    #[serde(default = "yes")]
    pub square_footprint: bool,
    /// Batch pass: write joints the online output withheld where they are
    /// placed within `fill_std`, with `observed` 0. Default true.
    #[serde(default = "yes")]
    pub fill_joints: bool,
    /// Batch pass: write the frames of gaps inside one identity, up to
    /// `gap_seconds`. Default false: with Faster R-CNN boxes the filled
    /// frames are false positives on CMC1 and CMC2 (docs/batch.md).
    #[serde(default)]
    pub fill_gaps: bool,
    /// Batch pass: join fragments of one person. Default true.
    #[serde(default = "yes")]
    pub stitch: bool,
    /// Longest gap written (s). Default 1.5.
    #[serde(default = "default_gap_seconds")]
    pub gap_seconds: f64,
    /// Longest time between two fragments joined (s). Default 6.
    #[serde(default = "default_stitch_seconds")]
    pub stitch_seconds: f64,
    /// How much the distance of two keypoints of one bone changes as a
    /// person moves (m). Default 0.02.
    #[serde(default = "default_bone_std")]
    pub bone_std: f64,
    /// Largest posterior std (m) of a joint written though the online
    /// output withheld it. Default 0.05.
    #[serde(default = "default_fill_std")]
    pub fill_std: f64,
    /// How much a walking person's half-axes truly change (log units).
    /// Default 0.05.
    #[serde(default = "default_size_std")]
    pub size_std: f64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            tracks: None,
            poses: None,
            format: Default::default(),
            velocity: false,
            covariance: false,
            health: None,
            trace: None,
            batch: true,
            smooth: true,
            smooth_boxes: false,
            bones: true,
            keep_size: false,
            square_footprint: true,
            fill_joints: true,
            fill_gaps: false,
            stitch: true,
            gap_seconds: default_gap_seconds(),
            stitch_seconds: default_stitch_seconds(),
            bone_std: default_bone_std(),
            fill_std: default_fill_std(),
            size_std: default_size_std(),
        }
    }
}

fn yes() -> bool {
    true
}
fn default_gap_seconds() -> f64 {
    1.5
}
fn default_stitch_seconds() -> f64 {
    6.0
}
fn default_bone_std() -> f64 {
    0.02
}
fn default_fill_std() -> f64 {
    0.05
}
fn default_size_std() -> f64 {
    0.05
}

impl OutputConfig {
    /// The batch pass these keys ask for, at `fps` frames per second
    /// (`None`: every part off, the online output is written as it comes).
    pub fn batch_params(&self, fps: f64) -> Option<crate::batch::BatchParams> {
        if !self.batch {
            return None;
        }
        let ticks = |s: f64| (s * fps).round().max(0.0) as u64;
        let p = crate::batch::BatchParams {
            smooth: self.smooth,
            smooth_boxes: self.smooth_boxes,
            bones: self.bones,
            keep_size: self.keep_size,
            square_footprint: self.square_footprint,
            fill_joints: self.fill_joints,
            fill_gaps: self.fill_gaps,
            stitch: self.stitch,
            gap_ticks: ticks(self.gap_seconds),
            stitch_ticks: ticks(self.stitch_seconds),
            bone_std: self.bone_std,
            fill_std: self.fill_std,
            size_std: self.size_std,
        };
        p.any().then_some(p)
    }

    /// The optional track columns these keys ask for.
    pub fn track_columns(&self) -> crate::io::TrackColumns {
        crate::io::TrackColumns {
            velocity: self.velocity,
            covariance: self.covariance,
        }
    }
}
