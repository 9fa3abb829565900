//! Lights (UsdLux) and how a shading point samples them.
//!
//! Conventions, from the UsdLux schema documentation
//! (<https://openusd.org/release/api/usd_lux_page_front.html>):
//! - Emitted radiance is `color * intensity * 2^exposure`; with `inputs:normalize` an
//!   area light's radiance is divided by its world-space emitting area, so that its
//!   power stays the same as its size changes.
//! - Sphere lights emit from their whole surface; rect and disk lights from one face,
//!   towards their local -Z; cylinder lights from their side (not the caps), their axis
//!   along local X; dome lights from infinitely far away in every direction.
//! - `DistantLight` `inputs:angle` is the angular *diameter* in degrees (fallback
//!   0.53, the sun's). Where the schema leaves a distant light's units open, streak does
//!   what usdview's Storm does: `intensity` is the irradiance on a surface facing the
//!   light, whatever the angle; the angle only spreads the directions it arrives from
//!   (soft shadows).
//! - A `RectLight`'s `texture:file` multiplies its radiance over its face. The
//!   schema: "In the default position, a texture file's min coordinates should be
//!   at (+X, +Y) and max coordinates at (-X, -Y)" (UsdLuxRectLight). streak reads
//!   the min coordinates as the image's first pixel (top left) and the max as its
//!   last (bottom right), so that the image appears upright and unmirrored to
//!   someone the light faces (looking along +Z, +X is on their left) ([`RectMap`]).
//!   The schema says nothing of filtering: texels are looked up nearest. Samples stay
//!   uniform over the area, each weighted by its texel, so the irradiance is the
//!   texture's mean times the untextured light's for a far receiver.
//! - `enableColorTemperature` multiplies `color` by the colour of a black body at
//!   `colorTemperature` kelvin, in linear Rec.709 with a luminance of 1
//!   ([`blackbody`]).
//!
//! A light is *sampled*: [`Light::sample`] turns a point in `[0, 1)^2` into a
//! direction, a distance for the shadow ray and an irradiance estimate (radiance over
//! the sample's probability density, cosine at the light included), so that the mean
//! over stratified samples is the light's irradiance, occlusion included. Lights
//! without extent (a distant light of angle 0, a point) need one sample.

use crate::texture::{Environment, RectMap};
use glam::Vec3;
use std::f32::consts::{PI, TAU};
use std::sync::Arc;

/// A light source, in world space.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// Light arriving from infinitely far away, travelling along `direction`, from a
    /// cone of `half_angle` radians (0: parallel rays). `radiance` is the irradiance
    /// on a surface facing it.
    Distant { direction: Vec3, radiance: Vec3, half_angle: f32, shadows: bool },
    /// A spherical light of `radius` at `position`. `radiance` is
    /// `color * intensity * 2^exposure`; with `normalize` the emitted radiance is that
    /// over the surface area `4 pi radius^2` (and stays finite as the radius goes to
    /// 0). `point`: emitted from the centre (UsdLux `treatAsPoint`).
    Sphere { position: Vec3, radius: f32, radiance: Vec3, normalize: bool, point: bool, shadows: bool },
    /// A one-sided parallelogram `center + x u + y v`, `x, y` in `[-1, 1]`, emitting
    /// towards `-(u x v)` (the light's -Z): UsdLux `RectLight` (`u`, `v`: half the
    /// width and height along the light's X and Y, in world space). With a `map`
    /// (`texture:file`) the radiance at `(x, y)` is `radiance` times the map there
    /// ([`RectMap::eval`]: the image upright as seen from the lit side).
    Rect { center: Vec3, u: Vec3, v: Vec3, radiance: Vec3, map: Option<Arc<RectMap>>, normalize: bool, shadows: bool },
    /// A one-sided ellipse `center + x u + y v`, `x^2 + y^2 <= 1`, emitting towards
    /// `-(u x v)`: UsdLux `DiskLight` (`u`, `v`: the radius along the light's X and Y).
    Disk { center: Vec3, u: Vec3, v: Vec3, radiance: Vec3, normalize: bool, shadows: bool },
    /// The side of a cylinder `center + x axis + cos(phi) u + sin(phi) v`, `x` in
    /// `[-1, 1]`, emitting outwards: UsdLux `CylinderLight` (`axis`: half the length
    /// along the light's X; `u`, `v`: the radius along its Y and Z).
    Cylinder { center: Vec3, axis: Vec3, u: Vec3, v: Vec3, radiance: Vec3, normalize: bool, shadows: bool },
    /// Radiance from every direction, infinitely far away: UsdLux `DomeLight`,
    /// `radiance` times the lat-long `map` seen in the dome's own space (`rotation`
    /// takes it to world space), or constant without a map.
    Dome { radiance: Vec3, map: Option<Arc<Environment>>, rotation: glam::Mat3, shadows: bool },
}

/// Light arriving at a point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Incident {
    /// Unit direction from the point towards the light.
    pub direction: Vec3,
    /// Irradiance on a surface facing the light (for a sample: the estimate of it
    /// that this direction makes).
    pub irradiance: Vec3,
    /// Distance to the light's surface (infinite for distant and dome lights).
    pub distance: f32,
    pub shadows: bool,
}

impl Light {
    /// A `DistantLight` of angle 0: `direction` is where the light travels (USD: the
    /// light's -Z).
    #[must_use]
    pub fn distant(direction: Vec3, color: Vec3, intensity: f32, exposure: f32) -> Self {
        Self::Distant {
            direction: direction.normalize_or(Vec3::NEG_Z),
            radiance: color * intensity * exposure.exp2(),
            half_angle: 0.0,
            shadows: true,
        }
    }

    /// A `SphereLight`, unnormalized, as an area light (a negative or NaN radius is 0).
    #[must_use]
    pub fn sphere(position: Vec3, radius: f32, color: Vec3, intensity: f32, exposure: f32) -> Self {
        Self::Sphere {
            position,
            radius: radius.max(0.0),
            radiance: color * intensity * exposure.exp2(),
            normalize: false,
            point: false,
            shadows: true,
        }
    }

    /// A constant `DomeLight` of radiance `color * intensity * 2^exposure`.
    #[must_use]
    pub fn dome(color: Vec3, intensity: f32, exposure: f32) -> Self {
        Self::Dome {
            radiance: color * intensity * exposure.exp2(),
            map: None,
            rotation: glam::Mat3::IDENTITY,
            shadows: true,
        }
    }

    /// The same dome light with a lat-long `map` (other lights are unchanged).
    #[must_use]
    pub fn with_map(mut self, environment: Arc<Environment>) -> Self {
        if let Self::Dome { map, .. } = &mut self {
            *map = Some(environment);
        }
        self
    }

    /// The same rect light with the image `map` on its face (UsdLux `texture:file`;
    /// other lights are unchanged).
    #[must_use]
    pub fn with_rect_map(mut self, image: Arc<RectMap>) -> Self {
        if let Self::Rect { map, .. } = &mut self {
            *map = Some(image);
        }
        self
    }

    /// The same distant light, its directions spread over a cone of angular diameter
    /// `degrees` (UsdLux `inputs:angle`, clamped to [0, 180)); other lights are
    /// unchanged.
    #[must_use]
    pub fn with_angle(mut self, degrees: f32) -> Self {
        if let Self::Distant { half_angle, .. } = &mut self {
            let d = if degrees.is_finite() { degrees.clamp(0.0, 179.0) } else { 0.0 };
            *half_angle = d.to_radians() * 0.5;
        }
        self
    }

    /// The same light with its radiance divided by its surface area or not (USD
    /// `inputs:normalize`; distant and dome lights are unchanged).
    #[must_use]
    pub fn normalized(mut self, enable: bool) -> Self {
        match &mut self {
            Self::Sphere { normalize, .. }
            | Self::Rect { normalize, .. }
            | Self::Disk { normalize, .. }
            | Self::Cylinder { normalize, .. } => *normalize = enable,
            Self::Distant { .. } | Self::Dome { .. } => {}
        }
        self
    }

    /// The same sphere light approximated by a point at its centre or not (USD
    /// `treatAsPoint`); other lights are unchanged.
    #[must_use]
    pub fn treated_as_point(mut self, enable: bool) -> Self {
        if let Self::Sphere { point, .. } = &mut self {
            *point = enable;
        }
        self
    }

    fn shadows_mut(&mut self) -> &mut bool {
        match self {
            Self::Distant { shadows, .. }
            | Self::Sphere { shadows, .. }
            | Self::Rect { shadows, .. }
            | Self::Disk { shadows, .. }
            | Self::Cylinder { shadows, .. }
            | Self::Dome { shadows, .. } => shadows,
        }
    }

    /// Whether the light casts shadows (USD `inputs:shadow:enable`).
    #[must_use]
    pub fn casts_shadows(&self) -> bool {
        *self.clone().shadows_mut()
    }

    /// The same light, casting shadows or not (USD `inputs:shadow:enable`).
    #[must_use]
    pub fn with_shadows(mut self, enable: bool) -> Self {
        *self.shadows_mut() = enable;
        self
    }

    /// Whether one sample is exact: parallel rays or a point.
    #[must_use]
    pub fn is_delta(&self) -> bool {
        match *self {
            Self::Distant { half_angle, .. } => half_angle <= 0.0,
            Self::Sphere { radius, point, .. } => point || radius <= 0.0,
            Self::Rect { .. } | Self::Disk { .. } | Self::Cylinder { .. } | Self::Dome { .. } => false,
        }
    }

    /// The world-space emitting area of a light with a surface (0 for distant and
    /// dome lights).
    #[must_use]
    pub fn area(&self) -> f32 {
        match *self {
            Self::Distant { .. } | Self::Dome { .. } => 0.0,
            Self::Sphere { radius, .. } => 4.0 * PI * radius * radius,
            Self::Rect { u, v, .. } => 4.0 * u.cross(v).length(),
            Self::Disk { u, v, .. } => PI * u.cross(v).length(),
            // The side of an elliptic cylinder: Ramanujan's perimeter times the length.
            Self::Cylinder { axis, u, v, .. } => {
                let (a, b) = (u.length(), v.length());
                let perimeter = PI * (3.0 * (a + b) - ((3.0 * a + b) * (a + 3.0 * b)).max(0.0).sqrt());
                perimeter * 2.0 * axis.length()
            }
        }
    }

    /// Emitted radiance of a light with a surface, normalized by its area when asked.
    fn surface_radiance(&self, radiance: Vec3, normalize: bool) -> Vec3 {
        if !normalize {
            return radiance;
        }
        let area = self.area();
        if area > 0.0 { radiance / area } else { Vec3::ZERO }
    }

    /// The light moved by the affine `m` (positions and axes transformed; a sphere's
    /// radius scaled by the mean of the axes' scales; directions renormalized).
    #[must_use]
    pub fn transformed(&self, m: glam::Mat4) -> Self {
        let p = |v: Vec3| m.transform_point3(v);
        let a = |v: Vec3| m.transform_vector3(v);
        match self.clone() {
            Self::Distant { direction, radiance, half_angle, shadows } => {
                Self::Distant { direction: a(direction).normalize_or(direction), radiance, half_angle, shadows }
            }
            Self::Sphere { position, radius, radiance, normalize, point, shadows } => {
                let scale = (a(Vec3::X).length() + a(Vec3::Y).length() + a(Vec3::Z).length()) / 3.0;
                Self::Sphere { position: p(position), radius: radius * scale, radiance, normalize, point, shadows }
            }
            Self::Rect { center, u, v, radiance, map, normalize, shadows } => {
                Self::Rect { center: p(center), u: a(u), v: a(v), radiance, map, normalize, shadows }
            }
            Self::Disk { center, u, v, radiance, normalize, shadows } => {
                Self::Disk { center: p(center), u: a(u), v: a(v), radiance, normalize, shadows }
            }
            Self::Cylinder { center, axis, u, v, radiance, normalize, shadows } => {
                Self::Cylinder { center: p(center), axis: a(axis), u: a(u), v: a(v), radiance, normalize, shadows }
            }
            Self::Dome { radiance, map, rotation, shadows } => {
                Self::Dome { radiance, map, rotation: rotation_of(m) * rotation, shadows }
            }
        }
    }

    /// The light `f` of the way from `self` to `other` (the same light at two
    /// moments: positions, axes and sizes interpolated, directions renormalized); a
    /// light of another kind is not interpolated (`self` when `f < 0.5`, else `other`).
    #[must_use]
    pub fn lerp(&self, other: &Self, f: f32) -> Self {
        let l = |a: Vec3, b: Vec3| a.lerp(b, f);
        let s = |a: f32, b: f32| a + (b - a) * f;
        match (self.clone(), other.clone()) {
            (Self::Distant { direction: d0, .. }, Self::Distant { direction: d1, radiance, half_angle, shadows }) => {
                Self::Distant { direction: l(d0, d1).normalize_or(d1), radiance, half_angle, shadows }
            }
            (
                Self::Sphere { position: p0, radius: r0, .. },
                Self::Sphere { position, radius, radiance, normalize, point, shadows },
            ) => Self::Sphere { position: l(p0, position), radius: s(r0, radius), radiance, normalize, point, shadows },
            (
                Self::Rect { center: c0, u: u0, v: v0, .. },
                Self::Rect { center, u, v, radiance, map, normalize, shadows },
            ) => Self::Rect { center: l(c0, center), u: l(u0, u), v: l(v0, v), radiance, map, normalize, shadows },
            (
                Self::Disk { center: c0, u: u0, v: v0, .. },
                Self::Disk { center, u, v, radiance, normalize, shadows },
            ) => Self::Disk { center: l(c0, center), u: l(u0, u), v: l(v0, v), radiance, normalize, shadows },
            (
                Self::Cylinder { center: c0, axis: a0, u: u0, v: v0, .. },
                Self::Cylinder { center, axis, u, v, radiance, normalize, shadows },
            ) => Self::Cylinder {
                center: l(c0, center),
                axis: l(a0, axis),
                u: l(u0, u),
                v: l(v0, v),
                radiance,
                normalize,
                shadows,
            },
            _ if f < 0.5 => self.clone(),
            _ => other.clone(),
        }
    }

    /// The light as arriving from one direction with its whole irradiance (its centre,
    /// for lights with extent), or `None` when `p` is inside it or behind an emitting
    /// face. Exact for distant lights and points, and for a sphere seen by a surface
    /// facing it; [`Light::sample`] is the unbiased estimate for the others.
    #[must_use]
    pub fn incident(&self, p: Vec3) -> Option<Incident> {
        match *self {
            Self::Distant { direction, radiance, shadows, .. } => {
                Some(Incident { direction: -direction, irradiance: radiance, distance: f32::INFINITY, shadows })
            }
            Self::Sphere { position, radius, radiance, normalize, point, shadows } => {
                let d = position - p;
                let dist2 = d.length_squared();
                let inside = if point { dist2 == 0.0 } else { dist2 <= radius * radius };
                if inside || !dist2.is_finite() {
                    return None;
                }
                // Intensity (irradiance times distance squared): radiance times the
                // projected area pi r^2, or over the area 4 pi r^2 when normalized.
                let intensity = if normalize { radiance * 0.25 } else { radiance * (PI * radius * radius) };
                let dist = dist2.sqrt();
                Some(Incident {
                    direction: d / dist,
                    irradiance: intensity / dist2,
                    distance: if point { dist } else { dist - radius },
                    shadows,
                })
            }
            Self::Rect { center, u, v, radiance, map: Some(ref map), normalize, shadows } => {
                // The whole face from its centre: the map by its mean.
                let n = -u.cross(v).normalize_or_zero();
                let radiance = self.surface_radiance(radiance * map.mean(), normalize);
                toward_surface(p, center, n, self.area(), radiance, shadows)
            }
            Self::Rect { center, u, v, radiance, map: None, normalize, shadows }
            | Self::Disk { center, u, v, radiance, normalize, shadows } => {
                let n = -u.cross(v).normalize_or_zero();
                let radiance = self.surface_radiance(radiance, normalize);
                toward_surface(p, center, n, self.area(), radiance, shadows)
            }
            Self::Cylinder { center, radiance, normalize, shadows, .. } => {
                // From the axis' nearest point, as a line of the cylinder's power.
                let radiance = self.surface_radiance(radiance, normalize);
                let d = center - p;
                let dist2 = d.length_squared();
                if !(dist2 > 0.0 && dist2.is_finite()) {
                    return None;
                }
                let dist = dist2.sqrt();
                let intensity = radiance * (self.area() / PI);
                Some(Incident { direction: d / dist, irradiance: intensity / dist2, distance: dist, shadows })
            }
            Self::Dome { radiance, ref map, rotation, shadows } => {
                // A facing surface under a uniform dome receives pi L from its
                // hemisphere; straight up stands in for it (a map by its mean).
                let mean = map.as_ref().map_or(Vec3::ONE, |m| m.mean());
                Some(Incident {
                    direction: rotation * Vec3::Y,
                    irradiance: radiance * mean * PI,
                    distance: f32::INFINITY,
                    shadows,
                })
            }
        }
    }

    /// One sample of the light seen from `p` (with unit surface normal `normal`, when
    /// the point has one: dome lights sample its hemisphere by cosine, and hair, with
    /// `None`, the whole sphere), from `u` in `[0, 1)^2`. `None` when the sample
    /// carries no light (behind an emitting face, inside the light).
    #[must_use]
    pub fn sample(&self, p: Vec3, normal: Option<Vec3>, u: [f32; 2]) -> Option<Incident> {
        if self.is_delta() {
            return self.incident(p);
        }
        match *self {
            Self::Distant { direction, radiance, half_angle, shadows } => {
                // Uniform in the cone: the irradiance is spread over its directions.
                let w = cone(-direction, half_angle.cos(), u);
                Some(Incident { direction: w, irradiance: radiance, distance: f32::INFINITY, shadows })
            }
            Self::Sphere { position, radius, radiance, normalize, shadows, .. } => {
                let d = position - p;
                let dist2 = d.length_squared();
                if !(dist2 > radius * radius && dist2.is_finite()) {
                    return None;
                }
                let radiance = self.surface_radiance(radiance, normalize);
                // Uniform in the cone the sphere subtends: radiance times its solid angle.
                let dist = dist2.sqrt();
                let cos_max = (1.0 - radius * radius / dist2).max(0.0).sqrt();
                let w = cone(d / dist, cos_max, u);
                // Distance to the near surface along w.
                let b = w.dot(d);
                let t = b - (b * b - dist2 + radius * radius).max(0.0).sqrt();
                Some(Incident { direction: w, irradiance: radiance * (TAU * (1.0 - cos_max)), distance: t, shadows })
            }
            Self::Rect { center, u: a, v: b, radiance, ref map, normalize, shadows } => {
                // Uniform over the face, the map's texel at the point scaling its
                // radiance (so the mean over samples stays the face's integral).
                let (x, y) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
                let q = center + a * x + b * y;
                let n = -a.cross(b).normalize_or_zero();
                let radiance = map.as_ref().map_or(radiance, |m| radiance * m.eval(x, y));
                area_sample(p, q, n, self.area(), self.surface_radiance(radiance, normalize), shadows)
            }
            Self::Disk { center, u: a, v: b, radiance, normalize, shadows } => {
                let (x, y) = concentric(u);
                let q = center + a * x + b * y;
                let n = -a.cross(b).normalize_or_zero();
                area_sample(p, q, n, self.area(), self.surface_radiance(radiance, normalize), shadows)
            }
            Self::Cylinder { center, axis, u: a, v: b, radiance, normalize, shadows } => {
                let (s, c) = (TAU * u[1]).sin_cos();
                let q = center + axis * (2.0 * u[0] - 1.0) + a * c + b * s;
                // The outward normal of the (possibly elliptic) section.
                let n = (a * (c / a.length_squared().max(1e-30)) + b * (s / b.length_squared().max(1e-30)))
                    .normalize_or_zero();
                area_sample(p, q, n, self.area(), self.surface_radiance(radiance, normalize), shadows)
            }
            Self::Dome { radiance, map: Some(ref map), rotation, shadows } => {
                // The map's own importance: radiance over the density of the direction.
                let (d, texel, pdf) = map.sample(u);
                (pdf > 0.0).then(|| Incident {
                    direction: (rotation * d).normalize_or(d),
                    irradiance: radiance * texel / pdf,
                    distance: f32::INFINITY,
                    shadows,
                })
            }
            Self::Dome { radiance, map: None, shadows, .. } => match normal {
                Some(n) => {
                    // Cosine-weighted: pdf cos / pi, so the estimate is pi L / cos.
                    let w = cosine_hemisphere(n, u);
                    let cos = w.dot(n);
                    (cos > 1e-6).then(|| Incident {
                        direction: w,
                        irradiance: radiance * (PI / cos),
                        distance: f32::INFINITY,
                        shadows,
                    })
                }
                None => {
                    let w = cone(Vec3::Y, -1.0, u);
                    Some(Incident { direction: w, irradiance: radiance * (4.0 * PI), distance: f32::INFINITY, shadows })
                }
            },
        }
    }
}

/// The rotation part of an affine `m` (its axes normalized; a mirror kept).
fn rotation_of(m: glam::Mat4) -> glam::Mat3 {
    let r = glam::Mat3::from_mat4(m);
    let (x, y) = (r.x_axis.normalize_or(Vec3::X), r.y_axis.normalize_or(Vec3::Y));
    let z = r.z_axis.normalize_or(Vec3::Z);
    glam::Mat3::from_cols(x, y, z)
}

/// A point `q` with normal `n` of an emitter of `area` sampled uniformly, seen from
/// `p`: radiance over the solid-angle density `d^2 / (area cos)`.
fn area_sample(p: Vec3, q: Vec3, n: Vec3, area: f32, radiance: Vec3, shadows: bool) -> Option<Incident> {
    let d = q - p;
    let dist2 = d.length_squared();
    if !(dist2 > 0.0 && dist2.is_finite()) {
        return None;
    }
    let dist = dist2.sqrt();
    let w = d / dist;
    let cos_light = -w.dot(n);
    (cos_light > 0.0).then(|| Incident {
        direction: w,
        irradiance: radiance * (area * cos_light / dist2),
        distance: dist,
        shadows,
    })
}

/// The whole of a one-sided emitter of `area` with normal `n` as a point at `c`.
fn toward_surface(p: Vec3, c: Vec3, n: Vec3, area: f32, radiance: Vec3, shadows: bool) -> Option<Incident> {
    area_sample(p, c, n, area, radiance, shadows)
}

/// An orthonormal basis whose third axis is unit `n` (Duff et al. 2017).
fn basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A direction uniform in the cone around unit `axis` whose half-angle has cosine
/// `cos_max` (-1: the whole sphere).
fn cone(axis: Vec3, cos_max: f32, u: [f32; 2]) -> Vec3 {
    let cos = 1.0 - u[0] * (1.0 - cos_max);
    let sin = (1.0 - cos * cos).max(0.0).sqrt();
    let (s, c) = (TAU * u[1]).sin_cos();
    let (x, y) = basis(axis);
    (x * (c * sin) + y * (s * sin) + axis * cos).normalize_or(axis)
}

/// A direction about unit `n` with density `cos / pi`.
fn cosine_hemisphere(n: Vec3, u: [f32; 2]) -> Vec3 {
    let (x, y) = concentric(u);
    let z = (1.0 - x * x - y * y).max(0.0).sqrt();
    let (bx, by) = basis(n);
    (bx * x + by * y + n * z).normalize_or(n)
}

/// Shirley and Chiu's concentric map of the square onto the unit disk: uniform, and
/// strata stay compact.
fn concentric(u: [f32; 2]) -> (f32, f32) {
    let (a, b) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    if a == 0.0 && b == 0.0 {
        return (0.0, 0.0);
    }
    let (r, phi) = if a.abs() > b.abs() { (a, (PI / 4.0) * (b / a)) } else { (b, PI / 2.0 - (PI / 4.0) * (a / b)) };
    let (s, c) = phi.sin_cos();
    (r * c, r * s)
}

/// The linear Rec.709 colour of a black body at `kelvin`, scaled to a luminance of 1:
/// Planck's law integrated against the CIE 1931 2-degree observer (the multi-lobe
/// Gaussian fit of Wyman, Sloan and Shirley 2013), 380-780 nm in 1 nm steps.
#[must_use]
pub fn blackbody(kelvin: f32) -> Vec3 {
    let t = f64::from(if kelvin.is_finite() { kelvin.clamp(500.0, 50_000.0) } else { 6500.0 });
    let g = |x: f64, mu: f64, s1: f64, s2: f64| {
        let s = if x < mu { s1 } else { s2 };
        (-0.5 * ((x - mu) / s).powi(2)).exp()
    };
    let (mut x, mut y, mut z) = (0.0f64, 0.0f64, 0.0f64);
    for nm in 380..=780 {
        let l = f64::from(nm);
        let xb = 1.056 * g(l, 599.8, 37.9, 31.0) + 0.362 * g(l, 442.0, 16.0, 26.7) - 0.065 * g(l, 501.1, 20.4, 26.2);
        let yb = 0.821 * g(l, 568.8, 46.9, 40.5) + 0.286 * g(l, 530.9, 16.3, 31.1);
        let zb = 1.217 * g(l, 437.0, 11.8, 36.0) + 0.681 * g(l, 459.0, 26.0, 13.8);
        // Planck's spectral radiance up to a constant factor.
        let m = l * 1e-9;
        let planck = 1.0 / (m.powi(5) * ((1.438_776_9e-2 / (m * t)).exp() - 1.0));
        x += xb * planck;
        y += yb * planck;
        z += zb * planck;
    }
    if y <= 0.0 {
        return Vec3::ONE;
    }
    let (x, z) = (x / y, z / y);
    // CIE XYZ to linear Rec.709 (D65 white).
    let r = 3.240_454_2 * x - 1.537_138_5 - 0.498_531_4 * z;
    let gg = -0.969_266_0 * x + 1.876_010_8 + 0.041_556_0 * z;
    let b = 0.055_643_4 * x - 0.204_025_9 + 1.057_225_2 * z;
    Vec3::new(r as f32, gg as f32, b as f32).max(Vec3::ZERO)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Stratified points of `[0, 1)^2`: an `n` x `n` grid of cell centres.
    fn grid(n: u32) -> impl Iterator<Item = [f32; 2]> {
        (0..n * n).map(move |i| [((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32])
    }

    /// Irradiance on a surface at the origin with normal `n`, from sampling.
    fn sampled_irradiance(light: &Light, n: Vec3) -> f32 {
        let count = 256;
        let sum: f32 = grid(count)
            .filter_map(|u| light.sample(Vec3::ZERO, Some(n), u))
            .map(|i| i.irradiance.x * i.direction.dot(n).max(0.0))
            .sum();
        sum / (count * count) as f32
    }

    /// Irradiance on a surface at `p` with normal `n`, from sampling.
    fn sampled_irradiance_at(light: &Light, p: Vec3, n: Vec3) -> f32 {
        let count = 256;
        let sum: f32 = grid(count)
            .filter_map(|u| light.sample(p, Some(n), u))
            .map(|i| i.irradiance.x * i.direction.dot(n).max(0.0))
            .sum();
        sum / (count * count) as f32
    }

    #[test]
    fn sampling_a_sphere_gives_its_exact_irradiance() {
        // A surface facing a sphere of radius r at distance d receives pi L r^2 / d^2.
        let light = Light::sphere(Vec3::new(0.0, 0.0, 2.0), 0.8, Vec3::ONE, 3.0, 0.0);
        let exact = light.incident(Vec3::ZERO).expect("outside").irradiance.x;
        let sampled = sampled_irradiance(&light, Vec3::Z);
        assert!((sampled / exact - 1.0).abs() < 2e-3, "{sampled} vs {exact}");
        assert!((exact - PI * 3.0 * 0.64 / 4.0).abs() < 1e-5);
    }

    #[test]
    fn a_small_rect_or_disk_far_away_is_its_area_times_its_radiance_over_distance_squared() {
        // A 0.2 x 0.1 rect (a disk of radius 0.1) 10 units above, facing down.
        let c = Vec3::new(0.0, 0.0, 10.0);
        let rect = Light::Rect {
            center: c,
            u: Vec3::X * 0.1,
            v: Vec3::Y * 0.05,
            radiance: Vec3::splat(5.0),
            map: None,
            normalize: false,
            shadows: true,
        };
        let disk = Light::Disk {
            center: c,
            u: Vec3::X * 0.1,
            v: Vec3::Y * 0.1,
            radiance: Vec3::splat(5.0),
            normalize: false,
            shadows: true,
        };
        for (light, area) in [(rect.clone(), 0.02), (disk.clone(), PI * 0.01)] {
            assert!((light.area() - area).abs() < 1e-6);
            let e = sampled_irradiance(&light, Vec3::Z);
            assert!((e / (5.0 * area / 100.0) - 1.0).abs() < 1e-3, "{light:?}: {e}");
            // One-sided: from behind, nothing.
            assert!(light.sample(Vec3::new(0.0, 0.0, 20.0), None, [0.3, 0.6]).is_none());
            // Normalized, the power does not depend on the size.
            let big = match light.clone() {
                Light::Rect { center, u, v, radiance, map, normalize, shadows } => {
                    Light::Rect { center, u: u * 2.0, v: v * 2.0, radiance, map, normalize, shadows }
                }
                Light::Disk { center, u, v, radiance, normalize, shadows } => {
                    Light::Disk { center, u: u * 2.0, v: v * 2.0, radiance, normalize, shadows }
                }
                other => other,
            };
            let (small, big) = (light.normalized(true), big.normalized(true));
            let (es, eb) = (sampled_irradiance(&small, Vec3::Z), sampled_irradiance(&big, Vec3::Z));
            assert!((es / eb - 1.0).abs() < 5e-3, "{es} vs {eb}");
        }
    }

    #[test]
    fn a_textured_rect_light_is_its_texture_mean_far_away_and_its_bright_half_lights_its_side() {
        // The image's left column white, right column black: on the face, +X white.
        let image = crate::texture::Image::new(2, 1, vec![Vec3::ONE, Vec3::ZERO]).expect("an image");
        let map = Arc::new(RectMap::new(image));
        assert_eq!(map.eval(0.5, 0.0), Vec3::ONE);
        assert_eq!(map.eval(-0.5, 0.0), Vec3::ZERO);
        let rect = |center: Vec3| Light::Rect {
            center,
            u: Vec3::X * 0.5,
            v: Vec3::Y * 0.5,
            radiance: Vec3::splat(2.0),
            map: None,
            normalize: false,
            shadows: true,
        };
        // Far away: half of the plain light's irradiance, sampled and from the centre.
        let far = Vec3::new(0.0, 0.0, 20.0);
        let plain = sampled_irradiance(&rect(far), Vec3::Z);
        let textured = rect(far).with_rect_map(map.clone());
        assert!((sampled_irradiance(&textured, Vec3::Z) / plain - 0.5).abs() < 1e-3);
        let one = textured.incident(Vec3::ZERO).expect("facing").irradiance.x;
        assert!((one / rect(far).incident(Vec3::ZERO).expect("facing").irradiance.x - 0.5).abs() < 1e-6);
        // Normalized by the area, the texture still halves it.
        let e = sampled_irradiance(&textured.clone().normalized(true), Vec3::Z);
        assert!((e / sampled_irradiance(&rect(far).normalized(true), Vec3::Z) - 0.5).abs() < 1e-3);
        // Close by (1 unit above the receiver), a point under the white half, at
        // +X, gets most of the light: the exact irradiance of the 0.5 x 1 white
        // strip x in [0, 0.5], y in [-0.5, 0.5] at height 1 seen from (0.25, 0, 0).
        let near = rect(Vec3::new(0.0, 0.0, 1.0)).with_rect_map(map);
        let bright = sampled_irradiance_at(&near, Vec3::new(0.25, 0.0, 0.0), Vec3::Z);
        let dark = sampled_irradiance_at(&near, Vec3::new(-0.25, 0.0, 0.0), Vec3::Z);
        // The form factor from a point to a parallel a x b rectangle at height 1
        // with a corner straight above it; E = pi L F. From (0.25, 0, 0) the white
        // strip spans [-0.25, 0.25] x [-0.5, 0.5] around the point: four such corners.
        let corner = |a: f32, b: f32| {
            let (ra, rb) = ((a * a + 1.0).sqrt(), (b * b + 1.0).sqrt());
            (a / ra * (b / ra).atan() + b / rb * (a / rb).atan()) / (2.0 * PI)
        };
        let expected = PI * 2.0 * 4.0 * corner(0.25, 0.5);
        assert!((bright / expected - 1.0).abs() < 5e-3, "{bright} vs {expected}");
        // From (-0.25, 0, 0) the strip spans [0.25, 0.75] x [-0.5, 0.5]: two
        // corners of 0.75 less two of 0.25.
        let expected = PI * 2.0 * 2.0 * (corner(0.75, 0.5) - corner(0.25, 0.5));
        assert!((dark / expected - 1.0).abs() < 5e-3, "{dark} vs {expected}");
        assert!(bright > 1.4 * dark, "{bright} vs {dark}");
    }

    #[test]
    fn a_cylinder_lights_both_sides_but_not_along_its_axis_ends() {
        let light = Light::Cylinder {
            center: Vec3::new(0.0, 0.0, 4.0),
            axis: Vec3::X * 0.5,
            u: Vec3::Y * 0.1,
            v: Vec3::Z * 0.1,
            radiance: Vec3::ONE,
            normalize: false,
            shadows: true,
        };
        let e = sampled_irradiance(&light, Vec3::Z);
        // A line source of length 1 and radiance L r 2 ... far away: about L * (2 r l) / d^2
        // (the projected area of the cylinder seen from the side).
        let expected = 1.0 * (0.2 * 1.0) / 16.0;
        assert!((e / expected - 1.0).abs() < 0.03, "{e} vs {expected}");
        assert!((light.area() - TAU * 0.1).abs() < 1e-4);
    }

    #[test]
    fn a_white_dome_gives_pi_times_its_radiance_and_a_distant_angle_keeps_the_irradiance() {
        let dome = Light::dome(Vec3::splat(0.7), 1.0, 0.0);
        let e = sampled_irradiance(&dome, Vec3::new(0.3, 0.4, 0.866).normalize());
        assert!((e / (PI * 0.7) - 1.0).abs() < 1e-3, "{e}");
        let hair: f32 = grid(64)
            .filter_map(|u| dome.sample(Vec3::ZERO, None, u))
            .map(|i| i.irradiance.x * i.direction.z.max(0.0))
            .sum::<f32>()
            / 4096.0;
        assert!((hair / (PI * 0.7) - 1.0).abs() < 1e-2, "{hair}");
        let sun = Light::distant(Vec3::NEG_Z, Vec3::ONE, 2.0, 0.0).with_angle(10.0);
        assert!(!sun.is_delta());
        let e = sampled_irradiance(&sun, Vec3::Z);
        // The cone's mean cosine is (1 + cos 5 degrees) / 2.
        assert!((e / (2.0 * (1.0 + 5f32.to_radians().cos()) / 2.0) - 1.0).abs() < 1e-4, "{e}");
        for u in grid(8) {
            let w = sun.sample(Vec3::ZERO, None, u).expect("a direction").direction;
            assert!(w.z >= 5f32.to_radians().cos() - 1e-5, "{w}");
        }
    }

    #[test]
    fn black_bodies_go_from_red_to_blue_with_unit_luminance() {
        let luminance = |c: Vec3| 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
        let (warm, d65, cold) = (blackbody(2000.0), blackbody(6504.0), blackbody(15000.0));
        for c in [warm, d65, cold] {
            assert!((luminance(c) - 1.0).abs() < 0.03, "{c}");
        }
        assert!(warm.x > warm.y && warm.y > warm.z, "{warm}");
        assert!(cold.z > cold.x, "{cold}");
        // 6504 K is close to D65, the white of Rec.709.
        assert!((d65 - Vec3::ONE).abs().max_element() < 0.06, "{d65}");
    }
}
