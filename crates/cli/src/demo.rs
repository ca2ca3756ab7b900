//! `glidepath demo`.

/// Arguments of `glidepath demo`.
#[derive(clap::Args)]
pub struct Args {}

/// Runs the subcommand.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`glidepath demo` is not built yet")
}
