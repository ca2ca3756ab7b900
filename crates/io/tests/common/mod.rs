//! Helpers shared by the io error-message tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::fs;
use std::path::{Path, PathBuf};

use glidepath_io::IoError;

/// The telemetry.csv header of FORMATS.md.
pub const TELEMETRY_HEADER: &str = "frame,time_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg,ground_speed_mps,track_deg,landing_active";

/// Writes `text` to `dir/name` (making its folders) and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    if let Some(parent) = p.parent() {
        fs::create_dir_all(parent).unwrap();
    }
    fs::write(&p, text).unwrap();
    p
}

/// The message of the error `r` must be.
pub fn err_text<T: std::fmt::Debug>(r: Result<T, IoError>) -> String {
    r.expect_err("expected an error").to_string()
}

/// Asserts the message names the file, and each given fragment.
pub fn assert_msg(msg: &str, file: &str, parts: &[&str]) {
    assert!(msg.contains(file), "`{msg}` does not name {file}");
    for p in parts {
        assert!(msg.contains(p), "`{msg}` lacks `{p}`");
    }
}
