//! The land/abort decision as a pure state machine, separate from vision so it
//! can be tested exactly.

use glidepath_io::Decision;

use crate::config::{DecisionConfig, DecisionMode, StaleAction};
use crate::geometry::{point_in_box, BBox};

/// What the vision and telemetry stages concluded about one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// The monitor is active (landing waypoint reached, or no telemetry at all).
    pub active: bool,
    /// Telemetry was expected but is missing or too old; `Some(action)` says what to report.
    pub telemetry_gap: Option<StaleAction>,
    /// The frame failed to decode; `Some(action)` says what to report.
    pub decode_failure: Option<StaleAction>,
    /// The runway box in this frame (detected or tracked), if any.
    pub bbox: Option<BBox>,
    /// The point tested against the box (static point in paper mode, the
    /// crab-corrected flight-path point in default mode).
    pub point: [f64; 2],
    /// A valid SIFT detection happened no longer ago than `fresh_detection_s`.
    pub fresh_detection: bool,
    /// The aircraft is at or past the decision gate.
    pub at_gate: bool,
    /// The frame's time, seconds (for the gate's grace period).
    pub time_s: f64,
}

/// The decision state carried from frame to frame.
#[derive(Debug, Clone)]
pub struct DecisionEngine {
    cfg: DecisionConfig,
    counter: i64,
    /// Hysteresis state in default mode: STANDBY until the evidence first
    /// reaches a threshold on this approach, then LAND or ABORT.
    state: Decision,
    frozen: Option<Decision>,
    /// When the gate was first reached on this approach (frame time, seconds).
    gate_t: Option<f64>,
    /// When the detection went stale (frame time, seconds), while it is.
    stale_since: Option<f64>,
    was_active: bool,
    /// This approach has produced evidence (a runway box or a fresh detection).
    evidence_seen: bool,
}

impl DecisionEngine {
    /// A fresh engine.
    pub fn new(cfg: DecisionConfig) -> Self {
        Self {
            cfg,
            counter: 0,
            state: Decision::Standby,
            frozen: None,
            gate_t: None,
            stale_since: None,
            was_active: false,
            evidence_seen: false,
        }
    }

    /// The static-point counter.
    pub fn counter(&self) -> i64 {
        self.counter
    }

    /// The decision frozen at the gate, if the gate was passed.
    pub fn frozen(&self) -> Option<Decision> {
        self.frozen
    }

    /// Whether this approach has produced evidence yet: a runway box (detected
    /// or tracked) or a fresh detection since activation.
    pub fn evidence_seen(&self) -> bool {
        self.evidence_seen
    }

    /// Consumes one frame's evidence and returns the decision after it.
    ///
    /// After activation the decision is STANDBY, not ABORT, until there is
    /// evidence: in paper mode the first runway box; in default mode the
    /// counter first reaching `land_above` (LAND) or `abort_below` (ABORT)
    /// with a box seen. Nothing has been seen to abort on before that. The
    /// fail-safes still apply (a broken frame or a telemetry gap reports its
    /// configured action, never LAND), and reaching the decision gate
    /// undecided freezes ABORT as before.
    pub fn update(&mut self, ev: &Evidence) -> Decision {
        if !ev.active {
            if ev.telemetry_gap.is_none() {
                self.was_active = false;
            }
            return Decision::Standby;
        }
        if !self.was_active {
            // Rising edge of activation: a new approach starts from scratch.
            self.was_active = true;
            self.counter = 0;
            self.state = Decision::Standby;
            self.frozen = None;
            self.gate_t = None;
            self.stale_since = None;
            self.evidence_seen = false;
        }
        if ev.decode_failure.is_none()
            && ev.telemetry_gap.is_none()
            && (ev.bbox.is_some() || ev.fresh_detection)
        {
            self.evidence_seen = true;
        }
        match self.cfg.mode {
            DecisionMode::Paper => self.update_paper(ev),
            DecisionMode::Default => self.update_default(ev),
        }
    }

    fn fail_safe(action: StaleAction) -> Decision {
        match action {
            StaleAction::Abort => Decision::Abort,
            StaleAction::Standby => Decision::Standby,
        }
    }

    fn update_paper(&mut self, ev: &Evidence) -> Decision {
        if let Some(action) = ev.decode_failure {
            // The paper never saw a broken frame; we never LAND on one.
            return Self::fail_safe(action);
        }
        if let Some(action) = ev.telemetry_gap {
            // Nor a telemetry gap: missing data never produces LAND.
            return Self::fail_safe(action);
        }
        if !self.evidence_seen {
            // No box yet: the counter is 0, which the paper reads as LAND.
            // Nothing has been seen, so report STANDBY instead.
            return Decision::Standby;
        }
        if let Some(b) = ev.bbox {
            if point_in_box(ev.point, &b, 0.0) {
                self.counter += 1;
            } else {
                self.counter -= 1;
            }
        }
        if self.counter < 0 {
            Decision::Abort
        } else {
            Decision::Land
        }
    }

    fn update_default(&mut self, ev: &Evidence) -> Decision {
        if let Some(action) = ev.decode_failure {
            return Self::fail_safe(action);
        }
        if let Some(action) = ev.telemetry_gap {
            return Self::fail_safe(action);
        }
        if let Some(f) = self.frozen {
            return f;
        }
        // Evidence older than `forget_after_s` is forgotten: measured with
        // another airfield's references, a counter kept through 60 stale
        // frames turned one fresh detection with the point outside the box
        // into LAND at the gate of an off-track approach.
        if ev.fresh_detection {
            if let Some(t0) = self.stale_since.take() {
                let forget = self.cfg.forget_after_s;
                if forget > 0.0 && ev.time_s - t0 >= forget {
                    self.counter = 0;
                    self.state = Decision::Abort;
                }
            }
        } else if self.stale_since.is_none() && self.evidence_seen {
            // (Only evidence that existed can go stale: the frames before the
            // first one are not a stale spell.)
            self.stale_since = Some(ev.time_s);
        }
        if let Some(b) = ev.bbox {
            let lim = self.cfg.counter_limit;
            if point_in_box(ev.point, &b, self.cfg.box_margin) {
                self.counter = (self.counter + 1).min(lim);
            } else {
                self.counter = (self.counter - 1).max(-lim);
            }
        }
        match self.state {
            Decision::Land if self.counter <= self.cfg.abort_below => self.state = Decision::Abort,
            Decision::Abort if self.counter >= self.cfg.land_above => self.state = Decision::Land,
            // Undecided (no evidence yet, or not enough of it either way):
            // STANDBY until the counter first reaches a threshold.
            Decision::Standby if self.evidence_seen && self.counter >= self.cfg.land_above => {
                self.state = Decision::Land
            }
            Decision::Standby if self.evidence_seen && self.counter <= self.cfg.abort_below => {
                self.state = Decision::Abort
            }
            _ => {}
        }
        let mut out = self.state;
        if out == Decision::Land && !ev.fresh_detection {
            out = Self::fail_safe(self.cfg.on_stale);
        }
        if ev.at_gate {
            // The decision is made here, once: LAND only if LAND is the verdict now.
            let t_gate = *self.gate_t.get_or_insert(ev.time_s);
            let waited = ev.time_s - t_gate;
            let withheld_only_by_staleness = self.state == Decision::Land && !ev.fresh_detection;
            if out != Decision::Land
                && withheld_only_by_staleness
                && waited.is_finite()
                && waited < self.cfg.gate_grace_s
            {
                // The evidence says LAND but the last detection is too old: keep
                // reporting the fail-safe (never LAND) and wait a little for a
                // fresh confirmation rather than freezing a go-around at once.
                return out;
            }
            // Freezing is final, so LAND needs the counter at `land_above` now,
            // not merely a hysteresis state that a falling counter has not yet
            // left: an approach drifting away with the point outside the box
            // frame after frame must not be cleared at the gate.
            let f = if out == Decision::Land && self.counter >= self.cfg.land_above {
                Decision::Land
            } else {
                Decision::Abort
            };
            self.frozen = Some(f);
            return f;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(bbox: Option<BBox>, point: [f64; 2]) -> Evidence {
        Evidence {
            active: true,
            telemetry_gap: None,
            decode_failure: None,
            bbox,
            point,
            fresh_detection: true,
            at_gate: false,
            time_s: 0.0,
        }
    }

    const B: BBox = [100.0, 100.0, 200.0, 200.0];
    const IN: [f64; 2] = [150.0, 150.0];
    const OUT: [f64; 2] = [250.0, 150.0];

    fn paper() -> DecisionEngine {
        DecisionEngine::new(DecisionConfig {
            mode: DecisionMode::Paper,
            ..Default::default()
        })
    }

    #[test]
    fn paper_counter_is_exact() {
        let mut e = paper();
        // Inactive: STANDBY, counter untouched.
        let mut inactive = ev(Some(B), OUT);
        inactive.active = false;
        assert_eq!(e.update(&inactive), Decision::Standby);
        assert_eq!(e.counter(), 0);
        // The sequence in, in, out, out, out, no box, in, in.
        let seq = [
            (Some(B), IN, 1, Decision::Land),
            (Some(B), IN, 2, Decision::Land),
            (Some(B), OUT, 1, Decision::Land),
            (Some(B), OUT, 0, Decision::Land),
            (Some(B), OUT, -1, Decision::Abort),
            (None, IN, -1, Decision::Abort),
            (Some(B), IN, 0, Decision::Land),
            (Some(B), IN, 1, Decision::Land),
        ];
        for (i, (b, p, c, d)) in seq.into_iter().enumerate() {
            assert_eq!(e.update(&ev(b, p)), d, "frame {i}");
            assert_eq!(e.counter(), c, "frame {i}");
        }
    }

    #[test]
    fn paper_counter_is_unbounded_and_ignores_staleness() {
        let mut e = paper();
        for _ in 0..100 {
            e.update(&ev(Some(B), IN));
        }
        assert_eq!(e.counter(), 100);
        let mut stale = ev(Some(B), IN);
        stale.fresh_detection = false;
        assert_eq!(e.update(&stale), Decision::Land);
        assert_eq!(e.counter(), 101);
    }

    #[test]
    fn default_needs_evidence_before_land_and_has_hysteresis() {
        let cfg = DecisionConfig::default();
        let (up, down) = (cfg.land_above, cfg.abort_below);
        let mut e = DecisionEngine::new(cfg);
        // Not cleared until `land_above` in-box frames (STANDBY until then:
        // not enough evidence either way).
        for i in 1..up {
            assert_eq!(e.update(&ev(Some(B), IN)), Decision::Standby, "frame {i}");
        }
        assert_eq!(e.update(&ev(Some(B), IN)), Decision::Land);
        // One outlier frame does not flip it.
        assert_eq!(e.update(&ev(Some(B), OUT)), Decision::Land);
        assert_eq!(e.update(&ev(Some(B), IN)), Decision::Land);
        // A sustained deviation does, once the counter reaches `abort_below`.
        let mut n = 0;
        while e.update(&ev(Some(B), OUT)) == Decision::Land {
            n += 1;
            assert!(n < 100);
        }
        assert_eq!(e.counter(), down);
        // And coming back needs the counter to climb to `land_above` again.
        let mut m = 0;
        while e.update(&ev(Some(B), IN)) == Decision::Abort {
            m += 1;
            assert!(m < 100);
        }
        assert_eq!(e.counter(), up);
    }

    #[test]
    fn default_counter_saturates() {
        let cfg = DecisionConfig::default();
        let lim = cfg.counter_limit;
        let mut e = DecisionEngine::new(cfg);
        for _ in 0..1000 {
            e.update(&ev(Some(B), IN));
        }
        assert_eq!(e.counter(), lim);
        // So an off-track turn aborts within bounded time.
        let mut n = 0;
        while e.update(&ev(Some(B), OUT)) == Decision::Land {
            n += 1;
        }
        assert!(n as i64 <= 2 * lim);
    }

    #[test]
    fn stale_detection_never_lands() {
        for action in [StaleAction::Abort, StaleAction::Standby] {
            let mut e = DecisionEngine::new(DecisionConfig {
                on_stale: action,
                ..Default::default()
            });
            for _ in 0..20 {
                e.update(&ev(Some(B), IN));
            }
            let mut stale = ev(Some(B), IN);
            stale.fresh_detection = false;
            for _ in 0..20 {
                let d = e.update(&stale);
                assert_ne!(d, Decision::Land);
                assert_eq!(
                    d,
                    if action == StaleAction::Abort {
                        Decision::Abort
                    } else {
                        Decision::Standby
                    }
                );
            }
            // Fresh again: LAND at once (the counter was kept).
            assert_eq!(e.update(&ev(Some(B), IN)), Decision::Land);
        }
    }

    #[test]
    fn a_long_stale_spell_forgets_the_counter() {
        let cfg = DecisionConfig::default();
        let mut e = DecisionEngine::new(cfg.clone());
        let at = |t: f64, fresh: bool, p: [f64; 2]| Evidence {
            time_s: t,
            fresh_detection: fresh,
            ..ev(Some(B), p)
        };
        for i in 0..10 {
            e.update(&at(i as f64 * 0.2, true, IN));
        }
        assert_eq!(e.counter(), 10);
        // Stale for just under `forget_after_s`: the counter is kept.
        let t0 = 2.0;
        e.update(&at(t0, false, IN));
        let back = t0 + cfg.forget_after_s - 0.2;
        assert_eq!(e.update(&at(back, true, OUT)), Decision::Land);
        // (The stale frame still showed the point inside: 10 + 1 - 1.)
        assert_eq!(e.counter(), 10);
        // Stale for longer: the next fresh frame starts from 0, and one
        // detection with the point outside is an ABORT, not a LAND.
        let t1 = back + 0.2;
        e.update(&at(t1, false, IN));
        let late = t1 + cfg.forget_after_s;
        assert_eq!(e.update(&at(late, true, OUT)), Decision::Abort);
        assert_eq!(e.counter(), -1);
        // LAND again needs `land_above` fresh frames inside.
        let mut t = late;
        for _ in 0..cfg.land_above {
            t += 0.2;
            e.update(&at(t, true, IN));
        }
        assert_eq!(e.counter(), cfg.land_above - 1);
        assert_eq!(e.update(&at(t + 0.2, true, IN)), Decision::Land);
    }

    #[test]
    fn decode_failure_never_lands_in_either_mode() {
        for mode in [DecisionMode::Paper, DecisionMode::Default] {
            for action in [StaleAction::Abort, StaleAction::Standby] {
                let mut e = DecisionEngine::new(DecisionConfig {
                    mode,
                    ..Default::default()
                });
                for _ in 0..20 {
                    e.update(&ev(Some(B), IN));
                }
                let c = e.counter();
                let mut broken = ev(None, IN);
                broken.decode_failure = Some(action);
                assert_ne!(e.update(&broken), Decision::Land);
                assert_eq!(e.counter(), c, "a broken frame is skipped");
            }
        }
    }

    #[test]
    fn gate_freezes_the_decision() {
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..10 {
            e.update(&ev(Some(B), IN));
        }
        let mut g = ev(Some(B), IN);
        g.at_gate = true;
        assert_eq!(e.update(&g), Decision::Land);
        assert_eq!(e.frozen(), Some(Decision::Land));
        // After the gate nothing changes it, not even deviation or no detection.
        for _ in 0..50 {
            let mut late = ev(Some(B), OUT);
            late.fresh_detection = false;
            assert_eq!(e.update(&late), Decision::Land);
        }
        // Except a broken frame, which is never LAND.
        let mut broken = ev(None, IN);
        broken.decode_failure = Some(StaleAction::Standby);
        assert_eq!(e.update(&broken), Decision::Standby);
        assert_eq!(e.update(&ev(None, IN)), Decision::Land);
    }

    #[test]
    fn gate_without_fresh_detection_waits_the_grace_then_freezes_abort() {
        let cfg = DecisionConfig {
            on_stale: StaleAction::Standby,
            ..Default::default()
        };
        let grace = cfg.gate_grace_s;
        assert!(grace > 0.0);
        let mut e = DecisionEngine::new(cfg);
        for _ in 0..10 {
            e.update(&ev(Some(B), IN));
        }
        // At the gate with a stale detection: never LAND, not frozen yet.
        let mut g = ev(Some(B), IN);
        g.at_gate = true;
        g.fresh_detection = false;
        g.time_s = 10.0;
        assert_eq!(e.update(&g), Decision::Standby);
        assert_eq!(e.frozen(), None);
        g.time_s = 10.0 + 0.5 * grace;
        assert_eq!(e.update(&g), Decision::Standby);
        assert_eq!(e.frozen(), None);
        // The grace runs out: ABORT is frozen, and a later detection does not undo it.
        g.time_s = 10.0 + grace;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
        let mut late = ev(Some(B), IN);
        late.at_gate = true;
        late.time_s = 11.0 + grace;
        assert_eq!(e.update(&late), Decision::Abort);
    }

    #[test]
    fn gate_grace_ends_with_land_on_a_fresh_confirmation() {
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..10 {
            e.update(&ev(Some(B), IN));
        }
        let mut g = ev(Some(B), IN);
        g.at_gate = true;
        g.fresh_detection = false;
        g.time_s = 5.0;
        assert_eq!(
            e.update(&g),
            Decision::Abort,
            "on_stale is ABORT by default"
        );
        assert_eq!(e.frozen(), None);
        g.fresh_detection = true;
        g.time_s = 5.5;
        assert_eq!(e.update(&g), Decision::Land);
        assert_eq!(e.frozen(), Some(Decision::Land));
    }

    #[test]
    fn gate_does_not_clear_a_falling_counter() {
        let cfg = DecisionConfig::default();
        let (up, lim) = (cfg.land_above, cfg.counter_limit);
        let mut e = DecisionEngine::new(cfg);
        for _ in 0..lim {
            e.update(&ev(Some(B), IN));
        }
        // The point leaves the box: the counter falls but the hysteresis state is still LAND.
        while e.counter() >= up {
            assert_eq!(e.update(&ev(Some(B), OUT)), Decision::Land);
        }
        assert!(e.counter() > e.cfg.abort_below);
        let mut g = ev(Some(B), OUT);
        g.at_gate = true;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
        // With the counter at land_above the gate clears, as before.
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..up {
            e.update(&ev(Some(B), IN));
        }
        let mut g = ev(Some(B), IN);
        g.at_gate = true;
        assert_eq!(e.update(&g), Decision::Land);
    }

    #[test]
    fn gate_freezes_abort_at_once_on_evidence_or_without_grace() {
        // Evidence for ABORT (the counter fell): no grace, stale or not.
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..10 {
            e.update(&ev(Some(B), OUT));
        }
        let mut g = ev(Some(B), OUT);
        g.at_gate = true;
        g.fresh_detection = false;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
        // With the grace set to 0, a stale LAND freezes ABORT at once.
        let mut e = DecisionEngine::new(DecisionConfig {
            gate_grace_s: 0.0,
            ..Default::default()
        });
        for _ in 0..10 {
            e.update(&ev(Some(B), IN));
        }
        let mut g = ev(Some(B), IN);
        g.at_gate = true;
        g.fresh_detection = false;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
        // A non-finite frame time never extends the grace.
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..10 {
            e.update(&ev(Some(B), IN));
        }
        g.time_s = f64::NAN;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
    }

    #[test]
    fn telemetry_gap_holds_or_aborts() {
        for (action, want) in [
            (StaleAction::Standby, Decision::Standby),
            (StaleAction::Abort, Decision::Abort),
        ] {
            let mut e = DecisionEngine::new(DecisionConfig::default());
            for _ in 0..10 {
                e.update(&ev(Some(B), IN));
            }
            let mut gap = ev(Some(B), IN);
            gap.telemetry_gap = Some(action);
            assert_eq!(e.update(&gap), want);
            assert_eq!(e.update(&ev(Some(B), IN)), Decision::Land);
        }
    }

    #[test]
    fn standby_before_the_first_evidence_in_both_modes() {
        for mode in [DecisionMode::Paper, DecisionMode::Default] {
            let mut e = DecisionEngine::new(DecisionConfig {
                mode,
                ..Default::default()
            });
            // Active, no runway seen: STANDBY, not ABORT (nor the paper's LAND
            // on a counter of 0).
            let mut none = ev(None, IN);
            none.fresh_detection = false;
            for i in 0..5 {
                assert_eq!(e.update(&none), Decision::Standby, "{mode:?} frame {i}");
                assert!(!e.evidence_seen());
            }
            // The fail-safes still report their action before any evidence.
            let mut broken = none;
            broken.decode_failure = Some(StaleAction::Abort);
            assert_eq!(e.update(&broken), Decision::Abort, "{mode:?}");
            let mut gap = none;
            gap.telemetry_gap = Some(StaleAction::Abort);
            assert_eq!(e.update(&gap), Decision::Abort, "{mode:?}");
            assert!(!e.evidence_seen());
            // The first box is evidence.
            e.update(&ev(Some(B), IN));
            assert!(e.evidence_seen());
        }
    }

    #[test]
    fn default_aborts_once_the_counter_reaches_abort_below() {
        let cfg = DecisionConfig::default();
        let down = cfg.abort_below;
        let mut e = DecisionEngine::new(cfg);
        // The point outside the box from the start: STANDBY while the counter
        // falls, ABORT when it reaches `abort_below`.
        for c in 1..-down {
            assert_eq!(e.update(&ev(Some(B), OUT)), Decision::Standby);
            assert_eq!(e.counter(), -c);
        }
        assert_eq!(e.update(&ev(Some(B), OUT)), Decision::Abort);
        assert_eq!(e.counter(), down);
        // Decided now: evidence lost is today's behaviour (ABORT stays).
        let mut stale = ev(None, IN);
        stale.fresh_detection = false;
        assert_eq!(e.update(&stale), Decision::Abort);
    }

    #[test]
    fn a_gate_reached_without_evidence_freezes_abort() {
        let mut e = DecisionEngine::new(DecisionConfig::default());
        let mut none = ev(None, IN);
        none.fresh_detection = false;
        assert_eq!(e.update(&none), Decision::Standby);
        let mut g = none;
        g.at_gate = true;
        g.time_s = 1.0;
        assert_eq!(e.update(&g), Decision::Abort);
        assert_eq!(e.frozen(), Some(Decision::Abort));
    }

    #[test]
    fn a_late_first_detection_is_not_forgotten_evidence() {
        // No detection for longer than `forget_after_s` before the first one:
        // that is no stale spell, the first frames are counted as usual.
        let cfg = DecisionConfig::default();
        let mut e = DecisionEngine::new(cfg.clone());
        let mut none = ev(None, IN);
        none.fresh_detection = false;
        assert_eq!(e.update(&none), Decision::Standby);
        let mut t = cfg.forget_after_s + 1.0;
        for _ in 0..cfg.land_above {
            let mut f = ev(Some(B), IN);
            f.time_s = t;
            t += 0.2;
            e.update(&f);
        }
        assert_eq!(e.counter(), cfg.land_above);
        let mut f = ev(Some(B), IN);
        f.time_s = t;
        assert_eq!(e.update(&f), Decision::Land);
    }

    #[test]
    fn reactivation_starts_over() {
        let mut e = DecisionEngine::new(DecisionConfig::default());
        for _ in 0..10 {
            e.update(&ev(Some(B), OUT));
        }
        assert!(e.counter() < 0);
        let mut off = ev(None, IN);
        off.active = false;
        assert_eq!(e.update(&off), Decision::Standby);
        // A new approach is undecided again: STANDBY, not the old ABORT.
        assert_eq!(e.update(&ev(Some(B), IN)), Decision::Standby);
        assert_eq!(e.counter(), 1);
    }
}
