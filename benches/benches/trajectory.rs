//! Trajectory evaluation: the spline through time samples (one `PointEvaluator` per
//! time slice, then a short weighted sum per point) against pre-linearized paths
//! (`Polyline::eval`), and `AnimatedTransform::eval` for a three-op stack; plus the
//! one-off cost of fitting the polylines.
//!
//! Fixed-seed inputs: 10k points with 5 non-uniform time samples each, positions from
//! an integer hash.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Mat4, Quat, Vec3};
use streak_benches::unit;
use streak_trajectory::{AnimatedOp, AnimatedTransform, PointSamples, Polyline, RotationOrder, XformOp};

const POINTS: usize = 10_000;
const FIT_POINTS: usize = 1_000;
/// Sample times (time codes): the shutter [0, 1] with uneven spacing.
const TIMES: [f64; 5] = [0.0, 0.2, 0.5, 0.7, 1.0];
/// Time slices evaluated per iteration (shutter fractions = time codes here).
const SLICES: [f64; 4] = [0.1, 0.37, 0.62, 0.9];
const TOLERANCE: f32 = 1e-3;
const MAX_SEGMENTS: usize = 8;

/// Points on a unit ball swirling about z by up to a quarter turn over the shutter,
/// with a little per-point jitter (fur-like curved motion).
fn samples(points: usize) -> PointSamples {
    let rest: Vec<Vec3> = (0..points as u64)
        .map(|i| Vec3::new(unit(3 * i), unit(3 * i + 1), unit(3 * i + 2)) * 2.0 - Vec3::ONE)
        .collect();
    let positions = TIMES
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            rest.iter()
                .enumerate()
                .map(|(i, &p)| {
                    let spin = Quat::from_rotation_z(t as f32 * (0.5 + unit(i as u64 + 77_777)));
                    let jitter = 0.01 * (unit(((k * points + i) as u64) << 1) - 0.5);
                    spin * p + Vec3::splat(jitter)
                })
                .collect()
        })
        .collect();
    // The inputs are finite and the times strictly increasing.
    PointSamples::new(TIMES.to_vec(), positions).expect("fixed bench inputs are valid")
}

fn stack() -> AnimatedTransform {
    let animated = |samples: Vec<(f64, XformOp)>| AnimatedOp { samples, inverse: false };
    AnimatedTransform::identity().then_local(vec![
        animated(vec![
            (0.0, XformOp::Translate(Vec3::ZERO)),
            (0.5, XformOp::Translate(Vec3::new(1.0, 0.5, 0.0))),
            (1.0, XformOp::Translate(Vec3::new(2.0, 0.0, 0.0))),
        ]),
        animated(vec![
            (0.0, XformOp::Rotate(RotationOrder::Xyz, Vec3::new(0.0, 10.0, 0.0))),
            (0.5, XformOp::Rotate(RotationOrder::Xyz, Vec3::new(15.0, 10.0, 90.0))),
            (1.0, XformOp::Rotate(RotationOrder::Xyz, Vec3::new(30.0, 10.0, 180.0))),
        ]),
        AnimatedOp::fixed(XformOp::Scale(Vec3::splat(2.0))),
    ])
}

fn matrix_samples() -> AnimatedTransform {
    let samples = (0..3)
        .map(|k| {
            let t = f64::from(k) * 0.5;
            let m = Mat4::from_scale_rotation_translation(
                Vec3::new(1.0, 2.0, 0.5),
                Quat::from_rotation_y(t as f32 * 2.0),
                Vec3::X * t as f32,
            );
            (t, XformOp::Transform(m))
        })
        .collect();
    AnimatedTransform::identity().then_local(vec![AnimatedOp { samples, inverse: false }])
}

fn bench_eval(c: &mut Criterion) {
    let motion = samples(POINTS);
    let mut g = c.benchmark_group("trajectory_eval");
    g.throughput(Throughput::Elements((POINTS * SLICES.len()) as u64));
    g.bench_function(BenchmarkId::new("spline_point_evaluator", "10k_points_5_samples"), |b| {
        b.iter(|| {
            let mut acc = Vec3::ZERO;
            for &t in &SLICES {
                let e = motion.evaluator(black_box(t));
                for i in 0..POINTS {
                    acc += e.eval(i);
                }
            }
            acc
        });
    });
    for tolerance in [1e-2f32, TOLERANCE] {
        let lines = motion.fit_polylines(0.0, 1.0, tolerance, MAX_SEGMENTS);
        let mean = lines.iter().map(Polyline::segments).sum::<usize>() as f64 / lines.len() as f64;
        eprintln!("trajectory_eval: polylines fitted to {tolerance}: average {mean:.2} segments");
        g.bench_function(BenchmarkId::new("polyline_eval", format!("10k_points_tol_{tolerance}")), |b| {
            b.iter(|| {
                let mut acc = Vec3::ZERO;
                for &t in &SLICES {
                    let t = black_box(t as f32);
                    for line in &lines {
                        acc += line.eval(t);
                    }
                }
                acc
            });
        });
    }
    g.throughput(Throughput::Elements(1));
    let x = stack();
    g.bench_function(BenchmarkId::new("animated_transform", "translate_rotateXYZ_scale"), |b| {
        b.iter(|| x.eval(black_box(0.37)));
    });
    let m = matrix_samples();
    g.bench_function(BenchmarkId::new("animated_transform", "matrix_samples"), |b| {
        b.iter(|| m.eval(black_box(0.37)));
    });
    g.finish();
}

fn bench_fit(c: &mut Criterion) {
    let motion = samples(FIT_POINTS);
    let mut g = c.benchmark_group("trajectory_fit");
    g.throughput(Throughput::Elements(FIT_POINTS as u64));
    // 1e-2 fits within the budget (greedy farthest reach); 1e-3 would need about 17
    // segments, so the budget of 8 is spent by worst-first refinement.
    for tolerance in [1e-2f32, TOLERANCE] {
        g.bench_function(BenchmarkId::new("polyline_fit", format!("1k_points_5_samples_tol_{tolerance}")), |b| {
            b.iter(|| motion.fit_polylines(0.0, 1.0, black_box(tolerance), MAX_SEGMENTS));
        });
    }
    g.bench_function(BenchmarkId::new("motion_bounds", "1k_points_5_samples"), |b| {
        b.iter(|| motion.bounds_all(black_box(0.1), black_box(0.9)));
    });
    g.finish();
}

criterion_group!(benches, bench_eval, bench_fit);
criterion_main!(benches);
