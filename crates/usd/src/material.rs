//! `material:binding` → `Material` → `UsdPreviewSurface` → [`Material`].

use crate::attr::{Attr, Ctx};
use crate::values;
use glam::Vec3;
use openusd::schemas::shade;
use openusd::sdf::{self, Value};
use openusd::usd::{Prim, SchemaBase, Stage};
use std::cell::RefCell;
use std::collections::HashMap;
use std::sync::Arc;
use streak_scene::{Input, Material, Model, TextureInput};
use streak_shade::texture::{Texture, Transform2d, Wrap};

/// A material input driven by a `UsdPrimvarReader_*`: the gprim's primvar
/// `varname`, where it has one; the material holds the reader's fallback for gprims
/// without it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PrimvarInput {
    pub input: Input,
    pub varname: String,
}

/// How many connections an input is followed through before giving up (cycles).
const MAX_HOPS: usize = 8;

/// The scene's materials, deduplicated by (prim path, hair): index 0 is the default
/// surface material for unbound meshes.
#[derive(Debug)]
pub(crate) struct Materials {
    pub list: Vec<Material>,
    /// Per material, the inputs its primvar readers drive (none for the default).
    pub primvars: Vec<Vec<PrimvarInput>>,
    /// Per material, its UsdPreviewSurface `opacity` (or its reader's fallback).
    pub opacity: Vec<f32>,
    /// Per material, the inputs it reads from textures.
    pub textures: Vec<Vec<TextureInput>>,
    /// Textures read so far, by file, colour space and wrap modes.
    cache: RefCell<HashMap<TextureKey, Arc<Texture>>>,
    /// Material prim paths in the order they were first bound.
    pub paths: Vec<String>,
    index: HashMap<(String, bool), usize>,
}

impl Materials {
    pub fn new() -> Self {
        Self {
            list: vec![Material::default()],
            primvars: vec![Vec::new()],
            opacity: vec![1.0],
            textures: vec![Vec::new()],
            cache: RefCell::default(),
            paths: Vec::new(),
            index: HashMap::new(),
        }
    }

    /// The material index for a gprim at `prim_path`: its nearest `material:binding`
    /// (on the prim or an ancestor), or the default. Curves (`hair`) get the
    /// Kajiya-Kay model, also when unbound.
    pub fn bound(
        &mut self,
        ctx: &Ctx,
        stage: &Stage,
        prim_path: &sdf::Path,
        frame: f64,
        hair: bool,
        warnings: &mut Vec<String>,
    ) -> Result<usize, crate::UsdError> {
        let target = binding(ctx, stage, prim_path)?;
        let key = (target.as_ref().map(|p| p.as_str().to_owned()).unwrap_or_default(), hair);
        if let Some(&i) = self.index.get(&key) {
            return Ok(i);
        }
        let mut material = match &target {
            Some(path) => read_material(ctx, stage, path, frame, &self.cache, warnings)?,
            None => None,
        };
        let (mut primvars, mut opacity, mut textures) = (Vec::new(), 1.0, Vec::new());
        if let Some(read) = &mut material {
            primvars = std::mem::take(&mut read.primvars);
            opacity = read.opacity;
            textures = std::mem::take(&mut read.textures);
        }
        let mut material = material.map(|read| read.material);
        if target.is_some() && material.is_none() && !hair {
            // Bound to something unusable: share the default.
            self.index.insert(key, 0);
            return Ok(0);
        }
        if hair {
            let m = material.get_or_insert_with(Material::default);
            m.model = Model::Hair;
        }
        let Some(material) = material else {
            return Ok(0);
        };
        if let Some(path) = &target
            && !self.paths.iter().any(|p| p == path.as_str())
        {
            self.paths.push(path.as_str().to_owned());
        }
        self.list.push(material);
        self.primvars.push(primvars);
        self.opacity.push(opacity);
        self.textures.push(textures);
        let i = self.list.len() - 1;
        self.index.insert(key, i);
        Ok(i)
    }
}

/// The nearest all-purpose `material:binding` target on `prim` or an ancestor.
/// (`bindMaterialAs = "strongerThanDescendants"`, collection bindings and purpose
/// bindings are not read.)
pub(crate) fn binding(ctx: &Ctx, stage: &Stage, prim: &sdf::Path) -> Result<Option<sdf::Path>, crate::UsdError> {
    let mut path = Some(prim.clone());
    while let Some(p) = path {
        if p.is_abs_root() || p.is_empty() {
            break;
        }
        let rel = stage.prim(p.clone()).relationship("material:binding");
        let targets = rel.targets().map_err(|e| ctx.usd(p.as_str(), "material:binding", &e))?;
        if let Some(t) = targets.into_iter().next() {
            return Ok(Some(t.prim_path()));
        }
        path = p.parent();
    }
    Ok(None)
}

/// What a Material prim gives: its UsdPreviewSurface, the inputs primvar readers and
/// textures drive, and its opacity.
struct ReadMaterial {
    material: Material,
    primvars: Vec<PrimvarInput>,
    textures: Vec<TextureInput>,
    opacity: f32,
}

type TextureKey = (std::path::PathBuf, crate::texture::ColorSpace, [Wrap; 2]);

/// Reads a Material prim's UsdPreviewSurface; `None` (with a warning) when there is
/// no usable one.
fn read_material(
    ctx: &Ctx,
    stage: &Stage,
    path: &sdf::Path,
    frame: f64,
    cache: &RefCell<HashMap<TextureKey, Arc<Texture>>>,
    warnings: &mut Vec<String>,
) -> Result<Option<ReadMaterial>, crate::UsdError> {
    let p = path.as_str();
    let Some(material) = shade::Material::get(stage, path.clone()).map_err(|e| ctx.usd(p, "material:binding", &e))?
    else {
        warnings.push(format!("{p}: bound by material:binding but not a Material prim; using the default material"));
        return Ok(None);
    };
    let Some(shader) = surface_shader(ctx, stage, &material)? else {
        warnings.push(format!("{p}: outputs:surface is not connected to a shader; using the default material"));
        return Ok(None);
    };
    let shader_path = shader.path().as_str().to_owned();
    let id = shader.id().map_err(|e| ctx.usd(&shader_path, "info:id", &e))?;
    if id.as_deref() != Some("UsdPreviewSurface") {
        warnings.push(format!(
            "{shader_path}: info:id {} is not UsdPreviewSurface; using the default material",
            id.as_deref().unwrap_or("(none)")
        ));
        return Ok(None);
    }
    let prim = shader.prim().clone();
    use crate::defaults::preview_surface as fallback;
    let read = Inputs {
        ctx,
        stage,
        prim: &prim,
        path: &shader_path,
        frame,
        primvars: RefCell::default(),
        textures: RefCell::default(),
        cache,
        warnings: RefCell::default(),
    };
    let mut diffuse =
        read.color("diffuseColor", Input::Diffuse, Vec3::from_array(fallback::DIFFUSE_COLOR), warnings)?;
    let emissive =
        read.color("emissiveColor", Input::Emissive, Vec3::from_array(fallback::EMISSIVE_COLOR), warnings)?;
    let roughness = read.scalar("roughness", Some(Input::Roughness), fallback::ROUGHNESS, warnings)?.clamp(0.0, 1.0);
    let workflow = read.scalar("useSpecularWorkflow", None, fallback::USE_SPECULAR_WORKFLOW as f32, warnings)?;
    // The schema's two workflows: `useSpecularWorkflow` 1 reads `specularColor` (and
    // not `metallic`), 0 (the fallback) reads `metallic` and `ior` (and not
    // `specularColor`), so an unauthored surface has the metallic workflow's 4%
    // dielectric lobe.
    let mut specular = Vec3::from_array(fallback::SPECULAR_COLOR);
    if workflow != 0.0 {
        specular = read.color("specularColor", Input::Specular, specular, warnings)?;
    } else {
        // The dielectric's F0 from `ior` (4 % at the fallback 1.5), tinted by the
        // base colour as the surface becomes metal.
        let metallic = read.scalar("metallic", Some(Input::Metallic), fallback::METALLIC, warnings)?.clamp(0.0, 1.0);
        let ior = read.scalar("ior", None, fallback::IOR, warnings)?;
        let f0 = streak_shade::bsdf::dielectric_f0(if ior.is_finite() && ior >= 1.0 { ior } else { fallback::IOR });
        specular = Vec3::splat(f0).lerp(diffuse, metallic);
        diffuse *= 1.0 - metallic;
    }
    let clearcoat = read.scalar("clearcoat", None, fallback::CLEARCOAT, warnings)?.clamp(0.0, 1.0);
    let clearcoat_roughness =
        read.scalar("clearcoatRoughness", None, fallback::CLEARCOAT_ROUGHNESS, warnings)?.clamp(0.0, 1.0);
    let opacity = read.scalar("opacity", Some(Input::Opacity), fallback::OPACITY, warnings)?.clamp(0.0, 1.0);
    // opacityThreshold: "a value of 0.0 indicates that no masking is applied to the
    // opacity input, while a value greater than 0.0 indicates that rendering of the
    // surface is limited to the areas where the opacity is greater [or equal to]
    // that value" (UsdPreviewSurface specification). streak makes those areas
    // wholly present (a cutout, as masked materials render: see
    // streak_render's coverage module). A threshold is a fraction of opacity: values
    // outside [0, 1] are clamped, with a warning (a non-finite one is an error, as
    // for every input).
    let threshold = read.scalar("opacityThreshold", None, fallback::OPACITY_THRESHOLD, warnings)?;
    let opacity_threshold = threshold.clamp(0.0, 1.0);
    if opacity_threshold != threshold {
        warnings.push(format!(
            "{shader_path}: inputs:opacityThreshold {threshold} is outside [0, 1]; using {opacity_threshold}"
        ));
    }
    // normal: "Expects normal in tangent space [(-1,-1,-1), (1,1,1)]" (the
    // specification, which leaves the texture reader to scale and bias: usually a
    // UsdUVTexture with scale 2 and bias -1). The specification names no tangent
    // basis; streak takes the common one (MikkTSpace's, glTF's): x along increasing
    // s, y along increasing t, z the surface normal (streak_shade::normal_mapped).
    let normal = read.color("normal", Input::Normal, Vec3::from_array(fallback::NORMAL), warnings)?;
    warnings.append(&mut read.warnings.borrow_mut());
    let primvars = read.primvars.into_inner();
    let textures = read.textures.into_inner();
    let material = Material {
        model: Model::Surface,
        diffuse,
        specular,
        roughness,
        emissive,
        clearcoat,
        clearcoat_roughness,
        normal,
        opacity_threshold,
    };
    Ok(Some(ReadMaterial { material, primvars, textures, opacity }))
}

/// The shader behind a Material's surface terminal: the universal `outputs:surface`,
/// else a render-context one (`outputs:<context>:surface`, sorted), followed through
/// NodeGraph outputs.
fn surface_shader(
    ctx: &Ctx,
    stage: &Stage,
    material: &shade::Material,
) -> Result<Option<shade::Shader>, crate::UsdError> {
    let path = material.path().as_str().to_owned();
    let mut terminals = vec!["outputs:surface".to_owned()];
    let mut contexts: Vec<String> = material
        .prim()
        .property_names()
        .map_err(|e| ctx.usd(&path, "outputs:surface", &e))?
        .into_iter()
        .map(|t| t.as_str().to_owned())
        .filter(|n| {
            n.strip_prefix("outputs:")
                .and_then(|rest| rest.strip_suffix(":surface"))
                .is_some_and(|c| !c.is_empty() && !c.contains(':'))
        })
        .collect();
    contexts.sort();
    terminals.extend(contexts);
    for terminal in terminals {
        let mut attr = material.prim().attribute(terminal.as_str());
        let mut attr_path = path.clone();
        for _ in 0..MAX_HOPS {
            let sources = attr.connections().map_err(|e| ctx.usd(&attr_path, &terminal, &e))?;
            let Some(source) = sources.into_iter().next() else { break };
            if let Some(shader) =
                shade::Shader::get(stage, source.prim_path()).map_err(|e| ctx.usd(source.as_str(), "info:id", &e))?
            {
                return Ok(Some(shader));
            }
            attr_path = source.as_str().to_owned();
            attr = stage.attribute(source);
        }
    }
    Ok(None)
}

/// A shader's `inputs:*`, read at the frame, following connections.
struct Inputs<'a> {
    ctx: &'a Ctx,
    stage: &'a Stage,
    prim: &'a Prim,
    path: &'a str,
    frame: f64,
    /// The inputs found connected to primvar readers so far (and the texture
    /// coordinates textures read, as [`Input::St`]).
    primvars: RefCell<Vec<PrimvarInput>>,
    /// The inputs found connected to textures so far.
    textures: RefCell<Vec<TextureInput>>,
    cache: &'a RefCell<HashMap<TextureKey, Arc<Texture>>>,
    /// Warnings found while following connections.
    warnings: RefCell<Vec<String>>,
}

enum Source {
    Value(Value),
    /// Connected to another shader (a texture, a primvar reader): what it is, and the
    /// constant to use instead.
    Shader {
        what: String,
        fallback: Option<Value>,
        channel: usize,
    },
    /// Connected to a `UsdPrimvarReader_*` reading `varname`, whose fallback is
    /// `fallback`.
    Primvar {
        varname: String,
        fallback: Option<Value>,
        reader: String,
    },
    /// Connected to a UsdUVTexture read through output `channel` (`None`: `rgb`).
    /// `read`: the texture looked up at the primvar named (`input` still to be set),
    /// when it could be read and `st` is a primvar; `constant` is the value where a
    /// gprim has no such primvar (the fallback), or everywhere otherwise.
    Texture {
        read: Option<(TextureInput, String)>,
        constant: glam::Vec4,
        channel: Option<usize>,
    },
    None,
}

impl Inputs<'_> {
    fn fallback_error(&self, reader: &str, v: &Value) -> crate::UsdError {
        self.ctx.invalid(
            reader,
            "inputs:fallback",
            format!("expected a finite number or vector, got {}", values::kind(v)),
        )
    }

    /// Follows `inputs:<base>` through connections to a value or a texture.
    fn resolve(&self, base: &str) -> Result<Source, crate::UsdError> {
        let name = format!("inputs:{base}");
        let mut prim = self.prim.clone();
        let mut attr_name = name.clone();
        for _ in 0..MAX_HOPS {
            let prim_path = prim.path().as_str().to_owned();
            let attr = Attr::new(self.ctx, &prim, &prim_path, &attr_name);
            let sources = attr.attr.connections().map_err(|e| self.ctx.usd(&prim_path, &attr_name, &e))?;
            let Some(source) = sources.into_iter().next() else {
                return Ok(attr.at(self.frame)?.map_or(Source::None, Source::Value));
            };
            let source_prim = self.stage.prim(source.prim_path());
            let source_path = source_prim.path().as_str().to_owned();
            if let Some(tex) = shade::Shader::get(self.stage, source.prim_path())
                .map_err(|e| self.ctx.usd(&source_path, "info:id", &e))?
            {
                // The value authored on the connected input itself, else the
                // shader's `inputs:fallback` (UsdUVTexture, UsdPrimvarReader_*).
                let authored = attr.at(self.frame)?;
                let fallback = match authored {
                    Some(v) => Some(v),
                    None => Attr::new(self.ctx, &source_prim, &source_path, "inputs:fallback").at(self.frame)?,
                };
                let id = tex.id().map_err(|e| self.ctx.usd(&source_path, "info:id", &e))?.unwrap_or_default();
                if id.starts_with("UsdPrimvarReader_") {
                    let reader = Inputs {
                        prim: &source_prim,
                        path: &source_path,
                        primvars: RefCell::default(),
                        textures: RefCell::default(),
                        warnings: RefCell::default(),
                        ..*self
                    };
                    let varname = match reader.resolve("varname")? {
                        Source::Value(v) => values::token(&v).unwrap_or_default().to_owned(),
                        _ => String::new(),
                    };
                    let fallback = Attr::new(self.ctx, &source_prim, &source_path, "inputs:fallback").at(self.frame)?;
                    return Ok(Source::Primvar { varname, fallback, reader: source_path });
                }
                if id == "UsdUVTexture"
                    && let Some(texture) =
                        self.uv_texture(&source_prim, &source_path, source.split_property().map(|(_, n)| n))?
                {
                    return Ok(texture);
                }
                let what = if id == "UsdUVTexture" {
                    let file = Attr::new(self.ctx, &source_prim, &source_path, "inputs:file")
                        .at(self.frame)?
                        .and_then(|v| match v {
                            Value::AssetPath(a) => Some(a.as_str().to_owned()),
                            other => values::token(&other).map(str::to_owned),
                        })
                        .unwrap_or_default();
                    format!("a texture ({file})")
                } else {
                    format!("a {id} shader ({source_path})")
                };
                // Which component a scalar input reads: `outputs:g` is the second.
                let channel = match source.split_property().map(|(_, n)| n) {
                    Some("outputs:g") => 1,
                    Some("outputs:b") => 2,
                    Some("outputs:a") => 3,
                    _ => 0,
                };
                return Ok(Source::Shader { what, fallback, channel });
            }
            // A connection to another input or output (a Material or NodeGraph
            // interface): follow it.
            let Some((_, source_attr)) = source.split_property() else {
                return Ok(Source::None);
            };
            attr_name = source_attr.to_owned();
            prim = source_prim;
        }
        Ok(Source::None)
    }

    fn color(
        &self,
        base: &str,
        input: Input,
        default: Vec3,
        warnings: &mut Vec<String>,
    ) -> Result<Vec3, crate::UsdError> {
        let value = match self.resolve(base)? {
            Source::None => return Ok(default),
            Source::Value(v) => v,
            Source::Primvar { varname, fallback, reader } => {
                let zero = crate::defaults::primvar_reader::FALLBACK;
                let used = match fallback.as_ref() {
                    None => Vec3::new(zero[0], zero[1], zero[2]),
                    Some(v) => match values::primvar_values(v).and_then(|a| a.first().copied()) {
                        Some(c) if c.is_finite() => c,
                        _ => return Err(self.fallback_error(&reader, v)),
                    },
                };
                self.primvars.borrow_mut().push(PrimvarInput { input, varname });
                return Ok(used);
            }
            Source::Texture { read, constant, channel } => {
                return Ok(self.textured(input, read, constant, channel));
            }
            Source::Shader { what, fallback, .. } => {
                let used = fallback.as_ref().and_then(values::vec4_rgb).map_or(default, |c| c.as_vec3());
                warnings.push(format!(
                    "{}: inputs:{base} is connected to {what}, which is not supported; using {used}",
                    self.path
                ));
                return Ok(used);
            }
        };
        match values::vec3(&value) {
            Some(c) if c.is_finite() => Ok(c.as_vec3()),
            Some(_) => Err(self.ctx.invalid(self.path, &format!("inputs:{base}"), "colour is not finite")),
            None => Err(self.ctx.invalid(
                self.path,
                &format!("inputs:{base}"),
                format!("expected a colour, got {}", values::kind(&value)),
            )),
        }
    }

    fn scalar(
        &self,
        base: &str,
        input: Option<Input>,
        default: f32,
        warnings: &mut Vec<String>,
    ) -> Result<f32, crate::UsdError> {
        let value = match self.resolve(base)? {
            Source::None => return Ok(default),
            Source::Value(v) => v,
            Source::Primvar { varname, fallback, reader } => {
                let used = match fallback.as_ref() {
                    None => crate::defaults::primvar_reader::FALLBACK[0],
                    Some(v) => match values::scalar(v).or_else(|| values::component(v, 0)) {
                        Some(x) if x.is_finite() => x as f32,
                        _ => return Err(self.fallback_error(&reader, v)),
                    },
                };
                match input {
                    Some(input) => self.primvars.borrow_mut().push(PrimvarInput { input, varname }),
                    None => warnings.push(format!(
                        "{}: inputs:{base} is connected to a primvar reader, which is not supported there; using {used}",
                        self.path
                    )),
                }
                return Ok(used);
            }
            Source::Texture { read, constant, channel } => {
                return match input {
                    Some(input) => Ok(self.textured(input, read, constant, channel).x),
                    None => {
                        let used = constant.x;
                        warnings.push(format!(
                            "{}: inputs:{base} is connected to a texture, which is not supported there; using {used}",
                            self.path
                        ));
                        Ok(used)
                    }
                };
            }
            Source::Shader { what, fallback, channel } => {
                let used = fallback
                    .as_ref()
                    .and_then(|v| values::scalar(v).or_else(|| values::component(v, channel)))
                    .map_or(default, |x| x as f32);
                warnings.push(format!(
                    "{}: inputs:{base} is connected to {what}, which is not supported; using {used}",
                    self.path
                ));
                return Ok(used);
            }
        };
        match values::scalar(&value) {
            Some(x) if x.is_finite() => Ok(x as f32),
            Some(_) => Err(self.ctx.invalid(self.path, &format!("inputs:{base}"), "value is not finite")),
            None => Err(self.ctx.invalid(
                self.path,
                &format!("inputs:{base}"),
                format!("expected a number, got {}", values::kind(&value)),
            )),
        }
    }

    /// Records that `input` reads a texture at a primvar (when `read`), and returns
    /// the value to use where a gprim has no such primvar: `constant` through
    /// `channel`.
    fn textured(
        &self,
        input: Input,
        read: Option<(TextureInput, String)>,
        constant: glam::Vec4,
        channel: Option<usize>,
    ) -> Vec3 {
        let value = match channel {
            None => constant.truncate(),
            Some(c) => Vec3::splat(constant[c.min(3)]),
        };
        let Some((mut texture, varname)) = read else { return value };
        texture.input = input;
        self.textures.borrow_mut().push(texture.clone());
        let mut primvars = self.primvars.borrow_mut();
        match primvars.iter().find(|p| p.input == Input::St) {
            Some(first) if first.varname != varname => {
                // One set of texture coordinates per material: the first one read.
                drop(primvars);
                return value;
            }
            Some(_) => {}
            None => primvars.push(PrimvarInput { input: Input::St, varname }),
        }
        value
    }

    /// A UsdUVTexture at `prim` read through `output` (`outputs:rgb`, `r`, ...), or
    /// `None` when it cannot be used (a warning says why, and the caller falls back).
    fn uv_texture(&self, prim: &Prim, path: &str, output: Option<&str>) -> Result<Option<Source>, crate::UsdError> {
        let attr = |name: &str| Attr::new(self.ctx, prim, path, name.to_owned()).at(self.frame);
        let token = |name: &str| -> Result<Option<String>, crate::UsdError> {
            Ok(attr(name)?.as_ref().and_then(values::token).map(str::to_owned))
        };
        let vec4 = |name: &str, default: [f32; 4]| -> Result<glam::Vec4, crate::UsdError> {
            let Some(v) = attr(name)? else { return Ok(glam::Vec4::from_array(default)) };
            let c = |i| values::component(&v, i).map(|x| x as f32);
            match (c(0), c(1), c(2), c(3)) {
                (Some(x), Some(y), Some(z), Some(w))
                    if x.is_finite() && y.is_finite() && z.is_finite() && w.is_finite() =>
                {
                    Ok(glam::Vec4::new(x, y, z, w))
                }
                _ => Err(self.ctx.invalid(path, name, format!("expected a finite float4, got {}", values::kind(&v)))),
            }
        };
        use crate::defaults::uv_texture as fallback;
        let scale = vec4("inputs:scale", fallback::SCALE)?;
        let bias = vec4("inputs:bias", fallback::BIAS)?;
        // Where the texture cannot be read: the node's `inputs:fallback` (its schema
        // fallback, (0, 0, 0, 1), when unauthored), as Hydra's texture nodes do; the
        // value authored on the connected input is not read, a connection
        // overriding it.
        let fallback_value = vec4("inputs:fallback", fallback::FALLBACK)?;
        let wrap = |name: &str| -> Result<Wrap, crate::UsdError> {
            Ok(match token(name)?.as_deref().unwrap_or(fallback::WRAP) {
                "clamp" => Wrap::Clamp,
                "repeat" => Wrap::Repeat,
                "mirror" => Wrap::Mirror,
                // `useMetadata` without metadata in the file: black, as the spec says.
                "black" | "useMetadata" => Wrap::Black,
                other => {
                    return Err(self.ctx.invalid(
                        path,
                        name,
                        format!("{other} is not black, clamp, repeat, mirror or useMetadata"),
                    ));
                }
            })
        };
        let wraps = [wrap("inputs:wrapS")?, wrap("inputs:wrapT")?];
        let space = match token("inputs:sourceColorSpace")?.as_deref().unwrap_or(fallback::SOURCE_COLOR_SPACE) {
            "sRGB" => crate::texture::ColorSpace::Srgb,
            "raw" => crate::texture::ColorSpace::Raw,
            _ => crate::texture::ColorSpace::Auto,
        };
        let channel = match output {
            Some("outputs:r") => Some(0),
            Some("outputs:g") => Some(1),
            Some("outputs:b") => Some(2),
            Some("outputs:a") => Some(3),
            _ => None,
        };
        let (authored, resolved) = match attr("inputs:file")? {
            Some(Value::AssetPath(a)) => (a.as_str().to_owned(), a.resolved_path().map(str::to_owned)),
            Some(other) => (values::token(&other).unwrap_or_default().to_owned(), None),
            None => (String::new(), None),
        };
        let unread = Source::Texture { read: None, constant: fallback_value, channel };
        if authored.is_empty() {
            return Ok(Some(unread));
        }
        let file = crate::texture::resolve(std::path::Path::new(&self.ctx.file), &authored, resolved.as_deref());
        let key = (file.clone(), space, wraps);
        let cached = self.cache.borrow().get(&key).cloned();
        let texture = match cached {
            Some(t) => Some(t),
            None => match crate::texture::load_rgba(&file, space) {
                Ok(image) => {
                    let t = Texture::new(image.width, image.height, image.texels, wraps).map(Arc::new);
                    if let Some(t) = &t {
                        self.cache.borrow_mut().insert(key, t.clone());
                    }
                    t
                }
                Err(e) => {
                    // The fallback stands for a texture that cannot be read.
                    self.warn(format!(
                        "{path}: inputs:file: cannot read {} ({e}); using {fallback_value}",
                        file.display()
                    ));
                    None
                }
            },
        };
        let Some(texture) = texture else { return Ok(Some(unread)) };
        // inputs:st: a primvar reader, possibly through a UsdTransform2d.
        let (varname, transform, st) = self.texture_coordinates(prim, path)?;
        let input = TextureInput { input: Input::Diffuse, texture, channel, scale, bias, transform };
        Ok(Some(match varname {
            Some(varname) => Source::Texture { read: Some((input, varname)), constant: fallback_value, channel },
            None => {
                // A constant st: the texture's value there, everywhere.
                let at = input.texture.sample(transform.apply(st), 0.0) * scale + bias;
                Source::Texture { read: None, constant: at, channel }
            }
        }))
    }

    /// One warning per message (a texture read for several inputs fails once).
    fn warn(&self, message: String) {
        let mut warnings = self.warnings.borrow_mut();
        if !warnings.contains(&message) {
            warnings.push(message);
        }
    }

    /// What a UsdUVTexture's `inputs:st` reads: the primvar of a connected
    /// `UsdPrimvarReader_float2` (through a `UsdTransform2d`, whose transform is
    /// returned), or no primvar and the authored constant.
    fn texture_coordinates(
        &self,
        prim: &Prim,
        path: &str,
    ) -> Result<(Option<String>, Transform2d, glam::Vec2), crate::UsdError> {
        let mut transform = Transform2d::default();
        let mut prim = prim.clone();
        let mut input = "inputs:st".to_owned();
        for _ in 0..MAX_HOPS {
            let prim_path = prim.path().as_str().to_owned();
            let attr = Attr::new(self.ctx, &prim, &prim_path, input.clone());
            let sources = attr.attr.connections().map_err(|e| self.ctx.usd(&prim_path, &input, &e))?;
            let Some(source) = sources.into_iter().next() else {
                let st = attr.at(self.frame)?.as_ref().and_then(values::vec2).unwrap_or([0.0, 0.0]);
                return Ok((None, transform, glam::Vec2::new(st[0] as f32, st[1] as f32)));
            };
            let source_prim = self.stage.prim(source.prim_path());
            let source_path = source_prim.path().as_str().to_owned();
            let Some(shader) = shade::Shader::get(self.stage, source.prim_path())
                .map_err(|e| self.ctx.usd(&source_path, "info:id", &e))?
            else {
                // A NodeGraph or Material interface: follow it.
                let Some((_, name)) = source.split_property() else { break };
                input = name.to_owned();
                prim = source_prim;
                continue;
            };
            let id = shader.id().map_err(|e| self.ctx.usd(&source_path, "info:id", &e))?.unwrap_or_default();
            let value = |name: &str| Attr::new(self.ctx, &source_prim, &source_path, name.to_owned()).at(self.frame);
            match id.as_str() {
                "UsdTransform2d" => {
                    let v2 = |name: &str, d: [f32; 2]| -> Result<glam::Vec2, crate::UsdError> {
                        Ok(value(name)?
                            .as_ref()
                            .and_then(values::vec2)
                            .map_or(glam::Vec2::from_array(d), |v| glam::Vec2::new(v[0] as f32, v[1] as f32)))
                    };
                    let rotation = value("inputs:rotation")?.as_ref().and_then(values::scalar).unwrap_or(0.0) as f32;
                    // Transforms nest: the one nearer the texture applies last.
                    let inner = Transform2d {
                        scale: v2("inputs:scale", [1.0, 1.0])?,
                        rotation,
                        translation: v2("inputs:translation", [0.0, 0.0])?,
                    };
                    if transform != Transform2d::default() {
                        self.warn(format!("{path}: nested UsdTransform2d nodes: using the nearest one"));
                    } else {
                        transform = inner;
                    }
                    input = "inputs:in".to_owned();
                    prim = source_prim;
                }
                id if id.starts_with("UsdPrimvarReader_") => {
                    let varname =
                        value("inputs:varname")?.as_ref().and_then(values::token).unwrap_or_default().to_owned();
                    return Ok((Some(varname).filter(|v| !v.is_empty()), transform, glam::Vec2::ZERO));
                }
                other => {
                    self.warn(format!(
                        "{path}: inputs:st is connected to a {other} shader, which is not supported; using st = (0, 0)"
                    ));
                    break;
                }
            }
        }
        Ok((None, transform, glam::Vec2::ZERO))
    }
}
