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
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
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
    let pb = crate::progress::bar(frames.len() as u64, args.quiet);
    pb.set_message(tracker.name().to_string());
    crate::progress::frames_started(&pb);
    for (i, path) in frames.iter().enumerate() {
        pb.set_position(i as u64);
        let mut img = image::open(path)
            .with_context(|| format!("frame {i}: cannot decode {}", path.display()))?
            .into_rgb8();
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
    pb.finish_and_clear();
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured frame with a bright textured block at (bx, by), 24x16 px.
    fn frame(w: u32, h: u32, bx: u32, by: u32) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| {
            let n = ((x * 7 + y * 13) % 17) as u8 * 4;
            if (bx..bx + 24).contains(&x) && (by..by + 16).contains(&y) {
                let c = if ((x - bx) / 4 + (y - by) / 4) % 2 == 0 {
                    230
                } else {
                    120
                };
                Rgb([c, c - n / 2, 60 + n])
            } else {
                Rgb([70 + n, 90 + n, 60])
            }
        })
    }

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("glidepath-track-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("frames")).unwrap();
        d
    }

    fn args(dir: &Path, init: &str) -> Args {
        Args {
            frames_dir: dir.to_path_buf(),
            init: init.into(),
            tracker: "csrt".into(),
            out: dir.join("boxes.csv"),
            draw: None,
            quiet: true,
        }
    }

    #[test]
    fn init_box_is_parsed_and_bad_ones_are_named() {
        let r = parse_init("10, 20.5,30,40").unwrap();
        assert_eq!((r.x, r.y, r.w, r.h), (10.0, 20.5, 30.0, 40.0));
        for bad in ["1,2,3", "1,2,3,4,5", "a,b,c,d", ""] {
            let e = parse_init(bad).unwrap_err().to_string();
            assert!(e.contains("--init"), "{bad}: {e}");
        }
    }

    #[test]
    fn follows_a_moving_block_and_writes_one_row_per_frame() {
        let d = temp_dir("ok");
        for i in 0..8u32 {
            frame(160, 120, 40 + 3 * i, 50 + i)
                .save(d.join("frames").join(format!("{i:04}.png")))
                .unwrap();
        }
        run(args(&d, "40,50,24,16")).unwrap();
        let csv = std::fs::read_to_string(d.join("boxes.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().collect();
        assert_eq!(rows[0], "frame,file,x,y,w,h,confidence,lost");
        assert_eq!(rows.len(), 9);
        let last: Vec<&str> = rows[8].split(',').collect();
        assert_eq!(last[1], "0007.png");
        let (x, y): (f32, f32) = (last[2].parse().unwrap(), last[3].parse().unwrap());
        assert!((x - 61.0).abs() < 3.0 && (y - 57.0).abs() < 3.0, "{x},{y}");
        assert_eq!(last[7], "0");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn bad_input_names_the_flag_or_the_frame() {
        let d = temp_dir("bad");
        frame(160, 120, 40, 50)
            .save(d.join("frames").join("0000.png"))
            .unwrap();
        frame(160, 120, 43, 51)
            .save(d.join("frames").join("0001.png"))
            .unwrap();
        frame(100, 80, 40, 50)
            .save(d.join("frames").join("0002.png"))
            .unwrap();
        let e = format!("{:#}", run(args(&d, "400,50,24,16")).unwrap_err());
        assert!(e.contains("--init") && e.contains("outside"), "{e}");
        let e = format!("{:#}", run(args(&d, "40,50,0,16")).unwrap_err());
        assert!(e.contains("--init") && e.contains("too small"), "{e}");
        let e = format!("{:#}", run(args(&d, "40,50,24,16")).unwrap_err());
        assert!(e.contains("frame 2") && e.contains("100x80"), "{e}");
        let mut a = args(&d, "40,50,24,16");
        a.tracker = "nope".into();
        let e = format!("{:#}", run(a).unwrap_err());
        assert!(e.contains("--tracker nope"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
