//! Files made by an independent encoder (ffmpeg with libx264): decoding
//! accuracy against the PNG source, variable frame rate timestamps, and
//! truncated or damaged files. These tests need `ffmpeg` on PATH
//! (`.ci/setup.d/video.sh` installs it) and fail loudly without it.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{mean_abs_diff, psnr, temp_dir, textured_frame};
use glidepath_video::{VideoError, VideoReader};
use image::RgbImage;

/// libx264 at CRF 16 decoded by OpenH264 against the PNG source: worst frame PSNR (dB).
const MIN_X264_PSNR_DB: f64 = 35.0;
/// ... and mean absolute difference per channel value (grey levels, 0–255).
/// The source has ±4 levels of pixel noise, which CRF 16 does not keep exactly.
const MAX_X264_MEAN_ABS_DIFF: f64 = 3.5;
/// Our decode against ffmpeg's own decode of the same file (same bitstream,
/// only the YUV→RGB conversion and chroma upsampling differ): worst PSNR (dB).
const MIN_VS_FFMPEG_PSNR_DB: f64 = 38.0;

fn ffmpeg() -> &'static str {
    let ok = Command::new("ffmpeg")
        .arg("-version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    assert!(
        ok,
        "ffmpeg is not installed: these tests need it (apt-get install ffmpeg, or run .ci/setup.d/video.sh)"
    );
    "ffmpeg"
}

fn write_pngs(dir: &Path, w: u32, h: u32, n: u32) -> Vec<RgbImage> {
    std::fs::create_dir_all(dir).unwrap();
    (0..n)
        .map(|k| {
            let f = textured_frame(w, h, k);
            f.save(dir.join(format!("{k:06}.png"))).unwrap();
            f
        })
        .collect()
}

fn run_ffmpeg(args: &[&str]) {
    let out = Command::new(ffmpeg())
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ffmpeg {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Encodes `pngs/%06d.png` at `fps` with libx264 (High profile, B-frames) into `out`.
fn x264(pngs: &Path, fps: u32, out: &Path, extra: &[&str]) {
    let pattern = pngs.join("%06d.png");
    let fps = fps.to_string();
    let mut args: Vec<&str> = vec![
        "-framerate",
        &fps,
        "-i",
        pattern.to_str().unwrap(),
        "-c:v",
        "libx264",
        "-preset",
        "fast",
        "-crf",
        "16",
        "-pix_fmt",
        "yuv420p",
    ];
    args.extend_from_slice(extra);
    args.push(out.to_str().unwrap());
    run_ffmpeg(&args);
}

fn decode_all(path: &Path) -> (Vec<glidepath_video::VideoFrame>, Option<VideoError>) {
    let mut frames = Vec::new();
    let mut err = None;
    for item in VideoReader::open(path).unwrap() {
        match item {
            Ok(f) => frames.push(f),
            Err(e) => {
                assert!(err.is_none(), "a second error after {:?}: {e}", err);
                err = Some(e);
            }
        }
    }
    (frames, err)
}

#[test]
fn x264_file_decodes_close_to_the_png_source() {
    let dir = temp_dir("x264");
    let (w, h, n) = (320, 240, 48);
    let src = write_pngs(&dir.join("png"), w, h, n);
    let mp4 = dir.join("x264.mp4");
    x264(&dir.join("png"), 24, &mp4, &[]);

    let (frames, err) = decode_all(&mp4);
    assert!(err.is_none(), "{}", err.unwrap());
    assert_eq!(frames.len(), n as usize);
    let mut worst_psnr = f64::INFINITY;
    let mut worst_mad: f64 = 0.0;
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.index, k as u64);
        assert!(
            (f.time_s - k as f64 / 24.0).abs() < 1e-3,
            "frame {k} at {} s",
            f.time_s
        );
        worst_psnr = worst_psnr.min(psnr(&f.image, &src[k]));
        worst_mad = worst_mad.max(mean_abs_diff(&f.image, &src[k]));
    }
    // ffmpeg's own decode of the same file, as RGB PNGs.
    let dec = dir.join("ffdec");
    std::fs::create_dir_all(&dec).unwrap();
    run_ffmpeg(&[
        "-i",
        mp4.to_str().unwrap(),
        "-pix_fmt",
        "rgb24",
        dec.join("%06d.png").to_str().unwrap(),
    ]);
    let mut worst_vs_ffmpeg = f64::INFINITY;
    for (k, f) in frames.iter().enumerate() {
        let theirs = image::open(dec.join(format!("{:06}.png", k + 1)))
            .unwrap()
            .to_rgb8();
        worst_vs_ffmpeg = worst_vs_ffmpeg.min(psnr(&f.image, &theirs));
    }
    eprintln!(
        "libx264 CRF16 -> OpenH264 vs PNG source: worst PSNR {worst_psnr:.2} dB, worst mean abs diff {worst_mad:.3}; vs ffmpeg's decode: worst PSNR {worst_vs_ffmpeg:.2} dB"
    );
    assert!(
        worst_vs_ffmpeg > MIN_VS_FFMPEG_PSNR_DB,
        "vs ffmpeg: {worst_vs_ffmpeg:.2} dB"
    );
    assert!(
        worst_psnr > MIN_X264_PSNR_DB,
        "worst PSNR {worst_psnr:.2} dB"
    );
    assert!(
        worst_mad < MAX_X264_MEAN_ABS_DIFF,
        "worst mean abs diff {worst_mad:.3}"
    );
}

#[test]
fn variable_frame_rate_timestamps_come_from_the_container() {
    let dir = temp_dir("vfr");
    let (w, h, n) = (160, 120, 20);
    write_pngs(&dir.join("png"), w, h, n);
    let mp4 = dir.join("vfr.mp4");
    // Irregular presentation times in milliseconds: 50 ms steps plus 30 ms
    // extra after every fourth frame and 110 ms more from frame 13 on.
    let expected: Vec<f64> = (0..n)
        .map(|k| {
            let ms = 50 * k + 30 * (k / 4) + if k >= 13 { 110 } else { 0 };
            f64::from(ms) / 1000.0
        })
        .collect();
    x264(
        &dir.join("png"),
        1000,
        &mp4,
        &[
            "-vf",
            "setpts=50*N+30*floor(N/4)+110*gte(N\\,13)",
            "-fps_mode",
            "passthrough",
            "-video_track_timescale",
            "1000",
        ],
    );
    let reader = VideoReader::open(&mp4).unwrap();
    let listed = reader.timestamps().to_vec();
    let (frames, err) = decode_all(&mp4);
    assert!(err.is_none(), "{}", err.unwrap());
    assert_eq!(frames.len(), n as usize);
    for (k, f) in frames.iter().enumerate() {
        assert!(
            (f.time_s - expected[k]).abs() < 1e-6,
            "frame {k}: read {} s, made at {} s",
            f.time_s,
            expected[k]
        );
        assert!((listed[k] - expected[k]).abs() < 1e-6);
    }
}

/// Offset of the `k`-th sample (from 1) of track 1 in `bytes`, found by content.
fn sample_offset(path: &Path, k: u32) -> (usize, usize) {
    let bytes = std::fs::read(path).unwrap();
    let f = std::fs::File::open(path).unwrap();
    let size = f.metadata().unwrap().len();
    let mut r = mp4::Mp4Reader::read_header(std::io::BufReader::new(f), size).unwrap();
    let track = *r.tracks().keys().min().unwrap();
    let s = r.read_sample(track, k).unwrap().unwrap();
    let pos = bytes
        .windows(s.bytes.len())
        .position(|win| win == &s.bytes[..])
        .unwrap();
    (pos, s.bytes.len())
}

fn faststart_file(name: &str, n: u32) -> (PathBuf, Vec<RgbImage>) {
    let dir = temp_dir(name);
    let src = write_pngs(&dir.join("png"), 160, 120, n);
    let mp4 = dir.join("fast.mp4");
    // Index at the front, one key frame only at the start, so damage cannot be skipped over.
    x264(
        &dir.join("png"),
        25,
        &mp4,
        &["-movflags", "+faststart", "-g", "1000", "-bf", "0"],
    );
    (mp4, src)
}

#[test]
fn truncated_file_yields_earlier_frames_then_a_clear_error() {
    let (mp4, src) = faststart_file("trunc", 30);
    let (off, _) = sample_offset(&mp4, 18);
    let cut = mp4.with_file_name("cut.mp4");
    let bytes = std::fs::read(&mp4).unwrap();
    std::fs::write(&cut, &bytes[..off + 10]).unwrap();

    let (frames, err) = decode_all(&cut);
    let err = err.expect("a truncated file must end in an error");
    let msg = err.to_string();
    eprintln!("truncated: {} frames, then: {msg}", frames.len());
    assert!(
        matches!(
            err,
            VideoError::Sample {
                sample: 18,
                frame: 17,
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("truncated") && msg.contains("sample 18"),
        "{msg}"
    );
    assert_eq!(frames.len(), 17);
    for (k, f) in frames.iter().enumerate() {
        assert!(psnr(&f.image, &src[k]) > MIN_X264_PSNR_DB, "frame {k}");
    }

    // Without the index (cut before the moov box of a file that keeps it at the end).
    let dir = temp_dir("trunc-moov");
    write_pngs(&dir.join("png"), 160, 120, 10);
    let tail = dir.join("tail.mp4");
    x264(&dir.join("png"), 25, &tail, &[]);
    let bytes = std::fs::read(&tail).unwrap();
    let cut = dir.join("cut.mp4");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let e = VideoReader::open(&cut)
        .err()
        .expect("no index must fail to open");
    let msg = e.to_string();
    assert!(msg.contains("cut.mp4") && msg.contains("moov"), "{msg}");
}

#[test]
fn damaged_sample_yields_earlier_frames_then_a_clear_error() {
    let (mp4, src) = faststart_file("damage", 30);
    let (off, len) = sample_offset(&mp4, 12);
    let mut bytes = std::fs::read(&mp4).unwrap();
    // Damage the first NAL length field of sample 12 so that it points past the sample.
    bytes[off..off + 4].copy_from_slice(&(len as u32 * 3).to_be_bytes());
    let bad = mp4.with_file_name("bad.mp4");
    std::fs::write(&bad, &bytes).unwrap();

    let (frames, err) = decode_all(&bad);
    let err = err.expect("a damaged sample must give an error");
    let msg = err.to_string();
    eprintln!("damaged: {} frames, then: {msg}", frames.len());
    assert!(
        matches!(
            err,
            VideoError::Sample {
                sample: 12,
                frame: 11,
                ..
            }
        ),
        "{msg}"
    );
    assert!(msg.contains("bad.mp4"), "{msg}");
    assert_eq!(frames.len(), 11);
    for (k, f) in frames.iter().enumerate() {
        assert!(psnr(&f.image, &src[k]) > MIN_X264_PSNR_DB, "frame {k}");
    }
}

#[test]
fn garbage_slice_data_never_passes_silently_as_the_source() {
    // Overwrite the slice payload of sample 12 (after its NAL header) with noise.
    // The decoder must either report an error at or after sample 12, or the
    // picture must differ from the source: it may never panic.
    let (mp4, src) = faststart_file("garbage", 30);
    let (off, len) = sample_offset(&mp4, 12);
    let mut bytes = std::fs::read(&mp4).unwrap();
    let mut s: u32 = 12345;
    for b in &mut bytes[off + 6..off + len] {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        *b = s as u8;
    }
    let bad = mp4.with_file_name("garbage.mp4");
    std::fs::write(&bad, &bytes).unwrap();
    let (frames, err) = decode_all(&bad);
    eprintln!(
        "garbage: {} frames, error: {:?}",
        frames.len(),
        err.as_ref().map(|e| e.to_string())
    );
    for (k, f) in frames.iter().enumerate().take(11) {
        assert!(psnr(&f.image, &src[k]) > MIN_X264_PSNR_DB, "frame {k}");
    }
    match err {
        Some(e) => {
            let msg = e.to_string();
            assert!(msg.contains("garbage.mp4"), "{msg}");
            assert!(frames.len() >= 11, "{msg}");
        }
        None => {
            assert_eq!(frames.len(), 30);
            assert!(psnr(&frames[11].image, &src[11]) < MIN_X264_PSNR_DB);
        }
    }
}

#[test]
fn ffmpeg_reads_our_files_with_our_timestamps() {
    // Our muxer checked by an independent demuxer and decoder.
    let dir = temp_dir("ours-by-ffmpeg");
    let path = dir.join("ours.mp4");
    let (w, h) = (160, 120);
    let times = [0.4, 0.44, 0.5, 0.9, 0.933, 1.2, 1.25, 1.3];
    let src: Vec<RgbImage> = (0..times.len() as u32)
        .map(|k| textured_frame(w, h, k))
        .collect();
    let mut writer = glidepath_video::VideoWriter::create(&path, w, h, 25.0).unwrap();
    for (f, &t) in src.iter().zip(&times) {
        writer.write(f, t).unwrap();
    }
    writer.finish().unwrap();
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "frame=pts_time",
            "-of",
            "csv=p=0",
        ])
        .arg(&path)
        .output()
        .expect("ffprobe (part of ffmpeg) must be installed");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got: Vec<f64> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.trim().trim_end_matches(',').parse().unwrap())
        .collect();
    assert_eq!(got.len(), times.len(), "{got:?}");
    for (g, t) in got.iter().zip(times) {
        assert!((g - t).abs() < 1e-4, "ffprobe says {g}, we wrote {t}");
    }
    let dec = dir.join("dec");
    std::fs::create_dir_all(&dec).unwrap();
    run_ffmpeg(&[
        "-i",
        path.to_str().unwrap(),
        "-fps_mode",
        "passthrough",
        "-pix_fmt",
        "rgb24",
        dec.join("%06d.png").to_str().unwrap(),
    ]);
    for (k, s) in src.iter().enumerate() {
        let theirs = image::open(dec.join(format!("{:06}.png", k + 1)))
            .unwrap()
            .to_rgb8();
        let p = psnr(&theirs, s);
        assert!(
            p > 30.0,
            "frame {k}: ffmpeg's decode of our file at {p:.2} dB"
        );
    }
}
