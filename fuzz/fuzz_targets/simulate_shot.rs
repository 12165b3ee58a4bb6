//! Any table, balls (often frozen against each other) and strike either is refused as a
//! bad shot or comes to rest soundly: energy never grows across an event, no two balls
//! overlap and no ball crosses a cushion at any event, and never "too many events".
#![no_main]
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;
use turboray::billiard::motion::evolve;
use turboray::billiard::{simulate, Ball, Motion, Params, Shot, SimError, Strike, Table};

/// A number in [lo, hi] from the fuzzer's bytes.
fn num(u: &mut Unstructured, lo: f64, hi: f64) -> Result<f64> {
    let k = u.int_in_range(0..=u32::MAX)?;
    Ok(lo + (hi - lo) * (k as f64 / u32::MAX as f64))
}

fn shot(u: &mut Unstructured) -> Result<Shot> {
    let mut p = Params::default();
    if u.ratio(1, 4)? {
        p.e_ball = num(u, 0.0, 1.0)?;
        p.e_cushion = num(u, 0.0, 1.0)?;
        p.mu_ball = num(u, 0.0, 0.5)?;
        p.mu_cushion = num(u, 0.0, 0.5)?;
    }
    let table = Table {
        pockets: u.arbitrary()?,
        ..Table::default()
    };
    let r = p.r;
    let n = u.int_in_range(1..=16)?;
    let mut balls: Vec<Ball> = Vec::new();
    for i in 0..n {
        // Half the balls are frozen against one placed before them.
        let pos = match balls.len() {
            k if k > 0 && u.arbitrary::<bool>()? => {
                let j = u.int_in_range(0..=k - 1)?;
                let a = num(u, 0.0, std::f64::consts::TAU)?;
                balls[j].pos + glam::DVec2::from_angle(a) * (2.0 * r)
            }
            _ => glam::DVec2::new(num(u, r, table.length - r)?, num(u, r, table.width - r)?),
        };
        balls.push(Ball {
            id: format!("b{i}"),
            color: [1.0; 3],
            pos,
        });
    }
    let strike = Strike {
        ball: u.int_in_range(0..=n - 1)?,
        speed: num(u, 0.0, 12.0)?,
        angle: num(u, 0.0, 360.0)?,
        a: num(u, -0.35, 0.35)?,
        b: num(u, -0.35, 0.35)?,
    };
    Ok(Shot {
        table,
        params: p,
        balls,
        strike,
    })
}

fuzz_target!(|data: &[u8]| {
    let Ok(s) = shot(&mut Unstructured::new(data)) else {
        return;
    };
    let tr = match simulate(&s) {
        Ok(tr) => tr,
        Err(SimError::BadShot(_)) => return,
        Err(e) => panic!("{e}"),
    };
    let p = &tr.params;
    for k in 1..tr.events.len() {
        let dt = tr.events[k].t - tr.events[k - 1].t;
        let before: Vec<_> = tr
            .states_after(k - 1)
            .iter()
            .map(|b| evolve(b, dt, p))
            .collect();
        let after = tr.states_after(k);
        let energy =
            |v: &[turboray::billiard::BallState]| v.iter().map(|b| b.energy(p)).sum::<f64>();
        let (eb, ea) = (energy(&before), energy(&after));
        assert!(
            ea <= eb * (1.0 + 1e-12) + 1e-15,
            "energy grew at event {k}: {eb} -> {ea}"
        );
        for (i, a) in after.iter().enumerate() {
            if a.motion == Motion::Pocketed {
                continue;
            }
            let inside = a.pos.x >= p.r - 1e-9
                && a.pos.x <= tr.table.length - p.r + 1e-9
                && a.pos.y >= p.r - 1e-9
                && a.pos.y <= tr.table.width - p.r + 1e-9;
            assert!(inside, "ball {i} through a cushion at event {k}");
            for (j, b) in after.iter().enumerate().skip(i + 1) {
                if b.motion != Motion::Pocketed {
                    let gap = a.pos.distance(b.pos) - 2.0 * p.r;
                    assert!(gap >= -1e-9, "balls {i} {j} overlap by {gap} at event {k}");
                }
            }
        }
    }
});
