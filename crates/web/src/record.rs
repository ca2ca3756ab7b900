//! A [`FrameRecord`] as the JSON the operator view streams, and as the overlay
//! drawn on its frame.

use glidepath_io::Decision;
use glidepath_monitor::FrameRecord;
use glidepath_video::annotate::Overlay;
use serde_json::Value;

/// `STANDBY`, `LAND` or `ABORT`.
pub fn decision_word(d: Decision) -> &'static str {
    match d {
        Decision::Standby => "STANDBY",
        Decision::Land => "LAND",
        Decision::Abort => "ABORT",
    }
}

/// The decision named by a word (`"LAND"`, `"abort"`, …), if it is one.
pub fn parse_decision(word: &str) -> Option<Decision> {
    match word.to_ascii_uppercase().as_str() {
        "STANDBY" => Some(Decision::Standby),
        "LAND" => Some(Decision::Land),
        "ABORT" => Some(Decision::Abort),
        _ => None,
    }
}

/// The decision `extra` reports in place of the monitor's (its `"decision"`
/// field, when that is a decision word), else the monitor's own.
pub fn shown_decision(rec: &FrameRecord, extra: Option<&Value>) -> Decision {
    extra
        .and_then(|e| e.get("decision"))
        .and_then(Value::as_str)
        .and_then(parse_decision)
        .unwrap_or(rec.decision)
}

/// The JSON object of one published record.
///
/// Fields: `seq` (1, 2, … in publishing order), `frame`, `time_s`, `decision`
/// (the decision shown: the monitor's, or the one `extra` reports, e.g. after
/// the live loop's fail-safe rules), `monitor_decision`, `active`, `detected`,
/// `source` (`detect`/`track`/`none`), `counter`, `confidence`, `distance_m`
/// (null when unknown), `height_m`, `bbox`, `corners`, `reference`,
/// `inliers`, `matches`, `ms`, `gate_passed`, `pose` (the vision-only
/// position, `along_m`/`lateral_m`/`height_m`/`glide_deviation_deg`, or null), `static_point`,
/// `flight_path_point`, `note`, and `image` (whether a frame came with it).
/// The other fields of an `extra` object are added (a field the record already
/// has is not replaced). Non-finite numbers become null.
pub fn record_value(rec: &FrameRecord, seq: u64, image: bool, extra: Option<&Value>) -> Value {
    let shown = shown_decision(rec, extra);
    let mut v = serde_json::json!({
        "seq": seq,
        "frame": rec.frame,
        "time_s": rec.time_s,
        "decision": decision_word(shown),
        "monitor_decision": decision_word(rec.decision),
        "active": rec.active,
        "detected": rec.detected,
        "source": rec.source,
        "counter": rec.counter,
        "confidence": rec.confidence,
        "distance_m": (rec.distance_m >= 0.0).then_some(rec.distance_m),
        "height_m": rec.height_m,
        "bbox": rec.bbox,
        "corners": rec.corners,
        "reference": rec.reference,
        "inliers": rec.inliers,
        "matches": rec.matches,
        "ms": rec.ms,
        "gate_passed": rec.gate_passed,
        "pose": rec.pose,
        "static_point": rec.static_point,
        "flight_path_point": rec.flight_path_point,
        "note": rec.note,
        "image": image,
    });
    if let (Some(Value::Object(extra)), Value::Object(obj)) = (extra, &mut v) {
        for (k, val) in extra {
            if !obj.contains_key(k) {
                obj.insert(k.clone(), val.clone());
            }
        }
    }
    v
}

/// The overlay drawn on a published frame: as `glidepath run --annotate` draws
/// it, with the decision shown and the reason for it (`extra`'s `"reason"`).
pub fn overlay_for(rec: &FrameRecord, extra: Option<&Value>) -> Overlay {
    let mut text = Vec::new();
    if let (Some(r), Some(i)) = (rec.reference, rec.inliers) {
        text.push(format!("REF {r} INLIERS {i}"));
    }
    if rec.gate_passed {
        text.push("GATE PASSED: DECISION FROZEN".into());
    }
    if let Some(reason) = extra.and_then(|e| e.get("reason")).and_then(Value::as_str) {
        text.push(reason.to_string());
    }
    if let Some(n) = &rec.note {
        text.push(n.clone());
    }
    Overlay {
        corners: rec.corners,
        bbox: rec.bbox,
        static_point: Some(rec.static_point),
        flight_path_point: rec.flight_path_point,
        source: rec.source,
        counter: rec.counter,
        decision: shown_decision(rec, extra),
        distance_m: (rec.distance_m >= 0.0).then_some(rec.distance_m),
        text,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidepath_io::Source;

    fn rec() -> FrameRecord {
        FrameRecord {
            frame: 7,
            time_s: 0.7,
            active: true,
            detected: true,
            bbox: Some([1.0, 2.0, 30.0, 40.0]),
            corners: None,
            source: Source::Track,
            ms: 12.5,
            counter: 3,
            decision: Decision::Land,
            reference: Some(0),
            inliers: Some(20),
            matches: Some(25),
            confidence: 0.8,
            distance_m: -1.0,
            height_m: Some(55.0),
            static_point: [10.0, 20.0],
            flight_path_point: None,
            gate_passed: false,
            pose: None,
            note: None,
        }
    }

    #[test]
    fn fields_and_unknown_distance() {
        let v = record_value(&rec(), 4, true, None);
        assert_eq!(v["seq"], 4);
        assert_eq!(v["frame"], 7);
        assert_eq!(v["decision"], "LAND");
        assert_eq!(v["monitor_decision"], "LAND");
        assert_eq!(v["source"], "track");
        assert_eq!(v["counter"], 3);
        assert_eq!(v["height_m"], 55.0);
        assert!(v["distance_m"].is_null());
        assert_eq!(v["image"], true);
        assert_eq!(v["bbox"][2], 30.0);
    }

    #[test]
    fn extra_reports_the_decision_and_adds_fields_without_replacing() {
        let extra = serde_json::json!({
            "decision": "STANDBY",
            "reason": "telemetry stale",
            "counter": 99,
            "latency_ms": 40.0,
        });
        let v = record_value(&rec(), 1, false, Some(&extra));
        assert_eq!(v["decision"], "STANDBY");
        assert_eq!(v["monitor_decision"], "LAND");
        assert_eq!(v["reason"], "telemetry stale");
        assert_eq!(v["latency_ms"], 40.0);
        assert_eq!(v["counter"], 3, "the record's own field stays");
        let o = overlay_for(&rec(), Some(&extra));
        assert_eq!(o.decision, Decision::Standby);
        assert!(o.text.iter().any(|t| t == "telemetry stale"));
        // A decision field that is no decision word leaves the monitor's.
        let junk = serde_json::json!({"decision": 5});
        assert_eq!(shown_decision(&rec(), Some(&junk)), Decision::Land);
    }

    #[test]
    fn non_finite_numbers_become_null() {
        let mut r = rec();
        r.confidence = f64::NAN;
        r.time_s = f64::INFINITY;
        let v = record_value(&r, 1, false, None);
        assert!(v["confidence"].is_null());
        assert!(v["time_s"].is_null());
        assert!(serde_json::to_string(&v).is_ok());
    }
}
