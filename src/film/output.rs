//! Image files, always written atomically: encode in memory, write a temporary file in the
//! destination's folder, flush it to disk, then rename it over the destination.

use super::Film;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Encodes the film for `path`'s extension: `.png` 8-bit, `.exr` linear float.
pub fn encode(film: &Film, path: &Path) -> Result<Vec<u8>, String> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let mut buf = std::io::Cursor::new(Vec::new());
    match ext.as_str() {
        "png" => {
            let img = image::RgbImage::from_raw(film.width, film.height, film.to_rgb8())
                .ok_or("film size mismatch")?;
            img.write_to(&mut buf, image::ImageFormat::Png)
                .map_err(|e| e.to_string())?;
        }
        "exr" => {
            let data: Vec<f32> = film.pixels.iter().flat_map(|p| p.mean.to_array()).collect();
            let img = image::Rgb32FImage::from_raw(film.width, film.height, data)
                .ok_or("film size mismatch")?;
            img.write_to(&mut buf, image::ImageFormat::OpenExr)
                .map_err(|e| e.to_string())?;
        }
        other => {
            return Err(format!(
                "unsupported output format `.{other}` (use .png or .exr)"
            ))
        }
    }
    Ok(buf.into_inner())
}

/// Encodes and writes the film atomically.
pub fn save(film: &Film, path: &Path) -> Result<(), String> {
    let bytes = encode(film, path)?;
    write_atomic(path, &bytes).map_err(|e| format!("cannot write {}: {e}", path.display()))
}
