//! SAH kd-tree (thesis 3.2): the O(N log N) event-sweep build of Wald & Havran (2006) with
//! perfect splits, cost-based termination and the empty-space bonus; 8-byte nodes; the
//! iterative stack traversal of thesis 3.2.6 for closest hit and an early-exit any-hit.

use crate::geometry::{Aabb, RayPrecomp};

/// Cost of one traversal step and of one primitive test. Wald–Havran (2006) use 15 : 20.
/// Measured here (one thread): on the bunny, 15, 30, 45 and 90 give the same trace speed
/// (primary 6.8–7.3, incoherent 0.47–0.52 Mrays/s) but 128, 82, 65 and 51 bytes per
/// triangle; on the small thesis scenes 15 renders ~10 % faster than 45 (soft-shadows.ray
/// 4.2–4.6 s vs 5.2–5.7 s). 30 keeps the memory target (≤ 100 bytes per triangle).
pub const COST_TRAVERSAL: f32 = 30.0;
pub const COST_INTERSECT: f32 = 20.0;
/// Cost factor of a split that leaves one side empty.
pub const EMPTY_BONUS: f32 = 0.8;
/// Hard depth cap (traversal stack size).
pub const MAX_DEPTH: usize = 48;
/// The two subtrees of a node are built in parallel (rayon) down to this depth, when the
/// node holds at least `PARALLEL_MIN_PRIMS` references. Each parallel branch needs its own
/// per-primitive scratch array, so the depth is capped (at most 2^6 − 1 copies).
const PARALLEL_DEPTH: usize = 6;
const PARALLEL_MIN_PRIMS: usize = 4096;

/// What the builder needs to know of the primitives.
pub trait PrimBounds: Sync {
    fn prim_count(&self) -> usize;
    /// Bounds of primitive `i`; an empty box keeps it out of the tree (it can never be hit).
    fn prim_bounds(&self, i: usize) -> Aabb;
    /// Bounds of the part of primitive `i` inside `b` (perfect splits). Must contain every
    /// point of the primitive that lies in `b`.
    fn clipped_bounds(&self, i: usize, b: &Aabb) -> Aabb;
}

/// 8 bytes: interior nodes hold the split and the far child's index with the axis in the
/// low 2 bits; leaves hold a primitive (count 1) or an offset into `refs`, with 3 there.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
struct Node {
    data: u32,
    flags: u32,
}

impl Node {
    fn interior(axis: usize, split: f32, above: u32) -> Node {
        Node {
            data: split.to_bits(),
            flags: (above << 2) | axis as u32,
        }
    }
    fn leaf(count: u32, data: u32) -> Node {
        Node {
            data,
            flags: (count << 2) | 3,
        }
    }
}

/// Size and shape of a built tree, for `--stats`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KdStats {
    pub nodes: usize,
    pub leaves: usize,
    pub max_depth: usize,
    pub prims: usize,
    pub refs: usize,
    pub bytes: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct KdTree {
    nodes: Vec<Node>,
    refs: Vec<u32>,
    bounds: Aabb,
    stats: KdStats,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
#[repr(u8)]
enum Kind {
    End = 0,
    Planar = 1,
    Start = 2,
}

#[derive(Clone, Copy, Debug)]
struct Event {
    pos: f32,
    prim: u32,
    kind: Kind,
}

fn event_order(a: &Event, b: &Event) -> std::cmp::Ordering {
    a.pos.total_cmp(&b.pos).then(a.kind.cmp(&b.kind))
}

enum BuildNode {
    Leaf(Vec<u32>),
    Interior {
        axis: usize,
        split: f32,
        children: Box<[BuildNode; 2]>,
    },
}

const BOTH: u8 = 0;
const LEFT: u8 = 1;
const RIGHT: u8 = 2;

struct Builder<'p, P: PrimBounds> {
    prims: &'p P,
    max_depth: usize,
}

struct Split {
    axis: usize,
    pos: f32,
    planar_left: bool,
    cost: f32,
}

fn push_events(events: &mut [Vec<Event>; 3], prim: u32, b: &Aabb) {
    for (k, list) in events.iter_mut().enumerate() {
        if b.min[k] == b.max[k] {
            list.push(Event {
                pos: b.min[k],
                prim,
                kind: Kind::Planar,
            });
        } else {
            list.push(Event {
                pos: b.min[k],
                prim,
                kind: Kind::Start,
            });
            list.push(Event {
                pos: b.max[k],
                prim,
                kind: Kind::End,
            });
        }
    }
}

/// Merges two event lists, each sorted.
fn merge(a: Vec<Event>, b: Vec<Event>) -> Vec<Event> {
    if b.is_empty() {
        return a;
    }
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() && j < b.len() {
        if event_order(&b[j], &a[i]) == std::cmp::Ordering::Less {
            out.push(b[j]);
            j += 1;
        } else {
            out.push(a[i]);
            i += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

impl<'p, P: PrimBounds> Builder<'p, P> {
    fn sah(&self, pl: f32, pr: f32, nl: usize, nr: usize) -> f32 {
        let c = COST_TRAVERSAL + COST_INTERSECT * (pl * nl as f32 + pr * nr as f32);
        if nl == 0 || nr == 0 {
            c * EMPTY_BONUS
        } else {
            c
        }
    }

    fn find_split(&self, bx: &Aabb, ev: &[Vec<Event>; 3], n: usize) -> Option<Split> {
        let sa = bx.surface_area();
        if !(sa > 0.0) || !sa.is_finite() {
            return None;
        }
        let inv_sa = 1.0 / sa;
        let ext = bx.extent();
        let mut best: Option<Split> = None;
        for (k, e) in ev.iter().enumerate() {
            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
            let cap = ext[a] * ext[b];
            let perim = ext[a] + ext[b];
            let (mut nl, mut nr) = (0usize, n);
            let mut i = 0;
            while i < e.len() {
                let p = e[i].pos;
                let (mut pend, mut pplan, mut pstart) = (0, 0, 0);
                while i < e.len() && e[i].pos == p && e[i].kind == Kind::End {
                    pend += 1;
                    i += 1;
                }
                while i < e.len() && e[i].pos == p && e[i].kind == Kind::Planar {
                    pplan += 1;
                    i += 1;
                }
                while i < e.len() && e[i].pos == p && e[i].kind == Kind::Start {
                    pstart += 1;
                    i += 1;
                }
                let np = pplan;
                nr -= pplan + pend;
                if p > bx.min[k] && p < bx.max[k] {
                    let pl = 2.0 * (cap + (p - bx.min[k]) * perim) * inv_sa;
                    let pr = 2.0 * (cap + (bx.max[k] - p) * perim) * inv_sa;
                    let cl = self.sah(pl, pr, nl + np, nr);
                    let cr = self.sah(pl, pr, nl, nr + np);
                    let (cost, planar_left) = if cl <= cr { (cl, true) } else { (cr, false) };
                    if best.as_ref().is_none_or(|s| cost < s.cost) {
                        best = Some(Split {
                            axis: k,
                            pos: p,
                            planar_left,
                            cost,
                        });
                    }
                }
                nl += pstart + pplan;
            }
        }
        best
    }

    /// The events of the two children of a split (Wald and Havran 2006, §4.3): each
    /// primitive is classified left, right or both by one pass over the split axis's
    /// events; the lists of one-sided ones stay sorted, and only the primitives on both
    /// sides are clipped to each child (perfect splits), their new events sorted and merged.
    fn split_events(
        &self,
        ev: [Vec<Event>; 3],
        split: &Split,
        lbox: &Aabb,
        rbox: &Aabb,
        flags: &mut [u8],
    ) -> ([Vec<Event>; 3], [Vec<Event>; 3]) {
        let (k, p) = (split.axis, split.pos);
        for e in &ev[k] {
            flags[e.prim as usize] = BOTH;
        }
        for e in &ev[k] {
            let f = &mut flags[e.prim as usize];
            match e.kind {
                Kind::End if e.pos <= p => *f = LEFT,
                Kind::Start if e.pos >= p => *f = RIGHT,
                Kind::Planar => {
                    *f = if e.pos < p || (e.pos == p && split.planar_left) {
                        LEFT
                    } else {
                        RIGHT
                    }
                }
                _ => {}
            }
        }
        let both: Vec<u32> = ev[k]
            .iter()
            .filter(|e| e.kind == Kind::Start && flags[e.prim as usize] == BOTH)
            .map(|e| e.prim)
            .collect();
        let mut new_l: [Vec<Event>; 3] = Default::default();
        let mut new_r: [Vec<Event>; 3] = Default::default();
        for &prim in &both {
            let lb = self.prims.clipped_bounds(prim as usize, lbox);
            if !lb.is_empty() {
                push_events(&mut new_l, prim, &lb);
            }
            let rb = self.prims.clipped_bounds(prim as usize, rbox);
            if !rb.is_empty() {
                push_events(&mut new_r, prim, &rb);
            }
        }
        let [e0, e1, e2] = ev;
        let mut left: [Vec<Event>; 3] = Default::default();
        let mut right: [Vec<Event>; 3] = Default::default();
        for (a, list) in [e0, e1, e2].into_iter().enumerate() {
            let mut l = Vec::with_capacity(list.len() / 2 + 8);
            let mut r = Vec::with_capacity(list.len() / 2 + 8);
            for e in list {
                match flags[e.prim as usize] {
                    LEFT => l.push(e),
                    RIGHT => r.push(e),
                    _ => {}
                }
            }
            new_l[a].sort_unstable_by(event_order);
            new_r[a].sort_unstable_by(event_order);
            left[a] = merge(l, std::mem::take(&mut new_l[a]));
            right[a] = merge(r, std::mem::take(&mut new_r[a]));
        }
        (left, right)
    }

    fn build(
        &self,
        bx: Aabb,
        ev: [Vec<Event>; 3],
        n: usize,
        depth: usize,
        flags: &mut Vec<u8>,
    ) -> BuildNode {
        let leaf = |ev: &[Vec<Event>; 3]| {
            BuildNode::Leaf(
                ev[0]
                    .iter()
                    .filter(|e| e.kind != Kind::End)
                    .map(|e| e.prim)
                    .collect(),
            )
        };
        if n <= 1 || depth >= self.max_depth {
            return leaf(&ev);
        }
        let split = match self.find_split(&bx, &ev, n) {
            Some(s) if s.cost < COST_INTERSECT * n as f32 => s,
            _ => return leaf(&ev),
        };
        let (k, p) = (split.axis, split.pos);
        let mut lbox = bx;
        lbox.max[k] = p;
        let mut rbox = bx;
        rbox.min[k] = p;
        let (left, right) = self.split_events(ev, &split, &lbox, &rbox, flags);
        let count = |ev: &[Vec<Event>; 3]| ev[0].iter().filter(|e| e.kind != Kind::End).count();
        let (nl, nr) = (count(&left), count(&right));
        // The subtrees are pure functions of their inputs, so building them in parallel
        // gives the same tree whatever the thread count.
        let (l, r) = if depth < PARALLEL_DEPTH && nl + nr >= PARALLEL_MIN_PRIMS {
            let mut flags_r = vec![BOTH; flags.len()];
            rayon::join(
                || self.build(lbox, left, nl, depth + 1, flags),
                || self.build(rbox, right, nr, depth + 1, &mut flags_r),
            )
        } else {
            (
                self.build(lbox, left, nl, depth + 1, flags),
                self.build(rbox, right, nr, depth + 1, flags),
            )
        };
        BuildNode::Interior {
            axis: k,
            split: p,
            children: Box::new([l, r]),
        }
    }
}

impl KdTree {
    /// Builds the tree over every primitive with non-empty bounds.
    pub fn build<P: PrimBounds>(prims: &P) -> KdTree {
        let n_all = prims.prim_count();
        let mut bounds = Aabb::EMPTY;
        let mut ev: [Vec<Event>; 3] = Default::default();
        for list in ev.iter_mut() {
            list.reserve(2 * n_all);
        }
        let mut n = 0;
        for i in 0..n_all {
            let b = prims.prim_bounds(i);
            if b.is_empty() || !b.min.is_finite() || !b.max.is_finite() {
                continue;
            }
            bounds = bounds.union(&b);
            push_events(&mut ev, i as u32, &b);
            n += 1;
        }
        for list in ev.iter_mut() {
            list.sort_unstable_by(event_order);
        }
        let max_depth = if n > 0 {
            ((8.0 + 1.3 * (n as f64).log2()).round() as usize).min(MAX_DEPTH)
        } else {
            0
        };
        let builder = Builder { prims, max_depth };
        let mut flags = vec![BOTH; n_all];
        let root = if n > 0 {
            builder.build(bounds, ev, n, 0, &mut flags)
        } else {
            BuildNode::Leaf(Vec::new())
        };
        let mut tree = KdTree {
            nodes: Vec::new(),
            refs: Vec::new(),
            bounds,
            stats: KdStats {
                prims: n,
                ..KdStats::default()
            },
        };
        tree.flatten(root, 0);
        tree.stats.nodes = tree.nodes.len();
        tree.stats.refs = tree.refs.len();
        tree.stats.bytes = tree.nodes.len() * std::mem::size_of::<Node>()
            + tree.refs.len() * std::mem::size_of::<u32>();
        tree
    }

    fn flatten(&mut self, node: BuildNode, depth: usize) {
        self.stats.max_depth = self.stats.max_depth.max(depth);
        match node {
            BuildNode::Leaf(prims) => {
                self.stats.leaves += 1;
                let node = if prims.len() == 1 {
                    Node::leaf(1, prims[0])
                } else {
                    let off = self.refs.len() as u32;
                    self.refs.extend_from_slice(&prims);
                    Node::leaf(prims.len() as u32, off)
                };
                self.nodes.push(node);
            }
            BuildNode::Interior {
                axis,
                split,
                children,
            } => {
                let me = self.nodes.len();
                self.nodes.push(Node::default());
                let [l, r] = *children;
                self.flatten(l, depth + 1);
                let above = self.nodes.len() as u32;
                self.nodes[me] = Node::interior(axis, split, above);
                self.flatten(r, depth + 1);
            }
        }
    }

    /// (axis, position) of every split plane, for tests that aim rays exactly at them.
    pub fn split_planes(&self) -> Vec<(usize, f32)> {
        self.nodes
            .iter()
            .filter(|n| n.flags & 3 != 3)
            .map(|n| ((n.flags & 3) as usize, f32::from_bits(n.data)))
            .collect()
    }

    pub fn stats(&self) -> KdStats {
        self.stats
    }

    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Hints the cache to load node `i` (no effect on results; a no-op off x86-64).
    #[inline(always)]
    fn prefetch(&self, i: u32) {
        if let Some(n) = self.nodes.get(i as usize) {
            super::cache::prefetch(n);
        }
    }

    #[inline]
    fn leaf_prims(&self, node: Node) -> &[u32] {
        let count = (node.flags >> 2) as usize;
        &self.refs[node.data as usize..node.data as usize + count]
    }

    /// Visits leaves front to back along `[tmin, tmax)`. `leaf` tests a leaf's primitives
    /// and returns the current closest t (∞ if none); `stop_at_first` ends at any hit.
    #[inline(always)]
    fn traverse<F: FnMut(u32) -> f32>(
        &self,
        r: &RayPrecomp,
        tmin: f32,
        tmax: f32,
        mut test: F,
        stop_at_first: bool,
    ) -> f32 {
        let mut best = tmax;
        let Some((mut t0, mut t1)) = self.bounds.intersect(r, tmin, tmax) else {
            return best;
        };
        let mut stack: [(u32, f32, f32); MAX_DEPTH + 2] = [(0, 0.0, 0.0); MAX_DEPTH + 2];
        let mut sp = 0usize;
        let mut idx = 0u32;
        let o = r.ray.o;
        let d = r.ray.d;
        let slack = crate::geometry::robust::far_inflation();
        loop {
            let node = self.nodes[idx as usize];
            let axis = (node.flags & 3) as usize;
            if axis != 3 {
                let split = f32::from_bits(node.data);
                let t_plane = (split - o[axis]) * r.inv_d[axis];
                let below_first = o[axis] < split || (o[axis] == split && d[axis] <= 0.0);
                let (first, second) = if below_first {
                    (idx + 1, node.flags >> 2)
                } else {
                    (node.flags >> 2, idx + 1)
                };
                // The above child is far from this node in memory: start loading it now.
                self.prefetch(node.flags >> 2);
                if t_plane.is_nan() {
                    // The ray lies in the split plane: visit both children over the same interval.
                    stack[sp] = (second, t0, t1);
                    sp += 1;
                    idx = first;
                } else if t_plane > t1 * slack || t_plane <= 0.0 {
                    idx = first;
                } else if t_plane * slack < t0 {
                    idx = second;
                } else {
                    stack[sp] = (second, t_plane, t1);
                    sp += 1;
                    idx = first;
                    t1 = t_plane;
                }
                continue;
            }
            let count = node.flags >> 2;
            if count == 1 {
                best = test(node.data);
                if stop_at_first && best < tmax {
                    return best;
                }
            } else {
                for &p in self.leaf_prims(node) {
                    best = test(p);
                    if stop_at_first && best < tmax {
                        return best;
                    }
                }
            }
            // Next cell: skip those that start beyond the closest hit. Entries are not
            // sorted by t0 (a ray in a split plane pushes a cell over the same interval),
            // so a far entry is skipped, never taken as the end of the search.
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (n, a, b) = stack[sp];
                if a <= best * slack {
                    idx = n;
                    t0 = a;
                    t1 = b;
                    break;
                }
            }
        }
    }

    /// Closest hit: `test(prim, tmax)` returns the prim's t if it is hit before `tmax`, and
    /// the caller keeps the winner. Returns the closest t found (or `tmax`).
    #[inline]
    pub fn closest<F: FnMut(u32) -> f32>(
        &self,
        r: &RayPrecomp,
        tmin: f32,
        tmax: f32,
        test: F,
    ) -> f32 {
        self.traverse(r, tmin, tmax, test, false)
    }

    /// Any hit in `[tmin, tmax)`: `test(prim)` returns a t < tmax when the prim blocks.
    #[inline]
    pub fn any<F: FnMut(u32) -> f32>(&self, r: &RayPrecomp, tmin: f32, tmax: f32, test: F) -> bool {
        self.traverse(r, tmin, tmax, test, true) < tmax
    }
}
