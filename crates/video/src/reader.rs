//! MP4/H.264 input.
//!
//! The container is parsed by the `mp4` crate; the sample table (offsets, sizes,
//! decode and composition times, edit list) is then flattened here, with every
//! index checked, so that a damaged table gives an error rather than a panic.
//! Samples are read from the file one by one and decoded by OpenH264.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use image::RgbImage;
use openh264::decoder::{DecodeOptions, Decoder, DecoderConfig, Flush};
use openh264::formats::YUVSource;
use openh264::OpenH264API;

use crate::VideoError;

/// One decoded frame.
#[derive(Debug, Clone)]
pub struct VideoFrame {
    /// Frame number in presentation order, from 0.
    pub index: u64,
    /// Presentation time from the container, seconds.
    pub time_s: f64,
    /// The picture.
    pub image: RgbImage,
}

/// One sample of the video track, as the container lists it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SampleEntry {
    /// Byte offset in the file.
    offset: u64,
    /// Size, bytes.
    size: u32,
    /// Presentation time, seconds (decode time + composition offset - edit-list start).
    pts_s: f64,
    /// Whether this is a sync (key) sample.
    sync: bool,
}

/// Reads the H.264 video track of an MP4 file frame by frame.
///
/// As an iterator it yields `Ok(frame)` in presentation order. When a sample is
/// missing (truncated file), malformed or does not decode, it yields one `Err`
/// naming the frame and sample, after all frames decoded before it, and then ends.
pub struct VideoReader {
    path: PathBuf,
    file: BufReader<File>,
    file_len: u64,
    width: u32,
    height: u32,
    samples: Vec<SampleEntry>,
    times: Vec<f64>,
    length_size: usize,
    parameter_sets: Vec<u8>,
    decoder: Decoder,
    /// Next sample (decode order, from 0) to feed.
    next_sample: usize,
    /// Presentation times of samples fed but not yet output (min-heap, in µs ticks of f64 bits).
    pending: BinaryHeap<Reverse<OrderedTime>>,
    /// Frames ready to hand out, in presentation order.
    ready: std::collections::VecDeque<(f64, RgbImage)>,
    emitted: u64,
    done: bool,
    deferred: Option<VideoError>,
    nal_buf: Vec<u8>,
    sample_buf: Vec<u8>,
}

/// An `f64` with a total order, for the heap of pending presentation times.
#[derive(Debug, Clone, Copy, PartialEq)]
struct OrderedTime(f64);

impl Eq for OrderedTime {}

impl PartialOrd for OrderedTime {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedTime {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

fn container_err(path: &Path, message: impl Into<String>) -> VideoError {
    VideoError::Container {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

impl VideoReader {
    /// Opens `path` and reads the container's index (no frame is decoded yet).
    pub fn open(path: impl AsRef<Path>) -> Result<VideoReader, VideoError> {
        let path = path.as_ref().to_path_buf();
        let io_err = |source| VideoError::Io {
            path: path.clone(),
            source,
        };
        let file = File::open(&path).map_err(io_err)?;
        let file_len = file.metadata().map_err(io_err)?.len();
        // Find the top-level boxes ourselves and hand the parser only ftyp + moov:
        // a truncated or damaged media box (mdat) then cannot stop the index from
        // being read, and samples before the damage stay decodable.
        let mut scan = BufReader::new(file.try_clone().map_err(io_err)?);
        let (index, track_desc) = top_level_index(&path, &mut scan, file_len)?;
        let index_len = index.len() as u64;
        let parsed = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            mp4::Mp4Reader::read_header(std::io::Cursor::new(index), index_len)
        }))
        .map_err(|_| container_err(&path, "the MP4 parser failed on this file (damaged index)"))?
        .map_err(|e| container_err(&path, format!("damaged index (moov box): {e}")))?;
        let movie_timescale = parsed.moov.mvhd.timescale;
        let mut tracks: Vec<&mp4::Mp4Track> = parsed.tracks().values().collect();
        tracks.sort_by_key(|t| t.track_id());
        let chosen = tracks
            .into_iter()
            .find(|t| t.trak.mdia.minf.stbl.stsd.avc1.is_some());
        let track = chosen.ok_or_else(|| VideoError::NoVideoTrack {
            path: path.clone(),
            detail: if track_desc.is_empty() {
                " (the file has no tracks)".to_string()
            } else {
                format!(" (found {})", track_desc.join(", "))
            },
        })?;
        let avc1 = track
            .trak
            .mdia
            .minf
            .stbl
            .stsd
            .avc1
            .as_ref()
            .ok_or_else(|| container_err(&path, "avc1 box vanished"))?;
        let length_size = usize::from(avc1.avcc.length_size_minus_one & 3) + 1;
        let mut parameter_sets = Vec::new();
        for nal in avc1
            .avcc
            .sequence_parameter_sets
            .iter()
            .chain(avc1.avcc.picture_parameter_sets.iter())
        {
            parameter_sets.extend_from_slice(&[0, 0, 0, 1]);
            parameter_sets.extend_from_slice(&nal.bytes);
        }
        let samples = sample_table(&path, track, movie_timescale)?;
        let mut times: Vec<f64> = samples.iter().map(|s| s.pts_s).collect();
        times.sort_by(f64::total_cmp);

        let config = DecoderConfig::new().flush_after_decode(Flush::NoFlush);
        let decoder =
            Decoder::with_api_config(OpenH264API::from_source(), config).map_err(|e| {
                VideoError::Decode {
                    path: path.clone(),
                    frame: 0,
                    sample: 1,
                    message: format!("cannot start the H.264 decoder: {e}"),
                }
            })?;

        Ok(VideoReader {
            file: BufReader::with_capacity(1 << 16, file),
            file_len,
            width: u32::from(avc1.width),
            height: u32::from(avc1.height),
            samples,
            times,
            length_size,
            parameter_sets,
            decoder,
            next_sample: 0,
            pending: BinaryHeap::new(),
            ready: std::collections::VecDeque::new(),
            emitted: 0,
            done: false,
            deferred: None,
            nal_buf: Vec::new(),
            sample_buf: Vec::new(),
            path,
        })
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frame width, pixels, as the container declares it.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Frame height, pixels, as the container declares it.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Number of video samples (frames) the container lists.
    pub fn frame_count(&self) -> usize {
        self.samples.len()
    }

    /// Presentation times of all frames in presentation order, seconds, from the container.
    pub fn timestamps(&self) -> &[f64] {
        &self.times
    }

    /// Mean frame rate over the file from its timestamps (frames per second), if it has two or more frames.
    pub fn mean_fps(&self) -> Option<f64> {
        let (first, last) = (self.times.first()?, self.times.last()?);
        let n = self.times.len();
        if n < 2 || last <= first {
            return None;
        }
        Some((n - 1) as f64 / (last - first))
    }

    fn sample_error(&self, sample: usize, message: impl Into<String>) -> VideoError {
        VideoError::Sample {
            path: self.path.clone(),
            frame: sample as u64,
            sample: (sample + 1) as u32,
            message: message.into(),
        }
    }

    fn decode_error(&self, sample: usize, message: impl Into<String>) -> VideoError {
        VideoError::Decode {
            path: self.path.clone(),
            frame: sample as u64,
            sample: (sample + 1) as u32,
            message: message.into(),
        }
    }

    /// Reads sample `i` (decode order) and converts it from length-prefixed NAL
    /// units to an Annex B byte stream in `self.nal_buf`.
    fn load_sample(&mut self, i: usize) -> Result<(), VideoError> {
        let s = self.samples[i];
        let end = s.offset.saturating_add(u64::from(s.size));
        if end > self.file_len {
            return Err(self.sample_error(
                i,
                format!(
                    "bytes {}..{end} lie past the end of the file ({} bytes): the file is truncated",
                    s.offset, self.file_len
                ),
            ));
        }
        self.sample_buf.resize(s.size as usize, 0);
        let read = self
            .file
            .seek(SeekFrom::Start(s.offset))
            .and_then(|_| self.file.read_exact(&mut self.sample_buf));
        if let Err(e) = read {
            return Err(self.sample_error(i, format!("read failed: {e}")));
        }
        self.nal_buf.clear();
        if i == 0 || s.sync {
            // Out-of-band parameter sets before every key frame make each one a clean entry point.
            self.nal_buf.extend_from_slice(&self.parameter_sets);
        }
        let data = &self.sample_buf;
        let mut pos = 0usize;
        let mut nals = 0usize;
        while pos < data.len() {
            if pos + self.length_size > data.len() {
                return Err(self.sample_error(
                    i,
                    format!(
                        "NAL length field at byte {pos} runs past the sample's {} bytes",
                        data.len()
                    ),
                ));
            }
            let mut len = 0usize;
            for b in &data[pos..pos + self.length_size] {
                len = (len << 8) | usize::from(*b);
            }
            pos += self.length_size;
            if len == 0 || len > data.len() - pos {
                return Err(self.sample_error(
                    i,
                    format!(
                        "NAL unit {nals} claims {len} bytes at byte {pos}, the sample has {} left (damaged sample)",
                        data.len() - pos
                    ),
                ));
            }
            self.nal_buf.extend_from_slice(&[0, 0, 0, 1]);
            self.nal_buf.extend_from_slice(&data[pos..pos + len]);
            pos += len;
            nals += 1;
        }
        if nals == 0 {
            return Err(self.sample_error(i, "the sample is empty"));
        }
        Ok(())
    }

    /// Feeds the next sample to the decoder, moving any picture it yields to `ready`.
    fn feed_next(&mut self) -> Result<(), VideoError> {
        let i = self.next_sample;
        self.next_sample += 1;
        self.load_sample(i)?;
        self.pending
            .push(Reverse(OrderedTime(self.samples[i].pts_s)));
        let opts = DecodeOptions::new().flush_after_decode(Flush::NoFlush);
        let result = self.decoder.decode_with_options(&self.nal_buf, opts);
        let picture = match result {
            Ok(Some(yuv)) => Some(to_rgb(&yuv)),
            Ok(None) => None,
            Err(e) => return Err(self.decode_error(i, e.to_string())),
        };
        if let Some(picture) = picture {
            let img = picture
                .ok_or_else(|| self.decode_error(i, "decoder returned a picture of size 0"))?;
            self.push_ready(i, img)?;
        }
        Ok(())
    }

    fn push_ready(&mut self, i: usize, img: RgbImage) -> Result<(), VideoError> {
        if (img.width(), img.height()) != (self.width, self.height) {
            return Err(self.decode_error(
                i,
                format!(
                    "picture is {}x{}, the container says {}x{}",
                    img.width(),
                    img.height(),
                    self.width,
                    self.height
                ),
            ));
        }
        let t = match self.pending.pop() {
            Some(Reverse(OrderedTime(t))) => t,
            None => return Err(self.decode_error(i, "decoder produced more pictures than samples")),
        };
        self.ready.push_back((t, img));
        Ok(())
    }

    fn flush(&mut self) -> Result<(), VideoError> {
        let last = self.samples.len().saturating_sub(1);
        let pictures: Vec<Option<RgbImage>> = match self.decoder.flush_remaining() {
            Ok(v) => v.iter().map(to_rgb).collect(),
            Err(e) => return Err(self.decode_error(last, format!("flushing the decoder: {e}"))),
        };
        for p in pictures {
            let img =
                p.ok_or_else(|| self.decode_error(last, "decoder returned a picture of size 0"))?;
            self.push_ready(last, img)?;
        }
        Ok(())
    }
}

/// Converts a decoded picture to RGB (BT.601 limited range, SIMD when the width allows).
fn to_rgb(yuv: &openh264::decoder::DecodedYUV<'_>) -> Option<RgbImage> {
    let (w, h) = yuv.dimensions();
    if w == 0 || h == 0 {
        return None;
    }
    let mut buf = vec![0u8; w * h * 3];
    yuv.write_rgb8(&mut buf);
    RgbImage::from_raw(u32::try_from(w).ok()?, u32::try_from(h).ok()?, buf)
}

/// Box types an MP4 (or QuickTime) file may begin with: normally `ftyp`; files
/// without one (tolerated) start with their media, index or padding.
const FIRST_BOXES: [&[u8; 4]; 11] = [
    b"ftyp", b"styp", b"moov", b"mdat", b"free", b"skip", b"wide", b"pnot", b"uuid", b"pdin",
    b"junk",
];

/// The container another format's first bytes name, if they name one: a
/// Matroska (MKV) or WebM file begins with the EBML magic `1A 45 DF A3`.
fn other_container(hdr: &[u8]) -> Option<&'static str> {
    if hdr.starts_with(&[0x1A, 0x45, 0xDF, 0xA3]) {
        Some("Matroska (an MKV or WebM file, EBML header)")
    } else if hdr.starts_with(b"RIFF") {
        Some("RIFF (an AVI file)")
    } else if hdr.starts_with(b"OggS") {
        Some("Ogg")
    } else if hdr.starts_with(b"FLV") {
        Some("Flash video (FLV)")
    } else {
        None
    }
}

/// An error unless the file begins with a box an MP4 begins with: a text
/// file named `.mp4` is "not an MP4", not a truncated one, and a file of
/// another container says which one it looks like.
fn check_mp4_start(path: &Path, r: &mut BufReader<File>, file_len: u64) -> Result<(), VideoError> {
    let mut hdr = [0u8; 8];
    if file_len >= 8 {
        r.seek(SeekFrom::Start(0))
            .and_then(|_| r.read_exact(&mut hdr))
            .map_err(|e| container_err(path, format!("box header at byte 0: {e}")))?;
        if FIRST_BOXES.iter().any(|b| hdr[4..] == b[..]) {
            return Ok(());
        }
    }
    let got = &hdr[..(file_len.min(8) as usize)];
    if let Some(kind) = other_container(got) {
        return Err(container_err(
            path,
            format!(
                "not an MP4: this looks like {kind}; glidepath reads H.264 in MP4 (remux it, \
                 e.g. `ffmpeg -i IN -c copy OUT.mp4`)"
            ),
        ));
    }
    let start: String = hdr[..(file_len.min(8) as usize)]
        .iter()
        .map(|&b| {
            if b.is_ascii_graphic() || b == b' ' {
                b as char
            } else {
                '?'
            }
        })
        .collect();
    Err(container_err(
        path,
        format!(
            "not an MP4 file: no ftyp box at the start (the file is {file_len} bytes and begins with `{start}`)"
        ),
    ))
}

/// Reads the top-level boxes of the file and returns the bytes of its `ftyp` and
/// `moov` boxes, concatenated. Errors name what is missing.
fn top_level_index(
    path: &Path,
    r: &mut BufReader<File>,
    file_len: u64,
) -> Result<(Vec<u8>, Vec<String>), VideoError> {
    let mut pos = 0u64;
    let mut ftyp: Option<Vec<u8>> = None;
    let mut moov: Option<(Vec<u8>, u64)> = None;
    let mut truncated_box: Option<String> = None;
    let mut fragmented = false;
    check_mp4_start(path, r, file_len)?;
    let read_at = |r: &mut BufReader<File>, at: u64, buf: &mut [u8]| -> std::io::Result<()> {
        r.seek(SeekFrom::Start(at))?;
        r.read_exact(buf)
    };
    while pos + 8 <= file_len {
        let mut hdr = [0u8; 8];
        read_at(r, pos, &mut hdr)
            .map_err(|e| container_err(path, format!("box header at byte {pos}: {e}")))?;
        let size32 = u32::from_be_bytes([hdr[0], hdr[1], hdr[2], hdr[3]]);
        let name = [hdr[4], hdr[5], hdr[6], hdr[7]];
        let name_s: String = name
            .iter()
            .map(|&b| if b.is_ascii_graphic() { b as char } else { '?' })
            .collect();
        let (size, header_len) = match size32 {
            0 => (file_len - pos, 8),
            1 => {
                let mut big = [0u8; 8];
                read_at(r, pos + 8, &mut big).map_err(|e| {
                    container_err(path, format!("box '{name_s}' at byte {pos}: {e}"))
                })?;
                (u64::from_be_bytes(big), 16)
            }
            n => (u64::from(n), 8),
        };
        if size < header_len {
            return Err(container_err(
                path,
                format!("box '{name_s}' at byte {pos} has an impossible size {size}"),
            ));
        }
        let end = pos.saturating_add(size);
        if end > file_len {
            truncated_box = Some(format!(
                "box '{name_s}' at byte {pos} claims {size} bytes, the file ends {} bytes into it",
                file_len - pos
            ));
        }
        match &name {
            b"ftyp" | b"moov" => {
                if end > file_len {
                    return Err(container_err(
                        path,
                        format!(
                            "the file is truncated: {}",
                            truncated_box.unwrap_or_default()
                        ),
                    ));
                }
                if size > 512 << 20 {
                    return Err(container_err(
                        path,
                        format!("box '{name_s}' of {size} bytes is too large"),
                    ));
                }
                let mut buf = vec![0u8; size as usize];
                read_at(r, pos, &mut buf).map_err(|e| {
                    container_err(path, format!("box '{name_s}' at byte {pos}: {e}"))
                })?;
                if name == *b"ftyp" {
                    ftyp = Some(buf);
                } else if moov.is_none() {
                    moov = Some((buf, pos));
                }
            }
            b"moof" => fragmented = true,
            _ => {}
        }
        if end >= file_len {
            break;
        }
        pos = end;
    }
    if fragmented {
        return Err(container_err(
            path,
            "fragmented MP4 (moof boxes) is not supported; remux it with `ffmpeg -i IN -c copy -movflags +faststart OUT.mp4`",
        ));
    }
    let Some((moov, moov_at)) = moov else {
        let why = match truncated_box {
            Some(t) => format!(
                "no index (moov box): the file is truncated ({t}) before its index was written"
            ),
            None => "no index (moov box) found".to_string(),
        };
        return Err(container_err(path, why));
    };
    let mut out = ftyp.unwrap_or_else(|| {
        // A minimal ftyp so that the parser accepts a file that lacks one.
        let mut f = Vec::new();
        f.extend_from_slice(&16u32.to_be_bytes());
        f.extend_from_slice(b"ftypisom");
        f.extend_from_slice(&0u32.to_be_bytes());
        f
    });
    // The header of the moov box was 8 or 16 bytes; rebuild from its payload.
    let hdr = if u32::from_be_bytes([moov[0], moov[1], moov[2], moov[3]]) == 1 {
        16
    } else {
        8
    };
    let rebuilt = crate::index::rebuild_moov(&moov[hdr..], moov_at)
        .map_err(|m| container_err(path, format!("damaged index (moov box): {m}")))?;
    out.extend_from_slice(&rebuilt.moov);
    Ok((out, rebuilt.tracks))
}

/// Flattens the sample table of `trak` with every index checked.
fn sample_table(
    path: &Path,
    track: &mp4::Mp4Track,
    movie_timescale: u32,
) -> Result<Vec<SampleEntry>, VideoError> {
    let trak = &track.trak;
    let stbl = &trak.mdia.minf.stbl;
    let timescale = trak.mdia.mdhd.timescale;
    if timescale == 0 {
        return Err(container_err(path, "video track timescale is 0"));
    }
    let n = stbl.stsz.sample_count as usize;
    if n == 0 {
        return Err(container_err(path, "the video track has no samples"));
    }
    if n > 20_000_000 {
        return Err(container_err(
            path,
            format!("the video track claims {n} samples (more than 20 million)"),
        ));
    }
    let sizes: Vec<u32> = if stbl.stsz.sample_size > 0 {
        vec![stbl.stsz.sample_size; n]
    } else {
        if stbl.stsz.sample_sizes.len() < n {
            return Err(container_err(
                path,
                format!(
                    "stsz lists {} sizes for {n} samples",
                    stbl.stsz.sample_sizes.len()
                ),
            ));
        }
        stbl.stsz.sample_sizes[..n].to_vec()
    };
    let chunks: Vec<u64> = if let Some(co64) = &stbl.co64 {
        co64.entries.clone()
    } else if let Some(stco) = &stbl.stco {
        stco.entries.iter().map(|&o| u64::from(o)).collect()
    } else {
        return Err(container_err(
            path,
            "video track has no chunk offsets (stco/co64)",
        ));
    };

    // Offsets: walk chunks with stsc runs.
    let mut offsets = Vec::with_capacity(n);
    let entries = &stbl.stsc.entries;
    'chunks: for (ci, &chunk_off) in chunks.iter().enumerate() {
        let chunk_no = ci as u32 + 1;
        let run = entries
            .iter()
            .rev()
            .find(|e| e.first_chunk <= chunk_no)
            .ok_or_else(|| {
                container_err(path, format!("stsc has no entry for chunk {chunk_no}"))
            })?;
        let mut off = chunk_off;
        for _ in 0..run.samples_per_chunk {
            let k = offsets.len();
            if k >= n {
                break 'chunks;
            }
            offsets.push(off);
            off = off.saturating_add(u64::from(sizes[k]));
        }
    }
    if offsets.len() < n {
        return Err(container_err(
            path,
            format!(
                "chunk table (stsc/stco) places {} of {n} samples",
                offsets.len()
            ),
        ));
    }

    // Decode times.
    let mut dts = Vec::with_capacity(n);
    let mut t: u64 = 0;
    for e in &stbl.stts.entries {
        for _ in 0..e.sample_count {
            if dts.len() >= n {
                break;
            }
            dts.push(t);
            t = t.saturating_add(u64::from(e.sample_delta));
        }
    }
    if dts.len() < n {
        return Err(container_err(
            path,
            format!("stts gives times for {} of {n} samples", dts.len()),
        ));
    }

    // Composition offsets (signed, version 1 boxes may be negative).
    let mut cts = vec![0i64; n];
    if let Some(ctts) = &stbl.ctts {
        let mut k = 0usize;
        for e in &ctts.entries {
            for _ in 0..e.sample_count {
                if k >= n {
                    break;
                }
                cts[k] = i64::from(e.sample_offset);
                k += 1;
            }
        }
    }

    // Edit list: leading empty edits delay the track; the first media edit says
    // where in media time the presentation starts.
    let mut delay_s = 0.0;
    let mut media_start: i64 = 0;
    if let Some(elst) = trak.edts.as_ref().and_then(|e| e.elst.as_ref()) {
        for e in &elst.entries {
            let empty = e.media_time == u64::MAX || e.media_time == u64::from(u32::MAX);
            if empty {
                if movie_timescale > 0 {
                    delay_s += e.segment_duration as f64 / f64::from(movie_timescale);
                }
            } else {
                media_start = i64::try_from(e.media_time).unwrap_or(0);
                break;
            }
        }
    }

    let sync: Option<&Vec<u32>> = stbl.stss.as_ref().map(|s| &s.entries);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let pts_ticks = dts[k] as i64 + cts[k] - media_start;
        out.push(SampleEntry {
            offset: offsets[k],
            size: sizes[k],
            pts_s: pts_ticks as f64 / f64::from(timescale) + delay_s,
            sync: sync.is_none_or(|s| s.binary_search(&(k as u32 + 1)).is_ok()),
        });
    }
    Ok(out)
}

impl Iterator for VideoReader {
    type Item = Result<VideoFrame, VideoError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some((time_s, image)) = self.ready.pop_front() {
                let index = self.emitted;
                self.emitted += 1;
                return Some(Ok(VideoFrame {
                    index,
                    time_s,
                    image,
                }));
            }
            if self.done {
                return self.deferred.take().map(Err);
            }
            if self.next_sample < self.samples.len() {
                if let Err(e) = self.feed_next() {
                    // Hand out what the decoder still holds (pictures before the
                    // damage, buffered for reordering), then the error, then stop.
                    self.done = true;
                    let _ = self.flush();
                    self.deferred = Some(e);
                }
                continue;
            }
            self.done = true;
            match self.flush() {
                Err(e) => self.deferred = Some(e),
                Ok(()) => {
                    let out = self.emitted as usize + self.ready.len();
                    if out < self.samples.len() {
                        let missing = self.samples.len() - out;
                        self.deferred = Some(self.decode_error(
                            self.samples.len() - 1,
                            format!(
                                "{missing} of {} samples produced no picture (damaged stream)",
                                self.samples.len()
                            ),
                        ));
                    }
                }
            }
        }
    }
}
