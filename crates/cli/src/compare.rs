//! `streak compare`.

use crate::image_io::read_rgb;
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct CompareArgs {
    a: PathBuf,
    b: PathBuf,
    /// Print JSON instead of a line of text.
    #[arg(long)]
    json: bool,
}

/// Differences of two RGB images.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Difference {
    /// 10 log10(1 / MSE) over RGB with values clamped to [0, 1]; `None` when identical.
    pub psnr_db: Option<f64>,
    pub mse: f64,
    pub mean_abs_error: f64,
    pub max_abs_error: f64,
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
    }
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
    let d = difference(&a.rgb, &b.rgb);
    if args.json {
        println!("{}", serde_json::to_string_pretty(&d).map_err(|e| e.to_string())?);
    } else {
        let psnr = d.psnr_db.map_or_else(|| "inf (identical)".to_owned(), |p| format!("{p:.2} dB"));
        println!("PSNR {psnr}, mean abs error {:.6}, max abs error {:.6}", d.mean_abs_error, d.max_abs_error);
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
}
