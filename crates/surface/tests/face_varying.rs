//! Face-varying channels against values computed by hand: bilinear interpolation
//! for `all`, the vertex refinement where the channel matches the vertex topology,
//! seams, corners where regions meet, and linear boundaries.

use glam::{Vec2, Vec3};
use streak_surface::{Cage, Crease, FVarLinear, Options, Scheme, Surface};

const MODES: [FVarLinear; 6] = FVarLinear::ALL;

/// An `n` x `n` grid of unit quads in the xy plane: point `i + (n + 1) j` at (i, j).
fn grid(n: u32) -> (Vec<Vec3>, Cage) {
    let points = (0..=n).flat_map(|j| (0..=n).map(move |i| Vec3::new(i as f32, j as f32, 0.0))).collect();
    let at = |i: u32, j: u32| i + (n + 1) * j;
    let indices =
        (0..n).flat_map(|j| (0..n).flat_map(move |i| [at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)]));
    let indices: Vec<u32> = indices.collect();
    let cage = Cage::new(((n + 1) * (n + 1)) as usize, vec![4; (n * n) as usize], indices);
    (points, cage)
}

fn surface(cage: &Cage, scheme: Scheme, fvar_linear: FVarLinear, levels: u8) -> Surface {
    Surface::new(cage, &Options { scheme, fvar_linear, ..Options::default() }, levels).expect("a valid cage")
}

/// Every output triangle corner as (limit position, face-varying value).
fn corners(s: &Surface, points: &[Vec3], values: &[Vec3]) -> Vec<(Vec3, Vec3)> {
    let (positions, _) = s.evaluate(points);
    let fvar = s.face_varying(0).expect("one channel");
    let refined = fvar.values(values);
    assert_eq!(fvar.triangles().len(), s.triangles().len());
    s.triangles()
        .iter()
        .zip(fvar.triangles())
        .flat_map(|(t, f)| (0..3).map(move |k| (t[k], f[k])))
        .map(|(p, v)| (positions[p as usize], refined[v as usize]))
        .collect()
}

/// A value that is not linear in the grid position.
fn bumpy(p: Vec3) -> Vec3 {
    Vec3::new(p.x * p.x, 0.5 * p.y * p.y * p.y, ((7.0 * p.x + 3.0 * p.y) % 5.0).round())
}

fn bilinear(grid_values: &dyn Fn(u32, u32) -> Vec3, n: u32, p: Vec3) -> Vec3 {
    let (fx, fy) = ((p.x.floor() as u32).min(n - 1), (p.y.floor() as u32).min(n - 1));
    let (u, v) = (p.x - fx as f32, p.y - fy as f32);
    let g = |i, j| grid_values(fx + i, fy + j);
    g(0, 0) * (1.0 - u) * (1.0 - v) + g(1, 0) * u * (1.0 - v) + g(1, 1) * u * v + g(0, 1) * (1.0 - u) * v
}

#[test]
fn all_is_bilinear_inside_every_face() {
    // On a planar regular grid the limit positions are linear in the surface's
    // parameters (Catmull-Clark reproduces linear functions, and so do its crease
    // and corner rules), so a position names its face and place in it.
    let n = 3;
    let (points, mut cage) = grid(n);
    cage.face_varying = vec![cage.face_indices.clone()];
    let values: Vec<Vec3> = points.iter().map(|&p| bumpy(p)).collect();
    let control = |i: u32, j: u32| bumpy(Vec3::new(i as f32, j as f32, 0.0));
    for levels in [1, 3] {
        let s = surface(&cage, Scheme::CatmullClark, FVarLinear::All, levels);
        let found = corners(&s, &points, &values);
        assert_eq!(found.len(), 9 * 4usize.pow(u32::from(levels)) * 2 * 3);
        for (p, value) in found {
            let expected = bilinear(&control, n, p);
            assert!((value - expected).length() < 1e-4, "at {p}: {value} != {expected}");
        }
        // Not what smooth interpolation gives.
        let smooth = corners(&surface(&cage, Scheme::CatmullClark, FVarLinear::None, levels), &points, &values);
        let off = smooth.iter().map(|(p, v)| (*v - bilinear(&control, n, *p)).length()).fold(0.0, f32::max);
        assert!(off > 0.05, "{off}");
    }
}

#[test]
fn a_channel_matching_the_vertices_refines_as_vertex_data() {
    // A closed cube with a semi-sharp crease and a corner, and an open grid: with
    // the channel's topology the vertices', no rule finds a seam or a channel
    // boundary of its own (the open grid's boundary is the mesh's: `boundaries`
    // and `all` linearise it, the others do not).
    let mut cube =
        Cage::new(8, vec![4; 6], vec![0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]);
    cube.creases = vec![Crease { vertices: [0, 1], sharpness: 1.5 }, Crease { vertices: [1, 3], sharpness: 10.0 }];
    cube.corners = vec![(6, 2.5)];
    let cube_points: Vec<Vec3> =
        (0..8).map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32)).collect();
    let (grid_points, grid_cage) = grid(3);
    // Loop: a tetrahedron.
    let tet = Cage::new(4, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]);
    let tet_points =
        vec![Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, -1.0, -1.0), Vec3::new(-1.0, 1.0, -1.0), Vec3::ONE * -1.0];
    let cases = [
        (cube, cube_points, Scheme::CatmullClark, &MODES[..5]),
        (grid_cage, grid_points, Scheme::CatmullClark, &MODES[..4]),
        (tet, tet_points, Scheme::Loop, &MODES[..5]),
    ];
    for (mut cage, points, scheme, modes) in cases {
        cage.face_varying = vec![cage.face_indices.clone()];
        let values: Vec<Vec3> = points.iter().map(|&p| bumpy(p + Vec3::splat(1.0))).collect();
        for &mode in modes {
            let s = surface(&cage, scheme, mode, 3);
            let vertex = s.limit_values(&values);
            let fvar = s.face_varying(0).expect("one channel");
            let refined = fvar.values(&values);
            for (t, f) in s.triangles().iter().zip(fvar.triangles()) {
                for k in 0..3 {
                    let (a, b) = (vertex[t[k] as usize], refined[f[k] as usize]);
                    assert!((a - b).length() < 1e-5, "{scheme:?} {mode:?}: {a} != {b}");
                }
            }
        }
    }
}

/// Two unit quads side by side, each with its own copy of the unit square's
/// coordinates (indices 0..4 and 4..8): on their shared edge x = 1 the left face
/// has s = 1, the right one s = 0.
fn seam() -> (Vec<Vec3>, Cage, Vec<Vec3>) {
    let points = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0, Vec3::Y, Vec3::new(1.0, 1.0, 0.0), Vec3::new(2.0, 1.0, 0.0)];
    let mut cage = Cage::new(6, vec![4, 4], vec![0, 1, 4, 3, 1, 2, 5, 4]);
    cage.face_varying = vec![vec![0, 1, 2, 3, 4, 5, 6, 7]];
    let square = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
    (points, cage, [square, square].concat())
}

#[test]
fn a_seam_keeps_each_side_its_own_values() {
    let (points, cage, values) = seam();
    for mode in MODES {
        let s = surface(&cage, Scheme::CatmullClark, mode, 3);
        let (positions, _) = s.evaluate(&points);
        let fvar = s.face_varying(0).expect("one channel");
        let refined = fvar.values(&values);
        let mut on_seam = [0, 0];
        for (t, f) in s.triangles().iter().zip(fvar.triangles()) {
            let left = t.iter().map(|&o| positions[o as usize].x).sum::<f32>() < 3.0;
            for k in 0..3 {
                let (p, v) = (positions[t[k] as usize], refined[f[k] as usize]);
                // Each face is a lone region of the channel. Its corners on the seam
                // are pinned by every rule but `none`, so s is linear along the seam;
                // `none` rounds them (a crease through the region's corner), but the
                // two sides still keep their own values.
                if (p.x - 1.0).abs() < 1e-6 {
                    if mode == FVarLinear::None {
                        assert!(if left { v.x > 0.75 } else { v.x < 0.25 }, "none: s = {} at {p}", v.x);
                    } else {
                        let expected = if left { 1.0 } else { 0.0 };
                        assert!((v.x - expected).abs() < 1e-6, "{mode:?}: s = {} at {p}, left {left}", v.x);
                    }
                    on_seam[usize::from(left)] += 1;
                }
                // Pinned corners and linear boundaries: the lone quad's values are
                // bilinear, s = x (left) or x - 1 (right), t = y.
                if mode != FVarLinear::None {
                    let expected = Vec2::new(if left { p.x } else { p.x - 1.0 }, p.y);
                    assert!((v.truncate() - expected).length() < 1e-5, "{mode:?}: {v} at {p}");
                }
            }
        }
        assert!(on_seam[0] > 0 && on_seam[1] > 0, "{mode:?}: {on_seam:?}");
        // The seam's values are distinct: the same vertices carry two.
        assert!(fvar.value_count() > s.vertex_count());
    }
}

#[test]
fn corners_plus1_pins_where_three_regions_meet_and_corners_only_does_not() {
    // Six quads around an interior vertex 0 (valence 6): edge neighbours e_i
    // (points 1..7) and diagonals d_i (points 7..13), face i = [0, e_i, d_i, e_i+1].
    // The channel has three regions of two faces each; region r holds the point's
    // position plus (10 r, 0, 0).
    let mut points = vec![Vec3::ZERO];
    let angle = |a: f32| Vec3::new(a.cos(), a.sin(), 0.0);
    let step = std::f32::consts::TAU / 6.0;
    points.extend((0..6).map(|i| angle(step * i as f32)));
    points.extend((0..6).map(|i| angle(step * (i as f32 + 0.5)) * 1.3));
    let e = |i: u32| 1 + i % 6;
    let d = |i: u32| 7 + i % 6;
    let faces: Vec<[u32; 4]> = (0..6).map(|i| [0, e(i), d(i), e(i + 1)]).collect();
    let mut cage = Cage::new(13, vec![4; 6], faces.concat());
    let region = |face: usize| (face / 2) as u32;
    cage.face_varying =
        vec![faces.iter().enumerate().flat_map(|(f, q)| q.iter().map(move |&p| region(f) * 13 + p)).collect()];
    let values: Vec<Vec3> = (0..3).flat_map(|r| points.iter().map(move |&p| p + Vec3::X * 10.0 * r as f32)).collect();
    let at_center = |mode| {
        let s = surface(&cage, Scheme::CatmullClark, mode, 3);
        let center = s.output_of_control_vertex(0).expect("the centre's limit") as u32;
        let fvar = s.face_varying(0).expect("one channel");
        let refined = fvar.values(&values);
        let mut found: Vec<Vec3> = s
            .triangles()
            .iter()
            .zip(fvar.triangles())
            .flat_map(|(t, f)| (0..3).filter(move |&k| t[k] == center).map(move |k| f[k]))
            .map(|v| refined[v as usize])
            .collect();
        found.sort_by(|a, b| a.x.total_cmp(&b.x));
        found.dedup_by(|a, b| (*a - *b).length() < 1e-6);
        found
    };
    // cornersPlus1: three regions meet, so each keeps its value at the vertex.
    let pinned = at_center(FVarLinear::CornersPlus1);
    assert_eq!(pinned.len(), 3, "{pinned:?}");
    for (r, v) in pinned.iter().enumerate() {
        assert!((*v - values[r * 13]).length() < 1e-6, "region {r}: {v}");
    }
    // cornersOnly: each value is a crease along its region's boundary, from e_2r
    // through the centre to e_2r+2, whose limit is (e_2r + 4 v + e_2r+2) / 6.
    let creased = at_center(FVarLinear::CornersOnly);
    assert_eq!(creased.len(), 3, "{creased:?}");
    for (r, v) in creased.iter().enumerate() {
        let value = |p: u32| values[r * 13 + p as usize];
        let expected = (value(e(2 * r as u32)) + 4.0 * value(0) + value(e(2 * r as u32 + 2))) / 6.0;
        assert!((*v - expected).length() < 1e-5, "region {r}: {v} != {expected}");
        assert!((*v - value(0)).length() > 0.1);
    }
}

#[test]
fn boundaries_keeps_the_boundary_linear() {
    // The grid with the channel matching its vertices: the mesh's boundary is the
    // channel's. `boundaries` interpolates it linearly between the control values,
    // smooth rules do not; inside, `boundaries` stays smooth.
    let n = 3;
    let (points, mut cage) = grid(n);
    cage.face_varying = vec![cage.face_indices.clone()];
    let values: Vec<Vec3> = points.iter().map(|&p| bumpy(p)).collect();
    let control = |i: u32, j: u32| bumpy(Vec3::new(i as f32, j as f32, 0.0));
    let worst = |mode| {
        let found = corners(&surface(&cage, Scheme::CatmullClark, mode, 3), &points, &values);
        let (mut boundary, mut interior) = (0.0f32, 0.0f32);
        for (p, v) in found {
            let off = (v - bilinear(&control, n, p)).length();
            let on_boundary = [p.x, p.y].iter().any(|&c| c.abs() < 1e-6 || (c - n as f32).abs() < 1e-6);
            if on_boundary {
                boundary = boundary.max(off);
            } else {
                interior = interior.max(off);
            }
        }
        (boundary, interior)
    };
    let (boundary, interior) = worst(FVarLinear::Boundaries);
    assert!(boundary < 1e-4, "{boundary}");
    assert!(interior > 0.05, "{interior}");
    let (smooth_boundary, _) = worst(FVarLinear::CornersPlus1);
    assert!(smooth_boundary > 0.05, "{smooth_boundary}");
}

#[test]
fn shared_indices_reproduce_constants_and_bad_lengths_are_errors() {
    // Every corner indexing one value: every refined value is it (rows sum to 1).
    let (points, cage, _) = seam();
    let mut constant = cage.clone();
    constant.face_varying = vec![vec![0; 8]];
    for mode in MODES {
        let found = corners(&surface(&constant, Scheme::CatmullClark, mode, 2), &points, &[Vec3::new(0.25, 2.0, -1.0)]);
        assert!(found.iter().all(|(_, v)| (*v - Vec3::new(0.25, 2.0, -1.0)).length() < 1e-6), "{mode:?}");
    }
    let mut short = cage;
    short.face_varying = vec![vec![0; 7]];
    assert!(Surface::new(&short, &Options::default(), 1).is_err());
}

#[test]
fn loop_seams_keep_every_face_its_own_values() {
    // A tetrahedron whose every face-vertex has its own index: every face is a
    // region of its own. Face f's corners hold the unit vectors plus 10 f (1, 1, 1),
    // whose components sum to 1 + 30 f; refinement within a region is affine, so
    // every value a triangle from face f shows keeps that sum, and no other face's
    // value reaches it. Loop's triangles are refined from their face in order, 4^l
    // per face.
    let mut tet = Cage::new(4, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]);
    tet.face_varying = vec![(0..12).collect()];
    let values: Vec<Vec3> =
        (0..12).map(|i| [Vec3::X, Vec3::Y, Vec3::Z][i % 3] + Vec3::splat(10.0 * (i / 3) as f32)).collect();
    for mode in MODES {
        let s = surface(&tet, Scheme::Loop, mode, 2);
        let fvar = s.face_varying(0).expect("one channel");
        let refined = fvar.values(&values);
        for (t, f) in fvar.triangles().iter().enumerate() {
            let face = t / 16;
            for &v in f {
                let sum = refined[v as usize].dot(Vec3::ONE);
                assert!((sum - (1.0 + 30.0 * face as f32)).abs() < 1e-4, "{mode:?}: triangle {t}: {sum}");
            }
        }
        // Every rule but `none` pins a lone face's corners: its authored values
        // are among the refined ones.
        // `none` makes them creases of the region's boundary, a closed B-spline
        // through the three corners: limit (a + 4 v + b) / 6.
        for (i, v) in values.iter().enumerate() {
            let face = i / 3;
            let (a, b) = (values[3 * face + (i + 1) % 3], values[3 * face + (i + 2) % 3]);
            let expected = if mode == FVarLinear::None { (a + 4.0 * *v + b) / 6.0 } else { *v };
            assert!(refined.iter().any(|r| (*r - expected).length() < 1e-5), "{mode:?}: {expected}");
        }
    }
}
