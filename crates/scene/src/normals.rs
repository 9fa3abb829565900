//! Smooth vertex normals, per time sample.

use glam::Vec3;
use streak_trajectory::PointSamples;

/// Area-weighted vertex normals of `triangles` at every time sample of `points`,
/// sampled at the same times. Vertices no triangle uses get +Z.
#[must_use]
pub fn vertex_normals(points: &PointSamples, triangles: &[[u32; 3]]) -> PointSamples {
    let samples: Vec<Vec<Vec3>> =
        (0..points.times().len()).map(|k| unit(face_normal_sums(points.sample(k), triangles))).collect();
    // Same times as `points`, which are already validated.
    PointSamples::new(points.times().to_vec(), samples).unwrap_or_else(|_| PointSamples::fixed(Vec::new()))
}

/// Per vertex of `p`, the sum of its faces' normals weighted by their areas (twice
/// the area, not normalized); triangles out of range are left out.
fn face_normal_sums(p: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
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
    n
}

/// Each vector normalized, +Z where it is zero.
fn unit(v: Vec<Vec3>) -> Vec<Vec3> {
    v.into_iter().map(|v| v.normalize_or(Vec3::Z)).collect()
}

/// Per-vertex tangent frames of the texture coordinates `st` (one per point) for
/// normal mapping, in the space of `points`: `xyz` the unit tangent along
/// increasing `s`, orthogonal to the vertex normal (`normals`, or the area-weighted
/// face normals without them), and `w` the bitangent's sign: the direction of
/// increasing `t` is `w * normal x tangent`.
///
/// As MikkTSpace does, each triangle's `dp/ds` and `dp/dt` (from its positions and
/// `st`) are normalized and summed at its corners weighted by the corner's angle,
/// the sum projected onto the vertex's tangent plane. Unlike MikkTSpace, vertices
/// are not split here: a seam in `st` must already be a seam in the points (which
/// face-varying `st` gives: the USD reader splits the points it differs on).
/// Triangles whose `st` are degenerate contribute nothing; a vertex with no
/// tangent gets `xyz` zero (the renderer then leaves its normal unmapped).
///
/// ```
/// use glam::{Vec2, Vec3};
/// // A unit square in the XY plane, s along +X and t along +Y.
/// let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
/// let st = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
/// let t = streak_scene::vertex_tangents(&p, None, &[[0, 1, 2], [0, 2, 3]], &st);
/// assert!(t.iter().all(|t| (t.truncate() - Vec3::X).length() < 1e-6 && t.w == 1.0));
/// ```
#[must_use]
pub fn vertex_tangents(
    points: &[Vec3],
    normals: Option<&[Vec3]>,
    triangles: &[[u32; 3]],
    st: &[glam::Vec2],
) -> Vec<glam::Vec4> {
    let n = points.len();
    let (mut ts, mut bs) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    // Without (enough) normals, the faces' around each vertex.
    let faces = normals.is_none_or(|ns| ns.len() < n).then(|| face_normal_sums(points, triangles));
    for tri in triangles {
        let [a, b, c] = tri.map(|i| i as usize);
        if a >= n || b >= n || c >= n || a >= st.len() || b >= st.len() || c >= st.len() {
            continue;
        }
        let (e1, e2) = (points[b] - points[a], points[c] - points[a]);
        let (d1, d2) = (st[b] - st[a], st[c] - st[a]);
        let det = d1.perp_dot(d2);
        let (dp_ds, dp_dt) = ((e1 * d2.y - e2 * d1.y) / det, (e2 * d1.x - e1 * d2.x) / det);
        let frame = dp_ds.try_normalize().zip(dp_dt.try_normalize()).filter(|_| det.is_finite() && det != 0.0);
        for (corner, (prev, next)) in [(a, (c, b)), (b, (a, c)), (c, (b, a))] {
            let Some((t, bt)) = frame else { continue };
            let u = (points[prev] - points[corner]).normalize_or_zero();
            let v = (points[next] - points[corner]).normalize_or_zero();
            let angle = u.dot(v).clamp(-1.0, 1.0).acos();
            ts[corner] += t * angle;
            bs[corner] += bt * angle;
        }
    }
    (0..n)
        .map(|i| {
            let face = || faces.as_ref().map_or(Vec3::Z, |f| f[i]);
            let normal = normals.and_then(|ns| ns.get(i).copied()).unwrap_or_else(face).normalize_or(Vec3::Z);
            let t = (ts[i] - normal * normal.dot(ts[i])).normalize_or_zero();
            let sign = if normal.cross(t).dot(bs[i]) < 0.0 { -1.0 } else { 1.0 };
            t.extend(sign)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec2;

    #[test]
    fn tangents_follow_s_and_their_sign_follows_t() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let quad = [[0, 1, 2], [0, 2, 3]];
        // s along -X, t along +Y: the tangent is -X, and normal x tangent =
        // Z x -X = -Y, against t: sign -1 (mirrored texture coordinates).
        let st = [Vec2::new(1.0, 0.0), Vec2::ZERO, Vec2::Y, Vec2::ONE];
        for t in vertex_tangents(&p, None, &quad, &st) {
            assert!((t.truncate() - Vec3::NEG_X).length() < 1e-6 && t.w == -1.0, "{t}");
        }
        let st = [Vec2::ONE, Vec2::Y, Vec2::ZERO, Vec2::X];
        for t in vertex_tangents(&p, None, &quad, &st) {
            // s along -X, t along -Y: normal x tangent = Z x -X = -Y, sign +1.
            assert!((t.truncate() - Vec3::NEG_X).length() < 1e-6 && t.w == 1.0, "{t}");
        }
        // A tangent leaning out of a vertex normal is projected onto its plane.
        let st = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let tilted = [Vec3::new(0.0, 0.6, 0.8); 4];
        for t in vertex_tangents(&p, Some(&tilted), &quad, &st) {
            assert!(t.truncate().dot(tilted[0]).abs() < 1e-6 && (t.truncate() - Vec3::X).length() < 1e-6, "{t}");
        }
        // Degenerate st: no tangent.
        let flat = [Vec2::ZERO; 4];
        assert!(vertex_tangents(&p, None, &quad, &flat).iter().all(|t| t.truncate() == Vec3::ZERO));
    }
}
