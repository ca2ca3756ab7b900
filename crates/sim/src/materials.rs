//! Surface detail from real imagery: asphalt, concrete, paint and grass
//! texture cut from the UC Merced runway orthophotos (256 × 256 px at
//! 0.3048 m/px, `../shared/data/ucmerced-runway/`), with a procedural
//! stand-in when the tiles are not there.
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
    /// The UC Merced tiles if found (`$GLIDEPATH_SIM_TEXTURES`, else
    /// `../shared/data/ucmerced-runway` from the working directory or from
    /// the source tree), else procedural.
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

/// The directory `Textures::Auto` uses, if any.
pub fn find_texture_dir() -> Option<PathBuf> {
    let mut cands = Vec::new();
    if let Some(p) = std::env::var_os("GLIDEPATH_SIM_TEXTURES") {
        cands.push(PathBuf::from(p));
    }
    cands.push(PathBuf::from("../shared/data/ucmerced-runway"));
    cands.push(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/ucmerced-runway"));
    cands.into_iter().find(|p| p.join("runway00.png").is_file())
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

    /// The built-in stand-in: band-limited value noise with contrasts and
    /// colours in the range of the real tiles.
    pub fn procedural() -> MaterialBank {
        let mut r = Rng::new(0x7E57, 0x7E);
        let mk = |r: &mut Rng, green: bool| {
            let s = r.next_u64();
            let mut d = vec![0.0; PATCH * PATCH];
            for (k, o) in d.iter_mut().enumerate() {
                let (x, y) = ((k % PATCH) as f32, (k / PATCH) as f32);
                let mut acc = 0.0;
                let mut amp = 1.0;
                let mut f = 1.0 / 10.0;
                for oct in 0..4u64 {
                    acc += amp * (value_noise(s ^ oct, x * f, y * f) - 0.5);
                    amp *= 0.7;
                    f *= 2.0;
                }
                *o = acc;
            }
            let (sigma, mean) = if green {
                (
                    r.range(0.03, 0.06) as f32,
                    [
                        r.range(0.27, 0.36) as f32,
                        r.range(0.36, 0.44) as f32,
                        r.range(0.2, 0.26) as f32,
                    ],
                )
            } else {
                let g = r.range(0.2, 0.55) as f32;
                (r.range(0.012, 0.03) as f32, [g * 0.98, g, g * 1.03])
            };
            Patch::new(d, sigma, mean)
        };
        let paving = (0..24).map(|_| mk(&mut r, false)).collect();
        let green = (0..24).map(|_| mk(&mut r, true)).collect();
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
        // CI has ../shared/data next to the repository
        let Some(dir) = find_texture_dir() else {
            eprintln!("ucmerced-runway not found; skipped");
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
