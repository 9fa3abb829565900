//! The report's pictures: thumbnails of the renders and error maps, colour bars for
//! the maps' scales, and plots (SVG, drawn with `plotters`).

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// Thumbnails are at most this wide; narrower images are shown as they are.
pub(crate) const THUMB_WIDTH: u32 = 240;

/// A thumbnail of the PNG `src` at most [`THUMB_WIDTH`] wide, written to `dst`;
/// false (nothing written) when `src` is narrow enough to be shown as it is.
pub(crate) fn thumbnail(src: &Path, dst: &Path) -> Result<bool, String> {
    let image = image::open(src).map_err(|e| format!("cannot read {}: {e}", src.display()))?.to_rgb8();
    let (w, h) = image.dimensions();
    if w <= THUMB_WIDTH {
        return Ok(false);
    }
    let th = (u64::from(h) * u64::from(THUMB_WIDTH) / u64::from(w)).max(1) as u32;
    let small = image::imageops::resize(&image, THUMB_WIDTH, th, image::imageops::FilterType::Triangle);
    small.save(dst).map_err(|e| format!("cannot write {}: {e}", dst.display()))?;
    Ok(true)
}

/// Piecewise linear through evenly spaced RGB stops, `t` in [0, 1].
fn ramp(stops: &[[u8; 3]], t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let (p, q) = (stops[i], stops[i + 1]);
    [0, 1, 2].map(|c| (f32::from(p[c]) + f * (f32::from(q[c]) - f32::from(p[c]))).round() as u8)
}

/// The colour maps of `streak compare --diff` (the same stops as `crates/cli/src/compare.rs`).
#[derive(Debug, Clone, Copy)]
pub(crate) enum ColourMap {
    /// psnr's map of |A - B|.
    Viridis,
    /// FLIP's and SSIM's maps.
    Magma,
}

impl ColourMap {
    fn stops(self) -> [[u8; 3]; 9] {
        match self {
            Self::Viridis => [
                [68, 1, 84],
                [71, 44, 122],
                [59, 81, 139],
                [44, 113, 142],
                [33, 144, 141],
                [39, 173, 129],
                [92, 200, 99],
                [170, 220, 50],
                [253, 231, 37],
            ],
            Self::Magma => [
                [0, 0, 4],
                [28, 16, 68],
                [79, 18, 123],
                [129, 37, 129],
                [181, 54, 122],
                [229, 80, 100],
                [251, 135, 97],
                [254, 194, 135],
                [252, 253, 191],
            ],
        }
    }

    pub(crate) fn at(self, t: f32) -> [u8; 3] {
        ramp(&self.stops(), t)
    }
}

/// A horizontal colour bar of `map`, 0 at the left, 1 at the right, as a small PNG.
pub(crate) fn colour_bar(path: &Path, map: ColourMap) -> Result<(), String> {
    let (w, h) = (160u32, 12u32);
    let image = image::RgbImage::from_fn(w, h, |x, _| image::Rgb(map.at(x as f32 / (w - 1) as f32)));
    image.save(path).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// One point of a scene's level plot.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Point {
    pub(crate) render_seconds: f64,
    /// PSNR against the 4x spp reference (`None`: identical).
    pub(crate) psnr_reference: Option<f64>,
    /// Mean FLIP against regular shading (`None` for regular shading itself).
    pub(crate) flip_regular: Option<f64>,
    pub(crate) shading_samples: u64,
}

/// A scene's section 1 in numbers, for the plots.
#[derive(Debug, Clone)]
pub(crate) struct SceneLevels {
    pub(crate) label: String,
    /// Undersampled at fixed levels.
    pub(crate) levels: Vec<(u8, Point)>,
    pub(crate) auto: Point,
    pub(crate) regular: Point,
    /// `--no-motion`, regular shading.
    pub(crate) still: Point,
}

/// Speedups of one scene at several spp: (spp, regular seconds / undersampled seconds).
#[derive(Debug, Clone)]
pub(crate) struct SceneSpeedups {
    pub(crate) label: String,
    /// One line per undersampling setting ("auto", "level 1", ...).
    pub(crate) lines: Vec<(String, Vec<(u32, f64)>)>,
}

const FONT: &str = "sans-serif";

fn colour(i: usize) -> RGBColor {
    const COLOURS: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(140, 86, 75),
    ];
    COLOURS[i % COLOURS.len()]
}

/// A drawing error as a message naming the file.
fn failed(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> String + '_ {
    move |e| format!("cannot draw {}: {e}", path.display())
}

/// The y range of `values` with some room, from `floor` when given.
fn y_range(values: impl Iterator<Item = f64>, floor: Option<f64>) -> std::ops::Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = ((hi - lo) * 0.1).max(hi.abs() * 0.02).max(1e-6);
    let lo = floor.map_or(lo - pad, |f| f.min(lo));
    lo..hi + pad
}

/// `range` grown upwards so that the legend, in the top corner, sits above the data.
fn with_legend_room(range: std::ops::Range<f64>) -> std::ops::Range<f64> {
    range.start..range.end + 0.6 * (range.end - range.start)
}

/// One panel: undersampled at the fixed levels as a line, the others as horizontal lines.
fn level_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    levels: &[(u8, Option<f64>)],
    flats: &[(&str, Option<f64>, RGBColor)],
    floor: Option<f64>,
) -> Result<(), String> {
    let fail = |e: &dyn std::fmt::Display| format!("{title}: {e}");
    let values = levels.iter().filter_map(|(_, v)| *v).chain(flats.iter().filter_map(|(_, v, _)| *v));
    let y = with_legend_room(y_range(values, floor));
    let last = levels.iter().map(|(l, _)| f64::from(*l)).fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 15))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(52)
        .build_cartesian_2d(-0.3..last + 0.3, y)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("undersampling level")
        .x_labels(levels.len())
        .x_label_formatter(&|x| format!("{x:.0}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| fail(&e))?;
    let points: Vec<(f64, f64)> = levels.iter().filter_map(|(l, v)| Some((f64::from(*l), (*v)?))).collect();
    let blue = colour(0);
    chart
        .draw_series(LineSeries::new(points.iter().copied(), blue.stroke_width(2)))
        .map_err(|e| fail(&e))?
        .label("undersampled, fixed level")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], blue.stroke_width(2)));
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, blue.filled()))).map_err(|e| fail(&e))?;
    for &(label, value, c) in flats {
        let Some(v) = value else { continue };
        chart
            .draw_series(DashedLineSeries::new([(-0.3, v), (last + 0.3, v)], 6, 4, c.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| fail(&e))?;
    Ok(())
}

/// Render time, PSNR against the reference and FLIP against regular shading, against
/// the undersampling level, for one scene: three panels side by side.
pub(crate) fn levels_plot(path: &Path, scene: &SceneLevels) -> Result<(), String> {
    let root = SVGBackend::new(path, (1050, 320)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| failed(path)(&e))?;
    let (title, body) = root.split_vertically(28);
    title
        .titled(&format!("{}: undersampling level against time and error", scene.label), (FONT, 17))
        .map_err(|e| failed(path)(&e))?;
    let panels = body.split_evenly((1, 3));
    let (red, green, grey) = (colour(1), colour(2), RGBColor(120, 120, 120));
    let pick = |f: fn(&Point) -> Option<f64>| -> Vec<(u8, Option<f64>)> {
        scene.levels.iter().map(|(l, p)| (*l, f(p))).collect()
    };
    level_panel(
        &panels[0],
        "render seconds (min)",
        &pick(|p| Some(p.render_seconds)),
        &[
            ("regular", Some(scene.regular.render_seconds), red),
            ("undersampled, auto", Some(scene.auto.render_seconds), green),
            ("no motion blur", Some(scene.still.render_seconds), grey),
        ],
        Some(0.0),
    )?;
    level_panel(
        &panels[1],
        "PSNR vs 4x spp reference, dB",
        &pick(|p| p.psnr_reference),
        &[("regular", scene.regular.psnr_reference, red), ("undersampled, auto", scene.auto.psnr_reference, green)],
        None,
    )?;
    level_panel(
        &panels[2],
        "mean FLIP vs regular (lower is better)",
        &pick(|p| p.flip_regular),
        &[("undersampled, auto", scene.auto.flip_regular, green)],
        Some(0.0),
    )?;
    root.present().map_err(|e| failed(path)(&e))
}

/// Shading samples (shader evaluations) against the level, every scene, log scale;
/// regular shading's count as a dashed line of the scene's colour.
pub(crate) fn shading_samples_plot(path: &Path, scenes: &[SceneLevels]) -> Result<(), String> {
    let fail = failed(path);
    let root = SVGBackend::new(path, (640, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let counts = scenes.iter().flat_map(|s| {
        s.levels.iter().map(|(_, p)| p.shading_samples).chain([s.regular.shading_samples, s.auto.shading_samples])
    });
    let (lo, hi) = counts.fold((u64::MAX, 1), |(lo, hi), c| (lo.min(c.max(1)), hi.max(c)));
    let last = scenes.iter().flat_map(|s| s.levels.iter().map(|(l, _)| f64::from(*l))).fold(0.0, f64::max);
    let mut chart = ChartBuilder::on(&root)
        .caption("shading samples per frame against the undersampling level", (FONT, 16))
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.3..last + 0.3, ((lo as f64 / 2.0).max(1.0)..hi as f64 * 2.0).log_scale())
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("undersampling level (dashed: regular shading; cross: auto)")
        .y_desc("shading samples")
        .x_labels(last as usize + 1)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_label_formatter(&|y| format!("{y:.0e}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, scene) in scenes.iter().enumerate() {
        let c = colour(i);
        let points: Vec<(f64, f64)> =
            scene.levels.iter().map(|(l, p)| (f64::from(*l), p.shading_samples.max(1) as f64)).collect();
        chart
            .draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(2)))
            .map_err(|e| fail(&e))?
            .label(scene.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|e| fail(&e))?;
        let regular = scene.regular.shading_samples.max(1) as f64;
        chart
            .draw_series(DashedLineSeries::new([(-0.3, regular), (last + 0.3, regular)], 6, 4, c.stroke_width(1)))
            .map_err(|e| fail(&e))?;
        // auto has no level of its own: a cross at the right edge.
        let auto = scene.auto.shading_samples.max(1) as f64;
        chart.draw_series([Cross::new((last + 0.15, auto), 5, c.stroke_width(2))]).map_err(|e| fail(&e))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

/// Speedup of undersampled over regular shading against spp (log 2), every scene.
pub(crate) fn speedup_plot(path: &Path, scenes: &[SceneSpeedups]) -> Result<(), String> {
    let fail = failed(path);
    let root = SVGBackend::new(path, (640, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let all = || scenes.iter().flat_map(|s| s.lines.iter().flat_map(|(_, points)| points.iter()));
    let (lo, hi) = all().fold((u32::MAX, 1), |(lo, hi), &(spp, _)| (lo.min(spp), hi.max(spp)));
    let y = with_legend_room(y_range(all().map(|&(_, s)| s).chain([1.0]), Some(0.0)));
    let mut chart = ChartBuilder::on(&root)
        .caption("speedup of undersampling against samples per pixel", (FONT, 16))
        .margin(10)
        .x_label_area_size(34)
        .y_label_area_size(48)
        .build_cartesian_2d((f64::from(lo.min(hi)) / 1.3..f64::from(hi) * 1.3).log_scale(), y)
        .map_err(|e| fail(&e))?;
    chart
        .configure_mesh()
        .x_desc("samples per pixel")
        .y_desc("regular s / undersampled s")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(|e| fail(&e))?;
    for (i, scene) in scenes.iter().enumerate() {
        let c = colour(i);
        // The first setting solid with dots, the others dashed with crosses.
        for (k, (name, points)) in scene.lines.iter().enumerate() {
            let points: Vec<(f64, f64)> = points.iter().map(|&(spp, s)| (f64::from(spp), s)).collect();
            let label = format!("{}, {name}", scene.label);
            if k == 0 {
                chart
                    .draw_series(LineSeries::new(points.iter().copied(), c.stroke_width(2)))
                    .map_err(|e| fail(&e))?
                    .label(label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (18, 0)], c.stroke_width(2))
                            + Circle::new((9, 0), 3, c.filled())
                    });
                chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, c.filled()))).map_err(|e| fail(&e))?;
            } else {
                chart
                    .draw_series(DashedLineSeries::new(points.iter().copied(), 5, 3, c.stroke_width(2)))
                    .map_err(|e| fail(&e))?
                    .label(label)
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (5, 0)], c.stroke_width(2))
                            + PathElement::new(vec![(13, 0), (18, 0)], c.stroke_width(2))
                            + Cross::new((9, 0), 4, c.stroke_width(2))
                    });
                chart.draw_series(points.iter().map(|&p| Cross::new(p, 4, c.stroke_width(2)))).map_err(|e| fail(&e))?;
            }
        }
    }
    let (x0, x1) = (f64::from(lo.min(hi)) / 1.3, f64::from(hi) * 1.3);
    chart.draw_series(LineSeries::new([(x0, 1.0), (x1, 1.0)], BLACK.mix(0.4))).map_err(|e| fail(&e))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 11))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(|e| fail(&e))?;
    root.present().map_err(|e| fail(&e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plots_are_svg() {
        let dir = std::env::temp_dir().join(format!("xtask-figures-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary directory");
        let point = |s: f64, db: f64, flip: f64, n: u64| Point {
            render_seconds: s,
            psnr_reference: Some(db),
            flip_regular: Some(flip),
            shading_samples: n,
        };
        let scene = SceneLevels {
            label: "a scene".to_owned(),
            levels: (0..=5).map(|l| (l, point(0.1 * f64::from(l + 1), 30.0 + f64::from(l), 0.05, 100 << l))).collect(),
            auto: point(0.3, 33.0, 0.03, 800),
            regular: Point { flip_regular: None, ..point(0.9, 34.0, 0.0, 5000) },
            still: point(0.2, 40.0, 0.0, 3000),
        };
        levels_plot(&dir.join("levels.svg"), &scene).expect("levels plot");
        shading_samples_plot(&dir.join("samples.svg"), std::slice::from_ref(&scene)).expect("samples plot");
        let speedups = SceneSpeedups {
            label: "a scene".to_owned(),
            lines: vec![("auto".to_owned(), vec![(4, 1.5), (16, 2.5), (64, 3.0)])],
        };
        speedup_plot(&dir.join("speedup.svg"), &[speedups]).expect("speedup plot");
        for name in ["levels.svg", "samples.svg", "speedup.svg"] {
            let svg = std::fs::read_to_string(dir.join(name)).expect("the plot");
            assert!(svg.starts_with("<svg") && svg.contains("undersampl"), "{name}: {}", &svg[..svg.len().min(200)]);
        }
        if std::env::var_os("XTASK_KEEP_FIGURES").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    #[test]
    fn colour_bars_match_compare() {
        // The ends of streak compare's maps (crates/cli/src/compare.rs tests them too).
        assert_eq!(ColourMap::Viridis.at(0.0), [68, 1, 84]);
        assert_eq!(ColourMap::Viridis.at(1.0), [253, 231, 37]);
        assert_eq!(ColourMap::Magma.at(0.0), [0, 0, 4]);
        assert_eq!(ColourMap::Magma.at(1.0), [252, 253, 191]);
    }
}
