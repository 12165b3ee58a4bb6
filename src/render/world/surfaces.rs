//! Primitives in flat arrays with their search structure and per-primitive shading data,
//! and the shading record of a hit.

use crate::accel::{AccelKind, Geometry, Hit, PrimSet};
use crate::geometry::{Ray, SphereGeom, TriVerts};
use crate::scene::{ShapeDesc, ShapeKind};
use glam::{Affine3A, Quat, Vec3};

pub const NO_NORMAL: u32 = u32::MAX;

/// Shading data of one triangle (kept apart from the vertices traversal reads).
#[derive(Clone, Copy, Debug)]
pub struct TriAttr {
    /// Indices into `Surfaces::normals`, or NO_NORMAL.
    pub n: [u32; 3],
    pub uv: [[f32; 2]; 3],
    pub material: u32,
}

#[derive(Clone, Copy, Debug)]
pub struct SphereAttr {
    pub material: u32,
    /// Rotation from world to the sphere's own frame (for its u, v).
    pub object_from_world: Quat,
}

/// Primitives with their search structure and shading data.
#[derive(Debug)]
pub struct Surfaces {
    pub geom: Geometry,
    pub tri_attr: Vec<TriAttr>,
    pub sphere_attr: Vec<SphereAttr>,
    pub normals: Vec<Vec3>,
}

/// What the integrator needs of a surface point.
#[derive(Clone, Copy, Debug)]
pub struct Interaction {
    pub p: Vec3,
    /// Absolute error bound of `p` per axis.
    pub err: Vec3,
    /// Geometric normal: outwards for spheres, by winding for triangles (unit).
    pub ng: Vec3,
    /// Interpolated normal (unit, on the same side as `ng`).
    pub ns: Vec3,
    /// Where the texture coordinates come from (see [`Interaction::uv`]).
    pub uv: Uv,
    pub material: u32,
    /// The static triangle this point lies on (u32::MAX for anything else), which rays
    /// leaving the point need not test.
    pub origin_triangle: u32,
}

/// A point's texture coordinates, or what they are computed from when a texture asks
/// (a sphere's take an arc tangent and an arc cosine, and few materials have a texture).
#[derive(Clone, Copy, Debug)]
pub enum Uv {
    At([f32; 2]),
    /// The unit normal in the sphere's own frame.
    OnSphere(Vec3),
}

impl Interaction {
    /// The texture coordinates (u, v) of the point.
    pub fn uv(&self) -> [f32; 2] {
        match self.uv {
            Uv::At(uv) => uv,
            Uv::OnSphere(local) => [
                0.5 + local.z.atan2(local.x) / std::f32::consts::TAU,
                local.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
            ],
        }
    }
}

#[derive(Default)]
pub(super) struct SurfaceBuilder {
    pub(super) prims: PrimSet,
    tri_attr: Vec<TriAttr>,
    sphere_attr: Vec<SphereAttr>,
    normals: Vec<Vec3>,
    dropped: usize,
}

impl SurfaceBuilder {
    pub(super) fn add_shape(&mut self, shape: &ShapeDesc, world_from_object: Affine3A, scale: f32) {
        let material = shape.material as u32;
        let rot = Quat::from_mat3a(&world_from_object.matrix3.mul_scalar(1.0 / scale)).normalize();
        match &shape.kind {
            ShapeKind::Sphere { radius } => {
                self.prims.spheres.push(SphereGeom {
                    center: world_from_object.transform_point3(Vec3::ZERO),
                    radius: radius * scale,
                });
                self.sphere_attr.push(SphereAttr {
                    material,
                    object_from_world: rot.inverse(),
                });
            }
            ShapeKind::Triangle { vertices } => {
                let p = vertices.map(|v| world_from_object.transform_point3(v.p));
                let mut n = [NO_NORMAL; 3];
                if vertices.iter().all(|v| v.n.is_some()) {
                    for k in 0..3 {
                        n[k] = self.normals.len() as u32;
                        self.normals
                            .push((rot * vertices[k].n.unwrap_or(Vec3::Z)).normalize());
                    }
                }
                let uv = if vertices.iter().all(|v| v.uv.is_some()) {
                    vertices.map(|v| v.uv.unwrap_or([0.0, 0.0]))
                } else {
                    DEFAULT_UV
                };
                self.push_tri(TriVerts(p), n, uv, material);
            }
            // An unread model (the loader was not run) has no triangles to add.
            ShapeKind::Model { mesh: None, .. } => {}
            ShapeKind::Model {
                mesh: Some(mesh), ..
            } => {
                let base = self.normals.len() as u32;
                if let Some(ns) = &mesh.normals {
                    for n in ns {
                        let w = rot * *n;
                        self.normals.push(if w.length_squared() > 0.0 {
                            w.normalize()
                        } else {
                            Vec3::ZERO
                        });
                    }
                }
                let pos: Vec<Vec3> = mesh
                    .positions
                    .iter()
                    .map(|p| world_from_object.transform_point3(*p))
                    .collect();
                for f in &mesh.faces {
                    let verts = f.map(|i| pos[i as usize]);
                    let n = if mesh.normals.is_some() {
                        let idx = f.map(|i| base + i);
                        // Zero-length normals in the file fall back to the geometric normal.
                        if idx.iter().all(|&i| self.normals[i as usize] != Vec3::ZERO) {
                            idx
                        } else {
                            [NO_NORMAL; 3]
                        }
                    } else {
                        [NO_NORMAL; 3]
                    };
                    let uv = match &mesh.uvs {
                        Some(t) => f.map(|i| t[i as usize]),
                        None => DEFAULT_UV,
                    };
                    self.push_tri(TriVerts(verts), n, uv, material);
                }
            }
        }
    }

    fn push_tri(&mut self, t: TriVerts, n: [u32; 3], uv: [[f32; 2]; 3], material: u32) {
        // Zero-area triangles can never be hit and have no normal: drop them (counted).
        if t.is_degenerate() || !t.0.iter().all(|p| p.is_finite()) {
            self.dropped += 1;
            return;
        }
        self.prims.tris.push(t);
        self.tri_attr.push(TriAttr { n, uv, material });
    }

    pub(super) fn finish(self, accel: AccelKind) -> (Surfaces, usize) {
        (
            Surfaces {
                geom: Geometry::new(self.prims, accel),
                tri_attr: self.tri_attr,
                sphere_attr: self.sphere_attr,
                normals: self.normals,
            },
            self.dropped,
        )
    }
}

const DEFAULT_UV: [[f32; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

impl Surfaces {
    /// Full shading record of a hit (built once, for the winner).
    pub fn interaction(&self, hit: &Hit, ray: &Ray) -> Interaction {
        let ntri = self.geom.prims.tris.len();
        let p = hit.prim as usize;
        if p < ntri {
            let tri = &self.geom.prims.tris[p];
            let a = &self.tri_attr[p];
            let (pt, err) = tri.point_and_error(hit.b);
            let ng = tri.cross().normalize();
            let ns = if a.n[0] != NO_NORMAL {
                let n = self.normals[a.n[0] as usize] * hit.b[0]
                    + self.normals[a.n[1] as usize] * hit.b[1]
                    + self.normals[a.n[2] as usize] * hit.b[2];
                let n = if n.length_squared() > 0.0 {
                    n.normalize()
                } else {
                    ng
                };
                // Keep the shading normal on the geometric side (pbrt-v4 §10.1: else shading
                // and the offset origin disagree about which side the point lies on).
                if n.dot(ng) < 0.0 {
                    -n
                } else {
                    n
                }
            } else {
                ng
            };
            let uv = [
                a.uv[0][0] * hit.b[0] + a.uv[1][0] * hit.b[1] + a.uv[2][0] * hit.b[2],
                a.uv[0][1] * hit.b[0] + a.uv[1][1] * hit.b[1] + a.uv[2][1] * hit.b[2],
            ];
            Interaction {
                p: pt,
                err,
                ng,
                ns,
                uv: Uv::At(uv),
                material: a.material,
                origin_triangle: hit.prim,
            }
        } else {
            let s = &self.geom.prims.spheres[p - ntri];
            let a = &self.sphere_attr[p - ntri];
            let (pt, err, n) = s.point_error_normal(ray.o, ray.d, hit.t);
            Interaction {
                p: pt,
                err,
                ng: n,
                ns: n,
                uv: Uv::OnSphere(a.object_from_world * n),
                material: a.material,
                origin_triangle: u32::MAX,
            }
        }
    }
}
