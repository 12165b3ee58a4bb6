//! Light sources: point, sphere (sampled on the disc facing the shaded point) and
//! rectangle (thesis 3.1.1), possibly moving; area lights are also visible shapes.

use crate::geometry::{Ray, RayPrecomp, SphereGeom, TriVerts};
use crate::sampling::warp::{concentric_disc, concentric_disc4, orthonormal_basis};
use crate::scene::transform::MotionPath;
use crate::scene::Color;
use glam::{Vec3, Vec4};

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightShape {
    Point(Vec3),
    Sphere {
        center: Vec3,
        radius: f32,
    },
    /// The parallelogram A + α·ab + β·ad, α, β ∈ [0, 1).
    Rect {
        a: Vec3,
        ab: Vec3,
        ad: Vec3,
    },
}

#[derive(Clone, Debug)]
pub struct Light {
    pub shape: LightShape,
    pub color: Color,
    pub samples: u32,
    /// Integrated where nothing can block it (see [`crate::scene::LightDesc::integrable`]).
    pub integrable: bool,
    /// Rigid motion applied to `shape` (only when the shutter is open over moving things).
    pub path: Option<MotionPath>,
    /// `shape`'s bounding ball, for the test every camera ray makes against a still light.
    ball: (Vec3, f32),
}

impl Light {
    pub fn new(
        shape: LightShape,
        color: Color,
        samples: u32,
        integrable: bool,
        path: Option<MotionPath>,
    ) -> Light {
        Light {
            shape,
            color,
            samples,
            integrable,
            path,
            ball: shape.bounding_ball(),
        }
    }

    /// Where `ray` meets the light's shape at its time before `tmax` (as
    /// [`LightShape::intersect`] of [`Light::at`]; a still light's ball is kept).
    #[inline(always)]
    pub fn hit_by(&self, ray: &Ray, tmax: f32) -> Option<f32> {
        match &self.path {
            None => self.shape.intersect_within(ray, tmax, self.ball),
            Some(path) => self.moved(path, ray.time).intersect(ray, tmax),
        }
    }

    pub fn is_area(&self) -> bool {
        !matches!(self.shape, LightShape::Point(_))
    }

    /// The light's shape at scene time `t`.
    #[inline(always)]
    pub fn at(&self, t: f32) -> LightShape {
        match &self.path {
            None => self.shape,
            Some(path) => self.moved(path, t),
        }
    }

    /// The moving case, out of line so that the static one inlines into every caller (as
    /// a call, once per ray and light, it cost more than the copy it returns).
    #[inline(never)]
    fn moved(&self, path: &MotionPath, t: f32) -> LightShape {
        let m = path.at(t);
        let pt = |p: Vec3| m.rotation * p + m.translation;
        match self.shape {
            LightShape::Point(p) => LightShape::Point(pt(p)),
            LightShape::Sphere { center, radius } => LightShape::Sphere {
                center: pt(center),
                radius,
            },
            LightShape::Rect { a, ab, ad } => LightShape::Rect {
                a: pt(a),
                ab: m.rotation * ab,
                ad: m.rotation * ad,
            },
        }
    }
}

/// Sample points of one light as seen from one shading point.
#[derive(Clone, Copy, Debug)]
pub struct LightSampler {
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    disc: bool,
}

impl LightSampler {
    #[inline]
    pub fn point(&self, u: [f32; 2]) -> Vec3 {
        if self.disc {
            let [x, y] = concentric_disc(u);
            self.origin + self.u * x + self.v * y
        } else {
            self.origin + self.u * u[0] + self.v * u[1]
        }
    }

    /// `point` of four samples in lanes (`u0`, `u1` their coordinates), per axis; each
    /// lane bit-identical to `point`.
    #[inline]
    pub fn points4(&self, u0: Vec4, u1: Vec4) -> [Vec4; 3] {
        let (x, y) = if self.disc {
            concentric_disc4(u0, u1)
        } else {
            (u0, u1)
        };
        [0, 1, 2].map(|a| Vec4::splat(self.origin[a]) + x * self.u[a] + y * self.v[a])
    }
}

impl LightShape {
    pub fn centre(&self) -> Vec3 {
        match *self {
            LightShape::Point(p) => p,
            LightShape::Sphere { center, .. } => center,
            LightShape::Rect { a, ab, ad } => a + (ab + ad) * 0.5,
        }
    }

    /// A ball holding every sample point of the light: (centre, radius).
    pub fn bounding_ball(&self) -> (Vec3, f32) {
        match *self {
            LightShape::Point(p) => (p, 0.0),
            LightShape::Sphere { center, radius } => (center, radius),
            LightShape::Rect { a, ab, ad } => (
                a + (ab + ad) * 0.5,
                0.5 * (ab + ad).length().max((ab - ad).length()),
            ),
        }
    }

    /// The light as sampled from `from`: a point and two spanning vectors. A sphere light
    /// is sampled on the disc through its centre facing the shaded point (thesis 3.1.1).
    #[inline]
    pub fn sampler(&self, from: Vec3) -> LightSampler {
        match *self {
            LightShape::Point(p) => LightSampler {
                origin: p,
                u: Vec3::ZERO,
                v: Vec3::ZERO,
                disc: false,
            },
            LightShape::Sphere { center, radius } => {
                let to = center - from;
                let len = to.length();
                let axis = if len > 0.0 { to / len } else { Vec3::Z };
                let (lx, ly) = orthonormal_basis(axis);
                LightSampler {
                    origin: center,
                    u: lx * radius,
                    v: ly * radius,
                    disc: true,
                }
            }
            LightShape::Rect { a, ab, ad } => LightSampler {
                origin: a,
                u: ab,
                v: ad,
                disc: false,
            },
        }
    }

    /// A point on the light for unit-square sample `u`, as seen from `from`.
    pub fn sample_point(&self, from: Vec3, u: [f32; 2]) -> Vec3 {
        self.sampler(from).point(u)
    }

    /// Distance along `ray` to the visible shape, if hit before `tmax`.
    #[inline]
    pub fn intersect(&self, ray: &Ray, tmax: f32) -> Option<f32> {
        self.intersect_within(ray, tmax, self.bounding_ball())
    }

    /// [`LightShape::intersect`] given the shape's [`LightShape::bounding_ball`].
    #[inline(always)]
    fn intersect_within(&self, ray: &Ray, tmax: f32, (c, r): (Vec3, f32)) -> Option<f32> {
        match *self {
            LightShape::Point(_) => None,
            LightShape::Sphere { center, radius } => {
                if misses_ball(ray, center, radius) {
                    return None;
                }
                SphereGeom { center, radius }.intersect(ray.o, ray.d, 0.0, tmax)
            }
            LightShape::Rect { a, ab, ad } => {
                // Most rays pass far from the light: a miss of its bounding ball is a miss
                // of both triangles, without their set-up.
                if misses_ball(ray, c, r) {
                    return None;
                }
                let rp = RayPrecomp::new(*ray);
                let c = a + ab + ad;
                let t1 = TriVerts([a, a + ab, c])
                    .intersect(&rp, 0.0, tmax)
                    .map(|h| h.t);
                let tmax2 = t1.unwrap_or(tmax);
                let t2 = TriVerts([a, c, a + ad])
                    .intersect(&rp, 0.0, tmax2)
                    .map(|h| h.t);
                t2.or(t1)
            }
        }
    }
}

/// True when the ray's line passes the ball (`c`, `r`) by more than a thousandth of its
/// radius, tested in f32 without a division: |f × d|² > |d|²·(1.005·r² + 1e-9·|f|²), f
/// from the centre to the origin. The rounding of f and of the cross product moves the
/// computed distance of the line from the centre by at most 3e-7·|f|, so the condition
/// implies a true distance above 1.001·r + 1e-6·|f| − 3e-7·|f| > r: what this rejects the
/// exact sphere test misses too. Nearer rays, and anything not finite, go on to that test.
#[inline(always)]
fn misses_ball(ray: &Ray, c: Vec3, r: f32) -> bool {
    let f = ray.o - c;
    let d = ray.d;
    f.cross(d).length_squared() > d.length_squared() * (1.005 * r * r + 1e-9 * f.length_squared())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What the f32 pre-test rejects, the exact sphere test misses: rays that pass the ball
    /// within a millionth of its radius either side, at distances up to 10⁵ radii and
    /// coordinates from 10⁻³ to 10⁴; and it does reject most rays that miss by a tenth.
    #[test]
    fn the_ball_pre_test_rejects_only_misses() {
        let mut u = crate::sampling::test_uniforms(3);
        let (mut rejected_far, mut far) = (0, 0);
        for k in 0..200_000 {
            let scale = 10f32.powf(u() * 7.0 - 3.0);
            let r = scale * (0.01 + u());
            let c = (Vec3::new(u(), u(), u()) * 2.0 - 1.0) * scale * 10.0;
            let dir = Vec3::new(u() - 0.5, u() - 0.5, u() - 0.5).normalize();
            let side = dir.any_orthonormal_vector();
            let pass = if k % 2 == 0 {
                1.0 + (u() - 0.5) * 2e-6
            } else {
                1.1 + u()
            };
            let dist = r * 10f32.powf(u() * 5.0);
            let o = c + side * (r * pass) - dir * dist;
            let ray = Ray::new(o, dir * (0.1 + u() * 10.0), 0.0);
            let exact = SphereGeom {
                center: c,
                radius: r,
            }
            .intersect(o, ray.d, 0.0, f32::INFINITY);
            if misses_ball(&ray, c, r) {
                assert!(exact.is_none(), "rejected a hit: {ray:?} {c} {r}");
            }
            if k % 2 == 1 {
                far += 1;
                rejected_far += misses_ball(&ray, c, r) as u32;
            }
        }
        assert!(
            rejected_far * 10 > far * 9,
            "{rejected_far} of {far} rejected"
        );
    }

    #[test]
    fn sphere_light_samples_lie_on_the_facing_disc() {
        let s = LightShape::Sphere {
            center: Vec3::new(0.0, 10.0, 0.0),
            radius: 2.0,
        };
        let from = Vec3::new(3.0, 0.0, 1.0);
        let axis = (Vec3::new(0.0, 10.0, 0.0) - from).normalize();
        for i in 0..50 {
            let u = [(i as f32 * 0.618) % 1.0, (i as f32 * 0.37) % 1.0];
            let p = s.sample_point(from, u);
            let off = p - Vec3::new(0.0, 10.0, 0.0);
            assert!(off.dot(axis).abs() < 1e-5);
            assert!(off.length() <= 2.0 + 1e-5);
        }
    }

    #[test]
    fn the_bounding_ball_rejects_no_ray_the_triangles_hit() {
        let (a, ab, ad) = (
            Vec3::new(-1.0, 5.0, -1.0),
            Vec3::new(2.0, 0.0, 0.3),
            Vec3::new(0.1, 0.2, 2.0),
        );
        let r = LightShape::Rect { a, ab, ad };
        let c = a + ab + ad;
        let both = |ray: &Ray, tmax: f32| {
            let rp = RayPrecomp::new(*ray);
            let t1 = TriVerts([a, a + ab, c])
                .intersect(&rp, 0.0, tmax)
                .map(|h| h.t);
            let t2 = TriVerts([a, c, a + ad])
                .intersect(&rp, 0.0, t1.unwrap_or(tmax))
                .map(|h| h.t);
            t2.or(t1)
        };
        let mut next = crate::sampling::test_uniforms(3);
        let (mut hits, mut rejected) = (0, 0);
        for i in 0..20_000 {
            let o = Vec3::new(next() * 8.0 - 4.0, next() * 3.0, next() * 8.0 - 4.0);
            // Aimed at the corners and edges (just inside and outside), and anywhere.
            let corner = [a, a + ab, a + ad, c][i % 4];
            let target = match i % 3 {
                0 => corner + (Vec3::new(next(), next(), next()) - 0.5) * 0.01,
                1 => a + ab * (next() * 1.2 - 0.1) + ad * (next() * 1.2 - 0.1),
                _ => Vec3::new(next() * 40.0 - 20.0, next() * 20.0, next() * 40.0 - 20.0),
            };
            let ray = Ray::new(o, target - o, 0.0);
            let want = both(&ray, f32::INFINITY);
            assert_eq!(r.intersect(&ray, f32::INFINITY), want, "{ray:?}");
            hits += want.is_some() as u32;
            rejected += want.is_none() as u32;
        }
        assert!(
            hits > 3000 && rejected > 3000,
            "{hits} hits, {rejected} misses"
        );
    }

    #[test]
    fn rectangle_light_is_hit_on_both_halves() {
        let r = LightShape::Rect {
            a: Vec3::new(-1.0, 5.0, -1.0),
            ab: Vec3::new(2.0, 0.0, 0.0),
            ad: Vec3::new(0.0, 0.0, 2.0),
        };
        for (x, z) in [(-0.5, -0.9), (0.9, 0.5), (0.0, 0.0)] {
            let ray = Ray::new(Vec3::new(x, 0.0, z), Vec3::Y, 0.0);
            let t = r.intersect(&ray, f32::INFINITY).unwrap();
            assert!((t - 5.0).abs() < 1e-5);
        }
        let ray = Ray::new(Vec3::new(1.5, 0.0, 0.0), Vec3::Y, 0.0);
        assert!(r.intersect(&ray, f32::INFINITY).is_none());
        assert_eq!(r.centre(), Vec3::new(0.0, 5.0, 0.0));
    }
}
