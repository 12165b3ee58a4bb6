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

/// Parses RAY text; `path` names it in messages and anchors relative file references.
/// Models and textures are left unread (see [`crate::scene::loader::load_assets`]).
pub fn parse_bytes(path: &Path, bytes: Vec<u8>) -> Result<SceneDesc, LoadError> {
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
    let root =
        xml::parse_tree(&src).map_err(|(pos, msg)| src.error_at(pos, ErrorKind::Xml(msg)))?;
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
