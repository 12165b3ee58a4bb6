//! Rendering to an error: the estimate tracks the error measured against a reference, the
//! target stops the passes at the first one below it, and adaptive sampling spends its
//! passes on the noisy pixels.

mod common;

use turboray::film::Film;
use turboray::render::progressive::{
    mean_variance, noisier_than_rms, relative_error, render_to_error, ErrorTarget,
};
use turboray::render::{RenderJob, RenderOptions, Renderer};

/// soft-shadows.ray, small: area lights over spheres (penumbrae), 4x4 antialiasing.
fn scene() -> turboray::scene::SceneDesc {
    let text = std::fs::read_to_string("scenes/soft-shadows.ray")
        .unwrap()
        .replace(
            r#"width="640" height="480""#,
            r#"width="48" height="36" aa="1""#,
        );
    common::parse(&text)
}

fn renderer() -> Renderer {
    let mut r = Renderer::new(2).unwrap();
    r.set_scene(&scene(), &RenderOptions::default());
    r
}

/// Relative RMSE of `f` against `reference` (over pixels and channels, over the mean).
fn measured(f: &Film, reference: &Film) -> f64 {
    let (mut se, mut sum) = (0.0, 0.0);
    for (a, b) in f.pixels.iter().zip(&reference.pixels) {
        for k in 0..3 {
            se += ((a.mean[k] - b.mean[k]) as f64).powi(2);
            sum += b.mean[k] as f64;
        }
    }
    let n = (f.pixels.len() * 3) as f64;
    (se / n).sqrt() / (sum / n)
}

/// Passes `first..first + n` merged: independent of any test render when `first` is past
/// its passes.
fn reference(r: &Renderer, first: u32, n: u32) -> Film {
    common::merged_passes(r, first..first + n)
}

#[test]
fn the_estimate_tracks_the_measured_error_and_the_target_stops_the_passes() {
    let r = renderer();
    let reference = reference(&r, 1000, 64);
    for target in [0.04, 0.02] {
        let p = render_to_error(
            &r,
            &ErrorTarget {
                target,
                min_passes: Some(2),
                max_passes: 64,
                adaptive: false,
            },
        )
        .unwrap();
        let est = *p.error_by_pass.last().unwrap();
        // The reference's own noise adds to the measurement (passes / 64 of the variance).
        let truth = measured(&p.film, &reference) / (1.0 + p.passes as f64 / 64.0).sqrt();
        let ratio = est / truth;
        assert!(
            (0.67..=1.5).contains(&ratio),
            "target {target}: estimate {est}, measured {truth}, ratio {ratio}"
        );
        // Stopped at the first pass at or below the target.
        assert!(est <= target, "{est} > {target}");
        if p.error_by_pass.len() > 1 {
            assert!(p.error_by_pass[p.error_by_pass.len() - 2] > target);
        }
    }
}

#[test]
fn adaptive_sampling_gives_every_pixel_the_minimum_and_the_noisy_ones_more() {
    let r = renderer();
    let p = render_to_error(
        &r,
        &ErrorTarget {
            target: 0.003,
            min_passes: Some(4),
            max_passes: 64,
            adaptive: true,
        },
    )
    .unwrap();
    let counts: Vec<u32> = p.film.pixels.iter().map(|px| px.count).collect();
    // Camera samples a pass gives a pixel: the 4x4 grid.
    let per_pass = 16;
    let min = *counts.iter().min().unwrap();
    let max = *counts.iter().max().unwrap();
    assert!(min >= 4 * per_pass, "min {min}");
    assert!(max > min, "every pixel took the same: {min}");
    // Uniform passes of at least as many camera samples in all do no better: the measured
    // error over 5184 pixel channels is known to about 2 % (its relative standard deviation
    // is about 1 / sqrt(2 · 5184 / 4) for the correlated channels), so 6 % is three of them.
    let spent: u64 = counts.iter().map(|&c| c as u64).sum();
    let passes = (spent as f64 / (counts.len() as f64 * per_pass as f64)).ceil() as u32;
    let uniform = reference(&r, 0, passes);
    let truth = reference(&r, 1000, 64);
    let (ea, eu) = (measured(&p.film, &truth), measured(&uniform, &truth));
    assert!(
        ea <= 1.06 * eu,
        "adaptive {ea} ({spent} samples), uniform {eu} in {passes} passes"
    );
}

/// The preview's refinement: after 8 uniform passes, each batch of 8 renders only the
/// pixels noisier than the image's RMS error. Its estimate still tracks the measured error,
/// and at equal samples it is no worse than uniform passes.
#[test]
fn refining_the_noisier_than_rms_pixels_keeps_the_estimate_and_beats_uniform() {
    let r = renderer();
    let (mut total, mut even) = (Film::new(48, 36), Film::new(48, 36));
    let mut active: Option<Vec<bool>> = None;
    for pass in 0..96u32 {
        let o = r
            .render(&RenderJob {
                pass,
                pixels: active.as_deref(),
                ..RenderJob::default()
            })
            .unwrap();
        total.merge(&o.film);
        if pass % 2 == 0 {
            even.merge(&o.film);
        }
        if pass >= 7 && pass % 8 == 7 {
            active = noisier_than_rms(&total, &even);
        }
    }
    let counts: Vec<u32> = total.pixels.iter().map(|px| px.count).collect();
    let (min, max) = (*counts.iter().min().unwrap(), *counts.iter().max().unwrap());
    assert!(min >= 8 * 16 && max > 2 * min, "counts {min}..{max}");
    // The reference's own noise taken out pixel by pixel (its two halves estimate it): the
    // refined pixels have more passes than it has, so its noise would otherwise dominate.
    let (truth, truth_even) = (reference(&r, 1000, 64), reference_even(&r, 1000, 64));
    let true_error = |f: &Film| {
        let mse = measured(f, &truth).powi(2) * mean(&truth).powi(2);
        (mse - mean_variance(&truth, &truth_even)).max(0.0).sqrt() / mean(&truth)
    };
    // Estimate and measurement are each a mean over 1728 pixels' three correlated channels,
    // about 1 / sqrt(2 · 1728) = 1.7 % uncertain, so their ratio about 2.4 %: 0.8–1.25 is
    // some 8 of those, the room left for the bias of stopping pixels on low estimates
    // (measured: 0.98). Refinement halved the error (0.5 of uniform): 0.8 is still some
    // 10 of those uncertainties below what uniform passes give.
    let (ea, est) = (true_error(&total), relative_error(&total, &even));
    assert!(
        (0.8..=1.25).contains(&(est / ea)),
        "estimate {est}, measured {ea}"
    );
    let passes = counts.iter().map(|&c| c as f64).sum::<f64>() / (counts.len() as f64 * 16.0);
    let uniform = reference(&r, 0, passes.ceil() as u32);
    let eu = true_error(&uniform);
    assert!(
        ea <= 0.8 * eu,
        "refined {ea}, uniform {eu} in {passes} passes"
    );
}

/// In 5D with Sobol samples the passes carry two sequences on (the even passes one, the
/// odd passes another, scrambled on their own): the halves stay independent, so the
/// estimate still tracks the error, now of better spread samples.
#[test]
fn the_estimate_tracks_the_error_of_progressive_sobol_passes() {
    let sobol = |seed: u64| {
        let text = std::fs::read_to_string("scenes/soft-shadows.ray")
            .unwrap()
            .replace(
                r#"width="640" height="480""#,
                &format!(
                    r#"width="48" height="36" aa="1" raytrace5d="1" samples="4" sampler="sobol" seed="{seed}""#
                ),
            );
        let mut r = Renderer::new(2).unwrap();
        r.set_scene(&common::parse(&text), &RenderOptions::default());
        r
    };
    // 16 passes of each of 8 other seeds, the reference's own noise taken out pixel by
    // pixel (its even passes, merged, are one half).
    let (mut truth, mut truth_even) = (Film::new(48, 36), Film::new(48, 36));
    for seed in 100..108 {
        let r = sobol(seed);
        for pass in 0..16 {
            let job = RenderJob {
                pass,
                ..RenderJob::default()
            };
            let film = r.render(&job).unwrap().film;
            truth.merge(&film);
            if pass % 2 == 0 {
                truth_even.merge(&film);
            }
        }
    }
    let m = mean(&truth);
    let (mut est2, mut mse) = (0.0, 0.0);
    let trials = 4;
    for seed in 0..trials {
        let p = render_to_error(
            &sobol(seed),
            &ErrorTarget {
                target: 1e-9,
                min_passes: Some(16),
                max_passes: 16,
                adaptive: false,
            },
        )
        .unwrap();
        assert_eq!(p.passes, 16);
        est2 += p.error_by_pass.last().unwrap().powi(2) / trials as f64;
        mse += (measured(&p.film, &truth) * m).powi(2) / trials as f64;
    }
    let ea = (mse - mean_variance(&truth, &truth_even)).max(0.0).sqrt() / m;
    let est = est2.sqrt();
    // Over four images the estimate and the measurement are each known to a few per cent,
    // but one image's error fluctuates more (0.73 of the estimate's was seen): 0.75–1.33
    // leaves room for it without letting a doubled or halved estimate through (measured:
    // 0.90 at 16 passes, 1.00 at 64).
    assert!(
        (0.75..=1.33).contains(&(est / ea)),
        "estimate {est}, measured {ea}"
    );
    // The same 64 samples a pixel as 16 passes each scrambled anew (pass 0 of 16 seeds):
    // about twice the error (measured 0.0074 against 0.0037); 1.3 times is far outside
    // the few per cent either is known to.
    let mut fresh = Film::new(48, 36);
    for seed in 200..216 {
        fresh.merge(&reference(&sobol(seed), 0, 1));
    }
    let ef = ((measured(&fresh, &truth) * m).powi(2) - mean_variance(&truth, &truth_even))
        .max(0.0)
        .sqrt()
        / m;
    assert!(ef > 1.3 * ea, "fresh passes {ef}, carried on {ea}");
}

/// The even passes of `reference(r, first, n)`.
fn reference_even(r: &Renderer, first: u32, n: u32) -> Film {
    common::merged_passes(r, (first..first + n).step_by(2))
}

/// Mean over pixels and channels.
fn mean(f: &Film) -> f64 {
    let sum: f64 = f
        .pixels
        .iter()
        .map(|p| (p.mean.x + p.mean.y + p.mean.z) as f64)
        .sum();
    sum / (f.pixels.len() * 3) as f64
}

/// A scene with nothing random (sharp shadows, no antialiasing) has equal halves: it stops
/// after two passes, whatever the minimum, with an estimate of 0; one random effect (the
/// 4x4 grid's jitter) and it takes the minimum.
#[test]
fn a_scene_without_noise_stops_after_two_passes() {
    let text = std::fs::read_to_string("scenes/sharp-shadows.ray")
        .unwrap()
        .replace(r#"width="640" height="480""#, r#"width="40" height="30""#);
    let mut desc = common::parse(&text);
    let mut r = Renderer::new(2).unwrap();
    let target = ErrorTarget {
        target: 0.01,
        min_passes: Some(6),
        max_passes: 64,
        adaptive: true,
    };
    desc.render.aa = false;
    r.set_scene(&desc, &RenderOptions::default());
    let p = render_to_error(&r, &target).unwrap();
    assert_eq!((p.passes, p.error_by_pass.clone()), (2, vec![0.0]));
    desc.render.aa = true;
    r.set_scene(&desc, &RenderOptions::default());
    let p = render_to_error(&r, &target).unwrap();
    assert!(p.passes >= 6, "{} passes", p.passes);
}
