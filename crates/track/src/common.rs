//! Pieces shared by the trackers: input checks, peaks, peak-to-sidelobe ratio, sizes.

use crate::{Rect, TrackError};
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
    /// A sudden drop against the running mean (occlusion, blur, distractor): reported lost,
    /// the box follows the peak only if it is near, the model is not updated.
    Uncertain,
    /// Below the absolute floor (flat, black, saturated or unrelated frame): reported lost and
    /// the box is held.
    Lost,
}

/// Judges loss from the peak-to-sidelobe ratio: lost when it is below an absolute floor,
/// uncertain when below a fraction of its running mean.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LossJudge {
    abs: f32,
    rel: f32,
    mean: f32,
    n: u32,
}

impl LossJudge {
    /// A judge with an absolute floor and a relative fraction.
    pub fn new(abs: f32, rel: f32) -> Self {
        LossJudge {
            abs,
            rel,
            mean: 0.0,
            n: 0,
        }
    }

    /// The verdict for a frame with this PSR; frames above the floor update the running mean
    /// (quickly at first, then with rate 0.05).
    pub fn judge(&mut self, psr: f32) -> Verdict {
        if psr.is_nan() || psr < self.abs {
            return Verdict::Lost;
        }
        // the relative test starts after a few frames (the first update after `init` sees
        // the training frame's own peak)
        let v = if self.n >= 4 && psr < self.rel * self.mean {
            Verdict::Uncertain
        } else {
            Verdict::Tracked
        };
        self.n += 1;
        let a = (1.0 / self.n as f32).max(0.05);
        self.mean += a * (psr - self.mean);
        v
    }
}

/// Whether a displacement (dx, dy) is small enough to follow while uncertain: within half
/// the target's larger side.
pub(crate) fn near(dx: f32, dy: f32, tw: f32, th: f32) -> bool {
    (dx * dx + dy * dy).sqrt() <= 0.5 * tw.max(th)
}
