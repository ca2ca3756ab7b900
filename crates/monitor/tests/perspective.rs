#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Without a runway survey, close in: the runway's picture is a trapezoid no
//! similarity maps, and the homography fit (`detect.perspective`) places it
//! when nothing else does. Drawn images.

use glidepath_io::{Camera, ReferenceEntry};
use glidepath_monitor::geometry::iou;
use glidepath_monitor::{Config, FrameInput, FrameRecord, Monitor, ReferenceLibrary, Stills};
use image::{GrayImage, Luma, Rgb, RgbImage};

const W: u32 = 640;
const H: u32 = 480;

/// A runway from above in textured fields, 160 × 120 pixels; its box is
/// [50, 10, 110, 110].
fn scene() -> (GrayImage, [f64; 4]) {
    let mut next = glidepath_testkit::xorshift(23);
    let blocks: Vec<u8> = (0..40 * 30).map(|_| next()).collect();
    let img = GrayImage::from_fn(160, 120, |x, y| {
        let field = 60 + blocks[((y / 4) * 40 + x / 4) as usize] as u32 * 140 / 255;
        if !(50..110).contains(&x) || !(10..110).contains(&y) {
            return Luma([field as u8]);
        }
        let bars = (96..106).contains(&y) && (x - 50) % 6 < 3 && (53..107).contains(&x);
        let marks = (62..88).contains(&y) && (60..100).contains(&x) && (x / 3 + y / 3) % 3 == 0;
        let dash = (78..82).contains(&x) && y < 60 && (y / 7) % 2 == 0;
        Luma([if bars || marks || dash { 230 } else { 50 }])
    });
    (img, [50.0, 10.0, 110.0, 110.0])
}

/// The projective map of the unit square onto `q` (corners for (0,0),
/// (1,0), (1,1), (0,1)), as a row-major 3×3 matrix.
fn square_to_quad(q: [[f64; 2]; 4]) -> [[f64; 3]; 3] {
    let [p0, p1, p2, p3] = q;
    let (sx, sy) = (p0[0] - p1[0] + p2[0] - p3[0], p0[1] - p1[1] + p2[1] - p3[1]);
    let (dx1, dx2) = (p1[0] - p2[0], p3[0] - p2[0]);
    let (dy1, dy2) = (p1[1] - p2[1], p3[1] - p2[1]);
    let den = dx1 * dy2 - dx2 * dy1;
    let g = (sx * dy2 - dx2 * sy) / den;
    let h = (dx1 * sy - sx * dy1) / den;
    [
        [p1[0] - p0[0] + g * p1[0], p3[0] - p0[0] + h * p3[0], p0[0]],
        [p1[1] - p0[1] + g * p1[1], p3[1] - p0[1] + h * p3[1], p0[1]],
        [g, h, 1.0],
    ]
}

fn apply(m: &[[f64; 3]; 3], p: [f64; 2]) -> [f64; 2] {
    let w = m[2][0] * p[0] + m[2][1] * p[1] + m[2][2];
    [
        (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2]) / w,
        (m[1][0] * p[0] + m[1][1] * p[1] + m[1][2]) / w,
    ]
}

fn inverse(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c =
        |r0: usize, r1: usize, c0: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
    adj.map(|row| row.map(|v| v / det))
}

/// The scene seen close in, on smooth grey: its rectangle on the frame as a
/// trapezoid 2× (far edge) to 3.2× (near edge) as wide and 1.5× as tall, the
/// foreshortening changed as it does on the way in, so that no similarity
/// maps any part of it; and the true runway box.
fn frame() -> (RgbImage, [f64; 4]) {
    let (img, b) = scene();
    let (sw, sh) = (img.width() as f64, img.height() as f64);
    let to_unit = [[1.0 / sw, 0.0, 0.0], [0.0, 1.0 / sh, 0.0], [0.0, 0.0, 1.0]];
    let quad = [
        [160.0, 200.0],
        [480.0, 200.0],
        [576.0, 380.0],
        [64.0, 380.0],
    ];
    let unit_to_frame = square_to_quad(quad);
    let back = inverse(&unit_to_frame);
    let out = RgbImage::from_fn(W, H, |x, y| {
        let [u, v] = apply(&back, [x as f64 + 0.5, y as f64 + 0.5]);
        let g = if (0.0..1.0).contains(&u) && (0.0..1.0).contains(&v) {
            img.get_pixel((u * sw) as u32, (v * sh) as u32).0[0]
        } else {
            (110 + (x / 40 + y / 40) % 3 * 4) as u8
        };
        Rgb([g, g, g])
    });
    let corners = [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]]
        .map(|p| apply(&unit_to_frame, apply(&to_unit, p)));
    let xs = corners.map(|p| p[0]);
    let ys = corners.map(|p| p[1]);
    let min = |v: [f64; 4]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let max = |v: [f64; 4]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (out, [min(xs), min(ys), max(xs), max(ys)])
}

fn run(cfg: &Config) -> (FrameRecord, [f64; 4]) {
    let (img, b) = scene();
    let entry = ReferenceEntry {
        file: "a.png".into(),
        distance_m: -1.0,
        corners: Some([[b[0], b[3]], [b[0], b[1]], [b[2], b[1]], [b[2], b[3]]]),
    };
    let lib =
        ReferenceLibrary::from_images(vec![(entry, img)], &cfg.sift.reference_params(1)).unwrap();
    let camera: Camera = glidepath_testkit::pinhole(W, H, 500.0);
    let mut m = Monitor::new(cfg.clone(), lib, camera, None).unwrap();
    let (f, truth) = frame();
    let rec = m.step(FrameInput {
        index: 0,
        time_s: 0.0,
        image: Some(&f),
        telemetry: None,
    });
    (rec, truth)
}

/// Stills, with the picture search and the weak fits off: what places the
/// runway is a SIFT fit.
fn config(perspective: bool) -> Config {
    let mut cfg = Config::default();
    cfg.run.stills = Stills::Yes;
    cfg.detect.search_min_ncc = 0.0;
    cfg.detect.weak_min_inliers = 0;
    cfg.detect.perspective = perspective;
    cfg
}

#[test]
fn a_runway_seen_close_in_is_placed_by_a_homography() {
    let (rec, truth) = run(&config(true));
    let b = rec.bbox.unwrap_or_else(|| panic!("no box: {:?}", rec.note));
    assert!(iou(&b, &truth) >= 0.8, "{b:?} against {truth:?}");
    // The trapezoid's corners, not only its box.
    assert!(rec.corners.is_some());
    // Without the homography, no similarity places it as well.
    let (rec, truth) = run(&config(false));
    let off = rec.bbox.map_or(0.0, |b| iou(&b, &truth));
    assert!(off < 0.8, "{:?} against {truth:?}", rec.bbox);
}
