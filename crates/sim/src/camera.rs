//! The pinhole camera fixed to the airframe, and the aircraft pose.
//!
//! World frame: the runway frame (`x` along the landing direction, `y` left,
//! `z` up, origin at the landing point). Body frame: forward, right, down.
//! Camera frame (OpenCV): right, down, forward. The camera looks along the
//! body's nose, pitched down by a fixed mount angle.

use glidepath_io::Camera;

/// A 3×3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

/// `m · v`.
pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

/// `mᵀ · v`.
pub fn mat_t_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

/// Aircraft position and attitude in the runway frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position `[x, y, z]`, metres (the camera sits here).
    pub pos: [f64; 3],
    /// Roll, degrees, right wing down positive.
    pub roll_deg: f64,
    /// Pitch, degrees, nose up positive.
    pub pitch_deg: f64,
    /// Yaw relative to the runway heading, degrees, clockwise (to the right) positive.
    pub yaw_deg: f64,
}

/// Body (forward, right, down) to runway-frame rotation for an attitude.
pub fn body_to_world(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Mat3 {
    let (sf, cf) = roll_deg.to_radians().sin_cos();
    let (st, ct) = pitch_deg.to_radians().sin_cos();
    let (sp, cp) = yaw_deg.to_radians().sin_cos();
    let rz = [[cp, -sp, 0.0], [sp, cp, 0.0], [0.0, 0.0, 1.0]];
    let ry = [[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]];
    let rx = [[1.0, 0.0, 0.0], [0.0, cf, -sf], [0.0, sf, cf]];
    // body -> runway-aligned forward/right/down, then flip to forward/left/up
    let frd = mul(&rz, &mul(&ry, &rx));
    let flip = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
    mul(&flip, &frd)
}

/// Camera (right, down, forward) to body rotation for a mount pitched down by `mount_deg`.
pub fn camera_to_body(mount_deg: f64) -> Mat3 {
    let (s, c) = mount_deg.to_radians().sin_cos();
    // columns: camera x = body right, camera y = (-s, 0, c), camera z = (c, 0, s)
    [[0.0, -s, c], [1.0, 0.0, 0.0], [0.0, c, s]]
}

/// A camera placed in the world.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Camera centre, runway frame.
    pub centre: [f64; 3],
    /// Camera-to-world rotation (columns: camera right, down, forward in world).
    pub rot: Mat3,
    /// Intrinsics `fx, fy, cx, cy`.
    pub k: [f64; 4],
    /// Image size.
    pub size: [u32; 2],
}

impl View {
    /// The view of `camera` mounted `mount_deg` down on an aircraft at `pose`.
    pub fn new(camera: &Camera, mount_deg: f64, pose: &Pose) -> View {
        let rot = mul(
            &body_to_world(pose.roll_deg, pose.pitch_deg, pose.yaw_deg),
            &camera_to_body(mount_deg),
        );
        View {
            centre: pose.pos,
            rot,
            k: [camera.fx, camera.fy, camera.cx, camera.cy],
            size: [camera.width, camera.height],
        }
    }

    /// World point to camera coordinates (right, down, forward).
    pub fn to_camera(&self, p: [f64; 3]) -> [f64; 3] {
        mat_t_vec(
            &self.rot,
            [
                p[0] - self.centre[0],
                p[1] - self.centre[1],
                p[2] - self.centre[2],
            ],
        )
    }

    /// Camera coordinates to pixel; `None` behind the camera.
    pub fn camera_to_pixel(&self, c: [f64; 3]) -> Option<[f64; 2]> {
        if c[2] <= 1e-6 {
            return None;
        }
        Some([
            self.k[2] + self.k[0] * c[0] / c[2],
            self.k[3] + self.k[1] * c[1] / c[2],
        ])
    }

    /// World point to pixel (pixel centres at integer coordinates); `None` behind the camera.
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        self.camera_to_pixel(self.to_camera(p))
    }

    /// World direction of the ray through pixel `(u, v)` (not normalised).
    pub fn ray(&self, u: f64, v: f64) -> [f64; 3] {
        mat_vec(
            &self.rot,
            [
                (u - self.k[2]) / self.k[0],
                (v - self.k[3]) / self.k[1],
                1.0,
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam() -> Camera {
        Camera {
            width: 640,
            height: 360,
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 180.0,
            static_point: [320.0, 180.0],
            distortion: None,
        }
    }

    #[test]
    fn level_camera_looks_along_x() {
        let v = View::new(
            &cam(),
            0.0,
            &Pose {
                pos: [0.0, 0.0, 10.0],
                roll_deg: 0.0,
                pitch_deg: 0.0,
                yaw_deg: 0.0,
            },
        );
        let p = v.project([100.0, 0.0, 10.0]).unwrap();
        assert!((p[0] - 320.0).abs() < 1e-9 && (p[1] - 180.0).abs() < 1e-9);
        // a point to the left (+y) appears left in the image, a point below appears lower
        let l = v.project([100.0, 10.0, 10.0]).unwrap();
        assert!(l[0] < 320.0);
        let d = v.project([100.0, 0.0, 0.0]).unwrap();
        assert!(d[1] > 180.0);
    }

    #[test]
    fn yaw_right_moves_scene_left_and_pitch_down_moves_it_up() {
        let base = Pose {
            pos: [0.0, 0.0, 10.0],
            roll_deg: 0.0,
            pitch_deg: 0.0,
            yaw_deg: 0.0,
        };
        let right = Pose {
            yaw_deg: 5.0,
            ..base
        };
        let p = View::new(&cam(), 0.0, &right)
            .project([100.0, 0.0, 10.0])
            .unwrap();
        assert!(p[0] < 320.0);
        let mounted = View::new(&cam(), 5.0, &base)
            .project([100.0, 0.0, 10.0])
            .unwrap();
        assert!(mounted[1] < 180.0);
        let expect = 180.0 - 600.0 * 5f64.to_radians().tan();
        assert!((mounted[1] - expect).abs() < 1e-6);
        // right wing down: the horizon tilts, a point on the right appears higher
        let rolled = Pose {
            roll_deg: 10.0,
            ..base
        };
        let q = View::new(&cam(), 0.0, &rolled)
            .project([100.0, -20.0, 10.0])
            .unwrap();
        assert!(q[1] < 180.0);
    }

    #[test]
    fn ray_and_projection_agree() {
        let pose = Pose {
            pos: [-500.0, 3.0, 40.0],
            roll_deg: 3.0,
            pitch_deg: -2.0,
            yaw_deg: 4.0,
        };
        let v = View::new(&cam(), 6.0, &pose);
        let d = v.ray(100.0, 300.0);
        let t = -pose.pos[2] / d[2];
        let g = [pose.pos[0] + t * d[0], pose.pos[1] + t * d[1], 0.0];
        let p = v.project(g).unwrap();
        assert!((p[0] - 100.0).abs() < 1e-6 && (p[1] - 300.0).abs() < 1e-6);
    }
}
