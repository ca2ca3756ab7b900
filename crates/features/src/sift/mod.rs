//! The SIFT detector and descriptor (Lowe 2004) with OpenCV's semantics.
//!
//! Stages, one file each: [`params`] (options and constants), [`scalespace`] (Gaussian
//! and DoG pyramids), [`detect`] (extrema, refinement, contrast and edge tests),
//! [`orient`] (dominant orientations), [`descriptor`] (128-d descriptors).

pub mod params;

pub(crate) mod descriptor;
pub(crate) mod detect;
pub(crate) mod orient;
pub(crate) mod scalespace;
pub(crate) mod util;

use std::sync::Arc;

use image::GrayImage;
use rayon::prelude::*;

use crate::normalize::Normalize;
use crate::{FeatureError, Features, KeyPoint, Roi};
use detect::{DetectParams, Extremum};
pub use params::SiftParams;
use params::{ORI_HIST_BINS, ORI_RADIUS, ORI_SIG_FCTR};
use scalespace::Pyramid;
use util::SampleScratch;

/// Margin (input pixels) kept around a region of interest so that keypoints near its
/// edge still see their neighbourhood.
pub const ROI_MARGIN: u32 = 24;

/// A keypoint with what the descriptor needs.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    kp: KeyPoint,
    octave: usize,
    layer: usize,
    /// Position in octave pixels.
    ox: f32,
    oy: f32,
    /// σ in octave pixels.
    scl: f32,
}

/// A SIFT detector with scratch buffers reused across calls.
#[derive(Debug, Clone, Default)]
pub struct Sift {
    params: SiftParams,
    crop: Vec<u8>,
    pool: Option<(usize, Arc<rayon::ThreadPool>)>,
}

impl Sift {
    /// A detector with these options.
    pub fn new(params: SiftParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// The options.
    pub fn params(&self) -> &SiftParams {
        &self.params
    }

    /// Detects keypoints (inside `roi` if given) and computes their descriptors.
    ///
    /// With a region of interest only the region grown by [`ROI_MARGIN`] pixels is
    /// processed, and only keypoints whose rounded position lies inside the region are
    /// returned (in full-image coordinates). Zero-sized images are an error; images too
    /// small for any octave give no keypoints.
    pub fn detect_and_compute(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<Features, FeatureError> {
        let (iw, ih) = image.dimensions();
        if iw == 0 || ih == 0 {
            return Err(FeatureError::BadImage(format!(
                "image is {iw}×{ih}: nothing to detect in"
            )));
        }
        let p = &self.params;
        if p.n_octave_layers == 0 || p.n_octave_layers > 32 {
            return Err(FeatureError::BadImage(format!(
                "n_octave_layers must be in 1..=32, got {}",
                p.n_octave_layers
            )));
        }
        if !(p.sigma.is_finite() && p.sigma > 0.0) {
            return Err(FeatureError::BadImage(format!(
                "sigma must be positive, got {}",
                p.sigma
            )));
        }
        let (roi, crop) = match roi {
            None => (
                Roi {
                    x0: 0,
                    y0: 0,
                    x1: iw,
                    y1: ih,
                },
                Roi {
                    x0: 0,
                    y0: 0,
                    x1: iw,
                    y1: ih,
                },
            ),
            Some(r) => {
                let r = Roi {
                    x0: r.x0.min(iw),
                    y0: r.y0.min(ih),
                    x1: r.x1.min(iw),
                    y1: r.y1.min(ih),
                };
                if r.x1 <= r.x0 || r.y1 <= r.y0 {
                    return Ok(Features::default());
                }
                let c = Roi {
                    x0: r.x0.saturating_sub(ROI_MARGIN),
                    y0: r.y0.saturating_sub(ROI_MARGIN),
                    x1: r.x1.saturating_add(ROI_MARGIN).min(iw),
                    y1: r.y1.saturating_add(ROI_MARGIN).min(ih),
                };
                (r, c)
            }
        };
        let (cw, ch) = ((crop.x1 - crop.x0) as usize, (crop.y1 - crop.y0) as usize);
        let normalize = self.params.normalize;
        // The input is used as is only when it is whole and not normalised.
        let blur = self.params.pre_blur_sigma;
        let full =
            cw == iw as usize && ch == ih as usize && normalize == Normalize::None && !(blur > 0.0);
        if !full {
            self.crop.clear();
            self.crop.reserve(cw * ch);
            let raw = image.as_raw();
            for y in crop.y0..crop.y1 {
                let s = (y as usize) * iw as usize + crop.x0 as usize;
                self.crop.extend_from_slice(&raw[s..s + cw]);
            }
            if blur > 0.0 {
                crate::normalize::gaussian_blur_raw(&mut self.crop, cw, ch, blur);
            }
            normalize.apply_raw(&mut self.crop, cw, ch);
        }
        let threads = self.params.threads.max(1);
        if threads > 1 {
            let ok = matches!(&self.pool, Some((n, _)) if *n == threads);
            if !ok {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| {
                        FeatureError::BadImage(format!("cannot start {threads} threads: {e}"))
                    })?;
                self.pool = Some((threads, Arc::new(pool)));
            }
        }
        let pool = if threads > 1 {
            self.pool.as_ref().map(|(_, p)| Arc::clone(p))
        } else {
            None
        };
        let mut crop_buf = std::mem::take(&mut self.crop);
        let gray: &[u8] = if full { image.as_raw() } else { &crop_buf };
        let result = match &pool {
            Some(pool) => pool.install(|| self.run(gray, cw, ch, crop, roi, true)),
            None => self.run(gray, cw, ch, crop, roi, false),
        };
        crop_buf.clear();
        self.crop = crop_buf;
        Ok(result)
    }

    fn run(&mut self, gray: &[u8], w: usize, h: usize, crop: Roi, roi: Roi, par: bool) -> Features {
        let mut pyr = Pyramid::take_spare();
        let out = self.run_with(&mut pyr, gray, w, h, crop, roi, par);
        Pyramid::give_back(pyr);
        out
    }

    /// The detector over the scale space, one octave at a time: each octave is built,
    /// scanned, its keypoints oriented and described, and then replaced by the next.
    ///
    /// With a keypoint budget (`max_features`) the final cut keeps the strongest `N`
    /// keypoints of all octaves; a keypoint is described only if it can still be among
    /// them, i.e. its response is not below the `N`-th strongest seen so far (that
    /// running value only grows, so anything below it is cut in the end anyway). The
    /// output equals building the whole pyramid first.
    #[allow(clippy::too_many_arguments)]
    fn run_with(
        &mut self,
        pyr: &mut Pyramid,
        gray: &[u8],
        w: usize,
        h: usize,
        crop: Roi,
        roi: Roi,
        par: bool,
    ) -> Features {
        let p = self.params.clone();
        let layers = p.n_octave_layers;
        pyr.start(gray, w, h, p.sigma, layers, p.upsample, par);
        let dp = DetectParams {
            layers,
            contrast_threshold: p.contrast_threshold,
            edge_threshold: p.edge_threshold,
        };
        let first_octave: i32 = if p.upsample { -1 } else { 0 };
        let sigma = p.sigma;
        // Described keypoints of the octaves so far, and the responses of the distinct
        // keypoints (for the running budget threshold).
        let mut kept: Vec<(Candidate, [u8; params::DESCR_LEN])> = Vec::new();
        let mut responses: Vec<f32> = Vec::new();
        let key = |c: &Candidate| (c.kp.x, c.kp.y, c.kp.size, c.kp.angle);
        let by_key = |a: &Candidate, b: &Candidate| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(ka.2.total_cmp(&kb.2))
                .then(ka.3.total_cmp(&kb.3))
                .then(b.kp.response.total_cmp(&a.kp.response))
        };
        for o in 0..pyr.octaves {
            if o > 0 && !pyr.next_octave() {
                break;
            }
            let pyr: &Pyramid = pyr;
            // Extrema of the octave (row bands when threaded), in a fixed order.
            let hh = pyr.g(o, 0).h;
            // Split big octaves into row bands so threads balance.
            let band = if par { 64 } else { hh.max(1) };
            let jobs: Vec<(usize, usize)> = (0..hh.div_ceil(band))
                .map(|b| (b * band, ((b + 1) * band).min(hh)))
                .collect();
            let scan = |&(r0, r1): &(usize, usize)| {
                let mut v = Vec::new();
                detect::scan_octave(pyr, o, &dp, r0..r1, &mut v);
                v
            };
            let extrema: Vec<Extremum> = if par {
                jobs.par_iter().map(scan).collect::<Vec<_>>().concat()
            } else {
                jobs.iter().map(scan).collect::<Vec<_>>().concat()
            };
            let orient = |sc: &mut SampleScratch, e: &Extremum| -> Vec<Candidate> {
                let mut out = Vec::new();
                let size_base = sigma
                    * 2f32.powf((e.layer as f32 + e.xi) / layers as f32)
                    * (1u32 << e.octave) as f32
                    * 2.0;
                let scl_octv = size_base * 0.5 / (1u32 << e.octave) as f32;
                let img = pyr.g(e.octave, e.layer);
                let mut hist = [0f32; ORI_HIST_BINS];
                let maxv = orient::orientation_hist(
                    img,
                    e.c,
                    e.r,
                    (ORI_RADIUS * scl_octv).round_ties_even() as i64,
                    ORI_SIG_FCTR * scl_octv,
                    &mut hist,
                    sc,
                );
                let mut angles = Vec::new();
                orient::peak_angles(&hist, maxv, &mut angles);
                let ox = e.c as f32 + e.xc;
                let oy = e.r as f32 + e.xr;
                let to_input = (1u32 << e.octave) as f32 * if first_octave < 0 { 0.5 } else { 1.0 };
                let size = if first_octave < 0 {
                    size_base * 0.5
                } else {
                    size_base
                };
                for a in angles {
                    let kp = KeyPoint {
                        x: ox * to_input + crop.x0 as f32,
                        y: oy * to_input + crop.y0 as f32,
                        size,
                        angle: a,
                        response: e.response,
                        octave: e.octave as i32 + first_octave,
                    };
                    out.push(Candidate {
                        kp,
                        octave: e.octave,
                        layer: e.layer,
                        ox,
                        oy,
                        scl: scl_octv,
                    });
                }
                out
            };
            let mut cands: Vec<Candidate> = if par {
                extrema
                    .par_iter()
                    .map_init(SampleScratch::default, orient)
                    .collect::<Vec<_>>()
                    .concat()
            } else {
                let mut sc = SampleScratch::default();
                extrema
                    .iter()
                    .map(|e| orient(&mut sc, e))
                    .collect::<Vec<_>>()
                    .concat()
            };
            // Inside the region of interest (rounded position), as OpenCV's mask filter.
            cands.retain(|c| {
                let x = (c.kp.x + 0.5).floor();
                let y = (c.kp.y + 0.5).floor();
                x >= roi.x0 as f32 && x < roi.x1 as f32 && y >= roi.y0 as f32 && y < roi.y1 as f32
            });
            if cands.is_empty() {
                continue;
            }
            // The budget threshold: the N-th strongest response among the distinct
            // keypoints so far (keypoints of different octaves differ in size, so
            // duplicates occur within an octave only).
            let threshold = match p.max_features {
                Some(n) => {
                    let mut distinct = cands.clone();
                    distinct.sort_by(by_key);
                    distinct.dedup_by(|b, a| key(a) == key(b));
                    responses.extend(distinct.iter().map(|c| c.kp.response));
                    if n == 0 {
                        f32::INFINITY
                    } else if responses.len() >= n {
                        let mut r = responses.clone();
                        let (_, nth, _) = r.select_nth_unstable_by(n - 1, |a, b| b.total_cmp(a));
                        *nth
                    } else {
                        f32::NEG_INFINITY
                    }
                }
                None => f32::NEG_INFINITY,
            };
            cands.retain(|c| c.kp.response >= threshold);
            let describe = |sc: &mut SampleScratch, c: &Candidate| {
                let mut d = [0u8; params::DESCR_LEN];
                let mut ori = 360.0 - c.kp.angle;
                if (ori - 360.0).abs() < f32::EPSILON {
                    ori = 0.0;
                }
                descriptor::compute(pyr.g(c.octave, c.layer), c.ox, c.oy, ori, c.scl, &mut d, sc);
                d
            };
            // Describe in level, then row order so the level's rows stay in cache.
            cands.sort_by(|a, b| {
                a.layer
                    .cmp(&b.layer)
                    .then(a.oy.total_cmp(&b.oy))
                    .then(a.ox.total_cmp(&b.ox))
            });
            let described: Vec<[u8; params::DESCR_LEN]> = if par {
                cands
                    .par_iter()
                    .map_init(SampleScratch::default, describe)
                    .collect()
            } else {
                let mut sc = SampleScratch::default();
                cands.iter().map(|c| describe(&mut sc, c)).collect()
            };
            kept.extend(cands.into_iter().zip(described));
        }
        // Sort by position, size, angle and drop exact duplicates (OpenCV's
        // removeDuplicatedSorted), then keep the budget's strongest.
        kept.sort_by(|a, b| by_key(&a.0, &b.0));
        kept.dedup_by(|b, a| key(&a.0) == key(&b.0));
        if let Some(n) = p.max_features {
            if kept.len() > n {
                let mut idx: Vec<usize> = (0..kept.len()).collect();
                idx.sort_by(|&i, &j| {
                    kept[j]
                        .0
                        .kp
                        .response
                        .total_cmp(&kept[i].0.kp.response)
                        .then(i.cmp(&j))
                });
                idx.truncate(n);
                idx.sort_unstable();
                kept = idx.into_iter().map(|i| kept[i]).collect();
            }
        }
        let (keypoints, descriptors) = kept.into_iter().map(|(c, d)| (c.kp, d)).unzip();
        Features {
            keypoints,
            descriptors,
        }
    }
}
