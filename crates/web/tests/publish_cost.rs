//! What `WebSink::publish` costs the monitor's thread, against drawing and
//! encoding the frame in line (what a sink that did the work itself would
//! cost), measured in the same run. Prints only; asserts nothing about time.
//!
//! `cargo test -p glidepath-web --test publish_cost -- --ignored --nocapture`
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader, Write};
use std::net::TcpStream;
use std::time::Instant;

use glidepath_io::{Decision, Source};
use glidepath_monitor::FrameRecord;
use glidepath_video::annotate::draw_overlay;
use glidepath_web::{overlay_for, WebConfig, WebSink};
use image::codecs::jpeg::JpegEncoder;
use image::{Rgb, RgbImage};

fn record(frame: u64) -> FrameRecord {
    FrameRecord {
        frame,
        time_s: frame as f64 / 30.0,
        active: true,
        detected: true,
        bbox: Some([500.0, 300.0, 780.0, 520.0]),
        corners: Some([
            [520.0, 520.0],
            [620.0, 300.0],
            [660.0, 300.0],
            [760.0, 520.0],
        ]),
        source: Source::Track,
        ms: 30.0,
        counter: 5,
        decision: Decision::Land,
        reference: Some(2),
        inliers: Some(60),
        matches: Some(80),
        confidence: 0.9,
        distance_m: 640.0,
        height_m: Some(33.0),
        static_point: [640.0, 360.0],
        flight_path_point: Some([650.0, 365.0]),
        gate_passed: false,
        pose: None,
        note: Some("tracked".into()),
    }
}

fn mean_us(n: u32, mut f: impl FnMut(u32)) -> f64 {
    let t = Instant::now();
    for i in 0..n {
        f(i);
    }
    t.elapsed().as_secs_f64() * 1e6 / f64::from(n)
}

#[test]
#[ignore = "measurement; run with --ignored --nocapture"]
fn publish_cost_against_inline_encoding() {
    let im = RgbImage::from_fn(1280, 720, |x, y| {
        Rgb([(x % 251) as u8, (y % 241) as u8, ((x + y) % 239) as u8])
    });
    let sink = WebSink::start(WebConfig::at("127.0.0.1:0")).unwrap();
    // A page's worth of load: one client reading the record stream, one the frames.
    let mut readers = Vec::new();
    for path in ["/api/records", "/api/stream.mjpg"] {
        let mut s = TcpStream::connect(sink.addr()).unwrap();
        write!(s, "GET {path} HTTP/1.0\r\nHost: x\r\n\r\n").unwrap();
        readers.push(std::thread::spawn(move || {
            let mut r = BufReader::new(s);
            let mut buf = Vec::new();
            while r
                .read_until(b'\n', &mut buf)
                .map(|n| n > 0)
                .unwrap_or(false)
            {
                buf.clear();
            }
        }));
    }
    while sink.stats().sse_clients < 1 || sink.stats().mjpeg_clients < 1 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let n = 300;
    for i in 0..20u32 {
        sink.publish(&record(u64::from(i)), Some(&im));
    }
    let publish = mean_us(n, |i| sink.publish(&record(u64::from(i)), Some(&im)));
    let copy = mean_us(n, |_| {
        std::hint::black_box(im.clone());
    });
    let inline = mean_us(30, |i| {
        let mut a = im.clone();
        draw_overlay(&mut a, &overlay_for(&record(u64::from(i)), None));
        let mut buf = Vec::new();
        JpegEncoder::new_with_quality(&mut buf, 80)
            .encode_image(&a)
            .unwrap();
        std::hint::black_box(buf);
    });
    let s = sink.stats();
    println!("1280x720 frames, one SSE and one MJPEG client connected:");
    println!("  publish (record + frame)      {publish:9.1} us");
    println!("  frame copy alone              {copy:9.1} us");
    println!("  overlay + JPEG in line (peer) {inline:9.1} us");
    println!(
        "  publish / in-line = {:.3}; frames encoded by the server {} of {} published",
        publish / inline,
        s.frames_encoded,
        s.images
    );
    drop(sink);
    for r in readers {
        let _ = r.join();
    }
}
