//! Third-party assets from the USD Working Group (in the shared folder beside the
//! workspace, never copied into it). Skipped with a notice when the folder is absent.

use glam::{Vec3, Vec4Swizzles};
use std::path::PathBuf;
use streak_usd::{LoadOptions, Loaded, load};

fn asset(relative: &str) -> Option<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/assets/usd-wg");
    if !root.is_dir() {
        eprintln!("notice: {} is absent; skipping the usd-wg asset tests", root.display());
        return None;
    }
    Some(root.join(relative))
}

fn open(path: &std::path::Path, options: &LoadOptions) -> Loaded {
    load(path, options).unwrap_or_else(|e| panic!("{} should load: {e}", path.display()))
}

#[test]
fn spinning_pyramids_have_an_animated_camera_view() {
    let Some(file) = asset("full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda") else { return };
    let Loaded { scene, report } = open(&file, &LoadOptions::default());
    assert_eq!(scene.frame, 1.0, "startTimeCode");
    assert_eq!(report.end_time_code, 192.0);
    assert_eq!(report.meshes, 3, "three instanced pyramids through reference, payload and variants");
    assert!(report.time_samples >= 192, "{}", report.time_samples);
    let camera = scene.camera.as_ref().expect("the stage camera");
    assert_eq!(camera.path, "/World/Camera");
    assert!((camera.focal_length - 1.8).abs() < 1e-6);
    let eye = camera.world_from_camera.eval(1.0).transform_point3(Vec3::ZERO);
    assert!((eye - Vec3::new(0.0, 3.5, 0.0)).length() < 1e-5, "{eye}");

    for m in &scene.meshes {
        assert!(m.world_from_object.is_animated(), "{} spins", m.path);
        assert!(!m.triangles.is_empty());
    }
    // A quarter of the way round by frame 49 (1.875 degrees per frame about Y).
    let m = &scene.meshes[0];
    let turn = |t| m.world_from_object.eval(t).x_axis.xyz().normalize();
    let angle = turn(1.0).angle_between(turn(49.0)).to_degrees();
    assert!((angle - 90.0).abs() < 0.5, "{angle}");
    assert!(scene.validate().is_ok());
}

#[test]
fn teapot_composes_payload_variants_and_materials() {
    let Some(file) = asset("full_assets/Teapot/Teapot.usd") else { return };
    let Loaded { scene, report } = open(&file, &LoadOptions::default());
    assert_eq!(report.meshes, 1, "the Utah variant's mesh, through the payload");
    assert!(report.triangles > 2000, "{}", report.triangles);
    assert!(scene.camera.is_none());
    assert_eq!(report.materials, ["/Teapot/Materials/Ceramic"], "through a NodeGraph output");
    assert!(scene.world_bounds().is_some());
}

#[test]
fn usdz_packages_load_with_their_animation() {
    for name in ["test_assets/USDZ/AnimatedCube/AnimatedCube.usdz", "test_assets/USDZ/BoxAnimated/BoxAnimated.usdz"] {
        let Some(file) = asset(name) else { return };
        let Loaded { scene, report } = open(&file, &LoadOptions::default());
        assert!(report.meshes >= 1 && report.triangles >= 12, "{name}: {report:?}");
        assert!(report.time_samples > 1, "{name} is animated");
        assert!(scene.meshes.iter().any(|m| m.world_from_object.is_animated() || m.points.is_animated()), "{name}");
        assert!(report.end_time_code > report.start_time_code);
    }
}

#[test]
fn animated_cube_translates_over_a_hundred_frames() {
    let Some(file) = asset("test_assets/_common/animated_cube_translation.usda") else { return };
    let Loaded { scene, report } = open(&file, &LoadOptions { frame: Some(50.0), ..LoadOptions::default() });
    assert_eq!(report.time_samples, 2);
    assert_eq!(scene.frame, 50.0);
    let cube = &scene.meshes[0];
    assert_eq!(cube.path, "/World/animatedCube");
    for t in [0.0, 25.0, 50.0, 100.0] {
        let x = cube.world_from_object.eval(t).w_axis.x;
        assert!((x - t as f32).abs() < 1e-4, "x at {t} is {x}");
    }
    let camera = scene.camera.as_ref().expect("a camera");
    assert!((camera.focal_length - 218.12926).abs() < 1e-3);
    assert_eq!(camera.clipping_range, [1.0, 2_000_000.0]);
    assert_eq!((camera.shutter_open, camera.shutter_close), (0.0, 0.0), "USD's default shutter");
}

/// Files whose renders must show at least this many chromaticities that are not
/// grey.
const COLOURFUL: &[(&str, usize)] = &[
    ("Creases_SpinningPyramids.usda", 8),
    ("Pyramid/Pyramid.usd", 5),
    ("Teapot/DrawModes.usd", 4),
    ("Teapot/Teapot.usd", 1),
    ("BoxAnimated/BoxAnimated.usdz", 1),
];

/// Every USD file under the usd-wg folder, sorted.
fn every_asset() -> Option<Vec<PathBuf>> {
    let root = asset("")?;
    let mut files = Vec::new();
    let mut stack = vec![root];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.expect("a directory entry").path();
            if path.is_dir() {
                stack.push(path);
            } else if matches!(path.extension().and_then(|e| e.to_str()), Some("usd" | "usda" | "usdc" | "usdz")) {
                files.push(path);
            }
        }
    }
    files.sort();
    Some(files)
}

fn render_film(scene: &streak_scene::Scene, width: u32, height: u32) -> streak_render::Film {
    let options = streak_render::RenderOptions {
        width,
        height,
        spp: 4,
        time_slices: 1,
        threads: Some(2),
        ..streak_render::RenderOptions::default()
    };
    streak_render::render(scene, &options, &|_, _| {}).expect("renders").film
}

/// A colour's chromaticity (r, g, b over their sum); `None` for (near) black.
fn chroma(c: Vec3) -> Option<Vec3> {
    let sum = c.x + c.y + c.z;
    (sum > 0.01).then(|| c / sum)
}

/// The diffuse colours the scene's meshes are drawn with (their materials', or
/// their per-vertex ones), one per chromaticity.
fn palette(scene: &streak_scene::Scene) -> Vec<Vec3> {
    let mut colours = Vec::new();
    for m in &scene.meshes {
        match m.inputs.iter().find(|i| i.input == streak_scene::Input::Diffuse) {
            Some(i) => colours.extend(i.values.iter().copied()),
            None => colours.push(scene.materials[m.material].diffuse),
        }
        // A diffuse texture's colours, a 16 x 16 grid of its 1/16-wide averages.
        let textures = scene.textures.get(m.material).map_or(&[][..], Vec::as_slice);
        for t in textures.iter().filter(|t| t.input == streak_scene::Input::Diffuse) {
            for k in 0..256 {
                let st = glam::Vec2::new((k % 16) as f32 + 0.5, (k / 16) as f32 + 0.5) / 16.0;
                colours.push(t.value(st, 1.0 / 16.0));
            }
        }
    }
    // One entry per chromaticity (greys of any lightness are one colour here).
    let key = |c: &Vec3| chroma(*c).map(|k| (k * 100.0).round().to_array().map(|x| x as i32));
    let mut distinct: Vec<Vec3> = Vec::new();
    for c in colours {
        if !distinct.iter().any(|d| key(d) == key(&c)) {
            distinct.push(c);
        }
    }
    distinct
}

/// Every file renders a lit image in its own colours: the fully covered pixels are
/// lit (the stages have no lights: the headlight lights them), and nearly all of
/// them have the chromaticity of one of the scene's diffuse colours (Lambertian
/// shading scales a colour, it does not change its hue), with at least three of
/// them seen where the scene has three or more. A layer with nothing to draw (a
/// library of materials) must say so by having no gprims. The colourful files must
/// show as many colours that are not grey as [`COLOURFUL`] says (the pyramids'
/// displayColor, read through a UsdPrimvarReader_float3, was once grey 0.18).
#[test]
fn every_usd_wg_file_renders_lit_in_its_colours() {
    let Some(files) = every_asset() else { return };
    assert!(files.len() >= 14, "{files:?}");
    for file in &files {
        let name = file.display().to_string();
        // Subdivision surfaces and curves are diced for the image they render into.
        let at = |res: [u32; 2]| LoadOptions {
            // Two levels at most: colours and light, not the limit surface, are tested
            // here (and the whole suite stays fast).
            dicing: streak_usd::Dicing { resolution: Some(res), max_level: 2, ..streak_usd::Dicing::default() },
            ..LoadOptions::default()
        };
        let Loaded { mut scene, report } = open(file, &at([160, 120]));
        if report.meshes == 0 && report.curves == 0 {
            eprintln!("notice: {name} has no gprims to draw (a layer of {} materials)", report.materials.len());
            assert!(scene.meshes.is_empty());
            continue;
        }
        assert!(scene.headlight.is_some(), "{name}: no lights, so a headlight");
        let (mut w, mut h) = (160, 120);
        let mut film = render_film(&scene, w, h);
        let covered = |film: &streak_render::Film| film.rgba.iter().filter(|p| p[3] > 0.999).count();
        if covered(&film) < 16 {
            // A small object far away (the animated cube at its own camera): closer up.
            (w, h) = (640, 480);
            scene = open(file, &at([w, h])).scene;
            film = render_film(&scene, w, h);
        }
        let pixels: Vec<Vec3> =
            film.rgba.iter().filter(|p| p[3] > 0.999).map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        assert!(pixels.len() >= 16, "{name}: {} covered pixels at {w}x{h}", pixels.len());
        let colours = palette(&scene);
        let dark_allowed = colours.iter().any(|c| chroma(*c).is_none());
        let lit = pixels.iter().filter(|p| p.max_element() > 0.005).count();
        if !dark_allowed {
            assert!(lit * 10 >= pixels.len() * 9, "{name}: {lit} of {} covered pixels lit", pixels.len());
        }
        let mut seen = vec![false; colours.len()];
        let mut matching = 0;
        for p in &pixels {
            let nearest = match chroma(*p) {
                None => colours.iter().position(|c| chroma(*c).is_none()),
                Some(q) => colours
                    .iter()
                    .enumerate()
                    .filter_map(|(i, c)| chroma(*c).map(|k| (i, (k - q).length())))
                    .filter(|&(_, d)| d < 0.03)
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(i, _)| i),
            };
            if let Some(i) = nearest {
                seen[i] = true;
                matching += 1;
            }
        }
        let distinct = seen.iter().filter(|&&s| s).count();
        let grey = |c: &Vec3| chroma(*c).is_none_or(|k| (k - Vec3::splat(1.0 / 3.0)).length() < 0.02);
        let colourful = seen.iter().zip(&colours).filter(|(s, c)| **s && !grey(c)).count();
        if let Some((_, n)) = COLOURFUL.iter().find(|(f, _)| name.ends_with(f)) {
            assert!(colourful >= *n, "{name}: {colourful} colours that are not grey seen, expected {n}");
        }
        eprintln!(
            "{name}: {} covered pixels at {w}x{h}, {lit} lit, {matching} in the scene's colours, {distinct} of its {} chromaticities seen",
            pixels.len(),
            colours.len()
        );
        assert!(
            matching * 10 >= pixels.len() * 8,
            "{name}: only {matching} of {} pixels in the scene's colours",
            pixels.len()
        );
        // One colour at least; three of a scene of many (one object may hide another).
        let needed = if colours.len() >= 3 { 3 } else { 1 };
        assert!(distinct >= needed, "{name}: {distinct} of {} colours seen", colours.len());
    }
}

/// The same scene as text and as a crate file renders identically, bit for bit.
#[test]
fn usda_and_usdc_of_one_scene_render_identically() {
    let Some(file) = asset("full_assets/Teapot/geo/UtahTeapot.usd") else { return };
    let dir = std::env::temp_dir().join(format!("streak-usd-encodings-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let stage = openusd::usd::Stage::open(file.to_str().expect("UTF-8 path")).expect("opens");
    let crate_file = dir.join("teapot.usdc");
    stage.root_layer().export(crate_file.to_str().expect("UTF-8 path")).expect("openusd writes usdc");
    assert_eq!(&std::fs::read(&crate_file).expect("written")[..8], b"PXR-USDC");
    let options = LoadOptions {
        dicing: streak_usd::Dicing { max_level: 2, ..streak_usd::Dicing::default() },
        ..LoadOptions::default()
    };
    let text = open(&file, &options);
    let binary = open(&crate_file, &options);
    std::fs::remove_dir_all(&dir).ok();
    assert_eq!(text.report.triangles, binary.report.triangles);
    let (a, b) = (render_film(&text.scene, 96, 72), render_film(&binary.scene, 96, 72));
    let bits = |f: &streak_render::Film| f.rgba.iter().flat_map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
    assert!(a.rgba.iter().filter(|p| p[3] > 0.5).count() > 500, "the teapot is in view");
    assert!(bits(&a) == bits(&b), "the two encodings render differently");
}
