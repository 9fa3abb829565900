//! The image depends on the scene and options, never on threads or bucket order.

mod common;
use common::*;
use streak_render::{CacheScope, Filter, FilterKind, ShadingMode};

fn fur(width: u32, height: u32) -> (streak_scene::Scene, streak_render::RenderOptions) {
    let mut o = options(width, height);
    o.spp = 8;
    o.time_slices = 8;
    (streak_scene::builtin::fur_ball(), o)
}

#[test]
fn one_thread_and_many_give_identical_pixels() {
    let (s, mut o) = fur(96, 72);
    for (shading, cache) in [
        (ShadingMode::Regular, CacheScope::Frame),
        (ShadingMode::Undersampled, CacheScope::Frame),
        (ShadingMode::Undersampled, CacheScope::Bucket),
    ] {
        o.shading = shading;
        o.cache = cache;
        // Undersampled at several moments as well: every moment's nodes.
        o.shade_moments = if shading == ShadingMode::Undersampled { 3 } else { 1 };
        o.threads = Some(1);
        let one = run(&s, &o);
        for threads in [2, 3, 7] {
            o.threads = Some(threads);
            let many = run(&s, &o);
            assert!(one.film.rgba == many.film.rgba, "{shading:?} {cache:?}: {threads} threads differ");
            assert!(one.film.depth == many.film.depth);
            assert!(one.film.sample_tests == many.film.sample_tests);
            assert!(one.film.shading == many.film.shading);
            let counts =
                |o: &streak_render::Output| streak_render::Stats { seconds: Default::default(), ..o.stats.clone() };
            assert_eq!(counts(&one), counts(&many), "{shading:?} {cache:?}: {threads} threads");
        }
        assert!(one.stats.visible_samples > 1000);
    }
}

#[test]
fn the_frame_cache_shades_each_node_once_whatever_the_buckets() {
    // Node colours do not depend on the bucket that asked for them: the frame cache
    // renders the same image with any bucket size, and shades fewer nodes than a
    // cache per bucket (neighbours share vertex nodes; buckets share triangles).
    // (At a fixed level: with a shading rate a triangle few samples of a bucket see
    // is shaded coarser there, so the bucket size may change undersampled shading.)
    let (s, mut o) = fur(96, 72);
    o.shading_rate = None;
    o.bucket_size = 8;
    let small = run(&s, &o);
    o.bucket_size = 32;
    let large = run(&s, &o);
    assert!(small.film.rgba == large.film.rgba);
    assert_eq!(small.stats.shading_samples, large.stats.shading_samples);
    o.cache = CacheScope::Bucket;
    let bucket = run(&s, &o);
    assert!(
        4 * large.stats.shading_samples < 3 * bucket.stats.shading_samples,
        "frame {} vs bucket {}",
        large.stats.shading_samples,
        bucket.stats.shading_samples
    );
    assert!(psnr(&large, &bucket) > 45.0, "{:.1} dB", psnr(&large, &bucket));
}

#[test]
fn a_wide_filter_leaves_no_seams_between_buckets() {
    // Regular shading does not depend on the cache scope, so bucket size must not
    // change a single pixel, even with a filter reaching into neighbouring buckets.
    let (s, mut o) = fur(96, 72);
    o.shading = ShadingMode::Regular;
    for kind in [FilterKind::Gaussian, FilterKind::BlackmanHarris] {
        o.filter = Filter::new(kind, 2.0).expect("valid filter");
        o.bucket_size = 8;
        let small = run(&s, &o);
        o.bucket_size = 64;
        let large = run(&s, &o);
        let differing = small.film.rgba.iter().zip(&large.film.rgba).filter(|(a, b)| a != b).count();
        assert_eq!(differing, 0, "{kind:?}: {differing} pixels differ between bucket 8 and 64");
        assert_eq!(small.stats.visible_samples, large.stats.visible_samples);
    }
}

#[test]
fn undersampled_visibility_does_not_depend_on_bucket_size() {
    let (s, mut o) = fur(64, 48);
    o.cache = CacheScope::Bucket;
    o.bucket_size = 8;
    let small = run(&s, &o);
    o.bucket_size = 32;
    let large = run(&s, &o);
    assert_eq!(small.stats.visible_samples, large.stats.visible_samples);
    assert!(small.film.depth == large.film.depth);
    let alpha = |o: &streak_render::Output| o.film.rgba.iter().map(|p| p[3]).collect::<Vec<_>>();
    assert!(alpha(&small) == alpha(&large));
    // More buckets: every triangle is shaded once per bucket it is visible in.
    assert!(small.stats.shading_samples > large.stats.shading_samples);
}

#[test]
fn the_seed_changes_the_samples() {
    let (s, mut o) = fur(48, 36);
    let a = run(&s, &o);
    o.seed = 1;
    let b = run(&s, &o);
    assert!(a.film.rgba != b.film.rgba);
    o.seed = 0;
    let c = run(&s, &o);
    assert!(a.film.rgba == c.film.rgba);
}

#[test]
fn tiles_are_exactly_the_whole_frame_cut_into_bands() {
    // Each bucket samples its own pixels and the filter's margin, so a part of the
    // frame holds bit for bit what the whole frame holds there, in every layer, at
    // every shading mode and with a wide filter whose margin crosses the seams.
    let (s, mut o) = fur(96, 72);
    o.bucket_size = 16;
    o.filter = Filter::new(FilterKind::Gaussian, 2.0).expect("a filter");
    for shading in [ShadingMode::Regular, ShadingMode::Undersampled] {
        o.shading = shading;
        o.part = None;
        let whole = run(&s, &o).film;
        for count in [2, 3, 5] {
            let mut covered = 0;
            for index in 0..count {
                o.part = Some(streak_render::Part { index, count });
                let tile = run(&s, &o).film;
                assert_eq!(tile.display, [96, 72]);
                assert_eq!((tile.origin[0], tile.width), (0, 96), "a band spans the width");
                assert_eq!(tile.origin[1] % 16, 0, "a band starts on a bucket row");
                let rows = tile.origin[1] as usize..(tile.origin[1] + tile.height) as usize;
                let span = rows.start * 96..rows.end * 96;
                assert!(tile.rgba == whole.rgba[span.clone()], "{shading:?} tile {index}/{count}: colour");
                assert!(tile.depth == whole.depth[span.clone()], "{shading:?} tile {index}/{count}: depth");
                assert!(tile.sample_tests == whole.sample_tests[span.clone()]);
                assert!(tile.shading == whole.shading[span]);
                covered += tile.height;
            }
            assert_eq!(covered, 72, "{count} tiles cover the frame once");
        }
    }
    o.part = Some(streak_render::Part { index: 0, count: 6 });
    let err = streak_render::render(&s, &o, &|_, _| {}).expect_err("5 bucket rows cannot make 6 tiles");
    assert!(err.to_string().contains("at most 5 tiles"), "{err}");
}
