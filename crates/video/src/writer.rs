//! H.264 encoding (OpenH264) into MP4 (the `mp4` crate's muxer).
//!
//! Timestamps: the track's timescale is 90 kHz. Each sample's duration is the
//! gap to the next frame's time (the last frame repeats the previous gap, or
//! 1/fps for a single frame). A first frame later than 0 s is placed with a
//! constant composition offset, so every presentation time in the file is the
//! `time_s` that was given, to 1/90000 s.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use image::RgbImage;
use openh264::encoder::{
    BitRate, Encoder, EncoderConfig, FrameRate, IntraFramePeriod, QpRange, RateControlMode,
    UsageType,
};
use openh264::formats::YUVBuffer;
use openh264::OpenH264API;

use crate::yuv::rgb_to_i420;
use crate::VideoError;

/// The MP4 track timescale, ticks per second.
const TIMESCALE: u32 = 90_000;

/// Encoder settings of a [`VideoWriter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterOptions {
    /// Nominal frame rate (the encoder's rate control uses it); timestamps come from `write`.
    pub fps: f64,
    /// Target bit rate, bits per second. `None` (the default) turns rate control
    /// off: OpenH264 then codes every frame at its fixed default quantiser
    /// (measured: about 34.5 dB PSNR on noisy textured test frames, roughly a
    /// fifth of the size of 0.25 bit/pixel). With a bit rate, OpenH264 prints a
    /// warning on stderr because frame skipping stays disabled (no frame is dropped).
    pub bitrate_bps: Option<u32>,
    /// A key frame every this many frames (0: only the first).
    pub keyframe_interval: u32,
    /// Largest quantiser the bit-rate control may use (0–51; lower is better quality).
    pub max_qp: u8,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            fps: 30.0,
            bitrate_bps: None,
            keyframe_interval: 60,
            max_qp: 36,
        }
    }
}

/// One encoded frame waiting for its duration (known once the next frame arrives).
struct PendingSample {
    ticks: u64,
    sync: bool,
    data: Vec<u8>,
}

/// Encodes RGB frames as H.264 (OpenH264) into an MP4 file with the given timestamps.
///
/// Width and height must be even (4:2:0 chroma). Call [`VideoWriter::finish`]
/// at the end; a writer dropped without it leaves a file without an index.
pub struct VideoWriter {
    path: PathBuf,
    width: u32,
    height: u32,
    fps: f64,
    frames: u64,
    encoder: Encoder,
    muxer: Option<mp4::Mp4Writer<BufWriter<File>>>,
    /// Composition offset placing the first frame at its time, ticks.
    first_ticks: Option<u64>,
    last_ticks: Option<u64>,
    last_duration: u32,
    pending: Option<PendingSample>,
    sps: Option<Vec<u8>>,
    pps: Option<Vec<u8>>,
}

impl VideoWriter {
    /// Creates `path` for `width`×`height` frames at nominally `fps` frames per second.
    pub fn create(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<VideoWriter, VideoError> {
        Self::with_options(
            path,
            width,
            height,
            WriterOptions {
                fps,
                ..WriterOptions::default()
            },
        )
    }

    /// Creates `path` with explicit encoder settings.
    pub fn with_options(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        options: WriterOptions,
    ) -> Result<VideoWriter, VideoError> {
        let path = path.as_ref().to_path_buf();
        if width == 0 || height == 0 || width % 2 != 0 || height % 2 != 0 {
            return Err(VideoError::InvalidArgument(format!(
                "{}: video size {width}x{height}: width and height must be even and non-zero",
                path.display()
            )));
        }
        if width > 8192 || height > 8192 {
            return Err(VideoError::InvalidArgument(format!(
                "{}: video size {width}x{height} is larger than 8192 pixels",
                path.display()
            )));
        }
        if !(options.fps.is_finite() && options.fps > 0.0 && options.fps <= 1000.0) {
            return Err(VideoError::InvalidArgument(format!(
                "{}: frame rate {} must be in (0, 1000]",
                path.display(),
                options.fps
            )));
        }
        let encoder = new_encoder(&options).map_err(|message| VideoError::Encode {
            path: path.clone(),
            frame: 0,
            message,
        })?;
        let file = File::create(&path).map_err(|source| VideoError::Io {
            path: path.clone(),
            source,
        })?;
        let mp4_config = mp4::Mp4Config {
            major_brand: mp4::FourCC::from(*b"isom"),
            minor_version: 512,
            compatible_brands: vec![
                mp4::FourCC::from(*b"isom"),
                mp4::FourCC::from(*b"iso2"),
                mp4::FourCC::from(*b"avc1"),
                mp4::FourCC::from(*b"mp41"),
            ],
            timescale: 1000,
        };
        let muxer =
            mp4::Mp4Writer::write_start(BufWriter::with_capacity(1 << 20, file), &mp4_config)
                .map_err(|e| mux_err(&path, 0, e))?;
        Ok(VideoWriter {
            path,
            width,
            height,
            fps: options.fps,
            frames: 0,
            encoder,
            muxer: Some(muxer),
            first_ticks: None,
            last_ticks: None,
            last_duration: (f64::from(TIMESCALE) / options.fps).round().max(1.0) as u32,
            pending: None,
            sps: None,
            pps: None,
        })
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frame size, pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The nominal frame rate given at creation.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Encodes one frame shown at `time_s` seconds (finite, ≥ 0, and later than
    /// the previous frame by at least 1/90000 s).
    pub fn write(&mut self, image: &RgbImage, time_s: f64) -> Result<(), VideoError> {
        let frame = self.frames;
        if (image.width(), image.height()) != (self.width, self.height) {
            return Err(VideoError::FrameSize {
                path: self.path.clone(),
                frame,
                got_w: image.width(),
                got_h: image.height(),
                want_w: self.width,
                want_h: self.height,
            });
        }
        let bad_time = |message: &str| VideoError::Timestamp {
            path: self.path.clone(),
            frame,
            time_s,
            message: message.to_string(),
        };
        if !time_s.is_finite() || !(0.0..=1.0e7).contains(&time_s) {
            return Err(bad_time("must be finite, >= 0 and below 1e7 s"));
        }
        let ticks = (time_s * f64::from(TIMESCALE)).round() as u64;
        if let Some(last) = self.last_ticks {
            if ticks <= last {
                return Err(bad_time("not later than the previous frame"));
            }
            if ticks - last > u64::from(u32::MAX) {
                return Err(bad_time("gap to the previous frame is too long"));
            }
        }

        let (nals, sync) = encode_nals(&mut self.encoder, image, time_s).map_err(|message| {
            VideoError::Encode {
                path: self.path.clone(),
                frame,
                message,
            }
        })?;

        let mut data = Vec::new();
        for nal in nals {
            if nal.is_empty() {
                continue;
            }
            match nal[0] & 0x1f {
                7 => {
                    if self.sps.is_none() {
                        self.sps = Some(nal);
                        continue;
                    }
                    if self.sps.as_ref() == Some(&nal) {
                        continue;
                    }
                }
                8 => {
                    if self.pps.is_none() {
                        self.pps = Some(nal);
                        continue;
                    }
                    if self.pps.as_ref() == Some(&nal) {
                        continue;
                    }
                }
                _ => {}
            }
            let len = u32::try_from(nal.len()).map_err(|_| VideoError::Encode {
                path: self.path.clone(),
                frame,
                message: "NAL unit larger than 4 GiB".into(),
            })?;
            data.extend_from_slice(&len.to_be_bytes());
            data.extend_from_slice(&nal);
        }
        if data.is_empty() {
            return Err(VideoError::Encode {
                path: self.path.clone(),
                frame,
                message: "the encoder produced no picture data".into(),
            });
        }
        if self.first_ticks.is_none() {
            self.first_ticks = Some(ticks);
            self.add_track()?;
        }
        if let Some(prev) = self.pending.take() {
            let duration = (ticks - prev.ticks) as u32;
            self.last_duration = duration;
            self.mux(prev, duration)?;
        }
        self.pending = Some(PendingSample { ticks, sync, data });
        self.last_ticks = Some(ticks);
        self.frames += 1;
        Ok(())
    }

    fn add_track(&mut self) -> Result<(), VideoError> {
        let (Some(sps), Some(pps)) = (self.sps.clone(), self.pps.clone()) else {
            return Err(VideoError::Encode {
                path: self.path.clone(),
                frame: 0,
                message: "the first encoded frame carries no SPS/PPS".into(),
            });
        };
        let track = mp4::TrackConfig {
            track_type: mp4::TrackType::Video,
            timescale: TIMESCALE,
            language: "und".to_string(),
            media_conf: mp4::MediaConfig::AvcConfig(mp4::AvcConfig {
                width: self.width as u16,
                height: self.height as u16,
                seq_param_set: sps,
                pic_param_set: pps,
            }),
        };
        let path = self.path.clone();
        let muxer = self.muxer_mut()?;
        muxer.add_track(&track).map_err(|e| mux_err(&path, 0, e))
    }

    fn muxer_mut(&mut self) -> Result<&mut mp4::Mp4Writer<BufWriter<File>>, VideoError> {
        let path = self.path.clone();
        self.muxer.as_mut().ok_or_else(|| {
            VideoError::InvalidArgument(format!("{}: writer is finished", path.display()))
        })
    }

    fn mux(&mut self, s: PendingSample, duration: u32) -> Result<(), VideoError> {
        let first = self.first_ticks.unwrap_or(0);
        let offset = i32::try_from(first).map_err(|_| VideoError::Timestamp {
            path: self.path.clone(),
            frame: 0,
            time_s: first as f64 / f64::from(TIMESCALE),
            message: "first frame time too large for a composition offset (over 6.6 hours)".into(),
        })?;
        let sample = mp4::Mp4Sample {
            start_time: s.ticks - first,
            duration,
            rendering_offset: offset,
            is_sync: s.sync,
            bytes: mp4::Bytes::from(s.data),
        };
        let path = self.path.clone();
        let frame = self.frames;
        self.muxer_mut()?
            .write_sample(1, &sample)
            .map_err(|e| mux_err(&path, frame, e))
    }

    /// Writes the index and closes the file. Without it the file is not playable.
    pub fn finish(mut self) -> Result<(), VideoError> {
        if let Some(last) = self.pending.take() {
            let d = self.last_duration;
            self.mux(last, d)?;
        }
        let path = self.path.clone();
        let frames = self.frames;
        let Some(mut muxer) = self.muxer.take() else {
            return Ok(());
        };
        if frames == 0 {
            return Err(VideoError::InvalidArgument(format!(
                "{}: no frame was written",
                path.display()
            )));
        }
        muxer.write_end().map_err(|e| mux_err(&path, frames, e))?;
        let mut inner = muxer.into_writer();
        std::io::Write::flush(&mut inner).map_err(|source| VideoError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(())
    }
}

fn mux_err(path: &Path, frame: u64, e: mp4::Error) -> VideoError {
    VideoError::Encode {
        path: path.to_path_buf(),
        frame,
        message: format!("MP4 muxer: {e}"),
    }
}

/// An OpenH264 encoder with the settings of `options`.
pub(crate) fn new_encoder(options: &WriterOptions) -> Result<Encoder, String> {
    let (mode, bitrate) = match options.bitrate_bps {
        Some(b) => (RateControlMode::Bitrate, b.clamp(10_000, 200_000_000)),
        None => (RateControlMode::Off, 0),
    };
    let config = EncoderConfig::new()
        .bitrate(BitRate::from_bps(bitrate))
        .max_frame_rate(FrameRate::from_hz(options.fps as f32))
        .rate_control_mode(mode)
        .usage_type(UsageType::CameraVideoRealTime)
        .skip_frames(false)
        .qp(QpRange::new(0, options.max_qp.min(51)))
        .intra_frame_period(IntraFramePeriod::from_num_frames(options.keyframe_interval));
    Encoder::with_api_config(OpenH264API::from_source(), config)
        .map_err(|e| format!("cannot start the H.264 encoder: {e}"))
}

/// Encodes one frame (even width and height) shown at `time_s`: its NAL
/// units without start codes, and whether it is an IDR picture.
pub(crate) fn encode_nals(
    encoder: &mut Encoder,
    image: &RgbImage,
    time_s: f64,
) -> Result<(Vec<Vec<u8>>, bool), String> {
    let mut buf = Vec::new();
    rgb_to_i420(image, &mut buf);
    let yuv = YUVBuffer::from_vec(buf, image.width() as usize, image.height() as usize);
    let ts = openh264::Timestamp::from_millis((time_s.max(0.0) * 1000.0).round() as u64);
    let bs = encoder.encode_at(&yuv, ts).map_err(|e| e.to_string())?;
    let sync = matches!(bs.frame_type(), openh264::encoder::FrameType::IDR);
    let mut nals: Vec<Vec<u8>> = Vec::new();
    for l in 0..bs.num_layers() {
        let Some(layer) = bs.layer(l) else { continue };
        for n in 0..layer.nal_count() {
            if let Some(nal) = layer.nal_unit(n) {
                nals.push(strip_start_code(nal).to_vec());
            }
        }
    }
    Ok((nals, sync))
}

/// Removes an Annex B start code (`00 00 01` or `00 00 00 01`) from the front of a NAL unit.
fn strip_start_code(nal: &[u8]) -> &[u8] {
    if nal.starts_with(&[0, 0, 0, 1]) {
        &nal[4..]
    } else if nal.starts_with(&[0, 0, 1]) {
        &nal[3..]
    } else {
        nal
    }
}
