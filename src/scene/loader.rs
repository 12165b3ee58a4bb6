//! Reads the files a parsed scene refers to: OBJ models (tobj) and PNG or JPEG textures.
//! The parser does no I/O; this is the one place a scene's assets come from.

use super::{FileRef, Mesh, SceneDesc, ShapeKind, TextureDesc, TextureImage};
use crate::format::error::{ErrorKind, LoadError};
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Models and textures already read, by path, with a hash of the bytes they came from: a
/// front end that reloads its scene on every save (the studio) parses again only the
/// files whose contents changed (a million-triangle OBJ takes most of a second).
#[derive(Default)]
pub struct AssetCache {
    meshes: HashMap<PathBuf, (u64, Arc<Mesh>)>,
    textures: HashMap<PathBuf, (u64, Arc<TextureImage>)>,
}

/// Reads every model and texture not yet read; a file used twice is read once.
pub fn load_assets(desc: &mut SceneDesc) -> Result<(), LoadError> {
    load(desc, None)
}

/// [`load_assets`], taking from `cache` the files whose contents it holds and keeping in it
/// the files this scene uses (and no others).
pub fn load_assets_cached(desc: &mut SceneDesc, cache: &mut AssetCache) -> Result<(), LoadError> {
    load(desc, Some(cache))
}

fn load(desc: &mut SceneDesc, cache: Option<&mut AssetCache>) -> Result<(), LoadError> {
    let source = desc.source.clone();
    let fail = |f: &FileRef, kind: ErrorKind| LoadError {
        file: source.clone(),
        at: Some((f.loc.line, f.loc.col)),
        kind: Box::new(kind),
    };
    let mut meshes: HashMap<PathBuf, (u64, Arc<Mesh>)> = HashMap::new();
    for s in &mut desc.shapes {
        if let ShapeKind::Model { file, mesh } = &mut s.kind {
            if mesh.is_some() {
                continue;
            }
            let m = match meshes.get(&file.path) {
                Some((_, m)) => m.clone(),
                None => {
                    let known = cache.as_deref().map(|c| c.meshes.get(&file.path));
                    let (hash, m) = read_cached(&file.path, known, "an OBJ file", |bytes| {
                        Mesh::parse_obj(&mut &bytes[..])
                    })
                    .map_err(|reason| {
                        fail(
                            file,
                            ErrorKind::Model {
                                file: file.written.clone(),
                                reason,
                            },
                        )
                    })?;
                    meshes.insert(file.path.clone(), (hash, m.clone()));
                    m
                }
            };
            *mesh = Some(m);
        }
    }
    let mut images: HashMap<PathBuf, (u64, Arc<TextureImage>)> = HashMap::new();
    for m in &mut desc.materials {
        if let Some(TextureDesc::Image { file, image }) = &mut m.texture {
            if image.is_some() {
                continue;
            }
            let img = match images.get(&file.path) {
                Some((_, i)) => i.clone(),
                None => {
                    let known = cache.as_deref().map(|c| c.textures.get(&file.path));
                    let (hash, i) = read_cached(&file.path, known, "an image", decode_texture)
                        .map_err(|reason| {
                            fail(
                                file,
                                ErrorKind::Texture {
                                    file: file.written.clone(),
                                    reason,
                                },
                            )
                        })?;
                    images.insert(file.path.clone(), (hash, i.clone()));
                    i
                }
            };
            *image = Some(img);
        }
    }
    if let Some(c) = cache {
        c.meshes = meshes;
        c.textures = images;
    }
    Ok(())
}

/// Reads `path` and decodes it with `decode`, or, with a cache (`known` is `Some`), takes
/// what the cache holds when it was decoded from the same bytes; returns the bytes' hash
/// (0 without a cache: nothing will compare it).
fn read_cached<T>(
    path: &Path,
    known: Option<Option<&(u64, Arc<T>)>>,
    what: &str,
    decode: impl FnOnce(&[u8]) -> Result<T, String>,
) -> Result<(u64, Arc<T>), String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if meta.is_dir() {
        return Err(format!("is a directory, not {what}"));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let Some(known) = known else {
        return Ok((0, Arc::new(decode(&bytes)?)));
    };
    let hash = contents_hash(&bytes);
    match known {
        Some((h, value)) if *h == hash => Ok((hash, value.clone())),
        _ => Ok((hash, Arc::new(decode(&bytes)?))),
    }
}

/// A hash of a file's bytes, to tell whether its contents changed.
pub fn contents_hash(bytes: &[u8]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

/// Decodes a PNG or JPEG into linear floats (texel / 255, no transfer curve).
fn decode_texture(bytes: &[u8]) -> Result<TextureImage, String> {
    let reader = image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| format!("cannot read: {e}"))?;
    match reader.format() {
        Some(image::ImageFormat::Png) | Some(image::ImageFormat::Jpeg) => {}
        _ => return Err("not a PNG or JPEG image".into()),
    }
    let img = reader.decode().map_err(|e| format!("cannot decode: {e}"))?;
    Ok(texture_from_image(&img))
}

/// An image as a texture: linear floats, texel / 255 for 8-bit images, as files are read.
pub fn texture_from_image(img: &image::DynamicImage) -> TextureImage {
    let rgb = img.to_rgb32f();
    let (w, h) = rgb.dimensions();
    let texels = rgb
        .pixels()
        .map(|p| Vec3::new(p.0[0], p.0[1], p.0[2]))
        .collect();
    TextureImage {
        width: w,
        height: h,
        texels,
    }
}
