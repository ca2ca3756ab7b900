#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The bundled example scenarios are valid in every file.

use std::path::PathBuf;

use glidepath_io::*;

#[test]
fn bundled_examples_open() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    for (name, label) in [("tiny_clear", "clear"), ("tiny_crosswind", "crosswind")] {
        let dir = root.join(name);
        let s = Scenario::open(&dir).unwrap();
        assert_eq!(s.info.label, label);
        assert_eq!((s.camera.width, s.camera.height), (160, 120));
        assert_eq!(s.image_count(), Some(10));
        assert_eq!(s.telemetry.as_ref().map(Vec::len), Some(10));
        assert_eq!(s.references.references.len(), 2);
        assert!(s.references.references.iter().all(|r| r.corners.is_some()));
        let rw = s.runway.as_ref().unwrap();
        let truth = read_truth(&dir.join("truth.csv")).unwrap();
        assert_eq!(truth.len(), 10);
        // truth distance is the paper's Haversine from telemetry to the landing point.
        for (t, tel) in truth.iter().zip(s.telemetry.as_ref().unwrap()) {
            let d = glidepath_geo_haversine(
                tel.lat_deg,
                tel.lon_deg,
                rw.landing_point.lat,
                rw.landing_point.lon,
            );
            assert!(
                (d - t.distance_m).abs() < 0.05,
                "{name} frame {}: {d} vs {}",
                t.frame,
                t.distance_m
            );
        }
        assert!(read_results(&dir.join("results.csv")).unwrap().len() >= 9);
        let FrameSource::Images(files) = &s.frames else {
            panic!("images expected")
        };
        s.load_frame_image(&files[0]).unwrap();
    }
}

/// The seed paper's Haversine (sphere of 6378 km), written out here so this
/// crate's tests do not depend on glidepath-geo.
fn glidepath_geo_haversine(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let a = ((p2 - p1) / 2.0).sin().powi(2)
        + p1.cos() * p2.cos() * ((lon2 - lon1).to_radians() / 2.0).sin().powi(2);
    2.0 * 6_378_000.0 * a.sqrt().asin()
}
