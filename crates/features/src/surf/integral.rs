//! The integral image (summed-area table) of an 8-bit image.
//!
//! Entries are `u32` and wrap on overflow: a box sum is a difference of four entries in
//! modular arithmetic, which is exact whenever the true sum fits in `u32` (any box of
//! fewer than 2³²/255 ≈ 16.8 million pixels), however large the table's entries.

/// Summed-area table of a `w × h` image: `at(x, y)` is the sum of the pixels in columns
/// `< x` and rows `< y`, stored with stride `w + 1`.
#[derive(Debug, Clone, Default)]
pub struct Integral {
    w: usize,
    h: usize,
    data: Vec<u32>,
}

impl Integral {
    /// The table of the row-major `w × h` image `gray` (`gray.len() >= w * h`).
    pub fn new(gray: &[u8], w: usize, h: usize) -> Self {
        let mut s = Self::default();
        s.rebuild(gray, w, h);
        s
    }

    /// Rebuilds the table for another image, reusing its storage.
    pub fn rebuild(&mut self, gray: &[u8], w: usize, h: usize) {
        let stride = w + 1;
        self.w = w;
        self.h = h;
        // Every entry is written below (row 0 and column 0 are zeros), so the storage is
        // only resized, not cleared.
        self.data.resize(stride * (h + 1), 0);
        self.data[..stride].fill(0);
        for y in 0..h {
            let row = &gray[y * w..(y + 1) * w];
            let (prev, cur) = self.data[y * stride..(y + 2) * stride].split_at_mut(stride);
            cur[0] = 0;
            let mut acc = 0u32;
            for x in 0..w {
                acc = acc.wrapping_add(u32::from(row[x]));
                cur[x + 1] = prev[x + 1].wrapping_add(acc);
            }
        }
    }

    /// Image width.
    pub fn width(&self) -> usize {
        self.w
    }

    /// Image height.
    pub fn height(&self) -> usize {
        self.h
    }

    /// Row stride of [`Self::data`] (`width + 1`).
    pub fn stride(&self) -> usize {
        self.w + 1
    }

    /// The raw table, `(height + 1) × (width + 1)` entries.
    pub fn data(&self) -> &[u32] {
        &self.data
    }

    /// Sum of the pixels in columns `x0..x1` and rows `y0..y1` (half-open; the box is
    /// clipped to the image, and an empty box sums to 0).
    pub fn sum(&self, x0: i64, y0: i64, x1: i64, y1: i64) -> u32 {
        let cx = |v: i64| v.clamp(0, self.w as i64) as usize;
        let cy = |v: i64| v.clamp(0, self.h as i64) as usize;
        let (x0, x1, y0, y1) = (cx(x0), cx(x1), cy(y0), cy(y1));
        if x1 <= x0 || y1 <= y0 {
            return 0;
        }
        self.sum_inside(x0, y0, x1, y1)
    }

    /// [`Self::sum`] of a box known to lie inside the image (`x0 <= x1 <= width`,
    /// `y0 <= y1 <= height`).
    #[inline(always)]
    pub fn sum_inside(&self, x0: usize, y0: usize, x1: usize, y1: usize) -> u32 {
        let s = self.w + 1;
        let d = &self.data;
        d[y1 * s + x1]
            .wrapping_sub(d[y0 * s + x1])
            .wrapping_sub(d[y1 * s + x0])
            .wrapping_add(d[y0 * s + x0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(g: &[u8], w: usize, x0: i64, y0: i64, x1: i64, y1: i64, h: usize) -> u32 {
        let mut s = 0u32;
        for y in y0.max(0)..y1.min(h as i64) {
            for x in x0.max(0)..x1.min(w as i64) {
                s += u32::from(g[y as usize * w + x as usize]);
            }
        }
        s
    }

    #[test]
    fn small_boxes_equal_brute_force() {
        let (w, h) = (7, 5);
        let g: Vec<u8> = (0..w * h).map(|i| (i * 37 % 251) as u8).collect();
        let ii = Integral::new(&g, w, h);
        for y0 in -2..8i64 {
            for y1 in y0..8 {
                for x0 in -2..9i64 {
                    for x1 in x0..9 {
                        assert_eq!(
                            ii.sum(x0, y0, x1, y1),
                            brute(&g, w, x0, y0, x1, y1, h),
                            "{x0} {y0} {x1} {y1}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn wrapping_entries_still_give_exact_sums() {
        // A white 4200 × 4200 image sums to 4.5 G > 2³²: the far entries wrap.
        let (w, h) = (4200, 4200);
        let g = vec![255u8; w * h];
        let ii = Integral::new(&g, w, h);
        assert_eq!(ii.sum(4000, 4000, 4200, 4200), 255 * 200 * 200);
        assert_eq!(ii.sum(0, 0, 4200, 1), 255 * 4200);
        assert_eq!(ii.sum(-5, -5, 0, 10), 0);
    }
}
