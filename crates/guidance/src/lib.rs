//! Landing guidance from the runway polygon the monitor detects.
//!
//! Given the four runway corners in image pixels (near-left, far-left,
//! far-right, near-right, as in `refs/references.json`), the camera model
//! and the runway's known size, [`estimate_guidance`] recovers the camera
//! pose relative to the runway (planar PnP: homography by DLT, decomposed
//! with the intrinsics, refined by Levenberg–Marquardt on the reprojection
//! error) and turns it into the quantities an approach needs: along-track
//! distance to the landing point, lateral offset from the centre line,
//! height, glide-path angle and deviation, heading relative to the runway,
//! with a reprojection error and propagated standard deviations.
//!
//! [`project_runway`] is the inverse (pose → corner pixels), and
//! [`predict_corners_from_telemetry`] predicts where the runway must appear
//! from the autopilot's position and attitude.
//!
//! Frames: the runway frame of `glidepath-geo` (origin at the landing point,
//! `x` along the runway in the landing direction, `y` left, `z` up). Camera
//! frame (OpenCV): `x` right, `y` down, `z` forward. Body frame: forward,
//! right, down; attitude as roll, pitch, yaw (Z-Y-X).

// `!(x > 0.0)` is used on purpose: it is true for NaN, so NaN is rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod attitude;
pub mod dlt;
mod lens;
mod pose;
pub mod rigid;

pub use attitude::{
    aircraft_camera_pose, body_to_runway, camera_to_body, euler_of_body_to_runway, predict_corners,
    predict_corners_from_telemetry, telemetry_pose, AircraftState, Attitude,
};
pub use lens::Lens;
pub use pose::{estimate_pose, project_points, project_runway, PoseEstimate};

use glidepath_io::{Camera, Runway};
use nalgebra::{Matrix3, Vector3};

/// Errors of pose estimation and guidance.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GuidanceError {
    /// The camera model is unusable.
    #[error("camera: {0}")]
    BadCamera(String),
    /// The runway description is unusable.
    #[error("runway: {0}")]
    BadRunway(String),
    /// An input value is NaN or infinite.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which input.
        what: String,
    },
    /// A pixel could not be undistorted.
    #[error(
        "cannot undistort pixel ({u:.1}, {v:.1}): outside the valid range of the distortion model"
    )]
    Undistort {
        /// Pixel x.
        u: f64,
        /// Pixel y.
        v: f64,
    },
    /// The corners do not form a usable view of a plane rectangle.
    #[error("degenerate runway polygon: {0}")]
    Degenerate(String),
    /// A runway point lies behind the camera.
    #[error("runway corner {index} is behind the camera")]
    BehindCamera {
        /// Corner index (0 near-left, 1 far-left, 2 far-right, 3 near-right).
        index: usize,
    },
    /// The fitted pose does not explain the corners well enough.
    #[error("reprojection error {rms_px:.2} px RMS exceeds the limit {limit_px:.2} px")]
    PoorFit {
        /// RMS reprojection error, pixels.
        rms_px: f64,
        /// Configured limit, pixels.
        limit_px: f64,
    },
}

/// Settings of guidance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceConfig {
    /// The nominal glide slope, degrees (default 3).
    pub glide_slope_deg: f64,
    /// Largest accepted RMS reprojection error of the 4 corners, pixels (default 4).
    pub max_reprojection_px: f64,
    /// Assumed standard deviation of a corner coordinate, pixels, for the
    /// propagated uncertainties (default 1).
    pub pixel_sigma_px: f64,
    /// Smallest accepted polygon area, square pixels (default 20).
    pub min_area_px: f64,
    /// Camera mount pitch below the body's forward axis, degrees (default 0),
    /// used to turn the camera attitude into the aircraft's.
    pub mount_pitch_deg: f64,
}

impl Default for GuidanceConfig {
    fn default() -> Self {
        GuidanceConfig {
            glide_slope_deg: 3.0,
            max_reprojection_px: 4.0,
            pixel_sigma_px: 1.0,
            min_area_px: 20.0,
            mount_pitch_deg: 0.0,
        }
    }
}

/// The runway as a rectangle in its own frame (metres, `z = 0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunwayModel {
    /// Near-left, far-left, far-right, near-right corners `[x, y]`, runway frame.
    pub corners: [[f64; 2]; 4],
    /// Width, metres.
    pub width_m: f64,
    /// Length, metres.
    pub length_m: f64,
    /// Distance from the threshold to the landing point along the centre line, metres.
    pub threshold_to_landing_m: f64,
}

impl RunwayModel {
    /// A rectangle `width_m` wide, `length_m` long, whose near edge (the
    /// threshold) lies `threshold_to_landing_m` before the landing point.
    pub fn new(
        width_m: f64,
        length_m: f64,
        threshold_to_landing_m: f64,
    ) -> Result<RunwayModel, GuidanceError> {
        if !(width_m.is_finite() && length_m.is_finite() && threshold_to_landing_m.is_finite()) {
            return Err(GuidanceError::NotFinite {
                what: "runway size".into(),
            });
        }
        if width_m <= 0.0 || length_m <= 0.0 {
            return Err(GuidanceError::BadRunway(format!(
                "width {width_m} m and length {length_m} m must be positive"
            )));
        }
        let xn = -threshold_to_landing_m;
        let xf = length_m - threshold_to_landing_m;
        let w = width_m / 2.0;
        Ok(RunwayModel {
            corners: [[xn, w], [xf, w], [xf, -w], [xn, -w]],
            width_m,
            length_m,
            threshold_to_landing_m,
        })
    }

    /// The model of a `runway.json`: the threshold-to-landing-point distance
    /// is the landing point's along-track coordinate of the threshold (WGS84,
    /// via [`glidepath_geo::RunwayFrame`]). The runway is taken as flat
    /// (the threshold's height difference is ignored).
    pub fn from_runway(runway: &Runway) -> Result<RunwayModel, GuidanceError> {
        let lp = runway.landing_point;
        let th = runway.threshold;
        let vals = [
            lp.lat,
            lp.lon,
            lp.alt_m,
            th.lat,
            th.lon,
            th.alt_m,
            runway.heading_deg,
        ];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(GuidanceError::NotFinite {
                what: "runway position or heading".into(),
            });
        }
        let frame = glidepath_geo::RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, runway.heading_deg);
        let t = frame.to_runway(th.lat, th.lon, th.alt_m);
        let d = -t[0];
        if d < -1.0 || d > runway.length_m {
            return Err(GuidanceError::BadRunway(format!(
                "landing point is {d:.1} m beyond the threshold, outside 0..length {} m",
                runway.length_m
            )));
        }
        RunwayModel::new(runway.width_m, runway.length_m, d.max(0.0))
    }

    /// The corners as 3-D points of the runway frame.
    pub fn corners_3d(&self) -> [Vector3<f64>; 4] {
        self.corners.map(|[x, y]| Vector3::new(x, y, 0.0))
    }
}

/// The camera pose: `p_cam = rot_wc · (p_world − centre)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// World (runway frame) to camera rotation.
    pub rot_wc: Matrix3<f64>,
    /// Camera centre in the runway frame, metres.
    pub centre: Vector3<f64>,
}

impl CameraPose {
    /// The pose from a camera-to-world rotation (columns: camera right, down,
    /// forward in the runway frame) and the camera centre.
    pub fn from_camera_to_world(rot_cw: Matrix3<f64>, centre: Vector3<f64>) -> CameraPose {
        CameraPose {
            rot_wc: rot_cw.transpose(),
            centre,
        }
    }

    /// A world point in camera coordinates.
    pub fn to_camera(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot_wc * (p - self.centre)
    }
}

/// The guidance quantities of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guidance {
    /// The camera pose the quantities come from.
    pub pose: CameraPose,
    /// Distance to the landing point along the runway axis, metres (positive before it).
    pub along_track_m: f64,
    /// Offset from the (extended) centre line, metres, positive left (as `truth.csv`).
    pub lateral_m: f64,
    /// Height above the runway plane, metres.
    pub height_m: f64,
    /// Straight-line distance from the camera to the landing point, metres.
    pub slant_range_m: f64,
    /// Elevation of the camera seen from the landing point, degrees.
    pub glide_path_deg: f64,
    /// `glide_path_deg − glide_slope_deg`: positive above the nominal path.
    pub glide_deviation_deg: f64,
    /// Aircraft heading relative to the runway, degrees, clockwise (to the right) positive.
    pub heading_rel_deg: f64,
    /// Aircraft pitch, degrees, nose up positive (uses the configured mount pitch).
    pub pitch_deg: f64,
    /// Aircraft roll, degrees, right wing down positive.
    pub roll_deg: f64,
    /// RMS reprojection error of the 4 corners, pixels.
    pub reprojection_rms_px: f64,
    /// Largest corner reprojection error, pixels.
    pub reprojection_max_px: f64,
    /// Standard deviation of `along_track_m`, metres, for the configured pixel noise.
    pub sigma_along_m: f64,
    /// Standard deviation of `lateral_m`, metres.
    pub sigma_lateral_m: f64,
    /// Standard deviation of `height_m`, metres.
    pub sigma_height_m: f64,
    /// Standard deviation of `glide_path_deg`, degrees.
    pub sigma_glide_path_deg: f64,
}

/// Guidance from a pose (no uncertainty: the sigmas are zero and the
/// reprojection errors are those given).
pub fn guidance_from_pose(pose: &CameraPose, config: &GuidanceConfig) -> Guidance {
    let c = pose.centre;
    let along = -c[0];
    let glide = c[2].atan2(along).to_degrees();
    let rot_cw = pose.rot_wc.transpose();
    let body = rot_cw * camera_to_body(config.mount_pitch_deg).transpose();
    let att = euler_of_body_to_runway(&body);
    Guidance {
        pose: *pose,
        along_track_m: along,
        lateral_m: c[1],
        height_m: c[2],
        slant_range_m: c.norm(),
        glide_path_deg: glide,
        glide_deviation_deg: glide - config.glide_slope_deg,
        heading_rel_deg: att.yaw_deg,
        pitch_deg: att.pitch_deg,
        roll_deg: att.roll_deg,
        reprojection_rms_px: 0.0,
        reprojection_max_px: 0.0,
        sigma_along_m: 0.0,
        sigma_lateral_m: 0.0,
        sigma_height_m: 0.0,
        sigma_glide_path_deg: 0.0,
    }
}

/// The one call for the monitor: guidance from the detected polygon
/// `corners` (pixels, near-left, far-left, far-right, near-right), the camera
/// and the runway. Errors (never panics) on non-finite input, degenerate
/// or mirrored polygons, corners behind the camera, a camera below the
/// runway plane, or a reprojection error above the configured limit.
pub fn estimate_guidance(
    corners: &[[f64; 2]; 4],
    camera: &Camera,
    runway: &Runway,
    config: &GuidanceConfig,
) -> Result<Guidance, GuidanceError> {
    let model = RunwayModel::from_runway(runway)?;
    let est = estimate_pose(corners, camera, &model, config)?;
    Ok(est.guidance(config))
}
