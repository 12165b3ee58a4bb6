//! Rendering to an error rather than to a sample count: passes with fresh samples (pass 0
//! is the plain render) until the estimated relative RMSE reaches a target, optionally
//! spending later passes only on the pixels whose estimate is still above it (adaptive
//! sampling, as Cycles' noise threshold).
//!
//! The estimate compares two half films, the even and the odd passes (independent by
//! construction), so it holds for stratified and low-discrepancy samples too, whose
//! per-sample variance overstates the error of their mean: with A and B a pixel's means
//! over n_a and n_b samples, E[(A − B)²] = σ² (1/n_a + 1/n_b), so the variance of the whole
//! mean is (A − B)² · n_a n_b / (n_a + n_b)².

use super::camera_samples::SamplePlan;
use super::renderer::{RenderJob, Renderer};
use super::Counters;
use super::RenderScene;
use crate::film::Film;

/// How to render to an error.
#[derive(Clone, Copy, Debug)]
pub struct ErrorTarget {
    /// The relative RMSE to reach (RMSE over pixels and channels over the mean).
    pub target: f64,
    /// Passes before any pixel may stop, and before the estimate is trusted (at least
    /// two); None: [`default_min_passes`].
    pub min_passes: Option<u32>,
    pub max_passes: u32,
    /// Stop pixels whose estimate (over their 3×3 neighbourhood) is below the target.
    pub adaptive: bool,
}

/// Camera samples every pixel takes before adaptive sampling may stop it (by default).
/// Its neighbourhood's estimate, not its own, stops a pixel, so a lucky start does not;
/// on the Mitsuba peer scene 32 reach 1 % with the error of 64 (within 1 %, three seeds)
/// and 22 % fewer samples in all.
pub const MIN_SAMPLES: u32 = 32;

/// The passes before the estimate is trusted, by default, for `scene`: two (the estimate
/// compares two halves); with adaptive sampling enough for [`MIN_SAMPLES`] camera
/// samples a pixel (a pixel the motion mask leaves out takes the fewest a pass).
pub fn default_min_passes(scene: &RenderScene, adaptive: bool) -> u32 {
    if !adaptive {
        return 2;
    }
    MIN_SAMPLES
        .div_ceil(SamplePlan::new(scene, false).count().max(1))
        .max(2)
}

/// What rendering to an error produced.
pub struct Progress {
    pub film: Film,
    /// The estimate after each pass from the second on.
    pub error_by_pass: Vec<f64>,
    pub passes: u32,
    pub counters: Counters,
    pub render_s: f64,
    pub cancelled: bool,
}

/// Per pixel, the variance of its mean colour (over channels) from the two halves, or
/// None where a half is empty.
fn pixel_variance(total: &Film, even: &Film, i: usize) -> Option<f64> {
    let (t, e) = (&total.sums[i], &even.sums[i]);
    let (na, nb) = (e.count as f64, (t.count - e.count) as f64);
    if na == 0.0 || nb == 0.0 {
        return None;
    }
    let scale = crate::film::SCALE;
    let mut d2 = 0.0;
    for k in 0..3 {
        let a = e.rgb[k] as f64 / scale / na;
        let b = (t.rgb[k] - e.rgb[k]) as f64 / scale / nb;
        d2 += (a - b) * (a - b);
    }
    Some(d2 / 3.0 * na * nb / ((na + nb) * (na + nb)))
}

/// The two-half estimate of a film's noise, pixel by pixel, with the image's mean.
struct Noise {
    width: usize,
    height: usize,
    /// Each pixel's [`pixel_variance`].
    var: Vec<Option<f64>>,
    mean: f64,
}

impl Noise {
    fn of(total: &Film, even: &Film) -> Noise {
        let n = total.sums.len();
        Noise::with(
            (0..n).map(|i| pixel_variance(total, even, i)).collect(),
            total,
        )
    }

    /// [`Noise::of`], its pixels split over the current rayon pool's threads (the same
    /// values: each pixel is computed alone, and the sums are taken in order).
    fn of_parallel(total: &Film, even: &Film) -> Noise {
        use rayon::prelude::*;
        let var = (0..total.sums.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| pixel_variance(total, even, i))
            .collect();
        Noise::with(var, total)
    }

    fn with(var: Vec<Option<f64>>, total: &Film) -> Noise {
        Noise {
            width: total.width as usize,
            height: total.height as usize,
            var,
            mean: image_mean(total),
        }
    }

    /// The variance of the pixel means, averaged over pixels and channels.
    fn mean_variance(&self) -> f64 {
        let var: f64 = self.var.iter().flatten().sum();
        var / self.var.len().max(1) as f64
    }

    /// The estimated relative RMSE of the image.
    fn relative_error(&self) -> f64 {
        if !(self.mean > 0.0) {
            return 0.0;
        }
        self.mean_variance().sqrt() / self.mean
    }

    /// Whether pixel `i`'s estimate is above `limit` (a variance): a pixel's estimate is
    /// the mean of the two-half variances over its 3×3 neighbourhood, since one pixel's
    /// two halves are too few to stop on (a lucky start would end a noisy pixel).
    fn noisy(&self, i: usize, limit: f64) -> bool {
        let (w, h) = (self.width, self.height);
        let (x, y) = (i % w, i / w);
        let (mut sum, mut n) = (0.0, 0u32);
        for yy in y.saturating_sub(1)..(y + 2).min(h) {
            for xx in x.saturating_sub(1)..(x + 2).min(w) {
                if let Some(v) = self.var[yy * w + xx] {
                    sum += v;
                    n += 1;
                }
            }
        }
        self.var[i].is_none() || n == 0 || sum / n as f64 > limit
    }

    /// The pixels whose estimate is above `threshold` (an RMSE).
    fn noisy_pixels(&self, threshold: f64) -> Vec<bool> {
        let limit = threshold * threshold;
        (0..self.var.len()).map(|i| self.noisy(i, limit)).collect()
    }

    /// [`Noise::noisy_pixels`] on the current rayon pool's threads.
    fn noisy_pixels_parallel(&self, threshold: f64) -> Vec<bool> {
        use rayon::prelude::*;
        let limit = threshold * threshold;
        (0..self.var.len())
            .into_par_iter()
            .with_min_len(CHUNK)
            .map(|i| self.noisy(i, limit))
            .collect()
    }
}

/// Pixels a parallel job takes at least.
const CHUNK: usize = 4096;

/// The pixels whose estimate is above `threshold` (an RMSE), each judged on its 3×3
/// neighbourhood ([`Noise::noisy`]).
#[cfg(test)]
fn noisy_pixels(total: &Film, even: &Film, threshold: f64) -> Vec<bool> {
    Noise::of(total, even).noisy_pixels(threshold)
}

/// Progressive refinement without a target (the studio's preview): the pixels noisier
/// than the image's own RMS error, each judged on its 3×3 neighbourhood, so the next
/// passes go where the noise is and the quiet pixels wait until the error falls to them.
/// None when no pixel is (render them all).
pub fn noisier_than_rms(total: &Film, even: &Film) -> Option<Vec<bool>> {
    let noise = Noise::of(total, even);
    let mask = noise.noisy_pixels(noise.mean_variance().sqrt());
    mask.iter().any(|&m| m).then_some(mask)
}

/// Mean over pixels and channels of the image.
fn image_mean(total: &Film) -> f64 {
    let n = total.pixels.len().max(1) as f64;
    total
        .pixels
        .iter()
        .map(|p| (p.mean.x + p.mean.y + p.mean.z) as f64 / 3.0)
        .sum::<f64>()
        / n
}

/// The estimated variance of `total`'s pixel means, averaged over pixels and channels,
/// given the film of its even passes.
pub fn mean_variance(total: &Film, even: &Film) -> f64 {
    Noise::of(total, even).mean_variance()
}

/// The estimated relative RMSE of `total`, given the film of its even passes.
pub fn relative_error(total: &Film, even: &Film) -> f64 {
    Noise::of(total, even).relative_error()
}

/// Renders passes of the renderer's scene until the target is met (or `max_passes`).
pub fn render_to_error(r: &Renderer, t: &ErrorTarget) -> Result<Progress, String> {
    render_to_error_with(r, t, None, &|_, _| {})
}

/// [`render_to_error`], stopped between tiles when `cancel` says so (the progress so far
/// is returned, `cancelled` set), and `after_pass` told of each pass (passes done, the
/// estimate from the second pass on).
pub fn render_to_error_with(
    r: &Renderer,
    t: &ErrorTarget,
    cancel: Option<&(dyn Fn() -> bool + Sync)>,
    after_pass: &dyn Fn(u32, Option<f64>),
) -> Result<Progress, String> {
    let mut total: Option<Film> = None;
    let mut even: Option<Film> = None;
    let mut active: Option<Vec<bool>> = None;
    let mut out = Progress {
        film: Film::new(0, 0),
        error_by_pass: Vec::new(),
        passes: 0,
        counters: Counters::default(),
        render_s: 0.0,
        cancelled: false,
    };
    let scene = r.scene().ok_or("no scene to render")?;
    let min_passes = t
        .min_passes
        .unwrap_or_else(|| default_min_passes(scene, t.adaptive))
        .max(2);
    for pass in 0..t.max_passes.max(1) {
        let job = RenderJob {
            pass,
            pixels: active.as_deref(),
            cancel,
            ..RenderJob::default()
        };
        let o = r.render(&job)?;
        if o.cancelled {
            out.cancelled = true;
            break;
        }
        out.counters += o.counters;
        out.render_s += o.render_s;
        out.passes = pass + 1;
        // The bookkeeping between passes runs on the renderer's workers too: on one
        // thread it took about 11 ms a pass at 640×480, 7 % of a 16-sample adaptive pass.
        if pass == 0 {
            total = Some(o.film.clone());
            even = Some(o.film);
            after_pass(1, None);
            continue;
        }
        let (Some(tot), Some(ev)) = (total.as_mut(), even.as_mut()) else {
            unreachable!("pass 0 made both films");
        };
        let noise = r.install(|| {
            tot.merge_parallel(&o.film);
            if pass % 2 == 0 {
                ev.merge_parallel(&o.film);
            }
            Noise::of_parallel(tot, ev)
        });
        let err = noise.relative_error();
        out.error_by_pass.push(err);
        after_pass(out.passes, Some(err));
        // Halves equal to the bit in every pixel: nothing here is random, and further
        // passes would change nothing.
        if (out.passes >= min_passes && err <= t.target) || err == 0.0 {
            break;
        }
        if t.adaptive && out.passes >= min_passes {
            let mask = r.install(|| noise.noisy_pixels_parallel(t.target * noise.mean));
            if !mask.iter().any(|&m| m) {
                break;
            }
            active = Some(mask);
        }
    }
    out.film = total.unwrap_or_else(|| Film::new(0, 0));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::PixelSums;
    use glam::Vec3;

    /// A film of one sample a pixel, of value `f(x, y)`.
    fn film(w: u32, h: u32, f: impl Fn(u32, u32) -> f32) -> Film {
        let mut out = Film::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut s = PixelSums::default();
                s.add(Vec3::splat(f(x, y)));
                out.set((y * w + x) as usize, s);
            }
        }
        out
    }

    fn scene_of(render: &str) -> RenderScene {
        let text = format!(
            r#"<TurboRAY><Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>
  <Scene><Sphere radius="1" material="m"/></Scene>{render}</TurboRAY>"#
        );
        let desc = crate::format::parse_str(std::path::Path::new("min.ray"), &text).unwrap();
        RenderScene::build(&desc, &crate::render::RenderOptions::default())
    }

    #[test]
    fn the_default_minimum_is_two_passes_and_for_adaptive_sampling_32_camera_samples() {
        let five_d = |n: u32| {
            let r = format!(r#"<Render width="4" height="4" raytrace5d="1" samples="{n}"/>"#);
            assert_eq!(default_min_passes(&scene_of(&r), false), 2);
            default_min_passes(&scene_of(&r), true)
        };
        assert_eq!(five_d(16), 2);
        assert_eq!(five_d(4), 8);
        assert_eq!(five_d(5), 7);
        assert_eq!(five_d(1), 32);
        assert_eq!(five_d(64), 2);
        // Nested: the 4×4 grid alone is 16 a pass, with 32 lens rays 512.
        let aa = r#"<Render width="4" height="4" aa="1"/>"#;
        assert_eq!(default_min_passes(&scene_of(aa), true), 2);
        let plain = r#"<Render width="4" height="4"/>"#;
        assert_eq!(default_min_passes(&scene_of(plain), true), 32);
        assert_eq!(default_min_passes(&scene_of(plain), false), 2);
    }

    #[test]
    fn a_pixel_stops_on_its_neighbourhood_not_on_a_lucky_start() {
        // Left half noisy (the halves differ by 0.2), right half quiet (equal halves);
        // pixel (1, 2) in the noisy half had equal halves by luck.
        let lucky = |x: u32, y: u32| (x, y) == (1, 2);
        let even = film(8, 5, |_, _| 0.5);
        let odd = film(8, 5, |x, y| if x < 4 && !lucky(x, y) { 0.7 } else { 0.5 });
        let mut total = even.clone();
        total.merge(&odd);
        // Each noisy pixel's variance: 0.2² · 1·1/(2²) = 0.01, an RMSE of 0.1.
        let active = noisy_pixels(&total, &even, 0.05);
        let at = |x: u32, y: u32| active[(y * 8 + x) as usize];
        assert!(at(1, 2), "a lucky pixel amid noise must go on");
        assert!(at(0, 0) && at(2, 4));
        assert!(!at(6, 1) && !at(7, 4), "the quiet half stops");
        // Its own estimate alone would have stopped it.
        assert_eq!(pixel_variance(&total, &even, 2 * 8 + 1), Some(0.0));
    }
}
