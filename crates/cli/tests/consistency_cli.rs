//! The CLI's shared conventions, through the binary: `sim` refuses a
//! non-empty OUT unless `--force`, `-q/--quiet` on every long command,
//! `--annotate` refuses what it cannot write, clear errors for a port in use
//! and for a Matroska file, `completions` and `man`, and `-v`/`RUST_LOG`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glidepath_testkit::workspace_root;

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("gp-consistency-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn glidepath() -> Command {
    Command::new(env!("CARGO_BIN_EXE_glidepath"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn tiny() -> PathBuf {
    workspace_root().join("examples/tiny_clear")
}

/// A small, quick `sim` into `out` with extra arguments.
fn sim(out: &Path, extra: &[&str]) -> Output {
    glidepath()
        .arg("sim")
        .arg(out)
        .args(["--frames", "3", "--fps", "0.1", "--size", "160x120", "-q"])
        .args(["--textures", "procedural"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn sim_refuses_a_non_empty_out_unless_force_which_clears_what_sim_wrote() {
    let d = out_dir("sim-force");
    let out = d.join("scenario");
    // Empty or new: fine.
    let o = sim(&out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("frames/000002.jpg").is_file());
    // A stale frame from a longer earlier run, and a file of the user's.
    std::fs::write(out.join("frames/000099.jpg"), b"old").unwrap();
    std::fs::write(out.join("notes.txt"), b"mine").unwrap();
    // Non-empty: refused, naming the directory and --force; nothing touched.
    let o = sim(&out, &[]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("not empty"), "{err}");
    assert!(err.contains("--force"), "{err}");
    assert!(err.contains(&*out.to_string_lossy()), "{err}");
    assert!(out.join("frames/000099.jpg").is_file());
    // --force: clears frames/ and the scenario files, says so, keeps the user's file.
    let o = sim(&out, &["--force"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("--force: cleared"), "{err}");
    assert!(err.contains("frames"), "{err}");
    assert!(err.contains("kept") && err.contains("notes.txt"), "{err}");
    assert!(!out.join("frames/000099.jpg").exists());
    assert!(out.join("frames/000002.jpg").is_file());
    assert!(out.join("notes.txt").is_file());
    // OUT that is a file is refused.
    let f = d.join("a-file");
    std::fs::write(&f, b"x").unwrap();
    let o = sim(&f, &["--force"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("not a directory"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn every_long_command_takes_q_and_quiet() {
    for cmd in ["sim", "run", "demo", "live", "track"] {
        let o = glidepath().args([cmd, "--help"]).output().unwrap();
        let help = stdout(&o);
        assert!(help.contains("-q, --quiet"), "{cmd}: {help}");
    }
}

#[test]
fn annotate_refuses_what_it_cannot_write_naming_the_flag_and_the_path() {
    let d = out_dir("annotate");
    for bad in ["a.avi", "b.mkv"] {
        let p = d.join(bad);
        let o = glidepath()
            .arg("run")
            .arg(tiny())
            .arg("--out")
            .arg(d.join("results.csv"))
            .arg("--annotate")
            .arg(&p)
            .arg("-q")
            .output()
            .unwrap();
        assert!(!o.status.success());
        let err = stderr(&o);
        assert!(err.contains("--annotate"), "{err}");
        assert!(err.contains(&*p.to_string_lossy()), "{err}");
        assert!(err.contains(".mp4"), "{err}");
        assert!(!p.exists(), "no directory named {bad} was created");
        assert!(!d.join("results.csv").exists(), "refused before the run");
    }
    let o = glidepath()
        .arg("run")
        .arg(tiny())
        .arg("--out")
        .arg(d.join("results.csv"))
        .args(["--annotate", "rtp://127.0.0.1", "-q"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("--annotate rtp://127.0.0.1"), "{err}");
    assert!(err.contains("no port"), "{err}");
    assert!(!d.join("results.csv").exists(), "refused before the run");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_web_port_in_use_says_the_port_is_in_use() {
    let d = out_dir("web-port");
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let o = glidepath()
        .arg("run")
        .arg(tiny())
        .arg("--out")
        .arg(d.join("results.csv"))
        .arg(format!("--web=127.0.0.1:{port}"))
        .arg("-q")
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = stderr(&o);
    let first = err.lines().next().unwrap_or("");
    assert!(first.contains(&format!("--web 127.0.0.1:{port}")), "{err}");
    assert!(first.contains("port is in use"), "{err}");
    assert!(!first.contains("give an address like"), "{err}");
    drop(taken);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_matroska_video_says_it_is_not_an_mp4() {
    let d = out_dir("mkv");
    let mkv = d.join("flight.mkv");
    let mut bytes = vec![0x1A, 0x45, 0xDF, 0xA3, 0x9F, 0x42, 0x86, 0x81, 0x01];
    bytes.extend(std::iter::repeat_n(0u8, 400));
    std::fs::write(&mkv, bytes).unwrap();
    let o = glidepath()
        .arg("run")
        .arg("--video")
        .arg(&mkv)
        .arg("--camera")
        .arg(tiny().join("camera.json"))
        .arg("--refs")
        .arg(tiny().join("refs"))
        .arg("--out")
        .arg(d.join("results.csv"))
        .args(["-q", "--threads", "1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("flight.mkv"), "{err}");
    assert!(
        err.contains("not an MP4: this looks like Matroska"),
        "{err}"
    );
    assert!(!err.contains("truncated"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn completions_and_man_print_something_sensible() {
    let o = glidepath().args(["completions", "bash"]).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let bash = stdout(&o);
    assert!(bash.contains("glidepath"), "{bash}");
    assert!(bash.contains("complete"), "{bash}");
    for sub in ["run", "sim", "demo", "live"] {
        assert!(bash.contains(sub), "bash completion lacks {sub}");
    }
    for shell in ["zsh", "fish"] {
        let o = glidepath().args(["completions", shell]).output().unwrap();
        assert!(o.status.success(), "{shell}: {}", stderr(&o));
        assert!(stdout(&o).contains("glidepath"), "{shell}");
    }
    let o = glidepath().args(["completions", "tcsh"]).output().unwrap();
    assert!(!o.status.success(), "an unknown shell is an error");
    let o = glidepath().arg("man").output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let man = stdout(&o);
    assert!(man.contains(".TH"), "{man}");
    assert!(man.contains("glidepath"), "{man}");
    assert!(man.contains("run"), "{man}");
}

#[test]
fn v_and_rust_log_turn_on_the_log() {
    let d = out_dir("verbose");
    let run = |pre: &[&str], rust_log: Option<&str>| {
        let mut c = glidepath();
        c.args(pre)
            .arg("run")
            .arg(tiny())
            .arg("--out")
            .arg(d.join("results.csv"))
            .args(["-q", "--threads", "1"])
            .env_remove("RUST_LOG");
        if let Some(v) = rust_log {
            c.env("RUST_LOG", v);
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        stderr(&o)
    };
    let plain = run(&[], None);
    assert!(!plain.contains("frame 0:"), "{plain}");
    let vv = run(&["-vv"], None);
    assert!(vv.contains("references:"), "{vv}");
    assert!(vv.contains("frame 0:"), "{vv}");
    let env = run(&[], Some("glidepath=debug"));
    assert!(env.contains("frame 0:"), "{env}");
    // -v is global: after the subcommand too.
    let o = glidepath()
        .args(["completions", "bash", "-v"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// The sources column of a results.csv.
fn sources(csv: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "source").unwrap();
    lines
        .map(|l| l.split(',').nth(col).unwrap().to_string())
        .collect()
}

#[test]
fn image_frames_without_a_clock_are_stills_and_fps_makes_them_a_video() {
    let d = out_dir("clockless");
    let sc = d.join("scenario");
    std::fs::create_dir_all(&sc).unwrap();
    // The tiny approach without its telemetry: frames with no times.
    for f in ["camera.json", "truth.csv"] {
        std::fs::copy(tiny().join(f), sc.join(f)).unwrap();
    }
    for sub in ["frames", "refs"] {
        std::fs::create_dir_all(sc.join(sub)).unwrap();
        for e in std::fs::read_dir(tiny().join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, sc.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
    let invoke = |out: &str, extra: &[&str]| {
        glidepath()
            .arg("run")
            .arg(&sc)
            .arg("--out")
            .arg(d.join(out))
            .args(["-q", "-v", "--config"])
            .arg(d.join("no-cache.toml"))
            .args(extra)
            .output()
            .unwrap()
    };
    let run = |out: &str, extra: &[&str]| {
        let o = invoke(out, extra);
        assert!(o.status.success(), "{}", stderr(&o));
        (sources(&d.join(out)), stderr(&o))
    };
    std::fs::write(d.join("no-cache.toml"), "[sift]\ncache = false\n").unwrap();
    // No clock: every frame a still, nothing tracked, and the log says why.
    let (stills, log) = run("stills.csv", &[]);
    assert!(stills.iter().any(|s| s == "detect"), "{stills:?}");
    assert!(stills.iter().all(|s| s != "track"), "{stills:?}");
    assert!(log.contains("no clock") && log.contains("--fps"), "{log}");
    // A stated frame rate makes them a video: detections are tracked on.
    let (video, log) = run("video.csv", &["--fps", "5"]);
    assert!(video.iter().any(|s| s == "track"), "{video:?}");
    assert!(!log.contains("no clock"), "{log}");
    // So does the config.
    std::fs::write(
        d.join("no-cache.toml"),
        "[sift]\ncache = false\n[run]\nstills = false\n",
    )
    .unwrap();
    let (config_video, _) = run("config-video.csv", &[]);
    assert_eq!(config_video, video);
    // A frame rate that is none is refused, naming the flag.
    let o = invoke("zero.csv", &["--fps", "0"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--fps 0"), "{}", stderr(&o));
}
