//! Limit positions and normals against closed forms.

use glam::Vec3;
use streak_surface::{Boundary, Cage, Crease, CreaseMethod, INFINITELY_SHARP, Options, Scheme, Surface};

fn cube_points() -> Vec<Vec3> {
    (0..8).map(|i| Vec3::new((i & 1) as f32 - 0.5, ((i >> 1) & 1) as f32 - 0.5, ((i >> 2) & 1) as f32 - 0.5)).collect()
}

fn cube() -> Cage {
    let faces = vec![0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5];
    Cage::new(8, vec![4; 6], faces)
}

/// The cube's edges as vertex pairs.
fn cube_edges() -> Vec<[u32; 2]> {
    let mut edges = Vec::new();
    for a in 0..8u32 {
        for bit in [1, 2, 4] {
            if a & bit == 0 {
                edges.push([a, a | bit]);
            }
        }
    }
    edges
}

fn close(a: Vec3, b: Vec3, eps: f32) -> bool {
    (a - b).abs().max_element() <= eps
}

#[test]
fn cube_corner_and_face_centre_reach_their_catmull_clark_limits() {
    let points = cube_points();
    for levels in 1..=4 {
        let s = Surface::new(&cube(), &Options::default(), levels).expect("valid input");
        let (p, n) = s.evaluate(&points);
        // Corner (valence 3): (9 v + 4 Σ e + Σ d) / 24 = v / 2.
        for (v, q) in points.iter().enumerate() {
            let o = s.output_of_control_vertex(v).expect("every control vertex has a limit");
            assert!(close(p[o], *q * 0.5, 1e-6), "level {levels}: corner {v} at {}", p[o]);
            assert!(n[o].dot(q.normalize()) > 1.0 - 1e-6);
        }
        // Face centre: 4/9 F + 1/9 Σ edge points + 1/36 Σ vertex points of level 1
        // = 34 / 81 along the face's axis, with the axis as normal.
        let on_axis: Vec<usize> =
            (0..p.len()).filter(|&i| p[i].x.abs() < 1e-6 && p[i].y.abs() < 1e-6 && p[i].z > 0.0).collect();
        assert_eq!(on_axis.len(), 1, "level {levels}");
        assert!((p[on_axis[0]].z - 34.0 / 81.0).abs() < 1e-6, "{}", p[on_axis[0]].z);
        assert!(close(n[on_axis[0]], Vec3::Z, 1e-6));
        // Every normal points away from the centre (the surface is convex).
        assert!(p.iter().zip(&n).all(|(p, n)| p.normalize().dot(*n) > 0.5));
    }
}

#[test]
fn limit_normals_match_the_limit_surface() {
    // The normal from the tangent masks is perpendicular to the chords from a limit
    // point to its nearest limit neighbours, which shrink with the level.
    let points = cube_points();
    let s = Surface::new(&cube(), &Options::default(), 6).expect("valid input");
    let (p, n) = s.evaluate(&points);
    for v in 0..8 {
        let o = s.output_of_control_vertex(v).expect("valid input");
        for t in s.triangles().iter().filter(|t| t.contains(&(o as u32))) {
            for &k in t {
                let chord = p[k as usize] - p[o];
                if chord.length() > 0.0 {
                    assert!(chord.normalize().dot(n[o]).abs() < 0.03, "corner {v}: {}", chord.normalize().dot(n[o]));
                }
            }
        }
    }
}

#[test]
fn infinitely_sharp_edges_and_corners_keep_the_cube() {
    let points = cube_points();
    let mut cage = cube();
    cage.creases = cube_edges().into_iter().map(|vertices| Crease { vertices, sharpness: INFINITELY_SHARP }).collect();
    let s = Surface::new(&cage, &Options::default(), 3).expect("valid input");
    let (p, n) = s.evaluate(&points);
    // Corners stay put, edge points stay on the straight edges, faces stay flat.
    for (v, q) in points.iter().enumerate() {
        let o = s.output_of_control_vertex(v).expect("every control vertex has a limit");
        assert!(close(p[o], *q, 1e-6));
    }
    for (p, n) in p.iter().zip(&n) {
        assert!((p.abs().max_element() - 0.5).abs() < 1e-6, "{p} left the cube");
        // Each output vertex belongs to one face's sector: its normal is that face's axis.
        let axis = n.abs().max_element();
        assert!((axis - 1.0).abs() < 1e-5, "normal {n} at {p}");
        let on_edge = p.abs().to_array().iter().filter(|&&c| (c - 0.5).abs() < 1e-6).count() >= 2;
        if !on_edge {
            // Interior points of a face have that face's normal.
            assert!((p.dot(*n) - 0.5).abs() < 1e-6);
        }
    }
    // Vertices on edges are split: a corner has one output per face around it.
    let corner_outputs = p.iter().filter(|q| close(**q, points[7], 1e-6)).count();
    assert_eq!(corner_outputs, 3);
}

#[test]
fn sharp_corners_stay_put_without_creases() {
    let points = cube_points();
    let mut cage = cube();
    cage.corners = vec![(7, INFINITELY_SHARP)];
    let s = Surface::new(&cage, &Options::default(), 3).expect("valid input");
    let (p, _) = s.evaluate(&points);
    assert!(close(p[s.output_of_control_vertex(7).expect("valid input")], points[7], 1e-6));
    // The opposite corner shares no face with it and keeps its smooth limit.
    assert!(close(p[s.output_of_control_vertex(0).expect("valid input")], points[0] * 0.5, 1e-6));
    // The surface around it moves (a limit point depends on its one-ring alone, so
    // the neighbours' limit points do not).
    let (smooth, _) = Surface::new(&cube(), &Options::default(), 3).expect("valid input").evaluate(&points);
    assert_eq!(smooth.len(), p.len());
    let moved = p.iter().zip(&smooth).filter(|(a, b)| a.distance(**b) > 1e-3).count();
    assert!(moved > 10, "{moved}");
}

/// The uniform periodic cubic B-spline through the square of the cube's top face.
fn top_square_spline(t: f32) -> Vec3 {
    let square =
        [Vec3::new(0.5, 0.5, 0.5), Vec3::new(-0.5, 0.5, 0.5), Vec3::new(-0.5, -0.5, 0.5), Vec3::new(0.5, -0.5, 0.5)];
    let i = t.floor() as i32;
    let u = t - i as f32;
    let at = |k: i32| square[k.rem_euclid(4) as usize];
    let b = [
        (1.0 - u).powi(3) / 6.0,
        (3.0 * u.powi(3) - 6.0 * u * u + 4.0) / 6.0,
        (-3.0 * u.powi(3) + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
        u.powi(3) / 6.0,
    ];
    at(i - 1) * b[0] + at(i) * b[1] + at(i + 1) * b[2] + at(i + 2) * b[3]
}

#[test]
fn an_infinitely_sharp_crease_follows_the_b_spline_of_its_edges() {
    let points = cube_points();
    let mut cage = cube();
    let top = [[4, 5], [5, 7], [7, 6], [6, 4]];
    cage.creases = top.iter().map(|&vertices| Crease { vertices, sharpness: INFINITELY_SHARP }).collect();
    let curve: Vec<Vec3> = (0..4000).map(|i| top_square_spline(i as f32 * 4.0 / 4000.0)).collect();
    for levels in [1, 3, 5] {
        let s = Surface::new(&cage, &Options::default(), levels).expect("valid input");
        let (p, n) = s.evaluate(&points);
        // The region inside the planar crease is flat (its one-rings stay inside),
        // so the crease's points are the copies on the side sectors: the ones at
        // the crease's height whose normal is not the top's.
        let on_crease: Vec<Vec3> =
            p.iter().zip(&n).filter(|(q, n)| q.z > 0.5 - 1e-6 && n.z < 0.99).map(|(q, _)| *q).collect();
        assert_eq!(on_crease.len(), 4 << levels, "level {levels}");
        assert!(p.iter().all(|q| q.z <= 0.5 + 1e-6));
        for q in &on_crease {
            let d = curve.iter().map(|c| c.distance(*q)).fold(f32::INFINITY, f32::min);
            assert!(d < 2e-3, "level {levels}: {q} is {d} from the crease curve");
        }
        // The control corner's limit is the B-spline's: (e0 + 4 v + e1) / 6.
        let corner = p[s.output_of_control_vertex(7).expect("valid input")];
        assert!(close(corner, Vec3::new(1.0 / 3.0, 1.0 / 3.0, 0.5), 1e-6), "{corner}");
    }
}

#[test]
fn semi_sharp_creases_lie_between_smooth_and_sharp() {
    let points = cube_points();
    let top = [[4, 5], [5, 7], [7, 6], [6, 4]];
    let height = |sharpness: f32, method: CreaseMethod| {
        let mut cage = cube();
        cage.creases = top.iter().map(|&vertices| Crease { vertices, sharpness }).collect();
        let options = Options { crease_method: method, ..Options::default() };
        let s = Surface::new(&cage, &options, 4).expect("valid input");
        let (p, _) = s.evaluate(&points);
        p[s.output_of_control_vertex(7).expect("valid input")].z
    };
    let heights: Vec<f32> =
        [0.0, 0.5, 1.0, 1.5, 2.0, 3.0, INFINITELY_SHARP].iter().map(|&s| height(s, CreaseMethod::Uniform)).collect();
    assert!((heights[0] - 0.25).abs() < 1e-6);
    assert!((heights[6] - 0.5).abs() < 1e-6);
    assert!(heights.windows(2).all(|w| w[0] < w[1]), "{heights:?}");
    // Equal sharpness along a crease: Chaikin averages equal values, as uniform.
    assert!((height(1.5, CreaseMethod::Chaikin) - heights[3]).abs() < 1e-6);
}

#[test]
fn chaikin_differs_from_uniform_on_uneven_creases() {
    let points = cube_points();
    let mut cage = cube();
    cage.creases = vec![Crease { vertices: [4, 5], sharpness: 3.0 }, Crease { vertices: [5, 7], sharpness: 1.0 }];
    let eval = |method| {
        let s = Surface::new(&cage, &Options { crease_method: method, ..Options::default() }, 3).expect("valid input");
        s.evaluate(&points).0
    };
    let (u, c) = (eval(CreaseMethod::Uniform), eval(CreaseMethod::Chaikin));
    assert_eq!(u.len(), c.len());
    assert!(u.iter().zip(&c).any(|(a, b)| a.distance(*b) > 1e-4));
}

fn square() -> (Cage, Vec<Vec3>) {
    (Cage::new(4, vec![4], vec![0, 1, 2, 3]), vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y])
}

#[test]
fn boundary_interpolation_pins_corners_or_drops_the_boundary() {
    let (cage, points) = square();
    let corner = |boundary| {
        let s = Surface::new(&cage, &Options { boundary, ..Options::default() }, 3).expect("valid input");
        let (p, n) = s.evaluate(&points);
        assert!(n.iter().all(|n| close(*n, Vec3::Z, 1e-6)));
        (p[s.output_of_control_vertex(0).expect("valid input")], s.triangles().len())
    };
    // edgeAndCorner: the corner stays; edgeOnly: the boundary curve's B-spline limit.
    assert_eq!(corner(Boundary::EdgeAndCorner), (Vec3::ZERO, 128));
    let (p, tris) = corner(Boundary::EdgeOnly);
    assert!(close(p, Vec3::new(1.0 / 6.0, 1.0 / 6.0, 0.0), 1e-6) && tris == 128);
    // none: every face touches the boundary, so nothing is left.
    assert_eq!(corner(Boundary::None).1, 0);
    // Unless the boundary edges are authored infinitely sharp.
    let mut sharp = cage.clone();
    sharp.creases =
        [[0, 1], [1, 2], [2, 3], [3, 0]].map(|vertices| Crease { vertices, sharpness: INFINITELY_SHARP }).to_vec();
    let s = Surface::new(&sharp, &Options { boundary: Boundary::None, ..Options::default() }, 2).expect("valid input");
    assert_eq!(s.triangles().len(), 32);
}

#[test]
fn holes_are_left_out_but_shape_their_neighbours() {
    let points = cube_points();
    let mut cage = cube();
    cage.holes = vec![1];
    let s = Surface::new(&cage, &Options::default(), 2).expect("valid input");
    assert_eq!(s.triangles().len(), 5 * 16 * 2);
    let (p, _) = s.evaluate(&points);
    assert!(close(p[s.output_of_control_vertex(7).expect("valid input")], points[7] * 0.5, 1e-6));
}

#[test]
fn loop_tetrahedron_and_icosahedron_reach_their_limits() {
    // Regular tetrahedron about the origin: valence 3, edge weight 1/5, so the
    // limit of v is 2/5 v + 1/5 (sum of the others = -v) = v / 5.
    let tet =
        [Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, -1.0, -1.0), Vec3::new(-1.0, 1.0, -1.0), Vec3::new(-1.0, -1.0, 1.0)];
    let cage = Cage::new(4, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]);
    let options = Options { scheme: Scheme::Loop, ..Options::default() };
    for levels in 1..=3 {
        let s = Surface::new(&cage, &options, levels).expect("valid input");
        let (p, n) = s.evaluate(&tet);
        for (v, &q) in tet.iter().enumerate() {
            let o = s.output_of_control_vertex(v).expect("valid input");
            assert!(close(p[o], q / 5.0, 1e-6), "{} vs {}", p[o], q / 5.0);
            assert!(n[o].dot(q.normalize()) > 1.0 - 1e-6, "outward normal");
        }
        assert_eq!(s.triangles().len(), 4 << (2 * levels));
    }

    // Icosahedron on the unit sphere: valence 5, neighbours at cos = 1/sqrt(5).
    let phi = (1.0 + 5.0f32.sqrt()) / 2.0;
    let raw = [
        (-1.0, phi, 0.0),
        (1.0, phi, 0.0),
        (-1.0, -phi, 0.0),
        (1.0, -phi, 0.0),
        (0.0, -1.0, phi),
        (0.0, 1.0, phi),
        (0.0, -1.0, -phi),
        (0.0, 1.0, -phi),
        (phi, 0.0, -1.0),
        (phi, 0.0, 1.0),
        (-phi, 0.0, -1.0),
        (-phi, 0.0, 1.0),
    ];
    let ico: Vec<Vec3> = raw.iter().map(|&(x, y, z)| Vec3::new(x, y, z).normalize()).collect();
    let faces = [
        0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3,
        4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1,
    ];
    let cage = Cage::new(12, vec![3; 20], faces.to_vec());
    let n = 5.0f64;
    let beta = 0.25 * (std::f64::consts::TAU / n).cos() + 0.375;
    let gamma = (0.625 - beta * beta) / n;
    let e = 1.0 / (n + 3.0 / (8.0 * gamma));
    let scale = (1.0 - n * e * (1.0 - 1.0 / 5.0f64.sqrt())) as f32;
    let s = Surface::new(&cage, &options, 2).expect("valid input");
    let (p, nrm) = s.evaluate(&ico);
    for (v, &q) in ico.iter().enumerate() {
        let o = s.output_of_control_vertex(v).expect("valid input");
        assert!(close(p[o], q * scale, 1e-6), "{} vs {}", p[o], q * scale);
        assert!(nrm[o].dot(q) > 1.0 - 1e-6);
    }
}

#[test]
fn loop_creases_keep_their_edge() {
    // A flat triangle fan: an infinitely sharp straight crease through the middle
    // stays on its line.
    let points = vec![Vec3::ZERO, Vec3::X, Vec3::Y, -Vec3::X, -Vec3::Y, Vec3::new(2.0, 0.0, 0.0)];
    let cage = Cage::new(6, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 4, 0, 4, 1]);
    let mut creased = cage.clone();
    creased.creases = vec![
        Crease { vertices: [3, 0], sharpness: INFINITELY_SHARP },
        Crease { vertices: [0, 1], sharpness: INFINITELY_SHARP },
    ];
    let s = Surface::new(&creased, &Options { scheme: Scheme::Loop, ..Options::default() }, 3).expect("valid input");
    let (p, _) = s.evaluate(&points);
    let centre = p[s.output_of_control_vertex(0).expect("valid input")];
    assert!(close(centre, Vec3::ZERO, 1e-6), "{centre}");
    // Without the crease the centre would still be at the origin (symmetry), but
    // the boundary-pinned ends move: check that points on the x axis stay on it.
    assert!(p.iter().filter(|q| q.y.abs() < 1e-6).count() >= 2 * 8);
}

#[test]
fn bad_topology_is_an_error_not_a_panic() {
    let e = Surface::new(&Cage::new(3, vec![3], vec![0, 1, 5]), &Options::default(), 1).expect_err("must fail");
    assert!(e.to_string().starts_with("faceVertexIndices"), "{e}");
    let e = Surface::new(
        &Cage::new(4, vec![4], vec![0, 1, 2, 3]),
        &Options { scheme: Scheme::Loop, ..Options::default() },
        1,
    )
    .expect_err("must fail");
    assert!(e.to_string().contains("triangles"), "{e}");
    let mut cage = Cage::new(4, vec![4], vec![0, 1, 2, 3]);
    assert!(cage.set_usd_creases(&[0, 1, 2], &[2], &[1.0]).is_err());
    assert!(cage.set_usd_creases(&[0, 1, 2], &[3], &[1.0, 2.0, 3.0]).is_err());
    assert!(cage.set_usd_creases(&[0, 9], &[2], &[1.0]).is_err());
    assert!(cage.set_usd_creases(&[0, 1], &[2], &[f32::NAN]).is_err());
    cage.set_usd_creases(&[0, 1, 2], &[3], &[1.0, 2.0]).expect("valid input");
    assert_eq!(
        cage.creases,
        vec![Crease { vertices: [0, 1], sharpness: 1.0 }, Crease { vertices: [1, 2], sharpness: 2.0 }]
    );
    cage.set_usd_creases(&[0, 1, 2], &[3], &[f32::INFINITY]).expect("valid input");
    assert_eq!(cage.creases[1].sharpness, INFINITELY_SHARP);
    assert!(cage.set_usd_corners(&[0], &[]).is_err());
    cage.set_usd_corners(&[0, 2], &[1.0, 2.0]).expect("valid input");
    assert_eq!(cage.corners, vec![(0, 1.0), (2, 2.0)]);
}

/// The largest |cos| between an output vertex's normal and the chords to the other
/// corners of its triangles: small when the normals are the limit surface's (the
/// chords shrink towards tangents as the level grows).
fn worst_chord(s: &Surface, points: &[Vec3]) -> f32 {
    let (p, n) = s.evaluate(points);
    let mut worst = 0.0f32;
    for t in s.triangles() {
        for &a in t {
            for &b in t {
                let chord = p[b as usize] - p[a as usize];
                if a != b && chord.length() > 0.0 {
                    worst = worst.max(chord.normalize().dot(n[a as usize]).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn normals_are_tangent_plane_normals_on_every_sector() {
    let points = cube_points();
    let top = [[4, 5], [5, 7], [7, 6], [6, 4]];
    let mut creased = cube();
    creased.creases = top.iter().map(|&vertices| Crease { vertices, sharpness: INFINITELY_SHARP }).collect();
    let mut semi = cube();
    semi.creases = top.iter().map(|&vertices| Crease { vertices, sharpness: 2.5 }).collect();
    semi.corners = vec![(0, 1.5)];
    let (square, square_points) = square();
    for (name, cage, pts, limit) in [
        ("smooth cube", cube(), &points, 0.05),
        ("creased cube", creased, &points, 0.05),
        // Semi-sharp features bend the surface over a few faces: it converges.
        ("semi-sharp cube", semi, &points, 0.0),
        ("open square", square, &square_points, 1e-6),
    ] {
        // Chords shrink as 2^-level, so a right normal's error halves per level.
        let coarse = worst_chord(&Surface::new(&cage, &Options::default(), 4).expect("valid input"), pts);
        let fine = worst_chord(&Surface::new(&cage, &Options::default(), 5).expect("valid input"), pts);
        assert!(fine <= limit || fine <= 0.65 * coarse, "{name}: {coarse} at level 4, {fine} at level 5");
    }
    // Loop: a tetrahedron with one sharp edge.
    let tet =
        [Vec3::new(1.0, 1.0, 1.0), Vec3::new(1.0, -1.0, -1.0), Vec3::new(-1.0, 1.0, -1.0), Vec3::new(-1.0, -1.0, 1.0)];
    let mut cage = Cage::new(4, vec![3; 4], vec![0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]);
    cage.creases = vec![Crease { vertices: [0, 1], sharpness: INFINITELY_SHARP }];
    let options = Options { scheme: Scheme::Loop, ..Options::default() };
    let coarse = worst_chord(&Surface::new(&cage, &options, 4).expect("valid input"), &tet);
    let fine = worst_chord(&Surface::new(&cage, &options, 5).expect("valid input"), &tet);
    assert!(fine <= 0.06 || fine <= 0.65 * coarse, "Loop tetrahedron: {coarse} at level 4, {fine} at level 5");
}

#[test]
fn level_zero_is_the_control_mesh_with_area_weighted_normals() {
    let points = cube_points();
    let s = Surface::new(&cube(), &Options::default(), 0).expect("valid input");
    let (p, n) = s.evaluate(&points);
    assert_eq!(p, points);
    assert_eq!(s.triangles().len(), 12);
    for (q, n) in points.iter().zip(&n) {
        assert!(n.dot(q.normalize()) > 1.0 - 1e-6, "{n} at {q}");
    }
}
