//! Coverage that corner opacities cannot express: cutouts (UsdPreviewSurface
//! `opacityThreshold`) and opacity read from a texture, decided per visibility
//! sample and per shadow-ray crossing.
//!
//! A mesh whose opacity is per vertex and whose material has no threshold keeps the
//! rasterizer's own test (the corner opacities interpolated against the sample's
//! cutoff, `TriangleSetup::opacity`). Otherwise ([`MeshCoverage::of`]) each hit
//! nearer than a sample's current one asks [`TriangleCoverage::covers`]: the
//! opacity at the hit's barycentrics (the texture looked up at the interpolated
//! `st` over about a pixel, else the corners interpolated), then
//! [`streak_shade::Material::covers`]: with a threshold, present exactly where the
//! opacity reaches it; without, where it exceeds the sample's cutoff (stochastic
//! transparency, as corner opacities give). Visibility samples are shared by both
//! shading modes, so cutouts are identical in regular and undersampled renders.
//!
//! Shadow rays see a cutout as its camera does: a crossing blocks the light where
//! the cutout is present ([`TriangleCoverage::blocks`]). Partial opacity without a
//! threshold (per vertex or from a texture) is opaque to shadow rays, as it was
//! before cutouts existed.

use glam::{Vec2, Vec3};
use streak_scene::{Input, Material, Mesh, Scene, TextureInput};

/// What decides the coverage of one mesh's triangles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct MeshCoverage<'s> {
    material: &'s Material,
    /// Per vertex (the first component).
    opacity: Option<&'s [Vec3]>,
    /// The texture the material's opacity reads, with the mesh's `st` per vertex.
    texture: Option<(&'s TextureInput, &'s [Vec3])>,
}

impl<'s> MeshCoverage<'s> {
    /// `None` when the corner opacities (or nothing: opaque) decide: no texture
    /// gives the opacity and the material is no cutout.
    pub fn of(scene: &'s Scene, mesh: &'s Mesh) -> Option<Self> {
        let material = scene.materials.get(mesh.material)?;
        let input = |kind: Input| mesh.inputs.iter().find(|i| i.input == kind).map(|i| i.values.as_slice());
        let opacity = input(Input::Opacity);
        let textures = scene.textures.get(mesh.material).map_or(&[][..], Vec::as_slice);
        let texture = textures.iter().rev().find(|t| t.input == Input::Opacity).zip(input(Input::St));
        (texture.is_some() || (material.is_cutout() && opacity.is_some())).then_some(Self {
            material,
            opacity,
            texture,
        })
    }

    pub fn is_cutout(&self) -> bool {
        self.material.is_cutout()
    }

    /// The coverage of the triangle of mesh vertices `vertices`, its texture looked
    /// up over `footprint` (st units).
    pub fn triangle(&self, vertices: [u32; 3], footprint: f32) -> TriangleCoverage<'s> {
        let at = |values: &[Vec3]| vertices.map(|v| values.get(v as usize).copied().unwrap_or(Vec3::ONE));
        TriangleCoverage {
            material: self.material,
            opacity: self.opacity.map(|o| at(o).map(|v| v.x)),
            texture: self.texture.map(|(t, st)| (t, at(st).map(Vec3::truncate))),
            footprint,
        }
    }

    /// The `st` of the triangle's corners, when a texture gives the opacity.
    pub fn st(&self, vertices: [u32; 3]) -> Option<[Vec2; 3]> {
        self.texture.map(|(_, st)| vertices.map(|v| st.get(v as usize).map_or(Vec2::ZERO, |s| s.truncate())))
    }
}

/// The coverage of one triangle (see [`MeshCoverage::triangle`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct TriangleCoverage<'s> {
    material: &'s Material,
    opacity: Option<[f32; 3]>,
    texture: Option<(&'s TextureInput, [Vec2; 3])>,
    footprint: f32,
}

impl TriangleCoverage<'_> {
    /// The opacity at barycentrics `b`: the texture's where one gives it (textures
    /// override primvars, as in shading), else the corners', else 1.
    pub fn opacity(&self, b: Vec3) -> f32 {
        match (&self.texture, &self.opacity) {
            (Some((t, st)), _) => t.value(st[0] * b.x + st[1] * b.y + st[2] * b.z, self.footprint).x,
            (None, Some(o)) => o[0] * b.x + o[1] * b.y + o[2] * b.z,
            (None, None) => 1.0,
        }
    }

    /// Whether a sample whose opacity cutoff is `cutoff` sees the triangle at `b`.
    pub fn covers(&self, b: Vec3, cutoff: f32) -> bool {
        self.material.covers(self.opacity(b), cutoff)
    }

    /// Whether a shadow ray crossing the triangle at `b` is blocked: where a cutout
    /// is present; everywhere for partial opacity without a threshold.
    pub fn blocks(&self, b: Vec3) -> bool {
        !self.material.is_cutout() || self.material.covers(self.opacity(b), 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_threshold_makes_opacity_binary_and_without_one_it_is_stochastic() {
        let cutout = Material { opacity_threshold: 0.5, ..Material::default() };
        let plain = Material::default();
        fn corners(material: &Material) -> TriangleCoverage<'_> {
            TriangleCoverage { material, opacity: Some([0.0, 1.0, 0.0]), texture: None, footprint: 0.0 }
        }
        // Opacity 0.4 and 0.6 at two points.
        let (low, high) = (Vec3::new(0.6, 0.4, 0.0), Vec3::new(0.4, 0.6, 0.0));
        let c = corners(&cutout);
        for cutoff in [0.0, 0.3, 0.55, 0.99] {
            assert!(!c.covers(low, cutoff) && c.covers(high, cutoff), "cutoff {cutoff}");
        }
        assert!(!c.blocks(low) && c.blocks(high));
        // Exactly at the threshold: present (opacity >= threshold).
        assert!(c.covers(Vec3::new(0.5, 0.5, 0.0), 0.99));
        let p = corners(&plain);
        assert!(p.covers(low, 0.3) && !p.covers(low, 0.5) && p.covers(high, 0.55) && !p.covers(high, 0.7));
        assert!(p.blocks(low), "partial opacity is opaque to shadow rays");
    }
}
