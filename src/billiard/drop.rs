//! What a ball does once its centre enters a pocket's circle: it tips over the rim, falls
//! into the pocket's cup and comes to rest on the cup's floor or on a ball already there.
//! The shot's physics stays on the cloth; drops are worked out after it, in the table's
//! frame (metres, z up, the cloth at z = 0), for the moments that show them.
//!
//! Over the rim the ball rolls without slipping about the rim, taken as an edge across its
//! inward direction: with θ the centre's angle from the vertical over the edge and the
//! ball's moment of inertia about its contact 7/5 m R², θ'' = 5g/(7R) sin θ, so
//! θ'² = θ'₀² + 10g/(7R) (1 − cos θ). The rim holds the ball while its normal force,
//! m (g cos θ − R θ'²), is positive: it lets go at cos θ = (7R θ'₀²/g + 10)/17, at once when
//! the ball comes in at √(gR) or faster. Then the ball flies, kept inside the cup's wall
//! (sliding down it), its speed along the rim carried on, until it touches the cup's floor
//! or a ball at rest in the cup. From a ball it slides on down, kept out of the floor, the
//! wall and the balls, at a steady pace (not a simulated roll), until nothing lower can
//! be reached.

use super::{BallState, Params};
use glam::{DVec2, DVec3};

/// How deep a pocket's cup goes below the cloth, m.
pub const CUP_DEPTH: f64 = 0.12;

/// The roll over the rim is integrated (RK4) in steps of this, s.
const PIVOT_STEP: f64 = 1e-4;

/// The fall is searched for its first contact in steps of this, s (a ball falls at most
/// a few m/s into a cup, so a step moves it about a millimetre).
const CONTACT_STEP: f64 = 2e-4;

/// A ball that crossed the circle without coming in (rounding at a graze) is taken to
/// come in at this speed, m/s, so that it still tips over.
const MIN_INWARD: f64 = 1e-3;

/// Longest roll over the rim and longest fall, s (guards; a drop takes a fraction of it).
const MAX_TIME: f64 = 5.0;

/// After landing on a ball, each step down is this long, m, and takes this long, s.
const SETTLE_STEP: f64 = 5e-4;
const SETTLE_DT: f64 = 2e-3;

/// The most steps down (a cup is 12 cm deep).
const MAX_SETTLE: usize = 2000;

/// One ball's drop into a pocket.
#[derive(Clone, Debug, PartialEq)]
pub struct Drop {
    /// When the centre entered the pocket's circle.
    pub t0: f64,
    /// How long after `t0` the ball leaves the rim, first touches the floor or a ball,
    /// and comes to rest.
    pub depart: f64,
    pub landed: f64,
    pub rest_after: f64,
    /// The pocket: its centre and radius (the cup's wall).
    pocket: DVec2,
    radius: f64,
    r: f64,
    g: f64,
    /// θ'' / sin θ over the rim, 5g/(7R).
    tipping: f64,
    /// The centre at `t0` (over the rim), the unit direction into the pocket, and the
    /// velocity along the rim.
    start: DVec2,
    inward: DVec2,
    along: DVec2,
    /// (θ, θ') over the rim at multiples of [`PIVOT_STEP`], until the ball leaves.
    pivot: Vec<[f64; 2]>,
    /// At departure: θ and θ', and the centre's inward distance and height from the rim
    /// point with their speeds.
    leave_angle: [f64; 2],
    leave: [f64; 4],
    /// The balls already at rest in the cup, and the way down from the first touch, a
    /// point every [`SETTLE_DT`].
    resting: Vec<DVec3>,
    settle: Vec<DVec3>,
    rest: DVec3,
}

/// θ'' / sin θ of a ball rolling over an edge: 5g/(7R).
fn tipping(p: &Params) -> f64 {
    5.0 * p.g / (7.0 * p.r)
}

/// dθ/dt and dθ'/dt over the rim: θ'' = k sin θ.
fn rk4([a, w]: [f64; 2], h: f64, k: f64) -> [f64; 2] {
    let f = |a: f64, w: f64| [w, k * a.sin()];
    let k1 = f(a, w);
    let k2 = f(a + 0.5 * h * k1[0], w + 0.5 * h * k1[1]);
    let k3 = f(a + 0.5 * h * k2[0], w + 0.5 * h * k2[1]);
    let k4 = f(a + h * k3[0], w + h * k3[1]);
    [
        a + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        w + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
    ]
}

/// The first time in (lo, hi] where `pred` holds, given it fails at `lo` and holds at `hi`.
fn first_true(mut lo: f64, mut hi: f64, pred: impl Fn(f64) -> bool) -> f64 {
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if pred(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

impl Drop {
    /// The drop of a ball whose centre enters the circle (`pocket`, `radius`) at `t0` in
    /// state `s` (its velocity then), onto the floor of the cup or the balls resting in
    /// it (their centres).
    pub fn new(
        t0: f64,
        s: &BallState,
        (pocket, radius): (DVec2, f64),
        p: &Params,
        resting: &[DVec3],
    ) -> Drop {
        let (r, g) = (p.r, p.g);
        let inward = (pocket - s.pos).try_normalize().unwrap_or(DVec2::X);
        let v_in = s.vel.dot(inward);
        let along = s.vel - v_in * inward;
        let k = tipping(p);
        let normal = |[a, w]: [f64; 2]| g * a.cos() - r * w * w;
        let mut pivot = vec![[0.0, v_in.max(MIN_INWARD) / r]];
        let mut depart = 0.0;
        let mut leave_angle = pivot[0];
        if normal(pivot[0]) > 0.0 {
            loop {
                let last = pivot[pivot.len() - 1];
                let next = rk4(last, PIVOT_STEP, k);
                let at = (pivot.len() - 1) as f64 * PIVOT_STEP;
                if normal(next) <= 0.0 || at + PIVOT_STEP >= MAX_TIME {
                    let h = first_true(0.0, PIVOT_STEP, |h| normal(rk4(last, h, k)) <= 0.0);
                    depart = at + h;
                    leave_angle = rk4(last, h, k);
                    break;
                }
                pivot.push(next);
            }
        }
        let [a, w] = leave_angle;
        let mut d = Drop {
            t0,
            depart,
            landed: 0.0,
            rest_after: 0.0,
            pocket,
            radius,
            r,
            g,
            tipping: k,
            start: s.pos,
            inward,
            along,
            pivot,
            leave_angle,
            leave: [r * a.sin(), r * a.cos(), r * w * a.cos(), -r * w * a.sin()],
            resting: resting.to_vec(),
            settle: Vec::new(),
            rest: DVec3::ZERO,
        };
        let touches = |tau: f64| {
            let c = d.moving(tau);
            c.z - r <= -CUP_DEPTH || resting.iter().any(|q| c.distance(*q) <= 2.0 * r)
        };
        let mut tau = 0.0;
        let landed = if touches(0.0) {
            0.0
        } else {
            loop {
                let next = tau + CONTACT_STEP;
                if touches(next) || next >= MAX_TIME {
                    break first_true(tau, next, touches);
                }
                tau = next;
            }
        };
        // (Out of what it touched: it may start inside a cup filled to the rim.)
        let mut c = d.held(d.moving(landed));
        let mut settle = vec![c];
        if c.z - r > 1e-9 - CUP_DEPTH {
            // On a ball: down, with a nudge on inwards that tips a ball off another's top.
            let nudge = inward.extend(0.0) * (0.02 * SETTLE_STEP);
            for _ in 0..MAX_SETTLE {
                let next = d.held(c - DVec3::Z * SETTLE_STEP + nudge);
                if c.z - next.z < 1e-3 * SETTLE_STEP || d.overlap(next) > 1e-12 {
                    break;
                }
                settle.push(next);
                c = next;
            }
        }
        d.landed = landed;
        d.rest_after = landed + (settle.len() - 1) as f64 * SETTLE_DT;
        d.rest = c;
        d.settle = settle;
        d
    }

    /// `p` pushed out of the cup's floor and wall and of the balls at rest, in rounds.
    fn held(&self, mut p: DVec3) -> DVec3 {
        let r = self.r;
        for _ in 0..16 {
            p.z = p.z.max(r - CUP_DEPTH);
            p = self.inside(p.truncate(), p.z).extend(p.z);
            for q in &self.resting {
                let off = p - *q;
                let l = off.length();
                if l < 2.0 * r {
                    p = *q + off.try_normalize().unwrap_or(DVec3::Z) * (2.0 * r);
                }
            }
        }
        p
    }

    /// How far a ball at `p` is into the floor, the wall or a ball at rest, m.
    fn overlap(&self, p: DVec3) -> f64 {
        let r = self.r;
        let floor = (r - CUP_DEPTH) - p.z;
        let wall = self
            .reach(p.z)
            .map_or(0.0, |reach| p.truncate().distance(self.pocket) - reach);
        let balls = self
            .resting
            .iter()
            .map(|q| 2.0 * r - p.distance(*q))
            .fold(0.0, f64::max);
        floor.max(wall).max(balls)
    }

    /// The centre `tau` after `t0`.
    pub fn centre(&self, tau: f64) -> DVec3 {
        if tau >= self.rest_after {
            self.rest
        } else if tau >= self.landed {
            // Between the points of the way down, pushed out again (a chord cuts into
            // the ball it passes over).
            let s = (tau - self.landed) / SETTLE_DT;
            let k = (s as usize).min(self.settle.len() - 2);
            let p = self.settle[k].lerp(self.settle[k + 1], s - k as f64);
            self.held(p)
        } else {
            self.moving(tau.max(0.0))
        }
    }

    /// The pocket it drops into: its centre and radius.
    pub fn pocket(&self) -> (DVec2, f64) {
        (self.pocket, self.radius)
    }

    /// Where the ball rests.
    pub fn rest(&self) -> DVec3 {
        self.rest
    }

    /// The axis the ball turns about as it goes over the rim (rolling towards the
    /// pocket), and the angle it has turned `tau` after `t0`.
    pub fn axis(&self) -> DVec3 {
        DVec3::new(-self.inward.y, self.inward.x, 0.0)
    }

    /// (It turns no more once it has touched down.)
    pub fn turned(&self, tau: f64) -> f64 {
        let tau = tau.clamp(0.0, self.landed);
        if tau <= self.depart {
            self.over_rim(tau)[0]
        } else {
            self.leave_angle[0] + self.leave_angle[1] * (tau - self.depart)
        }
    }

    /// (θ, θ') `tau` ≤ `depart` after `t0`.
    fn over_rim(&self, tau: f64) -> [f64; 2] {
        let i = ((tau / PIVOT_STEP) as usize).min(self.pivot.len() - 1);
        rk4(self.pivot[i], tau - i as f64 * PIVOT_STEP, self.tipping)
    }

    /// The centre on the path, before any contact stops it.
    fn moving(&self, tau: f64) -> DVec3 {
        let (x, z) = if tau <= self.depart {
            let [a, _] = self.over_rim(tau);
            (self.r * a.sin(), self.r * a.cos())
        } else {
            let s = tau - self.depart;
            let [x, z, vx, vz] = self.leave;
            (x + vx * s, z + vz * s - 0.5 * self.g * s * s)
        };
        let c = self.start + self.inward * x + self.along * tau;
        self.inside(c, z).extend(z)
    }

    /// How far from the pocket's centre a ball's centre at height `z` may be, clear of
    /// the cup's wall and the rim (None above the cloth, where nothing holds it in).
    fn reach(&self, z: f64) -> Option<f64> {
        (z < self.r).then(|| self.radius - (self.r * self.r - z.max(0.0).powi(2)).sqrt())
    }

    /// `c` moved towards the pocket's centre as far as a ball at height `z` must be to
    /// touch neither the cup's wall nor the rim (nothing above the cloth).
    fn inside(&self, c: DVec2, z: f64) -> DVec2 {
        let Some(reach) = self.reach(z) else {
            return c;
        };
        let off = c - self.pocket;
        let d = off.length();
        if d > reach {
            self.pocket + off * (reach.max(0.0) / d)
        } else {
            c
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::billiard::Motion;

    fn capture(v: DVec2) -> (BallState, (DVec2, f64), Params) {
        let p = Params::default();
        let pocket = (DVec2::ZERO, 2.0 * p.r);
        let s = BallState {
            pos: DVec2::new(2.0 * p.r, 0.0),
            vel: v,
            omega: DVec3::ZERO,
            motion: Motion::Rolling,
        };
        (s, pocket, p)
    }

    #[test]
    fn the_rim_lets_go_where_its_normal_force_ends() {
        for v in [0.05, 0.2, 0.4] {
            let (s, pocket, p) = capture(DVec2::new(-v, 0.0));
            let d = Drop::new(0.0, &s, pocket, &p, &[]);
            let w0 = v / p.r;
            let want = (7.0 * p.r * w0 * w0 / p.g + 10.0) / 17.0;
            let [a, w] = d.leave_angle;
            assert!(
                (a.cos() - want).abs() < 1e-9,
                "{v}: cos {} vs {want}",
                a.cos()
            );
            // Energy over the rim: θ'² = θ'₀² + 10g/(7R)(1 − cos θ).
            let energy = w0 * w0 + 10.0 * p.g / (7.0 * p.r) * (1.0 - a.cos());
            assert!((w * w - energy).abs() < 1e-9 * energy, "{v}");
            assert!(d.depart > 0.0);
        }
    }

    #[test]
    fn a_fast_ball_leaves_the_rim_at_once_and_flies_a_parabola() {
        let (s, pocket, p) = capture(DVec2::new(-1.0, 0.0));
        let d = Drop::new(0.0, &s, pocket, &p, &[]);
        assert_eq!(d.depart, 0.0);
        // Across the hole before it reaches the far wall: a parabola from the rim.
        let t = 0.01;
        let c = d.centre(t);
        assert!((c.x - (2.0 * p.r - t)).abs() < 1e-12);
        assert!((c.z - (p.r - 0.5 * p.g * t * t)).abs() < 1e-12);
    }

    #[test]
    fn the_ball_rests_on_the_cup_floor_inside_the_wall() {
        for v in [
            DVec2::new(-0.3, 0.0),
            DVec2::new(-2.0, 0.6),
            DVec2::new(-0.01, 0.2),
        ] {
            let (s, pocket, p) = capture(v);
            let d = Drop::new(0.0, &s, pocket, &p, &[]);
            let rest = d.rest();
            assert!((rest.z - (p.r - CUP_DEPTH)).abs() < 1e-9, "{v}: {rest}");
            assert!(
                rest.truncate().length() <= pocket.1 - p.r + 1e-12,
                "{v}: {rest}"
            );
            assert!(d.rest_after > d.depart && d.rest_after < 1.0, "{v}: {d:?}");
            assert_eq!(d.centre(d.rest_after + 1.0), rest);
        }
    }

    #[test]
    fn balls_in_one_cup_slide_off_each_other_and_rest_apart() {
        let (s, pocket, p) = capture(DVec2::new(-0.5, 0.0));
        let mut rests: Vec<DVec3> = Vec::new();
        let mut drops = Vec::new();
        for k in 0..5 {
            let d = Drop::new(k as f64, &s, pocket, &p, &rests);
            rests.push(d.rest());
            drops.push(d);
        }
        for (i, a) in rests.iter().enumerate() {
            assert!(a.z - p.r >= -CUP_DEPTH - 1e-12, "{i} under the floor");
            // In the cup, clear of its wall; at the rim's height, clear of the rim.
            let across = a.truncate().length();
            if a.z <= 0.0 {
                assert!(
                    across <= pocket.1 - p.r + 1e-9,
                    "{i} in the wall: {rests:?}"
                );
            } else if across < pocket.1 {
                assert!(
                    (pocket.1 - across).hypot(a.z) >= p.r - 1e-9,
                    "{i} in the rim"
                );
            }
            for b in &rests[..i] {
                assert!(a.distance(*b) >= 2.0 * p.r - 1e-9, "{i} into another");
            }
        }
        // The second lands on the first and slides off it, down to the floor beside it.
        let second = &drops[1];
        assert!(second.settle.len() > 10, "{} steps", second.settle.len());
        assert!(second.rest().z < second.settle[0].z - 0.01);
        // Each stays touching what holds it: the last rests on balls, not in mid-air.
        let top = rests[4];
        let held = rests[..4]
            .iter()
            .any(|b| top.distance(*b) < 2.0 * p.r + 1e-6);
        assert!(held && top.z > rests[0].z, "{rests:?}");
    }
}
