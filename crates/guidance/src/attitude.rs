//! Aircraft attitude, the camera mount, and the runway predicted from telemetry.

use crate::{project_points, project_runway, CameraPose, GuidanceError, Lens, RunwayModel};
use glidepath_geo::RunwayFrame;
use glidepath_io::{Camera, Runway, TelemetryRow};
use nalgebra::{Matrix3, Vector3};

/// Aircraft attitude relative to the runway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// Roll, degrees, right wing down positive.
    pub roll_deg: f64,
    /// Pitch, degrees, nose up positive.
    pub pitch_deg: f64,
    /// Yaw relative to the runway's landing direction, degrees, clockwise (right) positive.
    pub yaw_deg: f64,
}

/// Runway-aligned forward/right/down to runway frame (forward/left/up).
fn flip() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0)
}

/// Body (forward, right, down) to runway frame rotation, Z-Y-X Euler angles.
pub fn body_to_runway(att: &Attitude) -> Matrix3<f64> {
    let (sf, cf) = att.roll_deg.to_radians().sin_cos();
    let (st, ct) = att.pitch_deg.to_radians().sin_cos();
    let (sp, cp) = att.yaw_deg.to_radians().sin_cos();
    let rz = Matrix3::new(cp, -sp, 0.0, sp, cp, 0.0, 0.0, 0.0, 1.0);
    let ry = Matrix3::new(ct, 0.0, st, 0.0, 1.0, 0.0, -st, 0.0, ct);
    let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, cf, -sf, 0.0, sf, cf);
    flip() * rz * ry * rx
}

/// The attitude of a body-to-runway rotation (inverse of [`body_to_runway`]).
pub fn euler_of_body_to_runway(m: &Matrix3<f64>) -> Attitude {
    let frd = flip() * m;
    Attitude {
        roll_deg: frd[(2, 1)].atan2(frd[(2, 2)]).to_degrees(),
        pitch_deg: (-frd[(2, 0)]).clamp(-1.0, 1.0).asin().to_degrees(),
        yaw_deg: frd[(1, 0)].atan2(frd[(0, 0)]).to_degrees(),
    }
}

/// Camera (right, down, forward) to body (forward, right, down) rotation for
/// a camera looking along the nose, pitched down by `mount_pitch_deg`.
pub fn camera_to_body(mount_pitch_deg: f64) -> Matrix3<f64> {
    let (s, c) = mount_pitch_deg.to_radians().sin_cos();
    // columns: camera x = body right; camera y = (-s, 0, c); camera z = (c, 0, s)
    Matrix3::new(0.0, -s, c, 1.0, 0.0, 0.0, 0.0, c, s)
}

fn wrap180(a: f64) -> f64 {
    let w = (a + 180.0).rem_euclid(360.0) - 180.0;
    if w == -180.0 {
        180.0
    } else {
        w
    }
}

/// The aircraft's position and attitude, as the autopilot reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AircraftState {
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
    /// Roll, degrees, right wing down positive.
    pub roll_deg: f64,
    /// Pitch, degrees, nose up positive.
    pub pitch_deg: f64,
    /// True heading, degrees clockwise from north.
    pub heading_deg: f64,
}

impl From<&TelemetryRow> for AircraftState {
    fn from(t: &TelemetryRow) -> Self {
        AircraftState {
            lat_deg: t.lat_deg,
            lon_deg: t.lon_deg,
            alt_m: t.alt_m,
            roll_deg: t.roll_deg,
            pitch_deg: t.pitch_deg,
            heading_deg: t.heading_deg,
        }
    }
}

/// The camera pose implied by a telemetry row (see [`aircraft_camera_pose`]).
pub fn telemetry_pose(
    tel: &TelemetryRow,
    runway: &Runway,
    mount_pitch_deg: f64,
) -> Result<CameraPose, GuidanceError> {
    aircraft_camera_pose(&AircraftState::from(tel), runway, mount_pitch_deg).map_err(|e| match e {
        GuidanceError::NotFinite { what } => GuidanceError::NotFinite {
            what: format!("frame {}: {what}", tel.frame),
        },
        other => other,
    })
}

/// The camera pose implied by the aircraft's state.
///
/// Assumptions: the camera sits at the telemetry position (no lever arm),
/// is fixed to the airframe looking along the nose and pitched down by
/// `mount_pitch_deg`; roll and pitch are taken relative to the runway's
/// local vertical (the difference from the aircraft's own vertical is below
/// 0.02° within 2 km); heading is true and the runway heading is the
/// landing direction.
pub fn aircraft_camera_pose(
    tel: &AircraftState,
    runway: &Runway,
    mount_pitch_deg: f64,
) -> Result<CameraPose, GuidanceError> {
    let vals = [
        tel.lat_deg,
        tel.lon_deg,
        tel.alt_m,
        tel.roll_deg,
        tel.pitch_deg,
        tel.heading_deg,
        mount_pitch_deg,
    ];
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(GuidanceError::NotFinite {
            what: "aircraft position, attitude or mount pitch".into(),
        });
    }
    let lp = runway.landing_point;
    if ![lp.lat, lp.lon, lp.alt_m, runway.heading_deg]
        .iter()
        .all(|v| v.is_finite())
    {
        return Err(GuidanceError::NotFinite {
            what: "runway landing point or heading".into(),
        });
    }
    let frame = RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, runway.heading_deg);
    let pos = frame.to_runway(tel.lat_deg, tel.lon_deg, tel.alt_m);
    let att = Attitude {
        roll_deg: tel.roll_deg,
        pitch_deg: tel.pitch_deg,
        yaw_deg: wrap180(tel.heading_deg - runway.heading_deg),
    };
    let rot_cw = body_to_runway(&att) * camera_to_body(mount_pitch_deg);
    Ok(CameraPose::from_camera_to_world(
        rot_cw,
        Vector3::new(pos[0], pos[1], pos[2]),
    ))
}

/// Where each runway corner (near-left, far-left, far-right, near-right)
/// should appear given the aircraft's state (see [`aircraft_camera_pose`] for
/// the assumptions); `None` for a corner behind the camera. Pixels may lie
/// outside the image.
pub fn predict_corners(
    state: &AircraftState,
    runway: &Runway,
    camera: &Camera,
    mount_pitch_deg: f64,
) -> Result<[Option<[f64; 2]>; 4], GuidanceError> {
    let pose = aircraft_camera_pose(state, runway, mount_pitch_deg)?;
    let model = RunwayModel::from_runway(runway)?;
    let lens = Lens::new(camera)?;
    let mut out = [None; 4];
    for (o, p) in out.iter_mut().zip(model.corners_3d().iter()) {
        *o = project_points(&pose, &lens, std::slice::from_ref(p))
            .ok()
            .and_then(|v| v.first().copied());
    }
    Ok(out)
}

/// Where the runway corners (near-left, far-left, far-right, near-right)
/// should appear in the image given the telemetry (see [`aircraft_camera_pose`]
/// for the assumptions); an error if a corner is behind the camera.
pub fn predict_corners_from_telemetry(
    tel: &TelemetryRow,
    runway: &Runway,
    camera: &Camera,
    mount_pitch_deg: f64,
) -> Result<[[f64; 2]; 4], GuidanceError> {
    let pose = telemetry_pose(tel, runway, mount_pitch_deg)?;
    let model = RunwayModel::from_runway(runway)?;
    project_runway(&pose, camera, &model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_round_trip() {
        for &(r, p, y) in &[(0.0, 0.0, 0.0), (10.0, -5.0, 15.0), (-8.0, 3.0, -170.0)] {
            let a = Attitude {
                roll_deg: r,
                pitch_deg: p,
                yaw_deg: y,
            };
            let b = euler_of_body_to_runway(&body_to_runway(&a));
            assert!((a.roll_deg - b.roll_deg).abs() < 1e-9);
            assert!((a.pitch_deg - b.pitch_deg).abs() < 1e-9);
            assert!((a.yaw_deg - b.yaw_deg).abs() < 1e-9);
        }
    }

    #[test]
    fn level_camera_looks_forward_and_yaw_right_is_clockwise() {
        let m = body_to_runway(&Attitude {
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 10.0,
        }) * camera_to_body(0.0);
        let fwd = m.column(2);
        // yawing right turns the nose towards -y (right of the runway axis)
        assert!(fwd[0] > 0.9 && fwd[1] < 0.0 && fwd[2].abs() < 1e-12);
        // camera y (down) points to -z
        assert!((m.column(1)[2] + 1.0).abs() < 1e-12);
        // mount pitched down: forward axis dips
        let md = camera_to_body(5.0);
        let f = md.column(2);
        assert!(f[2] > 0.0); // body z is down
        assert!((m.determinant() - 1.0).abs() < 1e-12 && (md.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn wrap() {
        assert_eq!(wrap180(190.0), -170.0);
        assert_eq!(wrap180(-190.0), 170.0);
        assert_eq!(wrap180(180.0), 180.0);
    }
}
