//! SURF options ([`SurfParams`]) and the fixed constants of the method (Bay et al. 2008).

/// SURF options. The defaults follow the paper: 4 octaves of 4 intervals, the 64-D
/// rotation-invariant descriptor, sampling step 1 in the first octave doubling per
/// octave.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfParams {
    /// Threshold on the approximated Hessian determinant (filter responses normalised by
    /// the filter area, image intensities in 0..=255), 50. Lower finds more, weaker
    /// blobs: on graf 1→2, 100 gives 331 correct matches, 50 gives 464 and 25 gives
    /// 577, at 0.25×, 0.36× and 0.52× SIFT's time on a 1280 × 720 frame.
    pub hessian_threshold: f32,
    /// Octaves, 4 (filter sizes 9…27, 15…51, 27…99, 51…195).
    pub octaves: usize,
    /// Intervals (filter sizes) per octave, 4; maxima are looked for in the inner
    /// `intervals − 2`. At least 3.
    pub intervals: usize,
    /// Sampling step of the first octave in pixels, 1; it doubles every octave.
    pub init_step: usize,
    /// The 128-D extended descriptor (sums split by the sign of the other derivative)
    /// instead of the 64-D one.
    pub extended: bool,
    /// Upright SURF (U-SURF): no orientation assignment, every keypoint at angle 0.
    pub upright: bool,
    /// Keep only the strongest N keypoints (by response), if set.
    pub max_features: Option<usize>,
}

impl Default for SurfParams {
    fn default() -> Self {
        Self {
            hessian_threshold: 50.0,
            octaves: 4,
            intervals: 4,
            init_step: 1,
            extended: false,
            upright: false,
            max_features: None,
        }
    }
}

/// Scale σ of the smallest (9 × 9) filter: it approximates a Gaussian second derivative
/// with σ = 1.2, and a filter of size L has scale `s = 1.2 · L / 9`.
pub(crate) const BASE_SCALE: f32 = 1.2;
/// Size of the smallest filter.
pub(crate) const BASE_SIZE: usize = 9;
/// Relative weight of the Dxy box response in the determinant (`0.9`, from the
/// Frobenius norms of the Gaussian and the box kernels).
pub(crate) const DXY_WEIGHT: f32 = 0.9;
/// Orientation: radius of the circular neighbourhood, in units of the scale s.
pub(crate) const ORI_RADIUS: f32 = 6.0;
/// Orientation: σ of the Gaussian weighting, in units of s.
pub(crate) const ORI_SIGMA: f32 = 2.0;
/// Orientation: side of the Haar wavelets, in units of s.
pub(crate) const ORI_HAAR: f32 = 4.0;
/// Orientation: width of the sliding window, radians (π/3).
pub(crate) const ORI_WINDOW: f32 = std::f32::consts::FRAC_PI_3;
/// Descriptor: subregions per side (4 × 4).
pub(crate) const DESC_REGIONS: usize = 4;
/// Descriptor: samples per subregion side (5 × 5), spaced s apart.
pub(crate) const DESC_SAMPLES: usize = 5;
/// Descriptor: side of the Haar wavelets, in units of s.
pub(crate) const DESC_HAAR: f32 = 2.0;
/// Descriptor: σ of the Gaussian weighting, in units of s.
pub(crate) const DESC_SIGMA: f32 = 3.3;
/// Quantisation of the unit-length float descriptor to bytes: `byte = 128 + 255 · v`
/// clamped to 0..=255. A common offset leaves L2 distances unchanged; the factor 255
/// keeps the components' range [−0.5, 0.5] (outside it is rare) at full resolution.
pub(crate) const QUANT_SCALE: f32 = 255.0;
/// Quantisation offset (see [`QUANT_SCALE`]).
pub(crate) const QUANT_OFFSET: f32 = 128.0;
