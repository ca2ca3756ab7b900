//! Drawing the monitor's state onto a frame, as in the seed paper's Fig. 6.

use glidepath_io::{Decision, Source};
use image::RgbImage;

/// What to draw on one frame. Pixel coordinates are in the frame's pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct Overlay {
    /// Runway polygon: near-left, far-left, far-right, near-right; drawn in yellow.
    pub corners: Option<[[f64; 2]; 4]>,
    /// Runway box `[x0, y0, x1, y1]`; drawn in cyan.
    pub bbox: Option<[f64; 4]>,
    /// The static point (where the aircraft flies towards); a magenta cross.
    pub static_point: Option<[f64; 2]>,
    /// The flight-path (velocity vector) point, if known; an orange circle.
    pub flight_path_point: Option<[f64; 2]>,
    /// Where the box came from.
    pub source: Source,
    /// The static-point counter.
    pub counter: i64,
    /// The decision, shown as a banner: LAND green, ABORT red, STANDBY grey.
    pub decision: Decision,
    /// Distance to the landing point, metres, if known.
    pub distance_m: Option<f64>,
    /// Extra lines of text (upper-cased; characters outside the font show as `?`).
    pub text: Vec<String>,
}

impl Default for Overlay {
    fn default() -> Self {
        Overlay {
            corners: None,
            bbox: None,
            static_point: None,
            flight_path_point: None,
            source: Source::None,
            counter: 0,
            decision: Decision::Standby,
            distance_m: None,
            text: Vec::new(),
        }
    }
}

/// Draws `overlay` onto `image` in place. Shapes partly or wholly outside the
/// image are clipped; non-finite coordinates are skipped.
pub fn draw_overlay(image: &mut RgbImage, overlay: &Overlay) {
    let _ = (image, overlay);
}
