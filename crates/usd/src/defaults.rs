//! The schema fallbacks: the value of every attribute streak reads when a stage leaves
//! it unauthored (openusd 0.6 returns `None` for those; it knows no schema
//! fallbacks). One table, from the schema documentation (the `schema.usda` files of
//! OpenUSD 24.x: `usdGeom`, `usdLux`, `usdRender`, and the UsdPreviewSurface
//! specification, <https://openusd.org/release/spec_usdpreviewsurface.html>), used by
//! every reader in this crate.
//!
//! Values streak chooses itself where a schema has none (a curve width, the image
//! size when no RenderSettings exist) are marked *streak*.

/// Stage metadata (`SdfLayer` / `UsdStage`).
pub mod stage {
    pub const START_TIME_CODE: f64 = 0.0;
    pub const TIME_CODES_PER_SECOND: f64 = 24.0;
    pub const UP_AXIS: &str = "Y";
}

/// `UsdGeomImageable`, `UsdGeomPrimvar` and `UsdGeomMotionAPI`.
pub mod imageable {
    pub const VISIBILITY: &str = "inherited";
    pub const PURPOSE: &str = "default";
    /// A primvar without `interpolation` metadata.
    pub const INTERPOLATION: &str = "constant";
    /// `motion:blurScale`.
    pub const BLUR_SCALE: f64 = 1.0;
}

/// `UsdGeomMesh`.
pub mod mesh {
    pub const ORIENTATION: &str = "rightHanded";
    pub const SUBDIVISION_SCHEME: &str = "catmullClark";
    pub const INTERPOLATE_BOUNDARY: &str = "edgeAndCorner";
    pub const FACE_VARYING_LINEAR_INTERPOLATION: &str = "cornersPlus1";
    pub const TRIANGLE_SUBDIVISION_RULE: &str = "catmullClark";
    /// `normals` (and `primvars:normals`) without `interpolation` metadata: the
    /// schema declares `normals` with vertex interpolation.
    pub const NORMALS_INTERPOLATION: &str = "vertex";
}

/// `UsdGeomBasisCurves`.
pub mod curves {
    pub const TYPE: &str = "cubic";
    pub const BASIS: &str = "bezier";
    pub const WRAP: &str = "nonperiodic";
    /// `widths` has no fallback in the schema; *streak* draws unauthored widths this
    /// wide (with a warning).
    pub const WIDTH: f32 = 0.01;
    /// `widths` and `normals` without `interpolation` metadata: the schema declares
    /// both with vertex interpolation.
    pub const WIDTHS_INTERPOLATION: &str = "vertex";
}

/// `UsdGeomCamera`.
pub mod camera {
    pub const PROJECTION: &str = "perspective";
    pub const FOCAL_LENGTH: f32 = 50.0;
    pub const HORIZONTAL_APERTURE: f32 = 20.955;
    pub const VERTICAL_APERTURE: f32 = 15.2908;
    pub const HORIZONTAL_APERTURE_OFFSET: f32 = 0.0;
    pub const VERTICAL_APERTURE_OFFSET: f32 = 0.0;
    pub const CLIPPING_RANGE: [f32; 2] = [1.0, 1_000_000.0];
    pub const SHUTTER_OPEN: f64 = 0.0;
    pub const SHUTTER_CLOSE: f64 = 0.0;
}

/// `UsdLuxLightAPI`, `UsdLuxShadowAPI` and the light types (`UsdLuxDistantLight`,
/// `SphereLight`, `RectLight`, `DiskLight`, `CylinderLight`, `DomeLight`).
pub mod light {
    pub const INTENSITY: f32 = 1.0;
    /// `UsdLuxDistantLight` overrides the intensity fallback (sunlight).
    pub const DISTANT_INTENSITY: f32 = 50_000.0;
    pub const EXPOSURE: f32 = 0.0;
    pub const COLOR: [f32; 3] = [1.0, 1.0, 1.0];
    pub const NORMALIZE: bool = false;
    pub const ENABLE_COLOR_TEMPERATURE: bool = false;
    pub const SHADOW_ENABLE: bool = true;
    pub const SPHERE_RADIUS: f32 = 0.5;
    pub const TREAT_AS_POINT: bool = false;
    /// `colorTemperature`, in kelvin (used when `enableColorTemperature` is on).
    pub const COLOR_TEMPERATURE: f32 = 6500.0;
    /// `UsdLuxDistantLight` `angle`, in degrees (the sun's angular diameter).
    pub const DISTANT_ANGLE: f32 = 0.53;
    pub const RECT_WIDTH: f32 = 1.0;
    pub const RECT_HEIGHT: f32 = 1.0;
    pub const DISK_RADIUS: f32 = 0.5;
    pub const CYLINDER_LENGTH: f32 = 1.0;
    pub const CYLINDER_RADIUS: f32 = 0.5;
}

/// The `UsdPreviewSurface` shader's inputs.
pub mod preview_surface {
    pub const DIFFUSE_COLOR: [f32; 3] = [0.18, 0.18, 0.18];
    pub const EMISSIVE_COLOR: [f32; 3] = [0.0, 0.0, 0.0];
    pub const USE_SPECULAR_WORKFLOW: i32 = 0;
    pub const SPECULAR_COLOR: [f32; 3] = [0.0, 0.0, 0.0];
    pub const METALLIC: f32 = 0.0;
    pub const ROUGHNESS: f32 = 0.5;
    pub const CLEARCOAT: f32 = 0.0;
    pub const CLEARCOAT_ROUGHNESS: f32 = 0.01;
    pub const IOR: f32 = 1.5;
    pub const OPACITY: f32 = 1.0;
    pub const OPACITY_THRESHOLD: f32 = 0.0;
    /// Tangent space: the interpolated normal, unperturbed.
    pub const NORMAL: [f32; 3] = [0.0, 0.0, 1.0];
}

/// `UsdPrimvarReader_float`, `_float2`, `_float3`, `_float4`: `inputs:fallback` is
/// zero in every component.
/// UsdUVTexture (UsdPreviewSurface specification, "Texture Reader").
pub mod uv_texture {
    pub const SCALE: [f32; 4] = [1.0, 1.0, 1.0, 1.0];
    pub const BIAS: [f32; 4] = [0.0, 0.0, 0.0, 0.0];
    pub const FALLBACK: [f32; 4] = [0.0, 0.0, 0.0, 1.0];
    pub const WRAP: &str = "useMetadata";
    pub const SOURCE_COLOR_SPACE: &str = "auto";
}

pub mod primvar_reader {
    pub const FALLBACK: [f32; 4] = [0.0; 4];
}

/// `UsdRenderSettingsBase` and `UsdRenderSettings`.
pub mod render_settings {
    /// The schema's `resolution` fallback is (2048, 1080); *streak* renders
    /// 640x480 when no RenderSettings prim exists or it leaves `resolution`
    /// unauthored (the command line's documented default).
    pub const RESOLUTION: [u32; 2] = [640, 480];
    pub const PIXEL_ASPECT_RATIO: f32 = 1.0;
    pub const ASPECT_RATIO_CONFORM_POLICY: &str = "expandAperture";
    pub const DISABLE_MOTION_BLUR: bool = false;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scene_types_defaults_are_the_schema_fallbacks() {
        let c = streak_scene::Camera::default();
        assert_eq!(c.focal_length, camera::FOCAL_LENGTH);
        assert_eq!(
            [c.horizontal_aperture, c.vertical_aperture],
            [camera::HORIZONTAL_APERTURE, camera::VERTICAL_APERTURE]
        );
        assert_eq!(c.clipping_range, camera::CLIPPING_RANGE);
        assert_eq!([c.shutter_open, c.shutter_close], [camera::SHUTTER_OPEN, camera::SHUTTER_CLOSE]);
        assert_eq!(c.projection, streak_scene::ProjectionMode::Perspective);
        let m = streak_scene::Material::default();
        assert_eq!(m.diffuse.to_array(), preview_surface::DIFFUSE_COLOR);
        assert_eq!(m.specular.to_array(), preview_surface::SPECULAR_COLOR);
        assert_eq!(m.emissive.to_array(), preview_surface::EMISSIVE_COLOR);
        assert_eq!(m.roughness, preview_surface::ROUGHNESS);
        assert_eq!(
            (m.clearcoat, m.clearcoat_roughness),
            (preview_surface::CLEARCOAT, preview_surface::CLEARCOAT_ROUGHNESS)
        );
        let s = streak_scene::Scene::default();
        assert_eq!(s.pixel_aspect_ratio, render_settings::PIXEL_ASPECT_RATIO);
        assert_eq!(
            streak_scene::ConformPolicy::from_token(render_settings::ASPECT_RATIO_CONFORM_POLICY),
            Some(s.aspect_ratio_conform_policy)
        );
        assert_eq!(s.time_codes_per_second, stage::TIME_CODES_PER_SECOND);
    }
}
