//! Patch sampling and the feature channels the trackers correlate: gradient-orientation
//! histograms per cell (HOG-type), mean intensity and two opponent-colour channels.

use image::RgbImage;

/// Number of HOG orientation channels (contrast-sensitive, 20 degrees each).
pub(crate) const HOG_BINS: usize = 18;

/// Floor of a float as an integer (no libm call).
#[inline(always)]
fn ifloor(v: f32) -> i32 {
    let i = v as i32;
    if (i as f32) > v {
        i - 1
    } else {
        i
    }
}

/// One bilinear tap along an axis: the two neighbouring sample indices (borders
/// replicated) and the weight of the second.
#[derive(Clone, Copy)]
struct Tap {
    i0: usize,
    i1: usize,
    a: f32,
}

impl Tap {
    #[inline(always)]
    fn at(v: f32, len: i32) -> Tap {
        let i = ifloor(v);
        Tap {
            i0: i.clamp(0, len - 1) as usize,
            i1: (i + 1).clamp(0, len - 1) as usize,
            a: v - i as f32,
        }
    }
}

/// Bilinear sample of channel-interleaved rows `r0` (top) and `r1` (bottom) at the
/// column taps `cx` (byte offsets of the pixel) and row weight `ay`, values 0..255.
#[inline(always)]
fn bilinear(r0: &[u8], r1: &[u8], cx: &Tap, ay: f32) -> [f32; 3] {
    let (p00, p10) = (&r0[cx.i0..cx.i0 + 3], &r0[cx.i1..cx.i1 + 3]);
    let (p01, p11) = (&r1[cx.i0..cx.i0 + 3], &r1[cx.i1..cx.i1 + 3]);
    let ax = cx.a;
    let mut o = [0.0f32; 3];
    for c in 0..3 {
        let top = p00[c] as f32 + ax * (p10[c] as f32 - p00[c] as f32);
        let bot = p01[c] as f32 + ax * (p11[c] as f32 - p01[c] as f32);
        o[c] = top + ay * (bot - top);
    }
    o
}

/// Samples the region of `src_w` x `src_h` pixels centred on (cx, cy) into an `out_w` x `out_h`
/// RGB patch (values 0..1). Regions beyond the frame replicate the border. When the region is
/// shrunk by more than 1.5x, four bilinear taps per output pixel reduce aliasing.
///
/// The taps' columns and weights are computed once per output column (and their rows once
/// per output row) instead of once per sample.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample_rgb(
    frame: &RgbImage,
    cx: f32,
    cy: f32,
    src_w: f32,
    src_h: f32,
    out_w: usize,
    out_h: usize,
    out: &mut Vec<[f32; 3]>,
) {
    out.clear();
    let (fw, fh) = (frame.width() as i32, frame.height() as i32);
    if fw == 0 || fh == 0 {
        out.resize(out_w * out_h, [0.0; 3]);
        return;
    }
    out.reserve(out_w * out_h);
    let data = frame.as_raw();
    let stride = fw as usize * 3;
    let sx = src_w / out_w as f32;
    let sy = src_h / out_h as f32;
    let x0 = cx - src_w * 0.5 - 0.5;
    let y0 = cy - src_h * 0.5 - 0.5;
    let multi = sx.max(sy) > 1.5;
    const K: f32 = 1.0 / 255.0;
    const K4: f32 = 0.25 / 255.0;
    let (dx, dy) = (sx * 0.25, sy * 0.25);
    // Column taps (byte offsets): [left, right] when multi, else [centre, centre].
    let cols: Vec<[Tap; 2]> = (0..out_w)
        .map(|i| {
            let x = x0 + (i as f32 + 0.5) * sx;
            let t = |v: f32| {
                let mut t = Tap::at(v, fw);
                t.i0 *= 3;
                t.i1 *= 3;
                t
            };
            if multi {
                [t(x - dx), t(x + dx)]
            } else {
                let c = t(x);
                [c, c]
            }
        })
        .collect();
    let row = |r: usize| &data[r * stride..(r + 1) * stride];
    for j in 0..out_h {
        let y = y0 + (j as f32 + 0.5) * sy;
        if multi {
            let (ta, tb) = (Tap::at(y - dy, fh), Tap::at(y + dy, fh));
            let (a0, a1, b0, b1) = (row(ta.i0), row(ta.i1), row(tb.i0), row(tb.i1));
            for [l, r] in &cols {
                let a = bilinear(a0, a1, l, ta.a);
                let b = bilinear(a0, a1, r, ta.a);
                let c = bilinear(b0, b1, l, tb.a);
                let d = bilinear(b0, b1, r, tb.a);
                out.push([
                    K4 * (a[0] + b[0] + c[0] + d[0]),
                    K4 * (a[1] + b[1] + c[1] + d[1]),
                    K4 * (a[2] + b[2] + c[2] + d[2]),
                ]);
            }
        } else {
            let t = Tap::at(y, fh);
            let (r0, r1) = (row(t.i0), row(t.i1));
            for [c, _] in &cols {
                let a = bilinear(r0, r1, c, t.a);
                out.push([K * a[0], K * a[1], K * a[2]]);
            }
        }
    }
}

/// Samples a grey patch (values 0..1), as [`sample_rgb`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample_grey(
    frame: &RgbImage,
    cx: f32,
    cy: f32,
    src_w: f32,
    src_h: f32,
    out_w: usize,
    out_h: usize,
    rgb_tmp: &mut Vec<[f32; 3]>,
    out: &mut Vec<f32>,
) {
    sample_rgb(frame, cx, cy, src_w, src_h, out_w, out_h, rgb_tmp);
    out.clear();
    out.extend(rgb_tmp.iter().map(luma));
}

/// Luma of an RGB triple.
#[inline]
pub(crate) fn luma(p: &[f32; 3]) -> f32 {
    0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2]
}

/// atan2 approximation, max error about 0.005 rad; result in (-pi, pi].
#[inline]
fn fast_atan2(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let ax = x.abs();
    let ay = y.abs();
    if ax < 1e-12 && ay < 1e-12 {
        return 0.0;
    }
    let (a, swap) = if ay > ax {
        (ax / ay, true)
    } else {
        (ay / ax, false)
    };
    let s = a * a;
    let mut r = ((-0.046_496_474 * s + 0.159_314_22) * s - 0.327_622_77) * s * a + a;
    if swap {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

/// Scratch buffers of the HOG computation.
#[derive(Default)]
pub(crate) struct HogScratch {
    hist: Vec<f32>,
    energy: Vec<f32>,
}

/// Contrast-sensitive HOG of a grey image (`w` x `h`, both multiples of `cell`):
/// [`HOG_BINS`] channels of `(w/cell) * (h/cell)` values, written to `out[..HOG_BINS]`.
/// Each cell histogram is normalised by its four 2x2-cell blocks, clipped at 0.2 and averaged.
pub(crate) fn hog(
    grey: &[f32],
    w: usize,
    h: usize,
    cell: usize,
    s: &mut HogScratch,
    out: &mut [Vec<f32>],
) {
    let cw = w / cell;
    let chh = h / cell;
    let nc = cw * chh;
    s.hist.clear();
    s.hist.resize(nc * HOG_BINS, 0.0);
    let bin_scale = HOG_BINS as f32 / (2.0 * std::f32::consts::PI);
    for y in 0..chh * cell {
        let ym = y.saturating_sub(1);
        let yp = (y + 1).min(h - 1);
        let cy = y / cell;
        for x in 0..cw * cell {
            let xm = x.saturating_sub(1);
            let xp = (x + 1).min(w - 1);
            let gx = grey[y * w + xp] - grey[y * w + xm];
            let gy = grey[yp * w + x] - grey[ym * w + x];
            let mag = (gx * gx + gy * gy).sqrt();
            if mag <= 1e-6 {
                continue;
            }
            let mut ang = fast_atan2(gy, gx);
            if ang < 0.0 {
                ang += 2.0 * std::f32::consts::PI;
            }
            let pos = ang * bin_scale - 0.5;
            let pf = ifloor(pos);
            let frac = pos - pf as f32;
            let b0 = if pf < 0 {
                HOG_BINS - 1
            } else {
                (pf as usize).min(HOG_BINS - 1)
            };
            let b1 = if b0 + 1 == HOG_BINS { 0 } else { b0 + 1 };
            let base = (cy * cw + x / cell) * HOG_BINS;
            s.hist[base + b0] += mag * (1.0 - frac);
            s.hist[base + b1] += mag * frac;
        }
    }
    s.energy.clear();
    s.energy.resize(nc, 0.0);
    let half = HOG_BINS / 2;
    for c in 0..nc {
        let hb = &s.hist[c * HOG_BINS..(c + 1) * HOG_BINS];
        let mut e = 0.0;
        for o in 0..half {
            let v = hb[o] + hb[o + half];
            e += v * v;
        }
        s.energy[c] = e;
    }
    for o in out.iter_mut().take(HOG_BINS) {
        o.clear();
        o.resize(nc, 0.0);
    }
    let clampx = |v: isize| v.clamp(0, cw as isize - 1) as usize;
    let clampy = |v: isize| v.clamp(0, chh as isize - 1) as usize;
    for cy in 0..chh {
        for cx in 0..cw {
            let mut norms = [0.0f32; 4];
            let mut k = 0;
            for dy in [-1isize, 0] {
                for dx in [-1isize, 0] {
                    let mut e = 0.0;
                    for (ey, ex) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let yy = clampy(cy as isize + dy + ey);
                        let xx = clampx(cx as isize + dx + ex);
                        e += s.energy[yy * cw + xx];
                    }
                    norms[k] = 1.0 / (e + 1e-8).sqrt();
                    k += 1;
                }
            }
            let c = cy * cw + cx;
            let hb = &s.hist[c * HOG_BINS..(c + 1) * HOG_BINS];
            for (o, &v) in hb.iter().enumerate() {
                let mut acc = 0.0;
                for n in norms {
                    acc += (v * n).min(0.2);
                }
                out[o][c] = 0.5 * acc;
            }
        }
    }
}

/// Which channels to compute.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeatureSet {
    /// 18 HOG orientation channels.
    pub hog: bool,
    /// Mean intensity per cell.
    pub grey: bool,
    /// Two opponent-colour channels per cell (R-G, (R+G)/2-B).
    pub colour: bool,
}

impl Default for FeatureSet {
    fn default() -> Self {
        FeatureSet {
            hog: true,
            grey: true,
            colour: true,
        }
    }
}

impl FeatureSet {
    /// Number of channels.
    pub fn channels(&self) -> usize {
        (if self.hog { HOG_BINS } else { 0 })
            + usize::from(self.grey)
            + if self.colour { 2 } else { 0 }
    }
}

/// Scratch of [`extract`].
#[derive(Default)]
pub(crate) struct FeatScratch {
    grey: Vec<f32>,
    hog: HogScratch,
}

/// Computes the feature channels of an RGB patch `w` x `h` (multiples of `cell`) into `out`
/// (`set.channels()` vectors of `(w/cell)*(h/cell)`), each multiplied by `window`.
/// Intensity and colour channels have the patch mean removed, so a constant patch gives zeros.
#[allow(clippy::too_many_arguments)]
pub(crate) fn extract(
    rgb: &[[f32; 3]],
    w: usize,
    h: usize,
    cell: usize,
    set: FeatureSet,
    window: &[f32],
    s: &mut FeatScratch,
    out: &mut Vec<Vec<f32>>,
) {
    let cw = w / cell;
    let chh = h / cell;
    let nc = cw * chh;
    out.resize_with(set.channels(), Vec::new);
    s.grey.clear();
    s.grey.extend(rgb.iter().map(luma));
    let mut k = 0;
    if set.hog {
        hog(&s.grey, w, h, cell, &mut s.hog, &mut out[..HOG_BINS]);
        k = HOG_BINS;
    }
    if set.grey || set.colour {
        // per-cell means
        let mut g = vec![0.0f32; nc];
        let mut c1 = vec![0.0f32; nc];
        let mut c2 = vec![0.0f32; nc];
        for y in 0..chh * cell {
            let cy = y / cell;
            for x in 0..cw * cell {
                let p = &rgb[y * w + x];
                let c = cy * cw + x / cell;
                g[c] += s.grey[y * w + x];
                c1[c] += p[0] - p[1];
                c2[c] += 0.5 * (p[0] + p[1]) - p[2];
            }
        }
        let inv = 1.0 / (cell * cell) as f32;
        let mut chans: Vec<Vec<f32>> = Vec::new();
        if set.grey {
            chans.push(g);
        }
        if set.colour {
            chans.push(c1);
            chans.push(c2);
        }
        for ch in chans {
            let mean = ch.iter().sum::<f32>() * inv / nc as f32;
            let o = &mut out[k];
            o.clear();
            o.extend(ch.iter().map(|v| v * inv - mean));
            k += 1;
        }
    }
    for o in out.iter_mut() {
        for (v, &wv) in o.iter_mut().zip(window) {
            *v *= wv;
        }
    }
}

/// A 2-D Hann window of `w` x `h`.
pub(crate) fn hann2(w: usize, h: usize) -> Vec<f32> {
    let hw = hann1(w);
    let hh = hann1(h);
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            out.push(hh[y] * hw[x]);
        }
    }
    out
}

/// A 1-D Hann window of `n` (periodic-free, endpoints near zero but not zero).
pub(crate) fn hann1(n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let t = (i as f32 + 0.5) / n as f32;
            0.5 - 0.5 * (2.0 * std::f32::consts::PI * t).cos()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atan2_approximation_is_close() {
        for i in 0..64 {
            let a = i as f32 * 0.1 - 3.1;
            let (y, x) = (a.sin() * 2.0, a.cos() * 2.0);
            assert!((fast_atan2(y, x) - y.atan2(x)).abs() < 0.01, "{a}");
        }
    }

    #[test]
    fn hog_of_vertical_edge_peaks_in_horizontal_gradient_bins() {
        let (w, h) = (16, 16);
        let grey: Vec<f32> = (0..w * h)
            .map(|i| if i % w >= 8 { 1.0 } else { 0.0 })
            .collect();
        let mut s = HogScratch::default();
        let mut out = vec![Vec::new(); HOG_BINS];
        hog(&grey, w, h, 4, &mut s, &mut out);
        // cell (1, 1) and (2, 1) border the edge; gradient points along +x (angle 0): bins 0 and 17
        let c = 4 + 1;
        let best = (0..HOG_BINS)
            .max_by(|&a, &b| out[a][c].total_cmp(&out[b][c]))
            .unwrap();
        assert!(best == 0 || best == HOG_BINS - 1, "best bin {best}");
    }
}
