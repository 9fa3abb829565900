//! Subdivision surfaces: Catmull-Clark and Loop, with OpenSubdiv's creases, corners
//! and boundary rules, as stencils.
//!
//! # What it computes
//!
//! A control mesh (a [`Cage`]: faces, creases, corners, holes) is refined
//! uniformly `levels` times, and every vertex of the finest level is projected to
//! the limit surface. Refinement is linear in the control points: every refined
//! point is a fixed weighted sum of control points that depends on the topology
//! and the sharpness alone. So a [`Surface`] is built once from the topology, as
//! sparse [`Stencil`] tables (one per level, and the limit masks on the finest),
//! and [`Surface::evaluate`] applies them to any number of time samples of the
//! points ([`Surface::limit_values`] to velocities and per-vertex primvars,
//! [`Surface::refine_values`] to values wanted at the finest level).
//!
//! # Rules (OpenSubdiv 3, `opensubdiv/sdc`)
//!
//! The rules are OpenSubdiv's, written anew from its `Sdc` documentation and
//! sources (`catmarkScheme.h`, `loopScheme.h`, `crease.cpp`, `scheme.h`, and the
//! boundary tagging of `far/topologyRefinerFactory.cpp`):
//!
//! - **Catmull-Clark** (any polygons; quads after one level) and **Loop** (triangles
//!   only): face, edge and vertex points with the smooth masks, the crease mask
//!   (edge midpoints; `3/4 v + 1/8 (a + b)` at a vertex with two sharp edges) and
//!   the corner mask (the vertex stays put).
//! - **Creases** with sharpness `s`: `s >= 10` never decays (infinitely sharp);
//!   below that each level decrements it by one ([`CreaseMethod::Uniform`]) or first
//!   mixes in a quarter of the neighbouring creases' average ([`CreaseMethod::Chaikin`]).
//!   Where a vertex's or edge's rule changes between a level and the next, the two
//!   masks are blended by the decaying sharpness, so a sharpness of 2.5 is a surface
//!   between those of 2 and 3.
//! - **Corners**: vertex sharpness, decaying the same way; a vertex with more than
//!   two sharp edges is a corner too.
//! - **Boundaries** are infinitely sharp creases. [`Boundary::EdgeAndCorner`] also
//!   pins vertices of a single face; [`Boundary::None`] leaves out (as holes) every
//!   face touching a boundary vertex whose boundary edges were not authored
//!   infinitely sharp. Non-manifold edges are infinitely sharp, non-manifold
//!   vertices infinitely sharp corners.
//! - **Limit positions** use the limit masks of the finest level's rule (smooth:
//!   Catmull-Clark `(n² v + 4 Σ e + Σ d) / (n (n + 5))`, Loop's `1 / (n + 3 / (8 γ))`
//!   edge weight, `γ` its refinement edge weight; crease `(e₀ + 4 v + e₁) / 6`, the
//!   cubic B-spline of the crease curve; corner `v`), and normals are
//!   `tangent1 x tangent2` of the limit tangent
//!   masks. Along sharp features the surface has several normals: the vertex is
//!   split, one output vertex per sector of faces between sharp edges (crease
//!   sectors from the crease tangent masks, corner sectors from the fan of limit
//!   points around them).
//!
//! # Face-varying channels
//!
//! A cage may carry face-varying channels ([`Cage::face_varying`]): an index per
//! face-vertex, faces sharing a value where their indices at a vertex agree and
//! meeting at a seam where they differ. Each channel is refined with the surface
//! (OpenSubdiv's `Vtr::FVarLevel`, `Vtr::FVarRefinement` and `Far::PrimvarRefiner`,
//! written anew), as one stencil per level and a limit stencil ([`FaceVarying`]),
//! and gives every output triangle its corners' values, aligned with
//! [`Surface::triangles`]:
//!
//! - Around a vertex where the channel is continuous (one value, no discontinuous
//!   edge, not pinned by the rules below) the value follows the vertex's own masks,
//!   creases, corners, their decay and the triangle rule included, reading values
//!   where the masks read points; so a channel indexed like the vertices, without
//!   seams, refines exactly as vertex data does.
//! - Elsewhere each of the vertex's values (one per region of faces sharing it)
//!   is a corner (stays put), a crease along the channel's boundary
//!   (`3/4 v + 1/8 (a + b)`, limit `(a + 4 v + b) / 6`, `a` and `b` the values across
//!   the region's two boundary edges), or semi-sharp (a corner while a semi-sharp
//!   edge inside its region or the vertex is sharp, blended into the crease by the
//!   fractional weight as it decays). A value is a corner when its region has one
//!   face (every rule but `none`), holds an infinitely sharp or discontinuous edge
//!   or is split in two, when the vertex is an infinitely sharp corner or not
//!   manifold, and as [`FVarLinear`] adds: `cornersPlus1` where three or more
//!   regions meet or, with two, where either holds an infinitely sharp or
//!   discontinuous edge; `cornersPlus2` also at darts and where either of two is a
//!   corner; `boundaries` and `all` on every boundary. With `edgeOnly` and `none`
//!   boundaries, vertices of a single face are corners of the channel (not `none`).
//! - Edge points on a discontinuous edge are the midpoints of each side's two
//!   values; so are edge points on the boundary under `boundaries` and `all`, and
//!   under `all` every face is refined bilinearly (face averages, midpoints, fixed
//!   vertices).
//!
//! Values are taken at their limit, as positions are (OpenSubdiv's `limitFVar`;
//! `all` has no limit step, bilinear refinement being its own limit), so a
//! texture coordinate belongs to the limit point it is drawn at. Two
//! simplifications, neither changing a value: boundary edges under `boundaries` and
//! `all` are all kept linear (OpenSubdiv tags them from the vertices it has not
//! already found discontinuous; the crease masks reproduce the linear values between
//! pinned ones either way), and OpenSubdiv's face-varying patch tags (for its
//! adaptive patches) are not kept, refinement being uniform here.
//!
//! # Why not a crate
//!
//! `opensubdiv-petite` builds OpenSubdiv with cmake and libclang, which breaks the
//! two-command setup. `subdiv-kernels` 0.1 (pure Rust) computes Catmull-Clark limit
//! stencils only (Loop limits are unimplemented), reads "no boundary interpolation"
//! as averaging a partial neighbourhood rather than OpenSubdiv's holes, and brings
//! a procedural-macro dependency; the rules above are a few hundred lines, and the
//! tests in `tests/` check them against closed forms (cube corners and face centres,
//! Loop's tetrahedron and icosahedron, crease B-splines, boundary rules).
//!
//! ```
//! use streak_surface::{Cage, Options, Surface};
//! use glam::Vec3;
//! // A unit cube centred on the origin.
//! let points: Vec<Vec3> = (0..8)
//!     .map(|i| Vec3::new((i & 1) as f32 - 0.5, ((i >> 1) & 1) as f32 - 0.5, ((i >> 2) & 1) as f32 - 0.5))
//!     .collect();
//! let faces = vec![0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5];
//! let cage = Cage::new(8, vec![4; 6], faces);
//! let surface = Surface::new(&cage, &Options::default(), 2).unwrap();
//! let (positions, normals) = surface.evaluate(&points);
//! // The corner (0.5, 0.5, 0.5) converges to (0.25, 0.25, 0.25) (its limit mask,
//! // (9 v + 4 Σ e + Σ d) / 24), and its normal points along the diagonal.
//! let corner = surface.output_of_control_vertex(7).unwrap();
//! assert!((positions[corner] - Vec3::splat(0.25)).length() < 1e-6);
//! assert!(normals[corner].dot(Vec3::ONE.normalize()) > 0.9999);
//! assert_eq!(surface.triangles().len(), 6 * 16 * 2);
//!
//! // A face-varying channel: each face its own unit square (indices 4 f .. 4 f + 4),
//! // so every face is a region of its own with pinned corners: bilinear.
//! let mut cage = cage;
//! cage.face_varying = vec![(0..24).collect()];
//! let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
//! let st: Vec<Vec3> = (0..24).map(|i| square[i % 4]).collect();
//! let surface = Surface::new(&cage, &Options::default(), 2).unwrap();
//! let channel = surface.face_varying(0).unwrap();
//! let values = channel.values(&st);
//! assert_eq!(channel.triangles().len(), surface.triangles().len());
//! assert!(values.iter().all(|v| v.max_element() <= 1.0 && v.min_element() >= 0.0));
//! ```

mod fvar;
mod limit;
mod refine;
mod stencil;
mod topology;

pub use stencil::Stencil;
pub use topology::INFINITELY_SHARP;

use glam::{DVec3, Vec3};
use limit::NormalRule;
use std::collections::HashMap;
use topology::{Level, TopologyError};

/// A subdivision scheme (USD `subdivisionScheme`; `bilinear` and `none` are not
/// smooth surfaces and stay with the caller).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scheme {
    #[default]
    CatmullClark,
    /// Triangles only.
    Loop,
}

/// USD `interpolateBoundary` (OpenSubdiv's `VtxBoundaryInterpolation`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Boundary {
    /// `none`: faces touching the boundary are not part of the surface.
    None,
    /// `edgeOnly`: boundary edges are infinitely sharp creases.
    EdgeOnly,
    /// `edgeAndCorner` (USD's default): also vertices of a single face are corners.
    #[default]
    EdgeAndCorner,
}

/// How semi-sharp creases decay (OpenSubdiv's `CreasingMethod`; USD has no
/// attribute for it, and OpenSubdiv's default is uniform).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CreaseMethod {
    #[default]
    Uniform,
    Chaikin,
}

/// USD `triangleSubdivisionRule`: Catmull-Clark's weights on triangles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TriangleRule {
    #[default]
    CatmullClark,
    /// `smooth`: Hbr's modified edge weights next to triangles.
    Smooth,
}

/// USD `faceVaryingLinearInterpolation` (OpenSubdiv's `FVarLinearInterpolation`):
/// where face-varying channels are kept linear rather than smooth, each rule
/// adding constraints to the one before.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FVarLinear {
    /// `none`: smooth everywhere, the channel's boundaries smooth creases.
    None,
    /// `cornersOnly`: values of a single face at a vertex are corners.
    CornersOnly,
    /// `cornersPlus1` (USD's default): also every value where three or more
    /// regions of the channel meet, and both values of a vertex with two regions
    /// where either holds an infinitely sharp or discontinuous edge.
    #[default]
    CornersPlus1,
    /// `cornersPlus2`: also darts (a seam's interior end) and both values of a
    /// vertex with two regions where either is a corner.
    CornersPlus2,
    /// `boundaries`: linear along every boundary of the channel and of the mesh.
    Boundaries,
    /// `all`: linear everywhere (bilinear inside every face).
    All,
}

impl FVarLinear {
    /// Every rule, from the smoothest to the most linear.
    pub const ALL: [Self; 6] =
        [Self::None, Self::CornersOnly, Self::CornersPlus1, Self::CornersPlus2, Self::Boundaries, Self::All];
}

/// The options of a surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Options {
    pub scheme: Scheme,
    pub boundary: Boundary,
    pub crease_method: CreaseMethod,
    pub triangle_rule: TriangleRule,
    /// Applies to every face-varying channel of the cage.
    pub fvar_linear: FVarLinear,
}

/// A crease edge between two control vertices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crease {
    pub vertices: [u32; 2],
    /// 0 smooth; `>= INFINITELY_SHARP` never decays.
    pub sharpness: f32,
}

/// A control mesh.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Cage {
    pub vertex_count: usize,
    pub face_counts: Vec<u32>,
    pub face_indices: Vec<u32>,
    /// Faces left out of the surface (they still shape their neighbours).
    pub holes: Vec<u32>,
    pub creases: Vec<Crease>,
    /// (vertex, sharpness).
    pub corners: Vec<(u32, f32)>,
    /// Face-varying channels: per channel, an index per face-vertex (entry of
    /// `face_indices`) into the channel's values. Faces meeting at a vertex share
    /// its value where their indices there agree; where they differ the channel
    /// has a seam.
    pub face_varying: Vec<Vec<u32>>,
}

/// A problem with a control mesh.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SurfaceError {
    /// Authored data that cannot be right (lengths that do not add up, an index out
    /// of range, a sharpness that is not a number); `attribute` is the USD name.
    #[error("{attribute}: {message}")]
    Invalid { attribute: &'static str, message: String },
    /// A mesh these rules do not define a surface for.
    #[error("{0}")]
    Unsupported(String),
}

fn invalid(attribute: &'static str, message: String) -> SurfaceError {
    SurfaceError::Invalid { attribute, message }
}

fn sharpness_value(attribute: &'static str, i: usize, s: f32) -> Result<f32, SurfaceError> {
    if s.is_nan() {
        return Err(invalid(attribute, format!("value {i} is not a number")));
    }
    Ok(s.clamp(0.0, INFINITELY_SHARP))
}

fn vertex_index(attribute: &'static str, i: i64, vertex_count: usize) -> Result<u32, SurfaceError> {
    u32::try_from(i)
        .ok()
        .filter(|&v| (v as usize) < vertex_count)
        .ok_or_else(|| invalid(attribute, format!("index {i} out of range for {vertex_count} points")))
}

impl Cage {
    /// A cage without creases, corners or holes.
    #[must_use]
    pub fn new(vertex_count: usize, face_counts: Vec<u32>, face_indices: Vec<u32>) -> Self {
        Self { vertex_count, face_counts, face_indices, ..Self::default() }
    }

    /// Sets the creases from USD's `creaseIndices`, `creaseLengths` and
    /// `creaseSharpnesses` (one sharpness per crease, or one per crease edge).
    /// Negative sharpness is smooth; `inf` and values from 10 up are infinitely sharp.
    ///
    /// # Errors
    /// Lengths that do not add up, indices out of range, NaN sharpness.
    pub fn set_usd_creases(
        &mut self,
        indices: &[i64],
        lengths: &[i64],
        sharpnesses: &[f32],
    ) -> Result<(), SurfaceError> {
        let mut lens = Vec::with_capacity(lengths.len());
        let mut total = 0usize;
        for &l in lengths {
            let l = usize::try_from(l)
                .ok()
                .filter(|&l| l >= 2)
                .ok_or_else(|| invalid("creaseLengths", format!("length {l} is not at least 2")))?;
            total = total.saturating_add(l);
            lens.push(l);
        }
        if total != indices.len() {
            return Err(invalid(
                "creaseLengths",
                format!("lengths add up to {total}, but creaseIndices has {} values", indices.len()),
            ));
        }
        let edges: usize = lens.iter().map(|l| l - 1).sum();
        let per_edge = sharpnesses.len() == edges && sharpnesses.len() != lens.len();
        if !(per_edge || sharpnesses.len() == lens.len()) {
            return Err(invalid(
                "creaseSharpnesses",
                format!(
                    "{} values for {} creases of {edges} edges (need one per crease or one per edge)",
                    sharpnesses.len(),
                    lens.len()
                ),
            ));
        }
        let mut start = 0;
        let mut edge = 0;
        self.creases.clear();
        for (c, &l) in lens.iter().enumerate() {
            for k in 0..l - 1 {
                let a = vertex_index("creaseIndices", indices[start + k], self.vertex_count)?;
                let b = vertex_index("creaseIndices", indices[start + k + 1], self.vertex_count)?;
                let i = if per_edge { edge } else { c };
                let sharpness = sharpness_value("creaseSharpnesses", i, sharpnesses[i])?;
                self.creases.push(Crease { vertices: [a, b], sharpness });
                edge += 1;
            }
            start += l;
        }
        Ok(())
    }

    /// Sets the corners from USD's `cornerIndices` and `cornerSharpnesses`.
    ///
    /// # Errors
    /// Arrays of different lengths, indices out of range, NaN sharpness.
    pub fn set_usd_corners(&mut self, indices: &[i64], sharpnesses: &[f32]) -> Result<(), SurfaceError> {
        if indices.len() != sharpnesses.len() {
            return Err(invalid(
                "cornerSharpnesses",
                format!("{} values for {} cornerIndices", sharpnesses.len(), indices.len()),
            ));
        }
        self.corners = indices
            .iter()
            .zip(sharpnesses)
            .enumerate()
            .map(|(i, (&v, &s))| {
                Ok((vertex_index("cornerIndices", v, self.vertex_count)?, sharpness_value("cornerSharpnesses", i, s)?))
            })
            .collect::<Result<_, SurfaceError>>()?;
        Ok(())
    }

    /// The base level, tagged as OpenSubdiv's refiner factory tags it.
    fn base_level(&self, options: &Options) -> Result<Level, SurfaceError> {
        let mut creases = HashMap::with_capacity(self.creases.len());
        for c in &self.creases {
            let [a, b] = c.vertices;
            let s = creases.entry((a.min(b), a.max(b))).or_insert(0.0f32);
            *s = s.max(c.sharpness);
        }
        let mut sharpness = vec![0.0f32; self.vertex_count];
        for &(v, s) in &self.corners {
            if let Some(x) = sharpness.get_mut(v as usize) {
                *x = x.max(s);
            }
        }
        let mut hole = vec![false; self.face_counts.len()];
        for &h in &self.holes {
            if let Some(x) = hole.get_mut(h as usize) {
                *x = true;
            }
        }
        let level = Level::new(
            self.vertex_count,
            &self.face_counts,
            self.face_indices.clone(),
            hole,
            &creases,
            sharpness,
            true,
        )
        .map_err(|e| match e {
            TopologyError::IndexOutOfRange { face, index } => invalid(
                "faceVertexIndices",
                format!("face {face}: index {index} out of range for {} points", self.vertex_count),
            ),
            TopologyError::TooFewVertices { face } => invalid(
                "faceVertexCounts",
                format!("face {face} has fewer than 3 vertices (or the counts do not add up)"),
            ),
            TopologyError::RepeatedVertex { face } => {
                SurfaceError::Unsupported(format!("face {face} uses a vertex twice, which subdivision does not define"))
            }
        })?;
        let mut level = level;
        if options.boundary == Boundary::EdgeAndCorner {
            for v in 0..self.vertex_count {
                if level.vertex_faces.get(v).len() == 1 && level.vertex_edges.get(v).len() == 2 {
                    level.vertex_sharpness[v] = INFINITELY_SHARP;
                }
            }
        }
        if options.boundary == Boundary::None {
            // Faces at a boundary vertex whose boundary edges were not authored
            // infinitely sharp are holes.
            for v in 0..self.vertex_count {
                let excluded = level.vertex_edges.get(v).iter().any(|&e| {
                    let [a, b] = level.edges[e as usize];
                    level.edge_faces.get(e as usize).len() == 1
                        && creases.get(&(a.min(b), a.max(b))).is_none_or(|&s| s < INFINITELY_SHARP)
                });
                if excluded {
                    for &f in level.vertex_faces.get(v) {
                        level.hole[f as usize] = true;
                    }
                }
            }
        }
        Ok(level)
    }
}

/// A control mesh refined and projected to its limit surface: one stencil per level
/// (each level's vertices from the previous level's), limit stencils on the finest
/// level, and the output triangles.
///
/// The chain is applied level by level rather than composed into one matrix from
/// the control points: a composed row reads the whole support of its limit point
/// (some 25 control points), a level's row about 9, so the chain is both cheaper
/// to build and cheaper to apply to each time sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    levels: u8,
    /// Level `k` from level `k - 1` (level 0: the control points).
    steps: Vec<Stencil>,
    /// Finest-level vertices -> their limit positions.
    position: Stencil,
    tangent1: Stencil,
    tangent2: Stencil,
    /// Per output vertex: its finest-level vertex and normal rule.
    outputs: Vec<(u32, NormalRule)>,
    /// Per finest-level vertex: its incident faces (holes too), for
    /// [`NormalRule::Faces`].
    vertex_faces: topology::Lists,
    triangles: Vec<[u32; 3]>,
    /// The finest level's faces (for topology checks and face normals).
    final_counts: Vec<u32>,
    final_offsets: Vec<usize>,
    final_indices: Vec<u32>,
    /// Control vertex -> its first output vertex.
    control_outputs: Vec<Option<u32>>,
    /// The cage's face-varying channels, refined alongside.
    face_varying: Vec<FaceVarying>,
}

/// A face-varying channel refined with its [`Surface`]: the stencils from the
/// channel's values to their limits on the finest level, and each output triangle's
/// corners as indices into those limits (triangle `t` here is
/// [`Surface::triangles`]`()[t]`).
#[derive(Debug, Clone, PartialEq)]
pub struct FaceVarying {
    /// The values gathered per (vertex, distinct index), then one stencil per level,
    /// then the limit.
    steps: Vec<Stencil>,
    triangles: Vec<[u32; 3]>,
}

/// `values` through `steps` in turn, in `f64`.
fn through(steps: &[Stencil], values: &[Vec3]) -> Vec<DVec3> {
    let mut data: Vec<DVec3> = values.iter().map(|v| v.as_dvec3()).collect();
    for step in steps {
        data = step.apply_f64(&data);
    }
    data
}

impl FaceVarying {
    /// The channel's values (indexed by the cage's indices; missing ones count as
    /// zero) at the limit of every finest-level value.
    #[must_use]
    pub fn values(&self, values: &[Vec3]) -> Vec<Vec3> {
        through(&self.steps, values).iter().map(|v| v.as_vec3()).collect()
    }

    /// Per output triangle, the indices of its corners' values in
    /// [`FaceVarying::values`].
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The number of values [`FaceVarying::values`] returns.
    #[must_use]
    pub fn value_count(&self) -> usize {
        self.steps.last().map_or(0, Stencil::rows)
    }
}

impl Surface {
    /// `cage` refined `levels` times (0: the control mesh itself, flat-shaded by
    /// area-weighted vertex normals) under `options`.
    ///
    /// # Errors
    /// Invalid topology ([`SurfaceError::Invalid`]); Loop on a mesh with faces that
    /// are not triangles, or faces that repeat a vertex ([`SurfaceError::Unsupported`]).
    pub fn new(cage: &Cage, options: &Options, levels: u8) -> Result<Self, SurfaceError> {
        let mut level = cage.base_level(options)?;
        if options.scheme == Scheme::Loop && cage.face_counts.iter().any(|&c| c != 3) {
            return Err(SurfaceError::Unsupported("Loop subdivision needs a mesh of triangles".into()));
        }
        let n0 = cage.vertex_count;
        for (i, channel) in cage.face_varying.iter().enumerate() {
            if channel.len() != cage.face_indices.len() {
                return Err(invalid(
                    "faceVarying indices",
                    format!("channel {i} has {} indices for {} face-vertices", channel.len(), cage.face_indices.len()),
                ));
            }
        }
        let mode = fvar::Mode::new(options);
        let mut channels: Vec<(fvar::FVarLevel, Vec<Stencil>)> = cage
            .face_varying
            .iter()
            .map(|indices| {
                let (base, gather) = fvar::FVarLevel::base(&level, indices, &mode);
                (base, vec![gather])
            })
            .collect();
        let mut steps = Vec::with_capacity(usize::from(levels));
        for _ in 0..levels {
            let step = refine::step(&level, options);
            for (channel, stencils) in &mut channels {
                let (child, stencil) = channel.refine(&level, &step.child, options, &mode);
                *channel = child;
                stencils.push(stencil);
            }
            steps.push(step.stencil);
            level = step.child;
        }
        level.compute_rings();
        let face_varying = channels
            .into_iter()
            .map(|(channel, mut steps)| {
                if levels > 0 {
                    steps.push(channel.limit(&level, &mode));
                }
                FaceVarying { triangles: channel.triangles(&level), steps }
            })
            .collect();
        let (position, tangent1, tangent2, sectors) = if levels == 0 {
            let sectors = (0..level.vertex_count as u32)
                .map(|v| {
                    vec![limit::Sector {
                        vertex: v,
                        normal: NormalRule::Faces(v),
                        faces: level.rings[v as usize]
                            .as_ref()
                            .map(|r| (0..r.faces.len()).collect())
                            .unwrap_or_default(),
                    }]
                })
                .collect();
            (Stencil::identity(n0), Stencil::new(), Stencil::new(), sectors)
        } else {
            let l = limit::limit(&level, options.scheme);
            (l.position, l.tangent1, l.tangent2, l.sectors)
        };

        // Output vertices, and which one each face corner uses.
        let mut outputs = Vec::new();
        let mut corner_output = vec![u32::MAX; level.face_verts.len()];
        for (v, list) in sectors.into_iter().enumerate() {
            for s in list {
                let o = outputs.len() as u32;
                match &level.rings[v] {
                    Some(ring) => {
                        for &k in &s.faces {
                            if let Some(&(f, c)) = ring.faces.get(k) {
                                corner_output[level.face_offsets[f as usize] + c] = o;
                            }
                        }
                    }
                    None => {
                        for &f in level.vertex_faces.get(v) {
                            let start = level.face_offsets[f as usize];
                            for (c, &x) in level.face(f as usize).iter().enumerate() {
                                if x as usize == v {
                                    corner_output[start + c] = o;
                                }
                            }
                        }
                    }
                }
                outputs.push((s.vertex, s.normal));
            }
        }
        // A vertex of a manifold ring whose sectors missed a corner (cannot happen
        // for well-formed rings) falls back on the vertex's first output.
        let mut first_output = vec![u32::MAX; level.vertex_count];
        for (o, (v, _)) in outputs.iter().enumerate().rev() {
            first_output[*v as usize] = o as u32;
        }
        for (c, o) in corner_output.iter_mut().enumerate() {
            if *o == u32::MAX {
                *o = first_output[level.face_verts[c] as usize];
            }
        }

        let mut triangles = Vec::new();
        for f in 0..level.face_count() {
            if level.hole[f] {
                continue;
            }
            let start = level.face_offsets[f];
            let corners: Vec<u32> = (0..level.face(f).len()).map(|c| corner_output[start + c]).collect();
            for k in 1..corners.len() - 1 {
                triangles.push([corners[0], corners[k], corners[k + 1]]);
            }
        }
        // Vertex points are the last block of every level, so control vertex `v`
        // is the same distance from the end of the finest level.
        let finest = level.vertex_count;
        let control_outputs = (0..n0)
            .map(|v| {
                let f = finest.checked_sub(n0 - v)?;
                first_output.get(f).copied().filter(|&o| o != u32::MAX)
            })
            .collect();
        let surface = Self {
            levels,
            steps,
            position,
            tangent1,
            tangent2,
            outputs,
            triangles,
            final_counts: level.face_counts(),
            final_offsets: level.face_offsets.clone(),
            final_indices: level.face_verts.clone(),
            vertex_faces: level.vertex_faces.clone(),
            control_outputs,
            face_varying,
        };
        Ok(surface)
    }

    /// Face-varying channel `i` of the cage ([`Cage::face_varying`]), refined.
    #[must_use]
    pub fn face_varying(&self, i: usize) -> Option<&FaceVarying> {
        self.face_varying.get(i)
    }

    /// Refinement levels.
    #[must_use]
    pub fn levels(&self) -> u8 {
        self.levels
    }

    /// Number of output vertices (finest-level vertices, split along sharp features).
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.outputs.len()
    }

    /// The output triangles (quads split along their first diagonal), holes left out.
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// The finest level's faces as (counts, vertex indices), before vertices are
    /// split and holes left out.
    #[must_use]
    pub fn final_faces(&self) -> (&[u32], &[u32]) {
        (&self.final_counts, &self.final_indices)
    }

    /// The refinement stencils, one per level: level `k`'s vertices from level
    /// `k - 1`'s (level 0 being the control points).
    #[must_use]
    pub fn level_stencils(&self) -> &[Stencil] {
        &self.steps
    }

    /// Finest-level vertices -> their limit positions.
    #[must_use]
    pub fn limit_stencil(&self) -> &Stencil {
        &self.position
    }

    /// Per-control-vertex `values` refined to the finest level (not projected to
    /// the limit), per output vertex: for per-vertex primvars such as colours.
    #[must_use]
    pub fn refine_values(&self, values: &[Vec3]) -> Vec<Vec3> {
        let finest = self.finest(values);
        self.outputs.iter().map(|(v, _)| finest.get(*v as usize).map_or(Vec3::ZERO, |p| p.as_vec3())).collect()
    }

    /// `values` through every level, in `f64`.
    fn finest(&self, values: &[Vec3]) -> Vec<DVec3> {
        through(&self.steps, values)
    }

    /// The finest-level vertex of output vertex `o`.
    #[must_use]
    pub fn finest_vertex(&self, o: usize) -> Option<u32> {
        self.outputs.get(o).map(|(v, _)| *v)
    }

    /// An output vertex at control vertex `v`'s limit (the first of its sectors).
    #[must_use]
    pub fn output_of_control_vertex(&self, v: usize) -> Option<usize> {
        self.control_outputs.get(v).copied().flatten().map(|o| o as usize)
    }

    /// The limit stencil applied to per-control-vertex `values`, per output vertex:
    /// limit positions alone, or the limit of any linear quantity such as point
    /// velocities (the limit position is linear in the control points, so its
    /// velocity is the same stencil applied to their velocities).
    #[must_use]
    pub fn limit_values(&self, values: &[Vec3]) -> Vec<Vec3> {
        let limit = self.position.apply_f64(&self.finest(values));
        self.outputs.iter().map(|(v, _)| limit.get(*v as usize).map_or(Vec3::ZERO, |p| p.as_vec3())).collect()
    }

    /// Limit positions and unit normals of every output vertex for one set of
    /// control points (missing points count as the origin).
    #[must_use]
    pub fn evaluate(&self, control: &[Vec3]) -> (Vec<Vec3>, Vec<Vec3>) {
        let finest = self.finest(control);
        let limit: Vec<Vec3> = self.position.apply_f64(&finest).iter().map(|p| p.as_vec3()).collect();
        let t1 = self.tangent1.apply_f64(&finest);
        let t2 = self.tangent2.apply_f64(&finest);
        let at = |i: u32| limit.get(i as usize).copied().unwrap_or(Vec3::ZERO);
        let mut positions = Vec::with_capacity(self.outputs.len());
        let mut normals = Vec::with_capacity(self.outputs.len());
        for (v, rule) in &self.outputs {
            positions.push(at(*v));
            let n = match rule {
                NormalRule::Tangents(r) => {
                    let (a, b) = (t1.get(*r as usize), t2.get(*r as usize));
                    a.zip(b).map_or(Vec3::ZERO, |(a, b)| a.cross(*b).as_vec3())
                }
                NormalRule::Fan { center, ring } => {
                    let c = at(*center);
                    ring.windows(2).map(|w| (at(w[0]) - c).cross(at(w[1]) - c)).sum()
                }
                NormalRule::Faces(_) => Vec3::ZERO,
            };
            // Degenerate tangents (a collapsed cage) fall back on the faces.
            let n = if n.length_squared() > 0.0 && n.is_finite() { n } else { self.face_normal(*v, &at) };
            normals.push(n.normalize_or(Vec3::Z));
        }
        (positions, normals)
    }

    /// Area-weighted normal of the faces around finest-level vertex `v` (Newell).
    fn face_normal(&self, v: u32, at: &dyn Fn(u32) -> Vec3) -> Vec3 {
        let mut n = Vec3::ZERO;
        for &f in self.vertex_faces.get(v as usize) {
            let (Some(&a), Some(&b)) = (self.final_offsets.get(f as usize), self.final_offsets.get(f as usize + 1))
            else {
                continue;
            };
            let poly = &self.final_indices[a..b];
            for (k, &p) in poly.iter().enumerate() {
                n += at(p).cross(at(poly[(k + 1) % poly.len()]));
            }
        }
        n
    }
}

#[cfg(test)]
mod tests;
