//! Texture files: EXR through `exr`, PNG, JPEG and Radiance HDR through `image`, to
//! linear RGB.
//!
//! Colour spaces follow UsdUVTexture's `sourceColorSpace`: `sRGB` decodes the
//! colour channels (never alpha) with the sRGB transfer function, `raw` takes the
//! values as they are, and `auto` means sRGB for 8-bit images and raw for 16-bit
//! and float ones (EXR, HDR are linear).

use glam::Vec3;
use std::path::{Path, PathBuf};
use streak_shade::texture::Image;

/// How a file's colour values map to linear light (UsdUVTexture `sourceColorSpace`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub(crate) enum ColorSpace {
    #[default]
    Auto,
    Srgb,
    Raw,
}

/// An image as RGBA texels, row by row from the top.
pub(crate) struct Rgba {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<glam::Vec4>,
}

/// Reads `path` into linear RGBA (alpha 1 where the file has none), or says why not
/// (one line, without the path).
pub(crate) fn load_rgba(path: &Path, space: ColorSpace) -> Result<Rgba, String> {
    let ext = path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    let packaged = if path.exists() { None } else { read_packaged(path)? };
    if ext == "exr" {
        let image = match &packaged {
            Some(bytes) => exr_from(std::io::Cursor::new(bytes))?,
            None => load_exr(path)?,
        };
        let texels = image.texels.iter().map(|c| c.extend(1.0)).collect();
        return Ok(Rgba { width: image.width, height: image.height, texels });
    }
    let reader = match &packaged {
        Some(bytes) => image::ImageReader::new(std::io::Cursor::new(bytes.as_slice()))
            .with_guessed_format()
            .map_err(|e| e.to_string())?
            .decode(),
        None => image::ImageReader::open(path)
            .map_err(|e| e.to_string())?
            .with_guessed_format()
            .map_err(|e| e.to_string())?
            .decode(),
    };
    let decoded = reader.map_err(|e| e.to_string())?;
    let eight_bit = matches!(
        decoded,
        image::DynamicImage::ImageLuma8(_)
            | image::DynamicImage::ImageLumaA8(_)
            | image::DynamicImage::ImageRgb8(_)
            | image::DynamicImage::ImageRgba8(_)
    );
    let float = matches!(decoded, image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_));
    let srgb = match space {
        ColorSpace::Auto => eight_bit,
        ColorSpace::Srgb => !float,
        ColorSpace::Raw => false,
    };
    let (width, height) = (decoded.width(), decoded.height());
    let rgba = decoded.into_rgba32f();
    let decode = |c: f32| if srgb { srgb_to_linear(c) } else { c };
    let texels = rgba.pixels().map(|p| glam::Vec4::new(decode(p[0]), decode(p[1]), decode(p[2]), p[3])).collect();
    if width == 0 || height == 0 {
        return Err("an empty image".to_owned());
    }
    Ok(Rgba { width, height, texels })
}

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

/// A file inside a `.usdz` package: `path` is the package's path joined with the
/// file's path inside it (how [`resolve`] spells assets of a packaged layer).
/// `Ok(None)` when no ancestor of `path` is a package.
fn read_packaged(path: &Path) -> Result<Option<Vec<u8>>, String> {
    let mut package = path.parent();
    while let Some(p) = package {
        if p.is_file() {
            let is_usdz = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("usdz"));
            if !is_usdz {
                return Ok(None);
            }
            let inner = path.strip_prefix(p).map_err(|e| e.to_string())?;
            let name = inner.to_string_lossy().replace('\\', "/");
            let file = std::fs::File::open(p).map_err(|e| e.to_string())?;
            let mut zip = zip::ZipArchive::new(file).map_err(|e| e.to_string())?;
            let mut entry = zip.by_name(&name).map_err(|e| format!("{name} in {}: {e}", p.display()))?;
            // Package entries are small images; a corrupt size must not exhaust memory.
            if entry.size() > 1 << 30 {
                return Err(format!("{name}: {} bytes is too large for a texture", entry.size()));
            }
            let mut bytes = Vec::with_capacity(entry.size() as usize);
            std::io::Read::read_to_end(&mut entry, &mut bytes).map_err(|e| e.to_string())?;
            return Ok(Some(bytes));
        }
        package = p.parent();
    }
    Ok(None)
}

fn load_exr(path: &Path) -> Result<streak_shade::texture::Image, String> {
    exr_from(std::io::BufReader::new(std::fs::File::open(path).map_err(|e| e.to_string())?))
}

fn exr_from(reader: impl std::io::Read + std::io::Seek + Send) -> Result<streak_shade::texture::Image, String> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| (resolution.width(), vec![Vec3::ZERO; resolution.area()]),
            |(w, texels): &mut (usize, Vec<Vec3>), position, (r, g, b, _a): (f32, f32, f32, f32)| {
                texels[position.y() * *w + position.x()] = Vec3::new(r, g, b);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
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
/// resolved path when it has one (value resolution anchors a relative path at the
/// layer that authors it: a sublayer's or referenced layer's own directory), else
/// the path as written, relative to the stage file's directory, or inside the
/// stage's `.usdz` package (which openusd does not resolve into).
pub(crate) fn resolve(stage_file: &Path, authored: &str, resolved: Option<&str>) -> PathBuf {
    if let Some(r) = resolved.filter(|r| !r.is_empty() && Path::new(r).exists()) {
        return PathBuf::from(r);
    }
    let p = Path::new(authored);
    if p.is_absolute() {
        return p.to_path_buf();
    }
    // A packaged layer's relative assets live in its package: `pkg.usdz/inner/path`,
    // which the loader reads out of the zip.
    if stage_file.extension().is_some_and(|e| e.eq_ignore_ascii_case("usdz")) {
        return stage_file.join(p);
    }
    stage_file.parent().unwrap_or(Path::new(".")).join(p)
}
