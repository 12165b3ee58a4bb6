//! Render-time structures built from a [`SceneDesc`]: the world's geometry (primitives
//! in flat arrays with their search structure, moving objects with swept bounds), lights,
//! resolved materials and the camera. Immutable and shared by every worker; the geometry
//! is shared between scenes that differ only in shading (see [`build`]).

mod build;
mod dynamic;
mod surfaces;

use super::camera::Camera;
use super::lights::Light;
use crate::accel::clear_cells::ClearCells;
use crate::accel::{Hit, KdTree, LightBuffer, QueryScratch};
use crate::geometry::robust::{gamma, next_float_up};
use crate::geometry::{Ray, RayPrecomp};
use crate::sampling::warp::ShutterCurve;
use crate::scene::{MaterialDesc, RenderSettings};
pub use build::{GeometryKey, RenderOptions};
pub use dynamic::{swept_bounds, DynamicObject, MIN_DYNAMIC_FOR_TREE};
use glam::Vec3;
use std::sync::Arc;
pub use surfaces::{Interaction, SphereAttr, Surfaces, TriAttr, NO_NORMAL};

/// The geometry of a scene: what every ray query searches.
#[derive(Debug)]
pub struct World {
    pub surfaces: Surfaces,
    pub dynamic: Vec<DynamicObject>,
    /// kd-tree over the swept boxes of `dynamic` (with a structure on and enough of them).
    pub dynamic_tree: Option<KdTree>,
    pub dropped_triangles: usize,
    /// Seconds spent building it.
    pub build_s: f64,
    /// What it was built from.
    pub key: GeometryKey,
}

/// Everything a render reads, shared by all workers.
pub struct RenderScene {
    pub settings: RenderSettings,
    pub camera: Camera,
    pub materials: Vec<MaterialDesc>,
    pub world: Arc<World>,
    pub lights: Vec<Light>,
    /// Per light: its light buffer over the static geometry, for a light that stays put
    /// and is cast by one ray (a point light, or an area light without soft shadows) in
    /// a scene searched by a structure and small enough to pay for the build.
    pub light_buffers: Vec<Option<LightBuffer>>,
    /// Per light: which cells of the still geometry nothing can shadow from it, for a
    /// still area light in a still scene that decides from occluder lists.
    pub clear_cells: Vec<Option<ClearCells>>,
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
    /// Seconds spent building the scene, geometry included when it was built for it.
    pub build_s: f64,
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
        let hit = self
            .world
            .surfaces
            .geom
            .closest(ray, 0.0, f32::INFINITY, scratch);
        self.beyond_static(ray, hit, with_lights, scratch)
    }

    /// [`RenderScene::intersect`] for each of up to eight rays (`out[i]` ray i's hit), the
    /// static geometry searched for them together.
    pub fn intersect_rays(
        &self,
        rays: &[Ray],
        with_lights: bool,
        scratch: &mut QueryScratch,
        out: &mut [Option<SceneHit>],
    ) {
        let mut hits = [None; 8];
        let n = rays.len().min(hits.len()).min(out.len());
        let geom = &self.world.surfaces.geom;
        geom.closest_rays(&rays[..n], 0.0, f32::INFINITY, &mut hits[..n], scratch);
        for i in 0..n {
            out[i] = self.beyond_static(&rays[i], hits[i], with_lights, scratch);
        }
    }

    /// The closest hit, given the static one: moving objects and visible lights closer.
    /// (Inlined: returned from a call, the hit went through the stack and was read back
    /// at other widths, a store-forwarding stall per camera ray.)
    #[inline(always)]
    fn beyond_static(
        &self,
        ray: &Ray,
        hit: Option<Hit>,
        with_lights: bool,
        scratch: &mut QueryScratch,
    ) -> Option<SceneHit> {
        let mut best: Option<SceneHit> = hit.map(|hit| SceneHit {
            hit,
            kind: HitKind::Static,
        });
        let mut tmax = best.map_or(f32::INFINITY, |b| b.hit.t);
        if !self.world.dynamic.is_empty() {
            self.intersect_dynamic(ray, &mut tmax, &mut best, scratch);
        }
        if with_lights {
            // A point light has no shape to be seen.
            for (i, l) in self.lights.iter().enumerate().filter(|(_, l)| l.is_area()) {
                if let Some(t) = l.hit_by(ray, tmax) {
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
            let obj = &self.world.dynamic[i as usize];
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
        match &self.world.dynamic_tree {
            Some(tree) => {
                tree.closest(&rp, 0.0, next_float_up(*tmax), |i| {
                    test(i, tmax, best);
                    *tmax
                });
            }
            None => {
                for i in 0..self.world.dynamic.len() as u32 {
                    test(i, tmax, best);
                }
            }
        }
    }

    /// True when a shape (never a light) blocks `ray` for t in (0, tmax), the static shapes
    /// that can block it being among `candidates` (moving objects are tested as usual).
    #[inline]
    pub fn occluded_by_listed(
        &self,
        ray: &Ray,
        tmax: f32,
        candidates: &[u32],
        scratch: &mut QueryScratch,
    ) -> bool {
        if candidates.is_empty() && self.world.dynamic.is_empty() {
            return false;
        }
        (!candidates.is_empty()
            && self
                .world
                .surfaces
                .geom
                .occluded_by_any_of(ray, 0.0, tmax, candidates))
            || self.occluded_by_dynamic(ray, tmax, scratch)
    }

    /// `occluded_by_listed(ray_k, 1, candidates)` for up to eight shadow rays from `origin`
    /// to the light points `ends[axis][k]` at scene time `time`, those of `lanes`: bit k
    /// of the result is ray k's answer (see `Geometry::occluded_by_any_of8`).
    #[inline]
    pub fn occluded_by_listed8(
        &self,
        origin: Vec3,
        ends: &[[f32; 8]; 3],
        lanes: u32,
        time: f32,
        candidates: &[u32],
        scratch: &mut QueryScratch,
    ) -> u32 {
        let mut blocked = if candidates.is_empty() {
            0
        } else {
            self.world
                .surfaces
                .geom
                .occluded_by_any_of8(origin, ends, lanes, 0.0, 1.0, candidates)
        };
        if !self.world.dynamic.is_empty() {
            let mut m = lanes & !blocked;
            while m != 0 {
                let k = m.trailing_zeros() as usize;
                m &= m - 1;
                let end = Vec3::new(ends[0][k], ends[1][k], ends[2][k]);
                if self.occluded_by_dynamic(&Ray::new(origin, end - origin, time), 1.0, scratch) {
                    blocked |= 1 << k;
                }
            }
        }
        blocked
    }

    /// True when a moving object blocks `ray` for t in (0, tmax).
    #[inline]
    pub fn occluded_by_dynamic(&self, ray: &Ray, tmax: f32, scratch: &mut QueryScratch) -> bool {
        if self.world.dynamic.is_empty() {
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
        match &self.world.dynamic_tree {
            Some(tree) => tree.any(&rp, 0.0, tmax, |i| {
                if blocks(&self.world.dynamic[i as usize]) {
                    0.0
                } else {
                    f32::INFINITY
                }
            }),
            None => self.world.dynamic.iter().any(blocks),
        }
    }

    /// Shading record of a surface hit, in world space.
    pub fn interaction(&self, h: &SceneHit, ray: &Ray) -> Interaction {
        match h.kind {
            HitKind::Static => self.world.surfaces.interaction(&h.hit, ray),
            HitKind::Dynamic(i) => {
                let obj = &self.world.dynamic[i as usize];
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
