//! Pre-linearized paths.

use glam::Vec3;

use crate::aabb::Aabb;

/// Interior probes per segment when fitting: at `j / 18`, `j = 1..=17`, which includes
/// the midpoint; near the tolerance the largest is refined by a golden-section search
/// between its neighbours.
const FIT_PROBES: usize = 17;

/// Golden-section steps after the two initial evaluations: the local maximum is
/// located to 0.618^6 of the two-probe bracket (1/160 of the segment).
const REFINE_STEPS: usize = 4;

/// Probed deviations from this fraction of the tolerance up to the tolerance are
/// refined (below, the probes' underestimate cannot matter; above, the segment fails
/// anyway).
const REFINE_ABOVE: f32 = 0.8;

/// Evaluations of the farthest-reach search per segment.
const SEARCH_STEPS: usize = 24;

/// Upper limit on `max_segments` in [`Polyline::fit`].
pub const MAX_FIT_SEGMENTS: usize = 1024;

/// Knot counts up to which [`Polyline::eval`] scans linearly instead of bisecting.
const LINEAR_SCAN_KNOTS: usize = 8;

/// A piecewise-linear path: knots at increasing parameters `t` (any unit, usually the
/// shutter fraction), evaluated by lerp; constant before the first knot and after the
/// last.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    /// `(t, position)` pairs, `t` strictly increasing.
    pub knots: Vec<(f32, Vec3)>,
}

/// The point at fraction `s` of the segment from `a` to `b`, written so that a
/// constant segment stays exactly constant. [`Polyline::eval`] and the fit use it alike.
#[inline]
fn lerp(a: Vec3, b: Vec3, s: f32) -> Vec3 {
    a + (b - a) * s
}

/// One segment of a fit in progress.
#[derive(Debug, Clone, Copy)]
struct Piece {
    a: f32,
    b: f32,
    /// Largest probed deviation and where it was found.
    dev: f32,
    at: f32,
    /// Cannot be split further (parameters too close together in `f32`).
    frozen: bool,
}

/// Largest same-parameter distance between `path` and the chord from `(a, pa)` to
/// `(b, pb)`, computed as [`Polyline::eval`] lerps, over [`FIT_PROBES`]
/// probes plus a golden-section refinement around the largest; returns the deviation and
/// its parameter. The refinement runs only when the probed maximum lies between
/// [`REFINE_ABOVE`] times `tolerance` and `tolerance`. NaN when the path is NaN
/// somewhere.
fn chord_deviation(path: &impl Fn(f32) -> Vec3, a: f32, pa: Vec3, b: f32, pb: Vec3, tolerance: f32) -> (f32, f32) {
    let span = b - a;
    // Squared deviation at fraction `s` of the segment (the same `s` up to rounding
    // as `eval` recomputes from `t`).
    let dev2_at = |s: f32| path(a + span * s).distance_squared(lerp(pa, pb, s));
    let step = 1.0 / (FIT_PROBES + 1) as f32;
    // d[0] and d[FIT_PROBES + 1]: the chord meets the path at the knots.
    let mut d = [0.0f32; FIT_PROBES + 2];
    for (j, dj) in d.iter_mut().enumerate().take(FIT_PROBES + 1).skip(1) {
        *dj = dev2_at(j as f32 * step);
    }
    if d.iter().any(|x| x.is_nan()) {
        return (f32::NAN, a + 0.5 * span);
    }
    let mut best = 1;
    for j in 2..=FIT_PROBES {
        if d[j] > d[best] {
            best = j;
        }
    }
    let mut dev2 = d[best];
    let mut at = best as f32 * step;
    // Only a verdict "fits" that might be wrong needs the exact maximum.
    let dev = dev2.sqrt();
    if !(dev <= tolerance && dev >= REFINE_ABOVE * tolerance) {
        return (dev, a + span * at);
    }
    // Golden-section search for the local maximum between the neighbouring probes.
    let (mut lo, mut hi) = ((best - 1) as f32 * step, (best + 1) as f32 * step);
    const INV_PHI: f32 = 0.618_034;
    let mut x1 = hi - INV_PHI * (hi - lo);
    let mut x2 = lo + INV_PHI * (hi - lo);
    let (mut f1, mut f2) = (dev2_at(x1), dev2_at(x2));
    for _ in 0..REFINE_STEPS {
        if f1 > f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - INV_PHI * (hi - lo);
            f1 = dev2_at(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + INV_PHI * (hi - lo);
            f2 = dev2_at(x2);
        }
    }
    for (x, f) in [(x1, f1), (x2, f2)] {
        if f > dev2 {
            dev2 = f;
            at = x;
        }
    }
    (dev2.sqrt(), a + span * at)
}

/// Greedy farthest reach: from each knot, the longest segment that fits (found by a
/// search guided by the chord error's quadratic growth with length, to 1% of the
/// segment), so the count is minimal whenever sub-segments of a fitting segment fit.
/// `None` when more than `max_segments` segments would be needed or no progress can
/// be made.
fn greedy_times(
    t0: f32,
    t1: f32,
    tolerance: f32,
    max_segments: usize,
    first_dev: f32,
    dev: &impl Fn(f32, f32) -> (f32, f32),
) -> Option<Vec<f32>> {
    let mut times = vec![t0];
    let mut a = t0;
    let mut d_full = first_dev;
    while times.len() <= max_segments {
        if a > t0 {
            d_full = dev(a, t1).0;
        }
        if d_full <= tolerance {
            times.push(t1);
            return Some(times);
        }
        // Bracket: [a, lo] fits (trivially at lo = a), [a, hi] does not.
        let (mut lo, mut d_lo, mut hi, mut d_hi) = (a, 0.0f32, t1, d_full);
        // Steps aimed just short of the quadratic model's reach; a step that fits is
        // confirmed by one 1% further (ending the search when that fails), a failing
        // step that does not halve the bracket is followed by a bisection.
        let (mut confirm, mut bisect) = (false, false);
        for _ in 0..SEARCH_STEPS {
            let reach = |t: f32, d: f32| a + (t - a) * (tolerance / d).sqrt();
            let mut b = if confirm {
                lo + 0.01 * (lo - a)
            } else if bisect {
                lo + 0.5 * (hi - lo)
            } else if lo > a && d_lo > 0.0 {
                a + 0.995 * (0.5 * (reach(lo, d_lo) + reach(hi, d_hi)) - a)
            } else {
                a + 0.995 * (reach(hi, d_hi) - a)
            };
            if !(b > lo && b < hi) {
                b = lo + 0.5 * (hi - lo);
                if !(b > lo && b < hi) {
                    break;
                }
            }
            let width = hi - lo;
            let d = dev(a, b).0;
            let fits = d <= tolerance;
            if fits {
                (lo, d_lo) = (b, d);
            } else {
                (hi, d_hi) = (b, d);
            }
            if hi - lo <= 0.01 * (hi - a) {
                break;
            }
            (confirm, bisect) = (fits && !confirm, !fits && !bisect && hi - lo > 0.5 * width);
        }
        if lo <= a {
            return None;
        }
        times.push(lo);
        a = lo;
    }
    None
}

/// Knot parameters of a fit on `[t0, t1]` (`t0 < t1`, both finite) where
/// `dev(a, b)` measures a segment: greedy farthest reach when it fits the budget;
/// otherwise worst-first refinement splitting each failing segment into about
/// `sqrt(deviation / tolerance)` pieces (chord error grows with the square of the
/// length), then one greedy pass removing knots whose neighbours' chord still fits.
fn fit_times(t0: f32, t1: f32, tolerance: f32, max_segments: usize, dev: impl Fn(f32, f32) -> (f32, f32)) -> Vec<f32> {
    let max_segments = max_segments.clamp(1, MAX_FIT_SEGMENTS);
    let (first_dev, first_at) = dev(t0, t1);
    if first_dev <= tolerance {
        return vec![t0, t1];
    }
    // The quadratic model's segment count for uniform curvature: over budget, the
    // greedy search would only be abandoned late (refinement copes with paths whose
    // curvature is concentrated, where the estimate is pessimistic).
    let estimate = (first_dev / tolerance).sqrt();
    if estimate <= max_segments as f32
        && let Some(times) = greedy_times(t0, t1, tolerance, max_segments, first_dev, &dev)
    {
        return times;
    }
    let piece = |a: f32, b: f32| {
        let (d, at) = dev(a, b);
        Piece { a, b, dev: d, at, frozen: false }
    };
    let mut pieces = vec![Piece { a: t0, b: t1, dev: first_dev, at: first_at, frozen: false }];
    let mut cuts = Vec::new();
    while pieces.len() < max_segments {
        let mut worst: Option<usize> = None;
        for (i, p) in pieces.iter().enumerate() {
            if !p.frozen && p.dev > tolerance && worst.is_none_or(|w| p.dev > pieces[w].dev) {
                worst = Some(i);
            }
        }
        let Some(w) = worst else { break };
        let p = pieces[w];
        let ratio = if tolerance > 0.0 { p.dev / tolerance } else { f32::INFINITY };
        // Saturating float-to-int cast: infinity -> usize::MAX, then clamped.
        let k = (ratio.sqrt().ceil() as usize).clamp(2, 16).min(max_segments - pieces.len() + 1);
        cuts.clear();
        cuts.push(p.a);
        if k == 2 {
            // Split at the worst probe, kept away from the ends.
            let (lo, hi) = (p.a + 0.25 * (p.b - p.a), p.a + 0.75 * (p.b - p.a));
            cuts.push(p.at.clamp(lo, hi));
        } else {
            cuts.extend((1..k).map(|j| p.a + (p.b - p.a) * (j as f32 / k as f32)));
        }
        cuts.push(p.b);
        if cuts.windows(2).any(|c| c[1].partial_cmp(&c[0]) != Some(std::cmp::Ordering::Greater)) {
            pieces[w].frozen = true;
            continue;
        }
        let new: Vec<Piece> = cuts.windows(2).map(|c| piece(c[0], c[1])).collect();
        pieces.splice(w..=w, new);
    }
    let mut times: Vec<f32> = pieces.iter().map(|p| p.a).collect();
    times.push(t1);
    if pieces.iter().all(|p| p.dev <= tolerance || p.dev.is_nan() || tolerance.is_nan()) {
        let mut i = 1;
        while i + 1 < times.len() {
            if dev(times[i - 1], times[i + 1]).0 <= tolerance {
                times.remove(i);
            } else {
                i += 1;
            }
        }
    }
    times
}

impl Polyline {
    /// A path that stays at `p`.
    #[must_use]
    pub fn constant(p: Vec3) -> Self {
        Self { knots: vec![(0.0, p)] }
    }

    /// Few linear segments (knots on the path, first at `t0`, last at `t1`) whose
    /// same-parameter distance `|path(t) - self.eval(t)|` stays within `tolerance` on
    /// `[t0, t1]`, using at most `max_segments` segments (at least 1, at most
    /// [`MAX_FIT_SEGMENTS`]).
    ///
    /// Each candidate segment is checked at 17 interior probes (midpoint included);
    /// when the worst probe is within 20% below the tolerance, a golden-section search
    /// between its neighbours finds the local maximum, so the guarantee holds for
    /// paths that are smooth at the probe scale (a spline is; the property tests find
    /// no excess over 1%). Knots are placed greedily, each segment reaching as far as
    /// it can (to 1%), which gives the fewest segments for paths whose fitting
    /// segments' sub-segments also fit. When the quadratic error model predicts more
    /// than `max_segments`, or the greedy pass runs out, failing segments are instead
    /// split worst-first into about `sqrt(deviation / tolerance)` pieces until the
    /// budget is spent (so the error is spread evenly), then knots whose neighbours'
    /// chord fits are removed. `t0 > t1` is swapped; an empty or non-finite interval
    /// gives one knot; a NaN tolerance one segment.
    #[must_use]
    pub fn fit(path: impl Fn(f32) -> Vec3, t0: f32, t1: f32, tolerance: f32, max_segments: usize) -> Self {
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            return Self { knots: vec![(t0, path(t0))] };
        }
        let times = fit_times(t0, t1, tolerance, max_segments, |a, b| {
            chord_deviation(&path, a, path(a), b, path(b), tolerance)
        });
        Self { knots: times.into_iter().map(|t| (t, path(t))).collect() }
    }

    /// [`Polyline::fit`] for `count` paths `path(i, t)` at once, sharing knot
    /// parameters (every path within `tolerance`), so a renderer can locate the
    /// segment once for a whole triangle or mesh.
    #[must_use]
    pub fn fit_many(
        path: impl Fn(usize, f32) -> Vec3,
        count: usize,
        t0: f32,
        t1: f32,
        tolerance: f32,
        max_segments: usize,
    ) -> Vec<Self> {
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        let times = if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            vec![t0]
        } else {
            fit_times(t0, t1, tolerance, max_segments, |a, b| {
                let mut worst = (0.0f32, 0.5 * (a + b));
                for i in 0..count {
                    let p = |t: f32| path(i, t);
                    let d = chord_deviation(&p, a, p(a), b, p(b), tolerance);
                    if d.0.is_nan() {
                        return d;
                    }
                    if d.0 > worst.0 {
                        worst = d;
                    }
                }
                worst
            })
        };
        (0..count).map(|i| Self { knots: times.iter().map(|&t| (t, path(i, t))).collect() }).collect()
    }

    /// Number of linear segments (0 for a single knot).
    #[must_use]
    pub fn segments(&self) -> usize {
        self.knots.len().saturating_sub(1)
    }

    /// The position at parameter `t`: lerp inside the knot range, clamped outside (a
    /// NaN `t` gives the first knot; no knots give zero).
    #[inline]
    #[must_use]
    pub fn eval(&self, t: f32) -> Vec3 {
        let k = self.knots.as_slice();
        let Some(&(t_first, p_first)) = k.first() else { return Vec3::ZERO };
        if t.is_nan() || t <= t_first {
            return p_first;
        }
        let n = k.len();
        let i = if n <= LINEAR_SCAN_KNOTS {
            // Branch-free count of the knots at or before `t`: the knots differ from
            // point to point, so a data-dependent loop exit mispredicts.
            1 + k[1..].iter().map(|kn| usize::from(kn.0 <= t)).sum::<usize>()
        } else {
            k.partition_point(|kn| kn.0 <= t).max(1)
        };
        if i >= n {
            return k[n - 1].1;
        }
        let (ta, a) = k[i - 1];
        let (tb, b) = k[i];
        lerp(a, b, (t - ta) / (tb - ta))
    }

    /// Exact bounds of the polyline over `[t0, t1]` (either order).
    #[must_use]
    pub fn bounds(&self, t0: f32, t1: f32) -> Aabb {
        if self.knots.is_empty() {
            return Aabb::EMPTY;
        }
        let (t0, t1) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        let mut b = Aabb::from_point(self.eval(t0)).union_point(self.eval(t1));
        for &(t, p) in &self.knots {
            if t > t0 && t < t1 {
                b = b.union_point(p);
            }
        }
        b
    }

    /// Largest same-parameter distance `|path(t) - self.eval(t)|` found at the knots,
    /// `probes` evenly spaced interior points of each segment and each midpoint; for
    /// tests and reports.
    #[must_use]
    pub fn max_deviation(&self, path: impl Fn(f32) -> Vec3, probes: usize) -> f32 {
        let mut worst = 0.0f32;
        let mut check = |t: f32| worst = worst.max(path(t).distance(self.eval(t)));
        for &(t, _) in &self.knots {
            check(t);
        }
        for w in self.knots.windows(2) {
            let (a, b) = (w[0].0, w[1].0);
            check(a + 0.5 * (b - a));
            for j in 1..=probes {
                check(a + (b - a) * (j as f32 / (probes + 1) as f32));
            }
        }
        worst
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(t: f32) -> Vec3 {
        let a = t * std::f32::consts::TAU;
        Vec3::new(a.cos(), a.sin(), 0.0)
    }

    #[test]
    fn straight_uniform_motion_is_one_segment() {
        let p = Polyline::fit(|t| Vec3::new(2.0 * t, 1.0, -t), 0.0, 1.0, 1e-4, 16);
        assert_eq!(p.segments(), 1);
        assert!(p.max_deviation(|t| Vec3::new(2.0 * t, 1.0, -t), 64) < 1e-6);
    }

    #[test]
    fn circle_fit_is_within_tolerance_and_near_optimal() {
        for tol in [0.1f32, 0.01, 0.001] {
            let p = Polyline::fit(circle, 0.0, 1.0, tol, 1024);
            let dev = p.max_deviation(circle, 256);
            assert!(dev <= tol * 1.001, "tol {tol}: dev {dev}");
            // Equal chords of a unit circle: sagitta 1 - cos(pi / n) <= tol.
            let optimal = (std::f32::consts::PI / (1.0 - tol).acos()).ceil() as usize;
            assert!(p.segments() <= optimal + 1, "tol {tol}: {} vs {optimal}", p.segments());
        }
    }

    #[test]
    fn max_segments_is_respected() {
        let p = Polyline::fit(circle, 0.0, 1.0, 1e-6, 5);
        assert_eq!(p.segments(), 5);
        let p = Polyline::fit(circle, 0.0, 1.0, 0.0, 0);
        assert_eq!(p.segments(), 1);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let p = Polyline::fit(circle, 0.5, 0.5, 0.01, 8);
        assert_eq!(p.knots.len(), 1);
        let p = Polyline::fit(circle, f32::NAN, 1.0, 0.01, 8);
        assert_eq!(p.knots.len(), 1);
        let p = Polyline::fit(|_| Vec3::NAN, 0.0, 1.0, 0.01, 8);
        assert_eq!(p.segments(), 1);
        let p = Polyline::fit(circle, 0.0, 1.0, f32::NAN, 8);
        assert_eq!(p.segments(), 1);
        let p = Polyline::fit(circle, 1.0, 0.0, 0.01, 64);
        assert!(p.knots[0].0 == 0.0 && p.max_deviation(circle, 32) < 0.0101);
        assert_eq!(Polyline { knots: vec![] }.eval(0.5), Vec3::ZERO);
        assert_eq!(Polyline { knots: vec![] }.bounds(0.0, 1.0), Aabb::EMPTY);
        let unsorted = Polyline { knots: (0..20).map(|i| ((i * 7 % 20) as f32, Vec3::splat(i as f32))).collect() };
        for i in 0..40 {
            let _ = unsorted.eval(i as f32 * 0.5);
        }
        let _ = unsorted.eval(f32::NAN);
    }

    #[test]
    fn eval_clamps_and_interpolates() {
        let p = Polyline { knots: vec![(0.0, Vec3::ZERO), (1.0, Vec3::X), (3.0, Vec3::Y)] };
        assert_eq!(p.eval(-1.0), Vec3::ZERO);
        assert_eq!(p.eval(0.5), Vec3::X * 0.5);
        assert_eq!(p.eval(1.0), Vec3::X);
        assert_eq!(p.eval(2.0), Vec3::new(0.5, 0.5, 0.0));
        assert_eq!(p.eval(9.0), Vec3::Y);
        let b = p.bounds(0.5, 2.0);
        assert_eq!(b, Aabb { min: Vec3::new(0.5, 0.0, 0.0), max: Vec3::new(1.0, 0.5, 0.0) });
        // Many knots take the bisection path.
        let many = Polyline { knots: (0..50).map(|i| (i as f32, Vec3::X * i as f32)).collect() };
        assert_eq!(many.eval(31.25), Vec3::X * 31.25);
        assert_eq!(many.eval(49.0), Vec3::X * 49.0);
    }

    #[test]
    fn fit_many_shares_knots() {
        let paths = |i: usize, t: f32| circle(t) * (i + 1) as f32;
        let lines = Polyline::fit_many(paths, 3, 0.0, 0.5, 0.01, 64);
        assert_eq!(lines.len(), 3);
        for (i, l) in lines.iter().enumerate() {
            assert_eq!(l.knots.len(), lines[0].knots.len());
            assert!(l.max_deviation(|t| paths(i, t), 64) <= 0.0101);
        }
    }
}
