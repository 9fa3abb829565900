//! Reconstruction filters.

/// The filter shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FilterKind {
    /// Every sample inside the pixel's square, weight 1.
    #[default]
    Box,
    /// A truncated Gaussian with standard deviation radius / 2, shifted to reach
    /// zero at the radius.
    Gaussian,
    /// The 4-term Blackman-Harris window over the radius.
    BlackmanHarris,
}

/// A separable reconstruction filter of a given radius (pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filter {
    pub kind: FilterKind,
    pub radius: f32,
}

impl Default for Filter {
    fn default() -> Self {
        Self { kind: FilterKind::Box, radius: 0.5 }
    }
}

impl Filter {
    /// A filter; `None` for a non-finite radius or one outside (0, 8].
    #[must_use]
    pub fn new(kind: FilterKind, radius: f32) -> Option<Self> {
        (radius.is_finite() && radius > 0.0 && radius <= 8.0).then_some(Self { kind, radius })
    }

    /// Pixels of margin a bucket needs around its own so that every sample within the
    /// radius of its pixel centres is available.
    #[must_use]
    pub fn margin(&self) -> i32 {
        (self.radius - 0.5).max(0.0).ceil() as i32
    }

    /// Weight of a sample at offset `(dx, dy)` from the pixel centre.
    #[inline]
    #[must_use]
    pub fn eval(&self, dx: f32, dy: f32) -> f32 {
        self.eval_1d(dx) * self.eval_1d(dy)
    }

    #[inline]
    fn eval_1d(&self, d: f32) -> f32 {
        let r = self.radius;
        if self.kind == FilterKind::Box {
            // Half-open, [-r, r), like a pixel: a sample on a pixel border belongs to
            // exactly one pixel.
            return if -r <= d && d < r { 1.0 } else { 0.0 };
        }
        let d = d.abs();
        match self.kind {
            FilterKind::Box => 1.0,
            FilterKind::Gaussian => {
                if d >= r {
                    return 0.0;
                }
                let sigma = r / 2.0;
                let g = |x: f32| (-x * x / (2.0 * sigma * sigma)).exp();
                g(d) - g(r)
            }
            FilterKind::BlackmanHarris => {
                if d >= r {
                    return 0.0;
                }
                let x = std::f32::consts::TAU * (0.5 + 0.5 * d / r);
                0.35875 - 0.48829 * x.cos() + 0.14128 * (2.0 * x).cos() - 0.01168 * (3.0 * x).cos()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_peak_at_the_centre_and_vanish_at_the_radius() {
        for kind in [FilterKind::Gaussian, FilterKind::BlackmanHarris] {
            let f = Filter::new(kind, 2.0).expect("valid");
            assert!(f.eval(0.0, 0.0) > f.eval(0.5, 0.0));
            assert!(f.eval(0.5, 0.0) > f.eval(1.5, 0.0));
            assert!(f.eval(2.0, 0.0).abs() < 1e-4);
            assert_eq!(f.eval(2.1, 0.0), 0.0);
            assert_eq!(f.margin(), 2);
        }
        let b = Filter::default();
        assert_eq!(b.margin(), 0);
        assert_eq!(b.eval(0.49, -0.49), 1.0);
        assert_eq!(b.eval(0.5, 0.0), 0.0);
        assert_eq!(b.eval(-0.5, 0.0), 1.0);
        assert!(Filter::new(FilterKind::Box, f32::NAN).is_none());
    }
}
