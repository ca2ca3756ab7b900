//! The errors of this crate.

use std::path::PathBuf;

/// Everything that can go wrong reading, writing or annotating video.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// The file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The MP4 container could not be parsed.
    #[error("{path}: not a readable MP4 file: {message}")]
    Container {
        /// The file.
        path: PathBuf,
        /// What the demuxer said.
        message: String,
    },
    /// The file has no H.264 video track.
    #[error("{path}: no H.264 (avc1) video track{detail}")]
    NoVideoTrack {
        /// The file.
        path: PathBuf,
        /// Which tracks there are, for the message.
        detail: String,
    },
    /// A sample could not be read from the file (truncated or damaged).
    #[error("{path}: frame {frame} (sample {sample}): cannot read sample: {message}")]
    Sample {
        /// The file.
        path: PathBuf,
        /// Frame number in decode order, from 0.
        frame: u64,
        /// Sample number in the MP4 track, from 1.
        sample: u32,
        /// What went wrong.
        message: String,
    },
    /// A sample was read but did not decode to a picture.
    #[error("{path}: frame {frame} (sample {sample}): H.264 decode failed: {message}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Frame number in decode order, from 0.
        frame: u64,
        /// Sample number in the MP4 track, from 1.
        sample: u32,
        /// What the decoder said.
        message: String,
    },
    /// Encoding a frame failed.
    #[error("{path}: frame {frame}: H.264 encode failed: {message}")]
    Encode {
        /// The output file.
        path: PathBuf,
        /// Frame number, from 0.
        frame: u64,
        /// What the encoder said.
        message: String,
    },
    /// A frame given to a writer does not have the writer's size.
    #[error("{path}: frame {frame} is {got_w}x{got_h}, the video is {want_w}x{want_h}")]
    FrameSize {
        /// The output.
        path: PathBuf,
        /// Frame number, from 0.
        frame: u64,
        /// Width given.
        got_w: u32,
        /// Height given.
        got_h: u32,
        /// Width expected.
        want_w: u32,
        /// Height expected.
        want_h: u32,
    },
    /// A timestamp given to a writer is not finite or not after the previous one.
    #[error("{path}: frame {frame}: bad timestamp {time_s} s: {message}")]
    Timestamp {
        /// The output.
        path: PathBuf,
        /// Frame number, from 0.
        frame: u64,
        /// The timestamp, seconds.
        time_s: f64,
        /// Why it is bad.
        message: String,
    },
    /// A parameter is out of range (size, frame rate, ...).
    #[error("{0}")]
    InvalidArgument(String),
    /// A PNG frame could not be written.
    #[error("{path}: cannot write image: {message}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What the encoder said.
        message: String,
    },
    /// Building references failed (bad frames list, frame missing, crop empty, ...).
    #[error("{0}")]
    Refs(String),
    /// A part of this crate that is not built yet.
    #[error("glidepath-video: {0} is not built yet")]
    NotBuilt(&'static str),
}
