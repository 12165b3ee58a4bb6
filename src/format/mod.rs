//! The RAY parser: text → element tree (quick-xml) → validated [`SceneDesc`].
//! Every rule of RAY-FORMAT.md is checked here; a broken file is refused as a whole
//! with one `FILE:LINE:COL: message`.

pub mod error;
pub mod xml;

use crate::sampling::SamplerKind;
use crate::scene::transform::Transform;
use crate::scene::*;
pub use error::LoadError;
use error::SourceText;
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use xml::{Attr, Element};

/// Larger files are refused before reading (a scene with a million inline triangles is
/// well under this; bigger geometry belongs in an OBJ model).
pub const MAX_FILE_BYTES: u64 = 256 << 20;
pub const MAX_SAMPLES: u32 = 65536;
pub const MAX_IMAGE_SIDE: u32 = 16384;
/// Recursion is done on the thread stack; deeper than this is refused.
pub const MAX_DEPTH: u32 = 64;

/// Reads and parses a RAY file.
pub fn load(path: &Path) -> Result<SceneDesc, LoadError> {
    let file_err = |message: String| LoadError::File {
        file: path.to_path_buf(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
    if meta.is_dir() {
        return Err(file_err("is a directory, not a RAY file".into()));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(file_err(format!(
            "file is {} bytes; the limit is {} bytes",
            meta.len(),
            MAX_FILE_BYTES
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
    parse_bytes(path, bytes)
}

/// Parses RAY text; `path` names it in messages and anchors relative file references.
pub fn parse_bytes(path: &Path, bytes: Vec<u8>) -> Result<SceneDesc, LoadError> {
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let valid = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let prefix = String::from_utf8_lossy(&bytes[..valid]).into_owned();
            let src = SourceText {
                path: path.to_path_buf(),
                text: prefix,
            };
            return Err(src.error_at(valid, "invalid UTF-8 in the file"));
        }
    };
    let src = SourceText {
        path: path.to_path_buf(),
        text,
    };
    let root = xml::parse_tree(&src).map_err(|(pos, msg)| src.error_at(pos, msg))?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Parser { src: &src, base }.scene(&root, path)
}

/// Parses RAY text held in memory.
pub fn parse_str(path: &Path, text: &str) -> Result<SceneDesc, LoadError> {
    parse_bytes(path, text.as_bytes().to_vec())
}

fn nearest<'a>(name: &str, valid: &[&'a str]) -> Option<&'a str> {
    valid
        .iter()
        .min_by_key(|v| strsim::levenshtein(&name.to_lowercase(), &v.to_lowercase()))
        .copied()
}

struct Parser<'s> {
    src: &'s SourceText,
    base: PathBuf,
}

type R<T> = Result<T, LoadError>;

const TRANSFORMS: [&str; 5] = ["Translate", "RotateX", "RotateY", "RotateZ", "Scale"];

impl<'s> Parser<'s> {
    fn err(&self, pos: usize, msg: impl Into<String>) -> LoadError {
        self.src.error_at(pos, msg)
    }

    fn loc(&self, pos: usize) -> Loc {
        let (line, col) = self.src.line_col(pos);
        Loc { line, col }
    }

    /// Refuses attributes outside `allowed`, naming the nearest valid one.
    fn check_attrs(&self, e: &Element, allowed: &[&str]) -> R<()> {
        for a in &e.attrs {
            if !allowed.contains(&a.name) {
                let hint = match nearest(a.name, allowed) {
                    Some(n) => format!(" (did you mean `{n}`?)"),
                    None => format!(" (<{}> takes no attributes)", e.name),
                };
                return Err(self.err(
                    a.pos,
                    format!("unknown attribute `{}` on <{}>{hint}", a.name, e.name),
                ));
            }
        }
        Ok(())
    }

    /// Refuses children outside `allowed`, naming the nearest valid one.
    fn check_children(&self, e: &Element, allowed: &[&str]) -> R<()> {
        for c in &e.children {
            if !allowed.contains(&c.name) {
                let hint = match nearest(c.name, allowed) {
                    Some(n) => format!(" (did you mean <{n}>?)"),
                    None => format!(" (<{}> has no child elements)", e.name),
                };
                return Err(self.err(
                    c.pos,
                    format!("unknown element <{}> in <{}>{hint}", c.name, e.name),
                ));
            }
        }
        Ok(())
    }

    /// The single child of that name, if any; a second one is an error.
    fn at_most_one<'e, 'a>(&self, e: &'e Element<'a>, name: &str) -> R<Option<&'e Element<'a>>> {
        let mut found: Option<&Element> = None;
        for c in e.children.iter().filter(|c| c.name == name) {
            if found.is_some() {
                return Err(self.err(c.pos, format!("<{}> may hold only one <{name}>", e.name)));
            }
            found = Some(c);
        }
        Ok(found)
    }

    fn attr<'e, 'a>(&self, e: &'e Element<'a>, name: &str) -> Option<&'e Attr<'a>> {
        e.attrs.iter().find(|a| a.name == name)
    }

    fn required<'e, 'a>(&self, e: &'e Element<'a>, name: &str) -> R<&'e Attr<'a>> {
        self.attr(e, name).ok_or_else(|| {
            self.err(
                e.pos,
                format!("<{}> is missing the required attribute `{name}`", e.name),
            )
        })
    }

    fn num(&self, e: &Element, a: &Attr) -> R<f32> {
        let v = a.value.trim();
        match v.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(self.err(
                a.pos,
                format!(
                    "`{}` of <{}> must be a finite number, not `{}`",
                    a.name, e.name, a.value
                ),
            )),
        }
    }

    fn f32_or(&self, e: &Element, name: &str, default: f32) -> R<f32> {
        match self.attr(e, name) {
            Some(a) => self.num(e, a),
            None => Ok(default),
        }
    }

    fn f32_req(&self, e: &Element, name: &str) -> R<f32> {
        let a = self.required(e, name)?;
        self.num(e, a)
    }

    /// A number checked against a condition; `what` completes "must be ...".
    fn f32_checked(
        &self,
        e: &Element,
        name: &str,
        default: Option<f32>,
        ok: impl Fn(f32) -> bool,
        what: &str,
    ) -> R<f32> {
        let (v, pos) = match (self.attr(e, name), default) {
            (Some(a), _) => (self.num(e, a)?, a.pos),
            (None, Some(d)) => return Ok(d),
            (None, None) => {
                let a = self.required(e, name)?;
                (self.num(e, a)?, a.pos)
            }
        };
        if !ok(v) {
            return Err(self.err(
                pos,
                format!("`{name}` of <{}> must be {what}, not {v}", e.name),
            ));
        }
        Ok(v)
    }

    fn uint(&self, e: &Element, name: &str, default: Option<u64>, lo: u64, hi: u64) -> R<u64> {
        let a = match (self.attr(e, name), default) {
            (Some(a), _) => a,
            (None, Some(d)) => return Ok(d),
            (None, None) => self.required(e, name)?,
        };
        let v = a.value.trim();
        let parsed = v.parse::<u64>().ok().or_else(|| {
            // Accept integral decimals such as "16.0".
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite() && x.fract() == 0.0 && *x >= 0.0 && *x < 1.8e19)
                .map(|x| x as u64)
        });
        match parsed {
            Some(x) if x >= lo && x <= hi => Ok(x),
            Some(x) => Err(self.err(
                a.pos,
                format!(
                    "`{name}` of <{}> must be between {lo} and {hi}, not {x}",
                    e.name
                ),
            )),
            None => Err(self.err(
                a.pos,
                format!(
                    "`{name}` of <{}> must be a whole number, not `{}`",
                    e.name, a.value
                ),
            )),
        }
    }

    fn samples(&self, e: &Element, default: u32) -> R<u32> {
        Ok(self.uint(e, "samples", Some(default as u64), 1, MAX_SAMPLES as u64)? as u32)
    }

    fn flag(&self, e: &Element, name: &str, default: bool) -> R<bool> {
        match self.attr(e, name) {
            None => Ok(default),
            Some(a) => match a.value.trim() {
                "0" | "false" => Ok(false),
                "1" | "true" => Ok(true),
                other => Err(self.err(
                    a.pos,
                    format!("`{name}` of <{}> must be 0 or 1, not `{other}`", e.name),
                )),
            },
        }
    }

    fn xyz(&self, e: &Element, default: f32) -> R<Vec3> {
        Ok(Vec3::new(
            self.f32_or(e, "x", default)?,
            self.f32_or(e, "y", default)?,
            self.f32_or(e, "z", default)?,
        ))
    }

    fn xyz_req(&self, e: &Element) -> R<Vec3> {
        Ok(Vec3::new(
            self.f32_req(e, "x")?,
            self.f32_req(e, "y")?,
            self.f32_req(e, "z")?,
        ))
    }

    /// r, g, b: required, finite, not negative.
    fn rgb(&self, e: &Element) -> R<Color> {
        let mut c = [0.0f32; 3];
        for (k, n) in ["r", "g", "b"].iter().enumerate() {
            c[k] = self.f32_checked(e, n, None, |v| v >= 0.0, "0 or more")?;
        }
        Ok(Vec3::from(c))
    }

    fn color_element(&self, e: &Element) -> R<Color> {
        self.check_attrs(e, &["r", "g", "b"])?;
        self.check_children(e, &[])?;
        self.rgb(e)
    }

    fn resolve(&self, file: &str) -> PathBuf {
        let p = Path::new(file);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.base.join(p)
        }
    }

    // ---- document ----------------------------------------------------------------

    fn scene(&self, root: &Element, path: &Path) -> R<SceneDesc> {
        if root.name != "TurboRAY" {
            let hint = if strsim::levenshtein(&root.name.to_lowercase(), "turboray") <= 3 {
                " (did you mean <TurboRAY>?)"
            } else {
                ""
            };
            return Err(self.err(
                root.pos,
                format!(
                    "the root element must be <TurboRAY>, not <{}>{hint}",
                    root.name
                ),
            ));
        }
        self.check_attrs(root, &[])?;
        self.check_children(root, &["Materials", "Scene", "Render"])?;
        let section = |name: &str| -> R<&Element> {
            self.at_most_one(root, name)?.ok_or_else(|| {
                self.err(
                    root.pos,
                    format!("<TurboRAY> is missing its <{name}> section"),
                )
            })
        };
        let materials_el = section("Materials")?;
        let scene_el = section("Scene")?;
        let render_el = section("Render")?;
        let materials = self.materials(materials_el)?;
        let index: HashMap<&str, usize> = materials
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name.as_str(), i))
            .collect();
        let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
        let (shapes, lights) = self.scene_section(scene_el, &index, &names)?;
        let render = self.render(render_el)?;
        Ok(SceneDesc {
            source: path.to_path_buf(),
            materials,
            shapes,
            lights,
            render,
        })
    }

    // ---- materials ------------------------------------------------------------------

    fn materials(&self, e: &Element) -> R<Vec<MaterialDesc>> {
        self.check_attrs(e, &[])?;
        self.check_children(e, &["Material"])?;
        let mut out: Vec<MaterialDesc> = Vec::new();
        for m in &e.children {
            let mat = self.material(m)?;
            if let Some(prev) = out.iter().find(|p| p.name == mat.name) {
                return Err(self.err(
                    self.required(m, "name")?.pos,
                    format!(
                        "duplicate material `{}` (first defined at line {}, column {})",
                        mat.name, prev.loc.line, prev.loc.col
                    ),
                ));
            }
            out.push(mat);
        }
        Ok(out)
    }

    fn lobe(&self, e: &Element, refraction: bool) -> R<(Lobe, f32)> {
        let mut allowed = vec!["r", "g", "b", "samples", "dispersion", "highlight"];
        if refraction {
            allowed.push("index");
        }
        self.check_attrs(e, &allowed)?;
        self.check_children(e, &[])?;
        let lobe = Lobe {
            color: self.rgb(e)?,
            samples: self.samples(e, 1)?,
            dispersion: self.f32_checked(e, "dispersion", Some(0.0), |v| v >= 0.0, "0 or more")?,
            highlight: self.f32_checked(e, "highlight", Some(1.0), |v| v >= 0.0, "0 or more")?,
        };
        let index = if refraction {
            self.f32_checked(e, "index", Some(1.0), |v| v > 0.0, "greater than 0")?
        } else {
            1.0
        };
        Ok((lobe, index))
    }

    fn material(&self, e: &Element) -> R<MaterialDesc> {
        self.check_attrs(e, &["name"])?;
        let kids = [
            "Ambient",
            "Diffuse",
            "Specular",
            "Reflection",
            "Refraction",
            "Texture",
            "Checker",
        ];
        self.check_children(e, &kids)?;
        let name_attr = self.required(e, "name")?;
        if name_attr.value.is_empty() {
            return Err(self.err(name_attr.pos, "a material name may not be empty"));
        }
        let mut m = MaterialDesc::new(&name_attr.value);
        m.loc = self.loc(e.pos);
        for k in kids {
            self.at_most_one(e, k)?;
        }
        for c in &e.children {
            match c.name {
                "Ambient" => m.ambient = self.color_element(c)?,
                "Diffuse" => m.diffuse = self.color_element(c)?,
                "Specular" => {
                    self.check_attrs(c, &["r", "g", "b", "exponent"])?;
                    self.check_children(c, &[])?;
                    m.specular = self.rgb(c)?;
                    m.exponent =
                        self.f32_checked(c, "exponent", Some(32.0), |v| v >= 0.0, "0 or more")?;
                }
                "Reflection" => m.reflection = self.lobe(c, false)?.0,
                "Refraction" => {
                    let (l, i) = self.lobe(c, true)?;
                    m.refraction = l;
                    m.index = i;
                }
                "Texture" | "Checker" => {
                    if m.texture.is_some() {
                        return Err(self.err(
                            c.pos,
                            "a material may have a <Texture> or a <Checker>, not both",
                        ));
                    }
                    m.texture = Some(if c.name == "Texture" {
                        self.texture(c)?
                    } else {
                        self.checker(c)?
                    });
                }
                _ => unreachable!("children were checked"),
            }
        }
        Ok(m)
    }

    fn texture(&self, e: &Element) -> R<TextureDesc> {
        self.check_attrs(e, &["file"])?;
        self.check_children(e, &[])?;
        let a = self.required(e, "file")?;
        let file = self.resolve(&a.value);
        let image = load_texture(&file)
            .map_err(|msg| self.err(a.pos, format!("texture `{}`: {msg}", a.value)))?;
        Ok(TextureDesc::Image {
            file,
            image: Arc::new(image),
        })
    }

    fn checker(&self, e: &Element) -> R<TextureDesc> {
        self.check_attrs(e, &["scale"])?;
        self.check_children(e, &["Color"])?;
        let scale = self.f32_checked(e, "scale", Some(1.0), |v| v > 0.0, "greater than 0")?;
        if e.children.len() != 2 {
            return Err(self.err(
                e.pos,
                format!(
                    "<Checker> needs exactly two <Color> elements, found {}",
                    e.children.len()
                ),
            ));
        }
        Ok(TextureDesc::Checker {
            scale,
            colors: [
                self.color_element(&e.children[0])?,
                self.color_element(&e.children[1])?,
            ],
        })
    }

    // ---- scene ----------------------------------------------------------------------

    fn scene_section(
        &self,
        e: &Element,
        materials: &HashMap<&str, usize>,
        names: &[&str],
    ) -> R<(Vec<ShapeDesc>, Vec<LightDesc>)> {
        self.check_attrs(e, &[])?;
        self.check_children(
            e,
            &[
                "Sphere",
                "Triangle",
                "Model",
                "PointLight",
                "SphereLight",
                "RectangleLight",
            ],
        )?;
        let mut shapes = Vec::new();
        let mut lights = Vec::new();
        for c in &e.children {
            match c.name {
                "Sphere" | "Triangle" | "Model" => shapes.push(self.shape(c, materials, names)?),
                _ => lights.push(self.light(c)?),
            }
        }
        Ok((shapes, lights))
    }

    fn material_ref(
        &self,
        e: &Element,
        materials: &HashMap<&str, usize>,
        names: &[&str],
    ) -> R<usize> {
        let a = self.required(e, "material")?;
        materials.get(a.value.as_str()).copied().ok_or_else(|| {
            let hint = match nearest(&a.value, names) {
                Some(n) => format!(" (did you mean `{n}`?)"),
                None => " (no materials are defined)".to_string(),
            };
            self.err(a.pos, format!("undefined material `{}`{hint}", a.value))
        })
    }

    fn transform(&self, c: &Element) -> R<Transform> {
        self.check_children(c, &[])?;
        Ok(match c.name {
            "Translate" => {
                self.check_attrs(c, &["x", "y", "z"])?;
                Transform::Translate(self.xyz(c, 0.0)?)
            }
            "RotateX" | "RotateY" | "RotateZ" => {
                self.check_attrs(c, &["angle"])?;
                let a = self.f32_req(c, "angle")?;
                match c.name {
                    "RotateX" => Transform::RotateX(a),
                    "RotateY" => Transform::RotateY(a),
                    _ => Transform::RotateZ(a),
                }
            }
            "Scale" => {
                self.check_attrs(c, &["s"])?;
                Transform::Scale(self.f32_checked(c, "s", None, |v| v > 0.0, "greater than 0")?)
            }
            _ => unreachable!("only transform names reach here"),
        })
    }

    /// Transforms and the optional Motion of a shape or light, in document order.
    fn placement(&self, e: &Element) -> R<(Vec<Transform>, Option<Vec<MotionKey>>)> {
        let mut transforms = Vec::new();
        for c in e.children.iter().filter(|c| TRANSFORMS.contains(&c.name)) {
            transforms.push(self.transform(c)?);
        }
        let motion = match self.at_most_one(e, "Motion")? {
            Some(m) => Some(self.motion(m)?),
            None => None,
        };
        Ok((transforms, motion))
    }

    fn motion(&self, e: &Element) -> R<Vec<MotionKey>> {
        self.check_attrs(e, &[])?;
        self.check_children(e, &["Key"])?;
        if e.children.len() < 2 {
            return Err(self.err(
                e.pos,
                format!(
                    "<Motion> needs two or more <Key> elements, found {}",
                    e.children.len()
                ),
            ));
        }
        let mut keys: Vec<MotionKey> = Vec::new();
        for k in &e.children {
            self.check_attrs(k, &["time"])?;
            for c in &k.children {
                if c.name == "Scale" {
                    return Err(self.err(
                        c.pos,
                        "<Scale> is not allowed in a motion <Key> (keys are rigid: Translate and Rotate only)",
                    ));
                }
            }
            self.check_children(k, &["Translate", "RotateX", "RotateY", "RotateZ"])?;
            let time_attr = self.required(k, "time")?;
            let time = self.num(k, time_attr)?;
            if let Some(prev) = keys.last() {
                if !(time > prev.time) {
                    return Err(self.err(
                        time_attr.pos,
                        format!(
                            "motion keys out of time order: time {time} does not come after {}",
                            prev.time
                        ),
                    ));
                }
            }
            let transforms = k
                .children
                .iter()
                .map(|c| self.transform(c))
                .collect::<R<Vec<_>>>()?;
            keys.push(MotionKey { time, transforms });
        }
        Ok(keys)
    }

    fn vertex(&self, e: &Element, with_extras: bool) -> R<VertexDesc> {
        if with_extras {
            self.check_attrs(e, &["x", "y", "z", "nx", "ny", "nz", "u", "v"])?;
        } else {
            self.check_attrs(e, &["x", "y", "z"])?;
        }
        self.check_children(e, &[])?;
        let p = self.xyz_req(e)?;
        let has_n = ["nx", "ny", "nz"].map(|n| self.attr(e, n).is_some());
        let n = if has_n.iter().any(|&h| h) {
            let n = Vec3::new(
                self.f32_req(e, "nx")?,
                self.f32_req(e, "ny")?,
                self.f32_req(e, "nz")?,
            );
            if n.length_squared() == 0.0 || !n.length_squared().is_finite() {
                return Err(self.err(
                    self.required(e, "nx")?.pos,
                    "a vertex normal must have a finite, non-zero length",
                ));
            }
            Some(n.normalize())
        } else {
            None
        };
        let uv = if self.attr(e, "u").is_some() || self.attr(e, "v").is_some() {
            Some([self.f32_req(e, "u")?, self.f32_req(e, "v")?])
        } else {
            None
        };
        Ok(VertexDesc { p, n, uv })
    }

    fn shape(&self, e: &Element, materials: &HashMap<&str, usize>, names: &[&str]) -> R<ShapeDesc> {
        let mut kids: Vec<&str> = TRANSFORMS.to_vec();
        kids.push("Motion");
        let kind = match e.name {
            "Sphere" => {
                self.check_attrs(e, &["radius", "material"])?;
                self.check_children(e, &kids)?;
                ShapeKind::Sphere {
                    radius: self.f32_checked(e, "radius", None, |v| v > 0.0, "greater than 0")?,
                }
            }
            "Triangle" => {
                self.check_attrs(e, &["material"])?;
                kids.push("Vertex");
                self.check_children(e, &kids)?;
                let verts: Vec<&Element> =
                    e.children.iter().filter(|c| c.name == "Vertex").collect();
                if verts.len() != 3 {
                    return Err(self.err(
                        e.pos,
                        format!(
                            "<Triangle> needs exactly three <Vertex> elements, found {}",
                            verts.len()
                        ),
                    ));
                }
                ShapeKind::Triangle {
                    vertices: [
                        self.vertex(verts[0], true)?,
                        self.vertex(verts[1], true)?,
                        self.vertex(verts[2], true)?,
                    ],
                }
            }
            _ => {
                self.check_attrs(e, &["file", "material"])?;
                self.check_children(e, &kids)?;
                let a = self.required(e, "file")?;
                let file = self.resolve(&a.value);
                let mesh = Mesh::load_obj(&file)
                    .map_err(|msg| self.err(a.pos, format!("model `{}`: {msg}", a.value)))?;
                ShapeKind::Model {
                    file,
                    mesh: Arc::new(mesh),
                }
            }
        };
        let material = self.material_ref(e, materials, names)?;
        let (transforms, motion) = self.placement(e)?;
        Ok(ShapeDesc {
            kind,
            material,
            transforms,
            motion,
            loc: self.loc(e.pos),
        })
    }

    fn light(&self, e: &Element) -> R<LightDesc> {
        let mut kids: Vec<&str> = TRANSFORMS.to_vec();
        kids.push("Motion");
        kids.push("Color");
        let kind = match e.name {
            "PointLight" => {
                self.check_attrs(e, &[])?;
                self.check_children(e, &kids)?;
                LightKind::Point
            }
            "SphereLight" => {
                self.check_attrs(e, &["radius", "samples"])?;
                self.check_children(e, &kids)?;
                LightKind::Sphere {
                    radius: self.f32_checked(e, "radius", None, |v| v > 0.0, "greater than 0")?,
                    samples: self.samples(e, 1)?,
                }
            }
            _ => {
                self.check_attrs(e, &["samples"])?;
                kids.push("Vertex");
                self.check_children(e, &kids)?;
                let verts: Vec<&Element> =
                    e.children.iter().filter(|c| c.name == "Vertex").collect();
                if verts.len() != 4 {
                    return Err(self.err(
                        e.pos,
                        format!(
                            "<RectangleLight> needs exactly four <Vertex> elements (A, B, C, D), found {}",
                            verts.len()
                        ),
                    ));
                }
                let mut v = [Vec3::ZERO; 4];
                for (k, ve) in verts.iter().enumerate() {
                    v[k] = self.vertex(ve, false)?.p;
                }
                check_parallelogram(&v).map_err(|m| self.err(e.pos, m))?;
                LightKind::Rectangle {
                    vertices: v,
                    samples: self.samples(e, 1)?,
                }
            }
        };
        let color_el = self
            .at_most_one(e, "Color")?
            .ok_or_else(|| self.err(e.pos, format!("<{}> is missing its <Color>", e.name)))?;
        let color = self.color_element(color_el)?;
        let (transforms, motion) = self.placement(e)?;
        Ok(LightDesc {
            kind,
            color,
            transforms,
            motion,
            loc: self.loc(e.pos),
        })
    }

    // ---- render ---------------------------------------------------------------------

    fn render(&self, e: &Element) -> R<RenderSettings> {
        self.check_attrs(
            e,
            &[
                "width",
                "height",
                "aa",
                "raytrace5d",
                "samples",
                "threads",
                "depth",
                "branching",
                "kdtree",
                "sampler",
                "seed",
            ],
        )?;
        let kids = [
            "Camera",
            "Background",
            "DepthOfField",
            "MotionBlur",
            "SoftShadows",
        ];
        self.check_children(e, &kids)?;
        for k in kids {
            self.at_most_one(e, k)?;
        }
        let side = MAX_IMAGE_SIDE as u64;
        let mut r = RenderSettings::new(
            self.uint(e, "width", None, 1, side)? as u32,
            self.uint(e, "height", None, 1, side)? as u32,
        );
        r.loc = self.loc(e.pos);
        r.aa = self.flag(e, "aa", false)?;
        r.raytrace5d = self.flag(e, "raytrace5d", false)?;
        r.samples = self.samples(e, 16)?;
        r.threads = self.uint(e, "threads", Some(0), 0, 1024)? as u32;
        r.depth = self.uint(e, "depth", Some(5), 0, MAX_DEPTH as u64)? as u32;
        r.branching = self.uint(e, "branching", Some(1), 0, MAX_DEPTH as u64)? as u32;
        r.kdtree = self.flag(e, "kdtree", true)?;
        r.seed = self.uint(e, "seed", Some(0), 0, u64::MAX)?;
        if let Some(a) = self.attr(e, "sampler") {
            r.sampler = match a.value.trim() {
                "random" => SamplerKind::Random,
                "stratified" => SamplerKind::Stratified,
                "sobol" => SamplerKind::Sobol,
                other => {
                    let hint = nearest(other, &SamplerKind::NAMES).unwrap_or("stratified");
                    return Err(self.err(
                        a.pos,
                        format!("unknown sampler `{other}` (did you mean `{hint}`?; one of random, stratified, sobol)"),
                    ));
                }
            };
        }
        for c in &e.children {
            match c.name {
                "Camera" => r.camera = self.camera(c)?,
                "Background" => r.background = self.color_element(c)?,
                "DepthOfField" => {
                    self.check_attrs(c, &["distance", "samples", "fnumber"])?;
                    self.check_children(c, &[])?;
                    r.depth_of_field = Some(DepthOfFieldDesc {
                        distance: self.f32_checked(
                            c,
                            "distance",
                            None,
                            |v| v > 0.0,
                            "greater than 0",
                        )?,
                        samples: self.samples(c, 16)?,
                        fnumber: self.f32_checked(
                            c,
                            "fnumber",
                            None,
                            |v| v > 0.0,
                            "greater than 0",
                        )?,
                        loc: self.loc(c.pos),
                    });
                }
                "MotionBlur" => {
                    self.check_attrs(c, &["samples", "open", "close", "ramp", "fast"])?;
                    self.check_children(c, &[])?;
                    let open = self.f32_or(c, "open", 0.0)?;
                    let close = self.f32_or(c, "close", 1.0)?;
                    if !(close > open) {
                        let pos = self
                            .attr(c, "close")
                            .or(self.attr(c, "open"))
                            .map_or(c.pos, |a| a.pos);
                        return Err(self.err(
                            pos,
                            format!(
                                "<MotionBlur> needs close > open, not open={open} close={close}"
                            ),
                        ));
                    }
                    r.motion_blur = Some(MotionBlurDesc {
                        samples: self.samples(c, 16)?,
                        open,
                        close,
                        ramp: self.f32_checked(
                            c,
                            "ramp",
                            Some(0.0),
                            |v| (0.0..=0.5).contains(&v),
                            "in [0, 0.5]",
                        )?,
                        fast: self.flag(c, "fast", false)?,
                        loc: self.loc(c.pos),
                    });
                }
                "SoftShadows" => {
                    self.check_attrs(c, &["prediction"])?;
                    self.check_children(c, &[])?;
                    r.soft_shadows = Some(SoftShadowsDesc {
                        prediction: self.f32_checked(
                            c,
                            "prediction",
                            None,
                            |v| v > 0.0 && v <= 1.0,
                            "in (0, 1]",
                        )?,
                        loc: self.loc(c.pos),
                    });
                }
                _ => unreachable!("children were checked"),
            }
        }
        Ok(r)
    }

    fn camera(&self, e: &Element) -> R<CameraDesc> {
        self.check_attrs(e, &["fov", "focal"])?;
        let kids = ["Position", "LookAt", "Up"];
        self.check_children(e, &kids)?;
        let mut c = CameraDesc {
            loc: self.loc(e.pos),
            ..CameraDesc::default()
        };
        c.fov = self.f32_checked(
            e,
            "fov",
            Some(60.0),
            |v| v > 0.0 && v < 180.0,
            "in (0, 180) degrees",
        )?;
        if self.attr(e, "focal").is_some() {
            c.focal = Some(self.f32_checked(e, "focal", None, |v| v > 0.0, "greater than 0")?);
        }
        for k in kids {
            if let Some(el) = self.at_most_one(e, k)? {
                self.check_attrs(el, &["x", "y", "z"])?;
                self.check_children(el, &[])?;
                let v = self.xyz(el, 0.0)?;
                match k {
                    "Position" => c.position = v,
                    "LookAt" => c.look_at = v,
                    _ => c.up = v,
                }
            }
        }
        let f = c.look_at - c.position;
        if f.length_squared() == 0.0 || !f.length_squared().is_finite() {
            return Err(self.err(e.pos, "<Camera> Position and LookAt must differ"));
        }
        let right = f.normalize().cross(c.up);
        if right.length_squared() < 1e-12 || !right.is_finite() {
            return Err(self.err(
                e.pos,
                "<Camera> Up must not be parallel to the view direction",
            ));
        }
        Ok(c)
    }
}

/// C must equal B + D − A within 1e-4 of the rectangle's size, and the sides must span an area.
pub fn check_parallelogram(v: &[Vec3; 4]) -> Result<(), String> {
    let [a, b, c, d] = v.map(|p| p.as_dvec3());
    let size = (b - a).length().max((d - a).length());
    let area = (b - a).cross(d - a).length();
    if !(size > 0.0) || !(area > 0.0) || !area.is_finite() {
        return Err(
            "<RectangleLight> is not a parallelogram: its sides A→B and A→D span no area".into(),
        );
    }
    let off = (c - (b + d - a)).length();
    if off > 1e-4 * size {
        return Err(format!(
            "<RectangleLight> is not a parallelogram: C is {off:.6} away from B + D − A (allowed {:.6})",
            1e-4 * size
        ));
    }
    Ok(())
}

/// Decodes a PNG or JPEG into linear floats (texel / 255, no transfer curve).
pub fn load_texture(path: &Path) -> Result<TextureImage, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if meta.is_dir() {
        return Err("is a directory, not an image".into());
    }
    let reader = image::ImageReader::open(path)
        .map_err(|e| format!("cannot read: {e}"))?
        .with_guessed_format()
        .map_err(|e| format!("cannot read: {e}"))?;
    match reader.format() {
        Some(image::ImageFormat::Png) | Some(image::ImageFormat::Jpeg) => {}
        _ => return Err("not a PNG or JPEG image".into()),
    }
    let img = reader.decode().map_err(|e| format!("cannot decode: {e}"))?;
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    let texels = rgb
        .pixels()
        .map(|p| Vec3::new(p.0[0], p.0[1], p.0[2]))
        .collect();
    Ok(TextureImage {
        width: w,
        height: h,
        texels,
    })
}
