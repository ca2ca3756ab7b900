//! Rip-mapped ground textures, painted once from the scene's colour function.
//!
//! A rip-map keeps every combination of halvings along the two axes, so a
//! footprint that is long along one world axis (the view direction at a
//! grazing angle) and short along the other is filtered with one bilinear
//! lookup at the right level on each axis: anisotropic filtering at the
//! cost of an isotropic one, for four times the memory.

use crate::scene::Rgb;
use rayon::prelude::*;

struct Level {
    /// Texels along world `y` (memory rows run along `y`).
    w: usize,
    /// Texels along world `x`.
    h: usize,
    /// Packed `0x00BBGGRR`.
    data: Vec<u32>,
}

/// A rip-mapped texture over an axis-aligned ground rectangle. Stored
/// transposed (memory rows run along world `y`), because image rows sweep
/// the ground mostly across the runway axis.
pub(crate) struct MipTexture {
    x0: f32,
    y0: f32,
    x1: f32,
    y1: f32,
    texel: f32,
    /// `levels[lx * ny + ly]`: halved `lx` times along x and `ly` times along y.
    levels: Vec<Level>,
    nx: usize,
    ny: usize,
}

#[inline]
fn pack(c: Rgb) -> u32 {
    let q = |v: f32| (v.clamp(0.0, 1.0) * 255.0 + 0.5) as u32;
    q(c[0]) | (q(c[1]) << 8) | (q(c[2]) << 16)
}

#[inline]
fn unpack(p: u32) -> [f32; 3] {
    [
        (p & 255) as f32,
        ((p >> 8) & 255) as f32,
        ((p >> 16) & 255) as f32,
    ]
}

#[inline]
fn avg2(a: u32, b: u32) -> u32 {
    // per-channel rounded average of two packed texels
    let lo = ((a & 0x00FF_00FF) + (b & 0x00FF_00FF) + 0x0001_0001) >> 1;
    let hi = (((a >> 8) & 0x00FF_00FF) + ((b >> 8) & 0x00FF_00FF) + 0x0001_0001) >> 1;
    (lo & 0x00FF_00FF) | ((hi & 0x00FF_00FF) << 8)
}

fn halve_rows(l: &Level) -> Level {
    let nh = l.h.div_ceil(2);
    let mut data = vec![0u32; l.w * nh];
    data.par_chunks_mut(l.w).enumerate().for_each(|(j, row)| {
        let a = &l.data[2 * j * l.w..(2 * j + 1) * l.w];
        let jb = (2 * j + 1).min(l.h - 1);
        let b = &l.data[jb * l.w..(jb + 1) * l.w];
        for ((o, x), y) in row.iter_mut().zip(a).zip(b) {
            *o = avg2(*x, *y);
        }
    });
    Level {
        w: l.w,
        h: nh,
        data,
    }
}

fn halve_cols(l: &Level) -> Level {
    let nw = l.w.div_ceil(2);
    let mut data = vec![0u32; nw * l.h];
    data.par_chunks_mut(nw).enumerate().for_each(|(j, row)| {
        let src = &l.data[j * l.w..(j + 1) * l.w];
        for (i, o) in row.iter_mut().enumerate() {
            *o = avg2(src[2 * i], src[(2 * i + 1).min(l.w - 1)]);
        }
    });
    Level {
        w: nw,
        h: l.h,
        data,
    }
}

fn levels_for(n: usize) -> usize {
    let mut k = 1;
    let mut m = n;
    while m > 1 {
        m = m.div_ceil(2);
        k += 1;
    }
    k
}

impl MipTexture {
    /// Paints `f(x, y, texel)` at every texel centre of `[x0, x1] × [y0, y1]`
    /// and builds the rip-map down to one texel on each axis.
    pub(crate) fn paint<F>(x0: f32, y0: f32, x1: f32, y1: f32, texel: f32, f: &F) -> MipTexture
    where
        F: Fn(f32, f32, f32) -> Rgb + Sync,
    {
        let w = (((y1 - y0) / texel).ceil() as usize).max(1);
        let h = (((x1 - x0) / texel).ceil() as usize).max(1);
        let mut data = vec![0u32; w * h];
        data.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
            let x = x0 + (j as f32 + 0.5) * texel;
            for (i, px) in row.iter_mut().enumerate() {
                let y = y0 + (i as f32 + 0.5) * texel;
                *px = pack(f(x, y, texel));
            }
        });
        let nx = levels_for(h);
        let ny = levels_for(w);
        let mut levels: Vec<Level> = Vec::with_capacity(nx * ny);
        let mut base = Some(Level { w, h, data });
        for lx in 0..nx {
            let first = match base.take() {
                Some(b) => b,
                None => halve_rows(&levels[(lx - 1) * ny]),
            };
            levels.push(first);
            for ly in 1..ny {
                let next = halve_cols(&levels[lx * ny + ly - 1]);
                levels.push(next);
            }
        }
        MipTexture {
            x0,
            y0,
            x1: x0 + h as f32 * texel,
            y1: y0 + w as f32 * texel,
            texel,
            levels,
            nx,
            ny,
        }
    }

    /// Whether `(x, y)` lies inside, `margin` metres from the border.
    #[inline]
    pub(crate) fn contains(&self, x: f32, y: f32, margin: f32) -> bool {
        x >= self.x0 + margin
            && x <= self.x1 - margin
            && y >= self.y0 + margin
            && y <= self.y1 - margin
    }

    /// Level-0 texel size, metres.
    #[inline]
    pub(crate) fn texel(&self) -> f32 {
        self.texel
    }

    /// Average colour of the whole texture.
    pub(crate) fn mean(&self) -> Rgb {
        match self.levels.last() {
            Some(l) => {
                let c = unpack(l.data[0]);
                [c[0] / 255.0, c[1] / 255.0, c[2] / 255.0]
            }
            None => [0.0; 3],
        }
    }

    /// Level index on one axis for a footprint of `size` metres.
    #[inline]
    fn level_for(&self, size: f32, n: usize) -> usize {
        let r = size / self.texel;
        if r <= 1.0 {
            0
        } else {
            // ceil(log2(r / sqrt 2)) from the float's exponent and mantissa
            let b = (r * std::f32::consts::FRAC_1_SQRT_2).to_bits();
            let e = ((b >> 23) & 0xFF) as i32 - 127;
            let l = if b & 0x7F_FFFF != 0 { e + 1 } else { e };
            (l.max(0) as usize).min(n - 1)
        }
    }

    /// Bilinear sample at `(x, y)` filtered over a footprint `ex` by `ey`
    /// metres (along world x and y), as `0..=255` floats.
    #[inline]
    pub(crate) fn sample(&self, x: f32, y: f32, ex: f32, ey: f32) -> [f32; 3] {
        let lx = self.level_for(ex, self.nx);
        let ly = self.level_for(ey, self.ny);
        let l = &self.levels[lx * self.ny + ly];
        let tx = self.texel * (1u32 << lx.min(31)) as f32;
        let ty = self.texel * (1u32 << ly.min(31)) as f32;
        let fu = ((y - self.y0) / ty - 0.5).clamp(0.0, (l.w - 1) as f32);
        let fv = ((x - self.x0) / tx - 0.5).clamp(0.0, (l.h - 1) as f32);
        let iu = fu as usize;
        let iv = fv as usize;
        let au = fu - iu as f32;
        let av = fv - iv as f32;
        let iu1 = (iu + 1).min(l.w - 1);
        let iv1 = (iv + 1).min(l.h - 1);
        let r0 = iv * l.w;
        let r1 = iv1 * l.w;
        let a = unpack(l.data[r0 + iu]);
        let b = unpack(l.data[r0 + iu1]);
        let c = unpack(l.data[r1 + iu]);
        let d = unpack(l.data[r1 + iu1]);
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            let top = a[k] + (b[k] - a[k]) * au;
            let bot = c[k] + (d[k] - c[k]) * au;
            out[k] = top + (bot - top) * av;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ripmap_levels_average_the_base() {
        // a checkerboard of 1 m cells: any level coarser than 2 m on either axis is grey
        let f = |x: f32, y: f32, _t: f32| {
            let c = ((x.floor() as i64 + y.floor() as i64) & 1) as f32;
            [c, c, c]
        };
        let t = MipTexture::paint(0.0, 0.0, 64.0, 32.0, 1.0, &f);
        let sharp = t.sample(10.5, 10.5, 0.5, 0.5);
        assert!(sharp[0] < 1.0 || sharp[0] > 254.0);
        let aniso = t.sample(10.5, 10.5, 8.0, 0.5);
        assert!((aniso[0] - 127.5).abs() < 2.0, "{aniso:?}");
        let aniso_y = t.sample(10.5, 10.5, 0.5, 8.0);
        assert!((aniso_y[0] - 127.5).abs() < 2.0, "{aniso_y:?}");
        let m = t.mean();
        assert!((m[0] - 0.5).abs() < 0.01);
    }
}
