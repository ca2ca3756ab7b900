//! A nominal approach starts in STANDBY, not ABORT: `glidepath run`'s
//! results.csv and `glidepath live`'s decision records report no ABORT
//! before the monitor has evidence, and the approach still ends LAND.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glidepath_io::read_telemetry;
use glidepath_link::tlog::telemetry_to_tlog;
use glidepath_sim::Profile;
use glidepath_testkit::link_scenario;
use serde_json::Value;

const FRAMES: usize = 40;
const FPS: f64 = 10.0;

/// One at a time: both tests render the same scenario on first use.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn glidepath() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
}

fn scenario() -> PathBuf {
    link_scenario("cli-standby", Profile::Nominal, 7, FRAMES, FPS)
}

/// The decisions in order, and their counters.
fn decisions(results: &Path) -> Vec<(String, i64)> {
    let mut r = csv::Reader::from_path(results).unwrap();
    let head = r.headers().unwrap().clone();
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    let (d, c) = (col("decision"), col("counter"));
    r.records()
        .map(|x| {
            let x = x.unwrap();
            (x[d].to_string(), x[c].parse().unwrap())
        })
        .collect()
}

/// Frames before the first LAND are never ABORT; the first frame is STANDBY.
fn assert_standby_until_evidence(ds: &[String], what: &str) {
    assert_eq!(ds[0], "STANDBY", "{what}: first frame {ds:?}");
    let first_land = ds
        .iter()
        .position(|d| d == "LAND")
        .unwrap_or_else(|| panic!("{what}: a nominal approach lands: {ds:?}"));
    assert!(
        ds[..first_land].iter().all(|d| d == "STANDBY"),
        "{what}: ABORT before the first evidence: {ds:?}"
    );
    assert_eq!(ds.last().unwrap(), "LAND", "{what}: {ds:?}");
}

#[test]
fn a_nominal_approach_is_standby_not_abort_before_evidence() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let sc = scenario();
    let out = sc.join("results-standby.csv");
    let o = glidepath()
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--threads", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = decisions(&out);
    assert_eq!(rows.len(), FRAMES);
    let ds: Vec<String> = rows.iter().map(|(d, _)| d.clone()).collect();
    assert_standby_until_evidence(&ds, "run");
    // The first frames are undecided: STANDBY with a counter short of a threshold.
    assert!(rows[0].1.abs() < 3, "{rows:?}");
}

#[test]
fn live_reports_no_abort_and_arms_no_go_around_before_evidence() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let sc = scenario();
    let rows = read_telemetry(&sc.join("telemetry.csv")).unwrap();
    let tlog = sc.join("standby.tlog");
    std::fs::write(&tlog, telemetry_to_tlog(&rows, 1_760_000_000_000_000)).unwrap();
    let o = glidepath()
        .args(["live", "--tlog"])
        .arg(&tlog)
        .arg("--scenario")
        .arg(&sc)
        .args(["--replay", "--fps", "10"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let lines: Vec<Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v.get("frame").is_some())
        .collect();
    assert_eq!(lines.len(), FRAMES);
    let ds: Vec<String> = lines
        .iter()
        .map(|l| l["decision"].as_str().unwrap().to_string())
        .collect();
    assert_standby_until_evidence(&ds, "live");
    assert!(
        lines.iter().all(|l| l["go_around_armed"] != true),
        "{lines:?}"
    );
    // The decision link's log names no ABORT (it logs every STATUSTEXT it
    // would send, "frame N: decision GP ...").
    let first_land = ds.iter().position(|d| d == "LAND").unwrap();
    for l in err.lines().filter(|l| l.contains("decision GP ABORT")) {
        let f: usize = l
            .split("frame ")
            .nth(1)
            .and_then(|s| s.split(':').next())
            .and_then(|s| s.trim().parse().ok())
            .unwrap_or(0);
        assert!(f > first_land, "ABORT sent before the first evidence: {l}");
    }
}
