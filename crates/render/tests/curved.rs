//! Rotations streak along circles, not chords: from rotate op samples and from
//! spin baked into point samples every 45 degrees.

mod common;
use common::*;
use glam::{Quat, Vec3};
use streak_scene::PointSamples;
use streak_trajectory::{AnimatedOp, AnimatedTransform, XformOp};

const RADIUS: f32 = 2.5;
const SIZE: u32 = 128;
/// Pixels per scene unit at the origin's depth (see `common::camera`).
const PX_PER_UNIT: f32 = SIZE as f32 / (10.0 * 20.955 / 35.0);

fn small_square_at_radius() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    square(Vec3::new(RADIUS, 0.0, 0.0), 0.06)
}

/// Intensity-weighted mean radius (pixels from the image centre) of the streak in a
/// 4-degree wedge around `degrees`, over pixel centres within 8 px of the circle.
fn streak_radius(out: &streak_render::Output, degrees: f32) -> f32 {
    let centre = SIZE as f32 / 2.0;
    let r0 = RADIUS * PX_PER_UNIT;
    let (mut sum, mut weight) = (0.0f32, 0.0f32);
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (dx, dy) = (x as f32 + 0.5 - centre, centre - (y as f32 + 0.5));
            let r = dx.hypot(dy);
            let angle = dy.atan2(dx).to_degrees();
            if (r - r0).abs() <= 8.0 && (angle - degrees).abs() <= 2.0 {
                let v = out.film.rgba[(y * SIZE + x) as usize][0];
                sum += v * r;
                weight += v;
            }
        }
    }
    assert!(weight > 0.0, "no streak at {degrees} degrees");
    sum / weight
}

fn check_on_circle(out: &streak_render::Output, what: &str) {
    let r0 = RADIUS * PX_PER_UNIT;
    for degrees in [-35.0f32, -22.5, -10.0, 10.0, 22.5, 35.0] {
        let r = streak_radius(out, degrees);
        // Within 1.5% of the radius; a chord between 45-degree samples sags 7.6%.
        assert!(
            (r - r0).abs() < 0.015 * r0,
            "{what}: at {degrees} degrees the streak is at radius {r:.2} px, circle {r0:.2} px"
        );
    }
}

fn options() -> streak_render::RenderOptions {
    let mut o = common::options(SIZE, SIZE);
    o.spp = 32;
    o.time_slices = 32;
    o
}

#[test]
fn rotate_op_samples_streak_along_an_arc() {
    let (p, t) = small_square_at_radius();
    let mut m = mesh(PointSamples::fixed(p), t, 0);
    // Shutter -0.5..0.5: -45 to +45 degrees.
    m.world_from_object = AnimatedTransform::identity().then_local(vec![AnimatedOp {
        samples: vec![(-1.0, XformOp::RotateZ(-90.0)), (0.0, XformOp::RotateZ(0.0)), (1.0, XformOp::RotateZ(90.0))],
        inverse: false,
    }]);
    let out = run(&scene(vec![m], vec![emissive()], vec![]), &options());
    check_on_circle(&out, "rotateZ samples");
}

#[test]
fn spin_baked_into_point_samples_every_45_degrees_streaks_along_an_arc() {
    let (p, t) = small_square_at_radius();
    let times = vec![-1.0, -0.5, 0.0, 0.5, 1.0];
    let samples = times
        .iter()
        .map(|&time: &f64| {
            let q = Quat::from_rotation_z((time as f32 * 90.0).to_radians());
            p.iter().map(|&v| q * v).collect()
        })
        .collect();
    let m = mesh(PointSamples::new(times, samples).expect("valid samples"), t, 0);
    let out = run(&scene(vec![m], vec![emissive()], vec![]), &options());
    check_on_circle(&out, "points samples");
}

#[test]
fn spin_baked_into_matrix_samples_streaks_along_an_arc() {
    let (p, t) = small_square_at_radius();
    let mut m = mesh(PointSamples::fixed(p), t, 0);
    let spin = |deg: f32| XformOp::Transform(glam::Mat4::from_rotation_z(deg.to_radians()));
    m.world_from_object = AnimatedTransform::identity().then_local(vec![AnimatedOp {
        samples: vec![(-1.0, spin(-90.0)), (0.0, spin(0.0)), (1.0, spin(90.0))],
        inverse: false,
    }]);
    let out = run(&scene(vec![m], vec![emissive()], vec![]), &options());
    check_on_circle(&out, "matrix samples");
}
