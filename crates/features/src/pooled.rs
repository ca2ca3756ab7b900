//! SIFT, SURF or both behind one call ([`Extractor`]), and matching that keeps each
//! descriptor among its own kind ([`match_grouped`]).
//!
//! The two detectors' descriptors live in different spaces (SIFT's are gradient
//! histograms scaled to 512, SURF's Haar sums scaled to 255 about 128), so a SIFT
//! descriptor is never compared with a SURF one. SURF's keypoints are further split by
//! the sign of their Laplacian (a bright blob never matches a dark one, Bay et al. 2008,
//! §4.3). One feature set therefore holds up to three groups, in this order: SIFT's,
//! SURF's with a negative Laplacian, SURF's with a positive one. [`Groups`] says where
//! each ends.

use std::ops::Range;

use image::GrayImage;

use crate::matching::match_descriptors;
use crate::{FeatureError, FeatureKind, Features, Match, Roi, Sift, SiftParams, Surf, SurfParams};

/// Where the groups of a feature set end: `[0, sift)` are SIFT's, `[sift, surf_neg)`
/// SURF's with a negative Laplacian, `[surf_neg, len)` SURF's with a positive one.
///
/// ```
/// use glidepath_features::Groups;
/// let g = Groups::sift_only(5);
/// assert_eq!(g.ranges(5), [0..5, 5..5, 5..5]);
/// assert_eq!(g.group_of(4), 0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Groups {
    sift: usize,
    surf_neg: usize,
}

impl Groups {
    /// A set of `n` SIFT features.
    pub fn sift_only(n: usize) -> Self {
        Self {
            sift: n,
            surf_neg: n,
        }
    }

    /// `sift` SIFT features, then `neg` SURF features with a negative Laplacian, then
    /// the rest SURF with a positive one.
    pub fn new(sift: usize, neg: usize) -> Self {
        Self {
            sift,
            surf_neg: sift + neg,
        }
    }

    /// The three index ranges of a set of `len` features (clamped to `len`).
    pub fn ranges(&self, len: usize) -> [Range<usize>; 3] {
        let a = self.sift.min(len);
        let b = self.surf_neg.clamp(a, len);
        [0..a, a..b, b..len]
    }

    /// The group (0 SIFT, 1 SURF negative, 2 SURF positive) of feature `i`.
    pub fn group_of(&self, i: usize) -> u8 {
        if i < self.sift {
            0
        } else if i < self.surf_neg {
            1
        } else {
            2
        }
    }

    /// The groups of the subset of a set's features kept by `keep` (in order), as
    /// [`Features`] filtered by the same mask are.
    pub fn filtered(&self, keep: impl Iterator<Item = bool>) -> Self {
        let (mut sift, mut neg) = (0, 0);
        for (i, k) in keep.enumerate() {
            if k {
                match self.group_of(i) {
                    0 => sift += 1,
                    1 => neg += 1,
                    _ => {}
                }
            }
        }
        Self::new(sift, neg)
    }
}

/// Matches `query` against `train` ([`match_descriptors`]) group by group, with indices
/// into the whole sets. For two SIFT-only sets this is `match_descriptors` itself.
pub fn match_grouped(
    query: &[[u8; 128]],
    query_groups: Groups,
    train: &[[u8; 128]],
    train_groups: Groups,
    ratio: f32,
    mutual: bool,
) -> Vec<Match> {
    let qr = query_groups.ranges(query.len());
    let tr = train_groups.ranges(train.len());
    let mut out = Vec::new();
    for (q, t) in qr.into_iter().zip(tr) {
        if q.is_empty() || t.is_empty() {
            continue;
        }
        let (q0, t0) = (q.start, t.start);
        out.extend(
            match_descriptors(&query[q], &train[t], ratio, mutual)
                .into_iter()
                .map(|m| Match {
                    query: m.query + q0,
                    train: m.train + t0,
                    distance: m.distance,
                }),
        );
    }
    out
}

/// The detector(s) a [`FeatureKind`] names, with their scratch buffers. SURF sees the
/// image after SIFT's normalisation and pre-blur ([`SiftParams::normalize`],
/// [`SiftParams::pre_blur_sigma`]), so both detectors look at the same picture.
#[derive(Debug, Clone)]
pub struct Extractor {
    kind: FeatureKind,
    sift: Sift,
    surf: Surf,
    prepared: GrayImage,
}

impl Extractor {
    /// An extractor of `kind`; the options of a detector the kind does not use are
    /// ignored.
    pub fn new(kind: FeatureKind, sift: SiftParams, surf: SurfParams) -> Self {
        Self {
            kind,
            sift: Sift::new(sift),
            surf: Surf::new(surf),
            prepared: GrayImage::new(0, 0),
        }
    }

    /// The kind.
    pub fn kind(&self) -> FeatureKind {
        self.kind
    }

    /// Detects and describes `image` (inside `roi` if given): SIFT's features first, then
    /// SURF's by the sign of the Laplacian, with the [`Groups`] that say where each ends.
    pub fn detect_and_compute(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<(Features, Groups), FeatureError> {
        let mut f = if self.kind.uses_sift() {
            self.sift.detect_and_compute(image, roi)?
        } else {
            Features::default()
        };
        let sift = f.keypoints.len();
        if !self.kind.uses_surf() {
            return Ok((f, Groups::sift_only(sift)));
        }
        let (surf, neg) = self.surf_sorted(image, roi)?;
        f.keypoints.extend(surf.keypoints);
        f.descriptors.extend(surf.descriptors);
        Ok((f, Groups::new(sift, neg)))
    }

    /// SURF's features on the normalised image, those with a negative Laplacian first,
    /// and how many they are.
    fn surf_sorted(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<(Features, usize), FeatureError> {
        let p = self.sift.params();
        let (normalize, blur) = (p.normalize, p.pre_blur_sigma);
        let s = if normalize == crate::Normalize::None && !(blur > 0.0) {
            self.surf.detect_and_compute_signed(image, roi)?
        } else {
            self.prepared.clone_from(image);
            let (w, h) = (image.width() as usize, image.height() as usize);
            if blur > 0.0 {
                crate::normalize::gaussian_blur_raw(&mut self.prepared, w, h, blur);
            }
            normalize.apply_raw(&mut self.prepared, w, h);
            self.surf.detect_and_compute_signed(&self.prepared, roi)?
        };
        Ok(sorted_by_sign(s))
    }
}

/// SURF features reordered so that those with a negative Laplacian come first (each
/// group keeps its order), and how many those are.
fn sorted_by_sign(s: crate::SurfFeatures) -> (Features, usize) {
    let neg = |i: usize| s.laplacian.get(i).copied().unwrap_or(1) < 0;
    let n = s.features.keypoints.len();
    let order: Vec<usize> = (0..n)
        .filter(|&i| neg(i))
        .chain((0..n).filter(|&i| !neg(i)))
        .collect();
    let count = (0..n).filter(|&i| neg(i)).count();
    let f = Features {
        keypoints: order.iter().map(|&i| s.features.keypoints[i]).collect(),
        descriptors: order.iter().map(|&i| s.features.descriptors[i]).collect(),
    };
    (f, count)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::match_descriptors_signed;

    fn blobs(w: u32, h: u32, seed: u64) -> GrayImage {
        let mut s = seed;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let spots: Vec<(f32, f32, f32, f32)> = (0..60)
            .map(|_| {
                let r = next();
                (
                    (r % w as u64) as f32,
                    ((r >> 16) % h as u64) as f32,
                    2.0 + ((r >> 32) % 6) as f32,
                    if (r >> 40) & 1 == 0 { 90.0 } else { -90.0 },
                )
            })
            .collect();
        GrayImage::from_fn(w, h, |x, y| {
            let mut v = 128.0f32;
            for &(cx, cy, sg, a) in &spots {
                let d2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
                v += a * (-d2 / (2.0 * sg * sg)).exp();
            }
            image::Luma([v.clamp(0.0, 255.0) as u8])
        })
    }

    #[test]
    fn sift_only_groups_match_as_the_plain_matcher_does() {
        let a = blobs(160, 120, 7);
        let b = blobs(160, 120, 7);
        let mut x = Extractor::new(
            FeatureKind::Sift,
            SiftParams::default(),
            SurfParams::default(),
        );
        let (fa, ga) = x.detect_and_compute(&a, None).expect("sift");
        let (fb, gb) = x.detect_and_compute(&b, None).expect("sift");
        assert!(fa.keypoints.len() > 10, "{}", fa.keypoints.len());
        assert_eq!(ga, Groups::sift_only(fa.keypoints.len()));
        let plain = match_descriptors(&fa.descriptors, &fb.descriptors, 0.8, false);
        let grouped = match_grouped(&fa.descriptors, ga, &fb.descriptors, gb, 0.8, false);
        assert_eq!(plain, grouped);
    }

    #[test]
    fn both_keeps_sift_first_and_matches_surf_only_with_surf_of_the_same_sign() {
        let img = blobs(200, 150, 3);
        let mut x = Extractor::new(
            FeatureKind::Both,
            SiftParams::default(),
            SurfParams::default(),
        );
        let (f, g) = x.detect_and_compute(&img, None).expect("both");
        let mut sift = Sift::new(SiftParams::default());
        let s = sift.detect_and_compute(&img, None).expect("sift");
        let mut surf = Surf::new(SurfParams::default());
        let u = surf.detect_and_compute_signed(&img, None).expect("surf");
        let [r0, r1, r2] = g.ranges(f.keypoints.len());
        assert_eq!(f.keypoints[r0.clone()], s.keypoints[..]);
        assert_eq!(r1.len() + r2.len(), u.features.keypoints.len());
        let negs = u.laplacian.iter().filter(|&&l| l < 0).count();
        assert!(
            negs > 0 && negs < u.laplacian.len(),
            "both signs present: {negs}"
        );
        assert_eq!(r1.len(), negs);
        // The image matched with itself: every match stays in its group, and the SURF
        // part equals the signed matcher's.
        let m = match_grouped(&f.descriptors, g, &f.descriptors, g, 0.8, false);
        assert!(m.iter().all(|m| g.group_of(m.query) == g.group_of(m.train)));
        let surf_part = m.iter().filter(|m| m.query >= r0.end).count();
        let signed = match_descriptors_signed(
            &u.features.descriptors,
            &u.laplacian,
            &u.features.descriptors,
            &u.laplacian,
            0.8,
            false,
        );
        assert_eq!(surf_part, signed.len());
        assert!(surf_part > 0);
    }

    #[test]
    fn groups_of_a_filtered_set_count_what_was_kept() {
        let g = Groups::new(3, 2);
        let keep = [true, false, true, false, true, true, false];
        let f = g.filtered(keep.iter().copied());
        assert_eq!(f.ranges(4), [0..2, 2..3, 3..4]);
        assert_eq!(Groups::sift_only(4).ranges(2), [0..2, 2..2, 2..2]);
    }
}
