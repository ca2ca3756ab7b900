//! Encode → decode round trips through our own writer and reader.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{psnr, temp_dir, textured_frame};
use glidepath_video::{VideoReader, VideoWriter};

/// Round trip PSNR must stay above this (dB). H.264 at the default rate on
/// textured content gives well above it; a colour-matrix or plane-order bug
/// gives far less (below 20 dB).
const MIN_PSNR_DB: f64 = 30.0;

#[test]
fn synthetic_round_trip_keeps_psnr_and_timestamps() {
    let dir = temp_dir("roundtrip");
    let path = dir.join("rt.mp4");
    let (w, h, n) = (320, 240, 60);
    let frames: Vec<_> = (0..n).map(|k| textured_frame(w, h, k)).collect();
    let mut writer = VideoWriter::create(&path, w, h, 30.0).unwrap();
    for (k, f) in frames.iter().enumerate() {
        writer.write(f, k as f64 / 30.0).unwrap();
    }
    writer.finish().unwrap();

    let reader = VideoReader::open(&path).unwrap();
    assert_eq!((reader.width(), reader.height()), (w, h));
    assert_eq!(reader.frame_count(), n as usize);
    let mut worst = f64::INFINITY;
    let mut sum = 0.0;
    let mut count = 0;
    for (k, frame) in reader.enumerate() {
        let frame = frame.unwrap();
        assert_eq!(frame.index, k as u64);
        assert!(
            (frame.time_s - k as f64 / 30.0).abs() < 1e-4,
            "frame {k} at {}",
            frame.time_s
        );
        let p = psnr(&frame.image, &frames[k]);
        worst = worst.min(p);
        sum += p;
        count += 1;
    }
    assert_eq!(count, n as usize);
    eprintln!(
        "round trip {w}x{h}, {n} frames: mean PSNR {:.2} dB, worst {:.2} dB",
        sum / count as f64,
        worst
    );
    assert!(worst > MIN_PSNR_DB, "worst PSNR {worst:.2} dB");
}

#[test]
fn irregular_timestamps_and_late_start_survive_the_round_trip() {
    let dir = temp_dir("vfr-rt");
    let path = dir.join("vfr.mp4");
    let (w, h) = (96, 64);
    // Starts at 2.5 s, gaps from 10 ms to 400 ms.
    let times = [2.5, 2.51, 2.55, 2.95, 3.0, 3.033_333, 3.2, 3.21, 3.61, 3.65];
    let mut writer = VideoWriter::create(&path, w, h, 25.0).unwrap();
    for (k, &t) in times.iter().enumerate() {
        writer.write(&textured_frame(w, h, k as u32), t).unwrap();
    }
    writer.finish().unwrap();
    let reader = VideoReader::open(&path).unwrap();
    let got: Vec<f64> = reader.map(|f| f.unwrap().time_s).collect();
    assert_eq!(got.len(), times.len());
    for (g, t) in got.iter().zip(times) {
        assert!(
            (g - t).abs() <= 0.5 / 90_000.0 + 1e-9,
            "read {g}, wrote {t}"
        );
    }
}

#[test]
fn writer_rejects_bad_input_with_clear_errors() {
    let dir = temp_dir("bad-writer");
    assert!(VideoWriter::create(dir.join("odd.mp4"), 101, 64, 30.0).is_err());
    assert!(VideoWriter::create(dir.join("fps.mp4"), 64, 64, 0.0).is_err());
    let mut w = VideoWriter::create(dir.join("ok.mp4"), 64, 48, 30.0).unwrap();
    let e = w.write(&image::RgbImage::new(32, 48), 0.0).unwrap_err();
    assert!(e.to_string().contains("32x48"), "{e}");
    w.write(&textured_frame(64, 48, 0), 1.0).unwrap();
    let e = w.write(&textured_frame(64, 48, 1), 1.0).unwrap_err();
    assert!(e.to_string().contains("not later"), "{e}");
    let e = w.write(&textured_frame(64, 48, 1), f64::NAN).unwrap_err();
    assert!(e.to_string().contains("frame 1"), "{e}");
    w.finish().unwrap();
}

#[test]
fn annotate_sink_writes_mp4_or_png_directory() {
    use glidepath_video::AnnotateSink;
    let dir = temp_dir("sink");
    let (w, h) = (64, 48);
    let mut video = AnnotateSink::create(dir.join("out.MP4"), w, h, 10.0).unwrap();
    let mut pngs = AnnotateSink::create(dir.join("frames"), w, h, 10.0).unwrap();
    for k in 0..5u32 {
        let f = textured_frame(w, h, k);
        video.write(u64::from(k), &f, f64::from(k) / 10.0).unwrap();
        pngs.write(u64::from(k), &f, f64::from(k) / 10.0).unwrap();
    }
    let v = video.finish().unwrap();
    assert_eq!(VideoReader::open(&v).unwrap().count(), 5);
    let d = pngs.finish().unwrap();
    let back = image::open(d.join("000003.png")).unwrap().to_rgb8();
    assert_eq!(back, textured_frame(w, h, 3));
}

#[test]
fn bit_rate_mode_spends_more_bits_for_more_quality() {
    use glidepath_video::WriterOptions;
    let dir = temp_dir("bitrate");
    let (w, h, n) = (160, 120, 20);
    let frames: Vec<_> = (0..n).map(|k| textured_frame(w, h, k)).collect();
    let mut results = Vec::new();
    for (name, bitrate) in [("fixed.mp4", None), ("rate.mp4", Some(2_000_000))] {
        let path = dir.join(name);
        let opts = WriterOptions {
            fps: 10.0,
            bitrate_bps: bitrate,
            ..WriterOptions::default()
        };
        let mut wr = VideoWriter::with_options(&path, w, h, opts).unwrap();
        for (k, f) in frames.iter().enumerate() {
            wr.write(f, k as f64 / 10.0).unwrap();
        }
        wr.finish().unwrap();
        let worst = VideoReader::open(&path)
            .unwrap()
            .zip(&frames)
            .map(|(d, s)| psnr(&d.unwrap().image, s))
            .fold(f64::INFINITY, f64::min);
        let size = std::fs::metadata(&path).unwrap().len();
        eprintln!("{name}: {size} bytes, worst PSNR {worst:.2} dB");
        assert!(worst > MIN_PSNR_DB, "{name}: {worst:.2} dB");
        results.push((size, worst));
    }
    assert!(
        results[1].0 > results[0].0 && results[1].1 > results[0].1,
        "{results:?}"
    );
}

#[test]
fn damaged_index_bytes_give_errors_not_panics() {
    let dir = temp_dir("fuzz-index");
    let path = dir.join("small.mp4");
    let (w, h) = (64, 48);
    let mut wr = VideoWriter::create(&path, w, h, 10.0).unwrap();
    for k in 0..6u32 {
        wr.write(&textured_frame(w, h, k), f64::from(k) / 10.0)
            .unwrap();
    }
    wr.finish().unwrap();
    let clean = std::fs::read(&path).unwrap();
    let moov = clean.windows(4).position(|x| x == b"moov").unwrap() - 4;
    let mut seed: u64 = 0x1234_5678_9abc_def1;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let bad = dir.join("bad.mp4");
    let (mut opened, mut failed) = (0, 0);
    for it in 0..300 {
        let mut bytes = clean.clone();
        for _ in 0..1 + rnd() % 4 {
            let i = moov + (rnd() as usize) % (bytes.len() - moov);
            bytes[i] = rnd() as u8;
        }
        std::fs::write(&bad, &bytes).unwrap();
        if std::env::var("FUZZ_TRACE").is_ok() {
            std::fs::write(dir.join(format!("case{it}.mp4")), &bytes).unwrap();
            eprintln!("case {it}");
        }
        match VideoReader::open(&bad) {
            Ok(r) => {
                opened += 1;
                // Decoding may fail; it must not panic, and must end.
                let n = r.take(20).count();
                assert!(n <= 20);
            }
            Err(e) => {
                failed += 1;
                assert!(e.to_string().contains("bad.mp4"), "{e}");
            }
        }
    }
    eprintln!("damaged index: {opened} opened, {failed} refused with an error");
    assert!(failed > 0);
}

#[test]
fn a_file_that_is_not_an_mp4_says_so() {
    let dir = temp_dir("not-mp4");
    let path = dir.join("notes.mp4");
    std::fs::write(
        &path,
        "hello world, this is a text file and no video at all\n".repeat(50),
    )
    .unwrap();
    let msg = VideoReader::open(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(msg.contains("notes.mp4"), "{msg}");
    assert!(msg.contains("not an MP4") && msg.contains("ftyp"), "{msg}");
    assert!(!msg.contains("truncated"), "{msg}");
    // An empty file too.
    std::fs::write(&path, b"").unwrap();
    let msg = VideoReader::open(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(msg.contains("not an MP4"), "{msg}");
}

#[test]
fn a_matroska_file_says_it_looks_like_matroska() {
    let dir = temp_dir("mkv");
    // The EBML magic, then an EBML header's first elements, then padding.
    let mut mkv = vec![0x1A, 0x45, 0xDF, 0xA3, 0x9F, 0x42, 0x86, 0x81, 0x01];
    mkv.extend(std::iter::repeat_n(0u8, 400));
    for name in ["flight.mkv", "flight.mp4", "flight.webm"] {
        let path = dir.join(name);
        std::fs::write(&path, &mkv).unwrap();
        let msg = VideoReader::open(&path)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(msg.contains(name), "{msg}");
        assert!(
            msg.contains("not an MP4: this looks like Matroska"),
            "{msg}"
        );
        assert!(!msg.contains("truncated"), "{msg}");
    }
    // An AVI is named too.
    let path = dir.join("flight.avi");
    std::fs::write(&path, b"RIFF\x10\x00\x00\x00AVI LIST".repeat(20)).unwrap();
    let msg = VideoReader::open(&path)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(msg.contains("not an MP4: this looks like RIFF"), "{msg}");
}
