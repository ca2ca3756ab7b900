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
//!   is older than the last accepted is out of order and dropped. Receive times
//!   that go backwards are dropped too.
//! - Ages are the receiver's: a stamped message is dated by its boot time plus
//!   the smallest receive-minus-boot offset seen (the fastest delivery), so a
//!   message that arrives late is as old as it is, and one already older than
//!   [`TelemetryConfig::stale_after_s`] when it arrives is dropped as stale.
//! - A jump back of more than 10 s in boot time is a reboot only when the new
//!   boot time fits in the silence before it: an autopilot that rebooted cannot
//!   have been up longer than it has been unheard. Then the state learnt before
//!   the reboot is forgotten. Any other jump back (old messages replayed, a
//!   buffer flushed) is stale and dropped.
//! - A position that moved faster than [`MAX_SPEED_MPS`] across the ground or
//!   [`MAX_CLIMB_MPS`] up or down since the last fresh one, or an attitude that
//!   turned faster than [`MAX_RATE_DPS`], is implausible and dropped (X-Plane's
//!   too); against a stale one nothing is measured.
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
    /// Stamped messages already stale when they arrived, or dated before a
    /// reboot that cannot have happened.
    pub stale: u64,
    /// Positions that moved faster than an aircraft can.
    pub implausible: u64,
    /// Autopilot reboots seen.
    pub reboots: u64,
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
/// A rebooted autopilot's boot time may exceed the silence before it by this
/// much (the receiver's and the autopilot's clocks, delivery), seconds.
const REBOOT_SLACK_S: f64 = 1.0;
/// How fast the fastest-delivery offset may creep up, seconds per second: the
/// autopilot's crystal against the receiver's (1000 ppm is far beyond either).
const CLOCK_DRIFT: f64 = 1e-3;
/// Fastest plausible ground speed (Mach 1.2 at sea level), m/s.
pub const MAX_SPEED_MPS: f64 = 400.0;
/// Fastest plausible climb or descent, m/s.
pub const MAX_CLIMB_MPS: f64 = 150.0;
/// What a fix may jump besides (GNSS noise and re-acquisition), metres.
const JUMP_SLACK_M: f64 = 50.0;
/// Fastest plausible turn of roll, pitch or heading (twice an aerobatic
/// roll rate), degrees per second.
pub const MAX_RATE_DPS: f64 = 720.0;
/// What an attitude may jump besides (estimator resets), degrees.
const TURN_SLACK_DEG: f64 = 10.0;

/// The autopilot's boot clock against the receiver's.
#[derive(Debug, Clone, Copy)]
struct BootClock {
    /// Receive time minus boot time, the smallest seen (let creep up by
    /// [`CLOCK_DRIFT`]), seconds.
    offset_s: f64,
    /// The latest boot time seen, and when it was received.
    last_ms: u32,
    last_rx_t: f64,
}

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
    boot: Option<BootClock>,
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
            boot: None,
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

    /// Dates a message stamped `boot_ms` received at `t` on the receiver's
    /// clock (see the module's rules); None when it is stale. The first
    /// message after a reboot is dated at its receipt, and what was learnt
    /// before the reboot is forgotten.
    fn stamp(&mut self, boot_ms: u32, t: f64) -> Option<f64> {
        let boot_s = f64::from(boot_ms) / 1000.0;
        let Some(c) = self.boot.as_mut() else {
            self.boot = Some(BootClock {
                offset_s: t - boot_s,
                last_ms: boot_ms,
                last_rx_t: t,
            });
            return Some(t);
        };
        if boot_ms < c.last_ms && c.last_ms - boot_ms > REBOOT_JUMP_MS {
            let unheard = t - c.last_rx_t;
            if boot_s > unheard + REBOOT_SLACK_S {
                self.counters.stale += 1;
                if self.counters.stale == 1 {
                    self.events.push(format!(
                        "boot time went back {:.1} s to {boot_s:.1} s, but the autopilot was heard {unheard:.1} s ago: \
                         not a reboot; such messages are dropped as stale",
                        f64::from(c.last_ms - boot_ms) / 1000.0
                    ));
                }
                return None;
            }
            self.forget_before_reboot();
            self.boot = Some(BootClock {
                offset_s: t - boot_s,
                last_ms: boot_ms,
                last_rx_t: t,
            });
            return Some(t);
        }
        let dt = (t - c.last_rx_t).max(0.0);
        c.offset_s = (c.offset_s + CLOCK_DRIFT * dt).min(t - boot_s);
        if boot_ms >= c.last_ms {
            c.last_ms = boot_ms;
            c.last_rx_t = t;
        }
        let sent = boot_s + c.offset_s;
        if t - sent > self.cfg.stale_after_s {
            self.counters.stale += 1;
            return None;
        }
        Some(sent)
    }

    /// After a reboot: what was learnt before it is forgotten.
    fn forget_before_reboot(&mut self) {
        self.counters.reboots += 1;
        self.pos = None;
        self.att = None;
        self.speed = None;
        self.events
            .push("the autopilot rebooted: position and attitude learnt again".into());
    }

    /// Whether a fix at (`lat`, `lon`, `alt`) dated `t` is reachable from the
    /// last fresh position; counted when not.
    fn reachable(&mut self, lat: f64, lon: f64, alt: f64, t: f64) -> bool {
        let Some(p) = self.pos.filter(|p| t - p.t <= self.cfg.stale_after_s) else {
            return true;
        };
        let dt = (t - p.t).max(0.0);
        let ground = glidepath_geo::haversine_m(p.lat, p.lon, lat, lon);
        let ok = ground <= MAX_SPEED_MPS * dt + JUMP_SLACK_M
            && (alt - p.alt).abs() <= MAX_CLIMB_MPS * dt + JUMP_SLACK_M;
        if !ok {
            self.implausible(|| {
                format!(
                    "position moved {ground:.0} m and {:.0} m up or down in {dt:.2} s",
                    alt - p.alt
                )
            });
        }
        ok
    }

    /// Whether an attitude dated `t` is reachable from the last fresh one at
    /// [`MAX_RATE_DPS`]; counted when not.
    fn turnable(&mut self, roll: f64, pitch: f64, heading: f64, t: f64) -> bool {
        let Some(a) = self.att.filter(|a| t - a.t <= self.cfg.stale_after_s) else {
            return true;
        };
        let limit = MAX_RATE_DPS * (t - a.t).max(0.0) + TURN_SLACK_DEG;
        let turn = |from: f64, to: f64| (to - from + 180.0).rem_euclid(360.0) - 180.0;
        let ok = turn(a.roll, roll).abs() <= limit
            && (pitch - a.pitch).abs() <= limit
            && turn(a.heading, wrap360(heading)).abs() <= limit;
        if !ok {
            self.implausible(|| format!("attitude turned faster than {MAX_RATE_DPS:.0}°/s"));
        }
        ok
    }

    /// Counts an implausible sample; the first is logged, saying `what`.
    fn implausible(&mut self, what: impl FnOnce() -> String) {
        self.counters.implausible += 1;
        if self.counters.implausible == 1 {
            self.events.push(format!(
                "{}: implausible, dropped (counted from here on)",
                what()
            ));
        }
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
                let Some(sent) = self.stamp(d.time_boot_ms, t) else {
                    return out;
                };
                let alt = f64::from(d.alt) / 1000.0;
                if !self.reachable(lat, lon, alt, sent) {
                    return out;
                }
                let vn = f64::from(d.vx) / 100.0;
                let ve = f64::from(d.vy) / 100.0;
                self.pos = Some(Position {
                    t: sent,
                    boot_ms: Some(d.time_boot_ms),
                    lat,
                    lon,
                    alt,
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
                let Some(sent) = self.stamp(d.time_boot_ms, t) else {
                    return out;
                };
                if !self.turnable(roll, pitch, yaw, sent) {
                    return out;
                }
                self.att = Some(Attitude {
                    t: sent,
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
            // X-Plane sends 0, 0 before a flight is loaded: no fix.
            let fix = (-90.0..=90.0).contains(&lat)
                && (-180.0..=180.0).contains(&lon)
                && alt.is_finite()
                && !(lat == 0.0 && lon == 0.0);
            if !fix {
                self.counters.invalid += 1;
                return;
            }
            if self.reachable(lat, lon, alt, t) {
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
        }
        let angles = (d.roll_deg, d.pitch_deg, d.heading_deg);
        if let (Some(roll), Some(pitch), Some(heading)) = angles {
            if !(roll.is_finite() && pitch.is_finite() && heading.is_finite()) {
                self.counters.invalid += 1;
                return;
            }
            if self.turnable(roll, pitch, heading, t) {
                self.att = Some(Attitude {
                    t,
                    boot_ms: None,
                    roll,
                    pitch,
                    heading: wrap360(heading),
                });
                used = true;
            }
        }
        if let Some(gs) = d.ground_speed_mps.filter(|g| g.is_finite() && *g >= 0.0) {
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
        // A reboot (boot time far back, and no longer than the silence
        // before it) is accepted, and what came before is forgotten.
        s.ingest(&ap(), &gpi(100, 51.0001, -1.0), 0.6);
        assert_eq!(s.counters().reboots, 1);
        assert_eq!(s.sample(0.6).0, Health::NoData, "attitude learnt again");
        s.ingest(&ap(), &att(150, 5.0), 0.65);
        assert!((s.sample(0.65).1.unwrap().lat_deg - 51.0001).abs() < 1e-6);
    }

    /// Position and attitude every 0.1 s from boot time `boot0_ms` on,
    /// received at `t0` on.
    fn stream(s: &mut TelemetryState, boot0_ms: u32, t0: f64, n: u32) {
        for k in 0..n {
            let (ms, t) = (boot0_ms + 100 * k, t0 + 0.1 * f64::from(k));
            s.ingest(&ap(), &gpi(ms, 51.0, -1.0), t);
            s.ingest(&ap(), &att(ms, 10.0), t);
        }
    }

    #[test]
    fn old_messages_replayed_after_a_jump_back_are_stale_not_a_reboot() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        stream(&mut s, 100_000, 100.0, 20);
        assert_eq!(s.sample(101.9).0, Health::Ok);
        // The same messages, 15 s older by their boot time, arrive now and
        // go on arriving: an autopilot heard 0.1 s ago cannot be 85 s up.
        stream(&mut s, 85_000, 102.0, 30);
        let c = s.counters();
        assert_eq!((c.reboots, c.stale), (0, 60), "{c:?}");
        assert!(s.drain_events().iter().any(|e| e.contains("not a reboot")));
        // So the real ones age, and the state goes stale: no sample.
        assert!(matches!(s.sample(104.9), (Health::Stale { .. }, None)));
    }

    #[test]
    fn messages_that_arrive_late_are_as_old_as_they_are() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        stream(&mut s, 1_000, 10.0, 20);
        // Stamped 0.1 s after the last, delivered 0.3 s late: 0.3 s old.
        s.ingest(&ap(), &gpi(3_000, 51.0, -1.0), 12.3);
        s.ingest(&ap(), &att(3_000, 10.0), 12.3);
        match s.sample(12.3).1 {
            Some(smp) => assert!((smp.time_s - 12.0).abs() < 0.02, "{smp:?}"),
            None => panic!("a 0.3 s old sample is fresh"),
        }
        // Stamped 0.1 s later, delivered 5 s late: stale on arrival.
        s.ingest(&ap(), &gpi(3_100, 51.0, -1.0), 17.1);
        assert_eq!(s.counters().stale, 1);
        assert!(s.sample(17.1).1.is_none());
    }

    #[test]
    fn positions_and_turns_faster_than_an_aircraft_are_dropped() {
        let mut s = TelemetryState::new(TelemetryConfig::default());
        s.ingest(&ap(), &hb(), 0.0);
        stream(&mut s, 1_000, 10.0, 5);
        // +10 km of altitude in 0.1 s.
        let high = |ms: u32| {
            MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
                time_boot_ms: ms,
                lat: 510_000_000,
                lon: -10_000_000,
                alt: 10_120_000,
                ..Default::default()
            })
        };
        s.ingest(&ap(), &high(1_500), 10.5);
        // 2 km sideways in 0.1 s.
        s.ingest(&ap(), &gpi(1_600, 51.02, -1.0), 10.6);
        assert_eq!(s.counters().implausible, 2);
        let smp = s.sample(10.6).1.unwrap();
        assert!((smp.alt_m - 120.0).abs() < 1e-9 && (smp.lat_deg - 51.0).abs() < 1e-9);
        // Against a position that is stale nothing is measured.
        s.ingest(&ap(), &high(4_000), 13.0);
        s.ingest(&ap(), &att(4_000, 10.0), 13.0);
        assert!((s.sample(13.0).1.unwrap().alt_m - 10_120.0).abs() < 1e-9);
        // Heading 10° to 190° in 0.1 s; 10° to 350° (20° across north) is fine.
        s.ingest(&ap(), &att(4_100, 190.0), 13.1);
        assert_eq!(s.counters().implausible, 3);
        s.ingest(&ap(), &att(4_200, -10.0), 13.2);
        assert_eq!(s.counters().implausible, 3);
        assert!((s.sample(13.2).1.unwrap().heading_deg - 350.0).abs() < 1e-3);
    }

    #[test]
    fn xplane_without_a_fix_or_with_nan_is_dropped() {
        let mut s = TelemetryState::new(TelemetryConfig {
            activation: Activation::Always,
            ..Default::default()
        });
        let data = XPlaneData {
            pitch_deg: Some(-3.0),
            roll_deg: Some(1.0),
            heading_deg: Some(90.0),
            lat_deg: Some(0.0),
            lon_deg: Some(0.0),
            alt_m: Some(300.0),
            ground_speed_mps: Some(30.0),
            track_deg: Some(90.0),
        };
        s.ingest_xplane(&data, 1.0);
        let nan = XPlaneData {
            lat_deg: Some(50.0),
            lon_deg: Some(8.0),
            roll_deg: Some(f64::NAN),
            ..data
        };
        s.ingest_xplane(&nan, 1.1);
        assert_eq!(s.counters().invalid, 2);
        assert!(s.sample(1.1).1.is_none());
        // Far from a fresh one: implausible.
        s.ingest_xplane(
            &XPlaneData {
                roll_deg: Some(1.0),
                ..nan
            },
            1.2,
        );
        assert!(s.sample(1.2).1.is_some());
        s.ingest_xplane(
            &XPlaneData {
                roll_deg: Some(1.0),
                lat_deg: Some(51.0),
                ..nan
            },
            1.3,
        );
        assert_eq!(s.counters().implausible, 1);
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
        // ~560 m, 20 s later.
        s.ingest(&ap(), &gpi(20_100, 51.005, -1.0), 20.0);
        s.ingest(&ap(), &att(20_100, 0.0), 20.0);
        assert!(s.sample(20.0).1.unwrap().landing_active);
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
