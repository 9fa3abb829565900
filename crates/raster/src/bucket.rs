//! The bucket grid.

/// A pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Rect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl Rect {
    #[must_use]
    pub fn width(&self) -> i32 {
        (self.x1 - self.x0).max(0)
    }

    #[must_use]
    pub fn height(&self) -> i32 {
        (self.y1 - self.y0).max(0)
    }

    #[must_use]
    pub fn area(&self) -> usize {
        self.width() as usize * self.height() as usize
    }

    /// Grown by `margin` pixels on every side, then clipped to `bounds`.
    #[must_use]
    pub fn padded(&self, margin: i32, bounds: Rect) -> Rect {
        Rect {
            x0: (self.x0 - margin).max(bounds.x0),
            y0: (self.y0 - margin).max(bounds.y0),
            x1: (self.x1 + margin).min(bounds.x1),
            y1: (self.y1 + margin).min(bounds.y1),
        }
    }

    #[must_use]
    pub fn contains(&self, x: i32, y: i32) -> bool {
        x >= self.x0 && x < self.x1 && y >= self.y0 && y < self.y1
    }
}

/// One bucket: its index in scanline order and its pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bucket {
    pub index: usize,
    pub rect: Rect,
}

/// The image cut into `size` x `size` buckets (smaller at the right and bottom).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BucketGrid {
    pub width: u32,
    pub height: u32,
    pub size: u32,
}

impl BucketGrid {
    /// # Panics
    /// Never: a zero size is treated as 1.
    #[must_use]
    pub fn new(width: u32, height: u32, size: u32) -> Self {
        Self { width, height, size: size.max(1) }
    }

    #[must_use]
    pub fn columns(&self) -> u32 {
        self.width.div_ceil(self.size)
    }

    #[must_use]
    pub fn rows(&self) -> u32 {
        self.height.div_ceil(self.size)
    }

    #[must_use]
    pub fn len(&self) -> usize {
        self.columns() as usize * self.rows() as usize
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The whole image.
    #[must_use]
    pub fn image(&self) -> Rect {
        Rect { x0: 0, y0: 0, x1: self.width as i32, y1: self.height as i32 }
    }

    /// Bucket `index` (scanline order).
    #[must_use]
    pub fn bucket(&self, index: usize) -> Bucket {
        let cols = self.columns().max(1) as usize;
        let (bx, by) = ((index % cols) as u32, (index / cols) as u32);
        let x0 = bx * self.size;
        let y0 = by * self.size;
        Bucket {
            index,
            rect: Rect {
                x0: x0 as i32,
                y0: y0 as i32,
                x1: (x0 + self.size).min(self.width) as i32,
                y1: (y0 + self.size).min(self.height) as i32,
            },
        }
    }

    /// Part `part` (from 0) of the image cut into `parts` bands of whole bucket rows,
    /// as even as the rows allow (sizes differ by at most one row): the pixels a tile
    /// render of that part covers. `None` unless `part < parts <= rows()`.
    #[must_use]
    pub fn band(&self, part: u32, parts: u32) -> Option<Rect> {
        let rows = self.rows();
        if parts == 0 || part >= parts || parts > rows {
            return None;
        }
        let row = |k: u32| (u64::from(k) * u64::from(rows) / u64::from(parts)) as u32;
        let (r0, r1) = (row(part), row(part + 1));
        Some(Rect {
            x0: 0,
            y0: (r0 * self.size) as i32,
            x1: self.width as i32,
            y1: (r1 * self.size).min(self.height) as i32,
        })
    }

    /// The range of bucket columns and rows overlapping the raster-space box
    /// `[min, max]` (inclusive), or `None` when it misses the image.
    #[must_use]
    pub fn overlapping(
        &self,
        min: glam::Vec2,
        max: glam::Vec2,
    ) -> Option<(std::ops::Range<u32>, std::ops::Range<u32>)> {
        if !(min.x < self.width as f32 && min.y < self.height as f32 && max.x >= 0.0 && max.y >= 0.0) {
            return None;
        }
        let s = self.size as f32;
        let c0 = (min.x.max(0.0) / s) as u32;
        let r0 = (min.y.max(0.0) / s) as u32;
        let c1 = ((max.x / s) as u32).saturating_add(1).min(self.columns());
        let r1 = ((max.y / s) as u32).saturating_add(1).min(self.rows());
        Some((c0..c1, r0..r1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cut_the_image_into_whole_bucket_rows_once() {
        let g = BucketGrid::new(70, 75, 16); // 5 bucket rows, the last 11 px high
        for parts in 1..=5 {
            let bands: Vec<Rect> = (0..parts).map(|p| g.band(p, parts).expect("a band")).collect();
            assert_eq!(bands[0].y0, 0);
            assert_eq!(bands.last().map(|b| b.y1), Some(75));
            for pair in bands.windows(2) {
                assert_eq!(pair[0].y1, pair[1].y0, "bands are contiguous");
            }
            for b in &bands {
                assert_eq!((b.x0, b.x1), (0, 70));
                assert_eq!(b.y0 % 16, 0, "bands start on a bucket row");
                let rows = (b.height() as u32).div_ceil(16);
                assert!(rows == 5 / parts || rows == 5 / parts + 1, "{parts} parts: {b:?}");
            }
        }
        assert_eq!(g.band(0, 6), None, "more parts than bucket rows");
        assert_eq!(g.band(3, 3), None);
        assert_eq!(g.band(0, 0), None);
    }

    #[test]
    fn buckets_tile_the_image_once() {
        let g = BucketGrid::new(70, 33, 16);
        assert_eq!(g.len(), 5 * 3);
        let mut covered = vec![0u8; 70 * 33];
        for i in 0..g.len() {
            let r = g.bucket(i).rect;
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    covered[(y * 70 + x) as usize] += 1;
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
    }

    #[test]
    fn overlap_ranges_are_clipped() {
        let g = BucketGrid::new(64, 64, 16);
        let (c, r) = g.overlapping(glam::Vec2::new(-5.0, 15.5), glam::Vec2::new(16.0, 100.0)).expect("overlaps");
        assert_eq!((c, r), (0..2, 0..4));
        assert!(g.overlapping(glam::Vec2::new(64.0, 0.0), glam::Vec2::new(70.0, 1.0)).is_none());
        let huge = g.overlapping(glam::Vec2::new(10.0, 10.0), glam::Vec2::splat(1e30)).expect("overlaps");
        assert_eq!(huge, (0..4, 0..4));
    }
}
