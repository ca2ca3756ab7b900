//! SIFT and SURF keypoints and descriptors, descriptor matching and robust homography
//! estimation, in pure Rust.
//!
//! The public API (kept small):
//! - [`Sift`] with [`SiftParams`]: `detect_and_compute(&GrayImage, Option<Roi>) -> Features`
//! - [`Surf`] with [`SurfParams`]: the same call, the same [`Features`]
//! - [`FeatureKind`]: which detector(s) to run (`sift`, `surf`, `both`), and [`Extractor`]
//!   running them, with [`match_grouped`] matching each descriptor among its own kind
//! - [`match_descriptors`]: k-NN (k = 2) with Lowe's ratio test and optional mutual check
//! - [`find_homography`]: robust homography with an inlier mask

// Index loops mirror the reference formulas; negated comparisons deliberately treat NaN as failure.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

pub mod draw;
pub mod homography;
pub mod matching;
pub mod normalize;
pub mod pooled;
pub mod rng;
pub mod sift;
pub mod similarity;
pub mod surf;

pub use homography::find_homography;
pub use matching::{match_descriptors, match_descriptors_signed};
pub use normalize::{Clahe, Normalize};
pub use pooled::{match_grouped, Extractor, Groups};
pub use sift::{Sift, SiftParams};
pub use similarity::find_similarity;
pub use surf::{Surf, SurfFeatures, SurfParams};

/// A fingerprint of this build's SIFT and normalisation source (computed by the
/// build script): feature caches key on it, so a cache written by a build
/// whose features differ is never read.
pub const SIFT_FINGERPRINT: &str = env!("GLIDEPATH_SIFT_FINGERPRINT");

/// A fingerprint of this build's SURF source (computed by the build script), for SURF
/// feature caches in the way of [`SIFT_FINGERPRINT`].
pub const SURF_FINGERPRINT: &str = env!("GLIDEPATH_SURF_FINGERPRINT");

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum FeatureError {
    /// Fewer correspondences than a homography needs, or all degenerate.
    #[error("no homography: {0}")]
    NoHomography(String),
    /// The input image is unusable (for example zero-sized).
    #[error("bad image: {0}")]
    BadImage(String),
}

/// A rectangular region of interest in pixels, `[x0, y0) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Roi {
    /// Left, inclusive.
    pub x0: u32,
    /// Top, inclusive.
    pub y0: u32,
    /// Right, exclusive.
    pub x1: u32,
    /// Bottom, exclusive.
    pub y1: u32,
}

/// A keypoint, in the input image's pixels (OpenCV conventions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyPoint {
    /// x, pixels.
    pub x: f32,
    /// y, pixels.
    pub y: f32,
    /// Diameter of the meaningful neighbourhood, pixels (OpenCV `size`).
    pub size: f32,
    /// Orientation, degrees in [0, 360).
    pub angle: f32,
    /// Detector response (contrast).
    pub response: f32,
    /// Octave index (-1 for the upsampled octave).
    pub octave: i32,
}

/// Keypoints with their 128-byte descriptors (`descriptors.len() == keypoints.len()`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Features {
    /// The keypoints.
    pub keypoints: Vec<KeyPoint>,
    /// One 128-d descriptor per keypoint, quantised to u8 as OpenCV does.
    pub descriptors: Vec<[u8; 128]>,
}

/// A match between descriptor `query` of the first set and `train` of the second.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Index in the query set.
    pub query: usize,
    /// Index in the train set.
    pub train: usize,
    /// L2 distance between the descriptors.
    pub distance: f32,
}

/// Options for robust homography estimation.
#[derive(Debug, Clone, PartialEq)]
pub struct RansacParams {
    /// Inlier reprojection threshold, pixels (OpenCV's default 3).
    pub threshold: f64,
    /// Maximum iterations.
    pub max_iters: usize,
    /// Confidence, 0.995.
    pub confidence: f64,
    /// Seed of the sampler (results are deterministic for a seed).
    pub seed: u64,
    /// Iterations run even when the adaptive count says fewer would do (200): a
    /// model with many loose inliers can otherwise stop the search before the
    /// best basin is found. A caller whose matches are nearly all inliers (a
    /// tracker's flow) can lower it.
    pub min_iters: usize,
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            threshold: 3.0,
            max_iters: 2000,
            confidence: 0.995,
            seed: 0,
            min_iters: 200,
        }
    }
}

/// A homography `h` (row-major, maps src to dst, `h[2][2] == 1`) and its inliers.
#[derive(Debug, Clone, PartialEq)]
pub struct Homography {
    /// The 3×3 matrix, row-major.
    pub h: [[f64; 3]; 3],
    /// One flag per correspondence.
    pub inliers: Vec<bool>,
}

/// RGB to 8-bit gray with OpenCV's weights (`cvtColor(..., COLOR_RGB2GRAY)`:
/// 0.299 R + 0.587 G + 0.114 B in 14-bit fixed point), so keypoints agree with OpenCV's.
/// (`image`'s own `to_luma8` uses Rec. 709 weights, which shifts SIFT's results.)
pub fn rgb_to_gray(img: &image::RgbImage) -> image::GrayImage {
    let (w, h) = img.dimensions();
    let data = img
        .as_raw()
        .chunks_exact(3)
        .map(|p| {
            let v = u32::from(p[0]) * 4899 + u32::from(p[1]) * 9617 + u32::from(p[2]) * 1868 + 8192;
            (v >> 14).min(255) as u8
        })
        .collect();
    image::GrayImage::from_raw(w, h, data).unwrap_or_else(|| image::GrayImage::new(w, h))
}

/// Which detector(s) to run: SIFT, SURF, or both (each matched within its own kind, the
/// matches pooled).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum FeatureKind {
    /// SIFT only ([`Sift`]).
    #[default]
    Sift,
    /// SURF only ([`Surf`]).
    Surf,
    /// Both detectors.
    Both,
}

impl FeatureKind {
    /// Whether SIFT runs.
    pub fn uses_sift(self) -> bool {
        matches!(self, Self::Sift | Self::Both)
    }

    /// Whether SURF runs.
    pub fn uses_surf(self) -> bool {
        matches!(self, Self::Surf | Self::Both)
    }
}

impl std::fmt::Display for FeatureKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Sift => "sift",
            Self::Surf => "surf",
            Self::Both => "both",
        })
    }
}

impl std::str::FromStr for FeatureKind {
    type Err = String;

    /// `sift`, `surf` or `both` (any case).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "sift" => Ok(Self::Sift),
            "surf" => Ok(Self::Surf),
            "both" => Ok(Self::Both),
            _ => Err(format!(
                "unknown feature kind {s:?}: expected sift, surf or both"
            )),
        }
    }
}

#[cfg(test)]
mod kind_tests {
    use super::FeatureKind;

    #[test]
    fn feature_kind_round_trips() {
        for k in [FeatureKind::Sift, FeatureKind::Surf, FeatureKind::Both] {
            assert_eq!(k.to_string().parse::<FeatureKind>(), Ok(k));
        }
        assert_eq!("SURF".parse::<FeatureKind>(), Ok(FeatureKind::Surf));
        assert!("orb".parse::<FeatureKind>().is_err());
        assert!(FeatureKind::Both.uses_sift() && FeatureKind::Both.uses_surf());
        assert!(!FeatureKind::Sift.uses_surf() && !FeatureKind::Surf.uses_sift());
    }
}
