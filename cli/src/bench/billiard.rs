//! `turboray bench billiard`: how long the physics takes to bring a break to rest, what a
//! frame of the table view costs to draw and send, and how soon the render dialog shows a
//! moment.

use crate::game::table_view::TableView;
use crate::studio::preview::ColorMode;
use crate::Failure;
use ratatui::backend::CrosstermBackend;
use std::time::Instant;
use turboray::billiard::export::{moment_ray, room_ray, Moment, Preset};
use turboray::billiard::{layouts, simulate, Motion, Params, Shot, Strike, Table};
use turboray::render::{RenderJob, Renderer};

/// A terminal that counts the bytes written to it.
#[derive(Clone, Default)]
struct Counted(std::rc::Rc<std::cell::Cell<usize>>);

impl std::io::Write for Counted {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.set(self.0.get() + b.len());
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The median of `runs` timings of `f` (ms).
fn time_ms(runs: usize, mut f: impl FnMut()) -> f64 {
    median(
        (0..runs)
            .map(|_| {
                let t = Instant::now();
                f();
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
}

fn break_shot() -> Shot {
    let table = Table::default();
    let params = Params::default();
    Shot {
        balls: layouts::rack(&table, &params),
        table,
        params,
        strike: Strike {
            ball: 0,
            speed: 8.0,
            angle: 0.2,
            a: 0.0,
            b: 0.1,
        },
    }
}

pub fn run(threads: usize) -> Result<String, Failure> {
    let mut out = String::from("| what | median | runs | notes |\n|---|---:|---:|---|\n");
    // Physics: the 16-ball break to rest, and the thesis's four-ball opening.
    let shot = break_shot();
    let tr = simulate(&shot).map_err(|e| Failure::failed(e.to_string()))?;
    let ms = time_ms(200, || {
        std::hint::black_box(simulate(std::hint::black_box(&shot)).ok());
    });
    let ends = tr.states(tr.end_time());
    let moved = ends
        .iter()
        .zip(&shot.balls)
        .filter(|(s, b)| s.pos != b.pos)
        .count();
    out += &format!(
        "| 16-ball break to rest (8 m/s) | {ms:.3} ms | 200 | {} events, {} of 16 balls moved, at rest after {:.2} s |\n",
        tr.events.len(),
        moved,
        tr.end_time()
    );
    let four = Shot {
        balls: layouts::four_balls(&shot.table),
        strike: Strike {
            speed: 3.0,
            angle: 0.0,
            ..shot.strike
        },
        ..shot.clone()
    };
    let tr4 = simulate(&four).map_err(|e| Failure::failed(e.to_string()))?;
    let ms = time_ms(1000, || {
        std::hint::black_box(simulate(std::hint::black_box(&four)).ok());
    });
    out += &format!(
        "| four-ball opening shot (3 m/s) | {ms:.3} ms | 1000 | {} events |\n",
        tr4.events.len()
    );
    // Touching balls pushed about: how many events they take to come to rest.
    let tables = touching_tables(2000);
    let t = Instant::now();
    let mut counts = Vec::with_capacity(tables.len());
    for s in &tables {
        let tr = simulate(s).map_err(|e| Failure::failed(e.to_string()))?;
        counts.push(tr.events.len());
    }
    let each = t.elapsed().as_secs_f64() * 1e3 / tables.len() as f64;
    let mean = counts.iter().sum::<usize>() as f64 / counts.len() as f64;
    counts.sort_unstable();
    out += &format!(
        "| touching tables to rest (rack, rack on a cushion, frozen lines; cue ball and strike at random) | {each:.3} ms a table | {} | events: mean {mean:.0}, median {}, worst {} |\n",
        tables.len(),
        counts[counts.len() / 2],
        counts[counts.len() - 1],
    );
    // The table view: a frame of playback drawn into the terminal's buffer and the bytes
    // ratatui sends for it (only changed cells), at two terminal sizes.
    for (w, h) in [(120u16, 40u16), (200, 60)] {
        let sent = Counted::default();
        let mut term = ratatui::Terminal::with_options(
            CrosstermBackend::new(sent.clone()),
            ratatui::TerminalOptions {
                viewport: ratatui::Viewport::Fixed(ratatui::layout::Rect::new(0, 0, w, h)),
            },
        )
        .map_err(|e| Failure::failed(e.to_string()))?;
        let frames = 60;
        let mut times = Vec::new();
        let mut bytes = Vec::new();
        for k in 0..frames {
            let t = tr.end_time() * 0.3 * k as f64 / frames as f64;
            let balls: Vec<_> = (0..tr.ball_count())
                .map(|i| {
                    let s = tr.state(i, t);
                    (s.pos, shot.balls[i].color, s.motion != Motion::Pocketed)
                })
                .collect();
            let before = sent.0.get();
            let start = Instant::now();
            term.draw(|f| {
                let view = TableView {
                    table: &shot.table,
                    params: &shot.params,
                    balls: &balls,
                    aim: None,
                    selected: None,
                    mode: ColorMode::TrueColor,
                };
                f.render_widget(view, f.area());
            })
            .map_err(|e| Failure::failed(e.to_string()))?;
            times.push(start.elapsed().as_secs_f64() * 1e3);
            // The first frame paints everything; playback frames send what moved.
            if k > 0 {
                bytes.push((sent.0.get() - before) as f64);
            }
        }
        let b = median(bytes);
        out += &format!(
            "| table view frame, {w}×{h} cells, truecolor | {:.3} ms | {frames} | {:.0} bytes a playback frame: {:.0} kB/s at 30 frames/s |\n",
            median(times),
            b,
            b * 30.0 / 1e3
        );
    }
    // The render dialog: a moment of the break through the same path as the game (export,
    // parse, build, one pass at the preview's size of a 120×40 terminal).
    let room = room_ray(&shot.table, &shot.params);
    let (pw, ph) = crate::studio::preview::fit(800, 500, 58, 31);
    let moment = Moment {
        time: 0.25,
        shutter: 0.1,
        camera: Preset::End.camera(&shot.table),
        width: pw,
        height: ph,
        aa: false,
        motion_samples: 16,
        mask: false,
        five_d: 0,
        ramp: 0.0,
    };
    let mut renderer = Renderer::new(threads).map_err(Failure::failed)?;
    let path = std::path::Path::new("billiard-room.ray");
    let mut textures = turboray::billiard::markings::BallTextures::default();
    let mut first = |renderer: &mut Renderer| -> Result<(), Failure> {
        let text = moment_ray(&room, &tr, &shot.balls, &moment).map_err(Failure::failed)?;
        let desc = textures.load(path, &text, &shot.balls)?;
        let (desc, options) = crate::studio::worker::preview_desc(
            &desc,
            &Default::default(),
            desc.render.width,
            desc.render.height,
        );
        renderer.set_scene(&desc, &options);
        renderer
            .render(&RenderJob::default())
            .map_err(Failure::failed)?;
        Ok(())
    };
    let mut times = Vec::new();
    for _ in 0..20 {
        let t = Instant::now();
        first(&mut renderer)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    out += &format!(
        "| render dialog: first preview frame of a moment of the break ({pw}×{ph} px, 16 moving balls, shutter 0.1 s) | {:.1} ms | 20 | export, parse, build, one pass on {} thread(s) |\n",
        median(times),
        renderer.threads()
    );
    Ok(out)
}

/// `n` tables of touching balls, the same every run: the rack where it stands, the rack
/// against the top cushion, or a frozen line of 2 to 7 balls at any heading; the cue ball
/// anywhere clear, struck at up to 9 m/s with any spin, pockets on or off.
fn touching_tables(n: usize) -> Vec<Shot> {
    let p = Params::default();
    let mut k = 0u64;
    let mut next = || {
        k += 1;
        turboray::sampling::mix64(k) as f64 / u64::MAX as f64
    };
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let table = Table {
            pockets: next() < 0.5,
            ..Table::default()
        };
        let mut balls = match (next() * 3.0) as u32 {
            1 => {
                let d = glam::DVec2::from_angle(next() * std::f64::consts::TAU);
                let start = glam::DVec2::new(0.3 + 1.9 * next(), 0.2 + 0.85 * next());
                let count = 2 + (6.0 * next()) as usize;
                let mut balls = layouts::rack(&table, &p);
                balls.truncate(1);
                balls.extend(layouts::frozen_line(start, d, count, &p));
                balls
            }
            2 => layouts::rack_against_top(&table, &p),
            _ => layouts::rack(&table, &p),
        };
        balls[0].pos = glam::DVec2::new(0.2 + 2.1 * next(), 0.1 + 1.05 * next());
        let strike = Strike {
            ball: 0,
            speed: 9.0 * next(),
            angle: 360.0 * next(),
            a: 0.7 * (next() - 0.5),
            b: 0.7 * (next() - 0.5),
        };
        let shot = Shot {
            table,
            params: p,
            balls,
            strike,
        };
        if shot.check().is_ok() {
            out.push(shot);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn touching_tables_are_valid_the_same_every_run_and_of_every_kind() {
        let a = touching_tables(60);
        assert_eq!(a, touching_tables(60));
        assert!(a.iter().all(|s| s.check().is_ok()));
        let r = Params::default().r;
        let touching = |s: &Shot| {
            let b = &s.balls;
            (1..b.len())
                .any(|i| (1..i).any(|j| (b[i].pos.distance(b[j].pos) - 2.0 * r).abs() < 1e-9))
        };
        assert!(a.iter().all(touching));
        let lines = a.iter().filter(|s| s.balls.len() < 16).count();
        let on_cushion = a
            .iter()
            .filter(|s| {
                s.balls.len() == 16 && s.balls[1..].iter().any(|b| b.pos.y > 1.27 - r - 1e-9)
            })
            .count();
        assert!(lines > 0 && on_cushion > 0 && lines + on_cushion < a.len());
    }
}
