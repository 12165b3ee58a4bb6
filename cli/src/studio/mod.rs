//! `turboray studio SCENE.ray`: a terminal render studio. It watches the scene, re-renders
//! a half-block preview on every save (first at one sample per effect, then refining),
//! shows ray counts and savings, toggles effects by key and queues full renders.
//!
//! Plain threads and channels: an input thread, the watcher's callback, a preview thread
//! and a job thread send events to the UI thread, which redraws only when something
//! changed and wraps each frame in a synchronized update.

pub mod app;
pub mod preview;
pub mod toggles;
pub mod watch;
pub mod worker;

use app::{Action, App, JobState, KeyInput};
use preview::ColorMode;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::{Duration, Instant};
use worker::{JobRequest, PreviewRequest, WorkerEvent};

pub struct StudioOptions {
    pub scene: PathBuf,
    pub out_dir: Option<PathBuf>,
    pub color: Option<ColorMode>,
    /// Preview threads (0 = one per core).
    pub threads: usize,
}

enum Ev {
    Key(KeyInput),
    Resize,
    FileChanged,
    Worker(Box<WorkerEvent>),
}

/// Reloads the scene if its files changed. Returns true when a new description parsed.
struct Loader {
    last: Option<u64>,
    files: Vec<PathBuf>,
}

impl Loader {
    fn reload(&mut self, app: &mut App, watcher: &mut Option<watch::SceneWatcher>) -> bool {
        let fp = watch::fingerprint(&self.files);
        if self.last == Some(fp) {
            return false;
        }
        self.last = Some(fp);
        match turboray::format::load(&app.scene_path) {
            Ok(desc) => {
                let mut files = vec![app.scene_path.clone()];
                files.extend(desc.referenced_files());
                if files != self.files {
                    self.files = files;
                    self.last = Some(watch::fingerprint(&self.files));
                    if let Some(w) = watcher {
                        w.set_files(&self.files);
                    }
                }
                app.error = None;
                app.desc = Some(Arc::new(desc));
                true
            }
            Err(e) => {
                app.error = Some(format!("error: {e}"));
                false
            }
        }
    }
}

pub fn run(opts: StudioOptions) -> Result<(), String> {
    let scene_path = watch::absolute(&opts.scene);
    if !scene_path.is_file() {
        return Err(format!(
            "{}: cannot read: no such file",
            opts.scene.display()
        ));
    }
    let out_dir = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| scene_path.parent().map(PathBuf::from).unwrap_or_default());
    let mut app = App::new(
        scene_path.clone(),
        out_dir,
        opts.color.unwrap_or_else(ColorMode::detect),
    );
    let (tx, rx) = mpsc::channel::<Ev>();

    let (ftx, frx) = mpsc::channel::<()>();
    let mut watcher = watch::SceneWatcher::new(ftx).ok();
    if let Some(w) = &mut watcher {
        w.set_files(std::slice::from_ref(&scene_path));
    }
    app.notifications = watcher.is_some();
    // Polling backs the notifications up (every second), or replaces them (4 per second).
    let poll_every = Duration::from_millis(if watcher.is_some() { 1000 } else { 250 });
    {
        let tx = tx.clone();
        std::thread::spawn(move || {
            while frx.recv().is_ok() {
                if tx.send(Ev::FileChanged).is_err() {
                    return;
                }
            }
        });
    }
    let mut loader = Loader {
        last: None,
        files: vec![scene_path.clone()],
    };
    loader.reload(&mut app, &mut watcher);

    let generation = Arc::new(AtomicU64::new(0));
    let jobs_busy = Arc::new(AtomicBool::new(false));
    let (wtx, wrx) = mpsc::channel::<WorkerEvent>();
    {
        let tx = tx.clone();
        std::thread::spawn(move || {
            while let Ok(e) = wrx.recv() {
                if tx.send(Ev::Worker(Box::new(e))).is_err() {
                    return;
                }
            }
        });
    }
    let (ptx, prx) = mpsc::channel::<PreviewRequest>();
    {
        let (g, b, w) = (generation.clone(), jobs_busy.clone(), wtx.clone());
        let threads = opts.threads;
        std::thread::Builder::new()
            .name("preview".into())
            .spawn(move || worker::preview_loop(prx, g, b, threads, w))
            .map_err(|e| e.to_string())?;
    }
    let (jtx, jrx) = mpsc::channel::<JobRequest>();
    {
        let (b, w) = (jobs_busy.clone(), wtx.clone());
        std::thread::Builder::new()
            .name("jobs".into())
            .spawn(move || worker::job_loop(jrx, b, w))
            .map_err(|e| e.to_string())?;
    }
    let stop_input = Arc::new(AtomicBool::new(false));
    {
        let (tx, stop) = (tx.clone(), stop_input.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                if !event::poll(Duration::from_millis(50)).unwrap_or(false) {
                    continue;
                }
                let ev = match event::read() {
                    Ok(Event::Key(k)) if k.kind == KeyEventKind::Press => match k.code {
                        KeyCode::Char(c) => Some(Ev::Key(KeyInput::Char(c))),
                        KeyCode::Enter => Some(Ev::Key(KeyInput::Enter)),
                        KeyCode::Esc => Some(Ev::Key(KeyInput::Esc)),
                        KeyCode::Up => Some(Ev::Key(KeyInput::Up)),
                        KeyCode::Down => Some(Ev::Key(KeyInput::Down)),
                        _ => None,
                    },
                    Ok(Event::Resize(_, _)) => Some(Ev::Resize),
                    _ => None,
                };
                if let Some(ev) = ev {
                    if tx.send(ev).is_err() {
                        return;
                    }
                }
            }
        });
    }

    let mut terminal = ratatui::init();
    let mut cancels: HashMap<u64, Arc<AtomicBool>> = HashMap::new();
    let restart = |app: &App, size: ratatui::layout::Rect| {
        let Some(desc) = &app.desc else { return };
        let g = generation.fetch_add(1, Ordering::Relaxed) + 1;
        let (cols, rows) = App::preview_area(size);
        let (w, h) = preview::fit(desc.render.width, desc.render.height, cols, rows);
        let _ = ptx.send(PreviewRequest {
            generation: g,
            desc: desc.clone(),
            toggles: app.toggles,
            width: w,
            height: h,
        });
    };
    let size = terminal
        .size()
        .map(|s| ratatui::layout::Rect::new(0, 0, s.width, s.height))
        .unwrap_or_default();
    restart(&app, size);
    let mut dirty = true;
    let mut retry_at: Option<Instant> = None;
    let mut resize_at: Option<Instant> = None;
    let mut poll_at = Instant::now() + poll_every;
    let mut stamp = watch::stamp(&loader.files);
    let result = loop {
        if dirty {
            let _ = ratatui::crossterm::execute!(
                std::io::stdout(),
                ratatui::crossterm::terminal::BeginSynchronizedUpdate
            );
            let drawn = terminal.draw(|f| app.draw(f));
            let _ = ratatui::crossterm::execute!(
                std::io::stdout(),
                ratatui::crossterm::terminal::EndSynchronizedUpdate
            );
            if let Err(e) = drawn {
                break Err(e.to_string());
            }
            dirty = false;
        }
        let ev = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(ev) => Some(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(_) => break Ok(()),
        };
        let now = Instant::now();
        let size = terminal
            .size()
            .map(|s| ratatui::layout::Rect::new(0, 0, s.width, s.height))
            .unwrap_or_default();
        if retry_at.is_some_and(|t| now >= t) {
            // A save can leave a half-written file for a moment: look once more.
            retry_at = None;
            loader.last = None;
            if loader.reload(&mut app, &mut watcher) {
                restart(&app, size);
            }
            dirty = true;
        }
        if resize_at.is_some_and(|t| now >= t) {
            resize_at = None;
            restart(&app, size);
        }
        let ev = if now >= poll_at {
            poll_at = now + poll_every;
            let s = watch::stamp(&loader.files);
            if s != stamp && ev.is_none() {
                stamp = s;
                Some(Ev::FileChanged)
            } else {
                ev
            }
        } else {
            ev
        };
        let Some(ev) = ev else { continue };
        match ev {
            Ev::Key(k) => {
                for a in app.on_key(k) {
                    match a {
                        Action::Quit => {
                            for c in cancels.values() {
                                c.store(true, Ordering::Relaxed);
                            }
                            stop_input.store(true, Ordering::Relaxed);
                            ratatui::restore();
                            return Ok(());
                        }
                        Action::RestartPreview => restart(&app, size),
                        Action::QueueJob {
                            id,
                            desc,
                            toggles,
                            output,
                        } => {
                            let cancel = Arc::new(AtomicBool::new(false));
                            cancels.insert(id, cancel.clone());
                            let _ = jtx.send(JobRequest {
                                id,
                                desc,
                                toggles,
                                output,
                                cancel,
                            });
                        }
                        Action::CancelJob(id) => {
                            if let Some(c) = cancels.get(&id) {
                                c.store(true, Ordering::Relaxed);
                            }
                        }
                    }
                }
                dirty = true;
            }
            Ev::Resize => {
                let _ = terminal.autoresize();
                resize_at = Some(now + Duration::from_millis(100));
                dirty = true;
            }
            Ev::FileChanged => {
                if loader.reload(&mut app, &mut watcher) {
                    restart(&app, size);
                } else if app.error.is_some() {
                    retry_at = Some(now + Duration::from_millis(150));
                }
                dirty = true;
            }
            Ev::Worker(w) => match *w {
                WorkerEvent::Preview {
                    generation: g,
                    image,
                    stats,
                } => {
                    if g == generation.load(Ordering::Relaxed) {
                        app.image = image;
                        app.stats = stats;
                        dirty = true;
                    }
                }
                WorkerEvent::Job { id, state } => {
                    if !matches!(state, JobState::Running { .. }) {
                        cancels.remove(&id);
                    }
                    app.set_job_state(id, state);
                    dirty = true;
                }
            },
        }
    };
    stop_input.store(true, Ordering::Relaxed);
    ratatui::restore();
    result
}
