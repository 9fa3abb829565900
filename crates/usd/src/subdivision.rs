//! Subdivision surfaces: a Mesh whose `subdivisionScheme` is `catmullClark` (the
//! schema default) or `loop` becomes a [`streak_surface::Cage`] with its creases,
//! corners, holes and boundary rule, and, once the camera is known, is refined
//! ([`streak_surface::Surface`]) as finely as [`Dicing`] asks on screen and drawn as
//! its limit surface with limit normals.
//!
//! Primvars follow the refinement: vertex values by the points' limit stencils,
//! faceVarying values as face-varying channels of the cage (one per distinct index
//! list; an unindexed primvar's indices are its face-vertices, so every face is a
//! region of its own) refined under `faceVaryingLinearInterpolation` and taken at
//! their limit, varying values bilinearly over each control face (a channel indexed
//! by the points, refined under `all`), and uniform values kept by the faces refined
//! from their face.

use crate::attr::{Attr, Ctx};
use crate::primvars::{self, Corner, Interpolation, Primvar, Refinable};
use crate::{Dicing, UsdError, defaults, values};
use glam::Vec3;
use openusd::usd::Prim;
use std::collections::HashMap;
use std::sync::Arc;
use streak_scene::{Input, PointSamples, Scene, VertexInput};
use streak_surface::{Boundary, Cage, FVarLinear, Options, Scheme, Surface, SurfaceError, TriangleRule};

/// The most faces one mesh is refined to (about a million triangles), whatever the
/// shading rate and `--dice-max` ask.
pub const MAX_REFINED_FACES: usize = 1 << 19;

/// A subdivision mesh's cage and rules, read with its control mesh.
pub(crate) type Tagged = (Cage, Options);

/// A subdivision mesh's primvars (material input, attribute name, values), carried
/// through its refinement.
pub(crate) type Primvars = Vec<(Input, String, Refinable)>;

/// A control mesh waiting for the camera.
pub(crate) struct Pending {
    /// Index into the scene's meshes.
    pub mesh: usize,
    pub cage: Cage,
    pub options: Options,
    pub primvars: Primvars,
}

/// `faceVaryingLinearInterpolation` tokens (UsdGeomMesh) and their rules.
const FACE_VARYING_TOKENS: [(&str, FVarLinear); 6] = [
    ("none", FVarLinear::None),
    ("cornersOnly", FVarLinear::CornersOnly),
    ("cornersPlus1", FVarLinear::CornersPlus1),
    ("cornersPlus2", FVarLinear::CornersPlus2),
    ("boundaries", FVarLinear::Boundaries),
    ("all", FVarLinear::All),
];

/// The cage of a subdivision mesh: `counts` and `indices` as authored (already
/// checked by the triangulation), faces of fewer than three vertices left out.
#[expect(clippy::too_many_arguments, reason = "the mesh's already-read arrays, passed once")]
pub(crate) fn cage(
    ctx: &Ctx,
    prim: &Prim,
    p: &str,
    frame: f64,
    scheme: Scheme,
    counts: &[i64],
    indices: &[i64],
    holes: &[i64],
    point_count: usize,
    left_handed: bool,
) -> Result<Tagged, UsdError> {
    let token = |name: &str, default: &str, allowed: &[&str]| -> Result<String, UsdError> {
        let attr = Attr::new(ctx, prim, p, name);
        match attr.at(frame)? {
            None => Ok(default.to_owned()),
            Some(v) => match values::token(&v) {
                Some(t) if allowed.contains(&t) => Ok(t.to_owned()),
                _ => Err(attr.invalid(format!("expected one of {}", allowed.join(", ")))),
            },
        }
    };
    let boundary = match token("interpolateBoundary", "edgeAndCorner", &["none", "edgeOnly", "edgeAndCorner"])?.as_str()
    {
        "none" => Boundary::None,
        "edgeOnly" => Boundary::EdgeOnly,
        _ => Boundary::EdgeAndCorner,
    };
    let triangle_rule = match token("triangleSubdivisionRule", "catmullClark", &["catmullClark", "smooth"])?.as_str() {
        "smooth" => TriangleRule::Smooth,
        _ => TriangleRule::CatmullClark,
    };
    let names: Vec<&str> = FACE_VARYING_TOKENS.iter().map(|(t, _)| *t).collect();
    let fvar = token("faceVaryingLinearInterpolation", defaults::mesh::FACE_VARYING_LINEAR_INTERPOLATION, &names)?;
    let fvar_linear = FACE_VARYING_TOKENS.iter().find(|(t, _)| *t == fvar).map_or(FVarLinear::default(), |(_, r)| *r);

    let mut cage = Cage { vertex_count: point_count, ..Cage::default() };
    let mut face_of = Vec::with_capacity(counts.len());
    let mut start = 0usize;
    for &c in counts {
        let c = usize::try_from(c).unwrap_or(0);
        let face = indices.get(start..start + c).unwrap_or(&[]);
        start += c;
        if c < 3 {
            face_of.push(None);
            continue;
        }
        face_of.push(Some(cage.face_counts.len() as u32));
        cage.face_counts.push(c as u32);
        let mut verts: Vec<u32> = face.iter().map(|&i| u32::try_from(i).unwrap_or(u32::MAX)).collect();
        if left_handed {
            verts.reverse();
        }
        cage.face_indices.extend(verts);
    }
    cage.holes =
        holes.iter().filter_map(|&h| usize::try_from(h).ok().and_then(|h| face_of.get(h).copied().flatten())).collect();

    let ints = |name: &str| Attr::new(ctx, prim, p, name).convert_at(frame, "an int array", values::int_array);
    let floats = |name: &str| Attr::new(ctx, prim, p, name).convert_at(frame, "a float array", values::float_array);
    let named = |e: SurfaceError| match e {
        SurfaceError::Invalid { attribute, message } => ctx.invalid(p, attribute, message),
        other => ctx.unsupported(p, other.to_string()),
    };
    let crease_indices = ints("creaseIndices")?.unwrap_or_default();
    if !crease_indices.is_empty() {
        let lengths = ints("creaseLengths")?.unwrap_or_default();
        let sharpnesses = floats("creaseSharpnesses")?.unwrap_or_default();
        cage.set_usd_creases(&crease_indices, &lengths, &sharpnesses).map_err(named)?;
    }
    let corner_indices = ints("cornerIndices")?.unwrap_or_default();
    if !corner_indices.is_empty() {
        let sharpnesses = floats("cornerSharpnesses")?.unwrap_or_default();
        cage.set_usd_corners(&corner_indices, &sharpnesses).map_err(named)?;
    }
    Ok((cage, Options { scheme, boundary, triangle_rule, fvar_linear, ..Options::default() }))
}

/// Refinement levels for a mesh whose longest control edge is `edge_pixels` long
/// on screen: each level halves the edges, until they are at most `rate` pixels,
/// at most `max_level`, and no more faces than [`MAX_REFINED_FACES`].
#[must_use]
pub(crate) fn levels(edge_pixels: f32, rate: f32, max_level: u8, cage: &Cage, scheme: Scheme) -> (u8, bool) {
    let wanted = if edge_pixels.is_finite() && edge_pixels > rate {
        (edge_pixels / rate).log2().ceil().min(f32::from(u8::MAX)) as u8
    } else if edge_pixels.is_finite() {
        0
    } else {
        u8::MAX
    };
    let mut level = wanted.min(max_level);
    let faces_at = |l: u8| -> usize {
        let base = match scheme {
            // The first level splits an n-gon into n quads.
            Scheme::CatmullClark if l > 0 => cage.face_indices.len(),
            _ => cage.face_counts.len(),
        };
        let growth = match scheme {
            Scheme::CatmullClark => l.saturating_sub(1),
            Scheme::Loop => l,
        };
        base.saturating_mul(1usize.checked_shl(2 * u32::from(growth)).unwrap_or(usize::MAX))
    };
    let mut budgeted = false;
    while level > 0 && faces_at(level) > MAX_REFINED_FACES {
        level -= 1;
        budgeted = true;
    }
    (level, budgeted)
}

/// Refines every pending mesh of `scene` for its camera (else the framing camera).
pub(crate) fn refine(
    scene: &mut Scene,
    pending: Vec<Pending>,
    dicing: &Dicing,
    warnings: &mut Vec<String>,
) -> Result<(), SurfaceRefineError> {
    if pending.is_empty() {
        return Ok(());
    }
    let camera = scene.camera.clone().unwrap_or_else(|| scene.framing_camera());
    let [w, h] = dicing.resolution.or(scene.resolution).unwrap_or([640, 480]);
    let projection = streak_raster::Projection::from_lens(
        w,
        h,
        &camera.lens(),
        scene.aspect_ratio_conform_policy,
        scene.pixel_aspect_ratio,
    );
    let shade_time = dicing.shade_time.clamp(0.0, 1.0);
    let time = if scene.motion_blur { camera.shutter_time(scene.frame, shade_time) } else { scene.frame };
    let camera_from_world = camera.world_from_camera.eval(time).inverse();
    let rate = if dicing.shading_rate.is_finite() && dicing.shading_rate > 0.0 { dicing.shading_rate } else { 1.0 };
    // Instances of one prototype share their control points (one `Arc`): refined
    // alike, they share the refinement too.
    let mut shared: HashMap<(usize, u8), Refined> = HashMap::new();
    for Pending { mesh, mut cage, options, primvars } in pending {
        let Some(mesh) = scene.meshes.get_mut(mesh) else { continue };
        // The longest control edge on screen at the shading moment (an edge behind
        // the camera counts as at the near plane).
        let edge_pixels = match &projection {
            Some(projection) => {
                let m = camera_from_world * mesh.world_from_object.eval(time);
                let points: Vec<Vec3> = mesh.points.eval_all(time).iter().map(|&q| m.transform_point3(q)).collect();
                let near = projection.depth_range()[0];
                let mut longest = 0.0f32;
                let mut start = 0usize;
                for &c in &cage.face_counts {
                    let face = cage.face_indices.get(start..start + c as usize).unwrap_or(&[]);
                    start += c as usize;
                    for (k, &a) in face.iter().enumerate() {
                        let b = face[(k + 1) % face.len()];
                        let (Some(&pa), Some(&pb)) = (points.get(a as usize), points.get(b as usize)) else { continue };
                        let depth = (-pa.z).min(-pb.z).max(near);
                        longest = longest.max(pa.distance(pb) * projection.pixels_per_unit(depth));
                    }
                }
                longest
            }
            None => f32::INFINITY,
        };
        let (levels, budgeted) = levels(edge_pixels, rate, dicing.max_level, &cage, options.scheme);
        if budgeted {
            warnings.push(format!(
                "{}: refined to {levels} levels only, the most that stays within {MAX_REFINED_FACES} faces",
                mesh.path
            ));
        }
        let key = (Arc::as_ptr(&mesh.points) as usize, levels);
        if let Some(r) = shared.get(&key) {
            (mesh.points, mesh.normals, mesh.triangles, mesh.inputs) =
                (r.0.clone(), Some(r.1.clone()), r.2.clone(), r.3.clone());
            continue;
        }
        // One face-varying channel per distinct index list; varying primvars
        // (bilinear) in channels of their own, refined under `all`: by the surface
        // itself when no other channel needs the mesh's rule, else by a second
        // refinement of the same topology (its triangles are the surface's).
        let mut linear_channels: Vec<Vec<u32>> = Vec::new();
        let mut channel_of = Vec::with_capacity(primvars.len());
        for (_, _, values) in &primvars {
            channel_of.push(match values {
                Refinable::FaceVarying { indices, linear, .. } => {
                    let channels = if *linear { &mut linear_channels } else { &mut cage.face_varying };
                    Some(channels.iter().position(|c| c == indices).unwrap_or_else(|| {
                        channels.push(indices.clone());
                        channels.len() - 1
                    }))
                }
                _ => None,
            });
        }
        let only_linear = cage.face_varying.is_empty() && !linear_channels.is_empty();
        if only_linear {
            cage.face_varying = std::mem::take(&mut linear_channels);
        }
        let all = Options { fvar_linear: FVarLinear::All, ..options };
        let refine = |cage: &Cage, options: &Options| {
            Surface::new(cage, options, levels).map_err(|e| format!("{}: {e}; drawing the control mesh", mesh.path))
        };
        let surface = refine(&cage, if only_linear { &all } else { &options });
        let linear_surface = if linear_channels.is_empty() {
            Ok(None)
        } else {
            refine(&Cage { face_varying: linear_channels, ..cage.clone() }, &all).map(Some)
        };
        let (surface, linear_surface) = match (surface, linear_surface) {
            (Ok(s), Ok(l)) => (s, l),
            (Err(warning), _) | (_, Err(warning)) => {
                warnings.push(warning);
                continue;
            }
        };
        let points = &mesh.points;
        let times = points.times().to_vec();
        let (mut positions, mut normals) = (Vec::with_capacity(times.len()), Vec::with_capacity(times.len()));
        for k in 0..times.len() {
            let (p, n) = surface.evaluate(points.sample(k));
            positions.push(p);
            normals.push(n);
        }
        let error = |e: streak_trajectory::TrajectoryError| SurfaceRefineError {
            prim: mesh.path.clone(),
            message: e.to_string(),
        };
        let refined = match points.velocities() {
            Some(v) => {
                let accelerations = points.accelerations().map(|a| surface.limit_values(a));
                let p = positions.first().cloned().unwrap_or_default();
                PointSamples::with_velocities(
                    times[0],
                    p,
                    surface.limit_values(v),
                    accelerations,
                    points.time_codes_per_second(),
                )
                .map_err(error)?
            }
            None => PointSamples::new(times.clone(), positions).map_err(error)?,
        };
        let normals = if points.velocities().is_some() { normals.into_iter().take(1).collect() } else { normals };
        let normal_times = if points.velocities().is_some() { vec![times[0]] } else { times };
        let normals = PointSamples::new(normal_times, normals).map_err(error)?;
        if primvars.is_empty() {
            mesh.normals = Some(normals.into());
            mesh.points = refined.into();
            mesh.triangles = surface.triangles().to_vec().into();
            shared.insert(key, refined_of(mesh));
            continue;
        }
        // Primvars: per-point values at their limit as the points are, face-varying
        // channels at theirs, per-face values kept by the faces refined from their
        // face (splitting the vertices between corners of different values). A
        // triangle corner's face-vertex is its place in the triangle list.
        let faces = if primvars.iter().any(|(_, _, v)| matches!(v, Refinable::PerFace(_))) {
            let Some(faces) = triangle_faces(&cage, &options, &surface) else {
                warnings
                    .push(format!("{}: primvars could not follow the refinement; drawing the control mesh", mesh.path));
                continue;
            };
            faces
        } else {
            vec![0; surface.triangles().len()]
        };
        let corners: Vec<[Corner; 3]> = surface
            .triangles()
            .iter()
            .zip(&faces)
            .enumerate()
            .map(|(t, (tri, &f))| {
                std::array::from_fn(|k| Corner { face: f, face_vertex: (3 * t + k) as u32, point: tri[k] })
            })
            .collect();
        let mut carried: Vec<(Input, Primvar)> = Vec::with_capacity(primvars.len());
        for ((input, name, values), channel) in primvars.into_iter().zip(channel_of) {
            let primvar = match values {
                Refinable::Constant(v) => Primvar::new(name, Interpolation::Constant, vec![v]),
                Refinable::PerPoint(v) => Primvar::new(name, Interpolation::Vertex, surface.limit_values(&v)),
                Refinable::PerFace(v) => Primvar::new(name, Interpolation::Uniform, v),
                Refinable::FaceVarying { values, linear, .. } => {
                    // Every face-varying primvar was given its channel above.
                    let refined_by = if linear && !only_linear { linear_surface.as_ref() } else { Some(&surface) };
                    let fvar = channel.and_then(|c| refined_by?.face_varying(c)).ok_or_else(|| SurfaceRefineError {
                        prim: mesh.path.clone(),
                        message: format!("{name}: no face-varying channel"),
                    })?;
                    let indices = fvar.triangles().iter().flatten().copied().collect();
                    Primvar::indexed(name, Interpolation::FaceVarying, fvar.values(&values), indices)
                }
            };
            carried.push((input, primvar));
        }
        let refs: Vec<&Primvar> = carried.iter().map(|(_, p)| p).collect();
        let split = primvars::split(&corners, surface.vertex_count(), &refs);
        let (points, normals) = match &split.points {
            None => (refined, normals),
            Some(origin) => {
                let missing = || SurfaceRefineError { prim: mesh.path.clone(), message: "vertex out of range".into() };
                (refined.gather(origin).ok_or_else(missing)?, normals.gather(origin).ok_or_else(missing)?)
            }
        };
        let mut inputs: Vec<VertexInput> = carried
            .into_iter()
            .zip(split.values)
            .map(|((input, primvar), values)| VertexInput { input, values, primvar: primvar.name })
            .collect();
        // Fully opaque everywhere: no transparency to decide (as for polygon meshes).
        inputs.retain(|i| i.input != streak_scene::Input::Opacity || i.values.iter().any(|o| o.x < 1.0));
        mesh.normals = Some(normals.into());
        mesh.points = points.into();
        mesh.triangles = split.triangles.into();
        // Fully opaque everywhere: no transparency to decide.
        inputs.retain(|i| i.input != Input::Opacity || i.values.iter().any(|o| o.x < 1.0));
        mesh.inputs = inputs.into();
        shared.insert(key, refined_of(mesh));
    }
    Ok(())
}

/// A refined mesh's shared geometry: points, normals, triangles, per-vertex inputs.
type Refined = (Arc<PointSamples>, Arc<PointSamples>, Arc<Vec<[u32; 3]>>, Arc<Vec<VertexInput>>);

fn refined_of(mesh: &streak_scene::Mesh) -> Refined {
    let normals = mesh.normals.clone().unwrap_or_else(|| Arc::new(PointSamples::fixed(Vec::new())));
    (mesh.points.clone(), normals, mesh.triangles.clone(), mesh.inputs.clone())
}

/// The cage face each of `surface`'s triangles is refined from: every level cuts
/// a Catmull-Clark n-gon into n quads (a Loop triangle into 4 triangles), children
/// in their parent's order, and the finest faces are fanned into triangles, holes
/// left out. `None` when the count does not come out (faces made holes by the
/// boundary rule).
fn triangle_faces(cage: &Cage, options: &Options, surface: &Surface) -> Option<Vec<u32>> {
    let levels = u32::from(surface.levels());
    let holes: std::collections::HashSet<u32> = cage.holes.iter().copied().collect();
    let mut faces = Vec::with_capacity(surface.triangles().len());
    for (f, &n) in cage.face_counts.iter().enumerate() {
        let triangles = match (options.scheme, levels) {
            (_, 0) => n as usize - 2,
            (Scheme::CatmullClark, l) => n as usize * 4usize.pow(l - 1) * 2,
            (Scheme::Loop, l) => 4usize.pow(l),
        };
        if !holes.contains(&(f as u32)) {
            faces.extend(std::iter::repeat_n(f as u32, triangles));
        }
    }
    (faces.len() == surface.triangles().len()).then_some(faces)
}

/// A refined mesh whose points the trajectory rejects (cannot happen for finite
/// control points; reported rather than unwrapped).
#[derive(Debug)]
pub(crate) struct SurfaceRefineError {
    pub prim: String,
    pub message: String,
}
