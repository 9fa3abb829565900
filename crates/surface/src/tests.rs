//! Internal checks: sharpness decay and tangent stencils.

use super::*;
use refine::{child_edge_sharpness, decrement};

#[test]
fn sharpness_decays_as_opensubdiv_does() {
    assert_eq!(decrement(2.5), 1.5);
    assert_eq!(decrement(0.7), 0.0);
    assert_eq!(decrement(INFINITELY_SHARP), INFINITELY_SHARP);
    // Uniform ignores the neighbours; Chaikin mixes in a quarter of their average.
    assert_eq!(child_edge_sharpness(CreaseMethod::Uniform, 3.0, &[3.0, 1.0]), 2.0);
    assert_eq!(child_edge_sharpness(CreaseMethod::Chaikin, 3.0, &[3.0, 1.0]), 0.75 * 3.0 + 0.25 * 1.0 - 1.0);
    assert_eq!(child_edge_sharpness(CreaseMethod::Chaikin, 3.0, &[3.0, 3.0, 0.0]), 2.0);
    // Infinitely sharp edges do not count as semi-sharp neighbours.
    assert_eq!(child_edge_sharpness(CreaseMethod::Chaikin, 3.0, &[3.0, INFINITELY_SHARP]), 2.0);
}

#[test]
fn tangent_rows_sum_to_zero() {
    let cage = crate::tests::cube();
    for scheme in [Scheme::CatmullClark] {
        let s = Surface::new(&cage, &Options { scheme, ..Options::default() }, 2).expect("valid input");
        for t in [&s.tangent1, &s.tangent2] {
            assert!(t.rows() > 0);
            for r in 0..t.rows() {
                let sum: f64 = t.row(r).map(|(_, w)| w).sum();
                assert!(sum.abs() < 1e-9, "row {r} sums to {sum}");
            }
        }
    }
}

pub(crate) fn cube() -> Cage {
    let faces = vec![0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5];
    Cage::new(8, vec![4; 6], faces)
}

#[test]
fn child_levels_number_their_edges_consistently() {
    // Each corner's edge joins it to the next corner, every edge has two faces,
    // and every vertex of a closed mesh has a manifold interior ring.
    let tet = Cage::new(4, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]);
    let prism = Cage::new(6, vec![3, 3, 4, 4, 4], vec![0, 2, 1, 3, 4, 5, 0, 1, 4, 3, 1, 2, 5, 4, 2, 0, 3, 5]);
    for (cage, scheme) in [(tet, Scheme::Loop), (cube(), Scheme::CatmullClark), (prism, Scheme::CatmullClark)] {
        let options = Options { scheme, ..Options::default() };
        let mut level = cage.base_level(&options).expect("a valid cage");
        for _ in 0..3 {
            level = refine::step(&level, &options).child;
            for f in 0..level.face_count() {
                let (verts, edges) = (level.face(f), level.face_edge_ids(f));
                for (c, &e) in edges.iter().enumerate() {
                    let (a, b) = (verts[c], verts[(c + 1) % verts.len()]);
                    let [x, y] = level.edges[e as usize];
                    assert!((x, y) == (a, b) || (x, y) == (b, a), "{scheme:?}: face {f} corner {c}");
                }
            }
            assert!((0..level.edges.len()).all(|e| level.edge_faces.get(e).len() == 2));
            assert!(level.edge_sharpness.iter().all(|&s| s == 0.0));
            level.compute_rings();
            assert!(level.rings.iter().all(|r| r.as_ref().is_some_and(|r| !r.boundary)));
        }
    }
}
