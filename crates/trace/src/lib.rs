//! Ray queries against moving triangles: shadow rays ([`Bvh::occluded`]) and
//! visibility rays ([`Bvh::closest_hit`]) at any moment of the shutter.
//!
//! # Motion
//!
//! The geometry ([`MotionTriangles`]) gives every vertex a position at `K` key
//! times spread uniformly over the shutter fraction `[0, 1]`; between two keys a
//! vertex moves linearly. A ray carries its own time. This is the *linear-bounds,
//! multi-segment* motion blur of Embree (`BVHNBuilderMSMBlurSAH` building
//! `AABBNodeMB4D` nodes; Wald et al., "Embree: A Kernel Framework for Efficient CPU
//! Ray Tracing", SIGGRAPH 2014) and of the STBVH (Woop, Áfra, Benthin, "STBVH: A
//! Spatial-Temporal BVH for Efficient Multi-Segment Motion Blur", HPG 2017), in its
//! simplest form: one topology for the whole shutter whose nodes store their
//! children's boxes **at every key**, and whose leaves store their triangles at every
//! key; a ray at time `t` in segment `[k / (K - 1), (k + 1) / (K - 1)]` tests the
//! boxes of keys `k` and `k + 1` lerped to `t` and the triangles evaluated at `t`.
//! (Neighbouring segments share their key: a tree per segment, with each segment's
//! start and change, held every inner key twice; on the `trace` bench's 17 keys the
//! per-key layout takes 1578 bytes per triangle instead of 2529, and traces motion
//! rays 10-14% faster.)
//!
//! Lerping the two boxes is conservative: a box `[lo, hi]` is given by its six
//! planes, and each is a min or max over vertices. Within a segment every vertex
//! is `p(t) = (1 - s) a + s b` for the fraction `s` of the way through the segment,
//! and `lo_start <= a`, `lo_end <= b` give `(1 - s) lo_start + s lo_end <= p(t)`
//! for every vertex and every `s` in `[0, 1]` (the same for `hi`). So the lerped box
//! holds every triangle of the subtree at the ray's time, with no bound over the
//! whole segment's sweep. Stored boxes are widened by a relative `1e-6` to absorb
//! the rounding of both lerps. Static geometry (`K = 1`) gets one ordinary tree of
//! plain boxes with the vertices copied into leaf order: no lerp at all.
//!
//! # Build
//!
//! The topology is a binned surface-area-heuristic build over the triangles' boxes
//! at the middle key (16 bins per axis, all three axes binned in one pass over the
//! boxes' centroids; Wald, "On fast Construction of SAH-based Bounding Volume
//! Hierarchies", 2007; subsets of up to 16 triangles are sorted along each axis and
//! every split between neighbours is costed instead). The build also takes moving
//! boxes (a box at each end of a segment, the cost the sum of both ends' areas, so a
//! split is good over the whole segment); over the middle segment's moving boxes the
//! `trace` bench's motion tree built 12% slower and traced no faster than over the
//! middle key's, which are half the bytes to move per level. The boxes at every key are
//! then computed for that topology (one pass from the leaves up per key, where a
//! build is a sweep per level: on the 20k-hair fixture, when each segment had its
//! own tree, reusing one topology cut a regular frame's preparation from 3.7 to 2.0
//! s, its shadow rays' time unchanged). Areas are summed in double precision
//! (huge coordinates must not overflow). The build moves each triangle's bounds and
//! centroid with its id (in SIMD lanes), so every level reads them in order, bins
//! subsets of more than 1024 triangles along their widest centroid axis only, and
//! those of 2^17 or more in parallel chunks (bins are sums: the tree does not
//! depend on the chunking). The binary tree is then collapsed into
//! eight-wide nodes, choosing which binary nodes become wide ones so that their
//! summed surface area is least (Ylitie, Karras and Laine, "Efficient Incoherent
//! Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017), whose child
//! boxes are stored as structure-of-arrays planes, so one node visit tests eight
//! boxes as two groups of four with SIMD `Vec4` arithmetic: fewer, larger nodes
//! mean fewer dependent cache misses on the way down, which is what a shadow ray
//! mostly waits for. A leaf is one *packet* of up to four
//! triangles, also structure of arrays, tested in one go, stored at every key.
//! Keys' boxes are computed in parallel, and so are large subtrees (rayon).
//! Past a binary depth of 200 the build splits at the object median, so trees
//! stay shallow enough for any input.
//!
//! # Traversal
//!
//! Closest-hit queries visit children nearest entry first (the others pushed
//! farthest first), shrink the interval as they go and skip popped subtrees that
//! begin beyond the nearest hit; occlusion queries stop at the first hit and skip
//! the sort, whose unpredictable branches cost more than the order saves. The
//! stack is 64 entries in place with a growable spill, so a deep tree is slower,
//! never wrong. Zero direction components become
//! `±1e-30` in the slab test, so `(plane - origin) / direction` is never
//! `0 * inf = NaN`, and each slab interval's far end is widened by `2 gamma(3)`
//! (Pharr, Jakob, Humphreys, *Physically Based Rendering*, 4th ed., 6.8.2).
//!
//! Triangles are tested with the **watertight** algorithm of Woop, Benthin and
//! Wald ("Watertight Ray/Triangle Intersection", JCGT 2013): the ray is sheared to
//! `+z` and edge functions are evaluated in 2D, recomputed in double precision when
//! one is exactly zero, so a ray through a shared edge or vertex hits at least one
//! of the triangles that share it. The four-lane packet test is the same
//! arithmetic lane by lane (lanes exactly on an edge go through the scalar test),
//! so the hierarchy agrees to the bit with [`Ray::intersect_triangle`] on
//! [`MotionTriangles::triangle_at`]. Edges count as inside. Nothing is ignored: a
//! shadow ray leaving a surface must start past it (`t_min` or an offset origin),
//! so the answer never depends on which triangle asked.
//!
//! ```
//! use glam::Vec3;
//! use streak_trace::{Bvh, MotionTriangles, Ray};
//!
//! // A unit triangle in the plane z = 0 that slides +2 along x over the shutter:
//! // two keys, three vertices.
//! let start = [Vec3::ZERO, Vec3::X, Vec3::Y];
//! let positions: Vec<Vec3> = start.iter().chain(&start.map(|p| p + 2.0 * Vec3::X)).copied().collect();
//! let geometry = MotionTriangles::new(2, 3, positions, vec![[0, 1, 2]])?;
//! let bvh = Bvh::build(geometry);
//!
//! // A ray down through (0.25, 0.25): blocked at the shutter's open, clear at its close.
//! let down = |time| Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.0, f32::INFINITY, time);
//! assert!(bvh.occluded(&down(0.0)));
//! assert!(!bvh.occluded(&down(1.0)));
//! let hit = bvh.closest_hit(&down(0.0)).expect("hit");
//! assert_eq!((hit.triangle, hit.t), (0, 1.0));
//! # Ok::<(), streak_trace::TraceError>(())
//! ```

mod build;
mod bvh;
mod geometry;
mod ray;

pub use bvh::Bvh;
pub use geometry::{MAX_TRIANGLES, MotionTriangles};
pub use ray::{Hit, Ray};

/// Geometry that cannot be traced.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TraceError {
    /// Geometry needs at least one key time.
    #[error("geometry needs at least one key time")]
    NoKeys,
    /// The position array does not hold `key_count * vertex_count` positions.
    #[error("{found} positions for {key_count} keys of {vertex_count} vertices")]
    PositionCount { key_count: usize, vertex_count: usize, found: usize },
    /// A triangle names a vertex that does not exist.
    #[error("triangle {triangle}: vertex index {index} out of range for {vertex_count} vertices")]
    IndexOutOfRange { triangle: usize, index: u32, vertex_count: usize },
    /// More triangles than a hierarchy can address.
    #[error("{count} triangles: at most {max} are supported")]
    TooManyTriangles { count: usize, max: usize },
}

#[cfg(test)]
mod tests_support {
    /// A float in [0, 1) from two integers, for fixed pseudo-random test inputs.
    pub fn unit(i: u32, d: u32) -> f32 {
        let mut x = i.wrapping_mul(0x9e37_79b9) ^ d.wrapping_mul(0x85eb_ca6b).wrapping_add(0x632b_e5ab);
        x ^= x >> 16;
        x = x.wrapping_mul(0x7feb_352d);
        x ^= x >> 15;
        x = x.wrapping_mul(0x846c_a68b);
        x ^= x >> 16;
        (x >> 8) as f32 / (1u32 << 24) as f32
    }
}
