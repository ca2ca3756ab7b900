//! Is this frame the continuation of the last one? A track may only carry on
//! through frames that show the same scene a moment later; a cut in the video,
//! a gap of seconds or a camera restart shows another one, and a track carried
//! across it places the runway where it used to be, or wherever the tracker's
//! template found its best match in an unrelated picture.
//!
//! The test looks where the runway is: the region around a box (the box grown
//! by its size on every side) reduced to [`CELLS`]×[`CELLS`] cell means. The
//! region around the last frame's box is compared with the region around the
//! box the tracker now reports, normalised-correlated over shifts of up to
//! [`MAX_SHIFT`] cells. Both regions are cut relative to their boxes, so a
//! runway that moved and grew as the tracker followed it still correlates
//! strongly; a tracker that locked onto other content after a jump does not.
//! The region around the last box is also compared with the same place in
//! the new frame ([`Glimpse::stayed`]): from one video frame to the next the
//! scene there barely moves, while after a jump a tracker may find texture
//! that looks like the runway's surroundings somewhere else, which the first
//! test alone would pass. The whole frame would not tell: a cockpit that
//! fills much of it stays the same across any cut.

use image::RgbImage;

use crate::geometry::BBox;

/// Cells across the region.
pub(crate) const CELLS: usize = 24;
/// Largest shift searched, cells (a quarter of the box's width).
const MAX_SHIFT: isize = 2;
/// Below this correlation the view has jumped. From one video frame to the
/// next, cell means a twelfth of the box across barely change where the
/// tracker followed the runway; chosen on half of the real-cockpit stills
/// (0.5, 0.8 and 0.9 tried) and checked on the other half.
pub(crate) const MIN_CONTINUITY: f64 = 0.9;
/// Below this correlation the scene where the runway last was is gone,
/// wherever the tracker went: the region around the last box, in the same
/// place of the next frame. From one video frame to the next (5 fps and up)
/// it stays: of 991 pairs of consecutive frames of six simulated approaches
/// (clear, haze, rain, dusk) at their truth boxes none fell below 0.8 (4 %
/// below 0.9). Of 272 pairs of real cockpit stills seconds apart (the tune
/// half) 59 % did; the rest change too little, far out, or show the cockpit.
/// A tracker that follows look-alike texture after a jump passes the first
/// test, not this one.
pub(crate) const MIN_STAYED: f64 = 0.8;
/// Fewest cells, in both regions, that a correlation is computed over (a
/// quarter of the grid: a box mostly off the frame says nothing).
const MIN_PAIRS: usize = CELLS * CELLS / 4;

/// The cell means of the region around a box in one frame (None: the cell
/// lies outside the frame).
#[derive(Debug, Clone)]
pub(crate) struct Glimpse {
    cells: Vec<Option<f64>>,
    /// The box it was taken around.
    at: BBox,
}

/// The region around `b` (grown by its size on every side), not clipped;
/// None when the box is degenerate or the region is smaller than the grid.
fn region(b: &BBox) -> Option<[f64; 4]> {
    let (bw, bh) = (b[2] - b[0], b[3] - b[1]);
    if !(bw > 0.0 && bh > 0.0 && b.iter().all(|v| v.is_finite())) {
        return None;
    }
    let c = CELLS as f64;
    (3.0 * bw >= c && 3.0 * bh >= c).then_some([b[0] - bw, b[1] - bh, b[2] + bw, b[3] + bh])
}

/// Mean grey of each cell of region `r`; cells with no pixel inside the
/// image are None.
fn cells(img: &RgbImage, r: [f64; 4]) -> Vec<Option<f64>> {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let mut sum = vec![0.0; CELLS * CELLS];
    let mut n = vec![0u32; CELLS * CELLS];
    let (rw, rh) = (r[2] - r[0], r[3] - r[1]);
    let (x0, y0) = (r[0].max(0.0).floor() as u32, r[1].max(0.0).floor() as u32);
    let (x1, y1) = (r[2].min(w).ceil() as u32, r[3].min(h).ceil() as u32);
    let c = CELLS as f64;
    for y in y0..y1 {
        let fy = (y as f64 + 0.5 - r[1]) / rh * c;
        if !(0.0..c).contains(&fy) {
            continue;
        }
        for x in x0..x1 {
            let fx = (x as f64 + 0.5 - r[0]) / rw * c;
            if !(0.0..c).contains(&fx) {
                continue;
            }
            let k = fy as usize * CELLS + fx as usize;
            let p = img.get_pixel(x, y).0;
            sum[k] += 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64;
            n[k] += 1;
        }
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &k)| (k > 0).then(|| s / k as f64))
        .collect()
}

/// Whether the cells hold no contrast (a spread under one grey level).
fn flat(c: &[Option<f64>]) -> bool {
    let (lo, hi) = c
        .iter()
        .flatten()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |m, &v| {
            (m.0.min(v), m.1.max(v))
        });
    (hi - lo).is_nan() || hi - lo < 1.0
}

/// Normalised correlation of `a` and `b` over the cells both hold when `b`
/// is shifted by (dx, dy) cells; None when fewer than [`MIN_PAIRS`] overlap or
/// either side is flat there.
fn ncc_shifted(a: &[Option<f64>], b: &[Option<f64>], dx: isize, dy: isize) -> Option<f64> {
    let n = CELLS as isize;
    let mut pairs = Vec::with_capacity(CELLS * CELLS);
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (x + dx, y + dy);
            if (0..n).contains(&u) && (0..n).contains(&v) {
                if let (Some(p), Some(q)) = (a[(y * n + x) as usize], b[(v * n + u) as usize]) {
                    pairs.push((p, q));
                }
            }
        }
    }
    if pairs.len() < MIN_PAIRS {
        return None;
    }
    let k = pairs.len() as f64;
    let (ma, mb) = pairs
        .iter()
        .fold((0.0, 0.0), |s, p| (s.0 + p.0 / k, s.1 + p.1 / k));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (p, q) in pairs {
        sab += (p - ma) * (q - mb);
        saa += (p - ma) * (p - ma);
        sbb += (q - mb) * (q - mb);
    }
    let d = (saa * sbb).sqrt();
    (d > 1e-9).then(|| sab / d)
}

impl Glimpse {
    /// The region around `b` in `img`; None when the box is degenerate, the
    /// region is smaller than the cell grid or lies mostly off the frame.
    pub(crate) fn take(img: &RgbImage, b: &BBox) -> Option<Glimpse> {
        let cells = cells(img, region(b)?);
        (cells.iter().flatten().count() >= MIN_PAIRS).then_some(Glimpse { cells, at: *b })
    }

    /// How well the region around box `b` of `img` continues the region this
    /// was taken from: the best correlation over the shifts, 1 for the same
    /// picture. A region that was flat (a sky) says nothing and gives 1; one
    /// that turned flat (a blank frame after a camera restart), a degenerate
    /// box or one mostly off the frame gives 0.
    pub(crate) fn continuity(&self, img: &RgbImage, b: &BBox) -> f64 {
        if flat(&self.cells) {
            return 1.0;
        }
        let Some(r) = region(b) else {
            return 0.0;
        };
        let now = cells(img, r);
        if flat(&now) {
            return 0.0;
        }
        let mut best: Option<f64> = None;
        for dy in -MAX_SHIFT..=MAX_SHIFT {
            for dx in -MAX_SHIFT..=MAX_SHIFT {
                if let Some(c) = ncc_shifted(&self.cells, &now, dx, dy) {
                    best = Some(best.map_or(c, |b: f64| b.max(c)));
                }
            }
        }
        best.unwrap_or(0.0)
    }

    /// [`Glimpse::continuity`] where the box was: whether the scene around
    /// the runway's last place is still there, whatever the tracker now
    /// reports.
    pub(crate) fn stayed(&self, img: &RgbImage) -> f64 {
        self.continuity(img, &self.at)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    /// A textured frame: a runway-like bright bar on a pattern, moved by `dx`.
    fn frame(seed: u32, dx: u32) -> RgbImage {
        RgbImage::from_fn(320, 240, |x, y| {
            let xs = x.wrapping_sub(dx);
            let v = if (140..180).contains(&xs) && (100..160).contains(&y) {
                230
            } else {
                ((xs.wrapping_mul(7 + seed) ^ y.wrapping_mul(13 + seed)) % 97 + 40) as u8 as u32
            };
            Rgb([v as u8; 3])
        })
    }

    #[test]
    fn the_next_video_frame_continues_and_another_scene_does_not() {
        let b: BBox = [140.0, 100.0, 180.0, 160.0];
        let g = Glimpse::take(&frame(0, 0), &b).unwrap();
        assert!(g.continuity(&frame(0, 0), &b) > 0.999);
        // Moved by 3 px, as from one video frame to the next, box unmoved.
        assert!(g.continuity(&frame(0, 3), &b) > MIN_CONTINUITY);
        // Moved by 60 px, and the box followed it.
        let moved: BBox = [200.0, 100.0, 240.0, 160.0];
        assert!(g.continuity(&frame(0, 60), &moved) > 0.9);
        // Another scene where the runway was.
        assert!(g.continuity(&frame(5, 90), &b) < MIN_CONTINUITY);
        // The scene stayed where the runway was from one frame to the next;
        // after a jump of 60 px it did not, though the box that followed
        // it correlates.
        assert!(g.stayed(&frame(0, 3)) > MIN_STAYED);
        assert!(g.stayed(&frame(0, 60)) < MIN_STAYED);
        assert!(g.stayed(&frame(5, 90)) < MIN_STAYED);
    }

    #[test]
    fn degenerate_boxes_and_off_frame_regions_are_handled() {
        let img = frame(0, 0);
        assert!(Glimpse::take(&img, &[10.0, 10.0, 10.0, 20.0]).is_none());
        assert!(Glimpse::take(&img, &[f64::NAN, 0.0, 5.0, 5.0]).is_none());
        // A box almost wholly off the frame gives no glimpse.
        assert!(Glimpse::take(&img, &[330.0, 250.0, 400.0, 300.0]).is_none());
        let b: BBox = [200.0, 150.0, 300.0, 230.0];
        let g = Glimpse::take(&img, &b).unwrap();
        assert_eq!(g.continuity(&img, &[0.0, 0.0, 0.0, 5.0]), 0.0);
        // A frame of another size: the cells it lacks are left out.
        let small = RgbImage::from_fn(100, 100, |x, y| *img.get_pixel(x, y));
        assert_eq!(g.continuity(&small, &b), 0.0);
        // A region turned flat is another scene; one that was flat says nothing.
        let blank = RgbImage::from_pixel(320, 240, Rgb([90; 3]));
        assert_eq!(g.continuity(&blank, &b), 0.0);
        let sky = Glimpse::take(&blank, &b).unwrap();
        assert_eq!(sky.continuity(&img, &b), 1.0);
    }
}
