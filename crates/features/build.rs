//! Fingerprints the source of SIFT and the photometric normalisation, so that a
//! feature cache written by one build is never read by a build whose features
//! differ (see `SIFT_FINGERPRINT`).

use std::path::Path;

fn main() {
    let mut files = vec![Path::new("src/normalize.rs").to_path_buf()];
    if let Ok(rd) = std::fs::read_dir("src/sift") {
        for e in rd.flatten() {
            files.push(e.path());
        }
    }
    files.sort();
    println!("cargo:rerun-if-changed=src/sift");
    // FNV-1a over each file's name and bytes.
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
    println!("cargo:rustc-env=GLIDEPATH_SIFT_FINGERPRINT={h:016x}");
}
