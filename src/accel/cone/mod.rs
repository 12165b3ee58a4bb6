//! The region every shadow ray from one shading point to one light can pass through, and
//! the conservative test of a box against it that lets a point's shadow rays to a light be
//! tested against a short list of primitives instead of a tree (thesis 3.4's occluder
//! lists, built here from a box test so any structure can gather them).

#[cfg(target_arch = "x86_64")]
mod avx2;

use super::bvh::{Avx2, Region, LANES};
use crate::geometry::{Aabb, SphereGeom, TriVerts};
use glam::{BVec4A, Vec3, Vec4};

/// The segments from `apex` to the points of a ball: the ball's tangent cone from the apex,
/// truncated beyond the ball, within the box of the apex and the ball.
#[derive(Clone, Copy, Debug)]
pub struct LightCone {
    apex: Vec3,
    axis: Vec3,
    sin: f32,
    cos2: f32,
    reach: f32,
    /// The box of the apex and the ball, grown by the slack.
    hull: Aabb,
    /// Per axis: +1 when every segment runs toward +axis (the ball lies wholly on the
    /// positive side of the apex), -1 toward -axis, 0 when it straddles.
    heading: [i8; 3],
    /// Per axis, the bounds a box must reach to lie not wholly behind the apex: the apex
    /// less a margin where every segment runs toward +axis (else -∞), and the apex plus
    /// the margin where every one runs toward -axis (else +∞). The margin of a few ulps
    /// of the apex keeps this at least as strict as the tree's padded slab test, so it
    /// never drops a box the tree would enter.
    behind_below: [f32; 3],
    behind_above: [f32; 3],
    /// Present when this CPU has AVX2: the box tests then take eight lanes at once.
    simd: Option<Avx2>,
}

/// Relative slack of the cone tests: far more than the rounding of a sample point on the
/// light, of the shadow ray's direction and of these tests themselves.
const SLACK: f32 = 1e-4;

impl LightCone {
    /// None when the apex is at or inside the ball (every direction may be taken) or a
    /// value is not finite.
    pub fn new(apex: Vec3, centre: Vec3, radius: f32) -> Option<LightCone> {
        let cone = LightCone::tangent_cone(apex, centre, radius)?;
        let (radius, dist) = (radius * (1.0 + SLACK), (centre - apex).length());
        let grow = radius + SLACK * (apex.abs().max(centre.abs()).element_sum() + dist);
        let hull = Aabb::new(
            apex.min(centre - Vec3::splat(grow)),
            apex.max(centre + Vec3::splat(grow)),
        );
        let heading = [0, 1, 2].map(|a| {
            if centre[a] - grow > apex[a] {
                1
            } else if centre[a] + grow < apex[a] {
                -1
            } else {
                0
            }
        });
        let margin = |a: usize| apex[a].abs() * 2e-6 + f32::MIN_POSITIVE;
        let behind_below = [0, 1, 2].map(|a| match heading[a] {
            1 => apex[a] - margin(a),
            _ => f32::NEG_INFINITY,
        });
        let behind_above = [0, 1, 2].map(|a| match heading[a] {
            -1 => apex[a] + margin(a),
            _ => f32::INFINITY,
        });
        Some(LightCone {
            hull,
            heading,
            behind_below,
            behind_above,
            ..cone
        })
    }

    /// The tangent cone alone, without what the box tests add to it.
    fn tangent_cone(apex: Vec3, centre: Vec3, radius: f32) -> Option<LightCone> {
        let to = centre - apex;
        let dist = to.length();
        let radius = radius * (1.0 + SLACK);
        if !(dist > radius * 1.01) || !dist.is_finite() || !apex.is_finite() {
            return None;
        }
        let sin = radius / dist;
        Some(LightCone {
            apex,
            axis: to / dist,
            sin,
            cos2: (1.0 - sin * sin).max(0.0),
            reach: dist + radius,
            hull: Aabb::new(Vec3::NEG_INFINITY, Vec3::INFINITY),
            heading: [0; 3],
            behind_below: [f32::NEG_INFINITY; 3],
            behind_above: [f32::INFINITY; 3],
            simd: Avx2::detect(),
        })
    }

    /// Bit l set unless no segment from the apex to the ball can meet what the box
    /// `[lo[axis][l], hi[axis][l]]` holds (four boxes in SIMD lanes): it lies outside the
    /// hull, or wholly behind the apex on an axis every segment leaves it along (compared
    /// exactly: a ray that starts above a floor and rises never reaches it, however close
    /// it starts), or flat in the plane through the apex across such an axis, or its
    /// bounding sphere misses the cone. A flat box holds only triangles in that plane (a
    /// sphere's box is never flat), a floor's tiles beside the one shaded, whose hit
    /// points have no rounding error, so their shadow rays start on the plane: each ray
    /// meets the plane at t = 0 alone, and the triangle test reports no hit at t ≤ 0 (its
    /// conservative positivity check).
    #[inline(always)]
    fn reach4(&self, lo: [Vec4; 3], hi: [Vec4; 3]) -> u32 {
        let mut ok = BVec4A::splat(true);
        for a in 0..3 {
            ok &= hi[a].cmpge(Vec4::splat(self.hull.min[a]))
                & lo[a].cmple(Vec4::splat(self.hull.max[a]))
                & hi[a].cmpge(Vec4::splat(self.behind_below[a]))
                & lo[a].cmple(Vec4::splat(self.behind_above[a]));
            if self.heading[a] != 0 {
                let apex = Vec4::splat(self.apex[a]);
                ok &= !(lo[a].cmpeq(apex) & hi[a].cmpeq(apex));
            }
        }
        let e = [0, 1, 2].map(|a| hi[a] - lo[a]);
        let r = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt() * 0.5;
        // The bounding sphere's centre, from the apex.
        let v = [0, 1, 2].map(|a| (lo[a] + hi[a]) * 0.5 - Vec4::splat(self.apex[a]));
        ok.bitmask() & self.meets_balls4(v, r)
    }

    /// Bit l set unless ball l (centre `apex + v[..][l]`, radius `r[l]`) lies wholly off
    /// the cone or beyond the light.
    #[inline(always)]
    fn meets_balls4(&self, v: [Vec4; 3], r: Vec4) -> u32 {
        // Slack for rounding, from the L1 norm (≥ the length, and needs no root).
        let r = r + (v[0].abs() + v[1].abs() + v[2].abs() + r) * SLACK + Vec4::splat(1e-30);
        let t = v[0] * self.axis.x + v[1] * self.axis.y + v[2] * self.axis.z;
        let len2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        // perp·cos − t·sin, with perp the centre's distance from the axis, is its distance
        // from the cone's surface line (a lower bound of its distance from the cone behind
        // the apex too). It exceeds r when r + t·sin < 0, or else when
        // perp²·cos² > (r + t·sin)², compared without roots.
        let rhs = r + t * self.sin;
        let perp2 = (len2 - t * t).max(Vec4::ZERO);
        let off_cone = rhs.cmplt(Vec4::ZERO) | (perp2 * self.cos2).cmpgt(rhs * rhs);
        let holds_apex = len2.cmple(r * r);
        let near = t.cmple(r + self.reach);
        (near & (holds_apex | !off_cone)).bitmask()
    }

    /// False when sphere `s` itself, not only its box, lies wholly off the cone or beyond
    /// the light: the box's bounding sphere is √3 times the sphere, so the box test alone
    /// lists spheres whose shadow is far from the point (the same test, with the same
    /// slack, on the sphere's own centre and radius).
    #[inline]
    pub fn may_meet_sphere(&self, s: &SphereGeom) -> bool {
        let v = [0, 1, 2].map(|a| Vec4::splat(s.center[a] - self.apex[a]));
        self.meets_balls4(v, Vec4::splat(s.radius)) & 1 != 0
    }

    /// `reach4` on the boxes of triangles in lanes (`v[vertex][axis]`).
    #[inline(always)]
    fn reach_triangles4(&self, v: [[Vec4; 3]; 3]) -> u32 {
        let lo = [0, 1, 2].map(|a| v[0][a].min(v[1][a]).min(v[2][a]));
        let hi = [0, 1, 2].map(|a| v[0][a].max(v[1][a]).max(v[2][a]));
        self.reach4(lo, hi)
    }

    /// `reach4` on eight boxes, four at a time.
    fn reach_boxes_in_fours(&self, lo: &[[f32; LANES]; 3], hi: &[[f32; LANES]; 3]) -> u32 {
        let mut mask = 0;
        for h in 0..LANES / 4 {
            let m = self.reach4(lo.map(|x| half(&x, h)), hi.map(|x| half(&x, h)));
            mask |= m << (4 * h);
        }
        mask
    }
}

/// Lanes `4h..4h + 4` of eight.
#[inline(always)]
fn half(x: &[f32; LANES], h: usize) -> Vec4 {
    Vec4::from_slice(&x[4 * h..4 * h + 4])
}

impl Region for LightCone {
    #[inline]
    fn may_reach(&self, b: &Aabb) -> bool {
        let [lo, hi] = [b.min, b.max].map(|p| p.to_array().map(Vec4::splat));
        self.reach4(lo, hi) & 1 != 0
    }

    #[inline]
    fn may_reach_boxes(&self, lo: &[[f32; LANES]; 3], hi: &[[f32; LANES]; 3]) -> u32 {
        #[cfg(target_arch = "x86_64")]
        if let Some(t) = self.simd {
            return avx2::reach8(t, self, lo, hi);
        }
        self.reach_boxes_in_fours(lo, hi)
    }

    #[inline]
    fn may_reach_triangle(&self, t: &TriVerts) -> bool {
        self.reach_triangles4(t.0.map(|p| p.to_array().map(Vec4::splat))) & 1 != 0
    }

    #[inline]
    fn may_reach_triangles(&self, v: &[[[f32; LANES]; 3]; 3]) -> u32 {
        #[cfg(target_arch = "x86_64")]
        if let Some(t) = self.simd {
            return avx2::reach_triangles8(t, self, v);
        }
        let mut mask = 0;
        for h in 0..LANES / 4 {
            let m = self.reach_triangles4(v.map(|p| p.map(|x| half(&x, h))));
            mask |= m << (4 * h);
        }
        mask
    }

    /// Also false when the apex lies outside the sphere and every segment heads away from
    /// its centre (the sphere a shaded point lies on, for a light above its horizon): then
    /// both roots of every such ray are at t ≤ 0, and the sphere test reports no hit below
    /// its error bound. Both conditions are checked in f64 with margins far above their
    /// rounding.
    #[inline]
    fn may_reach_sphere(&self, s: &SphereGeom) -> bool {
        self.may_face_sphere(s) && self.may_reach(&s.bounds()) && self.may_meet_sphere(s)
    }
}

impl LightCone {
    /// False when the apex lies outside sphere `s` and every ray of the cone heads away
    /// from its centre (the first half of `may_reach_sphere`; its box test is the other).
    #[inline]
    pub fn may_face_sphere(&self, s: &SphereGeom) -> bool {
        let f = self.apex.as_dvec3() - s.center.as_dvec3();
        let r = f64::from(s.radius);
        let len2 = f.length_squared();
        if len2 > r * r * (1.0 + 1e-9) {
            let towards = f.dot(self.axis.as_dvec3()) / len2.sqrt();
            if towards > f64::from(self.sin) + 1e-3 {
                return false;
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The eight-lane AVX2 box and triangle tests answer as the four-lane ones, lane by
    /// lane, on random cones and boxes at every scale, flat boxes on the apex's planes,
    /// empty lanes and NaN among them.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_eight_lane_tests_answer_as_the_four_lane_ones() {
        let Some(t) = Avx2::detect() else {
            return;
        };
        let h = std::cell::Cell::new(3u64);
        let next = || {
            h.set(crate::sampling::mix64(h.get()));
            (h.get() >> 40) as f32 / (1u64 << 24) as f32
        };
        let (mut passed, mut lanes) = (0, 0);
        for _ in 0..20_000 {
            let scale = 10f32.powf(next() * 6.0 - 3.0);
            let v3 = || Vec3::new(next(), next(), next()) * 2.0 - 1.0;
            let apex = v3() * scale;
            let centre = apex + v3() * scale * 3.0;
            let Some(c) = LightCone::new(apex, centre, scale * next() * 0.5) else {
                continue;
            };
            let mut lo = [[0.0; LANES]; 3];
            let mut hi = [[0.0; LANES]; 3];
            let mut tri = [[[0.0; LANES]; 3]; 3];
            for l in 0..LANES {
                // Along the cone's axis, some within it and some beside it.
                let p = apex + (centre - apex) * next() + v3() * scale * next();
                let e = Vec3::new(next(), next(), next()) * scale * next();
                for a in 0..3 {
                    lo[a][l] = p[a];
                    hi[a][l] = p[a] + e[a];
                    for (k, vk) in tri.iter_mut().enumerate() {
                        vk[a][l] = p[a] + e[a] * [0.0, 1.0, next()][k];
                    }
                }
                match l {
                    // Flat on the apex's plane across the first axis.
                    0 => (lo[0][l], hi[0][l]) = (apex.x, apex.x),
                    // Empty, and NaN.
                    1 => (lo[1][l], hi[1][l]) = (f32::INFINITY, f32::NEG_INFINITY),
                    2 => lo[2][l] = f32::NAN,
                    _ => {}
                }
            }
            let want = c.reach_boxes_in_fours(&lo, &hi);
            assert_eq!(avx2::reach8(t, &c, &lo, &hi), want);
            let mut want_tri = 0;
            for half4 in 0..LANES / 4 {
                let m = c.reach_triangles4(tri.map(|p| p.map(|x| half(&x, half4))));
                want_tri |= m << (4 * half4);
            }
            assert_eq!(avx2::reach_triangles8(t, &c, &tri), want_tri);
            passed += want.count_ones();
            lanes += LANES as u32;
        }
        // Both answers occur often enough for the comparison to mean something.
        assert!(
            passed > lanes / 10 && passed < lanes * 9 / 10,
            "{passed} of {lanes}"
        );
    }

    #[test]
    fn the_apex_inside_the_ball_has_no_cone() {
        assert!(LightCone::new(Vec3::ZERO, Vec3::X, 2.0).is_none());
        assert!(LightCone::new(Vec3::ZERO, Vec3::new(0.0, 10.0, 0.0), 2.0).is_some());
        assert!(LightCone::new(Vec3::splat(f32::NAN), Vec3::X, 0.1).is_none());
    }

    #[test]
    fn a_floor_just_below_a_rising_cone_is_left_out() {
        let apex = Vec3::new(3.0, 1e-5, -2.0);
        let cone = LightCone::new(apex, Vec3::new(-40.0, 100.0, 30.0), 8.0).unwrap();
        let floor = Aabb::new(Vec3::new(-50.0, 0.0, -50.0), Vec3::new(50.0, 0.0, 50.0));
        assert!(!cone.may_reach(&floor));
        // The same floor a hair above the apex, and a box the segments pass through.
        let above = Aabb::new(floor.min, Vec3::new(50.0, 2e-5, 50.0));
        assert!(cone.may_reach(&above));
        let mid = Aabb::new(Vec3::new(-20.0, 49.0, 13.0), Vec3::new(-17.0, 51.0, 15.0));
        assert!(cone.may_reach(&mid));
        // Off to the side of the cone, beyond the light, behind the apex.
        let side = Aabb::new(Vec3::new(30.0, 49.0, 13.0), Vec3::new(31.0, 51.0, 15.0));
        let beyond = Aabb::new(Vec3::new(-90.0, 200.0, 70.0), Vec3::new(-89.0, 201.0, 71.0));
        let behind = Aabb::new(Vec3::new(40.0, -60.0, -40.0), Vec3::new(41.0, -59.0, -39.0));
        for b in [side, beyond, behind] {
            assert!(!cone.may_reach(&b), "{b:?}");
        }
    }

    #[test]
    fn the_sphere_a_point_lies_on_is_left_out_for_a_light_above_its_horizon() {
        let s = SphereGeom {
            center: Vec3::new(0.0, 8.0, 0.0),
            radius: 8.0,
        };
        let up = Vec3::new(0.0, 16.000002, 0.0);
        let light = Vec3::new(10.0, 100.0, 0.0);
        assert!(!LightCone::new(up, light, 8.0).unwrap().may_reach_sphere(&s));
        // The same point seen from a light near its horizon, and a point inside the sphere.
        let side = Vec3::new(100.0, 17.0, 0.0);
        assert!(LightCone::new(up, side, 8.0).unwrap().may_reach_sphere(&s));
        let inside = Vec3::new(0.0, 15.9, 0.0);
        assert!(LightCone::new(inside, light, 8.0)
            .unwrap()
            .may_reach_sphere(&s));
    }

    #[test]
    fn a_sphere_beside_the_cone_is_left_out_though_its_box_is_not() {
        // The cone from the origin to a ball of radius 1 at height 100 is about 0.5 wide
        // at height 50: a sphere of radius 1 there meets it when its centre is within
        // about 1.5 of the axis, its box's bounding sphere (radius √3) within about 2.2.
        let cone = LightCone::new(Vec3::ZERO, Vec3::new(0.0, 100.0, 0.0), 1.0).unwrap();
        let at = |x: f32| SphereGeom {
            center: Vec3::new(x, 50.0, 0.0),
            radius: 1.0,
        };
        assert!(cone.may_reach(&at(2.0).bounds()));
        assert!(!cone.may_reach_sphere(&at(2.0)));
        assert!(!cone.may_meet_sphere(&at(1.51)));
        for x in [0.0, 1.0, 1.49] {
            assert!(cone.may_reach_sphere(&at(x)), "{x}");
        }
        // Beyond the light (the ball test), and behind the apex (the box tests).
        let far = SphereGeom {
            center: Vec3::new(0.0, 102.5, 0.0),
            radius: 1.0,
        };
        let behind = SphereGeom {
            center: Vec3::new(0.0, -1.5, 0.0),
            radius: 1.0,
        };
        assert!(!cone.may_meet_sphere(&far) && !cone.may_reach_sphere(&behind));
    }

    #[test]
    fn a_tile_in_the_plane_of_the_apex_is_left_out_and_so_is_a_flat_box_but_not_a_thick_one() {
        // The shaded point on a floor at y = 0 exactly (its error bound is 0, so its shadow
        // rays start on the plane): the neighbouring tile cannot block a rising ray.
        let apex = Vec3::new(1.0, 0.0, 1.0);
        let cone = LightCone::new(apex, Vec3::new(5.0, 50.0, 0.0), 4.0).unwrap();
        let tile = TriVerts([
            Vec3::new(-2.0, 0.0, -2.0),
            Vec3::new(2.0, 0.0, -2.0),
            Vec3::new(2.0, 0.0, 2.0),
        ]);
        assert!(!cone.may_reach_triangle(&tile));
        // A flat box holds only such tiles; a thick one may hold a sphere resting on them.
        assert!(!cone.may_reach(&tile.bounds()));
        let thick = Aabb::new(tile.bounds().min, tile.bounds().max + Vec3::Y * 1e-6);
        assert!(cone.may_reach(&thick));
        // A tile tilted out of the plane is kept.
        let mut tilted = tile;
        tilted.0[2].y = 0.5;
        assert!(cone.may_reach_triangle(&tilted));
    }
}
