//! Annotated video over RTP: H.264 (OpenH264) in RTP packets (RFC 3550,
//! payload format RFC 6184 in non-interleaved mode) sent over UDP, as
//! QGroundControl (UDP 5600) and other players receive it.
//!
//! - [`RtpPacketizer`]: a NAL unit that fits in the packet goes alone (single
//!   NAL unit packet); a larger one is cut into FU-A fragments. Every packet
//!   of a picture has the picture's 90 kHz timestamp; the marker bit is set on
//!   the last packet of the picture.
//! - [`RtpSender`]: encodes frames, puts the SPS and PPS in front of every IDR
//!   picture (a player that joins late starts at the next one), sends the
//!   packets, and writes an SDP file for players that need one (`ffplay`,
//!   VLC, GStreamer). At the end it sends an RTCP BYE to the next port.

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};

use image::RgbImage;
use openh264::encoder::Encoder;

use crate::writer::{encode_nals, new_encoder};
use crate::{VideoError, WriterOptions};

/// The largest RTP packet sent (header included), bytes: below the MTU of
/// common links and tunnels with room for IP and UDP headers.
pub const DEFAULT_MAX_PACKET: usize = 1200;

/// The dynamic RTP payload type used for H.264.
pub const PAYLOAD_TYPE: u8 = 96;

/// The RTP clock of video, ticks per second.
const CLOCK_HZ: f64 = 90_000.0;

/// RTP fixed header size, bytes.
const HEADER: usize = 12;

/// Splits H.264 pictures into RTP packets (RFC 6184, packetization mode 1).
#[derive(Debug, Clone)]
pub struct RtpPacketizer {
    payload_type: u8,
    ssrc: u32,
    sequence: u16,
    max_packet: usize,
}

impl RtpPacketizer {
    /// Packets of at most `max_packet` bytes (at least 64), starting at
    /// sequence number `first_sequence`.
    pub fn new(
        payload_type: u8,
        ssrc: u32,
        first_sequence: u16,
        max_packet: usize,
    ) -> Result<RtpPacketizer, VideoError> {
        if payload_type > 127 {
            return Err(VideoError::InvalidArgument(format!(
                "RTP payload type {payload_type} is above 127"
            )));
        }
        if !(64..=65_507).contains(&max_packet) {
            return Err(VideoError::InvalidArgument(format!(
                "RTP packet size {max_packet} must be 64 to 65507 bytes"
            )));
        }
        Ok(RtpPacketizer {
            payload_type,
            ssrc,
            sequence: first_sequence,
            max_packet,
        })
    }

    /// The synchronisation source.
    pub fn ssrc(&self) -> u32 {
        self.ssrc
    }

    /// The sequence number the next packet gets.
    pub fn next_sequence(&self) -> u16 {
        self.sequence
    }

    fn packet(&mut self, marker: bool, timestamp: u32, payload: &[&[u8]]) -> Vec<u8> {
        let len: usize = payload.iter().map(|p| p.len()).sum();
        let mut p = Vec::with_capacity(HEADER + len);
        p.push(0x80); // version 2, no padding, no extension, no CSRC
        p.push(self.payload_type | if marker { 0x80 } else { 0 });
        p.extend_from_slice(&self.sequence.to_be_bytes());
        p.extend_from_slice(&timestamp.to_be_bytes());
        p.extend_from_slice(&self.ssrc.to_be_bytes());
        for part in payload {
            p.extend_from_slice(part);
        }
        self.sequence = self.sequence.wrapping_add(1);
        p
    }

    /// The packets of one picture (its NAL units without start codes, empty
    /// ones skipped) at RTP time `timestamp`; the last has the marker bit.
    pub fn packetize(&mut self, nals: &[Vec<u8>], timestamp: u32) -> Vec<Vec<u8>> {
        let max_payload = self.max_packet - HEADER;
        let nals: Vec<&Vec<u8>> = nals.iter().filter(|n| !n.is_empty()).collect();
        let mut out = Vec::new();
        for (k, nal) in nals.iter().enumerate() {
            let last_nal = k + 1 == nals.len();
            if nal.len() <= max_payload {
                out.push(self.packet(last_nal, timestamp, &[nal]));
                continue;
            }
            // FU-A: the indicator keeps F and NRI with type 28; the FU header
            // has S (first), E (last) and the NAL unit's type.
            let indicator = (nal[0] & 0xE0) | 28;
            let kind = nal[0] & 0x1F;
            let chunks: Vec<&[u8]> = nal[1..].chunks(max_payload - 2).collect();
            for (i, chunk) in chunks.iter().enumerate() {
                let first = i == 0;
                let last = i + 1 == chunks.len();
                let header = kind | if first { 0x80 } else { 0 } | if last { 0x40 } else { 0 };
                out.push(self.packet(last && last_nal, timestamp, &[&[indicator, header], chunk]));
            }
        }
        out
    }
}

/// The UDP destination of `rtp://HOST:PORT` (a name is resolved; IPv6 as
/// `rtp://[::1]:5600`).
pub fn parse_rtp_url(url: &str) -> Result<SocketAddr, VideoError> {
    let bad = |m: &str| {
        VideoError::InvalidArgument(format!(
            "{url}: {m}; expected rtp://HOST:PORT, e.g. rtp://127.0.0.1:5600"
        ))
    };
    let rest = match url.split_once("://") {
        Some((scheme, rest)) if scheme.eq_ignore_ascii_case("rtp") => rest,
        _ => return Err(bad("not an rtp:// address")),
    };
    let rest = rest.trim_end_matches('/');
    if rest.contains(['/', '?', '@']) {
        return Err(bad("only HOST:PORT may follow rtp://"));
    }
    let (host, port) = rest.rsplit_once(':').ok_or_else(|| bad("no port"))?;
    let port: u16 = port
        .parse()
        .map_err(|_| bad(&format!("bad port {port:?}")))?;
    if port == 0 {
        return Err(bad("port 0 is not a destination"));
    }
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        return Err(bad("no host"));
    }
    let addr = (host, port)
        .to_socket_addrs()
        .map_err(|e| bad(&format!("cannot resolve {host}: {e}")))?
        .next()
        .ok_or_else(|| bad(&format!("{host} has no address")))?;
    if addr.ip().is_unspecified() {
        return Err(bad(
            "0.0.0.0 and :: are not destinations (give the receiver's address)",
        ));
    }
    Ok(addr)
}

/// Standard base64 with padding (RFC 4648), for `sprop-parameter-sets`.
fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(char::from(A[(n >> (18 - 6 * k)) as usize & 63]));
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The SDP (RFC 8866) describing the stream sent to `dest`: one H.264 video
/// at payload type [`PAYLOAD_TYPE`], packetization mode 1, with the profile
/// and parameter sets when known.
pub fn sdp_text(dest: SocketAddr, fps: f64, parameter_sets: Option<(&[u8], &[u8])>) -> String {
    let (family, ip) = match dest {
        SocketAddr::V4(a) => ("IP4", a.ip().to_string()),
        SocketAddr::V6(a) => ("IP6", a.ip().to_string()),
    };
    // A rate measured from timestamps (9.999999999999996): two decimals, no
    // trailing zeros (10, 29.97).
    let fps = format!("{:.2}", fps)
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string();
    let mut fmtp = "packetization-mode=1".to_string();
    if let Some((sps, pps)) = parameter_sets {
        if sps.len() >= 4 {
            fmtp.push_str(&format!(
                ";profile-level-id={:02X}{:02X}{:02X}",
                sps[1], sps[2], sps[3]
            ));
        }
        fmtp.push_str(&format!(
            ";sprop-parameter-sets={},{}",
            base64(sps),
            base64(pps)
        ));
    }
    format!(
        "v=0\r\no=- 0 0 IN {family} {ip}\r\ns=glidepath annotated video\r\nc=IN {family} {ip}\r\n\
         t=0 0\r\nm=video {port} RTP/AVP {pt}\r\na=rtpmap:{pt} H264/90000\r\n\
         a=fmtp:{pt} {fmtp}\r\na=framerate:{fps}\r\na=sendonly\r\n",
        port = dest.port(),
        pt = PAYLOAD_TYPE,
    )
}

/// What an [`RtpSender`] sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RtpStats {
    /// Pictures encoded and sent.
    pub frames: u64,
    /// Packets sent.
    pub packets: u64,
    /// Bytes of RTP packets sent.
    pub bytes: u64,
    /// Packets the network refused (counted, not fatal: a receiver may come
    /// and go; see [`RtpSender::last_send_error`]).
    pub send_errors: u64,
}

/// Encodes annotated frames as H.264 and sends them as RTP over UDP.
pub struct RtpSender {
    url: String,
    dest: SocketAddr,
    socket: UdpSocket,
    packetizer: RtpPacketizer,
    encoder: Encoder,
    width: u32,
    height: u32,
    fps: f64,
    sps: Option<Vec<u8>>,
    pps: Option<Vec<u8>>,
    sdp: Option<PathBuf>,
    sdp_has_sets: bool,
    ts_base: u32,
    first_time: Option<f64>,
    last_ticks: Option<u64>,
    stats: RtpStats,
    last_error: Option<String>,
}

/// Random-enough start values for the SSRC, sequence and timestamp (RFC 3550
/// asks for random ones, so that streams of two runs differ).
fn seed() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.write_u32(std::process::id());
    h.finish()
}

/// Writes `text` to `path` through a temporary file and a rename (a player
/// never reads half a file).
fn write_whole(path: &Path, text: &str) -> Result<(), VideoError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".partial");
    let tmp = PathBuf::from(tmp);
    let io = |source| VideoError::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, text).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

impl RtpSender {
    /// Sends `width`×`height` frames (even) at nominally `fps` to `url`
    /// (`rtp://HOST:PORT`); with `sdp`, writes the SDP there now and again,
    /// with the parameter sets, after the first picture.
    pub fn create(
        url: &str,
        width: u32,
        height: u32,
        fps: f64,
        sdp: Option<&Path>,
    ) -> Result<RtpSender, VideoError> {
        let dest = parse_rtp_url(url)?;
        if width == 0 || height == 0 || width % 2 != 0 || height % 2 != 0 {
            return Err(VideoError::InvalidArgument(format!(
                "{url}: video size {width}x{height}: width and height must be even and non-zero"
            )));
        }
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(VideoError::InvalidArgument(format!(
                "{url}: frame rate {fps} must be in (0, 1000]"
            )));
        }
        // An IDR picture about every second: a player that joins late waits
        // no longer than that.
        let options = WriterOptions {
            fps,
            keyframe_interval: (fps.round() as u32).max(1),
            ..WriterOptions::default()
        };
        let encoder = new_encoder(&options).map_err(|message| VideoError::Encode {
            path: PathBuf::from(url),
            frame: 0,
            message,
        })?;
        let bind: SocketAddr = if dest.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            ([0u16; 8], 0).into()
        };
        let socket = UdpSocket::bind(bind).map_err(|source| VideoError::Io {
            path: PathBuf::from(url),
            source,
        })?;
        let s = seed();
        let packetizer =
            RtpPacketizer::new(PAYLOAD_TYPE, s as u32, (s >> 32) as u16, DEFAULT_MAX_PACKET)?;
        let sender = RtpSender {
            url: url.to_string(),
            dest,
            socket,
            packetizer,
            encoder,
            width,
            height,
            fps,
            sps: None,
            pps: None,
            sdp: sdp.map(Path::to_path_buf),
            sdp_has_sets: false,
            ts_base: (s >> 48) as u32 ^ (s as u32).rotate_left(7),
            first_time: None,
            last_ticks: None,
            stats: RtpStats::default(),
            last_error: None,
        };
        if let Some(p) = &sender.sdp {
            write_whole(p, &sender.sdp())?;
        }
        Ok(sender)
    }

    /// Where the packets go.
    pub fn destination(&self) -> SocketAddr {
        self.dest
    }

    /// The SDP of this stream (with the parameter sets once a picture was sent).
    pub fn sdp(&self) -> String {
        let sets = match (&self.sps, &self.pps) {
            (Some(s), Some(p)) => Some((s.as_slice(), p.as_slice())),
            _ => None,
        };
        sdp_text(self.dest, self.fps, sets)
    }

    /// What was sent so far.
    pub fn stats(&self) -> RtpStats {
        self.stats
    }

    /// The last error sending a packet, if any.
    pub fn last_send_error(&self) -> Option<&str> {
        self.last_error.as_deref()
    }

    fn send(&mut self, packet: &[u8], to: SocketAddr) {
        match self.socket.send_to(packet, to) {
            Ok(_) => {
                self.stats.packets += 1;
                self.stats.bytes += packet.len() as u64;
            }
            Err(e) => {
                self.stats.send_errors += 1;
                self.last_error = Some(e.to_string());
            }
        }
    }

    /// The RTP time of a frame shown at `time_s`: 90 kHz from the first
    /// frame, always after the previous frame's.
    fn ticks(&mut self, time_s: f64) -> u64 {
        let first = *self.first_time.get_or_insert(time_s);
        let t = if time_s.is_finite() {
            ((time_s - first).max(0.0) * CLOCK_HZ).round() as u64
        } else {
            0
        };
        let t = match self.last_ticks {
            Some(last) if t <= last => last + 1,
            _ => t,
        };
        self.last_ticks = Some(t);
        t
    }

    /// Encodes one frame shown at `time_s` and sends its packets.
    pub fn write(&mut self, image: &RgbImage, time_s: f64) -> Result<(), VideoError> {
        let frame = self.stats.frames;
        if (image.width(), image.height()) != (self.width, self.height) {
            return Err(VideoError::FrameSize {
                path: PathBuf::from(&self.url),
                frame,
                got_w: image.width(),
                got_h: image.height(),
                want_w: self.width,
                want_h: self.height,
            });
        }
        let (mut nals, idr) = encode_nals(&mut self.encoder, image, time_s).map_err(|message| {
            VideoError::Encode {
                path: PathBuf::from(&self.url),
                frame,
                message,
            }
        })?;
        nals.retain(|n| !n.is_empty());
        let has = |t: u8, nals: &[Vec<u8>]| nals.iter().any(|n| n[0] & 0x1F == t);
        for n in &nals {
            match n[0] & 0x1F {
                7 => self.sps = Some(n.clone()),
                8 => self.pps = Some(n.clone()),
                _ => {}
            }
        }
        if idr {
            // SPS and PPS in front of every IDR picture that lacks them.
            let mut front = Vec::new();
            if !has(7, &nals) {
                front.extend(self.sps.clone());
            }
            if !has(8, &nals) {
                front.extend(self.pps.clone());
            }
            nals.splice(0..0, front);
        }
        if nals.is_empty() {
            return Err(VideoError::Encode {
                path: PathBuf::from(&self.url),
                frame,
                message: "the encoder produced no picture data".into(),
            });
        }
        let ts = self.ts_base.wrapping_add(self.ticks(time_s) as u32);
        let packets = self.packetizer.packetize(&nals, ts);
        for p in &packets {
            self.send(p, self.dest);
        }
        self.stats.frames += 1;
        if !self.sdp_has_sets && self.sps.is_some() && self.pps.is_some() {
            self.sdp_has_sets = true;
            if let Some(p) = &self.sdp {
                write_whole(p, &self.sdp())?;
            }
        }
        Ok(())
    }

    /// Ends the stream: an RTCP receiver report without blocks and a BYE go
    /// to the port after the RTP port (players take it as the end).
    pub fn finish(mut self) -> Result<RtpStats, VideoError> {
        let ssrc = self.packetizer.ssrc().to_be_bytes();
        let mut rtcp = vec![0x80, 201, 0, 1];
        rtcp.extend_from_slice(&ssrc);
        rtcp.extend_from_slice(&[0x81, 203, 0, 1]);
        rtcp.extend_from_slice(&ssrc);
        let mut to = self.dest;
        to.set_port(self.dest.port().wrapping_add(1).max(1));
        let before = self.stats.packets;
        self.send(&rtcp, to);
        // The RTCP packet is not media: the counts stay those of RTP.
        if self.stats.packets > before {
            self.stats.packets = before;
            self.stats.bytes -= rtcp.len() as u64;
        }
        Ok(self.stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(p: &[u8]) -> (bool, u16, u32, u32) {
        (
            p[1] & 0x80 != 0,
            u16::from_be_bytes([p[2], p[3]]),
            u32::from_be_bytes([p[4], p[5], p[6], p[7]]),
            u32::from_be_bytes([p[8], p[9], p[10], p[11]]),
        )
    }

    fn nal(kind: u8, len: usize) -> Vec<u8> {
        let mut n = vec![0x60 | kind];
        n.extend((1..len).map(|i| (i * 7 % 251) as u8));
        n
    }

    #[test]
    fn small_nal_units_go_alone_and_the_last_packet_has_the_marker() {
        let mut p = RtpPacketizer::new(96, 0xDEAD_BEEF, 65_534, 200).unwrap();
        let nals = vec![nal(7, 10), nal(8, 4), Vec::new(), nal(5, 188)];
        let out = p.packetize(&nals, 1234);
        assert_eq!(out.len(), 3, "the empty one is skipped");
        for (k, pk) in out.iter().enumerate() {
            let (marker, seq, ts, ssrc) = header(pk);
            assert_eq!(pk[0], 0x80);
            assert_eq!(pk[1] & 0x7F, 96);
            assert_eq!(marker, k == 2);
            assert_eq!(seq, 65_534u16.wrapping_add(k as u16), "wraps after 65535");
            assert_eq!((ts, ssrc), (1234, 0xDEAD_BEEF));
        }
        assert_eq!(&out[0][12..], &nals[0][..]);
        assert_eq!(&out[2][12..], &nals[3][..]);
        assert_eq!(
            out[2].len(),
            200,
            "a NAL unit that just fits is not fragmented"
        );
        assert_eq!(p.next_sequence(), 1);
    }

    #[test]
    fn a_large_nal_unit_is_cut_into_fu_a_fragments_that_rebuild_it() {
        let mut p = RtpPacketizer::new(96, 7, 0, 1200).unwrap();
        let big = nal(5, 5000);
        let out = p.packetize(&[nal(7, 12), big.clone()], 90_000);
        let frags = &out[1..];
        assert!(frags.len() >= 5);
        let mut rebuilt = vec![(frags[0][12] & 0xE0) | (frags[0][13] & 0x1F)];
        for (i, f) in frags.iter().enumerate() {
            assert!(f.len() <= 1200);
            assert_eq!(f[12] & 0x1F, 28, "FU-A");
            assert_eq!(f[12] & 0xE0, big[0] & 0xE0, "F and NRI kept");
            assert_eq!(f[13] & 0x80 != 0, i == 0, "S bit");
            assert_eq!(f[13] & 0x40 != 0, i + 1 == frags.len(), "E bit");
            assert_eq!(header(f).0, i + 1 == frags.len(), "marker on the last");
            rebuilt.extend_from_slice(&f[14..]);
        }
        assert_eq!(rebuilt, big);
        assert!(!header(&out[0]).0);
    }

    #[test]
    fn rtp_addresses_are_checked() {
        assert_eq!(
            parse_rtp_url("rtp://127.0.0.1:5600").unwrap(),
            "127.0.0.1:5600".parse().unwrap()
        );
        assert_eq!(parse_rtp_url("RTP://[::1]:5004/").unwrap().port(), 5004);
        for (bad, why) in [
            ("rtp://127.0.0.1", "no port"),
            ("rtp://127.0.0.1:x", "bad port"),
            ("rtp://:5600", "no host"),
            ("rtp://0.0.0.0:5600", "not destinations"),
            ("rtp://127.0.0.1:0", "port 0"),
            ("udp://127.0.0.1:5600", "not an rtp://"),
            ("rtp://h:1/path", "only HOST:PORT"),
        ] {
            let e = parse_rtp_url(bad).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn base64_and_the_sdp_are_right() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(&[0x67, 0x42, 0xC0, 0x1E, 0xFF]), "Z0LAHv8=");
        let dest: SocketAddr = "127.0.0.1:5600".parse().unwrap();
        let s = sdp_text(dest, 10.0, Some((&[0x67, 0x42, 0xC0, 0x1E], &[0x68, 0xCE])));
        for line in [
            "c=IN IP4 127.0.0.1",
            "m=video 5600 RTP/AVP 96",
            "a=rtpmap:96 H264/90000",
            "a=fmtp:96 packetization-mode=1;profile-level-id=42C01E;sprop-parameter-sets=Z0LAHg==,aM4=",
        ] {
            assert!(s.lines().any(|l| l == line), "{line} not in\n{s}");
        }
        assert!(sdp_text("[::1]:5004".parse().unwrap(), 30.0, None).contains("c=IN IP6 ::1\r\n"));
        // A measured rate is written short.
        let d = "127.0.0.1:5004".parse().unwrap();
        for (fps, text) in [
            (9.999999999999996, "10"),
            (29.97002997, "29.97"),
            (12.5, "12.5"),
        ] {
            assert!(
                sdp_text(d, fps, None).contains(&format!("a=framerate:{text}\r\n")),
                "{fps}"
            );
        }
    }

    #[test]
    fn the_sender_sends_every_picture_with_parameter_sets_on_idr() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(20)))
            .unwrap();
        let url = format!("rtp://{}", rx.local_addr().unwrap());
        let mut tx = RtpSender::create(&url, 64, 48, 10.0, None).unwrap();
        let mut pictures = 0;
        let mut sets_before_idr = 0;
        let mut idrs = 0;
        let mut seen = Vec::new();
        for f in 0..12u32 {
            let im = RgbImage::from_fn(64, 48, |x, y| {
                image::Rgb([(x * 4 + f) as u8, (y * 5) as u8, 90])
            });
            tx.write(&im, f64::from(f) / 10.0).unwrap();
        }
        let stats = tx.stats();
        let mut buf = [0u8; 2048];
        for _ in 0..stats.packets {
            let n = rx.recv(&mut buf).unwrap();
            let p = &buf[..n];
            let kind = p[12] & 0x1F;
            let kind = if kind == 28 { p[13] & 0x1F } else { kind };
            seen.push(kind);
            if header(p).0 {
                // The end of a picture: an IDR one starts with SPS and PPS.
                pictures += 1;
                if seen.contains(&5) {
                    idrs += 1;
                    if seen.starts_with(&[7, 8]) {
                        sets_before_idr += 1;
                    }
                }
                seen.clear();
            }
        }
        assert_eq!((stats.frames, pictures), (12, 12));
        assert!(idrs >= 2, "an IDR about every second at 10 fps: {idrs}");
        assert_eq!(sets_before_idr, idrs);
        assert!(tx.sdp().contains("sprop-parameter-sets="));
        let wrong = RgbImage::new(32, 48);
        assert!(tx
            .write(&wrong, 2.0)
            .unwrap_err()
            .to_string()
            .contains("32x48"));
        assert_eq!(tx.finish().unwrap().frames, 12);
    }
}
