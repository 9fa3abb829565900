//! Subdivision lookup: `Level::locate` + Gouraud interpolation of `Vec3` node
//! colours, per level, against a naive search over all subtriangles.
//!
//! Fixed-seed inputs: 4096 pseudo-random barycentrics from an integer hash.

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Mat2, Vec2, Vec3};
use streak_benches::unit;
use streak_subdiv::Level;

const LOOKUPS: usize = 4096;

/// Uniformly distributed barycentrics inside the triangle.
fn inputs() -> Vec<Vec3> {
    (0..LOOKUPS as u64)
        .map(|k| {
            let (a, b) = (unit(2 * k), unit(2 * k + 1));
            let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
            Vec3::new(1.0 - a - b, a, b)
        })
        .collect()
}

fn colours(level: Level) -> Vec<Vec3> {
    (0..level.node_count() as u64)
        .map(|k| Vec3::new(unit(1_000_003 + 3 * k), unit(1_000_004 + 3 * k), unit(1_000_005 + 3 * k)))
        .collect()
}

/// The naive baseline: every subtriangle with its affine map from (b1, b2) to
/// local barycentrics precomputed; a lookup tests them in order until one
/// contains the point.
struct Naive {
    subtriangles: Vec<([u32; 3], Vec2, Mat2)>,
}

impl Naive {
    fn new(level: Level) -> Self {
        let nodes = level.nodes();
        let subtriangles = level
            .subtriangles()
            .map(|tri| {
                let [p0, p1, p2] = tri.map(|k| {
                    let b = nodes[k as usize];
                    Vec2::new(b.y, b.z)
                });
                let inverse = Mat2::from_cols(p1 - p0, p2 - p0).inverse();
                (tri, p0, if inverse.is_finite() { inverse } else { Mat2::ZERO })
            })
            .collect();
        Self { subtriangles }
    }

    #[inline]
    fn interpolate(&self, values: &[Vec3], b: Vec3) -> Vec3 {
        let p = Vec2::new(b.y, b.z);
        const EPS: f32 = -1e-6;
        let mut found = (self.subtriangles[0].0, Vec3::X);
        for &(nodes, origin, inverse) in &self.subtriangles {
            let w = inverse * (p - origin);
            let w0 = 1.0 - w.x - w.y;
            if w.x >= EPS && w.y >= EPS && w0 >= EPS {
                found = (nodes, Vec3::new(w0, w.x, w.y));
                break;
            }
        }
        let ([a, b, c], w) = found;
        values[a as usize] * w.x + values[b as usize] * w.y + values[c as usize] * w.z
    }
}

fn subdiv_lookup(c: &mut Criterion) {
    let inputs = inputs();
    let mut group = c.benchmark_group("subdiv_lookup");
    group.throughput(Throughput::Elements(LOOKUPS as u64));
    for level in Level::all().take(6) {
        let values = colours(level);
        group.bench_with_input(BenchmarkId::new("closed_form", level.get()), &level, |bench, &level| {
            bench.iter(|| {
                let level = black_box(level);
                let mut sum = Vec3::ZERO;
                for &b in black_box(&inputs) {
                    sum += level.interpolate(&values, b);
                }
                sum
            });
        });
        let naive = Naive::new(level);
        // Both find the same colours (up to rounding on subtriangle edges).
        for &b in &inputs {
            let (ours, theirs) = (level.interpolate(&values, b), naive.interpolate(&values, b));
            assert!(ours.abs_diff_eq(theirs, 1e-4), "{level:?} {b}: {ours} vs {theirs}");
        }
        group.bench_with_input(BenchmarkId::new("naive_search", level.get()), &naive, |bench, naive| {
            bench.iter(|| {
                let mut sum = Vec3::ZERO;
                for &b in black_box(&inputs) {
                    sum += naive.interpolate(&values, b);
                }
                sum
            });
        });
    }
    group.finish();
}

criterion_group!(benches, subdiv_lookup);
criterion_main!(benches);
