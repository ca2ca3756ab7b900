//! `glidepath._glidepath`: the Rust side of the Python package `glidepath`.
//!
//! This layer only converts types. Paths, numpy frames and dicts become the
//! workspace's own types; [`Monitor::step`]'s [`FrameRecord`] and the eval
//! crate's report become dicts; Rust errors become `glidepath.GlidepathError`
//! with the same messages. No detection, tracking or decision logic lives
//! here: every answer is the monitor's, as `glidepath run` gives it.

mod convert;

use std::path::{Path, PathBuf};

use glidepath_io::{read_camera, read_references_with, read_runway, read_truth, Camera};
use glidepath_monitor::{Config, FrameInput, Monitor, ReferenceLibrary};
use glidepath_sim::{render_references, render_scenario_in, Profile, SimConfig, Textures, Weather};
use pyo3::exceptions::{PyException, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyByteArray, PyDict, PyList};

use convert::{config_toml, frame_image, record_dict, result_row, telemetry_sample, type_name};

pyo3::create_exception!(
    glidepath,
    GlidepathError,
    PyException,
    "An error from glidepath's Rust crates (a file that is missing or invalid, a bad \
     configuration, unusable references); the message is the crate's own."
);

/// The message of `e` followed by its causes, as the command line prints them.
fn message(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        let more = s.to_string();
        if !text.contains(&more) {
            text.push_str(": ");
            text.push_str(&more);
        }
        source = s.source();
    }
    text
}

/// A Rust error as a `GlidepathError`.
fn err(e: impl std::error::Error) -> PyErr {
    GlidepathError::new_err(message(&e))
}

/// The monitor for one flight: `Monitor(camera, refs, runway=None, config=None, *, fps=30.0)`.
#[pyclass(name = "Monitor", module = "glidepath", unsendable)]
struct PyMonitor {
    inner: Monitor,
    camera: Camera,
    next_index: u64,
    fps: f64,
}

/// Reads the configuration: `None` (the defaults), a dict of the TOML file's
/// tables, or the path of a TOML file.
fn load_config(config: Option<&Bound<'_, PyAny>>) -> PyResult<Config> {
    let cfg = match config {
        None => Config::default(),
        Some(c) if c.is_none() => Config::default(),
        Some(c) => match c.cast::<PyDict>() {
            Ok(d) => Config::from_toml_str(&config_toml(d)?).map_err(|e| match e {
                // The text has no file: name the dict instead of an empty path.
                glidepath_monitor::MonitorError::Config { message, .. } => {
                    GlidepathError::new_err(format!("config (a dict): {message}"))
                }
                other => err(other),
            })?,
            Err(_) => {
                let path: PathBuf = c.extract().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "config: expected a path to a TOML file, a dict or None, got {}",
                        type_name(c)
                    ))
                })?;
                Config::from_toml_file(&path).map_err(err)?
            }
        },
    };
    // Both readers have validated it; the defaults are valid.
    Ok(cfg)
}

#[pymethods]
impl PyMonitor {
    #[new]
    #[pyo3(signature = (camera, refs, runway=None, config=None, *, fps=30.0))]
    fn new(
        py: Python<'_>,
        camera: PathBuf,
        refs: PathBuf,
        runway: Option<PathBuf>,
        config: Option<&Bound<'_, PyAny>>,
        fps: f64,
    ) -> PyResult<Self> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(PyValueError::new_err(format!(
                "fps: the frame rate must be a positive number of frames per second, got {fps}"
            )));
        }
        let mut cfg = load_config(config)?;
        // The frames of `step` are a sequence with a clock (the telemetry's
        // time_s, or the frame number over `fps`): a video unless the
        // config says run.stills = true, as `glidepath run --fps` takes them.
        cfg.run.stills = cfg.run.stills.resolve(true);
        let limits = cfg.run.image_limits();
        let cam = read_camera(&camera).map_err(err)?;
        let runway = runway
            .as_deref()
            .map(read_runway)
            .transpose()
            .map_err(err)?;
        let references = read_references_with(&refs, &limits).map_err(err)?;
        let library = ReferenceLibrary::load_with_cache(
            &refs,
            &references,
            cfg.reference_features(),
            cfg.sift.cache,
            &limits,
        )
        .map_err(err)?;
        if !library.problems.is_empty() {
            let warnings = py.import("warnings")?;
            for p in &library.problems {
                warnings.call_method1("warn", (p.as_str(),))?;
            }
        }
        let inner = Monitor::new(cfg, library, cam.clone(), runway).map_err(err)?;
        Ok(PyMonitor {
            inner,
            camera: cam,
            next_index: 0,
            fps,
        })
    }

    /// Processes the next frame and returns its record as a dict.
    #[pyo3(signature = (frame, telemetry=None, *, time_s=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
        telemetry: Option<&Bound<'py, PyAny>>,
        time_s: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let image = if frame.is_none() {
            None
        } else {
            Some(frame_image(frame, &self.camera)?)
        };
        let sample = match telemetry {
            Some(t) if !t.is_none() => Some(telemetry_sample(t)?),
            _ => None,
        };
        if let Some(t) = time_s.filter(|t| !t.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "time_s: the frame time must be a finite number of seconds, got {t}"
            )));
        }
        let index = self.next_index;
        let time_s = time_s
            .or_else(|| sample.and_then(|s| s.time_from_dict))
            .unwrap_or(index as f64 / self.fps);
        let input = FrameInput {
            index,
            time_s,
            image: image.as_ref(),
            telemetry: sample.map(|s| s.sample(time_s)),
        };
        // Other Python threads run while the monitor works on the frame.
        let monitor = &mut self.inner;
        let record = py.detach(move || monitor.step(input));
        self.next_index += 1;
        record_dict(py, &record)
    }

    /// The number of frames stepped so far (the next frame's number).
    #[getter]
    fn frames(&self) -> u64 {
        self.next_index
    }

    /// The camera's image size as `(width, height)`.
    #[getter]
    fn size(&self) -> (u32, u32) {
        (self.camera.width, self.camera.height)
    }

    fn __repr__(&self) -> String {
        format!(
            "Monitor({}x{}, {} frames stepped)",
            self.camera.width, self.camera.height, self.next_index
        )
    }
}

/// Whether `dir` holds anything.
fn non_empty_dir(dir: &Path) -> PyResult<bool> {
    match std::fs::read_dir(dir) {
        Ok(mut rd) => Ok(rd.next().is_some()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(GlidepathError::new_err(format!("{}: {e}", dir.display()))),
    }
}

/// Renders a simulated approach into the scenario directory `out`.
#[pyfunction]
#[pyo3(signature = (out, *, profile="nominal", weather="clear", seed=1, scene_seed=None,
    frames=200, fps=5.0, width=1280, height=720, hfov=56.0, runway=None, refs=false,
    png=false, textures=None))]
#[allow(clippy::too_many_arguments)]
fn sim(
    py: Python<'_>,
    out: PathBuf,
    profile: &str,
    weather: &str,
    seed: u64,
    scene_seed: Option<u64>,
    frames: usize,
    fps: f64,
    width: u32,
    height: u32,
    hfov: f64,
    runway: Option<PathBuf>,
    refs: bool,
    png: bool,
    textures: Option<String>,
) -> PyResult<PathBuf> {
    let Some(profile) = Profile::parse(profile) else {
        return Err(PyValueError::new_err(format!(
            "profile {profile}: expected nominal, crosswind, off-track, turn-onto-final or go-around"
        )));
    };
    let Some(weather) = Weather::parse(weather) else {
        return Err(PyValueError::new_err(format!(
            "weather {weather}: expected clear, haze, fog, rain, dusk or night"
        )));
    };
    if out.exists() && !out.is_dir() {
        return Err(GlidepathError::new_err(format!(
            "{}: exists and is not a directory",
            out.display()
        )));
    }
    if non_empty_dir(&out)? {
        return Err(GlidepathError::new_err(format!(
            "{}: the output directory is not empty (an earlier scenario's frames and \
             references would mix with the new ones); choose an empty or new directory",
            out.display()
        )));
    }
    let runway = runway
        .as_deref()
        .map(read_runway)
        .transpose()
        .map_err(err)?;
    let cfg = SimConfig {
        profile,
        weather,
        seed,
        scene_seed,
        frames,
        fps,
        width,
        height,
        hfov_deg: hfov,
        runway,
        refs,
        png,
        textures: match textures.as_deref() {
            None | Some("auto") => Textures::Auto,
            Some("procedural") => Textures::Procedural,
            Some(d) => Textures::Dir(PathBuf::from(d)),
        },
        ..SimConfig::default()
    };
    cfg.validate().map_err(err)?;
    py.detach(|| -> Result<(), glidepath_sim::SimError> {
        let scene = cfg.build_scene()?;
        render_scenario_in(&scene, &out, &cfg, None)?;
        if cfg.refs {
            render_references(&scene, &out.join("refs"), &cfg)?;
        }
        Ok(())
    })
    .map_err(err)?;
    Ok(out)
}

/// Reads telemetry.csv (FORMATS.md) as a list of dicts, one per row, with the
/// keys `Monitor.step` takes; an unknown ground speed or track is None.
#[pyfunction]
fn read_telemetry<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyList>> {
    let rows = glidepath_io::read_telemetry(&path).map_err(err)?;
    let list = PyList::empty(py);
    for r in &rows {
        list.append(convert::telemetry_dict(py, r)?)?;
    }
    Ok(list)
}

/// Scores results against the scenario's truth.csv, as `glidepath eval --json`
/// does for one scenario.
#[pyfunction]
#[pyo3(signature = (scenario, results=None))]
fn evaluate<'py>(
    py: Python<'py>,
    scenario: PathBuf,
    results: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let results = results.filter(|r| !r.is_none());
    let report = match results {
        None => glidepath_eval::evaluate_dir(&scenario, None).map_err(err)?,
        Some(r) => match r.extract::<PathBuf>() {
            Ok(path) => glidepath_eval::evaluate_dir(&scenario, Some(&path)).map_err(err)?,
            Err(_) => {
                let items = r.try_iter().map_err(|_| {
                    PyTypeError::new_err(format!(
                        "results: expected a path to results.csv, a list of step() records \
                         or None, got {}",
                        type_name(r)
                    ))
                })?;
                let mut rows = Vec::new();
                for (i, item) in items.enumerate() {
                    rows.push(result_row(i, &item?)?);
                }
                let truth = read_truth(&scenario.join("truth.csv")).map_err(err)?;
                let info = glidepath_io::scenario_info_for_dir(&scenario).map_err(err)?;
                let mut rep = glidepath_eval::evaluate(
                    &truth,
                    &rows,
                    &glidepath_eval::scenario_name(&scenario),
                    &info.label,
                );
                rep.weather = info.weather;
                rep
            }
        },
    };
    let json = serde_json::to_string(&report)
        .map_err(|e| GlidepathError::new_err(format!("cannot encode the report: {e}")))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// Reads an image file (PNG or JPEG) as a numpy uint8 array of shape
/// (height, width, 3), RGB, decoded as `glidepath run` decodes frames.
#[pyfunction]
fn read_frame<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let image = glidepath_io::decode_image(&path, &glidepath_io::ImageLimits::default())
        .map_err(err)?
        .into_rgb8();
    let (w, h) = image.dimensions();
    let bytes = PyByteArray::new(py, image.as_raw());
    py.import("numpy")?
        .call_method1("frombuffer", (bytes, "uint8"))?
        .call_method1("reshape", ((h as usize, w as usize, 3usize),))
}

/// The Python module `glidepath._glidepath`.
#[pymodule]
fn _glidepath(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("GlidepathError", m.py().get_type::<GlidepathError>())?;
    m.add_class::<PyMonitor>()?;
    m.add_function(wrap_pyfunction!(sim, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(read_frame, m)?)?;
    m.add_function(wrap_pyfunction!(read_telemetry, m)?)?;
    Ok(())
}
