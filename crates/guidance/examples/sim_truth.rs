#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Run the pose estimator on the truth corners of simulated scenarios and
//! compare with the truth pose, per distance bin.
//!
//! `cargo run -p glidepath-guidance --example sim_truth -- [--mount DEG] [--noise PX] [--plot OUT.png] SCENARIO...`
//!
//! Needs `truth.csv` with the corner (`c0u..c3v`) and pose (`cam_x_m,
//! cam_y_m, cam_z_m, body_yaw_rel_deg, body_roll_deg`) columns, as written by
//! `glidepath sim`.

use glidepath_guidance::{estimate_guidance, GuidanceConfig};
use plotters::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

struct Sample {
    dist: f64,
    lat_err: f64,
    h_err: f64,
    along_err: f64,
    yaw_err: f64,
    rms: f64,
}

fn load(
    dir: &Path,
    cfg: &GuidanceConfig,
    noise: f64,
    seed: &mut u64,
) -> (Vec<Sample>, usize, usize) {
    let camera = glidepath_io::read_camera(&dir.join("camera.json")).unwrap();
    let runway = glidepath_io::read_runway(&dir.join("runway.json")).unwrap();
    let text = std::fs::read_to_string(dir.join("truth.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col: HashMap<&str, usize> = head.iter().enumerate().map(|(i, h)| (*h, i)).collect();
    let need = |name: &str| {
        *col.get(name)
            .unwrap_or_else(|| panic!("{}: no column {name}", dir.display()))
    };
    let mut out = Vec::new();
    let (mut missing, mut rejected) = (0, 0);
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let num = |name: &str| f.get(need(name)).and_then(|s| s.parse::<f64>().ok());
        let mut corners = [[0.0; 2]; 4];
        let mut ok = true;
        for (i, c) in corners.iter_mut().enumerate() {
            match (num(&format!("c{i}u")), num(&format!("c{i}v"))) {
                (Some(u), Some(v)) => *c = [u, v],
                _ => ok = false,
            }
        }
        if !ok {
            missing += 1;
            continue;
        }
        if noise > 0.0 {
            for c in corners.iter_mut() {
                for v in c.iter_mut() {
                    // Box-Muller from SplitMix64
                    let mut next = || {
                        *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
                        let mut z = *seed;
                        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
                    };
                    let (a, b) = (next().max(1e-300), next());
                    *v += noise * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
                }
            }
        }
        let g = match estimate_guidance(&corners, &camera, &runway, cfg) {
            Ok(g) => g,
            Err(e) => {
                eprintln!("{} frame {}: {e}", dir.display(), f[0]);
                rejected += 1;
                continue;
            }
        };
        let t = |n: &str| num(n).unwrap();
        let yaw_err = {
            let d = g.heading_rel_deg - t("body_yaw_rel_deg");
            (d + 180.0).rem_euclid(360.0) - 180.0
        };
        out.push(Sample {
            dist: t("distance_m"),
            lat_err: g.lateral_m - t("cam_y_m"),
            h_err: g.height_m - t("cam_z_m"),
            along_err: g.along_track_m + t("cam_x_m"),
            yaw_err,
            rms: g.reprojection_rms_px,
        });
    }
    (out, missing, rejected)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let mut cfg = GuidanceConfig {
        mount_pitch_deg: 5.0,
        ..GuidanceConfig::default()
    };
    let mut noise = 0.0;
    let mut plot: Option<PathBuf> = None;
    let mut dirs = Vec::new();
    while let Some(a) = args.next() {
        match a.as_str() {
            "--mount" => cfg.mount_pitch_deg = args.next().unwrap().parse().unwrap(),
            "--noise" => noise = args.next().unwrap().parse().unwrap(),
            "--plot" => plot = Some(args.next().unwrap().into()),
            _ => dirs.push(PathBuf::from(a)),
        }
    }
    let mut all = Vec::new();
    let mut seed = 1u64;
    for d in &dirs {
        let (s, missing, rejected) = load(d, &cfg, noise, &mut seed);
        println!("{}: {} frames estimated, {missing} with a corner behind the camera, {rejected} rejected", d.display(), s.len());
        all.extend(s);
    }
    println!(
        "corner noise added: {noise} px; mount {} deg",
        cfg.mount_pitch_deg
    );
    println!("bin          n  |lat| mean/max m   |h| mean/max m   |along| mean/max m   |yaw| max deg  rms px mean");
    let bins = [
        ("A 1300-1000", 1000.0, 1300.0),
        ("B 1000-700", 700.0, 1000.0),
        ("C 700-200", 200.0, 700.0),
        ("D 200-0", 0.0, 200.0),
        ("all", 0.0, f64::INFINITY),
    ];
    for (name, lo, hi) in bins {
        let s: Vec<&Sample> = all.iter().filter(|s| s.dist >= lo && s.dist < hi).collect();
        if s.is_empty() {
            println!("{name:<11} {:>3}  -", 0);
            continue;
        }
        let n = s.len() as f64;
        let mean = |f: &dyn Fn(&Sample) -> f64| s.iter().map(|x| f(x).abs()).sum::<f64>() / n;
        let max = |f: &dyn Fn(&Sample) -> f64| s.iter().map(|x| f(x).abs()).fold(0.0, f64::max);
        println!(
            "{name:<11} {:>3}  {:>6.2} / {:>6.2}    {:>6.2} / {:>6.2}    {:>7.2} / {:>7.2}      {:>6.2}     {:>6.2}",
            s.len(),
            mean(&|x| x.lat_err), max(&|x| x.lat_err),
            mean(&|x| x.h_err), max(&|x| x.h_err),
            mean(&|x| x.along_err), max(&|x| x.along_err),
            max(&|x| x.yaw_err),
            mean(&|x| x.rms),
        );
    }
    if let Some(path) = plot {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
        let root = BitMapBackend::new(&path, (800, 480)).into_drawing_area();
        root.fill(&WHITE).unwrap();
        let xmax = all.iter().map(|s| s.dist).fold(100.0, f64::max) * 1.05;
        let ymax = all
            .iter()
            .map(|s| s.lat_err.abs().max(s.h_err.abs()))
            .fold(0.5, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("pose from truth corners (+{noise} px noise): error vs distance"),
                ("sans-serif", 20),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..xmax, -ymax..ymax)
            .unwrap();
        chart
            .configure_mesh()
            .x_desc("distance to landing point (m)")
            .y_desc("error (m)")
            .draw()
            .unwrap();
        chart
            .draw_series(
                all.iter()
                    .map(|s| Circle::new((s.dist, s.lat_err), 3, BLUE.filled())),
            )
            .unwrap()
            .label("lateral")
            .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
        chart
            .draw_series(
                all.iter()
                    .map(|s| TriangleMarker::new((s.dist, s.h_err), 4, RED.filled())),
            )
            .unwrap()
            .label("height")
            .legend(|(x, y)| TriangleMarker::new((x, y), 4, RED.filled()));
        chart
            .configure_series_labels()
            .background_style(WHITE)
            .border_style(BLACK)
            .draw()
            .unwrap();
        root.present().unwrap();
        println!("plot: {}", path.display());
    }
}
