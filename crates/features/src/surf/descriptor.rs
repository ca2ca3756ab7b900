//! The descriptor: a square window of side 20s turned to the orientation, split into
//! 4 × 4 subregions of 5 × 5 samples spaced s apart. At each sample the Haar responses
//! (side 2s, image axes) are turned into the window's axes and weighted by a Gaussian
//! of σ = 3.3s centred on the point; each subregion contributes
//! `(Σdx, Σdy, Σ|dx|, Σ|dy|)` (64-D), or in the extended variant `Σdx, Σ|dx|` split by
//! the sign of dy and `Σdy, Σ|dy|` split by the sign of dx (128-D). The vector is
//! scaled to unit length, which makes it invariant to contrast (the Haar responses
//! already are to a brightness offset), and quantised to bytes.

use super::integral::Integral;
use super::orient::{haar, haar_half, round_i64};
use super::params::{DESC_HAAR, DESC_REGIONS, DESC_SAMPLES, DESC_SIGMA, QUANT_OFFSET, QUANT_SCALE};

/// Samples per window side (20).
const SIDE: usize = DESC_REGIONS * DESC_SAMPLES;

/// Gaussian weights of the 20 × 20 samples (their offsets, units of s, are
/// `−9.5, −8.5, …, 9.5` on each axis).
fn weights() -> &'static [f32; SIDE * SIDE] {
    static W: std::sync::OnceLock<[f32; SIDE * SIDE]> = std::sync::OnceLock::new();
    W.get_or_init(|| {
        let mut w = [0f32; SIDE * SIDE];
        for j in 0..SIDE {
            for i in 0..SIDE {
                let (u, v) = (offset(i), offset(j));
                w[j * SIDE + i] = (-(u * u + v * v) / (2.0 * DESC_SIGMA * DESC_SIGMA)).exp();
            }
        }
        w
    })
}

/// The offset (units of s) of sample `i` along a window axis.
fn offset(i: usize) -> f32 {
    i as f32 - (SIDE as f32 - 1.0) * 0.5
}

/// The unit-length float descriptor (64 or, if `extended`, 128 entries) of the point
/// `(x, y)` at scale `s` and orientation `theta` (radians, image axes), into `out`.
pub(crate) fn compute_float(
    ii: &Integral,
    x: f32,
    y: f32,
    s: f32,
    theta: f32,
    extended: bool,
    out: &mut [f32; 128],
) {
    let (sin, cos) = theta.sin_cos();
    let k = haar_half(DESC_HAAR * s);
    let w = weights();
    *out = [0.0; 128];
    for j in 0..SIDE {
        let v = offset(j);
        for i in 0..SIDE {
            let u = offset(i);
            // The sample in image pixels: window axis u along the orientation.
            let px = round_i64(x + s * (cos * u - sin * v));
            let py = round_i64(y + s * (sin * u + cos * v));
            let (hx, hy) = haar(ii, px, py, k);
            let g = w[j * SIDE + i];
            let rx = g * (cos * hx + sin * hy);
            let ry = g * (-sin * hx + cos * hy);
            let region = (j / DESC_SAMPLES) * DESC_REGIONS + i / DESC_SAMPLES;
            if extended {
                let b = region * 8;
                if ry < 0.0 {
                    out[b] += rx;
                    out[b + 1] += rx.abs();
                } else {
                    out[b + 2] += rx;
                    out[b + 3] += rx.abs();
                }
                if rx < 0.0 {
                    out[b + 4] += ry;
                    out[b + 5] += ry.abs();
                } else {
                    out[b + 6] += ry;
                    out[b + 7] += ry.abs();
                }
            } else {
                let b = region * 4;
                out[b] += rx;
                out[b + 1] += ry;
                out[b + 2] += rx.abs();
                out[b + 3] += ry.abs();
            }
        }
    }
    let n = if extended { 128 } else { 64 };
    let norm = out[..n].iter().map(|v| v * v).sum::<f32>().sqrt();
    if norm > 0.0 {
        for v in &mut out[..n] {
            *v /= norm;
        }
    }
}

/// Quantises a unit-length descriptor (`n` = 64 or 128 entries) to bytes,
/// `128 + 255 · v` rounded and clamped; the bytes past `n` are 0. Every L2 distance
/// between two quantised descriptors is 255 times the float one, up to rounding and
/// the (rare) clamping of entries beyond ±0.5.
pub(crate) fn quantise(f: &[f32; 128], n: usize, out: &mut [u8; 128]) {
    *out = [0; 128];
    for (o, v) in out.iter_mut().zip(&f[..n]) {
        *o = (QUANT_OFFSET + QUANT_SCALE * v).round().clamp(0.0, 255.0) as u8;
    }
}
