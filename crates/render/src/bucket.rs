//! Rendering one bucket: instantiate, rasterize, shade, filter.

use crate::prepare::{MeshFrame, Prepared, Triangle};
use crate::shadow::{Moment, ShadowQuery};
use crate::{RenderOptions, ShadingMode};
use glam::{Mat3, Vec3, Vec4};
use rayon::prelude::*;
use std::cell::Cell;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use streak_cache::ShadingCache;
use streak_raster::{Film, Rect, SampleSet, Tile, TriangleSetup, Visibility};
use streak_shade::{ShadingPoint, Unoccluded, shade_occluded};

/// Counts from one bucket.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct BucketStats {
    pub triangles: u64,
    pub instances: u64,
    pub culled: u64,
    pub sample_tests: u64,
    pub visible_samples: u64,
    pub shading_samples: u64,
    pub shadow_rays: u64,
    pub cache_bytes: usize,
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
}

pub(crate) fn render_buckets(
    prepared: &Prepared<'_>,
    options: &RenderOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> (Film, Vec<BucketStats>) {
    let film = Mutex::new(Film::new(options.width, options.height));
    let total = prepared.grid.len();
    let done = AtomicUsize::new(0);
    let stats: Vec<BucketStats> = (0..total)
        .into_par_iter()
        .map_init(
            || Scratch {
                samples: SampleSet::default(),
                visibility: Visibility::default(),
                tests: Vec::new(),
                colors: Vec::new(),
                shading_per_pixel: Vec::new(),
                tile: Tile::default(),
                cache: ShadingCache::new(options.level),
            },
            |scratch, index| {
                let stats = render_bucket(prepared, options, index, scratch);
                // A poisoned lock means another bucket panicked; its pixels are lost
                // either way, so keep writing ours.
                film.lock().unwrap_or_else(std::sync::PoisonError::into_inner).write_tile(&scratch.tile);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                stats
            },
        )
        .collect();
    (film.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner), stats)
}

fn render_bucket(prepared: &Prepared<'_>, options: &RenderOptions, index: usize, s: &mut Scratch) -> BucketStats {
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

    // Geometry: every candidate at every slice, tested against that slice's samples.
    let (instances, culled) = for_each_instance(prepared, candidates, region, |local, k, setup, to_triangle| {
        stats.sample_tests += s.samples.rasterize_mapped(setup, k, local, to_triangle, &mut s.visibility, &mut s.tests);
    });
    stats.instances = instances;
    stats.culled = culled;

    // Shading: only visible samples (deferred).
    s.colors.clear();
    s.colors.resize(s.samples.len(), Vec4::ZERO);
    s.shading_per_pixel.clear();
    s.shading_per_pixel.resize(region.area(), 0);
    s.cache.begin_bucket(candidates.len());
    let nodes_before = s.cache.nodes_shaded();
    let node_count = options.level.node_count() as u32;
    let rays = Cell::new(0u64);
    for p in 0..region.area() {
        for i in s.samples.pixel_samples(p) {
            if !s.visibility.is_hit(i) {
                continue;
            }
            let local = s.visibility.triangle[i];
            let global = candidates[local as usize];
            let tri = prepared.triangles[global as usize];
            let bary = s.visibility.barycentrics[i];
            let color = match options.shading {
                ShadingMode::Regular => {
                    let k = s.samples.slice_of(i);
                    let frame = &prepared.frames[tri.mesh as usize][k as usize];
                    s.shading_per_pixel[p] = s.shading_per_pixel[p].saturating_add(1);
                    stats.shading_samples += 1;
                    let nodes = [bary];
                    let mut out = [Vec3::ZERO];
                    shade_points(prepared, frame, Moment::Slice(k), global, tri, &nodes, &mut out, &rays);
                    out[0]
                }
                ShadingMode::Undersampled => {
                    let frame = &prepared.shade_frames[tri.mesh as usize];
                    let mut shaded = false;
                    let color = s.cache.lookup(local, bary, |nodes, out| {
                        shaded = true;
                        shade_points(prepared, frame, Moment::Shade, global, tri, nodes, out, &rays);
                    });
                    if shaded {
                        s.shading_per_pixel[p] = s.shading_per_pixel[p].saturating_add(node_count);
                    }
                    color
                }
            };
            s.colors[i] = color.extend(1.0);
        }
    }
    stats.shadow_rays = rays.get();
    if options.shading == ShadingMode::Undersampled {
        stats.shading_samples = s.cache.nodes_shaded() - nodes_before;
        stats.cache_bytes = s.cache.bytes();
    }

    // Filtering and the tile's diagnostic layers (own pixels only).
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
    stats
}

/// Builds every candidate triangle at every slice (clipped to the camera's depth
/// range where it leaves it), culls the instances whose bounds miss `region` or that
/// are degenerate, and hands the rest to `raster(local index, slice, setup,
/// barycentric map of a clipped piece)`. Returns (instances, culled).
pub(crate) fn for_each_instance(
    prepared: &Prepared<'_>,
    candidates: &[u32],
    region: Rect,
    mut raster: impl FnMut(u32, u32, &TriangleSetup, Option<Mat3>),
) -> (u64, u64) {
    let (rx0, ry0, rx1, ry1) = (region.x0 as f32, region.y0 as f32, region.x1 as f32, region.y1 as f32);
    let (mut instances, mut culled) = (0u64, 0u64);
    for (local, &t) in candidates.iter().enumerate() {
        let tri = prepared.triangles[t as usize];
        let mesh = tri.mesh as usize;
        let [a, b, c] = tri.vertices;
        for k in 0..prepared.slices() {
            let mut build = |corners: [Vec3; 3], to_triangle: Option<Mat3>| {
                let lo = corners[0].min(corners[1]).min(corners[2]);
                let hi = corners[0].max(corners[1]).max(corners[2]);
                if hi.x < rx0 || hi.y < ry0 || lo.x >= rx1 || lo.y >= ry1 {
                    culled += 1;
                    return;
                }
                let Some(setup) = TriangleSetup::new(corners) else {
                    culled += 1;
                    return;
                };
                instances += 1;
                raster(local as u32, k, &setup, to_triangle);
            };
            match (prepared.position(mesh, a, k), prepared.position(mesh, b, k), prepared.position(mesh, c, k)) {
                (Some(pa), Some(pb), Some(pc)) => build([pa, pb, pc], None),
                // Partly outside the depth range: rasterize the pieces inside it.
                _ => prepared.clipped_pieces(mesh, tri.vertices, k, |corners, m| build(corners, Some(m))),
            }
        }
    }
    (instances, culled)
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
}

fn corners(frame: &MeshFrame<'_>, vertices: [u32; 3]) -> Corners {
    let world = frame.world_from_object;
    let p = vertices.map(|v| world.transform_point3(frame.points.eval(v as usize)));
    let n = frame.normals.as_ref().map(|e| vertices.map(|v| frame.normal_from_object * e.eval(v as usize)));
    let t = frame.tangents.as_ref().map(|e| vertices.map(|v| world.transform_vector3(e.eval(v as usize))));
    Corners { p, n, t }
}

fn shading_point(frame: &MeshFrame<'_>, c: &Corners, b: Vec3) -> ShadingPoint {
    let position = c.p[0] * b.x + c.p[1] * b.y + c.p[2] * b.z;
    let geometric = (c.p[1] - c.p[0]).cross(c.p[2] - c.p[0]).normalize_or(Vec3::Z);
    let normal = match &c.n {
        Some(n) => (n[0] * b.x + n[1] * b.y + n[2] * b.z).normalize_or(geometric),
        None => geometric,
    };
    let tangent = c.t.as_ref().map(|t| (t[0] * b.x + t[1] * b.y + t[2] * b.z).normalize_or(Vec3::Y));
    ShadingPoint { position, normal, tangent, to_eye: (frame.eye - position).normalize_or(Vec3::Z) }
}

fn material<'a>(prepared: &'a Prepared<'_>, mesh: u32) -> &'a streak_shade::Material {
    let scene = prepared.scene;
    // Validated: every mesh's material index is in range.
    &scene.materials[scene.meshes[mesh as usize].material]
}

/// Shades points of one triangle given by barycentrics, at one moment: a single
/// visible sample (regular) or the subdivision nodes (undersampled). Both modes run
/// this same code.
#[expect(clippy::too_many_arguments, reason = "the shading context of one triangle at one moment")]
fn shade_points(
    prepared: &Prepared<'_>,
    frame: &MeshFrame<'_>,
    moment: Moment,
    global: u32,
    tri: Triangle,
    points: &[Vec3],
    out: &mut [Vec3],
    rays: &Cell<u64>,
) {
    let c = corners(frame, tri.vertices);
    let m = material(prepared, tri.mesh);
    let lights = &prepared.scene.lights;
    for (b, o) in points.iter().zip(out.iter_mut()) {
        let point = shading_point(frame, &c, *b);
        *o = match &prepared.shadows {
            Some(bvh) => {
                let query = ShadowQuery { bvh, prepared, moment, ignore: global, rays };
                shade_occluded(m, lights, &point, &query)
            }
            None => shade_occluded(m, lights, &point, &Unoccluded),
        };
    }
}
