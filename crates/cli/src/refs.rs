//! `glidepath refs`.

/// Arguments of `glidepath refs`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath refs` is not built yet")
}
