//! Curves (hair) as camera-facing ribbons.

use crate::{Mesh, SceneError};
use glam::Vec3;
use streak_trajectory::{AnimatedTransform, PointSamples};

/// Curves as USD `BasisCurves` describe them; control points are joined linearly.
#[derive(Debug, Clone, PartialEq)]
pub struct Curves {
    pub path: String,
    pub points: PointSamples,
    /// `curveVertexCounts`.
    pub vertex_counts: Vec<u32>,
    /// One constant width, or one per point.
    pub widths: Vec<f32>,
    pub world_from_object: AnimatedTransform,
    pub material: usize,
    pub blur_scale: f32,
}

impl Curves {
    /// Ribbons two vertices wide per control point, facing `eye` (world space) as seen
    /// at time code `time`, built at every time sample of the points so they move as
    /// the curves do. Tangents are kept for hair shading.
    ///
    /// # Errors
    /// When counts do not add up to the point count or widths have the wrong length.
    pub fn to_ribbons(&self, eye: Vec3, time: f64) -> Result<Mesh, SceneError> {
        let n = self.points.len();
        let total: u64 = self.vertex_counts.iter().map(|&c| u64::from(c)).sum();
        if total != n as u64 {
            return Err(SceneError::invalid(
                &self.path,
                "curveVertexCounts",
                format!("counts add up to {total}, but there are {n} points"),
            ));
        }
        if !(self.widths.len() == 1 || self.widths.len() == n) {
            return Err(SceneError::invalid(
                &self.path,
                "widths",
                format!("{} widths for {n} points (need 1 or {n})", self.widths.len()),
            ));
        }
        if self.widths.iter().any(|w| !w.is_finite() || *w < 0.0) {
            return Err(SceneError::invalid(&self.path, "widths", "widths must be finite and >= 0"));
        }
        let eye_object = self.world_from_object.eval(time).inverse().transform_point3(eye);
        let width = |i: usize| if self.widths.len() == 1 { self.widths[0] } else { self.widths[i] };

        let mut triangles = Vec::with_capacity(2 * n);
        let mut start = 0usize;
        for &count in &self.vertex_counts {
            let count = count as usize;
            for s in 0..count.saturating_sub(1) {
                let a = 2 * (start + s) as u32;
                let b = a + 2;
                triangles.push([a, a + 1, b + 1]);
                triangles.push([a, b + 1, b]);
            }
            start += count;
        }

        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut tangents = Vec::new();
        for k in 0..self.points.times().len() {
            let p = self.points.sample(k);
            let mut pos = Vec::with_capacity(2 * n);
            let mut nor = Vec::with_capacity(2 * n);
            let mut tan = Vec::with_capacity(2 * n);
            let mut start = 0usize;
            for &count in &self.vertex_counts {
                let count = count as usize;
                for s in 0..count {
                    let i = start + s;
                    let prev = p[if s == 0 { i } else { i - 1 }];
                    let next = p[if s + 1 == count { i } else { i + 1 }];
                    let t = (next - prev).normalize_or(Vec3::Y);
                    let to_eye = (eye_object - p[i]).normalize_or(Vec3::Z);
                    let side = t.cross(to_eye).normalize_or(t.any_orthonormal_vector());
                    let half = 0.5 * width(i) * side;
                    pos.push(p[i] - half);
                    pos.push(p[i] + half);
                    let normal = side.cross(t).normalize_or(to_eye);
                    nor.extend([normal, normal]);
                    tan.extend([t, t]);
                }
                start += count;
            }
            positions.push(pos);
            normals.push(nor);
            tangents.push(tan);
        }
        let times = self.points.times().to_vec();
        let err = |e: streak_trajectory::TrajectoryError| SceneError::invalid(&self.path, "points", e.to_string());
        Ok(Mesh {
            path: self.path.clone(),
            points: PointSamples::new(times.clone(), positions).map_err(err)?,
            normals: Some(PointSamples::new(times.clone(), normals).map_err(err)?),
            tangents: Some(PointSamples::new(times, tangents).map_err(err)?),
            world_from_object: self.world_from_object.clone(),
            triangles,
            material: self.material,
            blur_scale: self.blur_scale,
            inputs: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strand() -> Curves {
        Curves {
            path: "/hair".into(),
            points: PointSamples::fixed(vec![Vec3::ZERO, Vec3::Y, Vec3::new(0.0, 2.0, 0.0)]),
            vertex_counts: vec![3],
            widths: vec![0.2],
            world_from_object: AnimatedTransform::identity(),
            material: 0,
            blur_scale: 1.0,
        }
    }

    #[test]
    fn ribbon_faces_the_eye_with_the_curve_width() {
        let m = strand().to_ribbons(Vec3::new(0.0, 1.0, 10.0), 0.0).expect("valid curves");
        assert_eq!(m.triangles.len(), 4);
        assert_eq!(m.points.len(), 6);
        let p = m.points.sample(0);
        assert!(((p[1] - p[0]).length() - 0.2).abs() < 1e-6);
        // Side vector is horizontal (perpendicular to the strand and the view).
        assert!((p[1] - p[0]).normalize().dot(Vec3::X).abs() > 0.999);
        let n = m.normals.as_ref().expect("ribbons have normals").sample(0)[0];
        assert!(n.dot(Vec3::Z).abs() > 0.999);
    }

    #[test]
    fn bad_counts_name_the_attribute() {
        let mut c = strand();
        c.vertex_counts = vec![4];
        let e = c.to_ribbons(Vec3::Z, 0.0).expect_err("counts do not match");
        assert!(e.to_string().contains("/hair: curveVertexCounts"), "{e}");
        let mut c = strand();
        c.widths = vec![0.1, 0.2];
        assert!(c.to_ribbons(Vec3::Z, 0.0).expect_err("bad widths").to_string().contains("widths"));
    }
}
