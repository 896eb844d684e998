//! Reading and writing images: OpenEXR (float, linear, no tone mapping) and
//! PNG (sRGB, 8 bit, with exposure). Writes are atomic: a temporary file in
//! the same folder, renamed over the target, so an existing output is never
//! left half-written.

use crate::Rgb;
use crate::color::{linear_to_srgb, srgb_to_linear};
use crate::film::Image;
use image::ImageFormat;
use std::path::{Path, PathBuf};

/// Why an image could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ImageError {
    #[error("{}: {reason}", path.display())]
    Io { path: PathBuf, reason: String },
    #[error("{}: unsupported image format (use {accepted})", path.display())]
    UnsupportedFormat { path: PathBuf, accepted: String },
    #[error("{}: image is {got_w}x{got_h}, expected {want_w}x{want_h}", path.display())]
    SizeMismatch {
        path: PathBuf,
        got_w: u32,
        got_h: u32,
        want_w: u32,
        want_h: u32,
    },
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ImageError {
    ImageError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// What the renderer writes and reads back (images, pieces, references).
const IMAGE_FORMATS: &[ImageFormat] = &[ImageFormat::OpenExr, ImageFormat::Png];

/// Linear radiance it reads (environment maps).
const LINEAR_FORMATS: &[ImageFormat] = &[ImageFormat::OpenExr, ImageFormat::Hdr];

/// The format of `path` by its extension (any case), when it is one of
/// `accepted`: the one place a file name decides a format.
fn format_of(path: &Path, accepted: &'static [ImageFormat]) -> Result<ImageFormat, ImageError> {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    accepted
        .iter()
        .copied()
        .find(|f| f.extensions_str().iter().any(|e| e.eq_ignore_ascii_case(ext)))
        .ok_or_else(|| ImageError::UnsupportedFormat {
            path: path.to_path_buf(),
            accepted: accepted
                .iter()
                .map(|f| format!(".{}", f.extensions_str()[0]))
                .collect::<Vec<_>>()
                .join(" or "),
        })
}

/// Refuses an output path whose extension names no format
/// [`write_image`] writes (before any work is spent on it).
pub fn check_output_format(path: &Path) -> Result<(), ImageError> {
    format_of(path, IMAGE_FORMATS).map(|_| ())
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Writes `image` to `path`, choosing the format by extension. PNG output
/// is `linear × 2^exposure`, clamped, sRGB-encoded; EXR ignores `exposure`.
pub fn write_image(path: &Path, image: &Image, exposure: f32) -> Result<(), ImageError> {
    let format = format_of(path, IMAGE_FORMATS)?;
    let tmp = temp_path(path);
    let result = match format {
        ImageFormat::OpenExr => {
            let data: Vec<f32> = image
                .pixels
                .iter()
                .flat_map(|p| {
                    let p = if p.is_finite() { *p } else { Rgb::ZERO };
                    [p.x, p.y, p.z]
                })
                .collect();
            let buf = image::Rgb32FImage::from_raw(image.width, image.height, data)
                .ok_or_else(|| io_err(path, "image buffer size mismatch"))?;
            buf.save_with_format(&tmp, ImageFormat::OpenExr)
        }
        _ => {
            let scale = 2f32.powf(exposure);
            let data: Vec<u8> = image
                .pixels
                .iter()
                .flat_map(|p| {
                    let q = *p * scale;
                    [q.x, q.y, q.z].map(|v| (linear_to_srgb(v) * 255.0 + 0.5) as u8)
                })
                .collect();
            let buf = image::RgbImage::from_raw(image.width, image.height, data)
                .ok_or_else(|| io_err(path, "image buffer size mismatch"))?;
            buf.save_with_format(&tmp, ImageFormat::Png)
        }
    };
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Writes `bytes` to `path` atomically like [`write_image`] (for the
/// records written beside images).
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<(), ImageError> {
    let tmp = temp_path(path);
    if let Err(e) = std::fs::write(&tmp, bytes) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Writes display-ready 8-bit sRGB pixels (RGBA, row-major) as a PNG,
/// atomically like [`write_image`]: what a viewer shows, tone curve included.
pub fn write_display_png(path: &Path, width: u32, height: u32, rgba: &[[u8; 4]]) -> Result<(), ImageError> {
    let tmp = temp_path(path);
    let data: Vec<u8> = rgba.iter().flatten().copied().collect();
    let buf =
        image::RgbaImage::from_raw(width, height, data).ok_or_else(|| io_err(path, "image buffer size mismatch"))?;
    if let Err(e) = buf.save_with_format(&tmp, ImageFormat::Png) {
        let _ = std::fs::remove_file(&tmp);
        return Err(io_err(path, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        io_err(path, e)
    })
}

/// Width and height of a linear image (`.exr`, `.hdr`) from its header,
/// without decoding it.
pub fn image_dimensions(path: &Path) -> Result<(u32, u32), ImageError> {
    let format = format_of(path, LINEAR_FORMATS)?;
    let mut reader = image::ImageReader::open(path).map_err(|e| io_err(path, e))?;
    reader.set_format(format);
    reader.into_dimensions().map_err(|e| io_err(path, e))
}

/// Reads a linear image (`.exr`, `.hdr`) as float RGB, letting the decoder
/// allocate up to `max_bytes` (the caller has checked them against the
/// memory available).
pub fn read_linear_image(path: &Path, max_bytes: u64) -> Result<Image, ImageError> {
    let format = format_of(path, LINEAR_FORMATS)?;
    let mut reader = image::ImageReader::open(path).map_err(|e| io_err(path, e))?;
    reader.set_format(format);
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(max_bytes.max(1 << 20));
    reader.limits(limits);
    let decoded = reader.decode().map_err(|e| io_err(path, e))?;
    let (width, height) = (decoded.width(), decoded.height());
    let pixels = decoded
        .into_rgb32f()
        .pixels()
        .map(|p| Rgb::new(p[0], p[1], p[2]))
        .collect();
    Ok(Image { width, height, pixels })
}

/// Reads an EXR (linear) or PNG (sRGB-decoded to linear) image.
pub fn read_image(path: &Path) -> Result<Image, ImageError> {
    let format = format_of(path, IMAGE_FORMATS)?;
    let reader = image::ImageReader::open(path).map_err(|e| io_err(path, e))?;
    let mut reader = reader;
    reader.set_format(format);
    let dynimg = reader.decode().map_err(|e| io_err(path, e))?;
    let (width, height) = (dynimg.width(), dynimg.height());
    let pixels = match format {
        ImageFormat::OpenExr => dynimg
            .into_rgb32f()
            .pixels()
            .map(|p| Rgb::new(p[0], p[1], p[2]))
            .collect(),
        _ => dynimg
            .into_rgb8()
            .pixels()
            .map(|p| {
                Rgb::new(
                    srgb_to_linear(p[0] as f32 / 255.0),
                    srgb_to_linear(p[1] as f32 / 255.0),
                    srgb_to_linear(p[2] as f32 / 255.0),
                )
            })
            .collect(),
    };
    Ok(Image { width, height, pixels })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.exr");
        let mut img = Image::new(3, 2);
        for (i, px) in img.pixels.iter_mut().enumerate() {
            *px = Rgb::new(i as f32 * 0.37, 12.5, 1e-3);
        }
        write_image(&p, &img, 0.0).unwrap();
        assert_eq!(read_image(&p).unwrap(), img);
        // No temporary file is left behind.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn png_is_srgb_encoded() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        let mut img = Image::new(1, 1);
        img.pixels[0] = Rgb::new(0.5, 2.0, 0.0);
        write_image(&p, &img, 0.0).unwrap();
        let back = read_image(&p).unwrap();
        assert!((back.pixels[0].x - 0.5).abs() < 0.01);
        assert_eq!(back.pixels[0].y, 1.0);
        assert!(write_image(&dir.path().join("a.bmp"), &img, 0.0).is_err());
    }

    #[test]
    fn reads_the_kit_reference() {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/scenes/cornell-diffuse.ref.exr");
        let img = read_image(&p).unwrap();
        assert_eq!((img.width, img.height), (320, 240));
        let m = img.mean();
        // The sidecar's image_mean_rgb.
        assert!(
            (m.x - 0.308358).abs() < 1e-4 && (m.y - 0.202416).abs() < 1e-4 && (m.z - 0.058242).abs() < 1e-4,
            "{m:?}"
        );
    }
}
