//! The zoomed view: which window of how large a frame the pane shows, and the keys that
//! move and scale it.

use super::super::event::KeyInput;
use turboray::render::Crop;

/// A zoomed view: the frame rendered `scale` times the pane's pixels across, and the
/// pane's window of it around a centre (fractions of the frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Zoom {
    pub scale: f64,
    pub cx: f64,
    pub cy: f64,
}

/// Zoom factors: ×2 on `z`, doubled by `+` up to this; halved by `-` until it is 1.
pub const ZOOM_IN: f64 = 2.0;
pub const ZOOM_MAX: f64 = 64.0;

impl Zoom {
    /// The rendered frame and the window shown, for a pane of `w` × `h` pixels.
    pub fn window(&self, w: u32, h: u32) -> (u32, u32, Crop) {
        let times = |n: u32| ((n as f64 * self.scale).round() as u32).max(n);
        self.window_of(w, h, times(w), times(h))
    }

    /// The window of `w` × `h` pixels of a `fw` × `fh` frame around the centre.
    pub fn window_of(&self, w: u32, h: u32, fw: u32, fh: u32) -> (u32, u32, Crop) {
        let (w, h) = (w.min(fw), h.min(fh));
        let crop = Crop {
            x: place(self.cx, fw, w),
            y: place(self.cy, fh, h),
            width: w,
            height: h,
        };
        (fw, fh, crop)
    }

    /// The window of a `width` × `height` image a zoomed view of it shows: 1/scale of it
    /// across, around the centre.
    pub fn image_window(&self, width: u32, height: u32) -> Crop {
        let part = |n: u32| ((n as f64 / self.scale).round() as u32).clamp(1, n.max(1));
        let (w, h) = (part(width), part(height));
        Crop {
            x: place(self.cx, width, w),
            y: place(self.cy, height, h),
            width: w,
            height: h,
        }
    }

    /// Moved by a quarter of the window, kept inside the frame.
    pub(super) fn pan(&mut self, dx: f64, dy: f64) {
        let step = 0.25 / self.scale;
        self.shift(dx * step, dy * step);
    }

    /// Moved with a pointer dragged (dx, dy) fractions of the pane: the image follows it.
    pub(super) fn follow(&mut self, dx: f64, dy: f64) {
        self.shift(-dx / self.scale, -dy / self.scale);
    }

    /// The centre moved by (dx, dy) fractions of the frame, kept inside it.
    fn shift(&mut self, dx: f64, dy: f64) {
        let half = 0.5 / self.scale;
        self.cx = (self.cx + dx).clamp(half, 1.0 - half);
        self.cy = (self.cy + dy).clamp(half, 1.0 - half);
    }
}

/// Where a window of `size` pixels around `c` (a fraction of `full`) starts, kept inside.
fn place(c: f64, full: u32, size: u32) -> u32 {
    let x = (c * full as f64 - size as f64 / 2.0).round();
    x.clamp(0.0, (full - size) as f64) as u32
}

/// The zoom of `full` pixels shown `fitted` across at one pane pixel each.
pub fn one_to_one(full: u32, fitted: u32) -> f64 {
    full as f64 / fitted.max(1) as f64
}

/// A zoom key applied to `zoom`: `z` in (again: out), `+`/`-` scale, `1` one pixel per
/// pane pixel (`native`, the whole frame when that is no zoom), `0` whole, arrows pan while
/// zoomed. None: not a zoom key here; Some(changed).
pub(super) fn zoom_key(zoom: &mut Option<Zoom>, c: KeyInput, native: f64) -> Option<bool> {
    let centre = zoom.map_or((0.5, 0.5), |z| (z.cx, z.cy));
    let at = |scale: f64| {
        let mut z = Zoom {
            scale,
            cx: centre.0,
            cy: centre.1,
        };
        z.pan(0.0, 0.0);
        z
    };
    match (c, zoom.as_mut()) {
        (KeyInput::Char('z'), None) => {
            *zoom = Some(at(ZOOM_IN));
            Some(true)
        }
        (KeyInput::Char('1'), _) => {
            let new = (native > 1.0).then(|| at(native));
            let changed = new != *zoom;
            *zoom = new;
            Some(changed)
        }
        (KeyInput::Char('z' | '0'), Some(_)) => {
            *zoom = None;
            Some(true)
        }
        (KeyInput::Char('0'), None) => Some(false),
        (KeyInput::Char(c @ ('+' | '=' | '-')), Some(z)) => {
            let scale = if c == '-' {
                z.scale / 2.0
            } else {
                z.scale * 2.0
            };
            if scale <= 1.0 {
                *zoom = None;
            } else {
                z.scale = scale.min(ZOOM_MAX);
                z.pan(0.0, 0.0);
            }
            Some(true)
        }
        (KeyInput::Up | KeyInput::Down | KeyInput::Left | KeyInput::Right, Some(z)) => {
            let (dx, dy) = match c {
                KeyInput::Left => (-1.0, 0.0),
                KeyInput::Right => (1.0, 0.0),
                KeyInput::Up => (0.0, -1.0),
                _ => (0.0, 1.0),
            };
            z.pan(dx, dy);
            Some(true)
        }
        _ => None,
    }
}
