//! `turboray studio SCENE.ray`: a terminal render studio. It watches the scene, re-renders
//! a half-block preview on every save (first at one sample per effect, then refining),
//! shows ray counts and savings, toggles effects by key and queues full renders.
//!
//! The state is a pure machine ([`app::App`]: events in, effects out). `run` is the loop
//! around it: plain threads (terminal input, the watcher's callback, a preview worker and
//! a job worker) send [`event::Event`]s into one channel; the loop hands them to the app,
//! carries out the effects (reading files, starting renders), draws when something
//! changed (each frame a synchronized update) and, on quit, stops and joins every thread.

pub mod app;
pub mod event;
pub mod graphics;
pub mod kitty;
pub mod preview;
pub mod redraw;
pub mod toggles;
pub mod watch;
pub mod worker;

use crate::tui::{Input, KeyCode, Terminal};
use app::{App, Watching};
use event::{Effect, Event};
use preview::{ColorMode, PreviewImage};
use std::collections::{HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray::scene::loader::AssetCache;
use worker::{JobRequest, PreviewRequest};

/// The studio's event of a key press or resize.
fn terminal_event(input: Input) -> Option<Event> {
    use event::KeyInput;
    match input {
        Input::Resize(width, height) => Some(Event::Resize { width, height }),
        Input::Closed => Some(Event::TerminalClosed),
        Input::Terminated => Some(Event::Terminated),
        Input::Key(k) if k.kind == ratatui::crossterm::event::KeyEventKind::Press => {
            Some(Event::Key(match k.code {
                KeyCode::Char(c) => KeyInput::Char(c),
                KeyCode::Enter => KeyInput::Enter,
                KeyCode::Esc => KeyInput::Esc,
                KeyCode::Up => KeyInput::Up,
                KeyCode::Down => KeyInput::Down,
                KeyCode::Left => KeyInput::Left,
                KeyCode::Right => KeyInput::Right,
                _ => return None,
            }))
        }
        Input::Key(_) => None,
        Input::Mouse(m) => {
            use crate::tui::{MouseButton, MouseEventKind};
            use event::MouseInput;
            let (col, row) = (m.column, m.row);
            Some(Event::Mouse(match m.kind {
                MouseEventKind::Down(MouseButton::Left) => MouseInput::Press { col, row },
                MouseEventKind::Drag(MouseButton::Left) => MouseInput::Drag { col, row },
                MouseEventKind::Up(MouseButton::Left) => MouseInput::Release,
                MouseEventKind::ScrollUp => MouseInput::ScrollUp,
                MouseEventKind::ScrollDown => MouseInput::ScrollDown,
                _ => return None,
            }))
        }
    }
}

pub struct StudioOptions {
    pub scene: PathBuf,
    pub out_dir: Option<PathBuf>,
    pub color: Option<ColorMode>,
    /// Preview threads (0 = one per core).
    pub threads: usize,
    /// Poll sizes and modification times as well as listening to notifications.
    pub poll: bool,
    /// Queued renders add passes until their estimated relative RMSE is this.
    pub target_error: Option<f64>,
    pub graphics: graphics::GraphicsChoice,
    /// Redraws a second at most (None: by the link, see `graphics::default_max_fps`).
    pub max_fps: Option<u32>,
    /// Drags pan and the wheel zooms (the terminal's mouse is captured).
    pub mouse: bool,
}

/// How often the clock ticks (timers are checked on ticks).
const TICK: Duration = Duration::from_millis(50);

/// Why the studio stopped early.
#[derive(Debug)]
pub enum StudioError {
    /// The scene file is not there, or the output folder cannot be made (exit code 2).
    BadInput(String),
    /// The terminal or a thread failed (exit code 1).
    Failed(String),
}

/// The threads the loop started, stopped and joined on the way out (the billiard game's
/// render dialog uses the same preview and job workers).
pub(crate) struct Workers {
    pub(crate) generation: Arc<AtomicU64>,
    pub(crate) preview: Option<(mpsc::Sender<PreviewRequest>, std::thread::JoinHandle<()>)>,
    pub(crate) jobs: Option<(mpsc::Sender<JobRequest>, std::thread::JoinHandle<()>)>,
    pub(crate) cancels: HashMap<u64, Arc<AtomicBool>>,
}

impl Workers {
    /// The preview worker and the job worker, reporting to `events`.
    pub(crate) fn start(
        threads: usize,
        events: &mpsc::Sender<Event>,
    ) -> Result<Workers, StudioError> {
        let generation = Arc::new(AtomicU64::new(0));
        let jobs_busy = Arc::new(AtomicBool::new(false));
        let (ptx, prx) = mpsc::channel::<PreviewRequest>();
        let (g, b, w) = (generation.clone(), jobs_busy.clone(), events.clone());
        let preview = spawn("preview", move || {
            worker::preview_loop(prx, g, b, threads, w)
        })?;
        let (jtx, jrx) = mpsc::channel::<JobRequest>();
        let w = events.clone();
        let jobs = spawn("jobs", move || worker::job_loop(jrx, jobs_busy, w))?;
        Ok(Workers {
            generation,
            preview: Some((ptx, preview)),
            jobs: Some((jtx, jobs)),
            cancels: HashMap::new(),
        })
    }

    pub(crate) fn stop(&mut self) {
        // A running preview stops at its next tile; a running job at its next tile too.
        self.generation.fetch_add(1, Ordering::Relaxed);
        for c in self.cancels.values() {
            c.store(true, Ordering::Relaxed);
        }
        // Closing a request channel ends its worker's loop.
        if let Some((tx, handle)) = self.preview.take() {
            drop(tx);
            let _ = handle.join();
        }
        if let Some((tx, handle)) = self.jobs.take() {
            drop(tx);
            let _ = handle.join();
        }
    }
}

impl Drop for Workers {
    fn drop(&mut self) {
        self.stop();
    }
}

fn spawn<F: FnOnce() + Send + 'static>(
    name: &str,
    f: F,
) -> Result<std::thread::JoinHandle<()>, StudioError> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|e| StudioError::Failed(format!("cannot start a thread: {e}")))
}

/// What carries out the app's effects: the files, the watcher and the workers.
struct Shell {
    scene: PathBuf,
    out_dir: PathBuf,
    stem: String,
    detector: watch::ChangeDetector,
    watcher: Option<watch::SceneWatcher>,
    workers: Workers,
    /// Every output a job was given (a later job must not take one whose file is not
    /// written yet).
    outputs: Vec<PathBuf>,
    target_error: Option<f64>,
    /// The scene's models and textures, read again only when their contents change.
    assets: AssetCache,
}

impl Shell {
    /// Carries out one effect; events it causes go to `queue`. False: quit.
    fn carry_out(&mut self, effect: Effect, queue: &mut VecDeque<Event>) -> bool {
        match effect {
            Effect::Quit => return false,
            Effect::CheckFiles { contents } => {
                if self.detector.changed(contents) {
                    let loaded = turboray::format::load_cached(&self.scene, &mut self.assets)
                        .map(Arc::new)
                        .map_err(|e| e.to_string());
                    queue.push_back(Event::Loaded(loaded));
                }
            }
            Effect::Watch(files) => {
                self.detector.set_files(&files);
                if let Some(w) = &mut self.watcher {
                    w.set_files(&files);
                }
            }
            Effect::RenderPreview {
                generation,
                desc,
                toggles,
                width,
                height,
                crop,
            } => {
                self.workers.generation.store(generation, Ordering::Relaxed);
                if let Some((tx, _)) = &self.workers.preview {
                    let _ = tx.send(PreviewRequest {
                        generation,
                        desc,
                        toggles,
                        width,
                        height,
                        crop,
                    });
                }
            }
            Effect::QueueJob { id, desc, toggles } => {
                let output = worker::free_output(&self.out_dir, &self.stem, &self.outputs);
                self.outputs.push(output.clone());
                let cancel = Arc::new(AtomicBool::new(false));
                self.workers.cancels.insert(id, cancel.clone());
                if let Some((tx, _)) = &self.workers.jobs {
                    let _ = tx.send(JobRequest {
                        id,
                        desc,
                        toggles,
                        output: output.clone(),
                        cancel,
                        target_error: self.target_error,
                    });
                }
                queue.push_back(Event::JobNamed { id, output });
            }
            Effect::LoadImage { id, path } => {
                let image = image::open(&path)
                    .map(|i| {
                        let i = i.to_rgb8();
                        Arc::new(PreviewImage {
                            width: i.width(),
                            height: i.height(),
                            rgb: i.into_raw(),
                        })
                    })
                    .map_err(|e| format!("{}: {e}", path.display()));
                queue.push_back(Event::ImageLoaded { id, image });
            }
            Effect::CancelJob(id) => {
                if let Some(c) = self.workers.cancels.get(&id) {
                    c.store(true, Ordering::Relaxed);
                }
            }
        }
        true
    }
}

pub fn run(opts: StudioOptions) -> Result<(), StudioError> {
    let scene = watch::absolute(&opts.scene);
    if !scene.is_file() {
        return Err(StudioError::BadInput(format!(
            "{}: cannot read: no such file",
            opts.scene.display()
        )));
    }
    // Made now, not found missing when the first queued render is done.
    if let Some(dir) = &opts.out_dir {
        std::fs::create_dir_all(dir).map_err(|e| {
            StudioError::BadInput(format!(
                "--out-dir {}: cannot create it: {e}",
                dir.display()
            ))
        })?;
    }
    let (tx, rx) = mpsc::channel::<Event>();
    let mut watcher = {
        let tx = tx.clone();
        watch::SceneWatcher::new(move || {
            let _ = tx.send(Event::FileChanged);
        })
        .ok()
    };
    if let Some(w) = &mut watcher {
        w.set_files(std::slice::from_ref(&scene));
    }
    let notifications = watcher.is_some();
    // Polling backs the notifications up (every second), or replaces them (4 per second).
    let poll = (opts.poll || !notifications)
        .then(|| Duration::from_millis(if notifications { 1000 } else { 250 }));
    let mut term = Terminal::open()
        .map_err(|e| StudioError::Failed(format!("cannot set up the terminal: {e}")))?;
    // The terminal is asked before the input thread reads its answers as keys.
    let (decision, cell) = graphics::detect(opts.graphics);
    let mut gfx = graphics::Graphics::new(decision);
    let mut app = App::new(
        scene.clone(),
        opts.color.unwrap_or_else(ColorMode::detect),
        Watching {
            notifications,
            poll,
        },
    )
    .with_target_error(opts.target_error)
    .with_cell_pixels(decision.cell_px)
    .with_block_cell(cell)
    .with_graphics_name(decision.name());
    let mut shell = Shell {
        out_dir: opts
            .out_dir
            .clone()
            .unwrap_or_else(|| scene.parent().map(PathBuf::from).unwrap_or_default()),
        stem: scene
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "render".into()),
        detector: watch::ChangeDetector::new(std::slice::from_ref(&scene)),
        scene,
        watcher,
        workers: Workers::start(opts.threads, &tx)?,
        outputs: Vec::new(),
        target_error: opts.target_error,
        assets: AssetCache::default(),
    };
    if opts.mouse {
        // Without it every action is still on keys.
        let _ = term.capture_mouse();
    }
    term.listen(tx.clone(), terminal_event)
        .map_err(|e| StudioError::Failed(format!("cannot read the terminal: {e}")))?;
    drop(tx);
    let cap = redraw::RedrawCap::new(
        opts.max_fps
            .unwrap_or_else(|| graphics::default_max_fps(&graphics::TermEnv::from_env())),
    );
    let result = event_loop(&mut app, &mut shell, &mut term, &rx, cap, gfx.as_mut());
    drop(shell.watcher.take());
    shell.workers.stop();
    term.stop();
    let unfinished = app.unfinished_jobs();
    if term.terminated() && unfinished > 0 {
        return Err(StudioError::Failed(format!(
            "stopped by a signal: {unfinished} queued render(s) not finished"
        )));
    }
    result
}

/// Events into the app, its effects carried out, a frame drawn when something changed.
fn event_loop(
    app: &mut App,
    shell: &mut Shell,
    term: &mut Terminal,
    rx: &mpsc::Receiver<Event>,
    mut cap: redraw::RedrawCap,
    mut gfx: Option<&mut graphics::Graphics>,
) -> Result<(), StudioError> {
    let (width, height) = term.size();
    let mut queue = VecDeque::from([Event::Resize { width, height }, Event::Started]);
    let mut last_tick = Instant::now();
    let mut draw_failed = None;
    let done =
        |draw_failed: Option<String>| draw_failed.map_or(Ok(()), |e| Err(StudioError::Failed(e)));
    loop {
        let now = Instant::now();
        if now >= last_tick + TICK {
            last_tick = now;
            queue.push_back(Event::Tick);
        }
        while let Some(ev) = queue.pop_front() {
            for effect in app.update(ev, Instant::now()) {
                if !shell.carry_out(effect, &mut queue) {
                    return done(draw_failed);
                }
            }
        }
        // A frame when something changed and the cap allows; otherwise the loop wakes
        // when it does, so the latest state is always drawn.
        if app.is_dirty() && !app.terminal_closed() && cap.take(Instant::now()) {
            app.take_dirty();
            // A terminal that cannot be drawn on is as good as gone (a draw can fail
            // between a hang-up and the input thread's report of it): queued renders
            // finish first, then the studio stops with the failure, unless it hung up.
            if let Err(e) = graphics::draw(term, gfx.as_deref_mut(), |f, g| app.draw_with(f, g)) {
                if !term.hung_up() {
                    draw_failed = Some(format!("cannot draw: {e}"));
                }
                queue.push_back(Event::TerminalClosed);
                continue;
            }
        }
        let wait = if app.is_dirty() {
            cap.wait(Instant::now()).min(TICK)
        } else {
            TICK
        };
        match rx.recv_timeout(wait) {
            Ok(ev) => {
                if let Event::Job { id, state } = &ev {
                    if !matches!(state, event::JobState::Running { .. }) {
                        shell.workers.cancels.remove(id);
                    }
                }
                queue.push_back(ev);
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            // Every sender is gone: nothing can happen any more.
            Err(mpsc::RecvTimeoutError::Disconnected) => return done(draw_failed),
        }
    }
}
