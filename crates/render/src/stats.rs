//! Render statistics (the `--stats` contract).

use crate::RenderOptions;
use crate::bucket::BucketStats;
use crate::prepare::Prepared;
use streak_scene::Scene;

/// Wall-clock seconds per phase (`load`, `prepare`, `render`, `total`), and the
/// render's thread-seconds per bucket phase, summed over threads: `geometry`
/// (instancing, setup, sample tests), `shading` (shader evaluations without their
/// rays), `rays` (shadow rays; one in eight is timed and the sum scaled to all, as
/// reading the clock around every ray cost a tenth of what it measured) and
/// `filter` (reconstruction and the tile's layers).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Seconds {
    pub load: f64,
    pub prepare: f64,
    pub render: f64,
    pub total: f64,
    pub geometry: f64,
    pub shading: f64,
    pub rays: f64,
    pub filter: f64,
}

/// Thread-seconds of one bucket per phase.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct PhaseSeconds {
    pub geometry: f64,
    /// Shading including its rays.
    pub shading: f64,
    pub rays: f64,
    pub filter: f64,
}

/// What a render did. Counts are exact and independent of the thread count.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct Stats {
    pub resolution: [u32; 2],
    pub spp: u32,
    /// Time slices used: as requested, or 1 when motion is off (every slice would be
    /// the same moment).
    pub time_slices: u32,
    pub buckets: usize,
    pub triangles: usize,
    /// (triangle, bucket) pairs handed to buckets by the motion-bounds binning.
    pub bucket_triangles: u64,
    /// Triangle instances set up (after culling): one per (triangle, bucket, linear
    /// run of slices).
    pub triangle_instances: u64,
    /// Instances not rasterized: skipped before being built because their bounds
    /// over their run miss the bucket or because everything those bounds reach is
    /// already covered nearer (`hidden_instances`), or built and then dropped as
    /// degenerate (`degenerate_instances`).
    pub culled_instances: u64,
    pub hidden_instances: u64,
    pub degenerate_instances: u64,
    /// Instances that a renderer without motion-bounds binning would build:
    /// triangles x slices x buckets.
    pub unculled_instances: u64,
    pub sample_tests: u64,
    /// Samples of the image's pixels that see a triangle.
    pub visible_samples: u64,
    /// Shader evaluations.
    pub shading_samples: u64,
    /// Shadow rays traced.
    pub shadow_rays: u64,
    pub cache_peak_bytes: usize,
    /// Bytes of the shadow-ray hierarchies.
    pub shadow_bvh_bytes: usize,
    /// Vertices whose path was linearized, and the linear segments they use.
    pub linearized_vertices: u64,
    pub linear_segments: u64,
    pub shading: &'static str,
    /// The fixed undersampling level (meaningful when `shading_rate` is null).
    pub level: u8,
    /// `--level auto`'s shading rate in pixels, or null for a fixed level.
    pub shading_rate: Option<f32>,
    /// Undersampled: triangles per level, from level 0 (every triangle of the frame):
    /// levels 0 to 8, and beyond where a shading rate asks for finer ones.
    pub level_histogram: Vec<u64>,
    /// The undersampled shading cache: `frame`, `bucket`, or `none` (regular).
    pub cache: &'static str,
    /// The moments undersampled nodes are shaded at (1 in regular mode and without
    /// motion).
    pub shade_moments: usize,
    pub seconds: Seconds,
    /// The process's peak resident set, filled in by the binary where the platform
    /// tells it (Linux: `VmHWM`).
    pub peak_rss_bytes: Option<u64>,
}

impl Stats {
    pub(crate) fn collect(
        scene: &Scene,
        options: &RenderOptions,
        prepared: &Prepared<'_>,
        buckets: &[BucketStats],
        prepare: f64,
        render: f64,
    ) -> Self {
        let mut s = Self {
            resolution: [options.width, options.height],
            spp: options.spp,
            time_slices: prepared.slices(),
            buckets: buckets.len(),
            triangles: scene.triangle_count(),
            unculled_instances: scene.triangle_count() as u64 * u64::from(prepared.slices()) * buckets.len() as u64,
            linearized_vertices: prepared.linearized_vertices(),
            shadow_bvh_bytes: prepared.shadows.as_ref().map_or(0, crate::shadow::ShadowBvh::bytes),
            linear_segments: prepared.linear_segments(),
            shading: match options.shading {
                crate::ShadingMode::Regular => "regular",
                crate::ShadingMode::Undersampled => "undersampled",
            },
            level: options.level.get(),
            // Several only for undersampled shading with motion.
            shade_moments: prepared.shade_times.len(),
            shading_rate: options.shading_rate.filter(|_| options.shading == crate::ShadingMode::Undersampled),
            level_histogram: {
                let mut h = vec![0u64; usize::from(streak_subdiv::MAX_LEVEL) + 1];
                let mut count = |k: u8| {
                    let k = usize::from(k);
                    if h.len() <= k {
                        h.resize(k + 1, 0);
                    }
                    h[k] += 1;
                };
                if prepared.fine_levels.is_empty() {
                    prepared.levels.iter().for_each(|l| count(l.get()));
                } else {
                    prepared.fine_levels.iter().for_each(|&k| count(k));
                }
                h
            },
            seconds: Seconds { load: 0.0, prepare, render, total: prepare + render, ..Seconds::default() },
            ..Self::default()
        };
        for b in buckets {
            s.bucket_triangles += b.triangles;
            s.triangle_instances += b.tally.instances;
            s.culled_instances += b.tally.culled();
            s.hidden_instances += b.tally.hidden;
            s.degenerate_instances += b.tally.degenerate;
            s.sample_tests += b.sample_tests;
            s.visible_samples += b.visible_samples;
            s.shading_samples += b.shading_samples;
            s.shadow_rays += b.shadow_rays;
            s.cache_peak_bytes = s.cache_peak_bytes.max(b.cache_bytes);
            s.seconds.geometry += b.seconds.geometry;
            s.seconds.shading += b.seconds.shading - b.seconds.rays;
            s.seconds.rays += b.seconds.rays;
            s.seconds.filter += b.seconds.filter;
        }
        s
    }

    /// The stats as pretty JSON (the `--stats` file): every field of the contract.
    #[must_use]
    pub fn to_json(&self) -> String {
        // Serializing plain numbers and strings cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
