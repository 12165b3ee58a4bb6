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
