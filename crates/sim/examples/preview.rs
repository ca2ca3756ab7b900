//! Renders single preview frames: `cargo run -p glidepath-sim --release --example preview -- OUT_DIR [W H SEED TAU SMALL_W]`.
//! With SMALL_W, each frame is also written downscaled to that width as `sim_<name>.png` (the docs/img previews).
//! One PNG per weather (nominal profile, mid-approach) and per profile (clear weather).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_sim::*;
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = PathBuf::from(args.get(1).cloned().unwrap_or_else(|| "preview".into()));
    let w: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1280);
    let h: u32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(720);
    let seed: u64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
    let tau: f64 = args.get(5).and_then(|s| s.parse().ok()).unwrap_or(0.5);
    let small: Option<u32> = args.get(6).and_then(|s| s.parse().ok());
    std::fs::create_dir_all(&out).unwrap();
    let base = SimConfig {
        width: w,
        height: h,
        seed,
        ..SimConfig::default()
    };
    let t0 = std::time::Instant::now();
    let scene = base.build_scene().unwrap();
    eprintln!("world built in {:.2} s", t0.elapsed().as_secs_f64());
    let cam = base.camera();
    let dur = base.duration();
    let shot = |name: &str, p: Profile, wth: Weather, tau: f64| {
        let f = Flight::new(p, seed, dur);
        let s = f.state(tau * dur);
        let open = f.state(tau * dur - wth.params().exposure_s / 2.0);
        let spec = FrameSpec {
            camera: &cam,
            mount_deg: base.mount_deg,
            pose: s.pose,
            pose_open: Some(open.pose),
            weather: wth,
            noise_seed: 7,
            sensor: true,
        };
        let t = std::time::Instant::now();
        let img = render_frame(&scene, &spec);
        eprintln!("{name}: {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
        img.save(out.join(format!("{name}.png"))).unwrap();
        if let Some(sw) = small {
            let sh = sw * h / w;
            let s = image::imageops::resize(&img, sw, sh, image::imageops::FilterType::Triangle);
            s.save(out.join(format!("sim_{name}.png"))).unwrap();
        }
    };
    for wth in [
        Weather::Clear,
        Weather::Haze,
        Weather::Fog,
        Weather::Rain,
        Weather::Dusk,
        Weather::Night,
    ] {
        shot(
            &format!("weather_{}", wth.name()),
            Profile::Nominal,
            wth,
            tau,
        );
    }
    for p in Profile::ALL {
        shot(&format!("profile_{}", p.name()), p, Weather::Clear, tau);
    }
}
