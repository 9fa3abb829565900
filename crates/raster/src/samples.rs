//! The samples of one bucket and their visibility.

use crate::setup::{Hull, LANES, MovingTriangle, SUBPIXEL_SCALE, TriangleSetup};

/// The largest sub-pixel offset of a sample inside its pixel.
const SUBPIXEL_MAX: i32 = (1 << crate::SUBPIXEL_BITS) - 1;
use crate::{Filter, Rect, Tile, sampling};
use glam::{Vec3, Vec4};

/// Samples gathered for testing by [`SampleSet::rasterize_moving_group`]: each
/// sample's index and its pixel's.
struct Gathered {
    sample: [u32; Gathered::CAPACITY],
    pixel: [u32; Gathered::CAPACITY],
    len: usize,
}

impl Gathered {
    /// Samples held before they are tested: a multiple of [`LANES`].
    const CAPACITY: usize = 8 * LANES;

    /// Writes the sample always, and keeps it (counts it) when `keep`: no branch on
    /// `keep`.
    #[inline]
    fn push(&mut self, sample: u32, pixel: u32, keep: bool) {
        self.sample[self.len] = sample;
        self.pixel[self.len] = pixel;
        self.len += usize::from(keep);
    }

    #[inline]
    fn full(&self) -> bool {
        self.len == Self::CAPACITY
    }
}

impl Default for Gathered {
    fn default() -> Self {
        Self { sample: [0; Self::CAPACITY], pixel: [0; Self::CAPACITY], len: 0 }
    }
}

/// The space-time samples of a pixel region (a bucket plus its filter margin).
///
/// Samples are stored pixel by pixel (row-major in the region), `spp` per pixel,
/// sorted by time inside each pixel: the sample stored at offset `j` of its pixel is
/// the one of time stratum `j`, with its time in `[j / spp, (j + 1) / spp)`. So "all
/// samples of a pixel" (for filtering), "the samples of slice k" and "the samples
/// of a time interval" (for rasterizing a triangle instance) are contiguous ranges,
/// the last found without a search.
#[derive(Debug, Clone, Default)]
pub struct SampleSet {
    region: Rect,
    spp: u32,
    slices: u32,
    /// Fixed-point raster positions.
    x: Vec<i32>,
    y: Vec<i32>,
    /// Time slice of each sample.
    slice: Vec<u16>,
    /// Each sample's own time as a shutter fraction, in [0, 1): the moment at which
    /// it sees moving triangles.
    time: Vec<f32>,
    /// Each sample's opacity cutoff in [0, 1): it sees a surface of opacity `o`
    /// where `o` exceeds the cutoff, so a surface of opacity `o` covers that share of
    /// the samples (stochastic transparency), a hash of (seed, pixel, sample).
    cutoff: Vec<f32>,
    /// Per pixel, `slices + 1` offsets (relative to the pixel's first sample).
    slice_start: Vec<u16>,
    /// Per pixel, the storage offset of each sample in sample-index order: filtering
    /// sums in this order, so the image does not depend on how samples are grouped
    /// into slices (zero motion renders exactly like no motion).
    in_order: Vec<u16>,
}

/// A moving triangle to rasterize, with the bucket-local index its hits record and
/// an optional coverage test (see [`SampleSet::rasterize_mapped_where`]).
#[derive(Clone, Copy)]
pub struct Moving<'a> {
    pub moving: &'a MovingTriangle,
    pub triangle: u32,
    pub coverage: Option<&'a dyn Fn(Vec3, f32) -> bool>,
}

impl std::fmt::Debug for Moving<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Moving")
            .field("moving", self.moving)
            .field("triangle", &self.triangle)
            .field("coverage", &self.coverage.is_some())
            .finish()
    }
}

impl SampleSet {
    /// Generates the samples of `region` (reusing this set's allocations).
    pub fn generate(&mut self, region: Rect, spp: u32, slices: u32, seed: u32) {
        let spp = spp.clamp(1, u32::from(u16::MAX));
        let slices = slices.clamp(1, u32::from(u16::MAX) - 1);
        self.region = region;
        self.spp = spp;
        self.slices = slices;
        let n = region.area() * spp as usize;
        // Sized once; every entry is written below, pixel by pixel.
        for v in [&mut self.x, &mut self.y] {
            v.clear();
            v.resize(n, 0);
        }
        for v in [&mut self.time, &mut self.cutoff] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.slice.clear();
        self.slice.resize(n, 0);
        self.slice_start.clear();
        self.in_order.clear();
        self.in_order.reserve(n);
        self.slice_start.reserve(region.area() * (slices as usize + 1));
        let mut first = 0;
        let mut pattern_samples: Vec<([f32; 2], f32, u32)> = Vec::with_capacity(spp as usize);
        let mut counts = vec![0u16; slices as usize + 1];
        for py in region.y0..region.y1 {
            for px in region.x0..region.x1 {
                let pattern = sampling::PixelPattern::new(seed, [px as u32, py as u32], spp);
                pattern_samples.clear();
                pattern.all(&mut pattern_samples);
                // Slice boundaries in the time-sorted order.
                counts.fill(0);
                let slice_of = |t: f32| ((t * slices as f32) as u32).min(slices - 1) as usize;
                for &(_, t, _) in &pattern_samples {
                    counts[slice_of(t) + 1] += 1;
                }
                for k in 0..slices as usize {
                    counts[k + 1] += counts[k];
                }
                self.slice_start.extend_from_slice(&counts);
                for (s, &([fx, fy], t, j)) in pattern_samples.iter().enumerate() {
                    // Stored at its time stratum: sorted by time, hence by slice.
                    let j = j as usize;
                    self.in_order.push(j as u16);
                    let i = first + j;
                    // Pixel and sub-pixel offset combined in integers: `px as f32 + fx`
                    // can round up to the next pixel's edge for large `px`.
                    let sub = |f: f32| ((f * SUBPIXEL_SCALE) as i32).min(SUBPIXEL_MAX);
                    self.x[i] = (px << crate::SUBPIXEL_BITS) + sub(fx);
                    self.y[i] = (py << crate::SUBPIXEL_BITS) + sub(fy);
                    self.slice[i] = slice_of(t) as u16;
                    self.time[i] = t;
                    let key = sampling::hash(seed, [px as u32, py as u32], s as u32, sampling::dim::OPACITY);
                    self.cutoff[i] = sampling::unit(key);
                }
                first += spp as usize;
            }
        }
    }

    #[must_use]
    pub fn region(&self) -> Rect {
        self.region
    }

    #[must_use]
    pub fn spp(&self) -> u32 {
        self.spp
    }

    #[must_use]
    pub fn slices(&self) -> u32 {
        self.slices
    }

    #[must_use]
    pub fn len(&self) -> usize {
        self.x.len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Region-local index of pixel `(px, py)` (absolute pixel coordinates inside the region).
    #[inline]
    #[must_use]
    pub fn pixel_index(&self, px: i32, py: i32) -> usize {
        (py - self.region.y0) as usize * self.region.width() as usize + (px - self.region.x0) as usize
    }

    /// The samples of region pixel `p`.
    #[inline]
    #[must_use]
    pub fn pixel_samples(&self, p: usize) -> std::ops::Range<usize> {
        let s = self.spp as usize;
        p * s..(p + 1) * s
    }

    /// The samples of slice `k` in region pixel `p`.
    #[inline]
    #[must_use]
    pub fn slice_samples(&self, p: usize, k: u32) -> std::ops::Range<usize> {
        let base = p * (self.slices as usize + 1) + k as usize;
        let first = p * self.spp as usize;
        first + self.slice_start[base] as usize..first + self.slice_start[base + 1] as usize
    }

    /// Time slice of sample `i`.
    #[inline]
    #[must_use]
    pub fn slice_of(&self, i: usize) -> u32 {
        u32::from(self.slice[i])
    }

    /// Shutter fraction of sample `i`: its own time, in [0, 1).
    #[inline]
    #[must_use]
    pub fn time(&self, i: usize) -> f32 {
        self.time[i]
    }

    /// Raster position of sample `i`, in pixels.
    #[inline]
    #[must_use]
    pub fn position(&self, i: usize) -> [f32; 2] {
        [self.x[i] as f32 / SUBPIXEL_SCALE, self.y[i] as f32 / SUBPIXEL_SCALE]
    }

    /// Tests every slice-`k` sample inside `setup`'s bounds and keeps the nearest hit.
    /// Returns the number of sample tests made; `tests_per_pixel` (one counter per
    /// region pixel) is incremented per test.
    pub fn rasterize(
        &self,
        setup: &TriangleSetup,
        slice: u32,
        triangle: u32,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        self.rasterize_mapped(setup, Some(slice), triangle, None, visibility, tests_per_pixel)
    }

    /// [`Self::rasterize`] for a piece of a triangle (after clipping): `to_triangle`
    /// maps the piece's barycentrics to the whole triangle's, which is what the
    /// visibility records. `slice: None` tests the samples of every slice: a
    /// triangle that does not move during the shutter is one instance for all of
    /// them.
    pub fn rasterize_mapped(
        &self,
        setup: &TriangleSetup,
        slice: Option<u32>,
        triangle: u32,
        to_triangle: Option<glam::Mat3>,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        self.rasterize_mapped_where(setup, slice, triangle, to_triangle, None, visibility, tests_per_pixel)
    }

    /// [`Self::rasterize_mapped`], a hit nearer than the sample's current one kept
    /// only where `coverage` (when given) accepts it, asked with the whole
    /// triangle's barycentrics and the sample's opacity cutoff in [0, 1) (a hash of
    /// seed, pixel and sample): cutouts and textured opacity, which the caller
    /// evaluates. It applies on top of the setup's corner opacities.
    #[expect(clippy::too_many_arguments, reason = "rasterize_mapped's arguments and the coverage test")]
    pub fn rasterize_mapped_where(
        &self,
        setup: &TriangleSetup,
        slice: Option<u32>,
        triangle: u32,
        to_triangle: Option<glam::Mat3>,
        coverage: Option<&dyn Fn(Vec3, f32) -> bool>,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        let r = self.region;
        let shift = crate::SUBPIXEL_BITS;
        // Pixels whose samples may lie in the fixed-point bounding box.
        let px0 = ((setup.min[0] >> shift) as i32).max(r.x0);
        let py0 = ((setup.min[1] >> shift) as i32).max(r.y0);
        let px1 = ((setup.max[0] >> shift) as i32).min(r.x1 - 1);
        let py1 = ((setup.max[1] >> shift) as i32).min(r.y1 - 1);
        let mut tests = 0u64;
        for py in py0..=py1 {
            // Only the pixels the triangle can reach in this row, not its whole box:
            // for long thin triangles (hair) that halves the tests.
            // Boxes up to 3 pixels wide are tested whole: the span costs more than it saves.
            let (sx0, sx1) = if px1 - px0 >= 3 {
                let row = i64::from(py) << shift;
                let Some((x0, x1)) = setup.row_span(row, row + (1 << shift) - 1) else { continue };
                (((x0 >> shift) as i32).max(px0), ((x1 >> shift) as i32).min(px1))
            } else {
                (px0, px1)
            };
            for px in sx0..=sx1 {
                let p = self.pixel_index(px, py);
                let range = match slice {
                    Some(k) => self.slice_samples(p, k),
                    None => self.pixel_samples(p),
                };
                tests_per_pixel[p] = tests_per_pixel[p].saturating_add(range.len() as u32);
                tests += range.len() as u64;
                let xs = &self.x[range.clone()];
                let ys = &self.y[range.clone()];
                let depth = &mut visibility.depth[range.clone()];
                for (j, (&x, &y)) in xs.iter().zip(ys).enumerate() {
                    if let Some(hit) = setup.test(i64::from(x), i64::from(y))
                        && hit.depth < depth[j]
                    {
                        let b = match &to_triangle {
                            Some(m) => *m * hit.barycentrics,
                            None => hit.barycentrics,
                        };
                        let cutoff = self.cutoff[range.start + j];
                        if !crate::opaque_at(setup.opacity.as_ref(), b, cutoff)
                            || coverage.is_some_and(|c| !c(b, cutoff))
                        {
                            continue;
                        }
                        depth[j] = hit.depth;
                        visibility.triangle[range.start + j] = triangle;
                        visibility.barycentrics[range.start + j] = b;
                    }
                }
            }
        }
        tests
    }

    /// Tests every sample of `moving`'s time interval inside its swept bounds against
    /// the triangle as it is at the sample's own time, and keeps the nearest hit;
    /// samples whose current hit is nearer than anything the instance reaches are
    /// not tested (nor counted).
    /// Each pixel tests only the samples whose times lie in the interval in which the
    /// triangle's box reaches the pixel. Returns the number of sample tests made.
    pub fn rasterize_moving(
        &self,
        moving: &MovingTriangle,
        triangle: u32,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        self.rasterize_moving_where(moving, triangle, None, visibility, tests_per_pixel)
    }

    /// [`Self::rasterize_moving`] with a `coverage` test, as
    /// [`Self::rasterize_mapped_where`].
    pub fn rasterize_moving_where(
        &self,
        moving: &MovingTriangle,
        triangle: u32,
        coverage: Option<&dyn Fn(Vec3, f32) -> bool>,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        self.rasterize_moving_group(&[Moving { moving, triangle, coverage }], visibility, tests_per_pixel)
    }

    /// [`Self::rasterize_moving_where`] for triangles moving together over one
    /// interval (the two of a ribbon piece or of a quad): their pixels are visited,
    /// and each pixel's time interval and samples found, once for all of them, from
    /// the box they sweep together; each sample is then tested against each of them.
    /// Hits are those of rasterizing them one after the other (in `group` order,
    /// which decides only between hits at exactly equal depth). A group whose
    /// intervals differ, or of more than two, is rasterized one by one.
    pub fn rasterize_moving_group(
        &self,
        group: &[Moving<'_>],
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        let swept = match group {
            [] => return 0,
            [one] => Some(one.moving.swept),
            [a, b] => a.moving.swept.union(&b.moving.swept),
            _ => None,
        };
        let Some(swept) = swept else {
            return group
                .iter()
                .map(|m| self.rasterize_moving_group(std::slice::from_ref(m), visibility, tests_per_pixel))
                .sum();
        };
        let r = self.region;
        let shift = crate::SUBPIXEL_BITS;
        let px0 = ((swept.min[0] >> shift) as i32).max(r.x0);
        let py0 = ((swept.min[1] >> shift) as i32).max(r.y0);
        let px1 = ((swept.max[0] >> shift) as i32).min(r.x1 - 1);
        let py1 = ((swept.max[1] >> shift) as i32).min(r.y1 - 1);
        let n = self.spp as f32;
        let last_f = (self.spp - 1) as f32;
        let mut tests = 0u64;
        if visibility.far.len() != r.area() {
            visibility.far.clear();
            visibility.far.resize(r.area(), f32::INFINITY);
        }
        // Row spans pay for boxes of several rows and columns: from 7 x 5 pixels (on
        // `fur_ball_20k`, with 4-px hair pieces, 5% less geometry time than from 5 x 4,
        // and no change on `fixtures/fur.usdc`).
        let spans = px1 - px0 >= 6 && py1 - py0 >= 4;
        let hull = spans.then(|| {
            let mut ends = [[0i64; 2]; Hull::MAX_POINTS];
            for (e, m) in ends.chunks_exact_mut(6).zip(group) {
                e.copy_from_slice(m.moving.ends());
            }
            Hull::of(&ends[..6 * group.len()], swept.min, swept.max)
        });
        let (dur, one) = (swept.t1 - swept.t0, (1i64 << shift) - 1);
        // Samples that may see a member (in the pixel's interval, the instance's, and
        // not already nearer than all of it) are gathered without branching on their
        // times, which are random, and tested `LANES` at a time. Each sample is
        // gathered once and only its own test changes its depth, so the hits are
        // those of testing them where they are found.
        let mut gathered = Gathered::default();
        // (Half-open ranges and slices: inclusive ranges and indexed reads cost a
        // fifth of this loop's instructions in `callgrind`.)
        for py in py0..py1 + 1 {
            let row = i64::from(py) << shift;
            // When the box reaches the row, then (per pixel) the pixel: the edge
            // functions decide per sample.
            let (yl, yh) = swept.axis_times(1, row as f32, (row + one) as f32, 0.0, dur);
            if yl > yh {
                continue;
            }
            let (sx0, sx1) = if let Some(hull) = &hull {
                let Some((x0, x1)) = hull.row_span(row, row + one) else { continue };
                (((x0 >> shift) as i32).max(px0), ((x1 >> shift) as i32).min(px1))
            } else {
                (px0, px1)
            };
            for px in sx0..sx1 + 1 {
                let p = self.pixel_index(px, py);
                // Every sample of the pixel already nearer: nothing to do here.
                if visibility.far[p] <= swept.near {
                    continue;
                }
                let col = i64::from(px) << shift;
                let (l, h) = swept.axis_times(0, col as f32, (col + one) as f32, yl, yh);
                if l > h {
                    continue;
                }
                // Rounding of the bounds: a millionth of the shutter either side.
                let (ta, tb) = (swept.t0 + l - 1e-6, swept.t0 + h + 1e-6);
                // The strata of [ta, tb] (sample j has its time in [j / n, (j + 1) / n)).
                // (Clamped with plain comparisons, which map NaN as `max`, `min`
                // and `as` do, and are fewer instructions.)
                let clamp = |v: f32| {
                    let v = if v > 0.0 { v } else { 0.0 };
                    // (Through `i32`: the saturating conversion to `usize` is ten
                    // times the instructions.)
                    (if v < last_f { v } else { last_f }) as i32 as usize
                };
                let (j0, j1) = (clamp(ta * n), clamp(tb * n));
                let first = p * self.spp as usize;
                let ta = if ta > swept.t0 { ta } else { swept.t0 };
                let tb = if tb < swept.t1 { tb } else { swept.t1 };
                // (`ta <= tb`, so `j0 <= j1`.)
                let (start, end) = (first + j0, first + j1 + 1);
                // Inside the pixel's interval and the instance's (half-open), and not
                // already nearer than every member (early depth rejection, exact).
                let keep = |i: usize, depth: &[f32]| {
                    let t = self.time[i];
                    (t >= ta) & (t <= tb) & (t < swept.t1) & (depth[i] > swept.near)
                };
                // Room for all of them first: then they are gathered without a
                // test per sample (hits do not depend on where a batch ends).
                if gathered.len + (end - start) > Gathered::CAPACITY {
                    tests += self.test_gathered(group, &mut gathered, visibility, tests_per_pixel);
                }
                if end - start > Gathered::CAPACITY {
                    // More strata than a batch holds (thousands of samples per
                    // pixel): a batch at a time.
                    for i in start..end {
                        gathered.push(i as u32, p as u32, keep(i, &visibility.depth));
                        if gathered.full() {
                            tests += self.test_gathered(group, &mut gathered, visibility, tests_per_pixel);
                        }
                    }
                    continue;
                }
                for i in start..end {
                    gathered.push(i as u32, p as u32, keep(i, &visibility.depth));
                }
            }
        }
        tests + self.test_gathered(group, &mut gathered, visibility, tests_per_pixel)
    }

    /// Tests the `gathered` samples against each member of `group`, `LANES` at a
    /// time, in order (each sample against the members in group order), keeping the
    /// nearest opaque hits; empties `gathered` and returns the tests made.
    fn test_gathered(
        &self,
        group: &[Moving<'_>],
        gathered: &mut Gathered,
        visibility: &mut Visibility,
        tests_per_pixel: &mut [u32],
    ) -> u64 {
        let mut tests = 0u64;
        let len = gathered.len;
        gathered.len = 0;
        let mut start = 0;
        while start < len {
            let n = (len - start).min(LANES);
            let at = |l: usize| gathered.sample[start + l.min(n - 1)] as usize;
            let x: [i32; LANES] = std::array::from_fn(|l| self.x[at(l)]);
            let y: [i32; LANES] = std::array::from_fn(|l| self.y[at(l)]);
            let t: [f32; LANES] = std::array::from_fn(|l| self.time[at(l)]);
            let mut won = 0u32;
            for m in group {
                // Current depths: an earlier member may have won some.
                let mut active = 0u32;
                for l in 0..n {
                    active |= u32::from(visibility.depth[at(l)] > m.moving.swept.near) << l;
                }
                if active == 0 {
                    continue;
                }
                tests += u64::from(active.count_ones());
                let mut todo = active;
                while todo != 0 {
                    let l = todo.trailing_zeros() as usize;
                    todo &= todo - 1;
                    let p = gathered.pixel[start + l] as usize;
                    tests_per_pixel[p] = tests_per_pixel[p].saturating_add(1);
                }
                m.moving.test_lanes(&x, &y, &t, active, |l, hit| {
                    let i = at(l);
                    let keep = hit.depth < visibility.depth[i]
                        && crate::opaque_at(m.moving.opacity.as_ref(), hit.barycentrics, self.cutoff[i])
                        && m.coverage.is_none_or(|c| c(hit.barycentrics, self.cutoff[i]));
                    if keep {
                        visibility.depth[i] = hit.depth;
                        visibility.triangle[i] = m.triangle;
                        visibility.barycentrics[i] = hit.barycentrics;
                        won |= 1 << l;
                    }
                });
            }
            // The pixels that won a sample: their farthest depth again.
            let mut last = usize::MAX;
            while won != 0 {
                let l = won.trailing_zeros() as usize;
                won &= won - 1;
                let p = gathered.pixel[start + l] as usize;
                if p != last {
                    last = p;
                    let samples = &visibility.depth[self.pixel_samples(p)];
                    visibility.far[p] = samples.iter().fold(0.0f32, |m, &d| m.max(d));
                }
            }
            start += n;
        }
        tests
    }

    /// Whether every sample of the time slices `slices`, in the pixels of the region
    /// that the raster box `lo..hi` (pixels) touches, is nearer than `near` already
    /// (a pixel whose samples all are, by [`Visibility::far`], needs no look at
    /// them): then a triangle instance there, over those slices' times and no nearer
    /// than `near`, cannot win a sample. Boxes of more than 256 pixels are not
    /// checked (false).
    #[must_use]
    pub fn occluded_during(
        &self,
        visibility: &Visibility,
        lo: [f32; 2],
        hi: [f32; 2],
        near: f32,
        slices: std::ops::Range<u32>,
    ) -> bool {
        let r = self.region;
        if !(lo[0] <= hi[0] && lo[1] <= hi[1]) {
            return false;
        }
        // Before the first moving triangle the farthest depths are not kept (still
        // triangles do not keep them): every pixel's samples are read.
        let far = |p: usize| visibility.far.get(p).copied().unwrap_or(f32::INFINITY);
        let x0 = (lo[0].floor() as i32).max(r.x0);
        let y0 = (lo[1].floor() as i32).max(r.y0);
        let x1 = (hi[0].floor() as i32).min(r.x1 - 1);
        let y1 = (hi[1].floor() as i32).min(r.y1 - 1);
        if x1 < x0 || y1 < y0 || (x1 - x0 + 1) * (y1 - y0 + 1) > 256 {
            return false;
        }
        let (first, end) = (slices.start.min(self.slices), slices.end.min(self.slices));
        // (Half-open ranges: an inclusive range's iterator costs more per step.)
        (y0..y1 + 1).all(|py| {
            (x0..x1 + 1).all(|px| {
                let p = self.pixel_index(px, py);
                if far(p) <= near {
                    return true;
                }
                let base = p * (self.slices as usize + 1);
                let at = p * self.spp as usize;
                let samples = at + self.slice_start[base + first as usize] as usize
                    ..at + self.slice_start[base + end as usize] as usize;
                visibility.depth[samples].iter().all(|&d| d <= near)
            })
        })
    }

    /// Filters per-sample `colors` (RGB and coverage in A) into the pixels of `rect`
    /// (which must lie inside the region shrunk by the filter margin, or at the image
    /// border), writing `tile.rgba`.
    pub fn reconstruct(&self, colors: &[Vec4], filter: &Filter, tile: &mut Tile) {
        let rect = tile.rect;
        let r = self.region;
        let margin = filter.margin();
        for py in rect.y0..rect.y1 {
            for px in rect.x0..rect.x1 {
                let (cx, cy) = (px as f32 + 0.5, py as f32 + 0.5);
                let mut sum = Vec4::ZERO;
                let mut weight = 0.0f32;
                for qy in (py - margin).max(r.y0)..=(py + margin).min(r.y1 - 1) {
                    for qx in (px - margin).max(r.x0)..=(px + margin).min(r.x1 - 1) {
                        let q = self.pixel_index(qx, qy);
                        let first = q * self.spp as usize;
                        for &offset in &self.in_order[self.pixel_samples(q)] {
                            let i = first + offset as usize;
                            let [sx, sy] = self.position(i);
                            let w = filter.eval(sx - cx, sy - cy);
                            if w != 0.0 {
                                sum += w * colors[i];
                                weight += w;
                            }
                        }
                    }
                }
                let out = if weight > 0.0 { sum / weight } else { Vec4::ZERO };
                let t = tile.index(px, py);
                tile.rgba[t] = out.to_array();
            }
        }
    }
}

/// What each sample of a [`SampleSet`] sees: the nearest triangle (bucket-local
/// index), its perspective-correct barycentrics and depth.
#[derive(Debug, Clone, Default)]
pub struct Visibility {
    pub depth: Vec<f32>,
    /// Per region pixel, at least the farthest depth of its samples (infinite while
    /// one sees nothing): a triangle that comes no nearer cannot win any of them.
    /// Kept by [`SampleSet::rasterize_moving`]; never below the true value.
    pub far: Vec<f32>,
    pub triangle: Vec<u32>,
    pub barycentrics: Vec<Vec3>,
}

impl Visibility {
    /// No triangle.
    pub const NONE: u32 = u32::MAX;

    /// Clears to `len` empty samples (reusing allocations).
    pub fn reset(&mut self, len: usize) {
        self.depth.clear();
        self.depth.resize(len, f32::INFINITY);
        self.far.clear();
        self.triangle.clear();
        self.triangle.resize(len, Self::NONE);
        self.barycentrics.clear();
        self.barycentrics.resize(len, Vec3::ZERO);
    }

    #[inline]
    #[must_use]
    pub fn is_hit(&self, i: usize) -> bool {
        self.triangle[i] != Self::NONE
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slices_partition_each_pixel() {
        let mut s = SampleSet::default();
        let region = Rect { x0: 3, y0: 4, x1: 9, y1: 7 };
        for (spp, slices) in [(16, 16), (16, 4), (9, 5), (4, 1), (3, 8)] {
            s.generate(region, spp, slices, 11);
            assert_eq!(s.len(), region.area() * spp as usize);
            for p in 0..region.area() {
                let mut count = 0;
                for k in 0..slices {
                    for i in s.slice_samples(p, k) {
                        assert_eq!(s.slice_of(i), k);
                        count += 1;
                    }
                }
                assert_eq!(count, spp as usize);
            }
        }
    }

    #[test]
    fn samples_stay_inside_their_pixel_far_from_the_origin() {
        let mut s = SampleSet::default();
        let region = Rect { x0: 16380, y0: 9000, x1: 16384, y1: 9004 };
        s.generate(region, 64, 8, 5);
        for py in region.y0..region.y1 {
            for px in region.x0..region.x1 {
                for i in s.pixel_samples(s.pixel_index(px, py)) {
                    let [x, y] = s.position(i);
                    assert!(x >= px as f32 && x < (px + 1) as f32 && y >= py as f32 && y < (py + 1) as f32);
                }
            }
        }
    }

    #[test]
    fn occlusion_during_slices_looks_only_at_their_samples() {
        let mut samples = SampleSet::default();
        let region = Rect { x0: 0, y0: 0, x1: 4, y1: 4 };
        samples.generate(region, 8, 4, 9);
        let mut visibility = Visibility::default();
        visibility.reset(samples.len());
        visibility.far.resize(region.area(), f32::INFINITY);
        // Slices 1 and 2 of pixels (1..=2, 1..=2) seen at depth 1, the rest at 3.
        for p in 0..region.area() {
            for i in samples.pixel_samples(p) {
                visibility.depth[i] = 3.0;
            }
            for k in 1..3 {
                for i in samples.slice_samples(p, k) {
                    visibility.depth[i] = 1.0;
                }
            }
        }
        let (lo, hi) = ([1.2, 1.5], [2.9, 2.1]);
        assert!(samples.occluded_during(&visibility, lo, hi, 2.0, 1..3));
        assert!(samples.occluded_during(&visibility, lo, hi, 2.0, 2..3));
        // A slice whose samples are farther, or a nearer instance: not occluded.
        assert!(!samples.occluded_during(&visibility, lo, hi, 2.0, 0..3));
        assert!(!samples.occluded_during(&visibility, lo, hi, 2.0, 1..4));
        assert!(!samples.occluded_during(&visibility, lo, hi, 0.5, 1..3));
        // One farther sample in one pixel of the box is enough.
        let i = samples.slice_samples(samples.pixel_index(2, 2), 2).start;
        visibility.depth[i] = 5.0;
        assert!(!samples.occluded_during(&visibility, lo, hi, 2.0, 1..3));
        assert!(samples.occluded_during(&visibility, [1.2, 1.5], [1.9, 2.1], 2.0, 1..3));
        // Every sample nearer (by `far`): occluded whatever the slices.
        for p in 0..region.area() {
            visibility.far[p] = 1.5;
        }
        assert!(samples.occluded_during(&visibility, lo, hi, 2.0, 0..4));
    }

    #[test]
    fn samples_do_not_depend_on_the_region() {
        let mut a = SampleSet::default();
        let mut b = SampleSet::default();
        a.generate(Rect { x0: 0, y0: 0, x1: 8, y1: 8 }, 8, 4, 3);
        b.generate(Rect { x0: 4, y0: 2, x1: 6, y1: 5 }, 8, 4, 3);
        let pa = a.pixel_index(5, 3);
        let pb = b.pixel_index(5, 3);
        for (i, j) in a.pixel_samples(pa).zip(b.pixel_samples(pb)) {
            assert_eq!(a.position(i), b.position(j));
            assert_eq!(a.slice_of(i), b.slice_of(j));
        }
    }
}
