//! A planar tracker: pyramidal Lucas–Kanade optical flow on corners of the
//! ground around the runway, then a RANSAC homography from one frame to the
//! next that carries the runway's four corners.
//!
//! A correlation filter follows an axis-aligned box of fixed shape; a runway
//! seen on a glide path is a trapezoid that grows and changes perspective from
//! frame to frame. The runway and the ground around it are (nearly) a plane, so
//! the image motion between two frames is a homography, and fitting one to many
//! tracked corners moves the polygon itself, perspective included.
//!
//! Per frame: build an image pyramid, predict each corner's position with the
//! previous frame's homography (the motion of an approach changes slowly),
//! refine it with iterative Lucas–Kanade from the coarsest level down, keep the
//! corners that track back to where they started (forward–backward check), and
//! fit the homography with RANSAC. Corners are replenished inside the current
//! polygon's neighbourhood when too few survive. The target is lost when fewer
//! than `min_inliers` corners agree or the polygon turns absurd.

use glidepath_features::{find_homography, RansacParams};
use image::GrayImage;

use crate::TrackError;

type M3 = [[f64; 3]; 3];
const IDENTITY: M3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Options of the planar tracker.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarParams {
    /// Pyramid levels (1 = full resolution only).
    pub levels: usize,
    /// Half size of the Lucas–Kanade window (7 gives 15×15).
    pub half_window: usize,
    /// Lucas–Kanade iterations per level at most.
    pub iterations: usize,
    /// Stop iterating once the update is below this many pixels.
    pub epsilon: f32,
    /// Corners tracked at most.
    pub max_points: usize,
    /// Smallest distance between two corners, pixels.
    pub min_distance: u32,
    /// Corner quality: smallest eigenvalue at least this fraction of the strongest.
    pub quality: f32,
    /// Forward–backward error above which a corner is dropped, pixels.
    pub fb_threshold: f32,
    /// RANSAC inlier threshold, pixels.
    pub ransac_threshold: f64,
    /// Fewer agreeing corners than this and the target is lost.
    pub min_inliers: usize,
    /// Corners are taken from the polygon's bounding box grown by this fraction
    /// of its size on every side (the ground next to the runway is on its plane).
    pub margin: f64,
}

impl Default for PlanarParams {
    fn default() -> Self {
        Self {
            levels: 3,
            half_window: 5,
            iterations: 10,
            epsilon: 0.05,
            max_points: 150,
            min_distance: 7,
            quality: 0.01,
            fb_threshold: 1.0,
            ransac_threshold: 2.0,
            min_inliers: 12,
            margin: 0.25,
        }
    }
}

/// What the planar tracker reports for a frame.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanarOutput {
    /// The init polygon's four corners in this frame, when all four are in
    /// front of the camera (over the threshold the near corners pass beneath it).
    pub quad: Option<[[f64; 2]; 4]>,
    /// The part of the init polygon in front of the camera, in this frame's
    /// pixels (not clipped to the frame).
    pub polygon: Vec<[f64; 2]>,
    /// That part's bounding box clipped to the frame: x0, y0, x1, y1.
    pub bbox: [f64; 4],
    /// The homography from the init frame to this one, scaled so that points
    /// in front of the camera map with a positive third coordinate.
    pub homography: M3,
    /// Corners that survived the flow and the forward–backward check.
    pub tracked: usize,
    /// Corners consistent with the homography.
    pub inliers: usize,
    /// Whether the target is judged lost in this frame (the geometry then is
    /// the previous frame's).
    pub lost: bool,
}

/// One level of the pyramid with its gradients.
struct Level {
    /// Position of this level's first pixel in the whole image at this level's
    /// resolution (a level covers only a window of the frame).
    ox: usize,
    oy: usize,
    w: usize,
    h: usize,
    img: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
}

impl Level {
    fn new(ox: usize, oy: usize, w: usize, h: usize, img: Vec<f32>) -> Level {
        let mut gx = vec![0.0; w * h];
        let mut gy = vec![0.0; w * h];
        // Scharr derivatives (better rotational symmetry than Sobel), /32.
        for y in 1..h.saturating_sub(1) {
            for x in 1..w.saturating_sub(1) {
                let p = |dx: isize, dy: isize| {
                    img[(y as isize + dy) as usize * w + (x as isize + dx) as usize]
                };
                gx[y * w + x] = (3.0 * (p(1, -1) - p(-1, -1))
                    + 10.0 * (p(1, 0) - p(-1, 0))
                    + 3.0 * (p(1, 1) - p(-1, 1)))
                    / 32.0;
                gy[y * w + x] = (3.0 * (p(-1, 1) - p(-1, -1))
                    + 10.0 * (p(0, 1) - p(0, -1))
                    + 3.0 * (p(1, 1) - p(1, -1)))
                    / 32.0;
            }
        }
        Level {
            ox,
            oy,
            w,
            h,
            img,
            gx,
            gy,
        }
    }

    /// The bilinear weights and pixel indices of the (2·`r`+1)² samples at
    /// (x + dx, y + dy), dx, dy in −`r`..=`r` (whole-image coordinates of this
    /// level), into `g`; false when any falls outside the window's interior.
    /// Each column's and each row's position is found once (as
    /// [`Level::sample`] finds it for every sample), not per sample.
    fn grid(&self, x: f32, y: f32, r: isize, g: &mut Grid) -> bool {
        g.cols.clear();
        g.rows.clear();
        for d in -r..=r {
            let v = x + d as f32 - self.ox as f32;
            if v.is_nan() || v < 0.0 || v as usize + 1 >= self.w {
                return false;
            }
            g.cols.push((v as usize, v - (v as usize) as f32));
        }
        for d in -r..=r {
            let v = y + d as f32 - self.oy as f32;
            if v.is_nan() || v < 0.0 || v as usize + 1 >= self.h {
                return false;
            }
            g.rows.push((v as usize * self.w, v - (v as usize) as f32));
        }
        true
    }

    /// `buf` at the samples of `g`, row by row, into `out` (the same values
    /// as [`Level::sample`] at each).
    #[inline]
    fn gather(&self, buf: &[f32], g: &Grid, out: &mut Vec<f32>) {
        out.clear();
        for &(ri, fy) in &g.rows {
            let (r0, r1) = (&buf[ri..ri + self.w], &buf[ri + self.w..ri + 2 * self.w]);
            for &(x0, fx) in &g.cols {
                let top = r0[x0] + fx * (r0[x0 + 1] - r0[x0]);
                let bot = r1[x0] + fx * (r1[x0 + 1] - r1[x0]);
                out.push(top + fy * (bot - top));
            }
        }
    }

    /// Bilinear sample of `buf` at (x, y) in whole-image coordinates of this
    /// level; None outside the window's interior.
    #[cfg(test)]
    fn sample(&self, buf: &[f32], x: f32, y: f32) -> Option<f32> {
        let (x, y) = (x - self.ox as f32, y - self.oy as f32);
        if x.is_nan() || y.is_nan() || x < 0.0 || y < 0.0 {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        if x0 + 1 >= self.w || y0 + 1 >= self.h {
            return None;
        }
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let i = y0 * self.w + x0;
        let top = buf[i] + fx * (buf[i + 1] - buf[i]);
        let bot = buf[i + self.w] + fx * (buf[i + self.w + 1] - buf[i + self.w]);
        Some(top + fy * (bot - top))
    }

    /// Half-resolution copy with a 5-tap binomial filter (edges repeated).
    fn down(&self) -> Level {
        let (w, h) = (self.w, self.h);
        let (w2, h2) = (w.div_ceil(2), h.div_ceil(2));
        let k = [1.0f32, 4.0, 6.0, 4.0, 1.0];
        // Horizontal pass at every other column, then vertical at every other row.
        let mut tmp = Vec::with_capacity(w2 * h);
        for row in self.img.chunks_exact(w) {
            let at = |x: isize| row[x.clamp(0, w as isize - 1) as usize];
            for x2 in 0..w2 {
                let c = 2 * x2;
                let v = if c >= 2 && c + 2 < w {
                    row[c - 2] + 4.0 * row[c - 1] + 6.0 * row[c] + 4.0 * row[c + 1] + row[c + 2]
                } else {
                    let c = c as isize;
                    (-2..=2).zip(k).map(|(t, kv)| kv * at(c + t)).sum()
                };
                tmp.push(v / 16.0);
            }
        }
        let mut out = Vec::with_capacity(w2 * h2);
        let row = |y: isize| {
            let y = y.clamp(0, h as isize - 1) as usize;
            &tmp[y * w2..(y + 1) * w2]
        };
        for y2 in 0..h2 as isize {
            let (r0, r1, r2, r3, r4) = (
                row(2 * y2 - 2),
                row(2 * y2 - 1),
                row(2 * y2),
                row(2 * y2 + 1),
                row(2 * y2 + 2),
            );
            for x in 0..w2 {
                out.push((r0[x] + 4.0 * r1[x] + 6.0 * r2[x] + 4.0 * r3[x] + r4[x]) / 16.0);
            }
        }
        Level::new(self.ox / 2, self.oy / 2, w2, h2, out)
    }
}

/// A window of a grey frame: `image` holds the frame's pixels from (`x`, `y`)
/// on, in a frame of `frame_w`×`frame_h`. The planar tracker reads only the
/// neighbourhood of the runway ([`PlanarTracker::next_window`]), so a caller
/// that converts frames to grey need convert only that.
#[derive(Debug, Clone, Copy)]
pub struct FrameCrop<'a> {
    /// The window's pixels.
    pub image: &'a GrayImage,
    /// Column of the window's first pixel in the frame.
    pub x: u32,
    /// Row of the window's first pixel in the frame.
    pub y: u32,
    /// Width of the whole frame.
    pub frame_w: u32,
    /// Height of the whole frame.
    pub frame_h: u32,
}

impl<'a> FrameCrop<'a> {
    /// The whole frame.
    pub fn whole(image: &'a GrayImage) -> FrameCrop<'a> {
        FrameCrop {
            image,
            x: 0,
            y: 0,
            frame_w: image.width(),
            frame_h: image.height(),
        }
    }

    fn check(&self) -> Result<(), TrackError> {
        let (w, h) = self.image.dimensions();
        if self.x as u64 + w as u64 > self.frame_w as u64
            || self.y as u64 + h as u64 > self.frame_h as u64
        {
            return Err(TrackError::BadCrop(format!(
                "{w}x{h} at ({}, {}) overflows the {}x{} frame",
                self.x, self.y, self.frame_w, self.frame_h
            )));
        }
        Ok(())
    }
}

/// The frame window `rect` (x0, y0, x1, y1, frame pixels) clamped to the frame,
/// its origin aligned so that every one of `levels` pyramid levels starts on a
/// whole pixel.
fn aligned_rect(rect: [f64; 4], levels: usize, fw: u32, fh: u32) -> [usize; 4] {
    let align = 1usize << (levels.max(1) - 1).min(8);
    let (fw, fh) = (fw as usize, fh as usize);
    let clampx = |v: f64| (v.max(0.0) as usize).min(fw);
    let clampy = |v: f64| (v.max(0.0) as usize).min(fh);
    [
        clampx(rect[0]) / align * align,
        clampy(rect[1]) / align * align,
        clampx(rect[2].ceil()),
        clampy(rect[3].ceil()),
    ]
}

/// The pyramid of the window `rect` (x0, y0, x1, y1, frame pixels) of the
/// frame `src` is a crop of, as far as the crop covers it; the window's origin
/// is aligned so that every level starts on a whole pixel.
fn pyramid(src: &FrameCrop, levels: usize, rect: [f64; 4]) -> Vec<Level> {
    let align = 1usize << (levels.max(1) - 1).min(8);
    let r = aligned_rect(rect, levels, src.frame_w, src.frame_h);
    let (sx, sy) = (src.x as usize, src.y as usize);
    let (iw, ih) = (src.image.width() as usize, src.image.height() as usize);
    let x0 = r[0].max(sx.div_ceil(align) * align);
    let y0 = r[1].max(sy.div_ceil(align) * align);
    let (x1, y1) = (r[2].min(sx + iw), r[3].min(sy + ih));
    let (w, h) = (x1.saturating_sub(x0).max(1), y1.saturating_sub(y0).max(1));
    let raw = src.image.as_raw();
    let mut base = Vec::with_capacity(w * h);
    for y in y0..y0 + h {
        if y < sy + ih && x0 + w <= sx + iw {
            let i = (y - sy) * iw + (x0 - sx);
            base.extend(raw[i..i + w].iter().map(|&v| v as f32));
        } else {
            // Only when the crop covers nothing of the window (w or h is 1).
            base.extend((x0..x0 + w).map(|x| {
                if x < sx + iw && y < sy + ih {
                    raw[(y - sy) * iw + (x - sx)] as f32
                } else {
                    0.0
                }
            }));
        }
    }
    let mut out = vec![Level::new(x0, y0, w, h, base)];
    while out.len() < levels.max(1) {
        let Some(last) = out.last() else { break };
        if last.w < 32 || last.h < 32 {
            break;
        }
        let next = last.down();
        out.push(next);
    }
    out
}

/// Sample positions of a patch: per column the pixel and the fraction, per
/// row the row's offset and the fraction.
#[derive(Default)]
struct Grid {
    cols: Vec<(usize, f32)>,
    rows: Vec<(usize, f32)>,
}

/// Buffers Lucas–Kanade reuses from corner to corner.
#[derive(Default)]
struct Scratch {
    grid: Grid,
    tpl: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    cur: Vec<f32>,
}

/// Iterative Lucas–Kanade from `p` in `a` to `b`, starting at `guess` (the
/// position in `b`, full-resolution pixels). None when the point leaves the
/// image or the window has no texture.
///
/// The template and its gradients (so the 2×2 normal matrix) are sampled once
/// per level; each iteration samples only `b`'s patch, with the weights and
/// bounds found once per patch.
fn lk(
    a: &[Level],
    b: &[Level],
    p: [f32; 2],
    guess: [f32; 2],
    prm: &PlanarParams,
    s: &mut Scratch,
) -> Option<[f32; 2]> {
    let r = prm.half_window as isize;
    let n = a.len().min(b.len());
    let mut d = [0.0f32; 2]; // displacement at the current level
    let top = (n - 1) as i32;
    let mut g = [
        (guess[0] - p[0]) / 2f32.powi(top),
        (guess[1] - p[1]) / 2f32.powi(top),
    ];
    for lvl in (0..n).rev() {
        let (la, lb) = (&a[lvl], &b[lvl]);
        let sc = 2f32.powi(lvl as i32);
        let (px, py) = (p[0] / sc, p[1] / sc);
        if !la.grid(px, py, r, &mut s.grid) {
            return None;
        }
        la.gather(&la.img, &s.grid, &mut s.tpl);
        la.gather(&la.gx, &s.grid, &mut s.gx);
        la.gather(&la.gy, &s.grid, &mut s.gy);
        let (mut gxx, mut gxy, mut gyy) = (0.0f32, 0.0f32, 0.0f32);
        for (&ix, &iy) in s.gx.iter().zip(&s.gy) {
            gxx += ix * ix;
            gxy += ix * iy;
            gyy += iy * iy;
        }
        let det = gxx * gyy - gxy * gxy;
        let area = s.tpl.len() as f32;
        // Smallest eigenvalue per pixel: a window without texture cannot be tracked.
        let tr = gxx + gyy;
        let min_eig = (tr - ((gxx - gyy).powi(2) + 4.0 * gxy * gxy).sqrt()) / 2.0 / area;
        if det.is_nan() || det <= 1e-6 || min_eig.is_nan() || min_eig < 1e-3 {
            return None;
        }
        d = [0.0, 0.0];
        for _ in 0..prm.iterations {
            let (cx, cy) = (px + g[0] + d[0], py + g[1] + d[1]);
            if !lb.grid(cx, cy, r, &mut s.grid) {
                return None;
            }
            lb.gather(&lb.img, &s.grid, &mut s.cur);
            let (mut bx, mut by) = (0.0f32, 0.0f32);
            for (((&i, &j), &ix), &iy) in s.tpl.iter().zip(&s.cur).zip(&s.gx).zip(&s.gy) {
                let e = i - j;
                bx += e * ix;
                by += e * iy;
            }
            let ux = (gyy * bx - gxy * by) / det;
            let uy = (gxx * by - gxy * bx) / det;
            d[0] += ux;
            d[1] += uy;
            if ux * ux + uy * uy < prm.epsilon * prm.epsilon {
                break;
            }
        }
        if lvl > 0 {
            g = [2.0 * (g[0] + d[0]), 2.0 * (g[1] + d[1])];
        }
    }
    let out = [p[0] + g[0] + d[0], p[1] + g[1] + d[1]];
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Shi–Tomasi corners inside `region` (x0, y0, x1, y1), at least `min_distance`
/// from each other and from `existing`, strongest first, at most `want`.
fn corners(
    l: &Level,
    region: [f64; 4],
    existing: &[[f32; 2]],
    want: usize,
    prm: &PlanarParams,
) -> Vec<[f32; 2]> {
    let b = prm.half_window + 2;
    let (ox, oy) = (l.ox as f64, l.oy as f64);
    let x0 = ((region[0] - ox).max(0.0) as usize).max(b);
    let y0 = ((region[1] - oy).max(0.0) as usize).max(b);
    let x1 = (((region[2] - ox).max(0.0)).min(l.w as f64) as usize).min(l.w.saturating_sub(b));
    let y1 = (((region[3] - oy).max(0.0)).min(l.h as f64) as usize).min(l.h.saturating_sub(b));
    if x1 <= x0 || y1 <= y0 || want == 0 {
        return Vec::new();
    }
    // Smallest eigenvalue of the 3x3 structure tensor over the region: the
    // gradient products summed along each row's three neighbours, then the
    // three rows' sums added (flat loops that vectorise).
    let rw = x1 - x0;
    let mut eig = vec![0.0f32; rw * (y1 - y0)];
    let mut best = 0.0f32;
    // Row sums of [xx, xy, yy] for the rows y-1, y, y+1 (a ring of three).
    let mut ring: [[Vec<f32>; 3]; 3] =
        std::array::from_fn(|_| std::array::from_fn(|_| vec![0.0f32; rw]));
    let row_sums = |y: usize, out: &mut [Vec<f32>; 3]| {
        let (gx, gy) = (&l.gx[y * l.w + x0 - 1..], &l.gy[y * l.w + x0 - 1..]);
        let [sxx, sxy, syy] = out;
        for i in 0..rw {
            let (a0, a1, a2) = (gx[i], gx[i + 1], gx[i + 2]);
            let (b0, b1, b2) = (gy[i], gy[i + 1], gy[i + 2]);
            sxx[i] = a0 * a0 + a1 * a1 + a2 * a2;
            sxy[i] = a0 * b0 + a1 * b1 + a2 * b2;
            syy[i] = b0 * b0 + b1 * b1 + b2 * b2;
        }
    };
    row_sums(y0 - 1, &mut ring[0]);
    row_sums(y0, &mut ring[1]);
    for y in y0..y1 {
        row_sums(y + 1, &mut ring[(y - y0 + 2) % 3]);
        let [r0, r1, r2] = &ring;
        let out = &mut eig[(y - y0) * rw..(y - y0 + 1) * rw];
        for (i, e_out) in out.iter_mut().enumerate() {
            let a = r0[0][i] + r1[0][i] + r2[0][i];
            let bb = r0[1][i] + r1[1][i] + r2[1][i];
            let c = r0[2][i] + r1[2][i] + r2[2][i];
            let e = (a + c - ((a - c).powi(2) + 4.0 * bb * bb).sqrt()) / 2.0;
            *e_out = e;
            best = best.max(e);
        }
    }
    // Local maxima (3x3) above the quality floor only, which keeps the
    // candidate list short.
    let floor = (best * prm.quality).max(1.0);
    let mut cand: Vec<(f32, usize, usize)> = Vec::new();
    let rh = y1 - y0;
    for y in 1..rh.saturating_sub(1) {
        let (up, row, dn) = (
            &eig[(y - 1) * rw..y * rw],
            &eig[y * rw..(y + 1) * rw],
            &eig[(y + 1) * rw..(y + 2) * rw],
        );
        for x in 1..rw.saturating_sub(1) {
            let e = row[x];
            if e.is_nan() || e < floor {
                continue;
            }
            let peak = row[x - 1] < e
                && row[x + 1] < e
                && up[x - 1] < e
                && up[x] < e
                && up[x + 1] < e
                && dn[x - 1] < e
                && dn[x] < e
                && dn[x + 1] < e;
            if peak {
                cand.push((e, x + x0, y + y0));
            }
        }
    }
    cand.sort_by(|a, b| b.0.total_cmp(&a.0));
    // A coarse occupancy grid enforces the spacing.
    let md = prm.min_distance.max(1) as usize;
    let (gw, gh) = (l.w / md + 1, l.h / md + 1);
    let mut grid: Vec<Vec<[f32; 2]>> = vec![Vec::new(); gw * gh];
    let cell = |p: [f32; 2]| {
        (
            (p[0] as usize / md).min(gw - 1),
            (p[1] as usize / md).min(gh - 1),
        )
    };
    let taken = |p: [f32; 2], grid: &mut Vec<Vec<[f32; 2]>>| {
        let (cx, cy) = cell(p);
        for gy in cy.saturating_sub(1)..=(cy + 1).min(gh - 1) {
            for gx in cx.saturating_sub(1)..=(cx + 1).min(gw - 1) {
                for q in &grid[gy * gw + gx] {
                    let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                    if dx * dx + dy * dy < (md * md) as f32 {
                        return true;
                    }
                }
            }
        }
        grid[cy * gw + cx].push(p);
        false
    };
    for &p in existing {
        let p = [p[0] - l.ox as f32, p[1] - l.oy as f32];
        let (cx, cy) = cell(p);
        if p[0] >= 0.0 && p[1] >= 0.0 {
            grid[cy * gw + cx].push(p);
        }
    }
    let mut out = Vec::new();
    for (_, x, y) in cand {
        let p = [x as f32, y as f32];
        if !taken(p, &mut grid) {
            out.push([p[0] + l.ox as f32, p[1] + l.oy as f32]);
            if out.len() >= want {
                break;
            }
        }
    }
    out
}

fn apply(h: &M3, p: [f64; 2]) -> Option<[f64; 2]> {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    if w.is_nan() || w.abs() <= 1e-12 {
        return None;
    }
    let x = (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w;
    let y = (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w;
    (x.is_finite() && y.is_finite()).then_some([x, y])
}

/// Convex, counter- or clockwise, with a non-trivial area.
fn convex(q: &[[f64; 2]; 4]) -> bool {
    let mut sign = 0.0;
    for i in 0..4 {
        let (a, b, c) = (q[i], q[(i + 1) % 4], q[(i + 2) % 4]);
        let cr = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cr.abs() < 1e-9 {
            return false;
        }
        if sign == 0.0 {
            sign = cr.signum();
        } else if cr.signum() != sign {
            return false;
        }
    }
    true
}

/// The part of `poly` (source pixels) that `h` maps in front of the camera
/// (third coordinate above a small positive bound), mapped.
fn map_front(h: &M3, poly: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let w = |p: &[f64; 2]| h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    let eps = 1e-6 * (h[2][0].abs() + h[2][1].abs() + h[2][2].abs());
    let mut front = Vec::with_capacity(poly.len() + 2);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let (wa, wb) = (w(&a), w(&b));
        if wa > eps {
            front.push(a);
        }
        if (wa > eps) != (wb > eps) {
            let t = (eps - wa) / (wb - wa);
            front.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    front.iter().filter_map(|p| apply(h, *p)).collect()
}

/// Bounding box of `poly` clipped to a `w`×`h` frame (Sutherland–Hodgman
/// against the four edges); None when nothing of it is in the frame.
fn frame_box(poly: &[[f64; 2]], w: f64, h: f64) -> Option<[f64; 4]> {
    let mut pts = poly.to_vec();
    for (axis, lim, lower) in [(0, 0.0, true), (0, w, false), (1, 0.0, true), (1, h, false)] {
        let inside = |p: &[f64; 2]| {
            if lower {
                p[axis] >= lim
            } else {
                p[axis] <= lim
            }
        };
        let mut out = Vec::with_capacity(pts.len() + 2);
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            if inside(&a) {
                out.push(a);
            }
            if inside(&a) != inside(&b) {
                let t = (lim - a[axis]) / (b[axis] - a[axis]);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        pts = out;
    }
    let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
    for p in &pts {
        b = [
            b[0].min(p[0]),
            b[1].min(p[1]),
            b[2].max(p[0]),
            b[3].max(p[1]),
        ];
    }
    (b[2] > b[0] && b[3] > b[1]).then_some(b)
}

/// The inverse of a 3×3 matrix, None when singular.
fn inverse(a: &M3) -> Option<M3> {
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if det.is_nan() || det.abs() < 1e-15 {
        return None;
    }
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
    Some([
        [
            c(1, 1, 2, 2) / det,
            -c(0, 1, 2, 2) / det,
            c(0, 1, 1, 2) / det,
        ],
        [
            -c(1, 0, 2, 2) / det,
            c(0, 0, 2, 2) / det,
            -c(0, 0, 1, 2) / det,
        ],
        [
            c(1, 0, 2, 1) / det,
            -c(0, 0, 2, 1) / det,
            c(0, 0, 1, 1) / det,
        ],
    ])
}

fn mul(a: &M3, b: &M3) -> M3 {
    let mut o = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            o[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    o
}

/// The planar tracker (see the module documentation).
///
/// Each corner keeps its position in the frame the tracker started on (its
/// anchor), and the homography is fitted from the anchors to the corners'
/// current positions, not chained frame to frame: small errors of each
/// frame's fit do not compound into drift of the far corners.
pub struct PlanarTracker {
    params: PlanarParams,
    prev: Vec<Level>,
    points: Vec<[f32; 2]>,
    anchors: Vec<[f64; 2]>,
    quad0: [[f64; 2]; 4],
    /// The visible polygon's box in the previous frame.
    bbox: [f64; 4],
    /// Start frame → previous frame.
    total: M3,
    /// Frame before previous → previous (the motion prediction).
    motion: M3,
    size: (u32, u32),
}

impl std::fmt::Debug for PlanarTracker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlanarTracker")
            .field("points", &self.points.len())
            .field("bbox", &self.bbox)
            .finish()
    }
}

impl PlanarTracker {
    /// A tracker with these options; call [`PlanarTracker::init`] before
    /// [`PlanarTracker::update`].
    pub fn new(params: PlanarParams) -> PlanarTracker {
        PlanarTracker {
            params,
            prev: Vec::new(),
            points: Vec::new(),
            anchors: Vec::new(),
            quad0: [[0.0; 2]; 4],
            bbox: [0.0; 4],
            total: IDENTITY,
            motion: IDENTITY,
            size: (0, 0),
        }
    }

    /// Starts on `gray` with the runway polygon `quad` (pixels). Errors when the
    /// polygon is not a convex quadrilateral with finite corners, or when the
    /// ground around it has too few trackable corners.
    pub fn init(&mut self, gray: &GrayImage, quad: [[f64; 2]; 4]) -> Result<(), TrackError> {
        self.init_crop(&FrameCrop::whole(gray), quad)
    }

    /// The part of a `frame_w`×`frame_h` frame (x0, y0, x1, y1) that
    /// [`PlanarTracker::init_crop`] reads to start on `quad`; None when the
    /// polygon is outside the frame.
    pub fn start_window(
        &self,
        quad: &[[f64; 2]; 4],
        frame_w: u32,
        frame_h: u32,
    ) -> Option<[u32; 4]> {
        let bbox = frame_box(quad, frame_w as f64, frame_h as f64)?;
        let r = aligned_rect(self.window(&[bbox]), self.params.levels, frame_w, frame_h);
        Some(r.map(|v| v as u32))
    }

    /// [`PlanarTracker::init`] on a crop of the frame (which should cover
    /// [`PlanarTracker::start_window`]; what it leaves out is not searched).
    pub fn init_crop(&mut self, crop: &FrameCrop, quad: [[f64; 2]; 4]) -> Result<(), TrackError> {
        crop.check()?;
        if !quad.iter().flatten().all(|v| v.is_finite()) || !convex(&quad) {
            return Err(TrackError::BadBox(format!(
                "polygon {quad:?} is not a convex quadrilateral"
            )));
        }
        let (fw, fh) = (crop.frame_w as f64, crop.frame_h as f64);
        let Some(bbox) = frame_box(&quad, fw, fh) else {
            return Err(TrackError::BadBox(format!(
                "polygon {quad:?} is outside the {fw}x{fh} frame"
            )));
        };
        let pyr = pyramid(crop, self.params.levels, self.window(&[bbox]));
        let pts = corners(
            &pyr[0],
            self.region(&bbox),
            &[],
            self.params.max_points,
            &self.params,
        );
        if pts.len() < self.params.min_inliers {
            return Err(TrackError::BadBox(format!(
                "only {} trackable corners around the polygon (need {})",
                pts.len(),
                self.params.min_inliers
            )));
        }
        self.prev = pyr;
        self.anchors = pts.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
        self.points = pts;
        self.quad0 = quad;
        self.bbox = bbox;
        self.total = IDENTITY;
        self.motion = IDENTITY;
        self.size = (crop.frame_w, crop.frame_h);
        Ok(())
    }

    /// The visible polygon's box (clipped to the frame) as last reported.
    pub fn bbox(&self) -> [f64; 4] {
        self.bbox
    }

    /// Box `b` grown by the corner margin.
    fn region(&self, b: &[f64; 4]) -> [f64; 4] {
        let (mw, mh) = (
            (b[2] - b[0]) * self.params.margin,
            (b[3] - b[1]) * self.params.margin,
        );
        [b[0] - mw, b[1] - mh, b[2] + mw, b[3] + mh]
    }

    /// The union of the corner regions of `quads`, padded by the reach of the
    /// coarsest pyramid level's window.
    fn window(&self, boxes: &[[f64; 4]]) -> [f64; 4] {
        let pad = ((self.params.half_window + 2) << (self.params.levels.max(1) - 1).min(8)) as f64;
        let mut r = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for b in boxes {
            let g = self.region(b);
            r = [
                r[0].min(g[0]),
                r[1].min(g[1]),
                r[2].max(g[2]),
                r[3].max(g[3]),
            ];
        }
        [r[0] - pad, r[1] - pad, r[2] + pad, r[3] + pad]
    }

    fn lose(&mut self, cur: Vec<Level>, tracked: usize, inliers: usize) -> PlanarOutput {
        self.prev = cur;
        self.points.clear();
        self.anchors.clear();
        PlanarOutput {
            quad: None,
            polygon: Vec::new(),
            bbox: self.bbox,
            homography: self.total,
            tracked,
            inliers,
            lost: true,
        }
    }

    /// The window of the next frame the next update reads: the neighbourhood
    /// of the polygon, where it was and where the motion predicts it.
    fn next_rect(&self) -> [f64; 4] {
        let (fw, fh) = (self.size.0 as f64, self.size.1 as f64);
        let b = self.bbox;
        let box_corners = [[b[0], b[1]], [b[2], b[1]], [b[2], b[3]], [b[0], b[3]]];
        let predicted = frame_box(&map_front(&self.motion, &box_corners), fw, fh).unwrap_or(b);
        self.window(&[b, predicted])
    }

    /// The part of the next frame (x0, y0, x1, y1) that
    /// [`PlanarTracker::update_crop`] reads; None before
    /// [`PlanarTracker::init`].
    pub fn next_window(&self) -> Option<[u32; 4]> {
        if self.prev.is_empty() {
            return None;
        }
        let r = aligned_rect(
            self.next_rect(),
            self.params.levels,
            self.size.0,
            self.size.1,
        );
        Some(r.map(|v| v as u32))
    }

    /// Follows the plane into `gray` (same size as the init frame).
    pub fn update(&mut self, gray: &GrayImage) -> Result<PlanarOutput, TrackError> {
        self.update_crop(&FrameCrop::whole(gray))
    }

    /// [`PlanarTracker::update`] on a crop of the frame, which should cover
    /// [`PlanarTracker::next_window`] (what it leaves out is not searched).
    pub fn update_crop(&mut self, crop: &FrameCrop) -> Result<PlanarOutput, TrackError> {
        if self.prev.is_empty() {
            return Err(TrackError::NotInitialised);
        }
        if (crop.frame_w, crop.frame_h) != self.size {
            return Err(TrackError::FrameSize {
                got_w: crop.frame_w,
                got_h: crop.frame_h,
                want_w: self.size.0,
                want_h: self.size.1,
            });
        }
        crop.check()?;
        // Only the neighbourhood of the polygon is built: the cost follows the
        // runway's size.
        let (fw, fh) = (crop.frame_w as f64, crop.frame_h as f64);
        let cur = pyramid(crop, self.params.levels, self.next_rect());
        if self.points.is_empty() {
            return Ok(self.lose(cur, 0, 0));
        }
        let prm = &self.params;
        let mut anchors = Vec::with_capacity(self.points.len());
        let mut dst = Vec::with_capacity(self.points.len());
        let mut scratch = Scratch::default();
        for (&p, &a) in self.points.iter().zip(&self.anchors) {
            let guess = apply(&self.motion, [p[0] as f64, p[1] as f64])
                .map_or(p, |g| [g[0] as f32, g[1] as f32]);
            let Some(q) = lk(&self.prev, &cur, p, guess, prm, &mut scratch) else {
                continue;
            };
            let Some(back) = lk(&cur, &self.prev, q, p, prm, &mut scratch) else {
                continue;
            };
            let (ex, ey) = (back[0] - p[0], back[1] - p[1]);
            if ex * ex + ey * ey <= prm.fb_threshold * prm.fb_threshold {
                anchors.push(a);
                dst.push([q[0] as f64, q[1] as f64]);
            }
        }
        let tracked = dst.len();
        if tracked < prm.min_inliers {
            return Ok(self.lose(cur, tracked, 0));
        }
        // The flow's corners are nearly all inliers: a few samples find the
        // model, so the adaptive count is not held up to the matcher's floor.
        let ransac = RansacParams {
            threshold: prm.ransac_threshold,
            max_iters: 500,
            confidence: 0.995,
            seed: 1,
            min_iters: 20,
        };
        let Ok(hm) = find_homography(&anchors, &dst, &ransac) else {
            return Ok(self.lose(cur, tracked, 0));
        };
        let inliers = hm.inliers.iter().filter(|&&b| b).count();
        // Sign: the tracked (visible) points are in front of the camera.
        let mut total = hm.h;
        let (n, mut sx, mut sy) = (inliers.max(1) as f64, 0.0, 0.0);
        for (a, &k) in anchors.iter().zip(&hm.inliers) {
            if k {
                sx += a[0];
                sy += a[1];
            }
        }
        if total[2][0] * sx / n + total[2][1] * sy / n + total[2][2] < 0.0 {
            for row in total.iter_mut() {
                for v in row.iter_mut() {
                    *v = -*v;
                }
            }
        }
        let polygon = map_front(&total, &self.quad0);
        let bbox = frame_box(&polygon, fw, fh);
        let all_front = polygon.len() == 4
            && self
                .quad0
                .iter()
                .all(|p| total[2][0] * p[0] + total[2][1] * p[1] + total[2][2] > 0.0);
        let quad = all_front.then(|| [polygon[0], polygon[1], polygon[2], polygon[3]]);
        let back = inverse(&total);
        let (true, Some(bbox), Some(back), Some(prev_inv)) = (
            inliers >= prm.min_inliers && quad.is_none_or(|q| convex(&q)),
            bbox,
            back,
            inverse(&self.total),
        ) else {
            return Ok(self.lose(cur, tracked, inliers));
        };
        // Keep the agreeing corners that are still in the image; top up inside
        // the new polygon's neighbourhood, anchoring new corners through the fit.
        let (w, h) = (self.size.0 as f64, self.size.1 as f64);
        let mut pts = Vec::with_capacity(prm.max_points);
        let mut anc = Vec::with_capacity(prm.max_points);
        for ((q, a), &keep) in dst.iter().zip(&anchors).zip(&hm.inliers) {
            if keep && q[0] >= 0.0 && q[1] >= 0.0 && q[0] < w && q[1] < h {
                pts.push([q[0] as f32, q[1] as f32]);
                anc.push(*a);
            }
        }
        if pts.len() < prm.max_points / 2 {
            for p in corners(
                &cur[0],
                self.region(&bbox),
                &pts,
                prm.max_points - pts.len(),
                prm,
            ) {
                if let Some(a) = apply(&back, [p[0] as f64, p[1] as f64]) {
                    pts.push(p);
                    anc.push(a);
                }
            }
        }
        self.motion = mul(&total, &prev_inv);
        self.points = pts;
        self.anchors = anc;
        self.prev = cur;
        self.bbox = bbox;
        self.total = total;
        Ok(PlanarOutput {
            quad,
            polygon,
            bbox,
            homography: total,
            tracked,
            inliers,
            lost: false,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth random texture (sum of blobs) that Lucas–Kanade can follow.
    fn texture(w: u32, h: u32, seed: u64) -> Vec<f32> {
        let mut s = seed;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 33) as f32 / (1u64 << 31) as f32
        };
        let blobs: Vec<(f32, f32, f32, f32)> = (0..(w * h / 60))
            .map(|_| {
                (
                    rnd() * w as f32,
                    rnd() * h as f32,
                    1.5 + 3.0 * rnd(),
                    rnd() - 0.5,
                )
            })
            .collect();
        let mut img = vec![128.0f32; (w * h) as usize];
        for &(bx, by, r, a) in &blobs {
            let rr = (3.0 * r) as i32;
            for dy in -rr..=rr {
                for dx in -rr..=rr {
                    let (x, y) = (bx as i32 + dx, by as i32 + dy);
                    if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                        let d2 = (x as f32 - bx).powi(2) + (y as f32 - by).powi(2);
                        img[(y as u32 * w + x as u32) as usize] +=
                            160.0 * a * (-d2 / (2.0 * r * r)).exp();
                    }
                }
            }
        }
        img
    }

    /// The texture seen through homography `h` (output pixel → texture pixel via h⁻¹ is
    /// avoided: `inv` maps output to texture coordinates).
    fn warp(tex: &[f32], w: u32, h: u32, inv: &M3) -> GrayImage {
        let lvl = Level {
            ox: 0,
            oy: 0,
            w: w as usize,
            h: h as usize,
            img: tex.to_vec(),
            gx: vec![],
            gy: vec![],
        };
        GrayImage::from_fn(w, h, |x, y| {
            let v = apply(inv, [x as f64, y as f64])
                .and_then(|p| lvl.sample(&lvl.img, p[0] as f32, p[1] as f32))
                .unwrap_or(128.0);
            image::Luma([v.clamp(0.0, 255.0) as u8])
        })
    }

    /// Zoom about (cx, cy) by k with a slight perspective term.
    fn zoom(k: f64, cx: f64, cy: f64, persp: f64) -> M3 {
        [
            [k, 0.0, cx * (1.0 - k)],
            [0.0, k, cy * (1.0 - k)],
            [0.0, persp, 1.0 - persp * cy],
        ]
    }

    #[test]
    fn corners_are_found_at_a_rectangle_s_corners_and_nowhere_flat() {
        // A bright rectangle [30, 70) x [24, 60) on a dark ground, a little blurred
        // by the pyramid's gradients only.
        let img = GrayImage::from_fn(96, 96, |x, y| {
            image::Luma([if (30..70).contains(&x) && (24..60).contains(&y) {
                200
            } else {
                40
            }])
        });
        let prm = PlanarParams::default();
        let pyr = pyramid(&FrameCrop::whole(&img), 1, [0.0, 0.0, 96.0, 96.0]);
        let pts = corners(&pyr[0], [0.0, 0.0, 96.0, 96.0], &[], 8, &prm);
        assert!(pts.len() >= 4, "{pts:?}");
        // The four strongest are the rectangle's corners (a pixel's gradient
        // straddles the edge, so within 1.5 px of the corner between pixels).
        let want = [[29.5f32, 23.5], [69.5, 23.5], [29.5, 59.5], [69.5, 59.5]];
        for w in want {
            let near = pts[..4]
                .iter()
                .any(|p| (p[0] - w[0]).abs() <= 1.5 && (p[1] - w[1]).abs() <= 1.5);
            assert!(near, "no corner near {w:?} among {:?}", &pts[..4]);
        }
        // Nothing on the flat inside or outside.
        for p in &pts {
            let on_edge = (p[0] - 29.5).abs() <= 2.0
                || (p[0] - 69.5).abs() <= 2.0
                || (p[1] - 23.5).abs() <= 2.0
                || (p[1] - 59.5).abs() <= 2.0;
            assert!(on_edge, "corner {p:?} on a flat region");
        }
    }

    #[test]
    fn follows_a_growing_plane_and_carries_the_polygon() {
        let (w, h) = (320u32, 240u32);
        let tex = texture(w, h, 7);
        let quad = [
            [140.0, 150.0],
            [150.0, 110.0],
            [170.0, 110.0],
            [180.0, 150.0],
        ];
        let mut tr = PlanarTracker::new(PlanarParams::default());
        tr.init(&warp(&tex, w, h, &IDENTITY), quad).unwrap();
        // 12 frames, each 4 % closer, with a little perspective and drift.
        let step = mul(
            &zoom(1.04, 160.0, 100.0, 2e-5),
            &[[1.0, 0.0, 0.6], [0.0, 1.0, 0.3], [0.0, 0.0, 1.0]],
        );
        let mut total = IDENTITY;
        for _ in 0..12 {
            total = mul(&step, &total);
            let out = tr
                .update(&warp(&tex, w, h, &inverse(&total).unwrap()))
                .unwrap();
            assert!(!out.lost, "lost with {} tracked", out.tracked);
            let got_quad = out.quad.expect("all four corners in front");
            for (got, p) in got_quad.iter().zip(quad.iter()) {
                let want = apply(&total, *p).unwrap();
                let err = ((got[0] - want[0]).powi(2) + (got[1] - want[1]).powi(2)).sqrt();
                assert!(err < 1.0, "corner {p:?}: {got:?} against {want:?}");
            }
        }
    }

    #[test]
    fn near_corners_passing_beneath_the_camera_leave_the_visible_part() {
        let (w, h) = (320u32, 240u32);
        let tex = texture(w, h, 11);
        let quad = [[100.0, 230.0], [150.0, 60.0], [170.0, 60.0], [220.0, 230.0]];
        let mut tr = PlanarTracker::new(PlanarParams::default());
        tr.init(&warp(&tex, w, h, &IDENTITY), quad).unwrap();
        // Zoom on the upper part with a perspective term that sends rows
        // y >= ~205 of the start frame behind the camera, in small steps.
        let target = [
            [1.6, 0.0, -96.0],
            [0.0, 1.6, -60.0],
            [0.0, -0.0049, 0.0049 * 205.0],
        ];
        let mut last = None;
        for k in 1..=10 {
            let t = k as f64 / 10.0;
            let mut m = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] = (1.0 - t) * IDENTITY[i][j] + t * target[i][j];
                }
            }
            let out = tr.update(&warp(&tex, w, h, &inverse(&m).unwrap())).unwrap();
            assert!(!out.lost, "step {k}: lost with {} tracked", out.tracked);
            last = Some((m, out));
        }
        let (m, out) = last.unwrap();
        assert!(out.quad.is_none(), "the near corners are behind the camera");
        // The far corners are still carried exactly.
        for p in [quad[1], quad[2]] {
            let want = apply(&m, p).unwrap();
            assert!(
                out.polygon
                    .iter()
                    .any(|g| (g[0] - want[0]).hypot(g[1] - want[1]) < 1.5),
                "far corner {want:?} missing from {:?}",
                out.polygon
            );
        }
        assert!(out.bbox[3] <= h as f64 && out.bbox[1] >= 0.0);
    }

    #[test]
    fn a_blank_frame_is_a_loss_not_a_panic() {
        let (w, h) = (160u32, 120u32);
        let tex = texture(w, h, 3);
        let quad = [[60.0, 80.0], [70.0, 50.0], [90.0, 50.0], [100.0, 80.0]];
        let mut tr = PlanarTracker::new(PlanarParams::default());
        tr.init(&warp(&tex, w, h, &IDENTITY), quad).unwrap();
        let out = tr
            .update(&GrayImage::from_pixel(w, h, image::Luma([90])))
            .unwrap();
        assert!(out.lost);
        assert_eq!(
            out.bbox,
            [60.0, 50.0, 100.0, 80.0],
            "the previous box is kept"
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        let mut tr = PlanarTracker::new(PlanarParams::default());
        let img = GrayImage::from_pixel(64, 64, image::Luma([100]));
        assert!(matches!(tr.update(&img), Err(TrackError::NotInitialised)));
        // A featureless frame has nothing to track.
        let quad = [[10.0, 50.0], [20.0, 10.0], [40.0, 10.0], [50.0, 50.0]];
        assert!(tr.init(&img, quad).is_err());
        // A self-intersecting polygon.
        let bow = [[10.0, 50.0], [50.0, 10.0], [10.0, 10.0], [50.0, 50.0]];
        let tex = texture(64, 64, 1);
        assert!(tr.init(&warp(&tex, 64, 64, &IDENTITY), bow).is_err());
        let nan = [[f64::NAN, 50.0], [20.0, 10.0], [40.0, 10.0], [50.0, 50.0]];
        assert!(tr.init(&warp(&tex, 64, 64, &IDENTITY), nan).is_err());
    }

    #[test]
    fn a_frame_of_another_size_is_an_error() {
        let tex = texture(96, 96, 2);
        let quad = [[30.0, 60.0], [40.0, 30.0], [60.0, 30.0], [70.0, 60.0]];
        let mut tr = PlanarTracker::new(PlanarParams::default());
        tr.init(&warp(&tex, 96, 96, &IDENTITY), quad).unwrap();
        let small = GrayImage::new(48, 48);
        assert!(matches!(
            tr.update(&small),
            Err(TrackError::FrameSize { .. })
        ));
    }

    #[test]
    fn a_crop_covering_the_next_window_tracks_as_the_whole_frame() {
        let (w, h) = (320u32, 240u32);
        let tex = texture(w, h, 5);
        let quad = [
            [120.0, 150.0],
            [135.0, 110.0],
            [165.0, 110.0],
            [180.0, 150.0],
        ];
        let (mut whole, mut cropped) = (
            PlanarTracker::new(PlanarParams::default()),
            PlanarTracker::new(PlanarParams::default()),
        );
        let first = warp(&tex, w, h, &IDENTITY);
        whole.init(&first, quad).unwrap();
        let win = cropped.start_window(&quad, w, h).unwrap();
        assert!(win[2] - win[0] < w && win[3] - win[1] < h, "{win:?}");
        let part =
            image::imageops::crop_imm(&first, win[0], win[1], win[2] - win[0], win[3] - win[1])
                .to_image();
        let crop = FrameCrop {
            image: &part,
            x: win[0],
            y: win[1],
            frame_w: w,
            frame_h: h,
        };
        cropped.init_crop(&crop, quad).unwrap();
        let step = mul(
            &zoom(1.03, 150.0, 120.0, 0.0),
            &[[1.0, 0.0, 1.5], [0.0, 1.0, -0.5], [0.0, 0.0, 1.0]],
        );
        let mut total = IDENTITY;
        for _ in 0..6 {
            total = mul(&step, &total);
            let frame = warp(&tex, w, h, &inverse(&total).unwrap());
            let a = whole.update(&frame).unwrap();
            let win = cropped.next_window().unwrap();
            let part =
                image::imageops::crop_imm(&frame, win[0], win[1], win[2] - win[0], win[3] - win[1])
                    .to_image();
            let crop = FrameCrop {
                image: &part,
                x: win[0],
                y: win[1],
                frame_w: w,
                frame_h: h,
            };
            let b = cropped.update_crop(&crop).unwrap();
            assert!(!a.lost);
            assert_eq!(a, b, "the crop holds everything the tracker reads");
        }
        // A crop that overflows the frame, or of another frame size, is an error.
        let part = GrayImage::new(40, 40);
        let bad = FrameCrop {
            image: &part,
            x: w - 20,
            y: 0,
            frame_w: w,
            frame_h: h,
        };
        assert!(matches!(
            cropped.update_crop(&bad),
            Err(TrackError::BadCrop(_))
        ));
        let other = FrameCrop {
            frame_w: w / 2,
            x: 0,
            ..bad
        };
        assert!(matches!(
            cropped.update_crop(&other),
            Err(TrackError::FrameSize { .. })
        ));
    }
}
