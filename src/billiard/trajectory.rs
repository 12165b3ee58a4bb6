//! A simulated shot: every ball's piecewise closed-form motion (one segment per state it
//! went through) and the events that separate the segments.

use super::collide::Cushion;
use super::drop::Drop;
use super::motion::evolve;
use super::{BallState, Motion, Params, Table};
use glam::{DQuat, DVec3};

/// What happened at an event.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EventKind {
    Strike,
    BallBall,
    BallCushion(Cushion),
    SlidingRolling,
    RollingSpinning,
    RollingStationary,
    SpinningStationary,
    Pocket,
}

impl EventKind {
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Strike => "strike",
            EventKind::BallBall => "ball_ball",
            EventKind::BallCushion(_) => "ball_cushion",
            EventKind::SlidingRolling => "sliding_rolling",
            EventKind::RollingSpinning => "rolling_spinning",
            EventKind::RollingStationary => "rolling_stationary",
            EventKind::SpinningStationary => "spinning_stationary",
            EventKind::Pocket => "pocket",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub t: f64,
    pub kind: EventKind,
    /// Indices of the balls involved (one, or two for ball–ball).
    pub balls: Vec<usize>,
}

/// A ball's motion from `t0` on, until the ball's next segment.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub start: BallState,
    /// The index of the event that started it.
    pub event: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub table: Table,
    pub params: Params,
    /// Per ball, its segments in time order (the first starts at 0).
    pub segments: Vec<Vec<Segment>>,
    pub events: Vec<Event>,
    /// Per ball, its drop into a pocket, if it went into one.
    pub drops: Vec<Option<Drop>>,
}

/// Orientation is integrated in steps of at most this (s).
const ORIENTATION_STEP: f64 = 1e-3;

impl Trajectory {
    pub fn ball_count(&self) -> usize {
        self.segments.len()
    }

    /// When the last ball came to rest (the last event).
    pub fn end_time(&self) -> f64 {
        self.events.last().map_or(0.0, |e| e.t)
    }

    fn segment(&self, ball: usize, t: f64) -> &Segment {
        let segs = &self.segments[ball];
        let i = segs.partition_point(|s| s.t0 <= t);
        &segs[i.saturating_sub(1)]
    }

    /// Ball `ball` at time `t` (after every event at `t`).
    pub fn state(&self, ball: usize, t: f64) -> BallState {
        let s = self.segment(ball, t);
        evolve(&s.start, t - s.t0, &self.params)
    }

    /// Ball `ball`'s centre at time `t`, over the cloth or dropping into a pocket.
    pub fn centre(&self, ball: usize, t: f64) -> DVec3 {
        let s = self.segment(ball, t);
        match &self.drops[ball] {
            Some(d) if s.start.motion == Motion::Pocketed => d.centre(t - d.t0),
            _ => evolve(&s.start, t - s.t0, &self.params)
                .pos
                .extend(self.params.r),
        }
    }

    pub fn states(&self, t: f64) -> Vec<BallState> {
        (0..self.ball_count()).map(|b| self.state(b, t)).collect()
    }

    /// Every ball just after event `k` (when several events share a time, after `k` but
    /// before the next).
    pub fn states_after(&self, k: usize) -> Vec<BallState> {
        let t = self.events[k].t;
        self.segments
            .iter()
            .map(|segs| {
                let i = segs.partition_point(|s| s.event <= k);
                let s = &segs[i.saturating_sub(1)];
                evolve(&s.start, t - s.t0, &self.params)
            })
            .collect()
    }

    /// The ball's orientation at `t` (object to world, starting from the identity at 0).
    pub fn orientation(&self, ball: usize, t: f64) -> DQuat {
        self.rotate(ball, DQuat::IDENTITY, 0.0, t)
    }

    /// Orientation `q` at `from` carried to `to` ≥ `from`, integrated from the angular
    /// velocity by the exponential map at each step's midpoint (exact while the axis is
    /// fixed, as in rolling, where the angle grows by the mean of a linear speed).
    pub fn rotate(&self, ball: usize, mut q: DQuat, from: f64, to: f64) -> DQuat {
        let segs = &self.segments[ball];
        let mut now = from;
        while now < to {
            let i = segs.partition_point(|s| s.t0 <= now);
            let seg = &segs[i.saturating_sub(1)];
            let seg_end = segs.get(i).map_or(f64::INFINITY, |s| s.t0);
            if let Some(d) = self.drops[ball]
                .as_ref()
                .filter(|_| seg.start.motion == Motion::Pocketed)
            {
                // About one axis, so exactly.
                let end = to.min(seg_end);
                let turn = d.turned(end - d.t0) - d.turned(now - d.t0);
                q = (rotation(d.axis() * turn) * q).normalize();
                now = end;
                continue;
            }
            let end = to.min(seg_end).min(now + ORIENTATION_STEP);
            let mid = 0.5 * (now + end);
            let w = evolve(&seg.start, mid - seg.t0, &self.params).omega;
            q = (rotation(w * (end - now)) * q).normalize();
            now = end;
        }
        q
    }
}

/// The rotation by the vector `v` (axis v/|v|, angle |v|).
pub fn rotation(v: DVec3) -> DQuat {
    let a = v.length();
    if a == 0.0 {
        DQuat::IDENTITY
    } else {
        DQuat::from_axis_angle(v / a, a)
    }
}
