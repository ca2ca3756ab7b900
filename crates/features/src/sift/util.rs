//! Small numeric helpers shared by the SIFT stages.

/// `atan2(y, x)` in degrees in `[0, 360)` (what OpenCV's `fastAtan2` returns, exactly).
#[inline]
pub(crate) fn atan2_deg(y: f32, x: f32) -> f32 {
    let a = y.atan2(x).to_degrees();
    let a = if a < 0.0 { a + 360.0 } else { a };
    if a >= 360.0 {
        0.0
    } else {
        a
    }
}
