//! `glidepath sim`: render a synthetic approach scenario (or the standard suite).

use anyhow::{bail, Context};
use glidepath_sim::{
    render_references, render_scenario_in, render_suite, suite_plan, Profile, SimConfig, Textures,
    Weather,
};
use std::path::{Path, PathBuf};

use crate::progress::bar;

/// Arguments of `glidepath sim`.
#[derive(clap::Args)]
pub struct Args {
    /// Output scenario directory (with --suite: the suite directory).
    pub out: PathBuf,
    /// Flight profile: nominal, crosswind, off-track, turn-onto-final, go-around.
    #[arg(long, default_value = "nominal")]
    pub profile: String,
    /// Weather: clear, haze, fog, rain, dusk, night.
    #[arg(long, default_value = "clear")]
    pub weather: String,
    /// Seed of trajectory, turbulence and noise (and of the world unless --scene-seed).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Seed of the world (runway, airfield, landscape); default: --seed.
    #[arg(long)]
    pub scene_seed: Option<u64>,
    /// Number of frames.
    #[arg(long, default_value_t = 200)]
    pub frames: usize,
    /// Frames per second (the flight lasts (frames - 1) / fps seconds).
    #[arg(long, default_value_t = 5.0)]
    pub fps: f64,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720")]
    pub size: String,
    /// Horizontal field of view, degrees.
    #[arg(long, default_value_t = 56.0)]
    pub hfov: f64,
    /// A runway.json to place in the world instead of a seeded runway.
    #[arg(long)]
    pub runway: Option<PathBuf>,
    /// Also render refs/ from a clear-weather prior flight.
    #[arg(long)]
    pub refs: bool,
    /// Write PNG frames instead of JPEG.
    #[arg(long)]
    pub png: bool,
    /// Real surface textures: a directory of orthophoto tiles (the UC Merced
    /// runway class, not part of the repository), or `procedural`; default:
    /// the directory in $GLIDEPATH_SIM_TEXTURES if set, else procedural.
    #[arg(long)]
    pub textures: Option<String>,
    /// Render the standard suite into OUT.
    #[arg(long)]
    pub suite: bool,
    /// Clear what an earlier `sim` wrote into a non-empty OUT (frames/, refs/,
    /// the scenario files; with --suite the suite's scenario directories and
    /// refs/) before writing. Without it a non-empty OUT is refused.
    #[arg(long)]
    pub force: bool,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The files `sim` writes in a scenario directory.
const SCENARIO_FILES: [&str; 5] = [
    "telemetry.csv",
    "truth.csv",
    "camera.json",
    "runway.json",
    "scenario.json",
];
/// The directories `sim` writes in a scenario directory.
const SCENARIO_DIRS: [&str; 2] = ["frames", "refs"];

/// Removes `p` (a file, a directory with everything in it, or a link, not
/// followed) if it exists; says whether it did.
fn remove(p: &Path) -> anyhow::Result<bool> {
    let Ok(meta) = std::fs::symlink_metadata(p) else {
        return Ok(false);
    };
    if meta.is_dir() {
        std::fs::remove_dir_all(p)
    } else {
        std::fs::remove_file(p)
    }
    .with_context(|| format!("--force: cannot remove {}", p.display()))?;
    Ok(true)
}

/// Removes what `sim` writes into the scenario directory `dir`; returns the
/// names removed.
fn clear_scenario(dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut gone = Vec::new();
    for name in SCENARIO_DIRS.iter().chain(SCENARIO_FILES.iter()) {
        if remove(&dir.join(name))? {
            gone.push(name.to_string());
        }
    }
    Ok(gone)
}

fn is_empty_dir(dir: &Path) -> anyhow::Result<bool> {
    Ok(std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .next()
        .is_none())
}

/// Refuses a non-empty OUT without `--force` (an earlier scenario's frames
/// and references would stay and mix with the new ones); with `--force`
/// removes what `sim` writes there and says what it removed and what it kept.
/// `suite` names the scenario directories of `--suite`.
fn prepare_out(out: &Path, force: bool, suite: Option<&[String]>) -> anyhow::Result<()> {
    let Ok(meta) = std::fs::metadata(out) else {
        return Ok(());
    };
    if !meta.is_dir() {
        bail!("{}: exists and is not a directory", out.display());
    }
    if is_empty_dir(out)? {
        return Ok(());
    }
    if !force {
        bail!(
            "{}: the output directory is not empty (an earlier scenario's frames and \
             references would mix with the new ones); give --force to clear what sim \
             wrote there, or choose an empty or new directory",
            out.display()
        );
    }
    let mut gone = Vec::new();
    match suite {
        None => gone = clear_scenario(out)?,
        Some(names) => {
            if remove(&out.join("refs"))? {
                gone.push("refs".to_string());
            }
            for n in names {
                let dir = out.join(n);
                if !dir.is_dir() {
                    continue;
                }
                let inner = clear_scenario(&dir)?;
                if is_empty_dir(&dir)? {
                    remove(&dir)?;
                    gone.push(n.clone());
                } else {
                    gone.extend(inner.into_iter().map(|i| format!("{n}/{i}")));
                }
            }
        }
    }
    let mut kept: Vec<String> = std::fs::read_dir(out)
        .with_context(|| format!("reading {}", out.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    kept.sort();
    let mut msg = format!(
        "--force: cleared {} in {}",
        if gone.is_empty() {
            "nothing sim writes".to_string()
        } else {
            gone.join(", ")
        },
        out.display()
    );
    if !kept.is_empty() {
        msg.push_str(&format!(
            "; kept what sim does not write: {}",
            kept.join(", ")
        ));
    }
    eprintln!("{msg}");
    Ok(())
}

fn parse_size(s: &str) -> anyhow::Result<(u32, u32)> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .with_context(|| format!("--size {s}: expected WIDTHxHEIGHT"))?;
    Ok((
        w.trim()
            .parse()
            .with_context(|| format!("--size {s}: bad width"))?,
        h.trim()
            .parse()
            .with_context(|| format!("--size {s}: bad height"))?,
    ))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let Some(profile) = Profile::parse(&args.profile) else {
        bail!(
            "--profile {}: expected nominal, crosswind, off-track, turn-onto-final or go-around",
            args.profile
        )
    };
    let Some(weather) = Weather::parse(&args.weather) else {
        bail!(
            "--weather {}: expected clear, haze, fog, rain, dusk or night",
            args.weather
        )
    };
    let (width, height) = parse_size(&args.size)?;
    let runway = match &args.runway {
        Some(p) => Some(glidepath_io::read_runway(p)?),
        None => None,
    };
    let cfg = SimConfig {
        profile,
        weather,
        seed: args.seed,
        scene_seed: args.scene_seed,
        frames: args.frames,
        fps: args.fps,
        width,
        height,
        hfov_deg: args.hfov,
        runway,
        refs: args.refs,
        png: args.png,
        textures: match args.textures.as_deref() {
            None | Some("auto") => Textures::Auto,
            Some("procedural") => Textures::Procedural,
            Some(d) => Textures::Dir(PathBuf::from(d)),
        },
        ..SimConfig::default()
    };
    let v = 1350.0 / cfg.duration().max(1e-9);
    if !(15.0..=90.0).contains(&v) && !args.quiet {
        eprintln!(
            "note: {} frames at {} fps fly the approach in {:.1} s (about {:.0} m/s); \
             frames/fps near 40 s gives a realistic speed",
            cfg.frames,
            cfg.fps,
            cfg.duration(),
            v
        );
    }
    let plan = args.suite.then(|| suite_plan(&cfg));
    let names: Option<Vec<String>> = plan
        .as_ref()
        .map(|p| p.iter().map(|e| e.name.clone()).collect());
    prepare_out(&args.out, args.force, names.as_deref())?;
    let t0 = std::time::Instant::now();
    if let Some(plan) = plan {
        let total: usize = plan.iter().map(|e| e.config.frames).sum();
        let pb = bar(total as u64, args.quiet);
        pb.set_message("building world");
        let names = names.unwrap_or_default();
        let started = std::sync::Once::new();
        let cb = |i: usize, _n: usize, _d: usize, _t: usize| {
            // The world build before the first frame is not a frame's time.
            started.call_once(|| crate::progress::frames_started(&pb));
            pb.set_message(names.get(i).cloned().unwrap_or_default());
            // One call per frame done. Not `set_position(d)`: frames finish on
            // several threads, and a smaller count arriving after a larger one
            // is a backwards seek that restarts the bar's rate estimate.
            pb.inc(1);
        };
        let dirs = render_suite(&args.out, &cfg, Some(&cb))?;
        pb.finish_and_clear();
        let secs = t0.elapsed().as_secs_f64();
        println!(
            "wrote {} scenarios ({} frames) to {} in {:.1} s ({:.1} frames/s)",
            dirs.len(),
            total,
            args.out.display(),
            secs,
            total as f64 / secs
        );
    } else {
        let pb = bar(cfg.frames as u64, args.quiet);
        pb.set_message("building world");
        cfg.validate()?;
        let scene = cfg.build_scene()?;
        log::info!("world built in {:.1} s", t0.elapsed().as_secs_f64());
        // The world build is not a frame's time: counted as the first
        // frame's, it inflated the time left (a 27 s job showed "25m").
        crate::progress::frames_started(&pb);
        pb.set_message(format!("{} {}", weather.name(), profile.name()));
        // One call per frame done (frames finish on several threads, so `d`
        // may arrive out of order: as a position that is a backwards seek,
        // which restarts the rate estimate).
        let cb = |_d: usize, _n: usize| pb.inc(1);
        render_scenario_in(&scene, &args.out, &cfg, Some(&cb))?;
        if cfg.refs {
            pb.set_message("references");
            render_references(&scene, &args.out.join("refs"), &cfg)?;
        }
        pb.finish_and_clear();
        let secs = t0.elapsed().as_secs_f64();
        println!(
            "wrote {} frames to {} in {:.1} s ({:.1} frames/s including world build)",
            cfg.frames,
            args.out.display(),
            secs,
            cfg.frames as f64 / secs
        );
    }
    Ok(())
}
