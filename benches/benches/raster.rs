//! Rasterizer throughput on near-pixel-sized triangles, like hair.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use std::hint::black_box;
use streak_raster::{LinearVertex, Moving, MovingTriangle, Rect, SampleSet, TriangleSetup, Visibility, sampling};

/// Thin, short ribbon-like triangles scattered over a 32x32 bucket: about one pixel
/// wide and a few long, at fixed pseudo-random places.
fn hair_triangles(count: u32) -> Vec<[Vec3; 3]> {
    (0..count)
        .map(|i| {
            let r = |d| sampling::unit(sampling::hash(7, [i, 0], 0, d));
            let base = Vec3::new(1.0 + 30.0 * r(0), 1.0 + 30.0 * r(1), 5.0 + r(2));
            let angle = std::f32::consts::TAU * r(3);
            let along = Vec3::new(angle.cos(), angle.sin(), 0.0) * (1.0 + 3.0 * r(4));
            let across = Vec3::new(-angle.sin(), angle.cos(), 0.0) * 0.8;
            [base, base + along, base + across]
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let tris = hair_triangles(4096);
    let region = Rect { x0: 0, y0: 0, x1: 32, y1: 32 };

    let mut group = c.benchmark_group("raster_setup");
    group.throughput(Throughput::Elements(tris.len() as u64));
    group.bench_function("hair_triangles", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for t in &tris {
                n += u32::from(TriangleSetup::new(black_box(*t)).is_some());
            }
            n
        });
    });
    group.finish();

    // `hair_spp`: each triangle one instance of one time slice (slice `i % spp`),
    // tested against that slice's sample of each pixel it reaches. `hair_still`: as
    // the renderer tests a triangle that does not move, one instance over the whole
    // shutter against every sample of each pixel (per-slice instances are what it
    // builds only for pieces clipped at the camera's near or far plane).
    let mut group = c.benchmark_group("raster_sample_tests");
    for (name, per_slice) in [("hair_spp", true), ("hair_still", false)] {
        for spp in [16u32, 64] {
            let mut samples = SampleSet::default();
            samples.generate(region, spp, spp, 1);
            let setups: Vec<TriangleSetup> = tris.iter().filter_map(|t| TriangleSetup::new(*t)).collect();
            let mut visibility = Visibility::default();
            let mut tests = vec![0u32; region.area()];
            let pass = |visibility: &mut Visibility, tests: &mut [u32]| -> u64 {
                visibility.reset(samples.len());
                let slice = |i: usize| per_slice.then_some(i as u32 % spp);
                setups
                    .iter()
                    .enumerate()
                    .map(|(i, s)| samples.rasterize_mapped(s, slice(i), i as u32, None, visibility, tests))
                    .sum()
            };
            // One pass counts the sample tests, for the throughput.
            group.throughput(Throughput::Elements(pass(&mut visibility, &mut tests)));
            group.bench_with_input(BenchmarkId::new(name, spp), &spp, |b, _| {
                b.iter(|| pass(&mut visibility, &mut tests));
            });
        }
    }
    group.finish();

    // Time-continuous: the same hair triangles moving 2 px (a slow run) or 8 px (a
    // fast one) over the whole shutter, each one instance tested at every sample's own
    // time. Throughput in sample tests; `instances` in triangles set up.
    let mut group = c.benchmark_group("raster_moving");
    for (name, motion) in [("2px", 2.0f32), ("8px", 8.0)] {
        let moving = |t: &[Vec3; 3], i: usize| {
            let r = |d| sampling::unit(sampling::hash(9, [i as u32, 0], 0, d));
            let v = Vec3::new(r(0) - 0.5, r(1) - 0.5, 0.0).normalize_or(Vec3::X) * motion;
            t.map(|p| LinearVertex { position: p - 0.5 * v, velocity: v, time: 0.0 })
        };
        let corners: Vec<[LinearVertex; 3]> = tris.iter().enumerate().map(|(i, t)| moving(t, i)).collect();
        group.throughput(Throughput::Elements(corners.len() as u64));
        group.bench_function(BenchmarkId::new("instances", name), |b| {
            b.iter(|| corners.iter().filter(|c| MovingTriangle::new(black_box(**c), 0.0, 1.0).is_some()).count());
        });
        for spp in [16u32, 32, 64] {
            let mut samples = SampleSet::default();
            samples.generate(region, spp, 1, 1);
            let instances: Vec<MovingTriangle> =
                corners.iter().filter_map(|c| MovingTriangle::new(*c, 0.0, 1.0)).collect();
            let mut visibility = Visibility::default();
            let mut tests = vec![0u32; region.area()];
            visibility.reset(samples.len());
            let per_pass: u64 = instances
                .iter()
                .enumerate()
                .map(|(i, m)| samples.rasterize_moving(m, i as u32, &mut visibility, &mut tests))
                .sum();
            group.throughput(Throughput::Elements(per_pass));
            group.bench_with_input(BenchmarkId::new(format!("sample_tests_{name}"), spp), &spp, |b, _| {
                b.iter(|| {
                    visibility.reset(samples.len());
                    let mut n = 0;
                    for (i, m) in instances.iter().enumerate() {
                        n += samples.rasterize_moving(m, i as u32, &mut visibility, &mut tests);
                    }
                    n
                });
            });
        }
    }
    group.finish();

    // Ribbon pieces: each hair triangle and the one completing it to a
    // parallelogram (sharing the edge `b c`), moving 8 px together, rasterized one
    // triangle at a time and as pairs (`rasterize_moving_group`: the pixels visited
    // once for both). Throughput in triangles.
    let mut group = c.benchmark_group("raster_pairs");
    let pieces: Vec<[MovingTriangle; 2]> = tris
        .iter()
        .enumerate()
        .filter_map(|(i, &[a, b, c])| {
            let r = |d| sampling::unit(sampling::hash(9, [i as u32, 0], 0, d));
            let v = Vec3::new(r(0) - 0.5, r(1) - 0.5, 0.0).normalize_or(Vec3::X) * 8.0;
            let at = |p: Vec3| LinearVertex { position: p - 0.5 * v, velocity: v, time: 0.0 };
            let d = b + c - a;
            Some([
                MovingTriangle::new([at(a), at(b), at(c)], 0.0, 1.0)?,
                MovingTriangle::new([at(b), at(d), at(c)], 0.0, 1.0)?,
            ])
        })
        .collect();
    group.throughput(Throughput::Elements(2 * pieces.len() as u64));
    for spp in [16u32, 64] {
        let mut samples = SampleSet::default();
        samples.generate(region, spp, 1, 1);
        let mut visibility = Visibility::default();
        let mut tests = vec![0u32; region.area()];
        group.bench_with_input(BenchmarkId::new("one_by_one", spp), &spp, |b, _| {
            b.iter(|| {
                visibility.reset(samples.len());
                let mut n = 0;
                for (i, [m, o]) in pieces.iter().enumerate() {
                    n += samples.rasterize_moving(m, 2 * i as u32, &mut visibility, &mut tests);
                    n += samples.rasterize_moving(o, 2 * i as u32 + 1, &mut visibility, &mut tests);
                }
                n
            });
        });
        group.bench_with_input(BenchmarkId::new("together", spp), &spp, |b, _| {
            b.iter(|| {
                visibility.reset(samples.len());
                let mut n = 0;
                for (i, [m, o]) in pieces.iter().enumerate() {
                    let pair = [
                        Moving { moving: m, triangle: 2 * i as u32, coverage: None },
                        Moving { moving: o, triangle: 2 * i as u32 + 1, coverage: None },
                    ];
                    n += samples.rasterize_moving_group(&pair, &mut visibility, &mut tests);
                }
                n
            });
        });
    }
    group.finish();

    let mut group = c.benchmark_group("raster_samples");
    group.throughput(Throughput::Elements(32 * 32 * 16));
    group.bench_function("generate_32x32_16spp", |b| {
        let mut samples = SampleSet::default();
        b.iter(|| samples.generate(black_box(region), 16, 16, 3));
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
