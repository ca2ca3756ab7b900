//! Software in the loop: a pymavlink peer (tests/sitl/autopilot_peer.py) plays
//! ArduPlane on loopback UDP while `run_live` runs the monitor on simulator
//! frames. Needs python3 with pymavlink (.ci/setup.d/link.sh); fails loudly
//! without them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};

use glidepath_io::{read_references, FrameSource, Scenario};
use glidepath_link::decision_out::DecisionOutConfig;
use glidepath_link::frames::Pace;
use glidepath_link::live::{run_live, FailSafe, FrameFeed, LiveOptions, LiveSummary};
use glidepath_link::telemetry::TelemetryConfig;
use glidepath_monitor::{Config, Monitor, ReferenceLibrary, TelemetryMode};
use glidepath_sim::Profile;
use glidepath_testkit::{free_udp_port, link_scenario, workspace_root};
use serde_json::Value;

const FRAMES: usize = 40;
const FPS: f64 = 10.0;

fn require_pymavlink() {
    let out = Command::new("python3")
        .args(["-c", "import pymavlink; print(pymavlink.__version__)"])
        .output()
        .unwrap_or_else(|e| panic!("python3 is needed for the SITL test and could not run: {e}"));
    assert!(
        out.status.success(),
        "pymavlink is missing (run .ci/setup.d/link.sh): {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn scenario(profile: Profile, seed: u64) -> PathBuf {
    link_scenario("sitl", profile, seed, FRAMES, FPS)
}

fn spawn_peer(port: u16, scn: &Path, report: &Path, extra: &[&str]) -> Child {
    let script = workspace_root().join("tests/sitl/autopilot_peer.py");
    let mut c = Command::new("python3");
    c.arg(script)
        .arg("--port")
        .arg(port.to_string())
        .arg("--telemetry")
        .arg(scn.join("telemetry.csv"))
        .arg("--report")
        .arg(report)
        .args(["--rate", "10", "--linger", "2.5", "--timeout", "60"])
        .args(extra)
        .stdout(Stdio::inherit())
        .stderr(Stdio::inherit());
    c.spawn().expect("python3 could not start the peer")
}

struct Run {
    summary: LiveSummary,
    peer: Value,
    lines: Vec<Value>,
    log: Vec<String>,
}

/// One SITL run at a time: they share two cores and real time.
static SERIAL: Mutex<()> = Mutex::new(());

fn run(
    profile: Profile,
    seed: u64,
    allow_go_around: bool,
    peer_args: &[&str],
    tel: TelemetryConfig,
) -> Run {
    let _one_at_a_time = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    require_pymavlink();
    let scn = scenario(profile, seed);
    let s = Scenario::open(&scn).unwrap();
    let refs_dir = scn.join("refs");
    let references = read_references(&refs_dir).unwrap();
    let mut cfg = Config::default();
    let evidence_counter = cfg.decision.abort_below;
    cfg.telemetry.mode = TelemetryMode::Required;
    cfg.telemetry.timeout_s = tel.stale_after_s;
    let library =
        ReferenceLibrary::load(&refs_dir, &references, &cfg.sift.reference_params(1)).unwrap();
    let mut monitor = Monitor::new(cfg, library, s.camera.clone(), s.runway.clone()).unwrap();
    let FrameSource::Images(paths) = s.frames else {
        panic!("sim writes image frames")
    };
    let port = free_udp_port();
    let report = scn.join(format!("peer-{port}.json"));
    let mut peer = spawn_peer(port, &scn, &report, peer_args);
    let opts = LiveOptions {
        mavlink: Some(format!("udpin:127.0.0.1:{port}")),
        xplane: None,
        tlog: None,
        rows: None,
        frames: FrameFeed::Images { paths, fps: FPS },
        pace: Pace::RealTime,
        telemetry: tel,
        output: DecisionOutConfig {
            allow_go_around,
            ..Default::default()
        },
        fail_safe: FailSafe::Standby,
        system_id: 1,
        component_id: 191,
        wait_for_link_s: 20.0,
        linger_s: 3.0,
        frame_timeout_s: 2.0,
        expected_size: Some((s.camera.width, s.camera.height)),
        evidence_counter,
    };
    let logs = Arc::new(Mutex::new(Vec::<String>::new()));
    let l2 = Arc::clone(&logs);
    let log: Arc<dyn Fn(&str) + Send + Sync> = Arc::new(move |m: &str| {
        eprintln!("{m}");
        l2.lock().unwrap().push(m.to_string());
    });
    let mut out = Vec::new();
    let summary = run_live(&mut monitor, &opts, &mut out, log).unwrap();
    let status = peer.wait().unwrap();
    assert!(status.success(), "peer failed: {status}");
    let peer: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let lines = String::from_utf8(out)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    eprintln!("summary: {}", serde_json::to_string(&summary).unwrap());
    eprintln!("peer: {peer}");
    let log = logs.lock().unwrap().clone();
    Run {
        summary,
        peer,
        lines,
        log,
    }
}

fn texts(peer: &Value) -> Vec<String> {
    peer["statustext"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["text"].as_str().unwrap().to_string())
        .collect()
}

fn common_checks(r: &Run) {
    let p = &r.peer;
    assert_eq!(p["mission_acked"], true, "mission downloaded and acked");
    assert!(p["mission_requests"].as_u64().unwrap() >= 5);
    assert_eq!(p["injected_bad_input"], true);
    assert!(p["errors"].as_array().unwrap().is_empty(), "{p}");
    assert!(r.summary.frames_processed > 0);
    assert_eq!(
        r.summary.frames_processed + r.summary.frames_dropped,
        FRAMES as u64,
        "every frame processed or counted as dropped"
    );
    // The injected bad input was rejected, not used.
    assert!(r.summary.telemetry_other_system >= 1, "{:?}", r.summary);
    assert!(r.summary.telemetry_out_of_order >= 1, "{:?}", r.summary);
    assert!(
        r.log.iter().any(|l| l.contains("landing sequence 4..=4")),
        "{:?}",
        r.log
    );
    // Values streamed.
    assert!(p["named_values"]["gp_count"].as_array().unwrap().len() >= 2);
    assert!(p["named_values"]["gp_conf"].as_array().is_some());
    // Latency measured on every frame.
    assert!(r
        .lines
        .iter()
        .filter(|l| l.get("frame").is_some())
        .all(|l| l["latency_ms"].as_f64().unwrap() >= 0.0));
    // The monitor became active when the peer moved onto the landing.
    assert!(r.lines.iter().any(|l| l["landing_active"] == true));
}

#[test]
fn off_track_approach_sends_abort_and_go_around_until_acked() {
    let r = run(
        Profile::OffTrack,
        7,
        true,
        &["--ack-from", "2"],
        TelemetryConfig::default(),
    );
    common_checks(&r);
    let t = texts(&r.peer);
    assert!(t.iter().any(|s| s.starts_with("GP ABORT")), "{t:?}");
    let attempts = r.peer["go_around_attempts"].as_array().unwrap();
    assert!(attempts.len() >= 2, "resent until acked: {attempts:?}");
    assert_eq!(attempts[0]["confirmation"], 0);
    assert_eq!(attempts[1]["confirmation"], 1);
    assert_eq!(attempts[0]["target"], serde_json::json!([1, 1]));
    assert!(
        matches!(
            r.summary.go_around.as_deref(),
            Some(s) if s.starts_with("Acked")
        ),
        "{:?}",
        r.summary.go_around
    );
    assert_eq!(r.summary.go_arounds, 1);
}

#[test]
fn nominal_approach_lands_without_go_around() {
    let r = run(Profile::Nominal, 7, true, &[], TelemetryConfig::default());
    common_checks(&r);
    let t = texts(&r.peer);
    assert!(t.iter().any(|s| s.starts_with("GP LAND")), "{t:?}");
    // The monitor starts an approach in STANDBY until it has evidence: no
    // ABORT reaches the autopilot before the first LAND.
    let first_land = t.iter().position(|s| s.starts_with("GP LAND")).unwrap();
    assert!(
        !t[..first_land].iter().any(|s| s.starts_with("GP ABORT")),
        "{t:?}"
    );
    // Any later ABORT (a stale detection) is reported as held, never as a go-around.
    assert!(
        t.iter()
            .filter(|s| s.starts_with("GP ABORT"))
            .all(|s| s.contains("go-around held")),
        "{t:?}"
    );
    assert!(r.peer["go_around_attempts"].as_array().unwrap().is_empty());
    assert_eq!(r.summary.go_arounds, 0);
    assert_eq!(r.summary.final_decision, "LAND");
}

#[test]
fn silent_link_mid_approach_never_lands() {
    let tel = TelemetryConfig {
        stale_after_s: 0.5,
        silent_after_s: 1.0,
        ..Default::default()
    };
    let r = run(Profile::Nominal, 7, true, &["--silent-from", "0.55"], tel);
    let t = texts(&r.peer);
    assert!(
        t.iter()
            .any(|s| s.contains("telemetry stale") || s.contains("telemetry link silent")),
        "{t:?}"
    );
    assert!(
        t.iter().any(|s| s.contains("telemetry link silent")),
        "{t:?}"
    );
    // After the link went silent, no frame says LAND.
    let silent_at = r
        .lines
        .iter()
        .position(|l| l["telemetry"] == "silent")
        .expect("silence detected");
    assert!(r.lines[silent_at..]
        .iter()
        .filter(|l| l.get("frame").is_some())
        .all(|l| l["decision"] != "LAND"));
    assert!(r.peer["go_around_attempts"].as_array().unwrap().is_empty());
}
