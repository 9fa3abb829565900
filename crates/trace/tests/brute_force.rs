//! The hierarchy against testing every triangle: random moving triangles, random
//! rays at random times.

use glam::Vec3;
use proptest::prelude::*;
use streak_trace::{Bvh, Hit, MotionTriangles, Ray};

/// splitmix64: a fixed-seed stream for building one case.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.unit()
    }
    fn vec(&mut self, r: f32) -> Vec3 {
        Vec3::new(self.range(-r, r), self.range(-r, r), self.range(-r, r))
    }
}

/// `n` triangles of assorted sizes at `keys` keys; some share vertices.
fn geometry(keys: usize, n: usize, rng: &mut Rng) -> MotionTriangles {
    let mut base = Vec::new();
    let mut triangles = Vec::new();
    for i in 0..n {
        let centre = rng.vec(1.0);
        let size = if rng.unit() < 0.7 { rng.range(0.02, 0.2) } else { rng.range(0.2, 1.0) };
        if i > 0 && rng.unit() < 0.3 {
            // A neighbour sharing an edge with the previous triangle.
            let [_, b, c]: [u32; 3] = triangles[i - 1];
            base.push(centre * 0.1 + base[b as usize]);
            triangles.push([b, c, base.len() as u32 - 1]);
            continue;
        }
        let first = base.len() as u32;
        for _ in 0..3 {
            base.push(centre + rng.vec(size));
        }
        triangles.push([first, first + 1, first + 2]);
    }
    let velocity: Vec<Vec3> = base.iter().map(|_| if rng.unit() < 0.2 { Vec3::ZERO } else { rng.vec(0.4) }).collect();
    let mut positions = Vec::with_capacity(keys * base.len());
    for k in 0..keys {
        // Wiggly paths: each key its own offset.
        for (p, v) in base.iter().zip(&velocity) {
            let wobble = if k == 0 { Vec3::ZERO } else { rng.vec(0.05) };
            positions.push(*p + *v * k as f32 + wobble);
        }
    }
    MotionTriangles::new(keys, base.len(), positions, triangles).expect("valid")
}

fn ray(rng: &mut Rng) -> Ray {
    let origin = rng.vec(2.0);
    let mut direction = rng.vec(1.0);
    // Axis-aligned and axis-parallel directions now and then: zero components.
    match rng.next() % 6 {
        0 => direction.x = 0.0,
        1 => direction = Vec3::new(0.0, -0.0, direction.z),
        2 => direction = (rng.vec(1.0) - origin).normalize_or(Vec3::X),
        _ => {}
    }
    let t_min = if rng.unit() < 0.5 { 0.0 } else { rng.range(0.0, 1.0) };
    let t_max = if rng.unit() < 0.5 { f32::INFINITY } else { t_min + rng.range(0.0, 4.0) };
    let time = match rng.next() % 5 {
        0 => 0.0,
        1 => 1.0,
        2 => 0.5,
        _ => rng.unit(),
    };
    Ray::new(origin, direction, t_min, t_max, time)
}

fn brute_force(g: &MotionTriangles, ray: &Ray) -> Vec<(f32, u32)> {
    (0..g.triangle_count() as u32)
        .filter_map(|i| Some((ray.intersect_triangle(g.triangle_at(i, ray.time)?)?.0, i)))
        .collect()
}

fn check(g: &MotionTriangles, bvh: &Bvh, ray: &Ray) -> Result<(), TestCaseError> {
    let hits = brute_force(g, ray);
    prop_assert_eq!(bvh.occluded(ray), !hits.is_empty(), "{:?}", ray);
    // An any-hit filter sees every crossing it could accept: only odd triangles.
    let odd = hits.iter().any(|&(_, i)| i % 2 == 1);
    prop_assert_eq!(bvh.occluded_where(ray, |id, _| id % 2 == 1), odd, "{:?}", ray);
    let nearest = hits.iter().copied().min_by(|a, b| a.0.total_cmp(&b.0));
    let hit = bvh.closest_hit(ray);
    match (hit, nearest) {
        (None, None) => {}
        (Some(Hit { t, triangle, barycentrics }), Some((bt, bi))) => {
            prop_assert!((t - bt).abs() <= 1e-4 * bt.abs().max(1e-3), "t {} vs {} for {:?}", t, bt, ray);
            if triangle != bi {
                // A tie: the hierarchy's triangle is hit at the same distance.
                let same = hits.iter().any(|&(ht, hi)| hi == triangle && ht == t);
                prop_assert!(same, "triangle {} vs {} for {:?}", triangle, bi, ray);
            }
            prop_assert!((barycentrics.element_sum() - 1.0).abs() < 1e-4);
            let v = g.triangle_at(triangle, ray.time).expect("hit triangles are finite");
            let p = v[0] * barycentrics.x + v[1] * barycentrics.y + v[2] * barycentrics.z;
            let scale = ray.origin.abs().max_element() + (ray.direction * t).abs().max_element() + 1.0;
            prop_assert!((p - ray.at(t)).abs().max_element() < 1e-4 * scale, "{} vs {}", p, ray.at(t));
            // Occluded exactly when a hit lies in the interval.
            let in_range = Ray { t_max: t, ..*ray };
            prop_assert!(bvh.closest_hit(&in_range).is_none_or(|h| h.t <= t));
        }
        (a, b) => prop_assert!(false, "closest {:?} vs brute force {:?} for {:?}", a, b, ray),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn queries_match_brute_force(keys in prop::sample::select(vec![1usize, 2, 5]), n in 1usize..200, seed: u64) {
        let mut rng = Rng(seed);
        let g = geometry(keys, n, &mut rng);
        let bvh = Bvh::build(g.clone());
        prop_assert!(bvh.depth() >= 1);
        for _ in 0..48 {
            check(&g, &bvh, &ray(&mut rng))?;
        }
    }

    #[test]
    fn moment_trees_match_brute_force_at_their_keys(keys in 2usize..6, n in 1usize..200, seed: u64) {
        // One tree per key, of one topology built over the middle key: each answers
        // as brute force over its key's triangles does, whatever a ray's time.
        let mut rng = Rng(seed);
        let g = geometry(keys, n, &mut rng);
        let trees = Bvh::build_moments(&g).expect("valid geometry");
        prop_assert_eq!(trees.len(), keys);
        let (v, p) = (g.vertex_count(), g.positions());
        for (k, bvh) in trees.iter().enumerate() {
            let at_key = MotionTriangles::new(1, v, p[k * v..(k + 1) * v].to_vec(), g.triangles().to_vec())
                .expect("one key of valid geometry");
            for _ in 0..16 {
                check(&at_key, bvh, &ray(&mut rng))?;
            }
        }
    }
}

#[test]
fn larger_scenes_match_brute_force() {
    for (keys, seed) in [(1, 1u64), (2, 2), (5, 3), (17, 4)] {
        let mut rng = Rng(seed);
        let g = geometry(keys, 3000, &mut rng);
        let bvh = Bvh::build(g.clone());
        for _ in 0..300 {
            check(&g, &bvh, &ray(&mut rng)).expect("agrees");
        }
    }
}

#[test]
fn non_finite_triangles_are_never_hit() {
    let base =
        [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(0.0, 0.0, 1.0), Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
    let mut positions = base.to_vec();
    positions.extend(base);
    positions[6] = Vec3::new(f32::NAN, 0.0, 0.0); // triangle 0 at key 1
    let g = MotionTriangles::new(2, 6, positions, vec![[0, 1, 2], [3, 4, 5]]).expect("valid");
    let bvh = Bvh::build(g);
    let up = |time| Ray::new(Vec3::new(0.2, 0.2, -1.0), Vec3::Z, 0.0, f32::INFINITY, time);
    for time in [0.0, 0.5, 1.0] {
        let hit = bvh.closest_hit(&up(time)).expect("triangle 1");
        assert_eq!(hit.triangle, 1);
        assert!((hit.t - 2.0).abs() < 1e-6);
    }
    assert_eq!(bvh.leaf_order().collect::<Vec<_>>(), [1], "the left-out triangle is not in the leaf order");
    let everything_bad = MotionTriangles::fixed(vec![Vec3::INFINITY; 3], vec![[0, 1, 2]]).expect("valid");
    let bvh = Bvh::build(everything_bad);
    assert_eq!(bvh.depth(), 0);
    assert_eq!(bvh.leaf_order().count(), 0);
    assert!(!bvh.occluded(&up(0.0)));
}

#[test]
fn empty_geometry_and_degenerate_rays() {
    let bvh = Bvh::build(MotionTriangles::default());
    let r = Ray::new(Vec3::ZERO, Vec3::X, 0.0, 1.0, 0.0);
    assert!(!bvh.occluded(&r));
    assert!(bvh.closest_hit(&r).is_none());
    let g = MotionTriangles::fixed(
        vec![Vec3::new(1.0, -1.0, -1.0), Vec3::new(1.0, 1.0, -1.0), Vec3::new(1.0, 0.0, 1.0)],
        vec![[0, 1, 2]],
    )
    .expect("valid");
    let bvh = Bvh::build(g);
    assert!(bvh.occluded(&Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, 0.3)));
    assert!(bvh.occluded_ignoring(&Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, 0.3), 1));
    assert!(!bvh.occluded_ignoring(&Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, 0.3), 0));
    // The filter gets the crossing's barycentrics: a cutout of the triangle.
    let through = Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, 0.3);
    let at = std::cell::Cell::new(Vec3::ZERO);
    let blocked = bvh.occluded_where(&through, |id, b| {
        at.set(b);
        id == 0 && b.x > 2.0
    });
    assert!(!blocked);
    let hit = bvh.closest_hit(&through).expect("a hit");
    assert!((at.get() - hit.barycentrics).length() < 1e-6, "{} vs {}", at.get(), hit.barycentrics);
    assert!(bvh.occluded_where(&through, |_, b| (b.element_sum() - 1.0).abs() < 1e-5));
    for bad in [
        Ray::new(Vec3::ZERO, Vec3::X, 0.0, 0.5, 0.0),
        Ray::new(Vec3::ZERO, Vec3::X, 2.0, 1.0, 0.0),
        Ray::new(Vec3::ZERO, Vec3::X, f32::NAN, 2.0, 0.0),
        Ray::new(Vec3::ZERO, Vec3::ZERO, 0.0, 2.0, 0.0),
        Ray::new(Vec3::NAN, Vec3::X, 0.0, 2.0, 0.0),
        Ray::new(Vec3::ZERO, Vec3::new(f32::INFINITY, 0.0, 0.0), 0.0, 2.0, 0.0),
    ] {
        assert!(!bvh.occluded(&bad), "{bad:?}");
        assert!(bvh.closest_hit(&bad).is_none(), "{bad:?}");
    }
    // Any time works, even outside the shutter or NaN.
    assert!(bvh.occluded(&Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, f32::NAN)));
    assert!(bvh.occluded(&Ray::new(Vec3::ZERO, Vec3::X, 0.0, 2.0, 7.0)));
}

#[test]
fn bvh_is_sync_and_queries_in_parallel() {
    fn sync<T: Sync + Send>() {}
    sync::<Bvh>();
    let mut rng = Rng(9);
    let g = geometry(5, 2000, &mut rng);
    let bvh = Bvh::build(g);
    let rays: Vec<Ray> = (0..2000).map(|_| ray(&mut rng)).collect();
    let serial: Vec<bool> = rays.iter().map(|r| bvh.occluded(r)).collect();
    let parallel: Vec<bool> = std::thread::scope(|s| {
        let halves: Vec<_> =
            rays.chunks(1000).map(|c| s.spawn(|| c.iter().map(|r| bvh.occluded(r)).collect::<Vec<_>>())).collect();
        halves.into_iter().flat_map(|h| h.join().expect("no panic")).collect()
    });
    assert_eq!(serial, parallel);
    assert!(bvh.bytes() > 0);
}

#[test]
fn leaf_order_holds_every_triangle_once_and_neighbours_together() {
    let mut rng = Rng(7);
    for keys in [1, 5] {
        let g = geometry(keys, 3000, &mut rng);
        let bvh = Bvh::build(g.clone());
        let order: Vec<u32> = bvh.leaf_order().collect();
        let mut sorted = order.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), order.len(), "each triangle once");
        let finite: Vec<u32> = (0..g.triangle_count() as u32).filter(|&i| g.is_finite(i)).collect();
        assert_eq!(sorted, finite, "every finite triangle");
        // Consecutive triangles of the order lie closer together than consecutive ids.
        let centre = |i: u32| g.triangle_at(i, 0.5).map_or(Vec3::ZERO, |t| (t[0] + t[1] + t[2]) / 3.0);
        let walk = |ids: &[u32]| ids.windows(2).map(|w| centre(w[0]).distance(centre(w[1]))).sum::<f32>();
        assert!(walk(&order) < 0.5 * walk(&finite), "{} against {}", walk(&order), walk(&finite));
    }
}
