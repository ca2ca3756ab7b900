//! CSR-DCF: discriminative correlation filter with channel and spatial reliability
//! (Lukežič, Vojíř, Čehovin Zajc, Matas, Kristan, IJCV 2018), written from the paper.
//!
//! Per frame: features (HOG, intensity, opponent colour) of a padded patch under a Hann
//! window; per-channel correlation with the learned filters, summed with channel reliability
//! weights; the peak gives the new position and its peak-to-sidelobe ratio the confidence;
//! a DSST scale filter gives the scale. Training finds, by ADMM, filters whose support is
//! limited to a spatial reliability mask. The mask is a smoothed per-pixel foreground
//! posterior from foreground/background colour histograms and a central spatial prior,
//! thresholded at 0.5 (the paper solves a Markov random field instead).

use crate::common::{
    check_frame, gaussian_labels, peak_subpixel, Core, Decision, Policy, TemplateSpec,
};
use crate::features::{extract, hann2, FeatScratch, FeatureSet};
use crate::fft::Fft2;
use crate::scale::ScaleParams;
use crate::{Rect, TrackError, TrackOutput, Tracker};
use image::RgbImage;
use rustfft::num_complex::Complex32;

/// Parameters of [`Csrt`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsrtParams {
    /// Context around the target: the template is the box grown by
    /// `padding * sqrt(w * h)` in width and in height.
    pub padding: f32,
    /// The working template is scaled so its area is at most `template_size^2` pixels.
    pub template_size: f32,
    /// Small templates are upsampled so their shorter side is at least this many pixels.
    pub min_template_side: f32,
    /// Feature cell size in pixels.
    pub cell: usize,
    /// Width of the desired response (Gaussian sigma), in cells.
    pub gsl_sigma: f32,
    /// ADMM iterations per frame.
    pub admm_iterations: usize,
    /// Filter learning rate.
    pub filter_lr: f32,
    /// Channel-weight learning rate.
    pub weights_lr: f32,
    /// Weight channels by reliability.
    pub use_channel_weights: bool,
    /// Constrain the filter to the spatial reliability map (otherwise to the box).
    pub use_segmentation: bool,
    /// Colour histogram bins per channel.
    pub hist_bins: usize,
    /// Colour histogram learning rate.
    pub hist_lr: f32,
    /// Peak-to-sidelobe ratio below which a frame is a failure: nothing is learned and the
    /// target is reported lost.
    pub psr_lost: f32,
    /// A frame whose PSR falls below this fraction of its running mean is uncertain: nothing
    /// is learned (filters, channel weights, colour models, scale), the box is predicted.
    pub psr_relative_lost: f32,
    /// Low-confidence frames in a row after which the target is reported lost; until then the
    /// predicted box is reported with `lost = false` (a short partial occlusion).
    pub max_predicted_frames: u32,
    /// Feature channels.
    pub features: FeatureSet,
    /// Scale filter.
    pub scale: ScaleParams,
}

impl Default for CsrtParams {
    fn default() -> Self {
        CsrtParams {
            padding: 2.0,
            template_size: 200.0,
            min_template_side: 80.0,
            cell: 4,
            gsl_sigma: 1.0,
            admm_iterations: 4,
            filter_lr: 0.02,
            weights_lr: 0.02,
            use_channel_weights: true,
            use_segmentation: true,
            hist_bins: 16,
            hist_lr: 0.04,
            psr_lost: 5.0,
            psr_relative_lost: 0.6,
            max_predicted_frames: 10,
            features: FeatureSet::default(),
            scale: ScaleParams::default(),
        }
    }
}

/// The CSR-DCF tracker. Create with [`Csrt::new`], then `init` and `update`.
pub struct Csrt {
    p: CsrtParams,
    st: Option<State>,
}

struct State {
    core: Core,
    fft: Fft2,
    yf: Vec<Complex32>,
    window: Vec<f32>,
    default_mask: Vec<f32>,
    mask: Vec<f32>,
    filters: Vec<Vec<Complex32>>,
    weights: Vec<f32>,
    det_rel: Vec<f32>,
    hist_fg: Vec<f32>,
    hist_bg: Vec<f32>,
    // scratch
    feat_s: FeatScratch,
    feats: Vec<Vec<f32>>,
    spec: Vec<Vec<Complex32>>,
    cspec: Vec<Vec<Complex32>>,
    spat: Vec<Vec<f32>>,
    g: Vec<Vec<Complex32>>,
    hm: Vec<Vec<Complex32>>,
    lag: Vec<Vec<Complex32>>,
    resp: Vec<f32>,
    post: Vec<f32>,
}

impl Csrt {
    /// A tracker with these parameters.
    pub fn new(p: CsrtParams) -> Self {
        Csrt { p, st: None }
    }

    /// The parameters.
    pub fn params(&self) -> &CsrtParams {
        &self.p
    }
}

impl State {
    fn features(&mut self, set: FeatureSet, cell: usize) {
        extract(
            &self.core.rgb,
            self.core.ww,
            self.core.wh,
            cell,
            set,
            &self.window,
            &mut self.feat_s,
            &mut self.feats,
        );
        let n = self.fft.len();
        let k = self.feats.len();
        self.spec
            .resize_with(k, || vec![Complex32::new(0.0, 0.0); n]);
        self.fft.forward_real_many(&self.feats, &mut self.spec);
    }

    fn hist_index(p: &[f32; 3], bins: usize) -> usize {
        let q = |v: f32| ((v * bins as f32) as usize).min(bins - 1);
        (q(p[0]) * bins + q(p[1])) * bins + q(p[2])
    }

    /// Updates the colour models from `self.rgb` and recomputes the spatial reliability mask.
    fn segment(&mut self, p: &CsrtParams, first: bool) {
        let bins = p.hist_bins.clamp(2, 64);
        let nb = bins * bins * bins;
        let (ww, wh) = (self.core.ww, self.core.wh);
        let tw = self.core.target.0 * self.core.ratio;
        let th = self.core.target.1 * self.core.ratio;
        let (x0, x1) = (ww as f32 * 0.5 - tw * 0.5, ww as f32 * 0.5 + tw * 0.5);
        let (y0, y1) = (wh as f32 * 0.5 - th * 0.5, wh as f32 * 0.5 + th * 0.5);
        let mut hf = vec![0.0f32; nb];
        let mut hb = vec![0.0f32; nb];
        for y in 0..wh {
            let yc = y as f32 + 0.5;
            for x in 0..ww {
                let xc = x as f32 + 0.5;
                let i = Self::hist_index(&self.core.rgb[y * ww + x], bins);
                if xc >= x0 && xc < x1 && yc >= y0 && yc < y1 {
                    hf[i] += 1.0;
                } else {
                    hb[i] += 1.0;
                }
            }
        }
        let norm = |h: &mut Vec<f32>| {
            let s: f32 = h.iter().sum();
            if s > 0.0 {
                for v in h.iter_mut() {
                    *v /= s;
                }
            }
        };
        norm(&mut hf);
        norm(&mut hb);
        if first || self.hist_fg.len() != nb {
            self.hist_fg = hf;
            self.hist_bg = hb;
        } else {
            let lr = p.hist_lr;
            for (m, v) in self.hist_fg.iter_mut().zip(&hf) {
                *m = *m * (1.0 - lr) + v * lr;
            }
            for (m, v) in self.hist_bg.iter_mut().zip(&hb) {
                *m = *m * (1.0 - lr) + v * lr;
            }
        }
        if !p.use_segmentation {
            self.mask.clone_from(&self.default_mask);
            return;
        }
        // per-pixel posterior with a central prior, averaged per cell
        let cell = p.cell;
        let (cw, chh) = (self.core.cw, self.core.ch);
        self.post.clear();
        self.post.resize(cw * chh, 0.0);
        let (mx, my) = (ww as f32 * 0.5, wh as f32 * 0.5);
        for y in 0..chh * cell {
            let dy = (y as f32 + 0.5 - my) / (0.5 * th).max(1.0);
            for x in 0..cw * cell {
                let dx = (x as f32 + 0.5 - mx) / (0.5 * tw).max(1.0);
                let r2 = dx * dx + dy * dy;
                let prior = 0.5 + 0.4 * (1.0 - r2).max(0.0);
                let i = Self::hist_index(&self.core.rgb[y * ww + x], bins);
                let pf = self.hist_fg[i] * prior;
                let pb = self.hist_bg[i] * (1.0 - prior);
                let post = if pf + pb > 1e-12 { pf / (pf + pb) } else { 0.5 };
                self.post[(y / cell) * cw + x / cell] += post;
            }
        }
        let inv = 1.0 / (cell * cell) as f32;
        // 3x3 smoothing, threshold, limit to the box grown by one cell
        self.mask.clear();
        self.mask.resize(cw * chh, 0.0);
        let mut count = 0.0;
        for cy in 0..chh {
            for cx in 0..cw {
                if self.default_mask_grown(cx, cy, tw, th, cell) {
                    let mut s = 0.0;
                    let mut n = 0.0;
                    for yy in cy.saturating_sub(1)..(cy + 2).min(chh) {
                        for xx in cx.saturating_sub(1)..(cx + 2).min(cw) {
                            s += self.post[yy * cw + xx];
                            n += 1.0;
                        }
                    }
                    if s * inv / n > 0.5 {
                        self.mask[cy * cw + cx] = 1.0;
                        count += 1.0;
                    }
                }
            }
        }
        let box_cells: f32 = self.default_mask.iter().sum();
        if count < 0.1 * box_cells.max(1.0) {
            self.mask.clone_from(&self.default_mask);
        }
    }

    fn default_mask_grown(&self, cx: usize, cy: usize, tw: f32, th: f32, cell: usize) -> bool {
        let c = cell as f32;
        let xc = (cx as f32 + 0.5) * c - self.core.ww as f32 * 0.5;
        let yc = (cy as f32 + 0.5) * c - self.core.wh as f32 * 0.5;
        xc.abs() <= tw * 0.5 + c && yc.abs() <= th * 0.5 + c
    }

    /// Learns filters from `self.spec` constrained to `self.mask` by ADMM into `self.hm`, and
    /// returns per-channel learning reliability (max of each channel's training response).
    fn learn(&mut self, p: &CsrtParams) -> Vec<f32> {
        let n = self.fft.len();
        let k = self.spec.len();
        let zero = Complex32::new(0.0, 0.0);
        for v in [&mut self.g, &mut self.hm, &mut self.lag, &mut self.cspec] {
            v.resize_with(k, || vec![zero; n]);
        }
        self.spat.resize_with(k, || vec![0.0; n]);
        let lambda = 0.01f32;
        let mut mu = 5.0f32;
        let beta = 3.0f32;
        let mu_max = 20.0f32;
        // initial: unconstrained solution
        for c in 0..k {
            let f = &self.spec[c];
            let hm = &mut self.hm[c];
            let l = &mut self.lag[c];
            for i in 0..n {
                let sxy = f[i] * self.yf[i].conj();
                hm[i] = sxy / (f[i].norm_sqr() + lambda);
                l[i] = zero;
            }
        }
        let d = n as f32;
        for _ in 0..p.admm_iterations.max(1) {
            for c in 0..k {
                let f = &self.spec[c];
                let (g, hm, l, cs) = (
                    &mut self.g[c],
                    &self.hm[c],
                    &self.lag[c],
                    &mut self.cspec[c],
                );
                for i in 0..n {
                    let sxy = f[i] * self.yf[i].conj();
                    g[i] = (sxy + hm[i] * mu - l[i]) / (f[i].norm_sqr() + mu);
                    cs[i] = g[i] * mu + l[i];
                }
            }
            self.fft.inverse_real_many(&self.cspec, &mut self.spat);
            let s = 1.0 / (lambda / (2.0 * d) + mu);
            for c in 0..k {
                for (v, &m) in self.spat[c].iter_mut().zip(&self.mask) {
                    *v *= m * s;
                }
            }
            self.fft.forward_real_many(&self.spat, &mut self.hm);
            for c in 0..k {
                let (g, hm, l) = (&self.g[c], &self.hm[c], &mut self.lag[c]);
                for i in 0..n {
                    l[i] += (g[i] - hm[i]) * mu;
                }
            }
            mu = (mu * beta).min(mu_max);
        }
        // learning reliability: max of each channel's response on its own training sample
        for c in 0..k {
            let (f, h, cs) = (&self.spec[c], &self.hm[c], &mut self.cspec[c]);
            for i in 0..n {
                cs[i] = h[i].conj() * f[i];
            }
        }
        self.fft.inverse_real_many(&self.cspec, &mut self.spat);
        self.spat
            .iter()
            .map(|r| r.iter().cloned().fold(0.0f32, f32::max))
            .collect()
    }
}

impl Tracker for Csrt {
    fn init(&mut self, frame: &RgbImage, rect: Rect) -> Result<(), TrackError> {
        let p = self.p;
        let spec = TemplateSpec {
            padding: p.padding,
            template_size: p.template_size,
            min_template_side: p.min_template_side,
            cell: p.cell,
            min_cells: 4,
        };
        let policy = Policy {
            psr_lost: p.psr_lost,
            psr_relative: p.psr_relative_lost,
            max_predicted: p.max_predicted_frames,
        };
        let mut core = Core::new(frame, rect, spec, policy, p.scale)?;
        let (cw, chh, cell) = (core.cw, core.ch, core.cell);
        let (ww, wh) = (core.ww, core.wh);
        let window = hann2(cw, chh);
        let y = gaussian_labels(cw, chh, p.gsl_sigma.max(0.1));
        let mut fft = Fft2::new(cw, chh);
        let mut yf: Vec<Complex32> = y.iter().map(|&v| Complex32::new(v, 0.0)).collect();
        fft.forward(&mut yf);
        let mut default_mask = vec![0.0f32; cw * chh];
        let (twr, thr) = (rect.w * core.ratio, rect.h * core.ratio);
        for cy in 0..chh {
            for cx in 0..cw {
                let xc = (cx as f32 + 0.5) * cell as f32 - ww as f32 * 0.5;
                let yc = (cy as f32 + 0.5) * cell as f32 - wh as f32 * 0.5;
                if xc.abs() <= (twr * 0.5).max(cell as f32 * 0.5)
                    && yc.abs() <= (thr * 0.5).max(cell as f32 * 0.5)
                {
                    default_mask[cy * cw + cx] = 1.0;
                }
            }
        }
        core.sample(frame);
        let mut st = State {
            core,
            fft,
            yf,
            window,
            mask: default_mask.clone(),
            default_mask,
            filters: Vec::new(),
            weights: Vec::new(),
            det_rel: Vec::new(),
            hist_fg: Vec::new(),
            hist_bg: Vec::new(),
            feat_s: FeatScratch::default(),
            feats: Vec::new(),
            spec: Vec::new(),
            cspec: Vec::new(),
            spat: Vec::new(),
            g: Vec::new(),
            hm: Vec::new(),
            lag: Vec::new(),
            resp: Vec::new(),
            post: Vec::new(),
        };
        st.segment(&p, true);
        st.features(p.features, cell);
        let lrn = st.learn(&p);
        st.filters.clone_from(&st.hm);
        let k = lrn.len();
        st.weights = normalise(lrn.iter().map(|v| v.max(0.0)).collect(), k);
        st.det_rel = vec![1.0; k];
        self.st = Some(st);
        Ok(())
    }

    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError> {
        let p = self.p;
        let st = self.st.as_mut().ok_or(TrackError::NotInitialised)?;
        check_frame(frame, st.core.frame_size)?;
        let cell = st.core.cell;
        // detection
        let flat = st.core.sample(frame);
        st.features(p.features, cell);
        let n = st.fft.len();
        let k = st.spec.len();
        for c in 0..k {
            let (f, h, cs) = (&st.spec[c], &st.filters[c], &mut st.cspec[c]);
            for i in 0..n {
                cs[i] = h[i].conj() * f[i];
            }
        }
        st.fft.inverse_real_many(&st.cspec, &mut st.spat);
        st.resp.clear();
        st.resp.resize(n, 0.0);
        for c in 0..k {
            let wgt = if p.use_channel_weights {
                st.weights[c]
            } else {
                1.0 / k as f32
            };
            for (r, &v) in st.resp.iter_mut().zip(&st.spat[c]) {
                *r += wgt * v;
            }
        }
        let (ex, ey) = st.core.exclusion();
        let (gx, gy, conf) = st.core.locate(&st.resp, flat, ex, ey);
        if let Decision::Report(out) = st.core.decide(gx, gy, conf, frame) {
            return Ok(out);
        }
        // detection reliability per channel: 1 - min(second peak / first peak, 0.5)
        let (cw, chh) = (st.core.cw, st.core.ch);
        for c in 0..k {
            st.det_rel[c] = detection_reliability(&st.spat[c], cw, chh, ex, ey);
        }
        st.core.rescale(frame);
        // training at the new position and scale
        st.core.sample(frame);
        st.segment(&p, false);
        st.features(p.features, cell);
        let lrn = st.learn(&p);
        let lr = p.filter_lr;
        for c in 0..k {
            for (h, &v) in st.filters[c].iter_mut().zip(&st.hm[c]) {
                *h = *h * (1.0 - lr) + v * lr;
            }
        }
        let neww = normalise((0..k).map(|c| lrn[c].max(0.0) * st.det_rel[c]).collect(), k);
        let wl = p.weights_lr;
        for c in 0..k {
            st.weights[c] = st.weights[c] * (1.0 - wl) + neww[c] * wl;
        }
        st.weights = normalise(std::mem::take(&mut st.weights), k);
        Ok(st.core.finish(conf))
    }

    fn name(&self) -> &'static str {
        "csrt"
    }
}

fn normalise(mut v: Vec<f32>, k: usize) -> Vec<f32> {
    let s: f32 = v.iter().filter(|x| x.is_finite()).sum();
    if s > 1e-12 && s.is_finite() {
        for x in v.iter_mut() {
            *x = if x.is_finite() { *x / s } else { 0.0 };
        }
    } else {
        v = vec![1.0 / k.max(1) as f32; k];
    }
    v
}

fn detection_reliability(r: &[f32], w: usize, h: usize, ex: usize, ey: usize) -> f32 {
    let (_, _, px, py, p1) = peak_subpixel(r, w, h);
    if p1.is_nan() || p1 <= 0.0 {
        return 0.0;
    }
    let mut p2 = f32::NEG_INFINITY;
    for y in 0..h {
        let dy = (y as isize - py as isize).rem_euclid(h as isize) as usize;
        let dy = dy.min(h - dy);
        for x in 0..w {
            let dx = (x as isize - px as isize).rem_euclid(w as isize) as usize;
            let dx = dx.min(w - dx);
            if dx <= ex && dy <= ey {
                continue;
            }
            p2 = p2.max(r[y * w + x]);
        }
    }
    if !p2.is_finite() {
        return 1.0;
    }
    1.0 - (p2.max(0.0) / p1).min(0.5)
}
