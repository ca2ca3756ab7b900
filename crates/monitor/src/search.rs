//! The runway found by its picture when SIFT finds too few matches.
//!
//! A runway a few dozen pixels across, far out or in haze, often gives a
//! frame only one to three SIFT matches with any reference: too few for any
//! fit. Its picture is still there. Each reference's runway, with half its
//! size of surroundings on every side, is correlated with the whole frame at
//! several scales, and a placement that correlates far better than anything
//! else places the runway.
//!
//! The correlation is the one the weak-pose check uses (see
//! [`crate::verify`]): band-passed images, so that haze (which scales contrast
//! and adds light) and the brightness gradients of sky and ground do not
//! count, and a normalised correlation over the template's textured pixels
//! only. Pixels of a reference that carry no texture at all (a flat fill where
//! the cockpit was masked out, a saturated sky) are left out, so that whatever
//! the frame shows there neither helps nor hurts. All placements of one
//! template are scored at once by FFT: the numerator and the frame's sums
//! under the mask are three cross-correlations.
//!
//! The search is a last resort: it runs only without a runway survey (with one,
//! the predicted view does this job from the telemetry), on a full-frame search
//! that found nothing else.

use glidepath_track::fft::Fft2;
use image::imageops::{resize, FilterType};
use image::GrayImage;
use rayon::prelude::*;
use rustfft::num_complex::Complex32;
use std::sync::Mutex;

use crate::geometry::{iou, BBox};

/// A 3×3 matrix, row-major.
type M3 = [[f64; 3]; 3];
use crate::raster::gray_crop;
use crate::verify::{masked_band_pass, BandPassed};

/// The finest level of the search is at most this wide (an integer
/// downscale): a full-HD frame at full size, so that the small templates of a
/// runway 15 pixels across keep every pixel it has.
pub(crate) const SEARCH_WIDTH_PX: u32 = 1920;
/// Scales of each reference tried, relative to its own pixels: `SCALES`
/// steps from `MIN_SCALE` to `MAX_SCALE`, evenly in log. Runways at other
/// scales are left to SIFT and to the other references.
const MIN_SCALE: f64 = 0.5;
const MAX_SCALE: f64 = 2.0;
const SCALES: usize = 11;
/// The template is the reference's runway box grown by this fraction of its
/// size on every side (its surroundings are part of its picture), at least
/// `MIN_GROW_PX` reference pixels, clipped to the reference image.
const GROW: f64 = 0.5;
const MIN_GROW_PX: f64 = 8.0;
/// Smallest template side, pixels of the searched frame, and fewest textured
/// template pixels: below these a correlation is noise.
const MIN_SIDE_PX: u32 = 8;
const MIN_TEXTURED_PX: usize = 40;
/// A template is correlated with the frame downscaled by the largest factor
/// (up to `LEVELS - 1` beyond the searched size's) that keeps its shorter
/// side at least `LEVEL_SIDE_PX`: a large template has pixels to spare, and
/// the FFT's cost goes with the frame's area. Small templates, the far
/// runways, keep the finest level. For a 1920-pixel frame the levels are
/// the full size, ½, ⅓ and ¼.
const LEVELS: u32 = 4;
const LEVEL_SIDE_PX: f64 = 24.0;
/// A template larger than this fraction of the frame on either side is not
/// tried: such a runway gives SIFT matches enough.
const MAX_FRACTION: f64 = 0.5;
/// A reference pixel is untextured when the grey levels of its 5×5
/// neighbourhood span at most this much.
const FLAT_RANGE: u8 = 2;
/// A placement is scored only where the band-passed frame under the mask has
/// at least this variance per pixel (grey levels squared): in flat sky the
/// correlation is undefined, and the FFT's rounding alone would make one up.
const MIN_FRAME_VARIANCE: f32 = 0.25;
/// The search's best placement must correlate at least `detect.search_min_ncc`
/// and this many times better than the same template anywhere else (its
/// placements overlapping the best one by more than half left out).
const MIN_RATIO: f64 = 1.1;
/// And another reference's best placement must agree with it: its runway box
/// overlapping the best one's at IoU `AGREE_MIN_IOU` or more, at a
/// correlation of at least `AGREE_MIN_NCC`. Two pictures of the same runway
/// peak at the same place; chance peaks of two templates fall apart.
const AGREE_MIN_IOU: f64 = 0.3;
const AGREE_MIN_NCC: f64 = 0.6;
/// A placement this many times better than its template anywhere else
/// stands out on its own and needs no other reference to agree.
const SOLO_RATIO: f64 = 1.2;

/// When no placement stands out, SIFT looks closer (see `detect.zoom`) at
/// this many of the best placements that correlate at least
/// [`AGREE_MIN_NCC`], each apart from those before it (IoU below
/// [`AGREE_MIN_IOU`]).
pub(crate) const SEARCH_LOOKS: usize = 3;

/// One reference cut and scaled for the search.
struct Template {
    /// Band-passed, zero mean over the mask, zero outside it.
    data: Vec<f32>,
    /// 1 on textured pixels, 0 elsewhere.
    mask: Vec<f32>,
    width: usize,
    height: usize,
    /// Σ data² and the mask's pixel count.
    energy: f32,
    count: f32,
    /// Library index of the reference.
    reference: usize,
    /// Template pixels per reference pixel.
    scale: f64,
    /// The pyramid level it is correlated on ([`Templates::levels`]).
    level: usize,
    /// The template's top-left corner in the reference, reference pixels.
    origin: [f64; 2],
    /// The runway's box in the reference, reference pixels.
    runway: BBox,
}

/// The templates of a library for one searched frame size, made once.
pub(crate) struct Templates {
    /// The frame's downscale and the searched size they were made for.
    factor: u32,
    size: (usize, usize),
    /// Each pyramid level's downscale of the frame and its size; level 0 is
    /// (`factor`, `size`).
    levels: Vec<(u32, (usize, usize))>,
    list: Vec<Template>,
    /// Kits of earlier searches, kept for the next: for a full-HD frame a
    /// kit's buffers are a few hundred megabytes, and making them anew on
    /// every frame cost a tenth of the search in page faults and zeroing.
    spare: Mutex<Vec<Kit>>,
}

/// One transform and one set of buffers per pyramid level: what one thread
/// needs to correlate templates. Nothing in it carries over from one
/// correlation to the next but buffers that are written before they are read.
type Kit = Vec<(Fft2, Scratch)>;

/// A kit lent out of [`Templates::spare`], given back when dropped (up to
/// `keep` kits are kept).
struct Lease<'a> {
    kit: Kit,
    home: &'a Mutex<Vec<Kit>>,
    keep: usize,
}

impl Drop for Lease<'_> {
    fn drop(&mut self) {
        if let Ok(mut spare) = self.home.lock() {
            if spare.len() < self.keep {
                spare.push(std::mem::take(&mut self.kit));
            }
        }
    }
}

/// A reference as the search needs it: its grey image and runway box.
pub(crate) struct SearchReference<'a> {
    /// The grey reference image.
    pub image: &'a GrayImage,
    /// The runway's box in it, reference pixels.
    pub runway: BBox,
}

impl Templates {
    /// Every reference at every scale that fits a frame of `width` × `height`.
    pub(crate) fn new(refs: &[SearchReference<'_>], width: u32, height: u32) -> Templates {
        let factor = search_factor(width);
        let levels: Vec<_> = (factor..factor + LEVELS)
            .map(|f| (f, ((width / f) as usize, (height / f) as usize)))
            .take_while(|&(_, (w, h))| w > 0 && h > 0)
            .collect();
        let size = ((width / factor) as usize, (height / factor) as usize);
        let mut list = Vec::new();
        for (i, r) in refs.iter().enumerate() {
            list.extend(templates_of(r, i, &levels, size));
        }
        Templates {
            factor,
            size,
            levels,
            list,
            spare: Mutex::new(Vec::new()),
        }
    }

    /// A kit for levels of these `sizes`: a spare one when there is one that
    /// fits, else a new one. Up to `keep` are kept when given back.
    fn lease(&self, sizes: &[(usize, usize)], keep: usize) -> Lease<'_> {
        let fits = |k: &Kit| {
            k.len() == sizes.len() && k.iter().zip(sizes).all(|((f, _), s)| (f.w, f.h) == *s)
        };
        let spare = self.spare.lock().ok().and_then(|mut v| v.pop());
        let kit = spare.filter(fits).unwrap_or_else(|| {
            sizes
                .iter()
                .map(|&(w, h)| (Fft2::new(w, h), Scratch::new(w * h)))
                .collect()
        });
        Lease {
            kit,
            home: &self.spare,
            keep,
        }
    }

    /// Whether these were made for a frame of this size.
    pub(crate) fn fit(&self, width: u32, height: u32) -> bool {
        let f = search_factor(width);
        self.factor == f && self.size == ((width / f) as usize, (height / f) as usize)
    }

    /// How many templates a search scores.
    #[cfg(test)]
    pub(crate) fn len(&self) -> usize {
        self.list.len()
    }
}

/// The placement that places the runway: the most correlated of the
/// references' best placements `placed` (highest correlation first, as
/// [`search`] returns them) that correlates at least `min_ncc` and stands
/// out: [`SOLO_RATIO`] times better than its template anywhere else, or
/// [`MIN_RATIO`] times with another reference's placement agreeing (IoU at
/// least [`AGREE_MIN_IOU`], correlation at least [`AGREE_MIN_NCC`]).
///
/// A template that correlates about as well everywhere (a horizon line, the
/// texture of fields) says nothing about where the runway is, so it does not
/// stand in the way of a lower one that stands out.
pub(crate) fn standing_out(placed: &[Placement], min_ncc: f64) -> Option<&Placement> {
    placed.iter().enumerate().find_map(|(i, p)| {
        let agree = placed.iter().enumerate().any(|(j, q)| {
            j != i && q.score >= AGREE_MIN_NCC && iou(&q.bbox, &p.bbox) >= AGREE_MIN_IOU
        });
        let ratio = if agree { MIN_RATIO } else { SOLO_RATIO };
        (p.score >= min_ncc && p.score >= ratio * p.elsewhere).then_some(p)
    })
}

/// Up to `n` of `placed` worth a closer look: correlating at least
/// [`AGREE_MIN_NCC`], highest first, each apart from those before it (IoU
/// below [`AGREE_MIN_IOU`]).
pub(crate) fn worth_a_closer_look(placed: &[Placement], n: usize) -> Vec<&Placement> {
    let mut out: Vec<&Placement> = Vec::new();
    for p in placed.iter().filter(|p| p.score >= AGREE_MIN_NCC) {
        if out.len() == n {
            break;
        }
        if out.iter().all(|q| iou(&q.bbox, &p.bbox) < AGREE_MIN_IOU) {
            out.push(p);
        }
    }
    out
}

/// The integer downscale that brings `width` to at most [`SEARCH_WIDTH_PX`].
fn search_factor(width: u32) -> u32 {
    width.div_ceil(SEARCH_WIDTH_PX).max(1)
}

/// The scales [`MIN_SCALE`]..[`MAX_SCALE`].
fn scales() -> impl Iterator<Item = f64> {
    let step = (MAX_SCALE / MIN_SCALE).ln() / (SCALES - 1) as f64;
    (0..SCALES).map(move |i| MIN_SCALE * (step * i as f64).exp())
}

/// The templates of reference `r` (library index `index`) for a frame
/// downscaled by `levels[0]` to `size`, each on the coarsest of the `levels`
/// that keeps it [`LEVEL_SIDE_PX`] across.
fn templates_of(
    r: &SearchReference<'_>,
    index: usize,
    levels: &[(u32, (usize, usize))],
    size: (usize, usize),
) -> Vec<Template> {
    let Some(&(factor, _)) = levels.first() else {
        return Vec::new();
    };
    let (rw, rh) = (r.image.width() as f64, r.image.height() as f64);
    let [x0, y0, x1, y1] = r.runway;
    let gx = ((x1 - x0) * GROW).max(MIN_GROW_PX);
    let gy = ((y1 - y0) * GROW).max(MIN_GROW_PX);
    let cx0 = (x0 - gx).floor().clamp(0.0, rw);
    let cy0 = (y0 - gy).floor().clamp(0.0, rh);
    let cx1 = (x1 + gx).ceil().clamp(0.0, rw);
    let cy1 = (y1 + gy).ceil().clamp(0.0, rh);
    if !(cx1 - cx0 >= 2.0 && cy1 - cy0 >= 2.0) {
        return Vec::new();
    }
    let crop = image::imageops::crop_imm(
        r.image,
        cx0 as u32,
        cy0 as u32,
        (cx1 - cx0) as u32,
        (cy1 - cy0) as u32,
    )
    .to_image();
    let textured = textured_mask(&crop);
    let mut out = Vec::new();
    for s in scales() {
        let k = s / factor as f64;
        let tw = (crop.width() as f64 * k).round() as u32;
        let th = (crop.height() as f64 * k).round() as u32;
        let too_big =
            tw as f64 > MAX_FRACTION * size.0 as f64 || th as f64 > MAX_FRACTION * size.1 as f64;
        if tw < MIN_SIDE_PX || th < MIN_SIDE_PX || too_big {
            continue;
        }
        let side = crop.width().min(crop.height()) as f64 * s;
        let level = (0..levels.len())
            .rev()
            .find(|&l| side / levels[l].0 as f64 >= LEVEL_SIDE_PX)
            .unwrap_or(0);
        let k = s / levels[level].0 as f64;
        let tw = ((crop.width() as f64 * k).round() as u32).max(1);
        let th = ((crop.height() as f64 * k).round() as u32).max(1);
        let grey = resize(&crop, tw, th, FilterType::Triangle);
        let mask = resize(&textured, tw, th, FilterType::Triangle);
        if let Some(mut t) = template(&grey, &mask) {
            t.reference = index;
            t.level = level;
            t.scale = s;
            t.origin = [cx0, cy0];
            t.runway = r.runway;
            out.push(t);
        }
    }
    out
}

/// 255 where the 5×5 neighbourhood has texture (a grey-level range above
/// [`FLAT_RANGE`]), 0 where it is flat.
fn textured_mask(img: &GrayImage) -> GrayImage {
    let (w, h) = img.dimensions();
    GrayImage::from_fn(w, h, |x, y| {
        let (mut lo, mut hi) = (u8::MAX, 0u8);
        for yy in y.saturating_sub(2)..(y + 3).min(h) {
            for xx in x.saturating_sub(2)..(x + 3).min(w) {
                let v = img.get_pixel(xx, yy).0[0];
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        image::Luma([if hi - lo > FLAT_RANGE { 255 } else { 0 }])
    })
}

/// A scaled grey template and its texture mask made ready to correlate:
/// band-passed within the mask, zero mean over it. None when too little of
/// it is textured or it has no contrast.
fn template(grey: &GrayImage, mask: &GrayImage) -> Option<Template> {
    let (w, h) = (grey.width() as usize, grey.height() as usize);
    let m: Vec<f32> = mask
        .as_raw()
        .iter()
        .map(|&v| if v >= 128 { 1.0 } else { 0.0 })
        .collect();
    let count = m.iter().filter(|&&v| v > 0.0).count();
    if count < MIN_TEXTURED_PX {
        return None;
    }
    let raw: Vec<f32> = grey.as_raw().iter().map(|&v| v as f32).collect();
    let band = masked_band_pass(&raw, &m, w, h);
    let mean = band.iter().zip(&m).map(|(v, k)| v * k).sum::<f32>() / count as f32;
    let data: Vec<f32> = band.iter().zip(&m).map(|(v, k)| (v - mean) * k).collect();
    let energy: f32 = data.iter().map(|v| v * v).sum();
    (energy > 1e-3).then_some(Template {
        data,
        mask: m,
        width: w,
        height: h,
        energy,
        count: count as f32,
        reference: 0,
        scale: 1.0,
        level: 0,
        origin: [0.0, 0.0],
        runway: [0.0; 4],
    })
}

/// Where the search put the runway.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Placement {
    /// Library index of the reference that placed it.
    pub reference: usize,
    /// Its correlation there.
    pub score: f64,
    /// The same template's best correlation elsewhere.
    pub elsewhere: f64,
    /// Template placements scored (all templates).
    pub placements: usize,
    /// Reference pixels to frame pixels (a scale and a shift).
    pub map: M3,
    /// The reference's runway box placed in the frame, frame pixels.
    pub bbox: BBox,
}

/// Every template correlated with the whole frame `frame`: each reference's
/// best placement (over its scales), the highest correlation first. Empty when
/// no template could be scored.
///
/// With a thread pool the templates are correlated in parallel; the result is
/// the same as without, since each template's correlation stands alone and
/// they are reduced in their order.
pub(crate) fn search(
    frame: &image::RgbImage,
    templates: &Templates,
    pool: Option<&rayon::ThreadPool>,
) -> Vec<Placement> {
    let (w, h) = frame.dimensions();
    if !templates.fit(w, h) {
        return Vec::new();
    }
    let sizes: Vec<(usize, usize)> = templates.levels.iter().map(|&(_, s)| s).collect();
    let keep = pool.map_or(1, |p| p.current_num_threads());
    // The frame's levels are transformed with the first kit's transforms.
    let mut first = templates.lease(&sizes, keep);
    let levels: Vec<Level> = templates
        .levels
        .iter()
        .zip(first.kit.iter_mut())
        .map(|(&(f, _), (fft, _))| Level::new(frame, f, fft))
        .collect();
    let one = |kit: &mut Lease<'_>, &(a, b): &(usize, Option<usize>)| {
        let ts: Vec<&Template> = [Some(a), b]
            .into_iter()
            .flatten()
            .filter_map(|i| templates.list.get(i))
            .collect();
        let level = ts.first().map_or(0, |t| t.level);
        match (kit.kit.get_mut(level), levels.get(level)) {
            (Some((fft, scratch)), Some(l)) => correlate(fft, &l.spectra, &ts, l.size, scratch),
            _ => vec![None; ts.len()],
        }
    };
    let jobs = pairs(&templates.list);
    let peaks: Vec<Option<Peak>> = match pool {
        Some(pool) => pool.install(|| {
            drop(first);
            jobs.par_iter()
                .map_init(|| templates.lease(&sizes, keep), |k, j| one(k, j))
                .flatten_iter()
                .collect()
        }),
        None => jobs.iter().flat_map(|j| one(&mut first, j)).collect(),
    };
    let mut best: Vec<Placement> = Vec::new();
    let mut placements = 0;
    for (t, peak) in templates.list.iter().zip(peaks) {
        let Some((score, elsewhere, at, scored)) = peak else {
            continue;
        };
        placements += scored;
        let old = best.iter().position(|b| b.reference == t.reference);
        if old.is_some_and(|i| best[i].score >= score) {
            continue;
        }
        let k = t.scale;
        let f = templates.levels[t.level].0 as f64;
        let shift = |p: usize, o: f64| (p as f64 - k / f * o) * f;
        let (tx, ty) = (shift(at.0, t.origin[0]), shift(at.1, t.origin[1]));
        let r = t.runway;
        let placed = Placement {
            reference: t.reference,
            score,
            elsewhere,
            placements: 0,
            map: [[k, 0.0, tx], [0.0, k, ty], [0.0, 0.0, 1.0]],
            bbox: [k * r[0] + tx, k * r[1] + ty, k * r[2] + tx, k * r[3] + ty],
        };
        match old {
            Some(i) => best[i] = placed,
            None => best.push(placed),
        }
    }
    best.sort_by(|a, b| b.score.total_cmp(&a.score));
    for b in &mut best {
        b.placements = placements;
    }
    best
}

/// The frame at one pyramid level: its size, and the spectra (transposed
/// layout) of its band-pass and of that squared.
struct Level {
    size: (usize, usize),
    spectra: Vec<Vec<Complex32>>,
}

impl Level {
    /// `frame` downscaled by `factor`, band-passed and transformed (by
    /// `fft` when it has the level's size).
    fn new(frame: &image::RgbImage, factor: u32, fft: &mut Fft2) -> Level {
        let (w, h) = frame.dimensions();
        let grey = gray_crop(frame, 0, 0, w, h, factor);
        let (sw, sh) = (grey.width() as usize, grey.height() as usize);
        let band = BandPassed::new(&grey).into_data();
        let squared: Vec<f32> = band.iter().map(|v| v * v).collect();
        let zero = Complex32::new(0.0, 0.0);
        let mut spectra = vec![vec![zero; sw * sh]; 2];
        let mut own = None;
        let fft = match (fft.w, fft.h) == (sw, sh) {
            true => fft,
            false => own.insert(Fft2::new(sw, sh)),
        };
        fft.forward_real_rows_t(&[band, squared], &mut spectra, sh);
        Level {
            size: (sw, sh),
            spectra,
        }
    }
}

/// Buffers one template's correlation reuses.
struct Scratch {
    /// A template and its mask at the top left of a level-sized image;
    /// nonzero only in the first `rows` rows.
    pair: Vec<Vec<f32>>,
    rows: usize,
    /// The spectra of two templates and their masks: T₀, M₀, T₁, M₁.
    spec: Vec<Vec<Complex32>>,
    /// F ⋆ T + i·F ⋆ M of the first template and of the second, and
    /// F² ⋆ M₀ + i·F² ⋆ M₁, unnormalised.
    out: Vec<Vec<Complex32>>,
    scores: Scores,
}

/// Every placement's score of one template, and each row's maximum.
#[derive(Default)]
struct Scores {
    all: Vec<f32>,
    row_max: Vec<f32>,
}

impl Scratch {
    fn new(n: usize) -> Scratch {
        let zero = Complex32::new(0.0, 0.0);
        Scratch {
            pair: vec![vec![0.0; n]; 2],
            rows: 0,
            spec: vec![vec![zero; n]; 4],
            out: vec![vec![zero; n]; 3],
            scores: Scores::default(),
        }
    }
}

/// A template's best placement: (its correlation, the template's best
/// elsewhere, where, how many placements were scored).
type Peak = (f64, f64, (usize, usize), usize);

/// The templates of `list` in pairs for [`correlate`]: neighbours in the
/// list on the same level, in order (a template without a partner alone).
fn pairs(list: &[Template]) -> Vec<(usize, Option<usize>)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < list.len() {
        let partner = list.get(i + 1).filter(|u| u.level == list[i].level);
        out.push((i, partner.map(|_| i + 1)));
        i += if partner.is_some() { 2 } else { 1 };
    }
    out
}

/// Template `t` and its mask placed at the top left of the level-sized
/// buffers `dst`, whose first `*rows` rows the last one wrote.
fn place(dst: &mut [Vec<f32>], rows: &mut usize, t: &Template, sw: usize) {
    for v in dst.iter_mut() {
        v[..*rows * sw].fill(0.0);
    }
    *rows = t.height;
    for (k, values) in [&t.data, &t.mask].into_iter().enumerate() {
        for (y, row) in values.chunks(t.width).enumerate() {
            dst[k][y * sw..y * sw + t.width].copy_from_slice(row);
        }
    }
}

/// One or two templates of a level (`ts`) correlated with the frame whose
/// band-pass and its square have the spectra `frame`: each one's peak.
/// Two go through five transforms instead of six: F ⋆ T and F ⋆ M of each
/// share one inverse transform, and F² ⋆ M of both another.
fn correlate(
    fft: &mut Fft2,
    frame: &[Vec<Complex32>],
    ts: &[&Template],
    (sw, sh): (usize, usize),
    s: &mut Scratch,
) -> Vec<Option<Peak>> {
    let fits: Vec<&Template> = ts
        .iter()
        .copied()
        .filter(|t| t.width <= sw && t.height <= sh)
        .collect();
    for (k, t) in fits.iter().enumerate() {
        place(&mut s.pair, &mut s.rows, t, sw);
        fft.forward_real_rows_t(&s.pair, &mut s.spec[2 * k..2 * k + 2], t.height);
    }
    let (specs, out) = (&s.spec, &mut s.out);
    let [own0, own1, squares] = &mut out[..] else {
        return Vec::new();
    };
    // F·conj(T) + i·F·conj(M) of template k.
    let both = |k: usize| {
        let (spec_t, spec_m) = (&specs[2 * k], &specs[2 * k + 1]);
        move |pack: &mut [Complex32]| {
            let bins = pack
                .iter_mut()
                .zip(&frame[0])
                .zip(spec_t.iter().zip(spec_m));
            for ((p, f), (t, m)) in bins {
                *p = f * Complex32::new(t.re + m.im, m.re - t.im);
            }
        }
    };
    // F²·conj(M₀) (+ i·F²·conj(M₁) when there are two).
    let squared = |two: bool| {
        let (m0, m1) = (&specs[1], &specs[3]);
        move |pack: &mut [Complex32]| {
            let bins = pack.iter_mut().zip(&frame[1]).zip(m0.iter().zip(m1));
            for ((p, f2), (a, b)) in bins {
                let b = if two { *b } else { Complex32::new(0.0, 0.0) };
                *p = f2 * Complex32::new(a.re + b.im, b.re - a.im);
            }
        }
    };
    let two = fits.len() == 2;
    if fits.is_empty() {
        return vec![None; ts.len()];
    }
    fft.inverse_t_raw_with(both(0), own0);
    if two {
        fft.inverse_t_raw_with(both(1), own1);
    }
    fft.inverse_t_raw_with(squared(two), squares);
    // The transforms are left unnormalised; the scores scale as they read.
    let norm = 1.0 / (sw * sh) as f32;
    let size = (sw, sh);
    let mut peaks = fits.iter().enumerate().map(|(k, t)| match k {
        0 => score::<false>(own0, squares, norm, t, size, &mut s.scores),
        _ => score::<true>(own1, squares, norm, t, size, &mut s.scores),
    });
    // Back in the order given, None for a template too large for the level.
    ts.iter()
        .map(|t| {
            if t.width <= sw && t.height <= sh {
                peaks.next().flatten()
            } else {
                None
            }
        })
        .collect()
}

/// Template `t`'s normalised correlation at every placement on a level of
/// `(sw, sh)`, from F ⋆ T + i·F ⋆ M (`own`) and F² ⋆ M in the real part of
/// `squares` (the imaginary part when `IM`), each times `norm`: its peak,
/// None when no placement has the texture to be scored.
fn score<const IM: bool>(
    own: &[Complex32],
    squares: &[Complex32],
    norm: f32,
    t: &Template,
    (sw, sh): (usize, usize),
    scores: &mut Scores,
) -> Option<Peak> {
    let (xs, ys) = (sw - t.width, sh - t.height);
    let cols = xs + 1;
    // Every score and every row's maximum is written below.
    scores.all.resize(cols * (ys + 1), 0.0);
    scores.row_max.resize(ys + 1, 0.0);
    let floor = MIN_FRAME_VARIANCE * t.count;
    let mut scored = 0;
    let rows = scores.all.chunks_mut(cols).zip(&mut scores.row_max);
    for (y, (dst, top)) in rows.enumerate() {
        let row = y * sw..y * sw + cols;
        let cells = own[row.clone()].iter().zip(&squares[row]);
        for (d, (z, q)) in dst.iter_mut().zip(cells) {
            let (n, a) = (z.re * norm, z.im * norm);
            let b = if IM { q.im } else { q.re } * norm;
            let var = b - a * a / t.count;
            // Unscored placements are at minus infinity (a select, so that
            // the loop vectorises).
            let v = n / (t.energy * var).sqrt();
            *d = if var >= floor { v } else { f32::NEG_INFINITY };
        }
        scored += dst.iter().filter(|v| v.is_finite()).count();
        *top = row_max(dst);
    }
    // The first placement, in raster order, of the highest score.
    let top = row_max(&scores.row_max);
    if !top.is_finite() {
        return None;
    }
    let y = scores.row_max.iter().position(|&v| v == top)?;
    let x = scores.all[y * cols..(y + 1) * cols]
        .iter()
        .position(|&v| v == top)?;
    let elsewhere = peak_apart(scores, cols, (x, y), (t.width / 2, t.height / 2));
    Some((top as f64, elsewhere as f64, (x, y), scored))
}

/// The largest of `v` (minus infinity when empty), eight lanes at a time so
/// that it vectorises; the scores hold no NaN.
fn row_max(v: &[f32]) -> f32 {
    let mut lanes = [f32::NEG_INFINITY; 8];
    let chunks = v.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (m, &x) in lanes.iter_mut().zip(c) {
            *m = if x > *m { x } else { *m };
        }
    }
    rest.iter()
        .chain(&lanes)
        .fold(f32::NEG_INFINITY, |m, &x| if x > m { x } else { m })
}

/// The highest score (0 when none) among placements more than `half` away
/// from `at` in x or in y; rows that far off are read by their maximum.
fn peak_apart(scores: &Scores, cols: usize, at: (usize, usize), half: (usize, usize)) -> f32 {
    let mut best = 0.0f32;
    let rows = scores.all.chunks(cols).zip(&scores.row_max);
    for (y, (row, &top)) in rows.enumerate() {
        if y.abs_diff(at.1) > half.1 {
            best = best.max(top);
        } else {
            let lo = at.0.saturating_sub(half.0);
            let hi = (at.0 + half.0 + 1).min(cols);
            best = best.max(row_max(&row[..lo])).max(row_max(&row[hi..]));
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::{Luma, Rgb, RgbImage};

    /// Blocky noise (3×3 blocks) that only matches itself.
    fn patch(w: u32, h: u32, seed: u32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let mut v = (x / 3).wrapping_mul(0x9e37_79b9) ^ (y / 3).wrapping_mul(0x85eb_ca6b);
            v ^= seed.wrapping_mul(0xc2b2_ae35);
            v ^= v >> 15;
            v = v.wrapping_mul(0x2c1b_3c6d);
            v ^= v >> 12;
            Luma([(40 + v % 170) as u8])
        })
    }

    fn frame_with(reference: &GrayImage, at: (u32, u32), w: u32, h: u32) -> RgbImage {
        let bg = patch(w, h, 7);
        RgbImage::from_fn(w, h, |x, y| {
            let inside = x >= at.0
                && y >= at.1
                && x < at.0 + reference.width()
                && y < at.1 + reference.height();
            let v = if inside {
                reference.get_pixel(x - at.0, y - at.1).0[0]
            } else {
                // A smooth background, unlike the reference.
                (100 + (bg.get_pixel(x, y).0[0] as u32 % 5)) as u8
            };
            Rgb([v, v, v])
        })
    }

    /// The 60×40 test reference with its runway box.
    fn pasted(reference: &GrayImage) -> SearchReference<'_> {
        SearchReference {
            image: reference,
            runway: [20.0, 12.0, 40.0, 28.0],
        }
    }

    #[test]
    fn a_reference_pasted_into_a_frame_is_found_where_it_was_put() {
        let reference = patch(60, 40, 1);
        let frame = frame_with(&reference, (210, 95), 320, 240);
        let refs = [pasted(&reference)];
        let templates = Templates::new(&refs, 320, 240);
        assert!(templates.len() > 0);
        let p = search(&frame, &templates, None)[0];
        assert!(p.score > 0.95, "{p:?}");
        assert!(
            (p.bbox[0] - 230.0).abs() <= 1.5 && (p.bbox[3] - 123.0).abs() <= 1.5,
            "{p:?}"
        );
        assert!(p.score > MIN_RATIO * p.elsewhere, "{p:?}");
        // The runway box maps to where it was pasted.
        let (x, y) = (
            p.map[0][0] * 20.0 + p.map[0][2],
            p.map[1][1] * 12.0 + p.map[1][2],
        );
        assert!(
            (x - 230.0).abs() <= 1.5 && (y - 107.0).abs() <= 1.5,
            "{x} {y}"
        );
        assert!((p.map[0][0] - 1.0).abs() < 0.08, "{p:?}");
    }

    #[test]
    fn a_large_template_is_found_on_a_coarser_level() {
        let reference = patch(150, 100, 2);
        let frame = frame_with(&reference, (301, 157), 640, 480);
        let refs = [SearchReference {
            image: &reference,
            runway: [50.0, 30.0, 100.0, 70.0],
        }];
        let templates = Templates::new(&refs, 640, 480);
        assert!(templates.list.iter().any(|t| t.level > 0));
        assert!(templates.list.iter().any(|t| t.level == 0));
        let p = search(&frame, &templates, None)[0];
        assert!(p.score > 0.9, "{p:?}");
        assert!((p.map[0][0] - 1.0).abs() < 0.08, "{p:?}");
        // The runway box lands where it was pasted, within a coarse pixel.
        let want = [351.0, 187.0, 401.0, 227.0];
        for (got, want) in p.bbox.iter().zip(want) {
            assert!((got - want).abs() <= 4.0, "{p:?}");
        }
    }

    #[test]
    fn flat_parts_of_a_reference_are_left_out() {
        let mut reference = patch(60, 40, 1);
        for y in 0..40 {
            for x in 0..20 {
                reference.put_pixel(x, y, Luma([128]));
            }
        }
        let mask = textured_mask(&reference);
        assert_eq!(mask.get_pixel(5, 20).0[0], 0);
        assert_eq!(mask.get_pixel(45, 20).0[0], 255);
    }

    #[test]
    fn a_frame_without_the_reference_gives_no_distinct_peak() {
        let reference = patch(60, 40, 1);
        let other = patch(60, 40, 3);
        let frame = frame_with(&other, (210, 95), 320, 240);
        let refs = [pasted(&reference)];
        let templates = Templates::new(&refs, 320, 240);
        let p = search(&frame, &templates, None)[0];
        assert!(p.score < 0.8, "{p:?}");
    }

    #[test]
    fn a_thread_pool_gives_the_same_placements() {
        let a = patch(60, 40, 1);
        let b = image::imageops::resize(&a, 48, 32, image::imageops::FilterType::Triangle);
        let frame = frame_with(&a, (150, 60), 320, 240);
        let refs = [
            pasted(&a),
            SearchReference {
                image: &b,
                runway: [16.0, 9.6, 32.0, 22.4],
            },
        ];
        let templates = Templates::new(&refs, 320, 240);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let alone = search(&frame, &templates, None);
        assert_eq!(alone.len(), 2);
        assert_eq!(search(&frame, &templates, Some(&pool)), alone);
    }

    #[test]
    fn two_templates_correlated_together_peak_as_each_alone() {
        let reference = patch(60, 40, 1);
        let frame = frame_with(&reference, (210, 95), 320, 240);
        let refs = [pasted(&reference)];
        let templates = Templates::new(&refs, 320, 240);
        let (a, b) = (&templates.list[0], &templates.list[1]);
        assert_eq!(a.level, b.level);
        assert_eq!(pairs(&templates.list)[0], (0, Some(1)));
        let mut fft = Fft2::new(1, 1);
        let level = Level::new(&frame, templates.levels[a.level].0, &mut fft);
        let mut fft = Fft2::new(level.size.0, level.size.1);
        let mut scratch = Scratch::new(level.size.0 * level.size.1);
        let mut run =
            |ts: &[&Template]| correlate(&mut fft, &level.spectra, ts, level.size, &mut scratch);
        let together = run(&[a, b]);
        let alone = [run(&[a])[0], run(&[b])[0]];
        for (t, o) in together.iter().zip(alone) {
            let (t, o) = (t.unwrap(), o.unwrap());
            assert!(
                (t.0 - o.0).abs() < 1e-4 && (t.1 - o.1).abs() < 1e-4,
                "{t:?} {o:?}"
            );
            assert_eq!((t.2, t.3), (o.2, o.3));
        }
        // A template larger than the level gives None in its place.
        let small = Level::new(&RgbImage::new(16, 16), 1, &mut fft);
        let mut fft = Fft2::new(16, 16);
        let mut scratch = Scratch::new(256);
        let big = correlate(&mut fft, &small.spectra, &[a, b], small.size, &mut scratch);
        assert_eq!(big, vec![None, None]);
    }

    #[test]
    fn kits_kept_from_an_earlier_frame_give_the_same_placements() {
        let reference = patch(60, 40, 1);
        let refs = [pasted(&reference)];
        let first = frame_with(&reference, (210, 95), 320, 240);
        let second = frame_with(&reference, (40, 150), 320, 240);
        let used = Templates::new(&refs, 320, 240);
        let _ = search(&first, &used, None);
        assert_eq!(used.spare.lock().map(|v| v.len()).ok(), Some(1));
        let fresh = Templates::new(&refs, 320, 240);
        assert_eq!(search(&second, &used, None), search(&second, &fresh, None));
    }

    #[test]
    fn scores_peak_where_a_plain_scan_finds_the_first_maximum() {
        let (sw, sh) = (37, 23);
        let t = Template {
            data: vec![0.0; 20],
            mask: vec![1.0; 20],
            width: 5,
            height: 4,
            energy: 3.0,
            count: 12.0,
            reference: 0,
            scale: 1.0,
            level: 0,
            origin: [0.0, 0.0],
            runway: [0.0; 4],
        };
        // Blocky values with ties, some placements without texture.
        let noise = patch(sw as u32, sh as u32, 5);
        let num: Vec<f32> = noise.as_raw().iter().map(|&v| (v / 16) as f32).collect();
        let s1 = vec![1.0; sw * sh];
        let s2: Vec<f32> = (0..sw * sh)
            .map(|i| if i % 7 == 0 { 0.0 } else { 9.0 })
            .collect();
        let own: Vec<Complex32> = num
            .iter()
            .zip(&s1)
            .map(|(&n, &a)| Complex32::new(n, a))
            .collect();
        let squares: Vec<Complex32> = s2.iter().map(|&b| Complex32::new(-1.0, b)).collect();
        let mut scores = Scores::default();
        let (score, elsewhere, at, scored) =
            super::score::<true>(&own, &squares, 1.0, &t, (sw, sh), &mut scores).unwrap();
        // The plain scan: first maximum in raster order, best more than half
        // the template away.
        let cols = sw - t.width + 1;
        let value = |x: usize, y: usize| {
            let i = y * sw + x;
            let var = s2[i] - s1[i] * s1[i] / t.count;
            (var >= MIN_FRAME_VARIANCE * t.count).then(|| num[i] / (t.energy * var).sqrt())
        };
        let cells: Vec<_> = (0..=sh - t.height)
            .flat_map(|y| (0..cols).map(move |x| (x, y)))
            .filter_map(|(x, y)| value(x, y).map(|v| ((x, y), v)))
            .collect();
        let mut best = cells[0];
        for &c in &cells {
            if c.1 > best.1 {
                best = c;
            }
        }
        let far = |(x, y): (usize, usize)| {
            x.abs_diff(best.0 .0) > t.width / 2 || y.abs_diff(best.0 .1) > t.height / 2
        };
        let apart = cells
            .iter()
            .filter(|c| far(c.0))
            .fold(0.0f32, |m, c| m.max(c.1));
        assert_eq!((at, score as f32), best);
        assert_eq!(elsewhere as f32, apart);
        assert_eq!(scored, cells.len());
    }

    /// A placement of reference `reference` with these correlations, its box
    /// `bbox`.
    fn placed(reference: usize, score: f64, elsewhere: f64, bbox: BBox) -> Placement {
        Placement {
            reference,
            score,
            elsewhere,
            placements: 100,
            map: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            bbox,
        }
    }

    #[test]
    fn a_template_alike_everywhere_does_not_hide_one_that_stands_out() {
        let left = [10.0, 10.0, 30.0, 20.0];
        let right = [200.0, 50.0, 220.0, 60.0];
        // The most correlated template matches as well elsewhere (a horizon);
        // the second stands out on its own.
        let list = [placed(0, 0.98, 0.97, left), placed(1, 0.9, 0.6, right)];
        assert_eq!(standing_out(&list, 0.8).map(|p| p.reference), Some(1));
        // Below the correlation floor nothing is taken, however distinct.
        assert_eq!(standing_out(&list, 0.95), None);
        // Two that agree need only the smaller ratio.
        let agreeing = [placed(0, 0.88, 0.78, right), placed(1, 0.7, 0.69, right)];
        assert_eq!(standing_out(&agreeing, 0.8).map(|p| p.reference), Some(0));
        let alone = [placed(0, 0.88, 0.78, right), placed(1, 0.7, 0.69, left)];
        assert_eq!(standing_out(&alone, 0.8), None);
    }

    #[test]
    fn closer_looks_go_to_distinct_places_of_some_correlation() {
        let a = [10.0, 10.0, 30.0, 20.0];
        let a2 = [12.0, 10.0, 32.0, 20.0];
        let b = [200.0, 50.0, 220.0, 60.0];
        let c = [100.0, 100.0, 120.0, 110.0];
        let list = [
            placed(0, 0.9, 0.9, a),
            placed(1, 0.85, 0.85, a2),
            placed(2, 0.8, 0.8, b),
            placed(3, 0.5, 0.4, c),
        ];
        let refs: Vec<usize> = worth_a_closer_look(&list, 3)
            .iter()
            .map(|p| p.reference)
            .collect();
        // Reference 1 repeats reference 0's place; reference 3 correlates too little.
        assert_eq!(refs, vec![0, 2]);
        assert_eq!(worth_a_closer_look(&list, 1).len(), 1);
    }
}
