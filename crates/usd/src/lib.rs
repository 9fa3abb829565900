//! USD stage → [`streak_scene::Scene`], read with [openusd] (pure Rust; `.usda`,
//! `.usdc`, `.usdz`, with references, payloads, variants, inherits and instancing
//! composed by openusd).
//!
//! [`load`] opens a stage, walks every active, loaded, defined prim (descending into
//! instances as instance proxies), and returns plain data — openusd's `Stage` is not
//! `Send`, so nothing of it escapes this call — together with a [`LoadReport`] of
//! counts and warnings.
//!
//! # What is read
//!
//! - **Mesh**: `points` with all their time samples (a trajectory through every
//!   sample); or one sample plus `velocities` / `accelerations` (units per second,
//!   converted with the stage's `timeCodesPerSecond`). `faceVertexCounts` /
//!   `faceVertexIndices` fan-triangulated, `holeIndices` skipped, faces with fewer than
//!   three vertices skipped (with a warning), `orientation = "leftHanded"` flips the
//!   winding. `normals` / `primvars:normals` with vertex or varying interpolation are
//!   used as authored; otherwise (faceVarying, uniform, missing) smooth normals are
//!   computed with [`streak_scene::vertex_normals`].
//! - **Subdivision surfaces**: `subdivisionScheme` `catmullClark` (the fallback) and
//!   `loop` meshes are refined by `streak-surface` with OpenSubdiv's rules, from
//!   `creaseIndices` / `creaseLengths` / `creaseSharpnesses`, `cornerIndices` /
//!   `cornerSharpnesses`, `holeIndices`, `interpolateBoundary` and
//!   `triangleSubdivisionRule`, and drawn as their limit surface with limit normals
//!   (authored normals do not apply to them, as in UsdGeomMesh). Each mesh is
//!   refined uniformly, once per frame: enough levels that its longest control edge,
//!   halved per level, is at most [`Dicing::shading_rate`] pixels at the shading
//!   moment, at most [`Dicing::max_level`] levels and at most 2^19 faces (a
//!   warning). The refinement is a fixed linear map of the control points, applied
//!   to every time sample (and to velocities and accelerations). `bilinear` meshes
//!   are drawn as their control mesh (a warning). Primvars are carried through the
//!   refinement: vertex and varying ones by the points' stencils to their limit
//!   (varying ones smooth, not bilinear), uniform ones by the faces refined from
//!   their face, faceVarying ones as face-varying channels of the cage (their
//!   `:indices` give the channel's topology; unindexed, every face-vertex is its
//!   own value) refined under `faceVaryingLinearInterpolation` (all six rules,
//!   OpenSubdiv's) and taken at their limit. A mesh the rules do not define (Loop on faces that are not
//!   triangles, a face using a vertex twice) is drawn as its control mesh with a
//!   warning.
//!   The instance proxies of one prototype mesh share its control geometry in
//!   memory (`Arc`s, read once per prototype and material; subdivision surfaces
//!   are refined per instance).
//! - **Primvars** (`primvars.rs`): `displayColor` is the diffuse colour of meshes
//!   without a usable material; a material whose UsdPreviewSurface inputs
//!   (`diffuseColor`, `emissiveColor`, `specularColor`, `roughness`, `metallic`) are
//!   connected to `UsdPrimvarReader_float`, `_float2`, `_float3` or `_float4` reads the
//!   gprim's primvar `varname` there, and the reader's `inputs:fallback` (else 0)
//!   where the gprim has none. Every interpolation (constant, uniform, vertex,
//!   varying, faceVarying) and `:indices` is read; per-face and per-face-vertex values
//!   split the points they differ on, so seams appear exactly where values differ.
//!   The values become [`streak_scene::VertexInput`]s. `displayOpacity` (meshes
//!   without a material) and UsdPreviewSurface `opacity` (a constant, or a primvar
//!   reader's) become an opacity per vertex that the renderer's visibility resolves
//!   stochastically; an `opacity` read from a texture is looked up by the visibility
//!   per sample. `opacityThreshold` (clamped to [0, 1], with a warning) makes the
//!   surface a cutout ([`streak_scene::Material::opacity_threshold`]).
//! - **BasisCurves**: `points` (time samples, or one sample with `velocities`),
//!   `curveVertexCounts`, `type` (linear, cubic), `basis` (bezier, bspline,
//!   catmullRom), `wrap` (nonperiodic, periodic, pinned), `widths` (constant, uniform,
//!   varying or vertex; 0.01 with a warning when missing) and `normals` (authored:
//!   ribbons oriented by them; else facing the camera), evaluated with their basis
//!   ([`streak_scene::Curves::to_ribbons`]) and tessellated so that cubic pieces are
//!   at most [`Dicing::curve_segment`] (4) pixels long on screen and within
//!   [`Dicing::curve_flatness`] (0.1) pixels of the curve, as the camera sees
//!   them at the middle of the shutter (the default shading moment, whatever
//!   [`Dicing::shade_time`] says, so that visibility does not depend on it; the
//!   chosen camera, or the one the renderer will frame the scene with) in the image
//!   of [`Dicing::resolution`]. Curves
//!   shade as hair (Kajiya-Kay, from the ribbon vertices' curve tangents).
//! - **Transforms**: every `xformOpOrder` op of the prim and its ancestors
//!   (translate, scale, their X/Y/Z forms, rotateX/Y/Z, the six rotateXYZ orders,
//!   orient, transform; `!invert!`; `!resetXformStack!`), each with its own time
//!   samples, as [`streak_trajectory::AnimatedOp`]s composed root first into an
//!   [`streak_trajectory::AnimatedTransform`]: op values are interpolated before the
//!   ops are composed, so a sampled rotation sweeps an arc.
//! - **Camera**: `focalLength`, `horizontalAperture`, `verticalAperture`,
//!   `horizontalApertureOffset`, `verticalApertureOffset` (the film window moved
//!   right / up, in aperture units), `projection` (`perspective` or `orthographic`;
//!   orthographic apertures are tenths of a scene unit of the view's width and
//!   height), `clippingRange`, `shutter:open`, `shutter:close` (frame-relative time
//!   codes; USD's default shutter is 0, 0: no motion blur), at the frame, with the
//!   schema fallbacks of [`streak_scene::Camera::default`] when unauthored. Chosen by
//!   [`LoadOptions::camera`], else the RenderSettings prim's `camera`, else the first
//!   camera in namespace order, else `None` (the renderer frames the scene). A
//!   camera whose world transform is not finite or singular (a zero scale, its own or
//!   an ancestor's) at the frame or anywhere in its shutter is an error naming it.
//! - **Lights**: every UsdLux light that emits by itself (GeometryLight, PortalLight
//!   and plugin lights are warned about): `DistantLight` (`angle`), `SphereLight`,
//!   `RectLight` (`width`, `height`, `texture:file` over its face), `DiskLight`,
//!   `CylinderLight` and `DomeLight` (`texture:file` in lat-long), with
//!   `inputs:intensity`,
//!   `inputs:exposure`, `inputs:color`, `inputs:radius` (>= 0, scaled by the
//!   transform), `inputs:normalize` (radiance over the world-space area) and
//!   `inputs:shadow:enable` (the pre-21.02 un-prefixed names as a fallback), and
//!   SphereLight's `treatAsPoint` (the same intensity from the centre), at the
//!   frame, in world space: a distant light travels along its world-space -Z.
//!   Unauthored intensity takes UsdLux's fallback (50000 for DistantLight, 1 for
//!   SphereLight). A SphereLight of radius 0 without `normalize` has no area and emits
//!   nothing (a warning), the limit of ever smaller spheres.
//! - **Materials**: the nearest all-purpose `material:binding` on the prim or an
//!   ancestor → Material → `outputs:surface` → `UsdPreviewSurface` `diffuseColor`,
//!   `emissiveColor`, `roughness`, `useSpecularWorkflow` (1: `specularColor` is the
//!   reflectance; 0, the fallback: `metallic` mixes the dielectric F0 of `ior`, 4 %
//!   at 1.5, towards the base colour, and `specularColor` is not read),
//!   `clearcoat`, `clearcoatRoughness`, `ior`, `opacity`, `opacityThreshold` and
//!   `normal` (tangent space: a normal map, [`streak_scene::Material::normal`]).
//!   Inputs connected to a UsdUVTexture read it at the gprim's `st`; where that
//!   cannot be done they use the texture's `inputs:fallback` (else the schema
//!   default), with a warning. Index 0 of [`streak_scene::Scene::materials`] is the default
//!   material for unbound prims; materials are shared by path.
//! - `motion:blurScale` (inherited down namespace) → [`streak_scene::Mesh::blur_scale`];
//!   the RenderSettings prim (`renderSettingsPrimPath`, else the first) gives
//!   `resolution`, `disableMotionBlur`, `aspectRatioConformPolicy` (how the aperture
//!   meets an image of another aspect: `expandAperture` by default, `cropAperture`,
//!   `adjustApertureWidth`, `adjustApertureHeight`, `adjustPixelAspectRatio`) and
//!   `pixelAspectRatio` (1 by default); RenderProduct overrides of these are not
//!   read. `visibility = "invisible"` and
//!   guide / proxy `purpose` prims are not rendered.
//! - **Default light**: a stage without a light of a type streak renders gets
//!   [`streak_scene::Scene::headlight`] (usdview's convention: a distant light along
//!   the camera's view, moving with it) and one warning; a stage whose lights are all
//!   off (invisible, zero intensity) stays dark.
//! - **Schema fallbacks**: every unauthored attribute takes its value from one table,
//!   [`defaults`].
//! - Other gprim and light types (Sphere, Cube, PointInstancer, GeometryLight, ...) are
//!   skipped with a warning in [`LoadReport::warnings`], as are openusd's recoverable
//!   composition errors (an unresolved reference, say).
//!
//! # Conventions
//!
//! Times are USD time codes throughout. The frame is [`LoadOptions::frame`], else the
//! stage's `startTimeCode` (0 when unauthored). USD matrices multiply row vectors and
//! are stored row by row; they are transposed into glam's column-vector matrices
//! (`p' = M * p`), and the unit tests check every op kind against openusd's own
//! `local_to_parent_transform`. Units are the stage's: `metersPerUnit` is not applied
//! (the camera lives in the same units: in perspective only the ratio of focal
//! length to aperture matters, and orthographic apertures are tenths of a scene
//! unit). A `upAxis = "Z"` stage gets one extra root rotation (-90
//! degrees about X) above every prim, camera and light, so world space is always +Y
//! up: renders through the stage's camera are unchanged, and the renderer's default
//! framing camera (+Y up, looking down -Z) sees the scene upright.
//!
//! # Errors
//!
//! Every problem with the input is an [`UsdError`] whose message is one line naming
//! the file and, where known, the prim and attribute; nothing panics on bad input.
//! openusd 0.6 does panic on some corrupt crate files (index out of bounds,
//! `todo!()` for old versions), so the read runs under [`std::panic::catch_unwind`]
//! and a panic becomes a [`UsdError::Parse`]. While the read runs, the panic hook is
//! silenced on the loading thread only (a filtering hook is installed around
//! [`load`] and the previous one restored afterwards, even when the read panics), so
//! the error stays one line and this library prints nothing; panics on other
//! threads are reported as usual. openusd also sizes buffers from counts in the
//! file, and a failed allocation aborts rather than panics; so a root `.usdc` layer's
//! table of contents, structural sections and every value's element count are first
//! checked against the file's size. Not covered: crate layers reached through
//! references, payloads or inside a `.usdz`, and deliberately deep nested
//! dictionaries.
//!
//! Values read at the frame (camera, lights, widths, materials) between time samples
//! follow openusd's interpolation, which holds rather than interpolates samples it
//! parsed as integers (`90` in a `float` time sample of a `.usda`); points and xform
//! ops are read sample by sample and interpolated by streak-trajectory.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("streak-usd-doctest-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let file = dir.join("tri.usda");
//! std::fs::write(&file, r#"#usda 1.0
//! (startTimeCode = 1)
//! def Mesh "Tri" {
//!     point3f[] points = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
//!     int[] faceVertexCounts = [3]
//!     int[] faceVertexIndices = [0, 1, 2]
//!     uniform token subdivisionScheme = "none"
//!     double3 xformOp:translate.timeSamples = { 0: (0, 0, 0), 2: (2, 0, 0) }
//!     uniform token[] xformOpOrder = ["xformOp:translate"]
//! }
//! "#).unwrap();
//! let loaded = streak_usd::load(&file, &streak_usd::LoadOptions::default()).unwrap();
//! assert_eq!(loaded.report.triangles, 1);
//! assert_eq!(loaded.scene.frame, 1.0);
//! let mesh = &loaded.scene.meshes[0];
//! // Halfway through the translation at frame 1.
//! let p = mesh.world_from_object.eval(1.0).transform_point3(glam::Vec3::ZERO);
//! assert!((p.x - 1.0).abs() < 1e-6);
//!
//! // Bad input is an error naming the file, never a panic.
//! std::fs::write(&file, "#usda 1.0\ndef Mesh {{{").unwrap();
//! let err = streak_usd::load(&file, &Default::default()).unwrap_err();
//! assert!(err.to_string().starts_with(&file.display().to_string()));
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
//!
//! [openusd]: https://crates.io/crates/openusd

mod attr;
mod crate_check;
pub mod defaults;
mod error;
mod material;
mod primvars;
mod reader;
mod subdivision;
mod texture;
mod values;
mod xform;

pub use error::UsdError;

use std::path::Path;

/// How to read a stage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadOptions {
    /// The frame (time code) to render; default: the stage's `startTimeCode`, else 0.
    pub frame: Option<f64>,
    /// Prim path of the camera to render through; default: the RenderSettings
    /// camera, else the first camera, else none.
    pub camera: Option<String>,
    /// How finely subdivision surfaces are refined and curves tessellated.
    pub dicing: Dicing,
}

/// How finely subdivision surfaces are refined: until faces are about
/// `shading_rate` pixels on screen at the shading moment, through the chosen camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dicing {
    /// Pixels a refined face's edges may span (`--shading-rate`, default 1).
    pub shading_rate: f32,
    /// Most refinement levels (`--dice-max`, default 6: a quad becomes 4096).
    pub max_level: u8,
    /// The image the pixels are counted in; default: the RenderSettings
    /// resolution, else 640x480.
    pub resolution: Option<[u32; 2]>,
    /// The shading moment as a shutter fraction (`--shade-time`, default 0.5).
    pub shade_time: f64,
    /// The longest piece of a cubic curve on screen, in pixels (`--curve-segment`,
    /// default [`streak_scene::SEGMENT_PIXELS`]).
    pub curve_segment: f32,
    /// The farthest a piece of a cubic curve may be from the curve on screen, in
    /// pixels (default [`streak_scene::FLATNESS_PIXELS`]).
    pub curve_flatness: f32,
}

impl Default for Dicing {
    fn default() -> Self {
        Self {
            shading_rate: 1.0,
            max_level: 6,
            resolution: None,
            shade_time: 0.5,
            curve_segment: streak_scene::SEGMENT_PIXELS,
            curve_flatness: streak_scene::FLATNESS_PIXELS,
        }
    }
}

/// A loaded scene and what was found on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    pub scene: streak_scene::Scene,
    pub report: LoadReport,
}

/// Counts and diagnostics from [`load`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LoadReport {
    /// Composed prims visited (instance proxies included).
    pub prims: usize,
    /// Mesh prims loaded (visible ones with points and faces).
    pub meshes: usize,
    /// BasisCurves prims loaded.
    pub curves: usize,
    /// Triangles in the scene, curve ribbons included.
    pub triangles: usize,
    /// Segments of all curves, as their basis and wrap count them.
    pub curve_segments: usize,
    /// Triangles of the curves' ribbons (two per tessellated piece; cubic segments
    /// are cut into pieces about a pixel long).
    pub ribbon_triangles: usize,
    /// Distinct time codes of authored time samples on points and xformOps.
    pub time_samples: usize,
    /// Every Camera prim, in namespace order.
    pub cameras: Vec<String>,
    /// Light prims loaded.
    pub lights: Vec<String>,
    /// Material prims bound and loaded, in the order first bound.
    pub materials: Vec<String>,
    pub start_time_code: f64,
    pub end_time_code: f64,
    /// Things skipped or approximated, one line each, e.g.
    /// `/World/Ball: Sphere prims are not supported`.
    pub warnings: Vec<String>,
}

/// Reads the USD file at `path` (`.usda`, `.usdc`, `.usdz`, or `.usd` of either
/// encoding) into a scene for frame [`LoadOptions::frame`].
///
/// # Errors
/// A missing or unreadable file ([`UsdError::Io`]), one that is not valid USD
/// ([`UsdError::Parse`]), unusable prim data ([`UsdError::Invalid`]), data streak
/// cannot draw ([`UsdError::Unsupported`]), or a [`LoadOptions::camera`] that is not a
/// camera ([`UsdError::Camera`]). The message is one line naming the file.
pub fn load(path: &Path, options: &LoadOptions) -> Result<Loaded, UsdError> {
    open(path)?.load(options)
}

/// A stage opened once, to read one frame or many (a sequence) from.
///
/// Opening composes every layer; reading a frame only samples attributes, so a
/// sequence opens its stage once. Like openusd's stage it is not `Send`: read on one
/// thread, hand the plain [`Loaded`] scenes to others.
pub struct OpenStage {
    stage: openusd::usd::Stage,
    file: String,
}

impl std::fmt::Debug for OpenStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OpenStage").field("file", &self.file).finish_non_exhaustive()
    }
}

/// Opens the USD file at `path` (`.usda`, `.usdc`, `.usdz`, or `.usd` of either
/// encoding) for [`OpenStage::load`].
///
/// # Errors
/// As [`load`], for the file itself: [`UsdError::Io`] or [`UsdError::Parse`].
pub fn open(path: &Path) -> Result<OpenStage, UsdError> {
    let file = path.display().to_string();
    let io = |source: std::io::Error| UsdError::Io { file: file.clone(), source };
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::new(std::io::ErrorKind::IsADirectory, "is a directory, not a USD file")));
    }
    // Opening it ourselves first turns "permission denied" into an Io error rather
    // than whatever the USD reader makes of it.
    std::fs::File::open(path).map_err(io)?;
    if meta.len() == 0 {
        return Err(UsdError::Parse { file, message: "empty file (0 bytes), not a USD layer".into() });
    }
    let Some(stage_path) = path.to_str() else {
        return Err(UsdError::Parse { file, message: "the path is not valid UTF-8, which openusd requires".into() });
    };
    // A failed allocation aborts instead of panicking, so crate files are first
    // checked for absurd sizes.
    let stage = guarded(&file, || {
        if let Err(message) = crate_check::check(path) {
            return Err(UsdError::Parse { file: file.clone(), message: format!("corrupt crate file: {message}") });
        }
        openusd::usd::Stage::open(stage_path)
            .map_err(|e| UsdError::Parse { file: file.clone(), message: error::one_line(&format!("{e:#}")) })
    })?;
    Ok(OpenStage { stage, file })
}

impl OpenStage {
    /// Reads the stage into a scene for frame [`LoadOptions::frame`].
    ///
    /// # Errors
    /// As [`load`].
    pub fn load(&self, options: &LoadOptions) -> Result<Loaded, UsdError> {
        guarded(&self.file, || reader::read(&self.stage, &self.file, options))
    }

    /// The stage's `startTimeCode` and `endTimeCode`.
    #[must_use]
    pub fn time_range(&self) -> (f64, f64) {
        (self.stage.start_time_code(), self.stage.end_time_code())
    }
}

/// Runs `read`, turning a panic of the USD reader into a [`UsdError::Parse`] naming
/// `file`. openusd is young and may panic on a corrupt file; that must not take the
/// caller down. The stage is only read inside `read`, and a stage whose reading
/// panicked is not read again by callers that stop at the error.
fn guarded<T>(file: &str, read: impl FnOnce() -> Result<T, UsdError>) -> Result<T, UsdError> {
    let result = {
        let _quiet = quiet_panic::Guard::new();
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(read))
    };
    match result {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(UsdError::Parse {
                file: file.to_owned(),
                message: error::one_line(&format!("the USD reader failed: {what}")),
            })
        }
    }
}

/// Silences the panic hook on the current thread while a [`Guard`](quiet_panic::Guard)
/// lives, so that a panic caught by [`load`] does not print "thread ... panicked at
/// ..." on stderr.
///
/// The process has one panic hook. The first live guard (of any thread) replaces it
/// with a filter that forwards to the previous hook unless the panicking thread is
/// inside a guard; the last guard to drop puts the previous hook back. Loading runs
/// on the caller's thread (openusd spawns none), so the filter silences exactly the
/// panics that `catch_unwind` turns into errors, and concurrent loads on several
/// threads share one filter. A hook that other code installs while a load is running
/// is replaced when the last guard drops.
mod quiet_panic {
    use std::cell::Cell;
    use std::panic::PanicHookInfo;
    use std::sync::{Arc, Mutex, PoisonError};

    type Hook = Box<dyn Fn(&PanicHookInfo<'_>) + Sync + Send + 'static>;

    thread_local! {
        static QUIET: Cell<bool> = const { Cell::new(false) };
    }

    struct Shared {
        /// Live guards on all threads.
        guards: usize,
        /// The hook the filter forwards to; `Some` while the filter is installed.
        previous: Option<Arc<Hook>>,
    }

    static SHARED: Mutex<Shared> = Mutex::new(Shared { guards: 0, previous: None });

    fn shared() -> std::sync::MutexGuard<'static, Shared> {
        // Nothing panics while the lock is held, but a poisoned lock is still usable.
        SHARED.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Restores the thread's previous quietness (guards nest) and, when it is the
    /// last one, the previous panic hook, on drop.
    #[derive(Debug)]
    pub(crate) struct Guard {
        was_quiet: bool,
        counted: bool,
    }

    impl Guard {
        pub(crate) fn new() -> Self {
            let was_quiet = QUIET.replace(true);
            // The hook cannot be changed from a panicking thread (a load from a
            // `Drop` during unwinding): the panic message is then printed as usual.
            if std::thread::panicking() {
                QUIET.set(was_quiet);
                return Self { was_quiet, counted: false };
            }
            let mut shared = shared();
            if shared.previous.is_none() {
                let previous = Arc::new(std::panic::take_hook());
                let forward = Arc::clone(&previous);
                std::panic::set_hook(Box::new(move |info| {
                    if !QUIET.try_with(Cell::get).unwrap_or(false) {
                        forward(info);
                    }
                }));
                shared.previous = Some(previous);
            }
            shared.guards += 1;
            Self { was_quiet, counted: true }
        }
    }

    impl Drop for Guard {
        fn drop(&mut self) {
            QUIET.set(self.was_quiet);
            if !self.counted {
                return;
            }
            let mut shared = shared();
            shared.guards -= 1;
            // From a panicking thread the filter stays installed; it forwards every
            // panic outside a guard, and the next guard reuses it.
            if shared.guards > 0 || std::thread::panicking() {
                return;
            }
            if let Some(previous) = shared.previous.take() {
                // Dropping the filter releases its reference to the previous hook.
                drop(std::panic::take_hook());
                match Arc::try_unwrap(previous) {
                    Ok(hook) => std::panic::set_hook(hook),
                    Err(previous) => std::panic::set_hook(Box::new(move |info| previous(info))),
                }
            }
        }
    }

    #[cfg(test)]
    mod tests {
        use super::*;
        use std::sync::atomic::{AtomicUsize, Ordering};

        static CALLS: AtomicUsize = AtomicUsize::new(0);

        /// One test touches the process's hook (the test harness runs tests on
        /// several threads, and other tests of this crate may panic on purpose).
        #[test]
        fn silences_only_inside_a_guard_and_restores_the_hook() {
            let original = std::panic::take_hook();
            std::panic::set_hook(Box::new(|_| {
                CALLS.fetch_add(1, Ordering::SeqCst);
            }));
            let before = CALLS.load(Ordering::SeqCst);
            let caught = {
                let _outer = Guard::new();
                let _inner = Guard::new();
                std::panic::catch_unwind(|| panic!("silenced")).is_err()
            };
            let inside = CALLS.load(Ordering::SeqCst);
            let quiet_after = QUIET.get();
            let filter_removed = shared().previous.is_none();
            // After the guards the counting hook is back and runs.
            let caught_after = std::panic::catch_unwind(|| panic!("reported")).is_err();
            let after = CALLS.load(Ordering::SeqCst);
            std::panic::set_hook(original);

            assert!(caught && caught_after);
            assert_eq!(inside, before, "the hook ran inside a guard");
            assert!(!quiet_after);
            assert!(filter_removed);
            assert!(after > inside, "the previous hook was not restored");
        }
    }
}
