//! Texture files: EXR through `exr`, PNG, JPEG and Radiance HDR through `image`, to
//! linear RGB.
//!
//! 8-bit images are taken as sRGB-encoded, 16-bit and float images (EXR, HDR) as
//! linear (UsdUVTexture's `sourceColorSpace = auto` rule).

use glam::Vec3;
use std::path::{Path, PathBuf};
use streak_shade::texture::Image;

/// Reads `path` into linear RGB, or says why not (one line, without the path).
pub(crate) fn load(path: &Path) -> Result<Image, String> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    if ext == "exr" {
        return load_exr(path);
    }
    let decoded = image::ImageReader::open(path)
        .map_err(|e| e.to_string())?
        .with_guessed_format()
        .map_err(|e| e.to_string())?
        .decode()
        .map_err(|e| e.to_string())?;
    let (w, h) = (decoded.width(), decoded.height());
    let srgb = matches!(
        decoded,
        image::DynamicImage::ImageLuma8(_)
            | image::DynamicImage::ImageLumaA8(_)
            | image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_)
    );
    let rgb = decoded.into_rgb32f();
    let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
    let texels = rgb.pixels().map(|p| Vec3::new(decode(p[0]), decode(p[1]), decode(p[2]))).collect();
    Image::new(w, h, texels).ok_or_else(|| "an empty image".to_owned())
}

fn load_exr(path: &Path) -> Result<streak_shade::texture::Image, String> {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| (resolution.width(), vec![Vec3::ZERO; resolution.area()]),
        |(w, texels): &mut (usize, Vec<Vec3>), position, (r, g, b, _a): (f32, f32, f32, f32)| {
            texels[position.y() * *w + position.x()] = Vec3::new(r, g, b);
        },
    )
    .map_err(|e| e.to_string())?;
    let size = image.layer_data.size;
    let (_, texels) = image.layer_data.channel_data.pixels;
    streak_shade::texture::Image::new(size.width() as u32, size.height() as u32, texels)
        .ok_or_else(|| "an empty image".to_owned())
}

/// The sRGB transfer function, decoded.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Where an asset path authored in the stage at `stage_file` points: openusd's
/// resolved path when it has one, else the path as written, relative to the stage
/// file's directory (the layer that authors it, for single-layer stages).
pub(crate) fn resolve(stage_file: &Path, authored: &str, resolved: Option<&str>) -> PathBuf {
    if let Some(r) = resolved.filter(|r| !r.is_empty() && Path::new(r).exists()) {
        return PathBuf::from(r);
    }
    let p = Path::new(authored);
    if p.is_absolute() { p.to_path_buf() } else { stage_file.parent().unwrap_or(Path::new(".")).join(p) }
}
