//! KCF (Henriques et al., TPAMI 2015): kernelised correlation filter with a Gaussian kernel on
//! HOG and intensity cells, with a DSST scale filter added for growing targets.

use crate::common::{check_frame, gaussian_labels, Core, Decision, Policy, TemplateSpec};
use crate::features::{extract, hann2, FeatScratch, FeatureSet};
use crate::fft::Fft2;
use crate::scale::ScaleParams;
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
    /// A frame whose PSR falls below this fraction of its running mean is uncertain: nothing
    /// is learned and the box is predicted.
    pub psr_relative_lost: f32,
    /// Low-confidence frames in a row after which the target is reported lost.
    pub max_predicted_frames: u32,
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
            max_predicted_frames: 10,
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
    core: Core,
    fft: Fft2,
    yf: Vec<Complex32>,
    window: Vec<f32>,
    model_x: Vec<Vec<Complex32>>,
    model_alpha: Vec<Complex32>,
    feat_s: FeatScratch,
    feats: Vec<Vec<f32>>,
    spec: Vec<Vec<Complex32>>,
    k: Vec<Complex32>,
    resp: Vec<f32>,
    trained: bool,
}

impl Kcf {
    /// A tracker with these parameters.
    pub fn new(p: KcfParams) -> Self {
        Kcf { p, st: None }
    }
}

impl State {
    /// Samples and transforms features at the current centre and scale; true if flat.
    fn features(&mut self, frame: &RgbImage, p: &KcfParams) -> bool {
        let flat = self.core.sample(frame);
        extract(
            &self.core.rgb,
            self.core.ww,
            self.core.wh,
            self.core.cell,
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
        let core = Core::new(frame, rect, spec, policy, p.scale)?;
        let (cw, chh) = (core.cw, core.ch);
        let sigma = ((rect.w * rect.h).sqrt() * core.ratio / core.cell as f32
            * p.output_sigma_factor)
            .max(0.5);
        let mut fft = Fft2::new(cw, chh);
        let mut yf: Vec<Complex32> = gaussian_labels(cw, chh, sigma)
            .into_iter()
            .map(|v| Complex32::new(v, 0.0))
            .collect();
        fft.forward(&mut yf);
        let mut st = State {
            core,
            fft,
            yf,
            window: hann2(cw, chh),
            model_x: Vec::new(),
            model_alpha: Vec::new(),
            feat_s: FeatScratch::default(),
            feats: Vec::new(),
            spec: Vec::new(),
            k: Vec::new(),
            resp: Vec::new(),
            trained: false,
        };
        st.features(frame, &p);
        st.train(&p);
        self.st = Some(st);
        Ok(())
    }

    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError> {
        let p = self.p;
        let st = self.st.as_mut().ok_or(TrackError::NotInitialised)?;
        check_frame(frame, st.core.frame_size)?;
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
        let (ex, ey) = st.core.exclusion();
        let (gx, gy, conf) = st.core.locate(&st.resp, flat, ex, ey);
        if let Decision::Report(out) = st.core.decide(gx, gy, conf, frame) {
            return Ok(out);
        }
        st.core.rescale(frame);
        st.features(frame, &p);
        st.train(&p);
        Ok(st.core.finish(conf))
    }

    fn name(&self) -> &'static str {
        "kcf"
    }
}
