//! The film: the only full-image buffer.

use crate::Rect;

/// Pixels of one bucket, ready to be written into the [`Film`].
#[derive(Debug, Clone, Default)]
pub struct Tile {
    pub rect: Rect,
    pub rgba: Vec<[f32; 4]>,
    /// Nearest depth of the pixel's own samples (`f32::INFINITY` where none hit).
    pub depth: Vec<f32>,
    /// Sample tests made against the pixel's own samples.
    pub sample_tests: Vec<f32>,
    /// Shader evaluations attributed to the pixel.
    pub shading: Vec<f32>,
}

impl Tile {
    /// A cleared tile for `rect` (reusing allocations).
    pub fn reset(&mut self, rect: Rect) {
        let n = rect.area();
        self.rect = rect;
        for v in [&mut self.sample_tests, &mut self.shading] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.rgba.clear();
        self.rgba.resize(n, [0.0; 4]);
        self.depth.clear();
        self.depth.resize(n, f32::INFINITY);
    }

    /// Index of absolute pixel `(x, y)` in this tile.
    #[inline]
    #[must_use]
    pub fn index(&self, x: i32, y: i32) -> usize {
        (y - self.rect.y0) as usize * self.rect.width() as usize + (x - self.rect.x0) as usize
    }
}

/// The image being rendered, with its diagnostic layers.
#[derive(Debug, Clone)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<[f32; 4]>,
    pub depth: Vec<f32>,
    pub sample_tests: Vec<f32>,
    pub shading: Vec<f32>,
}

impl Film {
    #[must_use]
    pub fn new(width: u32, height: u32) -> Self {
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            rgba: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
            sample_tests: vec![0.0; n],
            shading: vec![0.0; n],
        }
    }

    /// Copies a tile's pixels in. Tiles of distinct buckets never overlap, so the
    /// result does not depend on the order tiles arrive in.
    pub fn write_tile(&mut self, tile: &Tile) {
        let r = tile.rect;
        let w = r.width() as usize;
        for y in r.y0..r.y1 {
            let src = (y - r.y0) as usize * w;
            let dst = y as usize * self.width as usize + r.x0 as usize;
            self.rgba[dst..dst + w].copy_from_slice(&tile.rgba[src..src + w]);
            self.depth[dst..dst + w].copy_from_slice(&tile.depth[src..src + w]);
            self.sample_tests[dst..dst + w].copy_from_slice(&tile.sample_tests[src..src + w]);
            self.shading[dst..dst + w].copy_from_slice(&tile.shading[src..src + w]);
        }
    }

    /// Sum of R, G and B over the image.
    #[must_use]
    pub fn energy(&self) -> f64 {
        self.rgba.iter().map(|p| f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2])).sum()
    }
}
