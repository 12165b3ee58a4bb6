//! The studio's screen: the preview pane, the stats and effects pane, the job list, the
//! status line and the help overlay, drawn from the state alone.

use super::super::event::JobState;
use super::super::graphics::Graphics;
use super::super::preview::{fit_box, Preview};
use super::super::toggles::Effect;
use super::App;
use ratatui::layout::{Constraint, Direction, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols;
use ratatui::text::{Line, Span};
use ratatui::widgets::{Axis, Block, Borders, Chart, Clear, Dataset, GraphType, Paragraph, Wrap};
use ratatui::Frame;

/// Width of the stats pane, in cells.
pub const SIDE_WIDTH: u16 = 32;
/// Height of the convergence chart, in cells.
const CHART_ROWS: u16 = 5;
/// Job rows the chart must leave room for.
const MIN_JOB_ROWS: u16 = 3;

/// A relative error as a percentage, or a dash before there is an estimate.
fn percent(e: Option<f64>) -> String {
    e.map_or("—".into(), |e| format!("{:.2} %", e * 100.0))
}

/// A count as `950`, `12 k`, `3.4 M` or `1.2 G`.
fn count(n: u64) -> String {
    let x = n as f64;
    if x < 1e4 {
        format!("{n}")
    } else if x < 1e6 {
        format!("{:.0} k", x / 1e3)
    } else if x < 1e9 {
        format!("{:.1} M", x / 1e6)
    } else {
        format!("{:.1} G", x / 1e9)
    }
}

/// Seconds as `850 ms`, `12 s`, `4.2 min` or `3.1 h`.
fn duration(s: f64) -> String {
    if s < 1.0 {
        format!("{:.0} ms", s * 1e3)
    } else if s < 120.0 {
        format!("{s:.0} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl App {
    /// Draws the whole screen, the preview in half-blocks.
    pub fn draw(&self, f: &mut Frame) {
        self.draw_with(f, None);
    }

    /// Draws the whole screen, the preview through `graphics` when given.
    pub fn draw_with(&self, f: &mut Frame, graphics: Option<&mut Graphics>) {
        let area = f.area();
        let status = self.status_line();
        // An error may need more than one row; everything else fits one.
        let status_rows = if self.error.is_some() && !self.confirm_quit {
            let w = area.width.max(1) as usize;
            (status.width().div_ceil(w)).clamp(1, 3) as u16
        } else {
            1
        };
        let rows = Layout::default()
            .direction(Direction::Vertical)
            .constraints([Constraint::Min(3), Constraint::Length(status_rows)])
            .split(area);
        let cols = Layout::default()
            .direction(Direction::Horizontal)
            .constraints([Constraint::Min(20), Constraint::Length(SIDE_WIDTH)])
            .split(rows[0]);
        let name = self
            .scene_path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let block = Block::default()
            .borders(Borders::ALL)
            .title(self.pane_title(&name));
        let block = match self.bottom_title() {
            Some(t) => block.title_bottom(t),
            None => block,
        };
        let inner = block.inner(cols[0]);
        f.render_widget(block, cols[0]);
        let (bw, bh) = self.pane_pixels(self.size.0, self.size.1);
        let image = self.shown_image(bw, bh);
        // Under the help the preview is drawn in half-blocks: an image would show through
        // the help's text in terminals that draw text over images (Konsole).
        match graphics.filter(|_| !self.help) {
            Some(g) => g.draw(f, inner, &image),
            None => {
                // Square pixels onto half blocks of another shape.
                let rows = (image.height as f64 / self.block_aspect).round() as u32;
                let image = if rows == image.height {
                    image
                } else {
                    image.resized(image.width, rows)
                };
                f.render_widget(
                    Preview {
                        image: &image,
                        mode: self.color,
                    },
                    inner,
                )
            }
        }
        self.draw_side(f, cols[1]);
        f.render_widget(Paragraph::new(status).wrap(Wrap { trim: false }), rows[1]);
        if self.help {
            self.draw_help(f, area);
        }
    }

    /// The preview pane's title: the scene, or the finished render shown with its stats,
    /// and the zoom.
    fn pane_title(&self, name: &str) -> String {
        match &self.viewing {
            Some(v) => {
                let zoom = v.zoom.map_or(String::new(), |z| {
                    let c = z.image_window(v.image.width, v.image.height);
                    let label = scale_label(z.scale, z.scale == self.native_scale());
                    format!(" · {label} at {},{}", c.x, c.y)
                });
                format!(" {}{zoom} · Esc back ", v.name)
            }
            None => match self.zoom {
                Some(z) => {
                    let (bw, bh) = self.pane_pixels(self.size.0, self.size.1);
                    let d = self
                        .desc
                        .as_ref()
                        .map(|d| (d.render.width, d.render.height));
                    let (w, h) = d.map_or((1, 1), |(w, h)| fit_box(w, h, bw, bh));
                    let (fw, fh, c) = self.zoom_frame(w, h).unwrap_or_else(|| z.window(w, h));
                    let label = scale_label(z.scale, z.scale == self.native_scale());
                    format!(" {name} · {label} at {},{} of {fw}×{fh} ", c.x, c.y)
                }
                None => format!(" {name} "),
            },
        }
    }

    /// Under the pane: what A and B are when B is pinned, else a finished render's stats.
    fn bottom_title(&self) -> Option<String> {
        let Some(c) = self.compare.as_ref() else {
            return self.viewing.as_ref().map(|v| {
                format!(
                    " {:.1} s · {} rays · err {} ",
                    v.seconds,
                    count(v.rays),
                    percent(v.error)
                )
            });
        };
        let a = match &self.viewing {
            Some(v) => format!("{} {}", v.name, percent(v.error)),
            None => format!("live {}", percent(self.stats.relative_error)),
        };
        Some(format!(
            " A {a} │ B {} {} · {} ",
            c.b.label,
            percent(c.b.error),
            c.mode.name()
        ))
    }

    fn status_line(&self) -> Line<'static> {
        match (&self.error, self.confirm_quit) {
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
                "{} · {:.0} spp · error {} · {} · ? help",
                if self.watching.notifications {
                    "watching"
                } else {
                    "polling"
                },
                self.stats.spp,
                percent(self.stats.relative_error),
                if self.cell_px.is_some() {
                    self.graphics
                } else {
                    self.color.name()
                }
            )),
        }
    }

    /// The figures of the latest preview frame, seven rows.
    fn stat_lines(&self) -> Vec<Line<'static>> {
        let st = &self.stats;
        let c = &st.counters;
        let pct = |a: u64, b: u64| {
            if b > 0 {
                100.0 * a as f64 / b as f64
            } else {
                0.0
            }
        };
        // Only the rays that reached a geometry test count toward throughput.
        let mrays = if st.render_s > 0.0 {
            c.reached_geometry() as f64 / st.render_s / 1e6
        } else {
            0.0
        };
        vec![
            // Light samples not drawn: integrated where nothing could block the light.
            Line::from(format!(
                " primary {} · exact {:.0}%",
                c.primary,
                pct(
                    c.light_samples_integrated,
                    c.light_samples_integrated + c.shadow + c.shadow_facing_away
                )
            )),
            Line::from(format!(
                " shadow {} · {:.0}% by lists",
                c.shadow,
                pct(c.shadow_listed_clear, c.shadow)
            )),
            Line::from(format!(
                " probe {} · saved {:.1}%",
                c.probe,
                pct(c.saved, c.saved + c.shadow)
            )),
            Line::from(format!(
                " refl {} · refr {} · mask {}",
                c.reflected, c.refracted, c.mask
            )),
            Line::from(format!(" {mrays:.1} Mrays/s · {:.2} s", st.render_s)),
            Line::from(format!(
                " {:.0} spp · err {}",
                st.spp,
                percent(st.relative_error)
            )),
            Line::from(format!(
                " mask {:.1}% · {} {} · {:.0} ms",
                pct(st.dynamic_pixels, st.pixels),
                st.accel.kind.name(),
                st.accel.nodes,
                st.build_s * 1e3
            )),
        ]
    }

    /// The forecast line: the time a full-size render needs for the target error.
    fn forecast_line(&self) -> Line<'static> {
        let target = format!("{:.1} %", self.forecast_target() * 100.0);
        let who = if self.target_error.is_some() {
            "jobs to"
        } else {
            "full to"
        };
        Line::from(match self.forecast_seconds() {
            Some(s) => format!(" {who} {target}: ≈ {}", duration(s)),
            None => format!(" {who} {target}: …"),
        })
    }

    /// Estimated error against render time of the current preview, log–log.
    fn draw_chart(&self, f: &mut Frame, area: Rect) {
        let pts: Vec<(f64, f64)> = self
            .stats
            .curve
            .iter()
            .filter(|(t, e)| *t > 0.0 && *e > 0.0)
            .map(|(t, e)| (t.log10(), e.log10()))
            .collect();
        let bounds = |v: &mut dyn Iterator<Item = f64>| {
            let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                (l.min(x), h.max(x))
            });
            if lo <= hi {
                [lo - 0.05, hi.max(lo + 0.1) + 0.05]
            } else {
                [0.0, 1.0]
            }
        };
        let xb = bounds(&mut pts.iter().map(|p| p.0));
        let yb = bounds(&mut pts.iter().map(|p| p.1));
        let label = |v: f64, unit: &str| {
            Span::raw(format!(
                "{}{unit}",
                crate::figures::two_digits(10f64.powf(v))
            ))
        };
        let data = vec![Dataset::default()
            .marker(symbols::Marker::Braille)
            .graph_type(GraphType::Line)
            .style(Style::default().fg(Color::Cyan))
            .data(&pts)];
        let chart = Chart::new(data)
            .x_axis(
                Axis::default()
                    .bounds(xb)
                    .labels([label(xb[0], "s"), label(xb[1], "s")]),
            )
            .y_axis(
                Axis::default()
                    .bounds(yb)
                    .labels([label(yb[0], ""), label(yb[1], "")]),
            );
        f.render_widget(chart, area);
    }

    fn draw_side(&self, f: &mut Frame, area: Rect) {
        let bold = Style::default().add_modifier(Modifier::BOLD);
        let block = Block::default().borders(Borders::ALL).title(" stats ");
        let inner = block.inner(area);
        f.render_widget(block, area);
        let mut top = self.stat_lines();
        top.push(self.forecast_line());
        let effects = self.desc.as_ref().map_or(0, |_| Effect::ALL.len()) as u16;
        // The chart only where the effects and a few jobs still fit under it.
        let chart_rows =
            if inner.height >= top.len() as u16 + CHART_ROWS + effects + 2 + MIN_JOB_ROWS {
                CHART_ROWS
            } else {
                0
            };
        let parts = Layout::default()
            .direction(Direction::Vertical)
            .constraints([
                Constraint::Length(top.len() as u16),
                Constraint::Length(chart_rows),
                Constraint::Min(0),
            ])
            .split(inner);
        f.render_widget(Paragraph::new(top), parts[0]);
        if chart_rows > 0 {
            self.draw_chart(f, parts[1]);
        }
        let area = parts[2];
        let mut lines = vec![Line::from(Span::styled("effects", bold))];
        if let Some(d) = &self.desc {
            for e in Effect::ALL {
                let st = self.toggles.state(d, e);
                let style = match st {
                    "on" => Style::default().fg(Color::Green),
                    "off" => Style::default().fg(Color::Red),
                    "n/a" => Style::default().fg(Color::DarkGray),
                    _ => Style::default().fg(Color::Cyan),
                };
                lines.push(Line::from(vec![
                    Span::raw(format!(" {} {:<15}", e.key(), e.name())),
                    Span::styled(st, style),
                ]));
            }
        }
        lines.push(Line::from(Span::styled(
            format!("jobs ({}; Enter queues)", self.jobs.len()),
            bold,
        )));
        // The rows left show a window of the jobs that holds the selected one.
        let room = (area.height as usize).saturating_sub(lines.len());
        let first = (self.selected + 1).saturating_sub(room.max(1));
        for (i, j) in self.jobs.iter().enumerate().skip(first).take(room) {
            let name = j.output.as_ref().map_or("…".into(), |o| {
                o.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned()
            });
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
        f.render_widget(Paragraph::new(lines), area);
    }

    fn draw_help(&self, f: &mut Frame, area: Rect) {
        let w = 44.min(area.width);
        let h = 25.min(area.height);
        let r = Rect::new(
            area.x + (area.width - w) / 2,
            area.y + (area.height - h) / 2,
            w,
            h,
        );
        let mut lines: Vec<Line> = Effect::ALL
            .iter()
            .map(|e| {
                let verb = if *e == Effect::Accel {
                    "cycle"
                } else {
                    "toggle"
                };
                Line::from(format!(" {}  {verb} {}", e.key(), e.name()))
            })
            .collect();
        lines.extend([
            Line::from(" z  zoom in (again: out) · + -  scale"),
            Line::from(" 1  1:1, a render pixel a screen pixel"),
            Line::from(" arrows  pan the zoom · 0  whole frame"),
            Line::from(" mouse: drag pans the zoom, wheel zooms"),
            Line::from(" Enter  queue a full render"),
            Line::from(" v  show the selected finished render"),
            Line::from(" b  pin what is shown as B (again: unpin)"),
            Line::from(" |  wipe / side by side / difference ×4"),
            Line::from(" ↑ ↓  select a job · x  cancel it"),
            Line::from(" ?  this help (any key closes)"),
            Line::from(" Esc  back from a render or B · q  quit"),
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

/// A zoom factor as the title shows it: `1:1` at one pixel per pane pixel, else ×2, ×2.5.
fn scale_label(scale: f64, native: bool) -> String {
    if native {
        "1:1".into()
    } else if scale.fract() == 0.0 {
        format!("×{scale}")
    } else {
        format!("×{scale:.1}")
    }
}
