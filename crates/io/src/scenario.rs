//! A scenario directory as a whole (everything the monitor may read; not
//! `truth.csv`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::error::IoError;
use crate::images::{decode_checked, ImageLimits};
use crate::json::{read_camera, read_references_with, read_runway, scenario_info_for_dir};
use crate::tables::read_telemetry;
use crate::types::{Camera, References, Runway, ScenarioInfo, TelemetryRow};

/// Where a scenario's frames are.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameSource {
    /// `frames/*.png|*.jpg`, in frame order.
    Images(Vec<PathBuf>),
    /// One H.264 MP4.
    Video(PathBuf),
}

/// A scenario directory, read and checked.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The directory.
    pub dir: PathBuf,
    /// `camera.json`.
    pub camera: Camera,
    /// `runway.json`, if present.
    pub runway: Option<Runway>,
    /// `refs/references.json` (every image checked to decode).
    pub references: References,
    /// `telemetry.csv`, if present.
    pub telemetry: Option<Vec<TelemetryRow>>,
    /// The frames.
    pub frames: FrameSource,
    /// `scenario.json`, or the label from the directory name.
    pub info: ScenarioInfo,
}

fn is_image(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .map(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        .unwrap_or(false)
}

/// Lists `frames_dir`'s PNG/JPEG files in frame order. When every file name
/// is a number (`000123.png`), the numbers must run 0, 1, 2, … with none
/// missing or repeated; otherwise files are taken in name order.
pub fn list_frames(frames_dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let rd = std::fs::read_dir(frames_dir).map_err(|e| IoError::file(frames_dir, e))?;
    let mut files = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| IoError::file(frames_dir, e))?;
        let p = entry.path();
        if !is_image(&p) {
            continue;
        }
        if p.is_dir() {
            return Err(IoError::format(&p, "is a directory, not a frame image"));
        }
        if !p.is_file() {
            return Err(IoError::format(
                &p,
                "is not a regular file (a broken link?), not a frame image",
            ));
        }
        files.push(p);
    }
    if files.is_empty() {
        return Err(IoError::format(frames_dir, "no PNG or JPEG frames"));
    }
    files.sort();
    let numbered: Option<Vec<u64>> = files
        .iter()
        .map(|p| p.file_stem()?.to_str()?.parse::<u64>().ok())
        .collect();
    if let Some(nums) = numbered {
        let mut by_num: BTreeMap<u64, &PathBuf> = BTreeMap::new();
        for (n, p) in nums.iter().zip(&files) {
            if let Some(first) = by_num.insert(*n, p) {
                return Err(IoError::format(
                    p,
                    format!("frame {n} is duplicated (also {})", first.display()),
                ));
            }
        }
        for (expected, (n, p)) in by_num.iter().enumerate() {
            if *n != expected as u64 {
                return Err(IoError::format(
                    p,
                    format!("frame {expected} is missing (next file is frame {n})"),
                ));
            }
        }
        return Ok(by_num.into_values().cloned().collect());
    }
    Ok(files)
}

/// Reads an image as RGB and checks its size against the camera, within the
/// default [`ImageLimits`].
pub fn load_image_checked(
    path: &Path,
    camera: &Camera,
    camera_path: &Path,
) -> Result<RgbImage, IoError> {
    load_image_limited(path, camera, camera_path, &ImageLimits::default())
}

/// Reads an image as RGB: its size (from the header, before decoding) must
/// be within `limits` and equal the camera's; a truncated JPEG is an error.
pub fn load_image_limited(
    path: &Path,
    camera: &Camera,
    camera_path: &Path,
    limits: &ImageLimits,
) -> Result<RgbImage, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    let img = decode_checked(path, &bytes, limits, |w, h| {
        check_size(path, w, h, camera, camera_path)
    })?;
    Ok(img.into_rgb8())
}

fn check_size(
    path: &Path,
    width: u32,
    height: u32,
    camera: &Camera,
    camera_path: &Path,
) -> Result<(), IoError> {
    if (width, height) != (camera.width, camera.height) {
        return Err(IoError::ImageSize {
            path: path.to_path_buf(),
            camera: camera_path.to_path_buf(),
            width,
            height,
            expected_width: camera.width,
            expected_height: camera.height,
        });
    }
    Ok(())
}

impl Scenario {
    /// Opens and checks a scenario directory: `camera.json`, optional
    /// `runway.json`, `refs/` (every image must decode), optional
    /// `telemetry.csv` (one row per frame), `frames/` or `video.mp4`
    /// (every frame image's size must match `camera.json`), and
    /// `scenario.json` or the directory name for the label.
    pub fn open(dir: &Path) -> Result<Scenario, IoError> {
        Self::open_with(dir, &ImageLimits::default())
    }

    /// As [`Scenario::open`], with every reference and frame image within `limits`.
    pub fn open_with(dir: &Path, limits: &ImageLimits) -> Result<Scenario, IoError> {
        if !dir.is_dir() {
            return Err(IoError::file(
                dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "not a scenario directory"),
            ));
        }
        let camera_path = dir.join("camera.json");
        let camera = read_camera(&camera_path)?;
        let runway_path = dir.join("runway.json");
        let runway = if runway_path.exists() {
            Some(read_runway(&runway_path)?)
        } else {
            None
        };
        let references = read_references_with(&dir.join("refs"), limits)?;
        let telemetry_path = dir.join("telemetry.csv");
        let telemetry = if telemetry_path.exists() {
            Some(read_telemetry(&telemetry_path)?)
        } else {
            None
        };
        let frames_dir = dir.join("frames");
        let video = dir.join("video.mp4");
        let frames = if frames_dir.is_dir() {
            let files = list_frames(&frames_dir)?;
            for f in &files {
                let (w, h) = image::image_dimensions(f)
                    .map_err(|e| IoError::format(f, format!("cannot read image: {e}")))?;
                limits.check(f, w, h)?;
                check_size(f, w, h, &camera, &camera_path)?;
            }
            if let Some(t) = &telemetry {
                if t.len() != files.len() {
                    return Err(IoError::format(
                        &telemetry_path,
                        format!(
                            "{} rows but {} holds {} frames (one row per frame)",
                            t.len(),
                            frames_dir.display(),
                            files.len()
                        ),
                    ));
                }
            }
            FrameSource::Images(files)
        } else if video.is_file() {
            FrameSource::Video(video)
        } else {
            return Err(IoError::file(
                &frames_dir,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no frames/ directory and no video.mp4",
                ),
            ));
        };
        let info = scenario_info_for_dir(dir)?;
        Ok(Scenario {
            dir: dir.to_path_buf(),
            camera,
            runway,
            references,
            telemetry,
            frames,
            info,
        })
    }

    /// Path of `camera.json`.
    pub fn camera_path(&self) -> PathBuf {
        self.dir.join("camera.json")
    }

    /// Path of `refs/`.
    pub fn refs_dir(&self) -> PathBuf {
        self.dir.join("refs")
    }

    /// Reads a frame image and checks its size against `camera.json`.
    pub fn load_frame_image(&self, path: &Path) -> Result<RgbImage, IoError> {
        load_image_checked(path, &self.camera, &self.camera_path())
    }

    /// Number of frames when they are images (`None` for a video).
    pub fn image_count(&self) -> Option<usize> {
        match &self.frames {
            FrameSource::Images(v) => Some(v.len()),
            FrameSource::Video(_) => None,
        }
    }
}
