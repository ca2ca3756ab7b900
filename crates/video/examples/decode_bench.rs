//! Decode speed: `cargo run --profile test -p glidepath-video --example decode_bench -- FILE.mp4 [REPEATS]`.
//! Prints frames per second for demux + H.264 decode + YUV→RGB over the whole
//! file (best of REPEATS runs, default 3), and the same for our encoder.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use glidepath_video::{VideoReader, VideoWriter};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = &args[1];
    let repeats: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(3);
    let mut best = f64::INFINITY;
    let mut frames = 0usize;
    let mut size = (0, 0);
    let mut first = Vec::new();
    for _ in 0..repeats {
        let t = Instant::now();
        let r = VideoReader::open(path).unwrap();
        size = (r.width(), r.height());
        frames = 0;
        for f in r {
            let f = f.unwrap();
            if first.len() < 30 {
                first.push(f.image);
            }
            frames += 1;
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!(
        "decode {}x{}: {frames} frames in {best:.3} s = {:.1} fps (demux + decode + RGB, 1 thread, best of {repeats})",
        size.0,
        size.1,
        frames as f64 / best
    );
    let out =
        std::env::temp_dir().join(format!("glidepath-encode-bench-{}.mp4", std::process::id()));
    let t = Instant::now();
    let mut w = VideoWriter::create(&out, size.0, size.1, 30.0).unwrap();
    for (k, f) in first.iter().enumerate() {
        w.write(f, k as f64 / 30.0).unwrap();
    }
    w.finish().unwrap();
    let dt = t.elapsed().as_secs_f64();
    println!(
        "encode {}x{}: {} frames in {dt:.3} s = {:.1} fps (RGB→YUV + encode + mux)",
        size.0,
        size.1,
        first.len(),
        first.len() as f64 / dt
    );
    let _ = std::fs::remove_file(out);
}
