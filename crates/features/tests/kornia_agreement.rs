//! Agreement with kornia-imgproc 0.2's SIFT (another port of OpenCV's) on graf1: the
//! keypoints should coincide within 1 px at the same scale almost everywhere. Runs when
//! `GLIDEPATH_DATA` names the folder holding `graf/` (not part of the repository).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

#[path = "support/kornia.rs"]
#[allow(dead_code)]
mod kornia;

use glidepath_features::rgb_to_gray;

#[test]
fn keypoints_coincide_with_kornias_on_graf1() {
    let Some(data) = glidepath_testkit::data_dir("graf") else {
        return;
    };
    let g = rgb_to_gray(&image::open(data.join("graf1.png")).unwrap().to_rgb8());
    for upsample in [true, false] {
        let ours = kornia::our_sift(&g, upsample);
        let theirs = kornia::kornia_sift(&g, upsample);
        let a = kornia::agreement(&ours, &theirs);
        eprintln!("upsample {upsample}: {a:?}");
        assert!(a.ours > 500 && a.theirs > 500, "{a:?}");
        assert!(a.ours_matched >= 0.95 && a.theirs_matched >= 0.95, "{a:?}");
        assert!(a.same_octave >= 0.99 && a.same_angle >= 0.95, "{a:?}");
        // Descriptors have norm ≈ 512; pairs at the same place and angle should be close.
        assert!(a.mean_descriptor_l2 < 20.0, "{a:?}");
    }
}
