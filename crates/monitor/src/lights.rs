//! The runway from its lights, for dusk and night.
//!
//! In low light the runway's surface and the ground around it are too dark and
//! noisy for SIFT to match daylight references, but the runway is outlined by
//! its lights: a bar of green threshold lights across the threshold, the full
//! width of the runway, and rows of white (or yellow) edge lights along both
//! edges (ICAO Annex 14, Vol. I, 5.3). This module finds that pattern and fits
//! the camera pose over the runway plane to it:
//!
//! 1. *Light pixels*: much brighter than their neighbourhood and than the
//!    scene as a whole. The second condition switches the detector off in
//!    daylight, where nothing is several times brighter than the median.
//! 2. *The threshold bar*: the line through the most green light pixels (within
//!    45° of the image horizontal), cut to its largest evenly filled run; its
//!    ends, less half a light's size, are the runway's near corners.
//! 3. *The edges*: from each end of the bar, the direction through the most
//!    white light pixels beyond the bar (on the horizon's side), refitted to
//!    those pixels. The two edges meet at the runway's vanishing point.
//! 4. *The pose*: the near corners' rays, the vanishing direction of the runway
//!    axis and the runway's width fix the camera pose over the plane in closed
//!    form; the runway's far corners follow from its length.
//!
//! The pattern is checked before it is accepted: enough pixels on the bar and
//! on each edge, edges that converge beyond the bar, a camera above the ground,
//! and edge lights that reach a good part of the way to the projected far end.
//! Approach lights (before the threshold, on the near side of the bar) and
//! taxiway lights (not at the bar's ends) do not enter the fit.

// `!(x > 0.0)` is used on purpose: it is true for NaN, so NaN is rejected.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::plane::PlanePose;
use glidepath_features::rng::SplitMix64;
use glidepath_guidance::{Lens, RunwayModel};
use image::RgbImage;
use nalgebra::{Matrix3, Vector3};

/// Box radius (pixels) of the local background a light must outshine.
const BACKGROUND_RADIUS: i64 = 7;
/// A light pixel is at least this much brighter than its background (0–255).
const MIN_RIDGE: f32 = 30.0;
/// ... and than this many robust standard deviations of the ridge image.
const RIDGE_SIGMAS: f32 = 8.0;
/// ... and at least this many times the scene's median brightness.
const SCENE_FACTOR: f32 = 2.5;
/// ... and never darker than this (0–255).
const MIN_LIGHT: f32 = 100.0;
/// Green: the green channel exceeds red by this factor and blue by the next.
const GREEN_OVER_RED: f32 = 1.2;
const GREEN_OVER_BLUE: f32 = 1.05;
/// More light pixels than this is not a lights scene (a bright day, glare).
const MAX_LIGHT_PIXELS: usize = 40_000;
/// Pixels on the bar, and on each edge, the pattern needs.
const MIN_BAR_PIXELS: usize = 6;
const MIN_EDGE_PIXELS: usize = 6;
/// Shortest bar, pixels.
const MIN_BAR_PX: f64 = 4.0;
/// Line hypotheses drawn for the bar.
const BAR_HYPOTHESES: usize = 300;
/// Angle bins of the edge search, per degree.
const BINS_PER_DEG: f64 = 4.0;
/// The edge lights found must reach this fraction of the projected far end.
const MIN_EDGE_REACH: f64 = 0.35;

/// The runway found from its lights.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LightsFit {
    /// The camera pose over the runway plane.
    pub pose: PlanePose,
    /// Light pixels on the bar and the two edges.
    pub support: usize,
}

/// A pixel position, full-image pixels.
type Px = [f64; 2];

/// Finds the runway's lights in `img` (within `roi` = `[x0, y0, x1, y1]`, or
/// the whole frame) and fits the camera pose to them. The error says which part
/// of the pattern is missing.
pub(crate) fn detect_lights(
    img: &RgbImage,
    roi: Option<[f64; 4]>,
    lens: &Lens,
    model: &RunwayModel,
) -> Result<LightsFit, String> {
    let (lights, green) = light_pixels(img, roi)?;
    let bar = find_bar(&green)?;
    // The horizon's side of the bar: the bar's normal pointing up the image.
    let mut n = [-bar.dir[1], bar.dir[0]];
    if n[1] > 0.0 {
        n = [-n[0], -n[1]];
    }
    let tol = (0.04 * bar.length()).max(2.0);
    let ends = [bar.a, bar.b];
    let mut edges = Vec::with_capacity(2);
    for &p in &ends {
        edges.push(find_edge(&lights, p, n, tol)?);
    }
    let vp = intersect(&edges[0], &edges[1]).ok_or("the edges are parallel")?;
    for (e, &p) in edges.iter().zip(&ends) {
        if !(sub(vp, p)[0] * n[0] + sub(vp, p)[1] * n[1] > 0.0) {
            return Err("the edges do not converge beyond the bar".into());
        }
        let _ = e;
    }
    let pose = pose_from(lens, model, bar.a, bar.b, vp)?;
    // The edge lights must reach a good part of the way to the far end.
    let far = [model.corners[1], model.corners[2]];
    for e in &edges {
        let reach = far
            .iter()
            .filter_map(|&g| {
                let q = pose.project(g)?;
                let q = lens.normalised_to_pixel(q[0], q[1]);
                Some(dot(sub(q, e.start), e.dir))
            })
            .fold(f64::NAN, f64::max);
        if reach.is_finite() && reach > 0.0 && e.reach < MIN_EDGE_REACH * reach {
            return Err(format!(
                "edge lights reach {:.0} px of the {reach:.0} px to the far end",
                e.reach
            ));
        }
    }
    Ok(LightsFit {
        pose,
        support: bar.pixels + edges.iter().map(|e| e.pixels).sum::<usize>(),
    })
}

/// The light pixels (any colour, not green) and the green ones, full-image pixels.
fn light_pixels(img: &RgbImage, roi: Option<[f64; 4]>) -> Result<(Vec<Px>, Vec<Px>), String> {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x0, y0, x1, y1) = match roi {
        Some(b) => (
            (b[0].floor() as i64).clamp(0, w),
            (b[1].floor() as i64).clamp(0, h),
            (b[2].ceil() as i64).clamp(0, w),
            (b[3].ceil() as i64).clamp(0, h),
        ),
        None => (0, 0, w, h),
    };
    let (rw, rh) = (x1 - x0, y1 - y0);
    if rw < 8 || rh < 8 {
        return Err("region too small for lights".into());
    }
    let (rwu, rhu) = (rw as usize, rh as usize);
    // Brightness: the largest channel (lights saturate in one channel first).
    let mut lum = vec![0u8; rwu * rhu];
    let mut hist = [0usize; 256];
    for y in 0..rhu {
        for x in 0..rwu {
            let p = img
                .get_pixel((x0 as usize + x) as u32, (y0 as usize + y) as u32)
                .0;
            let l = p[0].max(p[1]).max(p[2]);
            lum[y * rwu + x] = l;
            hist[l as usize] += 1;
        }
    }
    let median = percentile(&hist, 0.5) as f32;
    // Integral image of brightness for the box background.
    let iw = rwu + 1;
    let mut integral = vec![0u64; iw * (rhu + 1)];
    for y in 0..rhu {
        let mut row = 0u64;
        for x in 0..rwu {
            row += lum[y * rwu + x] as u64;
            integral[(y + 1) * iw + x + 1] = integral[y * iw + x + 1] + row;
        }
    }
    let r = BACKGROUND_RADIUS;
    let background = |x: i64, y: i64| -> f32 {
        let (a, b) = ((x - r).max(0) as usize, (y - r).max(0) as usize);
        let (c, d) = (
            ((x + r + 1).min(rw)) as usize,
            ((y + r + 1).min(rh)) as usize,
        );
        let s = integral[d * iw + c] + integral[b * iw + a]
            - integral[b * iw + c]
            - integral[d * iw + a];
        s as f32 / ((c - a) * (d - b)).max(1) as f32
    };
    // The ridge image's spread (median absolute value, a robust sigma).
    let mut rhist = [0usize; 256];
    let mut ridge = vec![0f32; rwu * rhu];
    for y in 0..rh {
        for x in 0..rw {
            let i = y as usize * rwu + x as usize;
            let v = lum[i] as f32 - background(x, y);
            ridge[i] = v;
            rhist[(v.abs().round() as usize).min(255)] += 1;
        }
    }
    let sigma = 1.4826 * percentile(&rhist, 0.5) as f32;
    let min_ridge = MIN_RIDGE.max(RIDGE_SIGMAS * sigma);
    let min_light = MIN_LIGHT.max(SCENE_FACTOR * median);
    let (mut lights, mut green) = (Vec::new(), Vec::new());
    for y in 0..rhu {
        for x in 0..rwu {
            let i = y * rwu + x;
            if ridge[i] < min_ridge || (lum[i] as f32) < min_light {
                continue;
            }
            let p = img
                .get_pixel((x0 as usize + x) as u32, (y0 as usize + y) as u32)
                .0;
            let (r, g, b) = (p[0] as f32, p[1] as f32, p[2] as f32);
            let q = [(x0 as usize + x) as f64, (y0 as usize + y) as f64];
            if g > GREEN_OVER_RED * r && g > GREEN_OVER_BLUE * b {
                green.push(q);
            } else {
                lights.push(q);
            }
            if lights.len() + green.len() > MAX_LIGHT_PIXELS {
                return Err("too many bright pixels for a lights scene".into());
            }
        }
    }
    Ok((lights, green))
}

/// The brightness at fraction `q` of a histogram.
fn percentile(hist: &[usize; 256], q: f64) -> usize {
    let total: usize = hist.iter().sum();
    let target = (q * total as f64).ceil() as usize;
    let mut seen = 0;
    for (v, &c) in hist.iter().enumerate() {
        seen += c;
        if seen >= target.max(1) {
            return v;
        }
    }
    255
}

/// The threshold bar: its two ends (`a` on the image left) and its pixels.
#[derive(Debug, Clone, Copy)]
struct Bar {
    a: Px,
    b: Px,
    dir: Px,
    pixels: usize,
}

impl Bar {
    fn length(&self) -> f64 {
        norm(sub(self.b, self.a))
    }
}

/// The line through the most green pixels, within 45° of horizontal, cut to
/// its largest evenly filled run.
fn find_bar(green: &[Px]) -> Result<Bar, String> {
    if green.len() < MIN_BAR_PIXELS {
        return Err(format!(
            "{} green light pixels: no threshold bar",
            green.len()
        ));
    }
    let tol = 1.5;
    let mut rng = SplitMix64(0x6c69_6768);
    let mut best: Option<(usize, Px, Px)> = None;
    let n = green.len();
    for _ in 0..BAR_HYPOTHESES {
        let i = rng.below(n);
        let j = rng.below(n);
        let d = sub(green[j], green[i]);
        let len = norm(d);
        if !(len >= 2.0) || d[1].abs() > d[0].abs() {
            continue;
        }
        let u = [d[0] / len, d[1] / len];
        let count = green
            .iter()
            .filter(|&&q| cross(u, sub(q, green[i])).abs() <= tol)
            .count();
        if best.is_none_or(|b| count > b.0) {
            best = Some((count, green[i], u));
        }
    }
    let (_, p0, u0) = best.ok_or("no line through the green lights")?;
    let inliers: Vec<Px> = green
        .iter()
        .copied()
        .filter(|&q| cross(u0, sub(q, p0)).abs() <= 2.0 * tol)
        .collect();
    let (c, u) = fit_line(&inliers).ok_or("degenerate threshold bar")?;
    let u = if u[0] < 0.0 { [-u[0], -u[1]] } else { u };
    if u[1].abs() > u[0].abs() {
        return Err("the green lights run more vertical than horizontal".into());
    }
    // Largest evenly filled run: split at a gap over 40% of the extent.
    let mut s: Vec<(f64, f64)> = inliers
        .iter()
        .map(|&q| (dot(sub(q, c), u), cross(u, sub(q, c))))
        .collect();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut run = &s[..];
    for _ in 0..4 {
        if run.len() < 2 {
            break;
        }
        let extent = run[run.len() - 1].0 - run[0].0;
        let (gi, gap) = run
            .windows(2)
            .enumerate()
            .map(|(i, w)| (i, w[1].0 - w[0].0))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        if gap <= 0.4 * extent || gap <= 3.0 {
            break;
        }
        let (l, r) = run.split_at(gi + 1);
        run = if l.len() >= r.len() { l } else { r };
    }
    if run.len() < MIN_BAR_PIXELS {
        return Err(format!("{} pixels on the threshold bar", run.len()));
    }
    // The run's ends, less half a light's thickness (the pixels extend past
    // the outermost lights' centres).
    let (pmin, pmax) = run.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, q| {
        (a.0.min(q.1), a.1.max(q.1))
    });
    let half = 0.5 * (pmax - pmin);
    let (s0, s1) = (run[0].0 + half, run[run.len() - 1].0 - half);
    if !(s1 - s0 >= MIN_BAR_PX) {
        return Err(format!("threshold bar {:.1} px long", s1 - s0));
    }
    Ok(Bar {
        a: add(c, scale(u, s0)),
        b: add(c, scale(u, s1)),
        dir: u,
        pixels: run.len(),
    })
}

/// A runway edge: a line through its lights.
#[derive(Debug, Clone, Copy)]
struct Edge {
    /// The bar's end it starts from.
    start: Px,
    /// A point on the fitted line and its unit direction (away from the bar).
    point: Px,
    dir: Px,
    /// How far along the edge (from `start`) its farthest light is, pixels.
    reach: f64,
    pixels: usize,
}

/// From the bar's end `p`, the direction (beyond the bar, `n` pointing there)
/// through the most light pixels, refitted to them.
fn find_edge(lights: &[Px], p: Px, n: Px, tol: f64) -> Result<Edge, String> {
    let bins = (360.0 * BINS_PER_DEG) as usize;
    let mut votes = vec![0u32; bins];
    let beyond: Vec<(Px, f64, f64)> = lights
        .iter()
        .filter_map(|&q| {
            let d = sub(q, p);
            let r = norm(d);
            (dot(d, n) > tol && r >= 3.0).then(|| (q, d[1].atan2(d[0]).to_degrees(), r))
        })
        .collect();
    for &(_, a, r) in &beyond {
        let half = (tol / r).atan().to_degrees() * BINS_PER_DEG;
        let centre = (a + 180.0) * BINS_PER_DEG;
        let (lo, hi) = (
            (centre - half).floor() as i64,
            (centre + half).ceil() as i64,
        );
        for b in lo..=hi.min(lo + 40) {
            votes[b.rem_euclid(bins as i64) as usize] += 1;
        }
    }
    let (best, _) = votes
        .iter()
        .enumerate()
        .max_by_key(|&(i, &v)| (v, std::cmp::Reverse(i)))
        .ok_or("no light beyond the bar")?;
    let a = ((best as f64 + 0.5) / BINS_PER_DEG - 180.0).to_radians();
    let u0 = [a.cos(), a.sin()];
    let inliers: Vec<Px> = beyond
        .iter()
        .filter(|&&(q, _, _)| dot(sub(q, p), u0) > 0.0 && cross(u0, sub(q, p)).abs() <= tol)
        .map(|&(q, _, _)| q)
        .collect();
    if inliers.len() < MIN_EDGE_PIXELS {
        return Err(format!(
            "{} light pixels along a runway edge beyond the bar",
            inliers.len()
        ));
    }
    let (c, u) = fit_line(&inliers).ok_or("degenerate runway edge")?;
    let u = if dot(u, u0) < 0.0 { [-u[0], -u[1]] } else { u };
    let reach = inliers
        .iter()
        .map(|&q| dot(sub(q, p), u))
        .fold(0.0, f64::max);
    Ok(Edge {
        start: p,
        point: c,
        dir: u,
        reach,
        pixels: inliers.len(),
    })
}

/// The total-least-squares line through points: centroid and unit direction.
fn fit_line(pts: &[Px]) -> Option<(Px, Px)> {
    if pts.len() < 2 {
        return None;
    }
    let k = pts.len() as f64;
    let c = [
        pts.iter().map(|p| p[0]).sum::<f64>() / k,
        pts.iter().map(|p| p[1]).sum::<f64>() / k,
    ];
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in pts {
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // The principal axis of the scatter.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let u = [theta.cos(), theta.sin()];
    (sxx + syy > 0.0 && u[0].is_finite()).then_some((c, u))
}

/// Where the two edges' lines meet.
fn intersect(a: &Edge, b: &Edge) -> Option<Px> {
    let den = cross(a.dir, b.dir);
    if den.abs() < 1e-9 {
        return None;
    }
    let t = cross(sub(b.point, a.point), b.dir) / den;
    let p = add(a.point, scale(a.dir, t));
    (p[0].is_finite() && p[1].is_finite()).then_some(p)
}

/// The camera pose from the near corners (bar ends, pixels, `a` on the image
/// left) and the runway axis's vanishing point (pixels), with the runway's
/// width: the corners' rays meet the plane where their separation is the
/// width and perpendicular to the axis.
fn pose_from(lens: &Lens, model: &RunwayModel, a: Px, b: Px, vp: Px) -> Result<PlanePose, String> {
    let ray = |p: Px| -> Result<Vector3<f64>, String> {
        let (x, y) = lens
            .pixel_to_normalised(p[0], p[1])
            .map_err(|e| e.to_string())?;
        Ok(Vector3::new(x, y, 1.0))
    };
    let (ra, rb, rv) = (ray(a)?, ray(b)?, ray(vp)?);
    let d = rv.normalize();
    let (da, db) = (ra.dot(&d), rb.dot(&d));
    if !(da > 0.0 && db > 0.0) {
        return Err("the bar is not in front of the camera along the runway".into());
    }
    // Depth ratio that makes the corners' separation perpendicular to the axis.
    let k = da / db;
    let sep = rb * k - ra;
    let ta = model.width_m / sep.norm();
    if !(ta.is_finite() && ta > 0.0) {
        return Err("degenerate lights geometry".into());
    }
    let (pa, pb) = (ra * ta, rb * (ta * k));
    // Try the image-left end as the runway's left corner (+y), then the other.
    for (left, right) in [(pa, pb), (pb, pa)] {
        let e = (left - right).normalize();
        let z = d.cross(&e);
        let rot = Matrix3::from_columns(&[d, e, z]);
        let corner = model.corners[0]; // near-left
        let t = left - rot * Vector3::new(corner[0], corner[1], 0.0);
        let pose = PlanePose { rot, t };
        if pose.centre()[2] > 0.0 {
            return Ok(pose);
        }
    }
    Err("the lights put the camera below the runway".into())
}

fn sub(a: Px, b: Px) -> Px {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: Px, b: Px) -> Px {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: Px, k: f64) -> Px {
    [a[0] * k, a[1] * k]
}
fn dot(a: Px, b: Px) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn cross(a: Px, b: Px) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
fn norm(a: Px) -> f64 {
    a[0].hypot(a[1])
}
