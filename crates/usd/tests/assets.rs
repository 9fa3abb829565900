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
