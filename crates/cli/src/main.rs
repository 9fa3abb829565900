//! `streak`: render motion-blurred USD scenes by triangle undersampling.
//!
//! ```text
//! streak render [SCENE] [-o OUT.exr] [--png FILE] [--res WxH] [--frame F | --frames A-B[xSTEP]]
//!               [--tile I/N] [--camera PRIM_PATH]
//!               [--spp N] [--time-slices T] [--bucket PX] [--threads N]
//!               [--shading regular|undersampled] [--level L] [--shade-time open|center|close|FRACTION]
//!               [--no-motion] [--seed N] [--stats FILE.json] [--quiet]
//! streak merge TILE.exr... -o FULL.exr
//! streak submit slurm SCENE --frames A-B [--tiles N] -o PATTERN [render options] [--partition P]
//!                     [--time LIMIT] [--streak-bin PATH] [--dry-run] [--wait] [--resume]
//! streak compare A.exr B.exr [--json] [--metric psnr|flip|ssim]... [--diff FILE.png]... [--diff-scale X]
//! streak info SCENE [--frame F]
//! ```

mod compare;
mod image_io;
mod info;
mod merge;
mod render;
mod submit;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "streak", version, about = "Fast 3D motion blur by triangle undersampling, from USD scenes")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Render a scene (the built-in fur ball when SCENE is omitted) to EXR.
    Render(Box<render::RenderArgs>),
    /// Assemble the tiles of one frame (`render --tile I/N`) into the whole frame.
    Merge(merge::MergeArgs),
    /// Render a shot on a batch scheduler: one task per frame and tile, a merge per frame.
    #[command(subcommand)]
    Submit(submit::Scheduler),
    /// Compare two EXR images: PSNR (and mean, max absolute error), FLIP, SSIM; error maps as PNG.
    Compare(compare::CompareArgs),
    /// Describe a scene: prims, triangles, curves, time samples, camera, lights.
    Info(info::InfoArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() && e.kind() != clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            eprintln!("streak: error: {}", usage_error(&e));
            return ExitCode::from(2);
        }
        // --help, --version (stdout, exit 0); no subcommand (help on stderr, exit 2).
        Err(e) => e.exit(),
    };
    let result = match cli.command {
        Command::Render(args) => render::run(&args),
        Command::Merge(args) => merge::run(&args),
        Command::Submit(scheduler) => submit::run(&scheduler),
        Command::Compare(args) => compare::run(&args),
        Command::Info(args) => info::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("streak: error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// clap's message for a bad command line on one line: everything before the usage
/// block (`--help` shows that), its lines joined with "; ".
fn usage_error(e: &clap::Error) -> String {
    let text = e.to_string();
    let mut message = String::new();
    let lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
    for line in lines.take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information")) {
        if !message.is_empty() {
            message.push_str(if message.ends_with(':') { " " } else { "; " });
        }
        message.push_str(line.strip_prefix("error: ").unwrap_or(line));
    }
    if message.is_empty() { "invalid command line".to_owned() } else { message }
}
