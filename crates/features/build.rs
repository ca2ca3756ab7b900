//! Fingerprints the source of SIFT and the photometric normalisation, so that a
//! feature cache written by one build is never read by a build whose features
//! differ (see `SIFT_FINGERPRINT`), and the source of SURF the same way
//! (`SURF_FINGERPRINT`).

use std::path::{Path, PathBuf};

/// FNV-1a over each file's name and bytes, the files sorted by path.
fn fingerprint(mut files: Vec<PathBuf>) -> u64 {
    files.sort();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for f in &files {
        println!("cargo:rerun-if-changed={}", f.display());
        let name = f.to_string_lossy().into_owned().into_bytes();
        let bytes = std::fs::read(f).unwrap_or_default();
        for b in name.iter().chain(&bytes) {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

fn dir_files(dir: &str) -> Vec<PathBuf> {
    println!("cargo:rerun-if-changed={dir}");
    let mut files = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            files.push(e.path());
        }
    }
    files
}

fn main() {
    let mut sift = vec![Path::new("src/normalize.rs").to_path_buf()];
    sift.extend(dir_files("src/sift"));
    let h = fingerprint(sift);
    println!("cargo:rustc-env=GLIDEPATH_SIFT_FINGERPRINT={h:016x}");
    let h = fingerprint(dir_files("src/surf"));
    println!("cargo:rustc-env=GLIDEPATH_SURF_FINGERPRINT={h:016x}");
}
