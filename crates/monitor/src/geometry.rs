//! Small plane-geometry helpers: polygons, boxes, homographies, and the sanity
//! checks that reject geometrically absurd detections.

/// A box `[x0, y0, x1, y1]` in pixels.
pub type BBox = [f64; 4];
/// A quadrilateral (near-left, far-left, far-right, near-right).
pub type Quad = [[f64; 2]; 4];

/// Applies the row-major homography `h` to `p`; `None` if the point maps to infinity
/// or behind the projection centre (w ≤ 0 relative to the reference's own side).
pub fn apply_homography(h: &[[f64; 3]; 3], p: [f64; 2]) -> Option<([f64; 2], f64)> {
    let x = h[0][0] * p[0] + h[0][1] * p[1] + h[0][2];
    let y = h[1][0] * p[0] + h[1][1] * p[1] + h[1][2];
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    if !w.is_finite() || w.abs() < 1e-12 {
        return None;
    }
    let q = [x / w, y / w];
    if q[0].is_finite() && q[1].is_finite() {
        Some((q, w))
    } else {
        None
    }
}

/// Signed area (shoelace); positive for clockwise order in image coordinates (y down).
pub fn signed_area(q: &[[f64; 2]]) -> f64 {
    let mut a = 0.0;
    let n_pts = q.len();
    for i in 0..n_pts {
        let p = q[i];
        let n = q[(i + 1) % n_pts];
        a += p[0] * n[1] - n[0] * p[1];
    }
    0.5 * a
}

/// Whether the quadrilateral is strictly convex and simple (all turns the same sign).
pub fn is_convex(q: &[[f64; 2]]) -> bool {
    let mut sign = 0.0f64;
    let n = q.len();
    if n < 3 {
        return false;
    }
    let mut winding = 0.0;
    for i in 0..n {
        let a = q[i];
        let b = q[(i + 1) % n];
        let c = q[(i + 2) % n];
        let t1 = (b[1] - a[1]).atan2(b[0] - a[0]);
        let t2 = (c[1] - b[1]).atan2(c[0] - b[0]);
        let mut dt = t2 - t1;
        while dt > std::f64::consts::PI {
            dt -= 2.0 * std::f64::consts::PI;
        }
        while dt < -std::f64::consts::PI {
            dt += 2.0 * std::f64::consts::PI;
        }
        winding += dt;
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross.abs() < 1e-9 {
            return false;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return false;
        }
    }
    // A simple convex polygon turns exactly once (a star pentagon turns twice).
    (winding.abs() - 2.0 * std::f64::consts::PI).abs() < 1e-6
}

/// Axis-aligned bounds of the quadrilateral.
pub fn quad_bbox(q: &Quad) -> BBox {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in q {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}

/// The box of the part of the (convex) quadrilateral inside the image
/// `[0, w] × [0, h]`, or `None` when nothing is inside.
pub fn visible_bbox(q: &[[f64; 2]], w: f64, h: f64) -> Option<BBox> {
    let poly = clip_to_image(q, w, h);
    if poly.is_empty() {
        return None;
    }
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in &poly {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    if b[2] - b[0] <= 0.0 || b[3] - b[1] <= 0.0 {
        None
    } else {
        Some(b)
    }
}

/// Area of the part of the (convex) polygon inside the image `[0, w] × [0, h]`.
pub fn visible_area(q: &[[f64; 2]], w: f64, h: f64) -> f64 {
    let poly = clip_to_image(q, w, h);
    if poly.len() < 3 {
        0.0
    } else {
        signed_area(&poly).abs()
    }
}

/// Sutherland–Hodgman clip of a convex polygon against the image rectangle
/// (empty when nothing is inside).
fn clip_to_image(q: &[[f64; 2]], w: f64, h: f64) -> Vec<[f64; 2]> {
    let mut poly: Vec<[f64; 2]> = q.to_vec();
    let edges: [(usize, f64, bool); 4] =
        [(0, 0.0, true), (0, w, false), (1, 0.0, true), (1, h, false)];
    for (axis, limit, keep_greater) in edges {
        let inside = |p: &[f64; 2]| {
            if keep_greater {
                p[axis] >= limit
            } else {
                p[axis] <= limit
            }
        };
        let mut out = Vec::with_capacity(poly.len() + 2);
        for i in 0..poly.len() {
            let cur = poly[i];
            let prev = poly[(i + poly.len() - 1) % poly.len()];
            let (ci, pi) = (inside(&cur), inside(&prev));
            if ci != pi {
                let t = (limit - prev[axis]) / (cur[axis] - prev[axis]);
                let mut x = [
                    prev[0] + t * (cur[0] - prev[0]),
                    prev[1] + t * (cur[1] - prev[1]),
                ];
                x[axis] = limit;
                out.push(x);
            }
            if ci {
                out.push(cur);
            }
        }
        poly = out;
        if poly.is_empty() {
            break;
        }
    }
    poly
}

/// Area of a box.
pub fn bbox_area(b: &BBox) -> f64 {
    (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0)
}

/// Intersection over union of two boxes.
pub fn iou(a: &BBox, b: &BBox) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = ix * iy;
    let union = bbox_area(a) + bbox_area(b) - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

/// Whether `p` lies in `b` grown by `margin` × its size on every side (boundary inside).
pub fn point_in_box(p: [f64; 2], b: &BBox, margin: f64) -> bool {
    let mx = (b[2] - b[0]) * margin;
    let my = (b[3] - b[1]) * margin;
    p[0] >= b[0] - mx && p[0] <= b[2] + mx && p[1] >= b[1] - my && p[1] <= b[3] + my
}

/// Why a candidate polygon was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum Reject {
    /// A corner maps to infinity or across the horizon of the homography.
    Degenerate,
    /// The polygon self-intersects or is not convex.
    NonConvex,
    /// The polygon's orientation is mirrored relative to the reference.
    Flipped,
    /// The runway's near end maps above its far end (the ground seen upside down).
    NearAboveFar,
    /// Smaller than the minimum area.
    TooSmall(f64),
    /// Wildly larger than the image.
    TooLarge(f64),
    /// Nothing of it is inside the image.
    OutsideImage,
    /// The far edge is much wider than the near edge (a runway seen from the approach narrows).
    Perspective,
    /// Size disagrees with the distance from telemetry.
    Size {
        /// Measured width of the near edge, pixels.
        measured_px: f64,
        /// Expected width from distance and runway width, pixels.
        expected_px: f64,
    },
    /// The outline is clipped at the homography's horizon (part of the runway
    /// behind the camera), but telemetry puts the whole runway well ahead.
    ClippedFar {
        /// Smallest distance of a runway corner ahead of the aircraft, metres.
        ahead_m: f64,
    },
    /// Position disagrees with the runway projected from the telemetry pose.
    Position {
        /// Distance between the detected and the projected centres, pixels.
        offset_px: f64,
    },
}

impl std::fmt::Display for Reject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reject::Degenerate => write!(f, "degenerate homography"),
            Reject::NonConvex => write!(f, "polygon not convex"),
            Reject::Flipped => write!(f, "polygon mirrored"),
            Reject::TooSmall(a) => write!(f, "polygon too small ({a:.0} px²)"),
            Reject::TooLarge(a) => write!(f, "polygon too large ({a:.0} px²)"),
            Reject::OutsideImage => write!(f, "polygon outside the image"),
            Reject::Perspective => write!(f, "far edge much wider than near edge"),
            Reject::NearAboveFar => write!(f, "near end of the runway above its far end"),
            Reject::Size {
                measured_px,
                expected_px,
            } => write!(
                f,
                "near edge {measured_px:.0} px, expected about {expected_px:.0} px from telemetry"
            ),
            Reject::ClippedFar { ahead_m } => write!(
                f,
                "outline clipped at the horizon, but telemetry puts the whole runway {ahead_m:.0} m ahead"
            ),
            Reject::Position { offset_px } => {
                write!(
                    f,
                    "{offset_px:.0} px from the runway projected from telemetry"
                )
            }
        }
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Telemetry-independent checks of a mapped reference polygon.
///
/// `reference` is the polygon in the reference image and `mapped` its image in the
/// frame; `has_corners` says whether `reference` is a runway (corners known) rather
/// than the whole reference image.
pub fn check_polygon(
    reference: &Quad,
    mapped: &Quad,
    has_corners: bool,
    width: f64,
    height: f64,
    min_area: f64,
) -> Result<BBox, Reject> {
    check_polygon_general(reference, mapped, has_corners, width, height, min_area)
}

/// As [`check_polygon`] for polygons of any size (a quadrilateral clipped to the
/// part in front of the camera); the perspective test applies to quadrilaterals
/// only and only when `has_corners`.
pub fn check_polygon_general(
    reference: &[[f64; 2]],
    mapped: &[[f64; 2]],
    has_corners: bool,
    width: f64,
    height: f64,
    min_area: f64,
) -> Result<BBox, Reject> {
    if mapped.len() < 3 || mapped.len() != reference.len() {
        return Err(Reject::Degenerate);
    }
    if mapped
        .iter()
        .any(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(Reject::Degenerate);
    }
    if !is_convex(mapped) {
        return Err(Reject::NonConvex);
    }
    let a_ref = signed_area(reference);
    let a_map = signed_area(mapped);
    if a_ref.signum() != a_map.signum() {
        return Err(Reject::Flipped);
    }
    let area = a_map.abs();
    if area > 16.0 * width * height {
        return Err(Reject::TooLarge(area));
    }
    if has_corners && mapped.len() == 4 {
        // near-left, far-left, far-right, near-right: near edge 3→0, far edge 1→2.
        let near = dist(mapped[0], mapped[3]);
        let far = dist(mapped[1], mapped[2]);
        let near_ref = dist(reference[0], reference[3]);
        let far_ref = dist(reference[1], reference[2]);
        // Allow what the reference itself shows plus generous slack for roll/yaw.
        let ref_ratio = if near_ref > 0.0 {
            far_ref / near_ref
        } else {
            1.0
        };
        if far > near * (1.5f64).max(2.0 * ref_ratio) {
            return Err(Reject::Perspective);
        }
    }
    let vis = visible_bbox(mapped, width, height).ok_or(Reject::OutsideImage)?;
    let vis_area = bbox_area(&vis);
    if vis_area < min_area {
        return Err(Reject::TooSmall(vis_area));
    }
    Ok(vis)
}

/// Whether the runway's near end maps lower in the image than its far end.
///
/// `quad` is the runway (near-left, far-left, far-right, near-right) in the
/// reference, `h` the map to the frame and `w_sign` the sign of its w in front
/// of the camera. Ground closer to a forward-looking camera appears further
/// below the horizon, so for any roll under 90° the near end of the runway
/// lies lower in the image than the far end. A near corner behind the camera
/// is replaced by the point of its side edge just in front of the camera (1%
/// of the far corner's w), which is where the visible runway leaves the image.
/// `None` when a far corner is behind the camera or a point does not map.
pub fn near_below_far(h: &[[f64; 3]; 3], quad: &Quad, w_sign: f64) -> Option<bool> {
    let wf = |p: [f64; 2]| w_sign * (h[2][0] * p[0] + h[2][1] * p[1] + h[2][2]);
    let mut far_y = 0.0;
    for &i in &[1usize, 2] {
        if wf(quad[i]) <= 0.0 {
            return None;
        }
        far_y += apply_homography(h, quad[i])?.0[1] / 2.0;
    }
    let mut near_y = 0.0;
    for &(n, f) in &[(0usize, 1usize), (3, 2)] {
        let (wn, wfar) = (wf(quad[n]), wf(quad[f]));
        let p = if wn > 0.01 * wfar {
            quad[n]
        } else {
            // w is affine along the edge: where it is 1% of the far corner's.
            let t = (wfar - 0.01 * wfar) / (wfar - wn);
            let (a, b) = (quad[f], quad[n]);
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        };
        near_y += apply_homography(h, p)?.0[1] / 2.0;
    }
    Some(near_y > far_y)
}

/// The width of the near edge (pixels) of a runway polygon.
pub fn near_edge_px(q: &Quad) -> f64 {
    dist(q[0], q[3])
}

/// The smallest distance (metres) by which a runway corner lies ahead of the
/// aircraft along its heading, in a local east/north frame whose origin is the
/// threshold's centre. `end` is the far end's centre, `width_m` the runway width,
/// `aircraft` the aircraft's east/north position and `heading_deg` its true
/// heading. `None` when the runway is degenerate or an input is not finite.
pub fn min_corner_ahead_m(
    aircraft: [f64; 2],
    end: [f64; 2],
    width_m: f64,
    heading_deg: f64,
) -> Option<f64> {
    let len = (end[0] * end[0] + end[1] * end[1]).sqrt();
    let finite = aircraft.iter().chain(end.iter()).all(|v| v.is_finite())
        && width_m.is_finite()
        && heading_deg.is_finite();
    if !(finite && len > 1.0) {
        return None;
    }
    // Unit vector to the left of the runway direction, in east/north.
    let (lx, ly) = (-end[1] / len, end[0] / len);
    let hw = 0.5 * width_m;
    let hdg = heading_deg.to_radians();
    let (fx, fy) = (hdg.sin(), hdg.cos());
    let corners = [
        [lx * hw, ly * hw],
        [end[0] + lx * hw, end[1] + ly * hw],
        [end[0] - lx * hw, end[1] - ly * hw],
        [-lx * hw, -ly * hw],
    ];
    Some(
        corners
            .iter()
            .map(|c| (c[0] - aircraft[0]) * fx + (c[1] - aircraft[1]) * fy)
            .fold(f64::INFINITY, f64::min),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn runway() -> Quad {
        // A trapezoid as seen from the approach: near edge at the bottom, wider.
        [
            [500.0, 500.0],
            [620.0, 300.0],
            [660.0, 300.0],
            [780.0, 500.0],
        ]
    }

    #[test]
    fn visible_area_is_the_part_of_the_polygon_in_the_image() {
        let square = [[-10.0, 10.0], [-10.0, 30.0], [10.0, 30.0], [10.0, 10.0]];
        assert!((visible_area(&square, 100.0, 100.0) - 200.0).abs() < 1e-9);
        let inside = [[20.0, 10.0], [20.0, 30.0], [40.0, 30.0], [40.0, 10.0]];
        assert!((visible_area(&inside, 100.0, 100.0) - 400.0).abs() < 1e-9);
        let outside = [[-40.0, 10.0], [-40.0, 30.0], [-20.0, 30.0], [-20.0, 10.0]];
        assert_eq!(visible_area(&outside, 100.0, 100.0), 0.0);
    }

    #[test]
    fn near_end_must_be_below_the_far_end() {
        let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert_eq!(near_below_far(&id, &runway(), 1.0), Some(true));
        // Upside down (a flip about the horizontal axis).
        let flip = [[1.0, 0.0, 0.0], [0.0, -1.0, 720.0], [0.0, 0.0, 1.0]];
        assert_eq!(near_below_far(&flip, &runway(), 1.0), Some(false));
        // Near corners behind the camera (w = 1 - (y - 300) / 150 is <= 0 at y = 500):
        // the near side still goes down the image.
        let persp = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0 / 150.0, 3.0]];
        assert_eq!(near_below_far(&persp, &runway(), 1.0), Some(true));
        // Far corners behind the camera: no verdict.
        assert_eq!(near_below_far(&id, &runway(), -1.0), None);
    }

    #[test]
    fn convexity() {
        assert!(is_convex(&runway()));
        let bow_tie = [[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]];
        assert!(!is_convex(&bow_tie));
        let dart = [[0.0, 0.0], [5.0, 2.0], [10.0, 0.0], [5.0, 10.0]];
        assert!(!is_convex(&dart));
    }

    #[test]
    fn accepts_a_plausible_runway() {
        let r = runway();
        let b = check_polygon(&r, &r, true, 1280.0, 720.0, 40.0).unwrap();
        assert_eq!(b, [500.0, 300.0, 780.0, 500.0]);
    }

    #[test]
    fn rejects_mirror_image() {
        let r = runway();
        let m = [r[3], r[2], r[1], r[0]];
        assert_eq!(
            check_polygon(&r, &m, true, 1280.0, 720.0, 40.0),
            Err(Reject::Flipped)
        );
    }

    #[test]
    fn rejects_bow_tie() {
        let r = runway();
        let m = [r[0], r[2], r[1], r[3]];
        assert_eq!(
            check_polygon(&r, &m, true, 1280.0, 720.0, 40.0),
            Err(Reject::NonConvex)
        );
    }

    #[test]
    fn rejects_inverted_perspective() {
        let r = runway();
        // Far edge much wider than the near edge: the runway "seen from above the far end".
        let m = [
            [620.0, 500.0],
            [400.0, 300.0],
            [900.0, 300.0],
            [660.0, 500.0],
        ];
        assert_eq!(
            check_polygon(&r, &m, true, 1280.0, 720.0, 40.0),
            Err(Reject::Perspective)
        );
        // Without corners (whole reference image) the test does not apply.
        let whole = [[0.0, 0.0], [0.0, 10.0], [10.0, 10.0], [10.0, 0.0]];
        let whole_m = [[0.0, 0.0], [0.0, 100.0], [100.0, 100.0], [100.0, 0.0]];
        assert!(check_polygon(&whole, &whole_m, false, 1280.0, 720.0, 40.0).is_ok());
    }

    #[test]
    fn rejects_tiny_outside_and_huge() {
        let r = runway();
        let tiny = [[10.0, 12.0], [11.0, 10.0], [12.0, 10.0], [13.0, 12.0]];
        assert!(matches!(
            check_polygon(&r, &tiny, true, 1280.0, 720.0, 40.0),
            Err(Reject::TooSmall(_))
        ));
        let out = [
            [2000.0, 900.0],
            [2100.0, 800.0],
            [2200.0, 800.0],
            [2300.0, 900.0],
        ];
        assert_eq!(
            check_polygon(&r, &out, true, 1280.0, 720.0, 40.0),
            Err(Reject::OutsideImage)
        );
        let huge = [[-9e4, 9e4], [-1e3, -9e4], [1e3, -9e4], [9e4, 9e4]];
        assert!(matches!(
            check_polygon(&r, &huge, true, 1280.0, 720.0, 40.0),
            Err(Reject::TooLarge(_))
        ));
    }

    #[test]
    fn clipping_and_iou() {
        let q = [
            [-100.0, 100.0],
            [-100.0, -100.0],
            [100.0, -100.0],
            [100.0, 100.0],
        ];
        assert_eq!(visible_bbox(&q, 50.0, 50.0), Some([0.0, 0.0, 50.0, 50.0]));
        let a = [0.0, 0.0, 10.0, 10.0];
        let b = [5.0, 0.0, 15.0, 10.0];
        assert!((iou(&a, &b) - 1.0 / 3.0).abs() < 1e-12);
        assert!(point_in_box([10.0, 10.0], &a, 0.0));
        assert!(!point_in_box([10.5, 10.0], &a, 0.0));
        assert!(point_in_box([10.5, 10.0], &a, 0.1));
    }

    #[test]
    fn homography_application() {
        let h = [[2.0, 0.0, 1.0], [0.0, 2.0, -1.0], [0.0, 0.0, 1.0]];
        let (p, w) = apply_homography(&h, [1.0, 1.0]).unwrap();
        assert_eq!(p, [3.0, 1.0]);
        assert_eq!(w, 1.0);
        let sing = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]];
        assert!(apply_homography(&sing, [1.0, 5.0]).is_none());
    }

    #[test]
    fn corners_ahead_on_final_and_behind_after_the_threshold() {
        // Runway 1800 m long heading north; aircraft 1000 m south, heading north.
        let end = [0.0, 1800.0];
        let d = min_corner_ahead_m([0.0, -1000.0], end, 30.0, 0.0).unwrap();
        assert!((d - 1000.0).abs() < 1e-9, "{d}");
        // Past the threshold the near corners are behind.
        let d = min_corner_ahead_m([0.0, 100.0], end, 30.0, 0.0).unwrap();
        assert!(d < 0.0, "{d}");
        // Heading 90° away from the runway: the corners are abeam (about 0 m ahead).
        let d = min_corner_ahead_m([0.0, -1000.0], end, 30.0, 90.0).unwrap();
        assert!(d.abs() <= 15.0 + 1e-9, "{d}");
        // Degenerate runway or NaN input: no answer rather than a wrong one.
        assert!(min_corner_ahead_m([0.0, 0.0], [0.0, 0.5], 30.0, 0.0).is_none());
        assert!(min_corner_ahead_m([f64::NAN, 0.0], end, 30.0, 0.0).is_none());
    }
}
