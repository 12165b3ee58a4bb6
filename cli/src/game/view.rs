//! What the game draws: the table and a side panel (aim, power, spin, playback, jobs), the
//! ball panel, the help, and the render dialog (table at the moment beside its preview).

use super::app::{Game, Mode};
use super::dialog::Dialog;
use super::table_view::TableView;
use crate::studio::event::JobState;
use crate::studio::graphics::Graphics;
use crate::studio::preview::Preview;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Modifier, Style};
use ratatui::text::Line;
use ratatui::widgets::{Block, Borders, Clear, Paragraph, Wrap};
use ratatui::Frame;

const SIDE: u16 = 34;

pub const HELP: &str = "\
Aiming
  ←/→      aim (Shift: fine)          ↑/↓  power
  Space    strike; again: skip to the end of the shot
  e        spin: arrows move the cue's contact point, 0 centre, e done
  p        balls: ↑/↓ select, a add, x remove, Enter place, t rack 15,
           o pockets on/off
  u        undo the last shot         l    replay the last shot
  +/-      playback speed             w    save table and strike (JSON)
  r        render a moment            ?    help     q  quit
Render dialog
  ←/→      scrub (Shift: fine)        0 $  start / end    [ ]  other shots
  ↑/↓      shutter longer / shorter   c    camera preset
  h/l j/k  orbit round / up-down      +/-  zoom
  m f 5 a  motion blur, motion mask, 5D, antialiasing
  Enter    queue the render (PNG and RAY scene)   Esc  back";

fn gauge(frac: f64, width: usize) -> String {
    let full = ((frac.clamp(0.0, 1.0)) * width as f64).round() as usize;
    format!("{}{}", "█".repeat(full), "░".repeat(width - full))
}

/// The cue ball seen from behind with the contact point: 9 × 5 characters.
fn spin_picture(a: f64, b: f64) -> Vec<String> {
    let (cols, rows) = (9i32, 5i32);
    let (cx, cy) = (
        (a / 0.5 * 4.0).round() as i32 + 4,
        2 - (b / 0.5 * 2.0).round() as i32,
    );
    (0..rows)
        .map(|y| {
            (0..cols)
                .map(|x| {
                    let (dx, dy) = ((x - 4) as f64 / 4.0, (y - 2) as f64 / 2.0);
                    let d = dx.hypot(dy);
                    if x == cx && y == cy {
                        '●'
                    } else if d > 0.85 && d < 1.25 {
                        '·'
                    } else {
                        ' '
                    }
                })
                .collect()
        })
        .collect()
}

fn job_line(j: &super::app::Job) -> String {
    let name = j
        .output
        .as_ref()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "…".into());
    let state = match &j.state {
        JobState::Queued => "queued".to_string(),
        JobState::Running { done, eta_s } => match eta_s {
            Some(e) => format!("{:>3.0}% eta {e:.0} s", done * 100.0),
            None => format!("{:>3.0}%", done * 100.0),
        },
        JobState::Done { seconds, .. } => format!("done {seconds:.1} s"),
        JobState::Failed(_) => "failed".into(),
        JobState::Cancelled => "cancelled".into(),
    };
    format!("{} {state} {name}", j.id)
}

impl Game {
    pub fn draw(&self, f: &mut Frame) {
        self.draw_with(f, None);
    }

    /// Draws the screen, the render dialog's preview through `graphics` when given.
    pub fn draw_with(&self, f: &mut Frame, graphics: Option<&mut Graphics>) {
        let area = f.area();
        if let Mode::Dialog(d) = &self.mode {
            self.draw_dialog(f, area, d, graphics);
            return;
        }
        let rows = Layout::vertical([Constraint::Min(3), Constraint::Length(1)]).split(area);
        let side = if area.width >= 60 { SIDE } else { 0 };
        let cols =
            Layout::horizontal([Constraint::Min(10), Constraint::Length(side)]).split(rows[0]);
        let balls = self.ball_view();
        let aiming = self.playback.is_none() && matches!(self.mode, Mode::Aim | Mode::Spin);
        let selected = match self.mode {
            Mode::Panel { selected, .. } => Some(selected),
            _ => None,
        };
        let table = TableView {
            table: &self.table,
            params: &self.params,
            balls: &balls,
            aim: aiming.then_some(self.aim),
            selected,
            mode: self.color,
        };
        // At the terminal's pixels where it shows images; in half-blocks under the help,
        // which some terminals would not draw over an image.
        let cell = graphics.as_ref().and_then(|g| g.decision().cell_px);
        match (graphics, cell) {
            (Some(g), Some((cw, ch))) if self.mode != Mode::Help => {
                let area = cols[0];
                let image = table.image(
                    area.width as u32 * cw as u32,
                    area.height as u32 * ch as u32,
                );
                g.draw(f, area, &image);
            }
            _ => f.render_widget(table, cols[0]),
        }
        if side > 0 {
            f.render_widget(
                Paragraph::new(self.side_lines()).block(Block::default().borders(Borders::LEFT)),
                cols[1],
            );
        }
        f.render_widget(Paragraph::new(self.message.as_str()), rows[1]);
        match self.mode {
            Mode::Help => {
                let w = 78.min(area.width);
                let h = 18.min(area.height);
                let r = Rect::new(
                    area.x + (area.width - w) / 2,
                    area.y + (area.height - h) / 2,
                    w,
                    h,
                );
                f.render_widget(Clear, r);
                f.render_widget(
                    Paragraph::new(HELP)
                        .wrap(Wrap { trim: false })
                        .block(Block::bordered().title(" keys (any key closes) ")),
                    r,
                );
            }
            Mode::ConfirmQuit => {
                f.render_widget(
                    Paragraph::new("renders are still queued: quit and cancel them? (y/n)")
                        .style(Style::default().add_modifier(Modifier::REVERSED)),
                    rows[1],
                );
            }
            _ => {}
        }
    }

    fn side_lines(&self) -> Vec<Line<'static>> {
        let mut l: Vec<Line> = vec![
            Line::styled(
                " turboray billiard",
                Style::default().add_modifier(Modifier::BOLD),
            ),
            Line::from(format!(
                " shot {} · {} balls",
                self.shots.len() + 1,
                self.balls.len()
            )),
            Line::from(format!(" aim   {:6.1}°", self.aim)),
            Line::from(format!(
                " power {} {:.2} m/s",
                gauge(self.speed / 8.0, 12),
                self.speed
            )),
            Line::from(format!(
                " spin  side {:+.2}  top {:+.2}",
                self.spin.0, self.spin.1
            )),
        ];
        for row in spin_picture(self.spin.0, self.spin.1) {
            l.push(Line::from(format!("       {row}")));
        }
        match (&self.playback, &self.mode) {
            (Some(pb), _) => {
                let end = self.shots[pb.shot].trajectory.end_time();
                l.push(Line::from(format!(
                    " playing ×{}  {:.2} / {:.2} s",
                    self.rate,
                    pb.t.min(end),
                    end
                )));
            }
            (None, Mode::Spin) => l.push(Line::from(" spin: arrows move the contact, e done")),
            (None, Mode::Panel { selected, placing }) => {
                l.push(Line::from(if *placing {
                    " placing: arrows, Enter drops"
                } else {
                    " panel: a add · x remove · Enter place"
                }));
                for (i, b) in self.balls.iter().enumerate() {
                    let mark = if i == *selected { '▶' } else { ' ' };
                    l.push(Line::from(format!(
                        " {mark} {:<8} {:5.3} {:5.3}",
                        b.id, b.pos.x, b.pos.y
                    )));
                }
            }
            _ => l.push(Line::from(format!(" aiming · playback ×{}", self.rate))),
        }
        if let Some(last) = self.shots.last() {
            l.push(Line::from(format!(
                " last: {} events, {:.2} ms",
                last.trajectory.events.len(),
                last.sim_ms
            )));
        }
        if !self.jobs.is_empty() {
            l.push(Line::from(" renders:"));
            for j in self.jobs.iter().rev().take(5) {
                l.push(Line::from(format!(" {}", job_line(j))));
            }
        }
        l.push(Line::from(" ? help · q quit"));
        l
    }

    fn draw_dialog(&self, f: &mut Frame, area: Rect, d: &Dialog, graphics: Option<&mut Graphics>) {
        let rows = Layout::vertical([Constraint::Min(3), Constraint::Length(7)]).split(area);
        let (pw, _) = self.preview_cells();
        let cols =
            Layout::horizontal([Constraint::Min(10), Constraint::Length(pw + 2)]).split(rows[0]);
        let balls = self.ball_view();
        f.render_widget(
            TableView {
                table: &self.table,
                params: &self.params,
                balls: &balls,
                aim: None,
                selected: None,
                mode: self.color,
            },
            cols[0],
        );
        let block = Block::bordered().title(" preview ");
        let inner = block.inner(cols[1]);
        f.render_widget(block, cols[1]);
        match graphics {
            Some(g) => g.draw(f, inner, &d.preview),
            None => f.render_widget(
                Preview {
                    image: &d.preview,
                    mode: self.color,
                },
                inner,
            ),
        }
        let end = self.shots[d.shot].trajectory.end_time();
        let on = |b: bool| if b { "on" } else { "off" };
        let mut lines = vec![
            Line::styled(
                format!(
                    " render a moment · shot {}/{} · t {:.3} / {:.3} s · shutter {:.3} s · camera {}",
                    d.shot + 1,
                    self.shots.len(),
                    d.time,
                    end,
                    d.shutter,
                    d.preset.name()
                ),
                Style::default().add_modifier(Modifier::BOLD),
            ),
            Line::from(format!(
                " [m] motion blur {}  [f] motion mask {}  [5] 5D {}  [a] antialiasing {}",
                on(d.blur),
                on(d.mask),
                on(d.five_d),
                on(d.aa)
            )),
        ];
        match (&d.error, &d.stats) {
            (Some(e), _) => lines.push(Line::from(format!(" {e}"))),
            (None, Some(s)) => {
                let first = d.first_frame_s.map_or(String::new(), |t| {
                    format!(" · first frame {:.0} ms", t * 1e3)
                });
                lines.push(Line::from(format!(
                    " preview {:.0} spp · {} rays · error {:.4} · {:.0} ms{first}",
                    s.spp,
                    s.counters.total(),
                    s.error,
                    s.render_s * 1e3
                )));
                if s.pixels > 0 && d.mask {
                    lines.push(Line::from(format!(
                        " motion mask covers {:.0} % of the pixels",
                        100.0 * s.dynamic_pixels as f64 / s.pixels as f64
                    )));
                }
            }
            _ => lines.push(Line::from(" rendering the preview…")),
        }
        lines.push(Line::from(
            " ←/→ scrub  ↑/↓ shutter  c camera  h/l j/k orbit  +/- zoom  Enter queue  Esc back",
        ));
        if let Some(j) = self.jobs.last() {
            lines.push(Line::from(format!(" last render: {}", job_line(j))));
        }
        f.render_widget(
            Paragraph::new(lines).block(Block::default().borders(Borders::TOP)),
            rows[1],
        );
    }
}
