//! Recorded MAVLink logs (`.tlog`, as written by MAVProxy, Mission Planner and
//! QGroundControl): each record is an 8-byte big-endian timestamp in
//! microseconds since the Unix epoch followed by one raw MAVLink 1 or 2 frame.
//!
//! [`parse_tlog`] keeps every decodable record with its timestamp and counts
//! the rest: a record whose frame fails its CRC (or is cut) is skipped by
//! scanning forward for the next plausible record; a frame with an unknown
//! message id is skipped whole. [`TlogTelemetry`] replays the records through
//! [`TelemetryState`] so a recorded flight gives the same samples (and the same
//! landing activation) as the live link, aligned to video time by an offset.

use std::io::Write;
use std::path::Path;

use mavlink::dialects::ardupilotmega::MavMessage;
use mavlink::MavHeader;

use crate::conn::encode_v2;
use crate::telemetry::{Health, LinkSample, TelemetryConfig, TelemetryState};
use crate::LinkError;

/// One decoded record.
#[derive(Debug, Clone, PartialEq)]
pub struct TlogRecord {
    /// Microseconds since the Unix epoch.
    pub t_us: u64,
    /// The frame's header.
    pub header: MavHeader,
    /// The message.
    pub msg: MavMessage,
}

/// A parsed log.
#[derive(Debug, Clone, Default)]
pub struct Tlog {
    /// Decoded records in file order.
    pub records: Vec<TlogRecord>,
    /// Records skipped because the frame was corrupt or cut (CRC, length).
    pub corrupt: usize,
    /// Well-formed frames whose message id or content this dialect does not know.
    pub unknown: usize,
    /// The first few problems, with byte offsets.
    pub problems: Vec<String>,
}

const MAX_PROBLEMS: usize = 20;
/// A timestamp more than a day away from the previous one is not plausible.
const PLAUSIBLE_US: u64 = 86_400_000_000;

fn frame_len(b: &[u8]) -> Option<usize> {
    match *b.first()? {
        0xFE => Some(6 + usize::from(*b.get(1)?) + 2),
        0xFD => {
            let len = usize::from(*b.get(1)?);
            let signed = b.get(2)? & 0x01 != 0;
            Some(10 + len + 2 + if signed { 13 } else { 0 })
        }
        _ => None,
    }
}

/// Reads a `.tlog` file.
pub fn read_tlog(path: &Path) -> Result<Tlog, LinkError> {
    let bytes = std::fs::read(path).map_err(|e| LinkError::Io {
        what: path.display().to_string(),
        source: e,
    })?;
    let log = parse_tlog(&bytes);
    if log.records.is_empty() {
        return Err(LinkError::Format {
            path: path.display().to_string(),
            message: format!(
                "no MAVLink record could be read ({} bytes, {} corrupt); first problems: {}",
                bytes.len(),
                log.corrupt,
                log.problems.join("; ")
            ),
        });
    }
    Ok(log)
}

/// Parses the bytes of a `.tlog`.
pub fn parse_tlog(bytes: &[u8]) -> Tlog {
    let mut log = Tlog::default();
    let mut p = 0usize;
    let mut last_t: Option<u64> = None;
    let mut resyncing = false;
    let note = |log: &mut Tlog, msg: String| {
        if log.problems.len() < MAX_PROBLEMS {
            log.problems.push(msg);
        }
    };
    while p + 8 < bytes.len() {
        let mut ts = [0u8; 8];
        ts.copy_from_slice(&bytes[p..p + 8]);
        let t_us = u64::from_be_bytes(ts);
        let plausible = last_t.is_none_or(|l| t_us.abs_diff(l) <= PLAUSIBLE_US);
        let Some(len) = frame_len(&bytes[p + 8..]).filter(|_| plausible) else {
            if !resyncing {
                log.corrupt += 1;
                note(
                    &mut log,
                    format!("byte {p}: no record starts here; resyncing"),
                );
                resyncing = true;
            }
            p += 1;
            continue;
        };
        let end = p + 8 + len;
        if end > bytes.len() {
            log.corrupt += 1;
            note(
                &mut log,
                format!(
                    "byte {p}: last record cut short ({} of {len} bytes)",
                    bytes.len() - p - 8
                ),
            );
            break;
        }
        let frame = &bytes[p + 8..end];
        let mut reader = mavlink::MavlinkReader::new(frame);
        match reader.read_any_message::<MavMessage>() {
            Ok((header, msg)) => {
                log.records.push(TlogRecord { t_us, header, msg });
                last_t = Some(t_us);
                resyncing = false;
                p = end;
            }
            Err(mavlink::error::MessageReadError::Parse(e)) => {
                log.unknown += 1;
                note(&mut log, format!("byte {p}: frame not decoded: {e}"));
                last_t = Some(t_us);
                resyncing = false;
                p = end;
            }
            Err(mavlink::error::MessageReadError::Io(_)) => {
                // The decoder rejected the frame: wrong CRC or unknown id with
                // no CRC extra. Skip it whole when the next record looks right,
                // else resync byte by byte.
                let next_ok = end + 8 < bytes.len() && frame_len(&bytes[end + 8..]).is_some();
                if next_ok || end == bytes.len() {
                    log.corrupt += 1;
                    note(
                        &mut log,
                        format!("byte {p}: frame fails its CRC or id check; skipped"),
                    );
                    p = end;
                } else {
                    if !resyncing {
                        log.corrupt += 1;
                        note(&mut log, format!("byte {p}: bad frame; resyncing"));
                        resyncing = true;
                    }
                    p += 1;
                }
            }
        }
    }
    log
}

/// Writes one record (for tests and recorders).
pub fn write_record<W: Write>(
    w: &mut W,
    t_us: u64,
    header: MavHeader,
    msg: &MavMessage,
) -> std::io::Result<()> {
    w.write_all(&t_us.to_be_bytes())?;
    w.write_all(&encode_v2(header, msg))
}

/// The autopilot's header in logs written by [`telemetry_to_tlog`].
const AUTOPILOT: MavHeader = MavHeader {
    system_id: 1,
    component_id: 1,
    sequence: 0,
};

/// Writes a scenario's telemetry (`telemetry.csv` rows) as a `.tlog`, as an
/// ArduPlane would log the flight: a HEARTBEAT every second, a mission
/// (0 home, 1 waypoint, 2 DO_LAND_START, 3 approach waypoint, 4 NAV_LAND, so
/// the landing sequence is 3..=4), and per row GLOBAL_POSITION_INT, ATTITUDE,
/// VFR_HUD and MISSION_CURRENT (item 4 where the row is `landing_active`,
/// else 1). Record times are `epoch_us` plus the row time (written 0.1 ms
/// early, so a frame at the row's time sees it); video time 0 is the first row.
pub fn telemetry_to_tlog(rows: &[glidepath_io::TelemetryRow], epoch_us: u64) -> Vec<u8> {
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavCmd, MavFrame, MavMissionType, MavModeFlag, MavState, MavType,
        ATTITUDE_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA, MISSION_COUNT_DATA,
        MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA, VFR_HUD_DATA,
    };
    let mut out = Vec::new();
    // Writing to a Vec cannot fail.
    let mut put = |t_us: u64, msg: &MavMessage| {
        let _ = write_record(&mut out, t_us, AUTOPILOT, msg);
    };
    let t0 = rows.first().map_or(0.0, |r| r.time_s);
    let at = |time_s: f64| epoch_us + (((time_s - t0) * 1e6).round() as u64).saturating_sub(100);
    let heartbeat = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
        mavtype: MavType::MAV_TYPE_FIXED_WING,
        base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            | MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED,
        custom_mode: 10, // AUTO
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    });
    put(epoch_us, &heartbeat);
    let last = rows.last();
    let (lat, lon) = last.map_or((0, 0), |r| {
        ((r.lat_deg * 1e7) as i32, (r.lon_deg * 1e7) as i32)
    });
    let items = [
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavCmd::MAV_CMD_DO_LAND_START,
        MavCmd::MAV_CMD_NAV_WAYPOINT,
        MavCmd::MAV_CMD_NAV_LAND,
    ];
    put(
        epoch_us,
        &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: items.len() as u16,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        }),
    );
    for (seq, command) in items.into_iter().enumerate() {
        put(
            epoch_us,
            &MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq: seq as u16,
                command,
                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                x: lat,
                y: lon,
                target_system: 255,
                target_component: 190,
                autocontinue: 1,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..Default::default()
            }),
        );
    }
    let mut next_heartbeat = t0 + 1.0;
    for r in rows {
        let t = at(r.time_s);
        if r.time_s >= next_heartbeat {
            put(t, &heartbeat);
            next_heartbeat += 1.0;
        }
        let boot_ms = (10_000.0 + (r.time_s - t0) * 1e3).round() as u32;
        let track = r.track_deg.to_radians();
        put(
            t,
            &MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: boot_ms,
                lat: (r.lat_deg * 1e7).round() as i32,
                lon: (r.lon_deg * 1e7).round() as i32,
                alt: (r.alt_m * 1e3).round() as i32,
                relative_alt: (r.alt_m * 1e3).round() as i32,
                vx: (r.ground_speed_mps * track.cos() * 100.0).round() as i16,
                vy: (r.ground_speed_mps * track.sin() * 100.0).round() as i16,
                vz: 0,
                hdg: (r.heading_deg.rem_euclid(360.0) * 100.0).round() as u16,
            }),
        );
        put(
            t,
            &MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: boot_ms,
                roll: r.roll_deg.to_radians() as f32,
                pitch: r.pitch_deg.to_radians() as f32,
                yaw: r.heading_deg.to_radians() as f32,
                ..Default::default()
            }),
        );
        put(
            t,
            &MavMessage::VFR_HUD(VFR_HUD_DATA {
                groundspeed: r.ground_speed_mps as f32,
                airspeed: r.ground_speed_mps as f32,
                alt: r.alt_m as f32,
                heading: r.heading_deg.rem_euclid(360.0) as i16,
                ..Default::default()
            }),
        );
        put(
            t,
            &MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: if r.landing_active { 4 } else { 1 },
                total: items.len() as u16,
                ..Default::default()
            }),
        );
    }
    out
}

/// Replays a log through [`TelemetryState`] on video time.
///
/// Video time `v` seconds is log time `first record + offset_s + v`.
#[derive(Debug, Clone)]
pub struct TlogTelemetry {
    records: Vec<TlogRecord>,
    next: usize,
    t0_us: u64,
    offset_s: f64,
    state: TelemetryState,
}

impl TlogTelemetry {
    /// Prepares a replay; mission requests are off (a log cannot answer).
    pub fn new(log: Tlog, mut cfg: TelemetryConfig, offset_s: f64) -> Self {
        cfg.request_mission = false;
        let t0_us = log.records.first().map_or(0, |r| r.t_us);
        Self {
            records: log.records,
            next: 0,
            t0_us,
            offset_s,
            state: TelemetryState::new(cfg),
        }
    }

    /// Video time of a record.
    pub fn video_time(&self, t_us: u64) -> f64 {
        (t_us as f64 - self.t0_us as f64) / 1e6 - self.offset_s
    }

    /// Duration of the log, seconds.
    pub fn duration_s(&self) -> f64 {
        self.records
            .last()
            .map_or(0.0, |r| (r.t_us.saturating_sub(self.t0_us)) as f64 / 1e6)
    }

    /// The state after every record up to video time `v`.
    pub fn advance_to(&mut self, v: f64) -> (Health, Option<LinkSample>) {
        while let Some(r) = self.records.get(self.next) {
            let t = self.video_time(r.t_us);
            if t > v {
                break;
            }
            let (h, m) = (r.header, r.msg.clone());
            self.state.ingest(&h, &m, t);
            self.next += 1;
        }
        self.state.sample(v)
    }

    /// The replayed state.
    pub fn state(&self) -> &TelemetryState {
        &self.state
    }

    /// Mutable access (to drain events).
    pub fn state_mut(&mut self) -> &mut TelemetryState {
        &mut self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavCmd, MavType, ATTITUDE_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA,
        MISSION_COUNT_DATA, MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA,
    };

    const T0: u64 = 1_700_000_000_000_000;

    fn ap() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    fn flight() -> Vec<u8> {
        let mut out = Vec::new();
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            ..Default::default()
        });
        write_record(&mut out, T0, ap(), &hb).unwrap();
        let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 2,
            ..Default::default()
        });
        write_record(&mut out, T0 + 1000, ap(), &count).unwrap();
        for (seq, command) in [
            (0u16, MavCmd::MAV_CMD_NAV_WAYPOINT),
            (1, MavCmd::MAV_CMD_NAV_LAND),
        ] {
            let it = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq,
                command,
                ..Default::default()
            });
            write_record(&mut out, T0 + 2000, ap(), &it).unwrap();
        }
        for k in 0..50u64 {
            let t = T0 + 100_000 * k; // 10 Hz for 5 s
            let gpi = MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: 1000 + 100 * k as u32,
                lat: 510_000_000 + 100 * k as i32,
                lon: -10_000_000,
                alt: 200_000,
                ..Default::default()
            });
            let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: 1000 + 100 * k as u32,
                ..Default::default()
            });
            let cur = MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: if k < 30 { 0 } else { 1 },
                ..Default::default()
            });
            write_record(&mut out, t + 10, ap(), &gpi).unwrap();
            write_record(&mut out, t + 20, ap(), &att).unwrap();
            write_record(&mut out, t + 30, ap(), &cur).unwrap();
        }
        out
    }

    #[test]
    fn parses_every_record() {
        let log = parse_tlog(&flight());
        assert_eq!(log.records.len(), 4 + 150);
        assert_eq!(log.corrupt, 0);
        assert_eq!(log.records[0].t_us, T0);
    }

    #[test]
    fn corrupt_records_are_skipped_and_counted() {
        let mut b = flight();
        // Break the CRC of the 10th record and put junk in the middle.
        let log = parse_tlog(&b);
        let mut offsets = Vec::new();
        let mut p = 0;
        for _ in 0..12 {
            offsets.push(p);
            p += 8 + frame_len(&b[p + 8..]).unwrap();
        }
        let tenth_end = offsets[10] - 1;
        b[tenth_end] ^= 0xFF;
        let junk: Vec<u8> = (0..37u8).map(|i| i.wrapping_mul(91)).collect();
        let at = offsets[11];
        b.splice(at..at, junk);
        let bad = parse_tlog(&b);
        assert_eq!(bad.records.len(), log.records.len() - 1);
        assert!(bad.corrupt >= 2, "{:?}", bad.problems);
        assert!(bad.problems.iter().any(|p| p.contains("byte")));
        // Truncated file: the cut record is reported.
        let cut = &b[..b.len() - 5];
        let c = parse_tlog(cut);
        assert_eq!(c.records.len(), bad.records.len() - 1);
        assert!(c.problems.iter().any(|p| p.contains("cut short")));
        // Nothing readable.
        assert!(parse_tlog(&[0u8; 100]).records.is_empty());
        assert!(parse_tlog(&[]).records.is_empty());
    }

    #[test]
    fn replay_aligns_by_offset_and_activates_on_the_land_item() {
        let log = parse_tlog(&flight());
        let mut r = TlogTelemetry::new(log, TelemetryConfig::default(), 1.0);
        // Video 0 s = log 1 s.
        let (h, s) = r.advance_to(0.0);
        assert_eq!(h, Health::Ok);
        let s = s.unwrap();
        assert!((s.lat_deg - (51.0 + 9e-5)).abs() < 1e-7, "{}", s.lat_deg);
        assert!(!s.landing_active);
        let (_, s) = r.advance_to(2.5); // log 3.5 s: MISSION_CURRENT 1 = NAV_LAND
        assert!(s.unwrap().landing_active);
        // Past the end of the log: stale then silent, never a sample.
        let (h, s) = r.advance_to(5.0);
        assert!(matches!(h, Health::Stale { .. }), "{h:?}");
        assert!(s.is_none());
        assert!(matches!(r.advance_to(9.0).0, Health::Silent { .. }));
    }
}
