#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Synthetic approaches: project the runway from a known pose, add pixel
//! noise, recover the pose.

use glidepath_guidance::{
    body_to_runway, camera_to_body, estimate_pose, guidance_from_pose, project_runway, Attitude,
    CameraPose, GuidanceConfig, GuidanceError, RunwayModel,
};
use glidepath_io::Camera;
use nalgebra::Vector3;
use proptest::prelude::*;

fn camera(distortion: Option<[f64; 5]>) -> Camera {
    Camera {
        width: 1280,
        height: 720,
        fx: 1000.0,
        fy: 1000.0,
        cx: 640.0,
        cy: 360.0,
        static_point: [640.0, 360.0],
        distortion,
    }
}

/// Small deterministic generator (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
    fn gauss(&mut self) -> f64 {
        let u1 = self.next().max(1e-300);
        let u2 = self.next();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A pose in the approach envelope. `d_thr` is the distance before the
/// threshold (all corners must be in front of a forward camera).
#[allow(clippy::too_many_arguments)]
fn pose(
    model: &RunwayModel,
    d_thr: f64,
    lateral: f64,
    glide_deg: f64,
    yaw: f64,
    roll: f64,
    dpitch: f64,
    mount: f64,
) -> CameraPose {
    let along = d_thr + model.threshold_to_landing_m;
    let z = along * glide_deg.to_radians().tan();
    let att = Attitude {
        roll_deg: roll,
        pitch_deg: -glide_deg + dpitch + mount,
        yaw_deg: yaw,
    };
    let rot_cw = body_to_runway(&att) * camera_to_body(mount);
    CameraPose::from_camera_to_world(rot_cw, Vector3::new(-along, lateral, z))
}

#[test]
fn noise_free_round_trip_is_exact() {
    let model = RunwayModel::new(30.0, 1800.0, 300.0).unwrap();
    let cam = camera(Some([-0.1, 0.02, 0.0005, -0.0003, 0.0]));
    let p = pose(&model, 700.0, 35.0, 3.5, 6.0, -4.0, 1.0, 5.0);
    let cfg = GuidanceConfig {
        mount_pitch_deg: 5.0,
        ..GuidanceConfig::default()
    };
    let px = project_runway(&p, &cam, &model).unwrap();
    let est = estimate_pose(&px, &cam, &model, &cfg).unwrap();
    assert!(est.rms_px < 1e-6, "rms {}", est.rms_px);
    assert!(
        (est.pose.centre - p.centre).norm() < 1e-3,
        "{:?}",
        est.pose.centre
    );
    let g = est.guidance(&cfg);
    let t = guidance_from_pose(&p, &cfg);
    assert!((g.lateral_m - 35.0).abs() < 1e-3);
    assert!((g.along_track_m - 1000.0).abs() < 1e-3);
    assert!((g.glide_path_deg - 3.5).abs() < 1e-6);
    assert!((g.glide_deviation_deg - 0.5).abs() < 1e-6);
    assert!((g.heading_rel_deg - 6.0).abs() < 1e-6);
    assert!((g.roll_deg + 4.0).abs() < 1e-6);
    assert!((g.pitch_deg - t.pitch_deg).abs() < 1e-6);
    assert!(g.sigma_lateral_m > 0.0 && g.sigma_height_m > 0.0);
}

/// Error statistics over random envelope poses with 0.5 px noise.
#[test]
fn noisy_envelope_errors_are_bounded() {
    let mut rng = Rng(7);
    let cfg = GuidanceConfig {
        pixel_sigma_px: 0.5,
        ..GuidanceConfig::default()
    };
    let mut worst_lat = 0.0f64;
    let mut worst_h = 0.0f64;
    let mut worst_along = 0.0f64;
    let mut n = 0;
    let mut within_3sigma = 0;
    let mut tries = 0;
    while n < 300 {
        tries += 1;
        assert!(tries < 2000, "too many rejected samples");
        let off = rng.uniform(0.0, 400.0);
        let model =
            RunwayModel::new(rng.uniform(23.0, 60.0), rng.uniform(800.0, 3000.0), off).unwrap();
        let dist = if rng.next() < 0.5 {
            Some([
                rng.uniform(-0.15, 0.05),
                rng.uniform(-0.02, 0.05),
                0.0,
                0.0,
                0.0,
            ])
        } else {
            None
        };
        let cam = camera(dist);
        let d = rng.uniform(50.0, 1500.0);
        let lat = rng.uniform(-100.0, 100.0);
        let glide = rng.uniform(2.0, 8.0);
        let p = pose(
            &model,
            d,
            lat,
            glide,
            rng.uniform(-15.0, 15.0),
            rng.uniform(-10.0, 10.0),
            rng.uniform(-3.0, 3.0),
            0.0,
        );
        let Ok(mut px) = project_runway(&p, &cam, &model) else {
            continue;
        };
        for q in px.iter_mut() {
            q[0] += 0.5 * rng.gauss();
            q[1] += 0.5 * rng.gauss();
        }
        let est = match estimate_pose(&px, &cam, &model, &cfg) {
            Ok(e) => e,
            Err(e) => {
                let tp = project_runway(&p, &cam, &model).unwrap();
                panic!("d {d} lat {lat} glide {glide}: {e}; true {:?} noisy {px:?} model {model:?} cam {cam:?}", tp);
            }
        };
        let g = est.guidance(&cfg);
        let truth = guidance_from_pose(&p, &cfg);
        let range = truth.slant_range_m;
        let el = (g.lateral_m - truth.lateral_m).abs();
        let eh = (g.height_m - truth.height_m).abs();
        let ea = (g.along_track_m - truth.along_track_m).abs();
        worst_lat = worst_lat.max(el / range);
        worst_h = worst_h.max(eh / range);
        worst_along = worst_along.max(ea / range);
        if el <= 3.0 * g.sigma_lateral_m && eh <= 3.0 * g.sigma_height_m {
            within_3sigma += 1;
        }
        n += 1;
    }
    println!(
        "worst relative errors: lateral {worst_lat:.5}, height {worst_h:.5}, along {worst_along:.5}; within 3 sigma {within_3sigma}/{n}"
    );
    // 0.5 px at f = 1000 px is 5e-4 rad; bounds leave room for the weak depth at long range
    assert!(worst_lat < 0.01, "lateral error {worst_lat} of range");
    assert!(worst_h < 0.01, "height error {worst_h} of range");
    assert!(
        worst_along < 0.1,
        "along-track error {worst_along} of range"
    );
    assert!(
        within_3sigma >= n * 95 / 100,
        "{within_3sigma}/{n} within 3 sigma"
    );
}

#[test]
fn degenerate_inputs_are_errors() {
    let model = RunwayModel::new(30.0, 1800.0, 300.0).unwrap();
    let cam = camera(None);
    let cfg = GuidanceConfig::default();
    let collinear = [
        [100.0, 500.0],
        [300.0, 400.0],
        [500.0, 300.0],
        [700.0, 200.0],
    ];
    assert!(matches!(
        estimate_pose(&collinear, &cam, &model, &cfg),
        Err(GuidanceError::Degenerate(_))
    ));
    let good = project_runway(
        &pose(&model, 500.0, 10.0, 3.0, 2.0, 1.0, 0.0, 0.0),
        &cam,
        &model,
    )
    .unwrap();
    assert!(estimate_pose(&good, &cam, &model, &cfg).is_ok());
    let mut nan = good;
    nan[2][1] = f64::NAN;
    assert!(matches!(
        estimate_pose(&nan, &cam, &model, &cfg),
        Err(GuidanceError::NotFinite { .. })
    ));
    let inf = [
        [f64::INFINITY, 500.0],
        [600.0, 300.0],
        [680.0, 300.0],
        [780.0, 500.0],
    ];
    assert!(estimate_pose(&inf, &cam, &model, &cfg).is_err());
    // mirrored order (a left/right swap)
    let mirrored = [good[3], good[2], good[1], good[0]];
    assert!(estimate_pose(&mirrored, &cam, &model, &cfg).is_err());
    // a pose with corners behind the camera cannot be projected
    let behind = pose(&model, -100.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0);
    assert!(matches!(
        project_runway(&behind, &cam, &model),
        Err(GuidanceError::BehindCamera { .. })
    ));
    // projecting near corners from behind the camera flips them above the
    // horizon; the result must be an error, not a pose
    let c = behind.centre;
    let pts: Vec<[f64; 2]> = model
        .corners_3d()
        .iter()
        .map(|p| {
            let q = behind.rot_wc * (p - c);
            [640.0 + 1000.0 * q[0] / q[2], 360.0 + 1000.0 * q[1] / q[2]]
        })
        .collect();
    let flipped = [pts[0], pts[1], pts[2], pts[3]];
    assert!(estimate_pose(&flipped, &cam, &model, &cfg).is_err());
    // a trapezoid far too wide for the runway's aspect (a rigid 30 x 1800 m
    // rectangle cannot look like this) is rejected by the reprojection limit
    let wrong = [
        [100.0, 700.0],
        [400.0, 300.0],
        [900.0, 300.0],
        [1200.0, 700.0],
    ];
    let r = estimate_pose(&wrong, &cam, &model, &cfg);
    assert!(r.is_err(), "{r:?}");
    // bad camera
    let mut bad = cam.clone();
    bad.fy = 0.0;
    assert!(matches!(
        estimate_pose(&good, &bad, &model, &cfg),
        Err(GuidanceError::BadCamera(_))
    ));
    assert!(RunwayModel::new(f64::NAN, 1800.0, 0.0).is_err());
    assert!(RunwayModel::new(30.0, -1.0, 0.0).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, .. ProptestConfig::default() })]

    /// pose -> corners -> pose is the identity (noise-free, with distortion and mount pitch)
    #[test]
    fn round_trip(
        d in 50.0f64..1500.0,
        lat in -100.0f64..100.0,
        glide in 2.0f64..8.0,
        yaw in -15.0f64..15.0,
        roll in -10.0f64..10.0,
        dpitch in -3.0f64..3.0,
        mount in 0.0f64..8.0,
        k1 in -0.15f64..0.05,
    ) {
        let model = RunwayModel::new(45.0, 2500.0, 300.0).unwrap();
        let cam = camera(Some([k1, 0.01, 0.0, 0.0, 0.0]));
        let p = pose(&model, d, lat, glide, yaw, roll, dpitch, mount);
        let cfg = GuidanceConfig { mount_pitch_deg: mount, ..GuidanceConfig::default() };
        let px = project_runway(&p, &cam, &model);
        prop_assume!(px.is_ok());
        let px = px.unwrap();
        let est = estimate_pose(&px, &cam, &model, &cfg).unwrap();
        let range = p.centre.norm();
        prop_assert!((est.pose.centre - p.centre).norm() < 1e-5 * range, "{:?} vs {:?}", est.pose.centre, p.centre);
        let g = est.guidance(&cfg);
        prop_assert!((g.heading_rel_deg - yaw).abs() < 1e-4);
        prop_assert!((g.roll_deg - roll).abs() < 1e-4);
        prop_assert!((g.glide_path_deg - glide).abs() < 1e-4);
        let back = project_runway(&est.pose, &cam, &model).unwrap();
        for i in 0..4 {
            prop_assert!((back[i][0] - px[i][0]).abs() < 1e-4 && (back[i][1] - px[i][1]).abs() < 1e-4);
        }
    }

    /// arbitrary pixels never panic
    #[test]
    fn garbage_never_panics(c in prop::array::uniform8(-1e6f64..1e6)) {
        let model = RunwayModel::new(30.0, 1800.0, 300.0).unwrap();
        let corners = [[c[0], c[1]], [c[2], c[3]], [c[4], c[5]], [c[6], c[7]]];
        let _ = estimate_pose(&corners, &camera(Some([-0.1, 0.0, 0.0, 0.0, 0.0])), &model, &GuidanceConfig::default());
    }
}

#[test]
fn telemetry_prediction_matches_projection() {
    use glidepath_guidance::predict_corners_from_telemetry;
    use glidepath_io::{GeoPoint, Runway, TelemetryRow};
    let lp = GeoPoint {
        lat: 44.6,
        lon: -0.32,
        alt_m: 335.0,
    };
    let heading = 35.6;
    let frame = glidepath_geo::RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, heading);
    let (tl, tn, ta) = frame.from_runway([-300.0, 0.0, 0.0]);
    let (el, en, ea) = frame.from_runway([1900.0, 0.0, 0.0]);
    let runway = Runway {
        name: "T".into(),
        threshold: GeoPoint {
            lat: tl,
            lon: tn,
            alt_m: ta,
        },
        end: GeoPoint {
            lat: el,
            lon: en,
            alt_m: ea,
        },
        landing_point: lp,
        width_m: 45.0,
        length_m: 2200.0,
        heading_deg: heading,
    };
    let model = RunwayModel::from_runway(&runway).unwrap();
    assert!((model.threshold_to_landing_m - 300.0).abs() < 1e-3);
    let mount = 5.0;
    let p = pose(&model, 600.0, -12.0, 3.2, 4.0, -3.0, 1.0, mount);
    let (lat, lon, alt) = frame.from_runway([p.centre[0], p.centre[1], p.centre[2]]);
    let tel = TelemetryRow {
        frame: 0,
        time_s: 0.0,
        lat_deg: lat,
        lon_deg: lon,
        alt_m: alt,
        roll_deg: -3.0,
        pitch_deg: -3.2 + 1.0 + mount,
        heading_deg: heading + 4.0,
        ground_speed_mps: 30.0,
        track_deg: heading,
        landing_active: true,
    };
    let cam = camera(None);
    let pred = predict_corners_from_telemetry(&tel, &runway, &cam, mount).unwrap();
    let want = project_runway(&p, &cam, &model).unwrap();
    for i in 0..4 {
        assert!(
            (pred[i][0] - want[i][0]).abs() < 0.05 && (pred[i][1] - want[i][1]).abs() < 0.05,
            "{pred:?} vs {want:?}"
        );
    }
    // and the estimator recovers the telemetry position from the prediction
    let cfg = GuidanceConfig {
        mount_pitch_deg: mount,
        ..GuidanceConfig::default()
    };
    let g = glidepath_guidance::estimate_guidance(&pred, &cam, &runway, &cfg).unwrap();
    assert!((g.lateral_m + 12.0).abs() < 0.05 && (g.heading_rel_deg - 4.0).abs() < 0.01);
    let each = glidepath_guidance::predict_corners(&(&tel).into(), &runway, &cam, mount).unwrap();
    assert_eq!(each.map(|c| c.unwrap()), pred);
    // from just past the threshold the near corners are behind the camera
    let mut late = tel;
    let (la, lo, al) = frame.from_runway([-250.0, 0.0, 13.0]);
    (late.lat_deg, late.lon_deg, late.alt_m) = (la, lo, al);
    let each = glidepath_guidance::predict_corners(&(&late).into(), &runway, &cam, mount).unwrap();
    assert!(each[0].is_none() && each[3].is_none() && each[1].is_some() && each[2].is_some());
    assert!(predict_corners_from_telemetry(&late, &runway, &cam, mount).is_err());
    let mut bad = tel;
    bad.alt_m = f64::NAN;
    assert!(predict_corners_from_telemetry(&bad, &runway, &cam, mount).is_err());
}
