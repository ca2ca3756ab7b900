//! Checks of the simulator's truth that do not trust the renderer's own projection code.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_io::{Camera, Runway};
use glidepath_sim::*;
use std::path::Path;

fn small_camera(w: u32, h: u32, hfov: f64) -> Camera {
    SimConfig {
        width: w,
        height: h,
        hfov_deg: hfov,
        ..SimConfig::default()
    }
    .camera()
}

/// A world whose "runway" is a 3 m square marker centred at runway-frame `(x, 0)`.
fn marker_scene(x: f64) -> Scene {
    let base = RunwayGeom::seeded(11);
    let runway = Runway {
        length_m: 3.0,
        width_m: 3.0,
        ..base.runway.clone()
    };
    let geom = RunwayGeom {
        runway,
        thr_x: x - 1.5,
        end_x: x + 1.5,
        width: 3.0,
        ..base
    };
    Scene::build(geom, 11, SceneStyle::Flat, SceneDetail { texel_scale: 4.0 })
}

/// Independent pinhole projection: build the camera axes by rotating the
/// runway-frame basis step by step (heading, pitch, roll, mount) with Rodrigues' formula.
fn rotate(v: [f64; 3], axis: [f64; 3], deg: f64) -> [f64; 3] {
    let (s, c) = deg.to_radians().sin_cos();
    let d = axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2];
    let x = [
        axis[1] * v[2] - axis[2] * v[1],
        axis[2] * v[0] - axis[0] * v[2],
        axis[0] * v[1] - axis[1] * v[0],
    ];
    [0, 1, 2].map(|i| v[i] * c + x[i] * s + axis[i] * d * (1.0 - c))
}

fn project_independent(cam: &Camera, pose: &Pose, mount: f64, p: [f64; 3]) -> [f64; 2] {
    // forward, right, down of the aircraft in the runway frame (x fwd, y left, z up)
    let mut f = [1.0, 0.0, 0.0];
    let mut r = [0.0, -1.0, 0.0];
    // heading: positive turns right, i.e. about the down axis
    let down = [0.0, 0.0, -1.0];
    f = rotate(f, down, pose.yaw_deg);
    r = rotate(r, down, pose.yaw_deg);
    // pitch: nose up, about the right axis
    f = rotate(f, r, pose.pitch_deg);
    let mut d = [
        f[1] * r[2] - f[2] * r[1],
        f[2] * r[0] - f[0] * r[2],
        f[0] * r[1] - f[1] * r[0],
    ];
    // roll: right wing down, about the forward axis
    r = rotate(r, f, pose.roll_deg);
    d = rotate(d, f, pose.roll_deg);
    // camera mount: pitched down about the right axis
    let cf = rotate(f, r, -mount);
    let cd = rotate(d, r, -mount);
    let q = [p[0] - pose.pos[0], p[1] - pose.pos[1], p[2] - pose.pos[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let z = dot(q, cf);
    [
        cam.cx + cam.fx * dot(q, r) / z,
        cam.cy + cam.fy * dot(q, cd) / z,
    ]
}

fn spec<'a>(cam: &'a Camera, pose: Pose, mount: f64) -> FrameSpec<'a> {
    FrameSpec {
        camera: cam,
        mount_deg: mount,
        pose,
        pose_open: None,
        weather: Weather::Clear,
        noise_seed: 0,
        sensor: false,
    }
}

#[test]
fn bright_marker_appears_at_the_predicted_pixel() {
    let cam = small_camera(320, 240, 40.0);
    let scene = marker_scene(-300.0);
    let poses = [
        Pose {
            pos: [-400.0, 0.0, 50.0],
            roll_deg: 0.0,
            pitch_deg: -18.0,
            yaw_deg: 0.0,
        },
        Pose {
            pos: [-390.0, 12.0, 45.0],
            roll_deg: 8.0,
            pitch_deg: -16.0,
            yaw_deg: 4.0,
        },
        Pose {
            pos: [-420.0, -25.0, 60.0],
            roll_deg: -12.0,
            pitch_deg: -17.0,
            yaw_deg: -7.0,
        },
    ];
    for pose in poses {
        let img = render_frame(&scene, &spec(&cam, pose, 3.0));
        let (mut su, mut sv, mut n) = (0.0, 0.0, 0.0);
        for (x, y, p) in img.enumerate_pixels() {
            if p[0] > 128 {
                su += x as f64;
                sv += y as f64;
                n += 1.0;
            }
        }
        assert!(n >= 1.0, "marker not rendered for {pose:?}");
        let found = [su / n, sv / n];
        let want = project_independent(&cam, &pose, 3.0, [-300.0, 0.0, 0.0]);
        assert!(
            want[0] > 20.0 && want[0] < 300.0 && want[1] > 20.0 && want[1] < 220.0,
            "{want:?}"
        );
        let err = (found[0] - want[0]).hypot(found[1] - want[1]);
        assert!(
            err < 0.75,
            "marker at {found:?}, predicted {want:?} ({err:.2} px) for {pose:?}"
        );
        // the library's own projection agrees with the independent one
        let lib = View::new(&cam, 3.0, &pose)
            .project([-300.0, 0.0, 0.0])
            .unwrap();
        assert!((lib[0] - want[0]).abs() < 1e-6 && (lib[1] - want[1]).abs() < 1e-6);
    }
}

#[test]
fn flat_render_truth_box_encloses_exactly_the_runway_pixels() {
    let cam = small_camera(320, 180, 56.0);
    let geom = RunwayGeom::seeded(5);
    let scene = Scene::build(
        geom.clone(),
        5,
        SceneStyle::Flat,
        SceneDetail { texel_scale: 4.0 },
    );
    let poses = [
        Pose {
            pos: [-1200.0, 3.0, 64.0],
            roll_deg: 1.0,
            pitch_deg: -1.0,
            yaw_deg: 0.5,
        },
        Pose {
            pos: [-400.0, -20.0, 22.0],
            roll_deg: -6.0,
            pitch_deg: -1.0,
            yaw_deg: 3.0,
        },
        Pose {
            pos: [-60.0, 2.0, 6.0],
            roll_deg: 3.0,
            pitch_deg: 0.0,
            yaw_deg: -2.0,
        },
        Pose {
            pos: [-700.0, 60.0, 40.0],
            roll_deg: 0.0,
            pitch_deg: -1.0,
            yaw_deg: -6.0,
        },
    ];
    for pose in poses {
        let img = render_frame(&scene, &spec(&cam, pose, 5.0));
        let state = State {
            t: 0.0,
            pose,
            vel: [30.0, 0.0, -1.5],
            landing_active: true,
        };
        let t = truth_of(&scene, &cam, 5.0, 0, &state);
        let mut b = [u32::MAX, u32::MAX, 0, 0];
        let mut count = 0.0;
        for (x, y, p) in img.enumerate_pixels() {
            if p[0] > 128 {
                b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
                count += 1.0;
            }
        }
        let tb = t.bbox.expect("runway visible");
        assert!(t.visible && count > 40.0, "{pose:?}");
        // every runway pixel lies in the truth box, and the box is as tight as the
        // pixels (up to 2 px where a sharp corner slips between pixel centres)
        let eps = 1e-6;
        assert!(
            b[0] as f64 >= tb[0] - eps && b[1] as f64 >= tb[1] - eps,
            "{b:?} vs {tb:?}"
        );
        assert!(
            b[2] as f64 <= tb[2] + eps && b[3] as f64 <= tb[3] + eps,
            "{b:?} vs {tb:?}"
        );
        assert!(
            b[0] as f64 - tb[0] <= 2.0 && b[1] as f64 - tb[1] <= 2.0,
            "{b:?} vs {tb:?}"
        );
        assert!(
            tb[2] - b[2] as f64 <= 2.0 && tb[3] - b[3] as f64 <= 2.0,
            "{b:?} vs {tb:?}"
        );
        // the area matches the pixel count up to the boundary pixels
        let perim = 2.0 * ((tb[2] - tb[0]) + (tb[3] - tb[1]));
        assert!(
            (count - t.area_px).abs() <= 0.5 * perim + 4.0,
            "count {count} area {} {pose:?}",
            t.area_px
        );
    }
}

fn tiny_config(seed: u64, profile: Profile, weather: Weather) -> SimConfig {
    SimConfig {
        profile,
        weather,
        seed,
        frames: 6,
        fps: 6.0 / 40.0,
        width: 192,
        height: 108,
        detail: SceneDetail { texel_scale: 4.0 },
        ..SimConfig::default()
    }
}

fn read_all(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((
                    p.strip_prefix(dir).unwrap().display().to_string(),
                    std::fs::read(&p).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn haversine_distances_agree_with_the_trajectory() {
    let tmp = std::env::temp_dir().join(format!("glidepath-sim-hav-{}", std::process::id()));
    let cfg = tiny_config(21, Profile::Nominal, Weather::Clear);
    render_scenario(&tmp, &cfg, None).unwrap();
    let tele = glidepath_io::read_telemetry(&tmp.join("telemetry.csv")).unwrap();
    let truth = glidepath_io::read_truth(&tmp.join("truth.csv")).unwrap();
    let runway: Runway = glidepath_io::read_runway(&tmp.join("runway.json")).unwrap();
    assert_eq!(tele.len(), 6);
    assert_eq!(truth.len(), 6);
    let flight = Flight::new(cfg.profile, cfg.seed, cfg.duration());
    let lp = runway.landing_point;
    for (t, r) in tele.iter().zip(&truth) {
        let d = glidepath_geo::haversine_m(t.lat_deg, t.lon_deg, lp.lat, lp.lon);
        assert!(
            (d - r.distance_m).abs() < 0.05,
            "frame {}: {d} vs {}",
            t.frame,
            r.distance_m
        );
        // the trajectory's own flat distance to the landing point (runway frame)
        let s = flight.state(t.time_s);
        let flat = s.ground_distance();
        assert!(
            (d - flat).abs() <= 0.005 * flat + 0.5,
            "frame {}: haversine {d} vs trajectory {flat}",
            t.frame
        );
        // the telemetry position maps back to the trajectory position
        let frame = glidepath_geo::RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, runway.heading_deg);
        let p = frame.to_runway(t.lat_deg, t.lon_deg, t.alt_m);
        for (k, (a, b)) in p.iter().zip(s.pose.pos.iter()).enumerate() {
            assert!(
                (a - b).abs() < 0.01,
                "frame {} axis {k}: {a} vs {b}",
                t.frame
            );
        }
    }
    // first frame about 1350 m out, last at touchdown
    assert!(
        (truth[0].distance_m - 1350.0).abs() < 20.0,
        "{}",
        truth[0].distance_m
    );
    assert!(truth[5].distance_m < 10.0);
    std::fs::remove_dir_all(&tmp).ok();
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let base = std::env::temp_dir().join(format!("glidepath-sim-det-{}", std::process::id()));
    let mut cfg = tiny_config(3, Profile::Crosswind, Weather::Rain);
    cfg.frames = 3;
    cfg.refs = true;
    render_scenario(&base.join("a"), &cfg, None).unwrap();
    render_scenario(&base.join("b"), &cfg, None).unwrap();
    let a = read_all(&base.join("a"));
    let b = read_all(&base.join("b"));
    assert!(
        a.len() >= 3 + 5 + 6,
        "{:?}",
        a.iter().map(|x| &x.0).collect::<Vec<_>>()
    );
    assert_eq!(a, b);
    let other = SimConfig { seed: 4, ..cfg };
    render_scenario(&base.join("c"), &other, None).unwrap();
    let c = read_all(&base.join("c"));
    let frame = |v: &[(String, Vec<u8>)]| {
        v.iter()
            .find(|x| x.0.ends_with("000001.jpg"))
            .unwrap()
            .1
            .clone()
    };
    assert_ne!(frame(&a), frame(&c));
    // the scenario is readable by the project's own reader
    let sc = glidepath_io::Scenario::open(&base.join("a")).unwrap();
    assert_eq!(sc.references.references.len(), 5);
    assert_eq!(sc.info.label, "difficult");
    std::fs::remove_dir_all(&base).ok();
}

#[test]
fn different_world_seeds_give_different_runways() {
    let a = RunwayGeom::seeded(1);
    let b = RunwayGeom::seeded(2);
    assert_ne!(a.runway, b.runway);
    let cam = small_camera(160, 90, 56.0);
    let pose = Pose {
        pos: [-800.0, 0.0, 42.0],
        roll_deg: 0.0,
        pitch_deg: -1.0,
        yaw_deg: 0.0,
    };
    let sa = Scene::build(a, 1, SceneStyle::Textured, SceneDetail { texel_scale: 4.0 });
    let sb = Scene::build(b, 2, SceneStyle::Textured, SceneDetail { texel_scale: 4.0 });
    let ia = render_frame(&sa, &spec(&cam, pose, 5.0));
    let ib = render_frame(&sb, &spec(&cam, pose, 5.0));
    let diff: f64 = ia
        .as_raw()
        .iter()
        .zip(ib.as_raw())
        .map(|(x, y)| (*x as f64 - *y as f64).abs())
        .sum::<f64>()
        / ia.as_raw().len() as f64;
    assert!(diff > 3.0, "mean abs difference {diff}");
}

#[test]
fn real_texture_worlds_are_deterministic_and_seeded() {
    // the procedural bank, and the UC Merced tiles when GLIDEPATH_DATA has them
    let mut banks = vec![MaterialBank::load(&Textures::Procedural).unwrap()];
    if let Some(dir) = glidepath_testkit::data_dir("ucmerced-runway") {
        banks.push(MaterialBank::load(&Textures::Dir(dir)).unwrap());
    }
    for bank in &banks {
        worlds_are_deterministic_and_seeded(bank);
    }
    // an explicit directory that does not exist is an error, not a silent fallback
    let missing = Textures::Dir(std::env::temp_dir().join("glidepath-no-such-tiles"));
    assert!(MaterialBank::load(&missing).is_err());
}

fn worlds_are_deterministic_and_seeded(bank: &MaterialBank) {
    let detail = SceneDetail { texel_scale: 4.0 };
    let build = |seed: u64| {
        Scene::build_with(
            RunwayGeom::seeded(seed),
            seed,
            SceneStyle::Textured,
            detail,
            bank,
        )
    };
    let (a, a2, b) = (build(5), build(5), build(6));
    assert_eq!(a.textures, bank.source());
    let cam = small_camera(160, 90, 56.0);
    let pose = Pose {
        pos: [-700.0, 0.0, 37.0],
        roll_deg: 0.0,
        pitch_deg: -1.0,
        yaw_deg: 0.0,
    };
    let ia = render_frame(&a, &spec(&cam, pose, 5.0));
    let ia2 = render_frame(&a2, &spec(&cam, pose, 5.0));
    let ib = render_frame(&b, &spec(&cam, pose, 5.0));
    assert_eq!(ia.as_raw(), ia2.as_raw());
    let diff = ia
        .as_raw()
        .iter()
        .zip(ib.as_raw())
        .filter(|(x, y)| x != y)
        .count();
    assert!(diff > ia.as_raw().len() / 2, "{}: {diff}", bank.source());
}
