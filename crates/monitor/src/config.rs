//! `glidepath.toml`: every tunable of the monitor, with principled defaults.
//!
//! Every table and key is optional; unknown keys are an error that names the
//! key and its line, so a typo never silently falls back to a default.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::MonitorError;

/// The frame width `sift.max_frame_features` is stated for: a frame searched
/// wider gets the budget grown with the area (see [`Config::effective`]).
pub const BUDGET_WIDTH_PX: u32 = 1280;

/// The whole monitor configuration (`glidepath.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Worker threads for SIFT (1 = one core, the benchmark setting).
    pub threads: usize,
    /// Which keypoint detector(s) run: SIFT, SURF or both.
    pub features: FeaturesConfig,
    /// SIFT options for references and frames (the keypoint budgets and the
    /// normalisation also apply to SURF).
    pub sift: SiftConfig,
    /// Detection: matching, homography and geometric sanity checks.
    pub detect: DetectConfig,
    /// Tracking between detections.
    pub track: TrackConfig,
    /// The land/abort decision.
    pub decision: DecisionConfig,
    /// Activation and telemetry handling.
    pub telemetry: TelemetryConfig,
    /// Vision-only position relative to the runway from each detected polygon.
    pub pose: PoseConfig,
    /// How the frames relate to each other (a video, or independent stills)
    /// and the decoded-size limit of the run's images.
    pub run: RunConfig,
}

/// How the frames of a run relate to each other, and how large its images may be.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// Whether every frame is an independent image (photographs seconds
    /// apart, a shuffled test set): then nothing is carried from one frame to
    /// the next, no track, keyframe, pooled matches or prior, and SIFT runs
    /// on the whole frame at its full size. The decision counter still runs
    /// over the frames. `"auto"` (the default): stills when the frames carry
    /// no clock; see [`Stills`].
    pub stills: Stills,
    /// The decoded-size limit for frames and references, in megapixels
    /// (width × height / 10⁶), checked on the file's header before decoding:
    /// a larger image is an error naming it, its size and the limit.
    pub max_image_megapixels: f64,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            stills: Stills::Auto,
            max_image_megapixels: glidepath_io::DEFAULT_MAX_IMAGE_PIXELS as f64 / 1e6,
        }
    }
}

/// How the frames of a run relate to each other: `true`, `false` or
/// `"auto"` in the config.
///
/// A track may only carry on between frames a moment apart. Frames that
/// carry no clock (image files without telemetry times and without a stated
/// frame rate) may be seconds or minutes apart, or in any order, so under
/// `Auto` the caller that knows where the frames come from treats them as
/// stills: `glidepath run` does. A [`crate::Monitor`] given `Auto` tracks
/// (its callers pass frame times: a video's, the telemetry's, the
/// receiver's clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "StillsValue", into = "StillsValue")]
pub enum Stills {
    /// Stills when the frames carry no clock, else a video.
    #[default]
    Auto,
    /// Every frame is an independent image.
    Yes,
    /// The frames are a video: tracked between detections.
    No,
}

impl Stills {
    /// Whether the frames are to be taken as independent stills (`Auto`
    /// counts as a video: see [`Stills::resolve`]).
    pub fn is_stills(self) -> bool {
        self == Stills::Yes
    }

    /// `Auto` decided for frames that carry a clock (`clocked`) or not; a
    /// stated choice stays.
    pub fn resolve(self, clocked: bool) -> Stills {
        match self {
            Stills::Auto if clocked => Stills::No,
            Stills::Auto => Stills::Yes,
            stated => stated,
        }
    }
}

/// `stills` as written in TOML: a boolean or the word "auto".
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum StillsValue {
    Flag(bool),
    Word(String),
}

impl TryFrom<StillsValue> for Stills {
    type Error = String;
    fn try_from(v: StillsValue) -> Result<Self, Self::Error> {
        match v {
            StillsValue::Flag(true) => Ok(Stills::Yes),
            StillsValue::Flag(false) => Ok(Stills::No),
            StillsValue::Word(w) if w == "auto" => Ok(Stills::Auto),
            StillsValue::Word(w) => Err(format!("stills is true, false or \"auto\", not \"{w}\"")),
        }
    }
}

impl From<Stills> for StillsValue {
    fn from(s: Stills) -> Self {
        match s {
            Stills::Auto => StillsValue::Word("auto".into()),
            Stills::Yes => StillsValue::Flag(true),
            Stills::No => StillsValue::Flag(false),
        }
    }
}

impl RunConfig {
    /// The image limits `max_image_megapixels` stands for.
    pub fn image_limits(&self) -> glidepath_io::ImageLimits {
        glidepath_io::ImageLimits::megapixels(self.max_image_megapixels)
    }
}

/// The vision-only pose estimate (position relative to the runway, glide-path
/// deviation) from the detected runway polygon, with `runway.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PoseConfig {
    /// Estimate the pose on frames with a detected polygon.
    pub enabled: bool,
    /// The nominal glide slope, degrees, for the glide-path deviation.
    pub glide_slope_deg: f64,
    /// Largest accepted RMS reprojection error of the 4 corners, pixels: a
    /// polygon a rigid runway of the given size cannot explain gives no pose.
    pub max_reprojection_px: f64,
}

impl Default for PoseConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            glide_slope_deg: 3.0,
            max_reprojection_px: 4.0,
        }
    }
}

impl Default for Config {
    fn default() -> Self {
        Self {
            threads: 1,
            features: FeaturesConfig::default(),
            sift: SiftConfig::default(),
            detect: DetectConfig::default(),
            track: TrackConfig::default(),
            decision: DecisionConfig::default(),
            telemetry: TelemetryConfig::default(),
            pose: PoseConfig::default(),
            run: RunConfig::default(),
        }
    }
}

impl Config {
    /// Reads and validates a TOML file. Errors name the file, the key and the line.
    pub fn from_toml_file(path: &Path) -> Result<Config, MonitorError> {
        let text = std::fs::read_to_string(path).map_err(|e| MonitorError::Config {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            MonitorError::Config { message, .. } => MonitorError::Config {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })
    }

    /// Parses and validates TOML text (errors carry an empty path).
    pub fn from_toml_str(text: &str) -> Result<Config, MonitorError> {
        let cfg: Config = toml::from_str(text).map_err(|e| {
            let mut message = e.message().to_string();
            if let Some(span) = e.span() {
                let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                let snippet = text[span.clone()].trim();
                message = format!("line {line}: `{snippet}`: {message}");
            }
            MonitorError::Config {
                path: Default::default(),
                message,
            }
        })?;
        cfg.validate().map_err(|message| MonitorError::Config {
            path: Default::default(),
            message,
        })?;
        Ok(cfg)
    }

    /// The configuration a monitor on frames `frame_width` pixels wide runs
    /// with. A frame searched wider than [`BUDGET_WIDTH_PX`] gets the keypoint
    /// budget (`sift.max_frame_features`) grown with the area, the same
    /// density. `run.stills` stands for: every frame searched whole at full
    /// size (`detect.max_frame_width` at least `frame_width`), with no
    /// tracker, plane track, keyframe or pooling, and detection on every frame.
    pub fn effective(&self, frame_width: u32) -> Config {
        let mut c = self.clone();
        if c.run.stills.is_stills() {
            c.track.tracker = TrackerChoice::None;
            c.track.planar = false;
            c.track.refine_every = 1;
            c.detect.keyframe_max_chain = 0;
            c.detect.pool_frames = 0;
            c.detect.roi_margin = 0.0;
            c.detect.max_frame_width = c.detect.max_frame_width.max(frame_width);
        }
        // The width SIFT sees: the frame downscaled by a whole factor to at
        // most max_frame_width (as the monitor does).
        let factor = frame_width.div_ceil(c.detect.max_frame_width.max(1)).max(1);
        let wider = (frame_width / factor) as f64 / BUDGET_WIDTH_PX as f64;
        if wider > 1.0 {
            let budget = c.sift.max_frame_features as f64 * wider * wider;
            c.sift.max_frame_features = budget.round() as usize;
        }
        c
    }

    /// Writes the configuration as TOML (every key, with its value).
    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks ranges; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        fn check(ok: bool, key: &str, what: &str) -> Result<(), String> {
            if ok {
                Ok(())
            } else {
                Err(format!("key `{key}`: {what}"))
            }
        }
        check(
            (1..=256).contains(&self.threads),
            "threads",
            "must be 1..=256",
        )?;
        let t = self.features.surf_hessian_threshold;
        check(
            t.is_finite() && t > 0.0,
            "features.surf_hessian_threshold",
            "must be > 0",
        )?;
        let s = &self.sift;
        check(
            (1..=8).contains(&s.n_octave_layers),
            "sift.n_octave_layers",
            "must be 1..=8",
        )?;
        check(
            s.contrast_threshold > 0.0 && s.contrast_threshold < 1.0,
            "sift.contrast_threshold",
            "must be in (0, 1)",
        )?;
        check(s.edge_threshold > 1.0, "sift.edge_threshold", "must be > 1")?;
        check(s.sigma > 0.0, "sift.sigma", "must be > 0")?;
        check(
            s.max_reference_features >= 8,
            "sift.max_reference_features",
            "must be >= 8",
        )?;
        check(
            s.max_frame_features >= 8,
            "sift.max_frame_features",
            "must be >= 8",
        )?;
        check(
            (8..=4096).contains(&s.clahe_tile_px),
            "sift.clahe_tile_px",
            "must be 8..=4096",
        )?;
        check(
            (1.0..=256.0).contains(&s.clahe_clip_limit),
            "sift.clahe_clip_limit",
            "must be in [1, 256]",
        )?;
        check(
            (0.0..=4.0).contains(&s.pre_blur_sigma),
            "sift.pre_blur_sigma",
            "must be in [0, 4]",
        )?;
        let d = &self.detect;
        check(
            d.ratio > 0.0 && d.ratio <= 1.0,
            "detect.ratio",
            "must be in (0, 1]",
        )?;
        check(d.min_matches >= 4, "detect.min_matches", "must be >= 4")?;
        check(d.min_inliers >= 4, "detect.min_inliers", "must be >= 4")?;
        check(
            d.min_runway_inliers >= 3,
            "detect.min_runway_inliers",
            "must be >= 3",
        )?;
        check(d.pool_frames <= 8, "detect.pool_frames", "must be <= 8")?;
        check(
            d.pool_max_age_s > 0.0 && d.pool_max_age_s <= 10.0,
            "detect.pool_max_age_s",
            "must be in (0, 10]",
        )?;
        check(
            d.pool_min_current >= 4,
            "detect.pool_min_current",
            "must be >= 4",
        )?;
        check(
            d.weak_min_inliers == 0 || d.weak_min_inliers >= 4,
            "detect.weak_min_inliers",
            "must be 0 (off) or >= 4",
        )?;
        check(
            (0.0..=0.5).contains(&d.predicted_search),
            "detect.predicted_search",
            "must be in [0, 0.5]",
        )?;
        check(
            d.photo_min_ncc > 0.0 && d.photo_min_ncc < 1.0,
            "detect.photo_min_ncc",
            "must be in (0, 1)",
        )?;
        check(
            d.photo_min_ratio >= 1.0,
            "detect.photo_min_ratio",
            "must be >= 1",
        )?;
        check(
            (0.0..1.0).contains(&d.search_min_ncc),
            "detect.search_min_ncc",
            "must be in [0, 1)",
        )?;
        check(
            (0.0..=2.0).contains(&d.lamp_height_m),
            "detect.lamp_height_m",
            "must be between 0 and 2",
        )?;
        check(
            d.min_inlier_ratio >= 0.0 && d.min_inlier_ratio <= 1.0,
            "detect.min_inlier_ratio",
            "must be in [0, 1]",
        )?;
        check(
            d.ransac_threshold_px > 0.0,
            "detect.ransac_threshold_px",
            "must be > 0",
        )?;
        check(d.ransac_iters >= 10, "detect.ransac_iters", "must be >= 10")?;
        check(
            d.guided_radius_px > 0.0 && d.guided_radius_px <= 100.0,
            "detect.guided_radius_px",
            "must be in (0, 100]",
        )?;
        check(
            d.guided_ratio > 0.0 && d.guided_ratio <= 1.0,
            "detect.guided_ratio",
            "must be in (0, 1]",
        )?;
        check(d.roi_margin >= 0.0, "detect.roi_margin", "must be >= 0")?;
        check(
            d.max_frame_width >= 64,
            "detect.max_frame_width",
            "must be >= 64",
        )?;
        check(d.min_area_px >= 0.0, "detect.min_area_px", "must be >= 0")?;
        check(
            d.size_tolerance >= 1.0,
            "detect.size_tolerance",
            "must be >= 1",
        )?;
        check(
            d.max_scale_ratio == 0.0 || d.max_scale_ratio >= 1.0,
            "detect.max_scale_ratio",
            "must be 0 (off) or >= 1",
        )?;
        check(
            d.position_tolerance >= 0.0,
            "detect.position_tolerance",
            "must be >= 0",
        )?;
        check(
            d.nearest_references >= 1,
            "detect.nearest_references",
            "must be >= 1",
        )?;
        let t = &self.track;
        check(t.refine_every >= 1, "track.refine_every", "must be >= 1")?;
        check(
            t.min_iou >= 0.0 && t.min_iou <= 1.0,
            "track.min_iou",
            "must be in [0, 1]",
        )?;
        check(t.max_age_s > 0.0, "track.max_age_s", "must be > 0")?;
        check(
            t.refine_on_scale >= 1.0,
            "track.refine_on_scale",
            "must be >= 1",
        )?;
        check(
            t.planar_refine_on_scale >= 1.0,
            "track.planar_refine_on_scale",
            "must be >= 1",
        )?;
        check(d.max_roi_px >= 64, "detect.max_roi_px", "must be >= 64")?;
        check(
            self.run.max_image_megapixels > 0.0 && self.run.max_image_megapixels <= 1e4,
            "run.max_image_megapixels",
            "must be in (0, 10000]",
        )?;
        check(t.max_box_px >= 16, "track.max_box_px", "must be >= 16")?;
        check(
            t.planar_min_inliers >= 4,
            "track.planar_min_inliers",
            "must be >= 4",
        )?;
        check(
            t.planar_max_px >= 64,
            "track.planar_max_px",
            "must be >= 64",
        )?;
        let c = &self.decision;
        check(
            c.counter_limit >= 1,
            "decision.counter_limit",
            "must be >= 1",
        )?;
        check(
            c.land_above >= 0 && c.land_above <= c.counter_limit,
            "decision.land_above",
            "must be in 0..=counter_limit",
        )?;
        check(
            c.abort_below <= 0 && c.abort_below >= -c.counter_limit,
            "decision.abort_below",
            "must be in -counter_limit..=0",
        )?;
        check(
            c.fresh_detection_s > 0.0,
            "decision.fresh_detection_s",
            "must be > 0",
        )?;
        check(c.box_margin >= 0.0, "decision.box_margin", "must be >= 0")?;
        check(
            c.forget_after_s >= 0.0 && c.forget_after_s.is_finite(),
            "decision.forget_after_s",
            "must be a finite number >= 0",
        )?;
        check(
            c.gate_grace_s >= 0.0 && c.gate_grace_s.is_finite(),
            "decision.gate_grace_s",
            "must be a finite number >= 0",
        )?;
        check(
            c.max_crab_deg >= 0.0 && c.max_crab_deg < 89.0,
            "decision.max_crab_deg",
            "must be in [0, 89)",
        )?;
        let g = &self.telemetry;
        check(g.timeout_s > 0.0, "telemetry.timeout_s", "must be > 0")?;
        let p = &self.pose;
        check(
            p.glide_slope_deg > 0.0 && p.glide_slope_deg < 45.0,
            "pose.glide_slope_deg",
            "must be in (0, 45)",
        )?;
        check(
            p.max_reprojection_px > 0.0 && p.max_reprojection_px.is_finite(),
            "pose.max_reprojection_px",
            "must be a finite number > 0",
        )?;
        Ok(())
    }
}

impl Config {
    /// The detector options references are built with: `features.kind`, the `[sift]`
    /// section's reference options on `threads`, and SURF with the reference budget.
    pub fn reference_features(&self) -> crate::FeatureOptions {
        crate::FeatureOptions {
            kind: self.features.feature_kind(),
            sift: self.sift.reference_params(self.threads),
            surf: self.features.surf_params(self.sift.max_reference_features),
        }
    }
}

/// The keypoint detector(s) of references, frames and refinements (`[features]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FeaturesConfig {
    /// `"sift"`, `"surf"` or `"both"` (each matched within its own kind, the matches
    /// pooled). SURF takes the `[sift]` section's keypoint budgets and normalisation.
    pub kind: DetectorKind,
    /// SURF's threshold on the box-filter Hessian determinant (responses normalised by
    /// the filter area, grey levels 0..=255); lower finds more, weaker blobs (> 0).
    pub surf_hessian_threshold: f32,
}

impl Default for FeaturesConfig {
    fn default() -> Self {
        Self {
            kind: DetectorKind::Sift,
            surf_hessian_threshold: glidepath_features::SurfParams::default().hessian_threshold,
        }
    }
}

/// Which detector(s) `features.kind` names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// SIFT (Lowe 2004), the default.
    Sift,
    /// SURF (Bay et al. 2008).
    Surf,
    /// Both, each matched within its own kind.
    Both,
}

impl FeaturesConfig {
    /// The features crate's kind.
    pub fn feature_kind(&self) -> glidepath_features::FeatureKind {
        match self.kind {
            DetectorKind::Sift => glidepath_features::FeatureKind::Sift,
            DetectorKind::Surf => glidepath_features::FeatureKind::Surf,
            DetectorKind::Both => glidepath_features::FeatureKind::Both,
        }
    }

    /// The features crate's SURF options with a keypoint budget (the paper's octaves,
    /// intervals and 64-D rotation-invariant descriptor).
    pub fn surf_params(&self, max_features: usize) -> glidepath_features::SurfParams {
        glidepath_features::SurfParams {
            hessian_threshold: self.surf_hessian_threshold,
            max_features: Some(max_features),
            ..glidepath_features::SurfParams::default()
        }
    }
}

/// SIFT options (OpenCV's defaults unless noted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SiftConfig {
    /// Layers per octave.
    pub n_octave_layers: usize,
    /// Contrast threshold.
    pub contrast_threshold: f32,
    /// Edge threshold.
    pub edge_threshold: f32,
    /// Base σ.
    pub sigma: f32,
    /// Upsample references 2× before the first octave (OpenCV does; references are small).
    pub upsample_references: bool,
    /// Frames or regions of interest whose longer side (after any downscaling) is
    /// below this many pixels get SIFT's 2× first octave, as OpenCV always does;
    /// larger ones do not (4× the work for little gain on big regions).
    pub upsample_below_px: u32,
    /// While a track is live, a refinement's region gets the 2× first octave
    /// only while the tracked runway box's longer side is below this many
    /// pixels: a runway that large has keypoints enough at the native scale,
    /// and the doubled octave is three quarters of SIFT's work (0: always as
    /// `upsample_below_px`). Acquisition, and the whole-frame retry after a
    /// failed refinement, keep the doubled octave.
    pub upsample_track_below_px: u32,
    /// Keypoint budget per reference (the strongest are kept).
    pub max_reference_features: usize,
    /// Keypoint budget per frame or frame region.
    pub max_frame_features: usize,
    /// Cache reference features in `refs/.glidepath-cache/` keyed by file hash and options.
    pub cache: bool,
    /// Photometric normalisation of the grey image SIFT runs on, applied the same way
    /// to references and to frames (or frame regions): `"none"`, `"stretch"` (global,
    /// 1st..99th percentile to 0..255) or `"clahe"` (contrast-limited adaptive
    /// histogram equalisation). Dusk and haze compress grey levels under SIFT's
    /// absolute contrast threshold; see `docs/features.md` for the measurements
    /// behind the default.
    pub normalize: NormalizeMethod,
    /// CLAHE tile side, pixels of the image SIFT runs on (8..=4096).
    pub clahe_tile_px: u32,
    /// CLAHE clip limit, a multiple of a tile's mean histogram bin (1..=256; 1 is no
    /// equalisation).
    pub clahe_clip_limit: f32,
    /// σ (pixels) of a Gaussian pre-blur of the grey image before normalisation, for
    /// references and frames alike; 0 disables it (0..=4).
    pub pre_blur_sigma: f32,
}

/// Which photometric normalisation SIFT's input gets (`sift.normalize`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum NormalizeMethod {
    /// The grey image as decoded.
    None,
    /// Global linear stretch of the 1st..99th percentile.
    Stretch,
    /// Contrast-limited adaptive histogram equalisation.
    Clahe,
}

impl Default for SiftConfig {
    fn default() -> Self {
        Self {
            n_octave_layers: 3,
            contrast_threshold: 0.04,
            edge_threshold: 10.0,
            sigma: 1.6,
            upsample_references: true,
            upsample_below_px: 800,
            upsample_track_below_px: 200,
            max_reference_features: 1500,
            max_frame_features: 1500,
            cache: true,
            normalize: NormalizeMethod::Clahe,
            clahe_tile_px: 64,
            clahe_clip_limit: 3.0,
            pre_blur_sigma: 0.0,
        }
    }
}

impl SiftConfig {
    /// The features crate's normalisation for these options.
    pub fn normalization(&self) -> glidepath_features::Normalize {
        match self.normalize {
            NormalizeMethod::None => glidepath_features::Normalize::None,
            NormalizeMethod::Stretch => glidepath_features::Normalize::Stretch,
            NormalizeMethod::Clahe => {
                glidepath_features::Normalize::Clahe(glidepath_features::Clahe {
                    tile_px: self.clahe_tile_px,
                    clip_limit: self.clahe_clip_limit,
                })
            }
        }
    }

    /// The features crate's options for references (single-threaded unless `threads` > 1).
    pub fn reference_params(&self, threads: usize) -> glidepath_features::SiftParams {
        glidepath_features::SiftParams {
            n_octave_layers: self.n_octave_layers,
            contrast_threshold: self.contrast_threshold,
            edge_threshold: self.edge_threshold,
            sigma: self.sigma,
            upsample: self.upsample_references,
            max_features: Some(self.max_reference_features),
            threads: threads.max(1),
            normalize: self.normalization(),
            pre_blur_sigma: self.pre_blur_sigma,
        }
    }

    /// The features crate's options for frames (with or without the 2× octave).
    pub fn frame_params(&self, threads: usize, upsample: bool) -> glidepath_features::SiftParams {
        glidepath_features::SiftParams {
            n_octave_layers: self.n_octave_layers,
            contrast_threshold: self.contrast_threshold,
            edge_threshold: self.edge_threshold,
            sigma: self.sigma,
            upsample,
            max_features: Some(self.max_frame_features),
            threads: threads.max(1),
            normalize: self.normalization(),
            pre_blur_sigma: self.pre_blur_sigma,
        }
    }
}

/// Detection: matching, homography and the sanity checks that reject absurd results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectConfig {
    /// Lowe's ratio test threshold.
    pub ratio: f32,
    /// Good matches the best reference needs before a homography is tried (the paper's "matches threshold").
    pub min_matches: usize,
    /// RANSAC inliers needed to accept a detection.
    pub min_inliers: usize,
    /// Fraction of good matches that must be inliers.
    pub min_inlier_ratio: f64,
    /// RANSAC reprojection threshold, pixels of the (possibly downscaled) frame.
    pub ransac_threshold_px: f64,
    /// RANSAC iterations at most.
    pub ransac_iters: usize,
    /// While the track is good, run SIFT only in the predicted box grown by this
    /// fraction of its size on every side (0 disables the region of interest).
    pub roi_margin: f64,
    /// Frames wider than this are downscaled by a whole factor before SIFT
    /// (the homography is scaled back). 1920: a full-HD frame is searched
    /// whole, since halving it loses the distant runway.
    pub max_frame_width: u32,
    /// A region of interest larger than this on its longer side is downscaled before SIFT.
    pub max_roi_px: u32,
    /// Smallest accepted runway polygon area, pixels.
    pub min_area_px: f64,
    /// With telemetry and runway.json: the detected runway may be this many times
    /// larger or smaller than expected from the distance (GNSS is not trusted: generous).
    pub size_tolerance: f64,
    /// With telemetry and runway.json: the detected threshold's centre may be
    /// this fraction of the image width across from where the bearing to the
    /// threshold and the attitude put it (0 disables the check).
    pub position_tolerance: f64,
    /// After a detection, match only the references nearest in distance_m to the
    /// current estimate (this many; the full set is searched again after a miss).
    pub nearest_references: usize,
    /// Largest ratio between the homography's local area scale at a runway corner
    /// and its median at the inliers (either way). A homography fitted to a small
    /// cluster of matches that puts its horizon near the runway magnifies the far
    /// corners without bound; a real view of a planar runway does not (0 disables).
    pub max_scale_ratio: f64,
    /// When no library reference is accepted, match the last accepted detection's
    /// frame (the keyframe) instead, at most this many times in a row before a
    /// library reference must confirm again (0 disables keyframes).
    pub keyframe_max_chain: u32,
    /// With runway.json and a reference's runway corners: fit the camera pose
    /// over the runway plane (6 degrees of freedom, intrinsics from camera.json)
    /// to ground-point ↔ pixel matches instead of a free homography, and project
    /// the runway's corners through it. References without corners and scenarios
    /// without runway.json use the free homography either way.
    pub plane_pose: bool,
    /// When SIFT finds no runway: look for the runway's lights (a green
    /// threshold bar and two rows of edge lights, see docs/monitor.md) and fit
    /// the camera pose to them. Needs runway.json and `plane_pose`; it stays
    /// silent unless the lights are several times brighter than the scene
    /// (dusk, night).
    pub lights: bool,
    /// Height of the runway lights' lamps above the runway, metres: elevated
    /// edge lights stand on fittings a few tens of centimetres tall (0 for
    /// inset lights). The lights' pose and the edge-light check past the
    /// threshold back-project the lamps onto this plane.
    pub lamp_height_m: f64,
    /// With the plane model: grow a RANSAC pose's support by guided matching.
    /// Every reference keypoint on the runway plane is projected into the
    /// frame, takes the nearest descriptor among the frame keypoints within
    /// `guided_radius_px`, if it passes `guided_ratio` against the others
    /// there, and the pose is refitted. It recovers correct matches that
    /// Lowe's frame-wide ratio test loses in rain and at long range, but off by
    /// default: the weak detections it rescues were not told apart from chance
    /// by a test with another airfield's references (docs/monitor.md).
    pub guided: bool,
    /// Search radius of guided matching about a projected keypoint, pixels of
    /// the (possibly downscaled) frame (a second pass uses twice
    /// `ransac_threshold_px`).
    pub guided_radius_px: f64,
    /// Guided matching's ratio test, against the second nearest descriptor
    /// within the radius.
    pub guided_ratio: f32,
    /// With the plane model: when a full-frame search for a runway not yet
    /// found finds none (SIFT, then the lights), pool its ratio-test matches
    /// with those of up to this many earlier such searches (within
    /// `pool_max_age_s`), each moved into this frame by the camera's rotation
    /// between the two telemetry attitudes (unmoved when neither frame has
    /// telemetry), and fit the pose to all of them. The pose needs
    /// `min_inliers` distinct reference keypoints among its inliers, at least
    /// `pool_min_current` of its inliers from this frame, and passes every
    /// check a single frame's pose does (0 disables).
    pub pool_frames: usize,
    /// Oldest frame pooled, seconds before this one.
    pub pool_max_age_s: f64,
    /// Inliers of a pooled pose that must come from this frame's own matches.
    pub pool_min_current: usize,
    /// A full-frame search for a runway not yet found that ends with a pose
    /// of at least this many inliers (but fewer than `min_inliers`, or a
    /// pooled pose short of its counts) checks that pose against the pixels:
    /// the reference warped into the frame by it must correlate with the
    /// frame there (band-passed, normalised) at least `photo_min_ncc`, and
    /// `photo_min_ratio` times better than anywhere else in the frame (0 disables).
    pub weak_min_inliers: usize,
    /// When everything else finds nothing on a full-frame search for a runway
    /// not yet found, with telemetry and runway.json: the view the telemetry
    /// predicts (the reference nearest in distance warped by the camera pose
    /// of the GNSS position and attitude) is searched for in the frame, within
    /// this fraction of the image width of where it predicts the runway; the
    /// best placement must pass the same test as a weak pose. The box is where
    /// the pixels put it; no corners or pose are reported, since their shape
    /// is the telemetry's (0 disables).
    pub predicted_search: f64,
    /// Correlation the warped reference needs (weak pose, predicted view).
    pub photo_min_ncc: f64,
    /// How many times its best correlation elsewhere in the frame that must be.
    pub photo_min_ratio: f64,
    /// Without a runway survey, when everything else finds nothing on a
    /// full-frame search for a runway not yet found: each reference's runway
    /// and its surroundings are correlated with the whole frame at 0.5-2x
    /// their scale (band-passed, normalised, by FFT). The best placement
    /// places the runway when it correlates at least this well and 1.2 times
    /// better than the same template anywhere else, or 1.1 times with another
    /// reference's best placement agreeing (0 disables).
    pub search_min_ncc: f64,
    /// The map fitted from a reference (or the keyframe) to the frame when
    /// the runway is not surveyed (no runway.json, or `plane_pose` off). With
    /// the plane model, what it cannot fit keeps the free homography.
    pub model: FitModel,
    /// With the similarity model: a full-frame search looks again, closer,
    /// where its best fit puts a reference (the reference's whole image
    /// mapped into the frame, twice its size), SIFT at twice the scale there.
    /// A runway a few pixels across gives SIFT a handful of keypoints in the
    /// whole frame and many in the enlarged region. The closer look's
    /// detection, when it passes every check, replaces the first.
    pub zoom: bool,
    /// With the similarity model: inliers near the runway a fit needs (its
    /// reference keypoint within the runway's box grown by half its size on
    /// every side). Only they place the runway: a fit to the cockpit's frame
    /// or the skyline in a reference's context has many inliers and none
    /// there. A similarity has 4 degrees of freedom, so 5 over-determine it
    /// more than 8 do a homography's 8. Also what a homography fit needs
    /// near the runway without a survey.
    pub min_runway_inliers: usize,
    /// With the similarity model: when no reference fits as a similarity and
    /// nothing else places the runway either, the two best-matched references
    /// are fitted as a homography (every check of a fit applied). Close to
    /// the runway its picture is a trapezoid that a similarity cannot map.
    pub perspective: bool,
}

/// The map fitted from a reference's matched keypoints to the frame's when
/// the runway plane is not surveyed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FitModel {
    /// Rotation, uniform scale and translation (4 degrees of freedom, 2
    /// points a sample). A reference cut from another view of the approach
    /// differs from the frame mostly by range, position and roll; a few true
    /// matches fix a similarity, where a homography fitted to them can stretch
    /// the runway anywhere. Every reference with enough matches is fitted and
    /// the one with the most inliers wins.
    Similarity,
    /// A free homography (8 degrees of freedom), the seed paper's; the two
    /// references with the most matches are tried.
    Homography,
}

impl Default for DetectConfig {
    fn default() -> Self {
        Self {
            ratio: 0.75,
            min_matches: 8,
            min_inliers: 8,
            min_inlier_ratio: 0.25,
            ransac_threshold_px: 3.0,
            ransac_iters: 2000,
            roi_margin: 0.75,
            max_frame_width: 1920,
            max_roi_px: 640,
            min_area_px: 40.0,
            size_tolerance: 4.0,
            position_tolerance: 0.25,
            nearest_references: 3,
            max_scale_ratio: 16.0,
            keyframe_max_chain: 20,
            plane_pose: true,
            lights: true,
            lamp_height_m: 0.3,
            guided: false,
            guided_radius_px: 20.0,
            guided_ratio: 0.8,
            pool_frames: 3,
            pool_max_age_s: 1.0,
            pool_min_current: 4,
            weak_min_inliers: 4,
            predicted_search: 0.08,
            photo_min_ncc: 0.3,
            photo_min_ratio: 1.5,
            search_min_ncc: 0.8,
            model: FitModel::Similarity,
            zoom: true,
            min_runway_inliers: 5,
            perspective: true,
        }
    }
}

/// Which tracker follows the runway between detections.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackerChoice {
    /// CSR-DCF (the paper's choice).
    Csrt,
    /// Kernelised correlation filter.
    Kcf,
    /// MOSSE.
    Mosse,
    /// No tracker: detect on every frame.
    None,
}

/// Tracking between detections.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackConfig {
    /// The box tracker: the paper's CSRT by default. With `planar` on it runs
    /// only when the plane track cannot start (too few ground corners); `none`
    /// disables tracking altogether (detect on every frame).
    pub tracker: TrackerChoice,
    /// Follow the runway's plane between detections (Lucas–Kanade on ground
    /// corners and a homography), which carries the runway polygon itself,
    /// perspective and growth included. Off: the paper's box tracking.
    pub planar: bool,
    /// The plane track runs on frames box-downscaled so that their longer side
    /// is at most this many pixels.
    pub planar_max_px: u32,
    /// A plane track starts only from a detection with at least this many RANSAC
    /// inliers (it keeps the detection's polygon exactly, errors included);
    /// weaker detections start the box tracker.
    pub planar_min_inliers: usize,
    /// Run SIFT every this many frames while tracking (the paper's refinement).
    pub refine_every: u32,
    /// When a fresh detection and the tracked box overlap less than this IoU, the
    /// tracker restarts from the detection.
    pub min_iou: f64,
    /// The tracker runs on a frame downscaled so the box is at most this many pixels
    /// on its longer side (speed; 10000 effectively disables it).
    pub max_box_px: u32,
    /// Drop a box track when the last valid detection is older than this, seconds
    /// (or two refinement periods at the observed frame rate, if that is longer).
    /// A plane track is kept while its corners agree (it is anchored to the frame
    /// its detection established); LAND still needs a fresh detection.
    pub max_age_s: f64,
    /// Refine at once (before `refine_every`) when the tracked box's size differs
    /// from the last detection's by more than this factor (1 disables).
    pub refine_on_scale: f64,
    /// While the plane track follows the runway: refine at once when the poses
    /// predict the ground near the aircraft has grown (or shrunk) by more than
    /// this factor since the last detection (1 disables). Looser than
    /// `refine_on_scale`, which bounds a box tracker's template: the plane track
    /// follows the growth itself, and what goes stale is the keyframe, whose
    /// SIFT features match across a larger scale change.
    pub planar_refine_on_scale: f64,
    /// A detection whose box overlaps a live track by less than `min_iou` replaces
    /// the track only with at least this many inliers (twice as many for a plane
    /// track); otherwise the track is kept (a box track is still dropped after
    /// `max_age_s` without a confirming detection).
    pub override_inliers: usize,
}

impl Default for TrackConfig {
    fn default() -> Self {
        Self {
            tracker: TrackerChoice::Csrt,
            planar: true,
            planar_max_px: 640,
            planar_min_inliers: 16,
            refine_every: 10,
            min_iou: 0.5,
            max_box_px: 96,
            max_age_s: 3.0,
            refine_on_scale: 1.25,
            planar_refine_on_scale: 1.5,
            override_inliers: 16,
        }
    }
}

/// Which decision rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DecisionMode {
    /// The seed paper exactly: static point in box +1, outside −1, counter < 0 → ABORT.
    Paper,
    /// Crab-corrected flight-path point, bounded counter with hysteresis, decision
    /// gate, and no LAND without a fresh detection.
    Default,
}

/// What to report when the last valid detection is too old.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StaleAction {
    /// Report ABORT.
    Abort,
    /// Report STANDBY (hold: no decision), keeping the counter.
    Standby,
}

/// The land/abort decision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecisionConfig {
    /// `paper` or `default`.
    pub mode: DecisionMode,
    /// The counter saturates at ±this (default mode), so the decision can change
    /// within bounded time; the paper's counter is unbounded.
    pub counter_limit: i64,
    /// Hysteresis: LAND needs the counter at or above this.
    pub land_above: i64,
    /// Hysteresis: ABORT once the counter is at or below this.
    pub abort_below: i64,
    /// The box is grown by this fraction of its size when testing the point
    /// (0 = the paper's plain inside test).
    pub box_margin: f64,
    /// LAND needs a valid SIFT detection no older than this, seconds (or one
    /// refinement period at the observed frame rate, if that is longer).
    pub fresh_detection_s: f64,
    /// What to report when the detection is stale.
    pub on_stale: StaleAction,
    /// Once the detection has been stale this long, seconds, the counter
    /// starts again from 0 at the next fresh one: evidence that old says
    /// nothing about where the approach goes now (0 = never forget).
    pub forget_after_s: f64,
    /// What to report on a frame that failed to decode (never LAND).
    pub on_decode_failure: StaleAction,
    /// Freeze the decision at this height above the landing point, metres (needs
    /// telemetry and runway.json); negative disables.
    pub gate_height_m: f64,
    /// Freeze the decision at this distance to the landing point, metres; negative disables.
    pub gate_distance_m: f64,
    /// At the gate, a LAND verdict withheld only because the last detection is
    /// stale is not frozen into ABORT at once: for up to this many seconds the
    /// fail-safe (`on_stale`) is reported, and the first fresh confirmation
    /// freezes LAND. After that, or on evidence for ABORT, ABORT is frozen.
    /// 0 freezes at once.
    pub gate_grace_s: f64,
    /// Correct the point for crab (track − heading) when telemetry has both.
    pub crab_correction: bool,
    /// Crab angles beyond this are treated as bad telemetry and not used.
    pub max_crab_deg: f64,
}

impl Default for DecisionConfig {
    fn default() -> Self {
        Self {
            mode: DecisionMode::Default,
            counter_limit: 15,
            land_above: 3,
            abort_below: -3,
            box_margin: 0.0,
            fresh_detection_s: 1.0,
            on_stale: StaleAction::Abort,
            forget_after_s: 3.0,
            on_decode_failure: StaleAction::Standby,
            gate_height_m: 20.0,
            gate_distance_m: -1.0,
            gate_grace_s: 2.0,
            crab_correction: true,
            max_crab_deg: 30.0,
        }
    }
}

/// How telemetry activates the monitor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TelemetryMode {
    /// Active from the first frame until the first telemetry sample arrives; from
    /// then on telemetry is expected and `landing_active` governs.
    Auto,
    /// STANDBY until a telemetry sample says `landing_active` (live links).
    Required,
    /// Ignore telemetry: active on every frame, distances unknown.
    Ignore,
}

/// What to report during a telemetry gap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GapAction {
    /// Report STANDBY (hold).
    Standby,
    /// Report ABORT.
    Abort,
}

/// Activation and telemetry handling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TelemetryConfig {
    /// `auto`, `required` or `ignore`.
    pub mode: TelemetryMode,
    /// A sample older than this (relative to the frame time) is a gap, seconds.
    pub timeout_s: f64,
    /// What to report during a gap.
    pub on_gap: GapAction,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        Self {
            mode: TelemetryMode::Auto,
            timeout_s: 0.5,
            on_gap: GapAction::Standby,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_and_round_trips() {
        let c = Config::from_toml_str("").unwrap();
        assert_eq!(c, Config::default());
        let text = c.to_toml_string();
        assert_eq!(Config::from_toml_str(&text).unwrap(), c);
    }

    #[test]
    fn partial_tables_keep_other_defaults() {
        let c = Config::from_toml_str("[track]\nrefine_every = 5\n[decision]\nmode = \"paper\"\n")
            .unwrap();
        assert_eq!(c.track.refine_every, 5);
        assert_eq!(c.track.tracker, TrackerChoice::Csrt);
        assert_eq!(c.decision.mode, DecisionMode::Paper);
        assert_eq!(c.detect, DetectConfig::default());
    }

    #[test]
    fn unknown_key_is_named_with_its_line() {
        let err = Config::from_toml_str("[track]\nrefine_every = 5\nrefine_evry = 3\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("refine_evry"), "{err}");
        assert!(err.contains("line 3"), "{err}");
    }

    #[test]
    fn unknown_table_and_wrong_type_are_named() {
        let err = Config::from_toml_str("[trak]\nx = 1\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("trak"), "{err}");
        let err = Config::from_toml_str("[detect]\nratio = \"high\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("ratio") || err.contains("line 2"), "{err}");
        let err = Config::from_toml_str("[decision]\nmode = \"yolo\"\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }

    #[test]
    fn out_of_range_values_name_the_key() {
        let err = Config::from_toml_str("[detect]\nratio = 1.5\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("detect.ratio"), "{err}");
        let err = Config::from_toml_str("[decision]\nland_above = 99\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("decision.land_above"), "{err}");
        let err = Config::from_toml_str("[track]\nrefine_every = 0\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("track.refine_every"), "{err}");
        let err = Config::from_toml_str("[run]\nmax_image_megapixels = 0\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("run.max_image_megapixels"), "{err}");
        let err = Config::from_toml_str("[track]\nplanar_refine_on_scale = 0.9\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("track.planar_refine_on_scale"), "{err}");
        assert_rejected(
            "detect",
            &[
                ("pool_frames = 9", "detect.pool_frames"),
                ("pool_max_age_s = 0.0", "detect.pool_max_age_s"),
                ("pool_min_current = 3", "detect.pool_min_current"),
                ("weak_min_inliers = 3", "detect.weak_min_inliers"),
                ("predicted_search = 0.6", "detect.predicted_search"),
                ("photo_min_ncc = 1.0", "detect.photo_min_ncc"),
                ("photo_min_ratio = 0.5", "detect.photo_min_ratio"),
                ("search_min_ncc = 1.0", "detect.search_min_ncc"),
                ("search_min_ncc = -0.1", "detect.search_min_ncc"),
            ],
        );
    }

    /// Every `(line, key)`: `line` in `[table]` is an error that names `key`.
    fn assert_rejected(table: &str, cases: &[(&str, &str)]) {
        for (line, key) in cases {
            let err = Config::from_toml_str(&format!("[{table}]\n{line}\n"))
                .unwrap_err()
                .to_string();
            assert!(err.contains(key), "{line}: {err}");
        }
    }

    #[test]
    fn normalisation_options_are_parsed_validated_and_reach_sift() {
        let c = Config::from_toml_str(
            "[sift]\nnormalize = \"clahe\"\nclahe_tile_px = 32\nclahe_clip_limit = 2.5\n",
        )
        .unwrap();
        let want = glidepath_features::Normalize::Clahe(glidepath_features::Clahe {
            tile_px: 32,
            clip_limit: 2.5,
        });
        assert_eq!(c.sift.reference_params(1).normalize, want);
        assert_eq!(c.sift.frame_params(1, true).normalize, want);
        let none = Config::from_toml_str("[sift]\nnormalize = \"none\"\n").unwrap();
        assert_eq!(
            none.sift.frame_params(1, false).normalize,
            glidepath_features::Normalize::None
        );
        assert_rejected(
            "sift",
            &[
                (
                    "normalize = \"histeq\"",
                    "expected one of `none`, `stretch`, `clahe`",
                ),
                ("clahe_clip_limit = 0.5", "sift.clahe_clip_limit"),
                ("clahe_tile_px = 2", "sift.clahe_tile_px"),
                ("pre_blur_sigma = -1.0", "sift.pre_blur_sigma"),
            ],
        );
    }

    #[test]
    fn the_documented_example_is_the_default() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/glidepath.toml");
        assert_eq!(Config::from_toml_file(&p).unwrap(), Config::default());
        // And it lists every key: the file as written, not only as parsed
        // with defaults filling the gaps.
        fn keys(t: &toml::Table, at: &str, out: &mut Vec<String>) {
            for (k, v) in t {
                match v {
                    toml::Value::Table(sub) => keys(sub, &format!("{at}{k}."), out),
                    _ => out.push(format!("{at}{k}")),
                }
            }
            out.sort();
        }
        let text = std::fs::read_to_string(&p).unwrap();
        let (mut listed, mut all) = (Vec::new(), Vec::new());
        keys(&toml::from_str(&text).unwrap(), "", &mut listed);
        keys(
            &toml::Table::try_from(Config::default()).unwrap(),
            "",
            &mut all,
        );
        assert_eq!(listed, all);
    }

    #[test]
    fn stills_carry_nothing_between_frames_and_search_at_full_size() {
        let video = Config::default();
        assert_eq!(
            video.effective(1280),
            video,
            "video mode at 1280 px is left as it is"
        );
        // Video mode searches a full-HD frame whole, at the same keypoint
        // density as a 1280 px one; a 4K frame is halved to 1920 px first.
        let hd = video.effective(1920);
        assert_eq!(hd.sift.max_frame_features, 3375);
        assert_eq!(hd.track, video.track);
        assert_eq!(video.effective(3840).sift.max_frame_features, 3375);
        assert_eq!(video.effective(2560).sift.max_frame_features, 1500);
        let mut c = Config::default();
        c.run.stills = Stills::Yes;
        let e = c.effective(1920);
        assert_eq!(e.track.tracker, TrackerChoice::None);
        assert_eq!(e.detect.model, FitModel::Similarity);
        assert!(!e.track.planar);
        assert_eq!(e.track.refine_every, 1);
        assert_eq!(e.detect.keyframe_max_chain, 0);
        assert_eq!(e.detect.pool_frames, 0);
        assert_eq!(e.detect.roi_margin, 0.0);
        assert_eq!(e.detect.max_frame_width, 1920);
        // 1920 px against 1280: 2.25 times the area, the same keypoint density.
        assert_eq!(e.sift.max_frame_features, 3375);
        // A 4K still is searched whole: four times the 1920 px budget.
        assert_eq!(c.effective(3840).sift.max_frame_features, 13500);
        // A frame narrower than max_frame_width keeps the budget.
        assert_eq!(c.effective(640).sift.max_frame_features, 1500);
        let stills = |t: &str| Config::from_toml_str(t).map(|c| c.run.stills);
        assert_eq!(stills("[run]\nstills = true\n").ok(), Some(Stills::Yes));
        assert_eq!(stills("[run]\nstills = false\n").ok(), Some(Stills::No));
        assert_eq!(
            stills("[run]\nstills = \"auto\"\n").ok(),
            Some(Stills::Auto)
        );
        assert_eq!(stills("").ok(), Some(Stills::Auto));
        let err = stills("[run]\nstills = \"yes\"\n").unwrap_err().to_string();
        assert!(err.contains("stills") && err.contains("auto"), "{err}");
        // Auto tracks a monitor's frames; a caller without a clock resolves it.
        assert!(!Stills::Auto.is_stills());
        assert_eq!(Stills::Auto.resolve(false), Stills::Yes);
        assert_eq!(Stills::Auto.resolve(true), Stills::No);
        assert_eq!(Stills::No.resolve(false), Stills::No);
        let round = Config::default().to_toml_string();
        assert!(round.contains("stills = \"auto\""), "{round}");
        assert_eq!(Config::from_toml_str(&round).unwrap(), Config::default());
        assert!(Config::from_toml_str("[detect]\nmin_runway_inliers = 2\n").is_err());
        assert_eq!(
            Config::from_toml_str("[detect]\nmodel = \"homography\"\n")
                .unwrap()
                .detect
                .model,
            FitModel::Homography
        );
    }

    #[test]
    fn unreadable_file_names_the_file() {
        let err = Config::from_toml_file(Path::new("/nonexistent/glidepath.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/glidepath.toml"), "{err}");
    }
}
