//! UsdUVTexture: a texture read through `st`, landing where the coordinates put it,
//! with its wrap modes, scale, bias, output channels, UsdTransform2d and fallback,
//! checked on rendered pixels.
//!
//! An orthographic camera looks down -Z at one quad filling the view (4 x 3 units,
//! 32 x 24 pixels); the stage has no lights, so the headlight makes a Lambertian
//! surface render exactly its diffuse colour (the card's UsdPreviewSurface is in
//! the specular workflow with the black default `specularColor`: Lambertian).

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
    card(st, "color3f inputs:diffuseColor.connect = </Looks/Card/Texture.outputs:rgb>", "quadrants.png", texture)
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
    // The node's fallback, not the value authored on the input it feeds; and the
    // schema's (0, 0, 0, 1) where the node authors none.
    for (node, want) in [("float4 inputs:fallback = (0.3, 0.6, 0.9, 1)", Vec3::new(0.3, 0.6, 0.9)), ("", Vec3::ZERO)] {
        let surface = "color3f inputs:diffuseColor = (1, 0, 1)\n            \
                       color3f inputs:diffuseColor.connect = </Looks/Card/Texture.outputs:rgb>";
        let Loaded { scene, .. } = dir.0.load(&card(UNIT, surface, "missing.png", node));
        assert_quadrants(quadrants(&render_rgb(&scene)), [want; 4], &format!("fallback with {node:?}"));
    }
}

/// The quad whose texture reads `st` through a UsdTransform2d with `inputs`
/// (repeat wrap).
fn transformed(dir: &Dir, inputs: &str) -> Loaded {
    let file = dir.0.0.join("scene.usda");
    let text = format!("#usda 1.0\n{CAMERA}\n{}", quad(UNIT, "token inputs:wrapS = \"repeat\"\n            token inputs:wrapT = \"repeat\""))
        .replace(
            "float2 inputs:st.connect = </Looks/Card/St.outputs:result>",
            "float2 inputs:st.connect = </Looks/Card/Move.outputs:result>",
        )
        .replace(
            "        def Shader \"St\" {",
            &format!("        def Shader \"Move\" {{\n            uniform token info:id = \"UsdTransform2d\"\n            float2 inputs:in.connect = </Looks/Card/St.outputs:result>\n            {inputs}\n            float2 outputs:result\n        }}\n        def Shader \"St\" {{"),
        );
    std::fs::write(&file, text).expect("write");
    let loaded = load(&file, &LoadOptions::default()).expect("loads");
    assert!(loaded.report.warnings.iter().all(|w| !w.contains("Transform2d")), "{:?}", loaded.report.warnings);
    loaded
}

#[test]
fn a_transform2d_moves_the_texture() {
    let dir = Dir::new("transform2d");
    // Translating st by half the image in s: the quadrants swap left and right.
    let Loaded { scene, .. } = transformed(&dir, "float2 inputs:translation = (0.5, 0)");
    assert_quadrants(quadrants(&render_rgb(&scene)), [Vec3::ONE, BLUE, RED, GREEN], "translated by half");
    // Scale, then rotation (degrees, counter-clockwise), then translation, as the
    // schema orders them: s halved and a quarter turn put the card's lower half on
    // the image's right column's lower texels and its upper half on the left
    // column's: (s, t) -> (0.5 s, t) -> (-t, 0.5 s), repeated.
    let Loaded { scene, .. } =
        transformed(&dir, "float2 inputs:scale = (0.5, 1)\n            float inputs:rotation = 90");
    assert_quadrants(quadrants(&render_rgb(&scene)), [Vec3::ONE, Vec3::ONE, BLUE, BLUE], "scaled, then turned");
    // A half turn: the image upside down and mirrored.
    let Loaded { scene, .. } = transformed(&dir, "float inputs:rotation = 180");
    assert_quadrants(quadrants(&render_rgb(&scene)), [GREEN, RED, BLUE, Vec3::ONE], "half a turn");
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

/// The quad with `st` from (0, 0) at its lower left to (1, 1) and a white
/// UsdPreviewSurface whose `surface` inputs (`inputs:...` lines, connections to
/// `</Looks/Card/Texture.outputs:...>`) read `file` through `Texture`.
fn material_quad(surface: &str, file: &str, texture: &str) -> String {
    card(UNIT, &format!("color3f inputs:diffuseColor = (1, 1, 1)\n            {surface}"), file, texture)
}

/// The quad with `st` and a UsdPreviewSurface with the `surface` inputs, reading
/// `file` through a UsdUVTexture with the `texture` inputs (its `st` from a
/// primvar reader).
fn card(st: &str, surface: &str, file: &str, texture: &str) -> String {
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
            {surface}
            int inputs:useSpecularWorkflow = 1
            token outputs:surface
        }}
        def Shader "Texture" {{
            uniform token info:id = "UsdUVTexture"
            asset inputs:file = @{file}@
            float2 inputs:st.connect = </Looks/Card/St.outputs:result>
            {texture}
            float3 outputs:rgb
            float outputs:a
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

#[test]
fn a_normal_map_tilts_the_shading_normal_in_the_tangent_space_of_st() {
    let dir = Dir::new("normal");
    // 16-bit, raw: the tangent-space normal (0.6, 0, 0.8) encoded as (n + 1) / 2.
    let encode = |c: f32| ((c + 1.0) * 0.5 * 65535.0).round() as u16;
    let texel = [encode(0.6), encode(0.0), encode(0.8)];
    let pixels: Vec<u16> = (0..16).flat_map(|_| texel).collect();
    let bytes: Vec<u8> = pixels.iter().flat_map(|v| v.to_ne_bytes()).collect();
    image::save_buffer(dir.0.0.join("normal.png"), &bytes, 4, 4, image::ColorType::Rgb16).expect("write");
    let surface = "normal3f inputs:normal.connect = </Looks/Card/Texture.outputs:rgb>";
    let texture = "float4 inputs:scale = (2, 2, 2, 1)\n            float4 inputs:bias = (-1, -1, -1, 0)\n            token inputs:sourceColorSpace = \"raw\"";
    let Loaded { scene, report } = dir.0.load(&material_quad(surface, "normal.png", texture));
    assert!(report.warnings.iter().all(|w| !w.contains("inputs:normal")), "{:?}", report.warnings);
    let mapped = &scene.textures[scene.meshes[0].material];
    assert!(mapped.iter().any(|t| t.input == streak_scene::Input::Normal), "{mapped:?}");
    // The headlight shines along the view (-Z) and makes a white Lambertian
    // surface facing it render 1: the tilted normal renders its z, 0.8 (up to the
    // 16-bit encoding).
    let decoded = texel.map(|v| f32::from(v) / 65535.0 * 2.0 - 1.0);
    let z = decoded[2] / (decoded[0] * decoded[0] + decoded[1] * decoded[1] + decoded[2] * decoded[2]).sqrt();
    for c in quadrants(&render_rgb(&scene)) {
        assert!((c.x - z).abs() < 1e-3, "{c} vs {z}");
    }
    // The same card as a Catmull-Clark surface (planar: its limit is the card),
    // its st refined with it: the same tilt.
    let subdivided = material_quad(surface, "normal.png", texture)
        .replace("uniform token subdivisionScheme = \"none\"", "uniform token subdivisionScheme = \"catmullClark\"");
    let Loaded { scene, .. } = dir.0.load(&subdivided);
    assert!(scene.meshes[0].triangles.len() > 8, "refined");
    for c in quadrants(&render_rgb(&scene)) {
        assert!((c.x - z).abs() < 1e-3, "subdivided: {c} vs {z}");
    }
    // Without the connection: 1.
    let Loaded { scene, .. } = dir.0.load(&material_quad("", "normal.png", texture));
    assert!((quadrants(&render_rgb(&scene))[0].x - 1.0).abs() < 1e-3);
}

/// Coverage (alpha) summed over the image, and at the centres of the image's
/// quadrants (as [`quadrants`]).
fn coverage(scene: &Scene) -> (f32, [f32; 4]) {
    let options =
        RenderOptions { width: W, height: H, spp: 16, time_slices: 1, threads: Some(2), ..RenderOptions::default() };
    let rgba = render(scene, &options, &|_, _| {}).expect("renders").film.rgba;
    let at = |x: u32, y: u32| rgba[(y * W + x) as usize][3];
    (rgba.iter().map(|p| p[3]).sum(), [at(8, 18), at(24, 18), at(24, 6), at(8, 6)])
}

#[test]
fn opacity_threshold_cuts_out_a_texture_alpha_checker() {
    let dir = Dir::new("cutout");
    // 2 x 2, RGBA: alpha 1 top left and bottom right, 0.25 elsewhere.
    let alpha = |x: u32, y: u32| if x == y { 255u8 } else { 64 };
    let pixels: Vec<u8> = (0..4).flat_map(|i| [255, 255, 255, alpha(i % 2, i / 2)]).collect();
    image::save_buffer(dir.0.0.join("leaf.png"), &pixels, 2, 2, image::ColorType::Rgba8).expect("write");
    let load = |threshold: &str| {
        let surface =
            format!("float inputs:opacity.connect = </Looks/Card/Texture.outputs:a>\n            {threshold}");
        dir.0.load(&material_quad(
            &surface,
            "leaf.png",
            "token inputs:wrapS = \"clamp\"\n            token inputs:wrapT = \"clamp\"",
        ))
    };
    let all = (W * H) as f32;
    // Threshold 0.5: where the texture's bilinear lookup reaches 0.5 (between the
    // texel centres alpha runs linearly from 1 to 0.25, so the opaque quadrants
    // reach a third of the way into their neighbours), all or nothing.
    let Loaded { scene, report } = load("float inputs:opacityThreshold = 0.5");
    assert!(report.warnings.iter().all(|w| !w.contains("opacity")), "{:?}", report.warnings);
    let (cut, centres) = coverage(&scene);
    // Lower right and upper left opaque, the others absent: nothing partial.
    assert_eq!(centres, [0.0, 1.0, 0.0, 1.0]);
    // The share of the quad where that holds, from the bilinear function sampled on
    // a fine grid, independently of the renderer.
    let bilinear = |s: f32, t: f32| {
        let a = |x: i32, y: i32| if x.clamp(0, 1) == y.clamp(0, 1) { 1.0 } else { 64.0 / 255.0 };
        let (x, y) = (s * 2.0 - 0.5, (1.0 - t) * 2.0 - 0.5);
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (xi, yi) = (x0 as i32, y0 as i32);
        let top = a(xi, yi) * (1.0 - fx) + a(xi + 1, yi) * fx;
        let bottom = a(xi, yi + 1) * (1.0 - fx) + a(xi + 1, yi + 1) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    let n = 400;
    let inside = (0..n * n)
        .filter(|i| {
            bilinear((i % n) as f32 / n as f32 + 0.5 / n as f32, (i / n) as f32 / n as f32 + 0.5 / n as f32) >= 0.5
        })
        .count();
    let expected = all * inside as f32 / (n * n) as f32;
    assert!((cut - expected).abs() < 0.02 * all, "{cut} vs {expected} of {all}");
    assert!(expected > 0.6 * all && expected < 0.7 * all, "{expected}");
    // Without a threshold: the alpha is a coverage, its mean over the quad.
    let Loaded { scene, .. } = load("");
    let mean: f32 = {
        let m = (0..n * n)
            .map(|i| bilinear((i % n) as f32 / n as f32 + 0.5 / n as f32, (i / n) as f32 / n as f32 + 0.5 / n as f32))
            .sum::<f32>();
        m / (n * n) as f32
    };
    let (soft, centres) = coverage(&scene);
    assert!((soft / all - mean).abs() < 0.02, "{} vs {mean}", soft / all);
    assert!(cut - soft > 0.03 * all, "{soft} vs {cut}");
    // A quarter of the samples see the 64 / 255 quadrants.
    assert!(centres[0] > 0.0 && centres[0] < 0.5 && centres[1] == 1.0, "{centres:?}");
    // Outside [0, 1]: clamped with a warning naming the shader; 1 keeps only alpha 1.
    let Loaded { scene, report } = load("float inputs:opacityThreshold = 1.5");
    assert!(
        report.warnings.iter().any(|w| w.contains("/Looks/Card/Surface") && w.contains("opacityThreshold")),
        "{:?}",
        report.warnings
    );
    let (strict, _) = coverage(&scene);
    // Alpha 1 only where the lookup clamps to an opaque texel: between the quad's
    // corner and the texel's centre, a quarter of each opaque quadrant, an eighth
    // of the quad.
    assert!((strict - all / 8.0).abs() < 0.01 * all, "{strict} vs {}", all / 8.0);
    let Loaded { report, .. } = load("float inputs:opacityThreshold = -1");
    assert!(report.warnings.iter().any(|w| w.contains("opacityThreshold -1")), "{:?}", report.warnings);
}

#[test]
fn a_non_finite_opacity_threshold_is_an_error_naming_it() {
    let dir = Dir::new("nan-threshold");
    let pixels = [255u8; 16];
    image::save_buffer(dir.0.0.join("leaf.png"), &pixels, 2, 2, image::ColorType::Rgba8).expect("write");
    let file = dir.0.0.join("scene.usda");
    let body = material_quad("float inputs:opacityThreshold = nan", "leaf.png", "");
    std::fs::write(&file, format!("#usda 1.0\n{CAMERA}\n{body}")).expect("write");
    let error = load(&file, &LoadOptions::default()).expect_err("a NaN threshold is refused");
    let message = error.to_string();
    assert!(message.contains("/Looks/Card/Surface") && message.contains("inputs:opacityThreshold"), "{message}");
}

#[test]
fn a_texture_resolves_relative_to_the_layer_that_authors_it() {
    // The card and its material live in `assets/card.usda`, a sublayer of the root
    // stage one directory up; its `@quadrants.png@` is `assets/quadrants.png`, and
    // no such file sits beside the root layer.
    let dir = Dir::new("authoring-layer");
    let dir = &dir.0;
    let assets = dir.0.join("assets");
    std::fs::create_dir_all(&assets).expect("assets dir");
    std::fs::rename(dir.0.join("quadrants.png"), assets.join("quadrants.png")).expect("move the image");
    std::fs::write(assets.join("card.usda"), format!("#usda 1.0\n{}", quad(UNIT, ""))).expect("write card");
    let root = dir.0.join("scene.usda");
    std::fs::write(&root, format!("#usda 1.0\n(\n    subLayers = [@assets/card.usda@]\n)\n{CAMERA}")).expect("write");
    assert!(!dir.0.join("quadrants.png").exists());
    let Loaded { scene, report } = load(&root, &LoadOptions::default()).unwrap_or_else(|e| panic!("loads: {e}"));
    assert!(report.warnings.iter().all(|w| !w.contains("quadrants")), "{:?}", report.warnings);
    assert_quadrants(quadrants(&render_rgb(&scene)), [BLUE, Vec3::ONE, GREEN, RED], "texture of a sublayer");
}

#[test]
fn a_texture_inside_a_usdz_package_is_read_from_it() {
    // A package holding the stage (first, as USDZ asks) and its texture; nothing is
    // extracted beside it.
    let dir = Dir::new("usdz");
    let png = std::fs::read(dir.0.0.join("quadrants.png")).expect("the image");
    let stage = format!("#usda 1.0\n{CAMERA}\n{}", quad(UNIT, ""));
    let package = dir.0.0.join("card.usdz");
    common::write_package(&package, &[("card.usda", stage.as_bytes()), ("quadrants.png", &png)]);
    std::fs::remove_file(dir.0.0.join("quadrants.png")).expect("only the packaged image is left");
    let Loaded { scene, report } = load(&package, &LoadOptions::default()).unwrap_or_else(|e| panic!("loads: {e}"));
    assert!(report.warnings.iter().all(|w| !w.contains("quadrants")), "{:?}", report.warnings);
    assert_quadrants(quadrants(&render_rgb(&scene)), [BLUE, Vec3::ONE, GREEN, RED], "texture in the package");
}

const CLAMP: &str = "token inputs:wrapS = \"clamp\"\n            token inputs:wrapT = \"clamp\"";

#[test]
fn formats_and_colour_spaces_decode_to_linear_values() {
    // One grey image per format, filling the card: what the headlight shows is the
    // texture's linear value.
    let dir = Dir::new("formats");
    let d = &dir.0.0;
    image::save_buffer(d.join("grey8.png"), &[128u8; 12], 2, 2, image::ColorType::Rgb8).expect("png8");
    let sixteen: Vec<u8> = [32768u16; 12].iter().flat_map(|v| v.to_ne_bytes()).collect();
    image::save_buffer(d.join("grey16.png"), &sixteen, 2, 2, image::ColorType::Rgb16).expect("png16");
    let jpeg = image::RgbImage::from_pixel(8, 8, image::Rgb([128, 128, 128]));
    jpeg.save(d.join("grey.jpg")).expect("jpeg");
    exr::prelude::write_rgba_file(d.join("grey.exr"), 2, 2, |_, _| (0.5f32, 0.5f32, 0.5f32, 0.25f32)).expect("exr");
    let srgb_half = {
        let c: f32 = 128.0 / 255.0;
        ((c + 0.055) / 1.055).powf(2.4)
    };
    for (file, space, want, tolerance) in [
        ("grey8.png", "auto", srgb_half, 2e-3),
        ("grey8.png", "raw", 128.0 / 255.0, 2e-3),
        ("grey8.png", "sRGB", srgb_half, 2e-3),
        ("grey16.png", "auto", 32768.0 / 65535.0, 2e-3),
        ("grey16.png", "sRGB", 0.2140, 2e-3),
        ("grey.jpg", "auto", srgb_half, 0.01),
        ("grey.exr", "auto", 0.5, 1e-4),
        // Float files are linear whatever the node says.
        ("grey.exr", "sRGB", 0.5, 1e-4),
    ] {
        // Clamped: a 2 x 2 image's lookups near the card's edges would otherwise
        // blend in the black beyond it.
        let texture = format!("token inputs:sourceColorSpace = \"{space}\"\n{CLAMP}");
        let surface = "color3f inputs:diffuseColor.connect = </Looks/Card/Texture.outputs:rgb>";
        let Loaded { scene, report } = dir.0.load(&card(UNIT, surface, file, &texture));
        assert!(report.warnings.iter().all(|w| !w.contains("Texture")), "{file} {space}: {:?}", report.warnings);
        for (k, q) in quadrants(&render_rgb(&scene)).into_iter().enumerate() {
            assert!(
                (q - Vec3::splat(want)).abs().max_element() < tolerance,
                "{file} {space}, quadrant {k}: {q} vs {want}"
            );
        }
    }
}

#[test]
fn single_channel_outputs_and_an_exr_alpha_feed_float_inputs() {
    // Opacity read from one channel at a time: its mean is the card's coverage. An
    // 8-bit file's colour channels are decoded from sRGB, its alpha never; an EXR's
    // alpha is its `A` channel.
    let dir = Dir::new("channels");
    let d = &dir.0.0;
    image::save_buffer(d.join("rgba.png"), &[255u8, 128, 0, 64].repeat(4), 2, 2, image::ColorType::Rgba8).expect("png");
    exr::prelude::write_rgba_file(d.join("alpha.exr"), 2, 2, |_, _| (1.0f32, 1.0f32, 1.0f32, 0.25f32)).expect("exr");
    let srgb_half = {
        let c: f32 = 128.0 / 255.0;
        ((c + 0.055) / 1.055).powf(2.4)
    };
    let all = (W * H) as f32;
    for (file, output, want) in [
        ("rgba.png", "r", 1.0),
        ("rgba.png", "g", srgb_half),
        ("rgba.png", "b", 0.0),
        ("rgba.png", "a", 64.0 / 255.0),
        ("alpha.exr", "a", 0.25),
    ] {
        let surface = format!("float inputs:opacity.connect = </Looks/Card/Texture.outputs:{output}>");
        let texture = format!("float outputs:{output}\n{CLAMP}");
        let Loaded { scene, report } = dir.0.load(&card(UNIT, &surface, file, &texture));
        assert!(report.warnings.iter().all(|w| !w.contains("Texture")), "{file} {output}: {:?}", report.warnings);
        let (covered, _) = coverage(&scene);
        assert!((covered / all - want).abs() < 0.03, "{file} outputs:{output}: coverage {} vs {want}", covered / all);
    }
}
