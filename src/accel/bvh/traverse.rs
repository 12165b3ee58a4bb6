//! The walk down the wide nodes, generic over the node and leaf tests of a [`Kernel`]:
//! nearest child first for closest hit, farthest first for any hit, the stack kept by the
//! caller, the watertight leaf constants built at a ray's first leaf.

use super::flat::{Flat, SphereRay};
use super::layout::{Node, Packet, SphereLanes, SphereLeaf};
use super::{Bvh8, BvhStack, Hit, LANES, LEAF, NO_CHILD, WIDTH};
use crate::geometry::robust::{far_inflation, next_float_up};
use crate::geometry::{Ray, RayPrecomp, SphereGeom};

/// The ray in the form both node tests use.
#[derive(Clone, Copy)]
pub(super) struct NodeRay {
    pub(super) o: [f32; 3],
    pub(super) inv: [f32; 3],
    /// Per axis, the index in `Node::planes` of the plane the ray enters by and of the one
    /// it leaves by.
    pub(super) near: [usize; 3],
    pub(super) far: [usize; 3],
}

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
        if store.entries.len() < capacity {
            store.entries.resize(capacity, (NO_CHILD, 0.0));
        }
        Stack {
            buf: &mut store.entries,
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

/// The per-node and per-leaf tests a traversal is instantiated with, and the per-ray
/// constants they share (prepared once per ray). A kernel is a value so that one whose
/// tests need a CPU feature can be made only from the proof that the CPU has it.
pub(super) trait Kernel: Copy {
    type Ray;
    /// What the leaf test needs, built at a ray's first leaf (most primary rays reach none).
    type LeafRay;
    fn prepare(self, r: &NodeRay, tmin: f32) -> Self::Ray;
    /// The ray's 1/d, read back from its prepared form (keeping `NodeRay` alive across
    /// the traversal for this cost registers on the node path).
    fn inv(self, r: &Self::Ray) -> [f32; 3];
    /// From the ray and its 1/d (as in `NodeRay`).
    fn prepare_leaf(self, r: &Ray, inv: [f32; 3]) -> Self::LeafRay;
    /// Lanes whose box the ray meets within `[tmin, tmax]`, and each lane's entry t.
    fn node(self, n: &Node, r: &Self::Ray, tmax: f32) -> (u32, [f32; WIDTH]);
    /// The watertight test on a packet's lanes for t in `[tmin, tmax)`, with the scalar
    /// test's operations in its order: returns (lanes hit, with t and barycentrics in
    /// `out`; lanes the scalar test must decide, where its f64 fallback applies).
    fn leaf(
        self,
        p: &Packet,
        r: &Self::LeafRay,
        tmin: f32,
        tmax: f32,
        out: &mut LeafOut,
    ) -> (u32, u32);
    /// Lanes of `g` whose sphere the ray's line may meet (a superset of those the exact
    /// test meets; see [`super::flat::may_meet_portable`]).
    fn spheres(self, g: &SphereLanes, r: &SphereRay) -> u32;
    /// A timestamp before a leaf's tests, and after them the ticks since it counted as
    /// intersection: nothing but in [`Timed`].
    #[inline(always)]
    fn leaf_start(self) -> u64 {
        0
    }
    #[inline(always)]
    fn leaf_end(self, _start: u64) {}
}

/// A kernel whose leaf tests (packets, their scalar fallback, spheres) are timed.
#[derive(Clone, Copy)]
pub(super) struct Timed<K>(pub(super) K);

impl<K: Kernel> Kernel for Timed<K> {
    type Ray = K::Ray;
    type LeafRay = K::LeafRay;

    #[inline(always)]
    fn prepare(self, r: &NodeRay, tmin: f32) -> K::Ray {
        self.0.prepare(r, tmin)
    }

    #[inline(always)]
    fn inv(self, r: &K::Ray) -> [f32; 3] {
        self.0.inv(r)
    }

    #[inline(always)]
    fn prepare_leaf(self, r: &Ray, inv: [f32; 3]) -> K::LeafRay {
        self.0.prepare_leaf(r, inv)
    }

    #[inline(always)]
    fn node(self, n: &Node, r: &K::Ray, tmax: f32) -> (u32, [f32; WIDTH]) {
        self.0.node(n, r, tmax)
    }

    #[inline(always)]
    fn leaf(
        self,
        p: &Packet,
        r: &K::LeafRay,
        tmin: f32,
        tmax: f32,
        out: &mut LeafOut,
    ) -> (u32, u32) {
        self.0.leaf(p, r, tmin, tmax, out)
    }

    #[inline(always)]
    fn spheres(self, g: &SphereLanes, r: &SphereRay) -> u32 {
        self.0.spheres(g, r)
    }

    #[inline(always)]
    fn leaf_start(self) -> u64 {
        crate::timing::ticks()
    }

    #[inline(always)]
    fn leaf_end(self, start: u64) {
        crate::timing::add_leaf_ticks_since(start);
    }
}

/// What a traversal looks for and what it answers: the closest hit, or whether anything
/// but one triangle is hit.
pub(super) trait Walk: Copy {
    type Answer;
    fn walk<K: Kernel>(
        self,
        bvh: &Bvh8,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stack: &mut BvhStack,
    ) -> Self::Answer;
    /// The same answer by the flat search of a scene too small for a tree.
    fn flat<K: Kernel>(
        self,
        bvh: &Bvh8,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Self::Answer;
    /// The answer to no query at all (a miss).
    fn nothing(self) -> Self::Answer;
}

#[derive(Clone, Copy)]
pub(super) struct Closest;

impl Walk for Closest {
    type Answer = Option<Hit>;

    #[inline(always)]
    fn walk<K: Kernel>(
        self,
        bvh: &Bvh8,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stack: &mut BvhStack,
    ) -> Option<Hit> {
        bvh.closest_with(k, ray, tmin, tmax, stack)
    }

    #[inline(always)]
    fn flat<K: Kernel>(
        self,
        bvh: &Bvh8,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Option<Hit> {
        bvh.closest_flat(flat, k, ray, tmin, tmax)
    }

    fn nothing(self) -> Option<Hit> {
        None
    }
}

/// Any hit but on triangle `skip`, answered with the primitive found.
#[derive(Clone, Copy)]
pub(super) struct Blocker {
    pub(super) skip: u32,
}

impl Walk for Blocker {
    type Answer = Option<u32>;

    #[inline(always)]
    fn walk<K: Kernel>(
        self,
        bvh: &Bvh8,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        stack: &mut BvhStack,
    ) -> Option<u32> {
        bvh.occluded_with(k, ray, tmin, tmax, self.skip, stack)
    }

    #[inline(always)]
    fn flat<K: Kernel>(
        self,
        bvh: &Bvh8,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Option<u32> {
        bvh.occluded_flat(flat, k, ray, tmin, tmax, self.skip)
    }

    fn nothing(self) -> Option<u32> {
        None
    }
}

/// What a ray's leaf tests need, built at its first leaf (most primary rays reach none):
/// the kernel's constants, the lane results, and the scalar test's constants, built only
/// when a lane needs that test.
pub(super) struct LeafState<K: Kernel> {
    rp: Option<RayPrecomp>,
    ray: K::LeafRay,
    out: LeafOut,
}

impl<K: Kernel> LeafState<K> {
    #[inline(always)]
    pub(super) fn new(k: K, ray: &Ray, inv: [f32; 3]) -> Self {
        LeafState {
            rp: None,
            ray: k.prepare_leaf(ray, inv),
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
pub(super) struct LeafOut {
    pub(super) t: [f32; LANES],
    pub(super) b: [[f32; LANES]; 3],
}

/// A packet's hits merged into `best` (the lower t, equal t to the lower primitive), with
/// `limit` just above the best t so that a later hit at the same t is still seen.
#[inline(always)]
pub(super) fn closest_in_packet<K: Kernel>(
    k: K,
    p: &Packet,
    ray: &Ray,
    st: &mut LeafState<K>,
    tmin: f32,
    best: &mut Hit,
    limit: &mut f32,
) {
    let LeafState { rp, ray: lr, out } = st;
    let (mut hit, scalar) = k.leaf(p, lr, tmin, *limit, out);
    while hit != 0 {
        let l = hit.trailing_zeros() as usize;
        hit &= hit - 1;
        let (t, prim) = (out.t[l], p.prim[l]);
        if best.take_closer(t, prim, || [out.b[0][l], out.b[1][l], out.b[2][l]]) {
            *limit = next_float_up(best.t);
        }
    }
    let mut cand = scalar;
    while cand != 0 {
        let l = cand.trailing_zeros() as usize;
        cand &= cand - 1;
        let prim = p.prim[l];
        let r = rp.get_or_insert_with(|| scalar_constants(ray));
        if let Some(h) = p.tri(l).intersect(r, tmin, *limit) {
            if best.take_closer(h.t, prim, || h.b) {
                *limit = next_float_up(best.t);
            }
        }
    }
}

/// A sphere's hit merged into `best`, as [`closest_in_packet`].
#[inline(always)]
pub(super) fn closest_in_sphere(
    prim: u32,
    s: &SphereGeom,
    ray: &Ray,
    tmin: f32,
    best: &mut Hit,
    limit: &mut f32,
) {
    if let Some(t) = s.intersect(ray.o, ray.d, tmin, *limit) {
        if best.take_closer(t, prim, || [0.0; 3]) {
            *limit = next_float_up(best.t);
        }
    }
}

/// A triangle of the packet other than `skip` that the ray meets in `[tmin, tmax)`.
#[inline(always)]
pub(super) fn blocker_in_packet<K: Kernel>(
    k: K,
    p: &Packet,
    ray: &Ray,
    st: &mut LeafState<K>,
    tmin: f32,
    tmax: f32,
    skip: u32,
) -> Option<u32> {
    let LeafState { rp, ray: lr, out } = st;
    let (mut hit, scalar) = k.leaf(p, lr, tmin, tmax, out);
    while hit != 0 {
        let l = hit.trailing_zeros() as usize;
        hit &= hit - 1;
        if p.prim[l] != skip {
            return Some(p.prim[l]);
        }
    }
    let mut cand = scalar;
    while cand != 0 {
        let l = cand.trailing_zeros() as usize;
        cand &= cand - 1;
        let r = rp.get_or_insert_with(|| scalar_constants(ray));
        if p.prim[l] != skip && p.tri(l).intersect(r, tmin, tmax).is_some() {
            return Some(p.prim[l]);
        }
    }
    None
}

impl Bvh8 {
    /// The sphere leaf a child index names (leaves past the triangle packets).
    #[inline(always)]
    pub(super) fn sphere_leaf(&self, child: u32) -> &SphereLeaf {
        &self.sphere_leaves[(child & !LEAF) as usize - self.packets.len()]
    }

    /// Each level of the path down holds at most seven waiting children, and a node with
    /// eight hit children has all eight on the stack for a moment.
    fn stack_capacity(&self) -> usize {
        (WIDTH - 1) * self.stats.max_depth + 1
    }

    #[inline(always)]
    pub(super) fn closest_with<K: Kernel>(
        &self,
        k: K,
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
        let kr = k.prepare(&node_ray(ray), tmin);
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
                let (mask, tn) = k.node(node, &kr, box_limit);
                if mask != 0 {
                    cur = next_child(self, node, mask, &tn, &mut stack);
                    continue;
                }
            } else if let Some(p) = self.packets.get((cur & !LEAF) as usize) {
                let clock = k.leaf_start();
                let st = leaf_ray.get_or_insert_with(|| LeafState::new(k, ray, k.inv(&kr)));
                closest_in_packet(k, p, ray, st, tmin, &mut best, &mut limit);
                box_limit = limit * scale;
                k.leaf_end(clock);
            } else {
                let clock = k.leaf_start();
                for &(prim, s) in &self.sphere_leaf(cur).spheres {
                    closest_in_sphere(prim, &s, ray, tmin, &mut best, &mut limit);
                }
                box_limit = limit * scale;
                k.leaf_end(clock);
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
    pub(super) fn occluded_with<K: Kernel>(
        &self,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        stack: &mut BvhStack,
    ) -> Option<u32> {
        if self.stats.prims == 0 || !(tmin < tmax) {
            return None;
        }
        // Built here, not passed in: the fields then stay in registers (reading a struct the
        // caller had just stored stalled on store forwarding). The watertight constants wait
        // for the first leaf.
        let kr = k.prepare(&node_ray(ray), tmin);
        let mut leaf_ray: Option<LeafState<K>> = None;
        let box_limit = tmax * far_inflation();
        let mut stack = Stack::new(stack, self.stack_capacity());
        let mut cur = 0u32;
        loop {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let (mask, tn) = k.node(node, &kr, box_limit);
                if mask != 0 {
                    // Farthest entry first: a ray leaving a surface usually crosses the boxes
                    // around its origin without a hit, and its blocker lies farther on
                    // (bunny shadow rays: 2.36 -> 3.25 Mrays/s against index order, median of
                    // 7; nearest first was slower than index order).
                    let key = tn.map(|t| -t);
                    cur = next_child(self, node, mask, &key, &mut stack);
                    continue;
                }
            } else if let Some(p) = self.packets.get((cur & !LEAF) as usize) {
                let clock = k.leaf_start();
                let st = leaf_ray.get_or_insert_with(|| LeafState::new(k, ray, k.inv(&kr)));
                let found = blocker_in_packet(k, p, ray, st, tmin, tmax, skip);
                k.leaf_end(clock);
                if found.is_some() {
                    return found;
                }
            } else {
                let clock = k.leaf_start();
                for &(prim, s) in &self.sphere_leaf(cur).spheres {
                    if prim != skip && s.intersect(ray.o, ray.d, tmin, tmax).is_some() {
                        k.leaf_end(clock);
                        return Some(prim);
                    }
                }
                k.leaf_end(clock);
            }
            match stack.pop() {
                Some((c, _)) => cur = c,
                None => return None,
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
            crate::accel::cache::prefetch(ptr.wrapping_add(64 * k));
        }
    }
}

pub(super) fn node_ray(ray: &Ray) -> NodeRay {
    let (inv, neg) = crate::geometry::ray::reciprocal_and_signs(ray.d);
    NodeRay {
        o: ray.o.to_array(),
        inv: inv.to_array(),
        near: [0, 1, 2].map(|a| if neg[a] { 3 + a } else { a }),
        far: [0, 1, 2].map(|a| if neg[a] { a } else { 3 + a }),
    }
}
