//! What the bucket loop skips, and where: instances whose run misses the bucket or
//! is hidden are skipped before they are built; only degenerate ones are built and
//! then dropped.

mod common;
use common::*;
use glam::Vec3;
use streak_scene::PointSamples;

#[test]
fn a_moving_square_behind_a_wall_is_skipped_as_hidden() {
    // A still wall filling the view in front of a small square sliding behind it:
    // every instance of the square is hidden, none built, and the image is the wall's.
    let (p, t) = square(Vec3::new(0.0, 0.0, 1.0), 4.0);
    let wall = mesh(PointSamples::fixed(p), t, 0);
    // (Small enough that its box over the shutter, 11 x 5 px, is one the occlusion
    // test reads: at most 256 pixels.)
    let (p, t) = square(Vec3::new(0.0, 0.0, -1.0), 0.25);
    let mut behind = mesh(PointSamples::fixed(p), t, 0);
    behind.world_from_object = translate_x(-0.3, 0.3);
    let o = options(64, 64);
    let both = run(&scene(vec![wall.clone(), behind], vec![emissive()], vec![]), &o);
    let alone = run(&scene(vec![wall], vec![emissive()], vec![]), &o);
    assert!(both.film.rgba == alone.film.rgba, "the square shows through the wall");
    let s = &both.stats;
    assert!(s.hidden_instances > 0, "{s:?}");
    assert_eq!(s.degenerate_instances, 0);
    // The wall's instances are the only ones rasterized: one per still triangle and
    // bucket it reaches.
    assert_eq!(s.triangle_instances, alone.stats.triangle_instances);
    assert!(s.culled_instances >= s.hidden_instances + s.degenerate_instances);
}

#[test]
fn a_triangle_without_area_is_built_then_dropped_as_degenerate() {
    // Three collinear corners: the triangle reaches the bucket and nothing hides it,
    // so it is built, and the setup refuses it.
    let points = PointSamples::fixed(vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0)]);
    let line = mesh(points, vec![[0, 1, 2]], 0);
    let out = run(&scene(vec![line], vec![emissive()], vec![]), &options(32, 32));
    let s = &out.stats;
    assert!(s.degenerate_instances > 0, "{s:?}");
    assert_eq!(s.triangle_instances, 0);
    assert_eq!(s.visible_samples, 0);
}

#[test]
fn the_fur_ball_builds_almost_nothing_it_then_culls() {
    // Issue 9's first target, as counts: of the instances built, at most a tenth are
    // dropped after building (degenerate); and those skipped because their run's box
    // misses the bucket (their run's end positions evaluated, nothing built) are a
    // small share of the rasterized ones.
    let scene = streak_scene::builtin::fur_ball();
    let mut o = options(96, 72);
    o.spp = 8;
    o.time_slices = 8;
    o.shadows = false;
    let s = run(&scene, &o).stats;
    let built = s.triangle_instances + s.degenerate_instances;
    assert!(built > 1000, "{s:?}");
    assert!(10 * s.degenerate_instances <= built, "{s:?}");
    let outside = s.culled_instances - s.hidden_instances - s.degenerate_instances;
    assert!(10 * outside <= s.triangle_instances, "{outside} outside against {} rasterized", s.triangle_instances);
}
