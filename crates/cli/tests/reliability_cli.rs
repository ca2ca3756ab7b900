//! `glidepath run` on damaged frames and on output paths that are inputs.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glidepath_testkit::workspace_root;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-rel-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dst = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dst);
        } else {
            std::fs::copy(&p, &dst).unwrap();
        }
    }
}

/// A copy of `examples/tiny_clear` in `dir/sc`.
fn scenario(dir: &Path) -> PathBuf {
    let sc = dir.join("sc");
    copy_dir(&workspace_root().join("examples/tiny_clear"), &sc);
    sc
}

fn run(sc: &Path, extra: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("run")
        .arg(sc)
        .args(extra)
        .args(["--quiet", "--threads", "1"])
        .output()
        .unwrap()
}

#[test]
fn a_truncated_jpeg_frame_is_a_decode_failure_and_never_lands() {
    let dir = out_dir("jpeg");
    let sc = scenario(&dir);
    let png = sc.join("frames/000006.png");
    let jpg = sc.join("frames/000006.jpg");
    image::open(&png).unwrap().to_rgb8().save(&jpg).unwrap();
    std::fs::remove_file(&png).unwrap();
    let whole = std::fs::read(&jpg).unwrap();
    std::fs::write(&jpg, &whole[..whole.len() / 2]).unwrap();
    let results = dir.join("results.csv");
    let out = run(&sc, &["--out".as_ref(), results.as_os_str()]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    assert!(stdout.contains("decode failures 1"), "{stdout}");
    assert!(
        stderr.contains("000006.jpg") && stderr.contains("truncated"),
        "{stderr}"
    );
    let mut rdr = csv::Reader::from_path(&results).unwrap();
    let head = rdr.headers().unwrap().clone();
    let col = |n: &str| head.iter().position(|h| h == n).unwrap();
    let (detected, decision) = (col("detected"), col("decision"));
    let rows: Vec<csv::StringRecord> = rdr.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 10);
    assert_eq!(&rows[6][detected], "0");
    assert_ne!(&rows[6][decision], "LAND");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_output_path_that_is_an_input_of_the_run_is_refused() {
    let dir = out_dir("outputs");
    let sc = scenario(&dir);
    let results = dir.join("results.csv");
    let cases = [
        ("--out", sc.join("telemetry.csv")),
        ("--out", sc.join("refs/references.json")),
        ("--out", sc.join("refs/ref_00.png")),
        ("--log", sc.join("camera.json")),
        ("--log", sc.join("frames/../truth.csv")),
        ("--annotate", sc.join("frames")),
    ];
    for (flag, target) in cases {
        let before = std::fs::read_dir(sc.join("frames")).unwrap().count();
        let kept = std::fs::read(&target).ok();
        let mut extra: Vec<&std::ffi::OsStr> = vec![flag.as_ref(), target.as_os_str()];
        if flag != "--out" {
            extra.extend(["--out".as_ref(), results.as_os_str()]);
        }
        let out = run(&sc, &extra);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {}", target.display());
        assert!(
            stderr.contains(flag) && stderr.contains("output") && stderr.contains("input"),
            "{stderr}"
        );
        assert_eq!(
            std::fs::read(&target).ok(),
            kept,
            "{} changed",
            target.display()
        );
        assert_eq!(
            std::fs::read_dir(sc.join("frames")).unwrap().count(),
            before
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_cut_short_leaves_a_partial_file_and_no_results() {
    let dir = out_dir("partial");
    // A long clockless run: the tiny approach's frames, many times over.
    let sc = dir.join("long");
    std::fs::create_dir_all(sc.join("frames")).unwrap();
    let tiny = workspace_root().join("examples/tiny_clear");
    copy_dir(&tiny.join("refs"), &sc.join("refs"));
    std::fs::copy(tiny.join("camera.json"), sc.join("camera.json")).unwrap();
    let frame = std::fs::read(tiny.join("frames/000005.png")).unwrap();
    for k in 0..400 {
        std::fs::write(sc.join(format!("frames/{k:06}.png")), &frame).unwrap();
    }
    let results = dir.join("results.csv");
    let partial = dir.join("results.csv.partial");
    // What an earlier run left must not pass for this run's results.
    std::fs::write(&results, "frame,detected\n0,1\n").unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_glidepath"))
        .arg("run")
        .arg(&sc)
        .arg("--out")
        .arg(&results)
        .args(["--quiet", "--threads", "1"])
        .spawn()
        .unwrap();
    let rows = |p: &Path| std::fs::read_to_string(p).map_or(0, |s| s.lines().count());
    let start = std::time::Instant::now();
    while rows(&partial) < 3 && start.elapsed().as_secs() < 120 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run ended before it was cut short");
    assert!(rows(&partial) >= 3, "rows so far are in the .partial file");
    assert!(!results.exists(), "no results.csv from a run cut short");
    // A run that completes leaves results.csv and no .partial file.
    let whole = run(&scenario(&dir), &["--out".as_ref(), results.as_os_str()]);
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    assert_eq!(rows(&results), 11);
    assert!(!partial.exists());
}
