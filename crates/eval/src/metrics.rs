//! Per-frame scoring and per-scenario reports, exactly as `FORMATS.md`
//! ("Evaluation") defines them.

use std::collections::{BTreeMap, HashMap};

use glidepath_io::{Decision, ResultRow, TruthRow};
use serde::Serialize;

/// IoU at or above which a detected box counts as located.
pub const LOCATED_IOU: f64 = 0.5;

/// A distance bin: it holds distances `d` with `low_m <= d < high_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Bin {
    /// The bin's letter, as in the seed paper.
    pub name: &'static str,
    /// Lower bound, metres (inclusive).
    pub low_m: f64,
    /// Upper bound, metres (exclusive).
    pub high_m: f64,
}

impl Bin {
    /// Whether `d` lies in this bin.
    pub fn contains(&self, d: f64) -> bool {
        self.low_m <= d && d < self.high_m
    }

    /// `A: 1300–1000 m`, the way the paper writes it.
    pub fn title(&self) -> String {
        format!("{}: {}–{} m", self.name, self.high_m, self.low_m)
    }
}

/// The seed paper's distance bins A–D.
pub const BINS: [Bin; 4] = [
    Bin {
        name: "A",
        low_m: 1000.0,
        high_m: 1300.0,
    },
    Bin {
        name: "B",
        low_m: 700.0,
        high_m: 1000.0,
    },
    Bin {
        name: "C",
        low_m: 200.0,
        high_m: 700.0,
    },
    Bin {
        name: "D",
        low_m: 0.0,
        high_m: 200.0,
    },
];

/// The bin a distance falls in, if any (-1, unknown, and ≥ 1300 m fall in none).
pub fn bin_of(distance_m: f64) -> Option<usize> {
    BINS.iter().position(|b| b.contains(distance_m))
}

/// Intersection over union of two boxes `[x0, y0, x1, y1]`. Boxes with no
/// area give 0 (also when both are empty).
pub fn iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let area = |r: [f64; 4]| (r[2] - r[0]).max(0.0) * (r[3] - r[1]).max(0.0);
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = ix * iy;
    let union = area(a) + area(b) - inter;
    if union > 0.0 && union.is_finite() {
        (inter / union).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// Counts over a set of frames (one bin, or all frames).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Counts {
    /// Frames.
    pub frames: usize,
    /// Frames whose truth has the runway visible.
    pub visible: usize,
    /// Frames where `detected == visible`.
    pub class_correct: usize,
    /// Frames counted right under the located rule.
    pub located_correct: usize,
}

impl Counts {
    /// `class_correct / frames`, or `None` without frames.
    pub fn class_accuracy(&self) -> Option<f64> {
        ratio(self.class_correct, self.frames)
    }

    /// `located_correct / frames`, or `None` without frames.
    pub fn located_accuracy(&self) -> Option<f64> {
        ratio(self.located_correct, self.frames)
    }

    fn add(&mut self, o: &Counts) {
        self.frames += o.frames;
        self.visible += o.visible;
        self.class_correct += o.class_correct;
        self.located_correct += o.located_correct;
    }
}

fn ratio(n: usize, d: usize) -> Option<f64> {
    (d > 0).then(|| n as f64 / d as f64)
}

/// Counts and accuracies of one bin, as reported.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BinReport {
    /// `A`–`D`, or `all`.
    pub name: String,
    /// Lower bound, metres (`None` for `all`).
    pub low_m: Option<f64>,
    /// Upper bound, metres (`None` for `all`).
    pub high_m: Option<f64>,
    /// The counts.
    #[serde(flatten)]
    pub counts: Counts,
    /// Class accuracy (the seed paper's measure), `None` without frames.
    pub class_accuracy: Option<f64>,
    /// Located accuracy (IoU ≥ 0.5), `None` without frames.
    pub located_accuracy: Option<f64>,
}

impl BinReport {
    fn new(bin: Option<&Bin>, counts: Counts) -> BinReport {
        BinReport {
            name: bin.map_or("all".to_string(), |b| b.name.to_string()),
            low_m: bin.map(|b| b.low_m),
            high_m: bin.map(|b| b.high_m),
            counts,
            class_accuracy: counts.class_accuracy(),
            located_accuracy: counts.located_accuracy(),
        }
    }
}

/// The final decision against `on_track` of the last truth frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FinalDecision {
    /// The last truth frame.
    pub frame: u64,
    /// The monitor's decision on that frame; `None` when results lack it.
    pub decision: Option<Decision>,
    /// `on_track` of that frame: LAND is right when 1, ABORT when 0.
    pub on_track: bool,
    /// Whether the decision is right. STANDBY and a missing frame are never right.
    pub correct: bool,
}

/// Everything evaluation reports for one scenario.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScenarioReport {
    /// Scenario name (its directory name).
    pub name: String,
    /// Its label (`clear`, `difficult`, `crosswind`, or as written).
    pub label: String,
    /// Its weather (`scenario.json`), when given.
    pub weather: Option<String>,
    /// Bins A–D.
    pub bins: Vec<BinReport>,
    /// All frames (including those outside every bin).
    pub all: BinReport,
    /// Frames whose distance lies in no bin (unknown, -1, or ≥ 1300 m).
    pub outside_bins: usize,
    /// Mean IoU over visible frames; a frame without a detected box scores 0.
    pub mean_iou: Option<f64>,
    /// Mean IoU over visible frames where a box was reported.
    pub mean_iou_detected: Option<f64>,
    /// Frames whose truth has no runway.
    pub no_runway_frames: usize,
    /// Of those, frames where the runway was reported.
    pub false_positives: usize,
    /// `false_positives / no_runway_frames`.
    pub false_positive_rate: Option<f64>,
    /// Mean processing time of the frames in the results, milliseconds.
    pub ms_mean: Option<f64>,
    /// 95th percentile (nearest rank) of the processing time, milliseconds.
    pub ms_p95: Option<f64>,
    /// Truth frames absent from the results (counted as not detected).
    pub missing_frames: Vec<u64>,
    /// Result frames absent from the truth (ignored).
    pub extra_frames: Vec<u64>,
    /// The final decision; `None` when the truth has no frames.
    pub final_decision: Option<FinalDecision>,
    /// Errors of the vision-only pose columns against the truth, when the
    /// results carry a pose on at least one frame with known distance.
    pub pose: Option<PoseReport>,
}

/// How far the vision-only pose (`pose_*` columns) is from the truth.
///
/// The truth has the Haversine distance to the landing point and the lateral
/// offset; the pose's horizontal range is `sqrt(along² + lateral²)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PoseReport {
    /// Frames with both a pose and a known truth distance.
    pub frames: usize,
    /// Median |lateral − truth lateral|, metres.
    pub lateral_err_median_m: f64,
    /// 90th percentile (nearest rank) of the lateral error, metres.
    pub lateral_err_p90_m: f64,
    /// Median |range − truth distance|, metres.
    pub range_err_median_m: f64,
    /// Median |range − truth distance| / truth distance.
    pub range_err_median_rel: f64,
    /// 90th percentile of the relative range error.
    pub range_err_p90_rel: f64,
}

/// The pose errors over frames with a pose and a known (> 1 m) truth distance.
pub fn pose_report(truth: &[TruthRow], results: &[ResultRow]) -> Option<PoseReport> {
    let by_frame: HashMap<u64, &ResultRow> = results.iter().map(|r| (r.frame, r)).collect();
    let (mut lat, mut range, mut rel) = (Vec::new(), Vec::new(), Vec::new());
    for t in truth {
        let Some(p) = by_frame.get(&t.frame).and_then(|r| r.pose) else {
            continue;
        };
        if !(t.distance_m > 1.0 && t.lateral_m.is_finite()) {
            continue;
        }
        let r = p.along_m.hypot(p.lateral_m);
        lat.push((p.lateral_m - t.lateral_m).abs());
        range.push((r - t.distance_m).abs());
        rel.push((r - t.distance_m).abs() / t.distance_m);
    }
    Some(PoseReport {
        frames: lat.len(),
        lateral_err_median_m: percentile_nearest_rank(&lat, 50.0)?,
        lateral_err_p90_m: percentile_nearest_rank(&lat, 90.0)?,
        range_err_median_m: percentile_nearest_rank(&range, 50.0)?,
        range_err_median_rel: percentile_nearest_rank(&rel, 50.0)?,
        range_err_p90_rel: percentile_nearest_rank(&rel, 90.0)?,
    })
}

/// Nearest-rank percentile `p` in (0, 100] of the values (`None` if empty).
pub fn percentile_nearest_rank(values: &[f64], p: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v: Vec<f64> = values.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = ((p / 100.0) * v.len() as f64).ceil() as usize;
    let idx = rank.clamp(1, v.len()) - 1;
    v.get(idx).copied()
}

/// Scores one scenario's results against its truth.
///
/// Every truth frame counts; a truth frame without a result row counts as
/// not detected (and is listed in `missing_frames`). Result rows for
/// frames the truth does not have are listed in `extra_frames` and ignored.
pub fn evaluate(
    truth: &[TruthRow],
    results: &[ResultRow],
    name: &str,
    label: &str,
) -> ScenarioReport {
    let by_frame: HashMap<u64, &ResultRow> = results.iter().map(|r| (r.frame, r)).collect();
    let truth_frames: std::collections::HashSet<u64> = truth.iter().map(|t| t.frame).collect();
    let mut bins = [Counts::default(); 4];
    let mut all = Counts::default();
    let mut outside = 0usize;
    let mut iou_sum = 0.0;
    let mut iou_det_sum = 0.0;
    let mut iou_det_n = 0usize;
    let mut no_runway = 0usize;
    let mut fp = 0usize;
    let mut missing = Vec::new();
    for t in truth {
        let r = by_frame.get(&t.frame).copied();
        if r.is_none() {
            missing.push(t.frame);
        }
        let detected = r.is_some_and(|r| r.detected);
        let class_ok = detected == t.visible;
        let frame_iou = match (t.visible, detected, t.bbox, r.and_then(|r| r.bbox)) {
            (true, true, Some(tb), Some(rb)) => Some(iou(tb, rb)),
            (true, true, _, _) => Some(0.0),
            _ => None,
        };
        let located_ok = if t.visible {
            frame_iou.is_some_and(|v| v >= LOCATED_IOU)
        } else {
            !detected
        };
        if t.visible {
            iou_sum += frame_iou.unwrap_or(0.0);
            if let Some(v) = frame_iou {
                iou_det_sum += v;
                iou_det_n += 1;
            }
        } else {
            no_runway += 1;
            if detected {
                fp += 1;
            }
        }
        let c = Counts {
            frames: 1,
            visible: usize::from(t.visible),
            class_correct: usize::from(class_ok),
            located_correct: usize::from(located_ok),
        };
        all.add(&c);
        match bin_of(t.distance_m) {
            Some(b) => bins[b].add(&c),
            None => outside += 1,
        }
    }
    let ms: Vec<f64> = results
        .iter()
        .filter(|r| truth_frames.contains(&r.frame))
        .map(|r| r.ms)
        .collect();
    let mut extra: Vec<u64> = results
        .iter()
        .map(|r| r.frame)
        .filter(|f| !truth_frames.contains(f))
        .collect();
    extra.sort_unstable();
    extra.dedup();
    let final_decision = truth.iter().max_by_key(|t| t.frame).map(|t| {
        let decision = by_frame.get(&t.frame).map(|r| r.decision);
        let correct = matches!(
            (decision, t.on_track),
            (Some(Decision::Land), true) | (Some(Decision::Abort), false)
        );
        FinalDecision {
            frame: t.frame,
            decision,
            on_track: t.on_track,
            correct,
        }
    });
    ScenarioReport {
        name: name.to_string(),
        label: label.to_string(),
        weather: None,
        bins: BINS
            .iter()
            .zip(bins.iter())
            .map(|(b, c)| BinReport::new(Some(b), *c))
            .collect(),
        all: BinReport::new(None, all),
        outside_bins: outside,
        mean_iou: (all.visible > 0).then(|| iou_sum / all.visible as f64),
        mean_iou_detected: (iou_det_n > 0).then(|| iou_det_sum / iou_det_n as f64),
        no_runway_frames: no_runway,
        false_positives: fp,
        false_positive_rate: ratio(fp, no_runway),
        ms_mean: (!ms.is_empty()).then(|| ms.iter().sum::<f64>() / ms.len() as f64),
        ms_p95: percentile_nearest_rank(&ms, 95.0),
        missing_frames: missing,
        extra_frames: extra,
        final_decision,
        pose: pose_report(truth, results),
    }
}

/// Frames pooled over every scenario carrying one label (Table I's columns).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelSummary {
    /// The label.
    pub label: String,
    /// How many scenarios carry it.
    pub scenarios: usize,
    /// Bins A–D, frames pooled.
    pub bins: Vec<BinReport>,
    /// All frames, pooled.
    pub all: BinReport,
    /// Scenarios whose final decision was right.
    pub final_correct: usize,
}

/// Order of labels in tables: the paper's three first, then the rest by name.
pub fn label_rank(label: &str) -> (usize, String) {
    let r = match label {
        "clear" => 0,
        "difficult" => 1,
        "crosswind" => 2,
        _ => 3,
    };
    (r, label.to_string())
}

/// Pools frames per label: a label's accuracy is its scenarios' correct
/// frames over their frames (not the mean of per-scenario accuracies).
pub fn summarize_labels(reports: &[ScenarioReport]) -> Vec<LabelSummary> {
    summarize_by(reports, |r| Some(label_rank(&r.label)))
}

/// Pools frames per weather (`scenario.json`), as [`summarize_labels`] does per
/// label; scenarios without a weather are left out. Clear weather first.
pub fn summarize_weather(reports: &[ScenarioReport]) -> Vec<LabelSummary> {
    summarize_by(reports, |r| {
        let w = r.weather.as_deref()?;
        Some((usize::from(w != "clear"), w.to_string()))
    })
}

/// Pools frames over the scenarios sharing a key (its rank orders the groups).
fn summarize_by(
    reports: &[ScenarioReport],
    key: impl Fn(&ScenarioReport) -> Option<(usize, String)>,
) -> Vec<LabelSummary> {
    let mut groups: BTreeMap<(usize, String), Vec<&ScenarioReport>> = BTreeMap::new();
    for r in reports {
        if let Some(k) = key(r) {
            groups.entry(k).or_default().push(r);
        }
    }
    groups
        .into_iter()
        .map(|((_, label), rs)| {
            let mut bins = [Counts::default(); 4];
            let mut all = Counts::default();
            for r in &rs {
                for (k, b) in r.bins.iter().enumerate().take(4) {
                    bins[k].add(&b.counts);
                }
                all.add(&r.all.counts);
            }
            LabelSummary {
                label,
                scenarios: rs.len(),
                bins: BINS
                    .iter()
                    .zip(bins.iter())
                    .map(|(b, c)| BinReport::new(Some(b), *c))
                    .collect(),
                all: BinReport::new(None, all),
                final_correct: rs
                    .iter()
                    .filter(|r| r.final_decision.as_ref().is_some_and(|f| f.correct))
                    .count(),
            }
        })
        .collect()
}
