#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Damaged, oversized or hostile input is an error that names the file, the
//! entry, the line or the field, never a silent success.

use std::fs;
use std::path::{Path, PathBuf};

use glidepath_io::*;

mod common;
use common::{assert_msg, err_text, write, TELEMETRY_HEADER};

/// An image with texture everywhere, so that its JPEG has real scan data.
fn textured(w: u32, h: u32) -> image::RgbImage {
    image::RgbImage::from_fn(w, h, |x, y| {
        let v = ((x * 37 + y * 91 + (x * y) % 53) % 251) as u8;
        image::Rgb([v, v.wrapping_mul(3), 255 - v])
    })
}

fn camera(dir: &Path, w: u32, h: u32) -> (Camera, PathBuf) {
    let p = write(
        dir,
        "camera.json",
        &format!(
            "{{\"width\": {w}, \"height\": {h}, \"fx\": 100, \"fy\": 100, \"cx\": 80, \"cy\": 60}}"
        ),
    );
    (read_camera(&p).unwrap(), p)
}

// ---------- truncated JPEG ----------

#[test]
fn a_truncated_jpeg_frame_is_an_error_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let (cam, cam_path) = camera(d.path(), 160, 120);
    let p = d.path().join("000003.jpg");
    textured(160, 120).save(&p).unwrap();
    let whole = fs::read(&p).unwrap();
    assert!(load_image_checked(&p, &cam, &cam_path).is_ok());
    // Bytes after the end-of-image marker (some cameras append a trailer) are fine.
    let mut trailer = whole.clone();
    trailer.extend_from_slice(b"\0\0TRAILER");
    fs::write(&p, &trailer).unwrap();
    assert!(load_image_checked(&p, &cam, &cam_path).is_ok());
    for keep in [whole.len() / 2, whole.len() - 2, whole.len() - 1] {
        fs::write(&p, &whole[..keep]).unwrap();
        let msg = err_text(load_image_checked(&p, &cam, &cam_path));
        assert_msg(&msg, "000003.jpg", &["truncated"]);
    }
}

#[test]
fn a_truncated_jpeg_reference_is_an_error_naming_the_entry() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    fs::create_dir_all(&refs).unwrap();
    textured(64, 48).save(refs.join("r.jpg")).unwrap();
    let whole = fs::read(refs.join("r.jpg")).unwrap();
    fs::write(refs.join("r.jpg"), &whole[..whole.len() * 2 / 3]).unwrap();
    write(
        &refs,
        "references.json",
        "{\"references\": [\n {\"file\": \"r.jpg\"}\n]}",
    );
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &["references[0].file", "r.jpg", "truncated"],
    );
}

// ---------- size limit ----------

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xedb8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut body = kind.to_vec();
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
}

/// A PNG that claims `w`×`h` RGB pixels (its header and a few bytes of data).
fn png_header_only(w: u32, h: u32) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &[0x78, 0x9c, 0x63, 0x00, 0x00]);
    chunk(&mut out, b"IEND", &[]);
    out
}

#[test]
fn a_reference_over_the_size_limit_names_its_size_and_the_limit() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    fs::create_dir_all(&refs).unwrap();
    fs::write(refs.join("huge.png"), png_header_only(20000, 20000)).unwrap();
    write(
        &refs,
        "references.json",
        "{\"references\": [\n {\"file\": \"huge.png\"}\n]}",
    );
    assert_msg(
        &err_text(read_references(&refs)),
        "references.json",
        &[
            "references[0].file",
            "huge.png",
            "20000x20000",
            "400.0 Mpx",
            "limit of 40.0 Mpx",
        ],
    );
}

#[test]
fn a_frame_over_the_size_limit_names_its_size_and_the_limit() {
    let d = tempfile::tempdir().unwrap();
    let (cam, cam_path) = camera(d.path(), 20000, 20000);
    let p = d.path().join("000000.png");
    fs::write(&p, png_header_only(20000, 20000)).unwrap();
    assert_msg(
        &err_text(load_image_checked(&p, &cam, &cam_path)),
        "000000.png",
        &["20000x20000", "limit"],
    );
}

// ---------- reference paths ----------

#[test]
fn reference_paths_outside_refs_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let refs = d.path().join("refs");
    fs::create_dir_all(refs.join("sub")).unwrap();
    textured(16, 12).save(d.path().join("outside.png")).unwrap();
    textured(16, 12).save(refs.join("sub/inside.png")).unwrap();
    let outside = d.path().join("outside.png");
    let json = |file: &str| {
        format!(
            "{{\"references\": [\n {{\"file\": \"sub/inside.png\"}},\n {{\"file\": {}}}\n]}}",
            serde_json::Value::String(file.to_string())
        )
    };
    for bad in [
        "../outside.png",
        "sub/../../outside.png",
        &outside.display().to_string(),
    ] {
        write(&refs, "references.json", &json(bad));
        assert_msg(
            &err_text(read_references(&refs)),
            "references.json",
            &["line 3", "references[1].file", bad, "refs"],
        );
        assert!(read_references_json(&refs.join("references.json")).is_err());
    }
    // A sub-directory of refs/ is fine.
    write(&refs, "references.json", &json("sub/inside.png"));
    assert_eq!(read_references(&refs).unwrap().references.len(), 2);
}

// ---------- telemetry plausibility ----------

#[test]
fn implausible_telemetry_names_the_line_and_field() {
    let d = tempfile::tempdir().unwrap();
    let good = "0,0,51,-1,100,0,-3,254,30,254,1";
    let cases = [
        ("1,0.2,51,-1,1e308,0,-3,254,30,254,1", "alt_m", "altitude"),
        ("1,0.2,51,-1,-1000,0,-3,254,30,254,1", "alt_m", "altitude"),
        ("1,0.2,51,-1,inf,0,-3,254,30,254,1", "alt_m", "not finite"),
        ("1,0.2,51,-1,NaN,0,-3,254,30,254,1", "alt_m", "NaN"),
        ("1,0.2,0,0,100,0,-3,254,30,254,1", "lat_deg", "no fix"),
        ("1,0.2,51,-1,100,200,-3,254,30,254,1", "roll_deg", "roll"),
        ("1,0.2,51,-1,100,0,-95,254,30,254,1", "pitch_deg", "pitch"),
        (
            "1,0.2,51,-1,100,0,-3,1e9,30,254,1",
            "heading_deg",
            "heading",
        ),
        (
            "1,0.2,51,-1,100,0,-3,254,-5,254,1",
            "ground_speed_mps",
            "speed",
        ),
        ("1,0.2,51,-1,100,0,-3,254,30,1e9,1", "track_deg", "track"),
    ];
    for (row, field, word) in cases {
        let p = write(
            d.path(),
            "telemetry.csv",
            &format!("{TELEMETRY_HEADER}\n{good}\n{row}\n"),
        );
        assert_msg(
            &err_text(read_telemetry(&p)),
            "telemetry.csv",
            &["line 3", &format!("field `{field}`"), word],
        );
    }
    // Plausible extremes read.
    let p = write(
        d.path(),
        "telemetry.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,-90,180,-400,-180,90,-180,0,359.9,1\n1,1,0,0.0001,19000,180,-90,360,300,-360,0\n"),
    );
    assert_eq!(read_telemetry(&p).unwrap().len(), 2);
}

// ---------- clear messages ----------

#[test]
fn null_is_not_reported_as_missing() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "camera.json",
        "{\"width\": 160, \"height\": 120,\n \"fx\": null, \"fy\": 100, \"cx\": 80, \"cy\": 60}",
    );
    let msg = err_text(read_camera(&p));
    assert_msg(
        &msg,
        "camera.json",
        &["line 2", "field `fx`", "null", "number"],
    );
    assert!(!msg.contains("missing"), "{msg}");
}

#[test]
fn long_values_are_cut_in_messages() {
    let d = tempfile::tempdir().unwrap();
    let long = "x".repeat(1 << 20);
    let p = write(
        d.path(),
        "telemetry.csv",
        &format!("{TELEMETRY_HEADER}\n0,0,51,-1,{long},0,-3,254,30,254,1\n"),
    );
    let msg = err_text(read_telemetry(&p));
    assert_msg(&msg, "telemetry.csv", &["field `alt_m`", "xxxx…"]);
    assert!(msg.len() < 300, "{} bytes", msg.len());
    let p = write(
        d.path(),
        "camera.json",
        &format!("{{\"width\": \"{long}\", \"height\": 120, \"fx\": 1, \"fy\": 1, \"cx\": 8, \"cy\": 6}}"),
    );
    let msg = err_text(read_camera(&p));
    assert_msg(&msg, "camera.json", &["field `width`", "xxxx…"]);
    assert!(msg.len() < 300, "{} bytes", msg.len());
}

#[test]
fn a_directory_named_like_a_frame_is_named_as_a_directory() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("frames");
    fs::create_dir_all(f.join("000001.jpg")).unwrap();
    textured(4, 3).save(f.join("000000.png")).unwrap();
    textured(4, 3).save(f.join("000002.png")).unwrap();
    let msg = err_text(list_frames(&f));
    assert_msg(&msg, "000001.jpg", &["directory"]);
    assert!(!msg.contains("missing"), "{msg}");
}

#[test]
fn the_size_limit_is_configurable() {
    let d = tempfile::tempdir().unwrap();
    let (cam, cam_path) = camera(d.path(), 160, 120);
    let p = d.path().join("000000.png");
    textured(160, 120).save(&p).unwrap();
    let small = ImageLimits::megapixels(0.01);
    assert_msg(
        &err_text(load_image_limited(&p, &cam, &cam_path, &small)),
        "000000.png",
        &["160x120", "(19200 px)", "limit of 10000 px"],
    );
    assert!(load_image_limited(&p, &cam, &cam_path, &ImageLimits::megapixels(0.0192)).is_ok());
    let refs = d.path().join("refs");
    fs::create_dir_all(&refs).unwrap();
    textured(160, 120).save(refs.join("r.png")).unwrap();
    write(
        &refs,
        "references.json",
        "{\"references\": [{\"file\": \"r.png\"}]}",
    );
    assert!(read_references_with(&refs, &small).is_err());
    assert!(read_references_with(&refs, &ImageLimits::default()).is_ok());
}
