//! `streak`: render motion-blurred USD scenes by triangle undersampling.
//!
//! ```text
//! streak render [SCENE] [-o OUT.exr] [--png FILE] [--res WxH] [--frame F] [--camera PRIM_PATH]
//!               [--spp N] [--time-slices T] [--bucket PX] [--threads N]
//!               [--shading regular|undersampled] [--level L] [--shade-time open|center|close|FRACTION]
//!               [--no-motion] [--seed N] [--stats FILE.json] [--quiet]
//! streak compare A.exr B.exr [--json]
//! streak info SCENE
//! ```

mod compare;
mod image_io;
mod info;
mod render;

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
    /// Compare two EXR images: PSNR, mean and max absolute error of RGB.
    Compare(compare::CompareArgs),
    /// Describe a scene: prims, triangles, curves, time samples, camera, lights.
    Info(info::InfoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render::run(&args),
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
