//! The event-based solver: from the strike on, repeatedly find the earliest next event
//! (a ball's state transition, a ball–cushion, ball–ball or pocket contact), move the balls
//! it involves there in closed form, resolve it, and predict again for those balls only;
//! the others keep their segments and predictions. Ties go to the first event in a fixed
//! order, so the same shot gives the same trajectory bit for bit.

use super::collide::{self, Cushion};
use super::detect::{self, Path};
use super::drop::Drop;
use super::motion::{evolve, settle, transition_time};
use super::spacer::{Layout, Moved};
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
    /// When each pair last collided, upper triangle as `pair`.
    last_contact: Vec<f64>,
    /// When and which cushion each ball last met.
    last_cushion: Vec<Option<(f64, Cushion)>>,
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
        last_contact: vec![f64::NEG_INFINITY; n * n],
        last_cushion: vec![None; n],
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
                let after = collide::cushion(&before, c, &self.shot.table, &p);
                // Pressed against the cushion without approaching, or back at once: a
                // spacer off it, as for two balls.
                let again =
                    self.last_cushion[i].is_some_and(|(t0, c0)| c0 == c && t - t0 < CONTACT_TIME);
                self.last_cushion[i] = Some((t, c));
                let pressing = after.vel == before.vel;
                let moved = if pressing || again {
                    let least = if pressing { RESTING_GAP } else { 0.0 };
                    let away = -c.normal();
                    self.layout(t, |pos| pos.off_cushion(i, away, least, SPACER))
                } else {
                    Vec::new()
                };
                self.record(t, EventKind::BallCushion(c), vec![i]);
                self.begin(i, t, after);
                self.place(t, &moved);
                for &(k, _) in &moved {
                    if k != i {
                        self.predict(k, t);
                    }
                }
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
                let (na, nb) = collide::ball_ball(&a, &b, &p);
                // A contact that is not approaching (one ball pressing on the other by
                // its acceleration) has no impulse to give; one that comes again at once
                // is a ball pushing another, each bounce slower than the last. Either
                // way the balls are set a spacer apart, as far as the room around them
                // allows, so that they meet again after a while, never through each other.
                let n = self.current.len();
                let again = t - self.last_contact[i * n + j] < CONTACT_TIME;
                self.last_contact[i * n + j] = t;
                let pressing = na.vel == a.vel && nb.vel == b.vel;
                let least = if pressing { RESTING_GAP } else { 0.0 };
                let gap = if pressing || again { SPACER } else { least };
                let moved = self.layout(t, |pos| pos.separate(i, j, least, gap));
                self.record(t, EventKind::BallBall, vec![i, j]);
                self.begin(i, t, na);
                self.begin(j, t, nb);
                self.place(t, &moved);
                self.predict(i, t);
                self.predict(j, t);
                for &(k, _) in &moved {
                    if k != i && k != j {
                        self.predict(k, t);
                    }
                }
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

/// A pair that meets again within this time (s) of its last collision is one ball
/// pushing the other: without a spacer each bounce would come sooner than the last, at
/// a slower speed, without end (inelastic collapse). About the time real balls touch.
const CONTACT_TIME: f64 = 2.5e-4;

/// The gap (m) set between a pushing pair: about how far real balls' surfaces give under
/// such a push (Hertz: half a micrometre for 0.2 N), so the balls next meet a
/// millisecond or so later instead of at once.
const SPACER: f64 = 1e-6;

/// The gap (m) always opened between balls, or a ball and a cushion, pressed together
/// without approaching (far below the 1e-9 m the tests allow to overlap).
const RESTING_GAP: f64 = 1e-10;

impl Solver<'_> {
    /// What `f` makes of where the balls are at `t` (the segments just begun included).
    fn layout(&self, t: f64, f: impl FnOnce(&Layout) -> Vec<Moved>) -> Vec<Moved> {
        let pos: Vec<Option<glam::DVec2>> = (0..self.current.len())
            .map(|k| {
                let s = self.state(k, t);
                (s.motion != Motion::Pocketed).then_some(s.pos)
            })
            .collect();
        f(&Layout {
            pos: &pos,
            r: self.shot.params.r,
            table: &self.shot.table,
        })
    }

    /// Balls moved by a spacer at `t` (for the event just recorded) go on from there; those
    /// the event has begun a segment for keep it, moved.
    fn place(&mut self, t: f64, moved: &[Moved]) {
        for &(k, pos) in moved {
            let mut s = self.state(k, t);
            s.pos = pos;
            if self.current[k].event == self.trajectory.events.len() - 1 {
                self.current[k].start = s;
                *self.trajectory.segments[k].last_mut().unwrap() = self.current[k];
            } else {
                self.begin(k, t, s);
            }
        }
    }
}
