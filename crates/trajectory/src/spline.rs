//! The C1 cubic Hermite spline through time samples.

use glam::{DVec3, Vec3};

use crate::aabb::Aabb;
use crate::error::{Locate, TrajectoryError, locate};

/// Weights of the sample values that make up the value at one time:
/// `value = sum_j weights[j] * samples[start + j]` for `j < len`.
///
/// `len` is at most 4: a Hermite segment depends on its two end samples and, through
/// the finite-difference tangents, on at most one more sample on each side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    /// Index of the first sample used.
    pub start: usize,
    /// Number of samples used (1 to 4).
    pub len: usize,
    /// Weight of sample `start + j`; entries at `j >= len` are zero.
    pub weights: [f32; 4],
}

impl Basis {
    /// The value of sample `k` alone.
    #[inline]
    #[must_use]
    pub const fn constant(k: usize) -> Self {
        Self { start: k, len: 1, weights: [1.0, 0.0, 0.0, 0.0] }
    }

    /// A basis that always gives zero (the derivative of a constant).
    #[inline]
    #[must_use]
    pub const fn zero() -> Self {
        Self { start: 0, len: 1, weights: [0.0; 4] }
    }

    /// Applies the basis to a sample accessor `sample(k)`.
    #[inline]
    #[must_use]
    pub fn apply(&self, sample: impl Fn(usize) -> Vec3) -> Vec3 {
        let mut v = Vec3::ZERO;
        for j in 0..self.len.min(4) {
            v += self.weights[j] * sample(self.start + j);
        }
        v
    }

    /// Applies the basis to scalar samples.
    #[inline]
    #[must_use]
    pub fn apply_scalar(&self, sample: impl Fn(usize) -> f32) -> f32 {
        let mut v = 0.0;
        for j in 0..self.len.min(4) {
            v += self.weights[j] * sample(self.start + j);
        }
        v
    }
}

/// One Hermite segment `[t_k, t_k + h]` in Bézier form: `ctrl[i][j]` is the weight of
/// sample `start + j` in control point `i`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Segment {
    pub start: usize,
    pub len: usize,
    pub h: f64,
    pub ctrl: [[f64; 4]; 4],
}

impl Segment {
    /// Sample weights of the value at fraction `u`.
    #[inline]
    fn weights(&self, u: f64) -> [f64; 4] {
        let v = 1.0 - u;
        let b = [v * v * v, 3.0 * u * v * v, 3.0 * u * u * v, u * u * u];
        let mut w = [0.0; 4];
        for (i, bi) in b.iter().enumerate() {
            for (wj, cj) in w.iter_mut().zip(self.ctrl[i]) {
                *wj += bi * cj;
            }
        }
        w
    }

    /// Sample weights of the derivative (per time code) at fraction `u`.
    #[inline]
    fn derivative_weights(&self, u: f64) -> [f64; 4] {
        let v = 1.0 - u;
        let b = [v * v, 2.0 * u * v, u * u];
        let s = 3.0 / self.h;
        let mut w = [0.0; 4];
        for (i, bi) in b.iter().enumerate() {
            for (j, wj) in w.iter_mut().enumerate() {
                *wj += s * bi * (self.ctrl[i + 1][j] - self.ctrl[i][j]);
            }
        }
        w
    }

    /// The segment's Bézier control points for samples `sample(k)`, and the largest
    /// coordinate magnitude among the samples used.
    pub(crate) fn control_points(&self, sample: impl Fn(usize) -> Vec3) -> ([DVec3; 4], DVec3) {
        let mut p = [DVec3::ZERO; 4];
        let mut mag = DVec3::ZERO;
        for j in 0..self.len {
            let s = sample(self.start + j).as_dvec3();
            mag = mag.max(s.abs());
            for (pi, c) in p.iter_mut().zip(self.ctrl) {
                *pi += c[j] * s;
            }
        }
        (p, mag)
    }

    fn basis(&self, w: [f64; 4]) -> Basis {
        let mut weights = [0.0f32; 4];
        for (o, wj) in weights.iter_mut().zip(w).take(self.len) {
            *o = wj as f32;
        }
        Basis { start: self.start, len: self.len, weights }
    }

    /// Largest L1 norm of a control point's sample weights: bounds the L1 norm of the
    /// value weights anywhere on the segment (Bernstein weights are a partition of unity).
    fn weight_norm(&self) -> f64 {
        self.ctrl.iter().map(|c| c[..self.len].iter().map(|w| w.abs()).sum::<f64>()).fold(1.0, f64::max)
    }
}

/// Interpolation through a strictly increasing set of sample times (time codes),
/// shared by every point of one prim.
///
/// Between samples `k` and `k+1` the value is the cubic Hermite interpolant of the two
/// samples and their tangents; each tangent is the derivative of the parabola through
/// the sample and its two neighbours (the first/last three samples at the ends), which
/// handles non-uniform spacing and reproduces any motion of degree <= 2 exactly. The
/// curve passes through every sample and is C1. Two samples give linear motion, one
/// sample none; outside the sample range the value is clamped.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    pub(crate) times: Vec<f64>,
}

impl Spline {
    /// # Errors
    /// When `times` is empty or not finite and strictly increasing.
    pub fn new(times: Vec<f64>) -> Result<Self, TrajectoryError> {
        if times.is_empty() {
            return Err(TrajectoryError::Empty);
        }
        if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] <= w[0]) {
            return Err(TrajectoryError::UnorderedTimes);
        }
        Ok(Self { times })
    }

    /// The sample times (time codes).
    #[must_use]
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.times.len()
    }

    /// Always false: a spline has at least one sample.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    #[inline]
    pub(crate) fn locate(&self, time: f64) -> Locate {
        locate(self.times.len(), |i| self.times[i], time)
    }

    /// Tangent (d/d time code) at sample `j` as weights of samples `first..first + 3`
    /// (only the first two when there are two samples).
    fn tangent(&self, j: usize) -> (usize, [f64; 3]) {
        let t = &self.times;
        let n = t.len();
        if n == 2 {
            let r = 1.0 / (t[1] - t[0]);
            return (0, [-r, r, 0.0]);
        }
        if j == 0 {
            let (h0, h1) = (t[1] - t[0], t[2] - t[1]);
            let s = h0 + h1;
            (0, [-(2.0 * h0 + h1) / (h0 * s), s / (h0 * h1), -h0 / (h1 * s)])
        } else if j == n - 1 {
            let (h0, h1) = (t[n - 2] - t[n - 3], t[n - 1] - t[n - 2]);
            let s = h0 + h1;
            (n - 3, [h1 / (h0 * s), -s / (h0 * h1), (h0 + 2.0 * h1) / (h1 * s)])
        } else {
            let (h0, h1) = (t[j] - t[j - 1], t[j + 1] - t[j]);
            let s = h0 + h1;
            (j - 1, [-h1 / (h0 * s), (h1 - h0) / (h0 * h1), h0 / (h1 * s)])
        }
    }

    /// Segment `k` (`k + 1 < n`) in Bézier form.
    pub(crate) fn segment(&self, k: usize) -> Segment {
        let n = self.times.len();
        let start = if n <= 2 { 0 } else { k.saturating_sub(1).min(n - 3) };
        let end = (k + 2).min(n - 1);
        let len = end + 1 - start;
        let h = self.times[k + 1] - self.times[k];
        let mut ctrl = [[0.0; 4]; 4];
        ctrl[0][k - start] = 1.0;
        ctrl[1][k - start] = 1.0;
        ctrl[2][k + 1 - start] = 1.0;
        ctrl[3][k + 1 - start] = 1.0;
        let count = n.min(3);
        let (f0, m0) = self.tangent(k);
        for (c, m) in m0.iter().enumerate().take(count) {
            ctrl[1][f0 + c - start] += h / 3.0 * m;
        }
        let (f1, m1) = self.tangent(k + 1);
        for (c, m) in m1.iter().enumerate().take(count) {
            ctrl[2][f1 + c - start] -= h / 3.0 * m;
        }
        Segment { start, len, h, ctrl }
    }

    /// Basis of the value at `time` (time code); clamped outside the sample range.
    /// A NaN time gives the first sample.
    #[must_use]
    pub fn basis(&self, time: f64) -> Basis {
        match self.locate(time) {
            Locate::Clamp(k) => Basis::constant(k),
            Locate::Segment(k, u) => {
                let s = self.segment(k);
                s.basis(s.weights(u))
            }
        }
    }

    /// Basis of the derivative d/d(time code) at `time`. Zero outside the closed sample
    /// range (where the value is clamped), and with one sample; at the last sample it
    /// is the end tangent.
    #[must_use]
    pub fn derivative_basis(&self, time: f64) -> Basis {
        let n = self.times.len();
        if n < 2 || !(time >= self.times[0] && time <= self.times[n - 1]) {
            return Basis::zero();
        }
        let (k, u) = match self.locate(time) {
            Locate::Segment(k, u) => (k, u),
            Locate::Clamp(0) => (0, 0.0),
            Locate::Clamp(_) => (n - 2, 1.0),
        };
        let s = self.segment(k);
        s.basis(s.derivative_weights(u))
    }

    /// The value at `time` of samples given by `sample(k)`.
    #[inline]
    #[must_use]
    pub fn eval(&self, time: f64, sample: impl Fn(usize) -> Vec3) -> Vec3 {
        self.basis(time).apply(sample)
    }

    /// The derivative d/d(time code) at `time` of samples given by `sample(k)`.
    #[inline]
    #[must_use]
    pub fn derivative(&self, time: f64, sample: impl Fn(usize) -> Vec3) -> Vec3 {
        self.derivative_basis(time).apply(sample)
    }

    /// Conservative bounds of the curve through samples `sample(k)` over the time
    /// interval `[t0, t1]` (either order; NaN means the first sample, as in
    /// [`Spline::basis`]).
    ///
    /// Each Hermite segment overlapping the interval is restricted to it by blossoming
    /// (the de Casteljau split at both ends), and the hull of the four control points
    /// of the restricted piece is taken; the result is padded by a bound on the `f32`
    /// rounding error of evaluating through [`Basis`], so every evaluated position at a
    /// time inside the interval lies inside.
    #[must_use]
    pub fn bounds(&self, t0: f64, t1: f64, sample: impl Fn(usize) -> Vec3) -> Aabb {
        let n = self.times.len();
        let first = self.times[0];
        let last = self.times[n - 1];
        let fix = |t: f64| if t.is_nan() { first } else { t.clamp(first, last) };
        let (a, b) = {
            let (a, b) = (fix(t0), fix(t1));
            if a <= b { (a, b) } else { (b, a) }
        };
        // Clamped to one end: the constant basis evaluates exactly (weight 1).
        if n == 1 || b <= first {
            return Aabb::from_point(sample(0));
        }
        if a >= last {
            return Aabb::from_point(sample(n - 1));
        }
        let (ka, ua) = match self.locate(a) {
            Locate::Segment(k, u) => (k, u),
            Locate::Clamp(_) => (0, 0.0),
        };
        let (kb, ub) = match self.locate(b) {
            Locate::Segment(k, u) => (k, u),
            Locate::Clamp(_) => (n - 2, 1.0),
        };
        let mut bounds = Aabb::EMPTY;
        for k in ka..=kb.max(ka) {
            let u0 = if k == ka { ua } else { 0.0 };
            let u1 = if k == kb { ub } else { 1.0 };
            let seg = self.segment(k);
            let (p, mag) = seg.control_points(&sample);
            let hull = restrict_bezier(p, u0, u1);
            let lo = hull.iter().fold(DVec3::INFINITY, |m, h| m.min(*h));
            let hi = hull.iter().fold(DVec3::NEG_INFINITY, |m, h| m.max(*h));
            let pad = pad_f64(mag, seg.weight_norm());
            bounds = bounds.union(Aabb { min: (lo - pad).as_vec3(), max: (hi + pad).as_vec3() });
        }
        bounds
    }
}

/// The Bézier control points of the cubic `p` (control points over `[0, 1]`) restricted
/// to `[u0, u1]` (either order), by blossoming: `f(u0,u0,u0), f(u0,u0,u1), f(u0,u1,u1),
/// f(u1,u1,u1)`.
pub(crate) fn restrict_bezier(p: [DVec3; 4], u0: f64, u1: f64) -> [DVec3; 4] {
    let blossom = |x: f64, y: f64, z: f64| {
        let q = [p[0].lerp(p[1], x), p[1].lerp(p[2], x), p[2].lerp(p[3], x)];
        let r = [q[0].lerp(q[1], y), q[1].lerp(q[2], y)];
        r[0].lerp(r[1], z)
    };
    [blossom(u0, u0, u0), blossom(u0, u0, u1), blossom(u0, u1, u1), blossom(u1, u1, u1)]
}

/// Padding that covers the `f32` rounding of evaluating a weighted sum of samples whose
/// coordinates are at most `magnitude` with weights of L1 norm at most `weight_norm`
/// (and the rounding of the `f64` box to `f32`).
fn pad_f64(magnitude: DVec3, weight_norm: f64) -> DVec3 {
    magnitude * (16.0 * f64::from(f32::EPSILON) * weight_norm) + f64::from(f32::MIN_POSITIVE)
}

/// `f32` version of [`pad_f64`].
pub(crate) fn rounding_pad(magnitude: Vec3, weight_norm: f32) -> Vec3 {
    magnitude * (16.0 * f32::EPSILON * weight_norm) + f32::MIN_POSITIVE
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spline(t: &[f64]) -> Spline {
        Spline::new(t.to_vec()).expect("valid times")
    }

    #[test]
    fn weights_sum_to_one_and_derivative_weights_to_zero() {
        let s = spline(&[0.0, 0.3, 1.0, 1.1, 2.5]);
        for i in 0..=100 {
            let t = 2.5 * f64::from(i) / 100.0;
            let b = s.basis(t);
            let sum: f32 = b.weights[..b.len].iter().sum();
            assert!((sum - 1.0).abs() < 1e-6, "t {t}: {b:?}");
            let d = s.derivative_basis(t);
            let dsum: f32 = d.weights[..d.len].iter().sum();
            assert!(dsum.abs() < 1e-4, "t {t}: {d:?}");
            assert!(b.start + b.len <= 5 && d.start + d.len <= 5);
        }
    }

    #[test]
    fn one_sample_is_static() {
        let s = spline(&[3.0]);
        for t in [-1.0, 3.0, 7.0, f64::NAN] {
            assert_eq!(s.basis(t), Basis::constant(0));
            assert_eq!(s.derivative_basis(t).apply(|_| Vec3::ONE), Vec3::ZERO);
        }
    }

    #[test]
    fn two_samples_are_linear() {
        let s = spline(&[1.0, 3.0]);
        let p = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 4.0, -6.0)];
        for i in 0..=20 {
            let t = 1.0 + 2.0 * f64::from(i) / 20.0;
            let v = s.eval(t, |k| p[k]);
            let u = ((t - 1.0) / 2.0) as f32;
            assert!((v - p[1] * u).length() < 1e-5, "t {t}: {v}");
            let d = s.derivative(t, |k| p[k]);
            assert!((d - Vec3::new(1.0, 2.0, -3.0)).length() < 1e-5);
        }
        assert_eq!(s.eval(0.0, |k| p[k]), p[0]);
        assert_eq!(s.eval(9.0, |k| p[k]), p[1]);
    }

    #[test]
    fn circle_sampled_every_45_degrees_stays_within_1_5_percent() {
        // Uniform circular motion, radius 10, one revolution sampled every 45 degrees.
        let r = 10.0f32;
        let times: Vec<f64> = (0..=8).map(f64::from).collect();
        let p: Vec<Vec3> = times
            .iter()
            .map(|&t| {
                let a = t as f32 * std::f32::consts::FRAC_PI_4;
                Vec3::new(r * a.cos(), r * a.sin(), 0.0)
            })
            .collect();
        let s = spline(&times);
        let mut worst = 0.0f32;
        for i in 0..=8000 {
            let t = 8.0 * f64::from(i) / 8000.0;
            let v = s.eval(t, |k| p[k]);
            worst = worst.max((v.length() - r).abs() / r);
        }
        assert!(worst < 0.015, "worst radial error {worst}");
        // The end segments are the parabolas through the first/last three samples.
        let first_mid = s.eval(0.5, |k| p[k]);
        assert!((first_mid.length() - r).abs() / r < 0.015);
    }

    #[test]
    fn nan_and_out_of_range_times_clamp() {
        let s = spline(&[0.0, 1.0, 2.0]);
        assert_eq!(s.basis(f64::NAN), Basis::constant(0));
        assert_eq!(s.basis(-5.0), Basis::constant(0));
        assert_eq!(s.basis(5.0), Basis::constant(2));
        assert_eq!(s.basis(f64::INFINITY), Basis::constant(2));
        assert_eq!(s.derivative_basis(5.0), Basis::zero());
        assert_eq!(s.derivative_basis(f64::NAN), Basis::zero());
    }

    #[test]
    fn bad_times_are_errors() {
        assert_eq!(Spline::new(vec![]), Err(TrajectoryError::Empty));
        assert_eq!(Spline::new(vec![0.0, f64::NAN]), Err(TrajectoryError::UnorderedTimes));
        assert_eq!(Spline::new(vec![1.0, 0.0]), Err(TrajectoryError::UnorderedTimes));
        assert_eq!(Spline::new(vec![1.0, 1.0]), Err(TrajectoryError::UnorderedTimes));
        assert_eq!(Spline::new(vec![f64::INFINITY]), Err(TrajectoryError::UnorderedTimes));
    }
}
