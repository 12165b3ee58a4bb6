//! The primitives of a scene in flat arrays (triangles first, then spheres), with the
//! per-primitive tests every structure uses, so that every structure answers alike.

use super::kdtree::PrimBounds;
use crate::geometry::triangle::clip_triangle_bounds;
use crate::geometry::{Aabb, RayPrecomp, SphereGeom, TriVerts};

/// Minimal record of a hit: traversal returns this; shading details are built later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    /// Barycentrics of vertices 0, 1, 2 (triangles only).
    pub b: [f32; 3],
}

impl Hit {
    /// Takes the hit of `prim` at `t` (barycentrics from `b`) if it is closer: the lower
    /// t, an equal t to the lower primitive, so that every structure and every order of
    /// tests gives the same hit. True when it was taken.
    #[inline(always)]
    pub fn take_closer(&mut self, t: f32, prim: u32, b: impl FnOnce() -> [f32; 3]) -> bool {
        let closer = t < self.t || (t == self.t && prim < self.prim);
        if closer {
            *self = Hit { t, prim, b: b() };
        }
        closer
    }
}

#[derive(Clone, Debug, Default)]
pub struct PrimSet {
    pub tris: Vec<TriVerts>,
    pub spheres: Vec<SphereGeom>,
}

impl PrimBounds for PrimSet {
    fn prim_count(&self) -> usize {
        self.tris.len() + self.spheres.len()
    }

    fn prim_bounds(&self, i: usize) -> Aabb {
        if i < self.tris.len() {
            let t = &self.tris[i];
            if t.is_degenerate() {
                return Aabb::EMPTY;
            }
            t.bounds()
        } else {
            self.spheres[i - self.tris.len()].bounds()
        }
    }

    fn clipped_bounds(&self, i: usize, b: &Aabb) -> Aabb {
        if i < self.tris.len() {
            clip_triangle_bounds(&self.tris[i], b)
        } else {
            self.spheres[i - self.tris.len()].bounds().intersection(b)
        }
    }
}

impl PrimSet {
    pub fn len(&self) -> usize {
        self.prim_count()
    }

    pub fn is_empty(&self) -> bool {
        self.prim_count() == 0
    }

    /// Tests one primitive; a hit at exactly `best.t` replaces `best` only for a lower prim
    /// index, so every traversal order picks the same winner.
    #[inline]
    pub(super) fn test_closest(&self, prim: u32, r: &RayPrecomp, tmin: f32, best: &mut Hit) {
        let limit = crate::geometry::robust::next_float_up(best.t);
        let p = prim as usize;
        let cand = if p < self.tris.len() {
            self.tris[p].intersect(r, tmin, limit).map(|h| (h.t, h.b))
        } else {
            self.spheres[p - self.tris.len()]
                .intersect(r.ray.o, r.ray.d, tmin, limit)
                .map(|t| (t, [0.0; 3]))
        };
        if let Some((t, b)) = cand {
            best.take_closer(t, prim, || b);
        }
    }

    #[inline]
    pub(super) fn blocks(&self, prim: u32, r: &RayPrecomp, tmin: f32, tmax: f32) -> bool {
        let p = prim as usize;
        if p < self.tris.len() {
            self.tris[p].intersect(r, tmin, tmax).is_some()
        } else {
            self.spheres[p - self.tris.len()]
                .intersect(r.ray.o, r.ray.d, tmin, tmax)
                .is_some()
        }
    }
}
