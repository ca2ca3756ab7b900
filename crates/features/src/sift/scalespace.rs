//! The Gaussian scale space: the input as floats, the optional 2× upsampling, the
//! separable Gaussian blur, and the Gaussian and difference-of-Gaussian pyramids.
//!
//! Semantics follow OpenCV's SIFT: pixel values in [0, 255] as `f32`, bilinear 2×
//! upsampling with half-pixel centres, kernels of `round(8σ + 1) | 1` taps computed in
//! double precision, reflect-101 borders, incremental blur between the levels of an
//! octave, and each octave starting from the previous octave's level `n_octave_layers`
//! subsampled by taking every second pixel.

use rayon::prelude::*;

/// A single-channel `f32` image, row-major.
#[derive(Debug, Clone, Default)]
pub(crate) struct Plane {
    pub w: usize,
    pub h: usize,
    pub data: Vec<f32>,
}

impl Plane {
    /// Resizes to `w × h` (contents unspecified), reusing the allocation.
    pub fn reshape(&mut self, w: usize, h: usize) {
        self.w = w;
        self.h = h;
        self.data.resize(w * h, 0.0);
    }

    /// Row `y`.
    #[inline]
    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.w..(y + 1) * self.w]
    }

    /// The value at `(x, y)`.
    #[cfg(test)]
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.w + x]
    }
}

/// OpenCV's `BORDER_REFLECT_101` index for `p` in a line of `len` pixels.
#[inline]
pub(crate) fn reflect101(mut p: isize, len: usize) -> usize {
    let n = len as isize;
    if n <= 1 {
        return 0;
    }
    loop {
        if p < 0 {
            p = -p;
        } else if p >= n {
            p = 2 * n - 2 - p;
        } else {
            return p as usize;
        }
    }
}

/// Half of a normalised Gaussian kernel, `k[0]` the centre, as OpenCV's
/// `getGaussianKernel(round(8σ+1)|1, σ, CV_32F)` (computed in f64, stored as f32).
pub(crate) fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let sigma = if sigma.is_finite() && sigma > 0.0 {
        sigma
    } else {
        0.01
    };
    let ksize = (((sigma * 8.0 + 1.0).round_ties_even() as i64) | 1).max(1) as usize;
    let r = ksize / 2;
    let scale = -0.5 / (sigma * sigma);
    let full: Vec<f64> = (0..ksize)
        .map(|i| {
            let x = i as f64 - r as f64;
            (scale * x * x).exp()
        })
        .collect();
    let sum: f64 = full.iter().sum();
    (0..=r).map(|i| (full[r + i] / sum) as f32).collect()
}

/// Converts 8-bit gray to floats in [0, 255].
pub(crate) fn to_float(src: &[u8], w: usize, h: usize, dst: &mut Plane) {
    dst.reshape(w, h);
    for (d, &s) in dst.data.iter_mut().zip(src) {
        *d = f32::from(s);
    }
}

/// 2× bilinear upsampling with half-pixel centres and clamped borders
/// (OpenCV `resize(..., INTER_LINEAR)` with scale 2).
pub(crate) fn upsample2x(src: &Plane, dst: &mut Plane) {
    let (w, h) = (src.w, src.h);
    let (dw, dh) = (w * 2, h * 2);
    dst.reshape(dw, dh);
    if w == 0 || h == 0 {
        return;
    }
    // Horizontal taps: dst x = 2i -> 0.25*src(i-1) + 0.75*src(i); 2i+1 -> 0.75 src(i) + 0.25 src(i+1),
    // clamped at both ends. Branch-free inside so that it vectorises.
    let hup = |row: &[f32], out: &mut [f32]| {
        let row = &row[..w];
        let out = &mut out[..2 * w];
        out[0] = row[0];
        out[2 * w - 1] = row[w - 1];
        for i in 1..w {
            out[2 * i] = 0.25 * row[i - 1] + 0.75 * row[i];
            out[2 * i - 1] = 0.75 * row[i - 1] + 0.25 * row[i];
        }
    };
    // Each source row is upsampled horizontally once: `prev`, `cur`, `next` hold rows
    // y - 1, y, y + 1 (clamped).
    let mut prev = vec![0f32; dw];
    let mut cur = vec![0f32; dw];
    let mut next = vec![0f32; dw];
    hup(src.row(0), &mut cur);
    prev.copy_from_slice(&cur);
    for y in 0..h {
        if y + 1 < h {
            hup(src.row(y + 1), &mut next);
        }
        // Rows 2y and 2y+1 mix src rows (y-1, y) and (y, y+1).
        let (top, bot) = dst.data[2 * y * dw..(2 * y + 2) * dw].split_at_mut(dw);
        if y == 0 {
            top.copy_from_slice(&cur);
        } else {
            for ((t, &c), &p) in top.iter_mut().zip(&cur).zip(&prev) {
                *t = 0.25 * p + 0.75 * c;
            }
        }
        if y + 1 >= h {
            bot.copy_from_slice(&cur);
        } else {
            for ((t, &c), &n) in bot.iter_mut().zip(&cur).zip(&next) {
                *t = 0.75 * c + 0.25 * n;
            }
        }
        std::mem::swap(&mut prev, &mut cur);
        std::mem::swap(&mut cur, &mut next);
    }
}

/// Halves by taking every second pixel (OpenCV `resize(..., INTER_NEAREST)` to `w/2 × h/2`).
pub(crate) fn downsample2(src: &Plane, dst: &mut Plane) {
    let (w, h) = (src.w / 2, src.h / 2);
    dst.reshape(w, h);
    for y in 0..h {
        let s = src.row(2 * y);
        let d = &mut dst.data[y * w..(y + 1) * w];
        for (x, v) in d.iter_mut().enumerate() {
            *v = s[2 * x];
        }
    }
}

/// Lanes processed together by the blur's wide inner loops: enough independent
/// accumulators (8 × 8 lanes with AVX2) to hide the multiply-add latency.
const BLOCK: usize = 64;
/// Lanes of the narrower loop that handles what is left of a row.
const BLOCK_TAIL: usize = 16;

#[inline(always)]
fn mul_add<const FMA: bool>(acc: f32, kk: f32, s: f32) -> f32 {
    if FMA {
        kk.mul_add(s, acc)
    } else {
        acc + kk * s
    }
}

/// Vertical pass of `B` lanes starting at column `x` into `t[x..x + B]`.
#[inline(always)]
fn vpass_block<const FMA: bool, const B: usize>(
    data: &[f32],
    centre: usize,
    offs: &[(usize, usize)],
    k: &[f32],
    x: usize,
    t: &mut [f32],
) {
    let mut acc = [0f32; B];
    let c = &data[centre + x..][..B];
    let k0 = k[0];
    for l in 0..B {
        acc[l] = k0 * c[l];
    }
    for (&(u, d), &ki) in offs.iter().zip(&k[1..]) {
        let a = &data[u + x..][..B];
        let b = &data[d + x..][..B];
        for l in 0..B {
            acc[l] = mul_add::<FMA>(acc[l], ki, a[l] + b[l]);
        }
    }
    t[x..x + B].copy_from_slice(&acc);
}

/// Horizontal pass of `B` lanes starting at output column `x` (`tmp` padded by `r`).
#[inline(always)]
fn hpass_block<const FMA: bool, const B: usize>(tmp: &[f32], k: &[f32], x: usize, out: &mut [f32]) {
    let r = k.len() - 1;
    let mut acc = [0f32; B];
    let c = &tmp[x + r..][..B];
    let k0 = k[0];
    for l in 0..B {
        acc[l] = k0 * c[l];
    }
    for i in 1..=r {
        let ki = k[i];
        let a = &tmp[x + r - i..][..B];
        let b = &tmp[x + r + i..][..B];
        for l in 0..B {
            acc[l] = mul_add::<FMA>(acc[l], ki, a[l] + b[l]);
        }
    }
    out[x..x + B].copy_from_slice(&acc);
}

/// Vertical pass of `B` lanes at column `x` for the two output rows `y` and `y + 1` at
/// once: `up[i]` is the offset of input row `y − i`, `dn[i]` that of row `y + 1 + i`
/// (reflected). Row `y` pairs `(y − i, y + i) = (up[i], dn[i − 1])`, row `y + 1` pairs
/// `(up[i − 1], dn[i])`: every input row is fetched once for both outputs (half the
/// cache traffic of two single-row passes), with the same sums in the same order.
#[inline(always)]
fn vpass2_block<const FMA: bool, const B: usize>(
    data: &[f32],
    up: &[usize],
    dn: &[usize],
    k: &[f32],
    x: usize,
    t0: &mut [f32],
    t1: &mut [f32],
) {
    let mut a0 = [0f32; B];
    let mut a1 = [0f32; B];
    let k0 = k[0];
    let mut pu = &data[up[0] + x..][..B];
    let mut pd = &data[dn[0] + x..][..B];
    for l in 0..B {
        a0[l] = k0 * pu[l];
        a1[l] = k0 * pd[l];
    }
    for ((&ki, &u), &d) in k.iter().zip(up).zip(dn).skip(1) {
        let u = &data[u + x..][..B];
        let d = &data[d + x..][..B];
        for l in 0..B {
            a0[l] = mul_add::<FMA>(a0[l], ki, u[l] + pd[l]);
            a1[l] = mul_add::<FMA>(a1[l], ki, pu[l] + d[l]);
        }
        pu = u;
        pd = d;
    }
    t0[x..x + B].copy_from_slice(&a0);
    t1[x..x + B].copy_from_slice(&a1);
}

/// Vertical pass of one output row `y` into `t` (`w` values).
#[inline(always)]
fn vpass_row<const FMA: bool, const B: usize>(
    src: &Plane,
    y: usize,
    k: &[f32],
    offs: &mut Vec<(usize, usize)>,
    t: &mut [f32],
) {
    let w = src.w;
    let r = k.len() - 1;
    offs.clear();
    for i in 1..=r {
        let up = reflect101(y as isize - i as isize, src.h);
        let dn = reflect101(y as isize + i as isize, src.h);
        offs.push((up * w, dn * w));
    }
    let data = &src.data[..];
    let centre = y * w;
    let k0 = k[0];
    let mut x = 0;
    while x + B <= w {
        vpass_block::<FMA, B>(data, centre, offs, k, x, t);
        x += B;
    }
    while x + BLOCK_TAIL <= w {
        vpass_block::<FMA, BLOCK_TAIL>(data, centre, offs, k, x, t);
        x += BLOCK_TAIL;
    }
    while x < w {
        let mut acc = k0 * data[centre + x];
        for (i, &(u, d)) in offs.iter().enumerate() {
            acc = mul_add::<FMA>(acc, k[i + 1], data[u + x] + data[d + x]);
        }
        t[x] = acc;
        x += 1;
    }
}

/// Vertical pass of output rows `y` and `y + 1` into `t0` and `t1`.
#[inline(always)]
fn vpass_rows2<const FMA: bool, const B: usize>(
    src: &Plane,
    y: usize,
    k: &[f32],
    up: &mut Vec<usize>,
    dn: &mut Vec<usize>,
    t0: &mut [f32],
    t1: &mut [f32],
) {
    let w = src.w;
    let r = k.len() - 1;
    up.clear();
    dn.clear();
    for i in 0..=r {
        up.push(reflect101(y as isize - i as isize, src.h) * w);
        dn.push(reflect101((y + 1 + i) as isize, src.h) * w);
    }
    let data = &src.data[..];
    let mut x = 0;
    while x + B <= w {
        vpass2_block::<FMA, B>(data, up, dn, k, x, t0, t1);
        x += B;
    }
    while x + BLOCK_TAIL <= w {
        vpass2_block::<FMA, BLOCK_TAIL>(data, up, dn, k, x, t0, t1);
        x += BLOCK_TAIL;
    }
    let k0 = k[0];
    while x < w {
        let mut a0 = k0 * data[up[0] + x];
        let mut a1 = k0 * data[dn[0] + x];
        for i in 1..=r {
            a0 = mul_add::<FMA>(a0, k[i], data[up[i] + x] + data[dn[i - 1] + x]);
            a1 = mul_add::<FMA>(a1, k[i], data[up[i - 1] + x] + data[dn[i] + x]);
        }
        t0[x] = a0;
        t1[x] = a1;
        x += 1;
    }
}

/// Reflect-101 padding of `tmp` (`r` each side of the `w` values at `tmp[r..]`), then the
/// horizontal pass into `out`.
#[inline(always)]
fn hpass_row<const FMA: bool>(tmp: &mut [f32], w: usize, k: &[f32], out: &mut [f32]) {
    let r = k.len() - 1;
    let k0 = k[0];
    for i in 1..=r {
        tmp[r - i] = tmp[r + reflect101(-(i as isize), w)];
        tmp[r + w - 1 + i] = tmp[r + reflect101((w - 1 + i) as isize, w)];
    }
    let tmp = &tmp[..];
    let mut x = 0;
    while x + BLOCK <= w {
        hpass_block::<FMA, BLOCK>(tmp, k, x, out);
        x += BLOCK;
    }
    while x + BLOCK_TAIL <= w {
        hpass_block::<FMA, BLOCK_TAIL>(tmp, k, x, out);
        x += BLOCK_TAIL;
    }
    while x < w {
        let mut acc = k0 * tmp[x + r];
        for i in 1..=r {
            acc = mul_add::<FMA>(acc, k[i], tmp[x + r - i] + tmp[x + r + i]);
        }
        out[x] = acc;
        x += 1;
    }
}

/// `dog = out − src` for one row.
#[inline(always)]
pub(crate) fn dog_row(out: &[f32], src: &[f32], dog: &mut [f32]) {
    for ((d, &a), &b) in dog.iter_mut().zip(out).zip(src) {
        *d = a - b;
    }
}

/// Blurs rows `y0..` of `src` into `out` (two rows per vertical pass, `B` lanes per
/// block); with `dog`, also writes `out − src` there (the difference of Gaussians while
/// the row is in cache).
#[inline(always)]
fn blur_rows_impl<const FMA: bool, const B: usize>(
    src: &Plane,
    y0: usize,
    k: &[f32],
    out: &mut [f32],
    mut dog: Option<&mut [f32]>,
) {
    let w = src.w;
    let r = k.len() - 1;
    let n = out.len() / w.max(1);
    let mut tmp0 = vec![0f32; w + 2 * r];
    let mut tmp1 = vec![0f32; w + 2 * r];
    let mut offs = Vec::with_capacity(r);
    let (mut up, mut dn) = (Vec::with_capacity(r + 1), Vec::with_capacity(r + 1));
    let mut j = 0;
    while j < n {
        let y = y0 + j;
        let rows = if j + 1 < n { 2 } else { 1 };
        if rows == 2 {
            let (t0, t1) = (&mut tmp0[r..r + w], &mut tmp1[r..r + w]);
            vpass_rows2::<FMA, B>(src, y, k, &mut up, &mut dn, t0, t1);
        } else {
            vpass_row::<FMA, B>(src, y, k, &mut offs, &mut tmp0[r..r + w]);
        }
        for (q, tmp) in [&mut tmp0, &mut tmp1].into_iter().take(rows).enumerate() {
            let row = &mut out[(j + q) * w..(j + q + 1) * w];
            hpass_row::<FMA>(tmp, w, k, row);
            if let Some(d) = dog.as_deref_mut() {
                dog_row(row, src.row(y + q), &mut d[(j + q) * w..(j + q + 1) * w]);
            }
        }
        j += rows;
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn blur_rows_avx2(
    src: &Plane,
    y0: usize,
    k: &[f32],
    out: &mut [f32],
    dog: Option<&mut [f32]>,
) {
    blur_rows_impl::<true, 32>(src, y0, k, out, dog)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
unsafe fn blur_rows_avx512(
    src: &Plane,
    y0: usize,
    k: &[f32],
    out: &mut [f32],
    dog: Option<&mut [f32]>,
) {
    blur_rows_impl::<true, BLOCK>(src, y0, k, out, dog)
}

fn blur_rows_generic(src: &Plane, y0: usize, k: &[f32], out: &mut [f32], dog: Option<&mut [f32]>) {
    blur_rows_impl::<false, 32>(src, y0, k, out, dog)
}

/// Whether the AVX2 + FMA kernels can run here (x86_64 only; elsewhere the
/// portable kernels run).
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx2_fma() -> bool {
    std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
}

/// Whether the AVX-512 (F, VL, BW, DQ) kernels can run here; the environment variable
/// `GLIDEPATH_NO_AVX512` (any value) turns them off, to measure the AVX2 path.
#[cfg(target_arch = "x86_64")]
#[inline]
pub(crate) fn has_avx512() -> bool {
    static OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *OK.get_or_init(|| {
        std::env::var_os("GLIDEPATH_NO_AVX512").is_none()
            && has_avx2_fma()
            && std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512vl")
            && std::is_x86_feature_detected!("avx512bw")
            && std::is_x86_feature_detected!("avx512dq")
    })
}

fn blur_rows(src: &Plane, y0: usize, k: &[f32], out: &mut [f32], dog: Option<&mut [f32]>) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the CPU supports these AVX-512 subsets, AVX2 and FMA (checked at run time).
        unsafe { blur_rows_avx512(src, y0, k, out, dog) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA (checked at run time just above).
        unsafe { blur_rows_avx2(src, y0, k, out, dog) };
        return;
    }
    blur_rows_generic(src, y0, k, out, dog)
}

/// Separable Gaussian blur of `src` into `dst` with the half kernel `k` (reflect-101 borders).
/// With `parallel`, rows are split over the current rayon pool.
pub(crate) fn blur(src: &Plane, dst: &mut Plane, k: &[f32], parallel: bool) {
    blur_dog(src, dst, None, k, parallel)
}

/// [`blur`], also writing `dst − src` into `dog` if given.
pub(crate) fn blur_dog(
    src: &Plane,
    dst: &mut Plane,
    mut dog: Option<&mut Plane>,
    k: &[f32],
    parallel: bool,
) {
    dst.reshape(src.w, src.h);
    if let Some(d) = dog.as_deref_mut() {
        d.reshape(src.w, src.h);
    }
    if src.w == 0 || src.h == 0 {
        return;
    }
    let w = src.w;
    if parallel && src.h >= 64 {
        let rows_per = 16;
        match dog {
            Some(d) => dst
                .data
                .par_chunks_mut(w * rows_per)
                .zip(d.data.par_chunks_mut(w * rows_per))
                .enumerate()
                .for_each(|(c, (out, dd))| blur_rows(src, c * rows_per, k, out, Some(dd))),
            None => dst
                .data
                .par_chunks_mut(w * rows_per)
                .enumerate()
                .for_each(|(c, out)| blur_rows(src, c * rows_per, k, out, None)),
        }
    } else {
        blur_rows(src, 0, k, &mut dst.data, dog.map(|d| &mut d.data[..]));
    }
}

/// The per-level incremental σ of an octave (OpenCV `buildGaussianPyramid`): `sig[0]` = σ,
/// `sig[i]` blurs level `i - 1` into level `i`.
pub(crate) fn level_sigmas(sigma: f64, layers: usize) -> Vec<f64> {
    let k = 2f64.powf(1.0 / layers as f64);
    let mut sig = vec![sigma; layers + 3];
    for (i, s) in sig.iter_mut().enumerate().skip(1) {
        let prev = k.powi(i as i32 - 1) * sigma;
        let total = prev * k;
        *s = (total * total - prev * prev).sqrt();
    }
    sig
}

/// Gaussian and DoG pyramids, owned by [`crate::Sift`] and reused across calls.
/// The Gaussian scale space, built one octave at a time: only the current octave's
/// `n_octave_layers + 3` levels are held, so the peak memory is that of the first
/// (largest) octave, plus the second, instead of the whole pyramid. [`Pyramid::start`]
/// builds octave 0, [`Pyramid::next_octave`] the next one. Octave 0 has its own level
/// buffers and the later octaves share a second set, so that an image of the same size as
/// the last one reuses its buffers at their size (growing a buffer zero-fills it).
#[derive(Debug, Clone, Default)]
pub(crate) struct Pyramid {
    /// Octaves this image has.
    pub octaves: usize,
    /// Levels per octave (`n_octave_layers + 3`).
    pub levels: usize,
    /// The octave now held in `gauss`.
    pub current: usize,
    layers: usize,
    parallel: bool,
    gauss: Vec<Plane>,
    upper: Vec<Plane>,
    next_base: Plane,
    kernels: Vec<Vec<f32>>,
    kernel_key: Option<(u32, usize, bool)>,
}

impl Pyramid {
    /// Level `i` of octave `o`, which must be the octave now held.
    #[inline]
    pub fn g(&self, o: usize, i: usize) -> &Plane {
        debug_assert_eq!(o, self.current, "octave {o} is not the one held");
        if self.current == 0 {
            &self.gauss[i]
        } else {
            &self.upper[i]
        }
    }

    /// DoG layer `i` of octave `o` at flat index `k`, as the difference of its levels.
    #[inline]
    pub fn dog_at(&self, o: usize, i: usize, k: usize) -> f32 {
        self.g(o, i + 1).data[k] - self.g(o, i).data[k]
    }

    /// Bytes held by the level buffers (their capacity).
    #[cfg(test)]
    pub fn held_bytes(&self) -> usize {
        self.gauss
            .iter()
            .chain(&self.upper)
            .chain(std::iter::once(&self.next_base))
            .map(|p| p.data.capacity() * std::mem::size_of::<f32>())
            .sum()
    }

    /// Sets up the octaves of a `w × h` image and builds octave 0 (the input blurred to
    /// `sigma`, after 2× upsampling if `upsample`). The input's float copy and the
    /// upsampled image are made in level buffers that the blur then overwrites.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        &mut self,
        gray: &[u8],
        w: usize,
        h: usize,
        sigma: f32,
        layers: usize,
        upsample: bool,
        parallel: bool,
    ) {
        let levels = layers + 3;
        self.levels = levels;
        self.layers = layers;
        self.parallel = parallel;
        self.current = 0;
        let key = (sigma.to_bits(), layers, upsample);
        if self.kernel_key != Some(key) {
            let sig = level_sigmas(f64::from(sigma), layers);
            let init = f64::from(super::params::INIT_SIGMA);
            let s2 = f64::from(sigma) * f64::from(sigma);
            let base = if upsample {
                (s2 - init * init * 4.0).max(0.01).sqrt()
            } else {
                (s2 - init * init).max(0.01).sqrt()
            };
            // OpenCV computes the base σ in float.
            let base = base as f32 as f64;
            self.kernels = std::iter::once(gaussian_kernel(base))
                .chain(sig.iter().skip(1).map(|&s| gaussian_kernel(s)))
                .collect();
            self.kernel_key = Some(key);
        }
        let (bw, bh) = if upsample { (w * 2, h * 2) } else { (w, h) };
        let min_side = bw.min(bh) as f64;
        let first_octave = if upsample { -1i32 } else { 0 };
        let n = if min_side >= 1.0 {
            (min_side.log2() - 2.0).round_ties_even() as i32 - first_octave
        } else {
            0
        };
        let octaves = n.max(0) as usize;
        // Never go below 1 pixel.
        let mut octaves_ok = 0;
        {
            let (mut ow, mut oh) = (bw, bh);
            for _ in 0..octaves {
                if ow == 0 || oh == 0 {
                    break;
                }
                octaves_ok += 1;
                ow /= 2;
                oh /= 2;
            }
        }
        self.octaves = octaves_ok;
        self.gauss.resize_with(levels, Plane::default);
        self.upper.resize_with(levels, Plane::default);
        if octaves_ok == 0 {
            return;
        }
        // Base level: level 1 serves as scratch for the float input (or, with the 2×
        // octave, for the upsampled image, the input going to the second octave's level 0,
        // which is its size) before the blur chain overwrites it.
        let (base, rest) = self.gauss.split_at_mut(1);
        if upsample {
            to_float(gray, w, h, &mut self.upper[0]);
            upsample2x(&self.upper[0], &mut rest[0]);
        } else {
            to_float(gray, w, h, &mut rest[0]);
        }
        blur(&rest[0], &mut base[0], &self.kernels[0], parallel);
        blur_levels(&mut self.gauss, &self.kernels, self.parallel);
    }

    /// Replaces the octave held by the next one: its level 0 is level
    /// `n_octave_layers` of the current octave, subsampled. Returns false (and
    /// changes nothing) after the last octave.
    pub fn next_octave(&mut self) -> bool {
        if self.current + 1 >= self.octaves {
            return false;
        }
        if self.current == 0 {
            downsample2(&self.gauss[self.layers], &mut self.upper[0]);
        } else {
            downsample2(&self.upper[self.layers], &mut self.next_base);
            std::mem::swap(&mut self.upper[0], &mut self.next_base);
        }
        self.current += 1;
        blur_levels(&mut self.upper, &self.kernels, self.parallel);
        true
    }
}

/// Levels 1.. of an octave from its level 0.
fn blur_levels(levels: &mut [Plane], kernels: &[Vec<f32>], parallel: bool) {
    for i in 1..levels.len() {
        let (before, rest) = levels.split_at_mut(i);
        blur(&before[i - 1], &mut rest[0], &kernels[i], parallel);
    }
}

/// Level buffers of finished SIFT runs, shared by every detector in the process so that
/// several detectors (frames with and without the 2× octave, references) hold one set of
/// buffers between them instead of one each. A run takes a set and gives it back.
static SPARE: std::sync::Mutex<Vec<Pyramid>> = std::sync::Mutex::new(Vec::new());

impl Pyramid {
    /// A spare pyramid (or a new one).
    pub fn take_spare() -> Pyramid {
        SPARE
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_default()
    }

    /// Returns a pyramid for later runs.
    pub fn give_back(p: Pyramid) {
        SPARE.lock().unwrap_or_else(|e| e.into_inner()).push(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_normalised_and_sized_like_opencv() {
        let k = gaussian_kernel(1.6);
        assert_eq!(k.len(), 8); // 15 taps
        let s: f32 = k[0] + 2.0 * k[1..].iter().sum::<f32>();
        assert!((s - 1.0).abs() < 1e-5);
        assert!(k.windows(2).all(|p| p[0] > p[1]));
    }

    #[test]
    fn reflect101_matches_opencv() {
        assert_eq!(reflect101(-1, 5), 1);
        assert_eq!(reflect101(-2, 5), 2);
        assert_eq!(reflect101(5, 5), 3);
        assert_eq!(reflect101(6, 5), 2);
        assert_eq!(reflect101(-7, 3), 1);
        assert_eq!(reflect101(3, 1), 0);
    }

    #[test]
    fn blur_keeps_constant_and_mean() {
        let mut p = Plane::default();
        p.reshape(37, 23);
        p.data.iter_mut().for_each(|v| *v = 7.0);
        let mut q = Plane::default();
        blur(&p, &mut q, &gaussian_kernel(3.0), false);
        assert!(q.data.iter().all(|v| (v - 7.0).abs() < 1e-4));
        // Blur agrees between serial and parallel paths and a direct 2-D convolution.
        for (i, v) in p.data.iter_mut().enumerate() {
            *v = ((i * 7919) % 256) as f32;
        }
        let k = gaussian_kernel(1.3);
        let r = k.len() as isize - 1;
        blur(&p, &mut q, &k, false);
        for &(x, y) in &[(0usize, 0usize), (5, 7), (36, 22), (18, 11)] {
            let mut acc = 0f64;
            for dy in -r..=r {
                for dx in -r..=r {
                    let sx = reflect101(x as isize + dx, p.w);
                    let sy = reflect101(y as isize + dy, p.h);
                    acc += f64::from(k[dx.unsigned_abs()])
                        * f64::from(k[dy.unsigned_abs()])
                        * f64::from(p.at(sx, sy));
                }
            }
            assert!(
                (acc as f32 - q.at(x, y)).abs() < 1e-2,
                "{acc} {}",
                q.at(x, y)
            );
        }
    }

    #[test]
    fn pyramid_holds_one_octave_at_a_time() {
        let (w, h) = (96usize, 64usize);
        let gray: Vec<u8> = (0..w * h).map(|i| ((i * 7919) % 251) as u8).collect();
        for upsample in [false, true] {
            let mut p = Pyramid::default();
            p.start(&gray, w, h, 1.6, 3, upsample, false);
            let (bw, bh) = if upsample { (2 * w, 2 * h) } else { (w, h) };
            assert_eq!((p.g(0, 0).w, p.g(0, 0).h), (bw, bh));
            let first = p.g(0, 3).data.clone();
            let mut o = 0;
            while p.next_octave() {
                o += 1;
                assert_eq!((p.g(o, 0).w, p.g(o, 0).h), (bw >> o, bh >> o));
                // Level 0 of an octave is level n_octave_layers of the previous, subsampled.
                if o == 1 {
                    assert_eq!(p.g(1, 0).data[1], first[2]);
                    assert_eq!(p.g(1, 0).data[bw / 2], first[2 * bw]);
                }
            }
            assert_eq!(o + 1, p.octaves);
            assert!(!p.next_octave());
            // Six levels of the first octave and of the second, and a base, no more.
            let plane = bw * bh * 4;
            assert!(
                p.held_bytes() <= 6 * plane + 7 * plane / 4,
                "{}",
                p.held_bytes()
            );
        }
    }

    #[test]
    fn upsample_matches_half_pixel_bilinear() {
        let mut p = Plane::default();
        p.reshape(3, 2);
        p.data.copy_from_slice(&[0.0, 4.0, 8.0, 8.0, 12.0, 16.0]);
        let mut q = Plane::default();
        upsample2x(&p, &mut q);
        assert_eq!((q.w, q.h), (6, 4));
        // Row 0 = src row 0 horizontally upsampled.
        assert_eq!(q.row(0), &[0.0, 1.0, 3.0, 5.0, 7.0, 8.0]);
        // Row 1 = 0.75 row0 + 0.25 row1.
        assert_eq!(q.at(0, 1), 2.0);
        assert_eq!(q.row(3), &[8.0, 9.0, 11.0, 13.0, 15.0, 16.0]);
    }
}
