//! Agreement of our SIFT with kornia-imgproc 0.2's SIFT (both OpenCV ports) on the
//! same gray image. Shared by `tests/kornia_agreement.rs` and the `features_bench`
//! example (`features_bench kornia IMG`).

use glidepath_features::{Features, KeyPoint, Sift, SiftParams};
use kornia_imgproc::features::{sift_detect_and_compute, FirstOctave, SiftConfig, SiftWorkspace};

/// Keypoints and u8 descriptors from kornia, converted to our types.
pub fn kornia_sift(gray: &image::GrayImage, upsample: bool) -> Features {
    let (w, h) = (gray.width() as usize, gray.height() as usize);
    let src: Vec<f32> = gray.as_raw().iter().map(|&v| f32::from(v)).collect();
    let mut ws = SiftWorkspace::new();
    let fo = if upsample {
        FirstOctave::Double
    } else {
        FirstOctave::Native
    };
    let f = sift_detect_and_compute(
        &mut ws,
        &src,
        w,
        h,
        &SiftConfig::default(),
        fo,
        usize::MAX,
        false,
    )
    .expect("kornia sift");
    let keypoints = f
        .keypoints
        .iter()
        .map(|k| KeyPoint {
            x: k.x,
            y: k.y,
            size: k.size,
            angle: k.angle,
            response: k.response,
            // OpenCV's packed octave: the low byte is the signed octave index.
            octave: i32::from((k.octave & 255) as u8 as i8),
        })
        .collect();
    let descriptors = f
        .descriptors
        .chunks_exact(128)
        .map(|d| {
            let mut o = [0u8; 128];
            for (o, &v) in o.iter_mut().zip(d) {
                *o = v.clamp(0.0, 255.0) as u8;
            }
            o
        })
        .collect();
    Features {
        keypoints,
        descriptors,
    }
}

/// Ours with default options (one thread).
pub fn our_sift(gray: &image::GrayImage, upsample: bool) -> Features {
    Sift::new(SiftParams {
        upsample,
        ..SiftParams::default()
    })
    .detect_and_compute(gray, None)
    .expect("our sift")
}

/// How far two keypoint sets agree.
#[derive(Debug, Clone, Default)]
pub struct Agreement {
    /// Keypoints in each set.
    pub ours: usize,
    /// Keypoints kornia found.
    pub theirs: usize,
    /// Fraction of ours with a kornia keypoint within 1 px and 5 % in size.
    pub ours_matched: f64,
    /// Fraction of kornia's with one of ours within 1 px and 5 % in size.
    pub theirs_matched: f64,
    /// Fraction of ours within 0.01 px and 0.1 % in size of a kornia keypoint.
    pub ours_exact: f64,
    /// Of our coinciding keypoints: fraction whose partner has the same octave.
    pub same_octave: f64,
    /// Of our coinciding keypoints: fraction with a partner whose angle is within 1°.
    pub same_angle: f64,
    /// Of those angle-matched pairs: fraction of bit-identical descriptors.
    pub same_descriptor: f64,
    /// Of those angle-matched pairs: mean L2 descriptor distance (descriptors have norm ≈ 512).
    pub mean_descriptor_l2: f64,
}

fn angle_diff(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// For each keypoint of `a`, the indices of `b`'s keypoints within `tol` px whose size
/// is within `size_tol` (relative).
fn partners(a: &[KeyPoint], b: &[KeyPoint], tol: f32, size_tol: f32) -> Vec<Vec<usize>> {
    use std::collections::HashMap;
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (i, k) in b.iter().enumerate() {
        grid.entry((k.x.floor() as i64, k.y.floor() as i64))
            .or_default()
            .push(i);
    }
    let r = tol.ceil() as i64;
    a.iter()
        .map(|k| {
            let (cx, cy) = (k.x.floor() as i64, k.y.floor() as i64);
            let mut out = Vec::new();
            for gy in cy - r..=cy + r {
                for gx in cx - r..=cx + r {
                    for &j in grid.get(&(gx, gy)).map_or(&[][..], |v| &v[..]) {
                        let q = &b[j];
                        let near = (q.x - k.x).hypot(q.y - k.y) <= tol;
                        let scale = (q.size - k.size).abs() <= size_tol * k.size.max(q.size);
                        if near && scale {
                            out.push(j);
                        }
                    }
                }
            }
            out
        })
        .collect()
}

/// Compares `ours` with `theirs` (kornia's).
pub fn agreement(ours: &Features, theirs: &Features) -> Agreement {
    let (a, b) = (&ours.keypoints, &theirs.keypoints);
    let frac = |n: usize, d: usize| if d == 0 { 0.0 } else { n as f64 / d as f64 };
    let pa = partners(a, b, 1.0, 0.05);
    let pb = partners(b, a, 1.0, 0.05);
    let exact = partners(a, b, 0.01, 0.001);
    let matched = pa.iter().filter(|p| !p.is_empty()).count();
    let mut same_oct = 0;
    let mut same_ang = 0;
    let mut same_desc = 0;
    let mut l2 = 0f64;
    for (i, p) in pa.iter().enumerate() {
        if p.is_empty() {
            continue;
        }
        if p.iter().any(|&j| b[j].octave == a[i].octave) {
            same_oct += 1;
        }
        let best = p.iter().copied().min_by(|&x, &y| {
            angle_diff(a[i].angle, b[x].angle).total_cmp(&angle_diff(a[i].angle, b[y].angle))
        });
        if let Some(j) = best {
            if angle_diff(a[i].angle, b[j].angle) <= 1.0 {
                same_ang += 1;
                let (da, db) = (&ours.descriptors[i], &theirs.descriptors[j]);
                if da == db {
                    same_desc += 1;
                }
                let d2: f64 = da
                    .iter()
                    .zip(db)
                    .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
                    .sum();
                l2 += d2.sqrt();
            }
        }
    }
    Agreement {
        ours: a.len(),
        theirs: b.len(),
        ours_matched: frac(matched, a.len()),
        theirs_matched: frac(pb.iter().filter(|p| !p.is_empty()).count(), b.len()),
        ours_exact: frac(exact.iter().filter(|p| !p.is_empty()).count(), a.len()),
        same_octave: frac(same_oct, matched),
        same_angle: frac(same_ang, matched),
        same_descriptor: frac(same_desc, same_ang),
        mean_descriptor_l2: if same_ang == 0 {
            0.0
        } else {
            l2 / same_ang as f64
        },
    }
}
