//! 2-D FFT on row-major complex buffers, with plans and scratch kept for reuse.
//!
//! Real feature channels are transformed two at a time (one as the real part, one as the
//! imaginary part of a single complex transform) and separated by Hermitian symmetry, which
//! halves the number of transforms.

use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A 2-D FFT of a fixed size.
pub struct Fft2 {
    /// Width (columns).
    pub w: usize,
    /// Height (rows).
    pub h: usize,
    row_f: Arc<dyn Fft<f32>>,
    row_i: Arc<dyn Fft<f32>>,
    col_f: Arc<dyn Fft<f32>>,
    col_i: Arc<dyn Fft<f32>>,
    scratch: Vec<Complex32>,
    tbuf: Vec<Complex32>,
    pack: Vec<Complex32>,
    /// [`Fft2::forward_real_rows_t`]'s input, zero from row `patch_rows` on.
    patch: Vec<Complex32>,
    patch_rows: usize,
    /// The transposed top rows of a patch ([`transpose_top`]).
    top: Vec<Complex32>,
}

impl Fft2 {
    /// Plans transforms of `w` x `h`.
    pub fn new(w: usize, h: usize) -> Self {
        let mut p = FftPlanner::<f32>::new();
        let row_f = p.plan_fft_forward(w);
        let row_i = p.plan_fft_inverse(w);
        let col_f = p.plan_fft_forward(h);
        let col_i = p.plan_fft_inverse(h);
        let s = [&row_f, &row_i, &col_f, &col_i]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0);
        Fft2 {
            w,
            h,
            row_f,
            row_i,
            col_f,
            col_i,
            scratch: vec![Complex32::new(0.0, 0.0); s],
            tbuf: vec![Complex32::new(0.0, 0.0); w * h],
            pack: vec![Complex32::new(0.0, 0.0); w * h],
            patch: vec![Complex32::new(0.0, 0.0); w * h],
            patch_rows: 0,
            top: Vec::new(),
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.w * self.h
    }

    /// Whether the transform has no elements (a zero width or height).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The 2-D transform: every row, then every column.
    fn run(&mut self, data: &mut [Complex32], forward: bool) {
        let (w, h) = (self.w, self.h);
        let (r, c) = if forward {
            (&self.row_f, &self.col_f)
        } else {
            (&self.row_i, &self.col_i)
        };
        r.process_with_scratch(&mut data[..w * h], &mut self.scratch);
        transpose(data, &mut self.tbuf, w, h);
        c.process_with_scratch(&mut self.tbuf, &mut self.scratch);
        transpose(&self.tbuf, data, h, w);
    }

    /// In-place forward transform (unnormalised).
    pub fn forward(&mut self, data: &mut [Complex32]) {
        self.run(data, true);
    }

    /// In-place inverse transform, normalised by 1/N.
    pub fn inverse(&mut self, data: &mut [Complex32]) {
        self.run(data, false);
        let s = 1.0 / self.len() as f32;
        for v in data.iter_mut() {
            *v *= s;
        }
    }

    /// Forward transforms of real channels `inp[k]` into `out[k]`, two per complex transform.
    pub fn forward_real_many(&mut self, inp: &[Vec<f32>], out: &mut [Vec<Complex32>]) {
        let (w, h) = (self.w, self.h);
        let n = self.len();
        let mut pack = std::mem::take(&mut self.pack);
        let mut k = 0;
        while k < inp.len() {
            if k + 1 < inp.len() {
                for i in 0..n {
                    pack[i] = Complex32::new(inp[k][i], inp[k + 1][i]);
                }
                self.run(&mut pack, true);
                let (lo, hi) = out.split_at_mut(k + 1);
                let (oa, ob) = (&mut lo[k], &mut hi[0]);
                for y in 0..h {
                    let ny = (h - y) % h;
                    for x in 0..w {
                        let i = y * w + x;
                        let z = pack[i];
                        let zc = pack[ny * w + (w - x) % w].conj();
                        oa[i] = (z + zc) * 0.5;
                        let d = z - zc;
                        // (z - conj(z[-k])) / (2i)
                        ob[i] = Complex32::new(d.im * 0.5, -d.re * 0.5);
                    }
                }
                k += 2;
            } else {
                for i in 0..n {
                    out[k][i] = Complex32::new(inp[k][i], 0.0);
                }
                self.run(&mut out[k], true);
                k += 1;
            }
        }
        self.pack = pack;
    }

    /// [`Fft2::forward_real_many`] for channels that are zero below their
    /// first `rows` rows (a small patch in a large transform), which skips
    /// the row transforms of the zero rows, leaving each spectrum transposed
    /// (bin (u, v) at `u * h + v`), which saves the transform's last
    /// transpose.
    /// Spectra in this layout multiply as usual and go back with
    /// [`Fft2::inverse_real_many_t`].
    pub fn forward_real_rows_t(
        &mut self,
        inp: &[Vec<f32>],
        out: &mut [Vec<Complex32>],
        rows: usize,
    ) {
        let (w, h) = (self.w, self.h);
        let mut pack = std::mem::take(&mut self.patch);
        let mut k = 0;
        while k < inp.len() {
            let b = inp.get(k + 1);
            let rows = rows.min(h);
            let filled = rows * w;
            match b {
                Some(b) => {
                    for ((p, &re), &im) in pack[..filled].iter_mut().zip(&inp[k]).zip(b) {
                        *p = Complex32::new(re, im);
                    }
                }
                None => {
                    for (p, &re) in pack[..filled].iter_mut().zip(&inp[k]) {
                        *p = Complex32::new(re, 0.0);
                    }
                }
            }
            // Rows past the patch: only those an earlier, taller patch wrote.
            if self.patch_rows > rows {
                pack[filled..self.patch_rows * w].fill(Complex32::new(0.0, 0.0));
            }
            self.patch_rows = rows;
            self.row_f
                .process_with_scratch(&mut pack[..rows * w], &mut self.scratch);
            transpose_top(&pack, &mut self.tbuf, (w, h), rows, &mut self.top);
            self.col_f
                .process_with_scratch(&mut self.tbuf, &mut self.scratch);
            let (lo, hi) = out.split_at_mut(k + 1);
            let oa = &mut lo[k];
            match hi.first_mut().filter(|_| b.is_some()) {
                Some(ob) => {
                    for x in 0..w {
                        let nx = if x == 0 { 0 } else { w - x };
                        let col = &self.tbuf[x * h..(x + 1) * h];
                        let mirror = &self.tbuf[nx * h..(nx + 1) * h];
                        let (ca, cb) = (&mut oa[x * h..(x + 1) * h], &mut ob[x * h..(x + 1) * h]);
                        for y in 0..h {
                            let z = col[y];
                            let zc = mirror[if y == 0 { 0 } else { h - y }].conj();
                            ca[y] = (z + zc) * 0.5;
                            let d = z - zc;
                            cb[y] = Complex32::new(d.im * 0.5, -d.re * 0.5);
                        }
                    }
                    k += 2;
                }
                None => {
                    oa.copy_from_slice(&self.tbuf);
                    k += 1;
                }
            }
        }
        self.patch = pack;
    }

    /// Inverse transforms of spectra of real signals in the transposed layout
    /// of [`Fft2::forward_real_rows_t`], keeping the real results (row-major).
    pub fn inverse_real_many_t(&mut self, inp: &[Vec<Complex32>], out: &mut [Vec<f32>]) {
        let n = self.len();
        for (k, pair) in inp.chunks(2).enumerate() {
            let (lo, hi) = out.split_at_mut(2 * k + 1);
            let re = &mut lo[2 * k];
            match pair {
                [a, b] => {
                    let fill = |pack: &mut [Complex32]| {
                        for ((p, a), b) in pack.iter_mut().zip(a).zip(b) {
                            // a + i b
                            *p = Complex32::new(a.re - b.im, a.im + b.re);
                        }
                    };
                    self.inverse_t_with(fill, re, hi.first_mut().map(|v| &mut v[..]));
                }
                [a, ..] => self.inverse_t_with(|p| p.copy_from_slice(&a[..n]), re, None),
                [] => {}
            }
        }
    }

    /// [`Fft2::inverse_t_with`] without its last pass: the inverse
    /// transform of the spectrum `fill` writes, not normalised (N = `w * h`
    /// times the signal), left complex and row-major in `out`. A caller that
    /// reads the result once can scale it as it reads and save a pass over
    /// memory.
    pub fn inverse_t_raw_with(
        &mut self,
        fill: impl FnOnce(&mut [Complex32]),
        out: &mut [Complex32],
    ) {
        let (w, h) = (self.w, self.h);
        let n = self.len();
        fill(&mut self.pack[..n]);
        self.col_i
            .process_with_scratch(&mut self.pack, &mut self.scratch);
        transpose(&self.pack, &mut out[..n], h, w);
        self.row_i
            .process_with_scratch(&mut out[..n], &mut self.scratch);
    }

    /// The inverse transform of one spectrum in the transposed layout of
    /// [`Fft2::forward_real_rows_t`] that `fill` writes (all `w * h` bins),
    /// normalised by 1/N: its real part into `re` and, when given, its
    /// imaginary part into `im` (row-major). The spectra `A` and `B` of two
    /// real signals go back together as `A + iB`; a caller that computes `A`
    /// and `B` from other spectra can write `A + iB` directly and save their
    /// buffers.
    pub fn inverse_t_with(
        &mut self,
        fill: impl FnOnce(&mut [Complex32]),
        re: &mut [f32],
        im: Option<&mut [f32]>,
    ) {
        let n = self.len();
        let s = 1.0 / n as f32;
        let mut z = std::mem::take(&mut self.tbuf);
        self.inverse_t_raw_with(fill, &mut z);
        match im {
            Some(im) => {
                for ((a, b), z) in re.iter_mut().zip(im.iter_mut()).zip(&z[..n]) {
                    *a = z.re * s;
                    *b = z.im * s;
                }
            }
            None => {
                for (a, z) in re.iter_mut().zip(&z[..n]) {
                    *a = z.re * s;
                }
            }
        }
        self.tbuf = z;
    }

    /// Inverse transforms of spectra of real signals, keeping the real results.
    pub fn inverse_real_many(&mut self, inp: &[Vec<Complex32>], out: &mut [Vec<f32>]) {
        let n = self.len();
        let mut pack = std::mem::take(&mut self.pack);
        let mut k = 0;
        while k < inp.len() {
            if k + 1 < inp.len() {
                for i in 0..n {
                    let a = inp[k][i];
                    let b = inp[k + 1][i];
                    // a + i b
                    pack[i] = Complex32::new(a.re - b.im, a.im + b.re);
                }
                self.inverse(&mut pack);
                for i in 0..n {
                    out[k][i] = pack[i].re;
                    out[k + 1][i] = pack[i].im;
                }
                k += 2;
            } else {
                pack[..n].copy_from_slice(&inp[k][..n]);
                self.inverse(&mut pack);
                for i in 0..n {
                    out[k][i] = pack[i].re;
                }
                k += 1;
            }
        }
        self.pack = pack;
    }
}

/// `src` (`w` wide, `h` high, row-major) transposed into `dst` (`h` wide),
/// by the cache-oblivious transpose rustfft itself uses.
fn transpose(src: &[Complex32], dst: &mut [Complex32], w: usize, h: usize) {
    transpose::transpose(&src[..w * h], &mut dst[..w * h], w, h);
}

/// [`transpose`] of a `src` that is zero from row `rows` on: only its top
/// rows are transposed (through `top`), and the rest of `dst` is zeroed, which
/// for a small patch is a fraction of the whole transpose's memory traffic.
fn transpose_top(
    src: &[Complex32],
    dst: &mut [Complex32],
    (w, h): (usize, usize),
    rows: usize,
    top: &mut Vec<Complex32>,
) {
    if rows * 2 >= h {
        return transpose(src, dst, w, h);
    }
    if rows == 0 {
        return dst[..w * h].fill(Complex32::new(0.0, 0.0));
    }
    top.resize(w * rows, Complex32::new(0.0, 0.0));
    transpose::transpose(&src[..w * rows], &mut top[..], w, rows);
    for (col, part) in dst[..w * h].chunks_mut(h).zip(top.chunks(rows)) {
        col[..rows].copy_from_slice(&part[..rows]);
        col[rows..].fill(Complex32::new(0.0, 0.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paired_real_transforms_match_single_ones() {
        let (w, h) = (6, 5);
        let mut f = Fft2::new(w, h);
        let a: Vec<f32> = (0..w * h).map(|i| ((i * 7) % 11) as f32 - 3.0).collect();
        let b: Vec<f32> = (0..w * h).map(|i| ((i * 3) % 5) as f32 * 0.5).collect();
        let c: Vec<f32> = (0..w * h).map(|i| (i as f32).sin()).collect();
        let inp = vec![a.clone(), b.clone(), c.clone()];
        let mut out = vec![vec![Complex32::new(0.0, 0.0); w * h]; 3];
        f.forward_real_many(&inp, &mut out);
        for (k, src) in [a, b, c].iter().enumerate() {
            let mut s: Vec<Complex32> = src.iter().map(|&v| Complex32::new(v, 0.0)).collect();
            f.forward(&mut s);
            for i in 0..w * h {
                assert!((s[i] - out[k][i]).norm() < 1e-3, "channel {k} bin {i}");
            }
        }
        let mut back = vec![vec![0.0f32; w * h]; 3];
        f.inverse_real_many(&out, &mut back);
        for k in 0..3 {
            for i in 0..w * h {
                assert!((back[k][i] - inp[k][i]).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn the_top_rows_transposed_equal_the_whole_transpose() {
        let (w, h) = (7, 9);
        let mut top = Vec::new();
        for rows in [0, 1, 3, 4, 5, 9] {
            let src: Vec<Complex32> = (0..w * h)
                .map(|i| match i / w < rows {
                    true => Complex32::new(i as f32, -(i as f32) * 0.5),
                    false => Complex32::new(0.0, 0.0),
                })
                .collect();
            let mut whole = vec![Complex32::new(0.0, 0.0); w * h];
            transpose(&src, &mut whole, w, h);
            // A buffer full of an earlier result must come out the same.
            let mut part = vec![Complex32::new(9.0, 9.0); w * h];
            transpose_top(&src, &mut part, (w, h), rows, &mut top);
            assert_eq!(part, whole, "{rows} rows");
        }
    }

    #[test]
    fn a_patch_transformed_by_its_rows_matches_the_full_transform() {
        let (w, h, rows) = (12, 10, 3);
        let mut f = Fft2::new(w, h);
        let patch = |seed: usize| -> Vec<f32> {
            (0..w * h)
                .map(|i| {
                    if i / w < rows {
                        ((i * seed) % 13) as f32 - 6.0
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let inp = vec![patch(5), patch(7)];
        let zero = Complex32::new(0.0, 0.0);
        let mut full = vec![vec![zero; w * h]; 2];
        let mut part = vec![vec![zero; w * h]; 2];
        f.forward_real_many(&inp, &mut full);
        f.forward_real_rows_t(&inp, &mut part, rows);
        for k in 0..2 {
            for y in 0..h {
                for x in 0..w {
                    let d = (full[k][y * w + x] - part[k][x * h + y]).norm();
                    assert!(d < 1e-4, "channel {k} bin ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn transposed_spectra_go_back_to_the_same_signals() {
        let (w, h) = (9, 6);
        let mut f = Fft2::new(w, h);
        let inp: Vec<Vec<f32>> = (0..3)
            .map(|k| {
                (0..w * h)
                    .map(|i| ((i * (k + 3)) % 7) as f32 - 2.5)
                    .collect()
            })
            .collect();
        let zero = Complex32::new(0.0, 0.0);
        let mut normal = vec![vec![zero; w * h]; 3];
        let mut t = vec![vec![zero; w * h]; 3];
        f.forward_real_many(&inp, &mut normal);
        f.forward_real_rows_t(&inp, &mut t, h);
        for k in 0..3 {
            for y in 0..h {
                for x in 0..w {
                    let d = (normal[k][y * w + x] - t[k][x * h + y]).norm();
                    assert!(d < 1e-3, "channel {k} bin ({x}, {y})");
                }
            }
        }
        let mut back = vec![vec![0.0f32; w * h]; 3];
        f.inverse_real_many_t(&t, &mut back);
        for k in 0..3 {
            for i in 0..w * h {
                assert!((back[k][i] - inp[k][i]).abs() < 1e-3);
            }
        }
        // The raw inverse is the same, times N and left complex: the real
        // part of A + iB is a, its imaginary part b.
        let mut raw = vec![zero; w * h];
        let pack = |p: &mut [Complex32]| {
            for ((p, a), b) in p.iter_mut().zip(&t[0]).zip(&t[1]) {
                *p = Complex32::new(a.re - b.im, a.im + b.re);
            }
        };
        f.inverse_t_raw_with(pack, &mut raw);
        let n = (w * h) as f32;
        for (i, z) in raw.iter().enumerate() {
            assert_eq!(z.re * (1.0 / n), back[0][i]);
            assert_eq!(z.im * (1.0 / n), back[1][i]);
        }
    }
}
