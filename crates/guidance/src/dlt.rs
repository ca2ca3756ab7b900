//! The normalised direct linear transform (Hartley's algorithm) for plane
//! homographies, shared by the pose from a detected polygon and the monitor's
//! plane model.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Hartley normalisation of 2-D points: `T` with the points `T·p` centred on
/// the origin at mean distance √2 (identity scale for coincident points).
pub fn hartley_normaliser(p: &[[f64; 2]]) -> Matrix3<f64> {
    let n = p.len().max(1) as f64;
    let mx = p.iter().map(|q| q[0]).sum::<f64>() / n;
    let my = p.iter().map(|q| q[1]).sum::<f64>() / n;
    let d = p.iter().map(|q| (q[0] - mx).hypot(q[1] - my)).sum::<f64>() / n;
    let s = if d > 0.0 {
        std::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
}

/// `t` applied to the point `p` (with the division by the third coordinate).
pub fn transform(t: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let v = t * Vector3::new(p[0], p[1], 1.0);
    [v[0] / v[2], v[1] / v[2]]
}

/// The least-squares homography mapping `src[i]` to `dst[i]` (at least 4
/// pairs), by the normalised DLT, scaled to unit Frobenius norm. `None` with
/// fewer than 4 pairs, lists of different lengths, or a degenerate result.
///
/// ```
/// use glidepath_guidance::dlt::{homography_dlt, transform};
/// let src = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
/// let dst = [[10.0, 10.0], [12.0, 10.0], [12.0, 12.0], [10.0, 12.0]];
/// let h = homography_dlt(&src, &dst).unwrap();
/// let p = transform(&h, [0.5, 0.5]);
/// assert!((p[0] - 11.0).abs() < 1e-9 && (p[1] - 11.0).abs() < 1e-9);
/// ```
pub fn homography_dlt(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let ts = hartley_normaliser(src);
    let td = hartley_normaliser(dst);
    let mut ata = SMatrix::<f64, 9, 9>::zeros();
    for (s, d) in src.iter().zip(dst) {
        let [x, y] = transform(&ts, *s);
        let [u, v] = transform(&td, *d);
        let r1 =
            SVector::<f64, 9>::from_column_slice(&[-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u]);
        let r2 =
            SVector::<f64, 9>::from_column_slice(&[0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v]);
        ata += r1 * r1.transpose() + r2 * r2.transpose();
    }
    let eig = ata.symmetric_eigen();
    let imin = eig.eigenvalues.imin();
    let h = eig.eigenvectors.column(imin);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let hm = td.try_inverse()? * hn * ts;
    let norm = hm.norm();
    (norm > 0.0 && hm.iter().all(|v| v.is_finite())).then(|| hm / norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_projective_map_from_many_points() {
        let h = Matrix3::new(1.2, 0.1, 5.0, -0.05, 0.9, 3.0, 1e-3, 2e-3, 1.0);
        let src: Vec<[f64; 2]> = (0..20)
            .map(|i| [(i % 5) as f64 * 20.0, (i / 5) as f64 * 15.0])
            .collect();
        let dst: Vec<[f64; 2]> = src.iter().map(|&p| transform(&h, p)).collect();
        let got = homography_dlt(&src, &dst).unwrap();
        for (s, d) in src.iter().zip(&dst) {
            let q = transform(&got, *s);
            assert!((q[0] - d[0]).abs() < 1e-6 && (q[1] - d[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn too_few_or_mismatched_points_give_none() {
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!(homography_dlt(&p, &p).is_none());
        let q = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(homography_dlt(&q, &q[..3]).is_none());
    }

    #[test]
    fn the_normaliser_centres_at_mean_distance_sqrt2() {
        let p = [[10.0, 10.0], [14.0, 10.0], [14.0, 14.0], [10.0, 14.0]];
        let t = hartley_normaliser(&p);
        let q: Vec<[f64; 2]> = p.iter().map(|&x| transform(&t, x)).collect();
        let cx = q.iter().map(|v| v[0]).sum::<f64>() / 4.0;
        let d = q.iter().map(|v| v[0].hypot(v[1])).sum::<f64>() / 4.0;
        assert!(cx.abs() < 1e-12 && (d - std::f64::consts::SQRT_2).abs() < 1e-12);
    }
}
