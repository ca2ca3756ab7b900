//! 2-D FFT on row-major complex buffers, with plans and scratch kept for reuse.
//!
//! Real feature channels are transformed two at a time (one as the real part, one as the
//! imaginary part of a single complex transform) and separated by Hermitian symmetry, which
//! halves the number of transforms.

use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A 2-D FFT of a fixed size.
pub(crate) struct Fft2 {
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
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.w * self.h
    }

    fn run(&mut self, data: &mut [Complex32], forward: bool) {
        let (w, h) = (self.w, self.h);
        let (r, c) = if forward {
            (&self.row_f, &self.col_f)
        } else {
            (&self.row_i, &self.col_i)
        };
        r.process_with_scratch(data, &mut self.scratch);
        for y in 0..h {
            for x in 0..w {
                self.tbuf[x * h + y] = data[y * w + x];
            }
        }
        c.process_with_scratch(&mut self.tbuf, &mut self.scratch);
        for x in 0..w {
            for y in 0..h {
                data[y * w + x] = self.tbuf[x * h + y];
            }
        }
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

    #[inline]
    fn neg_index(&self, i: usize) -> usize {
        let (w, h) = (self.w, self.h);
        let (y, x) = (i / w, i % w);
        ((h - y) % h) * w + (w - x) % w
    }

    /// Forward transforms of real channels `inp[k]` into `out[k]`, two per complex transform.
    pub fn forward_real_many(&mut self, inp: &[Vec<f32>], out: &mut [Vec<Complex32>]) {
        let n = self.len();
        let mut pack = std::mem::take(&mut self.pack);
        let mut k = 0;
        while k < inp.len() {
            if k + 1 < inp.len() {
                for i in 0..n {
                    pack[i] = Complex32::new(inp[k][i], inp[k + 1][i]);
                }
                self.forward(&mut pack);
                let (lo, hi) = out.split_at_mut(k + 1);
                let (oa, ob) = (&mut lo[k], &mut hi[0]);
                for i in 0..n {
                    let z = pack[i];
                    let zc = pack[self.neg_index(i)].conj();
                    oa[i] = (z + zc) * 0.5;
                    let d = z - zc;
                    // (z - conj(z[-k])) / (2i)
                    ob[i] = Complex32::new(d.im * 0.5, -d.re * 0.5);
                }
                k += 2;
            } else {
                for i in 0..n {
                    out[k][i] = Complex32::new(inp[k][i], 0.0);
                }
                self.forward(&mut out[k]);
                k += 1;
            }
        }
        self.pack = pack;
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
}
