#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Round-trip property tests of the frame conversions.

use glidepath_geo::*;
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn geodetic_ecef_round_trip(lat in -90.0f64..=90.0, lon in -180.0f64..180.0, alt in -500.0f64..20_000.0) {
        let p = geodetic_to_ecef(lat, lon, alt);
        let (la, lo, al) = ecef_to_geodetic(p);
        prop_assert!((la - lat).abs() < 1e-9, "lat {la} vs {lat}");
        if lat.abs() < 89.999 {
            let dlon = (lo - lon + 540.0).rem_euclid(360.0) - 180.0;
            prop_assert!(dlon.abs() < 1e-9, "lon {lo} vs {lon}");
        }
        prop_assert!((al - alt).abs() < 1e-6, "alt {al} vs {alt}");
    }

    #[test]
    fn enu_round_trip(lat0 in -89.0f64..89.0, lon0 in -180.0f64..180.0, alt0 in -100.0f64..3000.0,
                      e in -20_000.0f64..20_000.0, n in -20_000.0f64..20_000.0, u in -500.0f64..3000.0) {
        let f = LocalFrame::new(lat0, lon0, alt0);
        let (la, lo, al) = f.from_enu([e, n, u]);
        let back = f.to_enu(la, lo, al);
        prop_assert!((back[0] - e).abs() < 1e-5 && (back[1] - n).abs() < 1e-5 && (back[2] - u).abs() < 1e-5,
            "{back:?} vs {:?}", [e, n, u]);
    }

    #[test]
    fn runway_round_trip(lat0 in -80.0f64..80.0, lon0 in -180.0f64..180.0, hdg in 0.0f64..360.0,
                         x in -5000.0f64..3000.0, y in -500.0f64..500.0, z in -10.0f64..600.0) {
        let r = RunwayFrame::new(lat0, lon0, 50.0, hdg);
        let (la, lo, al) = r.from_runway([x, y, z]);
        let back = r.to_runway(la, lo, al);
        prop_assert!((back[0] - x).abs() < 1e-5 && (back[1] - y).abs() < 1e-5 && (back[2] - z).abs() < 1e-5);
        // The rotation keeps horizontal length.
        let enu = r.runway_to_enu([x, y, z]);
        prop_assert!(((enu[0].hypot(enu[1])) - x.hypot(y)).abs() < 1e-6);
    }

    #[test]
    fn vincenty_symmetric_and_close_to_haversine(lat1 in -80.0f64..80.0, lon1 in -180.0f64..180.0,
                                                 dlat in -1.0f64..1.0, dlon in -1.0f64..1.0) {
        let lat2 = (lat1 + dlat).clamp(-89.0, 89.0);
        let lon2 = lon1 + dlon;
        let a = vincenty_inverse(lat1, lon1, lat2, lon2).unwrap();
        let b = vincenty_inverse(lat2, lon2, lat1, lon1).unwrap();
        prop_assert!((a.distance_m - b.distance_m).abs() < 1e-6);
        // The sphere of radius 6378 km differs from the ellipsoid by under 1 %.
        let h = haversine_m(lat1, lon1, lat2, lon2);
        prop_assert!((h - a.distance_m).abs() <= 0.01 * a.distance_m + 1e-6, "h {h} v {}", a.distance_m);
        // Symmetry of azimuths: back azimuth of b equals forward azimuth of a at point 2.
        if a.distance_m > 1.0 {
            let d = (a.azimuth2_deg - (b.azimuth1_deg + 180.0)).rem_euclid(360.0);
            prop_assert!(!(1e-6..=360.0 - 1e-6).contains(&d), "{a:?} {b:?}");
        }
    }
}
