//! The RAY format: text → element tree (quick-xml) → checked against the schema → a
//! [`SceneDesc`]. Every rule of the format page is checked here; a broken file is refused
//! as a whole with one `FILE:LINE:COL: message`. Parsing does no I/O beyond the RAY text:
//! [`load`] reads the file and then the models and textures it refers to
//! ([`crate::scene::loader`]).

pub mod error;
mod materials;
mod node;
mod render;
pub mod schema;
mod shapes;
pub mod xml;

pub use error::{ErrorKind, LoadError};
pub use schema::{MAX_DEPTH, MAX_IMAGE_SIDE, MAX_SAMPLES};
pub use shapes::check_parallelogram;

use crate::scene::SceneDesc;
use error::SourceText;
use node::{validate, Node};
use std::path::Path;

/// Larger files are refused before reading (a scene with a million inline triangles is
/// well under this; bigger geometry belongs in an OBJ model).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Reads a RAY file, parses it and reads the models and textures it refers to.
pub fn load(path: &Path) -> Result<SceneDesc, LoadError> {
    let mut desc = parse_file(path)?;
    crate::scene::loader::load_assets(&mut desc)?;
    Ok(desc)
}

/// [`load`], reading again only the models and textures whose contents are not in `cache`
/// (see [`crate::scene::loader::AssetCache`]).
pub fn load_cached(
    path: &Path,
    cache: &mut crate::scene::loader::AssetCache,
) -> Result<SceneDesc, LoadError> {
    let mut desc = parse_file(path)?;
    crate::scene::loader::load_assets_cached(&mut desc, cache)?;
    Ok(desc)
}

/// Reads and parses a RAY file without reading the files it refers to.
pub fn parse_file(path: &Path) -> Result<SceneDesc, LoadError> {
    let fail = |kind| LoadError::of_file(path, kind);
    let meta = std::fs::metadata(path).map_err(|e| fail(ErrorKind::Unreadable(e.to_string())))?;
    if meta.is_dir() {
        return Err(fail(ErrorKind::IsDirectory));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(fail(ErrorKind::TooLarge {
            size: meta.len(),
            limit: MAX_FILE_BYTES,
        }));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(ErrorKind::Unreadable(e.to_string())))?;
    parse_bytes(path, bytes)
}

/// An attribute of `<Render>` (`aa`) or of one of its children (`DepthOfField.samples`)
/// set from the command line, checked by the same rules as the file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    pub attr: String,
    pub value: String,
}

impl Override {
    /// `ATTR=VALUE`.
    pub fn parse(s: &str) -> Option<Override> {
        let (attr, value) = s.split_once('=')?;
        (!attr.trim().is_empty()).then(|| Override {
            attr: attr.trim().to_string(),
            value: value.trim().to_string(),
        })
    }
}

/// [`load`] with `<Render>` attributes overridden. An override the rules refuse is named:
/// `FILE: --set aa=2: ...`.
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<SceneDesc, LoadError> {
    if overrides.is_empty() {
        return load(path);
    }
    let bytes = std::fs::read(path)
        .map_err(|e| LoadError::of_file(path, ErrorKind::Unreadable(e.to_string())))?;
    let mut desc = match parse_bytes_with(path, bytes.clone(), overrides) {
        Ok(d) => d,
        Err(e) => {
            // The file alone parses: the override is what the rules refuse.
            parse_bytes(path, bytes)?;
            let set: Vec<String> = overrides
                .iter()
                .map(|o| format!("--set {}={}", o.attr, o.value))
                .collect();
            return Err(LoadError::of_file(
                path,
                ErrorKind::Invalid(format!("{}: {}", set.join(" "), e.kind)),
            ));
        }
    };
    crate::scene::loader::load_assets(&mut desc)?;
    Ok(desc)
}

/// Puts the overrides into the element tree before it is checked.
fn apply_overrides<'a>(root: &mut xml::Element<'a>, overrides: &[Override]) -> Result<(), String> {
    for o in overrides {
        let (element, attr) = match o.attr.split_once('.') {
            Some((e, a)) => (e, a),
            None => ("Render", o.attr.as_str()),
        };
        let render = root
            .children
            .iter_mut()
            .find(|c| c.name == "Render")
            .ok_or("the file has no <Render>")?;
        let target = if element == "Render" {
            render
        } else {
            render
                .children
                .iter_mut()
                .find(|c| c.name == element)
                .ok_or(format!(
                    "the file's <Render> has no <{element}> to set `{attr}` of"
                ))?
        };
        let spec = schema::all_elements()
            .into_iter()
            .find(|e| e.name == target.name)
            .ok_or(format!("<{element}> is not an element of <Render>"))?;
        let Some(a) = spec.attr(attr) else {
            let nearest = spec
                .attrs
                .iter()
                .min_by_key(|s| strsim::levenshtein(s.name, attr))
                .map(|s| format!(" (nearest: `{}`)", s.name))
                .unwrap_or_default();
            return Err(format!(
                "<{}> has no attribute `{attr}`{nearest}",
                spec.name
            ));
        };
        let pos = target.pos;
        target.attrs.retain(|x| x.name != a.name);
        target.attrs.push(xml::Attr {
            name: a.name,
            value: o.value.clone(),
            pos,
        });
    }
    Ok(())
}

/// Parses RAY text; `path` names it in messages and anchors relative file references.
/// Models and textures are left unread (see [`crate::scene::loader::load_assets`]).
pub fn parse_bytes(path: &Path, bytes: Vec<u8>) -> Result<SceneDesc, LoadError> {
    parse_bytes_with(path, bytes, &[])
}

fn parse_bytes_with(
    path: &Path,
    bytes: Vec<u8>,
    overrides: &[Override],
) -> Result<SceneDesc, LoadError> {
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let valid = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let prefix = String::from_utf8_lossy(&bytes[..valid]).into_owned();
            let src = SourceText::new(path, prefix);
            return Err(src.error_at(valid, ErrorKind::InvalidUtf8));
        }
    };
    let src = SourceText::new(path, text);
    let mut root =
        xml::parse_tree(&src).map_err(|(pos, msg)| src.error_at(pos, ErrorKind::Xml(msg)))?;
    apply_overrides(&mut root, overrides)
        .map_err(|m| LoadError::of_file(path, ErrorKind::Invalid(m)))?;
    if root.name != schema::TURBORAY.name {
        let close = strsim::levenshtein(&root.name.to_lowercase(), "turboray") <= 3;
        return Err(src.error_at(
            root.pos,
            ErrorKind::WrongRoot {
                found: root.name.to_string(),
                close,
            },
        ));
    }
    validate(&src, &root, &schema::TURBORAY)?;
    let doc = Node {
        el: &root,
        spec: &schema::TURBORAY,
        src: &src,
    };
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let section = |name: &str| doc.child(name).expect("validated: every section once");
    let materials = materials::materials(&section("Materials"), &base)?;
    let index = shapes::MaterialIndex {
        index: materials
            .iter()
            .enumerate()
            .map(|(i, m)| (m.name.as_str(), i))
            .collect(),
        names: materials.iter().map(|m| m.name.as_str()).collect(),
    };
    let (shapes, lights) = shapes::scene(&section("Scene"), &index, &base)?;
    let render = render::render(&section("Render"))?;
    drop(index);
    Ok(SceneDesc {
        source: path.to_path_buf(),
        materials,
        shapes,
        lights,
        render,
    })
}

/// Parses RAY text held in memory (models and textures left unread).
pub fn parse_str(path: &Path, text: &str) -> Result<SceneDesc, LoadError> {
    parse_bytes(path, text.as_bytes().to_vec())
}

/// Parses RAY text held in memory and reads the models and textures it refers to
/// (relative to `path`'s folder).
pub fn load_str(path: &Path, text: &str) -> Result<SceneDesc, LoadError> {
    let mut desc = parse_str(path, text)?;
    crate::scene::loader::load_assets(&mut desc)?;
    Ok(desc)
}
