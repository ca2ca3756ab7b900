//! Following the runway's plane between detections with the planar tracker.
//!
//! A detection gives the map from the winning reference's polygon space to
//! the frame. The planar tracker follows the ground from that frame on, so the
//! map to any later frame is the tracker's homography composed with the
//! detection's, and the runway polygon (clipped where it passes beneath the
//! camera) comes out exactly as it would from a detection, perspective
//! included, instead of a box of fixed shape.

use glidepath_track::{FrameCrop, PlanarParams, PlanarTracker};
use image::RgbImage;

use crate::geometry::BBox;
use crate::monitor::compose;
use crate::raster::gray_crop;

type M3 = [[f64; 3]; 3];

/// A running plane track, in full-resolution pixels.
pub(crate) struct PlaneTrack {
    tracker: PlanarTracker,
    /// The tracker runs on frames box-downscaled by this factor.
    scale: u32,
    /// Polygon space → the frame the track started on, and the sign of w in front.
    h0: M3,
    w_sign: f64,
}

/// Where the plane track puts the runway in a frame.
pub(crate) struct PlaneStep {
    /// Polygon space → this frame (full-resolution pixels).
    pub h: M3,
    /// The sign of w in front of the camera.
    pub w_sign: f64,
    /// The tracked region's box in this frame (for references without corners).
    pub bbox: BBox,
    /// Corners that agree with the plane's motion.
    pub inliers: usize,
    /// Corners that survived the flow.
    pub tracked: usize,
}

impl PlaneTrack {
    /// Starts on `img` around the detected runway box `bbox`, given the
    /// detection's map `h0` from polygon space (sign `w_sign`). The frame is
    /// downscaled so its longer side is at most `max_px`. `None` when the ground
    /// around the runway has too few corners to follow (fog, a blank frame).
    pub(crate) fn start(
        img: &RgbImage,
        bbox: &BBox,
        h0: M3,
        w_sign: f64,
        max_px: u32,
    ) -> Option<PlaneTrack> {
        let (w, h) = img.dimensions();
        let scale = w.max(h).div_ceil(max_px.max(16)).clamp(1, 8);
        let f = scale as f64;
        let quad = [
            [bbox[0] / f, bbox[1] / f],
            [bbox[2] / f, bbox[1] / f],
            [bbox[2] / f, bbox[3] / f],
            [bbox[0] / f, bbox[3] / f],
        ];
        let mut tracker = PlanarTracker::new(PlanarParams::default());
        // Only the part of the frame the tracker reads is converted to grey.
        let (tw, th) = (w / scale, h / scale);
        let win = tracker.start_window(&quad, tw, th)?;
        let gray = gray_crop(
            img,
            win[0] * scale,
            win[1] * scale,
            win[2] * scale,
            win[3] * scale,
            scale,
        );
        let crop = FrameCrop {
            image: &gray,
            x: win[0],
            y: win[1],
            frame_w: tw,
            frame_h: th,
        };
        tracker.init_crop(&crop, quad).ok()?;
        Some(PlaneTrack {
            tracker,
            scale,
            h0,
            w_sign,
        })
    }

    /// Follows the plane into `img`; `None` when the track is lost.
    pub(crate) fn follow(&mut self, img: &RgbImage) -> Option<PlaneStep> {
        let (w, h) = img.dimensions();
        let s = self.scale;
        let win = self.tracker.next_window()?;
        let gray = gray_crop(img, win[0] * s, win[1] * s, win[2] * s, win[3] * s, s);
        let crop = FrameCrop {
            image: &gray,
            x: win[0],
            y: win[1],
            frame_w: w / s,
            frame_h: h / s,
        };
        let out = self.tracker.update_crop(&crop).ok()?;
        if out.lost {
            return None;
        }
        let f = self.scale as f64;
        // Full-resolution map: S · H · S⁻¹ with S = diag(f, f, 1).
        let mut t = out.homography;
        for (i, row) in t.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let si = if i < 2 { f } else { 1.0 };
                let sj = if j < 2 { 1.0 / f } else { 1.0 };
                *v *= si * sj;
            }
        }
        Some(PlaneStep {
            h: compose(&t, &self.h0),
            w_sign: self.w_sign,
            bbox: out.bbox.map(|v| v * f),
            inliers: out.inliers,
            tracked: out.tracked,
        })
    }
}

/// A plane track's confidence in [0, 1): the agreeing fraction of the tracked
/// corners, discounted when few corners carry the fit.
pub(crate) fn plane_confidence(step: &PlaneStep) -> f64 {
    if step.tracked == 0 {
        return 0.0;
    }
    let agree = step.inliers as f64 / step.tracked as f64;
    let support = step.inliers as f64 / (step.inliers as f64 + 20.0);
    agree * support
}
