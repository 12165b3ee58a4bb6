//! Triangle meshes from Wavefront OBJ files (tobj), triangulated on load.

use glam::Vec3;
use std::path::Path;

/// An indexed triangle mesh in its own (object) space. Faces keep the file's order after
/// triangulation: face i is triangle i of `turboray trace`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    pub faces: Vec<[u32; 3]>,
}

impl Mesh {
    /// Loads and triangulates an OBJ file. The message of an error does not name the file.
    pub fn load_obj(path: &Path) -> Result<Mesh, String> {
        let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
        if meta.is_dir() {
            return Err("is a directory, not an OBJ file".into());
        }
        let file = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
        Mesh::parse_obj(&mut std::io::BufReader::new(file))
    }

    /// Parses OBJ text (materials are not read: the RAY file gives the material).
    pub fn parse_obj(reader: &mut impl std::io::BufRead) -> Result<Mesh, String> {
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: true,
            ignore_points: true,
            ignore_lines: true,
        };
        // tobj is third-party code on untrusted input: never let a panic in it escape.
        let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            tobj::load_obj_buf(reader, &opts, |_| Err(tobj::LoadError::OpenFileFailed))
        }))
        .map_err(|_| "malformed OBJ file".to_string())?;
        let (models, _materials) = loaded.map_err(|e| format!("malformed OBJ file: {e}"))?;
        let mut mesh = Mesh::default();
        let mut normals = Vec::new();
        let mut uvs = Vec::new();
        let all_normals = models.iter().all(|m| {
            m.mesh.normals.len() == m.mesh.positions.len() && !m.mesh.positions.is_empty()
        });
        let all_uvs = models.iter().all(|m| {
            m.mesh.texcoords.len() / 2 == m.mesh.positions.len() / 3 && !m.mesh.positions.is_empty()
        });
        for m in &models {
            let base = mesh.positions.len() as u64;
            let nverts = m.mesh.positions.len() / 3;
            for p in m.mesh.positions.chunks_exact(3) {
                mesh.positions.push(Vec3::new(p[0], p[1], p[2]));
            }
            if all_normals {
                for n in m.mesh.normals.chunks_exact(3) {
                    normals.push(Vec3::new(n[0], n[1], n[2]));
                }
            }
            if all_uvs {
                for t in m.mesh.texcoords.chunks_exact(2) {
                    uvs.push([t[0], t[1]]);
                }
            }
            if m.mesh.indices.len() % 3 != 0 {
                return Err("malformed OBJ file: a face is not a triangle".into());
            }
            for f in m.mesh.indices.chunks_exact(3) {
                let mut face = [0u32; 3];
                for k in 0..3 {
                    if f[k] as usize >= nverts {
                        return Err(format!(
                            "malformed OBJ file: face index {} is out of range (model has {} vertices)",
                            f[k] as u64 + 1,
                            nverts
                        ));
                    }
                    let idx = base + f[k] as u64;
                    if idx > u32::MAX as u64 {
                        return Err("OBJ file has too many vertices".into());
                    }
                    face[k] = idx as u32;
                }
                mesh.faces.push(face);
            }
        }
        if mesh.positions.iter().any(|p| !p.is_finite()) {
            return Err("malformed OBJ file: a vertex coordinate is not a finite number".into());
        }
        if all_normals && !normals.is_empty() {
            if normals.iter().any(|n| !n.is_finite()) {
                return Err("malformed OBJ file: a normal is not a finite number".into());
            }
            mesh.normals = Some(normals);
        }
        if all_uvs && !uvs.is_empty() {
            if uvs.iter().any(|t| !t[0].is_finite() || !t[1].is_finite()) {
                return Err(
                    "malformed OBJ file: a texture coordinate is not a finite number".into(),
                );
            }
            mesh.uvs = Some(uvs);
        }
        Ok(mesh)
    }
}
