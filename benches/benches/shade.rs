//! ns per shading sample: 1, 4 and 16 lights, with hard shadows (each light as one
//! direction, one ray) and soft ones (each light sampled 4 times, a ray per sample).
//!
//! Occlusion is a fixed-cost stand-in (a few slabs tested per ray), so that the
//! numbers are the shader's and the light sampling's; the ray kernel has its own
//! bench (`trace`).

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use streak_shade::{Light, LightSampler, Material, Occlusion, ShadingPoint, shade_occluded, shade_sampled};

/// Occluded when the ray crosses one of a few axis-aligned slabs far away.
struct Slabs;

impl Occlusion for Slabs {
    fn occluded(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        (1..=4).any(|k| {
            let z = 10.0 * k as f32;
            let t = (z - origin.z) / direction.z;
            t > 0.0 && t < distance && (origin.x + t * direction.x).abs() < 0.5
        })
    }
}

struct Grid(u32);

impl LightSampler for Grid {
    fn count(&self, _: usize) -> u32 {
        self.0
    }
    fn point(&self, light: usize, i: u32) -> [f32; 2] {
        let n = self.0.max(1) as f32;
        [((i as f32 + 0.5) / n + 0.37 * light as f32).fract(), (0.618_034 * (i + 1) as f32).fract()]
    }
}

fn lights(n: usize) -> Vec<Light> {
    (0..n)
        .map(|i| {
            let a = i as f32 * 0.7;
            let at = Vec3::new(8.0 * a.cos(), 8.0 * a.sin(), 12.0 + i as f32);
            match i % 3 {
                0 => Light::sphere(at, 0.5, Vec3::ONE, 10.0, 0.0),
                1 => Light::distant(-at, Vec3::ONE, 1.0, 0.0).with_angle(2.0),
                _ => Light::Rect {
                    center: at,
                    u: Vec3::X * 0.5,
                    v: Vec3::Y * 0.5,
                    radiance: Vec3::ONE,
                    map: None,
                    normalize: true,
                    shadows: true,
                },
            }
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let material =
        Material { diffuse: Vec3::splat(0.5), specular: Vec3::splat(0.3), roughness: 0.4, ..Material::default() };
    let points: Vec<ShadingPoint> = (0..256)
        .map(|i| {
            let a = i as f32 * 0.1;
            ShadingPoint {
                position: Vec3::new(a.sin(), a.cos(), 0.0),
                normal: Vec3::new(0.1 * a.cos(), 0.1 * a.sin(), 1.0).normalize(),
                tangent: None,
                across: None,
                to_eye: Vec3::Z,
            }
        })
        .collect();
    let mut group = c.benchmark_group("shade");
    group.throughput(criterion::Throughput::Elements(points.len() as u64));
    for n in [1, 4, 16] {
        let lights = lights(n);
        group.bench_function(format!("{n} lights, hard"), |b| {
            b.iter(|| points.iter().map(|p| shade_occluded(&material, &lights, p, &Slabs)).sum::<Vec3>())
        });
        group.bench_function(format!("{n} lights, soft x4"), |b| {
            b.iter(|| points.iter().map(|p| shade_sampled(&material, &lights, p, &Slabs, &Grid(4))).sum::<Vec3>())
        });
    }
    group.finish();
    black_box(());
}

criterion_group!(benches, bench);
criterion_main!(benches);
