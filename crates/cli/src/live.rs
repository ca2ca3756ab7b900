//! `glidepath live`.

/// Arguments of `glidepath live`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath live` is not built yet")
}
