//! The built-in default scene: a furry ball moving and turning during the shutter.

use crate::{
    Basis, Camera, CurvePrimvar, Curves, Interpolation, Light, Material, Mesh, Model, RibbonView, Scene, Wrap,
};
use glam::Vec3;
use streak_trajectory::{AnimatedOp, AnimatedTransform, PointSamples, XformOp};

/// Hairs on the default fur ball.
pub const FUR_BALL_HAIRS: usize = 3000;

/// A sphere of radius 1 with [`FUR_BALL_HAIRS`] hairs of 4 segments, translating
/// along +X and spinning about +Y during a 180-degree shutter, lit by a key
/// distant light and a sphere light fill, seen by a 35 mm camera.
#[must_use]
pub fn fur_ball() -> Scene {
    fur_ball_with(FUR_BALL_HAIRS)
}

/// [`fur_ball`] with `hairs` hairs: the same hairs, first to last (hair `h` does
/// not depend on how many there are), so a denser ball hides more of its body.
#[must_use]
pub fn fur_ball_with(hairs: usize) -> Scene {
    let frame = 1.0;
    let motion = AnimatedTransform::identity().then_local(vec![
        AnimatedOp {
            samples: vec![
                (0.0, XformOp::Translate(Vec3::new(-0.6, 0.0, 0.0))),
                (1.0, XformOp::Translate(Vec3::new(0.0, 0.05, 0.0))),
                (2.0, XformOp::Translate(Vec3::new(0.6, 0.0, 0.0))),
            ],
            inverse: false,
        },
        AnimatedOp { samples: vec![(0.0, XformOp::RotateY(-40.0)), (2.0, XformOp::RotateY(40.0))], inverse: false },
    ]);

    let (sphere_points, sphere_triangles) = uv_sphere(1.0, 48, 24);
    let body = Mesh {
        path: "/FurBall/Body".into(),
        normals: Some(PointSamples::fixed(sphere_points.iter().map(|p| p.normalize()).collect()).into()),
        points: PointSamples::fixed(sphere_points).into(),
        tangents: None,
        world_from_object: motion.clone(),
        triangles: sphere_triangles.into(),
        material: 0,
        blur_scale: 1.0,
        inputs: Default::default(),
        across: None,
    };

    let segments = 4;
    let mut points = Vec::with_capacity(hairs * (segments + 1));
    let mut widths = Vec::with_capacity(points.capacity());
    for h in 0..hairs {
        let u = unit_float(h as u32, 0);
        let v = unit_float(h as u32, 1);
        // Uniform on the sphere.
        let z = 1.0 - 2.0 * u;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * v;
        let n = Vec3::new(r * phi.cos(), z, r * phi.sin());
        let length = 0.22 + 0.12 * unit_float(h as u32, 2);
        let droop =
            Vec3::new(0.0, -0.35, 0.0) + 0.2 * (Vec3::new(unit_float(h as u32, 3), 0.0, unit_float(h as u32, 4)) - 0.5);
        for s in 0..=segments {
            let t = s as f32 / segments as f32;
            points.push(n * (1.0 + length * t) + droop * (length * t * t));
            widths.push(0.014 * (1.0 - 0.8 * t));
        }
    }
    let hair = Curves {
        path: "/FurBall/Hair".into(),
        points: PointSamples::fixed(points),
        vertex_counts: vec![segments as u32 + 1; hairs],
        basis: Basis::Linear,
        wrap: Wrap::Nonperiodic,
        widths: CurvePrimvar { values: widths, interpolation: Interpolation::Vertex },
        normals: None,
        colors: None,
        world_from_object: motion,
        material: 1,
        blur_scale: 1.0,
    };
    let mut camera = Camera::look_at(Vec3::new(0.0, 0.5, 8.0), Vec3::ZERO, 35.0);
    camera.path = "/Camera".into();
    camera.shutter_open = -0.25;
    camera.shutter_close = 0.25;
    camera.clipping_range = [0.1, 100.0];
    // The ribbons face the camera as it stands at the frame.
    let eye = camera.world_from_camera.eval(frame).transform_point3(Vec3::ZERO);
    // Cannot fail: counts and widths are built consistently above.
    let hair = hair.to_ribbons(&RibbonView::from_eye(eye, frame)).ok();

    Scene {
        source: "<built-in fur ball>".into(),
        meshes: std::iter::once(body).chain(hair).collect(),
        materials: vec![
            Material {
                diffuse: Vec3::new(0.35, 0.22, 0.12),
                specular: Vec3::splat(0.04),
                roughness: 0.6,
                ..Material::default()
            },
            Material {
                model: Model::Hair,
                diffuse: Vec3::new(0.55, 0.33, 0.16),
                specular: Vec3::splat(0.25),
                roughness: 0.35,
                ..Material::default()
            },
        ],
        lights: vec![
            Light::distant(Vec3::new(0.6, -0.5, -0.8), Vec3::new(1.0, 0.95, 0.9), 2.0, 0.0),
            Light::sphere(Vec3::new(-4.0, 1.0, 3.0), 0.5, Vec3::new(0.6, 0.7, 1.0), 4.0, 0.0),
        ],
        camera: Some(camera),
        frame,
        time_codes_per_second: 24.0,
        resolution: Some([640, 480]),
        motion_blur: true,
        ..Scene::default()
    }
}

/// A latitude-longitude sphere.
#[must_use]
pub fn uv_sphere(radius: f32, slices: u32, stacks: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut points = Vec::new();
    for j in 0..=stacks {
        let theta = std::f32::consts::PI * j as f32 / stacks as f32;
        for i in 0..=slices {
            let phi = std::f32::consts::TAU * i as f32 / slices as f32;
            points.push(radius * Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin()));
        }
    }
    let row = slices + 1;
    let mut triangles = Vec::new();
    for j in 0..stacks {
        for i in 0..slices {
            let a = j * row + i;
            let b = a + row;
            if j != 0 {
                triangles.push([a, b, a + 1]);
            }
            if j + 1 != stacks {
                triangles.push([a + 1, b, b + 1]);
            }
        }
    }
    (points, triangles)
}

/// A fixed pseudo-random number in [0, 1) for hair `index`, dimension `dim`.
fn unit_float(index: u32, dim: u32) -> f32 {
    let mut x = index.wrapping_mul(0x9E37_79B9) ^ dim.wrapping_mul(0x85EB_CA6B) ^ 0x2545_F491;
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^= x >> 16;
    (x >> 8) as f32 / (1u32 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fur_ball_is_valid_and_moving() {
        let s = fur_ball();
        s.validate().expect("built-in scene is valid");
        assert_eq!(s.meshes.len(), 2);
        assert_eq!(s.meshes[1].triangles.len(), FUR_BALL_HAIRS * 8);
        let m = &s.meshes[0].world_from_object;
        assert!(m.is_animated());
        let a = m.eval(0.75).transform_point3(Vec3::ZERO);
        let b = m.eval(1.25).transform_point3(Vec3::ZERO);
        assert!((b - a).x > 0.2);
    }

    #[test]
    fn sphere_is_closed_and_outward() {
        let (p, t) = uv_sphere(1.0, 8, 4);
        for tri in &t {
            let [a, b, c] = tri.map(|i| p[i as usize]);
            let n = (b - a).cross(c - a);
            assert!(n.dot(a + b + c) > 0.0, "triangle {tri:?} faces inward");
        }
    }
}
