//! Connections: MAVLink through the `mavlink` crate, X-Plane over UDP, and a
//! byte-level decoder for tests and logs.
//!
//! MAVLink connection strings are the `mavlink` crate's:
//! `udpin:0.0.0.0:14550` (listen; replies go to the last sender),
//! `udpout:127.0.0.1:14550`, `udpbcast:…`, `tcpout:host:5760`, `tcpin:0.0.0.0:5760`,
//! `serial:/dev/ttyUSB0:57600`. MAVLink 2 is sent; 1 and 2 are received.
//! Frames with a wrong CRC, unknown message ids and junk between frames are
//! skipped by the decoder and never reach the state machines.

use std::net::UdpSocket;
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use mavlink::error::MessageReadError;
use mavlink::{MavConnection, MavHeader, MavlinkVersion};

use crate::xplane::{parse_data_packet, XPlaneData};
use crate::LinkError;

/// The live clock: seconds since the run started.
#[derive(Debug, Clone, Copy)]
pub struct Clock {
    start: Instant,
}

impl Clock {
    /// A clock starting now.
    pub fn start() -> Self {
        Self {
            start: Instant::now(),
        }
    }

    /// Seconds since the start.
    pub fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The instant `s` seconds after the start.
    pub fn at(&self, s: f64) -> Instant {
        self.start + Duration::from_secs_f64(s.max(0.0))
    }
}

/// Something that arrived from the aircraft or simulator.
#[derive(Debug, Clone)]
pub enum Incoming {
    /// A MAVLink message, received at `t` seconds.
    Mavlink {
        /// Receive time on the live clock.
        t: f64,
        /// Its header.
        header: MavHeader,
        /// The message.
        msg: MavMessage,
    },
    /// An X-Plane DATA packet, received at `t` seconds.
    XPlane {
        /// Receive time on the live clock.
        t: f64,
        /// The values.
        data: XPlaneData,
    },
    /// Something that could not be used (logged, counted).
    Bad {
        /// Receive time on the live clock.
        t: f64,
        /// What was wrong.
        what: String,
    },
}

/// Decodes every valid MAVLink (1 or 2) frame in `bytes`; junk, frames with a
/// wrong CRC and unknown message ids are skipped. Returns the messages and the
/// number of frames that passed the CRC but did not decode.
pub fn decode_all(bytes: &[u8]) -> (Vec<(MavHeader, MavMessage)>, usize) {
    let mut reader = mavlink::MavlinkReader::new(bytes);
    let mut out = Vec::new();
    let mut failed = 0;
    loop {
        match reader.read_any_message::<MavMessage>() {
            Ok(m) => out.push(m),
            Err(MessageReadError::Parse(_)) => failed += 1,
            Err(MessageReadError::Io(_)) => break,
        }
    }
    (out, failed)
}

/// Encodes one MAVLink 2 frame.
pub fn encode_v2(header: MavHeader, msg: &MavMessage) -> Vec<u8> {
    let mut buf = Vec::new();
    // Writing to a Vec cannot fail; a failure would leave the buffer empty.
    let _ = mavlink::write_v2_msg(&mut buf, header, msg);
    buf
}

/// The heartbeat glidepath sends once a second (an onboard controller).
pub fn own_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

type Conn = mavlink::Connection<MavMessage>;

/// A MAVLink connection shared by the reader thread and the senders.
#[derive(Clone)]
pub struct MavLink {
    conn: Arc<Conn>,
    header: MavHeader,
    address: String,
}

impl std::fmt::Debug for MavLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MavLink")
            .field("address", &self.address)
            .field("system_id", &self.header.system_id)
            .field("component_id", &self.header.component_id)
            .finish()
    }
}

impl MavLink {
    /// Opens `address`; glidepath speaks as `system_id`/`component_id`.
    pub fn open(address: &str, system_id: u8, component_id: u8) -> Result<Self, LinkError> {
        let mut conn: Conn = mavlink::connect(address).map_err(|e| LinkError::Connect {
            address: address.to_string(),
            message: e.to_string(),
        })?;
        conn.set_protocol_version(MavlinkVersion::V2);
        conn.set_allow_recv_any_version(true);
        Ok(Self {
            conn: Arc::new(conn),
            header: MavHeader {
                system_id: u32::from(system_id),
                component_id,
                sequence: 0,
            },
            address: address.to_string(),
        })
    }

    /// The connection string.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// Sends one message. A `udpin` link that has heard nobody yet drops it (Ok(false)).
    pub fn send(&self, msg: &MavMessage) -> Result<bool, LinkError> {
        match self.conn.send(&self.header, msg) {
            Ok(0) => Ok(false),
            Ok(_) => Ok(true),
            Err(e) => Err(LinkError::Io {
                what: format!("send to {}", self.address),
                source: std::io::Error::other(e.to_string()),
            }),
        }
    }

    /// Starts the reader thread: every message (or problem) goes to `tx` with
    /// its receive time. The thread ends when the receiver is dropped or the
    /// stream ends (TCP closed, serial gone).
    pub fn spawn_reader(&self, clock: Clock, tx: Sender<Incoming>) -> JoinHandle<()> {
        let conn = Arc::clone(&self.conn);
        let address = self.address.clone();
        std::thread::spawn(move || loop {
            let res = conn.recv();
            let t = clock.now_s();
            let item = match res {
                Ok((header, msg)) => Incoming::Mavlink { t, header, msg },
                Err(MessageReadError::Parse(e)) => Incoming::Bad {
                    t,
                    what: format!("MAVLink frame not decoded: {e}"),
                },
                Err(MessageReadError::Io(e)) => match e.kind() {
                    std::io::ErrorKind::WouldBlock
                    | std::io::ErrorKind::TimedOut
                    | std::io::ErrorKind::Interrupted => continue,
                    std::io::ErrorKind::ConnectionRefused | std::io::ErrorKind::ConnectionReset => {
                        // UDP: the peer is not listening (yet); keep going.
                        std::thread::sleep(Duration::from_millis(50));
                        continue;
                    }
                    _ => {
                        let _ = tx.send(Incoming::Bad {
                            t,
                            what: format!("MAVLink link {address} closed: {e}"),
                        });
                        return;
                    }
                },
            };
            if tx.send(item).is_err() {
                return;
            }
        })
    }
}

/// Listens for X-Plane DATA packets on `bind` (for example `0.0.0.0:49003`).
pub fn spawn_xplane_listener(
    bind: &str,
    clock: Clock,
    tx: Sender<Incoming>,
) -> Result<JoinHandle<()>, LinkError> {
    let sock = UdpSocket::bind(bind).map_err(|e| LinkError::Io {
        what: format!("X-Plane UDP bind {bind}"),
        source: e,
    })?;
    Ok(std::thread::spawn(move || {
        let mut buf = [0u8; 4096];
        loop {
            let n = match sock.recv_from(&mut buf) {
                Ok((n, _)) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(50));
                    continue;
                }
            };
            let t = clock.now_s();
            let item = match parse_data_packet(&buf[..n]) {
                Ok(data) => Incoming::XPlane { t, data },
                Err(e) => Incoming::Bad {
                    t,
                    what: format!("X-Plane packet: {e}"),
                },
            };
            if tx.send(item).is_err() {
                return;
            }
        }
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{ATTITUDE_DATA, GLOBAL_POSITION_INT_DATA};

    fn hdr() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 7,
        }
    }

    fn gpi() -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: 1234,
            lat: 515_000_000,
            lon: -10_000_000,
            alt: 100_000,
            ..Default::default()
        })
    }

    fn att() -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 1240,
            yaw: 1.0,
            ..Default::default()
        })
    }

    #[test]
    fn round_trip() {
        let bytes = encode_v2(hdr(), &gpi());
        assert_eq!(bytes[0], 0xFD);
        let (msgs, failed) = decode_all(&bytes);
        assert_eq!(failed, 0);
        assert_eq!(msgs.len(), 1);
        assert_eq!(msgs[0].0.system_id, 1);
        assert_eq!(msgs[0].1, gpi());
    }

    #[test]
    fn wrong_crc_is_skipped_and_the_next_frame_is_read() {
        let mut a = encode_v2(hdr(), &gpi());
        let n = a.len();
        a[n - 1] ^= 0x55; // break the checksum
        let mut stream = a;
        stream.extend(encode_v2(hdr(), &att()));
        let (msgs, _) = decode_all(&stream);
        assert_eq!(msgs.len(), 1);
        assert_eq!(msgs[0].1, att());
    }

    #[test]
    fn a_flipped_payload_bit_fails_the_crc() {
        let mut a = encode_v2(hdr(), &gpi());
        a[12] ^= 0x01;
        let (msgs, _) = decode_all(&a);
        assert!(msgs.is_empty());
    }

    #[test]
    fn unknown_message_id_is_skipped() {
        // A well-formed MAVLink 2 frame with message id 0xABCDE (not in any
        // dialect): the decoder cannot check its CRC and must skip it.
        let mut f = vec![
            0xFD, 4, 0, 0, 9, 1, 1, 0xDE, 0xBC, 0x0A, 1, 2, 3, 4, 0x12, 0x34,
        ];
        f.extend(encode_v2(hdr(), &att()));
        let (msgs, _) = decode_all(&f);
        assert_eq!(msgs.len(), 1);
        assert_eq!(msgs[0].1, att());
    }

    #[test]
    fn junk_truncated_and_empty_input() {
        let mut s: Vec<u8> = (0..200u32).map(|i| (i * 37 % 251) as u8).collect();
        s.extend(encode_v2(hdr(), &gpi()));
        let full = encode_v2(hdr(), &att());
        s.extend(&full[..full.len() - 3]); // cut short
        let (msgs, _) = decode_all(&s);
        assert!(msgs.iter().any(|(_, m)| *m == gpi()));
        assert!(!msgs.iter().any(|(_, m)| *m == att()));
        assert!(decode_all(&[]).0.is_empty());
        assert!(decode_all(&[0xFD]).0.is_empty());
        assert!(decode_all(&[0xFE, 0xFF]).0.is_empty());
    }

    #[test]
    fn mavlink1_frames_are_read_too() {
        let mut buf = Vec::new();
        mavlink::write_v1_msg(&mut buf, hdr(), &att()).unwrap();
        assert_eq!(buf[0], 0xFE);
        let (msgs, _) = decode_all(&buf);
        assert_eq!(msgs.len(), 1);
    }

    #[test]
    fn udp_loopback_link_sends_and_receives() {
        // A listening link on a free loopback port and a udpout peer.
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        let server = MavLink::open(&format!("udpin:127.0.0.1:{port}"), 1, 191).unwrap();
        let clock = Clock::start();
        let (tx, rx) = std::sync::mpsc::channel();
        server.spawn_reader(clock, tx);
        // Before anyone spoke, a udpin link cannot send.
        assert!(!server.send(&own_heartbeat()).unwrap());
        let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut bad = encode_v2(hdr(), &gpi());
        bad[20] ^= 0xFF;
        peer.send_to(&bad, ("127.0.0.1", port)).unwrap();
        peer.send_to(&encode_v2(hdr(), &gpi()), ("127.0.0.1", port))
            .unwrap();
        let got = rx.recv_timeout(Duration::from_secs(5)).unwrap();
        assert!(
            matches!(got, Incoming::Mavlink { ref msg, .. } if *msg == gpi()),
            "{got:?}"
        );
        // Now the server knows the peer and answers it.
        assert!(server.send(&own_heartbeat()).unwrap());
        peer.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let mut buf = [0u8; 600];
        let (n, _) = peer.recv_from(&mut buf).unwrap();
        let (msgs, _) = decode_all(&buf[..n]);
        assert!(matches!(msgs[..], [(h, MavMessage::HEARTBEAT(_))] if h.component_id == 191));
    }

    #[test]
    fn xplane_listener_delivers_packets_and_reports_bad_ones() {
        let probe = UdpSocket::bind("127.0.0.1:0").unwrap();
        let port = probe.local_addr().unwrap().port();
        drop(probe);
        let (tx, rx) = std::sync::mpsc::channel();
        spawn_xplane_listener(&format!("127.0.0.1:{port}"), Clock::start(), tx).unwrap();
        let peer = UdpSocket::bind("127.0.0.1:0").unwrap();
        peer.send_to(b"DATA*garbage", ("127.0.0.1", port)).unwrap();
        let good = crate::xplane::build_data_packet(&[(
            20,
            [51.0, -1.0, 1000.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        )]);
        peer.send_to(&good, ("127.0.0.1", port)).unwrap();
        let a = rx.recv_timeout(Duration::from_secs(5)).unwrap();
        assert!(
            matches!(a, Incoming::Bad { ref what, .. } if what.contains("multiple of 36")),
            "{a:?}"
        );
        let b = rx.recv_timeout(Duration::from_secs(5)).unwrap();
        assert!(
            matches!(b, Incoming::XPlane { data, .. } if data.lat_deg == Some(51.0)),
            "{b:?}"
        );
    }

    #[test]
    fn bad_connection_strings_are_clear_errors() {
        let e = MavLink::open("carrier-pigeon:coop", 1, 191).unwrap_err();
        assert!(e.to_string().contains("carrier-pigeon"), "{e}");
    }
}
