//! One interface for every query a render makes of a set of primitives: closest hit and
//! any hit, one ray or a stream of them, answered by the structure the scene chose (the
//! wide BVH, the thesis's kd-tree, or testing every primitive). Every structure returns
//! exactly what testing every primitive returns, so the choice changes speed, never an
//! image.

use super::bvh::{Bvh8, BvhStack, Region, LANES};
use super::cone::LightCone;
use super::kdtree::{KdTree, PrimBounds};
use super::prims::{Hit, PrimSet};
use crate::geometry::{Aabb, Ray, RayPrecomp};
use glam::Vec3;

/// The structure that answers ray queries (the `Render` element's `accel`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AccelKind {
    /// The wide BVH with SIMD node and leaf tests.
    #[default]
    Bvh,
    /// The thesis's SAH kd-tree.
    KdTree,
    /// Every primitive tested (slow; for checking).
    None,
}

impl AccelKind {
    pub const ALL: [AccelKind; 3] = [AccelKind::Bvh, AccelKind::KdTree, AccelKind::None];

    pub fn name(self) -> &'static str {
        match self {
            AccelKind::Bvh => "bvh",
            AccelKind::KdTree => "kdtree",
            AccelKind::None => "none",
        }
    }

    pub fn from_name(s: &str) -> Option<AccelKind> {
        AccelKind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// The next choice of the studio's `k` key: bvh → kdtree → none → bvh.
    pub fn next(self) -> AccelKind {
        match self {
            AccelKind::Bvh => AccelKind::KdTree,
            AccelKind::KdTree => AccelKind::None,
            AccelKind::None => AccelKind::Bvh,
        }
    }
}

enum Index {
    Bvh(Bvh8),
    KdTree(KdTree),
    None,
}

/// Size and shape of a built structure, for `--stats` and the studio.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AccelStats {
    pub kind: AccelKind,
    pub nodes: usize,
    pub leaves: usize,
    pub max_depth: usize,
    pub prims: usize,
    /// Primitive references in leaves (a kd-tree repeats primitives that straddle splits).
    pub refs: usize,
    pub bytes: usize,
}

/// What a worker keeps between queries so that none allocates.
#[derive(Default)]
pub struct QueryScratch {
    bvh: BvhStack,
    gather: Vec<u32>,
}

impl QueryScratch {
    /// Queries with this scratch add the ticks of their primitive tests to the thread's
    /// count (`crate::timing`), for a render that splits its time into phases.
    pub fn set_time_leaves(&mut self, on: bool) {
        self.bvh.set_time_leaves(on);
    }
}

/// Runs `f`, its ticks counted as leaf tests when `on`.
#[inline(always)]
fn leaf_timed<T>(on: bool, f: impl FnOnce() -> T) -> T {
    if !on {
        return f();
    }
    let start = crate::timing::ticks();
    let r = f();
    crate::timing::add_leaf_ticks_since(start);
    r
}

/// Primitives with the structure that searches them.
pub struct Geometry {
    pub prims: PrimSet,
    index: Index,
    /// In a small scene (see [`Geometry::occluders_in_cone`]), every primitive's box,
    /// eight to a group in lanes (the boxes the cone tests of a triangle and of a sphere
    /// form); None in a larger one.
    small_lanes: Option<Vec<BoxLanes>>,
}

/// Eight primitives' boxes in lanes; `valid` marks the lanes that hold one.
struct BoxLanes {
    lo: [[f32; LANES]; 3],
    hi: [[f32; LANES]; 3],
    valid: u32,
}

/// `boxes` in groups of eight lanes, the empty ones (degenerate or never hit) masked.
fn box_lanes(boxes: &[Aabb]) -> Vec<BoxLanes> {
    boxes
        .chunks(LANES)
        .map(|chunk| {
            let mut lanes = BoxLanes {
                lo: [[0.0; LANES]; 3],
                hi: [[0.0; LANES]; 3],
                valid: 0,
            };
            for (l, b) in chunk.iter().enumerate() {
                for a in 0..3 {
                    lanes.lo[a][l] = b.min[a];
                    lanes.hi[a][l] = b.max[a];
                }
                lanes.valid |= (!b.is_empty() as u32) << l;
            }
            lanes
        })
        .collect()
}

impl std::fmt::Debug for Geometry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Geometry({:?}, {} prims)", self.kind(), self.prims.len())
    }
}

/// Scenes up to this many primitives answer the shadow rays to a light from a list of the
/// primitives that can block any of them (built once per shading point and light) by
/// testing every primitive's box: with a handful of objects, setting up each traversal
/// costs more than testing the few candidates (usually none).
pub const MAX_PRIMS_FOR_OCCLUDER_LISTS: usize = 64;

/// Larger scenes gather the list from the BVH, for lights sampled by several rays, and
/// give up (the rays then take the tree) past this many candidates: each candidate costs
/// every ray a primitive test, a traversal costs about four.
pub const MAX_OCCLUDER_CANDIDATES: usize = 12;

impl Geometry {
    pub fn new(prims: PrimSet, kind: AccelKind) -> Geometry {
        let index = match kind {
            AccelKind::Bvh => Index::Bvh(Bvh8::build(&prims.tris, &prims.spheres)),
            AccelKind::KdTree => Index::KdTree(KdTree::build(&prims)),
            AccelKind::None => Index::None,
        };
        // Built for every structure: `none` casts its rays without lists, but decides
        // with them, as the others do, where nothing can block a light.
        let small_lanes = (prims.len() <= MAX_PRIMS_FOR_OCCLUDER_LISTS).then(|| {
            let boxes: Vec<Aabb> = (0..prims.len())
                .map(|i| {
                    let b = prims.prim_bounds(i);
                    // Never hit (the structures leave it out too): what no cone meets.
                    let finite = b.min.is_finite() && b.max.is_finite();
                    if finite {
                        b
                    } else {
                        Aabb::EMPTY
                    }
                })
                .collect();
            box_lanes(&boxes)
        });
        Geometry {
            prims,
            index,
            small_lanes,
        }
    }

    pub fn kind(&self) -> AccelKind {
        match self.index {
            Index::Bvh(_) => AccelKind::Bvh,
            Index::KdTree(_) => AccelKind::KdTree,
            Index::None => AccelKind::None,
        }
    }

    pub fn stats(&self) -> AccelStats {
        let prims = self.prims.len();
        match &self.index {
            Index::Bvh(b) => {
                let s = b.stats();
                AccelStats {
                    kind: AccelKind::Bvh,
                    nodes: s.nodes,
                    leaves: s.leaves,
                    max_depth: s.max_depth,
                    prims: s.prims,
                    refs: s.prims,
                    bytes: s.bytes,
                }
            }
            Index::KdTree(t) => {
                let s = t.stats();
                AccelStats {
                    kind: AccelKind::KdTree,
                    nodes: s.nodes,
                    leaves: s.leaves,
                    max_depth: s.max_depth,
                    prims: s.prims,
                    refs: s.refs,
                    bytes: s.bytes,
                }
            }
            Index::None => AccelStats {
                kind: AccelKind::None,
                prims,
                refs: prims,
                ..AccelStats::default()
            },
        }
    }

    /// Closest hit with t in `[tmin, tmax)`; equal t goes to the lower primitive index.
    #[inline]
    pub fn closest(&self, ray: &Ray, tmin: f32, tmax: f32, s: &mut QueryScratch) -> Option<Hit> {
        match &self.index {
            Index::Bvh(b) => b.closest(ray, tmin, tmax, &mut s.bvh),
            Index::KdTree(tree) => {
                let r = RayPrecomp::new(*ray);
                let mut best = Hit { t: tmax, ..NO_HIT };
                let timed = s.bvh.time_leaves();
                tree.closest(&r, tmin, tmax, |p| {
                    leaf_timed(timed, || self.prims.test_closest(p, &r, tmin, &mut best));
                    best.t
                });
                (best.prim != u32::MAX && best.t < tmax).then_some(best)
            }
            Index::None => leaf_timed(s.bvh.time_leaves(), || {
                let r = RayPrecomp::new(*ray);
                let mut best = Hit { t: tmax, ..NO_HIT };
                for p in 0..self.prims.len() as u32 {
                    self.prims.test_closest(p, &r, tmin, &mut best);
                }
                (best.prim != u32::MAX && best.t < tmax).then_some(best)
            }),
        }
    }

    /// [`Geometry::closest`] for each of up to eight rays with one interval (`out[i]` ray
    /// i's hit): the wide BVH tests them together where it can.
    pub fn closest_rays(
        &self,
        rays: &[Ray],
        tmin: f32,
        tmax: f32,
        out: &mut [Option<Hit>],
        s: &mut QueryScratch,
    ) {
        if let Index::Bvh(b) = &self.index {
            if b.closest_rays_together(rays, tmin, tmax, out, &s.bvh) {
                return;
            }
        }
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.closest(r, tmin, tmax, s);
        }
    }

    /// True when a primitive other than `skip` is hit with t in `[tmin, tmax)`. (The planar
    /// triangle a ray leaves from cannot block it: its origin is offset off the plane, to
    /// the side it travels to; skipping it saves a test per leaf it spans.)
    #[inline]
    pub fn occluded(
        &self,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        s: &mut QueryScratch,
    ) -> bool {
        self.occluder(ray, tmin, tmax, skip, s).is_some()
    }

    /// A primitive other than `skip` that blocks the ray for t in `[tmin, tmax)`, if any:
    /// `occluded`'s answer with the primitive that gave it (the first the search met).
    #[inline]
    pub fn occluder(
        &self,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        s: &mut QueryScratch,
    ) -> Option<u32> {
        match &self.index {
            Index::Bvh(b) => b.occluder(ray, tmin, tmax, skip, &mut s.bvh),
            Index::KdTree(tree) => {
                let r = RayPrecomp::new(*ray);
                let timed = s.bvh.time_leaves();
                let mut found = None;
                tree.any(&r, tmin, tmax, |p| {
                    if p != skip && leaf_timed(timed, || self.prims.blocks(p, &r, tmin, tmax)) {
                        found = Some(p);
                        tmin
                    } else {
                        f32::INFINITY
                    }
                });
                found
            }
            Index::None => leaf_timed(s.bvh.time_leaves(), || {
                let r = RayPrecomp::new(*ray);
                (0..self.prims.len() as u32)
                    .find(|&p| p != skip && self.prims.blocks(p, &r, tmin, tmax))
            }),
        }
    }

    /// `closest` for each of `n` queries in order: `query(i)` gives ray i with its
    /// interval, or `None` (a miss), and `out(i, hit)` takes the answer. With the BVH the
    /// loop runs inside its SIMD code.
    pub fn closest_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, Option<Hit>),
        s: &mut QueryScratch,
    ) {
        if let Index::Bvh(b) = &self.index {
            return b.closest_each(n, query, out, &mut s.bvh);
        }
        for i in 0..n {
            let hit = query(i).and_then(|(r, t0, t1)| self.closest(r, t0, t1, s));
            out(i, hit);
        }
    }

    /// `occluded` (skipping no primitive) for each of `n` queries, as `closest_each`.
    pub fn occluded_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, bool),
        s: &mut QueryScratch,
    ) {
        if let Index::Bvh(b) = &self.index {
            return b.occluded_each(n, query, out, &mut s.bvh);
        }
        for i in 0..n {
            let blocked = query(i).is_some_and(|(r, t0, t1)| self.occluded(r, t0, t1, u32::MAX, s));
            out(i, blocked);
        }
    }

    /// Collects into `out` every primitive (but `skip`) that can block a segment from
    /// `apex` to any point of the ball (`centre`, `radius`), for the `rays` shadow rays of
    /// one shading point to one light: those whose boxes may meet the segments (see
    /// [`LightCone`]): from every box in a small scene, from the BVH in a larger one.
    /// Returns false (and `out` is meaningless) when there is no list to be had: a light
    /// cast by one ray, another structure, too many candidates, the apex at or inside the
    /// ball; then shadow rays go through the tree as usual. The
    /// test is conservative, so testing only `out` gives exactly the tree's answer for
    /// every such segment.
    #[allow(clippy::too_many_arguments)]
    pub fn occluders_in_cone(
        &self,
        apex: Vec3,
        centre: Vec3,
        radius: f32,
        rays: u32,
        skip: u32,
        out: &mut Vec<u32>,
        s: &mut QueryScratch,
    ) -> bool {
        out.clear();
        // One ray is cheaper through the tree (with the shadow cache) than listed, even
        // in a scene of five primitives: the bounding-sphere list cost shadows_point 2.5 %
        // and the Mitsuba peer scene 4.1 % more instructions.
        if rays < 2 {
            return false;
        }
        let (small, bvh) = match (&self.small_lanes, &self.index) {
            (_, Index::None) => return false,
            (Some(lanes), _) => (Some(lanes), None),
            (None, Index::Bvh(b)) => (None, Some(b)),
            _ => return false,
        };
        let Some(cone) = LightCone::new(apex, centre, radius) else {
            return false;
        };
        if let Some(small_lanes) = small {
            self.each_small_candidate(small_lanes, &cone, skip, |i| {
                out.push(i);
                true
            });
            return true;
        }
        bvh.is_some_and(|b| b.gather(&cone, skip, MAX_OCCLUDER_CANDIDATES, out, &mut s.gather))
    }

    /// True when the scene is small enough for occluder lists from its boxes (at most
    /// [`MAX_PRIMS_FOR_OCCLUDER_LISTS`] primitives) and nothing of it but `skip` can block
    /// a segment from `apex` to the ball (`centre`, `radius`): the answer
    /// `occluders_in_cone` gives as an empty list, whatever the structure (`none`
    /// included), so that what the integrator decides from it is the same in every one.
    pub fn cone_is_clear(&self, apex: Vec3, centre: Vec3, radius: f32, skip: u32) -> bool {
        let (Some(small_lanes), Some(cone)) =
            (&self.small_lanes, LightCone::new(apex, centre, radius))
        else {
            return false;
        };
        let mut clear = true;
        self.each_small_candidate(small_lanes, &cone, skip, |_| {
            clear = false;
            false
        });
        clear
    }

    /// Calls `f` with every primitive but `skip` that may block a segment of `cone`, in
    /// index order, while it returns true: eight boxes a test, then `may_reach_triangle`
    /// and `may_reach_sphere` lane by lane.
    #[inline]
    fn each_small_candidate(
        &self,
        small_lanes: &[BoxLanes],
        cone: &LightCone,
        skip: u32,
        mut f: impl FnMut(u32) -> bool,
    ) {
        let ntris = self.prims.tris.len();
        for (g, lanes) in small_lanes.iter().enumerate() {
            let mut m = cone.may_reach_boxes(&lanes.lo, &lanes.hi) & lanes.valid;
            while m != 0 {
                let i = g * LANES + m.trailing_zeros() as usize;
                m &= m - 1;
                let faces = i < ntris || {
                    let s = &self.prims.spheres[i - ntris];
                    cone.may_face_sphere(s) && cone.may_meet_sphere(s)
                };
                if i as u32 != skip && faces && !f(i as u32) {
                    return;
                }
            }
        }
    }

    /// True when the scene decides from its boxes what can block a light (see
    /// [`Geometry::cone_is_clear`]).
    pub fn lists_from_boxes(&self) -> bool {
        self.small_lanes.is_some()
    }

    /// True when primitive `prim` blocks the ray for t in `[tmin, tmax)`: the test every
    /// structure's any-hit query makes of it, so a primitive that blocks here makes that
    /// query answer true.
    #[inline]
    pub fn prim_blocks(&self, prim: u32, r: &RayPrecomp, tmin: f32, tmax: f32) -> bool {
        (prim as usize) < self.prims.len() && self.prims.blocks(prim, r, tmin, tmax)
    }

    /// True when one of `candidates` blocks the ray for t in `[tmin, tmax)`. The
    /// triangle test's constants are made only when a triangle is among them (the
    /// sphere test reads the ray alone).
    #[inline]
    pub fn occluded_by_any_of(&self, ray: &Ray, tmin: f32, tmax: f32, candidates: &[u32]) -> bool {
        let ntris = self.prims.tris.len();
        let mut rp: Option<RayPrecomp> = None;
        candidates.iter().any(|&p| {
            if (p as usize) < ntris {
                let r = rp.get_or_insert_with(|| RayPrecomp::new(*ray));
                self.prims.blocks(p, r, tmin, tmax)
            } else {
                let s = &self.prims.spheres[p as usize - ntris];
                s.intersect(ray.o, ray.d, tmin, tmax).is_some()
            }
        })
    }

    /// `occluded_by_any_of(ray_k, tmin, tmax, candidates)` for up to eight rays from
    /// `origin` to the points `ends[axis][k]` (ray k's direction is its end less the
    /// origin), those of `lanes`: bit k of the result is ray k's answer. Spheres take four
    /// rays at a time (`SphereGeom::hits4`, each lane the one ray's test); a ray found
    /// blocked is not tested again.
    pub fn occluded_by_any_of8(
        &self,
        origin: Vec3,
        ends: &[[f32; 8]; 3],
        lanes: u32,
        tmin: f32,
        tmax: f32,
        candidates: &[u32],
    ) -> u32 {
        let ntris = self.prims.tris.len();
        // As `lp - origin` in a Vec3: one f32 subtraction per coordinate.
        let dirs: [[f32; 8]; 3] = [0, 1, 2].map(|a| ends[a].map(|e| e - origin[a]));
        // The triangle test's constants, made for a ray when a triangle first needs them.
        let mut precomp: [Option<RayPrecomp>; 8] = [None; 8];
        let mut blocked = 0u32;
        for &p in candidates {
            let open = lanes & !blocked;
            if open == 0 {
                break;
            }
            if (p as usize) < ntris {
                let mut m = open;
                while m != 0 {
                    let k = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let r = precomp[k].get_or_insert_with(|| {
                        let d = Vec3::new(dirs[0][k], dirs[1][k], dirs[2][k]);
                        RayPrecomp::new(Ray::new(origin, d, 0.0))
                    });
                    if self.prims.blocks(p, r, tmin, tmax) {
                        blocked |= 1 << k;
                    }
                }
            } else {
                let s = &self.prims.spheres[p as usize - ntris];
                for h in 0..2 {
                    let live = (open >> (4 * h)) & 0xf;
                    if live != 0 {
                        let d4 = dirs.map(|axis| [0, 1, 2, 3].map(|l| axis[4 * h + l]));
                        blocked |= s.hits4(origin, d4, tmin, tmax, live) << (4 * h);
                    }
                }
            }
        }
        blocked
    }
}

const NO_HIT: Hit = Hit {
    t: f32::INFINITY,
    prim: u32::MAX,
    b: [0.0; 3],
};
