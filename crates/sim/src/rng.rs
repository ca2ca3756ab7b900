//! Deterministic hashing, random numbers and value noise.
//!
//! Everything in the scene is a pure function of a seed and a position, so
//! the same place looks the same from every distance and in every run.

/// SplitMix64 finaliser: a good 64-bit mix.
#[inline]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and two lattice coordinates.
#[inline]
pub(crate) fn hash2(seed: u64, a: i64, b: i64) -> u64 {
    mix64(seed ^ mix64((a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (b as u64).rotate_left(32)))
}

/// A hash mapped to `[0, 1)`.
#[inline]
pub(crate) fn unit(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Small deterministic random-number generator (SplitMix64 stream).
#[derive(Debug, Clone)]
pub(crate) struct Rng(u64);

impl Rng {
    /// A generator for a seed and a purpose tag.
    pub(crate) fn new(seed: u64, tag: u64) -> Self {
        Rng(mix64(seed ^ mix64(tag)))
    }
    /// Next 64 random bits.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }
    /// Uniform in `[0, 1)`.
    pub(crate) fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[lo, hi)`.
    pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f64()
    }
    /// Uniform integer in `[0, n)`.
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        if n == 0 {
            0
        } else {
            self.next_u64() % n
        }
    }
    /// `true` with probability `p`.
    pub(crate) fn chance(&mut self, p: f64) -> bool {
        self.f64() < p
    }
    /// `-1.0` or `1.0`.
    pub(crate) fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 {
            -1.0
        } else {
            1.0
        }
    }
}

/// `floor` without a libm call.
#[inline]
pub(crate) fn ffloor(x: f32) -> f32 {
    let t = x as i64 as f32;
    if t > x {
        t - 1.0
    } else {
        t
    }
}

/// One-multiply lattice hash.
#[inline]
fn lattice(seed: u64, a: i64, b: i64) -> f32 {
    unit(mix64(
        seed ^ (a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F),
    ))
}

#[inline]
fn smooth(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// Value noise in `[0, 1]` with unit lattice spacing.
#[inline]
pub(crate) fn value_noise(seed: u64, x: f32, y: f32) -> f32 {
    let xf = ffloor(x);
    let yf = ffloor(y);
    let (ix, iy) = (xf as i64, yf as i64);
    let (tx, ty) = (smooth(x - xf), smooth(y - yf));
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    let ab = a + (b - a) * tx;
    let cd = c + (d - c) * tx;
    ab + (cd - ab) * ty
}

/// Fractal value noise in about `[0, 1]`, base wavelength `wl` metres, with
/// octaves finer than `2 * px` metres (the texel size) replaced by their mean
/// so that coarse texture levels do not alias.
pub(crate) fn fbm(seed: u64, x: f32, y: f32, wl: f32, octaves: u32, px: f32) -> f32 {
    let mut sum = 0.0;
    let mut amp = 0.5;
    let mut norm = 0.0;
    let mut f = 1.0 / wl;
    let (mut x, mut y) = (x, y);
    for o in 0..octaves {
        let w = 1.0 / f;
        let v = if w < 2.0 * px {
            0.5
        } else {
            value_noise(seed.wrapping_add(o as u64 * 7919), x * f, y * f)
        };
        sum += amp * v;
        norm += amp;
        amp *= 0.5;
        f *= 2.03;
        // turn the domain by about 34° between octaves, so that the lattice
        // directions of the octaves do not line up into a visible grid
        let nx = 0.825 * x - 0.565 * y;
        y = 0.565 * x + 0.825 * y;
        x = nx;
    }
    sum / norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_spread() {
        let mut a = Rng::new(5, 1);
        let mut b = Rng::new(5, 1);
        let mut c = Rng::new(6, 1);
        let va: Vec<u64> = (0..8).map(|_| a.next_u64()).collect();
        let vb: Vec<u64> = (0..8).map(|_| b.next_u64()).collect();
        let vc: Vec<u64> = (0..8).map(|_| c.next_u64()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        let mean: f64 = (0..10_000).map(|_| a.f64()).sum::<f64>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02, "{mean}");
    }

    #[test]
    fn value_noise_is_continuous() {
        let v0 = value_noise(3, 10.999, 4.5);
        let v1 = value_noise(3, 11.001, 4.5);
        assert!((v0 - v1).abs() < 0.01);
    }
}
