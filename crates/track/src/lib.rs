//! Correlation-filter trackers behind one trait: CSRT (CSR-DCF), KCF and MOSSE.

use image::RgbImage;

/// Errors of this crate.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// The initial box is empty or outside the image.
    #[error("bad initial box: {0}")]
    BadBox(String),
    /// A frame's size differs from the frame the tracker started on.
    #[error("frame is {got_w}x{got_h}, tracker started on {want_w}x{want_h}")]
    FrameSize {
        /// Width of this frame.
        got_w: u32,
        /// Height of this frame.
        got_h: u32,
        /// Width of the first frame.
        want_w: u32,
        /// Height of the first frame.
        want_h: u32,
    },
    /// `update` was called before `init`.
    #[error("tracker not initialised")]
    NotInitialised,
}

/// An axis-aligned box in pixels: top-left corner and size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left, pixels.
    pub x: f32,
    /// Top, pixels.
    pub y: f32,
    /// Width, pixels.
    pub w: f32,
    /// Height, pixels.
    pub h: f32,
}

/// What a tracker reports for a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOutput {
    /// The box in this frame.
    pub rect: Rect,
    /// Confidence (peak-to-sidelobe ratio or equivalent; larger is better).
    pub confidence: f32,
    /// Whether the target is judged lost in this frame.
    pub lost: bool,
}

/// A single-target tracker.
pub trait Tracker: Send {
    /// Starts tracking `rect` in `frame`.
    fn init(&mut self, frame: &RgbImage, rect: Rect) -> Result<(), TrackError>;
    /// Finds the target in the next frame.
    fn update(&mut self, frame: &RgbImage) -> Result<TrackOutput, TrackError>;
    /// A short name: `csrt`, `kcf` or `mosse`.
    fn name(&self) -> &'static str;
}

/// Which tracker to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackerKind {
    /// CSR-DCF with channel and spatial reliability.
    Csrt,
    /// Kernelised correlation filter.
    Kcf,
    /// Minimum output sum of squared error filter.
    Mosse,
}
