//! Property tests: interpolation identities, bounds, linearization, rotations.

use glam::{Mat4, Quat, Vec3};
use proptest::prelude::*;
use streak_trajectory::{AnimatedOp, AnimatedTransform, PointSamples, Polyline, RotationOrder, Spline, XformOp};

fn vec3(range: f32) -> impl Strategy<Value = Vec3> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vec3::new(x, y, z))
}

/// Strictly increasing times from a start and gaps; uniform spacing half the time.
fn times(max_samples: usize) -> impl Strategy<Value = Vec<f64>> {
    (-10.0f64..10.0, prop::collection::vec(0.05f64..2.0, 0..max_samples), any::<bool>()).prop_map(
        |(start, gaps, uniform)| {
            let mut t = vec![start];
            for (i, g) in gaps.iter().enumerate() {
                let g = if uniform { gaps[0] } else { *g };
                t.push(t[i] + g);
            }
            t
        },
    )
}

/// Random motion samples: `n` sample times and one position per point per sample.
fn motion(max_samples: usize, points: usize) -> impl Strategy<Value = PointSamples> {
    times(max_samples).prop_flat_map(move |t| {
        let n = t.len();
        prop::collection::vec(prop::collection::vec(vec3(10.0), points), n)
            .prop_map(move |p| PointSamples::new(t.clone(), p).expect("generated samples are valid"))
    })
}

fn span(t: &[f64]) -> (f64, f64) {
    (t[0], t[t.len() - 1])
}

proptest! {
    #[test]
    fn spline_interpolates_samples_and_is_c1(m in motion(7, 1)) {
        let t = m.times().to_vec();
        for (k, &tk) in t.iter().enumerate() {
            prop_assert_eq!(m.eval(0, tk), m.sample(k)[0]);
        }
        let spline = Spline::new(t.clone()).expect("valid");
        let scale = (0..t.len()).map(|k| m.sample(k)[0].length()).fold(1.0f32, f32::max);
        for k in 1..t.len().saturating_sub(1) {
            // Left and right derivatives at interior samples agree; measured just
            // either side (the derivative's own slope over 1e-7 is negligible).
            let h = (t[k + 1] - t[k]).min(t[k] - t[k - 1]);
            let d = 1e-7 * h;
            let left = spline.derivative(t[k] - d, |j| m.sample(j)[0]);
            let right = spline.derivative(t[k] + d, |j| m.sample(j)[0]);
            let at = spline.derivative(t[k], |j| m.sample(j)[0]);
            let tol = 1e-3 * scale / h as f32;
            prop_assert!((left - right).length() < tol, "k {k}: {left} vs {right}");
            prop_assert!((left - at).length() < tol, "k {k}: {left} vs {at}");
            // And the value is continuous there.
            let l = spline.eval(t[k] - d, |j| m.sample(j)[0]);
            prop_assert!((l - m.sample(k)[0]).length() < 1e-4 * scale);
        }
    }

    #[test]
    fn spline_reproduces_quadratic_motion(
        t in times(8),
        c0 in vec3(10.0),
        c1 in vec3(10.0),
        c2 in vec3(3.0),
        probes in prop::collection::vec(0.0f64..1.0, 32),
    ) {
        // Degree 2 with >= 3 samples, degree 1 with 2, degree 0 with 1.
        let c2 = if t.len() >= 3 { c2 } else { Vec3::ZERO };
        let c1 = if t.len() >= 2 { c1 } else { Vec3::ZERO };
        let (t0, t1) = span(&t);
        let poly = |x: f64| {
            let x = x - t0;
            c0.as_dvec3() + c1.as_dvec3() * x + c2.as_dvec3() * (x * x)
        };
        let positions: Vec<Vec<Vec3>> = t.iter().map(|&x| vec![poly(x).as_vec3()]).collect();
        let m = PointSamples::new(t.clone(), positions).expect("valid");
        let scale = t.iter().map(|&x| poly(x).length()).fold(1.0, f64::max) as f32;
        for u in probes {
            let x = t0 + (t1 - t0) * u;
            let got = m.eval(0, x);
            let want = poly(x).as_vec3();
            prop_assert!((got - want).length() <= 1e-4 * scale, "t {x}: {got} vs {want}");
            let dgot = m.derivative(0, x);
            let dwant = (c1.as_dvec3() + c2.as_dvec3() * (2.0 * (x - t0))).as_vec3();
            let dscale = scale / (t1 - t0).max(0.05) as f32;
            prop_assert!((dgot - dwant).length() <= 1e-3 * dscale, "t {x}: {dgot} vs {dwant}");
        }
    }

    #[test]
    fn positions_stay_inside_motion_bounds(
        m in motion(6, 2),
        a in -0.3f64..1.3,
        b in -0.3f64..1.3,
        probes in prop::collection::vec(0.0f64..=1.0, 48),
    ) {
        let (t0, t1) = span(m.times());
        let len = (t1 - t0).max(1.0);
        let (a, b) = (t0 + a * len, t0 + b * len);
        for i in 0..m.len() {
            let bounds = m.bounds(i, a, b);
            let check = |x: f64| {
                let p = m.eval(i, x);
                prop_assert!(bounds.contains(p), "t {x} in [{a}, {b}]: {p} outside {bounds:?}");
                Ok(())
            };
            check(a)?;
            check(b)?;
            for &u in &probes {
                check(a + (b - a) * u)?;
            }
            prop_assert!(m.bounds_all(a, b).contains_aabb(&bounds));
        }
    }

    #[test]
    fn velocity_positions_stay_inside_motion_bounds(
        p in vec3(10.0),
        v in vec3(50.0),
        acc in vec3(100.0),
        time in -5.0f64..5.0,
        a in -30.0f64..30.0,
        b in -30.0f64..30.0,
        probes in prop::collection::vec(0.0f64..=1.0, 32),
    ) {
        let m = PointSamples::with_velocities(time, vec![p], vec![v], Some(vec![acc]), 24.0)
            .expect("valid");
        let bounds = m.bounds(0, a, b);
        for u in probes.into_iter().chain([0.0, 1.0]) {
            let x = a + (b - a) * u;
            let q = m.eval(0, x);
            prop_assert!(bounds.contains(q), "t {x}: {q} outside {bounds:?}");
        }
    }

    #[test]
    fn linearized_path_stays_within_tolerance(
        m in motion(6, 1),
        open in 0.0f64..0.5,
        close in 0.5f64..1.0,
        rel_tol in 0.0005f32..0.05,
        probes in prop::collection::vec(0.0f32..=1.0, 200),
    ) {
        let (t0, t1) = span(m.times());
        let (open, close) = (t0 + open * (t1 - t0), t0 + close * (t1 - t0));
        let extent = m.bounds(0, open, close).size().length().max(1e-2);
        let tol = rel_tol * extent;
        let max_segments = 256;
        let line = m.fit_polyline(0, open, close, tol, max_segments);
        prop_assert!(line.segments() >= 1 && line.segments() < max_segments);
        let path = |u: f32| m.eval(0, open + (close - open) * f64::from(u));
        for u in probes {
            let d = path(u).distance(line.eval(u));
            prop_assert!(d <= tol * 1.01, "u {u}: deviation {d} > {tol} ({} segments)", line.segments());
        }
        prop_assert!(line.max_deviation(path, 64) <= tol * 1.01);
    }

    #[test]
    fn rotate_z_values_keep_distance_from_axis(
        angles in prop::collection::vec(-720.0f32..720.0, 2..6),
        p in vec3(5.0),
        probes in prop::collection::vec(0.0f64..=1.0, 32),
    ) {
        let samples = angles.iter().enumerate().map(|(k, &a)| (k as f64, XformOp::RotateZ(a))).collect();
        let x = AnimatedTransform::identity().then_local(vec![AnimatedOp { samples, inverse: false }]);
        let r = p.truncate().length();
        let n = (angles.len() - 1) as f64;
        for u in probes {
            let q = x.transform_point(u * n, p);
            prop_assert!((q.truncate().length() - r).abs() <= 1e-4 * p.length().max(1.0));
            prop_assert!((q.z - p.z).abs() <= 1e-4 * p.length().max(1.0));
        }
    }

    #[test]
    fn rotate_xyz_values_keep_distance_from_axis(
        order in 0usize..6,
        fixed in vec3(180.0),
        angles in prop::collection::vec(-400.0f32..400.0, 2..6),
        p in vec3(5.0),
        probes in prop::collection::vec(0.0f64..=1.0, 32),
    ) {
        // Vary the angle applied last; its axis is then fixed in world space.
        let (order, axis) = [
            (RotationOrder::Xyz, 2),
            (RotationOrder::Xzy, 1),
            (RotationOrder::Yxz, 2),
            (RotationOrder::Yzx, 0),
            (RotationOrder::Zxy, 1),
            (RotationOrder::Zyx, 0),
        ][order];
        let samples = angles
            .iter()
            .enumerate()
            .map(|(k, &a)| {
                let mut e = fixed;
                e[axis] = a;
                (k as f64, XformOp::Rotate(order, e))
            })
            .collect();
        let x = AnimatedTransform::identity().then_local(vec![AnimatedOp { samples, inverse: false }]);
        let dir = Vec3::AXES[axis];
        let dist = |q: Vec3| (q - dir * q.dot(dir)).length();
        let r = dist(x.transform_point(0.0, p));
        let n = (angles.len() - 1) as f64;
        for u in probes {
            let q = x.transform_point(u * n, p);
            prop_assert!((dist(q) - r).abs() <= 1e-4 * p.length().max(1.0), "{} vs {r}", dist(q));
            prop_assert!((q.length() - p.length()).abs() <= 1e-4 * p.length().max(1.0));
        }
    }

    #[test]
    fn orient_samples_keep_distance_from_axis(
        axis in vec3(1.0).prop_filter("non-zero axis", |a| a.length() > 0.1),
        angles in prop::collection::vec(-400.0f32..400.0, 2..6),
        signs in prop::collection::vec(any::<bool>(), 6),
        p in vec3(5.0),
        probes in prop::collection::vec(0.0f64..=1.0, 32),
    ) {
        let axis = axis.normalize();
        let samples = angles
            .iter()
            .enumerate()
            .map(|(k, &a)| {
                let q = Quat::from_axis_angle(axis, a.to_radians());
                (k as f64, XformOp::Orient(if signs[k] { -q } else { q }))
            })
            .collect();
        let x = AnimatedTransform::identity().then_local(vec![AnimatedOp { samples, inverse: false }]);
        let dist = |q: Vec3| (q - axis * q.dot(axis)).length();
        let n = (angles.len() - 1) as f64;
        for u in probes {
            let q = x.transform_point(u * n, p);
            prop_assert!((dist(q) - dist(p)).abs() <= 1e-4 * p.length().max(1.0));
            prop_assert!((q.dot(axis) - p.dot(axis)).abs() <= 1e-4 * p.length().max(1.0));
        }
    }

    #[test]
    fn matrix_sample_spin_is_slerped_not_chorded(
        axis in vec3(1.0).prop_filter("non-zero axis", |a| a.length() > 0.1),
        start in -180.0f32..180.0,
        steps in prop::collection::vec(-170.0f32..170.0, 1..5),
        scale in (0.2f32..3.0, 0.2f32..3.0, 0.2f32..3.0, any::<bool>()),
        center in vec3(10.0),
        p in vec3(3.0),
        probes in prop::collection::vec(0.0f64..=1.0, 32),
    ) {
        // Spin about an axis through `center` of a (possibly mirrored, non-uniformly
        // scaled) object; consecutive samples less than 180 degrees apart.
        let axis = axis.normalize();
        let s = Vec3::new(if scale.3 { -scale.0 } else { scale.0 }, scale.1, scale.2);
        let mut angle = start;
        let mut samples = Vec::new();
        for k in 0..=steps.len() {
            if k > 0 {
                angle += steps[k - 1];
            }
            let m = Mat4::from_translation(center)
                * Mat4::from_axis_angle(axis, angle.to_radians())
                * Mat4::from_scale(s);
            samples.push((k as f64, XformOp::Transform(m)));
        }
        let x = AnimatedTransform::identity().then_local(vec![AnimatedOp { samples, inverse: false }]);
        let dist = |q: Vec3| {
            let q = q - center;
            (q - axis * q.dot(axis)).length()
        };
        let local = s * p;
        let r = dist(center + local);
        let h = local.dot(axis);
        let tol = 1e-4 * (local.length() + center.length()).max(1.0);
        for u in probes {
            let q = x.transform_point(u * steps.len() as f64, p);
            prop_assert!((dist(q) - r).abs() <= tol, "radius {} vs {r}", dist(q));
            prop_assert!(((q - center).dot(axis) - h).abs() <= tol);
        }
    }
}

#[test]
fn polyline_fit_many_matches_individual_tolerance() {
    let m = PointSamples::new(
        vec![0.0, 1.0, 2.5, 3.0],
        vec![
            vec![Vec3::ZERO, Vec3::ONE],
            vec![Vec3::X * 3.0, Vec3::Y],
            vec![Vec3::Y * 2.0, Vec3::Z * 4.0],
            vec![Vec3::NEG_X, Vec3::ONE],
        ],
    )
    .expect("valid");
    let lines = Polyline::fit_many(|i, u| m.eval(i, 3.0 * f64::from(u)), m.len(), 0.0, 1.0, 0.01, 128);
    for (i, l) in lines.iter().enumerate() {
        assert_eq!(l.knots.len(), lines[0].knots.len());
        assert!(l.max_deviation(|u| m.eval(i, 3.0 * f64::from(u)), 128) <= 0.0101);
    }
}
