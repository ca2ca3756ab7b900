//! The reference feature cache in `refs/.glidepath-cache/`: one file per reference and
//! detector, keyed by the image's bytes, the detector's source fingerprint and its options.
//! A file that is missing, torn or holds a keypoint no detector run on that image can give
//! is recomputed and written again instead of trusted.

use std::path::{Path, PathBuf};

use glidepath_features::{Features, KeyPoint, SiftParams, SurfParams};
use image::GrayImage;

/// A 64-bit FNV-1a hash.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The SIFT cache file of a reference with bytes hashing to `file_hash`.
pub(crate) fn sift_path(dir: &Path, file_hash: u64, img: &GrayImage, p: &SiftParams) -> PathBuf {
    let mut p = p.clone();
    p.threads = 1;
    let text = format!(
        "v2|{file_hash:016x}|{}x{}|{p:?}|{}|{}",
        img.width(),
        img.height(),
        env!("CARGO_PKG_VERSION"),
        glidepath_features::SIFT_FINGERPRINT
    );
    dir.join(format!("{:016x}.sift", fnv1a(text.as_bytes())))
}

/// The SURF cache file of a reference: keyed also by the normalisation SURF's input gets
/// (SIFT's options' `normalize` and `pre_blur_sigma`).
pub(crate) fn surf_path(
    dir: &Path,
    file_hash: u64,
    img: &GrayImage,
    p: &SurfParams,
    prep: &SiftParams,
) -> PathBuf {
    let text = format!(
        "v1|{file_hash:016x}|{}x{}|{p:?}|{:?}|{}|{}|{}",
        img.width(),
        img.height(),
        prep.normalize,
        prep.pre_blur_sigma,
        env!("CARGO_PKG_VERSION"),
        glidepath_features::SURF_FINGERPRINT
    );
    dir.join(format!("{:016x}.surf", fnv1a(text.as_bytes())))
}

const SIFT_MAGIC: &[u8; 8] = b"GPSIFT01";
const SURF_MAGIC: &[u8; 8] = b"GPSURF01";
const RECORD: usize = 6 * 4 + 128;

/// The SIFT features cached at `path` for a `w` × `h` reference.
pub(crate) fn read_sift(path: &Path, w: u32, h: u32) -> Option<Features> {
    let bytes = std::fs::read(path).ok()?;
    let body = bytes.strip_prefix(SIFT_MAGIC)?;
    let (n, body) = take_u64(body)?;
    records(body, n, w, h)
}

/// The SURF features cached at `path` for a `w` × `h` reference, and how many of them
/// (the first) have a negative Laplacian.
pub(crate) fn read_surf(path: &Path, w: u32, h: u32) -> Option<(Features, usize)> {
    let bytes = std::fs::read(path).ok()?;
    let body = bytes.strip_prefix(SURF_MAGIC)?;
    let (n, body) = take_u64(body)?;
    let (neg, body) = take_u64(body)?;
    (neg <= n).then_some(())?;
    Some((records(body, n, w, h)?, neg))
}

/// Writes SIFT features to `path` (failures leave no cache: it is an optimisation).
pub(crate) fn write_sift(path: &Path, f: &Features) {
    let mut out = SIFT_MAGIC.to_vec();
    out.extend_from_slice(&(f.keypoints.len() as u64).to_le_bytes());
    put_records(&mut out, f);
    write_whole(path, &out);
}

/// Writes SURF features, the first `neg` of them with a negative Laplacian.
pub(crate) fn write_surf(path: &Path, f: &Features, neg: usize) {
    let mut out = SURF_MAGIC.to_vec();
    out.extend_from_slice(&(f.keypoints.len() as u64).to_le_bytes());
    out.extend_from_slice(&(neg as u64).to_le_bytes());
    put_records(&mut out, f);
    write_whole(path, &out);
}

fn take_u64(b: &[u8]) -> Option<(usize, &[u8])> {
    let (head, rest) = b.split_first_chunk::<8>()?;
    Some((usize::try_from(u64::from_le_bytes(*head)).ok()?, rest))
}

/// `n` keypoint records filling `body` exactly, every keypoint plausible on a `w` × `h`
/// image.
fn records(body: &[u8], n: usize, w: u32, h: u32) -> Option<Features> {
    if body.len() != n.checked_mul(RECORD)? {
        return None;
    }
    let mut f = Features::default();
    for b in body.chunks_exact(RECORD) {
        let g = |j: usize| -> Option<[u8; 4]> { b[j * 4..j * 4 + 4].try_into().ok() };
        f.keypoints.push(KeyPoint {
            x: f32::from_le_bytes(g(0)?),
            y: f32::from_le_bytes(g(1)?),
            size: f32::from_le_bytes(g(2)?),
            angle: f32::from_le_bytes(g(3)?),
            response: f32::from_le_bytes(g(4)?),
            octave: i32::from_le_bytes(g(5)?),
        });
        let mut d = [0u8; 128];
        d.copy_from_slice(&b[24..]);
        f.descriptors.push(d);
    }
    f.keypoints
        .iter()
        .all(|k| plausible_keypoint(k, w, h))
        .then_some(f)
}

/// Whether `k` could come from a detector run on a `w` × `h` image.
fn plausible_keypoint(k: &KeyPoint, w: u32, h: u32) -> bool {
    let finite = [k.x, k.y, k.size, k.angle, k.response]
        .iter()
        .all(|v| v.is_finite());
    finite
        && (0.0..=w as f32).contains(&k.x)
        && (0.0..=h as f32).contains(&k.y)
        && k.size > 0.0
        && (0.0..=360.0).contains(&k.angle)
}

fn put_records(out: &mut Vec<u8>, f: &Features) {
    out.reserve(f.keypoints.len() * RECORD);
    for (k, d) in f.keypoints.iter().zip(&f.descriptors) {
        for v in [k.x, k.y, k.size, k.angle, k.response] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&k.octave.to_le_bytes());
        out.extend_from_slice(d);
    }
}

/// Writes to a temporary name then renames, so a crash never leaves a torn cache.
fn write_whole(path: &Path, bytes: &[u8]) {
    if let Some(dir) = path.parent() {
        if std::fs::create_dir_all(dir).is_err() {
            return;
        }
    }
    let tmp = path.with_extension("tmp");
    if std::fs::write(&tmp, bytes).is_ok() && std::fs::rename(&tmp, path).is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cache_key_changes_with_the_normalisation() {
        let img = GrayImage::new(32, 16);
        let none = SiftParams::default();
        let clahe = SiftParams {
            normalize: glidepath_features::Normalize::Clahe(glidepath_features::Clahe::default()),
            ..SiftParams::default()
        };
        let clahe2 = SiftParams {
            normalize: glidepath_features::Normalize::Clahe(glidepath_features::Clahe {
                tile_px: 64,
                clip_limit: 2.0,
            }),
            ..SiftParams::default()
        };
        let blur = SiftParams {
            pre_blur_sigma: 1.0,
            ..clahe.clone()
        };
        let d = Path::new("c");
        let all = [&none, &clahe, &clahe2, &blur];
        let surf = SurfParams::default();
        let mut keys: Vec<PathBuf> = all.iter().map(|p| sift_path(d, 1, &img, p)).collect();
        keys.extend(all.iter().map(|p| surf_path(d, 1, &img, &surf, p)));
        let strong = SurfParams {
            hessian_threshold: 100.0,
            ..surf.clone()
        };
        keys.push(surf_path(d, 1, &img, &strong, &none));
        for i in 0..keys.len() {
            for j in i + 1..keys.len() {
                assert_ne!(keys[i], keys[j], "options {i} and {j} share a cache key");
            }
        }
        // Threads do not change the features, so they share the key.
        let threaded = SiftParams {
            threads: 4,
            ..clahe.clone()
        };
        assert_eq!(sift_path(d, 1, &img, &threaded), keys[1]);
    }

    #[test]
    fn cache_round_trip() {
        let dir = std::env::temp_dir().join(format!("gp-mon-cache-{}", std::process::id()));
        let p = dir.join("x.sift");
        let q = dir.join("x.surf");
        let k = KeyPoint {
            x: 1.5,
            y: 2.5,
            size: 3.0,
            angle: 90.0,
            response: 0.1,
            octave: -1,
        };
        let f = Features {
            keypoints: vec![k, k],
            descriptors: vec![[7u8; 128], [9u8; 128]],
        };
        write_sift(&p, &f);
        assert_eq!(read_sift(&p, 8, 8), Some(f.clone()));
        assert_eq!(read_surf(&p, 8, 8), None, "a SIFT file is not read as SURF");
        write_surf(&q, &f, 1);
        assert_eq!(read_surf(&q, 8, 8), Some((f.clone(), 1)));
        assert_eq!(read_sift(&q, 8, 8), None, "a SURF file is not read as SIFT");
        write_surf(&q, &f, 3);
        assert_eq!(read_surf(&q, 8, 8), None, "more negatives than keypoints");
        std::fs::write(&p, b"GPSIFT01garbage").unwrap();
        assert_eq!(read_sift(&p, 8, 8), None);
        // A cache that no detector run on the image could have written is not
        // trusted: NaN or infinite values, a position off the image, a bad
        // size or angle.
        let bad: [fn(&mut KeyPoint); 6] = [
            |k| k.x = f32::NAN,
            |k| k.response = f32::INFINITY,
            |k| k.y = 9.0,
            |k| k.x = -0.5,
            |k| k.size = 0.0,
            |k| k.angle = 400.0,
        ];
        for (i, spoil) in bad.iter().enumerate() {
            let mut g = f.clone();
            spoil(&mut g.keypoints[0]);
            write_sift(&p, &g);
            assert_eq!(read_sift(&p, 8, 8), None, "spoilt keypoint {i} was trusted");
            write_surf(&q, &g, 0);
            assert_eq!(
                read_surf(&q, 8, 8),
                None,
                "spoilt SURF keypoint {i} was trusted"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
