//! RTP (RFC 3550) carrying H.264 (RFC 6184, non-interleaved mode): the
//! depacketizer behind `glidepath live --stream rtp://…`.
//!
//! [`parse_rtp`] checks an RTP packet's fixed header, CSRC list, header
//! extension and padding. [`H264Depacketizer`] turns packets into access units
//! (one picture each, as an Annex B byte stream):
//! - payloads: single NAL unit (types 1–23), STAP-A (24) and FU-A (28); the
//!   interleaved-mode types (STAP-B, MTAP16/24, FU-B) are counted as unsupported;
//! - an access unit ends at the marker bit, or when the RTP timestamp changes
//!   (some senders never set the marker);
//! - one SSRC at a time; a new SSRC is followed only after it sent
//!   [`SSRC_SWITCH_AFTER`] packets in a row (a restarted camera);
//! - **loss policy**: a sequence gap, a broken FU-A or a malformed payload
//!   damages the access unit being built; it is dropped, and so is every
//!   following one until the next IDR picture, so the decoder never works from
//!   a broken reference picture. Late and duplicate packets are dropped;
//! - the latest SPS and PPS seen (in band, or from the SDP's
//!   `sprop-parameter-sets`) are put in front of an IDR picture that lacks them.

use std::collections::VecDeque;

/// Packets from a new SSRC in a row after which the depacketizer follows it.
pub const SSRC_SWITCH_AFTER: u32 = 16;

/// An RTP packet, borrowed from the datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtpPacket<'a> {
    /// Payload type (7 bits).
    pub payload_type: u8,
    /// The marker bit (for H.264: last packet of an access unit).
    pub marker: bool,
    /// Sequence number.
    pub sequence: u16,
    /// Media timestamp (90 kHz for video).
    pub timestamp: u32,
    /// Synchronisation source.
    pub ssrc: u32,
    /// The payload, without padding.
    pub payload: &'a [u8],
}

/// Parses one RTP packet; the error says what is wrong with it.
pub fn parse_rtp(b: &[u8]) -> Result<RtpPacket<'_>, &'static str> {
    if b.len() < 12 {
        return Err("shorter than an RTP header (12 bytes)");
    }
    if b[0] >> 6 != 2 {
        return Err("not RTP version 2");
    }
    let padding = b[0] & 0x20 != 0;
    let extension = b[0] & 0x10 != 0;
    let csrc = usize::from(b[0] & 0x0F);
    let mut start = 12 + 4 * csrc;
    if b.len() < start {
        return Err("CSRC list runs past the packet");
    }
    if extension {
        if b.len() < start + 4 {
            return Err("header extension runs past the packet");
        }
        let words = usize::from(u16::from_be_bytes([b[start + 2], b[start + 3]]));
        start += 4 + 4 * words;
        if b.len() < start {
            return Err("header extension runs past the packet");
        }
    }
    let mut end = b.len();
    if padding {
        let pad = usize::from(b[end - 1]);
        if pad == 0 || pad > end - start {
            return Err("bad padding length");
        }
        end -= pad;
    }
    if end == start {
        return Err("empty payload");
    }
    Ok(RtpPacket {
        payload_type: b[1] & 0x7F,
        marker: b[1] & 0x80 != 0,
        sequence: u16::from_be_bytes([b[2], b[3]]),
        timestamp: u32::from_be_bytes([b[4], b[5], b[6], b[7]]),
        ssrc: u32::from_be_bytes([b[8], b[9], b[10], b[11]]),
        payload: &b[start..end],
    })
}

/// One complete picture's NAL units.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AccessUnit {
    /// The RTP timestamp (90 kHz).
    pub timestamp: u32,
    /// The NAL units as an Annex B byte stream (4-byte start codes).
    pub annex_b: Vec<u8>,
    /// Whether it holds an IDR slice (a clean entry point).
    pub idr: bool,
}

/// What the depacketizer saw, for the log and the summary.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct DepacketStats {
    /// Packets accepted (right SSRC and payload type, in order).
    pub packets: u64,
    /// Packets missing (sequence gaps).
    pub lost: u64,
    /// Packets that came late or twice (dropped).
    pub late_or_duplicate: u64,
    /// Packets from another SSRC (dropped).
    pub other_ssrc: u64,
    /// Packets with another payload type (dropped).
    pub other_payload_type: u64,
    /// Malformed H.264 payloads (bad STAP-A sizes, FU-A without start, forbidden bit).
    pub bad_payloads: u64,
    /// Interleaved-mode payloads (STAP-B, MTAP, FU-B), not supported.
    pub unsupported: u64,
    /// Access units handed out.
    pub access_units: u64,
    /// Access units dropped because a packet of theirs was lost or bad.
    pub damaged: u64,
    /// Access units dropped while waiting for an IDR picture (after loss, or at the start).
    pub waiting_for_idr: u64,
}

/// RTP/H.264 packets in, access units out (see the module docs for the rules).
#[derive(Debug, Default)]
pub struct H264Depacketizer {
    payload_type: Option<u8>,
    ssrc: Option<u32>,
    candidate: Option<(u32, u32)>,
    next_seq: Option<u16>,
    cur_ts: Option<u32>,
    nals: Vec<Vec<u8>>,
    in_fu: bool,
    damaged: bool,
    need_idr: bool,
    sps: Option<Vec<u8>>,
    pps: Option<Vec<u8>>,
    ready: VecDeque<AccessUnit>,
    stats: DepacketStats,
}

fn nal_type(nal: &[u8]) -> u8 {
    nal.first().map_or(0, |b| b & 0x1F)
}

impl H264Depacketizer {
    /// A depacketizer for `payload_type` (None: the first dynamic type 96–127 seen).
    pub fn new(payload_type: Option<u8>) -> Self {
        Self {
            payload_type,
            need_idr: true,
            ..Default::default()
        }
    }

    /// Parameter sets known out of band (the SDP's `sprop-parameter-sets`).
    pub fn set_parameter_sets(&mut self, sps: Vec<u8>, pps: Vec<u8>) {
        self.sps = Some(sps);
        self.pps = Some(pps);
    }

    /// The counters so far.
    pub fn stats(&self) -> DepacketStats {
        self.stats
    }

    /// The next complete access unit, if any.
    pub fn pop(&mut self) -> Option<AccessUnit> {
        self.ready.pop_front()
    }

    /// Ends the access unit being built (at the end of the stream).
    pub fn flush(&mut self) {
        self.finish();
    }

    /// Feeds one packet.
    pub fn push(&mut self, p: &RtpPacket<'_>) {
        match self.payload_type {
            Some(pt) if pt != p.payload_type => {
                self.stats.other_payload_type += 1;
                return;
            }
            None if p.payload_type < 96 => {
                self.stats.other_payload_type += 1;
                return;
            }
            None => self.payload_type = Some(p.payload_type),
            Some(_) => {}
        }
        match self.ssrc {
            None => self.ssrc = Some(p.ssrc),
            Some(s) if s == p.ssrc => self.candidate = None,
            Some(_) => {
                let n = match self.candidate {
                    Some((c, n)) if c == p.ssrc => n + 1,
                    _ => 1,
                };
                self.candidate = Some((p.ssrc, n));
                if n < SSRC_SWITCH_AFTER {
                    self.stats.other_ssrc += 1;
                    return;
                }
                // The old source is gone: start again with the new one.
                self.drop_current();
                self.ssrc = Some(p.ssrc);
                self.candidate = None;
                self.next_seq = None;
                self.need_idr = true;
            }
        }
        if let Some(expected) = self.next_seq {
            let ahead = p.sequence.wrapping_sub(expected) as i16;
            if ahead < 0 {
                self.stats.late_or_duplicate += 1;
                return;
            }
            if ahead > 0 {
                self.stats.lost += ahead as u64;
                self.damaged = true;
                self.in_fu = false;
            }
        }
        self.next_seq = Some(p.sequence.wrapping_add(1));
        self.stats.packets += 1;
        if self.cur_ts.is_some_and(|t| t != p.timestamp) {
            self.finish();
        }
        self.cur_ts = Some(p.timestamp);
        self.payload(p.payload);
        if p.marker {
            self.finish();
        }
    }

    fn bad(&mut self) {
        self.stats.bad_payloads += 1;
        self.damaged = true;
        self.in_fu = false;
    }

    fn payload(&mut self, pl: &[u8]) {
        let Some(&head) = pl.first() else {
            return self.bad();
        };
        if head & 0x80 != 0 {
            // forbidden_zero_bit: the sender marks the NAL unit as broken.
            return self.bad();
        }
        let t = head & 0x1F;
        if t != 28 && self.in_fu {
            // The FU-A being built never got its end.
            self.bad();
        }
        match t {
            1..=23 => self.nals.push(pl.to_vec()),
            24 => {
                let mut rest = &pl[1..];
                let mut any = false;
                while !rest.is_empty() {
                    if rest.len() < 2 {
                        return self.bad();
                    }
                    let n = usize::from(u16::from_be_bytes([rest[0], rest[1]]));
                    rest = &rest[2..];
                    if n == 0 || n > rest.len() {
                        return self.bad();
                    }
                    self.nals.push(rest[..n].to_vec());
                    rest = &rest[n..];
                    any = true;
                }
                if !any {
                    self.bad();
                }
            }
            28 => {
                if pl.len() < 3 {
                    return self.bad();
                }
                let fu = pl[1];
                let (start, end) = (fu & 0x80 != 0, fu & 0x40 != 0);
                if start {
                    if self.in_fu || end {
                        return self.bad();
                    }
                    let mut nal = Vec::with_capacity(pl.len() * 8);
                    nal.push((head & 0xE0) | (fu & 0x1F));
                    nal.extend_from_slice(&pl[2..]);
                    self.nals.push(nal);
                    self.in_fu = true;
                } else {
                    if !self.in_fu {
                        return self.bad();
                    }
                    if let Some(nal) = self.nals.last_mut() {
                        nal.extend_from_slice(&pl[2..]);
                    }
                    if end {
                        self.in_fu = false;
                    }
                }
            }
            25..=27 | 29 => {
                self.stats.unsupported += 1;
                self.damaged = true;
            }
            // 0, 30, 31: reserved; RFC 6184 says to ignore them.
            _ => {}
        }
    }

    fn drop_current(&mut self) {
        self.nals.clear();
        self.in_fu = false;
        self.damaged = false;
        self.cur_ts = None;
    }

    fn finish(&mut self) {
        let Some(ts) = self.cur_ts else {
            return;
        };
        if self.in_fu {
            self.damaged = true;
        }
        let nals = std::mem::take(&mut self.nals);
        let damaged = self.damaged;
        self.drop_current();
        if nals.is_empty() && !damaged {
            return;
        }
        for n in &nals {
            match nal_type(n) {
                7 => self.sps = Some(n.clone()),
                8 => self.pps = Some(n.clone()),
                _ => {}
            }
        }
        if damaged {
            self.stats.damaged += 1;
            self.need_idr = true;
            return;
        }
        let idr = nals.iter().any(|n| nal_type(n) == 5);
        let has_slice = nals.iter().any(|n| matches!(nal_type(n), 1..=5));
        if !has_slice {
            // Parameter sets (kept above, put in front of the next IDR) or SEI alone.
            return;
        }
        if self.need_idr && !(idr && self.sps.is_some() && self.pps.is_some()) {
            self.stats.waiting_for_idr += 1;
            return;
        }
        self.need_idr = false;
        let mut all = Vec::with_capacity(nals.len() + 2);
        if idr {
            let has = |k| nals.iter().any(|n| nal_type(n) == k);
            if !has(7) {
                all.extend(self.sps.clone());
            }
            if !has(8) {
                all.extend(self.pps.clone());
            }
        }
        all.extend(nals);
        self.ready_nals(ts, all, idr);
        self.stats.access_units += 1;
    }

    fn ready_nals(&mut self, timestamp: u32, nals: Vec<Vec<u8>>, idr: bool) {
        let mut annex_b = Vec::with_capacity(nals.iter().map(|n| n.len() + 4).sum());
        for n in nals {
            annex_b.extend_from_slice(&[0, 0, 0, 1]);
            annex_b.extend_from_slice(&n);
        }
        self.ready.push_back(AccessUnit {
            timestamp,
            annex_b,
            idr,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPS: &[u8] = &[0x67, 0x42, 0xC0, 0x1E, 0xDA, 0x02];
    const PPS: &[u8] = &[0x68, 0xCE, 0x3C, 0x80];

    fn rtp(seq: u16, ts: u32, marker: bool, payload: &[u8]) -> Vec<u8> {
        rtp_ssrc(seq, ts, marker, payload, 0x1234_5678)
    }

    fn rtp_ssrc(seq: u16, ts: u32, marker: bool, payload: &[u8], ssrc: u32) -> Vec<u8> {
        let mut b = vec![0x80, 96 | if marker { 0x80 } else { 0 }];
        b.extend_from_slice(&seq.to_be_bytes());
        b.extend_from_slice(&ts.to_be_bytes());
        b.extend_from_slice(&ssrc.to_be_bytes());
        b.extend_from_slice(payload);
        b
    }

    fn push(d: &mut H264Depacketizer, bytes: &[u8]) {
        d.push(&parse_rtp(bytes).unwrap());
    }

    fn slice(kind: u8, len: usize, fill: u8) -> Vec<u8> {
        let mut v = vec![0x60 | kind];
        v.extend(std::iter::repeat_n(fill, len));
        v
    }

    fn stap_a(nals: &[&[u8]]) -> Vec<u8> {
        let mut v = vec![0x78];
        for n in nals {
            v.extend_from_slice(&(n.len() as u16).to_be_bytes());
            v.extend_from_slice(n);
        }
        v
    }

    /// The FU-A packets of `nal`, in pieces of at most `chunk` bytes.
    fn fu_a(nal: &[u8], chunk: usize) -> Vec<Vec<u8>> {
        let body = &nal[1..];
        let parts: Vec<&[u8]> = body.chunks(chunk).collect();
        parts
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let mut fu = nal[0] & 0x1F;
                if i == 0 {
                    fu |= 0x80;
                }
                if i + 1 == parts.len() {
                    fu |= 0x40;
                }
                let mut v = vec![(nal[0] & 0xE0) | 28, fu];
                v.extend_from_slice(p);
                v
            })
            .collect()
    }

    fn annex_b(nals: &[&[u8]]) -> Vec<u8> {
        let mut v = Vec::new();
        for n in nals {
            v.extend_from_slice(&[0, 0, 0, 1]);
            v.extend_from_slice(n);
        }
        v
    }

    #[test]
    fn parses_headers_with_csrc_extension_and_padding() {
        let mut b = vec![0xB1, 0xE0, 0x01, 0x02, 0, 0, 0x03, 0xE8, 0, 0, 0, 9];
        b.extend_from_slice(&[1, 2, 3, 4]); // one CSRC
        b.extend_from_slice(&[0xBE, 0xDE, 0, 1, 7, 7, 7, 7]); // extension, one word
        b.extend_from_slice(&[0x65, 0xAA]); // payload
        b.extend_from_slice(&[0, 0, 3]); // padding of 3
        let p = parse_rtp(&b).unwrap();
        assert_eq!(p.payload_type, 96);
        assert!(p.marker);
        assert_eq!(p.sequence, 0x0102);
        assert_eq!(p.timestamp, 1000);
        assert_eq!(p.ssrc, 9);
        assert_eq!(p.payload, &[0x65, 0xAA]);

        assert_eq!(
            parse_rtp(&b[..11]),
            Err("shorter than an RTP header (12 bytes)")
        );
        let mut v1 = b.clone();
        v1[0] = 0x40;
        assert_eq!(parse_rtp(&v1), Err("not RTP version 2"));
        let mut pad = b.clone();
        *pad.last_mut().unwrap() = 200;
        assert_eq!(parse_rtp(&pad), Err("bad padding length"));
        let mut ext = b[..18].to_vec();
        ext[0] = 0x91;
        assert_eq!(
            parse_rtp(&ext),
            Err("header extension runs past the packet")
        );
        assert_eq!(parse_rtp(&rtp(1, 1, true, &[])), Err("empty payload"));
    }

    #[test]
    fn single_nal_units_make_one_access_unit_per_timestamp() {
        let mut d = H264Depacketizer::new(None);
        let idr = slice(5, 40, 0x11);
        push(&mut d, &rtp(10, 3000, false, SPS));
        push(&mut d, &rtp(11, 3000, false, PPS));
        push(&mut d, &rtp(12, 3000, true, &idr));
        let au = d.pop().unwrap();
        assert_eq!(au.timestamp, 3000);
        assert!(au.idr);
        assert_eq!(au.annex_b, annex_b(&[SPS, PPS, &idr]));
        // A P picture whose sender never sets the marker: the next timestamp ends it.
        let p1 = slice(1, 20, 0x22);
        push(&mut d, &rtp(13, 6000, false, &p1));
        assert!(d.pop().is_none());
        let p2 = slice(1, 20, 0x33);
        push(&mut d, &rtp(14, 9000, false, &p2));
        let au = d.pop().unwrap();
        assert_eq!((au.timestamp, au.idr), (6000, false));
        assert_eq!(au.annex_b, annex_b(&[&p1]));
        d.flush();
        assert_eq!(d.pop().unwrap().annex_b, annex_b(&[&p2]));
        assert_eq!(d.stats().access_units, 3);
        assert_eq!(d.stats().lost, 0);
    }

    #[test]
    fn stap_a_and_fu_a_are_reassembled() {
        let mut d = H264Depacketizer::new(Some(96));
        let idr: Vec<u8> = (0..3000u32).map(|i| (i * 7 % 251) as u8 | 1).collect();
        let idr = [vec![0x65], idr].concat();
        push(&mut d, &rtp(65534, 90, false, &stap_a(&[SPS, PPS])));
        let frags = fu_a(&idr, 1000);
        assert_eq!(frags.len(), 3);
        for (i, f) in frags.iter().enumerate() {
            // Sequence numbers wrap through 65535 -> 0.
            push(&mut d, &rtp(65535u16.wrapping_add(i as u16), 90, i == 2, f));
        }
        let au = d.pop().unwrap();
        assert_eq!(au.annex_b, annex_b(&[SPS, PPS, &idr]));
        assert_eq!(d.stats().lost, 0);
        assert_eq!(d.stats().bad_payloads, 0);
    }

    #[test]
    fn loss_drops_pictures_until_the_next_idr_which_gets_the_known_parameter_sets() {
        let mut d = H264Depacketizer::new(None);
        push(&mut d, &rtp(1, 0, false, &stap_a(&[SPS, PPS])));
        push(&mut d, &rtp(2, 0, true, &slice(5, 10, 1)));
        assert!(d.pop().unwrap().idr);
        // P picture in three fragments; the middle one is lost.
        let p = slice(1, 300, 2);
        let frags = fu_a(&p, 100);
        push(&mut d, &rtp(3, 3000, false, &frags[0]));
        push(&mut d, &rtp(5, 3000, true, &frags[2]));
        assert!(d.pop().is_none(), "a damaged picture is not handed out");
        // The next P picture is intact but refers to the lost one.
        push(&mut d, &rtp(6, 6000, true, &slice(1, 10, 3)));
        assert!(d.pop().is_none());
        // The next IDR comes without parameter sets: the known ones are put in front.
        let idr = slice(5, 10, 4);
        push(&mut d, &rtp(7, 9000, true, &idr));
        let au = d.pop().unwrap();
        assert_eq!(au.annex_b, annex_b(&[SPS, PPS, &idr]));
        let s = d.stats();
        assert_eq!(s.lost, 1);
        assert_eq!(s.damaged, 1);
        assert_eq!(s.waiting_for_idr, 1);
        assert_eq!(s.access_units, 2);
    }

    #[test]
    fn late_duplicate_foreign_and_unsupported_packets_are_dropped_and_counted() {
        let mut d = H264Depacketizer::new(None);
        push(&mut d, &rtp(100, 0, false, &stap_a(&[SPS, PPS])));
        push(&mut d, &rtp(101, 0, true, &slice(5, 10, 1)));
        push(&mut d, &rtp(101, 0, true, &slice(5, 10, 1))); // duplicate
        push(&mut d, &rtp(90, 0, true, &slice(5, 10, 1))); // late
        push(&mut d, &rtp_ssrc(102, 3000, true, &slice(1, 10, 1), 77)); // another source
        let mut pt = rtp(102, 3000, true, &slice(1, 10, 1));
        pt[1] = 97 | 0x80; // another payload type
        push(&mut d, &pt);
        push(&mut d, &rtp(102, 3000, true, &[0x79, 0, 0, 0, 1, 0x41])); // STAP-B
        let s = d.stats();
        assert_eq!(s.late_or_duplicate, 2);
        assert_eq!(s.other_ssrc, 1);
        assert_eq!(s.other_payload_type, 1);
        assert_eq!(s.unsupported, 1);
        assert_eq!(s.access_units, 1);
        assert_eq!(s.damaged, 1);
        // Nothing before the first IDR is handed out, and no payload type < 96 is locked on.
        let mut fresh = H264Depacketizer::new(None);
        let mut static_pt = rtp(1, 0, true, &slice(5, 4, 1));
        static_pt[1] = 0x80 | 26;
        push(&mut fresh, &static_pt);
        push(&mut fresh, &rtp(2, 0, true, &slice(1, 4, 1)));
        assert!(fresh.pop().is_none());
        assert_eq!(fresh.stats().other_payload_type, 1);
        assert_eq!(fresh.stats().waiting_for_idr, 1);
    }

    #[test]
    fn a_restarted_source_is_followed_after_a_run_of_its_packets() {
        let mut d = H264Depacketizer::new(None);
        push(&mut d, &rtp(1, 0, false, &stap_a(&[SPS, PPS])));
        push(&mut d, &rtp(2, 0, true, &slice(5, 10, 1)));
        assert!(d.pop().is_some());
        for k in 0..SSRC_SWITCH_AFTER {
            let seq = 5000 + k as u16;
            let payload = if k == SSRC_SWITCH_AFTER - 1 {
                slice(5, 10, 9)
            } else {
                slice(1, 10, 9)
            };
            push(&mut d, &rtp_ssrc(seq, 1000 * k, true, &payload, 0xBEEF));
        }
        assert_eq!(d.stats().other_ssrc, u64::from(SSRC_SWITCH_AFTER) - 1);
        let au = d.pop().expect("the new source's IDR");
        assert!(au.idr);
        assert_eq!(au.annex_b, annex_b(&[SPS, PPS, &slice(5, 10, 9)]));
    }

    #[test]
    fn malformed_payloads_never_panic_and_never_pass_as_pictures() {
        let mut d = H264Depacketizer::new(None);
        push(&mut d, &rtp(1, 0, false, &stap_a(&[SPS, PPS])));
        push(&mut d, &rtp(2, 0, true, &slice(5, 10, 1)));
        assert!(d.pop().is_some());
        // STAP-A with a size past the end; FU-A continuation without a start; forbidden bit.
        push(&mut d, &rtp(3, 3000, true, &[0x78, 0, 50, 0x41, 1]));
        push(&mut d, &rtp(4, 6000, true, &[0x7C, 0x01, 1, 2, 3]));
        push(&mut d, &rtp(5, 9000, true, &[0xE1, 1, 2, 3]));
        push(&mut d, &rtp(6, 12000, true, &[0x7C, 0xC1, 1])); // start and end at once
        assert!(d.pop().is_none());
        assert_eq!(d.stats().bad_payloads, 4);
        // Pseudo-random bytes after valid headers.
        let mut x = 0x2545_F491u32;
        for seq in 7..2000u16 {
            let len = 1 + (x % 300) as usize;
            let body: Vec<u8> = (0..len)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    x as u8
                })
                .collect();
            let b = rtp(seq, u32::from(seq / 3) * 3000, x % 3 == 0, &body);
            push(&mut d, &b);
            while let Some(au) = d.pop() {
                assert!(au.annex_b.starts_with(&[0, 0, 0, 1]));
            }
            let _ = parse_rtp(&body);
        }
    }
}
