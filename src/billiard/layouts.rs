//! Tables to start from: the thesis's four balls, and the fifteen-ball rack for a break.

use super::{Ball, Params, Table};
use glam::DVec2;

/// Pool colours, in the order balls are added.
pub const PALETTE: [[f64; 3]; 8] = [
    [0.85, 0.05, 0.05],
    [0.45, 0.08, 0.6],
    [0.95, 0.75, 0.05],
    [0.05, 0.2, 0.75],
    [0.95, 0.45, 0.05],
    [0.05, 0.5, 0.15],
    [0.45, 0.12, 0.05],
    [0.08, 0.08, 0.08],
];

/// The cue ball's colour.
pub const CUE: [f64; 3] = [0.95, 0.95, 0.9];

fn ball(id: &str, color: [f64; 3], pos: DVec2) -> Ball {
    Ball {
        id: id.into(),
        color,
        pos,
    }
}

/// The thesis's opening table: four balls, the cue ball on the head string.
pub fn four_balls(t: &Table) -> Vec<Ball> {
    let at = |x: f64, y: f64| DVec2::new(x * t.length, y * t.width);
    vec![
        ball("cue", CUE, at(0.25, 0.5)),
        ball("red", PALETTE[0], at(0.7, 0.5)),
        ball("purple", PALETTE[1], at(0.75, 0.42)),
        ball("yellow", PALETTE[2], at(0.78, 0.6)),
    ]
}

/// The cue ball on the head string and fifteen balls frozen in a triangle, its apex on
/// the foot spot.
pub fn rack(t: &Table, p: &Params) -> Vec<Ball> {
    let r = p.r;
    let mut balls = vec![ball("cue", CUE, DVec2::new(0.25 * t.length, 0.5 * t.width))];
    let dx = 3.0f64.sqrt() * r;
    for row in 0..5 {
        for k in 0..=row {
            let x = 0.75 * t.length + row as f64 * dx;
            let y = 0.5 * t.width + (k as f64 - 0.5 * row as f64) * 2.0 * r;
            let n = balls.len();
            balls.push(ball(&n.to_string(), PALETTE[(n - 1) % 8], DVec2::new(x, y)));
        }
    }
    balls
}

/// The rack of [`rack`] moved across the table until its outer row touches the top
/// cushion (the cue ball where it was).
pub fn rack_against_top(t: &Table, p: &Params) -> Vec<Ball> {
    let mut balls = rack(t, p);
    let top = balls.iter().map(|b| b.pos.y).fold(0.0, f64::max);
    for b in balls.iter_mut().skip(1) {
        b.pos.y += t.width - p.r - top;
    }
    balls
}

/// `count` balls frozen in a line from `start` along unit `dir`, called l0, l1, …
pub fn frozen_line(start: DVec2, dir: DVec2, count: usize, p: &Params) -> Vec<Ball> {
    (0..count)
        .map(|k| {
            let pos = start + dir * (2.0 * p.r * k as f64);
            ball(&format!("l{k}"), PALETTE[k % 8], pos)
        })
        .collect()
}
