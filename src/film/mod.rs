//! The film: per pixel, exact sums of its samples' colours and luminances and of the
//! squared luminances, and the sample count; from them the mean colour and the variance
//! every front end shows. Each sample is rounded once to a fixed-point integer, so sums
//! are exact and any split of the samples (passes, tiles, shards on other machines) adds
//! up to the same film bit for bit, whatever the order.

pub mod compare;
pub mod output;
pub mod pages;
pub mod partial;
pub mod share;

pub use share::{Share, ShareBy};

use glam::Vec3;

/// Fixed-point steps per unit of colour (2^24: finer than an f32 mean near 1).
pub const SCALE: f64 = 16_777_216.0;
/// A sample's components are clamped to this magnitude before they are summed, so that
/// 2^19 samples of it still fit the sums (no real scene comes near).
pub const MAX_COMPONENT: f64 = 1.0e6;

/// What a front end reads of a pixel: mean colour, squared deviations of the luminance
/// from its mean, sample count.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelStats {
    pub mean: Vec3,
    /// Sum of squared deviations of the luminance from its mean.
    pub m2: f32,
    pub count: u32,
}

/// A pixel's samples, summed exactly in fixed point (units of 1 / [`SCALE`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelSums {
    pub rgb: [i64; 3],
    pub lum: i64,
    /// Sum of each sample's squared luminance, rounded to units of 1 / SCALE.
    pub lum2: u64,
    pub count: u32,
}

/// Luminance weights (Rec. 709) for the error estimate.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// The nearest step (halves away from zero; a truncating conversion, not a libm call).
/// With SSE4.1, [`fixed4`] computes it; this stays its definition.
#[cfg_attr(
    all(target_arch = "x86_64", target_feature = "sse4.1"),
    allow(dead_code)
)]
#[inline]
fn fixed(v: f64) -> i64 {
    let x = v.clamp(-MAX_COMPONENT, MAX_COMPONENT) * SCALE;
    (x + 0.5f64.copysign(x)) as i64
}

/// [`fixed`] of four values at once, bit for bit (two SSE4.1 pairs: a sample's colour and
/// luminance took five scalar conversions, about a tenth of a camera ray on simple scenes).
#[cfg(all(target_arch = "x86_64", target_feature = "sse4.1"))]
#[inline]
fn fixed4(v: [f64; 4]) -> [i64; 4] {
    use std::arch::x86_64::*;
    // SAFETY: SSE2 and SSE4.1 are enabled at compile time (the cfg above); the loads and
    // stores are of arrays of the vectors' size.
    unsafe {
        let lo = _mm_set1_pd(-MAX_COMPONENT);
        let hi = _mm_set1_pd(MAX_COMPONENT);
        let sign = _mm_set1_pd(-0.0);
        let half = _mm_set1_pd(0.5);
        let scale = _mm_set1_pd(SCALE);
        // 1.5 · 2^52: an integer-valued t with |t| < 2^51 added to it is exact, and its
        // bits minus the constant's are t as an i64.
        let magic = _mm_set1_pd(6_755_399_441_055_744.0);
        let pair = |a: __m128d| {
            // max/min take the second operand when one is NaN: NaN stays NaN here and
            // becomes 0 below, as `clamp` then `as i64` make it.
            let x = _mm_mul_pd(_mm_min_pd(hi, _mm_max_pd(lo, a)), scale);
            let r = _mm_add_pd(x, _mm_or_pd(_mm_and_pd(x, sign), half));
            let t = _mm_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(r);
            let t = _mm_and_pd(t, _mm_cmpord_pd(t, t));
            _mm_sub_epi64(
                _mm_castpd_si128(_mm_add_pd(t, magic)),
                _mm_castpd_si128(magic),
            )
        };
        let mut out = [0i64; 4];
        let a = pair(_mm_loadu_pd(v.as_ptr()));
        let b = pair(_mm_loadu_pd(v.as_ptr().add(2)));
        _mm_storeu_si128(out.as_mut_ptr().cast(), a);
        _mm_storeu_si128(out.as_mut_ptr().add(2).cast(), b);
        out
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "sse4.1")))]
#[inline]
fn fixed4(v: [f64; 4]) -> [i64; 4] {
    v.map(fixed)
}

impl PixelSums {
    #[inline]
    pub fn add(&mut self, c: Vec3) {
        let l = luminance(c) as f64;
        let steps = fixed4([c.x as f64, c.y as f64, c.z as f64, l]);
        for (sum, step) in self.rgb.iter_mut().zip(steps) {
            *sum = sum.saturating_add(step);
        }
        self.lum = self.lum.saturating_add(steps[3]);
        let l2 = (l * l).min(MAX_COMPONENT * MAX_COMPONENT) * SCALE;
        self.lum2 = self.lum2.saturating_add((l2 + 0.5) as u64);
        self.count += 1;
    }

    /// Adds another set of samples of the same pixel (exact, so order does not matter).
    pub fn merge(&mut self, o: &PixelSums) {
        for k in 0..3 {
            self.rgb[k] = self.rgb[k].saturating_add(o.rgb[k]);
        }
        self.lum = self.lum.saturating_add(o.lum);
        self.lum2 = self.lum2.saturating_add(o.lum2);
        self.count = self.count.saturating_add(o.count);
    }

    pub fn stats(&self) -> PixelStats {
        if self.count == 0 {
            return PixelStats::default();
        }
        let n = self.count as f64;
        let mean = |v: i64| (v as f64 / SCALE / n) as f32;
        let sum_l = self.lum as f64 / SCALE;
        let sum_l2 = self.lum2 as f64 / SCALE;
        PixelStats {
            mean: Vec3::new(mean(self.rgb[0]), mean(self.rgb[1]), mean(self.rgb[2])),
            m2: (sum_l2 - sum_l * sum_l / n).max(0.0) as f32,
            count: self.count,
        }
    }
}

/// The samples of a whole image: exact sums, and the statistics read from them.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    /// Row-major, as `pixels`; change only through [`Film::set`] or [`Film::merge`], which
    /// keep the two in step.
    pub sums: Vec<PixelSums>,
    pub pixels: Vec<PixelStats>,
}

impl Film {
    pub fn new(width: u32, height: u32) -> Film {
        let n = width as usize * height as usize;
        Film {
            width,
            height,
            sums: vec![PixelSums::default(); n],
            pixels: vec![PixelStats::default(); n],
        }
    }

    /// [`Film::new`], its memory first written by the current rayon pool's threads (a
    /// film of a megapixel or so is hundreds of fresh pages, and their faults took a
    /// fifth of a pass of one sample a pixel when taken on one thread), in huge pages
    /// where the kernel gives them (see [`pages`]).
    pub fn new_parallel(width: u32, height: u32) -> Film {
        use rayon::prelude::*;
        let n = width as usize * height as usize;
        let chunk = 16 * 1024;
        let mut sums = Vec::with_capacity(n);
        let mut pixels = Vec::with_capacity(n);
        pages::advise_huge(&sums);
        pages::advise_huge(&pixels);
        let each = || (0..n).into_par_iter().with_min_len(chunk);
        sums.par_extend(each().map(|_| PixelSums::default()));
        pixels.par_extend(each().map(|_| PixelStats::default()));
        Film {
            width,
            height,
            sums,
            pixels,
        }
    }

    /// A film of these sums (row-major, `width × height` of them).
    pub fn from_sums(width: u32, height: u32, sums: Vec<PixelSums>) -> Film {
        let pixels = sums.iter().map(PixelSums::stats).collect();
        Film {
            width,
            height,
            sums,
            pixels,
        }
    }

    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[(y * self.width + x) as usize].mean
    }

    /// Puts the sums of pixel `i`.
    #[inline]
    pub fn set(&mut self, i: usize, s: PixelSums) {
        self.set_with_stats(i, (s, s.stats()));
    }

    /// Puts the sums of pixel `i` with their statistics, read from them before (so that
    /// a worker can read them before it takes the film's lock).
    #[inline]
    pub fn set_with_stats(&mut self, i: usize, (s, stats): (PixelSums, PixelStats)) {
        debug_assert_eq!(stats, s.stats());
        self.sums[i] = s;
        self.pixels[i] = stats;
    }

    /// [`Film::merge`] split over the current rayon pool's threads (the caller runs it in
    /// the renderer's pool); the sums are the same, since each pixel is merged alone.
    pub fn merge_parallel(&mut self, other: &Film) {
        use rayon::prelude::*;
        self.sums
            .par_iter_mut()
            .zip(self.pixels.par_iter_mut())
            .zip(other.sums.par_iter())
            .with_min_len(4096)
            .for_each(|((a, p), b)| {
                if b.count > 0 {
                    a.merge(b);
                    *p = a.stats();
                }
            });
    }

    /// Adds another film's samples to this one, pixel by pixel, exactly.
    pub fn merge(&mut self, other: &Film) {
        for (i, b) in other.sums.iter().enumerate() {
            if b.count > 0 {
                let mut a = self.sums[i];
                a.merge(b);
                self.set(i, a);
            }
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
        // Written in place: pushing byte by byte checked the capacity every time.
        let mut out = vec![0u8; self.pixels.len() * 3];
        for (rgb, p) in out.chunks_exact_mut(3).zip(&self.pixels) {
            let [r, g, b] = p.mean.to_array();
            rgb.copy_from_slice(&[to_byte(r), to_byte(g), to_byte(b)]);
        }
        out
    }
}

#[inline]
pub fn to_byte(c: f32) -> u8 {
    // NaN never reaches the film; the check keeps this total anyway.
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
    // Rounded half away from zero, as f32::round, without its library call: the
    // fraction y - trunc(y) of 0 <= y <= 255 is exact.
    let y = c * 255.0;
    let t = y as u8;
    t + (y - t as f32 >= 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_steps_at_once_are_four_single_steps() {
        let mut edge = vec![
            0.0,
            -0.0,
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            MAX_COMPONENT,
            -MAX_COMPONENT,
            MAX_COMPONENT * 1.5,
            f64::MIN_POSITIVE,
            5e-324,
            0.49999999999999994 / SCALE,
        ];
        // Halfway between steps, and their neighbours, at several magnitudes.
        for k in [0.0, 1.0, 2.0, 1000.0, 123_456_789.0, 1e13] {
            let h = (k + 0.5) / SCALE;
            edge.extend([h, -h, h.next_up(), h.next_down(), -h.next_up()]);
        }
        let mut next = crate::sampling::test_uniforms(7);
        for _ in 0..20_000 {
            let (u, e) = (next() as f64, next() as f64 * 60.0 - 40.0);
            edge.push((u - 0.5) * 2f64.powf(e));
        }
        // Sample components are f32s: every f32 value's f64 too.
        edge.extend(edge.clone().iter().map(|&v| v as f32 as f64));
        for w in edge.chunks(4).filter(|w| w.len() == 4) {
            let v = [w[0], w[1], w[2], w[3]];
            assert_eq!(fixed4(v), v.map(fixed), "{v:?}");
        }
    }

    #[test]
    fn a_film_made_in_parallel_is_an_empty_film() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for (w, h) in [(0, 0), (1, 1), (640, 480), (1000, 33)] {
            assert_eq!(pool.install(|| Film::new_parallel(w, h)), Film::new(w, h));
        }
    }

    #[test]
    fn bytes_are_clamped_and_rounded() {
        assert_eq!(to_byte(-1.0), 0);
        assert_eq!(to_byte(2.0), 255);
        assert_eq!(to_byte(0.5), 128);
        assert_eq!(to_byte(1.0 / 255.0 * 10.4), 10);
    }

    #[test]
    fn bytes_run_pixel_by_pixel_in_red_green_blue_order() {
        let mut film = Film::new(2, 1);
        let mut sums = [PixelSums::default(), PixelSums::default()];
        sums[0].add(Vec3::new(1.0, 0.0, 0.5));
        sums[1].add(Vec3::new(0.2, 0.4, 0.6));
        for (i, s) in sums.into_iter().enumerate() {
            film.set(i, s);
        }
        assert_eq!(film.to_rgb8(), [255, 0, 128, 51, 102, 153]);
    }

    #[test]
    fn bytes_round_as_f32_round_does() {
        let want = |c: f32| (c.clamp(0.0, 1.0) * 255.0).round() as u8;
        // Every 997th float of [0, 1], and 64 floats either side of each halfway point.
        let one = 1.0f32.to_bits();
        let near_halves = (0..255u32).flat_map(|k| {
            let h = ((k as f32 + 0.5) / 255.0).to_bits();
            h - 64..h + 64
        });
        for bits in (0..=one).step_by(997).chain(near_halves) {
            let c = f32::from_bits(bits);
            assert_eq!(to_byte(c), want(c), "{c:e}");
        }
    }

    #[test]
    fn any_split_of_the_samples_gives_the_same_film() {
        let samples = [0.1f32, 0.5, 0.9, 0.3, 0.7, 0.2, 3.25, 1e-7];
        let mut all = PixelSums::default();
        for &s in &samples {
            all.add(Vec3::new(s, 0.5 * s, 2.0 * s));
        }
        for cut in 0..=samples.len() {
            let (mut a, mut b) = (PixelSums::default(), PixelSums::default());
            for (i, &s) in samples.iter().enumerate() {
                let c = Vec3::new(s, 0.5 * s, 2.0 * s);
                if i < cut {
                    a.add(c)
                } else {
                    b.add(c)
                }
            }
            // Either order of merging.
            let mut ab = a;
            ab.merge(&b);
            let mut ba = b;
            ba.merge(&a);
            assert_eq!(ab, all);
            assert_eq!(ba, all);
        }
        let st = all.stats();
        let mean: f32 = samples.iter().sum::<f32>() / samples.len() as f32;
        assert!((st.mean.x - mean).abs() < 1e-6);
        // m2 of the luminance against a direct two-pass computation.
        let l: Vec<f64> = samples
            .iter()
            .map(|&s| luminance(Vec3::new(s, 0.5 * s, 2.0 * s)) as f64)
            .collect();
        let ml = l.iter().sum::<f64>() / l.len() as f64;
        let m2: f64 = l.iter().map(|x| (x - ml) * (x - ml)).sum();
        assert!(
            (st.m2 as f64 - m2).abs() < 1e-6 * m2.max(1.0),
            "{} vs {m2}",
            st.m2
        );
    }

    #[test]
    fn films_merge_exactly() {
        let mut a = Film::new(2, 1);
        let mut b = Film::new(2, 1);
        let mut s = PixelSums::default();
        s.add(Vec3::splat(0.25));
        a.set(0, s);
        b.set(0, s);
        b.set(1, s);
        a.merge(&b);
        assert_eq!(a.pixels[0].count, 2);
        assert_eq!(a.pixels[0].mean, Vec3::splat(0.25));
        assert_eq!(a.pixels[1].count, 1);
        // Out of range values are clamped, not overflowed.
        let mut big = PixelSums::default();
        big.add(Vec3::splat(f32::MAX));
        assert_eq!(big.stats().mean, Vec3::splat(MAX_COMPONENT as f32));
    }
}
