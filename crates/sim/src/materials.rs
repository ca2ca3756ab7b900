//! Surface detail from real imagery: asphalt, concrete, paint and grass
//! texture cut from the UC Merced runway orthophotos (256 × 256 px at
//! 0.3048 m/px; not part of the repository, opted into with
//! `$GLIDEPATH_SIM_TEXTURES` or an explicit directory), with a procedural
//! stand-in, made to the tiles' statistics, otherwise.
//!
//! From every tile the loader keeps the fine structure only: luminance minus
//! its local mean over about 4 m, in 64 × 64 px windows (19.5 m) that are
//! nearly all grey paving or nearly all vegetation, normalised to unit
//! variance, with the window's real contrast and mean colour kept beside it.
//! The scene lays these patches over the ground with a seeded choice, shift
//! and orientation per 9 m block and blends the four nearest blocks with
//! tent weights (variance-preserving), so the real texture covers any area
//! without visible seams or repeats, while coarse structure (lanes, patches,
//! rubber, fields) stays the scene's own.

use crate::rng::{hash2, mix64, unit, value_noise, Rng};
use crate::scene::Rgb;
use std::path::{Path, PathBuf};

/// Where surface textures come from.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Textures {
    /// The tiles in `$GLIDEPATH_SIM_TEXTURES` when that variable is set
    /// (an error if they cannot be read), else procedural. Nothing is looked
    /// up anywhere else: real textures are opt-in.
    #[default]
    Auto,
    /// The tiles in this directory (an error if it cannot be read).
    Dir(PathBuf),
    /// Built-in procedural texture only.
    Procedural,
}

/// Patch side, tile pixels.
pub(crate) const PATCH: usize = 64;
/// Tile pixel size, metres.
pub(crate) const TILE_PX_M: f32 = 0.3048;
/// Block spacing of the patch layout, metres (at most half the patch side).
const BLOCK_M: f32 = 9.0;

/// One detail patch: zero-mean, unit-variance luminance detail.
#[derive(Debug, Clone)]
pub(crate) struct Patch {
    /// `PATCH × PATCH` values at 0.3048 m.
    full: Vec<f32>,
    /// `PATCH/2` squared, at 0.61 m (box-averaged).
    half: Vec<f32>,
    /// Real standard deviation of the detail, 0–1 luminance scale.
    pub(crate) sigma: f32,
    /// Mean colour of the surface, 0–1.
    pub(crate) mean: Rgb,
}

impl Patch {
    fn new(mut d: Vec<f32>, sigma: f32, mean: Rgb) -> Patch {
        let n = d.len() as f32;
        let m = d.iter().sum::<f32>() / n;
        let sd = (d.iter().map(|v| (v - m) * (v - m)).sum::<f32>() / n)
            .sqrt()
            .max(1e-6);
        for v in d.iter_mut() {
            *v = (*v - m) / sd;
        }
        let h = PATCH / 2;
        let mut half = vec![0.0; h * h];
        for j in 0..h {
            for i in 0..h {
                let at = |a: usize, b: usize| d[(2 * j + b) * PATCH + 2 * i + a];
                half[j * h + i] = 0.25 * (at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1));
            }
        }
        Patch {
            full: d,
            half,
            sigma,
            mean,
        }
    }

    /// Bilinear sample at patch pixel coordinates (`0..PATCH`), at the level for `px` metres.
    #[inline]
    fn sample(&self, u: f32, v: f32, coarse: bool) -> f32 {
        let (data, n, u, v) = if coarse {
            (&self.half, PATCH / 2, u * 0.5, v * 0.5)
        } else {
            (&self.full, PATCH, u, v)
        };
        let m = (n - 1) as f32;
        let u = (u - 0.5).clamp(0.0, m);
        let v = (v - 0.5).clamp(0.0, m);
        let (iu, iv) = (u as usize, v as usize);
        let (au, av) = (u - iu as f32, v - iv as f32);
        let iu1 = (iu + 1).min(n - 1);
        let iv1 = (iv + 1).min(n - 1);
        let a = data[iv * n + iu];
        let b = data[iv * n + iu1];
        let c = data[iv1 * n + iu];
        let d = data[iv1 * n + iu1];
        let top = a + (b - a) * au;
        let bot = c + (d - c) * au;
        top + (bot - top) * av
    }
}

/// The two kinds of surface detail.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Asphalt, concrete, paint.
    Paving,
    /// Grass and other vegetation.
    Green,
}

/// Detail patches and where they came from.
#[derive(Debug, Clone)]
pub struct MaterialBank {
    paving: Vec<Patch>,
    green: Vec<Patch>,
    source: String,
}

/// An error while loading texture tiles.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct TextureError {
    /// The file or directory.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

fn terr(path: &Path, m: impl std::fmt::Display) -> TextureError {
    TextureError {
        path: path.to_path_buf(),
        message: m.to_string(),
    }
}

/// The environment variable that opts into real texture tiles: a directory
/// of orthophoto PNGs (the UC Merced runway class).
pub const TEXTURES_ENV: &str = "GLIDEPATH_SIM_TEXTURES";

/// The directory `Textures::Auto` uses: `$GLIDEPATH_SIM_TEXTURES` if it is
/// set and not empty, else `None` (procedural textures).
pub fn find_texture_dir() -> Option<PathBuf> {
    std::env::var_os(TEXTURES_ENV)
        .filter(|p| !p.is_empty())
        .map(PathBuf::from)
}

impl MaterialBank {
    /// The bank for a texture choice.
    pub fn load(t: &Textures) -> Result<MaterialBank, TextureError> {
        match t {
            Textures::Procedural => Ok(MaterialBank::procedural()),
            Textures::Dir(d) => MaterialBank::from_dir(d),
            Textures::Auto => match find_texture_dir() {
                Some(d) => MaterialBank::from_dir(&d),
                None => Ok(MaterialBank::procedural()),
            },
        }
    }

    /// What the textures come from (for `scenario.json`).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// Number of paving and vegetation patches.
    pub fn counts(&self) -> (usize, usize) {
        (self.paving.len(), self.green.len())
    }

    /// Loads every `*.png` in `dir` (sorted by name) as an orthophoto tile.
    pub fn from_dir(dir: &Path) -> Result<MaterialBank, TextureError> {
        let rd = std::fs::read_dir(dir).map_err(|e| terr(dir, e))?;
        let mut files: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("png"))
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(terr(dir, "no .png tiles"));
        }
        let mut paving = Vec::new();
        let mut green = Vec::new();
        for f in &files {
            let img = image::open(f).map_err(|e| terr(f, e))?.to_rgb8();
            let (w, h) = img.dimensions();
            if (w as usize) < PATCH || (h as usize) < PATCH {
                return Err(terr(
                    f,
                    format!("tile is {w}x{h}, needs at least {PATCH}x{PATCH}"),
                ));
            }
            let (p, g) = patches_of(img.as_raw(), w as usize, h as usize);
            paving.extend(p);
            green.extend(g);
        }
        if paving.is_empty() || green.is_empty() {
            return Err(terr(
                dir,
                format!(
                    "found {} paving and {} vegetation patches in {} tiles; need at least one of each",
                    paving.len(),
                    green.len(),
                    files.len()
                ),
            ));
        }
        Ok(MaterialBank {
            source: format!(
                "{} ({} tiles: {} paving, {} vegetation patches)",
                dir.file_name()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| dir.display().to_string()),
                files.len(),
                paving.len(),
                green.len()
            ),
            paving,
            green,
        })
    }

    /// The built-in stand-in, made like the tiles' patches so that it is a
    /// fair substitute for them: a synthetic surface (aggregate grain, a
    /// slowly varying wear that makes the grain patchy, stains and cracks on
    /// paving, tufts on vegetation) put through the loader's steps (minus
    /// the local mean over about 4 m, clipped at 3 standard deviations),
    /// with contrasts and colours drawn from the ranges of the UC Merced
    /// tiles. Its grain is as fine and as heavy-tailed as theirs
    /// (`procedural_detail_has_the_grain_of_real_tiles`).
    pub fn procedural() -> MaterialBank {
        let mut r = Rng::new(0x7E57, 0x7E);
        let paving = (0..48)
            .map(|_| procedural_patch(&mut r, Kind::Paving))
            .collect();
        let green = (0..48)
            .map(|_| procedural_patch(&mut r, Kind::Green))
            .collect();
        MaterialBank {
            paving,
            green,
            source: "procedural".into(),
        }
    }

    pub(crate) fn patches(&self, k: Kind) -> &[Patch] {
        match k {
            Kind::Paving => &self.paving,
            Kind::Green => &self.green,
        }
    }

    /// A seeded pick of one patch of a kind, `lum` in `[0, 1]` choosing from
    /// dark (0) to light (1) surfaces.
    pub(crate) fn pick(&self, k: Kind, seed: u64, lum: f32) -> &Patch {
        let ps = self.patches(k);
        let mut idx: Vec<usize> = (0..ps.len()).collect();
        let l = |p: &Patch| p.mean[0] + p.mean[1] + p.mean[2];
        idx.sort_by(|a, b| l(&ps[*a]).total_cmp(&l(&ps[*b])));
        // a window of a quarter of the bank around the requested lightness
        let n = idx.len();
        let q = (n / 4).max(1);
        let centre = ((lum.clamp(0.0, 1.0) * (n - 1) as f32) as usize).min(n - 1);
        let lo = centre.saturating_sub(q / 2).min(n - q);
        let j = lo + (mix64(seed) % q as u64) as usize;
        &ps[idx[j.min(n - 1)]]
    }

    /// Unit-variance detail of a kind at ground point `(x, y)`, filtered for
    /// a texel of `px` metres (0 once the texel is coarser than the detail).
    /// `seed` decides which patches go where; `subset` limits the choice to
    /// a seeded fraction of the bank (so that two worlds differ).
    #[inline]
    pub(crate) fn detail(&self, k: Kind, seed: u64, x: f32, y: f32, px: f32) -> f32 {
        if px >= 1.25 {
            return 0.0;
        }
        let ps = self.patches(k);
        let coarse = px >= 0.45;
        let gx = x / BLOCK_M;
        let gy = y / BLOCK_M;
        let ix = gx.floor();
        let iy = gy.floor();
        let (tx, ty) = (gx - ix, gy - iy);
        let mut acc = 0.0;
        let mut w2 = 0.0;
        for (di, wx) in [(0i64, 1.0 - tx), (1, tx)] {
            for (dj, wy) in [(0i64, 1.0 - ty), (1, ty)] {
                let w = wx * wy;
                if w <= 0.0 {
                    continue;
                }
                let bi = ix as i64 + di;
                let bj = iy as i64 + dj;
                let h = hash2(seed, bi, bj);
                let p = &ps[(h % ps.len() as u64) as usize];
                // block-local coordinates, shifted a little, turned/flipped
                let jx = (unit(mix64(h ^ 1)) - 0.5) * 1.4;
                let jy = (unit(mix64(h ^ 2)) - 0.5) * 1.4;
                let lx = (x - bi as f32 * BLOCK_M + jx) / TILE_PX_M;
                let ly = (y - bj as f32 * BLOCK_M + jy) / TILE_PX_M;
                let o = (h >> 61) as u32;
                let (mut a, mut b) = if o & 1 == 0 { (lx, ly) } else { (ly, lx) };
                if o & 2 != 0 {
                    a = -a;
                }
                if o & 4 != 0 {
                    b = -b;
                }
                let c = PATCH as f32 / 2.0;
                acc += w * p.sample(a + c, b + c, coarse);
                w2 += w * w;
            }
        }
        let v = acc / w2.sqrt().max(1e-6);
        // the coarse level has lost part of the variance; taper towards the cut-off
        if coarse {
            v * (1.0 - (px - 0.45) / 0.8).clamp(0.0, 1.0)
        } else {
            v
        }
    }
}

/// One procedural detail patch of a kind (see [`MaterialBank::procedural`]).
fn procedural_patch(r: &mut Rng, kind: Kind) -> Patch {
    let green = kind == Kind::Green;
    let s = r.next_u64();
    let n = PATCH * PATCH;
    // grain: white noise (single aggregate stones, blades) over two octaves
    // of value noise, weights as in the tiles' autocorrelation
    let (w_white, w_fine, w_mid, f_fine, f_mid) = if green {
        (0.2, 0.45, 1.3, 1.0 / 2.5, 1.0 / 11.0)
    } else {
        (0.4, 0.7, 0.4, 1.0 / 2.0, 1.0 / 5.0)
    };
    let wear_amp = if green { 1.0 } else { 2.4 };
    let mut d = vec![0.0f32; n];
    for (k, o) in d.iter_mut().enumerate() {
        let (i, j) = ((k % PATCH) as i64, (k / PATCH) as i64);
        let (x, y) = (i as f32, j as f32);
        let white = unit(hash2(s, i, j)) - 0.5;
        let fine = value_noise(s ^ 1, x * f_fine, y * f_fine) - 0.5;
        let mid = value_noise(s ^ 2, x * f_mid + 17.0, y * f_mid) - 0.5;
        // the wear: where the grain is strong and where it is smooth
        let wear = value_noise(s ^ 3, x / 18.0 + 5.0, y / 18.0) - 0.5;
        *o = (w_white * white + w_fine * fine + w_mid * mid) * (wear_amp * wear * 2.0).exp();
    }
    let rms = (d.iter().map(|v| v * v).sum::<f32>() / n as f32).sqrt();
    // sparse marks: dark stains and light stones (paving), tufts and bare
    // spots (vegetation), a few pixels across, far out in the tails
    let spots = 3 + r.below(if green { 10 } else { 12 }) as usize;
    for _ in 0..spots {
        let (cx, cy) = (
            r.range(0.0, PATCH as f64) as f32,
            r.range(0.0, PATCH as f64) as f32,
        );
        let rad = r.range(0.6, if green { 2.2 } else { 1.8 }) as f32;
        let sign = if r.chance(if green { 0.5 } else { 0.7 }) {
            -1.0
        } else {
            1.0
        };
        let amp = sign * rms * r.range(2.5, 5.0) as f32;
        stamp(&mut d, cx, cy, rad, amp);
    }
    // cracks and joints in paving: a wandering line of dark pixels
    if !green && r.chance(0.6) {
        let (mut x, mut y) = (
            r.range(0.0, PATCH as f64) as f32,
            r.range(0.0, PATCH as f64) as f32,
        );
        let mut a = r.range(0.0, std::f64::consts::TAU) as f32;
        let amp = -rms * r.range(2.0, 4.0) as f32;
        for _ in 0..(20 + r.below(50)) {
            stamp(&mut d, x, y, 0.55, amp);
            a += r.range(-0.35, 0.35) as f32;
            x += a.cos();
            y += a.sin();
        }
    }
    // the loader's steps: minus the local mean over 13 × 13 px, robust clip
    let mut hp = vec![0.0f32; n];
    const RAD: usize = 6;
    for j in 0..PATCH {
        for i in 0..PATCH {
            let (i0, j0) = (i.saturating_sub(RAD), j.saturating_sub(RAD));
            let (i1, j1) = ((i + RAD + 1).min(PATCH), (j + RAD + 1).min(PATCH));
            let mut acc = 0.0;
            for jj in j0..j1 {
                acc += d[jj * PATCH + i0..jj * PATCH + i1].iter().sum::<f32>();
            }
            hp[j * PATCH + i] = d[j * PATCH + i] - acc / ((i1 - i0) * (j1 - j0)) as f32;
        }
    }
    let sd = (hp.iter().map(|v| v * v).sum::<f32>() / n as f32).sqrt();
    for v in hp.iter_mut() {
        *v = v.clamp(-3.0 * sd, 3.0 * sd);
    }
    // contrast and colour in the ranges of the tiles' patches
    let (sigma, mean) = if green {
        let l = r.range(0.29, 0.45) as f32;
        let tint = [
            r.range(0.8, 1.05) as f32,
            r.range(1.05, 1.25) as f32,
            r.range(0.85, 0.95) as f32,
        ];
        let t = (tint[0] + tint[1] + tint[2]) / 3.0;
        (
            r.range(0.018, 0.06) as f32,
            [l * tint[0] / t, l * tint[1] / t, l * tint[2] / t],
        )
    } else {
        let l = r.range(0.17, 0.68) as f32;
        let tint = [
            r.range(0.92, 1.07) as f32,
            r.range(0.96, 1.0) as f32,
            r.range(0.94, 1.12) as f32,
        ];
        let t = (tint[0] + tint[1] + tint[2]) / 3.0;
        (
            0.008 + l * r.range(0.045, 0.085) as f32,
            [l * tint[0] / t, l * tint[1] / t, l * tint[2] / t],
        )
    };
    Patch::new(hp, sigma, mean)
}

/// Adds a round mark of radius `rad` px and height `amp` at `(cx, cy)`.
fn stamp(d: &mut [f32], cx: f32, cy: f32, rad: f32, amp: f32) {
    let r2 = (2.0 * rad).ceil() as i64;
    let (ci, cj) = (cx.floor() as i64, cy.floor() as i64);
    for j in (cj - r2).max(0)..=(cj + r2).min(PATCH as i64 - 1) {
        for i in (ci - r2).max(0)..=(ci + r2).min(PATCH as i64 - 1) {
            let (dx, dy) = (i as f32 + 0.5 - cx, j as f32 + 0.5 - cy);
            let w = (-(dx * dx + dy * dy) / (2.0 * rad * rad)).exp();
            d[j as usize * PATCH + i as usize] += amp * w;
        }
    }
}

/// Paving and vegetation patches of one tile (RGB bytes, `w × h`).
fn patches_of(rgb: &[u8], w: usize, h: usize) -> (Vec<Patch>, Vec<Patch>) {
    let n = w * h;
    let mut lum = vec![0.0f32; n];
    let mut class = vec![0u8; n]; // 1 paving, 2 vegetation
    for k in 0..n {
        let (r, g, b) = (
            rgb[3 * k] as f32,
            rgb[3 * k + 1] as f32,
            rgb[3 * k + 2] as f32,
        );
        lum[k] = 0.299 * r + 0.587 * g + 0.114 * b;
        let s = r.max(g).max(b) - r.min(g).min(b);
        // greenish and not grey: vegetation (dull grass included); else grey: paving
        if g >= r - 4.0 && g > b + 4.0 && s >= 10.0 && lum[k] < 170.0 {
            class[k] = 2;
        } else if s < 26.0 && lum[k] > 30.0 && lum[k] < 200.0 {
            class[k] = 1;
        }
    }
    // local mean over 13 × 13 px (about 4 m) from an integral image
    let mut sat = vec![0.0f64; (w + 1) * (h + 1)];
    for j in 0..h {
        let mut row = 0.0f64;
        for i in 0..w {
            row += lum[j * w + i] as f64;
            sat[(j + 1) * (w + 1) + i + 1] = sat[j * (w + 1) + i + 1] + row;
        }
    }
    const RAD: usize = 6;
    let local = |i: usize, j: usize| -> f32 {
        let (i0, j0) = (i.saturating_sub(RAD), j.saturating_sub(RAD));
        let (i1, j1) = ((i + RAD + 1).min(w), (j + RAD + 1).min(h));
        let s = sat[j1 * (w + 1) + i1] - sat[j0 * (w + 1) + i1] - sat[j1 * (w + 1) + i0]
            + sat[j0 * (w + 1) + i0];
        (s / ((i1 - i0) * (j1 - j0)) as f64) as f32
    };
    let mut paving = Vec::new();
    let mut green = Vec::new();
    const STRIDE: usize = 32;
    const MAX_PER_TILE: usize = 8;
    let mut j0 = 0;
    while j0 + PATCH <= h {
        let mut i0 = 0;
        while i0 + PATCH <= w {
            let mut count = [0usize; 3];
            for j in j0..j0 + PATCH {
                for i in i0..i0 + PATCH {
                    count[class[j * w + i] as usize] += 1;
                }
            }
            let all = (PATCH * PATCH) as f32;
            let kind = if count[1] as f32 >= 0.93 * all && paving.len() < MAX_PER_TILE {
                Some(1u8)
            } else if count[2] as f32 >= 0.9 * all && green.len() < MAX_PER_TILE {
                Some(2u8)
            } else {
                None
            };
            if let Some(c) = kind {
                let mut d = vec![0.0f32; PATCH * PATCH];
                let mut mean = [0.0f64; 3];
                let mut m = 0usize;
                for j in 0..PATCH {
                    for i in 0..PATCH {
                        let k = (j0 + j) * w + i0 + i;
                        if class[k] == c {
                            d[j * PATCH + i] = lum[k] - local(i0 + i, j0 + j);
                            for (q, mq) in mean.iter_mut().enumerate() {
                                *mq += rgb[3 * k + q] as f64;
                            }
                            m += 1;
                        }
                    }
                }
                // robust clip: paint edges and stray objects must not dominate
                let sd = (d.iter().map(|v| v * v).sum::<f32>() / d.len() as f32).sqrt();
                for v in d.iter_mut() {
                    *v = v.clamp(-3.0 * sd, 3.0 * sd);
                }
                let sd = (d.iter().map(|v| v * v).sum::<f32>() / d.len() as f32).sqrt();
                let mean = [
                    (mean[0] / m as f64 / 255.0) as f32,
                    (mean[1] / m as f64 / 255.0) as f32,
                    (mean[2] / m as f64 / 255.0) as f32,
                ];
                if sd > 0.5 {
                    let p = Patch::new(d, sd / 255.0, mean);
                    if c == 1 {
                        paving.push(p);
                    } else {
                        green.push(p);
                    }
                }
            }
            i0 += STRIDE;
        }
        j0 += STRIDE;
    }
    (paving, green)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stats(v: &[f32]) -> (f32, f32) {
        let n = v.len() as f32;
        let m = v.iter().sum::<f32>() / n;
        let s = (v.iter().map(|x| (x - m) * (x - m)).sum::<f32>() / n).sqrt();
        (m, s)
    }

    #[test]
    fn procedural_bank_gives_seamless_unit_variance_detail() {
        let b = MaterialBank::procedural();
        assert_eq!(b.source(), "procedural");
        let mut v = Vec::new();
        for j in 0..200 {
            for i in 0..200 {
                v.push(b.detail(Kind::Paving, 5, i as f32 * 0.25, j as f32 * 0.25, 0.125));
            }
        }
        let (m, s) = stats(&v);
        assert!(m.abs() < 0.2 && (s - 1.0).abs() < 0.35, "mean {m} sd {s}");
        // continuous across a block border (x = 9 m)
        let a = b.detail(Kind::Paving, 5, 8.999, 3.3, 0.125);
        let c = b.detail(Kind::Paving, 5, 9.001, 3.3, 0.125);
        assert!((a - c).abs() < 0.05, "{a} {c}");
        // filtered away when the texel is coarser than the detail
        assert_eq!(b.detail(Kind::Green, 5, 1.0, 2.0, 4.0), 0.0);
        // another seed lays the patches out differently
        let d = b.detail(Kind::Paving, 6, 20.0, 20.0, 0.125);
        let e = b.detail(Kind::Paving, 5, 20.0, 20.0, 0.125);
        assert_ne!(d, e);
    }

    /// Mean over a bank's patches of a kind: lag-1 autocorrelation along rows,
    /// kurtosis, and the median contrast.
    fn grain(b: &MaterialBank, k: Kind) -> (f32, f32, f32) {
        let ps = b.patches(k);
        let (mut ac, mut kurt) = (0.0, 0.0);
        for p in ps {
            let mut s = 0.0;
            for j in 0..PATCH {
                for i in 0..PATCH - 1 {
                    s += p.full[j * PATCH + i] * p.full[j * PATCH + i + 1];
                }
            }
            ac += s / (PATCH * (PATCH - 1)) as f32;
            kurt += p.full.iter().map(|v| v.powi(4)).sum::<f32>() / p.full.len() as f32;
        }
        let mut sig: Vec<f32> = ps.iter().map(|p| p.sigma).collect();
        sig.sort_by(f32::total_cmp);
        let n = ps.len() as f32;
        (ac / n, kurt / n, sig[sig.len() / 2])
    }

    #[test]
    fn procedural_detail_has_the_grain_of_real_tiles() {
        // Measured on the 100 UC Merced runway tiles (2026-12-21): paving
        // lag-1 autocorrelation 0.46, kurtosis 7.0, median sigma 0.035;
        // vegetation 0.72, 4.3, 0.040. The earlier value-noise bank had 0.90
        // and 2.8 for both: blobs several pixels across and no fine grain.
        let b = MaterialBank::procedural();
        let (ac, kurt, sig) = grain(&b, Kind::Paving);
        assert!((0.35..0.6).contains(&ac), "paving autocorrelation {ac}");
        assert!(kurt > 5.0, "paving kurtosis {kurt}");
        assert!((0.025..0.045).contains(&sig), "paving sigma {sig}");
        let (ac, kurt, sig) = grain(&b, Kind::Green);
        assert!((0.6..0.85).contains(&ac), "vegetation autocorrelation {ac}");
        assert!(kurt > 3.5, "vegetation kurtosis {kurt}");
        assert!((0.025..0.05).contains(&sig), "vegetation sigma {sig}");
        // against the tiles themselves when they are at hand
        let Some(dir) = glidepath_testkit::data_dir("ucmerced-runway") else {
            return;
        };
        let real = MaterialBank::from_dir(&dir).unwrap();
        for k in [Kind::Paving, Kind::Green] {
            let (a, b) = (grain(&b, k), grain(&real, k));
            assert!(
                (a.0 - b.0).abs() < 0.12,
                "{k:?}: autocorrelation {a:?} vs {b:?}"
            );
            assert!((a.2 / b.2 - 1.0).abs() < 0.3, "{k:?}: sigma {a:?} vs {b:?}");
        }
    }

    #[test]
    fn tiles_split_into_paving_and_vegetation_patches() {
        // a synthetic 128×128 tile: left half grey asphalt with grain, right half green grass
        let (w, h) = (128usize, 128usize);
        let mut rgb = vec![0u8; w * h * 3];
        for j in 0..h {
            for i in 0..w {
                let n = (mix64((j * w + i) as u64) % 21) as i32 - 10;
                let px = if i < 64 {
                    [90 + n, 90 + n, 92 + n]
                } else {
                    [70 + n, 110 + n, 50 + n]
                };
                for q in 0..3 {
                    rgb[3 * (j * w + i) + q] = px[q].clamp(0, 255) as u8;
                }
            }
        }
        let (p, g) = patches_of(&rgb, w, h);
        assert!(!p.is_empty() && !g.is_empty(), "{} {}", p.len(), g.len());
        assert!(
            (p[0].mean[0] - 90.0 / 255.0).abs() < 0.02,
            "{:?}",
            p[0].mean
        );
        assert!(g[0].mean[1] > g[0].mean[0] + 0.1);
        let (m, s) = stats(&p[0].full);
        assert!(m.abs() < 1e-3 && (s - 1.0).abs() < 1e-3);
        // grain of ±10 levels: sigma about 6 levels
        assert!(
            p[0].sigma > 3.0 / 255.0 && p[0].sigma < 9.0 / 255.0,
            "{}",
            p[0].sigma
        );
    }

    #[test]
    fn a_missing_or_empty_directory_is_a_clear_error() {
        let d = std::env::temp_dir().join(format!("gp-tex-none-{}", std::process::id()));
        let e = MaterialBank::from_dir(&d).unwrap_err();
        assert!(e.to_string().contains("gp-tex-none"), "{e}");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("bad.png"), b"not a png").unwrap();
        let e = MaterialBank::from_dir(&d).unwrap_err();
        assert!(e.to_string().contains("bad.png"), "{e}");
        std::fs::remove_dir_all(&d).ok();
    }

    #[test]
    fn the_real_tiles_load_when_present() {
        // opt-in: $GLIDEPATH_DATA/ucmerced-runway (CI sets GLIDEPATH_DATA)
        let Some(dir) = glidepath_testkit::data_dir("ucmerced-runway") else {
            return;
        };
        let b = MaterialBank::from_dir(&dir).unwrap();
        let (p, g) = b.counts();
        assert!(p >= 50 && g >= 20, "{p} paving, {g} vegetation patches");
        // real asphalt/concrete: grey, contrast of a few grey levels
        for q in b.patches(Kind::Paving) {
            let s =
                q.mean[0].max(q.mean[1]).max(q.mean[2]) - q.mean[0].min(q.mean[1]).min(q.mean[2]);
            assert!(s < 0.1, "{:?}", q.mean);
            assert!(q.sigma > 0.002 && q.sigma < 0.12, "{}", q.sigma);
        }
    }
}
