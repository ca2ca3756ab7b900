//! Pieces shared by the trackers: the tracked state and its template geometry ([`Core`]),
//! input checks, peaks, peak-to-sidelobe ratio, the confidence policy.

use crate::features::sample_rgb;
use crate::scale::{ScaleFilter, ScaleParams};
use crate::{Rect, TrackError, TrackOutput};
use image::RgbImage;

/// Checks the initial box against the frame: finite, at least 2 px each way, and at least half
/// of its area inside the image.
pub(crate) fn validate_init(frame: &RgbImage, r: Rect) -> Result<(), TrackError> {
    let (fw, fh) = (frame.width() as f32, frame.height() as f32);
    if frame.width() < 8 || frame.height() < 8 {
        return Err(TrackError::BadBox(format!(
            "frame is only {}x{} px",
            frame.width(),
            frame.height()
        )));
    }
    if ![r.x, r.y, r.w, r.h].iter().all(|v| v.is_finite()) {
        return Err(TrackError::BadBox(format!("non-finite box {r:?}")));
    }
    if r.w < 2.0 || r.h < 2.0 {
        return Err(TrackError::BadBox(format!(
            "box {}x{} px is too small (needs at least 2x2)",
            r.w, r.h
        )));
    }
    let ix = (r.x + r.w).min(fw) - r.x.max(0.0);
    let iy = (r.y + r.h).min(fh) - r.y.max(0.0);
    let inside = ix.max(0.0) * iy.max(0.0);
    if inside < 0.5 * r.w * r.h {
        return Err(TrackError::BadBox(format!(
            "box x={} y={} w={} h={} is mostly outside the {}x{} image",
            r.x,
            r.y,
            r.w,
            r.h,
            frame.width(),
            frame.height()
        )));
    }
    Ok(())
}

/// Checks that a frame has the size of the first one.
pub(crate) fn check_frame(frame: &RgbImage, want: (u32, u32)) -> Result<(), TrackError> {
    if (frame.width(), frame.height()) != want {
        return Err(TrackError::FrameSize {
            got_w: frame.width(),
            got_h: frame.height(),
            want_w: want.0,
            want_h: want.1,
        });
    }
    Ok(())
}

/// The smallest m >= n whose prime factors are all 2, 3 or 5 (fast FFT sizes).
pub(crate) fn nice_size(n: usize) -> usize {
    let mut m = n.max(1);
    loop {
        let mut k = m;
        for p in [2, 3, 5] {
            while k % p == 0 {
                k /= p;
            }
        }
        if k == 1 {
            return m;
        }
        m += 1;
    }
}

/// Location and value of the maximum of a `w` x `h` map, with a parabolic sub-cell offset
/// (wrapping around the borders, as correlation responses are circular).
pub(crate) fn peak_subpixel(r: &[f32], w: usize, h: usize) -> (f32, f32, usize, usize, f32) {
    let mut best = 0;
    let mut bv = f32::NEG_INFINITY;
    for (i, &v) in r.iter().enumerate() {
        if v > bv {
            bv = v;
            best = i;
        }
    }
    let (py, px) = (best / w, best % w);
    let at = |x: usize, y: usize| r[y * w + x];
    let para = |l: f32, c: f32, rr: f32| {
        let d = l - 2.0 * c + rr;
        if d.abs() < 1e-12 {
            0.0
        } else {
            (0.5 * (l - rr) / d).clamp(-0.5, 0.5)
        }
    };
    let dx = if w >= 3 {
        para(at((px + w - 1) % w, py), bv, at((px + 1) % w, py))
    } else {
        0.0
    };
    let dy = if h >= 3 {
        para(at(px, (py + h - 1) % h), bv, at(px, (py + 1) % h))
    } else {
        0.0
    };
    (px as f32 + dx, py as f32 + dy, px, py, bv)
}

/// Peak-to-sidelobe ratio: (peak - mean) / std over the map outside a window of
/// half-size `ex`, `ey` around the peak (circularly). Zero when the sidelobe is flat.
pub(crate) fn psr(
    r: &[f32],
    w: usize,
    h: usize,
    px: usize,
    py: usize,
    ex: usize,
    ey: usize,
) -> f32 {
    let peak = r[py * w + px];
    let mut n = 0.0f64;
    let mut s = 0.0f64;
    let mut s2 = 0.0f64;
    for y in 0..h {
        let dy = (y as isize - py as isize).rem_euclid(h as isize) as usize;
        let dy = dy.min(h - dy);
        for x in 0..w {
            let dx = (x as isize - px as isize).rem_euclid(w as isize) as usize;
            let dx = dx.min(w - dx);
            if dx <= ex && dy <= ey {
                continue;
            }
            let v = r[y * w + x] as f64;
            n += 1.0;
            s += v;
            s2 += v * v;
        }
    }
    if n < 2.0 || !peak.is_finite() {
        return 0.0;
    }
    let mean = s / n;
    let var = (s2 / n - mean * mean).max(0.0);
    let sd = var.sqrt();
    let scale = (peak as f64).abs().max(mean.abs()).max(1e-30);
    if sd <= 1e-6 * scale || sd < 1e-20 {
        return 0.0;
    }
    let p = ((peak as f64 - mean) / sd) as f32;
    if p.is_finite() {
        p
    } else {
        0.0
    }
}

/// Wraps a circular index offset into (-n/2, n/2].
pub(crate) fn wrap(p: f32, n: usize) -> f32 {
    let n = n as f32;
    if p > n * 0.5 {
        p - n
    } else {
        p
    }
}

/// Standard deviation of the luma of a patch (values 0..1).
pub(crate) fn patch_std(rgb: &[[f32; 3]]) -> f32 {
    if rgb.is_empty() {
        return 0.0;
    }
    let n = rgb.len() as f32;
    let mut s = 0.0;
    let mut s2 = 0.0;
    for p in rgb {
        let v = crate::features::luma(p);
        s += v;
        s2 += v * v;
    }
    let m = s / n;
    (s2 / n - m * m).max(0.0).sqrt()
}

/// Gaussian labels on a `w` x `h` grid with the peak at (0, 0), wrapping.
pub(crate) fn gaussian_labels(w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        let dy = wrap(y as f32, h);
        for x in 0..w {
            let dx = wrap(x as f32, w);
            out.push((-0.5 * (dx * dx + dy * dy) / (sigma * sigma)).exp());
        }
    }
    out
}

/// What a frame's peak-to-sidelobe ratio says about the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// Confident: move, rescale and learn.
    Tracked,
    /// A drop against the running mean (occlusion, blur, distractor): nothing is learned,
    /// the box follows the peak only if it is near (see [`Core::decide`]).
    Uncertain,
    /// Below the absolute floor (unrelated frame; zero for a flat one): nothing is learned,
    /// the box keeps its recent motion (see [`Core::decide`]).
    Lost,
}

/// Judges loss from the peak-to-sidelobe ratio: lost when it is below an absolute floor,
/// uncertain when below a fraction of its running mean over confident frames.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LossJudge {
    abs: f32,
    rel: f32,
    mean: f32,
    /// Confident frames seen.
    seen: u32,
    /// Confident frames in the mean.
    n: u32,
}

/// The first updates after `init` see nearly the training sample, whose peak is much sharper
/// than later ones; they are left out of the running mean.
const WARMUP: u32 = 3;

impl LossJudge {
    /// A judge with an absolute floor and a relative fraction.
    pub fn new(abs: f32, rel: f32) -> Self {
        LossJudge {
            abs,
            rel,
            mean: 0.0,
            seen: 0,
            n: 0,
        }
    }

    /// The verdict for a frame with this PSR. Only confident frames update the running mean
    /// (quickly at first, then with rate 0.05), so a long occlusion does not lower the bar.
    pub fn judge(&mut self, psr: f32) -> Verdict {
        if psr.is_nan() || psr < self.abs {
            return Verdict::Lost;
        }
        if self.n >= 4 && psr < self.rel * self.mean {
            return Verdict::Uncertain;
        }
        self.seen += 1;
        if self.seen > WARMUP {
            self.n += 1;
            let a = (1.0 / self.n as f32).max(0.05);
            self.mean += a * (psr - self.mean);
        }
        Verdict::Tracked
    }
}

/// Whether a displacement (dx, dy) is small enough to follow while uncertain: within half
/// the target's larger side.
pub(crate) fn near(dx: f32, dy: f32, tw: f32, th: f32) -> bool {
    (dx * dx + dy * dy).sqrt() <= 0.5 * tw.max(th)
}

/// How a tracker's working template is laid out around the target.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TemplateSpec {
    /// The template is the box grown by `padding * sqrt(w * h)` each way.
    pub padding: f32,
    /// Working template area cap, `template_size^2` pixels.
    pub template_size: f32,
    /// Minimum shorter side of the working template, pixels (small boxes are upsampled).
    pub min_template_side: f32,
    /// Feature cell size in working pixels (1 for pixel features).
    pub cell: usize,
    /// Minimum number of cells each way.
    pub min_cells: usize,
}

/// The confidence policy shared by the trackers.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Policy {
    /// PSR below which the frame is a failure (with a flat patch: black, saturated).
    pub psr_lost: f32,
    /// Fraction of the running mean PSR below which a frame is uncertain.
    pub psr_relative: f32,
    /// Consecutive low-confidence frames after which the target is reported lost; until
    /// then the box is predicted and reported (`lost = false`) but nothing is learned.
    pub max_predicted: u32,
}

/// What the caller does after [`Core::decide`].
pub(crate) enum Decision {
    /// Confident: the centre moved to the peak; rescale and learn, then report.
    Learn,
    /// Report this and learn nothing.
    Report(TrackOutput),
}

/// The state every tracker keeps: where the target is, its size, the template geometry,
/// the scale filter, the confidence judge, and the sampled patch.
pub(crate) struct Core {
    pub frame_size: (u32, u32),
    /// Target centre, frame pixels.
    pub cx: f32,
    pub cy: f32,
    /// Current size relative to the initial box.
    pub scale: f32,
    min_scale: f32,
    max_scale: f32,
    /// Initial target size, frame pixels.
    pub target: (f32, f32),
    /// Template size at scale 1, frame pixels (matches the working grid exactly).
    pub template: (f32, f32),
    /// Working pixels per frame pixel at scale 1.
    pub ratio: f32,
    pub cell: usize,
    /// Working grid, cells.
    pub cw: usize,
    pub ch: usize,
    /// Working patch, pixels (`cw * cell` x `ch * cell`).
    pub ww: usize,
    pub wh: usize,
    /// The sampled working patch (RGB, 0..1).
    pub rgb: Vec<[f32; 3]>,
    pub scale_filter: ScaleFilter,
    judge: LossJudge,
    policy: Policy,
    /// Consecutive frames without a confident peak.
    low_run: u32,
    /// Smoothed per-frame motion of the centre over confident frames, frame pixels.
    vel: (f32, f32),
}

impl Core {
    /// Checks the box and lays out the template; trains the scale filter on `frame`.
    pub fn new(
        frame: &RgbImage,
        rect: Rect,
        spec: TemplateSpec,
        policy: Policy,
        scale: ScaleParams,
    ) -> Result<Core, TrackError> {
        validate_init(frame, rect)?;
        let cell = spec.cell.clamp(1, 16);
        let (tw, th) = (rect.w, rect.h);
        let pad = spec.padding.max(0.0) * (tw * th).sqrt();
        let (pw, ph) = (tw + pad, th + pad);
        let mut ratio = 1.0f32;
        if pw * ph > spec.template_size * spec.template_size {
            ratio = spec.template_size / (pw * ph).sqrt();
        }
        if pw.min(ph) * ratio < spec.min_template_side {
            ratio = spec.min_template_side / pw.min(ph);
        }
        let mc = spec.min_cells.max(1) as f32;
        let cw = nice_size(((pw * ratio) / cell as f32).round().max(mc) as usize);
        let ch = nice_size(((ph * ratio) / cell as f32).round().max(mc) as usize);
        let (ww, wh) = (cw * cell, ch * cell);
        let (fw, fh) = (frame.width() as f32, frame.height() as f32);
        let mut core = Core {
            frame_size: (frame.width(), frame.height()),
            cx: rect.x + tw * 0.5,
            cy: rect.y + th * 0.5,
            scale: 1.0,
            min_scale: (4.0 / tw.min(th)).min(1.0),
            max_scale: (fw / tw).min(fh / th).max(1.0) * 1.5,
            target: (tw, th),
            template: (ww as f32 / ratio, wh as f32 / ratio),
            ratio,
            cell,
            cw,
            ch,
            ww,
            wh,
            rgb: Vec::new(),
            scale_filter: ScaleFilter::new(scale, tw, th),
            judge: LossJudge::new(policy.psr_lost, policy.psr_relative),
            policy,
            low_run: 0,
            vel: (0.0, 0.0),
        };
        core.scale_filter.train(frame, core.cx, core.cy, tw, th);
        Ok(core)
    }

    /// The target's current size, frame pixels.
    pub fn size(&self) -> (f32, f32) {
        (self.target.0 * self.scale, self.target.1 * self.scale)
    }

    /// The target box.
    pub fn rect(&self) -> Rect {
        let (w, h) = self.size();
        Rect {
            x: self.cx - w * 0.5,
            y: self.cy - h * 0.5,
            w,
            h,
        }
    }

    /// The target's half-size in cells (at least 2), the region excluded from the sidelobe.
    pub fn exclusion(&self) -> (usize, usize) {
        let c = self.cell as f32;
        let ex = (self.target.0 * self.ratio / c * 0.5).ceil().max(2.0) as usize;
        let ey = (self.target.1 * self.ratio / c * 0.5).ceil().max(2.0) as usize;
        (ex, ey)
    }

    /// Samples the working patch at the current centre and scale into `self.rgb`; true if the
    /// patch is flat (black, saturated, featureless).
    pub fn sample(&mut self, frame: &RgbImage) -> bool {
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
        patch_std(&self.rgb) < 1e-3
    }

    /// Peak (sub-cell, wrapped) and confidence of a response on the working grid.
    pub fn locate(&self, resp: &[f32], flat: bool, ex: usize, ey: usize) -> (f32, f32, f32) {
        let (cw, ch) = (self.cw, self.ch);
        let (fx, fy, px, py, peak) = peak_subpixel(resp, cw, ch);
        let conf = if flat || !peak.is_finite() || peak <= 0.0 {
            0.0
        } else {
            psr(resp, cw, ch, px, py, ex.min(cw / 3), ey.min(ch / 3))
        };
        (wrap(fx, cw), wrap(fy, ch), conf)
    }

    fn output(&self, conf: f32, lost: bool) -> TrackOutput {
        TrackOutput {
            rect: self.rect(),
            confidence: conf,
            lost,
        }
    }

    fn shift(&mut self, dx: f32, dy: f32, frame: &RgbImage) {
        let (fw, fh) = (frame.width() as f32, frame.height() as f32);
        self.cx = (self.cx + dx).clamp(0.0, fw - 1.0);
        self.cy = (self.cy + dy).clamp(0.0, fh - 1.0);
    }

    /// Applies the confidence policy to a frame whose response peaks at (`gx`, `gy`) grid
    /// cells from the centre with confidence `conf` (0 for a flat patch). Confident: the
    /// centre moves to the peak and the caller learns. A flat patch (black, saturated) is
    /// reported lost at once, box held. Any other low-confidence frame (PSR under the floor,
    /// or well under its running mean) learns nothing: the centre follows the peak if the
    /// frame is only uncertain and the peak is near, else keeps its recent (fading) motion;
    /// the box is reported as tracked until `max_predicted` such frames in a row, then as
    /// lost (still following near peaks, so tracking resumes when confidence returns).
    pub fn decide(&mut self, gx: f32, gy: f32, conf: f32, frame: &RgbImage) -> Decision {
        let step = self.cell as f32 / self.ratio * self.scale;
        let (dx, dy) = (gx * step, gy * step);
        let verdict = self.judge.judge(conf);
        if verdict == Verdict::Tracked {
            self.low_run = 0;
            self.vel = (0.7 * self.vel.0 + 0.3 * dx, 0.7 * self.vel.1 + 0.3 * dy);
            self.shift(dx, dy, frame);
            return Decision::Learn;
        }
        self.low_run += 1;
        // a flat patch (black, saturated) or no peak at all: lost at once, box held
        if conf <= 0.0 || !conf.is_finite() {
            return Decision::Report(self.output(conf, true));
        }
        let (tw, th) = self.size();
        if verdict == Verdict::Uncertain && near(dx, dy, tw, th) {
            self.shift(dx, dy, frame);
        } else {
            // keep the recent motion, fading (the predicted box should not run away)
            self.vel = (0.8 * self.vel.0, 0.8 * self.vel.1);
            let (vx, vy) = self.vel;
            self.shift(vx, vy, frame);
        }
        let lost = self.low_run > self.policy.max_predicted;
        Decision::Report(self.output(conf, lost))
    }

    /// Re-estimates the scale at the current centre (after a confident move) and trains the
    /// scale filter.
    pub fn rescale(&mut self, frame: &RgbImage) {
        let (tw, th) = self.size();
        let ds = self.scale_filter.update(frame, self.cx, self.cy, tw, th);
        self.scale = (self.scale * ds).clamp(self.min_scale, self.max_scale);
    }

    /// Reports a confident frame.
    pub fn finish(&self, conf: f32) -> TrackOutput {
        self.output(conf, false)
    }
}
