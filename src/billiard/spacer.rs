//! Gaps opened between touching balls, or a ball and a cushion, so that contacts which
//! press without approaching (or come back at once) meet again after a while: a ball
//! moved pushes every ball it would touch on the way along with it, so that no gap
//! opened closes another into an overlap.

use super::collide::Cushion;
use super::Table;
use glam::DVec2;

/// Where the balls are at one instant (`None` for those out of play), and the geometry
/// they move in.
pub struct Layout<'a> {
    pub pos: &'a [Option<DVec2>],
    pub r: f64,
    pub table: &'a Table,
}

/// A ball moved to a new centre.
pub type Moved = (usize, DVec2);

impl Layout<'_> {
    /// Balls `a` and `b`, touching, moved apart along their line of centres: to `2R +
    /// least` whatever the room (rounding's overlaps and the smallest gap), and on to
    /// `2R + gap` as far as each side, pushing what it meets, has room. Gives every ball
    /// moved with its new centre.
    pub fn separate(&self, a: usize, b: usize, least: f64, gap: f64) -> Vec<Moved> {
        let (Some(pa), Some(pb)) = (self.pos[a], self.pos[b]) else {
            return Vec::new();
        };
        let d = pb - pa;
        let len = d.length();
        if len == 0.0 {
            return Vec::new();
        }
        let n = d / len;
        let forced = (2.0 * self.r + least - len).max(0.0);
        let total = (2.0 * self.r + gap - len).max(forced);
        if total == 0.0 {
            return Vec::new();
        }
        let (side_a, room_a) = self.pushed(a, -n, total, Some(b));
        let (side_b, room_b) = self.pushed(b, n, total, Some(a));
        let apart = side_a.iter().all(|k| !side_b.contains(k));
        let (room_a, room_b) = if apart { (room_a, room_b) } else { (0.0, 0.0) };
        // As far as the rooms allow, half each where both can; what they cannot give of
        // the forced part is split between the two balls alone.
        let mut sa = (0.5 * total).min(room_a);
        let sb = (total - sa).min(room_b);
        sa = (total - sb).min(room_a);
        let short = (forced - sa - sb).max(0.0);
        let mut moved = Vec::new();
        for (side, s, dir) in [(&side_a, sa, -n), (&side_b, sb, n)] {
            if s > 0.0 && apart {
                moved.extend(side.iter().map(|&k| (k, self.pos[k].unwrap() + dir * s)));
            }
        }
        for (k, dir) in [(a, -n), (b, n)] {
            if short > 0.0 {
                match moved.iter_mut().find(|(m, _)| *m == k) {
                    Some((_, p)) => *p += dir * (0.5 * short),
                    None => moved.push((k, self.pos[k].unwrap() + dir * (0.5 * short))),
                }
            }
        }
        moved
    }

    /// Ball `k` moved `gap` off a cushion along its inward normal `dir`, pushing what it
    /// meets, as far as there is room, but at least `least`.
    pub fn off_cushion(&self, k: usize, dir: DVec2, least: f64, gap: f64) -> Vec<Moved> {
        let (side, room) = self.pushed(k, dir, gap, None);
        let s = gap.min(room);
        if s >= least {
            if s == 0.0 {
                return Vec::new();
            }
            return side
                .iter()
                .filter_map(|&m| Some((m, self.pos[m]? + dir * s)))
                .collect();
        }
        self.pos[k]
            .map(|p| vec![(k, p + dir * least)])
            .unwrap_or_default()
    }

    /// The balls that move when ball `k` moves up to `s` along unit `dir`: it and, in turn,
    /// every ball one of them would touch on the way; and how far they can go together
    /// before one of them touches a ball outside them or a cushion. A push that comes
    /// round to `not` has no room.
    fn pushed(&self, k: usize, dir: DVec2, s: f64, not: Option<usize>) -> (Vec<usize>, f64) {
        let mut side = vec![k];
        let mut at = 0;
        while at < side.len() {
            let p = self.pos[side[at]].unwrap();
            at += 1;
            for (o, q) in self.pos.iter().enumerate() {
                let Some(q) = *q else { continue };
                if side.contains(&o) || self.reach(p, dir, q) > s {
                    continue;
                }
                if Some(o) == not {
                    return (side, 0.0);
                }
                side.push(o);
            }
        }
        let mut room = f64::INFINITY;
        for &m in &side {
            let p = self.pos[m].unwrap();
            room = room.min(self.to_cushion(p, dir));
            for (o, q) in self.pos.iter().enumerate() {
                if let Some(q) = *q {
                    if !side.contains(&o) {
                        room = room.min(self.reach(p, dir, q));
                    }
                }
            }
        }
        (side, room.max(0.0))
    }

    /// How far a ball at `p` moves along unit `dir` before it touches the one at `q`
    /// (at once if they touch or overlap and it moves towards it; infinite if never).
    fn reach(&self, p: DVec2, dir: DVec2, q: DVec2) -> f64 {
        // |p − q + s·dir| = 2R at its smallest s ≥ 0, moving towards q.
        let w = p - q;
        let wd = w.dot(dir);
        if wd >= 0.0 {
            return f64::INFINITY;
        }
        let disc = wd * wd - (w.length_squared() - 4.0 * self.r * self.r);
        if disc < 0.0 {
            return f64::INFINITY;
        }
        (-wd - disc.sqrt()).max(0.0)
    }

    /// How far a ball at `p` moves along unit `dir` before its centre reaches a cushion's
    /// contact line.
    fn to_cushion(&self, p: DVec2, dir: DVec2) -> f64 {
        let mut room = f64::INFINITY;
        for c in Cushion::ALL {
            let towards = dir.dot(c.normal());
            if towards > 0.0 {
                let (axis, line) = c.contact_line(self.table, self.r);
                room = room.min((line - p[axis]) * c.normal()[axis] / towards);
            }
        }
        room
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.028575;

    /// The least gap between any two balls in play.
    fn least_gap(pos: &[Option<DVec2>]) -> f64 {
        let mut least = f64::INFINITY;
        for (i, a) in pos.iter().enumerate() {
            for b in &pos[i + 1..] {
                if let (Some(a), Some(b)) = (a, b) {
                    least = least.min(a.distance(*b) - 2.0 * R);
                }
            }
        }
        least
    }

    fn gap(pos: &[Option<DVec2>], i: usize, j: usize) -> f64 {
        pos[i].unwrap().distance(pos[j].unwrap()) - 2.0 * R
    }

    /// How many balls `f` moves in `table` from `pos`, and where all then are.
    fn after(
        table: &Table,
        mut pos: Vec<Option<DVec2>>,
        f: impl FnOnce(&Layout) -> Vec<Moved>,
    ) -> (usize, Vec<Option<DVec2>>) {
        let moved = f(&Layout {
            pos: &pos,
            r: R,
            table,
        });
        for &(k, p) in &moved {
            pos[k] = Some(p);
        }
        (moved.len(), pos)
    }

    /// Five balls touching in a line along x, from x0.
    fn line(x0: f64) -> Vec<Option<DVec2>> {
        (0..5)
            .map(|k| Some(DVec2::new(x0 + 2.0 * R * k as f64, 0.5)))
            .collect()
    }

    #[test]
    fn a_gap_in_a_line_pushes_each_side_as_a_block() {
        let (n, pos) = after(&Table::default(), line(1.0), |l| {
            l.separate(2, 3, 0.0, 1e-6)
        });
        assert_eq!(n, 5);
        assert!(
            (gap(&pos, 2, 3) - 1e-6).abs() < 1e-12,
            "gap {}",
            gap(&pos, 2, 3)
        );
        assert!(least_gap(&pos) >= -1e-12, "overlap {}", least_gap(&pos));
    }

    #[test]
    fn a_line_against_a_cushion_opens_the_gap_on_its_free_side() {
        // The first ball on the left cushion's contact line.
        let (_, pos) = after(&Table::default(), line(R), |l| l.separate(1, 2, 0.0, 1e-6));
        assert_eq!(pos[0].unwrap().x, R);
        assert!(
            (gap(&pos, 1, 2) - 1e-6).abs() < 1e-12,
            "gap {}",
            gap(&pos, 1, 2)
        );
        assert!(least_gap(&pos) >= -1e-12);
    }

    #[test]
    fn a_line_between_cushions_moves_only_by_the_least_gap() {
        // Exactly five balls wide.
        let table = Table {
            length: 10.0 * R,
            ..Table::default()
        };
        assert!(table.check(&crate::billiard::Params::default()).is_ok());
        let (_, pos) = after(&table, line(R), |l| l.separate(1, 2, 1e-10, 1e-6));
        assert!(
            (gap(&pos, 1, 2) - 1e-10).abs() < 1e-15,
            "gap {}",
            gap(&pos, 1, 2)
        );
    }

    #[test]
    fn a_ball_pushed_off_a_cushion_takes_the_balls_in_its_way() {
        let (n, pos) = after(&Table::default(), line(R), |l| {
            l.off_cushion(0, DVec2::X, 1e-10, 1e-6)
        });
        assert_eq!(n, 5);
        assert!((pos[0].unwrap().x - R - 1e-6).abs() < 1e-12);
        assert!(least_gap(&pos) >= -1e-12);
    }

    #[test]
    fn balls_out_of_play_and_far_away_stay() {
        let mut pos = line(1.0);
        pos[4] = None;
        pos.push(Some(DVec2::new(2.0, 1.0)));
        let far = pos[5];
        let (n, after) = after(&Table::default(), pos, |l| l.separate(0, 1, 0.0, 1e-6));
        assert_eq!(n, 4);
        assert_eq!(after[4], None);
        assert_eq!(after[5], far);
    }
}
