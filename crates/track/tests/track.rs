#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Behaviour of the trackers on small synthetic sequences.

use glidepath_track::{create, Rect, TrackError, TrackerKind};
use image::{Rgb, RgbImage};

fn hash(x: i64, y: i64, s: u64) -> f32 {
    let mut h = (x as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (y as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ s.wrapping_mul(0x1656_67B1_9E37_79F9);
    h ^= h >> 29;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 32;
    (h & 0xFFFF) as f32 / 65535.0
}

/// Smooth value noise with cells of `period` pixels.
fn noise(x: f32, y: f32, period: f32, s: u64) -> f32 {
    let (u, v) = (x / period, y / period);
    let (i, j) = (u.floor(), v.floor());
    let (a, b) = (u - i, v - j);
    let (i, j) = (i as i64, j as i64);
    let l = |p: f32, q: f32, t: f32| p + (q - p) * t;
    l(
        l(hash(i, j, s), hash(i + 1, j, s), a),
        l(hash(i, j + 1, s), hash(i + 1, j + 1, s), a),
        b,
    )
}

/// A frame: textured background, a differently textured target filling `t` (texture in target
/// coordinates, so it scales with the box).
fn frame(w: u32, h: u32, t: Rect) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let (xf, yf) = (x as f32, y as f32);
        let inside = xf >= t.x && xf < t.x + t.w && yf >= t.y && yf < t.y + t.h;
        if inside {
            let u = (xf - t.x) / t.w * 8.0;
            let v = (yf - t.y) / t.h * 8.0;
            let n = noise(u * 4.0, v * 4.0, 3.0, 7);
            let chk = if ((u as i32) + (v as i32)) % 2 == 0 {
                0.8
            } else {
                0.2
            };
            let g = 0.6 * chk + 0.4 * n;
            Rgb([(255.0 * g) as u8, (210.0 * g) as u8, (120.0 * n) as u8 + 30])
        } else {
            let n = 0.6 * noise(xf, yf, 9.0, 1) + 0.4 * noise(xf, yf, 3.0, 2);
            let g = (100.0 + 50.0 * n) as u8;
            Rgb([g / 2 + 40, g, g / 2 + 20])
        }
    })
}

fn centre_err(a: Rect, b: Rect) -> f32 {
    let (ax, ay) = a.center();
    let (bx, by) = b.center();
    ((ax - bx).powi(2) + (ay - by).powi(2)).sqrt()
}

#[test]
fn translating_patch_is_followed_by_every_tracker() {
    for kind in [TrackerKind::Csrt, TrackerKind::Kcf, TrackerKind::Mosse] {
        let mut tr = create(kind);
        let mut t = Rect {
            x: 60.0,
            y: 50.0,
            w: 32.0,
            h: 24.0,
        };
        tr.init(&frame(200, 160, t), t).unwrap();
        for i in 0..10 {
            t.x += 3.0;
            t.y += if i % 2 == 0 { 2.0 } else { -1.0 };
            let out = tr.update(&frame(200, 160, t)).unwrap();
            let e = centre_err(out.rect, t);
            assert!(!out.lost, "{} lost at frame {i}", tr.name());
            assert!(e < 3.0, "{} off by {e} px at frame {i}", tr.name());
        }
    }
}

#[test]
fn box_growing_five_percent_a_frame_is_followed() {
    let mut tr = create(TrackerKind::Csrt);
    let (cx, cy) = (110.0f32, 90.0f32);
    let mk = |s: f32| Rect {
        x: cx - 20.0 * s,
        y: cy - 12.0 * s,
        w: 40.0 * s,
        h: 24.0 * s,
    };
    let mut t = mk(1.0);
    tr.init(&frame(240, 200, t), t).unwrap();
    let mut s = 1.0;
    for i in 0..12 {
        s *= 1.05;
        t = mk(s);
        let out = tr.update(&frame(240, 200, t)).unwrap();
        assert!(!out.lost, "lost at frame {i}");
        assert!(
            out.rect.iou(&t) > 0.6,
            "iou {} at frame {i}: {:?} vs {:?}",
            out.rect.iou(&t),
            out.rect,
            t
        );
    }
    let out_w = tr.update(&frame(240, 200, t)).unwrap().rect.w;
    assert!((out_w / t.w - 1.0).abs() < 0.15, "width {out_w} vs {}", t.w);
}

#[test]
fn thin_small_box_is_followed() {
    for kind in [TrackerKind::Csrt, TrackerKind::Mosse] {
        let mut tr = create(kind);
        let mut t = Rect {
            x: 70.0,
            y: 60.0,
            w: 10.0,
            h: 40.0,
        };
        tr.init(&frame(200, 160, t), t).unwrap();
        for i in 0..10 {
            t.x += 1.5;
            t.y -= 1.0;
            let out = tr.update(&frame(200, 160, t)).unwrap();
            let e = centre_err(out.rect, t);
            assert!(e < 3.0, "{} off by {e} px at frame {i}", tr.name());
            assert!(
                out.rect.iou(&t) > 0.5,
                "{} iou {}",
                tr.name(),
                out.rect.iou(&t)
            );
        }
    }
}

#[test]
fn loss_is_reported_on_black_saturated_and_sustained_noise_frames() {
    for kind in [TrackerKind::Csrt, TrackerKind::Kcf, TrackerKind::Mosse] {
        let mut tr = create(kind);
        let mut t = Rect {
            x: 60.0,
            y: 50.0,
            w: 32.0,
            h: 24.0,
        };
        tr.init(&frame(200, 160, t), t).unwrap();
        for _ in 0..6 {
            t.x += 2.0;
            let ok = tr.update(&frame(200, 160, t)).unwrap();
            assert!(!ok.lost && ok.confidence.is_finite());
        }
        let f0 = frame(200, 160, t);
        let black = RgbImage::new(200, 160);
        let white = RgbImage::from_pixel(200, 160, Rgb([255, 255, 255]));
        let noisy = RgbImage::from_fn(200, 160, |x, y| {
            let v = (hash(x as i64, y as i64, 99) * 255.0) as u8;
            Rgb([v, v, v])
        });
        for (name, f) in [("black", &black), ("saturated", &white)] {
            let out = tr.update(f).unwrap();
            assert!(
                out.lost,
                "{} not lost on {name} (confidence {})",
                tr.name(),
                out.confidence
            );
            assert!(out.confidence.is_finite() && out.rect.x.is_finite() && out.rect.w.is_finite());
        }
        // an unrelated (noise) frame is a low-confidence frame: bridged briefly, reported lost
        // when it lasts, without moving the box to a finite-but-wrong place
        let mut lost = false;
        for _ in 0..12 {
            let out = tr.update(&noisy).unwrap();
            assert!(out.confidence.is_finite() && out.rect.x.is_finite() && out.rect.w.is_finite());
            lost |= out.lost;
        }
        assert!(lost, "{} not lost on 12 noise frames", tr.name());
        // the target comes back: tracking resumes at the same place within a few frames
        let mut back = tr.update(&f0).unwrap();
        for _ in 0..2 {
            if !back.lost {
                break;
            }
            back = tr.update(&f0).unwrap();
        }
        assert!(!back.lost, "{} did not re-acquire", tr.name());
        assert!(centre_err(back.rect, t) < 2.0);
    }
}

#[test]
fn bad_input_gives_errors() {
    let t = Rect {
        x: 60.0,
        y: 50.0,
        w: 32.0,
        h: 24.0,
    };
    let f0 = frame(200, 160, t);
    for kind in [TrackerKind::Csrt, TrackerKind::Kcf, TrackerKind::Mosse] {
        let mut tr = create(kind);
        assert!(matches!(tr.update(&f0), Err(TrackError::NotInitialised)));
        for bad in [
            Rect { w: 0.0, ..t },
            Rect { h: 0.0, ..t },
            Rect { x: 500.0, ..t },
            Rect {
                x: -30.0,
                y: -20.0,
                ..t
            },
            Rect { x: f32::NAN, ..t },
        ] {
            assert!(
                matches!(tr.init(&f0, bad), Err(TrackError::BadBox(_))),
                "{bad:?}"
            );
        }
        tr.init(&f0, t).unwrap();
        let small = RgbImage::new(100, 80);
        assert!(matches!(
            tr.update(&small),
            Err(TrackError::FrameSize { got_w: 100, .. })
        ));
    }
}

/// `frame` with a flat grey occluder over `occ` drawn on top.
fn occluded(w: u32, h: u32, t: Rect, occ: Rect) -> RgbImage {
    let mut f = frame(w, h, t);
    for y in 0..h {
        for x in 0..w {
            let (xf, yf) = (x as f32, y as f32);
            if xf >= occ.x && xf < occ.x + occ.w && yf >= occ.y && yf < occ.y + occ.h {
                let n = noise(xf, yf, 5.0, 11);
                let g = (60.0 + 80.0 * n) as u8;
                f.put_pixel(x, y, Rgb([g, g / 2 + 50, 160]));
            }
        }
    }
    f
}

#[test]
fn short_partial_occlusion_is_bridged_without_reporting_loss() {
    for kind in [TrackerKind::Csrt, TrackerKind::Kcf, TrackerKind::Mosse] {
        let mut tr = create(kind);
        let mut t = Rect {
            x: 40.0,
            y: 60.0,
            w: 40.0,
            h: 30.0,
        };
        tr.init(&frame(240, 180, t), t).unwrap();
        for i in 0..24 {
            t.x += 2.0;
            // frames 8..14: an occluder covers the left 40-50 % of the target
            let f = if (8..14).contains(&i) {
                let occ = Rect {
                    x: t.x - 10.0,
                    y: t.y - 8.0,
                    w: 10.0 + t.w * (0.4 + 0.02 * (i - 8) as f32),
                    h: t.h + 16.0,
                };
                occluded(240, 180, t, occ)
            } else {
                frame(240, 180, t)
            };
            let out = tr.update(&f).unwrap();
            assert!(!out.lost, "{} reported lost at frame {i}", tr.name());
            let e = centre_err(out.rect, t);
            assert!(e < 8.0, "{} off by {e} px at frame {i}", tr.name());
        }
        let out = tr.update(&frame(240, 180, t)).unwrap();
        assert!(
            out.rect.iou(&t) > 0.6,
            "{} iou {}",
            tr.name(),
            out.rect.iou(&t)
        );
    }
}

#[test]
fn sustained_disappearance_is_reported_lost_and_box_is_kept_finite() {
    for kind in [TrackerKind::Csrt, TrackerKind::Kcf, TrackerKind::Mosse] {
        let mut tr = create(kind);
        let mut t = Rect {
            x: 60.0,
            y: 50.0,
            w: 32.0,
            h: 24.0,
        };
        tr.init(&frame(200, 160, t), t).unwrap();
        for _ in 0..8 {
            t.x += 2.0;
            assert!(!tr.update(&frame(200, 160, t)).unwrap().lost);
        }
        // the target is gone: the background alone, for 30 frames
        let gone = Rect { x: -500.0, ..t };
        let mut lost_at = None;
        for i in 0..30 {
            let out = tr.update(&frame(200, 160, gone)).unwrap();
            assert!(out.rect.x.is_finite() && out.rect.w > 0.0);
            if out.lost && lost_at.is_none() {
                lost_at = Some(i);
            }
            if let Some(l) = lost_at {
                // once lost for good, it stays lost while the target is away
                assert!(out.lost || i <= l, "{} un-lost at {i}", tr.name());
            }
        }
        assert!(lost_at.is_some(), "{} never reported the loss", tr.name());
    }
}

/// The monitor's pattern: init on a detected far runway (a 10x40 px strip), then update
/// each frame while it grows 5 % a frame and drifts. KCF is left out: its scale filter lags
/// this growth (mean IoU about 0.3; docs/track.md).
#[test]
fn thin_strip_growing_five_percent_a_frame_is_followed() {
    for kind in [TrackerKind::Csrt, TrackerKind::Mosse] {
        for (w0, h0) in [(10.0f32, 40.0f32), (40.0, 10.0)] {
            let mut tr = create(kind);
            let (mut cx, mut cy) = (150.0f32, 110.0f32);
            let mk = |cx: f32, cy: f32, s: f32| Rect {
                x: cx - 0.5 * w0 * s,
                y: cy - 0.5 * h0 * s,
                w: w0 * s,
                h: h0 * s,
            };
            let mut t = mk(cx, cy, 1.0);
            tr.init(&frame(320, 240, t), t).unwrap();
            let mut s = 1.0f32;
            let mut ious = Vec::new();
            for i in 0..20 {
                s *= 1.05;
                cx += 1.0;
                cy += 0.5;
                t = mk(cx, cy, s);
                let out = tr.update(&frame(320, 240, t)).unwrap();
                assert!(!out.lost, "{} {w0}x{h0} lost at frame {i}", tr.name());
                assert!(
                    centre_err(out.rect, t) < 0.25 * t.w.max(t.h),
                    "{} {w0}x{h0} off by {} px at frame {i}",
                    tr.name(),
                    centre_err(out.rect, t)
                );
                ious.push(out.rect.iou(&t));
            }
            let mean = ious.iter().sum::<f32>() / ious.len() as f32;
            assert!(mean > 0.45, "{} {w0}x{h0} mean iou {mean}", tr.name());
            // the box grew with the strip (7x in area over 20 frames; the scale filter lags
            // such fast growth, the monitor's detections re-seed it)
            let last = tr.update(&frame(320, 240, t)).unwrap().rect;
            assert!(
                last.w * last.h > 1.5 * w0 * h0,
                "{} {w0}x{h0} did not grow",
                tr.name()
            );
        }
    }
}
