//! Transform motion: xformOp values interpolated over time, then composed.

use glam::{DMat3, DMat4, DQuat, DVec3, DVec4, Mat4, Quat, Vec3};

use crate::error::{Locate, TrajectoryError, locate};

/// One xformOp's value, as USD authors it (angles in degrees).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum XformOp {
    /// `xformOp:translate`.
    Translate(Vec3),
    /// `xformOp:scale`.
    Scale(Vec3),
    /// `xformOp:rotateX`, degrees.
    RotateX(f32),
    /// `xformOp:rotateY`, degrees.
    RotateY(f32),
    /// `xformOp:rotateZ`, degrees.
    RotateZ(f32),
    /// Euler angles (degrees) applied in the named order (first letter first).
    Rotate(RotationOrder, Vec3),
    /// `xformOp:orient`, a unit quaternion (normalized on use; zero means identity).
    Orient(Quat),
    /// `xformOp:transform`, column vectors (`p' = M p`).
    Transform(Mat4),
}

/// The order of a three-axis `xformOp:rotateXYZ`-style op.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RotationOrder {
    /// X first, then Y, then Z.
    Xyz,
    /// X, Z, Y.
    Xzy,
    /// Y, X, Z.
    Yxz,
    /// Y, Z, X.
    Yzx,
    /// Z, X, Y.
    Zxy,
    /// Z, Y, X.
    Zyx,
}

impl XformOp {
    /// True when every component is finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        match *self {
            Self::Translate(v) | Self::Scale(v) | Self::Rotate(_, v) => v.is_finite(),
            Self::RotateX(a) | Self::RotateY(a) | Self::RotateZ(a) => a.is_finite(),
            Self::Orient(q) => q.is_finite(),
            Self::Transform(m) => m.is_finite(),
        }
    }

    /// The op's matrix, see [`op_matrix`].
    #[must_use]
    pub fn matrix(self) -> Mat4 {
        op_matrix(self)
    }

    /// The inverse of the op's matrix, see [`op_inverse_matrix`].
    #[must_use]
    pub fn inverse_matrix(self) -> Mat4 {
        op_inverse_matrix(self)
    }
}

/// `q` normalized, identity when it has no usable length.
fn unit_quat(q: Quat) -> DQuat {
    let q = q.as_dquat();
    let l = q.length();
    if l.is_finite() && l > 1e-30 { q / l } else { DQuat::IDENTITY }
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
        XformOp::Orient(q) => Mat4::from_quat(unit_quat(q).as_quat()),
        XformOp::Transform(m) => m,
    }
}

/// The inverse of [`op_matrix`] (`!invert!` ops), computed from the op value
/// (negated translation, reciprocal scale, transposed rotation). Singular ops fall
/// back to finite matrices instead of producing NaN: a zero scale component inverts
/// to zero (the pseudo-inverse), a singular `Transform` to the identity.
#[must_use]
pub fn op_inverse_matrix(op: XformOp) -> Mat4 {
    match op {
        XformOp::Translate(t) => Mat4::from_translation(-t),
        XformOp::Scale(s) => {
            let r = |x: f32| {
                let y = x.recip();
                if y.is_finite() { y } else { 0.0 }
            };
            Mat4::from_scale(Vec3::new(r(s.x), r(s.y), r(s.z)))
        }
        XformOp::RotateX(_) | XformOp::RotateY(_) | XformOp::RotateZ(_) | XformOp::Rotate(..) | XformOp::Orient(_) => {
            op_matrix(op).transpose()
        }
        XformOp::Transform(m) => inverse_or_identity(m),
    }
}

fn inverse_or_identity(m: Mat4) -> Mat4 {
    let d = m.determinant();
    if d != 0.0 && d.is_finite() {
        let inv = m.inverse();
        if inv.is_finite() {
            return inv;
        }
    }
    Mat4::IDENTITY
}

fn directed(op: XformOp, inverse: bool) -> Mat4 {
    if inverse { op_inverse_matrix(op) } else { op_matrix(op) }
}

/// Spherical interpolation of unit quaternions along the shorter arc.
fn slerp_shorter(a: DQuat, b: DQuat, u: f64) -> DQuat {
    let (b, d) = {
        let d = a.dot(b);
        if d < 0.0 { (-b, -d) } else { (b, d) }
    };
    if d > 1.0 - 1e-12 {
        // Nearly equal: normalized lerp (same axis, no division by sin 0).
        return (a * (1.0 - u) + b * u).normalize();
    }
    let theta = d.min(1.0).acos();
    let s = theta.sin();
    a * (((1.0 - u) * theta).sin() / s) + b * ((u * theta).sin() / s)
}

fn frobenius(m: DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

/// The orthogonal factor `Q` of the polar decomposition `a = Q S` (scaled Newton
/// iteration, Higham 1986), or `None` when `a` is singular or not finite.
fn polar_orthogonal(a: DMat3) -> Option<DMat3> {
    let norm = frobenius(a);
    if !(norm.is_finite() && norm > 0.0) {
        return None;
    }
    let det = a.determinant();
    if det.is_nan() || det.abs() <= 1e-10 * norm * norm * norm {
        return None;
    }
    let mut q = a;
    for _ in 0..64 {
        let inv = q.inverse();
        let g = (frobenius(inv) / frobenius(q)).sqrt();
        let next = (q * g + inv.transpose() * g.recip()) * 0.5;
        let delta = frobenius(next - q);
        q = next;
        if delta.is_nan() || delta <= 1e-14 * 3f64.sqrt() {
            break;
        }
    }
    q.is_finite().then_some(q)
}

/// A matrix sample prepared for interpolation: `M = T * R * S` with `R` a rotation and
/// `S` the remaining stretch (scale, shear and any mirror).
#[derive(Debug, Clone, Copy, PartialEq)]
struct MatrixSample {
    matrix: Mat4,
    translation: DVec3,
    linear: DMat3,
    /// The bottom row (`x_axis.w, y_axis.w, z_axis.w, w_axis.w`), lerped as is.
    projective: DVec4,
    /// Rotation and stretch; `None` when the 3x3 part is singular (zero scale).
    polar: Option<(DQuat, DMat3)>,
}

fn decompose(matrix: Mat4) -> MatrixSample {
    let d = matrix.as_dmat4();
    let linear = DMat3::from_mat4(d);
    let polar = polar_orthogonal(linear).map(|q| {
        // A mirror (negative determinant) stays in the stretch: R = -Q, S = -Q^T M.
        let r = if q.determinant() < 0.0 { -q } else { q };
        let rot = DQuat::from_mat3(&r).normalize();
        (rot, DMat3::from_quat(rot).transpose() * linear)
    });
    MatrixSample {
        matrix,
        translation: d.w_axis.truncate(),
        linear,
        projective: DVec4::new(d.x_axis.w, d.y_axis.w, d.z_axis.w, d.w_axis.w),
        polar,
    }
}

/// Interpolates matrix samples as transforms: lerp translation and stretch, slerp the
/// rotation along the shorter arc. A singular sample borrows the other's rotation (so
/// scaling from zero works); two singular samples are lerped element-wise.
fn interpolate_matrix(a: &MatrixSample, b: &MatrixSample, u: f64) -> Mat4 {
    let borrow = |q: DQuat, m: DMat3| DMat3::from_quat(q).transpose() * m;
    let (qa, sa, qb, sb) = match (a.polar, b.polar) {
        (Some((qa, sa)), Some((qb, sb))) => (qa, sa, qb, sb),
        (Some((qa, sa)), None) => (qa, sa, qa, borrow(qa, b.linear)),
        (None, Some((qb, sb))) => (qb, borrow(qb, a.linear), qb, sb),
        (None, None) => {
            let (ma, mb) = (a.matrix.as_dmat4(), b.matrix.as_dmat4());
            return (ma * (1.0 - u) + mb * u).as_mat4();
        }
    };
    let lin = DMat3::from_quat(slerp_shorter(qa, qb, u)) * (sa * (1.0 - u) + sb * u);
    let t = a.translation.lerp(b.translation, u);
    let w = a.projective.lerp(b.projective, u);
    DMat4::from_cols(lin.x_axis.extend(w.x), lin.y_axis.extend(w.y), lin.z_axis.extend(w.z), t.extend(w.w)).as_mat4()
}

/// Interpolates two op values at fraction `u` as USD does: lerp translate, scale and
/// rotation angles, slerp orient quaternions (shorter arc); matrices as transforms.
/// Values of different kinds (or Euler orders) hold the first.
fn interpolate_values(a: XformOp, b: XformOp, u: f64) -> XformOp {
    let lerp3 = |a: Vec3, b: Vec3| a.as_dvec3().lerp(b.as_dvec3(), u).as_vec3();
    let lerp1 = |a: f32, b: f32| (f64::from(a) + (f64::from(b) - f64::from(a)) * u) as f32;
    match (a, b) {
        (XformOp::Translate(a), XformOp::Translate(b)) => XformOp::Translate(lerp3(a, b)),
        (XformOp::Scale(a), XformOp::Scale(b)) => XformOp::Scale(lerp3(a, b)),
        (XformOp::RotateX(a), XformOp::RotateX(b)) => XformOp::RotateX(lerp1(a, b)),
        (XformOp::RotateY(a), XformOp::RotateY(b)) => XformOp::RotateY(lerp1(a, b)),
        (XformOp::RotateZ(a), XformOp::RotateZ(b)) => XformOp::RotateZ(lerp1(a, b)),
        (XformOp::Rotate(o, a), XformOp::Rotate(p, b)) if o == p => XformOp::Rotate(o, lerp3(a, b)),
        (XformOp::Orient(a), XformOp::Orient(b)) => {
            XformOp::Orient(slerp_shorter(unit_quat(a), unit_quat(b), u).as_quat())
        }
        (XformOp::Transform(a), XformOp::Transform(b)) => {
            XformOp::Transform(interpolate_matrix(&decompose(a), &decompose(b), u))
        }
        _ => a,
    }
}

/// An xformOp with its time samples (time codes, strictly increasing).
#[derive(Debug, Clone, PartialEq)]
pub struct AnimatedOp {
    /// `(time code, value)` pairs.
    pub samples: Vec<(f64, XformOp)>,
    /// `!invert!` ops apply the inverse.
    pub inverse: bool,
}

impl AnimatedOp {
    /// A validated op.
    ///
    /// # Errors
    /// When there are no samples, the times are not finite and strictly increasing, or
    /// a value is not finite.
    pub fn new(samples: Vec<(f64, XformOp)>, inverse: bool) -> Result<Self, TrajectoryError> {
        let op = Self { samples, inverse };
        op.validate()?;
        Ok(op)
    }

    /// An op that never changes.
    #[must_use]
    pub fn fixed(op: XformOp) -> Self {
        Self { samples: vec![(0.0, op)], inverse: false }
    }

    /// Checks what [`AnimatedOp::new`] checks (the fields are public).
    ///
    /// # Errors
    /// As [`AnimatedOp::new`].
    pub fn validate(&self) -> Result<(), TrajectoryError> {
        if self.samples.is_empty() {
            return Err(TrajectoryError::Empty);
        }
        if self.samples.iter().any(|s| !s.0.is_finite()) || self.samples.windows(2).any(|w| w[1].0 <= w[0].0) {
            return Err(TrajectoryError::UnorderedTimes);
        }
        match self.samples.iter().position(|s| !s.1.is_finite()) {
            Some(sample) => Err(TrajectoryError::NonFinite { sample, index: 0 }),
            None => Ok(()),
        }
    }

    /// True when the value changes over time.
    #[must_use]
    pub fn is_animated(&self) -> bool {
        self.samples.windows(2).any(|w| w[0].1 != w[1].1)
    }

    /// The op's value at `time` (time code), interpolated as USD does and clamped
    /// outside the samples (a NaN time gives the first). No samples: the identity.
    #[must_use]
    pub fn value_at(&self, time: f64) -> XformOp {
        let s = &self.samples;
        if s.is_empty() {
            return XformOp::Transform(Mat4::IDENTITY);
        }
        match locate(s.len(), |i| s[i].0, time) {
            Locate::Clamp(k) => s[k].1,
            Locate::Segment(k, u) => interpolate_values(s[k].1, s[k + 1].1, u),
        }
    }

    /// The op's matrix at `time`, inverted for `!invert!` ops.
    #[must_use]
    pub fn matrix_at(&self, time: f64) -> Mat4 {
        directed(self.value_at(time), self.inverse)
    }
}

/// One op prepared for fast evaluation.
#[derive(Debug, Clone, PartialEq)]
enum Step {
    /// A run of ops that never change, multiplied together.
    Fixed(Mat4),
    /// Value samples.
    Values { times: Vec<f64>, values: Vec<XformOp>, inverse: bool },
    /// Matrix samples, decomposed once.
    Matrices { times: Vec<f64>, samples: Vec<MatrixSample>, inverse: bool },
}

impl Step {
    fn new(op: &AnimatedOp) -> Self {
        let s = &op.samples;
        let Some(&(_, first)) = s.first() else { return Self::Fixed(Mat4::IDENTITY) };
        if !op.is_animated() {
            return Self::Fixed(directed(first, op.inverse));
        }
        let times = s.iter().map(|s| s.0).collect();
        let matrices: Option<Vec<Mat4>> = s
            .iter()
            .map(|s| match s.1 {
                XformOp::Transform(m) => Some(m),
                _ => None,
            })
            .collect();
        match matrices {
            Some(m) => Self::Matrices { times, samples: m.into_iter().map(decompose).collect(), inverse: op.inverse },
            None => Self::Values { times, values: s.iter().map(|s| s.1).collect(), inverse: op.inverse },
        }
    }

    #[inline]
    fn matrix(&self, time: f64) -> Mat4 {
        match self {
            Self::Fixed(m) => *m,
            Self::Values { times, values, inverse } => {
                let v = match locate(times.len(), |i| times[i], time) {
                    Locate::Clamp(k) => values[k],
                    Locate::Segment(k, u) => interpolate_values(values[k], values[k + 1], u),
                };
                directed(v, *inverse)
            }
            Self::Matrices { times, samples, inverse } => {
                let m = match locate(times.len(), |i| times[i], time) {
                    Locate::Clamp(k) => samples[k].matrix,
                    Locate::Segment(k, u) => interpolate_matrix(&samples[k], &samples[k + 1], u),
                };
                if *inverse { inverse_or_identity(m) } else { m }
            }
        }
    }
}

/// A prim's local-to-world transform over time: the op stacks of the prim and its
/// ancestors, each interpolated op by op and composed at the requested time.
///
/// Each op's *value* is interpolated (lerp for translate, scale and Euler angles,
/// shorter-arc slerp for orient), then the ops are composed, so a rotation animated by
/// angle follows an exact arc, even beyond 180 degrees between samples. Matrix samples
/// (`xformOp:transform`, as DCCs bake spinning objects) are decomposed by polar
/// decomposition into translation, rotation and stretch (scale, shear, mirror), the
/// rotation slerped along the shorter arc: two matrix samples more than 180 degrees
/// apart are therefore interpolated the short way round (the matrices alone cannot tell
/// which way the object spun; exporters must sample densely enough), and exactly 180
/// degrees is ambiguous. A sample with zero scale borrows its neighbour's rotation.
///
/// Static runs of ops are multiplied once at construction, so an unanimated transform
/// costs one matrix copy.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AnimatedTransform {
    /// Op stacks from the root down to the prim; each in `xformOpOrder`.
    stacks: Vec<Vec<AnimatedOp>>,
    /// The same ops, prepared; static runs folded.
    steps: Vec<Step>,
}

impl AnimatedTransform {
    /// The transform that does nothing.
    #[must_use]
    pub fn identity() -> Self {
        Self::default()
    }

    /// A transform that never changes.
    #[must_use]
    pub fn fixed(m: Mat4) -> Self {
        Self::identity().then_local(vec![AnimatedOp::fixed(XformOp::Transform(m))])
    }

    /// Appends a child's op stack (in `xformOpOrder`) below the current ones:
    /// world-from-child = world-from-parent * child-local. Ops are not validated (see
    /// [`AnimatedTransform::try_then_local`]); an op without samples is the identity.
    #[must_use]
    pub fn then_local(mut self, ops: Vec<AnimatedOp>) -> Self {
        for op in &ops {
            let step = Step::new(op);
            match (self.steps.last_mut(), step) {
                (Some(Step::Fixed(m)), Step::Fixed(n)) => *m *= n,
                (_, step) => self.steps.push(step),
            }
        }
        self.stacks.push(ops);
        self
    }

    /// [`AnimatedTransform::then_local`] after validating every op.
    ///
    /// # Errors
    /// The first op's error from [`AnimatedOp::validate`].
    pub fn try_then_local(self, ops: Vec<AnimatedOp>) -> Result<Self, TrajectoryError> {
        for op in &ops {
            op.validate()?;
        }
        Ok(self.then_local(ops))
    }

    /// Replaces everything above with a reset (`!resetXformStack!`).
    #[must_use]
    pub fn reset(mut self) -> Self {
        self.stacks.clear();
        self.steps.clear();
        self
    }

    /// The op stacks, root first.
    #[must_use]
    pub fn stacks(&self) -> &[Vec<AnimatedOp>] {
        &self.stacks
    }

    /// True when the transform changes over time.
    #[must_use]
    pub fn is_animated(&self) -> bool {
        self.steps.iter().any(|s| !matches!(s, Step::Fixed(_)))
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
        match self.steps.as_slice() {
            [] => Mat4::IDENTITY,
            [Step::Fixed(m)] => *m,
            steps => steps.iter().fold(Mat4::IDENTITY, |m, s| m * s.matrix(time)),
        }
    }

    /// [`AnimatedTransform::eval`] at each of `times`.
    #[must_use]
    pub fn eval_many(&self, times: &[f64]) -> Vec<Mat4> {
        times.iter().map(|&t| self.eval(t)).collect()
    }

    /// `eval(time)` applied to the point `p`.
    #[must_use]
    pub fn transform_point(&self, time: f64, p: Vec3) -> Vec3 {
        self.eval(time).transform_point3(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn op(samples: Vec<(f64, XformOp)>) -> AnimatedOp {
        AnimatedOp { samples, inverse: false }
    }

    #[test]
    fn rotate_z_by_value_goes_the_long_way() {
        // 0 -> 270 degrees: the angle is lerped, the point sweeps 3/4 of a circle.
        let x = AnimatedTransform::identity()
            .then_local(vec![op(vec![(0.0, XformOp::RotateZ(0.0)), (1.0, XformOp::RotateZ(270.0))])]);
        let p = x.transform_point(0.5, Vec3::X);
        let want = Vec3::new(135f32.to_radians().cos(), 135f32.to_radians().sin(), 0.0);
        assert!((p - want).length() < 1e-5, "{p}");
    }

    #[test]
    fn ops_compose_in_xform_op_order() {
        // translate then rotate: M = T * R, the rotation applies first to the point.
        let x = AnimatedTransform::identity().then_local(vec![
            AnimatedOp::fixed(XformOp::Translate(Vec3::X * 10.0)),
            op(vec![(0.0, XformOp::RotateZ(0.0)), (2.0, XformOp::RotateZ(180.0))]),
        ]);
        let p = x.transform_point(1.0, Vec3::X);
        assert!((p - Vec3::new(10.0, 1.0, 0.0)).length() < 1e-5, "{p}");
        assert!(x.is_animated());
        assert_eq!(x.sample_times(), vec![0.0, 2.0]);
        // Parent stacks apply outside.
        let child = AnimatedTransform::fixed(Mat4::from_scale(Vec3::splat(2.0)))
            .then_local(vec![AnimatedOp::fixed(XformOp::Translate(Vec3::X))]);
        assert!((child.transform_point(0.0, Vec3::ZERO) - Vec3::X * 2.0).length() < 1e-6);
        let reset = child.clone().reset().then_local(vec![AnimatedOp::fixed(XformOp::Translate(Vec3::X))]);
        assert!((reset.transform_point(0.0, Vec3::ZERO) - Vec3::X).length() < 1e-6);
        assert!(!child.is_animated());
    }

    #[test]
    fn orient_slerps_the_shorter_arc() {
        let a = Quat::from_rotation_z(0.0);
        let b = -Quat::from_rotation_z(90f32.to_radians()); // same rotation, far sign
        let x = AnimatedTransform::identity()
            .then_local(vec![op(vec![(0.0, XformOp::Orient(a)), (1.0, XformOp::Orient(b))])]);
        let p = x.transform_point(0.5, Vec3::X);
        let h = std::f32::consts::FRAC_1_SQRT_2;
        assert!((p - Vec3::new(h, h, 0.0)).length() < 1e-5, "{p}");
    }

    #[test]
    fn matrix_samples_are_slerped_and_reproduced() {
        let m0 = Mat4::from_scale_rotation_translation(Vec3::splat(2.0), Quat::IDENTITY, Vec3::ZERO);
        let m1 = Mat4::from_scale_rotation_translation(
            Vec3::splat(2.0),
            Quat::from_rotation_z(120f32.to_radians()),
            Vec3::new(0.0, 0.0, 4.0),
        );
        let x = AnimatedTransform::identity()
            .then_local(vec![op(vec![(0.0, XformOp::Transform(m0)), (1.0, XformOp::Transform(m1))])]);
        assert!(x.eval(0.0).abs_diff_eq(m0, 1e-6));
        assert!(x.eval(1.0).abs_diff_eq(m1, 1e-6));
        let p = x.transform_point(0.5, Vec3::X);
        let want = Vec3::new(2.0 * 60f32.to_radians().cos(), 2.0 * 60f32.to_radians().sin(), 2.0);
        assert!((p - want).length() < 1e-5, "{p}");
    }

    #[test]
    fn mirrored_and_zero_scale_matrices_stay_finite() {
        let mirror = |deg: f32| Mat4::from_rotation_z(deg.to_radians()) * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        let x = AnimatedTransform::identity().then_local(vec![op(vec![
            (0.0, XformOp::Transform(mirror(0.0))),
            (1.0, XformOp::Transform(mirror(90.0))),
        ])]);
        let m = x.eval(0.5);
        assert!(m.abs_diff_eq(mirror(45.0), 1e-5), "{m}");
        assert!(x.eval(0.0).abs_diff_eq(mirror(0.0), 1e-6));

        let zero = Mat4::from_scale(Vec3::ZERO);
        let full = Mat4::from_rotation_y(1.0);
        let x = AnimatedTransform::identity()
            .then_local(vec![op(vec![(0.0, XformOp::Transform(zero)), (1.0, XformOp::Transform(full))])]);
        for t in [0.0, 0.25, 0.5, 1.0] {
            let m = x.eval(t);
            assert!(m.is_finite(), "{t}: {m}");
        }
        assert!(x.eval(0.5).abs_diff_eq(full * Mat4::from_scale(Vec3::splat(0.5)), 1e-5));
        let both = AnimatedTransform::identity().then_local(vec![op(vec![
            (0.0, XformOp::Transform(zero)),
            (1.0, XformOp::Transform(Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0)))),
        ])]);
        assert!(both.eval(0.5).is_finite());
        // Inverse of singular ops.
        assert!(op_inverse_matrix(XformOp::Scale(Vec3::ZERO)).is_finite());
        assert!(op_inverse_matrix(XformOp::Transform(zero)).is_finite());
        assert!(op_matrix(XformOp::Orient(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0))).is_finite());
    }

    #[test]
    fn inverse_ops_invert() {
        for v in [
            XformOp::Translate(Vec3::new(1.0, 2.0, 3.0)),
            XformOp::Scale(Vec3::new(2.0, 4.0, 0.5)),
            XformOp::RotateX(30.0),
            XformOp::Rotate(RotationOrder::Zxy, Vec3::new(10.0, 20.0, 30.0)),
            XformOp::Orient(Quat::from_rotation_y(0.3)),
            XformOp::Transform(Mat4::from_cols_array(&[
                1.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.0, 1.0, 1.0, 1.0, 1.0,
            ])),
        ] {
            assert!((op_matrix(v) * op_inverse_matrix(v)).abs_diff_eq(Mat4::IDENTITY, 1e-5), "{v:?}");
        }
        let x = AnimatedTransform::identity().then_local(vec![AnimatedOp {
            samples: vec![(0.0, XformOp::Translate(Vec3::ZERO)), (1.0, XformOp::Translate(Vec3::X))],
            inverse: true,
        }]);
        assert!((x.transform_point(0.5, Vec3::ZERO) + Vec3::X * 0.5).length() < 1e-6);
    }

    #[test]
    fn bad_ops_do_not_panic_and_validate_reports_them() {
        let unordered = op(vec![(1.0, XformOp::RotateZ(0.0)), (0.0, XformOp::RotateZ(90.0))]);
        assert_eq!(unordered.validate(), Err(TrajectoryError::UnorderedTimes));
        let empty = op(vec![]);
        assert_eq!(empty.validate(), Err(TrajectoryError::Empty));
        let nan = op(vec![(0.0, XformOp::RotateZ(f32::NAN))]);
        assert_eq!(nan.validate(), Err(TrajectoryError::NonFinite { sample: 0, index: 0 }));
        assert!(AnimatedOp::new(vec![(f64::NAN, XformOp::RotateZ(0.0))], false).is_err());
        let x = AnimatedTransform::identity().then_local(vec![unordered, empty, nan]);
        for t in [-1.0, 0.5, 2.0, f64::NAN, f64::INFINITY] {
            let _ = x.eval(t);
        }
        let mixed = op(vec![(0.0, XformOp::RotateZ(0.0)), (1.0, XformOp::Translate(Vec3::X))]);
        assert!(AnimatedTransform::identity().then_local(vec![mixed]).eval(0.5).is_finite());
        assert!(
            AnimatedTransform::identity()
                .try_then_local(vec![op(vec![(0.0, XformOp::RotateZ(f32::INFINITY))])])
                .is_err()
        );
    }
}
