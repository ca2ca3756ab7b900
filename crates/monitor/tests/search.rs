#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The picture search (`detect.search_min_ncc`) end to end: a runway too
//! small for any SIFT fit to stand alone, found by correlating the
//! references' pictures with the whole frame, on drawn images.

use glidepath_io::{Camera, ReferenceEntry};
use glidepath_monitor::geometry::iou;
use glidepath_monitor::{Config, FrameInput, FrameRecord, Monitor, ReferenceLibrary};
use image::imageops::{resize, FilterType};
use image::{GrayImage, Luma, Rgb, RgbImage};

const W: u32 = 640;
const H: u32 = 480;

/// Smooth value noise: random grey levels on a grid `cell` pixels apart,
/// interpolated (a fixed-seed xorshift).
fn noise(w: u32, h: u32, cell: u32, seed: u64, lo: u8, span: u8) -> GrayImage {
    let mut next = glidepath_testkit::xorshift(seed);
    let (gw, gh) = (w / cell + 2, h / cell + 2);
    let grid = GrayImage::from_fn(gw, gh, |_, _| {
        Luma([lo.saturating_add((next() as u32 * span as u32 / 255) as u8)])
    });
    let big = resize(&grid, gw * cell, gh * cell, FilterType::Triangle);
    image::imageops::crop_imm(&big, 0, 0, w, h).to_image()
}

/// A runway from above and a little behind: dark asphalt with threshold
/// bars, a designator block and centre-line dashes, in fields. 120 × 90
/// pixels; the runway's box is [40, 10, 80, 80].
fn scene() -> (GrayImage, [f64; 4]) {
    let fields = noise(120, 90, 6, 11, 70, 120);
    let img = GrayImage::from_fn(120, 90, |x, y| {
        if !(40..80).contains(&x) || !(10..80).contains(&y) {
            return *fields.get_pixel(x, y);
        }
        let bars = (68..76).contains(&y) && (x - 40) % 5 < 3 && (42..78).contains(&x);
        let designator = (58..64).contains(&y) && (52..68).contains(&x) && (x / 2 + y / 2) % 2 == 0;
        let dash = (58..62).contains(&x) && y < 54 && (y / 6) % 2 == 0;
        Luma([if bars || designator || dash { 235 } else { 45 }])
    });
    (img, [40.0, 10.0, 80.0, 80.0])
}

fn camera() -> Camera {
    glidepath_testkit::pinhole(W, H, 500.0)
}

/// Two references of the scene, cut as from two earlier frames: at its own
/// size and at 0.8 of it.
fn library(cfg: &Config) -> ReferenceLibrary {
    library_of(cfg, &[0, 1])
}

/// Those of these references whose indices are in `keep`.
fn library_of(cfg: &Config, keep: &[usize]) -> ReferenceLibrary {
    let (img, b) = scene();
    let small = resize(&img, 96, 72, FilterType::Triangle);
    let quad = |b: [f64; 4], k: f64| {
        Some([
            [b[0] * k, b[3] * k],
            [b[0] * k, b[1] * k],
            [b[2] * k, b[1] * k],
            [b[2] * k, b[3] * k],
        ])
    };
    let entry = |file: &str, k: f64| ReferenceEntry {
        file: file.into(),
        distance_m: -1.0,
        corners: quad(b, k),
    };
    let images = vec![(entry("a.png", 1.0), img), (entry("b.png", 0.8), small)]
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep.contains(i))
        .map(|(_, e)| e)
        .collect();
    ReferenceLibrary::from_images(images, &cfg.sift.reference_params(1)).unwrap()
}

/// A frame of hazy ground with the scene at 0.7 of its size, its top-left
/// corner at (`x`, `y`), or without it; and the true runway box.
fn frame(with_runway: bool, x: u32, y: u32) -> (RgbImage, [f64; 4]) {
    let ground = noise(W, H, 24, 5, 90, 60);
    let (img, b) = scene();
    let k = 0.7;
    let placed = resize(&img, 84, 63, FilterType::Triangle);
    let out = RgbImage::from_fn(W, H, |u, v| {
        let inside = with_runway && u >= x && v >= y && u < x + 84 && v < y + 63;
        let g = if inside {
            placed.get_pixel(u - x, v - y).0[0]
        } else {
            ground.get_pixel(u, v).0[0]
        };
        Rgb([g, g, g])
    });
    let truth = [
        x as f64 + b[0] * k,
        y as f64 + b[1] * k,
        x as f64 + b[2] * k,
        y as f64 + b[3] * k,
    ];
    (out, truth)
}

fn run(cfg: &Config, img: &RgbImage) -> FrameRecord {
    run_with(cfg, library(cfg), img)
}

fn run_with(cfg: &Config, lib: ReferenceLibrary, img: &RgbImage) -> FrameRecord {
    let mut m = Monitor::new(cfg.clone(), lib, camera(), None).unwrap();
    m.step(FrameInput {
        index: 0,
        time_s: 0.0,
        image: Some(img),
        telemetry: None,
    })
}

/// A still whose SIFT matches can make no fit that stands alone (the fits'
/// counts out of reach, weak fits off), as for a runway a few pixels across.
fn stills_without_fits() -> Config {
    let mut cfg = Config::default();
    cfg.run.stills = glidepath_monitor::Stills::Yes;
    cfg.detect.min_runway_inliers = 100_000;
    cfg.detect.weak_min_inliers = 0;
    cfg
}

#[test]
fn a_runway_no_fit_can_place_is_found_by_its_picture() {
    let cfg = stills_without_fits();
    for (x, y) in [(300, 150), (90, 320)] {
        let (img, truth) = frame(true, x, y);
        let rec = run(&cfg, &img);
        assert!(
            rec.bbox.is_some_and(|b| iou(&b, &truth) >= 0.7),
            "{:?} against {truth:?} ({:?})",
            rec.bbox,
            rec.note
        );
        assert!(
            rec.note
                .as_deref()
                .is_some_and(|n| n.contains("picture search")),
            "{:?}",
            rec.note
        );
    }
}

#[test]
fn the_picture_search_finds_nothing_where_there_is_no_runway() {
    let cfg = stills_without_fits();
    let (img, _) = frame(false, 0, 0);
    let rec = run(&cfg, &img);
    assert!(rec.bbox.is_none(), "{:?} ({:?})", rec.bbox, rec.note);
}

#[test]
fn with_the_picture_search_off_the_same_frame_gives_no_box() {
    let mut cfg = stills_without_fits();
    cfg.detect.search_min_ncc = 0.0;
    let (img, _) = frame(true, 300, 150);
    let rec = run(&cfg, &img);
    assert!(rec.bbox.is_none(), "{:?} ({:?})", rec.bbox, rec.note);
}

#[test]
fn one_reference_alone_places_the_runway_only_where_it_stands_out() {
    // With no second reference to agree, the peak must be 1.2 times the
    // template's best elsewhere: the drawn runway on smooth ground is. (The
    // smaller reference: the frame's runway is 0.875 of it, close to one of
    // the scales tried.)
    let cfg = stills_without_fits();
    let (img, truth) = frame(true, 300, 150);
    let rec = run_with(&cfg, library_of(&cfg, &[1]), &img);
    assert!(
        rec.bbox.is_some_and(|b| iou(&b, &truth) >= 0.7),
        "{:?} against {truth:?} ({:?})",
        rec.bbox,
        rec.note
    );
    let (empty, _) = frame(false, 0, 0);
    let rec = run_with(&cfg, library_of(&cfg, &[1]), &empty);
    assert!(rec.bbox.is_none(), "{:?} ({:?})", rec.bbox, rec.note);
}
