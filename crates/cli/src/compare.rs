//! `streak compare`: how far two EXR images are apart, by PSNR, FLIP or SSIM, and
//! error maps as false-colour PNGs.
//!
//! - **psnr** (the default) works on the linear RGB of the EXRs, clamped to [0, 1]:
//!   PSNR, MSE, mean and max absolute error. Its map is the per-pixel largest channel
//!   difference |A - B| (clamped values), through viridis from 0 (dark blue) to
//!   `--diff-scale` (yellow; larger differences saturate), by default the image's
//!   largest difference.
//! - **flip** is NVIDIA's FLIP (LDR, through the `nv-flip` crate) on the 8-bit sRGB
//!   previews that `streak render --png` writes, with B as the reference, at FLIP's
//!   default 67 pixels per degree (a 0.7 m wide monitor of 3840 pixels seen from
//!   0.7 m): its mean, 0 for identical images, 1 the largest perceived difference. Its
//!   map is FLIP's per-pixel error through magma, 0 black to 1 white.
//! - **ssim** is the mean SSIM (the `image-compare` crate: SSIM over 8x8 windows that
//!   do not overlap, weighted by area) of the sRGB previews' luma (Rec. 601 weights),
//!   1 for identical images; its map shows 1 - SSIM through magma, 0 black to 1 white,
//!   constant over each window.

use crate::image_io::{RgbImage, read_rgb, srgb_bytes};
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The test image.
    a: PathBuf,
    /// The reference image (FLIP's reference; PSNR and SSIM are symmetric).
    b: PathBuf,
    /// Print JSON instead of a line of text.
    #[arg(long)]
    json: bool,
    /// Metric to compute (repeatable or comma-separated): psnr, flip, ssim [default: psnr].
    #[arg(long = "metric", value_enum, value_delimiter = ',')]
    metrics: Vec<Metric>,
    /// Write the error map of the n-th --metric to the n-th --diff, a false-colour PNG
    /// (repeatable: `--metric psnr,flip --diff d.png --diff f.png`).
    #[arg(long = "diff", value_name = "FILE.png")]
    diffs: Vec<PathBuf>,
    /// The absolute difference that psnr's map shows at full colour [default: the largest].
    #[arg(long, value_name = "X", value_parser = positive)]
    diff_scale: Option<f64>,
}

fn positive(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("expected a positive number, got '{s}'")),
    }
}

/// An image metric of `streak compare`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Metric {
    Psnr,
    Flip,
    Ssim,
}

/// Differences of two RGB images.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Difference {
    /// 10 log10(1 / MSE) over RGB with values clamped to [0, 1]; `None` when identical.
    pub psnr_db: Option<f64>,
    pub mse: f64,
    pub mean_abs_error: f64,
    pub max_abs_error: f64,
    /// Mean FLIP error of the sRGB previews (with `--metric flip`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flip: Option<f64>,
    /// Mean SSIM of the sRGB previews' luma (with `--metric ssim`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ssim: Option<f64>,
    /// The absolute difference at full colour in psnr's map (when it was written).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub diff_scale: Option<f64>,
}

pub fn difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> Difference {
    let (mut se, mut ae, mut max) = (0.0f64, 0.0f64, 0.0f64);
    for (p, q) in a.iter().zip(b) {
        for c in 0..3 {
            let d = f64::from(p[c]) - f64::from(q[c]);
            let dc = f64::from(p[c].clamp(0.0, 1.0)) - f64::from(q[c].clamp(0.0, 1.0));
            se += dc * dc;
            ae += d.abs();
            max = max.max(d.abs());
        }
    }
    let n = (a.len() * 3).max(1) as f64;
    let mse = se / n;
    Difference {
        psnr_db: (mse > 0.0).then(|| 10.0 * (1.0 / mse).log10()),
        mse,
        mean_abs_error: ae / n,
        max_abs_error: max,
        flip: None,
        ssim: None,
        diff_scale: None,
    }
}

/// Per pixel, the largest channel difference of the values clamped to [0, 1].
pub fn abs_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<f32> {
    a.iter()
        .zip(b)
        .map(|(p, q)| (0..3).map(|c| (p[c].clamp(0.0, 1.0) - q[c].clamp(0.0, 1.0)).abs()).fold(0.0, f32::max))
        .map(|d| if d.is_finite() { d } else { 1.0 })
        .collect()
}

/// FLIP (LDR) of `test` against `reference`, both 8-bit sRGB RGB of `width` x `height`:
/// the per-pixel error in [0, 1].
pub fn flip(test: &[u8], reference: &[u8], width: u32, height: u32) -> Vec<f32> {
    let test = nv_flip::FlipImageRgb8::with_data(width, height, test);
    let reference = nv_flip::FlipImageRgb8::with_data(width, height, reference);
    nv_flip::flip(reference, test, nv_flip::DEFAULT_PIXELS_PER_DEGREE).to_vec()
}

/// Rec. 601 luma of 8-bit sRGB RGB, as `image` converts RGB to grey.
fn luma(width: u32, height: u32, rgb: &[u8]) -> Result<image::GrayImage, String> {
    let image = image::RgbImage::from_raw(width, height, rgb.to_vec()).ok_or("the image buffer has the wrong size")?;
    Ok(image::imageops::grayscale(&image))
}

/// Mean SSIM of the luma of `a` and `b` (8-bit sRGB RGB) and the per-pixel SSIM of
/// the window each pixel lies in (clamped to [0, 1], in steps of 1/255).
pub fn ssim(a: &[u8], b: &[u8], width: u32, height: u32) -> Result<(f64, Vec<f32>), String> {
    let (a, b) = (luma(width, height, a)?, luma(width, height, b)?);
    let similarity = image_compare::gray_similarity_structure(&image_compare::Algorithm::MSSIMSimple, &a, &b)
        .map_err(|e| format!("SSIM: {e}"))?;
    // The crate keeps its float map private; its grey rendering is SSIM clamped to
    // [0, 1] in 8 bits, enough for a picture.
    let map = similarity.image.to_color_map().to_luma8().into_raw();
    Ok((similarity.score, map.iter().map(|&v| f32::from(v) / 255.0).collect()))
}

/// An error map through `colormap`: `values[i] / scale` in [0, 1] to RGB8.
pub fn false_colour(values: &[f32], scale: f32, colormap: fn(f32) -> [u8; 3]) -> Vec<u8> {
    let scale = if scale > 0.0 { scale } else { 1.0 };
    values.iter().flat_map(|&v| colormap(if v.is_finite() { (v / scale).clamp(0.0, 1.0) } else { 1.0 })).collect()
}

/// Piecewise linear through evenly spaced RGB stops, `t` in [0, 1].
fn ramp(stops: &[[u8; 3]], t: f32) -> [u8; 3] {
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let (p, q) = (stops[i], stops[i + 1]);
    [0, 1, 2].map(|c| (f32::from(p[c]) + f * (f32::from(q[c]) - f32::from(p[c]))).round() as u8)
}

/// Matplotlib's viridis at nine stops: dark blue (0) through green to yellow (1).
pub fn viridis(t: f32) -> [u8; 3] {
    const STOPS: [[u8; 3]; 9] = [
        [68, 1, 84],
        [71, 44, 122],
        [59, 81, 139],
        [44, 113, 142],
        [33, 144, 141],
        [39, 173, 129],
        [92, 200, 99],
        [170, 220, 50],
        [253, 231, 37],
    ];
    ramp(&STOPS, t)
}

/// Matplotlib's magma at nine stops, FLIP's colour map: black (0) through purple and
/// orange to pale yellow (1).
pub fn magma(t: f32) -> [u8; 3] {
    const STOPS: [[u8; 3]; 9] = [
        [0, 0, 4],
        [28, 16, 68],
        [79, 18, 123],
        [129, 37, 129],
        [181, 54, 122],
        [229, 80, 100],
        [251, 135, 97],
        [254, 194, 135],
        [252, 253, 191],
    ];
    ramp(&STOPS, t)
}

/// Everything `streak compare` computes for `a` (test) against `b` (reference), the
/// maps of `metrics` written to `diffs` (the n-th map to the n-th path, at most one
/// per metric).
pub fn compare(
    a: &RgbImage,
    b: &RgbImage,
    metrics: &[Metric],
    diffs: &[PathBuf],
    diff_scale: Option<f64>,
) -> Result<Difference, String> {
    if diffs.len() > metrics.len() {
        return Err(format!("{} --diff files for {} metric(s): one map per --metric", diffs.len(), metrics.len()));
    }
    let mut d = difference(&a.rgb, &b.rgb);
    let (width, height) = (to_u32(a.width)?, to_u32(a.height)?);
    let previews =
        if metrics.iter().any(|m| *m != Metric::Psnr) { Some((srgb_bytes(&a.rgb), srgb_bytes(&b.rgb))) } else { None };
    for (i, metric) in metrics.iter().enumerate() {
        let diff = diffs.get(i);
        match (metric, &previews) {
            (Metric::Psnr, _) => {
                if let Some(path) = diff {
                    let map = abs_difference(&a.rgb, &b.rgb);
                    let scale = diff_scale.unwrap_or_else(|| f64::from(map.iter().copied().fold(0.0, f32::max)));
                    let scale = if scale > 0.0 { scale } else { 1.0 };
                    write_map(path, width, height, &false_colour(&map, scale as f32, viridis))?;
                    d.diff_scale = Some(scale);
                }
            }
            (Metric::Flip, Some((pa, pb))) => {
                let map = flip(pa, pb, width, height);
                d.flip = Some(map.iter().map(|&v| f64::from(v)).sum::<f64>() / map.len().max(1) as f64);
                if let Some(path) = diff {
                    write_map(path, width, height, &false_colour(&map, 1.0, magma))?;
                }
            }
            (Metric::Ssim, Some((pa, pb))) => {
                let (score, map) = ssim(pa, pb, width, height)?;
                d.ssim = Some(score);
                if let Some(path) = diff {
                    let dissimilarity: Vec<f32> = map.iter().map(|s| 1.0 - s).collect();
                    write_map(path, width, height, &false_colour(&dissimilarity, 1.0, magma))?;
                }
            }
            (_, None) => unreachable!("the previews exist whenever a metric other than psnr is asked for"),
        }
    }
    Ok(d)
}

fn to_u32(n: usize) -> Result<u32, String> {
    u32::try_from(n).map_err(|_| format!("an image dimension of {n} pixels is too large"))
}

fn write_map(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), String> {
    image::save_buffer(path, rgb, width, height, image::ColorType::Rgb8)
        .map_err(|e| format!("{}: cannot write PNG: {e}", path.display()))
}

pub fn run(args: &CompareArgs) -> Result<(), String> {
    let a = read_rgb(&args.a)?;
    let b = read_rgb(&args.b)?;
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "{} is {}x{} but {} is {}x{}",
            args.a.display(),
            a.width,
            a.height,
            args.b.display(),
            b.width,
            b.height
        ));
    }
    let mut metrics = args.metrics.clone();
    if metrics.is_empty() {
        metrics.push(Metric::Psnr);
    }
    let mut seen = Vec::new();
    metrics.retain(|m| {
        let new = !seen.contains(m);
        seen.push(*m);
        new
    });
    let d = compare(&a, &b, &metrics, &args.diffs, args.diff_scale)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&d).map_err(|e| e.to_string())?);
        return Ok(());
    }
    let mut parts = Vec::new();
    for metric in &metrics {
        parts.push(match metric {
            Metric::Psnr => {
                let psnr = d.psnr_db.map_or_else(|| "inf (identical)".to_owned(), |p| format!("{p:.2} dB"));
                format!("PSNR {psnr}, mean abs error {:.6}, max abs error {:.6}", d.mean_abs_error, d.max_abs_error)
            }
            Metric::Flip => format!("FLIP {:.4}", d.flip.unwrap_or(f64::NAN)),
            Metric::Ssim => format!("SSIM {:.4}", d.ssim.unwrap_or(f64::NAN)),
        });
    }
    println!("{}", parts.join(", "));
    for (metric, path) in metrics.iter().zip(&args.diffs) {
        let scale = match metric {
            Metric::Psnr => format!("|A - B| from 0 to {:.4} (viridis)", d.diff_scale.unwrap_or(1.0)),
            Metric::Flip => "FLIP from 0 to 1 (magma)".to_owned(),
            Metric::Ssim => "1 - SSIM from 0 to 1 (magma)".to_owned(),
        };
        println!("{}: {scale}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn psnr_of_a_uniform_offset() {
        let a = vec![[0.5f32; 3]; 100];
        let b = vec![[0.6f32; 3]; 100];
        let d = difference(&a, &b);
        assert!((d.psnr_db.expect("different") - 20.0).abs() < 1e-3);
        assert!((d.max_abs_error - 0.1).abs() < 1e-6);
        assert_eq!(difference(&a, &a).psnr_db, None);
    }

    fn image(width: usize, height: usize, f: impl Fn(usize, usize) -> [f32; 3]) -> RgbImage {
        let rgb = (0..width * height).map(|i| f(i % width, i / width)).collect();
        RgbImage { width, height, rgb }
    }

    #[test]
    fn flip_and_ssim_see_identity_and_difference() {
        let a = image(48, 32, |x, y| if (x / 4 + y / 4) % 2 == 0 { [0.8, 0.5, 0.2] } else { [0.1, 0.2, 0.4] });
        let blurred = image(48, 32, |_, _| [0.45, 0.35, 0.3]);
        let metrics = [Metric::Psnr, Metric::Flip, Metric::Ssim];
        let same = compare(&a, &a, &metrics, &[], None).expect("compare");
        assert_eq!(same.flip, Some(0.0));
        assert!((same.ssim.expect("ssim") - 1.0).abs() < 1e-9, "{same:?}");
        let other = compare(&a, &blurred, &metrics, &[], None).expect("compare");
        assert!(other.flip.expect("flip") > 0.2, "{other:?}");
        assert!(other.ssim.expect("ssim") < 0.5, "{other:?}");
        // A small change is a small FLIP error.
        let slight = image(48, 32, |x, y| {
            let p = a.rgb[y * 48 + x];
            [p[0] * 0.98, p[1] * 0.98, p[2] * 0.98]
        });
        let near = compare(&a, &slight, &metrics, &[], None).expect("compare");
        assert!(near.flip.expect("flip") < other.flip.expect("flip") * 0.5, "{near:?} vs {other:?}");
    }

    #[test]
    fn maps_are_written_per_metric() {
        let dir = std::env::temp_dir().join(format!("streak-compare-maps-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary directory");
        let a = image(16, 8, |x, _| [x as f32 / 16.0; 3]);
        let b = image(16, 8, |x, y| if x == 3 && y == 2 { [1.0, 0.0, 0.0] } else { [x as f32 / 16.0; 3] });
        let paths = [dir.join("psnr.png"), dir.join("flip.png")];
        let d = compare(&a, &b, &[Metric::Psnr, Metric::Flip], &paths, None).expect("compare");
        // The default scale is the largest difference: the one pixel that differs.
        let expected = 1.0 - 3.0 / 16.0;
        assert!((d.diff_scale.expect("scale") - expected).abs() < 1e-6, "{d:?}");
        let psnr_map = image::open(&paths[0]).expect("the psnr map").to_rgb8();
        assert_eq!(psnr_map.dimensions(), (16, 8));
        assert_eq!(psnr_map.get_pixel(3, 2).0, viridis(1.0));
        assert_eq!(psnr_map.get_pixel(0, 0).0, viridis(0.0));
        assert!(image::open(&paths[1]).is_ok());
        let error = compare(&a, &b, &[Metric::Psnr], &paths, None).expect_err("two maps for one metric");
        assert!(error.contains("--diff"), "{error}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn colour_maps_run_from_dark_to_light() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(magma(0.0), [0, 0, 4]);
        assert_eq!(magma(2.0), [252, 253, 191]);
        let brightness = |c: [u8; 3]| u32::from(c[0]) + u32::from(c[1]) + u32::from(c[2]);
        for k in 0..10 {
            let (t, u) = (k as f32 / 10.0, (k + 1) as f32 / 10.0);
            assert!(brightness(magma(t)) < brightness(magma(u)), "magma at {t}");
        }
    }
}
