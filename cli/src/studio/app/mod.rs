//! The studio's state: a pure state machine. [`App::update`] takes an event and the time
//! and returns the effects to carry out; it reads no file and starts no thread, so tests
//! drive it without a terminal. Drawing is in [`view`].

pub mod compare;
pub mod view;
pub mod zoom;

use super::event::{Effect, Event, JobState, KeyInput, MouseInput, PreviewStats};
use super::preview::{fit_box, ColorMode, PreviewImage};
use super::toggles::{Effect as Toggle, Toggles};
use compare::{Compare, CompareMode, Pinned};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray::render::Crop;
use turboray::scene::SceneDesc;
use zoom::zoom_key;
pub use zoom::{one_to_one, Zoom, ZOOM_IN, ZOOM_MAX};

/// A save can leave a half-written file for a moment: a refused read is tried once more
/// after this.
pub const RETRY_AFTER: Duration = Duration::from_millis(150);
/// The stats pane forecasts the time to this relative RMSE when jobs have no target.
pub const DEFAULT_FORECAST_TARGET: f64 = 0.01;
/// A resize restarts the preview once the size has settled this long.
pub const RESIZE_SETTLE: Duration = Duration::from_millis(100);

#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub id: u64,
    /// Known once the loop has chosen a free name.
    pub output: Option<PathBuf>,
    pub state: JobState,
}

impl Job {
    pub fn unfinished(&self) -> bool {
        matches!(self.state, JobState::Queued | JobState::Running { .. })
    }
}

/// How the studio looks for changed files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Watching {
    /// File-system notifications are set up.
    pub notifications: bool,
    /// How often sizes and modification times are polled as well (`None`: never).
    pub poll: Option<Duration>,
}

pub struct App {
    scene_path: PathBuf,
    color: ColorMode,
    watching: Watching,
    /// The last file that parsed; previews and jobs use it.
    desc: Option<Arc<SceneDesc>>,
    /// The files watched: the scene and what it refers to.
    files: Vec<PathBuf>,
    toggles: Toggles,
    error: Option<String>,
    image: PreviewImage,
    stats: PreviewStats,
    generation: u64,
    jobs: Vec<Job>,
    selected: usize,
    help: bool,
    confirm_quit: bool,
    next_job: u64,
    size: (u16, u16),
    now: Option<Instant>,
    next_poll: Option<Instant>,
    retry_at: Option<Instant>,
    resize_at: Option<Instant>,
    dirty: bool,
    /// Queued renders' target error, if they render to one.
    target_error: Option<f64>,
    zoom: Option<Zoom>,
    /// A finished job's image shown instead of the preview.
    viewing: Option<Viewing>,
    /// An image pinned as B, drawn against what is shown (A).
    compare: Option<Compare>,
    /// Pixels of a terminal cell when the preview is drawn with a graphics protocol
    /// (None: half-blocks, two pixels a cell).
    cell_px: Option<(u16, u16)>,
    /// How the preview is drawn, for the status line.
    graphics: &'static str,
    /// The current preview request is the coarse first frame of a graphics preview.
    coarse: bool,
    /// A half block's height over its width on screen (1 when the cell size is unknown).
    block_aspect: f64,
    /// The terminal is gone: nothing is drawn, and the studio quits when no job is left.
    closed: bool,
    /// Where a drag of the zoomed view last was (cells); None when no drag is on.
    drag_at: Option<(u16, u16)>,
}

/// A finished render on screen (`v`; `Esc` goes back to the preview).
#[derive(Clone, Debug, PartialEq)]
pub struct Viewing {
    pub id: u64,
    pub name: String,
    pub seconds: f64,
    pub rays: u64,
    pub error: Option<f64>,
    /// The whole render, at its own size.
    pub image: Arc<PreviewImage>,
    /// Zoomed into the render (its own pixels, enlarged past 1:1 as blocks).
    pub zoom: Option<Zoom>,
}

impl App {
    pub fn new(scene_path: PathBuf, color: ColorMode, watching: Watching) -> App {
        App {
            files: vec![scene_path.clone()],
            scene_path,
            color,
            watching,
            desc: None,
            toggles: Toggles::default(),
            error: None,
            image: PreviewImage::default(),
            stats: PreviewStats::default(),
            generation: 0,
            jobs: Vec::new(),
            selected: 0,
            help: false,
            confirm_quit: false,
            next_job: 1,
            size: (80, 24),
            now: None,
            next_poll: None,
            retry_at: None,
            resize_at: None,
            dirty: true,
            target_error: None,
            zoom: None,
            viewing: None,
            compare: None,
            cell_px: None,
            graphics: "half-blocks",
            coarse: false,
            block_aspect: 1.0,
            drag_at: None,
            closed: false,
        }
    }

    pub fn with_graphics_name(mut self, name: &'static str) -> App {
        self.graphics = name;
        self
    }

    /// Draws the preview at `cell_px` pixels a cell (a graphics protocol) instead of two
    /// half-block pixels a cell.
    pub fn with_cell_pixels(mut self, cell_px: Option<(u16, u16)>) -> App {
        self.cell_px = cell_px.filter(|&(w, h)| w > 0 && h > 0);
        self
    }

    /// Half-blocks on cells of `cell` pixels (width, height) where the terminal said: a
    /// half block is then not square, and the preview is rendered in square pixels and
    /// drawn squeezed to the half blocks, so a sphere stays round.
    pub fn with_block_cell(mut self, cell: Option<(u16, u16)>) -> App {
        if let Some((w, h)) = cell.filter(|&(w, h)| w > 0 && h > 0) {
            self.block_aspect = (h as f64 / 2.0 / w as f64).clamp(0.5, 2.0);
        }
        self
    }

    pub fn compare(&self) -> Option<&Compare> {
        self.compare.as_ref()
    }

    /// The preview pane's size in image pixels for a terminal of `width` × `height`.
    pub fn pane_pixels(&self, width: u16, height: u16) -> (u32, u32) {
        let (cols, rows) = App::preview_cells(width, height);
        match self.cell_px {
            Some((cw, ch)) => (cols as u32 * cw as u32, rows as u32 * ch as u32),
            None => (
                cols as u32,
                ((2 * rows as u32) as f64 * self.block_aspect).round() as u32,
            ),
        }
    }

    /// What the preview pane shows, at most `bw` × `bh` pixels: the live preview or the
    /// finished render being viewed (its zoom window), composed with B when one is pinned.
    pub fn shown_image(&self, bw: u32, bh: u32) -> PreviewImage {
        let a = self.base_image(bw, bh);
        match &self.compare {
            Some(c) => compare::compose(&a, &c.b.image, c.mode, bw, bh),
            None => a,
        }
    }

    /// A of the compare: what the pane shows without B.
    fn base_image(&self, bw: u32, bh: u32) -> PreviewImage {
        match &self.viewing {
            Some(v) => match v.zoom {
                Some(z) => {
                    let win = v
                        .image
                        .window(z.image_window(v.image.width, v.image.height));
                    let (w, h) = fit_box(win.width, win.height, bw, bh);
                    win.resized(w, h)
                }
                None => v.image.fitted_box(bw, bh),
            },
            // A coarse first frame is enlarged to the pane (whole pixels as blocks).
            None if self.image.width < bw && self.image.height < bh && self.cell_px.is_some() => {
                let (w, h) = fit_box(self.image.width, self.image.height, bw, bh);
                self.image.resized(w, h)
            }
            None => self.image.clone(),
        }
    }

    /// The zoomed preview's frame and window for a fitted preview of `w` × `h` (None
    /// unzoomed). At 1:1 the frame is the file's own, so its pixels are a full render's.
    pub fn zoom_frame(&self, w: u32, h: u32) -> Option<(u32, u32, Crop)> {
        let z = self.zoom?;
        let desc = self.desc.as_ref()?;
        Some(if z.scale == one_to_one(desc.render.width, w) {
            z.window_of(w, h, desc.render.width, desc.render.height)
        } else {
            z.window(w, h)
        })
    }

    /// The zoom at which one pixel of the pane is one pixel of what it shows: the file's
    /// frame for the preview, the image for a finished render.
    pub(super) fn native_scale(&self) -> f64 {
        let (bw, bh) = self.pane_pixels(self.size.0, self.size.1);
        let (w, h) = match (&self.viewing, &self.desc) {
            (Some(v), _) => (v.image.width, v.image.height),
            (None, Some(d)) => (d.render.width, d.render.height),
            (None, None) => return 1.0,
        };
        one_to_one(w, fit_box(w, h, bw, bh).0)
    }

    pub fn viewing(&self) -> Option<&Viewing> {
        self.viewing.as_ref()
    }

    pub fn zoom(&self) -> Option<Zoom> {
        self.zoom
    }

    /// Queued renders render to this estimated relative RMSE (the stats pane's forecast
    /// then aims at it).
    pub fn with_target_error(mut self, target: Option<f64>) -> App {
        self.target_error = target;
        self
    }

    /// The relative RMSE the forecast aims at: the jobs' target, else 1 %.
    pub fn forecast_target(&self) -> f64 {
        self.target_error.unwrap_or(DEFAULT_FORECAST_TARGET)
    }

    /// The render seconds a queued render is expected to need for the forecast target,
    /// from two passes of the file's settings at the preview's size: error falls as the
    /// root of the passes, time per pass grows with the pixels, and a render to a target
    /// takes at least its minimum passes.
    pub fn forecast_seconds(&self) -> Option<f64> {
        let desc = self.desc.as_ref()?;
        let c = self.stats.calibration?;
        let (t, e) = (c.seconds, c.error);
        if !(e > 0.0 && t > 0.0) || self.stats.pixels == 0 {
            return None;
        }
        let pixels = desc.render.width as f64 * desc.render.height as f64;
        let per_pass = t / 2.0 * pixels / self.stats.pixels as f64;
        let passes = 2.0 * (e / self.forecast_target()).powi(2);
        let min = if self.target_error.is_some() {
            c.min_passes as f64
        } else {
            1.0
        };
        Some(per_pass * passes.max(min))
    }

    pub fn scene_path(&self) -> &std::path::Path {
        &self.scene_path
    }

    pub fn desc(&self) -> Option<&Arc<SceneDesc>> {
        self.desc.as_ref()
    }

    pub fn toggles(&self) -> Toggles {
        self.toggles
    }

    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    pub fn image(&self) -> &PreviewImage {
        &self.image
    }

    pub fn stats(&self) -> &PreviewStats {
        &self.stats
    }

    pub fn jobs(&self) -> &[Job] {
        &self.jobs
    }

    pub fn selected(&self) -> usize {
        self.selected
    }

    pub fn help_shown(&self) -> bool {
        self.help
    }

    pub fn confirming_quit(&self) -> bool {
        self.confirm_quit
    }

    pub fn generation(&self) -> u64 {
        self.generation
    }

    pub fn unfinished_jobs(&self) -> usize {
        self.jobs.iter().filter(|j| j.unfinished()).count()
    }

    /// The terminal is gone (nothing can be drawn).
    pub fn terminal_closed(&self) -> bool {
        self.closed
    }

    /// Whether something visible changed since the last frame.
    pub fn is_dirty(&self) -> bool {
        self.dirty
    }

    /// True once after anything visible changed (the loop then draws).
    pub fn take_dirty(&mut self) -> bool {
        std::mem::replace(&mut self.dirty, false)
    }

    /// Preview size in cells for a terminal of `width` × `height` (what `view` shows).
    pub fn preview_cells(width: u16, height: u16) -> (u16, u16) {
        let w = width.saturating_sub(view::SIDE_WIDTH).saturating_sub(2);
        let h = height.saturating_sub(1).saturating_sub(2);
        (w.max(1), h.max(1))
    }

    /// The next preview request for the current description, toggles and size. With a
    /// graphics protocol the first frame comes at half-block size (as fast as without
    /// one), and the pane's pixels follow once it is shown.
    fn render_preview(&mut self) -> Vec<Effect> {
        self.preview_request(self.cell_px.is_some())
    }

    fn preview_request(&mut self, coarse: bool) -> Vec<Effect> {
        // Nobody would see it: the cores go to the queued renders.
        let Some(desc) = self.desc.as_ref().filter(|_| !self.closed) else {
            return Vec::new();
        };
        self.generation += 1;
        self.coarse = coarse;
        let (bw, bh) = if coarse {
            let (cols, rows) = App::preview_cells(self.size.0, self.size.1);
            (cols as u32, 2 * rows as u32)
        } else {
            self.pane_pixels(self.size.0, self.size.1)
        };
        let (width, height) = fit_box(desc.render.width, desc.render.height, bw, bh);
        let (width, height, crop) = match self.zoom_frame(width, height) {
            Some((w, h, c)) => (w, h, Some(c)),
            None => (width, height, None),
        };
        vec![Effect::RenderPreview {
            generation: self.generation,
            desc: desc.clone(),
            toggles: self.toggles,
            width,
            height,
            crop,
        }]
    }

    pub fn update(&mut self, event: Event, now: Instant) -> Vec<Effect> {
        self.now = Some(now);
        match event {
            Event::Started => {
                self.next_poll = self.watching.poll.map(|p| now + p);
                self.dirty = true;
                vec![Effect::CheckFiles { contents: true }]
            }
            Event::Key(k) => {
                self.dirty = true;
                self.on_key(k)
            }
            Event::Mouse(m) => self.on_mouse(m),
            Event::Resize { width, height } => {
                self.size = (width, height);
                self.resize_at = Some(now + RESIZE_SETTLE);
                self.dirty = true;
                Vec::new()
            }
            Event::FileChanged => vec![Effect::CheckFiles { contents: true }],
            // Queued renders are the user's work: they finish first.
            Event::Terminated => vec![Effect::Quit],
            Event::TerminalClosed => {
                self.closed = true;
                self.quit_if_closed()
            }
            Event::Tick => self.on_tick(now),
            Event::Loaded(result) => {
                self.dirty = true;
                match result {
                    Ok(desc) => {
                        self.error = None;
                        self.retry_at = None;
                        let mut files = vec![self.scene_path.clone()];
                        files.extend(desc.referenced_files());
                        self.desc = Some(desc);
                        let mut out = Vec::new();
                        if files != self.files {
                            self.files = files.clone();
                            out.push(Effect::Watch(files));
                        }
                        out.extend(self.render_preview());
                        out
                    }
                    Err(message) => {
                        self.error = Some(format!("error: {message}"));
                        self.retry_at = Some(now + RETRY_AFTER);
                        Vec::new()
                    }
                }
            }
            Event::Preview {
                generation,
                image,
                stats,
            } => {
                if generation != self.generation {
                    return Vec::new();
                }
                self.image = image;
                self.stats = *stats;
                self.dirty = true;
                if self.coarse {
                    self.preview_request(false)
                } else {
                    Vec::new()
                }
            }
            Event::JobNamed { id, output } => {
                if let Some(j) = self.jobs.iter_mut().find(|j| j.id == id) {
                    j.output = Some(output);
                    self.dirty = true;
                }
                Vec::new()
            }
            Event::ImageLoaded { id, image } => {
                self.dirty = true;
                let done = self
                    .jobs
                    .iter()
                    .find(|j| j.id == id)
                    .and_then(|j| match &j.state {
                        JobState::Done {
                            path,
                            seconds,
                            rays,
                            error,
                            ..
                        } => Some((path.clone(), *seconds, *rays, *error)),
                        _ => None,
                    });
                match (image, done) {
                    (Ok(image), Some((path, seconds, rays, error))) => {
                        self.viewing = Some(Viewing {
                            id,
                            name: path
                                .file_name()
                                .unwrap_or_default()
                                .to_string_lossy()
                                .into_owned(),
                            seconds,
                            rays,
                            error,
                            image,
                            zoom: None,
                        });
                    }
                    (Err(e), _) => self.error = Some(format!("cannot show the render: {e}")),
                    _ => {}
                }
                Vec::new()
            }
            Event::Job { id, state } => {
                if let Some(j) = self.jobs.iter_mut().find(|j| j.id == id) {
                    // A cancelled job stays cancelled whatever its worker reports afterwards.
                    if j.state != JobState::Cancelled {
                        // Why a render failed, or went elsewhere, is said on the status line.
                        let name = j.output.as_ref().and_then(|o| o.file_name());
                        let name = name.map_or("a render".into(), |n| n.to_string_lossy());
                        match &state {
                            JobState::Failed(why) => {
                                self.error = Some(format!("{name} failed: {why}"))
                            }
                            JobState::Done {
                                moved: Some(why), ..
                            } => self.error = Some(format!("{name}: {why}")),
                            _ => {}
                        }
                        j.state = state;
                        self.dirty = true;
                    }
                }
                self.quit_if_closed()
            }
        }
    }

    fn quit_if_closed(&self) -> Vec<Effect> {
        if self.closed && self.unfinished_jobs() == 0 {
            vec![Effect::Quit]
        } else {
            Vec::new()
        }
    }

    fn on_tick(&mut self, now: Instant) -> Vec<Effect> {
        let mut out = Vec::new();
        let due = |t: Option<Instant>| t.is_some_and(|t| now >= t);
        if due(self.retry_at) {
            self.retry_at = None;
            out.push(Effect::CheckFiles { contents: true });
        } else if due(self.next_poll) {
            out.push(Effect::CheckFiles { contents: false });
        }
        if due(self.next_poll) {
            self.next_poll = self.watching.poll.map(|p| now + p);
        }
        if due(self.resize_at) {
            self.resize_at = None;
            out.extend(self.render_preview());
        }
        out
    }

    /// Dragging a zoomed view moves it with the pointer (the image follows the hand);
    /// the wheel zooms as `+` and `-` do (in from the whole frame as `z`).
    fn on_mouse(&mut self, m: MouseInput) -> Vec<Effect> {
        if self.help || self.confirm_quit {
            return Vec::new();
        }
        let (pw, ph) = App::preview_cells(self.size.0, self.size.1);
        match m {
            MouseInput::Press { col, row } => {
                // The pane's inside starts at (1, 1), past its border.
                let inside = (1..=pw).contains(&col) && (1..=ph).contains(&row);
                self.drag_at = inside.then_some((col, row));
                Vec::new()
            }
            MouseInput::Release => {
                self.drag_at = None;
                Vec::new()
            }
            MouseInput::Drag { col, row } => {
                let Some((c0, r0)) = self.drag_at.replace((col, row)) else {
                    return Vec::new();
                };
                let dx = (col as f64 - c0 as f64) / pw as f64;
                let dy = (row as f64 - r0 as f64) / ph as f64;
                if dx == 0.0 && dy == 0.0 {
                    return Vec::new();
                }
                // A finished render is on screen already: moving it renders nothing.
                let (zoom, renders) = match &mut self.viewing {
                    Some(v) => (&mut v.zoom, false),
                    None => (&mut self.zoom, true),
                };
                let Some(z) = zoom else {
                    return Vec::new();
                };
                z.follow(dx, dy);
                self.dirty = true;
                if renders {
                    self.render_preview()
                } else {
                    Vec::new()
                }
            }
            MouseInput::ScrollUp | MouseInput::ScrollDown => {
                let zoomed = match &self.viewing {
                    Some(v) => v.zoom.is_some(),
                    None => self.zoom.is_some(),
                };
                let key = match (m, zoomed) {
                    (MouseInput::ScrollUp, true) => '+',
                    (MouseInput::ScrollUp, false) => 'z',
                    (_, true) => '-',
                    (_, false) => return Vec::new(),
                };
                self.dirty = true;
                self.on_key(KeyInput::Char(key))
            }
        }
    }

    fn on_key(&mut self, c: KeyInput) -> Vec<Effect> {
        if self.confirm_quit {
            self.confirm_quit = false;
            return if matches!(c, KeyInput::Char('q') | KeyInput::Char('y')) {
                vec![Effect::Quit]
            } else {
                Vec::new()
            };
        }
        if self.help && !matches!(c, KeyInput::Char('q')) {
            self.help = false;
            return Vec::new();
        }
        if self.viewing.is_some() && c == KeyInput::Esc {
            self.viewing = None;
            return Vec::new();
        }
        if self.compare.is_some() && c == KeyInput::Esc {
            self.compare = None;
            return Vec::new();
        }
        let native = self.native_scale();
        if let Some(v) = &mut self.viewing {
            // The render is on screen already: zooming it renders nothing.
            if zoom_key(&mut v.zoom, c, native).is_some() {
                return Vec::new();
            }
        } else if let Some(changed) = zoom_key(&mut self.zoom, c, native) {
            return if changed {
                self.render_preview()
            } else {
                Vec::new()
            };
        }
        match c {
            KeyInput::Char('b') => {
                self.compare = match self.compare.take() {
                    Some(_) => None,
                    None => {
                        let (bw, bh) = self.pane_pixels(self.size.0, self.size.1);
                        let (label, error) = match &self.viewing {
                            Some(v) => (v.name.clone(), v.error),
                            None => ("preview".to_string(), self.stats.relative_error),
                        };
                        Some(Compare {
                            b: Pinned {
                                image: Arc::new(self.base_image(bw, bh)),
                                label,
                                error,
                            },
                            mode: CompareMode::Wipe,
                        })
                    }
                };
                Vec::new()
            }
            KeyInput::Char('|') => {
                if let Some(c) = &mut self.compare {
                    c.mode = c.mode.next();
                }
                Vec::new()
            }
            KeyInput::Char('v') => match self.jobs.get(self.selected) {
                Some(Job {
                    id,
                    state: JobState::Done { path, .. },
                    ..
                }) => vec![Effect::LoadImage {
                    id: *id,
                    path: path.clone(),
                }],
                _ => Vec::new(),
            },
            KeyInput::Char('q') | KeyInput::Esc => {
                if self.unfinished_jobs() > 0 {
                    self.confirm_quit = true;
                    Vec::new()
                } else {
                    vec![Effect::Quit]
                }
            }
            KeyInput::Char('?') => {
                self.help = true;
                Vec::new()
            }
            KeyInput::Enter => {
                let Some(desc) = &self.desc else {
                    return Vec::new();
                };
                let id = self.next_job;
                self.next_job += 1;
                self.jobs.push(Job {
                    id,
                    output: None,
                    state: JobState::Queued,
                });
                self.selected = self.jobs.len() - 1;
                vec![Effect::QueueJob {
                    id,
                    desc: desc.clone(),
                    toggles: self.toggles,
                }]
            }
            KeyInput::Char('x') => match self.jobs.get_mut(self.selected) {
                Some(j) if j.unfinished() => {
                    j.state = JobState::Cancelled;
                    vec![Effect::CancelJob(j.id)]
                }
                _ => Vec::new(),
            },
            KeyInput::Up => {
                self.selected = self.selected.saturating_sub(1);
                Vec::new()
            }
            KeyInput::Down => {
                if self.selected + 1 < self.jobs.len() {
                    self.selected += 1;
                }
                Vec::new()
            }
            KeyInput::Left | KeyInput::Right => Vec::new(),
            KeyInput::Char(ch) => match Toggle::from_key(ch) {
                Some(e) if self.desc.as_ref().is_some_and(|d| Toggles::available(d, e)) => {
                    self.toggles.toggle(e);
                    self.render_preview()
                }
                _ => Vec::new(),
            },
        }
    }
}
