//! Frame-rate measurement of the renderer (a benchmark, not a test):
//! `cargo run -p glidepath-sim --release --example speed -- [FRAMES] [W H] [WEATHER]`.
//! Renders FRAMES frames spread over a nominal approach in parallel over frames (as
//! `glidepath sim` does), encodes each as JPEG in memory, and prints wall
//! time, process CPU time and frames/s for both.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_sim::*;
use rayon::prelude::*;

fn cpu_seconds() -> f64 {
    // utime + stime of this process, in clock ticks (100 Hz on Linux)
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let frames: usize = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(60);
    let w: u32 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1280);
    let h: u32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(720);
    let weather = a
        .get(4)
        .and_then(|s| Weather::parse(s))
        .unwrap_or(Weather::Clear);
    // the suite's flight: 200 frames at 5 fps (39.8 s); FRAMES of them, evenly spread
    let cfg = SimConfig {
        width: w,
        height: h,
        weather,
        ..SimConfig::default()
    };
    let (t0, c0) = (std::time::Instant::now(), cpu_seconds());
    let scene = cfg.build_scene().unwrap();
    let (tb, cb) = (t0.elapsed().as_secs_f64(), cpu_seconds() - c0);
    let cam = cfg.camera();
    let flight = Flight::new(cfg.profile, cfg.seed, cfg.duration());
    let p = weather.params();
    let (t1, c1) = (std::time::Instant::now(), cpu_seconds());
    let bytes: usize = (0..frames)
        .into_par_iter()
        .map(|i| {
            let t = i as f64 * cfg.duration() / (frames.max(2) - 1) as f64;
            let s = flight.state(t);
            let open = flight.state(t - p.exposure_s / 2.0);
            let spec = FrameSpec {
                camera: &cam,
                mount_deg: cfg.mount_deg,
                pose: s.pose,
                pose_open: Some(open.pose),
                weather,
                noise_seed: i as u64,
                sensor: true,
            };
            let img = render_frame(&scene, &spec);
            let buf = encode_jpeg(&img, p.jpeg_quality).unwrap();
            buf.len()
        })
        .sum();
    let (tr, cr) = (t1.elapsed().as_secs_f64(), cpu_seconds() - c1);
    let threads = rayon::current_num_threads();
    println!("world build: {tb:.2} s wall, {cb:.2} s CPU");
    println!(
        "{frames} frames {w}x{h} {} on {threads} threads: {tr:.2} s wall = {:.1} frames/s; {cr:.2} s CPU = {:.1} ms CPU/frame = {:.1} frames/s per 2 cores (JPEG {:.0} kB/frame)",
        weather.name(),
        frames as f64 / tr,
        cr / frames as f64 * 1e3,
        2.0 * frames as f64 / cr,
        bytes as f64 / frames as f64 / 1e3
    );
}
