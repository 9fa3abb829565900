//! Cubic BasisCurves render along the curve their basis defines: the rendered
//! centreline of a hair is within a quarter of a pixel of the analytic curve.

use streak_render::{RenderOptions, render};
use streak_usd::{Dicing, LoadOptions, load};

const W: u32 = 64;
const H: u32 = 48;
/// Pixels per scene unit: an orthographic view 8 x 6 units wide.
const PX: f32 = 8.0;

/// A cubic Bezier with x linear in its parameter: x = -3 + 6 t, y the Bezier of
/// (-1, 2, -2, 1), so y is an analytic function of x.
fn analytic_y(x: f32) -> f32 {
    let t = (x + 3.0) / 6.0;
    let s = 1.0 - t;
    -s * s * s + 3.0 * 2.0 * t * s * s + 3.0 * -2.0 * t * t * s + t * t * t
}

fn stage(curve: &str) -> String {
    format!(
        r#"#usda 1.0
def Camera "Cam" {{
    token projection = "orthographic"
    float horizontalAperture = 80
    float verticalAperture = 60
    float2 clippingRange = (0.1, 100)
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}
def DistantLight "Sun" {{ float inputs:intensity = 3 }}
{curve}
"#
    )
}

/// Per pixel column: the coverage-weighted mean scene-space y of the rendered hair.
fn centreline(usda: &str, name: &str) -> (Vec<Option<f32>>, usize) {
    let dir = std::env::temp_dir().join(format!("streak-usd-curves-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("hair.usda");
    std::fs::write(&file, usda).expect("write");
    let options =
        LoadOptions { dicing: Dicing { resolution: Some([W, H]), ..Dicing::default() }, ..LoadOptions::default() };
    let loaded = load(&file, &options).unwrap_or_else(|e| panic!("loads: {e}"));
    std::fs::remove_dir_all(&dir).ok();
    let options =
        RenderOptions { width: W, height: H, spp: 64, time_slices: 1, threads: Some(2), ..RenderOptions::default() };
    let film = render(&loaded.scene, &options, &|_, _| {}).expect("renders").film;
    let columns = (0..W)
        .map(|x| {
            let (mut weight, mut sum) = (0.0f32, 0.0f32);
            for y in 0..H {
                let alpha = film.rgba[(y * W + x) as usize][3];
                weight += alpha;
                sum += alpha * (3.0 - (y as f32 + 0.5) / PX);
            }
            (weight > 0.5).then(|| sum / weight)
        })
        .collect();
    (columns, loaded.report.ribbon_triangles)
}

/// The mean of the analytic curve's y over pixel column `x`.
fn column_mean(x: u32) -> f32 {
    let n = 256;
    (0..n).map(|k| analytic_y(-4.0 + (x as f32 + (k as f32 + 0.5) / n as f32) / PX)).sum::<f32>() / n as f32
}

#[test]
fn hair_from_cubic_curves_follows_the_curve_within_a_quarter_pixel() {
    let bezier = r#"def BasisCurves "Hair" {
    uniform token type = "cubic"
    uniform token basis = "bezier"
    int[] curveVertexCounts = [4]
    point3f[] points = [(-3, -1, 0), (-1, 2, 0), (1, -2, 0), (3, 1, 0)]
    float[] widths = [0.375] ( interpolation = "constant" )
}"#;
    // The same curve as a pinned Catmull-Rom would not be: the Bezier's control
    // points as straight segments are pixels away from it.
    let (columns, triangles) = centreline(&stage(bezier), "bezier");
    let n = 4096;
    let point = |k: usize| {
        let x = -3.0 + 6.0 * k as f32 / n as f32;
        glam::Vec2::new(x, analytic_y(x))
    };
    let length_px = (0..n).map(|k| (point(k + 1) - point(k)).length()).sum::<f32>() * PX;
    // By default pieces are at most 4 px long, and shorter where the curve bends.
    let pieces = (triangles / 2) as f32;
    assert!(pieces >= length_px / 4.0 && pieces <= length_px, "{pieces} pieces along {length_px} px");
    let mut worst = 0.0f32;
    let mut checked = 0;
    // Columns inside the curve's x range (-3, 3), a pixel clear of its ends.
    for x in 9..W - 9 {
        let got = columns[x as usize].unwrap_or_else(|| panic!("column {x} is empty"));
        let error = (got - column_mean(x)).abs() * PX;
        worst = worst.max(error);
        checked += 1;
    }
    assert!(checked >= 40);
    assert!(worst <= 0.25, "the centreline is {worst} px from the curve");

    // `curve_segment` caps the length: pieces of one pixel (this curve bends too
    // little for the flatness to cut any finer), of two pixels half as many.
    let dir = std::env::temp_dir().join(format!("streak-usd-curves-coarse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("hair.usda");
    std::fs::write(&file, stage(bezier)).expect("write");
    let pieces_of = |curve_segment: f32| {
        let options = LoadOptions {
            dicing: Dicing { resolution: Some([W, H]), curve_segment, ..Dicing::default() },
            ..LoadOptions::default()
        };
        load(&file, &options).expect("loads").report.ribbon_triangles as f32 / 2.0
    };
    let (fine, coarse) = (pieces_of(1.0), pieces_of(2.0));
    std::fs::remove_dir_all(&dir).ok();
    assert!(fine >= length_px && fine <= 1.5 * length_px + 2.0, "{fine} pieces of 1 px along {length_px} px");
    assert!((coarse - (length_px / 2.0).ceil()).abs() <= 2.0, "{coarse} pieces of 2 px along {length_px} px");

    // Straight segments through the control points miss it by pixels: the test can
    // tell.
    let linear = bezier.replace(r#""cubic""#, r#""linear""#);
    let (columns, _) = centreline(&stage(&linear), "linear");
    let worst_linear =
        (9..W - 9).filter_map(|x| columns[x as usize].map(|y| (y - column_mean(x)).abs() * PX)).fold(0.0f32, f32::max);
    assert!(worst_linear > 2.0, "{worst_linear}");
    eprintln!(
        "centreline: {worst:.3} px from the curve ({pieces} pieces for {length_px:.1} px), linear {worst_linear:.2} px"
    );
}

#[test]
fn curves_without_a_material_take_their_display_color() {
    let curve = r#"def BasisCurves "Hair" {
    uniform token type = "cubic"
    uniform token basis = "catmullRom"
    uniform token wrap = "pinned"
    int[] curveVertexCounts = [3]
    point3f[] points = [(-2, 0, 0), (0, 1, 0), (2, 0, 0)]
    float[] widths = [0.2, 0.3, 0.4] ( interpolation = "vertex" )
    color3f[] primvars:displayColor = [(1, 0, 0), (0, 1, 0), (0, 0, 1)] ( interpolation = "varying" )
}"#;
    let dir = std::env::temp_dir().join(format!("streak-usd-curves-colour-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("hair.usda");
    std::fs::write(&file, stage(curve)).expect("write");
    let loaded = load(
        &file,
        &LoadOptions { dicing: Dicing { resolution: Some([W, H]), ..Dicing::default() }, ..LoadOptions::default() },
    )
    .expect("loads");
    std::fs::remove_dir_all(&dir).ok();
    let ribbon = &loaded.scene.meshes[0];
    assert_eq!(loaded.scene.materials[ribbon.material].model, streak_scene::Model::Hair);
    let colours = &ribbon.inputs.first().expect("displayColor").values;
    // Varying: one colour per segment end of the two segments (pinned: n - 1).
    assert_eq!(colours[0], glam::Vec3::X);
    assert_eq!(colours[colours.len() - 1], glam::Vec3::Z);
    // Pinned Catmull-Rom: through the middle point, at the segment boundary.
    let p = ribbon.points.sample(0);
    let centres: Vec<glam::Vec3> = (0..p.len() / 2).map(|i| (p[2 * i] + p[2 * i + 1]) * 0.5).collect();
    let middle = centres.iter().position(|c| (*c - glam::Vec3::Y).length() < 1e-5).expect("through P1");
    assert_eq!(colours[2 * middle], glam::Vec3::Y, "green at the segments' joint");
    assert!((centres[0] - glam::Vec3::new(-2.0, 0.0, 0.0)).length() < 1e-5);
}
