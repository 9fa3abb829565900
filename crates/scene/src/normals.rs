//! Smooth vertex normals, per time sample.

use glam::Vec3;
use streak_trajectory::PointSamples;

/// Area-weighted vertex normals of `triangles` at every time sample of `points`,
/// sampled at the same times. Vertices no triangle uses get +Z.
#[must_use]
pub fn vertex_normals(points: &PointSamples, triangles: &[[u32; 3]]) -> PointSamples {
    let normals_at = |p: &[Vec3]| -> Vec<Vec3> {
        let mut n = vec![Vec3::ZERO; p.len()];
        for t in triangles {
            let [a, b, c] = t.map(|i| i as usize);
            if a >= p.len() || b >= p.len() || c >= p.len() {
                continue;
            }
            let face = (p[b] - p[a]).cross(p[c] - p[a]);
            n[a] += face;
            n[b] += face;
            n[c] += face;
        }
        n.into_iter().map(|v| v.normalize_or(Vec3::Z)).collect()
    };
    let samples: Vec<Vec<Vec3>> = (0..points.times().len()).map(|k| normals_at(points.sample(k))).collect();
    // Same times as `points`, which are already validated.
    PointSamples::new(points.times().to_vec(), samples).unwrap_or_else(|_| PointSamples::fixed(Vec::new()))
}
