//! Texture files: EXR through `exr`, PNG, JPEG and Radiance HDR through `image`, to
//! linear RGB.
//!
//! Colour spaces follow UsdUVTexture's `sourceColorSpace`: `sRGB` decodes the
//! colour channels (never alpha) with the sRGB transfer function, `raw` takes the
//! values as they are, and `auto` means sRGB for 8-bit images and raw for 16-bit
//! and float ones (EXR, HDR are linear).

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
        return match &packaged {
            Some(bytes) => exr_from(std::io::Cursor::new(bytes)),
            None => exr_from(std::io::BufReader::new(std::fs::File::open(path).map_err(|e| e.to_string())?)),
        };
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

/// Reads `path` (or the file of that name inside a `.usdz` package) into linear
/// RGB, colours decoded as [`ColorSpace::Auto`] says, or says why not (one line,
/// without the path): the images lights read.
pub(crate) fn load(path: &Path) -> Result<Image, String> {
    let rgba = load_rgba(path, ColorSpace::Auto)?;
    Image::new(rgba.width, rgba.height, rgba.texels.iter().map(|t| t.truncate()).collect())
        .ok_or_else(|| "an empty image".to_owned())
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

/// An EXR's first valid layer at its largest resolution, as linear RGBA (alpha 1
/// where it has no `A` channel).
fn exr_from(reader: impl std::io::Read + std::io::Seek + Send) -> Result<Rgba, String> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |resolution, _| (resolution.width(), vec![glam::Vec4::ZERO; resolution.area()]),
            |(w, texels): &mut (usize, Vec<glam::Vec4>), position, (r, g, b, a): (f32, f32, f32, f32)| {
                texels[position.y() * *w + position.x()] = glam::Vec4::new(r, g, b, a);
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_buffered(reader)
        .map_err(|e| e.to_string())?;
    let size = image.layer_data.size;
    let (_, texels) = image.layer_data.channel_data.pixels;
    if size.width() == 0 || size.height() == 0 {
        return Err("an empty image".to_owned());
    }
    Ok(Rgba { width: size.width() as u32, height: size.height() as u32, texels })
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
