//! The wide node and leaf packet layouts the traversal reads.

use super::{LANES, NO_CHILD, WIDTH};
use crate::geometry::{SphereGeom, TriVerts};
use glam::Vec3;

/// Eight child boxes in lanes: `planes[axis][lane]` the low bounds, `planes[3 + axis]` the
/// high ones, so a ray picks its near and far plane of each axis by index, once; unused
/// lanes hold the empty box, which no ray meets, and `NO_CHILD`.
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(64))]
pub(super) struct Node {
    pub(super) planes: [[f32; WIDTH]; 6],
    pub(super) child: [u32; WIDTH],
}

pub(super) const EMPTY_NODE: Node = Node {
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
pub(super) struct Packet {
    pub(super) v: [[[f32; LANES]; 3]; 3],
    pub(super) prim: [u32; LANES],
}

impl Packet {
    #[inline(always)]
    pub(super) fn tri(&self, lane: usize) -> TriVerts {
        let v = &self.v;
        TriVerts([0, 1, 2].map(|k| Vec3::new(v[k][0][lane], v[k][1][lane], v[k][2][lane])))
    }

    #[inline(always)]
    pub(super) fn valid_lanes(&self) -> u32 {
        let mut m = 0;
        for (l, &p) in self.prim.iter().enumerate() {
            m |= ((p != u32::MAX) as u32) << l;
        }
        m
    }
}

/// Up to eight spheres of a leaf, tested one by one with the exact f64 sphere test (few
/// scenes have many; each is a single test, where a triangle packet saves eight).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct SphereLeaf {
    pub(super) spheres: Vec<(u32, SphereGeom)>,
}

/// Up to eight spheres in lanes, for the flat search of a scene too small for a tree
/// (see [`super::flat`]): centres `c[axis][lane]`, radii, and the primitive of each lane
/// (`u32::MAX` when unused).
#[derive(Clone, Debug, PartialEq)]
#[repr(C, align(32))]
pub(super) struct SphereLanes {
    pub(super) c: [[f32; LANES]; 3],
    pub(super) r: [f32; LANES],
    pub(super) prim: [u32; LANES],
    pub(super) valid: u32,
}

impl SphereLanes {
    /// The sphere of a lane, as the exact test takes it (the same values as its leaf's).
    #[inline(always)]
    pub(super) fn sphere(&self, lane: usize) -> SphereGeom {
        SphereGeom {
            center: Vec3::new(self.c[0][lane], self.c[1][lane], self.c[2][lane]),
            radius: self.r[lane],
        }
    }
}
