//! Shading: materials, lights and the one shader both motion-blur modes call.
//!
//! The renderer hands [`shade`] a [`ShadingPoint`] (position, normal, optional hair
//! tangent, direction to the eye, all in world space at one moment) and gets back
//! outgoing radiance. Regular motion blur calls it once per visible sample, at the
//! sample's own time; undersampled motion blur calls it at subdivision nodes of each
//! visible triangle, once per frame (or per bucket), and interpolates. Because both modes call this
//! same function, their images differ only by where and when shading happens.
//!
//! The material model is the subset of `UsdPreviewSurface` a fur renderer needs:
//! Lambertian `diffuseColor`, a normalized Blinn-Phong lobe driven by `roughness`
//! and `specularColor`, `emissiveColor`, a tangent-space `normal` ([`normal_mapped`],
//! applied by the renderer, which owns the tangent frames) and `opacityThreshold`
//! ([`Material::covers`], decided by the renderer's visibility); hair uses Kajiya-Kay (diffuse and specular
//! terms from the fibre tangent, Kajiya & Kay 1989). Lights are every `UsdLux` type
//! ([`Light`], conventions in its module), with USD's `intensity * 2^exposure *
//! color`. Shadows are the caller's: [`shade_sampled`] samples each light with extent
//! [`LightSampler::count`] times and asks an [`Occlusion`] (the renderer's shadow
//! rays) whether the way to each sample is blocked; [`shade_occluded`] takes each
//! light as one direction (hard shadows); [`shade`] lights everything a light faces.
//!
//! A `SphereLight` of radius `r` and radiance `L` seen from distance `d` (to its
//! centre) gives a surface facing it the irradiance `pi L r^2 / d^2`, exactly (the
//! sphere subtends a cone of `sin^2 = r^2 / d^2`): the same as a point of intensity
//! `pi L r^2` at its centre. With `inputs:normalize` the radiance is divided by the
//! light's world-space surface area `4 pi r^2`, so the intensity is `L / 4` whatever
//! the radius. `treatAsPoint` is UsdLux's hint that the sphere may be approximated
//! by a point ("effectively, a zero-radius sphere"): the same intensity, emitted
//! from the centre (shadow rays reach the centre; nothing is inside). So the light
//! a sphere delivers converges continuously to its point light as `r -> 0`: to
//! nothing unnormalized (a zero-area emitter emits nothing), to `L / (4 d^2)`
//! normalized.
//!
//! ```
//! use glam::Vec3;
//! use streak_shade::{Light, Material, ShadingPoint, shade};
//! let light = Light::distant(Vec3::NEG_Z, Vec3::ONE, 1.0, 0.0);
//! let point = ShadingPoint { position: Vec3::ZERO, normal: Vec3::Z, tangent: None, across: None, to_eye: Vec3::Z };
//! let white = Material { diffuse: Vec3::ONE, specular: Vec3::ZERO, ..Material::default() };
//! // A white Lambertian surface facing a unit distant light reflects 1/pi.
//! let l = shade(&white, &[light], &point);
//! assert!((l.x - std::f32::consts::FRAC_1_PI).abs() < 1e-6);
//! ```

pub mod bsdf;
mod light;
pub mod texture;

pub use light::{Incident, Light, blackbody};

use glam::Vec3;
use std::f32::consts::FRAC_1_PI;

/// How a surface scatters light.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Model {
    /// UsdPreviewSurface: Lambert and a GGX lobe of normal-incidence reflectance
    /// `specular` (none when it is black), under an optional clearcoat
    /// ([`bsdf::Surface`]).
    #[default]
    Surface,
    /// The hair BSDF of Chiang et al. 2016 ([`bsdf::Hair`]: R, TT, TRT and the
    /// rest), its absorption from `diffuse` and its roughness from `roughness`,
    /// from the fibre tangent and the place across the ribbon.
    Hair,
    /// Kajiya-Kay fibre shading from the tangent (diffuse `sin` and a specular
    /// lobe; Kajiya & Kay 1989), cheaper and not energy-conserving.
    KajiyaKay,
}

/// A material: the `UsdPreviewSurface` subset streak reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub model: Model,
    pub diffuse: Vec3,
    pub specular: Vec3,
    /// Perceptual roughness in [0, 1].
    pub roughness: f32,
    pub emissive: Vec3,
    /// UsdPreviewSurface `clearcoat` (weight of a white GGX layer) and
    /// `clearcoatRoughness`.
    pub clearcoat: f32,
    pub clearcoat_roughness: f32,
    /// UsdPreviewSurface `normal`: the shading normal in the tangent space of the
    /// surface's texture coordinates (x along increasing `s`, y along increasing
    /// `t`, z the interpolated normal; [`normal_mapped`]). `(0, 0, 1)` leaves the
    /// normal as it is; a normal map sets it per shading point ([`Input::Normal`]).
    pub normal: Vec3,
    /// UsdPreviewSurface `opacityThreshold`, in [0, 1]: above 0 the surface is a
    /// cutout, present where its opacity is at least the threshold and absent
    /// elsewhere (decided by the renderer's visibility, like `opacity`).
    pub opacity_threshold: f32,
}

impl Default for Material {
    /// `UsdPreviewSurface`'s defaults: grey 0.18 diffuse, roughness 0.5, no emission.
    fn default() -> Self {
        Self {
            model: Model::Surface,
            diffuse: Vec3::splat(0.18),
            specular: Vec3::ZERO,
            roughness: 0.5,
            emissive: Vec3::ZERO,
            clearcoat: 0.0,
            clearcoat_roughness: 0.01,
            normal: Vec3::Z,
            opacity_threshold: 0.0,
        }
    }
}

/// A material input that can vary over a surface: a primvar (`displayColor`, or one
/// read by a `UsdPrimvarReader_*` connected to the input) interpolated to the
/// shading point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Input {
    /// `diffuseColor`.
    Diffuse,
    /// `specularColor`.
    Specular,
    /// `emissiveColor`.
    Emissive,
    /// `roughness` (the first component of the value).
    Roughness,
    /// `metallic` (the first component): mixes a 4 % dielectric F0 towards the base
    /// colour as it becomes metal, after every other input is applied.
    Metallic,
    /// `opacity` (the first component; `displayOpacity`): coverage, decided by the
    /// renderer's visibility (stochastic transparency), not by the shader.
    Opacity,
    /// Texture coordinates (`st`, the first two components), which the material's
    /// [`TextureInput`]s read; not itself a material input.
    St,
    /// `normal`: a tangent-space normal (a normal map, typically a texture scaled
    /// by 2 and biased by -1), see [`Material::normal`].
    Normal,
}

/// A material input read from a texture (UsdUVTexture): the texture looked up at the
/// shading point's `st` (through a UsdTransform2d), scaled and biased, one output of
/// it.
#[derive(Debug, Clone, PartialEq)]
pub struct TextureInput {
    pub input: Input,
    pub texture: std::sync::Arc<texture::Texture>,
    /// `None`: `outputs:rgb`; `Some(c)`: `outputs:r`, `g`, `b` or `a` (0 to 3), as
    /// every component of the value.
    pub channel: Option<usize>,
    pub scale: glam::Vec4,
    pub bias: glam::Vec4,
    pub transform: texture::Transform2d,
}

impl TextureInput {
    /// The input's value at texture coordinates `st` with a lookup `footprint` (in
    /// `st` units, before the transform).
    #[must_use]
    pub fn value(&self, st: glam::Vec2, footprint: f32) -> Vec3 {
        let grow = self.transform.scale.abs().max_element().max(1e-6);
        let t = self.texture.sample(self.transform.apply(st), footprint * grow) * self.scale + self.bias;
        match self.channel {
            None => t.truncate(),
            Some(c) => Vec3::splat(t[c.min(3)]),
        }
    }
}

impl Material {
    /// The material with `values` in place of its inputs at one shading point
    /// (roughness and metallic are clamped to [0, 1]; metallic applies last, to the
    /// diffuse colour the other values give).
    #[must_use]
    pub fn varied(&self, values: &[(Input, Vec3)]) -> Self {
        let mut m = *self;
        let mut metallic = None;
        for &(input, v) in values {
            match input {
                Input::Diffuse => m.diffuse = v,
                Input::Specular => m.specular = v,
                Input::Emissive => m.emissive = v,
                Input::Roughness => m.roughness = v.x.clamp(0.0, 1.0),
                Input::Metallic => metallic = Some(v.x.clamp(0.0, 1.0)),
                Input::Normal => m.normal = v,
                Input::Opacity | Input::St => {}
            }
        }
        if let Some(metallic) = metallic {
            m.specular = Vec3::splat(0.04).lerp(m.diffuse, metallic);
            m.diffuse *= 1.0 - metallic;
        }
        m
    }

    /// Whether the material's visibility needs a test per sample beyond the corner
    /// opacities: a cutout ([`Material::opacity_threshold`] above 0).
    #[must_use]
    pub fn is_cutout(&self) -> bool {
        self.opacity_threshold > 0.0
    }

    /// Whether a sample of opacity `opacity` whose stochastic cutoff is `cutoff`
    /// (uniform in [0, 1)) sees the surface: a cutout where the opacity is at least
    /// the threshold, else where the opacity exceeds the cutoff (so that a share
    /// `opacity` of the samples do).
    #[must_use]
    pub fn covers(&self, opacity: f32, cutoff: f32) -> bool {
        if self.is_cutout() { opacity >= self.opacity_threshold } else { opacity > cutoff }
    }

    /// Blinn-Phong exponent for the roughness (alpha = roughness^2, n = 2/alpha^2 - 2).
    #[must_use]
    pub fn specular_exponent(&self) -> f32 {
        let alpha = (self.roughness * self.roughness).clamp(1e-3, 1.0);
        (2.0 / (alpha * alpha) - 2.0).max(0.0)
    }
}

/// The shading normal that the tangent-space normal `mapped` (UsdPreviewSurface
/// `normal`) gives at a point with unit normal `normal`, texture tangent `tangent`
/// (the direction of increasing `s`) and bitangent sign `sign` (the direction of
/// increasing `t` is `sign * normal x tangent`). The tangent is made orthogonal to
/// the normal first (Gram-Schmidt), as MikkTSpace's consumers do; a tangent along
/// the normal, or a zero `mapped`, leaves the normal unchanged.
///
/// ```
/// use glam::Vec3;
/// // A map tilting the normal 45 degrees towards +s.
/// let n = streak_shade::normal_mapped(Vec3::Z, Vec3::X, 1.0, Vec3::new(1.0, 0.0, 1.0));
/// assert!((n - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6);
/// ```
#[must_use]
pub fn normal_mapped(normal: Vec3, tangent: Vec3, sign: f32, mapped: Vec3) -> Vec3 {
    let Some(t) = (tangent - normal * normal.dot(tangent)).try_normalize() else { return normal };
    let b = normal.cross(t) * if sign < 0.0 { -1.0 } else { 1.0 };
    (t * mapped.x + b * mapped.y + normal * mapped.z).try_normalize().unwrap_or(normal)
}

/// Whether the way from a point towards a light is blocked: the renderer's shadow
/// rays.
pub trait Occlusion {
    /// True when something lies on the segment `origin + t * direction`,
    /// `0 < t < distance` (`direction` is unit length; `distance` may be infinite).
    fn occluded(&self, origin: Vec3, direction: Vec3, distance: f32) -> bool;
}

/// Nothing ever casts a shadow.
#[derive(Debug, Clone, Copy, Default)]
pub struct Unoccluded;

impl Occlusion for Unoccluded {
    fn occluded(&self, _: Vec3, _: Vec3, _: f32) -> bool {
        false
    }
}

/// Where a shading point's light samples come from: `count` stratified points of
/// `[0, 1)^2` per light, the renderer's hashed random numbers (so that images are
/// deterministic).
pub trait LightSampler {
    /// Samples for light `light` (at least 1).
    fn count(&self, light: usize) -> u32;
    /// Sample `index` of `count(light)` for light `light`.
    fn point(&self, light: usize, index: u32) -> [f32; 2];
}

/// Where and how a surface is seen, in world space, at one moment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadingPoint {
    pub position: Vec3,
    /// Unit normal (for hair ribbons, the ribbon's facing normal).
    pub normal: Vec3,
    /// Unit fibre direction for hair.
    pub tangent: Option<Vec3>,
    /// For hair ribbons: the point's place across the fibre, -1 to 1 (the offset
    /// `h` of the hair BSDF); `None`: the middle.
    pub across: Option<f32>,
    /// Unit direction from the point to the eye.
    pub to_eye: Vec3,
}

/// Outgoing radiance towards the eye, without shadows.
#[must_use]
pub fn shade(material: &Material, lights: &[Light], point: &ShadingPoint) -> Vec3 {
    shade_occluded(material, lights, point, &Unoccluded)
}

/// Outgoing radiance towards the eye, with each shadow-casting light's visibility
/// from `occlusion`, every light taken as arriving from one direction
/// ([`Light::incident`]): hard shadows.
#[must_use]
pub fn shade_occluded(material: &Material, lights: &[Light], point: &ShadingPoint, occlusion: &impl Occlusion) -> Vec3 {
    let mut out = material.emissive;
    for light in lights {
        if let Some(incident) = light.incident(point.position) {
            out += reflect(material, point, &incident, occlusion);
        }
    }
    out
}

/// Outgoing radiance towards the eye, each light sampled `sampler.count(light)` times
/// ([`Light::sample`]; once for lights without extent), each sample with its own
/// shadow ray: soft shadows, area lights and domes.
#[must_use]
pub fn shade_sampled(
    material: &Material,
    lights: &[Light],
    point: &ShadingPoint,
    occlusion: &impl Occlusion,
    sampler: &impl LightSampler,
) -> Vec3 {
    let mut out = material.emissive;
    let normal = match (material.model, point.tangent) {
        (Model::Hair | Model::KajiyaKay, Some(_)) => None,
        _ => Some(if point.normal.dot(point.to_eye) < 0.0 { -point.normal } else { point.normal }),
    };
    for (l, light) in lights.iter().enumerate() {
        if light.is_delta() {
            if let Some(incident) = light.incident(point.position) {
                out += reflect(material, point, &incident, occlusion);
            }
            continue;
        }
        let n = sampler.count(l).max(1);
        let mut sum = Vec3::ZERO;
        for i in 0..n {
            if let Some(incident) = light.sample(point.position, normal, sampler.point(l, i)) {
                sum += reflect(material, point, &incident, occlusion);
            }
        }
        out += sum / n as f32;
    }
    out
}

/// The light `incident` reflects towards the eye, zero when occluded.
fn reflect(material: &Material, point: &ShadingPoint, incident: &Incident, occlusion: &impl Occlusion) -> Vec3 {
    let lit = |i: &Incident| !(i.shadows && occlusion.occluded(point.position, i.direction, i.distance));
    let (wi, e) = (incident.direction, incident.irradiance);
    match (material.model, point.tangent) {
        (Model::Hair, Some(t)) => {
            if !lit(incident) {
                return Vec3::ZERO;
            }
            let hair = bsdf::Hair::from_color(material.diffuse, material.roughness);
            e * hair.eval(t, point.normal, point.to_eye, wi, point.across.unwrap_or(0.0))
        }
        (Model::KajiyaKay, Some(t)) => {
            if !lit(incident) {
                return Vec3::ZERO;
            }
            let exponent = material.specular_exponent();
            let t_l = t.dot(wi).clamp(-1.0, 1.0);
            let t_e = t.dot(point.to_eye).clamp(-1.0, 1.0);
            let sin_l = (1.0 - t_l * t_l).max(0.0).sqrt();
            let sin_e = (1.0 - t_e * t_e).max(0.0).sqrt();
            let diffuse = material.diffuse * FRAC_1_PI * sin_l;
            let cos_spec = (sin_l * sin_e - t_l * t_e).max(0.0);
            // Kajiya-Kay's lobe, unnormalized as in the paper.
            let specular = material.specular * cos_spec.powf(exponent) * sin_l;
            e * (diffuse + specular)
        }
        _ => {
            // Two-sided: flip the normal towards the eye.
            let n = if point.normal.dot(point.to_eye) < 0.0 { -point.normal } else { point.normal };
            let cos = n.dot(wi);
            if cos <= 0.0 || !lit(incident) {
                return Vec3::ZERO;
            }
            if material.specular == Vec3::ZERO && material.clearcoat <= 0.0 {
                // No specular lobe: Lambert alone.
                return e * material.diffuse * (FRAC_1_PI * cos);
            }
            let surface = bsdf::Surface {
                diffuse: material.diffuse,
                specular: material.specular,
                use_specular_workflow: true,
                metallic: 0.0,
                roughness: material.roughness,
                clearcoat: material.clearcoat,
                clearcoat_roughness: material.clearcoat_roughness,
                ior: 1.5,
            };
            e * surface.brdf(n, point.to_eye, wi) * cos
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f32::consts::PI;

    fn point(normal: Vec3) -> ShadingPoint {
        ShadingPoint { position: Vec3::ZERO, normal, tangent: None, across: None, to_eye: Vec3::Z }
    }

    #[test]
    fn lambert_follows_cosine() {
        let m = Material { diffuse: Vec3::ONE, ..Material::default() };
        let l = Light::distant(Vec3::new(0.0, -1.0, -1.0), Vec3::ONE, 2.0, 1.0);
        let c = shade(&m, &[l], &point(Vec3::Z));
        let expected = 4.0 * FRAC_1_PI * std::f32::consts::FRAC_1_SQRT_2;
        assert!((c.x - expected).abs() < 1e-5, "{c}");
    }

    #[test]
    fn back_lit_surface_is_dark_but_emission_remains() {
        let m = Material { diffuse: Vec3::ONE, emissive: Vec3::new(0.5, 0.0, 0.0), ..Material::default() };
        let l = Light::distant(Vec3::Z, Vec3::ONE, 1.0, 0.0);
        assert_eq!(shade(&m, &[l], &point(Vec3::Z)), Vec3::new(0.5, 0.0, 0.0));
    }

    #[test]
    fn specular_peaks_at_mirror_direction() {
        let m = Material { diffuse: Vec3::ZERO, specular: Vec3::ONE, roughness: 0.2, ..Material::default() };
        let l = Light::distant(Vec3::NEG_Z, Vec3::ONE, 1.0, 0.0);
        let head_on = shade(&m, std::slice::from_ref(&l), &point(Vec3::Z)).x;
        let tilted = shade(&m, &[l], &point(Vec3::new(0.0, 0.3, 1.0).normalize())).x;
        assert!(head_on > 10.0 * tilted, "{head_on} vs {tilted}");
    }

    #[test]
    fn sphere_light_falls_off_with_distance_squared() {
        let l = Light::sphere(Vec3::new(0.0, 0.0, 2.0), 0.1, Vec3::ONE, 1.0, 0.0);
        let far = Light::sphere(Vec3::new(0.0, 0.0, 4.0), 0.1, Vec3::ONE, 1.0, 0.0);
        let e1 = l.incident(Vec3::ZERO).expect("outside").irradiance;
        let e2 = far.incident(Vec3::ZERO).expect("outside").irradiance;
        assert!((e1.x / e2.x - 4.0).abs() < 1e-4);
        assert!(l.incident(Vec3::new(0.0, 0.0, 2.05)).is_none());
    }

    #[test]
    fn occluded_lights_contribute_nothing_unless_they_cast_no_shadows() {
        struct Blocked;
        impl Occlusion for Blocked {
            fn occluded(&self, _: Vec3, _: Vec3, distance: f32) -> bool {
                distance > 1.0
            }
        }
        let m = Material { diffuse: Vec3::ONE, emissive: Vec3::splat(0.25), ..Material::default() };
        let far = Light::distant(Vec3::NEG_Z, Vec3::ONE, 1.0, 0.0);
        let near = Light::sphere(Vec3::new(0.0, 0.0, 1.0), 0.05, Vec3::ONE, 10.0, 0.0);
        let p = point(Vec3::Z);
        assert_eq!(shade_occluded(&m, std::slice::from_ref(&far), &p, &Blocked), Vec3::splat(0.25));
        assert_eq!(shade_occluded(&m, &[far.clone().with_shadows(false)], &p, &Blocked), shade(&m, &[far], &p));
        assert_eq!(shade_occluded(&m, std::slice::from_ref(&near), &p, &Blocked), shade(&m, &[near], &p));
    }

    #[test]
    fn sphere_lights_converge_to_their_point_light_as_the_radius_goes_to_zero() {
        let at = Vec3::new(0.0, 0.0, 2.0);
        let irradiance = |light: Light| light.incident(Vec3::ZERO).expect("outside the light").irradiance.x;
        let radii = [1e-1, 1e-2, 1e-3, 1e-4, 0.0];
        for normalize in [false, true] {
            let light = |r: f32| Light::sphere(at, r, Vec3::ONE, 8.0, 0.0).normalized(normalize);
            let point = |r: f32| light(r).treated_as_point(true);
            // Normalized: 8 / 4 / 2^2 = 0.5 at every radius; unnormalized:
            // 8 pi r^2 / 4 = 2 pi r^2, to 0 at radius 0 (a zero-area emitter).
            let expected = |r: f32| if normalize { 0.5 } else { 2.0 * PI * r * r };
            let limit = irradiance(point(0.0));
            assert_eq!(limit, expected(0.0));
            assert_eq!(irradiance(light(0.0)), limit, "radius 0 is its own point light");
            let mut previous_gap = f32::INFINITY;
            for r in radii {
                let (sphere, as_point) = (irradiance(light(r)), irradiance(point(r)));
                assert!((sphere - expected(r)).abs() <= 1e-6 * expected(r).max(1.0), "r {r}: {sphere}");
                // treatAsPoint keeps the sphere's power.
                assert!((as_point - sphere).abs() <= 1e-7, "r {r}: {as_point} vs {sphere}");
                // Closer to the limit at every step, no jump at 0.
                let gap = (sphere - limit).abs();
                assert!(gap <= previous_gap, "r {r}: {gap} after {previous_gap}");
                assert!(gap <= 2.0 * PI * r * r + 1e-7, "r {r}: {gap}");
                previous_gap = gap;
            }
        }
        // A point light has no inside, and its shadow rays reach the centre.
        let point = Light::sphere(at, 0.5, Vec3::ONE, 1.0, 0.0).treated_as_point(true);
        let near = point.incident(Vec3::new(0.0, 0.0, 1.9)).expect("a point light has no inside");
        assert!((near.distance - 0.1).abs() < 1e-6);
        let area = Light::sphere(at, 0.5, Vec3::ONE, 1.0, 0.0);
        assert!(area.incident(Vec3::new(0.0, 0.0, 1.9)).is_none());
        assert!((area.incident(Vec3::ZERO).expect("outside").distance - 1.5).abs() < 1e-6);
    }

    #[test]
    fn varied_inputs_replace_the_material_and_metallic_applies_last() {
        let base = Material { specular: Vec3::splat(0.5), ..Material::default() };
        let red = Vec3::new(1.0, 0.0, 0.0);
        let m = base.varied(&[(Input::Metallic, Vec3::splat(1.0)), (Input::Diffuse, red)]);
        assert_eq!(m.specular, red, "a metal's F0 is its base colour");
        assert_eq!(m.diffuse, Vec3::ZERO);
        let m = base.varied(&[(Input::Roughness, Vec3::splat(2.0)), (Input::Emissive, red)]);
        assert_eq!((m.roughness, m.emissive, m.specular), (1.0, red, base.specular));
        assert_eq!(base.varied(&[]), base);
    }

    #[test]
    fn normal_maps_use_an_orthogonalized_tangent_and_the_bitangent_sign() {
        let tilted = Vec3::new(0.6, 0.0, 0.8);
        // A tangent leaning out of the surface is made orthogonal to the normal.
        let n = normal_mapped(Vec3::Z, Vec3::new(2.0, 0.0, 1.0), 1.0, tilted);
        assert!((n - tilted).length() < 1e-6, "{n}");
        // y follows normal x tangent, flipped by a negative sign.
        let up = Vec3::new(0.0, 0.6, 0.8);
        assert!((normal_mapped(Vec3::Z, Vec3::X, 1.0, up) - up).length() < 1e-6);
        assert!((normal_mapped(Vec3::Z, Vec3::X, -1.0, up) - Vec3::new(0.0, -0.6, 0.8)).length() < 1e-6);
        // Not normalized input is normalized; degenerate input leaves the normal.
        assert!((normal_mapped(Vec3::Z, Vec3::X, 1.0, tilted * 3.0) - tilted).length() < 1e-6);
        assert_eq!(normal_mapped(Vec3::Z, Vec3::Z, 1.0, tilted), Vec3::Z);
        assert_eq!(normal_mapped(Vec3::Z, Vec3::X, 1.0, Vec3::ZERO), Vec3::Z);
        // A material's normal comes from its inputs.
        let m = Material::default().varied(&[(Input::Normal, tilted)]);
        assert_eq!((m.normal, Material::default().normal), (tilted, Vec3::Z));
    }

    #[test]
    fn hair_is_brightest_lit_across_the_fibre() {
        let m = Material { model: Model::KajiyaKay, diffuse: Vec3::ONE, ..Material::default() };
        let l = Light::distant(Vec3::NEG_Z, Vec3::ONE, 1.0, 0.0);
        let mut p = point(Vec3::Z);
        p.tangent = Some(Vec3::X);
        let across = shade(&m, std::slice::from_ref(&l), &p).x;
        p.tangent = Some(Vec3::new(0.0, 0.6, 0.8));
        let along = shade(&m, &[l], &p).x;
        assert!(across > along && along > 0.0);
    }
}
