//! `streak render` of a stage without lights: lit by a headlight with one warning
//! line, dark with `--no-default-light`; a stage whose lights are all off stays dark.

use std::path::Path;

mod common;
use common::*;

const QUAD: &str = r#"
def Camera "Cam" {
    double3 xformOp:translate = (0, 0, 5)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Mesh "Quad" {
    point3f[] points = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
    int[] faceVertexCounts = [4]
    int[] faceVertexIndices = [0, 1, 2, 3]
    color3f[] primvars:displayColor = [(0.2, 0.6, 0.9)]
}
"#;

/// The red, green and blue sums of the rendered PNG (8-bit sRGB).
fn render(dir: &TempDir, scene: &str, extra: &[&str]) -> (u64, String) {
    let file = dir.join("scene.usda");
    std::fs::write(&file, format!("#usda 1.0\n{scene}")).expect("write");
    let png = dir.join("out.png");
    let mut args = vec!["render".to_owned(), file.display().to_string()];
    args.extend(["-o", "out.exr", "--png", "out.png", "--res", "32x24", "--spp", "4"].map(str::to_owned));
    args.extend(extra.iter().map(|s| (*s).to_owned()));
    let out = streak(&dir.0, &args);
    assert_success(&out);
    let image = image::open(Path::new(&png)).expect("a PNG").to_rgb8();
    (image.pixels().map(|p| u64::from(p[0]) + u64::from(p[1]) + u64::from(p[2])).sum(), text(&out.stderr))
}

#[test]
fn a_stage_without_lights_gets_a_headlight_and_one_warning() {
    let dir = TempDir::new("default-light");
    let (lit, stderr) = render(&dir, QUAD, &["--quiet"]);
    assert!(lit > 0);
    assert!(stderr.is_empty(), "--quiet: {stderr}");
    let (again, stderr) = render(&dir, QUAD, &[]);
    assert_eq!(again, lit);
    let warnings: Vec<&str> = stderr.lines().filter(|l| l.contains("warning")).collect();
    assert_eq!(warnings.len(), 1, "{stderr}");
    assert!(warnings[0].contains("scene.usda") && warnings[0].contains("headlight"), "{stderr}");
    let (dark, stderr) = render(&dir, QUAD, &["--no-default-light"]);
    assert_eq!(dark, 0);
    assert!(!stderr.contains("headlight"), "{stderr}");
}

#[test]
fn a_stage_whose_lights_are_all_off_stays_dark() {
    let dir = TempDir::new("lights-off");
    let off = format!("def DistantLight \"Sun\" {{ float inputs:intensity = 0 }}\n{QUAD}");
    let (dark, stderr) = render(&dir, &off, &[]);
    assert_eq!(dark, 0);
    assert!(!stderr.contains("headlight"), "{stderr}");
    let on = format!("def DistantLight \"Sun\" {{ float inputs:intensity = 2 }}\n{QUAD}");
    assert!(render(&dir, &on, &["--quiet"]).0 > 0);
}
