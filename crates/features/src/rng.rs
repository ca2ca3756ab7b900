//! A small deterministic generator (SplitMix64) for the RANSAC samplers, so a
//! seed gives the same estimate on every machine.

/// SplitMix64 (Steele, Lea and Flood): a 64-bit state advanced by a constant
/// and mixed. Not for cryptography.
///
/// ```
/// use glidepath_features::rng::SplitMix64;
/// let mut a = SplitMix64(7);
/// let mut b = SplitMix64(7);
/// assert_eq!(a.next_u64(), b.next_u64());
/// assert!(a.below(10) < 10);
/// ```
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (Lemire's multiply-shift; `n` = 0 gives 0).
    pub fn below(&mut self, n: usize) -> usize {
        ((u128::from(self.next_u64()) * n as u128) >> 64) as usize
    }

    /// `k` distinct indices below `n` into `out` (cleared first; `k` ≤ `n`).
    pub fn sample(&mut self, n: usize, k: usize, out: &mut Vec<usize>) {
        out.clear();
        let k = k.min(n);
        while out.len() < k {
            let i = self.below(n);
            if !out.contains(&i) {
                out.push(i);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_distinct_and_in_range() {
        let mut r = SplitMix64(3);
        let mut out = Vec::new();
        for _ in 0..100 {
            r.sample(10, 4, &mut out);
            assert_eq!(out.len(), 4);
            assert!(out.iter().all(|&i| i < 10));
            let mut s = out.clone();
            s.sort_unstable();
            s.dedup();
            assert_eq!(s.len(), 4);
        }
        r.sample(3, 5, &mut out);
        assert_eq!(out.len(), 3, "k is capped at n");
    }
}
