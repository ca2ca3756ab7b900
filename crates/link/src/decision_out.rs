//! The decision back to the autopilot (pure: it returns the messages to send).
//!
//! - A STATUSTEXT on every change of decision (and for link warnings).
//! - NAMED_VALUE_FLOAT `gp_count` (the counter), `gp_conf` (detection
//!   confidence) and `gp_dec` (0 STANDBY, 1 LAND, 2 ABORT), at most every
//!   [`DecisionOutConfig::values_interval_s`].
//! - On a change into ABORT, when [`DecisionOutConfig::allow_go_around`]:
//!   COMMAND_LONG `MAV_CMD_DO_GO_AROUND`, resent every
//!   [`DecisionOutConfig::retry_interval_s`] with the confirmation field
//!   counting up, until a COMMAND_ACK for it arrives or
//!   [`DecisionOutConfig::max_attempts`] were sent. Every step is logged.

use glidepath_io::Decision;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMessage, MavResult, MavSeverity, COMMAND_LONG_DATA, NAMED_VALUE_FLOAT_DATA,
    STATUSTEXT_DATA,
};
use mavlink::MavHeader;

/// Settings of [`DecisionLink`].
#[derive(Debug, Clone, PartialEq)]
pub struct DecisionOutConfig {
    /// Send MAV_CMD_DO_GO_AROUND on ABORT.
    pub allow_go_around: bool,
    /// Seconds between resends of the go-around command.
    pub retry_interval_s: f64,
    /// Go-around commands sent at most (the first one included).
    pub max_attempts: u32,
    /// Minimum seconds between NAMED_VALUE_FLOAT bursts.
    pub values_interval_s: f64,
    /// Go-around altitude, metres (param1; 0 = the autopilot's default).
    pub go_around_alt_m: f32,
}

impl Default for DecisionOutConfig {
    fn default() -> Self {
        Self {
            allow_go_around: false,
            retry_interval_s: 0.5,
            max_attempts: 6,
            values_interval_s: 0.2,
            go_around_alt_m: 0.0,
        }
    }
}

/// One decision to report.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Frame number.
    pub frame: u64,
    /// The decision after the frame.
    pub decision: Decision,
    /// The static-point counter.
    pub counter: i64,
    /// Detection confidence in [0, 1].
    pub confidence: f64,
    /// Distance to the landing point, metres, or -1.
    pub distance_m: f64,
    /// Why, when the link (not the monitor) set the decision or holds the go-around.
    pub reason: Option<String>,
    /// Whether an ABORT is backed by evidence (see [`DecisionLink::on_report`]);
    /// the go-around command is only sent for an armed ABORT.
    pub armed: bool,
}

/// Where the go-around command stands.
#[derive(Debug, Clone, PartialEq)]
pub enum GoAroundStatus {
    /// Sent, waiting for COMMAND_ACK.
    Pending {
        /// Commands sent so far.
        attempts: u32,
        /// When the last one went out.
        last_t: f64,
    },
    /// Acknowledged with this result after `attempts` sends.
    Acked {
        /// The autopilot's answer.
        result: MavResult,
        /// Commands sent.
        attempts: u32,
    },
    /// No acknowledgement after the last attempt.
    GaveUp {
        /// Commands sent.
        attempts: u32,
    },
    /// ABORT happened but the command could not be sent.
    NotSent {
        /// Why.
        why: String,
    },
}

/// The decision output state machine.
#[derive(Debug, Clone)]
pub struct DecisionLink {
    cfg: DecisionOutConfig,
    target: Option<(u8, u8)>,
    last: Option<Decision>,
    last_reason: Option<String>,
    last_values_t: Option<f64>,
    go_around: Option<GoAroundStatus>,
    go_arounds_started: u32,
    abort_commanded: bool,
    start_t: f64,
    events: Vec<String>,
}

/// Decision as a number for NAMED_VALUE_FLOAT.
pub fn decision_code(d: Decision) -> f32 {
    match d {
        Decision::Standby => 0.0,
        Decision::Land => 1.0,
        Decision::Abort => 2.0,
    }
}

fn word(d: Decision) -> &'static str {
    match d {
        Decision::Standby => "STANDBY",
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
    }
}

/// A STATUSTEXT message (text cut to the 50 bytes MAVLink allows, on a char boundary).
pub fn statustext(severity: MavSeverity, text: &str) -> MavMessage {
    let mut cut = text.len().min(50);
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text[..cut].into(),
        id: 0,
        chunk_seq: 0,
    })
}

fn named_value(name: &str, value: f32, time_boot_ms: u32) -> MavMessage {
    MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
        time_boot_ms,
        value,
        name: name.into(),
    })
}

impl DecisionLink {
    /// A new output; `start_t` is the clock's zero for NAMED_VALUE_FLOAT times.
    pub fn new(cfg: DecisionOutConfig, start_t: f64) -> Self {
        Self {
            cfg,
            target: None,
            last: None,
            last_reason: None,
            last_values_t: None,
            go_around: None,
            go_arounds_started: 0,
            abort_commanded: false,
            start_t,
            events: Vec::new(),
        }
    }

    /// The autopilot that receives commands.
    pub fn set_target(&mut self, target: Option<(u8, u8)>) {
        self.target = target;
    }

    /// The last go-around, if any.
    pub fn go_around(&self) -> Option<&GoAroundStatus> {
        self.go_around.as_ref()
    }

    /// How many go-arounds were started (changes into ABORT with the command sent).
    pub fn go_arounds_started(&self) -> u32 {
        self.go_arounds_started
    }

    /// Messages worth logging since the last call.
    pub fn drain_events(&mut self) -> Vec<String> {
        std::mem::take(&mut self.events)
    }

    fn go_around_cmd(&self, attempt: u32) -> Option<MavMessage> {
        let (target_system, target_component) = self.target?;
        Some(MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1: self.cfg.go_around_alt_m,
            command: MavCmd::MAV_CMD_DO_GO_AROUND,
            target_system,
            target_component,
            confirmation: u8::try_from(attempt.saturating_sub(1)).unwrap_or(u8::MAX),
            ..Default::default()
        }))
    }

    /// Reports the decision after a frame at `t`; returns the messages to send.
    ///
    /// A STATUSTEXT goes out when the decision or its reason changes. The
    /// go-around command goes out once per ABORT episode, on the first ABORT
    /// report that is `armed` (an episode ends with any other decision), and
    /// only when allowed.
    pub fn on_report(&mut self, r: &Report, t: f64) -> Vec<MavMessage> {
        let mut out = Vec::new();
        let changed = self.last != Some(r.decision);
        if changed || r.reason != self.last_reason {
            let severity = match r.decision {
                Decision::Abort => MavSeverity::MAV_SEVERITY_CRITICAL,
                Decision::Land => MavSeverity::MAV_SEVERITY_NOTICE,
                Decision::Standby if r.reason.is_some() => MavSeverity::MAV_SEVERITY_WARNING,
                Decision::Standby => MavSeverity::MAV_SEVERITY_INFO,
            };
            let text = match &r.reason {
                Some(why) => format!("GP {}: {why}", word(r.decision)),
                None if r.distance_m >= 0.0 => format!(
                    "GP {} c={} conf={:.2} d={:.0}m",
                    word(r.decision),
                    r.counter,
                    r.confidence,
                    r.distance_m
                ),
                None => format!(
                    "GP {} c={} conf={:.2}",
                    word(r.decision),
                    r.counter,
                    r.confidence
                ),
            };
            self.events
                .push(format!("frame {}: decision {text}", r.frame));
            out.push(statustext(severity, &text));
        }
        self.last_reason = r.reason.clone();
        if self
            .last_values_t
            .is_none_or(|lt| t - lt >= self.cfg.values_interval_s)
            || changed
        {
            let ms = ((t - self.start_t).max(0.0) * 1000.0).min(f64::from(u32::MAX)) as u32;
            out.push(named_value("gp_count", r.counter as f32, ms));
            out.push(named_value("gp_conf", r.confidence as f32, ms));
            out.push(named_value("gp_dec", decision_code(r.decision), ms));
            self.last_values_t = Some(t);
        }
        if r.decision != Decision::Abort {
            self.abort_commanded = false;
        }
        if r.decision == Decision::Abort && !r.armed && changed {
            self.events.push(format!(
                "frame {}: ABORT without evidence yet; go-around held",
                r.frame
            ));
        }
        if r.decision == Decision::Abort && r.armed && !self.abort_commanded {
            self.abort_commanded = true;
            if !self.cfg.allow_go_around {
                self.events.push(format!(
                    "frame {}: ABORT; go-around command not sent (--allow-go-around not given)",
                    r.frame
                ));
                self.go_around = Some(GoAroundStatus::NotSent {
                    why: "not allowed".into(),
                });
            } else if let Some(cmd) = self.go_around_cmd(1) {
                self.events.push(format!(
                    "frame {}: ABORT; MAV_CMD_DO_GO_AROUND sent (attempt 1/{})",
                    r.frame, self.cfg.max_attempts
                ));
                out.push(cmd);
                self.go_arounds_started += 1;
                self.go_around = Some(GoAroundStatus::Pending {
                    attempts: 1,
                    last_t: t,
                });
            } else {
                self.events.push(format!(
                    "frame {}: ABORT; no autopilot heard, go-around command cannot be sent",
                    r.frame
                ));
                self.go_around = Some(GoAroundStatus::NotSent {
                    why: "no autopilot heard".into(),
                });
            }
        }
        self.last = Some(r.decision);
        out
    }

    /// Feeds a message from the autopilot (COMMAND_ACK).
    pub fn on_message(&mut self, header: &MavHeader, msg: &MavMessage, _t: f64) {
        let MavMessage::COMMAND_ACK(ack) = msg else {
            return;
        };
        if ack.command != MavCmd::MAV_CMD_DO_GO_AROUND {
            return;
        }
        if let Some((sys, _)) = self.target {
            if header.system_id != u32::from(sys) {
                return;
            }
        }
        if let Some(GoAroundStatus::Pending { attempts, .. }) = self.go_around {
            if ack.result == MavResult::MAV_RESULT_IN_PROGRESS {
                self.events
                    .push("go-around: autopilot says in progress".to_string());
                return;
            }
            self.events.push(format!(
                "go-around: COMMAND_ACK {:?} after {attempts} attempt(s)",
                ack.result
            ));
            self.go_around = Some(GoAroundStatus::Acked {
                result: ack.result,
                attempts,
            });
        }
    }

    /// Resends the go-around command when due; returns the messages to send.
    pub fn tick(&mut self, t: f64) -> Vec<MavMessage> {
        let Some(GoAroundStatus::Pending { attempts, last_t }) = self.go_around else {
            return Vec::new();
        };
        if t - last_t < self.cfg.retry_interval_s {
            return Vec::new();
        }
        if attempts >= self.cfg.max_attempts {
            self.events.push(format!(
                "go-around: no COMMAND_ACK after {attempts} attempts; giving up"
            ));
            self.go_around = Some(GoAroundStatus::GaveUp { attempts });
            return vec![statustext(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                "GP go-around not acknowledged",
            )];
        }
        let Some(cmd) = self.go_around_cmd(attempts + 1) else {
            return Vec::new();
        };
        self.events.push(format!(
            "go-around: resent (attempt {}/{})",
            attempts + 1,
            self.cfg.max_attempts
        ));
        self.go_around = Some(GoAroundStatus::Pending {
            attempts: attempts + 1,
            last_t: t,
        });
        vec![cmd]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::COMMAND_ACK_DATA;

    fn rep(frame: u64, decision: Decision, counter: i64) -> Report {
        Report {
            frame,
            decision,
            counter,
            confidence: 0.5,
            distance_m: 800.0,
            reason: None,
            armed: true,
        }
    }

    #[test]
    fn an_abort_without_evidence_holds_the_go_around_until_armed() {
        let mut d = allowed();
        let mut r = rep(0, Decision::Abort, 0);
        r.armed = false;
        r.reason = Some("not confirmed, go-around held".into());
        let out = d.on_report(&r, 0.0);
        assert!(go_arounds(&out).is_empty());
        assert_eq!(texts(&out), vec!["GP ABORT: not confirmed, go-around held"]);
        assert!(d.tick(5.0).is_empty());
        // Evidence arrives while still ABORT: the command goes out once, with a text.
        let out = d.on_report(&rep(1, Decision::Abort, -3), 6.0);
        assert_eq!(go_arounds(&out), vec![0]);
        assert_eq!(texts(&out), vec!["GP ABORT c=-3 conf=0.50 d=800m"]);
        assert!(go_arounds(&d.on_report(&rep(2, Decision::Abort, -4), 6.1)).is_empty());
    }

    fn texts(msgs: &[MavMessage]) -> Vec<String> {
        msgs.iter()
            .filter_map(|m| match m {
                MavMessage::STATUSTEXT(s) => Some(s.text.to_str().unwrap().to_string()),
                _ => None,
            })
            .collect()
    }

    fn go_arounds(msgs: &[MavMessage]) -> Vec<u8> {
        msgs.iter()
            .filter_map(|m| match m {
                MavMessage::COMMAND_LONG(c) if c.command == MavCmd::MAV_CMD_DO_GO_AROUND => {
                    Some(c.confirmation)
                }
                _ => None,
            })
            .collect()
    }

    fn ack(result: MavResult) -> MavMessage {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_DO_GO_AROUND,
            result,
            ..Default::default()
        })
    }

    fn allowed() -> DecisionLink {
        let mut d = DecisionLink::new(
            DecisionOutConfig {
                allow_go_around: true,
                ..Default::default()
            },
            0.0,
        );
        d.set_target(Some((1, 1)));
        d
    }

    #[test]
    fn statustext_only_on_change_and_values_rate_limited() {
        let mut d = DecisionLink::new(DecisionOutConfig::default(), 0.0);
        let out = d.on_report(&rep(0, Decision::Standby, 0), 0.0);
        assert_eq!(texts(&out), vec!["GP STANDBY c=0 conf=0.50 d=800m"]);
        assert_eq!(out.len(), 4, "text + three values");
        let out = d.on_report(&rep(1, Decision::Standby, 0), 0.05);
        assert!(out.is_empty(), "no change, values too soon: {out:?}");
        let out = d.on_report(&rep(2, Decision::Standby, 1), 0.3);
        assert!(texts(&out).is_empty());
        assert_eq!(out.len(), 3);
        let out = d.on_report(&rep(3, Decision::Land, 4), 0.31);
        assert_eq!(texts(&out), vec!["GP LAND c=4 conf=0.50 d=800m"]);
        let MavMessage::NAMED_VALUE_FLOAT(v) = &out[1] else {
            panic!("{out:?}")
        };
        assert_eq!(v.name.to_str().unwrap(), "gp_count");
        assert_eq!(v.value, 4.0);
        assert_eq!(v.time_boot_ms, 310);
    }

    #[test]
    fn abort_without_permission_sends_no_command() {
        let mut d = DecisionLink::new(DecisionOutConfig::default(), 0.0);
        d.set_target(Some((1, 1)));
        d.on_report(&rep(0, Decision::Land, 4), 0.0);
        let out = d.on_report(&rep(1, Decision::Abort, -4), 0.1);
        assert!(go_arounds(&out).is_empty());
        assert_eq!(texts(&out), vec!["GP ABORT c=-4 conf=0.50 d=800m"]);
        assert!(d.tick(5.0).is_empty());
        assert!(matches!(
            d.go_around(),
            Some(GoAroundStatus::NotSent { .. })
        ));
    }

    #[test]
    fn go_around_resent_until_acked() {
        let mut d = allowed();
        d.on_report(&rep(0, Decision::Land, 4), 0.0);
        let out = d.on_report(&rep(1, Decision::Abort, -4), 1.0);
        assert_eq!(go_arounds(&out), vec![0]);
        assert!(d.tick(1.2).is_empty(), "too soon");
        assert_eq!(go_arounds(&d.tick(1.5)), vec![1]);
        assert_eq!(go_arounds(&d.tick(2.0)), vec![2]);
        // Another ABORT frame does not start a second go-around.
        assert!(go_arounds(&d.on_report(&rep(2, Decision::Abort, -5), 2.1)).is_empty());
        // An ack from another system is not ours.
        let other = MavHeader {
            system_id: 9,
            component_id: 1,
            sequence: 0,
        };
        d.on_message(&other, &ack(MavResult::MAV_RESULT_ACCEPTED), 2.2);
        assert!(matches!(
            d.go_around(),
            Some(GoAroundStatus::Pending { .. })
        ));
        let ap = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        d.on_message(&ap, &ack(MavResult::MAV_RESULT_IN_PROGRESS), 2.3);
        assert!(matches!(
            d.go_around(),
            Some(GoAroundStatus::Pending { .. })
        ));
        d.on_message(&ap, &ack(MavResult::MAV_RESULT_ACCEPTED), 2.4);
        assert_eq!(
            d.go_around(),
            Some(&GoAroundStatus::Acked {
                result: MavResult::MAV_RESULT_ACCEPTED,
                attempts: 3
            })
        );
        assert!(d.tick(10.0).is_empty(), "no resend after the ack");
        assert_eq!(d.go_arounds_started(), 1);
        let ev = d.drain_events();
        assert!(ev.iter().any(|e| e.contains("after 3 attempt")), "{ev:?}");
    }

    #[test]
    fn go_around_retries_are_bounded() {
        let mut d = allowed();
        d.on_report(&rep(0, Decision::Abort, -4), 0.0);
        let mut sent = 1;
        let mut t = 0.0;
        let mut gave_up_text = false;
        for _ in 0..50 {
            t += 0.5;
            let out = d.tick(t);
            sent += go_arounds(&out).len() as u32;
            gave_up_text |= texts(&out).iter().any(|s| s.contains("not acknowledged"));
        }
        assert_eq!(sent, d.cfg.max_attempts);
        assert!(gave_up_text);
        assert!(matches!(d.go_around(), Some(GoAroundStatus::GaveUp { .. })));
    }

    #[test]
    fn a_new_abort_after_land_starts_a_new_go_around() {
        let mut d = allowed();
        d.on_report(&rep(0, Decision::Abort, -4), 0.0);
        let ap = MavHeader::default();
        d.on_message(&ap, &ack(MavResult::MAV_RESULT_FAILED), 0.1);
        d.on_report(&rep(1, Decision::Standby, 0), 1.0);
        d.on_report(&rep(2, Decision::Land, 4), 2.0);
        let out = d.on_report(&rep(3, Decision::Abort, -4), 3.0);
        assert_eq!(go_arounds(&out), vec![0]);
        assert_eq!(d.go_arounds_started(), 2);
    }

    #[test]
    fn no_autopilot_no_command_but_logged() {
        let mut d = DecisionLink::new(
            DecisionOutConfig {
                allow_go_around: true,
                ..Default::default()
            },
            0.0,
        );
        let out = d.on_report(&rep(0, Decision::Abort, -4), 0.0);
        assert!(go_arounds(&out).is_empty());
        assert!(d
            .drain_events()
            .iter()
            .any(|e| e.contains("no autopilot heard")));
    }

    #[test]
    fn reasons_are_reported_and_long_text_is_cut() {
        let mut d = DecisionLink::new(DecisionOutConfig::default(), 0.0);
        let mut r = rep(0, Decision::Standby, 0);
        r.reason = Some("telemetry silent for 3.2 s and this is a long text".into());
        let out = d.on_report(&r, 0.0);
        let t = texts(&out);
        assert_eq!(t.len(), 1);
        assert!(t[0].starts_with("GP STANDBY: telemetry silent"));
        assert_eq!(t[0].len(), 50);
        let m = statustext(MavSeverity::MAV_SEVERITY_INFO, &"é".repeat(40));
        let MavMessage::STATUSTEXT(s) = m else {
            panic!()
        };
        assert_eq!(s.text.to_str().unwrap().len(), 50);
    }
}
