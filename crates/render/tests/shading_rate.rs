//! `--level auto`: a shading rate instead of a fixed level, right for big triangles
//! (walls, floors) and for hair alike.

mod common;
use common::*;
use glam::Vec3;
use streak_render::{Level, RenderOptions, ShadingMode};
use streak_scene::{Light, Material, PointSamples, Scene};

/// A sphere in front of a wall (one quad), lit by a DistantLight from 30 degrees to
/// the side: the sphere's shadow falls on the wall, right of the sphere.
fn wall_and_sphere() -> Scene {
    let (p, t) = square(Vec3::new(0.0, 0.0, -1.0), 4.0);
    let wall = mesh(PointSamples::fixed(p), t, 0);
    let ball = sphere(Vec3::new(0.0, 0.0, 2.0), 0.8, 0);
    let white = Material { diffuse: Vec3::splat(0.8), ..Material::default() };
    let angle = 30f32.to_radians();
    let light = Light::distant(Vec3::new(angle.sin(), 0.0, -angle.cos()), Vec3::ONE, 3.0, 0.0);
    let mut s = scene(vec![wall, ball], vec![white], vec![light]);
    s.aspect_ratio_conform_policy = streak_raster::ConformPolicy::AdjustApertureHeight;
    s
}

fn options_for(mode: ShadingMode) -> RenderOptions {
    let mut o = options(160, 120);
    o.shading = mode;
    o
}

fn luminance(out: &streak_render::Output, x: u32, y: u32) -> f32 {
    let p = out.film.rgba[(y * out.film.width + x) as usize];
    (p[0] + p[1] + p[2]) / 3.0
}

#[test]
fn the_default_keeps_a_walls_shadow() {
    let scene = wall_and_sphere();
    let auto = run(&scene, &options_for(ShadingMode::Undersampled));
    let regular = run(&scene, &options_for(ShadingMode::Regular));
    assert_eq!(RenderOptions::default().shading_rate, Some(1.0), "auto is the default");
    // The shadow's centre: the sphere's centre projected along the light onto the
    // wall, x = 3 tan 30 = 1.73 at depth 11; 160 px span 11 * 20.955 / 35 units.
    let px_per_unit = 160.0 / (11.0 * 20.955 / 35.0);
    let shadow_x = (80.0 + 3.0 * 30f32.to_radians().tan() * px_per_unit) as u32;
    let lit_x = 160 - shadow_x;
    for (name, out) in [("auto", &auto), ("regular", &regular)] {
        let (dark, lit) = (luminance(out, shadow_x, 60), luminance(out, lit_x, 60));
        assert!(dark < 0.3 * lit, "{name}: shadow {dark} vs lit {lit}");
    }
    let db = psnr(&auto, &regular);
    assert!(db >= 35.0, "auto against regular: {db:.1} dB");
    // The wall's two triangles are finer than the subdivision tables' level 8 (their
    // 275-pixel diagonal wants 512 segments: level 10, shaded lazily), the sphere's
    // small ones coarse.
    let h = &auto.stats.level_histogram;
    assert_eq!(h.iter().sum::<u64>(), auto.stats.triangles as u64);
    assert_eq!(h.len(), 11, "{h:?}");
    assert_eq!(h[10], 2, "the wall at level 10: {h:?}");
    // Lazily: the nodes shaded follow the visible area at the rate (about one per
    // pixel), not the wall's 2 x 131,841 level-10 nodes.
    let pixels = u64::from(auto.film.width * auto.film.height);
    assert!(auto.stats.shading_samples < 2 * pixels, "{} nodes for {pixels} pixels", auto.stats.shading_samples);
}

#[test]
fn a_big_glossy_triangle_keeps_its_highlight() {
    let p = vec![Vec3::new(-3.0, -2.5, 0.0), Vec3::new(3.0, -2.5, 0.0), Vec3::new(0.0, 3.0, 0.0)];
    let glossy =
        Material { diffuse: Vec3::splat(0.2), specular: Vec3::splat(0.8), roughness: 0.3, ..Material::default() };
    let light = Light::sphere(Vec3::new(0.5, 0.3, 4.0), 0.2, Vec3::ONE, 20.0, 0.0);
    let mut s = scene(vec![mesh(PointSamples::fixed(p), vec![[0, 1, 2]], 0)], vec![glossy], vec![light]);
    s.aspect_ratio_conform_policy = streak_raster::ConformPolicy::AdjustApertureHeight;
    // The sphere is sampled: enough rays that its soft light is smooth at every node,
    // as the highlight's shape is the point here, not noise.
    let options_for = |mode| RenderOptions { light_samples: 16, ..options_for(mode) };
    let auto = run(&s, &options_for(ShadingMode::Undersampled));
    let regular = run(&s, &options_for(ShadingMode::Regular));
    let db = psnr(&auto, &regular);
    assert!(db >= 35.0, "auto against regular: {db:.1} dB");
    // The fixed level 2 of the original smears the highlight over the triangle.
    let mut fixed = options_for(ShadingMode::Undersampled);
    fixed.shading_rate = None;
    fixed.level = Level::new(2).expect("valid level");
    let coarse = psnr(&run(&s, &fixed), &regular);
    assert!(coarse < db - 5.0, "level 2 {coarse:.1} dB vs auto {db:.1} dB");
}

#[test]
fn auto_is_deterministic_across_threads_and_hair_stays_coarse() {
    let s = streak_scene::builtin::fur_ball();
    let mut o = options(96, 72);
    o.spp = 8;
    o.time_slices = 8;
    o.threads = Some(1);
    let one = run(&s, &o);
    o.threads = Some(3);
    let three = run(&s, &o);
    assert!(one.film.rgba == three.film.rgba);
    assert_eq!(one.stats.shading_samples, three.stats.shading_samples);
    // The hair ribbons' triangles (narrower than a pixel) are shaded at their vertices.
    let h = &one.stats.level_histogram;
    let hair = s.meshes.iter().filter(|m| m.tangents.is_some()).map(|m| m.triangles.len() as u64).sum::<u64>();
    assert!(h[0] + h[1] >= hair, "{h:?}, {hair} hair triangles");
}

#[test]
fn on_dense_fur_auto_costs_about_level_one_and_looks_no_worse() {
    // Fur dense enough to hide its body, as on production fur (and on the
    // `fur_ball_20k` fixture): auto shades hair at level 1 and pays little for the
    // body seen between hairs. (A sparse ball, whose body shows, costs more under
    // auto, and rightly: level 1 smears the body's shadows.) The ball stands still
    // here, so that no turn of the ball blurs the reference: level 1's coarse
    // Gouraud shading of the body imitates that blur, and on this ball moving it
    // scores 0.13 dB above auto (on the moving `fur_ball_20k`, auto is 0.001 dB
    // above level 1).
    let mut s = streak_scene::builtin::fur_ball_with(24_000);
    s.motion_blur = false;
    let mut o = options(160, 120);
    o.spp = 8;
    o.time_slices = 8;
    let auto = run(&s, &o);
    let mut fixed = o.clone();
    fixed.shading_rate = None;
    fixed.level = Level::new(1).expect("valid level");
    let one = run(&s, &fixed);
    let mut reference = o.clone();
    reference.shading = ShadingMode::Regular;
    reference.spp = 64;
    reference.time_slices = 64;
    let reference = run(&s, &reference);
    let (a, b) = (auto.stats.shading_samples, one.stats.shading_samples);
    assert!(a as f64 <= 1.1 * b as f64, "auto shades {a} nodes, level 1 {b}");
    let (da, d1) = (psnr(&auto, &reference), psnr(&one, &reference));
    let h = &auto.stats.level_histogram;
    let hair = s.meshes.iter().filter(|m| m.tangents.is_some()).map(|m| m.triangles.len() as u64).sum::<u64>();
    assert!(h[0] + h[1] >= hair, "{h:?}, {hair} hair triangles");
    assert!(da >= d1, "auto {da:.2} dB against level 1's {d1:.2} dB");
}
