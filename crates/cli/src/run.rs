//! `glidepath run`.

/// Arguments of `glidepath run`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath run` is not built yet")
}
