//! Scenario directories: frames, telemetry, camera, runway, references, truth.

use crate::camera::View;
use crate::render::{render_frame, FrameSpec, Weather};
use crate::rng::mix64;
use crate::scene::Scene;
use crate::traj::{on_track, Flight, Profile, State};
use crate::truth::image_runway;
use crate::{SimConfig, SimError};
use glidepath_geo::haversine_m;
use glidepath_io::{Camera, ReferenceEntry, References, TelemetryRow};
use image::RgbImage;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A progress callback: `(done, total)`.
pub type Progress<'a> = Option<&'a (dyn Fn(usize, usize) + Sync)>;

/// The truth of one frame, with the camera pose.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameTruth {
    /// Frame number.
    pub frame: u64,
    /// Haversine distance (R = 6378 km) from the aircraft to the landing point, metres.
    pub distance_m: f64,
    /// The runway covers at least 40 pixels.
    pub visible: bool,
    /// Runway area inside the image, pixels.
    pub area_px: f64,
    /// Box of the visible part.
    pub bbox: Option<[f64; 4]>,
    /// Offset from the extended centre line, metres, positive left.
    pub lateral_m: f64,
    /// Landing from here is right.
    pub on_track: bool,
    /// Corner pixels (near-left, far-left, far-right, near-right), `None` behind the camera.
    pub corners: [Option<[f64; 2]>; 4],
    /// Aircraft state.
    pub state: State,
    /// Camera-to-world rotation.
    pub cam_rot: crate::camera::Mat3,
}

fn werr(path: &Path, e: impl std::fmt::Display) -> SimError {
    SimError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn write_text(path: &Path, s: &str) -> Result<(), SimError> {
    std::fs::write(path, s).map_err(|e| werr(path, e))
}

fn write_json<T: Serialize>(path: &Path, v: &T) -> Result<(), SimError> {
    let s = serde_json::to_string_pretty(v).map_err(|e| werr(path, e))?;
    write_text(path, &(s + "\n"))
}

fn mkdir(path: &Path) -> Result<(), SimError> {
    std::fs::create_dir_all(path).map_err(|e| werr(path, e))
}

/// Truth for one state.
pub fn truth_of(
    scene: &Scene,
    camera: &Camera,
    mount_deg: f64,
    frame: u64,
    s: &State,
) -> FrameTruth {
    let view = View::new(camera, mount_deg, &s.pose);
    let ir = image_runway(&view, &scene.geom.corners());
    let (lat, lon, _) = scene.geom.frame.from_runway(s.pose.pos);
    let lp = scene.geom.runway.landing_point;
    let visible = ir.area_px >= 40.0;
    FrameTruth {
        frame,
        distance_m: haversine_m(lat, lon, lp.lat, lp.lon),
        visible,
        area_px: ir.area_px,
        bbox: if visible { ir.bbox } else { None },
        lateral_m: s.pose.pos[1],
        on_track: on_track(s),
        corners: ir.corners,
        state: *s,
        cam_rot: view.rot,
    }
}

fn telemetry_row(scene: &Scene, frame: u64, s: &State) -> TelemetryRow {
    let (lat, lon, alt) = scene.geom.frame.from_runway(s.pose.pos);
    let h = scene.geom.runway.heading_deg;
    TelemetryRow {
        frame,
        time_s: s.t,
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt,
        roll_deg: s.pose.roll_deg,
        pitch_deg: s.pose.pitch_deg,
        heading_deg: (h + s.pose.yaw_deg).rem_euclid(360.0),
        ground_speed_mps: s.ground_speed(),
        track_deg: (h + s.track_rel_deg()).rem_euclid(360.0),
        landing_active: s.landing_active,
    }
}

fn write_telemetry_csv(path: &Path, rows: &[TelemetryRow]) -> Result<(), SimError> {
    let mut s = String::from(
        "frame,time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,ground_speed_mps,track_deg,landing_active\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:.4},{:.9},{:.9},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{}",
            r.frame,
            r.time_s,
            r.lat_deg,
            r.lon_deg,
            r.alt_m,
            r.roll_deg,
            r.pitch_deg,
            r.heading_deg,
            r.ground_speed_mps,
            r.track_deg,
            u8::from(r.landing_active)
        );
    }
    write_text(path, &s)
}

/// Camera Euler angles (heading clockwise from the runway axis, pitch, roll) of a camera rotation.
fn camera_euler(rot: &crate::camera::Mat3) -> [f64; 3] {
    // camera forward and right in the world (x fwd, y left, z up)
    let f = [rot[0][2], rot[1][2], rot[2][2]];
    let r = [rot[0][0], rot[1][0], rot[2][0]];
    let yaw = (-f[1]).atan2(f[0]).to_degrees();
    let pitch = f[2].clamp(-1.0, 1.0).asin().to_degrees();
    // roll: angle of the right axis below the horizontal
    let roll = (-r[2]).clamp(-1.0, 1.0).asin().to_degrees();
    [yaw, pitch, roll]
}

fn write_truth_csv(path: &Path, rows: &[FrameTruth], scene: &Scene) -> Result<(), SimError> {
    let mut s = String::from(
        "frame,distance_m,visible,area_px,x0,y0,x1,y1,lateral_m,on_track,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v,\
         cam_x_m,cam_y_m,cam_z_m,cam_lat_deg,cam_lon_deg,cam_alt_m,cam_heading_deg,cam_pitch_deg,cam_roll_deg,\
         body_roll_deg,body_pitch_deg,body_yaw_rel_deg\n",
    );
    let h = scene.geom.runway.heading_deg;
    for r in rows {
        let b = r.bbox.unwrap_or([-1.0; 4]);
        let _ = write!(
            s,
            "{},{:.3},{},{:.2},{:.2},{:.2},{:.2},{:.2},{:.3},{}",
            r.frame,
            r.distance_m,
            u8::from(r.visible),
            r.area_px,
            b[0],
            b[1],
            b[2],
            b[3],
            r.lateral_m,
            u8::from(r.on_track)
        );
        // all four corners, or none when one is behind the camera
        let all: Option<Vec<[f64; 2]>> = r
            .corners
            .iter()
            .map(|c| c.filter(|p| p[0].abs() < 1e6 && p[1].abs() < 1e6))
            .collect();
        match all {
            Some(cs) => {
                for p in cs {
                    let _ = write!(s, ",{:.3},{:.3}", p[0], p[1]);
                }
            }
            None => s.push_str(",,,,,,,,"),
        }
        let p = r.state.pose.pos;
        let (lat, lon, alt) = scene.geom.frame.from_runway(p);
        let e = camera_euler(&r.cam_rot);
        let _ = writeln!(
            s,
            ",{:.3},{:.3},{:.3},{:.9},{:.9},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3}",
            p[0],
            p[1],
            p[2],
            lat,
            lon,
            alt,
            (h + e[0]).rem_euclid(360.0),
            e[1],
            e[2],
            r.state.pose.roll_deg,
            r.state.pose.pitch_deg,
            r.state.pose.yaw_deg
        );
    }
    write_text(path, &s)
}

/// Encodes a frame as baseline JPEG at `quality` (1–100, libjpeg scaling;
/// 4:2:0 chroma), the sensor model's last step.
pub fn encode_jpeg(img: &RgbImage, quality: u8) -> Result<Vec<u8>, String> {
    let (w, h) = img.dimensions();
    let (w16, h16) = (
        u16::try_from(w).map_err(|_| format!("width {w} too large for JPEG"))?,
        u16::try_from(h).map_err(|_| format!("height {h} too large for JPEG"))?,
    );
    let mut out = Vec::with_capacity((w * h / 6) as usize);
    let mut enc = jpeg_encoder::Encoder::new(&mut out, quality.clamp(1, 100));
    enc.set_sampling_factor(jpeg_encoder::SamplingFactor::F_2_2);
    enc.encode(img.as_raw(), w16, h16, jpeg_encoder::ColorType::Rgb)
        .map_err(|e| e.to_string())?;
    Ok(out)
}

fn save_image(img: &RgbImage, path: &Path, jpeg_quality: Option<u8>) -> Result<(), SimError> {
    let file = std::fs::File::create(path).map_err(|e| werr(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    match jpeg_quality {
        Some(q) => {
            let bytes = encode_jpeg(img, q).map_err(|e| werr(path, e))?;
            w.write_all(&bytes).map_err(|e| werr(path, e))?;
        }
        None => {
            let enc = image::codecs::png::PngEncoder::new_with_quality(
                &mut w,
                image::codecs::png::CompressionType::Fast,
                image::codecs::png::FilterType::Adaptive,
            );
            img.write_with_encoder(enc).map_err(|e| werr(path, e))?;
        }
    }
    Ok(())
}

#[derive(Serialize)]
struct ScenarioJson<'a> {
    label: &'a str,
    profile: &'a str,
    weather: &'a str,
    seed: u64,
    scene_seed: u64,
    frames: usize,
    fps: f64,
    generator: &'a str,
    textures: &'a str,
}

/// Writes a scenario into `out_dir`; builds the world from the configuration.
pub fn render_scenario(
    out_dir: &Path,
    cfg: &SimConfig,
    progress: Progress,
) -> Result<(), SimError> {
    cfg.validate()?;
    let scene = cfg.build_scene()?;
    render_scenario_in(&scene, out_dir, cfg, progress)?;
    if cfg.refs {
        render_references(&scene, &out_dir.join("refs"), cfg)?;
    }
    Ok(())
}

/// Writes a scenario into `out_dir` in an already built world (without `refs/`).
pub fn render_scenario_in(
    scene: &Scene,
    out_dir: &Path,
    cfg: &SimConfig,
    progress: Progress,
) -> Result<Vec<FrameTruth>, SimError> {
    cfg.validate()?;
    let camera = cfg.camera();
    let flight = Flight::new(cfg.profile, cfg.seed, cfg.duration());
    let frames_dir = out_dir.join("frames");
    mkdir(&frames_dir)?;
    let params = cfg.weather.params();
    let n = cfg.frames;
    let states: Vec<State> = (0..n).map(|i| flight.state(i as f64 / cfg.fps)).collect();
    for (i, s) in states.iter().enumerate() {
        let p = &s.pose;
        let vals = [
            p.pos[0],
            p.pos[1],
            p.pos[2],
            p.roll_deg,
            p.pitch_deg,
            p.yaw_deg,
            s.vel[0],
            s.vel[1],
            s.vel[2],
        ];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SimError::Config(format!(
                "frame {i}: trajectory is not finite ({:?})",
                s
            )));
        }
    }
    let done = AtomicUsize::new(0);
    let ext = if cfg.png { "png" } else { "jpg" };
    let quality = if cfg.png {
        None
    } else {
        Some(params.jpeg_quality)
    };
    (0..n)
        .into_par_iter()
        .try_for_each(|i| -> Result<(), SimError> {
            let s = &states[i];
            let open = flight.state(s.t - params.exposure_s / 2.0);
            let spec = FrameSpec {
                camera: &camera,
                mount_deg: cfg.mount_deg,
                pose: s.pose,
                pose_open: Some(open.pose),
                weather: cfg.weather,
                noise_seed: mix64(cfg.seed ^ mix64(i as u64 + 1)),
                sensor: true,
            };
            let img = render_frame(scene, &spec);
            save_image(&img, &frames_dir.join(format!("{i:06}.{ext}")), quality)?;
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(p) = progress {
                p(d, n);
            }
            Ok(())
        })?;
    let truth: Vec<FrameTruth> = states
        .iter()
        .enumerate()
        .map(|(i, s)| truth_of(scene, &camera, cfg.mount_deg, i as u64, s))
        .collect();
    let tele: Vec<TelemetryRow> = states
        .iter()
        .enumerate()
        .map(|(i, s)| telemetry_row(scene, i as u64, s))
        .collect();
    write_telemetry_csv(&out_dir.join("telemetry.csv"), &tele)?;
    write_truth_csv(&out_dir.join("truth.csv"), &truth, scene)?;
    write_json(&out_dir.join("camera.json"), &camera)?;
    write_json(&out_dir.join("runway.json"), &scene.geom.runway)?;
    write_json(
        &out_dir.join("scenario.json"),
        &ScenarioJson {
            label: cfg.label(),
            profile: cfg.profile.name(),
            weather: cfg.weather.name(),
            seed: cfg.seed,
            scene_seed: cfg.world_seed(),
            frames: n,
            fps: cfg.fps,
            generator: "glidepath sim",
            textures: &scene.textures,
        },
    )?;
    Ok(truth)
}

/// Distances of the reference images from the landing point, metres: 1300,
/// 1000 and 700 m, then 150 m and 50 m before the threshold (so that all four
/// runway corners lie in front of the camera in every reference).
pub fn reference_distances(thr_x: f64) -> [f64; 5] {
    let t = -thr_x;
    [
        1300.0,
        1000.0,
        700.0_f64.max(t + 250.0),
        t + 150.0,
        t + 50.0,
    ]
}

/// Renders the "prior flight" references into `refs_dir`: clear weather, a
/// nominal approach on another trajectory seed, one crop around the runway
/// at each of [`reference_distances`], with the runway corners.
pub fn render_references(
    scene: &Scene,
    refs_dir: &Path,
    cfg: &SimConfig,
) -> Result<References, SimError> {
    mkdir(refs_dir)?;
    let camera = cfg.camera();
    let duration = 60.0;
    let flight = Flight::new(
        Profile::Nominal,
        mix64(cfg.world_seed() ^ 0x0050_5249_4F52),
        duration,
    );
    let mut entries = Vec::new();
    for (k, &d) in reference_distances(scene.geom.thr_x).iter().enumerate() {
        // the nominal approach gets closer monotonically: bisect on time
        let (mut lo, mut hi) = (0.0, duration);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if flight.state(mid).ground_distance() > d {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let s = flight.state(0.5 * (lo + hi));
        let spec = FrameSpec {
            camera: &camera,
            mount_deg: cfg.mount_deg,
            pose: s.pose,
            pose_open: None,
            weather: Weather::Clear,
            noise_seed: mix64(cfg.world_seed() ^ 0x0052_4546 ^ k as u64),
            sensor: true,
        };
        let img = render_frame(scene, &spec);
        let t = truth_of(scene, &camera, cfg.mount_deg, k as u64, &s);
        let ir = image_runway(
            &View::new(&camera, cfg.mount_deg, &s.pose),
            &scene.geom.corners(),
        );
        let Some(b) = ir.bbox else {
            return Err(SimError::Config(format!(
                "reference at {d} m: runway not in view"
            )));
        };
        let m = (0.75 * (b[2] - b[0]).max(b[3] - b[1])).max(96.0);
        let x0 = (b[0] - m).floor().max(0.0) as u32;
        let y0 = (b[1] - m).floor().max(0.0) as u32;
        let x1 = ((b[2] + m).ceil() as u32).min(camera.width - 1);
        let y1 = ((b[3] + m).ceil() as u32).min(camera.height - 1);
        let crop = image::imageops::crop_imm(&img, x0, y0, x1 - x0 + 1, y1 - y0 + 1).to_image();
        let file = format!("ref_{k:02}.png");
        save_image(&crop, &refs_dir.join(&file), None)?;
        let mut corners = [[0.0; 2]; 4];
        for (c, p) in corners.iter_mut().zip(t.corners.iter()) {
            let p = p.ok_or_else(|| {
                SimError::Config(format!("reference at {d} m: runway corner behind camera"))
            })?;
            *c = [p[0] - x0 as f64, p[1] - y0 as f64];
        }
        entries.push(ReferenceEntry {
            file,
            distance_m: (t.distance_m * 10.0).round() / 10.0,
            corners: Some(corners),
        });
    }
    let refs = References {
        references: entries,
    };
    write_json(&refs_dir.join("references.json"), &refs)?;
    Ok(refs)
}

/// One scenario of the standard suite.
#[derive(Debug, Clone, PartialEq)]
pub struct SuiteEntry {
    /// Directory name.
    pub name: String,
    /// Its configuration.
    pub config: SimConfig,
}

/// The standard suite: {clear, haze, rain, dusk} × {nominal, crosswind,
/// off-track}, plus turn-onto-final in clear weather and in haze (negative
/// frames first), all in one world with seed `seed`.
pub fn suite_plan(base: &SimConfig) -> Vec<SuiteEntry> {
    let mut v = Vec::new();
    let world = base.world_seed();
    let mut k = 0u64;
    let mut push = |w: Weather, p: Profile| {
        k += 1;
        let name = format!("{}_{}", w.name(), p.name().replace('-', "_"));
        v.push(SuiteEntry {
            name,
            config: SimConfig {
                profile: p,
                weather: w,
                seed: world.wrapping_mul(1000).wrapping_add(k),
                scene_seed: Some(world),
                refs: false,
                ..base.clone()
            },
        });
    };
    for w in [Weather::Clear, Weather::Haze, Weather::Rain, Weather::Dusk] {
        for p in [Profile::Nominal, Profile::Crosswind, Profile::OffTrack] {
            push(w, p);
        }
    }
    push(Weather::Clear, Profile::TurnOntoFinal);
    push(Weather::Haze, Profile::TurnOntoFinal);
    v
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), SimError> {
    mkdir(to)?;
    let rd = std::fs::read_dir(from).map_err(|e| werr(from, e))?;
    for e in rd {
        let e = e.map_err(|e| werr(from, e))?;
        let p = e.path();
        if p.is_file() {
            let dst = to.join(e.file_name());
            std::fs::copy(&p, &dst).map_err(|e| werr(&dst, e))?;
        }
    }
    Ok(())
}

/// Writes the standard suite into `out_dir` (one subdirectory per scenario,
/// each self-contained with a copy of the shared `refs/`). `progress` gets
/// `(scenario index, scenario count, frames done, frames total)`.
pub fn render_suite(
    out_dir: &Path,
    base: &SimConfig,
    progress: Option<&(dyn Fn(usize, usize, usize, usize) + Sync)>,
) -> Result<Vec<PathBuf>, SimError> {
    base.validate()?;
    let plan = suite_plan(base);
    let scene = base.build_scene()?;
    mkdir(out_dir)?;
    let shared = out_dir.join("refs");
    render_references(&scene, &shared, base)?;
    let mut dirs = Vec::new();
    let count = plan.len();
    for (i, e) in plan.iter().enumerate() {
        let dir = out_dir.join(&e.name);
        let cb = |d: usize, n: usize| {
            if let Some(p) = progress {
                p(i, count, d, n);
            }
        };
        render_scenario_in(&scene, &dir, &e.config, Some(&cb))?;
        copy_dir(&shared, &dir.join("refs"))?;
        dirs.push(dir);
    }
    Ok(dirs)
}
