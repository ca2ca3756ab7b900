//! SIFT + matching + homography on the real graf pair 1 → 2 against its true homography,
//! and the options the monitor relies on (region of interest, keypoint budget).
//!
//! The graf images are not part of the repository: these tests run when
//! `GLIDEPATH_DATA` names the folder holding `graf/`, and are skipped otherwise.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_features::homography::project;
use glidepath_features::{find_homography, match_descriptors, RansacParams, Roi, Sift, SiftParams};

#[path = "support/graf.rs"]
mod graf;
use graf::{load, truth};

#[test]
fn graf_1_to_2_matches_and_homography() {
    let Some(data) = glidepath_testkit::data_dir("graf") else {
        return;
    };
    let (a, b) = (load(&data, 1), load(&data, 2));
    let mut sift = Sift::new(SiftParams::default());
    let fa = sift.detect_and_compute(&a, None).unwrap();
    let fb = sift.detect_and_compute(&b, None).unwrap();
    // OpenCV finds 2716 keypoints on graf1 with these options.
    assert!(
        (2500..3000).contains(&fa.keypoints.len()),
        "{}",
        fa.keypoints.len()
    );
    assert_eq!(fa.keypoints.len(), fa.descriptors.len());
    for k in &fa.keypoints {
        assert!(
            k.x.is_finite() && k.y.is_finite() && k.size > 0.0 && (0.0..360.0).contains(&k.angle)
        );
        assert!(k.x >= 0.0 && k.x < 800.0 && k.y >= 0.0 && k.y < 640.0);
    }
    let m = match_descriptors(&fa.descriptors, &fb.descriptors, 0.75, false);
    let h = truth(&data, 2);
    let correct = m
        .iter()
        .filter(|m| {
            let p = fa.keypoints[m.query];
            let q = fb.keypoints[m.train];
            let t = project(&h, [f64::from(p.x), f64::from(p.y)]).unwrap();
            (t[0] - f64::from(q.x)).hypot(t[1] - f64::from(q.y)) < 3.0
        })
        .count();
    // OpenCV 5.1 gets 1023 correct matches here.
    assert!(correct >= 970, "correct matches {correct} of {}", m.len());
    let src: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            [
                f64::from(fa.keypoints[m.query].x),
                f64::from(fa.keypoints[m.query].y),
            ]
        })
        .collect();
    let dst: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            [
                f64::from(fb.keypoints[m.train].x),
                f64::from(fb.keypoints[m.train].y),
            ]
        })
        .collect();
    let est = find_homography(&src, &dst, &RansacParams::default()).unwrap();
    assert!(est.inliers.iter().filter(|&&b| b).count() >= correct * 9 / 10);
    for c in [[0.0, 0.0], [800.0, 0.0], [800.0, 640.0], [0.0, 640.0]] {
        let t = project(&h, c).unwrap();
        let e = project(&est.h, c).unwrap();
        let err = (t[0] - e[0]).hypot(t[1] - e[1]);
        assert!(err < 2.0, "corner {c:?} error {err}");
    }
}

#[test]
fn roi_and_budget() {
    let Some(data) = glidepath_testkit::data_dir("graf") else {
        return;
    };
    let a = load(&data, 1);
    // A quarter-size crop keeps the test quick.
    let a = image::imageops::crop_imm(&a, 200, 160, 400, 320).to_image();
    let mut sift = Sift::new(SiftParams::default());
    let all = sift.detect_and_compute(&a, None).unwrap();
    let roi = Roi {
        x0: 100,
        y0: 80,
        x1: 300,
        y1: 240,
    };
    let inside = sift.detect_and_compute(&a, Some(roi)).unwrap();
    assert!(!inside.keypoints.is_empty());
    for k in &inside.keypoints {
        let (x, y) = ((k.x + 0.5).floor(), (k.y + 0.5).floor());
        assert!(
            (100.0..300.0).contains(&x) && (80.0..240.0).contains(&y),
            "{k:?}"
        );
    }
    // Keypoints well inside the region are found as on the whole image.
    let deep: Vec<_> = all
        .keypoints
        .iter()
        .filter(|k| k.x > 140.0 && k.x < 260.0 && k.y > 120.0 && k.y < 200.0 && k.octave <= 0)
        .collect();
    let found = deep
        .iter()
        .filter(|k| {
            inside
                .keypoints
                .iter()
                .any(|q| (q.x - k.x).hypot(q.y - k.y) < 0.05 && (q.size - k.size).abs() < 0.05)
        })
        .count();
    assert!(found * 10 >= deep.len() * 9, "{found} of {}", deep.len());
    // Budget: exactly the N strongest.
    let mut s2 = Sift::new(SiftParams {
        max_features: Some(100),
        ..SiftParams::default()
    });
    let best = s2.detect_and_compute(&a, None).unwrap();
    assert_eq!(best.keypoints.len(), 100);
    assert_eq!(best.descriptors.len(), 100);
    let mut r: Vec<f32> = all.keypoints.iter().map(|k| k.response).collect();
    r.sort_by(|x, y| y.total_cmp(x));
    let weakest = best
        .keypoints
        .iter()
        .map(|k| k.response)
        .fold(f32::INFINITY, f32::min);
    assert_eq!(weakest, r[99]);
    // The budgeted keypoints are described as in the full run (each is described while
    // its octave is held, before the cut across octaves).
    for (k, d) in best.keypoints.iter().zip(&best.descriptors) {
        let i = all
            .keypoints
            .iter()
            .position(|q| q == k)
            .unwrap_or_else(|| panic!("{k:?} is not in the full run"));
        assert_eq!(&all.descriptors[i], d, "descriptor of {k:?}");
    }
    // Deterministic, and the scratch buffers do not leak between calls.
    let again = sift.detect_and_compute(&a, None).unwrap();
    assert_eq!(all, again);
    // Threads give the same result.
    let mut s3 = Sift::new(SiftParams {
        threads: 2,
        ..SiftParams::default()
    });
    assert_eq!(s3.detect_and_compute(&a, None).unwrap(), all);
}
