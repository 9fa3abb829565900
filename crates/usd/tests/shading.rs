//! What a stage without a full shading setup looks like: the default light, and
//! primvars (`displayColor` with every interpolation and indices, and the primvars
//! `UsdPrimvarReader_*` shaders feed into material inputs), checked on the data and
//! on rendered pixels.
//!
//! The scenes are seen by an orthographic camera looking down -Z at quads in the
//! z = 0 plane, so the headlight (irradiance pi along the view) makes a Lambertian
//! surface render exactly its diffuse colour.

use glam::Vec3;
use streak_render::{RenderOptions, render};
use streak_scene::{Input, Scene};
use streak_usd::{LoadOptions, Loaded, load};

const W: u32 = 32;
const H: u32 = 24;

mod common;

struct Dir(common::Dir);

impl Dir {
    fn new(name: &str) -> Self {
        Self(common::Dir::new("shading", name))
    }

    fn load(&self, body: &str) -> Loaded {
        self.0.load(body)
    }
}

/// Two unit-height quads side by side filling the view: faces 0 (x < 0) and 1
/// (x > 0), points 0 1 2 along the bottom and 3 4 5 along the top.
fn quads(name: &str, extra: &str) -> String {
    format!(
        r#"
def Mesh "{name}" {{
    point3f[] points = [(-2, -1.5, 0), (0, -1.5, 0), (2, -1.5, 0), (-2, 1.5, 0), (0, 1.5, 0), (2, 1.5, 0)]
    int[] faceVertexCounts = [4, 4]
    int[] faceVertexIndices = [0, 1, 4, 3, 1, 2, 5, 4]
    uniform token subdivisionScheme = "none"
    {extra}
}}
"#
    )
}

fn render_rgb(scene: &Scene) -> Vec<[f32; 3]> {
    let options =
        RenderOptions { width: W, height: H, spp: 16, time_slices: 1, threads: Some(2), ..RenderOptions::default() };
    let out = render(scene, &options, &|_, _| {}).expect("renders");
    out.film.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect()
}

fn pixel(image: &[[f32; 3]], x: u32, y: u32) -> Vec3 {
    Vec3::from_array(image[(y * W + x) as usize])
}

fn assert_close(got: Vec3, want: Vec3, what: &str) {
    assert!((got - want).abs().max_element() < 2e-3, "{what}: {got} vs {want}");
}

const RED: Vec3 = Vec3::new(1.0, 0.0, 0.0);
const GREEN: Vec3 = Vec3::new(0.0, 1.0, 0.0);
const BLUE: Vec3 = Vec3::new(0.0, 0.0, 1.0);

#[test]
fn a_stage_without_lights_is_lit_by_a_headlight_with_one_warning() {
    let dir = Dir::new("headlight");
    let Loaded { mut scene, report } = dir.load(&quads("Quads", ""));
    assert!(scene.headlight.is_some());
    assert!(scene.lights.is_empty());
    let lines: Vec<&String> = report.warnings.iter().filter(|w| w.contains("headlight")).collect();
    assert_eq!(lines.len(), 1, "{:?}", report.warnings);
    // The headlight travels along the camera's view.
    let camera = scene.camera.clone().expect("camera");
    let lights = scene.lights_at(&camera, scene.frame);
    assert!(matches!(lights[..], [streak_scene::Light::Distant { direction, shadows: false, .. }]
        if (direction - Vec3::NEG_Z).length() < 1e-6));
    // Lit: the default grey 0.18 exactly, facing the camera.
    let lit = render_rgb(&scene);
    assert_close(pixel(&lit, 8, 12), Vec3::splat(0.18), "headlit grey");
    // --no-default-light: dark.
    scene.headlight = None;
    assert!(render_rgb(&scene).iter().all(|p| *p == [0.0; 3]));
}

#[test]
fn a_stage_whose_lights_are_all_off_stays_dark() {
    let dir = Dir::new("off");
    let lights = r#"
def DistantLight "Sun" { token visibility = "invisible" }
def SphereLight "Bulb" {
    float inputs:intensity = 0
    double3 xformOp:translate = (0, 0, 3)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
"#;
    let Loaded { scene, report } = dir.load(&format!("{lights}{}", quads("Quads", "")));
    assert!(scene.headlight.is_none(), "the stage has lights");
    assert!(!report.warnings.iter().any(|w| w.contains("headlight")));
    assert!(render_rgb(&scene).iter().all(|p| *p == [0.0; 3]));
    // One light on: lit, and still no headlight.
    let Loaded { scene, .. } =
        dir.load(&format!("def DistantLight \"Sun\" {{ float inputs:intensity = 1 }}\n{}", quads("Quads", "")));
    assert!(scene.headlight.is_none());
    assert!(render_rgb(&scene).iter().any(|p| p[0] > 0.01));
}

/// The mesh's displayColor values per vertex, and its rendered image.
fn display_color(primvar: &str) -> (Scene, Vec<[f32; 3]>) {
    let dir = Dir::new("display");
    let Loaded { scene, .. } = dir.load(&quads("Quads", primvar));
    let image = render_rgb(&scene);
    (scene, image)
}

#[test]
fn display_color_with_every_interpolation_colours_meshes_without_a_material() {
    // constant
    let (scene, image) = display_color(r#"color3f[] primvars:displayColor = [(0.2, 0.4, 0.6)]"#);
    assert_eq!(scene.meshes[0].inputs[0].input, Input::Diffuse);
    assert_eq!(scene.meshes[0].points.len(), 6, "nothing to split");
    for x in [4, 28] {
        assert_close(pixel(&image, x, 12), Vec3::new(0.2, 0.4, 0.6), "constant");
    }
    // uniform, and uniform through indices
    for primvar in [
        r#"color3f[] primvars:displayColor = [(1, 0, 0), (0, 1, 0)] ( interpolation = "uniform" )"#,
        r#"color3f[] primvars:displayColor = [(0, 1, 0), (1, 0, 0)] ( interpolation = "uniform" )
           int[] primvars:displayColor:indices = [1, 0]"#,
    ] {
        let (scene, image) = display_color(primvar);
        assert_eq!(scene.meshes[0].points.len(), 8, "points 1 and 4 split between the faces");
        assert_close(pixel(&image, 8, 12), RED, "uniform, face 0");
        assert_close(pixel(&image, 24, 12), GREEN, "uniform, face 1");
    }
    // faceVarying, indexed: the left face's corners red, the right face's green
    // except its top-right corner (point 5) blue.
    let (scene, image) = display_color(
        r#"color3f[] primvars:displayColor = [(1, 0, 0), (0, 1, 0), (0, 0, 1)] ( interpolation = "faceVarying" )
           int[] primvars:displayColor:indices = [0, 0, 0, 0, 1, 1, 2, 1]"#,
    );
    assert_eq!(scene.meshes[0].points.len(), 8);
    assert_close(pixel(&image, 8, 12), RED, "faceVarying, face 0");
    // Pixel (20, 20) is at (0.5625, -1.0625), in the triangle (1, 2, 5) of the fan,
    // where point 5 weighs (y + 1.5) / 3.
    assert_close(pixel(&image, 20, 20), GREEN.lerp(BLUE, 0.4375 / 3.0), "faceVarying, face 1");
    assert!(pixel(&image, 30, 1).z > 0.8, "faceVarying, face 1's blue corner: {}", pixel(&image, 30, 1));
    // vertex and varying: red on the left and middle columns, blue on the right;
    // the right face blends linearly.
    for interpolation in ["vertex", "varying"] {
        let (scene, image) = display_color(&format!(
            r#"color3f[] primvars:displayColor = [(1, 0, 0), (1, 0, 0), (0, 0, 1), (1, 0, 0), (1, 0, 0), (0, 0, 1)] ( interpolation = "{interpolation}" )"#
        ));
        assert_eq!(scene.meshes[0].points.len(), 6, "per-point values split nothing");
        assert_close(pixel(&image, 8, 12), RED, interpolation);
        // Pixel 24's centre is 0.53125 of the way across the right face.
        assert_close(pixel(&image, 24, 12), RED.lerp(BLUE, 0.53125), interpolation);
    }
    // vertex through indices
    let (_, image) = display_color(
        r#"color3f[] primvars:displayColor = [(0, 1, 0), (1, 0, 0)] ( interpolation = "vertex" )
           int[] primvars:displayColor:indices = [1, 1, 0, 1, 1, 0]"#,
    );
    assert_close(pixel(&image, 8, 12), RED, "indexed vertex");
    assert_close(pixel(&image, 24, 12), RED.lerp(GREEN, 0.53125), "indexed vertex");
}

#[test]
fn bad_primvars_are_errors_naming_the_attribute() {
    let dir = Dir::new("bad");
    let file = dir.0.0.join("bad.usda");
    for (primvar, message) in [
        (r#"color3f[] primvars:displayColor = [(1, 0, 0)] ( interpolation = "uniform" )"#, "1 values for uniform"),
        (r#"color3f[] primvars:displayColor = [(1, 0, 0)] ( interpolation = "sideways" )"#, "interpolation sideways"),
        (
            r#"color3f[] primvars:displayColor = [(1, 0, 0)] ( interpolation = "constant" )
               int[] primvars:displayColor:indices = [3]"#,
            "index 3 out of range",
        ),
    ] {
        std::fs::write(&file, format!("#usda 1.0\n{}", quads("Quads", primvar))).expect("write");
        let e = load(&file, &LoadOptions::default()).expect_err("invalid primvar").to_string();
        assert!(e.contains("/Quads") && e.contains("primvars:displayColor") && e.contains(message), "{e}");
    }
}

const READERS: &str = r#"
def Material "Mat" {
    token outputs:surface.connect = </Mat/Surface.outputs:surface>
    def Shader "Surface" {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor.connect = </Mat/Tint.outputs:result>
        float inputs:roughness.connect = </Mat/Rough.outputs:result>
        color3f inputs:emissiveColor.connect = </Mat/Glow.outputs:result>
        color3f inputs:specularColor.connect = </Mat/Spec.outputs:result>
        int inputs:useSpecularWorkflow = 1
        token outputs:surface
    }
    def Shader "Tint" {
        uniform token info:id = "UsdPrimvarReader_float3"
        string inputs:varname = "tint"
        float3 inputs:fallback = (0, 0, 1)
        float3 outputs:result
    }
    def Shader "Rough" {
        uniform token info:id = "UsdPrimvarReader_float"
        string inputs:varname = "rough"
        float inputs:fallback = 0.25
        float outputs:result
    }
    def Shader "Glow" {
        uniform token info:id = "UsdPrimvarReader_float4"
        string inputs:varname = "glow"
        float4 outputs:result
    }
    def Shader "Spec" {
        uniform token info:id = "UsdPrimvarReader_float2"
        string inputs:varname = "spec"
        float2 inputs:fallback = (0.5, 0.5)
        float2 outputs:result
    }
}
"#;

#[test]
fn primvar_readers_feed_material_inputs_with_their_fallbacks() {
    let dir = Dir::new("readers");
    let bound = r#"rel material:binding = </Mat>
    color3f[] primvars:tint = [(1, 0, 0), (0, 1, 0)] ( interpolation = "uniform" )
    float[] primvars:rough = [0.75] ( interpolation = "constant" )
    float4[] primvars:glow = [(0.25, 0.5, 0.75, 1)] ( interpolation = "constant" )
    float2[] primvars:spec = [(0.1, 0.2)] ( interpolation = "constant" )
    color3f[] primvars:displayColor = [(1, 1, 1)]"#;
    let Loaded { scene, report } = dir.load(&format!("{READERS}{}", quads("Quads", bound)));
    assert!(!report.warnings.iter().any(|w| w.contains("Mat/")), "{:?}", report.warnings);
    let mesh = &scene.meshes[0];
    let inputs: Vec<Input> = mesh.inputs.iter().map(|i| i.input).collect();
    assert_eq!(
        inputs,
        [Input::Diffuse, Input::Emissive, Input::Roughness, Input::Specular],
        "displayColor is not read"
    );
    let value = |input: Input| mesh.inputs.iter().find(|i| i.input == input).map(|i| i.values[0]);
    assert_eq!(value(Input::Roughness), Some(Vec3::splat(0.75)), "float");
    assert_eq!(value(Input::Specular), Some(Vec3::new(0.1, 0.2, 0.0)), "float2");
    assert_eq!(value(Input::Emissive), Some(Vec3::new(0.25, 0.5, 0.75)), "float4");
    // Rendered without the specular lobe (whose Fresnel term would weigh the
    // diffuse colour): the faces differ by their diffuse colour alone, and glow.
    let mut lambert = scene.clone();
    let mesh = &mut lambert.meshes[0];
    lambert.materials[mesh.material].specular = Vec3::ZERO;
    mesh.inputs = std::sync::Arc::new(mesh.inputs.iter().filter(|i| i.input != Input::Specular).cloned().collect());
    let image = render_rgb(&lambert);
    let glow = Vec3::new(0.25, 0.5, 0.75);
    let (left, right) = (pixel(&image, 8, 12), pixel(&image, 24, 12));
    assert_close(left - right, RED - GREEN, "tint per face");
    assert_close(left, RED + glow, "red and glowing");

    // Without the primvars: the readers' fallbacks (the float4 reader's is zero).
    let Loaded { scene, .. } = dir.load(&format!("{READERS}{}", quads("Quads", "rel material:binding = </Mat>")));
    assert!(scene.meshes[0].inputs.is_empty());
    let m = scene.materials[scene.meshes[0].material];
    assert_eq!((m.diffuse, m.roughness, m.emissive, m.specular), (BLUE, 0.25, Vec3::ZERO, Vec3::new(0.5, 0.5, 0.0)));
}

/// A quad at z = 1 in front of the two quads at z = 0.
fn front(extra: &str) -> String {
    format!(
        r#"
def Mesh "Front" {{
    point3f[] points = [(-2, -1.5, 1), (2, -1.5, 1), (2, 1.5, 1), (-2, 1.5, 1)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    {extra}
}}
"#
    )
}

fn render_with(scene: &Scene, shading: streak_render::ShadingMode) -> streak_render::Film {
    let options = RenderOptions {
        width: W,
        height: H,
        spp: 64,
        time_slices: 1,
        threads: Some(2),
        shading,
        ..RenderOptions::default()
    };
    render(scene, &options, &|_, _| {}).expect("renders").film
}

/// The mean colour of a block of pixels.
fn mean(film: &streak_render::Film, xs: std::ops::Range<u32>) -> Vec3 {
    let mut sum = Vec3::ZERO;
    let mut n = 0.0;
    for y in 2..H - 2 {
        for x in xs.clone() {
            let p = film.rgba[(y * W + x) as usize];
            sum += Vec3::new(p[0], p[1], p[2]);
            n += 1.0;
        }
    }
    sum / n
}

#[test]
fn display_opacity_and_material_opacity_let_what_is_behind_show_through() {
    let dir = Dir::new("opacity");
    let back = quads("Back", r#"color3f[] primvars:displayColor = [(0, 0, 1)]"#);
    // Half opaque red in front of blue: half of the samples see each.
    let half = front(
        r#"color3f[] primvars:displayColor = [(1, 0, 0)]
    float[] primvars:displayOpacity = [0.5]"#,
    );
    let Loaded { scene, .. } = dir.load(&format!("{back}{half}"));
    let film = render_with(&scene, streak_render::ShadingMode::Undersampled);
    let m = mean(&film, 2..W - 2);
    assert!((m.x - 0.5).abs() < 0.03 && (m.z - 0.5).abs() < 0.03 && (m.x + m.z - 1.0).abs() < 1e-4, "{m}");
    // The same visibility in both modes: their difference is shading alone.
    let regular = render_with(&scene, streak_render::ShadingMode::Regular);
    assert_eq!(regular.depth, film.depth);
    // Per vertex: transparent on the left, opaque on the right.
    let ramp = front(
        r#"color3f[] primvars:displayColor = [(1, 0, 0)]
    float[] primvars:displayOpacity = [0, 1, 1, 0] ( interpolation = "vertex" )"#,
    );
    let Loaded { scene, .. } = dir.load(&format!("{back}{ramp}"));
    let film = render_with(&scene, streak_render::ShadingMode::Undersampled);
    let (left, right) = (mean(&film, 0..4), mean(&film, W - 4..W));
    assert!(left.x < 0.15 && left.z > 0.85, "{left}");
    assert!(right.x > 0.85 && right.z < 0.15, "{right}");
    // A material's opacity: a quarter of the samples see the front.
    let material = r#"
def Material "Glass" {
    token outputs:surface.connect = </Glass/Surface.outputs:surface>
    def Shader "Surface" {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (1, 0, 0)
        float inputs:opacity = 0.25
        token outputs:surface
    }
}
"#;
    let glass = front("rel material:binding = </Glass>");
    let Loaded { scene, .. } = dir.load(&format!("{material}{back}{glass}"));
    let film = render_with(&scene, streak_render::ShadingMode::Undersampled);
    let m = mean(&film, 2..W - 2);
    assert!((m.x - 0.25).abs() < 0.03 && (m.z - 0.75).abs() < 0.03, "{m}");
    // Fully opaque opacity adds nothing.
    let opaque = front(r#"float[] primvars:displayOpacity = [1]"#);
    let Loaded { scene, .. } = dir.load(&format!("{back}{opaque}"));
    assert!(scene.meshes.iter().all(|m| m.inputs.iter().all(|i| i.input != Input::Opacity)));
}

#[test]
fn preview_surface_workflow_inputs_are_read_from_the_stage() {
    // `metallic`, `ior`, `clearcoat`, `clearcoatRoughness` and `useSpecularWorkflow`
    // as the loader turns them into a material.
    let dir = Dir::new("workflows");
    let material = |inputs: &str| {
        let body = format!(
            r#"def Material "Mat" {{
    token outputs:surface.connect = </Mat/Surface.outputs:surface>
    def Shader "Surface" {{
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (0.8, 0.4, 0.2)
        {inputs}
        token outputs:surface
    }}
}}
{}"#,
            quads("Quads", "rel material:binding = </Mat>")
        );
        let Loaded { scene, report } = dir.load(&body);
        assert!(!report.warnings.iter().any(|w| w.contains("/Mat")), "{:?}", report.warnings);
        scene.materials[scene.meshes[0].material]
    };
    let f0 = |ior: f32| ((ior - 1.0) / (ior + 1.0)).powi(2);
    // Metallic workflow: a dielectric's reflectance from `ior`, tinted towards the
    // base colour (and the diffuse gone) as the surface becomes metal.
    let m = material("float inputs:metallic = 0\n        float inputs:ior = 2");
    assert!((m.specular - Vec3::splat(f0(2.0))).abs().max_element() < 1e-6, "{}", m.specular);
    assert_eq!(m.diffuse, Vec3::new(0.8, 0.4, 0.2));
    let m = material("float inputs:metallic = 1");
    assert!((m.specular - Vec3::new(0.8, 0.4, 0.2)).abs().max_element() < 1e-6, "{}", m.specular);
    assert_eq!(m.diffuse, Vec3::ZERO);
    let m = material("float inputs:metallic = 0.5");
    let half = Vec3::splat(f0(1.5)).lerp(Vec3::new(0.8, 0.4, 0.2), 0.5);
    assert!((m.specular - half).abs().max_element() < 1e-6, "{} vs {half}", m.specular);
    assert!((m.diffuse - Vec3::new(0.4, 0.2, 0.1)).abs().max_element() < 1e-6, "{}", m.diffuse);
    // Nothing authored: the metallic workflow's dielectric, 4% at `ior` 1.5; and
    // `specularColor` is not read there.
    let m = material("");
    assert!((m.specular - Vec3::splat(f0(1.5))).abs().max_element() < 1e-6, "{}", m.specular);
    let m = material("color3f inputs:specularColor = (0.9, 0.9, 0.9)");
    assert!((m.specular - Vec3::splat(f0(1.5))).abs().max_element() < 1e-6, "{}", m.specular);
    // Specular workflow: `specularColor` as the reflectance, `metallic` not read.
    let m = material(
        "int inputs:useSpecularWorkflow = 1\n        color3f inputs:specularColor = (0.1, 0.2, 0.3)\n        float inputs:metallic = 1",
    );
    assert_eq!((m.specular, m.diffuse), (Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.8, 0.4, 0.2)));
    // The clear coat, its roughness clamped to [0, 1].
    let m = material("float inputs:clearcoat = 0.7\n        float inputs:clearcoatRoughness = 1.5");
    assert_eq!((m.clearcoat, m.clearcoat_roughness), (0.7, 1.0));
}
