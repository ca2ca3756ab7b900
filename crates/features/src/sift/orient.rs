//! Dominant orientations of a keypoint: a 36-bin histogram of gradient directions in a
//! Gaussian window, smoothed, with every local peak of at least 80% of the highest
//! giving a keypoint, its angle refined by a parabola (OpenCV `calcOrientationHist`).

use super::params::{ORI_HIST_BINS, ORI_PEAK_RATIO};
use super::scalespace::Plane;
use super::util::{round_even, SampleScratch};

/// The smoothed orientation histogram around integer `(x, y)` of `img`; returns its maximum.
pub(crate) fn orientation_hist(
    img: &Plane,
    x: usize,
    y: usize,
    radius: i64,
    sigma: f32,
    hist: &mut [f32; ORI_HIST_BINS],
    sc: &mut SampleScratch,
) -> f32 {
    const N: usize = ORI_HIST_BINS;
    let mut temp = [0f32; N + 4];
    let expf_scale = -1.0 / (2.0 * sigma * sigma);
    let (w, h) = (img.w as i64, img.h as i64);
    let (px, py) = (x as i64, y as i64);
    // Samples written by index into the reused arrays (no per-sample capacity checks).
    let mut n = 0usize;
    for i in -radius..=radius {
        let yy = py + i;
        if yy <= 0 || yy >= h - 1 {
            continue;
        }
        let up = img.row((yy - 1) as usize);
        let mid = img.row(yy as usize);
        let dn = img.row((yy + 1) as usize);
        let j0 = (-radius).max(1 - px);
        let j1 = radius.min(w - 2 - px);
        if j1 < j0 {
            continue;
        }
        let len = (j1 - j0 + 1) as usize;
        sc.ensure_len(n + len);
        let (c0, c1) = ((px + j0) as usize, (px + j1) as usize);
        let (up, mid, dn) = (&up[c0..=c1], &mid[c0 - 1..=c1 + 1], &dn[c0..=c1]);
        let (sdx, sdy) = (&mut sc.dx[n..n + len], &mut sc.dy[n..n + len]);
        let swarg = &mut sc.warg[n..n + len];
        for t in 0..len {
            let j = j0 + t as i64;
            sdx[t] = mid[t + 2] - mid[t];
            sdy[t] = up[t] - dn[t];
            swarg[t] = ((i * i + j * j) as f32) * expf_scale;
        }
        n += len;
    }
    sc.finish_n(n);
    let n = n.min(sc.ori.len()).min(sc.wmag.len());
    for k in 0..n {
        let mut bin = round_even((N as f32 / 360.0) * sc.ori[k]) as i64;
        if bin >= N as i64 {
            bin -= N as i64;
        }
        if bin < 0 {
            bin += N as i64;
        }
        temp[bin as usize + 2] += sc.wmag[k];
    }
    // Circular smoothing with (1 4 6 4 1) / 16.
    temp[1] = temp[N + 1];
    temp[0] = temp[N];
    temp[N + 2] = temp[2];
    temp[N + 3] = temp[3];
    let mut maxval = 0f32;
    for (i, hv) in hist.iter_mut().enumerate() {
        let t = |k: usize| temp[k];
        *hv = (t(i) + t(i + 4)) * (1.0 / 16.0)
            + (t(i + 1) + t(i + 3)) * (4.0 / 16.0)
            + t(i + 2) * (6.0 / 16.0);
        if i == 0 || *hv > maxval {
            maxval = *hv;
        }
    }
    maxval
}

/// Keypoint angles (OpenCV convention: degrees, `360 - histogram angle`) of the peaks.
pub(crate) fn peak_angles(hist: &[f32; ORI_HIST_BINS], maxval: f32, out: &mut Vec<f32>) {
    const N: usize = ORI_HIST_BINS;
    out.clear();
    if !(maxval > 0.0) || !maxval.is_finite() {
        return;
    }
    let thr = maxval * ORI_PEAK_RATIO;
    for j in 0..N {
        let l = if j > 0 { j - 1 } else { N - 1 };
        let r = if j < N - 1 { j + 1 } else { 0 };
        let (hl, hj, hr) = (hist[l], hist[j], hist[r]);
        if hj > hl && hj > hr && hj >= thr {
            let mut bin = j as f32 + 0.5 * (hl - hr) / (hl - 2.0 * hj + hr);
            if bin < 0.0 {
                bin += N as f32;
            } else if bin >= N as f32 {
                bin -= N as f32;
            }
            let mut angle = 360.0 - (360.0 / N as f32) * bin;
            if (angle - 360.0).abs() < f32::EPSILON {
                angle = 0.0;
            }
            if angle.is_finite() {
                out.push(angle);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_gives_one_orientation() {
        // Intensity grows to the right: gradient points along +x, histogram angle 0.
        let mut p = Plane::default();
        p.reshape(41, 41);
        for y in 0..41 {
            for x in 0..41 {
                p.data[y * 41 + x] = x as f32 * 2.0;
            }
        }
        let mut h = [0f32; ORI_HIST_BINS];
        let m = orientation_hist(&p, 20, 20, 8, 3.0, &mut h, &mut SampleScratch::default());
        let mut a = Vec::new();
        peak_angles(&h, m, &mut a);
        assert_eq!(a.len(), 1);
        assert!(a[0] == 0.0 || (a[0] - 360.0).abs() < 1e-3, "{a:?}");
        // Intensity grows downwards: dy (up minus down) is negative, histogram angle 270,
        // keypoint angle 90 (OpenCV: clockwise in image coordinates).
        for y in 0..41 {
            for x in 0..41 {
                p.data[y * 41 + x] = y as f32 * 2.0;
            }
        }
        let m = orientation_hist(&p, 20, 20, 8, 3.0, &mut h, &mut SampleScratch::default());
        peak_angles(&h, m, &mut a);
        assert_eq!(a.len(), 1);
        assert!((a[0] - 90.0).abs() < 1e-3, "{a:?}");
    }

    #[test]
    fn flat_patch_gives_no_orientation() {
        let mut p = Plane::default();
        p.reshape(21, 21);
        let mut h = [0f32; ORI_HIST_BINS];
        let m = orientation_hist(&p, 10, 10, 5, 2.0, &mut h, &mut SampleScratch::default());
        let mut a = Vec::new();
        peak_angles(&h, m, &mut a);
        assert!(a.is_empty());
    }
}
