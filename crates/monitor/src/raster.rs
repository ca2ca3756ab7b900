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
    let area = f * f;
    let (ow_u, f_u) = (ow as usize, f as usize);
    let dst = out.as_mut();
    if f_u == 1 {
        // No averaging: one pass per row (vectorises), same rounding as below.
        for oy in 0..oh as usize {
            let row = (y0 as usize + oy) * stride + x0 as usize * 3;
            let src = &raw[row..row + ow_u * 3];
            let drow = &mut dst[oy * ow_u..(oy + 1) * ow_u];
            for (d, p) in drow.iter_mut().zip(src.chunks_exact(3)) {
                let s = 77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32;
                *d = ((s + 128) / 256).min(255) as u8;
            }
        }
        return out;
    }
    let mut acc = vec![0u32; ow_u];
    for oy in 0..oh as usize {
        acc.iter_mut().for_each(|a| *a = 0);
        for dy in 0..f_u {
            let row = (y0 as usize + oy * f_u + dy) * stride + x0 as usize * 3;
            let src = &raw[row..row + ow_u * f_u * 3];
            for (ox, a) in acc.iter_mut().enumerate() {
                let px = &src[ox * f_u * 3..(ox + 1) * f_u * 3];
                let mut s = 0u32;
                for p in px.chunks_exact(3) {
                    // ITU-R BT.601 weights, as OpenCV's RGB→grey (scaled by 256).
                    s += 77 * p[0] as u32 + 150 * p[1] as u32 + 29 * p[2] as u32;
                }
                *a += s;
            }
        }
        let drow = &mut dst[oy * ow_u..(oy + 1) * ow_u];
        for (d, a) in drow.iter_mut().zip(&acc) {
            *d = ((*a + 128 * area) / (256 * area)).min(255) as u8;
        }
    }
    out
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
