//! The pinhole camera with OpenCV's radial-tangential distortion.

use crate::GuidanceError;
use glidepath_io::Camera;

/// Intrinsics and distortion of a [`Camera`], ready for projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Focal length x, pixels.
    pub fx: f64,
    /// Focal length y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3]`; all zero without distortion.
    pub dist: [f64; 5],
}

impl Lens {
    /// The lens of `camera`; an error if the intrinsics are not finite or the focal lengths not positive.
    pub fn new(camera: &Camera) -> Result<Lens, GuidanceError> {
        let dist = camera.distortion.unwrap_or([0.0; 5]);
        let vals = [camera.fx, camera.fy, camera.cx, camera.cy];
        if vals.iter().chain(dist.iter()).any(|v| !v.is_finite()) {
            return Err(GuidanceError::BadCamera(
                "intrinsics or distortion not finite".into(),
            ));
        }
        if camera.fx <= 0.0 || camera.fy <= 0.0 {
            return Err(GuidanceError::BadCamera(format!(
                "focal lengths must be positive (fx {}, fy {})",
                camera.fx, camera.fy
            )));
        }
        Ok(Lens {
            fx: camera.fx,
            fy: camera.fy,
            cx: camera.cx,
            cy: camera.cy,
            dist,
        })
    }

    fn has_distortion(&self) -> bool {
        self.dist.iter().any(|&d| d != 0.0)
    }

    /// Apply the distortion to an ideal normalised point `(x, y)` (= `X/Z, Y/Z`).
    pub fn distort(&self, x: f64, y: f64) -> (f64, f64) {
        let [k1, k2, p1, p2, k3] = self.dist;
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
        let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        (xd, yd)
    }

    /// Normalised (ideal) point to pixel.
    pub fn normalised_to_pixel(&self, x: f64, y: f64) -> [f64; 2] {
        let (xd, yd) = self.distort(x, y);
        [self.cx + self.fx * xd, self.cy + self.fy * yd]
    }

    /// Pixel to ideal normalised point, inverting the distortion by Newton's
    /// method; an error when the inversion does not converge (pixel far
    /// outside the region where the distortion model is monotonic).
    pub fn pixel_to_normalised(&self, u: f64, v: f64) -> Result<(f64, f64), GuidanceError> {
        let xd = (u - self.cx) / self.fx;
        let yd = (v - self.cy) / self.fy;
        if !self.has_distortion() {
            return Ok((xd, yd));
        }
        let (mut x, mut y) = (xd, yd);
        for _ in 0..50 {
            let (fx, fy) = self.distort(x, y);
            let (ex, ey) = (fx - xd, fy - yd);
            if ex.abs() < 1e-13 && ey.abs() < 1e-13 {
                break;
            }
            // numerical Jacobian of distort
            let h = 1e-7;
            let (ax, ay) = self.distort(x + h, y);
            let (bx, by) = self.distort(x, y + h);
            let (j00, j10) = ((ax - fx) / h, (ay - fy) / h);
            let (j01, j11) = ((bx - fx) / h, (by - fy) / h);
            let det = j00 * j11 - j01 * j10;
            if !det.is_finite() || det.abs() < 1e-9 {
                break;
            }
            x -= (j11 * ex - j01 * ey) / det;
            y -= (-j10 * ex + j00 * ey) / det;
        }
        let (fx, fy) = self.distort(x, y);
        let err_px = ((fx - xd) * self.fx).hypot((fy - yd) * self.fy);
        if !x.is_finite() || !y.is_finite() || err_px > 1e-3 {
            return Err(GuidanceError::Undistort { u, v });
        }
        Ok((x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(d: Option<[f64; 5]>) -> Camera {
        Camera {
            width: 1280,
            height: 720,
            fx: 1000.0,
            fy: 1010.0,
            cx: 640.0,
            cy: 360.0,
            static_point: [640.0, 360.0],
            distortion: d,
        }
    }

    #[test]
    fn undistort_inverts_distort() {
        let lens = Lens::new(&cam(Some([-0.12, 0.03, 0.001, -0.0005, 0.0]))).unwrap();
        for &(x, y) in &[(0.0, 0.0), (0.3, -0.2), (-0.6, 0.35), (0.1, 0.34)] {
            let p = lens.normalised_to_pixel(x, y);
            let (bx, by) = lens.pixel_to_normalised(p[0], p[1]).unwrap();
            assert!(
                (bx - x).abs() < 1e-9 && (by - y).abs() < 1e-9,
                "{x} {y} -> {bx} {by}"
            );
        }
    }

    #[test]
    fn no_distortion_is_pinhole() {
        let lens = Lens::new(&cam(None)).unwrap();
        assert_eq!(lens.normalised_to_pixel(0.1, -0.2), [740.0, 360.0 - 202.0]);
    }

    #[test]
    fn bad_camera_rejected() {
        let mut c = cam(None);
        c.fx = f64::NAN;
        assert!(Lens::new(&c).is_err());
        c.fx = -3.0;
        assert!(Lens::new(&c).is_err());
    }
}
