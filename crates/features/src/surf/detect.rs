//! Interest points: thresholded 3 × 3 × 3 maxima of the determinant responses in
//! (x, y, scale), located to sub-sample precision in all three by fitting a 3-D
//! quadratic to the neighbourhood (one Newton step, `x̂ = −H⁻¹ ∇`); points whose
//! offset reaches half a sample in any dimension are dropped.

use super::hessian::{Filter, Layer};

/// A located interest point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Point {
    /// Position, pixels (pixel centres at integers).
    pub x: f32,
    /// Position, pixels.
    pub y: f32,
    /// Interpolated filter side `L`.
    pub size: f32,
    /// Determinant response at the grid maximum.
    pub response: f32,
    /// Octave index.
    pub octave: usize,
    /// The grid pixel and the filter side of the maximum, for the Laplacian's sign.
    pub px: usize,
    /// Grid pixel row.
    pub py: usize,
    /// Filter side of the maximum's interval.
    pub layer_size: usize,
}

/// Solves `a · x = b` (3 × 3) by Cramer's rule; `None` when singular.
fn solve3(a: [[f32; 3]; 3], b: [f32; 3]) -> Option<[f32; 3]> {
    let det = |m: [[f32; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    if !(d.abs() > f32::MIN_POSITIVE) || !d.is_finite() {
        return None;
    }
    let mut x = [0f32; 3];
    for k in 0..3 {
        let mut m = a;
        for r in 0..3 {
            m[r][k] = b[r];
        }
        x[k] = det(m) / d;
    }
    Some(x)
}

/// The maxima of the middle layers of one octave (`layers` of equal grids, filter sides
/// increasing by a constant) above `threshold`, appended to `out`.
///
/// A maximum at interval `i` needs the filter of interval `i + 1` inside the image at
/// all its grid neighbours.
#[allow(clippy::too_many_arguments)]
pub(crate) fn find_maxima(
    layers: &[Layer],
    cols: usize,
    rows: usize,
    step: usize,
    octave: usize,
    w: usize,
    h: usize,
    threshold: f32,
    out: &mut Vec<Point>,
) {
    if layers.len() < 3 || cols < 3 || rows < 3 {
        return;
    }
    for i in 1..layers.len() - 1 {
        let (below, mid, above) = (&layers[i - 1].det, &layers[i].det, &layers[i + 1].det);
        let outer = Filter::new(layers[i + 1].size, w + 1);
        // Grid range where the neighbours' outer filter fits: pixel (c ± 1) · step.
        let c0 = outer.half.div_ceil(step) + 1;
        let r0 = c0;
        if w <= outer.half || h <= outer.half {
            continue;
        }
        let c_last = (w - 1 - outer.half) / step;
        let r_last = (h - 1 - outer.half) / step;
        if c_last < 1 || r_last < 1 {
            continue;
        }
        let (c1, r1) = (c_last - 1, r_last - 1);
        for r in r0..=r1.min(rows - 2) {
            for c in c0..=c1.min(cols - 2) {
                let k = r * cols + c;
                let v = mid[k];
                if !(v > threshold) {
                    continue;
                }
                if !is_max(below, mid, above, cols, k, v) {
                    continue;
                }
                if let Some(p) = interpolate(layers, i, cols, c, r, step, octave) {
                    out.push(p);
                }
            }
        }
    }
}

/// Whether `v = mid[k]` is above its 26 neighbours.
#[inline]
fn is_max(below: &[f32], mid: &[f32], above: &[f32], cols: usize, k: usize, v: f32) -> bool {
    for dr in [k - cols, k, k + cols] {
        for j in dr - 1..=dr + 1 {
            if below[j] >= v || above[j] >= v || (j != k && mid[j] >= v) {
                return false;
            }
        }
    }
    true
}

/// The sub-sample maximum of the quadratic through the 3 × 3 × 3 neighbourhood of grid
/// point `(c, r)` of interval `i`, or `None` if it lies half a sample or more away.
fn interpolate(
    layers: &[Layer],
    i: usize,
    cols: usize,
    c: usize,
    r: usize,
    step: usize,
    octave: usize,
) -> Option<Point> {
    let k = r * cols + c;
    let v = |l: usize, dc: isize, dr: isize| -> f32 {
        layers[l].det[(k as isize + dr * cols as isize + dc) as usize]
    };
    let centre = v(i, 0, 0);
    let dx = (v(i, 1, 0) - v(i, -1, 0)) * 0.5;
    let dy = (v(i, 0, 1) - v(i, 0, -1)) * 0.5;
    let ds = (v(i + 1, 0, 0) - v(i - 1, 0, 0)) * 0.5;
    let dxx = v(i, 1, 0) + v(i, -1, 0) - 2.0 * centre;
    let dyy = v(i, 0, 1) + v(i, 0, -1) - 2.0 * centre;
    let dss = v(i + 1, 0, 0) + v(i - 1, 0, 0) - 2.0 * centre;
    let dxy = (v(i, 1, 1) - v(i, 1, -1) - v(i, -1, 1) + v(i, -1, -1)) * 0.25;
    let dxs = (v(i + 1, 1, 0) - v(i + 1, -1, 0) - v(i - 1, 1, 0) + v(i - 1, -1, 0)) * 0.25;
    let dys = (v(i + 1, 0, 1) - v(i + 1, 0, -1) - v(i - 1, 0, 1) + v(i - 1, 0, -1)) * 0.25;
    let hm = [[dxx, dxy, dxs], [dxy, dyy, dys], [dxs, dys, dss]];
    let o = solve3(hm, [-dx, -dy, -ds])?;
    if !(o[0].abs() < 0.5 && o[1].abs() < 0.5 && o[2].abs() < 0.5) {
        return None;
    }
    let size_step = (layers[i + 1].size - layers[i].size) as f32;
    let st = step as f32;
    Some(Point {
        x: (c as f32 + o[0]) * st,
        y: (r as f32 + o[1]) * st,
        size: layers[i].size as f32 + o[2] * size_step,
        response: centre,
        octave,
        px: c * step,
        py: r * step,
        layer_size: layers[i].size,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve3_solves() {
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.25], [0.5, 0.25, 2.0]];
        let x = [0.3f32, -0.2, 0.1];
        let b = [0, 1, 2].map(|r| a[r][0] * x[0] + a[r][1] * x[1] + a[r][2] * x[2]);
        let got = solve3(a, b).unwrap_or_default();
        for k in 0..3 {
            assert!((got[k] - x[k]).abs() < 1e-5, "{got:?}");
        }
        assert!(solve3([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]], b).is_none());
    }

    /// A quadratic bump sampled on the grid is located at its true peak.
    #[test]
    fn interpolation_finds_the_peak_of_a_quadratic() {
        let (cols, rows) = (9, 9);
        let (px, py, ps) = (4.3f32, 3.8f32, 1.2f32);
        let layers: Vec<Layer> = (0..3)
            .map(|l| Layer {
                size: 9 + 6 * l,
                det: (0..cols * rows)
                    .map(|k| {
                        let (c, r) = ((k % cols) as f32, (k / cols) as f32);
                        100.0
                            - (c - px).powi(2)
                            - 2.0 * (r - py).powi(2)
                            - 3.0 * (l as f32 - ps).powi(2)
                    })
                    .collect(),
            })
            .collect();
        let p = interpolate(&layers, 1, cols, 4, 4, 2, 0);
        let p = p.unwrap_or_else(|| panic!("not located"));
        assert!((p.x - 2.0 * px).abs() < 1e-3, "{p:?}");
        assert!((p.y - 2.0 * py).abs() < 1e-3, "{p:?}");
        assert!((p.size - (9.0 + 6.0 * ps)).abs() < 1e-3, "{p:?}");
    }
}
