//! The live loop: frames in, telemetry in, monitor, decision out.
//!
//! Threads: one per input (MAVLink reader, X-Plane listener, frame producer)
//! and a link thread that owns the telemetry state and the decision output
//! (answers mission requests, resends the go-around, sends the heartbeat)
//! while the main thread runs the monitor on the newest frame.
//!
//! Fail-safe rules applied on top of the monitor ([`guard`]):
//! - with a telemetry source configured, LAND is only passed on while the
//!   telemetry is fresh; stale or missing telemetry turns it into STANDBY,
//!   a silent link into STANDBY or (with [`FailSafe::Abort`], when the last
//!   fresh sample was in the landing sequence) ABORT — each with a STATUSTEXT;
//! - no camera frame for [`LiveOptions::frame_timeout_s`] → STANDBY with a message.

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use glidepath_io::Decision;
use glidepath_monitor::{FrameInput, FrameRecord, Monitor, TelemetrySample};
use mavlink::dialects::ardupilotmega::MavMessage;

use crate::conn::{own_heartbeat, spawn_xplane_listener, Clock, Incoming, MavLink};
use crate::decision_out::{DecisionLink, DecisionOutConfig, GoAroundStatus, Report};
use crate::frames::{spawn_image_files, spawn_video, LatestSlot, Pace, Take};
use crate::rows::RowTelemetry;
use crate::stream::{spawn_stream, StreamOptions, StreamSource, StreamStats};
use crate::telemetry::{Counters, Health, LinkSample, TelemetryConfig, TelemetryState};
use crate::tlog::{read_tlog, TlogTelemetry};
use crate::LinkError;

/// What to report when the telemetry link goes silent during a landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FailSafe {
    /// STANDBY (no decision; the autopilot's own logic decides).
    #[default]
    Standby,
    /// ABORT (go around) if the last fresh sample was in the landing sequence.
    Abort,
}

/// Where frames come from.
#[derive(Debug, Clone)]
pub enum FrameFeed {
    /// Image files played at `fps`.
    Images {
        /// The files, in order.
        paths: Vec<PathBuf>,
        /// Frames per second.
        fps: f64,
    },
    /// An MP4 played at its container timestamps.
    Video(PathBuf),
    /// A network stream (RTP/H.264 over UDP, an SDP file, RTSP).
    Stream {
        /// Where from.
        source: StreamSource,
        /// End when no picture was decoded for this long, seconds (0: never).
        timeout_s: f64,
    },
}

/// Everything `glidepath live` needs besides the monitor.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    /// MAVLink connection string, if any.
    pub mavlink: Option<String>,
    /// X-Plane DATA listen address, if any.
    pub xplane: Option<String>,
    /// A recorded log instead of a live link, with its offset (video 0 s = log start + offset).
    pub tlog: Option<(PathBuf, f64)>,
    /// Recorded rows (a scenario's telemetry.csv) instead of a live link,
    /// matched to the frames by number or time; ignored with `tlog`.
    pub rows: Option<RowTelemetry>,
    /// The frames.
    pub frames: FrameFeed,
    /// Real-time pacing (drops, keep latest) or replay (no drops).
    pub pace: Pace,
    /// Telemetry rules.
    pub telemetry: TelemetryConfig,
    /// Decision output rules.
    pub output: DecisionOutConfig,
    /// Silent-link behaviour.
    pub fail_safe: FailSafe,
    /// Our MAVLink system id.
    pub system_id: u8,
    /// Our MAVLink component id.
    pub component_id: u8,
    /// Wait up to this long for the autopilot, its mission and fresh telemetry before the first frame.
    pub wait_for_link_s: f64,
    /// After the last frame, keep the link up this long at most (to finish a go-around handshake).
    pub linger_s: f64,
    /// No frame for this long → STANDBY with a message, seconds.
    pub frame_timeout_s: f64,
    /// Camera size, to reject frames of the wrong size.
    pub expected_size: Option<(u32, u32)>,
    /// An ABORT is evidence (go-around armed) when the monitor's counter is at
    /// or below this (the monitor's `abort_below`; -1 for the paper rule) or
    /// when the decision gate froze it.
    pub evidence_counter: i64,
}

/// What a live run did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct LiveSummary {
    /// Frames given to the monitor.
    pub frames_processed: u64,
    /// Frames dropped by the keep-latest policy.
    pub frames_dropped: u64,
    /// Frames that failed to decode.
    pub decode_failures: u64,
    /// Frames per decision: [STANDBY, LAND, ABORT].
    pub decisions: [u64; 3],
    /// The last decision reported.
    pub final_decision: String,
    /// Decisions changed by the fail-safe rules.
    pub guarded: u64,
    /// Go-around commands started.
    pub go_arounds: u32,
    /// The last go-around's outcome, as text.
    pub go_around: Option<String>,
    /// Latency frame arrival → decision sent, ms: mean.
    pub latency_ms_mean: f64,
    /// Latency, 95th percentile, ms.
    pub latency_ms_p95: f64,
    /// Latency, maximum, ms.
    pub latency_ms_max: f64,
    /// Monitor time per frame, mean, ms.
    pub monitor_ms_mean: f64,
    /// MAVLink messages used by the telemetry state.
    pub telemetry_accepted: u64,
    /// Messages dropped as out of order.
    pub telemetry_out_of_order: u64,
    /// Messages dropped as invalid.
    pub telemetry_invalid: u64,
    /// Messages from other systems.
    pub telemetry_other_system: u64,
    /// Stamped messages already stale on arrival, or dated before a reboot
    /// that cannot have happened.
    pub telemetry_stale: u64,
    /// Positions that moved faster than an aircraft can.
    pub telemetry_implausible: u64,
    /// Autopilot reboots seen.
    pub telemetry_reboots: u64,
    /// Packets or frames that could not be decoded at all.
    pub bad_packets: u64,
    /// STATUSTEXT messages sent.
    pub statustexts_sent: u64,
    /// What the network stream source saw (with `FrameFeed::Stream`).
    pub stream: Option<StreamStats>,
    /// Why the frame source ended, when it said.
    pub frames_end: Option<String>,
}

/// The monitor's sample from the link's.
pub fn to_monitor_sample(s: &LinkSample) -> TelemetrySample {
    TelemetrySample {
        time_s: s.time_s,
        lat_deg: s.lat_deg,
        lon_deg: s.lon_deg,
        alt_m: s.alt_m,
        roll_deg: s.roll_deg,
        pitch_deg: s.pitch_deg,
        heading_deg: s.heading_deg,
        ground_speed_mps: s.ground_speed_mps,
        track_deg: s.track_deg,
        landing_active: s.landing_active,
    }
}

/// The fail-safe rules: the decision to report given the monitor's decision and
/// the telemetry health. `has_telemetry` is false when no telemetry source is
/// configured (then the monitor's decision stands). `was_landing` is whether
/// the last fresh sample was in the landing sequence.
pub fn guard(
    decision: Decision,
    health: Health,
    has_telemetry: bool,
    fail_safe: FailSafe,
    was_landing: bool,
) -> (Decision, Option<String>) {
    if !has_telemetry {
        return (decision, None);
    }
    let reason = match health {
        Health::Ok => return (decision, None),
        Health::NoData => "no telemetry yet",
        Health::Stale { .. } => "telemetry stale",
        Health::Silent { .. } => "telemetry link silent",
    };
    if matches!(health, Health::Silent { .. }) && fail_safe == FailSafe::Abort && was_landing {
        return (Decision::Abort, Some(reason.to_string()));
    }
    match decision {
        // Never LAND on stale or missing telemetry.
        Decision::Land | Decision::Standby => (Decision::Standby, Some(reason.to_string())),
        // An ABORT the monitor saw in the image stands.
        Decision::Abort => (Decision::Abort, Some(reason.to_string())),
    }
}

struct Core {
    tel: TelemetryState,
    out: DecisionLink,
    bad: u64,
    bad_logged: u64,
    statustexts: u64,
    was_landing: bool,
}

fn word(d: Decision) -> &'static str {
    match d {
        Decision::Standby => "STANDBY",
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
    }
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

fn lock(core: &Mutex<Core>) -> std::sync::MutexGuard<'_, Core> {
    core.lock().unwrap_or_else(|p| p.into_inner())
}

fn send_all(
    link: Option<&MavLink>,
    msgs: &[MavMessage],
    core: &mut Core,
    log: &(dyn Fn(&str) + Sync),
) {
    let Some(link) = link else {
        return;
    };
    for m in msgs {
        if matches!(m, MavMessage::STATUSTEXT(_)) {
            core.statustexts += 1;
        }
        if let Err(e) = link.send(m) {
            log(&format!("warning: {e}"));
        }
    }
}

fn handle_incoming(
    item: Incoming,
    core: &mut Core,
    link: Option<&MavLink>,
    log: &(dyn Fn(&str) + Sync),
) {
    match item {
        Incoming::Mavlink { t, header, msg } => {
            let replies = core.tel.ingest(&header, &msg, t);
            core.out.set_target(core.tel.target());
            core.out.on_message(&header, &msg, t);
            send_all(link, &replies, core, log);
        }
        Incoming::XPlane { t, data } => core.tel.ingest_xplane(&data, t),
        Incoming::Bad { what, .. } => {
            core.bad += 1;
            if core.bad_logged < 10 {
                core.bad_logged += 1;
                log(&format!("link: {what}"));
            }
        }
    }
}

fn spawn_link_thread(
    rx: Receiver<Incoming>,
    core: Arc<Mutex<Core>>,
    link: Option<MavLink>,
    clock: Clock,
    stop: Arc<AtomicBool>,
    log: Arc<dyn Fn(&str) + Send + Sync>,
) -> JoinHandle<()> {
    std::thread::spawn(move || {
        let mut last_hb = f64::NEG_INFINITY;
        while !stop.load(Ordering::Relaxed) {
            let first = rx.recv_timeout(Duration::from_millis(20));
            let mut g = lock(&core);
            match first {
                Ok(item) => {
                    handle_incoming(item, &mut g, link.as_ref(), &*log);
                    while let Ok(item) = rx.try_recv() {
                        handle_incoming(item, &mut g, link.as_ref(), &*log);
                    }
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => {
                    drop(g);
                    std::thread::sleep(Duration::from_millis(20));
                    g = lock(&core);
                }
            }
            let t = clock.now_s();
            let mut msgs = g.tel.tick(t);
            msgs.extend(g.out.tick(t));
            if t - last_hb >= 1.0 {
                msgs.push(own_heartbeat());
                last_hb = t;
            }
            send_all(link.as_ref(), &msgs, &mut g, &*log);
            for e in g.tel.drain_events() {
                log(&format!("link: {e}"));
            }
            for e in g.out.drain_events() {
                log(&format!("decision: {e}"));
            }
        }
    })
}

fn record_json(
    rec: &FrameRecord,
    decision: Decision,
    reason: &Option<String>,
    health: Health,
    sample: &Option<LinkSample>,
    latency_ms: f64,
    dropped: u64,
) -> serde_json::Value {
    serde_json::json!({
        "frame": rec.frame,
        "time_s": rec.time_s,
        "decision": word(decision),
        "monitor_decision": word(rec.decision),
        "reason": reason,
        "active": rec.active,
        "detected": rec.detected,
        "bbox": rec.bbox,
        "source": format!("{:?}", rec.source).to_lowercase(),
        "counter": rec.counter,
        "confidence": rec.confidence,
        "distance_m": rec.distance_m,
        "ms": rec.ms,
        "latency_ms": latency_ms,
        "dropped_total": dropped,
        "telemetry": health.word(),
        "landing_active": sample.map(|s| s.landing_active),
        "mission_seq": sample.and_then(|s| s.mission_seq),
        "note": rec.note,
    })
}

/// Runs the live loop until the frames end. JSON lines go to `out`, log lines to `log`.
pub fn run_live(
    monitor: &mut Monitor,
    opts: &LiveOptions,
    out: &mut dyn Write,
    log: Arc<dyn Fn(&str) + Send + Sync>,
) -> Result<LiveSummary, LinkError> {
    run_live_with(monitor, opts, out, log, &mut |_, _, _| {})
}

/// Sees every processed frame of the live loop: the monitor's record, the
/// frame (if it decoded) and the JSON line written for it (whose `decision`
/// is the one reported after the fail-safe rules). Called on the monitor's
/// thread: it must not block.
pub type FrameObserver<'a> =
    dyn FnMut(&FrameRecord, Option<&image::RgbImage>, &serde_json::Value) + 'a;

/// [`run_live`] that also hands every processed frame to `observer` (e.g. the
/// operator view).
pub fn run_live_with(
    monitor: &mut Monitor,
    opts: &LiveOptions,
    out: &mut dyn Write,
    log: Arc<dyn Fn(&str) + Send + Sync>,
    observer: &mut FrameObserver<'_>,
) -> Result<LiveSummary, LinkError> {
    let clock = Clock::start();
    let has_live_telemetry = opts.mavlink.is_some() || opts.xplane.is_some();
    let mut tlog = match &opts.tlog {
        Some((p, offset)) => {
            let log_file = read_tlog(p)?;
            log(&format!(
                "tlog {}: {} records, {} corrupt, {} unknown",
                p.display(),
                log_file.records.len(),
                log_file.corrupt,
                log_file.unknown
            ));
            for pr in log_file.problems.iter().take(5) {
                log(&format!("tlog: {pr}"));
            }
            Some(TlogTelemetry::new(
                log_file,
                opts.telemetry.clone(),
                *offset,
            ))
        }
        None => None,
    };
    let rows = if tlog.is_some() {
        None
    } else {
        opts.rows.as_ref()
    };
    let has_telemetry = has_live_telemetry || tlog.is_some() || rows.is_some();

    let (tx, rx) = channel::<Incoming>();
    let link = match &opts.mavlink {
        Some(addr) => {
            let l = MavLink::open(addr, opts.system_id, opts.component_id)?;
            l.spawn_reader(clock, tx.clone());
            log(&format!("mavlink: listening on {addr}"));
            Some(l)
        }
        None => None,
    };
    if let Some(bind) = &opts.xplane {
        spawn_xplane_listener(bind, clock, tx.clone())?;
        log(&format!("x-plane: listening on {bind}"));
    }
    drop(tx);
    let core = Arc::new(Mutex::new(Core {
        tel: TelemetryState::new(opts.telemetry.clone()),
        out: DecisionLink::new(opts.output.clone(), 0.0),
        bad: 0,
        bad_logged: 0,
        statustexts: 0,
        was_landing: false,
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let link_thread = spawn_link_thread(
        rx,
        Arc::clone(&core),
        link.clone(),
        clock,
        Arc::clone(&stop),
        Arc::clone(&log),
    );

    // Wait for the autopilot, its mission and fresh telemetry.
    if has_live_telemetry && opts.wait_for_link_s > 0.0 {
        let deadline = clock.now_s() + opts.wait_for_link_s;
        loop {
            let t = clock.now_s();
            let ready = {
                let g = lock(&core);
                let mission_ok = opts.mavlink.is_none()
                    || !opts.telemetry.request_mission
                    || g.tel.mission().is_complete();
                mission_ok && g.tel.health(t) == Health::Ok
            };
            if ready {
                log(&format!("link ready after {t:.2} s"));
                break;
            }
            if t >= deadline {
                log(&format!(
                    "warning: link not ready after {:.1} s; starting anyway (STANDBY until telemetry is fresh)",
                    opts.wait_for_link_s
                ));
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    let slot = LatestSlot::new();
    let mut stream_stats = None;
    let producer = match &opts.frames {
        FrameFeed::Images { paths, fps } => spawn_image_files(
            paths.clone(),
            *fps,
            opts.expected_size,
            clock,
            Arc::clone(&slot),
            opts.pace,
        ),
        FrameFeed::Video(p) => spawn_video(p.clone(), clock, Arc::clone(&slot), opts.pace)?,
        FrameFeed::Stream { source, timeout_s } => {
            let (h, stats) = spawn_stream(
                source,
                clock,
                Arc::clone(&slot),
                opts.pace,
                StreamOptions {
                    timeout_s: *timeout_s,
                    expected_size: opts.expected_size,
                },
            )?;
            log(&format!("stream: receiving {}", source.describe()));
            stream_stats = Some(stats);
            h
        }
    };

    let mut summary = LiveSummary::default();
    let mut latencies = Vec::new();
    let mut monitor_ms = Vec::new();
    let mut last_frame_t = clock.now_s();
    let mut last_decision: Option<Decision> = None;
    let mut frame_timeout_reported = false;
    loop {
        match slot.take(Duration::from_millis(50)) {
            Take::Frame(f) => {
                last_frame_t = clock.now_s();
                frame_timeout_reported = false;
                if f.image.is_none() {
                    summary.decode_failures += 1;
                    if let Some(n) = &f.note {
                        log(&format!("frame {}: {n}", f.index));
                    }
                }
                // Telemetry aligned to the frame.
                let (frame_time, health, sample) = match (tlog.as_mut(), rows) {
                    (Some(r), _) => {
                        let (h, s) = r.advance_to(f.source_time_s);
                        for e in r.state_mut().drain_events() {
                            log(&format!("tlog: {e}"));
                        }
                        (f.source_time_s, h, s)
                    }
                    (None, Some(r)) => r.at(f.index, f.source_time_s),
                    (None, None) => {
                        let t = clock.now_s();
                        let (h, s) = lock(&core).tel.sample(t);
                        (f.time_s, h, s)
                    }
                };
                let rec = monitor.step(FrameInput {
                    index: f.index,
                    time_s: frame_time,
                    image: f.image.as_ref(),
                    telemetry: sample.as_ref().map(to_monitor_sample),
                });
                let mut g = lock(&core);
                if let Some(s) = &sample {
                    g.was_landing = s.landing_active;
                }
                let (decision, reason) = guard(
                    rec.decision,
                    health,
                    has_telemetry,
                    opts.fail_safe,
                    g.was_landing,
                );
                if decision != rec.decision {
                    summary.guarded += 1;
                }
                // The go-around is armed by an ABORT the evidence backs: the
                // counter at or below the monitor's abort threshold, or the
                // decision gate, or the silent-link fail-safe. Other ABORTs (a
                // stale detection, a configured fail-safe) are reported with the
                // go-around held. (Before any evidence the monitor reports
                // STANDBY, not ABORT.)
                let armed = decision == Decision::Abort
                    && (rec.decision != Decision::Abort
                        || rec.counter <= opts.evidence_counter
                        || rec.gate_passed);
                let reason = match reason {
                    None if decision == Decision::Abort && !armed => {
                        Some("not confirmed, go-around held".to_string())
                    }
                    r => r,
                };
                let t_dec = clock.now_s();
                let msgs = g.out.on_report(
                    &Report {
                        frame: rec.frame,
                        decision,
                        counter: rec.counter,
                        confidence: rec.confidence,
                        distance_m: rec.distance_m,
                        reason: reason.clone(),
                        armed,
                    },
                    t_dec,
                );
                send_all(link.as_ref(), &msgs, &mut g, &*log);
                for e in g.out.drain_events() {
                    log(&format!("decision: {e}"));
                }
                drop(g);
                let latency_ms = (t_dec - f.time_s) * 1e3;
                latencies.push(latency_ms);
                monitor_ms.push(rec.ms);
                summary.frames_processed += 1;
                summary.decisions[match decision {
                    Decision::Standby => 0,
                    Decision::Land => 1,
                    Decision::Abort => 2,
                }] += 1;
                last_decision = Some(decision);
                let mut j = record_json(
                    &rec,
                    decision,
                    &reason,
                    health,
                    &sample,
                    latency_ms,
                    slot.dropped(),
                );
                j["go_around_armed"] = serde_json::Value::Bool(armed);
                observer(&rec, f.image.as_ref(), &j);
                let _ = writeln!(out, "{j}");
                let _ = out.flush();
            }
            Take::Timeout => {
                let t = clock.now_s();
                if !frame_timeout_reported
                    && summary.frames_processed > 0
                    && t - last_frame_t > opts.frame_timeout_s
                {
                    frame_timeout_reported = true;
                    log(&format!(
                        "warning: no camera frame for {:.1} s",
                        t - last_frame_t
                    ));
                    let mut g = lock(&core);
                    let msgs = g.out.on_report(
                        &Report {
                            frame: summary.frames_processed,
                            decision: Decision::Standby,
                            counter: 0,
                            confidence: 0.0,
                            distance_m: -1.0,
                            reason: Some("no camera frames".into()),
                            armed: false,
                        },
                        t,
                    );
                    send_all(link.as_ref(), &msgs, &mut g, &*log);
                    last_decision = Some(Decision::Standby);
                    let _ = writeln!(
                        out,
                        "{}",
                        serde_json::json!({"event": "no_frames", "time_s": t, "decision": "STANDBY"})
                    );
                }
            }
            Take::Closed(note) => {
                if let Some(n) = &note {
                    log(&format!("frames ended: {n}"));
                }
                summary.frames_end = note;
                break;
            }
        }
    }
    let _ = producer.join();

    // Let a pending go-around handshake finish.
    let linger_end = clock.now_s() + opts.linger_s;
    while clock.now_s() < linger_end {
        let pending = matches!(
            lock(&core).out.go_around(),
            Some(GoAroundStatus::Pending { .. })
        );
        if !pending {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    stop.store(true, Ordering::Relaxed);
    let _ = link_thread.join();

    let g = lock(&core);
    let c: Counters = match &tlog {
        Some(r) => r.state().counters(),
        None => g.tel.counters(),
    };
    summary.frames_dropped = slot.dropped();
    summary.final_decision = last_decision.map_or("NONE", word).to_string();
    summary.go_arounds = g.out.go_arounds_started();
    summary.go_around = g.out.go_around().map(|s| format!("{s:?}"));
    summary.telemetry_accepted = c.accepted;
    summary.telemetry_out_of_order = c.out_of_order;
    summary.telemetry_invalid = c.invalid;
    summary.telemetry_other_system = c.other_system;
    summary.telemetry_stale = c.stale;
    summary.telemetry_implausible = c.implausible;
    summary.telemetry_reboots = c.reboots;
    summary.bad_packets = g.bad;
    summary.statustexts_sent = g.statustexts;
    let n = latencies.len().max(1) as f64;
    summary.latency_ms_mean = latencies.iter().sum::<f64>() / n;
    summary.monitor_ms_mean = monitor_ms.iter().sum::<f64>() / monitor_ms.len().max(1) as f64;
    latencies.sort_by(f64::total_cmp);
    summary.latency_ms_p95 = percentile(&latencies, 0.95);
    summary.latency_ms_max = latencies.last().copied().unwrap_or(0.0);
    summary.stream = stream_stats.map(|s| s.lock().unwrap_or_else(|p| p.into_inner()).clone());
    if let (FrameFeed::Stream { source, .. }, Some(s)) = (&opts.frames, &summary.stream) {
        if s.pictures == 0 {
            // Not one picture: the camera is not there or does not send H.264.
            return Err(LinkError::Stream {
                stream: source.describe(),
                message: summary
                    .frames_end
                    .clone()
                    .unwrap_or_else(|| format!("{}: no picture decoded", source.describe())),
            });
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn never_land_on_stale_or_missing_telemetry() {
        for h in [
            Health::NoData,
            Health::Stale { age_s: 2.0 },
            Health::Silent { since_s: 5.0 },
        ] {
            for fs in [FailSafe::Standby, FailSafe::Abort] {
                for was in [false, true] {
                    let (d, why) = guard(Decision::Land, h, true, fs, was);
                    assert_ne!(d, Decision::Land, "{h:?} {fs:?} {was}");
                    assert!(why.is_some());
                }
            }
        }
        assert_eq!(
            guard(Decision::Land, Health::Ok, true, FailSafe::Standby, true),
            (Decision::Land, None)
        );
        // Without a telemetry source the monitor decides alone.
        assert_eq!(
            guard(
                Decision::Land,
                Health::NoData,
                false,
                FailSafe::Standby,
                false
            )
            .0,
            Decision::Land
        );
    }

    #[test]
    fn silent_link_fail_safe() {
        let silent = Health::Silent { since_s: 4.0 };
        assert_eq!(
            guard(Decision::Land, silent, true, FailSafe::Standby, true),
            (Decision::Standby, Some("telemetry link silent".into()))
        );
        assert_eq!(
            guard(Decision::Land, silent, true, FailSafe::Abort, true).0,
            Decision::Abort
        );
        assert_eq!(
            guard(Decision::Standby, silent, true, FailSafe::Abort, false).0,
            Decision::Standby,
            "not in a landing: no abort"
        );
        assert_eq!(
            guard(
                Decision::Abort,
                Health::Stale { age_s: 1.5 },
                true,
                FailSafe::Standby,
                true
            )
            .0,
            Decision::Abort
        );
    }
}
