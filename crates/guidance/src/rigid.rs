//! Rigid camera poses over a plane: the nearest rotation, the pose of a
//! plane-induced homography, and the damped Gauss–Newton (Levenberg–Marquardt)
//! loop that refines a 6-degree-of-freedom pose. Shared by the pose from a
//! detected polygon and the monitor's plane model.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// A 6×6 matrix (the normal equations of a pose).
pub type Mat6 = SMatrix<f64, 6, 6>;
/// A 6-vector (a pose step: rotation vector, then translation).
pub type Vec6 = SVector<f64, 6>;

/// The rotation nearest to `m` (by SVD), with determinant +1; `None` when the
/// SVD fails or the result is not finite.
///
/// ```
/// use glidepath_guidance::rigid::nearest_rotation;
/// use nalgebra::Matrix3;
/// let r = nearest_rotation(&(Matrix3::identity() * 2.0)).unwrap();
/// assert!((r - Matrix3::identity()).norm() < 1e-12);
/// ```
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = m.svd(true, true);
    let (mut u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        u.column_mut(2).neg_mut();
        r = u * vt;
    }
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// Why a homography has no camera pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HomographyPoseError {
    /// No sign of the homography puts every given plane point in front of the
    /// camera (they straddle its horizon).
    Straddles,
    /// The homography's first two columns vanish, or the rotation fails.
    Degenerate,
}

/// The camera pose `(rot, t)` of a plane → normalised-image homography `h`
/// (`p_cam = rot · [x, y, 0] + t`, up to the homography's scale), with the sign
/// that puts the plane points `front` in front of the camera.
///
/// ```
/// use glidepath_guidance::rigid::plane_pose_from_homography;
/// use nalgebra::{Matrix3, Vector3};
/// // A camera 10 m above the plane looking straight down: h = [r1 r2 t].
/// let h = Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 10.0);
/// let (rot, t) = plane_pose_from_homography(&h, &[[0.0, 0.0]]).unwrap();
/// assert!((t - Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-12);
/// assert!((rot.determinant() - 1.0).abs() < 1e-12);
/// ```
pub fn plane_pose_from_homography(
    h: &Matrix3<f64>,
    front: &[[f64; 2]],
) -> Result<(Matrix3<f64>, Vector3<f64>), HomographyPoseError> {
    let depth = |g: &[f64; 2]| h[(2, 0)] * g[0] + h[(2, 1)] * g[1] + h[(2, 2)];
    let sign = if front.iter().all(|g| depth(g) > 0.0) {
        1.0
    } else if front.iter().all(|g| depth(g) < 0.0) {
        -1.0
    } else {
        return Err(HomographyPoseError::Straddles);
    };
    let h = h * sign;
    let h1: Vector3<f64> = h.column(0).into();
    let h2: Vector3<f64> = h.column(1).into();
    let h3: Vector3<f64> = h.column(2).into();
    let n = (h1.norm() + h2.norm()) / 2.0;
    if !(n > 0.0) {
        return Err(HomographyPoseError::Degenerate);
    }
    let (r1, r2) = (h1 / n, h2 / n);
    let rot = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]))
        .ok_or(HomographyPoseError::Degenerate)?;
    Ok((rot, h3 / n))
}

/// Levenberg–Marquardt over a 6-DOF pose of any representation `P`.
///
/// Each outer iteration asks `normal` for the Gauss–Newton normal equations
/// `(JᵀJ, Jᵀr)` at the current pose, then tries steps damped by `μ·diag(JᵀJ)`
/// (at most `tries` times, μ growing tenfold on each failure) until `apply`d
/// to the pose one lowers `cost`. It stops after `iterations`, when no step
/// lowers the cost, or when the decrease falls below `rel_tol` of the cost.
/// `cost` returns `None` for an invalid pose (a point behind the camera),
/// which is never accepted; an invalid start is returned unchanged.
pub fn levenberg_marquardt<P: Clone>(
    mut pose: P,
    iterations: usize,
    tries: usize,
    rel_tol: f64,
    cost: impl Fn(&P) -> Option<f64>,
    mut normal: impl FnMut(&P) -> Option<(Mat6, Vec6)>,
    apply: impl Fn(&P, &Vec6) -> P,
) -> P {
    let Some(mut current) = cost(&pose).filter(|c| c.is_finite()) else {
        return pose;
    };
    let mut mu = 1e-3;
    for _ in 0..iterations {
        let Some((jtj, jtr)) = normal(&pose) else {
            break;
        };
        let mut improved = false;
        for _ in 0..tries {
            let mut a = jtj;
            for k in 0..6 {
                a[(k, k)] += mu * jtj[(k, k)].max(1e-12);
            }
            let Some(step) = a.cholesky().map(|c| c.solve(&(-jtr))) else {
                mu *= 10.0;
                continue;
            };
            let cand = apply(&pose, &step);
            match cost(&cand) {
                Some(c) if c < current => {
                    let small = current - c < rel_tol * (1.0 + current);
                    pose = cand;
                    current = c;
                    mu = (mu * 0.3).max(1e-12);
                    improved = !small;
                    break;
                }
                _ => mu *= 10.0,
            }
        }
        if !improved {
            break;
        }
    }
    pose
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn the_nearest_rotation_is_proper_and_undoes_a_small_perturbation() {
        let r = Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner();
        let noisy = r + Matrix3::from_fn(|i, j| 1e-3 * ((i * 3 + j) as f64 - 4.0));
        let q = nearest_rotation(&noisy).unwrap();
        assert!((q.determinant() - 1.0).abs() < 1e-9);
        assert!((q - r).norm() < 1e-2);
        // A reflection comes back as a proper rotation.
        let m = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0));
        assert!((nearest_rotation(&m).unwrap().determinant() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_homography_straddling_the_horizon_or_degenerate_has_no_pose() {
        let h = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0);
        assert_eq!(
            plane_pose_from_homography(&h, &[[1.0, 0.0], [-1.0, 0.0]]),
            Err(HomographyPoseError::Straddles)
        );
        let z = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0);
        assert_eq!(
            plane_pose_from_homography(&z, &[[0.0, 0.0]]),
            Err(HomographyPoseError::Degenerate)
        );
    }

    #[test]
    fn levenberg_marquardt_minimises_a_quadratic_and_rejects_invalid_poses() {
        // cost = |p - target|², valid only while p[0] < 5.
        let target = Vec6::from_column_slice(&[1.0, -2.0, 3.0, 0.5, 0.0, 4.0]);
        let cost = |p: &Vec6| (p[0] < 5.0).then(|| (p - target).norm_squared());
        let normal = |p: &Vec6| Some((Mat6::identity(), p - target));
        let out = levenberg_marquardt(Vec6::zeros(), 50, 10, 1e-15, cost, normal, |p, s| p + s);
        assert!((out - target).norm() < 1e-6, "{out}");
        // An invalid start is returned as it is.
        let start = Vec6::from_element(9.0);
        let out = levenberg_marquardt(start, 50, 10, 1e-15, cost, normal, |p, s| p + s);
        assert_eq!(out, start);
    }
}
