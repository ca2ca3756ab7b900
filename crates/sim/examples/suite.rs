//! Renders the standard suite without the CLI: `cargo run -p glidepath-sim --release --example suite -- OUT [FRAMES W H]`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(a.get(1).cloned().unwrap_or_else(|| "suite".into()));
    let frames: usize = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(200);
    let w: u32 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(1280);
    let h: u32 = a.get(4).and_then(|s| s.parse().ok()).unwrap_or(720);
    let fps = (frames.max(2) - 1) as f64 / 39.8;
    let base = glidepath_sim::SimConfig {
        frames,
        fps,
        width: w,
        height: h,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let dirs = glidepath_sim::render_suite(&out, &base, None).unwrap();
    println!(
        "{} scenarios x {frames} frames {w}x{h} in {:.1} s",
        dirs.len(),
        t0.elapsed().as_secs_f64()
    );
}
