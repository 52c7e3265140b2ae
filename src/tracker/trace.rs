//! The tracker's decisions, for a user to read when a setup misbehaves
//! (`track run --trace FILE`, one JSON object per line).
//!
//! Recorded only when asked for ([`crate::tracker::Tracker::with_trace`]):
//! a run without a trace pays one branch per camera and stage.

use serde::Serialize;

/// One candidate a track could have taken in one camera.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pair {
    /// Index of the detection among the camera's detections of the frame,
    /// in input order.
    pub detection: usize,
    /// Its cost: `-ln N(box)` minus the track's threshold `tau_i`, plus the
    /// appearance term; negative costs beat missing the track.
    pub cost: f64,
}

/// How a birth got its identity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Identity {
    /// A new identity.
    New,
    /// A recently lost track close by, taken up again.
    LostNearby,
    /// A lost or deleted track whose appearance it matched.
    Appearance,
}

/// Why a track was deleted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Reason {
    /// Missed for longer than `max_missed_seconds`.
    Lost,
    /// A duplicate of an older track.
    Duplicate,
}

/// One decision of one frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum TraceEvent {
    /// A track's association in one camera: what passed its ground gate,
    /// what passed the cost and Mahalanobis gates (with costs), and what it
    /// took. Written for every track that had a detection in its ground
    /// gate or took one.
    Assign {
        /// Frame number.
        frame: i64,
        /// Camera name.
        camera: String,
        /// Track id.
        track: u64,
        /// Detections within its ground gate.
        in_ground_gate: usize,
        /// The feasible pairs.
        feasible: Vec<Pair>,
        /// The detection it took (`None`: missed in this camera).
        took: Option<usize>,
        /// Whether the shape-change mode scored the pair it took.
        shape_change: bool,
    },
    /// A camera's detections that no track took: the birth's input.
    Unassigned {
        /// Frame number.
        frame: i64,
        /// Camera name.
        camera: String,
        /// Detection indices.
        detections: Vec<usize>,
    },
    /// A camera whose matches were not used (its health is not `ok`).
    SetAside {
        /// Frame number.
        frame: i64,
        /// Camera name.
        camera: String,
    },
    /// A track started (or an identity taken up again) from unassigned
    /// detections.
    Birth {
        /// Frame number.
        frame: i64,
        /// Track id.
        track: u64,
        /// Its floor position (m).
        floor: [f64; 2],
        /// The detections it was made of: `(camera, detection index)`.
        detections: Vec<(String, usize)>,
        /// Where its identity came from.
        identity: Identity,
    },
    /// A track deleted.
    Death {
        /// Frame number.
        frame: i64,
        /// Track id.
        track: u64,
        /// Why.
        reason: Reason,
    },
}
