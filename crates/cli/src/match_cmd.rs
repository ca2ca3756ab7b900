//! `glidepath match IMG1 IMG2 [--json] [--draw out.png]`: SIFT on both images, 2-NN
//! ratio matching, robust homography; prints keypoints, matches, inliers and the
//! homography (IMG1 → IMG2), and optionally draws the matches side by side.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use glidepath_features::{
    draw::draw_matches, find_homography, match_descriptors, rgb_to_gray, RansacParams, Sift,
    SiftParams,
};

/// Arguments of `glidepath match`.
#[derive(clap::Args)]
pub struct Args {
    /// First image (query).
    pub img1: PathBuf,
    /// Second image (train).
    pub img2: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write a side-by-side picture of the matches (inliers green, outliers red).
    #[arg(long)]
    pub draw: Option<PathBuf>,
    /// Lowe's ratio.
    #[arg(long, default_value_t = 0.75)]
    pub ratio: f32,
    /// Keep only mutual nearest neighbours.
    #[arg(long)]
    pub mutual: bool,
    /// Keypoint budget per image (strongest N).
    #[arg(long)]
    pub max_features: Option<usize>,
    /// Do not upsample 2× before the first octave.
    #[arg(long)]
    pub no_upsample: bool,
    /// RANSAC reprojection threshold, pixels.
    #[arg(long, default_value_t = 3.0)]
    pub threshold: f64,
    /// RANSAC seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Worker threads for SIFT.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
}

fn load(p: &PathBuf) -> anyhow::Result<image::GrayImage> {
    let img = image::open(p).with_context(|| format!("cannot read image {}", p.display()))?;
    Ok(rgb_to_gray(&img.to_rgb8()))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let a = load(&args.img1)?;
    let b = load(&args.img2)?;
    let mut sift = Sift::new(SiftParams {
        upsample: !args.no_upsample,
        max_features: args.max_features,
        threads: args.threads.max(1),
        ..SiftParams::default()
    });
    let t0 = Instant::now();
    let fa = sift
        .detect_and_compute(&a, None)
        .with_context(|| format!("{}", args.img1.display()))?;
    let t1 = Instant::now();
    let fb = sift
        .detect_and_compute(&b, None)
        .with_context(|| format!("{}", args.img2.display()))?;
    let t2 = Instant::now();
    let matches = match_descriptors(&fa.descriptors, &fb.descriptors, args.ratio, args.mutual);
    let t3 = Instant::now();
    let src: Vec<[f64; 2]> = matches
        .iter()
        .map(|m| {
            [
                f64::from(fa.keypoints[m.query].x),
                f64::from(fa.keypoints[m.query].y),
            ]
        })
        .collect();
    let dst: Vec<[f64; 2]> = matches
        .iter()
        .map(|m| {
            [
                f64::from(fb.keypoints[m.train].x),
                f64::from(fb.keypoints[m.train].y),
            ]
        })
        .collect();
    let rp = RansacParams {
        threshold: args.threshold,
        seed: args.seed,
        ..RansacParams::default()
    };
    let est = find_homography(&src, &dst, &rp);
    let t4 = Instant::now();
    let ms = |x: Instant, y: Instant| (y - x).as_secs_f64() * 1e3;
    let inliers = est
        .as_ref()
        .map(|h| h.inliers.iter().filter(|&&v| v).count())
        .unwrap_or(0);
    if let Some(path) = &args.draw {
        let (mask, h) = match &est {
            Ok(h) => (Some(h.inliers.as_slice()), Some(&h.h)),
            Err(_) => (None, None),
        };
        let pic = draw_matches(&a, &fa.keypoints, &b, &fb.keypoints, &matches, mask, h);
        pic.save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        let j = serde_json::json!({
            "image1": {"path": args.img1, "width": a.width(), "height": a.height(), "keypoints": fa.keypoints.len()},
            "image2": {"path": args.img2, "width": b.width(), "height": b.height(), "keypoints": fb.keypoints.len()},
            "matches": matches.len(),
            "inliers": inliers,
            "homography": est.as_ref().ok().map(|h| h.h),
            "error": est.as_ref().err().map(|e| e.to_string()),
            "ms": {"sift1": ms(t0, t1), "sift2": ms(t1, t2), "match": ms(t2, t3), "homography": ms(t3, t4)},
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!(
            "{}: {}×{}, {} keypoints ({:.1} ms)",
            args.img1.display(),
            a.width(),
            a.height(),
            fa.keypoints.len(),
            ms(t0, t1)
        );
        println!(
            "{}: {}×{}, {} keypoints ({:.1} ms)",
            args.img2.display(),
            b.width(),
            b.height(),
            fb.keypoints.len(),
            ms(t1, t2)
        );
        println!(
            "matches (ratio {}{}): {} ({:.1} ms)",
            args.ratio,
            if args.mutual { ", mutual" } else { "" },
            matches.len(),
            ms(t2, t3)
        );
        match &est {
            Ok(h) => {
                println!(
                    "inliers: {inliers} of {} ({:.1} ms)",
                    matches.len(),
                    ms(t3, t4)
                );
                println!("homography (image 1 -> image 2):");
                for r in &h.h {
                    println!("  {:>14.6e} {:>14.6e} {:>14.6e}", r[0], r[1], r[2]);
                }
            }
            Err(e) => println!("{e}"),
        }
        if let Some(p) = &args.draw {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}
