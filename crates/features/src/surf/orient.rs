//! Orientation: Haar-wavelet responses (side 4s) at the points of a radius-6s circle
//! sampled every s, weighted by a Gaussian of σ = 2s; a window of π/3 slides round
//! the responses' angles, and the longest sum of the responses inside it gives the
//! orientation.

use super::integral::Integral;
use super::params::{ORI_HAAR, ORI_RADIUS, ORI_SIGMA, ORI_WINDOW};

/// Haar wavelet responses `(dx, dy)` at pixel `(x, y)` with half-side `k`: `dx` is the
/// sum of columns `x + 1 ..= x + k` minus columns `x − k ..= x − 1` over rows
/// `y − k ..= y + k` (so the response is antisymmetric about the pixel and a 90° turn
/// of the image turns it exactly), `dy` the transposed. Boxes are clipped to the image.
#[inline]
pub(crate) fn haar(ii: &Integral, x: i64, y: i64, k: i64) -> (f32, f32) {
    let (w, h) = (ii.width() as i64, ii.height() as i64);
    if x - k >= 0 && y - k >= 0 && x + k < w && y + k < h {
        let (x, y, k) = (x as usize, y as usize, k as usize);
        let right = ii.sum_inside(x + 1, y - k, x + k + 1, y + k + 1);
        let left = ii.sum_inside(x - k, y - k, x, y + k + 1);
        let down = ii.sum_inside(x - k, y + 1, x + k + 1, y + k + 1);
        let up = ii.sum_inside(x - k, y - k, x + k + 1, y);
        (right as f32 - left as f32, down as f32 - up as f32)
    } else {
        let right = ii.sum(x + 1, y - k, x + k + 1, y + k + 1);
        let left = ii.sum(x - k, y - k, x, y + k + 1);
        let down = ii.sum(x - k, y + 1, x + k + 1, y + k + 1);
        let up = ii.sum(x - k, y - k, x + k + 1, y);
        (right as f32 - left as f32, down as f32 - up as f32)
    }
}

/// Half-side of a Haar wavelet of side `side` pixels (at least 1).
pub(crate) fn haar_half(side: f32) -> i64 {
    ((side * 0.5).round() as i64).max(1)
}

/// The sample offsets (units of s) of the orientation circle and their Gaussian weights.
fn circle() -> &'static [(i32, i32, f32)] {
    static C: std::sync::OnceLock<Vec<(i32, i32, f32)>> = std::sync::OnceLock::new();
    C.get_or_init(|| {
        let r = ORI_RADIUS as i32;
        let mut v = Vec::new();
        for j in -r..=r {
            for i in -r..=r {
                let d2 = (i * i + j * j) as f32;
                if d2 <= ORI_RADIUS * ORI_RADIUS {
                    let g = (-d2 / (2.0 * ORI_SIGMA * ORI_SIGMA)).exp();
                    v.push((i, j, g));
                }
            }
        }
        v
    })
}

/// The dominant orientation (radians in [0, 2π), image axes: x right, y down, so the
/// angle turns clockwise on screen) of the point `(x, y)` at scale `s`.
pub(crate) fn orientation(
    ii: &Integral,
    x: f32,
    y: f32,
    s: f32,
    scratch: &mut Vec<(f32, f32, f32)>,
) -> f32 {
    let k = haar_half(ORI_HAAR * s);
    scratch.clear();
    for &(i, j, g) in circle() {
        let px = (x + i as f32 * s).round() as i64;
        let py = (y + j as f32 * s).round() as i64;
        let (dx, dy) = haar(ii, px, py, k);
        let (dx, dy) = (dx * g, dy * g);
        if dx != 0.0 || dy != 0.0 {
            scratch.push((dy.atan2(dx), dx, dy));
        }
    }
    if scratch.is_empty() {
        return 0.0;
    }
    scratch.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Windows [a_j, a_j + π/3) starting at each response's angle, the list wrapped once
    // round the circle; two pointers keep the running sum.
    let n = scratch.len();
    let tau = std::f32::consts::TAU;
    let at = |m: usize| {
        let e = scratch[m % n];
        (e.0 + if m >= n { tau } else { 0.0 }, e.1, e.2)
    };
    let (mut sx, mut sy) = (0f64, 0f64);
    let mut end = 0usize;
    let mut best = (-1f64, 0f64, 0f64);
    for start in 0..n {
        let a0 = scratch[start].0;
        if end < start {
            end = start;
        }
        while end < start + n && at(end).0 < a0 + ORI_WINDOW {
            let e = at(end);
            sx += f64::from(e.1);
            sy += f64::from(e.2);
            end += 1;
        }
        let len = sx * sx + sy * sy;
        if len > best.0 {
            best = (len, sx, sy);
        }
        let e = scratch[start];
        sx -= f64::from(e.1);
        sy -= f64::from(e.2);
    }
    (best.2.atan2(best.1) as f32).rem_euclid(tau)
}
