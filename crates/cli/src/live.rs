//! `glidepath live`: the monitor on live telemetry (MAVLink, X-Plane or a
//! recorded .tlog) and frames (image directory or video file at their real
//! rate, or a network camera: RTSP, RTP/H.264), with the decision sent back
//! to the autopilot. See docs/live.md.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Context};
use glidepath_io::FrameSource;
use glidepath_link::decision_out::DecisionOutConfig;
use glidepath_link::frames::{list_images, Pace};
use glidepath_link::live::{run_live_with, FailSafe, FrameFeed, LiveOptions};
use glidepath_link::mission::LandingRule;
use glidepath_link::rows::{RowMatch, RowTelemetry};
use glidepath_link::stream::parse_stream;
use glidepath_link::telemetry::{Activation, TelemetryConfig};
use glidepath_monitor::{DecisionMode, Monitor, ReferenceLibrary, TelemetryMode};

use crate::inputs::ScenarioArgs;

/// How the monitor is activated.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum ActivateArg {
    /// When the autopilot's current mission item is in the landing sequence.
    Mission,
    /// On every frame with fresh telemetry (X-Plane without a mission).
    Always,
    /// Within --activate-within-m of runway.json's landing point.
    Distance,
}

/// Which mission items are the landing.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LandingRuleArg {
    /// Items after DO_LAND_START up to NAV_LAND (a lone NAV_LAND counts by itself).
    AfterLandStart,
    /// Only NAV_LAND items.
    LandItem,
}

/// Silent-link behaviour.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum OnSilentArg {
    /// Report STANDBY.
    Standby,
    /// Report ABORT when the link dies during the landing sequence.
    Abort,
}

/// RTSP transport.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum RtspTransportArg {
    /// RTP interleaved on the RTSP TCP connection (works through NAT and firewalls).
    Tcp,
    /// RTP over UDP (lower latency on a clean LAN; lost packets are not resent).
    Udp,
}

/// Arguments of `glidepath live`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The scenario, camera, references, frames and monitor settings.
    #[command(flatten)]
    pub paths: ScenarioArgs,
    /// A directory of frames (PNG/JPEG, sorted by name), played at --fps.
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// A network camera: rtsp://[user:pass@]host[:port]/path, rtp://0.0.0.0:5004 (RTP/H.264 over UDP), or an .sdp file.
    #[arg(long)]
    pub stream: Option<String>,
    /// RTSP transport for --stream rtsp://…
    #[arg(long, value_enum, default_value = "tcp")]
    pub rtsp_transport: RtspTransportArg,
    /// End the run when the stream gave no picture for this long, seconds (0 = wait forever).
    #[arg(long, default_value_t = 10.0)]
    pub stream_timeout: f64,
    /// Frame rate of --frames.
    #[arg(long, default_value_t = 10.0)]
    pub fps: f64,
    /// Process every frame as fast as possible, dropping none (for recorded inputs).
    #[arg(long)]
    pub replay: bool,
    /// MAVLink connection: udpin:0.0.0.0:14550, udpout:host:port, tcpout:host:5760, serial:/dev/ttyUSB0:57600.
    #[arg(long)]
    pub mavlink: Option<String>,
    /// Listen for X-Plane DATA output on this address (e.g. 0.0.0.0:49003).
    #[arg(long)]
    pub xplane: Option<String>,
    /// A recorded MAVLink log as the telemetry.
    #[arg(long)]
    pub tlog: Option<PathBuf>,
    /// Video time 0 is this many seconds after the first tlog record.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub tlog_offset: f64,
    /// Send MAV_CMD_DO_GO_AROUND on ABORT (otherwise only STATUSTEXT).
    #[arg(long)]
    pub allow_go_around: bool,
    /// Go-around altitude (param1), metres; 0 = the autopilot's default.
    #[arg(long, default_value_t = 0.0)]
    pub go_around_alt: f32,
    /// Seconds between go-around resends until COMMAND_ACK.
    #[arg(long, default_value_t = 0.5)]
    pub retry_interval: f64,
    /// Go-around commands sent at most.
    #[arg(long, default_value_t = 6)]
    pub max_attempts: u32,
    /// Telemetry older than this is stale (no LAND), seconds.
    #[arg(long, default_value_t = 1.0)]
    pub stale_after: f64,
    /// Nothing from the aircraft for this long: link silent, seconds.
    #[arg(long, default_value_t = 3.0)]
    pub silent_after: f64,
    /// What to report when the link goes silent.
    #[arg(long, value_enum, default_value = "standby")]
    pub on_silent: OnSilentArg,
    /// How the monitor is activated.
    #[arg(long, value_enum, default_value = "mission")]
    pub activate: ActivateArg,
    /// Radius for --activate distance, metres.
    #[arg(long, default_value_t = 1500.0)]
    pub activate_within_m: f64,
    /// Which mission items are the landing.
    #[arg(long, value_enum, default_value = "after-land-start")]
    pub landing_rule: LandingRuleArg,
    /// Only listen to this autopilot system id.
    #[arg(long)]
    pub target_system: Option<u8>,
    /// Our MAVLink system id.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// Our MAVLink component id (191 = onboard computer).
    #[arg(long, default_value_t = 191)]
    pub compid: u8,
    /// Wait up to this long for the autopilot, mission and fresh telemetry before the first frame, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub wait_for_link: f64,
    /// Keep the link up after the last frame this long at most, to finish a go-around handshake.
    #[arg(long, default_value_t = 5.0)]
    pub linger: f64,
    /// No frame for this long → STANDBY with a message, seconds.
    #[arg(long, default_value_t = 2.0)]
    pub frame_timeout: f64,
    /// Only warnings and errors on stderr: no per-decision log and no
    /// end-of-run summary (the JSON lines on stdout are unchanged).
    #[arg(long, short)]
    pub quiet: bool,
    /// The operator view.
    #[command(flatten)]
    pub web: crate::web::WebArgs,
}

/// Whether a log line is a warning or an error (kept with `--quiet`).
fn is_warning(s: &str) -> bool {
    let l = s.to_ascii_lowercase();
    [
        "warning", "error", "fail", "cannot", "lost", "silent", "stale",
    ]
    .iter()
    .any(|w| l.contains(w))
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let given = [
        args.frames.is_some(),
        args.paths.video.is_some(),
        args.stream.is_some(),
    ];
    if given.iter().filter(|&&g| g).count() > 1 {
        bail!("give one of --frames, --video and --stream");
    }
    let sources = [
        args.mavlink.is_some(),
        args.xplane.is_some(),
        args.tlog.is_some(),
    ];
    // The monitor's settings (the image limit applies to the inputs).
    let live_links = sources.iter().any(|&s| s);
    let cfg = args.paths.load_config(|cfg| {
        if live_links {
            // Live links: STANDBY until telemetry says the landing is on.
            cfg.telemetry.mode = TelemetryMode::Required;
            cfg.telemetry.timeout_s = args.stale_after;
        }
    })?;
    // Camera, references, runway and frames.
    let inputs = args.paths.resolve(&cfg.run.image_limits())?;
    let frames = match (&args.frames, &args.stream, inputs.frames.clone()) {
        (Some(d), _, _) => FrameFeed::Images {
            paths: list_images(d)?,
            fps: args.fps,
        },
        (_, Some(s), _) => {
            if args.replay {
                bail!("--replay is for recorded frames; a stream arrives in real time");
            }
            if args.stream_timeout.is_nan() || args.stream_timeout < 0.0 {
                bail!("--stream-timeout must be 0 or more seconds");
            }
            FrameFeed::Stream {
                source: parse_stream(s, matches!(args.rtsp_transport, RtspTransportArg::Tcp))?,
                timeout_s: args.stream_timeout,
            }
        }
        (_, _, Some(FrameSource::Images(p))) => FrameFeed::Images {
            paths: p,
            fps: args.fps,
        },
        (_, _, Some(FrameSource::Video(v))) => FrameFeed::Video(v),
        (None, None, None) => {
            bail!("no frames: give --frames DIR, --video FILE, --stream URL or a scenario")
        }
    };
    if !(args.fps > 0.0 && args.fps <= 1000.0) {
        bail!("--fps {} out of range (0, 1000]", args.fps);
    }
    if args.tlog.is_some() && (args.mavlink.is_some() || args.xplane.is_some()) {
        bail!("--tlog replays recorded telemetry; do not combine it with --mavlink or --xplane");
    }
    let runway = inputs.runway.clone();
    let activation = match args.activate {
        ActivateArg::Mission => {
            if args.xplane.is_some() && args.mavlink.is_none() {
                bail!("X-Plane sends no mission: use --activate always or --activate distance (or add --mavlink)");
            }
            Activation::Mission
        }
        ActivateArg::Always => Activation::Always,
        ActivateArg::Distance => {
            let Some(r) = &runway else {
                bail!("--activate distance needs runway.json (--runway or a scenario with one)");
            };
            Activation::Distance {
                lat_deg: r.landing_point.lat,
                lon_deg: r.landing_point.lon,
                within_m: args.activate_within_m,
            }
        }
    };

    // The monitor.
    let library = ReferenceLibrary::load_with_cache(
        &inputs.refs_dir,
        &inputs.references,
        cfg.reference_features(),
        cfg.sift.cache,
        &cfg.run.image_limits(),
    )?;
    for p in &library.problems {
        eprintln!("warning: {p}");
    }
    let camera = inputs.camera.clone();
    let expected_size = Some((camera.width, camera.height));
    let evidence_counter = match cfg.decision.mode {
        DecisionMode::Paper => -1,
        DecisionMode::Default => cfg.decision.abort_below,
    };
    let mut monitor = Monitor::new(cfg, library, camera, runway)?;

    let telemetry = telemetry_config(&args, activation);
    let rows = if live_links {
        // A live source (or a .tlog) is the telemetry.
        None
    } else {
        scenario_rows(&args, inputs.telemetry.as_ref(), &frames, &telemetry)
    };
    let opts = LiveOptions {
        mavlink: args.mavlink.clone(),
        xplane: args.xplane.clone(),
        tlog: args.tlog.clone().map(|p| (p, args.tlog_offset)),
        rows,
        frames,
        pace: if args.replay {
            Pace::Replay
        } else {
            Pace::RealTime
        },
        telemetry,
        output: DecisionOutConfig {
            allow_go_around: args.allow_go_around,
            retry_interval_s: args.retry_interval,
            max_attempts: args.max_attempts.max(1),
            values_interval_s: 0.2,
            go_around_alt_m: args.go_around_alt,
        },
        fail_safe: match args.on_silent {
            OnSilentArg::Standby => FailSafe::Standby,
            OnSilentArg::Abort => FailSafe::Abort,
        },
        system_id: args.sysid,
        component_id: args.compid,
        wait_for_link_s: args.wait_for_link,
        linger_s: args.linger,
        frame_timeout_s: args.frame_timeout,
        expected_size,
        evidence_counter,
    };
    let start = std::time::Instant::now();
    let quiet = args.quiet;
    let log: Arc<dyn Fn(&str) + Send + Sync> = Arc::new(move |s: &str| {
        if !quiet || is_warning(s) {
            eprintln!("[{:8.3}] {s}", start.elapsed().as_secs_f64());
        }
    });
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    let web = crate::web::start(&args.web)?;
    if let Some(w) = &web {
        w.set_source(&match (&opts.frames, &args.frames) {
            (FrameFeed::Stream { source, .. }, _) => source.describe(),
            (FrameFeed::Images { .. }, Some(d)) => d.display().to_string(),
            _ => crate::web::source_name(&args.paths),
        });
    }
    let summary = run_live_with(&mut monitor, &opts, &mut out, log, &mut |rec, im, j| {
        if let Some(w) = &web {
            w.publish_with(rec, im, Some(j));
        }
    })?;
    if !args.quiet {
        print_summary(&summary);
    }
    if let Some(p) = &args.paths.summary_json {
        std::fs::write(p, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    crate::web::finish(&args.web, web);
    Ok(())
}

/// The live link's telemetry rules from the command line.
fn telemetry_config(args: &Args, activation: Activation) -> TelemetryConfig {
    TelemetryConfig {
        stale_after_s: args.stale_after,
        silent_after_s: args.silent_after,
        landing_rule: match args.landing_rule {
            LandingRuleArg::AfterLandStart => LandingRule::AfterLandStart,
            LandingRuleArg::LandItem => LandingRule::LandItemOnly,
        },
        activation,
        target_system: args.target_system,
        request_mission: args.mavlink.is_some(),
    }
}

/// Without a live source: the scenario's telemetry.csv, matched to its own
/// frames as `run` matches them (image frames by number, a video by time).
/// Frames from `--frames` or `--stream` are not the scenario's: the rows are
/// not used for them (with a warning).
fn scenario_rows(
    args: &Args,
    rows: Option<&Vec<glidepath_io::TelemetryRow>>,
    frames: &FrameFeed,
    cfg: &TelemetryConfig,
) -> Option<RowTelemetry> {
    let rows = rows?;
    match frames {
        FrameFeed::Images { .. } if args.frames.is_none() => Some(RowTelemetry::new(
            rows.clone(),
            RowMatch::Frame,
            cfg.clone(),
        )),
        FrameFeed::Video(_) => Some(RowTelemetry::new(rows.clone(), RowMatch::Time, cfg.clone())),
        _ => {
            eprintln!(
                "warning: the scenario's telemetry.csv is not used: it belongs to the \
                 scenario's frames, not to --frames or --stream (give --mavlink, --xplane \
                 or --tlog for telemetry)"
            );
            None
        }
    }
}

/// The end-of-run summary on stderr.
fn print_summary(summary: &glidepath_link::live::LiveSummary) {
    eprintln!(
        "live: {} frames processed, {} dropped (keep-latest), {} decode failures; decisions STANDBY {} LAND {} ABORT {}; final {}",
        summary.frames_processed,
        summary.frames_dropped,
        summary.decode_failures,
        summary.decisions[0],
        summary.decisions[1],
        summary.decisions[2],
        summary.final_decision
    );
    eprintln!(
        "live: latency frame→decision mean {:.1} ms, p95 {:.1} ms, max {:.1} ms; monitor {:.1} ms/frame; go-arounds {} ({}); STATUSTEXT sent {}",
        summary.latency_ms_mean,
        summary.latency_ms_p95,
        summary.latency_ms_max,
        summary.monitor_ms_mean,
        summary.go_arounds,
        summary.go_around.as_deref().unwrap_or("none"),
        summary.statustexts_sent
    );
    eprintln!(
        "live: telemetry used {}, out of order {}, stale {}, implausible {}, invalid {}, other systems {}, reboots {}, undecodable {}",
        summary.telemetry_accepted,
        summary.telemetry_out_of_order,
        summary.telemetry_stale,
        summary.telemetry_implausible,
        summary.telemetry_invalid,
        summary.telemetry_other_system,
        summary.telemetry_reboots,
        summary.bad_packets
    );
    if let Some(s) = &summary.stream {
        let r = &s.rtp;
        eprintln!(
            "live: stream {} received, {} pictures decoded, {} decode errors, {} wrong size; RTP {} packets, {} lost, {} late/duplicate, {} bad payloads, {} pictures dropped as damaged, {} skipped waiting for an IDR",
            s.received,
            s.pictures,
            s.decode_errors,
            s.wrong_size,
            r.packets,
            r.lost + s.rtsp_lost,
            r.late_or_duplicate,
            r.bad_payloads,
            r.damaged,
            r.waiting_for_idr
        );
    }
}
