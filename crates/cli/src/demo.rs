//! `glidepath demo`: simulate two short approaches, run the monitor, evaluate.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use glidepath_sim::{render_references, render_scenario_in, Profile, SimConfig, Weather};

use crate::inputs::ScenarioArgs;
use crate::run;

/// Arguments of `glidepath demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output directory (created; existing scenario files in it are overwritten).
    #[arg(long, default_value = "glidepath-demo")]
    pub out: PathBuf,
    /// Frames per scenario.
    #[arg(long, default_value_t = 60)]
    pub frames: usize,
    /// Frame width, pixels.
    #[arg(long, default_value_t = 960)]
    pub width: u32,
    /// Frame height, pixels.
    #[arg(long, default_value_t = 540)]
    pub height: u32,
    /// World and flight seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Skip the annotated video.
    #[arg(long)]
    pub no_video: bool,
    /// Decision rule.
    #[arg(long, value_enum, default_value = "default")]
    pub decision: run::DecisionArg,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
    /// The operator view, watching both approaches.
    #[command(flatten)]
    pub web: crate::web::WebArgs,
}

fn copy_dir(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for e in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let e = e?;
        if e.path().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name()))
                .with_context(|| format!("copying {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let base = SimConfig {
        frames: args.frames,
        width: args.width,
        height: args.height,
        seed: args.seed,
        scene_seed: Some(args.seed),
        refs: false,
        ..SimConfig::default()
    };
    base.validate()?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    println!(
        "simulating 2 approaches of {} frames at {}x{} into {}",
        args.frames,
        args.width,
        args.height,
        args.out.display()
    );
    let pb = crate::progress::bar(2 * args.frames as u64, args.quiet);
    pb.set_message("building world");
    let scene = base.build_scene()?;
    let refs = args.out.join("refs");
    pb.set_message("references");
    render_references(&scene, &refs, &base)?;
    // The world and the references are not frames: the ETA counts from here.
    crate::progress::frames_started(&pb);
    let plan = [
        ("clear_nominal", Profile::Nominal, Weather::Clear),
        ("clear_off_track", Profile::OffTrack, Weather::Clear),
    ];
    let mut dirs = Vec::new();
    for (k, (name, profile, weather)) in plan.iter().enumerate() {
        let dir = args.out.join(name);
        let cfg = SimConfig {
            profile: *profile,
            weather: *weather,
            seed: args.seed.wrapping_mul(1000).wrapping_add(k as u64 + 1),
            ..base.clone()
        };
        pb.set_message(name.to_string());
        // One call per frame done (they finish on several threads).
        let cb = |_d: usize, _n: usize| pb.inc(1);
        render_scenario_in(&scene, &dir, &cfg, Some(&cb))
            .with_context(|| format!("simulating {}", dir.display()))?;
        copy_dir(&refs, &dir.join("refs"))?;
        dirs.push(dir);
    }
    pb.finish_and_clear();
    println!("simulated in {:.1} s", t0.elapsed().as_secs_f64());

    let web = crate::web::start(&args.web)?;
    let mut outputs = Vec::new();
    for (k, dir) in dirs.iter().enumerate() {
        let annotate = if args.no_video {
            None
        } else {
            Some(dir.join("annotated.mp4"))
        };
        let a = run::Args {
            paths: ScenarioArgs {
                scenario: Some(dir.clone()),
                ..Default::default()
            },
            out: dir.join("results.csv"),
            jsonl: None,
            annotate_sdp: None,
            decision: Some(args.decision),
            tracker: None,
            stills: false,
            telemetry: None,
            annotate,
            log: None,
            fps: Some(base.fps),
            quiet: args.quiet,
            web: Default::default(),
        };
        println!("\n== {} ==", plan[k].0);
        let s = run::execute_with(&a, web.as_ref())?;
        run::print_summary(&s);
        outputs.push(s);
    }

    let mut reports = Vec::new();
    for d in &dirs {
        reports.push(
            glidepath_eval::evaluate_dir(d, None)
                .with_context(|| format!("evaluating {}", d.display()))?,
        );
    }
    println!();
    print!("{}", glidepath_eval::render_table(&reports));
    let plot = args.out.join("accuracy.png");
    glidepath_eval::plot_accuracy(&plot, &reports)?;

    println!("\nfiles:");
    for (d, s) in dirs.iter().zip(&outputs) {
        println!("  {}", s.results.display());
        if let Some(a) = &s.annotated {
            println!("  {}   (annotated review video)", a.display());
        }
        println!(
            "  {}   (truth, for evaluation)",
            d.join("truth.csv").display()
        );
    }
    println!("  {}   (accuracy per distance bin)", plot.display());
    println!("done in {:.1} s", t0.elapsed().as_secs_f64());
    crate::web::finish(&args.web, web);
    Ok(())
}
