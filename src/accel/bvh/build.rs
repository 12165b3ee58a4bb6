//! The binary tree: binned SAH over primitive centroids (32 bins, leaves of at most eight
//! primitives of one kind), the object median below depth 48, subtrees built in parallel.

use super::collapse::Plan;
use super::layout::{Node, Packet};
use super::{Avx2, Bvh8, BvhStats, LANES};
use crate::geometry::{Aabb, SphereGeom, TriVerts};
use glam::{Vec3, Vec3A};

const BINS: usize = 32;

/// What the leaves are made of: the primitives and their order in the leaves.
pub(super) struct Prims<'a> {
    pub(super) tris: &'a [TriVerts],
    pub(super) spheres: &'a [SphereGeom],
    pub(super) refs: &'a [u32],
}
/// Subtrees at least this large are built on two threads.
const PARALLEL_MIN: usize = 4096;
/// Below this binary depth splits follow the SAH; deeper ones take the object median, so
/// the depth stays O(log N) on any input (e.g. exponentially spaced triangles).
const SAH_DEPTH: usize = 48;

pub(super) enum BuildNode {
    Leaf { start: usize, len: usize },
    Inner(Box<[(BuildNode, Aabb); 2]>),
}

/// A box in SIMD registers: the builder unions one per reference and bin, and a 16-byte
/// min and max are loaded and stored whole (a 12-byte `Vec3` is moved in pieces).
#[derive(Clone, Copy)]
struct Box3A {
    min: Vec3A,
    max: Vec3A,
}

impl Box3A {
    const EMPTY: Box3A = Box3A {
        min: Vec3A::INFINITY,
        max: Vec3A::NEG_INFINITY,
    };

    #[inline]
    fn union(&self, o: &Box3A) -> Box3A {
        Box3A {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    fn of(b: &Aabb) -> Box3A {
        Box3A {
            min: b.min.into(),
            max: b.max.into(),
        }
    }

    fn aabb(&self) -> Aabb {
        Aabb::new(self.min.into(), self.max.into())
    }
}

struct Builder<'a> {
    bounds: &'a [Box3A],
    centroids: &'a [Vec3],
    /// Primitives below this index are triangles, the others spheres.
    ntris: u32,
}

impl Builder<'_> {
    fn bounds_of(&self, refs: &[u32]) -> (Aabb, Aabb) {
        let mut b = Box3A::EMPTY;
        let mut c = Aabb::EMPTY;
        for &r in refs {
            b = b.union(&self.bounds[r as usize]);
            c.grow(self.centroids[r as usize]);
        }
        (b.aabb(), c)
    }

    /// Builds the subtree over `refs` (which start at `offset` in the final order).
    fn build(&self, refs: &mut [u32], offset: usize, depth: usize) -> (BuildNode, Aabb) {
        let (bounds, cbounds) = self.bounds_of(refs);
        if refs.len() <= LANES {
            // A leaf holds one kind: triangles first, then spheres, as their own leaves.
            let ntris = partition_in_place(refs, |r| r < self.ntris);
            if ntris == 0 || ntris == refs.len() {
                let leaf = BuildNode::Leaf {
                    start: offset,
                    len: refs.len(),
                };
                return (leaf, bounds);
            }
            let (t, s) = refs.split_at_mut(ntris);
            let l = self.build(t, offset, depth + 1);
            let r = self.build(s, offset + ntris, depth + 1);
            return (BuildNode::Inner(Box::new([l, r])), bounds);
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
            let mut boxes = [Box3A::EMPTY; BINS];
            for &r in refs.iter() {
                let b = bin(r);
                counts[b] += 1;
                boxes[b] = boxes[b].union(&self.bounds[r as usize]);
            }
            // right_cost[i]: cost of bins i.. as one side.
            let mut right_cost = [0.0f32; BINS];
            let (mut acc, mut n) = (Box3A::EMPTY, 0usize);
            for i in (1..BINS).rev() {
                acc = acc.union(&boxes[i]);
                n += counts[i];
                right_cost[i] = if n > 0 {
                    acc.aabb().surface_area() * n.div_ceil(LANES) as f32
                } else {
                    f32::INFINITY
                };
            }
            let (mut acc, mut n) = (Box3A::EMPTY, 0usize);
            for i in 1..BINS {
                acc = acc.union(&boxes[i - 1]);
                n += counts[i - 1];
                if n == 0 || n == refs.len() {
                    continue;
                }
                let cost = acc.aabb().surface_area() * n.div_ceil(LANES) as f32 + right_cost[i];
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

impl Bvh8 {
    /// Builds over every triangle and sphere that can be hit (degenerate and non-finite
    /// ones are left out, as the kd-tree does). Triangle i keeps index i in the hits,
    /// sphere j index `tris.len() + j`.
    pub fn build(tris: &[TriVerts], spheres: &[SphereGeom]) -> Bvh8 {
        let bounds: Vec<Aabb> = tris
            .iter()
            .map(|t| {
                if t.is_degenerate() {
                    Aabb::EMPTY
                } else {
                    t.bounds()
                }
            })
            .chain(spheres.iter().map(|s| s.bounds()))
            .collect();
        let centroids: Vec<Vec3> = bounds.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut refs: Vec<u32> = (0..bounds.len() as u32)
            .filter(|&i| {
                let b = &bounds[i as usize];
                !b.is_empty() && b.min.is_finite() && b.max.is_finite()
            })
            .collect();
        let boxes: Vec<Box3A> = bounds.iter().map(Box3A::of).collect();
        drop(bounds);
        let builder = Builder {
            bounds: &boxes,
            centroids: &centroids,
            ntris: tris.len() as u32,
        };
        let (root, root_bounds) = builder.build(&mut refs, 0, 0);
        let mut bvh = Bvh8 {
            nodes: Vec::new(),
            packets: Vec::new(),
            sphere_leaves: Vec::new(),
            stats: BvhStats {
                prims: refs.len(),
                ..BvhStats::default()
            },
            simd: Avx2::detect(),
        };
        let plan = Plan::new(&root, root_bounds);
        let prims = Prims {
            tris,
            spheres,
            refs: &refs,
        };
        let mut spheres_out = Vec::new();
        match &root {
            BuildNode::Leaf { len: 0, .. } => {
                bvh.emit_lanes(&[], &prims, &mut spheres_out, 1);
            }
            BuildNode::Leaf { .. } => {
                bvh.emit_lanes(&[&plan], &prims, &mut spheres_out, 1);
            }
            BuildNode::Inner(_) => {
                bvh.emit(&plan, &prims, &mut spheres_out, 1);
            }
        }
        // Sphere leaves were numbered from 0 while the triangle packets were still being
        // written; they come after the packets in the leaf index space.
        let base = bvh.packets.len() as u32;
        for n in &mut bvh.nodes {
            for c in &mut n.child {
                if *c != super::NO_CHILD && *c & super::SPHERE_LEAF != 0 {
                    *c = super::LEAF | (base + (*c & !(super::LEAF | super::SPHERE_LEAF)));
                }
            }
        }
        bvh.sphere_leaves = spheres_out;
        bvh.stats.nodes = bvh.nodes.len();
        bvh.stats.leaves = bvh.packets.len() + bvh.sphere_leaves.len();
        bvh.stats.bytes = bvh.nodes.len() * std::mem::size_of::<Node>()
            + bvh.packets.len() * std::mem::size_of::<Packet>()
            + bvh
                .sphere_leaves
                .iter()
                .map(|l| l.spheres.len() * 20)
                .sum::<usize>();
        bvh
    }
}
