//! Fast crops, grey conversion and integer-factor box downscaling.

use image::{GrayImage, RgbImage};

/// Luma of a crop `[x0, x1) × [y0, y1)` of `img`, box-averaged by the integer
/// `factor` (≥ 1). Coordinates are clamped to the image.
pub fn gray_crop(img: &RgbImage, x0: u32, y0: u32, x1: u32, y1: u32, factor: u32) -> GrayImage {
    let (w, h) = img.dimensions();
    let (x0, x1) = (x0.min(w), x1.min(w));
    let (y0, y1) = (y0.min(h), y1.min(h));
    let f = factor.max(1);
    let ow = (x1.saturating_sub(x0)) / f;
    let oh = (y1.saturating_sub(y0)) / f;
    let mut out = GrayImage::new(ow, oh);
    let raw = img.as_raw();
    let stride = w as usize * 3;
    let (ow_u, f_u) = (ow as usize, f as usize);
    let dst = out.as_mut();
    // Luma of every source pixel summed down the block's rows, then across
    // its columns: flat loops that vectorise (the sums, and so the rounding,
    // are those of a per-block loop).
    let mut cols = vec![0u32; ow_u * f_u];
    for oy in 0..oh as usize {
        let rows = (0..f_u).map(|dy| {
            let row = (y0 as usize + oy * f_u + dy) * stride + x0 as usize * 3;
            &raw[row..row + ow_u * f_u * 3]
        });
        luma_row(rows, &mut cols, f_u, &mut dst[oy * ow_u..(oy + 1) * ow_u]);
    }
    out
}

/// One output row of [`gray_crop`]: the `f` source rows (RGB) summed into
/// `cols`, then each block of `f` columns averaged into `out`.
fn luma_row<'a>(rows: impl Iterator<Item = &'a [u8]>, cols: &mut [u32], f: usize, out: &mut [u8]) {
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is available (checked at run time).
        unsafe { luma_row_avx2(rows, cols, f, out) };
        return;
    }
    luma_row_impl(rows, cols, f, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn luma_row_avx2<'a>(
    rows: impl Iterator<Item = &'a [u8]>,
    cols: &mut [u32],
    f: usize,
    out: &mut [u8],
) {
    luma_row_impl(rows, cols, f, out)
}

#[inline(always)]
fn luma_row_impl<'a>(
    mut rows: impl Iterator<Item = &'a [u8]>,
    cols: &mut [u32],
    f: usize,
    out: &mut [u8],
) {
    // ITU-R BT.601 weights, as OpenCV's RGB→grey (scaled by 256).
    let luma = |p: &[u8]| 77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32;
    if f == 1 {
        if let Some(src) = rows.next() {
            for (d, p) in out.iter_mut().zip(src.chunks_exact(3)) {
                *d = ((luma(p) + 128) >> 8).min(255) as u8;
            }
        }
        return;
    }
    cols.iter_mut().for_each(|a| *a = 0);
    for src in rows {
        for (a, p) in cols.iter_mut().zip(src.chunks_exact(3)) {
            *a += luma(p);
        }
    }
    let area = (f * f) as u32;
    let (half, div) = (128 * area, 256 * area);
    if div.is_power_of_two() {
        // Factors 2, 4, ...: the division is a shift.
        let shift = div.trailing_zeros();
        for (d, c) in out.iter_mut().zip(cols.chunks_exact(f)) {
            let a: u32 = c.iter().sum();
            *d = ((a + half) >> shift).min(255) as u8;
        }
    } else {
        for (d, c) in out.iter_mut().zip(cols.chunks_exact(f)) {
            let a: u32 = c.iter().sum();
            *d = ((a + half) / div).min(255) as u8;
        }
    }
}

/// `img` box-averaged by the integer `factor` (≥ 1; 1 copies).
pub fn downscale_rgb(img: &RgbImage, factor: u32) -> RgbImage {
    let f = factor.max(1);
    let (w, h) = img.dimensions();
    let (ow, oh) = (w / f, h / f);
    let mut out = RgbImage::new(ow, oh);
    let raw = img.as_raw();
    let stride = w as usize * 3;
    let (ow_u, f_u) = (ow as usize, f as usize);
    let area = f * f;
    let mut acc = vec![0u32; ow_u * 3];
    let dst = out.as_mut();
    for oy in 0..oh as usize {
        acc.iter_mut().for_each(|a| *a = 0);
        for dy in 0..f_u {
            let row = &raw[(oy * f_u + dy) * stride..(oy * f_u + dy) * stride + ow_u * f_u * 3];
            // The usual factors with the block width known at compile time (unrolled).
            match f_u {
                2 => add_blocks::<2>(row, &mut acc),
                3 => add_blocks::<3>(row, &mut acc),
                4 => add_blocks::<4>(row, &mut acc),
                _ => {
                    for ox in 0..ow_u {
                        let px = &row[ox * f_u * 3..(ox + 1) * f_u * 3];
                        for p in px.chunks_exact(3) {
                            acc[ox * 3] += p[0] as u32;
                            acc[ox * 3 + 1] += p[1] as u32;
                            acc[ox * 3 + 2] += p[2] as u32;
                        }
                    }
                }
            }
        }
        let drow = &mut dst[oy * ow_u * 3..(oy + 1) * ow_u * 3];
        for (d, a) in drow.iter_mut().zip(&acc) {
            *d = ((*a + area / 2) / area) as u8;
        }
    }
    out
}

/// Adds each block of `F` RGB pixels of `row` to its output pixel's sums in `acc`.
#[inline(always)]
fn add_blocks<const F: usize>(row: &[u8], acc: &mut [u32]) {
    for (a, px) in acc.chunks_exact_mut(3).zip(row.chunks_exact(3 * F)) {
        for p in px.chunks_exact(3) {
            a[0] += p[0] as u32;
            a[1] += p[1] as u32;
            a[2] += p[2] as u32;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gray_crop_matches_a_direct_computation() {
        let img = RgbImage::from_fn(10, 8, |x, y| {
            image::Rgb([(x * 20) as u8, (y * 30) as u8, 100])
        });
        let g = gray_crop(&img, 2, 1, 10, 7, 2);
        assert_eq!(g.dimensions(), (4, 3));
        // Top-left output pixel averages (2..4) × (1..3).
        let mut s = 0.0;
        for y in 1..3 {
            for x in 2..4 {
                let p = img.get_pixel(x, y);
                s += 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64;
            }
        }
        assert!((g.get_pixel(0, 0)[0] as f64 - s / 4.0).abs() <= 1.0);
        let same = gray_crop(&img, 0, 0, 10, 8, 1);
        assert_eq!(same.dimensions(), (10, 8));
    }

    #[test]
    fn unscaled_crop_is_the_rounded_luma_of_each_pixel() {
        let img = RgbImage::from_fn(13, 9, |x, y| {
            image::Rgb([(x * 19) as u8, (y * 27 + x) as u8, 255 - (x * y) as u8])
        });
        let g = gray_crop(&img, 2, 1, 11, 9, 1);
        assert_eq!(g.dimensions(), (9, 8));
        for (x, y, v) in g.enumerate_pixels() {
            let p = img.get_pixel(x + 2, y + 1).0;
            let s = 77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32;
            assert_eq!(v[0] as u32, (s + 128) / 256, "({x}, {y})");
        }
    }

    #[test]
    fn downscaled_crop_is_the_rounded_mean_luma_of_each_block() {
        let img = RgbImage::from_fn(29, 19, |x, y| {
            image::Rgb([
                (x * 9 + y * 3) as u8,
                (y * 13 + x) as u8,
                (250 + 7 * x * y) as u8,
            ])
        });
        for f in 2..=5u32 {
            let g = gray_crop(&img, 3, 1, 28, 19, f);
            assert_eq!(g.dimensions(), (25 / f, 18 / f));
            for (ox, oy, v) in g.enumerate_pixels() {
                let mut s = 0u32;
                for y in 1 + oy * f..1 + (oy + 1) * f {
                    for x in 3 + ox * f..3 + (ox + 1) * f {
                        let p = img.get_pixel(x, y).0;
                        s += 77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32;
                    }
                }
                let want = (s + 128 * f * f) / (256 * f * f);
                assert_eq!(v[0] as u32, want, "factor {f}, ({ox}, {oy})");
            }
        }
    }

    #[test]
    fn downscale_averages_blocks() {
        let img = RgbImage::from_fn(4, 4, |x, _| {
            image::Rgb([if x % 2 == 0 { 0 } else { 200 }, 50, 7])
        });
        let d = downscale_rgb(&img, 2);
        assert_eq!(d.dimensions(), (2, 2));
        assert_eq!(d.get_pixel(1, 1).0, [100, 50, 7]);
        // Every factor (the unrolled ones and the general loop) is the rounded block mean.
        let img = RgbImage::from_fn(23, 17, |x, y| {
            image::Rgb([(x * 11 + y) as u8, (y * 13) as u8, (x * y) as u8])
        });
        for f in 1..=5u32 {
            let d = downscale_rgb(&img, f);
            assert_eq!(d.dimensions(), (23 / f, 17 / f));
            for (x, y, p) in d.enumerate_pixels() {
                for c in 0..3 {
                    let mut s = 0u32;
                    for dy in 0..f {
                        for dx in 0..f {
                            s += img.get_pixel(x * f + dx, y * f + dy)[c] as u32;
                        }
                    }
                    assert_eq!(p[c] as u32, (s + f * f / 2) / (f * f), "f {f} ({x}, {y})");
                }
            }
        }
    }
}
