//! The reference library: the paper's "prior knowledge", with SIFT computed once.

use std::path::{Path, PathBuf};

use glidepath_features::{Features, KeyPoint, Sift, SiftParams};
use glidepath_io::{decode_image_bytes, ImageLimits, ReferenceEntry, References};
use image::GrayImage;

use crate::geometry::{is_convex, Quad};
use crate::MonitorError;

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
    /// SIFT keypoints and descriptors.
    pub features: Features,
    /// The grey image, for the photometric check of weak poses (see `detect.weak_min_inliers`).
    pub image: GrayImage,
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
}

impl ReferenceLibrary {
    /// Loads every reference in `refs_dir` listed by `refs` and computes SIFT once.
    ///
    /// A reference that cannot be read, has bad corners, or too few keypoints is
    /// left out and named in `problems`; if none is usable the result is
    /// [`MonitorError::NoReferences`] listing every problem.
    pub fn load(
        refs_dir: &Path,
        refs: &References,
        params: &SiftParams,
    ) -> Result<ReferenceLibrary, MonitorError> {
        Self::load_with_cache(refs_dir, refs, params, false, &ImageLimits::default())
    }

    /// As [`ReferenceLibrary::load`], reading and writing a feature cache in
    /// `refs_dir/.glidepath-cache/` keyed by the file's bytes, the SIFT source
    /// ([`glidepath_features::SIFT_FINGERPRINT`]) and the SIFT options
    /// when `cache` is true (an unwritable directory just disables it). An
    /// image over `limits` (see `run.max_image_megapixels`) is a problem, left
    /// out undecoded.
    pub fn load_with_cache(
        refs_dir: &Path,
        refs: &References,
        params: &SiftParams,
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
            hashes.push((i, fnv1a(&bytes)));
            images.push((i, e.clone(), img));
        }
        let cache_dir = refs_dir.join(".glidepath-cache");
        let mut lib = Self::build(images, params, |i, img| {
            if !cache {
                return None;
            }
            let h = hashes.iter().find(|(j, _)| *j == i).map(|(_, h)| *h)?;
            let key = cache_key(
                h,
                img,
                &reference_params_for(params, img.width(), img.height()),
            );
            Some(cache_dir.join(format!("{key:016x}.sift")))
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
        params: &SiftParams,
    ) -> Result<ReferenceLibrary, MonitorError> {
        let images = images
            .into_iter()
            .enumerate()
            .map(|(i, (e, im))| (i, e, im))
            .collect();
        let lib = Self::build(images, params, |_, _| None)?;
        if lib.references.is_empty() {
            return Err(MonitorError::NoReferences {
                dir: PathBuf::new(),
                problems: lib.problems,
            });
        }
        Ok(lib)
    }

    fn build(
        images: Vec<(usize, ReferenceEntry, GrayImage)>,
        params: &SiftParams,
        cache_path: impl Fn(usize, &GrayImage) -> Option<PathBuf>,
    ) -> Result<ReferenceLibrary, MonitorError> {
        let mut sift = Sift::new(params.clone());
        let mut sift_large = Sift::new(reference_params_for(params, u32::MAX, u32::MAX));
        let mut references = Vec::new();
        let mut problems = Vec::new();
        let mut from_cache = 0;
        for (i, e, img) in images {
            let (w, h) = img.dimensions();
            if w < 8 || h < 8 {
                problems.push(format!("reference {i} ({}): image is {w}x{h}", e.file));
                continue;
            }
            let (corners, has_corners) = match e.corners {
                Some(c) => {
                    if c.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
                        problems.push(format!("reference {i} ({}): corners not finite", e.file));
                        continue;
                    }
                    if !is_convex(&c) {
                        problems.push(format!(
                            "reference {i} ({}): corners do not form a convex quadrilateral \
                             (order: near-left, far-left, far-right, near-right)",
                            e.file
                        ));
                        continue;
                    }
                    (c, true)
                }
                None => {
                    let (wf, hf) = (w as f64, h as f64);
                    // near-left = bottom-left, far-left = top-left, far-right, near-right.
                    ([[0.0, hf], [0.0, 0.0], [wf, 0.0], [wf, hf]], false)
                }
            };
            let path = cache_path(i, &img);
            let cached = path.as_deref().and_then(|p| read_cache(p, w, h));
            let features = match cached {
                Some(f) => {
                    from_cache += 1;
                    f
                }
                None => match if reference_params_for(params, w, h).upsample != params.upsample {
                    &mut sift_large
                } else {
                    &mut sift
                }
                .detect_and_compute(&img, None)
                {
                    Ok(f) => {
                        if let Some(p) = &path {
                            write_cache(p, &f);
                        }
                        f
                    }
                    Err(err) => {
                        problems.push(format!("reference {i} ({}): SIFT failed: {err}", e.file));
                        continue;
                    }
                },
            };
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
                image: img,
            });
        }
        Ok(ReferenceLibrary {
            references,
            problems,
            from_cache,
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

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

fn cache_key(file_hash: u64, img: &GrayImage, params: &SiftParams) -> u64 {
    let mut p = params.clone();
    p.threads = 1;
    let text = format!(
        "v2|{file_hash:016x}|{}x{}|{p:?}|{}|{}",
        img.width(),
        img.height(),
        env!("CARGO_PKG_VERSION"),
        glidepath_features::SIFT_FINGERPRINT
    );
    fnv1a(text.as_bytes())
}

const MAGIC: &[u8; 8] = b"GPSIFT01";

/// The features cached at `path` for a `w` × `h` reference, or None when the
/// file is missing, torn or holds a keypoint no SIFT run on that image can
/// give (a NaN or infinite value, a position off the image, a size that is
/// not positive, an angle outside [0, 360]): such a cache is recomputed and
/// written again instead of trusted.
fn read_cache(path: &Path, w: u32, h: u32) -> Option<Features> {
    let bytes = std::fs::read(path).ok()?;
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return None;
    }
    let n = u64::from_le_bytes(bytes[8..16].try_into().ok()?) as usize;
    let rec = 6 * 4 + 128;
    if bytes.len() != 16 + n.checked_mul(rec)? {
        return None;
    }
    let mut f = Features::default();
    for k in 0..n {
        let b = &bytes[16 + k * rec..16 + (k + 1) * rec];
        let g = |j: usize| -> Option<[u8; 4]> { b[j * 4..j * 4 + 4].try_into().ok() };
        f.keypoints.push(KeyPoint {
            x: f32::from_le_bytes(g(0)?),
            y: f32::from_le_bytes(g(1)?),
            size: f32::from_le_bytes(g(2)?),
            angle: f32::from_le_bytes(g(3)?),
            response: f32::from_le_bytes(g(4)?),
            octave: i32::from_le_bytes(g(5)?),
        });
        let mut d = [0u8; 128];
        d.copy_from_slice(&b[24..]);
        f.descriptors.push(d);
    }
    f.keypoints
        .iter()
        .all(|k| plausible_keypoint(k, w, h))
        .then_some(f)
}

/// Whether `k` could come from SIFT on a `w` × `h` image.
fn plausible_keypoint(k: &KeyPoint, w: u32, h: u32) -> bool {
    let finite = [k.x, k.y, k.size, k.angle, k.response]
        .iter()
        .all(|v| v.is_finite());
    finite
        && (0.0..=w as f32).contains(&k.x)
        && (0.0..=h as f32).contains(&k.y)
        && k.size > 0.0
        && (0.0..=360.0).contains(&k.angle)
}

fn write_cache(path: &Path, f: &Features) {
    let mut out = Vec::with_capacity(16 + f.keypoints.len() * 152);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(f.keypoints.len() as u64).to_le_bytes());
    for (k, d) in f.keypoints.iter().zip(&f.descriptors) {
        for v in [k.x, k.y, k.size, k.angle, k.response] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&k.octave.to_le_bytes());
        out.extend_from_slice(d);
    }
    if let Some(dir) = path.parent() {
        if std::fs::create_dir_all(dir).is_err() {
            return;
        }
    }
    // Write to a temporary name then rename, so a crash never leaves a torn cache.
    let tmp = path.with_extension("tmp");
    if std::fs::write(&tmp, &out).is_ok() && std::fs::rename(&tmp, path).is_err() {
        let _ = std::fs::remove_file(&tmp);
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
    fn cache_key_changes_with_the_normalisation() {
        let img = GrayImage::new(32, 16);
        let none = SiftParams::default();
        let clahe = SiftParams {
            normalize: glidepath_features::Normalize::Clahe(glidepath_features::Clahe::default()),
            ..SiftParams::default()
        };
        let clahe2 = SiftParams {
            normalize: glidepath_features::Normalize::Clahe(glidepath_features::Clahe {
                tile_px: 64,
                clip_limit: 2.0,
            }),
            ..SiftParams::default()
        };
        let blur = SiftParams {
            pre_blur_sigma: 1.0,
            ..clahe.clone()
        };
        let keys: Vec<u64> = [&none, &clahe, &clahe2, &blur]
            .iter()
            .map(|p| cache_key(1, &img, p))
            .collect();
        for i in 0..keys.len() {
            for j in i + 1..keys.len() {
                assert_ne!(keys[i], keys[j], "options {i} and {j} share a cache key");
            }
        }
        // Threads do not change the features, so they share the key.
        let threaded = SiftParams {
            threads: 4,
            ..clahe.clone()
        };
        assert_eq!(cache_key(1, &img, &threaded), keys[1]);
    }

    #[test]
    fn cache_round_trip() {
        let dir = std::env::temp_dir().join(format!("gp-mon-cache-{}", std::process::id()));
        let p = dir.join("x.sift");
        let f = Features {
            keypoints: vec![KeyPoint {
                x: 1.5,
                y: 2.5,
                size: 3.0,
                angle: 90.0,
                response: 0.1,
                octave: -1,
            }],
            descriptors: vec![[7u8; 128]],
        };
        write_cache(&p, &f);
        assert_eq!(read_cache(&p, 8, 8), Some(f.clone()));
        std::fs::write(&p, b"GPSIFT01garbage").unwrap();
        assert_eq!(read_cache(&p, 8, 8), None);
        // A cache that no SIFT run on the image could have written is not
        // trusted: NaN or infinite values, a position off the image, a bad
        // size or angle.
        let bad: [fn(&mut KeyPoint); 6] = [
            |k| k.x = f32::NAN,
            |k| k.response = f32::INFINITY,
            |k| k.y = 9.0,
            |k| k.x = -0.5,
            |k| k.size = 0.0,
            |k| k.angle = 400.0,
        ];
        for (i, spoil) in bad.iter().enumerate() {
            let mut g = f.clone();
            spoil(&mut g.keypoints[0]);
            write_cache(&p, &g);
            assert_eq!(
                read_cache(&p, 8, 8),
                None,
                "spoilt keypoint {i} was trusted"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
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
