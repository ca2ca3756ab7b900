//! Planar PnP: the camera pose from the 4 runway corners.

use crate::dlt::homography_dlt;
use crate::lens::Lens;
use crate::rigid::{
    levenberg_marquardt, nearest_rotation, plane_pose_from_homography, HomographyPoseError, Mat6,
    Vec6,
};
use crate::{guidance_from_pose, CameraPose, Guidance, GuidanceConfig, GuidanceError, RunwayModel};
use glidepath_io::Camera;
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

type Jac = SMatrix<f64, 8, 6>;
type Res = SVector<f64, 8>;

/// A fitted camera pose with its quality.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// The pose.
    pub pose: CameraPose,
    /// RMS reprojection error over the 8 corner coordinates' 4 points, pixels
    /// (`sqrt(Σ|e_i|² / 4)`).
    pub rms_px: f64,
    /// Largest corner reprojection error, pixels.
    pub max_px: f64,
    /// Covariance of `[ω (rad, rotation perturbation), centre (m)]` for the
    /// configured pixel noise.
    pub covariance: [[f64; 6]; 6],
}

impl PoseEstimate {
    /// The guidance quantities of this pose, with propagated standard deviations.
    pub fn guidance(&self, config: &GuidanceConfig) -> Guidance {
        let mut g = guidance_from_pose(&self.pose, config);
        let cv = &self.covariance;
        g.reprojection_rms_px = self.rms_px;
        g.reprojection_max_px = self.max_px;
        g.sigma_along_m = cv[3][3].max(0.0).sqrt();
        g.sigma_lateral_m = cv[4][4].max(0.0).sqrt();
        g.sigma_height_m = cv[5][5].max(0.0).sqrt();
        let c = self.pose.centre;
        let r2 = c[0] * c[0] + c[2] * c[2];
        if r2 > 0.0 {
            // glide = atan2(z, -x): d/dx = z/r², d/dz = -x/r²
            let (jx, jz) = (c[2] / r2, -c[0] / r2);
            let var = jx * jx * cv[3][3] + 2.0 * jx * jz * cv[3][5] + jz * jz * cv[5][5];
            g.sigma_glide_path_deg = var.max(0.0).sqrt().to_degrees();
        }
        g
    }
}

/// Project world points through `pose` and `lens`; an error names the first point behind the camera.
pub fn project_points(
    pose: &CameraPose,
    lens: &Lens,
    points: &[Vector3<f64>],
) -> Result<Vec<[f64; 2]>, GuidanceError> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let c = pose.to_camera(p);
            if !(c[2] > 1e-9) {
                return Err(GuidanceError::BehindCamera { index: i });
            }
            Ok(lens.normalised_to_pixel(c[0] / c[2], c[1] / c[2]))
        })
        .collect()
}

/// The runway corners (near-left, far-left, far-right, near-right) seen by
/// `camera` at `pose`, pixels (with distortion); an error if one is behind the camera.
pub fn project_runway(
    pose: &CameraPose,
    camera: &Camera,
    model: &RunwayModel,
) -> Result<[[f64; 2]; 4], GuidanceError> {
    let lens = Lens::new(camera)?;
    let p = project_points(pose, &lens, &model.corners_3d())?;
    Ok([p[0], p[1], p[2], p[3]])
}

fn cross2(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Checks in pixel space: finite, large enough, convex, in the expected order.
fn check_polygon(c: &[[f64; 2]; 4], min_area: f64) -> Result<(), GuidanceError> {
    for (i, p) in c.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(GuidanceError::NotFinite {
                what: format!("corner {i}"),
            });
        }
    }
    // shoelace, image coordinates (y down): the order near-left, far-left,
    // far-right, near-right seen from above the runway gives a positive sum
    let mut s = 0.0;
    for i in 0..4 {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        s += a[0] * b[1] - b[0] * a[1];
    }
    let area = s / 2.0;
    if area.abs() < min_area.max(1e-9) {
        return Err(GuidanceError::Degenerate(format!(
            "polygon area {:.2} px² below {min_area} px²",
            area.abs()
        )));
    }
    if area < 0.0 {
        return Err(GuidanceError::Degenerate(
            "corners are mirrored (expected near-left, far-left, far-right, near-right)".into(),
        ));
    }
    for i in 0..4 {
        let t = cross2(c[(i + 3) % 4], c[i], c[(i + 1) % 4]) / 2.0;
        if t <= 1e-3 * area {
            return Err(GuidanceError::Degenerate(format!(
                "corner {i} is collinear with its neighbours or the polygon is not convex"
            )));
        }
    }
    Ok(())
}

/// DLT homography mapping plane points `src` to `dst` (both 2-D).
fn homography(src: &[[f64; 2]; 4], dst: &[[f64; 2]; 4]) -> Result<Matrix3<f64>, GuidanceError> {
    homography_dlt(src, dst)
        .ok_or_else(|| GuidanceError::Degenerate("no homography through the 4 corners".into()))
}

/// Initial pose from the homography of plane points to normalised image points.
fn pose_from_homography(
    h: &Matrix3<f64>,
    plane: &[[f64; 2]; 4],
) -> Result<CameraPose, GuidanceError> {
    let (r, t) = plane_pose_from_homography(h, plane).map_err(|e| match e {
        HomographyPoseError::Straddles => GuidanceError::Degenerate(
            "the corners cannot all lie in front of the camera (polygon crosses the horizon)"
                .into(),
        ),
        HomographyPoseError::Degenerate => {
            GuidanceError::Degenerate("degenerate homography".into())
        }
    })?;
    let centre = -(r.transpose() * t);
    Ok(CameraPose { rot_wc: r, centre })
}

fn residuals(
    pose: &CameraPose,
    lens: &Lens,
    pts: &[Vector3<f64>; 4],
    obs: &[[f64; 2]; 4],
) -> Option<Res> {
    let mut r = Res::zeros();
    for i in 0..4 {
        let c = pose.to_camera(&pts[i]);
        if !(c[2] > 1e-9) {
            return None;
        }
        let p = lens.normalised_to_pixel(c[0] / c[2], c[1] / c[2]);
        r[2 * i] = p[0] - obs[i][0];
        r[2 * i + 1] = p[1] - obs[i][1];
    }
    if r.iter().all(|v| v.is_finite()) {
        Some(r)
    } else {
        None
    }
}

fn perturb(pose: &CameraPose, d: &Vec6) -> CameraPose {
    let w = Rotation3::from_scaled_axis(Vector3::new(d[0], d[1], d[2]));
    CameraPose {
        rot_wc: w.matrix() * pose.rot_wc,
        centre: pose.centre + Vector3::new(d[3], d[4], d[5]),
    }
}

fn jacobian(
    pose: &CameraPose,
    lens: &Lens,
    pts: &[Vector3<f64>; 4],
    obs: &[[f64; 2]; 4],
) -> Option<Jac> {
    let mut j = Jac::zeros();
    let scale = pose.centre.norm().max(1.0);
    for k in 0..6 {
        let h = if k < 3 { 1e-7 } else { 1e-7 * scale };
        let mut d = Vec6::zeros();
        d[k] = h;
        let rp = residuals(&perturb(pose, &d), lens, pts, obs)?;
        d[k] = -h;
        let rm = residuals(&perturb(pose, &d), lens, pts, obs)?;
        j.set_column(k, &((rp - rm) / (2.0 * h)));
    }
    Some(j)
}

/// The other planar-PnP start: the plane normal (in camera coordinates)
/// mirrored about the line of sight to the runway's centroid, which stays put.
fn mirrored_tilt(pose: &CameraPose, pts: &[Vector3<f64>; 4]) -> Option<CameraPose> {
    let m_w = (pts[0] + pts[1] + pts[2] + pts[3]) / 4.0;
    let m_c = pose.to_camera(&m_w);
    let v = m_c.try_normalize(1e-12)?;
    let n = pose.rot_wc * Vector3::new(0.0, 0.0, 1.0);
    let n2 = v * (2.0 * n.dot(&v)) - n;
    let q = Rotation3::rotation_between(&n, &n2)?;
    let rot_wc = q.matrix() * pose.rot_wc;
    let centre = m_w - rot_wc.transpose() * m_c;
    Some(CameraPose { rot_wc, centre })
}

/// The camera centre minimising the algebraic error for a fixed rotation
/// (`m_i × (R X_i + t) = 0`, linear in `t`).
fn centre_for_rotation(
    rot_wc: &Matrix3<f64>,
    pts: &[Vector3<f64>; 4],
    norm: &[[f64; 2]; 4],
) -> Option<Vector3<f64>> {
    let mut a = Matrix3::zeros();
    let mut b = Vector3::zeros();
    for i in 0..4 {
        let m = Vector3::new(norm[i][0], norm[i][1], 1.0);
        let mx = m.cross_matrix();
        a += mx.transpose() * mx;
        b += mx.transpose() * (-(mx * (rot_wc * pts[i])));
    }
    let t = a.try_inverse()? * b;
    Some(-(rot_wc.transpose() * t))
}

/// A start that uses the strongest cue at long range: the apparent widths of
/// the near and far edges give their ranges, hence the runway axis in camera
/// coordinates.
fn edge_width_start(norm: &[[f64; 2]; 4], model: &RunwayModel) -> Option<CameraPose> {
    let ray = |p: [f64; 2]| Vector3::new(p[0], p[1], 1.0);
    let mid = |a: [f64; 2], b: [f64; 2]| [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let w = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let (wn, wf) = (w(norm[0], norm[3]), w(norm[1], norm[2]));
    if !(wn > 0.0 && wf > 0.0) {
        return None;
    }
    let rn = ray(mid(norm[0], norm[3]));
    let rf = ray(mid(norm[1], norm[2]));
    // range along the optical axis (depth) of each edge's midpoint
    let pn = rn * (model.width_m / wn);
    let pf = rf * (model.width_m / wf);
    let axis = (pf - pn).try_normalize(1e-12)?;
    let left_raw = ray(norm[0]) - ray(norm[3]);
    let left = (left_raw - axis * left_raw.dot(&axis)).try_normalize(1e-12)?;
    let up = axis.cross(&left);
    // columns: world x, y, z axes in camera coordinates => rot_cw^T
    let rot_wc = Matrix3::from_columns(&[axis, left, up]);
    let rot_wc = nearest_rotation(&rot_wc)?;
    let mut pts = [Vector3::zeros(); 4];
    for (p, c) in pts.iter_mut().zip(model.corners.iter()) {
        *p = Vector3::new(c[0], c[1], 0.0);
    }
    let centre = centre_for_rotation(&rot_wc, &pts, norm)?;
    Some(CameraPose { rot_wc, centre })
}

/// Levenberg–Marquardt on the pixel reprojection error.
fn refine(
    pose: CameraPose,
    lens: &Lens,
    pts: &[Vector3<f64>; 4],
    obs: &[[f64; 2]; 4],
) -> Result<CameraPose, GuidanceError> {
    if residuals(&pose, lens, pts, obs).is_none() {
        return Err(GuidanceError::Degenerate(
            "initial pose puts a corner behind the camera".into(),
        ));
    }
    let cost = |p: &CameraPose| residuals(p, lens, pts, obs).map(|r| r.norm_squared());
    let normal = |p: &CameraPose| -> Option<(Mat6, Vec6)> {
        let r = residuals(p, lens, pts, obs)?;
        let j = jacobian(p, lens, pts, obs)?;
        Some((j.transpose() * j, j.transpose() * r))
    };
    Ok(levenberg_marquardt(
        pose, 100, 12, 1e-14, cost, normal, perturb,
    ))
}

/// The camera pose that best explains the 4 corner pixels (near-left,
/// far-left, far-right, near-right) of the runway `model`.
pub fn estimate_pose(
    corners: &[[f64; 2]; 4],
    camera: &Camera,
    model: &RunwayModel,
    config: &GuidanceConfig,
) -> Result<PoseEstimate, GuidanceError> {
    let lens = Lens::new(camera)?;
    check_polygon(corners, config.min_area_px)?;
    let mut norm = [[0.0; 2]; 4];
    for i in 0..4 {
        let (x, y) = lens.pixel_to_normalised(corners[i][0], corners[i][1])?;
        norm[i] = [x, y];
    }
    let h = homography(&model.corners, &norm)?;
    // the homography start fails when noise puts a near corner behind the
    // camera; the edge-width start may still succeed
    let init = pose_from_homography(&h, &model.corners);
    let pts = model.corners_3d();
    // planar PnP has two local minima (the plane's tilt mirrored about the
    // line of sight); refine from both and keep the better fit
    let mut best: Option<(f64, CameraPose)> = None;
    let starts = [
        init.as_ref().ok().copied(),
        init.as_ref().ok().and_then(|p| mirrored_tilt(p, &pts)),
        edge_width_start(&norm, model),
    ];
    for start in starts.into_iter().flatten() {
        let Ok(p) = refine(start, &lens, &pts, corners) else {
            continue;
        };
        if !(p.centre[2] > 0.0) {
            continue;
        }
        if let Some(r) = residuals(&p, &lens, &pts, corners) {
            let c = r.norm_squared();
            if best.as_ref().is_none_or(|b| c < b.0) {
                best = Some((c, p));
            }
        }
    }
    let pose = match (best, init) {
        (Some((_, p)), _) => p,
        (None, Err(e)) => return Err(e),
        (None, Ok(p)) => refine(p, &lens, &pts, corners)?,
    };
    if !(pose.centre[2] > 0.0) {
        return Err(GuidanceError::Degenerate(format!(
            "camera would be {:.1} m below the runway plane",
            -pose.centre[2]
        )));
    }
    let r = residuals(&pose, &lens, &pts, corners).ok_or(GuidanceError::Degenerate(
        "fitted pose puts a corner behind the camera".into(),
    ))?;
    let mut max = 0.0f64;
    let mut sum = 0.0;
    for i in 0..4 {
        let e = r[2 * i].hypot(r[2 * i + 1]);
        max = max.max(e);
        sum += e * e;
    }
    let rms = (sum / 4.0).sqrt();
    if !(rms <= config.max_reprojection_px) {
        return Err(GuidanceError::PoorFit {
            rms_px: rms,
            limit_px: config.max_reprojection_px,
        });
    }
    let j = jacobian(&pose, &lens, &pts, corners).ok_or(GuidanceError::Degenerate(
        "pose at the edge of validity".into(),
    ))?;
    let jtj: Mat6 = j.transpose() * j;
    let inv = jtj
        .try_inverse()
        .filter(|m| m.iter().all(|v| v.is_finite()))
        .ok_or_else(|| GuidanceError::Degenerate("pose not determined by the corners".into()))?;
    let s2 = config.pixel_sigma_px * config.pixel_sigma_px;
    let mut covariance = [[0.0; 6]; 6];
    for (a, row) in covariance.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            *v = inv[(a, b)] * s2;
        }
    }
    Ok(PoseEstimate {
        pose,
        rms_px: rms,
        max_px: max,
        covariance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polygon_checks() {
        let ok = [
            [100.0, 400.0],
            [180.0, 300.0],
            [220.0, 300.0],
            [300.0, 400.0],
        ];
        assert!(check_polygon(&ok, 20.0).is_ok());
        let mirrored = [ok[3], ok[2], ok[1], ok[0]];
        assert!(check_polygon(&mirrored, 20.0).is_err());
        let collinear = [
            [100.0, 400.0],
            [200.0, 300.0],
            [300.0, 200.0],
            [300.0, 400.0],
        ];
        assert!(check_polygon(&collinear, 20.0).is_err());
        let tiny = [
            [100.0, 101.0],
            [100.0, 100.0],
            [101.0, 100.0],
            [101.0, 101.0],
        ];
        assert!(check_polygon(&tiny, 20.0).is_err());
    }

    #[test]
    fn homography_maps_points() {
        let src = [[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]];
        let h0 = Matrix3::new(1.2, 0.1, 3.0, -0.2, 0.9, 1.0, 0.001, 0.002, 1.0);
        let dst = src.map(|p| crate::dlt::transform(&h0, p));
        let h = homography(&src, &dst).unwrap();
        for i in 0..4 {
            let q = crate::dlt::transform(&h, src[i]);
            assert!((q[0] - dst[i][0]).abs() < 1e-9 && (q[1] - dst[i][1]).abs() < 1e-9);
        }
    }
}
