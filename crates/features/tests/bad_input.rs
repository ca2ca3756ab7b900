//! Bad and degenerate input: nothing panics, nothing is NaN, errors say why.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_features::{
    find_homography, match_descriptors, FeatureError, RansacParams, Roi, Sift, SiftParams,
};
use image::GrayImage;

#[test]
fn empty_image_is_a_clear_error() {
    let mut s = Sift::default();
    let e = s
        .detect_and_compute(&GrayImage::new(0, 0), None)
        .unwrap_err();
    assert!(matches!(e, FeatureError::BadImage(_)), "{e}");
    assert!(e.to_string().contains("0×0"), "{e}");
    assert!(s.detect_and_compute(&GrayImage::new(0, 10), None).is_err());
}

#[test]
fn tiny_and_uniform_images_give_no_keypoints() {
    for up in [true, false] {
        let mut s = Sift::new(SiftParams {
            upsample: up,
            ..SiftParams::default()
        });
        for (w, h) in [(1, 1), (2, 1), (1, 7), (3, 3), (11, 11), (17, 40)] {
            let f = s
                .detect_and_compute(&GrayImage::from_pixel(w, h, image::Luma([200])), None)
                .unwrap();
            assert!(f.keypoints.is_empty());
        }
        for v in [0u8, 255] {
            let f = s
                .detect_and_compute(&GrayImage::from_pixel(300, 200, image::Luma([v])), None)
                .unwrap();
            assert!(f.keypoints.is_empty() && f.descriptors.is_empty());
        }
    }
}

#[test]
fn small_textured_image_is_finite() {
    let img = GrayImage::from_fn(40, 30, |x, y| {
        image::Luma([((x * 37 + y * 91) % 256) as u8])
    });
    let mut s = Sift::default();
    let f = s.detect_and_compute(&img, None).unwrap();
    for k in &f.keypoints {
        assert!([k.x, k.y, k.size, k.angle, k.response]
            .iter()
            .all(|v| v.is_finite()));
    }
    // Region of interest outside the image, or empty: no keypoints, no error.
    let out = Roi {
        x0: 100,
        y0: 100,
        x1: 200,
        y1: 200,
    };
    assert!(s
        .detect_and_compute(&img, Some(out))
        .unwrap()
        .keypoints
        .is_empty());
    let empty = Roi {
        x0: 10,
        y0: 10,
        x1: 10,
        y1: 20,
    };
    assert!(s
        .detect_and_compute(&img, Some(empty))
        .unwrap()
        .keypoints
        .is_empty());
}

#[test]
fn homography_needs_four_good_points() {
    let p = RansacParams::default();
    for n in 0..4 {
        let pts: Vec<[f64; 2]> = (0..n).map(|i| [i as f64, (i * i) as f64]).collect();
        let e = find_homography(&pts, &pts, &p).unwrap_err();
        assert!(e.to_string().starts_with("no homography"), "{e}");
    }
    // Collinear in one view only.
    let src: Vec<[f64; 2]> = (0..10)
        .map(|i| [i as f64 * 10.0, (i % 3) as f64 * 7.0])
        .collect();
    let dst: Vec<[f64; 2]> = (0..10).map(|i| [i as f64, 5.0]).collect();
    assert!(find_homography(&src, &dst, &p).is_err());
    // Four points, three of them collinear.
    let src = vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 5.0]];
    assert!(find_homography(&src, &src, &p).is_err());
}

#[test]
fn matching_degenerate_sets() {
    let z = vec![[0u8; 128]; 5];
    // All-equal train descriptors: the ratio test rejects everything.
    assert!(match_descriptors(&z, &z, 0.8, false).is_empty());
    assert!(match_descriptors(&[], &[], 0.8, true).is_empty());
}
