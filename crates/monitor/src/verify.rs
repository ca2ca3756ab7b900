//! A weak pose checked against the pixels.
//!
//! Far out in haze a frame may hold only four to seven SIFT matches on the
//! runway: too few for `detect.min_inliers`, although they fit one camera pose.
//! Wrong poses from a handful of chance matches are common, so the count alone
//! cannot tell. The pixels can: warped into the frame by the pose, the
//! reference's picture of the runway and its surroundings must look like the
//! frame there. Haze scales contrast and adds light (I = J·t + A·(1 − t)), which
//! a normalised correlation ignores, and a band-pass (the image minus its
//! Gaussian blur) removes the brightness gradients of sky and haze that would
//! otherwise dominate it.
//!
//! The test is relative, like an a-contrario one: the correlation at the pose is
//! compared with that of the same template placed all over the rest of the
//! frame. A chance pose puts the template somewhere unrelated, where it scores
//! like any other placement; a right one scores far above them all.

use image::GrayImage;

/// The band-pass, pixels: the template and the frame each blurred by
/// `FINE_SIGMA` (pixel noise and JPEG blocks out) minus their blur by
/// `BAND_SIGMA` (sky and haze gradients out). The correlation peak is then a
/// few pixels wide, which the 3 px placement grids cannot miss.
pub(crate) const FINE_SIGMA: f32 = 1.0;
pub(crate) const BAND_SIGMA: f32 = 3.0;
/// The pose may be this many pixels off: the best correlation within this
/// shift counts as the pose's.
pub(crate) const POSE_SLACK_PX: i64 = 2;
/// The template is the runway's box grown by this fraction per side (the
/// runway's surroundings are part of its picture), at least `MIN_GROW_PX`.
const GROW: f64 = 0.25;
const MIN_GROW_PX: f64 = 6.0;
/// Fewest template pixels the reference covers for a check to be made.
const MIN_TEMPLATE_PX: usize = 150;
/// Step of the placement grids, pixels: each grid point's best shift within
/// one pixel is found when it is refined, so a peak is not missed.
const GRID_PX: i64 = 3;
/// The best placements of a scan that are refined.
const REFINED: usize = 8;
/// Template pixels a coarse scan correlates (evenly thinned).
const COARSE_CELLS: usize = 512;
/// At most this many template pixels enter a correlation (evenly thinned).
const MAX_CELLS: usize = 4096;

/// A frame band-passed once for all the checks made on it.
pub(crate) struct BandPassed {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl BandPassed {
    /// Width, pixels.
    pub(crate) fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub(crate) fn height(&self) -> usize {
        self.height
    }

    /// The grey frame band-passed (see [`FINE_SIGMA`]).
    pub(crate) fn new(frame: &GrayImage) -> BandPassed {
        let (width, height) = (frame.width() as usize, frame.height() as usize);
        let raw: Vec<f32> = frame.as_raw().iter().map(|&v| v as f32).collect();
        let fine = blur(&raw, width, height, FINE_SIGMA);
        let coarse = blur(&raw, width, height, BAND_SIGMA);
        let data = fine.iter().zip(&coarse).map(|(a, b)| a - b).collect();
        BandPassed {
            width,
            height,
            data,
        }
    }

    /// The band-passed values, row-major.
    pub(crate) fn into_data(self) -> Vec<f32> {
        self.data
    }
}

/// `data` (`w` × `h`) band-passed over the pixels where `mask` is 1 only:
/// the same band as [`BandPassed`], with the pixels outside the mask neither
/// blurred in nor given a value (0 there).
pub(crate) fn masked_band_pass(data: &[f32], mask: &[f32], w: usize, h: usize) -> Vec<f32> {
    let fine = masked_blur(data, mask, w, h, FINE_SIGMA);
    let coarse = masked_blur(data, mask, w, h, BAND_SIGMA);
    fine.iter()
        .zip(&coarse)
        .zip(mask)
        .map(|((a, b), &m)| if m > 0.0 { a - b } else { 0.0 })
        .collect()
}

/// What a detection the pixels confirmed came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Confirmed {
    /// A fit or pose with too few inliers to stand alone.
    WeakFit,
    /// The view the telemetry predicts.
    PredictedView,
    /// A reference's picture searched for in the whole frame (see
    /// [`crate::search`]).
    PictureSearch,
}

/// What the check found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Support {
    /// Normalised correlation of the warped reference with the frame at the
    /// pose (the best within [`POSE_SLACK_PX`]).
    pub at_pose: f64,
    /// The highest correlation of the same template anywhere else in the frame
    /// (placements that overlap the runway's box at the pose left out).
    pub elsewhere: f64,
    /// Placements elsewhere that were scored.
    pub placements: usize,
    /// Where the best correlation near the pose is, pixels from the pose.
    pub offset: (i64, i64),
}

/// The reference warped into the frame over the runway's box `runway` (frame
/// pixels: x0, y0, x1, y1) grown, correlated with the band-passed frame at the
/// pose (the best within `search_px` of it) and elsewhere. `frame_to_ref` maps
/// a frame pixel to the reference's pixel that the pose puts there (None: not
/// on the reference's ground). None when the template is too small or the
/// frame has no room elsewhere.
pub(crate) fn support(
    frame: &BandPassed,
    reference: &GrayImage,
    frame_to_ref: impl Fn(f64, f64) -> Option<(f64, f64)>,
    runway: [f64; 4],
    search_px: i64,
) -> Option<Support> {
    let (fw, fh) = (frame.width as f64, frame.height as f64);
    let gx = ((runway[2] - runway[0]) * GROW).max(MIN_GROW_PX);
    let gy = ((runway[3] - runway[1]) * GROW).max(MIN_GROW_PX);
    let x0 = (runway[0] - gx).floor().max(0.0);
    let y0 = (runway[1] - gy).floor().max(0.0);
    let x1 = (runway[2] + gx).ceil().min(fw);
    let y1 = (runway[3] + gy).ceil().min(fh);
    if !(x1 - x0 >= 8.0 && y1 - y0 >= 8.0) {
        return None;
    }
    let (ox, oy) = (x0 as i64, y0 as i64);
    let (tw, th) = ((x1 - x0) as usize, (y1 - y0) as usize);
    // The template: the reference sampled where the pose puts each pixel.
    let (rw, rh) = (reference.width() as f64, reference.height() as f64);
    let mut t = vec![0.0f32; tw * th];
    let mut mask = vec![0.0f32; tw * th];
    for y in 0..th {
        for x in 0..tw {
            let (px, py) = ((ox + x as i64) as f64, (oy + y as i64) as f64);
            if let Some((u, v)) = frame_to_ref(px, py) {
                if u >= 0.0 && v >= 0.0 && u <= rw - 1.0 && v <= rh - 1.0 {
                    t[y * tw + x] = bilinear(reference, u, v);
                    mask[y * tw + x] = 1.0;
                }
            }
        }
    }
    if mask.iter().filter(|&&m| m > 0.0).count() < MIN_TEMPLATE_PX {
        return None;
    }
    let band = masked_band_pass(&t, &mask, tw, th);
    // Template pixels (offset in the template, band-passed value), zero-mean.
    let mut cells: Vec<(usize, usize, f32)> = Vec::new();
    for y in 0..th {
        for x in 0..tw {
            if mask[y * tw + x] > 0.0 {
                cells.push((x, y, band[y * tw + x]));
            }
        }
    }
    // A large runway: every k-th cell is enough to estimate a correlation.
    if cells.len() > MAX_CELLS {
        let k = cells.len().div_ceil(MAX_CELLS);
        cells = cells.into_iter().step_by(k).collect();
    }
    let mean = cells.iter().map(|c| c.2 as f64).sum::<f64>() / cells.len() as f64;
    for c in &mut cells {
        c.2 -= mean as f32;
    }
    let score = |dx: i64, dy: i64| ncc(frame, &cells, ox + dx, oy + dy);
    // A coarse scan correlates a thinned template, and its best placements
    // are then refined with the whole one at every shift within one pixel.
    let thin: Vec<(usize, usize, f32)> = if cells.len() > COARSE_CELLS {
        let k = cells.len().div_ceil(COARSE_CELLS);
        cells.iter().copied().step_by(k).collect()
    } else {
        cells.clone()
    };
    let coarse = |dx: i64, dy: i64| ncc(frame, &thin, ox + dx, oy + dy);
    // Both sides are searched alike, so that neither wins by being searched
    // harder: a grid of step `GRID_PX`, its best placements refined.
    let refine = |at: (i64, i64), keep: &dyn Fn(i64, i64) -> bool| {
        let mut best: Option<(f64, (i64, i64))> = None;
        for dy in at.1 - 1..=at.1 + 1 {
            for dx in at.0 - 1..=at.0 + 1 {
                if let Some(v) = score(dx, dy).filter(|_| keep(dx, dy)) {
                    if best.is_none_or(|(b, _)| v > b) {
                        best = Some((v, (dx, dy)));
                    }
                }
            }
        }
        best
    };
    let top = |scored: &mut Vec<(f64, (i64, i64))>, keep: &dyn Fn(i64, i64) -> bool| {
        scored.sort_by(|a, b| b.0.total_cmp(&a.0));
        scored
            .iter()
            .take(REFINED)
            .filter_map(|&(_, at)| refine(at, keep))
            .max_by(|a, b| a.0.total_cmp(&b.0))
    };
    let reach = search_px.max(POSE_SLACK_PX);
    let mut near: Vec<(f64, (i64, i64))> = Vec::new();
    let mut dy = -reach;
    while dy <= reach {
        let mut dx = -reach;
        while dx <= reach {
            if let Some(c) = coarse(dx, dy) {
                near.push((c, (dx, dy)));
            }
            dx += if reach > POSE_SLACK_PX { GRID_PX } else { 1 };
        }
        dy += if reach > POSE_SLACK_PX { GRID_PX } else { 1 };
    }
    let within = |dx: i64, dy: i64| dx.abs() <= reach + 1 && dy.abs() <= reach + 1;
    let (at_pose, offset) = top(&mut near, &within)?;
    // Elsewhere: the same grid over the frame, placements whose template lies
    // at least half in the frame and whose runway box does not overlap the
    // one found.
    let (bw, bh) = (runway[2] - runway[0], runway[3] - runway[1]);
    let apart = |dx: i64, dy: i64| {
        ((dx - offset.0) as f64).abs() >= bw || ((dy - offset.1) as f64).abs() >= bh
    };
    let (tw_i, th_i) = (tw as i64, th as i64);
    let mut far: Vec<(f64, (i64, i64))> = Vec::new();
    let mut qy = -th_i / 2 - oy;
    while qy <= frame.height as i64 - th_i / 2 - oy {
        let mut qx = -tw_i / 2 - ox;
        while qx <= frame.width as i64 - tw_i / 2 - ox {
            if apart(qx, qy) {
                if let Some(c) = coarse(qx, qy) {
                    far.push((c, (qx, qy)));
                }
            }
            qx += GRID_PX;
        }
        qy += GRID_PX;
    }
    let placements = far.len();
    let elsewhere = top(&mut far, &apart)?.0;
    Some(Support {
        at_pose,
        elsewhere,
        placements,
        offset,
    })
}

/// Pearson correlation of the template cells placed with their origin at
/// (`ox`, `oy`) with the band-passed frame, over the cells inside the frame
/// (None when fewer than half are).
fn ncc(frame: &BandPassed, cells: &[(usize, usize, f32)], ox: i64, oy: i64) -> Option<f64> {
    let (w, h) = (frame.width as i64, frame.height as i64);
    let (mut n, mut st, mut sf, mut stt, mut sff, mut stf) = (0usize, 0.0f64, 0.0, 0.0, 0.0, 0.0);
    for &(x, y, v) in cells {
        let (fx, fy) = (ox + x as i64, oy + y as i64);
        if fx < 0 || fy < 0 || fx >= w || fy >= h {
            continue;
        }
        let f = frame.data[(fy * w + fx) as usize] as f64;
        let v = v as f64;
        n += 1;
        st += v;
        sf += f;
        stt += v * v;
        sff += f * f;
        stf += v * f;
    }
    if 2 * n < cells.len() || n < 2 {
        return None;
    }
    let nf = n as f64;
    let cov = stf - st * sf / nf;
    let vt = stt - st * st / nf;
    let vf = sff - sf * sf / nf;
    (vt > 0.0 && vf > 0.0).then(|| cov / (vt * vf).sqrt())
}

fn bilinear(img: &GrayImage, u: f64, v: f64) -> f32 {
    let (w, h) = (img.width() as usize, img.height() as usize);
    let (x0, y0) = (u.floor() as usize, v.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (ax, ay) = ((u - x0 as f64) as f32, (v - y0 as f64) as f32);
    let raw = img.as_raw();
    let p = |x: usize, y: usize| raw[y * w + x] as f32;
    let top = p(x0, y0) * (1.0 - ax) + p(x1, y0) * ax;
    let bottom = p(x0, y1) * (1.0 - ax) + p(x1, y1) * ax;
    top * (1.0 - ay) + bottom * ay
}

/// Gaussian blur of a whole image, normalised at the borders by the kernel's
/// weight inside the image (per column times per row).
fn blur(data: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let (k, r) = kernel(sigma);
    let mut out = separable(data, w, h, &k, r);
    let inside = |n: usize| -> Vec<f32> {
        (0..n)
            .map(|i| {
                k.iter()
                    .enumerate()
                    .filter(|(j, _)| (0..n as isize).contains(&(i as isize + *j as isize - r)))
                    .map(|(_, v)| v)
                    .sum()
            })
            .collect()
    };
    let (cols, rows) = (inside(w), inside(h));
    for (y, row) in out.chunks_mut(w.max(1)).enumerate() {
        for (v, c) in row.iter_mut().zip(&cols) {
            *v /= c * rows[y];
        }
    }
    out
}

/// Gaussian blur by normalised convolution: the blur of `data · mask` over the
/// blur of `mask`, so that pixels outside the mask do not darken their
/// neighbours (0 where the mask's blur is 0).
fn masked_blur(data: &[f32], mask: &[f32], w: usize, h: usize, sigma: f32) -> Vec<f32> {
    let (k, r) = kernel(sigma);
    let weighted: Vec<f32> = data.iter().zip(mask).map(|(d, m)| d * m).collect();
    let num = separable(&weighted, w, h, &k, r);
    let den = separable(mask, w, h, &k, r);
    num.iter()
        .zip(&den)
        .map(|(n, d)| if *d > 1e-6 { n / d } else { 0.0 })
        .collect()
}

/// A Gaussian kernel of `sigma` (unnormalised, radius 3 sigma) and its radius.
fn kernel(sigma: f32) -> (Vec<f32>, isize) {
    let r = (3.0 * sigma).ceil() as isize;
    let k = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    (k, r)
}

/// Separable convolution with zero outside the image.
fn separable(data: &[f32], w: usize, h: usize, k: &[f32], r: isize) -> Vec<f32> {
    if w == 0 || h == 0 {
        return Vec::new();
    }
    let mut rows = vec![0.0f32; w * h];
    // Tap by tap over a whole row, so that the loop vectorises; each pixel
    // still sums its taps in order, from zero, over the taps inside the row.
    for (src, dst) in data.chunks(w).zip(rows.chunks_mut(w)) {
        for (j, &kv) in k.iter().enumerate() {
            let shift = j as isize - r;
            let lo = (-shift).clamp(0, w as isize) as usize;
            let hi = (w as isize - shift).clamp(0, w as isize) as usize;
            if lo >= hi {
                continue;
            }
            let from = (lo as isize + shift) as usize;
            for (d, &v) in dst[lo..hi].iter_mut().zip(&src[from..]) {
                *d += kv * v;
            }
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for (j, kv) in k.iter().enumerate() {
            let yy = y as isize + j as isize - r;
            if yy < 0 || yy as usize >= h {
                continue;
            }
            let src = &rows[yy as usize * w..yy as usize * w + w];
            let dst = &mut out[y * w..y * w + w];
            for (d, s) in dst.iter_mut().zip(src) {
                *d += kv * s;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic, aperiodic texture: hashed noise per pixel and per 4×4 block.
    fn texture(w: u32, h: u32, seed: u32) -> GrayImage {
        let hash = |a: u32, b: u32| {
            let mut v = a.wrapping_mul(0x9e37_79b1) ^ b.wrapping_mul(0x85eb_ca77) ^ seed;
            v = (v ^ (v >> 16)).wrapping_mul(0x7feb_352d);
            v = (v ^ (v >> 15)).wrapping_mul(0x846c_a68b);
            v ^ (v >> 16)
        };
        GrayImage::from_fn(w, h, |x, y| {
            let fine = (hash(x, y) % 40) as f32;
            let coarse = (hash(x / 4 + 1000, y / 4 + 1000) % 120) as f32;
            image::Luma([(fine + coarse + 40.0) as u8])
        })
    }

    /// The frame: the reference shifted by (sx, sy), hazed (contrast × `t`,
    /// plus light), on a background of another texture.
    fn hazed_frame(reference: &GrayImage, sx: u32, sy: u32, t: f32) -> GrayImage {
        let bg = texture(200, 150, 99);
        GrayImage::from_fn(200, 150, |x, y| {
            let inside =
                x >= sx && y >= sy && x - sx < reference.width() && y - sy < reference.height();
            let j = if inside {
                reference.get_pixel(x - sx, y - sy)[0] as f32
            } else {
                bg.get_pixel(x, y)[0] as f32
            };
            image::Luma([(j * t + 200.0 * (1.0 - t)).round() as u8])
        })
    }

    #[test]
    fn the_right_pose_stands_out_and_a_wrong_one_does_not() {
        let reference = texture(80, 60, 7);
        // A faint copy: a tenth of the contrast, as in thick haze.
        let frame = BandPassed::new(&hazed_frame(&reference, 100, 50, 0.1));
        let runway = [120.0, 65.0, 160.0, 95.0];
        let right = support(
            &frame,
            &reference,
            |x, y| Some((x - 100.0, y - 50.0)),
            runway,
            POSE_SLACK_PX,
        )
        .expect("a check");
        assert!(right.at_pose > 0.5, "{right:?}");
        assert!(right.at_pose > 2.0 * right.elsewhere, "{right:?}");
        assert!(right.placements > 100, "{right:?}");
        // The same template put 40 px to the left: a placement like any other.
        let wrong = support(
            &frame,
            &reference,
            |x, y| Some((x + 40.0 - 100.0, y - 50.0)),
            [80.0, 65.0, 120.0, 95.0],
            POSE_SLACK_PX,
        )
        .expect("a check");
        assert!(wrong.at_pose < 0.5 * right.at_pose, "{wrong:?}");
        assert!(wrong.at_pose < 1.2 * wrong.elsewhere, "{wrong:?}");
    }

    #[test]
    fn a_pose_a_pixel_or_two_off_still_counts() {
        let reference = texture(80, 60, 3);
        let frame = BandPassed::new(&hazed_frame(&reference, 60, 40, 0.3));
        let runway = [80.0, 55.0, 120.0, 85.0];
        let exact = support(
            &frame,
            &reference,
            |x, y| Some((x - 60.0, y - 40.0)),
            runway,
            POSE_SLACK_PX,
        )
        .expect("a check");
        let off = support(
            &frame,
            &reference,
            |x, y| Some((x - 62.0, y - 39.0)),
            runway,
            POSE_SLACK_PX,
        )
        .expect("a check");
        assert!(
            (exact.at_pose - off.at_pose).abs() < 0.1,
            "{exact:?} {off:?}"
        );
    }

    #[test]
    fn a_search_finds_the_runway_where_the_pixels_put_it() {
        let reference = texture(60, 50, 5);
        let frame = BandPassed::new(&hazed_frame(&reference, 90, 60, 0.2));
        // The pose says 13 px left of and 7 px below where the reference is.
        let runway = [92.0, 73.0, 132.0, 103.0];
        let map = |x: f64, y: f64| Some((x - 77.0, y - 67.0));
        let s = support(&frame, &reference, map, runway, 20).expect("a check");
        assert_eq!(s.offset, (13, -7), "{s:?}");
        assert!(s.at_pose > 2.0 * s.elsewhere, "{s:?}");
        // Without the search the pose is off by more than its slack.
        let s = support(&frame, &reference, map, runway, POSE_SLACK_PX).expect("a check");
        assert!(s.at_pose < 1.5 * s.elsewhere, "{s:?}");
    }

    #[test]
    fn no_check_without_a_template_or_room() {
        let reference = texture(80, 60, 3);
        let frame = BandPassed::new(&hazed_frame(&reference, 60, 40, 0.3));
        // The pose puts the reference nowhere on the template.
        assert!(support(
            &frame,
            &reference,
            |_, _| None,
            [80.0, 55.0, 120.0, 85.0],
            0
        )
        .is_none());
        // A runway filling the frame leaves nowhere else to compare with.
        assert!(support(
            &frame,
            &reference,
            |x, y| Some((x * 0.3, y * 0.3)),
            [0.0, 0.0, 200.0, 150.0],
            0
        )
        .is_none());
    }

    #[test]
    fn a_band_passed_constant_is_zero_up_to_the_borders() {
        let frame = GrayImage::from_pixel(23, 17, image::Luma([140]));
        let b = BandPassed::new(&frame);
        assert!(b.data.iter().all(|v| v.abs() < 1e-3), "{:?}", b.data);
    }

    #[test]
    fn the_masked_blur_of_a_constant_is_that_constant() {
        let (w, h) = (9, 7);
        let data = vec![5.0f32; w * h];
        let mut mask = vec![1.0f32; w * h];
        mask[10] = 0.0;
        mask[30] = 0.0;
        let b = masked_blur(&data, &mask, w, h, 1.5);
        assert!(b.iter().all(|v| (v - 5.0).abs() < 1e-4), "{b:?}");
    }
}
