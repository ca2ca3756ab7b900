//! `glidepath run`: the monitor over a recorded or simulated scenario.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use glidepath_io::{read_telemetry, Decision, FrameSource, ResultWriter, TelemetryRow};
use glidepath_monitor::{
    Config, DecisionMode, FrameInput, FrameRecord, Monitor, ReferenceLibrary, Stills,
    TelemetrySample, TrackerChoice,
};
use glidepath_video::annotate::{draw_overlay, Overlay};
use glidepath_video::{AnnotateSink, VideoReader};
use image::RgbImage;

use crate::inputs::{Inputs, ScenarioArgs};
use crate::outputs::{
    annotate_target, check_annotate_dir, check_outputs, is_stdout, partial_path, AnnotateTarget,
    JsonLines, NotesLog,
};

/// The decision rule on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum DecisionArg {
    /// The seed paper's static-point counter, exactly.
    Paper,
    /// Crab-corrected flight-path point, hysteresis, gate, freshness.
    Default,
}

/// The tracker on the command line.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TrackerArg {
    /// CSR-DCF (the paper's).
    Csrt,
    /// Kernelised correlation filter.
    Kcf,
    /// MOSSE.
    Mosse,
    /// Detect on every frame.
    None,
}

/// Arguments of `glidepath run`.
#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The scenario, camera, references, frames and monitor settings.
    #[command(flatten)]
    pub paths: ScenarioArgs,
    /// Where to write results.csv.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write one JSON object per frame and line (the results.csv fields
    /// and the note; null where a value is missing) to FILE, or to standard
    /// output with `-` (the summary then goes to standard error).
    #[arg(long, value_name = "FILE|-")]
    pub jsonl: Option<PathBuf>,
    /// Decision rule (overrides the config's decision.mode).
    #[arg(long, value_enum)]
    pub decision: Option<DecisionArg>,
    /// Tracker (overrides the config's track.tracker).
    #[arg(long, value_enum)]
    pub tracker: Option<TrackerArg>,
    /// Every frame is an independent image (stills seconds apart): no track,
    /// keyframe, pooling or anything else carried between frames, SIFT on the
    /// whole frame at full size (the config's run.stills). This is the default
    /// for image frames without a clock (no telemetry times, no --fps).
    #[arg(long)]
    pub stills: bool,
    /// telemetry.csv (instead of the scenario's; aligned to frames by time for --video).
    #[arg(long)]
    pub telemetry: Option<PathBuf>,
    /// Write annotated frames: a path ending in .mp4 gives an H.264 video, a
    /// directory (an existing one, or a name without an extension) PNG frames,
    /// rtp://HOST:PORT an RTP/H.264 stream over UDP (QGroundControl listens on
    /// 5600); anything else is refused.
    #[arg(long, value_name = "OUT.mp4|DIR|rtp://HOST:PORT")]
    pub annotate: Option<PathBuf>,
    /// With --annotate rtp://…: write the stream's SDP to FILE, for players
    /// that need one (ffplay, VLC); rewritten with the H.264 parameter sets
    /// after the first frame.
    #[arg(long, value_name = "FILE", requires = "annotate")]
    pub annotate_sdp: Option<PathBuf>,
    /// Write the monitor's per-frame notes (why a detection was rejected, which
    /// fallback found the runway) as CSV: frame,source,decision,reference,inliers,note.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// The frame rate of image frames without telemetry times: they are then
    /// a video, tracked between detections. Without it (and without
    /// telemetry) image frames carry no clock and are taken as independent
    /// stills, unless the config says run.stills = false (then 30 fps).
    #[arg(long)]
    pub fps: Option<f64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// The operator view.
    #[command(flatten)]
    pub web: crate::web::WebArgs,
}

/// What a run did, for the summary and for `glidepath demo`.
#[derive(Debug, Clone)]
pub struct RunSummary {
    /// Frames processed (including failed ones).
    pub frames: u64,
    /// Whether they were taken as independent stills (`run.stills`, or no
    /// clock under "auto") rather than a video.
    pub stills: bool,
    /// Frames with the monitor active.
    pub active_frames: u64,
    /// Frames where SIFT detection ran.
    pub detect_runs: u64,
    /// Accepted detections.
    pub detections: u64,
    /// Of those, detections matched against the keyframe.
    pub keyframe_detections: u64,
    /// Of those, detections from matches pooled over frames.
    pub pooled_detections: u64,
    /// Frames reporting a runway.
    pub frames_with_runway: u64,
    /// Frames that failed to decode.
    pub decode_failures: u64,
    /// The decision after the last frame.
    pub final_decision: String,
    /// Mean monitor time per frame, ms.
    pub ms_mean: f64,
    /// 95th percentile monitor time per frame, ms.
    pub ms_p95: f64,
    /// Frames per second of the monitor alone (1000 / ms_mean).
    pub monitor_fps: f64,
    /// Frames per second over the whole loop (decode + monitor + writing).
    pub wall_fps: f64,
    /// Reference SIFT time at start, ms.
    pub library_ms: f64,
    /// Where results went.
    pub results: PathBuf,
    /// Where annotated output went, if any.
    pub annotated: Option<PathBuf>,
}

impl RunSummary {
    /// The summary as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "frames": self.frames,
            "stills": self.stills,
            "active_frames": self.active_frames,
            "detect_runs": self.detect_runs,
            "detections": self.detections,
            "keyframe_detections": self.keyframe_detections,
            "pooled_detections": self.pooled_detections,
            "frames_with_runway": self.frames_with_runway,
            "decode_failures": self.decode_failures,
            "final_decision": self.final_decision,
            "ms_mean": self.ms_mean,
            "ms_p95": self.ms_p95,
            "monitor_fps": self.monitor_fps,
            "wall_fps": self.wall_fps,
            "library_ms": self.library_ms,
            "results": self.results,
            "annotated": self.annotated,
        })
    }
}

/// The telemetry row of frame `index` (rows are usually exactly one per frame, in order).
fn row_of_frame(t: &[TelemetryRow], index: u64) -> Option<&TelemetryRow> {
    match t.get(index as usize) {
        Some(r) if r.frame == index => Some(r),
        _ => t.iter().find(|r| r.frame == index),
    }
}

/// One frame from any source.
struct FrameItem {
    index: u64,
    time_s: f64,
    image: Result<RgbImage, String>,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let summary = execute(&args)?;
    if args.jsonl.as_deref().is_some_and(is_stdout) {
        // Standard output carries the JSON lines alone.
        write_summary(&mut std::io::stderr(), &summary);
    } else {
        write_summary(&mut std::io::stdout(), &summary);
    }
    if let Some(p) = &args.paths.summary_json {
        // Written whole, then renamed: never half a summary.
        let what = || {
            format!(
                "--summary-json {}: cannot write the output file",
                p.display()
            )
        };
        let json = serde_json::to_string_pretty(&summary.to_json())?;
        if p.exists() && !p.is_file() {
            std::fs::write(p, json).with_context(what)?;
        } else {
            let tmp = partial_path(p);
            std::fs::write(&tmp, json).with_context(what)?;
            std::fs::rename(&tmp, p).with_context(what)?;
        }
    }
    Ok(())
}

/// Prints the end-of-run summary.
pub fn print_summary(s: &RunSummary) {
    write_summary(&mut std::io::stdout(), s);
}

/// Writes the end-of-run summary to `w` (errors writing it are ignored, as
/// `println!` would panic on them).
pub fn write_summary(w: &mut dyn std::io::Write, s: &RunSummary) {
    let _ = writeln!(
        w,
        "frames {} as {} (active {}), detection ran on {}, accepted {} ({} from a keyframe, {} from pooled matches), runway reported on {}, decode failures {}",
        s.frames,
        if s.stills { "independent stills" } else { "a video" },
        s.active_frames,
        s.detect_runs,
        s.detections,
        s.keyframe_detections,
        s.pooled_detections,
        s.frames_with_runway,
        s.decode_failures
    );
    let _ = writeln!(
        w,
        "final decision {}; ms/frame mean {:.2}, p95 {:.2}; monitor {:.1} fps, overall {:.1} fps; references {:.0} ms",
        s.final_decision, s.ms_mean, s.ms_p95, s.monitor_fps, s.wall_fps, s.library_ms
    );
    let _ = writeln!(w, "results: {}", s.results.display());
    if let Some(a) = &s.annotated {
        let _ = writeln!(w, "annotated: {}", a.display());
    }
}

/// Builds the monitor configuration from `--config` and the overrides.
pub fn load_config(args: &Args) -> anyhow::Result<Config> {
    args.paths.load_config(|cfg| {
        if let Some(d) = args.decision {
            cfg.decision.mode = match d {
                DecisionArg::Paper => DecisionMode::Paper,
                DecisionArg::Default => DecisionMode::Default,
            };
        }
        if let Some(t) = args.tracker {
            cfg.track.tracker = match t {
                TrackerArg::Csrt => TrackerChoice::Csrt,
                TrackerArg::Kcf => TrackerChoice::Kcf,
                TrackerArg::Mosse => TrackerChoice::Mosse,
                TrackerArg::None => TrackerChoice::None,
            };
        }
        if args.stills {
            cfg.run.stills = Stills::Yes;
        }
    })
}

/// The sample at or just before `t` (telemetry sorted by time), if any.
fn sample_at(tel: &[TelemetryRow], t: f64) -> Option<&TelemetryRow> {
    // Allow half a millisecond for timestamps rounded differently by the two recorders.
    let i = tel.partition_point(|r| r.time_s <= t + 5e-4);
    if i == 0 {
        None
    } else {
        Some(&tel[i - 1])
    }
}

/// Runs the monitor over the scenario or video in `args`; writes results (and annotation).
pub fn execute(args: &Args) -> anyhow::Result<RunSummary> {
    let web = crate::web::start(&args.web)?;
    let summary = execute_with(args, web.as_ref())?;
    crate::web::finish(&args.web, web);
    Ok(summary)
}

/// [`execute`] publishing every frame to an operator view already started.
pub fn execute_with(
    args: &Args,
    web: Option<&glidepath_web::WebSink>,
) -> anyhow::Result<RunSummary> {
    let cfg = load_config(args)?;
    if let Some(w) = web {
        w.set_source(&crate::web::source_name(&args.paths));
    }

    // Inputs, and outputs that must not overwrite them.
    let limits = cfg.run.image_limits();
    let inputs = args.paths.resolve(&limits)?;
    check_run_outputs(args, &inputs)?;
    if let Some(p) = args.paths.summary_json.as_deref().filter(|p| p.is_file()) {
        // An earlier run's summary must not pass for this one's.
        std::fs::remove_file(p).with_context(|| {
            format!(
                "--summary-json {}: cannot replace the output file",
                p.display()
            )
        })?;
    }
    let Some(frames_src) = inputs.frames.clone() else {
        bail!("no frames: give a scenario directory, or --video with --camera and --refs");
    };
    let is_video = matches!(frames_src, FrameSource::Video(_));
    let telemetry = match &args.telemetry {
        Some(p) => Some(read_telemetry(p)?),
        None => inputs.telemetry.clone(),
    };
    if let Some(fps) = args.fps.filter(|f| !(f.is_finite() && *f > 0.0)) {
        bail!("--fps {fps}: the frame rate must be a positive number of frames per second");
    }
    // Frames with no clock may be seconds apart or in any order: stills.
    let clocked = is_video || telemetry.is_some() || args.fps.is_some();
    let mut cfg = cfg;
    cfg.run.stills = cfg.run.stills.resolve(clocked);
    if cfg.run.stills.is_stills() && !args.stills {
        log::info!(
            "the frames carry no clock (no telemetry times, no --fps): each is taken as a \
             still; give --fps to track them as a video"
        );
    }
    let camera = inputs.camera.clone();
    let refs_dir = inputs.refs_dir.clone();

    // The reference library, its features computed once.
    let t_lib = Instant::now();
    let library = ReferenceLibrary::load_with_cache(
        &refs_dir,
        &inputs.references,
        cfg.reference_features(),
        cfg.sift.cache,
        &limits,
    )?;
    let library_ms = t_lib.elapsed().as_secs_f64() * 1e3;
    log::info!(
        "references: {} from {} in {:.0} ms",
        inputs.references.references.len(),
        refs_dir.display(),
        library_ms
    );
    for p in &library.problems {
        eprintln!("warning: {p}");
    }
    let stills = cfg.run.stills.is_stills();
    let mut monitor = Monitor::new(cfg, library, camera.clone(), inputs.runway.clone())?;

    // Telemetry sorted by time, for alignment.
    let mut tel_sorted = telemetry.clone();
    if let Some(t) = tel_sorted.as_mut() {
        t.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
    }

    // Frames.
    // A given --fps is a positive rate (checked above).
    let fps = args.fps.unwrap_or(30.0);
    // The rate the annotated output is made for (the encoder's rate control,
    // an RTP stream's IDR period and its SDP): --fps, else the telemetry's
    // or the video's own rate.
    let mut sink_fps = args
        .fps
        .or_else(|| tel_sorted.as_deref().and_then(rows_fps))
        .unwrap_or(fps);
    let (total, frames): (Option<u64>, Box<dyn Iterator<Item = FrameItem>>) = match frames_src {
        FrameSource::Images(paths) => {
            let n = paths.len() as u64;
            let cam = camera.clone();
            let camera_path = inputs.camera_path.clone();
            let tel = telemetry.clone();
            let it = paths.into_iter().enumerate().map(move |(i, p)| {
                let index = i as u64;
                let time_s = tel
                    .as_ref()
                    .and_then(|t| row_of_frame(t, index))
                    .map(|r| r.time_s)
                    .unwrap_or(index as f64 / fps);
                let image = glidepath_io::load_image_limited(&p, &cam, &camera_path, &limits)
                    .map_err(|e| e.to_string());
                FrameItem {
                    index,
                    time_s,
                    image,
                }
            });
            (Some(n), Box::new(it))
        }
        FrameSource::Video(path) => {
            let reader =
                VideoReader::open(&path).with_context(|| format!("opening {}", path.display()))?;
            if (reader.width(), reader.height()) != (camera.width, camera.height) {
                bail!(
                    "{}: video is {}x{} but camera.json says {}x{}",
                    path.display(),
                    reader.width(),
                    reader.height(),
                    camera.width,
                    camera.height
                );
            }
            if args.fps.is_none() {
                sink_fps = reader
                    .mean_fps()
                    .and_then(plausible_fps)
                    .unwrap_or(sink_fps);
            }
            let n = reader.frame_count() as u64;
            let mut next_index = 0u64;
            let mut failed = false;
            let it = reader.map_while(move |r| {
                if failed {
                    return None;
                }
                match r {
                    Ok(f) => {
                        next_index = f.index + 1;
                        Some(FrameItem {
                            index: f.index,
                            time_s: f.time_s,
                            image: Ok(f.image),
                        })
                    }
                    Err(e) => {
                        // The reader stops after an error; report it as one failed frame.
                        failed = true;
                        Some(FrameItem {
                            index: next_index,
                            time_s: next_index as f64 / fps,
                            image: Err(e.to_string()),
                        })
                    }
                }
            });
            (Some(n), Box::new(it))
        }
    };

    let mut annotate = open_annotate(args, camera.width, camera.height, sink_fps)?;

    let out_err = |what: &str| {
        format!(
            "--out {}: cannot {what} the output file",
            args.out.display()
        )
    };
    // The rows go to OUT.partial, renamed to OUT when the run completes: a
    // run cut short leaves the .partial file and no OUT, never an OUT that
    // looks whole (nor one left from an earlier run). An OUT that exists but
    // is not a file (a pipe, /dev/stdout) is written directly.
    let direct = args.out.exists() && !args.out.is_file();
    let partial = if direct {
        args.out.clone()
    } else {
        partial_path(&args.out)
    };
    if args.out.is_file() {
        std::fs::remove_file(&args.out).with_context(|| out_err("replace"))?;
    }
    let mut writer = ResultWriter::create(&partial).with_context(|| out_err("create"))?;
    let mut jsonl = args.jsonl.as_deref().map(JsonLines::create).transpose()?;
    let mut log = args.log.as_deref().map(NotesLog::create).transpose()?;
    let pb = crate::progress::bar(total.unwrap_or(0), args.quiet);
    pb.set_message("STANDBY");
    crate::progress::frames_started(&pb);

    let t_loop = Instant::now();
    let mut ms = Vec::new();
    let mut frames_with_runway = 0u64;
    let mut last_decision = Decision::Standby;
    let mut n = 0u64;
    for item in frames {
        let sample = match &tel_sorted {
            Some(t) => {
                // Image scenarios: telemetry row of this frame; video: by time.
                let by_frame = if is_video {
                    None
                } else {
                    telemetry
                        .as_ref()
                        .and_then(|all| row_of_frame(all, item.index))
                };
                by_frame
                    .or_else(|| sample_at(t, item.time_s))
                    .map(TelemetrySample::from)
            }
            None => None,
        };
        let (image, err) = match item.image {
            Ok(im) => (Some(im), None),
            Err(e) => (None, Some(e)),
        };
        if let Some(e) = &err {
            pb.suspend(|| eprintln!("warning: frame {}: {e}; skipped", item.index));
        }
        let rec = monitor.step(FrameInput {
            index: item.index,
            time_s: item.time_s,
            image: image.as_ref(),
            telemetry: sample,
        });
        log::debug!(
            "frame {}: {} {:?} counter {}{}",
            rec.frame,
            decision_name(rec.decision),
            rec.source,
            rec.counter,
            rec.note
                .as_deref()
                .map(|n| format!(": {n}"))
                .unwrap_or_default()
        );
        let mut row = rec.to_result_row();
        if !clocked {
            // Independent stills: the monitor's nominal frame / 30 s is no time.
            row.time_s = None;
        }
        writer.write(&row).with_context(|| out_err("write"))?;
        if let Some(j) = jsonl.as_mut() {
            j.write(&row, rec.note.as_deref())?;
        }
        if let Some(log) = log.as_mut() {
            log.write_row(&log_row(&rec))?;
        }
        if let Some(w) = web {
            w.publish(&rec, image.as_ref());
        }
        ms.push(rec.ms);
        if rec.detected {
            frames_with_runway += 1;
        }
        if let (Some(sink), Some(mut im)) = (annotate.as_mut(), image) {
            draw_overlay(&mut im, &overlay_for(&rec));
            sink.write(rec.frame, &im, rec.time_s)?;
        }
        if rec.decision != last_decision {
            pb.set_message(format!("{:?}", rec.decision).to_uppercase());
        }
        last_decision = rec.decision;
        n += 1;
        pb.inc(1);
    }
    pb.finish_and_clear();
    drop(log);
    let wall = t_loop.elapsed().as_secs_f64();
    let annotated = annotate.map(finish_annotate).transpose()?;
    if n == 0 {
        bail!("no frames");
    }
    drop(writer);
    if !direct {
        std::fs::rename(&partial, &args.out).with_context(|| out_err("finish"))?;
    }
    if let Some(j) = jsonl {
        j.finish()?;
    }
    let stats = monitor.stats().clone();
    let (mean, p95) = mean_p95(&ms);
    Ok(RunSummary {
        frames: n,
        stills,
        active_frames: stats.active_frames,
        detect_runs: stats.detect_runs,
        detections: stats.detections,
        keyframe_detections: stats.keyframe_detections,
        pooled_detections: stats.pooled_detections,
        frames_with_runway,
        decode_failures: stats.decode_failures,
        final_decision: decision_name(last_decision).to_string(),
        ms_mean: mean,
        ms_p95: p95,
        monitor_fps: if mean > 0.0 { 1e3 / mean } else { 0.0 },
        wall_fps: n as f64 / wall.max(1e-9),
        library_ms,
        results: args.out.clone(),
        annotated,
    })
}

/// Refuses `--out`, `--jsonl`, `--log`, `--annotate` or `--summary-json` when it is an
/// input of the run (or the same file as another output).
fn check_run_outputs(args: &Args, inputs: &Inputs) -> anyhow::Result<()> {
    let mut files = inputs.files.clone();
    files.extend(
        args.telemetry
            .iter()
            .map(|p| (p.clone(), "--telemetry".to_string())),
    );
    files.extend(
        args.paths
            .config
            .iter()
            .map(|p| (p.clone(), "--config".to_string())),
    );
    let mut outputs: Vec<(&str, &Path)> = vec![("--out", &args.out)];
    outputs.extend(
        args.jsonl
            .as_deref()
            .filter(|p| !is_stdout(p))
            .map(|p| ("--jsonl", p)),
    );
    outputs.extend(args.log.as_deref().map(|p| ("--log", p)));
    let target = annotate_target_of(args)?;
    if !matches!(target, Some(AnnotateTarget::Rtp(_))) {
        outputs.extend(args.annotate.as_deref().map(|p| ("--annotate", p)));
        if args.annotate_sdp.is_some() {
            bail!("--annotate-sdp goes with --annotate rtp://HOST:PORT");
        }
    }
    outputs.extend(args.annotate_sdp.as_deref().map(|p| ("--annotate-sdp", p)));
    outputs.extend(
        args.paths
            .summary_json
            .as_deref()
            .map(|p| ("--summary-json", p)),
    );
    check_outputs(&outputs, &files)?;
    match (args.annotate.as_deref(), target) {
        (Some(d), Some(AnnotateTarget::Dir)) => check_annotate_dir(d, &files),
        _ => Ok(()),
    }
}

/// The frame rate of telemetry rows sorted by time: one over the median
/// positive interval, `None` with fewer than two distinct times.
fn rows_fps(rows: &[glidepath_io::TelemetryRow]) -> Option<f64> {
    let mut dt: Vec<f64> = rows
        .windows(2)
        .map(|w| w[1].time_s - w[0].time_s)
        .filter(|d| d.is_finite() && *d > 0.0)
        .collect();
    if dt.is_empty() {
        return None;
    }
    dt.sort_by(f64::total_cmp);
    let fps = 1.0 / dt[dt.len() / 2];
    plausible_fps(fps)
}

/// `fps` if it is a rate a video writer takes (above 0, at most 1000).
fn plausible_fps(fps: f64) -> Option<f64> {
    (fps.is_finite() && fps > 0.0 && fps <= 1000.0).then_some(fps)
}

/// The `--annotate` output: an MP4 file, a PNG directory or an RTP stream.
fn open_annotate(
    args: &Args,
    width: u32,
    height: u32,
    fps: f64,
) -> anyhow::Result<Option<AnnotateSink>> {
    let Some(p) = &args.annotate else {
        return Ok(None);
    };
    let sink = match annotate_target(p)? {
        AnnotateTarget::Rtp(url) => {
            AnnotateSink::rtp(&url, width, height, fps, args.annotate_sdp.as_deref())
                .with_context(|| format!("--annotate {url}: cannot start the stream"))?
        }
        _ => AnnotateSink::create(p, width, height, fps)
            .with_context(|| format!("--annotate {}: cannot create the output", p.display()))?,
    };
    Ok(Some(sink))
}

/// Finishes the `--annotate` output; an RTP stream whose packets the network
/// refused gets a warning (a receiver may come and go: not an error).
fn finish_annotate(sink: AnnotateSink) -> anyhow::Result<PathBuf> {
    if let Some((st, Some(e))) = sink.rtp_stats() {
        eprintln!(
            "warning: --annotate: {} of {} RTP packets could not be sent (last error: {e})",
            st.send_errors,
            st.send_errors + st.packets
        );
    }
    Ok(sink.finish()?)
}

/// What `--annotate` names, if given.
fn annotate_target_of(args: &Args) -> anyhow::Result<Option<AnnotateTarget>> {
    args.annotate.as_deref().map(annotate_target).transpose()
}

/// The `--log` row of a record.
fn log_row(rec: &FrameRecord) -> [String; 6] {
    let opt = |v: Option<usize>| v.map(|v| v.to_string()).unwrap_or_default();
    [
        rec.frame.to_string(),
        format!("{:?}", rec.source).to_lowercase(),
        decision_name(rec.decision).to_string(),
        opt(rec.reference),
        opt(rec.inliers),
        rec.note.clone().unwrap_or_default(),
    ]
}

/// Mean and 95th percentile (nearest rank).
pub fn mean_p95(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (0.0, 0.0);
    }
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let k = ((0.95 * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    (mean, s[k])
}

/// `LAND`, `ABORT` or `STANDBY`.
pub fn decision_name(d: Decision) -> &'static str {
    match d {
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
        Decision::Standby => "STANDBY",
    }
}

/// The overlay of a frame record.
pub fn overlay_for(rec: &FrameRecord) -> Overlay {
    let mut text = Vec::new();
    if let (Some(r), Some(i)) = (rec.reference, rec.inliers) {
        text.push(format!("REF {r} INLIERS {i}"));
    }
    if rec.gate_passed {
        text.push("GATE PASSED: DECISION FROZEN".into());
    }
    if let Some(n) = &rec.note {
        text.push(n.clone());
    }
    Overlay {
        corners: rec.corners,
        bbox: rec.bbox,
        static_point: Some(rec.static_point),
        flight_path_point: rec.flight_path_point,
        source: rec.source,
        counter: rec.counter,
        decision: rec.decision,
        distance_m: (rec.distance_m >= 0.0).then_some(rec.distance_m),
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(t: f64) -> TelemetryRow {
        TelemetryRow {
            frame: 0,
            time_s: t,
            lat_deg: 0.0,
            lon_deg: 0.0,
            alt_m: 0.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            heading_deg: 0.0,
            ground_speed_mps: 0.0,
            track_deg: 0.0,
            landing_active: true,
        }
    }

    #[test]
    fn alignment_takes_the_sample_at_or_before() {
        let t = vec![row(0.0), row(0.1), row(0.2)];
        assert!(sample_at(&t, -0.01).is_none());
        assert_eq!(sample_at(&t, 0.0).unwrap().time_s, 0.0);
        assert_eq!(sample_at(&t, 0.15).unwrap().time_s, 0.1);
        assert_eq!(sample_at(&t, 0.1999).unwrap().time_s, 0.2);
        assert_eq!(sample_at(&t, 9.0).unwrap().time_s, 0.2);
    }

    #[test]
    fn percentile() {
        let v: Vec<f64> = (1..=100).map(|x| x as f64).collect();
        let (m, p) = mean_p95(&v);
        assert_eq!(m, 50.5);
        assert_eq!(p, 95.0);
    }

    #[test]
    fn the_rows_rate_is_their_median_interval() {
        let rows: Vec<TelemetryRow> = [0.0, 0.2, 0.4, 0.4, 0.6, 1.6, 1.8].map(row).to_vec();
        // Intervals 0.2 (four), 1.0 (one); the repeated time is skipped.
        let f = rows_fps(&rows).unwrap();
        assert!((f - 5.0).abs() < 1e-9, "{f}");
        assert_eq!(rows_fps(&[row(1.0)]), None);
        assert_eq!(rows_fps(&[row(1.0), row(1.0)]), None);
        // Faster than any video writer takes: no rate.
        assert_eq!(rows_fps(&[row(0.0), row(1e-4)]), None);
    }
}
