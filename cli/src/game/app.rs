//! The game as a pure state machine: events in, effects out, nothing else touched. The
//! shell in `game::run` carries the effects out and draws [`Game::draw`].

use super::dialog::{Dialog, Outcome};
use super::event::{Effect, Event, Key, Press};
use super::shot_file::{self, ShotSpec};
use crate::studio::event::JobState;
use crate::studio::preview::ColorMode;
use glam::DVec2;
use std::cell::RefCell;
use std::path::PathBuf;
use std::sync::Arc;
use turboray::billiard::export::{self, Moment};
use turboray::billiard::markings::BallTextures;
use turboray::billiard::{
    layouts, simulate, Ball, Motion, Params, Shot, Strike, Table, Trajectory,
};

/// Aim steps (degrees) and power steps (m/s of the struck ball).
const AIM_STEP: f64 = 2.0;
const AIM_FINE: f64 = 0.1;
const SPEED_STEP: f64 = 0.25;
const SPEED_MAX: f64 = 8.0;
const SPIN_STEP: f64 = 0.05;
/// A placed ball moves by 1 cm a press (1 mm with Shift).
const PLACE_STEP: f64 = 0.01;
const PLACE_FINE: f64 = 0.001;
/// Playback rates `+`/`-` move between.
const RATES: [f64; 7] = [0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0];

/// A shot of the game: the table before it, and what happened.
#[derive(Clone, Debug, PartialEq)]
pub struct Played {
    pub spec: ShotSpec,
    pub trajectory: Trajectory,
    /// How long the simulation took (ms): the shell measures and the view shows it.
    pub sim_ms: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub id: u64,
    pub output: Option<PathBuf>,
    pub scene: Option<PathBuf>,
    pub state: JobState,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Mode {
    Aim,
    /// Arrows move the cue's contact point on the ball.
    Spin,
    /// The ball panel: a selected ball, possibly being moved.
    Panel {
        selected: usize,
        placing: bool,
    },
    Help,
    Dialog(Box<Dialog>),
    ConfirmQuit,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Playback {
    pub shot: usize,
    pub t: f64,
}

pub struct Game {
    pub table: Table,
    pub params: Params,
    /// The balls at rest, as the next shot starts.
    pub balls: Vec<Ball>,
    pub aim: f64,
    pub speed: f64,
    /// The cue's contact point: a to the right, b up, in radii.
    pub spin: (f64, f64),
    pub mode: Mode,
    pub shots: Vec<Played>,
    pub playback: Option<Playback>,
    pub rate: f64,
    pub room: String,
    /// The room is generated: each shot's moments are rendered in the room generated for
    /// its own table (pockets on or off), not in `room`.
    pub room_for_table: bool,
    /// Where the room's relative file references resolve from.
    pub room_path: PathBuf,
    /// The marked balls' textures, made once.
    textures: RefCell<BallTextures>,
    pub render_size: (u32, u32),
    /// A cell's pixels when the dialog's preview is drawn as an image (None: half-blocks).
    pub cell_px: Option<(u16, u16)>,
    pub jobs: Vec<Job>,
    next_job: u64,
    generation: u64,
    pub size: (u16, u16),
    pub message: String,
    pub color: ColorMode,
    dirty: bool,
    /// The terminal went away: the game ends when its queued renders have.
    closed: bool,
}

impl Game {
    pub fn new(spec: Option<ShotSpec>, room: String, room_path: PathBuf, color: ColorMode) -> Game {
        let (table, params, balls, strike) = match spec {
            Some(s) => (
                s.shot.table,
                s.shot.params,
                s.shot.balls,
                Some(s.shot.strike),
            ),
            None => {
                let t = Table::default();
                (t, Params::default(), layouts::four_balls(&t), None)
            }
        };
        let (aim, speed, spin) = match strike {
            Some(s) => (s.angle, s.speed, (s.a, s.b)),
            None => (0.0, 2.0, (0.0, 0.0)),
        };
        Game {
            table,
            params,
            balls,
            aim,
            speed,
            spin,
            mode: Mode::Aim,
            shots: Vec::new(),
            playback: None,
            rate: 1.0,
            room,
            room_for_table: false,
            room_path,
            textures: Default::default(),
            render_size: (800, 500),
            cell_px: None,
            jobs: Vec::new(),
            next_job: 1,
            generation: 0,
            size: (80, 24),
            message: "←/→ aim  ↑/↓ power  Space strike  ? help".into(),
            color,
            dirty: true,
            closed: false,
        }
    }

    pub fn take_dirty(&mut self) -> bool {
        std::mem::take(&mut self.dirty)
    }

    pub fn terminal_closed(&self) -> bool {
        self.closed
    }

    pub fn unfinished_jobs(&self) -> bool {
        self.jobs
            .iter()
            .any(|j| matches!(j.state, JobState::Queued | JobState::Running { .. }))
    }

    fn quit_if_closed(&self) -> Vec<Effect> {
        if self.closed && !self.unfinished_jobs() {
            vec![Effect::Quit]
        } else {
            Vec::new()
        }
    }

    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The shot the current aim, power and spin make.
    pub fn shot(&self) -> Shot {
        Shot {
            table: self.table,
            params: self.params,
            balls: self.balls.clone(),
            strike: Strike {
                ball: 0,
                speed: self.speed,
                angle: self.aim,
                a: self.spin.0,
                b: self.spin.1,
            },
        }
    }

    /// Where every ball is drawn now: during playback from the trajectory, in the dialog
    /// at its moment, otherwise at rest. (position, colour, visible)
    pub fn ball_view(&self) -> Vec<(DVec2, [f64; 3], bool)> {
        let at = |p: &Played, t: f64| -> Vec<(DVec2, [f64; 3], bool)> {
            p.spec
                .shot
                .balls
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    let s = p.trajectory.state(i, t);
                    (s.pos, b.color, s.motion != Motion::Pocketed)
                })
                .collect()
        };
        if let Mode::Dialog(d) = &self.mode {
            return at(&self.shots[d.shot], d.time);
        }
        if let Some(pb) = &self.playback {
            return at(&self.shots[pb.shot], pb.t);
        }
        self.balls.iter().map(|b| (b.pos, b.color, true)).collect()
    }

    pub fn update(&mut self, event: Event) -> Vec<Effect> {
        self.dirty = true;
        match event {
            Event::Resize { width, height } => {
                self.size = (width, height);
                self.refresh_preview()
            }
            Event::Tick(dt) => {
                self.dirty = false;
                if let Some(pb) = &mut self.playback {
                    pb.t += dt * self.rate;
                    self.dirty = true;
                    let end = self.shots[pb.shot].trajectory.end_time();
                    if pb.t >= end {
                        self.finish_playback();
                    }
                }
                Vec::new()
            }
            Event::Key(p) => self.key(p),
            Event::Terminated => vec![Effect::Quit],
            // Queued renders are the player's work: they finish first.
            Event::TerminalClosed => {
                self.closed = true;
                self.quit_if_closed()
            }
            Event::Preview {
                generation,
                image,
                stats,
                since_asked_s,
            } => {
                if let (Mode::Dialog(d), true) = (&mut self.mode, generation == self.generation) {
                    d.preview = image;
                    d.stats = Some(*stats);
                    d.error = None;
                    if d.first_frame_s.is_none() {
                        d.first_frame_s = Some(since_asked_s);
                    }
                } else {
                    self.dirty = false;
                }
                Vec::new()
            }
            Event::PreviewFailed {
                generation,
                message,
            } => {
                if let (Mode::Dialog(d), true) = (&mut self.mode, generation == self.generation) {
                    d.error = Some(message);
                }
                Vec::new()
            }
            Event::JobNamed { id, output, scene } => {
                if let Some(j) = self.jobs.iter_mut().find(|j| j.id == id) {
                    j.output = Some(output);
                    j.scene = Some(scene);
                }
                Vec::new()
            }
            Event::Job { id, state } => {
                if let Some(j) = self.jobs.iter_mut().find(|j| j.id == id) {
                    if let JobState::Done {
                        path,
                        seconds,
                        moved,
                        ..
                    } = &state
                    {
                        self.message = match moved {
                            None => format!("rendered {} in {seconds:.1} s", path.display()),
                            Some(why) => format!("rendered in {seconds:.1} s: {why}"),
                        };
                    }
                    if let JobState::Failed(why) = &state {
                        self.message = format!("render failed: {why}");
                    }
                    j.state = state;
                }
                self.quit_if_closed()
            }
            Event::Saved(r) => {
                self.message = match r {
                    Ok(p) => format!("saved {}", p.display()),
                    Err(e) => format!("not saved: {e}"),
                };
                Vec::new()
            }
        }
    }

    fn finish_playback(&mut self) {
        let Some(pb) = self.playback.take() else {
            return;
        };
        // Replays of older shots do not change the table.
        if pb.shot + 1 != self.shots.len() || !self.balls_are_before(pb.shot) {
            return;
        }
        let played = &self.shots[pb.shot];
        let end = played.trajectory.end_time();
        let mut balls = Vec::new();
        for (i, b) in played.spec.shot.balls.iter().enumerate() {
            let s = played.trajectory.state(i, end);
            if s.motion == Motion::Pocketed {
                if i == 0 {
                    balls.push(Ball {
                        pos: self.free_spot(
                            &balls,
                            DVec2::new(0.25 * self.table.length, 0.5 * self.table.width),
                        ),
                        ..b.clone()
                    });
                }
                continue;
            }
            balls.push(Ball {
                pos: s.pos,
                ..b.clone()
            });
        }
        self.balls = balls;
        self.message = format!(
            "shot {}: {} events, simulated in {:.2} ms; r renders a moment, u undoes",
            pb.shot + 1,
            played.trajectory.events.len(),
            played.sim_ms
        );
    }

    /// Whether the table is still as it was before shot `k` (so its end may replace it).
    fn balls_are_before(&self, k: usize) -> bool {
        self.shots[k].spec.shot.balls == self.balls
    }

    /// The spot nearest `want` (searching outwards along x) where a ball fits.
    fn free_spot(&self, others: &[Ball], want: DVec2) -> DVec2 {
        let r = self.params.r;
        let fits = |p: DVec2| {
            p.x >= r
                && p.x <= self.table.length - r
                && p.y >= r
                && p.y <= self.table.width - r
                && others
                    .iter()
                    .all(|o| (o.pos - p).length() >= 2.0 * r + 1e-6)
                && self
                    .table
                    .pockets(&self.params)
                    .iter()
                    .all(|(c, rad)| (p - *c).length() > *rad)
        };
        for k in 0..2000 {
            let d = (k as f64) * 0.5 * r;
            for p in [
                want + DVec2::new(d, 0.0),
                want - DVec2::new(d, 0.0),
                want + DVec2::new(0.0, d),
                want - DVec2::new(0.0, d),
            ] {
                if fits(p) {
                    return p;
                }
            }
        }
        want
    }

    fn key(&mut self, p: Press) -> Vec<Effect> {
        match &mut self.mode {
            Mode::Help => {
                self.mode = Mode::Aim;
                Vec::new()
            }
            Mode::ConfirmQuit => {
                if p.key == Key::Char('y') || p.key == Key::Char('q') {
                    return vec![Effect::Quit];
                }
                self.mode = Mode::Aim;
                Vec::new()
            }
            Mode::Dialog(_) => self.dialog_key(p),
            Mode::Panel { .. } => self.panel_key(p),
            Mode::Spin => {
                let (a, b) = &mut self.spin;
                match p.key {
                    Key::Left => *a -= SPIN_STEP,
                    Key::Right => *a += SPIN_STEP,
                    Key::Up => *b += SPIN_STEP,
                    Key::Down => *b -= SPIN_STEP,
                    Key::Char('0') => (*a, *b) = (0.0, 0.0),
                    Key::Char('e') | Key::Esc | Key::Enter => self.mode = Mode::Aim,
                    _ => {}
                }
                // Keep the contact inside the miscue limit.
                let len = a.hypot(*b);
                let lim = turboray::billiard::MISCUE_LIMIT;
                if len > lim {
                    *a *= lim / len;
                    *b *= lim / len;
                }
                Vec::new()
            }
            Mode::Aim => self.aim_key(p),
        }
    }

    fn aim_key(&mut self, p: Press) -> Vec<Effect> {
        let aim_step = if p.fine { AIM_FINE } else { AIM_STEP };
        match p.key {
            Key::Char('q') => {
                if self.unfinished_jobs() {
                    self.mode = Mode::ConfirmQuit;
                } else {
                    return vec![Effect::Quit];
                }
            }
            Key::Char('?') => self.mode = Mode::Help,
            Key::Left => self.aim = (self.aim + aim_step).rem_euclid(360.0),
            Key::Right => self.aim = (self.aim - aim_step).rem_euclid(360.0),
            Key::Up => self.speed = (self.speed + SPEED_STEP).min(SPEED_MAX),
            Key::Down => self.speed = (self.speed - SPEED_STEP).max(SPEED_STEP),
            Key::Char('+') | Key::Char('=') => self.rate = step_rate(self.rate, 1),
            Key::Char('-') => self.rate = step_rate(self.rate, -1),
            Key::Char(' ') if self.playback.is_none() => self.strike(),
            Key::Char(' ') => {
                // A second Space skips to the end of the shot.
                if let Some(pb) = &mut self.playback {
                    pb.t = f64::INFINITY;
                }
                self.finish_playback();
            }
            Key::Char('e') if self.playback.is_none() => self.mode = Mode::Spin,
            Key::Char('p') if self.playback.is_none() => {
                self.mode = Mode::Panel {
                    selected: 0,
                    placing: false,
                }
            }
            Key::Char('u') if self.playback.is_none() => self.undo(),
            Key::Char('l') if !self.shots.is_empty() => {
                self.playback = Some(Playback {
                    shot: self.shots.len() - 1,
                    t: 0.0,
                });
                self.message = "replaying the last shot".into();
            }
            Key::Char('w') => {
                let spec = ShotSpec {
                    shot: self.shot(),
                    sample_times: Vec::new(),
                };
                return vec![Effect::SaveShot {
                    text: shot_file::to_json(&spec),
                }];
            }
            Key::Char('r') => {
                if self.shots.is_empty() {
                    self.message = "play a shot first: r renders a moment of the game".into();
                } else {
                    let k = self.playback.map_or(self.shots.len() - 1, |p| p.shot);
                    let end = self.shots[k].trajectory.end_time();
                    let t = self.playback.map_or(0.3f64.min(end), |p| p.t.min(end));
                    self.playback = None;
                    self.mode = Mode::Dialog(Box::new(Dialog::new(k, t, &self.table)));
                    return self.refresh_preview();
                }
            }
            _ => {}
        }
        Vec::new()
    }

    fn strike(&mut self) {
        let shot = self.shot();
        let start = std::time::Instant::now();
        match simulate(&shot) {
            Ok(trajectory) => {
                let sim_ms = start.elapsed().as_secs_f64() * 1e3;
                self.shots.push(Played {
                    spec: ShotSpec {
                        shot,
                        sample_times: Vec::new(),
                    },
                    trajectory,
                    sim_ms,
                });
                self.playback = Some(Playback {
                    shot: self.shots.len() - 1,
                    t: 0.0,
                });
                self.message = "Space skips to the end, +/- playback speed".into();
            }
            Err(e) => self.message = format!("cannot play this shot: {e}"),
        }
    }

    fn undo(&mut self) {
        match self.shots.pop() {
            Some(last) => {
                self.balls = last.spec.shot.balls;
                self.message = format!("undid shot {}", self.shots.len() + 1);
            }
            None => self.message = "nothing to undo".into(),
        }
    }

    fn panel_key(&mut self, p: Press) -> Vec<Effect> {
        let Mode::Panel { selected, placing } = &mut self.mode else {
            return Vec::new();
        };
        let (mut sel, mut placing_now) = (*selected, *placing);
        let step = if p.fine { PLACE_FINE } else { PLACE_STEP };
        if placing_now {
            let mut pos = self.balls[sel].pos;
            match p.key {
                Key::Left => pos.x -= step,
                Key::Right => pos.x += step,
                Key::Up => pos.y += step,
                Key::Down => pos.y -= step,
                Key::Enter | Key::Esc => placing_now = false,
                _ => {}
            }
            let r = self.params.r;
            pos.x = pos.x.clamp(r, self.table.length - r);
            pos.y = pos.y.clamp(r, self.table.width - r);
            let others: Vec<Ball> = self
                .balls
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != sel)
                .map(|(_, b)| b.clone())
                .collect();
            let clear = others.iter().all(|o| (o.pos - pos).length() >= 2.0 * r);
            if clear {
                self.balls[sel].pos = pos;
            } else {
                self.message = "a ball is in the way".into();
            }
        } else {
            match p.key {
                Key::Up => sel = sel.saturating_sub(1),
                Key::Down => sel = (sel + 1).min(self.balls.len() - 1),
                Key::Enter => placing_now = true,
                Key::Char('a') => {
                    let n = self.balls.len();
                    let centre = DVec2::new(0.75 * self.table.length, 0.5 * self.table.width);
                    let pos = self.free_spot(&self.balls, centre);
                    let id = (1..)
                        .map(|k| format!("ball{k}"))
                        .find(|id| self.balls.iter().all(|b| &b.id != id))
                        .unwrap_or_default();
                    self.balls.push(Ball {
                        id,
                        color: layouts::PALETTE[(n - 1) % layouts::PALETTE.len()],
                        pos,
                    });
                    sel = n;
                }
                Key::Char('o') => {
                    let with = Table {
                        pockets: !self.table.pockets,
                        ..self.table
                    };
                    let blocked = with
                        .pockets(&self.params)
                        .iter()
                        .any(|(c, rad)| self.balls.iter().any(|b| (b.pos - *c).length() <= *rad));
                    if blocked {
                        self.message = "a ball is where a pocket would be".into();
                    } else {
                        self.table = with;
                        self.message =
                            format!("pockets {}", if with.pockets { "on" } else { "off" });
                    }
                }
                Key::Char('t') => {
                    self.balls = layouts::rack(&self.table, &self.params);
                    sel = 0;
                    self.message = "racked fifteen balls: a break".into();
                }
                Key::Char('x') | Key::Delete | Key::Backspace => {
                    if sel == 0 {
                        self.message = "the cue ball stays".into();
                    } else {
                        self.balls.remove(sel);
                        sel = sel.min(self.balls.len() - 1);
                    }
                }
                Key::Char('p') | Key::Esc => {
                    self.mode = Mode::Aim;
                    return Vec::new();
                }
                _ => {}
            }
        }
        self.mode = Mode::Panel {
            selected: sel,
            placing: placing_now,
        };
        Vec::new()
    }

    fn dialog_key(&mut self, p: Press) -> Vec<Effect> {
        let Mode::Dialog(d) = &mut self.mode else {
            return Vec::new();
        };
        let ends: Vec<f64> = self.shots.iter().map(|s| s.trajectory.end_time()).collect();
        match d.key(p, &self.table, self.shots.len(), |k| ends[k]) {
            Outcome::Close => {
                self.mode = Mode::Aim;
                self.generation += 1;
                Vec::new()
            }
            Outcome::Same => Vec::new(),
            Outcome::Changed => self.refresh_preview(),
            Outcome::Queue => self.queue(),
        }
    }

    /// The scene of the dialog's moment at `width × height`, as text and as parsed.
    pub fn moment_scene(
        &self,
        m: &Moment,
        shot: usize,
    ) -> Result<(String, turboray::scene::SceneDesc), String> {
        let played = &self.shots[shot];
        let s = &played.spec.shot;
        let room = if self.room_for_table {
            std::borrow::Cow::Owned(export::room_ray(&s.table, &s.params))
        } else {
            std::borrow::Cow::Borrowed(&self.room)
        };
        let text = export::moment_ray(&room, &played.trajectory, &s.balls, m)?;
        let desc = self
            .textures
            .borrow_mut()
            .load(&self.room_path, &text, &s.balls)
            .map_err(|e| e.to_string())?;
        Ok((text, desc))
    }

    /// The preview pane's size in cells (the right part of the dialog screen).
    pub fn preview_cells(&self) -> (u16, u16) {
        let (w, h) = self.size;
        ((w / 2).saturating_sub(2), h.saturating_sub(9))
    }

    fn refresh_preview(&mut self) -> Vec<Effect> {
        let Mode::Dialog(d) = &self.mode else {
            return Vec::new();
        };
        let (cols, rows) = self.preview_cells();
        let (fw, fh) = self.render_size;
        let (w, h) = match self.cell_px {
            Some((cw, ch)) => crate::studio::preview::fit_box(
                fw,
                fh,
                cols as u32 * cw as u32,
                rows as u32 * ch as u32,
            ),
            None => crate::studio::preview::fit(fw, fh, cols, rows),
        };
        let m = d.moment(w, h);
        let shot = d.shot;
        self.generation += 1;
        let generation = self.generation;
        let result = self.moment_scene(&m, shot);
        let Mode::Dialog(d) = &mut self.mode else {
            return Vec::new();
        };
        d.first_frame_s = None;
        match result {
            Ok((_, desc)) => vec![Effect::RenderPreview {
                generation,
                desc: Arc::new(desc),
                width: w,
                height: h,
            }],
            Err(e) => {
                d.error = Some(e);
                Vec::new()
            }
        }
    }

    fn queue(&mut self) -> Vec<Effect> {
        let Mode::Dialog(d) = &self.mode else {
            return Vec::new();
        };
        let (w, h) = self.render_size;
        let m = d.moment(w, h);
        match self.moment_scene(&m, d.shot) {
            Ok((text, desc)) => {
                let balls = &self.shots[d.shot].spec.shot.balls;
                let textures = self.textures.borrow_mut().files(balls);
                let id = self.next_job;
                self.next_job += 1;
                self.jobs.push(Job {
                    id,
                    output: None,
                    scene: None,
                    state: JobState::Queued,
                });
                self.message = format!("queued render {id} ({w}x{h})");
                vec![Effect::QueueJob {
                    id,
                    desc: Arc::new(desc),
                    scene_text: text,
                    textures,
                }]
            }
            Err(e) => {
                self.message = format!("cannot render this moment: {e}");
                Vec::new()
            }
        }
    }
}

fn step_rate(rate: f64, dir: i32) -> f64 {
    let i = RATES.iter().position(|&r| r == rate).unwrap_or(3) as i32;
    RATES[(i + dir).clamp(0, RATES.len() as i32 - 1) as usize]
}
