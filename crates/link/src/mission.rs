//! The mission download and the landing sequence it reveals.
//!
//! [`MissionSync`] runs the MAVLink mission protocol from the reading side:
//! MISSION_REQUEST_LIST → MISSION_COUNT → MISSION_REQUEST_INT(seq) →
//! MISSION_ITEM_INT(seq) … → MISSION_ACK. Every request is resent after a
//! timeout, a bounded number of times; then the download is marked failed and
//! restarted later. Items seen without asking (another ground station
//! downloading, or a recorded log) are learnt too.
//!
//! [`landing_sequences`] finds which sequence numbers are "landing": a
//! `NAV_LAND` item, and (by default) every item after a `DO_LAND_START` up to
//! and including the next `NAV_LAND`.

use std::collections::BTreeMap;

use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMessage, MavMissionResult, MavMissionType, MISSION_ACK_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};
use mavlink::MavHeader;

/// One mission item, as much of it as glidepath needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MissionItem {
    /// Sequence number.
    pub seq: u16,
    /// The command (NAV_WAYPOINT, NAV_LAND, DO_LAND_START, ...).
    pub command: MavCmd,
    /// Latitude, degrees (0 when the item has no position).
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude, metres, in the item's frame.
    pub alt_m: f64,
}

/// Which items count as the landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LandingRule {
    /// The items after a `DO_LAND_START` up to the next `NAV_LAND`; a
    /// `NAV_LAND` without a `DO_LAND_START` before it is a landing by itself.
    #[default]
    AfterLandStart,
    /// Only `NAV_LAND` items.
    LandItemOnly,
}

/// An inclusive range of landing sequence numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LandingSequence {
    /// First landing item.
    pub start: u16,
    /// The `NAV_LAND` item.
    pub land: u16,
}

impl LandingSequence {
    /// Whether `seq` is inside.
    pub fn contains(&self, seq: u16) -> bool {
        seq >= self.start && seq <= self.land
    }
}

/// The landing sequences of a mission, in order.
pub fn landing_sequences(items: &[MissionItem], rule: LandingRule) -> Vec<LandingSequence> {
    let mut out = Vec::new();
    let mut land_start: Option<u16> = None;
    for item in items {
        match item.command {
            MavCmd::MAV_CMD_DO_LAND_START if land_start.is_none() => {
                land_start = Some(item.seq);
            }
            MavCmd::MAV_CMD_NAV_LAND => {
                let start = match (rule, land_start) {
                    (LandingRule::AfterLandStart, Some(s)) => s.saturating_add(1).min(item.seq),
                    _ => item.seq,
                };
                out.push(LandingSequence {
                    start,
                    land: item.seq,
                });
                land_start = None;
            }
            _ => {}
        }
    }
    out
}

/// Where the download stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionPhase {
    /// Nothing asked yet.
    Idle,
    /// MISSION_REQUEST_LIST sent, waiting for MISSION_COUNT.
    WaitCount {
        /// When the last request went out.
        sent_t: f64,
        /// Requests sent so far.
        tries: u32,
    },
    /// Waiting for item `seq`.
    WaitItem {
        /// The item asked for.
        seq: u16,
        /// When the last request went out.
        sent_t: f64,
        /// Requests sent for this item so far.
        tries: u32,
    },
    /// Every item is known.
    Complete,
    /// The autopilot did not answer; the download restarts at `retry_t`.
    Failed {
        /// When to start again.
        retry_t: f64,
    },
}

/// The mission download state machine (pure: it returns the messages to send).
#[derive(Debug, Clone)]
pub struct MissionSync {
    target: Option<(u8, u8)>,
    count: Option<u16>,
    items: BTreeMap<u16, MissionItem>,
    phase: MissionPhase,
    /// Seconds before a request is resent.
    pub retry_s: f64,
    /// Requests per step before the download is marked failed.
    pub max_tries: u32,
    /// Seconds after a failure before starting again.
    pub restart_s: f64,
    events: Vec<String>,
}

impl Default for MissionSync {
    fn default() -> Self {
        Self::new()
    }
}

impl MissionSync {
    /// An empty mission, nothing requested.
    pub fn new() -> Self {
        Self {
            target: None,
            count: None,
            items: BTreeMap::new(),
            phase: MissionPhase::Idle,
            retry_s: 1.0,
            max_tries: 5,
            restart_s: 10.0,
            events: Vec::new(),
        }
    }

    /// The autopilot the requests go to (system, component).
    pub fn set_target(&mut self, system: u8, component: u8) {
        self.target = Some((system, component));
    }

    /// Where the download stands.
    pub fn phase(&self) -> MissionPhase {
        self.phase
    }

    /// Whether every item of the mission is known.
    pub fn is_complete(&self) -> bool {
        matches!(self.count, Some(n) if (0..n).all(|s| self.items.contains_key(&s)))
    }

    /// The item count, once known.
    pub fn count(&self) -> Option<u16> {
        self.count
    }

    /// The known items in order.
    pub fn items(&self) -> Vec<MissionItem> {
        self.items.values().copied().collect()
    }

    /// Messages worth logging since the last call.
    pub fn drain_events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    /// Forgets the mission and starts the download again.
    pub fn restart(&mut self, t: f64) -> Vec<MavMessage> {
        self.count = None;
        self.items.clear();
        self.phase = MissionPhase::Idle;
        self.start(t)
    }

    /// Starts the download unless one is running or complete.
    pub fn start(&mut self, t: f64) -> Vec<MavMessage> {
        match self.phase {
            MissionPhase::WaitCount { .. } | MissionPhase::WaitItem { .. } => Vec::new(),
            MissionPhase::Complete if self.is_complete() => Vec::new(),
            _ => {
                let Some(list) = self.request_list() else {
                    return Vec::new();
                };
                self.phase = MissionPhase::WaitCount {
                    sent_t: t,
                    tries: 1,
                };
                vec![list]
            }
        }
    }

    fn request_list(&self) -> Option<MavMessage> {
        let (target_system, target_component) = self.target?;
        Some(MavMessage::MISSION_REQUEST_LIST(
            MISSION_REQUEST_LIST_DATA {
                target_system,
                target_component,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            },
        ))
    }

    fn request_item(&self, seq: u16) -> Option<MavMessage> {
        let (target_system, target_component) = self.target?;
        Some(MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system,
            target_component,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        }))
    }

    fn ack(&self) -> Option<MavMessage> {
        let (target_system, target_component) = self.target?;
        Some(MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system,
            target_component,
            mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }))
    }

    /// The next missing item from `from` on, if any.
    fn next_missing(&self, from: u16) -> Option<u16> {
        let n = self.count?;
        (from..n).find(|s| !self.items.contains_key(s))
    }

    /// Asks for the next missing item, or finishes.
    fn advance(&mut self, from: u16, t: f64) -> Vec<MavMessage> {
        match self.next_missing(from).or_else(|| self.next_missing(0)) {
            Some(seq) => {
                self.phase = MissionPhase::WaitItem {
                    seq,
                    sent_t: t,
                    tries: 1,
                };
                self.request_item(seq).into_iter().collect()
            }
            None => {
                let was_running = matches!(
                    self.phase,
                    MissionPhase::WaitCount { .. } | MissionPhase::WaitItem { .. }
                );
                self.phase = MissionPhase::Complete;
                self.events
                    .push(format!("mission: {} items known", self.count.unwrap_or(0)));
                if was_running {
                    self.ack().into_iter().collect()
                } else {
                    Vec::new()
                }
            }
        }
    }

    /// Feeds a message from the autopilot; returns the messages to send.
    pub fn on_message(&mut self, _header: &MavHeader, msg: &MavMessage, t: f64) -> Vec<MavMessage> {
        match msg {
            MavMessage::MISSION_COUNT(d) => {
                if d.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
                    return Vec::new();
                }
                if self.count != Some(d.count) {
                    self.items.clear();
                    self.count = Some(d.count);
                }
                match self.phase {
                    MissionPhase::WaitCount { .. } | MissionPhase::WaitItem { .. } => {
                        self.advance(0, t)
                    }
                    _ => {
                        if self.is_complete() {
                            self.phase = MissionPhase::Complete;
                        }
                        Vec::new()
                    }
                }
            }
            MavMessage::MISSION_ITEM_INT(d) => {
                if d.mission_type != MavMissionType::MAV_MISSION_TYPE_MISSION {
                    return Vec::new();
                }
                let item = MissionItem {
                    seq: d.seq,
                    command: d.command,
                    lat_deg: f64::from(d.x) * 1e-7,
                    lon_deg: f64::from(d.y) * 1e-7,
                    alt_m: f64::from(d.z),
                };
                self.on_item(item, t)
            }
            MavMessage::MISSION_ACK(d) => {
                if d.mission_type == MavMissionType::MAV_MISSION_TYPE_MISSION
                    && d.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                    && matches!(
                        self.phase,
                        MissionPhase::WaitCount { .. } | MissionPhase::WaitItem { .. }
                    )
                {
                    self.events.push(format!(
                        "mission: autopilot refused the download ({:?}); retrying in {} s",
                        d.mavtype, self.restart_s
                    ));
                    self.phase = MissionPhase::Failed {
                        retry_t: t + self.restart_s,
                    };
                }
                Vec::new()
            }
            _ => Vec::new(),
        }
    }

    fn on_item(&mut self, item: MissionItem, t: f64) -> Vec<MavMessage> {
        match self.count {
            Some(n) if item.seq < n => {}
            Some(n) => {
                self.events.push(format!(
                    "mission: item {} ignored, the mission has {n} items",
                    item.seq
                ));
                return Vec::new();
            }
            // Count unknown: keep it, the count may come later.
            None => {}
        }
        self.items.insert(item.seq, item);
        match self.phase {
            MissionPhase::WaitItem { seq, .. } if self.items.contains_key(&seq) => {
                self.advance(seq.saturating_add(1), t)
            }
            MissionPhase::WaitItem { .. } | MissionPhase::WaitCount { .. } => Vec::new(),
            _ => {
                if self.is_complete() && self.phase != MissionPhase::Complete {
                    self.phase = MissionPhase::Complete;
                    self.events.push(format!(
                        "mission: {} items known (seen on the link)",
                        self.count.unwrap_or(0)
                    ));
                }
                Vec::new()
            }
        }
    }

    /// Resends on timeout and restarts after a failure; returns the messages to send.
    pub fn tick(&mut self, t: f64) -> Vec<MavMessage> {
        match self.phase {
            MissionPhase::WaitCount { sent_t, tries } if t - sent_t >= self.retry_s => {
                if tries >= self.max_tries {
                    self.fail(t, "no MISSION_COUNT");
                    return Vec::new();
                }
                self.phase = MissionPhase::WaitCount {
                    sent_t: t,
                    tries: tries + 1,
                };
                self.request_list().into_iter().collect()
            }
            MissionPhase::WaitItem { seq, sent_t, tries } if t - sent_t >= self.retry_s => {
                if tries >= self.max_tries {
                    self.fail(t, &format!("no MISSION_ITEM_INT {seq}"));
                    return Vec::new();
                }
                self.phase = MissionPhase::WaitItem {
                    seq,
                    sent_t: t,
                    tries: tries + 1,
                };
                self.request_item(seq).into_iter().collect()
            }
            MissionPhase::Failed { retry_t } if t >= retry_t => {
                self.phase = MissionPhase::Idle;
                self.start(t)
            }
            _ => Vec::new(),
        }
    }

    fn fail(&mut self, t: f64, what: &str) {
        self.events.push(format!(
            "mission: {what} after {} requests; the landing waypoint is unknown, retrying in {} s",
            self.max_tries, self.restart_s
        ));
        self.phase = MissionPhase::Failed {
            retry_t: t + self.restart_s,
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{MavFrame, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA};

    fn item(seq: u16, command: MavCmd) -> MissionItem {
        MissionItem {
            seq,
            command,
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
        }
    }

    fn item_msg(seq: u16, command: MavCmd) -> MavMessage {
        MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq,
            command,
            x: 515_000_000,
            y: -12_000_000,
            z: 100.0,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        })
    }

    fn count_msg(count: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            ..Default::default()
        })
    }

    #[test]
    fn land_item_alone_is_a_landing() {
        let items = [
            item(0, MavCmd::MAV_CMD_NAV_WAYPOINT),
            item(1, MavCmd::MAV_CMD_NAV_WAYPOINT),
            item(2, MavCmd::MAV_CMD_NAV_LAND),
        ];
        let l = landing_sequences(&items, LandingRule::AfterLandStart);
        assert_eq!(l, vec![LandingSequence { start: 2, land: 2 }]);
        assert!(!l[0].contains(1));
        assert!(l[0].contains(2));
    }

    #[test]
    fn items_after_do_land_start_are_landing() {
        let items = [
            item(0, MavCmd::MAV_CMD_NAV_WAYPOINT),
            item(1, MavCmd::MAV_CMD_DO_LAND_START),
            item(2, MavCmd::MAV_CMD_NAV_WAYPOINT),
            item(3, MavCmd::MAV_CMD_NAV_WAYPOINT),
            item(4, MavCmd::MAV_CMD_NAV_LAND),
            item(5, MavCmd::MAV_CMD_DO_LAND_START),
            item(6, MavCmd::MAV_CMD_NAV_LAND),
        ];
        let l = landing_sequences(&items, LandingRule::AfterLandStart);
        assert_eq!(
            l,
            vec![
                LandingSequence { start: 2, land: 4 },
                LandingSequence { start: 6, land: 6 }
            ]
        );
        let only = landing_sequences(&items, LandingRule::LandItemOnly);
        assert_eq!(
            only,
            vec![
                LandingSequence { start: 4, land: 4 },
                LandingSequence { start: 6, land: 6 }
            ]
        );
    }

    #[test]
    fn download_requests_every_item_then_acks() {
        let h = MavHeader::default();
        let mut m = MissionSync::new();
        assert!(m.start(0.0).is_empty(), "no target: nothing can be sent");
        m.set_target(1, 1);
        let out = m.start(0.0);
        assert!(matches!(out[..], [MavMessage::MISSION_REQUEST_LIST(_)]));
        let out = m.on_message(&h, &count_msg(3), 0.1);
        assert!(matches!(&out[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 0));
        let out = m.on_message(&h, &item_msg(0, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.2);
        assert!(matches!(&out[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 1));
        let out = m.on_message(&h, &item_msg(1, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.3);
        assert!(matches!(&out[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 2));
        assert!(!m.is_complete());
        let out = m.on_message(&h, &item_msg(2, MavCmd::MAV_CMD_NAV_LAND), 0.4);
        assert!(matches!(&out[..], [MavMessage::MISSION_ACK(_)]));
        assert!(m.is_complete());
        assert_eq!(m.phase(), MissionPhase::Complete);
        assert_eq!(m.items()[2].command, MavCmd::MAV_CMD_NAV_LAND);
        assert!((m.items()[0].lat_deg - 51.5).abs() < 1e-9);
    }

    #[test]
    fn lost_requests_are_resent_then_fail_then_restart() {
        let h = MavHeader::default();
        let mut m = MissionSync::new();
        m.set_target(1, 1);
        m.start(0.0);
        assert!(m.tick(0.5).is_empty(), "not yet timed out");
        assert_eq!(m.tick(1.0).len(), 1, "request list resent");
        m.on_message(&h, &count_msg(2), 1.1);
        // item 0 never comes: resent up to max_tries, then failed.
        let mut resent = 0;
        let mut t = 1.1;
        for _ in 0..10 {
            t += 1.0;
            resent += m.tick(t).len();
        }
        assert_eq!(resent as u32, m.max_tries - 1);
        assert!(matches!(m.phase(), MissionPhase::Failed { .. }));
        assert!(m
            .drain_events()
            .iter()
            .any(|e| e.contains("no MISSION_ITEM_INT 0")));
        // After restart_s the download starts again.
        let out = m.tick(t + m.restart_s);
        assert!(matches!(out[..], [MavMessage::MISSION_REQUEST_LIST(_)]));
    }

    #[test]
    fn items_seen_without_asking_are_learnt() {
        let h = MavHeader::default();
        let mut m = MissionSync::new();
        m.on_message(&h, &count_msg(2), 0.0);
        m.on_message(&h, &item_msg(1, MavCmd::MAV_CMD_NAV_LAND), 0.1);
        assert!(!m.is_complete());
        m.on_message(&h, &item_msg(0, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.2);
        assert!(m.is_complete());
        // An item beyond the count is ignored with a message.
        m.on_message(&h, &item_msg(7, MavCmd::MAV_CMD_NAV_LAND), 0.3);
        assert_eq!(m.items().len(), 2);
    }

    #[test]
    fn duplicate_and_out_of_order_items_do_not_confuse_the_download() {
        let h = MavHeader::default();
        let mut m = MissionSync::new();
        m.set_target(1, 1);
        m.start(0.0);
        m.on_message(&h, &count_msg(3), 0.1);
        // Item 2 arrives early (someone else asked), then item 0 twice.
        assert!(m
            .on_message(&h, &item_msg(2, MavCmd::MAV_CMD_NAV_LAND), 0.2)
            .is_empty());
        let out = m.on_message(&h, &item_msg(0, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.3);
        assert!(matches!(&out[..], [MavMessage::MISSION_REQUEST_INT(r)] if r.seq == 1));
        assert!(m
            .on_message(&h, &item_msg(0, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.35)
            .is_empty());
        let out = m.on_message(&h, &item_msg(1, MavCmd::MAV_CMD_NAV_WAYPOINT), 0.4);
        assert!(matches!(&out[..], [MavMessage::MISSION_ACK(_)]));
        assert!(m.is_complete());
    }
}
