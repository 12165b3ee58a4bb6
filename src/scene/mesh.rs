//! Triangle meshes from Wavefront OBJ files (tobj), triangulated on load.

use crate::geometry::TriVerts;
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

    /// The triangles in face order (face i is triangle i).
    pub fn triangles(&self) -> Vec<TriVerts> {
        self.faces
            .iter()
            .map(|f| TriVerts(f.map(|i| self.positions[i as usize])))
            .collect()
    }

    /// A unit icosphere subdivided `level` times (20·4^level triangles).
    pub fn icosphere(level: u32) -> Mesh {
        let t = (1.0 + 5f32.sqrt()) / 2.0;
        let v = [
            (-1.0, t, 0.0),
            (1.0, t, 0.0),
            (-1.0, -t, 0.0),
            (1.0, -t, 0.0),
            (0.0, -1.0, t),
            (0.0, 1.0, t),
            (0.0, -1.0, -t),
            (0.0, 1.0, -t),
            (t, 0.0, -1.0),
            (t, 0.0, 1.0),
            (-t, 0.0, -1.0),
            (-t, 0.0, 1.0),
        ]
        .map(|(x, y, z)| Vec3::new(x, y, z).normalize());
        let f = [
            [0, 11, 5],
            [0, 5, 1],
            [0, 1, 7],
            [0, 7, 10],
            [0, 10, 11],
            [1, 5, 9],
            [5, 11, 4],
            [11, 10, 2],
            [10, 7, 6],
            [7, 1, 8],
            [3, 9, 4],
            [3, 4, 2],
            [3, 2, 6],
            [3, 6, 8],
            [3, 8, 9],
            [4, 9, 5],
            [2, 4, 11],
            [6, 2, 10],
            [8, 6, 7],
            [9, 8, 1],
        ];
        let mut tris: Vec<[Vec3; 3]> = f.iter().map(|k| k.map(|i| v[i])).collect();
        for _ in 0..level {
            let mut next = Vec::with_capacity(tris.len() * 4);
            for [a, b, c] in tris {
                let (ab, bc, ca) = (
                    (a + b).normalize(),
                    (b + c).normalize(),
                    (c + a).normalize(),
                );
                next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
            }
            tris = next;
        }
        let mut mesh = Mesh::default();
        for t in tris {
            let base = mesh.positions.len() as u32;
            mesh.positions.extend(t);
            mesh.faces.push([base, base + 1, base + 2]);
        }
        mesh
    }
}
