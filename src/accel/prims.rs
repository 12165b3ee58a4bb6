//! The static primitives of a scene in flat arrays (triangles first, then spheres) and
//! the closest-hit / any-hit queries over them, through the kd-tree or by brute force.

use super::kdtree::{KdStats, KdTree, PrimBounds};
use crate::geometry::triangle::clip_triangle_bounds;
use crate::geometry::{Aabb, RayPrecomp, SphereGeom, TriVerts};
use glam::Vec3;

/// Minimal record of a hit: traversal returns this; shading details are built later.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub prim: u32,
    /// Barycentrics of vertices 0, 1, 2 (triangles only).
    pub b: [f32; 3],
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
    fn test_closest(&self, prim: u32, r: &RayPrecomp, tmin: f32, best: &mut Hit) {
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
            if t < best.t || (t == best.t && prim < best.prim) {
                *best = Hit { t, prim, b };
            }
        }
    }

    #[inline]
    fn blocks(&self, prim: u32, r: &RayPrecomp, tmin: f32, tmax: f32) -> bool {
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

/// How the static primitives are searched.
#[derive(Clone, Debug)]
pub enum Accel {
    KdTree(KdTree),
    /// Every primitive is tested (the reference the kd-tree must match).
    BruteForce,
}

/// Primitives with their search structure.
#[derive(Clone, Debug)]
pub struct StaticGeometry {
    pub prims: PrimSet,
    pub accel: Accel,
    /// Bounding spheres (centre, radius) of every primitive, kept for small scenes only
    /// (see [`StaticGeometry::occluders_in_cone`]).
    bounding_spheres: Option<Vec<(Vec3, f32)>>,
}

/// Scenes up to this many primitives answer the shadow rays to a light from a list of the
/// primitives that can block any of them (built once per shading point and light), instead
/// of the kd-tree: with a handful of objects, setting up each traversal costs more than
/// testing the few candidates (usually none).
pub const MAX_PRIMS_FOR_OCCLUDER_LISTS: usize = 64;

const NO_HIT: Hit = Hit {
    t: f32::INFINITY,
    prim: u32::MAX,
    b: [0.0; 3],
};

impl StaticGeometry {
    pub fn new(prims: PrimSet, use_kdtree: bool) -> Self {
        let accel = if use_kdtree {
            Accel::KdTree(KdTree::build(&prims))
        } else {
            Accel::BruteForce
        };
        let bounding_spheres =
            (use_kdtree && prims.len() <= MAX_PRIMS_FOR_OCCLUDER_LISTS).then(|| {
                (0..prims.len())
                    .map(|i| {
                        let b = prims.prim_bounds(i);
                        if b.is_empty() || !b.min.is_finite() || !b.max.is_finite() {
                            // Never hit (the tree leaves it out too): a sphere no cone meets.
                            (Vec3::ZERO, f32::NEG_INFINITY)
                        } else {
                            let c = (b.min + b.max) * 0.5;
                            (c, (b.max - b.min).length() * 0.5)
                        }
                    })
                    .collect()
            });
        StaticGeometry {
            prims,
            accel,
            bounding_spheres,
        }
    }

    /// Collects into `out` every primitive (but `skip`) that can block a segment from
    /// `apex` to any point of the ball (`centre`, `radius`): the ones whose bounding
    /// spheres meet the ball's tangent cone from `apex`, truncated beyond the ball.
    /// Returns false (and `out` is meaningless) when the scene is not small, or the apex
    /// is at or inside the ball; then shadow rays go through the tree as usual. The test
    /// is conservative (inflated by far more than its rounding error), so testing only
    /// `out` gives exactly the tree's answer for every such segment.
    pub fn occluders_in_cone(
        &self,
        apex: Vec3,
        centre: Vec3,
        radius: f32,
        skip: u32,
        out: &mut Vec<u32>,
    ) -> bool {
        out.clear();
        let Some(spheres) = &self.bounding_spheres else {
            return false;
        };
        let to = centre - apex;
        let dist = to.length();
        let radius = radius * (1.0 + 1e-4);
        if !(dist > radius * 1.01) || !dist.is_finite() {
            return false;
        }
        let axis = to / dist;
        let sin = radius / dist;
        let cos2 = (1.0 - sin * sin).max(0.0);
        let reach = dist + radius;
        for (i, &(c, r)) in spheres.iter().enumerate() {
            if i as u32 == skip || r == f32::NEG_INFINITY {
                continue;
            }
            let v = c - apex;
            // Slack for rounding, from the L1 norm (≥ the length, and needs no root).
            let r = r + 1e-4 * (v.abs().element_sum() + r) + 1e-30;
            let t = v.dot(axis);
            if t > reach + r {
                continue;
            }
            let len2 = v.length_squared();
            if len2 > r * r {
                // perp·cos − t·sin, with perp the centre's distance from the axis, is its
                // distance from the cone's surface line (a lower bound of its distance from
                // the cone behind the apex too). It exceeds r when r + t·sin < 0, or else
                // when perp²·cos² > (r + t·sin)², compared without roots.
                let rhs = r + t * sin;
                let perp2 = (len2 - t * t).max(0.0);
                if rhs < 0.0 || perp2 * cos2 > rhs * rhs {
                    continue;
                }
            }
            out.push(i as u32);
        }
        true
    }

    /// True when one of `candidates` blocks the ray for t in `[tmin, tmax)`.
    #[inline]
    pub fn occluded_by_any_of(
        &self,
        r: &RayPrecomp,
        tmin: f32,
        tmax: f32,
        candidates: &[u32],
    ) -> bool {
        candidates
            .iter()
            .any(|&p| self.prims.blocks(p, r, tmin, tmax))
    }

    pub fn kd_stats(&self) -> KdStats {
        match &self.accel {
            Accel::KdTree(t) => t.stats(),
            Accel::BruteForce => KdStats::default(),
        }
    }

    /// Closest hit with t in `[tmin, tmax)`.
    #[inline]
    pub fn closest(&self, r: &RayPrecomp, tmin: f32, tmax: f32) -> Option<Hit> {
        let mut best = Hit { t: tmax, ..NO_HIT };
        match &self.accel {
            Accel::KdTree(tree) => {
                tree.closest(r, tmin, tmax, |p| {
                    self.prims.test_closest(p, r, tmin, &mut best);
                    best.t
                });
            }
            Accel::BruteForce => {
                for p in 0..self.prims.len() as u32 {
                    self.prims.test_closest(p, r, tmin, &mut best);
                }
            }
        }
        (best.prim != u32::MAX && best.t < tmax).then_some(best)
    }

    /// True when anything is hit with t in `[tmin, tmax)`.
    #[inline]
    pub fn occluded(&self, r: &RayPrecomp, tmin: f32, tmax: f32) -> bool {
        self.occluded_skipping(r, tmin, tmax, u32::MAX)
    }

    /// `occluded`, not testing primitive `skip`: the planar triangle a ray leaves from
    /// cannot block it (its origin is offset off the plane, to the side it travels to),
    /// so the answer is the same and a test per leaf it spans is saved.
    #[inline]
    pub fn occluded_skipping(&self, r: &RayPrecomp, tmin: f32, tmax: f32, skip: u32) -> bool {
        match &self.accel {
            Accel::KdTree(tree) => tree.any(r, tmin, tmax, |p| {
                if p != skip && self.prims.blocks(p, r, tmin, tmax) {
                    tmin
                } else {
                    f32::INFINITY
                }
            }),
            Accel::BruteForce => (0..self.prims.len() as u32)
                .any(|p| p != skip && self.prims.blocks(p, r, tmin, tmax)),
        }
    }
}
