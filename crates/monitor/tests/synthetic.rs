#![allow(clippy::unwrap_used, clippy::expect_used)]
//! End-to-end on a tiny synthetic flight: a top-down image of a runway
//! threshold warped by known homographies into small frames over a noise
//! background, approaching (growing) either centred on the static point or
//! drifting off to the side.
//!
//! The runway image, `tests/data/runway_threshold.png`, is the project's own:
//! the simulator's procedural world seen straight down, rendered by
//! `cargo run -p glidepath-sim --example ortho_fixture -- crates/monitor/tests/data/runway_threshold.png`
//! (which regenerates it). With `GLIDEPATH_DATA` set, the centred approach is
//! also flown with a real orthophoto (UC Merced runway01, not part of the
//! repository).

use glidepath_io::{Camera, Decision, ReferenceEntry, Source};
use glidepath_monitor::geometry::iou;
use glidepath_monitor::{
    Config, DecisionMode, DetectorKind, FrameInput, FrameRecord, Monitor, ReferenceLibrary,
    TelemetrySample,
};
use image::{GrayImage, Rgb, RgbImage};

const W: u32 = 320;
const H: u32 = 240;

/// The runway image, 256 × 256 px, rendered by the simulator (module docs).
const FIXTURE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/runway_threshold.png"
);

fn reference() -> RgbImage {
    reference_from(std::path::Path::new(FIXTURE))
}

/// A reference about the size the runway has in the frames, as from a prior
/// flight: the image at `p` resized to 128 × 128.
fn reference_from(p: &std::path::Path) -> RgbImage {
    let full = image::open(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .to_rgb8();
    image::imageops::resize(&full, 128, 128, image::imageops::FilterType::Triangle)
}

fn camera() -> Camera {
    glidepath_testkit::pinhole(W, H, 300.0)
}

/// Deterministic noise background (a fixed-seed xorshift), smoothed a little,
/// wider than a frame so the scene can slide under a drifting aircraft.
fn background(seed: u64) -> RgbImage {
    let mut next = glidepath_testkit::xorshift(seed);
    let (bw, bh) = (W + 2 * BG_PAD, H);
    let raw = GrayImage::from_fn(bw / 4, bh / 4, |_, _| image::Luma([60 + next() / 3]));
    let big = image::imageops::resize(&raw, bw, bh, image::imageops::FilterType::Triangle);
    RgbImage::from_fn(bw, bh, |x, y| {
        let v = big.get_pixel(x, y)[0];
        Rgb([v, v.saturating_add(10), v / 2 + 30])
    })
}

/// Extra background on each side of the frame, pixels.
const BG_PAD: u32 = 320;

/// The frame-sized view of the background shifted right by `dx` pixels (the
/// ground moves with the runway when the aircraft drifts).
fn ground(bg: &RgbImage, dx: f64) -> RgbImage {
    let x0 = (BG_PAD as f64 - dx).round().clamp(0.0, (2 * BG_PAD) as f64) as u32;
    image::imageops::crop_imm(bg, x0, 0, W, H).to_image()
}

/// Places `reference` (scaled by `scale`, centred at (cx, cy), with a keystone
/// `k` making the top narrower) onto `bg`; returns the frame and the true box.
fn compose(
    bg: &RgbImage,
    r: &RgbImage,
    scale: f64,
    cx: f64,
    cy: f64,
    k: f64,
) -> (RgbImage, [f64; 4]) {
    let (rw, rh) = (r.width() as f64, r.height() as f64);
    // The scene around the runway moves with it: a drifting aircraft sees the
    // whole ground slide, not the runway slide over still ground.
    let mut out = ground(bg, cx - W as f64 / 2.0);
    let half_h = rh * scale / 2.0;
    let mut bbox = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    for y in 0..H {
        for x in 0..W {
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            // v in [0, 1] from top to bottom of the placed image; the width shrinks by k at the top.
            let v = (fy - (cy - half_h)) / (2.0 * half_h);
            if !(0.0..1.0).contains(&v) {
                continue;
            }
            let row_scale = scale * (1.0 - k * (1.0 - v));
            let u = (fx - cx) / (rw * row_scale) + 0.5;
            if !(0.0..1.0).contains(&u) {
                continue;
            }
            let (sx, sy) = ((u * rw) as u32, (v * rh) as u32);
            out.put_pixel(
                x,
                y,
                *r.get_pixel(sx.min(r.width() - 1), sy.min(r.height() - 1)),
            );
            bbox[0] = bbox[0].min(x as f64);
            bbox[1] = bbox[1].min(y as f64);
            bbox[2] = bbox[2].max(x as f64 + 1.0);
            bbox[3] = bbox[3].max(y as f64 + 1.0);
        }
    }
    (out, bbox)
}

fn library(r: &RgbImage, cfg: &Config) -> ReferenceLibrary {
    let gray = image::imageops::grayscale(r);
    ReferenceLibrary::from_images(
        vec![(
            ReferenceEntry {
                file: "runway.png".into(),
                distance_m: -1.0,
                corners: None,
            },
            gray,
        )],
        cfg.reference_features(),
    )
    .unwrap()
}

/// Runs a flight of `n` frames; `drift` px per frame of sideways motion.
fn fly(
    cfg: Config,
    n: usize,
    drift: f64,
    telemetry: impl Fn(usize) -> Option<TelemetrySample>,
) -> Vec<(FrameRecord, [f64; 4])> {
    fly_with(&reference(), cfg, n, drift, telemetry)
}

/// [`fly`] with the runway image `r`.
fn fly_with(
    r: &RgbImage,
    cfg: Config,
    n: usize,
    drift: f64,
    telemetry: impl Fn(usize) -> Option<TelemetrySample>,
) -> Vec<(FrameRecord, [f64; 4])> {
    let lib = library(r, &cfg);
    let mut m = Monitor::new(cfg, lib, camera(), None).unwrap();
    let bg = background(7);
    let mut out = Vec::new();
    for i in 0..n {
        let t = i as f64 / n as f64;
        let scale = 0.9 + 0.4 * t;
        let cx = W as f64 / 2.0 + drift * i as f64;
        let (frame, truth) = compose(&bg, r, scale, cx, H as f64 / 2.0 + 10.0, 0.2);
        let rec = m.step(FrameInput {
            index: i as u64,
            time_s: i as f64 / 10.0,
            image: Some(&frame),
            telemetry: telemetry(i),
        });
        out.push((rec, truth));
    }
    out
}

#[test]
fn centred_approach_is_detected_tracked_and_lands() {
    check_centred_approach(&fly(Config::default(), 24, 0.0, |_| None));
}

#[test]
fn centred_approach_lands_with_surf_and_with_both_detectors() {
    for kind in [DetectorKind::Surf, DetectorKind::Both] {
        let mut cfg = Config::default();
        cfg.features.kind = kind;
        let recs = fly(cfg, 24, 0.0, |_| None);
        let inliers = recs.iter().filter_map(|(r, _)| r.inliers).max();
        assert!(
            inliers.is_some_and(|n| n >= 8),
            "{kind:?}: inliers {inliers:?}"
        );
        check_centred_approach(&recs);
    }
}

#[test]
fn a_library_built_for_another_detector_is_refused() {
    let r = reference();
    let lib = library(&r, &Config::default());
    let mut cfg = Config::default();
    cfg.features.kind = DetectorKind::Surf;
    let Err(err) = Monitor::new(cfg, lib, camera(), None) else {
        panic!("a SIFT library was taken with features.kind = surf");
    };
    let text = err.to_string();
    assert!(text.contains("sift") && text.contains("surf"), "{text}");
}

#[test]
fn centred_approach_over_a_real_orthophoto_lands() {
    let Some(dir) = glidepath_testkit::data_dir("ucmerced-runway") else {
        return;
    };
    let r = reference_from(&dir.join("runway01.png"));
    check_centred_approach(&fly_with(&r, Config::default(), 24, 0.0, |_| None));
}

/// What a centred 24-frame approach must give.
fn check_centred_approach(recs: &[(FrameRecord, [f64; 4])]) {
    for (r, t) in recs
        .iter()
        .filter(|_| std::env::var_os("GLIDEPATH_TEST_VERBOSE").is_some())
    {
        eprintln!(
            "{} {:?} {:?} truth {:?} inl {:?} {:?} {:.1}ms",
            r.frame, r.source, r.bbox, t, r.inliers, r.note, r.ms
        );
    }
    let detected = recs.iter().filter(|(r, _)| r.detected).count();
    assert!(detected >= 22, "detected on {detected} of 24 frames");
    let good = recs
        .iter()
        .filter(|(r, t)| r.bbox.is_some_and(|b| iou(&b, t) >= 0.5))
        .count();
    assert!(good >= 20, "IoU >= 0.5 on {good} of 24 frames");
    assert!(recs.iter().any(|(r, _)| r.source == Source::Detect));
    assert!(
        recs.iter().any(|(r, _)| r.source == Source::Track),
        "the tracker carried frames"
    );
    assert_eq!(recs.last().unwrap().0.decision, Decision::Land);
    // SIFT refinement happens on schedule, not on every frame.
    let detects = recs
        .iter()
        .filter(|(r, _)| r.source == Source::Detect)
        .count();
    assert!(detects <= 8, "{detects} detections in 24 frames");
}

#[test]
fn drifting_off_aborts_in_both_modes_with_either_tracker() {
    for (mode, planar) in [
        (DecisionMode::Default, true),
        (DecisionMode::Paper, true),
        (DecisionMode::Default, false),
        (DecisionMode::Paper, false),
    ] {
        let mut cfg = Config::default();
        cfg.decision.mode = mode;
        cfg.track.planar = planar;
        // The runway slides right: after ~12 frames the static point is left of the box.
        let recs = fly(cfg, 30, 6.0, |_| None);
        let last = &recs.last().unwrap().0;
        assert_eq!(
            last.decision,
            Decision::Abort,
            "{mode:?}, planar {planar}: counter {}",
            last.counter
        );
    }
}

#[test]
fn standby_until_landing_active_and_decode_failure_never_lands() {
    let r = reference();
    let cfg = Config::default();
    let lib = library(&r, &cfg);
    let mut m = Monitor::new(cfg, lib, camera(), None).unwrap();
    let bg = background(7);
    let (frame, _) = compose(&bg, &r, 1.0, W as f64 / 2.0, H as f64 / 2.0 + 10.0, 0.2);
    let sample = |t: f64, active: bool| TelemetrySample {
        time_s: t,
        lat_deg: 50.0,
        lon_deg: -1.0,
        alt_m: 100.0,
        roll_deg: 0.0,
        pitch_deg: 0.0,
        heading_deg: 90.0,
        ground_speed_mps: Some(30.0),
        track_deg: Some(90.0),
        landing_active: active,
    };
    let mut i = 0u64;
    let mut step = |m: &mut Monitor, img: Option<&RgbImage>, tel: Option<TelemetrySample>| {
        let t = i as f64 / 10.0;
        i += 1;
        m.step(FrameInput {
            index: i,
            time_s: t,
            image: img,
            telemetry: tel.map(|mut s| {
                s.time_s = t;
                s
            }),
        })
    };
    for _ in 0..3 {
        let r = step(&mut m, Some(&frame), Some(sample(0.0, false)));
        assert_eq!(r.decision, Decision::Standby);
        assert_eq!(r.source, Source::None, "no vision while inactive");
    }
    let mut last = Decision::Standby;
    for _ in 0..8 {
        last = step(&mut m, Some(&frame), Some(sample(0.0, true))).decision;
    }
    assert_eq!(last, Decision::Land);
    // A frame that failed to decode: skipped, said so, never LAND.
    let r = step(&mut m, None, Some(sample(0.0, true)));
    assert_ne!(r.decision, Decision::Land);
    assert!(
        r.note.as_deref().unwrap_or("").contains("decode"),
        "{:?}",
        r.note
    );
    // A telemetry gap after activation: STANDBY (the default gap action), never LAND.
    let r = step(&mut m, Some(&frame), None);
    assert_eq!(r.decision, Decision::Standby);
    assert!(
        r.note.as_deref().unwrap_or("").contains("telemetry"),
        "{:?}",
        r.note
    );
    // Telemetry back: LAND again.
    let r = step(&mut m, Some(&frame), Some(sample(0.0, true)));
    assert_eq!(r.decision, Decision::Land);
}

#[test]
fn blank_frames_give_no_detection_and_no_land() {
    let r = reference();
    let cfg = Config::default();
    let lib = library(&r, &cfg);
    let mut m = Monitor::new(cfg, lib, camera(), None).unwrap();
    let bg = background(3);
    for i in 0..6 {
        let rec = m.step(FrameInput {
            index: i,
            time_s: i as f64 / 10.0,
            image: Some(&bg),
            telemetry: None,
        });
        assert!(!rec.detected, "frame {i}: false detection {:?}", rec.bbox);
        assert_ne!(rec.decision, Decision::Land);
    }
}

#[test]
fn a_runway_leaving_through_the_side_is_followed_out_and_then_never_reported() {
    // The runway slides out through the right side of the frame: it is fully
    // gone after about frame 25. Boxes must follow it out, and nothing may be
    // reported once it has gone (a coasting box included).
    let recs = fly(Config::default(), 34, 10.0, |_| None);
    let mut gone = 0;
    for (r, t) in &recs {
        if std::env::var_os("GLIDEPATH_TEST_VERBOSE").is_some() {
            eprintln!(
                "{} {:?} {:?} truth {:?} {:?}",
                r.frame, r.source, r.bbox, t, r.note
            );
        }
        let visible = t[2] > t[0] && (t[2] - t[0]) * (t[3] - t[1]) >= 40.0;
        if !visible {
            gone += 1;
            assert!(
                !r.detected && r.bbox.is_none(),
                "frame {}: {:?} reported with the runway gone ({:?})",
                r.frame,
                r.bbox,
                r.note
            );
        }
    }
    assert!(gone >= 5, "the runway left the frame on only {gone} frames");
    let followed = recs
        .iter()
        .filter(|(r, t)| t[2] > t[0] && r.bbox.is_some_and(|b| iou(&b, t) >= 0.3))
        .count();
    assert!(followed >= 18, "followed on {followed} frames");
}

#[test]
fn a_track_left_behind_by_a_jump_gives_way_to_two_agreeing_detections() {
    // The scene jumps 120 px sideways at frame 10 (a gust yaws the camera)
    // while the box tracker stays where the runway was. No single detection
    // may overrule the track here (`override_inliers` out of reach), but two
    // detection attempts in a row that disagree with the track and agree with
    // each other replace it, long before the track's age limit would drop it.
    let mut cfg = Config::default();
    cfg.track.planar = false;
    cfg.track.override_inliers = usize::MAX;
    let r = reference();
    let lib = library(&r, &cfg);
    let max_age_frames = (cfg.track.max_age_s * 10.0) as u64;
    let mut m = Monitor::new(cfg, lib, camera(), None).unwrap();
    let bg = background(11);
    let mut recovered = None;
    for i in 0..30u64 {
        let cx = if i < 10 { 105.0 } else { 215.0 };
        let (frame, truth) = compose(&bg, &r, 0.9, cx, H as f64 / 2.0 + 10.0, 0.2);
        let rec = m.step(FrameInput {
            index: i,
            time_s: i as f64 / 10.0,
            image: Some(&frame),
            telemetry: None,
        });
        if std::env::var_os("GLIDEPATH_TEST_VERBOSE").is_some() {
            eprintln!(
                "{i} {:?} {:?} truth {truth:?} inl {:?} {:?}",
                rec.source, rec.bbox, rec.inliers, rec.note
            );
        }
        let right = rec.bbox.is_some_and(|b| iou(&b, &truth) >= 0.5);
        if i == 9 {
            assert!(
                right,
                "the runway is tracked before the jump: {:?}",
                rec.bbox
            );
        }
        if i >= 10 && right && recovered.is_none() {
            recovered = Some(i);
        }
        if let Some(k) = recovered {
            assert!(
                right,
                "frame {i}: lost again after recovering at {k}: {:?}",
                rec.bbox
            );
        }
    }
    // Detection runs on frame 10 (the refinement period) and, refused, again
    // on frame 11; without the rule the track holds until its age runs out.
    let k = recovered.expect("the runway was never found again after the jump");
    assert!(
        k <= 12,
        "found again only at frame {k} (the track's age limit is {max_age_frames} frames)"
    );
}

#[test]
fn a_cut_to_another_scene_drops_the_track_at_once() {
    // Ten frames of a tracked runway, then the video cuts to another view of
    // the ground with no runway in it (a camera restart, a splice). The box
    // tracker would hand on its last box; the view-continuity test must see
    // the jump on the first frame after it, and nothing may be reported.
    let mut cfg = Config::default();
    cfg.track.planar = false;
    let r = reference();
    let lib = library(&r, &cfg);
    let mut m = Monitor::new(cfg, lib, camera(), None).unwrap();
    let (bg, other) = (background(7), background(23));
    for i in 0..14u64 {
        let frame = if i < 10 {
            compose(&bg, &r, 0.9, W as f64 / 2.0, H as f64 / 2.0 + 10.0, 0.2).0
        } else {
            ground(&other, 0.0)
        };
        let rec = m.step(FrameInput {
            index: i,
            time_s: i as f64 / 10.0,
            image: Some(&frame),
            telemetry: None,
        });
        if i == 9 {
            assert_eq!(rec.source, Source::Track, "tracked before the cut");
            assert!(rec.bbox.is_some());
        }
        if i >= 10 {
            assert!(
                rec.bbox.is_none(),
                "frame {i}: {:?} carried across the cut ({:?})",
                rec.bbox,
                rec.note
            );
        }
        if i == 10 {
            assert_eq!(m.stats().content_jumps, 1, "{:?}", rec.note);
        }
    }
}

#[test]
fn fits_too_weak_to_stand_alone_are_left_to_the_pixels() {
    // No similarity fit may stand alone here (`min_runway_inliers` out of
    // reach): each is only kept for the photometric check, which must confirm
    // the true runway, find nothing on a frame without one, and give nothing
    // when switched off.
    let mut cfg = Config::default();
    cfg.run.stills = glidepath_monitor::Stills::Yes;
    cfg.detect.min_runway_inliers = 100_000;
    let r = reference();
    let bg = background(7);
    let (frame, truth) = compose(&bg, &r, 0.9, W as f64 / 2.0, H as f64 / 2.0 + 10.0, 0.0);
    let run = |cfg: &Config, img: &RgbImage| {
        let lib = library(&r, cfg);
        let mut m = Monitor::new(cfg.clone(), lib, camera(), None).unwrap();
        m.step(FrameInput {
            index: 0,
            time_s: 0.0,
            image: Some(img),
            telemetry: None,
        })
    };
    let rec = run(&cfg, &frame);
    assert!(
        rec.bbox.is_some_and(|b| iou(&b, &truth) >= 0.5),
        "{:?} against {truth:?} ({:?})",
        rec.bbox,
        rec.note
    );
    let empty = run(&cfg, &ground(&bg, 0.0));
    assert!(empty.bbox.is_none(), "{:?} ({:?})", empty.bbox, empty.note);
    // Weak fits off, and the picture search (which can find this runway
    // by its picture alone) off too: nothing else places it.
    cfg.detect.weak_min_inliers = 0;
    cfg.detect.search_min_ncc = 0.0;
    let off = run(&cfg, &frame);
    assert!(off.bbox.is_none(), "{:?} ({:?})", off.bbox, off.note);
}
