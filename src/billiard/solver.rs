//! The event-based solver: from the strike on, repeatedly find the earliest next event
//! (a ball's state transition, a ball–cushion, ball–ball or pocket contact), move the balls
//! it involves there in closed form, resolve it, and predict again for those balls only;
//! the others keep their segments and predictions. Ties go to the first event in a fixed
//! order, so the same shot gives the same trajectory bit for bit.

use super::collide::{self, Cushion};
use super::detect::{self, Path};
use super::drop::Drop;
use super::motion::{evolve, settle, transition_time};
use super::trajectory::{Event, EventKind, Segment, Trajectory};
use super::{BallState, Motion, Shot};

/// A shot that would not come to rest within this many events is refused.
pub const MAX_EVENTS: usize = 1_000_000;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("{0}")]
    BadShot(String),
    #[error("the shot did not come to rest within {MAX_EVENTS} events")]
    TooManyEvents,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Next {
    Transition(usize),
    Cushion(usize, Cushion),
    Pocket(usize),
    Pair(usize, usize),
}

struct Solver<'a> {
    shot: &'a Shot,
    pockets: Vec<(glam::DVec2, f64)>,
    current: Vec<Segment>,
    transition: Vec<f64>,
    cushion: Vec<Option<(f64, Cushion)>>,
    pocket: Vec<Option<f64>>,
    /// Upper triangle, i < j at i·n + j.
    pair: Vec<Option<f64>>,
    trajectory: Trajectory,
}

/// Simulates the shot until every ball is at rest (or pocketed).
pub fn simulate(shot: &Shot) -> Result<Trajectory, SimError> {
    shot.check().map_err(SimError::BadShot)?;
    let n = shot.balls.len();
    let p = &shot.params;
    let start: Vec<Segment> = shot
        .balls
        .iter()
        .map(|b| Segment {
            t0: 0.0,
            start: BallState::at_rest(b.pos),
            event: 0,
        })
        .collect();
    let mut s = Solver {
        shot,
        pockets: shot.table.pockets(p),
        current: start.clone(),
        transition: vec![f64::INFINITY; n],
        cushion: vec![None; n],
        pocket: vec![None; n],
        pair: vec![None; n * n],
        trajectory: Trajectory {
            table: shot.table,
            params: *p,
            segments: start.into_iter().map(|s| vec![s]).collect(),
            events: Vec::new(),
            drops: vec![None; n],
        },
    };
    let k = shot.strike.ball;
    let struck = collide::strike(&s.current[k].start, &shot.strike, p);
    s.trajectory.events.push(Event {
        t: 0.0,
        kind: EventKind::Strike,
        balls: vec![k],
    });
    s.begin(k, 0.0, struck);
    for i in 0..n {
        s.predict(i, 0.0);
    }
    while let Some((t, next)) = s.earliest() {
        if s.trajectory.events.len() >= MAX_EVENTS {
            return Err(SimError::TooManyEvents);
        }
        s.resolve(t, next);
    }
    Ok(s.trajectory)
}

impl Solver<'_> {
    fn state(&self, i: usize, t: f64) -> BallState {
        let seg = &self.current[i];
        evolve(&seg.start, t - seg.t0, &self.shot.params)
    }

    /// Ball `i` starts a new segment at `t` (for the event just recorded).
    fn begin(&mut self, i: usize, t: f64, state: BallState) {
        let seg = Segment {
            t0: t,
            start: state,
            event: self.trajectory.events.len() - 1,
        };
        self.current[i] = seg;
        self.trajectory.segments[i].push(seg);
        self.transition[i] = t + transition_time(&state, &self.shot.params);
    }

    /// Predict ball `i`'s own events and its pairs' from `t` on.
    fn predict(&mut self, i: usize, t: f64) {
        let p = &self.shot.params;
        let n = self.current.len();
        let si = self.state(i, t);
        let path = Path::of(&si, p);
        let horizon = self.transition[i] - t;
        let moves = si.motion.translates();
        self.cushion[i] = if moves {
            detect::first_cushion(&path, &self.shot.table, p.r, horizon).map(|(dt, c)| (t + dt, c))
        } else {
            None
        };
        self.pocket[i] = None;
        if moves {
            for &(c, radius) in &self.pockets {
                if let Some(dt) = detect::pocket(&path, c, radius, horizon) {
                    if self.pocket[i].is_none_or(|b| t + dt < b) {
                        self.pocket[i] = Some(t + dt);
                    }
                }
            }
        }
        for j in 0..n {
            if j == i {
                continue;
            }
            let (a, b) = (i.min(j), i.max(j));
            let sj = self.state(j, t);
            let live = si.motion != Motion::Pocketed && sj.motion != Motion::Pocketed;
            let relative = si.motion.translates() || sj.motion.translates();
            self.pair[a * n + b] = if live && relative {
                let h = self.transition[i].min(self.transition[j]) - t;
                let (pa, pb) = (
                    Path::of(&self.state(a, t), p),
                    Path::of(&self.state(b, t), p),
                );
                detect::ball_ball(&pa, &pb, p.r, h).map(|dt| t + dt)
            } else {
                None
            };
        }
    }

    /// The earliest predicted event; ties go to the first in scan order.
    fn earliest(&self) -> Option<(f64, Next)> {
        let n = self.current.len();
        let mut best: Option<(f64, Next)> = None;
        let mut offer = |t: f64, e: Next| {
            if t.is_finite() && best.is_none_or(|(b, _)| t < b) {
                best = Some((t, e));
            }
        };
        for i in 0..n {
            offer(self.transition[i], Next::Transition(i));
        }
        for i in 0..n {
            if let Some(t) = self.pocket[i] {
                offer(t, Next::Pocket(i));
            }
            if let Some((t, c)) = self.cushion[i] {
                offer(t, Next::Cushion(i, c));
            }
        }
        for i in 0..n {
            for j in i + 1..n {
                if let Some(t) = self.pair[i * n + j] {
                    offer(t, Next::Pair(i, j));
                }
            }
        }
        best
    }

    fn record(&mut self, t: f64, kind: EventKind, balls: Vec<usize>) {
        self.trajectory.events.push(Event { t, kind, balls });
    }

    fn resolve(&mut self, t: f64, next: Next) {
        let p = self.shot.params;
        match next {
            Next::Transition(i) => {
                let before = self.state(i, t);
                let after = settle(&before, &p);
                let kind = match (before.motion, after.motion) {
                    (Motion::Sliding, _) => EventKind::SlidingRolling,
                    (Motion::Rolling, Motion::Spinning) => EventKind::RollingSpinning,
                    (Motion::Rolling, _) => EventKind::RollingStationary,
                    _ => EventKind::SpinningStationary,
                };
                self.record(t, kind, vec![i]);
                self.begin(i, t, after);
                self.predict(i, t);
            }
            Next::Cushion(i, c) => {
                let before = self.state(i, t);
                let mut after = collide::cushion(&before, c, &self.shot.table, &p);
                if after.vel == before.vel {
                    // Pressed against the cushion without approaching: a hair's gap.
                    let (axis, _) = c.contact_line(&self.shot.table, p.r);
                    after.pos[axis] -= c.normal()[axis] * RESTING_GAP;
                }
                self.record(t, EventKind::BallCushion(c), vec![i]);
                self.begin(i, t, after);
                self.predict(i, t);
            }
            Next::Pocket(i) => {
                let mut s = self.state(i, t);
                self.drop_in(i, t, &s);
                s.vel = glam::DVec2::ZERO;
                s.omega = glam::DVec3::ZERO;
                s.motion = Motion::Pocketed;
                self.record(t, EventKind::Pocket, vec![i]);
                self.begin(i, t, s);
                self.predict(i, t);
            }
            Next::Pair(i, j) => {
                let (a, b) = (self.state(i, t), self.state(j, t));
                let (mut na, mut nb) = collide::ball_ball(&a, &b, &p);
                // A contact that is not approaching (one ball pressing on the other by
                // its acceleration) has no impulse to give: open a hair's gap instead, so
                // the balls meet again with a speed, never through each other.
                let pressing = na.vel == a.vel && nb.vel == b.vel;
                separate(
                    &mut na,
                    &mut nb,
                    p.r,
                    if pressing { RESTING_GAP } else { 0.0 },
                );
                self.record(t, EventKind::BallBall, vec![i, j]);
                self.begin(i, t, na);
                self.begin(j, t, nb);
                self.predict(i, t);
                self.predict(j, t);
            }
        }
    }
}

impl Solver<'_> {
    /// Ball `i`, its centre entering a pocket's circle at `t` in state `s`, drops into
    /// the nearest pocket's cup, onto the balls already resting there.
    fn drop_in(&mut self, i: usize, t: f64, s: &BallState) {
        let Some(&pocket) = self.pockets.iter().min_by(|a, b| {
            let (da, db) = (a.0.distance(s.pos), b.0.distance(s.pos));
            da.total_cmp(&db)
        }) else {
            return;
        };
        let drops = &self.trajectory.drops;
        let resting: Vec<glam::DVec3> = drops
            .iter()
            .flatten()
            .filter(|d| d.pocket() == pocket)
            .map(|d| d.rest())
            .collect();
        let d = Drop::new(t, s, pocket, &self.shot.params, &resting);
        self.trajectory.drops[i] = Some(d);
    }
}

/// The gap (m) opened between balls, or a ball and a cushion, pressed together without
/// approaching (far below the 1e-9 m the tests allow to overlap).
const RESTING_GAP: f64 = 1e-10;

/// Rounding can leave touching balls a hair inside each other: move both apart along the
/// line of centres to 2R + `gap`.
fn separate(a: &mut BallState, b: &mut BallState, r: f64, gap: f64) {
    let d = b.pos - a.pos;
    let len = d.length();
    let overlap = 2.0 * r + gap - len;
    if overlap > 0.0 && len > 0.0 {
        let push = d / len * (0.5 * overlap);
        a.pos -= push;
        b.pos += push;
    }
}
