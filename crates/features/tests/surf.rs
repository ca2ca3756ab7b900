//! SURF on synthetic images whose answers are known: a Gaussian blob comes out where it
//! is and at the scale the filter sizes predict, a 90° turn of the image turns the
//! orientation by 90° and keeps the descriptors, a brightness change keeps the
//! descriptors, and degenerate images are handled without panics.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_features::surf::integral::Integral;
use glidepath_features::{
    match_descriptors, match_descriptors_signed, FeatureError, Features, Roi, Surf, SurfParams,
};
use image::GrayImage;
use proptest::prelude::*;

/// A dark image with one bright Gaussian blob of `sigma` at `(cx, cy)`.
fn blob(w: u32, h: u32, cx: f32, cy: f32, sigma: f32) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        let d2 = (x as f32 - cx).powi(2) + (y as f32 - cy).powi(2);
        image::Luma([(20.0 + 220.0 * (-d2 / (2.0 * sigma * sigma)).exp()).round() as u8])
    })
}

/// A deterministic texture of random blobs of many sizes.
fn texture(w: u32, h: u32, seed: u64) -> GrayImage {
    let mut s = seed;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let blobs: Vec<(f32, f32, f32, f32)> = (0..160)
        .map(|_| {
            let x = next() * w as f32;
            let y = next() * h as f32;
            let sg = 1.5 + 10.0 * next() * next();
            let a = (next() - 0.5) * 180.0;
            (x, y, sg, a)
        })
        .collect();
    let mut f = vec![110f32; (w * h) as usize];
    for &(bx, by, sg, a) in &blobs {
        let r = (3.5 * sg).ceil() as i64;
        for y in (by as i64 - r).max(0)..(by as i64 + r).min(h as i64) {
            for x in (bx as i64 - r).max(0)..(bx as i64 + r).min(w as i64) {
                let d2 = (x as f32 - bx).powi(2) + (y as f32 - by).powi(2);
                f[(y * w as i64 + x) as usize] += a * (-d2 / (2.0 * sg * sg)).exp();
            }
        }
    }
    GrayImage::from_raw(
        w,
        h,
        f.iter()
            .map(|v| v.round().clamp(0.0, 255.0) as u8)
            .collect(),
    )
    .unwrap()
}

/// The float L2 distance of two quantised SURF descriptors.
fn dist(a: &[u8; 128], b: &[u8; 128]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f32::from(x) - f32::from(y)).powi(2))
        .sum::<f32>()
        .sqrt()
        / 255.0
}

#[test]
fn a_blob_is_found_at_its_place_and_the_scale_its_filter_predicts() {
    let mut ratios = Vec::new();
    for sigma in [2.6f32, 3.2, 4.0, 5.0, 6.4, 7.0] {
        let (cx, cy) = (100.3f32, 95.6f32);
        let img = blob(200, 190, cx, cy, sigma);
        let f = Surf::new(SurfParams::default())
            .detect_and_compute_signed(&img, None)
            .unwrap();
        let best = f
            .features
            .keypoints
            .iter()
            .zip(&f.laplacian)
            .max_by(|a, b| a.0.response.total_cmp(&b.0.response))
            .unwrap_or_else(|| panic!("σ {sigma}: nothing detected"));
        let (k, &lap) = best;
        // s = 1.2 L / 9; the scale-normalised determinant peaks at s = σ.
        let s = 1.2 * k.size / 9.0;
        eprintln!(
            "σ {sigma}: at ({:.2}, {:.2}) L {:.2} s {s:.3}",
            k.x, k.y, k.size
        );
        assert!(
            (k.x - cx).abs() < 0.5 && (k.y - cy).abs() < 0.5,
            "σ {sigma}: {k:?}"
        );
        ratios.push(s / sigma);
        assert_eq!(lap, -1, "a bright blob has a negative Laplacian");
    }
    // The box filters peak at a fixed fraction of the blob's σ at every scale (scale
    // covariance)...
    let mean = ratios.iter().sum::<f32>() / ratios.len() as f32;
    for r in &ratios {
        assert!((r / mean - 1.0).abs() < 0.08, "s/σ {ratios:?}");
    }
    // ... and that fraction is not 1: with the paper's calibration (9 × 9 ↔ σ = 1.2) and
    // area normalisation the determinant of a Gaussian blob of σ peaks at
    // s = 1.2 L / 9 ≈ 0.73 σ (the box lobes are wider than the Gaussian's).
    assert!((0.66..0.80).contains(&mean), "s/σ {ratios:?}");
    // A dark blob on a bright background: the same place and scale, the other sign.
    let mut img = blob(120, 120, 60.0, 60.0, 3.2);
    image::imageops::invert(&mut img);
    let f = Surf::new(SurfParams::default())
        .detect_and_compute_signed(&img, None)
        .unwrap();
    let i = (0..f.laplacian.len())
        .max_by(|&a, &b| {
            f.features.keypoints[a]
                .response
                .total_cmp(&f.features.keypoints[b].response)
        })
        .unwrap();
    assert_eq!(f.laplacian[i], 1);
    assert!((1.2 * f.features.keypoints[i].size / 9.0 / 3.2 / mean - 1.0).abs() < 0.08);
}

/// Pairs (i in a, j in b) of keypoints at the same place after `map`, and of equal size.
fn pairs(a: &Features, b: &Features, map: impl Fn(f32, f32) -> (f32, f32)) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    for (i, k) in a.keypoints.iter().enumerate() {
        let (x, y) = map(k.x, k.y);
        if let Some(j) = b.keypoints.iter().position(|q| {
            (q.x - x).hypot(q.y - y) < 0.05 && (q.size - k.size).abs() < 0.05 * k.size
        }) {
            out.push((i, j));
        }
    }
    out
}

fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

#[test]
fn a_quarter_turn_turns_the_orientation_and_keeps_the_descriptor() {
    // (h − 1) and (w − 1) multiples of 8 keep every octave's sampling grid on itself.
    let img = texture(241, 201, 7);
    // image's rotate90 is clockwise on screen: pixel (x, y) goes to (h − 1 − y, x), so
    // a direction (dx, dy) becomes (−dy, dx), +90° in image axes.
    let rot = image::imageops::rotate90(&img);
    let h = img.height() as f32;
    for extended in [false, true] {
        let mut surf = Surf::new(SurfParams {
            extended,
            hessian_threshold: 20.0,
            ..SurfParams::default()
        });
        let a = surf.detect_and_compute(&img, None).unwrap();
        let b = surf.detect_and_compute(&rot, None).unwrap();
        assert!(a.keypoints.len() > 50, "{} keypoints", a.keypoints.len());
        let p = pairs(&a, &b, |x, y| (h - 1.0 - y, x));
        assert!(
            p.len() * 10 >= a.keypoints.len() * 9,
            "{} of {} keypoints found again",
            p.len(),
            a.keypoints.len()
        );
        let mut turned = 0;
        let mut same = 0;
        for &(i, j) in &p {
            let want = (a.keypoints[i].angle + 90.0).rem_euclid(360.0);
            if angle_diff(b.keypoints[j].angle, want) < 3.0 {
                turned += 1;
            }
            if dist(&a.descriptors[i], &b.descriptors[j]) < 0.05 {
                same += 1;
            }
        }
        assert!(
            turned * 10 >= p.len() * 9,
            "{turned} of {} turned by 90°",
            p.len()
        );
        assert!(
            same * 10 >= p.len() * 9,
            "{same} of {} kept their descriptor",
            p.len()
        );
        // And they match one another.
        let m = match_descriptors(&a.descriptors, &b.descriptors, 0.8, false);
        let right = m.iter().filter(|m| p.contains(&(m.query, m.train))).count();
        assert!(
            right * 10 >= p.len() * 8,
            "{right} right matches of {}",
            p.len()
        );
    }
    // Upright SURF: every angle is 0.
    let u = Surf::new(SurfParams {
        upright: true,
        ..SurfParams::default()
    })
    .detect_and_compute(&img, None)
    .unwrap();
    assert!(!u.keypoints.is_empty() && u.keypoints.iter().all(|k| k.angle == 0.0));
}

#[test]
fn brightness_and_contrast_leave_the_descriptors_nearly_unchanged() {
    let img = texture(240, 200, 11);
    let dim = GrayImage::from_fn(240, 200, |x, y| {
        image::Luma([(0.7 * f32::from(img.get_pixel(x, y)[0]) + 30.0).round() as u8])
    });
    let mut surf = Surf::new(SurfParams {
        hessian_threshold: 20.0,
        ..SurfParams::default()
    });
    let a = surf.detect_and_compute(&img, None).unwrap();
    let b = surf.detect_and_compute(&dim, None).unwrap();
    let p = pairs(&a, &b, |x, y| (x, y));
    assert!(p.len() >= 40, "{} common keypoints", p.len());
    let mean: f32 = p
        .iter()
        .map(|&(i, j)| dist(&a.descriptors[i], &b.descriptors[j]))
        .sum::<f32>()
        / p.len() as f32;
    // Unrelated descriptors are far apart.
    let other: f32 = p
        .windows(2)
        .map(|w| dist(&a.descriptors[w[0].0], &a.descriptors[w[1].0]))
        .sum::<f32>()
        / (p.len() - 1) as f32;
    assert!(mean < 0.08, "mean distance {mean} (unrelated {other})");
    assert!(other > 0.5, "unrelated {other}");
    let angles = p
        .iter()
        .filter(|&&(i, j)| angle_diff(a.keypoints[i].angle, b.keypoints[j].angle) < 2.0)
        .count();
    assert!(angles * 10 >= p.len() * 9, "{angles} of {}", p.len());
}

#[test]
fn degenerate_images_and_options_do_not_panic() {
    let mut surf = Surf::new(SurfParams::default());
    assert!(matches!(
        surf.detect_and_compute(&GrayImage::new(0, 0), None),
        Err(FeatureError::BadImage(_))
    ));
    assert!(surf
        .detect_and_compute(&GrayImage::new(0, 7), None)
        .is_err());
    for (w, h) in [(1, 1), (2, 3), (8, 8), (9, 9), (20, 3), (21, 21), (40, 40)] {
        let img = texture(w, h, 3);
        let f = surf.detect_and_compute(&img, None).unwrap();
        assert_eq!(f.keypoints.len(), f.descriptors.len());
        let f = surf
            .detect_and_compute(
                &img,
                Some(Roi {
                    x0: 5,
                    y0: 5,
                    x1: 1000,
                    y1: 2,
                }),
            )
            .unwrap();
        assert!(f.keypoints.is_empty());
    }
    // A flat image has no blobs.
    let flat = GrayImage::from_pixel(64, 64, image::Luma([128]));
    assert!(surf
        .detect_and_compute(&flat, None)
        .unwrap()
        .keypoints
        .is_empty());
    for bad in [
        SurfParams {
            intervals: 2,
            ..SurfParams::default()
        },
        SurfParams {
            octaves: 0,
            ..SurfParams::default()
        },
        SurfParams {
            init_step: 0,
            ..SurfParams::default()
        },
        SurfParams {
            hessian_threshold: f32::NAN,
            ..SurfParams::default()
        },
    ] {
        let r = Surf::new(bad.clone()).detect_and_compute(&texture(64, 64, 1), None);
        assert!(matches!(r, Err(FeatureError::BadImage(_))), "{bad:?}");
    }
}

#[test]
fn roi_and_budget() {
    let img = texture(240, 200, 5);
    let mut surf = Surf::new(SurfParams::default());
    let all = surf.detect_and_compute(&img, None).unwrap();
    let roi = Roi {
        x0: 60,
        y0: 50,
        x1: 180,
        y1: 150,
    };
    let inside = surf.detect_and_compute(&img, Some(roi)).unwrap();
    assert!(!inside.keypoints.is_empty());
    for k in &inside.keypoints {
        let (x, y) = ((k.x + 0.5).floor(), (k.y + 0.5).floor());
        assert!(
            (60.0..180.0).contains(&x) && (50.0..150.0).contains(&y),
            "{k:?}"
        );
    }
    // Keypoints deep inside, of the first two octaves' sizes, are found as on the whole
    // image (the octaves sample the same pixels).
    let deep: Vec<_> = all
        .keypoints
        .iter()
        .filter(|k| k.x > 90.0 && k.x < 150.0 && k.y > 80.0 && k.y < 120.0 && k.size < 30.0)
        .collect();
    assert!(!deep.is_empty());
    for k in &deep {
        assert!(
            inside
                .keypoints
                .iter()
                .any(|q| (q.x - k.x).hypot(q.y - k.y) < 1e-3
                    && q.size == k.size
                    && q.response == k.response
                    && q.angle == k.angle),
            "{k:?}"
        );
    }
    let mut budget = Surf::new(SurfParams {
        max_features: Some(25),
        ..SurfParams::default()
    });
    let best = budget.detect_and_compute(&img, None).unwrap();
    assert_eq!(best.keypoints.len(), 25);
    let mut r: Vec<f32> = all.keypoints.iter().map(|k| k.response).collect();
    r.sort_by(|a, b| b.total_cmp(a));
    let weakest = best
        .keypoints
        .iter()
        .map(|k| k.response)
        .fold(f32::INFINITY, f32::min);
    assert_eq!(weakest, r[24]);
    // Deterministic across calls with reused buffers.
    assert_eq!(surf.detect_and_compute(&img, None).unwrap(), all);
}

#[test]
fn signed_matching_compares_equal_signs_only() {
    let img = texture(240, 200, 9);
    let rot = image::imageops::rotate90(&img);
    let mut surf = Surf::new(SurfParams::default());
    let a = surf.detect_and_compute_signed(&img, None).unwrap();
    let b = surf.detect_and_compute_signed(&rot, None).unwrap();
    assert!(a.laplacian.iter().any(|&s| s < 0) && a.laplacian.iter().any(|&s| s > 0));
    let m = match_descriptors_signed(
        &a.features.descriptors,
        &a.laplacian,
        &b.features.descriptors,
        &b.laplacian,
        0.8,
        false,
    );
    assert!(!m.is_empty());
    assert!(m.windows(2).all(|w| w[0].query < w[1].query));
    for x in &m {
        assert_eq!(a.laplacian[x.query], b.laplacian[x.train]);
    }
    // With all signs equal it is plain matching.
    let plain = match_descriptors(&a.features.descriptors, &b.features.descriptors, 0.8, false);
    let ones_a = vec![1i8; a.laplacian.len()];
    let ones_b = vec![1i8; b.laplacian.len()];
    let same = match_descriptors_signed(
        &a.features.descriptors,
        &ones_a,
        &b.features.descriptors,
        &ones_b,
        0.8,
        false,
    );
    assert_eq!(plain, same);
}

#[test]
fn surf_has_its_own_cache_fingerprint() {
    use glidepath_features::{SIFT_FINGERPRINT, SURF_FINGERPRINT};
    for f in [SIFT_FINGERPRINT, SURF_FINGERPRINT] {
        assert_eq!(f.len(), 16);
        assert!(f.chars().all(|c| c.is_ascii_hexdigit()), "{f}");
    }
    assert_ne!(SIFT_FINGERPRINT, SURF_FINGERPRINT);
}

proptest! {
    #[test]
    fn integral_box_sums_equal_brute_force(
        w in 1usize..24,
        h in 1usize..24,
        seed in any::<u64>(),
        bx in (-4i64..28, -4i64..28, -4i64..28, -4i64..28),
    ) {
        let mut s = seed | 1;
        let g: Vec<u8> = (0..w * h)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 56) as u8
            })
            .collect();
        let ii = Integral::new(&g, w, h);
        let (x0, y0, x1, y1) = bx;
        let mut want = 0u32;
        for y in y0.max(0)..y1.min(h as i64) {
            for x in x0.max(0)..x1.min(w as i64) {
                want += u32::from(g[y as usize * w + x as usize]);
            }
        }
        prop_assert_eq!(ii.sum(x0, y0, x1, y1), want);
    }
}
