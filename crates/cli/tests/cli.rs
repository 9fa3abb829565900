//! End-to-end tests of the `streak` binary: the command line and `--stats` JSON of
//! `docs/design.md` are a contract, and every failure is a one-line error naming the
//! file, never a panic.
//!
//! Each test runs the built binary in its own temporary directory, at small
//! resolutions and sample counts so that the whole file takes a few seconds.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Output;

mod common;
use common::*;

/// Every channel of an EXR's first layer, as f32, row by row from the top.
struct Exr {
    width: usize,
    height: usize,
    channels: BTreeMap<String, Vec<f32>>,
}

impl Exr {
    fn read(path: &Path) -> Self {
        let image = exr::prelude::read_all_flat_layers_from_file(path)
            .unwrap_or_else(|e| panic!("{} is not a readable EXR: {e}", path.display()));
        let layer = image.layer_data.first().expect("one layer");
        let channels = layer
            .channel_data
            .list
            .iter()
            .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect::<Vec<_>>()))
            .collect();
        Self { width: layer.size.width(), height: layer.size.height(), channels }
    }

    fn channel(&self, name: &str) -> &[f32] {
        self.channels.get(name).unwrap_or_else(|| panic!("no channel {name}"))
    }

    fn rgb(&self, x: usize, y: usize) -> [f32; 3] {
        let i = y * self.width + x;
        [self.channel("R")[i], self.channel("G")[i], self.channel("B")[i]]
    }

    fn is_black(&self, x: usize, y: usize) -> bool {
        self.rgb(x, y) == [0.0; 3]
    }

    fn lit_pixels(&self) -> usize {
        self.channel("R").iter().filter(|&&r| r > 0.01).count()
    }

    fn corners_black(&self) -> bool {
        let (w, h) = (self.width - 1, self.height - 1);
        [(0, 0), (w, 0), (0, h), (w, h)].into_iter().all(|(x, y)| self.is_black(x, y))
    }

    /// The bits of the named channels, for exact comparison.
    fn bits(&self, names: &[&str]) -> Vec<Vec<u32>> {
        names.iter().map(|n| self.channel(n).iter().map(|v| v.to_bits()).collect()).collect()
    }
}

fn stats(path: &Path) -> serde_json::Value {
    let json = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&json).unwrap_or_else(|e| panic!("{}: not JSON: {e}", path.display()))
}

fn uint(stats: &serde_json::Value, key: &str) -> u64 {
    stats[key].as_u64().unwrap_or_else(|| panic!("stats.{key} is not an unsigned integer: {}", stats[key]))
}

fn os(path: &Path) -> &std::ffi::OsStr {
    path.as_os_str()
}

/// Renders `scene` (the built-in one when `None`) into `dir/out`, quietly.
fn render(dir: &TempDir, scene: Option<&Path>, out: &str, args: &[&str]) -> Output {
    let mut all: Vec<std::ffi::OsString> = vec!["render".into()];
    all.extend(scene.map(|s| s.as_os_str().to_owned()));
    all.extend(["--quiet", "-o", out].map(Into::into));
    all.extend(args.iter().map(Into::into));
    streak(&dir.0, all)
}

#[test]
fn render_without_a_scene_writes_the_builtin_fur_ball() {
    let dir = TempDir::new("default");
    let out = streak(&dir.0, ["render", "--res", "160x120", "--spp", "4", "--quiet", "--png", "p.png"]);
    assert_success(&out);
    assert!(out.stdout.is_empty() && out.stderr.is_empty(), "--quiet printed: {}", describe(&out));

    let image = Exr::read(&dir.join("streak.exr"));
    assert_eq!((image.width, image.height), (160, 120));
    let names: Vec<&str> = image.channels.keys().map(String::as_str).collect();
    for channel in ["R", "G", "B", "A", "Z", "cost.sampleTests", "cost.shaderEvals"] {
        assert!(names.contains(&channel), "no {channel} channel in {names:?}");
    }
    let lit = image.lit_pixels();
    assert!(lit > 160 * 120 / 20 && lit < 160 * 120, "{lit} lit pixels");
    assert!(image.is_black(0, 0), "top-left corner is {:?}", image.rgb(0, 0));
    assert!(image.channel("R").iter().all(|r| r.is_finite() && *r >= 0.0));
    // Coverage and cost agree: no samples tested in an empty pixel means no coverage.
    assert!(image.channel("cost.sampleTests").iter().any(|&c| c > 0.0));
    assert!(image.channel("A").iter().all(|a| (0.0..=1.0 + 1e-6).contains(a)));

    let png = image::open(dir.join("p.png")).expect("a readable PNG");
    assert_eq!((png.width(), png.height()), (160, 120));
}

/// `fixtures/triangle.usda`: the triangle (-1,-1,0) (1,-1,0) (0,1,0) seen from
/// (0,0,5) down -Z by a 35 mm lens with a 20.955 mm square aperture, static, lit by a
/// DistantLight. Its pixel-space corners at `size` x `size`.
fn triangle_in_pixels(size: f64) -> [[f64; 2]; 3] {
    let scale = 35.0 / (5.0 * 20.955 / 2.0);
    let px = |x: f64, y: f64| [(x * scale + 1.0) / 2.0 * size, (1.0 - y * scale) / 2.0 * size];
    [px(-1.0, -1.0), px(1.0, -1.0), px(0.0, 1.0)]
}

/// Signed distance of `p` from the triangle's boundary in pixels, positive inside.
fn inside_distance(tri: &[[f64; 2]; 3], p: [f64; 2]) -> f64 {
    let mut d = f64::INFINITY;
    for k in 0..3 {
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        // The corners are clockwise on screen (y down), so inside is to the left.
        let cross = ex * (p[1] - a[1]) - ey * (p[0] - a[0]);
        d = d.min(-cross / ex.hypot(ey));
    }
    d
}

#[test]
fn both_shading_modes_render_the_triangle_where_it_projects() {
    let dir = TempDir::new("modes");
    let scene = fixture("triangle.usda");
    for mode in ["regular", "undersampled"] {
        let out = render(&dir, Some(&scene), &format!("{mode}.exr"), &["--shading", mode, "--spp", "4"]);
        assert_success(&out);
    }
    let tri = triangle_in_pixels(64.0);
    for mode in ["regular", "undersampled"] {
        let image = Exr::read(&dir.join(&format!("{mode}.exr")));
        // The RenderSettings resolution.
        assert_eq!((image.width, image.height), (64, 64));
        assert!(image.corners_black(), "{mode}: a corner is lit");
        let (mut inside, mut outside) = (0, 0);
        for y in 0..64 {
            for x in 0..64 {
                let d = inside_distance(&tri, [x as f64 + 0.5, y as f64 + 0.5]);
                if d > 1.0 {
                    inside += 1;
                    assert!(
                        image.rgb(x, y)[0] > 0.01,
                        "{mode}: ({x}, {y}) inside the triangle is {:?}",
                        image.rgb(x, y)
                    );
                } else if d < -1.0 {
                    outside += 1;
                    assert!(image.is_black(x, y), "{mode}: ({x}, {y}) outside the triangle is {:?}", image.rgb(x, y));
                }
            }
        }
        assert!(inside > 700 && outside > 2800, "{inside} pixels inside, {outside} outside");
        // Area 2 of a 2.99 x 2.99 view: 22 % of 4096 pixels.
        let lit = image.lit_pixels();
        assert!((800..=1030).contains(&lit), "{mode}: {lit} lit pixels");
    }

    let out = streak(&dir.0, ["compare", "regular.exr", "undersampled.exr", "--json"]);
    assert_success(&out);
    let diff: serde_json::Value = serde_json::from_slice(&out.stdout).expect("compare --json prints JSON");
    let psnr = diff["psnr_db"].as_f64().expect("the modes differ, so psnr_db is a number");
    assert!(psnr > 30.0, "regular vs undersampled: {psnr} dB");
    for key in ["mse", "mean_abs_error", "max_abs_error"] {
        assert!(diff[key].as_f64().is_some_and(|v| v >= 0.0), "{key}: {}", diff[key]);
    }
}

/// A static quad much larger than the view of a camera 5 units away: every sample of
/// every pixel sees it, so the visible-sample count is known exactly.
const WALL: &str = r#"#usda 1.0
(
    defaultPrim = "World"
    upAxis = "Y"
    metersPerUnit = 1
)

def Xform "World"
{
    def Mesh "Wall"
    {
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-20, -20, 0), (20, -20, 0), (20, 20, 0), (-20, 20, 0)]
        uniform token subdivisionScheme = "none"
    }

    def Camera "Camera"
    {
        float focalLength = 35
        float horizontalAperture = 20.955
        float verticalAperture = 20.955
        float2 clippingRange = (0.1, 100)
        double3 xformOp:translate = (0, 0, 5)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }

    def DistantLight "Sun"
    {
        float inputs:intensity = 1
    }
}
"#;

/// The triangle count `streak info SCENE` prints ("triangles   N rendered ...").
fn info_triangles(dir: &Path, scene: &Path) -> u64 {
    let out = streak(dir, [os(Path::new("info")), os(scene)]);
    assert_success(&out);
    let stdout = text(&out.stdout);
    stdout
        .lines()
        .find_map(|l| l.strip_prefix("triangles"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no triangle count in:\n{stdout}"))
}

/// The sum of an EXR channel, as an integer count.
fn channel_sum(image: &Exr, name: &str) -> u64 {
    image.channel(name).iter().map(|&v| f64::from(v)).sum::<f64>().round() as u64
}

/// The stats contract, each value checked against a count made without the renderer:
/// the flags given, `streak info`, the geometry of the scene, and the EXR's layers.
#[test]
fn stats_match_independent_counts() {
    let dir = TempDir::new("stats");
    let wall = dir.join("wall.usda");
    std::fs::write(&wall, WALL).expect("write the wall scene");
    assert_eq!(info_triangles(&dir.0, &wall), 2, "the wall is one quad");

    // Every pixel covered: each of the w x h x spp samples sees the wall.
    let (w, h, spp, slices, bucket) = (48u64, 40u64, 4u64, 3u64, 16u64);
    for mode in ["regular", "undersampled"] {
        let json = format!("{mode}.json");
        let exr = format!("{mode}.exr");
        let args = [
            "--res",
            "48x40",
            "--spp",
            "4",
            "--time-slices",
            "3",
            "--bucket",
            "16",
            "--shading",
            mode,
            // The original's fixed level, whose node count is known (auto: see
            // crates/render/tests/shading_rate.rs).
            "--level",
            "2",
            "--stats",
            &json,
        ];
        assert_success(&render(&dir, Some(&wall), &exr, &args));
        let s = stats(&dir.join(&json));
        let resolution = s["resolution"].as_array().expect("resolution is an array");
        assert_eq!(resolution.iter().map(serde_json::Value::as_u64).collect::<Vec<_>>(), [Some(w), Some(h)]);
        assert_eq!(uint(&s, "spp"), spp);
        assert_eq!(uint(&s, "time_slices"), slices);
        let buckets = w.div_ceil(bucket) * h.div_ceil(bucket);
        assert_eq!(uint(&s, "buckets"), buckets);
        assert_eq!(uint(&s, "triangles"), 2);
        let visible = uint(&s, "visible_samples");
        assert_eq!(visible, w * h * spp, "{mode}: every sample sees the wall");
        assert!(uint(&s, "sample_tests") >= visible, "{mode}: a visible sample was tested");
        // A bucket with visible samples built at least one instance; none is built
        // more than once per triangle, slice and bucket.
        let instances = uint(&s, "triangle_instances");
        assert!((buckets..=2 * slices * buckets).contains(&instances), "{mode}: {instances} instances");
        // The wall does not move: one instance per (triangle, bucket) it is binned
        // to, whatever the slices, and nothing culled.
        assert_eq!(instances, uint(&s, "bucket_triangles"), "{mode}: a still triangle is one instance per bucket");
        assert_eq!((uint(&s, "culled_instances"), uint(&s, "hidden_instances")), (0, 0), "{mode}");

        let image = Exr::read(&dir.join(&exr));
        assert_eq!((image.width as u64, image.height as u64), (w, h));
        assert!(image.channel("A").iter().all(|&a| (a - 1.0).abs() < 1e-6), "{mode}: a pixel is not covered");
        // The cost layer counts the image's own pixels; the stats may add the filter margin.
        assert!(channel_sum(&image, "cost.sampleTests") <= uint(&s, "sample_tests"), "{mode}");
        let shaded = uint(&s, "shading_samples");
        if mode == "regular" {
            // One shader evaluation per visible sample, and the layer agrees pixel by pixel.
            assert_eq!(channel_sum(&image, "cost.shaderEvals"), visible, "regular: shader evaluations per pixel");
            assert_eq!(shaded, visible, "regular: one shader evaluation per visible sample");
            assert!(image.channel("cost.shaderEvals").iter().all(|&c| c == spp as f32), "one per sample per pixel");
        } else {
            // The 6 nodes of level 2 of one or both halves of the quad: at least once in
            // the frame, at most once per triangle and bucket (whatever the cache's scope).
            assert!((6..=12 * buckets).contains(&shaded), "undersampled: {shaded} shader evaluations");
            assert!(uint(&s, "cache_peak_bytes") > 0, "undersampled shading uses the cache");
        }

        let seconds = &s["seconds"];
        let second = |key: &str| {
            let v = seconds[key].as_f64().unwrap_or_else(|| panic!("seconds.{key} is not a number: {}", seconds[key]));
            assert!(v.is_finite() && v >= 0.0, "seconds.{key} = {v}");
            v
        };
        let (load, prepare, render_s, total) = (second("load"), second("prepare"), second("render"), second("total"));
        assert!(total >= render_s && total >= load && total >= prepare, "{seconds}");
        assert!(total < 60.0, "{seconds}");
        // The bucket loop's thread-seconds: every phase ran, and together they fit in
        // the render's wall-clock time on the machine's threads (no shadow-casting
        // light: no rays).
        let phases = ["geometry", "shading", "rays", "filter"].map(second);
        assert!(phases[0] > 0.0 && phases[1] > 0.0 && phases[3] > 0.0, "{seconds}");
        assert_eq!(uint(&s, "shadow_rays") == 0, phases[2] == 0.0, "{seconds}");
        let threads = std::thread::available_parallelism().map_or(1, std::num::NonZero::get) as f64;
        assert!(phases.iter().sum::<f64>() <= threads * render_s * 1.05 + 1e-3, "{seconds}");
    }

    // The triangle fixture: the visible samples lie between the samples of the pixels
    // wholly inside its projection and those of the pixels touching it.
    let scene = fixture("triangle.usda");
    let (size, spp) = (64u64, 4u64);
    let args = ["--spp", "4", "--shading", "regular", "--stats", "t.json"];
    assert_success(&render(&dir, Some(&scene), "t.exr", &args));
    let s = stats(&dir.join("t.json"));
    assert_eq!(uint(&s, "triangles"), info_triangles(&dir.0, &scene));
    assert_eq!(uint(&s, "buckets"), size.div_ceil(32) * size.div_ceil(32), "32-pixel buckets by default");
    assert_eq!(uint(&s, "time_slices"), spp, "time slices default to spp");
    let tri = triangle_in_pixels(size as f64);
    let half_diagonal = std::f64::consts::FRAC_1_SQRT_2;
    let (mut inside, mut touching) = (0, 0);
    for y in 0..size {
        for x in 0..size {
            let d = inside_distance(&tri, [x as f64 + 0.5, y as f64 + 0.5]);
            inside += u64::from(d > half_diagonal);
            touching += u64::from(d > -half_diagonal);
        }
    }
    let visible = uint(&s, "visible_samples");
    assert!(
        (inside * spp..=touching * spp).contains(&visible),
        "{visible} not in {}..={}",
        inside * spp,
        touching * spp
    );
    assert_eq!(uint(&s, "shading_samples"), visible, "regular: one shader evaluation per visible sample");

    // The counts of the fur fixture are those `streak info` prints.
    let fur = fixture("fur.usdc");
    let args = ["--res", "40x30", "--spp", "2", "--stats", "f.json"];
    assert_success(&render(&dir, Some(&fur), "f.exr", &args));
    let s = stats(&dir.join("f.json"));
    assert_eq!(uint(&s, "triangles"), info_triangles(&dir.0, &fur));
    assert!(uint(&s, "visible_samples") <= 40 * 30 * 2);
}

/// `--shade-time` moves the moment undersampled shading happens: on a moving, lit
/// scene the image changes (the moving quads are emissive, so their colour does not
/// depend on the moment: fur.usdc turns under its lights). Regular shading, at every
/// sample's own time, ignores the flag; `open` is the shutter fraction 0.
#[test]
fn shade_time_changes_the_undersampled_image() {
    let dir = TempDir::new("shade-time-image");
    let scene = fixture("fur.usdc");
    let base = ["--res", "80x60", "--spp", "4"];
    for (name, more) in [
        ("open", &["--shade-time", "open"][..]),
        ("zero", &["--shade-time", "0"]),
        ("close", &["--shade-time", "close"]),
        ("regular-open", &["--shading", "regular", "--shade-time", "open"]),
        ("regular-close", &["--shading", "regular", "--shade-time", "close"]),
    ] {
        let mut args = base.to_vec();
        args.extend(more);
        assert_success(&render(&dir, Some(&scene), &format!("{name}.exr"), &args));
    }
    let compare = |a: &str, b: &str| -> serde_json::Value {
        let out = streak(&dir.0, ["compare", a, b, "--json"]);
        assert_success(&out);
        serde_json::from_slice(&out.stdout).expect("compare --json prints JSON")
    };

    let diff = compare("open.exr", "close.exr");
    let psnr = diff["psnr_db"].as_f64().unwrap_or_else(|| panic!("open and close shading gave one image: {diff}"));
    assert!(psnr.is_finite() && psnr < 45.0, "open vs close: {psnr} dB");
    assert!(diff["mean_abs_error"].as_f64().is_some_and(|e| e > 0.0), "{diff}");
    // Visibility is shared: coverage does not depend on the shading moment.
    let (open, close) = (Exr::read(&dir.join("open.exr")), Exr::read(&dir.join("close.exr")));
    assert!(open.bits(&["A", "Z"]) == close.bits(&["A", "Z"]), "coverage or depth changed with --shade-time");

    for (a, b) in [("open.exr", "zero.exr"), ("regular-open.exr", "regular-close.exr")] {
        let diff = compare(a, b);
        assert!(diff["psnr_db"].is_null(), "{a} and {b} differ: {diff}");
    }
}

#[test]
fn shade_moments_move_undersampled_shading_towards_regular() {
    // The fur fixture turns under its lights: nodes shaded at three moments give an
    // image nearer regular shading's than nodes shaded once, at the same visibility,
    // and the stats say how many moments were used.
    let dir = TempDir::new("shade-moments");
    let scene = fixture("fur.usdc");
    let base = ["--res", "80x60", "--spp", "8"];
    for (name, more) in [
        ("regular", &["--shading", "regular"][..]),
        ("once", &["--stats", "once.json"]),
        ("three", &["--shade-moments", "3", "--stats", "three.json"]),
    ] {
        let mut args = base.to_vec();
        args.extend(more);
        assert_success(&render(&dir, Some(&scene), &format!("{name}.exr"), &args));
    }
    let psnr = |a: &str| -> f64 {
        let out = streak(&dir.0, ["compare", a, "regular.exr", "--json"]);
        assert_success(&out);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("compare --json prints JSON");
        v["psnr_db"].as_f64().unwrap_or(f64::INFINITY)
    };
    let (once, three) = (psnr("once.exr"), psnr("three.exr"));
    assert!(three > once, "three moments {three:.2} dB against regular, one {once:.2}");
    let (s1, s3) = (stats(&dir.join("once.json")), stats(&dir.join("three.json")));
    assert_eq!((uint(&s1, "shade_moments"), uint(&s3, "shade_moments")), (1, 3));
    assert!(uint(&s3, "shading_samples") > uint(&s1, "shading_samples"));
    assert_eq!(uint(&s3, "visible_samples"), uint(&s1, "visible_samples"));
}

#[test]
fn the_chiang_hair_bsdf_renders_the_fur() {
    // `--hair chiang` lights the fixture's hair with the R, TT and TRT lobes: the
    // same coverage as Kajiya-Kay's, finite colours, a different image.
    let dir = TempDir::new("chiang");
    let scene = fixture("fur.usdc");
    for (name, hair) in [("kk", "kajiya-kay"), ("chiang", "chiang")] {
        let args = ["--res", "80x60", "--spp", "4", "--hair", hair];
        assert_success(&render(&dir, Some(&scene), &format!("{name}.exr"), &args));
    }
    let (kk, chiang) = (Exr::read(&dir.join("kk.exr")), Exr::read(&dir.join("chiang.exr")));
    assert!(kk.bits(&["A", "Z"]) == chiang.bits(&["A", "Z"]), "the hair shader changed visibility");
    let rgb = |e: &Exr| ["R", "G", "B"].map(|c| e.channel(c).to_vec()).concat();
    let (a, b) = (rgb(&kk), rgb(&chiang));
    assert!(b.iter().all(|v| v.is_finite() && *v >= 0.0), "a Chiang colour is negative or not finite");
    assert!(a != b, "--hair chiang rendered Kajiya-Kay's image");
    assert!(b.iter().sum::<f32>() > 0.0, "Chiang hair is black");
}

#[test]
fn thread_count_does_not_change_the_image() {
    let dir = TempDir::new("threads");
    let args = ["--res", "96x64", "--spp", "4", "--bucket", "16"];
    for threads in ["1", "2"] {
        let mut a = args.to_vec();
        a.extend(["--threads", threads]);
        assert_success(&render(&dir, None, &format!("t{threads}.exr"), &a));
    }
    let (one, two) = (Exr::read(&dir.join("t1.exr")), Exr::read(&dir.join("t2.exr")));
    assert!(one.lit_pixels() > 0);
    let channels = ["R", "G", "B", "A"];
    assert!(one.bits(&channels) == two.bits(&channels), "RGBA differs between 1 and 2 threads");
    let all: Vec<&str> = one.channels.keys().map(String::as_str).collect();
    assert!(one.bits(&all) == two.bits(&all), "some channel of {all:?} differs between 1 and 2 threads");
}

#[test]
fn each_level_shades_its_node_count_once_per_triangle_and_bucket() {
    let dir = TempDir::new("levels");
    let scene = fixture("triangle.usda");
    let base = ["--bucket", "64", "--res", "64x64", "--spp", "4"];

    // The fixture is one triangle, visible, in one bucket.
    let info = streak(&dir.0, [os(Path::new("info")), os(&scene)]);
    assert_success(&info);
    assert!(text(&info.stdout).contains("triangles   1 rendered"), "{}", describe(&info));

    for (level, nodes) in [1u64, 3, 6, 15, 45, 153].into_iter().enumerate() {
        let json = format!("l{level}.json");
        let level = level.to_string();
        let mut args = base.to_vec();
        args.extend(["--level", &level, "--stats", &json]);
        assert_success(&render(&dir, Some(&scene), "l.exr", &args));
        let s = stats(&dir.join(&json));
        assert_eq!((uint(&s, "triangles"), uint(&s, "buckets")), (1, 1));
        assert!(uint(&s, "visible_samples") > 1000, "the triangle is in view");
        assert_eq!(uint(&s, "shading_samples"), nodes, "level {level}");
    }
}

#[test]
fn shade_time_takes_open_center_close_or_a_fraction() {
    let dir = TempDir::new("shade-time");
    let scene = fixture("triangle.usda");
    for value in ["open", "center", "centre", "close", "0.25", "0", "1"] {
        let out = render(&dir, Some(&scene), "s.exr", &["--res", "16x16", "--spp", "1", "--shade-time", value]);
        assert_success(&out);
    }
    for value in ["2", "-0.5", "1.5", "nan", "middle", ""] {
        let arg = format!("--shade-time={value}");
        let out = render(&dir, Some(&scene), "s.exr", &["--res", "16x16", "--spp", "1", &arg]);
        assert_one_line_error(&out, "--shade-time");
    }
}

#[test]
fn info_describes_the_fixtures() {
    let dir = TempDir::new("info");
    for (name, camera, light) in
        [("fur.usdc", "/Camera", "/Lights/Key"), ("triangle.usda", "/World/Camera", "/World/Sun")]
    {
        let out = streak(&dir.0, [os(Path::new("info")), os(&fixture(name))]);
        assert_success(&out);
        let stdout = text(&out.stdout);
        for needle in ["triangles", "camera", "lights", camera, light, name] {
            assert!(stdout.contains(needle), "info {name} does not mention {needle:?}:\n{stdout}");
        }
    }
    // Mesh triangles and ribbon triangles are told apart: fur.usdc is a ball and hairs.
    let out = streak(&dir.0, [os(Path::new("info")), os(&fixture("fur.usdc"))]);
    let stdout = text(&out.stdout);
    let count = |prefix: &str| -> u64 {
        let line = stdout.lines().find(|l| l.starts_with(prefix)).unwrap_or_else(|| panic!("no {prefix} line"));
        let open = line.find('(').expect("a count in parentheses") + 1;
        line[open..].split_whitespace().next().and_then(|n| n.parse().ok()).expect("a number")
    };
    let total: u64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("triangles"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("a triangle count");
    assert_eq!(count("meshes") + 2 * count("curves"), total, "{stdout}");
}

/// The bad inputs of fixtures/bad and friends: `streak render` and `streak info`
/// both fail with one line naming the file.
#[test]
fn bad_scenes_fail_with_one_line_naming_the_file() {
    let dir = TempDir::new("bad");
    let missing = dir.join("missing.usda");
    let directory = dir.join("a_directory.usda");
    std::fs::create_dir(&directory).expect("create a directory");
    let mut inputs = vec![missing, directory];
    for name in [
        "empty.usda",
        "garbage.usda",
        "truncated.usdc",
        "not_usd.usdc",
        "nan_points.usda",
        "bad_indices.usda",
        "mismatched_counts.usda",
        "bad_velocities.usda",
    ] {
        let path = fixture(&format!("bad/{name}"));
        assert!(path.is_file(), "{} is missing", path.display());
        inputs.push(path);
    }
    for input in &inputs {
        let name = input.file_name().and_then(|n| n.to_str()).expect("a file name");
        let out = streak(&dir.0, [os(Path::new("render")), os(input), os(Path::new("--quiet"))]);
        assert_one_line_error(&out, name);
        assert!(!dir.join("streak.exr").exists(), "render {name} wrote an image");
        let out = streak(&dir.0, [os(Path::new("info")), os(input)]);
        assert_one_line_error(&out, name);
        assert!(out.stdout.is_empty(), "info {name} printed: {}", describe(&out));
    }
}

#[cfg(unix)]
#[test]
fn an_unreadable_scene_fails_with_one_line_naming_the_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = TempDir::new("unreadable");
    let path = dir.join("locked.usda");
    std::fs::copy(fixture("triangle.usda"), &path).expect("copy the fixture");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).expect("chmod 000");
    if std::fs::File::open(&path).is_ok() {
        // Root (or a capability) reads regardless of permissions: nothing to test.
        eprintln!("skipped: {} is readable despite mode 000 (running as root?)", path.display());
    } else {
        assert_one_line_error(&streak(&dir.0, ["render", "locked.usda", "--quiet"]), "locked.usda");
        assert_one_line_error(&streak(&dir.0, ["info", "locked.usda"]), "locked.usda");
    }
    // Let the directory be removed whatever happened.
    let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644));
}

/// openusd 0.6 panics on some corrupt crate files; streak turns that into an error,
/// and must not let the panic hook print "thread 'main' panicked at ..." on stderr.
#[test]
fn corrupt_crate_files_fail_with_one_line_and_no_panic_message() {
    let dir = TempDir::new("corrupt");
    let original = std::fs::read(fixture("fur.usdc")).expect("read fur.usdc");
    let n = original.len();
    let mut variants: Vec<(String, Vec<u8>)> = Vec::new();
    // Flip bytes in the structural sections at the end of the file (tokens, fields,
    // field sets, paths, specs, table of contents): every 8th of the last 1 KiB.
    for back in (1..=1024).step_by(8) {
        let mut bytes = original.clone();
        bytes[n - back] ^= 0xff;
        variants.push((format!("flip{back}.usdc"), bytes));
    }
    for k in 1..16 {
        variants.push((format!("cut{k}.usdc"), original[..n * k / 16].to_vec()));
    }

    let mut reader_failures = 0;
    for (name, bytes) in &variants {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("write a corrupt copy");
        let out = streak(&dir.0, [os(Path::new("info")), os(&path)]);
        if !out.status.success() {
            assert_one_line_error(&out, name);
            reader_failures += usize::from(text(&out.stderr).contains("the USD reader failed"));
        }
        std::fs::remove_file(&path).expect("remove the corrupt copy");
    }
    // Some of these reach a panic inside openusd (index out of bounds, todo!()), so
    // the silenced hook is exercised.
    assert!(reader_failures > 0, "no variant made the USD reader panic; the test no longer covers the hook");
}

/// Once crashed the reader: a value rep with both the array and the inlined bit set
/// was skipped by streak-usd's crate check, but openusd 0.6 reads it as an array,
/// takes its element count from the bytes at the payload offset, and aborted the
/// process on a multi-terabyte allocation. The byte is specific to the committed
/// fur.usdc.
#[test]
fn a_corrupt_array_rep_is_an_error_not_an_abort() {
    let dir = TempDir::new("abort");
    let mut bytes = std::fs::read(fixture("fur.usdc")).expect("read fur.usdc");
    let n = bytes.len();
    bytes[n - 924] ^= 0xff;
    let path = dir.join("abort.usdc");
    std::fs::write(&path, bytes).expect("write a corrupt copy");
    let out = streak(&dir.0, [os(Path::new("info")), os(&path)]);
    assert_one_line_error(&out, "abort.usdc");
}

#[test]
fn bad_option_values_fail_with_one_line() {
    let dir = TempDir::new("options");
    let scene = fixture("triangle.usda");
    for (args, needle) in [
        (&["--res", "0x10"][..], "--res"),
        (&["--res", "10"], "--res"),
        (&["--level", "9"], "--level"),
        (&["--spp", "0"], "spp"),
        (&["--shading", "fast"], "--shading"),
        (&["--shade-moments", "0"], "--shade-moments"),
        (&["--shade-moments", "17"], "--shade-moments"),
        (&["--no-such-option"], "--no-such-option"),
    ] {
        for scene in [None, Some(scene.as_path())] {
            let out = render(&dir, scene, "x.exr", args);
            assert_one_line_error(&out, needle);
            assert!(!dir.join("x.exr").exists());
        }
    }
    // A bad value of an option still names the file when the scene is what is wrong.
    let out = render(&dir, Some(&scene), "x.exr", &["--camera", "/World/Nope"]);
    assert_one_line_error(&out, "triangle.usda");
}

#[test]
fn compare_reports_sizes_and_identity() {
    let dir = TempDir::new("compare");
    let scene = fixture("triangle.usda");
    assert_success(&render(&dir, Some(&scene), "a.exr", &["--res", "32x32", "--spp", "1"]));
    assert_success(&render(&dir, Some(&scene), "b.exr", &["--res", "48x32", "--spp", "1"]));

    let out = streak(&dir.0, ["compare", "a.exr", "b.exr"]);
    assert_one_line_error(&out, "b.exr");
    assert!(text(&out.stderr).contains("32x32") && text(&out.stderr).contains("48x32"), "{}", describe(&out));

    let out = streak(&dir.0, ["compare", "a.exr", "a.exr"]);
    assert_success(&out);
    assert!(text(&out.stdout).contains("inf (identical)"), "{}", describe(&out));
    let out = streak(&dir.0, ["compare", "a.exr", "a.exr", "--json"]);
    assert_success(&out);
    let diff: serde_json::Value = serde_json::from_slice(&out.stdout).expect("compare --json prints JSON");
    assert!(diff["psnr_db"].is_null(), "{diff}");
    assert_eq!(diff["max_abs_error"].as_f64(), Some(0.0));

    // Perceptual metrics and error maps: one map per --metric, in order.
    assert_success(&render(&dir, Some(&scene), "c.exr", &["--res", "32x32", "--spp", "16"]));
    let out = streak(
        &dir.0,
        ["compare", "a.exr", "c.exr", "--json", "--metric", "psnr,flip", "--metric", "ssim", "--diff", "d.png"],
    );
    assert_success(&out);
    let diff: serde_json::Value = serde_json::from_slice(&out.stdout).expect("compare --json prints JSON");
    let flip = diff["flip"].as_f64().expect("a FLIP mean");
    let ssim = diff["ssim"].as_f64().expect("an SSIM mean");
    assert!(flip > 0.0 && flip < 1.0 && ssim < 1.0, "{diff}");
    assert!(diff["psnr_db"].as_f64().is_some() && diff["diff_scale"].as_f64().is_some(), "{diff}");
    assert!(dir.join("d.png").exists());
    let out = streak(&dir.0, ["compare", "a.exr", "a.exr", "--metric", "flip", "--metric", "ssim"]);
    assert_success(&out);
    assert!(text(&out.stdout).contains("FLIP 0.0000, SSIM 1.0000"), "{}", describe(&out));
    assert_one_line_error(
        &streak(&dir.0, ["compare", "a.exr", "a.exr", "--diff", "x.png", "--diff", "y.png"]),
        "--diff",
    );
    assert_one_line_error(&streak(&dir.0, ["compare", "a.exr", "a.exr", "--metric", "lpips"]), "lpips");

    // Not an EXR, and a missing one.
    std::fs::write(dir.join("e.exr"), "not an image").expect("write");
    assert_one_line_error(&streak(&dir.0, ["compare", "a.exr", "e.exr"]), "e.exr");
    assert_one_line_error(&streak(&dir.0, ["compare", "missing.exr", "a.exr"]), "missing.exr");
}
