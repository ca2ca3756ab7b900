//! The CSV files: `telemetry.csv`, `truth.csv` and `results.csv`.
//!
//! Readers find columns by name (any order, extra columns ignored), check
//! every value and the frame sequence, and report problems naming the file,
//! the 1-based line (the header is line 1) and the column.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use crate::error::{clip, IoError};
use crate::types::{Decision, PoseEstimate, ResultRow, Source, TelemetryRow, TruthRow};

/// Columns of `telemetry.csv`, in the order the writer uses.
pub const TELEMETRY_COLUMNS: [&str; 11] = [
    "frame",
    "time_s",
    "lat_deg",
    "lon_deg",
    "alt_m",
    "roll_deg",
    "pitch_deg",
    "heading_deg",
    "ground_speed_mps",
    "track_deg",
    "landing_active",
];

/// Required columns of `truth.csv`, in the order the writer uses.
pub const TRUTH_COLUMNS: [&str; 10] = [
    "frame",
    "distance_m",
    "visible",
    "area_px",
    "x0",
    "y0",
    "x1",
    "y1",
    "lateral_m",
    "on_track",
];

/// Required columns of `results.csv`, in the order the writer uses.
pub const RESULT_COLUMNS: [&str; 10] = [
    "frame", "detected", "x0", "y0", "x1", "y1", "source", "ms", "counter", "decision",
];

/// Optional `results.csv` column of the frame time, seconds; written last.
pub const TIME_COLUMN: &str = "time_s";

/// What the `results.csv` writer puts in a cell whose value is missing: an
/// empty cell, in every column except the box `x0,y0,x1,y1`, which FORMATS.md
/// fixes to `-1`. Readers also take `-1` in the corner, `reference` and
/// `inliers` columns (files written before this rule). `truth.csv` keeps `-1`
/// for unknown corners and distance.
pub const MISSING: &str = "";

/// The optional corner columns shared by truth and results.
pub const CORNER_COLUMNS: [&str; 8] = ["c0u", "c0v", "c1u", "c1v", "c2u", "c2v", "c3u", "c3v"];

/// Optional `results.csv` columns of the vision-only pose estimate; all four or none.
pub const POSE_COLUMNS: [&str; 4] = [
    "pose_along_m",
    "pose_lateral_m",
    "pose_height_m",
    "pose_glide_dev_deg",
];

/// Lowest plausible `alt_m` in `telemetry.csv`, metres: the lowest land
/// (the Dead Sea shore, about −430 m) with a margin.
pub const MIN_ALT_M: f64 = -500.0;
/// Highest plausible `alt_m`, metres: above the service ceiling of any
/// fixed-wing UAV that lands on a runway (high-altitude ones reach 20 km).
pub const MAX_ALT_M: f64 = 20_000.0;
/// Largest `|roll_deg|`: a roll angle lies within ±180°.
pub const MAX_ROLL_DEG: f64 = 180.0;
/// Largest `|pitch_deg|`: a pitch angle lies within ±90°.
pub const MAX_PITCH_DEG: f64 = 90.0;
/// Largest `|heading_deg|` and `|track_deg|`: both 0..360° and ±180° are in
/// use, so anything within one turn either way.
pub const MAX_HEADING_DEG: f64 = 360.0;
/// Fastest plausible `ground_speed_mps`: the speed of sound at sea level
/// (343 m/s) with a margin; no UAV approaches a runway near it. A ground
/// speed is a magnitude, never negative.
pub const MAX_GROUND_SPEED_MPS: f64 = 350.0;

/// A parsed CSV file: its column index and its records with their line numbers.
struct Table {
    path: PathBuf,
    cols: HashMap<String, usize>,
    rows: Vec<(usize, csv::StringRecord)>,
}

fn load_table<R: Read>(reader: R, path: &Path) -> Result<Table, IoError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(path, &e))?.clone();
    let mut cols = HashMap::new();
    for (i, h) in headers.iter().enumerate() {
        let name = h.trim_start_matches('\u{feff}').trim().to_string();
        if name.is_empty() {
            continue;
        }
        if cols.insert(name.clone(), i).is_some() {
            return Err(IoError::field(path, 1, name, "column appears twice"));
        }
    }
    let ncols = headers.len();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_error(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if rec.len() == 1 && rec.get(0).is_some_and(str::is_empty) {
            continue; // an empty line
        }
        if rec.len() != ncols {
            return Err(IoError::format(
                path,
                format!(
                    "line {line}: {} fields but the header has {ncols}",
                    rec.len()
                ),
            ));
        }
        rows.push((line, rec));
    }
    Ok(Table {
        path: path.to_path_buf(),
        cols,
        rows,
    })
}

fn csv_error(path: &Path, e: &csv::Error) -> IoError {
    let at = e
        .position()
        .map(|p| format!("line {}: ", p.line()))
        .unwrap_or_default();
    match e.kind() {
        csv::ErrorKind::Io(err) => IoError::format(path, format!("{at}{err}")),
        csv::ErrorKind::Utf8 { .. } => IoError::format(path, format!("{at}text is not UTF-8")),
        _ => IoError::format(path, format!("{at}{e}")),
    }
}

impl Table {
    fn require(&self, name: &str) -> Result<usize, IoError> {
        self.cols
            .get(name)
            .copied()
            .ok_or_else(|| IoError::MissingColumn {
                path: self.path.clone(),
                column: name.to_string(),
            })
    }

    /// The indices of all `names`, in order; the first missing one is the error.
    fn require_all<const N: usize>(&self, names: &[&str; N]) -> Result<[usize; N], IoError> {
        let mut ix = [0usize; N];
        for (slot, name) in ix.iter_mut().zip(names) {
            *slot = self.require(name)?;
        }
        Ok(ix)
    }

    fn optional(&self, name: &str) -> Option<usize> {
        self.cols.get(name).copied()
    }

    /// A set of columns that come together: all present, all absent, or an
    /// error naming the first missing one and the set (`set` describes it).
    fn column_set<const N: usize>(
        &self,
        names: &[&str; N],
        set: &str,
    ) -> Result<Option<[usize; N]>, IoError> {
        let found: Vec<Option<usize>> = names.iter().map(|c| self.optional(c)).collect();
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        let mut out = [0usize; N];
        for (k, f) in found.iter().enumerate() {
            out[k] = f.ok_or_else(|| IoError::MissingColumn {
                path: self.path.clone(),
                column: format!("{} ({set})", names[k]),
            })?;
        }
        Ok(Some(out))
    }

    /// All eight corner columns, or none; a partial set is an error.
    fn corner_columns(&self) -> Result<Option<[usize; 8]>, IoError> {
        self.column_set(
            &CORNER_COLUMNS,
            "corner columns come as a set c0u,c0v,…,c3v",
        )
    }

    /// The four pose columns, or none; a partial set is an error.
    fn pose_columns(&self) -> Result<Option<[usize; 4]>, IoError> {
        self.column_set(
            &POSE_COLUMNS,
            "the pose columns come as a set pose_along_m,…,pose_glide_dev_deg",
        )
    }
}

/// One record being read, for error messages.
struct Cell<'a> {
    path: &'a Path,
    line: usize,
    rec: &'a csv::StringRecord,
}

impl Cell<'_> {
    fn raw(&self, ix: usize) -> &str {
        self.rec.get(ix).unwrap_or("")
    }

    fn err(&self, field: &str, msg: impl Into<String>) -> IoError {
        IoError::field(self.path, self.line, field, msg)
    }

    fn num(&self, ix: usize, field: &str) -> Result<f64, IoError> {
        let s = self.raw(ix);
        if s.is_empty() {
            return Err(self.err(field, "empty value"));
        }
        let v: f64 = s
            .parse()
            .map_err(|_| self.err(field, format!("not a number: `{}`", clip(s))))?;
        if v.is_nan() {
            return Err(self.err(field, "NaN is not allowed"));
        }
        if !v.is_finite() {
            return Err(self.err(field, format!("not finite: `{}`", clip(s))));
        }
        Ok(v)
    }

    /// A number within `lo..=hi`; `what` names the quantity and its unit in
    /// the message.
    fn bounded(
        &self,
        ix: usize,
        field: &str,
        (lo, hi): (f64, f64),
        what: &str,
    ) -> Result<f64, IoError> {
        let v = self.num(ix, field)?;
        if !(lo..=hi).contains(&v) {
            return Err(self.err(
                field,
                format!(
                    "{what} `{}` is outside {lo}..{hi} (implausible)",
                    clip(self.raw(ix))
                ),
            ));
        }
        Ok(v)
    }

    /// A number where an empty cell also means -1 (missing).
    fn num_or_missing(&self, ix: usize, field: &str) -> Result<f64, IoError> {
        if self.raw(ix).is_empty() {
            Ok(-1.0)
        } else {
            self.num(ix, field)
        }
    }

    fn uint(&self, ix: usize, field: &str) -> Result<u64, IoError> {
        let s = self.raw(ix);
        s.parse::<u64>().map_err(|_| {
            if s.is_empty() {
                self.err(field, "empty value")
            } else {
                self.err(
                    field,
                    format!("expected a whole number ≥ 0, found `{}`", clip(s)),
                )
            }
        })
    }

    fn int(&self, ix: usize, field: &str) -> Result<i64, IoError> {
        let s = self.raw(ix);
        s.parse::<i64>().map_err(|_| {
            self.err(
                field,
                format!("expected a whole number, found `{}`", clip(s)),
            )
        })
    }

    /// An optional count: empty or -1 means none.
    fn opt_count(&self, ix: usize, field: &str) -> Result<Option<usize>, IoError> {
        let s = self.raw(ix);
        if s.is_empty() || s == "-1" {
            return Ok(None);
        }
        s.parse::<usize>().map(Some).map_err(|_| {
            self.err(
                field,
                format!("expected a whole number ≥ 0 or -1, found `{}`", clip(s)),
            )
        })
    }

    /// The pose cells: all empty means none; all four must be numbers otherwise.
    fn pose(&self, ix: Option<[usize; 4]>) -> Result<Option<PoseEstimate>, IoError> {
        let Some(ix) = ix else { return Ok(None) };
        if ix.iter().all(|&i| self.raw(i).is_empty()) {
            return Ok(None);
        }
        let mut v = [0.0; 4];
        for k in 0..4 {
            v[k] = self.num(ix[k], POSE_COLUMNS[k])?;
        }
        Ok(Some(PoseEstimate {
            along_m: v[0],
            lateral_m: v[1],
            height_m: v[2],
            glide_deviation_deg: v[3],
        }))
    }

    fn flag(&self, ix: usize, field: &str) -> Result<bool, IoError> {
        match self.raw(ix) {
            "1" | "true" | "True" | "TRUE" => Ok(true),
            "0" | "false" | "False" | "FALSE" => Ok(false),
            s => Err(self.err(field, format!("expected 0 or 1, found `{}`", clip(s)))),
        }
    }

    fn lat(&self, ix: usize, field: &str) -> Result<f64, IoError> {
        let v = self.num(ix, field)?;
        if !(-90.0..=90.0).contains(&v) {
            return Err(self.err(
                field,
                format!("latitude {} is outside ±90°", clip(self.raw(ix))),
            ));
        }
        Ok(v)
    }

    fn lon(&self, ix: usize, field: &str) -> Result<f64, IoError> {
        let v = self.num(ix, field)?;
        if !(-180.0..=180.0).contains(&v) {
            return Err(self.err(
                field,
                format!("longitude {} is outside ±180°", clip(self.raw(ix))),
            ));
        }
        Ok(v)
    }

    /// A box from four columns: all -1 (or empty) means none.
    fn bbox(&self, ix: [usize; 4]) -> Result<Option<[f64; 4]>, IoError> {
        let names = ["x0", "y0", "x1", "y1"];
        let mut b = [0.0; 4];
        for k in 0..4 {
            b[k] = self.num_or_missing(ix[k], names[k])?;
        }
        if b.iter().all(|&v| v == -1.0) {
            return Ok(None);
        }
        if b[2] < b[0] {
            return Err(self.err("x1", format!("x1 = {} is less than x0 = {}", b[2], b[0])));
        }
        if b[3] < b[1] {
            return Err(self.err("y1", format!("y1 = {} is less than y0 = {}", b[3], b[1])));
        }
        Ok(Some(b))
    }

    fn corners(&self, ix: Option<[usize; 8]>) -> Result<Option<[[f64; 2]; 4]>, IoError> {
        let Some(ix) = ix else { return Ok(None) };
        let mut v = [0.0; 8];
        let mut empty = 0;
        for k in 0..8 {
            if self.raw(ix[k]).is_empty() {
                empty += 1;
                v[k] = -1.0;
            } else {
                v[k] = self.num(ix[k], CORNER_COLUMNS[k])?;
            }
        }
        if empty == 8 || v.iter().all(|&x| x == -1.0) {
            return Ok(None);
        }
        if empty > 0 {
            let k = ix.iter().position(|&i| self.raw(i).is_empty()).unwrap_or(0);
            return Err(self.err(CORNER_COLUMNS[k], "corners need all 8 values or none"));
        }
        Ok(Some([
            [v[0], v[1]],
            [v[2], v[3]],
            [v[4], v[5]],
            [v[6], v[7]],
        ]))
    }
}

/// How strictly a frame column must count.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Sequence {
    /// 0, 1, 2, … with nothing missing.
    FromZero,
    /// Strictly ascending; gaps allowed (results may lack frames).
    Ascending,
}

fn check_frame(
    path: &Path,
    line: usize,
    frame: u64,
    prev: Option<u64>,
    seq: Sequence,
) -> Result<(), IoError> {
    let expected = prev.map_or(0, |p| p + 1);
    if let Some(p) = prev {
        if frame == p {
            return Err(IoError::field(
                path,
                line,
                "frame",
                format!("frame {frame} is duplicated"),
            ));
        }
        if frame < p {
            return Err(IoError::field(
                path,
                line,
                "frame",
                format!("frame {frame} is out of order (comes after frame {p})"),
            ));
        }
    }
    if seq == Sequence::FromZero && frame != expected {
        let what = if expected + 1 == frame {
            format!("frame {expected} is missing")
        } else {
            format!("frames {expected}..{} are missing", frame - 1)
        };
        return Err(IoError::field(
            path,
            line,
            "frame",
            format!("{what} (found frame {frame}, expected {expected})"),
        ));
    }
    Ok(())
}

fn open(path: &Path) -> Result<File, IoError> {
    File::open(path).map_err(|e| IoError::file(path, e))
}

/// Reads `telemetry.csv`. Frames must run 0, 1, 2, … and time must not go back.
pub fn read_telemetry(path: &Path) -> Result<Vec<TelemetryRow>, IoError> {
    parse_telemetry(open(path)?, path)
}

/// Parses telemetry CSV text from any reader; `path` is used in messages.
pub fn parse_telemetry<R: Read>(reader: R, path: &Path) -> Result<Vec<TelemetryRow>, IoError> {
    let t = load_table(reader, path)?;
    let ix = t.require_all(&TELEMETRY_COLUMNS)?;
    let mut out: Vec<TelemetryRow> = Vec::with_capacity(t.rows.len());
    for (line, rec) in &t.rows {
        let c = Cell {
            path,
            line: *line,
            rec,
        };
        let frame = c.uint(ix[0], "frame")?;
        check_frame(
            path,
            *line,
            frame,
            out.last().map(|r| r.frame),
            Sequence::FromZero,
        )?;
        let row = telemetry_row(&c, frame, &ix)?;
        if let Some(p) = out.last() {
            if row.time_s < p.time_s {
                return Err(c.err(
                    "time_s",
                    format!("time goes back: {} after {}", row.time_s, p.time_s),
                ));
            }
        }
        out.push(row);
    }
    Ok(out)
}

/// One telemetry row, every value checked to be finite and plausible (see
/// [`MIN_ALT_M`] and the other bounds); lat and lon both 0 is "no fix".
fn telemetry_row(c: &Cell, frame: u64, ix: &[usize; 11]) -> Result<TelemetryRow, IoError> {
    let (lat_deg, lon_deg) = (c.lat(ix[2], "lat_deg")?, c.lon(ix[3], "lon_deg")?);
    if lat_deg == 0.0 && lon_deg == 0.0 {
        return Err(c.err(
            "lat_deg",
            "lat_deg and lon_deg are both 0: no fix, not a position",
        ));
    }
    let angle =
        |k: usize, name: &str, max: f64, what: &str| c.bounded(ix[k], name, (-max, max), what);
    Ok(TelemetryRow {
        frame,
        time_s: c.num(ix[1], "time_s")?,
        lat_deg,
        lon_deg,
        alt_m: c.bounded(ix[4], "alt_m", (MIN_ALT_M, MAX_ALT_M), "altitude (m)")?,
        roll_deg: angle(5, "roll_deg", MAX_ROLL_DEG, "roll (°)")?,
        pitch_deg: angle(6, "pitch_deg", MAX_PITCH_DEG, "pitch (°)")?,
        heading_deg: angle(7, "heading_deg", MAX_HEADING_DEG, "heading (°)")?,
        ground_speed_mps: c.bounded(
            ix[8],
            "ground_speed_mps",
            (0.0, MAX_GROUND_SPEED_MPS),
            "ground speed (m/s)",
        )?,
        track_deg: angle(9, "track_deg", MAX_HEADING_DEG, "track (°)")?,
        landing_active: c.flag(ix[10], "landing_active")?,
    })
}

/// Reads `truth.csv`. Frames must run 0, 1, 2, …; -1 boxes read as `None`.
pub fn read_truth(path: &Path) -> Result<Vec<TruthRow>, IoError> {
    parse_truth(open(path)?, path)
}

/// Parses truth CSV text from any reader; `path` is used in messages.
pub fn parse_truth<R: Read>(reader: R, path: &Path) -> Result<Vec<TruthRow>, IoError> {
    let t = load_table(reader, path)?;
    let ix = t.require_all(&TRUTH_COLUMNS)?;
    let corners = t.corner_columns()?;
    let mut out: Vec<TruthRow> = Vec::with_capacity(t.rows.len());
    for (line, rec) in &t.rows {
        let c = Cell {
            path,
            line: *line,
            rec,
        };
        let frame = c.uint(ix[0], "frame")?;
        check_frame(
            path,
            *line,
            frame,
            out.last().map(|r| r.frame),
            Sequence::FromZero,
        )?;
        let distance_m = c.num(ix[1], "distance_m")?;
        if distance_m < 0.0 && distance_m != -1.0 {
            return Err(c.err(
                "distance_m",
                format!("distance {distance_m} is negative (use -1 for unknown)"),
            ));
        }
        let area_px = c.num(ix[3], "area_px")?;
        if area_px < 0.0 {
            return Err(c.err("area_px", format!("area {area_px} is negative")));
        }
        out.push(TruthRow {
            frame,
            distance_m,
            visible: c.flag(ix[2], "visible")?,
            area_px,
            bbox: c.bbox([ix[4], ix[5], ix[6], ix[7]])?,
            lateral_m: c.num(ix[8], "lateral_m")?,
            on_track: c.flag(ix[9], "on_track")?,
            corners: c.corners(corners)?,
        });
    }
    Ok(out)
}

/// Reads `results.csv`. Frames must ascend strictly but may have gaps
/// (evaluation reports missing frames); -1 boxes read as `None`.
pub fn read_results(path: &Path) -> Result<Vec<ResultRow>, IoError> {
    parse_results(open(path)?, path)
}

fn parse_source(c: &Cell, ix: usize) -> Result<Source, IoError> {
    match c.raw(ix).to_ascii_lowercase().as_str() {
        "detect" => Ok(Source::Detect),
        "track" => Ok(Source::Track),
        "none" => Ok(Source::None),
        s => Err(c.err(
            "source",
            format!("expected detect, track or none, found `{}`", clip(s)),
        )),
    }
}

fn parse_decision(c: &Cell, ix: usize) -> Result<Decision, IoError> {
    match c.raw(ix).to_ascii_uppercase().as_str() {
        "STANDBY" => Ok(Decision::Standby),
        "LAND" => Ok(Decision::Land),
        "ABORT" => Ok(Decision::Abort),
        s => Err(c.err(
            "decision",
            format!("expected STANDBY, LAND or ABORT, found `{}`", clip(s)),
        )),
    }
}

/// Parses results CSV text from any reader; `path` is used in messages.
pub fn parse_results<R: Read>(reader: R, path: &Path) -> Result<Vec<ResultRow>, IoError> {
    let t = load_table(reader, path)?;
    let ix = t.require_all(&RESULT_COLUMNS)?;
    let corners = t.corner_columns()?;
    let reference = t.optional("reference");
    let inliers = t.optional("inliers");
    let pose = t.pose_columns()?;
    let time = t.optional(TIME_COLUMN);
    let mut out: Vec<ResultRow> = Vec::with_capacity(t.rows.len());
    for (line, rec) in &t.rows {
        let c = Cell {
            path,
            line: *line,
            rec,
        };
        let frame = c.uint(ix[0], "frame")?;
        check_frame(
            path,
            *line,
            frame,
            out.last().map(|r| r.frame),
            Sequence::Ascending,
        )?;
        let ms = c.num(ix[7], "ms")?;
        if ms < 0.0 {
            return Err(c.err("ms", format!("time {ms} is negative")));
        }
        out.push(ResultRow {
            frame,
            detected: c.flag(ix[1], "detected")?,
            bbox: c.bbox([ix[2], ix[3], ix[4], ix[5]])?,
            source: parse_source(&c, ix[6])?,
            ms,
            counter: c.int(ix[8], "counter")?,
            decision: parse_decision(&c, ix[9])?,
            corners: c.corners(corners)?,
            reference: match reference {
                Some(i) => c.opt_count(i, "reference")?,
                None => None,
            },
            inliers: match inliers {
                Some(i) => c.opt_count(i, "inliers")?,
                None => None,
            },
            pose: c.pose(pose)?,
            time_s: match time {
                Some(i) if !c.raw(i).is_empty() => Some(c.num(i, TIME_COLUMN)?),
                _ => None,
            },
        });
    }
    Ok(out)
}

/// Formats a number for CSV: shortest text that reads back to the same value.
fn num(v: f64) -> String {
    format!("{v}")
}

fn bbox_cells(b: Option<[f64; 4]>) -> [String; 4] {
    match b {
        Some(b) => b.map(num),
        None => std::array::from_fn(|_| "-1".to_string()),
    }
}

/// The eight corner cells; `missing` in each when there are none (`-1` in
/// truth.csv, an empty cell in results.csv).
fn corner_cells(c: Option<[[f64; 2]; 4]>, missing: &str) -> [String; 8] {
    match c {
        Some(c) => std::array::from_fn(|k| num(c[k / 2][k % 2])),
        None => std::array::from_fn(|_| missing.to_string()),
    }
}

fn flag(b: bool) -> &'static str {
    if b {
        "1"
    } else {
        "0"
    }
}

fn create(path: &Path) -> Result<BufWriter<File>, IoError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| IoError::file(path, e))
}

fn write_line<W: Write>(w: &mut W, path: &Path, cells: &[&str]) -> Result<(), IoError> {
    let mut s = cells.join(",");
    s.push('\n');
    w.write_all(s.as_bytes())
        .map_err(|e| IoError::file(path, e))
}

/// Writes `telemetry.csv`.
pub fn write_telemetry(path: &Path, rows: &[TelemetryRow]) -> Result<(), IoError> {
    let mut w = create(path)?;
    write_line(&mut w, path, &TELEMETRY_COLUMNS)?;
    for r in rows {
        let cells = [
            r.frame.to_string(),
            num(r.time_s),
            num(r.lat_deg),
            num(r.lon_deg),
            num(r.alt_m),
            num(r.roll_deg),
            num(r.pitch_deg),
            num(r.heading_deg),
            num(r.ground_speed_mps),
            num(r.track_deg),
            flag(r.landing_active).to_string(),
        ];
        let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
        write_line(&mut w, path, &refs)?;
    }
    w.flush().map_err(|e| IoError::file(path, e))
}

/// Writes `truth.csv` with the corner columns (-1 where unknown).
pub fn write_truth(path: &Path, rows: &[TruthRow]) -> Result<(), IoError> {
    let mut w = create(path)?;
    let header: Vec<&str> = TRUTH_COLUMNS
        .iter()
        .chain(CORNER_COLUMNS.iter())
        .copied()
        .collect();
    write_line(&mut w, path, &header)?;
    for r in rows {
        let b = bbox_cells(r.bbox);
        let c = corner_cells(r.corners, "-1");
        let mut cells = vec![
            r.frame.to_string(),
            num(r.distance_m),
            flag(r.visible).to_string(),
            num(r.area_px),
        ];
        cells.extend(b);
        cells.push(num(r.lateral_m));
        cells.push(flag(r.on_track).to_string());
        cells.extend(c);
        let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
        write_line(&mut w, path, &refs)?;
    }
    w.flush().map_err(|e| IoError::file(path, e))
}

fn result_cells(r: &ResultRow) -> Vec<String> {
    let mut cells = vec![r.frame.to_string(), flag(r.detected).to_string()];
    cells.extend(bbox_cells(r.bbox));
    cells.push(
        match r.source {
            Source::Detect => "detect",
            Source::Track => "track",
            Source::None => "none",
        }
        .to_string(),
    );
    cells.push(num(r.ms));
    cells.push(r.counter.to_string());
    cells.push(
        match r.decision {
            Decision::Standby => "STANDBY",
            Decision::Land => "LAND",
            Decision::Abort => "ABORT",
        }
        .to_string(),
    );
    cells.extend(corner_cells(r.corners, MISSING));
    cells.push(r.reference.map_or(MISSING.to_string(), |v| v.to_string()));
    cells.push(r.inliers.map_or(MISSING.to_string(), |v| v.to_string()));
    match r.pose {
        Some(p) => {
            cells.extend([p.along_m, p.lateral_m, p.height_m, p.glide_deviation_deg].map(num))
        }
        None => cells.extend(std::iter::repeat_n(MISSING.to_string(), 4)),
    }
    cells.push(r.time_s.map_or(MISSING.to_string(), num));
    cells
}

/// Streams `results.csv` row by row, flushing each row so that a partial
/// run leaves a readable file.
pub struct ResultWriter {
    path: PathBuf,
    w: BufWriter<File>,
}

impl ResultWriter {
    /// Creates the file and writes the header (all columns, including the
    /// optional corners, `reference`, `inliers`, the pose and `time_s`, in
    /// that order: a column added later goes last).
    pub fn create(path: &Path) -> Result<ResultWriter, IoError> {
        let mut w = create(path)?;
        let header: Vec<&str> = RESULT_COLUMNS
            .iter()
            .chain(CORNER_COLUMNS.iter())
            .copied()
            .chain(["reference", "inliers"])
            .chain(POSE_COLUMNS.iter().copied())
            .chain([TIME_COLUMN])
            .collect();
        write_line(&mut w, path, &header)?;
        w.flush().map_err(|e| IoError::file(path, e))?;
        Ok(ResultWriter {
            path: path.to_path_buf(),
            w,
        })
    }

    /// Writes one row and flushes it.
    pub fn write(&mut self, row: &ResultRow) -> Result<(), IoError> {
        let cells = result_cells(row);
        let refs: Vec<&str> = cells.iter().map(String::as_str).collect();
        write_line(&mut self.w, &self.path, &refs)?;
        self.w.flush().map_err(|e| IoError::file(&self.path, e))
    }
}

/// Writes a whole `results.csv`.
pub fn write_results(path: &Path, rows: &[ResultRow]) -> Result<(), IoError> {
    let mut w = ResultWriter::create(path)?;
    for r in rows {
        w.write(r)?;
    }
    Ok(())
}
