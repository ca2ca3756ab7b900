//! `glidepath live` end to end, through the binary:
//! - a scenario's telemetry as a `.tlog` (`--tlog`), frames replayed;
//! - frames from an RTSP server (tests/stream/rtsp_server.py) with the tlog
//!   aligned to the stream's time;
//! - a garbage RTP stream: a clear error, no LAND.
//!
//! Needs python3 and ffmpeg with libx264 (.ci/setup.d/video.sh).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Read;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;

use glidepath_io::{read_telemetry, TelemetryRow};
use glidepath_link::tlog::telemetry_to_tlog;
use glidepath_sim::Profile;
use glidepath_testkit::{link_scenario, read_port, require, workspace_root};
use serde_json::Value;

const FRAMES: usize = 40;
const FPS: f64 = 10.0;

/// One at a time: the stream runs in real time on shared cores.
static SERIAL: Mutex<()> = Mutex::new(());

fn scenario() -> PathBuf {
    link_scenario("cli-live", Profile::Nominal, 7, FRAMES, FPS)
}

fn rows(dir: &Path) -> Vec<TelemetryRow> {
    read_telemetry(&dir.join("telemetry.csv")).unwrap()
}

fn write_tlog(dir: &Path, rows: &[TelemetryRow], name: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, telemetry_to_tlog(rows, 1_760_000_000_000_000)).unwrap();
    p
}

fn glidepath() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
}

fn frame_lines(out: &Output) -> Vec<Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str::<Value>(l).unwrap())
        .filter(|v| v.get("frame").is_some())
        .collect()
}

fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(out.status.success(), "glidepath live failed: {err}");
    out
}

#[test]
fn tlog_telemetry_drives_live_through_the_cli() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = scenario();
    let rows = rows(&dir);
    let tlog = write_tlog(&dir, &rows, "flight.tlog");
    let summary = dir.join("summary-tlog.json");
    let out = run_ok(
        glidepath()
            .args(["live", "--tlog"])
            .arg(&tlog)
            .arg("--scenario")
            .arg(&dir)
            .args(["--replay", "--fps", "10", "--summary-json"])
            .arg(&summary),
    );
    let lines = frame_lines(&out);
    assert_eq!(lines.len(), FRAMES, "one line per frame, none dropped");
    for (l, r) in lines.iter().zip(&rows) {
        // The log's MISSION_CURRENT (item 4 = NAV_LAND while landing) reached the frame at its time.
        assert_eq!(l["telemetry"], "ok", "{l}");
        assert_eq!(
            l["landing_active"], r.landing_active,
            "frame {}: {l}",
            r.frame
        );
        if !r.landing_active {
            assert_eq!(l["decision"], "STANDBY", "{l}");
        }
    }
    assert!(rows.iter().any(|r| r.landing_active));
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["frames_processed"], FRAMES as u64);
    assert_eq!(s["frames_dropped"], 0);
    assert_eq!(s["final_decision"], "LAND", "{s}");
    assert!(
        s["telemetry_accepted"].as_u64().unwrap() >= 4 * FRAMES as u64 - 4,
        "{s}"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("landing sequence 3..=4"), "{err}");

    // The log ends at frame 20: from 1 s later (--stale-after) no frame may LAND.
    let cut = write_tlog(&dir, &rows[..20], "cut.tlog");
    let out = run_ok(
        glidepath()
            .args(["live", "--tlog"])
            .arg(&cut)
            .arg("--scenario")
            .arg(&dir)
            .args(["--replay", "--fps", "10"]),
    );
    let lines = frame_lines(&out);
    assert_eq!(lines.len(), FRAMES);
    for l in &lines[31..] {
        assert_ne!(l["decision"], "LAND", "{l}");
        assert!(
            matches!(l["telemetry"].as_str(), Some("stale" | "silent")),
            "{l}"
        );
    }
}

#[test]
fn rtsp_stream_with_tlog_telemetry_through_the_cli() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    require("ffmpeg", "-version");
    require("python3", "--version");
    let dir = scenario();
    let rows = rows(&dir);
    let tlog = write_tlog(&dir, &rows, "stream.tlog");
    let h264 = dir.join("frames.h264");
    let ext = if dir.join("frames/000000.png").exists() {
        "png"
    } else {
        "jpg"
    };
    let status = Command::new("ffmpeg")
        .args([
            "-hide_banner",
            "-loglevel",
            "error",
            "-y",
            "-framerate",
            "10",
            "-i",
        ])
        .arg(dir.join(format!("frames/%06d.{ext}")))
        .args([
            "-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "18", "-g", "10", "-f", "h264",
        ])
        .arg(&h264)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg could not encode the frames");
    let mut server = Command::new("python3")
        .arg(workspace_root().join("tests/stream/rtsp_server.py"))
        .arg("--h264")
        .arg(&h264)
        .args(["--fps", "10", "--timeout", "90"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let port = read_port(&mut server);
    let summary = dir.join("summary-rtsp.json");
    let out = run_ok(
        glidepath()
            .args(["live", "--scenario"])
            .arg(&dir)
            .arg("--stream")
            .arg(format!("rtsp://127.0.0.1:{port}/test"))
            .arg("--tlog")
            .arg(&tlog)
            .args(["--stream-timeout", "5", "--summary-json"])
            .arg(&summary),
    );
    let mut served = String::new();
    server
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut served)
        .unwrap();
    let _ = server.wait();
    eprintln!("server: {served}");
    let s: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(s["stream"]["pictures"], FRAMES as u64, "{s}");
    assert_eq!(s["stream"]["decode_errors"], 0, "{s}");
    assert_eq!(
        s["frames_processed"].as_u64().unwrap() + s["frames_dropped"].as_u64().unwrap(),
        FRAMES as u64,
        "every picture processed or counted as dropped: {s}"
    );
    let lines = frame_lines(&out);
    assert!(!lines.is_empty());
    for l in &lines {
        // The tlog is aligned to the stream's own time: frame k sees row k.
        let k = l["frame"].as_u64().unwrap() as usize;
        assert_eq!(l["landing_active"], rows[k].landing_active, "{l}");
        assert!(l["latency_ms"].as_f64().unwrap() >= 0.0);
        if !rows[k].landing_active {
            assert_ne!(l["decision"], "LAND", "{l}");
        }
    }
}

#[test]
fn a_garbage_stream_is_a_clear_error_and_never_lands() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let dir = scenario();
    let port = UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = glidepath()
        .args(["live", "--camera"])
        .arg(dir.join("camera.json"))
        .arg("--refs")
        .arg(dir.join("refs"))
        .arg("--stream")
        .arg(format!("rtp://127.0.0.1:{port}"))
        .args(["--stream-timeout", "2", "--activate", "always"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Junk for 3 s: it must not count as pictures, and the run must end on its own.
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut x = 0x1234_5677u32;
    for k in 0..150u32 {
        let mut b: Vec<u8> = (0..600)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 17;
                x ^= x << 5;
                x as u8
            })
            .collect();
        if k % 2 == 0 {
            b[0] = 0x80;
            b[1] = 0x80 | 96;
            b[2..4].copy_from_slice(&(k as u16).to_be_bytes());
            b[12] = 0x65;
        }
        let _ = sock.send_to(&b, ("127.0.0.1", port));
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!("{err}");
    assert!(!out.status.success(), "a stream without pictures must fail");
    assert!(
        err.contains(&format!(
            "no usable video: rtp://127.0.0.1:{port}: no H.264 picture"
        )),
        "{err}"
    );
    assert!(err.contains("not RTP"), "{err}");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("\"LAND\""));
}
