//! RGB → YUV 4:2:0 conversion for the encoder (BT.601, limited range, as H.264
//! streams usually are and as the decoder's conversion back assumes).

use image::RgbImage;

/// Converts an RGB image with even width and height to planar I420 (Y, then U, then V).
/// Chroma is the rounded mean of each 2×2 block. Integer arithmetic, rounded.
pub(crate) fn rgb_to_i420(img: &RgbImage, out: &mut Vec<u8>) {
    let w = img.width() as usize;
    let h = img.height() as usize;
    let (cw, ch) = (w / 2, h / 2);
    out.clear();
    out.resize(w * h + 2 * cw * ch, 0);
    let (y_plane, uv) = out.split_at_mut(w * h);
    let (u_plane, v_plane) = uv.split_at_mut(cw * ch);
    let src = img.as_raw();
    // Fixed point with 16 fractional bits; coefficients of BT.601 studio swing.
    const YR: i32 = 16829; // 0.256788 * 65536
    const YG: i32 = 33039; // 0.504129
    const YB: i32 = 6416; // 0.097906
    const UR: i32 = -9714; // -0.148223
    const UG: i32 = -19070; // -0.290993
    const UB: i32 = 28784; // 0.439216
    const VR: i32 = 28784; // 0.439216
    const VG: i32 = -24103; // -0.367788
    const VB: i32 = -4681; // -0.071427
    for (row, yrow) in y_plane.chunks_exact_mut(w).enumerate() {
        let s = &src[row * w * 3..(row + 1) * w * 3];
        for (px, y) in s.chunks_exact(3).zip(yrow.iter_mut()) {
            let (r, g, b) = (i32::from(px[0]), i32::from(px[1]), i32::from(px[2]));
            let v = (YR * r + YG * g + YB * b + (16 << 16) + (1 << 15)) >> 16;
            *y = v.clamp(0, 255) as u8;
        }
    }
    for cy in 0..ch {
        let r0 = &src[(2 * cy) * w * 3..(2 * cy + 1) * w * 3];
        let r1 = &src[(2 * cy + 1) * w * 3..(2 * cy + 2) * w * 3];
        for cx in 0..cw {
            let i = cx * 6;
            let sum = |c: usize| {
                i32::from(r0[i + c])
                    + i32::from(r0[i + 3 + c])
                    + i32::from(r1[i + c])
                    + i32::from(r1[i + 3 + c])
            };
            // Sums of four pixels: divide by 4 inside the shift.
            let (r, g, b) = (sum(0), sum(1), sum(2));
            let u = (UR * r + UG * g + UB * b + (128 << 18) + (1 << 17)) >> 18;
            let v = (VR * r + VG * g + VB * b + (128 << 18) + (1 << 17)) >> 18;
            u_plane[cy * cw + cx] = u.clamp(0, 255) as u8;
            v_plane[cy * cw + cx] = v.clamp(0, 255) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_colours() {
        let mut img = RgbImage::new(2, 2);
        for p in img.pixels_mut() {
            *p = image::Rgb([255, 255, 255]);
        }
        let mut out = Vec::new();
        rgb_to_i420(&img, &mut out);
        assert_eq!(out, vec![235, 235, 235, 235, 128, 128]);
        for p in img.pixels_mut() {
            *p = image::Rgb([0, 0, 0]);
        }
        rgb_to_i420(&img, &mut out);
        assert_eq!(out, vec![16, 16, 16, 16, 128, 128]);
        for p in img.pixels_mut() {
            *p = image::Rgb([255, 0, 0]);
        }
        rgb_to_i420(&img, &mut out);
        // BT.601 limited: red is Y 81 (81.48), U 90, V 240.
        assert_eq!(&out[..1], &[81]);
        assert_eq!(out[4], 90);
        assert_eq!(out[5], 240);
    }
}
