//! Draws a sample overlay onto an image: `cargo run -p glidepath-video --example overlay -- IN.png OUT.png`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_io::{Decision, Source};
use glidepath_video::annotate::{draw_overlay, Overlay};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (input, output) = (&args[1], &args[2]);
    let mut img = image::open(input).unwrap().to_rgb8();
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let o = Overlay {
        corners: Some([
            [0.30 * w, 0.85 * h],
            [0.45 * w, 0.45 * h],
            [0.55 * w, 0.45 * h],
            [0.70 * w, 0.85 * h],
        ]),
        bbox: Some([0.30 * w, 0.45 * h, 0.70 * w, 0.85 * h]),
        static_point: Some([0.5 * w, 0.55 * h]),
        flight_path_point: Some([0.52 * w, 0.6 * h]),
        source: Source::Track,
        counter: 12,
        decision: Decision::Abort,
        distance_m: Some(640.0),
        text: vec!["frame 41  ref 2  inliers 37".into()],
    };
    draw_overlay(&mut img, &o);
    img.save(output).unwrap();
}
