//! Lights as UsdLux defines them, sampled: radiometry, soft shadows, domes.

mod common;
use common::*;
use glam::Vec3;
use std::f32::consts::PI;
use streak_render::{RenderOptions, ShadingMode};
use streak_scene::{Light, Material, PointSamples};

fn lambert(albedo: f32) -> Material {
    Material { diffuse: Vec3::splat(albedo), specular: Vec3::ZERO, ..Material::default() }
}

fn luminance(out: &streak_render::Output, x: u32, y: u32) -> f32 {
    let p = out.film.rgba[(y * out.film.width + x) as usize];
    (p[0] + p[1] + p[2]) / 3.0
}

#[test]
fn a_lambert_plane_under_a_distant_light_reflects_albedo_times_irradiance_over_pi() {
    // UsdLux: radiance color * intensity * 2^exposure, here the irradiance of a
    // surface facing the light; UsdPreviewSurface: a Lambert lobe albedo / pi; the
    // cosine law for the 60-degree incidence.
    let (p, t) = square(Vec3::ZERO, 4.0);
    let angle = 60f32.to_radians();
    let light = Light::distant(Vec3::new(angle.sin(), 0.0, -angle.cos()), Vec3::new(1.0, 0.5, 0.25), 2.0, 1.0);
    let s = scene(vec![mesh(PointSamples::fixed(p), t, 0)], vec![lambert(0.5)], vec![light]);
    for shading in [ShadingMode::Regular, ShadingMode::Undersampled] {
        let out = run(&s, &RenderOptions { shading, ..options(32, 32) });
        let expected = 0.5 / PI * 2.0 * 2.0 * angle.cos();
        let px = out.film.rgba[16 * 32 + 16];
        for (c, tint) in [1.0, 0.5, 0.25].into_iter().enumerate() {
            assert!(
                (px[c] - expected * tint).abs() < 1e-5,
                "{shading:?} channel {c}: {} vs {}",
                px[c],
                expected * tint
            );
        }
    }
}

#[test]
fn normalize_keeps_a_lights_power_as_its_size_changes() {
    // A rect light far above a plane, at two sizes: unnormalized the bigger one gives
    // 4x the light, normalized the same.
    let (p, t) = square(Vec3::ZERO, 4.0);
    let rect = |half: f32, normalize: bool| Light::Rect {
        center: Vec3::new(0.0, 0.0, 20.0),
        u: Vec3::X * half,
        v: Vec3::Y * half,
        radiance: Vec3::splat(100.0),
        map: None,
        normalize,
        shadows: true,
    };
    let lit = |light: Light| {
        let s = scene(vec![mesh(PointSamples::fixed(p.clone()), t.clone(), 0)], vec![lambert(0.8)], vec![light]);
        let out = run(&s, &RenderOptions { light_samples: 16, shading: ShadingMode::Regular, ..options(32, 32) });
        luminance(&out, 16, 16)
    };
    let (small, big) = (lit(rect(0.5, false)), lit(rect(1.0, false)));
    assert!((big / small - 4.0).abs() < 0.05, "unnormalized: {small} then {big}");
    let (small, big) = (lit(rect(0.5, true)), lit(rect(1.0, true)));
    assert!((big / small - 1.0).abs() < 0.01, "normalized: {small} then {big}");
    // Normalized, a 1 x 1 rect of radiance 100 has power 100: E = 100 / 400 at the
    // plane below it, reflected as 0.8 / pi of that.
    assert!((small / (0.8 / PI * 100.0 / 400.0) - 1.0).abs() < 0.01, "{small}");
}

#[test]
fn a_white_dome_over_a_white_lambert_sphere_renders_its_albedo() {
    // A uniform dome of radiance 1 gives every surface the irradiance pi; a Lambert
    // surface reflects albedo / pi of it: exactly its albedo, whatever its normal.
    let ball = sphere(Vec3::ZERO, 2.0, 0);
    let dome = Light::dome(Vec3::ONE, 1.0, 0.0).with_shadows(false);
    let s = scene(vec![ball], vec![lambert(0.6)], vec![dome]);
    for shading in [ShadingMode::Regular, ShadingMode::Undersampled] {
        let out = run(&s, &RenderOptions { shading, ..options(48, 48) });
        let mut covered = 0;
        for (p, &z) in out.film.rgba.iter().zip(&out.film.depth) {
            if p[3] > 0.999 && z.is_finite() {
                covered += 1;
                assert!((p[0] - 0.6).abs() < 2e-3, "{shading:?}: {p:?}");
            }
        }
        assert!(covered > 300, "{covered} pixels covered");
    }
}

/// The fraction of a sphere light of `radius` at `light`, seen from wall point `q`,
/// whose rays pass the occluder: the half-plane `z = plane_z, x < edge_x`. The sphere
/// is its disk perpendicular to the view, sampled on a fine grid (independently of
/// the renderer's cone sampling).
fn visible_fraction(q: Vec3, light: Vec3, radius: f32, plane_z: f32, edge_x: f32) -> f32 {
    let axis = (light - q).normalize();
    let u = axis.cross(Vec3::Y).normalize();
    let v = axis.cross(u);
    let (mut seen, mut all) = (0u32, 0u32);
    let n = 200;
    for i in 0..n {
        for j in 0..n {
            let (a, b) = ((i as f32 + 0.5) / n as f32 * 2.0 - 1.0, (j as f32 + 0.5) / n as f32 * 2.0 - 1.0);
            if a * a + b * b > 1.0 {
                continue;
            }
            let target = light + (u * a + v * b) * radius;
            let t = (plane_z - q.z) / (target.z - q.z);
            let x = q.x + t * (target.x - q.x);
            all += 1;
            seen += u32::from(x >= edge_x);
        }
    }
    seen as f32 / all as f32
}

/// Where `f` (increasing) crosses `level`, by linear interpolation between samples.
fn crossing(xs: &[f32], f: &[f32], level: f32) -> f32 {
    for k in 1..xs.len() {
        if f[k - 1] < level && f[k] >= level {
            let w = (level - f[k - 1]) / (f[k] - f[k - 1]);
            return xs[k - 1] + w * (xs[k] - xs[k - 1]);
        }
    }
    f32::NAN
}

#[test]
fn a_sphere_lights_penumbra_is_as_wide_as_the_geometry_says() {
    // A wall at z = 0 seen by the camera; a sphere light of radius 0.5 up and to the
    // left; the edge of an occluder (the half-plane x < -3 at z = 3, outside the
    // camera's view) throws a shadow edge near x = 0 whose 10-90% width the light's
    // size and the distances decide.
    let (light, radius, plane_z, edge_x) = (Vec3::new(-6.0, 0.0, 6.0), 0.5, 3.0, -3.0);
    let (wp, wt) = square(Vec3::ZERO, 6.0);
    let occluder = vec![
        Vec3::new(-40.0, -40.0, plane_z),
        Vec3::new(edge_x, -40.0, plane_z),
        Vec3::new(edge_x, 40.0, plane_z),
        Vec3::new(-40.0, 40.0, plane_z),
    ];
    let bulb = Light::sphere(light, radius, Vec3::ONE, 40.0, 0.0);
    let wall = || mesh(PointSamples::fixed(wp.clone()), wt.clone(), 0);
    // A 70 mm lens, the frame conformed by its width: 3 units of the wall, and the
    // occluder (at z = 3, seen 2.1 units wide) out of view.
    let framed = |mut s: streak_scene::Scene| {
        s.aspect_ratio_conform_policy = streak_raster::ConformPolicy::AdjustApertureHeight;
        if let Some(c) = s.camera.as_mut() {
            c.focal_length = 70.0;
        }
        s
    };
    let lit = framed(scene(vec![wall()], vec![lambert(0.8)], vec![bulb.clone()]));
    let shadowed = framed(scene(
        vec![wall(), mesh(PointSamples::fixed(occluder), vec![[0, 1, 2], [0, 2, 3]], 0)],
        vec![lambert(0.8)],
        vec![bulb],
    ));
    let (w, h) = (128u32, 8u32);
    let o = RenderOptions { spp: 64, time_slices: 1, light_samples: 4, shading: ShadingMode::Regular, ..options(w, h) };
    let (lit, shadowed) = (run(&lit, &o), run(&shadowed, &o));
    // 128 px span 10 * 20.955 / 70 = 2.99 units at the wall.
    let units_per_px = 10.0 * 20.955 / 70.0 / 128.0;
    let xs: Vec<f32> = (0..w).map(|px| (px as f32 + 0.5 - w as f32 / 2.0) * units_per_px).collect();
    let ratio: Vec<f32> = (0..w)
        .map(|px| {
            let (a, b): (f32, f32) = (0..h)
                .map(|y| (luminance(&shadowed, px, y), luminance(&lit, px, y)))
                .fold((0.0, 0.0), |s, v| (s.0 + v.0, s.1 + v.1));
            a / b
        })
        .collect();
    let expected: Vec<f32> =
        xs.iter().map(|&x| visible_fraction(Vec3::new(x, 0.0, 0.0), light, radius, plane_z, edge_x)).collect();
    let width = |f: &[f32]| crossing(&xs, f, 0.9) - crossing(&xs, f, 0.1);
    let (measured, predicted) = (width(&ratio), width(&expected));
    assert!(predicted > 0.3, "a penumbra tens of pixels wide: {predicted} units");
    assert!((measured / predicted - 1.0).abs() < 0.2, "10-90% penumbra {measured} units, geometry says {predicted}");
    // Fully lit and fully dark beyond it.
    assert!(ratio[w as usize - 4] > 0.97 && ratio[3] < 0.03, "{} {}", ratio[w as usize - 4], ratio[3]);
}

#[test]
fn lights_move_with_their_transforms_and_shade_where_they_are_at_the_shading_moment() {
    // A point light sweeps from x = -3 to x = 3 over a still plane during the
    // shutter. Regular shading lights each sample from where the light is at its
    // time: over the shutter, the left and the right of the plane get the same light.
    // Undersampled shading lights the plane from where the light is at the shading
    // moment: from the left at shutter open, from the right at close.
    let (p, t) = square(Vec3::ZERO, 4.0);
    let local = Light::sphere(Vec3::ZERO, 0.0, Vec3::ONE, 20.0, 0.0).normalized(true).treated_as_point(true);
    let mut s = scene(vec![mesh(PointSamples::fixed(p), t, 0)], vec![lambert(0.8)], vec![local.clone()]);
    let path = streak_scene::AnimatedTransform::identity().then_local(vec![streak_trajectory::AnimatedOp {
        samples: vec![
            (-0.5, streak_trajectory::XformOp::Translate(Vec3::new(-3.0, 0.0, 1.0))),
            (0.5, streak_trajectory::XformOp::Translate(Vec3::new(3.0, 0.0, 1.0))),
        ],
        inverse: false,
    }]);
    s.lights[0] = local.transformed(path.eval(0.0));
    s.light_motion = vec![(0, local, path)];
    let (left, right) = (8, 55);
    let sides = |o: &RenderOptions| {
        let out = run(&s, o);
        (luminance(&out, left, 32), luminance(&out, right, 32))
    };
    let (l, r) = sides(&RenderOptions { shading: ShadingMode::Regular, ..options(64, 64) });
    assert!((l / r - 1.0).abs() < 0.05, "regular: {l} vs {r}");
    for (shade_time, brighter_left) in
        [(streak_render::ShadeTime::Open, true), (streak_render::ShadeTime::Close, false)]
    {
        let (l, r) = sides(&RenderOptions { shade_time, ..options(64, 64) });
        let (near, far) = if brighter_left { (l, r) } else { (r, l) };
        assert!(near > 5.0 * far, "{shade_time:?}: {l} vs {r}");
    }
    // Without motion blur the light stays where it is at the frame.
    let (l, r) = sides(&RenderOptions { motion: false, shade_time: streak_render::ShadeTime::Open, ..options(64, 64) });
    assert!((l / r - 1.0).abs() < 0.05, "no motion: {l} vs {r}");
}

#[test]
fn a_sky_over_black_ground_lights_a_sphere_from_above() {
    // A lat-long map white above the horizon, black below: a Lambert sphere's top
    // (normal +Y) sees the whole sky, irradiance pi, and reflects its albedo; its
    // side (normal horizontal) half of it; its bottom nothing. Importance sampling
    // of the map and its orientation (+Y up, OpenEXR's layout) decide all three.
    let (w, h) = (64u32, 32u32);
    let texels = (0..w * h).map(|i| if i / w < h / 2 { Vec3::ONE } else { Vec3::ZERO }).collect();
    let image = streak_shade::texture::Image::new(w, h, texels).expect("an image");
    let sky = Light::dome(Vec3::ONE, 1.0, 0.0)
        .with_map(std::sync::Arc::new(streak_shade::texture::Environment::new(image)))
        .with_shadows(false);
    let s = scene(vec![sphere(Vec3::ZERO, 2.0, 0)], vec![lambert(0.5)], vec![sky]);
    let out = run(&s, &RenderOptions { light_samples: 16, shading: ShadingMode::Regular, ..options(64, 64) });
    // The camera at +Z sees the sphere's radius 2 as 64 * 2 / 5.987 = 21.4 px: the
    // top edge at row 32 - 21, the side at column 32 + 21.
    let (top, side, bottom) = (luminance(&out, 32, 13), luminance(&out, 50, 32), luminance(&out, 32, 51));
    let facing = luminance(&out, 32, 32);
    assert!((top / 0.5 - 1.0).abs() < 0.12, "top {top}");
    assert!((facing / 0.25 - 1.0).abs() < 0.05, "facing the camera, normal horizontal: {facing}");
    assert!((side / 0.25 - 1.0).abs() < 0.12, "side {side}");
    assert!(bottom < 0.06, "bottom {bottom}");
}
