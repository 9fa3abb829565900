//! EXR and PNG files.

use exr::prelude::*;
use std::path::Path;
use streak_render::Film;

/// Writes RGBA, `Z` (nearest depth) and the per-pixel cost layers
/// `cost.sampleTests` and `cost.shaderEvals`, all 32-bit float.
pub fn write_exr(path: &Path, film: &Film) -> std::result::Result<(), String> {
    let channel = |name: &str, values: Vec<f32>| AnyChannel::new(name, FlatSamples::F32(values));
    let component = |c: usize| film.rgba.iter().map(|p| p[c]).collect::<Vec<f32>>();
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        channel("R", component(0)),
        channel("G", component(1)),
        channel("B", component(2)),
        channel("A", component(3)),
        channel("Z", film.depth.clone()),
        channel("cost.sampleTests", film.sample_tests.clone()),
        channel("cost.shaderEvals", film.shading.clone()),
    ]));
    let attributes = LayerAttributes { software_name: Some(Text::from("streak")), ..LayerAttributes::default() };
    let layer = Layer::new((film.width as usize, film.height as usize), attributes, Encoding::FAST_LOSSLESS, channels);
    Image::from_layer(layer).write().to_file(path).map_err(|e| format!("{}: cannot write EXR: {e}", path.display()))
}

/// Writes an 8-bit sRGB preview of the colour over black.
pub fn write_png(path: &Path, film: &Film) -> std::result::Result<(), String> {
    let mut bytes = Vec::with_capacity(film.rgba.len() * 3);
    for p in &film.rgba {
        bytes.extend([p[0], p[1], p[2]].map(srgb_byte));
    }
    image::save_buffer(path, &bytes, film.width, film.height, image::ColorType::Rgb8)
        .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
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
