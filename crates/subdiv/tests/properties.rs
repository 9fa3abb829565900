//! Property tests of the subdivision: every property is checked at every level
//! `0..=MAX_LEVEL` for each generated input.

use glam::{Vec2, Vec3};
use proptest::prelude::*;
use streak_subdiv::{Level, Location, MAX_LEVEL};

/// Barycentrics as they reach `locate`: inside the triangle, exactly on edges and
/// vertices, at subdivision nodes, slightly outside or not summing to 1.
fn barycentrics() -> impl Strategy<Value = Vec3> {
    let inside = (0.0f32..=1.0, 0.0f32..=1.0).prop_map(|(a, b)| {
        let (a, b) = if a + b > 1.0 { (1.0 - a, 1.0 - b) } else { (a, b) };
        Vec3::new(1.0 - a - b, a, b)
    });
    let on_edge = (0usize..3, 0.0f32..=1.0).prop_map(|(e, t)| {
        let corners = [Vec3::X, Vec3::Y, Vec3::Z];
        corners[e].lerp(corners[(e + 1) % 3], t)
    });
    let vertex = (0usize..3).prop_map(|v| [Vec3::X, Vec3::Y, Vec3::Z][v]);
    let node = (0u32..=128, 0u32..=128).prop_map(|(i, j)| {
        let (i, j) = if i + j > 128 { (128 - i, 128 - j) } else { (i, j) };
        Vec3::new((128 - i - j) as f32, i as f32, j as f32) / 128.0
    });
    let rounding = (inside.clone(), prop::array::uniform3(-1e-6f32..1e-6)).prop_map(|(b, e)| b + Vec3::from(e));
    let unnormalised = (inside.clone(), 0.01f32..100.0).prop_map(|(b, s)| b * s);
    prop_oneof![4 => inside, 2 => on_edge, 1 => vertex, 2 => node, 2 => rounding, 1 => unnormalised]
}

/// What `locate` promises to interpolate: negatives clamped, renormalised.
fn sanitised(b: Vec3) -> Vec3 {
    let b = b.max(Vec3::ZERO);
    b / b.element_sum()
}

fn levels() -> impl Iterator<Item = Level> {
    Level::all()
}

/// A cheap deterministic hash to fill node tables with arbitrary values.
fn hash(seed: u64, index: u64) -> f32 {
    let mut x = seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15);
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 31;
    (x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
}

fn random_values(level: Level, seed: u64) -> Vec<Vec3> {
    (0..level.node_count() as u64)
        .map(|k| Vec3::new(hash(seed, 3 * k), hash(seed, 3 * k + 1), hash(seed, 3 * k + 2)))
        .collect()
}

/// Local barycentrics of `b` in the subtriangle with `nodes`, by a direct 2D
/// solve in (b1, b2): independent of `locate`.
fn local_barycentrics(level: Level, nodes: [u32; 3], b: Vec3) -> Vec3 {
    let table = level.nodes();
    let [p0, p1, p2] = nodes.map(|k| {
        let q = table[k as usize];
        Vec2::new(q.y, q.z)
    });
    let p = Vec2::new(b.y, b.z);
    let (e1, e2, d) = (p1 - p0, p2 - p0, p - p0);
    let det = e1.perp_dot(e2);
    let w1 = d.perp_dot(e2) / det;
    let w2 = e1.perp_dot(d) / det;
    Vec3::new(1.0 - w1 - w2, w1, w2)
}

fn rebuild(level: Level, loc: &Location) -> Vec3 {
    loc.interpolate(level.nodes())
}

/// Max |f| over a set of values, at least 1.
fn scale_of(values: &[Vec3]) -> f32 {
    values.iter().map(|v| v.abs().max_element()).fold(1.0, f32::max)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// 3. Partition of unity, and locate always gives valid nodes.
    #[test]
    fn weights_are_a_partition_of_unity(b in barycentrics()) {
        for level in levels() {
            let loc = level.locate(b);
            prop_assert!(loc.weights.min_element() >= 0.0, "{level:?} {b} {loc:?}");
            prop_assert!((loc.weights.element_sum() - 1.0).abs() <= 2e-5, "{level:?} {b} {loc:?}");
            prop_assert!(loc.nodes.iter().all(|&k| (k as usize) < level.node_count()));
            prop_assert!((loc.subtriangle as usize) < level.subtriangle_count());
        }
    }

    /// 5. Round trip: the located subtriangle is the one its number names, it
    /// contains the point (independently computed local barycentrics are >= 0 and
    /// agree), and its local barycentrics rebuild the global point.
    #[test]
    fn locate_round_trips(b in barycentrics()) {
        let target = sanitised(b);
        for level in levels().skip(1) {
            let loc = level.locate(b);
            prop_assert_eq!(level.subtriangle_nodes(loc.subtriangle as usize), Some(loc.nodes));
            let local = local_barycentrics(level, loc.nodes, target);
            // 1 ulp of the scaled coordinate at n = 128 is ~1.5e-5.
            prop_assert!(local.min_element() >= -4e-5, "{level:?} {b} {loc:?} {local}");
            prop_assert!(local.abs_diff_eq(loc.weights, 4e-5), "{level:?} {b} {loc:?} {local}");
            let rebuilt = rebuild(level, &loc);
            prop_assert!(rebuilt.abs_diff_eq(target, 1e-6), "{level:?} {b} {rebuilt} {target}");
        }
    }

    /// 2. Linear precision: an affine function of 3D position on an arbitrary
    /// triangle is reproduced everywhere, from level 1 on.
    #[test]
    fn affine_functions_are_reproduced(
        b in barycentrics(),
        corners in prop::array::uniform3(prop::array::uniform3(-10.0f32..10.0)),
        offset in prop::array::uniform3(-10.0f32..10.0),
        gradient in prop::array::uniform3(prop::array::uniform3(-10.0f32..10.0)),
    ) {
        let [p0, p1, p2] = corners.map(Vec3::from);
        let offset = Vec3::from(offset);
        let gradient = glam::Mat3::from_cols_array_2d(&gradient);
        let position = |b: Vec3| p0 * b.x + p1 * b.y + p2 * b.z;
        let f = |p: Vec3| offset + gradient * p;
        let target = f(position(sanitised(b)));
        for level in levels().skip(1) {
            let values: Vec<Vec3> = level.nodes().iter().map(|&q| f(position(q))).collect();
            let got = level.interpolate(&values, b);
            let tolerance = 1e-5 * scale_of(&values);
            prop_assert!(got.abs_diff_eq(target, tolerance), "{level:?} {b}: {got} vs {target}");
        }
    }

    /// 4. Continuity: on every internal subtriangle edge, the two subtriangles
    /// sharing it give the same value, and locate's value just either side of it
    /// converges to that value.
    #[test]
    fn interpolation_is_continuous_across_subtriangle_edges(seed in any::<u64>(), t in 0.05f32..=0.95) {
        for level in levels().skip(2) {
            let values = random_values(level, seed);
            let table = level.nodes();
            let n = level.segments() as f32;
            // A thousandth of a subtriangle across the edge.
            let delta = 1e-3 / n;
            // Every internal edge is shared by exactly one downward subtriangle and one
            // upward one, so walking the downward ones' edges visits each internal
            // edge once. Downward subtriangles list their nodes in decreasing order.
            let mut edges = 0;
            for (s, [a, b, c]) in level.subtriangles().enumerate().filter(|(_, t)| t[0] > t[1]) {
                edges += 3;
                for (p, q, far) in [(a, b, c), (b, c, a), (c, a, b)] {
                    let (bp, bq) = (table[p as usize], table[q as usize]);
                    let on_edge = bp.lerp(bq, t);
                    let inward = (table[far as usize] - bp.lerp(bq, 0.5)).normalize() * delta;
                    let inside = level.locate(on_edge + inward);
                    let outside = level.locate(on_edge - inward);
                    prop_assert_eq!(inside.subtriangle as usize, s);
                    prop_assert!(outside.subtriangle as usize != s, "{level:?} s={s} edge {p}-{q} {on_edge} {inward} {inside:?} {outside:?}");
                    prop_assert!(outside.nodes.contains(&p) && outside.nodes.contains(&q), "{outside:?}");
                    // Both neighbours' linear pieces, evaluated exactly on the edge.
                    let mine = Location { weights: local_barycentrics(level, inside.nodes, on_edge), ..inside };
                    let theirs = Location { weights: local_barycentrics(level, outside.nodes, on_edge), ..outside };
                    let (vm, vt) = (mine.interpolate(&values), theirs.interpolate(&values));
                    prop_assert!(vm.abs_diff_eq(vt, 1e-4), "{level:?} edge {p}-{q}: {vm} vs {vt}");
                    let on = level.interpolate(&values, on_edge);
                    prop_assert!(on.abs_diff_eq(vm, 1e-4), "{level:?} edge {p}-{q}: {on} vs {vm}");
                    // Values just either side differ by O(delta): node values lie in
                    // [-1, 1], so each component changes by at most ~2 per 1/n.
                    let step = (inside.interpolate(&values) - outside.interpolate(&values)).abs().max_element();
                    prop_assert!(step <= 8.0 * delta * n, "{level:?} edge {p}-{q}: step {step}");
                }
            }
            // Internal edges of an n-grid: 3n(n-1)/2.
            let n = level.segments() as usize;
            prop_assert_eq!(edges, 3 * n * (n - 1) / 2);
        }
    }

    /// 7. Level 0 is constant (the centroid node's value); level 1 is Gouraud on the
    /// three vertices.
    #[test]
    fn levels_0_and_1_are_flat_and_gouraud(b in barycentrics(), values in prop::array::uniform3(-100.0f32..100.0)) {
        let level0 = Level::ZERO;
        prop_assert_eq!(level0.node_count(), 1);
        prop_assert_eq!(level0.node_barycentrics(0), Vec3::splat(1.0 / 3.0));
        prop_assert_eq!(level0.interpolate(&[values[0]], b), values[0]);

        let level1 = Level::new(1).expect("level 1");
        prop_assert_eq!(level1.nodes(), &[Vec3::X, Vec3::Y, Vec3::Z][..]);
        let w = sanitised(b);
        let gouraud = values[0] * w.x + values[1] * w.y + values[2] * w.z;
        let got = level1.interpolate(&values, b);
        prop_assert!((got - gouraud).abs() <= 1e-4, "{b}: {got} vs {gouraud}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// 1. Exact at nodes: interpolation returns each node's value at its barycentrics.
    #[test]
    fn interpolation_is_exact_at_nodes(seed in any::<u64>()) {
        for level in levels() {
            let values = random_values(level, seed);
            for (k, &b) in level.nodes().iter().enumerate() {
                prop_assert_eq!(level.interpolate(&values, b), values[k], "{:?} node {}", level, k);
                prop_assert_eq!(level.node_barycentrics(k), b);
            }
        }
    }

    /// 6. Convergence: for a smooth non-linear function the max error falls by about
    /// 4x per level (second order) from level 2 to 6. The function has curvature
    /// bounded away from 0 (the quadratic term), so that the error stays well above
    /// f32 rounding at level 6, and gentle higher derivatives, so that level 2 is
    /// already in the asymptotic regime.
    #[test]
    fn error_falls_fourfold_per_level(
        frequency in prop::array::uniform2(-0.5f32..0.5),
        phase in 0.0f32..std::f32::consts::TAU,
        growth in prop::array::uniform2(-0.5f32..0.5),
    ) {
        let (frequency, growth) = (Vec2::from(frequency), Vec2::from(growth));
        // Position in a unit right triangle: (b1, b2).
        let f = |b: Vec3| {
            let p = Vec2::new(b.y, b.z);
            (frequency.dot(p) + phase).sin() + growth.dot(p).exp() + 0.5 * p.length_squared()
        };
        // Sample points on a 256-grid: every cell of levels <= 6 sees the same
        // sample pattern, so the ratio of max errors measures the order.
        const GRID: u32 = 256;
        let samples: Vec<Vec3> = (0..=GRID)
            .flat_map(|j| (0..=GRID - j).map(move |i| {
                Vec3::new((GRID - i - j) as f32, i as f32, j as f32) / GRID as f32
            }))
            .collect();
        let max_error = |level: Level| {
            let values: Vec<f32> = level.nodes().iter().map(|&q| f(q)).collect();
            samples.iter().map(|&b| (level.interpolate(&values, b) - f(b)).abs()).fold(0.0, f32::max)
        };
        let errors: Vec<f32> = (2..=6).map(|k| max_error(Level::new(k).expect("level"))).collect();
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            prop_assert!((3.0..=5.0).contains(&ratio), "errors {errors:?}: ratio {ratio}");
        }
    }
}

#[test]
fn every_level_is_covered() {
    assert_eq!(levels().count(), MAX_LEVEL as usize + 1);
    assert_eq!(levels().last().map(Level::get), Some(MAX_LEVEL));
}

/// Two triangles sharing an edge (traversed in opposite directions, at different
/// edge numbers) compute bit-equal positions for their shared edge nodes when one
/// takes the other's edge nodes in reverse.
#[test]
fn triangles_sharing_an_edge_agree_on_its_nodes() {
    let (p, q, r, s) =
        (Vec3::new(0.3, -1.7, 2.9), Vec3::new(4.1, 0.6, -0.35), Vec3::new(-2.2, 3.3, 1.1), Vec3::new(1.9, -4.4, 0.7));
    // Consistently oriented: A = (p, q, r) has edge 0 = p->q; B = (s, q, p) has edge 1 = q->p.
    let a = [p, q, r];
    let b = [s, q, p];
    let position = |tri: [Vec3; 3], w: Vec3| tri[0] * w.x + tri[1] * w.y + tri[2] * w.z;
    for level in levels().skip(1) {
        let table = level.nodes();
        let along_a: Vec<Vec3> = level.edge_nodes(0).map(|k| position(a, table[k])).collect();
        let along_b: Vec<Vec3> = level.edge_nodes(1).rev().map(|k| position(b, table[k])).collect();
        assert_eq!(along_a.len(), level.segments() as usize + 1);
        assert_eq!(along_a, along_b, "{level:?}");
        assert_eq!(along_a.first(), Some(&p));
        assert_eq!(along_a.last(), Some(&q));
        // Every other pairing of edges also agrees once the vertex order matches.
        for ea in 0..3 {
            for eb in 0..3 {
                let tri_a = [a[ea], a[(ea + 1) % 3], a[(ea + 2) % 3]];
                let tri_b = [b[eb], b[(eb + 1) % 3], b[(eb + 2) % 3]];
                // Edge 0 of the rotated triangles is edge ea of A / eb of B.
                let xa: Vec<Vec3> = level.edge_nodes(ea).map(|k| position(a, table[k])).collect();
                let ya: Vec<Vec3> = level.edge_nodes(0).map(|k| position(tri_a, table[k])).collect();
                assert_eq!(xa, ya);
                let xb: Vec<Vec3> = level.edge_nodes(eb).map(|k| position(b, table[k])).collect();
                let yb: Vec<Vec3> = level.edge_nodes(0).map(|k| position(tri_b, table[k])).collect();
                assert_eq!(xb, yb);
            }
        }
    }
}

/// Shared edges also share interpolated values: Gouraud colours that agree at the
/// shared nodes agree everywhere along the edge.
#[test]
fn triangles_sharing_an_edge_interpolate_the_same_colours_on_it() {
    for level in levels().skip(1) {
        let table = level.nodes();
        let mut a = random_values(level, 1);
        let mut b = random_values(level, 2);
        // Shared edge: A's edge 2 (v2 -> v0) is B's edge 0 (v0 -> v1) reversed.
        let shared: Vec<Vec3> =
            (0..=level.segments()).map(|k| Vec3::new((k as f32).sin(), (k as f32).cos(), k as f32)).collect();
        for (k, node) in level.edge_nodes(2).enumerate() {
            a[node] = shared[k];
        }
        for (k, node) in level.edge_nodes(0).rev().enumerate() {
            b[node] = shared[k];
        }
        for step in 0..=100 {
            let t = step as f32 / 100.0;
            let on_a = table[level.node_index(0, level.segments())].lerp(table[0], t);
            let on_b = table[level.node_index(level.segments(), 0)].lerp(table[0], t);
            let (va, vb) = (level.interpolate(&a, on_a), level.interpolate(&b, on_b));
            assert!(va.abs_diff_eq(vb, 1e-5), "{level:?} t={t}: {va} vs {vb}");
        }
    }
}
