//! `streak merge`: tiles of one frame (`streak render --tile I/N`) into the whole
//! frame.

use crate::image_io::{self, Channel, DataWindow, ExrFile, ExrMeta};
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The tiles: every part I/N of one render, each exactly once, in any order.
    #[arg(required = true, value_name = "TILE.exr")]
    tiles: Vec<PathBuf>,
    /// The whole frame's EXR.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Also write an sRGB PNG preview of the whole frame.
    #[arg(long)]
    png: Option<PathBuf>,
}

pub fn run(args: &MergeArgs) -> Result<(), String> {
    let tiles: Vec<(PathBuf, ExrFile)> =
        args.tiles.iter().map(|p| image_io::read_exr(p).map(|f| (p.clone(), f))).collect::<Result<_, _>>()?;
    let (window, channels, meta) = merge(&tiles)?;
    if let Some(png) = &args.png {
        image_io::write_png_channels(png, &window, &channels)?;
    }
    image_io::write_channels(&args.output, &window, channels, &meta)
}

/// The whole frame the tiles make, or why they do not make one: a file that is not a
/// tile, tiles of different renders, sizes or layers, a tile given twice, tiles that
/// overlap, or a missing tile.
pub fn merge(tiles: &[(PathBuf, ExrFile)]) -> Result<(DataWindow, Vec<Channel>, ExrMeta), String> {
    let name = |p: &Path| p.display().to_string();
    let Some((first_path, first)) = tiles.first() else {
        return Err("no tiles to merge".into());
    };
    let tile_of = |path: &Path, file: &ExrFile| {
        file.meta.tile.ok_or_else(|| format!("{}: not a tile (it has no streak.tile attribute)", name(path)))
    };
    let (_, count) = tile_of(first_path, first)?;
    let names: Vec<&str> = first.channels.iter().map(|(n, _)| n.as_str()).collect();
    let mut seen: Vec<Option<&Path>> = vec![None; count as usize];
    for (path, file) in tiles {
        let (index, n) = tile_of(path, file)?;
        if n != count {
            return Err(format!("{}: tile {index}/{n}, but {} is a tile of {count}", name(path), name(first_path)));
        }
        if file.meta.render != first.meta.render {
            return Err(format!(
                "{}: a tile of another render than {} ({})",
                name(path),
                name(first_path),
                first_difference(&file.meta.render, &first.meta.render)
            ));
        }
        if file.window.display != first.window.display {
            return Err(format!(
                "{}: a {}x{} image, but {} is {}x{}",
                name(path),
                file.window.display[0],
                file.window.display[1],
                name(first_path),
                first.window.display[0],
                first.window.display[1]
            ));
        }
        let these: Vec<&str> = file.channels.iter().map(|(n, _)| n.as_str()).collect();
        if these != names {
            return Err(format!("{}: layers {these:?}, but {} has {names:?}", name(path), name(first_path)));
        }
        if let Some(other) = seen[index as usize - 1].replace(path) {
            return Err(format!("{}: tile {index}/{count} is given twice (also {})", name(path), name(other)));
        }
    }
    let missing: Vec<String> =
        seen.iter().enumerate().filter(|(_, p)| p.is_none()).map(|(i, _)| format!("{}/{count}", i + 1)).collect();
    if !missing.is_empty() {
        return Err(format!("missing tiles {} (of {})", missing.join(", "), name(first_path)));
    }

    // Tiles of one render cover the frame once: check it rather than trust it.
    let [width, height] = first.window.display;
    let mut owner: Vec<u32> = vec![0; width as usize * height as usize];
    let mut channels: Vec<Channel> = names.iter().map(|n| ((*n).to_owned(), vec![0.0; owner.len()])).collect();
    for (k, (path, file)) in tiles.iter().enumerate() {
        let w = file.window;
        for y in 0..w.size[1] as usize {
            let row = (w.origin[1] as usize + y) * width as usize + w.origin[0] as usize;
            for x in 0..w.size[0] as usize {
                if owner[row + x] != 0 {
                    let other = &tiles[owner[row + x] as usize - 1].0;
                    return Err(format!(
                        "{}: overlaps {} at pixel {},{}",
                        name(path),
                        name(other),
                        w.origin[0] as usize + x,
                        w.origin[1] as usize + y
                    ));
                }
                owner[row + x] = k as u32 + 1;
            }
            for ((_, whole), (_, part)) in channels.iter_mut().zip(&file.channels) {
                let src = y * w.size[0] as usize;
                whole[row..row + w.size[0] as usize].copy_from_slice(&part[src..src + w.size[0] as usize]);
            }
        }
    }
    if let Some(hole) = owner.iter().position(|&o| o == 0) {
        return Err(format!(
            "the tiles leave pixel {},{} uncovered (of a {width}x{height} image)",
            hole % width as usize,
            hole / width as usize
        ));
    }
    let window = DataWindow { display: [width, height], origin: [0, 0], size: [width, height] };
    Ok((window, channels, ExrMeta { render: first.meta.render.clone(), tile: None }))
}

/// Where two `streak.render` attributes first differ, as `frame=3 vs frame=2` (with
/// the word before when the differing one has no name of its own, as in `spp: 4`).
fn first_difference(a: &str, b: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (a.split_whitespace().collect(), b.split_whitespace().collect());
    let Some(i) = (0..a.len().max(b.len())).find(|&i| a.get(i) != b.get(i)) else {
        return "identical".into();
    };
    let word = |w: &[&str]| {
        let this = w.get(i).copied().unwrap_or("(nothing)");
        match i.checked_sub(1).and_then(|p| w.get(p)) {
            Some(prev) if !this.contains('=') && prev.ends_with(':') => {
                format!("{prev} {}", this.trim_end_matches(','))
            }
            _ => this.trim_end_matches(',').to_owned(),
        }
    };
    format!("{} vs {}", word(&a), word(&b))
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_first_difference_names_the_option() {
        assert_eq!(
            super::first_difference("scene=a frame=3 X { spp: 4, seed: 0 }", "scene=a frame=2 X { spp: 4, seed: 0 }"),
            "frame=3 vs frame=2"
        );
        assert_eq!(super::first_difference("X { spp: 4, seed: 0 }", "X { spp: 8, seed: 0 }"), "spp: 4 vs spp: 8");
    }
}
