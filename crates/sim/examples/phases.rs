//! CPU time of each stage of a frame, on the calling thread (a profiling aid):
//! `RAYON_NUM_THREADS=1 cargo run -p glidepath-sim --release --example phases -- [WEATHER]`.
//! Stages: ground/sky/lights/rain buffer without motion blur, motion blur,
//! sensor (vignetting, noise, 8 bits), JPEG. Procedural textures at half
//! resolution (the per-frame cost does not depend on them).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_sim::*;

fn cpu() -> f64 {
    // utime + stime of this process, clock ticks (100 Hz)
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let t = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (t(11) + t(12)) / 100.0
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let weather = a
        .get(1)
        .and_then(|s| Weather::parse(s))
        .unwrap_or(Weather::Dusk);
    let cfg = SimConfig {
        weather,
        textures: Textures::Procedural,
        detail: SceneDetail { texel_scale: 2.0 },
        ..SimConfig::default()
    };
    let scene = cfg.build_scene().unwrap();
    let cam = cfg.camera();
    let flight = Flight::new(cfg.profile, cfg.seed, cfg.duration());
    let p = weather.params();
    let n = 20;
    let mut tot = [0.0f64; 4];
    for k in 0..n {
        let t = (k as f64 + 0.5) * cfg.duration() / n as f64;
        let s = flight.state(t);
        let open = flight.state(t - p.exposure_s / 2.0);
        let mut spec = FrameSpec {
            camera: &cam,
            mount_deg: cfg.mount_deg,
            pose: s.pose,
            pose_open: None,
            weather,
            noise_seed: k,
            sensor: true,
        };
        let t0 = cpu();
        let still = render_buffer(&scene, &spec);
        let t1 = cpu();
        spec.pose_open = Some(open.pose);
        let blurred = render_buffer(&scene, &spec);
        let t2 = cpu();
        let img = to_image(&blurred, &cam, weather, k, true);
        let t3 = cpu();
        let jpeg = encode_jpeg(&img, p.jpeg_quality).unwrap();
        let t4 = cpu();
        tot[0] += t1 - t0;
        tot[1] += (t2 - t1) - (t1 - t0);
        tot[2] += t3 - t2;
        tot[3] += t4 - t3;
        assert!(still.len() == blurred.len() && !jpeg.is_empty());
    }
    let ms = |v: f64| v * 1e3 / n as f64;
    println!(
        "{}: CPU ms per frame on one thread: buffer {:.1}, motion blur {:.1}, sensor {:.1}, JPEG {:.1}",
        weather.name(),
        ms(tot[0]),
        ms(tot[1]),
        ms(tot[2]),
        ms(tot[3])
    );
}
