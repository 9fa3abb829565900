//! `--dice-max` and subdivision surfaces through the binary.

use std::path::Path;

mod common;
use common::*;

const CUBE: &str = r#"#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 1
)
def Camera "Cam"
{
    float focalLength = 50
    float horizontalAperture = 20.955
    float verticalAperture = 15.2908
    double3 xformOp:translate = (0, 0, 10)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def DistantLight "Sun"
{
    float inputs:intensity = 1
}
def Mesh "Cube"
{
    int[] faceVertexCounts = [4, 4, 4, 4, 4, 4]
    int[] faceVertexIndices = [0, 2, 3, 1, 4, 5, 7, 6, 0, 1, 5, 4, 2, 6, 7, 3, 0, 4, 6, 2, 1, 3, 7, 5]
    point3f[] points = [(-0.5, -0.5, -0.5), (0.5, -0.5, -0.5), (-0.5, 0.5, -0.5), (0.5, 0.5, -0.5), (-0.5, -0.5, 0.5), (0.5, -0.5, 0.5), (-0.5, 0.5, 0.5), (0.5, 0.5, 0.5)]
}
"#;

fn render(dir: &TempDir, scene: &Path, dice_max: &str) -> serde_json::Value {
    let stats = dir.join(&format!("stats-{dice_max}.json"));
    let out = streak(
        &dir.0,
        [
            "render",
            scene.to_str().expect("a UTF-8 path"),
            "--res",
            "64x48",
            "--spp",
            "4",
            "--quiet",
            "--dice-max",
            dice_max,
            "--stats",
            stats.to_str().expect("a UTF-8 path"),
            "-o",
            dir.join("out.exr").to_str().expect("a UTF-8 path"),
        ],
    );
    assert_success(&out);
    let json = std::fs::read_to_string(&stats).expect("stats written");
    serde_json::from_str(&json).expect("stats are JSON")
}

#[test]
fn dice_max_caps_the_refinement_of_subdivision_surfaces() {
    let dir = TempDir::new("dice");
    let scene = dir.join("cube.usda");
    std::fs::write(&scene, CUBE).expect("write the stage");
    // The cube's front edges span 16 px at 64x48 (5 levels wanted).
    let control = render(&dir, &scene, "0");
    let refined = render(&dir, &scene, "3");
    let finest = render(&dir, &scene, "12");
    assert_eq!(control["triangles"], 12);
    assert_eq!(refined["triangles"], 6 * 64 * 2);
    assert_eq!(finest["triangles"], 6 * 1024 * 2);
    // The limit surface lies inside its cage: it covers fewer samples.
    let seen = |s: &serde_json::Value| s["visible_samples"].as_u64().expect("visible samples");
    assert!(seen(&refined) < seen(&control), "{} vs {}", seen(&refined), seen(&control));

    let out = streak(&dir.0, ["render", scene.to_str().expect("a UTF-8 path"), "--dice-max", "13"]);
    assert_one_line_error(&out, "--dice-max");
}
