//! The operator view over real sockets on loopback: the page, /api/state, the
//! SSE record stream, the frames, and publishing while clients do not read.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::mpsc;
use std::time::Duration;

use glidepath_io::{Decision, Source};
use glidepath_monitor::FrameRecord;
use glidepath_web::{WebConfig, WebSink};
use image::{Rgb, RgbImage};

fn record(frame: u64, counter: i64, decision: Decision) -> FrameRecord {
    FrameRecord {
        frame,
        time_s: frame as f64 * 0.1,
        active: true,
        detected: true,
        bbox: Some([10.0, 20.0, 50.0, 40.0]),
        corners: Some([[12.0, 40.0], [25.0, 20.0], [35.0, 20.0], [48.0, 40.0]]),
        source: if frame % 5 == 0 {
            Source::Detect
        } else {
            Source::Track
        },
        ms: 30.0,
        counter,
        decision,
        reference: Some(1),
        inliers: Some(40),
        matches: Some(55),
        confidence: 0.5 + 0.01 * frame as f64,
        distance_m: 900.0 - frame as f64,
        height_m: Some(45.0),
        static_point: [32.0, 30.0],
        flight_path_point: None,
        gate_passed: false,
        pose: None,
        note: None,
    }
}

fn start(cfg: WebConfig) -> WebSink {
    WebSink::start(cfg).unwrap()
}

fn local() -> WebConfig {
    WebConfig::at("127.0.0.1:0")
}

fn connect(addr: SocketAddr, path: &str) -> TcpStream {
    let mut s = TcpStream::connect(addr).unwrap();
    // A safety net against a hung test, not a timing assertion.
    s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
    // HTTP/1.0: the body is delimited by the connection's close, never chunked.
    write!(s, "GET {path} HTTP/1.0\r\nHost: glidepath\r\n\r\n").unwrap();
    s
}

/// Status line and headers (lower-cased names).
fn read_head(r: &mut impl BufRead) -> (u16, Vec<(String, String)>) {
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    let status: u16 = line.split_whitespace().nth(1).unwrap().parse().unwrap();
    let mut headers = Vec::new();
    loop {
        line.clear();
        r.read_line(&mut line).unwrap();
        let l = line.trim_end();
        if l.is_empty() {
            break;
        }
        let (k, v) = l.split_once(':').unwrap();
        headers.push((k.trim().to_ascii_lowercase(), v.trim().to_string()));
    }
    (status, headers)
}

fn header<'a>(h: &'a [(String, String)], name: &str) -> Option<&'a str> {
    h.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
}

fn get(addr: SocketAddr, path: &str) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut r = BufReader::new(connect(addr, path));
    let (status, headers) = read_head(&mut r);
    let mut body = Vec::new();
    r.read_to_end(&mut body).unwrap();
    (status, headers, body)
}

fn get_json(addr: SocketAddr, path: &str) -> serde_json::Value {
    let (status, h, body) = get(addr, path);
    assert_eq!(status, 200);
    assert_eq!(header(&h, "content-type"), Some("application/json"));
    serde_json::from_slice(&body).unwrap()
}

/// One Server-Sent Event: (event name, data).
fn next_event(r: &mut impl BufRead) -> (String, String) {
    let (mut name, mut data) = (String::new(), String::new());
    let mut line = String::new();
    loop {
        line.clear();
        assert!(r.read_line(&mut line).unwrap() > 0, "stream ended");
        let l = line.trim_end_matches(['\r', '\n']);
        if l.is_empty() {
            if name.is_empty() && data.is_empty() {
                continue; // keep-alive comment block
            }
            return (name, data);
        }
        if let Some(v) = l.strip_prefix("event:") {
            name = v.trim().to_string();
        } else if let Some(v) = l.strip_prefix("data:") {
            data.push_str(v.trim_start());
        }
    }
}

fn open_sse(addr: SocketAddr) -> BufReader<TcpStream> {
    let mut r = BufReader::new(connect(addr, "/api/records"));
    let (status, h) = read_head(&mut r);
    assert_eq!(status, 200);
    assert_eq!(header(&h, "content-type"), Some("text/event-stream"));
    r
}

/// Publishing waits for nobody; the server counts the client once its
/// handler has subscribed (the headers are sent after that).
fn wait_for_clients(sink: &WebSink, sse: usize, mjpeg: usize) {
    for _ in 0..2000 {
        let s = sink.stats();
        if s.sse_clients >= sse && s.mjpeg_clients >= mjpeg {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    panic!("clients never connected: {:?}", sink.stats());
}

#[test]
fn page_is_served_and_self_contained() {
    let sink = start(local());
    let (status, h, body) = get(sink.addr(), "/");
    assert_eq!(status, 200);
    assert!(header(&h, "content-type").unwrap().starts_with("text/html"));
    let page = String::from_utf8(body).unwrap();
    assert!(page.contains("<title>glidepath operator view</title>"));
    for needle in ["/api/records", "/api/state", "/api/frame.jpg", "<canvas"] {
        assert!(page.contains(needle), "page lacks {needle}");
    }
    // Nothing fetched from elsewhere: no absolute URLs at all.
    assert!(!page.contains("http://") && !page.contains("https://"));
    assert!(!page.contains("<link"), "no external stylesheet");
    assert!(!page.contains("src=\""), "no external script or image");
    let (status, _, _) = get(sink.addr(), "/no/such/page");
    assert_eq!(status, 404);
}

#[test]
fn state_has_the_latest_and_the_recent_records() {
    let sink = start(WebConfig {
        history: 5,
        ..local()
    });
    let empty = get_json(sink.addr(), "/api/state");
    assert!(empty["latest"].is_null());
    assert_eq!(empty["recent"].as_array().unwrap().len(), 0);
    assert!(empty["frame"].is_null());

    for f in 0..8 {
        let d = if f < 6 {
            Decision::Abort
        } else {
            Decision::Land
        };
        sink.publish(&record(f, f as i64 - 2, d), None);
    }
    let s = get_json(sink.addr(), "/api/state");
    assert_eq!(s["stats"]["published"], 8);
    assert_eq!(s["stats"]["images"], 0);
    assert_eq!(s["history"], 5);
    assert!(s["instance"].as_u64().is_some());
    let latest = &s["latest"];
    assert_eq!(latest["frame"], 7);
    assert_eq!(latest["seq"], 8);
    assert_eq!(latest["decision"], "LAND");
    assert_eq!(latest["counter"], 5);
    assert_eq!(latest["source"], "track");
    assert_eq!(latest["distance_m"], 893.0);
    assert_eq!(latest["height_m"], 45.0);
    assert_eq!(latest["image"], false);
    let recent = s["recent"].as_array().unwrap();
    let frames: Vec<u64> = recent
        .iter()
        .map(|r| r["frame"].as_u64().unwrap())
        .collect();
    assert_eq!(
        frames,
        vec![3, 4, 5, 6, 7],
        "the last `history` records, oldest first"
    );
    assert_eq!(recent[2]["decision"], "ABORT");
    assert_eq!(recent[2]["source"], "detect");
}

#[test]
fn sse_streams_every_record_in_order() {
    let sink = start(local());
    let mut sse = open_sse(sink.addr());
    wait_for_clients(&sink, 1, 0);
    for f in 0..30 {
        let rec = record(f, f as i64, Decision::Land);
        if f == 10 {
            // The live loop's reported decision and its fields.
            let extra = serde_json::json!({
                "decision": "STANDBY",
                "reason": "telemetry stale",
                "latency_ms": 41.5,
            });
            sink.publish_with(&rec, None, Some(&extra));
        } else {
            sink.publish(&rec, None);
        }
    }
    for f in 0..30u64 {
        let (name, data) = next_event(&mut sse);
        assert_eq!(name, "record");
        let v: serde_json::Value = serde_json::from_str(&data).unwrap();
        assert_eq!(v["frame"], f);
        assert_eq!(v["seq"], f + 1);
        assert_eq!(v["counter"], f);
        if f == 10 {
            assert_eq!(v["decision"], "STANDBY");
            assert_eq!(v["monitor_decision"], "LAND");
            assert_eq!(v["reason"], "telemetry stale");
            assert_eq!(v["latency_ms"], 41.5);
        } else {
            assert_eq!(v["decision"], "LAND");
        }
    }
    assert_eq!(sink.stats().records_skipped, 0);
}

fn picture(w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| Rgb([(x * 3) as u8, (y * 5) as u8, 90]))
}

#[test]
fn the_latest_frame_is_served_annotated() {
    let sink = start(local());
    let (status, _, _) = get(sink.addr(), "/api/frame.jpg");
    assert_eq!(status, 404, "no frame before the first one");

    let im = picture(320, 240);
    sink.publish(&record(3, 4, Decision::Abort), Some(&im));
    sink.publish(&record(4, 5, Decision::Land), Some(&im));
    sink.publish(&record(5, 6, Decision::Land), None);
    let (status, h, body) = get(sink.addr(), "/api/frame.jpg");
    assert_eq!(status, 200);
    assert_eq!(header(&h, "content-type"), Some("image/jpeg"));
    assert_eq!(
        header(&h, "x-frame"),
        Some("4"),
        "the newest record with a frame"
    );
    let jpg = image::load_from_memory(&body).unwrap().to_rgb8();
    assert_eq!(jpg.dimensions(), (320, 240));
    // The overlay's banner across the top is LAND green.
    let p = jpg.get_pixel(5, 3);
    assert!(p[1] > 120 && p[0] < 60 && p[2] < 60, "banner pixel {p:?}");
    // The picture itself is below it.
    let q = jpg.get_pixel(40, 200);
    assert!((q[2] as i32 - 90).abs() < 25, "picture pixel {q:?}");

    let s = get_json(sink.addr(), "/api/state");
    assert_eq!(s["frame"]["frame"], 4);
    assert_eq!(s["latest"]["frame"], 5);
    assert_eq!(s["latest"]["image"], false);
    // Asking again does not encode again.
    let _ = get(sink.addr(), "/api/frame.jpg");
    assert_eq!(sink.stats().frames_encoded, 1);
}

#[test]
fn unannotated_frames_when_asked() {
    let sink = start(WebConfig {
        annotate: false,
        ..local()
    });
    sink.publish(&record(1, 1, Decision::Land), Some(&picture(64, 48)));
    let (_, _, body) = get(sink.addr(), "/api/frame.jpg");
    let jpg = image::load_from_memory(&body).unwrap().to_rgb8();
    let p = jpg.get_pixel(5, 3);
    assert!((p[2] as i32 - 90).abs() < 25, "no banner: {p:?}");
}

#[test]
fn mjpeg_stream_sends_jpeg_parts() {
    let sink = start(local());
    let mut r = BufReader::new(connect(sink.addr(), "/api/stream.mjpg"));
    let (status, h) = read_head(&mut r);
    assert_eq!(status, 200);
    assert_eq!(
        header(&h, "content-type"),
        Some("multipart/x-mixed-replace; boundary=glidepathframe")
    );
    wait_for_clients(&sink, 0, 1);
    sink.publish(&record(9, 2, Decision::Abort), Some(&picture(160, 120)));
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert_eq!(line.trim_end(), "--glidepathframe");
    let (mut len, mut frame) = (0usize, String::new());
    loop {
        line.clear();
        r.read_line(&mut line).unwrap();
        let l = line.trim_end();
        if l.is_empty() {
            break;
        }
        let (k, v) = l.split_once(':').unwrap();
        match k.to_ascii_lowercase().as_str() {
            "content-length" => len = v.trim().parse().unwrap(),
            "x-frame" => frame = v.trim().to_string(),
            "content-type" => assert_eq!(v.trim(), "image/jpeg"),
            _ => {}
        }
    }
    assert_eq!(frame, "9");
    let mut jpeg = vec![0u8; len];
    r.read_exact(&mut jpeg).unwrap();
    let im = image::load_from_memory(&jpeg).unwrap().to_rgb8();
    assert_eq!(im.dimensions(), (160, 120));
    // ABORT red banner.
    let p = im.get_pixel(3, 3);
    assert!(p[0] > 140 && p[1] < 60, "banner pixel {p:?}");
}

#[test]
fn publishing_without_any_client_is_fine() {
    let sink = start(WebConfig {
        channel_capacity: 4,
        history: 10,
        ..local()
    });
    let im = picture(64, 48);
    for f in 0..2000 {
        sink.publish(&record(f, 0, Decision::Standby), Some(&im));
    }
    let s = sink.stats();
    assert_eq!(s.published, 2000);
    assert_eq!(s.images, 2000);
    assert_eq!(s.frames_encoded, 0, "nobody asked for a frame");
    let st = get_json(sink.addr(), "/api/state");
    assert_eq!(st["recent"].as_array().unwrap().len(), 10);
    assert_eq!(st["latest"]["frame"], 1999);
}

#[test]
fn clients_that_do_not_read_never_block_publish() {
    const N: u64 = 5000;
    let sink = start(WebConfig {
        channel_capacity: 8,
        ..local()
    });
    // Two clients that connect and then read nothing for now.
    let sse = open_sse(sink.addr());
    let mut mj = BufReader::new(connect(sink.addr(), "/api/stream.mjpg"));
    let _ = read_head(&mut mj);
    wait_for_clients(&sink, 1, 1);

    // ~20 MB of records, more than the loopback socket buffers hold.
    let note = "x".repeat(4000);
    let im = picture(320, 240);
    let (done_tx, done_rx) = mpsc::channel();
    std::thread::scope(|scope| {
        scope.spawn(|| {
            for f in 0..N {
                let mut rec = record(f, 1, Decision::Land);
                rec.note = Some(note.clone());
                sink.publish(&rec, Some(&im));
            }
            done_tx.send(()).unwrap();
        });
        // A generous bound so that a blocking publish fails the test instead of hanging it.
        done_rx
            .recv_timeout(Duration::from_secs(300))
            .expect("publish blocked behind a client that does not read");
    });
    let s = sink.stats();
    assert_eq!(s.published, N);
    assert!(
        s.frames_encoded < s.images,
        "frames are dropped for a slow client, not all encoded: {s:?}"
    );

    // The slow client now reads: every record is either received or counted as skipped.
    let mut sse = sse;
    let (mut received, mut skipped, mut last_seq) = (0u64, 0u64, 0u64);
    while last_seq < N {
        let (name, data) = next_event(&mut sse);
        let v: serde_json::Value = serde_json::from_str(&data).unwrap();
        match name.as_str() {
            "record" => {
                let seq = v["seq"].as_u64().unwrap();
                assert!(seq > last_seq, "in order");
                last_seq = seq;
                received += 1;
            }
            "lagged" => skipped += v["skipped"].as_u64().unwrap(),
            other => panic!("unexpected event {other}"),
        }
    }
    assert!(skipped > 0, "the client fell behind and was told so");
    assert_eq!(
        received + skipped,
        N,
        "received {received}, skipped {skipped}"
    );
    assert_eq!(sink.stats().records_skipped, skipped);
}

#[test]
fn a_taken_address_is_a_clear_error() {
    let sink = start(local());
    let taken = sink.addr().to_string();
    let e = WebSink::start(WebConfig::at(&taken)).unwrap_err();
    assert!(e.to_string().contains(&taken), "{e}");
    let e = WebSink::start(WebConfig::at("not an address")).unwrap_err();
    assert!(e.to_string().contains("not an address"), "{e}");
}

#[test]
fn the_page_is_told_the_source_and_when_the_run_ends() {
    let sink = start(local());
    let fresh = get_json(sink.addr(), "/api/state");
    assert!(fresh["source"].is_null());
    assert_eq!(fresh["ended"], false);
    let mut sse = open_sse(sink.addr());
    wait_for_clients(&sink, 1, 0);
    sink.set_source("examples/tiny_clear");
    sink.publish(&record(0, 1, Decision::Standby), None);
    assert!(!sink.ended());
    sink.end();
    assert!(sink.ended());
    let events: Vec<(String, String)> = (0..3).map(|_| next_event(&mut sse)).collect();
    let names: Vec<&str> = events.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["source", "record", "ended"]);
    let src: serde_json::Value = serde_json::from_str(&events[0].1).unwrap();
    assert_eq!(src["source"], "examples/tiny_clear");
    let end: serde_json::Value = serde_json::from_str(&events[2].1).unwrap();
    assert_eq!(end["ended"], true);
    // A page opened later learns both from /api/state.
    let s = get_json(sink.addr(), "/api/state");
    assert_eq!(s["source"], "examples/tiny_clear");
    assert_eq!(s["ended"], true);
    // The page shows them: the source's name and "ended" instead of "live".
    let (_, _, body) = get(sink.addr(), "/");
    let page = String::from_utf8(body).unwrap();
    for needle in [
        "addEventListener(\"ended\"",
        "addEventListener(\"source\"",
        "\"ended\"",
    ] {
        assert!(page.contains(needle), "page lacks {needle}");
    }
}
