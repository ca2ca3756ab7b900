//! KCF (Henriques et al., TPAMI 2015): kernelised correlation filter with a Gaussian kernel on
//! HOG and intensity cells, with a DSST scale filter added for growing targets.

use crate::common::{
    check_frame, gaussian_labels, nice_size, patch_std, peak_subpixel, psr, validate_init, wrap,
    LossJudge,
};
use crate::common::{near, Verdict};
use crate::features::{extract, hann2, sample_rgb, FeatScratch, FeatureSet};
use crate::fft::Fft2;
use crate::scale::{ScaleFilter, ScaleParams};
use crate::{Rect, TrackError, TrackOutput, Tracker};
use image::RgbImage;
use rustfft::num_complex::Complex32;

/// Parameters of [`Kcf`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KcfParams {
    /// The template is the box grown by `padding * sqrt(w * h)` each way.
    pub padding: f32,
    /// Working template area cap, `template_size^2` pixels.
    pub template_size: f32,
    /// Minimum shorter side of the working template, pixels.
    pub min_template_side: f32,
    /// Feature cell size, pixels.
    pub cell: usize,
    /// Desired response sigma as a fraction of sqrt(target area) in cells.
    pub output_sigma_factor: f32,
    /// Gaussian kernel width.
    pub kernel_sigma: f32,
    /// Regularisation.
    pub lambda: f32,
    /// Learning rate.
    pub learning_rate: f32,
    /// PSR below which the target is reported lost.
    pub psr_lost: f32,
    /// The target is also reported lost when the PSR falls below this fraction of its
    /// running mean over tracked frames.
    pub psr_relative_lost: f32,
    /// Feature channels.
    pub features: FeatureSet,
    /// Scale filter.
    pub scale: ScaleParams,
}

impl Default for KcfParams {
    fn default() -> Self {
        KcfParams {
            padding: 1.5,
            template_size: 120.0,
            min_template_side: 64.0,
            cell: 4,
            output_sigma_factor: 0.1,
            kernel_sigma: 0.5,
            lambda: 1e-4,
            learning_rate: 0.02,
            psr_lost: 5.0,
            psr_relative_lost: 0.6,
            features: FeatureSet {
                hog: true,
                grey: true,
                colour: false,
            },
            scale: ScaleParams {
                scales: 17,
                step: 1.03,
                ..ScaleParams::default()
            },
        }
    }
}

/// The KCF tracker.
pub struct Kcf {
    p: KcfParams,
    st: Option<State>,
}

struct State {
    frame_size: (u32, u32),
    cx: f32,
    cy: f32,
    scale: f32,
    judge: LossJudge,
    min_scale: f32,
    max_scale: f32,
    target: (f32, f32),
    template: (f32, f32),
    ww: usize,
    wh: usize,
    cw: usize,
    ch: usize,
    ratio: f32,
    fft: Fft2,
    yf: Vec<Complex32>,
    window: Vec<f32>,
    model_x: Vec<Vec<Complex32>>,
    model_alpha: Vec<Complex32>,
    rgb: Vec<[f32; 3]>,
    feat_s: FeatScratch,
    feats: Vec<Vec<f32>>,
    spec: Vec<Vec<Complex32>>,
    k: Vec<Complex32>,
    resp: Vec<f32>,
    scale_filter: ScaleFilter,
    trained: bool,
}

impl Kcf {
    /// A tracker with these parameters.
    pub fn new(p: KcfParams) -> Self {
        Kcf { p, st: None }
    }
}

impl State {
    fn rect(&self) -> Rect {
        let (w, h) = (self.target.0 * self.scale, self.target.1 * self.scale);
        Rect {
            x: self.cx - w * 0.5,
            y: self.cy - h * 0.5,
            w,
            h,
        }
    }

    /// Samples and transforms features at the current centre and scale; true if flat.
    fn features(&mut self, frame: &RgbImage, p: &KcfParams) -> bool {
        sample_rgb(
            frame,
            self.cx,
            self.cy,
            self.template.0 * self.scale,
            self.template.1 * self.scale,
            self.ww,
            self.wh,
            &mut self.rgb,
        );
        let flat = patch_std(&self.rgb) < 1e-3;
        extract(
            &self.rgb,
            self.ww,
            self.wh,
            p.cell,
            p.features,
            &self.window,
            &mut self.feat_s,
            &mut self.feats,
        );
        let n = self.fft.len();
        self.spec
            .resize_with(self.feats.len(), || vec![Complex32::new(0.0, 0.0); n]);
        self.fft.forward_real_many(&self.feats, &mut self.spec);
        flat
    }

    /// Gaussian kernel correlation of `a` (model) with `self.spec`, transformed, into `self.k`.
    fn kernel(&mut self, a: &[Vec<Complex32>], sigma: f32) {
        let n = self.fft.len();
        let nf = n as f32;
        let mut an = 0.0f32;
        let mut bn = 0.0f32;
        self.k.clear();
        self.k.resize(n, Complex32::new(0.0, 0.0));
        for (x, z) in a.iter().zip(&self.spec) {
            for i in 0..n {
                an += x[i].norm_sqr();
                bn += z[i].norm_sqr();
                self.k[i] += x[i].conj() * z[i];
            }
        }
        an /= nf;
        bn /= nf;
        self.fft.inverse(&mut self.k);
        let total = nf * a.len().max(1) as f32;
        for v in self.k.iter_mut() {
            let d = ((an + bn - 2.0 * v.re) / total).max(0.0);
            *v = Complex32::new((-d / (sigma * sigma)).exp(), 0.0);
        }
        self.fft.forward(&mut self.k);
    }

    fn train(&mut self, p: &KcfParams) {
        let x = std::mem::take(&mut self.spec);
        self.spec = x.clone();
        self.kernel(&x, p.kernel_sigma);
        let lr = if self.trained { p.learning_rate } else { 1.0 };
        let n = self.fft.len();
        self.model_alpha.resize(n, Complex32::new(0.0, 0.0));
        self.model_x
            .resize_with(x.len(), || vec![Complex32::new(0.0, 0.0); n]);
        for i in 0..n {
            let a = self.yf[i] / (self.k[i] + p.lambda);
            self.model_alpha[i] = self.model_alpha[i] * (1.0 - lr) + a * lr;
        }
        for (m, v) in self.model_x.iter_mut().zip(&x) {
            for i in 0..n {
                m[i] = m[i] * (1.0 - lr) + v[i] * lr;
            }
        }
        self.trained = true;
    }
}

impl Tracker for Kcf {
    fn init(&mut self, frame: &RgbImage, rect: Rect) -> Result<(), TrackError> {
        validate_init(frame, rect)?;
        let p = self.p;
        let cell = p.cell.clamp(1, 16);
        let p = KcfParams { cell, ..p };
        let (tw, th) = (rect.w, rect.h);
        let pad = p.padding.max(0.0) * (tw * th).sqrt();
        let (pw, ph) = (tw + pad, th + pad);
        let mut ratio = 1.0f32;
        if pw * ph > p.template_size * p.template_size {
            ratio = p.template_size / (pw * ph).sqrt();
        }
        if pw.min(ph) * ratio < p.min_template_side {
            ratio = p.min_template_side / pw.min(ph);
        }
        let cw = nice_size(((pw * ratio) / cell as f32).round().max(4.0) as usize);
        let chh = nice_size(((ph * ratio) / cell as f32).round().max(4.0) as usize);
        let (ww, wh) = (cw * cell, chh * cell);
        let sigma = ((tw * th).sqrt() * ratio / cell as f32 * p.output_sigma_factor).max(0.5);
        let mut fft = Fft2::new(cw, chh);
        let mut yf: Vec<Complex32> = gaussian_labels(cw, chh, sigma)
            .into_iter()
            .map(|v| Complex32::new(v, 0.0))
            .collect();
        fft.forward(&mut yf);
        let (fw, fh) = (frame.width() as f32, frame.height() as f32);
        let mut st = State {
            frame_size: (frame.width(), frame.height()),
            cx: rect.x + tw * 0.5,
            cy: rect.y + th * 0.5,
            scale: 1.0,
            judge: LossJudge::new(p.psr_lost, p.psr_relative_lost),
            min_scale: (4.0 / tw.min(th)).min(1.0),
            max_scale: (fw / tw).min(fh / th).max(1.0) * 1.5,
            target: (tw, th),
            template: (ww as f32 / ratio, wh as f32 / ratio),
            ww,
            wh,
            cw,
            ch: chh,
            ratio,
            fft,
            yf,
            window: hann2(cw, chh),
            model_x: Vec::new(),
            model_alpha: Vec::new(),
            rgb: Vec::new(),
            feat_s: FeatScratch::default(),
            feats: Vec::new(),
            spec: Vec::new(),
            k: Vec::new(),
            resp: Vec::new(),
            scale_filter: ScaleFilter::new(p.scale, tw, th),
            trained: false,
        };
        st.features(frame, &p);
        st.train(&p);
        st.scale_filter.train(frame, st.cx, st.cy, tw, th);
        self.st = Some(st);
        Ok(())
    }

    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError> {
        let p = self.p;
        let p = KcfParams {
            cell: p.cell.clamp(1, 16),
            ..p
        };
        let st = self.st.as_mut().ok_or(TrackError::NotInitialised)?;
        check_frame(frame, st.frame_size)?;
        let flat = st.features(frame, &p);
        let model = std::mem::take(&mut st.model_x);
        st.kernel(&model, p.kernel_sigma);
        st.model_x = model;
        for (k, a) in st.k.iter_mut().zip(&st.model_alpha) {
            *k *= *a;
        }
        st.fft.inverse(&mut st.k);
        st.resp.clear();
        st.resp.extend(st.k.iter().map(|v| v.re));
        let (cw, chh) = (st.cw, st.ch);
        let (fx, fy, px, py, peak) = peak_subpixel(&st.resp, cw, chh);
        let ex = ((st.target.0 * st.ratio / p.cell as f32) * 0.5)
            .ceil()
            .max(2.0) as usize;
        let ey = ((st.target.1 * st.ratio / p.cell as f32) * 0.5)
            .ceil()
            .max(2.0) as usize;
        let conf = if flat || !peak.is_finite() || peak <= 0.0 {
            0.0
        } else {
            psr(&st.resp, cw, chh, px, py, ex.min(cw / 3), ey.min(chh / 3))
        };
        let verdict = st.judge.judge(conf);
        if verdict == Verdict::Lost {
            return Ok(TrackOutput {
                rect: st.rect(),
                confidence: conf,
                lost: true,
            });
        }
        let step = p.cell as f32 / st.ratio * st.scale;
        let (dx, dy) = (wrap(fx, cw) * step, wrap(fy, chh) * step);
        let (fw, fh) = (frame.width() as f32, frame.height() as f32);
        let (tw, th) = (st.target.0 * st.scale, st.target.1 * st.scale);
        if verdict == Verdict::Uncertain {
            if near(dx, dy, tw, th) {
                st.cx = (st.cx + dx).clamp(0.0, fw - 1.0);
                st.cy = (st.cy + dy).clamp(0.0, fh - 1.0);
            }
            return Ok(TrackOutput {
                rect: st.rect(),
                confidence: conf,
                lost: true,
            });
        }
        st.cx = (st.cx + dx).clamp(0.0, fw - 1.0);
        st.cy = (st.cy + dy).clamp(0.0, fh - 1.0);
        let ds = st.scale_filter.detect(frame, st.cx, st.cy, tw, th);
        st.scale = (st.scale * ds).clamp(st.min_scale, st.max_scale);
        st.features(frame, &p);
        st.train(&p);
        let (tw, th) = (st.target.0 * st.scale, st.target.1 * st.scale);
        st.scale_filter.train(frame, st.cx, st.cy, tw, th);
        Ok(TrackOutput {
            rect: st.rect(),
            confidence: conf,
            lost: false,
        })
    }

    fn name(&self) -> &'static str {
        "kcf"
    }
}
