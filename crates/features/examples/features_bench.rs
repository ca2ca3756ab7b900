//! Measurement helper for `bench/features_compare.py` (not a test).
//!
//! - `features_bench detect IMG [--reps N] [--threads T] [--no-upsample] [--max N] [--out FILE]`
//!   times detect-and-compute (prints JSON: min/median ms and keypoint count) and
//!   optionally writes the keypoints and descriptors as JSON.
//! - `features_bench match Q.bin T.bin [--reps N]` times 2-NN ratio matching of raw
//!   `N × 128` u8 descriptor files.
//! - `features_bench pair IMG1 IMG2 [--ratio R]` prints keypoints of both, ratio-test
//!   matches and the estimated homography as JSON.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::time::Instant;

use glidepath_features::{
    find_homography, match_descriptors, Features, RansacParams, Sift, SiftParams,
};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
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
        ..SiftParams::default()
    }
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
            let mut f = Features::default();
            for _ in 0..reps.max(1) {
                let t = Instant::now();
                f = sift.detect_and_compute(&img, None).unwrap();
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let (min, med) = stats(times);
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
                serde_json::json!({"ms_min": min, "ms_median": med, "keypoints": f.keypoints.len(),
                    "width": img.width(), "height": img.height()})
            );
        }
        Some("match") => {
            let q = read_desc(&args[1]);
            let t = read_desc(&args[2]);
            let reps = arg(&args, "--reps", 10usize);
            let ratio = arg(&args, "--ratio", 0.75f32);
            let mut times = Vec::new();
            let mut n = 0;
            for _ in 0..reps.max(1) {
                let s = Instant::now();
                n = match_descriptors(&q, &t, ratio, false).len();
                times.push(s.elapsed().as_secs_f64() * 1e3);
            }
            let (min, med) = stats(times);
            println!(
                "{}",
                serde_json::json!({"ms_min": min, "ms_median": med, "matches": n, "query": q.len(), "train": t.len()})
            );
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
        _ => {
            eprintln!("usage: features_bench detect IMG | match Q.bin T.bin | pair IMG1 IMG2");
            std::process::exit(2);
        }
    }
}
