//! Subdivision surfaces read from small stages (written to a temporary directory)
//! and from the usd-wg `Creases_SpinningPyramids` asset (skipped with a notice when
//! the shared folder is absent).

use glam::Vec3;
use std::path::PathBuf;
use streak_scene::{Input, Mesh};
use streak_usd::{Dicing, LoadOptions, Loaded, UsdError, load};

/// A fresh directory under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("streak-usd-subdiv-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the temporary directory");
        Self(dir)
    }

    fn stage(&self, name: &str, body: &str) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, format!("#usda 1.0\n(\n    startTimeCode = 1\n    endTimeCode = 1\n)\n\n{body}\n"))
            .expect("write the stage");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A unit cube about the origin, 10 units in front of a camera, with `extra`
/// attributes; `(0.5, 0.5, 0.5)` is point 7.
fn cube(extra: &str) -> String {
    format!(
        r#"
def Camera "Cam"
{{
    float focalLength = 50
    float horizontalAperture = 20.955
    float verticalAperture = 15.2908
    double3 xformOp:translate = (0, 0, 10)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
def Mesh "Cube"
{{
    int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]
    int[] faceVertexIndices = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]
    point3f[] points = [(-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (-0.5, 0.5, -0.5), (0.5, 0.5, -0.5), (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (-0.5, 0.5, 0.5), (0.5, 0.5, 0.5)]
    {extra}
}}
"#
    )
}

fn with(max_level: u8, resolution: [u32; 2]) -> LoadOptions {
    LoadOptions {
        dicing: Dicing { max_level, resolution: Some(resolution), ..Dicing::default() },
        ..LoadOptions::default()
    }
}

fn open(path: &std::path::Path, options: &LoadOptions) -> Loaded {
    load(path, options).unwrap_or_else(|e| panic!("{} should load: {e}", path.display()))
}

fn positions(mesh: &Mesh) -> Vec<Vec3> {
    mesh.points.sample(0).to_vec()
}

#[test]
fn catmull_clark_meshes_render_their_limit_surface() {
    let dir = TempDir::new("cube");
    let file = dir.stage("cube.usda", &cube(""));
    let Loaded { scene, report } = open(&file, &with(3, [640, 480]));
    assert!(report.warnings.iter().all(|w| w.contains("headlight")), "only the default light: {:?}", report.warnings);
    let mesh = &scene.meshes[0];
    // The cube spans about 120 px at 640x480: 3 levels (the cap) of 6 * 4^3 quads.
    assert_eq!(mesh.triangles.len(), 6 * 64 * 2);
    let p = positions(mesh);
    let normals = mesh.normals.as_ref().expect("limit normals").sample(0).to_vec();
    assert_eq!(normals.len(), p.len());
    // The corner's limit is (0.25, 0.25, 0.25), with the diagonal as its normal.
    let corner = p.iter().position(|q| (*q - Vec3::splat(0.25)).length() < 1e-6).expect("the corner's limit point");
    assert!(normals[corner].dot(Vec3::ONE.normalize()) > 1.0 - 1e-6);
    // Every point lies between the face centres' limit (34/81 from the centre) and
    // the corners' (sqrt(3) / 4).
    assert!(p.iter().all(|q| q.length() >= 34.0 / 81.0 - 1e-6 && q.length() <= 3.0f32.sqrt() / 4.0 + 1e-6));

    // Levels follow the longest edge on screen, 50 / 20.955 * width / 9.5 pixels
    // at the front face: 16.1 px at 64 wide (5 levels), 3.5 px at 14 (2 levels), 0.75 px at 3 (none).
    let levels = |width: u32| {
        let loaded = open(&file, &with(8, [width, width * 3 / 4]));
        let quads = loaded.scene.meshes[0].triangles.len() / 2 / 6;
        quads.trailing_zeros() / 2
    };
    assert_eq!((levels(64), levels(14), levels(3)), (5, 2, 0));
}

#[test]
fn the_scheme_decides_what_is_drawn() {
    let dir = TempDir::new("schemes");
    let none = open(&dir.stage("none.usda", &cube("uniform token subdivisionScheme = \"none\"")), &with(4, [640, 480]));
    assert_eq!(none.scene.meshes[0].triangles.len(), 12);
    assert_eq!(positions(&none.scene.meshes[0])[7], Vec3::splat(0.5));
    let bilinear = open(
        &dir.stage("bilinear.usda", &cube("uniform token subdivisionScheme = \"bilinear\"")),
        &with(4, [640, 480]),
    );
    assert_eq!(bilinear.scene.meshes[0].triangles.len(), 12);
    assert!(bilinear.report.warnings.iter().any(|w| w.contains("bilinear")), "{:?}", bilinear.report.warnings);
    // Loop on quads is not defined: the control mesh, with a warning.
    let quads =
        open(&dir.stage("loopquads.usda", &cube("uniform token subdivisionScheme = \"loop\"")), &with(4, [640, 480]));
    assert_eq!(quads.scene.meshes[0].triangles.len(), 12);
    assert!(quads.report.warnings.iter().any(|w| w.contains("triangles")), "{:?}", quads.report.warnings);
    // --dice-max 0: the control mesh.
    let zero = open(&dir.stage("zero.usda", &cube("")), &with(0, [640, 480]));
    assert_eq!(zero.scene.meshes[0].triangles.len(), 12);
}

#[test]
fn loop_tetrahedra_reach_their_limit() {
    let dir = TempDir::new("loop");
    let body = r#"
def Mesh "Tet"
{
    int[] faceVertexCounts = [3, 3, 3, 3]
    int[] faceVertexIndices = [0, 1, 2, 0, 2, 3, 0, 3, 1, 1, 3, 2]
    point3f[] points = [(1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1)]
    uniform token subdivisionScheme = "loop"
}
"#;
    let Loaded { scene, .. } = open(&dir.stage("tet.usda", body), &with(2, [640, 480]));
    let mesh = &scene.meshes[0];
    assert_eq!(mesh.triangles.len(), 4 * 16);
    let p = positions(mesh);
    // v / 5 for each control vertex.
    for v in [Vec3::new(1.0, 1.0, 1.0), Vec3::new(-1.0, -1.0, 1.0)] {
        assert!(p.iter().any(|q| (*q - v / 5.0).length() < 1e-6), "{v}");
    }
}

#[test]
fn creases_and_corners_are_read() {
    let dir = TempDir::new("creases");
    // Every edge infinitely sharp: the refined cube is the cube.
    let edges = "int[] creaseIndices = [0, 1, 3, 2, 0, 4, 5, 7, 6, 4, 0, 4, 1, 5, 2, 6, 3, 7]\n    int[] creaseLengths = [5, 5, 2, 2, 2, 2]\n    float[] creaseSharpnesses = [10, 10, 10, 10, 10, 10]";
    let Loaded { scene, .. } = open(&dir.stage("sharp.usda", &cube(edges)), &with(3, [640, 480]));
    let p = positions(&scene.meshes[0]);
    assert!(p.iter().all(|q| (q.abs().max_element() - 0.5).abs() < 1e-6));
    // A corner stays put.
    let corner = "int[] cornerIndices = [7]\n    float[] cornerSharpnesses = [10]";
    let Loaded { scene, .. } = open(&dir.stage("corner.usda", &cube(corner)), &with(3, [640, 480]));
    assert!(positions(&scene.meshes[0]).contains(&Vec3::splat(0.5)));
    // interpolateBoundary on an open mesh: a single quad's corners.
    let quad = |boundary: &str| {
        format!(
            "def Mesh \"Quad\"\n{{\n    int[] faceVertexCounts = [4]\n    int[] faceVertexIndices = [0, 1, 2, 3]\n    point3f[] points = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]\n    uniform token interpolateBoundary = \"{boundary}\"\n}}\n"
        )
    };
    let corner_kept = |boundary: &str| {
        let Loaded { scene, .. } = open(&dir.stage(&format!("{boundary}.usda"), &quad(boundary)), &with(2, [640, 480]));
        (positions(&scene.meshes[0]).contains(&Vec3::ZERO), scene.meshes[0].triangles.len())
    };
    assert_eq!(corner_kept("edgeAndCorner"), (true, 32));
    assert_eq!(corner_kept("edgeOnly"), (false, 32));
    assert_eq!(corner_kept("none").1, 0);
}

#[test]
fn bad_subdivision_tags_name_file_prim_and_attribute() {
    let dir = TempDir::new("bad");
    for (name, extra, attribute) in [
        (
            "lengths",
            "int[] creaseIndices = [0, 1, 3]\n    int[] creaseLengths = [2]\n    float[] creaseSharpnesses = [1]",
            "creaseLengths",
        ),
        (
            "sharpness",
            "int[] creaseIndices = [0, 1]\n    int[] creaseLengths = [2]\n    float[] creaseSharpnesses = [1, 2, 3]",
            "creaseSharpnesses",
        ),
        ("index", "int[] cornerIndices = [99]\n    float[] cornerSharpnesses = [1]", "cornerIndices"),
        ("boundary", "uniform token interpolateBoundary = \"sometimes\"", "interpolateBoundary"),
        ("fvar", "uniform token faceVaryingLinearInterpolation = \"wobbly\"", "faceVaryingLinearInterpolation"),
    ] {
        let file = dir.stage(&format!("{name}.usda"), &cube(extra));
        let e = load(&file, &LoadOptions::default()).expect_err(name);
        assert!(matches!(e, UsdError::Invalid { .. }), "{name}: {e}");
        let message = e.to_string();
        assert!(message.starts_with(&file.display().to_string()), "{message}");
        assert!(message.contains(&format!("/Cube: {attribute}")), "{name}: {message}");
    }
}

#[test]
fn every_time_sample_is_refined_by_the_same_stencil() {
    let dir = TempDir::new("motion");
    // The second sample is the first moved by (1, 0, 0).
    let corners: Vec<[f32; 3]> =
        (0..8).map(|i| [(i & 1) as f32 - 0.5, ((i >> 1) & 1) as f32 - 0.5, ((i >> 2) & 1) as f32 - 0.5]).collect();
    let array = |dx: f32| {
        let items: Vec<String> = corners.iter().map(|[x, y, z]| format!("({}, {y}, {z})", x + dx)).collect();
        format!("[{}]", items.join(", "))
    };
    let authored = format!("point3f[] points = [{}]", &array(0.0)[1..array(0.0).len() - 1]);
    let body = cube("")
        .replace(&authored, &format!("point3f[] points.timeSamples = {{ 0: {}, 2: {} }}", array(0.0), array(1.0)));
    assert!(body.contains("timeSamples"), "{body}");
    let Loaded { scene, .. } = open(&dir.stage("motion.usda", &body), &with(2, [640, 480]));
    let points = &scene.meshes[0].points;
    assert_eq!(points.times(), [0.0, 2.0], "{body}");
    let (a, b) = (points.sample(0), points.sample(1));
    assert_eq!(a.len(), b.len());
    // Affine stencils commute with the translation.
    assert!(a.iter().zip(b).all(|(a, b)| (*b - *a - Vec3::X).length() < 1e-6));
}

/// Each vertex's position and diffuse colour.
fn colours(mesh: &Mesh) -> Vec<(Vec3, Vec3)> {
    let input = mesh.inputs.iter().find(|i| i.input == Input::Diffuse).expect("a diffuse colour");
    positions(mesh).into_iter().zip(input.values.iter().copied()).collect()
}

#[test]
fn face_varying_colours_follow_the_refinement() {
    let dir = TempDir::new("fvar");
    // Unindexed: every face-vertex its own colour, so every face is a region of its
    // own, its corners pinned (cornersPlus1): each face shows its four colours
    // bilinearly, not one average.
    let colour = |i: usize| Vec3::new(i as f32 / 23.0, (i % 4) as f32 / 3.0, (i % 3) as f32 / 2.0);
    let list: Vec<String> = (0..24).map(|i| format!("({}, {}, {})", colour(i).x, colour(i).y, colour(i).z)).collect();
    let primvar = format!("color3f[] primvars:displayColor = [{}] (interpolation = \"faceVarying\")", list.join(", "));
    let Loaded { scene, .. } = open(&dir.stage("unindexed.usda", &cube(&primvar)), &with(3, [640, 480]));
    let found = colours(&scene.meshes[0]);
    // Point 7's limit, (0.25, 0.25, 0.25), is the third corner of faces 1, 3 and 5.
    let mut at_corner: Vec<Vec3> =
        found.iter().filter(|(p, _)| (*p - Vec3::splat(0.25)).length() < 1e-6).map(|(_, c)| *c).collect();
    at_corner.sort_by(|a, b| a.x.total_cmp(&b.x));
    assert_eq!(at_corner, vec![colour(6), colour(14), colour(22)]);
    // The +z face's centre (the highest point) is the average of its corners.
    let (_, centre) = found.iter().copied().max_by(|a, b| a.0.z.total_cmp(&b.0.z)).expect("points");
    let mean = (4..8).map(colour).sum::<Vec3>() / 4.0;
    assert!((centre - mean).length() < 1e-5, "{centre} != {mean}");
    // Its colours vary across it (the points nearer +z than any other axis).
    let top: Vec<Vec3> = found.iter().filter(|(p, _)| p.z >= p.x.abs().max(p.y.abs())).map(|(_, c)| *c).collect();
    let spread = top.iter().map(|c| (*c - mean).length()).fold(0.0, f32::max);
    assert!(spread > 0.3, "{spread}");

    // Indexed by the points: the channel is the vertex topology, so the colours are
    // those of vertex interpolation, and no vertex splits.
    let per_point: Vec<String> =
        (0..8).map(|i| format!("({}, {}, {})", colour(i).x, colour(i).y, colour(i).z)).collect();
    let face_varying = format!(
        "color3f[] primvars:displayColor = [{}] (interpolation = \"faceVarying\")\n    int[] primvars:displayColor:indices = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]",
        per_point.join(", ")
    );
    let vertex = format!("color3f[] primvars:displayColor = [{}] (interpolation = \"vertex\")", per_point.join(", "));
    let Loaded { scene: fv, .. } = open(&dir.stage("indexed.usda", &cube(&face_varying)), &with(3, [640, 480]));
    let Loaded { scene: v, .. } = open(&dir.stage("vertex.usda", &cube(&vertex)), &with(3, [640, 480]));
    let (fv, v) = (colours(&fv.meshes[0]), colours(&v.meshes[0]));
    assert_eq!(fv.len(), v.len(), "no seams");
    for ((p, a), (q, b)) in fv.iter().zip(&v) {
        assert!((*p - *q).length() < 1e-6 && (*a - *b).length() < 1e-5, "{p}: {a} vs {b}");
    }

    // Varying: bilinear over each control face (UsdGeomPrimvar), not smooth like
    // vertex: a corner keeps its point's colour, a face's centre is the mean of its
    // four, where vertex interpolation blends in the neighbours.
    let varying = format!("color3f[] primvars:displayColor = [{}] (interpolation = \"varying\")", per_point.join(", "));
    // Alone (the surface refines the channel under `all`), and beside a faceVarying
    // primvar under the mesh's own rule (a second refinement does).
    let opacity: Vec<String> = (0..24).map(|i| format!("{}", 0.5 + i as f32 / 48.0)).collect();
    let both = format!(
        "{varying}\n    float[] primvars:displayOpacity = [{}] (interpolation = \"faceVarying\")",
        opacity.join(", ")
    );
    let mean = [4, 5, 6, 7].map(colour).iter().sum::<Vec3>() / 4.0;
    for (name, primvars) in [("varying.usda", &varying), ("both.usda", &both)] {
        let Loaded { scene: va, .. } = open(&dir.stage(name, &cube(primvars)), &with(3, [640, 480]));
        let va = colours(&va.meshes[0]);
        let at_7 = va.iter().find(|(p, _)| (*p - Vec3::splat(0.25)).length() < 1e-6).map(|(_, c)| *c);
        assert!((at_7.expect("point 7") - colour(7)).length() < 1e-6, "{name}: point 7 keeps its colour");
        let (_, centre) = va.iter().copied().max_by(|a, b| a.0.z.total_cmp(&b.0.z)).expect("points");
        assert!((centre - mean).length() < 1e-5, "{name}: {centre} != {mean}");
    }
    let (_, smooth) = v.iter().copied().max_by(|a, b| a.0.z.total_cmp(&b.0.z)).expect("points");
    assert!((smooth - mean).length() > 1e-3, "vertex interpolation differs at the centre: {smooth}");
}

fn asset(relative: &str) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/usd-wg");
    if !root.is_dir() {
        eprintln!("notice: {} is absent; skipping the usd-wg subdivision test", root.display());
        return None;
    }
    Some(root.join(relative))
}

/// Bounds of a mesh's first sample, in object space.
fn bounds(mesh: &Mesh) -> (Vec3, Vec3) {
    let p = positions(mesh);
    p.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), q| (lo.min(*q), hi.max(*q)))
}

#[test]
fn spinning_pyramids_keep_their_creases_and_corners() {
    let Some(file) = asset("full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda") else { return };
    let control = open(&file, &with(0, [480, 360]));
    let refined = open(&file, &with(3, [480, 360]));
    assert!(refined.report.warnings.iter().all(|w| !w.contains("subdivision")), "{:?}", refined.report.warnings);
    let find = |loaded: &Loaded, name: &str| -> Mesh {
        loaded.scene.meshes.iter().find(|m| m.path.contains(name)).cloned().unwrap_or_else(|| panic!("no {name}"))
    };
    for name in ["Pyramid_NoCreases", "Pyramid_EdgeCreases", "Pyramid_CornerCreases"] {
        let (c, r) = (find(&control, name), find(&refined, name));
        assert_eq!(r.triangles.len(), c.triangles.len() * 4 * 16, "{name}: 3 levels of the 24 quads");
        let (cp, rp) = (positions(&c), positions(&r));
        let (clo, chi) = bounds(&c);
        let (rlo, rhi) = bounds(&r);
        let shrink = (chi - clo).length() - (rhi - rlo).length();
        match name {
            // Smooth: the limit surface shrinks inside its cage.
            "Pyramid_NoCreases" => assert!(shrink > 0.05, "{name}: {shrink}"),
            // Sharp outer edges: the pyramid's corners stay put, so its bounds do.
            "Pyramid_EdgeCreases" => assert!(shrink.abs() < 1e-5, "{name}: {shrink}"),
            // Two sharp corners (points 0 and 2) stay exactly where they are.
            _ => {
                for v in [0, 2] {
                    assert!(rp.iter().any(|q| (*q - cp[v]).length() < 1e-6), "{name}: corner {v}");
                }
                assert!(shrink > 0.0);
            }
        }
    }
}
