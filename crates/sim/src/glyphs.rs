//! Runway designator digits in the style of ICAO Annex 14 (Vol. I, fig. 5-3):
//! 9 m tall, 3 m wide (the "1" narrower), drawn with a constant stroke of
//! straight bars and round bowls, as painted on real runways (not
//! seven-segment shapes).
//!
//! Each glyph is a set of stroke centre lines (segments and circular arcs)
//! inside a 3 m × 9 m box; a point is painted when it lies within half the
//! stroke width of a centre line.

/// Glyph box width, metres.
pub(crate) const GLYPH_W: f32 = 3.0;
/// Glyph box height, metres.
pub(crate) const GLYPH_H: f32 = 9.0;
/// Stroke width, metres.
pub(crate) const STROKE: f32 = 0.8;

const HS: f32 = STROKE / 2.0;
const X0: f32 = HS;
const X1: f32 = GLYPH_W - HS;
const Y0: f32 = HS;
const Y1: f32 = GLYPH_H - HS;
const XC: f32 = GLYPH_W / 2.0;
/// Radius of the round bowls' centre lines.
const R: f32 = (X1 - X0) / 2.0;

#[derive(Debug, Clone, Copy)]
enum Stroke {
    /// From `(a, b)` to `(c, d)`.
    Seg(f32, f32, f32, f32),
    /// Centre `(a, b)`, radius, from angle `a0` to `a1` degrees (counter-clockwise, `a0 < a1`).
    Arc(f32, f32, f32, f32, f32),
}

use Stroke::{Arc, Seg};

fn strokes(d: u32) -> &'static [Stroke] {
    // centre lines; y up, x to the right as seen from the approach
    const ZERO: &[Stroke] = &[
        Seg(X0, 1.6, X0, 7.4),
        Seg(X1, 1.6, X1, 7.4),
        Arc(XC, 7.4, R, 0.0, 180.0),
        Arc(XC, 1.6, R, 180.0, 360.0),
    ];
    const ONE: &[Stroke] = &[Seg(1.9, Y0, 1.9, Y1), Seg(1.9, Y1, 0.7, 7.7)];
    const TWO: &[Stroke] = &[
        Arc(XC, 7.4, R, -40.0, 180.0),
        Seg(X0, 7.4, X0, 6.9),
        Seg(2.34, 6.69, X0, Y0 + 0.2),
        Seg(X0, Y0, X1, Y0),
    ];
    const THREE: &[Stroke] = &[
        Seg(X0, Y1, X1, Y1),
        Seg(X1, Y1, 1.1, 5.4),
        Seg(1.1, 5.4, XC, 5.4),
        Arc(XC, 4.3, R, 0.0, 90.0),
        Seg(X1, 4.3, X1, 1.6),
        Arc(XC, 1.6, R, 180.0, 360.0),
        Seg(X0, 1.6, X0, 2.1),
    ];
    const FOUR: &[Stroke] = &[
        Seg(2.1, Y0, 2.1, Y1),
        Seg(2.1, Y1, X0, 3.0),
        Seg(X0, 3.0, X1, 3.0),
    ];
    const FIVE: &[Stroke] = &[
        Seg(X1, Y1, X0, Y1),
        Seg(X0, Y1, X0, 5.4),
        Seg(X0, 5.4, XC, 5.4),
        Arc(XC, 4.3, R, 0.0, 90.0),
        Seg(X1, 4.3, X1, 1.6),
        Arc(XC, 1.6, R, 180.0, 360.0),
        Seg(X0, 1.6, X0, 2.1),
    ];
    const SIX: &[Stroke] = &[
        Arc(XC, 7.4, R, 0.0, 180.0),
        Seg(X1, 7.4, X1, 6.9),
        Seg(X0, 7.4, X0, 1.6),
        Arc(XC, 1.6, R, 180.0, 360.0),
        Seg(X1, 1.6, X1, 3.6),
        Arc(XC, 3.6, R, 0.0, 180.0),
    ];
    const SEVEN: &[Stroke] = &[
        Seg(X0, Y1, X1, Y1),
        Seg(X0, Y1, X0, 7.9),
        Seg(X1, Y1, 1.1, Y0),
    ];
    const EIGHT: &[Stroke] = &[
        // upper loop, a little narrower
        Seg(0.55, 5.95, 0.55, 7.65),
        Seg(2.45, 5.95, 2.45, 7.65),
        Arc(XC, 7.65, 0.95, 0.0, 180.0),
        Arc(XC, 5.95, 0.95, 180.0, 360.0),
        // lower loop
        Seg(X0, 1.6, X0, 3.7),
        Seg(X1, 1.6, X1, 3.7),
        Arc(XC, 3.7, R, 0.0, 180.0),
        Arc(XC, 1.6, R, 180.0, 360.0),
    ];
    match d % 10 {
        0 => ZERO,
        1 => ONE,
        2 => TWO,
        3 => THREE,
        4 => FOUR,
        5 => FIVE,
        6 | 9 => SIX,
        7 => SEVEN,
        _ => EIGHT,
    }
}

#[inline]
fn dist_seg(px: f32, py: f32, ax: f32, ay: f32, bx: f32, by: f32) -> f32 {
    let (dx, dy) = (bx - ax, by - ay);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((px - ax) * dx + (py - ay) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (qx, qy) = (ax + t * dx - px, ay + t * dy - py);
    (qx * qx + qy * qy).sqrt()
}

#[inline]
fn dist_arc(px: f32, py: f32, cx: f32, cy: f32, r: f32, a0: f32, a1: f32) -> f32 {
    let (dx, dy) = (px - cx, py - cy);
    let mut ang = dy.atan2(dx).to_degrees();
    while ang < a0 {
        ang += 360.0;
    }
    if ang <= a1 {
        return ((dx * dx + dy * dy).sqrt() - r).abs();
    }
    let end = |a: f32| {
        let (s, c) = a.to_radians().sin_cos();
        let (ex, ey) = (cx + r * c - px, cy + r * s - py);
        (ex * ex + ey * ey).sqrt()
    };
    end(a0).min(end(a1))
}

/// Whether `(a, b)` (a: metres to the right, `0..3`; b: metres up, `0..9`,
/// as read from the approach) is painted in digit `d`.
pub(crate) fn digit_paint(d: u32, a: f32, b: f32) -> bool {
    if !(0.0..=GLYPH_W).contains(&a) || !(0.0..=GLYPH_H).contains(&b) {
        return false;
    }
    // 9 is 6 turned by half a turn
    let (a, b) = if d % 10 == 9 {
        (GLYPH_W - a, GLYPH_H - b)
    } else {
        (a, b)
    };
    strokes(d).iter().any(|s| {
        let dist = match *s {
            Seg(ax, ay, bx, by) => dist_seg(a, b, ax, ay, bx, by),
            Arc(cx, cy, r, a0, a1) => dist_arc(a, b, cx, cy, r, a0, a1),
        };
        dist <= HS
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The glyph on a 0.1 m grid (30 × 90 cells).
    fn raster(d: u32) -> Vec<bool> {
        let mut v = Vec::new();
        for j in 0..90 {
            for i in 0..30 {
                v.push(digit_paint(
                    d,
                    (i as f32 + 0.5) * 0.1,
                    (j as f32 + 0.5) * 0.1,
                ));
            }
        }
        v
    }

    #[test]
    fn every_digit_is_distinct_and_inside_its_box() {
        let r: Vec<Vec<bool>> = (0..10).map(raster).collect();
        for d in 0..10 {
            let n = r[d].iter().filter(|x| **x).count();
            // paint covers a plausible share of the 27 m² box (stroke 0.8 m)
            assert!(n > 400 && n < 2200, "digit {d}: {n} cells");
            for e in 0..d {
                let diff = r[d].iter().zip(&r[e]).filter(|(a, b)| a != b).count();
                assert!(diff > 80, "digits {d} and {e} differ in only {diff} cells");
            }
        }
        assert!(!digit_paint(8, -0.1, 4.0) && !digit_paint(8, 1.5, 9.1));
    }

    #[test]
    fn glyphs_have_the_round_and_diagonal_shapes_of_painted_digits() {
        // a seven-segment 0 has square corners; a painted 0 is round
        assert!(!digit_paint(0, 0.15, 8.85));
        assert!(digit_paint(0, 1.5, 8.8) && digit_paint(0, 0.2, 4.5));
        // hollow bowls
        assert!(
            !digit_paint(0, 1.5, 4.5) && !digit_paint(8, 1.5, 6.8) && !digit_paint(8, 1.5, 2.6)
        );
        // 7 and 2 have a diagonal through the middle of the box
        assert!(digit_paint(7, 1.8, 4.5) && !digit_paint(7, 2.8, 4.5));
        assert!(digit_paint(2, 1.4, 3.9));
        // 4 is a diagonal, a bar and an upright, open at the bottom left
        assert!(digit_paint(4, 1.0, 3.0) && !digit_paint(4, 0.3, 1.0));
        // 9 is 6 turned round
        for (a, b) in [(0.3, 2.0), (1.5, 4.0), (2.7, 6.5)] {
            assert_eq!(digit_paint(6, a, b), digit_paint(9, 3.0 - a, 9.0 - b));
        }
        // the stroke is 0.8 m wide: across the 1's upright
        let w = (0..60)
            .filter(|i| digit_paint(1, *i as f32 * 0.05, 3.0))
            .count() as f32
            * 0.05;
        assert!((w - STROKE).abs() < 0.11, "{w}");
    }
}
