//! Building a reference library from a prior flight (`glidepath refs`).
//!
//! Each chosen frame is cropped around its runway corners with a margin of
//! context (the crop is clipped to the image), the corners are shifted into
//! the crop, and the crops are written as PNGs with a `references.json` that
//! `glidepath-io` reads.

use std::path::{Path, PathBuf};

use glidepath_io::{ReferenceEntry, References, TruthRow};
use image::RgbImage;

use crate::{VideoError, VideoReader};

/// A frame to turn into a reference, with the runway's corners in its pixels
/// (near-left, far-left, far-right, near-right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefFrame {
    /// Frame number, from 0 (presentation order in a video, file order in a directory).
    pub frame: u64,
    /// Corner pixels.
    pub corners: [[f64; 2]; 4],
    /// Distance to the landing point, metres, or -1.
    pub distance_m: f64,
}

/// Which truth rows become references.
#[derive(Debug, Clone, PartialEq)]
pub enum Selection {
    /// Every `n`-th frame number (`frame % n == 0`) where the runway is visible with corners.
    Every(u64),
    /// For each distance, the visible frame with corners closest to it.
    Distances(Vec<f64>),
}

/// Where the prior flight's frames are.
#[derive(Debug, Clone, PartialEq)]
pub enum FramesInput {
    /// An MP4 file.
    Video(PathBuf),
    /// Image files in frame order.
    Images(Vec<PathBuf>),
}

fn refs_err(message: String) -> VideoError {
    VideoError::Refs(message)
}

/// Reads `frames.csv`: a header with `frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v`
/// (any order, extra columns ignored) and optionally `distance_m`.
pub fn read_frames_csv(path: &Path) -> Result<Vec<RefFrame>, VideoError> {
    let text = std::fs::read_to_string(path).map_err(|source| VideoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_frames_csv(&text, path)
}

/// Parses frames CSV text; `path` is used in messages.
pub fn parse_frames_csv(text: &str, path: &Path) -> Result<Vec<RefFrame>, VideoError> {
    let p = path.display();
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err(refs_err(format!(
            "{p}: empty file (expected a header line)"
        )));
    };
    let names: Vec<&str> = header.split(',').map(|s| s.trim()).collect();
    let col = |name: &str| names.iter().position(|n| n.eq_ignore_ascii_case(name));
    let mut ix = [0usize; 9];
    for (k, name) in [
        "frame", "c0u", "c0v", "c1u", "c1v", "c2u", "c2v", "c3u", "c3v",
    ]
    .iter()
    .enumerate()
    {
        ix[k] =
            col(name).ok_or_else(|| refs_err(format!("{p}: line 1: missing column '{name}'")))?;
    }
    let dist_ix = col("distance_m");
    let mut out: Vec<RefFrame> = Vec::new();
    for (line, l) in lines {
        let cells: Vec<&str> = l.split(',').map(|s| s.trim()).collect();
        let get = |i: usize, name: &str| -> Result<&str, VideoError> {
            cells
                .get(i)
                .copied()
                .ok_or_else(|| refs_err(format!("{p}: line {line}: field '{name}' is missing")))
        };
        let frame_s = get(ix[0], "frame")?;
        let frame: u64 = frame_s.parse().map_err(|_| {
            refs_err(format!(
                "{p}: line {line}: field 'frame': '{frame_s}' is not a frame number"
            ))
        })?;
        let mut v = [0.0f64; 8];
        for k in 0..8 {
            let name = ["c0u", "c0v", "c1u", "c1v", "c2u", "c2v", "c3u", "c3v"][k];
            let s = get(ix[k + 1], name)?;
            let x: f64 = s.parse().map_err(|_| {
                refs_err(format!(
                    "{p}: line {line}: field '{name}': '{s}' is not a number"
                ))
            })?;
            if !x.is_finite() || x.abs() > 1.0e6 {
                return Err(refs_err(format!(
                    "{p}: line {line}: field '{name}': {x} is not a usable pixel coordinate"
                )));
            }
            v[k] = x;
        }
        let distance_m = match dist_ix {
            Some(i) => {
                let s = get(i, "distance_m")?;
                let d: f64 = s.parse().map_err(|_| {
                    refs_err(format!(
                        "{p}: line {line}: field 'distance_m': '{s}' is not a number"
                    ))
                })?;
                if !(d.is_finite() && (d >= 0.0 || d == -1.0)) {
                    return Err(refs_err(format!(
                        "{p}: line {line}: field 'distance_m': {d} (use -1 for unknown)"
                    )));
                }
                d
            }
            None => -1.0,
        };
        if out.iter().any(|r| r.frame == frame) {
            return Err(refs_err(format!(
                "{p}: line {line}: frame {frame} is listed twice"
            )));
        }
        out.push(RefFrame {
            frame,
            corners: [[v[0], v[1]], [v[2], v[3]], [v[4], v[5]], [v[6], v[7]]],
            distance_m,
        });
    }
    if out.is_empty() {
        return Err(refs_err(format!("{p}: no frames listed")));
    }
    out.sort_by_key(|r| r.frame);
    Ok(out)
}

/// Chooses reference frames from truth rows that are visible and have corners.
pub fn select_from_truth(
    rows: &[TruthRow],
    selection: &Selection,
) -> Result<Vec<RefFrame>, VideoError> {
    let usable: Vec<RefFrame> = rows
        .iter()
        .filter(|r| r.visible)
        .filter_map(|r| {
            r.corners.map(|c| RefFrame {
                frame: r.frame,
                corners: c,
                distance_m: r.distance_m,
            })
        })
        .collect();
    if usable.is_empty() {
        return Err(refs_err(
            "truth has no visible frame with corner columns (c0u,c0v,…,c3v)".to_string(),
        ));
    }
    let mut out: Vec<RefFrame> = match selection {
        Selection::Every(n) => {
            if *n == 0 {
                return Err(refs_err("--every must be at least 1".to_string()));
            }
            usable
                .iter()
                .copied()
                .filter(|r| r.frame % n == 0)
                .collect()
        }
        Selection::Distances(ds) => {
            let mut v = Vec::new();
            for &d in ds {
                if !(d.is_finite() && d >= 0.0) {
                    return Err(refs_err(format!(
                        "distance {d} is not a distance in metres"
                    )));
                }
                let best = usable
                    .iter()
                    .filter(|r| r.distance_m >= 0.0)
                    .min_by(|a, b| {
                        (a.distance_m - d)
                            .abs()
                            .total_cmp(&(b.distance_m - d).abs())
                    })
                    .ok_or_else(|| refs_err("truth has no known distances".to_string()))?;
                if !v.iter().any(|r: &RefFrame| r.frame == best.frame) {
                    v.push(*best);
                }
            }
            v
        }
    };
    if out.is_empty() {
        return Err(refs_err(format!(
            "the selection {selection:?} picks no frame among {} usable truth rows",
            usable.len()
        )));
    }
    out.sort_by_key(|r| r.frame);
    Ok(out)
}

/// Crops `image` around `corners` with `margin` times the larger side of the
/// corners' bounding box added on every side, clipped to the image. Returns the
/// crop and the corners in its pixels.
pub fn crop_reference(
    image: &RgbImage,
    corners: &[[f64; 2]; 4],
    margin: f64,
) -> Result<(RgbImage, [[f64; 2]; 4]), VideoError> {
    if !(margin.is_finite() && (0.0..=10.0).contains(&margin)) {
        return Err(refs_err(format!("margin {margin} must be in [0, 10]")));
    }
    if corners.iter().flatten().any(|v| !v.is_finite()) {
        return Err(refs_err("corners are not finite".to_string()));
    }
    let xs = corners.map(|c| c[0]);
    let ys = corners.map(|c| c[1]);
    let (x0, x1) = (
        xs.iter().copied().fold(f64::INFINITY, f64::min),
        xs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let (y0, y1) = (
        ys.iter().copied().fold(f64::INFINITY, f64::min),
        ys.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    let pad = margin * (x1 - x0).max(y1 - y0);
    let (w, h) = (f64::from(image.width()), f64::from(image.height()));
    let cx0 = (x0 - pad).floor().max(0.0);
    let cy0 = (y0 - pad).floor().max(0.0);
    let cx1 = (x1 + pad).ceil().min(w);
    let cy1 = (y1 + pad).ceil().min(h);
    if cx1 - cx0 < 16.0 || cy1 - cy0 < 16.0 {
        return Err(refs_err(format!(
            "the runway ({x0:.0},{y0:.0})–({x1:.0},{y1:.0}) leaves a crop of {:.0}x{:.0} pixels inside the {w}x{h} image (at least 16x16 needed)",
            (cx1 - cx0).max(0.0),
            (cy1 - cy0).max(0.0)
        )));
    }
    let crop = image::imageops::crop_imm(
        image,
        cx0 as u32,
        cy0 as u32,
        (cx1 - cx0) as u32,
        (cy1 - cy0) as u32,
    )
    .to_image();
    let shifted = corners.map(|c| [c[0] - cx0, c[1] - cy0]);
    Ok((crop, shifted))
}

/// Builds the references: reads the chosen frames from `input`, crops them and
/// writes `ref_NN_fFFFFFF.png` and `references.json` into `out_dir`.
/// `progress` is told each reference written.
pub fn build_references(
    input: &FramesInput,
    frames: &[RefFrame],
    margin: f64,
    out_dir: &Path,
    progress: &mut dyn FnMut(&RefFrame, &Path),
) -> Result<References, VideoError> {
    std::fs::create_dir_all(out_dir).map_err(|source| VideoError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut wanted: Vec<RefFrame> = frames.to_vec();
    wanted.sort_by_key(|r| r.frame);
    let mut entries = Vec::with_capacity(wanted.len());
    let mut emit = |i: usize, r: &RefFrame, img: &RgbImage| -> Result<(), VideoError> {
        let (crop, corners) = crop_reference(img, &r.corners, margin)
            .map_err(|e| refs_err(format!("frame {}: {e}", r.frame)))?;
        let file = format!("ref_{i:02}_f{:06}.png", r.frame);
        let path = out_dir.join(&file);
        crop.save(&path).map_err(|e| VideoError::Image {
            path: path.clone(),
            message: e.to_string(),
        })?;
        progress(r, &path);
        entries.push(ReferenceEntry {
            file,
            distance_m: r.distance_m,
            corners: Some(corners),
        });
        Ok(())
    };
    match input {
        FramesInput::Images(files) => {
            for (i, r) in wanted.iter().enumerate() {
                let path = usize::try_from(r.frame)
                    .ok()
                    .and_then(|k| files.get(k))
                    .ok_or_else(|| {
                        refs_err(format!(
                            "frame {} is not among the {} image files",
                            r.frame,
                            files.len()
                        ))
                    })?;
                let img = image::open(path)
                    .map_err(|e| VideoError::Image {
                        path: path.clone(),
                        message: format!("cannot read frame {}: {e}", r.frame),
                    })?
                    .to_rgb8();
                emit(i, r, &img)?;
            }
        }
        FramesInput::Video(path) => {
            let reader = VideoReader::open(path)?;
            let total = reader.frame_count();
            let mut next = 0usize;
            for item in reader {
                if next >= wanted.len() {
                    break;
                }
                let f = item?;
                while next < wanted.len() && wanted[next].frame < f.index {
                    next += 1;
                }
                if next < wanted.len() && wanted[next].frame == f.index {
                    emit(next, &wanted[next], &f.image)?;
                    next += 1;
                }
            }
            if next < wanted.len() {
                return Err(refs_err(format!(
                    "{}: frame {} is past the video's {total} frames",
                    path.display(),
                    wanted[next].frame
                )));
            }
        }
    }
    let refs = References {
        references: entries,
    };
    glidepath_io::write_references(out_dir, &refs).map_err(|e| refs_err(e.to_string()))?;
    Ok(refs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_frames_csv_and_names_bad_fields() {
        let p = Path::new("frames.csv");
        let ok = "frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v,distance_m\n5,1,2,3,4,5,6,7,8,900\n2,1,2,3,4,5,6,7,8,-1\n";
        let v = parse_frames_csv(ok, p).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0].frame, 2);
        assert_eq!(v[1].corners[3], [7.0, 8.0]);
        assert_eq!(v[1].distance_m, 900.0);
        let e = parse_frames_csv("frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u\n", p).unwrap_err();
        assert!(e.to_string().contains("c3v"), "{e}");
        let e = parse_frames_csv(
            "frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v\n1,1,2,3,x,5,6,7,8\n",
            p,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("c1v"),
            "{e}"
        );
        let e =
            parse_frames_csv("frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v\n1,1,2,3,4\n", p).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
    }

    #[test]
    fn crop_keeps_margin_clips_and_shifts_corners() {
        let mut img = RgbImage::new(200, 100);
        img.put_pixel(120, 60, image::Rgb([255, 0, 0]));
        let corners = [[100.0, 70.0], [110.0, 50.0], [130.0, 50.0], [140.0, 70.0]];
        let (crop, c) = crop_reference(&img, &corners, 0.5).unwrap();
        // bbox 100..140 x 50..70, pad 0.5*40 = 20: x 80..160, y 30..90.
        assert_eq!(crop.dimensions(), (80, 60));
        assert_eq!(c[0], [20.0, 40.0]);
        assert_eq!(*crop.get_pixel(40, 30), image::Rgb([255, 0, 0]));
        // Near the border: clipped, corners may leave the crop's top-left at 0.
        let corners = [[-10.0, 95.0], [5.0, 60.0], [40.0, 60.0], [60.0, 95.0]];
        let (crop, c) = crop_reference(&img, &corners, 0.5).unwrap();
        assert_eq!(crop.width(), 95);
        assert_eq!(crop.height(), 100 - 25);
        assert_eq!(c[0], [-10.0, 95.0 - 25.0]);
        // Entirely outside: a clear error.
        let far = [
            [500.0, 500.0],
            [510.0, 490.0],
            [520.0, 490.0],
            [530.0, 500.0],
        ];
        assert!(crop_reference(&img, &far, 0.5).is_err());
    }
}
