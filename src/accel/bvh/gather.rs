//! Gathering the primitives whose boxes pass a caller's test, by a walk down the wide
//! nodes that enters only the children whose boxes pass it (the occluder lists of
//! [`crate::accel::cone`] for scenes too large to scan).

use super::{Bvh8, LEAF, NO_CHILD, WIDTH};
use crate::geometry::{Aabb, SphereGeom, TriVerts};
use glam::Vec3;

/// A conservative region test: which boxes, triangles and spheres a region may meet. A
/// box must pass whenever it holds a primitive that passes.
pub trait Region {
    fn may_reach(&self, b: &Aabb) -> bool;
    fn may_reach_triangle(&self, t: &TriVerts) -> bool;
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
                for lane in 0..WIDTH {
                    let child = node.child[lane];
                    if child == NO_CHILD {
                        continue;
                    }
                    let p = &node.planes;
                    let b = Aabb::new(
                        Vec3::new(p[0][lane], p[1][lane], p[2][lane]),
                        Vec3::new(p[3][lane], p[4][lane], p[5][lane]),
                    );
                    if region.may_reach(&b) {
                        stack.push(child);
                    }
                }
            } else if let Some(p) = self.packets.get((cur & !LEAF) as usize) {
                for lane in 0..p.prim.len() {
                    let prim = p.prim[lane];
                    if prim == u32::MAX || prim == skip || !region.may_reach_triangle(&p.tri(lane))
                    {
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
