//! DSST-style scale estimation: a 1-D correlation filter over a pyramid of scaled target
//! patches described by HOG (Danelljan et al., BMVC 2014).

use crate::features::{hann1, hog, sample_grey, HogScratch, HOG_BINS};
use image::RgbImage;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Parameters of the scale filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleParams {
    /// Estimate scale at all.
    pub enabled: bool,
    /// Number of scales in the pyramid (odd).
    pub scales: usize,
    /// Ratio between neighbouring scales.
    pub step: f32,
    /// Width of the desired response, as a fraction of sqrt(scales).
    pub sigma_factor: f32,
    /// Model learning rate.
    pub learning_rate: f32,
    /// Area in pixels to which each scale sample is resized.
    pub model_area: f32,
    /// Regularisation.
    pub lambda: f32,
}

impl Default for ScaleParams {
    fn default() -> Self {
        ScaleParams {
            enabled: true,
            scales: 33,
            step: 1.02,
            sigma_factor: 0.25,
            learning_rate: 0.025,
            model_area: 512.0,
            lambda: 0.01,
        }
    }
}

const CELL: usize = 4;

/// The scale filter and its buffers.
pub(crate) struct ScaleFilter {
    p: ScaleParams,
    factors: Vec<f32>,
    window: Vec<f32>,
    ysf: Vec<Complex32>,
    mw: usize,
    mh: usize,
    dim: usize,
    num: Vec<Complex32>,
    den: Vec<f32>,
    samples: Vec<Complex32>,
    fwd: Arc<dyn Fft<f32>>,
    inv: Arc<dyn Fft<f32>>,
    scratch: Vec<Complex32>,
    grey: Vec<f32>,
    rgb: Vec<[f32; 3]>,
    hog: HogScratch,
    hog_out: Vec<Vec<f32>>,
    resp: Vec<Complex32>,
    trained: bool,
}

impl ScaleFilter {
    /// A filter for a target of `tw` x `th` pixels at scale 1.
    pub fn new(p: ScaleParams, tw: f32, th: f32) -> Self {
        let n = p.scales.max(3) | 1;
        let mid = (n / 2) as f32;
        let factors = (0..n).map(|i| p.step.powf(mid - i as f32)).collect();
        let sigma = (n as f32).sqrt() * p.sigma_factor;
        let mut ysf: Vec<Complex32> = (0..n)
            .map(|i| {
                let d = i as f32 - mid;
                Complex32::new((-0.5 * d * d / (sigma * sigma)).exp(), 0.0)
            })
            .collect();
        let mut planner = FftPlanner::<f32>::new();
        let fwd = planner.plan_fft_forward(n);
        let inv = planner.plan_fft_inverse(n);
        let mut scratch = vec![
            Complex32::new(0.0, 0.0);
            fwd.get_inplace_scratch_len()
                .max(inv.get_inplace_scratch_len())
        ];
        fwd.process_with_scratch(&mut ysf, &mut scratch);
        let k = (p.model_area / (tw * th).max(1.0)).sqrt();
        let round = |v: f32| (((v * k) / CELL as f32).round() as usize).max(2) * CELL;
        let (mw, mh) = (round(tw), round(th));
        let dim = (mw / CELL) * (mh / CELL) * HOG_BINS;
        ScaleFilter {
            p,
            factors,
            window: hann1(n),
            ysf,
            mw,
            mh,
            dim,
            num: vec![Complex32::new(0.0, 0.0); dim * n],
            den: vec![0.0; n],
            samples: vec![Complex32::new(0.0, 0.0); dim * n],
            fwd,
            inv,
            scratch,
            grey: Vec::new(),
            rgb: Vec::new(),
            hog: HogScratch::default(),
            hog_out: vec![Vec::new(); HOG_BINS],
            resp: vec![Complex32::new(0.0, 0.0); n],
            trained: false,
        }
    }

    /// Extracts the scale samples around (cx, cy) for a target of `tw` x `th` px and transforms
    /// them along the scale axis.
    fn extract(&mut self, frame: &RgbImage, cx: f32, cy: f32, tw: f32, th: f32) {
        let n = self.factors.len();
        for s in 0..n {
            let f = self.factors[s];
            sample_grey(
                frame,
                cx,
                cy,
                tw * f,
                th * f,
                self.mw,
                self.mh,
                &mut self.rgb,
                &mut self.grey,
            );
            hog(
                &self.grey,
                self.mw,
                self.mh,
                CELL,
                &mut self.hog,
                &mut self.hog_out,
            );
            let wv = self.window[s];
            let nc = self.hog_out[0].len();
            for (b, ch) in self.hog_out.iter().enumerate() {
                for (c, &v) in ch.iter().enumerate() {
                    self.samples[(b * nc + c) * n + s] = Complex32::new(v * wv, 0.0);
                }
            }
        }
        self.fwd
            .process_with_scratch(&mut self.samples, &mut self.scratch);
    }

    /// Updates the model with samples around (cx, cy) for a target of `tw` x `th` px.
    pub fn train(&mut self, frame: &RgbImage, cx: f32, cy: f32, tw: f32, th: f32) {
        if !self.p.enabled {
            return;
        }
        self.extract(frame, cx, cy, tw, th);
        let ysf = std::mem::take(&mut self.ysf);
        self.learn(&ysf);
        self.ysf = ysf;
    }

    /// Learns the samples in `self.samples` with the (transformed) desired response `y`.
    fn learn(&mut self, y: &[Complex32]) {
        let n = self.factors.len();
        let lr = if self.trained {
            self.p.learning_rate
        } else {
            1.0
        };
        let mut den = vec![0.0f32; n];
        for d in 0..self.dim {
            for s in 0..n {
                let f = self.samples[d * n + s];
                let a = y[s] * f.conj();
                let i = d * n + s;
                self.num[i] = self.num[i] * (1.0 - lr) + a * lr;
                den[s] += f.norm_sqr();
            }
        }
        for s in 0..n {
            self.den[s] = self.den[s] * (1.0 - lr) + den[s] * lr;
        }
        self.trained = true;
    }

    /// The scale change (ratio) of the target of `tw` x `th` px around (cx, cy); then the
    /// model learns the same samples, with the desired response centred on the scale found
    /// (one pyramid per frame instead of a second one at the new scale).
    pub fn update(&mut self, frame: &RgbImage, cx: f32, cy: f32, tw: f32, th: f32) -> f32 {
        if !self.p.enabled {
            return 1.0;
        }
        if !self.trained {
            self.train(frame, cx, cy, tw, th);
            return 1.0;
        }
        self.extract(frame, cx, cy, tw, th);
        let best = self.respond();
        let n = self.factors.len();
        let mid = (n / 2) as f32;
        let sigma = (n as f32).sqrt() * self.p.sigma_factor;
        let mut y: Vec<Complex32> = (0..n)
            .map(|i| {
                let d = i as f32 - best;
                Complex32::new((-0.5 * d * d / (sigma * sigma)).exp(), 0.0)
            })
            .collect();
        self.fwd.process_with_scratch(&mut y, &mut self.scratch);
        self.learn(&y);
        self.p.step.powf(mid - best)
    }

    /// The (sub-step) index of the best scale for the samples in `self.samples`; the middle
    /// one when the response is not finite.
    fn respond(&mut self) -> f32 {
        let n = self.factors.len();
        for v in self.resp.iter_mut() {
            *v = Complex32::new(0.0, 0.0);
        }
        for d in 0..self.dim {
            for s in 0..n {
                self.resp[s] += self.num[d * n + s] * self.samples[d * n + s];
            }
        }
        for s in 0..n {
            self.resp[s] /= self.den[s] + self.p.lambda;
        }
        self.inv
            .process_with_scratch(&mut self.resp, &mut self.scratch);
        let mut best = 0;
        let mut bv = f32::NEG_INFINITY;
        for (s, v) in self.resp.iter().enumerate() {
            if v.re.is_finite() && v.re > bv {
                bv = v.re;
                best = s;
            }
        }
        if !bv.is_finite() {
            return (n / 2) as f32;
        }
        let mut off = 0.0;
        if best > 0 && best + 1 < n {
            let (l, c, r) = (self.resp[best - 1].re, bv, self.resp[best + 1].re);
            let d = l - 2.0 * c + r;
            if d.abs() > 1e-12 {
                off = (0.5 * (l - r) / d).clamp(-0.5, 0.5);
            }
        }
        best as f32 + off
    }
}
