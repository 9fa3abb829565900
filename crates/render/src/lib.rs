//! The renderer: composes trajectories, rasterization, shading and the shading
//! caches into motion-blurred images, in two modes.
//!
//! * **Regular** ([`ShadingMode::Regular`]): every visible sample is shaded at its own
//!   time, with the triangle's position and normal at that time (world-space corners
//!   lerped between the world keys around it) and shadow rays cast at that time.
//!   Physically accurate: curved streaks, highlights that appear mid-streak. It is
//!   *deferred*: visibility is resolved first and only the visible samples are
//!   shaded.
//! * **Undersampled** ([`ShadingMode::Undersampled`]): each visible triangle is shaded
//!   at one moment ([`ShadeTime`]), at the nodes of a regular subdivision
//!   ([`streak_subdiv::Level`]: 1, 3, 6, 15, 45, 153 points), and every time-instance
//!   of the triangle looks its colour up by barycentric coordinates. By default the
//!   nodes live in a frame-wide cache ([`CacheScope::Frame`],
//!   [`streak_cache::FrameCache`]): each node is shaded at most once per frame, and
//!   vertex and edge nodes are shared by neighbouring triangles of smooth meshes;
//!   [`CacheScope::Bucket`] keeps the published per-bucket cache. Each triangle's
//!   level follows a shading rate ([`RenderOptions::shading_rate`], `--level auto`) or
//!   is fixed ([`RenderOptions::level`]). With [`RenderOptions::shade_moments`]
//!   `K > 1` a node is shaded at `K` moments across the shutter (lazily:
//!   only the moments its samples' times fall between), and a sample lerps the two
//!   around its time after the barycentric lookup.
//!
//! Both modes use the same visibility samples and the same shader
//! ([`streak_shade::shade_occluded`], with hard shadows from rays through
//! `streak-trace` against the geometry as it is at the ray's moment), so their
//! difference is shading alone.
//!
//! **Time-continuous visibility.** Vertex raster paths are evaluated at the `T + 1`
//! slice boundaries and *pre-linearized* (the future work the technique's author
//! named): each path becomes the fewest linear pieces within `motion_tolerance`
//! pixels of the exact path at every key. A triangle is instantiated once per run of
//! slices in which its three corners move linearly (once for the whole shutter when
//! they do not move), and every sample tests it as it is at the sample's own time
//! (`streak_raster::MovingTriangle`): fast motion smears, it does not strobe.
//!
//! The frame is rendered bucket by bucket in parallel (rayon). Each bucket:
//! 1. takes the triangles whose screen-space motion bounds overlap it (binned once
//!    in the frame's preparation),
//! 2. instantiates each over its linear runs (clipped to the camera's depth range
//!    where it leaves it) and rasterizes each instance against the samples of its
//!    time interval (`streak-raster`),
//! 3. shades the visible samples (per mode),
//! 4. filters its samples into its own pixels and writes them to the film.
//!
//! ```
//! use streak_render::{RenderOptions, render};
//! let scene = streak_scene::builtin::fur_ball();
//! let options = RenderOptions { width: 32, height: 24, spp: 4, time_slices: 4, ..RenderOptions::default() };
//! let out = render(&scene, &options, &|_, _| {}).unwrap();
//! assert!(out.stats.visible_samples > 0);
//! ```

mod bucket;
mod coverage;
mod prepare;
mod shadow;
mod stats;

pub use stats::{Seconds, Stats};
pub use streak_raster::{Film, Filter, FilterKind, Rect};
pub use streak_subdiv::Level;

use std::time::Instant;
use streak_scene::Scene;

/// Where shading happens.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShadingMode {
    /// Every visible sample at its own time.
    Regular,
    /// Each visible triangle once, at one moment, at subdivision nodes, then looked up.
    #[default]
    Undersampled,
}

/// Where undersampled shading keeps its node colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CacheScope {
    /// One cache for the frame: each node is shaded at most once per frame, and
    /// nodes on a vertex or edge shared by triangles of a smooth mesh (one with
    /// vertex normals) are shaded once for all of them.
    #[default]
    Frame,
    /// One cache per bucket, forgotten after it (the technique as published: smaller
    /// buckets, smaller cache; a triangle in several buckets is shaded in each).
    Bucket,
}

/// The moment, within the shutter, at which undersampled shading happens.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ShadeTime {
    Open,
    #[default]
    Center,
    Close,
    /// A shutter fraction in [0, 1].
    Fraction(f32),
}

impl ShadeTime {
    /// The shutter fraction.
    #[must_use]
    pub fn fraction(self) -> f32 {
        match self {
            Self::Open => 0.0,
            Self::Center => 0.5,
            Self::Close => 1.0,
            Self::Fraction(f) => f.clamp(0.0, 1.0),
        }
    }
}

/// The most moments [`RenderOptions::shade_moments`] allows.
pub const MAX_SHADE_MOMENTS: u32 = 16;

/// How to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    pub width: u32,
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Time slices: the resolution of the vertex paths (evaluated at the `T + 1` slice
    /// boundaries) and of motion culling; samples see triangles at their own times.
    pub time_slices: u32,
    /// Bucket edge in pixels.
    pub bucket_size: u32,
    /// Worker threads of the preparation and the buckets; `None` for all cores.
    pub threads: Option<usize>,
    pub shading: ShadingMode,
    /// The undersampling level when `shading_rate` is `None` (the original's fixed
    /// levels).
    pub level: Level,
    /// `Some(pixels)`: each triangle gets the coarsest level whose subtriangle edges
    /// are at most that many pixels long at the shading moment (`--level auto`).
    pub shading_rate: Option<f32>,
    /// Where undersampled shading caches its nodes.
    pub cache: CacheScope,
    pub shade_time: ShadeTime,
    /// Undersampled: the moments each node is shaded at. 1 shades once, at
    /// `shade_time`; `K > 1` shades at the middles of `K` equal parts of the
    /// shutter, and each sample takes the colour lerped between the two moments
    /// around its time, the nearest one's before the first and after the last. A
    /// highlight fixed in space then stays put, as in regular shading, instead of
    /// being dragged along the motion.
    pub shade_moments: u32,
    /// False renders every prim at the frame time.
    pub motion: bool,
    pub seed: u32,
    pub filter: Filter,
    /// Pixels a linearized vertex path may deviate from the exact one; 0 evaluates
    /// every vertex exactly at every slice.
    pub motion_tolerance: f32,
    /// Trace shadow rays towards shadow-casting lights.
    pub shadows: bool,
    /// Render only this part of the frame (a tile of a split render); `None`: all of it.
    pub part: Option<Part>,
    /// Shadow rays per shading point per light with extent (area, sphere and dome
    /// lights, distant lights with an angle), stratified; lights without extent take
    /// one. An undersampled node takes as many as a regular sample.
    pub light_samples: u32,
}

/// Part `index` (from 0) of a frame cut into `count` bands of whole bucket rows
/// ([`BucketGrid::band`](streak_raster::BucketGrid::band)).
///
/// A bucket's pixels depend only on the samples in its own pixels and in the filter's
/// margin around them, which the bucket generates and rasterizes itself, so a part
/// renders exactly the pixels the whole frame has there: tiles merge bit-identically.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Part {
    pub index: u32,
    pub count: u32,
}

impl Part {
    /// The pixels part `self` covers in a `width` x `height` image cut into
    /// `bucket_size` buckets, or `None` when there are fewer bucket rows than parts
    /// or `index` is out of range.
    #[must_use]
    pub fn rect(self, width: u32, height: u32, bucket_size: u32) -> Option<Rect> {
        streak_raster::BucketGrid::new(width, height, bucket_size).band(self.index, self.count)
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            spp: 16,
            time_slices: 16,
            bucket_size: 32,
            threads: None,
            shading: ShadingMode::Undersampled,
            level: Level::new(2).unwrap_or(Level::ZERO),
            shading_rate: Some(1.0),
            cache: CacheScope::Frame,
            shade_time: ShadeTime::Center,
            shade_moments: 1,
            motion: true,
            seed: 0,
            filter: Filter::default(),
            motion_tolerance: 0.1,
            shadows: true,
            part: None,
            light_samples: 1,
        }
    }
}

/// Why a render could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    #[error("invalid option: {0}")]
    InvalidOption(String),
    #[error(transparent)]
    Scene(#[from] streak_scene::SceneError),
    #[error("could not start {0} worker threads")]
    Threads(usize),
    #[error("shadow rays: {0}")]
    Shadows(#[from] streak_trace::TraceError),
}

/// A rendered frame.
#[derive(Debug, Clone)]
pub struct Output {
    pub film: Film,
    pub stats: Stats,
}

/// Renders `scene`. `progress(done, total)` is called after each bucket, from worker
/// threads.
///
/// # Errors
/// Invalid options (zero resolution, spp or slices), an invalid scene, a scene too
/// large for the shadow-ray hierarchy, or a thread pool that cannot start.
pub fn render(
    scene: &Scene,
    options: &RenderOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Output, RenderError> {
    let start = Instant::now();
    check_options(options)?;
    scene.validate()?;
    // One pool for the preparation and the buckets: `threads` bounds both.
    let threads = options.threads.unwrap_or(0);
    let pool =
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|_| RenderError::Threads(threads))?;
    let prepared = pool.install(|| prepare::Prepared::new(scene, options))?;
    let prepare_seconds = start.elapsed().as_secs_f64();

    let render_start = Instant::now();
    let (film, bucket_stats, frame_cache) = pool.install(|| bucket::render_buckets(&prepared, options, progress));
    let render_seconds = render_start.elapsed().as_secs_f64();

    let mut stats = Stats::collect(scene, options, &prepared, &bucket_stats, prepare_seconds, render_seconds);
    if let Some(frame) = frame_cache {
        stats.shading_samples = frame.nodes_shaded;
        stats.cache_peak_bytes = frame.bytes;
    }
    stats.cache = match (options.shading, options.cache) {
        (ShadingMode::Regular, _) => "none",
        (ShadingMode::Undersampled, CacheScope::Frame) => "frame",
        (ShadingMode::Undersampled, CacheScope::Bucket) => "bucket",
    };
    Ok(Output { film, stats })
}

/// Counts from [`build_instances`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct InstanceCounts {
    pub instances: u64,
    pub culled: u64,
    /// Of `culled`: skipped as hidden before being built, and built, then dropped
    /// as degenerate (the rest missed the bucket).
    pub hidden: u64,
    pub degenerate: u64,
}

/// Geometry construction alone, for benchmarks: prepares the frame (slices, paths,
/// binning) and builds every binned triangle over its linear runs in every bucket, with
/// the same code as [`render`], but rasterizes and shades nothing.
///
/// # Errors
/// As [`render`].
pub fn build_instances(scene: &Scene, options: &RenderOptions) -> Result<InstanceCounts, RenderError> {
    check_options(options)?;
    scene.validate()?;
    let options = RenderOptions { shadows: false, ..options.clone() };
    let prepared = prepare::Prepared::new(scene, &options)?;
    let mut counts = InstanceCounts::default();
    for index in 0..prepared.grid.len() {
        let region = prepared.grid.bucket(index).rect.padded(options.filter.margin(), prepared.grid.image());
        let tally = bucket::for_each_instance(
            &prepared,
            &prepared.bins[index],
            &prepared.bin_slices[index],
            region,
            |_, step| {
                std::hint::black_box(step);
                false
            },
        );
        counts.instances += tally.instances;
        counts.culled += tally.culled();
        counts.hidden += tally.hidden;
        counts.degenerate += tally.degenerate;
    }
    Ok(counts)
}

fn check_options(o: &RenderOptions) -> Result<(), RenderError> {
    let bad = |m: &str| Err(RenderError::InvalidOption(m.into()));
    if o.width == 0 || o.height == 0 || o.width > 32768 || o.height > 32768 {
        return bad("resolution must be between 1x1 and 32768x32768");
    }
    if o.spp == 0 || o.spp > 4096 {
        return bad("spp must be between 1 and 4096");
    }
    if o.time_slices == 0 || o.time_slices > 4096 {
        return bad("time slices must be between 1 and 4096");
    }
    if o.bucket_size == 0 || o.bucket_size > 4096 {
        return bad("bucket size must be between 1 and 4096");
    }
    if !(o.motion_tolerance.is_finite() && o.motion_tolerance >= 0.0) {
        return bad("motion tolerance must be finite and >= 0");
    }
    if let ShadeTime::Fraction(f) = o.shade_time
        && !(0.0..=1.0).contains(&f)
    {
        return bad("shade time fraction must be in [0, 1]");
    }
    if o.shade_moments == 0 || o.shade_moments > MAX_SHADE_MOMENTS {
        return Err(RenderError::InvalidOption(format!("shade moments must be between 1 and {MAX_SHADE_MOMENTS}")));
    }
    if Filter::new(o.filter.kind, o.filter.radius).is_none() {
        return bad("filter radius must be finite and in (0, 8]");
    }
    if let Some(rate) = o.shading_rate
        && !(rate.is_finite() && rate > 0.0)
    {
        return bad("shading rate must be finite and > 0");
    }
    if o.light_samples == 0 || o.light_samples > 1024 {
        return bad("light samples must be between 1 and 1024");
    }
    // A bucket's samples are indexed in 32 bits (the rasterizer's gathered tests).
    let margin = 2 * o.filter.margin().max(0) as u64;
    let side = |image: u32| u64::from(o.bucket_size.min(image)) + margin;
    if side(o.width) * side(o.height) * u64::from(o.spp) > u64::from(u32::MAX) {
        return bad("bucket size and spp give more than 2^32 samples per bucket: use smaller buckets");
    }
    if o.threads == Some(0) {
        return bad("threads must be at least 1");
    }
    if let Some(part) = o.part
        && part.rect(o.width, o.height, o.bucket_size).is_none()
    {
        let rows = o.height.div_ceil(o.bucket_size);
        return Err(RenderError::InvalidOption(format!(
            "tile {} of {} does not exist: the frame has {rows} bucket rows, so at most {rows} tiles",
            part.index + 1,
            part.count
        )));
    }
    Ok(())
}
