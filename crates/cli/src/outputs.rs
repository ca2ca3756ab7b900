//! The files a run writes: output paths that are an input of the run are
//! refused, and the per-frame notes (`--log`) and JSON lines (`--jsonl`)
//! reach the disk row by row.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use glidepath_io::{Decision, ResultRow, Source, CORNER_COLUMNS, POSE_COLUMNS, TIME_COLUMN};
use serde_json::Value;

/// `p` absolute and canonical as far as it exists: an output file often does
/// not exist yet, so its directory is canonicalised and its name kept.
fn canonical(p: &Path) -> PathBuf {
    if let Ok(c) = p.canonicalize() {
        return c;
    }
    let (Some(parent), Some(name)) = (p.parent(), p.file_name()) else {
        return p.to_path_buf();
    };
    let parent = if parent.as_os_str().is_empty() {
        Path::new(".")
    } else {
        parent
    };
    parent
        .canonicalize()
        .map_or_else(|_| p.to_path_buf(), |c| c.join(name))
}

/// An error when an output (its flag and path) is one of `inputs` (each a
/// path and what it is) or the same file as an earlier output.
pub fn check_outputs(
    outputs: &[(&str, &Path)],
    inputs: &[(PathBuf, String)],
) -> anyhow::Result<()> {
    let inputs: Vec<(PathBuf, &str)> = inputs
        .iter()
        .map(|(p, what)| (canonical(p), what.as_str()))
        .collect();
    for (k, (flag, out)) in outputs.iter().enumerate() {
        let c = canonical(out);
        if let Some((_, what)) = inputs.iter().find(|(p, _)| *p == c) {
            bail!(
                "{flag} {}: this is the output path, but it is also an input of the run ({what}); \
                 refusing to overwrite it",
                out.display()
            );
        }
        if let Some((other, _)) = outputs[..k].iter().find(|(_, o)| canonical(o) == c) {
            bail!(
                "{flag} {}: this output path is also the output of {other}",
                out.display()
            );
        }
    }
    Ok(())
}

/// What `--annotate` names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum AnnotateTarget {
    /// An H.264 MP4 file (the path ends in `.mp4`, any case).
    Mp4,
    /// A directory of PNG frames (an existing directory, or a path without an
    /// extension).
    Dir,
    /// RTP/H.264 over UDP to `rtp://HOST:PORT` (the URL as given).
    Rtp(String),
}

/// Classifies the `--annotate` path: a `.mp4` file, a directory or an
/// `rtp://HOST:PORT` address (checked here); anything else (`a.avi`,
/// `b.mkv`, another URL) is an error naming the flag and the path rather
/// than a PNG directory named like a video.
pub fn annotate_target(p: &Path) -> anyhow::Result<AnnotateTarget> {
    let text = p.to_string_lossy();
    if let Some((scheme, _)) = text.split_once("://") {
        if scheme.eq_ignore_ascii_case("rtp") {
            glidepath_video::rtp_out::parse_rtp_url(&text)
                .with_context(|| format!("--annotate {text}"))?;
            return Ok(AnnotateTarget::Rtp(text.into_owned()));
        }
        bail!(
            "--annotate {text}: {scheme}:// is not an output glidepath writes; give a .mp4 \
             file, a directory for PNG frames or rtp://HOST:PORT"
        );
    }
    match p.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("mp4") => Ok(AnnotateTarget::Mp4),
        _ if p.is_dir() => Ok(AnnotateTarget::Dir),
        None if p.exists() => bail!(
            "--annotate {}: exists and is not a directory; give a .mp4 file or a directory \
             for PNG frames",
            p.display()
        ),
        None => Ok(AnnotateTarget::Dir),
        Some(e) => bail!(
            "--annotate {}: .{e} is not a format glidepath writes; give a .mp4 file (H.264) \
             or a directory for PNG frames (an existing one, or a name without an extension)",
            p.display()
        ),
    }
}

/// An error when the PNG directory of `--annotate` would overwrite an input:
/// the sink writes `NNNNNN.png` there.
pub fn check_annotate_dir(dir: &Path, inputs: &[(PathBuf, String)]) -> anyhow::Result<()> {
    let dir_c = canonical(dir);
    for (p, what) in inputs {
        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let sink_name = name.len() == 10
            && name.ends_with(".png")
            && name[..6].bytes().all(|b| b.is_ascii_digit());
        if sink_name && p.parent().map(canonical).as_ref() == Some(&dir_c) {
            bail!(
                "--annotate {}: this is the output directory, but it holds {} ({what}), an input \
                 of the run that the annotated frames would overwrite",
                dir.display(),
                p.display()
            );
        }
    }
    Ok(())
}

/// The columns of the `--log` file.
pub const LOG_COLUMNS: [&str; 6] = [
    "frame",
    "source",
    "decision",
    "reference",
    "inliers",
    "note",
];

/// The per-frame notes (`--log`): one CSV row per frame, flushed as it is
/// written, so that a run killed part-way leaves every row it wrote.
pub struct NotesLog {
    path: PathBuf,
    w: csv::Writer<File>,
}

impl NotesLog {
    /// Creates the file and writes the header.
    pub fn create(path: &Path) -> anyhow::Result<NotesLog> {
        let w = csv::Writer::from_path(path)
            .with_context(|| format!("--log {}: cannot create the output file", path.display()))?;
        let mut log = NotesLog {
            path: path.to_path_buf(),
            w,
        };
        log.write_row(&LOG_COLUMNS)?;
        Ok(log)
    }

    /// Writes one row and flushes it to the file.
    pub fn write_row<S: AsRef<[u8]>>(&mut self, cells: &[S]) -> anyhow::Result<()> {
        let what = || {
            format!(
                "--log {}: cannot write the output file",
                self.path.display()
            )
        };
        self.w.write_record(cells).with_context(what)?;
        self.w.flush().with_context(what)
    }
}

/// Where a run writes a file until it completes: `OUT.partial`.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut name = out.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Whether `--jsonl` names standard output.
pub fn is_stdout(p: &Path) -> bool {
    p.as_os_str() == "-"
}

/// One `--jsonl` record: the `results.csv` fields under the same names, in
/// the same order, then `note`. A missing value is `null` (the box too: the
/// `-1` of FORMATS.md is a CSV convention).
pub fn result_json(row: &ResultRow, note: Option<&str>) -> String {
    let num = |v: f64| serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number);
    let opt = |v: Option<f64>| v.map_or(Value::Null, num);
    let b = row.bbox;
    let mut fields: Vec<(&str, Value)> = vec![
        ("frame", row.frame.into()),
        ("detected", row.detected.into()),
        ("x0", opt(b.map(|b| b[0]))),
        ("y0", opt(b.map(|b| b[1]))),
        ("x1", opt(b.map(|b| b[2]))),
        ("y1", opt(b.map(|b| b[3]))),
        (
            "source",
            match row.source {
                Source::Detect => "detect",
                Source::Track => "track",
                Source::None => "none",
            }
            .into(),
        ),
        ("ms", num(row.ms)),
        ("counter", row.counter.into()),
        (
            "decision",
            match row.decision {
                Decision::Standby => "STANDBY",
                Decision::Land => "LAND",
                Decision::Abort => "ABORT",
            }
            .into(),
        ),
    ];
    for (k, name) in CORNER_COLUMNS.iter().enumerate() {
        fields.push((name, opt(row.corners.map(|c| c[k / 2][k % 2]))));
    }
    fields.push(("reference", row.reference.map_or(Value::Null, Value::from)));
    fields.push(("inliers", row.inliers.map_or(Value::Null, Value::from)));
    let pose = row
        .pose
        .map(|p| [p.along_m, p.lateral_m, p.height_m, p.glide_deviation_deg]);
    for (k, name) in POSE_COLUMNS.iter().enumerate() {
        fields.push((name, opt(pose.map(|p| p[k]))));
    }
    fields.push((TIME_COLUMN, opt(row.time_s)));
    fields.push(("note", note.map_or(Value::Null, Value::from)));
    let body: Vec<String> = fields
        .iter()
        .map(|(k, v)| format!("{}:{v}", Value::from(*k)))
        .collect();
    format!("{{{}}}", body.join(","))
}

/// The `--jsonl` output: one JSON object per frame and line, flushed as it
/// is written. A file goes to `FILE.partial`, renamed to FILE by
/// [`JsonLines::finish`]; `-` (standard output) and a path that exists but
/// is not a file (a pipe) are written directly.
pub struct JsonLines {
    shown: PathBuf,
    /// `(partial, final)` when written through a `.partial` file.
    rename: Option<(PathBuf, PathBuf)>,
    w: Box<dyn Write>,
}

impl JsonLines {
    /// Opens the output (removing an earlier file at the path, so that it
    /// cannot pass for this run's).
    pub fn create(path: &Path) -> anyhow::Result<JsonLines> {
        let what =
            |verb: &str| format!("--jsonl {}: cannot {verb} the output file", path.display());
        if is_stdout(path) {
            return Ok(JsonLines {
                shown: path.to_path_buf(),
                rename: None,
                w: Box::new(std::io::stdout()),
            });
        }
        if path.exists() && !path.is_file() {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(path)
                .with_context(|| what("open"))?;
            return Ok(JsonLines {
                shown: path.to_path_buf(),
                rename: None,
                w: Box::new(f),
            });
        }
        if path.is_file() {
            std::fs::remove_file(path).with_context(|| what("replace"))?;
        }
        let partial = partial_path(path);
        let f = File::create(&partial).with_context(|| what("create"))?;
        Ok(JsonLines {
            shown: path.to_path_buf(),
            rename: Some((partial, path.to_path_buf())),
            w: Box::new(f),
        })
    }

    /// Writes the record of one frame and flushes it.
    pub fn write(&mut self, row: &ResultRow, note: Option<&str>) -> anyhow::Result<()> {
        let mut line = result_json(row, note);
        line.push('\n');
        let shown = &self.shown;
        let what = || format!("--jsonl {}: cannot write the output", shown.display());
        self.w.write_all(line.as_bytes()).with_context(what)?;
        self.w.flush().with_context(what)
    }

    /// The run completed: a file gets its final name.
    pub fn finish(self) -> anyhow::Result<()> {
        drop(self.w);
        if let Some((partial, path)) = &self.rename {
            std::fs::rename(partial, path).with_context(|| {
                format!("--jsonl {}: cannot finish the output file", path.display())
            })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gp-outputs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).ok();
        d
    }

    #[test]
    fn every_log_row_is_on_disk_as_soon_as_it_is_written() {
        let d = temp_dir("log");
        let p = d.join("notes.csv");
        let mut log = NotesLog::create(&p).ok();
        let on_disk = || std::fs::read_to_string(&p).unwrap_or_default();
        assert_eq!(on_disk().lines().count(), 1, "the header");
        if let Some(l) = log.as_mut() {
            assert!(l
                .write_row(&["0", "none", "STANDBY", "", "", "no match"])
                .is_ok());
        }
        // Still open (as when the process is killed now): the row is in the file.
        assert_eq!(on_disk().lines().count(), 2, "{:?}", on_disk());
        drop(log);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_output_that_is_an_input_is_refused_naming_both() {
        let d = temp_dir("inputs");
        let tel = d.join("telemetry.csv");
        std::fs::write(&tel, "x").ok();
        let inputs = vec![(tel.clone(), "the scenario's telemetry.csv".to_string())];
        // The same file by another spelling.
        let other = d.join(".").join("telemetry.csv");
        let err = check_outputs(&[("--out", &other)], &inputs)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("--out"), "{err}");
        assert!(err.contains("output path"), "{err}");
        assert!(err.contains("the scenario's telemetry.csv"), "{err}");
        let fresh = d.join("results.csv");
        assert!(check_outputs(&[("--out", &fresh)], &inputs).is_ok());
        let err = check_outputs(&[("--out", &fresh), ("--log", &fresh)], &inputs)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains("--log") && err.contains("--out"), "{err}");
        let frame = d.join("000000.png");
        let inputs = vec![(frame, "frame 0".to_string())];
        assert!(check_annotate_dir(&d, &inputs).is_err());
        assert!(check_annotate_dir(&d.join("review"), &inputs).is_ok());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn annotate_takes_an_mp4_or_a_directory_and_refuses_the_rest() {
        let d = temp_dir("annotate");
        let t = |p: &Path| annotate_target(p).map_err(|e| format!("{e:#}"));
        assert_eq!(t(&d.join("a.mp4")), Ok(AnnotateTarget::Mp4));
        assert_eq!(t(&d.join("A.MP4")), Ok(AnnotateTarget::Mp4));
        assert_eq!(t(&d.join("review")), Ok(AnnotateTarget::Dir));
        assert_eq!(t(&d), Ok(AnnotateTarget::Dir));
        // An existing directory with a dot in its name is a directory.
        let dotted = d.join("run.1");
        std::fs::create_dir_all(&dotted).ok();
        assert_eq!(t(&dotted), Ok(AnnotateTarget::Dir));
        for bad in ["a.avi", "b.mkv", "c.webm", "d.png"] {
            let p = d.join(bad);
            let err = t(&p).err().unwrap_or_default();
            assert!(err.contains("--annotate"), "{err}");
            assert!(err.contains(&*p.to_string_lossy()), "{err}");
            assert!(err.contains(".mp4"), "{err}");
        }
        // An existing file without an extension is not a directory.
        let file = d.join("plain");
        std::fs::write(&file, "x").ok();
        assert!(t(&file).is_err());
        assert_eq!(
            t(Path::new("rtp://127.0.0.1:5600")),
            Ok(AnnotateTarget::Rtp("rtp://127.0.0.1:5600".into()))
        );
        let err = t(Path::new("rtp://127.0.0.1")).err().unwrap_or_default();
        assert!(err.contains("--annotate rtp://127.0.0.1"), "{err}");
        assert!(err.contains("no port"), "{err}");
        let err = t(Path::new("udp://127.0.0.1:5600"))
            .err()
            .unwrap_or_default();
        assert!(err.contains("--annotate udp://127.0.0.1:5600"), "{err}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
