//! The progress bar every long command shows (hidden with `-q/--quiet`).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `total` frames, or a hidden one when `quiet`.
///
/// The bar's ETA comes from the time per frame since the last
/// [`ProgressBar::reset_eta`]; a command with set-up work before its first
/// frame (a world to build, references to load) calls it when frames start,
/// or that set-up time is read as the first frame's and multiplied by every
/// frame left.
pub fn bar(total: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    if let Ok(st) = ProgressStyle::with_template(
        "{msg:>22} [{bar:40}] {pos}/{len} frames, {per_sec}, eta {eta}",
    ) {
        pb.set_style(st.progress_chars("=> "));
    }
    pb
}
