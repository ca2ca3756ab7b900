#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The bundled hand-made examples give the answers worked out by hand
//! (see examples/README.md and examples/make_examples.py).

use std::path::PathBuf;

use glidepath_eval::*;
use glidepath_io::Decision;

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

fn acc(b: &BinReport) -> (usize, usize, usize) {
    (
        b.counts.class_correct,
        b.counts.located_correct,
        b.counts.frames,
    )
}

#[test]
fn tiny_clear_known_answers() {
    let rep = evaluate_dir(&examples().join("tiny_clear"), None).unwrap();
    assert_eq!(rep.label, "clear");
    assert_eq!(rep.name, "tiny_clear");
    // Frame 3 missed, frame 5 absent from results.csv, frame 7's box misplaced.
    assert_eq!(acc(&rep.bins[0]), (3, 3, 3));
    assert_eq!(acc(&rep.bins[1]), (1, 1, 2));
    assert_eq!(acc(&rep.bins[2]), (2, 1, 3));
    assert_eq!(acc(&rep.bins[3]), (2, 2, 2));
    assert_eq!(acc(&rep.all), (8, 7, 10));
    assert_eq!(rep.missing_frames, vec![5]);
    assert_eq!(rep.no_runway_frames, 0);
    assert_eq!(rep.false_positive_rate, None);
    let ms = [41.5, 38.0, 12.5, 39.0, 11.0, 10.5, 40.5, 12.0, 11.5];
    let mean = ms.iter().sum::<f64>() / 9.0;
    assert!((rep.ms_mean.unwrap() - mean).abs() < 1e-9);
    assert_eq!(rep.ms_p95, Some(41.5));
    let f = rep.final_decision.clone().unwrap();
    assert_eq!(
        (f.frame, f.decision, f.on_track, f.correct),
        (9, Some(Decision::Land), true, true)
    );
}

#[test]
fn tiny_crosswind_known_answers() {
    let rep = evaluate_dir(&examples().join("tiny_crosswind"), None).unwrap();
    assert_eq!(rep.label, "crosswind");
    // Frame 0 (2.6 km out, runway under 40 px) is a false alarm outside every bin.
    assert_eq!(rep.outside_bins, 1);
    assert_eq!(rep.false_positives, 1);
    assert_eq!(rep.false_positive_rate, Some(1.0));
    assert_eq!(rep.all.counts.class_correct, 9);
    assert_eq!(rep.all.counts.frames, 10);
    let f = rep.final_decision.clone().unwrap();
    assert_eq!(
        (f.decision, f.on_track, f.correct),
        (Some(Decision::Abort), false, true)
    );
}

#[test]
fn parent_directory_finds_both() {
    let dirs = find_scenarios(&examples()).unwrap();
    let names: Vec<String> = dirs.iter().map(|d| scenario_name(d)).collect();
    assert_eq!(names, ["tiny_clear", "tiny_crosswind"]);
    let reps: Vec<ScenarioReport> = dirs
        .iter()
        .map(|d| evaluate_dir(d, None).unwrap())
        .collect();
    let text = render_table(&reps);
    assert!(text.contains("80.0% (n=10)"), "{text}");
    assert!(
        text.contains("tiny_clear: 1 truth frame(s) missing"),
        "{text}"
    );
    assert!(find_scenarios(&examples().join("tiny_clear/frames")).is_err());
}
