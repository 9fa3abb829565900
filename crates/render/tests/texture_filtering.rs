//! Texture lookups are filtered over what a shading point stands for, in both modes
//! and for every kind of undersampling node: a checker far finer than a pixel
//! renders as its mean grey, not as the noise of point samples.

mod common;
use common::*;
use glam::{Vec2, Vec3, Vec4};
use std::sync::Arc;
use streak_render::{Level, RenderOptions, ShadingMode};
use streak_scene::{Input, Light, Material, PointSamples, Scene, TextureInput, VertexInput};
use streak_shade::texture::{Texture, Transform2d, Wrap};

/// Texels per side of the checker (one-texel cells).
const TEXELS: u32 = 512;

/// A smooth card (a grid of 16 x 16 quads with normals, so undersampling shares its
/// vertex and edge nodes) filling most of a 64-pixel image, with `st` from 0 to 1
/// across it and a one-texel black and white checker as its diffuse colour: each
/// pixel covers about 8 x 8 texels.
fn checker_card() -> Scene {
    tilted_checker_card(0.0, 1)
}

/// [`checker_card`] turned by `angle` (radians) about the x axis, its checker's
/// cells `cell` texels wide: seen at a slant, a pixel covers `1 / cos(angle)` times
/// as many texels along the slope as across it.
fn tilted_checker_card(angle: f32, cell: u32) -> Scene {
    let n = 16u32;
    let half = 2.6f32;
    let mut points = Vec::new();
    let mut st = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f32 / n as f32, j as f32 / n as f32);
            points.push(Vec3::new((2.0 * u - 1.0) * half, (2.0 * v - 1.0) * half, 0.0));
            // Off the texel grid, so that no lookup falls on a texel corner.
            st.push(Vec3::new(0.013 + 0.91 * u, 0.017 + 0.93 * v, 0.0));
        }
    }
    let at = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
        }
    }
    let count = points.len();
    let turn = glam::Mat3::from_rotation_x(angle);
    let points = points.into_iter().map(|p| turn * p).collect();
    let mut card = mesh(PointSamples::fixed(points), triangles, 0);
    card.normals = Some(Arc::new(PointSamples::fixed(vec![turn * Vec3::Z; count])));
    card.inputs = Arc::new(vec![VertexInput { input: Input::St, values: st, primvar: "primvars:st".into() }]);
    let texels = (0..TEXELS * TEXELS)
        .map(|k| {
            let (i, j) = (k % TEXELS / cell, k / TEXELS / cell);
            if (i + j).is_multiple_of(2) { Vec4::ONE } else { Vec4::new(0.0, 0.0, 0.0, 1.0) }
        })
        .collect();
    let texture = Texture::new(TEXELS, TEXELS, texels, [Wrap::Repeat; 2]).expect("a valid texture");
    let diffuse = TextureInput {
        input: Input::Diffuse,
        texture: Arc::new(texture),
        channel: None,
        scale: Vec4::ONE,
        bias: Vec4::ZERO,
        transform: Transform2d::default(),
    };
    // The base colour differs from the checker's mean: the texture is what shows.
    let material = Material { diffuse: Vec3::splat(0.2), ..Material::default() };
    let light = Light::distant(Vec3::NEG_Z, Vec3::ONE, 3.0, 0.0);
    let mut s = scene(vec![card], vec![material], vec![light]);
    s.textures = vec![vec![diffuse]];
    s
}

/// Mean and coefficient of variation of the luminance of the central 40 x 40 pixels.
fn spread(out: &streak_render::Output) -> (f32, f32) {
    spread_in(out, 12..52)
}

/// [`spread`] over the central 40 columns of `rows`.
fn spread_in(out: &streak_render::Output, rows: std::ops::Range<u32>) -> (f32, f32) {
    let values: Vec<f32> = rows
        .flat_map(|y| (12..52).map(move |x| (x, y)))
        .map(|(x, y)| {
            let p = out.film.rgba[(y * out.film.width + x) as usize];
            (p[0] + p[1] + p[2]) / 3.0
        })
        .collect();
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    let variance = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / values.len() as f32;
    (mean, variance.sqrt() / mean.max(1e-6))
}

#[test]
fn a_checker_finer_than_a_pixel_is_grey_in_every_mode() {
    let s = checker_card();
    let base = RenderOptions { shading: ShadingMode::Regular, ..options(64, 64) };
    let (grey, cv) = spread(&streak_render::render(&s, &base, &|_, _| {}).expect("renders"));
    assert!(cv < 0.05, "regular: a coefficient of variation of {cv}");
    let mut auto = base.clone();
    auto.shading = ShadingMode::Undersampled;
    let mut fixed = auto.clone();
    fixed.shading_rate = None;
    fixed.level = Level::new(3).expect("valid level");
    for (name, o) in [("auto", &auto), ("level 3", &fixed)] {
        let (mean, cv) = spread(&run(&s, o));
        assert!(cv < 0.05, "{name}: a coefficient of variation of {cv} (mean {mean})");
        assert!((mean - grey).abs() < 0.03 * grey, "{name}: mean {mean} against regular's {grey}");
    }
    // The checker is there: an unfiltered lookup at a texel centre is black or white.
    let t = &s.textures[0][0];
    let texel = |i: u32| (i as f32 + 0.5) / TEXELS as f32;
    let (a, b) = (t.value(Vec2::new(texel(0), texel(0)), 0.0), t.value(Vec2::new(texel(1), texel(0)), 0.0));
    assert!(a + b == Vec3::ONE && (a == Vec3::ZERO || a == Vec3::ONE), "{a} and {b}");
}

#[test]
fn a_checker_seen_at_a_slant_is_filtered_along_the_slope() {
    // Turned 70 degrees, the card's pixels each cover about 8 texels across and 23
    // along the slope, of a checker of 12-texel cells: the lookup filters over the
    // longer, about a period, so one sample per pixel sees about the checker's grey
    // (filtered over 8 texels, the cells show).
    let s = tilted_checker_card(70f32.to_radians(), 12);
    let mut o = RenderOptions { shading: ShadingMode::Regular, ..options(64, 64) };
    o.spp = 1;
    o.time_slices = 1;
    let (flat, _) = spread(&run(&checker_card(), &o));
    let rows = 28..36;
    for shading in [ShadingMode::Regular, ShadingMode::Undersampled] {
        o.shading = shading;
        let out = run(&s, &o);
        assert!(rows.clone().all(|y| out.film.rgba[(y * 64 + 32) as usize][3] == 1.0), "the card covers the rows");
        let (mean, cv) = spread_in(&out, rows.clone());
        assert!(cv < 0.06, "{shading:?}: a coefficient of variation of {cv} (mean {mean})");
        // Lit at a slant: the distant light along -z meets it at 70 degrees.
        let lit = flat * 70f32.to_radians().cos();
        assert!((mean - lit).abs() < 0.1 * lit, "{shading:?}: mean {mean} against {lit}");
    }
}
