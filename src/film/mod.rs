//! The film: per-pixel mean colour, variance of the luminance and sample count, so every
//! front end can show an error estimate and passes merge exactly (Chan et al.).

pub mod output;

use glam::Vec3;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelStats {
    pub mean: Vec3,
    /// Sum of squared deviations of the luminance from its mean.
    pub m2: f32,
    pub count: u32,
}

/// Accumulates one pixel's samples in f64 before they are stored.
#[derive(Clone, Copy, Debug, Default)]
pub struct PixelAccumulator {
    sum: [f64; 3],
    sum_lum: f64,
    sum_lum2: f64,
    n: u32,
}

/// Luminance weights (Rec. 709) for the error estimate.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

impl PixelAccumulator {
    #[inline]
    pub fn add(&mut self, c: Vec3) {
        self.sum[0] += c.x as f64;
        self.sum[1] += c.y as f64;
        self.sum[2] += c.z as f64;
        let l = luminance(c) as f64;
        self.sum_lum += l;
        self.sum_lum2 += l * l;
        self.n += 1;
    }

    pub fn finish(&self) -> PixelStats {
        if self.n == 0 {
            return PixelStats::default();
        }
        let n = self.n as f64;
        let mean_l = self.sum_lum / n;
        PixelStats {
            mean: Vec3::new(
                (self.sum[0] / n) as f32,
                (self.sum[1] / n) as f32,
                (self.sum[2] / n) as f32,
            ),
            m2: (self.sum_lum2 - n * mean_l * mean_l).max(0.0) as f32,
            count: self.n,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<PixelStats>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        Film {
            width,
            height,
            pixels: vec![PixelStats::default(); width as usize * height as usize],
        }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize].mean
    }

    /// Adds another film's samples to this one (pixel by pixel, exact merge of means and
    /// squared deviations).
    pub fn merge(&mut self, other: &Film) {
        for (a, b) in self.pixels.iter_mut().zip(&other.pixels) {
            if b.count == 0 {
                continue;
            }
            if a.count == 0 {
                *a = *b;
                continue;
            }
            let (na, nb) = (a.count as f64, b.count as f64);
            let n = na + nb;
            let la = luminance(a.mean) as f64;
            let lb = luminance(b.mean) as f64;
            let delta = lb - la;
            let mean = (a.mean.as_dvec3() * na + b.mean.as_dvec3() * nb) / n;
            a.m2 = (a.m2 as f64 + b.m2 as f64 + delta * delta * na * nb / n) as f32;
            a.mean = mean.as_vec3();
            a.count += b.count;
        }
    }

    /// Root mean square over pixels of the standard error of each pixel's mean luminance.
    pub fn estimated_error(&self) -> f64 {
        let mut s = 0.0;
        let mut k = 0usize;
        for p in &self.pixels {
            if p.count > 1 {
                let var = p.m2 as f64 / (p.count as f64 - 1.0);
                s += var / p.count as f64;
                k += 1;
            }
        }
        if k == 0 {
            0.0
        } else {
            (s / k as f64).sqrt()
        }
    }

    /// Mean samples per pixel.
    pub fn mean_spp(&self) -> f64 {
        if self.pixels.is_empty() {
            return 0.0;
        }
        self.pixels.iter().map(|p| p.count as f64).sum::<f64>() / self.pixels.len() as f64
    }

    /// 8-bit RGB: clamp(c, 0, 1)·255 rounded, no transfer curve (format page).
    pub fn to_rgb8(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.pixels.len() * 3);
        for p in &self.pixels {
            for c in p.mean.to_array() {
                out.push(to_byte(c));
            }
        }
        out
    }
}

#[inline]
pub fn to_byte(c: f32) -> u8 {
    // NaN never reaches the film; the check keeps this total anyway.
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    (c * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bytes_are_clamped_and_rounded() {
        assert_eq!(to_byte(-1.0), 0);
        assert_eq!(to_byte(2.0), 255);
        assert_eq!(to_byte(0.5), 128);
        assert_eq!(to_byte(1.0 / 255.0 * 10.4), 10);
    }

    #[test]
    fn merge_equals_one_pass() {
        let samples = [0.1f32, 0.5, 0.9, 0.3, 0.7, 0.2];
        let mut all = PixelAccumulator::default();
        let mut a = PixelAccumulator::default();
        let mut b = PixelAccumulator::default();
        for (i, &s) in samples.iter().enumerate() {
            all.add(Vec3::splat(s));
            if i < 2 {
                a.add(Vec3::splat(s))
            } else {
                b.add(Vec3::splat(s))
            }
        }
        let mut fa = Film::new(1, 1);
        fa.pixels[0] = a.finish();
        let mut fb = Film::new(1, 1);
        fb.pixels[0] = b.finish();
        fa.merge(&fb);
        let one = all.finish();
        assert_eq!(fa.pixels[0].count, one.count);
        assert!((fa.pixels[0].mean - one.mean).length() < 1e-6);
        assert!((fa.pixels[0].m2 - one.m2).abs() < 1e-5);
    }
}
