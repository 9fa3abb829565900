//! Per-frame preparation: the moments of the shutter, each mesh at each of them,
//! pre-linearized vertex paths, and motion-bounds binning of triangles to buckets.
//!
//! The shutter is cut into `T` time slices. Vertex paths are evaluated at the
//! `T + 1` slice *boundaries* (the raster keys): over slice `k` a vertex moves
//! linearly from key `k` to key `k + 1`, and every sample sees it at its own time in
//! between. Shading and shadow rays use world-space positions at the world keys
//! (at most [`MAX_WORLD_SEGMENTS`] + 1 uniformly spaced moments), lerped likewise.

use crate::RenderOptions;
use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use std::sync::Arc;
use streak_raster::{BucketGrid, LinearVertex, Projection};
use streak_scene::{Camera, Input, Mesh, Scene};
use streak_trajectory::PointEvaluator;

/// A textured mesh's scale at the shading moment: `st` units per world unit
/// (isotropic: the square root of `st` area over world area, summed over its
/// triangles) and the mean world area of its triangles.
///
/// A frame-cache node on a shared vertex or edge belongs to no one triangle, and
/// its colour must not depend on which triangle shades it: its texture footprint
/// comes from these, not from the asking triangle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct TexelScale {
    pub st_per_world: f32,
    pub mean_area: f32,
}

/// One mesh at one moment.
#[derive(Debug, Clone)]
pub(crate) struct MeshFrame<'s> {
    pub points: PointEvaluator<'s>,
    pub normals: Option<PointEvaluator<'s>>,
    pub tangents: Option<PointEvaluator<'s>>,
    /// Material inputs given per vertex (they do not move).
    pub inputs: &'s [streak_scene::VertexInput],
    /// Ribbons: each vertex's place across the fibre, -1 to 1.
    pub across: Option<&'s [f32]>,
    /// Normal-mapped meshes: each vertex's texture tangent and bitangent sign, in
    /// object space ([`st_tangents`]).
    pub st_tangents: Option<Arc<[Vec4]>>,
    pub world_from_object: Mat4,
    /// Inverse transpose of the upper 3x3, for normals.
    pub normal_from_object: Mat3,
    pub camera_from_object: Mat4,
    /// The eye, in world space, at this moment.
    pub eye: Vec3,
}

impl<'s> MeshFrame<'s> {
    fn new(mesh: &'s Mesh, st_tangents: Option<Arc<[Vec4]>>, camera: &Camera, frame: f64, camera_time: f64) -> Self {
        // `motion:blurScale` scales the prim's own motion about the frame.
        let time = frame + (camera_time - frame) * f64::from(mesh.blur_scale);
        let world_from_camera = camera.world_from_camera.eval(camera_time);
        let world_from_object = mesh.world_from_object.eval(time);
        let m3 = Mat3::from_mat4(world_from_object);
        let normal_from_object = if m3.determinant().abs() > f32::MIN_POSITIVE { m3.inverse().transpose() } else { m3 };
        Self {
            points: mesh.points.evaluator(time),
            normals: mesh.normals.as_ref().map(|n| n.evaluator(time)),
            tangents: mesh.tangents.as_ref().map(|t| t.evaluator(time)),
            inputs: &mesh.inputs,
            across: mesh.across.as_deref(),
            st_tangents,
            world_from_object,
            normal_from_object,
            camera_from_object: world_from_camera.inverse() * world_from_object,
            eye: world_from_camera.transform_point3(Vec3::ZERO),
        }
    }
}

/// The per-vertex texture tangents of a mesh whose material has a normal map
/// (UsdPreviewSurface `normal` from a texture, a primvar or a constant other than
/// `(0, 0, 1)`) and that has `st`: MikkTSpace-like vertex tangents
/// ([`streak_scene::vertex_tangents`]) of the object-space points and normals at
/// the frame. They are computed once per frame and move with the object's
/// transform; a deforming mesh keeps the frame's tangents, made orthogonal to the
/// moving normal where it is shaded. Every triangle sharing a vertex sees the same
/// tangent there, so the frame cache's shared vertex and edge nodes shade alike
/// from whichever triangle asks, and regular samples interpolate the same frame.
fn st_tangents(scene: &Scene, mesh: &Mesh) -> Option<Arc<[Vec4]>> {
    let material = scene.materials.get(mesh.material)?;
    let textures = scene.textures.get(mesh.material).map_or(&[][..], Vec::as_slice);
    let mapped = material.normal != Vec3::Z
        || textures.iter().any(|t| t.input == Input::Normal)
        || mesh.inputs.iter().any(|i| i.input == Input::Normal);
    if !mapped {
        return None;
    }
    let st = mesh.inputs.iter().find(|i| i.input == Input::St)?;
    let st: Vec<Vec2> = st.values.iter().map(|v| v.truncate()).collect();
    let points = mesh.points.evaluator(scene.frame);
    let p: Vec<Vec3> = (0..mesh.points.len()).map(|v| points.eval(v)).collect();
    let normals = mesh.normals.as_ref().map(|n| {
        let e = n.evaluator(scene.frame);
        (0..n.len()).map(|v| e.eval(v)).collect::<Vec<Vec3>>()
    });
    Some(streak_scene::vertex_tangents(&p, normals.as_deref(), &mesh.triangles, &st).into())
}

/// A triangle of the scene: its mesh and the mesh's vertex indices.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Triangle {
    pub mesh: u32,
    pub vertices: [u32; 3],
}

/// The finest level a shading rate asks for: 2^15 segments per edge, the finest
/// the frame cache's node keys name exactly.
pub(crate) const FINEST_LEVEL: u8 = 16;

/// The most linear segments of the world-space paths that shading and shadow rays
/// use (memory grows with them, never with the slice count beyond this).
pub(crate) const MAX_WORLD_SEGMENTS: u32 = 4;

/// A knot of a linearized raster-space path: key index and position (x, y, depth).
#[derive(Debug, Clone, Copy)]
struct Knot {
    slice: u32,
    position: Vec3,
    /// Change of position per slice until the next knot (zero at the last one), so
    /// that a position between knots is one multiply-add.
    step: Vec3,
}

impl Knot {
    /// The position at key `k`, on or after the knot's (before the next knot).
    #[inline]
    fn at(&self, k: u32) -> Vec3 {
        self.position + self.step * k.saturating_sub(self.slice) as f32
    }
}

/// Whether the raster box `lo..hi` (pixels) misses every pixel of `region`.
pub(crate) fn misses(region: streak_raster::Rect, lo: Vec2, hi: Vec2) -> bool {
    hi.x < region.x0 as f32 || hi.y < region.y0 as f32 || lo.x >= region.x1 as f32 || lo.y >= region.y1 as f32
}

/// Everything the buckets share.
#[derive(Debug)]
pub(crate) struct Prepared<'s> {
    pub scene: &'s Scene,
    pub projection: Projection,
    pub grid: BucketGrid,
    slices: u32,
    /// Raster keys: `slices + 1` with motion, else 1.
    keys: u32,
    /// `frames[mesh][key]`, at the slice boundaries.
    pub frames: Vec<Vec<MeshFrame<'s>>>,
    /// `world_frames[mesh][key]`, at the world keys (uniformly spaced over the
    /// shutter; one without motion).
    pub world_frames: Vec<Vec<MeshFrame<'s>>>,
    /// Per global vertex: whether its raster position is the same at every key.
    still: Vec<bool>,
    /// `shade_frames[moment][mesh]`: each mesh at each undersampled shading moment
    /// (one, at `--shade-time`, unless [`crate::RenderOptions::shade_moments`] asks
    /// for more), whose shutter fractions are `shade_times`.
    pub shade_frames: Vec<Vec<MeshFrame<'s>>>,
    pub shade_times: Vec<f32>,
    pub triangles: std::sync::Arc<[Triangle]>,
    /// First global vertex of each mesh.
    vertex_offset: Vec<u32>,
    /// Whether each mesh's vertex paths are linearized.
    linear: Vec<bool>,
    /// The knots of the linearized vertex paths, in the chunks of [`KNOT_RUN`]
    /// vertices of one mesh they were fitted in (see [`Self::knots_of`]). Kept
    /// where the threads wrote them: copying them into one array cost 0.07 s of
    /// serial time on `fur_ball_20k` (60 MB of fresh pages), about a sixth of its
    /// prepare time.
    knot_chunks: Vec<Vec<Knot>>,
    /// Per mesh, the index of its first chunk.
    first_chunk: Vec<u32>,
    /// Per global vertex, where its knots end in its chunk (they start where the
    /// previous vertex's end, or at 0 for a chunk's first vertex).
    knot_end: Vec<u32>,
    /// Triangle ids per bucket, ascending.
    pub bins: Vec<Vec<u32>>,
    /// Per bucket, per binned triangle, the first and last slice (key segment) in
    /// which its corners' box can reach the bucket's padded region: its runs outside
    /// them see nothing there and are not built.
    pub bin_slices: Vec<Vec<[u16; 2]>>,
    /// Per triangle, its undersampling level (from the shading rate, or the fixed
    /// level for every triangle).
    pub levels: Vec<streak_subdiv::Level>,
    /// With a shading rate: per triangle, its raster-space area (pixels) at the
    /// shading moment, and its level uncapped (up to [`FINEST_LEVEL`], which the
    /// frame cache shades lazily beyond the subdivision tables' level 8).
    pub areas: Vec<f32>,
    pub fine_levels: Vec<u8>,
    /// Per triangle, the ids of its edges `v0 v1`, `v1 v2`, `v2 v0` (shared with
    /// the neighbour across each); filled for the frame-wide shading cache.
    pub edges: Vec<[u32; 3]>,
    /// Shadow rays, when any light casts shadows and they are enabled.
    pub shadows: Option<crate::shadow::ShadowBvh>,
    /// The seed of every random number, and the samples per light with extent.
    pub seed: u32,
    pub light_samples: u32,
    /// When lights move: every light at each world key, and at each shading moment
    /// (both empty when none moves: `lights` is right at every moment).
    light_keys: Vec<Vec<streak_shade::Light>>,
    shade_lights: Vec<Vec<streak_shade::Light>>,
    /// The scene's lights and its headlight, placed with the camera at the middle
    /// of the shutter (so the headlight follows the camera from frame to frame).
    pub lights: Vec<streak_shade::Light>,
    /// The extent, in pixels, of what one undersampled shading point stands for:
    /// the shading rate, or (`None`) a fixed level's subtriangle, measured per
    /// triangle. Texture lookups filter over it.
    pub shading_footprint: Option<f32>,
    /// Segments per edge of a fixed level's subtriangles.
    pub fixed_segments: u32,
    /// Undersampled: per textured mesh with `st`, its texture density and mean
    /// triangle at the shading moment, for the nodes no single triangle owns.
    pub texel_scales: Vec<Option<TexelScale>>,
    /// Per mesh, what decides its coverage beyond corner opacities (cutouts,
    /// textured opacity); `None` for most.
    pub coverage: Vec<Option<crate::coverage::MeshCoverage<'s>>>,
    /// Whether any mesh is a cutout (then shadow rays test their crossings).
    pub cutouts: bool,
}

impl<'s> Prepared<'s> {
    ///
    /// # Errors
    /// A scene too large for the shadow-ray hierarchy.
    pub fn new(scene: &'s Scene, options: &RenderOptions) -> Result<Self, crate::RenderError> {
        let camera = scene.camera.clone().unwrap_or_else(|| scene.framing_camera());
        // The scene's camera conformed to the image as its RenderSettings say.
        let projection = Projection::from_lens(
            options.width,
            options.height,
            &camera.lens(),
            scene.aspect_ratio_conform_policy,
            scene.pixel_aspect_ratio,
        )
        .expect("Scene::validate and check_options refuse every lens, pixel aspect and resolution from_lens does");
        let motion = options.motion && scene.motion_blur;
        // Without motion every slice would be the same moment: one slice gives the
        // identical image (sample positions do not depend on the slice count).
        let slices = if motion { options.time_slices } else { 1 };
        let keys = if motion { slices + 1 } else { 1 };
        let world_keys = if motion { slices.min(MAX_WORLD_SEGMENTS) + 1 } else { 1 };
        let camera_time = |u: f32| if motion { camera.shutter_time(scene.frame, f64::from(u)) } else { scene.frame };
        let tangents: Vec<Option<Arc<[Vec4]>>> = scene.meshes.iter().map(|m| st_tangents(scene, m)).collect();
        let frames_at = |count: u32, shading: bool| -> Vec<Vec<MeshFrame<'s>>> {
            scene
                .meshes
                .iter()
                .zip(&tangents)
                .map(|(m, t)| {
                    let t = t.clone().filter(|_| shading);
                    (0..count)
                        .map(|k| MeshFrame::new(m, t.clone(), &camera, scene.frame, camera_time(key_time(k, count))))
                        .collect()
                })
                .collect()
        };
        let frames = frames_at(keys, false);
        let world_frames = frames_at(world_keys, true);
        let shade_times: Vec<f32> = match options.shade_moments {
            // The middles of `k` equal parts of the shutter: a sample is never
            // farther than half a part from a moment. (Moments at open and close
            // instead, a part apart: 30.91 dB against 31.81 at k = 2 and 32.07
            // against 32.45 at 3 on `fur_ball_lit`.)
            k if k > 1 && motion && options.shading == crate::ShadingMode::Undersampled => {
                (0..k).map(|i| (i as f32 + 0.5) / k as f32).collect()
            }
            _ => vec![options.shade_time.fraction()],
        };
        let shade_frames = shade_times
            .iter()
            .map(|&u| {
                let time = camera_time(u);
                let frame = |(m, t): (&'s streak_scene::Mesh, &Option<Arc<[Vec4]>>)| {
                    MeshFrame::new(m, t.clone(), &camera, scene.frame, time)
                };
                scene.meshes.iter().zip(&tangents).map(frame).collect()
            })
            .collect();
        let coverage = scene.meshes.iter().map(|m| crate::coverage::MeshCoverage::of(scene, m)).collect();

        let mut triangles = Vec::with_capacity(scene.triangle_count());
        let mut vertex_offset = Vec::with_capacity(scene.meshes.len());
        let mut total_vertices = 0u32;
        for (mi, m) in scene.meshes.iter().enumerate() {
            vertex_offset.push(total_vertices);
            total_vertices += m.points.len() as u32;
            triangles.extend(m.triangles.iter().map(|&vertices| Triangle { mesh: mi as u32, vertices }));
        }

        let grid = BucketGrid::new(options.width, options.height, options.bucket_size);
        let mut prepared = Self {
            scene,
            projection,
            grid,
            slices,
            keys,
            frames,
            world_frames,
            still: Vec::new(),
            shade_frames,
            shade_times,
            triangles: triangles.into(),
            vertex_offset,
            linear: vec![false; scene.meshes.len()],
            knot_chunks: Vec::new(),
            first_chunk: Vec::new(),
            knot_end: Vec::new(),
            bins: vec![Vec::new(); grid.len()],
            bin_slices: vec![Vec::new(); grid.len()],
            edges: Vec::new(),
            levels: Vec::new(),
            areas: Vec::new(),
            fine_levels: Vec::new(),
            shadows: None,
            seed: options.seed,
            light_samples: options.light_samples,
            light_keys: Vec::new(),
            shade_lights: Vec::new(),
            lights: scene.lights_at(&camera, camera_time(0.5)),
            shading_footprint: options.shading_rate,
            texel_scales: Vec::new(),
            fixed_segments: options.level.segments().max(1),
            cutouts: false,
            coverage,
        };
        prepared.cutouts = prepared.coverage.iter().flatten().any(|c| c.is_cutout());
        if !scene.light_motion.is_empty() && motion {
            let place = |t: f64| {
                let mut lights = scene.lights.clone();
                for (index, local, world) in &scene.light_motion {
                    if let Some(slot) = lights.get_mut(*index) {
                        *slot = local.transformed(world.eval(t));
                    }
                }
                lights.extend(scene.headlight.map(|h| h.light(&camera, t)));
                lights
            };
            prepared.light_keys = (0..world_keys).map(|k| place(camera_time(key_time(k, world_keys)))).collect();
            prepared.shade_lights = prepared.shade_times.iter().map(|&u| place(camera_time(u))).collect();
        }
        if options.shading == crate::ShadingMode::Undersampled && options.cache == crate::CacheScope::Frame {
            prepared.number_edges();
        }
        if options.shading == crate::ShadingMode::Undersampled {
            match options.shading_rate {
                Some(rate) => {
                    (prepared.fine_levels, prepared.areas) = prepared.auto_levels(rate);
                    let table = |k: u8| streak_subdiv::Level::new(k.min(streak_subdiv::MAX_LEVEL));
                    prepared.levels =
                        prepared.fine_levels.iter().map(|&k| table(k).unwrap_or(streak_subdiv::Level::MAX)).collect();
                }
                None => prepared.levels = vec![options.level; prepared.triangles.len()],
            }
        }
        if options.shading == crate::ShadingMode::Undersampled {
            prepared.texel_scales = prepared.texel_scales();
        }
        // The shadow hierarchy needs only the scene at the world keys (or the shading
        // moment), so it is built while the raster paths are linearized and binned:
        // both have serial stretches, which the other fills.
        let shadows = options.shadows && prepared.lights.iter().any(streak_shade::Light::casts_shadows);
        let world_frames = std::mem::take(&mut prepared.world_frames);
        let shade_frames = std::mem::take(&mut prepared.shade_frames);
        let inputs = crate::shadow::ShadowInputs {
            scene,
            triangles: std::sync::Arc::clone(&prepared.triangles),
            vertex_offset: prepared.vertex_offset.clone(),
            world_frames: &world_frames,
            shade_frames: &shade_frames,
        };
        let regular = options.shading == crate::ShadingMode::Regular;
        let (tree, ()) = rayon::join(
            || shadows.then(|| crate::shadow::ShadowBvh::build(&inputs, regular)).transpose(),
            || {
                let bounds = prepared.linearize_and_bound(options.motion_tolerance);
                prepared.bin(&bounds, options.filter.radius, options.filter.margin());
            },
        );
        prepared.world_frames = world_frames;
        prepared.shade_frames = shade_frames;
        prepared.shadows = tree?;
        Ok(prepared)
    }

    pub fn slices(&self) -> u32 {
        self.slices
    }

    /// Each triangle's level for a shading rate of `rate` pixels: the coarsest whose
    /// subtriangle edges are at most `rate` long in raster space at the shading
    /// moment, up to [`FINEST_LEVEL`]. A triangle no longer than the
    /// rate, or no wider (its smallest altitude: a hair ribbon's triangles), is
    /// shaded at its vertices: level 1 (three nodes, shared with its neighbours)
    /// when its mesh is smooth, level 0 (one flat node) when it is faceted. Regular
    /// subdivision cannot refine a sliver along its length alone: level `k` would
    /// spend `n^2` nodes for `n` along it.
    fn auto_levels(&self, rate: f32) -> (Vec<u8>, Vec<f32>) {
        let mut areas = Vec::with_capacity(self.triangles.len());
        let levels = self
            .triangles
            .iter()
            .map(|t| {
                let f = &self.level_frames()[t.mesh as usize];
                let smooth = self.scene.meshes[t.mesh as usize].normals.is_some();
                let corners = t
                    .vertices
                    .map(|v| self.projection.project(f.camera_from_object.transform_point3(f.points.eval(v as usize))));
                let (longest, width) = match corners {
                    [Some(a), Some(b), Some(c)] => {
                        let d = |p: Vec3, q: Vec3| (p.truncate() - q.truncate()).length();
                        let longest = d(a, b).max(d(b, c)).max(d(c, a));
                        let area2 = (b - a).truncate().perp_dot((c - a).truncate()).abs();
                        areas.push(0.5 * area2);
                        (longest, if longest > 0.0 { area2 / longest } else { 0.0 })
                    }
                    // Partly outside the depth range at the shading moment: as fine as allowed.
                    _ => {
                        areas.push(f32::INFINITY);
                        (f32::INFINITY, f32::INFINITY)
                    }
                };
                if longest <= rate || width <= rate {
                    return u8::from(smooth);
                }
                // n segments per edge at level k >= 1 is 2^(k-1).
                let segments = (longest / rate).ceil();
                let k = if segments.is_finite() { 1 + segments.log2().ceil() as u32 } else { u32::MAX };
                k.min(u32::from(FINEST_LEVEL)) as u8
            })
            .collect();
        (levels, areas)
    }

    /// Per mesh whose material reads textures and that has `st`: its [`TexelScale`]
    /// at the shading moment.
    fn texel_scales(&self) -> Vec<Option<TexelScale>> {
        // Per mesh: its `st` when its material reads textures.
        let st: Vec<Option<&[Vec3]>> = self
            .scene
            .meshes
            .iter()
            .map(|mesh| {
                let textured = self.scene.textures.get(mesh.material).is_some_and(|t| !t.is_empty());
                let st = mesh.inputs.iter().find(|i| i.input == Input::St).map(|i| i.values.as_slice());
                st.filter(|_| textured)
            })
            .collect();
        // Per mesh: st area, world area, triangles.
        let mut sums = vec![(0f64, 0f64, 0u32); self.scene.meshes.len()];
        for t in self.triangles.iter() {
            let m = t.mesh as usize;
            let Some(st) = st[m] else { continue };
            let f = &self.level_frames()[m];
            let p = t.vertices.map(|v| f.world_from_object.transform_point3(f.points.eval(v as usize)));
            let s = t.vertices.map(|v| st.get(v as usize).map_or(glam::Vec2::ZERO, |x| x.truncate()));
            let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
            if area.is_finite() && area > 0.0 {
                let sum = &mut sums[m];
                sum.0 += f64::from(0.5 * (s[1] - s[0]).perp_dot(s[2] - s[0]).abs());
                sum.1 += f64::from(area);
                sum.2 += 1;
            }
        }
        sums.into_iter()
            .map(|(st_area, world_area, count)| {
                (count > 0 && world_area > 0.0).then(|| TexelScale {
                    st_per_world: (st_area / world_area).sqrt() as f32,
                    mean_area: (world_area / f64::from(count)) as f32,
                })
            })
            .collect()
    }

    /// Numbers the edges of every triangle: an edge shared by two triangles (the
    /// same two vertices of one mesh) gets one id, in the order of first appearance
    /// (triangle by triangle, edges `ab`, `bc`, `ca`). Each edge is filed under its
    /// lower vertex, whose few edges are searched in place, where a hash map of every
    /// edge took 45 ms on `fur_ball_20k`.
    fn number_edges(&mut self) {
        let vertices = self.scene.vertex_count();
        let corners = |t: &Triangle| {
            let base = self.vertex_offset[t.mesh as usize];
            let [a, b, c] = t.vertices.map(|v| base + v);
            [(a, b), (b, c), (c, a)].map(|(p, q)| (p.min(q), p.max(q)))
        };
        // Per lower vertex, room for each edge filed under it: (higher vertex, id).
        let mut start = vec![0u32; vertices + 1];
        for t in self.triangles.iter() {
            for (p, _) in corners(t) {
                start[p as usize + 1] += 1;
            }
        }
        for v in 0..vertices {
            start[v + 1] += start[v];
        }
        let mut filled = start.clone();
        let mut slots = vec![(0u32, 0u32); start[vertices] as usize];
        let mut next = 0u32;
        self.edges = self
            .triangles
            .iter()
            .map(|t| {
                corners(t).map(|(p, q)| {
                    let (first, end) = (start[p as usize] as usize, filled[p as usize] as usize);
                    if let Some(&(_, id)) = slots[first..end].iter().find(|(other, _)| *other == q) {
                        return id;
                    }
                    slots[end] = (q, next);
                    filled[p as usize] += 1;
                    next += 1;
                    next - 1
                })
            })
            .collect();
    }

    /// Raster keys: `slices + 1` with motion, else 1.
    pub fn keys(&self) -> u32 {
        self.keys
    }

    /// Whether global vertex `g` sits still in raster space over the whole shutter.
    #[inline]
    pub fn is_still(&self, g: usize) -> bool {
        self.still.get(g).copied().unwrap_or(false)
    }

    /// First global vertex of `mesh`.
    #[inline]
    pub fn vertex_offset(&self, mesh: usize) -> u32 {
        self.vertex_offset[mesh]
    }

    /// The pieces of vertex `v` of `mesh`'s raster path over the shutter that reach
    /// the slices `span` (first and last), into `out`: `(first key, last key,
    /// motion)`, each piece linear from its first key to its last, consecutive pieces
    /// sharing a key; `None` where the vertex leaves the depth range. Every triangle
    /// sharing the vertex gets the same pieces, so they compute the same position at
    /// any moment.
    pub fn vertex_pieces(&self, mesh: usize, v: u32, span: [u16; 2], out: &mut Vec<(u32, u32, Option<LinearVertex>)>) {
        out.clear();
        let last = self.keys - 1;
        if last == 0 {
            out.push((0, 0, self.position(mesh, v, 0).map(LinearVertex::still)));
            return;
        }
        let (first, end) = (u32::from(span[0]), u32::from(span[1]).saturating_add(1));
        let piece = |k0: u32, p0: Option<Vec3>, k1: u32, p1: Option<Vec3>| {
            let (t0, t1) = (key_time(k0, self.keys), key_time(k1, self.keys));
            let motion = p0.zip(p1).map(|(a, b)| {
                if a == b {
                    LinearVertex::still(a)
                } else {
                    LinearVertex { position: a, velocity: (b - a) / (t1 - t0), time: t0 }
                }
            });
            (k0, k1, motion)
        };
        if !self.linear[mesh] {
            let mut previous = self.exact_position(mesh, v, first.min(last - 1));
            for k in first.min(last - 1) + 1..=last.min(end) {
                let next = self.exact_position(mesh, v, k);
                out.push(piece(k - 1, previous, k, next));
                previous = next;
            }
            return;
        }
        let knots = self.knots_of(mesh, v);
        for w in knots.windows(2).filter(|w| w[1].slice > first && w[0].slice < end) {
            out.push(piece(w[0].slice, Some(w[0].position), w[1].slice, Some(w[1].position)));
        }
        if knots.len() < 2 {
            let p = knots.first().map(|k| k.position);
            out.push((0, last, p.map(LinearVertex::still)));
        }
    }

    /// The meshes at the shading moment that decides the undersampling levels and
    /// texture footprints: the only one, or the middle one of several (the later
    /// of the two middle ones for an even count).
    pub fn level_frames(&self) -> &[MeshFrame<'s>] {
        &self.shade_frames[self.shade_frames.len() / 2]
    }

    /// The shading moments around shutter fraction `u` for a node shaded at several:
    /// the one at or before `u` (the first before the first) and the weight of the
    /// next (0 with one moment; clamped to 0 and 1 before the first and after the
    /// last: there the nearest moment's colour holds).
    pub fn shade_moment_at(&self, u: f32) -> (usize, f32) {
        let count = self.shade_times.len();
        if count < 2 {
            return (0, 0.0);
        }
        let f = u.clamp(0.0, 1.0) * count as f32 - 0.5;
        let j = (f.max(0.0) as usize).min(count - 2);
        (j, (f - j as f32).clamp(0.0, 1.0))
    }

    /// The world-space corners (and normals, tangents, eye) of triangle `tri` at
    /// shutter fraction `u`, lerped between the two world keys around `u`: the
    /// geometry shadow rays see at that moment.
    pub fn world_frames_at(&self, mesh: usize, u: f32) -> (&MeshFrame<'s>, &MeshFrame<'s>, f32) {
        let frames = &self.world_frames[mesh];
        if frames.len() < 2 {
            return (&frames[0], &frames[0], 0.0);
        }
        let (j, f) = segment_at(u, frames.len());
        (&frames[j], &frames[j + 1], f)
    }

    /// The world segment (of every mesh: they have the same world keys) that
    /// shutter fraction `u` falls in, as [`Self::world_frames_at`] finds it.
    pub fn world_segment(&self, u: f32) -> usize {
        match self.world_frames.first() {
            Some(frames) if frames.len() >= 2 => segment_at(u, frames.len()).0,
            _ => 0,
        }
    }
    /// The lights at shutter fraction `u` (between the world keys, as the geometry
    /// that shading sees), or at the undersampled shading moment.
    pub fn lights_at(&self, moment: crate::shadow::Moment) -> std::borrow::Cow<'_, [streak_shade::Light]> {
        use std::borrow::Cow;
        match moment {
            _ if self.light_keys.is_empty() => Cow::Borrowed(&self.lights),
            crate::shadow::Moment::Shade(k) => Cow::Borrowed(&self.shade_lights[k]),
            crate::shadow::Moment::Time(u) => {
                let segments = (self.light_keys.len() - 1) as f32;
                if segments == 0.0 {
                    return Cow::Borrowed(&self.light_keys[0]);
                }
                let x = (u.clamp(0.0, 1.0) * segments).min(segments);
                let j = (x as usize).min(self.light_keys.len() - 2);
                let f = x - j as f32;
                let (a, b) = (&self.light_keys[j], &self.light_keys[j + 1]);
                Cow::Owned(a.iter().zip(b).map(|(a, b)| a.lerp(b, f)).collect())
            }
        }
    }

    /// Raster position and depth of vertex `v` of `mesh` at slice `k`, exactly.
    #[inline]
    fn exact_position(&self, mesh: usize, v: u32, k: u32) -> Option<Vec3> {
        self.projection.project(self.camera_position(mesh, v, k))
    }

    /// Camera-space position of vertex `v` of `mesh` at slice `k`.
    #[inline]
    fn camera_position(&self, mesh: usize, v: u32, k: u32) -> Vec3 {
        let f = &self.frames[mesh][k as usize];
        f.camera_from_object.transform_point3(f.points.eval(v as usize))
    }

    /// The pieces of triangle `vertices` of `mesh` at slice `k` that lie in the
    /// camera's depth range (clipped against the near and far planes in camera
    /// space): each piece's raster corners and the matrix taking its barycentrics to
    /// the whole triangle's. Only meshes evaluated exactly can leave the depth range
    /// (linearization is skipped for those).
    pub fn clipped_pieces(&self, mesh: usize, vertices: [u32; 3], k: u32, mut piece: impl FnMut([Vec3; 3], Mat3)) {
        let [near, far] = self.projection.depth_range();
        // (camera-space position, barycentrics in the whole triangle)
        let mut poly: Vec<(Vec3, Vec3)> = vertices
            .iter()
            .zip([Vec3::X, Vec3::Y, Vec3::Z])
            .map(|(&v, b)| (self.camera_position(mesh, v, k), b))
            .collect();
        if poly.iter().any(|(p, _)| !p.is_finite()) {
            return;
        }
        let mut next = Vec::with_capacity(5);
        // Signed distances inside the near and far planes (depth = -z).
        for inside in [|p: Vec3, near: f32, _: f32| -p.z - near, |p: Vec3, _: f32, far: f32| far + p.z] {
            next.clear();
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let (da, db) = (inside(a.0, near, far), inside(b.0, near, far));
                if da >= 0.0 {
                    next.push(a);
                }
                if (da >= 0.0) != (db >= 0.0) {
                    let t = da / (da - db);
                    next.push((a.0.lerp(b.0, t), a.1.lerp(b.1, t)));
                }
            }
            std::mem::swap(&mut poly, &mut next);
            if poly.len() < 3 {
                return;
            }
        }
        let raster: Vec<Vec3> = poly.iter().map(|(p, _)| self.projection.project_unchecked(*p)).collect();
        for i in 1..poly.len() - 1 {
            let corners = [raster[0], raster[i], raster[i + 1]];
            piece(corners, Mat3::from_cols(poly[0].1, poly[i].1, poly[i + 1].1));
        }
    }

    /// The coverage test of triangle `global` (see [`crate::coverage`]), `None` when
    /// its corner opacities decide. Its texture is looked up over about a pixel:
    /// the triangle's `st` area per raster pixel at the shutter's start (0, the
    /// finest level, where it is not on screen there).
    pub fn triangle_coverage(&self, global: u32) -> Option<crate::coverage::TriangleCoverage<'s>> {
        let tri = *self.triangles.get(global as usize)?;
        let mesh = self.coverage.get(tri.mesh as usize)?.as_ref()?;
        let footprint = mesh.st(tri.vertices).map_or(0.0, |st| {
            let corners = tri.vertices.map(|v| self.position(tri.mesh as usize, v, 0));
            let [Some(a), Some(b), Some(c)] = corners else { return 0.0 };
            let pixels = (b - a).truncate().perp_dot((c - a).truncate()).abs();
            let st_area = (st[1] - st[0]).perp_dot(st[2] - st[0]).abs();
            if pixels > 0.0 && pixels.is_finite() { (st_area / pixels).sqrt() } else { 0.0 }
        });
        Some(mesh.triangle(tri.vertices, footprint))
    }

    /// Raster position and depth of vertex `v` of `mesh` at slice `k`, as rendered.
    #[inline]
    pub fn position(&self, mesh: usize, v: u32, k: u32) -> Option<Vec3> {
        if !self.linear[mesh] {
            return self.exact_position(mesh, v, k);
        }
        let knots = self.knots_of(mesh, v);
        let mut a = &knots[0];
        for b in &knots[1..] {
            if b.slice > k {
                break;
            }
            a = b;
        }
        Some(a.at(k))
    }

    /// Evaluates every vertex at every slice; fits linear paths where the tolerance
    /// allows; returns each global vertex's raster bounds over the shutter (as
    /// rendered), or an empty box when it is never in front of the camera.
    fn linearize_and_bound(&mut self, tolerance: f32) -> Vec<(Vec2, Vec2)> {
        use rayon::prelude::*;
        let empty = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        let bound = |points: &mut dyn Iterator<Item = Vec3>| {
            points.fold(empty, |b, p| (b.0.min(p.truncate()), b.1.max(p.truncate())))
        };
        let mut bounds = Vec::with_capacity(*self.vertex_offset.last().unwrap_or(&0) as usize);
        let mut knot_chunks: Vec<Vec<Knot>> = Vec::new();
        let mut first_chunk = Vec::with_capacity(self.scene.meshes.len());
        let mut knot_end: Vec<u32> = Vec::with_capacity(bounds.capacity());
        let mut still = Vec::with_capacity(bounds.capacity());
        /// A run of one mesh's vertices, linearized on one thread: a chunk of knots.
        #[derive(Default)]
        struct Run {
            /// Per vertex, the bounds of its exact path (NaN where it leaves the
            /// depth range).
            bounds: Vec<(Vec2, Vec2)>,
            still: Vec<bool>,
            /// Per vertex, where its knots end in `knots`.
            ends: Vec<u32>,
            knots: Vec<Knot>,
            /// Every vertex stays in the depth range.
            valid: bool,
        }
        // Runs of vertices, linearized in parallel a batch at a time and kept in
        // order: the same knots as one thread makes, and no more memory in flight
        // than a batch's.
        const BATCH: usize = 64;
        for (mi, mesh) in self.scene.meshes.iter().enumerate() {
            let n = mesh.points.len();
            let (first, mesh_chunks) = (bounds.len(), knot_chunks.len());
            first_chunk.push(mesh_chunks as u32);
            let mut linear = tolerance > 0.0;
            let runs = n.div_ceil(KNOT_RUN);
            for batch in (0..runs).step_by(BATCH) {
                let this = &*self;
                let done: Vec<Run> = (batch..runs.min(batch + BATCH))
                    .into_par_iter()
                    .map(|r| {
                        let mut run = Run { valid: true, ..Run::default() };
                        let mut path: Vec<Vec3> = Vec::with_capacity(this.keys as usize);
                        for v in r * KNOT_RUN..n.min((r + 1) * KNOT_RUN) {
                            path.clear();
                            let mut valid = true;
                            for k in 0..this.keys {
                                match this.exact_position(mi, v as u32, k) {
                                    Some(p) => path.push(p),
                                    None => valid = false,
                                }
                            }
                            run.bounds.push(if valid {
                                bound(&mut path.iter().copied())
                            } else {
                                (Vec2::NAN, Vec2::NAN)
                            });
                            run.still.push(valid && path.iter().all(|p| *p == path[0]));
                            run.valid &= valid;
                            if linear && valid {
                                fit_path(&path, tolerance, &this.projection, &mut run.knots);
                            }
                            run.ends.push(run.knots.len() as u32);
                        }
                        run
                    })
                    .collect();
                for run in done {
                    // A vertex that leaves the visible depth range keeps its mesh exact:
                    // its triangles are clipped there, and bound by their pieces when
                    // binned.
                    linear &= run.valid;
                    bounds.extend(run.bounds);
                    still.extend(run.still);
                    if linear {
                        knot_end.extend(run.ends);
                        knot_chunks.push(run.knots);
                    }
                }
            }
            self.linear[mi] = linear;
            if linear {
                // Rendered positions are the polyline's: bound those.
                let (chunks, ends) = (&knot_chunks, &knot_end);
                let polyline = |v: usize| {
                    let knots = knots_in(chunks, ends, mesh_chunks as u32, first as u32, v as u32);
                    bound(&mut knots.iter().map(|k| k.position))
                };
                let fitted: Vec<_> = (0..n).into_par_iter().map(polyline).collect();
                bounds[first..first + n].copy_from_slice(&fitted);
            } else {
                // Exact meshes keep empty chunks so indexing still works.
                knot_chunks.truncate(mesh_chunks);
                knot_chunks.resize_with(mesh_chunks + runs, Vec::new);
                knot_end.truncate(first);
                knot_end.resize(first + n, 0);
            }
        }
        self.still = still;
        self.knot_chunks = knot_chunks;
        self.first_chunk = first_chunk;
        self.knot_end = knot_end;
        bounds
    }

    /// Hands each triangle to every bucket its motion bounds (grown by the filter
    /// radius) overlap, with the slices in which it can reach the bucket's region
    /// (the bucket padded by the filter `margin`); a triangle that reaches the region
    /// in none is not handed to it.
    fn bin(&mut self, vertex_bounds: &[(Vec2, Vec2)], filter_radius: f32, margin: i32) {
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        let last = self.keys.saturating_sub(1);
        let all = [0, last.saturating_sub(1).min(u32::from(u16::MAX)) as u16];
        // A batch of chunks in parallel, each chunk's (bucket, triangle, slices) in
        // triangle order, then handed to the bins in order: the bins are those of
        // one thread, and no more is in flight than a batch's.
        const BATCH: usize = 64;
        let chunks = self.triangles.len().div_ceil(CHUNK);
        for batch in (0..chunks).step_by(BATCH) {
            let this = &*self;
            let done: Vec<Vec<(u32, u32, [u16; 2])>> = (batch..chunks.min(batch + BATCH))
                .into_par_iter()
                .map(|ci| {
                    let chunk = &this.triangles[ci * CHUNK..this.triangles.len().min((ci + 1) * CHUNK)];
                    let mut out = Vec::new();
                    // The triangle's runs and their boxes (linearized meshes).
                    let mut runs = Vec::new();
                    for (i, tri) in chunk.iter().enumerate() {
                        let t = (ci * CHUNK + i) as u32;
                        let base = this.vertex_offset[tri.mesh as usize] as usize;
                        let mut lo = Vec2::splat(f32::INFINITY);
                        let mut hi = Vec2::splat(f32::NEG_INFINITY);
                        let mut clipped = false;
                        for &v in &tri.vertices {
                            let (a, b) = vertex_bounds[base + v as usize];
                            clipped |= a.is_nan();
                            lo = lo.min(a);
                            hi = hi.max(b);
                        }
                        if clipped {
                            (lo, hi) = this.clipped_bounds(tri);
                        }
                        if !(lo.x <= hi.x && lo.y <= hi.y) {
                            continue;
                        }
                        // Samples lie within half a pixel... the filter reaches `radius` further.
                        let reach = filter_radius.max(0.5);
                        let Some((cols, rows)) = this.grid.overlapping(lo - reach, hi + reach) else { continue };
                        let keyed = this.linear[tri.mesh as usize] && !clipped && last > 0;
                        if keyed {
                            this.run_boxes(tri.mesh as usize, tri.vertices, &mut runs);
                        }
                        for r in rows {
                            for c in cols.clone() {
                                let index = r * this.grid.columns() + c;
                                let slices = if keyed {
                                    let region =
                                        this.grid.bucket(index as usize).rect.padded(margin, this.grid.image());
                                    let Some(slices) = reaching(&runs, region) else { continue };
                                    slices
                                } else {
                                    all
                                };
                                out.push((index, t, slices));
                            }
                        }
                    }
                    out
                })
                .collect();
            for (index, t, slices) in done.into_iter().flatten() {
                self.bins[index as usize].push(t);
                self.bin_slices[index as usize].push(slices);
            }
        }
    }

    /// The runs of keys in which the corners `vertices` (of `mesh`, linearized) all
    /// move linearly, each with the raster box of the corners at its two ends (which
    /// bounds them all run long), into `runs` as (first key, last key, box): the
    /// runs the buckets build.
    fn run_boxes(&self, mesh: usize, vertices: [u32; 3], runs: &mut Vec<(u32, u32, (Vec2, Vec2))>) {
        runs.clear();
        let knots = vertices.map(|v| self.knots_of(mesh, v));
        let mut cursor = [0usize; 3];
        let at = |cursor: &[usize; 3], k: u32| {
            let mut b = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
            for (knots, &i) in knots.iter().zip(cursor) {
                if let Some(a) = knots.get(i) {
                    let p = a.at(k).truncate();
                    b = (b.0.min(p), b.1.max(p));
                }
            }
            b
        };
        let last = self.keys - 1;
        let mut start = 0u32;
        while start < last {
            // The next knot of any corner ends the run.
            let end = knots
                .iter()
                .zip(&cursor)
                .filter_map(|(knots, &i)| knots.get(i + 1).map(|k| k.slice))
                .min()
                .unwrap_or(last)
                .clamp(start + 1, last);
            let begin = at(&cursor, start);
            // Each corner on the piece through `end` (its knot there, when it has one).
            for (knots, i) in knots.iter().zip(&mut cursor) {
                while knots.get(*i + 1).is_some_and(|k| k.slice <= end) {
                    *i += 1;
                }
            }
            let finish = at(&cursor, end);
            runs.push((start, end, (begin.0.min(finish.0), begin.1.max(finish.1))));
            start = end;
        }
    }

    /// Raster bounds over every slice of a triangle that leaves the depth range: the
    /// union of its pieces inside it.
    fn clipped_bounds(&self, tri: &Triangle) -> (Vec2, Vec2) {
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for k in 0..self.keys {
            self.clipped_pieces(tri.mesh as usize, tri.vertices, k, |corners, _| {
                for c in corners {
                    lo = lo.min(c.truncate());
                    hi = hi.max(c.truncate());
                }
            });
        }
        (lo, hi)
    }

    pub fn linearized_vertices(&self) -> u64 {
        let mut n = 0;
        for (mi, m) in self.scene.meshes.iter().enumerate() {
            if self.linear[mi] {
                n += m.points.len() as u64;
            }
        }
        n
    }

    pub fn linear_segments(&self) -> u64 {
        self.knot_chunks.iter().map(|c| c.len() as u64).sum::<u64>() - self.linearized_vertices()
    }

    /// The knots of vertex `v` of a linearized `mesh` (empty for other meshes).
    #[inline]
    fn knots_of(&self, mesh: usize, v: u32) -> &[Knot] {
        knots_in(&self.knot_chunks, &self.knot_end, self.first_chunk[mesh], self.vertex_offset[mesh], v)
    }
}

/// Shutter fraction of key `k` of `count` evenly spaced keys (0 and 1 included;
/// the one key of a static frame is at 0, which is the frame time then).
#[must_use]
/// The first and last slice (key segment) of the `runs` (first key, last key, box)
/// whose boxes reach `region`, or `None` when none does. Grown by a twentieth of a
/// pixel, more than the rounding of the corners that the buckets evaluate.
fn reaching(runs: &[(u32, u32, (Vec2, Vec2))], region: streak_raster::Rect) -> Option<[u16; 2]> {
    let pad = Vec2::splat(0.05);
    let reaches = |&&(_, _, (lo, hi)): &&(u32, u32, (Vec2, Vec2))| !misses(region, lo - pad, hi + pad);
    let first = runs.iter().find(reaches)?;
    let last = runs.iter().rev().find(reaches).unwrap_or(first);
    let slice = |k: u32| k.min(u32::from(u16::MAX)) as u16;
    Some([slice(first.0), slice(last.1.saturating_sub(1).max(first.0))])
}

/// The segment between `keys >= 2` uniformly spaced keys that shutter fraction `u`
/// (clamped to the shutter) falls in, and the fraction of the way through it.
fn segment_at(u: f32, keys: usize) -> (usize, f32) {
    let segments = (keys - 1) as f32;
    let x = (u.clamp(0.0, 1.0) * segments).min(segments);
    let j = (x as usize).min(keys - 2);
    (j, x - j as f32)
}

pub(crate) fn key_time(k: u32, count: u32) -> f32 {
    if count < 2 { 0.0 } else { k as f32 / (count - 1) as f32 }
}

/// Vertices per chunk of knots (see [`Prepared::knots_of`]): a run linearized on one
/// thread.
const KNOT_RUN: usize = 4096;

/// The knots of vertex `v` of the mesh whose chunks start at `first_chunk` and whose
/// first global vertex is `base`, in `chunks` and `ends` (see [`Prepared::knots_of`]).
#[inline]
fn knots_in<'k>(chunks: &'k [Vec<Knot>], ends: &[u32], first_chunk: u32, base: u32, v: u32) -> &'k [Knot] {
    let g = (base + v) as usize;
    let start = if (v as usize).is_multiple_of(KNOT_RUN) { 0 } else { ends[g - 1] as usize };
    &chunks[first_chunk as usize + v as usize / KNOT_RUN][start..ends[g] as usize]
}

/// Greedy fit of the fewest knots (a subset of the slice samples, first and last
/// included) such that every slice position is within `tolerance` pixels of the
/// polyline: laterally in raster space, and in depth measured as the lateral
/// distance it would cover at that depth.
fn fit_path(path: &[Vec3], tolerance: f32, projection: &Projection, out: &mut Vec<Knot>) {
    let n = path.len();
    let first = out.len();
    out.push(Knot { slice: 0, position: path[0], step: Vec3::ZERO });
    if n == 1 {
        return;
    }
    let fits = |a: usize, b: usize| -> bool {
        (a + 1..b).all(|k| {
            let s = (k - a) as f32 / (b - a) as f32;
            let q = path[a].lerp(path[b], s);
            let d = q - path[k];
            let lateral = d.truncate().length();
            let depth = d.z.abs() * projection.pixels_per_unit(path[k].z);
            lateral.max(depth) <= tolerance
        })
    };
    let mut a = 0;
    while a + 1 < n {
        // Gallop to a failing end, then bisect for the last good one.
        let mut good = a + 1;
        let mut step = 1;
        let mut bad = n;
        while good + step < n {
            if fits(a, good + step) {
                good += step;
                step *= 2;
            } else {
                bad = good + step;
                break;
            }
        }
        if bad == n && good + 1 < n && fits(a, n - 1) {
            good = n - 1;
        }
        let (mut lo, mut hi) = (good, bad.min(n));
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if fits(a, mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.push(Knot { slice: lo as u32, position: path[lo], step: Vec3::ZERO });
        a = lo;
    }
    for i in first..out.len() - 1 {
        let (a, b) = (out[i], out[i + 1]);
        out[i].step = (b.position - a.position) / (b.slice - a.slice) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn projection() -> Projection {
        Projection::new(100, 100, 50.0, 50.0, [0.1, 1000.0])
    }

    fn check(path: &[Vec3], tolerance: f32) -> Vec<Knot> {
        let mut knots = Vec::new();
        fit_path(path, tolerance, &projection(), &mut knots);
        assert_eq!(knots[0].slice, 0);
        assert_eq!(knots.last().map(|k| k.slice as usize), Some(path.len() - 1));
        for w in knots.windows(2) {
            for k in w[0].slice..=w[1].slice {
                let q = w[0].at(k);
                let d = q - path[k as usize];
                assert!(d.truncate().length() <= tolerance + 1e-4, "slice {k} off by {d}");
            }
        }
        knots
    }

    #[test]
    fn a_straight_path_needs_one_segment() {
        let path: Vec<Vec3> = (0..64).map(|k| Vec3::new(k as f32 * 0.7, 3.0, 10.0)).collect();
        assert_eq!(check(&path, 0.1).len(), 2);
    }

    #[test]
    fn a_circle_needs_more_segments_for_a_tighter_tolerance() {
        let path: Vec<Vec3> = (0..64)
            .map(|k| {
                let a = k as f32 / 63.0 * 3.0;
                Vec3::new(50.0 + 20.0 * a.cos(), 50.0 + 20.0 * a.sin(), 10.0)
            })
            .collect();
        let coarse = check(&path, 1.0).len();
        let fine = check(&path, 0.05).len();
        assert!(fine > coarse && coarse > 2, "{coarse} vs {fine}");
        assert!(fine < 64);
    }

    #[test]
    fn a_single_slice_is_one_knot() {
        assert_eq!(check(&[Vec3::new(1.0, 2.0, 3.0)], 0.1).len(), 1);
    }
}
