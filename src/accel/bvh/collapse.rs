//! The binary tree laid out in wide nodes: which binary nodes become lanes of which wide
//! node, chosen by dynamic programming on the SAH cost, then written depth first.

use super::build::{BuildNode, Prims};
use super::layout::{Packet, SphereLeaf, EMPTY_NODE};
use super::{Bvh8, LANES, LEAF, SPHERE_LEAF, WIDTH};
use crate::geometry::Aabb;

/// Relative costs of testing a wide node and a leaf packet, for the collapse.
const NODE_COST: f32 = 1.0;
const PACKET_COST: f32 = 1.0;

/// How a binary subtree is laid out in wide nodes, chosen by dynamic programming to
/// minimise the SAH cost (Ylitie, Karras, Laine 2017): `spread[j]` is the least cost of
/// the subtree when it may take up to j lanes of its parent, `split[j]` how many of those
/// go to the left child (0: the subtree takes one lane, as a leaf or its own wide node).
/// Greedy collapsing (open the largest child) left 45 % of the bunny's nodes with two
/// children; this fills them.
pub(super) struct Plan<'a> {
    node: &'a BuildNode,
    bounds: Aabb,
    spread: [f32; WIDTH + 1],
    split: [u8; WIDTH + 1],
    kids: Option<Box<[Plan<'a>; 2]>>,
}

impl<'a> Plan<'a> {
    pub(super) fn new(node: &'a BuildNode, bounds: Aabb) -> Plan<'a> {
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

impl Bvh8 {
    /// Writes the wide node `plan` (an inner binary node) with the lanes its plan chose,
    /// then their subtrees depth first; returns the node's index.
    pub(super) fn emit(
        &mut self,
        plan: &Plan,
        prims: &Prims,
        spheres: &mut Vec<SphereLeaf>,
        depth: usize,
    ) -> u32 {
        let mut lanes = Vec::with_capacity(WIDTH);
        plan.own_lanes(&mut lanes);
        self.emit_lanes(&lanes, prims, spheres, depth)
    }

    pub(super) fn emit_lanes(
        &mut self,
        lanes: &[&Plan],
        prims: &Prims,
        spheres: &mut Vec<SphereLeaf>,
        depth: usize,
    ) -> u32 {
        let me = self.nodes.len();
        self.nodes.push(EMPTY_NODE);
        self.fill(me, lanes, prims, spheres, depth);
        me as u32
    }

    /// Fills node `me`: first the packets of all its leaf lanes and the slots of all its
    /// inner lanes, each group contiguous (siblings a ray crosses together share cache
    /// lines and prefetch streams), then the inner lanes' subtrees.
    fn fill(
        &mut self,
        me: usize,
        lanes: &[&Plan],
        prims: &Prims,
        spheres: &mut Vec<SphereLeaf>,
        depth: usize,
    ) {
        let (tris, refs) = (prims.tris, prims.refs);
        let ntris = tris.len() as u32;
        self.stats.max_depth = self.stats.max_depth.max(depth);
        let mut inner = Vec::new();
        for (lane, plan) in lanes.iter().enumerate() {
            let child = match plan.node {
                // A leaf holds one kind (the builder saw to it): spheres are numbered apart
                // and renumbered after the triangle packets once all are written.
                BuildNode::Leaf { start, len } if *len > 0 && refs[*start] >= ntris => {
                    let leaf = refs[*start..start + len]
                        .iter()
                        .map(|&p| (p, prims.spheres[(p - ntris) as usize]))
                        .collect();
                    spheres.push(SphereLeaf { spheres: leaf });
                    LEAF | SPHERE_LEAF | (spheres.len() as u32 - 1)
                }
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
            self.fill(slot, &sub, prims, spheres, depth + 1);
        }
    }
}
