//! The camera pose over the runway plane from ground-point ↔ image-point matches.
//!
//! The runway and the ground around it are (close to) a plane whose metric
//! coordinates are known for every reference keypoint (from the reference's
//! runway corners and the runway's size) and for every keyframe keypoint (from
//! the keyframe's own pose). A frame's matches then are correspondences between
//! ground points and normalised image rays, and the model to fit is the camera
//! pose (6 degrees of freedom, the plane-induced homography `[r1 r2 t]`) rather
//! than a free 8-degree-of-freedom homography. A free homography fitted to
//! matches clustered on one part of the runway (its near end at close range)
//! extrapolates the rest without bound; a rigid camera cannot.
//!
//! Coordinates: ground points `[x, y]` in the runway frame (metres, `z = 0`,
//! `z` up, right-handed), image points normalised (`X/Z, Y/Z`, OpenCV camera
//! axes: `x` right, `y` down, `z` forward).

// `!(x > 0.0)` is used on purpose: it is true for NaN, so NaN is rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glidepath_features::rng::SplitMix64;
use glidepath_guidance::dlt::{hartley_normaliser, homography_dlt, transform};
use glidepath_guidance::rigid::{levenberg_marquardt, plane_pose_from_homography, Mat6, Vec6};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};

/// A point of the runway plane, metres.
pub(crate) type Ground = [f64; 2];

/// Depth (metres) below which a point counts as behind the camera.
const MIN_DEPTH: f64 = 1e-6;

/// The camera pose over the plane: `p_cam = rot · [x, y, 0] + t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlanePose {
    /// Runway frame → camera rotation.
    pub rot: Matrix3<f64>,
    /// The runway frame's origin in camera coordinates, metres.
    pub t: Vector3<f64>,
}

impl PlanePose {
    /// The camera centre in the runway frame (its `z` is the height above the plane).
    pub fn centre(&self) -> Vector3<f64> {
        -(self.rot.transpose() * self.t)
    }

    /// The plane-induced homography ground → normalised image, row-major; its
    /// `w` is the point's depth (positive in front of the camera).
    pub fn homography(&self) -> [[f64; 3]; 3] {
        let (r, t) = (&self.rot, &self.t);
        [
            [r[(0, 0)], r[(0, 1)], t[0]],
            [r[(1, 0)], r[(1, 1)], t[1]],
            [r[(2, 0)], r[(2, 1)], t[2]],
        ]
    }

    /// A ground point in camera coordinates.
    pub fn camera_point(&self, g: Ground) -> Vector3<f64> {
        self.rot * Vector3::new(g[0], g[1], 0.0) + self.t
    }

    /// The normalised image of a ground point, `None` behind the camera.
    pub fn project(&self, g: Ground) -> Option<[f64; 2]> {
        let c = self.camera_point(g);
        (c[2] > MIN_DEPTH).then(|| [c[0] / c[2], c[1] / c[2]])
    }

    /// Where the ray through the normalised image point `n` meets the ground,
    /// and its depth; `None` when it does not meet the ground in front of the
    /// camera (at or above the horizon) or the camera is not above the plane.
    pub fn back_project(&self, n: [f64; 2]) -> Option<(Ground, f64)> {
        let c = self.centre();
        let d = self.rot.transpose() * Vector3::new(n[0], n[1], 1.0);
        if !(c[2] > 0.0 && d[2] < 0.0) {
            return None;
        }
        // d has unit camera z, so the ray parameter is the depth.
        let s = -c[2] / d[2];
        let p = c + d * s;
        (p[0].is_finite() && p[1].is_finite()).then_some(([p[0], p[1]], s))
    }

    /// How much larger (image scale, 1/depth) the ground point seen through the
    /// normalised image point `n` looks after the camera has moved by `moved`
    /// (runway frame, metres) with the same rotation; `None` when the ray misses
    /// the ground or the point ends up behind the camera.
    pub fn scale_change_at(&self, n: [f64; 2], moved: &Vector3<f64>) -> Option<f64> {
        let (g, d0) = self.back_project(n)?;
        let d1 = (self.rot * (Vector3::new(g[0], g[1], 0.0) - (self.centre() + moved)))[2];
        (d1 > MIN_DEPTH && d0 > MIN_DEPTH).then(|| d0 / d1)
    }

    /// The smallest depth of any ground point seen through the normalised
    /// image rectangle `[x0, x1] × [y0, y1]` (the frame). For a plane, 1/depth
    /// is affine in the image coordinates, so its maximum over the rectangle is
    /// at a corner; `None` when no corner sees the ground.
    pub fn min_visible_depth(&self, x0: f64, x1: f64, y0: f64, y1: f64) -> Option<f64> {
        let n = self.rot * Vector3::new(0.0, 0.0, 1.0);
        let d = n.dot(&self.t);
        if d.abs() < 1e-12 {
            return None;
        }
        let mut best: Option<f64> = None;
        for (x, y) in [(x0, y0), (x1, y0), (x0, y1), (x1, y1)] {
            let inv = n.dot(&Vector3::new(x, y, 1.0)) / d;
            if inv > 0.0 {
                let z = 1.0 / inv;
                best = Some(best.map_or(z, |b: f64| b.min(z)));
            }
        }
        best
    }
}

/// Why no pose was fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum PlaneError {
    /// Fewer than 4 correspondences.
    #[error("{0} ground-point matches (need 4)")]
    TooFew(usize),
    /// The two lists differ in length or hold a non-finite value.
    #[error("ground-point matches: {0}")]
    BadInput(String),
    /// All ground points (or all image points) lie on one line.
    #[error("ground-point matches are collinear")]
    Collinear,
    /// No sample gave a camera above the plane with the points in front of it.
    #[error("no camera pose above the runway plane explains the matches")]
    NoPose,
    /// The refined pose puts the camera below the plane.
    #[error("camera pose {0:.1} m below the runway plane")]
    BelowGround(f64),
}

/// RANSAC settings of [`fit_plane_pose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlaneRansac {
    /// Inlier threshold on the reprojection error, normalised image units (pixels / focal length).
    pub threshold: f64,
    /// Iterations at most.
    pub max_iters: usize,
    /// Stop once a sample of inliers only has been drawn with this probability.
    pub confidence: f64,
    /// Seed (results are reproducible).
    pub seed: u64,
}

/// A fitted pose and which correspondences it explains.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PlaneFit {
    /// The refined pose.
    pub pose: PlanePose,
    /// Per correspondence: within the threshold under `pose`.
    pub inliers: Vec<bool>,
    /// Number of inliers.
    pub count: usize,
}

/// Ratio of the smaller to the larger principal spread of a point set (0 when collinear).
fn spread_ratio(p: &[[f64; 2]]) -> f64 {
    let n = p.len() as f64;
    let (mx, my) = (
        p.iter().map(|q| q[0]).sum::<f64>() / n,
        p.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for q in p {
        let (dx, dy) = (q[0] - mx, q[1] - my);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    if !(tr > 0.0) {
        return 0.0;
    }
    let disc = ((tr * tr / 4.0) - det).max(0.0).sqrt();
    let (l1, l2) = (tr / 2.0 + disc, (tr / 2.0 - disc).max(0.0));
    (l2 / l1).sqrt()
}

/// Whether three of the points are (nearly) collinear, relative to their spread.
fn has_collinear_triple(p: &[[f64; 2]; 4]) -> bool {
    let scale = p
        .iter()
        .flat_map(|a| p.iter().map(move |b| (a[0] - b[0]).hypot(a[1] - b[1])))
        .fold(0.0f64, f64::max);
    if !(scale > 0.0) {
        return true;
    }
    for (i, j, k) in [(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)] {
        let (a, b, c) = (p[i], p[j], p[k]);
        let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if cross.abs() < 1e-3 * scale * scale {
            return true;
        }
    }
    false
}

/// Least-squares (DLT, normalised) homography mapping `src[i]` to `dst[i]` for `idx`.
pub(crate) fn dlt(src: &[[f64; 2]], dst: &[[f64; 2]], idx: &[usize]) -> Option<Matrix3<f64>> {
    let s: Vec<[f64; 2]> = idx.iter().map(|&i| src[i]).collect();
    let d: Vec<[f64; 2]> = idx.iter().map(|&i| dst[i]).collect();
    homography_dlt(&s, &d)
}

/// The homography mapping the 4 points `src` exactly to `dst` (normalised
/// coordinates, `h33 = 1`, an 8×8 solve): the minimal solver of the RANSAC.
fn homography4(src: &[[f64; 2]; 4], dst: &[[f64; 2]; 4]) -> Option<Matrix3<f64>> {
    let ts = hartley_normaliser(src);
    let td = hartley_normaliser(dst);
    let mut a = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let [x, y] = transform(&ts, src[i]);
        let [u, v] = transform(&td, dst[i]);
        let r = 2 * i;
        a.row_mut(r)
            .copy_from_slice(&[x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y]);
        a.row_mut(r + 1)
            .copy_from_slice(&[0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y]);
        b[r] = u;
        b[r + 1] = v;
    }
    let h = a.lu().solve(&b)?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
    let hm = td.try_inverse()? * hn * ts;
    let norm = hm.norm();
    (norm > 0.0 && hm.iter().all(|v| v.is_finite())).then(|| hm / norm)
}

/// The pose of a ground → normalised-image homography, with the sign that puts
/// the points `front` in front of the camera; `None` if no sign does.
fn pose_from_homography(h: &Matrix3<f64>, front: &[[f64; 2]]) -> Option<PlanePose> {
    let (rot, t) = plane_pose_from_homography(h, front).ok()?;
    Some(PlanePose { rot, t })
}

/// Squared reprojection error of one correspondence, infinite behind the camera.
fn err2(pose: &PlanePose, g: Ground, n: [f64; 2]) -> f64 {
    match pose.project(g) {
        Some(p) => (p[0] - n[0]).powi(2) + (p[1] - n[1]).powi(2),
        None => f64::INFINITY,
    }
}

/// MSAC cost and inlier count of a pose.
fn score(pose: &PlanePose, ground: &[Ground], norm: &[[f64; 2]], t2: f64) -> (f64, usize) {
    let mut cost = 0.0;
    let mut count = 0;
    for (g, n) in ground.iter().zip(norm) {
        let e = err2(pose, *g, *n);
        if e < t2 {
            cost += e;
            count += 1;
        } else {
            cost += t2;
        }
    }
    (cost, count)
}

fn inliers_of(pose: &PlanePose, ground: &[Ground], norm: &[[f64; 2]], t2: f64) -> Vec<usize> {
    (0..ground.len())
        .filter(|&i| err2(pose, ground[i], norm[i]) < t2)
        .collect()
}

/// Levenberg–Marquardt on the normalised reprojection error of `idx`, over
/// the rotation (a left perturbation) and the translation.
pub(crate) fn refine(
    pose: PlanePose,
    ground: &[Ground],
    norm: &[[f64; 2]],
    idx: &[usize],
    iterations: usize,
) -> PlanePose {
    let cost = |p: &PlanePose| -> Option<f64> {
        Some(idx.iter().map(|&i| err2(p, ground[i], norm[i])).sum())
    };
    let normal = |pose: &PlanePose| -> Option<(Mat6, Vec6)> {
        let mut jtj = Mat6::zeros();
        let mut jtr = Vec6::zeros();
        for &i in idx {
            let g = Vector3::new(ground[i][0], ground[i][1], 0.0);
            let rg = pose.rot * g;
            let c = rg + pose.t;
            let z = c[2];
            if !(z > MIN_DEPTH) {
                continue;
            }
            let (u, v) = (c[0] / z, c[1] / z);
            let res = [u - norm[i][0], v - norm[i][1]];
            // d(u, v)/dc
            let du = Vector3::new(1.0 / z, 0.0, -c[0] / (z * z));
            let dv = Vector3::new(0.0, 1.0 / z, -c[1] / (z * z));
            // dc/dω = -[rg]×, dc/dt = I
            let skew = rg.cross_matrix();
            for (d, r) in [(du, res[0]), (dv, res[1])] {
                let jw = -(skew.transpose() * d);
                let row = Vec6::from_column_slice(&[jw[0], jw[1], jw[2], d[0], d[1], d[2]]);
                jtj += row * row.transpose();
                jtr += row * r;
            }
        }
        Some((jtj, jtr))
    };
    let apply = |pose: &PlanePose, step: &Vec6| {
        let w = Rotation3::from_scaled_axis(Vector3::new(step[0], step[1], step[2]));
        PlanePose {
            rot: w.matrix() * pose.rot,
            t: pose.t + Vector3::new(step[3], step[4], step[5]),
        }
    };
    levenberg_marquardt(pose, iterations, 10, 1e-12, cost, normal, apply)
}

/// Fits the camera pose to ground-point ↔ normalised-image-point matches by
/// RANSAC (4-point homography, decomposed into a rotation and translation and
/// scored by reprojection under that rigid pose, hypotheses with the camera
/// below the plane discarded) and refines it on the inliers.
///
/// Errors (never panics) on fewer than 4 matches, mismatched or non-finite
/// input, collinear points, or no pose above the plane.
pub(crate) fn fit_plane_pose(
    ground: &[Ground],
    norm: &[[f64; 2]],
    params: &PlaneRansac,
) -> Result<PlaneFit, PlaneError> {
    let n = ground.len();
    if n != norm.len() {
        return Err(PlaneError::BadInput(format!(
            "{n} ground points but {} image points",
            norm.len()
        )));
    }
    if n < 4 {
        return Err(PlaneError::TooFew(n));
    }
    if ground
        .iter()
        .chain(norm)
        .any(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(PlaneError::BadInput("a coordinate is not finite".into()));
    }
    if spread_ratio(ground) < 1e-6 || spread_ratio(norm) < 1e-6 {
        return Err(PlaneError::Collinear);
    }
    if !(params.threshold > 0.0) {
        return Err(PlaneError::BadInput(
            "the inlier threshold must be positive".into(),
        ));
    }
    let t2 = params.threshold * params.threshold;
    let mut rng = SplitMix64(params.seed);
    let mut best: Option<(f64, usize, PlanePose)> = None;
    let mut needed = params.max_iters.max(1);
    let mut iter = 0;
    let mut idx = [0usize; 4];
    while iter < needed.min(params.max_iters.max(1)) {
        iter += 1;
        // 4 distinct indices.
        let mut k = 0;
        let mut guard = 0;
        while k < 4 && guard < 100 {
            guard += 1;
            let i = rng.below(n);
            if !idx[..k].contains(&i) {
                idx[k] = i;
                k += 1;
            }
        }
        if k < 4 {
            continue;
        }
        let gs = idx.map(|i| ground[i]);
        let ns = idx.map(|i| norm[i]);
        if has_collinear_triple(&gs) || has_collinear_triple(&ns) {
            continue;
        }
        let Some(h) = homography4(&gs, &ns) else {
            continue;
        };
        let Some(pose) = pose_from_homography(&h, &gs) else {
            continue;
        };
        // The decomposed homography of 4 noisy points is only roughly rigid:
        // make it the rigid pose that best fits the sample.
        let pose = refine(pose, ground, norm, &idx, 4);
        if !(pose.centre()[2] > 0.0) {
            continue;
        }
        let (cost, count) = score(&pose, ground, norm, t2);
        if count >= 4 && best.as_ref().is_none_or(|b| cost < b.0) {
            best = Some((cost, count, pose));
            let w = count as f64 / n as f64;
            let p_good = w.powi(4);
            if p_good >= 1.0 {
                needed = iter;
            } else if p_good > 0.0 {
                let k = (1.0 - params.confidence).ln() / (1.0 - p_good).ln();
                if k.is_finite() && k >= 0.0 {
                    needed = (k.ceil() as usize).max(iter);
                }
            }
        }
    }
    let Some((_, _, pose)) = best else {
        return Err(PlaneError::NoPose);
    };
    polish(pose, ground, norm, params.threshold)
}

/// Refines `pose` on the correspondences within `threshold` (normalised units)
/// of it, re-collects them and refines again (three rounds at most, stopping
/// when the inlier set no longer grows), as [`fit_plane_pose`] ends.
///
/// Errors when the refined camera is below the plane.
pub(crate) fn polish(
    mut pose: PlanePose,
    ground: &[Ground],
    norm: &[[f64; 2]],
    threshold: f64,
) -> Result<PlaneFit, PlaneError> {
    let n = ground.len().min(norm.len());
    let (ground, norm) = (&ground[..n], &norm[..n]);
    let t2 = threshold * threshold;
    // Refine on the inliers, re-collect them, refine again.
    let mut inl = inliers_of(&pose, ground, norm, t2);
    for _ in 0..3 {
        if inl.len() < 4 {
            break;
        }
        let refined = refine(pose, ground, norm, &inl, 30);
        let next = inliers_of(&refined, ground, norm, t2);
        if next.len() < inl.len() {
            break;
        }
        pose = refined;
        let same = next == inl;
        inl = next;
        if same {
            break;
        }
    }
    let h = pose.centre()[2];
    if !(h > 0.0) {
        return Err(PlaneError::BelowGround(-h));
    }
    let mut inliers = vec![false; n];
    for &i in &inl {
        inliers[i] = true;
    }
    Ok(PlaneFit {
        pose,
        count: inl.len(),
        inliers,
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A camera `height` m above the plane at `x = -dist` (runway frame: x
    /// forward along the runway, y left, z up), looking along +x, pitched down
    /// by `pitch_deg`, rolled by `roll_deg`.
    pub(crate) fn camera(
        dist: f64,
        height: f64,
        lateral: f64,
        pitch_deg: f64,
        roll_deg: f64,
    ) -> PlanePose {
        // Camera axes in the runway frame: right = -y, down = -z, forward = +x.
        let base = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        let p = pitch_deg.to_radians();
        // Pitch down about the camera x axis, roll about the camera z axis.
        let pitch = Rotation3::from_axis_angle(&Vector3::x_axis(), p);
        let roll = Rotation3::from_axis_angle(&Vector3::z_axis(), roll_deg.to_radians());
        let rot = roll.matrix() * pitch.matrix() * base;
        let centre = Vector3::new(-dist, lateral, height);
        PlanePose {
            rot,
            t: -(rot * centre),
        }
    }

    /// A deterministic pseudo-random ±1 noise.
    fn noise(i: usize, k: u64) -> f64 {
        let mut r = SplitMix64(i as u64 * 7919 + k);
        (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    const F: f64 = 1200.0;

    fn params() -> PlaneRansac {
        PlaneRansac {
            threshold: 2.0 / F,
            max_iters: 2000,
            confidence: 0.995,
            seed: 1,
        }
    }

    /// Ground points in a patch around `(x0, y0)`, `sx` × `sy` metres.
    fn patch(x0: f64, y0: f64, sx: f64, sy: f64, count: usize) -> Vec<Ground> {
        (0..count)
            .map(|i| [x0 + sx * 0.5 * noise(i, 1), y0 + sy * 0.5 * noise(i, 2)])
            .collect()
    }

    #[test]
    fn the_camera_frame_helper_is_a_camera_above_the_plane() {
        let cam = camera(300.0, 20.0, 5.0, 4.0, 2.0);
        let c = cam.centre();
        assert!((c - Vector3::new(-300.0, 5.0, 20.0)).norm() < 1e-9);
        // Ground 50 m ahead (21.8° down) is below the image centre, 300 m
        // ahead (3.8° down, less than the pitch) just above it.
        let near = cam.project([-250.0, 5.0]).unwrap();
        assert!(
            near[0].abs() < 0.05 && near[1] > 0.2 && near[1] < 0.4,
            "{near:?}"
        );
        let far = cam.project([0.0, 5.0]).unwrap();
        assert!(far[1] < 0.0 && far[1] > -0.01, "{far:?}");
        // Back-projection inverts projection.
        let (g, depth) = cam.back_project(near).unwrap();
        assert!((g[0] + 250.0).abs() < 1e-6 && (g[1] - 5.0).abs() < 1e-6);
        assert!((depth - cam.camera_point([-250.0, 5.0])[2]).abs() < 1e-6);
        // A ray above the horizon misses the ground.
        assert!(cam.back_project([0.0, -0.5]).is_none());
    }

    /// Far-corner errors (pixels) of the pose model and of the free homography
    /// RANSAC fits to the same matches (the features crate at 3 px, as the
    /// monitor's 8-DOF path), over 40 draws of `count` matches in a
    /// `sx` × 30 m patch of the runway's near end at `x0`, seen from `dist` m
    /// before the origin at `height` m, with ±`noise_px` pixel noise. The far
    /// corners are 2.3 km ahead, near the horizon.
    fn far_corner_errors(
        dist: f64,
        height: f64,
        x0: f64,
        sx: f64,
        count: usize,
        noise_px: f64,
    ) -> (Vec<f64>, Vec<f64>) {
        let cam = camera(dist, height, 3.0, 4.0, 1.0);
        let far = [[2300.0, 15.0], [2300.0, -15.0]];
        let truth: Vec<[f64; 2]> = far.iter().map(|g| cam.project(*g).unwrap()).collect();
        let (mut pose_err, mut free_err) = (Vec::new(), Vec::new());
        for trial in 0..40u64 {
            let k = 100 + 7 * trial;
            let ground: Vec<Ground> = (0..count)
                .map(|i| [x0 + sx * 0.5 * noise(i, k), 15.0 * noise(i, k + 1)])
                .collect();
            let norm: Vec<[f64; 2]> = ground
                .iter()
                .enumerate()
                .map(|(i, g)| {
                    let p = cam.project(*g).unwrap();
                    [
                        p[0] + noise_px * noise(i, k + 2) / F,
                        p[1] + noise_px * noise(i, k + 3) / F,
                    ]
                })
                .collect();
            let fit = fit_plane_pose(
                &ground,
                &norm,
                &PlaneRansac {
                    threshold: 3.0 / F,
                    ..params()
                },
            )
            .unwrap();
            let e = far
                .iter()
                .zip(&truth)
                .map(|(g, t)| {
                    let p = fit.pose.project(*g).unwrap();
                    F * (p[0] - t[0]).hypot(p[1] - t[1])
                })
                .fold(0.0, f64::max);
            pose_err.push(e);
            // The free homography in pixels, the ground seen from above with y
            // to the right as in the image (the RANSAC rejects orientation-
            // reversing samples).
            let px: Vec<[f64; 2]> = norm.iter().map(|n| [F * n[0], F * n[1]]).collect();
            let seen: Vec<Ground> = ground.iter().map(|g| [g[0], -g[1]]).collect();
            let hm = glidepath_features::find_homography(
                &seen,
                &px,
                &glidepath_features::RansacParams {
                    threshold: 3.0,
                    max_iters: 2000,
                    confidence: 0.995,
                    seed: 0x6c69_6465,
                    ..Default::default()
                },
            )
            .unwrap();
            let e = far
                .iter()
                .zip(&truth)
                .map(
                    |(g, t)| match glidepath_features::homography::project(&hm.h, [g[0], -g[1]]) {
                        Some(p) => (p[0] - F * t[0]).hypot(p[1] - F * t[1]),
                        None => f64::INFINITY,
                    },
                )
                .fold(0.0, f64::max);
            free_err.push(e);
        }
        pose_err.sort_by(f64::total_cmp);
        free_err.sort_by(f64::total_cmp);
        (pose_err, free_err)
    }

    /// 430 m out, 30 matches clustered on 100 m of the runway's near end, 1 px
    /// noise: the pose model puts the far corners within a pixel (median) and
    /// 2.5 px (worst); the free homography is off by twice that and more.
    #[test]
    fn pose_extrapolates_to_the_far_corners_better_than_a_free_homography() {
        let (pose, free) = far_corner_errors(430.0, 22.0, -240.0, 100.0, 30, 1.0);
        let (pm, pw) = (pose[20], pose[39]);
        let (fm, fw) = (free[20], free[39]);
        assert!(
            pm < 1.0 && pw < 2.5,
            "pose: median {pm:.2} px, worst {pw:.2} px"
        );
        assert!(fm > 1.5 * pm, "free median {fm:.2} px vs pose {pm:.2} px");
        assert!(fw > 2.0 * pw, "free worst {fw:.2} px vs pose {pw:.2} px");
    }

    /// Close range: matches only on a 30 × 20 m patch 40–70 m ahead of the
    /// camera; the runway's far end 2.4 km away comes out within a pixel, and
    /// the camera's height and distance close to the truth.
    #[test]
    fn pose_from_close_matches_projects_the_far_end_within_a_pixel() {
        let cam = camera(80.0, 12.0, 3.0, 6.0, 1.5);
        let ground = patch(-25.0, 0.0, 30.0, 20.0, 25);
        let norm: Vec<[f64; 2]> = ground
            .iter()
            .enumerate()
            .map(|(i, g)| {
                let p = cam.project(*g).unwrap();
                [p[0] + 0.5 * noise(i, 3) / F, p[1] + 0.5 * noise(i, 4) / F]
            })
            .collect();
        let fit = fit_plane_pose(&ground, &norm, &params()).unwrap();
        assert_eq!(fit.count, 25);
        for g in [[2400.0, 15.0], [2400.0, -15.0]] {
            let (p, t) = (fit.pose.project(g).unwrap(), cam.project(g).unwrap());
            let e = F * (p[0] - t[0]).hypot(p[1] - t[1]);
            assert!(e < 1.0, "far corner off by {e:.2} px");
        }
        let c = fit.pose.centre();
        assert!(
            (c[2] - 12.0).abs() < 0.5 && (c[0] + 80.0).abs() < 2.0,
            "{c:?}"
        );
    }

    #[test]
    fn outliers_are_rejected() {
        let cam = camera(600.0, 35.0, -10.0, 4.0, -3.0);
        let mut ground = patch(200.0, 0.0, 600.0, 200.0, 80);
        let mut norm: Vec<[f64; 2]> = ground.iter().map(|g| cam.project(*g).unwrap()).collect();
        // 40 % gross outliers.
        for i in 0..54 {
            ground.push([300.0 * noise(i, 5), 100.0 * noise(i, 6)]);
            norm.push([0.3 * noise(i, 7), 0.1 + 0.1 * noise(i, 8)]);
        }
        let fit = fit_plane_pose(&ground, &norm, &params()).unwrap();
        assert!(fit.count >= 80 && fit.count < 90, "{}", fit.count);
        assert!(fit.inliers[..80].iter().all(|&b| b));
        assert!((fit.pose.centre() - cam.centre()).norm() < 0.5);
    }

    #[test]
    fn a_camera_below_the_plane_is_never_the_answer() {
        // The mirror image of a camera above the plane: the same rays, the
        // camera at -z looking up. Its matches are what a mirrored ground map
        // gives (y negated: a left-handed frame).
        let cam = camera(300.0, 20.0, 0.0, 5.0, 0.0);
        let ground = patch(50.0, 0.0, 200.0, 60.0, 40);
        let norm: Vec<[f64; 2]> = ground.iter().map(|g| cam.project(*g).unwrap()).collect();
        let mirrored: Vec<Ground> = ground.iter().map(|g| [g[0], -g[1]]).collect();
        // The only exact model puts the camera below the plane: rejected.
        let r = fit_plane_pose(&mirrored, &norm, &params());
        assert!(r.is_err(), "{r:?}");
        // The decomposition itself: that pose is below the plane.
        let all: Vec<usize> = (0..mirrored.len()).collect();
        let h = dlt(&mirrored, &norm, &all).unwrap();
        let p = pose_from_homography(&h, &mirrored).unwrap();
        assert!(p.centre()[2] < 0.0, "{:?}", p.centre());
    }

    #[test]
    fn the_minimal_solver_agrees_with_the_least_squares_one() {
        let cam = camera(500.0, 30.0, 0.0, 4.0, 2.0);
        let g = [
            [-300.0, 20.0],
            [100.0, 15.0],
            [400.0, -30.0],
            [-200.0, -25.0],
        ];
        let n = g.map(|p| cam.project(p).unwrap());
        let a = homography4(&g, &n).unwrap();
        let b = dlt(&g, &n, &[0, 1, 2, 3]).unwrap();
        // Equal up to sign (both unit Frobenius norm).
        let d = (a - b).norm().min((a + b).norm());
        assert!(d < 1e-6, "{d}");
        let p = pose_from_homography(&a, &g).unwrap();
        assert!((p.centre() - cam.centre()).norm() < 1e-3);
        // Collinear samples are recognised (and skipped by the RANSAC); the
        // solver itself returns rather than panics on them.
        let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]];
        assert!(has_collinear_triple(&line) && !has_collinear_triple(&g));
        let _ = homography4(&line, &n);
    }

    #[test]
    fn degenerate_input_gives_errors_not_panics() {
        let p = params();
        assert_eq!(fit_plane_pose(&[], &[], &p), Err(PlaneError::TooFew(0)));
        let three = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(
            fit_plane_pose(&three, &three, &p),
            Err(PlaneError::TooFew(3))
        );
        let line: Vec<Ground> = (0..10).map(|i| [i as f64, 2.0 * i as f64]).collect();
        let img: Vec<[f64; 2]> = (0..10).map(|i| [0.01 * i as f64, 0.02]).collect();
        assert_eq!(fit_plane_pose(&line, &img, &p), Err(PlaneError::Collinear));
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(matches!(
            fit_plane_pose(&sq, &sq[..3], &p),
            Err(PlaneError::BadInput(_))
        ));
        let nan = [[f64::NAN, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(matches!(
            fit_plane_pose(&nan, &sq, &p),
            Err(PlaneError::BadInput(_))
        ));
        // All image points identical.
        let same = [[0.1, 0.1]; 6];
        let g6: Vec<Ground> = (0..6).map(|i| [i as f64, (i * i) as f64]).collect();
        assert!(fit_plane_pose(&g6, &same, &p).is_err());
    }

    #[test]
    fn scale_change_of_the_ground_ahead_as_the_camera_moves() {
        let cam = camera(300.0, 15.0, 0.0, 0.0, 0.0);
        // The ray 0.1 below the axis meets the ground 150 m ahead (depth 150).
        let n = [0.0, 0.1];
        assert_eq!(cam.scale_change_at(n, &Vector3::zeros()), Some(1.0));
        let k = cam
            .scale_change_at(n, &Vector3::new(50.0, 0.0, 0.0))
            .unwrap();
        assert!((k - 1.5).abs() < 1e-9, "{k}");
        // Moving away shrinks it; overflying it puts it behind the camera.
        assert!(
            cam.scale_change_at(n, &Vector3::new(-150.0, 0.0, 0.0))
                .unwrap()
                < 1.0
        );
        assert_eq!(cam.scale_change_at(n, &Vector3::new(200.0, 0.0, 0.0)), None);
        // A ray above the horizon sees no ground.
        assert_eq!(cam.scale_change_at([0.0, -0.1], &Vector3::zeros()), None);
    }

    #[test]
    fn min_visible_depth_is_at_the_bottom_of_the_frame() {
        let cam = camera(100.0, 10.0, 0.0, 10.0, 0.0);
        let (x0, x1, y0, y1) = (-0.5, 0.5, -0.3, 0.3);
        let d = cam.min_visible_depth(x0, x1, y0, y1).unwrap();
        // The ground seen at the bottom corners.
        let (_, db) = cam.back_project([x1, y1]).unwrap();
        assert!((d - db).abs() < 1e-6, "{d} vs {db}");
        // Every visible ground point is at least that deep.
        for (x, y) in [(0.0, 0.3), (0.4, 0.1), (-0.2, 0.05)] {
            let (_, dz) = cam.back_project([x, y]).unwrap();
            assert!(dz >= d - 1e-9);
        }
    }
}
