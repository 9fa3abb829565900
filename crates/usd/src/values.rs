//! Lenient conversions from `sdf::Value` to the plain numbers streak uses.
//!
//! USD lets an attribute be authored at any precision (`half`, `float`, `double`) and,
//! in hand-written files, with a near-miss type (`float3` where `point3f[]` belongs
//! is an error, but `double` where `float` is expected is common). These accept every
//! precision of the right shape and return `None` for anything else, so the caller
//! can name the attribute in its error.

use glam::{DMat4, DQuat, DVec3, Vec3};
use openusd::sdf::Value;

/// The value's variant name, for error messages ("expected float3[], got FloatVec").
pub(crate) fn kind(v: &Value) -> &'static str {
    v.into()
}

pub(crate) fn is_block(v: &Value) -> bool {
    matches!(v, Value::ValueBlock | Value::None)
}

pub(crate) fn scalar(v: &Value) -> Option<f64> {
    Some(match v {
        Value::Double(d) => *d,
        Value::Float(f) => f64::from(*f),
        Value::Half(h) => f64::from(h.to_f32()),
        Value::Int(i) => f64::from(*i),
        Value::Uint(i) => f64::from(*i),
        Value::Int64(i) => *i as f64,
        Value::Uint64(i) => *i as f64,
        Value::Uchar(i) => f64::from(*i),
        Value::TimeCode(t) => t.0,
        Value::DoubleVec(v) if v.len() == 1 => v[0],
        Value::FloatVec(v) if v.len() == 1 => f64::from(v[0]),
        _ => return None,
    })
}

pub(crate) fn boolean(v: &Value) -> Option<bool> {
    match v {
        Value::Bool(b) => Some(*b),
        other => scalar(other).map(|x| x != 0.0),
    }
}

pub(crate) fn token(v: &Value) -> Option<&str> {
    match v {
        Value::Token(t) => Some(t.as_str()),
        Value::String(s) => Some(s.as_str()),
        _ => None,
    }
}

pub(crate) fn vec2(v: &Value) -> Option<[f64; 2]> {
    Some(match v {
        Value::Vec2d(a) => [a.x, a.y],
        Value::Vec2f(a) => [f64::from(a.x), f64::from(a.y)],
        Value::Vec2h(a) => [f64::from(a.x.to_f32()), f64::from(a.y.to_f32())],
        Value::Vec2i(a) => [f64::from(a.x), f64::from(a.y)],
        _ => return None,
    })
}

pub(crate) fn vec3(v: &Value) -> Option<DVec3> {
    Some(match v {
        Value::Vec3d(a) => DVec3::new(a.x, a.y, a.z),
        Value::Vec3f(a) => DVec3::new(f64::from(a.x), f64::from(a.y), f64::from(a.z)),
        Value::Vec3h(a) => DVec3::new(f64::from(a.x.to_f32()), f64::from(a.y.to_f32()), f64::from(a.z.to_f32())),
        Value::Vec3i(a) => DVec3::new(f64::from(a.x), f64::from(a.y), f64::from(a.z)),
        _ => return None,
    })
}

/// The first three components of a 4-vector (a `UsdUVTexture` `fallback`).
pub(crate) fn vec4_rgb(v: &Value) -> Option<DVec3> {
    Some(match v {
        Value::Vec4d(a) => DVec3::new(a.x, a.y, a.z),
        Value::Vec4f(a) => DVec3::new(f64::from(a.x), f64::from(a.y), f64::from(a.z)),
        Value::Vec4h(a) => DVec3::new(f64::from(a.x.to_f32()), f64::from(a.y.to_f32()), f64::from(a.z.to_f32())),
        other => return vec3(other),
    })
}

/// Component `i` (0..4) of a 3- or 4-vector.
pub(crate) fn component(v: &Value, i: usize) -> Option<f64> {
    let all = match v {
        Value::Vec4d(a) => [a.x, a.y, a.z, a.w],
        Value::Vec4f(a) => [a.x, a.y, a.z, a.w].map(f64::from),
        Value::Vec4h(a) => [a.x, a.y, a.z, a.w].map(|h| f64::from(h.to_f32())),
        other => {
            let c = vec3(other)?;
            [c.x, c.y, c.z, 1.0]
        }
    };
    all.get(i).copied()
}

/// A quaternion; USD stores `(w, x, y, z)` as real part and imaginary vector.
pub(crate) fn quat(v: &Value) -> Option<DQuat> {
    Some(match v {
        Value::Quatd(q) => DQuat::from_xyzw(q.x, q.y, q.z, q.w),
        Value::Quatf(q) => DQuat::from_xyzw(f64::from(q.x), f64::from(q.y), f64::from(q.z), f64::from(q.w)),
        Value::Quath(q) => DQuat::from_xyzw(
            f64::from(q.x.to_f32()),
            f64::from(q.y.to_f32()),
            f64::from(q.z.to_f32()),
            f64::from(q.w.to_f32()),
        ),
        _ => return None,
    })
}

/// A `matrix4d`, converted to glam's column-vector convention.
///
/// USD multiplies row vectors (`p' = p * M`, translation in the last row) and stores
/// the 16 numbers row by row. Reading that row-major array as glam's column-major one
/// is exactly the transpose, so the result satisfies `p' = M * p`.
pub(crate) fn matrix(v: &Value) -> Option<DMat4> {
    match v {
        Value::Matrix4d(m) => Some(DMat4::from_cols_array(&m.0)),
        _ => None,
    }
}

/// A primvar's values as 3-vectors: floats splatted (`x` is the value), 2-vectors
/// with `z = 0`, 4-vectors without `w`. Single values are arrays of one.
pub(crate) fn primvar_values(v: &Value) -> Option<Vec<Vec3>> {
    let h = |x: &openusd::gf::f16| x.to_f32();
    Some(match v {
        Value::FloatVec(a) => a.iter().map(|&x| Vec3::splat(x)).collect(),
        Value::DoubleVec(a) => a.iter().map(|&x| Vec3::splat(x as f32)).collect(),
        Value::HalfVec(a) => a.iter().map(|x| Vec3::splat(h(x))).collect(),
        Value::Vec2fVec(a) => a.iter().map(|p| Vec3::new(p.x, p.y, 0.0)).collect(),
        Value::Vec2dVec(a) => a.iter().map(|p| Vec3::new(p.x as f32, p.y as f32, 0.0)).collect(),
        Value::Vec2hVec(a) => a.iter().map(|p| Vec3::new(h(&p.x), h(&p.y), 0.0)).collect(),
        Value::Vec4fVec(a) => a.iter().map(|p| Vec3::new(p.x, p.y, p.z)).collect(),
        Value::Vec4dVec(a) => a.iter().map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32)).collect(),
        Value::Vec4hVec(a) => a.iter().map(|p| Vec3::new(h(&p.x), h(&p.y), h(&p.z))).collect(),
        other => match vec3_array(other) {
            Some(a) => a,
            None => vec![
                vec4_rgb(other)
                    .map(|c| c.as_vec3())
                    .or_else(|| {
                        let [x, y] = vec2(other)?;
                        Some(Vec3::new(x as f32, y as f32, 0.0))
                    })
                    .or_else(|| scalar(other).map(|x| Vec3::splat(x as f32)))?,
            ],
        },
    })
}

pub(crate) fn vec3_array(v: &Value) -> Option<Vec<Vec3>> {
    Some(match v {
        Value::Vec3fVec(a) => a.iter().map(|p| Vec3::new(p.x, p.y, p.z)).collect(),
        Value::Vec3dVec(a) => a.iter().map(|p| Vec3::new(p.x as f32, p.y as f32, p.z as f32)).collect(),
        Value::Vec3hVec(a) => a.iter().map(|p| Vec3::new(p.x.to_f32(), p.y.to_f32(), p.z.to_f32())).collect(),
        _ => return None,
    })
}

pub(crate) fn float_array(v: &Value) -> Option<Vec<f32>> {
    Some(match v {
        Value::FloatVec(a) => a.clone(),
        Value::DoubleVec(a) => a.iter().map(|&x| x as f32).collect(),
        Value::HalfVec(a) => a.iter().map(|x| x.to_f32()).collect(),
        other => vec![scalar(other)? as f32],
    })
}

pub(crate) fn int_array(v: &Value) -> Option<Vec<i64>> {
    Some(match v {
        Value::IntVec(a) => a.iter().map(|&x| i64::from(x)).collect(),
        Value::UintVec(a) => a.iter().map(|&x| i64::from(x)).collect(),
        Value::Int64Vec(a) => a.clone(),
        Value::Uint64Vec(a) => a.iter().map(|&x| i64::try_from(x).unwrap_or(i64::MAX)).collect(),
        Value::UcharVec(a) => a.iter().map(|&x| i64::from(x)).collect(),
        _ => return None,
    })
}

pub(crate) fn token_array(v: &Value) -> Option<Vec<String>> {
    Some(match v {
        Value::TokenVec(a) => a.iter().map(|t| t.as_str().to_owned()).collect(),
        Value::StringVec(a) => a.clone(),
        Value::TokenListOp(op) => op.flatten().iter().map(|t| t.as_str().to_owned()).collect(),
        Value::StringListOp(op) => op.flatten(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use openusd::gf;

    #[test]
    fn usd_row_major_matrices_become_column_vector_transforms() {
        // USD: translation (1, 2, 3) lives in the last row.
        let mut m = gf::Matrix4d::IDENTITY;
        m.0[12] = 1.0;
        m.0[13] = 2.0;
        m.0[14] = 3.0;
        let g = matrix(&Value::Matrix4d(m)).expect("a matrix");
        assert_eq!(g.transform_point3(DVec3::ZERO), DVec3::new(1.0, 2.0, 3.0));
    }

    #[test]
    fn precisions_are_accepted_and_wrong_shapes_are_not() {
        assert_eq!(scalar(&Value::Float(0.5)), Some(0.5));
        assert_eq!(scalar(&Value::Int(3)), Some(3.0));
        assert_eq!(scalar(&Value::Token("x".into())), None);
        assert_eq!(vec3(&Value::Vec3f(gf::vec3f(1.0, 2.0, 3.0))), Some(DVec3::new(1.0, 2.0, 3.0)));
        assert!(vec3_array(&Value::FloatVec(vec![1.0])).is_none());
        assert_eq!(int_array(&Value::IntVec(vec![1, -2])), Some(vec![1, -2]));
        let q = quat(&Value::Quatf(gf::Quatf { w: 1.0, x: 0.0, y: 0.0, z: 0.0 })).expect("a quaternion");
        assert_eq!(q, DQuat::IDENTITY);
    }
}
