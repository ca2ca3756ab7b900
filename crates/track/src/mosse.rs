//! MOSSE (Bolme et al., CVPR 2010): a single-channel correlation filter on log intensity,
//! with a DSST scale filter added so growing targets are followed. Cheap: one forward and one
//! inverse FFT of a small patch per frame, plus the scale pyramid.

use crate::common::{check_frame, gaussian_labels, Core, Decision, Policy, TemplateSpec};
use crate::features::{hann2, luma};
use crate::fft::Fft2;
use crate::scale::ScaleParams;
use crate::{Rect, TrackError, TrackOutput, Tracker};
use image::RgbImage;
use rustfft::num_complex::Complex32;

/// Parameters of [`Mosse`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MosseParams {
    /// The template is the box grown by `padding * sqrt(w * h)` each way.
    pub padding: f32,
    /// Working template area cap, `template_size^2` pixels.
    pub template_size: f32,
    /// Minimum shorter side of the working template, pixels (small boxes are upsampled).
    pub min_template_side: f32,
    /// Desired response sigma, in working pixels.
    pub sigma: f32,
    /// Learning rate.
    pub learning_rate: f32,
    /// Regularisation.
    pub lambda: f32,
    /// PSR below which the target is reported lost.
    pub psr_lost: f32,
    /// A frame whose PSR falls below this fraction of its running mean is uncertain: nothing
    /// is learned and the box is predicted.
    pub psr_relative_lost: f32,
    /// Low-confidence frames in a row after which the target is reported lost.
    pub max_predicted_frames: u32,
    /// Scale filter.
    pub scale: ScaleParams,
}

impl Default for MosseParams {
    fn default() -> Self {
        MosseParams {
            padding: 1.5,
            template_size: 64.0,
            min_template_side: 32.0,
            sigma: 2.0,
            learning_rate: 0.125,
            lambda: 0.01,
            psr_lost: 6.0,
            psr_relative_lost: 0.6,
            max_predicted_frames: 10,
            scale: ScaleParams {
                scales: 17,
                step: 1.03,
                ..ScaleParams::default()
            },
        }
    }
}

/// The MOSSE tracker.
pub struct Mosse {
    p: MosseParams,
    st: Option<State>,
}

struct State {
    core: Core,
    fft: Fft2,
    gf: Vec<Complex32>,
    window: Vec<f32>,
    a: Vec<Complex32>,
    b: Vec<f32>,
    f: Vec<Complex32>,
    resp: Vec<f32>,
}

impl Mosse {
    /// A tracker with these parameters.
    pub fn new(p: MosseParams) -> Self {
        Mosse { p, st: None }
    }
}

impl State {
    fn sample(&mut self, frame: &RgbImage) -> bool {
        let flat = self.core.sample(frame);
        let n = self.core.ww * self.core.wh;
        let mut s = 0.0;
        let mut s2 = 0.0;
        self.f.clear();
        for px in &self.core.rgb {
            let v = (1.0 + 255.0 * luma(px)).ln();
            s += v;
            s2 += v * v;
            self.f.push(Complex32::new(v, 0.0));
        }
        let m = s / n as f32;
        let sd = (s2 / n as f32 - m * m).max(0.0).sqrt().max(1e-3);
        for (v, &w) in self.f.iter_mut().zip(&self.window) {
            *v = Complex32::new((v.re - m) / sd * w, 0.0);
        }
        self.fft.forward(&mut self.f);
        flat
    }

    fn train(&mut self, lr: f32) {
        for i in 0..self.f.len() {
            let a = self.gf[i] * self.f[i].conj();
            let b = self.f[i].norm_sqr();
            self.a[i] = self.a[i] * (1.0 - lr) + a * lr;
            self.b[i] = self.b[i] * (1.0 - lr) + b * lr;
        }
    }
}

impl Tracker for Mosse {
    fn init(&mut self, frame: &RgbImage, rect: Rect) -> Result<(), TrackError> {
        let p = self.p;
        let spec = TemplateSpec {
            padding: p.padding,
            template_size: p.template_size,
            min_template_side: p.min_template_side,
            cell: 1,
            min_cells: 8,
        };
        let policy = Policy {
            psr_lost: p.psr_lost,
            psr_relative: p.psr_relative_lost,
            max_predicted: p.max_predicted_frames,
        };
        let core = Core::new(frame, rect, spec, policy, p.scale)?;
        let (ww, wh) = (core.ww, core.wh);
        let mut fft = Fft2::new(ww, wh);
        let mut gf: Vec<Complex32> = gaussian_labels(ww, wh, p.sigma)
            .into_iter()
            .map(|v| Complex32::new(v, 0.0))
            .collect();
        fft.forward(&mut gf);
        let n = ww * wh;
        let mut st = State {
            core,
            fft,
            gf,
            window: hann2(ww, wh),
            a: vec![Complex32::new(0.0, 0.0); n],
            b: vec![0.0; n],
            f: Vec::new(),
            resp: vec![0.0; n],
        };
        st.sample(frame);
        st.train(1.0);
        self.st = Some(st);
        Ok(())
    }

    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError> {
        let p = self.p;
        let st = self.st.as_mut().ok_or(TrackError::NotInitialised)?;
        check_frame(frame, st.core.frame_size)?;
        let flat = st.sample(frame);
        for i in 0..st.f.len() {
            st.f[i] = st.f[i] * st.a[i] / (st.b[i] + p.lambda);
        }
        st.fft.inverse(&mut st.f);
        for (r, v) in st.resp.iter_mut().zip(&st.f) {
            *r = v.re;
        }
        let (gx, gy, conf) = st.core.locate(&st.resp, flat, 5, 5);
        if let Decision::Report(out) = st.core.decide(gx, gy, conf, frame) {
            return Ok(out);
        }
        st.core.rescale(frame);
        st.sample(frame);
        st.train(p.learning_rate);
        Ok(st.core.finish(conf))
    }

    fn name(&self) -> &'static str {
        "mosse"
    }
}
