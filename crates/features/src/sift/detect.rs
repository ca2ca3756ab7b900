//! Scale-space extrema of the DoG pyramid, refined to sub-pixel and sub-scale position
//! and filtered by contrast and edge response (OpenCV `findScaleSpaceExtrema` and
//! `adjustLocalExtrema`).

use super::params::{IMG_BORDER, MAX_INTERP_STEPS};
use super::scalespace::{dog_row, Pyramid};

/// A refined extremum in its octave.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Extremum {
    /// Pyramid octave index (0 = the first octave built, upsampled or not).
    pub octave: usize,
    /// DoG layer, in `1..=n_octave_layers`.
    pub layer: usize,
    /// Integer row of the refined sample.
    pub r: usize,
    /// Integer column of the refined sample.
    pub c: usize,
    /// Sub-pixel offsets.
    pub xc: f32,
    /// Sub-pixel row offset.
    pub xr: f32,
    /// Sub-layer offset.
    pub xi: f32,
    /// |interpolated DoG| on a [0, 1] image.
    pub response: f32,
}

/// Thresholds of the detector.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DetectParams {
    pub layers: usize,
    pub contrast_threshold: f32,
    pub edge_threshold: f32,
}

impl DetectParams {
    /// The integer pre-threshold on DoG values in [0, 255] units (OpenCV's
    /// `cvFloor(0.5 * contrastThreshold / nOctaveLayers * 255)`).
    pub fn pre_threshold(&self) -> f32 {
        (0.5 * f64::from(self.contrast_threshold) / self.layers as f64 * 255.0).floor() as f32
    }
}

/// Flags (1) the columns `c` of row `r` whose value beats the pre-threshold and is a
/// maximum or minimum of its 26 neighbours; branch-free so that it vectorises.
#[inline(always)]
fn row_mask_impl(pr: Rows3, cr: Rows3, nr: Rows3, thr: f32, mask: &mut [u8]) {
    let w = cr[1].len();
    let n = w - 2;
    #[inline(always)]
    fn fit(r: Rows3<'_>, w: usize) -> Rows3<'_> {
        [&r[0][..w], &r[1][..w], &r[2][..w]]
    }
    let (pr, cr, nr) = (fit(pr, w), fit(cr, w), fit(nr, w));
    // Plain compare-and-select max/min (vectorise to one instruction each; DoG values
    // are finite, and a NaN centre fails the threshold tests anyway).
    #[inline(always)]
    fn mx(a: f32, b: f32) -> f32 {
        if a > b {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn mn(a: f32, b: f32) -> f32 {
        if a < b {
            a
        } else {
            b
        }
    }
    let centre = &cr[1][1..1 + n];
    let mask = &mut mask[..n];
    // v ≥ all 27 values (itself included) ⇔ v ≥ their maximum; likewise for the minimum.
    for (k, m) in mask.iter_mut().enumerate() {
        let v = centre[k];
        let mut hi = v;
        let mut lo = v;
        for rr in [&pr, &cr, &nr] {
            for row in rr.iter() {
                let (a, b, c) = (row[k], row[k + 1], row[k + 2]);
                hi = mx(hi, mx(a, mx(b, c)));
                lo = mn(lo, mn(a, mn(b, c)));
            }
        }
        let ge = (v > thr) & (v >= hi);
        let le = (v < -thr) & (v <= lo);
        *m = u8::from(ge | le);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn row_mask_avx2(pr: Rows3, cr: Rows3, nr: Rows3, thr: f32, mask: &mut [u8]) {
    row_mask_impl(pr, cr, nr, thr, mask)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2")]
unsafe fn row_mask_avx512(pr: Rows3, cr: Rows3, nr: Rows3, thr: f32, mask: &mut [u8]) {
    row_mask_impl(pr, cr, nr, thr, mask)
}

fn row_mask(pr: Rows3, cr: Rows3, nr: Rows3, thr: f32, mask: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx512() {
        // SAFETY: AVX-512 F/VL/BW/DQ and AVX2 are available (checked at run time).
        unsafe { row_mask_avx512(pr, cr, nr, thr, mask) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx2_fma() {
        // SAFETY: AVX2 is available (checked at run time).
        unsafe { row_mask_avx2(pr, cr, nr, thr, mask) };
        return;
    }
    row_mask_impl(pr, cr, nr, thr, mask)
}

/// Three consecutive rows (r − 1, r, r + 1) of one DoG layer.
type Rows3<'a> = [&'a [f32]; 3];

/// Finds and refines the extrema of every DoG layer of octave `o`, appending to `out`
/// (row by row, the layers of a row together). Only rows in `rows` (a sub-range of the
/// octave's rows) are scanned. The DoG rows are computed here from the Gaussian levels
/// into a three-row ring, so the DoG images are never stored.
pub(crate) fn scan_octave(
    pyr: &Pyramid,
    o: usize,
    p: &DetectParams,
    rows: std::ops::Range<usize>,
    out: &mut Vec<Extremum>,
) {
    let (w, h) = (pyr.g(o, 0).w, pyr.g(o, 0).h);
    if w <= 2 * IMG_BORDER || h <= 2 * IMG_BORDER {
        return;
    }
    let layers = p.layers;
    let nd = layers + 2;
    let thr = p.pre_threshold();
    let r0 = rows.start.max(IMG_BORDER);
    let r1 = rows.end.min(h - IMG_BORDER);
    if r0 >= r1 {
        return;
    }
    // ring[(y % 3) * nd + i] = DoG layer i, row y.
    let mut ring = vec![0f32; 3 * nd * w];
    let fill = |ring: &mut [f32], y: usize| {
        let slot = y % 3;
        for i in 0..nd {
            let d = &mut ring[(slot * nd + i) * w..(slot * nd + i + 1) * w];
            dog_row(pyr.g(o, i + 1).row(y), pyr.g(o, i).row(y), d);
        }
    };
    fill(&mut ring, r0 - 1);
    fill(&mut ring, r0);
    let mut mask = vec![0u8; w];
    for r in r0..r1 {
        fill(&mut ring, r + 1);
        let row_of = |y: usize, i: usize| -> &[f32] {
            let slot = y % 3;
            &ring[(slot * nd + i) * w..(slot * nd + i + 1) * w]
        };
        for layer in 1..=layers {
            let three = |i: usize| -> Rows3 { [row_of(r - 1, i), row_of(r, i), row_of(r + 1, i)] };
            // mask[k] is column k + 1.
            row_mask(
                three(layer - 1),
                three(layer),
                three(layer + 1),
                thr,
                &mut mask,
            );
            // Skip runs of zeros eight flags at a time (most columns are not extrema).
            let flags = &mask[IMG_BORDER - 1..w - IMG_BORDER - 1];
            let mut i = 0;
            while i < flags.len() {
                if let Some(chunk) = flags.get(i..i + 8) {
                    if chunk.iter().fold(0u8, |a, &b| a | b) == 0 {
                        i += 8;
                        continue;
                    }
                }
                let c = i + IMG_BORDER;
                i += 1;
                if flags[c - IMG_BORDER] == 0 {
                    continue;
                }
                if let Some(e) = refine(pyr, o, layer, r, c, p) {
                    out.push(e);
                }
            }
        }
    }
}

/// Solves the 3×3 system by Cramer's rule, zeros if singular (OpenCV's `Matx::solve`).
fn solve3(h: [[f32; 3]; 3], b: [f32; 3]) -> [f32; 3] {
    let det = |m: [[f32; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(h);
    if d == 0.0 || !d.is_finite() {
        return [0.0; 3];
    }
    let mut x = [0f32; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = h;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *xk = det(m) / d;
    }
    x
}

/// OpenCV's `adjustLocalExtrema`.
fn refine(
    pyr: &Pyramid,
    o: usize,
    layer0: usize,
    r0: usize,
    c0: usize,
    p: &DetectParams,
) -> Option<Extremum> {
    const IMG_SCALE: f32 = 1.0 / 255.0;
    const DERIV: f32 = IMG_SCALE * 0.5;
    const SECOND: f32 = IMG_SCALE;
    const CROSS: f32 = IMG_SCALE * 0.25;
    let layers = p.layers;
    let (mut r, mut c, mut layer) = (r0 as isize, c0 as isize, layer0 as isize);
    let (mut xi, mut xr, mut xc) = (0f32, 0f32, 0f32);
    let mut converged = false;
    let w = pyr.g(o, 0).w as isize;
    let h = pyr.g(o, 0).h as isize;
    let b = IMG_BORDER as isize;
    for _ in 0..MAX_INTERP_STEPS {
        let img = layer as usize;
        let (prv, nxt) = (img - 1, img + 1);
        let at = |m: usize, y: isize, x: isize| pyr.dog_at(o, m, (y * w + x) as usize);
        let d_d = [
            (at(img, r, c + 1) - at(img, r, c - 1)) * DERIV,
            (at(img, r + 1, c) - at(img, r - 1, c)) * DERIV,
            (at(nxt, r, c) - at(prv, r, c)) * DERIV,
        ];
        let v2 = at(img, r, c) * 2.0;
        let dxx = (at(img, r, c + 1) + at(img, r, c - 1) - v2) * SECOND;
        let dyy = (at(img, r + 1, c) + at(img, r - 1, c) - v2) * SECOND;
        let dss = (at(nxt, r, c) + at(prv, r, c) - v2) * SECOND;
        let dxy = (at(img, r + 1, c + 1) - at(img, r + 1, c - 1) - at(img, r - 1, c + 1)
            + at(img, r - 1, c - 1))
            * CROSS;
        let dxs =
            (at(nxt, r, c + 1) - at(nxt, r, c - 1) - at(prv, r, c + 1) + at(prv, r, c - 1)) * CROSS;
        let dys =
            (at(nxt, r + 1, c) - at(nxt, r - 1, c) - at(prv, r + 1, c) + at(prv, r - 1, c)) * CROSS;
        let x = solve3([[dxx, dxy, dxs], [dxy, dyy, dys], [dxs, dys, dss]], d_d);
        xi = -x[2];
        xr = -x[1];
        xc = -x[0];
        if xi.abs() < 0.5 && xr.abs() < 0.5 && xc.abs() < 0.5 {
            converged = true;
            break;
        }
        let big = (i32::MAX / 3) as f32;
        if !(xi.abs() <= big && xr.abs() <= big && xc.abs() <= big) {
            return None;
        }
        c += xc.round_ties_even() as isize;
        r += xr.round_ties_even() as isize;
        layer += xi.round_ties_even() as isize;
        if layer < 1 || layer > layers as isize || c < b || c >= w - b || r < b || r >= h - b {
            return None;
        }
    }
    if !converged {
        return None;
    }
    let img = layer as usize;
    let (prv, nxt) = (img - 1, img + 1);
    let at = |m: usize, y: isize, x: isize| pyr.dog_at(o, m, (y * w + x) as usize);
    let d_d = [
        (at(img, r, c + 1) - at(img, r, c - 1)) * DERIV,
        (at(img, r + 1, c) - at(img, r - 1, c)) * DERIV,
        (at(nxt, r, c) - at(prv, r, c)) * DERIV,
    ];
    let t = d_d[0] * xc + d_d[1] * xr + d_d[2] * xi;
    let contr = at(img, r, c) * IMG_SCALE + t * 0.5;
    if contr.abs() * (layers as f32) < p.contrast_threshold {
        return None;
    }
    let v2 = at(img, r, c) * 2.0;
    let dxx = (at(img, r, c + 1) + at(img, r, c - 1) - v2) * SECOND;
    let dyy = (at(img, r + 1, c) + at(img, r - 1, c) - v2) * SECOND;
    let dxy = (at(img, r + 1, c + 1) - at(img, r + 1, c - 1) - at(img, r - 1, c + 1)
        + at(img, r - 1, c - 1))
        * CROSS;
    let tr = dxx + dyy;
    let det = dxx * dyy - dxy * dxy;
    let e = p.edge_threshold;
    if det <= 0.0 || tr * tr * e >= (e + 1.0) * (e + 1.0) * det {
        return None;
    }
    if !(xc.is_finite() && xr.is_finite() && xi.is_finite() && contr.is_finite()) {
        return None;
    }
    Some(Extremum {
        octave: o,
        layer: layer as usize,
        r: r as usize,
        c: c as usize,
        xc,
        xr,
        xi,
        response: contr.abs(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pre_threshold_is_opencvs() {
        let p = DetectParams {
            layers: 3,
            contrast_threshold: 0.04,
            edge_threshold: 10.0,
        };
        assert_eq!(p.pre_threshold(), 1.0);
    }

    #[test]
    fn solve3_solves_and_handles_singular() {
        let x = solve3(
            [[2.0, 0.0, 0.0], [0.0, 4.0, 1.0], [0.0, 1.0, 3.0]],
            [2.0, 5.0, 4.0],
        );
        assert!(
            (x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6 && (x[2] - 1.0).abs() < 1e-6
        );
        assert_eq!(solve3([[1.0, 2.0, 3.0]; 3], [1.0, 1.0, 1.0]), [0.0; 3]);
    }
}
