//! Renders a small top-down "orthophoto" of a simulated runway threshold with
//! the procedural textures: the runway image the monitor's synthetic tests
//! warp into their frames (`crates/monitor/tests/data/runway_threshold.png`),
//! a stand-in, owned by the project, for a real orthophoto tile.
//!
//! `cargo run -p glidepath-sim --example ortho_fixture -- OUT.png [SEED]`
//!
//! The camera looks straight down from 450 m with a narrow field of view, so
//! the view is nearly orthographic: 256 × 256 px of about 0.3 m, like the
//! UC Merced tiles, over the threshold markings, the designator and the
//! paving and grass either side, turned 20° against the image axes.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use glidepath_sim::*;

/// Image side, pixels.
const SIDE: u32 = 256;
/// Ground size of a pixel at the centre, metres.
const PX_M: f64 = 0.3;
/// Camera height, metres.
const HEIGHT_M: f64 = 450.0;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "runway_threshold.png".into());
    let seed: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    let geom = RunwayGeom::seeded(seed);
    let thr_x = geom.thr_x;
    let scene = Scene::build_with(
        geom,
        seed,
        SceneStyle::Textured,
        SceneDetail::default(),
        &MaterialBank::procedural(),
    );
    let hfov = 2.0
        * (f64::from(SIDE) * PX_M / 2.0 / HEIGHT_M)
            .atan()
            .to_degrees();
    let cam = SimConfig {
        width: SIDE,
        height: SIDE,
        hfov_deg: hfov,
        ..SimConfig::default()
    }
    .camera();
    // Straight down (a 90° mount on a level airframe), the image's top
    // towards the runway's far end, over the threshold bar and the piano keys.
    let spec = FrameSpec {
        camera: &cam,
        mount_deg: 90.0,
        pose: Pose {
            pos: [thr_x + 28.0, 6.0, HEIGHT_M],
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 20.0,
        },
        pose_open: None,
        weather: Weather::Clear,
        noise_seed: 0,
        sensor: false,
    };
    let img = render_frame(&scene, &spec);
    img.save(&out).unwrap();
    eprintln!(
        "wrote {out}: world {seed}, {SIDE}x{SIDE} px, {PX_M} m/px, {}",
        scene.textures
    );
}
