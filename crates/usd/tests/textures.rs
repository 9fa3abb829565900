//! UsdUVTexture: a texture read through `st`, landing where the coordinates put it,
//! with its wrap modes, scale, bias, output channels, UsdTransform2d and fallback,
//! checked on rendered pixels.
//!
//! An orthographic camera looks down -Z at one quad filling the view (4 x 3 units,
//! 32 x 24 pixels); the stage has no lights, so the headlight makes a Lambertian
//! surface render exactly its diffuse colour.

use glam::Vec3;
use streak_render::{RenderOptions, render};
use streak_scene::Scene;
use streak_usd::{LoadOptions, Loaded, load};

const W: u32 = 32;
const H: u32 = 24;

mod common;
use common::CAMERA;

struct Dir(common::Dir);

impl Dir {
    fn new(name: &str) -> Self {
        let dir = common::Dir::new("textures", name);
        // 8 x 8, its quadrants red (top left), green (top right), blue (bottom left),
        // white (bottom right): bilinear lookups are exact inside each quadrant.
        let colour = |x: u32, y: u32| match (x < 4, y < 4) {
            (true, true) => [255, 0, 0],
            (false, true) => [0, 255, 0],
            (true, false) => [0, 0, 255],
            (false, false) => [255, 255, 255],
        };
        let pixels: Vec<u8> = (0..64).flat_map(|i| colour(i % 8, i / 8)).collect();
        image::save_buffer(dir.0.join("quadrants.png"), &pixels, 8, 8, image::ColorType::Rgb8).expect("write");
        Self(dir)
    }

    fn load(&self, st: &str, texture: &str) -> Loaded {
        self.0.load(&quad(st, texture))
    }
}

/// The quad with `st` (its four corners' texture coordinates, counter-clockwise
/// from the lower left) and a material whose diffuse colour is the texture node's
/// `rgb`, with `texture`'s extra inputs (wrap modes, ...).
fn quad(st: &str, texture: &str) -> String {
    format!(
        r#"
def Mesh "Card" (prepend apiSchemas = ["MaterialBindingAPI"]) {{
    point3f[] points = [(-2, -1.5, 0), (2, -1.5, 0), (2, 1.5, 0), (-2, 1.5, 0)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    uniform token subdivisionScheme = "none"
    texCoord2f[] primvars:st = [{st}] (interpolation = "faceVarying")
    rel material:binding = </Looks/Card>
}}
def Scope "Looks" {{
    def Material "Card" {{
        token outputs:surface.connect = </Looks/Card/Surface.outputs:surface>
        def Shader "Surface" {{
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor.connect = </Looks/Card/Texture.outputs:rgb>
            token outputs:surface
        }}
        def Shader "Texture" {{
            uniform token info:id = "UsdUVTexture"
            asset inputs:file = @quadrants.png@
            float2 inputs:st.connect = </Looks/Card/St.outputs:result>
            {texture}
            float3 outputs:rgb
        }}
        def Shader "St" {{
            uniform token info:id = "UsdPrimvarReader_float2"
            string inputs:varname = "st"
            float2 outputs:result
        }}
    }}
}}
"#
    )
}

fn render_rgb(scene: &Scene) -> Vec<Vec3> {
    let options =
        RenderOptions { width: W, height: H, spp: 16, time_slices: 1, threads: Some(2), ..RenderOptions::default() };
    let out = render(scene, &options, &|_, _| {}).expect("renders");
    out.film.rgba.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect()
}

const RED: Vec3 = Vec3::new(1.0, 0.0, 0.0);
const GREEN: Vec3 = Vec3::new(0.0, 1.0, 0.0);
const BLUE: Vec3 = Vec3::new(0.0, 0.0, 1.0);

/// The colours at the centres of the image's quadrants: lower left, lower right,
/// upper right, upper left.
fn quadrants(image: &[Vec3]) -> [Vec3; 4] {
    let at = |x: u32, y: u32| image[(y * W + x) as usize];
    [at(8, 18), at(24, 18), at(24, 6), at(8, 6)]
}

fn assert_quadrants(got: [Vec3; 4], want: [Vec3; 4], what: &str) {
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((*g - w).abs().max_element() < 0.02, "{what}, quadrant {k}: {g} vs {w}");
    }
}

const UNIT: &str = "(0, 0), (1, 0), (1, 1), (0, 1)";

#[test]
fn a_texture_lands_where_st_puts_it() {
    let dir = Dir::new("st");
    // st's origin is the image's lower left: blue there, white to its right, green
    // top right, red top left.
    let Loaded { scene, report } = dir.load(UNIT, "");
    assert!(report.warnings.iter().all(|w| !w.contains("inputs:")), "{:?}", report.warnings);
    assert_quadrants(quadrants(&render_rgb(&scene)), [BLUE, Vec3::ONE, GREEN, RED], "st as authored");
    // Flipped t: the image upside down.
    let Loaded { scene, .. } = dir.load("(0, 1), (1, 1), (1, 0), (0, 0)", "");
    assert_quadrants(quadrants(&render_rgb(&scene)), [RED, GREEN, Vec3::ONE, BLUE], "t flipped");
    // Flipped s: mirrored left to right.
    let Loaded { scene, .. } = dir.load("(1, 0), (0, 0), (0, 1), (1, 1)", "");
    assert_quadrants(quadrants(&render_rgb(&scene)), [Vec3::ONE, BLUE, RED, GREEN], "s flipped");
}

#[test]
fn wrap_modes_decide_what_lies_beyond_the_image() {
    let dir = Dir::new("wrap");
    // st from 0 to 2 over the quad: its lower-left quarter is the whole image.
    let twice = "(0, 0), (2, 0), (2, 2), (0, 2)";
    let run = |wrap: &str| {
        let Loaded { scene, .. } =
            dir.load(twice, &format!("token inputs:wrapS = \"{wrap}\"\n            token inputs:wrapT = \"{wrap}\""));
        let image = render_rgb(&scene);
        // Pixels whose st lies well inside one quadrant of the image or of its
        // continuation: (0.28, 0.21), (1.28, 0.21), (1.28, 1.21) and (1.78, 0.21).
        let at = |x: u32, y: u32| image[(y * W + x) as usize];
        [at(4, 21), at(20, 21), at(20, 9), at(28, 21)]
    };
    let expect = |wrap: &str, want: [Vec3; 4]| {
        for (k, (g, w)) in run(wrap).iter().zip(want).enumerate() {
            assert!((*g - w).abs().max_element() < 0.02, "{wrap}, probe {k}: {g} vs {w}");
        }
    };
    expect("repeat", [BLUE, BLUE, BLUE, Vec3::ONE]);
    // Clamp: beyond s = 1 the right column (white below, green above).
    expect("clamp", [BLUE, Vec3::ONE, GREEN, Vec3::ONE]);
    // Mirror: s = 1.28 reads 0.72, t = 1.21 reads 0.79, s = 1.78 reads 0.22.
    expect("mirror", [BLUE, Vec3::ONE, GREEN, BLUE]);
    expect("black", [BLUE, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO]);
    // useMetadata, with no metadata in a PNG: black, the spec's default.
    expect("useMetadata", [BLUE, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO]);
}

#[test]
fn scale_bias_transform2d_and_the_fallback() {
    let dir = Dir::new("params");
    // scale halves, bias adds a quarter: blue (0, 0, 1) becomes (0.25, 0.25, 0.75).
    let Loaded { scene, .. } = dir
        .load(UNIT, "float4 inputs:scale = (0.5, 0.5, 0.5, 1)\n            float4 inputs:bias = (0.25, 0.25, 0.25, 0)");
    let [lower_left, ..] = quadrants(&render_rgb(&scene));
    assert!((lower_left - Vec3::new(0.25, 0.25, 0.75)).abs().max_element() < 0.02, "{lower_left}");
    // A texture that cannot be read: one warning naming it, and the fallback.
    let Loaded { scene, report } =
        dir.load(UNIT, "float4 inputs:fallback = (0.3, 0.6, 0.9, 1)\n            asset inputs:file = @missing.png@");
    assert!(report.warnings.iter().any(|w| w.contains("missing.png")), "{:?}", report.warnings);
    let got = quadrants(&render_rgb(&scene));
    assert_quadrants(got, [Vec3::new(0.3, 0.6, 0.9); 4], "fallback");
}

#[test]
fn a_transform2d_moves_the_texture() {
    let dir = Dir::new("transform2d");
    let file = dir.0.0.join("scene.usda");
    // The primvar reader through a UsdTransform2d translating st by half the image in
    // s: the quadrants swap left and right (repeat wrap).
    let text = format!("#usda 1.0\n{CAMERA}\n{}", quad(UNIT, "token inputs:wrapS = \"repeat\"\n            token inputs:wrapT = \"repeat\""))
        .replace(
            "float2 inputs:st.connect = </Looks/Card/St.outputs:result>",
            "float2 inputs:st.connect = </Looks/Card/Move.outputs:result>",
        )
        .replace(
            "        def Shader \"St\" {",
            "        def Shader \"Move\" {\n            uniform token info:id = \"UsdTransform2d\"\n            float2 inputs:in.connect = </Looks/Card/St.outputs:result>\n            float2 inputs:translation = (0.5, 0)\n            float2 outputs:result\n        }\n        def Shader \"St\" {",
        );
    std::fs::write(&file, text).expect("write");
    let Loaded { scene, report } = load(&file, &LoadOptions::default()).expect("loads");
    assert!(report.warnings.iter().all(|w| !w.contains("Transform2d")), "{:?}", report.warnings);
    assert_quadrants(quadrants(&render_rgb(&scene)), [Vec3::ONE, BLUE, RED, GREEN], "translated by half");
}

/// The card as a 2 x 2 grid of quads under `scheme`, with `st` faceVarying through
/// indices: each face's corners index the values of their points, listed in reverse
/// order of the points (so the indices are not the point indices), and
/// `faceVaryingLinearInterpolation` `fvar`.
fn grid_card(scheme: &str, fvar: &str) -> String {
    let points: Vec<(f32, f32)> = (0..9).map(|i| (-2.0 + 2.0 * (i % 3) as f32, -1.5 + 1.5 * (i / 3) as f32)).collect();
    let faces: Vec<[usize; 4]> =
        (0..4).map(|f| (f % 2, f / 2)).map(|(i, j)| [i + 3 * j, i + 1 + 3 * j, i + 4 + 3 * j, i + 3 + 3 * j]).collect();
    let list = |items: Vec<String>| items.join(", ");
    let st: Vec<String> =
        points.iter().rev().map(|(x, y)| format!("({}, {})", (x + 2.0) / 4.0, (y + 1.5) / 3.0)).collect();
    let indices: Vec<String> = faces.iter().flatten().map(|&p| (8 - p).to_string()).collect();
    quad(&list(st), "")
        .replace(
            "point3f[] points = [(-2, -1.5, 0), (2, -1.5, 0), (2, 1.5, 0), (-2, 1.5, 0)]",
            &format!("point3f[] points = [{}]", list(points.iter().map(|(x, y)| format!("({x}, {y}, 0)")).collect())),
        )
        .replace("int[] faceVertexCounts = [4]", "int[] faceVertexCounts = [4, 4, 4, 4]")
        .replace(
            "int[] faceVertexIndices = [0, 1, 2, 3]",
            &format!(
                "int[] faceVertexIndices = [{}]\n    int[] primvars:st:indices = [{}]\n    uniform token faceVaryingLinearInterpolation = \"{fvar}\"",
                list(faces.iter().flatten().map(|p| p.to_string()).collect()),
                list(indices)
            ),
        )
        .replace("uniform token subdivisionScheme = \"none\"", &format!("uniform token subdivisionScheme = \"{scheme}\""))
}

fn psnr(a: &[Vec3], b: &[Vec3]) -> f32 {
    let mse = a.iter().zip(b).map(|(x, y)| (*x - *y).length_squared() / 3.0).sum::<f32>() / a.len() as f32;
    -10.0 * mse.max(1e-12).log10()
}

#[test]
fn a_subdivided_card_keeps_its_texture_where_st_puts_it() {
    let dir = Dir::new("subdivided");
    let Loaded { scene, .. } = dir.0.load(&grid_card("none", "cornersPlus1"));
    let flat = render_rgb(&scene);
    assert_quadrants(quadrants(&flat), [BLUE, Vec3::ONE, GREEN, RED], "the control mesh");
    // A planar grid refines to itself, and st matching its points is affine in
    // them, so every rule puts every texel where the control mesh does.
    for fvar in ["cornersPlus1", "none", "boundaries", "all"] {
        let Loaded { scene, report } = dir.0.load(&grid_card("catmullClark", fvar));
        assert!(report.warnings.iter().all(|w| w.contains("headlight")), "{:?}", report.warnings);
        assert!(scene.meshes[0].triangles.len() > 8 * 16, "{fvar}: refined");
        let smooth = render_rgb(&scene);
        assert_quadrants(quadrants(&smooth), [BLUE, Vec3::ONE, GREEN, RED], fvar);
        let db = psnr(&flat, &smooth);
        assert!(db > 40.0, "{fvar}: {db} dB");
    }
}
