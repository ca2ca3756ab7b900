//! Geodesy for glidepath: the seed paper's Haversine distance, the WGS84
//! inverse problem (Vincenty), and exact conversions between WGS84 geodetic
//! coordinates, Earth-centred Earth-fixed (ECEF) coordinates, a local
//! east-north-up (ENU) frame and a runway frame.
//!
//! Angles are degrees at the API and radians inside. Distances are metres.
//!
//! The runway frame has its origin at the landing point, `x` along the
//! runway in the landing direction, `y` to the left (as seen by an aircraft
//! landing) and `z` up; it is right-handed.

use std::f64::consts::PI;

/// Sphere radius the seed paper uses for its Haversine distance: 6378 km.
pub const PAPER_EARTH_RADIUS_M: f64 = 6_378_000.0;

/// An ellipsoid of revolution given by its semi-major axis and flattening.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Semi-major (equatorial) axis, metres.
    pub a: f64,
    /// Flattening `(a - b) / a`.
    pub f: f64,
}

impl Ellipsoid {
    /// WGS84: a = 6 378 137 m, 1/f = 298.257 223 563.
    pub const WGS84: Ellipsoid = Ellipsoid {
        a: 6_378_137.0,
        f: 1.0 / 298.257_223_563,
    };

    /// Semi-minor (polar) axis, metres.
    pub fn b(&self) -> f64 {
        self.a * (1.0 - self.f)
    }

    /// First eccentricity squared, `f (2 - f)`.
    pub fn e2(&self) -> f64 {
        self.f * (2.0 - self.f)
    }
}

/// Errors of the geodesy functions.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeoError {
    /// A coordinate is not finite or out of its range.
    #[error("invalid {what}: {value} (must be finite{range})")]
    InvalidCoordinate {
        /// Which coordinate (`lat1`, `lon2`, `heading`, ...).
        what: &'static str,
        /// The offending value.
        value: f64,
        /// A description of the allowed range, e.g. `" and within ±90°"`.
        range: &'static str,
    },
    /// Vincenty's iteration did not converge (nearly antipodal points).
    #[error(
        "Vincenty inverse did not converge after {iterations} iterations (points nearly antipodal)"
    )]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
    },
}

fn check_lat(what: &'static str, v: f64) -> Result<(), GeoError> {
    if v.is_finite() && (-90.0..=90.0).contains(&v) {
        Ok(())
    } else {
        Err(GeoError::InvalidCoordinate {
            what,
            value: v,
            range: " and within ±90°",
        })
    }
}

fn check_finite(what: &'static str, v: f64) -> Result<(), GeoError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(GeoError::InvalidCoordinate {
            what,
            value: v,
            range: "",
        })
    }
}

/// Haversine great-circle distance on a sphere of radius 6378 km, as the
/// seed paper's equation (6) intends:
/// `l = 2 r asin( sqrt( sin²(Δlat/2) + cos lat1 cos lat2 sin²(Δlon/2) ) )`.
///
/// The paper prints the square root over the first term only
/// (`asin(√D_Lat + cos·cos·D_Lon)`); that is a typesetting slip — the
/// Haversine formula takes the root of the whole sum, which is what this
/// function computes. Inputs in degrees; returns metres. NaN in, NaN out.
pub fn haversine_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    haversine_on_sphere(lat1_deg, lon1_deg, lat2_deg, lon2_deg, PAPER_EARTH_RADIUS_M)
}

/// Haversine distance on a sphere of the given radius (metres).
pub fn haversine_on_sphere(
    lat1_deg: f64,
    lon1_deg: f64,
    lat2_deg: f64,
    lon2_deg: f64,
    radius_m: f64,
) -> f64 {
    let (p1, p2) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let d_lat = (0.5 * (p2 - p1)).sin().powi(2);
    let d_lon = (0.5 * (lon2_deg - lon1_deg).to_radians()).sin().powi(2);
    let h = (d_lat + p1.cos() * p2.cos() * d_lon).clamp(0.0, 1.0);
    2.0 * radius_m * h.sqrt().asin()
}

/// The solution of the inverse geodesic problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inverse {
    /// Length of the geodesic, metres.
    pub distance_m: f64,
    /// Azimuth of the geodesic at point 1, degrees clockwise from north, in [0, 360).
    pub azimuth1_deg: f64,
    /// Forward azimuth at point 2 (the direction of travel on arrival, not
    /// the back-bearing), degrees clockwise from north, in [0, 360).
    pub azimuth2_deg: f64,
}

/// Vincenty's inverse solution on WGS84: distance and azimuths from point 1
/// to point 2 (degrees in). Accurate to well under a millimetre except for
/// nearly antipodal points, where it may return [`GeoError::NoConvergence`].
pub fn vincenty_inverse(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> Result<Inverse, GeoError> {
    vincenty_inverse_on(&Ellipsoid::WGS84, lat1, lon1, lat2, lon2)
}

fn norm360(deg: f64) -> f64 {
    let d = deg.rem_euclid(360.0);
    if d >= 360.0 {
        0.0
    } else {
        d
    }
}

/// Vincenty's inverse solution (Survey Review 1975) on any ellipsoid.
pub fn vincenty_inverse_on(
    ell: &Ellipsoid,
    lat1: f64,
    lon1: f64,
    lat2: f64,
    lon2: f64,
) -> Result<Inverse, GeoError> {
    check_lat("lat1", lat1)?;
    check_lat("lat2", lat2)?;
    check_finite("lon1", lon1)?;
    check_finite("lon2", lon2)?;
    let (a, f) = (ell.a, ell.f);
    let b = ell.b();
    // Longitude difference reduced to (-π, π].
    let mut l = (lon2 - lon1).to_radians().rem_euclid(2.0 * PI);
    if l > PI {
        l -= 2.0 * PI;
    }
    let u1 = ((1.0 - f) * lat1.to_radians().tan()).atan();
    let u2 = ((1.0 - f) * lat2.to_radians().tan()).atan();
    let (su1, cu1) = u1.sin_cos();
    let (su2, cu2) = u2.sin_cos();

    let mut lambda = l;
    let max_iter = 200;
    let mut it = 0;
    loop {
        it += 1;
        let (sl, cl) = lambda.sin_cos();
        let t1 = cu2 * sl;
        let t2 = cu1 * su2 - su1 * cu2 * cl;
        let sin_sigma = (t1 * t1 + t2 * t2).sqrt();
        if sin_sigma == 0.0 {
            // Coincident points (or exactly antipodal on the sphere).
            let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
            if cos_sigma > 0.0 {
                return Ok(Inverse {
                    distance_m: 0.0,
                    azimuth1_deg: 0.0,
                    azimuth2_deg: 0.0,
                });
            }
            return Err(GeoError::NoConvergence { iterations: it });
        }
        let cos_sigma = su1 * su2 + cu1 * cu2 * cl;
        let sigma = sin_sigma.atan2(cos_sigma);
        let sin_alpha = cu1 * cu2 * sl / sin_sigma;
        let cos2_alpha = 1.0 - sin_alpha * sin_alpha;
        // On the equator cos²α = 0 and the term is undefined; it is then 0.
        let cos_2sm = if cos2_alpha != 0.0 {
            cos_sigma - 2.0 * su1 * su2 / cos2_alpha
        } else {
            0.0
        };
        let c = f / 16.0 * cos2_alpha * (4.0 + f * (4.0 - 3.0 * cos2_alpha));
        let lambda_prev = lambda;
        lambda = l
            + (1.0 - c)
                * f
                * sin_alpha
                * (sigma
                    + c * sin_sigma * (cos_2sm + c * cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)));
        if !lambda.is_finite() || lambda.abs() > PI * 1.0000001 {
            return Err(GeoError::NoConvergence { iterations: it });
        }
        if (lambda - lambda_prev).abs() < 1e-13 {
            let u_sq = cos2_alpha * (a * a - b * b) / (b * b);
            let big_a =
                1.0 + u_sq / 16384.0 * (4096.0 + u_sq * (-768.0 + u_sq * (320.0 - 175.0 * u_sq)));
            let big_b = u_sq / 1024.0 * (256.0 + u_sq * (-128.0 + u_sq * (74.0 - 47.0 * u_sq)));
            let delta_sigma = big_b
                * sin_sigma
                * (cos_2sm
                    + big_b / 4.0
                        * (cos_sigma * (-1.0 + 2.0 * cos_2sm * cos_2sm)
                            - big_b / 6.0
                                * cos_2sm
                                * (-3.0 + 4.0 * sin_sigma * sin_sigma)
                                * (-3.0 + 4.0 * cos_2sm * cos_2sm)));
            let s = b * big_a * (sigma - delta_sigma);
            let (sl, cl) = lambda.sin_cos();
            let az1 = (cu2 * sl).atan2(cu1 * su2 - su1 * cu2 * cl);
            let az2 = (cu1 * sl).atan2(-su1 * cu2 + cu1 * su2 * cl);
            return Ok(Inverse {
                distance_m: s,
                azimuth1_deg: norm360(az1.to_degrees()),
                azimuth2_deg: norm360(az2.to_degrees()),
            });
        }
        if it >= max_iter {
            return Err(GeoError::NoConvergence { iterations: it });
        }
    }
}

/// WGS84 geodetic coordinates (degrees, metres above the ellipsoid) to ECEF metres.
pub fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, alt_m: f64) -> [f64; 3] {
    let ell = Ellipsoid::WGS84;
    let (sp, cp) = lat_deg.to_radians().sin_cos();
    let (sl, cl) = lon_deg.to_radians().sin_cos();
    let e2 = ell.e2();
    let n = ell.a / (1.0 - e2 * sp * sp).sqrt();
    [
        (n + alt_m) * cp * cl,
        (n + alt_m) * cp * sl,
        (n * (1.0 - e2) + alt_m) * sp,
    ]
}

/// ECEF metres to WGS84 geodetic `(lat_deg, lon_deg, alt_m)`.
///
/// Iterates the latitude to machine precision; valid at any altitude above
/// a few kilometres below the surface, including at the poles.
pub fn ecef_to_geodetic(p: [f64; 3]) -> (f64, f64, f64) {
    let ell = Ellipsoid::WGS84;
    let (a, e2) = (ell.a, ell.e2());
    let [x, y, z] = p;
    let lon = y.atan2(x);
    let r = x.hypot(y);
    // Start from the parametric approximation, then iterate
    // lat = atan2(z + e² N sin lat, r), which converges at rate ~e².
    let mut lat = z.atan2(r * (1.0 - e2));
    for _ in 0..30 {
        let s = lat.sin();
        let n = a / (1.0 - e2 * s * s).sqrt();
        let next = (z + e2 * n * s).atan2(r);
        let done = (next - lat).abs() < 1e-15;
        lat = next;
        if done {
            break;
        }
    }
    let (s, c) = lat.sin_cos();
    // Height valid everywhere (no division by cos lat).
    let h = r * c + z * s - a * (1.0 - e2 * s * s).sqrt();
    (lat.to_degrees(), lon.to_degrees(), h)
}

/// A local east-north-up tangent frame at a WGS84 origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    origin_ecef: [f64; 3],
    /// Rows: east, north, up unit vectors in ECEF.
    rot: [[f64; 3]; 3],
    lat0: f64,
    lon0: f64,
    alt0: f64,
}

impl LocalFrame {
    /// The ENU frame whose origin is at `(lat0, lon0, alt0)` (degrees, metres).
    pub fn new(lat0: f64, lon0: f64, alt0: f64) -> LocalFrame {
        let (sp, cp) = lat0.to_radians().sin_cos();
        let (sl, cl) = lon0.to_radians().sin_cos();
        LocalFrame {
            origin_ecef: geodetic_to_ecef(lat0, lon0, alt0),
            rot: [
                [-sl, cl, 0.0],
                [-sp * cl, -sp * sl, cp],
                [cp * cl, cp * sl, sp],
            ],
            lat0,
            lon0,
            alt0,
        }
    }

    /// The origin `(lat, lon, alt)`.
    pub fn origin(&self) -> (f64, f64, f64) {
        (self.lat0, self.lon0, self.alt0)
    }

    /// ECEF to ENU metres.
    pub fn ecef_to_enu(&self, p: [f64; 3]) -> [f64; 3] {
        let d = [
            p[0] - self.origin_ecef[0],
            p[1] - self.origin_ecef[1],
            p[2] - self.origin_ecef[2],
        ];
        let r = &self.rot;
        [
            r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
            r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
            r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
        ]
    }

    /// ENU metres to ECEF.
    pub fn enu_to_ecef(&self, enu: [f64; 3]) -> [f64; 3] {
        let r = &self.rot;
        let o = &self.origin_ecef;
        [
            o[0] + r[0][0] * enu[0] + r[1][0] * enu[1] + r[2][0] * enu[2],
            o[1] + r[0][1] * enu[0] + r[1][1] * enu[1] + r[2][1] * enu[2],
            o[2] + r[0][2] * enu[0] + r[1][2] * enu[1] + r[2][2] * enu[2],
        ]
    }

    /// WGS84 `(lat, lon, alt)` to ENU `[east, north, up]` metres.
    pub fn to_enu(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        self.ecef_to_enu(geodetic_to_ecef(lat, lon, alt))
    }

    /// ENU `[east, north, up]` metres to WGS84 `(lat, lon, alt)`.
    pub fn from_enu(&self, enu: [f64; 3]) -> (f64, f64, f64) {
        ecef_to_geodetic(self.enu_to_ecef(enu))
    }
}

/// The runway frame: origin at the landing point, `x` along the runway in
/// the landing direction, `y` to the left, `z` up (the local vertical at the
/// landing point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunwayFrame {
    enu: LocalFrame,
    /// sin and cos of the heading.
    sh: f64,
    ch: f64,
    heading_deg: f64,
}

impl RunwayFrame {
    /// The frame of a runway whose landing point is at `(lat, lon, alt)` and
    /// whose landing direction has true heading `heading_deg` (clockwise from north).
    pub fn new(
        landing_point_lat: f64,
        landing_point_lon: f64,
        landing_point_alt: f64,
        heading_deg: f64,
    ) -> RunwayFrame {
        let (sh, ch) = heading_deg.to_radians().sin_cos();
        RunwayFrame {
            enu: LocalFrame::new(landing_point_lat, landing_point_lon, landing_point_alt),
            sh,
            ch,
            heading_deg,
        }
    }

    /// The ENU frame at the landing point.
    pub fn local_frame(&self) -> &LocalFrame {
        &self.enu
    }

    /// The runway heading, degrees.
    pub fn heading_deg(&self) -> f64 {
        self.heading_deg
    }

    /// ENU at the landing point to runway `[x, y, z]`.
    pub fn enu_to_runway(&self, enu: [f64; 3]) -> [f64; 3] {
        let [e, n, u] = enu;
        // x = (sin h, cos h) · (e, n); y (left) = (-cos h, sin h) · (e, n).
        [self.sh * e + self.ch * n, -self.ch * e + self.sh * n, u]
    }

    /// Runway `[x, y, z]` to ENU at the landing point.
    pub fn runway_to_enu(&self, xyz: [f64; 3]) -> [f64; 3] {
        let [x, y, z] = xyz;
        [self.sh * x - self.ch * y, self.ch * x + self.sh * y, z]
    }

    /// WGS84 `(lat, lon, alt)` to runway `[x, y, z]` metres.
    pub fn to_runway(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        self.enu_to_runway(self.enu.to_enu(lat, lon, alt))
    }

    /// Runway `[x, y, z]` metres to WGS84 `(lat, lon, alt)`.
    pub fn from_runway(&self, xyz: [f64; 3]) -> (f64, f64, f64) {
        self.enu.from_enu(self.runway_to_enu(xyz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dms(d: f64, m: f64, s: f64) -> f64 {
        d.signum() * (d.abs() + m / 60.0 + s / 3600.0)
    }

    #[test]
    fn haversine_quarter_meridian_and_equator() {
        // A quarter of a meridian on the paper's sphere is π r / 2.
        let q = haversine_m(0.0, 0.0, 90.0, 0.0);
        assert!((q - PI * PAPER_EARTH_RADIUS_M / 2.0).abs() < 1e-6, "{q}");
        // One degree along the equator: r π / 180 = 111 317.10 m.
        let d = haversine_m(0.0, 10.0, 0.0, 11.0);
        assert!((d - 111_317.099_692).abs() < 1e-3, "{d}");
        assert_eq!(haversine_m(12.0, 34.0, 12.0, 34.0), 0.0);
        // Antipodes: half the circumference, no NaN from rounding past 1.
        let h = haversine_m(10.0, 20.0, -10.0, -160.0);
        // asin is ill-conditioned at 1, so allow a metre.
        assert!((h - PI * PAPER_EARTH_RADIUS_M).abs() < 1.0, "{h}");
    }

    #[test]
    fn haversine_is_not_the_misprinted_formula() {
        // The printed form asin(√D_lat + cos cos D_lon) differs when both terms
        // are non-zero; check we take the root of the sum.
        let (la1, lo1, la2, lo2) = (51.0_f64, -1.0_f64, 51.01_f64, -0.99_f64);
        let dlat = (0.5 * (la2 - la1).to_radians()).sin().powi(2);
        let dlon = (0.5 * (lo2 - lo1).to_radians()).sin().powi(2);
        let cc = la1.to_radians().cos() * la2.to_radians().cos();
        let right = 2.0 * PAPER_EARTH_RADIUS_M * (dlat + cc * dlon).sqrt().asin();
        let misprint = 2.0 * PAPER_EARTH_RADIUS_M * (dlat.sqrt() + cc * dlon).asin();
        let got = haversine_m(la1, lo1, la2, lo2);
        assert!((got - right).abs() < 1e-9);
        assert!((got - misprint).abs() > 100.0);
    }

    #[test]
    fn vincenty_flinders_peak_buninyong() {
        // Geoscience Australia / Vincenty worked example (GRS80 ≈ WGS84 here).
        let lat1 = -dms(37.0, 57.0, 3.72030);
        let lon1 = dms(144.0, 25.0, 29.52440);
        let lat2 = -dms(37.0, 39.0, 10.15610);
        let lon2 = dms(143.0, 55.0, 35.38390);
        let inv = vincenty_inverse(lat1, lon1, lat2, lon2).unwrap();
        assert!((inv.distance_m - 54_972.271).abs() < 1e-3, "{inv:?}");
        assert!((inv.azimuth1_deg - dms(306.0, 52.0, 5.37)).abs() < 0.01 / 3600.0);
        // Published reverse azimuth 127°10′25.07″; ours is the forward one.
        let fwd2 = dms(127.0, 10.0, 25.07) + 180.0;
        assert!((inv.azimuth2_deg - fwd2).abs() < 0.01 / 3600.0, "{inv:?}");
    }

    #[test]
    fn vincenty_1975_table_lines() {
        // Vincenty (1975), Survey Review XXII 176, test lines (a)–(c):
        // Bessel for (a), International 1924 for (b), (c).
        let bessel = Ellipsoid {
            a: 6_377_397.155,
            f: 1.0 / 299.152_812_8,
        };
        let intl = Ellipsoid {
            a: 6_378_388.0,
            f: 1.0 / 297.0,
        };
        let cases = [
            (
                bessel,
                dms(55.0, 45.0, 0.0),
                -dms(33.0, 26.0, 0.0),
                dms(108.0, 13.0, 0.0),
                14_110_526.170,
                dms(96.0, 36.0, 8.79960),
                dms(137.0, 52.0, 22.01454),
            ),
            (
                intl,
                dms(37.0, 19.0, 54.95367),
                dms(26.0, 7.0, 42.83946),
                dms(41.0, 28.0, 35.50729),
                4_085_966.703,
                dms(95.0, 27.0, 59.63089),
                dms(118.0, 5.0, 58.96161),
            ),
            (
                intl,
                dms(35.0, 16.0, 11.24862),
                dms(67.0, 22.0, 14.77638),
                dms(137.0, 47.0, 28.31435),
                8_084_823.839,
                dms(15.0, 44.0, 23.74850),
                dms(144.0, 55.0, 39.92147),
            ),
        ];
        for (ell, p1, p2, l, s, a1, a2) in cases {
            let inv = vincenty_inverse_on(&ell, p1, 0.0, p2, l).unwrap();
            assert!((inv.distance_m - s).abs() < 2e-3, "{inv:?} vs {s}");
            assert!(
                (inv.azimuth1_deg - a1).abs() < 1e-4 / 3600.0 * 100.0,
                "{inv:?}"
            );
            // Vincenty tabulates α2 as the forward azimuth at point 2.
            assert!(
                (inv.azimuth2_deg - a2).abs() < 1e-4 / 3600.0 * 100.0,
                "{inv:?} vs α2 {a2}"
            );
        }
    }

    #[test]
    fn vincenty_geographiclib_jfk_lhr() {
        // GeographicLib's documented example: JFK (40.6, -73.8) to LHR (51.6, -0.5).
        let inv = vincenty_inverse(40.6, -73.8, 51.6, -0.5).unwrap();
        assert!((inv.distance_m - 5_551_759.400).abs() < 1e-3, "{inv:?}");
        assert!((inv.azimuth1_deg - 51.198_882_845).abs() < 1e-7, "{inv:?}");
        assert!((inv.azimuth2_deg - 107.821_776_735).abs() < 1e-7, "{inv:?}");
    }

    #[test]
    fn vincenty_edge_cases() {
        let z = vincenty_inverse(10.0, 10.0, 10.0, 10.0).unwrap();
        assert_eq!(z.distance_m, 0.0);
        // Along the equator: a × Δλ.
        let e = vincenty_inverse(0.0, 0.0, 0.0, 1.0).unwrap();
        assert!(
            (e.distance_m - 6_378_137.0 * PI / 180.0).abs() < 1e-6,
            "{e:?}"
        );
        assert!((e.azimuth1_deg - 90.0).abs() < 1e-9);
        // Across the antimeridian equals the short way.
        let a = vincenty_inverse(10.0, 179.5, 10.0, -179.5).unwrap();
        let b = vincenty_inverse(10.0, -0.5, 10.0, 0.5).unwrap();
        assert!((a.distance_m - b.distance_m).abs() < 1e-6);
        assert!(matches!(
            vincenty_inverse(91.0, 0.0, 0.0, 0.0),
            Err(GeoError::InvalidCoordinate { what: "lat1", .. })
        ));
        assert!(vincenty_inverse(0.0, f64::NAN, 0.0, 0.0).is_err());
        // Exactly antipodal on the equator: Vincenty fails, and says so.
        assert!(matches!(
            vincenty_inverse(0.0, 0.0, 0.0, 180.0),
            Err(GeoError::NoConvergence { .. })
        ));
    }

    #[test]
    fn ecef_known_values() {
        let p = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!((p[0] - 6_378_137.0).abs() < 1e-9 && p[1].abs() < 1e-9 && p[2].abs() < 1e-9);
        let n = geodetic_to_ecef(90.0, 0.0, 0.0);
        assert!((n[2] - Ellipsoid::WGS84.b()).abs() < 1e-6, "{n:?}");
        let (lat, lon, h) = ecef_to_geodetic([0.0, 0.0, Ellipsoid::WGS84.b() + 100.0]);
        assert!(
            (lat - 90.0).abs() < 1e-12 && (h - 100.0).abs() < 1e-6,
            "{lat} {lon} {h}"
        );
    }

    #[test]
    fn enu_axes() {
        let f = LocalFrame::new(45.0, 7.0, 300.0);
        let o = f.to_enu(45.0, 7.0, 300.0);
        assert!(o.iter().all(|v| v.abs() < 1e-6), "{o:?}");
        let up = f.to_enu(45.0, 7.0, 400.0);
        assert!((up[2] - 100.0).abs() < 1e-6 && up[0].abs() < 1e-6 && up[1].abs() < 1e-6);
        let north = f.to_enu(45.001, 7.0, 300.0);
        assert!(north[1] > 100.0 && north[0].abs() < 1e-6, "{north:?}");
        let east = f.to_enu(45.0, 7.001, 300.0);
        assert!(east[0] > 70.0 && east[1].abs() < 0.01, "{east:?}");
    }

    #[test]
    fn runway_frame_axes() {
        // Runway heading 90° (landing towards east): x = east, y (left) = north.
        let r = RunwayFrame::new(50.0, 5.0, 100.0, 90.0);
        let v = r.enu_to_runway([10.0, 3.0, 2.0]);
        assert!((v[0] - 10.0).abs() < 1e-12 && (v[1] - 3.0).abs() < 1e-12 && v[2] == 2.0);
        // Heading 0 (north): left is west.
        let r0 = RunwayFrame::new(50.0, 5.0, 100.0, 0.0);
        let w = r0.enu_to_runway([-5.0, 0.0, 0.0]);
        assert!(w[0].abs() < 1e-12 && (w[1] - 5.0).abs() < 1e-12);
        // A point 1 km before the landing point on the extended centre line
        // (approach side) has x ≈ -1000, y ≈ 0.
        let r = RunwayFrame::new(50.0, 5.0, 100.0, 254.0);
        let enu_back = r.runway_to_enu([-1000.0, 0.0, 50.0]);
        let (la, lo, al) = r.local_frame().from_enu(enu_back);
        let x = r.to_runway(la, lo, al);
        assert!((x[0] + 1000.0).abs() < 1e-6 && x[1].abs() < 1e-6 && (x[2] - 50.0).abs() < 1e-6);
        // And its Vincenty distance to the landing point is ≈ 1000 m, azimuth ≈ 254°.
        let inv = vincenty_inverse(la, lo, 50.0, 5.0).unwrap();
        assert!((inv.distance_m - 1000.0).abs() < 1.0, "{inv:?}");
        assert!((inv.azimuth1_deg - 254.0).abs() < 0.05, "{inv:?}");
    }
}
