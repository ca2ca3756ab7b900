//! Bench driver: runs one tracker over a directory of frames and writes the boxes.
//!
//! `track_seq FRAMES_DIR x,y,w,h csrt|kcf|mosse OUT.csv`
//!
//! Prints one JSON line with the number of frames and the time spent inside `init` and
//! `update` (image decoding excluded), so the bench can compare frame rates with OpenCV.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_track::{create, Rect, TrackerKind};
use std::io::Write;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        eprintln!("usage: track_seq FRAMES_DIR x,y,w,h csrt|kcf|mosse OUT.csv");
        std::process::exit(2);
    }
    let mut frames: Vec<_> = std::fs::read_dir(&a[1])
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            matches!(
                p.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()),
                Some(ref e) if e == "png" || e == "jpg" || e == "jpeg"
            )
        })
        .collect();
    frames.sort();
    let v: Vec<f32> = a[2].split(',').map(|s| s.trim().parse().unwrap()).collect();
    let init = Rect {
        x: v[0],
        y: v[1],
        w: v[2],
        h: v[3],
    };
    let kind = TrackerKind::parse(&a[3]).expect("tracker");
    let mut tr = create(kind);
    let mut out = std::io::BufWriter::new(std::fs::File::create(&a[4]).unwrap());
    writeln!(out, "frame,x,y,w,h,confidence,lost").unwrap();
    let mut secs = 0.0f64;
    for (i, p) in frames.iter().enumerate() {
        let img = image::open(p).unwrap().to_rgb8();
        let t0 = Instant::now();
        let (r, c, l) = if i == 0 {
            tr.init(&img, init).unwrap();
            (init, f32::INFINITY, false)
        } else {
            let o = tr.update(&img).unwrap();
            (o.rect, o.confidence, o.lost)
        };
        secs += t0.elapsed().as_secs_f64();
        writeln!(
            out,
            "{i},{:.2},{:.2},{:.2},{:.2},{:.3},{}",
            r.x,
            r.y,
            r.w,
            r.h,
            c,
            u8::from(l)
        )
        .unwrap();
    }
    println!(
        "{{\"frames\": {}, \"seconds\": {:.6}, \"fps\": {:.2}}}",
        frames.len(),
        secs,
        frames.len() as f64 / secs.max(1e-9)
    );
}
