//! SURF + matching + homography on the real graf pair 1 → 2 against its true homography.
//!
//! The graf images are not part of the repository: this test runs when `GLIDEPATH_DATA`
//! names the folder holding `graf/`, and is skipped otherwise. The full table (1→2, 1→3,
//! 1→4, SIFT beside SURF, repeatability) is `cargo run --release --example surf_graf`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_features::homography::project;
use glidepath_features::{
    find_homography, match_descriptors, match_descriptors_signed, RansacParams, Surf, SurfParams,
};

#[path = "support/graf.rs"]
mod graf;
use graf::{load, truth};

#[test]
fn surf_graf_1_to_2_matches_and_homography() {
    let Some(data) = glidepath_testkit::data_dir("graf") else {
        return;
    };
    let (a, b) = (load(&data, 1), load(&data, 2));
    let mut surf = Surf::new(SurfParams::default());
    let fa = surf.detect_and_compute_signed(&a, None).unwrap();
    let fb = surf.detect_and_compute_signed(&b, None).unwrap();
    // 2276 keypoints on graf1 with the defaults when this was written.
    let n = fa.features.keypoints.len();
    assert!((1800..2800).contains(&n), "{n} keypoints");
    for k in &fa.features.keypoints {
        assert!(k.x.is_finite() && k.y.is_finite() && k.size >= 9.0);
        assert!((0.0..360.0).contains(&k.angle));
        assert!(k.x >= 0.0 && k.x < 800.0 && k.y >= 0.0 && k.y < 640.0);
    }
    let h = truth(&data, 2);
    let correct = |m: &[glidepath_features::Match]| {
        m.iter()
            .filter(|m| {
                let p = fa.features.keypoints[m.query];
                let q = fb.features.keypoints[m.train];
                let t = project(&h, [f64::from(p.x), f64::from(p.y)]).unwrap();
                (t[0] - f64::from(q.x)).hypot(t[1] - f64::from(q.y)) < 3.0
            })
            .count()
    };
    let m = match_descriptors(
        &fa.features.descriptors,
        &fb.features.descriptors,
        0.75,
        false,
    );
    // 464 correct matches of 594 when this was written (SIFT: 1015 of 1104).
    let c = correct(&m);
    assert!(c >= 380, "correct matches {c} of {}", m.len());
    // Matching within the Laplacian's sign loses nothing here.
    let ms = match_descriptors_signed(
        &fa.features.descriptors,
        &fa.laplacian,
        &fb.features.descriptors,
        &fb.laplacian,
        0.75,
        false,
    );
    assert!(
        correct(&ms) >= c * 95 / 100,
        "{} signed vs {c}",
        correct(&ms)
    );
    let src: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            let k = fa.features.keypoints[m.query];
            [f64::from(k.x), f64::from(k.y)]
        })
        .collect();
    let dst: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            let k = fb.features.keypoints[m.train];
            [f64::from(k.x), f64::from(k.y)]
        })
        .collect();
    let est = find_homography(&src, &dst, &RansacParams::default()).unwrap();
    // 1.58 px when this was written.
    for c in [[0.0, 0.0], [800.0, 0.0], [800.0, 640.0], [0.0, 640.0]] {
        let t = project(&h, c).unwrap();
        let e = project(&est.h, c).unwrap();
        let err = (t[0] - e[0]).hypot(t[1] - e[1]);
        assert!(err < 3.0, "corner {c:?} error {err}");
    }
}
