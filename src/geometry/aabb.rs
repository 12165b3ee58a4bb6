//! Axis-aligned boxes and the robust slab test (Williams et al. 2005; Ize 2013).

use super::ray::RayPrecomp;
use super::robust::{far_inflation, max_keep, min_keep};
use glam::Vec3;

/// Closed axis-aligned box `[min, max]`. The empty box has min > max.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    pub fn from_point(p: Vec3) -> Self {
        Aabb { min: p, max: p }
    }

    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    pub fn union(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn intersection(&self, o: &Aabb) -> Aabb {
        Aabb {
            min: self.min.max(o.min),
            max: self.max.min(o.max),
        }
    }

    pub fn extent(&self) -> Vec3 {
        self.max - self.min
    }

    pub fn surface_area(&self) -> f32 {
        if self.is_empty() {
            return 0.0;
        }
        let e = self.extent();
        2.0 * (e.x * e.y + e.y * e.z + e.z * e.x)
    }

    pub fn contains(&self, o: &Aabb) -> bool {
        self.min.cmple(o.min).all() && self.max.cmpge(o.max).all()
    }

    /// Clips `[tmin, tmax]` to the box. An axis whose slab distances come out NaN (origin
    /// on a slab plane, direction 0 on that axis) constrains nothing: the ray lies in a
    /// face of the closed box. `t_far` is inflated by `far_inflation()` so no boundary hit
    /// is lost (Ize 2013). Three axes at once in SIMD lanes.
    #[inline]
    pub fn intersect(&self, r: &RayPrecomp, tmin: f32, tmax: f32) -> Option<(f32, f32)> {
        use glam::Vec3A;
        let ta = (Vec3A::from(self.min) - r.o_a) * r.inv_a;
        let tb = (Vec3A::from(self.max) - r.o_a) * r.inv_a;
        let nan = ta.cmpne(ta) | tb.cmpne(tb);
        let near = Vec3A::select(nan, Vec3A::splat(f32::NEG_INFINITY), ta.min(tb));
        let far = Vec3A::select(nan, Vec3A::splat(f32::INFINITY), ta.max(tb));
        let far = far * far_inflation();
        let t0 = max_keep(tmin, near.max_element());
        let t1 = min_keep(tmax, far.min_element());
        (t0 <= t1).then_some((t0, t1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ray::Ray;

    fn hit(o: Vec3, d: Vec3) -> bool {
        let b = Aabb::new(Vec3::ZERO, Vec3::ONE);
        b.intersect(&RayPrecomp::new(Ray::new(o, d, 0.0)), 0.0, f32::INFINITY)
            .is_some()
    }

    #[test]
    fn slab_cases_of_williams_and_ize() {
        assert!(hit(Vec3::new(0.0, 0.5, -1.0), Vec3::new(0.0, 0.0, 1.0)));
        assert!(hit(Vec3::new(1.0, 0.5, -1.0), Vec3::new(0.0, 0.0, 1.0)));
        assert!(hit(Vec3::new(0.5, 0.5, -1.0), Vec3::new(0.0, 0.0, 1.0)));
        assert!(hit(Vec3::new(0.5, 0.5, -1.0), Vec3::new(-0.0, 0.0, 1.0)));
        assert!(!hit(Vec3::new(2.0, 0.5, -1.0), Vec3::new(0.0, 0.0, 1.0)));
    }

    #[test]
    fn flat_boxes_are_hittable() {
        let b = Aabb::new(Vec3::new(0.0, 0.0, 0.5), Vec3::new(1.0, 1.0, 0.5));
        let r = RayPrecomp::new(Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 0.0));
        assert!(b.intersect(&r, 0.0, f32::INFINITY).is_some());
    }
}
