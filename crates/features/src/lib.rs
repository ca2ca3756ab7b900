//! SIFT keypoints and descriptors, descriptor matching and robust homography
//! estimation, in pure Rust.
//!
//! The public API (kept small):
//! - [`Sift`] with [`SiftParams`]: `detect_and_compute(&GrayImage, Option<Roi>) -> Features`
//! - [`match_descriptors`]: k-NN (k = 2) with Lowe's ratio test and optional mutual check
//! - [`find_homography`]: robust homography with an inlier mask

use image::GrayImage;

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

/// SIFT options; the defaults are OpenCV's.
#[derive(Debug, Clone, PartialEq)]
pub struct SiftParams {
    /// Layers per octave (OpenCV `nOctaveLayers`), 3.
    pub n_octave_layers: usize,
    /// Contrast threshold, 0.04.
    pub contrast_threshold: f32,
    /// Edge threshold, 10.
    pub edge_threshold: f32,
    /// Base σ, 1.6.
    pub sigma: f32,
    /// Whether to start with a 2×-upsampled octave (OpenCV does), true.
    pub upsample: bool,
    /// Keep only the strongest N keypoints, if set.
    pub max_features: Option<usize>,
    /// Worker threads for rayon (1 = single-threaded).
    pub threads: usize,
}

impl Default for SiftParams {
    fn default() -> Self {
        Self {
            n_octave_layers: 3,
            contrast_threshold: 0.04,
            edge_threshold: 10.0,
            sigma: 1.6,
            upsample: true,
            max_features: None,
            threads: 1,
        }
    }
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

/// A SIFT detector with scratch buffers reused across calls.
#[derive(Debug, Clone, Default)]
pub struct Sift {
    params: SiftParams,
}

impl Sift {
    /// A detector with these options.
    pub fn new(params: SiftParams) -> Self {
        Self { params }
    }

    /// The options.
    pub fn params(&self) -> &SiftParams {
        &self.params
    }

    /// Detects keypoints (inside `roi` if given) and computes their descriptors.
    pub fn detect_and_compute(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<Features, FeatureError> {
        let _ = (image, roi);
        Err(FeatureError::BadImage("SIFT not implemented yet".into()))
    }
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

/// Brute-force L2 2-NN matching with Lowe's ratio test (`ratio`, e.g. 0.75) and,
/// if `mutual`, a cross check.
pub fn match_descriptors(
    query: &[[u8; 128]],
    train: &[[u8; 128]],
    ratio: f32,
    mutual: bool,
) -> Vec<Match> {
    let _ = (query, train, ratio, mutual);
    Vec::new()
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
}

impl Default for RansacParams {
    fn default() -> Self {
        Self {
            threshold: 3.0,
            max_iters: 2000,
            confidence: 0.995,
            seed: 0,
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

/// Robustly estimates the homography mapping `src[i]` to `dst[i]`.
pub fn find_homography(
    src: &[[f64; 2]],
    dst: &[[f64; 2]],
    params: &RansacParams,
) -> Result<Homography, FeatureError> {
    let _ = (src, dst, params);
    Err(FeatureError::NoHomography("not implemented yet".into()))
}
