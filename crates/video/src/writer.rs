//! H.264 encoding into MP4.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::VideoError;

/// Encoder settings of a [`VideoWriter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterOptions {
    /// Nominal frame rate (the encoder's rate control uses it); timestamps come from `write`.
    pub fps: f64,
    /// Target bit rate, bits per second; `None` picks one from the frame size and rate.
    pub bitrate_bps: Option<u32>,
    /// A key frame every this many frames.
    pub keyframe_interval: u32,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            fps: 30.0,
            bitrate_bps: None,
            keyframe_interval: 60,
        }
    }
}

/// Encodes RGB frames as H.264 (OpenH264) into an MP4 file with the given timestamps.
pub struct VideoWriter {
    path: PathBuf,
    width: u32,
    height: u32,
    frames: u64,
}

impl VideoWriter {
    /// Creates `path` for `width`×`height` frames at nominally `fps` frames per second.
    pub fn create(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<VideoWriter, VideoError> {
        Self::with_options(
            path,
            width,
            height,
            WriterOptions {
                fps,
                ..WriterOptions::default()
            },
        )
    }

    /// Creates `path` with explicit encoder settings.
    pub fn with_options(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        options: WriterOptions,
    ) -> Result<VideoWriter, VideoError> {
        let _ = (path.as_ref(), width, height, options);
        Err(VideoError::NotBuilt("VideoWriter"))
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frame size, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Encodes one frame shown at `time_s` seconds (strictly increasing).
    pub fn write(&mut self, image: &RgbImage, time_s: f64) -> Result<(), VideoError> {
        let _ = (image, time_s);
        Err(VideoError::NotBuilt("VideoWriter::write"))
    }

    /// Writes the index and closes the file. Without it the file is not playable.
    pub fn finish(self) -> Result<(), VideoError> {
        Err(VideoError::NotBuilt("VideoWriter::finish"))
    }
}
