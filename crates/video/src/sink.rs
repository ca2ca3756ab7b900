//! Where annotated frames go: `--annotate out.mp4`, `--annotate DIR` or
//! `--annotate rtp://HOST:PORT`.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::rtp_out::{RtpSender, RtpStats};
use crate::{VideoError, VideoWriter};

/// The destination of annotated frames.
pub enum AnnotateSink {
    /// An H.264 MP4 file.
    Video(Box<VideoWriter>),
    /// A directory of PNG frames named `000000.png`, `000001.png`, ...
    Frames {
        /// The directory.
        dir: PathBuf,
        /// Frames written so far.
        written: u64,
    },
    /// H.264 over RTP to a UDP address.
    Rtp(Box<RtpSender>),
}

impl AnnotateSink {
    /// A target ending in `.mp4` (any case) is a video file, anything else a PNG
    /// directory (created if missing). `fps` is the nominal rate of a video.
    pub fn create(
        target: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<AnnotateSink, VideoError> {
        let target = target.as_ref();
        let is_mp4 = target
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| e.eq_ignore_ascii_case("mp4"));
        if is_mp4 {
            Ok(AnnotateSink::Video(Box::new(VideoWriter::create(
                target, width, height, fps,
            )?)))
        } else {
            std::fs::create_dir_all(target).map_err(|source| VideoError::Io {
                path: target.to_path_buf(),
                source,
            })?;
            Ok(AnnotateSink::Frames {
                dir: target.to_path_buf(),
                written: 0,
            })
        }
    }

    /// Sends the frames to `url` (`rtp://HOST:PORT`) as RTP/H.264, writing
    /// the stream's SDP to `sdp` if given.
    pub fn rtp(
        url: &str,
        width: u32,
        height: u32,
        fps: f64,
        sdp: Option<&Path>,
    ) -> Result<AnnotateSink, VideoError> {
        Ok(AnnotateSink::Rtp(Box::new(RtpSender::create(
            url, width, height, fps, sdp,
        )?)))
    }

    /// What an RTP sink sent so far, and its last send error.
    pub fn rtp_stats(&self) -> Option<(RtpStats, Option<String>)> {
        match self {
            AnnotateSink::Rtp(s) => Some((s.stats(), s.last_send_error().map(String::from))),
            _ => None,
        }
    }

    /// Writes one annotated frame with frame number `index`, shown at `time_s`.
    pub fn write(&mut self, index: u64, image: &RgbImage, time_s: f64) -> Result<(), VideoError> {
        match self {
            AnnotateSink::Video(w) => w.write(image, time_s),
            AnnotateSink::Rtp(s) => s.write(image, time_s),
            AnnotateSink::Frames { dir, written } => {
                let path = dir.join(format!("{index:06}.png"));
                image.save(&path).map_err(|e| VideoError::Image {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                *written += 1;
                Ok(())
            }
        }
    }

    /// Finishes the output (writes the MP4 index, ends an RTP stream) and
    /// returns where it went.
    pub fn finish(self) -> Result<PathBuf, VideoError> {
        match self {
            AnnotateSink::Video(w) => {
                let path = w.path().to_path_buf();
                w.finish()?;
                Ok(path)
            }
            AnnotateSink::Frames { dir, .. } => Ok(dir),
            AnnotateSink::Rtp(s) => {
                let to = format!("rtp://{}", s.destination());
                s.finish()?;
                Ok(PathBuf::from(to))
            }
        }
    }
}
