//! Conservation: motion moves energy around the image, never creates or loses it.

mod common;
use common::*;
use glam::Vec3;
use streak_render::{Filter, FilterKind};
use streak_scene::PointSamples;
use streak_trajectory::{AnimatedOp, AnimatedTransform, XformOp};

fn emissive_square(world: AnimatedTransform) -> streak_scene::Scene {
    let (p, t) = square(Vec3::ZERO, 0.8);
    let mut m = mesh(PointSamples::fixed(p), t, 0);
    m.world_from_object = world;
    scene(vec![m], vec![emissive()], vec![])
}

#[test]
fn a_moving_emissive_square_keeps_its_energy() {
    let o = options(128, 128);
    let still = run(&emissive_square(AnimatedTransform::identity()), &o).film.energy();
    let moving = run(&emissive_square(translate_x(-1.5, 1.5)), &o).film.energy();
    let rel = (moving - still).abs() / still;
    assert!(rel < 0.01, "still {still}, moving {moving}: {:.3}%", rel * 100.0);
    // The square covers (1.6 / 5.987 * 128)^2 = 1170 pixels of emission 1 in R, G, B.
    let expected = 3.0 * (1.6f64 / (10.0 * 20.955 / 35.0) * 128.0).powi(2);
    assert!((still - expected).abs() / expected < 0.02, "{still} vs {expected}");
}

#[test]
fn energy_is_kept_by_every_filter() {
    let s = emissive_square(translate_x(-1.0, 1.0));
    let reference = run(&s, &options(64, 64)).film.energy();
    for kind in [FilterKind::Gaussian, FilterKind::BlackmanHarris] {
        let mut o = options(64, 64);
        o.filter = Filter::new(kind, 1.5).expect("valid filter");
        let e = run(&s, &o).film.energy();
        assert!((e - reference).abs() / reference < 0.01, "{kind:?}: {e} vs {reference}");
    }
}

#[test]
fn zero_motion_renders_exactly_like_no_motion() {
    // Identical time samples: positions and transforms that do not change.
    let (p, t) = square(Vec3::new(0.3, -0.2, 0.0), 0.8);
    let points = PointSamples::new(vec![-1.0, 0.0, 1.0], vec![p.clone(), p.clone(), p.clone()]).expect("valid samples");
    let mut m = mesh(points, t.clone(), 0);
    let shift = XformOp::Translate(Vec3::new(0.25, 0.5, 0.0));
    m.world_from_object = AnimatedTransform::identity()
        .then_local(vec![AnimatedOp { samples: vec![(-1.0, shift), (1.0, shift)], inverse: false }]);
    let mut lit = scene(
        vec![m],
        vec![streak_scene::Material::default()],
        vec![streak_scene::Light::distant(Vec3::NEG_Z, Vec3::ONE, 3.0, 0.0)],
    );
    let zero = run(&lit, &options(48, 48));
    let mut o = options(48, 48);
    o.motion = false;
    let none = run(&lit, &o);
    let differing: Vec<_> =
        zero.film.rgba.iter().zip(&none.film.rgba).enumerate().filter(|(_, (a, b))| a != b).take(3).collect();
    assert!(
        differing.is_empty(),
        "zero motion differs from no motion: {differing:?} {:?} {:?}",
        zero.stats,
        none.stats
    );
    // And RenderSettings' disableMotionBlur does what --no-motion does.
    lit.motion_blur = false;
    assert!(run(&lit, &options(48, 48)).film.rgba == none.film.rgba);
}
