//! The reference library: the paper's "prior knowledge", with its features computed once.

use std::path::{Path, PathBuf};

use glidepath_features::{Extractor, FeatureKind, Features, Groups, Sift, SiftParams, SurfParams};
use glidepath_io::{decode_image_bytes, ImageLimits, ReferenceEntry, References};
use image::GrayImage;

use crate::geometry::{is_convex, Quad};
use crate::{feature_cache, MonitorError};

/// References whose longer side is at least this many pixels skip SIFT's 2×
/// first octave even when the options ask for it (as frames do at the default
/// `sift.upsample_below_px`): on a full-frame 1280×720 reference the doubled
/// octave alone is a 2560×1440 pyramid of about 160 MB for little gain.
pub const REFERENCE_UPSAMPLE_BELOW_PX: u32 = 800;

/// The SIFT options for one reference image of size `w`×`h`.
pub fn reference_params_for(params: &SiftParams, w: u32, h: u32) -> SiftParams {
    let mut p = params.clone();
    if w.max(h) >= REFERENCE_UPSAMPLE_BELOW_PX {
        p.upsample = false;
    }
    p
}

/// Fewest keypoints a reference must have to be usable.
pub const MIN_REFERENCE_KEYPOINTS: usize = 8;

/// One usable reference image with its features.
#[derive(Debug, Clone)]
pub struct Reference {
    /// Index in `references.json`.
    pub index: usize,
    /// The image file, relative to `refs/`.
    pub file: String,
    /// Distance to the landing point when it was taken, metres, or -1.
    pub distance_m: f64,
    /// The runway polygon in the reference (or the whole image when `has_corners` is false).
    pub corners: Quad,
    /// Whether `corners` came from references.json.
    pub has_corners: bool,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Keypoints and descriptors: SIFT's, then SURF's (see `groups`).
    pub features: Features,
    /// Where each detector's features end in `features` (they match only their own kind).
    pub groups: Groups,
    /// The grey image, for the photometric check of weak poses (see `detect.weak_min_inliers`).
    pub image: GrayImage,
}

/// What features the references get: the detector(s) and each one's options.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureOptions {
    /// SIFT, SURF or both.
    pub kind: FeatureKind,
    /// SIFT's options; their normalisation and pre-blur also prepare SURF's input.
    pub sift: SiftParams,
    /// SURF's options.
    pub surf: SurfParams,
}

impl From<&SiftParams> for FeatureOptions {
    /// SIFT only, with these options.
    fn from(p: &SiftParams) -> Self {
        Self {
            kind: FeatureKind::Sift,
            sift: p.clone(),
            surf: SurfParams::default(),
        }
    }
}

/// All usable references, and what was wrong with the others.
#[derive(Debug, Clone)]
pub struct ReferenceLibrary {
    /// The usable references, in references.json order.
    pub references: Vec<Reference>,
    /// One message per reference left out, naming it.
    pub problems: Vec<String>,
    /// How many references were read from the cache rather than computed.
    pub from_cache: usize,
    /// The detector(s) the features were computed with.
    pub kind: FeatureKind,
}

impl ReferenceLibrary {
    /// Loads every reference in `refs_dir` listed by `refs` and computes its features
    /// once (SIFT only when given [`SiftParams`]).
    ///
    /// A reference that cannot be read, has bad corners, or too few keypoints is
    /// left out and named in `problems`; if none is usable the result is
    /// [`MonitorError::NoReferences`] listing every problem.
    pub fn load(
        refs_dir: &Path,
        refs: &References,
        options: impl Into<FeatureOptions>,
    ) -> Result<ReferenceLibrary, MonitorError> {
        Self::load_with_cache(refs_dir, refs, options, false, &ImageLimits::default())
    }

    /// As [`ReferenceLibrary::load`], reading and writing a feature cache in
    /// `refs_dir/.glidepath-cache/` keyed by the file's bytes, the detector's source
    /// ([`glidepath_features::SIFT_FINGERPRINT`], [`glidepath_features::SURF_FINGERPRINT`])
    /// and its options when `cache` is true (an unwritable directory just disables it).
    /// An image over `limits` (see `run.max_image_megapixels`) is a problem, left out
    /// undecoded.
    pub fn load_with_cache(
        refs_dir: &Path,
        refs: &References,
        options: impl Into<FeatureOptions>,
        cache: bool,
        limits: &ImageLimits,
    ) -> Result<ReferenceLibrary, MonitorError> {
        let mut images = Vec::new();
        let mut problems = Vec::new();
        let mut hashes = Vec::new();
        for (i, e) in refs.references.iter().enumerate() {
            let path = refs_dir.join(&e.file);
            let bytes = match std::fs::read(&path) {
                Ok(b) => b,
                Err(err) => {
                    problems.push(format!("reference {i} ({}): {err}", path.display()));
                    continue;
                }
            };
            // Grey with the frames' weights (BT.601, as OpenCV), not `image`'s Rec. 709.
            let img = match decode_image_bytes(&path, &bytes, limits) {
                Ok(im) => glidepath_features::rgb_to_gray(&im.to_rgb8()),
                Err(err) => {
                    problems.push(format!("reference {i}: {err}"));
                    continue;
                }
            };
            hashes.push((i, feature_cache::fnv1a(&bytes)));
            images.push((i, e.clone(), img));
        }
        let cache_dir = refs_dir.join(".glidepath-cache");
        let mut lib = Self::build(images, &options.into(), |i| {
            let h = hashes.iter().find(|(j, _)| *j == i).map(|(_, h)| *h)?;
            cache.then_some((cache_dir.as_path(), h))
        })?;
        lib.problems.splice(0..0, problems);
        if lib.references.is_empty() {
            return Err(MonitorError::NoReferences {
                dir: refs_dir.to_path_buf(),
                problems: lib.problems,
            });
        }
        Ok(lib)
    }

    /// Builds a library from decoded images (no files); used by tests and by callers
    /// that already hold the images. Errors as [`ReferenceLibrary::load`].
    pub fn from_images(
        images: Vec<(ReferenceEntry, GrayImage)>,
        options: impl Into<FeatureOptions>,
    ) -> Result<ReferenceLibrary, MonitorError> {
        let images = images
            .into_iter()
            .enumerate()
            .map(|(i, (e, im))| (i, e, im))
            .collect();
        let lib = Self::build(images, &options.into(), |_| None)?;
        if lib.references.is_empty() {
            return Err(MonitorError::NoReferences {
                dir: PathBuf::new(),
                problems: lib.problems,
            });
        }
        Ok(lib)
    }

    fn build<'a>(
        images: Vec<(usize, ReferenceEntry, GrayImage)>,
        options: &FeatureOptions,
        cache: impl Fn(usize) -> Option<(&'a Path, u64)>,
    ) -> Result<ReferenceLibrary, MonitorError> {
        let mut detectors = Detectors::new(options);
        let mut references = Vec::new();
        let mut problems = Vec::new();
        let mut from_cache = 0;
        for (i, e, img) in images {
            let (w, h) = img.dimensions();
            if w < 8 || h < 8 {
                problems.push(format!("reference {i} ({}): image is {w}x{h}", e.file));
                continue;
            }
            let (corners, has_corners) = match polygon(&e, w, h) {
                Ok(c) => c,
                Err(why) => {
                    problems.push(format!("reference {i} ({}): {why}", e.file));
                    continue;
                }
            };
            let (features, groups, cached) = match detectors.describe(&img, cache(i)) {
                Ok(f) => f,
                Err(err) => {
                    problems.push(format!("reference {i} ({}): {err}", e.file));
                    continue;
                }
            };
            from_cache += usize::from(cached);
            if features.keypoints.len() < MIN_REFERENCE_KEYPOINTS {
                problems.push(format!(
                    "reference {i} ({}): only {} keypoints (at least {MIN_REFERENCE_KEYPOINTS} needed)",
                    e.file,
                    features.keypoints.len()
                ));
                continue;
            }
            references.push(Reference {
                index: i,
                file: e.file.clone(),
                distance_m: e.distance_m,
                corners,
                has_corners,
                width: w,
                height: h,
                features,
                groups,
                image: img,
            });
        }
        Ok(ReferenceLibrary {
            references,
            problems,
            from_cache,
            kind: detectors.options.kind,
        })
    }

    /// Total keypoints over all references.
    pub fn total_keypoints(&self) -> usize {
        self.references
            .iter()
            .map(|r| r.features.keypoints.len())
            .sum()
    }
}

/// The runway polygon of a reference: its corners checked, or the whole image.
fn polygon(e: &ReferenceEntry, w: u32, h: u32) -> Result<(Quad, bool), &'static str> {
    match e.corners {
        Some(c) => {
            if c.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
                return Err("corners not finite");
            }
            if !is_convex(&c) {
                return Err("corners do not form a convex quadrilateral \
                     (order: near-left, far-left, far-right, near-right)");
            }
            Ok((c, true))
        }
        None => {
            let (wf, hf) = (w as f64, h as f64);
            // near-left = bottom-left, far-left = top-left, far-right, near-right.
            Ok(([[0.0, hf], [0.0, 0.0], [wf, 0.0], [wf, hf]], false))
        }
    }
}

/// The references' detectors: SIFT at the options' octave, SIFT for large images (no
/// doubled octave), SURF.
struct Detectors {
    options: FeatureOptions,
    sift: Sift,
    sift_large: Sift,
    surf: Extractor,
}

impl Detectors {
    fn new(o: &FeatureOptions) -> Self {
        Self {
            options: o.clone(),
            sift: Sift::new(o.sift.clone()),
            sift_large: Sift::new(reference_params_for(&o.sift, u32::MAX, u32::MAX)),
            surf: Extractor::new(FeatureKind::Surf, o.sift.clone(), o.surf.clone()),
        }
    }

    /// The features of one reference (SIFT's then SURF's), their groups, and whether all
    /// came from the cache (`cache`: its folder and the file's hash).
    fn describe(
        &mut self,
        img: &GrayImage,
        cache: Option<(&Path, u64)>,
    ) -> Result<(Features, Groups, bool), String> {
        let kind = self.options.kind;
        let (mut f, mut cached) = (Features::default(), true);
        if kind.uses_sift() {
            let (s, hit) = self.sift_of(img, cache)?;
            f = s;
            cached &= hit;
        }
        let sift = f.keypoints.len();
        let mut neg = 0;
        if kind.uses_surf() {
            let (u, n, hit) = self.surf_of(img, cache)?;
            f.keypoints.extend(u.keypoints);
            f.descriptors.extend(u.descriptors);
            neg = n;
            cached &= hit;
        }
        Ok((f, Groups::new(sift, neg), cached && cache.is_some()))
    }

    fn sift_of(
        &mut self,
        img: &GrayImage,
        cache: Option<(&Path, u64)>,
    ) -> Result<(Features, bool), String> {
        let (w, h) = img.dimensions();
        let params = reference_params_for(&self.options.sift, w, h);
        let path = cache.map(|(dir, hash)| feature_cache::sift_path(dir, hash, img, &params));
        if let Some(f) = path
            .as_deref()
            .and_then(|p| feature_cache::read_sift(p, w, h))
        {
            return Ok((f, true));
        }
        let sift = if params.upsample != self.options.sift.upsample {
            &mut self.sift_large
        } else {
            &mut self.sift
        };
        let f = sift
            .detect_and_compute(img, None)
            .map_err(|e| format!("SIFT failed: {e}"))?;
        if let Some(p) = &path {
            feature_cache::write_sift(p, &f);
        }
        Ok((f, false))
    }

    fn surf_of(
        &mut self,
        img: &GrayImage,
        cache: Option<(&Path, u64)>,
    ) -> Result<(Features, usize, bool), String> {
        let (w, h) = img.dimensions();
        let o = &self.options;
        let path =
            cache.map(|(dir, hash)| feature_cache::surf_path(dir, hash, img, &o.surf, &o.sift));
        if let Some((f, neg)) = path
            .as_deref()
            .and_then(|p| feature_cache::read_surf(p, w, h))
        {
            return Ok((f, neg, true));
        }
        let (f, groups) = self
            .surf
            .detect_and_compute(img, None)
            .map_err(|e| format!("SURF failed: {e}"))?;
        let neg = groups.ranges(f.keypoints.len())[1].len();
        if let Some(p) = &path {
            feature_cache::write_surf(p, &f, neg);
        }
        Ok((f, neg, false))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn large_references_skip_the_doubled_octave() {
        let p = SiftParams {
            upsample: true,
            ..SiftParams::default()
        };
        assert!(reference_params_for(&p, 640, 360).upsample);
        assert!(!reference_params_for(&p, 1280, 720).upsample);
        assert!(!reference_params_for(&p, 300, 900).upsample);
    }

    #[test]
    fn bad_corners_are_named_and_no_usable_reference_is_an_error() {
        let img = GrayImage::from_fn(64, 64, |x, y| image::Luma([((x * 7 + y * 13) % 255) as u8]));
        let e = ReferenceEntry {
            file: "bow.png".into(),
            distance_m: 500.0,
            corners: Some([[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]),
        };
        let err = ReferenceLibrary::from_images(vec![(e, img)], &SiftParams::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("bow.png"), "{err}");
        assert!(err.contains("convex"), "{err}");
    }

    #[test]
    fn missing_file_is_named() {
        let refs = References {
            references: vec![ReferenceEntry {
                file: "nope.png".into(),
                distance_m: -1.0,
                corners: None,
            }],
        };
        let err =
            ReferenceLibrary::load(Path::new("/nonexistent-dir"), &refs, &SiftParams::default())
                .unwrap_err()
                .to_string();
        assert!(err.contains("nope.png"), "{err}");
    }

    #[test]
    fn an_image_over_the_size_limit_is_named_and_not_decoded() {
        let dir = std::env::temp_dir().join(format!("gp-lib-limit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).ok();
        let img = GrayImage::from_fn(64, 48, |x, y| image::Luma([((x * 7 + y * 13) % 255) as u8]));
        assert!(img.save(dir.join("r.png")).is_ok());
        let refs = References {
            references: vec![ReferenceEntry {
                file: "r.png".into(),
                distance_m: -1.0,
                corners: None,
            }],
        };
        let limits = ImageLimits { max_pixels: 1000 };
        let err =
            ReferenceLibrary::load_with_cache(&dir, &refs, &SiftParams::default(), false, &limits)
                .map(|_| ())
                .unwrap_err()
                .to_string();
        assert!(
            err.contains("r.png") && err.contains("64x48") && err.contains("limit"),
            "{err}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
