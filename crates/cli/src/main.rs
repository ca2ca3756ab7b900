//! The `glidepath` binary: one file per subcommand, all logic in the library crates.

use clap::{CommandFactory, Parser, Subcommand};

mod demo;
mod eval;
mod inputs;
mod live;
mod match_cmd;
mod outputs;
mod progress;
mod refs;
mod run;
mod sim;
mod track;
mod web;

/// Vision-based runway detection and land/abort monitor for fixed-wing UAVs.
#[derive(Parser)]
#[command(
    name = "glidepath",
    version,
    about = "Vision-based runway detection and land/abort monitor for fixed-wing UAVs"
)]
struct Cli {
    /// More log output on stderr: -v info, -vv debug (every frame's note), -vvv trace.
    /// RUST_LOG (e.g. RUST_LOG=glidepath=debug,retina=info) overrides it.
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: Command,
}

/// Logging to stderr at the level `-v` asks for, unless RUST_LOG says otherwise.
fn init_logging(verbose: u8) {
    let level = match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
}

#[derive(Subcommand)]
enum Command {
    /// Print a shell completion script to stdout (e.g. `glidepath completions bash > ~/.local/share/bash-completion/completions/glidepath`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Generate a small simulated approach, run the monitor on it and print the evaluation.
    Demo(demo::Args),
    /// Evaluate results against truth, per distance bin (the seed paper's Table I).
    Eval(eval::Args),
    /// Run the monitor on live telemetry and frames (MAVLink, X-Plane, video, network).
    Live(live::Args),
    /// Print the manual page (roff) to stdout (e.g. `glidepath man > glidepath.1; man ./glidepath.1`).
    Man,
    /// Match two images with SIFT and estimate their homography.
    Match(match_cmd::Args),
    /// Build a reference library from a prior flight.
    Refs(refs::Args),
    /// Run the monitor on a recorded or simulated scenario.
    Run(run::Args),
    /// Render a synthetic approach scenario with exact truth.
    Sim(sim::Args),
    /// Track a box through a frame sequence.
    Track(track::Args),
}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    init_logging(cli.verbose);
    match cli.command {
        Command::Completions { shell } => {
            let mut buf = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "glidepath", &mut buf);
            eval::emit(&String::from_utf8_lossy(&buf))
        }
        Command::Man => {
            let mut buf = Vec::new();
            clap_mangen::Man::new(Cli::command()).render(&mut buf)?;
            eval::emit(&String::from_utf8_lossy(&buf))
        }
        Command::Demo(a) => demo::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Live(a) => live::run(a),
        Command::Match(a) => match_cmd::run(a),
        Command::Refs(a) => refs::run(a),
        Command::Run(a) => run::run(a),
        Command::Sim(a) => sim::run(a),
        Command::Track(a) => track::run(a),
    }
}
