//! Curves (hair) as ribbons: USD `BasisCurves` evaluated with their basis,
//! tessellated into pieces at most [`SEGMENT_PIXELS`] long on screen and within
//! [`FLATNESS_PIXELS`] of the curve, and widened into ribbons that face the camera or
//! follow authored normals.
//!
//! The bases and wrap modes are UsdGeomBasisCurves' (see its schema documentation,
//! "Segment Indexing" and "Cubic Vertex Interpolation"):
//!
//! | basis | vstep | segments, nonperiodic | periodic | pinned |
//! |---|---|---|---|---|
//! | linear | 1 | `n - 1` | `n` | `n - 1` |
//! | bezier | 3 | `(n - 4) / 3 + 1` | `n / 3` | as nonperiodic |
//! | bspline, catmullRom | 1 | `n - 3` | `n` | `n - 1` |
//!
//! A pinned bspline or catmullRom curve gets a phantom control point before its first
//! and after its last (`2 P0 - P1`, `2 Pn-1 - Pn-2`), so that it starts and ends at
//! its end points. `vertex` widths and normals are evaluated with the curve's basis,
//! `varying` ones linearly per segment (one value per segment end), `uniform` ones
//! per curve, `constant` ones once.

use crate::{Input, Mesh, SceneError, VertexInput};
use glam::{Mat4, Vec3};
use rayon::prelude::*;
use streak_raster::Projection;
use streak_trajectory::{AnimatedTransform, PointSamples};

/// How the control points of a curve are joined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    Linear,
    Bezier,
    Bspline,
    CatmullRom,
}

impl Basis {
    /// The cubic weights of the four control points of a segment at `u` in [0, 1],
    /// and their derivatives with respect to `u` (linear: the first two only).
    #[must_use]
    pub fn weights(self, u: f32) -> ([f32; 4], [f32; 4]) {
        let (u2, u3) = (u * u, u * u * u);
        let s = 1.0 - u;
        match self {
            Self::Linear => ([s, u, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0]),
            Self::Bezier => (
                [s * s * s, 3.0 * u * s * s, 3.0 * u2 * s, u3],
                [-3.0 * s * s, 3.0 * s * s - 6.0 * u * s, 6.0 * u * s - 3.0 * u2, 3.0 * u2],
            ),
            Self::Bspline => (
                [
                    s * s * s / 6.0,
                    (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
                    (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0,
                    u3 / 6.0,
                ],
                [-0.5 * s * s, (3.0 * u2 - 4.0 * u) / 2.0, (-3.0 * u2 + 2.0 * u + 1.0) / 2.0, 0.5 * u2],
            ),
            Self::CatmullRom => (
                [
                    0.5 * (-u3 + 2.0 * u2 - u),
                    0.5 * (3.0 * u3 - 5.0 * u2 + 2.0),
                    0.5 * (-3.0 * u3 + 4.0 * u2 + u),
                    0.5 * (u3 - u2),
                ],
                [
                    0.5 * (-3.0 * u2 + 4.0 * u - 1.0),
                    0.5 * (9.0 * u2 - 10.0 * u),
                    0.5 * (-9.0 * u2 + 8.0 * u + 1.0),
                    0.5 * (3.0 * u2 - 2.0 * u),
                ],
            ),
        }
    }

    fn order(self) -> usize {
        if self == Self::Linear { 2 } else { 4 }
    }
}

/// What happens at a curve's ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Wrap {
    #[default]
    Nonperiodic,
    /// Closed: the last segment joins the end to the start.
    Periodic,
    /// Open, and bspline and catmullRom curves reach their end points.
    Pinned,
}

/// How many values a width or normal primvar has (UsdGeomPrimvar interpolation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Interpolation {
    /// One value.
    Constant,
    /// One per curve.
    Uniform,
    /// One per segment end, interpolated linearly.
    Varying,
    /// One per control point, interpolated with the basis.
    Vertex,
}

/// Values over the curves, with their interpolation.
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePrimvar<T> {
    pub values: Vec<T>,
    pub interpolation: Interpolation,
}

/// Curves as USD `BasisCurves` describe them.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    pub path: String,
    pub points: PointSamples,
    /// `curveVertexCounts`.
    pub vertex_counts: Vec<u32>,
    pub basis: Basis,
    pub wrap: Wrap,
    pub widths: CurvePrimvar<f32>,
    /// Authored normals (object space): the ribbons' facing normals. `None`: the
    /// ribbons face the camera.
    pub normals: Option<CurvePrimvar<Vec3>>,
    /// `displayColor`, for curves without a material of their own: the ribbons'
    /// per-vertex diffuse colour.
    pub colors: Option<CurvePrimvar<Vec3>>,
    pub world_from_object: AnimatedTransform,
    pub material: usize,
    pub blur_scale: f32,
}

/// How the curves are seen when they are tessellated: the camera at the shading
/// moment, and the projection that measures their length in pixels.
#[derive(Debug, Clone, Copy)]
pub struct RibbonView {
    /// The time code the ribbons are shaped at (the shading moment).
    pub time: f64,
    pub camera_from_world: Mat4,
    /// `None`: no measure of pixels; cubic segments get [`UNMEASURED_STEPS`] steps.
    pub projection: Option<Projection>,
    /// The longest a tessellated piece may be on screen (its projected chord), in
    /// pixels.
    pub segment_pixels: f32,
    /// The farthest a piece may stray from the curve on screen, in pixels: curved
    /// segments are cut finer than `segment_pixels` until each piece's chord is this
    /// close to the curve.
    pub flatness: f32,
}

/// The default longest piece on screen, in pixels. Four: on the 20k-hair fur ball
/// (480x360, 16 spp) pieces of 4 px render within 0.03 dB of pieces of 1 px against
/// a 256-spp reference in both shading modes, with a third of the triangles, and
/// pieces of 8 px lose 0.15 dB undersampled (the README has the figures).
pub const SEGMENT_PIXELS: f32 = 4.0;

/// The default flatness, in pixels: as `--motion-tolerance` for vertex paths.
pub const FLATNESS_PIXELS: f32 = 0.1;

impl RibbonView {
    /// Seen from `eye` (world space) at time code `time`, without a projection.
    #[must_use]
    pub fn from_eye(eye: Vec3, time: f64) -> Self {
        Self {
            time,
            camera_from_world: Mat4::from_translation(-eye),
            projection: None,
            segment_pixels: SEGMENT_PIXELS,
            flatness: FLATNESS_PIXELS,
        }
    }

    fn eye(&self) -> Vec3 {
        self.camera_from_world.inverse().transform_point3(Vec3::ZERO)
    }
}

/// Steps per cubic segment when no projection measures them.
pub const UNMEASURED_STEPS: u32 = 8;

/// The most pieces one segment is cut into.
pub const MAX_STEPS: u32 = 4096;

/// Samples of a segment used to measure its length on screen.
const MEASURE_STEPS: usize = 16;

/// One curve's segments: where its control points start in the point array, how
/// many it has, how many segments.
#[derive(Debug, Clone, Copy)]
struct Curve {
    start: usize,
    count: usize,
    segments: usize,
    /// Index of the curve (for uniform values) and of its first varying value.
    index: usize,
    varying_start: usize,
}

impl Curves {
    /// Segments of a curve of `n` control points, or `None` when `n` does not make
    /// a curve of this basis and wrap.
    #[must_use]
    pub fn segments(basis: Basis, wrap: Wrap, n: usize) -> Option<usize> {
        match (basis, wrap) {
            (Basis::Linear, Wrap::Periodic) => (n >= 3).then_some(n),
            (Basis::Linear, _) => (n >= 2).then(|| n - 1),
            (Basis::Bezier, Wrap::Periodic) => (n >= 3 && n.is_multiple_of(3)).then_some(n / 3),
            (Basis::Bezier, _) => (n >= 4 && (n - 4).is_multiple_of(3)).then(|| (n - 4) / 3 + 1),
            (_, Wrap::Nonperiodic) => (n >= 4).then(|| n - 3),
            (_, Wrap::Periodic) => (n >= 3).then_some(n),
            (_, Wrap::Pinned) => (n >= 2).then(|| n - 1),
        }
    }

    /// Segments of every curve.
    #[must_use]
    pub fn segment_count(&self) -> usize {
        self.curves().map(|c| c.iter().map(|c| c.segments).sum()).unwrap_or(0)
    }

    fn curves(&self) -> Result<Vec<Curve>, SceneError> {
        let mut out = Vec::with_capacity(self.vertex_counts.len());
        let (mut start, mut varying_start) = (0usize, 0usize);
        for (index, &count) in self.vertex_counts.iter().enumerate() {
            let count = count as usize;
            let segments = Self::segments(self.basis, self.wrap, count).ok_or_else(|| {
                SceneError::invalid(
                    &self.path,
                    "curveVertexCounts",
                    format!("curve {index} has {count} points, which make no {:?} {:?} curve", self.wrap, self.basis),
                )
            })?;
            out.push(Curve { start, count, segments, index, varying_start });
            start += count;
            varying_start += if self.wrap == Wrap::Periodic { segments } else { segments + 1 };
        }
        if start != self.points.len() {
            return Err(SceneError::invalid(
                &self.path,
                "curveVertexCounts",
                format!("counts add up to {start}, but there are {} points", self.points.len()),
            ));
        }
        Ok(out)
    }

    /// The control points (indices into a curve, `-1` and `count` for pinned
    /// phantoms) of segment `s`.
    fn controls(&self, curve: &Curve, s: usize) -> [isize; 4] {
        let n = curve.count as isize;
        let s = s as isize;
        let wrap = |i: isize| if self.wrap == Wrap::Periodic { i.rem_euclid(n) } else { i };
        match self.basis {
            Basis::Linear => [s, wrap(s + 1), 0, 0],
            Basis::Bezier => [3 * s, 3 * s + 1, 3 * s + 2, wrap(3 * s + 3)],
            _ if self.wrap == Wrap::Pinned => [s - 1, s, s + 1, s + 2],
            _ => [s, wrap(s + 1), wrap(s + 2), wrap(s + 3)],
        }
    }

    /// Control value `i` of `curve` from `values` (a pinned phantom extrapolated).
    fn control<T>(curve: &Curve, values: &[T], i: isize) -> T
    where
        T: Copy + std::ops::Mul<f32, Output = T> + std::ops::Sub<Output = T>,
    {
        let n = curve.count as isize;
        let at = |k: isize| values[curve.start + k.clamp(0, n - 1) as usize];
        if i < 0 {
            at(0) * 2.0 - at(1)
        } else if i >= n {
            at(n - 1) * 2.0 - at(n - 2)
        } else {
            at(i)
        }
    }

    /// Position and derivative of segment `s` of `curve` at `u` over `points`.
    fn eval(&self, curve: &Curve, points: &[Vec3], s: usize, u: f32) -> (Vec3, Vec3) {
        let (w, dw) = self.basis.weights(u);
        let c = self.controls(curve, s);
        let (mut p, mut d) = (Vec3::ZERO, Vec3::ZERO);
        for k in 0..self.basis.order() {
            let v = Self::control(curve, points, c[k]);
            p += v * w[k];
            d += v * dw[k];
        }
        (p, d)
    }

    /// A primvar's value on segment `s` of `curve` at `u`.
    fn primvar<T>(&self, pv: &CurvePrimvar<T>, curve: &Curve, s: usize, u: f32) -> T
    where
        T: Copy + Default + std::ops::Mul<f32, Output = T> + std::ops::Sub<Output = T> + std::ops::Add<Output = T>,
    {
        match pv.interpolation {
            Interpolation::Constant => pv.values[0],
            Interpolation::Uniform => pv.values[curve.index],
            Interpolation::Varying => {
                let ends = if self.wrap == Wrap::Periodic { curve.segments } else { curve.segments + 1 };
                let a = pv.values[curve.varying_start + s];
                let b = pv.values[curve.varying_start + (s + 1) % ends];
                a * (1.0 - u) + b * u
            }
            Interpolation::Vertex => {
                let (w, _) = self.basis.weights(u);
                let c = self.controls(curve, s);
                let mut out = T::default();
                for k in 0..self.basis.order() {
                    out = out + Self::control(curve, &pv.values, c[k]) * w[k];
                }
                out
            }
        }
    }

    fn check_primvar<T>(&self, pv: &CurvePrimvar<T>, curves: &[Curve], name: &str) -> Result<(), SceneError> {
        let needed = match pv.interpolation {
            Interpolation::Constant => 1,
            Interpolation::Uniform => curves.len(),
            Interpolation::Vertex => self.points.len(),
            Interpolation::Varying => {
                curves.iter().map(|c| c.segments + usize::from(self.wrap != Wrap::Periodic)).sum()
            }
        };
        if pv.values.len() != needed {
            return Err(SceneError::invalid(
                &self.path,
                name,
                format!("{} values for {:?} interpolation, which needs {needed}", pv.values.len(), pv.interpolation),
            ));
        }
        Ok(())
    }

    /// The largest second derivative of a segment on screen (pixels per unit of
    /// parameter squared) from its points at `MEASURE_STEPS + 1` even parameters: the
    /// second differences, and their linear extrapolation to the ends (a cubic's
    /// second derivative is linear in the parameter). 0 where a point is off screen.
    fn screen_bend(screen: &[Option<glam::Vec2>; MEASURE_STEPS + 1]) -> f32 {
        let h2 = (MEASURE_STEPS * MEASURE_STEPS) as f32;
        let second: [Option<glam::Vec2>; MEASURE_STEPS - 1] =
            std::array::from_fn(|k| match (screen[k], screen[k + 1], screen[k + 2]) {
                (Some(a), Some(b), Some(c)) => Some((a - 2.0 * b + c) * h2),
                _ => None,
            });
        let ends = [(second[0], second[1]), (second[second.len() - 1], second[second.len() - 2])]
            .map(|(a, b)| a.zip(b).map(|(a, b)| 2.0 * a - b));
        second.iter().chain(&ends).flatten().fold(0.0f32, |m, d| m.max(d.length()))
    }

    /// The parameters of the tessellation: per curve and segment, the number of
    /// steps, from the curve at the view's time.
    fn steps(&self, curves: &[Curve], view: &RibbonView) -> Vec<Vec<u32>> {
        let world = self.world_from_object.eval(view.time);
        let camera_from_object = view.camera_from_world * world;
        let at = self.points.eval_all(view.time);
        // Each curve measured on its own: in parallel, in order.
        curves
            .par_iter()
            .map(|curve| {
                (0..curve.segments)
                    .map(|s| match (self.basis, view.projection) {
                        (Basis::Linear, _) => 1,
                        (_, None) => UNMEASURED_STEPS,
                        (_, Some(projection)) => {
                            let mut pixels = 0.0f32;
                            let mut previous: Option<Vec3> = None;
                            // The segment on screen at MEASURE_STEPS + 1 parameters.
                            let mut screen = [None; MEASURE_STEPS + 1];
                            for k in 0..=MEASURE_STEPS {
                                let u = k as f32 / MEASURE_STEPS as f32;
                                let p = camera_from_object.transform_point3(self.eval(curve, &at, s, u).0);
                                screen[k] = projection.project(p).map(|p| p.truncate());
                                if let Some(q) = previous {
                                    // On screen: the projected chord (a piece seen end-on
                                    // is short there), else, off the depth range, its
                                    // length at its depth.
                                    pixels += match (screen[k], screen[k - 1]) {
                                        (Some(a), Some(b)) => (a - b).length(),
                                        _ => {
                                            let mid: Vec3 = (p + q) * 0.5;
                                            (p - q).length() * projection.pixels_per_unit(-mid.z)
                                        }
                                    };
                                }
                                previous = Some(p);
                            }
                            let long = pixels / view.segment_pixels.max(1e-3);
                            // A piece of parameter length h strays at most h^2 |P''| / 8
                            // from the curve.
                            let bend = Self::screen_bend(&screen);
                            let flat = (bend / (8.0 * view.flatness.max(1e-3))).sqrt();
                            let steps = long.max(flat).ceil();
                            if steps.is_finite() { (steps as u32).clamp(1, MAX_STEPS) } else { MAX_STEPS }
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Ribbons two vertices wide per tessellated point, built at every time sample of
    /// the points so they move as the curves do. Each vertex carries the curve's
    /// tangent (for hair shading) and its place across the ribbon (-1 or +1).
    ///
    /// # Errors
    /// When the counts do not make curves of this basis, do not add up to the point
    /// count, or widths or normals have the wrong length or are not finite.
    pub fn to_ribbons(&self, view: &RibbonView) -> Result<Mesh, SceneError> {
        let curves = self.curves()?;
        self.check_primvar(&self.widths, &curves, "widths")?;
        if self.widths.values.iter().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(SceneError::invalid(&self.path, "widths", "widths must be finite and >= 0"));
        }
        if let Some(normals) = &self.normals {
            self.check_primvar(normals, &curves, "normals")?;
            if normals.values.iter().any(|n| !n.is_finite()) {
                return Err(SceneError::invalid(&self.path, "normals", "normals must be finite"));
            }
        }
        if let Some(colors) = &self.colors {
            self.check_primvar(colors, &curves, "primvars:displayColor")?;
            if colors.values.iter().any(|c| !c.is_finite()) {
                return Err(SceneError::invalid(&self.path, "primvars:displayColor", "colours must be finite"));
            }
        }
        let steps = self.steps(&curves, view);
        let object_from_world = self.world_from_object.eval(view.time).inverse();
        let eye_object = object_from_world.transform_point3(view.eye());
        // Orthographic views face every ribbon along the view axis.
        let orthographic = view.projection.is_some_and(|p| p.is_orthographic());
        let view_back =
            object_from_world.transform_vector3(view.camera_from_world.inverse().transform_vector3(Vec3::Z));

        // Topology: per curve, its tessellated points in order (a periodic curve's
        // last piece joins its first point).
        let mut triangles = Vec::new();
        let mut params: Vec<(usize, usize, f32)> = Vec::new(); // (curve, segment, u)
        for (ci, curve) in curves.iter().enumerate() {
            let first = params.len() as u32;
            for (s, &k) in steps[ci].iter().enumerate() {
                for j in 0..k {
                    params.push((ci, s, j as f32 / k as f32));
                }
            }
            if self.wrap != Wrap::Periodic {
                params.push((ci, curve.segments - 1, 1.0));
            }
            let last = params.len() as u32 - 1;
            let mut link = |a: u32, b: u32| {
                let (a, b) = (2 * a, 2 * b);
                triangles.push([a, a + 1, b + 1]);
                triangles.push([a, b + 1, b]);
            };
            for i in first..last {
                link(i, i + 1);
            }
            if self.wrap == Wrap::Periodic {
                link(last, first);
            }
        }

        let mut positions = Vec::with_capacity(self.points.times().len());
        let mut normals = Vec::with_capacity(positions.capacity());
        let mut tangents = Vec::with_capacity(positions.capacity());
        for k in 0..self.points.times().len() {
            let p = self.points.sample(k);
            // Each tessellated point from its curve alone: in parallel, in order.
            let ribbon: Vec<([Vec3; 2], Vec3, Vec3)> = params
                .par_iter()
                .map(|&(ci, s, u)| {
                    let curve = &curves[ci];
                    let (at, d) = self.eval(curve, p, s, u);
                    let t = d.normalize_or(Vec3::Y);
                    let facing = match &self.normals {
                        Some(n) => self.primvar(n, curve, s, u),
                        None if orthographic => view_back,
                        None => eye_object - at,
                    };
                    let facing = facing.normalize_or(Vec3::Z);
                    let side = t.cross(facing).normalize_or(t.any_orthonormal_vector());
                    let half = 0.5 * self.primvar(&self.widths, curve, s, u) * side;
                    ([at - half, at + half], side.cross(t).normalize_or(facing), t)
                })
                .collect();
            positions.push(ribbon.iter().flat_map(|r| r.0).collect());
            normals.push(ribbon.iter().flat_map(|r| [r.1, r.1]).collect());
            tangents.push(ribbon.iter().flat_map(|r| [r.2, r.2]).collect());
        }
        let times = self.points.times().to_vec();
        let err = |e: streak_trajectory::TrajectoryError| SceneError::invalid(&self.path, "points", e.to_string());
        let points = if self.points.velocities().is_some() {
            // One sample moving with velocities: ribbon vertices move as the curve
            // points under them (the basis is linear in the points).
            let v = self.ribbon_vectors(&curves, &params, self.points.velocities());
            let a =
                self.points.accelerations().map(|_| self.ribbon_vectors(&curves, &params, self.points.accelerations()));
            let first = positions.into_iter().next().unwrap_or_default();
            PointSamples::with_velocities(times[0], first, v, a, self.points.time_codes_per_second()).map_err(err)?
        } else {
            PointSamples::new(times.clone(), positions).map_err(err)?
        };
        let across = (0..params.len()).flat_map(|_| [-1.0, 1.0]).collect();
        let inputs = match &self.colors {
            None => Vec::new(),
            Some(colors) => {
                let values = params
                    .iter()
                    .flat_map(|&(ci, s, u)| {
                        let c = self.primvar(colors, &curves[ci], s, u);
                        [c, c]
                    })
                    .collect();
                vec![VertexInput { input: Input::Diffuse, values, primvar: "primvars:displayColor".into() }]
            }
        };
        Ok(Mesh {
            path: self.path.clone(),
            points: points.into(),
            normals: Some(PointSamples::new(times.clone(), normals).map_err(err)?.into()),
            tangents: Some(PointSamples::new(times, tangents).map_err(err)?),
            world_from_object: self.world_from_object.clone(),
            triangles: triangles.into(),
            material: self.material,
            blur_scale: self.blur_scale,
            inputs: inputs.into(),
            across: Some(across),
        })
    }

    /// Per-point vectors (velocities, accelerations) carried to the ribbon vertices
    /// with the basis.
    fn ribbon_vectors(&self, curves: &[Curve], params: &[(usize, usize, f32)], values: Option<&[Vec3]>) -> Vec<Vec3> {
        let Some(values) = values else { return Vec::new() };
        params
            .iter()
            .flat_map(|&(ci, s, u)| {
                let v = self.eval(&curves[ci], values, s, u).0;
                [v, v]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strand(basis: Basis, wrap: Wrap, points: Vec<Vec3>) -> Curves {
        Curves {
            path: "/hair".into(),
            vertex_counts: vec![points.len() as u32],
            points: PointSamples::fixed(points),
            basis,
            wrap,
            widths: CurvePrimvar { values: vec![0.2], interpolation: Interpolation::Constant },
            normals: None,
            colors: None,
            world_from_object: AnimatedTransform::identity(),
            material: 0,
            blur_scale: 1.0,
        }
    }

    fn line() -> Vec<Vec3> {
        vec![Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)]
    }

    /// A view from z = 10 through a 640x480 perspective camera.
    fn measured_view(segment_pixels: f32, flatness: f32) -> (RibbonView, impl Fn(Vec3) -> glam::Vec2) {
        let projection = Projection::new(640, 480, 50.0, 36.0, [0.1, 100.0]);
        let camera_from_world = Mat4::from_translation(Vec3::new(0.0, 0.0, -10.0));
        let view = RibbonView { time: 0.0, camera_from_world, projection: Some(projection), segment_pixels, flatness };
        let screen =
            move |p: Vec3| projection.project(camera_from_world.transform_point3(p)).expect("in view").truncate();
        (view, screen)
    }

    /// A cubic Bezier at parameter `u`.
    fn bezier(c: &[Vec3], u: f32) -> Vec3 {
        let s = 1.0 - u;
        c[0] * (s * s * s) + c[1] * (3.0 * u * s * s) + c[2] * (3.0 * u * u * s) + c[3] * (u * u * u)
    }

    #[test]
    fn bent_pieces_stay_within_the_flatness_and_straight_ones_reach_the_segment_length() {
        // A tight arch (about 200 px across, bending through 180 degrees) and a
        // straight segment as long.
        let arch = vec![Vec3::new(-1.0, 0.0, 0.0), Vec3::new(-1.0, 1.3, 0.0), Vec3::new(1.0, 1.3, 0.0), Vec3::X];
        let straight = vec![Vec3::new(-1.0, 0.0, 0.0), Vec3::new(-0.3, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0), Vec3::X];
        for flatness in [0.1f32, 0.02] {
            let (view, screen) = measured_view(4.0, flatness);
            let pieces = |c: &[Vec3]| {
                let m = strand(Basis::Bezier, Wrap::Nonperiodic, c.to_vec()).to_ribbons(&view).expect("valid curves");
                m.triangles.len() / 2
            };
            // Every piece's chord on screen is within the flatness of the curve.
            let n = pieces(&arch);
            let mut worst = 0.0f32;
            for j in 0..n {
                let (u0, u1) = (j as f32 / n as f32, (j + 1) as f32 / n as f32);
                let (a, b) = (screen(bezier(&arch, u0)), screen(bezier(&arch, u1)));
                for k in 0..=32 {
                    let p = screen(bezier(&arch, u0 + (u1 - u0) * k as f32 / 32.0));
                    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    worst = worst.max((p - (a + (b - a) * t)).length());
                }
            }
            assert!(worst <= flatness * 1.05, "{n} pieces stray {worst} px (flatness {flatness})");
            // ... and not needlessly many: half as many would stray past it.
            let length: f32 = (0..256)
                .map(|k| {
                    (screen(bezier(&arch, (k + 1) as f32 / 256.0)) - screen(bezier(&arch, k as f32 / 256.0))).length()
                })
                .sum();
            assert!(n as f32 > length / 4.0, "{n} pieces along {length} px");
            let half = n / 2;
            let stray = (0..half)
                .map(|j| {
                    let (u0, u1) = (j as f32 / half as f32, (j + 1) as f32 / half as f32);
                    let (a, b) = (screen(bezier(&arch, u0)), screen(bezier(&arch, u1)));
                    let p = screen(bezier(&arch, 0.5 * (u0 + u1)));
                    let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                    (p - (a + (b - a) * t)).length()
                })
                .fold(0.0f32, f32::max);
            assert!(stray > flatness, "{half} pieces stray only {stray} px");

            // A straight segment is cut by length alone: 4 px pieces.
            let (a, b) = (screen(straight[0]), screen(straight[3]));
            let expected = ((b - a).length() / 4.0).ceil() as usize;
            assert_eq!(pieces(&straight), expected, "straight: {} px", (b - a).length());
        }
    }

    #[test]
    fn ribbon_faces_the_eye_with_the_curve_width() {
        let view = RibbonView::from_eye(Vec3::new(0.0, 1.0, 10.0), 0.0);
        let m = strand(Basis::Linear, Wrap::Nonperiodic, line()).to_ribbons(&view).expect("valid curves");
        assert_eq!(m.triangles.len(), 4);
        assert_eq!(m.points.len(), 6);
        let p = m.points.sample(0);
        assert!(((p[1] - p[0]).length() - 0.2).abs() < 1e-6);
        // Side vector is horizontal (perpendicular to the strand and the view).
        assert!((p[1] - p[0]).normalize().dot(Vec3::X).abs() > 0.999);
        let n = m.normals.as_ref().expect("ribbons have normals").sample(0)[0];
        assert!(n.dot(Vec3::Z).abs() > 0.999);
        assert_eq!(m.across.as_deref(), Some(&[-1.0, 1.0, -1.0, 1.0, -1.0, 1.0][..]));
        assert_eq!(m.tangents.as_ref().expect("tangents").sample(0)[2], Vec3::Y);
    }

    #[test]
    fn authored_normals_orient_the_ribbon() {
        let mut c = strand(Basis::Linear, Wrap::Nonperiodic, line());
        c.normals = Some(CurvePrimvar { values: vec![Vec3::X], interpolation: Interpolation::Constant });
        let m = c.to_ribbons(&RibbonView::from_eye(Vec3::new(0.0, 1.0, 10.0), 0.0)).expect("valid");
        let p = m.points.sample(0);
        // Facing +X whatever the eye: the ribbon spans Z.
        assert!((p[1] - p[0]).normalize().dot(Vec3::Z).abs() > 0.999);
        assert!(m.normals.as_ref().expect("normals").sample(0)[0].dot(Vec3::X) > 0.999);
    }

    #[test]
    fn every_basis_and_wrap_segments_as_the_schema_says() {
        use Basis::*;
        use Wrap::*;
        let cases = [
            (Linear, Nonperiodic, 5, Some(4)),
            (Linear, Periodic, 5, Some(5)),
            (Bezier, Nonperiodic, 7, Some(2)),
            (Bezier, Nonperiodic, 6, None),
            (Bezier, Periodic, 6, Some(2)),
            (Bspline, Nonperiodic, 6, Some(3)),
            (CatmullRom, Periodic, 6, Some(6)),
            (CatmullRom, Pinned, 6, Some(5)),
            (Bspline, Nonperiodic, 3, None),
        ];
        for (basis, wrap, n, want) in cases {
            assert_eq!(Curves::segments(basis, wrap, n), want, "{basis:?} {wrap:?} {n}");
        }
    }

    #[test]
    fn curves_pass_where_their_basis_says() {
        let cv = vec![Vec3::ZERO, Vec3::new(1.0, 2.0, 0.0), Vec3::new(3.0, 2.0, 0.0), Vec3::new(4.0, 0.0, 0.0)];
        let view = RibbonView::from_eye(Vec3::new(0.0, 0.0, 10.0), 0.0);
        let centre = |m: &Mesh, i: usize| {
            let p = m.points.sample(0);
            (p[2 * i] + p[2 * i + 1]) * 0.5
        };
        // Bezier: through the end points, the middle at (P0 + 3 P1 + 3 P2 + P3) / 8.
        let m = strand(Basis::Bezier, Wrap::Nonperiodic, cv.clone()).to_ribbons(&view).expect("valid");
        let steps = UNMEASURED_STEPS as usize;
        assert_eq!(m.points.len(), 2 * (steps + 1));
        assert!((centre(&m, 0) - cv[0]).length() < 1e-6);
        assert!((centre(&m, steps) - cv[3]).length() < 1e-6);
        assert!((centre(&m, steps / 2) - (cv[0] + 3.0 * cv[1] + 3.0 * cv[2] + cv[3]) / 8.0).length() < 1e-5);
        // Catmull-Rom: through the inner points; pinned, through every point.
        let m = strand(Basis::CatmullRom, Wrap::Nonperiodic, cv.clone()).to_ribbons(&view).expect("valid");
        assert!((centre(&m, 0) - cv[1]).length() < 1e-6 && (centre(&m, steps) - cv[2]).length() < 1e-5);
        let m = strand(Basis::CatmullRom, Wrap::Pinned, cv.clone()).to_ribbons(&view).expect("valid");
        for (i, p) in cv.iter().enumerate() {
            assert!((centre(&m, i * steps) - *p).length() < 1e-5, "point {i}");
        }
        // B-spline: starts at (P0 + 4 P1 + P2) / 6; pinned, at P0 and P3.
        let m = strand(Basis::Bspline, Wrap::Nonperiodic, cv.clone()).to_ribbons(&view).expect("valid");
        assert!((centre(&m, 0) - (cv[0] + 4.0 * cv[1] + cv[2]) / 6.0).length() < 1e-6);
        let m = strand(Basis::Bspline, Wrap::Pinned, cv.clone()).to_ribbons(&view).expect("valid");
        assert!((centre(&m, 0) - cv[0]).length() < 1e-6 && (centre(&m, 3 * steps) - cv[3]).length() < 1e-5);
        // Periodic: closed, no end point of its own.
        let m = strand(Basis::Bspline, Wrap::Periodic, cv.clone()).to_ribbons(&view).expect("valid");
        assert_eq!(m.points.len(), 2 * 4 * steps);
        assert_eq!(m.triangles.len(), 2 * 4 * steps);
    }

    #[test]
    fn widths_follow_their_interpolation() {
        let view = RibbonView::from_eye(Vec3::new(0.0, 1.0, 10.0), 0.0);
        let width = |m: &Mesh, i: usize| {
            let p = m.points.sample(0);
            (p[2 * i + 1] - p[2 * i]).length()
        };
        let mut c = strand(Basis::Linear, Wrap::Nonperiodic, line());
        c.widths = CurvePrimvar { values: vec![0.1, 0.3], interpolation: Interpolation::Varying };
        assert!(c.to_ribbons(&view).is_err(), "three segment ends need three values");
        c.widths.values = vec![0.1, 0.2, 0.4];
        let m = c.to_ribbons(&view).expect("valid");
        assert!((width(&m, 1) - 0.2).abs() < 1e-6 && (width(&m, 2) - 0.4).abs() < 1e-6);
        c.widths = CurvePrimvar { values: vec![0.5], interpolation: Interpolation::Uniform };
        assert!((width(&c.to_ribbons(&view).expect("valid"), 2) - 0.5).abs() < 1e-6);
        // Vertex widths on a cubic curve go through the basis.
        let mut c = strand(Basis::Bezier, Wrap::Nonperiodic, vec![Vec3::ZERO, Vec3::Y, Vec3::Y * 2.0, Vec3::Y * 3.0]);
        c.widths = CurvePrimvar { values: vec![0.0, 0.8, 0.8, 0.0], interpolation: Interpolation::Vertex };
        let m = c.to_ribbons(&view).expect("valid");
        assert!((width(&m, UNMEASURED_STEPS as usize / 2) - 0.6).abs() < 1e-5, "(3 + 3) / 8 * 0.8");
    }

    #[test]
    fn display_colors_become_the_ribbons_diffuse_colour() {
        let mut c = strand(Basis::Linear, Wrap::Nonperiodic, line());
        c.colors = Some(CurvePrimvar { values: vec![Vec3::X, Vec3::Y, Vec3::Z], interpolation: Interpolation::Vertex });
        let m = c.to_ribbons(&RibbonView::from_eye(Vec3::Z * 10.0, 0.0)).expect("valid");
        assert_eq!(m.inputs[0].input, Input::Diffuse);
        assert_eq!(m.inputs[0].values, [Vec3::X, Vec3::X, Vec3::Y, Vec3::Y, Vec3::Z, Vec3::Z]);
        c.colors = Some(CurvePrimvar { values: vec![Vec3::X; 2], interpolation: Interpolation::Vertex });
        assert!(c.to_ribbons(&RibbonView::from_eye(Vec3::Z, 0.0)).is_err());
    }

    #[test]
    fn bad_counts_name_the_attribute() {
        let view = RibbonView::from_eye(Vec3::Z, 0.0);
        let mut c = strand(Basis::Linear, Wrap::Nonperiodic, line());
        c.vertex_counts = vec![4];
        let e = c.to_ribbons(&view).expect_err("counts do not match");
        assert!(e.to_string().contains("/hair: curveVertexCounts"), "{e}");
        let c = strand(Basis::Bezier, Wrap::Nonperiodic, line());
        assert!(c.to_ribbons(&view).expect_err("3 points are no bezier").to_string().contains("curveVertexCounts"));
        let mut c = strand(Basis::Linear, Wrap::Nonperiodic, line());
        c.widths.values = vec![0.1, 0.2];
        assert!(c.to_ribbons(&view).expect_err("bad widths").to_string().contains("widths"));
    }
}
