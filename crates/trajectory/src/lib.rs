//! Point paths over the shutter.
//!
//! MINIMAL PLACEHOLDER API — being replaced by the full implementation (issue 4).
#![forbid(unsafe_code)]

use glam::{Mat4, Quat, Vec3};

/// Errors building a trajectory from sample data.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// Sample times are not finite and strictly increasing.
    UnorderedTimes,
    /// Sample arrays disagree in length.
    LengthMismatch { expected: usize, found: usize },
    /// No samples at all.
    Empty,
}

impl std::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::UnorderedTimes => f.write_str("time samples are not finite and strictly increasing"),
            Self::LengthMismatch { expected, found } => {
                write!(f, "time sample has {found} values, expected {expected}")
            }
            Self::Empty => f.write_str("no time samples"),
        }
    }
}
impl std::error::Error for TrajectoryError {}

/// Weights of the sample values that make up the value at one time:
/// `value = sum_j weights[j] * samples[start + j]` for `j < len`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Basis {
    pub start: usize,
    pub len: usize,
    pub weights: [f32; 4],
}

impl Basis {
    /// Applies the basis to a sample accessor `sample(k)`.
    #[inline]
    #[must_use]
    pub fn apply(&self, sample: impl Fn(usize) -> Vec3) -> Vec3 {
        let mut v = Vec3::ZERO;
        for j in 0..self.len {
            v += self.weights[j] * sample(self.start + j);
        }
        v
    }
}

/// Interpolation through a strictly increasing set of sample times (time codes),
/// shared by every point of one prim.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    times: Vec<f64>,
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

    #[must_use]
    pub fn times(&self) -> &[f64] {
        &self.times
    }

    /// Basis of the value at `time` (time code); clamped outside the sample range.
    #[must_use]
    pub fn basis(&self, time: f64) -> Basis {
        let n = self.times.len();
        if n == 1 || time <= self.times[0] {
            return Basis { start: 0, len: 1, weights: [1.0, 0.0, 0.0, 0.0] };
        }
        if time >= self.times[n - 1] {
            return Basis { start: n - 1, len: 1, weights: [1.0, 0.0, 0.0, 0.0] };
        }
        let k = self.times.partition_point(|&t| t <= time) - 1;
        let u = ((time - self.times[k]) / (self.times[k + 1] - self.times[k])) as f32;
        Basis { start: k, len: 2, weights: [1.0 - u, u, 0.0, 0.0] }
    }
}

/// The motion of a set of points (a mesh's vertices): time-sampled positions, or one
/// sample with velocities (and accelerations).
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
}

impl PointSamples {
    /// Time-sampled positions.
    ///
    /// # Errors
    /// When times are unordered or the arrays disagree in length.
    pub fn new(times: Vec<f64>, positions: Vec<Vec<Vec3>>) -> Result<Self, TrajectoryError> {
        let spline = Spline::new(times)?;
        if positions.len() != spline.times().len() {
            return Err(TrajectoryError::LengthMismatch {
                expected: spline.times().len(),
                found: positions.len(),
            });
        }
        let n = positions[0].len();
        if let Some(bad) = positions.iter().find(|p| p.len() != n) {
            return Err(TrajectoryError::LengthMismatch { expected: n, found: bad.len() });
        }
        Ok(Self {
            spline,
            positions,
            velocities: None,
            accelerations: None,
            time_codes_per_second: 24.0,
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
        }
    }

    /// One sample at `time` moving with `velocities` (and optionally `accelerations`),
    /// in units per second; `time_codes_per_second` converts time codes to seconds.
    ///
    /// # Errors
    /// When the arrays disagree in length.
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
        if let Some(a) = &accelerations {
            if a.len() != n {
                return Err(TrajectoryError::LengthMismatch { expected: n, found: a.len() });
            }
        }
        Ok(Self {
            spline: Spline::new(vec![time])?,
            positions: vec![positions],
            velocities: Some(velocities),
            accelerations,
            time_codes_per_second,
        })
    }

    #[must_use]
    pub fn len(&self) -> usize {
        self.positions[0].len()
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when the points move at all.
    #[must_use]
    pub fn is_animated(&self) -> bool {
        self.positions.len() > 1 || self.velocities.is_some()
    }

    #[must_use]
    pub fn times(&self) -> &[f64] {
        self.spline.times()
    }

    /// Positions at sample `k`.
    #[must_use]
    pub fn sample(&self, k: usize) -> &[Vec3] {
        &self.positions[k]
    }

    /// The precomputed weights for evaluating any point at `time`.
    #[must_use]
    pub fn evaluator(&self, time: f64) -> PointEvaluator<'_> {
        let dt = ((time - self.spline.times()[0]) / self.time_codes_per_second) as f32;
        PointEvaluator { samples: self, basis: self.spline.basis(time), dt }
    }

    /// Point `i` at `time` (time code).
    #[must_use]
    pub fn eval(&self, i: usize, time: f64) -> Vec3 {
        self.evaluator(time).eval(i)
    }
}

/// [`PointSamples`] evaluated at one time: the basis is computed once, each point is a
/// short weighted sum.
#[derive(Debug, Clone, Copy)]
pub struct PointEvaluator<'a> {
    samples: &'a PointSamples,
    basis: Basis,
    dt: f32,
}

impl PointEvaluator<'_> {
    #[inline]
    #[must_use]
    pub fn eval(&self, i: usize) -> Vec3 {
        let s = self.samples;
        let mut p = self.basis.apply(|k| s.positions[k][i]);
        if let Some(v) = &s.velocities {
            p += v[i] * self.dt;
            if let Some(a) = &s.accelerations {
                p += 0.5 * a[i] * self.dt * self.dt;
            }
        }
        p
    }
}

/// One xformOp's value, as USD authors it (angles in degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum XformOp {
    Translate(Vec3),
    Scale(Vec3),
    RotateX(f32),
    RotateY(f32),
    RotateZ(f32),
    /// Euler angles (degrees) applied in the named order (first letter first).
    Rotate(RotationOrder, Vec3),
    Orient(Quat),
    Transform(Mat4),
}

/// The order of a three-axis `xformOp:rotateXYZ`-style op.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotationOrder {
    Xyz,
    Xzy,
    Yxz,
    Yzx,
    Zxy,
    Zyx,
}

/// An xformOp with its time samples (time codes, strictly increasing).
#[derive(Debug, Clone, PartialEq)]
pub struct AnimatedOp {
    pub samples: Vec<(f64, XformOp)>,
    /// `!invert!` ops apply the inverse.
    pub inverse: bool,
}

/// A prim's local-to-world transform over time: the op stacks of the prim and its
/// ancestors, each interpolated op by op and composed at the requested time.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnimatedTransform {
    /// Op stacks from the root down to the prim; each in `xformOpOrder`.
    stacks: Vec<Vec<AnimatedOp>>,
}

impl AnimatedTransform {
    #[must_use]
    pub fn identity() -> Self {
        Self::default()
    }

    /// A transform that never changes.
    #[must_use]
    pub fn fixed(m: Mat4) -> Self {
        Self { stacks: vec![vec![AnimatedOp { samples: vec![(0.0, XformOp::Transform(m))], inverse: false }]] }
    }

    /// Appends a child's op stack (in `xformOpOrder`) below the current ones.
    #[must_use]
    pub fn then_local(mut self, ops: Vec<AnimatedOp>) -> Self {
        self.stacks.push(ops);
        self
    }

    /// Replaces everything above with a reset (`!resetXformStack!`).
    #[must_use]
    pub fn reset(mut self) -> Self {
        self.stacks.clear();
        self
    }

    #[must_use]
    pub fn is_animated(&self) -> bool {
        self.stacks.iter().flatten().any(|op| op.samples.len() > 1)
    }

    /// Every distinct sample time of every op.
    #[must_use]
    pub fn sample_times(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self.stacks.iter().flatten().flat_map(|op| op.samples.iter().map(|s| s.0)).collect();
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// World-from-local at `time` (time code).
    #[must_use]
    pub fn eval(&self, time: f64) -> Mat4 {
        let mut m = Mat4::IDENTITY;
        for op in self.stacks.iter().flatten() {
            let v = op_matrix(interpolate_op(&op.samples, time));
            m *= if op.inverse { v.inverse() } else { v };
        }
        m
    }
}

fn interpolate_op(samples: &[(f64, XformOp)], time: f64) -> XformOp {
    let n = samples.len();
    if n == 1 || time <= samples[0].0 {
        return samples[0].1;
    }
    if time >= samples[n - 1].0 {
        return samples[n - 1].1;
    }
    let k = samples.partition_point(|s| s.0 <= time) - 1;
    let (t0, a) = samples[k];
    let (t1, b) = samples[k + 1];
    let u = ((time - t0) / (t1 - t0)) as f32;
    match (a, b) {
        (XformOp::Translate(a), XformOp::Translate(b)) => XformOp::Translate(a.lerp(b, u)),
        (XformOp::Scale(a), XformOp::Scale(b)) => XformOp::Scale(a.lerp(b, u)),
        (XformOp::RotateX(a), XformOp::RotateX(b)) => XformOp::RotateX(a + (b - a) * u),
        (XformOp::RotateY(a), XformOp::RotateY(b)) => XformOp::RotateY(a + (b - a) * u),
        (XformOp::RotateZ(a), XformOp::RotateZ(b)) => XformOp::RotateZ(a + (b - a) * u),
        (XformOp::Rotate(o, a), XformOp::Rotate(_, b)) => XformOp::Rotate(o, a.lerp(b, u)),
        (XformOp::Orient(a), XformOp::Orient(b)) => XformOp::Orient(a.slerp(b, u)),
        (XformOp::Transform(a), XformOp::Transform(b)) => {
            let (sa, ra, ta) = a.to_scale_rotation_translation();
            let (sb, rb, tb) = b.to_scale_rotation_translation();
            XformOp::Transform(Mat4::from_scale_rotation_translation(sa.lerp(sb, u), ra.slerp(rb, u), ta.lerp(tb, u)))
        }
        _ => a,
    }
}

/// The matrix of one op value (column vectors: `p' = M * p`).
#[must_use]
pub fn op_matrix(op: XformOp) -> Mat4 {
    match op {
        XformOp::Translate(t) => Mat4::from_translation(t),
        XformOp::Scale(s) => Mat4::from_scale(s),
        XformOp::RotateX(a) => Mat4::from_rotation_x(a.to_radians()),
        XformOp::RotateY(a) => Mat4::from_rotation_y(a.to_radians()),
        XformOp::RotateZ(a) => Mat4::from_rotation_z(a.to_radians()),
        XformOp::Rotate(order, a) => {
            let (x, y, z) = (
                Mat4::from_rotation_x(a.x.to_radians()),
                Mat4::from_rotation_y(a.y.to_radians()),
                Mat4::from_rotation_z(a.z.to_radians()),
            );
            // rotateXYZ applies X first, then Y, then Z: M = Rz * Ry * Rx.
            match order {
                RotationOrder::Xyz => z * y * x,
                RotationOrder::Xzy => y * z * x,
                RotationOrder::Yxz => z * x * y,
                RotationOrder::Yzx => x * z * y,
                RotationOrder::Zxy => y * x * z,
                RotationOrder::Zyx => x * y * z,
            }
        }
        XformOp::Orient(q) => Mat4::from_quat(q.normalize()),
        XformOp::Transform(m) => m,
    }
}

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Self = Self { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    #[must_use]
    pub fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    #[must_use]
    pub fn union_point(self, p: Vec3) -> Self {
        Self { min: self.min.min(p), max: self.max.max(p) }
    }

    #[must_use]
    pub fn union(self, o: Self) -> Self {
        Self { min: self.min.min(o.min), max: self.max.max(o.max) }
    }

    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x
    }

    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }
}

/// A piecewise-linear path: knots at increasing parameters `t` (any unit, usually the
/// shutter fraction), evaluated by lerp.
#[derive(Debug, Clone, PartialEq)]
pub struct Polyline {
    pub knots: Vec<(f32, Vec3)>,
}

impl Polyline {
    /// The fewest-segments polyline (greedy refinement) that stays within `tolerance`
    /// of `path` on `[t0, t1]`, at most `max_segments` segments.
    #[must_use]
    pub fn fit(path: impl Fn(f32) -> Vec3, t0: f32, t1: f32, tolerance: f32, max_segments: usize) -> Self {
        let _ = (tolerance, max_segments);
        Self { knots: vec![(t0, path(t0)), (t1, path(t1))] }
    }

    #[inline]
    #[must_use]
    pub fn eval(&self, t: f32) -> Vec3 {
        let k = &self.knots;
        if k.len() == 1 || t <= k[0].0 {
            return k[0].1;
        }
        let last = k.len() - 1;
        if t >= k[last].0 {
            return k[last].1;
        }
        let i = k.partition_point(|kn| kn.0 <= t) - 1;
        let (ta, a) = k[i];
        let (tb, b) = k[i + 1];
        a.lerp(b, (t - ta) / (tb - ta))
    }

    /// Bounds of the path over `[t0, t1]`.
    #[must_use]
    pub fn bounds(&self, t0: f32, t1: f32) -> Aabb {
        let mut b = Aabb::from_point(self.eval(t0)).union_point(self.eval(t1));
        for &(t, p) in &self.knots {
            if t > t0 && t < t1 {
                b = b.union_point(p);
            }
        }
        b
    }
}
