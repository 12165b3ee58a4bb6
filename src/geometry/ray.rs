//! Rays and the per-ray precomputation shared by the slab test and the watertight
//! triangle test (built once per ray, never per primitive).

use glam::Vec3;

/// A ray `o + t·d`; `d` need not be normalised. `time` is the scene time it sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub o: Vec3,
    pub d: Vec3,
    pub time: f32,
}

impl Ray {
    pub fn new(o: Vec3, d: Vec3, time: f32) -> Self {
        Ray { o, d, time }
    }

    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.o + self.d * t
    }
}

/// 1/d per axis (one SIMD division; ±inf for zero components, keeping the sign of ±0) and
/// the signs the slab tests order their planes by (Williams et al. 2005).
#[inline(always)]
pub fn reciprocal_and_signs(d: Vec3) -> (Vec3, [bool; 3]) {
    let inv = Vec3::from(glam::Vec3A::ONE / glam::Vec3A::from(d));
    (inv, [inv.x < 0.0, inv.y < 0.0, inv.z < 0.0])
}

/// What the slab test and the watertight test need of a ray, computed once.
#[derive(Clone, Copy, Debug)]
pub struct RayPrecomp {
    pub ray: Ray,
    /// 1/d per axis (±inf for zero components, keeping the sign of ±0).
    pub inv_d: Vec3,
    /// Origin and 1/d in SIMD form for the slab test.
    pub o_a: glam::Vec3A,
    pub inv_a: glam::Vec3A,
    /// Signs taken from `inv_d` (Williams et al. 2005), so −0 behaves as negative.
    pub neg: [bool; 3],
    /// Watertight test: axis of largest |d| and the two others, winding preserved.
    pub kx: usize,
    pub ky: usize,
    pub kz: usize,
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
}

impl RayPrecomp {
    #[inline(always)]
    pub fn new(ray: Ray) -> Self {
        let d = ray.d;
        let (inv_d, neg) = reciprocal_and_signs(d);
        let inv_a = glam::Vec3A::from(inv_d);
        let ad = d.abs();
        let kz = if ad.x > ad.y {
            if ad.x > ad.z {
                0
            } else {
                2
            }
        } else if ad.y > ad.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        // The shear constants reuse the SIMD reciprocal instead of three more divisions
        // (any per-ray constants keep the test watertight; only their rounding changes).
        let sz = inv_d[kz];
        RayPrecomp {
            ray,
            inv_d,
            o_a: glam::Vec3A::from(ray.o),
            inv_a,
            neg,
            kx,
            ky,
            kz,
            sx: -d[kx] * sz,
            sy: -d[ky] * sz,
            sz,
        }
    }
}
