//! Is this frame the continuation of the last one? A track may only carry on
//! through frames that show the same scene a moment later; a cut in the video,
//! a gap of seconds or a camera restart shows another one, and a track carried
//! across it places the runway where it used to be.
//!
//! The test looks where the runway was: the region around the last frame's
//! box (the box grown by its size on every side), reduced to
//! [`CELLS`]×[`CELLS`] cell means, against the same region of this frame,
//! normalised-correlated over shifts of up to [`MAX_SHIFT`] cells. From one
//! video frame to the next the region moves by a small part of a box; the cell
//! grid is coarse enough that it correlates strongly. After a jump the region
//! holds other content. The whole frame would not tell: a cockpit that fills
//! most of it stays the same across any cut.

use image::RgbImage;

use crate::geometry::BBox;

/// Cells across the region.
pub(crate) const CELLS: usize = 24;
/// Largest shift searched, cells (a quarter of the box's width).
const MAX_SHIFT: isize = 2;
/// Below this correlation the frame is a new scene.
pub(crate) const MIN_CONTINUITY: f64 = 0.5;

/// The cell means of the region around a box in one frame.
#[derive(Debug, Clone)]
pub(crate) struct Glimpse {
    region: [u32; 4],
    cells: Vec<f64>,
}

/// The region around `b` (grown by its size on every side), clipped to the
/// image; None when that leaves less than a cell per pixel.
fn region(img: &RgbImage, b: &BBox) -> Option<[u32; 4]> {
    let (w, h) = (img.width() as f64, img.height() as f64);
    let (bw, bh) = (b[2] - b[0], b[3] - b[1]);
    if !(bw > 0.0 && bh > 0.0 && b.iter().all(|v| v.is_finite())) {
        return None;
    }
    let x0 = (b[0] - bw).max(0.0).floor();
    let y0 = (b[1] - bh).max(0.0).floor();
    let x1 = (b[2] + bw).min(w).ceil();
    let y1 = (b[3] + bh).min(h).ceil();
    let c = CELLS as f64;
    (x1 - x0 >= c && y1 - y0 >= c).then_some([x0 as u32, y0 as u32, x1 as u32, y1 as u32])
}

/// Mean grey of each cell of `r`.
fn cells(img: &RgbImage, r: [u32; 4]) -> Vec<f64> {
    let mut sum = vec![0.0; CELLS * CELLS];
    let mut n = vec![0u32; CELLS * CELLS];
    let (rw, rh) = ((r[2] - r[0]) as usize, (r[3] - r[1]) as usize);
    for y in r[1]..r[3] {
        let cy = ((y - r[1]) as usize * CELLS / rh).min(CELLS - 1);
        for x in r[0]..r[2] {
            let cx = ((x - r[0]) as usize * CELLS / rw).min(CELLS - 1);
            let p = img.get_pixel(x, y).0;
            sum[cy * CELLS + cx] += 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64;
            n[cy * CELLS + cx] += 1;
        }
    }
    sum.iter()
        .zip(&n)
        .map(|(s, &k)| s / k.max(1) as f64)
        .collect()
}

/// Whether the cells hold no contrast (a spread under one grey level).
fn flat(c: &[f64]) -> bool {
    let (lo, hi) = c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, &v| {
        (m.0.min(v), m.1.max(v))
    });
    (hi - lo).is_nan() || hi - lo < 1.0
}

/// Normalised correlation of `a` and `b` over their overlap when `b` is
/// shifted by (dx, dy) cells; None when either is flat there.
fn ncc_shifted(a: &[f64], b: &[f64], dx: isize, dy: isize) -> Option<f64> {
    let n = CELLS as isize;
    let mut pairs = Vec::with_capacity(CELLS * CELLS);
    for y in 0..n {
        for x in 0..n {
            let (u, v) = (x + dx, y + dy);
            if (0..n).contains(&u) && (0..n).contains(&v) {
                pairs.push((a[(y * n + x) as usize], b[(v * n + u) as usize]));
            }
        }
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
    /// The region around `b` in `img`; None when the box is degenerate or the
    /// region is smaller than the cell grid.
    pub(crate) fn take(img: &RgbImage, b: &BBox) -> Option<Glimpse> {
        let r = region(img, b)?;
        Some(Glimpse {
            region: r,
            cells: cells(img, r),
        })
    }

    /// How well `img` continues the frame this was taken from: the best
    /// correlation over the shifts, 1 for the same picture. A region that was
    /// flat (a sky) says nothing and gives 1; one that turned flat (a blank
    /// frame after a camera restart) or a frame of another size gives 0.
    pub(crate) fn continuity(&self, img: &RgbImage) -> f64 {
        let r = self.region;
        if flat(&self.cells) {
            return 1.0;
        }
        if r[2] > img.width() || r[3] > img.height() {
            return 0.0;
        }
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
        best.unwrap_or(1.0)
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
        assert!(g.continuity(&frame(0, 0)) > 0.999);
        // Moved by 3 px, as from one video frame to the next.
        assert!(g.continuity(&frame(0, 3)) > MIN_CONTINUITY);
        // Another scene where the runway was.
        assert!(g.continuity(&frame(5, 90)) < MIN_CONTINUITY);
    }

    #[test]
    fn degenerate_boxes_and_other_sizes_are_handled() {
        let img = frame(0, 0);
        assert!(Glimpse::take(&img, &[10.0, 10.0, 10.0, 20.0]).is_none());
        assert!(Glimpse::take(&img, &[f64::NAN, 0.0, 5.0, 5.0]).is_none());
        let g = Glimpse::take(&img, &[200.0, 150.0, 300.0, 230.0]).unwrap();
        assert_eq!(g.continuity(&RgbImage::new(100, 100)), 0.0);
        // A region turned flat is another scene; one that was flat says nothing.
        let blank = RgbImage::from_pixel(320, 240, Rgb([90; 3]));
        assert_eq!(g.continuity(&blank), 0.0);
        let sky = Glimpse::take(&blank, &[200.0, 150.0, 300.0, 230.0]).unwrap();
        assert_eq!(sky.continuity(&img), 1.0);
    }
}
