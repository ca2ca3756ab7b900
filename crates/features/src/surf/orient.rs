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
        // The four boxes share corners: 12 table entries instead of 16.
        let (x, y, k) = (x as usize, y as usize, k as usize);
        let st = ii.stride();
        let t = ii.data();
        let (x0, x1, x2, x3) = (x - k, x, x + 1, x + k + 1);
        let (r0, r1, r2, r3) = ((y - k) * st, y * st, (y + 1) * st, (y + k + 1) * st);
        let g = |r: usize, c: usize| t[r + c];
        let (a33, a30, a03, a00) = (g(r3, x3), g(r0, x3), g(r3, x0), g(r0, x0));
        let right = a33
            .wrapping_sub(a30)
            .wrapping_sub(g(r3, x2))
            .wrapping_add(g(r0, x2));
        let left = g(r3, x1)
            .wrapping_sub(g(r0, x1))
            .wrapping_sub(a03)
            .wrapping_add(a00);
        let down = a33
            .wrapping_sub(g(r2, x3))
            .wrapping_sub(a03)
            .wrapping_add(g(r2, x0));
        let up = g(r1, x3)
            .wrapping_sub(a30)
            .wrapping_sub(g(r1, x0))
            .wrapping_add(a00);
        (right as f32 - left as f32, down as f32 - up as f32)
    } else {
        let right = ii.sum(x + 1, y - k, x + k + 1, y + k + 1);
        let left = ii.sum(x - k, y - k, x, y + k + 1);
        let down = ii.sum(x - k, y + 1, x + k + 1, y + k + 1);
        let up = ii.sum(x - k, y - k, x + k + 1, y);
        (right as f32 - left as f32, down as f32 - up as f32)
    }
}

/// `v` rounded to the nearest integer (halves up), without a libm call.
#[inline(always)]
pub(crate) fn round_i64(v: f32) -> i64 {
    let t = v + 0.5;
    let i = t as i64;
    if (i as f32) > t {
        i - 1
    } else {
        i
    }
}

/// `atan2(y, x)` in (−π, π] to about 1e-5 rad (a minimax polynomial for atan on
/// [0, 1] and the octant symmetries), without a libm call.
#[inline]
pub(crate) fn fast_atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if den == 0.0 {
        return 0.0;
    }
    let z = num / den;
    let z2 = z * z;
    let mut a = z
        * (0.999_977_26
            + z2 * (-0.332_623_47
                + z2 * (0.193_543_46
                    + z2 * (-0.116_432_87 + z2 * (0.052_653_32 - 0.011_721_2 * z2)))));
    if ay > ax {
        a = std::f32::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = std::f32::consts::PI - a;
    }
    if y < 0.0 {
        -a
    } else {
        a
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
        let px = round_i64(x + i as f32 * s);
        let py = round_i64(y + j as f32 * s);
        let (dx, dy) = haar(ii, px, py, k);
        let (dx, dy) = (dx * g, dy * g);
        if dx != 0.0 || dy != 0.0 {
            scratch.push((fast_atan2(dy, dx), dx, dy));
        }
    }
    if scratch.is_empty() {
        return 0.0;
    }
    scratch.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_and_rounding_agree_with_libm() {
        let mut worst = 0f32;
        for i in 0..720 {
            for r in [1e-3f32, 1.0, 250.0] {
                let a = i as f32 * 0.5f32.to_radians() + 0.001;
                let (y, x) = (r * a.sin(), r * a.cos());
                worst = worst.max((fast_atan2(y, x) - y.atan2(x)).abs());
            }
        }
        assert!(worst < 2e-5, "{worst}");
        assert_eq!(fast_atan2(0.0, 0.0), 0.0);
        for v in [-3.5f32, -2.5, -2.4, -0.5, -0.2, 0.0, 0.49, 0.5, 1.5, 7.9] {
            assert_eq!(round_i64(v), (v + 0.5).floor() as i64, "{v}");
        }
    }
}
