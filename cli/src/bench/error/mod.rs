//! `turboray bench error`: what each technique buys and costs in accuracy. For every
//! scene, a reference (cached), then a sweep of the techniques the scene can use, each at
//! doubling camera samples per pixel within a time budget, measured against the reference;
//! written as `REPORT.md`, `results.csv` and one error-against-time plot per scene.

pub mod curves;
pub mod plot;
pub mod readme;
pub mod reference;
pub mod report;
pub mod variants;

use crate::Failure;
use std::path::{Path, PathBuf};
use turboray::accel::AccelKind;
use turboray::film::compare::{self, Comparison};
use turboray::film::Film;
use turboray::render::progressive;
use turboray::render::{Counters, RenderJob, RenderOptions, Renderer};
use turboray::scene::SceneDesc;
use variants::{SceneTraits, Variant};

/// Camera samples per pixel at most in a sweep.
const MAX_SAMPLES: u32 = 16_384;
/// Passes of the scene as written whose two halves give the estimate checked.
const ESTIMATE_PASSES: u32 = 4;
/// Passes of a to-target render at most (at least: the renderer's default).
const TO_TARGET_MAX_PASSES: u32 = 512;
const TO_TARGET_5D_PASS: u32 = 16;

pub struct Options {
    pub out: PathBuf,
    pub cache: PathBuf,
    /// Seconds of sweep rendering per scene.
    pub budget: f64,
    /// Seconds of reference rendering per scene.
    pub reference_budget: f64,
    pub size: Option<String>,
    pub set: Vec<String>,
    pub threads: usize,
    pub readme: Option<PathBuf>,
}

/// One render of a variant.
#[derive(Clone, Debug)]
pub struct Point {
    pub samples: u32,
    pub seconds: f64,
    pub counters: Counters,
    /// Share of the pixels the motion mask marked moving.
    pub mask_coverage: Option<f64>,
    pub cmp: Comparison,
}

/// A biased technique's error at its most samples, split into bias and noise (each a
/// relative RMSE).
#[derive(Clone, Copy, Debug)]
pub struct Bias {
    pub samples: u32,
    pub bias: f64,
    pub noise: f64,
}

pub struct Curve {
    pub variant: Variant,
    pub points: Vec<Point>,
    pub bias: Option<Bias>,
}

/// A speed-only row: the same image by another structure or thread count.
pub struct Speed {
    pub what: String,
    pub build_s: f64,
    pub seconds: f64,
    pub counters: Counters,
    pub identical: bool,
}

/// The estimate `render --target-error` uses, beside the error measured.
pub struct Estimate {
    pub passes: u32,
    pub estimate: f64,
    pub measured: f64,
}

pub struct SceneResult {
    pub name: String,
    pub width: u32,
    pub height: u32,
    /// Pixels of the file's own size (the bench may render smaller).
    pub file_pixels: u64,
    /// The thesis's time for this figure, from the scenes folder's README table.
    pub thesis_time: Option<String>,
    pub file_samples: u32,
    pub reference: reference::Reference,
    /// No sample changes a pixel (no effect draws random numbers).
    pub deterministic: bool,
    /// The file's own settings, one pass.
    pub as_written: Option<Point>,
    pub estimate: Option<Estimate>,
    pub curves: Vec<Curve>,
    pub speed: Vec<Speed>,
    pub speed_samples: u32,
}

/// The default cache folder: `$XDG_CACHE_HOME/turboray/references`, else under `~/.cache`.
pub fn default_cache() -> PathBuf {
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("turboray").join("references")
}

/// Renders `passes` passes of `desc` with its seed moved by `seed_offset`.
fn render(
    renderer: &mut Renderer,
    desc: &SceneDesc,
    passes: u32,
    seed_offset: u64,
) -> Result<(Film, Counters, f64, u64), Failure> {
    let mut d = desc.clone();
    d.render.seed = d.render.seed.wrapping_add(seed_offset);
    renderer.set_scene(&d, &RenderOptions::default());
    let mut film: Option<Film> = None;
    let (mut counters, mut seconds, mut dynamic) = (Counters::default(), 0.0, 0);
    for pass in 0..passes.max(1) {
        let out = renderer
            .render(&RenderJob {
                pass,
                ..RenderJob::default()
            })
            .map_err(Failure::failed)?;
        counters += out.counters;
        seconds += out.render_s;
        dynamic += out.dynamic_pixels;
        match &mut film {
            Some(f) => f.merge(&out.film),
            None => film = Some(out.film),
        }
    }
    let film = film.ok_or_else(|| Failure::failed("no pass rendered"))?;
    Ok((film, counters, seconds, dynamic))
}

/// The samples a variant's sweep starts at: the largest of the file's count halved that
/// the variant can cast (the nested loops cast at least their grid).
fn first_samples(t: &SceneTraits, v: &Variant) -> u32 {
    let floor = if v.five_d { 4 } else { t.nested_minimum() };
    let mut s = t.file_samples.max(1);
    while s / 2 >= floor && s > floor {
        s /= 2;
    }
    // A count under the floor (a file below the grid) is raised to it.
    s.max(floor)
}

/// Camera samples a pass of a to-target variant casts: at most as many as the speed rows
/// take, so that the minimum passes stay within a budget; 5D, which can cast any count,
/// a pass of 16, so that adaptive sampling takes over early.
fn target_pass_samples(t: &SceneTraits, v: &Variant) -> u32 {
    if v.five_d {
        TO_TARGET_5D_PASS
    } else {
        speed_samples(t)
    }
}

/// A to-target variant: its settings rendered to targets falling by √2 from the estimate
/// of its minimum passes, within the budget.
fn sweep_to_target(
    renderer: &mut Renderer,
    desc: &SceneDesc,
    reference: &reference::Reference,
    v: &Variant,
    index: usize,
    budget: f64,
    progress: &dyn Fn(String),
) -> Result<Curve, Failure> {
    let adaptive = v.to_target == Some(true);
    let t = SceneTraits::of(desc);
    let (mut d, passes) = variants::configure(desc, v, target_pass_samples(&t, v));
    debug_assert_eq!(passes, 1);
    d.render.seed = d.render.seed.wrapping_add(700_000 + index as u64);
    renderer.set_scene(&d, &RenderOptions::default());
    // The first target is met by the minimum passes; each next one is √2 below the
    // estimate reached.
    let (mut points, mut spent, mut target) = (Vec::new(), 0.0, f64::INFINITY);
    let pixels = (desc.render.width * desc.render.height) as f64;
    loop {
        progress(format!("{} to {target:.4}", v.name));
        let t = progressive::ErrorTarget {
            target,
            min_passes: None,
            max_passes: TO_TARGET_MAX_PASSES,
            adaptive,
        };
        let p = progressive::render_to_error(renderer, &t).map_err(Failure::failed)?;
        spent += p.render_s;
        let spp: f64 = p.film.pixels.iter().map(|x| x.count as f64).sum::<f64>() / pixels;
        points.push(Point {
            samples: spp.round() as u32,
            seconds: p.render_s,
            counters: p.counters,
            mask_coverage: None,
            cmp: compare::compare(&p.film, &reference.total, reference.variance),
        });
        let reached = p.error_by_pass.last().copied().unwrap_or(0.0);
        if p.passes >= TO_TARGET_MAX_PASSES
            || !(reached > 0.0)
            || (points.len() >= 2 && spent + 2.0 * p.render_s > budget)
        {
            break;
        }
        target = reached.min(target) / std::f64::consts::SQRT_2;
    }
    Ok(Curve {
        variant: v.clone(),
        points,
        bias: None,
    })
}

fn sweep_variant(
    renderer: &mut Renderer,
    desc: &SceneDesc,
    reference: &reference::Reference,
    v: &Variant,
    index: usize,
    budget: f64,
    progress: &dyn Fn(String),
) -> Result<Curve, Failure> {
    let t = SceneTraits::of(desc);
    let mut points = Vec::new();
    let mut spent = 0.0;
    let mut samples = first_samples(&t, v);
    let pixels = (desc.render.width * desc.render.height) as f64;
    let mut last;
    loop {
        let (d, passes) = variants::configure(desc, v, samples);
        progress(format!("{} × {samples}", v.name));
        let offset = 1 + index as u64 * 64 + points.len() as u64;
        let (film, counters, seconds, dynamic) = render(renderer, &d, passes, offset)?;
        spent += seconds;
        points.push(Point {
            samples: variants::cast_samples(&d, passes),
            seconds,
            counters,
            mask_coverage: v.mask.then(|| dynamic as f64 / pixels),
            cmp: compare::compare(&film, &reference.total, reference.variance),
        });
        last = Some((d, passes, film, offset));
        // The thesis's curve reaches the file's own count, so equal error is found at it.
        let must = v == &Variant::thesis() && samples < t.file_samples;
        let next = spent + 2.0 * seconds;
        if samples * 2 > MAX_SAMPLES || (!must && points.len() >= 2 && next > budget) {
            break;
        }
        samples *= 2;
    }
    let bias = match (v.biased(), last) {
        (true, Some((d, passes, a, offset))) => {
            progress(format!("{}: bias", v.name));
            let (b, ..) = render(renderer, &d, passes, offset + 1_000_000)?;
            let (bias, noise) =
                compare::bias_and_noise(&a, &b, &reference.total, reference.variance);
            let mean = compare::mean(&reference.total);
            Some(Bias {
                samples: points.last().map_or(0, |p| p.samples),
                bias: bias / mean,
                noise: noise / mean,
            })
        }
        _ => None,
    };
    Ok(Curve {
        variant: v.clone(),
        points,
        bias,
    })
}

/// Camera samples per pixel of the speed-only rows: the file's, up to four times the
/// fewest the nested loops cast (time per sample hardly changes beyond).
pub fn speed_samples(t: &SceneTraits) -> u32 {
    t.file_samples
        .clamp(t.nested_minimum(), 4 * t.nested_minimum())
}

/// Speed only: the thesis's method by every structure, and on one thread against all.
fn speed_rows(
    renderer: &mut Renderer,
    desc: &SceneDesc,
    threads: usize,
) -> Result<Vec<Speed>, Failure> {
    let t = SceneTraits::of(desc);
    let (base, passes) = variants::configure(desc, &Variant::thesis(), speed_samples(&t));
    let mut out = Vec::new();
    let mut first: Option<Film> = None;
    let mut row =
        |renderer: &mut Renderer, what: String, d: &SceneDesc| -> Result<Speed, Failure> {
            let start = std::time::Instant::now();
            renderer.set_scene(d, &RenderOptions::default());
            let build_s = start.elapsed().as_secs_f64();
            let (film, counters, seconds, _) = render(renderer, d, passes, 0)?;
            let identical = match &first {
                Some(f) => f.sums == film.sums,
                None => {
                    first = Some(film);
                    true
                }
            };
            Ok(Speed {
                what,
                build_s,
                seconds,
                counters,
                identical,
            })
        };
    for (name, kind) in [
        ("bvh", AccelKind::Bvh),
        ("kdtree", AccelKind::KdTree),
        ("none", AccelKind::None),
    ] {
        let mut d = base.clone();
        d.render.accel = kind;
        out.push(row(
            renderer,
            format!("accel {name}, {} threads", renderer.threads()),
            &d,
        )?);
    }
    if renderer.threads() > 1 || threads != 1 {
        let mut one = Renderer::new(1).map_err(Failure::failed)?;
        out.push(row(&mut one, "accel bvh, 1 thread".into(), &base)?);
    }
    Ok(out)
}

/// The scene as written, `ESTIMATE_PASSES` passes: its first pass's error, and the
/// two-half estimate of all of them beside their measured error.
fn as_written(
    renderer: &mut Renderer,
    desc: &SceneDesc,
    reference: &reference::Reference,
) -> Result<(Point, Estimate), Failure> {
    let mut d = desc.clone();
    d.render.seed = d.render.seed.wrapping_add(500_000);
    renderer.set_scene(&d, &RenderOptions::default());
    let (mut total, mut even): (Option<Film>, Option<Film>) = (None, None);
    let mut first = None;
    for pass in 0..ESTIMATE_PASSES {
        let out = renderer
            .render(&RenderJob {
                pass,
                ..RenderJob::default()
            })
            .map_err(Failure::failed)?;
        if pass == 0 {
            first = Some(Point {
                samples: SceneTraits::of(desc).file_samples,
                seconds: out.render_s,
                counters: out.counters,
                mask_coverage: None,
                cmp: compare::compare(&out.film, &reference.total, reference.variance),
            });
        }
        if pass % 2 == 0 {
            match &mut even {
                Some(e) => e.merge(&out.film),
                None => even = Some(out.film.clone()),
            }
        }
        match &mut total {
            Some(t) => t.merge(&out.film),
            None => total = Some(out.film),
        }
    }
    let (Some(total), Some(even), Some(first)) = (total, even, first) else {
        return Err(Failure::failed("no pass rendered"));
    };
    Ok((
        first,
        Estimate {
            passes: ESTIMATE_PASSES,
            estimate: progressive::relative_error(&total, &even),
            measured: compare::compare(&total, &reference.total, reference.variance).relative_rmse,
        },
    ))
}

fn bench_scene(
    renderer: &mut Renderer,
    path: &Path,
    o: &Options,
    progress: &dyn Fn(String),
) -> Result<SceneResult, Failure> {
    let desc = crate::commands::overrides::load(path, &o.set, o.size.as_deref(), None)?;
    let own = turboray::format::load(path)?;
    let name = path
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let reference = reference::obtain(
        renderer,
        path,
        &desc,
        &o.cache,
        o.reference_budget,
        &|n, s| progress(format!("reference: pass {n}, {s:.1} s")),
    )?;
    let deterministic = reference.relative_error == 0.0;
    let t = SceneTraits::of(&desc);
    let (mut as_written_point, mut estimate, mut curves) = (None, None, Vec::new());
    if !deterministic {
        progress("as written".into());
        let (p, e) = as_written(renderer, &desc, &reference)?;
        as_written_point = Some(p);
        let sweep = variants::sweep(&desc);
        let share = o.budget / sweep.len() as f64;
        for (i, v) in sweep.iter().enumerate() {
            curves.push(match v.to_target {
                Some(_) => sweep_to_target(renderer, &desc, &reference, v, i, share, progress)?,
                None => sweep_variant(renderer, &desc, &reference, v, i, share, progress)?,
            });
        }
        estimate = Some(e);
    }
    progress("speed".into());
    let speed = speed_rows(renderer, &desc, o.threads)?;
    Ok(SceneResult {
        thesis_time: report::thesis_time(path),
        name,
        width: desc.render.width,
        height: desc.render.height,
        file_pixels: own.render.width as u64 * own.render.height as u64,
        file_samples: t.file_samples,
        reference,
        deterministic,
        as_written: as_written_point,
        estimate,
        curves,
        speed,
        speed_samples: speed_samples(&t),
    })
}

/// Runs the benchmark on `scenes` and writes its outputs into `o.out`; returns the summary.
pub fn run(scenes: &[PathBuf], o: &Options) -> Result<String, Failure> {
    if !(o.budget > 0.0 && o.reference_budget > 0.0) {
        return Err(Failure::bad_input(
            "--budget and --reference-budget must be > 0",
        ));
    }
    std::fs::create_dir_all(&o.out)
        .map_err(|e| Failure::failed(format!("{}: {e}", o.out.display())))?;
    let mut renderer = Renderer::new(o.threads).map_err(Failure::failed)?;
    let bar = indicatif::ProgressBar::new(scenes.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} scenes  {elapsed}  {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let mut results = Vec::new();
    for path in scenes {
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let progress = |m: String| bar.set_message(format!("{name}: {m}"));
        let r = bench_scene(&mut renderer, path, o, &progress)?;
        if !r.curves.is_empty() {
            let png = o.out.join(report::plot_name(&r.name));
            let tmp = o.out.join(format!(".{}.tmp.png", r.name));
            let title = format!("{} ({}×{})", r.name, r.width, r.height);
            plot::error_vs_time(&tmp, &title, &r.curves).map_err(Failure::failed)?;
            std::fs::rename(&tmp, &png)
                .map_err(|e| Failure::failed(format!("{}: {e}", png.display())))?;
        }
        eprint!("{}", report::scene_summary(&r));
        results.push(r);
        // After every scene, so a long run's finished scenes can be read (and kept).
        report::write(&o.out, &results, renderer.threads(), o)?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    if let Some(readme) = &o.readme {
        readme::update_readme(readme, &o.out, &results, o)?;
    }
    Ok(report::summary_table(&results))
}
