//! What happens at an instant: the cue's strike, ball–ball and ball–cushion collisions.
//!
//! Both collisions are instantaneous impulses. The normal impulse sets the normal velocity
//! by restitution; contact friction (Coulomb, μ times the normal impulse) acts against the
//! slip of the touching surfaces, capped where the slip would stop (it never reverses it),
//! so no collision adds energy. Vertical impulses leave no vertical velocity (the ball stays
//! on the cloth) but turn the ball. Contacts are at the balls' equators.

use super::motion::classify;
use super::{BallState, Motion, Params, Strike, Table};
use glam::{DVec2, DVec3};

/// The state the cue leaves a ball in: centre velocity `speed` along `angle`, and the spin of
/// an impulse through the contact point a·R to the right of centre and b·R above it (a
/// horizontal cue): ω = 5 v / (2R) · (a ẑ + b (ẑ × d)), so b = 2/5 is natural roll.
pub fn strike(s: &BallState, k: &Strike, p: &Params) -> BallState {
    let th = k.angle.to_radians();
    let d = DVec2::new(th.cos(), th.sin());
    let w = 2.5 * k.speed / p.r;
    let omega = DVec3::new(-d.y * k.b * w, d.x * k.b * w, k.a * w);
    let n = BallState {
        pos: s.pos,
        vel: d * k.speed,
        omega,
        motion: Motion::Sliding,
    };
    classify(&n, p)
}

fn lift(v: DVec2) -> DVec3 {
    DVec3::new(v.x, v.y, 0.0)
}

/// Friction impulse against slip `u` (⊥ to the contact normal), at most `limit`, where an
/// impulse j changes the slip by j·`per_impulse`.
fn friction(u: DVec3, limit: f64, per_impulse: f64) -> DVec3 {
    let len = u.length();
    if len == 0.0 {
        return DVec3::ZERO;
    }
    let stop = len / per_impulse;
    -u / len * limit.min(stop)
}

/// Ball `a` hits ball `b` (touching, `a`'s centre towards `b`'s along n).
pub fn ball_ball(a: &BallState, b: &BallState, p: &Params) -> (BallState, BallState) {
    let n2 = (b.pos - a.pos).normalize_or_zero();
    let n = lift(n2);
    let approach = (a.vel - b.vel).dot(n2);
    if !(approach > 0.0) {
        return (*a, *b);
    }
    // Equal masses: each ball's normal velocity changes by (1 + e)/2 of the approach.
    let jn = 0.5 * (1.0 + p.e_ball) * approach * p.m;
    // Surface velocities at the contact, a's at +R n, b's at −R n.
    let ua = lift(a.vel) + a.omega.cross(n * p.r);
    let ub = lift(b.vel) + b.omega.cross(-n * p.r);
    let u = ua - ub;
    let ut = u - n * u.dot(n);
    // Each ball's contact slip changes by 7/(2m) per unit tangential impulse.
    let jt = friction(ut, p.mu_ball * jn, 7.0 / p.m);
    let turn = 2.5 / (p.m * p.r * p.r);
    let mut na = *a;
    let mut nb = *b;
    na.vel = a.vel - n2 * (jn / p.m) + DVec2::new(jt.x, jt.y) / p.m;
    nb.vel = b.vel + n2 * (jn / p.m) - DVec2::new(jt.x, jt.y) / p.m;
    na.omega = a.omega + (n * p.r).cross(jt) * turn;
    nb.omega = b.omega + (-n * p.r).cross(-jt) * turn;
    (classify(&na, p), classify(&nb, p))
}

/// The four cushions, by the side of the table they close.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Cushion {
    /// x = 0.
    Left,
    /// x = length.
    Right,
    /// y = 0.
    Bottom,
    /// y = width.
    Top,
}

impl Cushion {
    pub const ALL: [Cushion; 4] = [Cushion::Left, Cushion::Right, Cushion::Bottom, Cushion::Top];

    /// Outward normal (from the table into the cushion).
    pub fn normal(self) -> DVec2 {
        match self {
            Cushion::Left => DVec2::NEG_X,
            Cushion::Right => DVec2::X,
            Cushion::Bottom => DVec2::NEG_Y,
            Cushion::Top => DVec2::Y,
        }
    }

    /// The centre coordinate along the normal's axis at contact, and which axis (0 x, 1 y).
    pub fn contact_line(self, t: &Table, r: f64) -> (usize, f64) {
        match self {
            Cushion::Left => (0, r),
            Cushion::Right => (0, t.length - r),
            Cushion::Bottom => (1, r),
            Cushion::Top => (1, t.width - r),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Cushion::Left => "cushion_left",
            Cushion::Right => "cushion_right",
            Cushion::Bottom => "cushion_bottom",
            Cushion::Top => "cushion_top",
        }
    }
}

/// A ball meets a cushion: the centre's normal velocity becomes exactly −e times what it
/// was, friction acts on the slip at the contact, and the centre is put on the contact line.
pub fn cushion(s: &BallState, c: Cushion, t: &Table, p: &Params) -> BallState {
    let n2 = c.normal();
    let vn = s.vel.dot(n2);
    let mut out = *s;
    let (axis, line) = c.contact_line(t, p.r);
    out.pos[axis] = line;
    if !(vn > 0.0) {
        return out;
    }
    let n = lift(n2);
    let jn = (1.0 + p.e_cushion) * vn * p.m;
    let u = lift(s.vel) + s.omega.cross(n * p.r);
    let ut = u - n * u.dot(n);
    let jt = friction(ut, p.mu_cushion * jn, 3.5 / p.m);
    let tangential = s.vel - n2 * vn + DVec2::new(jt.x, jt.y) / p.m;
    out.vel = tangential - n2 * (p.e_cushion * vn);
    out.omega = s.omega + (n * p.r).cross(jt) * (2.5 / (p.m * p.r * p.r));
    classify(&out, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moving(pos: DVec2, vel: DVec2) -> BallState {
        BallState {
            pos,
            vel,
            omega: DVec3::ZERO,
            motion: Motion::Sliding,
        }
    }

    #[test]
    fn stun_shot_head_on() {
        let p = Params::default();
        let v = 2.0;
        let a = moving(DVec2::new(0.0, 0.0), DVec2::new(v, 0.0));
        let b = BallState::at_rest(DVec2::new(2.0 * p.r, 0.0));
        let (na, nb) = ball_ball(&a, &b, &p);
        assert!((nb.vel.x - (1.0 + p.e_ball) * v / 2.0).abs() < 1e-12);
        assert!((na.vel.x - (1.0 - p.e_ball) * v / 2.0).abs() < 1e-12);
        assert!(na.vel.y.abs() < 1e-15 && nb.vel.y.abs() < 1e-15);
    }

    #[test]
    fn rolling_into_a_cushion_reverses_the_normal_velocity_by_e() {
        let p = Params::default();
        let t = Table::default();
        let v = DVec2::new(1.2, 0.7);
        let w = super::super::motion::rolling_omega(v, p.r);
        let s = BallState {
            pos: DVec2::new(t.length - p.r, 0.5),
            vel: v,
            omega: DVec3::new(w.x, w.y, 0.0),
            motion: Motion::Rolling,
        };
        let o = cushion(&s, Cushion::Right, &t, &p);
        assert!((o.vel.x + p.e_cushion * v.x).abs() < 1e-15);
        assert!(o.energy(&p) <= s.energy(&p));
    }

    #[test]
    fn strike_offsets_give_the_expected_spin() {
        let p = Params::default();
        let s = BallState::at_rest(DVec2::new(0.5, 0.5));
        // b = 2/5: natural roll at once.
        let k = Strike {
            ball: 0,
            speed: 1.0,
            angle: 0.0,
            a: 0.0,
            b: 0.4,
        };
        assert_eq!(strike(&s, &k, &p).motion, Motion::Rolling);
        // Draw (b < 0): spin against the motion.
        let d = strike(&s, &Strike { b: -0.3, ..k }, &p);
        assert!(d.omega.y < 0.0 && d.motion == Motion::Sliding);
        // Side (a > 0, right of centre): counter-clockwise seen from above.
        let e = strike(
            &s,
            &Strike {
                a: 0.3,
                b: 0.0,
                ..k
            },
            &p,
        );
        assert!(e.omega.z > 0.0);
    }
}
