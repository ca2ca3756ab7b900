//! `glidepath match --features sift|surf|both` through the binary on a drawn pair: the
//! second image is the first shifted, so the homography is a known translation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn out_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-match-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Random Gaussian blobs on gray, `w × h`, seen from `(ox, oy)`.
fn texture(w: u32, h: u32, ox: f32, oy: f32) -> image::GrayImage {
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f32 / (1u64 << 53) as f32
    };
    let blobs: Vec<(f32, f32, f32, f32)> = (0..400)
        .map(|_| {
            let x = next() * (w as f32 + 40.0) - 20.0;
            let y = next() * (h as f32 + 40.0) - 20.0;
            (x, y, 1.5 + 6.0 * next(), (next() - 0.5) * 200.0)
        })
        .collect();
    image::GrayImage::from_fn(w, h, |x, y| {
        let (px, py) = (x as f32 + ox, y as f32 + oy);
        let mut v = 110.0;
        for &(bx, by, sg, a) in &blobs {
            let d2 = (px - bx).powi(2) + (py - by).powi(2);
            if d2 < 16.0 * sg * sg {
                v += a * (-d2 / (2.0 * sg * sg)).exp();
            }
        }
        image::Luma([v.round().clamp(0.0, 255.0) as u8])
    })
}

fn run_json(a: &Path, b: &Path, kind: &str) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("match")
        .arg(a)
        .arg(b)
        .args(["--features", kind, "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn each_feature_kind_finds_the_shift() {
    let dir = out_dir();
    let (a, b) = (dir.join("a.png"), dir.join("b.png"));
    texture(320, 240, 0.0, 0.0).save(&a).unwrap();
    // b(x, y) = a(x + 7, y + 4): a point of a at (x, y) is at (x − 7, y − 4) in b.
    texture(320, 240, 7.0, 4.0).save(&b).unwrap();
    let mut inliers = std::collections::HashMap::new();
    for kind in ["sift", "surf", "both"] {
        let j = run_json(&a, &b, kind);
        assert_eq!(j["features"], kind);
        let sift = j["image1"]["sift_keypoints"].as_u64().unwrap();
        let surf = j["image1"]["surf_keypoints"].as_u64().unwrap();
        assert_eq!(sift > 0, kind != "surf", "{j}");
        assert_eq!(surf > 0, kind != "sift", "{j}");
        assert_eq!(j["image1"]["keypoints"].as_u64().unwrap(), sift + surf);
        assert!(j["ms"]["detect1"].as_f64().is_some_and(|t| t > 0.0), "{j}");
        let h = &j["homography"];
        assert!((h[0][2].as_f64().unwrap() + 7.0).abs() < 0.5, "{kind}: {h}");
        assert!((h[1][2].as_f64().unwrap() + 4.0).abs() < 0.5, "{kind}: {h}");
        inliers.insert(kind, j["inliers"].as_u64().unwrap());
    }
    assert!(inliers["surf"] >= 20, "{inliers:?}");
    // "both" pools the two kinds' matches.
    assert!(
        inliers["both"] > inliers["sift"].max(inliers["surf"]),
        "{inliers:?}"
    );
    let bad = Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("match")
        .arg(&a)
        .arg(&b)
        .args(["--features", "orb"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("sift, surf or both"));
    let _ = std::fs::remove_dir_all(&dir);
}
