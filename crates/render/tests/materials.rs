//! Normal maps, cutouts (`opacityThreshold`) and textured rect lights, against
//! hand-computed answers, in both shading modes.

mod common;

use common::{mesh, options, run, scene, square};
use glam::{Vec3, Vec4};
use std::f32::consts::FRAC_1_PI;
use std::sync::Arc;
use streak_render::{CacheScope, Output, RenderOptions, ShadingMode};
use streak_scene::{AnimatedTransform, Input, Light, Material, Mesh, PointSamples, Scene, TextureInput, VertexInput};
use streak_shade::texture::{Image, RectMap, Texture, Transform2d, Wrap};
use streak_trajectory::{AnimatedOp, XformOp};

/// The square of half-size `h` at the origin (z = 0, facing +Z) with `st` from
/// (0, 0) at its lower left to (1, 1) at its upper right and vertex normals +Z.
fn card(h: f32, material: usize) -> Mesh {
    let (p, t) = square(Vec3::ZERO, h);
    let mut m = mesh(PointSamples::fixed(p), t, material);
    m.normals = Some(PointSamples::fixed(vec![Vec3::Z; 4]).into());
    let st = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    m.inputs = Arc::new(vec![VertexInput { input: Input::St, values: st, primvar: "st".into() }]);
    m
}

/// A texture of `n` x `n` texels, `texel(column, row from the top)`.
fn texture(n: u32, texel: impl Fn(u32, u32) -> Vec4) -> Arc<Texture> {
    let texels = (0..n * n).map(|i| texel(i % n, i / n)).collect();
    Arc::new(Texture::new(n, n, texels, [Wrap::Clamp; 2]).expect("a texture"))
}

fn input(input: Input, texture: Arc<Texture>, channel: Option<usize>, scale: Vec4, bias: Vec4) -> TextureInput {
    TextureInput { input, texture, channel, scale, bias, transform: Transform2d::default() }
}

/// A normal map of the constant tangent-space normal `n`, encoded as UsdUVTexture
/// normal maps are (`(n + 1) / 2`, read with scale 2 and bias -1).
fn normal_map(n: Vec3) -> TextureInput {
    let encoded = ((n + Vec3::ONE) * 0.5).extend(1.0);
    input(
        Input::Normal,
        texture(4, |_, _| encoded),
        None,
        Vec4::new(2.0, 2.0, 2.0, 1.0),
        Vec4::new(-1.0, -1.0, -1.0, 0.0),
    )
}

fn white() -> Material {
    Material { diffuse: Vec3::ONE, specular: Vec3::ZERO, ..Material::default() }
}

fn modes() -> [RenderOptions; 3] {
    let base = || RenderOptions { spp: 4, time_slices: 1, motion: false, ..options(64, 64) };
    [
        RenderOptions { shading: ShadingMode::Regular, ..base() },
        RenderOptions { shading: ShadingMode::Undersampled, cache: CacheScope::Frame, ..base() },
        RenderOptions { shading: ShadingMode::Undersampled, cache: CacheScope::Bucket, ..base() },
    ]
}

fn pixel(out: &Output, x: u32, y: u32) -> [f32; 4] {
    out.film.rgba[(y * out.film.width + x) as usize]
}

/// The mean red of the pixels within `r` of the image's centre.
fn centre(out: &Output, r: u32) -> f32 {
    let (cx, cy) = (out.film.width / 2, out.film.height / 2);
    let mut sum = 0.0;
    let mut n = 0;
    for y in cy - r..cy + r {
        for x in cx - r..cx + r {
            sum += pixel(out, x, y)[0];
            n += 1;
        }
    }
    sum / n as f32
}

fn normal_mapped_card(map: Option<TextureInput>, light_from: Vec3, rotate_z: f32) -> Scene {
    let mut card = card(2.0, 0);
    if rotate_z != 0.0 {
        card.world_from_object = AnimatedTransform::identity()
            .then_local(vec![AnimatedOp { samples: vec![(0.0, XformOp::RotateZ(rotate_z))], inverse: false }]);
    }
    let mut s = scene(vec![card], vec![white()], vec![Light::distant(-light_from, Vec3::ONE, 1.0, 0.0)]);
    s.textures = vec![map.into_iter().collect()];
    s
}

#[test]
fn a_normal_map_tilting_the_normal_shades_like_the_tilted_normal() {
    let tilt = 30f32.to_radians();
    let (sin, cos) = tilt.sin_cos();
    let light_from = |d: Vec3| d.normalize();
    // Light from 45 degrees towards +X (or +Y): a normal tilted towards +s (+t)
    // meets it at 15 degrees, one tilted away at 75.
    let cases = [
        // (tangent-space normal, light from, card's rotation about Z, expected cosine)
        (Vec3::new(sin, 0.0, cos), Vec3::new(1.0, 0.0, 1.0), 0.0, 15f32.to_radians().cos()),
        (Vec3::new(-sin, 0.0, cos), Vec3::new(1.0, 0.0, 1.0), 0.0, 75f32.to_radians().cos()),
        (Vec3::new(0.0, sin, cos), Vec3::new(0.0, 1.0, 1.0), 0.0, 15f32.to_radians().cos()),
        // Tilted across the light's plane: only the normal's z meets it.
        (Vec3::new(0.0, sin, cos), Vec3::new(1.0, 0.0, 1.0), 0.0, cos * std::f32::consts::FRAC_1_SQRT_2),
        // Turned 90 degrees about Z, +s runs along world +Y: the tangent turns too.
        (Vec3::new(sin, 0.0, cos), Vec3::new(0.0, 1.0, 1.0), 90.0, 15f32.to_radians().cos()),
    ];
    for (n, from, rotate, expected) in cases {
        let s = normal_mapped_card(Some(normal_map(n)), light_from(from), rotate);
        for o in modes() {
            let out = run(&s, &o);
            // Lambert: albedo 1, irradiance 1, cos / pi; constant over the card.
            let got = centre(&out, 8);
            let want = expected * FRAC_1_PI;
            assert!(
                (got - want).abs() < 2e-3 * want.max(0.05),
                "{n} from {from} rot {rotate}, {:?}: {got} vs {want}",
                o.shading
            );
        }
    }
}

#[test]
fn a_flat_normal_map_renders_exactly_like_no_map() {
    let from = Vec3::new(0.3, -0.5, 1.0).normalize();
    let flat = normal_mapped_card(Some(normal_map(Vec3::Z)), from, 0.0);
    let plain = normal_mapped_card(None, from, 0.0);
    for o in modes() {
        let (a, b) = (run(&flat, &o), run(&plain, &o));
        let worst = a
            .film
            .rgba
            .iter()
            .zip(&b.film.rgba)
            .flat_map(|(p, q)| (0..4).map(move |c| (p[c] - q[c]).abs()))
            .fold(0.0f32, f32::max);
        assert!(worst <= 1e-6, "{:?}: {worst}", o.shading);
        assert!((centre(&a, 8) - from.z * FRAC_1_PI).abs() < 1e-4);
    }
}

/// A card of half-size 2 whose opacity is the alpha of `alpha`, with
/// `opacityThreshold` `threshold`, emitting 1 over black.
fn cutout_card(alpha: Arc<Texture>, threshold: f32) -> Scene {
    let m = Material { diffuse: Vec3::ZERO, emissive: Vec3::ONE, opacity_threshold: threshold, ..Material::default() };
    let mut s = scene(vec![card(2.0, 0)], vec![m], vec![]);
    s.textures = vec![vec![input(Input::Opacity, alpha, Some(3), Vec4::ONE, Vec4::ZERO)]];
    s
}

/// The card's area in pixels: 4 units of the 64 pixels' 10 * 20.955 / 35.
fn card_pixels() -> f32 {
    let side = 4.0 / (10.0 * 20.955 / 35.0) * 64.0;
    side * side
}

fn coverage(out: &Output) -> f32 {
    out.film.rgba.iter().map(|p| p[3]).sum()
}

#[test]
fn a_checker_cutout_covers_exactly_its_opaque_cells() {
    // 4 x 4 cells, opaque where column + row is even: half the card.
    let checker = texture(4, |x, y| Vec4::new(1.0, 1.0, 1.0, if (x + y) % 2 == 0 { 1.0 } else { 0.0 }));
    let s = cutout_card(checker, 0.5);
    let side = 4.0 / (10.0 * 20.955 / 35.0) * 64.0;
    let mut images = Vec::new();
    for o in modes() {
        let o = RenderOptions { spp: 16, ..o };
        let out = run(&s, &o);
        let covered = coverage(&out);
        // The cells' edges cross about 10 card widths of pixels, each off by at
        // most a sixteenth (16 stratified samples), and the errors average out.
        let expected = card_pixels() / 2.0;
        assert!((covered - expected).abs() < 0.003 * expected, "{:?}: {covered} vs {expected}", o.shading);
        // The centre of each cell: all or nothing, no partial transparency.
        let origin = 32.0 - side / 2.0;
        for cy in 0..4 {
            for cx in 0..4 {
                let x = (origin + (cx as f32 + 0.5) * side / 4.0) as u32;
                // Image rows go down; texture row 0 (the top) is at +Y, the image's top.
                let y = (origin + (cy as f32 + 0.5) * side / 4.0) as u32;
                let a = pixel(&out, x, y)[3];
                let opaque = (cx + cy) % 2 == 0;
                assert_eq!(a, if opaque { 1.0 } else { 0.0 }, "cell ({cx}, {cy}) at ({x}, {y})");
            }
        }
        images.push(out.film.rgba);
    }
    // The same visibility in both modes.
    let alpha = |i: &Vec<[f32; 4]>| i.iter().map(|p| p[3]).collect::<Vec<f32>>();
    assert_eq!(alpha(&images[0]), alpha(&images[1]));
    assert_eq!(alpha(&images[0]), alpha(&images[2]));
}

#[test]
fn a_threshold_makes_textured_opacity_all_or_nothing_and_without_one_it_is_stochastic() {
    let constant = |a: f32| texture(2, move |_, _| Vec4::new(1.0, 1.0, 1.0, a));
    let o = RenderOptions { spp: 16, ..modes()[0].clone() };
    let full = card_pixels();
    // Threshold 0.5: opacity 0.6 is wholly present, 0.4 wholly absent.
    let present = run(&cutout_card(constant(0.6), 0.5), &o);
    assert!((coverage(&present) - full).abs() < 0.003 * full, "{} vs {full}", coverage(&present));
    assert_eq!(pixel(&present, 32, 32)[3], 1.0);
    assert_eq!(coverage(&run(&cutout_card(constant(0.4), 0.5), &o)), 0.0);
    // At the threshold itself: present.
    assert_eq!(pixel(&run(&cutout_card(constant(0.5), 0.5), &o), 32, 32)[3], 1.0);
    // No threshold: 60 % of the samples see it.
    let partial = run(&cutout_card(constant(0.6), 0.0), &o);
    let share = coverage(&partial) / full;
    assert!((share - 0.6).abs() < 0.02, "{share}");
    // Deterministic.
    assert_eq!(partial.film.rgba, run(&cutout_card(constant(0.6), 0.0), &o).film.rgba);
}

#[test]
fn per_vertex_opacity_with_a_threshold_is_a_cutout() {
    // Opacity 0 on the left edge, 1 on the right: threshold 0.25 keeps the right
    // three quarters of the card.
    let m = Material { diffuse: Vec3::ZERO, emissive: Vec3::ONE, opacity_threshold: 0.25, ..Material::default() };
    let mut card = card(2.0, 0);
    let opacity = vec![Vec3::ZERO, Vec3::ONE, Vec3::ONE, Vec3::ZERO];
    let mut inputs = (*card.inputs).clone();
    inputs.push(VertexInput { input: Input::Opacity, values: opacity, primvar: "displayOpacity".into() });
    card.inputs = Arc::new(inputs);
    let out = run(&scene(vec![card], vec![m], vec![]), &RenderOptions { spp: 16, ..modes()[1].clone() });
    let expected = 0.75 * card_pixels();
    assert!((coverage(&out) - expected).abs() < 0.003 * expected, "{} vs {expected}", coverage(&out));
}

/// A cutout card of half-size 0.5 at height 1, left of the origin, whose shadow
/// (light travelling along (1, 0, -1)) falls on the middle of a white ground.
fn shadowed_ground(alpha: f32, threshold: f32) -> Scene {
    shadowed_ground_by(texture(2, move |_, _| Vec4::new(1.0, 1.0, 1.0, alpha)), threshold)
}

fn shadowed_ground_by(alpha: Arc<Texture>, threshold: f32) -> Scene {
    let (p, t) = square(Vec3::new(-1.0, 0.0, 1.0), 0.5);
    let mut blocker = mesh(PointSamples::fixed(p), t, 1);
    let st = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    blocker.inputs = Arc::new(vec![VertexInput { input: Input::St, values: st, primvar: "st".into() }]);
    let (p, t) = square(Vec3::ZERO, 3.0);
    let ground = mesh(PointSamples::fixed(p), t, 0);
    let cut = Material { opacity_threshold: threshold, ..white() };
    let light = Light::distant(Vec3::new(1.0, 0.0, -1.0), Vec3::ONE, 1.0, 0.0);
    let mut s = scene(vec![ground, blocker], vec![white(), cut], vec![light]);
    s.textures = vec![vec![], vec![input(Input::Opacity, alpha, Some(3), Vec4::ONE, Vec4::ZERO)]];
    s
}

#[test]
fn cutouts_cast_cutout_shadows_and_partial_opacity_casts_a_whole_shadow() {
    let lit = std::f32::consts::FRAC_1_SQRT_2 * FRAC_1_PI;
    for o in modes() {
        let at = |alpha: f32, threshold: f32| pixel(&run(&shadowed_ground(alpha, threshold), &o), 32, 32)[0];
        assert!(at(0.6, 0.5) < 1e-6, "{:?}: a present cutout shadows", o.shading);
        assert!((at(0.4, 0.5) - lit).abs() < 1e-4, "{:?}: an absent cutout casts nothing", o.shading);
        assert!(at(0.4, 0.0) < 1e-6, "{:?}: partial opacity is opaque to shadow rays", o.shading);
        // Opaque for s < 0.5 only: the blocker's left half (x in [-1.5, -1])
        // shadows x in [-0.5, 0] of the ground, its absent right half lets the
        // light reach x in [0, 0.5]: the crossing's own st decides.
        let half = texture(2, |x, _| Vec4::new(1.0, 1.0, 1.0, if x == 0 { 1.0 } else { 0.0 }));
        let out = run(&shadowed_ground_by(half, 0.5), &o);
        let pitch = 10.0 * 20.955 / 35.0 / 64.0;
        let column = |x: f32| (32.0 + x / pitch) as u32;
        assert!(pixel(&out, column(-0.25), 32)[0] < 1e-6, "{:?}: shadowed by the opaque half", o.shading);
        assert!((pixel(&out, column(0.25), 32)[0] - lit).abs() < 1e-4, "{:?}: lit through the cut", o.shading);
    }
}

/// A white plane 1 unit below a 1 x 1 rect light of radiance 2, whose +X half is
/// white and -X half black when `textured`.
fn rect_lit(textured: bool, height: f32) -> Scene {
    let (p, t) = square(Vec3::ZERO, 3.0);
    let plane = mesh(PointSamples::fixed(p), t, 0);
    let mut light = Light::Rect {
        center: Vec3::new(0.0, 0.0, height),
        u: Vec3::X * 0.5,
        v: Vec3::Y * 0.5,
        radiance: Vec3::splat(2.0),
        map: None,
        normalize: false,
        shadows: true,
    };
    if textured {
        let image = Image::new(2, 1, vec![Vec3::ONE, Vec3::ZERO]).expect("an image");
        light = light.with_rect_map(Arc::new(RectMap::new(image)));
    }
    scene(vec![plane], vec![white()], vec![light])
}

#[test]
fn a_half_black_rect_light_gives_half_the_light_and_its_white_half_lights_its_side() {
    let o = RenderOptions { light_samples: 64, spp: 4, shading: ShadingMode::Regular, ..modes()[0].clone() };
    // Far above: the texture's mean, half.
    let (plain, textured) = (centre(&run(&rect_lit(false, 8.0), &o), 4), centre(&run(&rect_lit(true, 8.0), &o), 4));
    assert!((textured / plain - 0.5).abs() < 0.005, "{textured} vs {plain}");
    // 1 unit above (the light then spans 10.7 pixels): at a pixel centre (x, y),
    // the exact irradiance of the white strip x' in [0, 0.5], y' in [-0.5, 0.5]:
    // pi L times the form factor of a parallel rectangle at height 1, by
    // inclusion-exclusion of the corner form factor F(a, b) (the receiver under a
    // corner of an a x b rectangle), extended oddly to negative a and b.
    let out = run(&rect_lit(true, 1.0), &RenderOptions { light_samples: 256, ..o });
    let pitch = 10.0 * 20.955 / 35.0 / 64.0;
    let corner = |a: f32, b: f32| {
        let (ra, rb) = ((a * a + 1.0).sqrt(), (b * b + 1.0).sqrt());
        (a / ra * (b / ra).atan() + b / rb * (a / rb).atan()) / (2.0 * std::f32::consts::PI)
    };
    let strip = |x: f32, y: f32| {
        let f = corner;
        let (x0, x1, y0, y1) = (0.0 - x, 0.5 - x, -0.5 - y, 0.5 - y);
        std::f32::consts::PI * 2.0 * (f(x1, y1) - f(x0, y1) - f(x1, y0) + f(x0, y0))
    };
    // Pixel (c, r): centre x = (c + 0.5 - 32) pitch, y = (32 - r - 0.5) pitch (rows
    // go down). Summed over 4 x 4 pixels around x = +-0.25: a pixel alone is
    // within about 1 % (the texture's edge makes the light samples noisy).
    let block = |x: f32| {
        let c0 = (32.0 + x / pitch) as u32 - 2;
        let (mut got, mut want) = (0.0, 0.0);
        for r in 30..34 {
            for c in c0..c0 + 4 {
                let (x, y) = ((c as f32 + 0.5 - 32.0) * pitch, (32.0 - r as f32 - 0.5) * pitch);
                got += pixel(&out, c, r)[0];
                want += strip(x, y) * FRAC_1_PI;
            }
        }
        (got / 16.0, want / 16.0)
    };
    let ((got_bright, bright), (got_dark, dark)) = (block(0.25), block(-0.25));
    assert!((got_bright / bright - 1.0).abs() < 0.005, "{got_bright} vs {bright}");
    assert!((got_dark / dark - 1.0).abs() < 0.005, "{got_dark} vs {dark}");
    assert!(got_bright > 1.4 * got_dark, "the white half lights the side it faces");
}

#[test]
fn a_normal_mapped_sphere_shades_its_shared_nodes_alike_whoever_asks() {
    // The frame cache shades a vertex or edge node once, for whichever triangle
    // asks first (which depends on buckets and threads): with per-vertex tangents
    // the image cannot depend on who that was.
    let mut ball = common::sphere(Vec3::ZERO, 2.5, 0);
    let (rings, segments) = (24u32, 48u32);
    let st = (0..=rings)
        .flat_map(|r| {
            (0..segments).map(move |s| Vec3::new(s as f32 / segments as f32, 1.0 - r as f32 / rings as f32, 0.0))
        })
        .collect();
    ball.inputs = Arc::new(vec![VertexInput { input: Input::St, values: st, primvar: "st".into() }]);
    let bumps = texture(16, |x, y| {
        let n = Vec3::new((x as f32 * 0.9).sin() * 0.5, (y as f32 * 1.3).cos() * 0.5, 1.0).normalize();
        ((n + Vec3::ONE) * 0.5).extend(1.0)
    });
    let map = input(Input::Normal, bumps, None, Vec4::new(2.0, 2.0, 2.0, 1.0), Vec4::new(-1.0, -1.0, -1.0, 0.0));
    let light = Light::distant(Vec3::new(-1.0, -0.5, -1.0), Vec3::ONE, 3.0, 0.0);
    let mut s = scene(vec![ball], vec![white()], vec![light]);
    s.textures = vec![vec![map]];
    // At a fixed level every bucket asks for the same nodes; with the shading rate
    // a bucket picks its triangles' levels from what it sees, so only the thread
    // count is free there.
    let frame = |bucket: u32, threads: usize, level: Option<u8>| RenderOptions {
        bucket_size: bucket,
        threads: Some(threads),
        shading: ShadingMode::Undersampled,
        cache: CacheScope::Frame,
        level: level.and_then(streak_render::Level::new).unwrap_or(streak_render::Level::MAX),
        shading_rate: if level.is_some() { None } else { Some(1.0) },
        ..modes()[1].clone()
    };
    let a = run(&s, &frame(8, 1, Some(2)));
    assert_eq!(a.film.rgba, run(&s, &frame(32, 2, Some(2))).film.rgba);
    assert_eq!(run(&s, &frame(16, 1, None)).film.rgba, run(&s, &frame(16, 2, None)).film.rgba);
    // And the map does something.
    let plain = {
        let mut p = s.clone();
        p.textures = vec![vec![]];
        run(&p, &frame(8, 1, Some(2)))
    };
    assert!(common::psnr(&a, &plain) < 40.0, "{}", common::psnr(&a, &plain));
}
