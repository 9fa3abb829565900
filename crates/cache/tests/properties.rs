//! Property tests of the shading cache against direct interpolation.

use std::collections::{HashMap, HashSet};

use glam::Vec3;
use proptest::prelude::*;
use streak_cache::ShadingCache;
use streak_subdiv::Level;

/// A deterministic "shader" whose colour depends on the bucket (so a stale cache
/// entry from an earlier bucket would be caught), the triangle and the node.
fn shader(bucket: usize, tri: u32, b: Vec3) -> Vec3 {
    let k = bucket as f32 * 0.37 + tri as f32 * 0.11;
    Vec3::new((b.x * 3.0 + k).sin(), (b.y * 5.0 - k).cos(), b.z * b.x + k.fract())
}

fn barycentrics() -> impl Strategy<Value = Vec3> {
    (0.0f32..=1.0, 0.0f32..=1.0).prop_map(|(a, b)| {
        let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
        Vec3::new(1.0 - a - b, a, b)
    })
}

/// Buckets: a triangle count and lookups (triangle, barycentrics); some
/// triangle indices are out of range.
fn buckets() -> impl Strategy<Value = Vec<(usize, Vec<(u32, Vec3)>)>> {
    prop::collection::vec(
        (0usize..40).prop_flat_map(|count| {
            (Just(count), prop::collection::vec((0u32..(count as u32 + 3), barycentrics()), 0..60))
        }),
        1..6,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn cache_matches_direct_interpolation(level in 0u8..=6, buckets in buckets()) {
        let level = Level::new(level).expect("level <= 6");
        let count = level.node_count();
        let mut cache = ShadingCache::<Vec3>::new(level);
        let mut distinct_total = 0u64;
        let mut peak = 0usize;
        let mut out_of_range = 0u64;
        for (bucket, (triangle_count, lookups)) in buckets.iter().enumerate() {
            cache.begin_bucket(*triangle_count);
            // begin_bucket clears.
            prop_assert_eq!(cache.bucket_triangles_shaded(), 0);
            for tri in 0..*triangle_count as u32 {
                prop_assert!(cache.get(tri).is_none());
            }
            prop_assert_eq!(cache.bytes(), triangle_count * 4);
            peak = peak.max(cache.bytes());
            let mut calls: HashMap<u32, usize> = HashMap::new();
            let mut touched = HashSet::new();
            for &(tri, b) in lookups {
                let got = cache.lookup(tri, b, |nodes, out| {
                    *calls.entry(tri).or_default() += 1;
                    assert_eq!(nodes.len(), count);
                    assert_eq!(out.len(), count);
                    for (o, &q) in out.iter_mut().zip(nodes) {
                        *o = shader(bucket, tri, q);
                    }
                });
                if (tri as usize) < *triangle_count {
                    touched.insert(tri);
                    let direct: Vec<Vec3> = level.nodes().iter().map(|&q| shader(bucket, tri, q)).collect();
                    let expected = level.interpolate(&direct, b);
                    prop_assert_eq!(got, expected);
                    prop_assert_eq!(cache.get(tri), Some(&direct[..]));
                } else {
                    out_of_range += 1;
                    prop_assert_eq!(got, Vec3::ZERO);
                    prop_assert!(cache.get(tri).is_none());
                }
                prop_assert_eq!(cache.bytes(), triangle_count * 4 + touched.len() * count * 12);
                peak = peak.max(cache.bytes());
            }
            // Exactly once per (triangle, bucket) touched; never for out-of-range.
            prop_assert_eq!(calls.len(), touched.len());
            prop_assert!(calls.values().all(|&n| n == 1), "{calls:?}");
            distinct_total += touched.len() as u64;
            prop_assert_eq!(cache.triangles_shaded(), distinct_total);
            prop_assert_eq!(cache.nodes_shaded(), count as u64 * distinct_total);
            prop_assert_eq!(cache.bucket_triangles_shaded(), touched.len());
            prop_assert_eq!(cache.peak_bytes(), peak);
            prop_assert_eq!(cache.out_of_range_lookups(), out_of_range);
        }
    }
}
