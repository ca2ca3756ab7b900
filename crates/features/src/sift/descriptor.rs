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
    // Pass 1: the samples inside the rotated grid (and the image), their gradients,
    // window arguments and grid coordinates. Written by index with branch-free
    // compaction (a sample outside the grid is overwritten by the next one).
    let mut n = 0usize;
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
        if j1 < j0 {
            continue;
        }
        prefetch_row(img, r + 3, px + j0 - 1, px + j1 + 1);
        sc.ensure_len(n + (j1 - j0 + 1) as usize);
        let (c0, c1) = ((px + j0) as usize, (px + j1) as usize);
        let (up, mid, dn) = (&up[c0..=c1], &mid[c0 - 1..=c1 + 1], &dn[c0..=c1]);
        let len = c1 - c0 + 1;
        let end = n + len;
        let (sdx, sdy) = (&mut sc.dx[..end], &mut sc.dy[..end]);
        let (swarg, sa, sb) = (&mut sc.warg[..end], &mut sc.a[..end], &mut sc.b[..end]);
        for t in 0..len {
            let fj = (j0 + t as i64) as f32;
            let c_rot = fj * cos_t - fi * sin_t;
            let r_rot = fj * sin_t + fi * cos_t;
            let rbin = r_rot + half;
            let cbin = c_rot + half;
            let inside = rbin > -1.0 && rbin < D as f32 && cbin > -1.0 && cbin < D as f32;
            // n ≤ end - len + t < end, so these writes are in bounds.
            let k = n.min(end - 1);
            sdx[k] = mid[t + 2] - mid[t];
            sdy[k] = up[t] - dn[t];
            swarg[k] = (c_rot * c_rot + r_rot * r_rot) * exp_scale;
            sa[k] = rbin;
            sb[k] = cbin;
            n += usize::from(inside);
        }
    }
    // Pass 2 (vectorised): orientations and weighted magnitudes.
    sc.finish_n(n);
    // Pass 3a (vectorised): histogram cells and interpolation fractions.
    let n = n.min(sc.ori.len()).min(sc.wmag.len());
    if sc.idx.len() < n {
        sc.idx.resize(n, 0);
    }
    bins(
        ori,
        bins_per_deg,
        &mut sc.a[..n],
        &mut sc.b[..n],
        &mut sc.ori[..n],
        &mut sc.wmag[..n],
        &mut sc.idx[..n],
    );
    // Pass 3b: tri-linear accumulation.
    let mut hist = [0f32; HIST_LEN];
    for k in 0..n {
        spread(
            &mut hist,
            sc.idx[k] as usize,
            sc.a[k],
            sc.b[k],
            sc.ori[k],
            sc.wmag[k],
        );
    }
    finish(&hist, out);
}

/// Hints the CPU to fetch columns `c0..=c1` of row `r` of `img` (if inside) into cache.
#[inline(always)]
fn prefetch_row(img: &Plane, r: i64, c0: i64, c1: i64) {
    #[cfg(target_arch = "x86_64")]
    {
        if r < 0 || r >= img.h as i64 || img.w == 0 {
            return;
        }
        let row = img.row(r as usize);
        let last = row.len() - 1;
        let (c0, c1) = (
            c0.clamp(0, last as i64) as usize,
            c1.clamp(0, last as i64) as usize,
        );
        let mut c = c0;
        while c <= c1 {
            // SAFETY: `_mm_prefetch` is a hint that never faults; SSE is part of the
            // x86_64 baseline, and the address is inside `row`.
            unsafe {
                std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                    row.as_ptr().add(c).cast::<i8>(),
                );
            }
            c += 16;
        }
        // The last cache line of the range.
        // SAFETY: as above.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                row.as_ptr().add(c1).cast::<i8>(),
            );
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (img, r, c0, c1);
    }
}

#[inline(always)]
fn bins_impl(
    ori: f32,
    bins_per_deg: f32,
    a: &mut [f32],
    b: &mut [f32],
    o: &mut [f32],
    m: &mut [f32],
    idx: &mut [u32],
) {
    // Exact floor for |v| < 2²² in float arithmetic (round to nearest even, then step
    // down where that rounded up), so that the loop vectorises.
    #[inline(always)]
    fn floor(v: f32) -> f32 {
        const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23
        let t = (v + MAGIC) - MAGIC;
        if t > v {
            t - 1.0
        } else {
            t
        }
    }
    let n = a
        .len()
        .min(b.len())
        .min(o.len())
        .min(m.len())
        .min(idx.len());
    let (a, b, o, m, idx) = (
        &mut a[..n],
        &mut b[..n],
        &mut o[..n],
        &mut m[..n],
        &mut idx[..n],
    );
    let (df, nbf) = (D as f32, NB as f32);
    for k in 0..n {
        let rbin = a[k];
        let cbin = b[k];
        let obin = (o[k] - ori) * bins_per_deg;
        let r0 = floor(rbin);
        let c0 = floor(cbin);
        let o0f = floor(obin);
        a[k] = rbin - r0;
        b[k] = cbin - c0;
        o[k] = obin - o0f;
        let mut o0 = o0f;
        o0 = if o0 < 0.0 { o0 + nbf } else { o0 };
        o0 = if o0 >= nbf { o0 - nbf } else { o0 };
        // Non-short-circuit tests (vectorise); NaN fails them all.
        let ok = (r0 >= -1.0) & (r0 < df) & (c0 >= -1.0) & (c0 < df) & (o0 >= 0.0) & (o0 < nbf);
        // Small integers, exact in f32.
        let i = ((r0 + 1.0) * (df + 2.0) + c0 + 1.0) * (nbf + 2.0) + o0;
        // A sample outside the grid adds zero at cell 0 (never happens for samples
        // that passed the grid test; kept so that nothing can index out of bounds).
        let i = if ok { i } else { 0.0 };
        // SAFETY: `i` is a finite integer in 0..HIST_LEN (checked just above).
        idx[k] = unsafe { i.to_int_unchecked::<u32>() };
        m[k] = if ok { m[k] } else { 0.0 };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn bins_avx2(
    ori: f32,
    bins_per_deg: f32,
    a: &mut [f32],
    b: &mut [f32],
    o: &mut [f32],
    m: &mut [f32],
    idx: &mut [u32],
) {
    bins_impl(ori, bins_per_deg, a, b, o, m, idx)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
unsafe fn bins_avx512(
    ori: f32,
    bins_per_deg: f32,
    a: &mut [f32],
    b: &mut [f32],
    o: &mut [f32],
    m: &mut [f32],
    idx: &mut [u32],
) {
    bins_impl(ori, bins_per_deg, a, b, o, m, idx)
}

/// For each sample, replaces the grid coordinates `a`, `b` and the orientation `o`
/// (degrees) by their fractional parts in histogram bins, writes the cell index of the
/// lower corner into `idx`, and zeroes `m` where the cell is outside the grid.
fn bins(
    ori: f32,
    bins_per_deg: f32,
    a: &mut [f32],
    b: &mut [f32],
    o: &mut [f32],
    m: &mut [f32],
    idx: &mut [u32],
) {
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx512() {
        // SAFETY: AVX-512 F/VL/BW/DQ, AVX2 and FMA are available (checked at run time).
        unsafe { bins_avx512(ori, bins_per_deg, a, b, o, m, idx) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx2_fma() {
        // SAFETY: AVX2 and FMA are available (checked at run time).
        unsafe { bins_avx2(ori, bins_per_deg, a, b, o, m, idx) };
        return;
    }
    bins_impl(ori, bins_per_deg, a, b, o, m, idx)
}

/// Adds one sample with fractions `rb`, `cb`, `ob` and weight `mag` to the eight
/// histogram entries around cell `idx`.
#[inline(always)]
fn spread(hist: &mut [f32; HIST_LEN], idx: usize, rb: f32, cb: f32, ob: f32, mag: f32) {
    let row = (D + 2) * (NB + 2);
    let col = NB + 2;
    if idx + row + col + 1 >= HIST_LEN {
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
    hist[idx] += v_rco000;
    hist[idx + 1] += v_rco001;
    hist[idx + col] += v_rco010;
    hist[idx + col + 1] += v_rco011;
    hist[idx + row] += v_rco100;
    hist[idx + row + 1] += v_rco101;
    hist[idx + row + col] += v_rco110;
    hist[idx + row + col + 1] += v_rco111;
}

/// Tri-linear accumulation of one sample into the padded histogram (the scalar
/// reference of [`bins`] + [`spread`]).
#[cfg(test)]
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
    fn vectorised_binning_equals_scalar_accumulation() {
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut o = Vec::new();
        let mut m = Vec::new();
        let edge = f32::from_bits(4.0f32.to_bits() - 1);
        for k in 0..500 {
            let t = k as f32;
            a.push(-0.999 + (t * 0.618_034).fract() * 4.998);
            b.push(-0.999 + (t * 0.414_213_5).fract() * 4.998);
            o.push((t * 7.31) % 360.0);
            m.push(0.5 + (t * 0.1).sin().abs());
        }
        a.extend([edge, -0.999_999, edge]);
        b.extend([edge, edge, -0.999_999]);
        o.extend([359.999_98, 0.0, 360.0]);
        m.extend([1.0, 2.0, 3.0]);
        for ori in [0.0f32, 13.7, 200.0, 359.99] {
            let bpd = NB as f32 / 360.0;
            let mut want = [0f32; HIST_LEN];
            for k in 0..a.len() {
                accumulate(&mut want, a[k], b[k], (o[k] - ori) * bpd, m[k]);
            }
            let (mut a2, mut b2, mut o2, mut m2) = (a.clone(), b.clone(), o.clone(), m.clone());
            let mut idx = vec![0u32; a.len()];
            bins(ori, bpd, &mut a2, &mut b2, &mut o2, &mut m2, &mut idx);
            let mut got = [0f32; HIST_LEN];
            for k in 0..a.len() {
                spread(&mut got, idx[k] as usize, a2[k], b2[k], o2[k], m2[k]);
            }
            assert_eq!(want, got, "ori {ori}");
        }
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
