//! `glidepath run --annotate rtp://HOST:PORT --annotate-sdp FILE` on
//! loopback: the packets are received and depacketized with glidepath's own
//! RTP/H.264 depacketizer (the one behind `live --stream rtp://`) and
//! decoded; and, when ffmpeg is installed, ffmpeg receives the stream through
//! the SDP file and decodes it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use glidepath_link::rtp::{parse_rtp, H264Depacketizer};
use glidepath_link::stream::{read_sdp, H264Decoder, StreamSource};
use glidepath_sim::Profile;
use glidepath_testkit::link_scenario;

const FRAMES: usize = 40;
const FPS: f64 = 10.0;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-rtp-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `glidepath run SC --out DIR/results.csv -q --threads 1 EXTRA…`.
fn run(sc: &Path, dir: &Path, extra: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("run")
        .arg(sc)
        .arg("--out")
        .arg(dir.join("results.csv"))
        .args(["-q", "--threads", "1"])
        .args(extra)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Every datagram arriving at `sock` until `stop` is set and the socket is
/// quiet for 300 ms.
fn collect(sock: UdpSocket, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<Vec<Vec<u8>>> {
    std::thread::spawn(move || {
        sock.set_read_timeout(Some(Duration::from_millis(300)))
            .unwrap();
        let mut got = Vec::new();
        let mut buf = vec![0u8; 65_536];
        loop {
            match sock.recv(&mut buf) {
                Ok(n) => got.push(buf[..n].to_vec()),
                Err(_) if stop.load(Ordering::SeqCst) => return got,
                Err(_) => {}
            }
        }
    })
}

fn psnr(a: &image::RgbImage, b: &image::RgbImage) -> f64 {
    let se: f64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum();
    let mse = se / a.as_raw().len() as f64;
    10.0 * (255.0f64 * 255.0 / mse.max(1e-9)).log10()
}

#[test]
fn the_stream_depacketizes_and_decodes_frame_by_frame() {
    let sc = link_scenario("rtp-own", Profile::Nominal, 3, FRAMES, FPS);
    let dir = out_dir("own");
    let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = rx.local_addr().unwrap().port();
    let stop = Arc::new(AtomicBool::new(false));
    let packets = collect(rx, stop.clone());
    let sdp = dir.join("stream.sdp");
    let url = format!("rtp://127.0.0.1:{port}");
    let out = run(
        &sc,
        &dir,
        &["--annotate", &url, "--annotate-sdp", sdp.to_str().unwrap()],
    );
    stop.store(true, Ordering::SeqCst);
    let packets = packets.join().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("annotated: {url}")));

    // The SDP that players open: glidepath's own reader takes it, and it
    // gives the scenario's frame rate (its telemetry's), not a default.
    let text = std::fs::read_to_string(&sdp).unwrap();
    assert!(text.contains(&format!("a=framerate:{FPS}\r\n")), "{text}");
    match read_sdp(&sdp).unwrap() {
        StreamSource::Rtp {
            bind,
            payload_type,
            parameter_sets,
            ..
        } => {
            assert_eq!(bind.port(), port);
            assert_eq!(payload_type, Some(96));
            let (sps, pps) = parameter_sets.expect("sprop-parameter-sets in the SDP");
            assert_eq!((sps[0] & 0x1F, pps[0] & 0x1F), (7, 8));
        }
        other => panic!("not an RTP stream: {other:?}"),
    }

    // The packets: under the size limit, one marker per picture, FU-A used.
    let mut fu_a = 0;
    let mut markers = 0;
    let mut depack = H264Depacketizer::new(Some(96));
    for p in &packets {
        assert!(p.len() <= 1200, "packet of {} bytes", p.len());
        let rtp = parse_rtp(p).unwrap();
        fu_a += usize::from(rtp.payload[0] & 0x1F == 28);
        markers += usize::from(rtp.marker);
        depack.push(&rtp);
    }
    depack.flush();
    assert_eq!(markers, FRAMES, "one marker bit per picture");
    assert!(fu_a > 0, "pictures larger than a packet are fragmented");
    let stats = depack.stats();
    assert_eq!((stats.lost, stats.bad_payloads), (0, 0), "{stats:?}");

    // Decoded: every picture, and it is the annotated frame.
    let mut dec = H264Decoder::new().unwrap();
    let mut pictures = Vec::new();
    let mut timestamps = Vec::new();
    while let Some(au) = depack.pop() {
        timestamps.push(au.timestamp);
        if let Some((_, im)) = dec.decode(&au.annex_b, i64::from(au.timestamp)).unwrap() {
            pictures.push(im);
        }
    }
    pictures.extend(dec.flush().into_iter().map(|(_, im)| im));
    let decoded = pictures.len();
    eprintln!(
        "RTP loopback: {} packets ({fu_a} FU-A), {decoded} of {FRAMES} frames decoded",
        packets.len()
    );
    assert!(
        decoded * 100 >= FRAMES * 95,
        "{decoded} of {FRAMES} decoded"
    );
    // 90 kHz: frames 0.1 s apart are 9000 ticks apart.
    for w in timestamps.windows(2) {
        assert_eq!(w[1].wrapping_sub(w[0]), 9000, "{timestamps:?}");
    }
    // The same frames as --annotate DIR writes.
    let pngs = dir.join("frames");
    run(&sc, &dir, &["--annotate", pngs.to_str().unwrap()]);
    let annotated: Vec<image::RgbImage> = (0..pictures.len())
        .map(|i| {
            image::open(pngs.join(format!("{i:06}.png")))
                .unwrap()
                .to_rgb8()
        })
        .collect();
    for (i, im) in pictures.iter().enumerate() {
        assert_eq!(im.dimensions(), annotated[i].dimensions());
        let q = psnr(im, &annotated[i]);
        // A lossy H.264 picture of this frame: well above noise, and closer to
        // its own annotated frame than to either neighbour (frames in order).
        assert!(
            q > 24.0,
            "frame {i}: PSNR {q:.1} dB against the annotated frame"
        );
        for j in [i.wrapping_sub(1), i + 1] {
            if let Some(other) = annotated.get(j) {
                let q_other = psnr(im, other);
                assert!(
                    q > q_other,
                    "frame {i}: PSNR {q:.1} dB against its frame, {q_other:.1} against frame {j}"
                );
            }
        }
    }
}

/// Whether `port` on loopback is taken (probed by binding it: only before
/// ffmpeg starts, or the probe could take the port from it).
fn taken(port: u16) -> bool {
    UdpSocket::bind(("127.0.0.1", port)).is_err()
}

/// Whether some process listens on UDP `port`, from /proc/net/udp; None where
/// that file does not exist.
fn listening(port: u16) -> Option<bool> {
    let text = std::fs::read_to_string("/proc/net/udp").ok()?;
    let hex = format!(":{port:04X}");
    Some(
        text.lines()
            .skip(1)
            .filter_map(|l| l.split_whitespace().nth(1))
            .any(|local| local.ends_with(&hex)),
    )
}

#[test]
fn ffmpeg_receives_the_stream_through_the_sdp_file() {
    if Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_err()
    {
        eprintln!("SKIPPED: ffmpeg is not installed (bash .ci/setup.d/video.sh installs it)");
        return;
    }
    let sc = link_scenario("rtp-ffmpeg", Profile::Nominal, 3, FRAMES, FPS);
    let dir = out_dir("ffmpeg");
    // A free port pair: RTP on an even port, RTCP on the next.
    let port = (0..50)
        .find_map(|_| {
            let s = UdpSocket::bind("127.0.0.1:0").unwrap();
            let p = s.local_addr().unwrap().port();
            (p % 2 == 0 && !taken(p + 1)).then_some(p)
        })
        .unwrap();
    let url = format!("rtp://127.0.0.1:{port}");
    let sdp = dir.join("stream.sdp");
    // A first run writes the SDP (nobody listens yet; its packets are lost).
    run(
        &sc,
        &dir,
        &["--annotate", &url, "--annotate-sdp", sdp.to_str().unwrap()],
    );
    let mut ff = Command::new("ffmpeg")
        .args(["-hide_banner", "-nostdin", "-loglevel", "error"])
        .args(["-protocol_whitelist", "file,udp,rtp", "-i"])
        .arg(&sdp)
        .args(["-vsync", "passthrough", "-f", "framecrc", "-"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    match listening(port) {
        Some(_) => {
            while listening(port) != Some(true) {
                assert!(
                    t0.elapsed() < Duration::from_secs(20),
                    "ffmpeg never listened on {port}"
                );
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        None => std::thread::sleep(Duration::from_secs(3)),
    }
    run(
        &sc,
        &dir,
        &["--annotate", &url, "--annotate-sdp", sdp.to_str().unwrap()],
    );
    // The RTCP BYE at the end of the stream ends ffmpeg; if it does not, an
    // interrupt (ffmpeg then writes what it has).
    let t1 = Instant::now();
    while ff.try_wait().unwrap().is_none() && t1.elapsed() < Duration::from_secs(15) {
        std::thread::sleep(Duration::from_millis(100));
    }
    let ended_by_bye = ff.try_wait().unwrap().is_some();
    if !ended_by_bye {
        let _ = Command::new("kill")
            .arg("-INT")
            .arg(ff.id().to_string())
            .status();
        let t2 = Instant::now();
        while ff.try_wait().unwrap().is_none() && t2.elapsed() < Duration::from_secs(10) {
            std::thread::sleep(Duration::from_millis(100));
        }
        if ff.try_wait().unwrap().is_none() {
            ff.kill().unwrap();
        }
    }
    let out = ff.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let decoded = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .count();
    eprintln!(
        "ffmpeg via SDP: {decoded} of {FRAMES} frames decoded (ended by RTCP BYE: {ended_by_bye}); stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        decoded * 100 >= FRAMES * 95,
        "{decoded} of {FRAMES} decoded:\n{text}"
    );
    assert!(decoded <= FRAMES, "{text}");
}

#[test]
fn an_sdp_file_goes_only_with_an_rtp_stream() {
    let dir = out_dir("sdp-alone");
    let tiny = glidepath_testkit::workspace_root().join("examples/tiny_clear");
    let out = Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("run")
        .arg(&tiny)
        .arg("--out")
        .arg(dir.join("results.csv"))
        .arg("--annotate")
        .arg(dir.join("review.mp4"))
        .arg("--annotate-sdp")
        .arg(dir.join("stream.sdp"))
        .arg("-q")
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--annotate-sdp goes with --annotate rtp://"),
        "{err}"
    );
    assert!(!dir.join("results.csv").exists() && !dir.join("stream.sdp").exists());
}
