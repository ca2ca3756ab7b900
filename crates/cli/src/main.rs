//! The `glidepath` binary.

use clap::{Parser, Subcommand};

/// Vision-based runway detection and land/abort monitor for fixed-wing UAVs.
#[derive(Parser)]
#[command(name = "glidepath", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {}

fn main() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {}
}
