//! Network video streams as live frames: RTP/H.264 over UDP (the depacketizer
//! in [`crate::rtp`]) and RTSP (the `retina` client, RTP over the RTSP TCP
//! connection or over UDP), decoded by OpenH264 and handed to the monitor
//! through the keep-latest [`LatestSlot`].
//!
//! Every access unit is decoded (H.264 pictures depend on the ones before);
//! the keep-latest policy drops *decoded* frames the monitor had no time for.
//! A frame's arrival time (the latency reference) is when its last packet
//! arrived, so the reported latency includes decoding.
//!
//! The source ends when no picture was decoded for
//! [`StreamOptions::timeout_s`] (a dead camera, or packets that are not
//! H.264); the note it ends with says which, with the counts.

use std::collections::BTreeMap;
use std::net::{Ipv4Addr, SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::Path;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use image::RgbImage;
use openh264::decoder::{DecodeOptions, Decoder, DecoderConfig, Flush};
use openh264::formats::YUVSource;
use openh264::OpenH264API;

use crate::conn::Clock;
use crate::frames::{Frame, LatestSlot, Pace};
use crate::rtp::{parse_rtp, DepacketStats, H264Depacketizer};
use crate::LinkError;

/// Where a stream comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StreamSource {
    /// RTP/H.264 datagrams sent to a local port (unicast, or a multicast group joined).
    Rtp {
        /// The local address to bind.
        bind: SocketAddr,
        /// A multicast group to join.
        multicast: Option<Ipv4Addr>,
        /// The payload type, if known (None: the first dynamic type seen).
        payload_type: Option<u8>,
        /// SPS and PPS from the SDP, if given there.
        parameter_sets: Option<(Vec<u8>, Vec<u8>)>,
        /// The text given, for messages.
        spec: String,
    },
    /// An RTSP server (a camera, a video server, MediaMTX …).
    Rtsp {
        /// The URL, `rtsp://[user:password@]host[:port]/path`.
        url: String,
        /// RTP over the RTSP TCP connection (interleaved) rather than UDP.
        tcp: bool,
    },
}

impl StreamSource {
    /// The stream as given, for messages (without a password).
    pub fn describe(&self) -> String {
        match self {
            StreamSource::Rtp { spec, .. } => spec.clone(),
            StreamSource::Rtsp { url, .. } => match url::Url::parse(url) {
                Ok(mut u) if u.password().is_some() => {
                    let _ = u.set_password(Some("***"));
                    u.to_string()
                }
                _ => url.clone(),
            },
        }
    }
}

fn bad_spec(spec: &str, message: impl Into<String>) -> LinkError {
    LinkError::Connect {
        address: spec.to_string(),
        message: message.into(),
    }
}

/// Parses `--stream`: `rtp://HOST:PORT` (also `udp://`; HOST `0.0.0.0` or `@`
/// listens on every interface, a multicast HOST is joined), `rtsp://…`, or the
/// path of an `.sdp` file describing an RTP/H.264 stream (as `ffmpeg -sdp_file`
/// or a camera writes it). `rtsp_tcp` picks the RTSP transport.
pub fn parse_stream(spec: &str, rtsp_tcp: bool) -> Result<StreamSource, LinkError> {
    let lower = spec.to_ascii_lowercase();
    if lower.starts_with("rtsp://") {
        let u = url::Url::parse(spec).map_err(|e| bad_spec(spec, format!("bad URL: {e}")))?;
        if u.host_str().is_none_or(str::is_empty) {
            return Err(bad_spec(spec, "the URL has no host"));
        }
        return Ok(StreamSource::Rtsp {
            url: spec.to_string(),
            tcp: rtsp_tcp,
        });
    }
    if lower.starts_with("rtsps://") {
        return Err(bad_spec(spec, "RTSP over TLS (rtsps://) is not supported"));
    }
    if let Some(rest) = lower
        .strip_prefix("rtp://")
        .or_else(|| lower.strip_prefix("udp://"))
    {
        let rest = rest.split(['?', '/']).next().unwrap_or("");
        let (host, port) = rest
            .rsplit_once(':')
            .ok_or_else(|| bad_spec(spec, "expected rtp://HOST:PORT, e.g. rtp://0.0.0.0:5004"))?;
        let port: u16 = port
            .parse()
            .map_err(|_| bad_spec(spec, format!("bad port {port:?}")))?;
        let host = match host {
            "" | "@" => "0.0.0.0",
            h => h.trim_start_matches('@'),
        };
        return rtp_source(spec, host, port, None, None);
    }
    if lower.ends_with(".sdp") {
        return read_sdp(Path::new(spec));
    }
    Err(bad_spec(
        spec,
        "expected rtsp://…, rtp://HOST:PORT, udp://HOST:PORT or a .sdp file",
    ))
}

fn rtp_source(
    spec: &str,
    host: &str,
    port: u16,
    payload_type: Option<u8>,
    parameter_sets: Option<(Vec<u8>, Vec<u8>)>,
) -> Result<StreamSource, LinkError> {
    let addr: SocketAddr = (host, port)
        .to_socket_addrs()
        .map_err(|e| bad_spec(spec, format!("{host}: {e}")))?
        .next()
        .ok_or_else(|| bad_spec(spec, format!("{host}: no address")))?;
    let (bind, multicast) = match addr {
        SocketAddr::V4(a) if a.ip().is_multicast() => (
            SocketAddr::from((Ipv4Addr::UNSPECIFIED, port)),
            Some(*a.ip()),
        ),
        a => (a, None),
    };
    Ok(StreamSource::Rtp {
        bind,
        multicast,
        payload_type,
        parameter_sets,
        spec: spec.to_string(),
    })
}

/// Standard base64 (RFC 4648, padding optional), for `sprop-parameter-sets`.
fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.trim_end_matches('=').bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Reads an SDP file describing an RTP/H.264 stream: the connection address
/// (`c=`), the video port and payload type (`m=video`), and the parameter sets
/// (`a=fmtp:… sprop-parameter-sets=`).
pub fn read_sdp(path: &Path) -> Result<StreamSource, LinkError> {
    let text = std::fs::read_to_string(path).map_err(|e| LinkError::Io {
        what: path.display().to_string(),
        source: e,
    })?;
    let spec = path.display().to_string();
    parse_sdp(&text, &spec)
}

fn parse_sdp(text: &str, spec: &str) -> Result<StreamSource, LinkError> {
    let fmt = |line: usize, m: String| LinkError::Format {
        path: spec.to_string(),
        message: format!("line {line}: {m}"),
    };
    let mut host = "0.0.0.0".to_string();
    let mut video: Option<(u16, u8)> = None;
    let mut in_video = false;
    let mut encoding: Option<String> = None;
    let mut sprop: Option<(Vec<u8>, Vec<u8>)> = None;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        let n = i + 1;
        if let Some(c) = line.strip_prefix("c=") {
            // c=IN IP4 239.1.1.1/32 (session or video level)
            if video.is_none() || in_video {
                if let Some(addr) = c.split_whitespace().nth(2) {
                    host = addr.split('/').next().unwrap_or(addr).to_string();
                }
            }
        } else if let Some(m) = line.strip_prefix("m=") {
            let f: Vec<&str> = m.split_whitespace().collect();
            in_video = f.first() == Some(&"video") && video.is_none();
            if in_video {
                let port = f
                    .get(1)
                    .and_then(|p| p.split('/').next())
                    .and_then(|p| p.parse().ok())
                    .ok_or_else(|| fmt(n, format!("bad port in {line:?}")))?;
                let pt = f
                    .get(3)
                    .and_then(|p| p.parse().ok())
                    .ok_or_else(|| fmt(n, format!("no payload type in {line:?}")))?;
                video = Some((port, pt));
            }
        } else if in_video {
            let pt = video.map_or(0, |v| v.1);
            if let Some(r) = line.strip_prefix(&format!("a=rtpmap:{pt} ")) {
                encoding = Some(r.split('/').next().unwrap_or("").to_ascii_uppercase());
            } else if let Some(p) = line.strip_prefix(&format!("a=fmtp:{pt} ")) {
                for kv in p.split(';') {
                    if let Some(v) = kv.trim().strip_prefix("sprop-parameter-sets=") {
                        let sets: Vec<Vec<u8>> = v
                            .split(',')
                            .map(|b| {
                                base64_decode(b).ok_or_else(|| {
                                    fmt(n, format!("sprop-parameter-sets: bad base64 {b:?}"))
                                })
                            })
                            .collect::<Result<_, _>>()?;
                        let find = |t: u8| {
                            sets.iter()
                                .find(|s| s.first().map(|b| b & 0x1F) == Some(t))
                                .cloned()
                        };
                        if let (Some(s), Some(p)) = (find(7), find(8)) {
                            sprop = Some((s, p));
                        }
                    }
                }
            }
        }
    }
    let Some((port, pt)) = video else {
        return Err(LinkError::Format {
            path: spec.to_string(),
            message: "no m=video line".into(),
        });
    };
    match encoding.as_deref() {
        Some("H264") => {}
        Some(e) => {
            return Err(LinkError::Format {
                path: spec.to_string(),
                message: format!("the video is {e}, only H264 is supported"),
            })
        }
        None if pt >= 96 => {
            return Err(LinkError::Format {
                path: spec.to_string(),
                message: format!("no a=rtpmap for payload type {pt}"),
            })
        }
        None => {}
    }
    rtp_source(spec, &host, port, Some(pt), sprop)
}

/// How a stream source behaves.
#[derive(Debug, Clone, Copy)]
pub struct StreamOptions {
    /// End the source when no picture was decoded for this long, seconds (0: never).
    pub timeout_s: f64,
    /// Pictures of another size are handed on as failed frames.
    pub expected_size: Option<(u32, u32)>,
}

/// What a stream source saw.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct StreamStats {
    /// Datagrams (or RTSP frames) received.
    pub received: u64,
    /// Datagrams that were not RTP packets.
    pub not_rtp: u64,
    /// The depacketizer's counters (RTP over UDP).
    pub rtp: DepacketStats,
    /// Access units given to the decoder.
    pub access_units: u64,
    /// Pictures decoded.
    pub pictures: u64,
    /// Access units the decoder rejected.
    pub decode_errors: u64,
    /// Pictures of the wrong size.
    pub wrong_size: u64,
    /// Packets lost before a frame, as the RTSP client reports them.
    pub rtsp_lost: u64,
}

impl StreamStats {
    fn why_nothing(&self) -> String {
        if self.received == 0 {
            return "nothing received".into();
        }
        let r = &self.rtp;
        format!(
            "{} received, {} not RTP, {} RTP packets accepted ({} lost, {} of another payload type, {} of another source, {} malformed H.264 payloads, {} unsupported), {} access units, {} decode errors, {} pictures of the wrong size",
            self.received,
            self.not_rtp,
            r.packets,
            r.lost,
            r.other_payload_type,
            r.other_ssrc,
            r.bad_payloads,
            r.unsupported,
            self.access_units,
            self.decode_errors,
            self.wrong_size
        )
    }
}

/// OpenH264 on Annex B access units, pictures out in presentation order.
pub struct H264Decoder {
    dec: Decoder,
    /// Presentation times of access units fed and not yet output (a multiset).
    pending: BTreeMap<i64, u32>,
}

impl std::fmt::Debug for H264Decoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("H264Decoder")
            .field("pending", &self.pending.len())
            .finish()
    }
}

/// Pictures waiting in the decoder at most (more means the times got out of step).
const MAX_PENDING: usize = 32;

fn to_rgb(yuv: &openh264::decoder::DecodedYUV<'_>) -> Option<RgbImage> {
    let (w, h) = yuv.dimensions();
    if w == 0 || h == 0 {
        return None;
    }
    let mut buf = vec![0u8; w * h * 3];
    yuv.write_rgb8(&mut buf);
    RgbImage::from_raw(u32::try_from(w).ok()?, u32::try_from(h).ok()?, buf)
}

impl H264Decoder {
    /// A decoder (OpenH264, built from source).
    pub fn new() -> Result<Self, String> {
        let cfg = DecoderConfig::new().flush_after_decode(Flush::NoFlush);
        let dec = Decoder::with_api_config(OpenH264API::from_source(), cfg)
            .map_err(|e| format!("cannot start the H.264 decoder: {e}"))?;
        Ok(Self {
            dec,
            pending: BTreeMap::new(),
        })
    }

    fn pop_time(&mut self) -> Option<i64> {
        let (&t, n) = self.pending.iter_mut().next()?;
        *n -= 1;
        if *n == 0 {
            self.pending.remove(&t);
        }
        Some(t)
    }

    /// Decodes one access unit with presentation time `pts` (any unit); returns
    /// the picture the decoder gave out, if any, with its presentation time.
    pub fn decode(&mut self, annex_b: &[u8], pts: i64) -> Result<Option<(i64, RgbImage)>, String> {
        *self.pending.entry(pts).or_insert(0) += 1;
        while self.pending.values().map(|&n| n as usize).sum::<usize>() > MAX_PENDING {
            self.pop_time();
        }
        let opts = DecodeOptions::new().flush_after_decode(Flush::NoFlush);
        let picture = match self.dec.decode_with_options(annex_b, opts) {
            Ok(Some(yuv)) => to_rgb(&yuv).ok_or("the decoder returned a picture of size 0")?,
            Ok(None) => return Ok(None),
            Err(e) => {
                if let Some(n) = self.pending.get_mut(&pts) {
                    *n -= 1;
                    if *n == 0 {
                        self.pending.remove(&pts);
                    }
                }
                return Err(e.to_string());
            }
        };
        let t = self.pop_time().unwrap_or(pts);
        Ok(Some((t, picture)))
    }

    /// The pictures still in the decoder, at the end of the stream.
    pub fn flush(&mut self) -> Vec<(i64, RgbImage)> {
        let pictures: Vec<Option<RgbImage>> = match self.dec.flush_remaining() {
            Ok(v) => v.iter().map(to_rgb).collect(),
            Err(_) => Vec::new(),
        };
        let mut out = Vec::new();
        for p in pictures.into_iter().flatten() {
            let t = self.pop_time().unwrap_or(0);
            out.push((t, p));
        }
        out
    }
}

/// Decoded pictures into the slot: numbering, times, size check, pacing.
struct Delivery {
    clock: Clock,
    slot: Arc<LatestSlot>,
    pace: Pace,
    expected_size: Option<(u32, u32)>,
    decoder: H264Decoder,
    index: u64,
    stats: Arc<Mutex<StreamStats>>,
    last_picture_s: f64,
    /// Arrival times of access units still in the decoder, by presentation time.
    arrivals: BTreeMap<i64, f64>,
}

impl Delivery {
    fn stats(&self) -> std::sync::MutexGuard<'_, StreamStats> {
        self.stats.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Hands on a picture; its arrival time is that of its access unit (a
    /// picture held for reordering counts the wait as latency).
    fn put(&mut self, pts_us: i64, image: RgbImage) {
        let arrival_s = self
            .arrivals
            .remove(&pts_us)
            .unwrap_or_else(|| self.clock.now_s());
        // Forget arrivals the decoder will never output.
        while self.arrivals.len() > MAX_PENDING {
            self.arrivals.pop_first();
        }
        let (image, note) = match self.expected_size {
            Some((w, h)) if image.dimensions() != (w, h) => {
                self.stats().wrong_size += 1;
                (
                    None,
                    Some(format!(
                        "stream picture is {}x{} but camera.json says {w}x{h}",
                        image.width(),
                        image.height()
                    )),
                )
            }
            _ => {
                self.stats().pictures += 1;
                self.last_picture_s = self.clock.now_s();
                (Some(image), None)
            }
        };
        let f = Frame {
            index: self.index,
            time_s: arrival_s,
            source_time_s: pts_us as f64 * 1e-6,
            image,
            note,
        };
        self.index += 1;
        match self.pace {
            Pace::RealTime => self.slot.put(f),
            Pace::Replay => self.slot.put_waiting(f, Duration::from_secs(3600)),
        }
    }

    /// One access unit, with its presentation time in µs and its arrival time.
    fn access_unit(&mut self, annex_b: &[u8], pts_us: i64, arrival_s: f64) {
        self.stats().access_units += 1;
        self.arrivals.insert(pts_us, arrival_s);
        match self.decoder.decode(annex_b, pts_us) {
            Ok(Some((t, img))) => self.put(t, img),
            Ok(None) => {}
            Err(e) => {
                self.arrivals.remove(&pts_us);
                let n = {
                    let mut s = self.stats();
                    s.decode_errors += 1;
                    s.decode_errors
                };
                // Handed on as a failed frame, so the monitor and the log see it.
                let f = Frame {
                    index: self.index,
                    time_s: arrival_s,
                    source_time_s: pts_us as f64 * 1e-6,
                    image: None,
                    note: Some(format!("H.264 decode error ({n} so far): {e}")),
                };
                self.index += 1;
                self.slot.put(f);
            }
        }
    }

    fn finish(&mut self) {
        for (t, img) in self.decoder.flush() {
            self.put(t, img);
        }
    }
}

/// Starts receiving `source`; frames go to `slot`, the counters to the returned stats.
/// Binding a UDP port happens here (an error is returned at once); an RTSP
/// connection is made by the thread, and its failure ends the source with a note.
pub fn spawn_stream(
    source: &StreamSource,
    clock: Clock,
    slot: Arc<LatestSlot>,
    pace: Pace,
    opts: StreamOptions,
) -> Result<(JoinHandle<()>, Arc<Mutex<StreamStats>>), LinkError> {
    let stats = Arc::new(Mutex::new(StreamStats::default()));
    let decoder = H264Decoder::new().map_err(|m| bad_spec(&source.describe(), m))?;
    let mut d = Delivery {
        clock,
        slot,
        pace,
        expected_size: opts.expected_size,
        decoder,
        index: 0,
        stats: Arc::clone(&stats),
        last_picture_s: clock.now_s(),
        arrivals: BTreeMap::new(),
    };
    let handle = match source.clone() {
        StreamSource::Rtp {
            bind,
            multicast,
            payload_type,
            parameter_sets,
            spec,
        } => {
            let sock =
                UdpSocket::bind(bind).map_err(|e| bad_spec(&spec, format!("bind {bind}: {e}")))?;
            if let Some(group) = multicast {
                sock.join_multicast_v4(&group, &Ipv4Addr::UNSPECIFIED)
                    .map_err(|e| bad_spec(&spec, format!("join {group}: {e}")))?;
            }
            // A larger receive buffer rides out a busy moment without losing packets.
            let _ = socket2::SockRef::from(&sock).set_recv_buffer_size(4 << 20);
            sock.set_read_timeout(Some(Duration::from_millis(100)))
                .map_err(|e| bad_spec(&spec, e.to_string()))?;
            let mut dep = H264Depacketizer::new(payload_type);
            if let Some((s, p)) = parameter_sets {
                dep.set_parameter_sets(s, p);
            }
            std::thread::spawn(move || {
                let note = rtp_loop(&sock, &mut dep, &mut d, opts.timeout_s, &spec);
                d.finish();
                d.slot.close(Some(note));
            })
        }
        StreamSource::Rtsp { url, tcp } => std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build();
            let note = match rt {
                Ok(rt) => match rt.block_on(rtsp_session(&url, tcp, &mut d, opts.timeout_s)) {
                    Ok(n) | Err(n) => n,
                },
                Err(e) => format!("cannot start the RTSP client: {e}"),
            };
            d.finish();
            d.slot.close(Some(note));
        }),
    };
    Ok((handle, stats))
}

/// Receives until the stream stops giving pictures; returns why it ended.
fn rtp_loop(
    sock: &UdpSocket,
    dep: &mut H264Depacketizer,
    d: &mut Delivery,
    timeout_s: f64,
    spec: &str,
) -> String {
    let mut buf = vec![0u8; 65536];
    let mut first_ts: Option<(u32, i64)> = None;
    loop {
        match sock.recv_from(&mut buf) {
            Ok((n, _from)) => {
                let t = d.clock.now_s();
                let pkt = parse_rtp(&buf[..n]);
                {
                    let mut s = d.stats();
                    s.received += 1;
                    if pkt.is_err() {
                        s.not_rtp += 1;
                    }
                }
                if let Ok(p) = pkt {
                    dep.push(&p);
                    d.stats().rtp = dep.stats();
                    while let Some(au) = dep.pop() {
                        // RTP time (90 kHz) unwrapped, relative to the first picture, in µs.
                        let ext = match first_ts {
                            None => {
                                first_ts = Some((au.timestamp, 0));
                                0
                            }
                            Some((last, ext)) => {
                                let e = ext + i64::from(au.timestamp.wrapping_sub(last) as i32);
                                first_ts = Some((au.timestamp, e));
                                e
                            }
                        };
                        d.access_unit(&au.annex_b, ext * 100 / 9, t);
                    }
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(e) => return format!("{spec}: receive failed: {e}"),
        }
        let idle = d.clock.now_s() - d.last_picture_s;
        if timeout_s > 0.0 && idle > timeout_s {
            dep.flush();
            d.finish();
            let s = d.stats().clone();
            return if s.pictures == 0 {
                format!(
                    "{spec}: no H.264 picture in {timeout_s:.1} s: {}",
                    s.why_nothing()
                )
            } else {
                format!(
                    "{spec}: no picture for {timeout_s:.1} s (stream stopped?) after {} pictures: {}",
                    s.pictures,
                    s.why_nothing()
                )
            };
        }
    }
}

async fn rtsp_session(
    url_s: &str,
    tcp: bool,
    d: &mut Delivery,
    timeout_s: f64,
) -> Result<String, String> {
    use futures::StreamExt;
    use retina::client::{
        Credentials, PlayOptions, Session, SessionOptions, SetupOptions, TcpTransportOptions,
        Transport, UdpTransportOptions,
    };
    use retina::codec::{CodecItem, FrameFormat};

    let shown = StreamSource::Rtsp {
        url: url_s.to_string(),
        tcp,
    }
    .describe();
    let mut url = url::Url::parse(url_s).map_err(|e| format!("{shown}: bad URL: {e}"))?;
    let creds = if url.username().is_empty() {
        None
    } else {
        let c = Credentials {
            username: url.username().to_string(),
            password: url.password().unwrap_or("").to_string(),
        };
        let _ = url.set_username("");
        let _ = url.set_password(None);
        Some(c)
    };
    let limit = Duration::from_secs_f64(if timeout_s > 0.0 { timeout_s } else { 3600.0 });
    let err = |what: &str, e: &dyn std::fmt::Display| format!("{shown}: {what}: {e}");
    let setup = async {
        let mut session = Session::describe(
            url,
            SessionOptions::default()
                .creds(creds)
                .user_agent("glidepath".to_string()),
        )
        .await
        .map_err(|e| err("DESCRIBE", &e))?;
        let i = session
            .streams()
            .iter()
            .position(|s| s.media() == "video" && s.encoding_name().eq_ignore_ascii_case("h264"))
            .ok_or_else(|| {
                let have: Vec<String> = session
                    .streams()
                    .iter()
                    .map(|s| format!("{}/{}", s.media(), s.encoding_name()))
                    .collect();
                format!("{shown}: no H.264 video stream (the server offers {have:?})")
            })?;
        let transport = if tcp {
            Transport::Tcp(TcpTransportOptions::default())
        } else {
            Transport::Udp(UdpTransportOptions::default())
        };
        session
            .setup(
                i,
                SetupOptions::default()
                    .transport(transport)
                    .frame_format(FrameFormat::SIMPLE),
            )
            .await
            .map_err(|e| err("SETUP", &e))?;
        let playing = session
            .play(PlayOptions::default())
            .await
            .map_err(|e| err("PLAY", &e))?;
        playing.demuxed().map_err(|e| err("demuxing", &e))
    };
    let mut demuxed = match tokio::time::timeout(limit, setup).await {
        Ok(r) => r?,
        Err(_) => {
            return Err(format!(
                "{shown}: no answer to DESCRIBE/SETUP/PLAY within {timeout_s:.1} s"
            ))
        }
    };
    loop {
        let next = tokio::time::timeout(limit, demuxed.next()).await;
        let item = match next {
            Err(_) => {
                let s = d.stats().clone();
                return Err(format!(
                    "{shown}: no frame for {timeout_s:.1} s after {} pictures",
                    s.pictures
                ));
            }
            Ok(None) => {
                d.finish();
                let s = d.stats().clone();
                return Ok(format!(
                    "{shown}: the server ended the stream after {} pictures",
                    s.pictures
                ));
            }
            Ok(Some(Err(e))) => return Err(err("stream", &e)),
            Ok(Some(Ok(item))) => item,
        };
        if let CodecItem::VideoFrame(f) = item {
            let t = d.clock.now_s();
            {
                let mut s = d.stats();
                s.received += 1;
                s.rtsp_lost += u64::from(f.loss());
            }
            let pts_us = (f.timestamp().elapsed_secs() * 1e6).round() as i64;
            d.access_unit(f.data(), pts_us, t);
            if timeout_s > 0.0 && t - d.last_picture_s > timeout_s {
                let s = d.stats().clone();
                return Err(format!(
                    "{shown}: frames arrive but none decoded in {timeout_s:.1} s: {} access units, {} decode errors, {} of the wrong size",
                    s.access_units, s.decode_errors, s.wrong_size
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_specs() {
        match parse_stream("rtp://0.0.0.0:5004", true).unwrap() {
            StreamSource::Rtp {
                bind, multicast, ..
            } => {
                assert_eq!(bind, "0.0.0.0:5004".parse().unwrap());
                assert_eq!(multicast, None);
            }
            s => panic!("{s:?}"),
        }
        match parse_stream("udp://@239.1.2.3:5600", true).unwrap() {
            StreamSource::Rtp {
                bind, multicast, ..
            } => {
                assert_eq!(bind, "0.0.0.0:5600".parse().unwrap());
                assert_eq!(multicast, Some(Ipv4Addr::new(239, 1, 2, 3)));
            }
            s => panic!("{s:?}"),
        }
        let r = parse_stream("rtsp://admin:secret@192.0.2.7:554/stream1", false).unwrap();
        assert!(matches!(&r, StreamSource::Rtsp { tcp: false, .. }));
        assert!(!r.describe().contains("secret"), "{}", r.describe());
        for bad in [
            "rtp://0.0.0.0",
            "rtp://0.0.0.0:99999",
            "http://x/y",
            "rtsps://cam/1",
            "rtsp://",
        ] {
            let e = parse_stream(bad, true).unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn sdp_gives_port_payload_type_and_parameter_sets() {
        let sdp = "v=0\r\no=- 0 0 IN IP4 127.0.0.1\r\ns=No Name\r\nc=IN IP4 127.0.0.1\r\nt=0 0\r\n\
                   a=tool:libavformat\r\nm=video 5006 RTP/AVP 96\r\na=rtpmap:96 H264/90000\r\n\
                   a=fmtp:96 packetization-mode=1; sprop-parameter-sets=Z0LAHtoC,aM48gA==; profile-level-id=42C01E\r\n";
        match parse_sdp(sdp, "x.sdp").unwrap() {
            StreamSource::Rtp {
                bind,
                payload_type,
                parameter_sets,
                ..
            } => {
                assert_eq!(bind, "127.0.0.1:5006".parse().unwrap());
                assert_eq!(payload_type, Some(96));
                let (s, p) = parameter_sets.unwrap();
                assert_eq!(s, [0x67, 0x42, 0xC0, 0x1E, 0xDA, 0x02]);
                assert_eq!(p, [0x68, 0xCE, 0x3C, 0x80]);
            }
            s => panic!("{s:?}"),
        }
        let e = parse_sdp("v=0\nm=audio 5000 RTP/AVP 0\n", "a.sdp").unwrap_err();
        assert!(e.to_string().contains("no m=video"), "{e}");
        let e = parse_sdp(
            "v=0\nm=video 5000 RTP/AVP 96\na=rtpmap:96 H265/90000\n",
            "b.sdp",
        )
        .unwrap_err();
        assert!(e.to_string().contains("H265"), "{e}");
        assert_eq!(base64_decode("TWFu").unwrap(), b"Man");
        assert_eq!(base64_decode("TWE=").unwrap(), b"Ma");
        assert!(base64_decode("T!").is_none());
    }

    #[test]
    fn garbage_is_not_a_picture() {
        let mut d = H264Decoder::new().unwrap();
        for k in 0..50i64 {
            let junk: Vec<u8> = (0..200u32)
                .map(|i| ((i as i64 * 31 + k * 17) % 256) as u8)
                .collect();
            let mut au = vec![0, 0, 0, 1, 0x65];
            au.extend_from_slice(&junk);
            if let Ok(Some((_, img))) = d.decode(&au, k) {
                panic!(
                    "garbage decoded to a {}x{} picture",
                    img.width(),
                    img.height()
                );
            }
        }
        assert!(d.flush().is_empty());
    }
}
