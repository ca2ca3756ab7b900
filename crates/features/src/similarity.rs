//! Robust 2-D similarity (rotation, uniform scale, translation: 4 degrees of
//! freedom) between matched points.
//!
//! A reference image cut from another frame of an approach sees the runway
//! from nearly the same direction as the frame: what changes is mostly the
//! range (scale), where the runway sits (translation) and the roll (rotation).
//! A homography has 8 degrees of freedom and needs 4 points a sample; with the
//! few matches a small, distant runway gives, RANSAC then finds homographies
//! that fit a handful of points and stretch the rest of the reference
//! anywhere. A similarity is fixed by 2 points and cannot shear or tilt, so a
//! few true matches already pin it down.
//!
//! The estimate is returned as a [`Homography`] (last row `0 0 1`), so callers
//! map points through it the same way.

use crate::rng::SplitMix64;
use crate::{FeatureError, Homography, RansacParams};

/// The four parameters `x' = a·x − b·y + tx`, `y' = b·x + a·y + ty`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sim {
    a: f64,
    b: f64,
    tx: f64,
    ty: f64,
}

impl Sim {
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.a * p[0] - self.b * p[1] + self.tx,
            self.b * p[0] + self.a * p[1] + self.ty,
        ]
    }

    fn matrix(&self) -> [[f64; 3]; 3] {
        [
            [self.a, -self.b, self.tx],
            [self.b, self.a, self.ty],
            [0.0, 0.0, 1.0],
        ]
    }
}

/// The least-squares similarity over the correspondences `idx` (closed form:
/// centre both point sets, then the rotation-scale is the normalised cross
/// term). None when the source points coincide.
fn fit(src: &[[f64; 2]], dst: &[[f64; 2]], idx: &[usize]) -> Option<Sim> {
    let n = idx.len() as f64;
    if idx.len() < 2 {
        return None;
    }
    let (mut sx, mut sy, mut dx, mut dy) = (0.0, 0.0, 0.0, 0.0);
    for &i in idx {
        sx += src[i][0];
        sy += src[i][1];
        dx += dst[i][0];
        dy += dst[i][1];
    }
    let (sx, sy, dx, dy) = (sx / n, sy / n, dx / n, dy / n);
    let (mut num_a, mut num_b, mut den) = (0.0, 0.0, 0.0);
    for &i in idx {
        let (px, py) = (src[i][0] - sx, src[i][1] - sy);
        let (qx, qy) = (dst[i][0] - dx, dst[i][1] - dy);
        num_a += px * qx + py * qy;
        num_b += px * qy - py * qx;
        den += px * px + py * py;
    }
    if den.is_nan() || den <= 1e-12 {
        return None;
    }
    let (a, b) = (num_a / den, num_b / den);
    if !(a.is_finite() && b.is_finite()) || a * a + b * b < 1e-18 {
        return None;
    }
    Some(Sim {
        a,
        b,
        tx: dx - (a * sx - b * sy),
        ty: dy - (b * sx + a * sy),
    })
}

/// Truncated quadratic cost (MSAC) and the inliers of `m`.
fn score(m: &Sim, src: &[[f64; 2]], dst: &[[f64; 2]], t2: f64) -> (f64, Vec<usize>) {
    let mut cost = 0.0;
    let mut inl = Vec::new();
    for (i, (&s, &d)) in src.iter().zip(dst).enumerate() {
        let q = m.apply(s);
        let e = (q[0] - d[0]).powi(2) + (q[1] - d[1]).powi(2);
        if e < t2 {
            cost += e;
            inl.push(i);
        } else {
            cost += t2;
        }
    }
    (cost, inl)
}

/// Iterations that reach `conf` when a fraction `w` of the points are inliers
/// and a sample takes 2 of them.
fn needed_iters(w: f64, conf: f64, cap: usize) -> usize {
    let p = w * w;
    if p >= 1.0 - 1e-12 {
        return 1;
    }
    if p <= 1e-12 {
        return cap;
    }
    let k = (1.0 - conf).ln() / (1.0 - p).ln();
    if k.is_finite() {
        (k.ceil() as usize).clamp(1, cap)
    } else {
        cap
    }
}

/// Robustly estimates the similarity mapping `src[i]` to `dst[i]` (MSAC over
/// 2-point samples, then least-squares refits on the inliers until they stop
/// changing).
///
/// Errors (`FeatureError::NoHomography`) when there are fewer than 2
/// correspondences, the two lists differ in length, a coordinate is not
/// finite, the threshold is not positive, or every source point coincides.
///
/// ```
/// use glidepath_features::{find_similarity, RansacParams};
/// // Scale 2, turned 90°, moved by (10, 5).
/// let src = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]];
/// let dst = [[10.0, 5.0], [10.0, 7.0], [8.0, 5.0], [8.0, 7.0]];
/// let s = find_similarity(&src, &dst, &RansacParams::default()).unwrap();
/// assert!((s.h[0][1] + 2.0).abs() < 1e-9 && (s.h[1][0] - 2.0).abs() < 1e-9);
/// assert!(s.inliers.iter().all(|&b| b));
/// ```
pub fn find_similarity(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Result<Homography, FeatureError> {
    let n = src.len();
    let bad = |m: String| Err(FeatureError::NoHomography(m));
    if n != dst.len() {
        return bad(format!(
            "{n} source points but {} destination points",
            dst.len()
        ));
    }
    if n < 2 {
        return bad(format!("a similarity needs 2 correspondences, got {n}"));
    }
    if let Some(i) = (0..n).find(|&i| !(src[i].iter().chain(&dst[i]).all(|v| v.is_finite()))) {
        return bad(format!("correspondence {i} has a non-finite coordinate"));
    }
    if !(params.threshold > 0.0 && params.threshold.is_finite()) {
        return bad(format!(
            "RANSAC threshold must be positive, got {}",
            params.threshold
        ));
    }
    let t2 = params.threshold * params.threshold;
    let conf = params.confidence.clamp(0.0, 1.0 - 1e-12);
    let cap = params.max_iters.max(1);
    let mut rng = SplitMix64(params.seed ^ 0x51A1_1A21_7E5E_ED01);
    let mut best: Option<(f64, Sim, Vec<usize>)> = None;
    let mut limit = cap;
    let mut sample = Vec::with_capacity(2);
    let mut it = 0;
    while it < limit.max(params.min_iters.min(cap)) {
        it += 1;
        rng.sample(n, 2, &mut sample);
        let Some(m) = fit(src, dst, &sample) else {
            continue;
        };
        let (cost, inl) = score(&m, src, dst, t2);
        if best.as_ref().is_none_or(|b| cost < b.0) {
            limit = needed_iters(inl.len() as f64 / n as f64, conf, cap);
            best = Some((cost, m, inl));
        }
    }
    let Some((mut cost, mut m, mut inl)) = best else {
        return bad("degenerate: every source point coincides".into());
    };
    // Least-squares refits on the inliers (a few rounds; the set settles fast).
    for _ in 0..5 {
        let Some(r) = fit(src, dst, &inl) else { break };
        let (c, i) = score(&r, src, dst, t2);
        if c >= cost {
            break;
        }
        (cost, m, inl) = (c, r, i);
    }
    let mut flags = vec![false; n];
    for i in inl {
        flags[i] = true;
    }
    Ok(Homography {
        h: m.matrix(),
        inliers: flags,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| [(i % 7) as f64 * 13.0 + 3.0, (i / 7) as f64 * 11.0 + 1.0])
            .collect()
    }

    #[test]
    fn recovers_a_known_similarity_among_outliers() {
        let truth = Sim {
            a: 0.6 * 0.3f64.cos(),
            b: 0.6 * 0.3f64.sin(),
            tx: 400.0,
            ty: -20.0,
        };
        let src = grid(40);
        let mut rng = SplitMix64(9);
        let dst: Vec<[f64; 2]> = src
            .iter()
            .enumerate()
            .map(|(i, &p)| {
                if i % 3 == 0 {
                    // A third of the matches are wrong.
                    [rng.below(1000) as f64, rng.below(1000) as f64]
                } else {
                    truth.apply(p)
                }
            })
            .collect();
        let s = find_similarity(&src, &dst, &RansacParams::default()).unwrap();
        let m = truth.matrix();
        for r in 0..2 {
            for c in 0..3 {
                assert!((s.h[r][c] - m[r][c]).abs() < 1e-6, "{:?} vs {:?}", s.h, m);
            }
        }
        for (i, &f) in s.inliers.iter().enumerate() {
            assert_eq!(f, i % 3 != 0, "match {i}");
        }
    }

    #[test]
    fn two_points_fix_it_and_one_does_not() {
        let s = find_similarity(
            &[[0.0, 0.0], [2.0, 0.0]],
            &[[1.0, 1.0], [1.0, 5.0]],
            &RansacParams::default(),
        )
        .unwrap();
        let q = Sim {
            a: s.h[0][0],
            b: s.h[1][0],
            tx: s.h[0][2],
            ty: s.h[1][2],
        }
        .apply([1.0, 0.0]);
        assert!((q[0] - 1.0).abs() < 1e-9 && (q[1] - 3.0).abs() < 1e-9);
        assert!(find_similarity(&[[0.0, 0.0]], &[[1.0, 1.0]], &RansacParams::default()).is_err());
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let p = RansacParams::default();
        let two = [[0.0, 0.0], [1.0, 1.0]];
        assert!(find_similarity(&two, &two[..1], &p).is_err());
        assert!(find_similarity(&[[0.0, f64::NAN], [1.0, 1.0]], &two, &p).is_err());
        assert!(find_similarity(&[[3.0, 3.0], [3.0, 3.0]], &two, &p).is_err());
        let zero = RansacParams {
            threshold: 0.0,
            ..p
        };
        assert!(find_similarity(&two, &two, &zero).is_err());
    }
}
