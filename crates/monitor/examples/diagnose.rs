//! Per-frame diagnosis of the monitor on a scenario with truth: distance, source,
//! IoU against the truth box, inliers and the monitor's note.
//!
//! `cargo run --release -p glidepath-monitor --example diagnose -- SCENARIO [glidepath.toml]`

use std::path::Path;

use glidepath_io::{read_truth, FrameSource, Scenario};
use glidepath_monitor::{Config, FrameInput, Monitor, ReferenceLibrary, TelemetrySample};

fn iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - ix * iy;
    if u > 0.0 {
        ix * iy / u
    } else {
        0.0
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(args.get(1).ok_or("usage: diagnose SCENARIO [config]")?);
    let cfg = match args.get(2) {
        Some(p) => Config::from_toml_file(Path::new(p))?,
        None => Config::default(),
    };
    let sc = Scenario::open(dir)?;
    let truth = read_truth(&dir.join("truth.csv"))?;
    let lib = ReferenceLibrary::load(
        &sc.refs_dir(),
        &sc.references,
        &cfg.sift.reference_params(1),
    )?;
    let mut m = Monitor::new(cfg, lib, sc.camera.clone(), sc.runway.clone())?;
    let FrameSource::Images(paths) = &sc.frames else {
        return Err("frames/ needed".into());
    };
    for (i, p) in paths.iter().enumerate() {
        let img = sc.load_frame_image(p)?;
        let tel = sc.telemetry.as_ref().and_then(|t| t.get(i));
        let rec = m.step(FrameInput {
            index: i as u64,
            time_s: tel.map(|t| t.time_s).unwrap_or(i as f64 / 5.0),
            image: Some(&img),
            telemetry: tel.map(TelemetrySample::from),
        });
        let t = &truth[i];
        let tb = t.bbox.unwrap_or([-1.0; 4]);
        let v = rec.bbox.map(|b| iou(&b, &tb)).unwrap_or(-1.0);
        println!(
            "{:3} d={:6.0} vis={} {:6} iou={:5.2} conf={:.2} ref={:?} inl={:?}/{:?} box={:?} truth={:?} {}",
            i,
            t.distance_m,
            t.visible as u8,
            format!("{:?}", rec.source),
            v,
            rec.confidence,
            rec.reference,
            rec.inliers,
            rec.matches,
            rec.bbox.map(|b| b.map(|x| x.round() as i64)),
            tb.map(|x| x.round() as i64),
            rec.note.unwrap_or_default()
        );
    }
    println!("{:?}", m.stats());
    Ok(())
}
