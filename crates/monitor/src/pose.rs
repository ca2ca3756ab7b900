//! The vision-only pose: where the aircraft is relative to the runway, from the
//! detected polygon, `camera.json` and `runway.json` alone (no GNSS).

use glidepath_guidance::{
    estimate_pose, guidance_from_pose, CameraPose, GuidanceConfig, RunwayModel,
};
use glidepath_io::{Camera, PoseEstimate, Runway};

use crate::config::PoseConfig;
use crate::geometry::Quad;

/// The runway model and settings, built once per flight.
#[derive(Debug, Clone)]
pub(crate) struct PoseEstimator {
    model: RunwayModel,
    config: GuidanceConfig,
}

impl PoseEstimator {
    /// `None` when the pose is disabled or `runway.json` gives no usable model.
    pub(crate) fn new(runway: &Runway, cfg: &PoseConfig) -> Option<PoseEstimator> {
        if !cfg.enabled {
            return None;
        }
        Some(PoseEstimator {
            model: RunwayModel::from_runway(runway).ok()?,
            config: GuidanceConfig {
                glide_slope_deg: cfg.glide_slope_deg,
                max_reprojection_px: cfg.max_reprojection_px,
                ..GuidanceConfig::default()
            },
        })
    }

    /// The pose from a detected polygon, or `None` when the polygon cannot be
    /// explained by a rigid runway of the size in `runway.json` (the guidance
    /// crate's checks: convexity, winding, reprojection error, camera above the
    /// runway plane) or any value is non-finite.
    pub(crate) fn estimate(&self, corners: &Quad, camera: &Camera) -> Option<PoseEstimate> {
        let g = estimate_pose(corners, camera, &self.model, &self.config)
            .ok()?
            .guidance(&self.config);
        Self::to_estimate(&g)
    }

    /// The guidance of a camera pose already fitted (the detection's plane
    /// model), `None` when a value is non-finite or the camera is not above the runway.
    pub(crate) fn estimate_from_pose(&self, pose: &CameraPose) -> Option<PoseEstimate> {
        if pose.centre[2].is_nan() || pose.centre[2] <= 0.0 {
            return None;
        }
        Self::to_estimate(&guidance_from_pose(pose, &self.config))
    }

    fn to_estimate(g: &glidepath_guidance::Guidance) -> Option<PoseEstimate> {
        let p = PoseEstimate {
            along_m: g.along_track_m,
            lateral_m: g.lateral_m,
            height_m: g.height_m,
            glide_deviation_deg: g.glide_deviation_deg,
        };
        [p.along_m, p.lateral_m, p.height_m, p.glide_deviation_deg]
            .iter()
            .all(|v| v.is_finite())
            .then_some(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidepath_guidance::{project_runway, CameraPose, RunwayModel};
    use glidepath_io::GeoPoint;
    use nalgebra::{Matrix3, Vector3};

    fn runway() -> Runway {
        // 1800 m due north from (47, 8), aim point 300 m past the threshold.
        let m_per_deg = 111_200.0;
        let p = |north_m: f64| GeoPoint {
            lat: 47.0 + north_m / m_per_deg,
            lon: 8.0,
            alt_m: 400.0,
        };
        Runway {
            name: "test".into(),
            threshold: p(0.0),
            end: p(1800.0),
            landing_point: p(300.0),
            width_m: 30.0,
            length_m: 1800.0,
            heading_deg: 0.0,
        }
    }

    fn camera() -> Camera {
        Camera {
            width: 1280,
            height: 720,
            fx: 1000.0,
            fy: 1000.0,
            cx: 640.0,
            cy: 360.0,
            static_point: [640.0, 360.0],
            distortion: None,
        }
    }

    /// A camera on the 3.5° path, 1000 m before the aim point, 20 m left of the
    /// centre line, looking along the runway and 3° down.
    fn corners(model: &RunwayModel) -> Quad {
        let along = 1000.0;
        let centre = Vector3::new(-along, 20.0, along * 3.5f64.to_radians().tan());
        // Camera axes in the runway frame (x forward along the runway, y left, z up):
        // camera x = right = -y, camera y = down = -z, camera z = forward = x, then pitched down.
        let base = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        let p = 3.0f64.to_radians();
        let pitch = Matrix3::new(1.0, 0.0, 0.0, 0.0, p.cos(), p.sin(), 0.0, -p.sin(), p.cos());
        let pose = CameraPose::from_camera_to_world(base * pitch, centre);
        project_runway(&pose, &camera(), model).unwrap()
    }

    #[test]
    fn recovers_position_from_an_exact_polygon() {
        let rw = runway();
        let model = RunwayModel::from_runway(&rw).unwrap();
        let c = corners(&model);
        let est = PoseEstimator::new(&rw, &PoseConfig::default()).unwrap();
        let p = est.estimate(&c, &camera()).unwrap();
        assert!((p.along_m - 1000.0).abs() < 2.0, "{p:?}");
        assert!((p.lateral_m - 20.0).abs() < 0.5, "{p:?}");
        let h = 1000.0 * 3.5f64.to_radians().tan();
        assert!((p.height_m - h).abs() < 0.5, "{p:?}");
        assert!((p.glide_deviation_deg - 0.5).abs() < 0.05, "{p:?}");
    }

    #[test]
    fn position_from_a_fitted_camera_pose_and_none_below_the_runway() {
        let est = PoseEstimator::new(&runway(), &PoseConfig::default()).unwrap();
        let base = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        let h = 1000.0 * 3.5f64.to_radians().tan();
        let pose = CameraPose::from_camera_to_world(base, Vector3::new(-1000.0, 20.0, h));
        let p = est.estimate_from_pose(&pose).unwrap();
        assert!((p.along_m - 1000.0).abs() < 1e-9 && (p.lateral_m - 20.0).abs() < 1e-9);
        assert!((p.height_m - h).abs() < 1e-9);
        assert!((p.glide_deviation_deg - 0.5).abs() < 1e-6, "{p:?}");
        let below = CameraPose::from_camera_to_world(base, Vector3::new(-1000.0, 0.0, -5.0));
        assert_eq!(est.estimate_from_pose(&below), None);
    }

    #[test]
    fn mirrored_polygon_or_disabled_gives_none() {
        let rw = runway();
        let model = RunwayModel::from_runway(&rw).unwrap();
        let c = corners(&model);
        let mirrored = [c[3], c[2], c[1], c[0]];
        let est = PoseEstimator::new(&rw, &PoseConfig::default()).unwrap();
        assert_eq!(est.estimate(&mirrored, &camera()), None);
        let off = PoseConfig {
            enabled: false,
            ..Default::default()
        };
        assert!(PoseEstimator::new(&rw, &off).is_none());
        let nan = [[f64::NAN, 0.0], c[1], c[2], c[3]];
        assert_eq!(est.estimate(&nan, &camera()), None);
    }
}
