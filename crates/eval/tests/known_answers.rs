#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Small hand-made truth/results with answers worked out by hand.

use glidepath_eval::*;
use glidepath_io::{Decision, PoseEstimate, ResultRow, Source, TruthRow};

fn t(frame: u64, d: f64, bbox: Option<[f64; 4]>, on_track: bool) -> TruthRow {
    TruthRow {
        frame,
        distance_m: d,
        visible: bbox.is_some(),
        area_px: bbox.map_or(0.0, |b| (b[2] - b[0]) * (b[3] - b[1])),
        bbox,
        lateral_m: 0.0,
        on_track,
        corners: None,
    }
}

fn r(frame: u64, bbox: Option<[f64; 4]>, ms: f64, decision: Decision) -> ResultRow {
    ResultRow {
        frame,
        detected: bbox.is_some(),
        bbox,
        source: if bbox.is_some() {
            Source::Detect
        } else {
            Source::None
        },
        ms,
        counter: 0,
        decision,
        corners: None,
        reference: None,
        inliers: None,
        pose: None,
        time_s: None,
    }
}

const BOX: [f64; 4] = [10.0, 10.0, 30.0, 20.0]; // 20 x 10

fn close(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() < 1e-12)
}

#[test]
fn iou_edge_cases() {
    assert_eq!(iou(BOX, BOX), 1.0);
    // Touching boxes share no area.
    assert_eq!(iou(BOX, [30.0, 10.0, 50.0, 20.0]), 0.0);
    // Disjoint.
    assert_eq!(iou(BOX, [100.0, 100.0, 110.0, 110.0]), 0.0);
    // Half-overlap horizontally: inter 10x10 = 100, union 200 + 200 - 100 = 300.
    assert!((iou(BOX, [20.0, 10.0, 40.0, 20.0]) - 1.0 / 3.0).abs() < 1e-12);
    // Contained half: inter 100, union 200 → exactly 0.5.
    assert_eq!(iou(BOX, [10.0, 10.0, 20.0, 20.0]), 0.5);
    // Degenerate boxes.
    assert_eq!(iou([5.0, 5.0, 5.0, 5.0], [5.0, 5.0, 5.0, 5.0]), 0.0);
    assert_eq!(iou(BOX, [15.0, 12.0, 15.0, 18.0]), 0.0);
    // Inverted box counts as empty.
    assert_eq!(iou(BOX, [30.0, 20.0, 10.0, 10.0]), 0.0);
}

#[test]
fn located_threshold_is_inclusive_at_half() {
    let truth = vec![t(0, 500.0, Some(BOX), true), t(1, 500.0, Some(BOX), true)];
    let results = vec![
        r(0, Some([10.0, 10.0, 20.0, 20.0]), 1.0, Decision::Land), // IoU exactly 0.5
        r(1, Some([10.0, 10.0, 19.9, 20.0]), 1.0, Decision::Land), // IoU 0.495
    ];
    let rep = evaluate(&truth, &results, "s", "clear");
    assert_eq!(rep.all.counts.class_correct, 2);
    assert_eq!(rep.all.counts.located_correct, 1);
    assert!(close(rep.all.located_accuracy, 0.5));
    assert!(close(rep.mean_iou, (0.5 + 0.495) / 2.0));
}

#[test]
fn detected_without_box_counts_for_class_not_location() {
    let truth = vec![t(0, 500.0, Some(BOX), true)];
    let mut row = r(0, None, 2.0, Decision::Land);
    row.detected = true;
    let rep = evaluate(&truth, &[row], "s", "clear");
    assert_eq!(rep.all.counts.class_correct, 1);
    assert_eq!(rep.all.counts.located_correct, 0);
    assert!(close(rep.mean_iou, 0.0));
    assert!(close(rep.mean_iou_detected, 0.0));
}

#[test]
fn no_visible_frames() {
    let truth: Vec<TruthRow> = (0..4).map(|f| t(f, 900.0, None, false)).collect();
    let results = vec![
        r(0, None, 1.0, Decision::Standby),
        r(1, Some(BOX), 3.0, Decision::Land), // false positive
        r(2, None, 5.0, Decision::Abort),
        r(3, None, 7.0, Decision::Abort),
    ];
    let rep = evaluate(&truth, &results, "s", "difficult");
    assert_eq!(rep.all.counts.frames, 4);
    assert_eq!(rep.all.counts.visible, 0);
    assert!(close(rep.all.class_accuracy, 0.75));
    assert!(close(rep.all.located_accuracy, 0.75));
    assert_eq!(rep.mean_iou, None);
    assert_eq!(rep.mean_iou_detected, None);
    assert_eq!(rep.no_runway_frames, 4);
    assert_eq!(rep.false_positives, 1);
    assert!(close(rep.false_positive_rate, 0.25));
    assert!(close(rep.ms_mean, 4.0));
    // Nearest rank: ceil(0.95 * 4) = 4th smallest.
    assert!(close(rep.ms_p95, 7.0));
    let f = rep.final_decision.unwrap();
    assert!(f.correct && !f.on_track && f.decision == Some(Decision::Abort));
}

#[test]
fn all_frames_in_one_bin() {
    let truth: Vec<TruthRow> = (0..5)
        .map(|f| t(f, 750.0 + 10.0 * f as f64, Some(BOX), true))
        .collect();
    let results: Vec<ResultRow> = (0..5)
        .map(|f| {
            r(
                f,
                if f == 2 { None } else { Some(BOX) },
                10.0,
                Decision::Land,
            )
        })
        .collect();
    let rep = evaluate(&truth, &results, "s", "clear");
    assert_eq!(rep.bins.len(), 4);
    let b = &rep.bins[1];
    assert_eq!(b.name, "B");
    assert_eq!(b.counts.frames, 5);
    assert!(close(b.class_accuracy, 0.8));
    assert_eq!(b.counts, rep.all.counts);
    for k in [0, 2, 3] {
        assert_eq!(rep.bins[k].counts.frames, 0);
        assert_eq!(rep.bins[k].class_accuracy, None);
    }
    assert_eq!(rep.outside_bins, 0);
    assert_eq!(rep.false_positive_rate, None);
    // Mean IoU over the 5 visible frames, the undetected one scoring 0.
    assert!(close(rep.mean_iou, 0.8));
    assert!(close(rep.mean_iou_detected, 1.0));
}

#[test]
fn bin_edges_and_unknown_distance() {
    assert_eq!(bin_of(1300.0), None);
    assert_eq!(bin_of(1299.999), Some(0));
    assert_eq!(bin_of(1000.0), Some(0));
    assert_eq!(bin_of(999.9), Some(1));
    assert_eq!(bin_of(700.0), Some(1));
    assert_eq!(bin_of(200.0), Some(2));
    assert_eq!(bin_of(0.0), Some(3));
    assert_eq!(bin_of(-1.0), None);
    let truth = vec![
        t(0, -1.0, Some(BOX), true),
        t(1, -1.0, None, true),
        t(2, 1500.0, Some(BOX), true),
        t(3, 100.0, Some(BOX), true),
    ];
    let results = vec![
        r(0, Some(BOX), 1.0, Decision::Land),
        r(1, Some(BOX), 1.0, Decision::Land),
        r(2, None, 1.0, Decision::Land),
        r(3, Some(BOX), 1.0, Decision::Land),
    ];
    let rep = evaluate(&truth, &results, "s", "clear");
    assert_eq!(rep.outside_bins, 3);
    let binned: usize = rep.bins.iter().map(|b| b.counts.frames).sum();
    assert_eq!(binned, 1);
    assert_eq!(rep.bins[3].counts.frames, 1);
    assert!(close(rep.bins[3].class_accuracy, 1.0));
    assert_eq!(rep.all.counts.frames, 4);
    // Right: 0 and 3; wrong: 1 (false positive), 2 (missed).
    assert!(close(rep.all.class_accuracy, 0.5));
}

#[test]
fn missing_result_frames_count_as_not_detected() {
    let truth = vec![
        t(0, 1100.0, Some(BOX), true),
        t(1, 1100.0, Some(BOX), true),
        t(2, 800.0, None, true),
        t(3, 800.0, Some(BOX), true),
        t(4, 100.0, Some(BOX), true),
    ];
    // Frames 1, 2 and 4 (the last) are missing; frame 9 is extra.
    let results = vec![
        r(0, Some(BOX), 4.0, Decision::Land),
        r(3, Some(BOX), 6.0, Decision::Land),
        r(9, Some(BOX), 1000.0, Decision::Land),
    ];
    let rep = evaluate(&truth, &results, "s", "crosswind");
    assert_eq!(rep.missing_frames, vec![1, 2, 4]);
    assert_eq!(rep.extra_frames, vec![9]);
    // Right: 0, 2 (no runway, none reported), 3. Wrong: 1, 4.
    assert_eq!(rep.all.counts.class_correct, 3);
    assert!(close(rep.bins[0].class_accuracy, 0.5));
    assert!(close(rep.bins[1].class_accuracy, 1.0));
    assert!(close(rep.bins[3].class_accuracy, 0.0));
    // ms only over frames present and in the truth (the extra frame is ignored).
    assert!(close(rep.ms_mean, 5.0));
    // The last frame is missing: the final decision is missing, and wrong.
    let f = rep.final_decision.clone().unwrap();
    assert_eq!(f.frame, 4);
    assert_eq!(f.decision, None);
    assert!(!f.correct);
    let text = render_table(&[rep]);
    assert!(
        text.contains("3 truth frame(s) missing from the results, counted as not detected: 1-2, 4"),
        "{text}"
    );
    assert!(text.contains("missing"), "{text}");
}

#[test]
fn final_decision_rules() {
    let case = |decision, on_track| {
        let truth = vec![t(0, 50.0, Some(BOX), on_track)];
        let res = vec![r(0, Some(BOX), 1.0, decision)];
        evaluate(&truth, &res, "s", "clear")
            .final_decision
            .unwrap()
            .correct
    };
    assert!(case(Decision::Land, true));
    assert!(!case(Decision::Abort, true));
    assert!(case(Decision::Abort, false));
    assert!(!case(Decision::Land, false));
    assert!(!case(Decision::Standby, true));
    assert!(!case(Decision::Standby, false));
    assert_eq!(evaluate(&[], &[], "s", "clear").final_decision, None);
}

#[test]
fn empty_inputs_do_not_divide_by_zero() {
    let rep = evaluate(&[], &[], "empty", "clear");
    assert_eq!(rep.all.counts.frames, 0);
    assert_eq!(rep.all.class_accuracy, None);
    assert_eq!(rep.ms_mean, None);
    assert_eq!(rep.ms_p95, None);
    let text = render_table(std::slice::from_ref(&rep));
    assert!(text.contains("empty"));
    assert!(render_json(&[rep]).unwrap().contains("\"scenarios\""));
}

#[test]
fn p95_nearest_rank() {
    let v: Vec<f64> = (1..=20).map(f64::from).collect();
    assert_eq!(percentile_nearest_rank(&v, 95.0), Some(19.0));
    let v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    assert_eq!(percentile_nearest_rank(&v, 95.0), Some(95.0));
    assert_eq!(percentile_nearest_rank(&[3.0], 95.0), Some(3.0));
    assert_eq!(percentile_nearest_rank(&[], 95.0), None);
}

#[test]
fn labels_pool_frames_not_accuracies() {
    // clear #1: 1 frame right of 1; clear #2: 1 right of 3 → pooled 2/4 (not mean 2/3).
    let a = evaluate(
        &[t(0, 500.0, Some(BOX), true)],
        &[r(0, Some(BOX), 1.0, Decision::Land)],
        "a",
        "clear",
    );
    let truth: Vec<TruthRow> = (0..3).map(|f| t(f, 500.0, Some(BOX), true)).collect();
    let b = evaluate(
        &truth,
        &[r(0, Some(BOX), 1.0, Decision::Land)],
        "b",
        "clear",
    );
    let c = evaluate(
        &[t(0, 500.0, None, false)],
        &[r(0, None, 1.0, Decision::Abort)],
        "c",
        "difficult",
    );
    let z = evaluate(
        &[t(0, 500.0, None, false)],
        &[r(0, None, 1.0, Decision::Abort)],
        "z",
        "night ops",
    );
    let labels = summarize_labels(&[z.clone(), c.clone(), b.clone(), a.clone()]);
    let names: Vec<&str> = labels.iter().map(|l| l.label.as_str()).collect();
    assert_eq!(names, ["clear", "difficult", "night ops"]);
    assert_eq!(labels[0].scenarios, 2);
    assert!(close(labels[0].bins[2].class_accuracy, 0.5));
    assert!(close(labels[1].all.class_accuracy, 1.0));
    let text = render_table(&[a, b, c, z]);
    assert!(text.contains("50.0% (n=4)"), "{text}");
    assert!(text.contains("clear (2 scenarios)"), "{text}");
    let md = render_markdown(&[]);
    assert!(md.contains("| Distance range |"));
}

/// Four frames 100..1000 m out, each with the runway found exactly.
fn four_found_frames() -> (Vec<TruthRow>, Vec<ResultRow>) {
    let truth = (0..4)
        .map(|f| t(f, 100.0 + 300.0 * f as f64, Some(BOX), true))
        .collect();
    let results = (0..4)
        .map(|f| r(f, Some(BOX), 1.0, Decision::Land))
        .collect();
    (truth, results)
}

#[test]
fn plot_writes_a_readable_png() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("acc.png");
    let (truth, results) = four_found_frames();
    let a = evaluate(&truth, &results, "a", "clear");
    let b = evaluate(&truth, &results[..2], "b", "crosswind");
    plot_accuracy(&p, &[a, b]).unwrap();
    let img = image::open(&p).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1200, 520));
    // Bars in the clear (blue) and crosswind (green) colours are drawn.
    let count = |c: [u8; 3]| img.pixels().filter(|p| p.0 == c).count();
    assert!(count([31, 119, 180]) > 1000);
    assert!(count([44, 160, 44]) > 500);
    // Text was rendered (dark pixels beyond the axes).
    assert!(
        img.pixels()
            .filter(|p| p.0[0] < 60 && p.0[1] < 60 && p.0[2] < 60)
            .count()
            > 2000
    );
    // An unwritable path is an error, not a panic.
    assert!(plot_accuracy(&d.path().join("no/such/dir/x.png"), &[]).is_err());
}

#[test]
fn a_long_legend_stays_inside_the_picture() {
    // Three labels with many scenarios and frames each: their legend entries
    // are too wide for the 16 px font and must shrink rather than run off.
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("acc.png");
    let (truth, results) = four_found_frames();
    let mut reports = Vec::new();
    for label in ["clear", "difficult", "crosswind"] {
        for k in 0..22 {
            reports.push(evaluate(&truth, &results, &format!("{label}{k}"), label));
        }
    }
    plot_accuracy(&p, &reports).unwrap();
    let img = image::open(&p).unwrap().to_rgb8();
    // The legend band (the top 44 rows): its last 8 columns are white.
    let (w, _) = img.dimensions();
    for y in 0..44 {
        for x in w - 8..w {
            assert_eq!(
                img.get_pixel(x, y).0,
                [255, 255, 255],
                "legend at ({x}, {y})"
            );
        }
    }
}

#[test]
fn pose_errors_against_the_truth() {
    // Truth: 1000 m and 500 m out, 10 m left; a frame at unknown distance is skipped.
    let mut truth = vec![
        t(0, 1000.0, Some(BOX), true),
        t(1, 500.0, Some(BOX), true),
        t(2, -1.0, Some(BOX), true),
        t(3, 800.0, Some(BOX), true),
    ];
    for x in truth.iter_mut() {
        x.lateral_m = 10.0;
    }
    let pose = |along: f64, lateral: f64| PoseEstimate {
        along_m: along,
        lateral_m: lateral,
        height_m: 30.0,
        glide_deviation_deg: 0.0,
    };
    let mut results: Vec<ResultRow> = (0..4)
        .map(|f| r(f, Some(BOX), 1.0, Decision::Land))
        .collect();
    // Range sqrt(along² + lateral²): 0: 1100 m (10 %), 1: 490 m (2 %, lateral 4 m off).
    results[0].pose = Some(pose((1100.0f64.powi(2) - 100.0).sqrt(), 10.0));
    results[1].pose = Some(pose((490.0f64.powi(2) - 196.0).sqrt(), 14.0));
    results[2].pose = Some(pose(100.0, 10.0));
    // Frame 3 has no pose.
    let rep = evaluate(&truth, &results, "s", "clear");
    let p = rep.pose.clone().unwrap();
    assert_eq!(p.frames, 2);
    assert!((p.lateral_err_median_m - 0.0).abs() < 1e-9, "{p:?}");
    assert!((p.lateral_err_p90_m - 4.0).abs() < 1e-9, "{p:?}");
    assert!((p.range_err_median_m - 10.0).abs() < 1e-6, "{p:?}");
    assert!((p.range_err_median_rel - 0.02).abs() < 1e-9, "{p:?}");
    assert!((p.range_err_p90_rel - 0.1).abs() < 1e-9, "{p:?}");
    // And it is printed.
    let text = render_table(&[rep]);
    assert!(text.contains("Vision-only pose"), "{text}");
    // Without pose columns there is no pose report.
    let plain: Vec<ResultRow> = (0..4)
        .map(|f| r(f, Some(BOX), 1.0, Decision::Land))
        .collect();
    assert!(evaluate(&truth, &plain, "s", "clear").pose.is_none());
}

#[test]
fn weather_pools_frames_across_labels_and_skips_scenarios_without_one() {
    let truth: Vec<TruthRow> = (0..4)
        .map(|f| t(f, 750.0 + 10.0 * f as f64, Some(BOX), true))
        .collect();
    let hits = |missed: u64| -> Vec<ResultRow> {
        (0..4)
            .map(|f| {
                let b = if f < missed { None } else { Some(BOX) };
                r(f, b, 10.0, Decision::Land)
            })
            .collect()
    };
    // Two rain scenarios with different labels, one clear, one without a weather.
    let mut a = evaluate(&truth, &hits(1), "rain_nominal", "difficult");
    a.weather = Some("rain".into());
    let mut b = evaluate(&truth, &hits(3), "rain_crosswind", "crosswind");
    b.weather = Some("rain".into());
    let mut c = evaluate(&truth, &hits(0), "clear_nominal", "clear");
    c.weather = Some("clear".into());
    let d = evaluate(&truth, &hits(4), "unknown", "clear");
    let w = summarize_weather(&[a, b, c, d]);
    let names: Vec<&str> = w.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(names, ["clear", "rain"]);
    assert_eq!(w[0].scenarios, 1);
    assert!(close(w[0].bins[1].class_accuracy, 1.0));
    // Rain pools 8 frames in bin B, 4 of them found.
    assert_eq!(w[1].scenarios, 2);
    assert_eq!(w[1].bins[1].counts.frames, 8);
    assert!(close(w[1].bins[1].class_accuracy, 0.5));
}
