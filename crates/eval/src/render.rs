//! Text, Markdown and JSON renderings of evaluation reports.

use serde::Serialize;

use crate::metrics::{
    summarize_labels, summarize_weather, BinReport, LabelSummary, ScenarioReport, BINS,
};
use glidepath_io::Decision;

/// Percentage with one decimal, or `-` when undefined.
pub fn pct(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |x| format!("{:.1}%", 100.0 * x))
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

fn decision_name(d: Option<Decision>) -> &'static str {
    match d {
        Some(Decision::Land) => "LAND",
        Some(Decision::Abort) => "ABORT",
        Some(Decision::Standby) => "STANDBY",
        None => "missing",
    }
}

/// `1-3, 7, 9-12`, with at most `max` runs and an ellipsis after.
pub fn frame_ranges(frames: &[u64], max: usize) -> String {
    let mut runs: Vec<(u64, u64)> = Vec::new();
    for &f in frames {
        match runs.last_mut() {
            Some((_, hi)) if *hi + 1 == f => *hi = f,
            _ => runs.push((f, f)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(max)
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    if runs.len() > max {
        parts.push("…".to_string());
    }
    parts.join(", ")
}

fn cell(b: &BinReport, class: bool) -> String {
    let acc = if class {
        b.class_accuracy
    } else {
        b.located_accuracy
    };
    if b.counts.frames == 0 {
        "-".to_string()
    } else {
        format!("{} (n={})", pct(acc), b.counts.frames)
    }
}

/// A plain-text table with left-aligned first column and right-aligned rest.
fn text_table(header: &[String], rows: &[Vec<String>]) -> String {
    let ncol = header.len();
    let mut w = vec![0usize; ncol];
    for r in std::iter::once(header).chain(rows.iter().map(Vec::as_slice)) {
        for (k, c) in r.iter().enumerate().take(ncol) {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let line = |r: &[String]| {
        let mut s = String::new();
        for (k, c) in r.iter().enumerate().take(ncol) {
            let pad = w[k].saturating_sub(c.chars().count());
            if k == 0 {
                s.push_str(c);
                s.push_str(&" ".repeat(pad));
            } else {
                s.push_str("  ");
                s.push_str(&" ".repeat(pad));
                s.push_str(c);
            }
        }
        s.trim_end().to_string()
    };
    let mut out = line(header);
    out.push('\n');
    out.push_str(&"-".repeat(w.iter().sum::<usize>() + 2 * (ncol.saturating_sub(1))));
    out.push('\n');
    for r in rows {
        out.push_str(&line(r));
        out.push('\n');
    }
    out
}

fn md_table(header: &[String], rows: &[Vec<String>]) -> String {
    let mut out = format!("| {} |\n", header.join(" | "));
    out.push('|');
    for k in 0..header.len() {
        out.push_str(if k == 0 { "---|" } else { "---:|" });
    }
    out.push('\n');
    for r in rows {
        out.push_str(&format!("| {} |\n", r.join(" | ")));
    }
    out
}

/// Rows of a bins × labels table.
fn bin_label_rows(labels: &[LabelSummary], class: bool) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header = vec!["Distance range".to_string()];
    header.extend(labels.iter().map(|l| {
        if l.scenarios == 1 {
            l.label.clone()
        } else {
            format!("{} ({} scenarios)", l.label, l.scenarios)
        }
    }));
    let mut rows = Vec::new();
    for (k, b) in BINS.iter().enumerate() {
        let mut r = vec![b.title()];
        r.extend(labels.iter().map(|l| cell(&l.bins[k], class)));
        rows.push(r);
    }
    let mut r = vec!["all frames".to_string()];
    r.extend(labels.iter().map(|l| cell(&l.all, class)));
    rows.push(r);
    (header, rows)
}

fn scenario_rows(reports: &[ScenarioReport]) -> (Vec<String>, Vec<Vec<String>>) {
    let header: Vec<String> = [
        "scenario",
        "label",
        "frames",
        "missing",
        "class acc",
        "located acc",
        "mean IoU",
        "FP rate",
        "ms mean",
        "ms p95",
        "final",
        "on_track",
        "final right",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows = reports
        .iter()
        .map(|r| {
            let (fd, ot, ok) = match &r.final_decision {
                Some(f) => (
                    decision_name(f.decision).to_string(),
                    u8::from(f.on_track).to_string(),
                    if f.correct { "yes" } else { "NO" }.to_string(),
                ),
                None => ("-".into(), "-".into(), "-".into()),
            };
            vec![
                r.name.clone(),
                r.label.clone(),
                r.all.counts.frames.to_string(),
                r.missing_frames.len().to_string(),
                pct(r.all.class_accuracy),
                pct(r.all.located_accuracy),
                num(r.mean_iou, 3),
                if r.no_runway_frames == 0 {
                    "-".to_string()
                } else {
                    format!(
                        "{} ({}/{})",
                        pct(r.false_positive_rate),
                        r.false_positives,
                        r.no_runway_frames
                    )
                },
                num(r.ms_mean, 1),
                num(r.ms_p95, 1),
                fd,
                ot,
                ok,
            ]
        })
        .collect();
    (header, rows)
}

/// The vision-only pose errors, one row per scenario that has a pose.
fn pose_rows(reports: &[ScenarioReport]) -> Option<(Vec<String>, Vec<Vec<String>>)> {
    let header: Vec<String> = [
        "scenario",
        "frames with pose",
        "lateral err median m",
        "lateral err p90 m",
        "range err median m",
        "range err median",
        "range err p90",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<Vec<String>> = reports
        .iter()
        .filter_map(|r| {
            let p = r.pose.as_ref()?;
            Some(vec![
                r.name.clone(),
                p.frames.to_string(),
                format!("{:.1}", p.lateral_err_median_m),
                format!("{:.1}", p.lateral_err_p90_m),
                format!("{:.1}", p.range_err_median_m),
                pct(Some(p.range_err_median_rel)),
                pct(Some(p.range_err_p90_rel)),
            ])
        })
        .collect();
    (!rows.is_empty()).then_some((header, rows))
}

fn notes(reports: &[ScenarioReport]) -> Vec<String> {
    let mut out = Vec::new();
    for r in reports {
        if !r.missing_frames.is_empty() {
            out.push(format!(
                "{}: {} truth frame(s) missing from the results, counted as not detected: {}",
                r.name,
                r.missing_frames.len(),
                frame_ranges(&r.missing_frames, 8)
            ));
        }
        if !r.extra_frames.is_empty() {
            out.push(format!(
                "{}: {} result frame(s) not in the truth, ignored: {}",
                r.name,
                r.extra_frames.len(),
                frame_ranges(&r.extra_frames, 8)
            ));
        }
        if r.outside_bins > 0 {
            out.push(format!(
                "{}: {} frame(s) with unknown distance or beyond 1300 m count only in \"all frames\"",
                r.name, r.outside_bins
            ));
        }
    }
    out
}

/// The plain-text report: Table I (class accuracy per bin × label), the
/// same for located accuracy, then one row of metrics per scenario.
pub fn render_table(reports: &[ScenarioReport]) -> String {
    let labels = summarize_labels(reports);
    let mut out = String::new();
    out.push_str(
        "Table I - class accuracy (detected == visible) per distance bin and scenario label\n",
    );
    out.push_str("(frames pooled over the scenarios with each label; n = frames in the bin)\n\n");
    let (h, rows) = bin_label_rows(&labels, true);
    out.push_str(&text_table(&h, &rows));
    out.push_str("\nLocated accuracy (visible frames need a box with IoU >= 0.5; frames without runway need no detection)\n\n");
    let (h, rows) = bin_label_rows(&labels, false);
    out.push_str(&text_table(&h, &rows));
    let weather = summarize_weather(reports);
    if weather.len() > 1 {
        out.push_str("\nClass accuracy per distance bin and weather (scenario.json)\n\n");
        let (h, rows) = bin_label_rows(&weather, true);
        out.push_str(&text_table(&h, &rows));
        out.push_str("\nLocated accuracy per distance bin and weather\n\n");
        let (h, rows) = bin_label_rows(&weather, false);
        out.push_str(&text_table(&h, &rows));
    }
    out.push_str("\nPer scenario\n\n");
    let (h, rows) = scenario_rows(reports);
    out.push_str(&text_table(&h, &rows));
    if let Some((h, rows)) = pose_rows(reports) {
        out.push_str("\nVision-only pose against the truth (frames with a detected polygon)\n\n");
        out.push_str(&text_table(&h, &rows));
    }
    let n = notes(reports);
    if !n.is_empty() {
        out.push('\n');
        for line in n {
            out.push_str(&line);
            out.push('\n');
        }
    }
    out
}

/// The same report as Markdown tables.
pub fn render_markdown(reports: &[ScenarioReport]) -> String {
    let labels = summarize_labels(reports);
    let mut out = String::new();
    out.push_str("### Table I: class accuracy per distance bin and scenario label\n\n");
    out.push_str("Frames pooled over the scenarios with each label; n = frames in the bin.\n\n");
    let (h, rows) = bin_label_rows(&labels, true);
    out.push_str(&md_table(&h, &rows));
    out.push_str("\n### Located accuracy (IoU ≥ 0.5)\n\n");
    let (h, rows) = bin_label_rows(&labels, false);
    out.push_str(&md_table(&h, &rows));
    let weather = summarize_weather(reports);
    if weather.len() > 1 {
        out.push_str("\n### Class accuracy per distance bin and weather\n\n");
        let (h, rows) = bin_label_rows(&weather, true);
        out.push_str(&md_table(&h, &rows));
        out.push_str("\n### Located accuracy (IoU ≥ 0.5) per distance bin and weather\n\n");
        let (h, rows) = bin_label_rows(&weather, false);
        out.push_str(&md_table(&h, &rows));
    }
    out.push_str("\n### Per scenario\n\n");
    let (h, rows) = scenario_rows(reports);
    out.push_str(&md_table(&h, &rows));
    out.push_str("\n### Class accuracy per bin, per scenario\n\n");
    let mut h = vec!["scenario".to_string(), "label".to_string()];
    h.extend(BINS.iter().map(|b| b.title()));
    h.push("all".to_string());
    let rows: Vec<Vec<String>> = reports
        .iter()
        .map(|r| {
            let mut row = vec![r.name.clone(), r.label.clone()];
            row.extend(r.bins.iter().map(|b| cell(b, true)));
            row.push(cell(&r.all, true));
            row
        })
        .collect();
    out.push_str(&md_table(&h, &rows));
    if let Some((h, rows)) = pose_rows(reports) {
        out.push_str("\n### Vision-only pose against the truth\n\n");
        out.push_str(&md_table(&h, &rows));
    }
    let n = notes(reports);
    if !n.is_empty() {
        out.push('\n');
        for line in n {
            out.push_str(&format!("- {line}\n"));
        }
    }
    out
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
pub struct EvalSummary<'a> {
    /// Table I and the located accuracy, pooled per label.
    pub labels: Vec<LabelSummary>,
    /// The same, pooled per weather (scenarios with a weather in scenario.json).
    pub weather: Vec<LabelSummary>,
    /// One report per scenario.
    pub scenarios: &'a [ScenarioReport],
}

/// The reports as pretty JSON (`{"labels": [...], "scenarios": [...]}`).
pub fn render_json(reports: &[ScenarioReport]) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(&EvalSummary {
        labels: summarize_labels(reports),
        weather: summarize_weather(reports),
        scenarios: reports,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(frame_ranges(&[1, 2, 3, 7, 9, 10], 8), "1-3, 7, 9-10");
        assert_eq!(frame_ranges(&[1, 3, 5], 2), "1, 3, …");
        assert_eq!(frame_ranges(&[], 2), "");
    }
}
