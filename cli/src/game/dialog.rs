//! The "render a moment" dialog: which moment of the recorded game, seen from where, with
//! which shutter and effects; its preview; and the scene it queues.

use super::event::{Key, Press};
use crate::studio::event::PreviewStats;
use crate::studio::preview::PreviewImage;
use turboray::billiard::export::{Camera, Moment, Preset};
use turboray::billiard::Table;

/// Scrub steps: a frame at 30 per second, a tenth of it with Shift.
pub const FRAME: f64 = 1.0 / 30.0;
/// Shutter lengths the ↑/↓ keys move between (s).
pub const SHUTTER_MIN: f64 = 0.005;
pub const SHUTTER_MAX: f64 = 2.0;

#[derive(Clone, Debug, PartialEq)]
pub struct Dialog {
    /// Index of the recorded shot.
    pub shot: usize,
    /// The moment (the shutter closes here).
    pub time: f64,
    pub preset: Preset,
    pub camera: Camera,
    pub shutter: f64,
    pub aa: bool,
    pub blur: bool,
    pub mask: bool,
    pub five_d: bool,
    pub preview: PreviewImage,
    pub stats: Option<PreviewStats>,
    pub error: Option<String>,
    /// How long the newest preview's first frame took from the request (s).
    pub first_frame_s: Option<f64>,
}

/// What a key did to the dialog.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// The moment changed: preview it again.
    Changed,
    /// Nothing the preview depends on changed.
    Same,
    Queue,
    Close,
}

impl Dialog {
    pub fn new(shot: usize, time: f64, table: &Table) -> Dialog {
        let preset = Preset::End;
        Dialog {
            shot,
            time,
            preset,
            camera: preset.camera(table),
            shutter: 0.1,
            aa: false,
            blur: true,
            mask: false,
            five_d: false,
            preview: PreviewImage::default(),
            stats: None,
            error: None,
            first_frame_s: None,
        }
    }

    /// The moment to render at `width × height`.
    pub fn moment(&self, width: u32, height: u32) -> Moment {
        Moment {
            time: self.time,
            shutter: if self.blur {
                self.shutter.min(self.time)
            } else {
                0.0
            },
            camera: self.camera,
            width,
            height,
            aa: self.aa,
            motion_samples: 16,
            mask: self.mask,
            five_d: if self.five_d { 64 } else { 0 },
            ramp: 0.0,
        }
    }

    /// Handles a key; `shots` is how many shots were recorded and `end` the length of the
    /// selected one (s).
    pub fn key(
        &mut self,
        p: Press,
        table: &Table,
        shots: usize,
        end: impl Fn(usize) -> f64,
    ) -> Outcome {
        let step = if p.fine { 0.1 * FRAME } else { FRAME };
        let before = (
            self.shot,
            self.time.to_bits(),
            self.camera,
            self.shutter.to_bits(),
        );
        let flags = (self.aa, self.blur, self.mask, self.five_d);
        match p.key {
            Key::Esc | Key::Char('q') => return Outcome::Close,
            Key::Enter => return Outcome::Queue,
            Key::Left => self.time = (self.time - step).max(0.0),
            Key::Right => self.time = (self.time + step).min(end(self.shot)),
            Key::Up => self.shutter = (self.shutter * 1.25).min(SHUTTER_MAX),
            Key::Down => self.shutter = (self.shutter / 1.25).max(SHUTTER_MIN),
            Key::Char('[') if self.shot > 0 => {
                self.shot -= 1;
                self.time = self.time.min(end(self.shot));
            }
            Key::Char(']') if self.shot + 1 < shots => {
                self.shot += 1;
                self.time = self.time.min(end(self.shot));
            }
            Key::Char('0') => self.time = 0.0,
            Key::Char('$') => self.time = end(self.shot),
            Key::Char('c') => {
                let i = Preset::ALL
                    .iter()
                    .position(|&q| q == self.preset)
                    .unwrap_or(0);
                self.preset = Preset::ALL[(i + 1) % Preset::ALL.len()];
                self.camera = self.preset.camera(table);
            }
            Key::Char('h') => self.camera = self.camera.orbit(-10f64.to_radians(), 0.0, 1.0),
            Key::Char('l') => self.camera = self.camera.orbit(10f64.to_radians(), 0.0, 1.0),
            Key::Char('j') => self.camera = self.camera.orbit(0.0, -5f64.to_radians(), 1.0),
            Key::Char('k') => self.camera = self.camera.orbit(0.0, 5f64.to_radians(), 1.0),
            Key::Char('+') | Key::Char('=') => self.camera = self.camera.orbit(0.0, 0.0, 0.9),
            Key::Char('-') => self.camera = self.camera.orbit(0.0, 0.0, 1.0 / 0.9),
            Key::Char('a') => self.aa = !self.aa,
            Key::Char('m') => self.blur = !self.blur,
            Key::Char('f') => self.mask = !self.mask,
            Key::Char('5') => self.five_d = !self.five_d,
            _ => {}
        }
        let after = (
            self.shot,
            self.time.to_bits(),
            self.camera,
            self.shutter.to_bits(),
        );
        if before != after || flags != (self.aa, self.blur, self.mask, self.five_d) {
            Outcome::Changed
        } else {
            Outcome::Same
        }
    }
}
