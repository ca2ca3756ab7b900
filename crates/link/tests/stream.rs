//! Network streams on loopback: ffmpeg (libx264, from .ci/setup.d/video.sh)
//! sends RTP/H.264 over UDP, and tests/stream/rtsp_server.py serves RTSP with
//! RTP over the TCP connection. The frames glidepath decodes must be the
//! source frames (PSNR, and better against the right frame than its
//! neighbours); a dead or garbage stream must end with a clear note and no picture.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use glidepath_link::conn::Clock;
use glidepath_link::frames::{Frame, LatestSlot, Pace, Take};
use glidepath_link::stream::{parse_stream, spawn_stream, StreamOptions, StreamStats};
use glidepath_testkit::{free_udp_port, read_port, require, workspace_root};
use image::RgbImage;

const W: u32 = 320;
const H: u32 = 240;
const N: usize = 30;
const FPS: f64 = 10.0;

/// One stream test at a time: they run in real time on shared cores.
static SERIAL: Mutex<()> = Mutex::new(());

/// Frame `k`: a textured background moving with k and a bright block whose
/// position encodes k, so neighbouring frames differ clearly.
fn source_frame(k: usize) -> RgbImage {
    RgbImage::from_fn(W, H, |x, y| {
        let (x, y, k) = (x as usize, y as usize, k);
        let bx = 20 + 9 * k;
        let by = 40 + 5 * k;
        if x >= bx && x < bx + 40 && y >= by && y < by + 30 {
            return image::Rgb([250, 240, 30]);
        }
        let u = (x + 3 * k) as f64 * 0.11;
        let v = y as f64 * 0.07;
        let r = 128.0 + 90.0 * (u.sin() * v.cos());
        let g = 128.0 + 80.0 * ((u * 0.5 + v).sin());
        let b = 100.0 + 60.0 * ((x ^ y) & 31) as f64 / 31.0;
        image::Rgb([r as u8, g as u8, b as u8])
    })
}

fn source_dir() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gp-stream-src-{}", std::process::id()));
    if !dir.join(format!("{:06}.png", N - 1)).exists() {
        std::fs::create_dir_all(&dir).unwrap();
        for k in 0..N {
            source_frame(k)
                .save(dir.join(format!("{k:06}.png")))
                .unwrap();
        }
    }
    dir
}

fn psnr(a: &RgbImage, b: &RgbImage) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let mut se = 0.0f64;
    for (p, q) in a.as_raw().iter().zip(b.as_raw()) {
        let d = f64::from(*p) - f64::from(*q);
        se += d * d;
    }
    let mse = se / a.as_raw().len() as f64;
    10.0 * (255.0f64 * 255.0 / mse.max(1e-9)).log10()
}

fn x264_args(dir: &Path) -> Vec<String> {
    [
        "-hide_banner",
        "-loglevel",
        "error",
        "-re",
        "-framerate",
        "10",
        "-i",
        &dir.join("%06d.png").display().to_string(),
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        "16",
        "-g",
        "10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

/// Takes every frame until the source ends; returns them and the end note.
fn collect(slot: &LatestSlot) -> (Vec<Frame>, Option<String>) {
    let mut got = Vec::new();
    loop {
        match slot.take(Duration::from_secs(30)) {
            Take::Frame(f) => got.push(f),
            Take::Closed(note) => return (got, note),
            Take::Timeout => panic!("the stream source neither gave frames nor ended"),
        }
    }
}

fn receive(
    spec: &str,
    pace: Pace,
    timeout_s: f64,
    start_sender: impl FnOnce() -> Child,
) -> (Vec<Frame>, Option<String>, StreamStats, Child) {
    let source = parse_stream(spec, true).unwrap();
    let slot = LatestSlot::new();
    let clock = Clock::start();
    let (h, stats) = spawn_stream(
        &source,
        clock,
        Arc::clone(&slot),
        pace,
        StreamOptions {
            timeout_s,
            expected_size: Some((W, H)),
        },
    )
    .unwrap();
    let child = start_sender();
    let (frames, note) = collect(&slot);
    h.join().unwrap();
    let s = stats.lock().unwrap().clone();
    assert_eq!(
        frames.len() as u64 + slot.dropped(),
        s.pictures + s.decode_errors + s.wrong_size,
        "every picture handed on or counted as dropped"
    );
    (frames, note, s, child)
}

/// Each decoded frame is the source frame at its stream time, and closer to it than to its neighbours.
fn check_frames(frames: &[Frame], min_frames: usize) {
    let sources: Vec<RgbImage> = (0..N).map(source_frame).collect();
    let good: Vec<&Frame> = frames.iter().filter(|f| f.image.is_some()).collect();
    assert!(
        good.len() >= min_frames,
        "{} of {N} frames decoded, expected at least {min_frames}",
        good.len()
    );
    let mut last_t = -1.0;
    let mut worst = f64::INFINITY;
    for f in &good {
        let img = f.image.as_ref().unwrap();
        assert!(f.source_time_s > last_t, "frames in presentation order");
        last_t = f.source_time_s;
        let k = (f.source_time_s * FPS).round() as usize;
        assert!(k < N, "frame time {} beyond the source", f.source_time_s);
        let p = psnr(img, &sources[k]);
        worst = worst.min(p);
        assert!(p > 32.0, "frame {} (source {k}): PSNR {p:.1} dB", f.index);
        for j in [k.wrapping_sub(1), k + 1] {
            if j < N {
                let q = psnr(img, &sources[j]);
                assert!(
                    q + 3.0 < p,
                    "frame {} looks like source {j} ({q:.1} dB) as much as {k} ({p:.1} dB)",
                    f.index
                );
            }
        }
    }
    eprintln!(
        "{} of {N} frames decoded, PSNR against the source >= {worst:.1} dB",
        good.len()
    );
}

#[test]
fn rtp_over_udp_from_ffmpeg_decodes_the_source_frames() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    require("ffmpeg", "-version");
    let dir = source_dir();
    let port = free_udp_port();
    let (frames, note, stats, mut child) = receive(
        &format!("rtp://127.0.0.1:{port}"),
        Pace::RealTime,
        3.0,
        || {
            let mut args = x264_args(&dir);
            args.extend(["-f", "rtp", &format!("rtp://127.0.0.1:{port}")].map(String::from));
            Command::new("ffmpeg")
                .args(&args)
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        },
    );
    assert!(child.wait().unwrap().success(), "ffmpeg failed");
    eprintln!("stats {stats:?}; end: {note:?}");
    assert!(note.unwrap().contains("no picture for 3.0 s"));
    // Loopback UDP loses nothing unless the machine stalls; the loss policy may
    // then skip up to a GOP (10 frames), so three quarters must arrive.
    check_frames(&frames, N * 3 / 4);
    assert_eq!(stats.decode_errors, 0);
    assert!(stats.rtp.packets > N as u64, "FU-A fragments: {stats:?}");
}

#[test]
fn rtsp_interleaved_from_the_test_server_decodes_every_frame() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    require("ffmpeg", "-version");
    require("python3", "--version");
    let dir = source_dir();
    let h264 = dir.join("stream.h264");
    let mut args = x264_args(&dir);
    args.retain(|a| a != "-re");
    args.extend(["-y", "-f", "h264", &h264.display().to_string()].map(String::from));
    assert!(Command::new("ffmpeg")
        .args(&args)
        .status()
        .unwrap()
        .success());

    let mut server = Command::new("python3")
        .arg(workspace_root().join("tests/stream/rtsp_server.py"))
        .arg("--h264")
        .arg(&h264)
        .args(["--fps", "10", "--mtu", "1000", "--timeout", "60"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let port = read_port(&mut server);
    let url = format!("rtsp://127.0.0.1:{port}/test");
    let (frames, note, stats, _) = receive(&url, Pace::Replay, 5.0, || {
        Command::new("true").spawn().unwrap()
    });
    let summary = finish(server);
    eprintln!("stats {stats:?}; end: {note:?}; server {summary}");
    assert!(note.unwrap().contains("ended the stream"));
    // TCP loses nothing and the receiver waits for the consumer (Pace::Replay):
    // every frame arrives, the last ones flushed from the decoder's reorder buffer.
    check_frames(&frames, N);
    assert_eq!(stats.pictures, N as u64);
    assert!(summary.contains("\"access_units\": 30"), "{summary}");
}

fn finish(mut child: Child) -> String {
    use std::io::Read;
    let mut s = String::new();
    if let Some(mut o) = child.stdout.take() {
        let _ = o.read_to_string(&mut s);
    }
    let _ = child.wait();
    s
}

#[test]
fn a_dead_stream_ends_with_a_clear_note() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let port = free_udp_port();
    let spec = format!("rtp://127.0.0.1:{port}");
    let (frames, note, stats, _) = receive(&spec, Pace::RealTime, 1.0, || {
        Command::new("true").spawn().unwrap()
    });
    assert!(frames.is_empty());
    assert_eq!(stats.received, 0);
    let note = note.unwrap();
    assert!(
        note.contains(&spec) && note.contains("nothing received"),
        "{note}"
    );
}

#[test]
fn garbage_datagrams_give_no_picture_and_say_what_arrived() {
    let _one = SERIAL.lock().unwrap_or_else(|p| p.into_inner());
    let port = free_udp_port();
    let spec = format!("rtp://127.0.0.1:{port}");
    let (frames, note, stats, _) = receive(&spec, Pace::RealTime, 3.0, || {
        // Junk and RTP packets with random H.264 payloads, for 2 s.
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut x = 0x9E37_79B9u32;
        let mut rnd = move || {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            x
        };
        for k in 0..200u32 {
            let len = 20 + (rnd() % 900) as usize;
            let mut b: Vec<u8> = (0..len).map(|_| rnd() as u8).collect();
            if k % 2 == 0 {
                b[0] = 0x80;
                b[1] = 96 | if k % 4 == 0 { 0x80 } else { 0 };
                b[2..4].copy_from_slice(&(k as u16).to_be_bytes());
                b[4..8].copy_from_slice(&(k / 4 * 9000).to_be_bytes());
                b[8..12].copy_from_slice(&[1, 2, 3, 4]);
                b[12] = if k % 8 == 0 { 0x65 } else { 0x7C };
            }
            sock.send_to(&b, ("127.0.0.1", port)).unwrap();
            std::thread::sleep(Duration::from_millis(10));
        }
        Command::new("true").spawn().unwrap()
    });
    assert!(
        frames.iter().all(|f| f.image.is_none()),
        "garbage decoded to a picture"
    );
    assert_eq!(stats.pictures, 0);
    let note = note.unwrap();
    assert!(note.contains("no H.264 picture"), "{note}");
    assert!(note.contains("200 received"), "{note}");
    assert!(stats.not_rtp > 0, "{stats:?}");
}
