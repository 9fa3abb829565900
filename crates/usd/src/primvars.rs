//! Primvars (`UsdGeomPrimvar`): values over a gprim's surface with an interpolation
//! and optional `:indices`, expanded to the per-vertex values the renderer
//! interpolates.
//!
//! The five interpolations (UsdGeomPrimvar's documentation) give a mesh
//! - `constant`: one value,
//! - `uniform`: one per face,
//! - `vertex` and `varying`: one per point (for a polygon mesh these agree; they
//!   differ only on subdivision surfaces, where vertex follows the limit surface and
//!   varying is linear),
//! - `faceVarying`: one per face-vertex (entry of `faceVertexIndices`).
//!
//! With `primvars:<name>:indices` the elements above are indices into the values.
//! Per-face and per-face-vertex values can differ on the faces around a point, so
//! a point is split into one vertex per distinct combination of the values its
//! corners use ([`split`]): seams appear exactly where the values differ, and
//! faces sharing an element (an indexed faceVarying value, say) stay joined.

use crate::attr::{Attr, Ctx};
use crate::{UsdError, defaults, values};
use glam::Vec3;
use openusd::usd::Prim;
use std::collections::HashMap;

/// Where a triangle corner comes from in the polygon mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Corner {
    pub face: u32,
    /// Index into `faceVertexIndices`.
    pub face_vertex: u32,
    pub point: u32,
}

/// How a primvar's elements map onto a mesh.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Interpolation {
    Constant,
    Uniform,
    Vertex,
    Varying,
    FaceVarying,
}

impl Interpolation {
    fn from_token(token: &str) -> Option<Self> {
        Some(match token {
            "constant" => Self::Constant,
            "uniform" => Self::Uniform,
            "vertex" => Self::Vertex,
            "varying" => Self::Varying,
            "faceVarying" => Self::FaceVarying,
            _ => return None,
        })
    }

    /// Whether values can differ between the corners of one point.
    fn splits(self) -> bool {
        matches!(self, Self::Uniform | Self::FaceVarying)
    }
}

/// The counts of a polygon mesh's elements.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Topology {
    pub faces: usize,
    pub face_vertices: usize,
    pub points: usize,
}

/// One primvar, read and checked against a mesh.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Primvar {
    /// The attribute, `primvars:<name>`.
    pub name: String,
    pub interpolation: Interpolation,
    values: Vec<Vec3>,
    indices: Option<Vec<u32>>,
}

impl Primvar {
    /// `primvars:<name>` of `prim` at `frame`, checked against `topology`; `None`
    /// when unauthored or blocked.
    ///
    /// # Errors
    /// Values that are not numbers or vectors, an unknown interpolation, a count
    /// that does not match the interpolation, indices out of range.
    pub fn read(
        ctx: &Ctx,
        prim: &Prim,
        p: &str,
        name: &str,
        frame: f64,
        topology: Topology,
    ) -> Result<Option<Self>, UsdError> {
        let attr = Attr::new(ctx, prim, p, format!("primvars:{name}"));
        let Some(values) = attr.convert_at(frame, "numbers or vectors", values::primvar_values)? else {
            return Ok(None);
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(attr.invalid(format!("value {i} is not finite")));
        }
        let token = attr.metadata_token("interpolation")?;
        let token = token.as_deref().unwrap_or(defaults::imageable::INTERPOLATION);
        let interpolation = Interpolation::from_token(token).ok_or_else(|| {
            attr.invalid(format!("interpolation {token} is not one of constant, uniform, vertex, varying, faceVarying"))
        })?;
        let elements = match interpolation {
            Interpolation::Constant => 1,
            Interpolation::Uniform => topology.faces,
            Interpolation::Vertex | Interpolation::Varying => topology.points,
            Interpolation::FaceVarying => topology.face_vertices,
        };
        let indices_attr = Attr::new(ctx, prim, p, format!("primvars:{name}:indices"));
        let indices = match indices_attr.convert_at(frame, "an int array", values::int_array)? {
            None => None,
            Some(raw) => {
                let mut indices = Vec::with_capacity(raw.len());
                for &i in &raw {
                    match u32::try_from(i) {
                        Ok(k) if (k as usize) < values.len() => indices.push(k),
                        _ => {
                            return Err(
                                indices_attr.invalid(format!("index {i} out of range for {} values", values.len()))
                            );
                        }
                    }
                }
                Some(indices)
            }
        };
        let count = indices.as_ref().map_or(values.len(), Vec::len);
        // A constant primvar's array may hold more than one element (an array-valued
        // constant): its first is the colour.
        let fits = if interpolation == Interpolation::Constant { count >= 1 } else { count == elements };
        if !fits {
            let what = if indices.is_some() { "indices" } else { "values" };
            return Err(attr.invalid(format!("{count} {what} for {token} interpolation, which needs {elements}")));
        }
        Ok(Some(Self { name: attr.name.clone(), interpolation, values, indices }))
    }

    /// Which of the values a corner takes.
    fn value_index(&self, corner: Corner) -> usize {
        let element = match self.interpolation {
            Interpolation::Constant => 0,
            Interpolation::Uniform => corner.face as usize,
            Interpolation::Vertex | Interpolation::Varying => corner.point as usize,
            Interpolation::FaceVarying => corner.face_vertex as usize,
        };
        // Checked by `read`: elements and indices are in range.
        self.indices.as_ref().map_or(element, |ix| ix[element] as usize)
    }

    fn value(&self, corner: Corner) -> Vec3 {
        self.values[self.value_index(corner)]
    }
}

/// A primvar of a subdivision surface, in the form its refinement carries: one
/// value, one per control point (refined as the points are), one per face of the
/// cage (the surface's faces keep their control face's value), or one per
/// face-vertex of the cage through an index (a face-varying channel, refined with
/// the surface: faces share a value where their indices agree).
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Refinable {
    Constant(Vec3),
    PerPoint(Vec<Vec3>),
    PerFace(Vec<Vec3>),
    /// `indices`: per face-vertex of the cage (its faces, in its winding), into
    /// `values`. `linear`: interpolated bilinearly over the refined faces whatever
    /// `faceVaryingLinearInterpolation` says (a varying primvar, whose `indices` are
    /// the face-vertices' points).
    FaceVarying {
        values: Vec<Vec3>,
        indices: Vec<u32>,
        linear: bool,
    },
}

impl Primvar {
    /// A primvar of `values` without indices.
    pub fn new(name: String, interpolation: Interpolation, values: Vec<Vec3>) -> Self {
        Self { name, interpolation, values, indices: None }
    }

    /// A primvar of `values` through `indices` (each in range: the caller's
    /// refinement made them).
    pub fn indexed(name: String, interpolation: Interpolation, values: Vec<Vec3>, indices: Vec<u32>) -> Self {
        Self { name, interpolation, values, indices: Some(indices) }
    }

    /// The values as a subdivision surface's refinement carries them, for a mesh of
    /// `points` points and faces of `counts` vertices (`face_indices`, as authored
    /// and checked), faces of fewer than three left out and, `left_handed`, every
    /// face's corners reversed, as the cage leaves and winds them.
    pub fn refinable(&self, counts: &[i64], face_indices: &[i64], points: usize, left_handed: bool) -> Refinable {
        let corner = |face: usize, face_vertex: usize, point: usize| Corner {
            face: face as u32,
            face_vertex: face_vertex as u32,
            point: point as u32,
        };
        match self.interpolation {
            Interpolation::Constant => Refinable::Constant(self.value(corner(0, 0, 0))),
            Interpolation::Vertex => Refinable::PerPoint((0..points).map(|i| self.value(corner(0, 0, i))).collect()),
            // Varying: bilinear over each face (UsdGeomPrimvar), so over the refined
            // faces too: a linear face-varying channel whose indices are the points.
            Interpolation::Varying | Interpolation::Uniform | Interpolation::FaceVarying => {
                let mut per_face = Vec::with_capacity(counts.len());
                let mut indices = Vec::new();
                // A face's `c` corners' indices, in the cage's winding.
                let mut wind = |c: usize, index: &dyn Fn(usize) -> u32| {
                    if left_handed {
                        indices.extend((0..c).rev().map(index));
                    } else {
                        indices.extend((0..c).map(index));
                    }
                };
                let last_point = points.saturating_sub(1) as u32;
                let mut start = 0usize;
                for (f, &c) in counts.iter().enumerate() {
                    let c = usize::try_from(c).unwrap_or(0);
                    if c >= 3 {
                        match self.interpolation {
                            Interpolation::Uniform => per_face.push(self.value(corner(f, start, 0))),
                            Interpolation::Varying => wind(c, &|k| {
                                let i = face_indices.get(start + k).copied().unwrap_or(0);
                                u32::try_from(i).unwrap_or(0).min(last_point)
                            }),
                            _ => wind(c, &|k| self.value_index(corner(f, start + k, 0)) as u32),
                        }
                    }
                    start += c;
                }
                match self.interpolation {
                    Interpolation::Uniform => Refinable::PerFace(per_face),
                    Interpolation::Varying => {
                        let values = (0..points).map(|i| self.value(corner(0, 0, i))).collect();
                        Refinable::FaceVarying { values, indices, linear: true }
                    }
                    _ => Refinable::FaceVarying { values: self.values.clone(), indices, linear: false },
                }
            }
        }
    }
}

/// A mesh's triangles with primvars made per-vertex: the triangles over the new
/// vertices, each new vertex's original point, and each primvar's value per new
/// vertex (in the order given).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Split {
    pub triangles: Vec<[u32; 3]>,
    /// `None`: the vertices are the points (nothing needed splitting).
    pub points: Option<Vec<u32>>,
    pub values: Vec<Vec<Vec3>>,
}

/// Splits points whose corners take different values of a uniform or faceVarying
/// primvar, and gives every primvar's value per resulting vertex.
pub(crate) fn split(corners: &[[Corner; 3]], points: usize, primvars: &[&Primvar]) -> Split {
    let splitting: Vec<&Primvar> = primvars.iter().copied().filter(|p| p.interpolation.splits()).collect();
    let first_corner = |point: usize| -> Corner { Corner { face: 0, face_vertex: 0, point: point as u32 } };
    if splitting.is_empty() || corners.is_empty() {
        // Every primvar is constant or per point.
        let values = primvars.iter().map(|p| (0..points).map(|i| p.value(first_corner(i))).collect()).collect();
        let triangles = corners.iter().map(|c| c.map(|k| k.point)).collect();
        return Split { triangles, points: None, values };
    }
    // A vertex per (point, value indices of the splitting primvars). Each point
    // keeps its own index for the first values it is seen with; the other
    // combinations are new vertices after the points.
    let mut index: HashMap<(u32, Vec<u32>), u32> = HashMap::new();
    let mut origin: Vec<Corner> = (0..points).map(first_corner).collect();
    let mut seen = vec![false; points];
    let mut triangles = Vec::with_capacity(corners.len());
    for tri in corners {
        let mut out = [0u32; 3];
        for (o, &corner) in out.iter_mut().zip(tri) {
            let key: Vec<u32> = splitting.iter().map(|p| p.value_index(corner) as u32).collect();
            let point = corner.point as usize;
            if !seen[point] {
                seen[point] = true;
                origin[point] = corner;
                index.insert((corner.point, key), corner.point);
                *o = corner.point;
                continue;
            }
            let next = origin.len() as u32;
            *o = *index.entry((corner.point, key)).or_insert_with(|| {
                origin.push(corner);
                next
            });
        }
        triangles.push(out);
    }
    let values = primvars.iter().map(|p| origin.iter().map(|&c| p.value(c)).collect()).collect();
    Split { triangles, points: Some(origin.iter().map(|c| c.point).collect()), values }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn primvar(interpolation: Interpolation, values: Vec<f32>, indices: Option<Vec<u32>>) -> Primvar {
        Primvar {
            name: "primvars:x".into(),
            interpolation,
            values: values.into_iter().map(Vec3::splat).collect(),
            indices,
        }
    }

    /// Two triangles of two quads' worth: faces 0 and 1 share the edge of points 1
    /// and 2; face-vertices 0..3 and 3..6.
    fn corners() -> Vec<[Corner; 3]> {
        let c = |face, face_vertex, point| Corner { face, face_vertex, point };
        vec![[c(0, 0, 0), c(0, 1, 1), c(0, 2, 2)], [c(1, 3, 2), c(1, 4, 1), c(1, 5, 3)]]
    }

    #[test]
    fn per_point_primvars_keep_the_points() {
        let vertex = primvar(Interpolation::Vertex, vec![0.0, 1.0, 2.0, 3.0], None);
        let constant = primvar(Interpolation::Constant, vec![7.0], None);
        let s = split(&corners(), 4, &[&vertex, &constant]);
        assert_eq!(s.points, None);
        assert_eq!(s.triangles, vec![[0, 1, 2], [2, 1, 3]]);
        assert_eq!(s.values[0], [0.0, 1.0, 2.0, 3.0].map(Vec3::splat));
        assert_eq!(s.values[1], vec![Vec3::splat(7.0); 4]);
        // Indexed vertex values.
        let indexed = primvar(Interpolation::Varying, vec![5.0, 6.0], Some(vec![1, 1, 0, 0]));
        assert_eq!(split(&corners(), 4, &[&indexed]).values[0], [6.0, 6.0, 5.0, 5.0].map(Vec3::splat));
    }

    #[test]
    fn uniform_and_face_varying_values_split_points_only_where_they_differ() {
        let uniform = primvar(Interpolation::Uniform, vec![1.0, 2.0], None);
        let s = split(&corners(), 4, &[&uniform]);
        // Points 1 and 2 keep their indices for face 0 and get new vertices 5 and 4
        // for face 1.
        assert_eq!(s.points.as_deref(), Some(&[0, 1, 2, 3, 2, 1][..]));
        assert_eq!(s.triangles, vec![[0, 1, 2], [4, 5, 3]]);
        assert_eq!(s.values[0], [1.0, 1.0, 1.0, 2.0, 2.0, 2.0].map(Vec3::splat));
        // The same value on both faces through indices: no seam.
        let same = primvar(Interpolation::Uniform, vec![4.0], Some(vec![0, 0]));
        let s = split(&corners(), 4, &[&same]);
        assert_eq!(s.points.as_deref(), Some(&[0, 1, 2, 3][..]));
        assert_eq!(s.triangles, vec![[0, 1, 2], [2, 1, 3]]);
        // faceVarying, indexed: point 1 shares its value, point 2 does not.
        let fv = primvar(Interpolation::FaceVarying, vec![0.0, 1.0, 2.0, 3.0, 4.0], Some(vec![0, 1, 2, 3, 1, 4]));
        let s = split(&corners(), 4, &[&fv]);
        assert_eq!(s.points.as_deref(), Some(&[0, 1, 2, 3, 2][..]));
        assert_eq!(s.triangles, vec![[0, 1, 2], [4, 1, 3]]);
        assert_eq!(s.values[0], [0.0, 1.0, 2.0, 4.0, 3.0].map(Vec3::splat));
    }
}
