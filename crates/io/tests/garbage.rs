#![allow(clippy::unwrap_used, clippy::expect_used)]
//! No reader panics on arbitrary input.

use std::path::Path;

use glidepath_io::*;
use proptest::prelude::*;

fn csvish() -> impl Strategy<Value = Vec<u8>> {
    // Mostly CSV-like text built from plausible pieces, sometimes raw bytes.
    let piece = prop_oneof![
        Just("frame".to_string()),
        Just("distance_m".to_string()),
        Just("visible".to_string()),
        Just("detected".to_string()),
        Just("x0".to_string()),
        Just("-1".to_string()),
        Just("NaN".to_string()),
        Just("1e400".to_string()),
        Just("".to_string()),
        Just(",".to_string()),
        Just("\n".to_string()),
        Just("\"".to_string()),
        Just("c0u".to_string()),
        Just("LAND".to_string()),
        Just("detect".to_string()),
        "[0-9]{1,3}",
        "-?[0-9]{1,2}\\.[0-9]",
        "\\PC{0,4}",
    ];
    prop_oneof![
        prop::collection::vec(piece, 0..60).prop_map(|v| v.concat().into_bytes()),
        prop::collection::vec(any::<u8>(), 0..200),
    ]
}

fn header_plus_rows() -> impl Strategy<Value = Vec<u8>> {
    let header = prop_oneof![
        Just(RESULT_COLUMNS.join(",")),
        Just(TRUTH_COLUMNS.join(",")),
        Just(TELEMETRY_COLUMNS.join(",")),
        Just(format!(
            "{},{}",
            TRUTH_COLUMNS.join(","),
            CORNER_COLUMNS.join(",")
        )),
    ];
    (header, csvish()).prop_map(|(h, body)| {
        let mut v = h.into_bytes();
        v.push(b'\n');
        v.extend(body);
        v
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn csv_readers_never_panic(bytes in prop_oneof![csvish(), header_plus_rows()]) {
        let p = Path::new("garbage.csv");
        let _ = parse_truth(&bytes[..], p);
        let _ = parse_results(&bytes[..], p);
        let _ = parse_telemetry(&bytes[..], p);
    }

    #[test]
    #[allow(clippy::ignored_unit_patterns)]
    fn json_readers_never_panic(text in "\\PC{0,80}", key in prop_oneof![Just("width"), Just("references"), Just("corners"), Just("lat")]) {
        let d = tempfile::tempdir().unwrap();
        for body in [text.clone(), format!("{{\"{key}\": {text}}}"), format!("{{\"references\": [{{\"file\": \"x\", \"{key}\": {text}}}]}}")] {
            let p = d.path().join("f.json");
            std::fs::write(&p, &body).unwrap();
            let _ = read_camera(&p);
            let _ = read_runway(&p);
            let _ = read_references_json(&p);
            let _ = read_scenario_info(&p);
        }
    }
}
