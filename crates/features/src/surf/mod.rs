//! SURF, Speeded-Up Robust Features (Bay, Ess, Tuytelaars, Van Gool, CVIU 110(3), 2008),
//! written from the paper.
//!
//! Stages, one file each: [`params`] (options and constants), [`integral`] (the integral
//! image), [`hessian`] (box-filter Fast-Hessian responses per octave and interval),
//! `detect` (threshold, 3 × 3 × 3 non-maximum suppression, quadratic interpolation in
//! position and scale), `orient` (Haar-wavelet orientation), `descriptor` (64-D or
//! extended 128-D descriptor).
//!
//! The output is the crate's [`Features`], so [`crate::match_descriptors`] and
//! [`crate::find_homography`] take it unchanged:
//! - `KeyPoint::size` is the interpolated filter side `L` in pixels; the keypoint's
//!   scale is `s = 1.2 · L / 9` (the 9 × 9 filter approximates σ = 1.2), and the
//!   descriptor window is `20 s` wide;
//! - `angle` is the orientation in degrees in [0, 360), measured in image axes (x right,
//!   y down: clockwise on screen); 0 for upright SURF;
//! - `response` is the determinant of the approximated Hessian, `octave` the octave index
//!   from 0;
//! - descriptors: the unit-length float vector `v` as bytes `128 + 255 · v` (clamped),
//!   64-D in the first 64 bytes and 0 after them, or 128-D extended filling all; L2
//!   distances (and so Lowe's ratios) are the float ones times 255 up to quantisation.
//!
//! The sign of the Laplacian (`Dxx + Dyy`: bright blobs on a dark background are
//! negative) is returned by [`Surf::detect_and_compute_signed`];
//! [`crate::matching::match_descriptors_signed`] compares only points of equal sign, as
//! the paper proposes.

pub mod hessian;
pub mod integral;
pub mod params;

pub(crate) mod descriptor;
pub(crate) mod detect;
pub(crate) mod orient;

use image::GrayImage;

use crate::{FeatureError, Features, KeyPoint, Roi};
use detect::Point;
use hessian::{compute_layer, filter_size, grid, responses_at, subsample_layer, Layer, RowScratch};
use integral::Integral;
pub use params::SurfParams;
use params::{BASE_SCALE, BASE_SIZE};

/// Margin (input pixels) kept around a region of interest, as SIFT's. Keypoints whose
/// filters and windows fit inside the grown region are found and described as on the
/// whole image; larger ones near the region's edge may be missed or differ (the 27 × 27
/// filter reaches 13 px, a descriptor window 10·√2 s). The grown region's origin is
/// rounded down to the coarsest sampling step, so the octaves' grids are the whole
/// image's.
pub const ROI_MARGIN: u32 = 24;

/// SURF output with the sign of the Laplacian of every keypoint.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfFeatures {
    /// Keypoints and descriptors.
    pub features: Features,
    /// Per keypoint, the sign of the Laplacian `Dxx + Dyy` at its maximum: −1 (a bright
    /// blob on a dark background) or +1 (dark on bright; 0 counts as +1).
    pub laplacian: Vec<i8>,
}

/// A SURF detector with scratch buffers reused across calls.
#[derive(Debug, Clone, Default)]
pub struct Surf {
    params: SurfParams,
    crop: Vec<u8>,
    ii: Integral,
    layers: Vec<Layer>,
    coarse: Vec<Layer>,
    rows: RowScratch,
}

impl Surf {
    /// A detector with these options.
    pub fn new(params: SurfParams) -> Self {
        Self {
            params,
            ..Self::default()
        }
    }

    /// The options.
    pub fn params(&self) -> &SurfParams {
        &self.params
    }

    /// Detects keypoints (inside `roi` if given) and computes their descriptors.
    ///
    /// With a region of interest only the region grown by [`ROI_MARGIN`] pixels is
    /// processed, and only keypoints whose rounded position lies inside the region are
    /// returned (in full-image coordinates). Zero-sized images and invalid options are
    /// an error; images too small for the smallest filter give no keypoints.
    pub fn detect_and_compute(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<Features, FeatureError> {
        Ok(self.detect_and_compute_signed(image, roi)?.features)
    }

    /// [`Self::detect_and_compute`] with the sign of each keypoint's Laplacian.
    pub fn detect_and_compute_signed(
        &mut self,
        image: &GrayImage,
        roi: Option<Roi>,
    ) -> Result<SurfFeatures, FeatureError> {
        let (iw, ih) = image.dimensions();
        if iw == 0 || ih == 0 {
            return Err(FeatureError::BadImage(format!(
                "image is {iw}×{ih}: nothing to detect in"
            )));
        }
        let p = self.params.clone();
        check_params(&p)?;
        let whole = Roi {
            x0: 0,
            y0: 0,
            x1: iw,
            y1: ih,
        };
        let (roi, crop) = match roi {
            None => (whole, whole),
            Some(r) => {
                let r = Roi {
                    x0: r.x0.min(iw),
                    y0: r.y0.min(ih),
                    x1: r.x1.min(iw),
                    y1: r.y1.min(ih),
                };
                if r.x1 <= r.x0 || r.y1 <= r.y0 {
                    return Ok(SurfFeatures::default());
                }
                // The grown region starts on a multiple of the coarsest octave's step, so
                // every octave samples the same pixels as on the whole image.
                let align = (p.init_step << (p.octaves - 1)).min(1 << 20) as u32;
                let c = Roi {
                    x0: r.x0.saturating_sub(ROI_MARGIN) / align * align,
                    y0: r.y0.saturating_sub(ROI_MARGIN) / align * align,
                    x1: r.x1.saturating_add(ROI_MARGIN).min(iw),
                    y1: r.y1.saturating_add(ROI_MARGIN).min(ih),
                };
                (r, c)
            }
        };
        let (w, h) = ((crop.x1 - crop.x0) as usize, (crop.y1 - crop.y0) as usize);
        if crop == whole {
            self.ii.rebuild(image.as_raw(), w, h);
        } else {
            self.crop.clear();
            let raw = image.as_raw();
            for y in crop.y0..crop.y1 {
                let s = (y as usize) * iw as usize + crop.x0 as usize;
                self.crop.extend_from_slice(&raw[s..s + w]);
            }
            self.ii.rebuild(&self.crop, w, h);
        }
        let points = self.detect(&p, w, h);
        let (ox, oy) = (crop.x0 as f32, crop.y0 as f32);
        let mut points: Vec<Point> = points
            .into_iter()
            .filter(|q| {
                let x = (q.x + ox + 0.5).floor();
                let y = (q.y + oy + 0.5).floor();
                x >= roi.x0 as f32 && x < roi.x1 as f32 && y >= roi.y0 as f32 && y < roi.y1 as f32
            })
            .collect();
        if let Some(n) = p.max_features {
            keep_strongest(&mut points, n);
        }
        let mut out = SurfFeatures::default();
        out.features.keypoints.reserve(points.len());
        out.features.descriptors.reserve(points.len());
        out.laplacian.reserve(points.len());
        let mut scratch = Vec::new();
        let mut fdesc = [0f32; 128];
        let n = if p.extended { 128 } else { 64 };
        for q in &points {
            let s = BASE_SCALE * q.size / BASE_SIZE as f32;
            let theta = if p.upright {
                0.0
            } else {
                orient::orientation(&self.ii, q.x, q.y, s, &mut scratch)
            };
            descriptor::compute_float(&self.ii, q.x, q.y, s, theta, p.extended, &mut fdesc);
            let mut d = [0u8; 128];
            descriptor::quantise(&fdesc, n, &mut d);
            let mut angle = theta.to_degrees();
            if !(angle < 360.0) || angle < 0.0 {
                angle = 0.0;
            }
            let trace = responses_at(&self.ii, q.layer_size, q.px, q.py)
                .map_or(0.0, |(dxx, dyy, _)| dxx + dyy);
            out.features.keypoints.push(KeyPoint {
                x: q.x + ox,
                y: q.y + oy,
                size: q.size,
                angle,
                response: q.response,
                octave: q.octave as i32,
            });
            out.features.descriptors.push(d);
            out.laplacian.push(if trace < 0.0 { -1 } else { 1 });
        }
        Ok(out)
    }

    /// The located maxima of all octaves, in octave, interval, row, column order.
    ///
    /// An octave's intervals `0, 1, …` use the filters of the previous octave's
    /// intervals `1, 3, …` on a grid of twice the step, so those are subsampled rather
    /// than computed again.
    fn detect(&mut self, p: &SurfParams, w: usize, h: usize) -> Vec<Point> {
        let mut points = Vec::new();
        self.layers.resize_with(p.intervals, Layer::default);
        self.coarse.resize_with(p.intervals, Layer::default);
        let mut prev_cols = 0;
        for o in 0..p.octaves {
            // The octave needs its third filter inside the image.
            if filter_size(o, 2) > w.min(h) {
                break;
            }
            let step = p.init_step << o;
            let (cols, rows) = grid(w, h, step);
            // `layers` holds the previous octave; build this one in `coarse`, then swap.
            for i in 0..p.intervals {
                let size = filter_size(o, i);
                let reuse = o > 0 && 2 * i + 1 < p.intervals;
                if reuse {
                    subsample_layer(
                        &self.layers[2 * i + 1],
                        prev_cols,
                        cols,
                        rows,
                        &mut self.coarse[i],
                    );
                } else {
                    compute_layer(&self.ii, size, step, &mut self.coarse[i], &mut self.rows);
                }
                debug_assert_eq!(self.coarse[i].size, size);
            }
            std::mem::swap(&mut self.layers, &mut self.coarse);
            prev_cols = cols;
            detect::find_maxima(
                &self.layers,
                cols,
                rows,
                step,
                o,
                w,
                h,
                p.hessian_threshold,
                &mut points,
            );
        }
        points
    }
}

/// The options' ranges, checked before any work: an error names the option.
fn check_params(p: &SurfParams) -> Result<(), FeatureError> {
    if p.intervals < 3 || p.intervals > 32 {
        return Err(FeatureError::BadImage(format!(
            "SURF intervals must be in 3..=32, got {}",
            p.intervals
        )));
    }
    if p.octaves == 0 || p.octaves > 12 {
        return Err(FeatureError::BadImage(format!(
            "SURF octaves must be in 1..=12, got {}",
            p.octaves
        )));
    }
    if p.init_step == 0 || p.init_step > 64 {
        return Err(FeatureError::BadImage(format!(
            "SURF init_step must be in 1..=64, got {}",
            p.init_step
        )));
    }
    if !p.hessian_threshold.is_finite() {
        return Err(FeatureError::BadImage(format!(
            "SURF hessian_threshold must be finite, got {}",
            p.hessian_threshold
        )));
    }
    Ok(())
}

/// Keeps the `n` strongest of `points` (ties: the earlier), in their order.
fn keep_strongest(points: &mut Vec<Point>, n: usize) {
    if points.len() <= n {
        return;
    }
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&i, &j| {
        points[j]
            .response
            .total_cmp(&points[i].response)
            .then(i.cmp(&j))
    });
    idx.truncate(n);
    idx.sort_unstable();
    *points = idx.into_iter().map(|i| points[i]).collect();
}
