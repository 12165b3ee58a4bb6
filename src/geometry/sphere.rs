//! Ray/sphere intersection in f64 after moving the origin to the closest-approach point
//! (Haines et al., Ray Tracing Gems ch. 7; Mitsuba 3 `sphere.cpp`), so tiny far spheres
//! and huge floor spheres are hit to within a few ulps.

use super::aabb::Aabb;
use super::robust::{gamma, next_float_down, next_float_up};
use glam::{DVec3, Vec3};

/// A sphere in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereGeom {
    pub center: Vec3,
    pub radius: f32,
}

/// f64 unit roundoff bound for `n` operations.
fn gamma64(n: f64) -> f64 {
    let e = f64::EPSILON * 0.5 * n;
    e / (1.0 - e)
}

impl SphereGeom {
    pub fn bounds(&self) -> Aabb {
        let r = Vec3::splat(self.radius);
        let lo = self.center - r;
        let hi = self.center + r;
        Aabb::new(
            Vec3::new(
                next_float_down(lo.x),
                next_float_down(lo.y),
                next_float_down(lo.z),
            ),
            Vec3::new(
                next_float_up(hi.x),
                next_float_up(hi.y),
                next_float_up(hi.z),
            ),
        )
    }

    /// Nearest root t with `tmin <= t < tmax`, conservatively positive.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, tmin: f32, tmax: f32) -> Option<f32> {
        let c = self.center.as_dvec3();
        let r = self.radius as f64;
        let f = o.as_dvec3() - c;
        let dd = d.as_dvec3();
        let a = dd.length_squared();
        if a == 0.0 || !a.is_finite() {
            return None;
        }
        // Closest approach: t_ca and the squared distance of that point from the centre.
        let t_ca = -f.dot(dd) / a;
        let q = f + dd * t_ca;
        let h2 = r * r - q.length_squared();
        if !(h2 >= 0.0) {
            return None;
        }
        let half = (h2 / a).sqrt();
        let t0 = t_ca - half;
        let t1 = t_ca + half;
        // Error of t from the f64 evaluation, relative to the scale of the problem.
        let t_err = gamma64(16.0) * (f.length() + r) / a.sqrt();
        let lo = (tmin as f64).max(t_err);
        for t in [t0, t1] {
            if t > lo && t < tmax as f64 {
                let tf = t as f32;
                if tf >= tmax {
                    return None;
                }
                return Some(tf.max(tmin));
            }
        }
        None
    }

    /// Hit point re-projected onto the sphere (pbrt-v4), its error bound and outward normal.
    pub fn point_error_normal(&self, o: Vec3, d: Vec3, t: f32) -> (Vec3, Vec3, Vec3) {
        let c = self.center.as_dvec3();
        let r = self.radius as f64;
        let p = o.as_dvec3() + d.as_dvec3() * t as f64;
        let v = p - c;
        let len = v.length();
        let n = if len > 0.0 { v / len } else { DVec3::Y };
        let p = c + n * r;
        let pf = p.as_vec3();
        let err = pf.abs() * gamma(2) + Vec3::splat(f32::from_bits(1));
        (pf, err, n.as_vec3())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_sphere_hits_front_and_back() {
        let s = SphereGeom {
            center: Vec3::ZERO,
            radius: 1.0,
        };
        let t = s
            .intersect(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 0.0, f32::INFINITY)
            .unwrap();
        assert!((t - 4.0).abs() < 1e-6);
        let t = s
            .intersect(Vec3::ZERO, Vec3::Z, 0.0, f32::INFINITY)
            .unwrap();
        assert!((t - 1.0).abs() < 1e-6);
        assert!(s
            .intersect(Vec3::new(0.0, 2.0, -5.0), Vec3::Z, 0.0, f32::INFINITY)
            .is_none());
        assert!(s
            .intersect(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 0.0, 3.0)
            .is_none());
    }

    #[test]
    fn small_far_sphere_has_no_false_misses() {
        // A unit sphere at distance D, impact parameter b in [0, 0.999) (Haines et al., Ray
        // Tracing Gems ch. 7: the textbook quadratic loses such grazing hits).
        for &dist in &[1e2f32, 1e3, 1e4, 1e5] {
            let s = SphereGeom {
                center: Vec3::new(0.0, 0.0, dist),
                radius: 1.0,
            };
            for i in 0..1000 {
                let b = 0.999 * i as f64 / 1000.0;
                let target = DVec3::new(b, 0.0, dist as f64 - (1.0 - b * b).sqrt());
                let d = target.normalize().as_vec3();
                let t = s.intersect(Vec3::ZERO, d, 0.0, f32::INFINITY);
                let t = t.unwrap_or_else(|| panic!("miss at D={dist} b={b}"));
                // The f32 t must put the point on the sphere to within a few ulps of t.
                let p = d.as_dvec3() * t as f64;
                let radial = ((p - s.center.as_dvec3()).length() - 1.0).abs();
                let ulp_t = (next_float_up(t) - t) as f64;
                assert!(
                    radial <= 4.0 * ulp_t,
                    "D={dist} b={b} t={t} off by {radial}"
                );
            }
        }
    }

    #[test]
    fn huge_floor_sphere_hit_point_lies_on_the_surface() {
        let r = 6.4e6f32;
        let s = SphereGeom {
            center: Vec3::new(0.0, -r, 0.0),
            radius: r,
        };
        for i in 0..100 {
            let ang = 0.005 + 0.495 * i as f32 / 100.0;
            let d = Vec3::new(ang.cos(), -ang.sin(), 0.0);
            let o = Vec3::new(0.0, 1.0, 0.0);
            let t = s.intersect(o, d, 0.0, f32::INFINITY).unwrap();
            let (p, _, _) = s.point_error_normal(o, d, t);
            let dist = (p.as_dvec3() - s.center.as_dvec3()).length();
            assert!((dist - r as f64).abs() <= 1e-6 * r as f64);
        }
    }
}
