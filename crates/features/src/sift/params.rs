//! SIFT options ([`SiftParams`]) and the fixed constants of OpenCV's implementation.

use crate::normalize::Normalize;

/// SIFT options; the defaults are OpenCV's (`cv::SIFT::create()`).
#[derive(Debug, Clone, PartialEq)]
pub struct SiftParams {
    /// Layers per octave (OpenCV `nOctaveLayers`), 3.
    pub n_octave_layers: usize,
    /// Contrast threshold, 0.04, with OpenCV's meaning: an extremum is kept when its
    /// interpolated DoG value on a [0, 1] image, times `n_octave_layers`, reaches it.
    pub contrast_threshold: f32,
    /// Edge threshold, 10 (ratio of principal curvatures).
    pub edge_threshold: f32,
    /// Base σ, 1.6.
    pub sigma: f32,
    /// Whether to start with a 2×-upsampled octave (OpenCV does), true.
    pub upsample: bool,
    /// Keep only the strongest N keypoints (by response), if set. Ties at the cut are
    /// broken by position, so exactly N are kept.
    pub max_features: Option<usize>,
    /// Worker threads for rayon (1 = single-threaded; a local pool is used otherwise).
    pub threads: usize,
    /// Photometric normalisation of the processed region before the scale space
    /// ([`Normalize::None`], as OpenCV, by default). With a region of interest only
    /// the region grown by its margin is normalised, on its own statistics.
    pub normalize: Normalize,
    /// σ (pixels) of a Gaussian blur of the processed region before normalisation,
    /// 0 (off) by default. It suppresses detail thinner than about σ (sensor noise,
    /// rain streaks) before SIFT's own smoothing.
    pub pre_blur_sigma: f32,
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
            normalize: Normalize::None,
            pre_blur_sigma: 0.0,
        }
    }
}

/// σ assumed for the input image (OpenCV `SIFT_INIT_SIGMA`).
pub(crate) const INIT_SIGMA: f32 = 0.5;
/// Pixels at each octave's border where no extremum is looked for.
pub(crate) const IMG_BORDER: usize = 5;
/// Steps of sub-pixel interpolation at most.
pub(crate) const MAX_INTERP_STEPS: usize = 5;
/// Bins of the orientation histogram.
pub(crate) const ORI_HIST_BINS: usize = 36;
/// Gaussian window of the orientation histogram, in units of the keypoint's σ.
pub(crate) const ORI_SIG_FCTR: f32 = 1.5;
/// Radius of the orientation window, in units of the keypoint's σ.
pub(crate) const ORI_RADIUS: f32 = 3.0 * ORI_SIG_FCTR;
/// Secondary orientation peaks this fraction of the highest make extra keypoints.
pub(crate) const ORI_PEAK_RATIO: f32 = 0.8;
/// Descriptor grid width (4 × 4 cells).
pub(crate) const DESCR_WIDTH: usize = 4;
/// Orientation bins per descriptor cell.
pub(crate) const DESCR_HIST_BINS: usize = 8;
/// Width of one descriptor cell, in units of the keypoint's σ.
pub(crate) const DESCR_SCL_FCTR: f32 = 3.0;
/// Clamp of the normalised descriptor entries.
pub(crate) const DESCR_MAG_THR: f32 = 0.2;
/// Scale from the unit descriptor to bytes.
pub(crate) const INT_DESCR_FCTR: f32 = 512.0;
/// Length of a descriptor.
pub(crate) const DESCR_LEN: usize = DESCR_WIDTH * DESCR_WIDTH * DESCR_HIST_BINS;
