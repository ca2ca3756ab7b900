#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Every bad input gives an error that names the file, the line and the field.

use std::fs;
use std::path::Path;

use glidepath_io::*;

mod common;
use common::{assert_msg, err_text, write, TELEMETRY_HEADER};

const TRUTH_HEADER: &str = "frame,distance_m,visible,area_px,x0,y0,x1,y1,lateral_m,on_track";
const RESULT_HEADER: &str = "frame,detected,x0,y0,x1,y1,source,ms,counter,decision";

// ---------- missing file / column ----------

#[test]
fn missing_file_names_the_file() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("truth.csv");
    assert_msg(&err_text(read_truth(&p)), "truth.csv", &[]);
    assert_msg(
        &err_text(read_camera(&d.path().join("camera.json"))),
        "camera.json",
        &[],
    );
    assert_msg(
        &err_text(read_references(&d.path().join("refs"))),
        "references.json",
        &[],
    );
}

#[test]
fn missing_column() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "truth.csv",
        "frame,distance_m,visible,area_px,x0,y0,x1,y1,on_track\n0,5,1,100,1,1,5,5,1\n",
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "truth.csv",
        &["line 1", "missing column `lateral_m`"],
    );
    let p = write(
        d.path(),
        "results.csv",
        "frame,detected,x0,y0,x1,y1,source,ms,counter\n",
    );
    assert_msg(
        &err_text(read_results(&p)),
        "results.csv",
        &["line 1", "`decision`"],
    );
    let p = write(d.path(), "telemetry.csv", "");
    assert_msg(
        &err_text(read_telemetry(&p)),
        "telemetry.csv",
        &["missing column `frame`"],
    );
    // A partial set of corner columns.
    let p = write(d.path(), "t2.csv", &format!("{TRUTH_HEADER},c0u,c0v\n"));
    assert_msg(
        &err_text(read_truth(&p)),
        "t2.csv",
        &["missing column `c1u"],
    );
}

#[test]
fn missing_json_field() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "camera.json",
        "{\n \"width\": 160,\n \"height\": 120,\n \"fx\": 100,\n \"cx\": 80, \"cy\": 60}\n",
    );
    assert_msg(
        &err_text(read_camera(&p)),
        "camera.json",
        &["line 1", "field `fy`", "missing"],
    );
    let p = write(
        d.path(),
        "runway.json",
        RUNWAY
            .replace("-1.003, \"alt_m\"", "-1.003, \"altitude\"")
            .as_str(),
    );
    assert_msg(
        &err_text(read_runway(&p)),
        "runway.json",
        &["field `landing_point.alt_m`", "missing", "line 4"],
    );
}

// ---------- non-numeric / NaN ----------

#[test]
fn non_numeric_and_nan_values() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "truth.csv",
        &format!("{TRUTH_HEADER}\n0,1200,1,100,1,1,5,5,0,1\n1,abc,1,100,1,1,5,5,0,1\n"),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "truth.csv",
        &["line 3", "field `distance_m`", "not a number: `abc`"],
    );
    let p = write(
        d.path(),
        "truth2.csv",
        &format!("{TRUTH_HEADER}\n0,1200,1,100,1,1,5,5,NaN,1\n"),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "truth2.csv",
        &["line 2", "field `lateral_m`", "NaN"],
    );
    let p = write(
        d.path(),
        "r.csv",
        &format!("{RESULT_HEADER}\n0,1,1,1,5,5,detect,inf,0,LAND\n"),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "r.csv",
        &["line 2", "field `ms`", "not finite"],
    );
    let p = write(
        d.path(),
        "r2.csv",
        &format!("{RESULT_HEADER}\n0,yes,1,1,5,5,detect,3,0,LAND\n"),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "r2.csv",
        &["line 2", "field `detected`", "expected 0 or 1"],
    );
    let p = write(
        d.path(),
        "r3.csv",
        &format!("{RESULT_HEADER}\n0,1,1,1,5,5,sift,3,0,LAND\n"),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "r3.csv",
        &["field `source`", "`sift`"],
    );
    let p = write(
        d.path(),
        "r4.csv",
        &format!("{RESULT_HEADER}\n0,1,1,1,5,5,track,3,0,MAYBE\n"),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "r4.csv",
        &["field `decision`", "`MAYBE`"],
    );
    let p = write(
        d.path(),
        "t.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,51.0,-1.0,,0,0,254,30,254,1\n"),
    );
    assert_msg(
        &err_text(read_telemetry(&p)),
        "t.csv",
        &["line 2", "field `alt_m`", "empty"],
    );
    let p = write(
        d.path(),
        "camera.json",
        "{\"width\": 160, \"height\": 120,\n\"fx\": \"wide\", \"fy\": 100, \"cx\": 80, \"cy\": 60}",
    );
    assert_msg(
        &err_text(read_camera(&p)),
        "camera.json",
        &["line 2", "field `fx`", "expected a number"],
    );
    let p = write(
        d.path(),
        "c2.json",
        "{\"width\": 160, \"height\": 120, \"fx\": NaN, \"fy\": 100, \"cx\": 80, \"cy\": 60}",
    );
    assert_msg(
        &err_text(read_camera(&p)),
        "c2.json",
        &["line 1", "invalid JSON"],
    );
    let p = write(
        d.path(),
        "c3.json",
        "{\"width\": -160, \"height\": 120, \"fx\": 1, \"fy\": 100, \"cx\": 80, \"cy\": 60}",
    );
    assert_msg(&err_text(read_camera(&p)), "c3.json", &["field `width`"]);
}

#[test]
fn wrong_field_count() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "truth.csv",
        &format!("{TRUTH_HEADER}\n0,1200,1,100,1,1,5,5,0\n"),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "truth.csv",
        &["line 2", "9 fields", "10"],
    );
}

// ---------- frame sequence ----------

#[test]
fn frames_out_of_order_missing_duplicated() {
    let d = tempfile::tempdir().unwrap();
    let row = |f: u64| format!("{f},1200,1,100,1,1,5,5,0,1\n");
    let p = write(
        d.path(),
        "dup.csv",
        &format!("{TRUTH_HEADER}\n{}{}{}", row(0), row(1), row(1)),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "dup.csv",
        &["line 4", "field `frame`", "frame 1 is duplicated"],
    );
    let p = write(
        d.path(),
        "ooo.csv",
        &format!("{TRUTH_HEADER}\n{}{}{}", row(0), row(2), row(1)),
    );
    // 0 then 2: frame 1 missing comes first.
    assert_msg(
        &err_text(read_truth(&p)),
        "ooo.csv",
        &["line 3", "frame 1 is missing"],
    );
    let p = write(
        d.path(),
        "start.csv",
        &format!("{TRUTH_HEADER}\n{}", row(3)),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "start.csv",
        &["line 2", "frames 0..2 are missing"],
    );
    // Results may have gaps but not go back or repeat.
    let r = |f: u64| format!("{f},1,1,1,5,5,detect,3,0,LAND\n");
    let p = write(
        d.path(),
        "gap.csv",
        &format!("{RESULT_HEADER}\n{}{}", r(0), r(5)),
    );
    assert_eq!(read_results(&p).unwrap().len(), 2);
    let p = write(
        d.path(),
        "back.csv",
        &format!("{RESULT_HEADER}\n{}{}{}", r(0), r(5), r(3)),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "back.csv",
        &["line 4", "frame 3 is out of order (comes after frame 5)"],
    );
    let p = write(
        d.path(),
        "rdup.csv",
        &format!("{RESULT_HEADER}\n{}{}", r(2), r(2)),
    );
    assert_msg(
        &err_text(read_results(&p)),
        "rdup.csv",
        &["line 3", "frame 2 is duplicated"],
    );
    // Telemetry: time must not go back.
    let t = |f: u64, ts: f64| format!("{f},{ts},51.0,-1.0,100,0,0,254,30,254,1\n");
    let p = write(
        d.path(),
        "tel.csv",
        &format!("{TELEMETRY_HEADER}\n{}{}", t(0, 1.0), t(1, 0.5)),
    );
    assert_msg(
        &err_text(read_telemetry(&p)),
        "tel.csv",
        &["line 3", "field `time_s`", "time goes back"],
    );
}

#[test]
fn frame_images_missing_or_duplicated() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("frames");
    fs::create_dir_all(&f).unwrap();
    let img = image::RgbImage::new(4, 3);
    img.save(f.join("000000.png")).unwrap();
    img.save(f.join("000002.png")).unwrap();
    assert_msg(
        &err_text(list_frames(&f)),
        "000002.png",
        &["frame 1 is missing"],
    );
    img.save(f.join("000001.png")).unwrap();
    assert_eq!(list_frames(&f).unwrap().len(), 3);
    img.save(f.join("000001.jpg")).unwrap();
    assert_msg(
        &err_text(list_frames(&f)),
        "000001",
        &["frame 1 is duplicated"],
    );
}

// ---------- latitude / longitude ----------

#[test]
fn latitude_and_longitude_out_of_range() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "tel.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,91.5,-1.0,100,0,0,254,30,254,1\n"),
    );
    assert_msg(
        &err_text(read_telemetry(&p)),
        "tel.csv",
        &["line 2", "field `lat_deg`", "outside ±90"],
    );
    let p = write(
        d.path(),
        "tel2.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,51,-181,100,0,0,254,30,254,1\n"),
    );
    assert_msg(
        &err_text(read_telemetry(&p)),
        "tel2.csv",
        &["field `lon_deg`", "outside ±180"],
    );
    let p = write(
        d.path(),
        "runway.json",
        &RUNWAY.replace("\"lat\": 51.001", "\"lat\": -95"),
    );
    assert_msg(
        &err_text(read_runway(&p)),
        "runway.json",
        &["line 3", "field `end.lat`", "outside ±90"],
    );
}

const RUNWAY: &str = r#"{"name": "TEST 25",
 "threshold": {"lat": 51.0, "lon": -1.0, "alt_m": 12.5},
 "end": {"lat": 51.001, "lon": -1.02, "alt_m": 12.5},
 "landing_point": {"lat": 51.0001, "lon": -1.003, "alt_m": 12.5},
 "width_m": 30, "length_m": 1800, "heading_deg": 254}"#;

// ---------- references ----------

#[test]
fn reference_unreadable_and_corners() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    fs::create_dir_all(&refs).unwrap();
    image::RgbImage::new(8, 6).save(refs.join("a.png")).unwrap();
    fs::write(refs.join("bad.png"), b"not a png at all").unwrap();
    let good = "{\"references\": [\n  {\"file\": \"a.png\", \"distance_m\": 900,\n   \"corners\": [[0,0],[1,0],[1,1],[0,1]]}\n]}";
    write(&refs, "references.json", good);
    let r = read_references(&refs).unwrap();
    assert_eq!(
        r.references[0].corners,
        Some([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    );

    write(
        &refs,
        "references.json",
        "{\"references\": [\n  {\"file\": \"a.png\"},\n  {\"file\": \"bad.png\"}\n]}",
    );
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &[
            "line 3",
            "field `references[1].file`",
            "bad.png",
            "cannot decode",
        ],
    );
    write(
        &refs,
        "references.json",
        "{\"references\": [\n  {\"file\": \"gone.png\"}\n]}",
    );
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &["line 2", "references[0].file", "gone.png"],
    );
    write(&refs, "references.json", "{\"references\": [\n  {\"file\": \"a.png\"},\n  {\"file\": \"a.png\",\n   \"corners\": [[0,0],[1,0],[1,1]]}\n]}");
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &[
            "line 4",
            "field `references[1].corners`",
            "expected 4 points",
            "found 3",
        ],
    );
    write(
        &refs,
        "references.json",
        "{\"references\": [{\"file\": \"a.png\", \"corners\": [[0,0],[1,0],[1,1],[0]]}]}",
    );
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &["references[0].corners", "point 3"],
    );
    write(&refs, "references.json", "{\"references\": []}");
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &["field `references`", "no reference"],
    );
}

// ---------- image size ----------

fn make_scenario(dir: &Path, frame_size: (u32, u32)) {
    write(
        dir,
        "camera.json",
        "{\"width\": 16, \"height\": 12, \"fx\": 20, \"fy\": 20, \"cx\": 8, \"cy\": 6}",
    );
    let refs = dir.join("refs");
    fs::create_dir_all(&refs).unwrap();
    image::RgbImage::new(16, 12)
        .save(refs.join("r.png"))
        .unwrap();
    write(
        &refs,
        "references.json",
        "{\"references\": [{\"file\": \"r.png\"}]}",
    );
    let frames = dir.join("frames");
    fs::create_dir_all(&frames).unwrap();
    image::RgbImage::new(16, 12)
        .save(frames.join("000000.png"))
        .unwrap();
    image::RgbImage::new(frame_size.0, frame_size.1)
        .save(frames.join("000001.png"))
        .unwrap();
}

#[test]
fn image_size_differs_from_camera() {
    let d = tempfile::tempdir().unwrap();
    make_scenario(d.path(), (20, 12));
    let msg = err_text(Scenario::open(d.path()));
    assert_msg(&msg, "000001.png", &["20x12", "camera.json", "16x12"]);
}

#[test]
fn scenario_opens_and_checks_telemetry_count() {
    let d = tempfile::tempdir().unwrap().keep();
    let d = d.join("approach_rain_3");
    fs::create_dir_all(&d).unwrap();
    make_scenario(&d, (16, 12));
    let s = Scenario::open(&d).unwrap();
    assert_eq!(s.image_count(), Some(2));
    assert_eq!(s.info.label, "difficult");
    assert_eq!(s.camera.static_point, [8.0, 6.0]);
    let img = s.load_frame_image(&d.join("frames/000001.png")).unwrap();
    assert_eq!(img.dimensions(), (16, 12));
    write(
        &d,
        "telemetry.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,51,-1,100,0,0,254,30,254,1\n"),
    );
    assert_msg(
        &err_text(Scenario::open(&d)),
        "telemetry.csv",
        &["1 rows", "2 frames"],
    );
    write(
        &d,
        "scenario.json",
        "{\"label\": \"Cross landing\", \"seed\": 7}",
    );
    fs::remove_file(d.join("telemetry.csv")).unwrap();
    let s = Scenario::open(&d).unwrap();
    assert_eq!(s.info.label, "crosswind");
    assert_eq!(s.info.seed, Some(7));
    write(&d, "scenario.json", "{\"seed\": -7}");
    assert_msg(
        &err_text(Scenario::open(&d)),
        "scenario.json",
        &["field `seed`"],
    );
    fs::remove_dir_all(d.parent().unwrap()).unwrap();
}

// ---------- round trips ----------

#[test]
fn truth_and_results_round_trip_with_missing_boxes() {
    let d = tempfile::tempdir().unwrap();
    let truth = vec![
        TruthRow {
            frame: 0,
            distance_m: 1234.5,
            visible: true,
            area_px: 812.0,
            bbox: Some([1.5, 2.0, 30.25, 40.0]),
            lateral_m: -3.5,
            on_track: true,
            corners: Some([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0]]),
        },
        TruthRow {
            frame: 1,
            distance_m: -1.0,
            visible: false,
            area_px: 0.0,
            bbox: None,
            lateral_m: 0.1,
            on_track: false,
            corners: None,
        },
    ];
    let p = d.path().join("truth.csv");
    write_truth(&p, &truth).unwrap();
    assert!(fs::read_to_string(&p)
        .unwrap()
        .contains("1,-1,0,0,-1,-1,-1,-1,"));
    // truth.csv keeps -1 for unknown corners (only results.csv leaves them empty).
    assert!(fs::read_to_string(&p)
        .unwrap()
        .lines()
        .any(|l| l.ends_with(",0.1,0,-1,-1,-1,-1,-1,-1,-1,-1")));
    assert_eq!(read_truth(&p).unwrap(), truth);

    let results = vec![
        ResultRow {
            frame: 0,
            detected: true,
            bbox: Some([1.0, 2.0, 3.0, 4.0]),
            source: Source::Detect,
            ms: 12.75,
            counter: 3,
            decision: Decision::Land,
            corners: None,
            reference: Some(2),
            inliers: Some(40),
            pose: Some(PoseEstimate {
                along_m: 812.5,
                lateral_m: -3.25,
                height_m: 42.0,
                glide_deviation_deg: 0.125,
            }),
            time_s: Some(0.25),
        },
        ResultRow {
            frame: 2,
            detected: false,
            bbox: None,
            source: Source::None,
            ms: 0.5,
            counter: -1,
            decision: Decision::Abort,
            corners: Some([[0.0; 2]; 4]),
            reference: None,
            inliers: None,
            pose: None,
            time_s: None,
        },
    ];
    let p = d.path().join("results.csv");
    write_results(&p, &results).unwrap();
    assert_eq!(read_results(&p).unwrap(), results);

    let tel = vec![TelemetryRow {
        frame: 0,
        time_s: 0.0,
        lat_deg: 51.1,
        lon_deg: -1.2,
        alt_m: 300.0,
        roll_deg: 1.0,
        pitch_deg: -3.0,
        heading_deg: 254.0,
        ground_speed_mps: 28.0,
        track_deg: 250.0,
        landing_active: true,
    }];
    let p = d.path().join("telemetry.csv");
    write_telemetry(&p, &tel).unwrap();
    assert_eq!(read_telemetry(&p).unwrap(), tel);
}

#[test]
fn csv_accepts_any_column_order_and_extra_columns() {
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "truth.csv", "on_track,lateral_m,y1,x1,y0,x0,area_px,visible,distance_m,frame,camera_yaw\n1,0.5,40,30,20,10,200,1,950,0,3.2\n0,0,-1,-1,-1,-1,0,0,-1,1,3.1\n");
    let t = read_truth(&p).unwrap();
    assert_eq!(t[0].bbox, Some([10.0, 20.0, 30.0, 40.0]));
    assert_eq!(t[0].distance_m, 950.0);
    assert!(t[0].on_track && t[0].visible);
    assert_eq!(t[1].bbox, None);
    // Whitespace around values and a BOM are tolerated.
    let p = write(
        d.path(),
        "r.csv",
        &format!("\u{feff}{RESULT_HEADER},reference\n 0 , 1 ,1,1,5,5, Track ,3,0, land ,-1\n"),
    );
    let r = read_results(&p).unwrap();
    assert_eq!(r[0].source, Source::Track);
    assert_eq!(r[0].decision, Decision::Land);
    assert_eq!(r[0].reference, None);
}

#[test]
fn json_round_trips() {
    let d = tempfile::tempdir().unwrap();
    let cam = Camera {
        width: 160,
        height: 120,
        fx: 150.0,
        fy: 150.0,
        cx: 80.0,
        cy: 60.0,
        static_point: [80.0, 70.0],
        distortion: Some([0.1, 0.0, 0.0, 0.0, 0.0]),
    };
    let p = d.path().join("camera.json");
    write_camera(&p, &cam).unwrap();
    assert_eq!(read_camera(&p).unwrap(), cam);
    let p = write(d.path(), "runway.json", RUNWAY);
    let rw = read_runway(&p).unwrap();
    let p2 = d.path().join("runway2.json");
    write_runway(&p2, &rw).unwrap();
    assert_eq!(read_runway(&p2).unwrap(), rw);
    let info = ScenarioInfo {
        label: "clear".into(),
        profile: Some("standard".into()),
        weather: None,
        seed: Some(3),
    };
    let p = d.path().join("scenario.json");
    write_scenario_info(&p, &info).unwrap();
    assert_eq!(read_scenario_info(&p).unwrap(), info);
}

#[test]
fn bad_box() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "truth.csv",
        &format!("{TRUTH_HEADER}\n0,1200,1,100,10,1,5,5,0,1\n"),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "truth.csv",
        &["line 2", "field `x1`", "less than x0"],
    );
    let p = write(
        d.path(),
        "t2.csv",
        &format!("{TRUTH_HEADER}\n0,-5,1,100,1,1,5,5,0,1\n"),
    );
    assert_msg(
        &err_text(read_truth(&p)),
        "t2.csv",
        &["field `distance_m`", "negative"],
    );
}

#[test]
fn pose_columns_come_as_a_set_and_must_be_numbers() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("results.csv");
    let head = "frame,detected,x0,y0,x1,y1,source,ms,counter,decision";
    // Three of the four pose columns: the missing one is named.
    fs::write(
        &p,
        format!("{head},pose_along_m,pose_lateral_m,pose_height_m\n0,0,-1,-1,-1,-1,none,1,0,ABORT,1,2,3\n"),
    )
    .unwrap();
    let e = read_results(&p).unwrap_err().to_string();
    assert!(e.contains("pose_glide_dev_deg"), "{e}");
    // A non-number in a pose cell names the field and the line.
    fs::write(
        &p,
        format!("{head},pose_along_m,pose_lateral_m,pose_height_m,pose_glide_dev_deg\n0,0,-1,-1,-1,-1,none,1,0,ABORT,,,,\n1,0,-1,-1,-1,-1,none,1,0,ABORT,1,x,3,4\n"),
    )
    .unwrap();
    let e = read_results(&p).unwrap_err().to_string();
    assert!(e.contains("pose_lateral_m") && e.contains("line 3"), "{e}");
}

// ---------- missing values ----------

#[test]
fn a_missing_value_is_an_empty_cell_except_the_box_which_stays_minus_one() {
    let d = tempfile::tempdir().unwrap();
    let row = ResultRow {
        frame: 0,
        detected: false,
        bbox: None,
        source: Source::None,
        ms: 1.5,
        counter: 0,
        decision: Decision::Standby,
        corners: None,
        reference: None,
        inliers: None,
        pose: None,
        time_s: None,
    };
    let p = d.path().join("results.csv");
    write_results(&p, std::slice::from_ref(&row)).unwrap();
    let mut rd = csv::Reader::from_path(&p).unwrap();
    let head: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(head.last().map(String::as_str), Some("time_s"), "{head:?}");
    let rec = rd.records().next().unwrap().unwrap();
    assert_eq!(rec.len(), head.len());
    for (name, cell) in head.iter().zip(rec.iter()) {
        let boxed = ["x0", "y0", "x1", "y1"].contains(&name.as_str());
        let fixed = ["frame", "detected", "source", "ms", "counter", "decision"];
        if boxed {
            assert_eq!(cell, "-1", "{name}: FORMATS.md fixes -1 for no box");
        } else if !fixed.contains(&name.as_str()) {
            assert_eq!(cell, MISSING, "{name} of a frame without it");
        }
    }
    assert_eq!(read_results(&p).unwrap(), [row]);

    // Files written before the rule (-1 corners, reference and inliers) still read.
    let head = RESULT_HEADER.to_string() + ",c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v,reference,inliers";
    let old = write(
        d.path(),
        "old.csv",
        &format!("{head}\n0,0,-1,-1,-1,-1,none,1,0,ABORT,-1,-1,-1,-1,-1,-1,-1,-1,-1,-1\n"),
    );
    let r = read_results(&old).unwrap();
    assert_eq!(
        (r[0].corners, r[0].reference, r[0].inliers),
        (None, None, None)
    );
    assert_eq!(r[0].time_s, None);
    // A time that is there must be a number.
    let bad = write(
        d.path(),
        "bad.csv",
        &format!("{RESULT_HEADER},time_s\n0,0,-1,-1,-1,-1,none,1,0,ABORT,soon\n"),
    );
    assert_msg(
        &err_text(read_results(&bad)),
        "bad.csv",
        &["line 2", "time_s"],
    );
}
