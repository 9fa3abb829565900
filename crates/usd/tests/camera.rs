//! The camera as UsdGeomCamera and UsdRenderSettings describe it, and SphereLight's
//! `treatAsPoint` / `inputs:normalize`, read from small stages written to a temporary
//! directory.

use glam::Vec3;
use std::path::{Path, PathBuf};
use streak_scene::{Camera, ConformPolicy, Light, ProjectionMode, Scene};
use streak_usd::{LoadOptions, Loaded, UsdError, load};

mod common;

/// A fresh directory under the system's temporary directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("streak-usd-camera-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("create the temporary directory");
        Self(dir)
    }

    /// Writes `body` (prims) into `name` under a stage header and returns its path.
    fn stage(&self, name: &str, metadata: &str, body: &str) -> PathBuf {
        let path = self.0.join(name);
        let text = format!("#usda 1.0\n(\n    startTimeCode = 1\n    endTimeCode = 1\n{metadata})\n\n{body}\n");
        std::fs::write(&path, text).expect("write the stage");
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn open(path: &Path) -> Loaded {
    load(path, &LoadOptions::default()).unwrap_or_else(|e| panic!("{} should load: {e}", path.display()))
}

fn camera(scene: &Scene) -> &Camera {
    scene.camera.as_ref().expect("a camera")
}

const TRIANGLE: &str = r#"
def Mesh "Triangle"
{
    int[] faceVertexCounts = [3]
    int[] faceVertexIndices = [0, 1, 2]
    point3f[] points = [(-1, -1, 0), (1, -1, 0), (0, 1, 0)]
    uniform token subdivisionScheme = "none"
}
"#;

#[test]
fn offsets_projection_and_render_settings_are_read() {
    let dir = TempDir::new("full");
    let body = format!(
        r#"{TRIANGLE}
def Camera "Cam"
{{
    float2 clippingRange = (0.5, 50)
    float focalLength = 40
    float horizontalAperture = 36
    float verticalAperture = 24
    float horizontalApertureOffset = 1.5
    float verticalApertureOffset = -2.25
    token projection = "orthographic"
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}

def RenderSettings "Settings"
{{
    rel camera = </Cam>
    uniform int2 resolution = (300, 100)
    uniform token aspectRatioConformPolicy = "cropAperture"
    uniform float pixelAspectRatio = 1.25
}}
"#
    );
    let Loaded { scene, report } = open(&dir.stage("full.usda", "", &body));
    assert!(report.warnings.iter().all(|w| w.contains("headlight")), "only the default light: {:?}", report.warnings);
    let c = camera(&scene);
    assert_eq!(c.path, "/Cam");
    assert_eq!((c.focal_length, c.horizontal_aperture, c.vertical_aperture), (40.0, 36.0, 24.0));
    assert_eq!((c.horizontal_aperture_offset, c.vertical_aperture_offset), (1.5, -2.25));
    assert_eq!(c.projection, ProjectionMode::Orthographic);
    assert_eq!(c.clipping_range, [0.5, 50.0]);
    assert_eq!(scene.resolution, Some([300, 100]));
    assert_eq!(scene.aspect_ratio_conform_policy, ConformPolicy::CropAperture);
    assert_eq!(scene.pixel_aspect_ratio, 1.25);
    let lens = c.lens();
    assert_eq!(
        (lens.horizontal_offset, lens.vertical_offset, lens.projection),
        (1.5, -2.25, ProjectionMode::Orthographic)
    );
}

#[test]
fn unauthored_attributes_take_the_schema_fallbacks() {
    let dir = TempDir::new("fallbacks");
    let body = format!("{TRIANGLE}\ndef Camera \"Cam\"\n{{\n}}\n\ndef RenderSettings \"Settings\"\n{{\n}}\n");
    let Loaded { scene, .. } = open(&dir.stage("fallbacks.usda", "", &body));
    let c = camera(&scene);
    let fallback = Camera::default();
    assert_eq!((c.focal_length, c.horizontal_aperture, c.vertical_aperture), (50.0, 20.955, 15.2908));
    assert_eq!((c.horizontal_aperture_offset, c.vertical_aperture_offset), (0.0, 0.0));
    assert_eq!((c.projection, c.clipping_range), (ProjectionMode::Perspective, [1.0, 1.0e6]));
    assert_eq!((c.shutter_open, c.shutter_close), (fallback.shutter_open, fallback.shutter_close));
    assert_eq!(scene.aspect_ratio_conform_policy, ConformPolicy::ExpandAperture);
    assert_eq!(scene.pixel_aspect_ratio, 1.0);
}

#[test]
fn every_conform_policy_token_is_read_and_others_are_errors() {
    let dir = TempDir::new("policies");
    for (policy, token) in ConformPolicy::TOKENS {
        let body = format!(
            "{TRIANGLE}\ndef RenderSettings \"Settings\"\n{{\n    uniform token aspectRatioConformPolicy = \"{token}\"\n}}\n"
        );
        let Loaded { scene, .. } = open(&dir.stage(&format!("{token}.usda"), "", &body));
        assert_eq!(scene.aspect_ratio_conform_policy, policy, "{token}");
    }
    let body = format!(
        "{TRIANGLE}\ndef RenderSettings \"Settings\"\n{{\n    uniform token aspectRatioConformPolicy = \"fit\"\n}}\n"
    );
    let e = load(&dir.stage("fit.usda", "", &body), &LoadOptions::default()).expect_err("not a policy");
    assert!(matches!(e, UsdError::Invalid { .. }), "{e:?}");
    let message = e.to_string();
    assert!(
        message.contains("fit.usda: /Settings: aspectRatioConformPolicy: expected one of expandAperture"),
        "{message}"
    );

    let body = format!("{TRIANGLE}\ndef RenderSettings \"Settings\"\n{{\n    uniform float pixelAspectRatio = 0\n}}\n");
    let e = load(&dir.stage("par.usda", "", &body), &LoadOptions::default()).expect_err("no pixel aspect");
    assert!(e.to_string().contains("par.usda: /Settings: pixelAspectRatio: 0 is not a pixel aspect ratio"), "{e}");

    let body = format!("{TRIANGLE}\ndef Camera \"Cam\"\n{{\n    token projection = \"fisheye\"\n}}\n");
    let e = load(&dir.stage("fisheye.usda", "", &body), &LoadOptions::default()).expect_err("not a projection");
    assert!(e.to_string().contains("fisheye.usda: /Cam: projection: expected perspective or orthographic"), "{e}");
}

#[test]
fn degenerate_camera_transforms_are_errors_naming_the_camera() {
    let dir = TempDir::new("degenerate");
    let cases = [
        // A zero scale on the camera itself.
        ("zero.usda", "def Camera \"Cam\"\n{\n    float3 xformOp:scale = (1, 0, 1)\n    uniform token[] xformOpOrder = [\"xformOp:scale\"]\n}\n".to_owned()),
        // On an ancestor, passing through zero during the shutter only: x scale 1 at
        // time 0.9 to -1 at 1.3 is 0.5 at the frame (1) and 0 at 1.1, inside the
        // shutter 0.75 .. 1.25.
        ("crossing.usda", crossing("double shutter:open = -0.25\n        double shutter:close = 0.25")),
    ];
    for (name, prims) in cases {
        let path = dir.stage(name, "", &format!("{TRIANGLE}\n{prims}"));
        let e = load(&path, &LoadOptions::default()).expect_err("a degenerate camera");
        let message = e.to_string();
        assert!(matches!(e, UsdError::Invalid { .. }), "{e:?}");
        assert!(message.contains(name) && message.contains("/Cam: xformOpOrder:"), "{message}");
        assert!(message.contains("singular") || message.contains("collapses between times"), "{message}");
        assert_eq!(message.lines().count(), 1);
    }
    // Without a shutter (the fallback 0, 0), or with motion blur disabled, only the
    // frame is used, and the rig is fine there.
    let path = dir.stage("still.usda", "", &format!("{TRIANGLE}\n{}", crossing("")));
    assert_eq!(camera(&open(&path).scene).path, "/Rig/Cam");
    let settings = "def RenderSettings \"Settings\"\n{\n    uniform bool disableMotionBlur = 1\n}\n";
    let blurless = crossing("double shutter:open = -0.25\n        double shutter:close = 0.25");
    let path = dir.stage("blurless.usda", "", &format!("{TRIANGLE}\n{blurless}\n{settings}"));
    assert_eq!(camera(&open(&path).scene).path, "/Rig/Cam");
}

/// A camera under a rig whose x scale goes from 1 at time 0.9 to -1 at 1.3.
fn crossing(camera_attributes: &str) -> String {
    format!(
        "def Xform \"Rig\"\n{{\n    float3 xformOp:scale.timeSamples = {{\n        0.9: (1, 1, 1),\n        1.3: (-1, 1, 1),\n    }}\n    uniform token[] xformOpOrder = [\"xformOp:scale\"]\n\n    def Camera \"Cam\"\n    {{\n        {camera_attributes}\n    }}\n}}\n"
    )
}

#[test]
fn sphere_lights_read_treat_as_point_and_normalize() {
    let dir = TempDir::new("lights");
    let body = format!(
        r#"{TRIANGLE}
def SphereLight "Point"
{{
    float inputs:radius = 0.2
    bool treatAsPoint = 1
    double3 xformOp:translate = (0, 2, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}}

def SphereLight "Normalized"
{{
    float inputs:radius = 0
    bool inputs:normalize = 1
    float inputs:intensity = 8
}}

def SphereLight "Dark"
{{
    float inputs:radius = 0
}}
"#
    );
    let Loaded { scene, report } = open(&dir.stage("lights.usda", "", &body));
    assert_eq!(report.lights, ["/Point", "/Normalized", "/Dark"]);
    let Light::Sphere { radius, point, normalize, .. } = scene.lights[0] else { panic!("{:?}", scene.lights) };
    assert_eq!((radius, point, normalize), (0.2, true, false));
    let Light::Sphere { radius, point, normalize, .. } = scene.lights[1] else { panic!("{:?}", scene.lights) };
    assert_eq!((radius, point, normalize), (0.0, false, true));
    // Normalized, radius 0: a point of intensity 8 / 4 = 2, so 2 / 2^2 at distance 2.
    let e = scene.lights[1].incident(Vec3::new(0.0, 0.0, 2.0)).expect("outside").irradiance;
    assert!((e.x - 0.5).abs() < 1e-6, "{e}");
    // Unnormalized radius 0 emits nothing, and the reader says so.
    let e = scene.lights[2].incident(Vec3::new(0.0, 0.0, 2.0)).expect("outside").irradiance;
    assert_eq!(e, Vec3::ZERO);
    assert!(report.warnings.iter().any(|w| w.starts_with("/Dark: a SphereLight of radius 0")), "{:?}", report.warnings);
    assert_eq!(report.warnings.len(), 1, "{:?}", report.warnings);

    let body = format!("{TRIANGLE}\ndef SphereLight \"Bad\"\n{{\n    float inputs:radius = -1\n}}\n");
    let e = load(&dir.stage("negative.usda", "", &body), &LoadOptions::default()).expect_err("negative radius");
    assert!(e.to_string().contains("negative.usda: /Bad: inputs:radius: -1 is not a finite radius >= 0"), "{e}");
}

#[test]
fn every_usdlux_light_is_read_and_animated_ones_move() {
    let dir = TempDir::new("every-light");
    let path = dir.stage(
        "lights.usda",
        "",
        r#"def RectLight "Rect" { float inputs:width = 2
    float inputs:height = 0.5
    bool inputs:normalize = 1
    double3 xformOp:translate = (0, 4, 0)
    uniform token[] xformOpOrder = ["xformOp:translate"] }
def DiskLight "Disk" { float inputs:radius = 0.25 }
def CylinderLight "Tube" { float inputs:length = 3
    float inputs:radius = 0.1 }
def DomeLight "Sky" { color3f inputs:color = (0.2, 0.3, 0.4)
    float inputs:intensity = 2 }
def DistantLight "Sun" { float inputs:angle = 4
    bool inputs:enableColorTemperature = 1
    float inputs:colorTemperature = 3000 }
def SphereLight "Moving" {
    float inputs:radius = 0.5
    double3 xformOp:translate.timeSamples = { 0: (-1, 0, 0), 2: (1, 0, 0) }
    uniform token[] xformOpOrder = ["xformOp:translate"] }"#,
    );
    let Loaded { scene, report } = open(&path);
    assert_eq!(report.lights, ["/Rect", "/Disk", "/Tube", "/Sky", "/Sun", "/Moving"], "{:?}", report.warnings);
    let Light::Rect { center, u, v, normalize, .. } = scene.lights[0] else { panic!("{:?}", scene.lights[0]) };
    assert!(center == Vec3::new(0.0, 4.0, 0.0) && u == Vec3::X && v == Vec3::Y * 0.25 && normalize);
    let Light::Disk { u, .. } = scene.lights[1] else { panic!("{:?}", scene.lights[1]) };
    assert_eq!(u, Vec3::X * 0.25);
    let Light::Cylinder { axis, u, .. } = scene.lights[2] else { panic!("{:?}", scene.lights[2]) };
    assert!(axis == Vec3::X * 1.5 && u == Vec3::Y * 0.1);
    let Light::Dome { radiance, .. } = scene.lights[3] else { panic!("{:?}", scene.lights[3]) };
    assert!((radiance - Vec3::new(0.4, 0.6, 0.8)).abs().max_element() < 1e-6);
    let Light::Distant { radiance, half_angle, .. } = scene.lights[4] else { panic!("{:?}", scene.lights[4]) };
    assert!((half_angle - 2f32.to_radians()).abs() < 1e-6);
    assert!(radiance.x > radiance.y && radiance.y > radiance.z, "3000 K is warm: {radiance}");
    // Only the animated light moves; at the frame it is where its samples put it.
    assert_eq!(scene.light_motion.len(), 1);
    let (index, local, world) = &scene.light_motion[0];
    assert_eq!(*index, 5);
    assert_eq!(local.transformed(world.eval(1.0)), scene.lights[5]);
    let Light::Sphere { position, .. } = local.transformed(world.eval(1.5)) else { panic!() };
    assert!((position - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-5, "{position}");
}

#[test]
fn a_dome_lights_latlong_texture_is_read_with_its_pole_up() {
    let dir = TempDir::new("dome");
    // 16 x 8, OpenEXR's lat-long: the top half (the sky, +Y) white, the ground black.
    let (w, h) = (16u32, 8u32);
    let pixels: Vec<u8> = (0..w * h).flat_map(|i| if i / w < h / 2 { [255u8; 3] } else { [0u8; 3] }).collect();
    image::save_buffer(dir.0.join("sky.png"), &pixels, w, h, image::ColorType::Rgb8).expect("write the map");
    let path = dir.stage(
        "dome.usda",
        "",
        r#"def DomeLight "Sky" { asset inputs:texture:file = @sky.png@
    float inputs:intensity = 2 }
def DomeLight "Lost" { asset inputs:texture:file = @nothere.exr@ }"#,
    );
    let Loaded { scene, report } = open(&path);
    let Light::Dome { radiance, map: Some(map), .. } = &scene.lights[0] else { panic!("{:?}", scene.lights[0]) };
    assert_eq!(*radiance, Vec3::splat(2.0));
    assert_eq!(map.eval(Vec3::Y), Vec3::ONE);
    assert_eq!(map.eval(Vec3::NEG_Y), Vec3::ZERO);
    // A missing map: one warning naming it, and the constant colour.
    assert!(matches!(&scene.lights[1], Light::Dome { map: None, .. }));
    assert!(report.warnings.iter().any(|w| w.contains("/Lost") && w.contains("nothere.exr")), "{:?}", report.warnings);
}

#[test]
fn a_rect_lights_texture_is_read_upright_as_seen_from_its_lit_side() {
    let dir = TempDir::new("rect-texture");
    // 2 x 2: red top left, green top right, blue bottom left, white bottom right.
    let pixels: Vec<u8> = [[255u8, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]].concat();
    image::save_buffer(dir.0.join("panel.png"), &pixels, 2, 2, image::ColorType::Rgb8).expect("write the texture");
    let path = dir.stage(
        "rect.usda",
        "",
        r#"def RectLight "Panel" { asset inputs:texture:file = @panel.png@
    float inputs:intensity = 3 }
def RectLight "Lost" { asset inputs:texture:file = @nothere.png@ }"#,
    );
    let Loaded { scene, report } = open(&path);
    assert!(report.warnings.iter().all(|w| !w.contains("/Panel")), "{:?}", report.warnings);
    let Light::Rect { radiance, map: Some(map), .. } = &scene.lights[0] else { panic!("{:?}", scene.lights[0]) };
    assert_eq!(*radiance, Vec3::splat(3.0));
    // UsdLuxRectLight: the file's min coordinates at (+X, +Y), max at (-X, -Y).
    assert_eq!(map.eval(0.5, 0.5), Vec3::X, "top left at +X +Y");
    assert_eq!(map.eval(-0.5, 0.5), Vec3::Y, "top right at -X +Y");
    assert_eq!(map.eval(0.5, -0.5), Vec3::Z, "bottom left at +X -Y");
    assert_eq!(map.eval(-0.5, -0.5), Vec3::ONE, "bottom right at -X -Y");
    assert_eq!(map.mean(), Vec3::splat(0.5));
    // A missing texture: one warning naming it, and the constant colour.
    assert!(matches!(&scene.lights[1], Light::Rect { map: None, .. }));
    assert!(report.warnings.iter().any(|w| w.contains("/Lost") && w.contains("nothere.png")), "{:?}", report.warnings);
}

#[test]
fn unauthored_light_inputs_take_the_schema_fallbacks_and_shadow_enable_is_read() {
    let dir = TempDir::new("light-fallbacks");
    let path = dir.stage(
        "fallbacks.usda",
        "",
        r#"def DistantLight "Sun" {}
def SphereLight "Bulb" {}
def SphereLight "NoShadow" { bool inputs:shadow:enable = 0 }"#,
    );
    let Loaded { scene, .. } = open(&path);
    // UsdLuxDistantLight: intensity 50000, angle 0.53 degrees; UsdLuxLightAPI: colour
    // white, exposure 0; UsdLuxShadowAPI: shadows on.
    let Light::Distant { radiance, half_angle, shadows, direction } = scene.lights[0] else {
        panic!("{:?}", scene.lights[0])
    };
    assert_eq!(radiance, Vec3::splat(50_000.0));
    assert!((half_angle - 0.265f32.to_radians()).abs() < 1e-6, "{half_angle}");
    assert!(shadows);
    assert_eq!(direction, Vec3::NEG_Z);
    // Every other light's intensity falls back to 1, a sphere's radius to 0.5.
    let Light::Sphere { radiance, radius, shadows, .. } = scene.lights[1] else { panic!("{:?}", scene.lights[1]) };
    assert_eq!((radiance, radius, shadows), (Vec3::ONE, 0.5, true));
    let Light::Sphere { shadows, .. } = scene.lights[2] else { panic!("{:?}", scene.lights[2]) };
    assert!(!shadows, "inputs:shadow:enable = 0");
}

#[test]
fn a_dome_map_inside_a_usdz_package_is_read_from_it() {
    let dir = TempDir::new("dome-usdz");
    let (w, h) = (16u32, 8u32);
    let pixels: Vec<u8> = (0..w * h).flat_map(|i| if i / w < h / 2 { [255u8; 3] } else { [0u8; 3] }).collect();
    let mut png = Vec::new();
    image::write_buffer_with_format(
        &mut std::io::Cursor::new(&mut png),
        &pixels,
        w,
        h,
        image::ColorType::Rgb8,
        image::ImageFormat::Png,
    )
    .expect("encode the map");
    let stage = "#usda 1.0\ndef DomeLight \"Sky\" { asset inputs:texture:file = @maps/sky.png@ }\n";
    let package = dir.0.join("sky.usdz");
    common::write_package(&package, &[("sky.usda", stage.as_bytes()), ("maps/sky.png", &png)]);
    let Loaded { scene, report } = open(&package);
    assert!(report.warnings.iter().all(|w| !w.contains("sky.png")), "{:?}", report.warnings);
    let Light::Dome { map: Some(map), .. } = &scene.lights[0] else { panic!("{:?}", scene.lights[0]) };
    assert_eq!(map.eval(Vec3::Y), Vec3::ONE);
    assert_eq!(map.eval(Vec3::NEG_Y), Vec3::ZERO);
}
