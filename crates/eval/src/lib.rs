//! Evaluation of per-frame results against truth, as `FORMATS.md`
//! ("Evaluation") defines it: class and located accuracy per distance bin
//! (the seed paper's Table I), mean IoU, false-positive rate, time per frame
//! and the final decision; rendered as text, Markdown, JSON or a PNG chart.
//!
//! ```no_run
//! # fn main() -> Result<(), glidepath_eval::EvalError> {
//! use std::path::Path;
//! let report = glidepath_eval::evaluate_dir(Path::new("examples/tiny_clear"), None)?;
//! print!("{}", glidepath_eval::render_table(&[report]));
//! # Ok(()) }
//! ```

mod metrics;
mod plot;
mod render;

use std::path::{Path, PathBuf};

use glidepath_io::{read_results, read_truth, scenario_info_for_dir, IoError};

pub use metrics::{
    bin_of, evaluate, iou, label_rank, percentile_nearest_rank, pose_report, summarize_labels,
    summarize_weather, Bin, BinReport, Counts, FinalDecision, LabelSummary, PoseReport,
    ScenarioReport, BINS, LOCATED_IOU,
};
pub use plot::plot_accuracy;
pub use render::{frame_ranges, pct, render_json, render_markdown, render_table, EvalSummary};

/// Errors of evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A scenario or results file is missing or invalid.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A path holds neither a scenario (`truth.csv`) nor scenarios below it.
    #[error("{}: no truth.csv here nor in any directory directly below", .0.display())]
    NoScenario(PathBuf),
    /// The plot could not be drawn or written.
    #[error("{}: cannot write the plot: {message}", .path.display())]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// The name of a scenario directory (its last path component).
pub fn scenario_name(dir: &Path) -> String {
    let canon = dir.canonicalize().ok();
    canon
        .as_deref()
        .unwrap_or(dir)
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}

/// Evaluates one scenario directory: `truth.csv` against `results`
/// (default `SCENARIO/results.csv`), labelled from `scenario.json` or the
/// directory name.
pub fn evaluate_dir(dir: &Path, results: Option<&Path>) -> Result<ScenarioReport, EvalError> {
    let truth = read_truth(&dir.join("truth.csv"))?;
    let default = dir.join("results.csv");
    let results = read_results(results.unwrap_or(&default))?;
    let info = scenario_info_for_dir(dir)?;
    let mut report = evaluate(&truth, &results, &scenario_name(dir), &info.label);
    report.weather = info.weather;
    Ok(report)
}

/// The scenario directories a path stands for: itself when it holds
/// `truth.csv`, else every directory directly below it that does (sorted).
pub fn find_scenarios(path: &Path) -> Result<Vec<PathBuf>, EvalError> {
    if path.join("truth.csv").is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let rd = std::fs::read_dir(path).map_err(|e| IoError::File {
        path: path.to_path_buf(),
        source: e,
    })?;
    let mut out: Vec<PathBuf> = rd
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_dir() && p.join("truth.csv").is_file())
        .collect();
    if out.is_empty() {
        return Err(EvalError::NoScenario(path.to_path_buf()));
    }
    out.sort();
    Ok(out)
}
