//! Reflection models: UsdPreviewSurface's GGX lobes and a physically based hair
//! BSDF.
//!
//! **Surfaces.** UsdPreviewSurface (<https://openusd.org/release/spec_usdpreviewsurface.html>)
//! asks for a GGX microfacet specular lobe in two workflows: *metallic* (the normal
//! incidence reflectance `F0` is the dielectric's `((1 - ior) / (1 + ior))^2` blended
//! towards `diffuseColor` by `metallic`, and the diffuse lobe fades by `1 - metallic`)
//! and *specular* (`F0 = specularColor`); a `clearcoat` GGX layer of
//! `clearcoatRoughness` on top, with the dielectric `F0` of ior 1.5; Schlick's
//! Fresnel; alpha = roughness^2. The masking-shadowing term is Smith's,
//! height-correlated (Heitz 2014).
//!
//! **Hair.** The three lobes of Marschner et al. 2003, R (reflection at the surface),
//! TT (through the fibre) and TRT (one internal reflection), and the sum of all
//! higher orders, in the energy-conserving form of Chiang, Bitterli, Tappan and
//! Burley 2016 ("A Practical and Controllable Hair and Fur Model for Production Path
//! Tracing"), as pbrt-v3 writes it: longitudinal lobes `M_p` (d'Eon et al. 2011, with
//! the modified Bessel function), azimuthal lobes `N_p` (trimmed logistic), and
//! attenuations `A_p` from a dielectric Fresnel term and the fibre's absorption,
//! which comes from the hair colour (Chiang's fit). `h`, the offset across the fibre
//! in `[-1, 1]`, is the across-ribbon coordinate of the shading point.

use glam::Vec3;
use std::f32::consts::PI;

/// Schlick's Fresnel: `F0 + (1 - F0) (1 - cos)^5`.
#[must_use]
pub fn fresnel_schlick(f0: Vec3, cos: f32) -> Vec3 {
    let m = (1.0 - cos.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * m
}

/// The GGX (Trowbridge-Reitz) distribution of normals at `cos_h` (`n . h`).
#[must_use]
pub fn ggx_d(cos_h: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = cos_h * cos_h * (a2 - 1.0) + 1.0;
    a2 / (PI * d * d).max(1e-30)
}

/// Smith's height-correlated masking-shadowing over `4 (n.l)(n.v)`: the visibility
/// term `V` such that the specular BRDF is `D V F`.
#[must_use]
pub fn smith_v(cos_l: f32, cos_v: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let gv = cos_l * (cos_v * cos_v * (1.0 - a2) + a2).sqrt();
    let gl = cos_v * (cos_l * cos_l * (1.0 - a2) + a2).sqrt();
    0.5 / (gv + gl).max(1e-30)
}

/// The GGX specular BRDF `D V F` for unit normal `n`, eye `v` and light `l`, or zero
/// below the surface.
#[must_use]
pub fn ggx(n: Vec3, v: Vec3, l: Vec3, f0: Vec3, roughness: f32) -> Vec3 {
    let (cos_l, cos_v) = (n.dot(l), n.dot(v));
    if cos_l <= 0.0 || cos_v <= 0.0 {
        return Vec3::ZERO;
    }
    let h = (l + v).normalize_or_zero();
    let alpha = (roughness * roughness).clamp(1e-3, 1.0);
    fresnel_schlick(f0, l.dot(h)) * (ggx_d(n.dot(h).max(0.0), alpha) * smith_v(cos_l, cos_v, alpha))
}

/// The reflectance at normal incidence of a dielectric of index `ior` in air.
#[must_use]
pub fn dielectric_f0(ior: f32) -> f32 {
    let r = (1.0 - ior) / (1.0 + ior);
    r * r
}

/// UsdPreviewSurface's inputs that decide reflection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    pub diffuse: Vec3,
    /// The specular workflow's `specularColor` (`F0`); unused in the metallic one.
    pub specular: Vec3,
    pub use_specular_workflow: bool,
    pub metallic: f32,
    pub roughness: f32,
    pub clearcoat: f32,
    pub clearcoat_roughness: f32,
    pub ior: f32,
}

impl Surface {
    /// The BRDF for unit normal `n` (facing the eye), eye `v` and light `l`: what
    /// multiplies irradiance times `n . l`.
    #[must_use]
    pub fn brdf(&self, n: Vec3, v: Vec3, l: Vec3) -> Vec3 {
        let cos_l = n.dot(l);
        if cos_l <= 0.0 {
            return Vec3::ZERO;
        }
        let dielectric = Vec3::splat(dielectric_f0(self.ior));
        let (f0, diffuse) = if self.use_specular_workflow {
            (self.specular, self.diffuse)
        } else {
            let m = self.metallic.clamp(0.0, 1.0);
            (dielectric.lerp(self.diffuse, m), self.diffuse * (1.0 - m))
        };
        let h = (l + v).normalize_or_zero();
        // What the specular lobe reflects does not enter the diffuse one.
        let kd = Vec3::ONE - fresnel_schlick(f0, l.dot(h).max(0.0));
        let mut f = diffuse * kd * std::f32::consts::FRAC_1_PI + ggx(n, v, l, f0, self.roughness);
        if self.clearcoat > 0.0 {
            let coat_f0 = Vec3::splat(dielectric_f0(1.5));
            let coat = ggx(n, v, l, coat_f0, self.clearcoat_roughness) * self.clearcoat;
            let through = 1.0 - self.clearcoat * fresnel_schlick(coat_f0, n.dot(v).max(0.0)).x;
            f = f * through + coat;
        }
        f
    }
}

/// The hair BSDF's parameters (Chiang et al. 2016).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hair {
    /// Absorption per unit of fibre diameter, per channel.
    pub sigma_a: Vec3,
    /// Index of refraction of the cuticle (1.55 for keratin).
    pub eta: f32,
    /// Longitudinal and azimuthal roughness in (0, 1].
    pub beta_m: f32,
    pub beta_n: f32,
    /// Tilt of the cuticle scales, radians (about 2 degrees).
    pub alpha: f32,
}

impl Hair {
    /// A fibre whose multiply scattered colour is about `color` (Chiang's inversion
    /// of absorption from reflectance), with `roughness` for both lobes.
    #[must_use]
    pub fn from_color(color: Vec3, roughness: f32) -> Self {
        let beta = roughness.clamp(0.05, 1.0);
        let b = beta;
        let denom = 5.969 - 0.215 * b + 2.532 * b * b - 10.73 * b.powi(3) + 5.574 * b.powi(4) + 0.245 * b.powi(5);
        let sigma = |c: f32| (c.clamp(1e-4, 1.0).ln() / denom).powi(2);
        Self {
            sigma_a: Vec3::new(sigma(color.x), sigma(color.y), sigma(color.z)),
            eta: 1.55,
            beta_m: beta,
            beta_n: beta,
            alpha: 2f32.to_radians(),
        }
    }

    /// `sum_p M_p A_p N_p` for a fibre along unit `tangent`, seen from `wo` and lit
    /// from `wi` (unit, pointing away), at offset `h` in `[-1, 1]` across it, with
    /// `normal` fixing where `h` is measured from: what multiplies the irradiance
    /// arriving from `wi` (pbrt's `f` times `|cos theta_i|`).
    #[must_use]
    pub fn eval(&self, tangent: Vec3, normal: Vec3, wo: Vec3, wi: Vec3, h: f32) -> Vec3 {
        // The local frame: x along the fibre, z the normal across it, y completing it.
        let x = tangent;
        let z = (normal - x * x.dot(normal)).normalize_or_zero();
        if z == Vec3::ZERO {
            return Vec3::ZERO;
        }
        let y = z.cross(x);
        let local = |w: Vec3| Vec3::new(w.dot(x), w.dot(y), w.dot(z));
        let (wo, wi) = (local(wo), local(wi));
        let h = h.clamp(-1.0, 1.0);

        let v0 = {
            let b = self.beta_m;
            (0.726 * b + 0.812 * b * b + 3.7 * b.powi(20)).powi(2)
        };
        let v = [v0, 0.25 * v0, 4.0 * v0, 4.0 * v0];
        let s = {
            let b = self.beta_n;
            (PI / 8.0).sqrt() * (0.265 * b + 1.194 * b * b + 5.372 * b.powi(22))
        };
        // sin and cos of 2^k alpha, k = 0, 1, 2.
        let mut sin2k = [self.alpha.sin(), 0.0, 0.0];
        let mut cos2k = [(1.0 - sin2k[0] * sin2k[0]).max(0.0).sqrt(), 0.0, 0.0];
        for i in 1..3 {
            sin2k[i] = 2.0 * cos2k[i - 1] * sin2k[i - 1];
            cos2k[i] = cos2k[i - 1] * cos2k[i - 1] - sin2k[i - 1] * sin2k[i - 1];
        }

        let sin_o = wo.x.clamp(-1.0, 1.0);
        let cos_o = (1.0 - sin_o * sin_o).max(0.0).sqrt();
        let phi_o = wo.z.atan2(wo.y);
        let sin_i = wi.x.clamp(-1.0, 1.0);
        let cos_i = (1.0 - sin_i * sin_i).max(0.0).sqrt();
        let phi_i = wi.z.atan2(wi.y);

        // The refracted ray inside the fibre.
        let eta = self.eta;
        let sin_t = sin_o / eta;
        let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
        let etap = (eta * eta - sin_o * sin_o).max(0.0).sqrt() / cos_o.max(1e-6);
        let sin_gt = h / etap;
        let cos_gt = (1.0 - sin_gt * sin_gt).max(0.0).sqrt();
        let gamma_t = sin_gt.clamp(-1.0, 1.0).asin();
        let gamma_o = h.asin();
        let transmittance = (-self.sigma_a * (2.0 * cos_gt / cos_t.max(1e-6))).exp();

        let ap = attenuation(cos_o, eta, h, transmittance);
        let phi = phi_i - phi_o;
        let mut sum = Vec3::ZERO;
        for (p, a) in ap.iter().enumerate().take(3) {
            let (sin_op, cos_op) = match p {
                0 => (sin_o * cos2k[1] - cos_o * sin2k[1], cos_o * cos2k[1] + sin_o * sin2k[1]),
                1 => (sin_o * cos2k[0] + cos_o * sin2k[0], cos_o * cos2k[0] - sin_o * sin2k[0]),
                _ => (sin_o * cos2k[2] + cos_o * sin2k[2], cos_o * cos2k[2] - sin_o * sin2k[2]),
            };
            let m = longitudinal(cos_i, cos_op.abs(), sin_i, sin_op, v[p]);
            sum += *a * (m * azimuthal(phi, p as f32, s, gamma_o, gamma_t));
        }
        sum += ap[3] * (longitudinal(cos_i, cos_o, sin_i, sin_o, v[3]) / (2.0 * PI));
        if sum.is_finite() { sum } else { Vec3::ZERO }
    }
}

/// `A_p` for p = 0, 1, 2 and the rest: Fresnel at the cuticle and absorption.
fn attenuation(cos_o: f32, eta: f32, h: f32, t: Vec3) -> [Vec3; 4] {
    let cos_go = (1.0 - h * h).max(0.0).sqrt();
    let f = dielectric_fresnel(cos_o * cos_go, eta);
    let a0 = Vec3::splat(f);
    let a1 = t * (1.0 - f) * (1.0 - f);
    let a2 = a1 * t * f;
    let a3 = a2 * t * f / (Vec3::ONE - t * f).max(Vec3::splat(1e-6));
    [a0, a1, a2, a3]
}

/// Fresnel reflectance of unpolarized light entering a dielectric of index `eta`
/// from air at incidence cosine `cos_i`.
fn dielectric_fresnel(cos_i: f32, eta: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin_t = (1.0 - cos_i * cos_i).max(0.0).sqrt() / eta;
    if sin_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin_t * sin_t).max(0.0).sqrt();
    let par = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (par * par + perp * perp)
}

/// d'Eon et al.'s longitudinal scattering `M_p` with variance `v`.
fn longitudinal(cos_i: f32, cos_o: f32, sin_i: f32, sin_o: f32, v: f32) -> f32 {
    let a = cos_i * cos_o / v;
    let b = sin_i * sin_o / v;
    if v <= 0.1 {
        (log_i0(a) - b - 1.0 / v + std::f32::consts::LN_2 + (1.0 / (2.0 * v)).ln()).exp()
    } else {
        ((-b).exp() * i0(a)) / ((1.0 / v).sinh() * 2.0 * v)
    }
}

/// The modified Bessel function of the first kind, order 0 (its series to 10 terms).
fn i0(x: f32) -> f32 {
    let (mut val, mut x2i, mut ifact, mut i4) = (0.0f32, 1.0f32, 1.0f32, 1.0f32);
    for i in 0..10 {
        if i > 1 {
            ifact *= i as f32;
        }
        val += x2i / (i4 * ifact * ifact);
        x2i *= x * x;
        i4 *= 4.0;
    }
    val
}

fn log_i0(x: f32) -> f32 {
    if x > 12.0 { x + 0.5 * (-(2.0 * PI).ln() + (1.0 / x).ln() + 1.0 / (8.0 * x)) } else { i0(x).ln() }
}

/// Chiang et al.'s azimuthal lobe `N_p`: a logistic of scale `s` around the exit
/// azimuth of order `p`, trimmed to `[-pi, pi]`.
fn azimuthal(phi: f32, p: f32, s: f32, gamma_o: f32, gamma_t: f32) -> f32 {
    let exit = 2.0 * p * gamma_t - 2.0 * gamma_o + p * PI;
    let mut d = phi - exit;
    while d > PI {
        d -= 2.0 * PI;
    }
    while d < -PI {
        d += 2.0 * PI;
    }
    let logistic = |x: f32| {
        let e = (-x.abs() / s).exp();
        e / (s * (1.0 + e) * (1.0 + e))
    };
    let cdf = |x: f32| 1.0 / (1.0 + (-x / s).exp());
    logistic(d) / (cdf(PI) - cdf(-PI))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A direction on the unit sphere from two numbers in [0, 1) (uniform).
    fn sphere(u: f32, v: f32) -> Vec3 {
        let z = 1.0 - 2.0 * u;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let (s, c) = (2.0 * PI * v).sin_cos();
        Vec3::new(r * c, r * s, z)
    }

    fn grid(n: u32) -> impl Iterator<Item = (f32, f32)> {
        (0..n * n).map(move |i| (((i % n) as f32 + 0.5) / n as f32, ((i / n) as f32 + 0.5) / n as f32))
    }

    #[test]
    fn a_hair_that_absorbs_nothing_scatters_all_the_light_it_gets() {
        // The white furnace: without absorption, the lobes integrate to 1 over the
        // sphere of incoming directions, for any outgoing direction and offset.
        let hair = Hair { sigma_a: Vec3::ZERO, eta: 1.55, beta_m: 0.3, beta_n: 0.3, alpha: 2f32.to_radians() };
        let (t, n) = (Vec3::X, Vec3::Z);
        for (k, (a, b)) in [(0.3, 0.1), (0.5, 0.6), (0.8, 0.35), (0.15, 0.9)].into_iter().enumerate() {
            let wo = sphere(a, b);
            let h = -0.9 + 0.55 * k as f32;
            let count = 400;
            let sum: f32 = grid(count).map(|(u, v)| hair.eval(t, n, wo, sphere(u, v), h).x).sum();
            let integral = sum * 4.0 * PI / (count * count) as f32;
            assert!((integral - 1.0).abs() < 0.05, "wo {wo}, h {h}: {integral}");
        }
    }

    #[test]
    fn coloured_hair_absorbs_and_keeps_its_hue() {
        let hair = Hair::from_color(Vec3::new(0.6, 0.35, 0.15), 0.3);
        let (t, n) = (Vec3::X, Vec3::Z);
        let wo = sphere(0.45, 0.3);
        let count = 200;
        let sum: Vec3 = grid(count).map(|(u, v)| hair.eval(t, n, wo, sphere(u, v), 0.2)).sum();
        let albedo = sum * 4.0 * PI / (count * count) as f32;
        assert!(albedo.x < 1.0 && albedo.x > albedo.y && albedo.y > albedo.z && albedo.z > 0.0, "{albedo}");
    }

    #[test]
    fn the_r_lobe_peaks_near_the_mirror_direction_about_the_fibre() {
        // Light arriving at 30 degrees to the normal plane leaves, for R, at about -30
        // degrees (shifted by the cuticle tilt), on the same side.
        let hair = Hair::from_color(Vec3::splat(0.3), 0.2);
        let (t, n) = (Vec3::X, Vec3::Z);
        let wi = Vec3::new(30f32.to_radians().sin(), 0.0, 30f32.to_radians().cos());
        let at = |deg: f32| {
            let r = deg.to_radians();
            hair.eval(t, n, Vec3::new(r.sin(), 0.0, r.cos()), wi, 0.0).x
        };
        let mirror = at(-30.0);
        assert!(mirror > 2.0 * at(30.0) && mirror > 2.0 * at(-70.0), "{mirror} {} {}", at(30.0), at(-70.0));
    }

    #[test]
    fn ggx_is_reciprocal_and_conserves_energy() {
        let n = Vec3::Z;
        for roughness in [0.2, 0.5, 0.9] {
            let (a, b) = (sphere(0.2, 0.1), sphere(0.3, 0.7));
            let (a, b) = (Vec3::new(a.x, a.y, a.z.abs()), Vec3::new(b.x, b.y, b.z.abs()));
            let f0 = Vec3::splat(0.04);
            assert!((ggx(n, a, b, f0, roughness) - ggx(n, b, a, f0, roughness)).abs().max_element() < 1e-4);
            // A white mirror-like lobe reflects at most what it receives.
            let v = sphere(0.25, 0.0);
            let v = Vec3::new(v.x, v.y, v.z.abs());
            let count = 300;
            let sum: f32 = grid(count)
                .map(|(u, w)| {
                    let l = sphere(u * 0.5, w);
                    ggx(n, v, l, Vec3::ONE, roughness).x * l.z.max(0.0)
                })
                .sum();
            let albedo = sum * 2.0 * PI / (count * count) as f32;
            assert!(albedo <= 1.02 && albedo > 0.5, "roughness {roughness}: {albedo}");
        }
    }

    #[test]
    fn preview_surface_workflows() {
        let (n, v, l) = (Vec3::Z, Vec3::Z, Vec3::new(0.3, 0.0, 1.0).normalize());
        let base = Surface {
            diffuse: Vec3::new(0.9, 0.5, 0.1),
            specular: Vec3::ZERO,
            use_specular_workflow: false,
            metallic: 0.0,
            roughness: 0.4,
            clearcoat: 0.0,
            clearcoat_roughness: 0.01,
            ior: 1.5,
        };
        // A full metal has no diffuse lobe: its colour is its specular's.
        let metal = Surface { metallic: 1.0, ..base };
        let spec_only = ggx(n, v, l, base.diffuse, 0.4);
        assert!((metal.brdf(n, v, l) - spec_only).abs().max_element() < 1e-6);
        // A dielectric is mostly its diffuse colour, plus a white 4% lobe.
        let d = base.brdf(n, v, l);
        assert!(d.x > d.y && d.y > d.z && d.z > 0.0, "{d}");
        // The specular workflow takes F0 from specularColor.
        let red =
            Surface { use_specular_workflow: true, specular: Vec3::new(1.0, 0.0, 0.0), diffuse: Vec3::ZERO, ..base };
        let r = red.brdf(n, v, l);
        assert!(r.x > 0.0 && r.y.abs() < 1e-3 && r.z.abs() < 1e-3, "{r}");
        // A clearcoat adds a sharp white lobe.
        let coated = Surface { clearcoat: 1.0, ..base };
        let mirror = Vec3::new(-0.3, 0.0, 1.0).normalize();
        assert!(coated.brdf(n, mirror, l).z > 10.0 * base.brdf(n, mirror, l).z, "coat");
        // Nothing from below the surface.
        assert_eq!(base.brdf(n, v, -l), Vec3::ZERO);
    }
}
