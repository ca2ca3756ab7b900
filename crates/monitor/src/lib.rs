//! The landing monitor: the seed paper's pipeline from reference library to the
//! per-frame LAND/ABORT decision.
//!
//! - [`ReferenceLibrary`]: the reference images ("prior knowledge") with SIFT computed once.
//! - [`Monitor`]: one call to [`Monitor::step`] per camera frame, with the frame
//!   (or `None` when it failed to decode) and the telemetry sample aligned to it.
//!   It detects the runway with SIFT + ratio test + RANSAC homography against every
//!   reference, tracks it between detections, refines every N frames, and decides.
//! - [`FrameRecord`]: everything the monitor concluded about a frame;
//!   [`FrameRecord::to_result_row`] gives the `results.csv` row of FORMATS.md.
//! - [`Config`]: the settings of `glidepath.toml`.
//!
//! Decision rules: `decision.mode = "paper"` is the seed paper's counter exactly
//! (static point inside the box +1, outside −1, counter < 0 → ABORT). The default
//! rule tests the crab-corrected flight-path point, bounds the counter, applies
//! hysteresis, freezes at a decision gate and never says LAND without a fresh
//! valid detection. See `docs/monitor.md`.

use std::path::PathBuf;

use glidepath_io::{Decision, PoseEstimate, ResultRow, Source, TelemetryRow};

pub mod config;
mod continuity;
pub mod decision;
mod feature_cache;
pub mod geometry;
mod guided;
pub mod library;
mod lights;
mod monitor;
mod plane;
mod plane_track;
mod pose;
mod raster;
mod search;
mod verify;

pub use config::{
    Config, DecisionConfig, DecisionMode, DetectConfig, DetectorKind, FeaturesConfig, FitModel,
    GapAction, PoseConfig, RunConfig, SiftConfig, StaleAction, Stills, TelemetryConfig,
    TelemetryMode, TrackConfig, TrackerChoice,
};
pub use library::{FeatureOptions, Reference, ReferenceLibrary};
pub use monitor::{Monitor, MonitorStats};

/// Errors of the monitor, all raised at start; [`Monitor::step`] never fails.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// The configuration file is unreadable or a key is wrong; the message names the key.
    #[error("config {}: {message}", path.display())]
    Config {
        /// The file (empty when parsed from a string).
        path: PathBuf,
        /// What is wrong, naming the key and line.
        message: String,
    },
    /// No reference in the directory is usable.
    #[error("no usable reference in {}: {}", dir.display(), problems.join("; "))]
    NoReferences {
        /// The references directory.
        dir: PathBuf,
        /// One message per reference, naming it.
        problems: Vec<String>,
    },
    /// camera.json or runway.json is unusable for the monitor.
    #[error("{0}")]
    Setup(String),
}

/// The autopilot's state at (or just before) a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetrySample {
    /// When the sample was taken, seconds, on the same clock as frame times.
    pub time_s: f64,
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// True heading, degrees clockwise from north.
    pub heading_deg: f64,
    /// Ground speed, m/s, if known.
    pub ground_speed_mps: Option<f64>,
    /// Track over ground, degrees clockwise from north, if known.
    pub track_deg: Option<f64>,
    /// Whether the autopilot's current waypoint is the landing waypoint.
    pub landing_active: bool,
}

impl From<&TelemetryRow> for TelemetrySample {
    fn from(r: &TelemetryRow) -> Self {
        Self {
            time_s: r.time_s,
            lat_deg: r.lat_deg,
            lon_deg: r.lon_deg,
            alt_m: r.alt_m,
            roll_deg: r.roll_deg,
            pitch_deg: r.pitch_deg,
            heading_deg: r.heading_deg,
            ground_speed_mps: Some(r.ground_speed_mps).filter(|v| v.is_finite()),
            track_deg: Some(r.track_deg).filter(|v| v.is_finite()),
            landing_active: r.landing_active,
        }
    }
}

/// One frame for [`Monitor::step`].
#[derive(Debug, Clone, Copy)]
pub struct FrameInput<'a> {
    /// Frame number.
    pub index: u64,
    /// Frame time, seconds.
    pub time_s: f64,
    /// The frame, or `None` when it failed to decode (skipped, never LAND).
    pub image: Option<&'a image::RgbImage>,
    /// The telemetry aligned to this frame, or `None` (no telemetry, or a gap).
    pub telemetry: Option<TelemetrySample>,
}

/// Everything the monitor concluded about one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord {
    /// Frame number.
    pub frame: u64,
    /// Frame time, seconds.
    pub time_s: f64,
    /// Whether the monitor was active (not STANDBY because of activation).
    pub active: bool,
    /// Whether the runway is reported in this frame.
    pub detected: bool,
    /// The runway box (visible part, clipped to the image), pixels.
    pub bbox: Option<[f64; 4]>,
    /// The runway polygon (near-left, far-left, far-right, near-right) when all
    /// four corners are in front of the camera.
    pub corners: Option<[[f64; 2]; 4]>,
    /// Where the box came from.
    pub source: Source,
    /// Processing time of this frame, milliseconds.
    pub ms: f64,
    /// The static-point counter after this frame.
    pub counter: i64,
    /// The decision after this frame.
    pub decision: Decision,
    /// `references.json` index of the winning reference when detection succeeded.
    pub reference: Option<usize>,
    /// RANSAC inliers of the winning reference.
    pub inliers: Option<usize>,
    /// Good (ratio-test) matches of the winning reference.
    pub matches: Option<usize>,
    /// Confidence in [0, 1]: the inlier fraction on detections, the tracker's
    /// peak-to-sidelobe ratio mapped to `psr / (psr + 5)` on tracked frames,
    /// 0 without a box.
    pub confidence: f64,
    /// Distance to the landing point from telemetry (Haversine), metres, or -1.
    pub distance_m: f64,
    /// Height above the landing point from telemetry, metres, or `None`.
    pub height_m: Option<f64>,
    /// The camera's static point.
    pub static_point: [f64; 2],
    /// The crab-corrected flight-path point, when telemetry gives track and heading.
    pub flight_path_point: Option<[f64; 2]>,
    /// Whether the decision gate has been passed (the decision is frozen).
    pub gate_passed: bool,
    /// Position relative to the runway from this frame's detected polygon
    /// alone (no GNSS), with runway.json; `None` on tracked frames.
    pub pose: Option<PoseEstimate>,
    /// Why detection ran and failed, or other remarks (decode failure, telemetry gap).
    pub note: Option<String>,
}

impl FrameRecord {
    /// The `results.csv` row (FORMATS.md) with the optional polygon, reference
    /// and inlier columns.
    pub fn to_result_row(&self) -> ResultRow {
        ResultRow {
            frame: self.frame,
            detected: self.detected,
            bbox: self.bbox,
            source: self.source,
            ms: self.ms,
            counter: self.counter,
            decision: self.decision,
            corners: self.corners,
            reference: self.reference,
            inliers: self.inliers,
            pose: self.pose,
            time_s: Some(self.time_s),
        }
    }
}
