//! Helpers shared by glidepath's integration tests: the workspace root, checks
//! that an external tool is installed, free local ports, small rendered
//! scenarios and the opt-in outside test data.
//!
//! Only tests depend on this crate. A helper that cannot do its job panics
//! with a message that says what is missing, which is how a test should fail.
//!
//! Some tests and benches need real images that are not part of the
//! repository (the graf sequence, the UC Merced runway tiles): they run only
//! when `GLIDEPATH_DATA` names the folder holding them ([`data_dir`]), and
//! otherwise say that they were skipped and pass.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::BufRead;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

use glidepath_sim::{render_scenario, Profile, SimConfig, Textures};

/// A pinhole camera of `width` × `height` pixels with focal length `f`
/// pixels, its principal point and static point at the centre, no
/// distortion.
pub fn pinhole(width: u32, height: u32, f: f64) -> glidepath_io::Camera {
    glidepath_io::Camera {
        width,
        height,
        fx: f,
        fy: f,
        cx: width as f64 / 2.0,
        cy: height as f64 / 2.0,
        static_point: [width as f64 / 2.0, height as f64 / 2.0],
        distortion: None,
    }
}

/// A deterministic byte stream for drawn test images: the top byte of a
/// 64-bit xorshift started from `seed` (made odd, so never zero).
pub fn xorshift(seed: u64) -> impl FnMut() -> u8 {
    let mut s = seed | 1;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 56) as u8
    }
}

/// The workspace root (the directory holding `crates/`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .and_then(Path::parent)
        .expect("crates/testkit sits two levels below the workspace root")
        .to_path_buf()
}

/// The environment variable naming the folder of outside test data, which
/// holds `graf/` and `ucmerced-runway/` (not part of the repository).
pub const DATA_ENV: &str = "GLIDEPATH_DATA";

/// `$GLIDEPATH_DATA/sub`, for a test that needs outside data. When the
/// variable is not set (or empty), prints that the caller is skipped and
/// returns `None`; the caller then returns without failing:
///
/// ```no_run
/// let Some(graf) = glidepath_testkit::data_dir("graf") else { return };
/// ```
///
/// Panics when the variable is set but `sub` is not a directory in it: the
/// data was asked for and is not there.
pub fn data_dir(sub: &str) -> Option<PathBuf> {
    let Some(root) = std::env::var_os(DATA_ENV).filter(|v| !v.is_empty()) else {
        eprintln!("skipped: set {DATA_ENV} to the shared data folder (this needs its {sub}/)");
        return None;
    };
    let dir = PathBuf::from(root).join(sub);
    assert!(
        dir.is_dir(),
        "{DATA_ENV} is set, but {} is not a directory",
        dir.display()
    );
    Some(dir)
}

/// Panics unless `cmd arg` runs and succeeds (e.g. `require("ffmpeg", "-version")`),
/// naming the setup script that installs it.
pub fn require(cmd: &str, arg: &str) {
    let ok = Command::new(cmd)
        .arg(arg)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    assert!(
        ok,
        "{cmd} is needed for this test (installed by .ci/setup.d/video.sh or link.sh)"
    );
}

/// A UDP port on 127.0.0.1 that was free a moment ago.
pub fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free local UDP port")
        .port()
}

/// The port a test server child announces on its first stdout line
/// (`PORT 12345`, as `tests/stream/rtsp_server.py` prints it).
pub fn read_port(child: &mut Child) -> u16 {
    let out = child.stdout.as_mut().expect("the server's stdout is piped");
    let mut line = String::new();
    std::io::BufReader::new(out)
        .read_line(&mut line)
        .expect("read the server's first line");
    line.trim()
        .strip_prefix("PORT ")
        .unwrap_or_else(|| panic!("server said {line:?}"))
        .parse()
        .unwrap_or_else(|e| panic!("server said {line:?}: {e}"))
}

/// The small scenario the link tests fly: 320x240, `frames` frames at `fps`,
/// with references, rendered once per test process into the temp directory
/// (`gp-<tag>-<profile>-<pid>-<seed>`) and reused by later calls.
///
/// The links are under test, not the monitor, so these scenarios always use
/// the procedural ground texture, whatever `GLIDEPATH_SIM_TEXTURES` says.
/// (With the real UC Merced tiles the monitor also ends the seed-7 nominal
/// approach LAND and the off-track one ABORT; README.)
pub fn link_scenario(tag: &str, profile: Profile, seed: u64, frames: usize, fps: f64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "gp-{tag}-{}-{}-{seed}",
        profile.name(),
        std::process::id()
    ));
    if !dir.join("telemetry.csv").exists() {
        let cfg = SimConfig {
            profile,
            seed,
            frames,
            fps,
            width: 320,
            height: 240,
            refs: true,
            textures: Textures::Procedural,
            ..Default::default()
        };
        render_scenario(&dir, &cfg, None).expect("render the test scenario");
    }
    dir
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_root_holds_the_workspace_manifest() {
        let text = std::fs::read_to_string(workspace_root().join("Cargo.toml")).unwrap();
        assert!(text.contains("[workspace]"));
    }

    #[test]
    fn free_ports_can_be_bound() {
        let p = free_udp_port();
        assert!(p > 0);
        UdpSocket::bind(("127.0.0.1", p)).unwrap();
    }
}
