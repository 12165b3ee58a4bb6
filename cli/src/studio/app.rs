//! The studio's state and its drawing: a pure state machine (keys in, actions out) so
//! that tests drive it without a terminal.

use super::preview::{ColorMode, Preview, PreviewImage};
use super::toggles::{Effect, Toggles};
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::text::{Line, Span};
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Wrap};
use ratatui::Frame;
use std::path::PathBuf;
use std::sync::Arc;
use turboray::accel::KdStats;
use turboray::render::Counters;
use turboray::scene::SceneDesc;

/// What the latest preview frame measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PreviewStats {
    pub counters: Counters,
    pub spp: f64,
    pub error: f64,
    pub render_s: f64,
    pub build_s: f64,
    pub kd: KdStats,
    pub dynamic_pixels: u64,
    pub pixels: u64,
    pub passes: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum JobState {
    Queued,
    Running { done: f64, eta_s: Option<f64> },
    Done { path: PathBuf, seconds: f64 },
    Failed(String),
    Cancelled,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub id: u64,
    pub output: PathBuf,
    pub state: JobState,
}

impl Job {
    pub fn unfinished(&self) -> bool {
        matches!(self.state, JobState::Queued | JobState::Running { .. })
    }
}

/// What the event loop must do after a key.
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    /// The toggles changed: render the preview again.
    RestartPreview,
    /// Render this snapshot at full quality to `output`.
    QueueJob {
        id: u64,
        desc: Arc<SceneDesc>,
        toggles: Toggles,
        output: PathBuf,
    },
    CancelJob(u64),
    Quit,
}

pub struct App {
    pub scene_path: PathBuf,
    pub out_dir: PathBuf,
    /// The last file that parsed; previews and jobs use it.
    pub desc: Option<Arc<SceneDesc>>,
    pub toggles: Toggles,
    pub error: Option<String>,
    pub image: PreviewImage,
    pub stats: PreviewStats,
    pub jobs: Vec<Job>,
    pub selected: usize,
    pub help: bool,
    pub confirm_quit: bool,
    pub color: ColorMode,
    /// False when file-system notifications could not be set up: changes are then found
    /// by polling the files' sizes and modification times only.
    pub notifications: bool,
    next_job: u64,
}

impl App {
    pub fn new(scene_path: PathBuf, out_dir: PathBuf, color: ColorMode) -> App {
        App {
            scene_path,
            out_dir,
            desc: None,
            toggles: Toggles::default(),
            error: None,
            image: PreviewImage::default(),
            stats: PreviewStats::default(),
            jobs: Vec::new(),
            selected: 0,
            help: false,
            confirm_quit: false,
            color,
            notifications: true,
            next_job: 1,
        }
    }

    pub fn unfinished_jobs(&self) -> usize {
        self.jobs.iter().filter(|j| j.unfinished()).count()
    }

    /// A name next to the scene (or in --out-dir) that no earlier render has used.
    pub fn next_output(&self) -> PathBuf {
        let stem = self
            .scene_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "render".into());
        let taken = |p: &PathBuf| p.exists() || self.jobs.iter().any(|j| &j.output == p);
        (1u32..)
            .map(|k| self.out_dir.join(format!("{stem}-{k:03}.png")))
            .find(|p| !taken(p))
            .unwrap_or_else(|| self.out_dir.join(format!("{stem}.png")))
    }

    pub fn on_key(&mut self, c: KeyInput) -> Vec<Action> {
        if self.confirm_quit {
            self.confirm_quit = false;
            return if matches!(c, KeyInput::Char('q') | KeyInput::Char('y')) {
                vec![Action::Quit]
            } else {
                Vec::new()
            };
        }
        if self.help && !matches!(c, KeyInput::Char('q')) {
            self.help = false;
            return Vec::new();
        }
        match c {
            KeyInput::Char('q') | KeyInput::Esc => {
                if self.unfinished_jobs() > 0 {
                    self.confirm_quit = true;
                    Vec::new()
                } else {
                    vec![Action::Quit]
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
                let output = self.next_output();
                self.jobs.push(Job {
                    id,
                    output: output.clone(),
                    state: JobState::Queued,
                });
                self.selected = self.jobs.len() - 1;
                vec![Action::QueueJob {
                    id,
                    desc: desc.clone(),
                    toggles: self.toggles,
                    output,
                }]
            }
            KeyInput::Char('x') => match self.jobs.get_mut(self.selected) {
                Some(j) if j.unfinished() => {
                    j.state = JobState::Cancelled;
                    vec![Action::CancelJob(j.id)]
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
            KeyInput::Char(ch) => match Effect::from_key(ch) {
                Some(e) => {
                    let usable = self.desc.as_ref().is_some_and(|d| Toggles::available(d, e));
                    if usable {
                        self.toggles.toggle(e);
                        vec![Action::RestartPreview]
                    } else {
                        Vec::new()
                    }
                }
                None => Vec::new(),
            },
        }
    }

    pub fn set_job_state(&mut self, id: u64, state: JobState) {
        if let Some(j) = self.jobs.iter_mut().find(|j| j.id == id) {
            // A cancelled job stays cancelled whatever its worker reports afterwards.
            if j.state != JobState::Cancelled {
                j.state = state;
            }
        }
    }

    /// Draws the whole screen.
    pub fn draw(&self, f: &mut Frame) {
        let area = f.area();
        let rows = Layout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Min(3), Constraint::Length(1)])
            .split(area);
        let cols = Layout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Min(20), Constraint::Length(32)])
            .split(rows[0]);
        let title = format!(
            " {} ",
            self.scene_path
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
        );
        let block = Block::default().borders(Borders::ALL).title(title);
        let inner = block.inner(cols[0]);
        f.render_widget(block, cols[0]);
        f.render_widget(
            Preview {
                image: &self.image,
                mode: self.color,
            },
            inner,
        );
        self.draw_side(f, cols[1]);
        let status = match (&self.error, self.confirm_quit) {
            (_, true) => Line::from(Span::styled(
                format!(
                    "{} job(s) unfinished: press q again to quit, any other key to stay",
                    self.unfinished_jobs()
                ),
                Style::default()
                    .fg(Color::Yellow)
                    .add_modifier(Modifier::BOLD),
            )),
            (Some(e), _) => Line::from(Span::styled(e.clone(), Style::default().fg(Color::Red))),
            (None, _) => Line::from(format!(
                "{} · {:.0} spp · error {:.4} · {} · ? help",
                if self.notifications {
                    "watching"
                } else {
                    "polling"
                },
                self.stats.spp,
                self.stats.error,
                self.color.name()
            )),
        };
        f.render_widget(Paragraph::new(status), rows[1]);
        if self.help {
            self.draw_help(f, area);
        }
    }

    /// Preview size in pixels for a terminal of `area` (what `draw` will show).
    pub fn preview_area(area: Rect) -> (u16, u16) {
        let w = area.width.saturating_sub(32).saturating_sub(2);
        let h = area.height.saturating_sub(1).saturating_sub(2);
        (w.max(1), h.max(1))
    }

    fn draw_side(&self, f: &mut Frame, area: Rect) {
        let c = &self.stats.counters;
        let saved_pct = if c.saved + c.shadow > 0 {
            100.0 * c.saved as f64 / (c.saved + c.shadow) as f64
        } else {
            0.0
        };
        let coverage = if self.stats.pixels > 0 {
            100.0 * self.stats.dynamic_pixels as f64 / self.stats.pixels as f64
        } else {
            0.0
        };
        let mrays = if self.stats.render_s > 0.0 {
            c.total() as f64 / self.stats.render_s / 1e6
        } else {
            0.0
        };
        let mut lines = vec![
            Line::from(Span::styled(
                "rays",
                Style::default().add_modifier(Modifier::BOLD),
            )),
            Line::from(format!(" primary   {:>12}", c.primary)),
            Line::from(format!(" shadow    {:>12}", c.shadow)),
            Line::from(format!(" probe     {:>12}", c.probe)),
            Line::from(format!(" reflected {:>12}", c.reflected)),
            Line::from(format!(" refracted {:>12}", c.refracted)),
            Line::from(format!(" mask      {:>12}", c.mask)),
            Line::from(format!(" saved {} ({saved_pct:.1}%)", c.saved)),
            Line::from(format!(" mask cover {coverage:.1}%")),
            Line::from(format!(" {mrays:.1} Mrays/s  {:.2} s", self.stats.render_s)),
            Line::from(format!(
                " spp {:.0}  err {:.4}",
                self.stats.spp, self.stats.error
            )),
            Line::from(format!(
                " kd {} nodes {:.2} MB {:.0} ms",
                self.stats.kd.nodes,
                self.stats.kd.bytes as f64 / 1e6,
                self.stats.build_s * 1e3
            )),
            Line::from(Span::styled(
                "effects",
                Style::default().add_modifier(Modifier::BOLD),
            )),
        ];
        if let Some(d) = &self.desc {
            for e in Effect::ALL {
                let st = self.toggles.state(d, e);
                let style = match st {
                    "on" => Style::default().fg(Color::Green),
                    "off" => Style::default().fg(Color::Red),
                    _ => Style::default().fg(Color::DarkGray),
                };
                lines.push(Line::from(vec![
                    Span::raw(format!(" {} {:<15}", e.key(), e.name())),
                    Span::styled(st, style),
                ]));
            }
        }
        lines.push(Line::from(Span::styled(
            "jobs (Enter queues)",
            Style::default().add_modifier(Modifier::BOLD),
        )));
        for (i, j) in self.jobs.iter().enumerate() {
            let name = j.output.file_name().unwrap_or_default().to_string_lossy();
            let st = match &j.state {
                JobState::Queued => "queued".to_string(),
                JobState::Running { done, eta_s } => match eta_s {
                    Some(e) => format!("{:.0}% eta {:.0}s", done * 100.0, e),
                    None => format!("{:.0}%", done * 100.0),
                },
                JobState::Done { seconds, .. } => format!("done {seconds:.1}s"),
                JobState::Failed(_) => "failed".to_string(),
                JobState::Cancelled => "cancelled".to_string(),
            };
            let marker = if i == self.selected { '>' } else { ' ' };
            lines.push(Line::from(format!("{marker}{name} {st}")));
        }
        let block = Block::default().borders(Borders::ALL).title(" stats ");
        f.render_widget(Paragraph::new(lines).block(block), area);
    }

    fn draw_help(&self, f: &mut Frame, area: Rect) {
        let w = 44.min(area.width);
        let h = 20.min(area.height);
        let r = Rect::new(
            area.x + (area.width - w) / 2,
            area.y + (area.height - h) / 2,
            w,
            h,
        );
        let mut lines: Vec<Line> = Effect::ALL
            .iter()
            .map(|e| Line::from(format!(" {}  toggle {}", e.key(), e.name())))
            .collect();
        lines.extend([
            Line::from(" Enter  queue a full render"),
            Line::from(" x  cancel the selected job"),
            Line::from(" ↑ ↓  select a job"),
            Line::from(" ?  this help (any key closes)"),
            Line::from(" q  quit"),
        ]);
        f.render_widget(Clear, r);
        f.render_widget(
            Paragraph::new(lines)
                .block(Block::default().borders(Borders::ALL).title(" keys "))
                .wrap(Wrap { trim: false }),
            r,
        );
    }
}

/// The keys the studio understands, independent of the terminal library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyInput {
    Char(char),
    Enter,
    Esc,
    Up,
    Down,
}
