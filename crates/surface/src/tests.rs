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
