//! `glidepath eval`.

/// Arguments of `glidepath eval`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath eval` is not built yet")
}
