//! Billiard physics, without rendering or UI: a table, balls, an event-based solver with
//! closed-form motion between events (after Leckie & Greenspan, "An event-based pool
//! physics simulator", 2006), trajectories, and the export of a moment to a RAY scene.
//!
//! Units are SI; the playing surface spans (0, 0) to (length, width), z up. Every ball is in
//! one [`Motion`] state; between events its position is a quadratic in time, so the times of
//! collisions are roots of polynomials of degree 4 at most ([`roots`]).

pub mod collide;
pub mod deck;
pub mod detect;
pub mod drop;
pub mod export;
pub mod layouts;
pub mod markings;
pub mod motion;
pub mod room;
pub mod roots;
pub mod solver;
pub mod spacer;
pub mod trajectory;

pub use solver::{simulate, SimError};
pub use trajectory::{Event, EventKind, Trajectory};

use glam::{DVec2, DVec3};

/// Physical constants of balls and cloth (defaults: pool values from the literature, as
/// in Leckie & Greenspan 2006, Alciatore's technical proofs and pooltool).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Ball radius, m.
    pub r: f64,
    /// Ball mass, kg.
    pub m: f64,
    /// Gravity, m/s².
    pub g: f64,
    /// Sliding friction ball–cloth.
    pub mu_slide: f64,
    /// Rolling resistance.
    pub mu_roll: f64,
    /// Spinning friction (dω_z/dt = −5 μsp g / (2R)).
    pub mu_spin: f64,
    /// Normal restitution ball–ball.
    pub e_ball: f64,
    /// Normal restitution ball–cushion (of the centre's normal velocity).
    pub e_cushion: f64,
    /// Contact friction ball–ball.
    pub mu_ball: f64,
    /// Contact friction ball–cushion.
    pub mu_cushion: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            r: 0.028575,
            m: 0.17,
            g: 9.81,
            mu_slide: 0.2,
            mu_roll: 0.01,
            mu_spin: 0.044,
            e_ball: 0.95,
            e_cushion: 0.85,
            mu_ball: 0.05,
            mu_cushion: 0.2,
        }
    }
}

impl Params {
    /// Why these parameters cannot be simulated, naming the first bad one.
    pub fn check(&self) -> Result<(), String> {
        let positive = [("R", self.r), ("m", self.m), ("g", self.g)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("params.{name} must be a number > 0 (got {v})"));
            }
        }
        let friction = [
            ("mu_slide", self.mu_slide),
            ("mu_roll", self.mu_roll),
            ("mu_spin", self.mu_spin),
            ("mu_ball", self.mu_ball),
            ("mu_cushion", self.mu_cushion),
        ];
        for (name, v) in friction {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("params.{name} must be a number >= 0 (got {v})"));
            }
        }
        if !(self.mu_slide > 0.0 && self.mu_roll > 0.0 && self.mu_spin > 0.0) {
            return Err(
                "params.mu_slide, mu_roll and mu_spin must be > 0 (balls must stop)".into(),
            );
        }
        for (name, v) in [("e_ball", self.e_ball), ("e_cushion", self.e_cushion)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(format!("params.{name} must be in [0, 1] (got {v})"));
            }
        }
        Ok(())
    }

    /// Moment of inertia of a solid ball, 2/5 m R².
    pub fn inertia(&self) -> f64 {
        0.4 * self.m * self.r * self.r
    }
}

/// The playing surface and its cushions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table {
    pub length: f64,
    pub width: f64,
    /// Height of the cushion's nose above the cloth (drawn; the contact is modelled at the
    /// ball's equator).
    pub cushion_height: f64,
    pub pockets: bool,
}

impl Default for Table {
    fn default() -> Self {
        Table {
            length: 2.54,
            width: 1.27,
            cushion_height: 0.0366,
            pockets: false,
        }
    }
}

impl Table {
    pub fn check(&self, p: &Params) -> Result<(), String> {
        for (name, v) in [("length", self.length), ("width", self.width)] {
            if !(v.is_finite() && v > 4.0 * p.r) {
                return Err(format!(
                    "table.{name} must be a number larger than two balls (got {v})"
                ));
            }
        }
        if !(self.cushion_height.is_finite() && self.cushion_height > 0.0) {
            return Err(format!(
                "table.cushion_height must be a number > 0 (got {})",
                self.cushion_height
            ));
        }
        Ok(())
    }

    /// Centres and capture radii of the six pockets (corners and the long sides' middles),
    /// when the table has them. A ball is pocketed when its centre enters a circle.
    pub fn pockets(&self, p: &Params) -> Vec<(DVec2, f64)> {
        if !self.pockets {
            return Vec::new();
        }
        let (l, w) = (self.length, self.width);
        let corner = 2.0 * p.r;
        let side = 2.2 * p.r;
        vec![
            (DVec2::new(0.0, 0.0), corner),
            (DVec2::new(l, 0.0), corner),
            (DVec2::new(0.0, w), corner),
            (DVec2::new(l, w), corner),
            (DVec2::new(0.5 * l, -0.4 * p.r), side),
            (DVec2::new(0.5 * l, w + 0.4 * p.r), side),
        ]
    }
}

/// What a ball is doing; each state has its own closed-form motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Motion {
    /// The contact point slips on the cloth: sliding friction.
    Sliding,
    /// The contact point is at rest: rolling resistance.
    Rolling,
    /// At rest but turning about the vertical.
    Spinning,
    Stationary,
    /// In a pocket, out of play.
    Pocketed,
}

impl Motion {
    pub fn name(self) -> &'static str {
        match self {
            Motion::Sliding => "sliding",
            Motion::Rolling => "rolling",
            Motion::Spinning => "spinning",
            Motion::Stationary => "stationary",
            Motion::Pocketed => "pocketed",
        }
    }

    /// Whether the centre moves.
    pub fn translates(self) -> bool {
        matches!(self, Motion::Sliding | Motion::Rolling)
    }
}

/// A ball's state at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BallState {
    pub pos: DVec2,
    pub vel: DVec2,
    /// Angular velocity, rad/s (x, y horizontal, z vertical).
    pub omega: DVec3,
    pub motion: Motion,
}

impl BallState {
    pub fn at_rest(pos: DVec2) -> BallState {
        BallState {
            pos,
            vel: DVec2::ZERO,
            omega: DVec3::ZERO,
            motion: Motion::Stationary,
        }
    }

    /// Kinetic energy, translational and rotational.
    pub fn energy(&self, p: &Params) -> f64 {
        0.5 * p.m * self.vel.length_squared() + 0.5 * p.inertia() * self.omega.length_squared()
    }
}

/// A ball on the table as the user placed it.
#[derive(Clone, Debug, PartialEq)]
pub struct Ball {
    pub id: String,
    pub color: [f64; 3],
    pub pos: DVec2,
}

/// The cue's hit: the ball's speed just after it, the direction (degrees from +x towards
/// +y), and where the cue touches the ball: `a` to the right of centre, `b` above it, in
/// ball radii.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strike {
    pub ball: usize,
    pub speed: f64,
    pub angle: f64,
    pub a: f64,
    pub b: f64,
}

/// The farthest from the centre a cue can touch without a miscue, in radii.
pub const MISCUE_LIMIT: f64 = 0.5;

/// A table, its balls and a strike: everything a simulation needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Shot {
    pub table: Table,
    pub params: Params,
    pub balls: Vec<Ball>,
    pub strike: Strike,
}

impl Shot {
    /// Why this shot cannot be simulated (the first problem found).
    pub fn check(&self) -> Result<(), String> {
        self.params.check()?;
        self.table.check(&self.params)?;
        let r = self.params.r;
        let (l, w) = (self.table.length, self.table.width);
        let pockets = self.table.pockets(&self.params);
        for (i, b) in self.balls.iter().enumerate() {
            let inside = b.pos.x >= r && b.pos.x <= l - r && b.pos.y >= r && b.pos.y <= w - r;
            if !(b.pos.is_finite() && inside) {
                return Err(format!(
                    "ball \"{}\" at ({}, {}) is not on the table (centres must lie within R of the cushions)",
                    b.id, b.pos.x, b.pos.y
                ));
            }
            if let Some((c, _)) = pockets
                .iter()
                .find(|(c, rad)| (b.pos - *c).length() <= *rad)
            {
                return Err(format!(
                    "ball \"{}\" at ({}, {}) is in the pocket at ({}, {})",
                    b.id, b.pos.x, b.pos.y, c.x, c.y
                ));
            }
            for o in &self.balls[..i] {
                if o.id == b.id {
                    return Err(format!("two balls are called \"{}\"", b.id));
                }
                // Touching ("frozen") balls are allowed; overlapping ones are not.
                let gap = (b.pos - o.pos).length() - 2.0 * r;
                if gap < -1e-9 {
                    return Err(format!(
                        "balls \"{}\" and \"{}\" overlap by {:.3} mm",
                        o.id,
                        b.id,
                        -gap * 1e3
                    ));
                }
            }
        }
        let s = &self.strike;
        if s.ball >= self.balls.len() {
            return Err("strike.ball names no ball on the table".into());
        }
        if !(s.speed.is_finite() && s.speed >= 0.0 && s.speed <= 20.0) {
            return Err(format!(
                "strike.speed must be in [0, 20] m/s (got {})",
                s.speed
            ));
        }
        if !s.angle.is_finite() || !s.a.is_finite() || !s.b.is_finite() {
            return Err("strike.angle, a and b must be numbers".into());
        }
        if s.a.hypot(s.b) > MISCUE_LIMIT {
            return Err(format!(
                "strike offset ({}, {}) is a miscue: a and b must lie within {} radii of the centre",
                s.a, s.b, MISCUE_LIMIT
            ));
        }
        Ok(())
    }
}
