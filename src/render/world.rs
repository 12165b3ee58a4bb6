//! Render-time structures built once per render from a [`SceneDesc`]: world-space
//! primitives in flat arrays with their kd-tree, moving objects with swept bounds, lights,
//! resolved materials and the camera. Immutable and shared by every worker.

use super::camera::Camera;
use super::lights::{Light, LightShape};
use crate::accel::{AccelKind, Geometry, Hit, KdTree, PrimBounds, PrimSet, QueryScratch};
use crate::geometry::robust::{gamma, next_float_down, next_float_up};
use crate::geometry::{Aabb, Ray, RayPrecomp, SphereGeom, TriVerts};
use crate::sampling::warp::ShutterCurve;
use crate::scene::transform::{compose, scale_of, MotionPath, Rigid};
use crate::scene::*;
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
    pub uv: [f32; 2],
    pub material: u32,
    /// The static triangle this point lies on (u32::MAX for anything else), which rays
    /// leaving the point need not test.
    pub origin_triangle: u32,
}

#[derive(Default)]
struct SurfaceBuilder {
    prims: PrimSet,
    tri_attr: Vec<TriAttr>,
    sphere_attr: Vec<SphereAttr>,
    normals: Vec<Vec3>,
    dropped: usize,
}

impl SurfaceBuilder {
    fn add_shape(&mut self, shape: &ShapeDesc, world_from_object: Affine3A, scale: f32) {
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

    fn finish(self, accel: AccelKind) -> (Surfaces, usize) {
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
                uv,
                material: a.material,
                origin_triangle: hit.prim,
            }
        } else {
            let s = &self.geom.prims.spheres[p - ntri];
            let a = &self.sphere_attr[p - ntri];
            let (pt, err, n) = s.point_error_normal(ray.o, ray.d, hit.t);
            let local = a.object_from_world * n;
            let u = 0.5 + local.z.atan2(local.x) / std::f32::consts::TAU;
            let v = local.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI;
            Interaction {
                p: pt,
                err,
                ng: n,
                ns: n,
                uv: [u, v],
                material: a.material,
                origin_triangle: u32::MAX,
            }
        }
    }
}

/// A rigidly moving object: geometry in its static-transformed frame, moved by its keys.
#[derive(Debug)]
pub struct DynamicObject {
    pub surfaces: Surfaces,
    pub path: MotionPath,
    /// Conservative world-space bounds over the shutter interval.
    pub swept: Aabb,
}

/// The moving objects' swept boxes, as primitives of a kd-tree over them.
struct SweptBoxes<'a>(&'a [DynamicObject]);

impl PrimBounds for SweptBoxes<'_> {
    fn prim_count(&self) -> usize {
        self.0.len()
    }
    fn prim_bounds(&self, i: usize) -> Aabb {
        self.0[i].swept
    }
    fn clipped_bounds(&self, i: usize, b: &Aabb) -> Aabb {
        self.0[i].swept.intersection(b)
    }
}

/// From this many moving objects on, rays find them through a kd-tree over their swept
/// boxes instead of testing every box.
pub const MIN_DYNAMIC_FOR_TREE: usize = 4;

impl DynamicObject {
    /// The ray in the object's frame at the ray's time, and the transform back.
    #[inline]
    pub fn local_ray(&self, ray: &Ray) -> (Ray, Rigid) {
        let m = self.path.at(ray.time);
        let inv = m.rotation.inverse();
        (
            Ray::new(inv * (ray.o - m.translation), inv * ray.d, ray.time),
            m,
        )
    }
}

/// Everything a render reads, shared by all workers.
pub struct RenderScene {
    pub settings: RenderSettings,
    pub camera: Camera,
    pub materials: Vec<MaterialDesc>,
    pub surfaces: Surfaces,
    pub dynamic: Vec<DynamicObject>,
    /// kd-tree over the swept boxes of `dynamic` (with the kd-tree on and enough of them).
    pub dynamic_tree: Option<KdTree>,
    pub lights: Vec<Light>,
    /// Present when motion blur is on and something moves.
    pub shutter: Option<ShutterCurve>,
    /// Scene time of every ray when the shutter is absent.
    pub static_time: f32,
    /// Area lights sampled over their area (false: a single ray to the centre).
    pub soft_shadows: bool,
    /// Per material: are reflection and refraction distributed? Decided before a sample cap,
    /// so that a capped glossy lobe still draws its one ray from the lobe.
    pub distributed: Vec<[bool; 2]>,
    /// Antialiasing samples per pixel when `aa` is on: the 4×4 grid, or fewer uniform
    /// samples over the pixel under a sample cap (the studio's quick passes).
    pub aa_samples: u32,
    pub dropped_triangles: usize,
    pub build_s: f64,
}

/// How a render departs from its file in ways the format cannot express (the studio's
/// toggles and quick passes; the default changes nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// false: area lights cast one shadow ray to their centre.
    pub soft_shadows: bool,
    /// Cap on every effect's sample count (the studio's quick first frames).
    pub sample_cap: Option<u32>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            soft_shadows: true,
            sample_cap: None,
        }
    }
}

/// Conservative world bounds of `local` moved by `path` over `[t0, t1]`: every key
/// segment is split into steps; within a step the rotated box corners stay within
/// |c|·(1 − cos(δ/2)) of their chord and the translation is linear, so the Minkowski sum
/// of the two boxes, grown by that sag, contains the object.
pub fn swept_bounds(local: &Aabb, path: &MotionPath, t0: f32, t1: f32) -> Aabb {
    const STEPS: usize = 32;
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            Vec3::new(
                if k & 1 == 0 { local.min.x } else { local.max.x },
                if k & 2 == 0 { local.min.y } else { local.max.y },
                if k & 4 == 0 { local.min.z } else { local.max.z },
            )
        })
        .collect();
    let radius = corners.iter().map(|c| c.length()).fold(0.0f32, f32::max);
    // Break points: shutter ends and the keys inside the shutter.
    let mut ts = vec![t0];
    ts.extend(path.times.iter().copied().filter(|&t| t > t0 && t < t1));
    ts.push(t1);
    let mut out = Aabb::EMPTY;
    for w in ts.windows(2) {
        for s in 0..STEPS {
            let ta = w[0] + (w[1] - w[0]) * s as f32 / STEPS as f32;
            let tb = w[0] + (w[1] - w[0]) * (s + 1) as f32 / STEPS as f32;
            let (ma, mb) = (path.at(ta), path.at(tb));
            let angle = ma.rotation.angle_between(mb.rotation);
            let sag = radius * (1.0 - (angle * 0.5).cos()) + radius * gamma(8) + 1e-30;
            let mut rot = Aabb::EMPTY;
            for c in &corners {
                rot.grow(ma.rotation * *c);
                rot.grow(mb.rotation * *c);
            }
            let mut tr = Aabb::from_point(ma.translation);
            tr.grow(mb.translation);
            let b = Aabb::new(
                rot.min + tr.min - Vec3::splat(sag),
                rot.max + tr.max + Vec3::splat(sag),
            );
            out = out.union(&b);
        }
    }
    let e = (out.min.abs().max(out.max.abs())) * gamma(4);
    Aabb::new(
        (out.min - e).to_array().map(next_float_down).into(),
        (out.max + e).to_array().map(next_float_up).into(),
    )
}

fn motion_path(keys: &[MotionKey]) -> MotionPath {
    MotionPath {
        times: keys.iter().map(|k| k.time).collect(),
        keys: keys
            .iter()
            .map(|k| Rigid::from_list(&k.transforms))
            .collect(),
    }
}

fn cap(samples: u32, cap: Option<u32>) -> u32 {
    match cap {
        Some(c) => samples.min(c.max(1)),
        None => samples,
    }
}

impl RenderScene {
    /// Builds the render-time scene. Never fails on a parsed description; models and
    /// textures must have been read ([`crate::scene::loader::load_assets`]), or they are
    /// left out.
    pub fn build(desc: &SceneDesc, options: &RenderOptions) -> RenderScene {
        debug_assert!(desc.assets_loaded(), "models and textures are not read");
        let t0 = std::time::Instant::now();
        let mut settings = desc.render.clone();
        let c = options.sample_cap;
        settings.samples = cap(settings.samples, c);
        if let Some(d) = &mut settings.depth_of_field {
            d.samples = cap(d.samples, c);
        }
        if let Some(m) = &mut settings.motion_blur {
            m.samples = cap(m.samples, c);
        }
        let distributed = desc
            .materials
            .iter()
            .map(|m| [m.reflection.is_distributed(), m.refraction.is_distributed()])
            .collect();
        let mut materials = desc.materials.clone();
        for m in &mut materials {
            m.reflection.samples = cap(m.reflection.samples, c);
            m.refraction.samples = cap(m.refraction.samples, c);
        }
        let shutter_curve = settings.motion_blur.as_ref().map(|m| ShutterCurve {
            open: m.open,
            close: m.close,
            ramp: m.ramp,
        });
        let static_time = settings.motion_blur.as_ref().map_or(1.0, |m| m.close);
        let moving = desc.has_dynamic_objects();
        // Motion blur of a scene where nothing moves is the still image: model only that.
        let shutter = if moving { shutter_curve } else { None };

        let mut statics = SurfaceBuilder::default();
        let mut dynamic = Vec::new();
        let mut dropped = 0;
        for shape in &desc.shapes {
            let object = compose(&shape.transforms);
            let scale = scale_of(&shape.transforms);
            match (&shape.motion, &shutter) {
                (Some(keys), Some(sh)) => {
                    let path = motion_path(keys);
                    let mut b = SurfaceBuilder::default();
                    b.add_shape(shape, object, scale);
                    let local = {
                        let mut bb = Aabb::EMPTY;
                        for t in &b.prims.tris {
                            bb = bb.union(&t.bounds());
                        }
                        for s in &b.prims.spheres {
                            bb = bb.union(&s.bounds());
                        }
                        bb
                    };
                    let (surfaces, d) = b.finish(settings.accel);
                    dropped += d;
                    if local.is_empty() {
                        continue;
                    }
                    let swept = swept_bounds(&local, &path, sh.open, sh.close);
                    dynamic.push(DynamicObject {
                        surfaces,
                        path,
                        swept,
                    });
                }
                (Some(keys), None) => {
                    let world = motion_path(keys).at(static_time).to_affine() * object;
                    statics.add_shape(shape, world, scale);
                }
                (None, _) => statics.add_shape(shape, object, scale),
            }
        }
        let lights = desc
            .lights
            .iter()
            .map(|l| {
                let object = compose(&l.transforms);
                let scale = scale_of(&l.transforms);
                let path = l.motion.as_deref().map(motion_path);
                let (shape_object, path) = match (path, &shutter) {
                    (Some(p), Some(_)) => (object, Some(p)),
                    (Some(p), None) => (p.at(static_time).to_affine() * object, None),
                    (None, _) => (object, None),
                };
                let shape = match &l.kind {
                    LightKind::Point => {
                        LightShape::Point(shape_object.transform_point3(Vec3::ZERO))
                    }
                    LightKind::Sphere { radius, .. } => LightShape::Sphere {
                        center: shape_object.transform_point3(Vec3::ZERO),
                        radius: radius * scale,
                    },
                    LightKind::Rectangle { vertices, .. } => {
                        let v = vertices.map(|p| shape_object.transform_point3(p));
                        LightShape::Rect {
                            a: v[0],
                            ab: v[1] - v[0],
                            ad: v[3] - v[0],
                        }
                    }
                };
                Light {
                    shape,
                    color: l.color,
                    samples: cap(l.samples(), c),
                    path,
                }
            })
            .collect();
        let (surfaces, d) = statics.finish(settings.accel);
        dropped += d;
        let dynamic_tree = (settings.accel != AccelKind::None
            && dynamic.len() >= MIN_DYNAMIC_FOR_TREE)
            .then(|| KdTree::build(&SweptBoxes(&dynamic)));
        RenderScene {
            dynamic_tree,
            camera: Camera::new(&settings),
            settings,
            materials,
            surfaces,
            dynamic,
            lights,
            shutter,
            static_time,
            soft_shadows: options.soft_shadows,
            aa_samples: cap(16, c),
            distributed,
            dropped_triangles: dropped,
            build_s: t0.elapsed().as_secs_f64(),
        }
    }
}

/// Which thing a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HitKind {
    Static,
    Dynamic(u32),
    Light(u32),
}

#[derive(Clone, Copy, Debug)]
pub struct SceneHit {
    pub hit: Hit,
    pub kind: HitKind,
}

impl RenderScene {
    /// Closest hit among static geometry, moving objects and visible light shapes.
    #[inline]
    pub fn intersect(
        &self,
        ray: &Ray,
        with_lights: bool,
        scratch: &mut QueryScratch,
    ) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = self
            .surfaces
            .geom
            .closest(ray, 0.0, f32::INFINITY, scratch)
            .map(|hit| SceneHit {
                hit,
                kind: HitKind::Static,
            });
        let mut tmax = best.map_or(f32::INFINITY, |b| b.hit.t);
        if !self.dynamic.is_empty() {
            self.intersect_dynamic(ray, &mut tmax, &mut best, scratch);
        }
        if with_lights {
            for (i, l) in self.lights.iter().enumerate() {
                if let Some(t) = l.at(ray.time).intersect(ray, tmax) {
                    tmax = t;
                    best = Some(SceneHit {
                        hit: Hit {
                            t,
                            prim: 0,
                            b: [0.0; 3],
                        },
                        kind: HitKind::Light(i as u32),
                    });
                }
            }
        }
        best
    }

    /// The closest moving object hit before `tmax`, if any (which then lowers `tmax`). A
    /// moving object wins over the static hit only when strictly closer, and over another
    /// moving object when closer or equal with a lower index, so the tree over swept boxes
    /// and the loop over them pick the same winner.
    fn intersect_dynamic(
        &self,
        ray: &Ray,
        tmax: &mut f32,
        best: &mut Option<SceneHit>,
        scratch: &mut QueryScratch,
    ) {
        let rp = RayPrecomp::new(*ray);
        let mut winner = u32::MAX;
        let mut test = |i: u32, tmax: &mut f32, best: &mut Option<SceneHit>| {
            let obj = &self.dynamic[i as usize];
            let ties = winner != u32::MAX && i < winner;
            let limit = if ties { next_float_up(*tmax) } else { *tmax };
            if obj.swept.intersect(&rp, 0.0, limit).is_none() {
                return;
            }
            let (local, _) = obj.local_ray(ray);
            if let Some(hit) = obj.surfaces.geom.closest(&local, 0.0, limit, scratch) {
                if hit.t < *tmax || (ties && hit.t == *tmax) {
                    *tmax = hit.t;
                    winner = i;
                    *best = Some(SceneHit {
                        hit,
                        kind: HitKind::Dynamic(i),
                    });
                }
            }
        };
        match &self.dynamic_tree {
            Some(tree) => {
                tree.closest(&rp, 0.0, next_float_up(*tmax), |i| {
                    test(i, tmax, best);
                    *tmax
                });
            }
            None => {
                for i in 0..self.dynamic.len() as u32 {
                    test(i, tmax, best);
                }
            }
        }
    }

    /// True when a shape (never a light) other than static triangle `origin_triangle`
    /// blocks `ray` for t in (0, tmax) (see [`Geometry::occluded`]).
    #[inline]
    pub fn occluded_from(
        &self,
        ray: &Ray,
        tmax: f32,
        origin_triangle: u32,
        scratch: &mut QueryScratch,
    ) -> bool {
        self.surfaces
            .geom
            .occluded(ray, 0.0, tmax, origin_triangle, scratch)
            || self.occluded_by_dynamic(ray, tmax, scratch)
    }

    /// `occluded_from` when the static shapes that can block `ray` are known to be among
    /// `candidates` (moving objects are tested as usual).
    #[inline]
    pub fn occluded_by_listed(
        &self,
        ray: &Ray,
        tmax: f32,
        candidates: &[u32],
        scratch: &mut QueryScratch,
    ) -> bool {
        if candidates.is_empty() && self.dynamic.is_empty() {
            return false;
        }
        (!candidates.is_empty()
            && self
                .surfaces
                .geom
                .occluded_by_any_of(&RayPrecomp::new(*ray), 0.0, tmax, candidates))
            || self.occluded_by_dynamic(ray, tmax, scratch)
    }

    /// True when a moving object blocks `ray` for t in (0, tmax).
    #[inline]
    pub fn occluded_by_dynamic(&self, ray: &Ray, tmax: f32, scratch: &mut QueryScratch) -> bool {
        if self.dynamic.is_empty() {
            return false;
        }
        let rp = RayPrecomp::new(*ray);
        let mut blocks = |obj: &DynamicObject| {
            obj.swept.intersect(&rp, 0.0, tmax).is_some() && {
                let (local, _) = obj.local_ray(ray);
                obj.surfaces
                    .geom
                    .occluded(&local, 0.0, tmax, u32::MAX, scratch)
            }
        };
        match &self.dynamic_tree {
            Some(tree) => tree.any(&rp, 0.0, tmax, |i| {
                if blocks(&self.dynamic[i as usize]) {
                    0.0
                } else {
                    f32::INFINITY
                }
            }),
            None => self.dynamic.iter().any(blocks),
        }
    }

    /// Shading record of a surface hit, in world space.
    pub fn interaction(&self, h: &SceneHit, ray: &Ray) -> Interaction {
        match h.kind {
            HitKind::Static => self.surfaces.interaction(&h.hit, ray),
            HitKind::Dynamic(i) => {
                let obj = &self.dynamic[i as usize];
                let (local, m) = obj.local_ray(ray);
                let it = obj.surfaces.interaction(&h.hit, &local);
                let p = m.rotation * it.p + m.translation;
                // Rotation and translation add rounding on top of the local bound.
                let err = (m.rotation * it.err).abs()
                    + it.err
                    + ((m.rotation * it.p).abs() + m.translation.abs() + p.abs()) * gamma(6);
                Interaction {
                    p,
                    err,
                    ng: (m.rotation * it.ng).normalize(),
                    ns: (m.rotation * it.ns).normalize(),
                    // Primitive indices of a moving object are its own, not the scene's.
                    origin_triangle: u32::MAX,
                    ..it
                }
            }
            HitKind::Light(_) => unreachable!("lights have no surface interaction"),
        }
    }
}
