//! `--web [ADDR]`: the operator view (crates/web) for `run`, `live` and `demo`.

use glidepath_web::{WebConfig, WebError, WebSink, DEFAULT_ADDR};

/// The operator-view flags, shared by the subcommands.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct WebArgs {
    /// Serve the operator view (live page of frames and decisions) on ADDR; `--web` alone: 127.0.0.1:8787.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_ADDR)]
    pub web: Option<String>,
    /// With --web: keep serving the final state after the run until Ctrl-C.
    #[arg(long, requires = "web")]
    pub web_hold: bool,
    /// With --web: frames encoded for the page per second at most (JPEG encoding takes CPU from the monitor).
    #[arg(long, requires = "web", default_value_t = 5.0)]
    pub web_fps: f64,
}

/// Starts the operator view if asked for, naming its address on stderr.
pub fn start(args: &WebArgs) -> anyhow::Result<Option<WebSink>> {
    let Some(addr) = &args.web else {
        return Ok(None);
    };
    if !(args.web_fps > 0.0 && args.web_fps <= 100.0) {
        anyhow::bail!("--web-fps {} out of range (0, 100]", args.web_fps);
    }
    let cfg = WebConfig {
        max_fps: args.web_fps,
        ..WebConfig::at(addr)
    };
    let sink = WebSink::start(cfg).map_err(|e| start_error(addr, e))?;
    eprintln!("operator view: {}", sink.url());
    Ok(Some(sink))
}

/// The error of `--web ADDR` that did not start, saying why: a port in use
/// or not permitted is not a badly written address.
fn start_error(addr: &str, e: WebError) -> anyhow::Error {
    use std::io::ErrorKind;
    let hint = match &e {
        WebError::Bind { error, .. } => match error.kind() {
            ErrorKind::AddrInUse => "the port is in use (another glidepath or server is listening \
                 there); stop it or choose another port, e.g. --web=127.0.0.1:8788"
                .to_string(),
            ErrorKind::PermissionDenied => "not permitted to listen there (ports below 1024 \
                 need privileges); choose a port above 1024"
                .to_string(),
            ErrorKind::AddrNotAvailable => "that address is not one of this machine's; \
                 use 127.0.0.1 or 0.0.0.0 (every interface)"
                .to_string(),
            _ => format!(
                "give an address like {DEFAULT_ADDR} (write --web=ADDR, or put --web after \
                 positional arguments)"
            ),
        },
        WebError::Runtime(_) => "the operator view could not start".to_string(),
    };
    anyhow::Error::new(e).context(format!("--web {addr}: {hint}"))
}

/// What the page names as the run's source: the video, else the scenario
/// directory, else the camera file.
pub fn source_name(paths: &crate::inputs::ScenarioArgs) -> String {
    paths
        .video
        .as_deref()
        .or(paths.scenario_dir())
        .or(paths.camera.as_deref())
        .map_or_else(|| "frames".to_string(), |p| p.display().to_string())
}

/// After the run: the page is told the run ended; with --web-hold, keep
/// serving until the process is stopped.
pub fn finish(args: &WebArgs, sink: Option<WebSink>) {
    if let Some(s) = sink {
        s.end();
        if args.web_hold {
            eprintln!(
                "operator view: run finished; still serving {} (Ctrl-C to stop)",
                s.url()
            );
            s.join();
        }
    }
}
