//! `streak info`.

use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct InfoArgs {
    scene: PathBuf,
    /// Frame (time code) to evaluate at; default: the stage's start time code.
    #[arg(long, value_parser = crate::render::parse_frame)]
    frame: Option<f64>,
}

pub fn run(args: &InfoArgs) -> Result<(), String> {
    let frame = args.frame.map(crate::render::check_frame).transpose()?;
    let options = streak_usd::LoadOptions { frame, ..Default::default() };
    let loaded = streak_usd::load(&args.scene, &options).map_err(|e| e.to_string())?;
    let (scene, r) = (&loaded.scene, &loaded.report);
    println!("scene       {}", args.scene.display());
    println!(
        "time codes  {} .. {} ({} per second), frame {}",
        r.start_time_code, r.end_time_code, scene.time_codes_per_second, scene.frame
    );
    println!("prims       {}", r.prims);
    // `r.triangles` counts the ribbons too.
    let ribbon_triangles = r.ribbon_triangles;
    println!("meshes      {} ({} triangles)", r.meshes, r.triangles.saturating_sub(ribbon_triangles));
    println!("curves      {} ({} segments, {ribbon_triangles} ribbon triangles)", r.curves, r.curve_segments);
    println!("triangles   {} rendered (meshes + ribbons)", scene.triangle_count());
    println!("samples     {} distinct time samples", r.time_samples);
    match &scene.camera {
        Some(c) => {
            let projection = match c.projection {
                streak_scene::ProjectionMode::Perspective => "perspective",
                streak_scene::ProjectionMode::Orthographic => "orthographic",
            };
            println!(
                "camera      {} ({projection}, focal {} mm, aperture {} x {} offset {}, {}, clipping {} .. {}, \
                 shutter {} .. {})",
                c.path,
                c.focal_length,
                c.horizontal_aperture,
                c.vertical_aperture,
                c.horizontal_aperture_offset,
                c.vertical_aperture_offset,
                c.clipping_range[0],
                c.clipping_range[1],
                c.shutter_open,
                c.shutter_close
            );
        }
        None => println!("camera      none (a framing camera will be used)"),
    }
    let lights = match (r.lights.is_empty(), scene.headlight.is_some()) {
        (true, true) => "none (a headlight at the camera lights it)".to_owned(),
        (true, false) => "none".to_owned(),
        (false, _) => r.lights.join(", "),
    };
    println!("lights      {lights}");
    println!("materials   {}", if r.materials.is_empty() { "none".to_owned() } else { r.materials.join(", ") });
    if let Some([w, h]) = scene.resolution {
        println!("resolution  {w}x{h}");
    }
    println!(
        "conform     {} (pixel aspect ratio {})",
        scene.aspect_ratio_conform_policy.token(),
        scene.pixel_aspect_ratio
    );
    for w in &r.warnings {
        println!("warning     {w}");
    }
    Ok(())
}
