//! Measurement helper for `bench/features_compare.py` (not a test).
//!
//! - `features_bench detect IMG [--reps N] [--threads T] [--no-upsample] [--max N] [--out FILE]`
//!   times detect-and-compute (prints JSON: min/median ms and keypoint count) and
//!   optionally writes the keypoints and descriptors as JSON.
//! - `features_bench match Q.bin T.bin [--reps N]` times 2-NN ratio matching of raw
//!   `N × 128` u8 descriptor files.
//! - `features_bench pair IMG1 IMG2 [--ratio R]` prints keypoints of both, ratio-test
//!   matches and the estimated homography as JSON.
//! - `features_bench normalize IMG [--size WxH] [--reps N]` times the photometric
//!   normalisation options (CLAHE, stretch, pre-blur) and SIFT on the same gray image
//!   (resized to `WxH` if given) and prints JSON.
//! - `detect` and `pair` take `--normalize none|stretch|clahe [--clip C] [--tile PX]
//!   [--blur SIGMA]` (default none, as OpenCV).
//! - `features_bench kornia IMG [--reps N] [--no-upsample]` runs ours and
//!   kornia-imgproc 0.2's SIFT (one thread each) on the same gray image and prints their
//!   times and keypoint agreement as JSON.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

#[path = "../tests/support/kornia.rs"]
mod kornia;

use std::time::Instant;

use glidepath_features::normalize::gaussian_blur_raw;
use glidepath_features::{
    find_homography, match_descriptors, Clahe, Features, Normalize, RansacParams, Sift, SiftParams,
};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// CPU time of the calling thread, ms (Linux; falls back to 0 elsewhere).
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

fn kps_json(f: &Features) -> serde_json::Value {
    serde_json::Value::Array(
        f.keypoints
            .iter()
            .map(|k| serde_json::json!([k.x, k.y, k.size, k.angle, k.response, k.octave]))
            .collect(),
    )
}

fn params(args: &[String]) -> SiftParams {
    SiftParams {
        threads: arg(args, "--threads", 1usize),
        upsample: !args.iter().any(|a| a == "--no-upsample"),
        max_features: args
            .iter()
            .position(|a| a == "--max")
            .and_then(|i| args.get(i + 1))
            .and_then(|v| v.parse().ok()),
        normalize: normalization(args),
        pre_blur_sigma: arg(args, "--blur", 0.0f32),
        ..SiftParams::default()
    }
}

fn normalization(args: &[String]) -> Normalize {
    let clahe = Clahe {
        tile_px: arg(args, "--tile", Clahe::default().tile_px),
        clip_limit: arg(args, "--clip", Clahe::default().clip_limit),
    };
    match arg(args, "--normalize", String::from("none")).as_str() {
        "none" => Normalize::None,
        "stretch" => Normalize::Stretch,
        "clahe" => Normalize::Clahe(clahe),
        other => panic!("--normalize {other}: expected none, stretch or clahe"),
    }
}

/// min and median wall ms of `reps` calls of `f`.
fn time_ms(reps: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut t = Vec::new();
    for _ in 0..reps.max(1) {
        let s = Instant::now();
        f();
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    stats(t)
}

fn read_desc(path: &str) -> Vec<[u8; 128]> {
    let b = std::fs::read(path).unwrap();
    b.chunks_exact(128).map(|c| c.try_into().unwrap()).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("detect") => {
            let img = image::open(&args[1]).unwrap().to_luma8();
            let reps = arg(&args, "--reps", 5usize);
            let mut sift = Sift::new(params(&args));
            let mut times = Vec::new();
            let mut cpu = Vec::new();
            let mut f = Features::default();
            for _ in 0..reps.max(1) {
                let c = thread_cpu_ms();
                let t = Instant::now();
                f = sift.detect_and_compute(&img, None).unwrap();
                times.push(t.elapsed().as_secs_f64() * 1e3);
                cpu.push(thread_cpu_ms() - c);
            }
            let (min, med) = stats(times);
            let (cpu_min, cpu_med) = stats(cpu);
            if let Some(out) = args
                .iter()
                .position(|a| a == "--out")
                .and_then(|i| args.get(i + 1))
            {
                let d: Vec<Vec<u8>> = f.descriptors.iter().map(|d| d.to_vec()).collect();
                let j = serde_json::json!({"keypoints": kps_json(&f), "descriptors": d});
                std::fs::write(out, j.to_string()).unwrap();
            }
            println!(
                "{}",
                serde_json::json!({"ms_min": min, "ms_median": med, "cpu_ms_min": cpu_min,
                    "cpu_ms_median": cpu_med, "keypoints": f.keypoints.len(),
                    "width": img.width(), "height": img.height()})
            );
        }
        Some("match") => {
            let q = read_desc(&args[1]);
            let t = read_desc(&args[2]);
            let reps = arg(&args, "--reps", 10usize);
            let ratio = arg(&args, "--ratio", 0.75f32);
            let mut times = Vec::new();
            let mut cpu = Vec::new();
            let mut n = 0;
            for _ in 0..reps.max(1) {
                let c = thread_cpu_ms();
                let s = Instant::now();
                n = match_descriptors(&q, &t, ratio, false).len();
                times.push(s.elapsed().as_secs_f64() * 1e3);
                cpu.push(thread_cpu_ms() - c);
            }
            let (min, med) = stats(times);
            let (cpu_min, cpu_med) = stats(cpu);
            println!(
                "{}",
                serde_json::json!({"ms_min": min, "ms_median": med, "cpu_ms_min": cpu_min,
                    "cpu_ms_median": cpu_med, "matches": n, "query": q.len(), "train": t.len()})
            );
        }
        Some("normalize") => {
            let mut img = image::open(&args[1]).unwrap().to_luma8();
            let size = arg(&args, "--size", String::new());
            if let Some((w, h)) = size.split_once('x') {
                let (w, h) = (w.parse().unwrap(), h.parse().unwrap());
                img = image::imageops::resize(&img, w, h, image::imageops::FilterType::Triangle);
            }
            let reps = arg(&args, "--reps", 20usize);
            let (w, h) = (img.width() as usize, img.height() as usize);
            let mut out = serde_json::Map::new();
            for (name, n) in [
                ("clahe", Normalize::Clahe(Clahe::default())),
                ("stretch", Normalize::Stretch),
            ] {
                let (min, med) = time_ms(reps, || {
                    std::hint::black_box(n.apply(&img));
                });
                out.insert(
                    name.into(),
                    serde_json::json!({"ms_min": min, "ms_median": med}),
                );
            }
            let (min, med) = time_ms(reps, || {
                let mut b = img.as_raw().clone();
                gaussian_blur_raw(&mut b, w, h, 1.0);
                std::hint::black_box(b);
            });
            out.insert(
                "blur1".into(),
                serde_json::json!({"ms_min": min, "ms_median": med}),
            );
            let mut sift = Sift::new(SiftParams {
                max_features: Some(1500),
                ..SiftParams::default()
            });
            let (min, med) = time_ms(reps.min(5), || {
                std::hint::black_box(sift.detect_and_compute(&img, None).unwrap());
            });
            out.insert(
                "sift".into(),
                serde_json::json!({"ms_min": min, "ms_median": med}),
            );
            out.insert("width".into(), w.into());
            out.insert("height".into(), h.into());
            println!("{}", serde_json::Value::Object(out));
        }
        Some("pair") => {
            let ratio = arg(&args, "--ratio", 0.75f32);
            let mut sift = Sift::new(params(&args));
            let a = sift
                .detect_and_compute(&image::open(&args[1]).unwrap().to_luma8(), None)
                .unwrap();
            let b = sift
                .detect_and_compute(&image::open(&args[2]).unwrap().to_luma8(), None)
                .unwrap();
            let m = match_descriptors(&a.descriptors, &b.descriptors, ratio, false);
            let src: Vec<[f64; 2]> = m
                .iter()
                .map(|m| {
                    [
                        f64::from(a.keypoints[m.query].x),
                        f64::from(a.keypoints[m.query].y),
                    ]
                })
                .collect();
            let dst: Vec<[f64; 2]> = m
                .iter()
                .map(|m| {
                    [
                        f64::from(b.keypoints[m.train].x),
                        f64::from(b.keypoints[m.train].y),
                    ]
                })
                .collect();
            let h = find_homography(&src, &dst, &RansacParams::default());
            let (hm, inl) = match &h {
                Ok(h) => (
                    serde_json::json!(h.h),
                    h.inliers.iter().filter(|&&b| b).count(),
                ),
                Err(_) => (serde_json::Value::Null, 0),
            };
            let j = serde_json::json!({
                "kp1": kps_json(&a), "kp2": kps_json(&b),
                "matches": m.iter().map(|m| [m.query, m.train]).collect::<Vec<_>>(),
                "homography": hm, "inliers": inl,
            });
            println!("{j}");
        }
        Some("kornia") => {
            let img = image::open(&args[1]).unwrap().to_luma8();
            let reps = arg(&args, "--reps", 1usize).max(1);
            let upsample = !args.iter().any(|a| a == "--no-upsample");
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let (mut to, mut tk) = (Vec::new(), Vec::new());
            let (mut co, mut ck) = (Vec::new(), Vec::new());
            let (mut ours, mut theirs) = (Features::default(), Features::default());
            for _ in 0..reps {
                let c = thread_cpu_ms();
                let t = Instant::now();
                ours = kornia::our_sift(&img, upsample);
                to.push(t.elapsed().as_secs_f64() * 1e3);
                co.push(thread_cpu_ms() - c);
                // kornia's one-thread pool runs on its own worker thread: time that thread.
                let (ms, cpu, f) = pool.install(|| {
                    let c = thread_cpu_ms();
                    let t = Instant::now();
                    let f = kornia::kornia_sift(&img, upsample);
                    (t.elapsed().as_secs_f64() * 1e3, thread_cpu_ms() - c, f)
                });
                theirs = f;
                tk.push(ms);
                ck.push(cpu);
            }
            let a = kornia::agreement(&ours, &theirs);
            let (omin, omed) = stats(to);
            let (kmin, kmed) = stats(tk);
            let (ocpu, _) = stats(co);
            let (kcpu, _) = stats(ck);
            println!(
                "{}",
                serde_json::json!({"ours": a.ours, "kornia": a.theirs,
                    "ours_matched": a.ours_matched, "kornia_matched": a.theirs_matched,
                    "ours_exact": a.ours_exact, "same_octave": a.same_octave,
                    "same_angle": a.same_angle, "same_descriptor": a.same_descriptor,
                    "mean_descriptor_l2": a.mean_descriptor_l2,
                    "ours_ms_min": omin, "ours_ms_median": omed,
                    "kornia_ms_min": kmin, "kornia_ms_median": kmed,
                    "ours_cpu_ms_min": ocpu, "kornia_cpu_ms_min": kcpu})
            );
        }
        _ => {
            eprintln!("usage: features_bench detect IMG | match Q.bin T.bin | pair IMG1 IMG2 | kornia IMG");
            std::process::exit(2);
        }
    }
}
