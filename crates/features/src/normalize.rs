//! Photometric normalisation of a grey image before SIFT.
//!
//! SIFT keeps an extremum only when its difference-of-Gaussians value reaches an
//! absolute contrast threshold (0.04 of the [0, 1] range, see
//! [`SiftParams::contrast_threshold`](crate::SiftParams)). A dark (dusk) or foggy
//! frame compresses its grey levels, so most of the structure a clear-weather
//! reference shows falls under that threshold. The descriptors themselves are
//! invariant to an affine change of intensity; the detector is not. Normalising
//! *both* the references and the frames the same way makes the detector see
//! comparable contrast in both.
//!
//! - [`Normalize::Stretch`]: one global linear map, the 1st..99th percentile to
//!   0..255. Equivalent to scaling SIFT's contrast threshold by the image's measured
//!   contrast; cannot help where contrast varies across the image (haze, which
//!   falls with distance; a dark ground under a bright sky).
//! - [`Normalize::Clahe`]: contrast-limited adaptive histogram equalisation
//!   (Zuiderveld 1994): one clipped-histogram equalisation per tile, bilinear
//!   interpolation of the tiles' mappings at every pixel. The clip limit bounds the
//!   slope of each mapping, so flat noisy regions are not blown up.
//!
//! ```
//! use glidepath_features::normalize::{Clahe, Normalize};
//! use image::GrayImage;
//!
//! // A dim image: grey levels 40..=56 only.
//! let img = GrayImage::from_fn(32, 32, |x, y| image::Luma([40 + ((x + y) % 17) as u8]));
//! let out = Normalize::Clahe(Clahe::default()).apply(&img);
//! let (lo, hi) = out.iter().fold((255, 0), |(l, h), &v| (l.min(v), h.max(v)));
//! assert!(hi - lo > 16 * 2, "contrast grew: {lo}..{hi}");
//! // The order of grey levels is kept (the mapping is monotone).
//! assert!(out.get_pixel(16, 0)[0] > out.get_pixel(0, 0)[0]);
//! ```

use image::GrayImage;

/// CLAHE options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clahe {
    /// Side of a tile, pixels of the image the SIFT runs on. A size in pixels rather
    /// than a fixed tile count keeps the equalisation's neighbourhood the same on a
    /// small reference crop and on a whole frame. Images are split into
    /// `ceil(width / tile_px) × ceil(height / tile_px)` equal tiles.
    pub tile_px: u32,
    /// Clip limit as a multiple of a tile's mean histogram bin (OpenCV's
    /// `clipLimit` meaning); it bounds the slope of each tile's mapping. 1 is no
    /// equalisation at all, large values are plain adaptive histogram equalisation.
    pub clip_limit: f32,
}

impl Default for Clahe {
    /// 64-pixel tiles (OpenCV's 8×8 grid on a 512-pixel image) and a clip limit of 3,
    /// within the customary 2–4; the measurements behind it are in `docs/features.md`.
    fn default() -> Self {
        Self {
            tile_px: 64,
            clip_limit: 3.0,
        }
    }
}

/// How a grey image is normalised before SIFT.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Normalize {
    /// Unchanged.
    #[default]
    None,
    /// Global linear stretch of the 1st..99th percentile to 0..255 (left alone when
    /// that range is under 8 levels).
    Stretch,
    /// Contrast-limited adaptive histogram equalisation.
    Clahe(Clahe),
}

impl Normalize {
    /// `img` normalised (a copy for [`Normalize::None`]).
    pub fn apply(&self, img: &GrayImage) -> GrayImage {
        let mut out = img.clone();
        self.apply_in_place(&mut out);
        out
    }

    /// Normalises `img` in place.
    pub fn apply_in_place(&self, img: &mut GrayImage) {
        let (w, h) = (img.width() as usize, img.height() as usize);
        self.apply_raw(img, w, h);
    }

    /// Normalises a row-major `w`×`h` grey buffer in place (a buffer whose length is
    /// not `w × h` is left alone).
    pub fn apply_raw(&self, data: &mut [u8], w: usize, h: usize) {
        if data.len() != w * h || data.is_empty() {
            return;
        }
        match self {
            Normalize::None => {}
            Normalize::Stretch => stretch_raw(data),
            Normalize::Clahe(c) => clahe_raw(data, w, h, c),
        }
    }
}

/// Stretches grey levels so that the 1st..99th percentile spans 0..255. A nearly flat
/// image (percentile range under 8 levels) is left alone.
///
/// ```
/// use glidepath_features::normalize::stretch_percentiles;
/// let mut img = image::GrayImage::from_fn(10, 10, |x, _| image::Luma([100 + x as u8]));
/// stretch_percentiles(&mut img);
/// assert_eq!(img.get_pixel(0, 0)[0], 0);
/// assert_eq!(img.get_pixel(9, 0)[0], 255);
/// ```
pub fn stretch_percentiles(img: &mut GrayImage) {
    stretch_raw(img);
}

fn stretch_raw(img: &mut [u8]) {
    let n = img.len();
    if n == 0 {
        return;
    }
    let mut hist = [0usize; 256];
    for &v in img.iter() {
        hist[v as usize] += 1;
    }
    let cut = n / 100;
    let (mut lo, mut acc) = (0usize, 0usize);
    for (i, &c) in hist.iter().enumerate() {
        acc += c;
        if acc > cut {
            lo = i;
            break;
        }
    }
    let (mut hi, mut acc) = (255usize, 0usize);
    for (i, &c) in hist.iter().enumerate().rev() {
        acc += c;
        if acc > cut {
            hi = i;
            break;
        }
    }
    if hi < lo + 8 {
        return;
    }
    let mut lut = [0u8; 256];
    for (i, l) in lut.iter_mut().enumerate() {
        let v = (i as f64 - lo as f64) * 255.0 / (hi - lo) as f64;
        *l = v.round().clamp(0.0, 255.0) as u8;
    }
    for v in img.iter_mut() {
        *v = lut[*v as usize];
    }
}

/// Tile boundaries along one axis: `n + 1` increasing offsets from 0 to `len`.
fn bounds(len: usize, n: usize) -> Vec<usize> {
    (0..=n).map(|k| k * len / n).collect()
}

/// For every pixel along one axis: the lower tile whose centre is at or before it,
/// the upper one, and the weight of the upper one (clamped outside the outer centres).
fn axis_weights(b: &[usize]) -> Vec<(u16, u16, f32)> {
    let n = b.len() - 1;
    let len = b[n];
    let centres: Vec<f32> = (0..n)
        .map(|k| (b[k] + b[k + 1]) as f32 * 0.5 - 0.5)
        .collect();
    let mut out = Vec::with_capacity(len);
    let mut k = 0usize;
    for p in 0..len {
        let x = p as f32;
        while k + 1 < n && centres[k + 1] <= x {
            k += 1;
        }
        if x <= centres[0] {
            out.push((0, 0, 0.0));
        } else if k + 1 >= n {
            out.push(((n - 1) as u16, (n - 1) as u16, 0.0));
        } else {
            let w = (x - centres[k]) / (centres[k + 1] - centres[k]);
            out.push((k as u16, (k + 1) as u16, w));
        }
    }
    out
}

/// One tile's mapping: its histogram clipped at `limit` counts, the excess spread
/// over all bins, and the cumulative histogram scaled to 0..255.
fn tile_lut(hist: &mut [u32; 256], area: u32, limit: u32) -> [u8; 256] {
    let mut excess = 0u32;
    for h in hist.iter_mut() {
        if *h > limit {
            excess += *h - limit;
            *h = limit;
        }
    }
    // Spread the excess evenly: bins 0..=i receive floor((i + 1) × excess / 256) in
    // all, so a remainder is spaced out over the whole range, not heaped at the start.
    let excess = excess as u64;
    for (i, h) in hist.iter_mut().enumerate() {
        let i = i as u64;
        *h += ((i + 1) * excess / 256 - i * excess / 256) as u32;
    }
    let mut lut = [0u8; 256];
    let mut acc = 0u64;
    let scale = 255.0 / area.max(1) as f64;
    for (l, &h) in lut.iter_mut().zip(hist.iter()) {
        acc += h as u64;
        *l = (acc as f64 * scale).round().min(255.0) as u8;
    }
    lut
}

/// Contrast-limited adaptive histogram equalisation of `img` (see [`Clahe`]).
///
/// Each tile's histogram is clipped at `max(1, clip_limit × area / 256)` counts, the
/// clipped counts are spread over all 256 bins, and the tile's mapping is its
/// cumulative histogram scaled to 0..255. Every pixel is mapped by the four nearest
/// tiles' mappings, weighted bilinearly by its distance to their centres (the nearest
/// tile's alone, or two, along the image border). Empty images are returned as is;
/// a `tile_px` of 0 is taken as 1 and a non-finite or sub-1 clip limit as 1.
///
/// ```
/// use glidepath_features::normalize::{clahe, Clahe};
/// // A flat image stays flat and keeps about its level (no structure to stretch;
/// // tiles of unequal area may differ by a rounding level).
/// let flat = image::GrayImage::from_pixel(40, 30, image::Luma([90]));
/// let out = clahe(&flat, &Clahe { tile_px: 16, clip_limit: 2.0 });
/// let (lo, hi) = out.iter().fold((255, 0), |(l, h), &v| (l.min(v), h.max(v)));
/// assert!(hi - lo <= 1 && (88..=94).contains(&lo), "{lo}..{hi}");
/// ```
pub fn clahe(img: &GrayImage, p: &Clahe) -> GrayImage {
    let mut out = img.clone();
    let (w, h) = (img.width() as usize, img.height() as usize);
    clahe_raw(&mut out, w, h, p);
    out
}

/// [`clahe`] on a row-major `w`×`h` buffer, in place (every tile's mapping is
/// computed before any pixel is changed).
fn clahe_raw(data: &mut [u8], w: usize, h: usize, p: &Clahe) {
    if w == 0 || h == 0 || data.len() != w * h {
        return;
    }
    let tile = p.tile_px.max(1) as usize;
    // At most u16::MAX tiles per axis (weights store tile indices as u16).
    let (nx, ny) = (
        w.div_ceil(tile).clamp(1, u16::MAX as usize),
        h.div_ceil(tile).clamp(1, u16::MAX as usize),
    );
    let (bx, by) = (bounds(w, nx), bounds(h, ny));
    let clip = if p.clip_limit.is_finite() {
        p.clip_limit.max(1.0)
    } else {
        1.0
    };
    let mut luts = vec![[0u8; 256]; nx * ny];
    for ty in 0..ny {
        for tx in 0..nx {
            let mut hist = [0u32; 256];
            for y in by[ty]..by[ty + 1] {
                for &v in &data[y * w + bx[tx]..y * w + bx[tx + 1]] {
                    hist[v as usize] += 1;
                }
            }
            let area = ((bx[tx + 1] - bx[tx]) * (by[ty + 1] - by[ty])) as u32;
            let limit = ((clip * area as f32 / 256.0) as u32).max(1);
            luts[ty * nx + tx] = tile_lut(&mut hist, area, limit);
        }
    }
    let (wx, wy) = (axis_weights(&bx), axis_weights(&by));
    for (y, &(t0, t1, fy)) in wy.iter().enumerate() {
        let (r0, r1) = (t0 as usize * nx, t1 as usize * nx);
        let row = &mut data[y * w..(y + 1) * w];
        for (d, &(c0, c1, fx)) in row.iter_mut().zip(&wx) {
            let v = *d as usize;
            let (c0, c1) = (c0 as usize, c1 as usize);
            let top = luts[r0 + c0][v] as f32 * (1.0 - fx) + luts[r0 + c1][v] as f32 * fx;
            let bot = luts[r1 + c0][v] as f32 * (1.0 - fx) + luts[r1 + c1][v] as f32 * fx;
            *d = (top * (1.0 - fy) + bot * fy + 0.5) as u8;
        }
    }
}

/// Index `i` reflected into `0..n` about the edge pixels (`dcb|abcd|cba`, OpenCV's
/// default border).
fn reflect101(i: isize, n: usize) -> usize {
    if n == 1 {
        return 0;
    }
    let period = 2 * (n as isize - 1);
    let m = i.rem_euclid(period);
    (if m < n as isize { m } else { period - m }) as usize
}

/// Separable Gaussian blur of a row-major `w`×`h` grey buffer in place: kernel radius
/// `ceil(3σ)`, mirrored borders, rounded to the nearest level. A σ that is not
/// positive and finite, or a buffer whose length is not `w × h`, leaves it alone.
///
/// ```
/// use glidepath_features::normalize::gaussian_blur_raw;
/// // A one-pixel-wide bright line (a rain streak, say) is spread and dimmed.
/// let mut img = vec![0u8; 9 * 9];
/// for y in 0..9 { img[y * 9 + 4] = 200; }
/// gaussian_blur_raw(&mut img, 9, 9, 1.0);
/// assert!(img[4 * 9 + 4] < 100 && img[4 * 9 + 3] > 40 && img[4 * 9 + 3] == img[4 * 9 + 5]);
/// ```
pub fn gaussian_blur_raw(data: &mut [u8], w: usize, h: usize, sigma: f32) {
    if !(sigma.is_finite() && sigma > 0.0) || w == 0 || h == 0 || data.len() != w * h {
        return;
    }
    let r = (3.0 * sigma).ceil() as isize;
    let mut k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let sum: f32 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    let mut tmp = vec![0f32; w * h];
    for y in 0..h {
        let row = &data[y * w..(y + 1) * w];
        for x in 0..w {
            let mut acc = 0f32;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * row[reflect101(x as isize + j as isize - r, w)] as f32;
            }
            tmp[y * w + x] = acc;
        }
    }
    let mut col = vec![0f32; h];
    for x in 0..w {
        for (y, c) in col.iter_mut().enumerate() {
            *c = tmp[y * w + x];
        }
        for y in 0..h {
            let mut acc = 0f32;
            for (j, kv) in k.iter().enumerate() {
                acc += kv * col[reflect101(y as isize + j as isize - r, h)];
            }
            data[y * w + x] = (acc + 0.5).clamp(0.0, 255.0) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(img: &GrayImage) -> (u8, u8) {
        img.iter().fold((255, 0), |(l, h), &v| (l.min(v), h.max(v)))
    }

    #[test]
    fn one_tile_without_clipping_is_histogram_equalisation() {
        // 4 grey levels, 16 pixels each: the cdf steps by a quarter.
        let img = GrayImage::from_fn(8, 8, |x, _| image::Luma([10 + 10 * (x / 2) as u8]));
        let out = clahe(
            &img,
            &Clahe {
                tile_px: 8,
                clip_limit: 1000.0,
            },
        );
        for x in 0..8 {
            let want = [64u8, 128, 191, 255][(x / 2) as usize];
            assert_eq!(out.get_pixel(x, 3)[0], want, "x {x}");
        }
    }

    #[test]
    fn clip_limit_one_is_nearly_the_identity_ramp() {
        // With every bin clipped to the mean, the mapping is the uniform cdf: v -> ~v.
        let img = GrayImage::from_fn(64, 64, |x, y| image::Luma([((x * 4 + y) % 256) as u8]));
        let out = clahe(
            &img,
            &Clahe {
                tile_px: 64,
                clip_limit: 1.0,
            },
        );
        for (a, b) in img.iter().zip(out.iter()) {
            assert!((*a as i32 - *b as i32).abs() <= 2, "{a} -> {b}");
        }
    }

    #[test]
    fn a_dark_low_contrast_image_gains_contrast_but_clipping_bounds_it() {
        let img = GrayImage::from_fn(128, 96, |x, y| {
            image::Luma([20 + ((x / 3 + y / 5) % 6) as u8])
        });
        let (lo0, hi0) = range(&img);
        let mild = clahe(
            &img,
            &Clahe {
                tile_px: 32,
                clip_limit: 2.0,
            },
        );
        let strong = clahe(
            &img,
            &Clahe {
                tile_px: 32,
                clip_limit: 40.0,
            },
        );
        let (lo1, hi1) = range(&mild);
        let (lo2, hi2) = range(&strong);
        assert!(hi1 - lo1 > 2 * (hi0 - lo0), "{lo1}..{hi1}");
        assert!(hi2 - lo2 > hi1 - lo1, "{lo2}..{hi2} vs {lo1}..{hi1}");
        // The slope of a tile's map is at most clip_limit (+ the spread excess): 6 levels
        // in, at most about 2 × 6 out plus rounding.
        assert!(hi1 - lo1 <= 2 * 6 + 2 * 6 + 4, "{lo1}..{hi1}");
    }

    #[test]
    fn mapping_is_continuous_across_tile_borders() {
        // A horizontal ramp whose left half is dark, right half bright: bilinear
        // interpolation keeps neighbouring outputs close (no blocky tile seams).
        let img = GrayImage::from_fn(256, 64, |x, y| {
            let base = if x < 128 { 30 } else { 150 };
            image::Luma([(base + (x % 32) / 4 + (y % 8)) as u8])
        });
        let out = clahe(&img, &Clahe::default());
        let mut worst = 0;
        for y in 0..64 {
            for x in 1..256 {
                if x == 128 {
                    continue;
                }
                let d = (out.get_pixel(x, y)[0] as i32 - out.get_pixel(x - 1, y)[0] as i32).abs();
                let d0 = (img.get_pixel(x, y)[0] as i32 - img.get_pixel(x - 1, y)[0] as i32).abs();
                if d0 <= 1 {
                    worst = worst.max(d);
                }
            }
        }
        assert!(worst <= 24, "seam jump {worst}");
    }

    #[test]
    fn monotone_in_the_input_within_a_tile() {
        let img = GrayImage::from_fn(64, 64, |x, y| image::Luma([((x + 3 * y) % 200) as u8]));
        let out = clahe(&img, &Clahe::default());
        // Same position, brighter input: pixels with equal weights share one map.
        let mut pairs: Vec<(u8, u8)> = img.iter().zip(out.iter()).map(|(a, b)| (*a, *b)).collect();
        pairs.sort_unstable();
        assert!(pairs.windows(2).all(|p| p[0].1 <= p[1].1));
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let empty = GrayImage::new(0, 0);
        assert_eq!(clahe(&empty, &Clahe::default()).dimensions(), (0, 0));
        let one = GrayImage::from_pixel(1, 1, image::Luma([7]));
        let p = Clahe {
            tile_px: 0,
            clip_limit: f32::NAN,
        };
        assert_eq!(clahe(&one, &p).dimensions(), (1, 1));
        let thin = GrayImage::from_fn(300, 2, |x, _| image::Luma([x as u8]));
        assert_eq!(clahe(&thin, &Clahe::default()).dimensions(), (300, 2));
    }

    #[test]
    fn stretch_leaves_flat_images_and_maps_percentiles() {
        let mut flat = GrayImage::from_pixel(20, 20, image::Luma([77]));
        stretch_percentiles(&mut flat);
        assert!(flat.iter().all(|&v| v == 77));
        let mut ramp = GrayImage::from_fn(100, 1, |x, _| image::Luma([50 + x as u8]));
        stretch_percentiles(&mut ramp);
        // More than 1 % (one pixel) lies below 51 and above 148: 51..=148 -> 0..=255.
        assert_eq!(ramp.get_pixel(1, 0)[0], 0);
        assert_eq!(ramp.get_pixel(98, 0)[0], 255);
        assert_eq!(ramp.get_pixel(50, 0)[0], 129);
    }

    #[test]
    fn blur_keeps_flat_images_and_the_mean_and_smooths_lines() {
        let mut flat = vec![123u8; 20 * 10];
        gaussian_blur_raw(&mut flat, 20, 10, 1.5);
        assert!(flat.iter().all(|&v| v == 123));
        // A vertical line: the blurred column sum is kept (mirrored borders lose nothing
        // this far from them) and the peak drops.
        let mut img = vec![0u8; 31 * 31];
        for y in 0..31 {
            img[y * 31 + 15] = 255;
        }
        gaussian_blur_raw(&mut img, 31, 31, 1.0);
        let row: u32 = img[15 * 31..16 * 31].iter().map(|&v| v as u32).sum();
        assert!((row as i32 - 255).abs() <= 4, "row sum {row}");
        assert!(img[15 * 31 + 15] < 120, "peak {}", img[15 * 31 + 15]);
        // Tiny images and bad σ are harmless.
        let mut one = vec![9u8];
        gaussian_blur_raw(&mut one, 1, 1, 2.0);
        assert_eq!(one, vec![9]);
        let mut two = vec![0u8, 100];
        gaussian_blur_raw(&mut two, 2, 1, f32::NAN);
        assert_eq!(two, vec![0, 100]);
    }

    #[test]
    fn none_is_the_identity() {
        let img = GrayImage::from_fn(9, 7, |x, y| image::Luma([(x * y) as u8]));
        assert_eq!(Normalize::None.apply(&img), img);
        assert_ne!(Normalize::Clahe(Clahe::default()).apply(&img), img);
    }
}
