//! Composition as openusd resolves it, seen through streak's reader: sublayers with
//! time offsets and scales, inherits, specializes, and instancing (many instances of
//! a few prototypes share their prototype's geometry in memory).

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use streak_usd::{LoadOptions, Loaded, load};

struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("streak-usd-composition-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        Self(dir)
    }

    fn write(&self, name: &str, text: &str) -> PathBuf {
        let file = self.0.join(name);
        std::fs::write(&file, text).expect("write");
        file
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn open(file: &Path) -> Loaded {
    load(file, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} loads: {e}", file.display()))
}

fn mesh<'a>(scene: &'a streak_scene::Scene, path: &str) -> &'a streak_scene::Mesh {
    scene.meshes.iter().find(|m| m.path == path).unwrap_or_else(|| panic!("no mesh {path}"))
}

const TRIANGLE: &str = r#"uniform token subdivisionScheme = "none"
        point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
        int[] faceVertexCounts = [3]
        int[] faceVertexIndices = [0, 1, 2]"#;

#[test]
fn sublayer_offsets_and_scales_retime_their_samples() {
    let dir = Dir::new("sublayers");
    dir.write(
        "anim.usda",
        &format!(
            r#"#usda 1.0
def Mesh "Moving" {{
    {TRIANGLE}
    double3 xformOp:translate.timeSamples = {{ 0: (0, 0, 0), 10: (10, 0, 0) }}
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
"#
        ),
    );
    dir.write(
        "points.usda",
        r#"#usda 1.0
def Mesh "Morphing" {
    uniform token subdivisionScheme = "none"
    point3f[] points.timeSamples = { 0: [(0, 0, 0), (1, 0, 0), (0, 1, 0)], 4: [(0, 0, 0), (1, 0, 0), (0, 5, 0)] }
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
}
"#,
    );
    // Root time = offset + scale * layer time.
    let root = dir.write(
        "root.usda",
        r#"#usda 1.0
(
    startTimeCode = 20
    subLayers = [
        @./anim.usda@ (offset = 10; scale = 2),
        @./points.usda@ (offset = -4)
    ]
)
"#,
    );
    let Loaded { scene, .. } = open(&root);
    let moving = mesh(&scene, "/Moving");
    let x = |t: f64| moving.world_from_object.eval(t).transform_point3(Vec3::ZERO).x;
    for (root_time, layer_x) in [(10.0, 0.0), (20.0, 5.0), (30.0, 10.0)] {
        assert!((x(root_time) - layer_x).abs() < 1e-4, "at {root_time}: {}", x(root_time));
    }
    // The points' samples move with their layer's offset: layer 0 and 4 are root -4
    // and 0.
    let morphing = mesh(&scene, "/Morphing");
    assert_eq!(morphing.points.times(), [-4.0, 0.0]);
    assert!((morphing.points.eval(2, -2.0).y - 3.0).abs() < 1e-4);
}

#[test]
fn inherits_and_specializes_give_their_opinions_below_local_ones() {
    let dir = Dir::new("arcs");
    let root = dir.write(
        "root.usda",
        &format!(
            r#"#usda 1.0
class Mesh "_Red" {{
    {TRIANGLE}
    color3f[] primvars:displayColor = [(1, 0, 0)]
    double3 xformOp:translate = (0, 5, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
def Mesh "Inherited" ( inherits = </_Red> ) {{ }}
def Mesh "Overridden" ( inherits = </_Red> ) {{
    color3f[] primvars:displayColor = [(0, 0, 1)]
}}
def Mesh "Base" {{
    {TRIANGLE}
    color3f[] primvars:displayColor = [(0, 1, 0)]
}}
def Mesh "Special" ( specializes = </Base> ) {{
    double3 xformOp:translate = (3, 0, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
def Mesh "SpecialOverride" ( specializes = </Base> ) {{
    color3f[] primvars:displayColor = [(1, 1, 0)]
}}
"#
        ),
    );
    let Loaded { scene, report } = open(&root);
    // A class is abstract: not rendered; its inheritors are.
    assert_eq!(report.meshes, 5, "{:?}", scene.meshes.iter().map(|m| &m.path).collect::<Vec<_>>());
    let colour = |path: &str| mesh(&scene, path).inputs[0].values[0];
    let place = |path: &str| mesh(&scene, path).world_from_object.eval(0.0).transform_point3(Vec3::ZERO);
    assert_eq!(colour("/Inherited"), Vec3::X);
    assert_eq!(place("/Inherited"), Vec3::new(0.0, 5.0, 0.0));
    assert_eq!(mesh(&scene, "/Inherited").triangles.len(), 1);
    assert_eq!(colour("/Overridden"), Vec3::Z, "local opinions beat inherited ones");
    assert_eq!(colour("/Special"), Vec3::Y);
    assert_eq!(place("/Special"), Vec3::new(3.0, 0.0, 0.0));
    assert_eq!(colour("/SpecialOverride"), Vec3::new(1.0, 1.0, 0.0), "local opinions beat specialized ones");
}

#[test]
fn a_thousand_instances_of_three_prototypes_share_three_meshes() {
    const INSTANCES: usize = 1000;
    let dir = Dir::new("instances");
    // Three prototypes of different sizes: grids of 8 x 8, 16 x 16, 24 x 24 quads.
    let mut text = String::from("#usda 1.0\nover \"Prototypes\" {\n");
    for (k, n) in [8usize, 16, 24].into_iter().enumerate() {
        let mut points = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                points.push(format!("({}, {}, 0)", i as f32 / n as f32, j as f32 / n as f32));
            }
        }
        let mut indices = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let v = j * (n + 1) + i;
                indices.extend([v, v + 1, v + n + 2, v + n + 1].map(|x| x.to_string()));
            }
        }
        text.push_str(&format!(
            "    def Xform \"P{k}\" {{\n        def Mesh \"Geo\" {{\n            point3f[] points = [{}]\n            \
             int[] faceVertexCounts = [{}]\n            int[] faceVertexIndices = [{}]\n        }}\n    }}\n",
            points.join(", "),
            vec!["4"; n * n].join(", "),
            indices.join(", "),
        ));
    }
    text.push_str("}\ndef Xform \"World\" {\n");
    for i in 0..INSTANCES {
        text.push_str(&format!(
            "    def \"I{i}\" ( instanceable = true prepend references = </Prototypes/P{}> ) {{\n        \
             double3 xformOp:translate = ({}, {}, 0)\n        uniform token[] xformOpOrder = [\"xformOp:translate\"]\n    }}\n",
            i % 3,
            i % 40,
            i / 40
        ));
    }
    text.push_str("}\n");
    let root = dir.write("instances.usda", &text);
    let Loaded { scene, report } = open(&root);
    assert_eq!(report.meshes, INSTANCES);
    let distinct = |ptr: &dyn Fn(&streak_scene::Mesh) -> usize| {
        let mut all: Vec<usize> = scene.meshes.iter().map(ptr).collect();
        all.sort_unstable();
        all.dedup();
        all.len()
    };
    assert_eq!(distinct(&|m| Arc::as_ptr(&m.points) as usize), 3);
    assert_eq!(distinct(&|m| Arc::as_ptr(&m.triangles) as usize), 3);
    // Each instance is where its own transform puts it.
    let m = mesh(&scene, "/World/I41/Geo");
    assert_eq!(m.world_from_object.eval(0.0).transform_point3(Vec3::ZERO), Vec3::new(1.0, 1.0, 0.0));
    assert_eq!(m.triangles.len(), 2 * 24 * 24, "41 % 3 = 2: the 24 x 24 grid");

    let shared = scene.geometry_bytes();
    let alone = |m: &streak_scene::Mesh| {
        streak_scene::Scene { meshes: vec![m.clone()], ..streak_scene::Scene::default() }.geometry_bytes()
    };
    let prototypes: usize = (0..3).map(|k| alone(mesh(&scene, &format!("/World/I{k}/Geo")))).sum();
    let copied: usize = scene.meshes.iter().map(alone).sum();
    eprintln!(
        "1,000 instances of 3 prototypes: {shared} bytes of geometry (the prototypes: {prototypes}; \
         copied per instance it would be about {copied})"
    );
    assert_eq!(shared, prototypes);
    assert!(copied > 300 * shared);
}
