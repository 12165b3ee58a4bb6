//! Where a render's time goes (`RenderJob::time_phases`): each worker reads the
//! time-stamp counter whenever its work changes kind and adds the ticks since the last
//! change to the kind it leaves. The leaf tests of BVH queries are timed inside the walk
//! and moved from traversal to intersection. Reading the clock costs about as much as a
//! small phase, so that cost, measured once, is taken off each phase per entry into it.
//! An untimed render pays one predictable branch per change of phase.

use crate::timing::{take_leaf_ticks, ticks};
use std::cell::Cell;
use std::sync::OnceLock;

/// The kinds of work a render's time is split into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// A pixel's camera samples (film, lens, time) and its camera rays.
    CameraSampling,
    /// At surface hits: points on the lights (with their directions and shading terms),
    /// perturbed glossy and translucent directions.
    SurfaceSampling,
    /// Walking the search structures (nodes, moving objects' boxes, light shapes,
    /// occluder lists gathered from the tree).
    Traversal,
    /// Ray-primitive tests (BVH and kd-tree leaves, occluder lists, every primitive
    /// without a structure).
    Intersection,
    /// The rest: hit records, materials, textures, adding up colours, the film.
    Shading,
}

impl Phase {
    pub const ALL: [Phase; 5] = [
        Phase::CameraSampling,
        Phase::SurfaceSampling,
        Phase::Traversal,
        Phase::Intersection,
        Phase::Shading,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Phase::CameraSampling => "camera sampling",
            Phase::SurfaceSampling => "surface sampling",
            Phase::Traversal => "traversal",
            Phase::Intersection => "intersection",
            Phase::Shading => "shading",
        }
    }
}

/// Ticks per phase, summed over a render's workers (indexed as [`Phase::ALL`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PhaseTimes {
    pub ticks: [u64; 5],
}

impl PhaseTimes {
    /// Each phase's share of the whole (zeros when nothing was timed).
    pub fn fractions(&self) -> [f64; 5] {
        let all: u64 = self.ticks.iter().sum();
        self.ticks
            .map(|t| if all == 0 { 0.0 } else { t as f64 / all as f64 })
    }

    pub fn of(&self, p: Phase) -> u64 {
        self.ticks[p as usize]
    }
}

impl std::ops::AddAssign for PhaseTimes {
    fn add_assign(&mut self, o: PhaseTimes) {
        for (a, b) in self.ticks.iter_mut().zip(o.ticks) {
            *a += b;
        }
    }
}

/// One worker's clock. Cells, so that the integrator's closures can all switch it.
pub struct PhaseClock {
    on: bool,
    current: Cell<Phase>,
    since: Cell<u64>,
    times: Cell<PhaseTimes>,
    /// Entries into each phase.
    entries: Cell<[u64; 5]>,
}

/// Ticks one change of phase costs on this machine (the least of a few timed runs of
/// many changes between two phases, so interruptions do not count).
fn switch_cost() -> u64 {
    static COST: OnceLock<u64> = OnceLock::new();
    *COST.get_or_init(|| {
        const N: u64 = 4096;
        (0..5)
            .map(|_| {
                let c = PhaseClock::raw(true);
                let t0 = ticks();
                for k in 0..N {
                    c.enter(if k % 2 == 0 {
                        Phase::Traversal
                    } else {
                        Phase::Shading
                    });
                }
                ticks().wrapping_sub(t0) / N
            })
            .min()
            .unwrap_or(0)
    })
}

impl PhaseClock {
    /// A clock that runs when `on` (in [`Phase::Shading`] from now), else does nothing.
    pub fn new(on: bool) -> PhaseClock {
        if on {
            switch_cost();
        }
        PhaseClock::raw(on)
    }

    fn raw(on: bool) -> PhaseClock {
        PhaseClock {
            on,
            current: Cell::new(Phase::Shading),
            since: Cell::new(if on { ticks() } else { 0 }),
            times: Cell::new(PhaseTimes::default()),
            entries: Cell::new([0; 5]),
        }
    }

    /// From now on the time is `p`'s.
    #[inline(always)]
    pub fn enter(&self, p: Phase) {
        if self.on {
            self.switch(p);
        }
    }

    #[inline(never)]
    fn switch(&self, p: Phase) {
        let now = ticks();
        let mut t = self.times.get();
        let left = self.current.replace(p);
        t.ticks[left as usize] += now.wrapping_sub(self.since.replace(now));
        let mut e = self.entries.get();
        e[p as usize] += 1;
        self.entries.set(e);
        if left == Phase::Traversal {
            // The leaf tests of the queries just made were part of that time.
            let leaves = take_leaf_ticks().min(t.ticks[Phase::Traversal as usize]);
            t.ticks[Phase::Traversal as usize] -= leaves;
            t.ticks[Phase::Intersection as usize] += leaves;
        }
        self.times.set(t);
    }

    /// The times so far, the current phase's included, less the cost of reading the
    /// clock on entering each phase.
    pub fn times(&self) -> PhaseTimes {
        if !self.on {
            return PhaseTimes::default();
        }
        self.switch(self.current.get());
        let (mut t, e, cost) = (self.times.get(), self.entries.get(), switch_cost());
        for (ticks, entries) in t.ticks.iter_mut().zip(e) {
            *ticks -= (entries * cost).min(*ticks);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Busy for at least `ms` milliseconds; returns the seconds it took (more when the
    /// thread was descheduled, as a loaded test machine does).
    fn spin(ms: u64) -> f64 {
        let t = std::time::Instant::now();
        while t.elapsed().as_millis() < ms as u128 {
            std::hint::black_box(0);
        }
        t.elapsed().as_secs_f64()
    }

    #[test]
    fn time_goes_to_the_phase_it_was_spent_in() {
        let c = PhaseClock::new(true);
        c.enter(Phase::SurfaceSampling);
        let a = spin(30);
        c.enter(Phase::Shading);
        let b = spin(10);
        let f = c.times().fractions();
        let want = a / (a + b);
        assert!(
            (f[Phase::SurfaceSampling as usize] - want).abs() < 0.1,
            "{f:?} against {want}"
        );
        assert!(
            (f[Phase::Shading as usize] - (1.0 - want)).abs() < 0.1,
            "{f:?}"
        );
        assert!((f.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn leaf_ticks_move_from_traversal_to_intersection() {
        let c = PhaseClock::new(true);
        take_leaf_ticks();
        c.enter(Phase::Traversal);
        let a = spin(20);
        let t0 = ticks();
        let b = spin(20);
        crate::timing::add_leaf_ticks_since(t0);
        c.enter(Phase::Shading);
        let t = c.times();
        let (trav, int) = (t.of(Phase::Traversal), t.of(Phase::Intersection));
        let want = b / (a + b);
        assert!(
            int > 0 && (int as f64 / (trav + int) as f64 - want).abs() < 0.1,
            "{t:?} against {want}"
        );
    }

    #[test]
    fn an_idle_clock_counts_nothing() {
        let c = PhaseClock::new(false);
        c.enter(Phase::Traversal);
        spin(2);
        c.enter(Phase::Shading);
        assert_eq!(c.times(), PhaseTimes::default());
    }
}
