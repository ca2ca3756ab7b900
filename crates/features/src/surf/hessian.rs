//! Fast-Hessian responses: box-filter approximations of the Gaussian second derivatives
//! on the integral image, octave by octave.
//!
//! Octave `o` (from 0) has intervals `i = 0, 1, …` with filter side
//! `L = 3 · (2^(o+1) · (i + 1) + 1)`: 9, 15, 21, 27 in the first octave, 15, 27, 39, 51
//! in the second, 27, 51, 75, 99 in the third, … A filter of side `L` has lobes of
//! `l = L / 3` pixels: Dyy is a `(2l − 1) × L` box (width × height) with weights
//! +1, −2, +1 over three `l`-high lobes, Dxx its transpose, and Dxy four `l × l` boxes
//! (+1 top-left and bottom-right, −1 the others) around the centre pixel's row and
//! column. The responses are divided by the filter's area `L²` (constant Frobenius
//! norm), and the blob response is `det = Dxx · Dyy − (0.9 · Dxy)²`.
//!
//! Responses are computed only on the octave's sampling grid (every `step` pixels,
//! `step = init_step · 2^o`) and only where the whole filter lies inside the image;
//! elsewhere they are 0.

use super::integral::Integral;
use super::params::DXY_WEIGHT;

/// Filter side of interval `i` of octave `o`.
pub(crate) fn filter_size(o: usize, i: usize) -> usize {
    3 * ((2usize << o) * (i + 1) + 1)
}

/// One box as four offsets into the integral table relative to the centre pixel's
/// entry: `sum = t[p + br] − t[p + tr] − t[p + bl] + t[p + tl]`.
#[derive(Debug, Clone, Copy)]
struct BoxOff {
    br: isize,
    tr: isize,
    bl: isize,
    tl: isize,
}

impl BoxOff {
    /// Columns `x0..=x1`, rows `y0..=y1` relative to the centre pixel.
    fn new(x0: isize, x1: isize, y0: isize, y1: isize, stride: isize) -> Self {
        Self {
            br: (y1 + 1) * stride + x1 + 1,
            tr: y0 * stride + x1 + 1,
            bl: (y1 + 1) * stride + x0,
            tl: y0 * stride + x0,
        }
    }

    #[inline(always)]
    fn sum(&self, t: &[u32], p: isize) -> i32 {
        t[(p + self.br) as usize]
            .wrapping_sub(t[(p + self.tr) as usize])
            .wrapping_sub(t[(p + self.bl) as usize])
            .wrapping_add(t[(p + self.tl) as usize]) as i32
    }
}

/// The boxes of a filter of side `size` for a table of row stride `stride`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Filter {
    /// `(L − 1) / 2`: how far the filter reaches from its centre.
    pub half: usize,
    inv_area: f32,
    yy_all: BoxOff,
    yy_mid: BoxOff,
    xx_all: BoxOff,
    xx_mid: BoxOff,
    xy: [BoxOff; 4],
}

impl Filter {
    /// The filter of side `size` (an odd multiple of 3, at least 9).
    pub fn new(size: usize, stride: usize) -> Self {
        let l = (size / 3) as isize;
        let half = ((size - 1) / 2) as isize;
        let s = stride as isize;
        let lm = (l - 1) / 2;
        Self {
            half: half as usize,
            inv_area: 1.0 / (size * size) as f32,
            yy_all: BoxOff::new(-(l - 1), l - 1, -half, half, s),
            yy_mid: BoxOff::new(-(l - 1), l - 1, -lm, lm, s),
            xx_all: BoxOff::new(-half, half, -(l - 1), l - 1, s),
            xx_mid: BoxOff::new(-lm, lm, -(l - 1), l - 1, s),
            xy: [
                BoxOff::new(-l, -1, -l, -1, s),
                BoxOff::new(1, l, 1, l, s),
                BoxOff::new(1, l, -l, -1, s),
                BoxOff::new(-l, -1, 1, l, s),
            ],
        }
    }

    /// `(Dxx, Dyy, Dxy)` normalised by the area, at the pixel whose table entry is `p`
    /// (`y · stride + x`); the filter must lie inside the image.
    #[inline(always)]
    pub fn responses(&self, t: &[u32], p: isize) -> (f32, f32, f32) {
        let dyy = self.yy_all.sum(t, p) - 3 * self.yy_mid.sum(t, p);
        let dxx = self.xx_all.sum(t, p) - 3 * self.xx_mid.sum(t, p);
        let dxy = self.xy[0].sum(t, p) + self.xy[1].sum(t, p)
            - self.xy[2].sum(t, p)
            - self.xy[3].sum(t, p);
        (
            dxx as f32 * self.inv_area,
            dyy as f32 * self.inv_area,
            dxy as f32 * self.inv_area,
        )
    }

    /// Whether the filter centred at pixel `(x, y)` lies inside a `w × h` image.
    pub fn fits(&self, x: usize, y: usize, w: usize, h: usize) -> bool {
        x >= self.half && y >= self.half && x + self.half < w && y + self.half < h
    }
}

/// The determinant responses of one interval on its octave's grid.
#[derive(Debug, Clone, Default)]
pub(crate) struct Layer {
    /// Filter side.
    pub size: usize,
    /// Responses, `rows × cols`, row-major; grid point `(c, r)` is pixel
    /// `(c · step, r · step)`.
    pub det: Vec<f32>,
}

/// The grid of an octave: `(cols, rows)` for a `w × h` image and a step.
pub(crate) fn grid(w: usize, h: usize, step: usize) -> (usize, usize) {
    ((w.max(1) - 1) / step + 1, (h.max(1) - 1) / step + 1)
}

/// Row scratch of [`compute_layer`].
#[derive(Debug, Clone, Default)]
pub(crate) struct RowScratch {
    dxx: Vec<i32>,
    dyy: Vec<i32>,
    dxy: Vec<i32>,
}

/// `acc[i] += weight · box(base + i)` for `i < acc.len()`: the box sums of consecutive
/// pixels of a row, in a loop the compiler vectorises.
#[inline(always)]
fn add_box_row(t: &[u32], base: usize, b: &BoxOff, weight: i32, acc: &mut [i32]) {
    let n = acc.len();
    let at = |off: isize| &t[(base as isize + off) as usize..][..n];
    let (br, tr, bl, tl) = (at(b.br), at(b.tr), at(b.bl), at(b.tl));
    for i in 0..n {
        let v = br[i]
            .wrapping_sub(tr[i])
            .wrapping_sub(bl[i])
            .wrapping_add(tl[i]) as i32;
        acc[i] += weight * v;
    }
}

/// Fills `layer` with the responses of the filter of side `size` on the grid of step
/// `step`.
pub(crate) fn compute_layer(
    ii: &Integral,
    size: usize,
    step: usize,
    layer: &mut Layer,
    scratch: &mut RowScratch,
) {
    let (w, h) = (ii.width(), ii.height());
    let (cols, rows) = grid(w, h, step);
    layer.size = size;
    if w < size || h < size {
        layer.det.clear();
        layer.det.resize(cols * rows, 0.0);
        return;
    }
    // Only the border, where the filter does not fit, is zeroed; the rest is written.
    layer.det.resize(cols * rows, 0.0);
    let f = Filter::new(size, ii.stride());
    let t = ii.data();
    let stride = ii.stride();
    // Grid indices whose pixel has the filter inside the image.
    let first = f.half.div_ceil(step);
    let last_c = (w - 1 - f.half) / step;
    let last_r = (h - 1 - f.half) / step;
    if first > last_c || first > last_r {
        layer.det.fill(0.0);
        return;
    }
    layer.det[..first * cols].fill(0.0);
    layer.det[(last_r + 1) * cols..].fill(0.0);
    for r in first..=last_r {
        let row = &mut layer.det[r * cols..(r + 1) * cols];
        row[..first].fill(0.0);
        row[last_c + 1..].fill(0.0);
    }
    let w2 = DXY_WEIGHT * DXY_WEIGHT;
    let a2 = f.inv_area * f.inv_area;
    if step == 1 {
        let n = last_c + 1 - first;
        for buf in [&mut scratch.dxx, &mut scratch.dyy, &mut scratch.dxy] {
            buf.clear();
            buf.resize(n, 0);
        }
        for r in first..=last_r {
            let base = r * stride + first;
            for buf in [&mut scratch.dxx, &mut scratch.dyy, &mut scratch.dxy] {
                buf.fill(0);
            }
            add_box_row(t, base, &f.xx_all, 1, &mut scratch.dxx);
            add_box_row(t, base, &f.xx_mid, -3, &mut scratch.dxx);
            add_box_row(t, base, &f.yy_all, 1, &mut scratch.dyy);
            add_box_row(t, base, &f.yy_mid, -3, &mut scratch.dyy);
            add_box_row(t, base, &f.xy[0], 1, &mut scratch.dxy);
            add_box_row(t, base, &f.xy[1], 1, &mut scratch.dxy);
            add_box_row(t, base, &f.xy[2], -1, &mut scratch.dxy);
            add_box_row(t, base, &f.xy[3], -1, &mut scratch.dxy);
            let out = &mut layer.det[r * cols + first..][..n];
            let (xx, yy, xy) = (&scratch.dxx[..n], &scratch.dyy[..n], &scratch.dxy[..n]);
            for i in 0..n {
                let (a, b, c) = (xx[i] as f32, yy[i] as f32, xy[i] as f32);
                out[i] = (a * b - w2 * c * c) * a2;
            }
        }
        return;
    }
    for r in first..=last_r {
        let y = (r * step) as isize;
        let out = &mut layer.det[r * cols..(r + 1) * cols];
        for c in first..=last_c {
            let p = y * stride as isize + (c * step) as isize;
            let (dxx, dyy, dxy) = f.responses(t, p);
            out[c] = dxx * dyy - w2 * dxy * dxy;
        }
    }
}

/// Fills `layer` from `finer`, the same filter on the grid of half the step: every other
/// sample of every other row.
pub(crate) fn subsample_layer(
    finer: &Layer,
    finer_cols: usize,
    cols: usize,
    rows: usize,
    layer: &mut Layer,
) {
    layer.size = finer.size;
    layer.det.clear();
    layer.det.reserve(cols * rows);
    for r in 0..rows {
        let row = &finer.det[2 * r * finer_cols..];
        layer.det.extend((0..cols).map(|c| row[2 * c]));
    }
}

/// `(Dxx, Dyy, Dxy)` of the filter of side `size` at pixel `(x, y)`, or `None` if it does
/// not fit in the image.
pub(crate) fn responses_at(
    ii: &Integral,
    size: usize,
    x: usize,
    y: usize,
) -> Option<(f32, f32, f32)> {
    let f = Filter::new(size, ii.stride());
    if !f.fits(x, y, ii.width(), ii.height()) {
        return None;
    }
    Some(f.responses(ii.data(), (y * ii.stride() + x) as isize))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_sizes_are_the_papers() {
        let s = |o| (0..4).map(|i| filter_size(o, i)).collect::<Vec<_>>();
        assert_eq!(s(0), [9, 15, 21, 27]);
        assert_eq!(s(1), [15, 27, 39, 51]);
        assert_eq!(s(2), [27, 51, 75, 99]);
        assert_eq!(s(3), [51, 99, 147, 195]);
    }

    /// The box filters against their definition, weight by weight.
    #[test]
    fn boxes_match_their_weights() {
        let (w, h) = (31, 29);
        let g: Vec<u8> = (0..w * h).map(|i| ((i * 7919) % 256) as u8).collect();
        let ii = Integral::new(&g, w, h);
        for size in [9usize, 15, 21, 27] {
            let l = (size / 3) as i64;
            let half = ((size - 1) / 2) as i64;
            let (x, y) = (15i64, 14i64);
            let (mut xx, mut yy, mut xy) = (0i64, 0i64, 0i64);
            for dy in -half..=half {
                for dx in -half..=half {
                    let v = i64::from(g[((y + dy) as usize) * w + (x + dx) as usize]);
                    // Dyy: |dx| < l, lobes of l rows; the middle one weighs −2.
                    if dx.abs() < l {
                        yy += v * if dy.abs() <= (l - 1) / 2 { -2 } else { 1 };
                    }
                    if dy.abs() < l {
                        xx += v * if dx.abs() <= (l - 1) / 2 { -2 } else { 1 };
                    }
                    if dx != 0 && dy != 0 && dx.abs() <= l && dy.abs() <= l {
                        xy += v * if (dx > 0) == (dy > 0) { 1 } else { -1 };
                    }
                }
            }
            let (a, b, c) = responses_at(&ii, size, x as usize, y as usize).unwrap_or_default();
            // The row path (step 1) and the strided path (step 3) agree with it.
            for step in [1usize, 3] {
                let mut layer = Layer::default();
                compute_layer(&ii, size, step, &mut layer, &mut RowScratch::default());
                let (cols, _) = grid(w, h, step);
                let want = a * b - 0.81 * c * c;
                if (x as usize) % step == 0 && (y as usize) % step == 0 {
                    let got = layer.det[(y as usize / step) * cols + x as usize / step];
                    assert!(
                        (got - want).abs() <= 1e-3 * want.abs().max(1.0),
                        "{size} {step}: {got} vs {want}"
                    );
                }
            }
            let n = (size * size) as f32;
            assert!(
                (a * n - xx as f32).abs() < 0.5,
                "{size}: Dxx {} vs {xx}",
                a * n
            );
            assert!(
                (b * n - yy as f32).abs() < 0.5,
                "{size}: Dyy {} vs {yy}",
                b * n
            );
            assert!(
                (c * n - xy as f32).abs() < 0.5,
                "{size}: Dxy {} vs {xy}",
                c * n
            );
        }
    }
}
