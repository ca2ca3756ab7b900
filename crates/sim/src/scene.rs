//! The world: a runway with ICAO markings, an airfield and a seeded
//! countryside, all as one deterministic colour function of ground position
//! (runway frame: `x` along the landing direction, `y` left, metres, origin
//! at the landing point), cached in mip-mapped textures for rendering.

use crate::glyphs::digit_paint;
use crate::materials::{Kind, MaterialBank};
use crate::rng::{fbm, ffloor, hash2, mix64, unit, value_noise, Rng};
use crate::texture::MipTexture;
use glidepath_geo::RunwayFrame;
use glidepath_io::{GeoPoint, Runway};

/// Colour, sRGB-ish floats in `[0, 1]`.
pub(crate) type Rgb = [f32; 3];

/// How the scene is painted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SceneStyle {
    /// The full landscape.
    Textured,
    /// Runway surface white, everything else black, no markings (for tests).
    Flat,
}

/// The runway's place and size.
#[derive(Debug, Clone, PartialEq)]
pub struct RunwayGeom {
    /// `runway.json` contents.
    pub runway: Runway,
    /// The runway frame at the landing point.
    pub frame: RunwayFrame,
    /// Threshold `x` in the runway frame (negative), metres.
    pub thr_x: f64,
    /// Far end `x`, metres.
    pub end_x: f64,
    /// Width, metres.
    pub width: f64,
}

impl RunwayGeom {
    /// Landing distance from the threshold used for a runway of this length
    /// (ICAO aiming point: start of the marking plus half its length).
    pub fn aiming_point(length: f64) -> (f64, f64) {
        let start = if length < 800.0 {
            150.0
        } else if length < 1200.0 {
            250.0
        } else if length < 2400.0 {
            300.0
        } else {
            400.0
        };
        let len = if length < 2400.0 { 45.0 } else { 60.0 };
        (start, len)
    }

    /// A seeded runway somewhere in Europe.
    pub fn seeded(seed: u64) -> RunwayGeom {
        let mut r = Rng::new(seed, 0x52_57_59);
        let length = (r.range(1300.0, 2600.0) / 10.0).round() * 10.0;
        let width = [23.0, 30.0, 30.0, 45.0][r.below(4) as usize];
        let heading = (r.range(0.0, 360.0) * 10.0).round() / 10.0;
        let lat = r.range(44.0, 54.0);
        let lon = r.range(-1.0, 15.0);
        let alt = r.range(10.0, 450.0).round();
        let designator = designator_of(heading);
        let (ap, aplen) = Self::aiming_point(length);
        let thr_x = -(ap + aplen / 2.0);
        let frame = RunwayFrame::new(lat, lon, alt, heading);
        let geo = |x: f64| {
            let (la, lo, al) = frame.from_runway([x, 0.0, 0.0]);
            GeoPoint {
                lat: la,
                lon: lo,
                alt_m: al,
            }
        };
        let runway = Runway {
            name: format!("SIM{:04} {:02}", seed % 10_000, designator),
            threshold: geo(thr_x),
            end: geo(thr_x + length),
            landing_point: GeoPoint {
                lat,
                lon,
                alt_m: alt,
            },
            width_m: width,
            length_m: length,
            heading_deg: heading,
        };
        RunwayGeom {
            runway,
            frame,
            thr_x,
            end_x: thr_x + length,
            width,
        }
    }

    /// The geometry of a given `runway.json`.
    pub fn from_runway(runway: &Runway) -> Result<RunwayGeom, String> {
        let lp = runway.landing_point;
        if !(runway.width_m > 3.0 && runway.width_m < 200.0) {
            return Err(format!("width_m {} out of range (3..200)", runway.width_m));
        }
        if !(runway.length_m > 200.0 && runway.length_m < 6000.0) {
            return Err(format!(
                "length_m {} out of range (200..6000)",
                runway.length_m
            ));
        }
        if !(lp.lat.abs() < 85.0 && lp.lon.abs() <= 180.0 && runway.heading_deg.is_finite()) {
            return Err("landing_point or heading_deg out of range".into());
        }
        let frame = RunwayFrame::new(lp.lat, lp.lon, lp.alt_m, runway.heading_deg);
        let t = frame.to_runway(
            runway.threshold.lat,
            runway.threshold.lon,
            runway.threshold.alt_m,
        );
        let thr_x = t[0];
        if !(thr_x < 0.0 && -thr_x < runway.length_m) {
            return Err(format!(
                "landing_point must lie on the runway past the threshold (threshold at x = {thr_x:.1} m)"
            ));
        }
        Ok(RunwayGeom {
            runway: runway.clone(),
            frame,
            thr_x,
            end_x: thr_x + runway.length_m,
            width: runway.width_m,
        })
    }

    /// Corners on the ground (near-left, far-left, far-right, near-right), runway frame.
    pub fn corners(&self) -> [[f64; 3]; 4] {
        let h = self.width / 2.0;
        [
            [self.thr_x, h, 0.0],
            [self.end_x, h, 0.0],
            [self.end_x, -h, 0.0],
            [self.thr_x, -h, 0.0],
        ]
    }
}

/// Runway designator (01..36) for a heading.
pub fn designator_of(heading: f64) -> u32 {
    let d = (heading.rem_euclid(360.0) / 10.0).round() as u32;
    if d == 0 {
        36
    } else {
        d.min(36)
    }
}

#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: f32,
    x1: f32,
    y0: f32,
    y1: f32,
}

impl Rect {
    fn new(xa: f32, xb: f32, ya: f32, yb: f32) -> Rect {
        Rect {
            x0: xa.min(xb),
            x1: xa.max(xb),
            y0: ya.min(yb),
            y1: ya.max(yb),
        }
    }
    #[inline]
    fn contains(&self, x: f32, y: f32) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

#[derive(Debug, Clone, Copy)]
struct Building {
    r: Rect,
    roof: Rgb,
    height: f32,
    ridge_along_x: bool,
}

#[derive(Debug, Clone, Copy)]
struct Road {
    px: f32,
    py: f32,
    dx: f32,
    dy: f32,
    half: f32,
    curve: f32,
}

#[derive(Debug, Clone, Copy)]
struct Aircraft {
    x: f32,
    y: f32,
    span: f32,
    dir: f32,
}

/// The painted world.
pub(crate) struct Layout {
    style: SceneStyle,
    seed: u64,
    // runway (f32 copies)
    thr_x: f32,
    length: f32,
    half_w: f32,
    shoulder: f32,
    concrete: bool,
    asphalt: f32,
    lane_w: f32,
    digits_near: [u32; 2],
    digits_far: [u32; 2],
    ap_start: f32,
    ap_len: f32,
    ap_w: f32,
    ap_gap: f32,
    tdz: Vec<(f32, u32)>,
    n_stripes: u32,
    cl_w: f32,
    patches: Vec<(Rect, f32)>,
    // airfield
    field: Rect,
    strip_half: f32,
    taxi_y: f32,
    taxi_half: f32,
    taxi_x0: f32,
    taxi_x1: f32,
    connectors: Vec<f32>,
    apron: Rect,
    buildings: Vec<Building>,
    aircraft: Vec<Aircraft>,
    carpark: Rect,
    sun: [f32; 2],
    // countryside
    grid_cos: f32,
    grid_sin: f32,
    cell_w: f32,
    cell_h: f32,
    roads: Vec<Road>,
    villages: Vec<[f32; 3]>,
    grass: Rgb,
    // real surface detail
    bank: MaterialBank,
    /// Runway paving colour (from a real tile when the tiles are there).
    pave: Rgb,
    /// Contrast of the runway paving's fine detail, 0–1 luminance.
    pave_sigma: f32,
    /// Contrast of grass detail.
    green_sigma: f32,
}

const WHITE: Rgb = [0.88, 0.88, 0.86];
const YELLOW: Rgb = [0.86, 0.70, 0.22];

#[inline]
fn mix(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

#[inline]
fn scale(a: Rgb, s: f32) -> Rgb {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
fn add(a: Rgb, s: f32) -> Rgb {
    [a[0] + s, a[1] + s, a[2] + s]
}

impl Layout {
    /// Lays out the world for a runway and a scene seed.
    pub(crate) fn new(
        geom: &RunwayGeom,
        seed: u64,
        style: SceneStyle,
        bank: MaterialBank,
    ) -> Layout {
        let mut r = Rng::new(seed, 0x4C_41_59);
        let mut rm = Rng::new(seed, 0x4D_41_54);
        let length = geom.runway.length_m as f32;
        let width = geom.width as f32;
        let half_w = width / 2.0;
        let thr_x = geom.thr_x as f32;
        let land = -thr_x;
        let (_, ap_len) = RunwayGeom::aiming_point(length as f64);
        let ap_len = ap_len as f32;
        let ap_start = land - ap_len / 2.0;
        let ap_w = if width >= 45.0 {
            10.0
        } else if width >= 30.0 {
            6.0
        } else {
            4.0
        };
        let ap_gap = if width >= 30.0 { 9.0 } else { 6.0 };
        let pairs: u32 = if length >= 2400.0 {
            6
        } else if length >= 1500.0 {
            4
        } else if length >= 1200.0 {
            3
        } else {
            2
        };
        let mut tdz = Vec::new();
        for k in 0..pairs {
            let at = 150.0 * (k + 1) as f32;
            if (at + 11.25 - (ap_start + ap_len / 2.0)).abs() < ap_len / 2.0 + 30.0 {
                continue;
            }
            let n = [3, 3, 2, 2, 1, 1][k as usize];
            tdz.push((at, n));
        }
        let n_stripes = if width >= 60.0 {
            16
        } else if width >= 45.0 {
            12
        } else if width >= 30.0 {
            8
        } else if width >= 23.0 {
            6
        } else {
            4
        };
        let des = designator_of(geom.runway.heading_deg);
        let rec = designator_of(geom.runway.heading_deg + 180.0);
        let mut patches = Vec::new();
        for _ in 0..(20 + r.below(25)) {
            let px = r.range(0.0, length as f64) as f32;
            let py = r.range(-(half_w as f64), half_w as f64) as f32;
            let lx = r.range(3.0, 40.0) as f32;
            let ly = r.range(2.0, (half_w as f64).max(3.0)) as f32;
            let tone = r.range(-0.06, 0.07) as f32;
            patches.push((Rect::new(px, px + lx, py, py + ly), tone));
        }
        let side = r.sign() as f32;
        let strip_half = r.range(75.0, 140.0) as f32;
        let taxi_y = side * r.range(130.0, 200.0) as f32;
        let taxi_half = if width >= 30.0 { 11.5 } else { 9.0 };
        let taxi_x0 = thr_x + r.range(-10.0, 60.0) as f32;
        let taxi_x1 = thr_x + length - r.range(-10.0, 60.0) as f32;
        let mut connectors = vec![taxi_x0 + taxi_half, taxi_x1 - taxi_half];
        for _ in 0..(1 + r.below(3)) {
            connectors.push(thr_x + r.range(0.3, 0.8) as f32 * length);
        }
        let apron_len = r.range(160.0, 360.0) as f32;
        let apron_x = thr_x + r.range(0.2, 0.75) as f32 * (length - apron_len);
        let apron_d = r.range(70.0, 140.0) as f32;
        let ay0 = taxi_y + side * taxi_half;
        let apron = Rect::new(apron_x, apron_x + apron_len, ay0, ay0 + side * apron_d);
        connectors.push(apron_x + apron_len * 0.5);
        let sun_az = r.range(0.0, std::f64::consts::TAU);
        let sun_len = r.range(0.6, 1.5) as f32;
        let sun = [sun_az.cos() as f32 * sun_len, sun_az.sin() as f32 * sun_len];
        let mut buildings = Vec::new();
        let by0 = ay0 + side * apron_d;
        let mut bx = apron_x + r.range(-40.0, 10.0) as f32;
        while bx < apron_x + apron_len + 60.0 {
            let bw = r.range(22.0, 55.0) as f32;
            let bd = r.range(18.0, 45.0) as f32;
            let gap = r.range(3.0, 12.0) as f32;
            let yo = r.range(4.0, 15.0) as f32;
            let roof = roof_colour(&mut r, true);
            buildings.push(Building {
                r: Rect::new(bx, bx + bw, by0 + side * yo, by0 + side * (yo + bd)),
                roof,
                height: r.range(6.0, 14.0) as f32,
                ridge_along_x: r.chance(0.5),
            });
            bx += bw + gap;
        }
        let cy0 = by0 + side * r.range(70.0, 90.0) as f32;
        let cx0 = apron_x + r.range(0.0, 0.5) as f32 * apron_len;
        let carpark = Rect::new(
            cx0,
            cx0 + r.range(40.0, 90.0) as f32,
            cy0,
            cy0 + side * r.range(25.0, 45.0) as f32,
        );
        let tower_x = apron_x + apron_len + r.range(10.0, 40.0) as f32;
        buildings.push(Building {
            r: Rect::new(tower_x, tower_x + 9.0, ay0 + side * 10.0, ay0 + side * 19.0),
            roof: [0.55, 0.55, 0.57],
            height: 25.0,
            ridge_along_x: false,
        });
        let mut aircraft = Vec::new();
        let mut ax = apron.x0 + 20.0;
        while ax < apron.x1 - 20.0 {
            if r.chance(0.6) {
                aircraft.push(Aircraft {
                    x: ax,
                    y: ay0 + side * r.range(25.0, (apron_d - 20.0).max(26.0) as f64) as f32,
                    span: r.range(9.0, 16.0) as f32,
                    dir: side,
                });
            }
            ax += r.range(28.0, 40.0) as f32;
        }
        let fy_lo = if side > 0.0 {
            -r.range(200.0, 320.0) as f32
        } else {
            (cy0 + side * 80.0).min(-260.0)
        };
        let fy_hi = if side > 0.0 {
            (cy0 + side * 80.0).max(260.0)
        } else {
            r.range(200.0, 320.0) as f32
        };
        let field = Rect::new(
            thr_x - r.range(150.0, 280.0) as f32,
            thr_x + length + r.range(200.0, 350.0) as f32,
            fy_lo,
            fy_hi,
        );
        let ga = r.range(0.0, std::f64::consts::PI);
        let mut roads = Vec::new();
        for _ in 0..(3 + r.below(4)) {
            let a = r.range(0.0, std::f64::consts::PI);
            let off = r.range(-3000.0, 3000.0);
            let (s, c) = a.sin_cos();
            roads.push(Road {
                px: (-s * off) as f32,
                py: (c * off) as f32,
                dx: c as f32,
                dy: s as f32,
                half: r.range(2.5, 4.5) as f32,
                curve: r.range(-60.0, 60.0) as f32,
            });
        }
        let mut villages = Vec::new();
        for _ in 0..(2 + r.below(4)) {
            let vx = r.range(-4500.0, 4500.0) as f32;
            let vy = r.range(-4500.0, 4500.0) as f32;
            let rad = r.range(150.0, 450.0) as f32;
            let clear =
                vx > field.x0 - rad - 50.0 && vx < field.x1 + rad + 50.0 && vy.abs() < 1300.0 + rad;
            if !clear {
                villages.push([vx, vy, rad]);
            }
        }
        let grass = [
            r.range(0.27, 0.36) as f32,
            r.range(0.38, 0.46) as f32,
            r.range(0.18, 0.25) as f32,
        ];
        let concrete = r.chance(0.3);
        // paving and grass from the material bank: concrete from the light
        // end, asphalt from the darker part; taxiways from another patch
        let pave_lum = if concrete {
            rm.range(0.7, 1.0)
        } else {
            rm.range(0.0, 0.6)
        } as f32;
        let pp = bank.pick(Kind::Paving, rm.next_u64(), pave_lum);
        let pave = pp.mean;
        let pave_sigma = pp.sigma.clamp(0.006, 0.05) * rm.range(0.85, 1.2) as f32;
        let tp = bank.pick(Kind::Paving, rm.next_u64(), rm.range(0.0, 0.7) as f32);
        let asphalt = (tp.mean[0] + tp.mean[1] + tp.mean[2]) / 3.0 - 0.06;
        let gp = bank.pick(Kind::Green, rm.next_u64(), rm.range(0.2, 0.8) as f32);
        let green_sigma = gp.sigma.clamp(0.015, 0.07);
        let grass = mix(grass, gp.mean, 0.5);
        Layout {
            bank,
            pave,
            pave_sigma,
            green_sigma,
            style,
            seed: mix64(seed ^ 0x5EED),
            thr_x,
            length,
            half_w,
            shoulder: if width >= 30.0 { 7.5 } else { 4.0 },
            concrete,
            asphalt,
            lane_w: r.range(4.5, 7.5) as f32,
            digits_near: [des / 10, des % 10],
            digits_far: [rec / 10, rec % 10],
            ap_start,
            ap_len,
            ap_w,
            ap_gap,
            tdz,
            n_stripes,
            cl_w: if width >= 30.0 { 0.9 } else { 0.45 },
            patches,
            field,
            strip_half,
            taxi_y,
            taxi_half,
            taxi_x0,
            taxi_x1,
            connectors,
            apron,
            buildings,
            aircraft,
            carpark,
            sun,
            grid_cos: ga.cos() as f32,
            grid_sin: ga.sin() as f32,
            cell_w: r.range(110.0, 240.0) as f32,
            cell_h: r.range(60.0, 150.0) as f32,
            roads,
            villages,
            grass,
        }
    }

    /// Whether a ground point lies on the runway surface.
    #[inline]
    pub(crate) fn on_runway(&self, x: f32, y: f32) -> bool {
        x >= self.thr_x && x <= self.thr_x + self.length && y.abs() <= self.half_w
    }

    /// The colour of the ground at `(x, y)`, averaged over a texel of `px` metres.
    pub(crate) fn ground(&self, x: f32, y: f32, px: f32) -> Rgb {
        if self.style == SceneStyle::Flat {
            return if self.on_runway(x, y) {
                [1.0, 1.0, 1.0]
            } else {
                [0.0, 0.0, 0.0]
            };
        }
        if self.field.contains(x, y) {
            self.airfield(x, y, px)
        } else {
            self.countryside(x, y, px)
        }
    }

    fn runway_markings(&self, xt: f32, y: f32, digits: [u32; 2]) -> bool {
        let hw = self.half_w;
        // threshold stripes
        if (6.0..=36.0).contains(&xt) {
            let per_side = self.n_stripes / 2;
            let s = (2.0 * hw - 6.0) / (2 * self.n_stripes) as f32;
            let d = hw - 3.0 - y.abs();
            if d >= 0.0 {
                let k = ffloor(d / (2.0 * s));
                if (k as u32) < per_side && d - k * 2.0 * s <= s {
                    return true;
                }
            }
            return false;
        }
        // designator
        if (48.0..=57.0).contains(&xt) {
            let r = -y;
            let b = xt - 48.0;
            return digit_paint(digits[0], r + 4.5, b) || digit_paint(digits[1], r - 1.5, b);
        }
        // aiming point
        if xt >= self.ap_start && xt <= self.ap_start + self.ap_len {
            let a = y.abs();
            if a >= self.ap_gap && a <= self.ap_gap + self.ap_w {
                return true;
            }
        }
        // touchdown zone
        for &(at, n) in &self.tdz {
            if xt >= at && xt <= at + 22.5 {
                let a = y.abs() - self.ap_gap;
                if a >= 0.0 {
                    let k = ffloor(a / 3.3);
                    if (k as u32) < n && a - k * 3.3 <= 1.8 {
                        return true;
                    }
                }
            }
        }
        false
    }

    fn runway_surface(&self, x: f32, y: f32, px: f32) -> Rgb {
        let xt = x - self.thr_x;
        let s = self.seed;
        // offsets from the paving colour
        let mut g = 0.0;
        let mut c: Rgb;
        if self.concrete {
            let lane = ffloor((y + self.half_w) / self.lane_w);
            g += (unit(hash2(s, lane as i64, 3)) - 0.5) * 0.05;
            let slab = ffloor(xt / 6.0);
            g += (unit(hash2(s, lane as i64, slab as i64)) - 0.5) * 0.04;
            let jx = (xt / 6.0).fract();
            let jy = ((y + self.half_w) / self.lane_w).fract();
            if px < 0.4 && (jx < 0.03 || jy < 0.03 / self.lane_w * 6.0) {
                g -= 0.08;
            }
        } else {
            let lane = ffloor((y + self.half_w) / self.lane_w);
            g += (unit(hash2(s, lane as i64, 7)) - 0.5) * 0.035;
        }
        g += (fbm(s ^ 11, x, y, 30.0, 4, px) - 0.5) * 0.08;
        // real fine structure of paving (aggregate, cracks, sealant, tyre
        // marks), with a finer grain below the tiles' 0.3 m pixels
        g += self.pave_sigma * self.bank.detail(Kind::Paving, s ^ 0xA5, x, y, px);
        if px < 0.3 {
            g += (value_noise(s ^ 13, x * 5.0, y * 5.0) - 0.5) * 1.2 * self.pave_sigma;
        }
        for (r, tone) in &self.patches {
            if r.contains(xt, y) {
                g += tone;
            }
        }
        c = add(self.pave, g);
        // rubber deposits in both touchdown zones
        for (zx, sgn) in [(xt, 1.0f32), (self.length - xt, -1.0)] {
            if (100.0..900.0).contains(&zx) {
                let _ = sgn;
                let w = 1.0 - (y.abs() / (self.half_w * 0.45)).min(1.0);
                let along = 1.0 - ((zx - 350.0).abs() / 550.0).min(1.0);
                let streak = value_noise(s ^ 17, x / 9.0, y / 0.7);
                let k = (w * along * (0.4 + 0.8 * streak)).min(1.0) * 0.7;
                c = mix(c, [0.06, 0.06, 0.065], k);
            }
        }
        // paint
        let paint = self.runway_markings(xt, y, self.digits_near)
            || self.runway_markings(self.length - xt, -y, self.digits_far)
            || (y.abs() <= self.cl_w / 2.0
                && xt > 66.0
                && xt < self.length - 66.0
                && ((xt - 66.0) % 50.0) < 30.0)
            || (self.half_w >= 14.0 && y.abs() >= self.half_w - 0.9 && y.abs() <= self.half_w);
        if paint {
            // worn paint: coverage varies with the real paving detail underneath
            let wear = 0.5 * fbm(s ^ 19, x, y, 6.0, 3, px)
                + 0.25
                + 0.12 * self.bank.detail(Kind::Paving, s ^ 0xB7, x, y, px);
            c = mix(c, WHITE, (0.7 + 0.3 * wear).clamp(0.55, 1.0));
            let rubber = (1.0 - y.abs() / (self.half_w * 0.45)).max(0.0)
                * (1.0 - ((xt.min(self.length - xt) - 350.0).abs() / 550.0).min(1.0));
            c = mix(c, [0.1, 0.1, 0.1], rubber * 0.55);
        }
        c
    }

    fn airfield(&self, x: f32, y: f32, px: f32) -> Rgb {
        let s = self.seed;
        let xt = x - self.thr_x;
        let ay = y.abs();
        if ay <= self.half_w && xt >= 0.0 && xt <= self.length {
            return self.runway_surface(x, y, px);
        }
        // shoulders and blast pads
        if ay <= self.half_w + self.shoulder && xt >= -60.0 && xt <= self.length + 60.0 {
            let mut c = add(
                [0.40, 0.40, 0.39],
                (fbm(s ^ 23, x, y, 15.0, 3, px) - 0.5) * 0.08
                    + 0.025 * self.bank.detail(Kind::Paving, s ^ 0xC1, x, y, px),
            );
            if ay <= self.half_w && (xt < 0.0 || xt > self.length) {
                c = [0.30, 0.30, 0.31];
                let e = if xt < 0.0 { -xt } else { xt - self.length };
                if (e + ay * 0.8) % 30.0 < 3.0 {
                    c = mix(c, YELLOW, 0.85);
                }
            }
            return c;
        }
        // taxiways
        let mut taxi = false;
        let mut taxi_line = false;
        let ty = self.taxi_y;
        if x >= self.taxi_x0 && x <= self.taxi_x1 && (y - ty).abs() <= self.taxi_half {
            taxi = true;
            taxi_line = (y - ty).abs() < 0.3;
        }
        let ylo = ty.min(0.0);
        let yhi = ty.max(0.0);
        for &cx in &self.connectors {
            if (x - cx).abs() <= self.taxi_half && y >= ylo && y <= yhi {
                taxi = true;
                if (x - cx).abs() < 0.3 {
                    taxi_line = true;
                }
                // holding position marking
                let hp = (ay - 75.0).abs();
                if hp < 2.2
                    && (hp < 0.3
                        || (hp > 0.9 && hp < 1.2)
                        || (hp > 1.8 && ((x - cx).abs() % 1.8) < 0.9))
                {
                    taxi_line = true;
                }
            }
        }
        if taxi {
            let g = self.asphalt
                + 0.06
                + (fbm(s ^ 29, x, y, 20.0, 3, px) - 0.5) * 0.06
                + 0.022 * self.bank.detail(Kind::Paving, s ^ 0xC5, x, y, px);
            let c = [g, g, g * 1.02];
            return if taxi_line { mix(c, YELLOW, 0.9) } else { c };
        }
        // aircraft on the apron
        for a in &self.aircraft {
            let dx = x - a.x;
            let dy = (y - a.y) * a.dir;
            let fus = dx.abs() < 0.9 && dy > -a.span * 0.55 && dy < a.span * 0.45;
            let wing = dy.abs() < 1.0 + dx.abs() * 0.1 - 0.0
                && dx.abs() < a.span / 2.0
                && dy > -1.6
                && dy < 1.2;
            let tail = dy > a.span * 0.35 && dy < a.span * 0.45 && dx.abs() < a.span * 0.18;
            if fus || wing || tail {
                return [0.9, 0.9, 0.92];
            }
            let sx = dx + self.sun[0] * 2.0;
            let sy = dy + self.sun[1] * 2.0;
            if (sx.abs() < 0.9 && sy.abs() < a.span * 0.5)
                || (sy.abs() < 1.0 && sx.abs() < a.span / 2.0)
            {
                return [0.33, 0.33, 0.33];
            }
        }
        // apron
        if self.apron.contains(x, y) {
            let gx = ffloor((x - self.apron.x0) / 5.0);
            let gy = ffloor((y - self.apron.y0) / 5.0);
            let mut g = 0.6 + (unit(hash2(s ^ 31, gx as i64, gy as i64)) - 0.5) * 0.05;
            g += (fbm(s ^ 37, x, y, 25.0, 3, px) - 0.5) * 0.06;
            g += 0.02 * self.bank.detail(Kind::Paving, s ^ 0xC7, x, y, px);
            if px < 0.7
                && ((x - self.apron.x0) % 5.0 < 0.15 || (y - self.apron.y0).abs() % 5.0 < 0.15)
            {
                g -= 0.07;
            }
            let mut c = [g, g * 0.99, g * 0.96];
            // stand lines
            let rel = (x - self.apron.x0 - 20.0).rem_euclid(34.0);
            let dyy = (y - self.apron.y0).abs();
            if (rel < 0.3 && dyy > 8.0) || ((dyy - 8.0).abs() < 0.2) {
                c = mix(c, YELLOW, 0.85);
            }
            return c;
        }
        // buildings and their shadows
        for b in &self.buildings {
            if b.r.contains(x, y) {
                let mut c = b.roof;
                let t = if b.ridge_along_x {
                    (y - b.r.y0) / (b.r.y1 - b.r.y0)
                } else {
                    (x - b.r.x0) / (b.r.x1 - b.r.x0)
                };
                if t < 0.5 {
                    c = scale(c, 0.88);
                }
                let rib = if b.ridge_along_x { x } else { y };
                if px < 0.7 && rib.rem_euclid(1.6) < 0.3 {
                    c = scale(c, 0.93);
                }
                return c;
            }
        }
        let mut shade = 1.0;
        for b in &self.buildings {
            if b.r
                .contains(x + self.sun[0] * b.height, y + self.sun[1] * b.height)
                || b.r.contains(
                    x + self.sun[0] * b.height * 0.5,
                    y + self.sun[1] * b.height * 0.5,
                )
            {
                shade = 0.55;
            }
        }
        // car park
        if self.carpark.contains(x, y) {
            let mut c = add(
                [0.35, 0.35, 0.36],
                0.02 * self.bank.detail(Kind::Paving, s ^ 0xC9, x, y, px),
            );
            let row = ffloor((y - self.carpark.y0) / 6.0);
            let col = ffloor((x - self.carpark.x0) / 2.6);
            let fy = ((y - self.carpark.y0) / 6.0).fract();
            let fx = ((x - self.carpark.x0) / 2.6).fract();
            let h = hash2(s ^ 41, row as i64, col as i64);
            if (row as i64) % 2 == 0
                && fy > 0.1
                && fy < 0.8
                && fx > 0.15
                && fx < 0.85
                && unit(h) < 0.7
            {
                c = car_colour(h);
            }
            return scale(c, shade);
        }
        // perimeter road
        let f = &self.field;
        let edge = (x - f.x0)
            .abs()
            .min((x - f.x1).abs())
            .min((y - f.y0).abs())
            .min((y - f.y1).abs());
        if edge < 2.5 {
            return [0.47, 0.45, 0.42];
        }
        // grass: mown strip and rougher grass
        let mut c = self.grass;
        let n = fbm(s ^ 43, x, y, 40.0, 5, px);
        c = add(c, (n - 0.5) * 0.2);
        // real grass texture and clumps down to the metre
        c = add(
            c,
            self.green_sigma * self.bank.detail(Kind::Green, s ^ 0xD1, x, y, px)
                + (fbm(s ^ 0xD3, x, y, 4.0, 3, px) - 0.5) * 0.08,
        );
        // dry and lush patches
        let dry = fbm(s ^ 49, x, y, 120.0, 3, px);
        c = mix(c, [0.5, 0.48, 0.3], ((dry - 0.55) * 3.0).clamp(0.0, 0.6));
        if ay < self.strip_half {
            let band = (ffloor(x / 9.0) as i64).rem_euclid(2) as f32;
            c = add(c, 0.015 * band + 0.02);
        } else {
            c = mix(c, [0.42, 0.44, 0.26], 0.35 * fbm(s ^ 47, x, y, 80.0, 3, px));
        }
        // approach-light gantries on the extended centre line
        let bar = xt < -25.0 && xt > -900.0 && (xt + 30.0).rem_euclid(30.0) < 1.2;
        let bar_half = if (xt + 300.0).abs() < 1.5 { 23.0 } else { 3.0 };
        if bar && ay < bar_half {
            return [0.5, 0.5, 0.5];
        }
        // sparse bushes in the rough
        if ay > self.strip_half + 30.0 {
            c = self.trees_over(c, x, y, 0.1);
        }
        scale(c, shade)
    }

    /// Single trees on a 36 m jittered lattice, with shadows, over `base`; `density` in `[0, 1]`.
    fn trees_over(&self, base: Rgb, x: f32, y: f32, density: f32) -> Rgb {
        const CELL: f32 = 36.0;
        let mut c = base;
        for (ox, oy, shadow) in [
            (0.0f32, 0.0f32, false),
            (self.sun[0] * 6.0, self.sun[1] * 6.0, true),
        ] {
            let qx = x + ox;
            let qy = y + oy;
            let ix = ffloor(qx / CELL);
            let iy = ffloor(qy / CELL);
            let h = hash2(self.seed ^ 53, ix as i64, iy as i64);
            if unit(h) >= density {
                continue;
            }
            let rad = 2.5 + 4.0 * unit(mix64(h));
            let cx = ix * CELL + rad + (CELL - 2.0 * rad) * unit(mix64(h ^ 1));
            let cy = iy * CELL + rad + (CELL - 2.0 * rad) * unit(mix64(h ^ 2));
            let d2 = (qx - cx) * (qx - cx) + (qy - cy) * (qy - cy);
            if d2 < rad * rad {
                if shadow {
                    c = scale(c, 0.6);
                } else {
                    let lit = 0.8
                        + 0.4
                            * (((x - cx) * self.sun[0] + (y - cy) * self.sun[1]) / rad)
                                .clamp(-0.5, 0.5);
                    let v = value_noise(h, x / 1.2, y / 1.2);
                    return scale([0.13, 0.22, 0.1], lit * (0.8 + 0.4 * v));
                }
            }
        }
        c
    }

    /// Woodland seen from above: crowns of 2–4 m radius on a jittered 6 m
    /// lattice, lit on the sun side, with dark gaps; the mean colour once a
    /// texel is coarser than a crown.
    fn canopy(&self, x: f32, y: f32, px: f32) -> Rgb {
        const CELL: f32 = 6.0;
        const GAP: Rgb = [0.06, 0.1, 0.05];
        const MEAN: Rgb = [0.12, 0.19, 0.095];
        if px > 3.0 {
            return MEAN;
        }
        let s = self.seed ^ 0xCA;
        let ix = ffloor(x / CELL) as i64;
        let iy = ffloor(y / CELL) as i64;
        let mut best: Option<(f32, f32, f32, f32, u64)> = None; // top height, dx, dy, rad, hash
        for di in -1..=1 {
            for dj in -1..=1 {
                let (cx, cy) = (ix + di, iy + dj);
                let h = hash2(s, cx, cy);
                let rad = 2.0 + 2.0 * unit(h);
                let px0 = (cx as f32 + 0.15 + 0.7 * unit(mix64(h ^ 1))) * CELL;
                let py0 = (cy as f32 + 0.15 + 0.7 * unit(mix64(h ^ 2))) * CELL;
                let (dx, dy) = (x - px0, y - py0);
                let d2 = dx * dx + dy * dy;
                if d2 < rad * rad {
                    let top = rad * (1.0 - d2 / (rad * rad)).sqrt() + unit(mix64(h ^ 3)) * 2.0;
                    if best.is_none_or(|b| top > b.0) {
                        best = Some((top, dx, dy, rad, h));
                    }
                }
            }
        }
        let Some((_, dx, dy, rad, h)) = best else {
            return GAP;
        };
        // sun side lit, far side in shade
        let lit =
            0.8 - 0.45 * ((dx * self.sun[0] + dy * self.sun[1]) / (rad * 1.2)).clamp(-1.0, 1.0);
        let tint = unit(mix64(h ^ 4));
        let base = [0.11 + 0.05 * tint, 0.2 + 0.04 * tint, 0.09 + 0.02 * tint];
        let leaves = if px < 0.8 {
            0.85 + 0.3 * value_noise(h, x / 0.7, y / 0.7)
        } else {
            1.0
        };
        let c = scale(base, lit * leaves);
        // blend towards the mean as the texel approaches the crown size
        mix(c, MEAN, ((px - 1.0) / 2.0).clamp(0.0, 1.0))
    }

    fn countryside(&self, x: f32, y: f32, px: f32) -> Rgb {
        let s = self.seed;
        // roads
        for rd in &self.roads {
            let rx = x - rd.px;
            let ry = y - rd.py;
            let along = rx * rd.dx + ry * rd.dy;
            let across = -rx * rd.dy + ry * rd.dx + rd.curve * (along / 900.0).sin();
            if across.abs() < rd.half {
                let mut c = add(
                    [0.3, 0.3, 0.31],
                    0.022 * self.bank.detail(Kind::Paving, s ^ 0xE1, x, y, px)
                        + (fbm(s ^ 0xE3, x, y, 12.0, 3, px) - 0.5) * 0.05,
                );
                if across.abs() < 0.12 && along.rem_euclid(12.0) < 4.0 {
                    c = [0.8, 0.8, 0.78];
                }
                return c;
            }
            if across.abs() < rd.half + 1.5 {
                return add(
                    [0.4, 0.42, 0.3],
                    self.green_sigma * self.bank.detail(Kind::Green, s ^ 0xE5, x, y, px),
                );
            }
        }
        // villages
        for v in &self.villages {
            let dx = x - v[0];
            let dy = y - v[1];
            let warp = 0.75 + 0.5 * value_noise(s ^ 59, x / 150.0, y / 150.0);
            if dx * dx + dy * dy < v[2] * v[2] * warp * warp {
                return self.village(x, y, px);
            }
        }
        // fields on a rotated, warped lattice
        let wx = x + (value_noise(s ^ 61, x / 300.0, y / 300.0) - 0.5) * 40.0;
        let wy = y + (value_noise(s ^ 67, x / 300.0, y / 300.0) - 0.5) * 40.0;
        let u = wx * self.grid_cos + wy * self.grid_sin;
        let v = -wx * self.grid_sin + wy * self.grid_cos;
        let iu = ffloor(u / self.cell_w);
        let iv = ffloor(v / self.cell_h);
        let mut fu = u / self.cell_w - iu;
        let fv = v / self.cell_h - iv;
        let mut h = hash2(s ^ 71, iu as i64, iv as i64);
        // split some cells in two
        let split = 0.3 + 0.4 * unit(mix64(h ^ 5));
        if unit(mix64(h ^ 3)) < 0.5 {
            if fu < split {
                fu /= split;
                h = mix64(h ^ 11);
            } else {
                fu = (fu - split) / (1.0 - split);
                h = mix64(h ^ 13);
            }
        }
        let edge_u = fu.min(1.0 - fu) * self.cell_w;
        let edge_v = fv.min(1.0 - fv) * self.cell_h;
        let edge = edge_u.min(edge_v);
        let hedge = unit(mix64(h ^ 17)) < 0.45;
        if hedge && edge < 2.5 + 1.5 * value_noise(s ^ 73, x / 5.0, y / 5.0) {
            let v = value_noise(s ^ 79, x / 2.0, y / 2.0);
            return scale([0.14, 0.23, 0.11], 0.75 + 0.5 * v);
        }
        if edge < 1.5 {
            return [0.36, 0.4, 0.25];
        }
        let kind = (unit(mix64(h ^ 19)) * 100.0) as u32;
        let tone = unit(mix64(h ^ 23)) - 0.5;
        let patch = fbm(s ^ 83, x, y, 60.0, 4, px) - 0.5;
        // band-limited fine structure: plant clumps, soil, bare spots, down
        // to the texel (finer octaves average out at coarse texture levels)
        let fine = fbm(s ^ 0xF1, x, y, 6.0, 4, px) - 0.5;
        let grain = self.bank.detail(Kind::Green, s ^ 0xF3, x, y, px);
        let c: Rgb = match kind {
            0..=21 => {
                // green crop with tramlines
                let base = [0.3 + tone * 0.08, 0.44 + tone * 0.06, 0.2];
                let mut c = add(
                    base,
                    patch * 0.25 + fine * 0.2 + grain * self.green_sigma * 0.8,
                );
                if (v.rem_euclid(24.0)) < 0.8 && px < 1.5 {
                    c = [0.38, 0.38, 0.27];
                }
                c
            }
            22..=41 => {
                // ripe cereal
                let base = [0.7 + tone * 0.1, 0.62 + tone * 0.08, 0.38];
                let mut c = add(
                    base,
                    patch * 0.25 + fine * 0.2 + grain * self.green_sigma * 0.6,
                );
                if (v.rem_euclid(20.0)) < 0.8 && px < 1.5 {
                    c = scale(c, 0.75);
                }
                c
            }
            42..=57 => {
                // ploughed soil with furrows
                let base = [0.44 + tone * 0.08, 0.35 + tone * 0.06, 0.26];
                let clods = fbm(s ^ 0xF5, x, y, 2.5, 3, px) - 0.5;
                let mut c = add(base, patch * 0.25 + fine * 0.15 + clods * 0.2);
                // furrows (0.4 m) only where a texel resolves them; plough
                // passes (about 14 m wide lands) everywhere
                if px < 0.2 {
                    c = add(c, (u * 15.7).sin() * 0.03);
                }
                let land = (u / 14.0 + 0.15 * fine).rem_euclid(1.0);
                c = add(c, if land < 0.06 { -0.04 } else { 0.0 });
                c
            }
            58..=79 => {
                // pasture
                let base = mix(self.grass, [0.4, 0.48, 0.25], 0.5 + tone);
                let c = add(
                    base,
                    patch * 0.25 + fine * 0.2 + grain * self.green_sigma * 1.2,
                );
                self.trees_over(c, x, y, 0.05)
            }
            80..=91 => {
                // woodland: a canopy of single crowns
                let n = fbm(s ^ 89, x, y, 40.0, 2, px);
                scale(self.canopy(x, y, px), 0.8 + 0.4 * n)
            }
            _ => {
                // farmstead in a meadow
                let base = add(
                    self.grass,
                    patch * 0.1 + fine * 0.08 + grain * self.green_sigma,
                );
                let bh = mix64(h ^ 29);
                let (bu, bv) = (0.2 + 0.3 * unit(bh), 0.2 + 0.3 * unit(mix64(bh)));
                let (su, sv) = (
                    0.12 + 0.15 * unit(mix64(bh ^ 2)),
                    0.15 + 0.2 * unit(mix64(bh ^ 3)),
                );
                if fu > bu && fu < bu + su && fv > bv && fv < bv + sv {
                    let mut r = Rng::new(bh, 1);
                    roof_colour(&mut r, false)
                } else if fu > bu - 0.05
                    && fu < bu + su + 0.08
                    && fv > bv - 0.08
                    && fv < bv + sv + 0.05
                {
                    [0.48, 0.46, 0.42]
                } else {
                    self.trees_over(base, x, y, 0.2)
                }
            }
        };
        c
    }

    fn village(&self, x: f32, y: f32, px: f32) -> Rgb {
        let s = self.seed;
        let u = x * self.grid_cos + y * self.grid_sin;
        let v = -x * self.grid_sin + y * self.grid_cos;
        const P: f32 = 28.0;
        let iu = ffloor(u / P);
        let iv = ffloor(v / P);
        if (iv as i64).rem_euclid(3) == 0 && (v / P - iv) < 0.25 {
            return [0.33, 0.33, 0.34];
        }
        let fu = u / P - iu;
        let fv = v / P - iv;
        let h = hash2(s ^ 97, iu as i64, iv as i64);
        let (hu, hv) = (0.15 + 0.2 * unit(h), 0.35 + 0.15 * unit(mix64(h)));
        let (su, sv) = (
            0.35 + 0.25 * unit(mix64(h ^ 1)),
            0.3 + 0.2 * unit(mix64(h ^ 2)),
        );
        if fu > hu && fu < hu + su && fv > hv && fv < hv + sv {
            let mut r = Rng::new(h, 2);
            let c = roof_colour(&mut r, false);
            return if fv < hv + sv / 2.0 {
                scale(c, 0.85)
            } else {
                c
            };
        }
        let sh_u = fu + 0.08;
        let sh_v = fv + 0.08;
        let shade = if sh_u > hu && sh_u < hu + su && sh_v > hv && sh_v < hv + sv {
            0.6
        } else {
            1.0
        };
        let g = add(
            self.grass,
            (fbm(s ^ 101, x, y, 8.0, 4, px) - 0.5) * 0.15
                + self.green_sigma * self.bank.detail(Kind::Green, s ^ 0xF7, x, y, px),
        );
        scale(self.trees_over(g, x, y, 0.25), shade)
    }
}

fn roof_colour(r: &mut Rng, industrial: bool) -> Rgb {
    let k = r.below(if industrial { 4 } else { 5 });
    let j = r.range(-0.04, 0.04) as f32;
    match k {
        0 => [0.55 + j, 0.56 + j, 0.58 + j],
        1 => [0.42 + j, 0.47 + j, 0.52 + j],
        2 => [0.34 + j, 0.42 + j, 0.35 + j],
        3 => [0.7 + j, 0.7 + j, 0.68 + j],
        _ => [0.55 + j, 0.27 + j, 0.2 + j],
    }
}

fn car_colour(h: u64) -> Rgb {
    match h % 6 {
        0 => [0.85, 0.85, 0.85],
        1 => [0.1, 0.1, 0.12],
        2 => [0.55, 0.12, 0.1],
        3 => [0.2, 0.3, 0.55],
        4 => [0.6, 0.6, 0.62],
        _ => [0.3, 0.32, 0.3],
    }
}

/// A world ready to render: layout plus cached textures.
pub struct Scene {
    /// The runway.
    pub geom: RunwayGeom,
    pub(crate) layout: Layout,
    pub(crate) runway_tex: MipTexture,
    pub(crate) field_tex: MipTexture,
    pub(crate) mid_tex: MipTexture,
    pub(crate) far_tex: MipTexture,
    pub(crate) far_colour: Rgb,
    pub(crate) clouds: crate::render::CloudTex,
    /// Scene seed.
    pub seed: u64,
    /// Painting style.
    pub style: SceneStyle,
    /// Where the surface detail came from.
    pub textures: String,
}

/// Texture resolution options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SceneDetail {
    /// Multiplies every texel size (1 = full detail; tests use 4).
    pub texel_scale: f64,
}

impl Default for SceneDetail {
    fn default() -> Self {
        SceneDetail { texel_scale: 1.0 }
    }
}

impl Scene {
    /// Builds the scene with the built-in procedural surface detail (see
    /// [`Scene::build_with`] for real texture tiles).
    pub fn build(geom: RunwayGeom, seed: u64, style: SceneStyle, detail: SceneDetail) -> Scene {
        Scene::build_with(geom, seed, style, detail, &MaterialBank::procedural())
    }

    /// Builds the scene (this paints every texture; several seconds of CPU
    /// at full detail), with surface detail from `bank`.
    pub fn build_with(
        geom: RunwayGeom,
        seed: u64,
        style: SceneStyle,
        detail: SceneDetail,
        bank: &MaterialBank,
    ) -> Scene {
        let layout = Layout::new(&geom, seed, style, bank.clone());
        let k = detail.texel_scale.max(0.25) as f32;
        let thr = geom.thr_x as f32;
        let end = geom.end_x as f32;
        let hw = geom.width as f32 / 2.0;
        let paint = |x: f32, y: f32, px: f32| layout.ground(x, y, px);
        let rt = 0.125 * k;
        let runway_tex =
            MipTexture::paint(thr - 70.0, -hw - 10.0, end + 70.0, hw + 10.0, rt, &paint);
        let ft = 0.6 * k;
        let field_tex = MipTexture::paint(thr - 1700.0, -720.0, end + 500.0, 720.0, ft, &paint);
        let mt = 1.5 * k;
        let mid_tex = MipTexture::paint(thr - 3500.0, -2200.0, end + 1500.0, 2200.0, mt, &paint);
        let fart = 4.0 * k;
        let far_tex = MipTexture::paint(-6000.0, -6000.0, 6000.0, 6000.0, fart, &paint);
        let far_colour = far_tex.mean();
        let clouds = crate::render::CloudTex::new(mix64(seed ^ 0xC10D));
        Scene {
            geom,
            layout,
            runway_tex,
            field_tex,
            mid_tex,
            far_tex,
            far_colour,
            clouds,
            seed,
            style,
            textures: bank.source().to_string(),
        }
    }
}
