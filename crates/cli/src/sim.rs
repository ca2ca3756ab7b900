//! `glidepath sim`.

/// Arguments of `glidepath sim`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath sim` is not built yet")
}
