//! Watertight ray/triangle intersection (Woop, Benthin, Wald, JCGT 2013) with pbrt-v4's
//! f64 fallback on exactly-zero edge functions and its conservative `t > δt` bound.

use super::aabb::Aabb;
use super::ray::RayPrecomp;
use super::robust::gamma;
use glam::{DVec2, Vec3};

/// The three vertices of a triangle in world space (the only data traversal touches).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriVerts(pub [Vec3; 3]);

/// Barycentric hit: `t` along the ray and weights of vertices 0, 1, 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriHit {
    pub t: f32,
    pub b: [f32; 3],
}

impl TriVerts {
    pub fn bounds(&self) -> Aabb {
        let [a, b, c] = self.0;
        Aabb::new(a.min(b).min(c), a.max(b).max(c))
    }

    /// Unnormalised geometric normal (right-hand rule over vertices 0, 1, 2).
    pub fn cross(&self) -> Vec3 {
        let [a, b, c] = self.0;
        (b - a).cross(c - a)
    }

    /// True when the triangle has zero area (it can never be hit; its normal is undefined).
    pub fn is_degenerate(&self) -> bool {
        let [a, b, c] = self.0;
        let n = (b - a).as_dvec3().cross((c - a).as_dvec3());
        n.length_squared() == 0.0 || !n.is_finite()
    }

    /// Closest hit with `tmin <= t < tmax` (t conservatively positive), or None.
    #[inline]
    pub fn intersect(&self, r: &RayPrecomp, tmin: f32, tmax: f32) -> Option<TriHit> {
        let o = r.ray.o;
        let (kx, ky, kz) = (r.kx, r.ky, r.kz);
        let p0 = self.0[0] - o;
        let p1 = self.0[1] - o;
        let p2 = self.0[2] - o;
        let (mut p0x, mut p0y, mut p0z) = (p0[kx], p0[ky], p0[kz]);
        let (mut p1x, mut p1y, mut p1z) = (p1[kx], p1[ky], p1[kz]);
        let (mut p2x, mut p2y, mut p2z) = (p2[kx], p2[ky], p2[kz]);
        p0x += r.sx * p0z;
        p0y += r.sy * p0z;
        p1x += r.sx * p1z;
        p1y += r.sy * p1z;
        p2x += r.sx * p2z;
        p2y += r.sy * p2z;
        // Plain products keep each shared edge's function exactly antisymmetric between its
        // two triangles, which is what makes the test watertight.
        let mut e0 = p1x * p2y - p1y * p2x;
        let mut e1 = p2x * p0y - p2y * p0x;
        let mut e2 = p0x * p1y - p0y * p1x;
        if e0 == 0.0 || e1 == 0.0 || e2 == 0.0 {
            let (a, b, c) = (
                DVec2::new(p0x as f64, p0y as f64),
                DVec2::new(p1x as f64, p1y as f64),
                DVec2::new(p2x as f64, p2y as f64),
            );
            e0 = (b.x * c.y - b.y * c.x) as f32;
            e1 = (c.x * a.y - c.y * a.x) as f32;
            e2 = (a.x * b.y - a.y * b.x) as f32;
        }
        if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) && (e0 > 0.0 || e1 > 0.0 || e2 > 0.0) {
            return None;
        }
        let det = e0 + e1 + e2;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        p0z *= r.sz;
        p1z *= r.sz;
        p2z *= r.sz;
        let t_scaled = e0 * p0z + e1 * p1z + e2 * p2z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < tmax * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > tmax * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        if t < tmin || t >= tmax {
            return None;
        }
        // Conservative positivity of t (pbrt-v4 IntersectTriangle).
        let max_zt = p0z.abs().max(p1z.abs()).max(p2z.abs());
        let delta_z = gamma(3) * max_zt;
        let max_xt = p0x.abs().max(p1x.abs()).max(p2x.abs());
        let max_yt = p0y.abs().max(p1y.abs()).max(p2y.abs());
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = e0.abs().max(e1.abs()).max(e2.abs());
        let delta_t =
            3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        Some(TriHit {
            t,
            b: [e0 * inv_det, e1 * inv_det, e2 * inv_det],
        })
    }

    /// Hit point rebuilt from barycentrics and its absolute error bound per axis
    /// (pbrt-v4 §6.8.5: γ(7)·Σ|bᵢpᵢ|), independent of how far the ray came from.
    pub fn point_and_error(&self, b: [f32; 3]) -> (Vec3, Vec3) {
        let [a, bb, c] = self.0;
        let p = a * b[0] + bb * b[1] + c * b[2];
        let err = ((a * b[0]).abs() + (bb * b[1]).abs() + (c * b[2]).abs()) * gamma(7);
        (p, err)
    }
}

/// Sutherland–Hodgman clip of a triangle to a box: the bounds of the part inside, or an
/// empty box. Used for the kd-tree's perfect splits. The clip runs in f64 and its result is
/// rounded outwards, then intersected with `b`, so it always contains the true part and
/// never grows outside the node.
pub fn clip_triangle_bounds(tri: &TriVerts, b: &Aabb) -> Aabb {
    use glam::DVec3;
    let mut poly = [DVec3::ZERO; 9];
    let mut tmp = [DVec3::ZERO; 9];
    let mut n = 3;
    for (p, v) in poly.iter_mut().zip(tri.0) {
        *p = v.as_dvec3();
    }
    for axis in 0..3 {
        for side in 0..2 {
            let plane = if side == 0 { b.min[axis] } else { b.max[axis] } as f64;
            let inside = |p: DVec3| {
                if side == 0 {
                    p[axis] >= plane
                } else {
                    p[axis] <= plane
                }
            };
            let mut m = 0;
            for i in 0..n {
                let cur = poly[i];
                let nxt = poly[(i + 1) % n];
                let (ci, ni) = (inside(cur), inside(nxt));
                if ci && m < 9 {
                    tmp[m] = cur;
                    m += 1;
                }
                if ci != ni && m < 9 {
                    let t = (plane - cur[axis]) / (nxt[axis] - cur[axis]);
                    let mut q = cur + (nxt - cur) * t;
                    q[axis] = plane;
                    tmp[m] = q;
                    m += 1;
                }
            }
            n = m;
            poly[..n].copy_from_slice(&tmp[..n]);
            if n == 0 {
                return Aabb::EMPTY;
            }
        }
    }
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for p in &poly[..n] {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let lo = lo.as_vec3();
    let hi = hi.as_vec3();
    let out = Aabb::new(
        Vec3::new(
            super::robust::next_float_down(lo.x),
            super::robust::next_float_down(lo.y),
            super::robust::next_float_down(lo.z),
        ),
        Vec3::new(
            super::robust::next_float_up(hi.x),
            super::robust::next_float_up(hi.y),
            super::robust::next_float_up(hi.z),
        ),
    );
    out.intersection(b).intersection(&tri.bounds())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ray::Ray;

    fn tri() -> TriVerts {
        TriVerts([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ])
    }

    #[test]
    fn hits_inside_and_reports_barycentrics() {
        let r = RayPrecomp::new(Ray::new(Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.0));
        let h = tri().intersect(&r, 0.0, f32::INFINITY).unwrap();
        assert!((h.t - 1.0).abs() < 1e-6);
        assert!((h.b[0] - 0.5).abs() < 1e-6);
        assert!((h.b[1] - 0.25).abs() < 1e-6);
        assert!((h.b[2] - 0.25).abs() < 1e-6);
    }

    #[test]
    fn misses_outside_behind_and_beyond_tmax() {
        let t = tri();
        let r = RayPrecomp::new(Ray::new(Vec3::new(0.8, 0.8, 1.0), -Vec3::Z, 0.0));
        assert!(t.intersect(&r, 0.0, f32::INFINITY).is_none());
        let r = RayPrecomp::new(Ray::new(Vec3::new(0.2, 0.2, 1.0), Vec3::Z, 0.0));
        assert!(t.intersect(&r, 0.0, f32::INFINITY).is_none());
        let r = RayPrecomp::new(Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0));
        assert!(t.intersect(&r, 0.0, 0.5).is_none());
        assert!(t.intersect(&r, 1.5, 3.0).is_none());
    }

    #[test]
    fn collinear_triangle_is_degenerate_and_never_hit() {
        let t = TriVerts([Vec3::ZERO, Vec3::ONE, Vec3::splat(2.0)]);
        assert!(t.is_degenerate());
        let r = RayPrecomp::new(Ray::new(Vec3::new(1.0, 1.0, -5.0), Vec3::Z, 0.0));
        assert!(t.intersect(&r, 0.0, f32::INFINITY).is_none());
    }

    #[test]
    fn clipping_keeps_only_the_inside_part() {
        let t = TriVerts([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(4.0, 0.0, 0.0),
            Vec3::new(0.0, 4.0, 0.0),
        ]);
        let b = Aabb::new(Vec3::new(2.0, -1.0, -1.0), Vec3::new(5.0, 5.0, 1.0));
        let c = clip_triangle_bounds(&t, &b);
        assert!(c.min.x >= 2.0 && c.min.x < 2.0001);
        assert!((c.max.y - 2.0).abs() < 1e-6);
        let far = Aabb::new(Vec3::splat(10.0), Vec3::splat(11.0));
        assert!(clip_triangle_bounds(&t, &far).is_empty());
    }
}
