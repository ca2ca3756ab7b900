//! `glidepath live SCENARIO` without a live telemetry source: the scenario's
//! telemetry.csv, matched to the frames as `glidepath run` matches them, and
//! the fail-safe rules on it (stale rows never give LAND).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glidepath_io::{read_telemetry, write_telemetry};
use glidepath_sim::Profile;
use glidepath_testkit::link_scenario;
use serde_json::Value;

const FRAMES: usize = 40;
const FPS: f64 = 10.0;

fn glidepath() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
}

fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn frame_lines(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v.get("frame").is_some())
        .collect()
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-live-rows-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn live_on_a_scenario_uses_its_telemetry_csv_frame_by_frame() {
    let sc = link_scenario("cli-rows", Profile::Nominal, 7, FRAMES, FPS);
    let rows = read_telemetry(&sc.join("telemetry.csv")).unwrap();
    let out = run_ok(glidepath().args(["live", "--scenario"]).arg(&sc).args([
        "--replay",
        "--quiet",
        "--threads",
        "1",
    ]));
    let lines = frame_lines(&out);
    assert_eq!(lines.len(), FRAMES, "one line per frame, none dropped");
    // The same scenario through `run`: the same decisions frame by frame.
    let dir = out_dir("run");
    let results = dir.join("results.csv");
    run_ok(
        glidepath()
            .arg("run")
            .arg(&sc)
            .arg("--out")
            .arg(&results)
            .args(["--quiet", "--threads", "1"]),
    );
    let run_rows = glidepath_io::read_results(&results).unwrap();
    let mut lands = 0;
    for ((l, r), res) in lines.iter().zip(&rows).zip(&run_rows) {
        assert_eq!(l["frame"], Value::from(r.frame));
        assert_eq!(l["telemetry"], "ok", "{l}");
        assert_eq!(l["time_s"].as_f64(), Some(r.time_s), "{l}");
        assert_eq!(l["landing_active"], Value::from(r.landing_active), "{l}");
        assert!(l["distance_m"].as_f64().unwrap() > 0.0, "{l}");
        let run_decision = glidepath_cli_word(res.decision);
        assert_eq!(l["decision"], run_decision, "{l}");
        if l["decision"] == "LAND" {
            lands += 1;
        }
    }
    assert!(lands > 0, "the nominal approach lands");
}

fn glidepath_cli_word(d: glidepath_io::Decision) -> &'static str {
    match d {
        glidepath_io::Decision::Standby => "STANDBY",
        glidepath_io::Decision::Land => "LAND",
        glidepath_io::Decision::Abort => "ABORT",
    }
}

/// A copy of scenario `sc` (frames, refs, camera, runway) in `dir`.
fn copy_scenario(sc: &Path, dir: &Path) -> PathBuf {
    let to = dir.join("sc");
    for sub in ["frames", "refs"] {
        std::fs::create_dir_all(to.join(sub)).unwrap();
        for e in std::fs::read_dir(sc.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, to.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    for f in ["camera.json", "runway.json"] {
        std::fs::copy(sc.join(f), to.join(f)).unwrap();
    }
    to
}

#[test]
fn live_on_a_video_matches_rows_by_time_and_never_lands_on_stale_ones() {
    let sc = link_scenario("cli-rows", Profile::Nominal, 7, FRAMES, FPS);
    let dir = out_dir("stale");
    let copy = copy_scenario(&sc, &dir);
    // The telemetry stops after frame 19 (the later rows are 100 s on).
    let mut rows = read_telemetry(&sc.join("telemetry.csv")).unwrap();
    for r in rows.iter_mut().skip(20) {
        r.time_s += 100.0;
    }
    write_telemetry(&copy.join("telemetry.csv"), &rows).unwrap();
    // The frames as a video at 10 fps: frame i at i / 10 s.
    let video = dir.join("flight.mp4");
    let mut w = glidepath_video::VideoWriter::create(&video, 320, 240, FPS).unwrap();
    let mut frames: Vec<PathBuf> = std::fs::read_dir(sc.join("frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    for (i, p) in frames.iter().enumerate() {
        let im = image::open(p).unwrap().to_rgb8();
        w.write(&im, i as f64 / FPS).unwrap();
    }
    w.finish().unwrap();
    let stale_after = 0.45;
    let out = run_ok(
        glidepath()
            .args(["live", "--scenario"])
            .arg(&copy)
            .arg("--video")
            .arg(&video)
            .args(["--replay", "--quiet", "--threads", "1"])
            .args(["--stale-after", &stale_after.to_string()]),
    );
    let lines = frame_lines(&out);
    assert_eq!(lines.len(), FRAMES);
    let last_row_t = rows[19].time_s;
    let (mut ok, mut stale) = (0, 0);
    for l in &lines {
        let t = l["time_s"].as_f64().unwrap();
        if t > last_row_t + stale_after + 1e-3 {
            stale += 1;
            assert_eq!(l["telemetry"], "stale", "{l}");
            assert_ne!(l["decision"], "LAND", "{l}");
            assert_eq!(l["reason"], "telemetry stale", "{l}");
        } else {
            ok += 1;
            assert_eq!(l["telemetry"], "ok", "{l}");
        }
    }
    assert!(ok >= 20 && stale >= 10, "ok {ok}, stale {stale}");
}
