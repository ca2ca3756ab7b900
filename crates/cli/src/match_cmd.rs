//! `glidepath match`.

/// Arguments of `glidepath match`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath match` is not built yet")
}
