//! EXR and PNG files.

use exr::prelude::*;
use std::path::Path;
use streak_render::Film;

/// What a streak EXR says about itself besides its pixels.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExrMeta {
    /// Everything that decides the pixels (scene, frame, camera, options), as one line:
    /// the `streak.render` attribute. Tiles of one frame agree on it.
    pub render: String,
    /// `I/N` for part I of an N-way split (the `streak.tile` attribute); `None` for a
    /// whole frame.
    pub tile: Option<(u32, u32)>,
}

const RENDER_ATTRIBUTE: &str = "streak.render";
const TILE_ATTRIBUTE: &str = "streak.tile";

/// One float channel of an EXR layer.
pub type Channel = (String, Vec<f32>);

/// Writes RGBA, `Z` (nearest depth) and the per-pixel cost layers
/// `cost.sampleTests` and `cost.shaderEvals`, all 32-bit float, over the film's data
/// window (the whole image, or a tile's part of it).
pub fn write_exr(path: &Path, film: &Film, meta: &ExrMeta) -> std::result::Result<(), String> {
    let component = |c: usize| film.rgba.iter().map(|p| p[c]).collect::<Vec<f32>>();
    let channels = vec![
        ("R".to_owned(), component(0)),
        ("G".to_owned(), component(1)),
        ("B".to_owned(), component(2)),
        ("A".to_owned(), component(3)),
        ("Z".to_owned(), film.depth.clone()),
        ("cost.sampleTests".to_owned(), film.sample_tests.clone()),
        ("cost.shaderEvals".to_owned(), film.shading.clone()),
    ];
    let window = DataWindow { display: film.display, origin: film.origin, size: [film.width, film.height] };
    write_channels(path, &window, channels, meta)
}

/// Where an EXR's pixels sit: the full image's size and the part of it held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DataWindow {
    pub display: [u32; 2],
    pub origin: [u32; 2],
    pub size: [u32; 2],
}

/// Writes float `channels` over `window`, through a temporary file in the same
/// directory renamed into place when complete: a killed render never leaves a
/// truncated EXR under the final name. Whole frames and merged tiles go through here,
/// so that the two are the same bytes.
pub fn write_channels(
    path: &Path,
    window: &DataWindow,
    channels: Vec<Channel>,
    meta: &ExrMeta,
) -> std::result::Result<(), String> {
    let list = channels.into_iter().map(|(name, values)| AnyChannel::new(name.as_str(), FlatSamples::F32(values)));
    let channels = AnyChannels::sort(list.collect());
    let mut attributes = LayerAttributes { software_name: Some(Text::from("streak")), ..LayerAttributes::default() };
    attributes.layer_position = Vec2(window.origin[0] as i32, window.origin[1] as i32);
    // One attribute per map: the maps are hash maps, and a single entry keeps the
    // file's bytes independent of their order.
    attributes.other.insert(Text::from(RENDER_ATTRIBUTE), AttributeValue::Text(Text::from(meta.render.as_str())));
    let size = (window.size[0] as usize, window.size[1] as usize);
    // Chunks in increasing order: with `Unspecified`, exr writes them in the order its
    // threads finish, and the same pixels would not always be the same bytes.
    let encoding = Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS };
    let layer = Layer::new(size, attributes, encoding, channels);
    let display = IntegerBounds::new((0, 0), (window.display[0] as usize, window.display[1] as usize));
    let mut image_attributes = ImageAttributes::new(display);
    if let Some((i, n)) = meta.tile {
        image_attributes
            .other
            .insert(Text::from(TILE_ATTRIBUTE), AttributeValue::Text(Text::from(format!("{i}/{n}").as_str())));
    }
    let image = Image::new(image_attributes, layer);
    atomic_write(path, |tmp| {
        image.write().to_file(tmp).map_err(|e| format!("{}: cannot write EXR: {e}", path.display()))
    })
}

/// Runs `write` on a temporary name beside `path`, then renames it to `path`; on
/// failure the temporary file is removed.
pub fn atomic_write(
    path: &Path,
    write: impl FnOnce(&Path) -> std::result::Result<(), String>,
) -> std::result::Result<(), String> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.partial", std::process::id()));
    if let Err(e) = write(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: cannot move the finished file into place: {e}", path.display())
    })
}

/// A streak EXR read back whole: its window, its float channels (sorted by name) and
/// what it says about itself.
#[derive(Debug, Clone)]
pub struct ExrFile {
    pub window: DataWindow,
    pub channels: Vec<Channel>,
    pub meta: ExrMeta,
}

/// Reads a single-layer, all-float EXR as streak writes them.
pub fn read_exr(path: &Path) -> std::result::Result<ExrFile, String> {
    let bad = |m: String| format!("{}: {m}", path.display());
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .all_layers()
        .all_attributes()
        .from_file(path)
        .map_err(|e| bad(format!("cannot read EXR: {e}")))?;
    let [layer] = image.layer_data.as_slice() else {
        return Err(bad(format!("has {} layers; streak writes one", image.layer_data.len())));
    };
    let display = image.attributes.display_window;
    if display.position != Vec2(0, 0) {
        return Err(bad(format!("display window starts at {:?}, not at 0,0", display.position)));
    }
    let position = layer.attributes.layer_position;
    let (Ok(x), Ok(y)) = (u32::try_from(position.0), u32::try_from(position.1)) else {
        return Err(bad(format!("data window starts at {position:?}, outside the image")));
    };
    let window = DataWindow {
        display: [display.size.0 as u32, display.size.1 as u32],
        origin: [x, y],
        size: [layer.size.0 as u32, layer.size.1 as u32],
    };
    if window.origin[0] + window.size[0] > window.display[0] || window.origin[1] + window.size[1] > window.display[1] {
        return Err(bad("data window reaches outside the display window".into()));
    }
    let mut channels = Vec::new();
    for channel in &layer.channel_data.list {
        let FlatSamples::F32(values) = &channel.sample_data else {
            return Err(bad(format!("channel {} is not 32-bit float", channel.name)));
        };
        channels.push((channel.name.to_string(), values.clone()));
    }
    let text = |map: &std::collections::HashMap<Text, AttributeValue>, key: &str| match map.get(&Text::from(key)) {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    };
    let render = text(&layer.attributes.other, RENDER_ATTRIBUTE)
        .or_else(|| text(&image.attributes.other, RENDER_ATTRIBUTE))
        .ok_or_else(|| bad(format!("has no {RENDER_ATTRIBUTE} attribute: not written by streak")))?;
    // A single-part file has one header: on reading, exr may put a custom attribute
    // in either map.
    let tile =
        match text(&image.attributes.other, TILE_ATTRIBUTE).or_else(|| text(&layer.attributes.other, TILE_ATTRIBUTE)) {
            None => None,
            Some(t) => Some(parse_tile(&t).map_err(|m| bad(format!("{TILE_ATTRIBUTE} attribute: {m}")))?),
        };
    Ok(ExrFile { window, channels, meta: ExrMeta { render, tile } })
}

/// `I/N` with `1 <= I <= N`, as `--tile` and the `streak.tile` attribute spell it.
pub fn parse_tile(s: &str) -> std::result::Result<(u32, u32), String> {
    let (i, n) = s.split_once('/').ok_or_else(|| format!("expected I/N, got '{s}'"))?;
    let i: u32 = i.trim().parse().map_err(|_| format!("bad tile number in '{s}'"))?;
    let n: u32 = n.trim().parse().map_err(|_| format!("bad tile count in '{s}'"))?;
    if n == 0 || i == 0 || i > n {
        return Err(format!("tile {i}/{n}: tiles are numbered 1 to N"));
    }
    Ok((i, n))
}

/// Writes an 8-bit sRGB preview of the colour over black (of the data window: a
/// tile's preview is the tile), through a temporary file like [`write_channels`].
pub fn write_png(path: &Path, film: &Film) -> std::result::Result<(), String> {
    let rgb: Vec<[f32; 3]> = film.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect();
    write_png_rgb(path, film.width, film.height, &rgb)
}

/// [`write_png`] of the `R`, `G` and `B` channels of an EXR's channels.
pub fn write_png_channels(path: &Path, window: &DataWindow, channels: &[Channel]) -> std::result::Result<(), String> {
    let get = |name: &str| {
        channels
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v)
            .ok_or_else(|| format!("{}: no {name} channel to preview", path.display()))
    };
    let (r, g, b) = (get("R")?, get("G")?, get("B")?);
    let rgb: Vec<[f32; 3]> = r.iter().zip(g).zip(b).map(|((r, g), b)| [*r, *g, *b]).collect();
    write_png_rgb(path, window.size[0], window.size[1], &rgb)
}

fn write_png_rgb(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> std::result::Result<(), String> {
    let bytes: Vec<u8> = rgb.iter().flat_map(|p| p.map(srgb_byte)).collect();
    atomic_write(path, |tmp| {
        image::save_buffer_with_format(tmp, &bytes, width, height, image::ColorType::Rgb8, image::ImageFormat::Png)
            .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
    })
}

/// 8-bit sRGB of linear RGB, as [`write_png`] writes it.
pub fn srgb_bytes(rgb: &[[f32; 3]]) -> Vec<u8> {
    rgb.iter().flat_map(|p| p.map(srgb_byte)).collect()
}

fn srgb_byte(linear: f32) -> u8 {
    let c = if linear.is_finite() { linear.clamp(0.0, 1.0) } else { 0.0 };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// RGB of an EXR's first RGBA layer.
pub struct RgbImage {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[f32; 3]>,
}

pub fn read_rgb(path: &Path) -> std::result::Result<RgbImage, String> {
    let image = read_first_rgba_layer_from_file(
        path,
        |resolution, _| RgbImage {
            width: resolution.width(),
            height: resolution.height(),
            rgb: vec![[0.0; 3]; resolution.area()],
        },
        |img: &mut RgbImage, position, (r, g, b, _a): (f32, f32, f32, f32)| {
            let i = position.y() * img.width + position.x();
            img.rgb[i] = [r, g, b];
        },
    )
    .map_err(|e| format!("{}: cannot read EXR: {e}", path.display()))?;
    Ok(image.layer_data.channel_data.pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_encoding_endpoints() {
        assert_eq!(srgb_byte(0.0), 0);
        assert_eq!(srgb_byte(1.0), 255);
        assert_eq!(srgb_byte(f32::NAN), 0);
        assert_eq!(srgb_byte(0.214_041_14), 128);
    }
}
