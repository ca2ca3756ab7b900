//! X-Plane's UDP data output ("Data Output" → "Send network data output").
//!
//! A packet is the four bytes `DATA`, one more byte (X-Plane puts an internal
//! index there), then records of 36 bytes: a little-endian `i32` record index
//! and eight little-endian `f32` values. `-999` marks an unused value.
//!
//! Records used (X-Plane 11/12 numbering):
//! - 17 "pitch, roll, & headings": pitch °, roll °, true heading °, magnetic heading °.
//! - 20 "latitude, longitude, & altitude": lat °, lon °, altitude ft MSL, ...
//! - 3 "speeds" (optional): the fourth value is true ground speed, knots.
//! - 18 "angle of attack, sideslip, & paths" (optional): the third value is the
//!   horizontal flight path (track over ground), °.
//!
//! Other records are skipped. Parsing never panics: a short or malformed
//! packet gives an [`XPlaneError`] that says what is wrong.

/// Metres per foot.
const FT: f64 = 0.3048;
/// Metres per second per knot.
const KT: f64 = 1852.0 / 3600.0;
/// Bytes in one record.
const RECORD: usize = 36;

/// The values of one DATA packet that glidepath uses (each when present and valid).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct XPlaneData {
    /// Pitch, degrees (record 17).
    pub pitch_deg: Option<f64>,
    /// Roll, degrees (record 17).
    pub roll_deg: Option<f64>,
    /// True heading, degrees (record 17).
    pub heading_deg: Option<f64>,
    /// Latitude, degrees (record 20).
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (record 20).
    pub lon_deg: Option<f64>,
    /// Altitude above mean sea level, metres (record 20, sent in feet).
    pub alt_m: Option<f64>,
    /// Ground speed, m/s (record 3, sent in knots).
    pub ground_speed_mps: Option<f64>,
    /// Track over ground, degrees (record 18).
    pub track_deg: Option<f64>,
}

/// Why a packet was not understood.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum XPlaneError {
    /// Fewer than 5 bytes or not starting with `DATA`.
    #[error("not an X-Plane DATA packet ({len} bytes, starts {start:?})")]
    NotData {
        /// Packet length.
        len: usize,
        /// The first bytes, lossy text.
        start: String,
    },
    /// The body is not a whole number of 36-byte records.
    #[error("DATA packet body of {body} bytes is not a multiple of 36")]
    BadLength {
        /// Body length after the 5-byte header.
        body: usize,
    },
    /// A value that cannot be right.
    #[error("record {record}: {field} = {value} is impossible")]
    BadValue {
        /// Record index.
        record: i32,
        /// Field name.
        field: &'static str,
        /// The value.
        value: f64,
    },
    /// The packet held none of the records glidepath reads.
    #[error("DATA packet has none of records 3, 17, 18, 20 (has {0:?})")]
    NothingUseful(Vec<i32>),
}

fn unused(v: f32) -> bool {
    (v + 999.0).abs() < 1e-3
}

fn value(
    rec: i32,
    vals: &[f32; 8],
    i: usize,
    field: &'static str,
    range: std::ops::RangeInclusive<f64>,
) -> Result<Option<f64>, XPlaneError> {
    let v = vals[i];
    if unused(v) {
        return Ok(None);
    }
    let v = f64::from(v);
    if !v.is_finite() || !range.contains(&v) {
        return Err(XPlaneError::BadValue {
            record: rec,
            field,
            value: v,
        });
    }
    Ok(Some(v))
}

/// Parses one UDP packet.
pub fn parse_data_packet(bytes: &[u8]) -> Result<XPlaneData, XPlaneError> {
    if bytes.len() < 5 || &bytes[..4] != b"DATA" {
        return Err(XPlaneError::NotData {
            len: bytes.len(),
            start: String::from_utf8_lossy(&bytes[..bytes.len().min(5)]).into_owned(),
        });
    }
    let body = &bytes[5..];
    if body.len() % RECORD != 0 {
        return Err(XPlaneError::BadLength { body: body.len() });
    }
    let mut out = XPlaneData::default();
    let mut seen = Vec::new();
    let mut useful = false;
    for rec in body.chunks_exact(RECORD) {
        let idx = i32::from_le_bytes([rec[0], rec[1], rec[2], rec[3]]);
        let mut vals = [0f32; 8];
        for (k, v) in vals.iter_mut().enumerate() {
            let o = 4 + 4 * k;
            *v = f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]);
        }
        seen.push(idx);
        match idx {
            17 => {
                out.pitch_deg = value(idx, &vals, 0, "pitch", -90.0..=90.0)?;
                out.roll_deg = value(idx, &vals, 1, "roll", -180.0..=180.0)?;
                out.heading_deg = value(idx, &vals, 2, "true heading", -360.0..=720.0)?;
                useful = true;
            }
            20 => {
                out.lat_deg = value(idx, &vals, 0, "latitude", -90.0..=90.0)?;
                out.lon_deg = value(idx, &vals, 1, "longitude", -180.0..=180.0)?;
                out.alt_m =
                    value(idx, &vals, 2, "altitude ft", -2000.0..=200_000.0)?.map(|ft| ft * FT);
                useful = true;
            }
            3 => {
                out.ground_speed_mps =
                    value(idx, &vals, 3, "ground speed kt", 0.0..=2000.0)?.map(|kt| kt * KT);
                useful = true;
            }
            18 => {
                out.track_deg = value(idx, &vals, 2, "hpath", -360.0..=720.0)?;
                useful = true;
            }
            _ => {}
        }
    }
    if !useful {
        return Err(XPlaneError::NothingUseful(seen));
    }
    Ok(out)
}

/// Builds a DATA packet from `(record index, values)` pairs (for tests and simulators).
pub fn build_data_packet(records: &[(i32, [f32; 8])]) -> Vec<u8> {
    let mut out = Vec::with_capacity(5 + RECORD * records.len());
    out.extend_from_slice(b"DATA*");
    for (idx, vals) in records {
        out.extend_from_slice(&idx.to_le_bytes());
        for v in vals {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const U: f32 = -999.0;

    #[test]
    fn records_17_and_20_are_read_in_metres() {
        let p = build_data_packet(&[
            (17, [-2.5, 1.25, 254.0, 252.0, U, U, U, U]),
            (20, [51.5, -0.25, 1000.0, 900.0, 0.0, 1000.0, 51.0, -1.0]),
            (3, [80.0, 80.0, 82.0, 100.0, U, 92.0, 94.0, 115.0]),
            (18, [3.0, 1.0, 250.0, -3.0, U, U, U, 1.0]),
            (1, [0.0; 8]),
        ]);
        let d = parse_data_packet(&p).unwrap();
        assert_eq!(d.pitch_deg, Some(-2.5));
        assert_eq!(d.roll_deg, Some(1.25));
        assert_eq!(d.heading_deg, Some(254.0));
        assert_eq!(d.lat_deg, Some(51.5));
        assert_eq!(d.lon_deg, Some(-0.25));
        assert!((d.alt_m.unwrap() - 304.8).abs() < 1e-9);
        assert!((d.ground_speed_mps.unwrap() - 100.0 * 1852.0 / 3600.0).abs() < 1e-9);
        assert_eq!(d.track_deg, Some(250.0));
    }

    #[test]
    fn unused_values_are_absent() {
        let p = build_data_packet(&[(17, [U, U, U, U, U, U, U, U])]);
        let d = parse_data_packet(&p).unwrap();
        assert_eq!(d.pitch_deg, None);
        assert_eq!(d.heading_deg, None);
    }

    #[test]
    fn malformed_packets_are_errors_not_panics() {
        assert!(matches!(
            parse_data_packet(b""),
            Err(XPlaneError::NotData { len: 0, .. })
        ));
        assert!(matches!(
            parse_data_packet(b"RREF,xxxxxxx"),
            Err(XPlaneError::NotData { .. })
        ));
        let mut p = build_data_packet(&[(17, [0.0; 8])]);
        p.pop();
        assert_eq!(
            parse_data_packet(&p),
            Err(XPlaneError::BadLength { body: 35 })
        );
        let p = build_data_packet(&[(20, [123.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])]);
        assert!(matches!(
            parse_data_packet(&p),
            Err(XPlaneError::BadValue {
                record: 20,
                field: "latitude",
                ..
            })
        ));
        let p = build_data_packet(&[(17, [f32::NAN, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])]);
        assert!(matches!(
            parse_data_packet(&p),
            Err(XPlaneError::BadValue { field: "pitch", .. })
        ));
        let p = build_data_packet(&[(1, [0.0; 8]), (4, [0.0; 8])]);
        assert_eq!(
            parse_data_packet(&p),
            Err(XPlaneError::NothingUseful(vec![1, 4]))
        );
        // Random bytes after a valid header never panic.
        let mut junk = b"DATA@".to_vec();
        junk.extend((0..36u32 * 3).map(|i| (i.wrapping_mul(2_654_435_761) >> 24) as u8));
        let _ = parse_data_packet(&junk);
    }
}
