//! Brute-force L2 descriptor matching: the two nearest neighbours of every query by
//! exact integer squared distance `‖a‖² + ‖b‖² − 2 a·b`, Lowe's ratio test, and an
//! optional mutual (cross) check. Queries are processed four at a time against each
//! train descriptor so that the train set streams through the cache once per block; on
//! x86_64 with AVX2 the dot products use 16-bit multiply-add, elsewhere a portable loop.

use crate::Match;

/// Best and second-best train index and squared distance of a query.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Knn2 {
    /// Nearest train index.
    pub best: usize,
    /// Its squared distance.
    pub best_d2: u32,
    /// Second-nearest train index (`usize::MAX` if the train set has one element).
    pub second: usize,
    /// Its squared distance (`u32::MAX` if none).
    pub second_d2: u32,
}

fn norm2(d: &[u8; 128]) -> u32 {
    d.iter().map(|&v| u32::from(v) * u32::from(v)).sum()
}

#[inline(always)]
fn dot_portable(a: &[u8; 128], b: &[u8; 128]) -> u32 {
    let mut s = 0u32;
    for i in 0..128 {
        s += u32::from(a[i]) * u32::from(b[i]);
    }
    s
}

/// Dots of 4 queries with one train descriptor.
#[cfg(test)]
type Dot4 = fn(&[[u8; 128]; 4], &[u8; 128]) -> [u32; 4];

fn dot4_portable(q: &[[u8; 128]; 4], t: &[u8; 128]) -> [u32; 4] {
    [
        dot_portable(&q[0], t),
        dot_portable(&q[1], t),
        dot_portable(&q[2], t),
        dot_portable(&q[3], t),
    ]
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    #[cfg(test)]
    /// Dots of four u8 descriptors with one, using 16-bit multiply-add.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dot4(q: &[[u8; 128]; 4], t: &[u8; 128]) -> [u32; 4] {
        // SAFETY: all loads are unaligned loads of 16 bytes inside 128-byte arrays.
        unsafe {
            let mut acc = [_mm256_setzero_si256(); 4];
            for k in 0..8 {
                let tv = _mm256_cvtepu8_epi16(_mm_loadu_si128(t.as_ptr().add(16 * k).cast()));
                for (j, a) in acc.iter_mut().enumerate() {
                    let qv =
                        _mm256_cvtepu8_epi16(_mm_loadu_si128(q[j].as_ptr().add(16 * k).cast()));
                    *a = _mm256_add_epi32(*a, _mm256_madd_epi16(qv, tv));
                }
            }
            let s01 = _mm256_hadd_epi32(acc[0], acc[1]);
            let s23 = _mm256_hadd_epi32(acc[2], acc[3]);
            let s = _mm256_hadd_epi32(s01, s23);
            let lo = _mm256_castsi256_si128(s);
            let hi = _mm256_extracti128_si256(s, 1);
            let r = _mm_add_epi32(lo, hi);
            let mut out = [0u32; 4];
            _mm_storeu_si128(out.as_mut_ptr().cast(), r);
            out
        }
    }

    /// [`dot4`] against every train descriptor (`out[t]` for `train[t]`), the
    /// queries widened to 16 bits once for the whole pass: the widening
    /// shuffles, not the multiply-adds, bound the per-descriptor kernel.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn dots4(q: &[[u8; 128]; 4], train: &[[u8; 128]], out: &mut [[u32; 4]]) {
        // SAFETY: all loads are unaligned loads of 16 bytes inside 128-byte
        // arrays, the store one of 16 bytes into a [u32; 4].
        unsafe {
            let mut qw = [[_mm256_setzero_si256(); 8]; 4];
            for (j, row) in qw.iter_mut().enumerate() {
                for (k, v) in row.iter_mut().enumerate() {
                    *v = _mm256_cvtepu8_epi16(_mm_loadu_si128(q[j].as_ptr().add(16 * k).cast()));
                }
            }
            for (o, t) in out.iter_mut().zip(train) {
                let mut acc = [_mm256_setzero_si256(); 4];
                for k in 0..8 {
                    let tv = _mm256_cvtepu8_epi16(_mm_loadu_si128(t.as_ptr().add(16 * k).cast()));
                    for (j, a) in acc.iter_mut().enumerate() {
                        *a = _mm256_add_epi32(*a, _mm256_madd_epi16(qw[j][k], tv));
                    }
                }
                let s01 = _mm256_hadd_epi32(acc[0], acc[1]);
                let s23 = _mm256_hadd_epi32(acc[2], acc[3]);
                let s = _mm256_hadd_epi32(s01, s23);
                let lo = _mm256_castsi256_si128(s);
                let hi = _mm256_extracti128_si256(s, 1);
                _mm_storeu_si128(o.as_mut_ptr().cast(), _mm_add_epi32(lo, hi));
            }
        }
    }
}

/// Dot products of the 4 query descriptors `q` with every train descriptor,
/// into `out[t]` (`out` as long as `train`).
type Dots4 = fn(&[[u8; 128]; 4], &[[u8; 128]], &mut [[u32; 4]]);

fn dots4_portable(q: &[[u8; 128]; 4], train: &[[u8; 128]], out: &mut [[u32; 4]]) {
    for (o, t) in out.iter_mut().zip(train) {
        *o = dot4_portable(q, t);
    }
}

fn pick_dots4() -> Dots4 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 was detected at run time.
        return |q, train, out| unsafe { avx2::dots4(q, train, out) };
    }
    dots4_portable
}

#[cfg(test)]
fn pick_dot4() -> Dot4 {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 support was checked just above.
        return |q, t| unsafe { avx2::dot4(q, t) };
    }
    dot4_portable
}

#[inline(always)]
fn push(k: &mut Knn2, d2: u32, t: usize) {
    if d2 < k.best_d2 {
        k.second = k.best;
        k.second_d2 = k.best_d2;
        k.best = t;
        k.best_d2 = d2;
    } else if d2 < k.second_d2 {
        k.second = t;
        k.second_d2 = d2;
    }
}

/// The two nearest train descriptors of every query, and (if `reverse`) the nearest
/// query of every train descriptor as `(index, d²)`.
pub fn knn2(
    query: &[[u8; 128]],
    train: &[[u8; 128]],
    reverse: bool,
) -> (Vec<Knn2>, Vec<(usize, u32)>) {
    let empty = Knn2 {
        best: usize::MAX,
        best_d2: u32::MAX,
        second: usize::MAX,
        second_d2: u32::MAX,
    };
    let mut out = vec![empty; query.len()];
    let mut rev = if reverse {
        vec![(usize::MAX, u32::MAX); train.len()]
    } else {
        Vec::new()
    };
    if query.is_empty() || train.is_empty() {
        return (out, rev);
    }
    let nq: Vec<u32> = query.iter().map(norm2).collect();
    let nt: Vec<u32> = train.iter().map(norm2).collect();
    let dots4 = pick_dots4();
    let mut dots = vec![[0u32; 4]; train.len()];
    let zero = [0u8; 128];
    for qb in (0..query.len()).step_by(4) {
        let n = (query.len() - qb).min(4);
        let mut block = [zero; 4];
        block[..n].copy_from_slice(&query[qb..qb + n]);
        let mut ks = [empty; 4];
        dots4(&block, train, &mut dots);
        for (t, dt) in dots.iter().enumerate() {
            for j in 0..n {
                // ‖a−b‖² ≥ 0 exactly in integers.
                let d2 = nq[qb + j] + nt[t] - 2 * dt[j];
                push(&mut ks[j], d2, t);
                if reverse && d2 < rev[t].1 {
                    rev[t] = (qb + j, d2);
                }
            }
        }
        out[qb..qb + n].copy_from_slice(&ks[..n]);
    }
    (out, rev)
}

/// Brute-force L2 2-NN matching with Lowe's ratio test (`ratio`, e.g. 0.75: the nearest
/// distance must be below `ratio` times the second-nearest) and, if `mutual`, a cross
/// check (the query must also be its match's nearest query). A query needs at least two
/// train descriptors to pass the ratio test; `ratio >= 1` keeps every nearest neighbour.
/// Matches are in query order.
pub fn match_descriptors(
    query: &[[u8; 128]],
    train: &[[u8; 128]],
    ratio: f32,
    mutual: bool,
) -> Vec<Match> {
    let (knn, rev) = knn2(query, train, mutual);
    let r2 = f64::from(ratio) * f64::from(ratio);
    let mut out = Vec::new();
    for (q, k) in knn.iter().enumerate() {
        if k.best == usize::MAX {
            continue;
        }
        let pass = if ratio >= 1.0 {
            true
        } else {
            k.second != usize::MAX && (f64::from(k.best_d2) < r2 * f64::from(k.second_d2))
        };
        if !pass {
            continue;
        }
        if mutual && rev[k.best].0 != q {
            continue;
        }
        out.push(Match {
            query: q,
            train: k.best,
            distance: (f64::from(k.best_d2)).sqrt() as f32,
        });
    }
    out
}

/// [`match_descriptors`] within classes: query `i` is compared only with train
/// descriptors of the same sign (`query_sign[i] == train_sign[j]`), e.g. the sign of
/// SURF's Laplacian ([`crate::SurfFeatures::laplacian`]), which the paper uses to skip
/// comparisons between bright and dark blobs. The ratio test's second neighbour is of
/// the same class too. Matches are in query order with indices into the full sets.
/// Signs shorter than their descriptor sets count the missing entries as +1.
pub fn match_descriptors_signed(
    query: &[[u8; 128]],
    query_sign: &[i8],
    train: &[[u8; 128]],
    train_sign: &[i8],
    ratio: f32,
    mutual: bool,
) -> Vec<Match> {
    let class = |s: &[i8], i: usize| s.get(i).copied().unwrap_or(1) < 0;
    let mut out = Vec::new();
    for neg in [false, true] {
        let qi: Vec<usize> = (0..query.len())
            .filter(|&i| class(query_sign, i) == neg)
            .collect();
        let ti: Vec<usize> = (0..train.len())
            .filter(|&i| class(train_sign, i) == neg)
            .collect();
        let q: Vec<[u8; 128]> = qi.iter().map(|&i| query[i]).collect();
        let t: Vec<[u8; 128]> = ti.iter().map(|&i| train[i]).collect();
        out.extend(
            match_descriptors(&q, &t, ratio, mutual)
                .into_iter()
                .map(|m| Match {
                    query: qi[m.query],
                    train: ti[m.train],
                    distance: m.distance,
                }),
        );
    }
    out.sort_by_key(|m| m.query);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> u8 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 56) as u8
    }

    fn random(n: usize, seed: u64) -> Vec<[u8; 128]> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                let mut d = [0u8; 128];
                d.iter_mut().for_each(|v| *v = lcg(&mut s));
                d
            })
            .collect()
    }

    fn naive(q: &[u8; 128], train: &[[u8; 128]]) -> (usize, u32, u32) {
        let mut v: Vec<(u32, usize)> = train
            .iter()
            .enumerate()
            .map(|(i, t)| {
                let d: u32 = q
                    .iter()
                    .zip(t)
                    .map(|(&a, &b)| (i32::from(a) - i32::from(b)).pow(2) as u32)
                    .sum();
                (d, i)
            })
            .collect();
        v.sort();
        (v[0].1, v[0].0, v[1].0)
    }

    #[test]
    fn knn_agrees_with_naive_on_full_range_values() {
        let q = random(23, 1);
        let t = random(57, 2);
        let (k, _) = knn2(&q, &t, false);
        for (i, qd) in q.iter().enumerate() {
            let (b, d1, d2) = naive(qd, &t);
            assert_eq!(k[i].best, b);
            assert_eq!(k[i].best_d2, d1);
            assert_eq!(k[i].second_d2, d2);
        }
        // The portable kernel agrees with whatever kernel ran.
        let block = [q[0], q[1], q[2], q[3]];
        assert_eq!(dot4_portable(&block, &t[5]), pick_dot4()(&block, &t[5]));
        // The whole-pass kernel gives the per-descriptor products, on extreme values too.
        let mut ext = t.clone();
        ext.push([255u8; 128]);
        ext.push([0u8; 128]);
        let qb = [[255u8; 128], q[1], [0u8; 128], q[3]];
        let (mut fast, mut slow) = (vec![[0u32; 4]; ext.len()], vec![[0u32; 4]; ext.len()]);
        pick_dots4()(&qb, &ext, &mut fast);
        dots4_portable(&qb, &ext, &mut slow);
        assert_eq!(fast, slow);
        assert_eq!(fast[ext.len() - 2][0], 128 * 255 * 255);
    }

    #[test]
    fn ratio_and_mutual() {
        let t = random(50, 3);
        // Queries: noisy copies of train 7 and 9, and one random descriptor.
        let mut q = vec![t[7], t[9]];
        q[0][0] = q[0][0].wrapping_add(3);
        q[1][5] = q[1][5].saturating_sub(2);
        q.extend(random(1, 4));
        let m = match_descriptors(&q, &t, 0.75, true);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].query, m[0].train), (0, 7));
        assert_eq!((m[1].query, m[1].train), (1, 9));
        assert!((m[0].distance - 3.0).abs() < 1e-6);
        // Two identical queries: only one survives the mutual check.
        let q2 = vec![t[7], t[7]];
        assert_eq!(match_descriptors(&q2, &t, 0.75, true).len(), 1);
        assert_eq!(match_descriptors(&q2, &t, 0.75, false).len(), 2);
    }

    #[test]
    fn empty_and_single_train() {
        let t = random(1, 5);
        assert!(match_descriptors(&[], &t, 0.8, false).is_empty());
        assert!(match_descriptors(&t, &[], 0.8, false).is_empty());
        // One train descriptor: no second neighbour, the ratio test cannot pass.
        assert!(match_descriptors(&t, &t, 0.8, false).is_empty());
        assert_eq!(match_descriptors(&t, &t, 1.0, false).len(), 1);
    }
}
