//! Whole frames: regular against undersampled shading, exact against linearized
//! vertex paths, on the built-in fur ball (the fur fixture is benched by
//! `cargo xtask report`).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use streak_render::{RenderOptions, ShadingMode, render};

fn bench(c: &mut Criterion) {
    let scene = streak_scene::builtin::fur_ball();
    let base = RenderOptions { width: 320, height: 240, spp: 16, time_slices: 16, ..RenderOptions::default() };

    let mut group = c.benchmark_group("render_shading");
    group.sample_size(10);
    for (name, shading) in [("regular", ShadingMode::Regular), ("undersampled", ShadingMode::Undersampled)] {
        let options = RenderOptions { shading, ..base.clone() };
        group.bench_with_input(BenchmarkId::new("fur_ball", name), &options, |b, o| {
            b.iter(|| render(&scene, o, &|_, _| {}).map(|out| out.stats.visible_samples))
        });
    }
    group.finish();

    let mut group = c.benchmark_group("render_geometry");
    group.sample_size(10);
    for (name, tolerance) in [("exact", 0.0f32), ("linearized_0.1px", 0.1)] {
        let options = RenderOptions { motion_tolerance: tolerance, spp: 64, time_slices: 64, ..base.clone() };
        group.bench_with_input(BenchmarkId::new("fur_ball_64spp", name), &options, |b, o| {
            b.iter(|| render(&scene, o, &|_, _| {}).map(|out| out.stats.triangle_instances))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
