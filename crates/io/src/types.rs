//! The records of every scenario file.

use serde::{Deserialize, Serialize};

/// A WGS84 position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeoPoint {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
}

/// `camera.json`: the pinhole camera fixed to the airframe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length in x, pixels.
    pub fx: f64,
    /// Focal length in y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// The fixed image point the aircraft flies towards; `[cx, cy]` when absent in the file.
    pub static_point: [f64; 2],
    /// OpenCV radial-tangential distortion `[k1, k2, p1, p2, k3]`, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distortion: Option<[f64; 5]>,
}

/// `runway.json`: where the runway is on Earth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Runway {
    /// Name, for example `"EGXX 25"`.
    pub name: String,
    /// The approach end of the runway, on the centre line.
    pub threshold: GeoPoint,
    /// The far end, on the centre line.
    pub end: GeoPoint,
    /// The touchdown aim point on the centre line; distances are measured to it.
    pub landing_point: GeoPoint,
    /// Width, metres.
    pub width_m: f64,
    /// Length, metres.
    pub length_m: f64,
    /// True heading of the runway (approach direction), degrees.
    pub heading_deg: f64,
}

/// One entry of `refs/references.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceEntry {
    /// Image file, relative to the `refs/` directory.
    pub file: String,
    /// Distance to the landing point when it was taken, metres, or -1.
    #[serde(default = "minus_one")]
    pub distance_m: f64,
    /// Near-left, far-left, far-right and near-right runway corners in the
    /// reference image's pixels; `None` means the whole image is the runway.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub corners: Option<[[f64; 2]; 4]>,
}

fn minus_one() -> f64 {
    -1.0
}

/// `refs/references.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct References {
    /// The reference images.
    pub references: Vec<ReferenceEntry>,
}

/// One row of `telemetry.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TelemetryRow {
    /// Frame number, from 0.
    pub frame: u64,
    /// Time of the frame, seconds.
    pub time_s: f64,
    /// Latitude, degrees.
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
    /// Ground speed, m/s.
    pub ground_speed_mps: f64,
    /// Track over ground, degrees clockwise from north.
    pub track_deg: f64,
    /// Whether the autopilot's current waypoint is the landing waypoint.
    pub landing_active: bool,
}

/// One row of `truth.csv`, with the optional richer columns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TruthRow {
    /// Frame number.
    pub frame: u64,
    /// Haversine distance to the landing point, metres, or -1.
    pub distance_m: f64,
    /// Whether the runway covers at least 40 pixels of the image.
    pub visible: bool,
    /// Runway area inside the image, pixels.
    pub area_px: f64,
    /// Bounding box of the visible runway `[x0, y0, x1, y1]`, or `None`.
    pub bbox: Option<[f64; 4]>,
    /// Offset from the extended centre line, metres, positive left.
    pub lateral_m: f64,
    /// Whether landing from here is right.
    pub on_track: bool,
    /// Corner pixels (near-left, far-left, far-right, near-right), if known.
    pub corners: Option<[[f64; 2]; 4]>,
}

/// Where the runway box came from in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// Feature matching ran on this frame.
    Detect,
    /// The tracker produced the box.
    Track,
    /// No box.
    None,
}

/// The monitor's decision after a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "UPPERCASE")]
pub enum Decision {
    /// The monitor is not active.
    Standby,
    /// The landing may go on.
    Land,
    /// Go around.
    Abort,
}

/// One row of `results.csv`, with the optional columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultRow {
    /// Frame number.
    pub frame: u64,
    /// Whether the monitor reports the runway.
    pub detected: bool,
    /// The reported box `[x0, y0, x1, y1]`, or `None`.
    pub bbox: Option<[f64; 4]>,
    /// Where the box came from.
    pub source: Source,
    /// Processing time, milliseconds.
    pub ms: f64,
    /// The static-point counter after this frame.
    pub counter: i64,
    /// The decision after this frame.
    pub decision: Decision,
    /// The runway polygon, if known.
    pub corners: Option<[[f64; 2]; 4]>,
    /// Index of the winning reference, if detection ran and succeeded.
    pub reference: Option<usize>,
    /// Inlier matches of the winning reference.
    pub inliers: Option<usize>,
    /// The aircraft's position relative to the runway estimated from the
    /// detected polygon alone (no GNSS), if it was estimated for this frame.
    pub pose: Option<PoseEstimate>,
    /// The frame's time, seconds (optional column `time_s`): telemetry's
    /// time, the video's timestamp or frame / fps; `None` when the frames
    /// carry no clock (independent stills).
    #[serde(default)]
    pub time_s: Option<f64>,
}

/// Vision-only position relative to the runway (optional `results.csv` columns
/// `pose_along_m`, `pose_lateral_m`, `pose_height_m`, `pose_glide_dev_deg`; empty when absent).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseEstimate {
    /// Distance to the landing point along the runway axis, metres, positive before it.
    pub along_m: f64,
    /// Offset from the extended centre line, metres, positive left (as `truth.csv`).
    pub lateral_m: f64,
    /// Height above the runway plane, metres.
    pub height_m: f64,
    /// Elevation seen from the landing point minus the nominal glide slope, degrees (positive = high).
    pub glide_deviation_deg: f64,
}

/// `scenario.json`: what kind of approach a scenario is.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScenarioInfo {
    /// `clear`, `difficult` or `crosswind` (the seed paper's Table I columns);
    /// other labels are kept as written.
    pub label: String,
    /// Approach profile, free text (for example `"standard"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<String>,
    /// Weather, free text (for example `"rain"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weather: Option<String>,
    /// Random seed the scenario was made with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}
