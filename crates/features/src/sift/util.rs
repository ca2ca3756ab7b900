//! Small numeric helpers shared by the SIFT stages: OpenCV's `fastAtan2`, a fast `exp`,
//! rounding without a libm call, and a batched gradient kernel compiled twice (AVX2+FMA
//! when the CPU has it, portable otherwise).

/// Round half to even (OpenCV's `cvRound`) for |x| < 2²², without a libm call.
#[inline(always)]
pub(crate) fn round_even(x: f32) -> f32 {
    const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23
    if x.abs() < 4_194_304.0 {
        (x + MAGIC) - MAGIC
    } else {
        x
    }
}

/// `atan2(y, x)` in degrees in `[0, 360)`, OpenCV's `fastAtan2` polynomial (≈0.01°).
#[inline(always)]
pub(crate) fn atan2_deg(y: f32, x: f32) -> f32 {
    const R2D: f32 = 180.0 / std::f32::consts::PI;
    const P1: f32 = 0.999_787_84 * R2D;
    const P3: f32 = -0.325_808_4 * R2D;
    const P5: f32 = 0.155_578_65 * R2D;
    const P7: f32 = -0.044_326_556 * R2D;
    const EPS: f32 = f64::EPSILON as f32;
    let ax = x.abs();
    let ay = y.abs();
    let big = ax >= ay;
    let num = if big { ay } else { ax };
    let den = if big { ax } else { ay };
    let c = num / (den + EPS);
    let c2 = c * c;
    let p = (((P7 * c2 + P5) * c2 + P3) * c2 + P1) * c;
    let mut a = if big { p } else { 90.0 - p };
    if x < 0.0 {
        a = 180.0 - a;
    }
    if y < 0.0 {
        a = 360.0 - a;
    }
    a
}

/// `e^x` for x ≤ 0 down to −87 (relative error ≈ 2e-7), branch-free so loops vectorise.
#[inline(always)]
pub(crate) fn exp_neg(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    let x = if x < -87.0 { -87.0 } else { x };
    let x = if x > 0.0 { 0.0 } else { x };
    let n = (x * LOG2E + 12_582_912.0) - 12_582_912.0;
    let r = x - n * LN2_HI - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let scale = f32::from_bits(((n as i32 + 127) << 23) as u32);
    p * scale
}

#[inline(always)]
fn grad_impl(dx: &[f32], dy: &[f32], warg: &[f32], ori: &mut [f32], wmag: &mut [f32]) {
    let n = dx
        .len()
        .min(dy.len())
        .min(warg.len())
        .min(ori.len())
        .min(wmag.len());
    let (dx, dy, warg) = (&dx[..n], &dy[..n], &warg[..n]);
    let (ori, wmag) = (&mut ori[..n], &mut wmag[..n]);
    for k in 0..n {
        ori[k] = atan2_deg(dy[k], dx[k]);
        wmag[k] = (dx[k] * dx[k] + dy[k] * dy[k]).sqrt() * exp_neg(warg[k]);
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn grad_avx2(dx: &[f32], dy: &[f32], warg: &[f32], ori: &mut [f32], wmag: &mut [f32]) {
    grad_impl(dx, dy, warg, ori, wmag)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
unsafe fn grad_avx512(dx: &[f32], dy: &[f32], warg: &[f32], ori: &mut [f32], wmag: &mut [f32]) {
    grad_impl(dx, dy, warg, ori, wmag)
}

/// For each sample: orientation (degrees, [0, 360)) and magnitude × `exp(warg)`.
pub(crate) fn gradients(dx: &[f32], dy: &[f32], warg: &[f32], ori: &mut [f32], wmag: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx512() {
        // SAFETY: AVX-512 F/VL/BW/DQ, AVX2 and FMA are available (checked at run time).
        unsafe { grad_avx512(dx, dy, warg, ori, wmag) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if super::scalespace::has_avx2_fma() {
        // SAFETY: AVX2 and FMA are available (checked at run time).
        unsafe { grad_avx2(dx, dy, warg, ori, wmag) };
        return;
    }
    grad_impl(dx, dy, warg, ori, wmag)
}

/// Per-thread scratch of the orientation and descriptor stages.
#[derive(Debug, Default, Clone)]
pub(crate) struct SampleScratch {
    pub dx: Vec<f32>,
    pub dy: Vec<f32>,
    pub warg: Vec<f32>,
    pub a: Vec<f32>,
    pub b: Vec<f32>,
    pub ori: Vec<f32>,
    pub wmag: Vec<f32>,
    /// Histogram cell per sample (descriptor).
    pub idx: Vec<u32>,
}

impl SampleScratch {
    /// Grows the sample arrays written by index (`dx`, `dy`, `warg`, `a`, `b`) to at
    /// least `n` entries.
    pub fn ensure_len(&mut self, n: usize) {
        for v in [
            &mut self.dx,
            &mut self.dy,
            &mut self.warg,
            &mut self.a,
            &mut self.b,
        ] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
    }

    /// Runs [`gradients`] over the first `n` samples (written by index).
    pub fn finish_n(&mut self, n: usize) {
        let n = n.min(self.dx.len());
        if self.ori.len() < n {
            self.ori.resize(n, 0.0);
        }
        if self.wmag.len() < n {
            self.wmag.resize(n, 0.0);
        }
        gradients(
            &self.dx[..n],
            &self.dy[..n],
            &self.warg[..n],
            &mut self.ori[..n],
            &mut self.wmag[..n],
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_atan2_is_close_and_in_range() {
        for i in 0..3600 {
            let t = (i as f32 * 0.1 + 0.05).to_radians();
            let (y, x) = (t.sin() * 7.0, t.cos() * 7.0);
            let a = atan2_deg(y, x);
            let mut e = y.atan2(x).to_degrees();
            if e < 0.0 {
                e += 360.0;
            }
            assert!((a - e).abs() < 0.02 || (a - e).abs() > 359.97, "{a} {e}");
            assert!((0.0..=360.0).contains(&a));
        }
        assert_eq!(atan2_deg(0.0, 0.0), 0.0);
    }

    #[test]
    fn exp_is_accurate() {
        for i in 0..2000 {
            let x = -(i as f32) * 0.02;
            let (a, e) = (exp_neg(x), x.exp());
            assert!((a - e).abs() <= 1e-6 * e + 1e-38, "{x}: {a} {e}");
        }
        assert!(exp_neg(-1000.0) >= 0.0 && exp_neg(-1000.0) < 1e-37);
    }

    #[test]
    fn round_even_matches_cvround() {
        for (x, r) in [
            (0.5f32, 0.0f32),
            (1.5, 2.0),
            (2.5, 2.0),
            (-0.5, 0.0),
            (-1.5, -2.0),
            (2.4, 2.0),
            (7.6, 8.0),
        ] {
            assert_eq!(round_even(x), r, "{x}");
        }
    }
}
