//! Ray queries against the fur fixture (`fixtures/fur.usdc`) in world space: shadow
//! rays from visible hair points toward the scene's lights, with the geometry
//! moving over the shutter (5 keys, the world keys the renderer places at 4 or more
//! time slices) and frozen at its centre (one key), and the primary rays that find
//! those points. Shadow rays come in two orders: from random pixels (each ray far
//! from the last) and bucket by bucket, as the renderer traces them.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;
use streak_raster::sampling::{hash, unit};
use streak_scene::{Camera, Light, Scene};
use streak_trace::{Bvh, MotionTriangles, Ray};

const WIDTH: u32 = 480;
const HEIGHT: u32 = 360;
const PRIMARY_RAYS: u32 = 16_384;
const SEED: u32 = 11;

/// Every mesh at `keys` keys over the shutter (one key: the shutter's centre),
/// vertices concatenated, as `MeshFrame::new` in streak-render places them.
fn geometry(scene: &Scene, camera: &Camera, keys: usize) -> MotionTriangles {
    let vertex_count: usize = scene.meshes.iter().map(|m| m.points.len()).sum();
    let mut positions = Vec::with_capacity(keys * vertex_count);
    for k in 0..keys {
        let u = if keys == 1 { 0.5 } else { k as f64 / (keys - 1) as f64 };
        let camera_time = camera.shutter_time(scene.frame, u);
        for mesh in &scene.meshes {
            let time = scene.frame + (camera_time - scene.frame) * f64::from(mesh.blur_scale);
            let world_from_object = mesh.world_from_object.eval(time);
            let points = mesh.points.evaluator(time);
            positions.extend((0..mesh.points.len()).map(|i| world_from_object.transform_point3(points.eval(i))));
        }
    }
    let mut triangles = Vec::with_capacity(scene.triangle_count());
    let mut offset = 0u32;
    for mesh in &scene.meshes {
        triangles.extend(mesh.triangles.iter().map(|t| t.map(|i| i + offset)));
        offset += mesh.points.len() as u32;
    }
    MotionTriangles::new(keys, vertex_count, positions, triangles).expect("the scene is validated")
}

/// Camera rays through random pixels at random shutter fractions (`moment`: all at
/// `moment`).
fn primary_rays(scene: &Scene, camera: &Camera, moment: Option<f32>) -> Vec<Ray> {
    let scale = WIDTH as f32 * camera.focal_length / camera.horizontal_aperture;
    (0..PRIMARY_RAYS)
        .map(|i| {
            let r = |d| unit(hash(SEED, [i, 0], 0, d));
            let (x, y) = (r(0) * WIDTH as f32, r(1) * HEIGHT as f32);
            let time = moment.unwrap_or_else(|| r(2));
            let world_from_camera = camera.world_from_camera.eval(camera.shutter_time(scene.frame, f64::from(time)));
            let direction = Vec3::new((x - 0.5 * WIDTH as f32) / scale, (0.5 * HEIGHT as f32 - y) / scale, -1.0);
            Ray::new(
                world_from_camera.transform_point3(Vec3::ZERO),
                world_from_camera.transform_vector3(direction),
                camera.clipping_range[0],
                f32::INFINITY,
                time,
            )
        })
        .collect()
}

/// Camera rays in the order a renderer shades them: every pixel of 16 buckets of
/// 32x32 in the middle of the image (where the fur is deepest), bucket by bucket,
/// in each pixel by pixel, at random shutter times grouped by the quarter of the
/// shutter they fall in (the renderer's world segments; `moment`: all at `moment`).
fn bucket_rays(scene: &Scene, camera: &Camera, moment: Option<f32>) -> Vec<Ray> {
    let scale = WIDTH as f32 * camera.focal_length / camera.horizontal_aperture;
    let (x0, y0) = (WIDTH / 2 - 64, HEIGHT / 2 - 64);
    let mut rays: Vec<(u32, u32, Ray)> = (0..PRIMARY_RAYS)
        .map(|i| {
            let (bucket, pixel) = (i / 1024, i % 1024);
            let x = (x0 + (bucket % 4) * 32 + pixel % 32) as f32 + 0.5;
            let y = (y0 + (bucket / 4) * 32 + pixel / 32) as f32 + 0.5;
            let time = moment.unwrap_or_else(|| unit(hash(SEED, [i, 1], 0, 2)));
            let world_from_camera = camera.world_from_camera.eval(camera.shutter_time(scene.frame, f64::from(time)));
            let direction = Vec3::new((x - 0.5 * WIDTH as f32) / scale, (0.5 * HEIGHT as f32 - y) / scale, -1.0);
            let ray = Ray::new(
                world_from_camera.transform_point3(Vec3::ZERO),
                world_from_camera.transform_vector3(direction),
                camera.clipping_range[0],
                f32::INFINITY,
                time,
            );
            (bucket, ((time * 4.0) as u32).min(3), ray)
        })
        .collect();
    rays.sort_by_key(|&(bucket, segment, _)| (bucket, segment));
    rays.into_iter().map(|(_, _, ray)| ray).collect()
}

/// From every visible point toward every light, at the primary ray's time, the
/// origin moved `epsilon` toward the light.
fn shadow_rays(bvh: &Bvh, primary: &[Ray], lights: &[Light], epsilon: f32) -> Vec<Ray> {
    let mut rays = Vec::new();
    for ray in primary {
        let Some(hit) = bvh.closest_hit(ray) else { continue };
        let p = ray.at(hit.t);
        for light in lights {
            // Toward the light's centre (its one-direction form), as hard shadows do.
            let Some(incident) = light.incident(p) else { continue };
            let (direction, t_max) = (incident.direction, incident.distance);
            rays.push(Ray::new(p + direction * epsilon, direction, 0.0, t_max - epsilon, ray.time));
        }
    }
    rays
}

fn bench(c: &mut Criterion) {
    let fur = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/fur.usdc");
    let scene = match streak_usd::load(&fur, &streak_usd::LoadOptions::default()) {
        Ok(loaded) => loaded.scene,
        Err(e) => {
            eprintln!("skipping the trace benches: {e}");
            return;
        }
    };
    let camera = scene.camera.clone().unwrap_or_else(|| scene.framing_camera());
    let extent = scene.world_bounds().map_or(1.0, |(lo, hi)| (hi - lo).max_element());
    let epsilon = 1e-4 * extent;

    let mut group = c.benchmark_group("trace");
    for (name, keys, moment) in [("motion", 5, None), ("moment", 1, Some(0.5))] {
        let g = geometry(&scene, &camera, keys);
        let triangles = g.triangle_count();
        let start = Instant::now();
        let bvh = Bvh::build(g.clone());
        let built = start.elapsed();
        let primary = primary_rays(&scene, &camera, moment);
        let shadows = shadow_rays(&bvh, &primary, &scene.lights, epsilon);
        let blocked = shadows.iter().filter(|r| bvh.occluded(r)).count();
        eprintln!(
            "trace/{name}: {triangles} triangles, {keys} keys: build {:.1} ms, {:.0} bytes/triangle, depth {}; \
             {} of {PRIMARY_RAYS} primary rays hit, {} shadow rays, {blocked} occluded",
            built.as_secs_f64() * 1e3,
            bvh.bytes() as f64 / triangles as f64,
            bvh.depth(),
            shadows.len() / scene.lights.len().max(1),
            shadows.len(),
        );

        group.throughput(Throughput::Elements(shadows.len() as u64));
        group.bench_function(BenchmarkId::new("occluded", name), |b| {
            b.iter(|| shadows.iter().filter(|r| bvh.occluded(black_box(r))).count());
        });
        if moment.is_none() {
            group.throughput(Throughput::Elements(primary.len() as u64));
            group.bench_function(BenchmarkId::new("closest_hit", name), |b| {
                b.iter(|| primary.iter().filter_map(|r| bvh.closest_hit(black_box(r))).count());
            });
        }
        // The same kind of rays in a renderer's order (above): neighbouring rays
        // cross mostly the same nodes, which stay in the caches.
        let ordered = shadow_rays(&bvh, &bucket_rays(&scene, &camera, moment), &scene.lights, epsilon);
        eprintln!(
            "trace/{name}, bucket order: {} shadow rays, {} occluded",
            ordered.len(),
            ordered.iter().filter(|r| bvh.occluded(r)).count()
        );
        group.throughput(Throughput::Elements(ordered.len() as u64));
        group.bench_function(BenchmarkId::new("occluded_bucket_order", name), |b| {
            b.iter(|| ordered.iter().filter(|r| bvh.occluded(black_box(r))).count());
        });
        group.throughput(Throughput::Elements(triangles as u64));
        group.sample_size(10);
        group.bench_function(BenchmarkId::new("build", name), |b| {
            b.iter_batched(|| g.clone(), Bvh::build, criterion::BatchSize::LargeInput);
        });
        group.sample_size(100);
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
