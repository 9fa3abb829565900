//! One level of a subdivision hierarchy: faces, edges, incidences, sharpness, and
//! the ordered one-ring of each vertex.

use std::collections::HashMap;

/// Sharpness at or above which a crease or corner never decays (OpenSubdiv's
/// `Sdc::Crease::SHARPNESS_INFINITE`).
pub const INFINITELY_SHARP: f32 = 10.0;

/// Compressed lists: the items of list `i` are `items[offsets[i]..offsets[i + 1]]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Lists {
    offsets: Vec<usize>,
    items: Vec<u32>,
}

impl Lists {
    /// Lists `0..n` from (list, item) pairs, items in pair order.
    fn from_pairs(n: usize, pairs: impl Iterator<Item = (u32, u32)> + Clone) -> Self {
        let mut offsets = vec![0usize; n + 1];
        for (l, _) in pairs.clone() {
            offsets[l as usize + 1] += 1;
        }
        for i in 0..n {
            offsets[i + 1] += offsets[i];
        }
        let mut fill = offsets.clone();
        let mut items = vec![0u32; offsets[n]];
        for (l, item) in pairs {
            items[fill[l as usize]] = item;
            fill[l as usize] += 1;
        }
        Self { offsets, items }
    }

    pub(crate) fn get(&self, i: usize) -> &[u32] {
        match (self.offsets.get(i), self.offsets.get(i + 1)) {
            (Some(&a), Some(&b)) => &self.items[a..b],
            _ => &[],
        }
    }
}

/// The ordered fan of faces around a manifold vertex, counterclockwise (with the
/// faces' winding): face `i` lies between ring edges `i` and `i + 1`. An interior
/// ring is cyclic (`edges.len() == faces.len()`); a boundary ring starts at the
/// leading boundary edge and has one edge more than faces.
#[derive(Debug, Clone)]
pub(crate) struct Ring {
    /// (face, corner of the vertex in that face).
    pub faces: Vec<(u32, usize)>,
    pub edges: Vec<u32>,
    pub boundary: bool,
}

/// A vertex's subdivision rule (OpenSubdiv's `Sdc::Crease::Rule`; a dart is smooth).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Rule {
    Smooth,
    /// Two sharp edges: the ring positions of the two.
    Crease,
    Corner,
}

#[derive(Debug, Clone)]
pub(crate) struct Level {
    pub vertex_count: usize,
    pub face_offsets: Vec<usize>,
    pub face_verts: Vec<u32>,
    /// Per face corner: the edge from this corner to the next.
    pub face_edges: Vec<u32>,
    pub hole: Vec<bool>,
    pub edges: Vec<[u32; 2]>,
    pub edge_sharpness: Vec<f32>,
    pub edge_faces: Lists,
    pub vertex_faces: Lists,
    pub vertex_edges: Lists,
    pub vertex_sharpness: Vec<f32>,
    /// `None` for non-manifold vertices; computed on the base level (to find them)
    /// and by [`Level::compute_rings`] on the finest (for the limit masks), empty
    /// on the levels between.
    pub rings: Vec<Option<Ring>>,
}

/// Why faces cannot make a level.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TopologyError {
    IndexOutOfRange { face: usize, index: u32 },
    TooFewVertices { face: usize },
    RepeatedVertex { face: usize },
}

impl Level {
    /// The base level from faces; `creases` maps (low, high) vertex pairs to
    /// sharpness. Boundary and non-manifold edges become infinitely sharp, and so do
    /// non-manifold vertices (as OpenSubdiv sharpens them on its base level).
    pub fn new(
        vertex_count: usize,
        face_counts: &[u32],
        face_verts: Vec<u32>,
        hole: Vec<bool>,
        creases: &HashMap<(u32, u32), f32>,
        vertex_sharpness: Vec<f32>,
        base: bool,
    ) -> Result<Self, TopologyError> {
        let mut face_offsets = Vec::with_capacity(face_counts.len() + 1);
        face_offsets.push(0usize);
        for (f, &c) in face_counts.iter().enumerate() {
            if c < 3 {
                return Err(TopologyError::TooFewVertices { face: f });
            }
            face_offsets.push(face_offsets[f] + c as usize);
        }
        if let Some(&end) = face_offsets.last()
            && end != face_verts.len()
        {
            return Err(TopologyError::TooFewVertices { face: face_counts.len() });
        }
        for f in 0..face_counts.len() {
            let verts = &face_verts[face_offsets[f]..face_offsets[f + 1]];
            if let Some(&index) = verts.iter().find(|&&v| v as usize >= vertex_count) {
                return Err(TopologyError::IndexOutOfRange { face: f, index });
            }
            for (i, v) in verts.iter().enumerate() {
                if verts[i + 1..].contains(v) {
                    return Err(TopologyError::RepeatedVertex { face: f });
                }
            }
        }

        // Edges, with the direction of their first use for the manifold test.
        let mut edge_of: HashMap<(u32, u32), u32> = HashMap::with_capacity(face_verts.len());
        let mut edges: Vec<[u32; 2]> = Vec::new();
        let mut uses: Vec<(u32, bool)> = Vec::new(); // (faces, consistent winding)
        let mut face_edges = vec![0u32; face_verts.len()];
        for f in 0..face_counts.len() {
            let (a, b) = (face_offsets[f], face_offsets[f + 1]);
            for c in a..b {
                let v0 = face_verts[c];
                let v1 = face_verts[if c + 1 == b { a } else { c + 1 }];
                let key = (v0.min(v1), v0.max(v1));
                let e = match edge_of.get(&key) {
                    Some(&e) => {
                        let first = edges[e as usize];
                        let u = &mut uses[e as usize];
                        // A second use must run the other way.
                        u.1 &= u.0 == 1 && first == [v1, v0];
                        u.0 += 1;
                        e
                    }
                    None => {
                        let e = edges.len() as u32;
                        edges.push([v0, v1]);
                        uses.push((1, true));
                        edge_of.insert(key, e);
                        e
                    }
                };
                face_edges[c] = e;
            }
        }
        let edge_sharpness: Vec<f32> = edges
            .iter()
            .zip(&uses)
            .map(|(&[a, b], &(n, consistent))| {
                if n != 2 || !consistent {
                    INFINITELY_SHARP
                } else {
                    creases.get(&(a.min(b), a.max(b))).copied().unwrap_or(0.0)
                }
            })
            .collect();

        let mut hole = hole;
        hole.resize(face_counts.len(), false);
        let mut vertex_sharpness = vertex_sharpness;
        vertex_sharpness.resize(vertex_count, 0.0);
        let mut level = Self::from_parts(
            vertex_count,
            face_offsets,
            face_verts,
            face_edges,
            edges,
            edge_sharpness,
            hole,
            vertex_sharpness,
        );
        if base {
            level.compute_rings();
            for v in 0..vertex_count {
                if level.rings[v].is_none() && !level.vertex_faces.get(v).is_empty() {
                    level.vertex_sharpness[v] = INFINITELY_SHARP;
                }
            }
        }
        Ok(level)
    }

    /// A level from faces and edges already numbered (a refinement's child, whose
    /// topology follows from its parent's), computing the incidences.
    #[expect(clippy::too_many_arguments, reason = "the parts of a level, each built by the caller")]
    pub fn from_parts(
        vertex_count: usize,
        face_offsets: Vec<usize>,
        face_verts: Vec<u32>,
        face_edges: Vec<u32>,
        edges: Vec<[u32; 2]>,
        edge_sharpness: Vec<f32>,
        hole: Vec<bool>,
        vertex_sharpness: Vec<f32>,
    ) -> Self {
        let faces = face_offsets.len() - 1;
        let corners = (0..faces).flat_map(|f| (face_offsets[f]..face_offsets[f + 1]).map(move |c| (f, c)));
        let edge_faces = Lists::from_pairs(edges.len(), corners.clone().map(|(f, c)| (face_edges[c], f as u32)));
        let vertex_faces = Lists::from_pairs(vertex_count, corners.map(|(f, c)| (face_verts[c], f as u32)));
        let vertex_edges = Lists::from_pairs(
            vertex_count,
            edges.iter().enumerate().flat_map(|(e, &[a, b])| [(a, e as u32), (b, e as u32)]),
        );
        Self {
            vertex_count,
            face_offsets,
            face_verts,
            face_edges,
            hole,
            edges,
            edge_sharpness,
            edge_faces,
            vertex_faces,
            vertex_edges,
            vertex_sharpness,
            rings: Vec::new(),
        }
    }

    /// The ordered one-ring of every vertex.
    pub fn compute_rings(&mut self) {
        if self.rings.len() != self.vertex_count {
            self.rings = (0..self.vertex_count).map(|v| self.ring(v as u32)).collect();
        }
    }

    /// Whether `v` is a manifold interior vertex: from its ring when rings are
    /// computed, else from its counts (between the base and the finest level only
    /// children of manifold vertices can be smooth, and for them the counts decide).
    pub fn is_interior(&self, v: u32) -> bool {
        if let Some(ring) = self.rings.get(v as usize) {
            return ring.as_ref().is_some_and(|r| !r.boundary);
        }
        let edges = self.vertex_edges.get(v as usize);
        edges.len() == self.vertex_faces.get(v as usize).len()
            && edges.len() >= 2
            && edges.iter().all(|&e| self.edge_faces.get(e as usize).len() == 2)
    }

    pub fn face_count(&self) -> usize {
        self.face_offsets.len() - 1
    }

    pub fn face(&self, f: usize) -> &[u32] {
        &self.face_verts[self.face_offsets[f]..self.face_offsets[f + 1]]
    }

    pub fn face_edge_ids(&self, f: usize) -> &[u32] {
        &self.face_edges[self.face_offsets[f]..self.face_offsets[f + 1]]
    }

    pub fn face_counts(&self) -> Vec<u32> {
        self.face_offsets.windows(2).map(|w| (w[1] - w[0]) as u32).collect()
    }

    /// The corner (index into `face_verts`) of vertex `v` in face `f`; the face's
    /// first corner when `v` is not one of its vertices (callers pass incident pairs).
    pub fn corner_of(&self, f: u32, v: u32) -> usize {
        let start = self.face_offsets[f as usize];
        start + self.face(f as usize).iter().position(|&x| x == v).unwrap_or(0)
    }

    /// The corner of vertex `v`, an end of edge `e`, in the edge's first face.
    pub fn edge_corner(&self, e: u32, v: u32) -> usize {
        // Every edge is some face's (levels are built from faces).
        let f = self.edge_faces.get(e as usize).first().copied().unwrap_or(0);
        self.corner_of(f, v)
    }

    /// The other end of edge `e` from `v`.
    pub fn other(&self, e: u32, v: u32) -> u32 {
        let [a, b] = self.edges[e as usize];
        if a == v { b } else { a }
    }

    /// The counterclockwise fan around `v`, or `None` when `v` is not manifold
    /// (several fans, an edge used by more than two faces, or inconsistent winding).
    fn ring(&self, v: u32) -> Option<Ring> {
        let faces = self.vertex_faces.get(v as usize);
        if faces.is_empty() {
            return None;
        }
        // Per incident face: (face, corner, out edge, in edge).
        let mut steps: Vec<(u32, usize, u32, u32)> = Vec::with_capacity(faces.len());
        for &f in faces {
            let verts = self.face(f as usize);
            let c = verts.iter().position(|&x| x == v)?;
            let ids = self.face_edge_ids(f as usize);
            let n = verts.len();
            steps.push((f, c, ids[c], ids[(c + n - 1) % n]));
        }
        if self.vertex_edges.get(v as usize).iter().any(|&e| self.edge_sharpness_is_nonmanifold(e)) {
            return None;
        }
        // A boundary fan starts at the face whose out edge no face enters by.
        let start = steps.iter().position(|s| !steps.iter().any(|t| t.3 == s.2)).unwrap_or(0);
        let boundary = steps.iter().any(|s| !steps.iter().any(|t| t.3 == s.2));
        let mut ring =
            Ring { faces: Vec::with_capacity(steps.len()), edges: Vec::with_capacity(steps.len() + 1), boundary };
        let mut used = vec![false; steps.len()];
        let mut k = start;
        loop {
            used[k] = true;
            let (f, c, out, inn) = steps[k];
            ring.edges.push(out);
            ring.faces.push((f, c));
            match steps.iter().position(|t| t.2 == inn) {
                Some(next) if next == start && !boundary => break,
                Some(next) if !used[next] => k = next,
                Some(_) => return None,
                None => {
                    if !boundary {
                        return None;
                    }
                    ring.edges.push(inn);
                    break;
                }
            }
        }
        let edge_count = self.vertex_edges.get(v as usize).len();
        (used.iter().all(|&u| u) && ring.edges.len() == edge_count).then_some(ring)
    }

    fn edge_sharpness_is_nonmanifold(&self, e: u32) -> bool {
        self.edge_faces.get(e as usize).len() > 2
    }

    /// Sharpness of `v`'s edges in the order of `vertex_edges`.
    pub fn incident_sharpness(&self, v: u32) -> Vec<f32> {
        self.vertex_edges.get(v as usize).iter().map(|&e| self.edge_sharpness[e as usize]).collect()
    }

    /// The rule of a vertex of sharpness `vertex` whose edges have `edges` sharpness.
    pub fn rule(vertex: f32, edges: &[f32]) -> Rule {
        if vertex > 0.0 {
            return Rule::Corner;
        }
        match edges.iter().filter(|&&s| s > 0.0).count() {
            0 | 1 => Rule::Smooth,
            2 => Rule::Crease,
            _ => Rule::Corner,
        }
    }
}
