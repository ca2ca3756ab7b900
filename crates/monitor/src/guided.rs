//! Guided matching: a camera pose hypothesis (from RANSAC on the ratio-test
//! matches) projects every reference keypoint that lies on the runway plane
//! into the frame, and each takes the frame keypoint near its projection whose
//! descriptor is nearest, if that one is clearly nearer than the other frame
//! keypoints around it.
//!
//! Lowe's ratio test compares a keypoint's best match against its second best
//! over the whole frame. In haze or rain, or far out, where descriptors are
//! degraded and the frame is full of similar texture, most correct matches fail
//! it, and a runway seen through 5–7 surviving inliers is rejected as too weak.
//! Once a pose is known to within a few pixels, the competition is only the
//! handful of keypoints within that radius, so the same correct matches pass a
//! local test. A wrong hypothesis gains little: its projections land on
//! unrelated keypoints whose descriptors are far. The caller refits the pose on
//! the guided correspondences and applies every check to the result.

use glidepath_features::Groups;
use glidepath_guidance::Lens;

use crate::plane::{Ground, PlanePose};

/// Frame keypoints bucketed in square cells, for radius queries.
pub(crate) struct FrameGrid {
    cell: f64,
    cols: usize,
    rows: usize,
    /// `start[c]..start[c + 1]` indexes `items` for cell `c`.
    start: Vec<u32>,
    items: Vec<u32>,
}

impl FrameGrid {
    /// Buckets `points` (pixels, non-negative) in cells of `cell` pixels.
    pub(crate) fn new(points: &[[f64; 2]], cell: f64) -> FrameGrid {
        let cell = if cell.is_finite() && cell >= 1.0 {
            cell
        } else {
            1.0
        };
        let (mut mx, mut my) = (0.0f64, 0.0f64);
        for p in points {
            if p[0].is_finite() && p[1].is_finite() {
                mx = mx.max(p[0]);
                my = my.max(p[1]);
            }
        }
        let cols = ((mx / cell) as usize + 1).min(4096);
        let rows = ((my / cell) as usize + 1).min(4096);
        let cell_of = |p: &[f64; 2]| -> Option<usize> {
            if !(p[0] >= 0.0 && p[1] >= 0.0) {
                return None;
            }
            let (c, r) = ((p[0] / cell) as usize, (p[1] / cell) as usize);
            (c < cols && r < rows).then_some(r * cols + c)
        };
        let mut count = vec![0u32; cols * rows + 1];
        for p in points {
            if let Some(c) = cell_of(p) {
                count[c + 1] += 1;
            }
        }
        for c in 1..count.len() {
            count[c] += count[c - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; count[cols * rows] as usize];
        for (i, p) in points.iter().enumerate() {
            if let Some(c) = cell_of(p) {
                items[fill[c] as usize] = i as u32;
                fill[c] += 1;
            }
        }
        FrameGrid {
            cell,
            cols,
            rows,
            start: count,
            items,
        }
    }

    /// Calls `f` with the index of every point in the cells that a disc of
    /// radius `r` about `p` touches (the caller tests the distance).
    fn around(&self, p: [f64; 2], r: f64, mut f: impl FnMut(usize)) {
        if !(p[0].is_finite() && p[1].is_finite() && r >= 0.0) {
            return;
        }
        let lo = |v: f64| ((v - r) / self.cell).floor().max(0.0) as usize;
        let hi = |v: f64, n: usize| {
            let c = ((v + r) / self.cell).floor();
            if c < 0.0 {
                None
            } else {
                Some((c as usize).min(n - 1))
            }
        };
        let (Some(c1), Some(r1)) = (hi(p[0], self.cols), hi(p[1], self.rows)) else {
            return;
        };
        for row in lo(p[1])..=r1 {
            for col in lo(p[0])..=c1 {
                let c = row * self.cols + col;
                for &i in &self.items[self.start[c] as usize..self.start[c + 1] as usize] {
                    f(i as usize);
                }
            }
        }
    }
}

/// What the projected side of guided matching is: a reference's (or the
/// keyframe's) keypoints on the runway plane and their descriptors.
pub(crate) struct GuideSource<'a> {
    /// Per keypoint: its point on the plane, `None` off the plane.
    pub ground: &'a [Option<Ground>],
    /// Per keypoint: its descriptor.
    pub descriptors: &'a [[u8; 128]],
    /// Which detector each descriptor came from (matched only within its kind).
    pub groups: Groups,
}

/// The frame's side: keypoint pixels, normalised coordinates, descriptors and
/// the grid over the pixels.
pub(crate) struct GuideFrame<'a> {
    pub pixels: &'a [[f64; 2]],
    pub normalised: &'a [Option<[f64; 2]>],
    pub descriptors: &'a [[u8; 128]],
    pub groups: Groups,
    pub grid: &'a FrameGrid,
}

/// Squared Euclidean distance between two descriptors.
fn dist2(a: &[u8; 128], b: &[u8; 128]) -> u32 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| {
            let d = x as i32 - y as i32;
            (d * d) as u32
        })
        .sum()
}

/// How far guided matching looks about a projected keypoint, pixels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Radii {
    /// A match must lie within this of the projection.
    pub accept_px: f64,
    /// ...and be nearer in descriptor than `ratio` times every other frame
    /// keypoint within this (at least `accept_px`): the pose's uncertainty, so
    /// that a narrow acceptance radius does not leave a keypoint without rivals.
    pub compete_px: f64,
}

/// The correspondences (plane point, normalised frame point) that `pose`
/// guides: every source keypoint on the plane projected to pixels within the
/// frame grid takes its nearest frame descriptor within `radii.compete_px`, if
/// that one lies within `radii.accept_px`, is below `max_distance` and below
/// `ratio` times the second nearest; each frame keypoint goes to the source
/// keypoint nearest to it in descriptor.
pub(crate) fn guided_matches(
    pose: &PlanePose,
    lens: &Lens,
    src: &GuideSource<'_>,
    frame: &GuideFrame<'_>,
    radii: Radii,
    ratio: f32,
    max_distance: f32,
) -> (Vec<Ground>, Vec<[f64; 2]>) {
    let radius_px = radii.compete_px.max(radii.accept_px);
    let r2 = radius_px * radius_px;
    let accept2 = radii.accept_px * radii.accept_px;
    let max_d2 = (max_distance as f64).powi(2);
    let ratio2 = (ratio as f64).powi(2);
    // (distance², source, frame)
    let mut cand: Vec<(u32, usize, usize)> = Vec::new();
    for (i, (g, d)) in src.ground.iter().zip(src.descriptors).enumerate() {
        let Some(g) = g else { continue };
        let Some(n) = pose.project(*g) else { continue };
        let p = lens.normalised_to_pixel(n[0], n[1]);
        let (mut best, mut second) = ((u32::MAX, usize::MAX), u32::MAX);
        let kind = src.groups.group_of(i);
        frame.grid.around(p, radius_px, |j| {
            let q = frame.pixels[j];
            if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) > r2
                || frame.groups.group_of(j) != kind
            {
                return;
            }
            let dj = dist2(d, &frame.descriptors[j]);
            if dj < best.0 {
                second = best.0;
                best = (dj, j);
            } else if dj < second {
                second = dj;
            }
        });
        if best.1 == usize::MAX || f64::from(best.0) > max_d2 {
            continue;
        }
        let q = frame.pixels[best.1];
        if (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) > accept2 {
            continue;
        }
        if second != u32::MAX && f64::from(best.0) >= ratio2 * f64::from(second) {
            continue;
        }
        cand.push((best.0, i, best.1));
    }
    cand.sort_unstable();
    let mut taken = vec![false; frame.pixels.len()];
    let (mut ground, mut norm) = (Vec::new(), Vec::new());
    for (_, i, j) in cand {
        if taken[j] {
            continue;
        }
        if let (Some(g), Some(Some(n))) = (src.ground[i], frame.normalised.get(j)) {
            taken[j] = true;
            ground.push(g);
            norm.push(*n);
        }
    }
    (ground, norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::tests::camera;

    #[test]
    fn the_grid_finds_every_point_within_the_radius() {
        let pts: Vec<[f64; 2]> = (0..400)
            .map(|k| [(k % 20) as f64 * 7.3, (k / 20) as f64 * 5.1])
            .collect();
        let grid = FrameGrid::new(&pts, 6.0);
        for &(p, r) in &[
            ([30.0, 40.0], 6.0),
            ([0.0, 0.0], 10.0),
            ([140.0, 96.0], 3.0),
        ] {
            let mut got = Vec::new();
            grid.around(p, r, |i| {
                if (pts[i][0] - p[0]).powi(2) + (pts[i][1] - p[1]).powi(2) <= r * r {
                    got.push(i)
                }
            });
            got.sort();
            let want: Vec<usize> = (0..pts.len())
                .filter(|&i| (pts[i][0] - p[0]).powi(2) + (pts[i][1] - p[1]).powi(2) <= r * r)
                .collect();
            assert_eq!(got, want, "around {p:?} radius {r}");
        }
        // Outside, non-finite and negative input find nothing and do not panic.
        let mut n = 0;
        grid.around([-100.0, -100.0], 5.0, |_| n += 1);
        grid.around([f64::NAN, 3.0], 5.0, |_| n += 1);
        grid.around([1e12, 1e12], 5.0, |_| n += 1);
        assert_eq!(n, 0);
        let _ = FrameGrid::new(&[[f64::NAN, -1.0]], f64::NAN);
    }

    fn radii(r: f64) -> Radii {
        Radii {
            accept_px: r,
            compete_px: r,
        }
    }

    fn descriptor(seed: u32) -> [u8; 128] {
        let mut d = [0u8; 128];
        let mut s = seed.wrapping_mul(2_654_435_761).wrapping_add(1);
        for v in d.iter_mut() {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            *v = (s % 120) as u8;
        }
        d
    }

    /// A reference's plane points seen by a camera; the frame holds the true
    /// projections (with the same descriptors, slightly perturbed) and
    /// distractors with other descriptors beside each.
    #[test]
    fn a_close_pose_recovers_the_true_correspondences_and_rejects_distractors() {
        let lens = Lens {
            fx: 500.0,
            fy: 500.0,
            cx: 320.0,
            cy: 180.0,
            dist: [0.0; 5],
        };
        let truth = camera(900.0, 50.0, 5.0, 3.0, 2.0);
        let mut ground = Vec::new();
        let mut src_desc = Vec::new();
        let (mut pix, mut nrm, mut fdesc) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..60u32 {
            let g = [
                -200.0 + (k % 10) as f64 * 60.0,
                -150.0 + (k / 10) as f64 * 50.0,
            ];
            let d = descriptor(k);
            ground.push(Some(g));
            src_desc.push(d);
            let n = truth.project(g).unwrap_or([9.0, 9.0]);
            let p = lens.normalised_to_pixel(n[0], n[1]);
            let mut noisy = d;
            noisy[(k % 128) as usize] = noisy[(k % 128) as usize].wrapping_add(6);
            pix.push(p);
            nrm.push(Some(n));
            fdesc.push(noisy);
            // A distractor 2.5 px away with an unrelated descriptor.
            pix.push([p[0] + 2.5, p[1]]);
            nrm.push(Some([n[0] + 2.5 / lens.fx, n[1]]));
            fdesc.push(descriptor(1000 + k));
        }
        // Off the plane: never matched.
        ground.push(None);
        src_desc.push(descriptor(7));
        let grid = FrameGrid::new(&pix, 8.0);
        let frame = GuideFrame {
            pixels: &pix,
            normalised: &nrm,
            descriptors: &fdesc,
            groups: Groups::sift_only(fdesc.len()),
            grid: &grid,
        };
        let src = GuideSource {
            ground: &ground,
            descriptors: &src_desc,
            groups: Groups::sift_only(src_desc.len()),
        };
        // The hypothesis: the true pose moved a little (about 2 px in the image).
        let mut hyp = truth;
        hyp.t[0] += 0.2;
        let (g, n) = guided_matches(&hyp, &lens, &src, &frame, radii(8.0), 0.8, 200.0);
        let visible = ground[..60]
            .iter()
            .filter(|g| {
                let n = truth.project(g.unwrap_or_default()).unwrap_or([9.0, 9.0]);
                let p = lens.normalised_to_pixel(n[0], n[1]);
                (0.0..2000.0).contains(&p[0]) && (0.0..2000.0).contains(&p[1])
            })
            .count();
        assert!(visible > 30, "test setup: {visible} visible points");
        assert!(g.len() >= visible - 2, "{} of {visible} recovered", g.len());
        for (gi, ni) in g.iter().zip(&n) {
            let t = truth.project(*gi).unwrap_or([9.0, 9.0]);
            let e = ((t[0] - ni[0]).powi(2) + (t[1] - ni[1]).powi(2)).sqrt() * lens.fx;
            assert!(e < 0.5, "a distractor was taken ({e:.2} px off)");
        }
        // A hypothesis far off (the camera 60 m to the side) finds almost none.
        let mut wrong = truth;
        wrong.t[0] += 60.0;
        let (g, _) = guided_matches(&wrong, &lens, &src, &frame, radii(8.0), 0.8, 200.0);
        assert!(g.len() <= 2, "{} matches from a wrong pose", g.len());
    }
}
