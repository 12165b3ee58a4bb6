//! Gathering the primitives whose boxes pass a caller's test, by a walk down the wide
//! nodes that enters only the children whose boxes pass it (the occluder lists of
//! [`crate::accel::cone`] for scenes too large to scan).

use super::{Bvh8, LANES, LEAF, NO_CHILD};
use crate::geometry::{Aabb, SphereGeom, TriVerts};

/// A conservative region test: which boxes, triangles and spheres a region may meet. A
/// box must pass whenever it holds a primitive that passes.
pub trait Region {
    fn may_reach(&self, b: &Aabb) -> bool;
    /// Bit `l` set when the box `lo[axis][l]`–`hi[axis][l]` may be reached, as `may_reach`.
    fn may_reach_boxes(&self, lo: &[[f32; LANES]; 3], hi: &[[f32; LANES]; 3]) -> u32;
    fn may_reach_triangle(&self, t: &TriVerts) -> bool;
    /// Bit `l` set when triangle `v[vertex][axis][l]` may be reached, as
    /// `may_reach_triangle`.
    fn may_reach_triangles(&self, v: &[[[f32; LANES]; 3]; 3]) -> u32;
    fn may_reach_sphere(&self, s: &SphereGeom) -> bool;
}

impl Bvh8 {
    /// Pushes onto `out` every primitive but `skip` that `region` may reach, entering only
    /// the nodes whose boxes it may reach. Gives up, returning false, once more than `cap`
    /// are found. `stack` is scratch.
    pub fn gather(
        &self,
        region: &impl Region,
        skip: u32,
        cap: usize,
        out: &mut Vec<u32>,
        stack: &mut Vec<u32>,
    ) -> bool {
        out.clear();
        stack.clear();
        if self.stats.prims == 0 {
            return true;
        }
        stack.push(0);
        while let Some(cur) = stack.pop() {
            if cur & LEAF == 0 {
                let node = &self.nodes[cur as usize];
                let [x0, y0, z0, x1, y1, z1] = &node.planes;
                let mut mask = region.may_reach_boxes(&[*x0, *y0, *z0], &[*x1, *y1, *z1]);
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    if node.child[lane] != NO_CHILD {
                        stack.push(node.child[lane]);
                    }
                }
            } else if let Some(p) = self.packets.get((cur & !LEAF) as usize) {
                let mut mask = region.may_reach_triangles(&p.v) & p.valid_lanes();
                while mask != 0 {
                    let lane = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    let prim = p.prim[lane];
                    if prim == skip {
                        continue;
                    }
                    if out.len() == cap {
                        return false;
                    }
                    out.push(prim);
                }
            } else {
                for &(prim, s) in &self.sphere_leaf(cur).spheres {
                    if prim == skip || !region.may_reach_sphere(&s) {
                        continue;
                    }
                    if out.len() == cap {
                        return false;
                    }
                    out.push(prim);
                }
            }
        }
        true
    }
}
