//! The motion of a set of points.

use glam::{DVec3, Vec3};

use crate::aabb::Aabb;
use crate::error::{Locate, TrajectoryError};
use crate::polyline::Polyline;
use crate::spline::{Basis, Spline, restrict_bezier, rounding_pad};

/// The time code at which a prim with `motion:blurScale` = `blur_scale` is evaluated
/// when the renderer asks for `time` around `frame`:
/// `frame + (time - frame) * blur_scale`.
///
/// [`PointSamples::scaled_about`] applies this to points; for transforms call
/// `transform.eval(blur_time(frame, time, scale))`.
#[inline]
#[must_use]
pub fn blur_time(frame: f64, time: f64, blur_scale: f64) -> f64 {
    frame + (time - frame) * blur_scale
}

/// The motion of a set of points (a mesh's vertices): time-sampled positions, or one
/// sample with velocities (and accelerations).
///
/// Time-sampled positions follow the [`Spline`] through the samples. With velocities
/// `v` (units per second) and accelerations `a` (units per second²) authored at the
/// single sample time `t_s`, the position at time code `t` is
/// `p + v Δ + ½ a Δ²` with `Δ = (t - t_s) / timeCodesPerSecond` seconds, as USD's
/// `UsdGeomPointBased::ComputePointsAtTime` extrapolates; no clamping.
#[derive(Debug, Clone, PartialEq)]
pub struct PointSamples {
    spline: Spline,
    /// `positions[k][i]`: point `i` at sample time `k`.
    positions: Vec<Vec<Vec3>>,
    /// Per-point velocity (units per second) and acceleration (units per second²),
    /// used only when there is exactly one position sample.
    velocities: Option<Vec<Vec3>>,
    accelerations: Option<Vec<Vec3>>,
    time_codes_per_second: f64,
    /// Requested time `t` is evaluated at sample time `time_offset + time_scale * t`
    /// (identity unless [`PointSamples::scaled_about`] was applied).
    time_scale: f64,
    time_offset: f64,
}

fn check_finite(sample: usize, values: &[Vec3]) -> Result<(), TrajectoryError> {
    match values.iter().position(|p| !p.is_finite()) {
        Some(index) => Err(TrajectoryError::NonFinite { sample, index }),
        None => Ok(()),
    }
}

impl PointSamples {
    /// Time-sampled positions: `positions[k]` holds every point at `times[k]`.
    ///
    /// # Errors
    /// When times are empty, not finite or not strictly increasing, when the arrays
    /// disagree in length, or when a position is not finite.
    pub fn new(times: Vec<f64>, positions: Vec<Vec<Vec3>>) -> Result<Self, TrajectoryError> {
        let spline = Spline::new(times)?;
        if positions.len() != spline.times().len() {
            return Err(TrajectoryError::LengthMismatch { expected: spline.times().len(), found: positions.len() });
        }
        let n = positions[0].len();
        if let Some(bad) = positions.iter().find(|p| p.len() != n) {
            return Err(TrajectoryError::LengthMismatch { expected: n, found: bad.len() });
        }
        for (k, p) in positions.iter().enumerate() {
            check_finite(k, p)?;
        }
        // Samples that never change are no motion at all: keep one, so that zero
        // motion evaluates to exactly the static positions (a weighted sum of equal
        // samples may differ from them in the last bit).
        let (spline, positions) = if positions.iter().all(|p| *p == positions[0]) {
            let first = spline.times()[0];
            (Spline::new(vec![first])?, positions.into_iter().take(1).collect())
        } else {
            (spline, positions)
        };
        Ok(Self {
            spline,
            positions,
            velocities: None,
            accelerations: None,
            time_codes_per_second: 24.0,
            time_scale: 1.0,
            time_offset: 0.0,
        })
    }

    /// A static set of points.
    #[must_use]
    pub fn fixed(positions: Vec<Vec3>) -> Self {
        Self {
            spline: Spline { times: vec![0.0] },
            positions: vec![positions],
            velocities: None,
            accelerations: None,
            time_codes_per_second: 24.0,
            time_scale: 1.0,
            time_offset: 0.0,
        }
    }

    /// One sample at `time` moving with `velocities` (and optionally `accelerations`),
    /// in units per second; `time_codes_per_second` converts time codes to seconds.
    ///
    /// # Errors
    /// When the arrays disagree in length, a value or `time` is not finite, or
    /// `time_codes_per_second` is not finite and positive.
    pub fn with_velocities(
        time: f64,
        positions: Vec<Vec3>,
        velocities: Vec<Vec3>,
        accelerations: Option<Vec<Vec3>>,
        time_codes_per_second: f64,
    ) -> Result<Self, TrajectoryError> {
        let n = positions.len();
        if velocities.len() != n {
            return Err(TrajectoryError::LengthMismatch { expected: n, found: velocities.len() });
        }
        if let Some(a) = &accelerations
            && a.len() != n
        {
            return Err(TrajectoryError::LengthMismatch { expected: n, found: a.len() });
        }
        if !(time_codes_per_second.is_finite() && time_codes_per_second > 0.0) {
            return Err(TrajectoryError::InvalidTimeCodesPerSecond(time_codes_per_second));
        }
        check_finite(0, &positions)?;
        check_finite(0, &velocities)?;
        if let Some(a) = &accelerations {
            check_finite(0, a)?;
        }
        Ok(Self {
            spline: Spline::new(vec![time])?,
            positions: vec![positions],
            velocities: Some(velocities),
            accelerations,
            time_codes_per_second,
            time_scale: 1.0,
            time_offset: 0.0,
        })
    }

    /// The points `indices` picks, in that order (a point may be picked several
    /// times), with the same motion: every time sample, velocity and acceleration
    /// gathered alike. `None` when an index is out of range.
    #[must_use]
    pub fn gather(&self, indices: &[u32]) -> Option<Self> {
        let n = self.len();
        if indices.iter().any(|&i| i as usize >= n) {
            return None;
        }
        let pick = |values: &[Vec3]| indices.iter().map(|&i| values[i as usize]).collect::<Vec<_>>();
        Some(Self {
            spline: self.spline.clone(),
            positions: self.positions.iter().map(|p| pick(p)).collect(),
            velocities: self.velocities.as_deref().map(pick),
            accelerations: self.accelerations.as_deref().map(pick),
            ..*self
        })
    }

    /// The same motion with USD `motion:blurScale` applied around `frame` (a time
    /// code): asking for time `t` gives the position at
    /// [`blur_time`]`(frame, t, blur_scale)`. Scale 0 freezes the points at `frame`,
    /// 1 changes nothing, 2 doubles the streaks. Applying it twice composes. A
    /// non-finite `frame` or `blur_scale` leaves the motion unchanged.
    #[must_use]
    pub fn scaled_about(mut self, frame: f64, blur_scale: f64) -> Self {
        if frame.is_finite() && blur_scale.is_finite() {
            // local(t) = off + s * (frame + (t - frame) * scale)
            self.time_offset += self.time_scale * frame * (1.0 - blur_scale);
            self.time_scale *= blur_scale;
        }
        self
    }

    /// The sample time (in the samples' own time codes) evaluated for requested time
    /// code `time`: `time` itself unless [`PointSamples::scaled_about`] was applied.
    #[inline]
    #[must_use]
    pub fn local_time(&self, time: f64) -> f64 {
        self.time_offset + self.time_scale * time
    }

    /// Number of points.
    #[must_use]
    pub fn len(&self) -> usize {
        self.positions[0].len()
    }

    /// True when there are no points.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when the points move at all.
    #[must_use]
    pub fn is_animated(&self) -> bool {
        (self.positions.len() > 1 || self.velocities.is_some()) && self.time_scale != 0.0
    }

    /// The sample times (time codes, before any [`PointSamples::scaled_about`]).
    #[must_use]
    pub fn times(&self) -> &[f64] {
        self.spline.times()
    }

    /// The spline through the sample times.
    #[must_use]
    pub fn spline(&self) -> &Spline {
        &self.spline
    }

    /// Positions at sample `k`.
    ///
    /// # Panics
    /// When `k >= times().len()`.
    #[must_use]
    pub fn sample(&self, k: usize) -> &[Vec3] {
        &self.positions[k]
    }

    /// Per-point velocities (units per second), if authored.
    #[must_use]
    pub fn velocities(&self) -> Option<&[Vec3]> {
        self.velocities.as_deref()
    }

    /// Per-point accelerations (units per second²), if authored.
    #[must_use]
    pub fn accelerations(&self) -> Option<&[Vec3]> {
        self.accelerations.as_deref()
    }

    /// Time codes per second used to convert velocities.
    #[must_use]
    pub fn time_codes_per_second(&self) -> f64 {
        self.time_codes_per_second
    }

    /// Seconds from the (single) sample to local time `local`; 0 when not finite.
    #[inline]
    fn seconds_from_sample(&self, local: f64) -> f64 {
        let d = (local - self.spline.times[0]) / self.time_codes_per_second;
        if d.is_finite() { d } else { 0.0 }
    }

    /// The precomputed weights for evaluating any point at `time` (time code).
    #[must_use]
    pub fn evaluator(&self, time: f64) -> PointEvaluator<'_> {
        let local = self.local_time(time);
        let basis = self.spline.basis(local);
        let empty: &[Vec3] = &[];
        let mut rows = [empty; 4];
        for (j, row) in rows.iter_mut().enumerate().take(basis.len) {
            *row = &self.positions[basis.start + j];
        }
        let (velocity, acceleration) = match &self.velocities {
            Some(v) => {
                let dt = self.seconds_from_sample(local) as f32;
                (Some((v.as_slice(), dt)), self.accelerations.as_deref().map(|a| (a, 0.5 * dt * dt)))
            }
            None => (None, None),
        };
        PointEvaluator { rows, basis, velocity, acceleration }
    }

    /// Point `i` at `time` (time code).
    ///
    /// # Panics
    /// When `i >= len()`.
    #[must_use]
    pub fn eval(&self, i: usize, time: f64) -> Vec3 {
        self.evaluator(time).eval(i)
    }

    /// Every point at `time` (time code).
    #[must_use]
    pub fn eval_all(&self, time: f64) -> Vec<Vec3> {
        let e = self.evaluator(time);
        (0..self.len()).map(|i| e.eval(i)).collect()
    }

    /// Velocity of point `i` at `time`, in units per time code (of the requested time,
    /// so a blur scale multiplies it). Zero where the spline is clamped.
    ///
    /// # Panics
    /// When `i >= len()`.
    #[must_use]
    pub fn derivative(&self, i: usize, time: f64) -> Vec3 {
        let local = self.local_time(time);
        let d = match &self.velocities {
            Some(v) => {
                let dt = self.seconds_from_sample(local) as f32;
                let a = self.accelerations.as_ref().map_or(Vec3::ZERO, |a| a[i]);
                (v[i] + a * dt) / self.time_codes_per_second as f32
            }
            None => self.spline.derivative_basis(local).apply(|k| self.positions[k][i]),
        };
        d * self.time_scale as f32
    }

    /// Conservative bounds of point `i` over the time interval `[t0, t1]` (time codes,
    /// either order): every [`PointSamples::eval`]`(i, t)` with `t` in the interval
    /// lies inside. See [`Spline::bounds`]; with velocities the parabola is bounded
    /// exactly per axis (ends and vertex).
    ///
    /// # Panics
    /// When `i >= len()`.
    #[must_use]
    pub fn bounds(&self, i: usize, t0: f64, t1: f64) -> Aabb {
        let (l0, l1) = (self.local_time(t0), self.local_time(t1));
        match &self.velocities {
            None => self.spline.bounds(l0, l1, |k| self.positions[k][i]),
            Some(v) => {
                let p = self.positions[0][i].as_dvec3();
                let v = v[i].as_dvec3();
                let a = self.accelerations.as_ref().map_or(DVec3::ZERO, |a| a[i].as_dvec3());
                let (d0, d1) = (self.seconds_from_sample(l0), self.seconds_from_sample(l1));
                let (d0, d1) = if d0 <= d1 { (d0, d1) } else { (d1, d0) };
                let at = |d: f64| p + v * d + a * (0.5 * d * d);
                let (mut lo, mut hi) = (at(d0).min(at(d1)), at(d0).max(at(d1)));
                for axis in 0..3 {
                    if a[axis] != 0.0 {
                        let dv = -v[axis] / a[axis];
                        if dv > d0 && dv < d1 {
                            let x = at(dv)[axis];
                            lo[axis] = lo[axis].min(x);
                            hi[axis] = hi[axis].max(x);
                        }
                    }
                }
                let dm = d0.abs().max(d1.abs());
                let mag = (p.abs() + v.abs() * dm + a.abs() * (0.5 * dm * dm)).as_vec3();
                Aabb { min: lo.as_vec3(), max: hi.as_vec3() }.pad(rounding_pad(mag, 1.0))
            }
        }
    }

    /// Conservative bounds of every point over `[t0, t1]` (time codes).
    #[must_use]
    pub fn bounds_all(&self, t0: f64, t1: f64) -> Aabb {
        (0..self.len()).fold(Aabb::EMPTY, |b, i| b.union(self.bounds(i, t0, t1)))
    }

    /// Point `i`'s path over the shutter `[open, close]` (time codes) as a polyline
    /// parametrized by the shutter fraction `u` in `[0, 1]` (time = open + u (close -
    /// open)), within `tolerance` of the path; see [`Polyline::fit`]. The path is first
    /// converted to its exact cubic pieces over the shutter, so fitting evaluates a
    /// polynomial rather than the spline basis.
    ///
    /// # Panics
    /// When `i >= len()`.
    #[must_use]
    pub fn fit_polyline(&self, i: usize, open: f64, close: f64, tolerance: f32, max_segments: usize) -> Polyline {
        let path = self.shutter_path(i, open, close);
        Polyline::fit(|u| path.eval(u), 0.0, 1.0, tolerance, max_segments)
    }

    /// Point `i`'s path over `[open, close]` as cubic pieces in the shutter fraction.
    fn shutter_path(&self, i: usize, open: f64, close: f64) -> ShutterPath {
        let (l0, l1) = (self.local_time(open), self.local_time(close));
        if !(l0.is_finite() && l1.is_finite()) || l0 == l1 {
            return ShutterPath::constant(self.eval(i, open));
        }
        if let Some(v) = &self.velocities {
            let p = self.positions[0][i].as_dvec3();
            let v = v[i].as_dvec3();
            let a = self.accelerations.as_ref().map_or(DVec3::ZERO, |a| a[i].as_dvec3());
            let (d0, d1) = (self.seconds_from_sample(l0), self.seconds_from_sample(l1));
            let d = d1 - d0;
            let c = [p + v * d0 + a * (0.5 * d0 * d0), (v + a * d0) * d, a * (0.5 * d * d), DVec3::ZERO];
            return ShutterPath { pieces: vec![CubicPiece { u0: 0.0, inv_len: 1.0, c: c.map(|x| x.as_vec3()) }] };
        }
        let times = self.spline.times();
        let (lo, hi) = (l0.min(l1), l0.max(l1));
        let mut breaks = vec![l0];
        if l0 < l1 {
            breaks.extend(times.iter().copied().filter(|&t| t > lo && t < hi));
        } else {
            breaks.extend(times.iter().rev().copied().filter(|&t| t > lo && t < hi));
        }
        breaks.push(l1);
        let span = l1 - l0;
        let pieces = breaks
            .windows(2)
            .map(|w| {
                let (la, lb) = (w[0], w[1]);
                let (ua, ub) = ((la - l0) / span, (lb - l0) / span);
                let c = match self.spline.locate(0.5 * (la + lb)) {
                    Locate::Clamp(k) => [self.positions[k][i], Vec3::ZERO, Vec3::ZERO, Vec3::ZERO],
                    Locate::Segment(k, _) => {
                        let seg = self.spline.segment(k);
                        let (p, _) = seg.control_points(|j| self.positions[j][i]);
                        let tk = times[k];
                        power_basis(restrict_bezier(p, (la - tk) / seg.h, (lb - tk) / seg.h))
                    }
                };
                CubicPiece { u0: ua as f32, inv_len: (1.0 / (ub - ua)) as f32, c }
            })
            .collect();
        ShutterPath { pieces }
    }

    /// [`PointSamples::fit_polyline`] for every point, knots chosen per point.
    #[must_use]
    pub fn fit_polylines(&self, open: f64, close: f64, tolerance: f32, max_segments: usize) -> Vec<Polyline> {
        if !self.is_animated() {
            return self.positions[0].iter().map(|&p| Polyline::constant(p)).collect();
        }
        (0..self.len()).map(|i| self.fit_polyline(i, open, close, tolerance, max_segments)).collect()
    }
}

/// One cubic piece of a [`ShutterPath`]: `c0 + s (c1 + s (c2 + s c3))` with
/// `s = (u - u0) * inv_len`.
#[derive(Debug, Clone, Copy)]
struct CubicPiece {
    u0: f32,
    inv_len: f32,
    c: [Vec3; 4],
}

/// A point's exact path over the shutter as cubic pieces of the shutter fraction (the
/// spline segments clipped to the shutter), cheap to evaluate many times while fitting.
#[derive(Debug, Clone)]
struct ShutterPath {
    /// Ordered by `u0`; the first starts at 0.
    pieces: Vec<CubicPiece>,
}

impl ShutterPath {
    fn constant(p: Vec3) -> Self {
        Self { pieces: vec![CubicPiece { u0: 0.0, inv_len: 0.0, c: [p, Vec3::ZERO, Vec3::ZERO, Vec3::ZERO] }] }
    }

    #[inline]
    fn eval(&self, u: f32) -> Vec3 {
        let mut k = 0;
        while k + 1 < self.pieces.len() && self.pieces[k + 1].u0 <= u {
            k += 1;
        }
        let p = &self.pieces[k];
        let s = (u - p.u0) * p.inv_len;
        p.c[0] + s * (p.c[1] + s * (p.c[2] + s * p.c[3]))
    }
}

/// Power-basis coefficients of the cubic with Bézier control points `b`.
fn power_basis(b: [DVec3; 4]) -> [Vec3; 4] {
    [b[0], 3.0 * (b[1] - b[0]), 3.0 * (b[2] - 2.0 * b[1] + b[0]), b[3] - 3.0 * b[2] + 3.0 * b[1] - b[0]]
        .map(|x| x.as_vec3())
}

/// [`PointSamples`] evaluated at one time: the basis is computed once, each point is a
/// short weighted sum of at most four samples.
#[derive(Debug, Clone, Copy)]
pub struct PointEvaluator<'a> {
    rows: [&'a [Vec3]; 4],
    basis: Basis,
    /// Velocities and the time offset in seconds.
    velocity: Option<(&'a [Vec3], f32)>,
    /// Accelerations and half the squared time offset.
    acceleration: Option<(&'a [Vec3], f32)>,
}

impl PointEvaluator<'_> {
    /// Point `i`.
    ///
    /// # Panics
    /// When `i` is not a point index.
    #[inline]
    #[must_use]
    pub fn eval(&self, i: usize) -> Vec3 {
        let [r0, r1, r2, r3] = self.rows;
        let w = self.basis.weights;
        let mut p = match self.basis.len {
            1 => r0[i] * w[0],
            2 => r0[i] * w[0] + r1[i] * w[1],
            3 => r0[i] * w[0] + r1[i] * w[1] + r2[i] * w[2],
            _ => r0[i] * w[0] + r1[i] * w[1] + r2[i] * w[2] + r3[i] * w[3],
        };
        if let Some((v, dt)) = self.velocity {
            p += v[i] * dt;
            if let Some((a, half_dt2)) = self.acceleration {
                p += a[i] * half_dt2;
            }
        }
        p
    }

    /// The sample weights in use.
    #[must_use]
    pub fn basis(&self) -> Basis {
        self.basis
    }

    /// Writes points `0..out.len()` into `out`.
    ///
    /// # Panics
    /// When `out` is longer than the point count.
    pub fn eval_into(&self, out: &mut [Vec3]) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.eval(i);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathered_points_move_as_the_points_they_pick() {
        let sampled = PointSamples::new(
            vec![0.0, 1.0, 3.0],
            vec![vec![Vec3::X, Vec3::Y], vec![Vec3::Z, Vec3::ONE], vec![Vec3::Y, Vec3::X]],
        )
        .expect("valid");
        let moving = PointSamples::with_velocities(2.0, vec![Vec3::X, Vec3::Y], vec![Vec3::Z, Vec3::X], None, 24.0)
            .expect("valid")
            .scaled_about(2.0, 0.5);
        for s in [sampled, moving] {
            let g = s.gather(&[1, 0, 1]).expect("in range");
            assert_eq!(g.len(), 3);
            for t in [0.0, 0.5, 2.0, 2.7] {
                assert_eq!([g.eval(0, t), g.eval(1, t), g.eval(2, t)], [s.eval(1, t), s.eval(0, t), s.eval(1, t)]);
            }
            assert!(s.gather(&[2]).is_none());
        }
    }

    #[test]
    fn velocities_and_accelerations_follow_the_formula() {
        let p = Vec3::new(1.0, 2.0, 3.0);
        let v = Vec3::new(24.0, 0.0, -12.0);
        let a = Vec3::new(0.0, 48.0, 10.0);
        let s = PointSamples::with_velocities(10.0, vec![p], vec![v], Some(vec![a]), 24.0).expect("valid");
        assert!(s.is_animated());
        for t in [9.0, 9.5, 10.0, 10.25, 11.0, 13.0] {
            let d = ((t - 10.0) / 24.0) as f32;
            let want = p + v * d + 0.5 * a * d * d;
            let got = s.eval(0, t);
            assert!((got - want).length() < 1e-5, "t {t}: {got} vs {want}");
            let dv = (v + a * d) / 24.0;
            assert!((s.derivative(0, t) - dv).length() < 1e-5);
        }
        // Velocity only.
        let s = PointSamples::with_velocities(1.0, vec![p], vec![v], None, 24.0).expect("valid");
        assert!((s.eval(0, 25.0) - (p + v)).length() < 1e-5);
    }

    #[test]
    fn velocity_bounds_contain_the_parabola_and_are_tight() {
        let p = Vec3::ZERO;
        let v = Vec3::new(1.0, -1.0, 0.0);
        let a = Vec3::new(-2.0, 0.0, 0.0);
        let s = PointSamples::with_velocities(0.0, vec![p], vec![v], Some(vec![a]), 1.0).expect("valid");
        let b = s.bounds(0, -1.0, 2.0);
        for i in 0..=300 {
            let t = -1.0 + 3.0 * f64::from(i) / 300.0;
            assert!(b.contains(s.eval(0, t)), "{t}");
        }
        // x = t - t², max 0.25 at t = 0.5, min -2 at t = -1 and 2.
        assert!((b.max.x - 0.25).abs() < 1e-4 && (b.min.x + 2.0).abs() < 1e-4, "{b:?}");
        assert!((b.min.y + 2.0).abs() < 1e-4 && (b.max.y - 1.0).abs() < 1e-4);
    }

    #[test]
    fn blur_scale_remaps_time_about_the_frame() {
        let s = PointSamples::new(vec![0.0, 2.0], vec![vec![Vec3::ZERO], vec![Vec3::X * 2.0]]).expect("valid");
        let half = s.clone().scaled_about(1.0, 0.5);
        // time 2 -> 1 + (2 - 1) * 0.5 = 1.5
        assert!((half.eval(0, 2.0) - Vec3::X * 1.5).length() < 1e-6);
        assert!((half.derivative(0, 1.2) - Vec3::X * 0.5).length() < 1e-6);
        assert!(!s.clone().scaled_about(1.0, 0.0).is_animated());
        assert_eq!(s.clone().scaled_about(1.0, 0.0).eval(0, 2.0), Vec3::X);
        let twice = s.clone().scaled_about(1.0, 0.5).scaled_about(1.0, 0.5);
        assert!((twice.eval(0, 2.0) - Vec3::X * 1.25).length() < 1e-6);
        let b = half.bounds(0, 0.0, 2.0);
        assert!((b.min.x - 0.5).abs() < 1e-5 && (b.max.x - 1.5).abs() < 1e-5, "{b:?}");
        let d = s.clone().scaled_about(5.0, 1.0);
        assert_eq!(d.eval(0, 0.5), s.eval(0, 0.5));
    }

    #[test]
    fn bad_input_is_an_error() {
        let one = vec![Vec3::ZERO];
        assert_eq!(
            PointSamples::new(vec![0.0, f64::NAN], vec![one.clone(), one.clone()]),
            Err(TrajectoryError::UnorderedTimes)
        );
        assert_eq!(
            PointSamples::new(vec![1.0, 0.0], vec![one.clone(), one.clone()]),
            Err(TrajectoryError::UnorderedTimes)
        );
        assert_eq!(
            PointSamples::new(vec![0.0, 1.0], vec![one.clone()]),
            Err(TrajectoryError::LengthMismatch { expected: 2, found: 1 })
        );
        assert_eq!(
            PointSamples::new(vec![0.0, 1.0], vec![one.clone(), vec![Vec3::ZERO; 2]]),
            Err(TrajectoryError::LengthMismatch { expected: 1, found: 2 })
        );
        assert_eq!(PointSamples::new(vec![], vec![]), Err(TrajectoryError::Empty));
        assert_eq!(
            PointSamples::new(vec![0.0], vec![vec![Vec3::ZERO, Vec3::NAN]]),
            Err(TrajectoryError::NonFinite { sample: 0, index: 1 })
        );
        assert_eq!(
            PointSamples::with_velocities(0.0, one.clone(), vec![], None, 24.0),
            Err(TrajectoryError::LengthMismatch { expected: 1, found: 0 })
        );
        assert_eq!(
            PointSamples::with_velocities(0.0, one.clone(), one.clone(), Some(vec![]), 24.0),
            Err(TrajectoryError::LengthMismatch { expected: 1, found: 0 })
        );
        assert_eq!(
            PointSamples::with_velocities(0.0, one.clone(), one.clone(), None, 0.0),
            Err(TrajectoryError::InvalidTimeCodesPerSecond(0.0))
        );
        assert_eq!(
            PointSamples::with_velocities(f64::NAN, one.clone(), one.clone(), None, 24.0),
            Err(TrajectoryError::UnorderedTimes)
        );
        assert!(PointSamples::with_velocities(0.0, one.clone(), vec![Vec3::INFINITY], None, 24.0).is_err());
    }

    #[test]
    fn shutter_path_matches_eval() {
        let times = vec![0.0, 0.3, 1.0, 1.2, 2.0];
        let positions: Vec<Vec<Vec3>> = times
            .iter()
            .map(|&t: &f64| {
                let t = t as f32;
                vec![Vec3::new(t.sin() * 3.0, t * t, (3.0 * t).cos()), Vec3::new(-t, 2.0 * t, 1.0)]
            })
            .collect();
        let s = PointSamples::new(times, positions).expect("valid");
        let v = PointSamples::with_velocities(
            1.0,
            vec![Vec3::ONE],
            vec![Vec3::new(24.0, -12.0, 3.0)],
            Some(vec![Vec3::new(0.0, 100.0, -50.0)]),
            24.0,
        )
        .expect("valid");
        let cases = [
            (s.clone(), 0, 0.1, 1.9),
            (s.clone(), 1, -1.0, 3.0),
            (s.clone(), 0, 1.9, 0.1),
            (s.clone(), 0, 2.5, 3.0),
            (s.clone().scaled_about(1.0, -0.7), 0, 0.0, 2.0),
            (s.clone().scaled_about(1.0, 0.0), 0, 0.0, 2.0),
            (v.clone(), 0, 0.5, 1.5),
            (v.scaled_about(1.0, 2.0), 0, 0.5, 1.5),
        ];
        for (m, i, open, close) in cases {
            let path = m.shutter_path(i, open, close);
            for j in 0..=200 {
                let u = j as f32 / 200.0;
                let want = m.eval(i, open + (close - open) * f64::from(u));
                let got = path.eval(u);
                assert!((got - want).length() < 1e-4 * want.length().max(1.0), "u {u}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn nan_times_do_not_panic() {
        let s = PointSamples::new(vec![0.0, 1.0, 2.0], vec![vec![Vec3::ZERO], vec![Vec3::X], vec![Vec3::Y]])
            .expect("valid");
        assert_eq!(s.eval(0, f64::NAN), Vec3::ZERO);
        assert!(s.bounds(0, f64::NAN, 1.0).contains(Vec3::X));
        let v = PointSamples::with_velocities(0.0, vec![Vec3::ZERO], vec![Vec3::X], None, 24.0).expect("valid");
        assert_eq!(v.eval(0, f64::NAN), Vec3::ZERO);
        assert!(v.bounds(0, f64::NAN, f64::NAN).contains(Vec3::ZERO));
    }
}
