//! Property tests: refinement keeps closed meshes closed, stencil rows are affine
//! combinations, and no input panics.

use glam::Vec3;
use proptest::prelude::*;
use std::collections::HashMap;
use streak_surface::{Boundary, Cage, Crease, CreaseMethod, FVarLinear, Options, Scheme, Surface, TriangleRule};

/// Closed meshes: (points, counts, indices).
fn closed(kind: usize, m: usize, n: usize) -> (Vec<Vec3>, Vec<u32>, Vec<u32>) {
    match kind {
        0 => {
            let p = (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
            (p, vec![4; 6], vec![0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5])
        }
        1 => {
            let p = vec![
                Vec3::new(1.0, 1.0, 1.0),
                Vec3::new(1.0, -1.0, -1.0),
                Vec3::new(-1.0, 1.0, -1.0),
                Vec3::new(-1.0, -1.0, 1.0),
            ];
            (p, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2])
        }
        2 => {
            // Octahedron.
            let p = vec![Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
            let f = vec![0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5];
            (p, vec![3; 8], f)
        }
        3 => {
            // Triangular prism: two triangles and three quads.
            let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)];
            (p, vec![3, 3, 4, 4, 4], vec![0, 2, 1, 3, 4, 5, 0, 1, 4, 3, 1, 2, 5, 4, 2, 0, 3, 5])
        }
        _ => {
            // An m x n quad torus (triangulated for Loop by the caller when asked).
            let mut p = Vec::new();
            for i in 0..m {
                for j in 0..n {
                    let (u, v) =
                        (i as f32 / m as f32 * std::f32::consts::TAU, j as f32 / n as f32 * std::f32::consts::TAU);
                    p.push(Vec3::new((2.0 + v.cos()) * u.cos(), (2.0 + v.cos()) * u.sin(), v.sin()));
                }
            }
            let id = |i: usize, j: usize| ((i % m) * n + (j % n)) as u32;
            let mut f = Vec::new();
            for i in 0..m {
                for j in 0..n {
                    f.extend([id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
                }
            }
            (p, vec![4; m * n], f)
        }
    }
}

fn triangulate(counts: &[u32], indices: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut out = Vec::new();
    let mut start = 0;
    for &c in counts {
        let f = &indices[start..start + c as usize];
        for k in 1..f.len() - 1 {
            out.extend([f[0], f[k], f[k + 1]]);
        }
        start += c as usize;
    }
    (vec![3; out.len() / 3], out)
}

fn edges(counts: &[u32], indices: &[u32]) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    let mut start = 0;
    for &c in counts {
        let f = &indices[start..start + c as usize];
        for k in 0..f.len() {
            let (a, b) = (f[k], f[(k + 1) % f.len()]);
            if a < b {
                out.push([a, b]);
            }
        }
        start += c as usize;
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn closed_meshes_stay_closed_and_stencils_are_affine(
        kind in 0usize..5, m in 3usize..6, n in 3usize..6, loop_scheme in any::<bool>(),
        levels in 0u8..4, chaikin in any::<bool>(),
        sharp in proptest::collection::vec((0usize..64, prop::sample::select(vec![0.3f32, 1.0, 1.7, 2.5, 10.0])), 0..6),
        corner in proptest::option::of((0usize..64, 0.5f32..12.0)),
    ) {
        let (points, mut counts, mut indices) = closed(kind, m, n);
        if loop_scheme {
            (counts, indices) = triangulate(&counts, &indices);
        }
        let all_edges = edges(&counts, &indices);
        let mut cage = Cage::new(points.len(), counts, indices);
        cage.creases = sharp.iter().map(|&(e, s)| Crease { vertices: all_edges[e % all_edges.len()], sharpness: s }).collect();
        cage.corners = corner.map(|(v, s)| (((v % points.len()) as u32), s)).into_iter().collect();
        let options = Options {
            scheme: if loop_scheme { Scheme::Loop } else { Scheme::CatmullClark },
            crease_method: if chaikin { CreaseMethod::Chaikin } else { CreaseMethod::Uniform },
            ..Options::default()
        };
        let s = Surface::new(&cage, &options, levels).expect("valid input");

        // Every edge of the finest level is shared by exactly two faces, in opposite
        // directions.
        let (fc, fi) = s.final_faces();
        let mut uses: HashMap<(u32, u32), i32> = HashMap::new();
        let mut start = 0;
        for &c in fc {
            let f = &fi[start..start + c as usize];
            for k in 0..f.len() {
                let (a, b) = (f[k], f[(k + 1) % f.len()]);
                *uses.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
                *uses.entry((a.min(b), a.max(b)) ).or_default() += 100;
            }
            start += c as usize;
        }
        prop_assert!(uses.values().all(|&u| u == 200), "an edge not shared by two opposite faces");
        let faces_per_level = 4usize;
        let base_faces = cage.face_counts.len();
        if levels > 0 && !loop_scheme {
            let first: usize = cage.face_counts.iter().map(|&c| c as usize).sum();
            prop_assert_eq!(fc.len(), first * faces_per_level.pow(u32::from(levels) - 1));
        } else {
            prop_assert_eq!(fc.len(), base_faces * faces_per_level.pow(u32::from(levels)));
        }

        // Rows of every level's stencil and of the limit stencil sum to one.
        prop_assert_eq!(s.level_stencils().len(), usize::from(levels));
        for stencil in s.level_stencils().iter().chain([s.limit_stencil()]) {
            for r in 0..stencil.rows() {
                let sum: f64 = stencil.row(r).map(|(_, w)| w).sum();
                prop_assert!((sum - 1.0).abs() < 1e-9, "row {} sums to {}", r, sum);
            }
        }
        // Outputs are finite with unit normals, and triangles use them all.
        let (p, nrm) = s.evaluate(&points);
        prop_assert_eq!(p.len(), s.vertex_count());
        prop_assert!(p.iter().all(|q| q.is_finite()));
        prop_assert!(nrm.iter().all(|q| (q.length() - 1.0).abs() < 1e-4));
        let mut used = vec![false; p.len()];
        for t in s.triangles() {
            for &i in t {
                used[i as usize] = true;
            }
        }
        prop_assert!(used.iter().all(|&u| u));
    }

    #[test]
    fn arbitrary_faces_never_panic(
        n in 1usize..9,
        faces in proptest::collection::vec(proptest::collection::vec(0u32..10, 0..6), 0..8),
        levels in 0u8..3, scheme in any::<bool>(), boundary in 0usize..3, smooth_tris in any::<bool>(),
        creases in proptest::collection::vec((0u32..10, 0u32..10, -1.0f32..12.0), 0..4),
        fvar in proptest::collection::vec(0u32..6, 48), fvar_linear in 0usize..6,
    ) {
        let counts: Vec<u32> = faces.iter().map(|f| f.len() as u32).collect();
        let indices: Vec<u32> = faces.concat();
        let mut cage = Cage::new(n, counts, indices);
        cage.creases = creases.iter().map(|&(a, b, s)| Crease { vertices: [a, b], sharpness: s }).collect();
        cage.corners = vec![(0, 2.0)];
        // A face-varying channel of random indices (seams anywhere).
        cage.face_varying = vec![fvar[..cage.face_indices.len()].to_vec()];
        let options = Options {
            scheme: if scheme { Scheme::Loop } else { Scheme::CatmullClark },
            boundary: [Boundary::None, Boundary::EdgeOnly, Boundary::EdgeAndCorner][boundary],
            triangle_rule: if smooth_tris { TriangleRule::Smooth } else { TriangleRule::CatmullClark },
            fvar_linear: FVarLinear::ALL[fvar_linear],
            ..Options::default()
        };
        if let Ok(s) = Surface::new(&cage, &options, levels) {
            // Affine stencils: a channel of one value everywhere stays that value.
            let channel = s.face_varying(0).expect("the channel");
            let values = channel.values(&[Vec3::splat(0.5); 6]);
            prop_assert_eq!(channel.triangles().len(), s.triangles().len());
            prop_assert!(channel.triangles().iter().flatten().all(|&i| (i as usize) < values.len()));
            prop_assert!(values.iter().all(|v| (*v - Vec3::splat(0.5)).abs().max_element() < 1e-5));
            let points: Vec<Vec3> = (0..n).map(|i| Vec3::new(i as f32, (i * i) as f32, 1.0)).collect();
            let (p, nrm) = s.evaluate(&points);
            prop_assert!(p.iter().chain(&nrm).all(|q| q.is_finite()));
            prop_assert!(s.triangles().iter().flatten().all(|&i| (i as usize) < p.len()));
        }
    }
}
