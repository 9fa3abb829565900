//! `streak render`.

use crate::image_io;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::time::Instant;
use streak_render::{CacheScope, Filter, FilterKind, Level, Part, RenderOptions, ShadeTime, ShadingMode};
use streak_scene::Scene;

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// USD scene (.usda, .usdc, .usdz); omitted: the built-in fur ball.
    pub(crate) scene: Option<PathBuf>,
    /// Output EXR (RGBA, Z and cost layers, 32-bit float). With `--frames`, `####` (as
    /// many digits as #s) or `%04d` in the name becomes the frame number.
    #[arg(short = 'o', long = "output", default_value = "streak.exr")]
    pub(crate) output: PathBuf,
    /// Also write an sRGB PNG preview of RGBA (frame pattern as for `-o`).
    #[arg(long)]
    pub(crate) png: Option<PathBuf>,
    /// Resolution WxH (default: the scene's RenderSettings, else 640x480).
    #[arg(long, value_parser = parse_resolution)]
    pub(crate) res: Option<[u32; 2]>,
    /// Frame (time code); default: the stage's start time code.
    #[arg(long, value_parser = parse_frame, conflicts_with = "frames", allow_hyphen_values = true)]
    pub(crate) frame: Option<f64>,
    /// Render a sequence: frames A to B (inclusive) every STEP frames, from one
    /// opened stage. `-o`, `--png` and `--stats` then need a frame pattern.
    #[arg(long, value_parser = parse_frames, value_name = "A-B[xSTEP]", allow_hyphen_values = true)]
    pub(crate) frames: Option<FrameRange>,
    /// Render part I of the frame cut into N bands of whole bucket rows, into an EXR
    /// with that data window; `streak merge` assembles the parts.
    #[arg(long, value_parser = image_io::parse_tile, value_name = "I/N")]
    pub(crate) tile: Option<(u32, u32)>,
    /// Camera prim path; default: the first camera, else a framing camera.
    #[arg(long)]
    pub(crate) camera: Option<String>,
    /// Samples per pixel.
    #[arg(long, default_value_t = 16)]
    pub(crate) spp: u32,
    /// Time slices: the resolution of vertex paths and motion culling (default: spp);
    /// samples see triangles at their own times.
    #[arg(long)]
    pub(crate) time_slices: Option<u32>,
    /// Bucket size in pixels.
    #[arg(long = "bucket", default_value_t = 32)]
    pub(crate) bucket: u32,
    /// Worker threads for the preparation and the buckets (default: all cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Shading mode.
    #[arg(long, value_enum, default_value_t = Shading::Undersampled)]
    pub(crate) shading: Shading,
    /// Where undersampled shading caches node colours: `frame` (each node shaded at
    /// most once per frame, shared by neighbouring triangles) or `bucket` (per bucket,
    /// as published).
    #[arg(long, value_enum, default_value_t = CacheArg::Frame)]
    pub(crate) cache: CacheArg,
    /// Undersampling level: `auto` (each triangle as fine as `--shading-rate` asks), or
    /// a fixed level 0..=8: 1, 3, 6, 15, 45, 153, ... shading points per triangle.
    #[arg(long, default_value = "auto", value_parser = parse_level)]
    pub(crate) level: LevelArg,
    /// With `--level auto`: the longest subtriangle edge, in pixels, at the shading moment.
    #[arg(long, default_value_t = 1.0)]
    pub(crate) shading_rate: f32,
    /// Most refinement levels of a subdivision surface (refined until its faces are
    /// about `--shading-rate` pixels).
    #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u8).range(0..=12))]
    pub(crate) dice_max: u8,
    /// Longest piece, in pixels on screen, that cubic curves (hair) are cut into;
    /// bent parts are cut finer, to stay within 0.1 px of the curve.
    #[arg(long, default_value_t = streak_scene::SEGMENT_PIXELS, value_parser = parse_curve_segment)]
    pub(crate) curve_segment: f32,
    /// When undersampled shading happens: open, center, close or a shutter fraction.
    #[arg(long, default_value = "center", value_parser = parse_shade_time)]
    pub(crate) shade_time: ShadeTime,
    /// Undersampled: shade each node at this many moments, the middles of as many
    /// equal parts of the shutter (only those its samples' times fall between), each sample
    /// lerping the two around its time; 1 shades once, at `--shade-time`. More
    /// moments keep highlights and self-shadows of moving, turning surfaces where
    /// regular shading puts them, at up to that many times the nodes' shading.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=i64::from(streak_render::MAX_SHADE_MOMENTS)))]
    pub(crate) shade_moments: u32,
    /// Render every prim at the frame time.
    #[arg(long)]
    pub(crate) no_motion: bool,
    /// Trace no shadow rays (lights still light everything they face).
    #[arg(long)]
    pub(crate) no_shadows: bool,
    /// Shadow rays per shading point for each light with extent (sphere, rect, disk,
    /// cylinder and dome lights, distant lights with an angle), stratified: soft
    /// shadows. Undersampled nodes take as many as regular samples.
    #[arg(long, default_value_t = 1)]
    pub(crate) light_samples: u32,
    /// Render a stage without lights dark instead of lighting it with a headlight.
    #[arg(long)]
    pub(crate) no_default_light: bool,
    /// The hair shader: Kajiya-Kay's lobes (the default), or Chiang et al.'s
    /// energy-conserving BSDF (R, TT, TRT). streak lights hair directly only: without
    /// the light scattered between fibres, physically based hair renders darker than
    /// its colour (README, "Hair").
    #[arg(long, value_enum, default_value_t = HairArg::KajiyaKay)]
    pub(crate) hair: HairArg,
    /// Seed of every random number.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u32,
    /// Reconstruction filter.
    #[arg(long, value_enum, default_value_t = FilterArg::Box)]
    pub(crate) filter: FilterArg,
    /// Filter radius in pixels (default: 0.5 for box, 1.5 otherwise).
    #[arg(long)]
    pub(crate) filter_radius: Option<f32>,
    /// Pixels a linearized vertex path may deviate from the exact one (0: exact).
    #[arg(long, default_value_t = 0.1)]
    pub(crate) motion_tolerance: f32,
    /// Write render statistics as JSON (frame pattern as for `-o`).
    #[arg(long)]
    pub(crate) stats: Option<PathBuf>,
    /// No progress bar or summary.
    #[arg(long)]
    pub(crate) quiet: bool,
}

impl RenderArgs {
    /// A command line that parses back to these arguments, as `(flag, value)` pairs
    /// (the scene first, with flag `""`). Every field is listed: a new option that is
    /// not passed on fails to compile here, so job scripts never silently drop one.
    pub(crate) fn to_args(&self) -> Vec<(&'static str, Option<String>)> {
        let Self {
            scene,
            output,
            png,
            res,
            frame,
            frames,
            tile,
            camera,
            spp,
            time_slices,
            bucket,
            threads,
            shading,
            cache,
            level,
            shading_rate,
            dice_max,
            curve_segment,
            shade_time,
            shade_moments,
            no_motion,
            no_shadows,
            no_default_light,
            hair,
            light_samples,
            seed,
            filter,
            filter_radius,
            motion_tolerance,
            stats,
            quiet,
        } = self;
        let path = |p: &PathBuf| p.to_string_lossy().into_owned();
        let name = |v: &dyn Fn() -> Option<clap::builder::PossibleValue>| v().map(|p| p.get_name().to_owned());
        let mut args: Vec<(&'static str, Option<String>)> = Vec::new();
        let mut opt = |flag: &'static str, value: Option<String>| {
            if value.is_some() {
                args.push((flag, value));
            }
        };
        opt("", scene.as_ref().map(path));
        opt("-o", Some(path(output)));
        opt("--png", png.as_ref().map(path));
        opt("--res", res.map(|[w, h]| format!("{w}x{h}")));
        opt("--frame", frame.map(|f| f.to_string()));
        opt("--frames", frames.map(|f| f.to_string()));
        opt("--tile", tile.map(|(i, n)| format!("{i}/{n}")));
        opt("--camera", camera.clone());
        opt("--spp", Some(spp.to_string()));
        opt("--time-slices", time_slices.map(|t| t.to_string()));
        opt("--bucket", Some(bucket.to_string()));
        opt("--threads", threads.map(|t| t.to_string()));
        opt("--shading", name(&|| shading.to_possible_value()));
        opt("--cache", name(&|| cache.to_possible_value()));
        opt(
            "--level",
            Some(match level {
                LevelArg::Auto => "auto".to_owned(),
                LevelArg::Fixed(l) => l.to_string(),
            }),
        );
        opt("--shading-rate", Some(shading_rate.to_string()));
        opt("--dice-max", Some(dice_max.to_string()));
        opt("--curve-segment", Some(curve_segment.to_string()));
        opt(
            "--shade-time",
            Some(match shade_time {
                ShadeTime::Open => "open".to_owned(),
                ShadeTime::Center => "center".to_owned(),
                ShadeTime::Close => "close".to_owned(),
                ShadeTime::Fraction(f) => f.to_string(),
            }),
        );
        opt("--shade-moments", Some(shade_moments.to_string()));
        opt("--light-samples", Some(light_samples.to_string()));
        opt("--seed", Some(seed.to_string()));
        opt("--filter", name(&|| filter.to_possible_value()));
        opt("--hair", name(&|| hair.to_possible_value()));
        opt("--filter-radius", filter_radius.map(|r| r.to_string()));
        opt("--motion-tolerance", Some(motion_tolerance.to_string()));
        opt("--stats", stats.as_ref().map(path));
        for (flag, on) in [
            ("--no-motion", *no_motion),
            ("--no-shadows", *no_shadows),
            ("--no-default-light", *no_default_light),
            ("--quiet", *quiet),
        ] {
            if on {
                args.push((flag, None));
            }
        }
        args
    }

    /// How finely subdivision surfaces and curves are diced for this render: measured
    /// at the middle of the shutter whatever `--shade-time` says, so that the
    /// geometry, and with it visibility, is the same at every shading moment and in
    /// both shading modes.
    pub(crate) fn dicing(&self) -> streak_usd::Dicing {
        streak_usd::Dicing {
            shading_rate: self.shading_rate,
            max_level: self.dice_max,
            resolution: self.res,
            shade_time: 0.5,
            curve_segment: self.curve_segment,
            curve_flatness: streak_scene::FLATNESS_PIXELS,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum HairArg {
    Chiang,
    KajiyaKay,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum Shading {
    Regular,
    Undersampled,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum CacheArg {
    Frame,
    Bucket,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub(crate) enum FilterArg {
    Box,
    Gaussian,
    BlackmanHarris,
}

fn parse_resolution(s: &str) -> Result<[u32; 2], String> {
    let (w, h) = s.split_once(['x', 'X']).ok_or_else(|| format!("expected WxH, got '{s}'"))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("bad width in '{s}'"))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("bad height in '{s}'"))?;
    if w == 0 || h == 0 {
        return Err(format!("resolution must be positive, got '{s}'"));
    }
    Ok([w, h])
}

/// A finite time code for `--frame` (`nan` and `inf` parse as numbers but are not
/// times).
pub fn parse_frame(s: &str) -> Result<f64, String> {
    let f: f64 = s.trim().parse().map_err(|_| format!("expected a time code, got '{s}'"))?;
    check_frame(f)
}

/// `frame`, when it is finite; else an error naming `--frame`.
pub fn check_frame(frame: f64) -> Result<f64, String> {
    if frame.is_finite() { Ok(frame) } else { Err(format!("--frame {frame} is not a finite time code")) }
}

#[derive(Debug, Clone, Copy)]
pub(crate) enum LevelArg {
    Auto,
    Fixed(u8),
}

fn parse_level(s: &str) -> Result<LevelArg, String> {
    if s == "auto" {
        return Ok(LevelArg::Auto);
    }
    match s.parse::<u8>() {
        Ok(l) if Level::new(l).is_some() => Ok(LevelArg::Fixed(l)),
        _ => Err(format!("expected auto or a level 0..=8, got '{s}'")),
    }
}

fn parse_curve_segment(s: &str) -> Result<f32, String> {
    match s.parse::<f32>() {
        Ok(px) if px.is_finite() && px >= 0.01 => Ok(px),
        _ => Err(format!("expected a length of at least 0.01 pixels, got '{s}'")),
    }
}

fn parse_shade_time(s: &str) -> Result<ShadeTime, String> {
    match s {
        "open" => Ok(ShadeTime::Open),
        "center" | "centre" => Ok(ShadeTime::Center),
        "close" => Ok(ShadeTime::Close),
        _ => match s.parse::<f32>() {
            Ok(f) if (0.0..=1.0).contains(&f) => Ok(ShadeTime::Fraction(f)),
            _ => Err(format!("expected open, center, close or a fraction in [0, 1], got '{s}'")),
        },
    }
}

/// Frames `first` to `last` (inclusive) every `step`: `--frames A-B[xSTEP]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameRange {
    pub first: i64,
    pub last: i64,
    pub step: i64,
}

impl FrameRange {
    pub fn frames(&self) -> Vec<i64> {
        (self.first..=self.last).step_by(self.step as usize).collect()
    }
}

impl std::fmt::Display for FrameRange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}-{}", self.first, self.last)?;
        if self.step != 1 { write!(f, "x{}", self.step) } else { Ok(()) }
    }
}

/// `A`, `A-B` or `A-BxSTEP`, integers (negative allowed: `-2-3`), `A <= B`, `STEP >= 1`.
pub fn parse_frames(s: &str) -> Result<FrameRange, String> {
    let bad = || format!("expected frames A-B or A-BxSTEP (integers), got '{s}'");
    let (range, step) = match s.split_once(['x', 'X']) {
        Some((range, step)) => (range, step.trim().parse::<i64>().map_err(|_| bad())?),
        None => (s, 1),
    };
    let range = range.trim();
    // The separator is the first '-' that is not a sign.
    let split = range.char_indices().skip(1).find(|&(_, c)| c == '-').map(|(i, _)| i);
    let (first, last) = match split {
        Some(i) => (&range[..i], &range[i + 1..]),
        None => (range, range),
    };
    let first: i64 = first.trim().parse().map_err(|_| bad())?;
    let last: i64 = last.trim().parse().map_err(|_| bad())?;
    if step < 1 {
        return Err(format!("frames '{s}': the step must be at least 1"));
    }
    if last < first {
        return Err(format!("frames '{s}': the last frame is before the first"));
    }
    if (last - first) / step >= 1_000_000 {
        return Err(format!("frames '{s}': more than a million frames"));
    }
    Ok(FrameRange { first, last, step })
}

/// Whether `path` holds a frame pattern: a run of `#`, or `%d` / `%0Nd`.
pub fn has_frame_pattern(path: &Path) -> bool {
    let s = path.to_string_lossy();
    s.contains('#') || find_printf(&s).is_some()
}

/// `path` with its frame pattern (the last run of `#`s, else the last `%0Nd`)
/// replaced by `frame`, zero-padded to the pattern's width. A path without a pattern
/// is returned as it is.
pub fn frame_path(path: &Path, frame: i64) -> PathBuf {
    let s = path.to_string_lossy();
    if let Some(end) = s.rfind('#') {
        let start = s[..end].trim_end_matches('#').len();
        let width = end + 1 - start;
        return PathBuf::from(format!("{}{}{}", &s[..start], pad(frame, width), &s[end + 1..]));
    }
    if let Some((start, end, width)) = find_printf(&s) {
        return PathBuf::from(format!("{}{}{}", &s[..start], pad(frame, width), &s[end..]));
    }
    path.to_path_buf()
}

fn pad(frame: i64, width: usize) -> String {
    if frame < 0 { format!("-{:0width$}", frame.unsigned_abs()) } else { format!("{frame:0width$}") }
}

/// The last `%d` or `%0Nd` in `s`: its byte range and width.
fn find_printf(s: &str) -> Option<(usize, usize, usize)> {
    let bytes = s.as_bytes();
    let mut found = None;
    for start in 0..bytes.len() {
        if bytes[start] != b'%' {
            continue;
        }
        let digits = bytes[start + 1..].iter().take_while(|b| b.is_ascii_digit()).count();
        if bytes.get(start + 1 + digits) == Some(&b'd') {
            let width = s[start + 1..start + 1 + digits].parse().unwrap_or(0);
            found = Some((start, start + 2 + digits, width));
        }
    }
    found
}

/// Where scenes come from: a USD stage opened once, or the built-in scene.
pub enum Source {
    Usd(streak_usd::OpenStage),
    Builtin,
}

impl std::fmt::Debug for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Usd(stage) => stage.fmt(f),
            Self::Builtin => f.write_str("Builtin"),
        }
    }
}

impl Source {
    pub fn open(path: Option<&Path>) -> Result<Self, String> {
        match path {
            Some(path) => streak_usd::open(path).map(Self::Usd).map_err(|e| e.to_string()),
            None => Ok(Self::Builtin),
        }
    }

    /// The scene at `frame` (default: the stage's start time code), subdivision
    /// surfaces refined as `dicing` asks.
    pub fn load(&self, frame: Option<f64>, camera: Option<&str>, dicing: streak_usd::Dicing) -> Result<Scene, String> {
        let frame = frame.map(check_frame).transpose()?;
        match self {
            Self::Usd(stage) => {
                let options = streak_usd::LoadOptions { frame, camera: camera.map(str::to_owned), dicing };
                stage.load(&options).map(|l| l.scene).map_err(|e| e.to_string())
            }
            Self::Builtin => {
                let mut scene = streak_scene::builtin::fur_ball();
                if let Some(f) = frame {
                    scene.frame = f;
                }
                if let Some(c) = camera
                    && scene.camera.as_ref().is_none_or(|cam| cam.path != c)
                {
                    return Err(format!("{}: no camera '{c}' (it has /Camera)", scene.source));
                }
                scene.validate().map_err(|e| format!("{}: {e}", scene.source))?;
                Ok(scene)
            }
        }
    }
}

/// The render options the command line asks for, at the scene's resolution unless
/// `--res` says otherwise.
fn render_options(args: &RenderArgs, scene: &Scene) -> Result<RenderOptions, String> {
    let [width, height] = args.res.or(scene.resolution).unwrap_or([640, 480]);
    let (level, shading_rate) = match args.level {
        LevelArg::Auto => {
            if !(args.shading_rate.is_finite() && args.shading_rate > 0.0) {
                return Err(format!("--shading-rate {} must be a positive number of pixels", args.shading_rate));
            }
            (Level::new(2).unwrap_or(Level::ZERO), Some(args.shading_rate))
        }
        LevelArg::Fixed(l) => (Level::new(l).ok_or_else(|| format!("--level {l} is above the maximum of 8"))?, None),
    };
    let kind = match args.filter {
        FilterArg::Box => FilterKind::Box,
        FilterArg::Gaussian => FilterKind::Gaussian,
        FilterArg::BlackmanHarris => FilterKind::BlackmanHarris,
    };
    let radius = args.filter_radius.unwrap_or(if matches!(kind, FilterKind::Box) { 0.5 } else { 1.5 });
    let filter = Filter::new(kind, radius).ok_or_else(|| format!("--filter-radius {radius} must be in (0, 8]"))?;
    Ok(RenderOptions {
        width,
        height,
        spp: args.spp,
        time_slices: args.time_slices.unwrap_or(args.spp),
        bucket_size: args.bucket,
        threads: args.threads,
        shading: match args.shading {
            Shading::Regular => ShadingMode::Regular,
            Shading::Undersampled => ShadingMode::Undersampled,
        },
        level,
        shading_rate,
        cache: match args.cache {
            CacheArg::Frame => CacheScope::Frame,
            CacheArg::Bucket => CacheScope::Bucket,
        },
        shade_time: args.shade_time,
        shade_moments: args.shade_moments,
        motion: !args.no_motion,
        seed: args.seed,
        filter,
        motion_tolerance: args.motion_tolerance,
        shadows: !args.no_shadows,
        part: args.tile.map(|(i, n)| Part { index: i - 1, count: n }),
        light_samples: args.light_samples,
    })
}

/// The `streak.render` attribute: everything that decides the pixels, so that tiles
/// of different renders are told apart. Thread count and the tile are not in it.
fn render_fingerprint(scene: &Scene, options: &RenderOptions) -> String {
    let name =
        Path::new(&scene.source).file_name().map_or_else(|| scene.source.clone(), |n| n.to_string_lossy().into());
    let camera = scene.camera.as_ref().map_or("(framing)", |c| c.path.as_str());
    let options = RenderOptions { threads: None, part: None, ..options.clone() };
    let hair = if scene.materials.iter().any(|m| m.model == streak_scene::Model::Hair) { " hair=chiang" } else { "" };
    format!("scene={name} frame={} camera={camera}{hair} {options:?}", scene.frame)
}

/// `--hair kajiya-kay` (the default) puts Kajiya-Kay in place of the hair BSDF; `--no-default-light`
/// turns off the headlight of a stage without lights; else, when `warn`, one line
/// says it is on.
fn default_light(args: &RenderArgs, mut scene: Scene, warn: bool) -> Scene {
    if args.hair == HairArg::KajiyaKay {
        // Loaders give hair the BSDF (`Model::Hair`); the command line's default is
        // Kajiya-Kay.
        for m in &mut scene.materials {
            if m.model == streak_scene::Model::Hair {
                m.model = streak_scene::Model::KajiyaKay;
            }
        }
    }
    if args.no_default_light {
        scene.headlight = None;
    } else if scene.headlight.is_some() && warn {
        eprintln!(
            "streak: warning: {}: the stage has no lights; lighting it with a headlight at the camera",
            scene.source
        );
    }
    scene
}

pub fn run(args: &RenderArgs) -> Result<(), String> {
    let start = Instant::now();
    let source = Source::open(args.scene.as_deref())?;
    let Some(range) = args.frames else {
        let scene = default_light(args, source.load(args.frame, args.camera.as_deref(), args.dicing())?, !args.quiet);
        render_frame(args, &scene, start, None)?;
        return Ok(());
    };
    let frames = range.frames();
    if frames.len() > 1 {
        for (flag, path) in [("-o", Some(&args.output)), ("--png", args.png.as_ref()), ("--stats", args.stats.as_ref())]
        {
            if let Some(path) = path
                && !has_frame_pattern(path)
            {
                return Err(format!(
                    "{flag} {}: a sequence of {} frames needs a frame pattern in the name (#### or %04d)",
                    path.display(),
                    frames.len()
                ));
            }
        }
    }
    let sequence = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(Some(frames.len() as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} frames {elapsed} (eta {eta})")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(format!("sequence {range}"));
        bar
    };
    let multi = indicatif::MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
    let sequence = multi.add(sequence);
    for (k, &frame) in frames.iter().enumerate() {
        let frame_start = if k == 0 { start } else { Instant::now() };
        let scene = source
            .load(Some(frame as f64), args.camera.as_deref(), args.dicing())
            .map_err(|e| format!("frame {frame}: {e}"))?;
        let scene = default_light(args, scene, k == 0 && !args.quiet);
        let summary =
            render_frame(args, &scene, frame_start, Some(&multi)).map_err(|e| format!("frame {frame}: {e}"))?;
        if let Some(line) = summary {
            sequence.suspend(|| eprintln!("{line}"));
        }
        sequence.inc(1);
    }
    sequence.finish_and_clear();
    if !args.quiet {
        eprintln!("{} frames ({range}) in {:.2}s", frames.len(), start.elapsed().as_secs_f64());
    }
    Ok(())
}

/// The integral frame number of `scene` for file name patterns.
fn frame_number(scene: &Scene, path: &Path) -> Result<i64, String> {
    let f = scene.frame;
    if f.fract() != 0.0 || f.abs() > 1e15 {
        return Err(format!("{}: frame {f} is not a whole number to put in the file name", path.display()));
    }
    Ok(f as i64)
}

/// Renders one frame and writes its files. In a sequence (`multi`), returns the
/// summary line instead of printing it, for the caller to print above its bars.
fn render_frame(
    args: &RenderArgs,
    scene: &Scene,
    start: Instant,
    multi: Option<&indicatif::MultiProgress>,
) -> Result<Option<String>, String> {
    let load_seconds = start.elapsed().as_secs_f64();
    let options = render_options(args, scene)?;
    let path = |p: &Path| -> Result<PathBuf, String> {
        if has_frame_pattern(p) { Ok(frame_path(p, frame_number(scene, p)?)) } else { Ok(p.to_path_buf()) }
    };
    let output_path = path(&args.output)?;
    let png_path = args.png.as_deref().map(&path).transpose()?;
    let stats_path = args.stats.as_deref().map(&path).transpose()?;

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} buckets {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        let what = match args.tile {
            Some((i, n)) => format!("rendering {} frame {} tile {i}/{n}", scene.source, scene.frame),
            None if multi.is_some() => format!("rendering {} frame {}", scene.source, scene.frame),
            None => format!("rendering {}", scene.source),
        };
        bar.set_message(what);
        match multi {
            Some(m) => m.add(bar),
            None => bar,
        }
    };
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let mut output = streak_render::render(scene, &options, &progress).map_err(|e| format!("{}: {e}", scene.source))?;
    bar.finish_and_clear();
    if let Some(m) = multi {
        m.remove(&bar);
    }

    output.stats.seconds.load = load_seconds;
    let write_start = Instant::now();
    let meta = image_io::ExrMeta { render: render_fingerprint(scene, &options), tile: args.tile };
    image_io::write_exr(&output_path, &output.film, &meta)?;
    if let Some(png) = &png_path {
        image_io::write_png(png, &output.film)?;
    }
    output.stats.seconds.total = start.elapsed().as_secs_f64();
    output.stats.peak_rss_bytes = peak_rss_bytes();
    if let Some(path) = &stats_path {
        let json = output.stats.to_json();
        image_io::atomic_write(path, |tmp| std::fs::write(tmp, &json).map_err(|e| format!("{}: {e}", path.display())))?;
    }
    if args.quiet {
        return Ok(None);
    }
    let s = &output.stats;
    let line = format!(
        "{}: {}x{} {} spp, {} slices, {} level {}: {} triangles, {} instances, {} shader evaluations; \
         load {:.2}s prepare {:.2}s render {:.2}s write {:.2}s",
        output_path.display(),
        s.resolution[0],
        s.resolution[1],
        s.spp,
        s.time_slices,
        s.shading,
        match s.shading_rate {
            Some(rate) => format!("auto ({rate} px)"),
            None => s.level.to_string(),
        },
        s.triangles,
        s.triangle_instances,
        s.shading_samples,
        s.seconds.load,
        s.seconds.prepare,
        s.seconds.render,
        write_start.elapsed().as_secs_f64(),
    );
    if multi.is_some() {
        return Ok(Some(line));
    }
    eprintln!("{line}");
    Ok(None)
}

/// The process's peak resident set size, from `/proc/self/status` (Linux only).
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Wrapper {
        #[command(flatten)]
        args: RenderArgs,
    }

    fn parse(words: &[String]) -> RenderArgs {
        let argv = std::iter::once("streak".to_owned()).chain(words.iter().cloned());
        Wrapper::try_parse_from(argv).unwrap_or_else(|e| panic!("{words:?}: {e}")).args
    }

    fn words(args: &RenderArgs) -> Vec<String> {
        args.to_args()
            .into_iter()
            .flat_map(|(flag, value)| (!flag.is_empty()).then(|| flag.to_owned()).into_iter().chain(value))
            .collect()
    }

    #[test]
    fn arguments_pass_on_unchanged() {
        // Job scripts rebuild the render command from the parsed arguments: every
        // option must survive the trip, whatever its value.
        let lines = [
            "scene.usda -o out.####.exr --png p.png --res 320x240 --frames -2-8x3 --tile 2/3 --camera /Cam --spp 7 \
             --time-slices 5 --bucket 24 --threads 3 --shading regular --cache bucket --level 3 --shading-rate 0.5 \
             --shade-time 0.25 --no-motion --no-shadows --light-samples 6 --hair chiang --seed 9 --filter blackman-harris --filter-radius 1.75 \
             --motion-tolerance 0 --stats s.json --quiet",
            "--frame 12.5 --level auto --shade-time close --filter gaussian",
            "",
        ];
        for line in lines {
            let first = parse(&line.split_whitespace().map(str::to_owned).collect::<Vec<_>>());
            let again = parse(&words(&first));
            assert_eq!(format!("{first:?}"), format!("{again:?}"), "{line}");
        }
    }

    #[test]
    fn frame_patterns() {
        assert_eq!(frame_path(Path::new("a/f.####.exr"), 7), PathBuf::from("a/f.0007.exr"));
        assert_eq!(frame_path(Path::new("f.%04d.exr"), 12), PathBuf::from("f.0012.exr"));
        assert_eq!(frame_path(Path::new("f.%d.exr"), 12), PathBuf::from("f.12.exr"));
        assert_eq!(frame_path(Path::new("f.#.exr"), 123), PathBuf::from("f.123.exr"));
        assert_eq!(frame_path(Path::new("f.###.exr"), -4), PathBuf::from("f.-004.exr"));
        assert_eq!(frame_path(Path::new("plain.exr"), 3), PathBuf::from("plain.exr"));
        assert!(has_frame_pattern(Path::new("x.%03d.png")) && !has_frame_pattern(Path::new("x%.png")));
        assert_eq!(parse_frames("1-10x3").map(|r| r.frames()), Ok(vec![1, 4, 7, 10]));
        assert_eq!(parse_frames("-2--1").map(|r| r.frames()), Ok(vec![-2, -1]));
        assert_eq!(parse_frames("5").map(|r| r.frames()), Ok(vec![5]));
    }
}
