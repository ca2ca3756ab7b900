//! Criterion benches: SIFT on a 1280×720 real frame (graf1 resized), 2-NN matching of
//! 500 × 2000 descriptors, and homography estimation. The comparison against OpenCV is
//! `bench/features_compare.sh`. The SIFT and matching benches need graf1, which is not
//! part of the repository: set `GLIDEPATH_DATA` to the folder holding `graf/`; without
//! it they are skipped (the homography bench needs no data).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{criterion_group, criterion_main, Criterion};
use glidepath_features::{
    find_homography, match_descriptors, rgb_to_gray, RansacParams, Sift, SiftParams,
};

/// graf1 resized to 1280×720, or `None` (said so) without `GLIDEPATH_DATA`.
fn frame() -> Option<image::GrayImage> {
    let data = glidepath_testkit::data_dir("graf")?;
    let g = rgb_to_gray(&image::open(data.join("graf1.png")).unwrap().to_rgb8());
    Some(image::imageops::resize(
        &g,
        1280,
        720,
        image::imageops::FilterType::Triangle,
    ))
}

fn sift(c: &mut Criterion) {
    let Some(img) = frame() else {
        return;
    };
    let mut g = c.benchmark_group("sift_1280x720");
    g.sample_size(10);
    for (name, up) in [("upsampled", true), ("no_upsample", false)] {
        let mut s = Sift::new(SiftParams {
            upsample: up,
            ..SiftParams::default()
        });
        g.bench_function(name, |b| {
            b.iter(|| s.detect_and_compute(&img, None).unwrap())
        });
    }
    g.finish();
}

fn matching(c: &mut Criterion) {
    let Some(img) = frame() else {
        return;
    };
    let mut s = Sift::new(SiftParams::default());
    let f = s.detect_and_compute(&img, None).unwrap();
    let q: Vec<[u8; 128]> = f.descriptors.iter().step_by(3).take(500).copied().collect();
    let t: Vec<[u8; 128]> = f.descriptors.iter().rev().take(2000).copied().collect();
    c.bench_function("match_500x2000", |b| {
        b.iter(|| match_descriptors(&q, &t, 0.75, false))
    });
    c.bench_function("match_500x2000_mutual", |b| {
        b.iter(|| match_descriptors(&q, &t, 0.75, true))
    });
}

fn homography(c: &mut Criterion) {
    // 500 correspondences, 50% outliers.
    let h = [[0.9, 0.1, 20.0], [-0.05, 1.1, 5.0], [1e-4, 2e-4, 1.0]];
    let mut state = 7u64;
    let mut rnd = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut src = Vec::new();
    let mut dst = Vec::new();
    for i in 0..500 {
        let p = [rnd() * 800.0, rnd() * 600.0];
        let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
        let q = [
            (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
            (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
        ];
        src.push(p);
        dst.push(if i % 2 == 0 {
            q
        } else {
            [rnd() * 800.0, rnd() * 600.0]
        });
    }
    c.bench_function("homography_500_half_outliers", |b| {
        b.iter(|| find_homography(&src, &dst, &RansacParams::default()).unwrap())
    });
}

criterion_group!(benches, sift, matching, homography);
criterion_main!(benches);
