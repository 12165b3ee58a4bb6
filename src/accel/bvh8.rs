//! A wide bounding-volume hierarchy over triangles: a binned-SAH binary tree collapsed to
//! eight children per node (Wald, Benthin, Boulos 2008; Embree's layout). With AVX2 a node's
//! eight boxes are tested in one pass and a leaf's eight triangles run the kd-tree's
//! watertight test together, with its operations in its order (no fused multiply-adds), so
//! every value is bit-identical; lanes where that test takes its f64 fallback (an edge
//! function exactly 0) are left to the scalar test. Hits (t, prim, barycentrics) therefore
//! equal brute force exactly.

use super::prims::Hit;
use crate::geometry::robust::{far_inflation, gamma, next_float_up};
use crate::geometry::{Aabb, Ray, RayPrecomp, TriVerts};
use glam::Vec3;

const WIDTH: usize = 8;
const LANES: usize = 8;
const BINS: usize = 32;
const LEAF: u32 = 1 << 31;
const NO_CHILD: u32 = u32::MAX;
/// Subtrees at least this large are built on two threads.
const PARALLEL_MIN: usize = 4096;
/// Below this binary depth splits follow the SAH; deeper ones take the object median, so
/// the depth stays O(log N) on any input (e.g. exponentially spaced triangles).
const SAH_DEPTH: usize = 48;

/// Eight child boxes in lanes: `planes[axis][lane]` the low bounds, `planes[3 + axis]` the
/// high ones, so a ray picks its near and far plane of each axis by index, once; unused
/// lanes hold the empty box, which no ray meets, and `NO_CHILD`.
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(64))]
struct Node {
    planes: [[f32; WIDTH]; 6],
    child: [u32; WIDTH],
}

const EMPTY_NODE: Node = Node {
    planes: [
        [f32::INFINITY; WIDTH],
        [f32::INFINITY; WIDTH],
        [f32::INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
    ],
    child: [NO_CHILD; WIDTH],
};

/// Up to eight triangles in lanes: `v[vertex][axis][lane]`, `prim` u32::MAX when unused.
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(32))]
struct Packet {
    v: [[[f32; LANES]; 3]; 3],
    prim: [u32; LANES],
}

impl Packet {
    #[inline(always)]
    fn tri(&self, lane: usize) -> TriVerts {
        let v = &self.v;
        TriVerts([0, 1, 2].map(|k| Vec3::new(v[k][0][lane], v[k][1][lane], v[k][2][lane])))
    }

    #[inline(always)]
    fn valid_lanes(&self) -> u32 {
        let mut m = 0;
        for (l, &p) in self.prim.iter().enumerate() {
            m |= ((p != u32::MAX) as u32) << l;
        }
        m
    }
}

/// Size figures of a built hierarchy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    pub prims: usize,
    pub max_depth: usize,
    pub bytes: usize,
}

/// The scratch stack of a traversal, kept by the caller so queries allocate nothing.
#[derive(Default)]
pub struct BvhStack(Vec<(u32, f32)>);

/// A traversal's view of its stack: entries (child, key) in a slice sized for the deepest
/// traversal, and the depth in a local, so pushes neither check capacity nor store a
/// length through a pointer.
struct Stack<'s> {
    buf: &'s mut [(u32, f32)],
    sp: usize,
}

impl<'s> Stack<'s> {
    #[inline(always)]
    fn new(store: &'s mut BvhStack, capacity: usize) -> Self {
        if store.0.len() < capacity {
            store.0.resize(capacity, (NO_CHILD, 0.0));
        }
        Stack {
            buf: &mut store.0,
            sp: 0,
        }
    }

    #[inline(always)]
    fn push(&mut self, item: (u32, f32)) {
        self.buf[self.sp] = item;
        self.sp += 1;
    }

    #[inline(always)]
    fn pop(&mut self) -> Option<(u32, f32)> {
        if self.sp == 0 {
            return None;
        }
        self.sp -= 1;
        Some(self.buf[self.sp])
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bvh8 {
    nodes: Vec<Node>,
    packets: Vec<Packet>,
    stats: BvhStats,
    /// AVX2 was found on this CPU when the hierarchy was built.
    simd: bool,
}

enum BuildNode {
    Leaf { start: usize, len: usize },
    Inner(Box<[(BuildNode, Aabb); 2]>),
}

struct Builder<'a> {
    bounds: &'a [Aabb],
    centroids: &'a [Vec3],
}

impl Builder<'_> {
    fn bounds_of(&self, refs: &[u32]) -> (Aabb, Aabb) {
        let mut b = Aabb::EMPTY;
        let mut c = Aabb::EMPTY;
        for &r in refs {
            b = b.union(&self.bounds[r as usize]);
            c.grow(self.centroids[r as usize]);
        }
        (b, c)
    }

    /// Builds the subtree over `refs` (which start at `offset` in the final order).
    fn build(&self, refs: &mut [u32], offset: usize, depth: usize) -> (BuildNode, Aabb) {
        let (bounds, cbounds) = self.bounds_of(refs);
        if refs.len() <= LANES {
            let leaf = BuildNode::Leaf {
                start: offset,
                len: refs.len(),
            };
            return (leaf, bounds);
        }
        let nl = if depth < SAH_DEPTH {
            self.sah_partition(refs, &cbounds)
        } else {
            None
        }
        .unwrap_or_else(|| self.median_partition(refs, &cbounds));
        let (left, right) = refs.split_at_mut(nl);
        let (l, r) = if left.len().min(right.len()) >= PARALLEL_MIN {
            rayon::join(
                || self.build(left, offset, depth + 1),
                || self.build(right, offset + nl, depth + 1),
            )
        } else {
            (
                self.build(left, offset, depth + 1),
                self.build(right, offset + nl, depth + 1),
            )
        };
        (BuildNode::Inner(Box::new([l, r])), bounds)
    }

    /// Binned SAH over the centroids (cost of a side: area × packets of eight); returns the
    /// size of the left part after partitioning, or None when every centroid coincides.
    fn sah_partition(&self, refs: &mut [u32], cb: &Aabb) -> Option<usize> {
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            let ext = cb.max[axis] - cb.min[axis];
            if !(ext > 0.0) {
                continue;
            }
            let scale = BINS as f32 / ext;
            let bin = |r: u32| bin_of(self.centroids[r as usize][axis], cb.min[axis], scale);
            let mut counts = [0usize; BINS];
            let mut boxes = [Aabb::EMPTY; BINS];
            for &r in refs.iter() {
                let b = bin(r);
                counts[b] += 1;
                boxes[b] = boxes[b].union(&self.bounds[r as usize]);
            }
            // right_cost[i]: cost of bins i.. as one side.
            let mut right_cost = [0.0f32; BINS];
            let (mut acc, mut n) = (Aabb::EMPTY, 0usize);
            for i in (1..BINS).rev() {
                acc = acc.union(&boxes[i]);
                n += counts[i];
                right_cost[i] = if n > 0 {
                    acc.surface_area() * n.div_ceil(LANES) as f32
                } else {
                    f32::INFINITY
                };
            }
            let (mut acc, mut n) = (Aabb::EMPTY, 0usize);
            for i in 1..BINS {
                acc = acc.union(&boxes[i - 1]);
                n += counts[i - 1];
                if n == 0 || n == refs.len() {
                    continue;
                }
                let cost = acc.surface_area() * n.div_ceil(LANES) as f32 + right_cost[i];
                if best.is_none_or(|(c, _, _)| cost < c) {
                    best = Some((cost, axis, i));
                }
            }
        }
        let (_, axis, split) = best?;
        let scale = BINS as f32 / (cb.max[axis] - cb.min[axis]);
        let left = partition_in_place(refs, |r| {
            bin_of(self.centroids[r as usize][axis], cb.min[axis], scale) < split
        });
        Some(left)
    }

    /// Halves `refs` at the median centroid along the widest axis (index breaks ties).
    fn median_partition(&self, refs: &mut [u32], cb: &Aabb) -> usize {
        let e = cb.extent();
        let axis = if e.x >= e.y && e.x >= e.z {
            0
        } else if e.y >= e.z {
            1
        } else {
            2
        };
        let mid = refs.len() / 2;
        refs.select_nth_unstable_by(mid, |&a, &b| {
            let (ca, cb) = (
                self.centroids[a as usize][axis],
                self.centroids[b as usize][axis],
            );
            ca.total_cmp(&cb).then(a.cmp(&b))
        });
        mid
    }
}

#[inline]
fn bin_of(c: f32, min: f32, scale: f32) -> usize {
    (((c - min) * scale) as usize).min(BINS - 1)
}

/// Moves the items satisfying `left` to the front (order within each side is stable),
/// returning how many there are.
fn partition_in_place(refs: &mut [u32], left: impl Fn(u32) -> bool) -> usize {
    let (l, r): (Vec<u32>, Vec<u32>) = refs.iter().partition(|&&x| left(x));
    let n = l.len();
    refs[..n].copy_from_slice(&l);
    refs[n..].copy_from_slice(&r);
    n
}

/// Relative costs of testing a wide node and a leaf packet, for the collapse.
const NODE_COST: f32 = 1.0;
const PACKET_COST: f32 = 1.0;

/// How a binary subtree is laid out in wide nodes, chosen by dynamic programming to
/// minimise the SAH cost (Ylitie, Karras, Laine 2017): `spread[j]` is the least cost of
/// the subtree when it may take up to j lanes of its parent, `split[j]` how many of those
/// go to the left child (0: the subtree takes one lane, as a leaf or its own wide node).
/// Greedy collapsing (open the largest child) left 45 % of the bunny's nodes with two
/// children; this fills them.
struct Plan<'a> {
    node: &'a BuildNode,
    bounds: Aabb,
    spread: [f32; WIDTH + 1],
    split: [u8; WIDTH + 1],
    kids: Option<Box<[Plan<'a>; 2]>>,
}

impl<'a> Plan<'a> {
    fn new(node: &'a BuildNode, bounds: Aabb) -> Plan<'a> {
        let area = bounds.surface_area();
        match node {
            BuildNode::Leaf { len, .. } => Plan {
                node,
                bounds,
                spread: [area * PACKET_COST * len.div_ceil(LANES) as f32; WIDTH + 1],
                split: [0; WIDTH + 1],
                kids: None,
            },
            BuildNode::Inner(k) => {
                let kids = Box::new([Plan::new(&k[0].0, k[0].1), Plan::new(&k[1].0, k[1].1)]);
                // dist[j]: the two children share j lanes; best[j] the left child's share.
                let mut dist = [f32::INFINITY; WIDTH + 1];
                let mut best = [0u8; WIDTH + 1];
                for j in 2..=WIDTH {
                    for left in 1..j {
                        let c = kids[0].spread[left] + kids[1].spread[j - left];
                        if c < dist[j] {
                            dist[j] = c;
                            best[j] = left as u8;
                        }
                    }
                }
                let single = area * NODE_COST + dist[WIDTH];
                let mut spread = [single; WIDTH + 1];
                let mut split = [0u8; WIDTH + 1];
                for j in 2..=WIDTH {
                    if dist[j] < single {
                        spread[j] = dist[j];
                        split[j] = best[j];
                    }
                }
                // The node's own lanes when it becomes a wide node: its best use of eight.
                split[0] = best[WIDTH];
                Plan {
                    node,
                    bounds,
                    spread,
                    split,
                    kids: Some(kids),
                }
            }
        }
    }

    /// The lanes of the wide node this (inner) subtree becomes.
    fn own_lanes<'p>(&'p self, out: &mut Vec<&'p Plan<'a>>) {
        if let Some(k) = &self.kids {
            let left = self.split[0] as usize;
            k[0].lanes(left, out);
            k[1].lanes(WIDTH - left, out);
        }
    }

    /// The lanes this subtree takes when it may use up to `j` of its parent's.
    fn lanes<'p>(&'p self, j: usize, out: &mut Vec<&'p Plan<'a>>) {
        match (&self.kids, self.split[j]) {
            (Some(k), left) if left > 0 => {
                k[0].lanes(left as usize, out);
                k[1].lanes(j - left as usize, out);
            }
            _ => out.push(self),
        }
    }
}

/// The ray in the form both node tests use.
#[derive(Clone, Copy)]
struct NodeRay {
    o: [f32; 3],
    inv: [f32; 3],
    /// Per axis, the index in `Node::planes` of the plane the ray enters by and of the one
    /// it leaves by.
    near: [usize; 3],
    far: [usize; 3],
}

impl Bvh8 {
    /// Builds over every triangle that can be hit (degenerate and non-finite ones are left
    /// out, as the kd-tree does). Triangle i keeps index i in the hits.
    pub fn build(tris: &[TriVerts]) -> Bvh8 {
        let bounds: Vec<Aabb> = tris
            .iter()
            .map(|t| {
                if t.is_degenerate() {
                    Aabb::EMPTY
                } else {
                    t.bounds()
                }
            })
            .collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut refs: Vec<u32> = (0..tris.len() as u32)
            .filter(|&i| {
                let b = &bounds[i as usize];
                !b.is_empty() && b.min.is_finite() && b.max.is_finite()
            })
            .collect();
        let builder = Builder {
            bounds: &bounds,
            centroids: &centroids,
        };
        let (root, root_bounds) = builder.build(&mut refs, 0, 0);
        let mut bvh = Bvh8 {
            nodes: Vec::new(),
            packets: Vec::new(),
            stats: BvhStats {
                prims: refs.len(),
                ..BvhStats::default()
            },
            simd: simd_available(),
        };
        let plan = Plan::new(&root, root_bounds);
        match &root {
            BuildNode::Leaf { len: 0, .. } => {
                bvh.emit_lanes(&[], tris, &refs, 1);
            }
            BuildNode::Leaf { .. } => {
                bvh.emit_lanes(&[&plan], tris, &refs, 1);
            }
            BuildNode::Inner(_) => {
                bvh.emit(&plan, tris, &refs, 1);
            }
        }
        bvh.stats.nodes = bvh.nodes.len();
        bvh.stats.leaves = bvh.packets.len();
        bvh.stats.bytes = bvh.nodes.len() * std::mem::size_of::<Node>()
            + bvh.packets.len() * std::mem::size_of::<Packet>();
        bvh
    }

    /// Writes the wide node `plan` (an inner binary node) with the lanes its plan chose,
    /// then their subtrees depth first; returns the node's index.
    /// Writes the wide node `plan` (an inner binary node) with the lanes its plan chose.
    fn emit(&mut self, plan: &Plan, tris: &[TriVerts], refs: &[u32], depth: usize) -> u32 {
        let mut lanes = Vec::with_capacity(WIDTH);
        plan.own_lanes(&mut lanes);
        self.emit_lanes(&lanes, tris, refs, depth)
    }

    fn emit_lanes(
        &mut self,
        lanes: &[&Plan],
        tris: &[TriVerts],
        refs: &[u32],
        depth: usize,
    ) -> u32 {
        let me = self.nodes.len();
        self.nodes.push(EMPTY_NODE);
        self.fill(me, lanes, tris, refs, depth);
        me as u32
    }

    /// Fills node `me`: first the packets of all its leaf lanes and the slots of all its
    /// inner lanes, each group contiguous (siblings a ray crosses together share cache
    /// lines and prefetch streams), then the inner lanes' subtrees.
    fn fill(&mut self, me: usize, lanes: &[&Plan], tris: &[TriVerts], refs: &[u32], depth: usize) {
        self.stats.max_depth = self.stats.max_depth.max(depth);
        let mut inner = Vec::new();
        for (lane, plan) in lanes.iter().enumerate() {
            let child = match plan.node {
                BuildNode::Leaf { start, len } => {
                    // Unused lanes hold NaN vertices, which every lane test rejects, so a
                    // leaf test needs no lane mask (reading `prim` for one was a cache miss).
                    let mut p = Packet {
                        v: [[[f32::NAN; LANES]; 3]; 3],
                        prim: [u32::MAX; LANES],
                    };
                    for (l, &prim) in refs[*start..start + len].iter().enumerate() {
                        let t = &tris[prim as usize];
                        for k in 0..3 {
                            for a in 0..3 {
                                p.v[k][a][l] = t.0[k][a];
                            }
                        }
                        p.prim[l] = prim;
                    }
                    self.packets.push(p);
                    LEAF | (self.packets.len() as u32 - 1)
                }
                BuildNode::Inner(_) => {
                    self.nodes.push(EMPTY_NODE);
                    inner.push((self.nodes.len() - 1, *plan));
                    (self.nodes.len() - 1) as u32
                }
            };
            let n = &mut self.nodes[me];
            for a in 0..3 {
                n.planes[a][lane] = plan.bounds.min[a];
                n.planes[3 + a][lane] = plan.bounds.max[a];
            }
            n.child[lane] = child;
        }
        for (slot, plan) in inner {
            let mut sub = Vec::with_capacity(WIDTH);
            plan.own_lanes(&mut sub);
            self.fill(slot, &sub, tris, refs, depth + 1);
        }
    }

    pub fn stats(&self) -> BvhStats {
        self.stats
    }

    /// Uses the portable node and leaf tests even where AVX2 exists (for tests that compare
    /// the two paths).
    pub fn without_simd(mut self) -> Self {
        self.simd = false;
        self
    }

    pub fn uses_simd(&self) -> bool {
        self.simd
    }

    /// Each level of the path down holds at most seven waiting children, and a node with
    /// eight hit children has all eight on the stack for a moment.
    fn stack_capacity(&self) -> usize {
        (WIDTH - 1) * self.stats.max_depth + 1
    }

    /// Closest hit with t in `[tmin, tmax)`; equal t goes to the lower prim index.
    pub fn closest(&self, r: &Ray, tmin: f32, tmax: f32, stack: &mut BvhStack) -> Option<Hit> {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: `simd` is set only when the CPU reported AVX2 at build time.
            return unsafe { simd::closest(self, r, tmin, tmax, stack) };
        }
        self.closest_with::<Portable>(r, tmin, tmax, stack)
    }

    /// True when a triangle other than `skip` is hit with t in `[tmin, tmax)`.
    pub fn occluded(&self, r: &Ray, tmin: f32, tmax: f32, skip: u32, stack: &mut BvhStack) -> bool {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: as in `closest`.
            return unsafe { simd::occluded(self, r, tmin, tmax, skip, stack) };
        }
        self.occluded_with::<Portable>(r, tmin, tmax, skip, stack)
    }

    /// `closest` for each of `n` queries in order: `query(i)` gives ray i with its
    /// interval, or `None` for no query (reported as a miss), and `out(i, hit)` takes the
    /// answer. The answers are `closest`'s; the loop runs inside the SIMD code so the
    /// traversal inlines into it (no call and no argument spills per ray).
    pub fn closest_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, Option<Hit>),
        stack: &mut BvhStack,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: as in `closest`.
            return unsafe { simd::closest_each(self, n, &query, &mut out, stack) };
        }
        for i in 0..n {
            let hit =
                query(i).and_then(|(r, t0, t1)| self.closest_with::<Portable>(r, t0, t1, stack));
            out(i, hit);
        }
    }

    /// `occluded` (skipping no triangle) for each of `n` queries, as `closest_each`.
    pub fn occluded_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, bool),
        stack: &mut BvhStack,
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.simd {
            // SAFETY: as in `closest`.
            return unsafe { simd::occluded_each(self, n, &query, &mut out, stack) };
        }
        for i in 0..n {
            let blocked = query(i).is_some_and(|(r, t0, t1)| {
                self.occluded_with::<Portable>(r, t0, t1, u32::MAX, stack)
            });
            out(i, blocked);
        }
    }

    #[inline(always)]
    fn closest_with<K: Kernel>(
        &self,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stack: &mut BvhStack,
    ) -> Option<Hit> {
        let mut best = Hit {
            t: tmax,
            prim: u32::MAX,
            b: [0.0; 3],
        };
        if self.stats.prims == 0 || !(tmin < tmax) {
            return None;
        }
        // Built here, not passed in: the fields then stay in registers (reading a struct the
        // caller had just stored stalled on store forwarding). The watertight constants wait
        // for the first leaf.
        let kr = K::prepare(&node_ray(ray), tmin);
        let mut leaf_ray: Option<LeafState<K>> = None;
        let scale = far_inflation();
        // Boxes entered after `box_limit` cannot hold a hit at or before the best t (the
        // far inflation also covers this product and its folding into 1/d in the short
        // node test).
        let mut limit = tmax;
        let mut box_limit = tmax * scale;
        let mut stack = Stack::new(stack, self.stack_capacity());
        let mut cur = 0u32;
        'walk: loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mask, tn) = K::node(node, &kr, box_limit);
                if mask != 0 {
                    cur = next_child(self, node, mask, &tn, &mut stack);
                    continue;
                }
            } else {
                let p = &self.packets[(cur & !LEAF) as usize];
                let LeafState { rp, ray: lr, out } =
                    leaf_ray.get_or_insert_with(|| LeafState::new(ray, K::inv(&kr)));
                let (mut hit, scalar) = K::leaf(p, lr, tmin, limit, out);
                while hit != 0 {
                    let l = hit.trailing_zeros() as usize;
                    hit &= hit - 1;
                    let (t, prim) = (out.t[l], p.prim[l]);
                    if t < best.t || (t == best.t && prim < best.prim) {
                        let b = [out.b[0][l], out.b[1][l], out.b[2][l]];
                        best = Hit { t, prim, b };
                        limit = next_float_up(best.t);
                        box_limit = limit * scale;
                    }
                }
                let mut cand = scalar;
                while cand != 0 {
                    let l = cand.trailing_zeros() as usize;
                    cand &= cand - 1;
                    let prim = p.prim[l];
                    let r = rp.get_or_insert_with(|| scalar_constants(ray));
                    if let Some(h) = p.tri(l).intersect(r, tmin, limit) {
                        if h.t < best.t || (h.t == best.t && prim < best.prim) {
                            best = Hit {
                                t: h.t,
                                prim,
                                b: h.b,
                            };
                            limit = next_float_up(best.t);
                            box_limit = limit * scale;
                        }
                    }
                }
            }
            while let Some((c, t)) = stack.pop() {
                if t <= box_limit {
                    cur = c;
                    continue 'walk;
                }
            }
            break;
        }
        (best.prim != u32::MAX).then_some(best)
    }

    #[inline(always)]
    fn occluded_with<K: Kernel>(
        &self,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        stack: &mut BvhStack,
    ) -> bool {
        if self.stats.prims == 0 || !(tmin < tmax) {
            return false;
        }
        // Built here, not passed in: the fields then stay in registers (reading a struct the
        // caller had just stored stalled on store forwarding). The watertight constants wait
        // for the first leaf.
        let kr = K::prepare(&node_ray(ray), tmin);
        let mut leaf_ray: Option<LeafState<K>> = None;
        let box_limit = tmax * far_inflation();
        let mut stack = Stack::new(stack, self.stack_capacity());
        let mut cur = 0u32;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mask, tn) = K::node(node, &kr, box_limit);
                if mask != 0 {
                    // Farthest entry first: a ray leaving a surface usually crosses the boxes
                    // around its origin without a hit, and its blocker lies farther on
                    // (bunny shadow rays: 2.36 -> 3.25 Mrays/s against index order, median of
                    // 7; nearest first was slower than index order).
                    let key = tn.map(|t| -t);
                    cur = next_child(self, node, mask, &key, &mut stack);
                    continue;
                }
            } else {
                let p = &self.packets[(cur & !LEAF) as usize];
                let LeafState { rp, ray: lr, out } =
                    leaf_ray.get_or_insert_with(|| LeafState::new(ray, K::inv(&kr)));
                let (mut hit, scalar) = K::leaf(p, lr, tmin, tmax, out);
                while hit != 0 {
                    let l = hit.trailing_zeros() as usize;
                    hit &= hit - 1;
                    if p.prim[l] != skip {
                        return true;
                    }
                }
                let mut cand = scalar;
                while cand != 0 {
                    let l = cand.trailing_zeros() as usize;
                    cand &= cand - 1;
                    let r = rp.get_or_insert_with(|| scalar_constants(ray));
                    if p.prim[l] != skip && p.tri(l).intersect(r, tmin, tmax).is_some() {
                        return true;
                    }
                }
            }
            match stack.pop() {
                Some((c, _)) => cur = c,
                None => return false,
            }
        }
    }
}

/// Of the children in `mask` (at least one), returns the one with the smallest `key` and
/// pushes the others so they pop in increasing key order; stack entries carry their key.
/// One child needs no stack and two need one compare; more are sorted on the stack itself.
#[inline(always)]
fn next_child(
    bvh: &Bvh8,
    node: &Node,
    mut mask: u32,
    key: &[f32; WIDTH],
    stack: &mut Stack,
) -> u32 {
    let a = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    if mask == 0 {
        return node.child[a];
    }
    let b = mask.trailing_zeros() as usize;
    mask &= mask - 1;
    let (ka, kb) = (key[a], key[b]);
    let (ca, cb) = (node.child[a], node.child[b]);
    // Written as selects so they compile to conditional moves, not a branch.
    let a_first = ka <= kb;
    let (near, far) = (
        if a_first { ca } else { cb },
        (if a_first { cb } else { ca }, if a_first { kb } else { ka }),
    );
    bvh.prefetch(far.0);
    stack.push(far);
    if mask == 0 {
        return near;
    }
    // Three or more: the pushed run, farthest at the bottom, grows by insertion.
    let base = stack.sp - 1;
    stack.push((near, if a_first { ka } else { kb }));
    while mask != 0 {
        let l = mask.trailing_zeros() as usize;
        mask &= mask - 1;
        let item = (node.child[l], key[l]);
        bvh.prefetch(item.0);
        let mut j = stack.sp;
        stack.push(item);
        let buf = &mut *stack.buf;
        while j > base && buf[j - 1].1 < item.1 {
            buf[j] = buf[j - 1];
            j -= 1;
        }
        buf[j] = item;
    }
    // The nearest is on top: visit it now (it was prefetched with the rest).
    stack.pop().map_or(NO_CHILD, |(c, _)| c)
}

impl Bvh8 {
    /// Hints the cache to load a child that waits on the stack (no effect on results; a
    /// no-op off x86-64): nodes and leaves are visited in random order, so they miss.
    #[inline(always)]
    fn prefetch(&self, child: u32) {
        // Both addresses are formed and one chosen by a select (a branch on the child kind
        // mispredicted); `wrapping_add` never dereferences, and an address past an array
        // (`NO_CHILD` is never pushed) would only be a useless hint.
        let idx = (child & !LEAF) as usize;
        let node = self.nodes.as_ptr().wrapping_add(idx).cast::<u8>();
        let packet = self.packets.as_ptr().wrapping_add(idx).cast::<u8>();
        let ptr = if child & LEAF == 0 { node } else { packet };
        // Five lines: a packet's size; for a node the fifth is its neighbour's first.
        for k in 0..5 {
            super::cache::prefetch(ptr.wrapping_add(64 * k));
        }
    }
}

fn node_ray(ray: &Ray) -> NodeRay {
    let (inv, neg) = crate::geometry::ray::reciprocal_and_signs(ray.d);
    NodeRay {
        o: ray.o.to_array(),
        inv: inv.to_array(),
        near: [0, 1, 2].map(|a| if neg[a] { 3 + a } else { a }),
        far: [0, 1, 2].map(|a| if neg[a] { a } else { 3 + a }),
    }
}

fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The per-node and per-leaf tests a traversal is instantiated with, and the per-ray
/// constants they share (prepared once per ray).
trait Kernel {
    type Ray;
    /// What the leaf test needs, built at a ray's first leaf (most primary rays reach none).
    type LeafRay;
    fn prepare(r: &NodeRay, tmin: f32) -> Self::Ray;
    /// The ray's 1/d, read back from its prepared form (keeping `NodeRay` alive across
    /// the traversal for this cost registers on the node path).
    fn inv(r: &Self::Ray) -> [f32; 3];
    /// From the ray and its 1/d (as in `NodeRay`).
    fn prepare_leaf(r: &Ray, inv: [f32; 3]) -> Self::LeafRay;
    /// Lanes whose box the ray meets within `[tmin, tmax]`, and each lane's entry t.
    fn node(n: &Node, r: &Self::Ray, tmax: f32) -> (u32, [f32; WIDTH]);
    /// The watertight test on a packet's lanes for t in `[tmin, tmax)`, with the scalar
    /// test's operations in its order: returns (lanes hit, with t and barycentrics in
    /// `out`; lanes the scalar test must decide, where its f64 fallback applies).
    fn leaf(p: &Packet, r: &Self::LeafRay, tmin: f32, tmax: f32, out: &mut LeafOut) -> (u32, u32);
}

/// What a ray's leaf tests need, built at its first leaf (most primary rays reach none):
/// the kernel's constants, the lane results, and the scalar test's constants, built only
/// when a lane needs that test.
struct LeafState<K: Kernel> {
    rp: Option<RayPrecomp>,
    ray: K::LeafRay,
    out: LeafOut,
}

impl<K: Kernel> LeafState<K> {
    #[inline(always)]
    fn new(ray: &Ray, inv: [f32; 3]) -> Self {
        LeafState {
            rp: None,
            ray: K::prepare_leaf(ray, inv),
            out: LeafOut::default(),
        }
    }
}

/// The scalar test's constants, out of line: only lanes with an exactly zero edge function
/// (and every lane of the portable kernel) need them.
#[inline(never)]
fn scalar_constants(ray: &Ray) -> RayPrecomp {
    RayPrecomp::new(*ray)
}

/// Per-lane results of a leaf test.
#[derive(Default)]
struct LeafOut {
    t: [f32; LANES],
    b: [[f32; LANES]; 3],
}

struct Portable;

impl Kernel for Portable {
    type Ray = (NodeRay, f32);
    type LeafRay = ();

    #[inline(always)]
    fn prepare(r: &NodeRay, tmin: f32) -> Self::Ray {
        (*r, tmin)
    }

    #[inline(always)]
    fn inv(r: &Self::Ray) -> [f32; 3] {
        r.0.inv
    }

    #[inline(always)]
    fn prepare_leaf(_r: &Ray, _inv: [f32; 3]) {}

    #[inline(always)]
    fn node(n: &Node, (r, tmin): &Self::Ray, tmax: f32) -> (u32, [f32; WIDTH]) {
        let (r, tmin) = (r, *tmin);
        let scale = far_inflation();
        let mut tn = [tmin; WIDTH];
        let mut tf = [tmax; WIDTH];
        for a in 0..3 {
            let (near, far) = (&n.planes[r.near[a]], &n.planes[r.far[a]]);
            for l in 0..WIDTH {
                // A NaN distance (origin on the plane, direction 0 on this axis) constrains
                // nothing, as in the scalar slab test.
                let t0 = (near[l] - r.o[a]) * r.inv[a];
                let t1 = (far[l] - r.o[a]) * r.inv[a] * scale;
                tn[l] = if t0 > tn[l] { t0 } else { tn[l] };
                tf[l] = if t1 < tf[l] { t1 } else { tf[l] };
            }
        }
        let mut mask = 0;
        for l in 0..WIDTH {
            mask |= ((tn[l] <= tf[l]) as u32) << l;
        }
        (mask, tn)
    }

    #[inline(always)]
    fn leaf(p: &Packet, _r: &(), _tmin: f32, _tmax: f32, _out: &mut LeafOut) -> (u32, u32) {
        (0, p.valid_lanes())
    }
}

#[cfg(target_arch = "x86_64")]
mod simd {
    use super::*;
    use std::arch::x86_64::*;

    /// `SHORT`: the node test with the shorter dependency chain: one fused multiply-add per
    /// distance, p·inv − o·inv, with the per-ray addend o·inv moved past the exact product
    /// in the safe direction (`padded_product`), so each distance has one rounding where the
    /// sequential test has two or three; the far inflation folded into the reciprocal; the
    /// min/max reduced as trees. Valid when no slab distance can be NaN and no addend
    /// overflows (`short_test_applies`). Other rays, axis parallel ones for instance, take
    /// the sequential test, which ignores NaN distances. On hitting primary rays the chain
    /// per node is what the time goes to (no cache misses to hide it behind).
    struct Avx2<const SHORT: bool>;

    /// True when the short node test applies to a ray: 1/d finite and normal, and
    /// o·(1/d) finite even with the far inflation (so no addend is infinite before its
    /// padding, and no distance NaN). It divides again rather than take `NodeRay`'s 1/d:
    /// sharing that one division measured 45 more instructions per incoherent ray (the
    /// traversal's code came out differently), for 3 fewer.
    #[inline(always)]
    pub(super) fn short_test_applies(r: &Ray) -> bool {
        let inv = glam::Vec3A::ONE / glam::Vec3A::from(r.d);
        let far = glam::Vec3A::from(r.o) * (inv * far_inflation());
        inv.abs().cmpge(glam::Vec3A::splat(f32::MIN_POSITIVE)).all()
            && inv.is_finite()
            && far.is_finite()
    }

    /// Per axis, o·m rounded up and rounded down: the rounded product moved by at least
    /// one ulp each way (|p|·2⁻²² plus the smallest normal, for zero and subnormal
    /// products), so the exact product lies between them. A plane's distance
    /// p·m − addend in one fused multiply-add then errs only by its one rounding, and by the
    /// addend's error in the safe direction (up for entry planes, down for exit planes).
    #[inline(always)]
    pub(super) fn product_bounds(o: [f32; 3], m: [f32; 3]) -> ([f32; 3], [f32; 3]) {
        let p = glam::Vec3A::from_array(o) * glam::Vec3A::from_array(m);
        let pad = p.abs() * (2.0f32).powi(-22) + glam::Vec3A::splat(f32::MIN_POSITIVE);
        ((p + pad).to_array(), (p - pad).to_array())
    }

    /// The ray's constants in broadcast form, built once: broadcasting them per node from
    /// a struct just written on the stack stalled on store forwarding.
    pub(super) struct AvxRay {
        o: [__m256; 3],
        inv: [__m256; 3],
        /// `inv` times the far inflation (the short test only).
        inv_far: [__m256; 3],
        /// o·inv rounded up and o·inv_far rounded down (the short test only): subtracted in
        /// one fused multiply-add, they move each distance the safe way.
        o_inv_near: [__m256; 3],
        o_inv_far: [__m256; 3],
        near: [usize; 3],
        far: [usize; 3],
        tmin: __m256,
        scale: __m256,
    }

    /// Watertight test: origin in sheared axis order and the shear constants.
    pub(super) struct AvxLeafRay {
        ok: [__m256; 3],
        axes: [usize; 3],
        shear: [__m256; 3],
    }

    impl<const SHORT: bool> Kernel for Avx2<SHORT> {
        type Ray = AvxRay;
        type LeafRay = AvxLeafRay;

        #[inline(always)]
        fn prepare(r: &NodeRay, tmin: f32) -> AvxRay {
            // SAFETY: only reached from the `target_feature(enable = "avx2")` entry points
            // below, which run only after AVX2 was detected.
            unsafe { prepare_avx2::<SHORT>(r, tmin) }
        }

        #[inline(always)]
        fn inv(r: &AvxRay) -> [f32; 3] {
            // SAFETY: as for `prepare`.
            unsafe { r.inv.map(|v| _mm256_cvtss_f32(v)) }
        }

        #[inline(always)]
        fn prepare_leaf(r: &Ray, inv: [f32; 3]) -> AvxLeafRay {
            // SAFETY: as for `prepare`.
            unsafe { prepare_leaf_avx2(r, inv) }
        }

        #[inline(always)]
        fn node(n: &Node, r: &AvxRay, tmax: f32) -> (u32, [f32; WIDTH]) {
            // SAFETY: as for `prepare`.
            unsafe { node_avx2::<SHORT>(n, r, tmax) }
        }

        #[inline(always)]
        fn leaf(p: &Packet, r: &AvxLeafRay, tmin: f32, tmax: f32, out: &mut LeafOut) -> (u32, u32) {
            // SAFETY: as for `prepare`.
            unsafe { leaf_avx2(p, r, tmin, tmax, out) }
        }
    }

    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn prepare_avx2<const SHORT: bool>(r: &NodeRay, tmin: f32) -> AvxRay {
        // Element by element: arrays built with `map` went through the stack and were read
        // back wider than written (a store-forwarding stall per ray).
        let (o, inv) = (r.o, r.inv);
        // The short test's constants (unused, and left out by the optimiser, otherwise).
        let bcast = |v: [f32; 3]| {
            if SHORT {
                [
                    _mm256_set1_ps(v[0]),
                    _mm256_set1_ps(v[1]),
                    _mm256_set1_ps(v[2]),
                ]
            } else {
                [_mm256_setzero_ps(); 3]
            }
        };
        let s = far_inflation();
        let inv_far = [inv[0] * s, inv[1] * s, inv[2] * s];
        AvxRay {
            o: [
                _mm256_set1_ps(o[0]),
                _mm256_set1_ps(o[1]),
                _mm256_set1_ps(o[2]),
            ],
            inv: [
                _mm256_set1_ps(inv[0]),
                _mm256_set1_ps(inv[1]),
                _mm256_set1_ps(inv[2]),
            ],
            inv_far: bcast(inv_far),
            o_inv_near: bcast(product_bounds(o, inv).0),
            o_inv_far: bcast(product_bounds(o, inv_far).1),
            near: r.near,
            far: r.far,
            tmin: _mm256_set1_ps(tmin),
            scale: _mm256_set1_ps(far_inflation()),
        }
    }

    /// The watertight constants of `RayPrecomp` (the same function builds both), from the
    /// 1/d the node test already has. Out of line: inlined, LLVM hoisted the set-up before
    /// the traversal loop, where it held registers across every node (cachegrind, bunny:
    /// primary 619 -> 574 instructions per ray, incoherent 1692 -> 1642).
    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    fn prepare_leaf_avx2(r: &Ray, inv: [f32; 3]) -> AvxLeafRay {
        let ([kx, ky, kz], [sx, sy, sz]) =
            crate::geometry::ray::shear_constants(r.d, Vec3::from_array(inv));
        let o = r.o.to_array();
        AvxLeafRay {
            ok: [
                _mm256_set1_ps(o[kx]),
                _mm256_set1_ps(o[ky]),
                _mm256_set1_ps(o[kz]),
            ],
            axes: [kx, ky, kz],
            shear: [_mm256_set1_ps(sx), _mm256_set1_ps(sy), _mm256_set1_ps(sz)],
        }
    }

    /// One ray with the node test it can take.
    #[inline(always)]
    fn closest_one(bvh: &Bvh8, r: &Ray, tmin: f32, tmax: f32, stack: &mut BvhStack) -> Option<Hit> {
        if short_test_applies(r) {
            bvh.closest_with::<Avx2<true>>(r, tmin, tmax, stack)
        } else {
            bvh.closest_with::<Avx2<false>>(r, tmin, tmax, stack)
        }
    }

    #[inline(always)]
    fn occluded_one(
        bvh: &Bvh8,
        r: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        stack: &mut BvhStack,
    ) -> bool {
        if short_test_applies(r) {
            bvh.occluded_with::<Avx2<true>>(r, tmin, tmax, skip, stack)
        } else {
            bvh.occluded_with::<Avx2<false>>(r, tmin, tmax, skip, stack)
        }
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn closest(
        bvh: &Bvh8,
        r: &Ray,
        tmin: f32,
        tmax: f32,
        stack: &mut BvhStack,
    ) -> Option<Hit> {
        closest_one(bvh, r, tmin, tmax, stack)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn occluded(
        bvh: &Bvh8,
        r: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        stack: &mut BvhStack,
    ) -> bool {
        occluded_one(bvh, r, tmin, tmax, skip, stack)
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn closest_each<'q>(
        bvh: &Bvh8,
        n: usize,
        query: &impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        out: &mut impl FnMut(usize, Option<Hit>),
        stack: &mut BvhStack,
    ) {
        for i in 0..n {
            let hit = query(i).and_then(|(r, tmin, tmax)| closest_one(bvh, r, tmin, tmax, stack));
            out(i, hit);
        }
    }

    #[target_feature(enable = "avx2,fma")]
    pub(super) fn occluded_each<'q>(
        bvh: &Bvh8,
        n: usize,
        query: &impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        out: &mut impl FnMut(usize, bool),
        stack: &mut BvhStack,
    ) {
        for i in 0..n {
            let blocked = query(i)
                .is_some_and(|(r, tmin, tmax)| occluded_one(bvh, r, tmin, tmax, u32::MAX, stack));
            out(i, blocked);
        }
    }

    #[inline(always)]
    fn load8(a: &[f32; WIDTH]) -> __m256 {
        // SAFETY: `a` is a reference to eight f32, so the unaligned 32-byte load is in bounds.
        unsafe { _mm256_loadu_ps(a.as_ptr()) }
    }

    /// Forced inline, without a `target_feature` attribute, for the reason given at
    /// `leaf_avx2` (with two traversal instantiations LLVM stopped inlining it).
    ///
    /// # Safety
    /// Call only from code compiled with AVX2 enabled, after AVX2 was detected.
    #[inline(always)]
    unsafe fn node_avx2<const SHORT: bool>(n: &Node, r: &AvxRay, tmax: f32) -> (u32, [f32; WIDTH]) {
        // SAFETY: the caller guarantees AVX2 (see above).
        unsafe {
            let tmax = _mm256_set1_ps(tmax);
            if SHORT {
                // No NaN here (see `Avx2`), so the reductions may be trees: two steps of latency
                // each instead of three, and one multiply fewer on the far side.
                macro_rules! slab {
                    ($a:expr) => {{
                        let (near, far) = (&n.planes[r.near[$a]], &n.planes[r.far[$a]]);
                        (
                            _mm256_fmsub_ps(load8(near), r.inv[$a], r.o_inv_near[$a]),
                            _mm256_fmsub_ps(load8(far), r.inv_far[$a], r.o_inv_far[$a]),
                        )
                    }};
                }
                let ((nx, fx), (ny, fy), (nz, fz)) = (slab!(0), slab!(1), slab!(2));
                let tn = _mm256_max_ps(_mm256_max_ps(nx, ny), _mm256_max_ps(nz, r.tmin));
                let tf = _mm256_min_ps(_mm256_min_ps(fx, fy), _mm256_min_ps(fz, tmax));
                let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
                let mut out = [0.0f32; WIDTH];
                // (`out` holds eight f32, the size of the unaligned store.)
                _mm256_storeu_ps(out.as_mut_ptr(), tn);
                return (mask, out);
            }
            let scale = r.scale;
            let mut tn = r.tmin;
            let mut tf = tmax;
            for a in 0..3 {
                let (near, far) = (&n.planes[r.near[a]], &n.planes[r.far[a]]);
                let (o, inv) = (r.o[a], r.inv[a]);
                let t0 = _mm256_mul_ps(_mm256_sub_ps(load8(near), o), inv);
                let t1 = _mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(load8(far), o), inv), scale);
                // max/min return the second operand when the first is NaN, so a NaN distance
                // constrains nothing (same as the portable test).
                tn = _mm256_max_ps(t0, tn);
                tf = _mm256_min_ps(t1, tf);
            }
            let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
            let mut out = [0.0f32; WIDTH];
            // (`out` holds eight f32, the size of the unaligned store.)
            _mm256_storeu_ps(out.as_mut_ptr(), tn);
            (mask, out)
        }
    }

    /// The scalar watertight test on eight triangles at once, with the same operations in
    /// the same order (no fused multiply-adds), so every value it compares is bit-identical
    /// to the scalar test's.
    ///
    /// No `target_feature` attribute: stable Rust cannot force such a function inline, and
    /// LLVM judged this one too big to inline by itself (a call per leaf with the ray's
    /// constants spilled around it). Forced inline into the AVX2 traversal, its intrinsics
    /// inline there.
    ///
    /// # Safety
    /// Call only from code compiled with AVX2 enabled, after AVX2 was detected.
    #[inline(always)]
    unsafe fn leaf_avx2(
        p: &Packet,
        r: &AvxLeafRay,
        tmin: f32,
        tmax: f32,
        out: &mut LeafOut,
    ) -> (u32, u32) {
        // SAFETY: the caller guarantees AVX2 (see above).
        unsafe {
            let [kx, ky, kz] = r.axes;
            let [ox, oy, oz] = r.ok;
            let [sx, sy, sz] = r.shear;
            // A macro, not a closure: the closure was not inlined.
            macro_rules! vert {
                ($k:expr) => {{
                    let x = _mm256_sub_ps(load8(&p.v[$k][kx]), ox);
                    let y = _mm256_sub_ps(load8(&p.v[$k][ky]), oy);
                    let z = _mm256_sub_ps(load8(&p.v[$k][kz]), oz);
                    (
                        _mm256_add_ps(x, _mm256_mul_ps(sx, z)),
                        _mm256_add_ps(y, _mm256_mul_ps(sy, z)),
                        _mm256_mul_ps(z, sz),
                    )
                }};
            }
            let (p0x, p0y, p0z) = vert!(0);
            let (p1x, p1y, p1z) = vert!(1);
            let (p2x, p2y, p2z) = vert!(2);
            let e0 = _mm256_sub_ps(_mm256_mul_ps(p1x, p2y), _mm256_mul_ps(p1y, p2x));
            let e1 = _mm256_sub_ps(_mm256_mul_ps(p2x, p0y), _mm256_mul_ps(p2y, p0x));
            let e2 = _mm256_sub_ps(_mm256_mul_ps(p0x, p1y), _mm256_mul_ps(p0y, p1x));
            let zero = _mm256_setzero_ps();
            let or3 = |a, b, c| _mm256_or_ps(_mm256_or_ps(a, b), c);
            // A zero edge function sends the scalar test to its f64 fallback: keep the lane.
            let any_zero = or3(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(e0, zero),
                _mm256_cmp_ps::<_CMP_EQ_OQ>(e1, zero),
                _mm256_cmp_ps::<_CMP_EQ_OQ>(e2, zero),
            );
            let any_neg = or3(
                _mm256_cmp_ps::<_CMP_LT_OQ>(e0, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(e1, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(e2, zero),
            );
            let any_pos = or3(
                _mm256_cmp_ps::<_CMP_GT_OQ>(e0, zero),
                _mm256_cmp_ps::<_CMP_GT_OQ>(e1, zero),
                _mm256_cmp_ps::<_CMP_GT_OQ>(e2, zero),
            );
            let det = _mm256_add_ps(_mm256_add_ps(e0, e1), e2);
            let ts = _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(e0, p0z), _mm256_mul_ps(e1, p1z)),
                _mm256_mul_ps(e2, p2z),
            );
            let tdet = _mm256_mul_ps(_mm256_set1_ps(tmax), det);
            let behind_or_beyond_neg = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(det, zero),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(ts, zero),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(ts, tdet),
                ),
            );
            let behind_or_beyond_pos = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(det, zero),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_LE_OQ>(ts, zero),
                    _mm256_cmp_ps::<_CMP_GT_OQ>(ts, tdet),
                ),
            );
            // (A NaN det is rejected by the scalar test too; unused lanes are NaN.)
            let reject = or3(
                _mm256_and_ps(any_neg, any_pos),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_EQ_OQ>(det, zero),
                    _mm256_cmp_ps::<_CMP_UNORD_Q>(det, det),
                ),
                _mm256_or_ps(behind_or_beyond_neg, behind_or_beyond_pos),
            );
            let scalar = _mm256_movemask_ps(any_zero) as u32;
            let keep = !(_mm256_movemask_ps(_mm256_or_ps(reject, any_zero)) as u32) & 0xFF;
            if keep == 0 {
                return (0, scalar);
            }
            // The rest of the scalar test: t, its range, and the conservative t > δt bound.
            let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
            let t = _mm256_mul_ps(ts, inv_det);
            let abs = |v| _mm256_andnot_ps(_mm256_set1_ps(-0.0), v);
            let max3 = |a, b, c| _mm256_max_ps(_mm256_max_ps(abs(a), abs(b)), abs(c));
            let max_zt = max3(p0z, p1z, p2z);
            let max_xt = max3(p0x, p1x, p2x);
            let max_yt = max3(p0y, p1y, p2y);
            let (g2, g3, g5) = (
                _mm256_set1_ps(gamma(2)),
                _mm256_set1_ps(gamma(3)),
                _mm256_set1_ps(gamma(5)),
            );
            let delta_z = _mm256_mul_ps(g3, max_zt);
            let delta_x = _mm256_mul_ps(g5, _mm256_add_ps(max_xt, max_zt));
            let delta_y = _mm256_mul_ps(g5, _mm256_add_ps(max_yt, max_zt));
            let delta_e = _mm256_mul_ps(
                _mm256_set1_ps(2.0),
                _mm256_add_ps(
                    _mm256_add_ps(
                        _mm256_mul_ps(_mm256_mul_ps(g2, max_xt), max_yt),
                        _mm256_mul_ps(delta_y, max_xt),
                    ),
                    _mm256_mul_ps(delta_x, max_yt),
                ),
            );
            let max_e = max3(e0, e1, e2);
            let delta_t = _mm256_mul_ps(
                _mm256_mul_ps(
                    _mm256_set1_ps(3.0),
                    _mm256_add_ps(
                        _mm256_add_ps(
                            _mm256_mul_ps(_mm256_mul_ps(g3, max_e), max_zt),
                            _mm256_mul_ps(delta_e, max_zt),
                        ),
                        _mm256_mul_ps(delta_z, max_e),
                    ),
                ),
                abs(inv_det),
            );
            let miss = or3(
                _mm256_cmp_ps::<_CMP_NLT_UQ>(abs(det), _mm256_set1_ps(f32::INFINITY)),
                _mm256_or_ps(
                    _mm256_cmp_ps::<_CMP_LT_OQ>(t, _mm256_set1_ps(tmin)),
                    _mm256_cmp_ps::<_CMP_GE_OQ>(t, _mm256_set1_ps(tmax)),
                ),
                _mm256_cmp_ps::<_CMP_LE_OQ>(t, delta_t),
            );
            let hit = keep & !(_mm256_movemask_ps(miss) as u32);
            if hit != 0 {
                // (Each destination holds eight f32, the size of the unaligned store.)
                _mm256_storeu_ps(out.t.as_mut_ptr(), t);
                _mm256_storeu_ps(out.b[0].as_mut_ptr(), _mm256_mul_ps(e0, inv_det));
                _mm256_storeu_ps(out.b[1].as_mut_ptr(), _mm256_mul_ps(e1, inv_det));
                _mm256_storeu_ps(out.b[2].as_mut_ptr(), _mm256_mul_ps(e2, inv_det));
            }
            (hit, scalar)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> Vec<TriVerts> {
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f32, j as f32);
                let a = Vec3::new(x, y, 0.0);
                let b = Vec3::new(x + 1.0, y, 0.0);
                let c = Vec3::new(x, y + 1.0, 0.0);
                let d = Vec3::new(x + 1.0, y + 1.0, 0.0);
                t.push(TriVerts([a, b, c]));
                t.push(TriVerts([b, d, c]));
            }
        }
        t
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_short_node_test_is_kept_for_rays_without_nan_distances() {
        let applies = |o: Vec3, d: Vec3| super::simd::short_test_applies(&Ray::new(o, d, 0.0));
        assert!(applies(Vec3::ZERO, Vec3::new(0.3, -1.0, 2.0)));
        assert!(applies(Vec3::splat(1e20), Vec3::new(1e-10, -1e30, 1.0)));
        // 1/d infinite (zero or tiny components) or subnormal (huge ones).
        for d in [
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, -0.0, 1.0),
            Vec3::new(1.0, 1.0, 1e-40),
            Vec3::new(1.0, f32::MAX, 1.0),
        ] {
            assert!(!applies(Vec3::ZERO, d), "{d:?}");
        }
        // o·(1/d) overflows (with the far inflation too, just below f32::MAX).
        assert!(!applies(
            Vec3::new(1e30, 0.0, 0.0),
            Vec3::new(1e-10, 1.0, 1.0)
        ));
        assert!(!applies(Vec3::new(f32::MAX, 0.0, 0.0), Vec3::ONE));
    }

    /// The fused node test's addends pass the exact products (f64 holds a product of two
    /// f32 exactly) in the safe direction, by a few ulps at most.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn node_test_addends_pass_the_exact_product_the_safe_way() {
        use super::simd::product_bounds;
        let mut state = 0x2545f4914f6cdd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let s = far_inflation();
        for i in 0..200_000 {
            // Log-uniform magnitudes over the whole range, both signs, and some zeros.
            let mut f = || {
                let r = next();
                let m = f32::from_bits(((r >> 9) as u32 & 0x007f_ffff) | 0x3f80_0000);
                let e = (r % 250) as i32 - 125;
                let v = m * 2f32.powi(e) * if r & 1 == 0 { 1.0 } else { -1.0 };
                if i % 97 == 0 {
                    0.0
                } else {
                    v
                }
            };
            let (o, inv) = ([f(), f(), f()], [f(), f(), f()]);
            let near = product_bounds(o, inv).0;
            let far = product_bounds(o, [inv[0] * s, inv[1] * s, inv[2] * s]).1;
            for a in 0..3 {
                let exact = f64::from(o[a]) * f64::from(inv[a]);
                let exact_far = f64::from(o[a]) * f64::from(inv[a] * s);
                if !exact_far.is_finite() || exact_far.abs() > f64::from(f32::MAX) {
                    continue;
                }
                assert!(
                    f64::from(near[a]) >= exact,
                    "{} {} -> {}",
                    o[a],
                    inv[a],
                    near[a]
                );
                assert!(
                    f64::from(far[a]) <= exact_far,
                    "{} {} -> {}",
                    o[a],
                    inv[a],
                    far[a]
                );
                // Not looser than needed: the product's rounding (ulp/2 ≤ |p|·2⁻²⁴), the pad
                // (|p|·2⁻²² + the smallest normal, rounded) and the sum's rounding
                // (≤ |p|·2⁻²³) add up to under |p|·2⁻²¹ plus twice the smallest normal.
                let slack = |e: f64| e.abs() * 2f64.powi(-21) + 2.0 * f64::from(f32::MIN_POSITIVE);
                assert!(
                    f64::from(near[a]) - exact <= slack(exact),
                    "{} {}",
                    o[a],
                    inv[a]
                );
                assert!(
                    exact_far - f64::from(far[a]) <= slack(exact_far),
                    "{} {}",
                    o[a],
                    inv[a]
                );
            }
        }
    }

    #[test]
    fn empty_and_tiny_inputs() {
        let mut s = BvhStack::default();
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0);
        let empty = Bvh8::build(&[]);
        assert!(empty.closest(&r, 0.0, f32::INFINITY, &mut s).is_none());
        assert!(!empty.occluded(&r, 0.0, f32::INFINITY, u32::MAX, &mut s));
        let one = Bvh8::build(&grid(1)[..1]);
        let h = one.closest(&r, 0.0, f32::INFINITY, &mut s).unwrap();
        assert_eq!((h.t, h.prim), (1.0, 0));
        assert!(one.occluded(&r, 0.0, f32::INFINITY, u32::MAX, &mut s));
        assert!(!one.occluded(&r, 0.0, f32::INFINITY, 0, &mut s));
        assert!(!one.occluded(&r, 0.0, 1.0, u32::MAX, &mut s));
    }

    #[test]
    fn wide_nodes_fill_up_and_every_triangle_is_reachable() {
        let tris = grid(40);
        let bvh = Bvh8::build(&tris);
        let st = bvh.stats();
        assert_eq!(st.prims, tris.len());
        assert!(st.leaves >= tris.len() / LANES);
        // Wide nodes: more than two leaves per node on average (a binary tree has one).
        assert!(st.nodes * 2 < st.leaves, "{st:?}");
        let mut seen = vec![false; tris.len()];
        for p in &bvh.packets {
            for &q in &p.prim {
                if q != u32::MAX {
                    assert!(!seen[q as usize]);
                    seen[q as usize] = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn coincident_triangles_build_shallow() {
        let t = TriVerts([Vec3::ZERO, Vec3::X, Vec3::Y]);
        let bvh = Bvh8::build(&vec![t; 1000]);
        assert!(bvh.stats().max_depth <= 12, "{:?}", bvh.stats());
        let mut s = BvhStack::default();
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0);
        assert_eq!(bvh.closest(&r, 0.0, 5.0, &mut s).unwrap().prim, 0);
    }
}
