//! Robust homography estimation: normalised DLT inside LO-RANSAC.
//!
//! - Minimal models come from 4 correspondences (8 × 8 linear solve in Hartley-normalised
//!   coordinates); samples with three collinear points, or whose point triangles change
//!   orientation between the two views (impossible for a homography of a visible
//!   plane), are rejected before solving.
//! - Models are scored with the truncated quadratic (MSAC) cost of the forward
//!   reprojection error `‖H·src − dst‖`; inliers are those under the threshold.
//!   Scoring stops as soon as the cost exceeds what the model would need to be kept.
//! - Every new best model is locally optimised (LO-RANSAC, after Chum et al. 2003 and
//!   Lebeda et al. 2012): least-squares DLT refits on its inliers with a shrinking
//!   threshold, and an inner RANSAC over non-minimal samples of the inliers. The
//!   least-squares DLT takes the smallest eigenvector of its normal matrix (built from
//!   moments of the points) by inverse iteration, cyclic Jacobi when that fails.
//! - The iteration count adapts to the inlier ratio for the requested confidence.
//! - The final model is refit on all its inliers (DLT, then Levenberg–Marquardt on the
//!   reprojection error) and its inlier mask recomputed.
//!
//! Results are deterministic for a seed.

use crate::{FeatureError, Homography, RansacParams};

use crate::rng::SplitMix64;

type M3 = [[f64; 3]; 3];

/// Local optimisations per estimate at most.
const MAX_LO_RUNS: usize = 25;

fn mul(a: &M3, b: &M3) -> M3 {
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            c[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

/// Applies `h` to a point; `None` at infinity.
#[inline]
pub fn project(h: &M3, p: [f64; 2]) -> Option<[f64; 2]> {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    if w.abs() < 1e-12 || !w.is_finite() {
        return None;
    }
    Some([
        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
    ])
}

#[inline]
fn err2(h: &M3, s: [f64; 2], d: [f64; 2]) -> f64 {
    match project(h, s) {
        Some(p) => {
            let (dx, dy) = (p[0] - d[0], p[1] - d[1]);
            dx * dx + dy * dy
        }
        None => f64::INFINITY,
    }
}

/// Hartley normalisation of the points picked by `idx`: centroid to the origin, mean
/// distance √2. Returns `T` (normalised = T·p) or `None` if the points coincide.
fn normaliser(pts: &[[f64; 2]], idx: &[usize]) -> Option<M3> {
    let n = idx.len() as f64;
    let (mut cx, mut cy) = (0.0, 0.0);
    for &i in idx {
        cx += pts[i][0];
        cy += pts[i][1];
    }
    cx /= n;
    cy /= n;
    let mut md = 0.0;
    for &i in idx {
        md += ((pts[i][0] - cx).powi(2) + (pts[i][1] - cy).powi(2)).sqrt();
    }
    md /= n;
    if !(md > 1e-12) || !md.is_finite() {
        return None;
    }
    let s = std::f64::consts::SQRT_2 / md;
    Some([[s, 0.0, -s * cx], [0.0, s, -s * cy], [0.0, 0.0, 1.0]])
}

fn inv_normaliser(t: &M3) -> M3 {
    let s = t[0][0];
    [
        [1.0 / s, 0.0, -t[0][2] / s],
        [0.0, 1.0 / s, -t[1][2] / s],
        [0.0, 0.0, 1.0],
    ]
}

fn apply(t: &M3, p: [f64; 2]) -> [f64; 2] {
    [t[0][0] * p[0] + t[0][2], t[1][1] * p[1] + t[1][2]]
}

/// Scales `h` so that `h[2][2] = 1`; `None` if that is impossible or not finite.
fn normalise_h(h: M3) -> Option<M3> {
    let s = h[2][2];
    if s.abs() < 1e-12 {
        return None;
    }
    let mut o = h;
    for r in o.iter_mut() {
        for v in r.iter_mut() {
            *v /= s;
        }
    }
    let det = o[0][0] * (o[1][1] * o[2][2] - o[1][2] * o[2][1])
        - o[0][1] * (o[1][0] * o[2][2] - o[1][2] * o[2][0])
        + o[0][2] * (o[1][0] * o[2][1] - o[1][1] * o[2][0]);
    if o.iter().flatten().all(|v| v.is_finite()) && det.abs() > 1e-12 {
        Some(o)
    } else {
        None
    }
}

/// Solves `a x = b` (n ≤ 9) by Gaussian elimination with partial pivoting.
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let piv = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..N {
            let f = a[r][col] / a[col][col];
            if f != 0.0 {
                for c in col..N {
                    a[r][c] -= f * a[col][c];
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Twice the signed area of triangle (a, b, c).
#[inline]
fn cross(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Whether a 4-point sample can define a proper homography: no three points collinear
/// (relative to the sample's extent) in either view and consistent triangle orientation.
fn sample_ok(src: &[[f64; 2]], dst: &[[f64; 2]], s: &[usize]) -> bool {
    let extent = |p: &[[f64; 2]]| {
        let mut e = 0f64;
        for &i in s {
            for &j in s {
                e = e.max((p[i][0] - p[j][0]).abs() + (p[i][1] - p[j][1]).abs());
            }
        }
        e
    };
    let (es, ed) = (extent(src), extent(dst));
    if !(es > 0.0 && ed > 0.0) {
        return false;
    }
    const TRIPLES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];
    for t in TRIPLES {
        let (a, b, c) = (s[t[0]], s[t[1]], s[t[2]]);
        let cs = cross(src[a], src[b], src[c]);
        let cd = cross(dst[a], dst[b], dst[c]);
        if cs.abs() < 1e-6 * es * es || cd.abs() < 1e-6 * ed * ed {
            return false;
        }
        if (cs > 0.0) != (cd > 0.0) {
            return false;
        }
    }
    true
}

/// Homography from exactly 4 correspondences (indices `s`).
fn minimal(src: &[[f64; 2]], dst: &[[f64; 2]], s: &[usize]) -> Option<M3> {
    let ts = normaliser(src, s)?;
    let td = normaliser(dst, s)?;
    let mut a = [[0.0; 8]; 8];
    let mut b = [0.0; 8];
    for (k, &i) in s.iter().enumerate() {
        let p = apply(&ts, src[i]);
        let q = apply(&td, dst[i]);
        a[2 * k] = [p[0], p[1], 1.0, 0.0, 0.0, 0.0, -q[0] * p[0], -q[0] * p[1]];
        b[2 * k] = q[0];
        a[2 * k + 1] = [0.0, 0.0, 0.0, p[0], p[1], 1.0, -q[1] * p[0], -q[1] * p[1]];
        b[2 * k + 1] = q[1];
    }
    let x = solve(a, b)?;
    let hn = [[x[0], x[1], x[2]], [x[3], x[4], x[5]], [x[6], x[7], 1.0]];
    normalise_h(mul(&inv_normaliser(&td), &mul(&hn, &ts)))
}

/// Eigenvector of the smallest eigenvalue of a symmetric 9 × 9 matrix (cyclic Jacobi,
/// each rotation updating the symmetric pair of entries once).
fn smallest_eigvec(mut a: [[f64; 9]; 9]) -> [f64; 9] {
    let mut v = [[0.0; 9]; 9];
    for (i, r) in v.iter_mut().enumerate() {
        r[i] = 1.0;
    }
    for _sweep in 0..60 {
        let off: f64 = (0..9)
            .flat_map(|i| (0..9).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let diag: f64 = (0..9).map(|i| a[i][i] * a[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..8 {
            for q in p + 1..9 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                // An entry below the rounding of both diagonal entries is zero (the
                // rotation would not change them; Numerical Recipes' test).
                let g = 100.0 * a[p][q].abs();
                if a[p][p].abs() + g == a[p][p].abs() && a[q][q].abs() + g == a[q][q].abs() {
                    a[p][q] = 0.0;
                    a[q][p] = 0.0;
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                // A ← JᵀAJ on the symmetric matrix: rows and columns p, q rotate
                // together, the (p, q) entry becomes zero and the diagonal moves by t·a_pq.
                let apq = a[p][q];
                for k in 0..9 {
                    if k == p || k == q {
                        continue;
                    }
                    let (akp, akq) = (a[k][p], a[k][q]);
                    let (np, nq) = (c * akp - s * akq, s * akp + c * akq);
                    a[k][p] = np;
                    a[p][k] = np;
                    a[k][q] = nq;
                    a[q][k] = nq;
                }
                a[p][p] -= t * apq;
                a[q][q] += t * apq;
                a[p][q] = 0.0;
                a[q][p] = 0.0;
                for r in v.iter_mut() {
                    let (vp, vq) = (r[p], r[q]);
                    r[p] = c * vp - s * vq;
                    r[q] = s * vp + c * vq;
                }
            }
        }
    }
    let m = (0..9)
        .min_by(|&i, &j| a[i][i].total_cmp(&a[j][j]))
        .unwrap_or(8);
    let mut e = [0.0; 9];
    for (k, ek) in e.iter_mut().enumerate() {
        *ek = v[k][m];
    }
    e
}

/// The DLT's normal matrix `AᵀA` (9 × 9) for the correspondences `idx` in the
/// normalised coordinates of `ts` (source) and `td` (destination).
///
/// Each correspondence contributes the rows `[p, 0, −u·p]` and `[0, p, −v·p]`
/// with `p = (x, y, 1)`, so `AᵀA` is built from four symmetric 3 × 3 moments:
/// `Σ ppᵀ` (twice, on the diagonal), `−Σ u·ppᵀ`, `−Σ v·ppᵀ` and `Σ (u² + v²)·ppᵀ`;
/// 24 sums per point instead of the 90 products of the dense outer products.
fn normal_matrix(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    idx: &[usize],
    ts: &M3,
    td: &M3,
) -> [[f64; 9]; 9] {
    // Upper triangles of the four moments, in the order xx, xy, x, yy, y, 1.
    let (mut m0, mut mu, mut mv, mut mq) = ([0.0f64; 6], [0.0f64; 6], [0.0f64; 6], [0.0f64; 6]);
    for &i in idx {
        let p = apply(ts, src[i]);
        let q = apply(td, dst[i]);
        let t = [p[0] * p[0], p[0] * p[1], p[0], p[1] * p[1], p[1], 1.0];
        let qq = q[0] * q[0] + q[1] * q[1];
        for k in 0..6 {
            m0[k] += t[k];
            mu[k] += q[0] * t[k];
            mv[k] += q[1] * t[k];
            mq[k] += qq * t[k];
        }
    }
    let full = |m: &[f64; 6], sign: f64| -> [[f64; 3]; 3] {
        [
            [sign * m[0], sign * m[1], sign * m[2]],
            [sign * m[1], sign * m[3], sign * m[4]],
            [sign * m[2], sign * m[4], sign * m[5]],
        ]
    };
    let blocks = [
        [Some(full(&m0, 1.0)), None, Some(full(&mu, -1.0))],
        [None, Some(full(&m0, 1.0)), Some(full(&mv, -1.0))],
        [
            Some(full(&mu, -1.0)),
            Some(full(&mv, -1.0)),
            Some(full(&mq, 1.0)),
        ],
    ];
    let mut ata = [[0.0; 9]; 9];
    for (bi, row) in blocks.iter().enumerate() {
        for (bj, b) in row.iter().enumerate() {
            if let Some(b) = b {
                for r in 0..3 {
                    for c in 0..3 {
                        ata[3 * bi + r][3 * bj + c] = b[r][c];
                    }
                }
            }
        }
    }
    ata
}

/// Cholesky factor `L` (lower, `a = L·Lᵀ`) of a symmetric 9 × 9 matrix; `None`
/// unless it is numerically positive definite.
fn cholesky9(a: &[[f64; 9]; 9]) -> Option<[[f64; 9]; 9]> {
    let mut l = [[0.0; 9]; 9];
    for j in 0..9 {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0) {
            return None;
        }
        let djj = d.sqrt();
        l[j][j] = djj;
        for i in j + 1..9 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / djj;
        }
    }
    Some(l)
}

/// Solves `L·Lᵀ·x = b` in place.
fn cholesky_solve9(l: &[[f64; 9]; 9], b: &mut [f64; 9]) {
    for i in 0..9 {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..9).rev() {
        let mut s = b[i];
        for k in i + 1..9 {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
}

/// Eigenvector of the smallest eigenvalue of the symmetric positive
/// semi-definite 9 × 9 matrix `a`, by inverse iteration: one Cholesky
/// factorisation of `a + σI` (σ a rounding-level shift that keeps it definite),
/// then `x ← (a + σI)⁻¹x`, each step shrinking the other eigenvectors'
/// components by `(λ₁ + σ)/(λᵢ + σ)`. A homography fit has one eigenvalue far
/// below the others, so a few steps reach rounding level. `None` when the
/// factorisation fails or the iteration has not converged (close eigenvalues:
/// degenerate or noise-dominated data); the caller then takes the Jacobi
/// solver.
fn smallest_eigvec_inverse(a: &[[f64; 9]; 9]) -> Option<[f64; 9]> {
    let trace: f64 = (0..9).map(|i| a[i][i]).sum();
    if !(trace > 0.0 && trace.is_finite()) {
        return None;
    }
    let mut shifted = *a;
    for (i, r) in shifted.iter_mut().enumerate() {
        r[i] += 1e-13 * trace;
    }
    let l = cholesky9(&shifted)?;
    let mut x = [1.0 / 3.0; 9];
    let mut prev = x;
    for it in 0..40 {
        cholesky_solve9(&l, &mut x);
        let n = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        // Keep the sign stable, so successive iterates can be compared.
        let dotp: f64 = x.iter().zip(&prev).map(|(a, b)| a * b).sum();
        let s = if dotp < 0.0 { -1.0 / n } else { 1.0 / n };
        x.iter_mut().for_each(|v| *v *= s);
        let change = x
            .iter()
            .zip(&prev)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        prev = x;
        if it > 0 && change < 1e-14 {
            return Some(x);
        }
    }
    None
}

/// Least-squares normalised DLT on the correspondences `idx` (at least 4).
fn dlt(src: &[[f64; 2]], dst: &[[f64; 2]], idx: &[usize]) -> Option<M3> {
    if idx.len() < 4 {
        return None;
    }
    let ts = normaliser(src, idx)?;
    let td = normaliser(dst, idx)?;
    let ata = normal_matrix(src, dst, idx, &ts, &td);
    let e = smallest_eigvec_inverse(&ata).unwrap_or_else(|| smallest_eigvec(ata));
    let hn = [[e[0], e[1], e[2]], [e[3], e[4], e[5]], [e[6], e[7], e[8]]];
    normalise_h(mul(&inv_normaliser(&td), &mul(&hn, &ts)))
}

/// The DLT's normal matrix `AᵀA` built row by row from the two equations of
/// each normalised correspondence (the reference for [`normal_matrix`]).
#[cfg(test)]
fn dense_normal_matrix(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    idx: &[usize],
    ts: &M3,
    td: &M3,
) -> [[f64; 9]; 9] {
    let mut ata = [[0.0; 9]; 9];
    for &i in idx {
        let p = apply(ts, src[i]);
        let q = apply(td, dst[i]);
        let r1 = [
            p[0],
            p[1],
            1.0,
            0.0,
            0.0,
            0.0,
            -q[0] * p[0],
            -q[0] * p[1],
            -q[0],
        ];
        let r2 = [
            0.0,
            0.0,
            0.0,
            p[0],
            p[1],
            1.0,
            -q[1] * p[0],
            -q[1] * p[1],
            -q[1],
        ];
        for a in 0..9 {
            for b in 0..9 {
                ata[a][b] += r1[a] * r1[b] + r2[a] * r2[b];
            }
        }
    }
    ata
}

#[cfg(test)]
fn dlt_jacobi(src: &[[f64; 2]], dst: &[[f64; 2]], idx: &[usize]) -> Option<M3> {
    let ts = normaliser(src, idx)?;
    let td = normaliser(dst, idx)?;
    let ata = dense_normal_matrix(src, dst, idx, &ts, &td);
    let e = smallest_eigvec(ata);
    let hn = [[e[0], e[1], e[2]], [e[3], e[4], e[5]], [e[6], e[7], e[8]]];
    normalise_h(mul(&inv_normaliser(&td), &mul(&hn, &ts)))
}

/// Levenberg–Marquardt refinement of the forward reprojection error on `idx`.
fn refine_lm(src: &[[f64; 2]], dst: &[[f64; 2]], idx: &[usize], h0: M3) -> M3 {
    let cost = |h: &M3| idx.iter().map(|&i| err2(h, src[i], dst[i])).sum::<f64>();
    let mut h = h0;
    let mut c = cost(&h);
    let mut lambda = 1e-3;
    for _ in 0..20 {
        let mut jtj = [[0.0; 8]; 8];
        let mut jtr = [0.0; 8];
        for &i in idx {
            let (x, y) = (src[i][0], src[i][1]);
            let w = h[2][0] * x + h[2][1] * y + h[2][2];
            if w.abs() < 1e-12 {
                continue;
            }
            let u = (h[0][0] * x + h[0][1] * y + h[0][2]) / w;
            let v = (h[1][0] * x + h[1][1] * y + h[1][2]) / w;
            let ju = [x / w, y / w, 1.0 / w, 0.0, 0.0, 0.0, -u * x / w, -u * y / w];
            let jv = [0.0, 0.0, 0.0, x / w, y / w, 1.0 / w, -v * x / w, -v * y / w];
            let (ru, rv) = (u - dst[i][0], v - dst[i][1]);
            for a in 0..8 {
                jtr[a] += ju[a] * ru + jv[a] * rv;
                for b in 0..8 {
                    jtj[a][b] += ju[a] * ju[b] + jv[a] * jv[b];
                }
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj;
            for (k, row) in a.iter_mut().enumerate() {
                row[k] += lambda * (jtj[k][k] + 1e-12);
            }
            let neg: [f64; 8] = jtr.map(|v| -v);
            let Some(dx) = solve(a, neg) else {
                lambda *= 10.0;
                continue;
            };
            let mut hn = h;
            for k in 0..8 {
                hn[k / 3][k % 3] += dx[k];
            }
            let cn = cost(&hn);
            if cn < c {
                let rel = (c - cn) / c.max(1e-300);
                h = hn;
                c = cn;
                lambda = (lambda * 0.1).max(1e-12);
                improved = rel > 1e-10;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    h
}

/// MSAC score (lower is better) and inlier count of `h`.
fn score(h: &M3, src: &[[f64; 2]], dst: &[[f64; 2]], t2: f64) -> (f64, usize) {
    let mut cost = 0.0;
    let mut n = 0;
    for (s, d) in src.iter().zip(dst) {
        let e = err2(h, *s, *d);
        if e < t2 {
            cost += e;
            n += 1;
        } else {
            cost += t2;
        }
    }
    (cost, n)
}

/// [`score`], or `None` as soon as the cost exceeds `bound` (the model cannot
/// be kept then: the cost only grows with every further correspondence).
fn score_below(
    h: &M3,
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    t2: f64,
    bound: f64,
) -> Option<(f64, usize)> {
    let mut cost = 0.0;
    let mut n = 0;
    for chunk in src.chunks(16).zip(dst.chunks(16)) {
        for (s, d) in chunk.0.iter().zip(chunk.1) {
            let e = err2(h, *s, *d);
            if e < t2 {
                cost += e;
                n += 1;
            } else {
                cost += t2;
            }
        }
        if cost > bound {
            return None;
        }
    }
    Some((cost, n))
}

fn inliers_of(h: &M3, src: &[[f64; 2]], dst: &[[f64; 2]], t2: f64, out: &mut Vec<usize>) {
    out.clear();
    out.extend((0..src.len()).filter(|&i| err2(h, src[i], dst[i]) < t2));
}

/// Whether all points lie (nearly) on one line.
fn collinear(pts: &[[f64; 2]]) -> bool {
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |a, p| (a.0 + p[0] / n, a.1 + p[1] / n));
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - mx, p[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = ((tr * tr / 4.0) - det).max(0.0).sqrt();
    let small = tr / 2.0 - disc;
    let large = tr / 2.0 + disc;
    !(large > 0.0) || small <= 1e-10 * large
}

struct Best {
    h: M3,
    cost: f64,
    inliers: usize,
}

/// Local optimisation of a new best model: iterated least squares with a shrinking
/// threshold, plus an inner RANSAC over non-minimal samples of its inliers.
fn local_opt(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    t2: f64,
    start: &Best,
    rng: &mut SplitMix64,
) -> Option<Best> {
    let mut best: Option<Best> = None;
    let mut inl = Vec::new();
    let mut sample = Vec::new();
    let consider = |h: M3, best: &mut Option<Best>| {
        let bound = best.as_ref().map_or(start.cost, |b| b.cost.min(start.cost));
        let Some((cost, n)) = score_below(&h, src, dst, t2, bound) else {
            return;
        };
        if best.as_ref().is_none_or(|b| cost < b.cost) && cost < start.cost {
            *best = Some(Best {
                h,
                cost,
                inliers: n,
            });
        }
    };
    // Iterative least squares from the model itself.
    let iterate = |h0: M3, best: &mut Option<Best>, inl: &mut Vec<usize>| {
        let mut h = h0;
        // Plain refits at the threshold first, then the widening-and-shrinking schedule.
        for m in [1.0f64, 1.0, 1.0, 3.0, 2.0, 1.5, 1.0] {
            inliers_of(&h, src, dst, t2 * m * m, inl);
            match dlt(src, dst, inl) {
                Some(hn) => {
                    h = hn;
                    consider(h, best);
                }
                None => break,
            }
        }
    };
    iterate(start.h, &mut best, &mut inl);
    let cur = best.as_ref().map_or(start.h, |b| b.h);
    let mut base = Vec::new();
    inliers_of(&cur, src, dst, t2, &mut base);
    if base.len() > 8 {
        let k = (base.len() / 2).clamp(8, 28);
        for _ in 0..10 {
            rng.sample(base.len(), k, &mut sample);
            let idx: Vec<usize> = sample.iter().map(|&i| base[i]).collect();
            if let Some(h) = dlt(src, dst, &idx) {
                consider(h, &mut best);
                iterate(h, &mut best, &mut inl);
            }
        }
    }
    best
}

/// Robustly estimates the homography mapping `src[i]` to `dst[i]`.
///
/// Errors (`FeatureError::NoHomography`) when there are fewer than 4 correspondences,
/// the two lists differ in length, a coordinate is not finite, all points are collinear,
/// or no non-degenerate model is found.
pub fn find_homography(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Result<Homography, FeatureError> {
    let n = src.len();
    if n != dst.len() {
        return Err(FeatureError::NoHomography(format!(
            "{} source points but {} destination points",
            n,
            dst.len()
        )));
    }
    if n < 4 {
        return Err(FeatureError::NoHomography(format!(
            "need at least 4 correspondences, got {n}"
        )));
    }
    if let Some(i) = (0..n).find(|&i| !(src[i].iter().chain(&dst[i]).all(|v| v.is_finite()))) {
        return Err(FeatureError::NoHomography(format!(
            "correspondence {i} has a non-finite coordinate"
        )));
    }
    if collinear(src) || collinear(dst) {
        return Err(FeatureError::NoHomography(
            "degenerate: all points are collinear".into(),
        ));
    }
    if !(params.threshold > 0.0 && params.threshold.is_finite()) {
        return Err(FeatureError::NoHomography(format!(
            "RANSAC threshold must be positive, got {}",
            params.threshold
        )));
    }
    let t2 = params.threshold * params.threshold;
    let conf = params.confidence.clamp(0.0, 1.0 - 1e-12);
    let mut rng = SplitMix64(params.seed ^ 0x005E_ED0F_6C1D_E9A7);
    let mut best: Option<Best> = None;
    let mut best_raw = f64::INFINITY;
    let mut lo_runs = 0usize;
    let mut sample = Vec::with_capacity(4);
    let mut max_iters = params.max_iters.max(1);
    let mut it = 0;
    let mut tries = 0usize;
    while it < max_iters && tries < max_iters.saturating_mul(10).max(100) {
        tries += 1;
        rng.sample(n, 4, &mut sample);
        if !sample_ok(src, dst, &sample) {
            continue;
        }
        it += 1;
        let Some(h) = minimal(src, dst, &sample) else {
            continue;
        };
        // A model is kept only below these costs (see below), so its scoring
        // stops once it is above both.
        let bound = match &best {
            Some(b) => best_raw.max(b.cost * 1.1),
            None => f64::INFINITY,
        };
        let Some((cost, inl)) = score_below(&h, src, dst, t2, bound) else {
            continue;
        };
        // Local optimisation runs whenever a minimal model beats the best minimal model so
        // far (not only the best optimised one): a good basin often starts from a raw
        // model that scores worse than an optimised loose one.
        // (Capped, so that hard inputs stay fast.)
        let promising = cost < best_raw || best.as_ref().is_some_and(|b| cost < b.cost * 1.1);
        let beats = best.as_ref().is_none_or(|b| cost < b.cost);
        if promising || beats {
            best_raw = best_raw.min(cost);
            let mut cand = Best {
                h,
                cost,
                inliers: inl,
            };
            if promising && inl >= 8 && lo_runs < MAX_LO_RUNS {
                lo_runs += 1;
                if let Some(lo) = local_opt(src, dst, t2, &cand, &mut rng) {
                    cand = lo;
                }
            }
            if best.as_ref().is_none_or(|b| cand.cost < b.cost) {
                let w = cand.inliers as f64 / n as f64;
                let denom = (1.0 - w.powi(4)).ln();
                if denom < 0.0 {
                    let need = ((1.0 - conf).ln() / denom).ceil();
                    if need.is_finite() && need >= 0.0 {
                        max_iters = max_iters.min((need as usize).max(params.min_iters));
                    }
                } else {
                    max_iters = max_iters.min(it.max(params.min_iters));
                }
                best = Some(cand);
            }
        }
    }
    let Some(best) = best else {
        return Err(FeatureError::NoHomography(
            "degenerate: no sample of 4 correspondences gave a valid model".into(),
        ));
    };
    // Final refit on all inliers, kept only if it does not score worse.
    let mut h = best.h;
    let mut inl = Vec::new();
    inliers_of(&h, src, dst, t2, &mut inl);
    if inl.len() >= 4 {
        if let Some(hr) = dlt(src, dst, &inl) {
            let hr = refine_lm(src, dst, &inl, hr);
            if let Some(hr) = normalise_h(hr) {
                let (c, _) = score(&hr, src, dst, t2);
                if c <= best.cost * (1.0 + 1e-9) {
                    h = hr;
                }
            }
        }
        inliers_of(&h, src, dst, t2, &mut inl);
        if inl.len() >= 4 {
            if let Some(hr) = normalise_h(refine_lm(src, dst, &inl, h)) {
                let (c0, _) = score(&h, src, dst, t2);
                let (c1, _) = score(&hr, src, dst, t2);
                if c1 <= c0 {
                    h = hr;
                }
            }
        }
    }
    let h = normalise_h(h)
        .ok_or_else(|| FeatureError::NoHomography("degenerate: singular model".into()))?;
    let mask: Vec<bool> = (0..n).map(|i| err2(&h, src[i], dst[i]) < t2).collect();
    if mask.iter().filter(|&&b| b).count() < 4 {
        return Err(FeatureError::NoHomography(
            "fewer than 4 correspondences agree with any model".into(),
        ));
    }
    Ok(Homography { h, inliers: mask })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h_true() -> M3 {
        [[0.9, 0.12, 30.0], [-0.08, 1.05, 12.0], [2e-4, -1e-4, 1.0]]
    }

    fn grid(n: usize, seed: u64) -> Vec<[f64; 2]> {
        let mut r = SplitMix64(seed);
        (0..n)
            .map(|_| [r.below(6400) as f64 / 10.0, r.below(4800) as f64 / 10.0])
            .collect()
    }

    #[test]
    fn recovers_homography_with_outliers_and_noise() {
        let h = h_true();
        let src = grid(300, 1);
        let mut r = SplitMix64(9);
        let mut dst: Vec<[f64; 2]> = src
            .iter()
            .map(|&p| {
                let q = project(&h, p).unwrap();
                [
                    q[0] + (r.below(1000) as f64 / 1000.0 - 0.5) * 0.6,
                    q[1] + (r.below(1000) as f64 / 1000.0 - 0.5) * 0.6,
                ]
            })
            .collect();
        // 40% gross outliers.
        for d in dst.iter_mut().take(120) {
            *d = [r.below(6400) as f64 / 10.0, r.below(4800) as f64 / 10.0];
        }
        let est = find_homography(&src, &dst, &RansacParams::default()).unwrap();
        let n_in = est.inliers.iter().filter(|&&b| b).count();
        assert!((175..=200).contains(&n_in), "{n_in}");
        assert!(est.inliers[150..].iter().all(|&b| b));
        for p in [[0.0, 0.0], [640.0, 0.0], [640.0, 480.0], [0.0, 480.0]] {
            let a = project(&h, p).unwrap();
            let b = project(&est.h, p).unwrap();
            let e = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            assert!(e < 0.5, "corner error {e}");
        }
        // Deterministic for a seed.
        let again = find_homography(&src, &dst, &RansacParams::default()).unwrap();
        assert_eq!(est, again);
    }

    #[test]
    fn exact_four_points() {
        let h = h_true();
        let src = vec![[0.0, 0.0], [100.0, 0.0], [100.0, 80.0], [0.0, 80.0]];
        let dst: Vec<[f64; 2]> = src.iter().map(|&p| project(&h, p).unwrap()).collect();
        let est = find_homography(&src, &dst, &RansacParams::default()).unwrap();
        for i in 0..3 {
            for j in 0..3 {
                assert!((est.h[i][j] - h[i][j]).abs() < 1e-6 * (1.0 + h[i][j].abs()));
            }
        }
        assert!(est.inliers.iter().all(|&b| b));
    }

    #[test]
    fn too_few_and_degenerate_inputs_are_errors() {
        let p = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let e = find_homography(&p, &p, &RansacParams::default()).unwrap_err();
        assert!(e.to_string().contains("no homography"), "{e}");
        let line: Vec<[f64; 2]> = (0..20).map(|i| [i as f64, 2.0 * i as f64 + 1.0]).collect();
        let e = find_homography(&line, &line, &RansacParams::default()).unwrap_err();
        assert!(e.to_string().contains("collinear"), "{e}");
        let same = vec![[5.0, 5.0]; 10];
        assert!(find_homography(&same, &same, &RansacParams::default()).is_err());
        let mut bad = grid(10, 3);
        bad[3][0] = f64::NAN;
        assert!(find_homography(&bad, &bad, &RansacParams::default()).is_err());
        assert!(find_homography(&bad[..5], &bad[..6], &RansacParams::default()).is_err());
    }

    #[test]
    fn eigvec_of_a_dense_symmetric_matrix() {
        // M = BᵀB for a pseudo-random B: e must be a unit eigenvector whose eigenvalue is
        // not above any Rayleigh quotient (here: of the basis vectors and of a few others).
        let mut rng = SplitMix64(12345);
        let b: Vec<[f64; 9]> = (0..14)
            .map(|_| std::array::from_fn(|_| rng.next_u64() as f64 / u64::MAX as f64 - 0.5))
            .collect();
        let mut m = [[0.0; 9]; 9];
        for r in &b {
            for i in 0..9 {
                for j in 0..9 {
                    m[i][j] += r[i] * r[j];
                }
            }
        }
        let e = smallest_eigvec(m);
        let mv = |v: &[f64; 9]| -> [f64; 9] {
            std::array::from_fn(|i| (0..9).map(|j| m[i][j] * v[j]).sum())
        };
        let dot = |x: &[f64; 9], y: &[f64; 9]| (0..9).map(|i| x[i] * y[i]).sum::<f64>();
        assert!((dot(&e, &e) - 1.0).abs() < 1e-12);
        let me = mv(&e);
        let lam = dot(&e, &me);
        assert!(
            (0..9).all(|i| (me[i] - lam * e[i]).abs() < 1e-10),
            "{me:?} {lam}"
        );
        for r in &b {
            let n = dot(r, r).sqrt();
            let u: [f64; 9] = std::array::from_fn(|i| r[i] / n);
            assert!(lam <= dot(&u, &mv(&u)) + 1e-12);
        }
        assert!((0..9).all(|i| lam <= m[i][i] + 1e-12));
    }

    /// A random homography with perspective, and `n` noisy correspondences of it.
    fn random_problem(seed: u64, n: usize, noise: f64) -> (M3, Vec<[f64; 2]>, Vec<[f64; 2]>) {
        let mut r = SplitMix64(seed);
        let mut u =
            |a: f64, b: f64| a + (b - a) * (r.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let h = [
            [u(0.5, 2.0), u(-0.4, 0.4), u(-200.0, 200.0)],
            [u(-0.4, 0.4), u(0.5, 2.0), u(-200.0, 200.0)],
            [u(-1e-3, 1e-3), u(-1e-3, 1e-3), 1.0],
        ];
        let mut src = Vec::new();
        let mut dst = Vec::new();
        while src.len() < n {
            let p = [u(0.0, 640.0), u(0.0, 480.0)];
            if let Some(q) = project(&h, p) {
                src.push(p);
                dst.push([q[0] + noise * u(-1.0, 1.0), q[1] + noise * u(-1.0, 1.0)]);
            }
        }
        (h, src, dst)
    }

    #[test]
    fn the_structured_normal_matrix_equals_the_dense_one() {
        let (_, src, dst) = random_problem(5, 60, 1.0);
        let idx: Vec<usize> = (0..60).collect();
        let ts = normaliser(&src, &idx).unwrap();
        let td = normaliser(&dst, &idx).unwrap();
        let fast = normal_matrix(&src, &dst, &idx, &ts, &td);
        let dense = dense_normal_matrix(&src, &dst, &idx, &ts, &td);
        for a in 0..9 {
            for b in 0..9 {
                assert!((fast[a][b] - dense[a][b]).abs() < 1e-9 * (1.0 + dense[a][b].abs()));
            }
        }
    }

    /// The fast DLT (structured normal matrix, inverse iteration) gives the
    /// Jacobi DLT's homography on exact, noisy and outlier-contaminated
    /// correspondences, from the minimal 4 up to 300 of them.
    #[test]
    fn fast_dlt_equals_the_jacobi_dlt() {
        let mut fast_paths = 0;
        for seed in 0..200u64 {
            let n = [4, 5, 8, 20, 80, 300][seed as usize % 6];
            let noise = [0.0, 0.3, 2.0, 10.0][(seed / 6) as usize % 4];
            let (_, src, mut dst) = random_problem(1000 + seed, n, noise);
            if seed % 5 == 0 && n > 8 {
                // A fifth of the points gross outliers: the LO refits see these.
                for d in dst.iter_mut().step_by(5) {
                    *d = [d[1], d[0] + 50.0];
                }
            }
            let idx: Vec<usize> = (0..n).collect();
            let (Some(a), Some(b)) = (dlt(&src, &dst, &idx), dlt_jacobi(&src, &dst, &idx)) else {
                panic!("seed {seed}: a DLT failed");
            };
            let ts = normaliser(&src, &idx).unwrap();
            let td = normaliser(&dst, &idx).unwrap();
            if smallest_eigvec_inverse(&normal_matrix(&src, &dst, &idx, &ts, &td)).is_some() {
                fast_paths += 1;
            }
            for p in [
                [0.0, 0.0],
                [640.0, 0.0],
                [640.0, 480.0],
                [0.0, 480.0],
                [320.0, 240.0],
            ] {
                let (pa, pb) = (project(&a, p).unwrap(), project(&b, p).unwrap());
                let e = (pa[0] - pb[0]).hypot(pa[1] - pb[1]);
                assert!(e < 1e-6, "seed {seed} n {n} noise {noise}: {e} px apart");
            }
        }
        // The inverse iteration, not the fallback, answers nearly every fit.
        assert!(fast_paths >= 190, "{fast_paths} of 200 on the fast path");
    }

    /// Inverse iteration answers with the smallest eigenvalue's eigenvector or
    /// declines (close smallest eigenvalues, indefinite input); never with
    /// another eigenvector.
    #[test]
    fn inverse_iteration_finds_the_smallest_or_declines() {
        let mut rng = SplitMix64(77);
        let mut answered = 0;
        for trial in 0..60 {
            // M = Qᵀ·diag(λ)·Q with a random orthogonal Q (Gram–Schmidt).
            let mut q: Vec<[f64; 9]> = Vec::new();
            while q.len() < 9 {
                let mut v: [f64; 9] =
                    std::array::from_fn(|_| rng.next_u64() as f64 / u64::MAX as f64 - 0.5);
                for b in &q {
                    let d: f64 = (0..9).map(|i| v[i] * b[i]).sum();
                    for i in 0..9 {
                        v[i] -= d * b[i];
                    }
                }
                let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                if n > 1e-3 {
                    q.push(v.map(|x| x / n));
                }
            }
            let gap = [1e-9, 1e-3, 0.5, 0.999999][trial % 4];
            let mut lam: [f64; 9] = std::array::from_fn(|i| 1.0 + i as f64);
            lam[0] = gap;
            lam[1] = if trial % 8 < 4 { 1.0 } else { gap * 1.000001 };
            let mut m = [[0.0; 9]; 9];
            for k in 0..9 {
                for i in 0..9 {
                    for j in 0..9 {
                        m[i][j] += lam[k] * q[k][i] * q[k][j];
                    }
                }
            }
            let separated = lam[0] <= 1e-3 * lam[1];
            let got = smallest_eigvec_inverse(&m);
            assert!(
                got.is_some() || !separated,
                "trial {trial}: a clear gap, no answer"
            );
            if let Some(e) = got {
                answered += 1;
                // Within the smallest eigenvalue's eigenspace (or its cluster).
                let rq: f64 = (0..9)
                    .map(|i| (0..9).map(|j| e[i] * m[i][j] * e[j]).sum::<f64>())
                    .sum();
                assert!(rq <= lam[1] + 1e-9, "trial {trial}: Rayleigh quotient {rq}");
                if lam[1] > 2.0 * lam[0] + 1e-6 {
                    let along: f64 = (0..9).map(|i| e[i] * q[0][i]).sum();
                    assert!(along.abs() > 1.0 - 1e-9, "trial {trial}: {along}");
                }
            }
        }
        assert!(answered >= 16, "{answered}");
        let mut neg = [[0.0; 9]; 9];
        for (i, r) in neg.iter_mut().enumerate() {
            r[i] = if i == 4 { -1.0 } else { 1.0 };
        }
        assert!(smallest_eigvec_inverse(&neg).is_none());
        assert!(smallest_eigvec_inverse(&[[0.0; 9]; 9]).is_none());
    }

    #[test]
    fn bounded_scoring_equals_scoring_or_gives_up_above_the_bound() {
        let (h, src, dst) = random_problem(3, 100, 5.0);
        let t2 = 9.0;
        let (cost, n) = score(&h, &src, &dst, t2);
        assert!(n > 10 && n < 100, "{n}");
        assert_eq!(score_below(&h, &src, &dst, t2, cost), Some((cost, n)));
        assert_eq!(
            score_below(&h, &src, &dst, t2, f64::INFINITY),
            Some((cost, n))
        );
        assert_eq!(score_below(&h, &src, &dst, t2, 0.99 * cost), None);
    }

    #[test]
    fn eigvec_of_known_matrix() {
        let mut a = [[0.0; 9]; 9];
        for (i, r) in a.iter_mut().enumerate() {
            r[i] = (i + 2) as f64;
        }
        a[0][1] = 0.5;
        a[1][0] = 0.5;
        let e = smallest_eigvec(a);
        // Smallest eigenvalue belongs to the (0,1) block.
        assert!(e[2..].iter().all(|v| v.abs() < 1e-9));
        let lam = (2.0 * e[0] + 0.5 * e[1]) / e[0];
        assert!((lam - (2.5 - (0.25f64 + 0.25).sqrt())).abs() < 1e-9);
    }
}
