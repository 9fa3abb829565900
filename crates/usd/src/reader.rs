//! The one pass over a composed stage that produces a [`Scene`].

use crate::attr::{Attr, Ctx};
use crate::defaults;
use crate::material::Materials;
use crate::primvars::{self, Corner, Primvar, Topology};
use crate::xform::local_ops;
use crate::{LoadOptions, LoadReport, Loaded, UsdError, subdivision, values};
use glam::{DVec3, Vec3};
use openusd::sdf::{self, Value};
use openusd::usd::{Prim, PrimPredicate, Stage};
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;
use streak_scene::{
    Basis, Camera, ConformPolicy, CurvePrimvar, Curves, Headlight, Input, Interpolation, Light, Mesh, PointSamples,
    Projection, ProjectionMode, RibbonView, Scene, SceneError, VertexInput, Wrap, vertex_normals,
};
use streak_surface::Scheme;
use streak_trajectory::{AnimatedOp, AnimatedTransform, XformOp};

/// Gprim and light types streak does not draw; each instance is reported once.
const UNSUPPORTED: &[&str] = &[
    "Sphere",
    "Cube",
    "Cone",
    "Cylinder",
    "Cylinder_1",
    "Capsule",
    "Capsule_1",
    "Plane",
    "Points",
    "PointInstancer",
    "NurbsCurves",
    "HermiteCurves",
    "NurbsPatch",
    "TetMesh",
    "Volume",
    "GeometryLight",
    "PortalLight",
    "PluginLight",
    "Skeleton",
];

/// The light types streak renders.
const LIGHTS: &[&str] =
    &["DistantLight", "SphereLight", "RectLight", "DiskLight", "CylinderLight", "DomeLight", "DomeLight_1"];

/// Prim types that are not `Xformable`: their `xformOp`s (if any) do not apply.
const NOT_XFORMABLE: &[&str] = &[
    "",
    "Scope",
    "Material",
    "Shader",
    "NodeGraph",
    "GeomSubset",
    "RenderSettings",
    "RenderProduct",
    "RenderVar",
    "RenderPass",
    "SkelAnimation",
    "BlendShape",
    "CollectionAPI",
];

/// A mesh as read: the mesh, and for a subdivision surface its cage and the
/// primvars its refinement carries.
type MeshRead = (Mesh, Option<(subdivision::Tagged, subdivision::Primvars)>);

/// Sample times and one point array per time.
type Sampled = (Vec<f64>, Vec<Vec<Vec3>>);

/// What a prim inherits from its ancestors.
#[derive(Debug, Clone, Copy)]
struct Inherited {
    /// Invisible, or of guide / proxy purpose: not rendered.
    hidden: bool,
    /// The computed purpose is guide or proxy (an authored purpose can override it).
    purpose_hidden: bool,
    invisible: bool,
    blur_scale: f32,
}

impl Default for Inherited {
    fn default() -> Self {
        Self {
            hidden: false,
            purpose_hidden: false,
            invisible: false,
            blur_scale: defaults::imageable::BLUR_SCALE as f32,
        }
    }
}

struct Reader<'a> {
    ctx: Ctx,
    stage: &'a Stage,
    frame: f64,
    tcps: f64,
    /// World from stage space: identity, or the Z-up to Y-up rotation.
    root: AnimatedTransform,
    types: HashMap<sdf::Path, String>,
    world: HashMap<sdf::Path, AnimatedTransform>,
    materials: Materials,
    /// Meshes read for a prototype prim and material, shared by its instances.
    instanced: HashMap<(sdf::Path, usize), MeshRead>,
    warnings: Vec<String>,
    times: Vec<f64>,
}

pub(crate) fn read(stage: &Stage, file: &str, options: &LoadOptions) -> Result<Loaded, UsdError> {
    let ctx = Ctx { file: file.to_owned() };

    let start = stage.start_time_code();
    let end = stage.end_time_code();
    let frame = options.frame.unwrap_or(start);
    if !frame.is_finite() {
        return Err(ctx.parse(format!("frame {frame} is not a finite time code")));
    }
    let tcps = stage.time_codes_per_second();
    let tcps = if tcps.is_finite() && tcps > 0.0 { tcps } else { defaults::stage::TIME_CODES_PER_SECOND };
    let z_up = stage
        .stage_metadata("upAxis")
        .map_err(|e| ctx.parse(format!("upAxis: {e:#}")))?
        .as_ref()
        .and_then(values::token)
        .is_some_and(|axis| axis.eq_ignore_ascii_case("z"));
    let root = if z_up {
        // +Z up becomes +Y up: a -90 degree turn about X, above every prim.
        AnimatedTransform::identity()
            .then_local(vec![AnimatedOp { samples: vec![(frame, XformOp::RotateX(-90.0))], inverse: false }])
    } else {
        AnimatedTransform::identity()
    };

    let mut reader = Reader {
        ctx,
        stage,
        frame,
        tcps,
        root,
        types: HashMap::new(),
        world: HashMap::new(),
        materials: Materials::new(),
        instanced: HashMap::new(),
        warnings: Vec::new(),
        times: Vec::new(),
    };
    let mut loaded = reader.run(options)?;
    loaded.report.start_time_code = start;
    loaded.report.end_time_code = end;
    Ok(loaded)
}

impl Reader<'_> {
    fn run(&mut self, options: &LoadOptions) -> Result<Loaded, UsdError> {
        let mut paths = Vec::new();
        self.stage
            .traverse(PrimPredicate::DEFAULT_PROXIES, |p| paths.push(p.clone()))
            .map_err(|e| self.ctx.parse(format!("{e:#}")))?;

        let mut inherited: HashMap<sdf::Path, Inherited> = HashMap::new();
        let mut meshes = Vec::new();
        let mut subdivided = Vec::new();
        let mut curves = Vec::new();
        let mut cameras: Vec<sdf::Path> = Vec::new();
        let mut lights = Vec::new();
        let mut light_motion = Vec::new();
        let mut light_paths = Vec::new();
        let mut settings: Vec<sdf::Path> = Vec::new();
        let mut light_prims = 0usize;

        for path in &paths {
            let prim = self.stage.prim(path.clone());
            let p = path.as_str();
            let type_name = prim
                .type_name()
                .map_err(|e| self.ctx.usd(p, "typeName", &e))?
                .map(|t| t.as_str().to_owned())
                .unwrap_or_default();
            self.types.insert(path.clone(), type_name.clone());
            let parent = path.parent().and_then(|pp| inherited.get(&pp).copied()).unwrap_or_default();
            let state = self.inherit(&prim, p, parent)?;
            inherited.insert(path.clone(), state);

            if LIGHTS.contains(&type_name.as_str()) {
                // Visible or not: a stage whose lights are all off stays dark.
                light_prims += 1;
            }
            match type_name.as_str() {
                "Camera" => cameras.push(path.clone()),
                "RenderSettings" => settings.push(path.clone()),
                _ if state.hidden => {}
                "Mesh" => {
                    if let Some((mesh, cage)) = self.mesh(&prim, path, state)? {
                        if let Some(((cage, options), primvars)) = cage {
                            subdivided.push(subdivision::Pending { mesh: meshes.len(), cage, options, primvars });
                        }
                        meshes.push(mesh);
                    }
                }
                "BasisCurves" => {
                    if let Some(c) = self.curves(&prim, path, state)? {
                        curves.push(c);
                    }
                }
                t if LIGHTS.contains(&t) => {
                    let light = self.light(&prim, path, &type_name)?;
                    // A light whose transform is animated moves during the shutter: keep
                    // it in its own space with its transform, for the renderer to place.
                    let world = self.world_of(path)?;
                    if world.is_animated() {
                        let m = world.eval(self.frame);
                        if m.determinant().abs() > 1e-12 {
                            light_motion.push((lights.len(), light.transformed(m.inverse()), world.clone()));
                        }
                    }
                    lights.push(light);
                    light_paths.push(p.to_owned());
                }
                t if UNSUPPORTED.contains(&t) => {
                    self.warnings.push(format!("{p}: {t} prims are not supported"));
                }
                _ => {}
            }
        }

        // Render settings: the stage's chosen one, else the first.
        let settings_path = match self.stage.stage_metadata("renderSettingsPrimPath") {
            Ok(Some(v)) => values::token(&v).map(sdf::Path::from).filter(|p| settings.contains(p)),
            _ => None,
        }
        .or_else(|| settings.first().cloned());
        let defaults = Scene::default();
        let mut resolution = None;
        let mut motion_blur = true;
        let mut conform = defaults.aspect_ratio_conform_policy;
        let mut pixel_aspect_ratio = defaults.pixel_aspect_ratio;
        let mut settings_camera = None;
        if let Some(path) = &settings_path {
            let prim = self.stage.prim(path.clone());
            let p = path.as_str();
            let res = Attr::new(&self.ctx, &prim, p, "resolution");
            if let Some([w, h]) = res.convert_at(self.frame, "an int2", values::vec2)? {
                if !(w >= 1.0 && h >= 1.0 && w <= 65536.0 && h <= 65536.0) {
                    return Err(res.invalid(format!("({w}, {h}) is not a usable resolution")));
                }
                resolution = Some([w as u32, h as u32]);
            }
            let blur = Attr::new(&self.ctx, &prim, p, "disableMotionBlur");
            if blur.convert_at(self.frame, "a bool", values::boolean)? == Some(true) {
                motion_blur = false;
            }
            let policy = Attr::new(&self.ctx, &prim, p, "aspectRatioConformPolicy");
            if let Some(v) = policy.at(self.frame)? {
                conform = values::token(&v).and_then(ConformPolicy::from_token).ok_or_else(|| {
                    let tokens: Vec<&str> = ConformPolicy::TOKENS.iter().map(|(_, t)| *t).collect();
                    policy.invalid(format!("expected one of {}", tokens.join(", ")))
                })?;
            }
            let aspect = Attr::new(&self.ctx, &prim, p, "pixelAspectRatio");
            if let Some(a) = aspect.scalar_at(self.frame)? {
                let (lo, hi) = streak_scene::PIXEL_ASPECT_RANGE;
                if !(a >= f64::from(lo) && a <= f64::from(hi)) {
                    return Err(aspect.invalid(format!("{a} is not a pixel aspect ratio between {lo:e} and {hi:e}")));
                }
                pixel_aspect_ratio = a as f32;
            }
            let rel = prim.relationship("camera");
            settings_camera = rel.targets().map_err(|e| self.ctx.usd(p, "camera", &e))?.into_iter().next();
        }

        let camera = self.choose_camera(options, &cameras, settings_camera)?;
        // Before anything looks through it (the ribbons face its eye).
        if let Some(c) = &camera {
            c.validate(self.frame, motion_blur).map_err(|e| self.scene_error(e))?;
        }

        let mut scene = Scene {
            source: self.ctx.file.clone(),
            meshes,
            materials: Vec::new(),
            lights,
            light_motion,
            textures: Vec::new(),
            camera,
            frame: self.frame,
            time_codes_per_second: self.tcps,
            resolution,
            motion_blur,
            aspect_ratio_conform_policy: conform,
            pixel_aspect_ratio,
            headlight: None,
        };
        subdivision::refine(&mut scene, subdivided, &options.dicing, &mut self.warnings)
            .map_err(|e| self.ctx.invalid(&e.prim, "points", e.message))?;
        if light_prims == 0 {
            // usdview's convention: a stage without lights is seen by a headlight.
            scene.headlight = Some(Headlight::default());
            self.warnings.push(format!(
                "{}: the stage has no lights; lighting it with a headlight along the camera's view",
                self.ctx.file
            ));
        }
        let mesh_count = scene.meshes.len();
        let curve_segments: usize = curves.iter().map(Curves::segment_count).sum();

        // Ribbons are shaped as the camera sees them at the middle of the shutter:
        // the stage's camera, else the one the renderer
        // will frame the scene with (computed here from meshes and curve points
        // alike), through the image's projection.
        if !curves.is_empty() {
            let camera = match &scene.camera {
                Some(c) => c.clone(),
                None => {
                    for c in &curves {
                        scene.meshes.push(Mesh {
                            path: c.path.clone(),
                            points: c.points.clone().into(),
                            normals: None,
                            tangents: None,
                            world_from_object: c.world_from_object.clone(),
                            triangles: Default::default(),
                            material: 0,
                            blur_scale: c.blur_scale,
                            inputs: Default::default(),
                            across: None,
                        });
                    }
                    let camera = scene.framing_camera();
                    scene.meshes.truncate(mesh_count);
                    camera
                }
            };
            // The middle of the shutter (the default shading moment) whatever
            // `shade_time` says: ribbons are geometry, and visibility must not
            // depend on when undersampled shading happens.
            let time = if motion_blur { camera.shutter_time(self.frame, 0.5) } else { self.frame };
            let [width, height] =
                options.dicing.resolution.or(scene.resolution).unwrap_or(defaults::render_settings::RESOLUTION);
            let view = RibbonView {
                time,
                camera_from_world: camera.world_from_camera.eval(time).inverse(),
                projection: Projection::from_lens(width, height, &camera.lens(), conform, pixel_aspect_ratio),
                segment_pixels: options.dicing.curve_segment,
                flatness: options.dicing.curve_flatness,
            };
            for c in &curves {
                let ribbons = c.to_ribbons(&view).map_err(|e| self.scene_error(e))?;
                scene.meshes.push(ribbons);
            }
        }

        scene.materials = std::mem::take(&mut self.materials.list);
        scene.textures = std::mem::take(&mut self.materials.textures);
        scene.validate().map_err(|e| self.scene_error(e))?;

        for e in self.stage.composition_errors() {
            self.warnings.push(format!("composition: {}", crate::error::one_line(&e.to_string())));
        }
        self.times.sort_by(f64::total_cmp);
        self.times.dedup();

        let report = LoadReport {
            prims: paths.len(),
            meshes: mesh_count,
            curves: curves.len(),
            triangles: scene.triangle_count(),
            curve_segments,
            ribbon_triangles: scene.meshes[mesh_count..].iter().map(|m| m.triangles.len()).sum(),
            time_samples: self.times.len(),
            cameras: cameras.iter().map(|p| p.as_str().to_owned()).collect(),
            lights: light_paths,
            materials: std::mem::take(&mut self.materials.paths),
            start_time_code: 0.0,
            end_time_code: 0.0,
            warnings: std::mem::take(&mut self.warnings),
        };
        Ok(Loaded { scene, report })
    }

    fn scene_error(&self, e: SceneError) -> UsdError {
        match e {
            SceneError::Invalid { prim, attribute, message } => self.ctx.invalid(&prim, &attribute, message),
            #[allow(unreachable_patterns, reason = "SceneError is non_exhaustive")]
            other => self.ctx.parse(other.to_string()),
        }
    }

    /// Visibility, purpose and `motion:blurScale`, inherited down namespace.
    fn inherit(&self, prim: &Prim, p: &str, parent: Inherited) -> Result<Inherited, UsdError> {
        let mut state = parent;
        let vis = Attr::new(&self.ctx, prim, p, "visibility");
        if let Some(v) = vis.at(self.frame)?
            && values::token(&v) == Some("invisible")
        {
            state.invisible = true;
        }
        let purpose = Attr::new(&self.ctx, prim, p, "purpose");
        if let Some(v) = purpose.at(self.frame)? {
            state.purpose_hidden = matches!(values::token(&v), Some("guide" | "proxy"));
        }
        let blur = Attr::new(&self.ctx, prim, p, "motion:blurScale");
        if let Some(s) = blur.scalar_at(self.frame)? {
            if !(s.is_finite() && s >= 0.0) {
                return Err(blur.invalid(format!("{s} is not a finite scale >= 0")));
            }
            state.blur_scale = s as f32;
        }
        state.hidden = state.invisible || state.purpose_hidden;
        Ok(state)
    }

    /// World from local for the prim at `path`, composed from the root down.
    fn world_of(&mut self, path: &sdf::Path) -> Result<AnimatedTransform, UsdError> {
        // Walk up to the nearest prim already done (iteratively: namespace depth is
        // input-controlled), then compose down.
        let mut chain = Vec::new();
        let mut world = self.root.clone();
        let mut cursor = Some(path.clone());
        while let Some(p) = cursor {
            if p.is_abs_root() || p.is_empty() {
                break;
            }
            if let Some(t) = self.world.get(&p) {
                world = t.clone();
                break;
            }
            cursor = p.parent();
            chain.push(p);
        }
        for p in chain.into_iter().rev() {
            world = self.below(&p, world)?;
            self.world.insert(p, world.clone());
        }
        Ok(world)
    }

    /// World from local for the prim at `path`, given its parent's.
    fn below(&mut self, path: &sdf::Path, parent: AnimatedTransform) -> Result<AnimatedTransform, UsdError> {
        let prim = self.stage.prim(path.clone());
        let p = path.as_str();
        let type_name = match self.types.get(path) {
            Some(t) => t.clone(),
            None => prim
                .type_name()
                .map_err(|e| self.ctx.usd(p, "typeName", &e))?
                .map(|t| t.as_str().to_owned())
                .unwrap_or_default(),
        };
        let world = if NOT_XFORMABLE.contains(&type_name.as_str()) {
            let authored = prim.attribute("xformOpOrder").get::<Value>().ok().flatten().is_some();
            if authored {
                let what = if type_name.is_empty() { "typeless".to_owned() } else { type_name };
                self.warnings.push(format!("{p}: xformOpOrder on a {what} prim is ignored (it is not Xformable)"));
            }
            parent
        } else {
            let local = local_ops(&self.ctx, &prim, p, self.frame)?;
            self.warnings.extend(local.warnings);
            self.times.extend(local.times);
            let base = if local.resets { self.root.clone() } else { parent };
            if local.ops.is_empty() { base } else { base.then_local(local.ops) }
        };
        Ok(world)
    }

    /// Every sample of a point array (`points`, `normals`...), checked for a constant
    /// length. `None` when unauthored.
    fn point_samples(&mut self, attr: &Attr<'_>) -> Result<Option<Sampled>, UsdError> {
        let (raw, sampled) = attr.samples(self.frame)?;
        if raw.is_empty() {
            return Ok(None);
        }
        let mut times = Vec::with_capacity(raw.len());
        let mut arrays: Vec<Vec<Vec3>> = Vec::with_capacity(raw.len());
        for (t, v) in &raw {
            let Some(a) = values::vec3_array(v) else {
                return Err(attr.invalid(format!("expected a 3-vector array, got {}", values::kind(v))));
            };
            if let Some(first) = arrays.first()
                && first.len() != a.len()
            {
                return Err(attr.ctx.unsupported(
                    attr.prim,
                    format!(
                        "{}: {} values at time {t} but {} at time {}: topology that changes over time is not supported",
                        attr.name,
                        a.len(),
                        first.len(),
                        times[0]
                    ),
                ));
            }
            if let Some(i) = a.iter().position(|p| !p.is_finite()) {
                return Err(attr.invalid(format!("value {i} at time {t} is not finite")));
            }
            times.push(*t);
            arrays.push(a);
        }
        if sampled && attr.name == "points" {
            self.times.extend(&times);
        }
        Ok(Some((times, arrays)))
    }

    fn int_array(&self, attr: &Attr<'_>) -> Result<Option<Vec<i64>>, UsdError> {
        attr.convert_at(self.frame, "an int array", values::int_array)
    }

    /// A mesh (its control mesh when it is a subdivision surface, with the cage to
    /// refine once the camera is known); the instance proxies of one prototype mesh
    /// (bound to one material) share its geometry (`Arc`s), read once.
    fn mesh(&mut self, prim: &Prim, path: &sdf::Path, state: Inherited) -> Result<Option<MeshRead>, UsdError> {
        let prototype = match prim.is_instance_proxy() {
            Ok(true) => prim.prim_in_prototype().ok().flatten().map(|p| p.path().clone()),
            _ => None,
        };
        if let Some(prototype) = &prototype {
            let material = self.materials.bound(&self.ctx, self.stage, path, self.frame, false, &mut self.warnings)?;
            if let Some((shared, cage)) = self.instanced.get(&(prototype.clone(), material)) {
                let (mut mesh, cage) = (shared.clone(), cage.clone());
                mesh.path = path.as_str().to_owned();
                mesh.blur_scale = state.blur_scale;
                mesh.world_from_object = self.world_of(path)?;
                return Ok(Some((mesh, cage)));
            }
        }
        let read = self.read_mesh(prim, path, state)?;
        if let (Some(prototype), Some(m)) = (prototype, &read) {
            self.instanced.insert((prototype, m.0.material), m.clone());
        }
        Ok(read)
    }

    fn read_mesh(&mut self, prim: &Prim, path: &sdf::Path, state: Inherited) -> Result<Option<MeshRead>, UsdError> {
        let p = path.as_str();
        let ctx = self.ctx.clone();
        let points_attr = Attr::new(&ctx, prim, p, "points");
        let Some((times, positions)) = self.point_samples(&points_attr)? else {
            self.warnings.push(format!("{p}: Mesh has no points; skipped"));
            return Ok(None);
        };
        let n = positions[0].len();
        let counts_attr = Attr::new(&ctx, prim, p, "faceVertexCounts");
        let indices_attr = Attr::new(&ctx, prim, p, "faceVertexIndices");
        let (Some(counts), Some(indices)) = (self.int_array(&counts_attr)?, self.int_array(&indices_attr)?) else {
            self.warnings.push(format!("{p}: Mesh has no faceVertexCounts / faceVertexIndices; skipped"));
            return Ok(None);
        };
        let holes = self.int_array(&Attr::new(&ctx, prim, p, "holeIndices"))?.unwrap_or_default();
        let orientation = Attr::new(&ctx, prim, p, "orientation");
        let left_handed = match orientation.at(self.frame)? {
            None => false,
            Some(v) => match values::token(&v) {
                Some("rightHanded") => false,
                Some("leftHanded") => true,
                _ => return Err(orientation.invalid("expected rightHanded or leftHanded")),
            },
        };
        // A subdivision surface is triangulated here as its control mesh; its
        // primvars are carried through its refinement once the camera is known
        // (subdivision::refine): per-point values by the points' stencils,
        // faceVarying ones as face-varying channels refined with the surface (as
        // faceVaryingLinearInterpolation says), uniform ones kept by the faces
        // refined from their face.
        let (corners, degenerate) =
            triangulate(&counts_attr, &indices_attr, &counts, &indices, &holes, n, left_handed)?;
        let triangles: Vec<[u32; 3]> = corners.iter().map(|c| c.map(|k| k.point)).collect();
        if degenerate > 0 {
            self.warnings
                .push(format!("{p}: faceVertexCounts: {degenerate} face(s) with fewer than 3 vertices skipped"));
        }

        let velocities_attr = Attr::new(&ctx, prim, p, "velocities");
        let points = if times.len() == 1 {
            let time = times[0];
            let velocities = velocities_attr.convert_at(time, "a 3-vector array", values::vec3_array)?;
            match velocities {
                Some(v) => {
                    let accel_attr = Attr::new(&ctx, prim, p, "accelerations");
                    let accelerations = accel_attr.convert_at(time, "a 3-vector array", values::vec3_array)?;
                    check_len(&velocities_attr, v.len(), n)?;
                    if let Some(a) = &accelerations {
                        check_len(&accel_attr, a.len(), n)?;
                    }
                    for (attr, arr) in [(&velocities_attr, Some(&v)), (&accel_attr, accelerations.as_ref())] {
                        if let Some(i) = arr.and_then(|a| a.iter().position(|x| !x.is_finite())) {
                            return Err(attr.invalid(format!("value {i} is not finite")));
                        }
                    }
                    let Some(positions) = positions.into_iter().next() else {
                        return Ok(None);
                    };
                    PointSamples::with_velocities(time, positions, v, accelerations, self.tcps)
                        .map_err(|e| points_attr.invalid(e.to_string()))?
                }
                None => PointSamples::new(times, positions).map_err(|e| points_attr.invalid(e.to_string()))?,
            }
        } else {
            PointSamples::new(times, positions).map_err(|e| points_attr.invalid(e.to_string()))?
        };

        let normals = self.normals(prim, p, &points, &triangles)?;
        let scheme = Attr::new(&ctx, prim, p, "subdivisionScheme").at(self.frame)?;
        let scheme = scheme.as_ref().and_then(values::token).unwrap_or(defaults::mesh::SUBDIVISION_SCHEME);
        let surface_scheme = match scheme {
            "catmullClark" => Some(Scheme::CatmullClark),
            "loop" => Some(Scheme::Loop),
            "none" => None,
            _ => {
                self.warnings
                    .push(format!("{p}: subdivisionScheme {scheme} is not supported; drawing the control mesh"));
                None
            }
        };
        let cage = match surface_scheme {
            Some(s) => {
                Some(subdivision::cage(&ctx, prim, p, self.frame, s, &counts, &indices, &holes, n, left_handed)?)
            }
            None => None,
        };
        for child in prim.children().map_err(|e| ctx.usd(p, "children", &e))? {
            let is_subset = child.type_name().ok().flatten().is_some_and(|t| t.as_str() == "GeomSubset");
            if is_subset && !child.relationship("material:binding").targets().unwrap_or_default().is_empty() {
                self.warnings.push(format!(
                    "{}: per-face material bindings (GeomSubset) are not supported; using {p}'s binding",
                    child.path().as_str()
                ));
                break;
            }
        }
        let material = self.materials.bound(&ctx, self.stage, path, self.frame, false, &mut self.warnings)?;
        let world_from_object = self.world_of(path)?;

        // Primvars: displayColor for meshes without a (usable) material, else the
        // ones its primvar readers read; per-face and per-face-vertex values split
        // the points they differ on.
        let wanted: Vec<(Input, String)> = if material == 0 {
            vec![(Input::Diffuse, "displayColor".to_owned()), (Input::Opacity, "displayOpacity".to_owned())]
        } else {
            self.materials.primvars[material].iter().map(|pv| (pv.input, pv.varname.clone())).collect()
        };
        let topology = Topology { faces: counts.len(), face_vertices: indices.len(), points: n };
        let mut read = Vec::new();
        for (input, name) in wanted {
            if name.is_empty() {
                continue;
            }
            if let Some(primvar) = Primvar::read(&ctx, prim, p, &name, self.frame, topology)? {
                read.push((input, primvar));
            }
        }
        // A subdivision surface carries its primvars through its refinement
        // (subdivision::refine); a polygon mesh splits its points here.
        let mut deferred: subdivision::Primvars = if cage.is_some() {
            std::mem::take(&mut read)
                .into_iter()
                .map(|(input, primvar)| {
                    (input, primvar.name.clone(), primvar.refinable(&counts, &indices, n, left_handed))
                })
                .collect()
        } else {
            Vec::new()
        };
        let refs: Vec<&Primvar> = read.iter().map(|(_, pv)| pv).collect();
        let split = primvars::split(&corners, n, &refs);
        let (points, normals) = match &split.points {
            None => (points, normals),
            Some(origin) => {
                // Cannot fail: the split's points are mesh points.
                let gather =
                    |s: &PointSamples| s.gather(origin).ok_or_else(|| points_attr.invalid("point out of range"));
                (gather(&points)?, gather(&normals)?)
            }
        };
        let mut inputs: Vec<VertexInput> = read
            .into_iter()
            .zip(split.values)
            .map(|((input, primvar), values)| VertexInput { input, values, primvar: primvar.name })
            .collect();
        // A material's constant opacity below 1 (no primvar gives it per vertex).
        let opacity = self.materials.opacity[material];
        let per_vertex = inputs.iter().any(|i| i.input == Input::Opacity);
        let deferred_opacity = deferred.iter().any(|(i, _, _)| *i == Input::Opacity);
        if opacity < 1.0 && !per_vertex && !deferred_opacity {
            if cage.is_some() {
                let constant = primvars::Refinable::Constant(Vec3::splat(opacity));
                deferred.push((Input::Opacity, "inputs:opacity".into(), constant));
            } else {
                let vertices = split.points.as_ref().map_or(n, Vec::len);
                inputs.push(VertexInput {
                    input: Input::Opacity,
                    values: vec![Vec3::splat(opacity); vertices],
                    primvar: "inputs:opacity".into(),
                });
            }
        }
        // Fully opaque everywhere: no transparency to decide.
        inputs.retain(|i| i.input != Input::Opacity || i.values.iter().any(|o| o.x < 1.0));
        let mesh = Mesh {
            path: p.to_owned(),
            points: points.into(),
            normals: Some(normals.into()),
            tangents: None,
            world_from_object,
            triangles: split.triangles.into(),
            material,
            blur_scale: state.blur_scale,
            inputs: std::sync::Arc::new(inputs),
            across: None,
        };
        Ok(Some((mesh, cage.map(|c| (c, deferred)))))
    }

    /// Authored per-point normals, else smooth normals computed from the triangles.
    fn normals(
        &mut self,
        prim: &Prim,
        p: &str,
        points: &PointSamples,
        triangles: &[[u32; 3]],
    ) -> Result<PointSamples, UsdError> {
        let ctx = self.ctx.clone();
        let primvar = Attr::new(&ctx, prim, p, "primvars:normals");
        let plain = Attr::new(&ctx, prim, p, "normals");
        let (attr, indexed) = if primvar.at(self.frame)?.is_some() { (primvar, true) } else { (plain, false) };
        let interpolation =
            attr.metadata_token("interpolation")?.unwrap_or_else(|| defaults::mesh::NORMALS_INTERPOLATION.to_owned());
        if !matches!(interpolation.as_str(), "vertex" | "varying") {
            return Ok(vertex_normals(points, triangles));
        }
        let Some((times, mut arrays)) = self.point_samples(&attr)? else {
            return Ok(vertex_normals(points, triangles));
        };
        if indexed {
            let indices_attr = Attr::new(&ctx, prim, p, "primvars:normals:indices");
            if let Some(indices) = self.int_array(&indices_attr)? {
                for a in &mut arrays {
                    let mut expanded = Vec::with_capacity(indices.len());
                    for &i in &indices {
                        let v = usize::try_from(i).ok().and_then(|i| a.get(i)).copied().ok_or_else(|| {
                            indices_attr.invalid(format!("index {i} out of range for {} normals", a.len()))
                        })?;
                        expanded.push(v);
                    }
                    *a = expanded;
                }
            }
        }
        let n = points.len();
        check_len(&attr, arrays[0].len(), n)?;
        PointSamples::new(times, arrays).map_err(|e| attr.invalid(e.to_string()))
    }

    fn curves(&mut self, prim: &Prim, path: &sdf::Path, state: Inherited) -> Result<Option<Curves>, UsdError> {
        let p = path.as_str();
        let ctx = self.ctx.clone();
        let points_attr = Attr::new(&ctx, prim, p, "points");
        let Some((times, positions)) = self.point_samples(&points_attr)? else {
            self.warnings.push(format!("{p}: BasisCurves has no points; skipped"));
            return Ok(None);
        };
        let n = positions[0].len();
        let counts_attr = Attr::new(&ctx, prim, p, "curveVertexCounts");
        let Some(counts) = self.int_array(&counts_attr)? else {
            self.warnings.push(format!("{p}: BasisCurves has no curveVertexCounts; skipped"));
            return Ok(None);
        };
        let mut vertex_counts = Vec::with_capacity(counts.len());
        let mut total: u64 = 0;
        for &c in &counts {
            let c = u32::try_from(c).map_err(|_| counts_attr.invalid(format!("count {c} is negative or too large")))?;
            total += u64::from(c);
            vertex_counts.push(c);
        }
        if total != n as u64 {
            return Err(counts_attr.invalid(format!("counts add up to {total}, but there are {n} points")));
        }

        let token = |name: &str, default: &str| -> Result<(String, Attr<'_>), UsdError> {
            let attr = Attr::new(&ctx, prim, p, name);
            let v = attr.at(self.frame)?;
            Ok((v.as_ref().and_then(values::token).unwrap_or(default).to_owned(), attr))
        };
        use defaults::curves as fallback;
        let (kind, kind_attr) = token("type", fallback::TYPE)?;
        let basis = match kind.as_str() {
            "linear" => Basis::Linear,
            "cubic" => match token("basis", fallback::BASIS)? {
                (b, _) if b == "bezier" => Basis::Bezier,
                (b, _) if b == "bspline" => Basis::Bspline,
                (b, _) if b == "catmullRom" => Basis::CatmullRom,
                (b, attr) => return Err(attr.invalid(format!("basis {b} is not one of bezier, bspline, catmullRom"))),
            },
            _ => return Err(kind_attr.invalid(format!("type {kind} is not linear or cubic"))),
        };
        let wrap = match token("wrap", fallback::WRAP)? {
            (w, _) if w == "nonperiodic" => Wrap::Nonperiodic,
            (w, _) if w == "periodic" => Wrap::Periodic,
            (w, _) if w == "pinned" => Wrap::Pinned,
            (w, attr) => return Err(attr.invalid(format!("wrap {w} is not one of nonperiodic, periodic, pinned"))),
        };
        let mut segments = Vec::with_capacity(vertex_counts.len());
        for (i, &c) in vertex_counts.iter().enumerate() {
            let s = Curves::segments(basis, wrap, c as usize).ok_or_else(|| {
                counts_attr
                    .invalid(format!("curve {i} has {c} points, which make no {kind} {wrap:?} curve of this basis"))
            })?;
            segments.push(s);
        }
        let counts = CurveCounts {
            curves: vertex_counts.len(),
            points: n,
            varying: segments.iter().map(|s| s + usize::from(wrap != Wrap::Periodic)).sum(),
        };

        let widths_attr = Attr::new(&ctx, prim, p, "widths");
        let widths = match widths_attr.convert_at(self.frame, "a float array", values::float_array)? {
            None => {
                self.warnings.push(format!("{p}: widths: not authored; using {}", fallback::WIDTH));
                CurvePrimvar { values: vec![fallback::WIDTH], interpolation: Interpolation::Constant }
            }
            Some(w) => {
                let interpolation = curve_interpolation(&widths_attr, w.len(), counts)?;
                if let Some(i) = w.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
                    return Err(widths_attr.invalid(format!("width {i} is not finite and >= 0")));
                }
                CurvePrimvar { values: w, interpolation }
            }
        };
        let primvar_normals = Attr::new(&ctx, prim, p, "primvars:normals");
        let normals_attr = if primvar_normals.at(self.frame)?.is_some() {
            primvar_normals
        } else {
            Attr::new(&ctx, prim, p, "normals")
        };
        let normals = match normals_attr.convert_at(self.frame, "a 3-vector array", values::vec3_array)? {
            None => None,
            Some(v) => {
                let interpolation = curve_interpolation(&normals_attr, v.len(), counts)?;
                if let Some(i) = v.iter().position(|n| !n.is_finite()) {
                    return Err(normals_attr.invalid(format!("normal {i} is not finite")));
                }
                Some(CurvePrimvar { values: v, interpolation })
            }
        };

        let points = PointSamples::new(times, positions).map_err(|e| points_attr.invalid(e.to_string()))?;
        let material = self.materials.bound(&ctx, self.stage, path, self.frame, true, &mut self.warnings)?;
        // The ribbons' colour: displayColor without a material, else the primvar the
        // material's diffuseColor reader reads.
        let colour_primvar = if crate::material::binding(&ctx, self.stage, path)?.is_none() {
            Some("displayColor".to_owned())
        } else {
            self.materials.primvars[material].iter().find(|pv| pv.input == Input::Diffuse).map(|pv| pv.varname.clone())
        };
        let colors = match colour_primvar {
            None => None,
            Some(name) => {
                let attr = Attr::new(&ctx, prim, p, format!("primvars:{name}"));
                match attr.convert_at(self.frame, "numbers or vectors", values::primvar_values)? {
                    None => None,
                    Some(v) => {
                        Some(CurvePrimvar { interpolation: curve_interpolation(&attr, v.len(), counts)?, values: v })
                    }
                }
            }
        };
        let world_from_object = self.world_of(path)?;
        Ok(Some(Curves {
            colors,
            path: p.to_owned(),
            points,
            vertex_counts,
            basis,
            wrap,
            widths,
            normals,
            world_from_object,
            material,
            blur_scale: state.blur_scale,
        }))
    }

    /// Every UsdGeomCamera attribute streak uses, at the frame; unauthored ones take
    /// the schema fallbacks of [`Camera::default`].
    fn camera(&mut self, path: &sdf::Path) -> Result<Camera, UsdError> {
        let prim = self.stage.prim(path.clone());
        let p = path.as_str();
        let ctx = self.ctx.clone();
        use defaults::camera as fallback;
        let number = |name: &str, default: f64| -> Result<f64, UsdError> {
            Ok(Attr::new(&ctx, &prim, p, name).scalar_at(self.frame)?.unwrap_or(default))
        };
        let focal_length = number("focalLength", fallback::FOCAL_LENGTH.into())? as f32;
        let horizontal_aperture = number("horizontalAperture", fallback::HORIZONTAL_APERTURE.into())? as f32;
        let vertical_aperture = number("verticalAperture", fallback::VERTICAL_APERTURE.into())? as f32;
        let horizontal_aperture_offset =
            number("horizontalApertureOffset", fallback::HORIZONTAL_APERTURE_OFFSET.into())? as f32;
        let vertical_aperture_offset =
            number("verticalApertureOffset", fallback::VERTICAL_APERTURE_OFFSET.into())? as f32;
        let shutter_open = number("shutter:open", fallback::SHUTTER_OPEN)?;
        let shutter_close = number("shutter:close", fallback::SHUTTER_CLOSE)?;
        let clipping = Attr::new(&ctx, &prim, p, "clippingRange");
        let [near, far] = clipping
            .convert_at(self.frame, "a float2", values::vec2)?
            .unwrap_or(fallback::CLIPPING_RANGE.map(f64::from));
        if !(near.is_finite() && far.is_finite() && near > 0.0 && far > near) {
            return Err(clipping.invalid(format!("({near}, {far}) is not a range 0 < near < far")));
        }
        let projection_attr = Attr::new(&ctx, &prim, p, "projection");
        let projection = match projection_attr.at(self.frame)? {
            None => ProjectionMode::Perspective,
            Some(v) => match values::token(&v) {
                Some("perspective") => ProjectionMode::Perspective,
                Some("orthographic") => ProjectionMode::Orthographic,
                _ => return Err(projection_attr.invalid("expected perspective or orthographic")),
            },
        };
        let world_from_camera = self.world_of(path)?;
        Ok(Camera {
            path: p.to_owned(),
            world_from_camera,
            focal_length,
            horizontal_aperture,
            vertical_aperture,
            horizontal_aperture_offset,
            vertical_aperture_offset,
            projection,
            clipping_range: [near as f32, far as f32],
            shutter_open,
            shutter_close,
        })
    }

    /// The requested camera, else the RenderSettings' camera, else the first one.
    fn choose_camera(
        &mut self,
        options: &LoadOptions,
        cameras: &[sdf::Path],
        settings_camera: Option<sdf::Path>,
    ) -> Result<Option<Camera>, UsdError> {
        if let Some(requested) = &options.camera {
            let path = sdf::Path::from(requested.as_str());
            let camera_error =
                |message: String| UsdError::Camera { file: self.ctx.file.clone(), prim: requested.clone(), message };
            if !cameras.contains(&path) {
                let prim = self.stage.prim(path.clone());
                let valid = requested.starts_with('/') && prim.is_valid().unwrap_or(false);
                if !valid {
                    return Err(camera_error(
                        "no such prim (expected a Camera prim path such as /World/Camera)".into(),
                    ));
                }
                let type_name = prim.type_name().ok().flatten().map(|t| t.as_str().to_owned()).unwrap_or_default();
                if type_name != "Camera" {
                    let what =
                        if type_name.is_empty() { "a typeless prim".to_owned() } else { format!("a {type_name}") };
                    return Err(camera_error(format!("is {what}, not a Camera")));
                }
            }
            return self.camera(&path).map(Some);
        }
        if let Some(path) = settings_camera {
            if cameras.contains(&path) {
                return self.camera(&path).map(Some);
            }
            self.warnings.push(format!("{}: RenderSettings camera is not a Camera prim; ignored", path.as_str()));
        }
        match cameras.first() {
            Some(path) => self.camera(path).map(Some),
            None => Ok(None),
        }
    }

    fn light(&mut self, prim: &Prim, path: &sdf::Path, type_name: &str) -> Result<Light, UsdError> {
        let p = path.as_str();
        let ctx = self.ctx.clone();
        let m = self.world_of(path)?.eval(self.frame).as_dmat4();
        let mut warnings = Vec::new();
        // `inputs:` names first (UsdLux since 21.02), the older bare names as fallback.
        let input = |base: &str| -> Result<Option<(Value, Attr<'_>)>, UsdError> {
            for name in [format!("inputs:{base}"), base.to_owned()] {
                let attr = Attr::new(&ctx, prim, p, name);
                if let Some(v) = attr.at(self.frame)? {
                    return Ok(Some((v, attr)));
                }
            }
            Ok(None)
        };
        let number = |base: &str, default: f64| -> Result<f32, UsdError> {
            match input(base)? {
                None => Ok(default as f32),
                Some((v, attr)) => match values::scalar(&v) {
                    Some(x) if x.is_finite() => Ok(x as f32),
                    Some(x) => Err(attr.invalid(format!("{x} is not finite"))),
                    None => Err(attr.invalid(format!("expected a number, got {}", values::kind(&v)))),
                },
            }
        };
        let distant = type_name == "DistantLight";
        use defaults::light as fallback;
        let intensity =
            number("intensity", f64::from(if distant { fallback::DISTANT_INTENSITY } else { fallback::INTENSITY }))?;
        let exposure = number("exposure", fallback::EXPOSURE.into())?;
        let color = match input("color")? {
            None => Vec3::from_array(fallback::COLOR),
            Some((v, attr)) => match values::vec3(&v) {
                Some(c) if c.is_finite() => c.as_vec3(),
                _ => return Err(attr.invalid(format!("expected a finite color3f, got {}", values::kind(&v)))),
            },
        };
        let flag = |found: Option<(Value, Attr<'_>)>, default: bool| -> Result<bool, UsdError> {
            match found {
                None => Ok(default),
                Some((v, attr)) => values::boolean(&v)
                    .ok_or_else(|| attr.invalid(format!("expected a bool, got {}", values::kind(&v)))),
            }
        };
        // UsdLuxLightAPI: a black body's colour multiplies `color` when enabled
        // (colorTemperature's fallback is 6500 K).
        let color = if flag(input("enableColorTemperature")?, fallback::ENABLE_COLOR_TEMPERATURE)? {
            color * streak_shade::blackbody(number("colorTemperature", fallback::COLOR_TEMPERATURE.into())?)
        } else {
            color
        };
        // UsdLuxShadowAPI's `inputs:shadow:enable`, true by default.
        let shadows = flag(input("shadow:enable")?, fallback::SHADOW_ENABLE)?;
        // UsdLuxLightAPI's `inputs:normalize` (false by default) divides the radiance
        // by the world-space surface area.
        let normalize = flag(input("normalize")?, fallback::NORMALIZE)?;
        let length = |base: &str, default: f64| -> Result<f32, UsdError> {
            let x = number(base, default)?;
            if x >= 0.0 {
                Ok(x)
            } else {
                Err(Attr::new(&ctx, prim, p, format!("inputs:{base}")).invalid(format!("{x} is negative")))
            }
        };
        let axis = |v: DVec3| m.transform_vector3(v).as_vec3();
        let center = m.transform_point3(DVec3::ZERO).as_vec3();
        let light = match type_name {
            "DistantLight" => {
                // inputs:angle: the angular diameter in degrees, 0.53 by default (the sun).
                let angle = number("angle", fallback::DISTANT_ANGLE.into())?;
                Light::distant(axis(DVec3::NEG_Z), color, intensity, exposure).with_angle(angle)
            }
            "RectLight" => {
                let (w, h) = (
                    f64::from(length("width", fallback::RECT_WIDTH.into())?),
                    f64::from(length("height", fallback::RECT_HEIGHT.into())?),
                );
                let radiance = color * intensity * exposure.exp2();
                let rect = Light::Rect {
                    center,
                    u: axis(DVec3::X * (w / 2.0)),
                    v: axis(DVec3::Y * (h / 2.0)),
                    radiance,
                    map: None,
                    normalize,
                    shadows,
                };
                // texture:file multiplies the colour over the face (streak_shade's
                // light module says how the image is laid on it).
                match input("texture:file")? {
                    Some((v, attr)) => match self.light_image(&v, &attr) {
                        Ok(Some(image)) => rect.with_rect_map(Arc::new(streak_shade::texture::RectMap::new(image))),
                        Ok(None) => rect,
                        Err(e) => {
                            warnings.push(format!("{p}: {e}; using inputs:color"));
                            rect
                        }
                    },
                    None => rect,
                }
            }
            "DiskLight" => {
                let r = f64::from(length("radius", fallback::DISK_RADIUS.into())?);
                let radiance = color * intensity * exposure.exp2();
                Light::Disk { center, u: axis(DVec3::X * r), v: axis(DVec3::Y * r), radiance, normalize, shadows }
            }
            "CylinderLight" => {
                let (l, r) = (
                    f64::from(length("length", fallback::CYLINDER_LENGTH.into())?),
                    f64::from(length("radius", fallback::CYLINDER_RADIUS.into())?),
                );
                // treatAsLine: UsdLux's hint that the cylinder may be a line; the
                // cylinder itself is as good an answer and keeps its power.
                let radiance = color * intensity * exposure.exp2();
                Light::Cylinder {
                    center,
                    axis: axis(DVec3::X * (l / 2.0)),
                    u: axis(DVec3::Y * r),
                    v: axis(DVec3::Z * r),
                    radiance,
                    normalize,
                    shadows,
                }
            }
            "DomeLight" | "DomeLight_1" => {
                let mut dome = Light::dome(color, intensity, exposure).transformed(m.as_mat4());
                if let Some((v, attr)) = input("texture:file")? {
                    let format = input("texture:format")?.and_then(|(v, _)| values::token(&v).map(str::to_owned));
                    if !matches!(format.as_deref(), None | Some("automatic" | "latlong")) {
                        warnings.push(format!(
                            "{p}: texture:format {} is not supported (latlong is); using inputs:color",
                            format.unwrap_or_default()
                        ));
                    } else {
                        match self.light_image(&v, &attr) {
                            Ok(Some(image)) => {
                                dome = dome.with_map(Arc::new(streak_shade::texture::Environment::new(image)));
                            }
                            Ok(None) => {}
                            Err(e) => warnings.push(format!("{p}: {e}; using inputs:color")),
                        }
                    }
                }
                dome
            }
            _ => {
                // SphereLight's `treatAsPoint` (false by default) allows a point
                // approximation.
                let treat_as_point = Attr::new(&ctx, prim, p, "treatAsPoint");
                let point =
                    flag(treat_as_point.at(self.frame)?.map(|v| (v, treat_as_point)), fallback::TREAT_AS_POINT)?;
                let radius = match input("radius")? {
                    None => fallback::SPHERE_RADIUS,
                    Some((v, attr)) => match values::scalar(&v) {
                        Some(r) if r.is_finite() && r >= 0.0 => r as f32,
                        Some(r) => return Err(attr.invalid(format!("{r} is not a finite radius >= 0"))),
                        None => return Err(attr.invalid(format!("expected a number, got {}", values::kind(&v)))),
                    },
                };
                let scale =
                    (m.x_axis.truncate().length() + m.y_axis.truncate().length() + m.z_axis.truncate().length()) / 3.0;
                let radius = radius * scale as f32;
                if radius == 0.0 && !normalize {
                    warnings.push(format!(
                        "{p}: a SphereLight of radius 0 has no area and emits no light unless inputs:normalize is on"
                    ));
                }
                Light::sphere(center, radius, color, intensity, exposure).treated_as_point(point)
            }
        };
        self.warnings.extend(warnings);
        Ok(light.normalized(normalize).with_shadows(shadows))
    }
}

impl Reader<'_> {
    /// A light's `texture:file` (the value `v` of `attr`) read as linear RGB: `None`
    /// when no file is named, else the image or why it cannot be read (naming the
    /// attribute and the file).
    fn light_image(&self, v: &Value, attr: &Attr<'_>) -> Result<Option<streak_shade::texture::Image>, String> {
        let (authored, resolved) = match v {
            Value::AssetPath(a) => (a.as_str().to_owned(), a.resolved_path().map(str::to_owned)),
            other => (values::token(other).unwrap_or_default().to_owned(), None),
        };
        if authored.is_empty() {
            return Ok(None);
        }
        let file = crate::texture::resolve(Path::new(&self.ctx.file), &authored, resolved.as_deref());
        crate::texture::load(&file)
            .map(Some)
            .map_err(|e| format!("{}: cannot read {} ({e})", attr.name, file.display()))
    }
}

/// The element counts of a BasisCurves prim's interpolations.
#[derive(Debug, Clone, Copy)]
struct CurveCounts {
    curves: usize,
    points: usize,
    /// Segment ends (varying values).
    varying: usize,
}

/// A curve primvar's interpolation: as authored (faceVarying is varying on curves),
/// else the one its length fits (constant, per curve, per point, per segment end,
/// in that order).
fn curve_interpolation(attr: &Attr<'_>, len: usize, counts: CurveCounts) -> Result<Interpolation, UsdError> {
    let authored = attr.metadata_token("interpolation")?;
    let interpolation = match authored.as_deref() {
        Some("constant") => Interpolation::Constant,
        Some("uniform") => Interpolation::Uniform,
        Some("varying" | "faceVarying") => Interpolation::Varying,
        Some("vertex") => Interpolation::Vertex,
        Some(other) => return Err(attr.invalid(format!("interpolation {other} is not one a curve primvar can have"))),
        None if len == 1 => Interpolation::Constant,
        None if len == counts.points => Interpolation::Vertex,
        None if len == counts.curves => Interpolation::Uniform,
        None if len == counts.varying => Interpolation::Varying,
        None => Interpolation::Vertex,
    };
    let needed = match interpolation {
        Interpolation::Constant => 1,
        Interpolation::Uniform => counts.curves,
        Interpolation::Vertex => counts.points,
        Interpolation::Varying => counts.varying,
    };
    if len != needed {
        return Err(attr.invalid(format!(
            "{len} values for {interpolation:?} interpolation of {} curves with {} points (needs {needed})",
            counts.curves, counts.points
        )));
    }
    Ok(interpolation)
}

fn check_len(attr: &Attr<'_>, found: usize, points: usize) -> Result<(), UsdError> {
    if found == points { Ok(()) } else { Err(attr.invalid(format!("{found} values for {points} points"))) }
}

/// Fan-triangulates polygons (`(v0, vi, vi+1)`), skipping holes and faces with fewer
/// than three vertices (returned as a count). Left-handed meshes get their winding
/// flipped so that every triangle is counter-clockwise seen from its front. Each
/// triangle is its three corners: point, face and face-vertex (for primvars).
fn triangulate(
    counts_attr: &Attr<'_>,
    indices_attr: &Attr<'_>,
    counts: &[i64],
    indices: &[i64],
    holes: &[i64],
    points: usize,
    left_handed: bool,
) -> Result<(Vec<[Corner; 3]>, usize), UsdError> {
    let mut total: u64 = 0;
    for &c in counts {
        if c < 0 {
            return Err(counts_attr.invalid(format!("count {c} is negative")));
        }
        total = total.saturating_add(c as u64);
    }
    if total != indices.len() as u64 {
        return Err(counts_attr
            .invalid(format!("counts add up to {total}, but faceVertexIndices has {} entries", indices.len())));
    }
    let mut verts = Vec::with_capacity(indices.len());
    for &i in indices {
        match u32::try_from(i) {
            Ok(v) if (v as usize) < points => verts.push(v),
            _ => return Err(indices_attr.invalid(format!("index {i} out of range for {points} points"))),
        }
    }
    let mut hole = vec![false; counts.len()];
    for &h in holes {
        if let Some(flag) = usize::try_from(h).ok().and_then(|h| hole.get_mut(h)) {
            *flag = true;
        }
    }
    let mut corners = Vec::with_capacity(verts.len().saturating_sub(2 * counts.len()));
    let mut degenerate = 0;
    let mut start = 0usize;
    for (face, &c) in counts.iter().enumerate() {
        let c = c as usize;
        let face_verts = &verts[start..start + c];
        start += c;
        if c < 3 {
            degenerate += 1;
            continue;
        }
        if hole[face] {
            continue;
        }
        let corner = |k: usize| Corner { face: face as u32, face_vertex: (start - c + k) as u32, point: face_verts[k] };
        for k in 1..c - 1 {
            let (a, b, d) = (corner(0), corner(k), corner(k + 1));
            corners.push(if left_handed { [a, d, b] } else { [a, b, d] });
        }
    }
    Ok((corners, degenerate))
}
