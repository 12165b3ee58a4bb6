//! Reads the files a parsed scene refers to: OBJ models (tobj) and PNG or JPEG textures.
//! The parser does no I/O; this is the one place a scene's assets come from.

use super::{FileRef, Mesh, SceneDesc, ShapeKind, TextureDesc, TextureImage};
use crate::format::error::{ErrorKind, LoadError};
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Reads every model and texture not yet read; a file used twice is read once.
pub fn load_assets(desc: &mut SceneDesc) -> Result<(), LoadError> {
    let source = desc.source.clone();
    let fail = |f: &FileRef, kind: ErrorKind| LoadError {
        file: source.clone(),
        at: Some((f.loc.line, f.loc.col)),
        kind: Box::new(kind),
    };
    let mut meshes: HashMap<PathBuf, Arc<Mesh>> = HashMap::new();
    for s in &mut desc.shapes {
        if let ShapeKind::Model { file, mesh } = &mut s.kind {
            if mesh.is_some() {
                continue;
            }
            let m = match meshes.get(&file.path) {
                Some(m) => m.clone(),
                None => {
                    let m = Arc::new(Mesh::load_obj(&file.path).map_err(|reason| {
                        fail(
                            file,
                            ErrorKind::Model {
                                file: file.written.clone(),
                                reason,
                            },
                        )
                    })?);
                    meshes.insert(file.path.clone(), m.clone());
                    m
                }
            };
            *mesh = Some(m);
        }
    }
    let mut images: HashMap<PathBuf, Arc<TextureImage>> = HashMap::new();
    for m in &mut desc.materials {
        if let Some(TextureDesc::Image { file, image }) = &mut m.texture {
            if image.is_some() {
                continue;
            }
            let img = match images.get(&file.path) {
                Some(i) => i.clone(),
                None => {
                    let i = Arc::new(load_texture(&file.path).map_err(|reason| {
                        fail(
                            file,
                            ErrorKind::Texture {
                                file: file.written.clone(),
                                reason,
                            },
                        )
                    })?);
                    images.insert(file.path.clone(), i.clone());
                    i
                }
            };
            *image = Some(img);
        }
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
