//! Times SIFT and SURF detect-and-describe on the same frame, one thread each (not a
//! test; `bench/surf_speed.sh` runs it).
//!
//! `surf_speed IMG [--size WxH] [--reps N] [--threshold T] [--upright] [--extended]`:
//! the image is converted to gray and resized to `WxH` (1280x720 by default), each
//! detector runs `N` times (5, the two alternating), and the minimum and median wall
//! and thread-CPU milliseconds of each and the ratios of the medians SURF / SIFT are
//! printed (on a shared machine the CPU-time ratio is the one to read).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::time::Instant;

use glidepath_features::{rgb_to_gray, Sift, SiftParams, Surf, SurfParams};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// CPU time of the calling thread, ms (Linux; 0 elsewhere).
fn thread_cpu_ms() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(0.0, |ns| ns * 1e-6)
}

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let path = args
        .first()
        .expect("usage: surf_speed IMG [--size WxH] [--reps N]");
    let size: String = arg(&args, "--size", "1280x720".to_string());
    let (w, h) = size
        .split_once('x')
        .and_then(|(a, b)| Some((a.parse::<u32>().ok()?, b.parse::<u32>().ok()?)))
        .expect("--size WxH");
    let reps: usize = arg(&args, "--reps", 5usize).max(1);
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .to_rgb8();
    let img = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
    let gray = rgb_to_gray(&img);
    let mut sift = Sift::new(SiftParams {
        threads: 1,
        ..SiftParams::default()
    });
    let mut surf = Surf::new(SurfParams {
        hessian_threshold: arg(
            &args,
            "--threshold",
            SurfParams::default().hessian_threshold,
        ),
        upright: args.iter().any(|a| a == "--upright"),
        extended: args.iter().any(|a| a == "--extended"),
        ..SurfParams::default()
    });
    let (mut ts, mut tu, mut cs, mut cu) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut ns, mut nu) = (0, 0);
    for _ in 0..reps {
        let (t0, c0) = (Instant::now(), thread_cpu_ms());
        ns = sift
            .detect_and_compute(&gray, None)
            .unwrap()
            .keypoints
            .len();
        let (t1, c1) = (Instant::now(), thread_cpu_ms());
        nu = surf
            .detect_and_compute(&gray, None)
            .unwrap()
            .keypoints
            .len();
        let (t2, c2) = (Instant::now(), thread_cpu_ms());
        ts.push((t1 - t0).as_secs_f64() * 1e3);
        tu.push((t2 - t1).as_secs_f64() * 1e3);
        cs.push(c1 - c0);
        cu.push(c2 - c1);
    }
    let (smin, smed) = stats(ts);
    let (umin, umed) = stats(tu);
    let (scmin, scmed) = stats(cs);
    let (ucmin, ucmed) = stats(cu);
    println!("frame {w}x{h}, {reps} repetitions, one thread");
    println!(
        "SIFT: {ns} keypoints, wall min {smin:.1} median {smed:.1} ms, CPU min {scmin:.1} median {scmed:.1} ms"
    );
    println!(
        "SURF: {nu} keypoints, wall min {umin:.1} median {umed:.1} ms, CPU min {ucmin:.1} median {ucmed:.1} ms"
    );
    println!(
        "ratio SURF/SIFT (medians): wall {:.3}, CPU {:.3}",
        umed / smed,
        ucmed / scmed
    );
}
