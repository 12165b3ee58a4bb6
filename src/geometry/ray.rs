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

/// The watertight test's axes and shear constants (Woop, Benthin, Wald 2013) from d and
/// 1/d: kz the axis of largest |d|, kx and ky the others in cyclic order, swapped when
/// d[kz] < 0 so the winding is kept; (sx, sy, sz) = (−d[kx]/d[kz], −d[ky]/d[kz], 1/d[kz])
/// with the given reciprocal (any per-ray constants keep the test watertight; only their
/// rounding changes). Selects, not branches: the SIMD traversal builds these per ray.
#[inline(always)]
pub fn shear_constants(d: Vec3, inv_d: Vec3) -> ([usize; 3], [f32; 3]) {
    const NEXT: [usize; 3] = [1, 2, 0];
    let ad = d.abs();
    let (m, i) = if ad.x > ad.y { (ad.x, 0) } else { (ad.y, 1) };
    let kz = if m > ad.z { i } else { 2 };
    let (d, inv_d) = (d.to_array(), inv_d.to_array());
    let (a, b) = (NEXT[kz], NEXT[NEXT[kz]]);
    let (kx, ky) = if d[kz] < 0.0 { (b, a) } else { (a, b) };
    let sz = inv_d[kz];
    ([kx, ky, kz], [-d[kx] * sz, -d[ky] * sz, sz])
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
        let ([kx, ky, kz], [sx, sy, sz]) = shear_constants(d, inv_d);
        RayPrecomp {
            ray,
            inv_d,
            o_a: glam::Vec3A::from(ray.o),
            inv_a,
            neg,
            kx,
            ky,
            kz,
            sx,
            sy,
            sz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branch-free axes and shears against the textbook's nested choice (Woop et al.),
    /// on every sign and tie pattern of |d| and on random directions.
    #[test]
    fn shear_constants_match_the_nested_choice() {
        let reference = |d: Vec3| {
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
            let sz = 1.0 / d[kz];
            ([kx, ky, kz], [-d[kx] * sz, -d[ky] * sz, sz])
        };
        let mut dirs = Vec::new();
        let vals = [-2.0f32, -1.0, -0.0, 0.0, 1.0, 2.0, 0.5];
        for &x in &vals {
            for &y in &vals {
                for &z in &vals {
                    dirs.push(Vec3::new(x, y, z));
                }
            }
        }
        let mut s = 12345u32;
        for _ in 0..10_000 {
            let mut f = || {
                s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (s >> 8) as f32 / (1 << 24) as f32 * 2.0 - 1.0
            };
            dirs.push(Vec3::new(f(), f(), f()));
        }
        for d in dirs {
            let inv = Vec3::ONE / d;
            let (axes, shear) = shear_constants(d, inv);
            let (want_axes, want_shear) = reference(d);
            assert_eq!(axes, want_axes, "{d:?}");
            let bits = |v: [f32; 3]| v.map(f32::to_bits);
            assert_eq!(bits(shear), bits(want_shear), "{d:?}");
        }
    }
}
