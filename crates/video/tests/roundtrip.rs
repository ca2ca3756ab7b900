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
