//! Exact per-frame truth: the runway polygon in the image.

use crate::camera::View;

/// The runway as the camera sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct ImageRunway {
    /// Corner pixels (near-left, far-left, far-right, near-right); `None` for a corner behind the camera.
    pub corners: [Option<[f64; 2]>; 4],
    /// The visible part: the polygon clipped to the image (pixel-centre coordinates).
    pub polygon: Vec<[f64; 2]>,
    /// Area of the visible part, pixels.
    pub area_px: f64,
    /// Bounding box `[x0, y0, x1, y1]` of the visible part, if any.
    pub bbox: Option<[f64; 4]>,
}

/// Clips a polygon against the half-space `f(p) >= 0` (Sutherland–Hodgman step).
fn clip<P: Copy, F: Fn(&P) -> f64, L: Fn(&P, &P, f64) -> P>(poly: &[P], f: F, lerp: L) -> Vec<P> {
    let mut out = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let a = &poly[i];
        let b = &poly[(i + 1) % poly.len()];
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(*a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            out.push(lerp(a, b, fa / (fa - fb)));
        }
    }
    out
}

/// Shoelace area.
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let mut s = 0.0;
    for i in 0..p.len() {
        let a = p[i];
        let b = p[(i + 1) % p.len()];
        s += a[0] * b[1] - b[0] * a[1];
    }
    (s / 2.0).abs()
}

/// Projects the ground polygon `world` (runway frame) into `view`, clipping at
/// the near plane and at the image border `[-0.5, w - 0.5] × [-0.5, h - 0.5]`.
pub fn image_polygon(view: &View, world: &[[f64; 3]]) -> (Vec<[f64; 2]>, Vec<Option<[f64; 2]>>) {
    let cam: Vec<[f64; 3]> = world.iter().map(|p| view.to_camera(*p)).collect();
    let corners = cam.iter().map(|c| view.camera_to_pixel(*c)).collect();
    let near = 0.05;
    let lerp3 = |a: &[f64; 3], b: &[f64; 3], t: f64| {
        [
            a[0] + (b[0] - a[0]) * t,
            a[1] + (b[1] - a[1]) * t,
            a[2] + (b[2] - a[2]) * t,
        ]
    };
    let front = clip(&cam, |c| c[2] - near, lerp3);
    let mut poly: Vec<[f64; 2]> = front
        .iter()
        .filter_map(|c| view.camera_to_pixel(*c))
        .collect();
    let w = view.size[0] as f64 - 0.5;
    let h = view.size[1] as f64 - 0.5;
    let lerp2 =
        |a: &[f64; 2], b: &[f64; 2], t: f64| [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
    poly = clip(&poly, |p| p[0] + 0.5, lerp2);
    poly = clip(&poly, |p| w - p[0], lerp2);
    poly = clip(&poly, |p| p[1] + 0.5, lerp2);
    poly = clip(&poly, |p| h - p[1], lerp2);
    (poly, corners)
}

/// The runway rectangle `corners` (runway frame) seen from `view`.
pub fn image_runway(view: &View, corners: &[[f64; 3]; 4]) -> ImageRunway {
    let (polygon, c) = image_polygon(view, corners);
    let area_px = if polygon.len() >= 3 {
        polygon_area(&polygon)
    } else {
        0.0
    };
    let bbox = if polygon.len() >= 3 && area_px > 0.0 {
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in &polygon {
            b[0] = b[0].min(p[0]);
            b[1] = b[1].min(p[1]);
            b[2] = b[2].max(p[0]);
            b[3] = b[3].max(p[1]);
        }
        Some(b)
    } else {
        None
    };
    ImageRunway {
        corners: [c[0], c[1], c[2], c[3]],
        polygon,
        area_px,
        bbox,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn area_of_unit_square() {
        assert!(
            (polygon_area(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) - 1.0).abs() < 1e-12
        );
    }

    #[test]
    fn clipping_keeps_inside_part() {
        let sq = vec![[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
        let lerp2 = |a: &[f64; 2], b: &[f64; 2], t: f64| {
            [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
        };
        let c = clip(&sq, |p| p[0], lerp2);
        assert!((polygon_area(&c) - 2.0).abs() < 1e-12);
    }
}
