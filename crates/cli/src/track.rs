//! `glidepath track`: follow a box through a directory of frames with a correlation-filter
//! tracker and write one box per frame.

use anyhow::{bail, Context};
use glidepath_track::{create, Rect, TrackerKind};
use image::{Rgb, RgbImage};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `glidepath track`.
#[derive(clap::Args)]
pub struct Args {
    /// Directory of frames (PNG/JPEG, in name order), or a scenario directory with frames/.
    pub frames_dir: PathBuf,
    /// Initial box on the first frame: x,y,w,h in pixels (top-left corner and size).
    #[arg(long)]
    pub init: String,
    /// Tracker: csrt (CSR-DCF), kcf or mosse.
    #[arg(long, default_value = "csrt")]
    pub tracker: String,
    /// Output CSV: frame,file,x,y,w,h,confidence,lost.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write each frame with its box drawn (red tracked, yellow lost) into this directory.
    #[arg(long)]
    pub draw: Option<PathBuf>,
}

fn parse_init(s: &str) -> anyhow::Result<Rect> {
    let v: Vec<f32> = s
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--init {s}: expected four numbers x,y,w,h"))?;
    if v.len() != 4 {
        bail!("--init {s}: expected four numbers x,y,w,h, got {}", v.len());
    }
    Ok(Rect {
        x: v[0],
        y: v[1],
        w: v[2],
        h: v[3],
    })
}

fn list_frames(dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    let dir = if dir.join("frames").is_dir() {
        dir.join("frames")
    } else {
        dir.to_path_buf()
    };
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("cannot read frames directory {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .map(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
                .unwrap_or(false)
        })
        .collect();
    v.sort();
    if v.is_empty() {
        bail!("no PNG or JPEG frames in {}", dir.display());
    }
    Ok(v)
}

fn draw_rect(img: &mut RgbImage, r: Rect, c: Rgb<u8>) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let x0 = r.x.round() as i64;
    let y0 = r.y.round() as i64;
    let x1 = (r.x + r.w).round() as i64;
    let y1 = (r.y + r.h).round() as i64;
    for t in 0..2 {
        for x in x0..=x1 {
            for y in [y0 + t, y1 - t] {
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    img.put_pixel(x as u32, y as u32, c);
                }
            }
        }
        for y in y0..=y1 {
            for x in [x0 + t, x1 - t] {
                if (0..w).contains(&x) && (0..h).contains(&y) {
                    img.put_pixel(x as u32, y as u32, c);
                }
            }
        }
    }
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let init = parse_init(&args.init)?;
    let kind = TrackerKind::parse(&args.tracker)
        .with_context(|| format!("--tracker {}: expected csrt, kcf or mosse", args.tracker))?;
    let frames = list_frames(&args.frames_dir)?;
    if let Some(d) = &args.draw {
        std::fs::create_dir_all(d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let mut tracker = create(kind);
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let mut out = std::io::BufWriter::new(file);
    writeln!(out, "frame,file,x,y,w,h,confidence,lost")?;
    let mut lost_frames = 0usize;
    let t0 = std::time::Instant::now();
    for (i, path) in frames.iter().enumerate() {
        let mut img = image::open(path)
            .with_context(|| format!("frame {i}: cannot decode {}", path.display()))?
            .to_rgb8();
        let (rect, conf, lost) = if i == 0 {
            tracker
                .init(&img, init)
                .with_context(|| format!("frame 0 ({}): --init {}", path.display(), args.init))?;
            (init, f32::INFINITY, false)
        } else {
            let o = tracker
                .update(&img)
                .with_context(|| format!("frame {i} ({})", path.display()))?;
            (o.rect, o.confidence, o.lost)
        };
        lost_frames += usize::from(lost);
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        writeln!(
            out,
            "{i},{name},{:.2},{:.2},{:.2},{:.2},{:.3},{}",
            rect.x,
            rect.y,
            rect.w,
            rect.h,
            conf,
            u8::from(lost)
        )?;
        if let Some(d) = &args.draw {
            let c = if lost {
                Rgb([255, 220, 0])
            } else {
                Rgb([255, 0, 0])
            };
            draw_rect(&mut img, rect, c);
            let stem = path.file_stem().and_then(|n| n.to_str()).unwrap_or("frame");
            let p = d.join(format!("{stem}.png"));
            img.save(&p)
                .with_context(|| format!("cannot write {}", p.display()))?;
        }
    }
    out.flush()?;
    let secs = t0.elapsed().as_secs_f64();
    eprintln!(
        "{}: {} frames, {} reported lost, {:.1} frames/s including decoding; boxes in {}",
        tracker.name(),
        frames.len(),
        lost_frames,
        frames.len() as f64 / secs.max(1e-9),
        args.out.display()
    );
    Ok(())
}
