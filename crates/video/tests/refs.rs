//! Building a reference library from a video or an image directory.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{psnr, temp_dir, textured_frame};
use glidepath_video::refs::{build_references, parse_frames_csv, FramesInput};
use glidepath_video::VideoWriter;
use std::path::Path;

#[test]
fn refs_from_video_and_from_pngs_agree_and_read_back() {
    let dir = temp_dir("refs");
    let (w, h, n) = (320, 240, 12);
    let frames: Vec<_> = (0..n).map(|k| textured_frame(w, h, k)).collect();
    let mp4 = dir.join("flight.mp4");
    let mut wr = VideoWriter::create(&mp4, w, h, 10.0).unwrap();
    let png_dir = dir.join("frames");
    std::fs::create_dir_all(&png_dir).unwrap();
    for (k, f) in frames.iter().enumerate() {
        wr.write(f, k as f64 / 10.0).unwrap();
        f.save(png_dir.join(format!("{k:06}.png"))).unwrap();
    }
    wr.finish().unwrap();
    // The trapezoid of textured_frame(k): rows 0.45h+k .. 0.8h+2k, half width 6..46 around w/2.
    let corners = |k: u32| {
        let top = h as f64 * 0.45 + k as f64;
        let bot = h as f64 * 0.8 + 2.0 * k as f64;
        let c = w as f64 / 2.0;
        [
            [c - 46.0, bot],
            [c - 6.0, top],
            [c + 6.0, top],
            [c + 46.0, bot],
        ]
    };
    let mut csv = String::from("frame,c0u,c0v,c1u,c1v,c2u,c2v,c3u,c3v,distance_m\n");
    for k in [3u32, 9] {
        let c = corners(k);
        csv += &format!(
            "{k},{},{},{},{},{},{},{},{},{}\n",
            c[0][0],
            c[0][1],
            c[1][0],
            c[1][1],
            c[2][0],
            c[2][1],
            c[3][0],
            c[3][1],
            1000 - 100 * k
        );
    }
    let list = parse_frames_csv(&csv, Path::new("frames.csv")).unwrap();

    let from_video = dir.join("refs_video");
    let r1 = build_references(
        &FramesInput::Video(mp4.clone()),
        &list,
        0.5,
        &from_video,
        &mut |_, _| {},
    )
    .unwrap();
    let files = glidepath_io::list_frames(&png_dir).unwrap();
    let from_png = dir.join("refs_png");
    let r2 = build_references(
        &FramesInput::Images(files),
        &list,
        0.5,
        &from_png,
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(r1, r2);
    assert_eq!(r1.references.len(), 2);

    let back = glidepath_io::read_references(&from_video).unwrap();
    assert_eq!(back, r1);
    let e = &back.references[1];
    assert_eq!(e.distance_m, 100.0);
    let c = e.corners.unwrap();
    let img_v = image::open(from_video.join(&e.file)).unwrap().to_rgb8();
    let img_p = image::open(from_png.join(&e.file)).unwrap().to_rgb8();
    assert_eq!(img_v.dimensions(), img_p.dimensions());
    assert!(psnr(&img_v, &img_p) > 30.0);
    // The crop's pixel under the shifted far-left corner, nudged inwards, is runway grey.
    let p = img_p.get_pixel((c[1][0] + 2.0) as u32, (c[1][1] + 2.0) as u32);
    assert_eq!(p.0, [210, 210, 205]);
    // Margin: the crop extends beyond the runway's box on the sides that have room.
    assert!(c[0][0] > 10.0 && c[1][1] > 10.0);

    // A frame past the end names itself.
    let late = parse_frames_csv(&csv.replace("\n9,", "\n40,"), Path::new("f.csv")).unwrap();
    let e = build_references(
        &FramesInput::Video(mp4),
        &late,
        0.5,
        &dir.join("late"),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("frame 40"), "{e}");
}
