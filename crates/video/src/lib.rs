//! glidepath-video: H.264/MP4 flights in, annotated review video out.
//!
//! - [`VideoReader`] demuxes an MP4 file (the `mp4` crate) and decodes its H.264
//!   track (OpenH264, built from source by cargo), yielding [`VideoFrame`]s in
//!   presentation order with timestamps taken from the container.
//! - [`VideoWriter`] encodes RGB frames with OpenH264 and muxes them into an MP4
//!   file with the timestamps given.
//! - [`annotate`] draws the monitor's state onto a frame (the seed paper's Fig. 6),
//!   and [`AnnotateSink`] sends annotated frames to an MP4 file, a PNG directory
//!   or, as RTP/H.264 over UDP ([`rtp_out`]), to a player such as QGroundControl.
//! - [`refs`] turns frames of a prior flight into a reference library.

mod error;
mod index;
mod reader;
mod sink;
mod writer;
mod yuv;

pub mod annotate;
pub mod font;
pub mod refs;
pub mod rtp_out;

pub use error::VideoError;
pub use reader::{VideoFrame, VideoReader};
pub use sink::AnnotateSink;
pub use writer::{VideoWriter, WriterOptions};
