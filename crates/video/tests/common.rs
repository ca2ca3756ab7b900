//! Helpers shared by the integration tests.
#![allow(clippy::unwrap_used, clippy::expect_used, dead_code)]

use image::{Rgb, RgbImage};

/// A textured synthetic frame: smooth gradients, a checker pattern, a moving
/// bright quadrilateral ("runway") and mild deterministic noise.
pub fn textured_frame(w: u32, h: u32, k: u32) -> RgbImage {
    let mut img = RgbImage::new(w, h);
    let mut seed: u32 = 0x9e37_79b9 ^ k.wrapping_mul(2_654_435_761);
    let shift = k as f32 * 2.0;
    for y in 0..h {
        for x in 0..w {
            seed ^= seed << 13;
            seed ^= seed >> 17;
            seed ^= seed << 5;
            let n = (seed % 9) as f32 - 4.0;
            let fx = x as f32 + shift;
            let checker = if ((fx as u32 / 16) + (y / 16)) % 2 == 0 {
                30.0
            } else {
                0.0
            };
            let r = 60.0 + 100.0 * (fx / w as f32) + checker + n;
            let g = 80.0 + 90.0 * (y as f32 / h as f32) + 0.5 * checker + n;
            let b = 120.0 + 60.0 * ((fx * 0.05).sin() * (y as f32 * 0.07).cos()) + n;
            img.put_pixel(
                x,
                y,
                Rgb([
                    r.clamp(0.0, 255.0) as u8,
                    g.clamp(0.0, 255.0) as u8,
                    b.clamp(0.0, 255.0) as u8,
                ]),
            );
        }
    }
    // A bright trapezoid moving down, like a runway growing on approach.
    let cx = w as f32 / 2.0;
    let top = h as f32 * 0.45 + k as f32;
    let bot = (h as f32 * 0.8 + 2.0 * k as f32).min(h as f32 - 1.0);
    for y in top as u32..bot as u32 {
        let t = (y as f32 - top) / (bot - top).max(1.0);
        let half = 6.0 + 40.0 * t;
        for x in (cx - half).max(0.0) as u32..(cx + half).min(w as f32 - 1.0) as u32 {
            img.put_pixel(x, y, Rgb([210, 210, 205]));
        }
    }
    img
}

/// Peak signal-to-noise ratio over all channels, dB.
pub fn psnr(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let mse: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&p, &q)| {
            let d = f64::from(p) - f64::from(q);
            d * d
        })
        .sum::<f64>()
        / a.as_raw().len() as f64;
    if mse == 0.0 {
        return f64::INFINITY;
    }
    10.0 * (255.0 * 255.0 / mse).log10()
}

/// Mean absolute difference over all channels, grey levels.
pub fn mean_abs_diff(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    a.as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&p, &q)| (f64::from(p) - f64::from(q)).abs())
        .sum::<f64>()
        / a.as_raw().len() as f64
}

/// A fresh temporary directory under the target directory.
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let base = std::env::temp_dir().join(format!("glidepath-video-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    std::fs::create_dir_all(&base).unwrap();
    base
}
