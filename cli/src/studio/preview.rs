//! The preview widget: two image rows per terminal cell with '▀' (foreground = upper
//! pixel, background = lower), in truecolor or quantised to the xterm 256-colour cube.

use ratatui::buffer::Buffer;
use ratatui::layout::Rect;
use ratatui::style::Color;
use ratatui::widgets::Widget;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorMode {
    TrueColor,
    Ansi256,
}

impl ColorMode {
    /// COLORTERM=truecolor or 24bit means the terminal takes 24-bit colour.
    pub fn detect() -> ColorMode {
        match std::env::var("COLORTERM") {
            Ok(v) if v.contains("truecolor") || v.contains("24bit") => ColorMode::TrueColor,
            _ => ColorMode::Ansi256,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ColorMode::TrueColor => "truecolor",
            ColorMode::Ansi256 => "256 colours",
        }
    }
}

/// An 8-bit RGB image to show.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PreviewImage {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

impl PreviewImage {
    /// `width` × `height` pixels of one colour.
    pub fn filled(width: u32, height: u32, rgb: [u8; 3]) -> Self {
        PreviewImage {
            width,
            height,
            rgb: rgb.repeat((width * height) as usize),
        }
    }

    pub fn from_film(f: &turboray::film::Film) -> Self {
        PreviewImage {
            width: f.width,
            height: f.height,
            rgb: f.to_rgb8(),
        }
    }

    /// Reduced to fit `cols` × `rows` half-block cells (each pixel the mean of the
    /// pixels it covers); an image that fits already is returned as it is.
    pub fn fitted(&self, cols: u16, rows: u16) -> PreviewImage {
        self.fitted_box(cols as u32, 2 * rows as u32)
    }

    /// Reduced to fit a box of `bw` × `bh` pixels, the aspect kept; left alone if it fits.
    pub fn fitted_box(&self, bw: u32, bh: u32) -> PreviewImage {
        let (w, h) = fit_box(self.width.max(1), self.height.max(1), bw, bh);
        if self.width <= w && self.height <= h {
            return self.clone();
        }
        self.resized(w, h)
    }

    /// Resampled to `w` × `h`: each pixel the mean of the pixels it covers when smaller,
    /// the pixel under it (whole blocks, no blur) when larger.
    pub fn resized(&self, w: u32, h: u32) -> PreviewImage {
        let (w, h) = (w.max(1), h.max(1));
        if self.width == 0 || self.height == 0 {
            return PreviewImage::default();
        }
        let span = |i: u32, out: u32, full: u32| {
            let a = (i as u64 * full as u64 / out as u64) as u32;
            let b = ((i as u64 + 1) * full as u64 / out as u64) as u32;
            (a, b.max(a + 1).min(full))
        };
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            let (y0, y1) = span(y, h, self.height);
            for x in 0..w {
                let (x0, x1) = span(x, w, self.width);
                let mut sum = [0u64; 3];
                for yy in y0..y1 {
                    for xx in x0..x1 {
                        let c = self.at(xx, yy);
                        for k in 0..3 {
                            sum[k] += c[k] as u64;
                        }
                    }
                }
                let n = ((y1 - y0) * (x1 - x0)) as u64;
                rgb.extend(sum.iter().map(|s| ((s + n / 2) / n) as u8));
            }
        }
        PreviewImage {
            width: w,
            height: h,
            rgb,
        }
    }

    /// The pixels of `crop` (clipped to the image).
    pub fn window(&self, crop: turboray::render::Crop) -> PreviewImage {
        let c = crop.within(self.width, self.height);
        let mut rgb = Vec::with_capacity((c.width * c.height * 3) as usize);
        for y in c.y..c.y + c.height {
            let row = ((y * self.width + c.x) * 3) as usize;
            rgb.extend_from_slice(&self.rgb[row..row + (c.width * 3) as usize]);
        }
        PreviewImage {
            width: c.width,
            height: c.height,
            rgb,
        }
    }

    pub fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.width + x) * 3) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }
}

/// Nearest colour of the 6×6×6 cube and the 24 greys (xterm indices 16–255).
pub fn ansi256(c: [u8; 3]) -> u8 {
    let level = |v: u8| -> u8 {
        if v < 48 {
            0
        } else if v < 115 {
            1
        } else {
            (v - 35) / 40
        }
    };
    let cube = [0u8, 95, 135, 175, 215, 255];
    let (r, g, b) = (level(c[0]), level(c[1]), level(c[2]));
    let cube_c = [cube[r as usize], cube[g as usize], cube[b as usize]];
    let grey_i = ((c[0] as u32 + c[1] as u32 + c[2] as u32) / 3).saturating_sub(3) / 10;
    let grey_i = grey_i.min(23) as u8;
    let grey_v = 8 + 10 * grey_i;
    let d = |a: [u8; 3], b: [u8; 3]| -> u32 {
        a.iter()
            .zip(b)
            .map(|(&x, y)| (x as i32 - y as i32).pow(2) as u32)
            .sum()
    };
    if d(c, [grey_v; 3]) < d(c, cube_c) {
        232 + grey_i
    } else {
        16 + 36 * r + 6 * g + b
    }
}

/// Size in pixels that fits `cols × 2·rows` with the image's aspect ratio.
pub fn fit(width: u32, height: u32, cols: u16, rows: u16) -> (u32, u32) {
    fit_box(width, height, cols as u32, 2 * rows as u32)
}

/// Size in pixels that fits a `bw` × `bh` box with the image's aspect ratio.
pub fn fit_box(width: u32, height: u32, bw: u32, bh: u32) -> (u32, u32) {
    let (cw, ch) = (bw as f64, bh as f64);
    if cw < 1.0 || ch < 1.0 {
        return (1, 1);
    }
    let aspect = width as f64 / height as f64;
    let (w, h) = if cw / ch > aspect {
        (ch * aspect, ch)
    } else {
        (cw, cw / aspect)
    };
    ((w.floor() as u32).max(1), (h.floor() as u32).max(1))
}

pub struct Preview<'a> {
    pub image: &'a PreviewImage,
    pub mode: ColorMode,
}

impl Widget for Preview<'_> {
    fn render(self, area: Rect, buf: &mut Buffer) {
        let img = self.image;
        if img.width == 0 || img.height == 0 {
            return;
        }
        let color = |c: [u8; 3]| match self.mode {
            ColorMode::TrueColor => Color::Rgb(c[0], c[1], c[2]),
            ColorMode::Ansi256 => Color::Indexed(ansi256(c)),
        };
        // Centre the image in the area.
        let cols = (img.width as u16).min(area.width);
        let rows = (img.height.div_ceil(2) as u16).min(area.height);
        let x0 = area.x + (area.width - cols) / 2;
        let y0 = area.y + (area.height - rows) / 2;
        for row in 0..rows {
            for col in 0..cols {
                let top = img.at(col as u32, 2 * row as u32);
                let bottom = if 2 * row as u32 + 1 < img.height {
                    img.at(col as u32, 2 * row as u32 + 1)
                } else {
                    [0, 0, 0]
                };
                if let Some(cell) = buf.cell_mut((x0 + col, y0 + row)) {
                    cell.set_char('▀').set_fg(color(top)).set_bg(color(bottom));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_keeps_the_aspect_ratio() {
        assert_eq!(fit(800, 600, 80, 30), (80, 60));
        assert_eq!(fit(800, 600, 200, 30), (80, 60));
        assert_eq!(fit(640, 480, 40, 100), (40, 30));
    }

    #[test]
    fn a_fitted_image_is_the_mean_of_the_pixels_it_covers() {
        // 4×4: each 2×2 block one value, 0, 40, 80, 120 (+1, +2 on green and blue).
        let rgb: Vec<u8> = (0..16u32)
            .flat_map(|i| {
                let v = (((i % 4) / 2 + 2 * ((i / 4) / 2)) * 40) as u8;
                [v, v + 1, v + 2]
            })
            .collect();
        let img = PreviewImage {
            width: 4,
            height: 4,
            rgb,
        };
        // Two cells across, one row: 2×2 pixels.
        let f = img.fitted(2, 1);
        assert_eq!((f.width, f.height), (2, 2));
        assert_eq!(f.rgb, vec![0, 1, 2, 40, 41, 42, 80, 81, 82, 120, 121, 122]);
        // One that fits is left alone.
        assert_eq!(img.fitted(10, 10), img);
    }

    #[test]
    fn resizing_up_repeats_pixels_and_a_window_takes_its_pixels() {
        let img = PreviewImage {
            width: 2,
            height: 1,
            rgb: vec![10, 20, 30, 200, 210, 220],
        };
        let big = img.resized(4, 2);
        assert_eq!((big.width, big.height), (4, 2));
        for y in 0..2 {
            assert_eq!(big.at(0, y), [10, 20, 30]);
            assert_eq!(big.at(1, y), [10, 20, 30]);
            assert_eq!(big.at(2, y), [200, 210, 220]);
            assert_eq!(big.at(3, y), [200, 210, 220]);
        }
        let crop = turboray::render::Crop {
            x: 2,
            y: 1,
            width: 5,
            height: 5,
        };
        let w = big.window(crop);
        assert_eq!((w.width, w.height), (2, 1), "clipped to the image");
        assert_eq!(w.rgb, vec![200, 210, 220, 200, 210, 220]);
    }

    #[test]
    fn ansi256_maps_primaries_and_greys() {
        assert_eq!(ansi256([0, 0, 0]), 16);
        assert_eq!(ansi256([255, 255, 255]), 231);
        assert_eq!(ansi256([255, 0, 0]), 196);
        assert!((232..=255).contains(&ansi256([128, 128, 128])));
    }
}
