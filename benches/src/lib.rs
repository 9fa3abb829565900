//! Benchmarks for streak: see `benches/`, one file per pipeline stage. This library
//! holds what they share.

/// A fixed pseudo-random float in [0, 1) for `index`, from the renderer's own hash
/// (so every bench input is a pure function of its index).
#[must_use]
pub fn unit(index: u64) -> f32 {
    use streak_raster::sampling::{hash, unit};
    unit(hash(0x00be_7c4e, [index as u32, (index >> 32) as u32], 0, 0))
}
