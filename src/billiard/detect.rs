//! When the next collision of a ball (or a pair) happens, if before `horizon`: the time of
//! first contact of quadratic paths, as the first entering root of a polynomial gap (the
//! quartic |Δp(t)|² − (2R)² for two balls, a quadratic for a cushion).

use super::collide::Cushion;
use super::motion::acceleration;
use super::roots::{first_contact, Poly};
use super::{BallState, Params, Table};
use glam::DVec2;

/// A gap within this of zero (in its own units: m² for balls, m for cushions) is contact.
pub const TOUCH_BALLS: f64 = 1e-15;
pub const TOUCH_CUSHION: f64 = 1e-13;

/// p(t) = p0 + v t + ½ a t² of a ball, from its current state.
#[derive(Clone, Copy, Debug)]
pub struct Path {
    pub p: DVec2,
    pub v: DVec2,
    pub half_a: DVec2,
}

impl Path {
    pub fn of(s: &BallState, params: &Params) -> Path {
        Path {
            p: s.pos,
            v: s.vel,
            half_a: 0.5 * acceleration(s, params),
        }
    }

    /// A bound on how far the centre moves in [0, t].
    fn reach(&self, t: f64) -> f64 {
        self.v.length() * t + self.half_a.length() * t * t
    }
}

/// Time in [0, horizon] at which two balls first touch while closing.
pub fn ball_ball(a: &Path, b: &Path, r: f64, horizon: f64) -> Option<f64> {
    let dp = b.p - a.p;
    let dv = b.v - a.v;
    let da = b.half_a - a.half_a;
    let gap = dp.length() - 2.0 * r;
    // Cheap rejection: they cannot cover the gap in time.
    if horizon.is_finite() && gap > a.reach(horizon) + b.reach(horizon) + 1e-9 {
        return None;
    }
    let f = Poly([
        dp.dot(dp) - 4.0 * r * r,
        2.0 * dp.dot(dv),
        dv.dot(dv) + 2.0 * dp.dot(da),
        2.0 * dv.dot(da),
        da.dot(da),
    ]);
    first_contact(&f, horizon, TOUCH_BALLS)
}

/// Time in [0, horizon] at which the ball meets cushion `c` moving into it.
pub fn ball_cushion(a: &Path, c: Cushion, t: &Table, r: f64, horizon: f64) -> Option<f64> {
    let (axis, line) = c.contact_line(t, r);
    let sign = c.normal()[axis];
    // Gap = sign·(line − p(t)), positive on the table.
    let f = Poly([
        sign * (line - a.p[axis]),
        -sign * a.v[axis],
        -sign * a.half_a[axis],
        0.0,
        0.0,
    ]);
    first_contact(&f, horizon, TOUCH_CUSHION)
}

/// The first of the four cushions the ball meets, and when.
pub fn first_cushion(a: &Path, t: &Table, r: f64, horizon: f64) -> Option<(f64, Cushion)> {
    let mut best: Option<(f64, Cushion)> = None;
    for c in Cushion::ALL {
        if let Some(tc) = ball_cushion(a, c, t, r, horizon) {
            if best.is_none_or(|(b, _)| tc < b) {
                best = Some((tc, c));
            }
        }
    }
    best
}

/// Time in [0, horizon] at which the centre enters the pocket circle (`centre`, `radius`).
pub fn pocket(a: &Path, centre: DVec2, radius: f64, horizon: f64) -> Option<f64> {
    let dp = a.p - centre;
    let f = Poly([
        dp.dot(dp) - radius * radius,
        2.0 * dp.dot(a.v),
        a.v.dot(a.v) + 2.0 * dp.dot(a.half_a),
        2.0 * a.v.dot(a.half_a),
        a.half_a.dot(a.half_a),
    ]);
    first_contact(&f, horizon, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::billiard::Motion;
    use glam::DVec3;

    #[test]
    fn head_on_contact_time() {
        let p = Params::default();
        let a = BallState {
            pos: DVec2::new(0.5, 0.5),
            vel: DVec2::new(1.0, 0.0),
            omega: DVec3::new(0.0, 1.0 / p.r, 0.0),
            motion: Motion::Rolling,
        };
        let b = BallState::at_rest(DVec2::new(1.0, 0.5));
        let t = ball_ball(&Path::of(&a, &p), &Path::of(&b, &p), p.r, 10.0).unwrap();
        // 0.5 − 2R = t − ½ μr g t².
        let (d, k) = (0.5 - 2.0 * p.r, 0.5 * p.mu_roll * p.g);
        let expect = (1.0 - (1.0 - 4.0 * k * d).sqrt()) / (2.0 * k);
        assert!((t - expect).abs() < 1e-12, "{t} {expect}");
        // Moving away: never.
        let away = BallState {
            vel: DVec2::new(-1.0, 0.0),
            omega: DVec3::new(0.0, -1.0 / p.r, 0.0),
            ..a
        };
        assert!(ball_ball(&Path::of(&away, &p), &Path::of(&b, &p), p.r, 10.0).is_none());
    }

    #[test]
    fn a_ball_along_a_cushion_never_meets_it() {
        let p = Params::default();
        let t = Table::default();
        let s = BallState {
            pos: DVec2::new(0.5, p.r),
            vel: DVec2::new(1.0, 0.0),
            omega: DVec3::ZERO,
            motion: Motion::Sliding,
        };
        let path = Path::of(&s, &p);
        let horizon = crate::billiard::motion::transition_time(&s, &p);
        assert!(ball_cushion(&path, Cushion::Bottom, &t, p.r, horizon).is_none());
        // Fast enough to reach the far cushion while still sliding.
        let fast = Path::of(
            &BallState {
                vel: DVec2::new(10.0, 0.0),
                ..s
            },
            &p,
        );
        let (tc, c) = first_cushion(&fast, &t, p.r, 10.0 * horizon).unwrap();
        assert_eq!(c, Cushion::Right);
        assert!(tc > 0.0);
    }
}
