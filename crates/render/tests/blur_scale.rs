//! `motion:blurScale` scales a prim's motion about the frame.

mod common;
use common::*;
use glam::Vec3;
use streak_scene::PointSamples;

fn moving_square(blur_scale: f32) -> streak_scene::Scene {
    let (p, t) = square(Vec3::ZERO, 0.3);
    let mut m = mesh(PointSamples::fixed(p), t, 0);
    m.world_from_object = translate_x(-1.0, 1.0);
    m.blur_scale = blur_scale;
    scene(vec![m], vec![emissive()], vec![])
}

/// Leftmost and rightmost columns with any coverage on the middle row.
fn streak_extent(out: &streak_render::Output) -> (usize, usize) {
    let row = &out.film.rgba[32 * 64..33 * 64];
    let lit: Vec<usize> = (0..64).filter(|&x| row[x][3] > 0.0).collect();
    (lit[0], lit[lit.len() - 1])
}

#[test]
fn blur_scale_zero_freezes_the_prim_at_the_frame() {
    let frozen = run(&moving_square(0.0), &options(64, 64));
    let mut o = options(64, 64);
    o.motion = false;
    let still = run(&moving_square(1.0), &o);
    assert!(frozen.film.rgba == still.film.rgba);
}

#[test]
fn blur_scale_lengthens_the_streak() {
    let (a0, a1) = streak_extent(&run(&moving_square(1.0), &options(64, 64)));
    let (b0, b1) = streak_extent(&run(&moving_square(0.5), &options(64, 64)));
    // Full motion: the square's 0.6 units plus 2 units of travel, 10.7 px per unit.
    assert!((a1 - a0) as f32 > 25.0, "{a0}..{a1}");
    // Half the motion: 0.6 plus 1 unit.
    let half = (b1 - b0) as f32;
    assert!(half > 14.0 && half < 20.0, "{b0}..{b1}");
}
