//! The shading caches of undersampled motion blur: per bucket ([`ShadingCache`])
//! and frame-wide ([`FrameCache`], nodes shared between buckets and between
//! neighbouring triangles).
//!
//! In undersampled shading (see `streak-subdiv` and the project's `docs/design.md`) a
//! triangle visible in a bucket is shaded once, at the nodes of a regular
//! subdivision [`Level`], and every one of its time-instances in that bucket looks
//! its colour up by barycentric coordinates. [`ShadingCache`] is that store:
//!
//! - **Lazy.** A triangle's nodes are shaded the first time one of its visible
//!   samples asks ([`ShadingCache::lookup`]); triangles that are set up but never
//!   visible cost no shading and no colour storage.
//! - **Shared across time.** Every later lookup of the same triangle in the bucket,
//!   whatever its sample time, interpolates the cached node colours
//!   ([`Level::interpolate`]).
//! - **Per bucket.** [`ShadingCache::begin_bucket`] forgets every colour (keeping the
//!   allocations for the next bucket), so memory is bounded by one bucket's visible
//!   triangles, and results depend on the bucket, not on thread scheduling.
//!
//! Triangles are named by a dense bucket-local index `0..triangle_count`, which
//! indexes a slot table (4 bytes a triangle); colours of shaded triangles are stored
//! contiguously, `level.node_count()` per triangle, in order of first touch.
//!
//! **Memory accounting.** [`ShadingCache::bytes`] counts what the current bucket
//! uses: the slot table (`triangle_count * 4` bytes) plus the colours of the
//! triangles shaded so far (`shaded * node_count * size_of::<C>()`).
//! [`ShadingCache::peak_bytes`] is the largest value it has had since
//! [`ShadingCache::new`]; [`ShadingCache::capacity_bytes`] is what is allocated.
//!
//! # Example
//!
//! ```
//! use glam::Vec3;
//! use streak_cache::ShadingCache;
//! use streak_subdiv::Level;
//!
//! let level = Level::new(2).expect("2 <= MAX_LEVEL");
//! let mut cache = ShadingCache::<Vec3>::new(level);
//! cache.begin_bucket(100); // local triangles 0..100
//!
//! // A "shader" that colours a node by its barycentrics.
//! let shade = |nodes: &[Vec3], out: &mut [Vec3]| out.copy_from_slice(nodes);
//!
//! // Two time-instances of triangle 7 hit samples in this bucket: one shading.
//! let a = cache.lookup(7, Vec3::new(0.2, 0.3, 0.5), shade);
//! let b = cache.lookup(7, Vec3::new(0.6, 0.2, 0.2), |_, _| unreachable!("cached"));
//! assert!(a.abs_diff_eq(Vec3::new(0.2, 0.3, 0.5), 1e-6));
//! assert!(b.abs_diff_eq(Vec3::new(0.6, 0.2, 0.2), 1e-6));
//! assert_eq!(cache.triangles_shaded(), 1);
//! assert_eq!(cache.nodes_shaded(), 6);
//! assert_eq!(cache.bytes(), 100 * 4 + 6 * 12);
//!
//! // The next bucket starts empty.
//! cache.begin_bucket(10);
//! assert!(cache.get(7).is_none());
//! assert_eq!(cache.bytes(), 10 * 4);
//! assert_eq!(cache.peak_bytes(), 100 * 4 + 6 * 12);
//! ```

mod frame;
pub use frame::{FrameCache, KeyHasher, MAX_ID, NodeKey, NodeMap, POSITION_SCALE};

use core::mem::size_of;
use core::ops::{Add, Mul};

use glam::Vec3;
pub use streak_subdiv::Level;

/// Slot of a triangle not shaded in the current bucket.
const EMPTY: u32 = u32::MAX;

/// Per-bucket store of shaded node colours, keyed by bucket-local triangle index.
#[derive(Debug, Clone)]
pub struct ShadingCache<C> {
    level: Level,
    /// Per local triangle: its ordinal among the triangles shaded this bucket, or
    /// `EMPTY`.
    slots: Vec<u32>,
    /// By ordinal (order of first touch): where each shaded triangle's colours start
    /// in `colours`, and how many nodes it has (its level's).
    starts: Vec<u32>,
    counts: Vec<u32>,
    /// Node colours of the triangles shaded this bucket, in order of first touch.
    colours: Vec<C>,
    nodes_shaded: u64,
    triangles_shaded: u64,
    out_of_range: u64,
    peak_bytes: usize,
}

impl<C> ShadingCache<C>
where
    C: Copy + Default + Mul<f32, Output = C> + Add<Output = C>,
{
    /// An empty cache shading at `level`, with no triangles until
    /// [`ShadingCache::begin_bucket`].
    #[must_use]
    pub fn new(level: Level) -> Self {
        Self {
            level,
            slots: Vec::new(),
            starts: Vec::new(),
            counts: Vec::new(),
            colours: Vec::new(),
            nodes_shaded: 0,
            triangles_shaded: 0,
            out_of_range: 0,
            peak_bytes: 0,
        }
    }

    /// The subdivision level the cache shades at.
    #[must_use]
    pub fn level(&self) -> Level {
        self.level
    }

    /// Starts a bucket with `triangle_count` local triangles: forgets every cached
    /// colour (keeps allocations).
    pub fn begin_bucket(&mut self, triangle_count: usize) {
        self.slots.clear();
        self.slots.resize(triangle_count, EMPTY);
        self.starts.clear();
        self.counts.clear();
        self.colours.clear();
        self.note_bytes();
    }

    /// Number of local triangles of the current bucket.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.slots.len()
    }

    /// The colour at barycentrics `b` of local triangle `tri`; on the first touch of
    /// `tri` in this bucket, calls `shade(node_barycentrics, out)` once to fill all
    /// `level.node_count()` node colours (`out` arrives filled with `C::default()`).
    ///
    /// An out-of-range `tri` (`>= triangle_count`) is not shaded and gives
    /// `C::default()`; such calls are counted by [`ShadingCache::out_of_range_lookups`].
    pub fn lookup(&mut self, tri: u32, b: Vec3, shade: impl FnOnce(&[Vec3], &mut [C])) -> C {
        let level = self.level;
        match self.shade_nodes(tri, shade) {
            Some(colours) => level.interpolate(colours, b),
            None => C::default(),
        }
    }

    /// The node colours of local triangle `tri`, calling `shade` to compute them on
    /// the first touch in this bucket (as [`ShadingCache::lookup`] does); `None` if
    /// `tri` is out of range (counted as an out-of-range lookup, `shade` not called).
    pub fn shade_nodes(&mut self, tri: u32, shade: impl FnOnce(&[Vec3], &mut [C])) -> Option<&[C]> {
        let level = self.level;
        self.shade_nodes_at(tri, level, shade)
    }

    /// [`ShadingCache::lookup`] with a level of the triangle's own (a shading rate
    /// gives each triangle its level); a triangle keeps the level of its first touch
    /// in the bucket.
    pub fn lookup_at(&mut self, tri: u32, level: Level, b: Vec3, shade: impl FnOnce(&[Vec3], &mut [C])) -> C {
        match self.shade_nodes_at(tri, level, shade) {
            Some(colours) if colours.len() == level.node_count() => level.interpolate(colours, b),
            _ => C::default(),
        }
    }

    fn shade_nodes_at(&mut self, tri: u32, level: Level, shade: impl FnOnce(&[Vec3], &mut [C])) -> Option<&[C]> {
        let Some(&slot) = self.slots.get(tri as usize) else {
            self.out_of_range += 1;
            return None;
        };
        let (start, count) = if slot == EMPTY {
            let count = level.node_count();
            let start = self.colours.len();
            self.colours.resize(start + count, C::default());
            shade(level.nodes(), &mut self.colours[start..]);
            // The ordinal counts distinct `u32` triangles shaded this bucket, so it
            // is below 2^32; it could only reach EMPTY after 2^32 - 1 triangles
            // (tens of GiB of colours), which allocation would refuse first.
            self.slots[tri as usize] = self.starts.len() as u32;
            self.counts.push(count as u32);
            self.starts.push(start as u32);
            self.nodes_shaded += count as u64;
            self.triangles_shaded += 1;
            self.note_bytes();
            (start, count)
        } else {
            (self.starts[slot as usize] as usize, self.counts[slot as usize] as usize)
        };
        self.colours.get(start..start + count)
    }

    /// Node colours of `tri` if already shaded this bucket.
    #[must_use]
    pub fn get(&self, tri: u32) -> Option<&[C]> {
        let slot = *self.slots.get(tri as usize)?;
        if slot == EMPTY {
            return None;
        }
        let (start, count) = (*self.starts.get(slot as usize)? as usize, *self.counts.get(slot as usize)? as usize);
        self.colours.get(start..start + count)
    }

    /// Shader evaluations (nodes shaded) since [`ShadingCache::new`], over all buckets.
    #[must_use]
    pub fn nodes_shaded(&self) -> u64 {
        self.nodes_shaded
    }

    /// Triangles shaded since [`ShadingCache::new`], over all buckets (a triangle
    /// visible in two buckets counts twice).
    #[must_use]
    pub fn triangles_shaded(&self) -> u64 {
        self.triangles_shaded
    }

    /// Triangles shaded in the current bucket.
    #[must_use]
    pub fn bucket_triangles_shaded(&self) -> usize {
        self.starts.len()
    }

    /// Lookups with a triangle index out of range since [`ShadingCache::new`]
    /// (a caller bug: they returned `C::default()`).
    #[must_use]
    pub fn out_of_range_lookups(&self) -> u64 {
        self.out_of_range
    }

    /// Bytes used for the current bucket: the slot table
    /// (`triangle_count * size_of::<u32>()`) plus the colours of the triangles
    /// shaded so far (`shaded * node_count * size_of::<C>()`).
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.slots.len() * size_of::<u32>() + self.colours.len() * size_of::<C>()
    }

    /// The largest [`ShadingCache::bytes`] seen in any bucket since
    /// [`ShadingCache::new`].
    #[must_use]
    pub fn peak_bytes(&self) -> usize {
        self.peak_bytes
    }

    /// Bytes allocated (capacity of the slot table and colour store), which
    /// persist across buckets.
    #[must_use]
    pub fn capacity_bytes(&self) -> usize {
        self.slots.capacity() * size_of::<u32>() + self.colours.capacity() * size_of::<C>()
    }

    fn note_bytes(&mut self) {
        self.peak_bytes = self.peak_bytes.max(self.bytes());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(k: u8) -> Level {
        Level::new(k).expect("valid level")
    }

    #[test]
    fn shades_once_per_triangle_and_bucket() {
        let mut cache = ShadingCache::<f32>::new(level(3));
        assert_eq!(cache.level(), level(3));
        cache.begin_bucket(4);
        let mut calls = 0;
        for _ in 0..3 {
            let v = cache.lookup(2, Vec3::X, |nodes, out| {
                calls += 1;
                assert_eq!(nodes.len(), 15);
                assert_eq!(out.len(), 15);
                for (o, b) in out.iter_mut().zip(nodes) {
                    *o = b.x * 10.0;
                }
            });
            assert_eq!(v, 10.0);
        }
        assert_eq!(calls, 1);
        assert_eq!(cache.triangles_shaded(), 1);
        assert_eq!(cache.nodes_shaded(), 15);
        assert_eq!(cache.bucket_triangles_shaded(), 1);
        assert!(cache.get(2).is_some());
        assert!(cache.get(1).is_none());

        cache.begin_bucket(4);
        assert!(cache.get(2).is_none());
        let v = cache.lookup(2, Vec3::X, |_, out| {
            calls += 1;
            out.fill(1.0);
        });
        assert_eq!(v, 1.0);
        assert_eq!(calls, 2);
        assert_eq!(cache.triangles_shaded(), 2);
        assert_eq!(cache.nodes_shaded(), 30);
    }

    #[test]
    fn out_of_range_is_default_and_not_shaded() {
        let mut cache = ShadingCache::<Vec3>::new(level(2));
        let v = cache.lookup(0, Vec3::X, |_, _| panic!("no bucket yet"));
        assert_eq!(v, Vec3::ZERO);
        cache.begin_bucket(3);
        let v = cache.lookup(3, Vec3::X, |_, _| panic!("out of range"));
        assert_eq!(v, Vec3::ZERO);
        assert!(cache.get(3).is_none());
        assert!(cache.get(u32::MAX).is_none());
        assert_eq!(cache.out_of_range_lookups(), 2);
        assert_eq!(cache.nodes_shaded(), 0);
    }

    #[test]
    fn bytes_are_accounted_honestly() {
        let mut cache = ShadingCache::<Vec3>::new(level(4)); // 45 nodes
        assert_eq!(cache.bytes(), 0);
        cache.begin_bucket(1000);
        assert_eq!(cache.bytes(), 4000);
        for tri in 0..10 {
            cache.lookup(tri, Vec3::Y, |_, out| out.fill(Vec3::ONE));
        }
        let big = 4000 + 10 * 45 * 12;
        assert_eq!(cache.bytes(), big);
        assert_eq!(cache.peak_bytes(), big);
        assert!(cache.capacity_bytes() >= big);

        // A smaller bucket: smaller bytes, peak unchanged.
        cache.begin_bucket(100);
        cache.lookup(5, Vec3::Y, |_, out| out.fill(Vec3::ONE));
        assert_eq!(cache.bytes(), 400 + 45 * 12);
        assert_eq!(cache.peak_bytes(), big);

        // A fresh cache seeing only small buckets has a small peak.
        let mut small = ShadingCache::<Vec3>::new(level(4));
        small.begin_bucket(100);
        small.lookup(5, Vec3::Y, |_, out| out.fill(Vec3::ONE));
        assert_eq!(small.peak_bytes(), 400 + 45 * 12);
    }

    #[test]
    fn level_zero_is_flat() {
        let mut cache = ShadingCache::<f32>::new(Level::ZERO);
        cache.begin_bucket(1);
        let v = cache.lookup(0, Vec3::new(0.9, 0.1, 0.0), |nodes, out| {
            assert_eq!(nodes, &[Vec3::splat(1.0 / 3.0)]);
            out[0] = 0.25;
        });
        assert_eq!(v, 0.25);
        assert_eq!(cache.get(0), Some(&[0.25][..]));
    }
}
