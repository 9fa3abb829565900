//! Two moving triangles rasterized together see exactly what they see one after the
//! other, and what testing every sample against them sees.

use glam::Vec3;
use proptest::prelude::*;
use streak_raster::{LinearVertex, Moving, MovingTriangle, Rect, SUBPIXEL_SCALE, SampleSet, Visibility};

/// A corner at `p` at the interval's start moving by `d` per unit of shutter.
fn corner(p: (f32, f32, f32), d: (f32, f32, f32)) -> LinearVertex {
    LinearVertex { position: Vec3::new(p.0, p.1, 1.0 + p.2), velocity: Vec3::new(d.0, d.1, d.2), time: 0.0 }
}

fn point() -> impl Strategy<Value = (f32, f32, f32)> {
    (0.0f32..24.0, 0.0f32..24.0, 0.0f32..1.0)
}

fn motion() -> impl Strategy<Value = (f32, f32, f32)> {
    (-30.0f32..30.0, -30.0f32..30.0, -0.5f32..0.5)
}

/// A drawn corner: a point and its motion.
type Drawn = ((f32, f32, f32), (f32, f32, f32));

/// The corner of `drawn`, its motion in x and y a twentieth when `slow` (pixels then
/// see a triangle over many strata).
fn drawn_corner(&(p, d): &Drawn, slow: bool) -> LinearVertex {
    let scale = if slow { 0.05 } else { 1.0 };
    corner(p, (d.0 * scale, d.1 * scale, d.2))
}

/// The quad of four drawn corners split along a diagonal, as a ribbon piece is, over
/// the run of `run.1` quarters of the shutter from quarter `run.0`: both triangles
/// and the interval, or `None` when one is not in front of the camera.
fn quad_pair(quad: &[Drawn], slow: bool, run: (u32, u32)) -> Option<(MovingTriangle, MovingTriangle, f32, f32)> {
    let [a, b, c, d] = [0, 1, 2, 3].map(|i| drawn_corner(&quad[i], slow));
    let (t0, t1) = (run.0 as f32 / 4.0, ((run.0 + run.1) as f32 / 4.0).min(1.0));
    Some((MovingTriangle::new([a, b, c], t0, t1)?, MovingTriangle::new([a, c, d], t0, t1)?, t0, t1))
}

/// Two triangles rasterized together, recording local indices 0 and 1.
fn pair<'a>(first: &'a MovingTriangle, second: &'a MovingTriangle) -> [Moving<'a>; 2] {
    [Moving { moving: first, triangle: 0, coverage: None }, Moving { moving: second, triangle: 1, coverage: None }]
}

/// The samples of the tests' region (four slices), and a test counter per pixel.
fn region_samples(spp: u32, seed: u32) -> (SampleSet, Vec<u32>) {
    let region = Rect { x0: 2, y0: 3, x1: 22, y1: 21 };
    let mut samples = SampleSet::default();
    samples.generate(region, spp, 4, seed);
    (samples, vec![0u32; region.area()])
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn a_pair_sees_what_its_triangles_see_one_after_the_other(
        quad in proptest::collection::vec((point(), motion()), 4),
        occluder in proptest::collection::vec((point(), motion()), 3),
        // Slow motion too: pixels see a triangle over many strata (the lanes path).
        slow in any::<bool>(),
        spp in prop_oneof![Just(4u32), Just(16), Just(64)],
        run in (0u32..4, 1u32..5),
        seed in any::<u32>(),
    ) {
        let Some((first, second, _, _)) = quad_pair(&quad, slow, run) else { return Ok(()) };
        let (samples, mut tests) = region_samples(spp, seed);
        // Something already seen in front of or behind them, for early rejection.
        let mut start = Visibility::default();
        start.reset(samples.len());
        let o = [0, 1, 2].map(|i| drawn_corner(&occluder[i], slow));
        if let Some(o) = MovingTriangle::new(o, 0.0, 1.0) {
            samples.rasterize_moving(&o, 7, &mut start, &mut tests);
        }
        let mut apart = start.clone();
        samples.rasterize_moving(&first, 0, &mut apart, &mut tests);
        samples.rasterize_moving(&second, 1, &mut apart, &mut tests);
        let mut together = start.clone();
        samples.rasterize_moving_group(&pair(&first, &second), &mut together, &mut tests);
        let seen = (0..samples.len()).filter(|&i| matches!(apart.triangle[i], 0 | 1)).count();
        for i in 0..samples.len() {
            prop_assert_eq!(apart.triangle[i], together.triangle[i], "sample {} ({} seen by the pair)", i, seen);
            prop_assert_eq!(apart.depth[i].to_bits(), together.depth[i].to_bits());
            prop_assert_eq!(apart.barycentrics[i], together.barycentrics[i]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    /// The rasterizer's pixel intervals, strata and gathered eight-lane tests (the
    /// buffer filled and emptied within a pixel at high spp) keep exactly the hits of
    /// testing every sample of the region, in its interval, against each triangle in
    /// order.
    #[test]
    fn a_pair_sees_what_testing_every_sample_sees(
        quad in proptest::collection::vec((point(), motion()), 4),
        slow in any::<bool>(),
        spp in prop_oneof![Just(1u32), Just(16), Just(64), Just(256)],
        run in (0u32..4, 1u32..5),
        seed in any::<u32>(),
    ) {
        let Some((first, second, t0, t1)) = quad_pair(&quad, slow, run) else { return Ok(()) };
        let (samples, mut tests) = region_samples(spp, seed);
        let mut rasterized = Visibility::default();
        rasterized.reset(samples.len());
        samples.rasterize_moving_group(&pair(&first, &second), &mut rasterized, &mut tests);
        let mut hits = 0;
        for i in 0..samples.len() {
            let t = samples.time(i);
            let [x, y] = samples.position(i).map(|v| (v * SUBPIXEL_SCALE) as i64);
            let (mut triangle, mut depth) = (Visibility::NONE, f32::INFINITY);
            if t >= t0 && t < t1 {
                for (k, m) in [&first, &second].into_iter().enumerate() {
                    if let Some(hit) = m.test(x, y, t)
                        && hit.depth < depth
                    {
                        (triangle, depth) = (k as u32, hit.depth);
                    }
                }
            }
            hits += usize::from(triangle != Visibility::NONE);
            prop_assert_eq!(rasterized.triangle[i], triangle, "sample {} at time {} ({} hits so far)", i, t, hits);
            prop_assert_eq!(rasterized.depth[i].to_bits(), depth.to_bits());
        }
    }
}

#[test]
fn a_pair_over_different_intervals_is_rasterized_one_by_one() {
    let a = corner((4.0, 4.0, 0.0), (8.0, 0.0, 0.0));
    let b = corner((12.0, 5.0, 0.0), (8.0, 0.0, 0.0));
    let c = corner((6.0, 14.0, 0.0), (8.0, 0.0, 0.0));
    let d = corner((3.0, 12.0, 0.0), (8.0, 0.0, 0.0));
    let first = MovingTriangle::new([a, b, c], 0.0, 0.5).expect("in front");
    let second = MovingTriangle::new([a, c, d], 0.5, 1.0).expect("in front");
    let region = Rect { x0: 0, y0: 0, x1: 24, y1: 20 };
    let mut samples = SampleSet::default();
    samples.generate(region, 16, 4, 3);
    let mut tests = vec![0u32; region.area()];
    let mut apart = Visibility::default();
    apart.reset(samples.len());
    samples.rasterize_moving(&first, 0, &mut apart, &mut tests);
    samples.rasterize_moving(&second, 1, &mut apart, &mut tests);
    let mut together = Visibility::default();
    together.reset(samples.len());
    samples.rasterize_moving_group(&pair(&first, &second), &mut together, &mut tests);
    assert!((0..samples.len()).filter(|&i| apart.is_hit(i)).count() > 100);
    assert_eq!(apart.triangle, together.triangle);
    assert_eq!(apart.depth, together.depth);
}
