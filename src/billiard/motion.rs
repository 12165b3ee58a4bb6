//! Closed-form motion of one ball between events (Leckie & Greenspan 2006, section 3).
//!
//! Sliding: the contact point's slip velocity u = v + ω × (−R ẑ) keeps its direction û
//! and shrinks at 7/2 μs g; the centre decelerates at μs g along −û and the horizontal spin
//! gains 5 μs g / (2R) · (ẑ × û). Rolling: u = 0, the centre decelerates at μr g along its
//! velocity. In every state ω_z decays at 5 μsp g / (2R) to zero.

use super::{BallState, Motion, Params};
use glam::{DVec2, DVec3};

/// The contact point's velocity on the cloth, v + ω × (−R ẑ).
pub fn slip(s: &BallState, p: &Params) -> DVec2 {
    DVec2::new(s.vel.x - p.r * s.omega.y, s.vel.y + p.r * s.omega.x)
}

/// The horizontal angular velocity of rolling without slip at velocity `v`.
pub fn rolling_omega(v: DVec2, r: f64) -> DVec2 {
    DVec2::new(-v.y / r, v.x / r)
}

/// The centre's acceleration in this state (constant until the next transition).
pub fn acceleration(s: &BallState, p: &Params) -> DVec2 {
    match s.motion {
        Motion::Sliding => -p.mu_slide * p.g * slip(s, p).normalize_or_zero(),
        Motion::Rolling => -p.mu_roll * p.g * s.vel.normalize_or_zero(),
        _ => DVec2::ZERO,
    }
}

/// Time from this state to its end by friction alone (infinite at rest or pocketed).
pub fn transition_time(s: &BallState, p: &Params) -> f64 {
    match s.motion {
        Motion::Sliding => 2.0 * slip(s, p).length() / (7.0 * p.mu_slide * p.g),
        Motion::Rolling => s.vel.length() / (p.mu_roll * p.g),
        Motion::Spinning => s.omega.z.abs() / spin_decay(p),
        Motion::Stationary | Motion::Pocketed => f64::INFINITY,
    }
}

/// The state that follows this one when its transition time is reached.
pub fn next_motion(s: &BallState) -> Motion {
    match s.motion {
        Motion::Sliding => Motion::Rolling,
        Motion::Rolling if s.omega.z != 0.0 => Motion::Spinning,
        Motion::Rolling | Motion::Spinning => Motion::Stationary,
        m => m,
    }
}

/// dω_z/dt magnitude.
pub fn spin_decay(p: &Params) -> f64 {
    2.5 * p.mu_spin * p.g / p.r
}

fn decayed_spin(wz: f64, dt: f64, p: &Params) -> f64 {
    // Zero from the stop time on, as `transition_time` computes it.
    if dt >= wz.abs() / spin_decay(p) {
        return 0.0;
    }
    (wz.abs() - spin_decay(p) * dt).max(0.0).copysign(wz)
}

/// The state `dt` after `s` (0 ≤ dt ≤ the transition time; longer is clamped there), in
/// the same motion state; a transition is applied by [`settle`].
pub fn evolve(s: &BallState, dt: f64, p: &Params) -> BallState {
    let dt = dt.clamp(0.0, transition_time(s, p));
    if dt == 0.0 {
        return *s;
    }
    let mut n = *s;
    n.omega.z = decayed_spin(s.omega.z, dt, p);
    match s.motion {
        Motion::Sliding => {
            let u = slip(s, p).normalize_or_zero();
            let a = p.mu_slide * p.g;
            n.pos = s.pos + s.vel * dt - 0.5 * a * dt * dt * u;
            n.vel = s.vel - a * dt * u;
            let k = 2.5 * a / p.r * dt;
            n.omega.x = s.omega.x - k * u.y;
            n.omega.y = s.omega.y + k * u.x;
        }
        Motion::Rolling => {
            let d = s.vel.normalize_or_zero();
            let a = p.mu_roll * p.g;
            n.pos = s.pos + s.vel * dt - 0.5 * a * dt * dt * d;
            n.vel = s.vel - a * dt * d;
            let w = rolling_omega(n.vel, p.r);
            n.omega.x = w.x;
            n.omega.y = w.y;
        }
        _ => {}
    }
    n
}

/// The state at the end of a transition: the exact values the next state starts from.
pub fn settle(s: &BallState, p: &Params) -> BallState {
    let mut n = *s;
    n.motion = next_motion(s);
    exact(n, p)
}

/// The state with the values its motion state implies set exactly: no slip while rolling,
/// no horizontal motion while spinning, nothing while at rest.
fn exact(mut n: BallState, p: &Params) -> BallState {
    match n.motion {
        Motion::Rolling => {
            let w = rolling_omega(n.vel, p.r);
            n.omega = DVec3::new(w.x, w.y, n.omega.z);
        }
        Motion::Spinning => {
            n.vel = DVec2::ZERO;
            n.omega = DVec3::new(0.0, 0.0, n.omega.z);
        }
        Motion::Stationary => {
            n.vel = DVec2::ZERO;
            n.omega = DVec3::ZERO;
        }
        _ => {}
    }
    n
}

/// Relative size of a slip or speed below which it counts as zero after a collision (the
/// closed forms then start from exact zeros).
const AT_REST: f64 = 1e-12;

/// The motion state that velocities imply (after a collision or a strike).
pub fn classify(s: &BallState, p: &Params) -> BallState {
    let mut n = *s;
    if n.motion == Motion::Pocketed {
        return n;
    }
    let scale = 1.0f64.max(s.vel.length()).max(s.omega.length() * p.r);
    let moving = s.vel.length() > AT_REST * scale;
    let slipping = slip(s, p).length() > AT_REST * scale;
    n.motion = if slipping {
        Motion::Sliding
    } else if moving {
        Motion::Rolling
    } else if s.omega.z.abs() * p.r > AT_REST {
        Motion::Spinning
    } else {
        Motion::Stationary
    };
    exact(n, p)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn struck(v: f64) -> BallState {
        BallState {
            pos: DVec2::ZERO,
            vel: DVec2::new(v, 0.0),
            omega: DVec3::ZERO,
            motion: Motion::Sliding,
        }
    }

    #[test]
    fn centre_strike_slides_then_rolls_at_five_sevenths() {
        let p = Params::default();
        let v = 1.5;
        let s = struck(v);
        let t1 = transition_time(&s, &p);
        let expect = 2.0 * v / (7.0 * p.mu_slide * p.g);
        assert!((t1 - expect).abs() <= 1e-12 * expect);
        let e = evolve(&s, t1, &p);
        assert!((e.vel.x - 5.0 * v / 7.0).abs() <= 1e-12);
        // At the transition the slip is zero: ω_y = v / R.
        assert!(slip(&e, &p).length() <= 1e-12);
        let r = settle(&e, &p);
        assert_eq!(r.motion, Motion::Rolling);
        let t2 = transition_time(&r, &p);
        let expect2 = 5.0 * v / (7.0 * p.mu_roll * p.g);
        assert!((t2 - expect2).abs() <= 1e-12 * expect2);
    }

    #[test]
    fn spin_decays_linearly_to_zero() {
        let p = Params::default();
        let s = BallState {
            omega: DVec3::new(0.0, 0.0, -10.0),
            motion: Motion::Spinning,
            ..BallState::at_rest(DVec2::ZERO)
        };
        let t = transition_time(&s, &p);
        assert!((t - 10.0 * 2.0 * p.r / (5.0 * p.mu_spin * p.g)).abs() < 1e-12);
        let half = evolve(&s, 0.5 * t, &p);
        assert!((half.omega.z + 5.0).abs() < 1e-12);
        assert_eq!(evolve(&s, 2.0 * t, &p).omega.z, 0.0);
    }

    #[test]
    fn classify_recognises_rolling_and_rest() {
        let p = Params::default();
        let mut s = struck(1.0);
        s.omega = DVec3::new(0.0, 1.0 / p.r, 0.0);
        assert_eq!(classify(&s, &p).motion, Motion::Rolling);
        assert_eq!(classify(&struck(0.0), &p).motion, Motion::Stationary);
        assert_eq!(classify(&struck(1.0), &p).motion, Motion::Sliding);
    }
}
