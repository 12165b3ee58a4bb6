//! The region every shadow ray from one shading point to one light can pass through, and
//! the conservative test of a box against it that lets a point's shadow rays to a light be
//! tested against a short list of primitives instead of a tree (thesis 3.4's occluder
//! lists, built here from a box test so any structure can gather them).

use super::bvh::Region;
use crate::geometry::{Aabb, SphereGeom, TriVerts};
use glam::Vec3;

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
}

/// Relative slack of the cone tests: far more than the rounding of a sample point on the
/// light, of the shadow ray's direction and of these tests themselves.
const SLACK: f32 = 1e-4;

impl LightCone {
    /// None when the apex is at or inside the ball (every direction may be taken) or a
    /// value is not finite.
    pub fn new(apex: Vec3, centre: Vec3, radius: f32) -> Option<LightCone> {
        let to = centre - apex;
        let dist = to.length();
        let radius = radius * (1.0 + SLACK);
        if !(dist > radius * 1.01) || !dist.is_finite() || !apex.is_finite() {
            return None;
        }
        let sin = radius / dist;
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
        Some(LightCone {
            apex,
            axis: to / dist,
            sin,
            cos2: (1.0 - sin * sin).max(0.0),
            reach: dist + radius,
            hull,
            heading,
        })
    }

    /// The cone test of a ball (centre `c`, radius `r`).
    #[inline]
    fn may_reach_ball(&self, c: Vec3, r: f32) -> bool {
        let v = c - self.apex;
        // Slack for rounding, from the L1 norm (≥ the length, and needs no root).
        let r = r + SLACK * (v.abs().element_sum() + r) + 1e-30;
        let t = v.dot(self.axis);
        if t > self.reach + r {
            return false;
        }
        let len2 = v.length_squared();
        if len2 <= r * r {
            return true;
        }
        // perp·cos − t·sin, with perp the centre's distance from the axis, is its distance
        // from the cone's surface line (a lower bound of its distance from the cone behind
        // the apex too). It exceeds r when r + t·sin < 0, or else when
        // perp²·cos² > (r + t·sin)², compared without roots.
        let rhs = r + t * self.sin;
        let perp2 = (len2 - t * t).max(0.0);
        !(rhs < 0.0 || perp2 * self.cos2 > rhs * rhs)
    }
}

impl Region for LightCone {
    /// False only when no segment from the apex to the ball can meet the box: it lies
    /// outside the hull, or wholly behind the apex on an axis every segment leaves it
    /// along (compared exactly: a ray that starts above a floor and rises never reaches
    /// it, however close it starts), or its bounding sphere misses the cone.
    #[inline]
    fn may_reach(&self, b: &Aabb) -> bool {
        if b.max.cmplt(self.hull.min).any() || b.min.cmpgt(self.hull.max).any() {
            return false;
        }
        for a in 0..3 {
            // A margin of a few ulps of the apex keeps this at least as strict as the
            // tree's padded slab test, so it never drops a box the tree would enter.
            let m = self.apex[a].abs() * 2e-6 + f32::MIN_POSITIVE;
            match self.heading[a] {
                1 if b.max[a] < self.apex[a] - m => return false,
                -1 if b.min[a] > self.apex[a] + m => return false,
                _ => {}
            }
        }
        let c = (b.min + b.max) * 0.5;
        let r = (b.max - b.min).length() * 0.5;
        self.may_reach_ball(c, r)
    }

    /// `may_reach` for a triangle, which is also left out when it lies in the plane
    /// through the apex across an axis every segment leaves the apex along (a floor tile
    /// beside the one shaded): each such ray meets that plane at t = 0 alone, and the
    /// triangle test reports no hit at t ≤ 0 (its conservative positivity check).
    #[inline]
    fn may_reach_triangle(&self, t: &TriVerts) -> bool {
        for a in 0..3 {
            if self.heading[a] != 0 && t.0.iter().all(|v| v[a] == self.apex[a]) {
                return false;
            }
        }
        self.may_reach(&t.bounds())
    }

    /// `may_reach` for a sphere, which is also left out when the apex lies outside it and
    /// every segment heads away from its centre (the sphere a shaded point lies on, for a
    /// light above its horizon): then both roots of every such ray are at t ≤ 0, and the
    /// sphere test reports no hit below its error bound. Both conditions are checked in
    /// f64 with margins far above their rounding.
    #[inline]
    fn may_reach_sphere(&self, s: &SphereGeom) -> bool {
        let f = self.apex.as_dvec3() - s.center.as_dvec3();
        let r = f64::from(s.radius);
        let len2 = f.length_squared();
        if len2 > r * r * (1.0 + 1e-9) {
            let towards = f.dot(self.axis.as_dvec3()) / len2.sqrt();
            if towards > f64::from(self.sin) + 1e-3 {
                return false;
            }
        }
        self.may_reach(&s.bounds())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_tile_in_the_plane_of_the_apex_is_left_out_but_not_its_box() {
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
        // A box could hold more than the tile (a sphere touching the floor): entered.
        assert!(cone.may_reach(&tile.bounds()));
        // A tile tilted out of the plane is kept.
        let mut tilted = tile;
        tilted.0[2].y = 0.5;
        assert!(cone.may_reach_triangle(&tilted));
    }
}
