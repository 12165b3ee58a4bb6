//! The table seen from above, in half blocks (two square-ish pixels per cell) or at a
//! terminal's own pixels: rails, cushions, felt, pockets, the balls in their colours, and
//! the cue line with a ghost ball where the cue ball would first touch something.

use crate::studio::preview::{ansi256, ColorMode, PreviewImage};
use glam::DVec2;
use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;
use turboray::billiard::{Params, Table};

/// Rail and cushion widths as drawn (m).
const RAIL: f64 = 0.09;
const CUSHION: f64 = 0.035;

const WOOD: [u8; 3] = [96, 52, 22];
const CUSHION_RGB: [u8; 3] = [18, 92, 40];
const FELT: [u8; 3] = [24, 120, 52];
const POCKET: [u8; 3] = [8, 8, 8];
const AIM: [u8; 3] = [235, 235, 220];
const GHOST: [u8; 3] = [150, 170, 150];

pub struct TableView<'a> {
    pub table: &'a Table,
    pub params: &'a Params,
    /// (centre, linear colour, visible)
    pub balls: &'a [(DVec2, [f64; 3], bool)],
    /// The cue ball's aim (degrees), when aiming.
    pub aim: Option<f64>,
    /// Highlighted ball (the panel's selection).
    pub selected: Option<usize>,
    pub mode: ColorMode,
}

/// How the table maps to `w × h` pixels (screen y grows downwards, the table's upwards),
/// fitting the table and its rails.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Layout {
    /// Pixels per metre.
    pub scale: f64,
    /// The pixel position of the table's (0, 0).
    pub origin: DVec2,
}

impl Layout {
    pub fn fit(t: &Table, w: u32, h: u32) -> Layout {
        let m = RAIL + CUSHION;
        let (ext_x, ext_y) = (t.length + 2.0 * m, t.width + 2.0 * m);
        let s = (w as f64 / ext_x).min(h as f64 / ext_y);
        let (used_x, used_y) = (ext_x * s, ext_y * s);
        Layout {
            scale: s,
            origin: DVec2::new(
                0.5 * (w as f64 - used_x) + m * s,
                h as f64 - 0.5 * (h as f64 - used_y) - m * s,
            ),
        }
    }

    pub fn to_pixel(&self, q: DVec2) -> DVec2 {
        DVec2::new(
            self.origin.x + q.x * self.scale,
            self.origin.y - q.y * self.scale,
        )
    }

    pub fn to_table(&self, px: DVec2) -> DVec2 {
        DVec2::new(
            (px.x - self.origin.x) / self.scale,
            (self.origin.y - px.y) / self.scale,
        )
    }
}

/// `over` on `under`, `cover` of it (0–1).
fn blend(under: [u8; 3], over: [u8; 3], cover: f64) -> [u8; 3] {
    [0, 1, 2].map(|k| (under[k] as f64 + (over[k] as f64 - under[k] as f64) * cover).round() as u8)
}

fn to_srgb8(c: [f64; 3]) -> [u8; 3] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Where the cue ball, sent from `from` along `dir`, first touches a ball or a cushion:
/// the distance its centre travels (straight line, the aim's ghost ball).
pub fn first_touch(t: &Table, r: f64, from: DVec2, dir: DVec2, others: &[DVec2]) -> f64 {
    let mut best = f64::INFINITY;
    for (axis, line) in [(0, r), (0, t.length - r), (1, r), (1, t.width - r)] {
        let v = dir[axis];
        if v != 0.0 {
            let d = (line - from[axis]) / v;
            if d > 1e-9 {
                best = best.min(d);
            }
        }
    }
    for &o in others {
        let m = o - from;
        let along = m.dot(dir);
        let miss2 = m.length_squared() - along * along;
        let reach2 = 4.0 * r * r - miss2;
        if along > 0.0 && reach2 >= 0.0 {
            best = best.min(along - reach2.sqrt());
        }
    }
    best.max(0.0)
}

impl TableView<'_> {
    /// The picture, `w × h` pixels, row-major RGB (for half-blocks: balls whole pixels).
    pub fn pixels(&self, w: u32, h: u32) -> Vec<[u8; 3]> {
        self.raster(w, h, false)
    }

    /// The picture at a terminal's own pixels (a graphics protocol): balls, rings and the
    /// ghost ball with smoothed edges.
    pub fn image(&self, w: u32, h: u32) -> PreviewImage {
        PreviewImage {
            width: w,
            height: h,
            rgb: self.raster(w, h, true).concat(),
        }
    }

    /// Edges of discs are blended by the pixel's covered fraction when `smooth`.
    fn raster(&self, w: u32, h: u32, smooth: bool) -> Vec<[u8; 3]> {
        let t = self.table;
        let r = self.params.r;
        let lay = Layout::fit(t, w, h);
        let s = lay.scale;
        let mut img = vec![[0u8, 0, 0]; (w * h) as usize];
        let pockets = t.pockets(self.params);
        // A ball is at least a pixel across.
        let ball_r = r.max(0.55 / s);
        for py in 0..h {
            for px in 0..w {
                let p = lay.to_table(DVec2::new(px as f64 + 0.5, py as f64 + 0.5));
                let inside =
                    |m: f64| p.x >= -m && p.x <= t.length + m && p.y >= -m && p.y <= t.width + m;
                let mut c = if inside(0.0) {
                    FELT
                } else if inside(CUSHION) {
                    CUSHION_RGB
                } else if inside(CUSHION + RAIL) {
                    WOOD
                } else {
                    [0, 0, 0]
                };
                if pockets.iter().any(|(pc, rad)| (p - *pc).length() <= *rad) {
                    c = POCKET;
                }
                img[(py * w + px) as usize] = c;
            }
        }
        let to_px = |q: DVec2| lay.to_pixel(q);
        let dot = |img: &mut Vec<[u8; 3]>, q: DVec2, rad: f64, c: [u8; 3], ring: bool| {
            let cpx = to_px(q);
            let rp = rad * s;
            let (x0, x1) = (
                (cpx.x - rp).floor().max(0.0) as u32,
                ((cpx.x + rp).ceil() as u32).min(w),
            );
            let (y0, y1) = (
                (cpx.y - rp).floor().max(0.0) as u32,
                ((cpx.y + rp).ceil() as u32).min(h),
            );
            for py in y0..y1 {
                for px in x0..x1 {
                    let d = DVec2::new(px as f64 + 0.5, py as f64 + 0.5).distance(cpx);
                    let at = &mut img[(py * w + px) as usize];
                    if smooth {
                        // The covered fraction, from the distance to the edge(s).
                        let inside = (rp - d + 0.5).clamp(0.0, 1.0);
                        let cover = if ring {
                            inside.min((d - (rp - 1.0) + 0.5).clamp(0.0, 1.0))
                        } else {
                            inside
                        };
                        if cover > 0.0 {
                            *at = blend(*at, c, cover);
                        }
                    } else if d <= rp && (!ring || d >= rp - 1.0) {
                        *at = c;
                    }
                }
            }
        };
        if let (Some(aim), Some(&(cue, _, true))) = (self.aim, self.balls.first()) {
            let dir = DVec2::from_angle(aim.to_radians());
            let others: Vec<DVec2> = self.balls[1..]
                .iter()
                .filter(|b| b.2)
                .map(|b| b.0)
                .collect();
            let len = first_touch(t, r, cue, dir, &others);
            let steps = (len * s).ceil() as usize;
            for k in (2..steps).step_by(2) {
                let q = cue + dir * (k as f64 / s);
                let pp = to_px(q);
                if pp.x >= 0.0 && pp.y >= 0.0 && (pp.x as u32) < w && (pp.y as u32) < h {
                    img[(pp.y as u32 * w + pp.x as u32) as usize] = AIM;
                }
            }
            dot(&mut img, cue + dir * len, ball_r, GHOST, true);
        }
        for (i, &(q, color, visible)) in self.balls.iter().enumerate() {
            if visible {
                let c = to_srgb8(color);
                dot(&mut img, q, ball_r, c, false);
                if smooth {
                    // A darker rim: a ball of the felt's colour (the 6) shows too.
                    dot(&mut img, q, ball_r, c.map(|v| v / 3), true);
                }
                if self.selected == Some(i) {
                    dot(&mut img, q, ball_r + 1.5 / s, [255, 255, 255], true);
                }
            }
        }
        img
    }
}

impl Widget for TableView<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let (w, h) = (area.width as u32, 2 * area.height as u32);
        if w == 0 || h == 0 {
            return;
        }
        let img = self.pixels(w, h);
        let color = |c: [u8; 3]| match self.mode {
            ColorMode::TrueColor => Color::Rgb(c[0], c[1], c[2]),
            ColorMode::Ansi256 => Color::Indexed(ansi256(c)),
        };
        for row in 0..area.height as u32 {
            for col in 0..w {
                let top = img[(2 * row * w + col) as usize];
                let bottom = img[((2 * row + 1) * w + col) as usize];
                if let Some(cell) = buf.cell_mut((area.x + col as u16, area.y + row as u16)) {
                    cell.set_char('▀').set_fg(color(top)).set_bg(color(bottom));
                }
            }
        }
    }
}
