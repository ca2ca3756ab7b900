//! Python objects to the workspace's types and back. Every refusal names the
//! argument and, for dicts, the key.

use glidepath_io::{
    Camera, Decision, PoseEstimate, ResultRow, Source, TelemetryRow, TELEMETRY_COLUMNS,
};
use glidepath_monitor::{FrameRecord, TelemetrySample};
use image::RgbImage;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// The Python type name of `v`, for messages.
pub fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".to_string())
}

/// The frame as an image of the camera's size: a numpy uint8 array of shape
/// (height, width, 3), RGB, in any memory layout.
pub fn frame_image(frame: &Bound<'_, PyAny>, camera: &Camera) -> PyResult<RgbImage> {
    let not_array = || {
        PyTypeError::new_err(format!(
            "frame: expected a numpy uint8 array of shape (height, width, 3) or None, got {}",
            type_name(frame)
        ))
    };
    let dtype = frame.getattr("dtype").map_err(|_| not_array())?;
    let code: String = dtype
        .getattr("str")
        .and_then(|s| s.extract())
        .map_err(|_| not_array())?;
    if code != "|u1" {
        return Err(PyTypeError::new_err(format!(
            "frame: expected dtype uint8, got {}",
            dtype.str().map(|s| s.to_string()).unwrap_or(code)
        )));
    }
    let shape: Vec<usize> = frame
        .getattr("shape")
        .and_then(|s| s.extract())
        .map_err(|_| not_array())?;
    let (w, h) = (camera.width as usize, camera.height as usize);
    if shape.len() != 3 || shape[2] != 3 {
        return Err(PyValueError::new_err(format!(
            "frame: expected shape (height, width, 3), RGB, got {shape:?}"
        )));
    }
    if (shape[0], shape[1]) != (h, w) {
        return Err(PyValueError::new_err(format!(
            "frame: the image is {}x{} but the camera is {w}x{h}",
            shape[1], shape[0]
        )));
    }
    // tobytes() gives C order whatever the layout (a slice, a transposed view).
    let bytes = frame.call_method0("tobytes").map_err(|_| not_array())?;
    let bytes = bytes.cast::<PyBytes>().map_err(|_| not_array())?;
    let raw = bytes.as_bytes().to_vec();
    if raw.len() != w * h * 3 {
        return Err(PyValueError::new_err(format!(
            "frame: tobytes() gave {} bytes, expected {} for {w}x{h}x3",
            raw.len(),
            w * h * 3
        )));
    }
    RgbImage::from_raw(camera.width, camera.height, raw)
        .ok_or_else(|| PyValueError::new_err("frame: the pixels do not fill the image"))
}

/// A telemetry dict, read; the sample's time is the dict's `time_s` when it
/// has one, else the frame's.
#[derive(Debug, Clone, Copy)]
pub struct DictTelemetry {
    /// `time_s` from the dict, if given.
    pub time_from_dict: Option<f64>,
    lat_deg: f64,
    lon_deg: f64,
    alt_m: f64,
    roll_deg: f64,
    pitch_deg: f64,
    heading_deg: f64,
    ground_speed_mps: Option<f64>,
    track_deg: Option<f64>,
    landing_active: bool,
}

impl DictTelemetry {
    /// The monitor's sample, timed `frame_time_s` unless the dict gave a time.
    pub fn sample(&self, frame_time_s: f64) -> TelemetrySample {
        TelemetrySample {
            time_s: self.time_from_dict.unwrap_or(frame_time_s),
            lat_deg: self.lat_deg,
            lon_deg: self.lon_deg,
            alt_m: self.alt_m,
            roll_deg: self.roll_deg,
            pitch_deg: self.pitch_deg,
            heading_deg: self.heading_deg,
            ground_speed_mps: self.ground_speed_mps,
            track_deg: self.track_deg,
            landing_active: self.landing_active,
        }
    }
}

/// A number that is not a bool (Python's bool is an int).
fn number(what: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    if v.is_instance_of::<PyBool>() || v.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{what}: expected a number, got {}",
            type_name(v)
        )));
    }
    v.extract::<f64>().map_err(|_| {
        PyTypeError::new_err(format!("{what}: expected a number, got {}", type_name(v)))
    })
}

/// `landing_active`: a bool, or 0 / 1 as telemetry.csv writes it.
fn flag(what: &str, v: &Bound<'_, PyAny>) -> PyResult<bool> {
    if let Ok(b) = v.extract::<bool>() {
        return Ok(b);
    }
    match v.extract::<i64>() {
        Ok(0) => Ok(false),
        Ok(1) => Ok(true),
        _ => Err(PyTypeError::new_err(format!(
            "{what}: expected True, False, 0 or 1, got {}",
            v.repr()
                .map(|r| r.to_string())
                .unwrap_or_else(|_| type_name(v))
        ))),
    }
}

/// The telemetry dict of `Monitor.step`.
pub fn telemetry_sample(t: &Bound<'_, PyAny>) -> PyResult<DictTelemetry> {
    let d = t.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "telemetry: expected a dict or None, got {}",
            type_name(t)
        ))
    })?;
    for key in d.keys() {
        let name: String = key.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "telemetry: keys are strings, got {}",
                type_name(&key)
            ))
        })?;
        if !TELEMETRY_COLUMNS.contains(&name.as_str()) {
            return Err(PyValueError::new_err(format!(
                "telemetry: unknown key '{name}' (known: {})",
                TELEMETRY_COLUMNS.join(", ")
            )));
        }
    }
    let get = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        Ok(d.get_item(key)?.filter(|v| !v.is_none()))
    };
    let required = |key: &str| -> PyResult<f64> {
        match get(key)? {
            Some(v) => number(&format!("telemetry['{key}']"), &v),
            None => Err(PyValueError::new_err(format!(
                "telemetry: missing key '{key}'"
            ))),
        }
    };
    // Unknown ground speed or track: absent, None or NaN (as an empty CSV cell).
    let optional = |key: &str| -> PyResult<Option<f64>> {
        match get(key)? {
            Some(v) => {
                Ok(Some(number(&format!("telemetry['{key}']"), &v)?).filter(|x| x.is_finite()))
            }
            None => Ok(None),
        }
    };
    let landing_active = match get("landing_active")? {
        Some(v) => flag("telemetry['landing_active']", &v)?,
        None => {
            return Err(PyValueError::new_err(
                "telemetry: missing key 'landing_active'",
            ))
        }
    };
    let time_from_dict = match get("time_s")? {
        Some(v) => Some(number("telemetry['time_s']", &v)?),
        None => None,
    };
    Ok(DictTelemetry {
        time_from_dict,
        lat_deg: required("lat_deg")?,
        lon_deg: required("lon_deg")?,
        alt_m: required("alt_m")?,
        roll_deg: required("roll_deg")?,
        pitch_deg: required("pitch_deg")?,
        heading_deg: required("heading_deg")?,
        ground_speed_mps: optional("ground_speed_mps")?,
        track_deg: optional("track_deg")?,
        landing_active,
    })
}

/// A telemetry.csv row as the dict `Monitor.step` takes.
pub fn telemetry_dict<'py>(py: Python<'py>, r: &TelemetryRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("frame", r.frame)?;
    d.set_item("time_s", r.time_s)?;
    d.set_item("lat_deg", r.lat_deg)?;
    d.set_item("lon_deg", r.lon_deg)?;
    d.set_item("alt_m", r.alt_m)?;
    d.set_item("roll_deg", r.roll_deg)?;
    d.set_item("pitch_deg", r.pitch_deg)?;
    d.set_item("heading_deg", r.heading_deg)?;
    d.set_item(
        "ground_speed_mps",
        Some(r.ground_speed_mps).filter(|v| v.is_finite()),
    )?;
    d.set_item("track_deg", Some(r.track_deg).filter(|v| v.is_finite()))?;
    d.set_item("landing_active", r.landing_active)?;
    Ok(d)
}

/// `decision` as its name: `LAND`, `ABORT` or `STANDBY`.
fn decision_name(d: Decision) -> &'static str {
    match d {
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
        Decision::Standby => "STANDBY",
    }
}

/// `source` as its name: `detect`, `track` or `none`.
fn source_name(s: Source) -> &'static str {
    match s {
        Source::Detect => "detect",
        Source::Track => "track",
        Source::None => "none",
    }
}

fn point(p: [f64; 2]) -> (f64, f64) {
    (p[0], p[1])
}

fn pose_dict<'py>(py: Python<'py>, p: &PoseEstimate) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("along_m", p.along_m)?;
    d.set_item("lateral_m", p.lateral_m)?;
    d.set_item("height_m", p.height_m)?;
    d.set_item("glide_deviation_deg", p.glide_deviation_deg)?;
    Ok(d)
}

/// The record as a dict: `FrameRecord`'s fields by name, a missing value as
/// None (the record's -1 distance too), boxes and points as tuples.
pub fn record_dict<'py>(py: Python<'py>, r: &FrameRecord) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("frame", r.frame)?;
    d.set_item("time_s", r.time_s)?;
    d.set_item("decision", decision_name(r.decision))?;
    d.set_item("active", r.active)?;
    d.set_item("detected", r.detected)?;
    d.set_item("bbox", r.bbox.map(|b| (b[0], b[1], b[2], b[3])))?;
    d.set_item(
        "corners",
        r.corners
            .map(|c| (point(c[0]), point(c[1]), point(c[2]), point(c[3]))),
    )?;
    d.set_item("source", source_name(r.source))?;
    d.set_item("counter", r.counter)?;
    d.set_item("gate_passed", r.gate_passed)?;
    d.set_item("reference", r.reference)?;
    d.set_item("inliers", r.inliers)?;
    d.set_item("matches", r.matches)?;
    d.set_item("confidence", r.confidence)?;
    d.set_item("distance_m", (r.distance_m >= 0.0).then_some(r.distance_m))?;
    d.set_item("height_m", r.height_m)?;
    d.set_item("static_point", point(r.static_point))?;
    d.set_item("flight_path_point", r.flight_path_point.map(point))?;
    let pose = match &r.pose {
        Some(p) => Some(pose_dict(py, p)?),
        None => None,
    };
    d.set_item("pose", pose)?;
    d.set_item("note", r.note.as_deref())?;
    d.set_item("ms", r.ms)?;
    Ok(d)
}

/// `N` numbers from a sequence, for a box or a point.
fn numbers<const N: usize>(what: &str, v: &Bound<'_, PyAny>) -> PyResult<[f64; N]> {
    let bad = || PyTypeError::new_err(format!("{what}: expected {N} numbers or None"));
    let items: Vec<Bound<'_, PyAny>> = if let Ok(t) = v.cast::<PyTuple>() {
        t.iter().collect()
    } else if let Ok(l) = v.cast::<PyList>() {
        l.iter().collect()
    } else {
        return Err(bad());
    };
    if items.len() != N {
        return Err(bad());
    }
    let mut out = [0.0; N];
    for (o, item) in out.iter_mut().zip(&items) {
        *o = number(what, item)?;
    }
    Ok(out)
}

/// A `results.csv` row from a `Monitor.step` record (its other keys are ignored).
pub fn result_row(i: usize, rec: &Bound<'_, PyAny>) -> PyResult<ResultRow> {
    let d = rec.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "results[{i}]: expected a dict from Monitor.step, got {}",
            type_name(rec)
        ))
    })?;
    let what = |key: &str| format!("results[{i}]['{key}']");
    let get = |key: &str| -> PyResult<Bound<'_, PyAny>> {
        d.get_item(key)?
            .ok_or_else(|| PyValueError::new_err(format!("results[{i}]: missing key '{key}'")))
    };
    let opt = |key: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        Ok(d.get_item(key)?.filter(|v| !v.is_none()))
    };
    let count = |key: &str| -> PyResult<Option<usize>> {
        opt(key)?
            .map(|v| {
                v.extract::<usize>().map_err(|_| {
                    PyTypeError::new_err(format!("{}: expected a count or None", what(key)))
                })
            })
            .transpose()
    };
    let frame: u64 = get("frame")?
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("{}: expected a frame number", what("frame"))))?;
    let detected: bool = get("detected")?.extract().map_err(|_| {
        PyTypeError::new_err(format!("{}: expected True or False", what("detected")))
    })?;
    let decision = match get("decision")?.extract::<String>().as_deref() {
        Ok("LAND") => Decision::Land,
        Ok("ABORT") => Decision::Abort,
        Ok("STANDBY") => Decision::Standby,
        _ => {
            return Err(PyValueError::new_err(format!(
                "{}: expected 'LAND', 'ABORT' or 'STANDBY'",
                what("decision")
            )))
        }
    };
    let source = match opt("source")?.map(|v| v.extract::<String>()).transpose() {
        Ok(None) => Source::None,
        Ok(Some(s)) if s == "none" => Source::None,
        Ok(Some(s)) if s == "detect" => Source::Detect,
        Ok(Some(s)) if s == "track" => Source::Track,
        _ => {
            return Err(PyValueError::new_err(format!(
                "{}: expected 'detect', 'track' or 'none'",
                what("source")
            )))
        }
    };
    let bbox = opt("bbox")?
        .map(|v| numbers::<4>(&what("bbox"), &v))
        .transpose()?;
    let corners = match opt("corners")? {
        None => None,
        Some(v) => {
            let pts = numbers_of_points(&what("corners"), &v)?;
            Some(pts)
        }
    };
    let pose = match opt("pose")? {
        None => None,
        Some(v) => {
            let p = v.cast::<PyDict>().map_err(|_| {
                PyTypeError::new_err(format!("{}: expected a dict or None", what("pose")))
            })?;
            let field = |key: &str| -> PyResult<f64> {
                let name = format!("{}['{key}']", what("pose"));
                match p.get_item(key)? {
                    Some(x) => number(&name, &x),
                    None => Err(PyValueError::new_err(format!("{name}: missing"))),
                }
            };
            Some(PoseEstimate {
                along_m: field("along_m")?,
                lateral_m: field("lateral_m")?,
                height_m: field("height_m")?,
                glide_deviation_deg: field("glide_deviation_deg")?,
            })
        }
    };
    let ms = match opt("ms")? {
        Some(v) => number(&what("ms"), &v)?,
        None => 0.0,
    };
    let counter = match opt("counter")? {
        Some(v) => v.extract::<i64>().map_err(|_| {
            PyTypeError::new_err(format!("{}: expected an integer", what("counter")))
        })?,
        None => 0,
    };
    Ok(ResultRow {
        frame,
        detected,
        bbox,
        source,
        ms,
        counter,
        decision,
        corners,
        reference: count("reference")?,
        inliers: count("inliers")?,
        pose,
        time_s: match opt("time_s")? {
            Some(v) => Some(number(&what("time_s"), &v)?),
            None => None,
        },
    })
}

/// Four (x, y) points.
fn numbers_of_points(what: &str, v: &Bound<'_, PyAny>) -> PyResult<[[f64; 2]; 4]> {
    let bad = || PyTypeError::new_err(format!("{what}: expected four (x, y) points or None"));
    let items: Vec<Bound<'_, PyAny>> = if let Ok(t) = v.cast::<PyTuple>() {
        t.iter().collect()
    } else if let Ok(l) = v.cast::<PyList>() {
        l.iter().collect()
    } else {
        return Err(bad());
    };
    if items.len() != 4 {
        return Err(bad());
    }
    let mut out = [[0.0; 2]; 4];
    for (o, item) in out.iter_mut().zip(&items) {
        *o = numbers::<2>(what, item)?;
    }
    Ok(out)
}

/// A Python value as TOML; `path` names it in messages.
fn toml_value(path: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            PyValueError::new_err(format!("config['{path}']: the integer is out of range"))
        });
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract::<f64>()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(toml_table(Some(path), d)?));
    }
    let items: Option<Vec<Bound<'_, PyAny>>> = if let Ok(t) = v.cast::<PyTuple>() {
        Some(t.iter().collect())
    } else if let Ok(l) = v.cast::<PyList>() {
        Some(l.iter().collect())
    } else {
        None
    };
    match items {
        Some(items) => items
            .iter()
            .enumerate()
            .map(|(i, x)| toml_value(&format!("{path}[{i}]"), x))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array),
        None => Err(PyTypeError::new_err(format!(
            "config['{path}']: expected a bool, number, string, list or dict, got {}",
            type_name(v)
        ))),
    }
}

fn toml_table(prefix: Option<&str>, d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "config: keys are strings, got {} in {}",
                type_name(&k),
                prefix.unwrap_or("the top level")
            ))
        })?;
        let path = match prefix {
            Some(p) => format!("{p}.{key}"),
            None => key.clone(),
        };
        if v.is_none() {
            return Err(PyValueError::new_err(format!(
                "config['{path}']: None has no TOML form; leave the key out for its default"
            )));
        }
        table.insert(key, toml_value(&path, &v)?);
    }
    Ok(table)
}

/// A config dict (the TOML file's tables as nested dicts) as TOML text.
pub fn config_toml(d: &Bound<'_, PyDict>) -> PyResult<String> {
    let table = toml_table(None, d)?;
    toml::to_string(&table)
        .map_err(|e| PyValueError::new_err(format!("config: cannot be written as TOML: {e}")))
}
