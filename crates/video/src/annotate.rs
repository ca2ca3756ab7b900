//! Drawing the monitor's state onto a frame, as in the seed paper's Fig. 6.

use glidepath_io::{Decision, Source};
use image::{Rgb, RgbImage};

use crate::font::{draw_text, text_height, text_width};

/// What to draw on one frame. Pixel coordinates are in the frame's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Runway polygon: near-left, far-left, far-right, near-right; drawn in yellow.
    pub corners: Option<[[f64; 2]; 4]>,
    /// Runway box `[x0, y0, x1, y1]`; drawn in cyan.
    pub bbox: Option<[f64; 4]>,
    /// The static point (where the aircraft flies towards); a magenta cross.
    pub static_point: Option<[f64; 2]>,
    /// The flight-path (velocity vector) point, if known; an orange circle.
    pub flight_path_point: Option<[f64; 2]>,
    /// Where the box came from.
    pub source: Source,
    /// The static-point counter.
    pub counter: i64,
    /// The decision, shown as a banner: LAND green, ABORT red, STANDBY grey.
    pub decision: Decision,
    /// Distance to the landing point, metres, if known.
    pub distance_m: Option<f64>,
    /// Extra lines of text (upper-cased; characters outside the font show as `?`).
    pub text: Vec<String>,
}

impl Default for Overlay {
    fn default() -> Self {
        Overlay {
            corners: None,
            bbox: None,
            static_point: None,
            flight_path_point: None,
            source: Source::None,
            counter: 0,
            decision: Decision::Standby,
            distance_m: None,
            text: Vec::new(),
        }
    }
}

/// Colour of the runway polygon.
pub const POLYGON_COLOUR: Rgb<u8> = Rgb([255, 215, 0]);
/// Colour of the runway box.
pub const BOX_COLOUR: Rgb<u8> = Rgb([0, 200, 255]);
/// Colour of the static-point cross.
pub const STATIC_POINT_COLOUR: Rgb<u8> = Rgb([255, 0, 255]);
/// Colour of the flight-path point circle.
pub const FLIGHT_PATH_COLOUR: Rgb<u8> = Rgb([255, 128, 0]);
/// Banner colour for LAND.
pub const LAND_COLOUR: Rgb<u8> = Rgb([0, 160, 0]);
/// Banner colour for ABORT.
pub const ABORT_COLOUR: Rgb<u8> = Rgb([200, 0, 0]);
/// Banner colour for STANDBY.
pub const STANDBY_COLOUR: Rgb<u8> = Rgb([110, 110, 110]);

/// The banner colour of a decision.
pub fn decision_colour(d: Decision) -> Rgb<u8> {
    match d {
        Decision::Land => LAND_COLOUR,
        Decision::Abort => ABORT_COLOUR,
        Decision::Standby => STANDBY_COLOUR,
    }
}

/// Height of the decision banner drawn on an image `height` pixels tall.
pub fn banner_height(height: u32) -> u32 {
    let scale = text_scale(height);
    text_height(2 * scale) + 2 * (2 * scale)
}

fn text_scale(height: u32) -> u32 {
    (height / 240).max(1)
}

fn line_width(height: u32) -> i64 {
    i64::from((height / 360).max(1)) + 1
}

/// Draws `overlay` onto `image` in place. Shapes partly or wholly outside the
/// image are clipped; non-finite coordinates are skipped.
///
/// Layout: a full-width banner on top (LAND green, ABORT red, STANDBY grey)
/// with the decision; the runway polygon (yellow) and box (cyan); the static
/// point (magenta cross) and flight-path point (orange circle); at the bottom
/// left a dark strip with source, counter, distance and any extra text.
pub fn draw_overlay(image: &mut RgbImage, overlay: &Overlay) {
    let (w, h) = image.dimensions();
    if w == 0 || h == 0 {
        return;
    }
    let lw = line_width(h);
    let scale = text_scale(h);
    if let Some(b) = overlay.bbox {
        let pts = [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]];
        draw_polyline(image, &pts, true, lw, BOX_COLOUR);
    }
    if let Some(c) = overlay.corners {
        draw_polyline(image, &c, true, lw, POLYGON_COLOUR);
    }
    let arm = f64::from(6 * scale + 4);
    if let Some(p) = overlay.static_point {
        draw_line(
            image,
            [p[0] - arm, p[1]],
            [p[0] + arm, p[1]],
            lw,
            STATIC_POINT_COLOUR,
        );
        draw_line(
            image,
            [p[0], p[1] - arm],
            [p[0], p[1] + arm],
            lw,
            STATIC_POINT_COLOUR,
        );
    }
    if let Some(p) = overlay.flight_path_point {
        draw_circle(image, p, arm, lw, FLIGHT_PATH_COLOUR);
    }

    // Banner.
    let bh = banner_height(h).min(h);
    fill_rect(
        image,
        0,
        0,
        i64::from(w),
        i64::from(bh),
        decision_colour(overlay.decision),
        1.0,
    );
    let label = match overlay.decision {
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
        Decision::Standby => "STANDBY",
    };
    let tw = text_width(label, 2 * scale);
    draw_text(
        image,
        (i64::from(w) - i64::from(tw)) / 2,
        i64::from(2 * scale),
        label,
        2 * scale,
        Rgb([255, 255, 255]),
    );

    // Status lines at the bottom left.
    let source = match overlay.source {
        Source::Detect => "DETECT",
        Source::Track => "TRACK",
        Source::None => "NONE",
    };
    let dist = match overlay.distance_m {
        Some(d) if d.is_finite() && d >= 0.0 => format!("{d:.0} M"),
        _ => "-".to_string(),
    };
    let mut lines = vec![format!(
        "SRC {source}  CNT {}  DIST {dist}",
        overlay.counter
    )];
    lines.extend(overlay.text.iter().map(|t| t.to_uppercase()));
    let line_h = i64::from(text_height(scale) + 2 * scale);
    let pad = i64::from(2 * scale);
    let strip_h = line_h * lines.len() as i64 + pad;
    let strip_w = lines
        .iter()
        .map(|l| i64::from(text_width(l, scale)))
        .max()
        .unwrap_or(0)
        + 2 * pad;
    let y0 = i64::from(h) - strip_h;
    fill_rect(image, 0, y0, strip_w, strip_h, Rgb([0, 0, 0]), 0.6);
    for (i, l) in lines.iter().enumerate() {
        draw_text(
            image,
            pad,
            y0 + pad + i as i64 * line_h,
            l,
            scale,
            Rgb([255, 255, 255]),
        );
    }
}

/// Blends `colour` over the rectangle at `(x, y)` of size `w`×`h` with opacity `alpha` (0–1).
fn fill_rect(img: &mut RgbImage, x: i64, y: i64, w: i64, h: i64, colour: Rgb<u8>, alpha: f32) {
    let (iw, ih) = (i64::from(img.width()), i64::from(img.height()));
    let a = alpha.clamp(0.0, 1.0);
    for py in y.max(0)..y.saturating_add(h).min(ih) {
        for px in x.max(0)..x.saturating_add(w).min(iw) {
            let p = img.get_pixel_mut(px as u32, py as u32);
            for c in 0..3 {
                p.0[c] = (f32::from(p.0[c]) * (1.0 - a) + f32::from(colour.0[c]) * a).round() as u8;
            }
        }
    }
}

/// Largest coordinate magnitude drawn; beyond it a shape is skipped (guards the line walk).
const MAX_COORD: f64 = 1.0e6;

fn draw_polyline(img: &mut RgbImage, pts: &[[f64; 2]], closed: bool, width: i64, colour: Rgb<u8>) {
    if pts.len() < 2 {
        return;
    }
    let n = pts.len();
    let segments = if closed { n } else { n - 1 };
    for i in 0..segments {
        draw_line(img, pts[i], pts[(i + 1) % n], width, colour);
    }
}

/// Draws a line of `width` pixels from `a` to `b`, clipped to the image.
fn draw_line(img: &mut RgbImage, a: [f64; 2], b: [f64; 2], width: i64, colour: Rgb<u8>) {
    let ok = |p: [f64; 2]| p.iter().all(|v| v.is_finite() && v.abs() < MAX_COORD);
    if !ok(a) || !ok(b) {
        return;
    }
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    // Clip the segment to the image (Liang–Barsky) so long off-screen lines cost nothing.
    let Some((a, b)) = clip_segment(
        a,
        b,
        -(width as f64),
        w + width as f64,
        -(width as f64),
        h + width as f64,
    ) else {
        return;
    };
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let steps = dx.abs().max(dy.abs()).ceil().max(1.0) as i64;
    let r0 = -(width - 1) / 2;
    let r1 = r0 + width;
    for s in 0..=steps {
        let t = s as f64 / steps as f64;
        let x = (a[0] + t * dx).round() as i64;
        let y = (a[1] + t * dy).round() as i64;
        for oy in r0..r1 {
            for ox in r0..r1 {
                put(img, x + ox, y + oy, colour);
            }
        }
    }
}

fn clip_segment(
    a: [f64; 2],
    b: [f64; 2],
    xmin: f64,
    xmax: f64,
    ymin: f64,
    ymax: f64,
) -> Option<([f64; 2], [f64; 2])> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let mut t0: f64 = 0.0;
    let mut t1: f64 = 1.0;
    for (p, q) in [
        (-dx, a[0] - xmin),
        (dx, xmax - a[0]),
        (-dy, a[1] - ymin),
        (dy, ymax - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    Some((
        [a[0] + t0 * dx, a[1] + t0 * dy],
        [a[0] + t1 * dx, a[1] + t1 * dy],
    ))
}

fn draw_circle(img: &mut RgbImage, c: [f64; 2], r: f64, width: i64, colour: Rgb<u8>) {
    if !(c[0].is_finite() && c[1].is_finite()) || c[0].abs() > MAX_COORD || c[1].abs() > MAX_COORD {
        return;
    }
    let steps = ((2.0 * std::f64::consts::PI * r).ceil() as usize).max(8);
    let mut prev = [c[0] + r, c[1]];
    for i in 1..=steps {
        let a = i as f64 / steps as f64 * 2.0 * std::f64::consts::PI;
        let p = [c[0] + r * a.cos(), c[1] + r * a.sin()];
        draw_line(img, prev, p, width, colour);
        prev = p;
    }
}

fn put(img: &mut RgbImage, x: i64, y: i64, colour: Rgb<u8>) {
    if x >= 0 && y >= 0 && x < i64::from(img.width()) && y < i64::from(img.height()) {
        img.put_pixel(x as u32, y as u32, colour);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn overlay() -> Overlay {
        Overlay {
            corners: Some([
                [100.0, 200.0],
                [140.0, 120.0],
                [180.0, 120.0],
                [220.0, 200.0],
            ]),
            bbox: Some([90.0, 110.0, 230.0, 210.0]),
            static_point: Some([160.0, 160.0]),
            flight_path_point: Some([60.0, 150.0]),
            source: Source::Detect,
            counter: 7,
            decision: Decision::Land,
            distance_m: Some(850.0),
            text: vec!["ref 2 inliers 40".into()],
        }
    }

    #[test]
    fn draws_expected_colours_at_expected_places() {
        let mut img = RgbImage::new(320, 240);
        draw_overlay(&mut img, &overlay());
        // Polygon: near edge (y = 200) midpoint and a slanted edge midpoint.
        assert_eq!(*img.get_pixel(160, 200), POLYGON_COLOUR);
        assert_eq!(*img.get_pixel(120, 160), POLYGON_COLOUR);
        // Box: top edge and right edge.
        assert_eq!(*img.get_pixel(200, 110), BOX_COLOUR);
        assert_eq!(*img.get_pixel(230, 150), BOX_COLOUR);
        // Static point cross: centre and arm.
        assert_eq!(*img.get_pixel(160, 160), STATIC_POINT_COLOUR);
        assert_eq!(*img.get_pixel(166, 160), STATIC_POINT_COLOUR);
        // Flight-path circle: radius 10 at scale 1; the right-most point, not the centre.
        assert_eq!(*img.get_pixel(70, 150), FLIGHT_PATH_COLOUR);
        assert_eq!(*img.get_pixel(60, 150), Rgb([0, 0, 0]));
        // Banner: left end of the top row is the decision colour.
        assert_eq!(*img.get_pixel(2, 1), LAND_COLOUR);
        // Inside the polygon, away from lines: untouched.
        assert_eq!(*img.get_pixel(150, 185), Rgb([0, 0, 0]));
        // Bottom strip has white text somewhere in the bottom left.
        let white = (0..200)
            .flat_map(|x| (200..240).map(move |y| (x, y)))
            .filter(|&(x, y)| img.get_pixel(x, y).0 == [255, 255, 255])
            .count();
        assert!(white > 50, "{white}");
    }

    #[test]
    fn banner_colour_follows_the_decision() {
        for (d, c) in [
            (Decision::Land, LAND_COLOUR),
            (Decision::Abort, ABORT_COLOUR),
            (Decision::Standby, STANDBY_COLOUR),
        ] {
            let mut img = RgbImage::new(64, 48);
            let o = Overlay {
                decision: d,
                ..Overlay::default()
            };
            draw_overlay(&mut img, &o);
            assert_eq!(*img.get_pixel(0, 0), c);
            assert_eq!(*img.get_pixel(63, banner_height(48) - 1), c);
            assert_ne!(*img.get_pixel(63, banner_height(48)), c);
        }
    }

    #[test]
    fn hostile_coordinates_do_not_panic() {
        let mut img = RgbImage::new(50, 40);
        let o = Overlay {
            corners: Some([[f64::NAN, 0.0], [1e300, -1e300], [-5.0, -5.0], [1e5, 3e4]]),
            bbox: Some([-1e9, -1e9, 1e9, 1e9]),
            static_point: Some([f64::INFINITY, 3.0]),
            flight_path_point: Some([-100.0, 20.0]),
            distance_m: Some(f64::NAN),
            ..Overlay::default()
        };
        draw_overlay(&mut img, &o);
        draw_overlay(&mut RgbImage::new(0, 0), &o);
        draw_overlay(&mut RgbImage::new(1, 1), &o);
    }
}
