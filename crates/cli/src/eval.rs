//! `glidepath eval`: results against truth, per distance bin (Table I).

use std::path::PathBuf;

use anyhow::{bail, Context};

/// Arguments of `glidepath eval`.
#[derive(clap::Args)]
pub struct Args {
    /// Scenario directories (holding truth.csv), or parent directories whose
    /// sub-directories are scenarios.
    #[arg(required = true, value_name = "SCENARIO|DIR")]
    paths: Vec<PathBuf>,
    /// The results file; only with a single scenario [default: SCENARIO/results.csv].
    #[arg(long, value_name = "results.csv")]
    results: Option<PathBuf>,
    /// Print the report as JSON instead of text tables.
    #[arg(long, conflicts_with = "markdown")]
    json: bool,
    /// Print the report as Markdown tables instead of text tables.
    #[arg(long)]
    markdown: bool,
    /// Also write a PNG bar chart of accuracy per distance bin (like the paper's Fig. 8).
    #[arg(long, value_name = "accuracy.png")]
    plot: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut dirs = Vec::new();
    for p in &args.paths {
        dirs.extend(glidepath_eval::find_scenarios(p)?);
    }
    if args.results.is_some() && dirs.len() != 1 {
        bail!(
            "--results names one results file but {} scenarios were given; \
             without --results each scenario's own results.csv is used",
            dirs.len()
        );
    }
    let mut reports = Vec::with_capacity(dirs.len());
    for d in &dirs {
        let rep = glidepath_eval::evaluate_dir(d, args.results.as_deref())
            .with_context(|| format!("evaluating {}", d.display()))?;
        reports.push(rep);
    }
    let mut text = if args.json {
        glidepath_eval::render_json(&reports)? + "\n"
    } else if args.markdown {
        glidepath_eval::render_markdown(&reports)
    } else {
        glidepath_eval::render_table(&reports)
    };
    if let Some(p) = &args.plot {
        glidepath_eval::plot_accuracy(p, &reports)?;
        if args.json {
            eprintln!("plot written to {}", p.display());
        } else {
            text.push_str(&format!("\nplot written to {}\n", p.display()));
        }
    }
    emit(&text)
}

/// Writes to stdout; a closed pipe (`| head`) ends quietly instead of panicking.
pub fn emit(text: &str) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}
