//! The crate's error type.

/// Errors building a trajectory from sample data.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// Sample times are not finite and strictly increasing.
    UnorderedTimes,
    /// Sample arrays disagree in length.
    LengthMismatch {
        /// The length every array should have.
        expected: usize,
        /// The length one array has.
        found: usize,
    },
    /// No samples at all.
    Empty,
    /// A sample value (position, velocity, acceleration or op value) is NaN or infinite.
    NonFinite {
        /// The time sample holding the value.
        sample: usize,
        /// The value's index inside that sample (the point index; 0 for an op).
        index: usize,
    },
    /// `timeCodesPerSecond` is not finite and positive.
    InvalidTimeCodesPerSecond(f64),
}

impl std::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::UnorderedTimes => f.write_str("time samples are not finite and strictly increasing"),
            Self::LengthMismatch { expected, found } => {
                write!(f, "found {found} values where {expected} were expected")
            }
            Self::Empty => f.write_str("no time samples"),
            Self::NonFinite { sample, index } => {
                write!(f, "value {index} of time sample {sample} is not finite")
            }
            Self::InvalidTimeCodesPerSecond(v) => {
                write!(f, "timeCodesPerSecond {v} is not finite and positive")
            }
        }
    }
}

impl std::error::Error for TrajectoryError {}

/// Where a time falls in a sequence of sample times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Locate {
    /// Before the first sample, after the last, at the last, NaN, or only one sample:
    /// the value of sample `k`.
    Clamp(usize),
    /// Inside segment `[t_k, t_{k+1})`, at fraction `u` in `[0, 1]`.
    Segment(usize, f64),
}

/// Locates `time` among `n >= 1` sample times `t(0) < t(1) < ...`.
///
/// Never panics and always returns indices in range, even when the times are not
/// ordered (the answer is then merely meaningless).
#[inline]
pub(crate) fn locate(n: usize, t: impl Fn(usize) -> f64, time: f64) -> Locate {
    if n <= 1 || time.is_nan() || time <= t(0) {
        return Locate::Clamp(0);
    }
    if time >= t(n - 1) {
        return Locate::Clamp(n - 1);
    }
    // Invariant: t(lo) < time < t(hi) (for ordered times); hi - lo shrinks to 1.
    let (mut lo, mut hi) = (0, n - 1);
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if t(mid) <= time {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (a, b) = (t(lo), t(hi));
    let u = (time - a) / (b - a);
    let u = if u.is_finite() { u.clamp(0.0, 1.0) } else { 0.0 };
    Locate::Segment(lo, u)
}
