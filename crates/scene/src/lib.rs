//! The renderer's scene: what a front end (USD, or the built-in fur ball) produces and
//! the renderer consumes.
//!
//! Everything is plain data: triangle meshes whose vertices move along
//! [`PointSamples`] trajectories in object space, placed by an [`AnimatedTransform`]
//! (so rigid motion gives exact arcs), a [`Camera`] that owns the shutter, lights and
//! materials. Curves are evaluated with their basis and turned into ribbons ([`Curves::to_ribbons`]) so
//! that the renderer sees nothing but triangles. Times are USD time codes (`f64`)
//! throughout; the renderer maps shutter fractions to time codes with
//! [`Camera::shutter_time`].
//!
//! ```
//! let scene = streak_scene::builtin::fur_ball();
//! assert!(scene.validate().is_ok());
//! assert!(scene.triangle_count() > 10_000);
//! ```

pub mod builtin;
mod curves;
mod normals;

pub use curves::{
    Basis, CurvePrimvar, Curves, FLATNESS_PIXELS, Interpolation, MAX_STEPS, RibbonView, SEGMENT_PIXELS,
    UNMEASURED_STEPS, Wrap,
};
pub use normals::{vertex_normals, vertex_tangents};
pub use streak_raster::{ConformPolicy, Lens, Projection, ProjectionMode};
pub use streak_shade::{Input, Light, Material, Model, TextureInput};
pub use streak_trajectory::{AnimatedTransform, PointSamples};

use glam::{Mat3, Mat4, Vec3};
use std::sync::Arc;

/// A problem with scene data, naming the prim and attribute it comes from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The data is present but not usable.
    #[error("{prim}: {attribute}: {message}")]
    Invalid { prim: String, attribute: String, message: String },
}

impl SceneError {
    pub fn invalid(prim: impl Into<String>, attribute: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid { prim: prim.into(), attribute: attribute.into(), message: message.into() }
    }
}

/// A triangle mesh with per-vertex motion.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Prim path (or a descriptive name), for errors and stats.
    pub path: String,
    /// Vertex positions in object space over time. Geometry is shared (`Arc`):
    /// the instances of one prototype hold one copy of it.
    pub points: Arc<PointSamples>,
    /// Per-vertex normals in object space, sampled like `points` (interpolated and
    /// renormalized). `None`: the renderer uses the triangle's geometric normal.
    pub normals: Option<Arc<PointSamples>>,
    /// Per-vertex fibre tangents for hair ribbons, in object space.
    pub tangents: Option<PointSamples>,
    /// World from object, over time.
    pub world_from_object: AnimatedTransform,
    pub triangles: Arc<Vec<[u32; 3]>>,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// USD `motion:blurScale`: scales this prim's motion about the frame time.
    pub blur_scale: f32,
    /// Material inputs that vary over the surface, one value per vertex each
    /// (primvars, interpolated by barycentrics at the shading point; they do not
    /// move). They replace the material's values of those inputs.
    pub inputs: Arc<Vec<VertexInput>>,
    /// For ribbons: each vertex's place across the ribbon, -1 on one edge and +1 on
    /// the other (the `+1` edge lies along `tangent x normal`), for hair shaders
    /// that model the fibre's cross-section. streak's Kajiya-Kay shader needs only
    /// the tangent: its diffuse and specular terms already integrate over the
    /// fibre's width.
    pub across: Option<Vec<f32>>,
}

/// One material input given per vertex (see [`Material::varied`]).
#[derive(Debug, Clone, PartialEq)]
pub struct VertexInput {
    pub input: Input,
    /// One value per vertex; scalar inputs use the first component.
    pub values: Vec<Vec3>,
    /// The primvar the values come from (for errors).
    pub primvar: String,
}

impl Mesh {
    /// Checks indices against the point count and that every sample is finite.
    ///
    /// # Errors
    /// The first problem found, naming this mesh and the attribute.
    pub fn validate(&self, material_count: usize) -> Result<(), SceneError> {
        let n = self.points.len();
        if let Some(t) = self.triangles.iter().find(|t| t.iter().any(|&i| i as usize >= n)) {
            return Err(SceneError::invalid(
                &self.path,
                "faceVertexIndices",
                format!("index {} out of range for {n} points", t.iter().max().copied().unwrap_or(0)),
            ));
        }
        check_finite(&self.path, "points", &self.points)?;
        for (name, attr) in [("normals", self.normals.as_deref()), ("tangents", self.tangents.as_ref())] {
            if let Some(a) = attr {
                if a.len() != n {
                    return Err(SceneError::invalid(&self.path, name, format!("{} values for {n} points", a.len())));
                }
                check_finite(&self.path, name, a)?;
            }
        }
        if let Some(across) = &self.across
            && across.len() != n
        {
            return Err(SceneError::invalid(&self.path, "across", format!("{} values for {n} points", across.len())));
        }
        for input in self.inputs.iter() {
            if input.values.len() != n {
                let message = format!("{} values for {n} points", input.values.len());
                return Err(SceneError::invalid(&self.path, &input.primvar, message));
            }
            if let Some(i) = input.values.iter().position(|v| !v.is_finite()) {
                return Err(SceneError::invalid(&self.path, &input.primvar, format!("value {i} is not finite")));
            }
        }
        if self.material >= material_count {
            return Err(SceneError::invalid(&self.path, "material:binding", "material index out of range"));
        }
        if !self.blur_scale.is_finite() || self.blur_scale < 0.0 {
            return Err(SceneError::invalid(&self.path, "motion:blurScale", "must be finite and >= 0"));
        }
        Ok(())
    }
}

fn check_finite(prim: &str, attribute: &str, samples: &PointSamples) -> Result<(), SceneError> {
    for k in 0..samples.times().len() {
        if let Some(i) = samples.sample(k).iter().position(|p| !p.is_finite()) {
            return Err(SceneError::invalid(
                prim,
                attribute,
                format!("value {i} at time {} is not finite", samples.times()[k]),
            ));
        }
    }
    Ok(())
}

/// A camera (USD `UsdGeomCamera`): looks down its local -Z with +Y up.
///
/// [`Camera::default`] holds UsdGeomCamera's schema fallbacks, the values of every
/// attribute a stage leaves unauthored.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub path: String,
    pub world_from_camera: AnimatedTransform,
    /// Focal length, apertures and aperture offsets share one unit (USD: tenths of a
    /// scene unit, i.e. mm for centimetre scenes).
    pub focal_length: f32,
    pub horizontal_aperture: f32,
    pub vertical_aperture: f32,
    /// Moves the film window right (positive), in aperture units.
    pub horizontal_aperture_offset: f32,
    /// Moves the film window up (positive), in aperture units.
    pub vertical_aperture_offset: f32,
    /// Perspective or orthographic (orthographic apertures are tenths of scene units
    /// of the view volume's width and height; the focal length is not used).
    pub projection: ProjectionMode,
    /// Near and far clipping distances (scene units).
    pub clipping_range: [f32; 2],
    /// Shutter open and close, in time codes relative to the frame.
    pub shutter_open: f64,
    pub shutter_close: f64,
}

impl Default for Camera {
    /// UsdGeomCamera's fallbacks: a 50 mm lens on a 20.955 x 15.2908 back (35 mm
    /// Academy), centred, perspective, clipping 1 .. 1,000,000, a closed shutter (0, 0),
    /// at the origin.
    fn default() -> Self {
        Self {
            path: "/camera".into(),
            world_from_camera: AnimatedTransform::identity(),
            focal_length: 50.0,
            horizontal_aperture: 20.955,
            vertical_aperture: 15.2908,
            horizontal_aperture_offset: 0.0,
            vertical_aperture_offset: 0.0,
            projection: ProjectionMode::Perspective,
            clipping_range: [1.0, 1.0e6],
            shutter_open: 0.0,
            shutter_close: 0.0,
        }
    }
}

impl Camera {
    /// A camera at `eye` looking at `target` with USD's default back, clipping
    /// 0.01 .. 1e6 and a shutter of -0.25 .. 0.25.
    #[must_use]
    pub fn look_at(eye: Vec3, target: Vec3, focal_length: f32) -> Self {
        let camera_from_world = Mat4::look_at_rh(eye, target, Vec3::Y);
        Self {
            world_from_camera: AnimatedTransform::fixed(camera_from_world.inverse()),
            focal_length,
            clipping_range: [0.01, 1.0e6],
            shutter_open: -0.25,
            shutter_close: 0.25,
            ..Self::default()
        }
    }

    /// The time code at shutter fraction `u` of `frame` (pbrt's `SampleTime`).
    #[must_use]
    pub fn shutter_time(&self, frame: f64, u: f64) -> f64 {
        frame + self.shutter_open + (self.shutter_close - self.shutter_open) * u
    }

    /// The lens as the rasterizer takes it.
    #[must_use]
    pub fn lens(&self) -> Lens {
        Lens {
            focal_length: self.focal_length,
            horizontal_aperture: self.horizontal_aperture,
            vertical_aperture: self.vertical_aperture,
            horizontal_offset: self.horizontal_aperture_offset,
            vertical_offset: self.vertical_aperture_offset,
            projection: self.projection,
            clipping: self.clipping_range,
        }
    }

    /// Checks the lens and the transform at every time code of the shutter of
    /// `frame` the renderer can use (`motion`: the whole shutter, else the frame).
    ///
    /// # Errors
    /// The first problem, naming this camera and the attribute.
    pub fn validate(&self, frame: f64, motion: bool) -> Result<(), SceneError> {
        let bad = |attribute: &str, message: String| Err(SceneError::invalid(&self.path, attribute, message));
        // Bounds that keep every projection's pixel scales finite, at any resolution
        // the renderer accepts, with any pixel aspect ratio Scene::validate accepts.
        let (lo, hi) = LENS_RANGE;
        let in_range = |x: f32| (lo..=hi).contains(&x);
        if self.projection == ProjectionMode::Perspective && !in_range(self.focal_length) {
            return bad(
                "focalLength",
                format!("{} is not a focal length between {lo:e} and {hi:e}", self.focal_length),
            );
        }
        for (name, value) in
            [("horizontalAperture", self.horizontal_aperture), ("verticalAperture", self.vertical_aperture)]
        {
            if !in_range(value) {
                return bad(name, format!("{value} is not an aperture between {lo:e} and {hi:e}"));
            }
        }
        for (name, value) in [
            ("horizontalApertureOffset", self.horizontal_aperture_offset),
            ("verticalApertureOffset", self.vertical_aperture_offset),
        ] {
            if !value.is_finite() || value.abs() > hi {
                return bad(name, format!("{value} is not an offset between -{hi:e} and {hi:e}"));
            }
        }
        let [near, far] = self.clipping_range;
        if !(near.is_finite() && far.is_finite() && near > 0.0 && far > near) {
            return bad("clippingRange", format!("({near}, {far}) is not a range 0 < near < far"));
        }
        if !(self.shutter_open.is_finite() && self.shutter_close.is_finite() && self.shutter_close >= self.shutter_open)
        {
            return bad("shutter:close", "shutter must close at or after it opens".into());
        }
        let mut previous: Option<(f64, f32)> = None;
        for time in self.transform_check_times(frame, motion) {
            let m = self.world_from_camera.eval(time);
            let det = Mat3::from_mat4(m).determinant();
            if let Some((before, sign)) = previous
                && det.signum() != sign
            {
                let message = format!(
                    "the world-from-camera transform (its ops and its ancestors') collapses between times {before} \
                     and {time} (a scale through zero: its determinant changes sign)"
                );
                return bad("xformOpOrder", message);
            }
            previous = Some((time, det.signum()));
            if let Some(problem) = degenerate(m) {
                let message =
                    format!("the world-from-camera transform (its ops and its ancestors') at time {time} {problem}");
                return bad("xformOpOrder", message);
            }
        }
        Ok(())
    }

    /// In time order: the frame, the shutter's ends, every transform sample between
    /// them and a uniform grid over the shutter (interpolated ops can pass through a
    /// singular matrix between samples, a scale crossing zero say: the determinant
    /// then changes sign between two of these times).
    fn transform_check_times(&self, frame: f64, motion: bool) -> Vec<f64> {
        let mut times = vec![frame];
        let (open, close) = (self.shutter_time(frame, 0.0), self.shutter_time(frame, 1.0));
        if motion && close > open {
            const STEPS: u32 = 64;
            times.extend((0..=STEPS).map(|i| self.shutter_time(frame, f64::from(i) / f64::from(STEPS))));
            times.extend(self.world_from_camera.sample_times().into_iter().filter(|t| (open..=close).contains(t)));
        }
        times.sort_by(f64::total_cmp);
        times.dedup();
        times
    }
}

/// The range of focal lengths and apertures [`Camera::validate`] accepts (and the
/// largest aperture offset).
pub const LENS_RANGE: (f32, f32) = (1e-4, 1e8);

/// The range of pixel aspect ratios [`Scene::validate`] accepts.
pub const PIXEL_ASPECT_RANGE: (f32, f32) = (1e-4, 1e4);

/// Why `m` cannot place a camera: not finite, or (nearly) singular, as a zero scale
/// makes it; `None` when it is fine.
fn degenerate(m: Mat4) -> Option<&'static str> {
    if !m.is_finite() {
        return Some("is not finite");
    }
    let m3 = Mat3::from_mat4(m);
    let size = m3.x_axis.length() * m3.y_axis.length() * m3.z_axis.length();
    // |det| equals `size` for a rotation times any scale, and falls to 0 as the
    // axes collapse onto a plane or a line.
    if !(size > 0.0 && m3.determinant().abs() > 1e-6 * size && size.is_finite()) {
        return Some("is singular (a zero scale, or axes collapsed onto a plane)");
    }
    if !m.inverse().is_finite() {
        return Some("cannot be inverted");
    }
    None
}

/// The light a stage without lights is rendered with: usdview's default, a distant
/// light travelling along the camera's view direction (a headlight), moving with the
/// camera. It casts no shadows (they would fall behind what they light, out of view).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Headlight {
    pub color: Vec3,
    /// Irradiance on a surface facing the camera. The default, pi, makes a white
    /// Lambertian surface facing the camera render its albedo exactly.
    pub intensity: f32,
}

impl Default for Headlight {
    fn default() -> Self {
        Self { color: Vec3::ONE, intensity: std::f32::consts::PI }
    }
}

impl Headlight {
    /// The distant light it is when `camera` is placed as it is at time code `time`:
    /// along the camera's -Z in world space.
    #[must_use]
    pub fn light(&self, camera: &Camera, time: f64) -> Light {
        let direction = camera.world_from_camera.eval(time).transform_vector3(Vec3::NEG_Z);
        Light::distant(direction, self.color, self.intensity, 0.0).with_shadows(false)
    }
}

/// Everything the renderer needs for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Where the scene came from (a file name, or `<built-in fur ball>`).
    pub source: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    /// Per material (by index into `materials`; missing entries have none), the
    /// inputs it reads from textures.
    pub textures: Vec<Vec<TextureInput>>,
    pub lights: Vec<Light>,
    /// Lights that move during the shutter: `(index into lights, the light in its own
    /// space, its world transform)`. The renderer places them at each moment it
    /// shades; `lights` holds them at the frame.
    pub light_motion: Vec<(usize, Light, AnimatedTransform)>,
    /// The default light, for stages without lights (`None`: only [`Scene::lights`]).
    pub headlight: Option<Headlight>,
    pub camera: Option<Camera>,
    /// The frame to render, as a time code.
    pub frame: f64,
    pub time_codes_per_second: f64,
    /// From RenderSettings `resolution`, if any.
    pub resolution: Option<[u32; 2]>,
    /// False when RenderSettings `disableMotionBlur` is set.
    pub motion_blur: bool,
    /// RenderSettings `aspectRatioConformPolicy`: how the camera's aperture is fitted
    /// to an image of another aspect ratio.
    pub aspect_ratio_conform_policy: ConformPolicy,
    /// RenderSettings `pixelAspectRatio`: pixel width over pixel height.
    pub pixel_aspect_ratio: f32,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            source: String::new(),
            meshes: Vec::new(),
            materials: vec![Material::default()],
            lights: Vec::new(),
            light_motion: Vec::new(),
            textures: Vec::new(),
            headlight: None,
            camera: None,
            frame: 0.0,
            time_codes_per_second: 24.0,
            resolution: None,
            motion_blur: true,
            // UsdRenderSettings' fallbacks.
            aspect_ratio_conform_policy: ConformPolicy::ExpandAperture,
            pixel_aspect_ratio: 1.0,
        }
    }
}

impl Scene {
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
    }

    /// Points of every mesh, together.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.meshes.iter().map(|m| m.points.len()).sum()
    }

    /// The lights to shade with when `camera` looks at the scene as it does at time
    /// code `time`: [`Scene::lights`] and the headlight, if any.
    #[must_use]
    pub fn lights_at(&self, camera: &Camera, time: f64) -> Vec<Light> {
        let mut lights = self.lights.clone();
        lights.extend(self.headlight.map(|h| h.light(camera, time)));
        lights
    }

    /// Bytes of the meshes' geometry (points, normals, tangents, triangles,
    /// per-vertex inputs), counting what several meshes share (the instances of a
    /// prototype) once.
    #[must_use]
    pub fn geometry_bytes(&self) -> usize {
        use std::collections::HashSet;
        let mut seen: HashSet<usize> = HashSet::new();
        let mut once = |ptr: usize, bytes: usize| if seen.insert(ptr) { bytes } else { 0 };
        let samples = |s: &PointSamples| {
            let per_time = s.len() * std::mem::size_of::<Vec3>();
            let moving = usize::from(s.velocities().is_some()) + usize::from(s.accelerations().is_some());
            per_time * (s.times().len() + moving)
        };
        let mut total = 0;
        for m in &self.meshes {
            total += once(Arc::as_ptr(&m.points) as usize, samples(&m.points));
            if let Some(n) = &m.normals {
                total += once(Arc::as_ptr(n) as usize, samples(n));
            }
            total += m.tangents.as_ref().map_or(0, samples);
            total += once(Arc::as_ptr(&m.triangles) as usize, m.triangles.len() * 12);
            let inputs: usize = m.inputs.iter().map(|i| i.values.len() * std::mem::size_of::<Vec3>()).sum();
            total += once(Arc::as_ptr(&m.inputs) as usize, inputs);
            total += m.across.as_ref().map_or(0, |a| a.len() * 4);
        }
        total
    }

    /// Checks every mesh, the camera (lens, shutter, and a usable transform at every
    /// time of the shutter), the pixel aspect ratio and the frame.
    ///
    /// # Errors
    /// The first problem, naming prim and attribute.
    pub fn validate(&self) -> Result<(), SceneError> {
        for m in &self.meshes {
            m.validate(self.materials.len())?;
        }
        if let Some(c) = &self.camera {
            c.validate(self.frame, self.motion_blur)?;
        }
        let (lo, hi) = PIXEL_ASPECT_RANGE;
        if !(lo..=hi).contains(&self.pixel_aspect_ratio) {
            return Err(SceneError::invalid(
                "RenderSettings",
                "pixelAspectRatio",
                format!("{} is not a pixel aspect ratio between {lo:e} and {hi:e}", self.pixel_aspect_ratio),
            ));
        }
        if !self.frame.is_finite() {
            return Err(SceneError::invalid(
                &self.source,
                "frame",
                format!("{} is not a finite time code", self.frame),
            ));
        }
        Ok(())
    }

    /// Object-space bounds of every mesh's first point sample, in world space at the
    /// frame: for framing a default camera.
    #[must_use]
    pub fn world_bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for m in &self.meshes {
            let w = m.world_from_object.eval(self.frame);
            let e = m.points.evaluator(self.frame);
            for i in 0..m.points.len() {
                let p = w.transform_point3(e.eval(i));
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo.x <= hi.x).then_some((lo, hi))
    }

    /// A camera framing the whole scene from +Z, for scenes that have none.
    #[must_use]
    pub fn framing_camera(&self) -> Camera {
        let (lo, hi) = self.world_bounds().unwrap_or((Vec3::splat(-1.0), Vec3::splat(1.0)));
        let center = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-3);
        let focal = 35.0;
        // Half the vertical field of view fits the bounding sphere.
        let half_fov = (Camera::default().vertical_aperture / 2.0 / focal).atan();
        let distance = radius / half_fov.sin();
        let mut camera = Camera::look_at(center + Vec3::new(0.0, 0.0, distance), center, focal);
        camera.clipping_range = [(distance - radius * 2.0).max(distance * 1e-3), distance + radius * 2.0];
        camera
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use streak_trajectory::{AnimatedOp, XformOp};

    fn scaled(samples: Vec<(f64, Vec3)>) -> Camera {
        let op =
            AnimatedOp { samples: samples.into_iter().map(|(t, s)| (t, XformOp::Scale(s))).collect(), inverse: false };
        Camera {
            path: "/Cam".into(),
            world_from_camera: AnimatedTransform::identity().then_local(vec![op]),
            shutter_open: -0.25,
            shutter_close: 0.25,
            ..Camera::default()
        }
    }

    fn attribute(e: SceneError) -> String {
        match e {
            SceneError::Invalid { prim, attribute, .. } => format!("{prim}: {attribute}"),
        }
    }

    #[test]
    fn cameras_need_a_usable_transform_at_every_time_of_the_shutter() {
        assert!(Camera::default().validate(0.0, true).is_ok());
        assert!(Camera::look_at(Vec3::new(1.0, 2.0, 3.0), Vec3::ZERO, 35.0).validate(0.0, true).is_ok());
        // A zero scale, a NaN, a scale through zero within the shutter.
        for (camera, frame) in [
            (scaled(vec![(0.0, Vec3::new(1.0, 0.0, 1.0))]), 0.0),
            (scaled(vec![(0.0, Vec3::new(1.0, f32::NAN, 1.0))]), 0.0),
            (scaled(vec![(0.9, Vec3::ONE), (1.3, Vec3::new(-1.0, 1.0, 1.0))]), 1.0),
        ] {
            let e = camera.validate(frame, true).expect_err("degenerate");
            assert!(e.to_string().starts_with("/Cam: xformOpOrder: the world-from-camera transform"), "{e}");
        }
        // Through zero at 1.1: fine when only the frame is used.
        let crossing = scaled(vec![(0.9, Vec3::ONE), (1.3, Vec3::new(-1.0, 1.0, 1.0))]);
        assert!(crossing.validate(1.0, false).is_ok());
        // A mirror is not degenerate.
        assert!(scaled(vec![(0.0, Vec3::new(-1.0, 1.0, 1.0))]).validate(0.0, true).is_ok());
    }

    #[test]
    fn lens_values_are_checked_by_name() {
        let cases = [
            (Camera { focal_length: 0.0, ..Camera::default() }, "/camera: focalLength"),
            (Camera { vertical_aperture: f32::NAN, ..Camera::default() }, "/camera: verticalAperture"),
            (
                Camera { horizontal_aperture_offset: f32::INFINITY, ..Camera::default() },
                "/camera: horizontalApertureOffset",
            ),
            (Camera { clipping_range: [1.0, 1.0], ..Camera::default() }, "/camera: clippingRange"),
        ];
        for (camera, expected) in cases {
            assert_eq!(attribute(camera.validate(0.0, true).expect_err("invalid")), expected);
        }
        // An orthographic camera does not use its focal length.
        let ortho = Camera { focal_length: 0.0, projection: ProjectionMode::Orthographic, ..Camera::default() };
        assert!(ortho.validate(0.0, true).is_ok());
        let scene = Scene { pixel_aspect_ratio: 0.0, ..Scene::default() };
        assert_eq!(attribute(scene.validate().expect_err("no pixel aspect")), "RenderSettings: pixelAspectRatio");
        let scene = Scene { frame: f64::NAN, ..Scene::default() };
        assert!(scene.validate().is_err());
    }

    #[test]
    fn every_accepted_camera_projects() {
        // The bounds of LENS_RANGE and PIXEL_ASPECT_RANGE keep the scales finite at
        // the renderer's resolution limits.
        let (lo, hi) = LENS_RANGE;
        let (par_lo, par_hi) = PIXEL_ASPECT_RANGE;
        for (focal, h, v, offset) in [(lo, lo, hi, hi), (hi, hi, lo, -hi), (lo, hi, hi, 0.0), (hi, lo, lo, hi)] {
            for projection in [ProjectionMode::Perspective, ProjectionMode::Orthographic] {
                let camera = Camera {
                    focal_length: focal,
                    horizontal_aperture: h,
                    vertical_aperture: v,
                    horizontal_aperture_offset: offset,
                    vertical_aperture_offset: offset,
                    projection,
                    ..Camera::default()
                };
                assert!(camera.validate(0.0, true).is_ok());
                for (policy, _) in ConformPolicy::TOKENS {
                    for (w, h_px) in [(1, 32768), (32768, 1), (32768, 32768)] {
                        for par in [par_lo, par_hi] {
                            let p = streak_raster::Projection::from_lens(w, h_px, &camera.lens(), policy, par);
                            assert!(p.is_some(), "{camera:?} {policy:?} {w}x{h_px} {par}");
                        }
                    }
                }
            }
        }
    }
}
