//! Follows the runway polygon of a simulated scenario with the planar tracker,
//! started from the truth polygon at one frame, and prints per frame the
//! far-end corner error against the truth, the box IoU and the time of the update.
//!
//! `cargo run --release -p glidepath-track --example planar_seq -- SCENARIO [START] [SCALE]`
//! (SCALE: track on frames downscaled by this integer factor, 1 = full size).

use std::error::Error;
use std::path::Path;
use std::time::Instant;

use glidepath_track::{PlanarParams, PlanarTracker};
use image::imageops::FilterType;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(
        args.get(1)
            .ok_or("usage: planar_seq SCENARIO [START] [SCALE]")?,
    );
    let start: usize = args.get(2).map_or(Ok(0), |s| s.parse())?;
    let scale: u32 = args.get(3).map_or(Ok(1), |s| s.parse())?;
    let text = std::fs::read_to_string(dir.join("truth.csv"))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().ok_or("empty truth.csv")?.split(',').collect();
    let col = |n: &str| {
        head.iter()
            .position(|h| *h == n)
            .ok_or(format!("no column {n}"))
    };
    let cols = ["c0u", "c0v", "c1u", "c1v", "c2u", "c2v", "c3u", "c3v"]
        .iter()
        .map(|c| col(c))
        .collect::<Result<Vec<_>, _>>()?;
    let (dcol, vcol) = (col("distance_m")?, col("visible")?);
    let bcols = [col("x0")?, col("y0")?, col("x1")?, col("y1")?];
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let quad_of = |r: &Vec<String>| -> Result<[[f64; 2]; 4], Box<dyn Error>> {
        let mut q = [[0.0; 2]; 4];
        for k in 0..4 {
            q[k] = [
                r[cols[2 * k]].parse::<f64>().unwrap_or(f64::NAN) / scale as f64,
                r[cols[2 * k + 1]].parse::<f64>().unwrap_or(f64::NAN) / scale as f64,
            ];
        }
        Ok(q)
    };
    let gray = |i: usize| -> Result<image::GrayImage, Box<dyn Error>> {
        let img = image::open(dir.join("frames").join(format!("{i:06}.jpg")))?.to_luma8();
        Ok(if scale > 1 {
            image::imageops::resize(
                &img,
                img.width() / scale,
                img.height() / scale,
                FilterType::Triangle,
            )
        } else {
            img
        })
    };
    let mut tr = PlanarTracker::new(PlanarParams::default());
    let start_quad = quad_of(&rows[start])?;
    tr.init(&gray(start)?, start_quad)?;
    let mut total_ms = 0.0;
    let mut n = 0;
    for (i, row) in rows.iter().enumerate().skip(start + 1) {
        let g = gray(i)?;
        let t = Instant::now();
        let out = tr.update(&g)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        total_ms += ms;
        n += 1;
        // Corners in front of the camera only (the sim writes the polygon clipped otherwise).
        let truth = quad_of(row)?;
        let tb: Vec<f64> = bcols
            .iter()
            .map(|&c| row[c].parse().unwrap_or(f64::NAN))
            .collect();
        let f = scale as f64;
        let b = out.bbox.map(|v| v * f);
        let ix = (b[2].min(tb[2]) - b[0].max(tb[0])).max(0.0);
        let iy = (b[3].min(tb[3]) - b[1].max(tb[1])).max(0.0);
        let union = (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0)
            + (tb[2] - tb[0]) * (tb[3] - tb[1])
            - ix * iy;
        let iou = if union > 0.0 { ix * iy / union } else { 0.0 };
        // The far end's corners (1 and 2) stay in view; compare them.
        let hm = out.homography;
        let err = [1, 2]
            .iter()
            .map(|&k| {
                let p = start_quad[k];
                let w = hm[2][0] * p[0] + hm[2][1] * p[1] + hm[2][2];
                let x = (hm[0][0] * p[0] + hm[0][1] * p[1] + hm[0][2]) / w;
                let y = (hm[1][0] * p[0] + hm[1][1] * p[1] + hm[1][2]) / w;
                ((x - truth[k][0]).powi(2) + (y - truth[k][1]).powi(2)).sqrt() * scale as f64
            })
            .fold(0.0, f64::max);
        println!(
            "{i:4} d={:>7} vis={} lost={} tracked={:3} inliers={:3} far_corner_err={:8.1}px box_iou={iou:.2} {:6.1} ms",
            row[dcol], row[vcol], out.lost, out.tracked, out.inliers, err, ms
        );
        if out.lost {
            break;
        }
    }
    println!(
        "mean update {:.1} ms over {n} frames",
        total_ms / n.max(1) as f64
    );
    Ok(())
}
