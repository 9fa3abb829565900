//! Scenes with known answers, built in code.
#![allow(dead_code)]

use glam::Vec3;
use streak_render::{Output, RenderOptions, render};
use streak_scene::{AnimatedTransform, Camera, Light, Material, Mesh, PointSamples, Scene};
use streak_trajectory::{AnimatedOp, XformOp};

/// A camera at +10 Z looking at the origin; 64 px span 10 * 20.955 / 35 = 5.987 units.
pub fn camera() -> Camera {
    let mut c = Camera::look_at(Vec3::new(0.0, 0.0, 10.0), Vec3::ZERO, 35.0);
    c.shutter_open = -0.5;
    c.shutter_close = 0.5;
    c
}

pub fn mesh(points: PointSamples, triangles: Vec<[u32; 3]>, material: usize) -> Mesh {
    Mesh {
        path: "/test".into(),
        points: points.into(),
        normals: None,
        tangents: None,
        world_from_object: AnimatedTransform::identity(),
        triangles: triangles.into(),
        material,
        blur_scale: 1.0,
        inputs: Default::default(),
        across: None,
    }
}

/// An axis-aligned square of half-size `h` centred at `c` in the z = 0 plane.
pub fn square(c: Vec3, h: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let p = vec![
        c + Vec3::new(-h, -h, 0.0),
        c + Vec3::new(h, -h, 0.0),
        c + Vec3::new(h, h, 0.0),
        c + Vec3::new(-h, h, 0.0),
    ];
    (p, vec![[0, 1, 2], [0, 2, 3]])
}

pub fn emissive() -> Material {
    Material { diffuse: Vec3::ZERO, emissive: Vec3::ONE, ..Material::default() }
}

pub fn scene(meshes: Vec<Mesh>, materials: Vec<Material>, lights: Vec<Light>) -> Scene {
    Scene { source: "<test>".into(), meshes, materials, lights, camera: Some(camera()), frame: 0.0, ..Scene::default() }
}

pub fn translate_x(from: f32, to: f32) -> AnimatedTransform {
    AnimatedTransform::identity().then_local(vec![AnimatedOp {
        samples: vec![
            (-0.5, XformOp::Translate(Vec3::new(from, 0.0, 0.0))),
            (0.5, XformOp::Translate(Vec3::new(to, 0.0, 0.0))),
        ],
        inverse: false,
    }])
}

pub fn options(width: u32, height: u32) -> RenderOptions {
    RenderOptions { width, height, spp: 16, time_slices: 16, threads: Some(2), ..RenderOptions::default() }
}

pub fn run(scene: &Scene, options: &RenderOptions) -> Output {
    render(scene, options, &|_, _| {}).expect("render succeeds")
}

/// PSNR of two films' RGB (clamped to [0, 1]).
pub fn psnr(a: &Output, b: &Output) -> f64 {
    let mut se = 0.0f64;
    for (p, q) in a.film.rgba.iter().zip(&b.film.rgba) {
        for c in 0..3 {
            let d = f64::from(p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0));
            se += d * d;
        }
    }
    let mse = se / (a.film.rgba.len() * 3) as f64;
    if mse == 0.0 { f64::INFINITY } else { 10.0 * (1.0 / mse).log10() }
}

/// A UV sphere of `radius` at `centre` with vertex normals.
pub fn sphere(centre: Vec3, radius: f32, material: usize) -> Mesh {
    let (rings, segments) = (24u32, 48u32);
    let mut points = Vec::new();
    let mut normals = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..segments {
            let phi = std::f32::consts::TAU * s as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
            points.push(centre + n * radius);
            normals.push(n);
        }
    }
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..segments {
            let (a, b) = (r * segments + s, r * segments + (s + 1) % segments);
            let (c, d) = (a + segments, b + segments);
            triangles.push([a, c, b]);
            triangles.push([b, c, d]);
        }
    }
    let mut m = mesh(PointSamples::fixed(points), triangles, material);
    m.normals = Some(PointSamples::fixed(normals).into());
    m
}
