//! The renderer: exact ray–ground intersection per pixel, anisotropic
//! mip-mapped texture filtering, sky, aerial perspective, weather and sensor effects.

use crate::camera::{Pose, View};
use crate::rng::{mix64, unit};
use crate::scene::{Rgb, Scene, SceneStyle};
use glidepath_io::Camera;
use image::RgbImage;
use rayon::prelude::*;

/// Weather and light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Weather {
    /// Clear day.
    Clear,
    /// Haze: visibility about 2 km.
    Haze,
    /// Fog: visibility about 900 m.
    Fog,
    /// Rain: streaks, contrast loss, blur, visibility about 4 km.
    Rain,
    /// Dusk: low light, noise, long exposure, runway lights.
    Dusk,
    /// Night: very low light, runway lights dominate.
    Night,
}

impl Weather {
    /// Every weather.
    pub const ALL: [Weather; 6] = [
        Weather::Clear,
        Weather::Haze,
        Weather::Fog,
        Weather::Rain,
        Weather::Dusk,
        Weather::Night,
    ];

    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Weather::Clear => "clear",
            Weather::Haze => "haze",
            Weather::Fog => "fog",
            Weather::Rain => "rain",
            Weather::Dusk => "dusk",
            Weather::Night => "night",
        }
    }

    /// Parses a name.
    pub fn parse(s: &str) -> Option<Weather> {
        let s = s.to_ascii_lowercase();
        Weather::ALL.into_iter().find(|w| w.name() == s)
    }

    /// The rendering parameters of this weather.
    pub fn params(self) -> WeatherParams {
        let c = |r: f32, g: f32, b: f32| [r * 255.0, g * 255.0, b * 255.0];
        let base = WeatherParams {
            visibility_m: 35_000.0,
            haze: c(0.74, 0.8, 0.88),
            zenith: c(0.33, 0.5, 0.78),
            horizon: c(0.74, 0.8, 0.88),
            light: [1.0, 1.0, 1.0],
            clouds: 0.35,
            noise: 1.5,
            exposure_s: 1.0 / 1000.0,
            rain: false,
            lights: false,
            contrast_loss: 0.0,
            jpeg_quality: 90,
            vignette: 0.25,
        };
        match self {
            Weather::Clear => base,
            Weather::Haze => WeatherParams {
                visibility_m: 2200.0,
                haze: c(0.72, 0.73, 0.74),
                zenith: c(0.6, 0.65, 0.72),
                horizon: c(0.72, 0.73, 0.74),
                clouds: 0.0,
                noise: 2.0,
                jpeg_quality: 88,
                ..base
            },
            Weather::Fog => WeatherParams {
                visibility_m: 900.0,
                haze: c(0.7, 0.71, 0.72),
                zenith: c(0.72, 0.73, 0.75),
                horizon: c(0.7, 0.71, 0.72),
                clouds: 0.0,
                noise: 2.0,
                jpeg_quality: 88,
                ..base
            },
            Weather::Rain => WeatherParams {
                visibility_m: 4000.0,
                haze: c(0.5, 0.52, 0.55),
                zenith: c(0.4, 0.42, 0.46),
                horizon: c(0.52, 0.54, 0.57),
                light: [0.7, 0.7, 0.72],
                clouds: 0.5,
                noise: 3.0,
                exposure_s: 1.0 / 125.0,
                rain: true,
                contrast_loss: 0.2,
                jpeg_quality: 80,
                ..base
            },
            Weather::Dusk => WeatherParams {
                visibility_m: 12_000.0,
                haze: c(0.3, 0.25, 0.28),
                zenith: c(0.08, 0.1, 0.25),
                horizon: c(0.62, 0.38, 0.25),
                light: [0.3, 0.25, 0.22],
                clouds: 0.3,
                noise: 5.0,
                exposure_s: 1.0 / 30.0,
                lights: true,
                jpeg_quality: 82,
                vignette: 0.35,
                ..base
            },
            Weather::Night => WeatherParams {
                visibility_m: 10_000.0,
                haze: c(0.05, 0.05, 0.07),
                zenith: c(0.01, 0.015, 0.04),
                horizon: c(0.07, 0.07, 0.1),
                light: [0.06, 0.06, 0.075],
                clouds: 0.0,
                noise: 6.0,
                exposure_s: 1.0 / 25.0,
                lights: true,
                jpeg_quality: 82,
                vignette: 0.35,
                ..base
            },
        }
    }
}

/// Numbers behind a [`Weather`] (colours on a 0–255 scale).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeatherParams {
    /// Meteorological visibility, metres (extinction 3.912 / visibility).
    pub visibility_m: f32,
    /// Colour the ground fades to with distance.
    pub haze: Rgb,
    /// Sky colour overhead.
    pub zenith: Rgb,
    /// Sky colour at the horizon.
    pub horizon: Rgb,
    /// Illumination multiplier per channel.
    pub light: Rgb,
    /// Cloud cover strength in `[0, 1]`.
    pub clouds: f32,
    /// Sensor noise standard deviation, 0–255 scale.
    pub noise: f32,
    /// Exposure time, seconds (motion blur).
    pub exposure_s: f64,
    /// Rain streaks and blur.
    pub rain: bool,
    /// Runway and approach lights on.
    pub lights: bool,
    /// Fraction of contrast lost to the mean.
    pub contrast_loss: f32,
    /// JPEG quality of written frames.
    pub jpeg_quality: u8,
    /// Vignetting strength at the corners.
    pub vignette: f32,
}

/// A point light on the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Position, runway frame.
    pub pos: [f64; 3],
    /// Colour, 0–1.
    pub colour: Rgb,
    /// Brightness, 1 = a runway edge light.
    pub intensity: f32,
    /// PAPI unit: shows white above this elevation angle (degrees), red below.
    pub papi_deg: Option<f64>,
}

/// What to render in one frame.
#[derive(Debug, Clone, Copy)]
pub struct FrameSpec<'a> {
    /// The camera model.
    pub camera: &'a Camera,
    /// Camera mount pitch (down), degrees.
    pub mount_deg: f64,
    /// Pose at mid-exposure.
    pub pose: Pose,
    /// Pose at the start of the exposure (for motion blur), if any.
    pub pose_open: Option<Pose>,
    /// Weather.
    pub weather: Weather,
    /// Seed for per-frame noise and rain (differs per frame).
    pub noise_seed: u64,
    /// Apply sensor effects (noise, vignetting); off for flat test renders.
    pub sensor: bool,
}

/// Runway, approach and PAPI lights of a scene.
pub fn scene_lights(scene: &Scene) -> Vec<Light> {
    let g = &scene.geom;
    let hw = g.width / 2.0;
    let mut v = Vec::new();
    let len = g.end_x - g.thr_x;
    let n = (len / 60.0).floor() as usize;
    for i in 0..=n {
        let x = g.thr_x + len * i as f64 / n.max(1) as f64;
        let yellow = g.end_x - x < 600.0;
        let col = if yellow {
            [1.0, 0.85, 0.5]
        } else {
            [1.0, 0.95, 0.85]
        };
        for s in [-1.0, 1.0] {
            v.push(Light {
                pos: [x, s * (hw + 1.5), 0.3],
                colour: col,
                intensity: 1.0,
                papi_deg: None,
            });
        }
    }
    let m = (g.width / 3.0).floor() as usize;
    for i in 0..=m {
        let y = -hw + g.width * i as f64 / m.max(1) as f64;
        v.push(Light {
            pos: [g.thr_x - 1.0, y, 0.3],
            colour: [0.3, 1.0, 0.45],
            intensity: 1.3,
            papi_deg: None,
        });
        v.push(Light {
            pos: [g.end_x + 1.0, y, 0.3],
            colour: [1.0, 0.2, 0.15],
            intensity: 1.0,
            papi_deg: None,
        });
    }
    // approach lights: centre-line barrettes every 30 m to 900 m, crossbar at 300 m
    for k in 1..=30 {
        let x = g.thr_x - 30.0 * k as f64;
        for j in -2..=2 {
            v.push(Light {
                pos: [x, j as f64 * 1.0, 0.5],
                colour: [1.0, 0.97, 0.9],
                intensity: 1.6,
                papi_deg: None,
            });
        }
        if k == 10 {
            for j in 3..=15 {
                for s in [-1.0, 1.0] {
                    v.push(Light {
                        pos: [x, s * j as f64 * 1.5, 0.5],
                        colour: [1.0, 0.97, 0.9],
                        intensity: 1.6,
                        papi_deg: None,
                    });
                }
            }
        }
    }
    // PAPI on the left at the landing point
    for (i, a) in [3.5, 3.17, 2.83, 2.5].into_iter().enumerate() {
        v.push(Light {
            pos: [0.0, hw + 15.0 + 9.0 * i as f64, 0.8],
            colour: [1.0, 1.0, 1.0],
            intensity: 2.0,
            papi_deg: Some(a),
        });
    }
    v
}

#[inline]
fn lerp3(a: Rgb, b: Rgb, t: f32) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

/// Ground colour (0–255) seen by one pixel whose centre ray hits `(gx, gy)`,
/// with the footprint axes `gu`, `gv` (metres per pixel step in u and v).
#[inline]
fn ground_sample(scene: &Scene, gx: f32, gy: f32, gu: [f32; 2], gv: [f32; 2]) -> Rgb {
    // extents of the footprint ellipse along world x and y
    let ex = (gu[0] * gu[0] + gv[0] * gv[0]).sqrt();
    let ey = (gu[1] * gu[1] + gv[1] * gv[1]).sqrt();
    let size = ex.min(ey);
    let reach = ex.max(ey);
    let tex = if size < scene.field_tex.texel() && scene.runway_tex.contains(gx, gy, reach) {
        &scene.runway_tex
    } else if size < scene.mid_tex.texel() && scene.field_tex.contains(gx, gy, reach) {
        &scene.field_tex
    } else if size < scene.far_tex.texel() && scene.mid_tex.contains(gx, gy, reach) {
        &scene.mid_tex
    } else if scene.far_tex.contains(gx, gy, 0.0) {
        &scene.far_tex
    } else {
        return [
            scene.far_colour[0] * 255.0,
            scene.far_colour[1] * 255.0,
            scene.far_colour[2] * 255.0,
        ];
    };
    tex.sample(gx, gy, ex, ey)
}

fn sky(p: &WeatherParams, d: [f64; 3], h: f64, clouds: &CloudTex) -> Rgb {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let e = (d[2] / len).max(0.0) as f32;
    let mut c = lerp3(p.horizon, p.zenith, e.sqrt().min(1.0));
    if p.clouds > 0.0 && e > 0.02 {
        let t = (1500.0 - h) / d[2];
        let n = clouds.at((d[0] * t / 900.0) as f32, (d[1] * t / 900.0) as f32);
        let cov = ((n - 0.55) * 4.0).clamp(0.0, 1.0) * p.clouds * ((e - 0.02) / 0.1).min(1.0);
        let white = [
            p.horizon[0].max(200.0 * p.light[0]),
            p.horizon[1].max(200.0 * p.light[1]),
            p.horizon[2].max(205.0 * p.light[2]),
        ];
        c = lerp3(c, white, cov);
    }
    c
}

/// A tileable cloud-cover pattern, 8 × 8 lattice cells over 256 × 256 samples.
pub(crate) struct CloudTex(Vec<f32>);

impl CloudTex {
    const N: usize = 256;
    pub(crate) fn new(seed: u64) -> CloudTex {
        let n = Self::N;
        let mut v = vec![0.0f32; n * n];
        for (j, row) in v.chunks_mut(n).enumerate() {
            for (i, o) in row.iter_mut().enumerate() {
                let mut acc = 0.0;
                for (oct, (cells, amp)) in [(8usize, 0.65f32), (32, 0.35)].into_iter().enumerate() {
                    let x = i as f32 * cells as f32 / n as f32;
                    let y = j as f32 * cells as f32 / n as f32;
                    let (x0, y0) = (x.floor(), y.floor());
                    let (tx, ty) = (x - x0, y - y0);
                    let (tx, ty) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
                    let hv = |a: f32, b: f32| {
                        let a = (a as usize) % cells;
                        let b = (b as usize) % cells;
                        unit(mix64(
                            seed ^ ((oct as u64) << 40) ^ ((a as u64) << 20) ^ b as u64,
                        ))
                    };
                    let top = hv(x0, y0) + (hv(x0 + 1.0, y0) - hv(x0, y0)) * tx;
                    let bot = hv(x0, y0 + 1.0) + (hv(x0 + 1.0, y0 + 1.0) - hv(x0, y0 + 1.0)) * tx;
                    acc += amp * (top + (bot - top) * ty);
                }
                *o = acc;
            }
        }
        CloudTex(v)
    }
    /// Cover at cloud-plane coordinates (one lattice cell = one unit).
    #[inline]
    fn at(&self, x: f32, y: f32) -> f32 {
        let n = Self::N as f32;
        let fx = (x * 32.0).rem_euclid(n);
        let fy = (y * 32.0).rem_euclid(n);
        let ix = (fx as usize).min(Self::N - 1);
        let iy = (fy as usize).min(Self::N - 1);
        let ax = fx - ix as f32;
        let ay = fy - iy as f32;
        let ix1 = (ix + 1) % Self::N;
        let iy1 = (iy + 1) % Self::N;
        let g = |i: usize, j: usize| self.0[j * Self::N + i];
        let top = g(ix, iy) + (g(ix1, iy) - g(ix, iy)) * ax;
        let bot = g(ix, iy1) + (g(ix1, iy1) - g(ix, iy1)) * ax;
        top + (bot - top) * ay
    }
}

/// Renders one frame to a float buffer (0–255 per channel), row-major.
pub fn render_buffer(scene: &Scene, spec: &FrameSpec) -> Vec<Rgb> {
    let cam = spec.camera;
    let (w, h) = (cam.width as usize, cam.height as usize);
    let view = View::new(cam, spec.mount_deg, &spec.pose);
    let p = spec.weather.params();
    let flat = scene.style == SceneStyle::Flat;
    let beta = 3.912 / p.visibility_m;
    let hcam = view.centre[2].max(0.05);
    let a = crate::camera::mat_vec(&view.rot, [1.0 / cam.fx, 0.0, 0.0]);
    let b = crate::camera::mat_vec(&view.rot, [0.0, 1.0 / cam.fy, 0.0]);
    let ext = 0.5 * (a[2].abs() + b[2].abs());
    let (cx0, cy0) = (view.centre[0], view.centre[1]);
    let mut buf = vec![[0.0f32; 3]; w * h];
    buf.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let r0 = view.ray(0.0, j as f64);
        for (i, out) in row.iter_mut().enumerate() {
            let u = i as f64;
            let d = [r0[0] + u * a[0], r0[1] + u * a[1], r0[2] + u * a[2]];
            let dz = d[2];
            if flat {
                *out = if dz < 0.0 {
                    let t = hcam / -dz;
                    let c =
                        scene
                            .layout
                            .ground((cx0 + t * d[0]) as f32, (cy0 + t * d[1]) as f32, 0.0);
                    [c[0] * 255.0, c[1] * 255.0, c[2] * 255.0]
                } else {
                    [0.0; 3]
                };
                continue;
            }
            let cov = ((-dz + ext) / (2.0 * ext)).clamp(0.0, 1.0) as f32;
            let mut col = [0.0f32; 3];
            if cov < 1.0 {
                col = sky(&p, d, hcam, &scene.clouds);
            }
            if cov > 0.0 {
                let g = if dz < -1e-9 {
                    let t = hcam / -dz;
                    let gx = cx0 + t * d[0];
                    let gy = cy0 + t * d[1];
                    let dist = t * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    let k = hcam / (dz * dz);
                    let gu = [
                        (k * (d[0] * a[2] - a[0] * dz)) as f32,
                        (k * (d[1] * a[2] - a[1] * dz)) as f32,
                    ];
                    let gv = [
                        (k * (d[0] * b[2] - b[0] * dz)) as f32,
                        (k * (d[1] * b[2] - b[1] * dz)) as f32,
                    ];
                    let c = ground_sample(scene, gx as f32, gy as f32, gu, gv);
                    let f = (-beta * dist as f32).exp();
                    [
                        c[0] * p.light[0] * f + p.haze[0] * (1.0 - f),
                        c[1] * p.light[1] * f + p.haze[1] * (1.0 - f),
                        c[2] * p.light[2] * f + p.haze[2] * (1.0 - f),
                    ]
                } else {
                    p.haze
                };
                col = lerp3(col, g, cov);
            }
            *out = col;
        }
    });
    if !flat {
        if p.lights {
            draw_lights(scene, &view, &p, &mut buf, w, h);
        }
        if let Some(open) = spec.pose_open {
            motion_blur(
                &view,
                &View::new(cam, spec.mount_deg, &open),
                &mut buf,
                w,
                h,
            );
        }
        if p.rain {
            rain(&mut buf, w, h, &p, spec.noise_seed);
        }
    }
    buf
}

fn draw_lights(scene: &Scene, view: &View, p: &WeatherParams, buf: &mut [Rgb], w: usize, h: usize) {
    let beta = 3.912 / p.visibility_m as f64;
    for l in scene_lights(scene) {
        let Some(px) = view.project(l.pos) else {
            continue;
        };
        let dx = l.pos[0] - view.centre[0];
        let dy = l.pos[1] - view.centre[1];
        let dz = view.centre[2] - l.pos[2];
        let dist = (dx * dx + dy * dy + dz * dz).sqrt().max(1.0);
        let mut colour = l.colour;
        if let Some(a) = l.papi_deg {
            let elev = dz.atan2(dx.hypot(dy)).to_degrees();
            colour = if elev > a {
                [1.0, 1.0, 1.0]
            } else {
                [1.0, 0.15, 0.1]
            };
        }
        let att = (-beta * dist).exp() as f32;
        let peak = 255.0 * (l.intensity * (700.0 / dist as f32)).clamp(0.25, 1.0) * att;
        let sigma = (1.1 * 500.0 / dist as f32).clamp(0.6, 2.5);
        let r = (3.0 * sigma).ceil() as i64;
        let (u0, v0) = (px[0].round() as i64, px[1].round() as i64);
        if u0 < -r || v0 < -r || u0 >= w as i64 + r || v0 >= h as i64 + r {
            continue;
        }
        let inv = 1.0 / (2.0 * sigma * sigma);
        for vv in (v0 - r).max(0)..=(v0 + r).min(h as i64 - 1) {
            for uu in (u0 - r).max(0)..=(u0 + r).min(w as i64 - 1) {
                let ex = uu as f64 - px[0];
                let ey = vv as f64 - px[1];
                let g = (-((ex * ex + ey * ey) as f32) * inv).exp() * peak;
                let o = &mut buf[vv as usize * w + uu as usize];
                for k in 0..3 {
                    o[k] += colour[k] * g;
                }
            }
        }
    }
}

fn motion_blur(view: &View, open: &View, buf: &mut [Rgb], w: usize, h: usize) {
    // image motion of the ground point (or the direction, for the sky) during the exposure
    let flow = |u: f64, v: f64| -> [f64; 2] {
        let d = view.ray(u, v);
        let x = if d[2] < -1e-6 {
            let t = view.centre[2] / -d[2];
            [view.centre[0] + t * d[0], view.centre[1] + t * d[1], 0.0]
        } else {
            [
                view.centre[0] + 1e6 * d[0],
                view.centre[1] + 1e6 * d[1],
                view.centre[2] + 1e6 * d[2],
            ]
        };
        match open.project(x) {
            Some(q) => [(u - q[0]) * 2.0, (v - q[1]) * 2.0],
            None => [0.0, 0.0],
        }
    };
    let mut maxf: f64 = 0.0;
    for j in 0..5 {
        for i in 0..5 {
            let f = flow(
                i as f64 * (w - 1) as f64 / 4.0,
                j as f64 * (h - 1) as f64 / 4.0,
            );
            maxf = maxf.max(f[0].hypot(f[1]));
        }
    }
    if maxf < 0.7 {
        return;
    }
    // the flow is smooth: evaluate it on a 4-pixel grid, use the nearest node
    const S: usize = 4;
    let gw = w / S + 1;
    let gh = h / S + 1;
    // per node: tap count and the step between taps (f32), precomputed once
    let grid: Vec<(u32, [f32; 2])> = (0..gw * gh)
        .into_par_iter()
        .map(|k| {
            let f = flow(((k % gw) * S) as f64, ((k / gw) * S) as f64);
            let len = f[0].hypot(f[1]);
            if len < 0.7 {
                (0, [0.0; 2])
            } else {
                let n = (len.ceil() as usize).clamp(2, 10);
                let st = 1.0 / (n - 1) as f64;
                (n as u32, [(f[0] * st) as f32, (f[1] * st) as f32])
            }
        })
        .collect();
    let src = buf.to_vec();
    // positions in 16.16 fixed point; a tap reads the nearest source pixel
    const ONE: f32 = 65536.0;
    let (wmax, hmax) = ((w - 1) as i32, (h - 1) as i32);
    buf.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let grow = &grid[((j + S / 2) / S).min(gh - 1) * gw..];
        for (i, out) in row.iter_mut().enumerate() {
            let (n, st) = grow[((i + S / 2) / S).min(gw - 1)];
            if n == 0 {
                continue;
            }
            // taps from +f/2 to -f/2 around the pixel
            let half = 0.5 * (n - 1) as f32;
            let mut x = ((i as f32 + st[0] * half + 0.5) * ONE) as i32;
            let mut y = ((j as f32 + st[1] * half + 0.5) * ONE) as i32;
            let (sx, sy) = ((st[0] * ONE) as i32, (st[1] * ONE) as i32);
            let mut acc = [0.0f32; 3];
            for _ in 0..n {
                // floor of the position, clamped to the image (>> floors negatives too)
                let xi = (x >> 16).clamp(0, wmax) as usize;
                let yi = (y >> 16).clamp(0, hmax) as usize;
                let c = src[yi * w + xi];
                acc[0] += c[0];
                acc[1] += c[1];
                acc[2] += c[2];
                x -= sx;
                y -= sy;
            }
            let inv = 1.0 / n as f32;
            *out = [acc[0] * inv, acc[1] * inv, acc[2] * inv];
        }
    });
}

fn rain(buf: &mut [Rgb], w: usize, h: usize, p: &WeatherParams, seed: u64) {
    // contrast loss towards the mean and a 3×3 (1-2-1)² blur; both are
    // linear with weights summing to one, so the loss is applied after the
    // blur, fused into its vertical pass. The blur is separable: a
    // horizontal pass into a scratch buffer, then a vertical one.
    let mean = {
        let rows: Vec<[f64; 3]> = buf
            .par_chunks(w)
            .map(|r| {
                let mut m = [0.0f64; 3];
                for c in r {
                    m[0] += c[0] as f64;
                    m[1] += c[1] as f64;
                    m[2] += c[2] as f64;
                }
                m
            })
            .collect();
        let n = buf.len().max(1) as f64;
        let mut m = [0.0f64; 3];
        for r in rows {
            m[0] += r[0];
            m[1] += r[1];
            m[2] += r[2];
        }
        [(m[0] / n) as f32, (m[1] / n) as f32, (m[2] / n) as f32]
    };
    let k = p.contrast_loss;
    let mut tmp = vec![[0.0f32; 3]; buf.len()];
    tmp.par_chunks_mut(w)
        .zip(buf.par_chunks(w))
        .for_each(|(o, r)| {
            for i in 0..w {
                let a = r[i.saturating_sub(1)];
                let b = r[i];
                let c = r[(i + 1).min(w - 1)];
                o[i] = [
                    0.25 * (a[0] + c[0]) + 0.5 * b[0],
                    0.25 * (a[1] + c[1]) + 0.5 * b[1],
                    0.25 * (a[2] + c[2]) + 0.5 * b[2],
                ];
            }
        });
    let km = [mean[0] * k, mean[1] * k, mean[2] * k];
    let s = 1.0 - k;
    buf.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        let r0 = &tmp[j.saturating_sub(1) * w..][..w];
        let r1 = &tmp[j * w..][..w];
        let r2 = &tmp[(j + 1).min(h - 1) * w..][..w];
        for (i, out) in row.iter_mut().enumerate() {
            let (a, b, c) = (r0[i], r1[i], r2[i]);
            for q in 0..3 {
                out[q] = (0.25 * (a[q] + c[q]) + 0.5 * b[q]) * s + km[q];
            }
        }
    });
    // streaks
    let mut s = mix64(seed ^ 0x5241_494E);
    let mut next = || {
        s = mix64(s);
        unit(s)
    };
    let count = (w * h) / 2500;
    for _ in 0..count {
        let x0 = next() * w as f32;
        let y0 = next() * h as f32;
        let len = 12.0 + 30.0 * next();
        let ang = (12.0 + 8.0 * next()).to_radians();
        let bright = 14.0 + 26.0 * next();
        let (sa, ca) = ang.sin_cos();
        let steps = len as usize;
        for k in 0..steps {
            let x = (x0 + sa * k as f32) as usize;
            let y = (y0 + ca * k as f32) as usize;
            if x < w && y < h {
                let o = &mut buf[y * w + x];
                for c in o.iter_mut() {
                    *c += bright;
                }
            }
        }
    }
}

/// Entries of the sensor-noise table (a power of two).
const NOISE_N: usize = 1 << 16;

/// Sensor noise samples: `(g, ch)` with `g` of unit standard deviation
/// (Irwin–Hall sum of three uniforms) and a chroma share `ch`; built once.
/// Each image row reads a slice starting at a hash of the frame seed and
/// the row, so frames and rows get independent noise at a table lookup per pixel.
fn noise_table() -> &'static [(f32, f32)] {
    static T: std::sync::OnceLock<Vec<(f32, f32)>> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        (0..NOISE_N)
            .map(|k| {
                let hsh = mix64(0x5E45_0A15 ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let g = ((hsh & 0xFFFFF) as f32
                    + ((hsh >> 20) & 0xFFFFF) as f32
                    + ((hsh >> 40) & 0xFFFFF) as f32)
                    / 1_048_576.0
                    - 1.5;
                let ch = (((hsh >> 60) as f32) / 16.0 - 0.5) * 0.6;
                (2.0 * g, ch)
            })
            .collect()
    })
}

/// Sensor: vignetting and noise, then quantisation to 8 bits.
pub fn to_image(
    buf: &[Rgb],
    camera: &Camera,
    weather: Weather,
    seed: u64,
    sensor: bool,
) -> RgbImage {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let p = weather.params();
    let mut img = RgbImage::new(camera.width, camera.height);
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    let table = noise_table();
    // vignetting: 1 - v/2 (dx² + dy²), separable into a row and a column term
    let vx: Vec<f32> = (0..w)
        .map(|i| {
            let dx = (i as f32 - cx) / cx;
            p.vignette * 0.5 * dx * dx
        })
        .collect();
    img.par_chunks_mut(w * 3).enumerate().for_each(|(j, row)| {
        let src = &buf[j * w..(j + 1) * w];
        if !sensor {
            for (o, c) in row.chunks_exact_mut(3).zip(src) {
                for k in 0..3 {
                    o[k] = (c[k].clamp(0.0, 255.0) + 0.5) as u8;
                }
            }
            return;
        }
        let dy = (j as f32 - cy) / cy;
        let vy = 1.0 - p.vignette * 0.5 * dy * dy;
        let off =
            (mix64(seed ^ (j as u64).wrapping_mul(0xD1B5_4A32_D192_ED03)) as usize) & (NOISE_N - 1);
        for (i, (o, c)) in row.chunks_exact_mut(3).zip(src).enumerate() {
            let vig = vy - vx[i];
            let (g, ch) = table[(off + i) & (NOISE_N - 1)];
            let n = g * p.noise;
            let v = [
                c[0] * vig + n * (1.0 + ch),
                c[1] * vig + n,
                c[2] * vig + n * (1.0 - ch),
            ];
            for k in 0..3 {
                o[k] = (v[k].clamp(0.0, 255.0) + 0.5) as u8;
            }
        }
    });
    img
}

/// Renders one finished frame.
pub fn render_frame(scene: &Scene, spec: &FrameSpec) -> RgbImage {
    let buf = render_buffer(scene, spec);
    to_image(
        &buf,
        spec.camera,
        spec.weather,
        spec.noise_seed,
        spec.sensor && scene.style == SceneStyle::Textured,
    )
}
