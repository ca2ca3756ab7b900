//! Pictures of matches: the two images side by side, each match a line from its
//! keypoint in the first image to its keypoint in the second (inliers green, outliers
//! red), and, given a homography, the first image's outline mapped into the second
//! (blue), like Fig. 5 of the seed paper.

use image::{GrayImage, Rgb, RgbImage};

use crate::{homography::project, KeyPoint, Match};

/// Colour of inlier matches.
pub const INLIER: Rgb<u8> = Rgb([40, 220, 40]);
/// Colour of outlier matches.
pub const OUTLIER: Rgb<u8> = Rgb([230, 40, 40]);
/// Colour of the mapped outline.
pub const OUTLINE: Rgb<u8> = Rgb([60, 120, 255]);

fn put(img: &mut RgbImage, x: i64, y: i64, c: Rgb<u8>) {
    if x >= 0
        && y >= 0
        && (x as u64) < u64::from(img.width())
        && (y as u64) < u64::from(img.height())
    {
        img.put_pixel(x as u32, y as u32, c);
    }
}

/// Draws a line (Bresenham), clipped to the image; far-off endpoints are skipped.
pub fn line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], c: Rgb<u8>) {
    let lim = 1e5;
    if !a.iter().chain(&b).all(|v| v.is_finite() && v.abs() < lim) {
        return;
    }
    let (mut x0, mut y0) = (a[0].round() as i64, a[1].round() as i64);
    let (x1, y1) = (b[0].round() as i64, b[1].round() as i64);
    let dx = (x1 - x0).abs();
    let dy = -(y1 - y0).abs();
    let sx = if x0 < x1 { 1 } else { -1 };
    let sy = if y0 < y1 { 1 } else { -1 };
    let mut err = dx + dy;
    loop {
        put(img, x0, y0, c);
        if x0 == x1 && y0 == y1 {
            break;
        }
        let e2 = 2 * err;
        if e2 >= dy {
            err += dy;
            x0 += sx;
        }
        if e2 <= dx {
            err += dx;
            y0 += sy;
        }
    }
}

/// A small circle of radius `r`.
pub fn circle(img: &mut RgbImage, p: [f64; 2], r: f64, c: Rgb<u8>) {
    if !(p[0].is_finite() && p[1].is_finite() && r.is_finite()) {
        return;
    }
    let steps = ((r * 8.0).ceil() as usize).clamp(8, 256);
    for i in 0..steps {
        let t = i as f64 / steps as f64 * std::f64::consts::TAU;
        put(
            img,
            (p[0] + r * t.cos()).round() as i64,
            (p[1] + r * t.sin()).round() as i64,
            c,
        );
    }
}

/// The side-by-side picture of `matches` between `a` (left) and `b` (right).
/// `inliers[i]` colours match `i`; without a mask all matches are drawn as inliers.
/// With `h` (mapping `a` to `b`), `a`'s border is drawn mapped into `b`.
pub fn draw_matches(
    a: &GrayImage,
    kp_a: &[KeyPoint],
    b: &GrayImage,
    kp_b: &[KeyPoint],
    matches: &[Match],
    inliers: Option<&[bool]>,
    h: Option<&[[f64; 3]; 3]>,
) -> RgbImage {
    let (wa, ha) = a.dimensions();
    let (wb, hb) = b.dimensions();
    let mut out = RgbImage::new(wa + wb, ha.max(hb));
    for (x, y, p) in a.enumerate_pixels() {
        let v = p.0[0] / 2 + 64;
        out.put_pixel(x, y, Rgb([v, v, v]));
    }
    for (x, y, p) in b.enumerate_pixels() {
        let v = p.0[0] / 2 + 64;
        out.put_pixel(x + wa, y, Rgb([v, v, v]));
    }
    let off = f64::from(wa);
    // Outliers first so that inliers stay visible on top.
    for pass in [false, true] {
        for (i, m) in matches.iter().enumerate() {
            let inl = inliers.is_none_or(|v| v.get(i).copied().unwrap_or(false));
            if inl != pass {
                continue;
            }
            let (Some(p), Some(q)) = (kp_a.get(m.query), kp_b.get(m.train)) else {
                continue;
            };
            let c = if inl { INLIER } else { OUTLIER };
            let pa = [f64::from(p.x), f64::from(p.y)];
            let pb = [f64::from(q.x) + off, f64::from(q.y)];
            line(&mut out, pa, pb, c);
            circle(&mut out, pa, 3.0, c);
            circle(&mut out, pb, 3.0, c);
        }
    }
    if let Some(h) = h {
        let (w, hh) = (f64::from(wa), f64::from(ha));
        let corners = [[0.0, 0.0], [w, 0.0], [w, hh], [0.0, hh]];
        let mapped: Vec<Option<[f64; 2]>> = corners.iter().map(|&c| project(h, c)).collect();
        for i in 0..4 {
            if let (Some(p), Some(q)) = (mapped[i], mapped[(i + 1) % 4]) {
                for d in [-1.0, 0.0, 1.0] {
                    line(
                        &mut out,
                        [p[0] + off + d, p[1]],
                        [q[0] + off + d, q[1]],
                        OUTLINE,
                    );
                }
            }
        }
    }
    out
}
