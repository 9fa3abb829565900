//! Face-varying channels: values per face-vertex, shared between faces where
//! their indices agree, refined with the vertex topology (OpenSubdiv's
//! `Vtr::FVarLevel`, `Vtr::FVarRefinement` and `Far::PrimvarRefiner`'s
//! `interpFVar*` and `limitFVar`).
//!
//! Each level records, per vertex, its distinct values (one per region of faces
//! that share an index there) and, per value, its rule:
//! - **matched**: the channel is continuous around the vertex, which then follows
//!   the vertex's own masks (creases, corners and their decay included), reading
//!   values where the vertex masks read points;
//! - **corner**: the value stays put;
//! - **crease**: the value lies on the channel's boundary and follows the crease
//!   masks along it (`3/4 v + 1/8 (a + b)`, limit `2/3 v + 1/6 (a + b)`), `a` and
//!   `b` the values at the far ends of the boundary edges in the value's region;
//! - **semi-sharp**: a corner while semi-sharp edges inside its region (or the
//!   vertex) are sharp, blended into a crease as they decay.
//!
//! Edge points on a discontinuous edge are the midpoints of the edge's two values
//! on each side; face points average the face's values.

use crate::limit::limit_position;
use crate::refine::{Mask, edge_point, face_point, half, transition_weight, vertex_point};
use crate::stencil::Stencil;
use crate::topology::{INFINITELY_SHARP, Level};
use crate::{Boundary, FVarLinear, Options, Scheme};

/// A face corner: (face, position in the face).
type FaceCorner = (u32, u32);

/// The faces around a value's vertex that share it, counterclockwise: the crease
/// ends are the next corner of `start` and the previous corner of `end`.
#[derive(Debug, Clone, PartialEq)]
struct Span {
    start: FaceCorner,
    end: FaceCorner,
    /// The edges between the span's faces (kept for semi-sharp values only).
    interior: Vec<u32>,
}

/// How a value refines.
#[derive(Debug, Clone, PartialEq)]
enum ValueRule {
    Matched,
    Corner,
    Crease(Span),
    /// A corner decaying into a crease; `dependent`: sharp because the vertex's
    /// other value is (`cornersPlus1`, `cornersPlus2`), decaying with it.
    SemiSharp {
        span: Span,
        dependent: bool,
    },
}

/// The `faceVaryingLinearInterpolation` rule as the flags OpenSubdiv derives from
/// it (`FVarLevel::completeTopologyFromFaceValues`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mode {
    linear_all: bool,
    linear_boundaries: bool,
    /// `cornersPlus1` and `cornersPlus2`: a vertex's values sharpen each other.
    dependent: bool,
    plus2: bool,
    /// Values of a single face are corners (every rule but `none`).
    corners_sharp: bool,
    /// Vertices of a single face on the boundary are corners even when the vertex
    /// boundary rule leaves them smooth.
    smooth_corners_sharp: bool,
    /// Interior vertices where a seam ends (darts) are corners.
    sharpen_darts: bool,
    scheme: Scheme,
}

impl Mode {
    pub(crate) fn new(options: &Options) -> Self {
        let fv = options.fvar_linear;
        let linear_boundaries = matches!(fv, FVarLinear::All | FVarLinear::Boundaries);
        let plus2 = fv == FVarLinear::CornersPlus2;
        let corners_sharp = fv != FVarLinear::None;
        Self {
            linear_all: fv == FVarLinear::All,
            linear_boundaries,
            dependent: matches!(fv, FVarLinear::CornersPlus1 | FVarLinear::CornersPlus2),
            plus2,
            corners_sharp,
            smooth_corners_sharp: corners_sharp && options.boundary != Boundary::EdgeAndCorner,
            sharpen_darts: plus2 || linear_boundaries,
            scheme: options.scheme,
        }
    }
}

fn semi_sharp(s: f32) -> bool {
    s > 0.0 && s < INFINITELY_SHARP
}

/// What a span of faces around a vertex holds (`FVarLevel::ValueSpan`).
#[derive(Debug, Clone, Default)]
struct SpanInfo {
    size: usize,
    runs: usize,
    start: usize,
    end: usize,
    /// Discontinuous edges inside the span, plus one per further disjoint run.
    discts: usize,
    inf: usize,
    semi: usize,
    interior: Vec<u32>,
}

/// One level of a channel.
#[derive(Debug, Clone)]
pub(crate) struct FVarLevel {
    /// Per corner of the level: its value.
    face_values: Vec<u32>,
    /// The values of vertex `v` are `vertex_values[v]..vertex_values[v + 1]`.
    vertex_values: Vec<u32>,
    rules: Vec<ValueRule>,
    /// Per edge: the faces' values differ at one of its ends.
    discts: Vec<bool>,
    /// Per edge: kept linear (`boundaries` and `all`: the channel's and the mesh's
    /// boundary edges).
    linear: Vec<bool>,
}

impl FVarLevel {
    fn corner(level: &Level, (f, k): FaceCorner) -> usize {
        level.face_offsets[f as usize] + k as usize
    }

    fn next(level: &Level, (f, k): FaceCorner) -> usize {
        let n = level.face(f as usize).len() as u32;
        Self::corner(level, (f, (k + 1) % n))
    }

    fn prev(level: &Level, (f, k): FaceCorner) -> usize {
        let n = level.face(f as usize).len() as u32;
        Self::corner(level, (f, (k + n - 1) % n))
    }

    /// The values at the far ends of a crease span's boundary edges.
    fn ends(&self, level: &Level, span: &Span) -> [u32; 2] {
        [self.face_values[Self::next(level, span.start)], self.face_values[Self::prev(level, span.end)]]
    }

    fn row(&self, mask: &Mask) -> Vec<(u32, f64)> {
        mask.iter().map(|&(c, w)| (self.face_values[c], w)).collect()
    }

    /// The faces around `v` with `v`'s position in each: its ring when manifold.
    fn around(level: &Level, v: usize) -> Vec<FaceCorner> {
        match &level.rings[v] {
            Some(ring) => ring.faces.iter().map(|&(f, c)| (f, c as u32)).collect(),
            None => level
                .vertex_faces
                .get(v)
                .iter()
                .map(|&f| (f, (level.corner_of(f, v as u32) - level.face_offsets[f as usize]) as u32))
                .collect(),
        }
    }

    /// The base level from one index per corner of `level` (whose rings are
    /// computed), and the stencil that gathers its values from the indexed ones.
    pub(crate) fn base(level: &Level, indices: &[u32], mode: &Mode) -> (Self, Stencil) {
        let nv = level.vertex_count;
        let ne = level.edges.len();
        let mut face_values = vec![0u32; level.face_verts.len()];
        let mut vertex_values = Vec::with_capacity(nv + 1);
        vertex_values.push(0u32);
        let mut gather = Stencil::new();
        let mut distinct: Vec<u32> = Vec::new();
        for v in 0..nv {
            let first = vertex_values[v];
            distinct.clear();
            for fc in Self::around(level, v) {
                let c = Self::corner(level, fc);
                let index = indices.get(c).copied().unwrap_or(0);
                let s = match distinct.iter().position(|&x| x == index) {
                    Some(s) => s,
                    None => {
                        distinct.push(index);
                        distinct.len() - 1
                    }
                };
                face_values[c] = first + s as u32;
            }
            for &index in &distinct {
                gather.push_row(&[(index, 1.0)]);
            }
            vertex_values.push(first + distinct.len() as u32);
        }

        let boundary_edge = |e: usize| level.edge_faces.get(e).len() == 1;
        let discts: Vec<bool> = (0..ne)
            .map(|e| {
                let faces = level.edge_faces.get(e);
                faces.len() >= 2
                    && level.edges[e].iter().any(|&u| {
                        let first = face_values[level.corner_of(faces[0], u)];
                        faces[1..].iter().any(|&f| face_values[level.corner_of(f, u)] != first)
                    })
            })
            .collect();
        let linear = (0..ne).map(|e| mode.linear_boundaries && (discts[e] || boundary_edge(e))).collect();

        let mut mismatch = vec![false; nv];
        for (e, _) in discts.iter().enumerate().filter(|(_, d)| **d) {
            for &u in &level.edges[e] {
                mismatch[u as usize] = true;
            }
        }
        let mut fvar = Self {
            rules: vec![ValueRule::Matched; *vertex_values.last().unwrap_or(&0) as usize],
            face_values,
            vertex_values,
            discts,
            linear,
        };
        for (v, mismatched) in mismatch.iter_mut().enumerate() {
            let faces = level.vertex_faces.get(v).len();
            let count = (fvar.vertex_values[v + 1] - fvar.vertex_values[v]) as usize;
            if faces == 0 {
                continue;
            }
            let boundary = level.vertex_edges.get(v).iter().any(|&e| boundary_edge(e as usize));
            if boundary && !*mismatched && (mode.linear_boundaries || (faces == 1 && mode.smooth_corners_sharp)) {
                *mismatched = true;
            }
            if level.rings[v].is_none() && count > 1 {
                *mismatched = true;
            }
            if *mismatched {
                fvar.classify(level, v, mode);
            }
        }
        (fvar, gather)
    }

    /// The rules of the values of mismatched vertex `v` of the base level
    /// (`completeTopologyFromFaceValues`, `gatherValueSpans`).
    fn classify(&mut self, level: &Level, v: usize, mode: &Mode) {
        let first = self.vertex_values[v] as usize;
        let count = self.vertex_values[v + 1] as usize - first;
        let Some(ring) = &level.rings[v] else {
            // Values at non-manifold vertices are corners.
            self.rules[first..first + count].fill(ValueRule::Corner);
            return;
        };
        let n = ring.faces.len();
        let sibling = |i: usize| {
            let (f, c) = ring.faces[i];
            self.face_values[level.face_offsets[f as usize] + c] as usize - first
        };
        let mut spans = vec![SpanInfo::default(); count];
        let tally = |info: &mut SpanInfo, e: u32| {
            if self.discts[e as usize] {
                info.discts += 1;
            } else {
                let s = level.edge_sharpness[e as usize];
                if s >= INFINITELY_SHARP {
                    info.inf += 1;
                } else if s > 0.0 {
                    info.semi += 1;
                }
                info.interior.push(e);
            }
        };
        if count == 1 && !ring.boundary {
            // A dart: one value all round, cut open at the first discontinuous edge.
            let cut = (0..n).find(|&i| self.discts[ring.edges[i] as usize]).unwrap_or(0);
            let info = &mut spans[0];
            (info.size, info.runs, info.start, info.end) = (n, 1, cut, (cut + n - 1) % n);
            for i in (0..n).filter(|&i| i != cut) {
                tally(info, ring.edges[i]);
            }
        } else {
            // Runs of faces sharing a value; an interior ring starts where one begins.
            let r =
                if ring.boundary { 0 } else { (0..n).find(|&i| sibling(i) != sibling((i + n - 1) % n)).unwrap_or(0) };
            for j in 0..n {
                let i = (r + j) % n;
                let s = sibling(i);
                let info = &mut spans[s];
                if j > 0 && s == sibling((i + n - 1) % n) {
                    // Face i follows face i - 1 across ring edge i.
                    tally(info, ring.edges[i]);
                    info.end = i;
                } else {
                    if info.runs > 0 {
                        info.discts += 1;
                    }
                    info.runs += 1;
                    (info.start, info.end) = (i, i);
                }
                info.size += 1;
            }
        }

        let sharpness = level.vertex_sharpness[v];
        let mut all_sharp = mode.linear_boundaries
            || sharpness >= INFINITELY_SHARP
            || (mode.dependent && count > 2)
            || (mode.sharpen_darts && count == 1 && !ring.boundary);
        let mut dependent_pair = false;
        if !all_sharp && mode.dependent && count == 2 {
            let (a, b) = (&spans[0], &spans[1]);
            all_sharp = a.inf > 0 || b.inf > 0 || a.discts > 0 || b.discts > 0;
            if mode.plus2 {
                all_sharp |= a.size == 1 || b.size == 1;
            }
            dependent_pair = (a.semi > 0) != (b.semi > 0);
        }
        let at = |i: usize| -> FaceCorner { (ring.faces[i].0, ring.faces[i].1 as u32) };
        for (s, info) in spans.into_iter().enumerate() {
            let corner = info.discts > 0 || all_sharp || info.inf > 0 || (info.size == 1 && mode.corners_sharp);
            let semi = info.semi > 0 || semi_sharp(sharpness);
            let span = Span {
                start: at(info.start),
                end: at(info.end),
                interior: if semi || dependent_pair { info.interior } else { Vec::new() },
            };
            self.rules[first + s] = if corner {
                ValueRule::Corner
            } else if semi {
                ValueRule::SemiSharp { span, dependent: false }
            } else if dependent_pair {
                ValueRule::SemiSharp { span, dependent: true }
            } else {
                ValueRule::Crease(span)
            };
        }
    }

    /// The child rules of vertex `v`'s values (spans still in the parent's terms):
    /// semi-sharp values become creases once nothing sharp is left in their span
    /// (`FVarRefinement::reclassifySemisharpValues`).
    fn reclassify(level: &Level, child: &Level, child_vertex: usize, v: u32, rules: &[ValueRule]) -> Vec<ValueRule> {
        let mut out = rules.to_vec();
        let edges = level.vertex_edges.get(v as usize);
        let parent_semi = semi_sharp(level.vertex_sharpness[v as usize])
            || edges.iter().any(|&e| semi_sharp(level.edge_sharpness[e as usize]));
        if !parent_semi || child.vertex_sharpness[child_vertex] > 0.0 {
            return out;
        }
        let child_semi = |e: u32| semi_sharp(child.edge_sharpness[half(level, e, v) as usize]);
        let any_left = edges.iter().any(|&e| child_semi(e));
        for rule in &mut out {
            if let ValueRule::SemiSharp { span, dependent } = rule
                && (!any_left || (!*dependent && !span.interior.iter().any(|&e| child_semi(e))))
            {
                *rule = ValueRule::Crease(span.clone());
            }
        }
        if out.len() == 2 {
            for s in 0..2 {
                let other_semi = matches!(out[1 - s], ValueRule::SemiSharp { .. });
                if let ValueRule::SemiSharp { dependent, .. } = &mut out[s]
                    && *dependent
                    && !other_semi
                {
                    *dependent = false;
                }
            }
        }
        out
    }

    /// The fractional weight of the corner rule of a semi-sharp value of `v` as it
    /// decays (`FVarRefinement::getFractionalWeight`).
    fn fractional(level: &Level, child: &Level, child_vertex: usize, v: u32, span: &Span) -> f64 {
        let parent: Vec<f32> = span.interior.iter().map(|&e| level.edge_sharpness[e as usize]).collect();
        let children: Vec<f32> =
            span.interior.iter().map(|&e| child.edge_sharpness[half(level, e, v) as usize]).collect();
        transition_weight(level.vertex_sharpness[v as usize], child.vertex_sharpness[child_vertex], &parent, &children)
    }

    /// The child face of parent corner `(f, k)` at the corner's vertex, and that
    /// vertex's position in it (`refine::step`'s face numbering).
    fn child_corner(level: &Level, scheme: Scheme, (f, k): FaceCorner) -> FaceCorner {
        match scheme {
            Scheme::CatmullClark => ((level.face_offsets[f as usize] + k as usize) as u32, 0),
            Scheme::Loop => (4 * f + k, 0),
        }
    }

    fn child_span(level: &Level, scheme: Scheme, v: u32, span: &Span) -> Span {
        Span {
            start: Self::child_corner(level, scheme, span.start),
            end: Self::child_corner(level, scheme, span.end),
            interior: span.interior.iter().map(|&e| half(level, e, v)).collect(),
        }
    }

    /// The next level (on `child`, refined from `level` by `refine::step`) and the
    /// stencil that computes its values from this level's.
    pub(crate) fn refine(&self, level: &Level, child: &Level, options: &Options, mode: &Mode) -> (Self, Stencil) {
        let scheme = options.scheme;
        let nf = level.face_count();
        let ne = level.edges.len();
        let nv = level.vertex_count;
        let edge_base = if scheme == Scheme::CatmullClark { nf } else { 0 };
        let vert_base = edge_base + ne;
        let mut stencil = Stencil::new();
        let mut rules: Vec<ValueRule> = Vec::with_capacity(self.rules.len() * 4);
        // The first value of each child vertex, and the end.
        let mut offsets: Vec<u32> = Vec::with_capacity(child.vertex_count + 1);
        let push = |stencil: &mut Stencil, rules: &mut Vec<ValueRule>, row: &[(u32, f64)], rule| {
            stencil.push_row(row);
            rules.push(rule);
        };

        if scheme == Scheme::CatmullClark {
            for f in 0..nf as u32 {
                offsets.push(rules.len() as u32);
                push(&mut stencil, &mut rules, &self.row(&face_point(level, f)), ValueRule::Matched);
            }
        }
        for e in 0..ne as u32 {
            offsets.push(rules.len() as u32);
            let [a, b] = level.edges[e as usize];
            let faces = level.edge_faces.get(e as usize);
            let midpoint = |f: u32| {
                [(self.face_values[level.corner_of(f, a)], 0.5), (self.face_values[level.corner_of(f, b)], 0.5)]
            };
            if self.discts[e as usize] {
                // One value per side, each the midpoint of that side's values.
                for &f in faces {
                    let fe = level.face_edge_ids(f as usize);
                    let i = fe.iter().position(|&x| x == e).unwrap_or(0) as u32;
                    let n = fe.len() as u32;
                    let rule = if mode.linear_boundaries {
                        ValueRule::Corner
                    } else {
                        let (start, end) = match scheme {
                            Scheme::CatmullClark => {
                                let first = level.face_offsets[f as usize] as u32;
                                ((first + (i + 1) % n, 3), (first + i, 1))
                            }
                            Scheme::Loop => ((4 * f + (i + 1) % 3, 2), (4 * f + i, 1)),
                        };
                        ValueRule::Crease(Span { start, end, interior: Vec::new() })
                    };
                    push(&mut stencil, &mut rules, &midpoint(f), rule);
                }
            } else {
                let f0 = faces.first().copied().unwrap_or(0);
                let (row, rule) = if self.linear[e as usize] {
                    (midpoint(f0).to_vec(), ValueRule::Corner)
                } else if mode.linear_all {
                    (midpoint(f0).to_vec(), ValueRule::Matched)
                } else {
                    (self.row(&edge_point(level, options, e)), ValueRule::Matched)
                };
                push(&mut stencil, &mut rules, &row, rule);
            }
        }
        for v in 0..nv as u32 {
            offsets.push(rules.len() as u32);
            let (a, b) = (self.vertex_values[v as usize], self.vertex_values[v as usize + 1]);
            let child_vertex = vert_base + v as usize;
            let parent = &self.rules[a as usize..b as usize];
            if parent == [ValueRule::Matched] {
                let row =
                    if mode.linear_all { vec![(a, 1.0)] } else { self.row(&vertex_point(level, options, v).mask) };
                push(&mut stencil, &mut rules, &row, ValueRule::Matched);
            } else if !parent.is_empty() {
                let next = Self::reclassify(level, child, child_vertex, v, parent);
                for (s, rule) in next.iter().enumerate() {
                    let value = a + s as u32;
                    let crease = match (rule, &parent[s]) {
                        _ if mode.linear_all => None,
                        (ValueRule::Crease(_), ValueRule::Crease(span)) => Some((span, 0.0)),
                        (ValueRule::Crease(_), ValueRule::SemiSharp { span, dependent }) => {
                            let from = match parent.get(1 - s.min(1)) {
                                Some(ValueRule::SemiSharp { span: other, .. }) if *dependent && parent.len() == 2 => {
                                    other
                                }
                                _ => span,
                            };
                            Some((span, Self::fractional(level, child, child_vertex, v, from)))
                        }
                        _ => None,
                    };
                    let row = match crease {
                        Some((span, w)) => {
                            let [e0, e1] = self.ends(level, span);
                            let ew = (1.0 - w) * 0.125;
                            vec![(value, (1.0 - w) * 0.75 + w), (e0, ew), (e1, ew)]
                        }
                        None => vec![(value, 1.0)],
                    };
                    let child_rule = match rule {
                        ValueRule::Crease(span) => ValueRule::Crease(Self::child_span(level, scheme, v, span)),
                        ValueRule::SemiSharp { span, dependent } => ValueRule::SemiSharp {
                            span: Self::child_span(level, scheme, v, span),
                            dependent: *dependent,
                        },
                        other => other.clone(),
                    };
                    push(&mut stencil, &mut rules, &row, child_rule);
                }
            }
        }
        offsets.push(rules.len() as u32);

        // Child corners, in `refine::step`'s face order.
        let mut face_values = Vec::with_capacity(child.face_verts.len());
        let vertex_value = |f: usize, i: usize| {
            let v = level.face(f)[i] as usize;
            let s = self.face_values[level.face_offsets[f] + i] - self.vertex_values[v];
            offsets[vert_base + v] + s
        };
        let edge_value = |f: usize, i: usize| {
            let e = level.face_edge_ids(f)[i] as usize;
            let side = if self.discts[e] {
                level.edge_faces.get(e).iter().position(|&x| x as usize == f).unwrap_or(0) as u32
            } else {
                0
            };
            offsets[edge_base + e] + side
        };
        let face_value = |f: usize| offsets[f];
        for f in 0..nf {
            let n = level.face(f).len();
            match scheme {
                Scheme::CatmullClark => {
                    let fp = face_value(f);
                    for i in 0..n {
                        let prev = (i + n - 1) % n;
                        face_values.extend([vertex_value(f, i), edge_value(f, i), fp, edge_value(f, prev)]);
                    }
                }
                Scheme::Loop => {
                    for i in 0..3 {
                        face_values.extend([vertex_value(f, i), edge_value(f, i), edge_value(f, (i + 2) % 3)]);
                    }
                    face_values.extend([edge_value(f, 0), edge_value(f, 1), edge_value(f, 2)]);
                }
            }
        }
        let mut discts = vec![false; child.edges.len()];
        let mut linear = vec![false; child.edges.len()];
        for e in 0..ne {
            for h in [2 * e, 2 * e + 1] {
                discts[h] = self.discts[e];
                linear[h] = self.linear[e];
            }
        }
        (Self { face_values, vertex_values: offsets, rules, discts, linear }, stencil)
    }

    /// This (finest) level's values -> their limits (`limitFVar`); `level`'s rings
    /// are computed.
    pub(crate) fn limit(&self, level: &Level, mode: &Mode) -> Stencil {
        let mut stencil = Stencil::new();
        for v in 0..level.vertex_count {
            for value in self.vertex_values[v]..self.vertex_values[v + 1] {
                let row = match &self.rules[value as usize] {
                    _ if mode.linear_all => vec![(value, 1.0)],
                    ValueRule::Matched => self.row(&limit_position(level, mode.scheme, v as u32)),
                    ValueRule::Crease(span) => {
                        let [a, b] = self.ends(level, span);
                        vec![(value, 2.0 / 3.0), (a, 1.0 / 6.0), (b, 1.0 / 6.0)]
                    }
                    _ => vec![(value, 1.0)],
                };
                stencil.push_row(&row);
            }
        }
        stencil
    }

    /// The values at the corners of `level`'s faces fanned into triangles as
    /// `Surface::new` fans them, holes left out.
    pub(crate) fn triangles(&self, level: &Level) -> Vec<[u32; 3]> {
        let mut triangles = Vec::new();
        for f in 0..level.face_count() {
            if level.hole[f] {
                continue;
            }
            let start = level.face_offsets[f];
            let corners = &self.face_values[start..start + level.face(f).len()];
            for k in 1..corners.len() - 1 {
                triangles.push([corners[0], corners[k], corners[k + 1]]);
            }
        }
        triangles
    }
}
