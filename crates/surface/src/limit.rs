//! Limit masks on the finest level: where each vertex converges to, and the
//! tangents of the limit surface there (OpenSubdiv's `assign*LimitMask` and
//! `assign*LimitTangentMasks` of `catmarkScheme.h` and `loopScheme.h`).

use crate::Scheme;
use crate::refine::Mask;
use crate::stencil::Stencil;
use crate::topology::{Level, Ring, Rule};
use std::f64::consts::PI;

/// How an output vertex gets its normal.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum NormalRule {
    /// `tangent1 x tangent2`, rows of the tangent stencils.
    Tangents(u32),
    /// The fan of a corner sector: `sum (p[e_j] - p[v]) x (p[e_j+1] - p[v])` over
    /// the sector's ring vertices, in limit positions of the finest level.
    Fan { center: u32, ring: Vec<u32> },
    /// Area-weighted normals of the incident faces (non-manifold vertices, and the
    /// control mesh itself).
    Faces(u32),
}

/// One output vertex: a finest-level vertex, and a sector of faces around it that
/// share one normal.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sector {
    pub vertex: u32,
    pub normal: NormalRule,
    /// Ring positions (indices into `Ring::faces`) of the sector's faces.
    pub faces: Vec<usize>,
}

pub(crate) struct Limit {
    pub position: Stencil,
    pub tangent1: Stencil,
    pub tangent2: Stencil,
    pub sectors: Vec<Vec<Sector>>,
}

/// The effective limit rule of `v`: CC's valence-2 smooth vertices and smooth
/// vertices that are not manifold interior ones take the corner masks.
fn limit_rule(level: &Level, scheme: Scheme, v: u32) -> Rule {
    let rule = Level::rule(level.vertex_sharpness[v as usize], &level.incident_sharpness(v));
    let interior = level.rings[v as usize].as_ref().is_some_and(|r| !r.boundary);
    let valence = level.vertex_faces.get(v as usize).len();
    match rule {
        Rule::Smooth if !interior || valence < 2 || (scheme == Scheme::CatmullClark && valence == 2) => Rule::Corner,
        r => r,
    }
}

/// The far end of ring edge `e` and the quad diagonal of ring face `(f, c)`.
fn neighbor(level: &Level, v: u32, e: u32) -> u32 {
    level.other(e, v)
}

fn diagonal(level: &Level, (f, c): (u32, usize)) -> u32 {
    let face = level.face(f as usize);
    face[(c + 2) % face.len()]
}

fn is_sharp(level: &Level, e: u32) -> bool {
    level.edge_sharpness[e as usize] > 0.0
}

/// The limit mask of `v` (which has faces) over corners of the finest level: the
/// corner, crease and smooth limit masks of its limit rule. Ring neighbours are
/// read in the ring's faces (face `i`'s next corner lies along ring edge `i`), so a
/// face-varying channel whose values match around `v` reads the same mask.
pub(crate) fn limit_position(level: &Level, scheme: Scheme, v: u32) -> Mask {
    let rule = limit_rule(level, scheme, v);
    let faces = level.vertex_faces.get(v as usize);
    let me = faces.first().map_or(0, |&f| level.corner_of(f, v));
    let ring = level.rings[v as usize].as_ref();
    match (rule, ring) {
        (Rule::Crease, _) => {
            let mut row = vec![(me, 2.0 / 3.0)];
            for &e in level.vertex_edges.get(v as usize).iter().filter(|&&e| is_sharp(level, e)) {
                row.push((level.edge_corner(e, neighbor(level, v, e)), 1.0 / 6.0));
            }
            row
        }
        (Rule::Smooth, Some(ring)) => {
            // Smooth limit rules need an interior ring (see `limit_rule`).
            let n = ring.edges.len() as f64;
            let at = |(f, c): (u32, usize), k: usize| {
                let start = level.face_offsets[f as usize];
                let len = level.face(f as usize).len();
                start + (c + k) % len
            };
            let mut row = Vec::new();
            match scheme {
                Scheme::CatmullClark => {
                    let fw = 1.0 / (n * (n + 5.0));
                    let ew = 4.0 * fw;
                    row.push((me, 1.0 - n * (ew + fw)));
                    for &fc in &ring.faces {
                        row.push((at(fc, 1), ew));
                        row.push((at(fc, 2), fw));
                    }
                }
                Scheme::Loop => {
                    let ew = if ring.edges.len() == 6 {
                        1.0 / 12.0
                    } else {
                        let beta = 0.25 * (2.0 * PI / n).cos() + 0.375;
                        let gamma = (0.625 - beta * beta) / n;
                        1.0 / (n + 3.0 / (8.0 * gamma))
                    };
                    row.push((me, 1.0 - ew * n));
                    for &fc in &ring.faces {
                        row.push((at(fc, 1), ew));
                    }
                }
            }
            row
        }
        _ => vec![(me, 1.0)],
    }
}

pub(crate) fn limit(level: &Level, scheme: Scheme) -> Limit {
    let mut position = Stencil::new();
    let mut tangent1 = Stencil::new();
    let mut tangent2 = Stencil::new();
    let mut sectors = Vec::with_capacity(level.vertex_count);
    for v in 0..level.vertex_count as u32 {
        let rule = limit_rule(level, scheme, v);
        // Position.
        if level.vertex_faces.get(v as usize).is_empty() {
            position.push_row(&[(v, 1.0)]);
        } else {
            let row: Vec<(u32, f64)> =
                limit_position(level, scheme, v).iter().map(|&(c, w)| (level.face_verts[c], w)).collect();
            position.push_row(&row);
        }

        // Sectors and their normals.
        let Some(ring) = &level.rings[v as usize] else {
            sectors.push(vec![Sector { vertex: v, normal: NormalRule::Faces(v), faces: Vec::new() }]);
            continue;
        };
        let ne = ring.edges.len();
        let nf = ring.faces.len();
        let sharp: Vec<usize> = (0..ne).filter(|&i| is_sharp(level, ring.edges[i])).collect();
        let mut out = Vec::new();
        match rule {
            Rule::Smooth => {
                let row = tangent1.rows() as u32;
                let (t1, t2) = smooth_tangents(level, scheme, v, ring);
                tangent1.push_row(&t1);
                tangent2.push_row(&t2);
                out.push(Sector { vertex: v, normal: NormalRule::Tangents(row), faces: (0..nf).collect() });
            }
            Rule::Crease | Rule::Corner => {
                // Spans of faces between consecutive sharp edges (leading edge, face count).
                let spans: Vec<(usize, usize)> = if ring.boundary {
                    let mut cuts: Vec<usize> = sharp.clone();
                    if cuts.first() != Some(&0) {
                        cuts.insert(0, 0);
                    }
                    if cuts.last() != Some(&(ne - 1)) {
                        cuts.push(ne - 1);
                    }
                    cuts.windows(2).map(|w| (w[0], w[1] - w[0])).collect()
                } else if sharp.len() < 2 {
                    vec![(sharp.first().copied().unwrap_or(0), nf)]
                } else {
                    (0..sharp.len())
                        .map(|i| {
                            let a = sharp[i];
                            let b = sharp[(i + 1) % sharp.len()];
                            (a, (b + nf - a) % nf)
                        })
                        .collect()
                };
                for (lead, span) in spans {
                    let faces: Vec<usize> = (0..span).map(|j| (lead + j) % nf).collect();
                    let ring_vertices: Vec<u32> =
                        (0..=span).map(|j| neighbor(level, v, ring.edges[(lead + j) % ne])).collect();
                    let normal = if rule == Rule::Crease {
                        let row = tangent1.rows() as u32;
                        let (t1, t2) = crease_tangents(level, scheme, v, ring, lead, span);
                        tangent1.push_row(&t1);
                        tangent2.push_row(&t2);
                        NormalRule::Tangents(row)
                    } else {
                        NormalRule::Fan { center: v, ring: ring_vertices }
                    };
                    out.push(Sector { vertex: v, normal, faces });
                }
            }
        }
        sectors.push(out);
    }
    Limit { position, tangent1, tangent2, sectors }
}

type Row = Vec<(u32, f64)>;

fn smooth_tangents(level: &Level, scheme: Scheme, v: u32, ring: &Ring) -> (Row, Row) {
    let n = ring.edges.len();
    let nb: Vec<u32> = ring.edges.iter().map(|&e| neighbor(level, v, e)).collect();
    let (mut t1, mut t2) = (Vec::new(), Vec::new());
    match scheme {
        Scheme::CatmullClark => {
            let diag: Vec<u32> = ring.faces.iter().map(|&fc| diagonal(level, fc)).collect();
            let (ew, fw): (Vec<f64>, Vec<f64>) = if n == 4 {
                (vec![4.0, 0.0, -4.0, 0.0], vec![1.0, -1.0, -1.0, 1.0])
            } else {
                let theta = 2.0 * PI / n as f64;
                let lambda =
                    5.0 / 16.0 + (theta.cos() + (theta * 0.5).cos() * (2.0 * (9.0 + theta.cos())).sqrt()) / 16.0;
                let face_scale = 1.0 / (4.0 * lambda - 1.0);
                (0..n)
                    .map(|i| {
                        let (c0, c1) = ((i as f64 * theta).cos(), ((i + 1) as f64 * theta).cos());
                        (4.0 * c0, face_scale * (c0 + c1))
                    })
                    .unzip()
            };
            // tangent2 is tangent1 rotated by one ring slot.
            for i in 0..n {
                let j = (i + n - 1) % n;
                t1.push((nb[i], ew[i]));
                t1.push((diag[i], fw[i]));
                t2.push((nb[i], ew[j]));
                t2.push((diag[i], fw[j]));
            }
        }
        Scheme::Loop => {
            let alpha = 2.0 * PI / n as f64;
            for (i, &x) in nb.iter().enumerate() {
                let a = alpha * i as f64;
                t1.push((x, a.cos()));
                t2.push((x, a.sin()));
            }
        }
    }
    (t1, t2)
}

/// Tangents of the span of `span` faces counterclockwise from ring edge `lead`
/// (the crease's leading edge) to ring edge `lead + span` (its trailing edge):
/// `tangent1` along the crease towards the leading edge, `tangent2` across the
/// span, inwards.
fn crease_tangents(level: &Level, scheme: Scheme, v: u32, ring: &Ring, lead: usize, span: usize) -> (Row, Row) {
    let ne = ring.edges.len();
    let nf = ring.faces.len();
    let e = |j: usize| neighbor(level, v, ring.edges[(lead + j) % ne]);
    let f = |j: usize| diagonal(level, ring.faces[(lead + j) % nf]);
    let interior = span.saturating_sub(1);
    let mut t2: Row = Vec::new();
    let t1: Row;
    match scheme {
        Scheme::CatmullClark => {
            t1 = vec![(e(0), 0.5), (e(span), -0.5)];
            if interior == 1 {
                t2.extend([(v, -4.0 / 6.0), (e(0), -1.0 / 6.0), (e(1), 4.0 / 6.0), (e(2), -1.0 / 6.0)]);
                t2.extend([(f(0), 1.0 / 6.0), (f(1), 1.0 / 6.0)]);
            } else if interior > 1 {
                let k = span as f64;
                let theta = PI / k;
                let (c, s) = (theta.cos(), theta.sin());
                let denom = 1.0 / (k * (3.0 + c));
                let r = (c + 1.0) / s;
                t2.push((v, 4.0 * r * (c - 1.0) * denom));
                let crease_w = -r * (1.0 + 2.0 * c) * denom;
                t2.push((e(0), crease_w));
                t2.push((e(span), crease_w));
                t2.push((f(0), s * denom));
                for i in 1..span {
                    let (si, si1) = ((i as f64 * theta).sin(), ((i + 1) as f64 * theta).sin());
                    t2.push((e(i), 4.0 * si * denom));
                    t2.push((f(i), (si + si1) * denom));
                }
            } else {
                t2.extend([(v, -6.0), (e(0), 3.0), (e(1), 3.0)]);
            }
        }
        Scheme::Loop => {
            t1 = vec![(e(0), 1.5), (e(span), -1.5)];
            if interior == 2 {
                let r3 = 3.0f64.sqrt();
                t2.extend([(v, -r3), (e(0), -r3 / 2.0), (e(3), -r3 / 2.0), (e(1), r3), (e(2), r3)]);
            } else if interior > 2 {
                let theta = PI / (interior + 1) as f64;
                let cw = -3.0 * theta.sin();
                t2.extend([(e(0), cw), (e(span), cw)]);
                let coeff = -6.0 * (theta.cos() - 1.0);
                for i in 1..=interior {
                    t2.push((e(i), coeff * (i as f64 * theta).sin()));
                }
            } else if interior == 1 {
                t2.extend([(v, -3.0), (e(1), 3.0)]);
            } else {
                t2.extend([(v, -6.0), (e(0), 3.0), (e(1), 3.0)]);
            }
        }
    }
    (t1, t2)
}
