//! `glidepath match IMG1 IMG2 [--features sift|surf|both] [--json] [--draw out.png]`:
//! SIFT and/or SURF on both images, 2-NN ratio matching (SURF within the sign of the
//! Laplacian), robust homography; prints keypoints, matches, inliers and the homography
//! (IMG1 → IMG2), and optionally draws the matches side by side. With `both` each
//! detector's keypoints are matched within their own kind and the matches pooled before
//! RANSAC.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use glidepath_features::{
    draw::draw_matches, find_homography, match_grouped, rgb_to_gray, Extractor, FeatureKind,
    Features, Groups, RansacParams, SiftParams, SurfParams,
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
    /// Detector(s): sift, surf, or both (each matched within its own kind, the matches
    /// pooled before RANSAC).
    #[arg(long, default_value_t = FeatureKind::Sift)]
    pub features: FeatureKind,
    /// SURF's threshold on the Hessian determinant (default: `SurfParams`'s).
    #[arg(long)]
    pub surf_threshold: Option<f32>,
}

/// One image's features from the chosen detector(s), with where each detector's end.
struct Detected {
    features: Features,
    groups: Groups,
    ms: f64,
}

impl Detected {
    /// How many SIFT keypoints.
    fn sift(&self) -> usize {
        self.groups.ranges(self.features.keypoints.len())[0].len()
    }

    /// How many SURF keypoints.
    fn surf(&self) -> usize {
        self.features.keypoints.len() - self.sift()
    }
}

fn detect(x: &mut Extractor, img: &image::GrayImage) -> anyhow::Result<Detected> {
    let t0 = Instant::now();
    let (features, groups) = x.detect_and_compute(img, None)?;
    Ok(Detected {
        features,
        groups,
        ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

fn describe(kind: FeatureKind, d: &Detected) -> String {
    let (sift, surf, ms) = (d.sift(), d.surf(), d.ms);
    match kind {
        FeatureKind::Sift => format!("{sift} keypoints ({ms:.1} ms)"),
        FeatureKind::Surf => format!("{surf} SURF keypoints ({ms:.1} ms)"),
        FeatureKind::Both => format!("{sift} SIFT keypoints + {surf} SURF ({ms:.1} ms)"),
    }
}

fn load(p: &PathBuf) -> anyhow::Result<image::GrayImage> {
    let img = image::open(p).with_context(|| format!("cannot read image {}", p.display()))?;
    Ok(rgb_to_gray(&img.to_rgb8()))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let a = load(&args.img1)?;
    let b = load(&args.img2)?;
    let sift = SiftParams {
        upsample: !args.no_upsample,
        max_features: args.max_features,
        threads: args.threads.max(1),
        ..SiftParams::default()
    };
    let defaults = SurfParams::default();
    let surf = SurfParams {
        hessian_threshold: args.surf_threshold.unwrap_or(defaults.hessian_threshold),
        max_features: args.max_features,
        ..defaults
    };
    let kind = args.features;
    let mut x = Extractor::new(kind, sift, surf);
    let da = detect(&mut x, &a).with_context(|| format!("{}", args.img1.display()))?;
    let db = detect(&mut x, &b).with_context(|| format!("{}", args.img2.display()))?;
    let (ka, kb) = (&da.features.keypoints, &db.features.keypoints);
    let t2 = Instant::now();
    let matches = match_grouped(
        &da.features.descriptors,
        da.groups,
        &db.features.descriptors,
        db.groups,
        args.ratio,
        args.mutual,
    );
    let t3 = Instant::now();
    let src: Vec<[f64; 2]> = matches
        .iter()
        .map(|m| [f64::from(ka[m.query].x), f64::from(ka[m.query].y)])
        .collect();
    let dst: Vec<[f64; 2]> = matches
        .iter()
        .map(|m| [f64::from(kb[m.train].x), f64::from(kb[m.train].y)])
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
        let pic = draw_matches(&a, ka, &b, kb, &matches, mask, h);
        pic.save(path)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        let mut times = serde_json::Map::new();
        times.insert("detect1".into(), da.ms.into());
        times.insert("detect2".into(), db.ms.into());
        times.insert("match".into(), ms(t2, t3).into());
        times.insert("homography".into(), ms(t3, t4).into());
        let j = serde_json::json!({
            "features": kind.to_string(),
            "image1": {"path": args.img1, "width": a.width(), "height": a.height(), "keypoints": ka.len(),
                       "sift_keypoints": da.sift(), "surf_keypoints": da.surf()},
            "image2": {"path": args.img2, "width": b.width(), "height": b.height(), "keypoints": kb.len(),
                       "sift_keypoints": db.sift(), "surf_keypoints": db.surf()},
            "matches": matches.len(),
            "inliers": inliers,
            "homography": est.as_ref().ok().map(|h| h.h),
            "error": est.as_ref().err().map(|e| e.to_string()),
            "ms": times,
        });
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        println!(
            "{}: {}×{}, {}",
            args.img1.display(),
            a.width(),
            a.height(),
            describe(kind, &da)
        );
        println!(
            "{}: {}×{}, {}",
            args.img2.display(),
            b.width(),
            b.height(),
            describe(kind, &db)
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
