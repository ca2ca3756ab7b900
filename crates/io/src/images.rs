//! Decoding image files: a decoded-size limit checked on the header before
//! any pixel is decoded, and truncated JPEGs refused (the `image` crate's
//! JPEG decoder is lenient and fills a cut-off scan with grey instead of
//! failing).

use std::io::Cursor;
use std::path::Path;

use image::{DynamicImage, ImageFormat, ImageReader, Limits};

use crate::error::IoError;

/// The default decoded-size limit, in pixels (width × height): 40 Mpx. It is
/// above 8K UHD (33.2 Mpx) and any reference crop a run needs; a
/// 20000×20000 image (400 Mpx) would otherwise take gigabytes to decode and
/// run SIFT on.
pub const DEFAULT_MAX_IMAGE_PIXELS: u64 = 40_000_000;

/// Limits on the images a run decodes (frames and references).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImageLimits {
    /// Most pixels (width × height) an image may have.
    pub max_pixels: u64,
}

impl Default for ImageLimits {
    fn default() -> Self {
        ImageLimits {
            max_pixels: DEFAULT_MAX_IMAGE_PIXELS,
        }
    }
}

impl ImageLimits {
    /// A limit of `megapixels` million pixels.
    pub fn megapixels(megapixels: f64) -> ImageLimits {
        ImageLimits {
            max_pixels: (megapixels * 1e6).round().max(0.0) as u64,
        }
    }

    /// An error unless a `width`×`height` image of `path` is within the limit.
    pub fn check(&self, path: &Path, width: u32, height: u32) -> Result<(), IoError> {
        if u64::from(width) * u64::from(height) > self.max_pixels {
            return Err(IoError::ImageTooLarge {
                path: path.to_path_buf(),
                width,
                height,
                max_pixels: self.max_pixels,
            });
        }
        Ok(())
    }

    /// The decoder's own limits for a `width`×`height` image: that size and no
    /// more, and room for up to 8 bytes a pixel (16-bit RGBA).
    fn decoder_limits(&self, width: u32, height: u32) -> Limits {
        let mut l = Limits::default();
        l.max_image_width = Some(width);
        l.max_image_height = Some(height);
        let need = u64::from(width) * u64::from(height) * 8;
        l.max_alloc = Some(l.max_alloc.unwrap_or(0).max(need));
        l
    }
}

/// Reads and decodes the image file `path` within `limits`.
pub fn decode_image(path: &Path, limits: &ImageLimits) -> Result<DynamicImage, IoError> {
    let bytes = std::fs::read(path).map_err(|e| IoError::file(path, e))?;
    decode_image_bytes(path, &bytes, limits)
}

/// Decodes `bytes`, the contents of the image file `path` (named in errors),
/// within `limits`.
pub fn decode_image_bytes(
    path: &Path,
    bytes: &[u8],
    limits: &ImageLimits,
) -> Result<DynamicImage, IoError> {
    decode_checked(path, bytes, limits, |_, _| Ok(()))
}

/// As [`decode_image_bytes`], calling `check` with the size from the header
/// before decoding.
pub(crate) fn decode_checked(
    path: &Path,
    bytes: &[u8],
    limits: &ImageLimits,
    check: impl FnOnce(u32, u32) -> Result<(), IoError>,
) -> Result<DynamicImage, IoError> {
    let reader = || {
        ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| IoError::file(path, e))
    };
    let first = reader()?;
    let format = first.format();
    let (w, h) = first
        .into_dimensions()
        .map_err(|e| IoError::format(path, format!("cannot decode image: {e}")))?;
    limits.check(path, w, h)?;
    check(w, h)?;
    if format == Some(ImageFormat::Jpeg) && !jpeg_has_end(bytes) {
        return Err(IoError::format(
            path,
            format!(
                "JPEG is truncated: no end-of-image marker ({} bytes)",
                bytes.len()
            ),
        ));
    }
    let mut r = reader()?;
    r.limits(limits.decoder_limits(w, h));
    r.decode()
        .map_err(|e| IoError::format(path, format!("cannot decode image: {e}")))
}

/// Whether a JPEG stream reaches its end-of-image marker (FF D9). Marker
/// segments are skipped by their length (so a thumbnail inside an APP
/// segment does not count), entropy-coded data byte by byte (where FF is
/// followed by 00, a restart marker or a fill byte); bytes after the marker
/// (a camera's trailer) are ignored.
fn jpeg_has_end(bytes: &[u8]) -> bool {
    let mut i = 2; // after SOI
    while i + 1 < bytes.len() {
        if bytes[i] != 0xFF {
            i += 1;
            continue;
        }
        match bytes[i + 1] {
            0xD9 => return true,
            0xFF => i += 1,
            0x00 | 0x01 | 0xD0..=0xD8 => i += 2,
            _ => {
                let Some(len) = bytes.get(i + 2..i + 4) else {
                    return false;
                };
                i += 2 + usize::from(u16::from_be_bytes([len[0], len[1]]));
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_end_marker_is_found_past_segments_and_scan_data() {
        // SOI, an APP1 segment holding FF D9, SOS, scan data with stuffing and a restart.
        let mut j = vec![0xFF, 0xD8, 0xFF, 0xE1, 0x00, 0x04, 0xFF, 0xD9];
        j.extend_from_slice(&[
            0xFF, 0xDA, 0x00, 0x03, 0x01, 0x12, 0xFF, 0x00, 0xFF, 0xD0, 0x34,
        ]);
        assert!(!jpeg_has_end(&j));
        j.extend_from_slice(&[0xFF, 0xFF, 0xD9, b'x']);
        assert!(jpeg_has_end(&j));
        assert!(!jpeg_has_end(&[0xFF, 0xD8, 0xFF]));
        assert!(!jpeg_has_end(&[0xFF, 0xD8, 0xFF, 0xE0, 0xFF]));
    }
}
