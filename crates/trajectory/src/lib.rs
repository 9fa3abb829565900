//! Point paths over the shutter: how each vertex of a scene moves while the shutter
//! is open, for a motion-blur rasterizer that instantiates every small triangle at
//! many moments along its curved trajectory (triangle undersampling).
//!
//! # Splines through time samples
//!
//! USD authors motion as positions at a few time codes (often two to five per frame,
//! not always evenly spaced). [`Spline`] interpolates them with a **C1 cubic Hermite
//! spline whose tangent at each sample is the derivative of the parabola through that
//! sample and its two neighbours** (through the first or last three samples at the
//! ends). This rule was chosen because it is:
//!
//! - *interpolating and C1*: the curve passes through every sample, and both
//!   segments meeting at a sample share its tangent, so streaks have no kinks;
//! - *correct for non-uniform spacing*: the parabola uses the actual time gaps, where a
//!   uniform Catmull-Rom tangent would overshoot next to a short interval;
//! - *exact for quadratic motion*: a parabola's own derivative is reproduced, so
//!   constant velocity and constant acceleration (a thrown object, a motion sampled
//!   from a simulation) come out exactly, end segments included: with the
//!   end tangent taken from the end parabola, the first and last segments *are* that
//!   parabola;
//! - *local*: each tangent is a fixed linear combination of three samples, so the value
//!   at a time is a linear combination of at most four neighbouring samples. The
//!   weights ([`Basis`]) depend only on the time, so a renderer computes them once per
//!   time slice and evaluates every vertex as a four-term weighted sum
//!   ([`PointEvaluator`]).
//!
//! Two samples give linear motion, one sample none; outside the sample range the
//! position is held. A global (natural or not-a-knot) cubic spline would be C2 but
//! makes every sample influence every time and needs a solve per prim; the gain in
//! smoothness is invisible in a streak. Uniform circular motion sampled every 45
//! degrees stays within 1.1% of the radius (the end segments, parabolas, are the
//! worst).
//!
//! # Velocities, accelerations, blur scale
//!
//! A single position sample with `velocities` (and `accelerations`) moves as
//! `p + v Δ + ½ a Δ²`, Δ in seconds from the sample ([`PointSamples::with_velocities`]).
//! USD `motion:blurScale` scales the time offset from the frame:
//! [`PointSamples::scaled_about`] for points, [`blur_time`] for transforms.
//!
//! # Transform motion
//!
//! [`AnimatedTransform`] interpolates each xformOp's *value* over time as USD does
//! (lerp translate, scale and rotation angles; slerp `orient` quaternions along the
//! shorter arc) and then composes the ops, so rotations follow exact arcs instead of
//! chords. Baked matrix samples are decomposed (polar decomposition) into translation,
//! rotation and stretch and the rotation slerped, never lerped element-wise; mirrored
//! and zero-scale matrices fall back gracefully instead of producing NaN.
//!
//! # Motion bounds
//!
//! [`PointSamples::bounds`] bounds a point over any time interval: each Hermite
//! segment is restricted to the interval by de Casteljau subdivision (blossoming) and
//! the hull of its four Bézier control points taken, which contains the curve; the
//! velocity/acceleration parabola is bounded exactly. Boxes are padded by the `f32`
//! rounding of evaluation, so every evaluated position lies inside.
//!
//! # Pre-linearized paths
//!
//! In the original paper the author names building the triangles along their
//! trajectories as the remaining bottleneck once shading is undersampled, and
//! proposes "precomputing their trajectories into a small number of linear segments
//! that could be rapidly evaluated". [`Polyline::fit`] does that: it finds few
//! segments whose same-parameter distance to the path (the renderer evaluates the
//! polyline at the slice times) stays within a tolerance, and [`Polyline::eval`] is a
//! short scan and one lerp. [`PointSamples::fit_polyline`] fits a point's path over a
//! shutter interval, parametrized by the shutter fraction, after converting it to its
//! exact cubic pieces.
//!
//! Measured by `benches/benches/trajectory.rs`: with the basis shared by every point
//! of a time slice, [`PointEvaluator::eval`] is already a four-term sum over
//! contiguous rows and runs about 3-4 times faster than a per-point
//! [`Polyline::eval`] (whose knots differ from point to point), while a fit costs a
//! few hundred path evaluations. Pre-linearizing therefore pays for paths that are
//! expensive to evaluate (composed transforms, deformers), not for plain time-sampled
//! points.
//!
//! ```
//! use glam::Vec3;
//! use streak_trajectory::{PointSamples, Polyline};
//!
//! // A point thrown upwards, sampled at uneven time codes: y = 4 t - t².
//! let times = vec![0.0, 0.5, 2.0, 3.0];
//! let positions = times.iter().map(|&t: &f64| vec![Vec3::new(t as f32, (4.0 * t - t * t) as f32, 0.0)]).collect();
//! let motion = PointSamples::new(times, positions)?;
//!
//! // Quadratic motion is reproduced exactly, between samples too.
//! let p = motion.eval(0, 1.25);
//! assert!((p - Vec3::new(1.25, 3.4375, 0.0)).length() < 1e-5);
//!
//! // Conservative bounds over a shutter interval: the apex y = 4 is inside.
//! let b = motion.bounds(0, 1.0, 3.0);
//! assert!(b.contains(Vec3::new(2.0, 4.0, 0.0)) && b.max.y < 4.2);
//!
//! // A few linear segments over the shutter [1, 3], parametrized by shutter fraction.
//! // Same-parameter chord error here is L² for a segment of L (in shutter fraction),
//! // so a tolerance of 0.05 needs ceil(1 / sqrt(0.05)) = 5 segments.
//! let line: Polyline = motion.fit_polyline(0, 1.0, 3.0, 0.05, 16);
//! let dev = line.max_deviation(|u| motion.eval(0, 1.0 + 2.0 * f64::from(u)), 64);
//! assert_eq!(line.segments(), 5);
//! assert!(dev <= 0.05 * 1.01, "{dev}");
//! # Ok::<(), streak_trajectory::TrajectoryError>(())
//! ```
#![forbid(unsafe_code)]

mod aabb;
mod error;
mod points;
mod polyline;
mod spline;
mod xform;

pub use aabb::Aabb;
pub use error::TrajectoryError;
pub use points::{PointEvaluator, PointSamples, blur_time};
pub use polyline::{MAX_FIT_SEGMENTS, Polyline};
pub use spline::{Basis, Spline};
pub use xform::{AnimatedOp, AnimatedTransform, RotationOrder, XformOp, op_inverse_matrix, op_matrix};
