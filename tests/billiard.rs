//! Billiard physics against closed forms, conservation laws and hard cases.

use glam::{DVec2, DVec3};
use proptest::prelude::*;
use turboray::billiard::drop::{Drop, CUP_DEPTH};
use turboray::billiard::{
    layouts, simulate, Ball, BallState, EventKind, Motion, Params, Shot, Strike, Table, Trajectory,
};

fn ball(id: &str, x: f64, y: f64) -> Ball {
    Ball {
        id: id.into(),
        color: [1.0, 1.0, 1.0],
        pos: DVec2::new(x, y),
    }
}

fn shot(balls: Vec<Ball>, speed: f64, angle: f64, a: f64, b: f64) -> Shot {
    Shot {
        table: Table::default(),
        params: Params::default(),
        balls,
        strike: Strike {
            ball: 0,
            speed,
            angle,
            a,
            b,
        },
    }
}

fn energy(states: &[BallState], p: &Params) -> f64 {
    states.iter().map(|s| s.energy(p)).sum()
}

/// Every ball just before event k: the states after k − 1 carried to event k's time.
fn states_before(tr: &Trajectory, k: usize) -> Vec<BallState> {
    let t = tr.events[k].t;
    tr.states_after(k - 1)
        .iter()
        .map(|s| turboray::billiard::motion::evolve(s, t - tr.events[k - 1].t, &tr.params))
        .collect()
}

#[test]
fn a_centre_strike_slides_rolls_and_stops_where_the_formulas_say() {
    let p = Params::default();
    let v = 0.5;
    let tr = simulate(&shot(vec![ball("cue", 0.6, 0.635)], v, 0.0, 0.0, 0.0)).unwrap();
    let kinds: Vec<_> = tr.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            EventKind::Strike,
            EventKind::SlidingRolling,
            EventKind::RollingStationary
        ]
    );
    let t1 = 2.0 * v / (7.0 * p.mu_slide * p.g);
    let t2 = t1 + 5.0 * v / (7.0 * p.mu_roll * p.g);
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    assert!(rel(tr.events[1].t, t1) < 1e-9);
    assert!(rel(tr.events[2].t, t2) < 1e-9);
    let at_t1 = tr.states_after(1)[0];
    assert!(rel(at_t1.vel.x, 5.0 * v / 7.0) < 1e-9);
    // Distance: sliding v t1 − ½ μs g t1², then rolling (5v/7)² / (2 μr g).
    let slide = v * t1 - 0.5 * p.mu_slide * p.g * t1 * t1;
    let roll = (5.0 * v / 7.0).powi(2) / (2.0 * p.mu_roll * p.g);
    let end = tr.state(0, t2 + 1.0);
    assert!(rel(end.pos.x - 0.6, slide + roll) < 1e-9, "{}", end.pos.x);
    assert_eq!(end.motion, Motion::Stationary);
    assert_eq!(end.pos.y, 0.635);
}

#[test]
fn stun_shot_transfers_the_speed_by_restitution() {
    let p = Params::default();
    // Close enough that the cue ball is still sliding without spin when it arrives: the
    // contact then sees v_c at impact, computed from the closed form.
    let tr = simulate(&shot(
        vec![
            ball("cue", 0.5, 0.6),
            ball("object", 0.5 + 2.0 * p.r + 0.01, 0.6),
        ],
        2.0,
        0.0,
        0.0,
        0.0,
    ))
    .unwrap();
    let k = tr
        .events
        .iter()
        .position(|e| e.kind == EventKind::BallBall)
        .unwrap();
    let before = states_before(&tr, k);
    let after = tr.states_after(k);
    let v = before[0].vel.x;
    // The cue ball has picked up a little forward roll on the way (sliding friction), so
    // friction at the contact is not zero; without it the split is exact:
    let e = p.e_ball;
    assert!((after[1].vel.x - (1.0 + e) * v / 2.0).abs() < 1e-3 * v);
    assert!((after[0].vel.x - (1.0 - e) * v / 2.0).abs() < 1e-3 * v);
}

#[test]
fn frozen_balls_pass_the_impulse_on() {
    let p = Params::default();
    let r = p.r;
    // Three balls in a touching line, the cue ball struck into them: a Newton's cradle.
    let balls = vec![
        ball("cue", 0.5, 0.6),
        ball("a", 0.5 + 2.0 * r, 0.6),
        ball("b", 0.5 + 4.0 * r, 0.6),
    ];
    // Touching at t = 0 needs a contact at once.
    let tr = simulate(&shot(balls, 1.0, 0.0, 0.0, 0.0)).unwrap();
    let first: Vec<_> = tr
        .events
        .iter()
        .filter(|e| e.kind == EventKind::BallBall)
        .take(2)
        .collect();
    assert_eq!(first[0].t, 0.0);
    assert_eq!(first[0].balls, [0, 1]);
    assert_eq!(first[1].t, 0.0);
    assert_eq!(first[1].balls, [1, 2]);
    // The far ball leaves fastest.
    let s = tr.states_after(tr.events.len() - 1);
    assert!(s[2].pos.x > s[1].pos.x && s[1].pos.x > s[0].pos.x);
    check_sound(&tr);
}

#[test]
fn rolling_square_into_a_cushion_comes_back_at_e_times_the_speed() {
    let p = Params::default();
    let t = Table::default();
    // b = 2/5: natural roll from the start.
    let tr = simulate(&shot(
        vec![ball("cue", t.length - 0.3, 0.6)],
        1.0,
        0.0,
        0.0,
        0.4,
    ))
    .unwrap();
    let k = tr
        .events
        .iter()
        .position(|e| matches!(e.kind, EventKind::BallCushion(_)))
        .unwrap();
    let before = states_before(&tr, k)[0];
    let after = tr.states_after(k)[0];
    assert_eq!(before.motion, Motion::Rolling);
    assert!((after.vel.x + p.e_cushion * before.vel.x).abs() <= 1e-15 * before.vel.x);
    assert!(after.pos.x <= t.length - p.r);
}

#[test]
fn a_ball_at_rest_stays_at_rest() {
    let tr = simulate(&shot(
        vec![ball("cue", 0.5, 0.5), ball("other", 2.0, 1.0)],
        1.0,
        180.0,
        0.0,
        0.0,
    ))
    .unwrap();
    for t in [0.0, 0.5, 1.0, 10.0, 100.0] {
        let s = tr.state(1, t);
        assert_eq!(s.pos, DVec2::new(2.0, 1.0));
        assert_eq!(s.motion, Motion::Stationary);
    }
    // A strike of speed 0 moves nothing.
    let still = simulate(&shot(vec![ball("cue", 0.5, 0.5)], 0.0, 0.0, 0.0, 0.0)).unwrap();
    assert_eq!(still.events.len(), 1);
    assert_eq!(still.state(0, 3.0).pos, DVec2::new(0.5, 0.5));
}

#[test]
fn the_break_is_sound_and_deterministic() {
    let s = shot(
        layouts::rack(&Table::default(), &Params::default()),
        8.0,
        0.3,
        0.0,
        0.1,
    );
    let a = simulate(&s).unwrap();
    let b = simulate(&s).unwrap();
    assert_eq!(a, b);
    check_sound(&a);
    // Every ball of the rack moved.
    let end = a.states(a.end_time());
    let moved = end
        .iter()
        .zip(&s.balls)
        .filter(|(e, b)| e.pos != b.pos)
        .count();
    assert!(moved >= 12, "{moved} balls moved");
    assert!(end.iter().all(|e| !e.motion.translates()));
}

/// Energy never grows across an event, ball–ball contacts conserve momentum, and no
/// two balls overlap nor does a ball leave the cushions, at the events and between them.
fn check_sound(tr: &Trajectory) {
    let p = &tr.params;
    let r = p.r;
    for k in 1..tr.events.len() {
        let before = states_before(tr, k);
        let after = tr.states_after(k);
        let (eb, ea) = (energy(&before, p), energy(&after, p));
        assert!(
            ea <= eb * (1.0 + 1e-12) + 1e-15,
            "energy grew at event {k} {:?}: {eb} -> {ea}",
            tr.events[k].kind
        );
        let e = &tr.events[k];
        if e.kind == EventKind::BallBall {
            let (i, j) = (e.balls[0], e.balls[1]);
            let pb = before[i].vel + before[j].vel;
            let pa = after[i].vel + after[j].vel;
            assert!(
                (pb - pa).length() <= 1e-12 * pb.length().max(1.0),
                "momentum at event {k}"
            );
        }
    }
    check_drops(tr);
    let end = tr.end_time();
    let mut times: Vec<f64> = tr.events.iter().map(|e| e.t).collect();
    let steps = 400;
    times.extend((0..=steps).map(|i| end * i as f64 / steps as f64));
    for w in tr.events.windows(2) {
        times.push(0.5 * (w[0].t + w[1].t));
    }
    for t in times {
        let s = tr.states(t);
        for (i, a) in s.iter().enumerate() {
            if a.motion == Motion::Pocketed {
                continue;
            }
            let inside = a.pos.x >= r - 1e-9
                && a.pos.x <= tr.table.length - r + 1e-9
                && a.pos.y >= r - 1e-9
                && a.pos.y <= tr.table.width - r + 1e-9;
            assert!(inside, "ball {i} through a cushion at {t}: {:?}", a.pos);
            for (j, b) in s.iter().enumerate().skip(i + 1) {
                if b.motion == Motion::Pocketed {
                    continue;
                }
                let gap = (a.pos - b.pos).length() - 2.0 * r;
                assert!(gap >= -1e-9, "balls {i} {j} overlap by {gap} at {t}");
            }
        }
    }
}

/// A ball dropping into a pocket touches neither the cloth round the hole, nor the cup's
/// wall or floor, nor a ball already at rest in the cup; balls at rest in a cup do not
/// overlap.
fn check_drops(tr: &Trajectory) {
    let r = tr.params.r;
    let eps = 1e-9;
    // In the order the balls went in.
    let mut drops: Vec<&Drop> = tr.drops.iter().flatten().collect();
    drops.sort_by(|a, b| a.t0.total_cmp(&b.t0));
    let pocketed = tr
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Pocket)
        .count();
    assert_eq!(drops.len(), pocketed, "a drop for every ball pocketed");
    for (i, d) in drops.iter().enumerate() {
        let (hole, radius) = d.pocket();
        // The balls that went into the same cup before.
        let resting: Vec<DVec3> = drops[..i]
            .iter()
            .filter(|o| o.pocket() == d.pocket())
            .map(|o| o.rest())
            .collect();
        for o in &resting {
            let gap = d.rest().distance(*o) - 2.0 * r;
            assert!(gap >= -eps, "balls at rest in a cup overlap by {gap}");
        }
        for k in 0..=200 {
            let tau = d.rest_after * k as f64 / 200.0;
            let c = d.centre(tau);
            let across = c.truncate().distance(hole);
            let cloth = if across >= radius {
                c.z.abs()
            } else {
                (radius - across).hypot(c.z)
            };
            assert!(cloth >= r - eps, "into the cloth at {tau}: {c}");
            if c.z <= 0.0 {
                assert!(
                    radius - across >= r - eps,
                    "into the cup's wall at {tau}: {c}"
                );
            }
            assert!(
                c.z - r >= -CUP_DEPTH - eps,
                "through the cup's floor at {tau}: {c}"
            );
            for o in &resting {
                let gap = c.distance(*o) - 2.0 * r;
                assert!(gap >= -eps, "through a ball at rest at {tau}: gap {gap}");
            }
        }
        // It stays where it came to rest.
        assert_eq!(d.centre(d.rest_after + 1.0), d.rest());
    }
}

fn random_table() -> impl Strategy<Value = Shot> {
    let p = Params::default();
    let t = Table::default();
    let r = p.r;
    (
        prop::collection::vec((r..t.length - r, r..t.width - r), 1..9),
        0.0..9.0f64,
        0.0..360.0f64,
        (-0.35..0.35f64, -0.35..0.35f64),
        any::<bool>(),
    )
        .prop_map(move |(spots, speed, angle, (a, b), pockets)| {
            // Keep balls that do not overlap the ones already placed.
            let mut balls: Vec<Ball> = Vec::new();
            for (x, y) in spots {
                let pos = DVec2::new(x, y);
                let clear = balls.iter().all(|o| (o.pos - pos).length() >= 2.0 * r);
                let pocketed = Table { pockets, ..t }
                    .pockets(&p)
                    .iter()
                    .any(|(c, rad)| (pos - *c).length() <= *rad);
                if clear && !pocketed {
                    balls.push(ball(&format!("b{}", balls.len()), x, y));
                }
            }
            if balls.is_empty() {
                balls.push(ball("cue", 0.5, 0.5));
            }
            let mut s = shot(balls, speed, angle, a, b);
            s.table.pockets = pockets;
            s
        })
}

/// `cases` tables a run, unless PROPTEST_CASES asks for another number.
fn tables(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(cases),
        ..ProptestConfig::default()
    }
}

proptest! {
    #![proptest_config(tables(1000))]
    #[test]
    fn random_shots_are_sound(s in random_table()) {
        let tr = simulate(&s).unwrap();
        check_sound(&tr);
        prop_assert_eq!(&tr, &simulate(&s).unwrap());
    }
}

/// Tables where balls touch: the rack (where it stands, or moved against a cushion) or a
/// frozen line of two to seven balls, and the cue ball anywhere clear of them.
fn random_cluster() -> impl Strategy<Value = Shot> {
    let p = Params::default();
    let t = Table::default();
    (
        0..3u8,
        (0.0..360.0f64, (0.3..2.2f64, 0.2..1.05f64), 2..8usize),
        (0.2..2.3f64, 0.1..1.15f64),
        (0.0..9.0f64, 0.0..360.0f64, -0.35..0.35f64, -0.35..0.35f64),
        any::<bool>(),
    )
        .prop_filter_map(
            "the cue ball or the line is not on the table",
            move |(kind, (heading, start, count), cue, (speed, angle, a, b), pockets)| {
                let table = Table { pockets, ..t };
                let mut balls = match kind {
                    1 => {
                        let mut balls = layouts::rack(&table, &p);
                        balls.truncate(1);
                        let d = DVec2::from_angle(heading.to_radians());
                        let start = DVec2::new(start.0, start.1);
                        balls.extend(layouts::frozen_line(start, d, count, &p));
                        balls
                    }
                    2 => layouts::rack_against_top(&table, &p),
                    _ => layouts::rack(&table, &p),
                };
                balls[0].pos = DVec2::new(cue.0, cue.1);
                let mut s = shot(balls, speed, angle, a, b);
                s.table = table;
                s.check().is_ok().then_some(s)
            },
        )
}

proptest! {
    #![proptest_config(tables(300))]
    /// Touching balls pushed by others come to rest in a bounded number of events (in
    /// 22 000 such shots the most was 4 339, the mean 72), soundly and the same each time.
    #[test]
    fn random_clusters_are_sound_and_settle(s in random_cluster()) {
        let tr = simulate(&s).unwrap();
        prop_assert!(tr.events.len() < 20_000, "{} events", tr.events.len());
        check_sound(&tr);
        prop_assert_eq!(&tr, &simulate(&s).unwrap());
    }
}

#[test]
fn a_ball_struck_along_a_cushion_runs_along_it() {
    let p = Params::default();
    // Touching the bottom cushion, struck parallel to it, with top and side spin.
    let tr = simulate(&shot(vec![ball("cue", 0.4, p.r)], 2.0, 0.0, 0.2, 0.3)).unwrap();
    let bottom = tr
        .events
        .iter()
        .filter(|e| e.kind == EventKind::BallCushion(turboray::billiard::collide::Cushion::Bottom))
        .count();
    assert_eq!(bottom, 0);
    for k in 0..=100 {
        let s = tr.state(0, tr.end_time() * k as f64 / 100.0);
        assert!(s.pos.y >= p.r - 1e-12, "{:?}", s.pos);
    }
    check_sound(&tr);
}

#[test]
fn a_fast_spinning_shot_found_by_the_proptest_stays_sound() {
    // A case the random tables found: after a run of ever closer contacts (a ball pushing
    // the one ahead) the two touched with a gap of rounding noise that opened and closed
    // again unseen, and came to overlap by 0.43 mm at 7.24 s.
    let mut s = shot(
        vec![
            ball("b0", 0.31370824638799755, 0.3657123007009069),
            ball("b1", 0.6794358024825332, 0.18165390648617197),
            ball("b2", 1.0547581540159994, 0.4880106554035863),
            ball("b3", 0.4256362720414824, 0.711352235964557),
        ],
        8.855414576559056,
        302.6261933467254,
        0.24964025189282843,
        -0.07591738821774975,
    );
    s.table.pockets = false;
    check_sound(&simulate(&s).unwrap());
}

/// Four balls frozen in a line towards a corner pocket, the cue ball behind them struck
/// along it with follow: the cue ball and the balls behind push the ones in front for
/// tenths of a second, which without a spacer is a bounce sequence without end.
fn frozen_line_into_a_corner(pockets: bool) -> Shot {
    let p = Params::default();
    let d = DVec2::new(-1.0, 1.0).normalize();
    let first = DVec2::new(2.4268629150101524, 0.11313708498984759);
    let mut balls = vec![ball("cue", 2.0227867449011, 0.5172132550989001)];
    for k in 0..4 {
        let c = first + d * (2.0 * p.r * k as f64);
        balls.push(ball(&format!("{}", k + 1), c.x, c.y));
    }
    let mut s = shot(balls, 4.0, -45.0, 0.0, 0.3);
    s.table.pockets = pockets;
    s
}

#[test]
fn a_ball_pushing_others_comes_to_rest_in_few_events() {
    // 238 events without pockets and 3 775 with them; 31 175 and 728 783 without a spacer:
    // the bound lies between, with room for changes elsewhere in the physics.
    for pockets in [false, true] {
        let tr = simulate(&frozen_line_into_a_corner(pockets)).unwrap();
        let n = tr.events.len();
        assert!(n < 10_000, "pockets {pockets}: {n} events");
        check_sound(&tr);
    }
}

#[test]
fn a_ball_pressed_into_a_dead_cushion_comes_to_rest_in_few_events() {
    // Follow into a cushion without bounce: the slip left after the contact drives the
    // ball back into it for as long as it slides. 557 events; 53 250 without a spacer.
    let mut s = shot(vec![ball("cue", 0.5, 0.3)], 2.0, -30.0, 0.0, 0.4);
    s.params.e_cushion = 0.0;
    let tr = simulate(&s).unwrap();
    let n = tr.events.len();
    assert!(n < 2_000, "{n} events");
    check_sound(&tr);
}

#[test]
fn a_ball_squeezed_along_a_frozen_line_settles_at_once() {
    // A case the random clusters found: the cue ball comes back after four cushions and
    // squeezes the line's second ball sideways, which presses the five behind it against
    // the last; a gap opened for one pair closed the next, and the seven met each other
    // 24 000 times at one instant, until a push took the balls in its way with it (40
    // events now; without the push, too many to simulate).
    let at = [
        (0.8827707613375821, 0.20310364458692973),
        (0.9181543662329735, 0.24798262635575816),
        (0.9535379711283649, 0.2928616081245866),
        (0.9889215760237563, 0.33774058989341504),
        (1.0243051809191477, 0.3826195716622435),
        (1.0596887858145392, 0.4274985534310719),
        (1.0950723907099305, 0.47237753519990033),
    ];
    let mut balls = vec![ball("cue", 0.4414679828579594, 0.5091957187878573)];
    for (k, (x, y)) in at.into_iter().enumerate() {
        balls.push(ball(&format!("l{k}"), x, y));
    }
    let mut s = shot(
        balls,
        3.5232266374989685,
        219.58664404217035,
        -0.3023328986672558,
        0.10255526723776132,
    );
    s.table.pockets = true;
    let tr = simulate(&s).unwrap();
    let n = tr.events.len();
    assert!(n < 1_000, "{n} events");
    check_sound(&tr);
}
