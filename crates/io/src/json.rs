//! The JSON files: `camera.json`, `runway.json`, `refs/references.json` and
//! `scenario.json`.
//!
//! Values are checked one by one so that a message can name the field and,
//! found by searching the text, the line it is on.

use std::path::{Component, Path, PathBuf};

use serde_json::{Map, Value};

use crate::error::{clip, IoError};
use crate::images::{decode_image, ImageLimits};
use crate::types::{Camera, GeoPoint, ReferenceEntry, References, Runway, ScenarioInfo};

/// A JSON file held as text (for line numbers) and as a value.
struct Doc {
    path: PathBuf,
    text: String,
    value: Value,
}

fn load(path: &Path) -> Result<Doc, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    let text = String::from_utf8(bytes).map_err(|_| IoError::format(path, "text is not UTF-8"))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| IoError::format(path, format!("line {}: invalid JSON: {e}", e.line())))?;
    Ok(Doc {
        path: path.to_path_buf(),
        text,
        value,
    })
}

fn line_at(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// Byte offset of `"key"` used as an object key (followed by `:`) at or after `from`.
fn find_key(text: &str, from: usize, key: &str) -> Option<usize> {
    let pat = format!("\"{key}\"");
    let mut start = from.min(text.len());
    while let Some(rel) = text.get(start..)?.find(&pat) {
        let at = start + rel;
        let after = text.get(at + pat.len()..)?.trim_start();
        if after.starts_with(':') {
            return Some(at);
        }
        start = at + pat.len();
    }
    None
}

/// Byte offsets of the elements of the array that starts at or after `from`.
fn array_items(text: &str, from: usize) -> Vec<usize> {
    let bytes = text.as_bytes();
    let mut i = from;
    while i < bytes.len() && bytes[i] != b'[' {
        i += 1;
    }
    let mut out = Vec::new();
    let mut depth = 0usize;
    let mut in_str = false;
    let mut esc = false;
    let mut expect_item = false;
    while i < bytes.len() {
        let b = bytes[i];
        if in_str {
            if esc {
                esc = false;
            } else if b == b'\\' {
                esc = true;
            } else if b == b'"' {
                in_str = false;
            }
        } else {
            if expect_item && !b.is_ascii_whitespace() && b != b']' {
                out.push(i);
                expect_item = false;
            }
            match b {
                b'"' => in_str = true,
                b'[' | b'{' => {
                    depth += 1;
                    if depth == 1 {
                        expect_item = true;
                    }
                }
                b']' | b'}' => {
                    depth = depth.saturating_sub(1);
                    if depth == 0 {
                        break;
                    }
                }
                b',' if depth == 1 => expect_item = true,
                _ => {}
            }
        }
        i += 1;
    }
    out
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// An object inside a document, with its dotted name and text position.
struct Obj<'a> {
    doc: &'a Doc,
    map: &'a Map<String, Value>,
    base: usize,
    prefix: String,
}

impl<'a> Obj<'a> {
    fn root(doc: &'a Doc) -> Result<Obj<'a>, IoError> {
        match &doc.value {
            Value::Object(map) => Ok(Obj {
                doc,
                map,
                base: 0,
                prefix: String::new(),
            }),
            v => Err(IoError::format(
                &doc.path,
                format!("expected a JSON object, found {}", kind(v)),
            )),
        }
    }

    fn name(&self, key: &str) -> String {
        format!("{}{key}", self.prefix)
    }

    fn line(&self, key: &str) -> usize {
        let at = find_key(&self.doc.text, self.base, key).unwrap_or(self.base);
        line_at(&self.doc.text, at)
    }

    fn err(&self, key: &str, msg: impl Into<String>) -> IoError {
        IoError::field(&self.doc.path, self.line(key), self.name(key), msg)
    }

    fn get(&self, key: &str) -> Option<&'a Value> {
        self.map.get(key).filter(|v| !v.is_null())
    }

    /// The value of a required key; `null` is returned as it is, for the
    /// caller's type check to name ("expected a number, found null").
    fn require(&self, key: &str) -> Result<&'a Value, IoError> {
        self.map.get(key).ok_or_else(|| {
            IoError::field(
                &self.doc.path,
                line_at(&self.doc.text, self.base),
                self.name(key),
                "missing",
            )
        })
    }

    fn as_num(&self, key: &str, v: &Value) -> Result<f64, IoError> {
        match v.as_f64() {
            Some(x) if x.is_finite() => Ok(x),
            _ => Err(self.err(key, format!("expected a number, found {}", kind(v)))),
        }
    }

    fn num(&self, key: &str) -> Result<f64, IoError> {
        let v = self.require(key)?;
        self.as_num(key, v)
    }

    fn opt_num(&self, key: &str) -> Result<Option<f64>, IoError> {
        match self.get(key) {
            Some(v) => self.as_num(key, v).map(Some),
            None => Ok(None),
        }
    }

    fn positive(&self, key: &str) -> Result<f64, IoError> {
        let v = self.num(key)?;
        if v <= 0.0 {
            return Err(self.err(key, format!("must be positive, found {v}")));
        }
        Ok(v)
    }

    fn pixels(&self, key: &str) -> Result<u32, IoError> {
        let v = self.require(key)?;
        match v.as_u64() {
            Some(n) if n > 0 && n <= u64::from(u32::MAX) => Ok(n as u32),
            _ => Err(self.err(
                key,
                format!(
                    "expected a whole number of pixels > 0, found {}",
                    clip(&v.to_string())
                ),
            )),
        }
    }

    fn string(&self, key: &str) -> Result<Option<String>, IoError> {
        match self.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(self.err(key, format!("expected a string, found {}", kind(v)))),
        }
    }

    fn numbers<const N: usize>(&self, key: &str, v: &Value) -> Result<[f64; N], IoError> {
        let arr = v.as_array().ok_or_else(|| {
            self.err(
                key,
                format!("expected an array of {N} numbers, found {}", kind(v)),
            )
        })?;
        if arr.len() != N {
            return Err(self.err(key, format!("expected {N} numbers, found {}", arr.len())));
        }
        let mut out = [0.0; N];
        for (k, x) in arr.iter().enumerate() {
            out[k] = match x.as_f64() {
                Some(f) if f.is_finite() => f,
                _ => {
                    return Err(self.err(
                        key,
                        format!("element {k}: expected a number, found {}", kind(x)),
                    ))
                }
            };
        }
        Ok(out)
    }

    fn child(&self, key: &str) -> Result<Obj<'a>, IoError> {
        match self.require(key)? {
            Value::Object(map) => Ok(Obj {
                doc: self.doc,
                map,
                base: find_key(&self.doc.text, self.base, key).unwrap_or(self.base),
                prefix: format!("{}{key}.", self.prefix),
            }),
            v => Err(self.err(key, format!("expected an object, found {}", kind(v)))),
        }
    }

    fn geo_point(&self, key: &str) -> Result<GeoPoint, IoError> {
        let o = self.child(key)?;
        let lat = o.num("lat")?;
        if !(-90.0..=90.0).contains(&lat) {
            return Err(o.err("lat", format!("latitude {lat} is outside ±90°")));
        }
        let lon = o.num("lon")?;
        if !(-180.0..=180.0).contains(&lon) {
            return Err(o.err("lon", format!("longitude {lon} is outside ±180°")));
        }
        Ok(GeoPoint {
            lat,
            lon,
            alt_m: o.num("alt_m")?,
        })
    }
}

fn write_json<T: serde::Serialize>(path: &Path, value: &T) -> Result<(), IoError> {
    let mut s = serde_json::to_string_pretty(value)
        .map_err(|e| IoError::format(path, format!("cannot encode: {e}")))?;
    s.push('\n');
    std::fs::write(path, s).map_err(|e| IoError::file(path, e))
}

/// Reads and checks `camera.json`.
pub fn read_camera(path: &Path) -> Result<Camera, IoError> {
    let doc = load(path)?;
    let o = Obj::root(&doc)?;
    let width = o.pixels("width")?;
    let height = o.pixels("height")?;
    let fx = o.positive("fx")?;
    let fy = o.positive("fy")?;
    let cx = o.num("cx")?;
    let cy = o.num("cy")?;
    let static_point = match o.get("static_point") {
        Some(v) => o.numbers::<2>("static_point", v)?,
        None => [cx, cy],
    };
    let distortion = match o.get("distortion") {
        Some(v) => Some(o.numbers::<5>("distortion", v)?),
        None => None,
    };
    Ok(Camera {
        width,
        height,
        fx,
        fy,
        cx,
        cy,
        static_point,
        distortion,
    })
}

/// Writes `camera.json`.
pub fn write_camera(path: &Path, camera: &Camera) -> Result<(), IoError> {
    write_json(path, camera)
}

/// Reads and checks `runway.json`.
pub fn read_runway(path: &Path) -> Result<Runway, IoError> {
    let doc = load(path)?;
    let o = Obj::root(&doc)?;
    Ok(Runway {
        name: o.string("name")?.unwrap_or_default(),
        threshold: o.geo_point("threshold")?,
        end: o.geo_point("end")?,
        landing_point: o.geo_point("landing_point")?,
        width_m: o.positive("width_m")?,
        length_m: o.positive("length_m")?,
        heading_deg: o.num("heading_deg")?,
    })
}

/// Writes `runway.json`.
pub fn write_runway(path: &Path, runway: &Runway) -> Result<(), IoError> {
    write_json(path, runway)
}

/// Reads `references.json` without opening the images (see [`read_references`]).
pub fn read_references_json(path: &Path) -> Result<References, IoError> {
    Ok(parse_references(path)?.0)
}

/// The references and the line of each entry.
fn parse_references(path: &Path) -> Result<(References, Vec<usize>), IoError> {
    let doc = load(path)?;
    let o = Obj::root(&doc)?;
    let list = o.require("references")?;
    let arr = list.as_array().ok_or_else(|| {
        o.err(
            "references",
            format!("expected an array, found {}", kind(list)),
        )
    })?;
    if arr.is_empty() {
        return Err(o.err("references", "no reference images listed"));
    }
    let list_at = find_key(&doc.text, 0, "references").unwrap_or(0);
    let items = array_items(&doc.text, list_at + "\"references\"".len());
    let mut refs = Vec::with_capacity(arr.len());
    let mut lines = Vec::with_capacity(arr.len());
    for (i, item) in arr.iter().enumerate() {
        let base = items.get(i).copied().unwrap_or(list_at);
        let prefix = format!("references[{i}].");
        let Value::Object(map) = item else {
            return Err(IoError::field(
                path,
                line_at(&doc.text, base),
                format!("references[{i}]"),
                format!("expected an object, found {}", kind(item)),
            ));
        };
        let e = Obj {
            doc: &doc,
            map,
            base,
            prefix,
        };
        let file = match e.string("file")? {
            Some(f) if !f.trim().is_empty() => f,
            Some(_) => return Err(e.err("file", "empty file name")),
            None if map.contains_key("file") => {
                return Err(e.err("file", "expected a file name, found null"))
            }
            None => return Err(e.err("file", "missing")),
        };
        if let Some(why) = leaves_refs(&file) {
            return Err(e.err("file", format!("`{}` {why}", clip(&file))));
        }
        let distance_m = e.opt_num("distance_m")?.unwrap_or(-1.0);
        let corners = match e.get("corners") {
            None => None,
            Some(v) => Some(corners_of(&e, v)?),
        };
        refs.push(ReferenceEntry {
            file,
            distance_m,
            corners,
        });
        lines.push(line_at(&doc.text, base));
    }
    Ok((References { references: refs }, lines))
}

/// Why the reference file name `file` would lead out of `refs/`, if it does:
/// an absolute path or a `..` component (checked on the text, before any
/// file is opened).
fn leaves_refs(file: &str) -> Option<&'static str> {
    let p = Path::new(file);
    if p.has_root() || p.is_absolute() {
        return Some("is an absolute path: reference images must lie inside refs/");
    }
    if p.components()
        .any(|c| matches!(c, Component::ParentDir | Component::Prefix(_)))
    {
        return Some("leads out of refs/ (`..`): reference images must lie inside refs/");
    }
    None
}

fn corners_of(e: &Obj, v: &Value) -> Result<[[f64; 2]; 4], IoError> {
    let arr = v.as_array().ok_or_else(|| {
        e.err(
            "corners",
            format!("expected 4 points [u, v], found {}", kind(v)),
        )
    })?;
    if arr.len() != 4 {
        return Err(e.err(
            "corners",
            format!(
                "expected 4 points [u, v] (near-left, far-left, far-right, near-right), found {}",
                arr.len()
            ),
        ));
    }
    let mut out = [[0.0; 2]; 4];
    for (k, p) in arr.iter().enumerate() {
        let ok = p.as_array().and_then(|a| {
            if a.len() != 2 {
                return None;
            }
            let u = a[0].as_f64().filter(|x| x.is_finite())?;
            let w = a[1].as_f64().filter(|x| x.is_finite())?;
            Some([u, w])
        });
        out[k] = ok.ok_or_else(|| {
            e.err(
                "corners",
                format!(
                    "point {k} is not a pair of numbers [u, v]: {}",
                    clip(&p.to_string())
                ),
            )
        })?;
    }
    Ok(out)
}

/// Reads `refs_dir/references.json` and checks that every listed image
/// lies inside `refs_dir`, exists and decodes within the default
/// [`ImageLimits`].
pub fn read_references(refs_dir: &Path) -> Result<References, IoError> {
    read_references_with(refs_dir, &ImageLimits::default())
}

/// As [`read_references`], with every image within `limits`.
pub fn read_references_with(refs_dir: &Path, limits: &ImageLimits) -> Result<References, IoError> {
    let path = refs_dir.join("references.json");
    let (refs, lines) = parse_references(&path)?;
    for (i, r) in refs.references.iter().enumerate() {
        let line = lines.get(i).copied().unwrap_or(0);
        decode_image(&refs_dir.join(&r.file), limits).map_err(|e| {
            IoError::field(&path, line, format!("references[{i}].file"), e.to_string())
        })?;
    }
    Ok(refs)
}

/// Writes `refs_dir/references.json` (the images are the caller's).
pub fn write_references(refs_dir: &Path, refs: &References) -> Result<(), IoError> {
    write_json(&refs_dir.join("references.json"), refs)
}

/// The canonical label a scenario name or label text stands for:
/// `crosswind`, `difficult` or `clear`, or `None` when it names none.
pub fn label_from_name(name: &str) -> Option<&'static str> {
    let n = name.to_ascii_lowercase();
    if n.contains("cross") {
        Some("crosswind")
    } else if [
        "difficult",
        "rain",
        "storm",
        "fog",
        "snow",
        "haze",
        "night",
        "dusk",
    ]
    .iter()
    .any(|k| n.contains(k))
    {
        Some("difficult")
    } else if n.contains("clear") {
        Some("clear")
    } else {
        None
    }
}

/// The label used for a scenario directory without a label: the canonical
/// label its name stands for, else the name itself.
pub fn label_for_dir(dir: &Path) -> String {
    let name = dir
        .canonicalize()
        .ok()
        .as_deref()
        .unwrap_or(dir)
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scenario".to_string());
    label_from_name(&name).map_or(name, str::to_string)
}

/// Reads `scenario.json`. A missing or empty `label` falls back to the name
/// of the directory holding the file; labels are normalised with
/// [`label_from_name`] (so `"Difficult weather"` reads as `difficult`).
pub fn read_scenario_info(path: &Path) -> Result<ScenarioInfo, IoError> {
    let doc = load(path)?;
    let o = Obj::root(&doc)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let label = match o.string("label")? {
        Some(l) if !l.trim().is_empty() => {
            label_from_name(&l).map_or_else(|| l.trim().to_string(), str::to_string)
        }
        _ => label_for_dir(dir),
    };
    let seed = match o.get("seed") {
        None => None,
        Some(v) => Some(v.as_u64().ok_or_else(|| {
            o.err(
                "seed",
                format!(
                    "expected a whole number ≥ 0, found {}",
                    clip(&v.to_string())
                ),
            )
        })?),
    };
    Ok(ScenarioInfo {
        label,
        profile: o.string("profile")?,
        weather: o.string("weather")?,
        seed,
    })
}

/// The scenario's info: `dir/scenario.json` if present, else the label from the name.
pub fn scenario_info_for_dir(dir: &Path) -> Result<ScenarioInfo, IoError> {
    let p = dir.join("scenario.json");
    if p.is_file() {
        read_scenario_info(&p)
    } else {
        Ok(ScenarioInfo {
            label: label_for_dir(dir),
            profile: None,
            weather: None,
            seed: None,
        })
    }
}

/// Writes `scenario.json`.
pub fn write_scenario_info(path: &Path, info: &ScenarioInfo) -> Result<(), IoError> {
    write_json(path, info)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_array_items_and_keys() {
        let t = "{\"references\": [\n {\"file\": \"a\"},\n {\"file\": \"b,]\"},\n 3\n]}";
        let items = array_items(t, 14);
        assert_eq!(items.len(), 3);
        assert_eq!(line_at(t, items[0]), 2);
        assert_eq!(line_at(t, items[1]), 3);
        assert_eq!(line_at(t, items[2]), 4);
        assert_eq!(
            find_key(t, items[1], "file").map(|o| line_at(t, o)),
            Some(3)
        );
        // A string value equal to a key name is not a key.
        assert_eq!(find_key("{\"a\": \"b\", \"b\": 1}", 0, "b"), Some(11));
    }

    #[test]
    fn labels_from_names() {
        assert_eq!(label_from_name("approach_clear_01"), Some("clear"));
        assert_eq!(label_from_name("Difficult weather"), Some("difficult"));
        assert_eq!(label_from_name("rain-2"), Some("difficult"));
        assert_eq!(label_from_name("Cross landing"), Some("crosswind"));
        assert_eq!(label_from_name("s001"), None);
    }
}
