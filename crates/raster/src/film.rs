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

/// The image being rendered, with its diagnostic layers: the whole image, or the
/// part of it a tile render covers (its *data window*, in OpenEXR's words).
#[derive(Debug, Clone)]
pub struct Film {
    /// Width and height of the pixels held: the data window's size.
    pub width: u32,
    pub height: u32,
    /// Where the data window starts in the full image (`[0, 0]` for a whole frame).
    pub origin: [u32; 2],
    /// The full image's size (OpenEXR's display window), whatever part is held.
    pub display: [u32; 2],
    pub rgba: Vec<[f32; 4]>,
    pub depth: Vec<f32>,
    pub sample_tests: Vec<f32>,
    pub shading: Vec<f32>,
}

impl Film {
    /// The whole `width` x `height` image, cleared.
    #[must_use]
    pub fn new(width: u32, height: u32) -> Self {
        Self::window([width, height], Rect { x0: 0, y0: 0, x1: width as i32, y1: height as i32 })
    }

    /// The part `window` of a `display`-sized image, cleared. `window` is clipped to
    /// the image.
    #[must_use]
    pub fn window(display: [u32; 2], window: Rect) -> Self {
        let x0 = window.x0.clamp(0, display[0] as i32);
        let y0 = window.y0.clamp(0, display[1] as i32);
        let x1 = window.x1.clamp(x0, display[0] as i32);
        let y1 = window.y1.clamp(y0, display[1] as i32);
        let (width, height) = ((x1 - x0) as u32, (y1 - y0) as u32);
        let n = width as usize * height as usize;
        Self {
            width,
            height,
            origin: [x0 as u32, y0 as u32],
            display,
            rgba: vec![[0.0; 4]; n],
            depth: vec![f32::INFINITY; n],
            sample_tests: vec![0.0; n],
            shading: vec![0.0; n],
        }
    }

    /// The data window in full-image pixels.
    #[must_use]
    pub fn rect(&self) -> Rect {
        let [x, y] = self.origin.map(|v| v as i32);
        Rect { x0: x, y0: y, x1: x + self.width as i32, y1: y + self.height as i32 }
    }

    /// Copies the part of a tile inside the data window in. Tiles of distinct buckets
    /// never overlap, so the result does not depend on the order tiles arrive in.
    pub fn write_tile(&mut self, tile: &Tile) {
        let r = tile.rect;
        let own = self.rect();
        let (x0, x1) = (r.x0.max(own.x0), r.x1.min(own.x1));
        if x0 >= x1 {
            return;
        }
        let w = (x1 - x0) as usize;
        for y in r.y0.max(own.y0)..r.y1.min(own.y1) {
            let src = tile.index(x0, y);
            let dst = (y - own.y0) as usize * self.width as usize + (x0 - own.x0) as usize;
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
