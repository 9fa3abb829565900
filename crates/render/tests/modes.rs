//! Regular against undersampled shading, and the undersampling counts.

mod common;
use common::*;
use glam::Vec3;
use streak_render::{CacheScope, Level, ShadingMode};
use streak_scene::{Light, Material, PointSamples};

fn lit_triangle() -> streak_scene::Scene {
    let points =
        PointSamples::fixed(vec![Vec3::new(-2.0, -2.0, 0.0), Vec3::new(2.5, -1.5, 0.0), Vec3::new(-1.0, 2.5, 0.0)]);
    let m = Material {
        diffuse: Vec3::new(0.8, 0.6, 0.4),
        specular: Vec3::splat(0.2),
        roughness: 0.5,
        ..Material::default()
    };
    let light = Light::sphere(Vec3::new(1.0, 1.0, 4.0), 0.2, Vec3::ONE, 40.0, 0.0);
    scene(vec![mesh(points, vec![[0, 1, 2]], 0)], vec![m], vec![light])
}

#[test]
fn static_lit_triangle_agrees_between_modes() {
    let s = lit_triangle();
    let mut o = options(64, 64);
    o.shading = ShadingMode::Regular;
    let regular = run(&s, &o);
    o.shading = ShadingMode::Undersampled;
    o.level = Level::new(4).expect("valid level");
    o.shading_rate = None;
    let under = run(&s, &o);
    let p = psnr(&regular, &under);
    assert!(p > 30.0, "PSNR {p:.2} dB");
    // Same visibility: identical coverage and sample counts.
    assert_eq!(regular.stats.visible_samples, under.stats.visible_samples);
    for (a, b) in regular.film.rgba.iter().zip(&under.film.rgba) {
        assert_eq!(a[3], b[3]);
    }
    // Lit where the triangle is, black elsewhere.
    let centre = regular.film.rgba[32 * 64 + 28];
    assert!(centre[0] > 0.05 && centre[3] == 1.0, "{centre:?}");
    assert_eq!(regular.film.rgba[0], [0.0; 4]);
}

#[test]
fn one_triangle_in_one_bucket_costs_the_level_node_count() {
    let s = lit_triangle();
    for (level, nodes) in [(0u8, 1u64), (1, 3), (2, 6), (3, 15), (4, 45), (5, 153)] {
        let mut o = options(64, 64);
        o.bucket_size = 64;
        o.level = Level::new(level).expect("valid level");
        o.shading_rate = None;
        let out = run(&s, &o);
        assert_eq!(out.stats.buckets, 1);
        assert_eq!(out.stats.shading_samples, nodes, "level {level}");
    }
}

#[test]
fn level_zero_is_flat() {
    let s = lit_triangle();
    let mut o = options(64, 64);
    o.bucket_size = 64;
    o.level = Level::ZERO;
    o.shading_rate = None;
    let out = run(&s, &o);
    let full: Vec<[f32; 4]> = out.film.rgba.iter().copied().filter(|p| p[3] == 1.0).collect();
    assert!(full.len() > 100);
    let distinct: std::collections::BTreeSet<[u32; 4]> = full.iter().map(|p| p.map(f32::to_bits)).collect();
    assert_eq!(
        distinct.len(),
        1,
        "interior pixels differ at level 0: {:?}",
        distinct.iter().take(3).collect::<Vec<_>>()
    );
}

#[test]
fn smaller_buckets_mean_a_smaller_cache() {
    let s = streak_scene::builtin::fur_ball();
    let mut o = options(160, 120);
    o.spp = 4;
    o.time_slices = 4;
    // The per-bucket cache: its size follows the bucket's (the frame cache's does not).
    o.cache = streak_render::CacheScope::Bucket;
    o.bucket_size = 64;
    let big = run(&s, &o).stats.cache_peak_bytes;
    o.bucket_size = 16;
    let small = run(&s, &o).stats.cache_peak_bytes;
    assert!(small < big && small > 0, "{small} vs {big}");
}

#[test]
fn regular_shading_sees_a_highlight_move_undersampled_does_not() {
    // A quad sweeping under a small light: regular shading changes along the streak
    // as the lighting does; undersampled shading at the centre of the shutter keeps
    // one colour per triangle along the whole streak at level 0.
    let (p, t) = square(Vec3::ZERO, 0.5);
    let mut m = mesh(PointSamples::fixed(p), t, 0);
    m.world_from_object = translate_x(-2.0, 2.0);
    let light = Light::sphere(Vec3::new(-2.0, 0.0, 1.0), 0.1, Vec3::ONE, 50.0, 0.0);
    let s = scene(vec![m], vec![Material { diffuse: Vec3::ONE, ..Material::default() }], vec![light]);
    let mut o = options(64, 64);
    // Enough rays towards the sphere that its soft lighting is smooth: this is about
    // when shading happens, not about noise.
    o.light_samples = 16;
    o.shading = ShadingMode::Regular;
    let regular = run(&s, &o);
    o.shading = ShadingMode::Undersampled;
    o.level = Level::ZERO;
    o.shading_rate = None;
    let under = run(&s, &o);
    let row = 32 * 64;
    // Colour without coverage (the streak covers each pixel a quarter of the shutter).
    let unpremultiplied = |p: [f32; 4]| if p[3] > 0.0 { p[0] / p[3] } else { 0.0 };
    let left = |out: &streak_render::Output| unpremultiplied(out.film.rgba[row + 14]);
    let right = |out: &streak_render::Output| unpremultiplied(out.film.rgba[row + 50]);
    assert!(left(&regular) > 2.0 * right(&regular), "{} vs {}", left(&regular), right(&regular));
    assert!(
        (left(&under) - right(&under)).abs() < 0.25 * left(&under).max(right(&under)),
        "{} vs {}",
        left(&under),
        right(&under)
    );
}

#[test]
fn invalid_options_are_errors_not_panics() {
    let s = lit_triangle();
    let bad = [
        streak_render::RenderOptions { width: 0, ..options(8, 8) },
        streak_render::RenderOptions { spp: 0, ..options(8, 8) },
        streak_render::RenderOptions { time_slices: 0, ..options(8, 8) },
        streak_render::RenderOptions { motion_tolerance: f32::NAN, ..options(8, 8) },
        streak_render::RenderOptions { threads: Some(0), ..options(8, 8) },
        streak_render::RenderOptions { shade_moments: 0, ..options(8, 8) },
        streak_render::RenderOptions { shade_moments: streak_render::MAX_SHADE_MOMENTS + 1, ..options(8, 8) },
        // A bucket of 4096 x 4096 pixels of 4096 samples: more than 32-bit sample
        // indices hold.
        streak_render::RenderOptions { bucket_size: 4096, spp: 4096, ..options(4096, 4096) },
        streak_render::RenderOptions {
            filter: streak_render::Filter { kind: streak_render::FilterKind::Gaussian, radius: 1e9 },
            ..options(8, 8)
        },
        streak_render::RenderOptions {
            filter: streak_render::Filter { kind: streak_render::FilterKind::Box, radius: f32::NAN },
            ..options(8, 8)
        },
    ];
    for o in bad {
        assert!(streak_render::render(&s, &o, &|_, _| {}).is_err(), "{o:?}");
    }
}

#[test]
fn a_highlight_fixed_in_space_stays_compact_in_regular_mode_and_is_dragged_undersampled() {
    // A glossy card slides 2 units (about 21 px) under a point light while the
    // camera looks on: the highlight, where light and eye meet the mirror direction,
    // stays at x = 0 in space. Regular shading sees it there at every sample's time;
    // undersampled shading shades the card once, mid-shutter, and every moment of the
    // card carries that colour along: the highlight is dragged over the motion.
    let (p, t) = square(Vec3::ZERO, 3.0);
    let mut card = mesh(PointSamples::fixed(p), t, 0);
    card.world_from_object = translate_x(-1.0, 1.0);
    let glossy =
        Material { diffuse: Vec3::splat(0.02), specular: Vec3::splat(0.9), roughness: 0.12, ..Material::default() };
    let light =
        Light::sphere(Vec3::new(0.0, 0.0, 3.0), 0.0, Vec3::ONE, 30.0, 0.0).normalized(true).treated_as_point(true);
    let s = scene(vec![card], vec![glossy], vec![light]);
    let mut o = options(64, 64);
    o.spp = 32;
    o.time_slices = 32;
    // The width, in pixels, of the middle 80% of the middle row's light (robust to the
    // noise of a highlight that few time samples see).
    let width = |out: &streak_render::Output| {
        let row: Vec<f32> = (0..64).map(|x| out.film.rgba[32 * 64 + x][1]).collect();
        let total: f32 = row.iter().sum();
        let mut sum = 0.0;
        let (mut lo, mut hi) = (None, None);
        for (x, v) in row.iter().enumerate() {
            sum += v;
            if lo.is_none() && sum >= 0.1 * total {
                lo = Some(x);
            }
            if hi.is_none() && sum >= 0.9 * total {
                hi = Some(x);
            }
        }
        hi.unwrap_or(63) - lo.unwrap_or(0) + 1
    };
    o.shading = ShadingMode::Regular;
    let regular = width(&run(&s, &o));
    o.shading = ShadingMode::Undersampled;
    let undersampled = width(&run(&s, &o));
    assert!(regular <= 4, "regular: a compact highlight, {regular} px");
    assert!(undersampled >= regular + 12, "undersampled: dragged over the motion, {undersampled} px vs {regular}");
    // Nodes shaded at several moments, each sample lerping the two around its time:
    // the highlight stays about where regular shading puts it, with either cache
    // (widened by the cross-fade between moments, 2.6 px of motion apart).
    for cache in [CacheScope::Frame, CacheScope::Bucket] {
        o.cache = cache;
        o.shade_moments = 9;
        let moments = width(&run(&s, &o));
        assert!(
            moments <= regular + 5 && 2 * moments <= undersampled,
            "{cache:?}, 9 moments: {moments} px against regular's {regular} and one moment's {undersampled}"
        );
    }
}

/// A glossy card sliding under a small light.
fn sliding_glossy_card() -> streak_scene::Scene {
    let (p, t) = square(Vec3::ZERO, 2.0);
    let mut card = mesh(PointSamples::fixed(p), t, 0);
    card.world_from_object = translate_x(-0.6, 0.6);
    let glossy =
        Material { diffuse: Vec3::splat(0.3), specular: Vec3::splat(0.6), roughness: 0.2, ..Material::default() };
    let light = Light::sphere(Vec3::new(0.5, 0.3, 2.5), 0.3, Vec3::ONE, 30.0, 0.0);
    scene(vec![card], vec![glossy], vec![light])
}

#[test]
fn more_shade_moments_come_closer_to_regular_shading() {
    let s = sliding_glossy_card();
    let mut o = options(64, 64);
    o.spp = 16;
    o.time_slices = 16;
    o.light_samples = 4;
    o.shading = ShadingMode::Regular;
    let regular = run(&s, &o);
    o.shading = ShadingMode::Undersampled;
    let mut last = 0.0;
    for moments in [1, 3, 9] {
        o.shade_moments = moments;
        let out = run(&s, &o);
        // The same visibility samples, whatever the moments.
        assert_eq!(out.stats.visible_samples, regular.stats.visible_samples);
        let p = psnr(&regular, &out);
        assert!(p > last + 1.0, "{moments} moments: {p:.2} dB against regular, after {last:.2}");
        last = p;
    }
}

#[test]
fn shade_moments_change_nothing_without_motion() {
    let s = sliding_glossy_card();
    let mut o = options(48, 48);
    o.motion = false;
    let once = run(&s, &o);
    o.shade_moments = 5;
    let five = run(&s, &o);
    assert!(once.film.rgba == five.film.rgba);
    assert_eq!(once.stats.shading_samples, five.stats.shading_samples);
}

#[test]
fn a_node_is_shaded_at_most_once_per_moment() {
    // One still triangle in one bucket at level 1 (three nodes): with motion on and
    // five moments, its nodes are shaded at each moment its samples' times fall
    // between, and no more often.
    let s = lit_triangle();
    let mut o = options(64, 64);
    o.bucket_size = 64;
    o.level = Level::new(1).expect("valid level");
    o.shading_rate = None;
    for cache in [CacheScope::Frame, CacheScope::Bucket] {
        o.cache = cache;
        o.shade_moments = 5;
        let out = run(&s, &o);
        assert_eq!(out.stats.shading_samples, 3 * 5, "{cache:?}");
    }
}

#[test]
fn a_kajiya_kay_ribbon_shades_one_node_per_station() {
    // The built-in fur ball's hair ribbons at level 1 and three shade moments: under
    // Kajiya-Kay the two edge vertices of a station share one node on the fibre's
    // axis; Chiang's lobes vary across the fibre, so its ribbons keep a node per
    // vertex: about twice as many. (At one moment both keep their edges.)
    let mut scene = streak_scene::builtin::fur_ball();
    let mut o = options(96, 72);
    o.spp = 8;
    o.time_slices = 8;
    o.shadows = false;
    o.level = Level::new(1).expect("valid level");
    o.shading_rate = None;
    o.shade_moments = 3;
    // The scene's hair is Chiang's (the command line makes it Kajiya-Kay by default).
    let hair = |s: &streak_scene::Scene| s.materials.iter().filter(|m| m.model == streak_scene::Model::Hair).count();
    assert!(hair(&scene) > 0, "the built-in ball has hair");
    let chiang = run(&scene, &o);
    for m in scene.materials.iter_mut().filter(|m| m.model == streak_scene::Model::Hair) {
        m.model = streak_scene::Model::KajiyaKay;
    }
    let kajiya_kay = run(&scene, &o);
    let (k, c) = (kajiya_kay.stats.shading_samples, chiang.stats.shading_samples);
    // (The ball's body, not a ribbon, shades as many nodes in both.)
    assert!(10 * k < 7 * c && 10 * k > 4 * c, "{k} nodes under Kajiya-Kay against {c} under Chiang");
    assert_eq!(kajiya_kay.stats.visible_samples, chiang.stats.visible_samples);
    // At one moment Kajiya-Kay keeps the edges: as many nodes as Chiang.
    o.shade_moments = 1;
    let once = run(&scene, &o).stats.shading_samples;
    for m in scene.materials.iter_mut().filter(|m| m.model == streak_scene::Model::KajiyaKay) {
        m.model = streak_scene::Model::Hair;
    }
    assert_eq!(once, run(&scene, &o).stats.shading_samples, "one moment");
}
