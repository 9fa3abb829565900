//! Rendering one bucket: instantiate, rasterize, shade, filter.

use crate::prepare::key_time;
use crate::prepare::{MeshFrame, Prepared, Triangle};
use crate::shadow::{Moment, RayCounter, ShadowQuery};
use crate::{CacheScope, RenderOptions, ShadingMode};
use glam::{Mat3, Vec3, Vec4};
use rayon::prelude::*;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;
use streak_cache::{FrameCache, NodeKey, POSITION_SCALE, ShadingCache};
use streak_raster::{Film, LinearVertex, Moving, MovingTriangle, Rect, SampleSet, Tile, TriangleSetup, Visibility};
use streak_shade::{LightSampler, ShadingPoint, Unoccluded, shade_sampled};
use streak_subdiv::Level;

/// Counts from one bucket.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BucketStats {
    pub triangles: u64,
    pub tally: Tally,
    pub sample_tests: u64,
    pub visible_samples: u64,
    pub shading_samples: u64,
    pub shadow_rays: u64,
    pub cache_bytes: usize,
    /// Seconds of this bucket's thread per phase.
    pub seconds: crate::stats::PhaseSeconds,
}

/// Per-thread buffers, reused from bucket to bucket.
struct Scratch {
    samples: SampleSet,
    visibility: Visibility,
    tests: Vec<u32>,
    colors: Vec<Vec4>,
    shading_per_pixel: Vec<u32>,
    tile: Tile,
    cache: ShadingCache<Vec3>,
    /// Per shading moment, the frame-cache nodes this bucket has looked up lazily.
    memo: Vec<streak_cache::NodeMap<Vec3>>,
    /// Per shading moment, the frame-cache nodes this bucket has gathered for whole
    /// triangles.
    gathered: Vec<streak_cache::NodeMap<Vec3>>,
    /// Pixels in which each local triangle is visible (with a shading rate), and the
    /// last pixel counted for it.
    visible_per_triangle: Vec<u32>,
    last_pixel: Vec<u32>,
    /// The visible samples in the order they are shaded, with their sort keys.
    order: Vec<(u64, u32)>,
}

/// What the frame-wide cache did, when there was one.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct FrameCacheStats {
    pub nodes_shaded: u64,
    pub bytes: usize,
}

pub(crate) fn render_buckets(
    prepared: &Prepared<'_>,
    options: &RenderOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> (Film, Vec<BucketStats>, Option<FrameCacheStats>) {
    let image = prepared.grid.image();
    let window = options.part.and_then(|p| p.rect(options.width, options.height, options.bucket_size)).unwrap_or(image);
    let film = Mutex::new(Film::window([options.width, options.height], window));
    // One frame cache per shading moment.
    let frame_caches = (options.shading == ShadingMode::Undersampled && options.cache == CacheScope::Frame)
        .then(|| prepared.shade_times.iter().map(|_| FrameCache::<Vec3>::new()).collect::<Vec<_>>());
    let moments = prepared.shade_times.len();
    // The buckets of the window (all of them without a part): a part is whole bucket
    // rows, so each bucket is either in it or not.
    let grid = &prepared.grid;
    let mut buckets: Vec<usize> =
        (0..grid.len()).filter(|&i| window.contains(grid.bucket(i).rect.x0, grid.bucket(i).rect.y0)).collect();
    // The busiest first (by binned triangles), handed out one at a time: the last to
    // finish are light ones, so no thread idles long at the end. The image does not
    // depend on the order.
    buckets.sort_by_key(|&i| std::cmp::Reverse(prepared.bins[i].len()));
    let total = buckets.len();
    let done = AtomicUsize::new(0);
    let stats: Vec<BucketStats> = buckets
        .into_par_iter()
        .with_max_len(1)
        .map_init(
            || Scratch {
                samples: SampleSet::default(),
                visibility: Visibility::default(),
                tests: Vec::new(),
                colors: Vec::new(),
                shading_per_pixel: Vec::new(),
                tile: Tile::default(),
                cache: ShadingCache::new(options.level),
                memo: vec![streak_cache::NodeMap::default(); moments],
                gathered: vec![streak_cache::NodeMap::default(); moments],
                visible_per_triangle: Vec::new(),
                last_pixel: Vec::new(),
                order: Vec::new(),
            },
            |scratch, index| {
                let stats = render_bucket(prepared, options, frame_caches.as_deref(), index, scratch);
                // A poisoned lock means another bucket panicked; its pixels are lost
                // either way, so keep writing ours.
                film.lock().unwrap_or_else(std::sync::PoisonError::into_inner).write_tile(&scratch.tile);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                stats
            },
        )
        .collect();
    let frame = frame_caches.map(|caches| FrameCacheStats {
        nodes_shaded: caches.iter().map(FrameCache::nodes_shaded).sum(),
        bytes: caches.iter().map(FrameCache::bytes).sum(),
    });
    (film.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner), stats, frame)
}

fn render_bucket(
    prepared: &Prepared<'_>,
    options: &RenderOptions,
    frame_caches: Option<&[FrameCache<Vec3>]>,
    index: usize,
    s: &mut Scratch,
) -> BucketStats {
    let bucket = prepared.grid.bucket(index);
    let own = bucket.rect;
    let region = own.padded(options.filter.margin(), prepared.grid.image());
    let slices = prepared.slices();
    s.samples.generate(region, options.spp, slices, options.seed);
    s.visibility.reset(s.samples.len());
    s.tests.clear();
    s.tests.resize(region.area(), 0);
    let candidates = &prepared.bins[index];
    let mut stats = BucketStats { triangles: candidates.len() as u64, ..BucketStats::default() };

    // Geometry: every candidate over every slice, each sample testing it at its own time.
    let clock = Instant::now();
    let (samples, visibility, tests) = (&s.samples, &mut s.visibility, &mut s.tests);
    let slices = &prepared.bin_slices[index];
    let tally = for_each_instance(prepared, candidates, slices, region, |local, step| {
        match step {
            Step::Occluded { lo, hi, slices } => {
                let near = lo.z * (1.0 - 1e-5);
                return samples.occluded_during(visibility, [lo.x, lo.y], [hi.x, hi.y], near, slices[0]..slices[1]);
            }
            Step::Raster(instance) => {
                stats.sample_tests += rasterize(prepared, candidates, samples, local, instance, visibility, tests);
            }
        }
        false
    });
    stats.tally = tally;
    stats.seconds.geometry = clock.elapsed().as_secs_f64();

    // Shading: only visible samples (deferred).
    let clock = Instant::now();
    s.colors.clear();
    s.colors.resize(s.samples.len(), Vec4::ZERO);
    s.shading_per_pixel.clear();
    s.shading_per_pixel.resize(region.area(), 0);
    // The bucket cache's slots: local triangle `t` at moment `m` is `t * moments + m`.
    let moments = prepared.shade_times.len();
    s.cache.begin_bucket(candidates.len() * moments);
    s.memo.iter_mut().for_each(streak_cache::NodeMap::clear);
    s.gathered.iter_mut().for_each(streak_cache::NodeMap::clear);
    // With a shading rate, the visible samples of each triangle in this bucket: a
    // triangle seen by few of them (a body between hairs) is shaded no finer than
    // they need, so undersampling never shades more nodes than regular shading would.
    s.visible_per_triangle.clear();
    if options.shading == ShadingMode::Undersampled && options.shading_rate.is_some() {
        // Pixels, not samples: a 1-pixel rate wants about a node per pixel seen.
        s.visible_per_triangle.resize(candidates.len(), 0);
        s.last_pixel.clear();
        s.last_pixel.resize(candidates.len(), u32::MAX);
        for p in 0..region.area() {
            for i in s.samples.pixel_samples(p) {
                let t = s.visibility.triangle[i] as usize;
                if let (Some(c), Some(last)) = (s.visible_per_triangle.get_mut(t), s.last_pixel.get_mut(t))
                    && *last != p as u32
                {
                    *last = p as u32;
                    *c += 1;
                }
            }
        }
    }
    let nodes_before = s.cache.nodes_shaded();
    let mut node_count = options.level.node_count() as u32;
    let rays = RayCounter::default();
    let mut regular_corners: Option<((u32, usize), Corners, Corners)> = None;
    // The visible samples in shading order: by world segment (regular) or by shade
    // moment (undersampled), so that consecutive shadow rays read the motion tree's
    // boxes at the same two keys or go through the same moment's tree; then by
    // triangle, in the shadow trees' leaf order, so that consecutive rays leave
    // from neighbouring points and cross mostly the same nodes, still in cache (in
    // `perf`, the first load of a node's planes or a leaf's packets is two thirds
    // of a regular frame's ray samples); then pixel by pixel. (Leaf order against
    // scene order, on rays written out from a regular render of `fur_ball_20k`:
    // 1.21-1.28 M rays/s against 1.16-1.19, and 9% fewer first-level cache misses
    // in `cachegrind`. On
    // `fur_ball_20k`, triangle before pixel: regular rays 1.78-1.97 thread-s
    // against 1.96-2.18, undersampled 0.30-0.32 against 0.34-0.36, four alternating
    // runs, identical images. Undersampled at 4 moments on `fur_ball_lit`, moment
    // before pixel: rays 2.74-2.83 thread-s against 3.01-3.06.) Keys are computed
    // once per sample and the sample index breaks ties: the order of a stable sort.
    let mut order = std::mem::take(&mut s.order);
    order.clear();
    order.extend((0..s.samples.len() as u32).filter(|&i| s.visibility.is_hit(i as usize)).map(|i| {
        let time = s.samples.time(i as usize);
        let group = match options.shading {
            ShadingMode::Regular => prepared.world_segment(time),
            ShadingMode::Undersampled => prepared.shade_moment_at(time).0,
        };
        let local = s.visibility.triangle[i as usize];
        let ranked = |bvh: &crate::shadow::ShadowBvh| bvh.rank.get(*candidates.get(local as usize)? as usize).copied();
        let place = prepared.shadows.as_ref().and_then(ranked).unwrap_or(local);
        ((group as u64) << 32 | u64::from(place), i)
    }));
    order.sort_unstable();
    let spp = s.samples.spp() as usize;
    for &(_, i) in &order {
        let (i, p) = (i as usize, i as usize / spp);
        let local = s.visibility.triangle[i];
        let global = candidates[local as usize];
        let tri = prepared.triangles[global as usize];
        let bary = s.visibility.barycentrics[i];
        let color = match options.shading {
            ShadingMode::Regular => {
                // At the sample's own time: the triangle between the world keys around it.
                let u = s.samples.time(i);
                let (a, b, f) = prepared.world_frames_at(tri.mesh as usize, u);
                // The corners at both keys, kept from the last sample when it saw
                // the same triangle in the same segment (most samples of a pixel
                // do: they are in time order).
                let key = (global, std::ptr::from_ref(a) as usize);
                if regular_corners.as_ref().is_some_and(|(k, _, _)| *k != key) {
                    regular_corners = None;
                }
                let (_, ca, cb) =
                    regular_corners.get_or_insert_with(|| (key, corners(a, tri.vertices), corners(b, tri.vertices)));
                let c = ca.lerp(cb, f);
                let eye = a.eye.lerp(b.eye, f);
                s.shading_per_pixel[p] = s.shading_per_pixel[p].saturating_add(1);
                stats.shading_samples += 1;
                let nodes = [bary];
                let mut out = [Vec3::ZERO];
                // Light samples hashed from the pixel and the sample, like its time.
                let w = region.width() as usize;
                let pixel = [(region.x0 + (p % w) as i32) as u32, (region.y0 + (p / w) as i32) as u32];
                let sample = (i - s.samples.pixel_samples(p).start) as u32;
                let key = |_: usize| (pixel, sample);
                shade_points(prepared, &c, eye, Moment::Time(u), Some(global), tri, &nodes, &mut out, &rays, &key);
                out[0]
            }
            ShadingMode::Undersampled => {
                let level = prepared.levels.get(global as usize).copied().unwrap_or(options.level);
                let mut k = prepared.fine_levels.get(global as usize).copied().unwrap_or(level.get());
                if let Some(&seen) = s.visible_per_triangle.get(local as usize) {
                    // The share of the triangle's nodes that fall in this bucket.
                    let area = prepared.areas.get(global as usize).copied().unwrap_or(f32::INFINITY);
                    let share = (region.area() as f32 / area).min(1.0);
                    k = coarsest_for(k, seen, share);
                }
                let level = Level::new(k.min(streak_subdiv::MAX_LEVEL)).unwrap_or(level);
                // The colour at the sample's barycentrics of the triangle shaded at
                // moment `m`.
                let mut at_moment = |m: usize| -> Vec3 {
                    if let Some(cache) = frame_caches.map(|c| &c[m]).filter(|_| k >= LAZY_LEVEL) {
                        // Fine levels: only the nodes of the subtriangle this sample is in.
                        let n = 1u32 << (k - 1);
                        let (nodes, weights) = locate(n, bary);
                        let mut color = Vec3::ZERO;
                        for ((i, j), w) in nodes.into_iter().zip(weights) {
                            let (key, spec) = node_at(prepared, n, global, tri, i, j);
                            let c = *s.memo[m].entry(key.get()).or_insert_with(|| {
                                s.shading_per_pixel[p] = s.shading_per_pixel[p].saturating_add(1);
                                cache.get_or_shade(key, || shade_node(prepared, key, spec, global, tri, m, &rays))
                            });
                            color += c * w;
                        }
                        return color;
                    }
                    let mut shaded = false;
                    // (Past `u32` slots, out of range: counted, never shaded.)
                    let slot = local.saturating_mul(moments as u32).saturating_add(m as u32);
                    let color = s.cache.lookup_at(slot, level, bary, |nodes, out| {
                        shaded = true;
                        node_count = level.node_count() as u32;
                        match frame_caches {
                            Some(caches) => {
                                gather_nodes(
                                    prepared,
                                    &caches[m],
                                    &mut s.gathered[m],
                                    level,
                                    global,
                                    tri,
                                    m,
                                    out,
                                    &rays,
                                );
                            }
                            None => {
                                let frame = &prepared.shade_frames[m][tri.mesh as usize];
                                let c = corners(frame, tri.vertices);
                                // Per-bucket nodes: hashed from the triangle, the moment
                                // and the node.
                                let salt = NODE_KEY_SALT | (m as u32) << 24;
                                let key = |index: usize| ([global, salt], index as u32);
                                shade_points(
                                    prepared,
                                    &c,
                                    frame.eye,
                                    Moment::Shade(m),
                                    Some(global),
                                    tri,
                                    nodes,
                                    out,
                                    &rays,
                                    &key,
                                );
                            }
                        }
                    });
                    if shaded {
                        s.shading_per_pixel[p] = s.shading_per_pixel[p].saturating_add(node_count);
                    }
                    color
                };
                // The moment at or before the sample's time, and the next one's
                // weight (none with a single moment).
                let (m, w) = prepared.shade_moment_at(s.samples.time(i));
                let color = at_moment(m);
                if w > 0.0 { color.lerp(at_moment(m + 1), w) } else { color }
            }
        };
        s.colors[i] = color.extend(1.0);
    }
    s.order = order;
    stats.shadow_rays = rays.count.get();
    stats.seconds.rays = rays.seconds();
    stats.seconds.shading = clock.elapsed().as_secs_f64();
    if options.shading == ShadingMode::Undersampled && frame_caches.is_none() {
        stats.shading_samples = s.cache.nodes_shaded() - nodes_before;
        stats.cache_bytes = s.cache.bytes();
    }

    // Filtering and the tile's diagnostic layers (own pixels only).
    let clock = Instant::now();
    s.tile.reset(own);
    s.samples.reconstruct(&s.colors, &options.filter, &mut s.tile);
    for py in own.y0..own.y1 {
        for px in own.x0..own.x1 {
            let p = s.samples.pixel_index(px, py);
            let t = s.tile.index(px, py);
            let mut depth = f32::INFINITY;
            for i in s.samples.pixel_samples(p) {
                if s.visibility.is_hit(i) {
                    stats.visible_samples += 1;
                    depth = depth.min(s.visibility.depth[i]);
                }
            }
            s.tile.depth[t] = depth;
            s.tile.sample_tests[t] = s.tests[p] as f32;
            s.tile.shading[t] = s.shading_per_pixel[p] as f32;
        }
    }
    debug_assert!(own_inside(own, region));
    stats.seconds.filter = clock.elapsed().as_secs_f64();
    stats
}

/// Rasterizes `instance` of candidate `local` (of `candidates`) into `visibility`,
/// each triangle with its coverage test (cutouts and textured opacity: a test per
/// hit, none for most meshes). Returns the sample tests made.
fn rasterize(
    prepared: &Prepared<'_>,
    candidates: &[u32],
    samples: &SampleSet,
    local: u32,
    instance: &Instance<'_>,
    visibility: &mut Visibility,
    tests: &mut [u32],
) -> u64 {
    fn test<'c>(c: &'c crate::coverage::TriangleCoverage<'_>) -> impl Fn(Vec3, f32) -> bool + 'c {
        move |b, cutoff| c.covers(b, cutoff)
    }
    let coverage = |l: u32| candidates.get(l as usize).and_then(|&t| prepared.triangle_coverage(t));
    let second = match instance {
        Instance::Pair(_, second) => coverage(*second),
        _ => None,
    };
    let first = coverage(local);
    let (a, b) = (first.as_ref().map(test), second.as_ref().map(test));
    let (a, b) =
        (a.as_ref().map(|f| f as &dyn Fn(Vec3, f32) -> bool), b.as_ref().map(|f| f as &dyn Fn(Vec3, f32) -> bool));
    match instance {
        Instance::Still(setup) => samples.rasterize_mapped_where(setup, None, local, None, a, visibility, tests),
        Instance::Moving(m) => samples.rasterize_moving_where(m, local, a, visibility, tests),
        Instance::Pair([m, n], second) => {
            let group = [
                Moving { moving: m, triangle: local, coverage: a },
                Moving { moving: n, triangle: *second, coverage: b },
            ];
            samples.rasterize_moving_group(&group, visibility, tests)
        }
        Instance::Piece(k, setup, map) => {
            samples.rasterize_mapped_where(setup, Some(*k), local, Some(*map), a, visibility, tests)
        }
    }
}

/// One instance of a triangle handed to the rasterizer (moving ones by reference:
/// they are large, and built just before).
#[derive(Debug, Clone, Copy)]
pub(crate) enum Instance<'a> {
    /// A triangle that does not move during the shutter: one setup tested against
    /// the samples of every slice.
    Still(TriangleSetup),
    /// A triangle whose corners move linearly over a run of slices, tested against
    /// the samples of that time interval at each sample's own time.
    Moving(&'a MovingTriangle),
    /// Two triangles sharing an edge (the two of a ribbon piece) over the same run,
    /// rasterized together; the second is the candidate with the given local index.
    Pair([&'a MovingTriangle; 2], u32),
    /// A piece of a triangle clipped to the camera's depth range, as it is at the
    /// start of slice `k`, with the map of its barycentrics to the whole triangle's.
    Piece(u32, TriangleSetup, Mat3),
}

/// A key whose unsigned order is [`f32::total_cmp`]'s: negative values with every
/// bit flipped, the others with the sign bit set.
fn total_order(z: f32) -> u32 {
    let bits = z.to_bits();
    if bits >> 31 == 1 { !bits } else { bits | 0x8000_0000 }
}

/// What [`for_each_instance`] asks of its caller.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Step<'a> {
    /// Whether everything the raster box `lo..hi` (depth `lo.z` nearest) could reach
    /// during the time slices `slices` (first, end) is already covered nearer: then
    /// the instance is skipped.
    Occluded { lo: Vec3, hi: Vec3, slices: [u32; 2] },
    /// Rasterize this instance.
    Raster(&'a Instance<'a>),
}

/// Every slice, for runs not limited by the binning.
const ALL_SLICES: [u16; 2] = [0, u16::MAX];

/// A linear piece of a vertex's raster path: `(first key, last key, motion)`, as
/// [`Prepared::vertex_pieces`] gives them.
type Piece = (u32, u32, Option<LinearVertex>);

/// Builds every candidate triangle over the shutter: one instance per run of slices
/// in which its three corners move linearly (one for a triangle that does not move)
/// and that reaches its `slices` (first and last, per candidate; the binning's),
/// clipped to the camera's depth range where it leaves it; culls the instances whose
/// bounds miss `region` or that are degenerate, and hands the rest to `raster(local
/// index, instance)`. Two consecutive candidates of one mesh that share an edge (the
/// two triangles of a ribbon piece or of a triangulated quad) are handed over as one
/// [`Instance::Pair`] over each run both have: the rasterizer then visits their
/// pixels once. Returns the [`Tally`] of triangle instances.
pub(crate) fn for_each_instance(
    prepared: &Prepared<'_>,
    candidates: &[u32],
    slices: &[[u16; 2]],
    region: Rect,
    raster: impl FnMut(u32, Step<'_>) -> bool,
) -> Tally {
    let mut builder = Builder {
        prepared,
        region,
        ortho: prepared.projection.is_orthographic(),
        keys: prepared.keys(),
        tally: Tally::default(),
        raster,
    };
    let triangle = |local: usize| prepared.triangles[candidates[local] as usize];
    let moves = |tri: Triangle| {
        let base = prepared.vertex_offset(tri.mesh as usize) as usize;
        !tri.vertices.iter().all(|&v| prepared.is_still(base + v as usize))
    };
    // The second of a pair: the next candidate, the next triangle of the same mesh,
    // sharing exactly two corners, both triangles moving.
    let pairs_with_next = |local: usize| {
        let Some(&next) = candidates.get(local + 1) else { return false };
        let (a, b) = (triangle(local), triangle(local + 1));
        next == candidates[local] + 1
            && a.mesh == b.mesh
            && b.vertices.iter().filter(|v| a.vertices.contains(v)).count() == 2
            && moves(a)
            && moves(b)
    };
    // Nearest first (by a corner's depth at the shutter's start), so that early depth
    // rejection skips most of what lies behind; the order only changes which of two
    // hits at exactly equal depth a sample keeps.
    const DEPTH_BANDS: f32 = 32.0;
    let mut order: Vec<(f32, u32, bool)> = Vec::with_capacity(candidates.len());
    let mut local = 0;
    while local < candidates.len() {
        let tri = triangle(local);
        let z = prepared.position(tri.mesh as usize, tri.vertices[0], 0).map_or(f32::INFINITY, |p| p.z);
        let paired = pairs_with_next(local);
        order.push((z, local as u32, paired));
        local += if paired { 2 } else { 1 };
    }
    // By depth band (a 32nd of the candidates' depth range), then in candidate
    // order, which is the order of the vertices' knots in memory: 2-4% less
    // geometry time on `fur_ball_20k` than sorting by depth alone, and the same
    // images there (ties at exactly equal depth are rare).
    let (near, far) = order
        .iter()
        .map(|o| o.0)
        .filter(|z| z.is_finite())
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(n, f), z| (n.min(z), f.max(z)));
    if far > near {
        let scale = DEPTH_BANDS / (far - near);
        for o in order.iter_mut().filter(|o| o.0.is_finite()) {
            o.0 = ((o.0 - near) * scale).floor();
        }
    }
    // One integer key per candidate, the band's [`total_order`] and then the
    // candidate, sorted unstably: the keys are distinct, so this is the order of a
    // stable sort by band and candidate (which `callgrind` counted as 2.3% of a
    // regular frame's instructions; this is 1% fewer in the bucket loop). The keys
    // are made once, beside the candidates: `order` sorted in place by a key made
    // per comparison took 5,684 M instructions in that loop against 5,652 M.
    let mut keyed: Vec<(u64, bool)> =
        order.iter().map(|&(z, local, paired)| (u64::from(total_order(z)) << 32 | u64::from(local), paired)).collect();
    keyed.sort_unstable_by_key(|k| k.0);
    let mut pieces: [Vec<Piece>; 3] = Default::default();
    // A pair's pieces, and its runs as positions in them (not copies: copying pieces
    // about showed in `perf` as stores waiting on stores).
    let mut pair_pieces: [[Vec<Piece>; 3]; 2] = Default::default();
    let mut runs_of: [Vec<(u32, u32, [usize; 3])>; 2] = Default::default();
    for (key, paired) in keyed {
        // The low word is the candidate.
        let local = key as u32;
        let tri = triangle(local as usize);
        if !paired {
            if !moves(tri) {
                builder.still(local, tri);
                continue;
            }
            let span = slices.get(local as usize).copied().unwrap_or(ALL_SLICES);
            builder.pieces(tri, span, &mut pieces);
            builder.runs(&pieces, span, |b, start, end, at| b.run(local, tri, pick(&pieces, at), start, end));
            continue;
        }
        // Each triangle over its own runs (the runs decide the setup's rounding, so a
        // triangle's hits do not depend on whether it is paired, hence on the
        // bucket), the two together over the runs they share.
        let second = triangle(local as usize + 1);
        let Some(fourth) = second.vertices.iter().position(|v| !tri.vertices.contains(v)) else { continue };
        let spans = [local, local + 1].map(|l| slices.get(l as usize).copied().unwrap_or(ALL_SLICES));
        builder.pieces(tri, spans[0], &mut pair_pieces[0]);
        // The second's two shared corners have the first's pieces when the spans agree.
        let [first_pieces, second_pieces] = &mut pair_pieces;
        for (out, v) in second_pieces.iter_mut().zip(second.vertices) {
            match tri.vertices.iter().position(|&u| u == v).filter(|_| spans[0] == spans[1]) {
                Some(j) => out.clone_from(&first_pieces[j]),
                None => prepared.vertex_pieces(second.mesh as usize, v, spans[1], out),
            }
        }
        for ((runs, pieces), span) in runs_of.iter_mut().zip(&pair_pieces).zip(spans) {
            runs.clear();
            builder.runs(pieces, span, |_, start, end, at| runs.push((start, end, at)));
        }
        let (mut i, mut j) = (0, 0);
        let [first, other] = &runs_of;
        let [pa, pb] = &pair_pieces;
        while i < first.len() || j < other.len() {
            match (first.get(i), other.get(j)) {
                (Some(&(s0, e0, c0)), Some(&(s1, e1, c1))) if (s0, e0) == (s1, e1) => {
                    builder.pair_run([(local, tri, pick(pa, c0)), (local + 1, second, pick(pb, c1))], fourth, s0, e0);
                    (i, j) = (i + 1, j + 1);
                }
                // Otherwise the run that starts first (the first triangle's on a tie).
                (Some(&(s0, e0, c0)), next) if next.is_none_or(|n| n.0 >= s0) => {
                    builder.run(local, tri, pick(pa, c0), s0, e0);
                    i += 1;
                }
                (_, Some(&(s1, e1, c1))) => {
                    builder.run(local + 1, second, pick(pb, c1), s1, e1);
                    j += 1;
                }
                _ => break,
            }
        }
    }
    builder.tally
}

/// The pieces at positions `at` of each corner's `pieces`.
#[inline]
fn pick(pieces: &[Vec<Piece>; 3], at: [usize; 3]) -> [&Piece; 3] {
    [&pieces[0][at[0]], &pieces[1][at[1]], &pieces[2][at[2]]]
}

/// The instancing of one bucket's candidates ([`for_each_instance`]).
struct Builder<'p, F> {
    prepared: &'p Prepared<'p>,
    region: Rect,
    /// Orthographic views interpolate depth and barycentrics affinely.
    ortho: bool,
    keys: u32,
    tally: Tally,
    raster: F,
}

/// What [`for_each_instance`] made of a bucket's candidates, in triangle instances
/// (a pair counts two).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct Tally {
    /// Handed to the rasterizer.
    pub instances: u64,
    /// Skipped before being built: their run's box misses the bucket...
    pub outside: u64,
    /// ...or everything it reaches is already covered nearer.
    pub hidden: u64,
    /// Built, then dropped: degenerate (no area, or edges the setup refuses).
    pub degenerate: u64,
}

impl Tally {
    /// Every instance not handed to the rasterizer.
    pub fn culled(&self) -> u64 {
        self.outside + self.hidden + self.degenerate
    }
}

impl<F: FnMut(u32, Step<'_>) -> bool> Builder<'_, F> {
    fn misses(&self, lo: Vec3, hi: Vec3) -> bool {
        crate::prepare::misses(self.region, lo.truncate(), hi.truncate())
    }

    /// Whether the box `lo..hi` misses the region, counting `n` instances outside
    /// when it does.
    fn missed(&mut self, lo: Vec3, hi: Vec3, n: u64) -> bool {
        let missed = self.misses(lo, hi);
        if missed {
            self.tally.outside += n;
        }
        missed
    }

    fn setup(&self, c: [Vec3; 3], opacity: Option<[f32; 3]>) -> Option<TriangleSetup> {
        TriangleSetup::new(c).map(|s| (if self.ortho { s.orthographic() } else { s }).with_opacity(opacity))
    }

    fn moving(&self, tri: Triangle, c: [LinearVertex; 3], t0: f32, t1: f32) -> Option<MovingTriangle> {
        MovingTriangle::viewed(c, t0, t1, self.ortho, corner_opacity(self.prepared, tri))
    }

    /// The shutter interval of the run from key `start` to key `end` (the last one
    /// closed at the shutter's end).
    fn interval(&self, start: u32, end: u32) -> (f32, f32) {
        let t1 = if end + 1 >= self.keys { 1.0 } else { key_time(end, self.keys) };
        (key_time(start, self.keys), t1)
    }

    /// Whether the box `lo..hi` is culled: outside the region, or behind what the
    /// bucket already sees there (snapping moves corners by at most half a
    /// fixed-point step: a hundredth of a pixel covers it).
    /// Counts `n` instances culled when it is.
    fn culls(&mut self, local: u32, lo: Vec3, hi: Vec3, (start, end): (u32, u32), n: u64) -> bool {
        if self.missed(lo, hi, n) {
            return true;
        }
        let pad = Vec3::new(0.01, 0.01, 0.0);
        // One slice more either side: a sample's slice is its time times the slice
        // count, rounded, which may put a sample of this run's interval in the slice
        // beside it.
        let slices = [start.saturating_sub(1), end + 1];
        let hidden = (self.raster)(local, Step::Occluded { lo: lo - pad, hi: hi + pad, slices });
        if hidden {
            self.tally.hidden += n;
        }
        hidden
    }

    /// A triangle that does not move: one instance for the shutter.
    fn still(&mut self, local: u32, tri: Triangle) {
        let mesh = tri.mesh as usize;
        let corners = tri.vertices.map(|v| self.prepared.position(mesh, v, 0));
        let [Some(a), Some(b), Some(c)] = corners else {
            // Partly outside the depth range: clipped per slice, as a moving one.
            let mut pieces = Default::default();
            self.pieces(tri, ALL_SLICES, &mut pieces);
            self.runs(&pieces, ALL_SLICES, |b, start, end, at| b.run(local, tri, pick(&pieces, at), start, end));
            return;
        };
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        if self.missed(lo, hi, 1) {
            return;
        }
        match self.setup([a, b, c], corner_opacity(self.prepared, tri)) {
            Some(setup) => {
                self.tally.instances += 1;
                (self.raster)(local, Step::Raster(&Instance::Still(setup)));
            }
            None => self.tally.degenerate += 1,
        }
    }

    /// Calls `run(self, start key, end key, at)` for each run of keys in which every
    /// one of `pieces` (a corner's) stays on one linear piece (`pieces[i][at[i]]`)
    /// and that reaches a slice of `span` (first and last). Runs go to `run` as they
    /// are found: collecting a triangle's runs first cost 6-12% more geometry time on
    /// `fur_ball_20k`.
    fn runs(&mut self, pieces: &[Vec<Piece>; 3], span: [u16; 2], mut run: impl FnMut(&mut Self, u32, u32, [usize; 3])) {
        let mut cursor = [0usize; 3];
        let (first, last) = (u32::from(span[0]), u32::from(span[1]));
        // The run through slice `first` starts where the last of the corners' pieces
        // through it does.
        let mut start = pieces.iter().filter_map(|p| p.first()).map(|p| p.0).max().unwrap_or(0);
        while start <= last && start + 1 < self.keys.max(2) {
            // Each corner's current piece ends at key...
            let mut ends = [0u32; 3];
            for ((e, p), &c) in ends.iter_mut().zip(pieces).zip(&cursor) {
                let Some(piece) = p.get(c) else { return };
                *e = piece.1;
            }
            let end = ends.iter().copied().min().unwrap_or(start + 1).max(start + 1);
            if end > first {
                run(self, start, end, cursor);
            }
            for (c, &e) in cursor.iter_mut().zip(&ends) {
                if e <= end {
                    *c += 1;
                }
            }
            start = end;
        }
    }

    /// The pieces of `tri`'s corners that reach `span`, into `out`.
    fn pieces(&self, tri: Triangle, span: [u16; 2], out: &mut [Vec<Piece>; 3]) {
        for (out, &v) in out.iter_mut().zip(&tri.vertices) {
            self.prepared.vertex_pieces(tri.mesh as usize, v, span, out);
        }
    }

    /// One triangle over the run from key `start` to `end`, its corners on the
    /// pieces `current`.
    fn run(&mut self, local: u32, tri: Triangle, current: [&Piece; 3], start: u32, end: u32) {
        let (t0, t1) = self.interval(start, end);
        match current.map(|p| p.2) {
            [Some(a), Some(b), Some(c)] => {
                let ends = [a.at(t0), b.at(t0), c.at(t0), a.at(t1), b.at(t1), c.at(t1)];
                let (lo, hi) = bounds(&ends);
                if self.culls(local, lo, hi, (start, end), 1) {
                    return;
                }
                let m = self.moving(tri, [a, b, c], t0, t1);
                match &m {
                    Some(m) => {
                        self.tally.instances += 1;
                        (self.raster)(local, Step::Raster(&Instance::Moving(m)));
                    }
                    None => self.tally.degenerate += 1,
                }
            }
            // Partly outside the depth range (exact paths: runs of one slice):
            // rasterize the pieces inside it, as they are at the slice's start.
            _ => {
                let opacity = corner_opacity(self.prepared, tri);
                for k in start..end {
                    self.prepared.clipped_pieces(tri.mesh as usize, tri.vertices, k, |corners, m| {
                        let (lo, hi) = bounds(&corners);
                        if self.missed(lo, hi, 1) {
                            return;
                        }
                        match self.setup(corners, opacity) {
                            Some(setup) => {
                                self.tally.instances += 1;
                                (self.raster)(local, Step::Raster(&Instance::Piece(k, setup, m)));
                            }
                            None => self.tally.degenerate += 1,
                        }
                    });
                }
            }
        }
    }

    /// Two triangles sharing an edge over a run of both, their corners on the pieces
    /// given with them (corner `fourth` of the second is the one the first does not
    /// have): culled together by the box of the four corners, and rasterized
    /// together when both exist; each alone where the other does not (degenerate,
    /// or partly outside the depth range).
    fn pair_run(&mut self, pair: [(u32, Triangle, [&Piece; 3]); 2], fourth: usize, start: u32, end: u32) {
        let (t0, t1) = self.interval(start, end);
        let [(a, ta, first), (b, tb, second)] = pair;
        let ([Some(p), Some(q), Some(r)], [Some(d), Some(e), Some(f)]) = (first.map(|c| c.2), second.map(|c| c.2))
        else {
            self.run(a, ta, first, start, end);
            self.run(b, tb, second, start, end);
            return;
        };
        let ends = [p, q, r, [d, e, f][fourth.min(2)]].map(|v| [v.at(t0), v.at(t1)]);
        let (lo, hi) = bounds(ends.as_flattened());
        if self.culls(a, lo, hi, (start, end), 2) {
            return;
        }
        let one = self.moving(ta, [p, q, r], t0, t1);
        let other = self.moving(tb, [d, e, f], t0, t1);
        // By reference throughout: each move of a triangle is a copy of its 400-odd
        // bytes.
        match (&one, &other) {
            (Some(m), Some(n)) => {
                self.tally.instances += 2;
                (self.raster)(a, Step::Raster(&Instance::Pair([m, n], b)));
            }
            _ => {
                for (m, local) in [(&one, a), (&other, b)] {
                    match m {
                        Some(m) => {
                            self.tally.instances += 1;
                            (self.raster)(local, Step::Raster(&Instance::Moving(m)));
                        }
                        None => self.tally.degenerate += 1,
                    }
                }
            }
        }
    }
}

/// The box of `points`.
fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

/// The opacity at a triangle's corners, when its mesh gives one per vertex
/// (`displayOpacity`, or a primvar a material's opacity reads); `None`: opaque, or
/// decided by a coverage test instead ([`Prepared::triangle_coverage`]).
fn corner_opacity(prepared: &Prepared<'_>, tri: Triangle) -> Option<[f32; 3]> {
    if prepared.coverage.get(tri.mesh as usize).is_some_and(Option::is_some) {
        return None;
    }
    let mesh = &prepared.scene.meshes[tri.mesh as usize];
    let input = mesh.inputs.iter().find(|i| i.input == streak_shade::Input::Opacity)?;
    // Validated: one value per vertex.
    Some(tri.vertices.map(|v| input.values.get(v as usize).map_or(1.0, |o| o.x)))
}

fn own_inside(own: Rect, region: Rect) -> bool {
    own.x0 >= region.x0 && own.y0 >= region.y0 && own.x1 <= region.x1 && own.y1 <= region.y1
}

/// A triangle's world-space corners (and optional per-vertex normals and tangents)
/// at one moment.
struct Corners {
    p: [Vec3; 3],
    n: Option<[Vec3; 3]>,
    t: Option<[Vec3; 3]>,
    /// Ribbons: the corners' places across the fibre.
    across: Option<[f32; 3]>,
    /// Normal-mapped meshes: the corners' texture tangents (world space) and
    /// bitangent signs.
    st_tangents: Option<[Vec4; 3]>,
    inputs: Inputs,
}

/// The most material inputs a mesh gives per vertex (one of each kind).
const MAX_INPUTS: usize = 8;

/// A triangle's per-vertex material inputs at its three corners.
#[derive(Debug, Clone, Copy)]
struct Inputs {
    count: usize,
    kinds: [streak_shade::Input; MAX_INPUTS],
    values: [[Vec3; 3]; MAX_INPUTS],
}

impl Inputs {
    fn new(frame: &MeshFrame<'_>, vertices: [u32; 3]) -> Self {
        let mut inputs =
            Self { count: 0, kinds: [streak_shade::Input::Diffuse; MAX_INPUTS], values: [[Vec3::ZERO; 3]; MAX_INPUTS] };
        for input in frame.inputs.iter().take(MAX_INPUTS) {
            inputs.kinds[inputs.count] = input.input;
            // Validated: one value per vertex.
            inputs.values[inputs.count] = vertices.map(|v| input.values.get(v as usize).copied().unwrap_or(Vec3::ZERO));
            inputs.count += 1;
        }
        inputs
    }

    /// The material at barycentrics `b`, or `None` when nothing varies: the
    /// per-vertex inputs interpolated, then the `textures` looked up at the
    /// interpolated `st` over `footprint` (st units).
    fn material(
        &self,
        base: &streak_shade::Material,
        b: Vec3,
        textures: &[streak_shade::TextureInput],
        footprint: f32,
    ) -> Option<streak_shade::Material> {
        if self.count == 0 {
            return None;
        }
        let mut at = [(streak_shade::Input::Diffuse, Vec3::ZERO); 2 * MAX_INPUTS];
        let mut n = 0;
        let mut st = None;
        for k in 0..self.count {
            let v = self.values[k];
            let value = v[0] * b.x + v[1] * b.y + v[2] * b.z;
            if self.kinds[k] == streak_shade::Input::St {
                st = Some(value.truncate());
                continue;
            }
            at[n] = (self.kinds[k], value);
            n += 1;
        }
        if let Some(st) = st {
            // Textures apply after the primvars they override.
            for t in textures.iter().take(at.len() - n) {
                at[n] = (t.input, t.value(st, footprint));
                n += 1;
            }
        }
        Some(base.varied(&at[..n]))
    }

    /// The texture coordinates at the corners, when the mesh has them.
    fn st(&self) -> Option<[glam::Vec2; 3]> {
        (0..self.count).find(|&k| self.kinds[k] == streak_shade::Input::St).map(|k| self.values[k].map(Vec3::truncate))
    }
}

impl Corners {
    /// Vertex by vertex, `self` towards `other` by `f`.
    fn lerp(&self, other: &Self, f: f32) -> Self {
        let mix = |a: &[Vec3; 3], b: &[Vec3; 3]| [a[0].lerp(b[0], f), a[1].lerp(b[1], f), a[2].lerp(b[2], f)];
        Self {
            p: mix(&self.p, &other.p),
            n: self.n.as_ref().zip(other.n.as_ref()).map(|(a, b)| mix(a, b)),
            t: self.t.as_ref().zip(other.t.as_ref()).map(|(a, b)| mix(a, b)),
            st_tangents: self
                .st_tangents
                .zip(other.st_tangents)
                .map(|(a, b)| [a[0].lerp(b[0], f), a[1].lerp(b[1], f), a[2].lerp(b[2], f)]),
            across: self.across,
            inputs: self.inputs,
        }
    }
}

fn corners(frame: &MeshFrame<'_>, vertices: [u32; 3]) -> Corners {
    let world = frame.world_from_object;
    let p = vertices.map(|v| world.transform_point3(frame.points.eval(v as usize)));
    let n = frame.normals.as_ref().map(|e| vertices.map(|v| frame.normal_from_object * e.eval(v as usize)));
    let t = frame.tangents.as_ref().map(|e| vertices.map(|v| world.transform_vector3(e.eval(v as usize))));
    let across = frame.across.map(|a| vertices.map(|v| a.get(v as usize).copied().unwrap_or(0.0)));
    let st_tangents = frame.st_tangents.as_ref().map(|tangents| {
        // A mirroring transform flips the bitangent's handedness.
        let sign = if Mat3::from_mat4(world).determinant() < 0.0 { -1.0 } else { 1.0 };
        vertices.map(|v| {
            let t = tangents.get(v as usize).copied().unwrap_or(Vec4::ZERO);
            world.transform_vector3(t.truncate()).extend(t.w * sign)
        })
    });
    Corners { p, n, t, across, st_tangents, inputs: Inputs::new(frame, vertices) }
}

fn shading_point(eye: Vec3, c: &Corners, b: Vec3) -> ShadingPoint {
    let position = c.p[0] * b.x + c.p[1] * b.y + c.p[2] * b.z;
    let geometric = (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]).normalize_or(Vec3::Z);
    let normal = match &c.n {
        Some(n) => (n[0] * b.x + n[1] * b.y + n[2] * b.z).normalize_or(geometric),
        None => geometric,
    };
    let tangent = c.t.as_ref().map(|t| (t[0] * b.x + t[1] * b.y + t[2] * b.z).normalize_or(Vec3::Y));
    let across = c.across.map(|a| (a[0] * b.x + a[1] * b.y + a[2] * b.z).clamp(-1.0, 1.0));
    ShadingPoint { position, normal, tangent, across, to_eye: (eye - position).normalize_or(Vec3::Z) }
}

fn material<'a>(prepared: &'a Prepared<'_>, mesh: u32) -> &'a streak_shade::Material {
    let scene = prepared.scene;
    // Validated: every mesh's material index is in range.
    &scene.materials[scene.meshes[mesh as usize].material]
}

/// How a frame-cache node's shading point is computed: from its key's vertices
/// alone, so that every triangle sharing the node computes the same colour.
#[derive(Debug, Clone, Copy)]
enum NodeSpec {
    /// A mesh vertex.
    Vertex(u32),
    /// A Kajiya-Kay ribbon's station: the fibre's point between ribbon vertices `s`
    /// (across -1) and `s + 1` (across +1), which both name it.
    Station(u32),
    /// A point `f` of the way from mesh vertex `a` (the lower global id) to `b`.
    Edge(u32, u32, f32),
    /// A point of the asking triangle only.
    Face(Vec3),
}

/// The key and shading point of node `index` (of `level`) of triangle `global`.
/// Nodes on a vertex or an edge are shared with the neighbours of smooth meshes
/// (those with vertex normals); faceted meshes share nothing.
fn node(prepared: &Prepared<'_>, level: Level, global: u32, tri: Triangle, index: usize) -> (NodeKey, NodeSpec) {
    let n = level.segments();
    if n == 0 {
        return (face_key(global, 0xffff, 0xffff), NodeSpec::Face(level.nodes()[index]));
    }
    let (i, j) = level.node_coords(index).unwrap_or((0, 0));
    node_at(prepared, n, global, tri, i, j)
}

/// The first vertex of the station of ribbon vertex `v` of `mesh`, when `v`'s node
/// stands for its station: nodes are shaded at several moments, and the mesh is a
/// ribbon (vertices in pairs across the fibre, -1 then +1) shaded by Kajiya-Kay,
/// whose lobes need only the tangent. Its two vertices then share one node on the
/// fibre's axis: half the nodes, and shadow rays from the fibre rather than from
/// its ribbon's edges. Against 96- and 256-spp regular references, at two moments:
/// 32.55 dB on `fur_ball_lit` where the edges scored 31.81, 30.49 on `fur_ball_20k`
/// where they scored 29.70; at one moment it lost 0.29 dB on `fur_ball_20k` (28.53
/// against 28.82), so the published single moment keeps its edges. Chiang's BSDF
/// varies across the fibre, so its ribbons keep their edges too.
fn station(prepared: &Prepared<'_>, mesh: usize, v: u32) -> Option<u32> {
    if prepared.shade_times.len() < 2 {
        return None;
    }
    let m = &prepared.scene.meshes[mesh];
    let across = m.across.as_deref()?;
    let kajiya_kay =
        prepared.scene.materials.get(m.material).is_some_and(|m| m.model == streak_shade::Model::KajiyaKay);
    let first = v & !1;
    let pair = (across.get(first as usize), across.get(first as usize + 1));
    (kajiya_kay && pair == (Some(&-1.0), Some(&1.0))).then_some(first)
}

/// The key of a node of triangle `global` only, at grid position `(i, j)` (see
/// [`NodeKey::face`]). Keys hold triangle ids up to [`streak_cache::MAX_ID`] (2^30,
/// beyond what the renderer's other tables reach); past it ids share keys.
fn face_key(global: u32, i: u32, j: u32) -> NodeKey {
    NodeKey::face(global & streak_cache::MAX_ID, i & 0xffff, j & 0xffff).unwrap_or(NodeKey::vertex(0))
}

/// The key and shading point of grid node `(i, j)` of `n` segments per edge of
/// triangle `global` (barycentrics `(1 - (i + j) / n, i / n, j / n)`).
fn node_at(prepared: &Prepared<'_>, n: u32, global: u32, tri: Triangle, i: u32, j: u32) -> (NodeKey, NodeSpec) {
    let inv = 1.0 / n as f32;
    let b = Vec3::new(1.0 - (i + j) as f32 * inv, i as f32 * inv, j as f32 * inv);
    let scale = |k: u32| POSITION_SCALE.checked_div(n).map_or(0, |step| k * step);
    let mesh = tri.mesh as usize;
    let smooth = prepared.scene.meshes[mesh].normals.is_some() && !prepared.edges.is_empty();
    let face_node = || (face_key(global, scale(i), scale(j)), NodeSpec::Face(b));
    if !smooth || n > POSITION_SCALE {
        return face_node();
    }
    let base = prepared.vertex_offset(mesh);
    let v = tri.vertices;
    let vertex = |v: u32| match station(prepared, mesh, v) {
        Some(s) => (NodeKey::vertex(u64::from(base + s)), NodeSpec::Station(s)),
        None => (NodeKey::vertex(u64::from(base + v)), NodeSpec::Vertex(v)),
    };
    // (edge, steps from the edge's first vertex)
    let on_edge = match (i, j) {
        (0, 0) => return vertex(v[0]),
        (i, 0) if i == n => return vertex(v[1]),
        (0, j) if j == n => return vertex(v[2]),
        (i, 0) => (0, i),
        (i, j) if i + j == n => (1, j),
        (0, j) => (2, n - j),
        _ => return face_node(),
    };
    let (e, k) = on_edge;
    let (a, bv) = (v[e], v[(e + 1) % 3]);
    let (lo, hi, k) = if base + a < base + bv { (a, bv, k) } else { (bv, a, n - k) };
    let edge = prepared.edges[global as usize][e];
    match NodeKey::edge(edge, scale(k)) {
        Some(key) => (key, NodeSpec::Edge(lo, hi, k as f32 / n as f32)),
        None => face_node(),
    }
}

/// Fills `out` with the colours of every node of triangle `global` at `level` from
/// the frame cache, shading the nodes no one has shaded yet. `memo` holds the nodes
/// this bucket has looked up: a node on a shared vertex or edge is asked for by
/// each of its triangles, and the frame cache's lock and large table cost more
/// than the bucket's small one.
#[expect(clippy::too_many_arguments, reason = "the node's triangle, the caches and the ray counter")]
fn gather_nodes(
    prepared: &Prepared<'_>,
    cache: &FrameCache<Vec3>,
    memo: &mut streak_cache::NodeMap<Vec3>,
    level: Level,
    global: u32,
    tri: Triangle,
    moment: usize,
    out: &mut [Vec3],
    rays: &RayCounter,
) {
    for (index, o) in out.iter_mut().enumerate() {
        let (key, spec) = node(prepared, level, global, tri, index);
        *o = *memo
            .entry(key.get())
            .or_insert_with(|| cache.get_or_shade(key, || shade_node(prepared, key, spec, global, tri, moment, rays)));
    }
}

/// The colour of one frame-cache node, computed from its key's vertices alone.
fn shade_node(
    prepared: &Prepared<'_>,
    key: NodeKey,
    spec: NodeSpec,
    global: u32,
    tri: Triangle,
    moment: usize,
    rays: &RayCounter,
) -> Vec3 {
    let frame = &prepared.shade_frames[moment][tri.mesh as usize];
    let (c, b, ignore) = match spec {
        NodeSpec::Vertex(v) => (corners(frame, [v, v, v]), Vec3::X, None),
        NodeSpec::Station(s) => (corners(frame, [s, s + 1, s + 1]), Vec3::new(0.5, 0.5, 0.0), None),
        NodeSpec::Edge(a, b, f) => (corners(frame, [a, b, b]), Vec3::new(1.0 - f, f, 0.0), None),
        NodeSpec::Face(b) => (corners(frame, tri.vertices), b, Some(global)),
    };
    let mut colour = [Vec3::ZERO];
    // Light samples hashed from the node's key and the moment: the same whoever
    // shades it.
    let k = key.get();
    let light_key = |_: usize| ([k as u32, (k >> 32) as u32 ^ NODE_KEY_SALT], moment as u32);
    shade_points(prepared, &c, frame.eye, Moment::Shade(moment), ignore, tri, &[b], &mut colour, rays, &light_key);
    colour[0]
}

/// `level`, or a coarser one (but at least level 1) whose nodes within the bucket,
/// `share` of them, are at most `seen`, the pixels the triangle is visible in: a
/// triangle seen in few pixels of a bucket (a body between hairs) costs about a node
/// per pixel seen there, never several per sample.
fn coarsest_for(level: u8, seen: u32, share: f32) -> u8 {
    let nodes = |k: u8| {
        let n = if k == 0 { 0.0 } else { f64::from(1u32 << (k - 1)) };
        (n + 1.0) * (n + 2.0) / 2.0
    };
    let mut k = level;
    while k > 1 && nodes(k) * f64::from(share) > f64::from(seen) {
        k -= 1;
    }
    k
}

/// The subtriangle of a grid of `n` segments per edge holding barycentrics `b`
/// (clamped onto the triangle and renormalized): its three nodes `(i, j)` and their
/// weights. As `streak_subdiv::Level::locate`, for any `n`.
fn locate(n: u32, b: Vec3) -> ([(u32, u32); 3], [f32; 3]) {
    let b = b.max(Vec3::ZERO);
    let sum = b.x + b.y + b.z;
    let b = if sum > 0.0 { b / sum } else { Vec3::splat(1.0 / 3.0) };
    let (u, v) = (b.y * n as f32, b.z * n as f32);
    let i = (u.floor().max(0.0) as u32).min(n - 1);
    let j = (v.floor().max(0.0) as u32).min(n - 1 - i);
    let (fu, fv) = ((u - i as f32).clamp(0.0, 1.0), (v - j as f32).clamp(0.0, 1.0));
    if fu + fv <= 1.0 || i + j + 1 >= n {
        let (fu, fv) = if fu + fv > 1.0 { (fu / (fu + fv), fv / (fu + fv)) } else { (fu, fv) };
        ([(i, j), (i + 1, j), (i, j + 1)], [1.0 - fu - fv, fu, fv])
    } else {
        ([(i + 1, j + 1), (i, j + 1), (i + 1, j)], [fu + fv - 1.0, 1.0 - fu, 1.0 - fv])
    }
}

/// From this level on, frame-cache shading is lazy: a sample shades (or finds) only
/// the three nodes of the subtriangle it falls in, so the cost follows the visible
/// area, not the triangle's.
const LAZY_LEVEL: u8 = 3;

/// Shades points of one triangle given by barycentrics, at one moment: a single
/// visible sample (regular) or the subdivision nodes (undersampled). Both modes run
/// this same code.
#[expect(clippy::too_many_arguments, reason = "the shading context of one triangle at one moment")]
fn shade_points(
    prepared: &Prepared<'_>,
    c: &Corners,
    eye: Vec3,
    moment: Moment,
    ignore: Option<u32>,
    tri: Triangle,
    points: &[Vec3],
    out: &mut [Vec3],
    rays: &RayCounter,
    keys: &dyn Fn(usize) -> LightKey,
) {
    let base = material(prepared, tri.mesh);
    let lights = prepared.lights_at(moment);
    let lights = lights.as_ref();
    let textures = prepared.scene.meshes[tri.mesh as usize].material;
    let textures = prepared.scene.textures.get(textures).map_or(&[][..], Vec::as_slice);
    // Texture coordinates per unit of world space across this triangle (isotropic),
    // and its world area.
    let (st_per_world, area) = match (textures.is_empty(), c.inputs.st()) {
        (false, Some(st)) => {
            let st_area = (st[1] - st[0]).perp_dot(st[2] - st[0]).abs();
            let world_area = (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]).length();
            if world_area > 0.0 {
                ((st_area / world_area).sqrt(), 0.5 * world_area)
            } else {
                // A shared node (its corners coincide: a vertex, or a point of an
                // edge): the mesh's scale, the same whichever triangle shades it.
                let scale = prepared.texel_scales.get(tri.mesh as usize).copied().flatten();
                scale.map_or((0.0, 0.0), |s| (s.st_per_world, s.mean_area))
            }
        }
        _ => (0.0, 0.0),
    };
    for (index, (b, o)) in points.iter().zip(out.iter_mut()).enumerate() {
        let point = shading_point(eye, c, *b);
        let footprint = if st_per_world > 0.0 {
            // World units per pixel at the point, times the pixels this shading
            // point stands for: one for a regular sample, the subtriangle for a node.
            let scale = prepared.projection.scale().x.max(1e-12);
            let per_pixel = if prepared.projection.is_orthographic() {
                1.0 / scale
            } else {
                (eye - point.position).length() / scale
            };
            // A pixel seen at a slant covers 1 / cos of its width along the slope:
            // the longer of its screen-space derivatives, which the isotropic
            // lookup filters over (capped at 8 pixels' worth, as at grazing angles
            // it would blur the whole texture).
            let slant = 1.0 / point.normal.dot(point.to_eye).abs().max(1.0 / MAX_SLANT);
            let pixels = match moment {
                Moment::Time(_) => slant,
                Moment::Shade(_) => match prepared.shading_footprint {
                    Some(rate) => rate * slant,
                    // A fixed level's subtriangle, measured on the surface already.
                    None => area.sqrt() / per_pixel / prepared.fixed_segments as f32,
                },
            };
            st_per_world * per_pixel * pixels
        } else {
            0.0
        };
        let varied = c.inputs.material(base, *b, textures, footprint);
        let m = varied.as_ref().unwrap_or(base);
        let mut point = point;
        if m.normal != Vec3::Z
            && let Some(t) = &c.st_tangents
        {
            // A normal map, in the frame of the interpolated tangent.
            let t = t[0] * b.x + t[1] * b.y + t[2] * b.z;
            point.normal = streak_shade::normal_mapped(point.normal, t.truncate(), t.w, m.normal);
        }
        let (key, sample) = keys(index);
        let strata = Strata { seed: prepared.seed, key, sample, count: prepared.light_samples };
        *o = match &prepared.shadows {
            Some(bvh) => {
                let query = ShadowQuery { bvh, moment, ignore, normal: point.normal, rays, prepared };
                shade_sampled(m, lights, &point, &query, &strata)
            }
            None => shade_sampled(m, lights, &point, &Unoccluded, &strata),
        };
    }
}

/// The most a slanted view widens a texture lookup's footprint (1 / cos, capped).
const MAX_SLANT: f32 = 8.0;

/// What a shading point's light samples are hashed from: two words naming the point
/// (a pixel, or a node) and a sample index.
type LightKey = ([u32; 2], u32);

/// Keeps node keys' hashes apart from pixels' (whose second word is a row number).
const NODE_KEY_SALT: u32 = 0x8000_0000;

/// `count` stratified points of `[0, 1)^2` per light: the Hammersley set, shifted by
/// a hashed offset per (point, sample, light) (Cranley-Patterson rotation).
struct Strata {
    seed: u32,
    key: [u32; 2],
    sample: u32,
    count: u32,
}

impl LightSampler for Strata {
    fn count(&self, _light: usize) -> u32 {
        self.count.max(1)
    }

    fn point(&self, light: usize, index: u32) -> [f32; 2] {
        let n = self.count.max(1);
        let dim = LIGHT_DIMENSION + 2 * light as u32;
        let shift =
            |d: u32| streak_raster::sampling::unit(streak_raster::sampling::hash(self.seed, self.key, self.sample, d));
        let hammersley = [(index as f32 + 0.5) / n as f32, (index.reverse_bits() >> 8) as f32 / (1u32 << 24) as f32];
        [(hammersley[0] + shift(dim)).fract(), (hammersley[1] + shift(dim + 1)).fract()]
    }
}

/// The first hash dimension of light samples, clear of the visibility samples' own.
const LIGHT_DIMENSION: u32 = 1 << 20;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn total_order_keys_sort_as_total_cmp() {
        let values = [
            f32::NEG_INFINITY,
            -3.5,
            -f32::MIN_POSITIVE,
            -0.0,
            0.0,
            f32::MIN_POSITIVE,
            1.0,
            32.0,
            f32::MAX,
            f32::INFINITY,
            f32::NAN,
            -f32::NAN,
        ];
        for a in values {
            for b in values {
                assert_eq!(total_order(a).cmp(&total_order(b)), a.total_cmp(&b), "{a} against {b}");
            }
        }
    }

    /// The visibility of bucket `index` with every candidate built over `slices`
    /// (per candidate), and the number of instances rasterized.
    fn bucket_visibility(prepared: &Prepared<'_>, index: usize, slices: &[[u16; 2]], margin: i32) -> (Visibility, u64) {
        let region = prepared.grid.bucket(index).rect.padded(margin, prepared.grid.image());
        let mut samples = SampleSet::default();
        samples.generate(region, 8, prepared.slices(), 5);
        let mut visibility = Visibility::default();
        visibility.reset(samples.len());
        let mut tests = vec![0u32; region.area()];
        let candidates = &prepared.bins[index];
        let instances = for_each_instance(prepared, candidates, slices, region, |local, step| {
            if let Step::Raster(instance) = step {
                rasterize(prepared, candidates, &samples, local, instance, &mut visibility, &mut tests);
            }
            false
        });
        (visibility, instances.instances)
    }

    #[test]
    fn runs_outside_the_binned_slices_see_nothing() {
        // The built-in fur ball, moving fast, in small buckets: most triangles reach a
        // bucket during a few slices only.
        let scene = streak_scene::builtin::fur_ball();
        let options = RenderOptions {
            width: 96,
            height: 72,
            spp: 8,
            time_slices: 8,
            bucket_size: 8,
            shadows: false,
            // A filter reaching into the neighbours: regions wider than buckets.
            filter: streak_raster::Filter::new(streak_raster::FilterKind::Gaussian, 2.0).expect("valid filter"),
            ..RenderOptions::default()
        };
        let prepared = Prepared::new(&scene, &options).expect("valid scene");
        let (mut limited, mut skipped) = (0, 0u64);
        assert_eq!(options.filter.margin(), 2);
        for index in 0..prepared.grid.len() {
            let slices = &prepared.bin_slices[index];
            let all = vec![ALL_SLICES; slices.len()];
            let margin = options.filter.margin();
            let (within, n) = bucket_visibility(&prepared, index, slices, margin);
            let (whole, m) = bucket_visibility(&prepared, index, &all, margin);
            assert_eq!(within.triangle, whole.triangle, "bucket {index}");
            assert_eq!(within.depth, whole.depth, "bucket {index}");
            assert_eq!(within.barycentrics, whole.barycentrics, "bucket {index}");
            limited += slices.iter().filter(|s| **s != [0, prepared.slices() as u16 - 1]).count();
            skipped += m - n;
        }
        // The spans do skip work: slices left out, and instances not built.
        assert!(limited > 1000 && skipped > 100, "{limited} limited spans, {skipped} instances skipped");
    }

    #[test]
    fn the_generic_locate_agrees_with_the_subdivision_tables() {
        // Affine colours are reproduced exactly by Gouraud interpolation, at any n.
        let colour = |b: Vec3| 0.3 * b.x + 0.9 * b.y - 0.2 * b.z;
        for k in 1..=8u8 {
            let level = Level::new(k).expect("valid level");
            let n = level.segments();
            for s in 0..500u32 {
                let r = |d| streak_raster::sampling::unit(streak_raster::sampling::hash(3, [s, u32::from(k)], 0, d));
                let (x, y) = (r(0), r(1));
                let b =
                    if x + y <= 1.0 { Vec3::new(1.0 - x - y, x, y) } else { Vec3::new(x + y - 1.0, 1.0 - x, 1.0 - y) };
                let (nodes, weights) = locate(n, b);
                let ours: f32 = nodes
                    .iter()
                    .zip(weights)
                    .map(|(&(i, j), w)| {
                        let inv = 1.0 / n as f32;
                        w * colour(Vec3::new(1.0 - (i + j) as f32 * inv, i as f32 * inv, j as f32 * inv))
                    })
                    .sum();
                assert!(weights.iter().all(|&w| w >= -1e-6) && nodes.iter().all(|&(i, j)| i + j <= n));
                assert!((ours - colour(b)).abs() < 1e-4, "level {k}: {ours} vs {}", colour(b));
            }
        }
        // Beyond the tables: 2^15 segments.
        let (nodes, _) = locate(1 << 15, Vec3::new(0.2, 0.3, 0.5));
        assert!(nodes.iter().all(|&(i, j)| i + j <= 1 << 15));
    }
}
