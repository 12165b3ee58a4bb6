//! `turboray billiard`: the thesis's interactive mode (a billiard table to play on, any
//! moment of the game rendered by the ray tracer), and its headless form.
//!
//! As the studio: a pure state machine ([`app::Game`]: events in, effects out) and a thin
//! loop that carries out the effects (the preview and job workers are the studio's) and
//! draws when something changed.

pub mod app;
pub mod dialog;
pub mod event;
pub mod shot_file;
pub mod table_view;
mod view;

use crate::studio::event::Event as StudioEvent;
use crate::studio::graphics;
use crate::studio::preview::ColorMode;
use crate::studio::worker::{self, JobRequest, PreviewRequest};
use crate::studio::Workers;
use crate::tui::{Input, KeyCode, KeyModifiers, Terminal};
use app::Game;
use event::{Effect, Event, Key, Press};
use shot_file::ShotSpec;
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};
use turboray::billiard::markings::write_textures;

pub struct GameOptions {
    pub shot: Option<ShotSpec>,
    /// The room's RAY text and path; None: the room generated for the table.
    pub room: Option<(String, PathBuf)>,
    pub out_dir: PathBuf,
    pub render_size: (u32, u32),
    pub color: Option<ColorMode>,
    pub graphics: graphics::GraphicsChoice,
}

/// Playback and redraws run at 30 frames per second.
const FRAME: Duration = Duration::from_millis(33);

fn terminal_event(input: Input) -> Option<Event> {
    let k = match input {
        Input::Key(k) => k,
        Input::Resize(width, height) => return Some(Event::Resize { width, height }),
        Input::Closed => return Some(Event::TerminalClosed),
        Input::Terminated => return Some(Event::Terminated),
        Input::Mouse(_) => return None,
    };
    let fine = k.modifiers.contains(KeyModifiers::SHIFT);
    let key = match k.code {
        KeyCode::Char(c) => Key::Char(c),
        KeyCode::Left => Key::Left,
        KeyCode::Right => Key::Right,
        KeyCode::Up => Key::Up,
        KeyCode::Down => Key::Down,
        KeyCode::Enter => Key::Enter,
        KeyCode::Esc => Key::Esc,
        KeyCode::Backspace => Key::Backspace,
        KeyCode::Delete => Key::Delete,
        _ => return None,
    };
    // Shift+letter arrives as the capital letter: only arrows take "fine".
    let fine = fine && !matches!(key, Key::Char(_));
    Some(Event::Key(Press { key, fine }))
}

/// The studio workers' reports, as the game's events.
fn from_studio(ev: StudioEvent, generation: u64) -> Option<Event> {
    match ev {
        StudioEvent::Preview {
            generation,
            image,
            stats,
        } => Some(Event::Preview {
            generation,
            image,
            stats,
            since_asked_s: 0.0,
        }),
        StudioEvent::Job { id, state } => Some(Event::Job { id, state }),
        StudioEvent::Loaded(Err(message)) => Some(Event::PreviewFailed {
            generation,
            message,
        }),
        _ => None,
    }
}

struct Shell {
    out_dir: PathBuf,
    /// When the newest preview was asked for.
    asked: Instant,
    workers: Workers,
    outputs: Vec<PathBuf>,
}

impl Shell {
    /// Carries out one effect; events it causes go to `queue`. False: quit.
    fn carry_out(&mut self, effect: Effect, queue: &mut VecDeque<Event>) -> bool {
        match effect {
            Effect::Quit => return false,
            Effect::RenderPreview {
                generation,
                desc,
                width,
                height,
            } => {
                self.workers.generation.store(generation, Ordering::Relaxed);
                self.asked = Instant::now();
                if let Some((tx, _)) = &self.workers.preview {
                    let _ = tx.send(PreviewRequest {
                        generation,
                        desc,
                        toggles: Default::default(),
                        width,
                        height,
                        crop: None,
                    });
                }
            }
            Effect::QueueJob {
                id,
                desc,
                scene_text,
                textures,
            } => {
                let output = worker::free_output(&self.out_dir, "billiard-moment", &self.outputs);
                self.outputs.push(output.clone());
                let scene = output.with_extension("ray");
                let written = write_textures(&self.out_dir, &textures).and_then(|_| {
                    turboray::film::output::write_atomic(&scene, scene_text.as_bytes())
                        .map_err(|e| format!("{}: {e}", scene.display()))
                });
                if let Err(e) = written {
                    queue.push_back(Event::Job {
                        id,
                        state: crate::studio::event::JobState::Failed(format!("cannot write {e}")),
                    });
                    return true;
                }
                let cancel = Arc::new(AtomicBool::new(false));
                self.workers.cancels.insert(id, cancel.clone());
                if let Some((tx, _)) = &self.workers.jobs {
                    let _ = tx.send(JobRequest {
                        id,
                        desc,
                        toggles: Default::default(),
                        output: output.clone(),
                        cancel,
                        target_error: None,
                    });
                }
                queue.push_back(Event::JobNamed { id, output, scene });
            }
            Effect::CancelJob(id) => {
                if let Some(c) = self.workers.cancels.get(&id) {
                    c.store(true, Ordering::Relaxed);
                }
            }
            Effect::SaveShot { text } => {
                let path = (1u32..)
                    .map(|k| self.out_dir.join(format!("billiard-shot-{k:03}.json")))
                    .find(|p| !p.exists())
                    .unwrap_or_else(|| self.out_dir.join("billiard-shot.json"));
                let r = turboray::film::output::write_atomic(&path, text.as_bytes())
                    .map(|_| path.clone())
                    .map_err(|e| format!("{}: {e}", path.display()));
                queue.push_back(Event::Saved(r));
            }
        }
        true
    }
}

/// Plays until `q`; the terminal is restored on every way out.
pub fn run(opts: GameOptions) -> Result<(), String> {
    if !std::io::IsTerminal::is_terminal(&std::io::stdout()) {
        return Err(
            "turboray billiard needs a terminal (headless: --shot FILE with --trajectory or --export)"
                .into(),
        );
    }
    let generated = opts.room.is_none();
    let (room, room_path) = match opts.room {
        Some(r) => r,
        None => {
            let t = opts.shot.as_ref().map(|s| s.shot.table).unwrap_or_default();
            let p = opts
                .shot
                .as_ref()
                .map(|s| s.shot.params)
                .unwrap_or_default();
            (
                turboray::billiard::export::room_ray(&t, &p),
                opts.out_dir.join("billiard-room.ray"),
            )
        }
    };
    let color = opts.color.unwrap_or_else(ColorMode::detect);
    let mut game = Game::new(opts.shot, room, room_path, color);
    game.room_for_table = generated;
    game.render_size = opts.render_size;
    let (tx, rx) = mpsc::channel::<Event>();
    let (stx, srx) = mpsc::channel::<StudioEvent>();
    let workers = Workers::start(0, &stx).map_err(|e| format!("{e:?}"))?;
    drop(stx);
    let generation = workers.generation.clone();
    let forward = tx.clone();
    let adapter = std::thread::Builder::new()
        .name("reports".into())
        .spawn(move || {
            while let Ok(ev) = srx.recv() {
                let g = generation.load(Ordering::Relaxed);
                if let Some(e) = from_studio(ev, g) {
                    if forward.send(e).is_err() {
                        return;
                    }
                }
            }
        })
        .map_err(|e| format!("cannot start a thread: {e}"))?;
    let mut shell = Shell {
        out_dir: opts.out_dir,
        asked: Instant::now(),
        workers,
        outputs: Vec::new(),
    };
    let mut term = Terminal::open().map_err(|e| format!("cannot set up the terminal: {e}"))?;
    // The terminal is asked before the input thread reads its answers as keys.
    let mut gfx = graphics::Graphics::ask(opts.graphics);
    game.cell_px = gfx.as_ref().and_then(|g| g.decision().cell_px);
    term.listen(tx.clone(), terminal_event)
        .map_err(|e| format!("cannot read the terminal: {e}"))?;
    drop(tx);
    let result = event_loop(&mut game, &mut shell, &mut term, &rx, gfx.as_mut());
    shell.workers.stop();
    term.stop();
    let _ = adapter.join();
    if term.terminated() && game.unfinished_jobs() {
        return Err("stopped by a signal: queued renders not finished".into());
    }
    result
}

fn event_loop(
    game: &mut Game,
    shell: &mut Shell,
    term: &mut Terminal,
    rx: &mpsc::Receiver<Event>,
    mut gfx: Option<&mut graphics::Graphics>,
) -> Result<(), String> {
    let (width, height) = term.size();
    let mut queue = VecDeque::from([Event::Resize { width, height }]);
    let mut last = Instant::now();
    let mut draw_failed = None;
    let done = |draw_failed: Option<String>| draw_failed.map_or(Ok(()), Err);
    loop {
        let now = Instant::now();
        if now >= last + FRAME {
            queue.push_back(Event::Tick((now - last).as_secs_f64()));
            last = now;
        }
        while let Some(ev) = queue.pop_front() {
            for effect in game.update(ev) {
                if !shell.carry_out(effect, &mut queue) {
                    return done(draw_failed);
                }
            }
        }
        if game.take_dirty() && !game.terminal_closed() {
            // As in the studio: a terminal that cannot be drawn on is gone, and queued
            // renders finish before the game stops with the failure (none on a hang-up).
            if let Err(e) = graphics::draw(term, gfx.as_deref_mut(), |f, g| game.draw_with(f, g)) {
                if !term.hung_up() {
                    draw_failed = Some(format!("cannot draw: {e}"));
                }
                queue.push_back(Event::TerminalClosed);
                continue;
            }
        }
        let wait = (last + FRAME).saturating_duration_since(Instant::now());
        match rx.recv_timeout(wait) {
            Ok(Event::Preview {
                generation,
                image,
                stats,
                ..
            }) => queue.push_back(Event::Preview {
                generation,
                image,
                stats,
                since_asked_s: shell.asked.elapsed().as_secs_f64(),
            }),
            Ok(ev) => queue.push_back(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => return done(draw_failed),
        }
    }
}
