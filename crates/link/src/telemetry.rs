//! The autopilot's state, learnt from MAVLink messages and X-Plane records.
//!
//! [`TelemetryState`] is a pure state machine: [`TelemetryState::ingest`] takes
//! one message with its receive time (seconds on the live clock) and returns
//! the messages to send back (mission requests); [`TelemetryState::sample`]
//! says what is known at a given time and how fresh it is. No sockets, so every
//! rule is unit-tested with crafted messages.
//!
//! Rules:
//! - The autopilot is the first system whose HEARTBEAT names a real autopilot
//!   (or the one given in [`TelemetryConfig::target_system`]); messages from
//!   other systems (ground stations, other vehicles) are counted and ignored.
//! - GLOBAL_POSITION_INT and ATTITUDE carry the autopilot's boot time; one that
//!   is older than the last accepted is out of order and dropped (a jump back of
//!   more than 10 s is a reboot and accepted). Receive times that go backwards
//!   are dropped too.
//! - Invalid values (latitude outside ±90°, the 0,0 "no fix" position, NaN
//!   angles) are counted and dropped.
//! - A sample is only given while position and attitude are both younger than
//!   [`TelemetryConfig::stale_after_s`]; the link is *silent* when nothing came
//!   from the aircraft for [`TelemetryConfig::silent_after_s`].
//! - `landing_active` is true while MISSION_CURRENT's sequence number is inside
//!   a landing sequence of the downloaded mission ([`crate::mission`]); without
//!   a complete mission it is false (the monitor stays in STANDBY).

use mavlink::dialects::ardupilotmega::{MavAutopilot, MavMessage, MavType};
use mavlink::MavHeader;

use crate::mission::{landing_sequences, LandingRule, LandingSequence, MissionSync};
use crate::xplane::XPlaneData;

/// How the monitor is activated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activation {
    /// From the mission: the current waypoint is inside a landing sequence.
    Mission,
    /// Always active (no autopilot mission, e.g. X-Plane alone).
    Always,
    /// Within `within_m` metres (Haversine) of the landing point.
    Distance {
        /// Landing point latitude, degrees.
        lat_deg: f64,
        /// Landing point longitude, degrees.
        lon_deg: f64,
        /// Activation radius, metres.
        within_m: f64,
    },
}

/// Settings of [`TelemetryState`].
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryConfig {
    /// Position or attitude older than this is stale, seconds.
    pub stale_after_s: f64,
    /// Nothing from the aircraft for this long: the link is silent, seconds.
    pub silent_after_s: f64,
    /// Which mission items are the landing.
    pub landing_rule: LandingRule,
    /// How the monitor is activated.
    pub activation: Activation,
    /// Only listen to this system id (otherwise the first autopilot heard).
    pub target_system: Option<u8>,
    /// Download the mission when the autopilot is found.
    pub request_mission: bool,
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        Self {
            stale_after_s: 1.0,
            silent_after_s: 3.0,
            landing_rule: LandingRule::AfterLandStart,
            activation: Activation::Mission,
            target_system: None,
            request_mission: true,
        }
    }
}

/// The state at a time, as the monitor wants it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSample {
    /// When the older of position and attitude was received, seconds (live clock).
    pub time_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_m: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Heading (true), degrees in [0, 360).
    pub heading_deg: f64,
    /// Ground speed, m/s, if known.
    pub ground_speed_mps: Option<f64>,
    /// Track over ground, degrees, if known (needs some speed).
    pub track_deg: Option<f64>,
    /// Whether the monitor should be active.
    pub landing_active: bool,
    /// The autopilot's current mission item, if known.
    pub mission_seq: Option<u16>,
}

/// How fresh the telemetry is at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Health {
    /// Nothing usable received yet.
    NoData,
    /// Position and attitude are fresh.
    Ok,
    /// Something is older than the stale limit.
    Stale {
        /// Age of the oldest needed part, seconds.
        age_s: f64,
    },
    /// Nothing at all from the aircraft for a while.
    Silent {
        /// Seconds since the last message.
        since_s: f64,
    },
}

impl Health {
    /// A short word for logs and JSON.
    pub fn word(&self) -> &'static str {
        match self {
            Health::NoData => "no_data",
            Health::Ok => "ok",
            Health::Stale { .. } => "stale",
            Health::Silent { .. } => "silent",
        }
    }
}

/// What happened to the messages fed so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Messages used.
    pub accepted: u64,
    /// Messages from other systems or components.
    pub other_system: u64,
    /// Messages older than one already used (or with a receive time going back).
    pub out_of_order: u64,
    /// Messages with impossible values.
    pub invalid: u64,
    /// Telemetry before the autopilot's first heartbeat.
    pub before_heartbeat: u64,
}

#[derive(Debug, Clone, Copy)]
struct Position {
    t: f64,
    boot_ms: Option<u32>,
    lat: f64,
    lon: f64,
    alt: f64,
    /// North and east velocity, m/s.
    vel: Option<(f64, f64)>,
}

#[derive(Debug, Clone, Copy)]
struct Attitude {
    t: f64,
    boot_ms: Option<u32>,
    roll: f64,
    pitch: f64,
    heading: f64,
}

#[derive(Debug, Clone, Copy)]
struct Speed {
    t: f64,
    ground_speed: f64,
    track: Option<f64>,
}

/// A jump back in boot time larger than this is a reboot, not reordering.
const REBOOT_JUMP_MS: u32 = 10_000;
/// Track is only meaningful above this ground speed, m/s.
const MIN_TRACK_SPEED: f64 = 2.0;

/// The aircraft's state learnt from the link.
#[derive(Debug, Clone)]
pub struct TelemetryState {
    cfg: TelemetryConfig,
    target: Option<(u8, u8)>,
    last_rx_t: Option<f64>,
    last_heartbeat_t: Option<f64>,
    pos: Option<Position>,
    att: Option<Attitude>,
    speed: Option<Speed>,
    mission_seq: Option<u16>,
    mission_total: Option<u16>,
    mission_id: Option<u32>,
    mission: MissionSync,
    landing: Vec<LandingSequence>,
    was_landing: bool,
    counters: Counters,
    events: Vec<String>,
}

fn wrap360(deg: f64) -> f64 {
    let d = deg.rem_euclid(360.0);
    if d >= 360.0 {
        0.0
    } else {
        d
    }
}

/// Whether `new` is older than `old` on a boot clock, allowing for a reboot.
fn older(new: u32, old: u32) -> bool {
    new <= old && old - new <= REBOOT_JUMP_MS
}

impl TelemetryState {
    /// An empty state.
    pub fn new(cfg: TelemetryConfig) -> Self {
        Self {
            cfg,
            target: None,
            last_rx_t: None,
            last_heartbeat_t: None,
            pos: None,
            att: None,
            speed: None,
            mission_seq: None,
            mission_total: None,
            mission_id: None,
            mission: MissionSync::new(),
            landing: Vec::new(),
            was_landing: false,
            counters: Counters::default(),
            events: Vec::new(),
        }
    }

    /// The settings.
    pub fn config(&self) -> &TelemetryConfig {
        &self.cfg
    }

    /// The autopilot (system, component), once heard.
    pub fn target(&self) -> Option<(u8, u8)> {
        self.target
    }

    /// What happened to the messages so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The mission download.
    pub fn mission(&self) -> &MissionSync {
        &self.mission
    }

    /// The landing sequences of the known mission.
    pub fn landing_sequences(&self) -> &[LandingSequence] {
        &self.landing
    }

    /// Messages worth logging since the last call.
    pub fn drain_events(&mut self) -> Vec<String> {
        let mut ev = std::mem::take(&mut self.events);
        ev.extend(self.mission.drain_events());
        ev
    }

    fn rx(&mut self, t: f64) -> bool {
        if let Some(last) = self.last_rx_t {
            if t < last {
                self.counters.out_of_order += 1;
                return false;
            }
        }
        self.last_rx_t = Some(t);
        true
    }

    fn refresh_landing(&mut self) {
        if self.mission.is_complete() {
            self.landing = landing_sequences(&self.mission.items(), self.cfg.landing_rule);
            if self.landing.is_empty() {
                self.events
                    .push("mission: no NAV_LAND item; the monitor will stay in STANDBY".into());
            } else {
                let l: Vec<String> = self
                    .landing
                    .iter()
                    .map(|s| format!("{}..={}", s.start, s.land))
                    .collect();
                self.events
                    .push(format!("mission: landing sequence {}", l.join(", ")));
            }
        } else {
            self.landing.clear();
        }
    }

    /// Feeds one MAVLink message received at `t` seconds; returns the messages to send.
    pub fn ingest(&mut self, header: &MavHeader, msg: &MavMessage, t: f64) -> Vec<MavMessage> {
        if !t.is_finite() {
            self.counters.invalid += 1;
            return Vec::new();
        }
        if let MavMessage::HEARTBEAT(hb) = msg {
            if self.target.is_none()
                && hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
                && hb.mavtype != MavType::MAV_TYPE_GCS
                && self
                    .cfg
                    .target_system
                    .is_none_or(|s| u32::from(s) == header.system_id)
            {
                if let Ok(sys) = u8::try_from(header.system_id) {
                    self.target = Some((sys, header.component_id));
                    self.mission.set_target(sys, header.component_id);
                }
                self.events.push(format!(
                    "autopilot found: system {} component {} ({:?}, {:?})",
                    header.system_id, header.component_id, hb.autopilot, hb.mavtype
                ));
            }
        }
        let Some((sys, comp)) = self.target else {
            if !matches!(msg, MavMessage::HEARTBEAT(_)) {
                self.counters.before_heartbeat += 1;
            }
            return Vec::new();
        };
        if header.system_id != u32::from(sys) || header.component_id != comp {
            self.counters.other_system += 1;
            return Vec::new();
        }
        if !self.rx(t) {
            return Vec::new();
        }
        let mut out = Vec::new();
        match msg {
            MavMessage::HEARTBEAT(_) => {
                let first = self.last_heartbeat_t.is_none();
                self.last_heartbeat_t = Some(t);
                self.counters.accepted += 1;
                if first && self.cfg.request_mission {
                    out.extend(self.mission.start(t));
                }
            }
            MavMessage::GLOBAL_POSITION_INT(d) => {
                let lat = f64::from(d.lat) * 1e-7;
                let lon = f64::from(d.lon) * 1e-7;
                if !(-90.0..=90.0).contains(&lat)
                    || !(-180.0..=180.0).contains(&lon)
                    || (d.lat == 0 && d.lon == 0)
                {
                    self.counters.invalid += 1;
                    return out;
                }
                if let Some(Position {
                    boot_ms: Some(prev),
                    ..
                }) = self.pos
                {
                    if older(d.time_boot_ms, prev) {
                        self.counters.out_of_order += 1;
                        return out;
                    }
                }
                let vn = f64::from(d.vx) / 100.0;
                let ve = f64::from(d.vy) / 100.0;
                self.pos = Some(Position {
                    t,
                    boot_ms: Some(d.time_boot_ms),
                    lat,
                    lon,
                    alt: f64::from(d.alt) / 1000.0,
                    vel: Some((vn, ve)),
                });
                self.counters.accepted += 1;
            }
            MavMessage::ATTITUDE(d) => {
                let (roll, pitch, yaw) = (
                    f64::from(d.roll).to_degrees(),
                    f64::from(d.pitch).to_degrees(),
                    f64::from(d.yaw).to_degrees(),
                );
                if !(roll.is_finite() && pitch.is_finite() && yaw.is_finite())
                    || roll.abs() > 180.0
                    || pitch.abs() > 90.0
                {
                    self.counters.invalid += 1;
                    return out;
                }
                if let Some(Attitude {
                    boot_ms: Some(prev),
                    ..
                }) = self.att
                {
                    if older(d.time_boot_ms, prev) {
                        self.counters.out_of_order += 1;
                        return out;
                    }
                }
                self.att = Some(Attitude {
                    t,
                    boot_ms: Some(d.time_boot_ms),
                    roll,
                    pitch,
                    heading: wrap360(yaw),
                });
                self.counters.accepted += 1;
            }
            MavMessage::VFR_HUD(d) => {
                let gs = f64::from(d.groundspeed);
                if !gs.is_finite() || gs < 0.0 {
                    self.counters.invalid += 1;
                    return out;
                }
                self.speed = Some(Speed {
                    t,
                    ground_speed: gs,
                    track: None,
                });
                self.counters.accepted += 1;
            }
            MavMessage::MISSION_CURRENT(d) => {
                self.counters.accepted += 1;
                let changed_total = d.total != 0
                    && self.mission.count().is_some_and(|n| n != d.total)
                    && self.mission_total != Some(d.total);
                let changed_id =
                    d.mission_id != 0 && self.mission_id.is_some_and(|id| id != d.mission_id);
                if d.total != 0 {
                    self.mission_total = Some(d.total);
                }
                if d.mission_id != 0 {
                    self.mission_id = Some(d.mission_id);
                }
                if changed_total || changed_id {
                    self.events.push(format!(
                        "mission changed on the autopilot ({} items); downloading again",
                        d.total
                    ));
                    if self.cfg.request_mission {
                        out.extend(self.mission.restart(t));
                    }
                    self.refresh_landing();
                }
                if self.mission_seq != Some(d.seq) {
                    self.events.push(format!("current mission item {}", d.seq));
                }
                self.mission_seq = Some(d.seq);
            }
            MavMessage::MISSION_COUNT(_)
            | MavMessage::MISSION_ITEM_INT(_)
            | MavMessage::MISSION_ACK(_) => {
                let was_complete = self.mission.is_complete();
                out.extend(self.mission.on_message(header, msg, t));
                self.counters.accepted += 1;
                if self.mission.is_complete() != was_complete
                    || (self.mission.is_complete() && matches!(msg, MavMessage::MISSION_COUNT(_)))
                {
                    self.refresh_landing();
                }
            }
            _ => {}
        }
        let now_landing = self.landing_now();
        if now_landing != self.was_landing {
            self.events.push(if now_landing {
                "landing sequence reached: monitor active".into()
            } else {
                "left the landing sequence: monitor in STANDBY".into()
            });
            self.was_landing = now_landing;
        }
        out
    }

    /// Feeds one X-Plane DATA packet received at `t` seconds.
    pub fn ingest_xplane(&mut self, d: &XPlaneData, t: f64) {
        if !t.is_finite() || !self.rx(t) {
            return;
        }
        let mut used = false;
        if let (Some(lat), Some(lon), Some(alt)) = (d.lat_deg, d.lon_deg, d.alt_m) {
            self.pos = Some(Position {
                t,
                boot_ms: None,
                lat,
                lon,
                alt,
                vel: None,
            });
            used = true;
        }
        if let (Some(roll), Some(pitch), Some(heading)) = (d.roll_deg, d.pitch_deg, d.heading_deg) {
            self.att = Some(Attitude {
                t,
                boot_ms: None,
                roll,
                pitch,
                heading: wrap360(heading),
            });
            used = true;
        }
        if let Some(gs) = d.ground_speed_mps {
            self.speed = Some(Speed {
                t,
                ground_speed: gs,
                track: d.track_deg.map(wrap360),
            });
            used = true;
        }
        if used {
            self.counters.accepted += 1;
        } else {
            self.counters.invalid += 1;
        }
    }

    /// Periodic work (mission request timeouts); returns the messages to send.
    pub fn tick(&mut self, t: f64) -> Vec<MavMessage> {
        if !self.cfg.request_mission {
            return Vec::new();
        }
        let was_complete = self.mission.is_complete();
        let out = self.mission.tick(t);
        if self.mission.is_complete() != was_complete {
            self.refresh_landing();
        }
        out
    }

    fn landing_now(&self) -> bool {
        match self.cfg.activation {
            Activation::Always => true,
            Activation::Mission => self
                .mission_seq
                .is_some_and(|s| self.landing.iter().any(|l| l.contains(s))),
            Activation::Distance {
                lat_deg,
                lon_deg,
                within_m,
            } => self.pos.is_some_and(|p| {
                glidepath_geo::haversine_m(p.lat, p.lon, lat_deg, lon_deg) <= within_m
            }),
        }
    }

    /// The link's health at `t`.
    pub fn health(&self, t: f64) -> Health {
        let Some(last) = self.last_rx_t else {
            return Health::NoData;
        };
        let since = t - last;
        if since > self.cfg.silent_after_s {
            return Health::Silent { since_s: since };
        }
        match (self.pos, self.att) {
            (Some(p), Some(a)) => {
                let age = (t - p.t).max(t - a.t);
                if age > self.cfg.stale_after_s {
                    Health::Stale { age_s: age }
                } else {
                    Health::Ok
                }
            }
            _ => Health::NoData,
        }
    }

    /// The health and, only when healthy, the sample at `t`.
    pub fn sample(&self, t: f64) -> (Health, Option<LinkSample>) {
        let health = self.health(t);
        if health != Health::Ok {
            return (health, None);
        }
        let (Some(p), Some(a)) = (self.pos, self.att) else {
            return (Health::NoData, None);
        };
        let fresh_speed = self.speed.filter(|s| t - s.t <= self.cfg.stale_after_s);
        let (ground_speed, track) = match p.vel {
            Some((vn, ve)) => {
                let gs = vn.hypot(ve);
                let track = (gs >= MIN_TRACK_SPEED).then(|| wrap360(ve.atan2(vn).to_degrees()));
                (Some(gs), track)
            }
            None => (
                fresh_speed.map(|s| s.ground_speed),
                fresh_speed.and_then(|s| s.track),
            ),
        };
        (
            health,
            Some(LinkSample {
                time_s: p.t.min(a.t),
                lat_deg: p.lat,
                lon_deg: p.lon,
                alt_m: p.alt,
                roll_deg: a.roll,
                pitch_deg: a.pitch,
                heading_deg: a.heading,
                ground_speed_mps: ground_speed.or(fresh_speed.map(|s| s.ground_speed)),
                track_deg: track,
                landing_active: self.landing_now(),
                mission_seq: self.mission_seq,
            }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        MavCmd, MavMissionType, ATTITUDE_DATA, GLOBAL_POSITION_INT_DATA, HEARTBEAT_DATA,
        MISSION_COUNT_DATA, MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA,
    };

    fn ap() -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        }
    }

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavtype: MavType::MAV_TYPE_FIXED_WING,
            ..Default::default()
        })
    }

    fn gcs_hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            mavtype: MavType::MAV_TYPE_GCS,
            ..Default::default()
        })
    }

    fn gpi(boot_ms: u32, lat: f64, lon: f64) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: boot_ms,
            lat: (lat * 1e7) as i32,
            lon: (lon * 1e7) as i32,
            alt: 120_000,
            vx: 2000,
            vy: 0,
            ..Default::default()
        })
    }

    fn att(boot_ms: u32, yaw_deg: f32) -> MavMessage {
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: boot_ms,
            roll: 0.05,
            pitch: -0.05,
            yaw: yaw_deg.to_radians(),
            ..Default::default()
        })
    }

    fn current(seq: u16) -> MavMessage {
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq,
            ..Default::default()
        })
    }

    fn feed_mission(s: &mut TelemetryState, cmds: &[MavCmd], t: f64) {
        s.ingest(
            &ap(),
            &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: cmds.len() as u16,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                ..Default::default()
            }),
            t,
        );
        for (i, c) in cmds.iter().enumerate() {
            s.ingest(
                &ap(),
                &MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    seq: i as u16,
                    command: *c,
                    x: 515_000_000,
                    y: 1,
                    ..Default::default()
                }),
                t,
            );
        }
    }

    #[test]
    fn heartbeat_locks_the_autopilot_and_asks_for_the_mission() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        let gcs = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        assert!(s.ingest(&gcs, &gcs_hb(), 0.0).is_empty());
        assert_eq!(s.target(), None, "a ground station is not the autopilot");
        let out = s.ingest(&ap(), &hb(), 0.1);
        assert_eq!(s.target(), Some((1, 1)));
        assert!(matches!(&out[..], [MavMessage::MISSION_REQUEST_LIST(r)] if r.target_system == 1));
        // Positions from the GCS system are ignored.
        s.ingest(&gcs, &gpi(10, 51.0, -1.0), 0.2);
        assert_eq!(s.counters().other_system, 1);
    }

    #[test]
    fn sample_needs_fresh_position_and_attitude() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &gpi(100, 51.0, -1.0), 0.0);
        assert_eq!(s.counters().before_heartbeat, 1);
        s.ingest(&ap(), &hb(), 0.0);
        s.ingest(&ap(), &gpi(100, 51.0, -1.0), 0.1);
        assert_eq!(s.sample(0.1).0, Health::NoData, "no attitude yet");
        s.ingest(&ap(), &att(110, 254.0), 0.2);
        let (h, smp) = s.sample(0.3);
        assert_eq!(h, Health::Ok);
        let smp = smp.unwrap();
        assert!((smp.lat_deg - 51.0).abs() < 1e-6);
        assert!((smp.alt_m - 120.0).abs() < 1e-9);
        assert!((smp.heading_deg - 254.0).abs() < 1e-3);
        assert_eq!(smp.time_s, 0.1, "the older of the two receive times");
        assert!((smp.ground_speed_mps.unwrap() - 20.0).abs() < 1e-9);
        assert!(smp.track_deg.unwrap().abs() < 1e-9, "moving north");
        // 1.5 s later nothing new: stale, no sample.
        let (h, smp) = s.sample(1.6);
        assert!(matches!(h, Health::Stale { .. }), "{h:?}");
        assert!(smp.is_none());
        // 4 s later: silent.
        assert!(matches!(s.sample(4.0).0, Health::Silent { .. }));
    }

    #[test]
    fn out_of_order_and_invalid_messages_are_dropped() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        s.ingest(&ap(), &gpi(20_000, 51.0, -1.0), 0.1);
        s.ingest(&ap(), &gpi(15_000, 52.0, -1.0), 0.2); // older boot time: reordered
        s.ingest(&ap(), &gpi(25_000, 0.0, 0.0), 0.3); // no fix
        s.ingest(&ap(), &gpi(26_000, 95.0, 0.5), 0.4); // impossible latitude
        s.ingest(
            &ap(),
            &MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: 26_000,
                roll: f32::NAN,
                ..Default::default()
            }),
            0.4,
        );
        s.ingest(&ap(), &att(26_000, 10.0), 0.45);
        s.ingest(&ap(), &att(27_000, 20.0), 0.35); // receive time going back
        let c = s.counters();
        assert_eq!(c.out_of_order, 2);
        assert_eq!(c.invalid, 3);
        let smp = s.sample(0.5).1.unwrap();
        assert!((smp.lat_deg - 51.0).abs() < 1e-6, "kept the in-order fix");
        assert!((smp.heading_deg - 10.0).abs() < 1e-3);
        // A reboot (boot time far back) is accepted.
        s.ingest(&ap(), &gpi(100, 51.1, -1.0), 0.6);
        assert!((s.sample(0.6).1.unwrap().lat_deg - 51.1).abs() < 1e-6);
    }

    #[test]
    fn landing_active_follows_the_current_item() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        s.ingest(&ap(), &gpi(100, 51.0, -1.0), 0.0);
        s.ingest(&ap(), &att(100, 0.0), 0.0);
        s.ingest(&ap(), &current(3), 0.0);
        assert!(
            !s.sample(0.0).1.unwrap().landing_active,
            "mission unknown: never active"
        );
        feed_mission(
            &mut s,
            &[
                MavCmd::MAV_CMD_NAV_TAKEOFF,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                MavCmd::MAV_CMD_DO_LAND_START,
                MavCmd::MAV_CMD_NAV_WAYPOINT,
                MavCmd::MAV_CMD_NAV_LAND,
            ],
            0.1,
        );
        assert_eq!(
            s.landing_sequences(),
            &[LandingSequence { start: 3, land: 4 }]
        );
        assert!(s.sample(0.1).1.unwrap().landing_active);
        s.ingest(&ap(), &current(1), 0.2);
        assert!(!s.sample(0.2).1.unwrap().landing_active);
        s.ingest(&ap(), &current(4), 0.3);
        let smp = s.sample(0.3).1.unwrap();
        assert!(smp.landing_active);
        assert_eq!(smp.mission_seq, Some(4));
        let ev = s.drain_events();
        assert!(
            ev.iter().any(|e| e.contains("landing sequence 3..=4")),
            "{ev:?}"
        );
        assert!(ev.iter().any(|e| e.contains("monitor active")), "{ev:?}");
    }

    #[test]
    fn a_changed_mission_is_downloaded_again() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        feed_mission(
            &mut s,
            &[MavCmd::MAV_CMD_NAV_WAYPOINT, MavCmd::MAV_CMD_NAV_LAND],
            0.1,
        );
        assert!(s.mission().is_complete());
        let out = s.ingest(
            &ap(),
            &MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: 1,
                total: 5,
                ..Default::default()
            }),
            0.2,
        );
        assert!(matches!(out[..], [MavMessage::MISSION_REQUEST_LIST(_)]));
        assert!(s.landing_sequences().is_empty(), "old landing forgotten");
    }

    #[test]
    fn distance_activation() {
        let cfg = TelemetryConfig {
            activation: Activation::Distance {
                lat_deg: 51.0,
                lon_deg: -1.0,
                within_m: 1000.0,
            },
            ..Default::default()
        };
        let mut s = TelemetryState::new(cfg);
        s.ingest(&ap(), &hb(), 0.0);
        s.ingest(&ap(), &gpi(100, 51.02, -1.0), 0.0); // ~2.2 km
        s.ingest(&ap(), &att(100, 0.0), 0.0);
        assert!(!s.sample(0.0).1.unwrap().landing_active);
        s.ingest(&ap(), &gpi(200, 51.005, -1.0), 0.1); // ~560 m
        assert!(s.sample(0.1).1.unwrap().landing_active);
    }

    #[test]
    fn xplane_feeds_the_same_state() {
        let cfg = TelemetryConfig {
            activation: Activation::Always,
            ..Default::default()
        };
        let mut s = TelemetryState::new(cfg);
        s.ingest_xplane(
            &XPlaneData {
                pitch_deg: Some(-3.0),
                roll_deg: Some(1.0),
                heading_deg: Some(-10.0),
                lat_deg: Some(50.0),
                lon_deg: Some(8.0),
                alt_m: Some(300.0),
                ground_speed_mps: Some(30.0),
                track_deg: Some(355.0),
            },
            1.0,
        );
        let (h, smp) = s.sample(1.2);
        assert_eq!(h, Health::Ok);
        let smp = smp.unwrap();
        assert!((smp.heading_deg - 350.0).abs() < 1e-9);
        assert_eq!(smp.track_deg, Some(355.0));
        assert_eq!(smp.ground_speed_mps, Some(30.0));
        assert!(smp.landing_active);
    }
}
