//! SIFT and SURF on graf 1→2, 1→3, 1→4 in the same run (not a test).
//!
//! `surf_graf [GRAF_DIR] [--threshold T] [--ratio R] [--extended] [--upright] [--signed] [--self] [--diag]`
//! (`--diag`: position error and size ratio of the correct matches)
//! (the folder defaults to `$GLIDEPATH_DATA/graf`). Per pair and detector it prints the
//! keypoints, the ratio-test matches, the matches within 3 px of the true homography
//! ("correct"), the RANSAC homography's worst image-corner error against the truth, and
//! the repeatability by Mikolajczyk's protocol: keypoints whose centre maps inside the
//! other image, regions as circles of radius ∝ scale normalised so that the first
//! image's is 30 px, a correspondence where the overlap error of the first's mapped
//! ellipse with the second's circle is ≤ 40 % (one-to-one, best first), and
//! repeatability = correspondences / min(keypoints in the common part).
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::time::Instant;

use glidepath_features::homography::project;
use glidepath_features::{
    find_homography, match_descriptors, match_descriptors_signed, rgb_to_gray, Features, KeyPoint,
    RansacParams, Sift, SiftParams, Surf, SurfParams,
};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn load(dir: &Path, i: usize) -> image::GrayImage {
    let p = dir.join(format!("graf{i}.png"));
    rgb_to_gray(
        &image::open(&p)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            .to_rgb8(),
    )
}

fn truth(dir: &Path, n: usize) -> [[f64; 3]; 3] {
    let s = std::fs::read_to_string(dir.join(format!("H1to{n}p"))).unwrap();
    let v: Vec<f64> = s.split_whitespace().map(|t| t.parse().unwrap()).collect();
    [[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]
}

fn inverse(h: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let m = h;
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let c = |a: usize, b: usize, c: usize, d: usize| m[a][b] * m[c][d];
    [
        [
            (c(1, 1, 2, 2) - c(1, 2, 2, 1)) / det,
            (c(0, 2, 2, 1) - c(0, 1, 2, 2)) / det,
            (c(0, 1, 1, 2) - c(0, 2, 1, 1)) / det,
        ],
        [
            (c(1, 2, 2, 0) - c(1, 0, 2, 2)) / det,
            (c(0, 0, 2, 2) - c(0, 2, 2, 0)) / det,
            (c(0, 2, 1, 0) - c(0, 0, 1, 2)) / det,
        ],
        [
            (c(1, 0, 2, 1) - c(1, 1, 2, 0)) / det,
            (c(0, 1, 2, 0) - c(0, 0, 2, 1)) / det,
            (c(0, 0, 1, 1) - c(0, 1, 1, 0)) / det,
        ],
    ]
}

/// Jacobian of the homography at `p`.
fn jacobian(h: &[[f64; 3]; 3], p: [f64; 2]) -> [[f64; 2]; 2] {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    let x = (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w;
    let y = (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w;
    [
        [(h[0][0] - x * h[2][0]) / w, (h[0][1] - x * h[2][1]) / w],
        [(h[1][0] - y * h[2][0]) / w, (h[1][1] - y * h[2][1]) / w],
    ]
}

/// Overlap error `1 − |A ∩ B| / |A ∪ B|` of the ellipse `{c + A u : |u| ≤ 1}` (given by
/// the 2 × 2 map `a` and centre `ca`) and the circle of radius `rb` at `cb`, on a
/// sampling grid.
fn overlap_error(a: [[f64; 2]; 2], ca: [f64; 2], rb: f64, cb: [f64; 2]) -> f64 {
    // Ellipse membership: |A⁻¹ (p − ca)| ≤ 1.
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let inv = [
        [a[1][1] / det, -a[0][1] / det],
        [-a[1][0] / det, a[0][0] / det],
    ];
    // Bounding boxes.
    let ex = a[0][0].hypot(a[0][1]);
    let ey = a[1][0].hypot(a[1][1]);
    let x0 = (ca[0] - ex).min(cb[0] - rb);
    let x1 = (ca[0] + ex).max(cb[0] + rb);
    let y0 = (ca[1] - ey).min(cb[1] - rb);
    let y1 = (ca[1] + ey).max(cb[1] + rb);
    let n = 120usize;
    let (dx, dy) = ((x1 - x0) / n as f64, (y1 - y0) / n as f64);
    let (mut inter, mut union) = (0usize, 0usize);
    for j in 0..n {
        let y = y0 + (j as f64 + 0.5) * dy;
        for i in 0..n {
            let x = x0 + (i as f64 + 0.5) * dx;
            let (px, py) = (x - ca[0], y - ca[1]);
            let u = inv[0][0] * px + inv[0][1] * py;
            let v = inv[1][0] * px + inv[1][1] * py;
            let in_a = u * u + v * v <= 1.0;
            let in_b = (x - cb[0]).powi(2) + (y - cb[1]).powi(2) <= rb * rb;
            inter += usize::from(in_a && in_b);
            union += usize::from(in_a || in_b);
        }
    }
    if union == 0 {
        1.0
    } else {
        1.0 - inter as f64 / union as f64
    }
}

/// Repeatability (%) and correspondences of keypoints `a` (image 1) and `b` (image 2,
/// `w × h`) under `h` (1 → 2); `radius(k)` is a keypoint's region radius.
fn repeatability(
    a: &[KeyPoint],
    b: &[KeyPoint],
    h: &[[f64; 3]; 3],
    (w1, h1): (f64, f64),
    (w2, h2): (f64, f64),
    radius: impl Fn(&KeyPoint) -> f64,
) -> (f64, usize, usize, usize) {
    let hinv = inverse(h);
    let inside = |p: [f64; 2], w: f64, hh: f64| p[0] >= 0.0 && p[1] >= 0.0 && p[0] < w && p[1] < hh;
    let ka: Vec<(&KeyPoint, [f64; 2])> = a
        .iter()
        .filter_map(|k| {
            let t = project(h, [f64::from(k.x), f64::from(k.y)])?;
            inside(t, w2, h2).then_some((k, t))
        })
        .collect();
    let kb: Vec<&KeyPoint> = b
        .iter()
        .filter(|k| {
            project(&hinv, [f64::from(k.x), f64::from(k.y)]).is_some_and(|t| inside(t, w1, h1))
        })
        .collect();
    // Candidate pairs by centre distance, then the overlap error, then one-to-one.
    let mut cands: Vec<(f64, usize, usize)> = Vec::new();
    for (i, (k, t)) in ka.iter().enumerate() {
        let ra = radius(k);
        let jac = jacobian(h, [f64::from(k.x), f64::from(k.y)]);
        // Normalise so that the image-1 region has radius 30.
        let f = 30.0 / ra;
        let amap = [
            [jac[0][0] * 30.0, jac[0][1] * 30.0],
            [jac[1][0] * 30.0, jac[1][1] * 30.0],
        ];
        let ext = amap[0][0]
            .hypot(amap[0][1])
            .max(amap[1][0].hypot(amap[1][1]));
        for (j, q) in kb.iter().enumerate() {
            let rb = radius(q) * f;
            let d = (f64::from(q.x) - t[0]).hypot(f64::from(q.y) - t[1]) * f;
            if d >= ext + rb {
                continue;
            }
            // Scale ratio far from the mapped one cannot reach 40 %.
            let cb = [
                t[0] * f + (f64::from(q.x) - t[0]) * f,
                t[1] * f + (f64::from(q.y) - t[1]) * f,
            ];
            let e = overlap_error(amap, [t[0] * f, t[1] * f], rb, cb);
            if e <= 0.4 {
                cands.push((e, i, j));
            }
        }
    }
    cands.sort_by(|x, y| x.0.total_cmp(&y.0));
    let (mut ua, mut ub) = (vec![false; ka.len()], vec![false; kb.len()]);
    let mut corr = 0;
    for (_, i, j) in cands {
        if !ua[i] && !ub[j] {
            ua[i] = true;
            ub[j] = true;
            corr += 1;
        }
    }
    let denom = ka.len().min(kb.len()).max(1);
    (100.0 * corr as f64 / denom as f64, corr, ka.len(), kb.len())
}

struct Row {
    correct: usize,
    matches: usize,
    corner: f64,
}

fn evaluate(
    fa: &Features,
    fb: &Features,
    m: &[glidepath_features::Match],
    h: &[[f64; 3]; 3],
) -> Row {
    let correct = m
        .iter()
        .filter(|m| {
            let p = fa.keypoints[m.query];
            let q = fb.keypoints[m.train];
            let t = project(h, [f64::from(p.x), f64::from(p.y)]).unwrap_or([f64::MAX; 2]);
            (t[0] - f64::from(q.x)).hypot(t[1] - f64::from(q.y)) < 3.0
        })
        .count();
    let src: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            [
                f64::from(fa.keypoints[m.query].x),
                f64::from(fa.keypoints[m.query].y),
            ]
        })
        .collect();
    let dst: Vec<[f64; 2]> = m
        .iter()
        .map(|m| {
            [
                f64::from(fb.keypoints[m.train].x),
                f64::from(fb.keypoints[m.train].y),
            ]
        })
        .collect();
    let corner = match find_homography(&src, &dst, &RansacParams::default()) {
        Ok(est) => [[0.0, 0.0], [800.0, 0.0], [800.0, 640.0], [0.0, 640.0]]
            .iter()
            .map(|&c| {
                let t = project(h, c).unwrap_or([f64::MAX; 2]);
                let e = project(&est.h, c).unwrap_or([0.0; 2]);
                (t[0] - e[0]).hypot(t[1] - e[1])
            })
            .fold(0.0, f64::max),
        Err(_) => f64::INFINITY,
    };
    Row {
        correct,
        matches: m.len(),
        corner,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let dir = args
        .first()
        .filter(|a| !a.starts_with("--"))
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("GLIDEPATH_DATA").map(|d| PathBuf::from(d).join("graf")))
        .expect("give the graf folder or set GLIDEPATH_DATA");
    let ratio: f32 = arg(&args, "--ratio", 0.75);
    let sp = SurfParams {
        hessian_threshold: arg(
            &args,
            "--threshold",
            SurfParams::default().hessian_threshold,
        ),
        extended: args.iter().any(|a| a == "--extended"),
        upright: args.iter().any(|a| a == "--upright"),
        ..SurfParams::default()
    };
    let signed = args.iter().any(|a| a == "--signed");
    println!("SURF {sp:?}, ratio {ratio}, signed matching {signed}");
    let mut sift = Sift::new(SiftParams::default());
    let mut surf = Surf::new(sp);
    let a = load(&dir, 1);
    let t0 = Instant::now();
    let sa = sift.detect_and_compute(&a, None).unwrap();
    let t1 = Instant::now();
    let ua = surf.detect_and_compute_signed(&a, None).unwrap();
    let t2 = Instant::now();
    println!(
        "graf1: SIFT {} keypoints ({:.0} ms), SURF {} ({:.0} ms)",
        sa.keypoints.len(),
        (t1 - t0).as_secs_f64() * 1e3,
        ua.features.keypoints.len(),
        (t2 - t1).as_secs_f64() * 1e3
    );
    println!(
        "| pair | detector | keypoints 1/2 | matches | correct (3 px) | worst corner px | repeatability % (corr / common 1, 2) |"
    );
    println!("|---|---|---|---|---|---|---|");
    let dims = (f64::from(a.width()), f64::from(a.height()));
    for n in [2, 3, 4] {
        // `--self`: image 1 against itself (a check of the protocol: 100 %).
        let selfcheck = args.iter().any(|a| a == "--self");
        let b = if selfcheck { a.clone() } else { load(&dir, n) };
        let h = if selfcheck {
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        } else {
            truth(&dir, n)
        };
        let dims_b = (f64::from(b.width()), f64::from(b.height()));
        let sb = sift.detect_and_compute(&b, None).unwrap();
        let ub = surf.detect_and_compute_signed(&b, None).unwrap();
        let ms = match_descriptors(&sa.descriptors, &sb.descriptors, ratio, false);
        let mu = if signed {
            match_descriptors_signed(
                &ua.features.descriptors,
                &ua.laplacian,
                &ub.features.descriptors,
                &ub.laplacian,
                ratio,
                false,
            )
        } else {
            match_descriptors(
                &ua.features.descriptors,
                &ub.features.descriptors,
                ratio,
                false,
            )
        };
        // Region radius ∝ scale: SIFT σ = size / 2, SURF s = 1.2 L / 9 (the factor
        // cancels in the normalised overlap).
        let rs = repeatability(&sa.keypoints, &sb.keypoints, &h, dims, dims_b, |k| {
            f64::from(k.size) * 0.5
        });
        let ru = repeatability(
            &ua.features.keypoints,
            &ub.features.keypoints,
            &h,
            dims,
            dims_b,
            |k| f64::from(k.size) * 1.2 / 9.0,
        );
        if args.iter().any(|a| a == "--diag") {
            // Correct matches: position error and size ratio against the mapping's scale.
            for (name, fa, fb, m) in [
                ("SIFT", &sa, &sb, &ms),
                ("SURF", &ua.features, &ub.features, &mu),
            ] {
                let mut pos = Vec::new();
                let mut rat = Vec::new();
                for x in m.iter() {
                    let p = fa.keypoints[x.query];
                    let q = fb.keypoints[x.train];
                    let t = project(&h, [f64::from(p.x), f64::from(p.y)]).unwrap();
                    let e = (t[0] - f64::from(q.x)).hypot(t[1] - f64::from(q.y));
                    if e < 3.0 {
                        let j = jacobian(&h, [f64::from(p.x), f64::from(p.y)]);
                        let sc = (j[0][0] * j[1][1] - j[0][1] * j[1][0]).abs().sqrt();
                        pos.push(e);
                        rat.push(f64::from(q.size) / f64::from(p.size) / sc);
                    }
                }
                pos.sort_by(f64::total_cmp);
                rat.sort_by(f64::total_cmp);
                let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f) as usize];
                println!(
                    "diag 1→{n} {name}: position error median {:.2} p90 {:.2}; size ratio / mapped scale p10 {:.3} median {:.3} p90 {:.3}",
                    q(&pos, 0.5), q(&pos, 0.9), q(&rat, 0.1), q(&rat, 0.5), q(&rat, 0.9)
                );
            }
        }
        for (name, fa, fb, m, r) in [
            ("SIFT", &sa, &sb, &ms, rs),
            ("SURF", &ua.features, &ub.features, &mu, ru),
        ] {
            let row = evaluate(fa, fb, m, &h);
            println!(
                "| 1→{n} | {name} | {}/{} | {} | {} | {:.2} | {:.1} ({} / {}, {}) |",
                fa.keypoints.len(),
                fb.keypoints.len(),
                row.matches,
                row.correct,
                row.corner,
                r.0,
                r.1,
                r.2,
                r.3
            );
        }
    }
}
