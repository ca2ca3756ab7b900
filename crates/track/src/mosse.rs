//! MOSSE (Bolme et al., CVPR 2010): a single-channel correlation filter on log intensity,
//! with a DSST scale filter added so growing targets are followed. Cheap: one forward and one
//! inverse FFT of a small patch per frame, plus the scale pyramid.

use crate::common::{
    check_frame, gaussian_labels, nice_size, patch_std, peak_subpixel, psr, validate_init, wrap,
    LossJudge,
};
use crate::common::{near, Verdict};
use crate::features::{hann2, luma, sample_rgb};
use crate::fft::Fft2;
use crate::scale::{ScaleFilter, ScaleParams};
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
    /// The target is also reported lost when the PSR falls below this fraction of its
    /// running mean over tracked frames.
    pub psr_relative_lost: f32,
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
    ratio: f32,
    fft: Fft2,
    gf: Vec<Complex32>,
    window: Vec<f32>,
    a: Vec<Complex32>,
    b: Vec<f32>,
    rgb: Vec<[f32; 3]>,
    f: Vec<Complex32>,
    resp: Vec<f32>,
    scale_filter: ScaleFilter,
}

impl Mosse {
    /// A tracker with these parameters.
    pub fn new(p: MosseParams) -> Self {
        Mosse { p, st: None }
    }
}

impl State {
    fn sample(&mut self, frame: &RgbImage) -> bool {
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
        let n = self.ww * self.wh;
        let mut s = 0.0;
        let mut s2 = 0.0;
        self.f.clear();
        for px in &self.rgb {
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

    fn rect(&self) -> Rect {
        let (w, h) = (self.target.0 * self.scale, self.target.1 * self.scale);
        Rect {
            x: self.cx - w * 0.5,
            y: self.cy - h * 0.5,
            w,
            h,
        }
    }
}

impl Tracker for Mosse {
    fn init(&mut self, frame: &RgbImage, rect: Rect) -> Result<(), TrackError> {
        validate_init(frame, rect)?;
        let p = self.p;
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
        let ww = nice_size((pw * ratio).round().max(8.0) as usize);
        let wh = nice_size((ph * ratio).round().max(8.0) as usize);
        let mut fft = Fft2::new(ww, wh);
        let mut gf: Vec<Complex32> = gaussian_labels(ww, wh, p.sigma)
            .into_iter()
            .map(|v| Complex32::new(v, 0.0))
            .collect();
        fft.forward(&mut gf);
        let n = ww * wh;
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
            ratio,
            fft,
            gf,
            window: hann2(ww, wh),
            a: vec![Complex32::new(0.0, 0.0); n],
            b: vec![0.0; n],
            rgb: Vec::new(),
            f: Vec::new(),
            resp: vec![0.0; n],
            scale_filter: ScaleFilter::new(p.scale, tw, th),
        };
        st.sample(frame);
        st.train(1.0);
        st.scale_filter.train(frame, st.cx, st.cy, tw, th);
        self.st = Some(st);
        Ok(())
    }

    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError> {
        let p = self.p;
        let st = self.st.as_mut().ok_or(TrackError::NotInitialised)?;
        check_frame(frame, st.frame_size)?;
        let flat = st.sample(frame);
        for i in 0..st.f.len() {
            st.f[i] = st.f[i] * st.a[i] / (st.b[i] + p.lambda);
        }
        st.fft.inverse(&mut st.f);
        for (r, v) in st.resp.iter_mut().zip(&st.f) {
            *r = v.re;
        }
        let (ww, wh) = (st.ww, st.wh);
        let (fx, fy, px, py, peak) = peak_subpixel(&st.resp, ww, wh);
        let conf = if flat || !peak.is_finite() || peak <= 0.0 {
            0.0
        } else {
            psr(&st.resp, ww, wh, px, py, 5, 5)
        };
        let verdict = st.judge.judge(conf);
        if verdict == Verdict::Lost {
            return Ok(TrackOutput {
                rect: st.rect(),
                confidence: conf,
                lost: true,
            });
        }
        let step = st.scale / st.ratio;
        let (dx, dy) = (wrap(fx, ww) * step, wrap(fy, wh) * step);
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
        st.sample(frame);
        st.train(p.learning_rate);
        let (tw, th) = (st.target.0 * st.scale, st.target.1 * st.scale);
        st.scale_filter.train(frame, st.cx, st.cy, tw, th);
        Ok(TrackOutput {
            rect: st.rect(),
            confidence: conf,
            lost: false,
        })
    }

    fn name(&self) -> &'static str {
        "mosse"
    }
}
