//! `material:binding` → `Material` → `UsdPreviewSurface` → [`Material`].

use crate::attr::{Attr, Ctx};
use crate::values;
use glam::Vec3;
use openusd::schemas::shade;
use openusd::sdf::{self, Value};
use openusd::usd::{Prim, SchemaBase, Stage};
use std::collections::HashMap;
use streak_scene::{Input, Material, Model};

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
            Some(path) => read_material(ctx, stage, path, frame, warnings)?,
            None => None,
        };
        let (mut primvars, mut opacity) = (Vec::new(), 1.0);
        if let Some((_, p, o)) = &mut material {
            primvars = std::mem::take(p);
            opacity = *o;
        }
        let mut material = material.map(|(m, _, _)| m);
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

/// Reads a Material prim's UsdPreviewSurface, the inputs primvar readers drive and
/// its opacity;
/// `None` (with a warning) when there is no usable one.
fn read_material(
    ctx: &Ctx,
    stage: &Stage,
    path: &sdf::Path,
    frame: f64,
    warnings: &mut Vec<String>,
) -> Result<Option<(Material, Vec<PrimvarInput>, f32)>, crate::UsdError> {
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
    let read = Inputs { ctx, stage, prim: &prim, path: &shader_path, frame, primvars: std::cell::RefCell::default() };
    let mut diffuse =
        read.color("diffuseColor", Input::Diffuse, Vec3::from_array(fallback::DIFFUSE_COLOR), warnings)?;
    let emissive =
        read.color("emissiveColor", Input::Emissive, Vec3::from_array(fallback::EMISSIVE_COLOR), warnings)?;
    let roughness = read.scalar("roughness", Some(Input::Roughness), fallback::ROUGHNESS, warnings)?.clamp(0.0, 1.0);
    let workflow = read.scalar("useSpecularWorkflow", None, fallback::USE_SPECULAR_WORKFLOW as f32, warnings)?;
    let specular_workflow = workflow != 0.0;
    let specular_authored = read.is_authored("specularColor")?;
    let mut specular =
        read.color("specularColor", Input::Specular, Vec3::from_array(fallback::SPECULAR_COLOR), warnings)?;
    if !specular_workflow && !specular_authored && read.is_authored("metallic")? {
        // Metallic workflow: the dielectric's F0 from `ior` (4 % at the fallback 1.5),
        // tinted by the base colour as it becomes metal. (Without `metallic` or
        // `specularColor` authored the surface stays Lambertian, as before.)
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
    let primvars = read.primvars.into_inner();
    let material =
        Material { model: Model::Surface, diffuse, specular, roughness, emissive, clearcoat, clearcoat_roughness };
    Ok(Some((material, primvars, opacity)))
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
    /// The inputs found connected to primvar readers so far.
    primvars: std::cell::RefCell<Vec<PrimvarInput>>,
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

    fn is_authored(&self, base: &str) -> Result<bool, crate::UsdError> {
        Ok(!matches!(self.resolve(base)?, Source::None))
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
                        primvars: std::cell::RefCell::default(),
                        ..*self
                    };
                    let varname = match reader.resolve("varname")? {
                        Source::Value(v) => values::token(&v).unwrap_or_default().to_owned(),
                        _ => String::new(),
                    };
                    let fallback = Attr::new(self.ctx, &source_prim, &source_path, "inputs:fallback").at(self.frame)?;
                    return Ok(Source::Primvar { varname, fallback, reader: source_path });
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
}
