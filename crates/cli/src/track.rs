//! `glidepath track`.

/// Arguments of `glidepath track`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath track` is not built yet")
}
