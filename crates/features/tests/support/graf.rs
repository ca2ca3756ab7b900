//! The graf sequence as the graf tests read it: an image in grey and a
//! ground-truth homography.

use std::path::Path;

use glidepath_features::rgb_to_gray;

/// `graf{i}.png` of `data`, in grey (OpenCV's weights).
pub fn load(data: &Path, i: usize) -> image::GrayImage {
    let p = data.join(format!("graf{i}.png"));
    rgb_to_gray(
        &image::open(&p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .to_rgb8(),
    )
}

/// The ground-truth homography from graf 1 to graf `n` (`H1to{n}p`).
pub fn truth(data: &Path, n: usize) -> [[f64; 3]; 3] {
    let s = std::fs::read_to_string(data.join(format!("H1to{n}p"))).unwrap();
    let v: Vec<f64> = s.split_whitespace().map(|t| t.parse().unwrap()).collect();
    [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]
}
