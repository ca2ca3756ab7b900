//! The scenario-path flags that `glidepath run` and `glidepath live` share,
//! and how they turn into the monitor's inputs.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use glidepath_io::{
    read_camera, read_references_with, read_runway, Camera, FrameSource, ImageLimits, References,
    Runway, Scenario, TelemetryRow,
};
use glidepath_monitor::Config;

/// Where the camera, references, runway and frames come from, and the monitor settings.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ScenarioArgs {
    /// Scenario directory (FORMATS.md): camera.json, refs/, runway.json, telemetry.csv, frames.
    #[arg(value_name = "SCENARIO")]
    pub scenario: Option<PathBuf>,
    /// The scenario directory as a flag (the same as the positional SCENARIO).
    #[arg(long = "scenario", value_name = "DIR", conflicts_with = "scenario")]
    pub scenario_flag: Option<PathBuf>,
    /// camera.json (instead of a scenario).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// refs/ directory (instead of a scenario).
    #[arg(long)]
    pub refs: Option<PathBuf>,
    /// runway.json (instead of a scenario; optional).
    #[arg(long)]
    pub runway: Option<PathBuf>,
    /// An MP4 flight as the frames (replaces a scenario's frames).
    #[arg(long)]
    pub video: Option<PathBuf>,
    /// glidepath.toml with monitor settings (unknown keys are an error).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// SIFT worker threads (overrides the config's threads; 1 = one core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also write the run summary as JSON here.
    #[arg(long)]
    pub summary_json: Option<PathBuf>,
}

/// The monitor's inputs, from a scenario or from the separate paths.
#[derive(Debug, Clone)]
pub struct Inputs {
    /// The camera.
    pub camera: Camera,
    /// Where camera.json is (for messages).
    pub camera_path: PathBuf,
    /// The runway, if known.
    pub runway: Option<Runway>,
    /// The references' directory.
    pub refs_dir: PathBuf,
    /// The references.
    pub references: References,
    /// The scenario's telemetry.csv, if any.
    pub telemetry: Option<Vec<TelemetryRow>>,
    /// The frames: `--video`, or the scenario's; None without either.
    pub frames: Option<FrameSource>,
    /// Every file the run reads, each with what it is (for refusing an
    /// output path that is one of them).
    pub files: Vec<(PathBuf, String)>,
}

/// The files of `refs` in `refs_dir`, with references.json.
fn reference_files(refs_dir: &Path, refs: &References) -> Vec<(PathBuf, String)> {
    let mut out = vec![(
        refs_dir.join("references.json"),
        "the references' references.json".to_string(),
    )];
    for (i, r) in refs.references.iter().enumerate() {
        out.push((refs_dir.join(&r.file), format!("reference {i}")));
    }
    out
}

/// The files a scenario directory holds (`truth.csv` too: it is the scenario's).
fn scenario_files(dir: &Path, frames: &FrameSource) -> Vec<(PathBuf, String)> {
    let mut out: Vec<(PathBuf, String)> = [
        "camera.json",
        "runway.json",
        "telemetry.csv",
        "scenario.json",
        "truth.csv",
    ]
    .iter()
    .map(|f| (dir.join(f), format!("the scenario's {f}")))
    .collect();
    out.extend(frame_files(frames));
    out
}

fn frame_files(frames: &FrameSource) -> Vec<(PathBuf, String)> {
    match frames {
        FrameSource::Images(paths) => paths
            .iter()
            .enumerate()
            .map(|(i, p)| (p.clone(), format!("frame {i}")))
            .collect(),
        FrameSource::Video(v) => vec![(v.clone(), "the video".to_string())],
    }
}

impl ScenarioArgs {
    /// A scenario directory given as SCENARIO or `--scenario`.
    pub fn scenario_dir(&self) -> Option<&Path> {
        self.scenario.as_deref().or(self.scenario_flag.as_deref())
    }

    /// Reads the camera, references, runway, telemetry and frames; images
    /// over `limits` are errors.
    pub fn resolve(&self, limits: &ImageLimits) -> anyhow::Result<Inputs> {
        let video = self.video.clone().map(FrameSource::Video);
        match self.scenario_dir() {
            Some(dir) => {
                for (flag, given) in [
                    ("--camera", self.camera.is_some()),
                    ("--refs", self.refs.is_some()),
                    ("--runway", self.runway.is_some()),
                ] {
                    if given {
                        bail!(
                            "{flag} is read from the scenario {}: give one or the other",
                            dir.display()
                        );
                    }
                }
                let sc = Scenario::open_with(dir, limits)
                    .with_context(|| format!("opening scenario {}", dir.display()))?;
                let refs_dir = sc.refs_dir();
                let mut files = scenario_files(dir, &sc.frames);
                files.extend(reference_files(&refs_dir, &sc.references));
                files.extend(video.iter().flat_map(frame_files));
                Ok(Inputs {
                    files,
                    camera: sc.camera,
                    camera_path: dir.join("camera.json"),
                    runway: sc.runway,
                    refs_dir,
                    references: sc.references,
                    telemetry: sc.telemetry,
                    frames: Some(video.unwrap_or(sc.frames)),
                })
            }
            None => {
                let (Some(camera_path), Some(refs_dir)) = (&self.camera, &self.refs) else {
                    bail!("give a scenario directory, or --camera camera.json and --refs DIR");
                };
                let references = read_references_with(refs_dir, limits)?;
                let mut files = reference_files(refs_dir, &references);
                files.push((camera_path.clone(), "--camera".to_string()));
                files.extend(
                    self.runway
                        .iter()
                        .map(|p| (p.clone(), "--runway".to_string())),
                );
                files.extend(video.iter().flat_map(frame_files));
                Ok(Inputs {
                    camera: read_camera(camera_path)?,
                    camera_path: camera_path.clone(),
                    runway: self.runway.as_deref().map(read_runway).transpose()?,
                    refs_dir: refs_dir.clone(),
                    references,
                    telemetry: None,
                    frames: video,
                    files,
                })
            }
        }
    }

    /// The monitor settings: `--config` (or the defaults) and `--threads`, checked.
    /// `adjust` applies a command's own overrides before the check.
    pub fn load_config(&self, adjust: impl FnOnce(&mut Config)) -> anyhow::Result<Config> {
        let mut cfg = match &self.config {
            Some(p) => Config::from_toml_file(p)?,
            None => Config::default(),
        };
        adjust(&mut cfg);
        if let Some(n) = self.threads {
            if n == 0 {
                bail!("--threads must be at least 1");
            }
            cfg.threads = n;
        }
        cfg.validate()
            .map_err(|m| anyhow::anyhow!("configuration: {m}"))?;
        Ok(cfg)
    }
}
