//! Shadow rays through `streak-trace`: a motion BVH over the world-space vertex
//! paths for rays at a sample's own time (regular shading), and an ordinary tight
//! BVH of the triangles at the undersampled shading moment.
//!
//! The motion BVH's geometry is the world keys of [`Prepared::world_frames`]:
//! vertices move linearly between them, exactly as regular shading places its
//! shading points, so a shading point lies on the surface its own rays see.

use crate::prepare::Prepared;
use glam::Vec3;
use std::cell::Cell;
use streak_trace::{Bvh, MotionTriangles, Ray};

/// The moments at which shading happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Moment {
    /// A sample's own time, as a shutter fraction (regular shading).
    Time(f32),
    /// An undersampled shading moment (of [`Prepared::shade_times`]).
    Shade(usize),
}

/// Shadow rays traced by one bucket, and the thread-seconds they took: one ray in
/// [`RayCounter::TIMED_EVERY`] is timed and the total scaled from those (reading
/// the clock twice per ray was 1.5% of a regular frame in `perf`, as much as a
/// tenth of what it measured).
#[derive(Debug, Default)]
pub(crate) struct RayCounter {
    pub count: Cell<u64>,
    /// Rays timed, and the seconds they took.
    timed: Cell<u64>,
    timed_seconds: Cell<f64>,
}

impl RayCounter {
    /// Every this many rays, one is timed.
    const TIMED_EVERY: u64 = 8;

    /// Counts one ray, traced by `trace`, timing it if its turn has come.
    pub fn trace<R>(&self, trace: impl FnOnce() -> R) -> R {
        let n = self.count.get();
        self.count.set(n + 1);
        if !n.is_multiple_of(Self::TIMED_EVERY) {
            return trace();
        }
        let clock = std::time::Instant::now();
        let r = trace();
        self.timed_seconds.set(self.timed_seconds.get() + clock.elapsed().as_secs_f64());
        self.timed.set(self.timed.get() + 1);
        r
    }

    /// The thread-seconds of all the rays counted, estimated from the timed ones.
    pub fn seconds(&self) -> f64 {
        match self.timed.get() {
            0 => 0.0,
            t => self.timed_seconds.get() * self.count.get() as f64 / t as f64,
        }
    }
}

/// What the shadow hierarchy is built from: the scene's triangles (global vertex
/// ids from each mesh's offset) and its meshes at the world keys and at the shading
/// moment, apart from the rest of [`Prepared`] so that it can be built while the
/// rest is prepared.
pub(crate) struct ShadowInputs<'a, 's> {
    pub scene: &'s streak_scene::Scene,
    pub triangles: std::sync::Arc<[crate::prepare::Triangle]>,
    /// Per mesh, its first global vertex.
    pub vertex_offset: Vec<u32>,
    pub world_frames: &'a [Vec<crate::prepare::MeshFrame<'s>>],
    /// `[moment][mesh]`, as [`Prepared::shade_frames`].
    pub shade_frames: &'a [Vec<crate::prepare::MeshFrame<'s>>],
}

/// The hierarchies shadow rays use: one over the shutter, for rays at their own
/// times (regular shading), or one per undersampled shading moment (an ordinary
/// tight tree of the triangles at that moment: cheaper per ray than the motion
/// tree at any time).
#[derive(Debug)]
pub(crate) struct ShadowBvh {
    trees: Vec<Bvh>,
    /// Per scene triangle, its place in the trees' leaf order (they share one
    /// topology): shading in this order sends consecutive rays from neighbouring
    /// points. Triangles the trees leave out come last.
    pub rank: Vec<u32>,
    /// Rays start this far from the surface (along the normal and the ray), against
    /// self-intersection: a millionth of the scene's extent.
    pub epsilon: f32,
}

impl ShadowBvh {
    /// Builds what the shading mode needs: the motion hierarchy for regular shading,
    /// the moments' for undersampled.
    ///
    /// # Errors
    /// Geometry the hierarchy cannot hold (more than `streak_trace::MAX_TRIANGLES`).
    pub fn build(inputs: &ShadowInputs<'_, '_>, regular: bool) -> Result<Self, streak_trace::TraceError> {
        let scene = inputs.scene;
        let vertex_count = scene.vertex_count();
        let triangles: Vec<[u32; 3]> = inputs
            .triangles
            .iter()
            .map(|t| {
                let base = inputs.vertex_offset.get(t.mesh as usize).copied().unwrap_or(0);
                t.vertices.map(|v| base + v)
            })
            .collect();
        let triangles_len = triangles.len();
        let positions_at = |frames: &[&crate::prepare::MeshFrame<'_>], out: &mut Vec<Vec3>| {
            for (m, f) in frames.iter().enumerate() {
                for v in 0..scene.meshes[m].points.len() {
                    out.push(f.world_from_object.transform_point3(f.points.eval(v)));
                }
            }
        };
        let mut extent = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        let mut grow = |p: &[Vec3]| {
            for q in p.iter().filter(|q| q.is_finite()) {
                extent = (extent.0.min(*q), extent.1.max(*q));
            }
        };
        let mut trees = Vec::new();
        if regular {
            let keys = inputs.world_frames.first().map_or(1, Vec::len);
            let mut positions = Vec::with_capacity(keys * vertex_count);
            for k in 0..keys {
                let frames: Vec<_> = inputs.world_frames.iter().map(|f| &f[k.min(f.len() - 1)]).collect();
                positions_at(&frames, &mut positions);
            }
            grow(&positions);
            trees.push(Bvh::build(MotionTriangles::new(keys, vertex_count, positions, triangles)?));
        } else {
            let mut positions = Vec::with_capacity(inputs.shade_frames.len() * vertex_count);
            for moment in inputs.shade_frames {
                positions_at(&moment.iter().collect::<Vec<_>>(), &mut positions);
            }
            grow(&positions);
            let geometry = MotionTriangles::new(inputs.shade_frames.len(), vertex_count, positions, triangles)?;
            trees = if inputs.shade_frames.len() == 1 {
                vec![Bvh::build(geometry)]
            } else {
                // The moments' trees of one topology: one build, then a pass per
                // moment (a build per moment made the preparation grow by about
                // 0.12 s a moment on `fur_ball_lit`).
                Bvh::build_moments(&geometry)?
            };
        }
        let size = if extent.0.x <= extent.1.x { (extent.1 - extent.0).max_element() } else { 0.0 };
        let mut rank = vec![u32::MAX; triangles_len];
        let mut placed = 0u32;
        for id in trees.first().into_iter().flat_map(Bvh::leaf_order) {
            if let Some(r) = rank.get_mut(id as usize) {
                *r = placed;
                placed += 1;
            }
        }
        // The triangles left out after the others, in id order (each its own place,
        // so a triangle's samples stay together).
        for (id, r) in rank.iter_mut().enumerate().filter(|(_, r)| **r == u32::MAX) {
            *r = placed.saturating_add(id as u32);
        }
        Ok(Self { trees, rank, epsilon: 1e-6 * size.max(1e-3) })
    }

    /// Bytes the hierarchies hold, with the leaf ranks.
    pub fn bytes(&self) -> usize {
        self.trees.iter().map(Bvh::bytes).sum::<usize>() + self.rank.capacity() * size_of::<u32>()
    }
}

/// The renderer's [`streak_shade::Occlusion`] for one shading point.
pub(crate) struct ShadowQuery<'a, 'p> {
    pub bvh: &'a ShadowBvh,
    pub moment: Moment,
    /// The triangle the point belongs to, when only it does (a shared node's rays
    /// ignore nothing, so that they do not depend on which triangle asked).
    pub ignore: Option<u32>,
    /// The point's shading normal: rays start off the surface on the light's side.
    pub normal: Vec3,
    pub rays: &'a RayCounter,
    /// For cutouts: crossings where a cutout is absent do not block.
    pub prepared: &'a Prepared<'p>,
}

impl streak_shade::Occlusion for ShadowQuery<'_, '_> {
    fn occluded(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        self.rays.trace(|| self.trace(origin, direction, distance))
    }
}

impl ShadowQuery<'_, '_> {
    fn trace(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool {
        // A tree at one moment ignores the ray's time.
        let (tree, time) = match self.moment {
            Moment::Time(u) => (&self.bvh.trees[0], u),
            Moment::Shade(k) => (&self.bvh.trees[k], 0.0),
        };
        let e = self.bvh.epsilon;
        let side = if self.normal.dot(direction) < 0.0 { -self.normal } else { self.normal };
        let ray = Ray::new(origin + side * e, direction, e, distance - e, time);
        match self.ignore {
            _ if self.prepared.cutouts => tree.occluded_where(&ray, |id, b| {
                Some(id) != self.ignore && self.prepared.triangle_coverage(id).is_none_or(|c| c.blocks(b))
            }),
            Some(tri) => tree.occluded_ignoring(&ray, tri),
            None => tree.occluded(&ray),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::RayCounter;

    #[test]
    fn every_ray_is_counted_and_one_in_eight_timed() {
        let rays = RayCounter::default();
        assert_eq!(rays.seconds(), 0.0, "nothing traced, nothing timed");
        for i in 0..20u32 {
            assert_eq!(rays.trace(|| i * 2), i * 2, "the trace's answer passes through");
        }
        assert_eq!(rays.count.get(), 20);
        // Rays 0, 8 and 16.
        assert_eq!(rays.timed.get(), 3);
        let per_timed = rays.timed_seconds.get() / 3.0;
        assert!((rays.seconds() - per_timed * 20.0).abs() <= 1e-12, "scaled to every ray");
    }
}
