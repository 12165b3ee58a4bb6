//! The node and leaf tests in plain lanes, for CPUs without AVX2 (and for tests that
//! compare the two paths): the node test is the kd-tree's NaN-neutral slab test per lane;
//! every leaf lane goes to the scalar watertight test.

use super::flat::{may_meet_portable, SphereRay};
use super::layout::{Node, Packet, SphereLanes};
use super::traverse::{Kernel, LeafOut, NodeRay};
use super::WIDTH;
use crate::geometry::robust::far_inflation;
use crate::geometry::Ray;

#[derive(Clone, Copy)]
pub(super) struct Portable;

impl Kernel for Portable {
    type Ray = (NodeRay, f32);
    type LeafRay = ();

    #[inline(always)]
    fn prepare(self, r: &NodeRay, tmin: f32) -> Self::Ray {
        (*r, tmin)
    }

    #[inline(always)]
    fn inv(self, r: &Self::Ray) -> [f32; 3] {
        r.0.inv
    }

    #[inline(always)]
    fn prepare_leaf(self, _r: &Ray, _inv: [f32; 3]) {}

    #[inline(always)]
    fn node(self, n: &Node, (r, tmin): &Self::Ray, tmax: f32) -> (u32, [f32; WIDTH]) {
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
    fn leaf(self, p: &Packet, _r: &(), _tmin: f32, _tmax: f32, _out: &mut LeafOut) -> (u32, u32) {
        (0, p.valid_lanes())
    }

    #[inline(always)]
    fn spheres(self, g: &SphereLanes, r: &SphereRay) -> u32 {
        may_meet_portable(g, r)
    }
}
