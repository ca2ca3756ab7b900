//! `glidepath refs`: build a reference library from a prior flight.

use std::path::PathBuf;

use anyhow::Context;
use glidepath_video::refs::{
    build_references, read_frames_csv, select_from_truth, FramesInput, Selection,
};

/// Arguments of `glidepath refs`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["video", "frames_dir"])))]
#[command(group(clap::ArgGroup::new("corners").required(true).args(["frames", "truth"])))]
pub struct Args {
    /// The prior flight as an H.264 MP4 file.
    #[arg(long, value_name = "FILE")]
    pub video: Option<PathBuf>,
    /// The prior flight as a directory of PNG/JPEG frames (000000.png, ...).
    #[arg(long, value_name = "DIR")]
    pub frames_dir: Option<PathBuf>,
    /// CSV with `frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v[,distance_m]`: the frames to use and
    /// the runway's near-left, far-left, far-right, near-right corners in each.
    #[arg(long, value_name = "CSV")]
    pub frames: Option<PathBuf>,
    /// Take frames and corners from a truth.csv with corner columns instead.
    #[arg(long, value_name = "CSV")]
    pub truth: Option<PathBuf>,
    /// With --truth: every N-th frame number where the runway is visible (default 30).
    #[arg(long, value_name = "N", conflicts_with = "distances")]
    pub every: Option<u64>,
    /// With --truth: the visible frames nearest these distances to the landing point, metres.
    #[arg(long, value_name = "M,M,...", value_delimiter = ',')]
    pub distances: Option<Vec<f64>>,
    /// Output directory for the PNG crops and references.json.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Context kept around the runway on every side, as a fraction of the larger
    /// side of the corners' bounding box.
    #[arg(long, default_value_t = 0.5)]
    pub margin: f64,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let input = match (&args.video, &args.frames_dir) {
        (Some(v), None) => FramesInput::Video(v.clone()),
        (None, Some(d)) => FramesInput::Images(
            glidepath_io::list_frames(d)
                .with_context(|| format!("listing frames in {}", d.display()))?,
        ),
        _ => anyhow::bail!("give exactly one of --video FILE or --frames-dir DIR"),
    };
    let frames = match (&args.frames, &args.truth) {
        (Some(csv), None) => {
            if args.every.is_some() || args.distances.is_some() {
                anyhow::bail!("--every and --distances go with --truth, not --frames");
            }
            read_frames_csv(csv)?
        }
        (None, Some(truth)) => {
            let rows = glidepath_io::read_truth(truth)?;
            let sel = match (&args.distances, args.every) {
                (Some(d), _) => Selection::Distances(d.clone()),
                (None, Some(n)) => Selection::Every(n),
                (None, None) => Selection::Every(30),
            };
            select_from_truth(&rows, &sel)
                .with_context(|| format!("choosing frames from {}", truth.display()))?
        }
        _ => anyhow::bail!("give exactly one of --frames CSV or --truth CSV"),
    };
    let refs = build_references(&input, &frames, args.margin, &args.out, &mut |r, path| {
        eprintln!(
            "frame {:>6}  distance {:>7}  -> {}",
            r.frame,
            if r.distance_m >= 0.0 {
                format!("{:.0} m", r.distance_m)
            } else {
                "-".into()
            },
            path.display()
        );
    })?;
    println!(
        "wrote {} references and {}",
        refs.references.len(),
        args.out.join("references.json").display()
    );
    Ok(())
}
