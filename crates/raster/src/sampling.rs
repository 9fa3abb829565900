//! Deterministic space-time sample patterns.
//!
//! Every random number is a pure function of (seed, pixel, sample index, dimension):
//! [`hash`] mixes those four into a pattern key, and Kensler's correlated
//! multi-jittered permutations ("Correlated Multi-Jittered Sampling", Pixar
//! Technical Memo 13-01, 2013) turn (sample index, key) into stratified values.
//!
//! Why this pattern: CMJ keeps both the 2D jittered-grid strata and the 1D
//! projections stratified for any sample count (not only squares), and is
//! evaluated per sample with no tables, so a bucket can generate exactly the
//! samples it needs, in any order, on any thread. Time is a separate dimension: a
//! per-pixel random permutation of `spp` time strata, which keeps times stratified
//! within each pixel and decorrelated from position.

/// Dimensions of the sample vector; each names one independent random stream.
pub mod dim {
    pub const POSITION: u32 = 0;
    pub const POSITION_JITTER_X: u32 = 1;
    pub const POSITION_JITTER_Y: u32 = 2;
    pub const TIME: u32 = 3;
    pub const TIME_JITTER: u32 = 4;
    /// The opacity cutoff of a sample (stochastic transparency).
    pub const OPACITY: u32 = 5;
}

/// A 32-bit finalizer (lowbias32, by Chris Wellons).
#[inline]
#[must_use]
pub fn mix(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

/// A hash of (seed, pixel, sample index, dimension): the key of one random stream.
#[inline]
#[must_use]
pub fn hash(seed: u32, pixel: [u32; 2], sample: u32, dimension: u32) -> u32 {
    let mut h = mix(seed ^ 0x9e37_79b9);
    h = mix(h ^ pixel[0]);
    h = mix(h ^ pixel[1].rotate_left(16));
    h = mix(h ^ sample);
    mix(h ^ dimension.wrapping_add(0x632b_e5ab))
}

/// A float in [0, 1) from a hash.
#[inline]
#[must_use]
pub fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
}

/// Kensler's hashed permutation of `0..len` (len > 0): `permute(i, len, key)` is a
/// bijection on `0..len` for each key.
#[inline]
#[must_use]
pub fn permute(index: u32, len: u32, key: u32) -> u32 {
    if len <= 1 {
        return 0;
    }
    let mut w = len - 1;
    w |= w >> 1;
    w |= w >> 2;
    w |= w >> 4;
    w |= w >> 8;
    w |= w >> 16;
    let mut i = index;
    loop {
        i ^= key;
        i = i.wrapping_mul(0xe170_893d);
        i ^= key >> 16;
        i ^= (i & w) >> 4;
        i ^= key >> 8;
        i = i.wrapping_mul(0x0929_eb3f);
        i ^= key >> 23;
        i ^= (i & w) >> 1;
        i = i.wrapping_mul(1 | (key >> 27));
        i = i.wrapping_mul(0x6935_fa69);
        i ^= (i & w) >> 11;
        i = i.wrapping_mul(0x74dc_b303);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0x9e50_1cc3);
        i ^= (i & w) >> 2;
        i = i.wrapping_mul(0xc860_a3df);
        i &= w;
        i ^= i >> 5;
        if i < len {
            break;
        }
    }
    // A power-of-two length (16 spp, its 4 x 4 strata) needs no division.
    if len.is_power_of_two() { i.wrapping_add(key) & (len - 1) } else { i.wrapping_add(key) % len }
}

/// The sample pattern of one pixel: the per-pixel keys are hashed once, each sample
/// then costs a few mixes and permutations.
#[derive(Debug, Clone, Copy)]
pub struct PixelPattern {
    n: u32,
    columns: u32,
    rows: u32,
    position_key: u32,
    time_key: u32,
    /// `hash(seed, pixel, 0, 0)`: per-sample streams mix the sample index and the
    /// dimension into it.
    pixel_key: u32,
}

impl PixelPattern {
    /// The pattern of `n` samples in `pixel`.
    #[must_use]
    pub fn new(seed: u32, pixel: [u32; 2], n: u32) -> Self {
        let n = n.max(1);
        let columns = ((n as f32).sqrt() as u32).max(1);
        Self {
            n,
            columns,
            rows: n.div_ceil(columns),
            position_key: hash(seed, pixel, 0, dim::POSITION),
            time_key: hash(seed, pixel, 0, dim::TIME),
            pixel_key: hash(seed, pixel, 0, 0),
        }
    }

    /// The random stream of (sample, dimension) in this pixel.
    #[inline]
    fn stream(&self, s: u32, dimension: u32) -> u32 {
        mix(mix(self.pixel_key ^ s) ^ dimension.wrapping_add(0x632b_e5ab))
    }

    /// Position of sample `s` inside the pixel, in [0, 1)^2: correlated
    /// multi-jittered, stratified on the `columns x rows` grid and in both 1D
    /// projections.
    #[inline]
    #[must_use]
    pub fn position(&self, s: u32) -> [f32; 2] {
        let (m, rows) = (self.columns, self.rows);
        let s = permute(s, self.n, self.position_key);
        let (col, row) = (s % m, s / m);
        let sx = permute(col, m, self.position_key ^ 0xa511_e9b3);
        let sy = permute(row, rows, self.position_key ^ 0x63d8_3595);
        let jx = unit(self.stream(s, dim::POSITION_JITTER_X));
        let jy = unit(self.stream(s, dim::POSITION_JITTER_Y));
        let x = (col as f32 + (sy as f32 + jx) / rows as f32) / m as f32;
        let y = (row as f32 + (sx as f32 + jy) / m as f32) / rows as f32;
        [x.min(0.999_999), y.min(0.999_999)]
    }

    /// Every sample's position, shutter fraction and time stratum, in sample order,
    /// into `out` (the same values as [`Self::position`], [`Self::time`] and
    /// [`Self::stratum`], with the column and row permutations computed once per
    /// pixel instead of once per sample).
    pub fn all(&self, out: &mut Vec<([f32; 2], f32, u32)>) {
        let (m, rows) = (self.columns, self.rows);
        let mut column_perm = [0u32; 64];
        let mut row_perm = [0u32; 64];
        if m > 64 || rows > 64 {
            out.extend((0..self.n).map(|s| (self.position(s), self.time(s), self.stratum(s))));
            return;
        }
        for c in 0..m {
            column_perm[c as usize] = permute(c, m, self.position_key ^ 0xa511_e9b3);
        }
        for r in 0..rows {
            row_perm[r as usize] = permute(r, rows, self.position_key ^ 0x63d8_3595);
        }
        let (inv_m, inv_rows, inv_n) = (1.0 / m as f32, 1.0 / rows as f32, 1.0 / self.n as f32);
        for s in 0..self.n {
            let p = permute(s, self.n, self.position_key);
            let (col, row) = (p % m, p / m);
            let jx = unit(self.stream(p, dim::POSITION_JITTER_X));
            let jy = unit(self.stream(p, dim::POSITION_JITTER_Y));
            let x = (col as f32 + (row_perm[row as usize] as f32 + jx) * inv_rows) * inv_m;
            let y = (row as f32 + (column_perm[col as usize] as f32 + jy) * inv_m) * inv_rows;
            let stratum = permute(s, self.n, self.time_key);
            let t = (stratum as f32 + unit(self.stream(s, dim::TIME_JITTER))) * inv_n;
            out.push(([x.min(0.999_999), y.min(0.999_999)], t.min(0.999_999), stratum));
        }
    }

    /// The time stratum of sample `s`: a permutation of `0..n`, so every stratum
    /// `[j / n, (j + 1) / n)` of the shutter holds exactly one sample of the pixel.
    #[inline]
    #[must_use]
    pub fn stratum(&self, s: u32) -> u32 {
        permute(s, self.n, self.time_key)
    }

    /// Shutter fraction of sample `s`: one sample per time stratum, strata permuted
    /// per pixel.
    #[inline]
    #[must_use]
    pub fn time(&self, s: u32) -> f32 {
        let stratum = permute(s, self.n, self.time_key);
        let j = unit(self.stream(s, dim::TIME_JITTER));
        ((stratum as f32 + j) / self.n as f32).min(0.999_999)
    }

    /// The time slice (of `slices`) of sample `s`.
    #[inline]
    #[must_use]
    pub fn slice(&self, s: u32, slices: u32) -> u32 {
        let slices = slices.max(1);
        ((self.time(s) * slices as f32) as u32).min(slices - 1)
    }
}

/// Position of sample `s` of `n` inside pixel `pixel`, in [0, 1)^2.
#[must_use]
pub fn position(seed: u32, pixel: [u32; 2], s: u32, n: u32) -> [f32; 2] {
    PixelPattern::new(seed, pixel, n).position(s)
}

/// Shutter fraction of sample `s` of `n` in `pixel`.
#[must_use]
pub fn time(seed: u32, pixel: [u32; 2], s: u32, n: u32) -> f32 {
    PixelPattern::new(seed, pixel, n).time(s)
}

/// The time slice (of `slices`) that sample `s` of `n` in `pixel` belongs to.
#[must_use]
pub fn slice(seed: u32, pixel: [u32; 2], s: u32, n: u32, slices: u32) -> u32 {
    PixelPattern::new(seed, pixel, n).slice(s, slices)
}

/// The moment (shutter fraction) of slice `k` of `slices`: the slice's centre.
#[must_use]
pub fn slice_time(k: u32, slices: u32) -> f32 {
    (k as f32 + 0.5) / slices.max(1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_bijection() {
        for len in [1u32, 2, 3, 7, 16, 33, 64] {
            for key in [0u32, 1, 0xdead_beef] {
                let mut seen = vec![false; len as usize];
                for i in 0..len {
                    let p = permute(i, len, key) as usize;
                    assert!(!seen[p]);
                    seen[p] = true;
                }
            }
        }
    }

    #[test]
    fn positions_are_stratified_in_both_projections() {
        let n = 16;
        let pts: Vec<[f32; 2]> = (0..n).map(|s| position(7, [3, 9], s, n)).collect();
        for axis in 0..2 {
            let mut strata = vec![0; n as usize];
            for p in &pts {
                strata[(p[axis] * n as f32) as usize] += 1;
            }
            assert!(strata.iter().all(|&c| c == 1), "axis {axis}: {strata:?}");
        }
        // 4x4 grid strata too.
        let mut cells = [0; 16];
        for p in &pts {
            cells[(p[1] * 4.0) as usize * 4 + (p[0] * 4.0) as usize] += 1;
        }
        assert!(cells.iter().all(|&c| c == 1));
    }

    #[test]
    fn times_cover_every_slice_once_when_slices_equal_spp() {
        for pixel in [[0, 0], [5, 1], [100, 37]] {
            let mut hit = [0; 16];
            for s in 0..16 {
                hit[slice(1, pixel, s, 16, 16) as usize] += 1;
            }
            assert!(hit.iter().all(|&c| c == 1), "{pixel:?}: {hit:?}");
        }
    }

    #[test]
    fn the_batch_pattern_equals_the_per_sample_one() {
        for n in [1u32, 3, 16, 17, 64] {
            let pattern = PixelPattern::new(5, [8, 2], n);
            let mut all = Vec::new();
            pattern.all(&mut all);
            for (s, (p, t, j)) in all.iter().enumerate() {
                let (q, u) = (pattern.position(s as u32), pattern.time(s as u32));
                assert!((p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6, "n {n} sample {s}");
                assert!((t - u).abs() < 1e-6);
                assert_eq!(*j, pattern.stratum(s as u32));
            }
        }
    }

    #[test]
    fn pixels_are_decorrelated() {
        let a = position(0, [0, 0], 0, 16);
        let b = position(0, [1, 0], 0, 16);
        let c = position(1, [0, 0], 0, 16);
        assert_ne!(a, b);
        assert_ne!(a, c);
    }
}
