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

/// Four lanes of `op`.
#[inline(always)]
fn each4(op: impl Fn(usize) -> f64) -> [f64; 4] {
    [op(0), op(1), op(2), op(3)]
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

    /// Whether `intersect(o, d, tmin, tmax)` finds a hit, for four rays from one origin
    /// (`d[axis][lane]`), lanes with no ray given as `live`'s clear bits (their answer is
    /// false). The same f64 operations in the same order, lane by lane, so each answer is
    /// the one ray's; the origin's offset and its length are taken once, and the lanes'
    /// roots and divisions, which one ray's test waits on, overlap. Bit l of the result is
    /// lane l's answer.
    #[inline]
    pub fn hits4(&self, o: Vec3, d: [[f32; 4]; 3], tmin: f32, tmax: f32, live: u32) -> u32 {
        let c = self.center.as_dvec3();
        let r = self.radius as f64;
        let f = o.as_dvec3() - c;
        // The same for every lane: the origin's offset and its length.
        let scale = f.length() + r;
        let dd = d.map(|axis| axis.map(f64::from));
        let a = each4(|l| dd[0][l] * dd[0][l] + dd[1][l] * dd[1][l] + dd[2][l] * dd[2][l]);
        let t_ca = each4(|l| -(f.x * dd[0][l] + f.y * dd[1][l] + f.z * dd[2][l]) / a[l]);
        let q = [0, 1, 2].map(|k| each4(|l| f[k] + dd[k][l] * t_ca[l]));
        let h2 = each4(|l| r * r - (q[0][l] * q[0][l] + q[1][l] * q[1][l] + q[2][l] * q[2][l]));
        let half = each4(|l| (h2[l] / a[l]).sqrt());
        let t_err = each4(|l| gamma64(16.0) * scale / a[l].sqrt());
        let (tmin64, tmax64) = (tmin as f64, tmax as f64);
        let mut hits = 0;
        for l in 0..4 {
            let lo = tmin64.max(t_err[l]);
            let (t0, t1) = (t_ca[l] - half[l], t_ca[l] + half[l]);
            let hit = if t0 > lo && t0 < tmax64 {
                (t0 as f32) < tmax
            } else {
                t1 > lo && t1 < tmax64 && (t1 as f32) < tmax
            };
            let valid = a[l] != 0.0 && a[l].is_finite() && h2[l] >= 0.0;
            hits |= ((hit && valid) as u32) << l;
        }
        hits & live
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
    #[allow(clippy::needless_range_loop)] // lanes index every axis's array
    fn four_rays_at_once_answer_as_each_ray_alone() {
        // Random rays from points inside, on and outside spheres at several scales, aimed
        // at, beside and grazing them, with degenerate directions among them; the rays
        // from surface points leave and enter the sphere at t near 0, where the error
        // bound decides.
        let mut next = crate::sampling::test_uniforms(0x5eed);
        let (mut hits, mut tried) = (0, 0);
        for trial in 0..20_000 {
            let scale = 10f32.powf(next() * 6.0 - 3.0);
            let s = SphereGeom {
                center: Vec3::new(next(), next(), next()) * scale * 4.0,
                radius: scale * (0.05 + next()),
            };
            let offset = Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5);
            // A quarter of the origins on the surface, as a shadow ray's from a hit point.
            let o = if trial % 4 == 1 {
                s.center + offset.normalize() * s.radius
            } else {
                s.center + offset * s.radius * 6.0 * next()
            };
            let mut d = [[0.0f32; 4]; 3];
            for l in 0..4 {
                let aim =
                    s.center + Vec3::new(next() - 0.5, next() - 0.5, next() - 0.5) * s.radius * 2.5;
                let mut v = (aim - o) * (0.5 + next() * 2.0);
                match (trial + l) % 97 {
                    0 => v = Vec3::ZERO,
                    1 => v.x = f32::INFINITY,
                    2 => v.y = f32::NAN,
                    _ => {}
                }
                for a in 0..3 {
                    d[a][l] = v[a];
                }
            }
            let (tmin, tmax) = if trial % 3 == 0 {
                (0.0, 1.0)
            } else {
                (next() * 0.5, 0.5 + next() * 2.0)
            };
            let live = (trial % 16) as u32 | 1;
            let got = s.hits4(o, d, tmin, tmax, live);
            for l in 0..4 {
                let v = Vec3::new(d[0][l], d[1][l], d[2][l]);
                let want = live >> l & 1 == 1 && s.intersect(o, v, tmin, tmax).is_some();
                assert_eq!(
                    got >> l & 1 == 1,
                    want,
                    "trial {trial} lane {l}: {o:?} {v:?}"
                );
                hits += want as u32;
                tried += 1;
            }
        }
        assert!(
            hits > tried / 10 && hits < tried * 9 / 10,
            "{hits} of {tried}"
        );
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
