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
//!    daylight, where nothing is several times brighter than the median (and
//!    it is checked first, on a subsample, so daylight costs almost nothing).
//! 2. *The threshold bar*: the line through the most green light pixels (within
//!    45° of the image horizontal), cut to its largest evenly filled run.
//! 3. *The edges*: a Hough vote over where a line through the white light
//!    pixels beyond the bar (on the horizon's side) crosses the bar's line, and
//!    how it leans. The strongest line and the strongest other one that
//!    converges with it, refitted to their pixels, are the two rows of edge
//!    lights; they meet at the runway's vanishing point, and they cross the
//!    bar's line at the rows' near ends. (Crossings, not the green run's ends:
//!    at long range compression artefacts wash the colour out of part of a
//!    bar a pixel thick.)
//! 4. *The pose*: the rows' near ends, the vanishing direction of the runway
//!    axis and the rows' separation (the runway's width plus the lights'
//!    offset outside the edges) fix the camera pose over the plane in closed
//!    form; the runway's far corners follow from its length.
//!
//! The pattern is checked before it is accepted: enough pixels on the bar and
//! on each edge, edges that converge beyond the bar, a camera above the ground,
//! and edge lights that reach a good part of the way to the projected far end.
//! Approach lights (before the threshold, on the near side of the bar) and
//! taxiway lights (which do not cross the bar's line beside the bar) do not
//! enter the fit.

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
const MIN_LIGHT: f32 = 48.0;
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
/// The edge search: lines leaning at most this far from the bar's normal
/// (degrees), in bins of this many per degree.
const MAX_LEAN_DEG: f64 = 80.0;
const THETA_BINS_PER_DEG: f64 = 2.0;
/// Edge lights stand up to 3 m outside the runway's edges (ICAO Annex 14,
/// 5.3.9.4); the rows are taken at the middle of that range.
const EDGE_LIGHT_OFFSET_M: f64 = 1.5;
/// The edge lights found must reach this fraction of the projected far end.
const MIN_EDGE_REACH: f64 = 0.35;
/// A predicted runway's edge is lit when light pixels lie within this many
/// metres (across the runway) of its row of edge lights, spread along at least
/// the next distance: two lights of a row, which ICAO spaces 60 m apart at most.
const EDGE_TOLERANCE_M: f64 = 5.0;
const MIN_EDGE_SPAN_M: f64 = 100.0;
/// ... and the rows fitted may turn at most this far (tangent, about 3°) from
/// the prediction.
const MAX_EDGE_TURN: f64 = 0.05;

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
    lamp_m: f64,
) -> Result<LightsFit, String> {
    let (lights, green) = light_pixels(img, roi)?;
    let bar = find_bar(&green)?;
    // The horizon's side of the bar: the bar's normal pointing up the image.
    let mut n = [-bar.dir[1], bar.dir[0]];
    if n[1] > 0.0 {
        n = [-n[0], -n[1]];
    }
    let tol = (0.04 * bar.length()).max(2.0);
    let edges = find_edges(&lights, &bar, n, tol)?;
    let vp = intersect(&edges[0], &edges[1]).ok_or("the edges are parallel")?;
    for e in &edges {
        if !(dot(sub(vp, e.start), n) > 0.0) {
            return Err("the edges do not converge beyond the bar".into());
        }
    }
    let pose = pose_from(lens, model, lamp_m, edges[0].start, edges[1].start, vp)?;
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

/// The runway's edge lights in `img` (within `roi`) along both long sides of
/// the runway where `to_pixels` puts it: the map from the runway plane to frame
/// pixels (homogeneous, `w` of the sign `w_sign` in front of the camera), for
/// `model` seen through `lens`. On each side, at least `MIN_EDGE_PIXELS` light
/// pixels must lie within `EDGE_TOLERANCE_M` of the row of edge lights beside
/// the runway's length, spread along at least `MIN_EDGE_SPAN_M`.
///
/// This follows a predicted runway past its threshold, where the lights
/// detector (which needs the threshold bar) no longer sees one. The answer is
/// the rigid motion of the runway plane (homogeneous, runway-frame metres) that
/// takes the predicted ground onto the rows: a shift across the runway and a
/// turn about the centre line, fitted by least squares with both rows weighing
/// the same. Two parallel rows fix no position along the runway, so nothing
/// moves along it.
pub(crate) fn edges_lit(
    img: &RgbImage,
    roi: [f64; 4],
    to_pixels: &[[f64; 3]; 3],
    w_sign: f64,
    lens: &Lens,
    model: &RunwayModel,
    lamp_m: f64,
) -> Result<Matrix3<f64>, String> {
    let c = model.corners;
    // Along the runway from the near-left corner, and across it to the right.
    let (along, across) = (sub(c[1], c[0]), sub(c[3], c[0]));
    let (len, width) = (norm(along), norm(across));
    if !(len > 0.0 && width > 0.0) {
        return Err("degenerate runway model".into());
    }
    let (a, e) = (scale(along, 1.0 / len), scale(across, 1.0 / width));
    let m = light_plane(to_pixels, w_sign, lens, lamp_m)
        .ok_or("the predicted map has no camera pose")?;
    let (lights, _) = light_pixels(img, Some(roi))?;
    // The lights on their plane: (along, across) from the near-left corner,
    // and the weight of each in the fit. A pixel's w is proportional to the
    // inverse of its depth, so w² weighs the residuals as pixels across the
    // image would: a far light's position on the ground spreads over metres.
    let ground: Vec<(Px, f64)> = lights
        .iter()
        .filter_map(|p| {
            let q = m * Vector3::new(p[0], p[1], 1.0);
            if !(q[2] > 0.0) {
                return None;
            }
            let g = [q[0] / q[2], q[1] / q[2]];
            let r = [dot(sub(g, c[0]), a), dot(sub(g, c[0]), e)];
            (0.0..=len).contains(&r[0]).then_some((r, q[2] * q[2]))
        })
        .collect();
    // The rows stand EDGE_LIGHT_OFFSET_M outside the edges.
    let rows = [-EDGE_LIGHT_OFFSET_M, width + EDGE_LIGHT_OFFSET_M];
    // Twice: the lights within the tolerance of the rows as predicted, then
    // of the rows after the first fit.
    let (mut shift, mut turn, mut pivot) = (0.0, 0.0, 0.0);
    for _ in 0..2 {
        let moved = |q: &Px| q[1] + shift + turn * (q[0] - pivot);
        let mut sides: [Vec<(Px, f64)>; 2] = [Vec::new(), Vec::new()];
        for (q, wt) in &ground {
            if let Some(k) = (0..2).find(|&k| (moved(q) - rows[k]).abs() <= EDGE_TOLERANCE_M) {
                // The residual: how far across the light must move onto its row.
                sides[k].push(([q[0], rows[k] - q[1]], *wt));
            }
        }
        // Per side: the weighted mean distance along and residual.
        let mut means = [[0.0; 2]; 2];
        for (k, name) in ["left", "right"].iter().enumerate() {
            let side = &sides[k];
            let (lo, hi) = side
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (q, _)| {
                    (lo.min(q[0]), hi.max(q[0]))
                });
            if side.len() < MIN_EDGE_PIXELS || hi - lo < MIN_EDGE_SPAN_M {
                return Err(format!(
                    "the {name} edge has {} light pixels spread over {:.0} m",
                    side.len(),
                    (hi - lo).max(0.0)
                ));
            }
            let total: f64 = side.iter().map(|r| r.1).sum();
            if !(total > 0.0 && total.is_finite()) {
                return Err(format!("the {name} edge's lights carry no weight"));
            }
            for (q, wt) in side {
                means[k][0] += wt * q[0] / total;
                means[k][1] += wt * q[1] / total;
            }
        }
        // The turn from the spread along each row, each row weighing the same;
        // the shift at the rows' mean distance along.
        let (mut sxx, mut sxr) = (0.0, 0.0);
        for (side, mean) in sides.iter().zip(&means) {
            let total: f64 = side.iter().map(|r| r.1).sum();
            for (q, wt) in side {
                let dx = q[0] - mean[0];
                sxx += wt / total * dx * dx;
                sxr += wt / total * dx * (q[1] - mean[1]);
            }
        }
        turn = if sxx > 0.0 { sxr / sxx } else { 0.0 };
        pivot = (means[0][0] + means[1][0]) / 2.0;
        shift = means
            .iter()
            .map(|mn| mn[1] + turn * (pivot - mn[0]))
            .sum::<f64>()
            / 2.0;
    }
    if !(shift.abs() <= EDGE_TOLERANCE_M && turn.abs() <= MAX_EDGE_TURN) {
        return Err(format!(
            "the rows are {shift:.1} m across and {:.1} deg off the prediction",
            turn.atan().to_degrees()
        ));
    }
    // In (along, across) coordinates: turn about the centre line at the
    // rows' mean distance along, then shift across.
    let (sn, cs) = turn.atan().sin_cos();
    let ay = width / 2.0;
    let local = Matrix3::new(
        cs,
        -sn,
        pivot - cs * pivot + sn * ay,
        sn,
        cs,
        ay - sn * pivot - cs * ay + shift,
        0.0,
        0.0,
        1.0,
    );
    // Runway frame ← (along, across): columns a, e and the corner.
    let basis = Matrix3::new(a[0], e[0], c[0][0], a[1], e[1], c[0][1], 0.0, 0.0, 1.0);
    let inv = basis.try_inverse().ok_or("degenerate runway model")?;
    Ok(basis * local * inv)
}

/// Frame pixels → the plane of the lamps, `lamp_m` above the runway
/// (runway-frame metres, homogeneous, `w` positive in front of the camera),
/// from the runway plane's map `to_pixels` (sign `w_sign`) and the camera pose
/// it implies. Back-projected onto the runway itself, an elevated lamp lands
/// beyond its foot, away from the camera: seen from a few metres up, metres
/// across.
fn light_plane(
    to_pixels: &[[f64; 3]; 3],
    w_sign: f64,
    lens: &Lens,
    lamp_m: f64,
) -> Option<Matrix3<f64>> {
    let k = Matrix3::new(lens.fx, 0.0, lens.cx, 0.0, lens.fy, lens.cy, 0.0, 0.0, 1.0);
    let h = Matrix3::from_fn(|i, j| to_pixels[i][j] * w_sign);
    // K⁻¹ H = λ [r1 r2 t] with λ > 0 once w is positive in front.
    let m = k.try_inverse()? * h;
    let lambda = (m.column(0).norm() + m.column(1).norm()) / 2.0;
    if !(lambda > 0.0 && lambda.is_finite()) {
        return None;
    }
    let (r1, r2, t) = (
        m.column(0) / lambda,
        m.column(1) / lambda,
        m.column(2) / lambda,
    );
    // The runway frame's z is up, and r3 = r1 × r2 is where it points in the camera.
    let lifted = t + r1.cross(&r2) * lamp_m;
    let hl = k * Matrix3::from_columns(&[r1, r2, lifted]);
    let inv = hl.try_inverse()?;
    inv.iter().all(|v| v.is_finite()).then_some(inv)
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
    let lum_at = |x: usize, y: usize| -> u8 {
        let p = img
            .get_pixel((x0 as usize + x) as u32, (y0 as usize + y) as u32)
            .0;
        p[0].max(p[1]).max(p[2])
    };
    // The scene's median from every 4th pixel of every 4th row first: in
    // daylight no light can be 2.5x the median, and the rest is skipped.
    let mut hist = [0usize; 256];
    for y in (0..rhu).step_by(4) {
        for x in (0..rwu).step_by(4) {
            hist[lum_at(x, y) as usize] += 1;
        }
    }
    let median = percentile(&hist, 0.5) as f32;
    if SCENE_FACTOR * median > 255.0 {
        return Err(format!(
            "scene too bright for runway lights to stand out (median {median})"
        ));
    }
    // Then every pixel, and the median of them all.
    let mut lum = vec![0u8; rwu * rhu];
    hist = [0usize; 256];
    for y in 0..rhu {
        for x in 0..rwu {
            let l = lum_at(x, y);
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

/// A runway edge: a line through one row of edge lights.
#[derive(Debug, Clone, Copy)]
struct Edge {
    /// Where it crosses the bar's line (the near corner of the light row).
    start: Px,
    /// A point on the fitted line and its unit direction (away from the bar).
    point: Px,
    dir: Px,
    /// How far along the edge (from `start`) its farthest light is, pixels.
    reach: f64,
    pixels: usize,
}

/// The two runway edges: a Hough vote over where a line through the light
/// pixels beyond the bar crosses the bar's line (`s`, pixels from `bar.a`) and
/// how it leans from the bar's normal `n` (`θ`). The strongest line, and the
/// strongest one at least 40% of the bar away that converges with it beyond the
/// bar, are refitted to their pixels. Left (smaller `s`) first.
fn find_edges(lights: &[Px], bar: &Bar, n: Px, tol: f64) -> Result<[Edge; 2], String> {
    let (c0, u) = (bar.a, bar.dir);
    let len = bar.length();
    let (s_lo, s_hi) = (-1.5 * len - 4.0, 2.5 * len + 4.0);
    let s_bins = (s_hi - s_lo).ceil() as usize + 1;
    let t_bins = (2.0 * MAX_LEAN_DEG * THETA_BINS_PER_DEG) as usize + 1;
    let theta = |k: usize| (k as f64 / THETA_BINS_PER_DEG - MAX_LEAN_DEG).to_radians();
    let tans: Vec<f64> = (0..t_bins).map(|k| theta(k).tan()).collect();
    let beyond: Vec<(Px, f64, f64)> = lights
        .iter()
        .filter_map(|&q| {
            let d = sub(q, c0);
            let b = dot(d, n);
            (b > tol).then_some((q, dot(d, u), b))
        })
        .collect();
    if beyond.len() < 2 * MIN_EDGE_PIXELS {
        return Err(format!("{} light pixels beyond the bar", beyond.len()));
    }
    let mut acc = vec![0u32; s_bins * t_bins];
    for &(_, along, b) in &beyond {
        for (k, &tn) in tans.iter().enumerate() {
            let s = along - b * tn;
            if s >= s_lo && s < s_hi {
                acc[k * s_bins + (s - s_lo) as usize] += 1;
            }
        }
    }
    // 3×3 neighbourhood sums, so a line's votes split over bins still count.
    let score = |k: usize, j: usize| -> u32 {
        let mut v = 0;
        for kk in k.saturating_sub(1)..=(k + 1).min(t_bins - 1) {
            for jj in j.saturating_sub(1)..=(j + 1).min(s_bins - 1) {
                v += acc[kk * s_bins + jj];
            }
        }
        v
    };
    // The strongest bin (ties: the smaller lean, then the smaller crossing),
    // then the strongest one that qualifies as the other edge: two passes
    // over the accumulator, no list of candidates.
    let s_of = |j: usize| s_lo + j as f64 + 0.5;
    let best = |ok: &dyn Fn(usize, usize) -> bool| -> Option<(usize, usize)> {
        let mut top: Option<(u32, usize, usize)> = None;
        for k in 0..t_bins {
            for j in 0..s_bins {
                if acc[k * s_bins + j] == 0 || !ok(k, j) {
                    continue;
                }
                let v = score(k, j);
                if top.is_none_or(|t| v > t.0) {
                    top = Some((v, k, j));
                }
            }
        }
        top.map(|(_, k, j)| (k, j))
    };
    let (k1, j1) = best(&|_, _| true).ok_or("no line through the edge lights")?;
    let (s1, t1) = (s_of(j1), tans[k1]);
    let (k2, j2) = best(&|k, j| {
        let (s2, t2) = (s_of(j), tans[k]);
        // Converging beyond the bar: the left line leans more to the right.
        (s2 - s1).abs() >= 0.4 * len && if s2 > s1 { t1 > t2 } else { t2 > t1 }
    })
    .ok_or("no second runway edge converging with the first")?;
    let mut lines = [(s1, k1), (s_of(j2), k2)];
    lines.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Each hypothesis as a line (point, unit direction away from the bar).
    let mut fitted: Vec<(Px, Px)> = lines
        .iter()
        .map(|&(s, k)| {
            let th = theta(k);
            (
                add(c0, scale(u, s)),
                add(scale(n, th.cos()), scale(u, th.sin())),
            )
        })
        .collect();
    // Refit each line to its pixels, twice, the second time with half the
    // tolerance. A pixel within reach of both lines (where the rows converge
    // towards the vanishing point) belongs to neither.
    let mut members: [Vec<Px>; 2] = [Vec::new(), Vec::new()];
    for tol_k in [tol, 0.5 * tol.max(3.0)] {
        let dist = |l: &(Px, Px), q: Px| cross(l.1, sub(q, l.0)).abs();
        members = [Vec::new(), Vec::new()];
        for &(q, _, _) in &beyond {
            let (d0, d1) = (dist(&fitted[0], q), dist(&fitted[1], q));
            if d0 <= tol_k && d1 > tol_k {
                members[0].push(q);
            } else if d1 <= tol_k && d0 > tol_k {
                members[1].push(q);
            }
        }
        for (i, m) in members.iter().enumerate() {
            if m.len() < MIN_EDGE_PIXELS {
                return Err(format!("{} light pixels along a runway edge", m.len()));
            }
            let (c, dir) = fit_line(m).ok_or("degenerate runway edge")?;
            let dir = if dot(dir, fitted[i].1) < 0.0 {
                [-dir[0], -dir[1]]
            } else {
                dir
            };
            fitted[i] = (c, dir);
        }
    }
    let mut out = Vec::with_capacity(2);
    for (&(c, dir), m) in fitted.iter().zip(&members) {
        // Where the refitted edge crosses the bar's line.
        let den = dot(dir, n);
        if !(den.abs() > 1e-6) {
            return Err("a runway edge runs along the bar".into());
        }
        let start = sub(c, scale(dir, dot(sub(c, c0), n) / den));
        let reach = m
            .iter()
            .map(|&q| dot(sub(q, start), dir))
            .fold(0.0, f64::max);
        out.push(Edge {
            start,
            point: c,
            dir,
            reach,
            pixels: m.len(),
        });
    }
    Ok([out[0], out[1]])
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

/// The camera pose from the edge-light rows' near ends (where they cross the
/// bar, pixels, `a` on the image left) and the runway axis's vanishing point
/// (pixels), with the rows' separation (the runway's width plus the lights'
/// offset on both sides): the two rays meet the plane where their separation
/// is that and perpendicular to the axis.
fn pose_from(
    lens: &Lens,
    model: &RunwayModel,
    lamp_m: f64,
    a: Px,
    b: Px,
    vp: Px,
) -> Result<PlanePose, String> {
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
    let ta = (model.width_m + 2.0 * EDGE_LIGHT_OFFSET_M) / sep.norm();
    if !(ta.is_finite() && ta > 0.0) {
        return Err("degenerate lights geometry".into());
    }
    let (pa, pb) = (ra * ta, rb * (ta * k));
    // Try the image-left end as the runway's left corner (+y), then the other.
    for (left, right) in [(pa, pb), (pb, pa)] {
        let e = (left - right).normalize();
        let z = d.cross(&e);
        let rot = Matrix3::from_columns(&[d, e, z]);
        // The left row's near light: the near-left corner, moved out by the
        // offset, its lamp above the runway.
        let corner = model.corners[0];
        let lamp = Vector3::new(corner[0], corner[1] + EDGE_LIGHT_OFFSET_M, lamp_m);
        let t = left - rot * lamp;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::tests::camera;
    use image::Rgb;

    const W: u32 = 640;
    const H: u32 = 360;
    /// The lamps' height above the runway (`detect.lamp_height_m`'s default).
    const LAMP: f64 = 0.3;

    fn lens() -> Lens {
        Lens {
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 180.0,
            dist: [0.0; 5],
        }
    }

    fn model() -> RunwayModel {
        RunwayModel::new(45.0, 2200.0, 300.0).unwrap()
    }

    /// A frame of brightness `ground` (with a fixed ±5 texture) showing, from
    /// `pose`, the lights of `model()`: edge lights every 60 m, 1.5 m outside the
    /// edges, green threshold lights every 3 m and approach lights on the centre
    /// line before the threshold, each a 3×3 spot (unless `no_bar`), every lamp
    /// `LAMP` above the runway.
    fn frame(pose: &PlanePose, ground: u8, no_bar: bool) -> RgbImage {
        frame_at(pose, ground, no_bar, LAMP)
    }

    /// [`frame`] with the lamps `edge_z` m above the runway.
    fn frame_at(pose: &PlanePose, ground: u8, no_bar: bool, edge_z: f64) -> RgbImage {
        let (l, m) = (lens(), model());
        let mut img = RgbImage::from_fn(W, H, |x, y| {
            let v = ground
                .saturating_add(((x * 7 + y * 13) % 11) as u8)
                .saturating_sub(5);
            Rgb([v, v, v.saturating_sub(4)])
        });
        let mut put = |g: [f64; 2], z: f64, c: [u8; 3]| {
            let q = pose.rot * Vector3::new(g[0], g[1], z) + pose.t;
            if !(q[2] > 0.0) {
                return;
            }
            let p = l.normalised_to_pixel(q[0] / q[2], q[1] / q[2]);
            let (x, y) = (p[0].round() as i64, p[1].round() as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (u, v) = (x + dx, y + dy);
                    if u >= 0 && v >= 0 && u < W as i64 && v < H as i64 {
                        img.put_pixel(u as u32, v as u32, Rgb(c));
                    }
                }
            }
        };
        let (hw, xn, xf) = (m.width_m / 2.0, m.corners[0][0], m.corners[1][0]);
        let mut x = xn;
        while x <= xf {
            for s in [-1.0, 1.0] {
                put([x, s * (hw + EDGE_LIGHT_OFFSET_M)], edge_z, [255, 245, 220]);
            }
            x += 60.0;
        }
        if !no_bar {
            let mut y = -hw;
            while y <= hw + 1e-9 {
                put([xn, y], edge_z, [80, 255, 120]);
                y += 3.0;
            }
        }
        for k in 1..=20 {
            put([xn - 30.0 * k as f64, 0.0], edge_z, [255, 250, 240]);
        }
        img
    }

    /// The largest pixel distance between the runway corners seen from two poses.
    fn corner_error(a: &PlanePose, b: &PlanePose) -> f64 {
        let l = lens();
        model()
            .corners
            .iter()
            .map(|&g| {
                let (p, q) = (a.project(g).unwrap(), b.project(g).unwrap());
                let (p, q) = (
                    l.normalised_to_pixel(p[0], p[1]),
                    l.normalised_to_pixel(q[0], q[1]),
                );
                (p[0] - q[0]).hypot(p[1] - q[1])
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn the_pose_from_the_lights_puts_the_corners_where_they_are() {
        // (distance to the landing point, height, lateral offset, pitch, roll)
        for (dist, height, lateral, pitch, roll) in [
            (1300.0, 68.0, 0.0, 5.0, 0.0),
            (1000.0, 52.0, 12.0, 4.0, 3.0),
            (700.0, 37.0, -8.0, 6.0, -5.0),
            (500.0, 26.0, 60.0, 5.0, 2.0),
        ] {
            let truth = camera(dist, height, lateral, pitch, roll);
            let img = frame(&truth, 35, false);
            let fit = detect_lights(&img, None, &lens(), &model(), LAMP)
                .unwrap_or_else(|e| panic!("at {dist} m: {e}"));
            let err = corner_error(&fit.pose, &truth);
            assert!(err < 2.0, "at {dist} m the corners are {err:.2} px off");
            let c = fit.pose.centre();
            assert!(
                (c[2] - height).abs() < 0.1 * height,
                "height {:.1} for {height}",
                c[2]
            );
            assert!(fit.support > 2 * MIN_EDGE_PIXELS + MIN_BAR_PIXELS);
        }
        // Close in and low, the lamps' 0.3 m is 4 % of the height: taken into
        // account, the height comes out within 2 %.
        let truth = camera(450.0, 8.0, 2.0, 2.0, 0.0);
        let fit = detect_lights(&frame(&truth, 35, false), None, &lens(), &model(), LAMP).unwrap();
        let z = fit.pose.centre()[2];
        assert!((z - 8.0).abs() < 0.16, "height {z:.2} for 8");
    }

    #[test]
    fn a_region_of_interest_around_the_runway_finds_it_too() {
        let truth = camera(900.0, 47.0, 5.0, 5.0, 1.0);
        let img = frame(&truth, 35, false);
        let l = lens();
        let px: Vec<[f64; 2]> = model()
            .corners
            .iter()
            .map(|&g| {
                let q = truth.project(g).unwrap();
                l.normalised_to_pixel(q[0], q[1])
            })
            .collect();
        let (x0, x1) = px
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
        let (y0, y1) = px
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
        let roi = [x0 - 30.0, y0 - 30.0, x1 + 30.0, y1 + 30.0];
        let fit = detect_lights(&img, Some(roi), &l, &model(), LAMP).unwrap();
        assert!(corner_error(&fit.pose, &truth) < 2.0);
    }

    #[test]
    fn in_daylight_the_lights_do_not_stand_out_and_nothing_is_found() {
        // The same lights over a bright ground: not several times the median.
        let truth = camera(900.0, 47.0, 0.0, 5.0, 0.0);
        let img = frame(&truth, 140, false);
        let err = detect_lights(&img, None, &lens(), &model(), LAMP).unwrap_err();
        assert!(err.contains("too bright"), "{err}");
    }

    #[test]
    fn edge_lights_without_a_threshold_bar_are_not_a_runway() {
        let truth = camera(900.0, 47.0, 0.0, 5.0, 0.0);
        let img = frame(&truth, 35, true);
        assert!(detect_lights(&img, None, &lens(), &model(), LAMP).is_err());
    }

    #[test]
    fn a_bar_without_edge_lights_is_not_a_runway() {
        let mut img = RgbImage::from_pixel(W, H, Rgb([30, 30, 30]));
        for x in 300..340 {
            img.put_pixel(x, 200, Rgb([60, 255, 100]));
        }
        let err = detect_lights(&img, None, &lens(), &model(), LAMP).unwrap_err();
        assert!(err.contains("beyond the bar"), "{err}");
    }

    /// The map from the runway plane to frame pixels for a camera at `pose`
    /// (through the lens; w is the depth, positive in front).
    fn to_pixels(pose: &PlanePose) -> Matrix3<f64> {
        let l = lens();
        let k = Matrix3::new(l.fx, 0.0, l.cx, 0.0, l.fy, l.cy, 0.0, 0.0, 1.0);
        k * Matrix3::from_fn(|i, j| pose.homography()[i][j])
    }

    fn rows(m: &Matrix3<f64>) -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
    }

    /// Where `h` (runway plane → pixels) puts ground point `g`.
    fn at(h: &Matrix3<f64>, g: [f64; 2]) -> [f64; 2] {
        let p = h * Vector3::new(g[0], g[1], 1.0);
        [p[0] / p[2], p[1] / p[2]]
    }

    #[test]
    fn past_the_threshold_the_edge_lights_put_a_predicted_runway_back_across() {
        // 150 m past the threshold, 8 m up: the bar is behind, the rows run ahead.
        let m = model();
        let pose = |lateral: f64| camera(m.corners[0][0].abs() - 150.0, 8.0, lateral, 3.0, 1.0);
        let truth = to_pixels(&pose(0.0));
        // The lamps on their fittings, as the fit expects them.
        let img = frame_at(&pose(0.0), 30, true, LAMP);
        let roi = [0.0, 0.0, W as f64, H as f64];
        let lit = |h: &Matrix3<f64>, img: &RgbImage| {
            edges_lit(img, roi, &rows(h), 1.0, &lens(), &m, LAMP)
        };
        assert!(detect_lights(&img, None, &lens(), &m, LAMP).is_err());
        // Ground points ahead on the runway, where the truth puts them and
        // where a prediction corrected by the rows does.
        let ahead = [[-100.0, 0.0], [0.0, 20.0], [300.0, -20.0], [900.0, 0.0]];
        let error = |h: &Matrix3<f64>| {
            ahead
                .iter()
                .map(|&g| {
                    let (p, q) = (at(h, g), at(&truth, g));
                    (p[0] - q[0]).hypot(p[1] - q[1])
                })
                .fold(0.0, f64::max)
        };
        // Predicted 3 m to one side (10+ px off ahead), or turned 1.5° about
        // a point ahead: the rows put it back.
        let turned = {
            let (s, c) = 1.5f64.to_radians().sin_cos();
            let turn = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
            truth * turn
        };
        for predicted in [to_pixels(&pose(3.0)), turned] {
            let before = error(&predicted);
            let fix = lit(&predicted, &img).unwrap();
            let after = error(&(predicted * fix.try_inverse().unwrap()));
            assert!(before > 8.0 && after < 3.0, "{before:.1} -> {after:.1} px");
        }
        // The truth itself stays within 2 px.
        let fix = lit(&truth, &img).unwrap();
        assert!(error(&(truth * fix.try_inverse().unwrap())) < 2.0);
        // Low and 30 m to the side, both rows on one side of the camera: the
        // lamps' height, taken into account, pushes neither row away from it.
        let side = camera(m.corners[0][0].abs() - 150.0, 5.0, 30.0, 3.0, 0.0);
        let beside = frame_at(&side, 30, true, LAMP);
        let h = to_pixels(&side);
        let fix = lit(&h, &beside).unwrap();
        let moved = fix * Vector3::new(0.0, 0.0, 1.0);
        assert!(moved[0].hypot(moved[1]) < 0.3, "{moved:?}");
        // 15 m to one side, a third of the width: the rows are not where predicted.
        assert!(lit(&to_pixels(&pose(15.0)), &img).is_err());
        // The sign of w flipped: every light behind the camera, nothing confirmed.
        let back = edges_lit(&img, roi, &rows(&truth), -1.0, &lens(), &m, LAMP);
        assert!(back.is_err());
        // One row only (the right-hand lights painted over): not a runway.
        let mut one = img.clone();
        let inv = truth.try_inverse().unwrap();
        for (x, y, p) in one.enumerate_pixels_mut() {
            let g = inv * Vector3::new(x as f64, y as f64, 1.0);
            if g[2] > 0.0 && g[1] / g[2] < 0.0 {
                *p = Rgb([30, 30, 30]);
            }
        }
        assert!(lit(&truth, &one).is_err());
        // In daylight nothing stands out.
        assert!(lit(&truth, &frame_at(&pose(0.0), 140, true, LAMP)).is_err());
    }

    #[test]
    fn degenerate_input_is_an_error_not_a_panic() {
        let tiny = RgbImage::from_pixel(4, 4, Rgb([255, 255, 255]));
        assert!(detect_lights(&tiny, None, &lens(), &model(), LAMP).is_err());
        let dark = RgbImage::from_pixel(W, H, Rgb([0, 0, 0]));
        assert!(detect_lights(&dark, None, &lens(), &model(), LAMP).is_err());
        // A region outside the frame, inside out, or not finite.
        for roi in [
            [900.0, 900.0, 950.0, 950.0],
            [300.0, 200.0, 100.0, 50.0],
            [f64::NAN, 0.0, f64::INFINITY, 10.0],
        ] {
            assert!(detect_lights(&dark, Some(roi), &lens(), &model(), LAMP).is_err());
        }
        // Everything bright: too many light pixels (or none standing out).
        let white = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
        assert!(detect_lights(&white, None, &lens(), &model(), LAMP).is_err());
    }
}
