//! Correlation-filter trackers behind one trait: CSRT (CSR-DCF), KCF and MOSSE.
//!
//! `create(TrackerKind::Csrt)` gives a boxed [`Tracker`]; `init` it on the first frame with the
//! target box, then `update` it frame by frame. Each update reports the box, a confidence
//! (peak-to-sidelobe ratio of the correlation response) and whether the target is judged lost.
//! Only confident frames update the model; a short run of low-confidence frames (a partial
//! occlusion) is bridged by predicting the box, and the target is reported lost only when low
//! confidence lasts (or at once on a flat, black or saturated patch).

// Index loops are the clearest form for the numerical kernels here.
#![allow(clippy::needless_range_loop)]

mod common;
mod csrt;
mod features;
pub mod fft;
mod kcf;
mod mosse;
pub mod planar;
mod scale;

pub use csrt::{Csrt, CsrtParams};
pub use features::FeatureSet;
pub use kcf::{Kcf, KcfParams};
pub use mosse::{Mosse, MosseParams};
pub use planar::{FrameCrop, PlanarOutput, PlanarParams, PlanarTracker};
pub use scale::ScaleParams;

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
    /// A crop of a frame does not lie inside the frame.
    #[error("bad crop: {0}")]
    BadCrop(String),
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

impl TrackerKind {
    /// Parses `csrt`, `kcf` or `mosse` (case-insensitive).
    pub fn parse(s: &str) -> Option<TrackerKind> {
        match s.to_ascii_lowercase().as_str() {
            "csrt" | "csr-dcf" => Some(TrackerKind::Csrt),
            "kcf" => Some(TrackerKind::Kcf),
            "mosse" => Some(TrackerKind::Mosse),
            _ => None,
        }
    }
}

/// A tracker of this kind with default parameters.
pub fn create(kind: TrackerKind) -> Box<dyn Tracker> {
    match kind {
        TrackerKind::Csrt => Box::new(Csrt::new(CsrtParams::default())),
        TrackerKind::Kcf => Box::new(Kcf::new(KcfParams::default())),
        TrackerKind::Mosse => Box::new(Mosse::new(MosseParams::default())),
    }
}

impl Rect {
    /// Centre (x, y).
    pub fn center(&self) -> (f32, f32) {
        (self.x + self.w * 0.5, self.y + self.h * 0.5)
    }

    /// Intersection over union with another box (0 when either is empty).
    pub fn iou(&self, o: &Rect) -> f32 {
        let ix = (self.x + self.w).min(o.x + o.w) - self.x.max(o.x);
        let iy = (self.y + self.h).min(o.y + o.h) - self.y.max(o.y);
        let inter = ix.max(0.0) * iy.max(0.0);
        let uni = self.w.max(0.0) * self.h.max(0.0) + o.w.max(0.0) * o.h.max(0.0) - inter;
        if uni > 0.0 {
            inter / uni
        } else {
            0.0
        }
    }
}
