//! The renderer's scene: what a front end (USD, or the built-in fur ball) produces and
//! the renderer consumes.
//!
//! Everything is plain data: triangle meshes whose vertices move along
//! [`PointSamples`] trajectories in object space, placed by an [`AnimatedTransform`]
//! (so rigid motion gives exact arcs), a [`Camera`] that owns the shutter, lights and
//! materials. Curves are turned into camera-facing ribbons ([`Curves::to_ribbons`]) so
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

pub use curves::Curves;
pub use normals::vertex_normals;
pub use streak_shade::{Light, Material, Model};
pub use streak_trajectory::{AnimatedTransform, PointSamples};

use glam::{Mat4, Vec3};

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
    /// Vertex positions in object space over time.
    pub points: PointSamples,
    /// Per-vertex normals in object space, sampled like `points` (interpolated and
    /// renormalized). `None`: the renderer uses the triangle's geometric normal.
    pub normals: Option<PointSamples>,
    /// Per-vertex fibre tangents for hair ribbons, in object space.
    pub tangents: Option<PointSamples>,
    /// World from object, over time.
    pub world_from_object: AnimatedTransform,
    pub triangles: Vec<[u32; 3]>,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// USD `motion:blurScale`: scales this prim's motion about the frame time.
    pub blur_scale: f32,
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
        for (name, attr) in [("normals", &self.normals), ("tangents", &self.tangents)] {
            if let Some(a) = attr {
                if a.len() != n {
                    return Err(SceneError::invalid(&self.path, name, format!("{} values for {n} points", a.len())));
                }
                check_finite(&self.path, name, a)?;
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

/// A perspective camera (USD `UsdGeomCamera`): looks down its local -Z with +Y up.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    pub path: String,
    pub world_from_camera: AnimatedTransform,
    /// Focal length and apertures share one unit (USD: tenths of a scene unit, i.e. mm).
    pub focal_length: f32,
    pub horizontal_aperture: f32,
    pub vertical_aperture: f32,
    /// Near and far clipping distances (scene units).
    pub clipping_range: [f32; 2],
    /// Shutter open and close, in time codes relative to the frame.
    pub shutter_open: f64,
    pub shutter_close: f64,
}

impl Camera {
    /// A camera at `eye` looking at `target` with USD's default 35 mm-style back.
    #[must_use]
    pub fn look_at(eye: Vec3, target: Vec3, focal_length: f32) -> Self {
        let camera_from_world = Mat4::look_at_rh(eye, target, Vec3::Y);
        Self {
            path: "/camera".into(),
            world_from_camera: AnimatedTransform::fixed(camera_from_world.inverse()),
            focal_length,
            horizontal_aperture: 20.955,
            vertical_aperture: 15.2908,
            clipping_range: [0.01, 1.0e6],
            shutter_open: -0.25,
            shutter_close: 0.25,
        }
    }

    /// The time code at shutter fraction `u` of `frame` (pbrt's `SampleTime`).
    #[must_use]
    pub fn shutter_time(&self, frame: f64, u: f64) -> f64 {
        frame + self.shutter_open + (self.shutter_close - self.shutter_open) * u
    }
}

/// Everything the renderer needs for one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Where the scene came from (a file name, or `<built-in fur ball>`).
    pub source: String,
    pub meshes: Vec<Mesh>,
    pub materials: Vec<Material>,
    pub lights: Vec<Light>,
    pub camera: Option<Camera>,
    /// The frame to render, as a time code.
    pub frame: f64,
    pub time_codes_per_second: f64,
    /// From RenderSettings `resolution`, if any.
    pub resolution: Option<[u32; 2]>,
    /// False when RenderSettings `disableMotionBlur` is set.
    pub motion_blur: bool,
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            source: String::new(),
            meshes: Vec::new(),
            materials: vec![Material::default()],
            lights: Vec::new(),
            camera: None,
            frame: 0.0,
            time_codes_per_second: 24.0,
            resolution: None,
            motion_blur: true,
        }
    }
}

impl Scene {
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.triangles.len()).sum()
    }

    /// Checks every mesh.
    ///
    /// # Errors
    /// The first invalid mesh, naming prim and attribute.
    pub fn validate(&self) -> Result<(), SceneError> {
        for m in &self.meshes {
            m.validate(self.materials.len())?;
        }
        if let Some(c) = &self.camera {
            let ok = c.focal_length > 0.0
                && c.horizontal_aperture > 0.0
                && c.vertical_aperture > 0.0
                && c.focal_length.is_finite()
                && c.horizontal_aperture.is_finite()
                && c.vertical_aperture.is_finite();
            if !ok {
                return Err(SceneError::invalid(&c.path, "focalLength", "focal length and apertures must be positive"));
            }
            if !(c.shutter_open.is_finite() && c.shutter_close.is_finite() && c.shutter_close >= c.shutter_open) {
                return Err(SceneError::invalid(&c.path, "shutter:close", "shutter must close at or after it opens"));
            }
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
        let half_fov = (15.2908_f32 / 2.0 / focal).atan();
        let distance = radius / half_fov.sin();
        let mut camera = Camera::look_at(center + Vec3::new(0.0, 0.0, distance), center, focal);
        camera.clipping_range = [(distance - radius * 2.0).max(distance * 1e-3), distance + radius * 2.0];
        camera
    }
}
