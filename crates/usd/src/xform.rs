//! `xformOpOrder` stacks as [`AnimatedOp`]s.
//!
//! Each op keeps its own time samples so that the trajectory crate interpolates op
//! values (angles, quaternions, vectors) before composing them: a `rotateZ` sampled
//! at 0 and 90 degrees sweeps an exact arc, where interpolating the composed
//! matrices would cut the corner.

use crate::attr::{Attr, Ctx};
use crate::values;
use glam::{Quat, Vec3};
use openusd::sdf::Value;
use openusd::usd::Prim;
use streak_trajectory::{AnimatedOp, RotationOrder, XformOp};

const RESET: &str = "!resetXformStack!";
const INVERT: &str = "!invert!";

/// A prim's own transform ops, in `xformOpOrder`.
#[derive(Debug, Default)]
pub(crate) struct LocalOps {
    pub ops: Vec<AnimatedOp>,
    /// `!resetXformStack!`: the prim ignores its ancestors' transforms.
    pub resets: bool,
    /// Times of the ops' authored time samples.
    pub times: Vec<f64>,
    pub warnings: Vec<String>,
}

/// Reads `prim`'s `xformOpOrder` and the ops it names. Ops authored only as a default
/// value become one sample at `default_time`.
pub(crate) fn local_ops(ctx: &Ctx, prim: &Prim, path: &str, default_time: f64) -> Result<LocalOps, crate::UsdError> {
    let mut out = LocalOps::default();
    let order_attr = Attr::new(ctx, prim, path, "xformOpOrder");
    let Some(order) = order_attr.attr.get::<Value>().map_err(|e| ctx.usd(path, "xformOpOrder", &e))? else {
        return Ok(out);
    };
    if values::is_block(&order) {
        return Ok(out);
    }
    let Some(order) = values::token_array(&order) else {
        return Err(order_attr.invalid(format!("expected token[], got {}", values::kind(&order))));
    };
    for (i, entry) in order.iter().enumerate() {
        if entry == RESET {
            if i == 0 {
                out.resets = true;
                continue;
            }
            return Err(order_attr.invalid(format!("{RESET} must come first, found at index {i}")));
        }
        let (inverse, name) = match entry.strip_prefix(INVERT) {
            Some(rest) => (true, rest),
            None => (false, entry.as_str()),
        };
        let Some(kind) = name.strip_prefix("xformOp:").map(|k| k.split(':').next().unwrap_or(k)) else {
            out.warnings.push(format!("{path}: xformOpOrder: {entry} is not an xformOp; ignored"));
            continue;
        };
        let Some(convert) = converter(kind) else {
            out.warnings.push(format!("{path}: {name}: unknown op type {kind}; ignored"));
            continue;
        };
        let attr = Attr::new(ctx, prim, path, name);
        let (raw, sampled) = attr.samples(default_time)?;
        if raw.is_empty() {
            out.warnings.push(format!("{path}: {name}: listed in xformOpOrder but has no value; ignored"));
            continue;
        }
        let mut samples = Vec::with_capacity(raw.len());
        for (t, v) in &raw {
            let Some(op) = convert(v) else {
                return Err(attr.invalid(format!("expected {} for {kind}, got {}", expected(kind), values::kind(v))));
            };
            if !op_is_finite(&op) {
                return Err(attr.invalid(format!("value at time {t} is not finite")));
            }
            samples.push((*t, op));
        }
        if sampled {
            out.times.extend(samples.iter().map(|s| s.0));
        }
        out.ops.push(AnimatedOp { samples, inverse });
    }
    Ok(out)
}

type Converter = fn(&Value) -> Option<XformOp>;

fn v3(v: &Value) -> Option<Vec3> {
    values::vec3(v).map(|d| d.as_vec3())
}

fn s(v: &Value) -> Option<f32> {
    values::scalar(v).map(|x| x as f32)
}

fn converter(kind: &str) -> Option<Converter> {
    Some(match kind {
        "translate" => |v| v3(v).map(XformOp::Translate),
        "translateX" => |v| s(v).map(|x| XformOp::Translate(Vec3::new(x, 0.0, 0.0))),
        "translateY" => |v| s(v).map(|y| XformOp::Translate(Vec3::new(0.0, y, 0.0))),
        "translateZ" => |v| s(v).map(|z| XformOp::Translate(Vec3::new(0.0, 0.0, z))),
        "scale" => |v| v3(v).map(XformOp::Scale),
        "scaleX" => |v| s(v).map(|x| XformOp::Scale(Vec3::new(x, 1.0, 1.0))),
        "scaleY" => |v| s(v).map(|y| XformOp::Scale(Vec3::new(1.0, y, 1.0))),
        "scaleZ" => |v| s(v).map(|z| XformOp::Scale(Vec3::new(1.0, 1.0, z))),
        "rotateX" => |v| s(v).map(XformOp::RotateX),
        "rotateY" => |v| s(v).map(XformOp::RotateY),
        "rotateZ" => |v| s(v).map(XformOp::RotateZ),
        "rotateXYZ" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Xyz, a)),
        "rotateXZY" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Xzy, a)),
        "rotateYXZ" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Yxz, a)),
        "rotateYZX" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Yzx, a)),
        "rotateZXY" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Zxy, a)),
        "rotateZYX" => |v| v3(v).map(|a| XformOp::Rotate(RotationOrder::Zyx, a)),
        "orient" => |v| {
            values::quat(v).map(|q| XformOp::Orient(Quat::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32)))
        },
        "transform" => |v| values::matrix(v).map(|m| XformOp::Transform(m.as_mat4())),
        _ => return None,
    })
}

fn expected(kind: &str) -> &'static str {
    match kind {
        "orient" => "a quaternion",
        "transform" => "a matrix4d",
        "rotateX" | "rotateY" | "rotateZ" | "translateX" | "translateY" | "translateZ" | "scaleX" | "scaleY"
        | "scaleZ" => "a number",
        _ => "a 3-vector",
    }
}

fn op_is_finite(op: &XformOp) -> bool {
    match op {
        XformOp::Translate(v) | XformOp::Scale(v) | XformOp::Rotate(_, v) => v.is_finite(),
        XformOp::RotateX(a) | XformOp::RotateY(a) | XformOp::RotateZ(a) => a.is_finite(),
        XformOp::Orient(q) => q.is_finite(),
        XformOp::Transform(m) => m.is_finite(),
        #[allow(unreachable_patterns, reason = "XformOp may grow variants")]
        _ => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DMat4;
    use openusd::schemas::geom::{Imageable, Xformable};
    use openusd::usd::{SchemaBase, SchemaKind, Stage};
    use std::path::{Path, PathBuf};
    use streak_trajectory::AnimatedTransform;

    /// Any prim, viewed as Xformable so openusd composes its ops for comparison.
    struct AnyXformable(Prim);
    impl SchemaBase for AnyXformable {
        const KIND: SchemaKind = SchemaKind::ConcreteTyped;
        fn prim(&self) -> &Prim {
            &self.0
        }
    }
    impl Imageable for AnyXformable {}
    impl Xformable for AnyXformable {}

    fn workspace() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
    }

    fn ctx() -> Ctx {
        Ctx { file: "test".into() }
    }

    /// openusd's local-to-parent matrix at `t`, in glam's column-vector convention.
    fn openusd_local(stage: &Stage, path: &str, t: f64) -> DMat4 {
        let m = AnyXformable(stage.prim(path)).local_to_parent_transform(t).expect("openusd composes the ops");
        DMat4::from_cols_array(&m.0)
    }

    fn ours(stage: &Stage, path: &str) -> LocalOps {
        local_ops(&ctx(), &stage.prim(path), path, 0.0).expect("ops read")
    }

    fn assert_close(a: DMat4, b: DMat4, what: &str) {
        let scale = a.to_cols_array().iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        for (x, y) in a.to_cols_array().iter().zip(b.to_cols_array()) {
            assert!((x - y).abs() < 2e-5 * scale, "{what}:\n ours    {a}\n openusd {b}");
        }
    }

    fn compare(file: &Path, prims: &[&str], times: &[f64]) {
        let stage = Stage::open(file.to_str().expect("utf-8 path")).expect("fixture opens");
        for path in prims {
            let local = ours(&stage, path);
            assert!(local.warnings.is_empty(), "{path}: {:?}", local.warnings);
            let animated = AnimatedTransform::identity().then_local(local.ops);
            for &t in times {
                assert_close(animated.eval(t).as_dmat4(), openusd_local(&stage, path, t), &format!("{path} at {t}"));
            }
        }
    }

    #[test]
    fn every_op_kind_matches_openusd() {
        let features = workspace().join("fixtures/features.usda");
        compare(
            &features,
            &["/World/Ops", "/World/Ops/Child", "/World/Ops/Reset", "/World/CamB", "/World/OldSun", "/World/Bulb"],
            &[0.0, 1.0, 2.5, 5.0, 7.0],
        );
        // Only at the samples: openusd 0.6 parses the usda literal `90` in a float
        // time sample as Int64 and then holds it between samples instead of
        // interpolating; streak interpolates the angle.
        compare(&workspace().join("fixtures/spin_rotate.usda"), &["/World/Blade"], &[0.0, 1.0, 2.0]);
    }

    #[test]
    fn invert_and_reset_are_read() {
        let features = workspace().join("fixtures/features.usda");
        let stage = Stage::open(features.to_str().expect("utf-8 path")).expect("fixture opens");
        let ops = ours(&stage, "/World/Ops");
        assert!(!ops.resets);
        assert_eq!(ops.ops.len(), 7);
        assert!(ops.ops.last().is_some_and(|op| op.inverse), "the pivot's inverse comes last");
        assert_eq!(ops.times, vec![1.0, 5.0, 1.0, 5.0]);
        let reset = ours(&stage, "/World/Ops/Reset");
        assert!(reset.resets);
        assert_eq!(reset.ops.len(), 1);
    }

    #[test]
    fn parent_and_child_compose_like_usd() {
        // USD: world = local_child * local_parent (row vectors); ours: parent then child.
        let features = workspace().join("fixtures/features.usda");
        let stage = Stage::open(features.to_str().expect("utf-8 path")).expect("fixture opens");
        let world = AnimatedTransform::identity()
            .then_local(ours(&stage, "/World/Ops").ops)
            .then_local(ours(&stage, "/World/Ops/Child").ops);
        for t in [1.0, 3.0] {
            let usd = openusd_local(&stage, "/World/Ops", t) * openusd_local(&stage, "/World/Ops/Child", t);
            assert_close(world.eval(t).as_dmat4(), usd, &format!("world at {t}"));
        }
    }

    #[test]
    fn matrix_time_samples_match_openusd_at_the_samples() {
        let assets = workspace().join("../shared/assets/usd-wg/full_assets/SubdivisionSurfaces");
        let file = assets.join("Creases_SpinningPyramids.usda");
        if !file.exists() {
            eprintln!("skipping: {} is absent", file.display());
            return;
        }
        compare(
            &file,
            &["/World/Camera", "/World/Pyramid_NoCreases", "/World/Pyramid_EdgeCreases"],
            &[1.0, 2.0, 17.0, 50.0, 100.0, 192.0],
        );
    }

    #[test]
    fn misplaced_reset_and_wrong_types_are_errors() {
        let stage = Stage::builder().in_memory("anon.usda").expect("in-memory stage");
        let prim = stage.define_prim("/X").expect("prim").set_type_name("Xform").expect("type");
        prim.create_attribute("xformOpOrder", "token[]")
            .expect("attribute")
            .set(Value::token_vec(["xformOp:translate", RESET]))
            .expect("set");
        prim.create_attribute("xformOp:translate", "double3")
            .expect("attribute")
            .set(Value::Vec3d(openusd::gf::Vec3d { x: 1.0, y: 2.0, z: 3.0 }))
            .expect("set");
        let e = local_ops(&ctx(), &prim, "/X", 0.0).expect_err("reset must come first");
        assert!(e.to_string().contains("/X: xformOpOrder: !resetXformStack! must come first"), "{e}");

        prim.create_attribute("xformOpOrder", "token[]")
            .expect("attribute")
            .set(Value::token_vec(["xformOp:rotateX"]))
            .expect("set");
        prim.create_attribute("xformOp:rotateX", "float3")
            .expect("attribute")
            .set(Value::Vec3f(openusd::gf::vec3f(1.0, 2.0, 3.0)))
            .expect("set");
        let e = local_ops(&ctx(), &prim, "/X", 0.0).expect_err("rotateX needs a number");
        assert!(e.to_string().contains("/X: xformOp:rotateX: expected a number"), "{e}");
    }
}
