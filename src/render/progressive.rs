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

use super::renderer::{RenderJob, Renderer};
use super::Counters;
use crate::film::Film;

/// How to render to an error.
#[derive(Clone, Copy, Debug)]
pub struct ErrorTarget {
    /// The relative RMSE to reach (RMSE over pixels and channels over the mean).
    pub target: f64,
    /// Passes before any pixel may stop, and before the estimate is trusted.
    pub min_passes: u32,
    pub max_passes: u32,
    /// Stop pixels whose estimate (over their 3×3 neighbourhood) is below the target.
    pub adaptive: bool,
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

/// The pixels whose estimate is above `threshold` (an RMSE): a pixel's estimate is the
/// mean of the two-half variances over its 3×3 neighbourhood, since one pixel's two halves
/// are too few to stop on (a lucky start would end a noisy pixel).
fn noisy_pixels(total: &Film, even: &Film, threshold: f64) -> Vec<bool> {
    let (w, h) = (total.width as usize, total.height as usize);
    let var: Vec<Option<f64>> = (0..w * h).map(|i| pixel_variance(total, even, i)).collect();
    let limit = threshold * threshold;
    (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (mut sum, mut n) = (0.0, 0u32);
            for yy in y.saturating_sub(1)..(y + 2).min(h) {
                for xx in x.saturating_sub(1)..(x + 2).min(w) {
                    if let Some(v) = var[yy * w + xx] {
                        sum += v;
                        n += 1;
                    }
                }
            }
            var[i].is_none() || n == 0 || sum / n as f64 > limit
        })
        .collect()
}

/// Progressive refinement without a target (the studio's preview): the pixels noisier
/// than the image's own RMS error, each judged on its 3×3 neighbourhood, so the next
/// passes go where the noise is and the quiet pixels wait until the error falls to them.
/// None when no pixel is (render them all).
pub fn noisier_than_rms(total: &Film, even: &Film) -> Option<Vec<bool>> {
    let mask = noisy_pixels(total, even, mean_variance(total, even).sqrt());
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
    let n = total.pixels.len().max(1) as f64;
    let var: f64 = (0..total.pixels.len())
        .filter_map(|i| pixel_variance(total, even, i))
        .sum();
    var / n
}

/// The estimated relative RMSE of `total`, given the film of its even passes.
pub fn relative_error(total: &Film, even: &Film) -> f64 {
    let mean = image_mean(total);
    if !(mean > 0.0) {
        return 0.0;
    }
    mean_variance(total, even).sqrt() / mean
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
        let tot = total.get_or_insert_with(|| Film::new(o.film.width, o.film.height));
        tot.merge(&o.film);
        let ev = even.get_or_insert_with(|| Film::new(o.film.width, o.film.height));
        if pass % 2 == 0 {
            ev.merge(&o.film);
        }
        if pass == 0 {
            after_pass(1, None);
            continue;
        }
        let err = relative_error(tot, ev);
        out.error_by_pass.push(err);
        after_pass(out.passes, Some(err));
        if out.passes >= t.min_passes.max(2) && err <= t.target {
            break;
        }
        if t.adaptive && out.passes >= t.min_passes.max(2) {
            let mean = image_mean(tot);
            let mask = noisy_pixels(tot, ev, t.target * mean);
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
