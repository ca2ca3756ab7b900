//! MP4/H.264 input.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::VideoError;

/// One decoded frame.
#[derive(Debug, Clone)]
pub struct VideoFrame {
    /// Frame number in presentation order, from 0.
    pub index: u64,
    /// Presentation time from the container, seconds.
    pub time_s: f64,
    /// The picture.
    pub image: RgbImage,
}

/// Reads the H.264 video track of an MP4 file frame by frame.
///
/// As an iterator it yields `Ok(frame)` in presentation order. When a sample is
/// missing (truncated file) or does not decode, it yields one `Err` naming the
/// frame and sample, after all frames decoded before it, and then ends.
pub struct VideoReader {
    path: PathBuf,
    width: u32,
    height: u32,
    times: Vec<f64>,
}

impl VideoReader {
    /// Opens `path` and reads the container's index (no frame is decoded yet).
    pub fn open(path: impl AsRef<Path>) -> Result<VideoReader, VideoError> {
        let _ = path.as_ref().to_path_buf();
        Err(VideoError::NotBuilt("VideoReader::open"))
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frame width, pixels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Frame height, pixels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of video samples (frames) the container lists.
    pub fn frame_count(&self) -> usize {
        self.times.len()
    }

    /// Presentation times of all frames in presentation order, seconds, from the container.
    pub fn timestamps(&self) -> &[f64] {
        &self.times
    }
}

impl Iterator for VideoReader {
    type Item = Result<VideoFrame, VideoError>;

    fn next(&mut self) -> Option<Self::Item> {
        None
    }
}
