//! A/B compare: an image pinned as B (`b`) drawn against the live A, as a wipe, side by
//! side or as their difference ×4 (`|` cycles), each with its error estimate.

use super::super::preview::PreviewImage;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompareMode {
    /// A's left half beside B's right half, at the same pixels.
    Wipe,
    /// A and B whole, each in half the pane.
    SideBySide,
    /// |A − B| ×4 per channel: black where they agree.
    Difference,
}

impl CompareMode {
    pub fn next(self) -> CompareMode {
        match self {
            CompareMode::Wipe => CompareMode::SideBySide,
            CompareMode::SideBySide => CompareMode::Difference,
            CompareMode::Difference => CompareMode::Wipe,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            CompareMode::Wipe => "wipe",
            CompareMode::SideBySide => "side by side",
            CompareMode::Difference => "difference ×4",
        }
    }
}

/// The pinned image and what it was.
#[derive(Clone, Debug, PartialEq)]
pub struct Pinned {
    pub image: Arc<PreviewImage>,
    /// What B is: "preview" or a finished render's file name.
    pub label: String,
    pub error: Option<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Compare {
    pub b: Pinned,
    pub mode: CompareMode,
}

/// Colour of the column between A and B.
const DIVIDER: [u8; 3] = [255, 255, 255];

/// A and B composed into one image fitting a box of `bw` × `bh` pixels. B is resampled
/// to A's size where the mode needs equal pixels.
pub fn compose(
    a: &PreviewImage,
    b: &PreviewImage,
    mode: CompareMode,
    bw: u32,
    bh: u32,
) -> PreviewImage {
    if a.width == 0 || a.height == 0 {
        return PreviewImage::default();
    }
    let same = |b: &PreviewImage| {
        if (b.width, b.height) == (a.width, a.height) {
            b.clone()
        } else {
            b.resized(a.width, a.height)
        }
    };
    match mode {
        CompareMode::Wipe => {
            let a = a.fitted_box(bw, bh);
            let b = same(b).fitted_box(bw, bh);
            let b = if (b.width, b.height) == (a.width, a.height) {
                b
            } else {
                b.resized(a.width, a.height)
            };
            let split = a.width / 2;
            let mut out = a.clone();
            for y in 0..a.height {
                for x in split..a.width {
                    let c = if x == split { DIVIDER } else { b.at(x, y) };
                    let i = ((y * a.width + x) * 3) as usize;
                    out.rgb[i..i + 3].copy_from_slice(&c);
                }
            }
            out
        }
        CompareMode::SideBySide => {
            let half = bw.saturating_sub(1) / 2;
            let a = a.fitted_box(half, bh);
            let b = b.fitted_box(half, bh);
            let (w, h) = (a.width + 1 + b.width, a.height.max(b.height));
            let mut out = PreviewImage {
                width: w,
                height: h,
                rgb: vec![0; (w * h * 3) as usize],
            };
            let mut put = |img: &PreviewImage, x0: u32| {
                let y0 = (h - img.height) / 2;
                for y in 0..img.height {
                    for x in 0..img.width {
                        let i = (((y0 + y) * w + x0 + x) * 3) as usize;
                        out.rgb[i..i + 3].copy_from_slice(&img.at(x, y));
                    }
                }
            };
            put(&a, 0);
            put(&b, a.width + 1);
            for y in 0..h {
                let i = ((y * w + a.width) * 3) as usize;
                out.rgb[i..i + 3].copy_from_slice(&DIVIDER);
            }
            out
        }
        CompareMode::Difference => {
            let b = same(b);
            let rgb = a
                .rgb
                .iter()
                .zip(&b.rgb)
                .map(|(&x, &y)| ((x as i32 - y as i32).unsigned_abs() * 4).min(255) as u8)
                .collect();
            PreviewImage {
                width: a.width,
                height: a.height,
                rgb,
            }
            .fitted_box(bw, bh)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wipe_shows_a_left_of_the_divider_and_b_right_of_it() {
        let (a, b) = (
            PreviewImage::filled(8, 4, [10, 10, 10]),
            PreviewImage::filled(8, 4, [90, 90, 90]),
        );
        let c = compose(&a, &b, CompareMode::Wipe, 8, 4);
        assert_eq!((c.width, c.height), (8, 4));
        for y in 0..4 {
            for x in 0..4 {
                assert_eq!(c.at(x, y), [10; 3]);
            }
            assert_eq!(c.at(4, y), DIVIDER);
            for x in 5..8 {
                assert_eq!(c.at(x, y), [90; 3]);
            }
        }
    }

    #[test]
    fn side_by_side_fits_both_whole_into_halves() {
        let (a, b) = (
            PreviewImage::filled(8, 4, [10, 10, 10]),
            PreviewImage::filled(16, 8, [90, 90, 90]),
        );
        let c = compose(&a, &b, CompareMode::SideBySide, 17, 4);
        assert_eq!((c.width, c.height), (17, 4));
        assert_eq!(c.at(0, 0), [10; 3]);
        assert_eq!(c.at(7, 3), [10; 3]);
        assert_eq!(c.at(8, 2), DIVIDER);
        assert_eq!(c.at(9, 0), [90; 3]);
        assert_eq!(c.at(16, 3), [90; 3]);
    }

    #[test]
    fn difference_is_four_times_the_absolute_difference_and_clamps() {
        let a = PreviewImage {
            width: 2,
            height: 1,
            rgb: vec![10, 200, 50, 0, 0, 0],
        };
        let b = PreviewImage {
            width: 2,
            height: 1,
            rgb: vec![15, 100, 50, 0, 0, 0],
        };
        let c = compose(&a, &b, CompareMode::Difference, 2, 1);
        assert_eq!(c.rgb, vec![20, 255, 0, 0, 0, 0]);
        // A B of another size is resampled to A's pixels first.
        let c = compose(
            &a,
            &PreviewImage::filled(4, 2, [0, 0, 0]),
            CompareMode::Difference,
            2,
            1,
        );
        assert_eq!(c.rgb, vec![40, 255, 200, 0, 0, 0]);
    }

    #[test]
    fn modes_cycle() {
        let m = CompareMode::Wipe;
        assert_eq!(m.next().next().next(), m);
        assert_ne!(m.next(), m);
    }
}
