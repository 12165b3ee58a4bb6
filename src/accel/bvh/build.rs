//! The binary tree: binned SAH over primitive centroids (32 bins, leaves of at most eight
//! primitives of one kind), the object median below depth 48, subtrees built in parallel.
//!
//! The builder moves the primitives' boxes themselves between two buffers, level by level,
//! rather than indices into one array: a mesh whose faces are stored in no spatial order
//! (an OBJ file's) would otherwise read its boxes at random. Large nodes bin and partition
//! in fixed chunks on several threads; every union is exact, so the tree never depends on
//! the thread count.

use super::binning::{partition_into, Binning, Bins, Box3A, Extent, Ref};
use super::collapse::Plan;
use super::layout::{Node, Packet};
use super::{Avx2, Bvh8, BvhStats, LANES};
use crate::geometry::{Aabb, SphereGeom, TriVerts};
use rayon::prelude::*;

/// What the leaves are made of: the primitives and their order in the leaves.
pub(super) struct Prims<'a> {
    pub(super) tris: &'a [TriVerts],
    pub(super) spheres: &'a [SphereGeom],
    pub(super) refs: &'a [u32],
}
/// Subtrees at least this large are built on two threads.
const PARALLEL_MIN: usize = 4096;
/// Nodes at least this large bin and partition in chunks of `CHUNK` on several threads.
const PARALLEL_BIN_MIN: usize = 1 << 16;
const CHUNK: usize = 1 << 14;
/// Below this binary depth splits follow the SAH; deeper ones take the object median, so
/// the depth stays O(log N) on any input (e.g. exponentially spaced triangles).
const SAH_DEPTH: usize = 48;

#[derive(Debug)]
pub(super) enum BuildNode {
    Leaf { start: usize, len: usize },
    Inner(Box<[(BuildNode, Aabb); 2]>),
}

struct Builder {
    /// Primitives below this index are triangles, the others spheres.
    ntris: u32,
    /// Nodes at least this large bin and partition in chunks (`PARALLEL_BIN_MIN`).
    chunked_min: usize,
}

impl Builder {
    /// Builds the subtree over `cur` (whose extent is `e`), writing the primitives' order
    /// to `out`, which starts at `offset` in the final order; `spare` is scratch of the
    /// same length.
    fn build(
        &self,
        cur: &mut [Ref],
        spare: &mut [Ref],
        out: &mut [u32],
        offset: usize,
        depth: usize,
        e: Extent,
    ) -> (BuildNode, Aabb) {
        let bounds = e.bounds.aabb();
        if cur.len() <= LANES {
            return (self.leaves(cur, out, offset), bounds);
        }
        let sah = if depth < SAH_DEPTH {
            self.sah_partition(cur, spare, &e.centroids)
        } else {
            None
        };
        let (nl, le, re, from, to) = match sah {
            Some((nl, le, re)) => (nl, le, re, spare, cur),
            None => {
                let nl = median_partition(cur, &e.centroids);
                let (le, re) = (Extent::of(&cur[..nl]), Extent::of(&cur[nl..]));
                (nl, le, re, cur, spare)
            }
        };
        let (lf, rf) = from.split_at_mut(nl);
        let (lt, rt) = to.split_at_mut(nl);
        let (lo, ro) = out.split_at_mut(nl);
        let (l, r) = if nl.min(ro.len()) >= PARALLEL_MIN {
            rayon::join(
                || self.build(lf, lt, lo, offset, depth + 1, le),
                || self.build(rf, rt, ro, offset + nl, depth + 1, re),
            )
        } else {
            (
                self.build(lf, lt, lo, offset, depth + 1, le),
                self.build(rf, rt, ro, offset + nl, depth + 1, re),
            )
        };
        (BuildNode::Inner(Box::new([l, r])), bounds)
    }

    /// A leaf of at most eight references; one of each kind when triangles and spheres
    /// mix (triangles first, each kind in its order).
    fn leaves(&self, refs: &[Ref], out: &mut [u32], offset: usize) -> BuildNode {
        let is_tri = |r: &&Ref| r.id() < self.ntris;
        let ntris = refs.iter().filter(is_tri).count();
        let ordered = refs
            .iter()
            .filter(is_tri)
            .chain(refs.iter().filter(|r| !is_tri(r)));
        for (o, r) in out.iter_mut().zip(ordered) {
            *o = r.id();
        }
        if ntris == 0 || ntris == refs.len() {
            return BuildNode::Leaf {
                start: offset,
                len: refs.len(),
            };
        }
        let side = |start: usize, len: usize, tri: bool| {
            let part = refs.iter().filter(|r| is_tri(r) == tri);
            let leaf = BuildNode::Leaf { start, len };
            (leaf, Extent::of(part).bounds.aabb())
        };
        BuildNode::Inner(Box::new([
            side(offset, ntris, true),
            side(offset + ntris, refs.len() - ntris, false),
        ]))
    }

    /// Binned SAH over the centroids: moves `src` into `dst`, the left side first, and
    /// returns the left side's size and both sides' extents; None (nothing moved) when
    /// every centroid coincides.
    fn sah_partition(
        &self,
        src: &[Ref],
        dst: &mut [Ref],
        cb: &Box3A,
    ) -> Option<(usize, Extent, Extent)> {
        let binning = Binning::new(cb);
        if src.len() < self.chunked_min {
            let bins = Bins::of(src, &binning);
            let (axis, split) = bins.best_split(src.len(), &binning)?;
            let nl = bins.left_of(axis, split);
            let (left, right) = dst.split_at_mut(nl);
            let (le, re) = partition_into(src, left, right, &binning, axis, split);
            return Some((nl, le, re));
        }
        let chunks: Vec<Bins> = src
            .par_chunks(CHUNK)
            .map(|c| Bins::of(c, &binning))
            .collect();
        let total = chunks[1..].iter().fold(chunks[0], |a, b| a.merge(b));
        let (axis, split) = total.best_split(src.len(), &binning)?;
        let nl = total.left_of(axis, split);
        // Each chunk's sides go to their own places in the two sides, in chunk order.
        let (mut left, mut right) = dst.split_at_mut(nl);
        let mut jobs = Vec::with_capacity(chunks.len());
        for (c, bins) in src.chunks(CHUNK).zip(&chunks) {
            let k = bins.left_of(axis, split);
            let (l, lrest) = std::mem::take(&mut left).split_at_mut(k);
            let (r, rrest) = std::mem::take(&mut right).split_at_mut(c.len() - k);
            (left, right) = (lrest, rrest);
            jobs.push((c, l, r));
        }
        let (le, re) = jobs
            .into_par_iter()
            .map(|(c, l, r)| partition_into(c, l, r, &binning, axis, split))
            .reduce(
                || (Extent::EMPTY, Extent::EMPTY),
                |a, b| (a.0.union(&b.0), a.1.union(&b.1)),
            );
        Some((nl, le, re))
    }
}

/// Halves `refs` at the median centroid along the widest axis (index breaks ties).
fn median_partition(refs: &mut [Ref], cb: &Box3A) -> usize {
    let e = cb.max - cb.min;
    let axis = if e.x >= e.y && e.x >= e.z {
        0
    } else if e.y >= e.z {
        1
    } else {
        2
    };
    let mid = refs.len() / 2;
    refs.select_nth_unstable_by(mid, |a, b| {
        let (ca, cb) = (a.centroid()[axis], b.centroid()[axis]);
        ca.total_cmp(&cb).then(a.id().cmp(&b.id()))
    });
    mid
}

impl Bvh8 {
    /// Builds over every triangle and sphere that can be hit (degenerate and non-finite
    /// ones are left out, as the kd-tree does). Triangle i keeps index i in the hits,
    /// sphere j index `tris.len() + j`.
    pub fn build(tris: &[TriVerts], spheres: &[SphereGeom]) -> Bvh8 {
        Bvh8::build_chunked(tris, spheres, PARALLEL_BIN_MIN)
    }

    /// [`Bvh8::build`], with nodes of at least `chunked_min` references binned and
    /// partitioned in chunks (the tree must not depend on it).
    fn build_chunked(tris: &[TriVerts], spheres: &[SphereGeom], chunked_min: usize) -> Bvh8 {
        let ntris = tris.len();
        let mut cur: Vec<Ref> = (0..ntris + spheres.len())
            .into_par_iter()
            .filter_map(|i| {
                let b = match tris.get(i) {
                    Some(t) if t.is_degenerate() => return None,
                    Some(t) => t.bounds(),
                    None => spheres[i - ntris].bounds(),
                };
                (!b.is_empty() && b.min.is_finite() && b.max.is_finite())
                    .then(|| Ref::new(&b, i as u32))
            })
            .collect();
        let extent = cur
            .par_chunks(CHUNK)
            .map(Extent::of)
            .reduce(|| Extent::EMPTY, |a, b| a.union(&b));
        let mut spare = vec![Ref::ZERO; cur.len()];
        let mut refs = vec![0u32; cur.len()];
        let builder = Builder {
            ntris: ntris as u32,
            chunked_min,
        };
        let (root, root_bounds) = builder.build(&mut cur, &mut spare, &mut refs, 0, 0, extent);
        drop((cur, spare));
        let mut bvh = Bvh8 {
            nodes: Vec::new(),
            packets: Vec::new(),
            sphere_leaves: Vec::new(),
            stats: BvhStats {
                prims: refs.len(),
                ..BvhStats::default()
            },
            simd: Avx2::detect(),
            flat: None,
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
        bvh.flat = super::flat::Flat::of(&bvh);
        bvh
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Mesh;
    use glam::Vec3;

    /// Chunked binning and partitioning, on several threads, give the tree of the plain
    /// serial build: on a mesh in no spatial order, with spheres among the triangles.
    #[test]
    fn chunked_and_serial_builds_give_the_same_tree() {
        let mut tris = Mesh::icosphere(6).triangles();
        let mut state = 7u64;
        for i in (1..tris.len()).rev() {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            tris.swap(i, (state >> 33) as usize % (i + 1));
        }
        let spheres: Vec<SphereGeom> = (0..500)
            .map(|i| SphereGeom {
                center: Vec3::new(
                    (i % 10) as f32 * 0.2 - 1.0,
                    (i / 50) as f32 * 0.2 - 1.0,
                    0.0,
                ),
                radius: 0.01 + (i % 7) as f32 * 0.01,
            })
            .collect();
        assert!(tris.len() + spheres.len() > 4 * CHUNK);
        let build = |threads, chunked_min| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| format!("{:?}", Bvh8::build_chunked(&tris, &spheres, chunked_min)))
        };
        let serial = build(1, usize::MAX);
        assert!(serial.len() > 1_000_000);
        for (threads, chunked_min) in [(1, PARALLEL_BIN_MIN), (3, PARALLEL_BIN_MIN), (2, 64)] {
            assert!(
                serial == build(threads, chunked_min),
                "{threads} threads, chunks from {chunked_min}"
            );
        }
    }
}
