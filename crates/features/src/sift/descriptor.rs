//! The 128-d SIFT descriptor: a 4 × 4 grid of 8-bin gradient-orientation histograms
//! rotated to the keypoint's angle, filled with tri-linear interpolation under a
//! Gaussian window, normalised, clamped at 0.2, renormalised and quantised to bytes
//! (×512, rounded, saturated), as OpenCV's `calcSIFTDescriptor`.

use super::params::{
    DESCR_HIST_BINS, DESCR_LEN, DESCR_MAG_THR, DESCR_SCL_FCTR, DESCR_WIDTH, INT_DESCR_FCTR,
};
use super::scalespace::Plane;
use super::util::{round_even, SampleScratch};

const D: usize = DESCR_WIDTH;
const NB: usize = DESCR_HIST_BINS;
const HIST_LEN: usize = (D + 2) * (D + 2) * (NB + 2);

/// Computes the descriptor of a keypoint at `(x, y)` (octave pixels) with orientation
/// `ori` (degrees, histogram convention, i.e. `360 - KeyPoint::angle`) and scale `scl`
/// (σ in octave pixels) on Gaussian level `img`.
pub(crate) fn compute(
    img: &Plane,
    x: f32,
    y: f32,
    ori: f32,
    scl: f32,
    out: &mut [u8; DESCR_LEN],
    sc: &mut SampleScratch,
) {
    let px = round_even(x) as i64;
    let py = round_even(y) as i64;
    let ori_rad = ori * (std::f32::consts::PI / 180.0);
    let (mut sin_t, mut cos_t) = ori_rad.sin_cos();
    let bins_per_deg = NB as f32 / 360.0;
    let exp_scale = -1.0 / (D as f32 * D as f32 * 0.5);
    let hist_width = DESCR_SCL_FCTR * scl;
    let diag = ((img.w as f64).powi(2) + (img.h as f64).powi(2)).sqrt() as i64;
    let radius = (round_even(hist_width * std::f32::consts::SQRT_2 * (D as f32 + 1.0) * 0.5)
        as i64)
        .min(diag)
        .max(0);
    cos_t /= hist_width;
    sin_t /= hist_width;
    let (rows, cols) = (img.h as i64, img.w as i64);
    let half = D as f32 / 2.0 - 0.5;
    sc.clear();
    // Pass 1: the samples inside the rotated grid (and the image), their gradients,
    // window arguments and grid coordinates.
    for i in -radius..=radius {
        let r = py + i;
        if r <= 0 || r >= rows - 1 {
            continue;
        }
        let up = img.row((r - 1) as usize);
        let mid = img.row(r as usize);
        let dn = img.row((r + 1) as usize);
        let fi = i as f32;
        let mut j0 = (-radius).max(1 - px);
        let mut j1 = radius.min(cols - 2 - px);
        // Columns where the rotated grid coordinates can be inside (-1, D), widened by one
        // so that the exact test below decides at the edges.
        for (a, b) in [(sin_t, fi * cos_t + half), (cos_t, -fi * sin_t + half)] {
            if a.abs() > 1e-9 {
                let (l, h) = ((-1.0 - b) / a, (D as f32 - b) / a);
                let (l, h) = if l < h { (l, h) } else { (h, l) };
                if l.is_finite() && h.is_finite() && l.abs() < 1e6 && h.abs() < 1e6 {
                    j0 = j0.max(l as i64 - 1);
                    j1 = j1.min(h as i64 + 1);
                }
            }
        }
        for j in j0..=j1 {
            let fj = j as f32;
            let c_rot = fj * cos_t - fi * sin_t;
            let r_rot = fj * sin_t + fi * cos_t;
            let rbin = r_rot + half;
            let cbin = c_rot + half;
            if !(rbin > -1.0 && rbin < D as f32 && cbin > -1.0 && cbin < D as f32) {
                continue;
            }
            let cu = (px + j) as usize;
            sc.dx.push(mid[cu + 1] - mid[cu - 1]);
            sc.dy.push(up[cu] - dn[cu]);
            sc.warg.push((c_rot * c_rot + r_rot * r_rot) * exp_scale);
            sc.a.push(rbin);
            sc.b.push(cbin);
        }
    }
    // Pass 2 (vectorised): orientations and weighted magnitudes.
    sc.finish();
    // Pass 3: tri-linear accumulation.
    let mut hist = [0f32; HIST_LEN];
    for k in 0..sc.dx.len() {
        let obin = (sc.ori[k] - ori) * bins_per_deg;
        accumulate(&mut hist, sc.a[k], sc.b[k], obin, sc.wmag[k]);
    }
    finish(&hist, out);
}

/// Tri-linear accumulation of one sample into the padded histogram.
#[inline(always)]
fn accumulate(hist: &mut [f32; HIST_LEN], rbin: f32, cbin: f32, obin: f32, mag: f32) {
    // Exact floor without a libm call (truncate, then step down for negative fractions).
    #[inline(always)]
    fn floor(v: f32) -> f32 {
        let t = v as i64 as f32;
        if t > v {
            t - 1.0
        } else {
            t
        }
    }
    let r0 = floor(rbin);
    let c0 = floor(cbin);
    let o0f = floor(obin);
    let (rb, cb, ob) = (rbin - r0, cbin - c0, obin - o0f);
    let mut o0 = o0f as i64;
    if o0 < 0 {
        o0 += NB as i64;
    }
    if o0 >= NB as i64 {
        o0 -= NB as i64;
    }
    let (r0, c0) = (r0 as i64, c0 as i64);
    if !(-1..D as i64).contains(&r0)
        || !(-1..D as i64).contains(&c0)
        || !(0..NB as i64).contains(&o0)
    {
        return;
    }
    let v_r1 = mag * rb;
    let v_r0 = mag - v_r1;
    let v_rc11 = v_r1 * cb;
    let v_rc10 = v_r1 - v_rc11;
    let v_rc01 = v_r0 * cb;
    let v_rc00 = v_r0 - v_rc01;
    let v_rco111 = v_rc11 * ob;
    let v_rco110 = v_rc11 - v_rco111;
    let v_rco101 = v_rc10 * ob;
    let v_rco100 = v_rc10 - v_rco101;
    let v_rco011 = v_rc01 * ob;
    let v_rco010 = v_rc01 - v_rco011;
    let v_rco001 = v_rc00 * ob;
    let v_rco000 = v_rc00 - v_rco001;
    let idx = (((r0 + 1) * (D as i64 + 2) + c0 + 1) * (NB as i64 + 2) + o0) as usize;
    let row = (D + 2) * (NB + 2);
    let col = NB + 2;
    hist[idx] += v_rco000;
    hist[idx + 1] += v_rco001;
    hist[idx + col] += v_rco010;
    hist[idx + col + 1] += v_rco011;
    hist[idx + row] += v_rco100;
    hist[idx + row + 1] += v_rco101;
    hist[idx + row + col] += v_rco110;
    hist[idx + row + col + 1] += v_rco111;
}

/// Wraps the circular orientation bins, normalises, clamps, renormalises and quantises.
fn finish(hist: &[f32; HIST_LEN], out: &mut [u8; DESCR_LEN]) {
    let mut dst = [0f32; DESCR_LEN];
    for i in 0..D {
        for j in 0..D {
            let idx = ((i + 1) * (D + 2) + (j + 1)) * (NB + 2);
            for k in 0..NB {
                let mut v = hist[idx + k];
                if k < 2 {
                    v += hist[idx + NB + k];
                }
                dst[(i * D + j) * NB + k] = v;
            }
        }
    }
    let nrm2: f32 = dst.iter().map(|v| v * v).sum();
    let thr = nrm2.sqrt() * DESCR_MAG_THR;
    let mut nrm2 = 0f32;
    for v in dst.iter_mut() {
        *v = v.min(thr);
        nrm2 += *v * *v;
    }
    let scale = INT_DESCR_FCTR / nrm2.sqrt().max(f32::EPSILON);
    for (o, v) in out.iter_mut().zip(dst.iter()) {
        let q = (v * scale).round_ties_even();
        *o = if q.is_nan() {
            0
        } else {
            q.clamp(0.0, 255.0) as u8
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn textured(w: usize, h: usize) -> Plane {
        let mut p = Plane::default();
        p.reshape(w, h);
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f32, y as f32);
                p.data[y * w + x] = 128.0 + 60.0 * (fx * 0.37).sin() * (fy * 0.23).cos() + fx * 0.5;
            }
        }
        p
    }

    #[test]
    fn descriptor_is_normalised_and_clamped() {
        let p = textured(64, 64);
        let mut d = [0u8; DESCR_LEN];
        compute(
            &p,
            32.3,
            31.7,
            40.0,
            2.5,
            &mut d,
            &mut SampleScratch::default(),
        );
        let n: f32 = d
            .iter()
            .map(|&v| f32::from(v) * f32::from(v))
            .sum::<f32>()
            .sqrt();
        assert!((n - 512.0).abs() < 12.0, "norm {n}");
        assert!(d.iter().filter(|&&v| v > 0).count() > 30);
    }

    #[test]
    fn accumulate_stays_in_bounds_at_bin_edges() {
        let mut h = [0f32; HIST_LEN];
        let edge = f32::from_bits(4.0f32.to_bits() - 1);
        for (r, c, o) in [
            (edge, edge, 7.999_999),
            (-0.999_999, edge, -7.999_999),
            (edge, -0.999_999, 8.0),
        ] {
            accumulate(&mut h, r, c, o, 1.0);
        }
        assert!(h.iter().all(|v| v.is_finite()));
        assert!((h.iter().sum::<f32>() - 3.0).abs() < 1e-4);
    }

    #[test]
    fn flat_patch_gives_zero_descriptor() {
        let mut p = Plane::default();
        p.reshape(40, 40);
        let mut d = [7u8; DESCR_LEN];
        compute(
            &p,
            20.0,
            20.0,
            0.0,
            2.0,
            &mut d,
            &mut SampleScratch::default(),
        );
        assert!(d.iter().all(|&v| v == 0));
    }

    #[test]
    fn descriptor_near_border_does_not_panic() {
        let p = textured(12, 9);
        let mut d = [0u8; DESCR_LEN];
        for &(x, y) in &[(0.0, 0.0), (11.4, 8.6), (5.0, 4.0)] {
            compute(&p, x, y, 359.9, 6.0, &mut d, &mut SampleScratch::default());
        }
    }
}
