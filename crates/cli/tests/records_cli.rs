//! `glidepath run`'s records for machines: `--jsonl`, the `time_s` column
//! and one rule for missing values.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glidepath_testkit::workspace_root;
use serde_json::Value;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-records-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tiny() -> PathBuf {
    workspace_root().join("examples/tiny_clear")
}

/// `glidepath run SCENARIO --out DIR/results.csv --quiet --threads 1 EXTRA…`.
fn run(scenario: &Path, dir: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(dir.join("results.csv"))
        .args(["--quiet", "--threads", "1"])
        .args(extra)
        .output()
        .unwrap()
}

fn run_ok(scenario: &Path, dir: &Path, extra: &[&str]) -> Output {
    let out = run(scenario, dir, extra);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The header and rows of a CSV file.
fn table(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let head = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {head:?}"))
}

const BOX: [&str; 4] = ["x0", "y0", "x1", "y1"];

/// The JSON value a CSV cell stands for: a number, a string, or null for a
/// missing value (empty, or -1 in the box columns).
fn cell_json(name: &str, cell: &str) -> Value {
    if cell.is_empty() || (BOX.contains(&name) && cell == "-1") {
        return Value::Null;
    }
    if name == "detected" {
        return Value::Bool(cell == "1");
    }
    match cell.parse::<f64>() {
        Ok(v) => serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number),
        Err(_) => Value::String(cell.to_string()),
    }
}

fn as_f64(v: &Value) -> Value {
    match v.as_f64() {
        Some(x) => serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number),
        None => v.clone(),
    }
}

/// Equal values; numbers within a few units in the last place (the two
/// float parsers, the CSV reader's and serde_json's, may round the same
/// shortest decimal differently by one unit).
fn same(a: &Value, b: &Value) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-12 * x.abs().max(y.abs()).max(1.0),
        _ => a == b,
    }
}

#[test]
fn jsonl_has_the_results_fields_and_the_note_of_every_frame() {
    let dir = out_dir("jsonl");
    let jsonl = dir.join("frames.jsonl");
    run_ok(
        &tiny(),
        &dir,
        &[
            "--jsonl",
            jsonl.to_str().unwrap(),
            "--log",
            dir.join("notes.csv").to_str().unwrap(),
        ],
    );
    assert!(!dir.join("frames.jsonl.partial").exists());
    let (head, rows) = table(&dir.join("results.csv"));
    let (log_head, notes) = table(&dir.join("notes.csv"));
    let note = col(&log_head, "note");
    let text = std::fs::read_to_string(&jsonl).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), rows.len());
    assert_eq!(lines.len(), 10, "tiny_clear has 10 frames");
    let mut notes_seen = 0;
    for ((line, row), log) in lines.iter().zip(&rows).zip(&notes) {
        let obj: serde_json::Map<String, Value> = serde_json::from_str(line).unwrap();
        let keys: Vec<&String> = obj.keys().collect();
        // Every CSV column, then the note.
        assert_eq!(keys.len(), head.len() + 1, "{line}");
        for (name, cell) in head.iter().zip(row) {
            let v = obj
                .get(name)
                .unwrap_or_else(|| panic!("{name} missing: {line}"));
            let want = cell_json(name, cell);
            assert!(
                same(&as_f64(v), &want),
                "{name} in {line}: {v} against {want}"
            );
        }
        let want_note = if log[note].is_empty() {
            Value::Null
        } else {
            notes_seen += 1;
            Value::String(log[note].clone())
        };
        assert_eq!(obj.get("note"), Some(&want_note), "{line}");
    }
    assert!(notes_seen > 0, "some frame of tiny_clear has a note");
}

#[test]
fn jsonl_to_standard_output_is_all_that_goes_there() {
    let dir = out_dir("stdout");
    let out = run_ok(&tiny(), &dir, &["--jsonl", "-"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 10, "{text}");
    for (i, line) in lines.iter().enumerate() {
        let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        assert_eq!(v["frame"], Value::from(i as u64));
    }
    // The summary moved to standard error.
    assert!(String::from_utf8_lossy(&out.stderr).contains("final decision"));
}

#[test]
fn jsonl_over_an_input_of_the_run_is_refused() {
    let dir = out_dir("refuse");
    let tel = tiny().join("telemetry.csv");
    let before = std::fs::read(&tel).unwrap();
    let out = run(&tiny(), &dir, &["--jsonl", tel.to_str().unwrap()]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--jsonl") && err.contains("input of the run"),
        "{err}"
    );
    assert_eq!(std::fs::read(&tel).unwrap(), before);
    let out = run(
        &tiny(),
        &dir,
        &["--jsonl", dir.join("results.csv").to_str().unwrap()],
    );
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("also the output of --out"));
}

#[test]
fn time_s_is_the_telemetry_s_time_of_each_frame() {
    let dir = out_dir("time");
    run_ok(&tiny(), &dir, &[]);
    let (head, rows) = table(&dir.join("results.csv"));
    let (thead, tel) = table(&tiny().join("telemetry.csv"));
    let (t, tt) = (col(&head, "time_s"), col(&thead, "time_s"));
    assert_eq!(rows.len(), tel.len());
    let mut distinct = std::collections::BTreeSet::new();
    for (r, w) in rows.iter().zip(&tel) {
        let got: f64 = r[t].parse().unwrap();
        let want: f64 = w[tt].parse().unwrap();
        assert_eq!(got, want, "frame {}", r[0]);
        distinct.insert(r[t].clone());
    }
    assert!(distinct.len() > 1);
}

/// tiny_clear without its telemetry.csv (a copy in `dir`).
fn without_telemetry(dir: &Path) -> PathBuf {
    let sc = dir.join("sc");
    for sub in ["frames", "refs"] {
        std::fs::create_dir_all(sc.join(sub)).unwrap();
        for e in std::fs::read_dir(tiny().join(sub)).unwrap() {
            let p = e.unwrap().path();
            // Files only: a reference cache folder may sit beside the images.
            if p.is_file() {
                std::fs::copy(&p, sc.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    for f in ["camera.json", "runway.json"] {
        std::fs::copy(tiny().join(f), sc.join(f)).unwrap();
    }
    sc
}

#[test]
fn time_s_is_frame_over_fps_or_missing_when_the_frames_carry_no_clock() {
    let dir = out_dir("no-clock");
    let sc = without_telemetry(&dir);
    run_ok(&sc, &dir, &["--fps", "4"]);
    let (head, rows) = table(&dir.join("results.csv"));
    let t = col(&head, "time_s");
    for r in &rows {
        let frame: f64 = r[0].parse().unwrap();
        assert_eq!(r[t].parse::<f64>().unwrap(), frame / 4.0);
    }
    // Stills: no clock, no time.
    run_ok(&sc, &dir, &[]);
    let (head, rows) = table(&dir.join("results.csv"));
    let t = col(&head, "time_s");
    assert_eq!(rows.len(), 10);
    assert!(rows.iter().all(|r| r[t].is_empty()), "{rows:?}");
}

#[test]
fn a_missing_value_is_an_empty_cell_in_every_column_but_the_box() {
    let dir = out_dir("missing");
    run_ok(&tiny(), &dir, &[]);
    let (head, rows) = table(&dir.join("results.csv"));
    let det = col(&head, "detected");
    let mut frames_without = 0;
    for r in &rows {
        for (name, cell) in head.iter().zip(r) {
            if BOX.contains(&name.as_str()) {
                // FORMATS.md: -1 when not detected.
                assert_eq!(cell == "-1", r[det] == "0", "{name} of frame {}", r[0]);
            } else if name != "counter" {
                // (The counter is a signed count: -1 is a value.)
                assert_ne!(
                    cell, "-1",
                    "{name} of frame {}: -1 for a missing value",
                    r[0]
                );
            }
        }
        if r[det] == "0" {
            frames_without += 1;
            for name in ["c0u", "reference", "inliers", "pose_along_m"] {
                assert_eq!(r[col(&head, name)], "", "{name} of frame {}", r[0]);
            }
        }
    }
    assert!(frames_without > 0, "tiny_clear has frames without a runway");
}
