//! The progress bar every long command shows (hidden with `-q/--quiet`).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `total` frames, or a hidden one when `quiet`. Until
/// [`frames_started`] it shows no time left: set-up work before the first
/// frame (a world to build, references to render) has no frame rate to go by.
pub fn bar(total: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(total);
    if let Ok(st) =
        ProgressStyle::with_template("{msg:>22} [{bar:40}] {pos}/{len} frames, {elapsed} so far")
    {
        pb.set_style(st.progress_chars("=> "));
    }
    // Redrawn while nothing advances, so the time so far is not stuck at 0s.
    pb.enable_steady_tick(std::time::Duration::from_millis(500));
    pb
}

/// Frames start now: the bar's rate and time left count from here (set-up
/// time read as the first frame's would be multiplied by every frame left).
pub fn frames_started(pb: &ProgressBar) {
    pb.disable_steady_tick();
    pb.reset_eta();
    if let Ok(st) = ProgressStyle::with_template(
        "{msg:>22} [{bar:40}] {pos}/{len} frames, {per_sec}, eta {eta}",
    ) {
        pb.set_style(st.progress_chars("=> "));
    }
}
