//! One refinement step: the child level and the stencil that places its vertices,
//! with OpenSubdiv's rules (`Sdc::Scheme<SCHEME_CATMARK>`, `<SCHEME_LOOP>`,
//! `Sdc::Crease`).

use crate::stencil::Stencil;
use crate::topology::{INFINITELY_SHARP, Level, Rule};
use crate::{CreaseMethod, Options, Scheme, TriangleRule};

/// One level of sharpness decay (`Sdc::Crease::decrementSharpness`).
pub(crate) fn decrement(s: f32) -> f32 {
    if s <= 0.0 {
        0.0
    } else if s >= INFINITELY_SHARP {
        INFINITELY_SHARP
    } else if s > 1.0 {
        s - 1.0
    } else {
        0.0
    }
}

/// The sharpness of the child of an edge of sharpness `s` at a vertex whose edges
/// have `around` sharpness (`Sdc::Crease::SubdivideEdgeSharpnessAtVertex`): uniform
/// decrements; Chaikin first mixes in a quarter of the average of the other
/// semi-sharp edges there.
pub(crate) fn child_edge_sharpness(method: CreaseMethod, s: f32, around: &[f32]) -> f32 {
    if method == CreaseMethod::Uniform || around.len() < 2 || s <= 0.0 || s >= INFINITELY_SHARP {
        return decrement(s);
    }
    let semi = |x: f32| x > 0.0 && x < INFINITELY_SHARP;
    let (sum, count) = around.iter().filter(|&&x| semi(x)).fold((0.0f32, 0u32), |(a, n), &x| (a + x, n + 1));
    let mut s = s;
    if count > 1 {
        let others = (sum - s) / (count - 1) as f32;
        s = 0.75 * s + 0.25 * others;
    }
    let s = s - 1.0;
    if s > 0.0 { s } else { 0.0 }
}

/// The fractional weight of a vertex's parent rule when the rule changes with the
/// decay (`Sdc::Crease::ComputeFractionalWeightAtVertex`).
pub(crate) fn transition_weight(parent_vertex: f32, child_vertex: f32, parent: &[f32], child: &[f32]) -> f64 {
    let mut sum = 0.0f64;
    let mut count = 0u32;
    if parent_vertex > 0.0 && child_vertex <= 0.0 {
        sum += f64::from(parent_vertex);
        count += 1;
    }
    for (&p, &c) in parent.iter().zip(child) {
        if p > 0.0 && c <= 0.0 {
            sum += f64::from(p);
            count += 1;
        }
    }
    if count == 0 { 0.0 } else { (sum / f64::from(count)).min(1.0) }
}

pub(crate) struct Step {
    pub child: Level,
    pub stencil: Stencil,
}

/// A weighted sum over a level's corners (face-vertex slots, indices into
/// `Level::face_verts`), merged when pushed into a stencil: vertex data reads a
/// corner's vertex, a face-varying channel the value the corner's face holds there.
/// Masks name corners rather than vertices so that both refinements share them.
pub(crate) type Mask = Vec<(usize, f64)>;

/// The child edge of parent edge `e` at its end `v`: edge `e` splits into child
/// edges `2 e` (at its first end) and `2 e + 1` (at its second).
pub(crate) fn half(level: &Level, e: u32, v: u32) -> u32 {
    2 * e + u32::from(level.edges[e as usize][0] != v)
}

fn scaled(mask: &Mask, w: f64) -> impl Iterator<Item = (usize, f64)> + '_ {
    mask.iter().map(move |&(i, x)| (i, x * w))
}

/// The face point of `f` (Catmull-Clark): the average of its corners.
pub(crate) fn face_point(level: &Level, f: u32) -> Mask {
    let start = level.face_offsets[f as usize];
    let n = level.face(f as usize).len();
    let w = 1.0 / n as f64;
    (start..start + n).map(|c| (c, w)).collect()
}

/// The mask of `v`'s rule (`v` has faces), `sharp` the sharpness of its edges in
/// `vertex_edges` order.
fn vertex_mask(level: &Level, scheme: Scheme, v: u32, rule: Rule, sharp: &[f32]) -> Mask {
    let edges = level.vertex_edges.get(v as usize);
    let faces = level.vertex_faces.get(v as usize);
    let me = faces.first().map_or(0, |&f| level.corner_of(f, v));
    let end = |e: u32| level.edge_corner(e, level.other(e, v));
    match rule {
        Rule::Corner => vec![(me, 1.0)],
        Rule::Crease => {
            let mut m = vec![(me, 0.75)];
            for (&e, _) in edges.iter().zip(sharp).filter(|(_, s)| **s > 0.0) {
                m.push((end(e), 0.125));
            }
            m
        }
        Rule::Smooth => {
            let interior = level.is_interior(v);
            if !interior || faces.len() != edges.len() || faces.len() < 2 {
                return vec![(me, 1.0)];
            }
            let n = faces.len() as f64;
            match scheme {
                Scheme::CatmullClark => {
                    let mut m = vec![(me, (n - 2.0) / n)];
                    let w = 1.0 / (n * n);
                    for &e in edges {
                        m.push((end(e), w));
                    }
                    for &f in faces {
                        m.extend(scaled(&face_point(level, f), w));
                    }
                    m
                }
                Scheme::Loop => {
                    let (vw, ew) = if faces.len() == 6 {
                        (0.625, 0.0625)
                    } else {
                        let beta = 0.25 * (std::f64::consts::TAU / n).cos() + 0.375;
                        let ew = (0.625 - beta * beta) / n;
                        (1.0 - ew * n, ew)
                    };
                    let mut m = vec![(me, vw)];
                    for &e in edges {
                        m.push((end(e), ew));
                    }
                    m
                }
            }
        }
    }
}

/// The child of edge `e`: the crease midpoint, the smooth mask, or a blend of the
/// two for a crease decaying to smooth.
pub(crate) fn edge_point(level: &Level, options: &Options, e: u32) -> Mask {
    let scheme = options.scheme;
    let [a, b] = level.edges[e as usize];
    let s = level.edge_sharpness[e as usize];
    let faces = level.edge_faces.get(e as usize);
    // Every edge is some face's (levels are built from faces).
    let Some(&f0) = faces.first() else { return Vec::new() };
    let crease: Mask = vec![(level.corner_of(f0, a), 0.5), (level.corner_of(f0, b), 0.5)];
    // Sharpness >= 1 is a full crease whatever the method; below 1 a uniform
    // crease decays to smooth, a Chaikin one only when a child does.
    let child_crease = s >= 1.0
        || (options.crease_method == CreaseMethod::Chaikin && s > 0.0 && {
            let at_a = child_edge_sharpness(options.crease_method, s, &level.incident_sharpness(a));
            let at_b = child_edge_sharpness(options.crease_method, s, &level.incident_sharpness(b));
            at_a > 0.0 && at_b > 0.0
        });
    if (s > 0.0 && child_crease) || faces.len() != 2 {
        return crease;
    }
    let mut smooth: Mask = Vec::new();
    match scheme {
        Scheme::CatmullClark => {
            let tri = |f: u32| level.face(f as usize).len() == 3;
            let smooth_tris = options.triangle_rule == TriangleRule::Smooth && faces.iter().any(|&f| tri(f));
            let (vw, fws) = if smooth_tris {
                // `TRI_SUB_SMOOTH`: Hbr's weights for edges of triangles.
                let fw: Vec<f64> = faces.iter().map(|&f| if tri(f) { 0.470 } else { 0.25 }).collect();
                let mean = 0.5 * (fw[0] + fw[1]);
                (0.5 * (1.0 - 2.0 * mean), [mean, mean])
            } else {
                (0.25, [0.25, 0.25])
            };
            smooth.extend(scaled(&crease, 2.0 * vw));
            for (&f, fw) in faces.iter().zip(fws) {
                smooth.extend(scaled(&face_point(level, f), fw));
            }
        }
        Scheme::Loop => {
            smooth.extend(scaled(&crease, 0.75));
            for &f in faces {
                let start = level.face_offsets[f as usize];
                if let Some(k) = level.face(f as usize).iter().position(|&x| x != a && x != b) {
                    smooth.push((start + k, 0.125));
                }
            }
        }
    }
    if s > 0.0 {
        // A crease decaying to smooth: blend by its sharpness.
        let p = f64::from(s);
        let mut m: Mask = scaled(&smooth, 1.0 - p).collect();
        m.extend(scaled(&crease, p));
        m
    } else {
        smooth
    }
}

/// The child of vertex `v` (which has faces): its mask, and the child's vertex
/// sharpness and edge sharpness (in `vertex_edges` order).
pub(crate) struct VertexPoint {
    pub mask: Mask,
    pub sharpness: f32,
    pub edges: Vec<f32>,
}

/// The child of vertex `v`: the mask of its rule, blended with the child's rule
/// by the fractional weight where the rule changes with the decay.
pub(crate) fn vertex_point(level: &Level, options: &Options, v: u32) -> VertexPoint {
    let parent = level.incident_sharpness(v);
    let pv = level.vertex_sharpness[v as usize];
    let child: Vec<f32> = parent.iter().map(|&s| child_edge_sharpness(options.crease_method, s, &parent)).collect();
    let cv = decrement(pv);
    let prule = Level::rule(pv, &parent);
    let mask = vertex_mask(level, options.scheme, v, prule, &parent);
    let crule = Level::rule(cv, &child);
    let mask = if crule == prule || prule == Rule::Smooth {
        mask
    } else {
        let w = transition_weight(pv, cv, &parent, &child);
        let cmask = vertex_mask(level, options.scheme, v, crule, &child);
        let mut m: Mask = scaled(&mask, w).collect();
        m.extend(scaled(&cmask, 1.0 - w));
        m
    };
    VertexPoint { mask, sharpness: cv, edges: child }
}

/// Refines `level` once.
pub(crate) fn step(level: &Level, options: &Options) -> Step {
    let scheme = options.scheme;
    let nf = level.face_count();
    let ne = level.edges.len();
    let nv = level.vertex_count;
    // Child vertex numbering: CC face points, then edge points, then vertex points;
    // Loop edge points, then vertex points.
    let face_base = 0usize;
    let edge_base = if scheme == Scheme::CatmullClark { nf } else { 0 };
    let vert_base = edge_base + ne;
    let mut stencil = Stencil::new();
    let mut row: Vec<(u32, f64)> = Vec::new();
    let mut push = |stencil: &mut Stencil, mask: &Mask| {
        row.clear();
        row.extend(mask.iter().map(|&(c, w)| (level.face_verts[c], w)));
        stencil.push_row(&row);
    };

    if scheme == Scheme::CatmullClark {
        for f in 0..nf {
            push(&mut stencil, &face_point(level, f as u32));
        }
    }
    for e in 0..ne {
        push(&mut stencil, &edge_point(level, options, e as u32));
    }

    // Vertex points, and the child sharpness of every edge end.
    let mut child_vertex_sharpness = vec![0.0f32; vert_base + nv];
    // Child edges: the two halves of each parent edge (`2 e` at its first end,
    // `2 e + 1` at its second), then the edges inside each parent face.
    let mut half_sharpness = vec![0.0f32; 2 * ne];
    for v in 0..nv as u32 {
        let point = if level.vertex_faces.get(v as usize).is_empty() {
            // A vertex of no face stays where it is.
            let parent = level.incident_sharpness(v);
            let edges = parent.iter().map(|&s| child_edge_sharpness(options.crease_method, s, &parent)).collect();
            stencil.push_row(&[(v, 1.0)]);
            VertexPoint { mask: Vec::new(), sharpness: decrement(level.vertex_sharpness[v as usize]), edges }
        } else {
            let point = vertex_point(level, options, v);
            push(&mut stencil, &point.mask);
            point
        };
        child_vertex_sharpness[vert_base + v as usize] = point.sharpness;
        for (&e, &s) in level.vertex_edges.get(v as usize).iter().zip(&point.edges) {
            half_sharpness[half(level, e, v) as usize] = s;
        }
    }

    // Child faces (winding kept) and edges.
    let mut edges: Vec<[u32; 2]> = Vec::with_capacity(2 * ne + level.face_verts.len());
    for (e, &[a, b]) in level.edges.iter().enumerate() {
        let ep = (edge_base + e) as u32;
        edges.push([(vert_base + a as usize) as u32, ep]);
        edges.push([ep, (vert_base + b as usize) as u32]);
    }
    let mut offsets = vec![0usize];
    let mut verts = Vec::new();
    let mut face_edges = Vec::new();
    let mut hole = Vec::new();
    for f in 0..nf {
        let fv = level.face(f);
        let fe = level.face_edge_ids(f);
        let n = fv.len();
        let vp = |i: usize| (vert_base + fv[i] as usize) as u32;
        let ep = |i: usize| (edge_base + fe[i] as usize) as u32;
        let first_interior = edges.len() as u32;
        match scheme {
            Scheme::CatmullClark => {
                let fp = (face_base + f) as u32;
                // Interior edge i joins edge point i to the face point.
                for i in 0..n {
                    edges.push([ep(i), fp]);
                }
                let inner = |i: usize| first_interior + i as u32;
                for i in 0..n {
                    let prev = (i + n - 1) % n;
                    verts.extend([vp(i), ep(i), fp, ep(prev)]);
                    face_edges.extend([half(level, fe[i], fv[i]), inner(i), inner(prev), half(level, fe[prev], fv[i])]);
                    offsets.push(verts.len());
                    hole.push(level.hole[f]);
                }
            }
            Scheme::Loop => {
                // Interior edge k joins edge points k and k + 1.
                for k in 0..3 {
                    edges.push([ep(k), ep((k + 1) % 3)]);
                }
                let inner = |k: usize| first_interior + (k % 3) as u32;
                for i in 0..3 {
                    let prev = (i + 2) % 3;
                    verts.extend([vp(i), ep(i), ep(prev)]);
                    face_edges.extend([half(level, fe[i], fv[i]), inner(prev), half(level, fe[prev], fv[i])]);
                    offsets.push(verts.len());
                    hole.push(level.hole[f]);
                }
                verts.extend([ep(0), ep(1), ep(2)]);
                face_edges.extend([inner(0), inner(1), inner(2)]);
                offsets.push(verts.len());
                hole.push(level.hole[f]);
            }
        }
    }
    let mut edge_sharpness = half_sharpness;
    edge_sharpness.resize(edges.len(), 0.0);
    let child = Level::from_parts(
        vert_base + nv,
        offsets,
        verts,
        face_edges,
        edges,
        edge_sharpness,
        hole,
        child_vertex_sharpness,
    );
    Step { child, stencil }
}
