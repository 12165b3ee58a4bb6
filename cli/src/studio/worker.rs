//! Background work of the studio: the preview renderer (progressive passes, restarted
//! by a generation counter checked at every tile) and the full-render job queue.

use super::event::{Calibration, Event, JobState, PreviewStats};
use super::preview::PreviewImage;
use super::toggles::Toggles;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray::film::Film;
use turboray::render::progressive::{self, ErrorTarget};
use turboray::render::{Counters, Crop, RenderJob, RenderOptions, Renderer};
use turboray::scene::SceneDesc;

/// A preview to render: the toggled description at the preview's size.
pub struct PreviewRequest {
    pub generation: u64,
    pub desc: Arc<SceneDesc>,
    pub toggles: Toggles,
    pub width: u32,
    pub height: u32,
    /// Only this window of the `width` × `height` frame (the zoom).
    pub crop: Option<Crop>,
}

/// Every effect's samples are cut to this for preview passes; passes then accumulate.
pub const PREVIEW_SAMPLE_CAP: u32 = 1;
/// Refinement stops here (samples per pixel, or passes, which adaptive passes outrun)...
pub const PREVIEW_MAX_SPP: f64 = 4096.0;
pub const PREVIEW_MAX_PASSES: u32 = 16384;
/// ...or when the estimated error is below half an 8-bit step.
pub const PREVIEW_TARGET_ERROR: f64 = 0.5 / 255.0;
/// From this many passes on, a batch renders only the pixels noisier than the image's RMS
/// error (`progressive::noisier_than_rms`); before it, a pixel's two halves say too little.
pub const PREVIEW_ADAPTIVE_FROM: u32 = 8;

/// The preview description: same scene and camera, preview-sized film.
pub fn preview_desc(
    desc: &SceneDesc,
    toggles: &Toggles,
    width: u32,
    height: u32,
) -> (SceneDesc, RenderOptions) {
    let (mut d, mut o) = toggles.apply(desc);
    d.render.width = width.max(1);
    d.render.height = height.max(1);
    o.sample_cap = Some(PREVIEW_SAMPLE_CAP);
    (d, o)
}

/// Runs previews until the request channel closes, on one renderer (one thread pool, and
/// geometry rebuilt only when a request changes it). `current` holds the newest
/// generation: a render whose generation is older stops at its next tile. `jobs_busy`
/// pauses refinement.
pub fn preview_loop(
    requests: Receiver<PreviewRequest>,
    current: Arc<AtomicU64>,
    jobs_busy: Arc<AtomicBool>,
    threads: usize,
    events: Sender<Event>,
) {
    let mut renderer = match Renderer::new(threads) {
        Ok(r) => r,
        Err(e) => {
            let _ = events.send(Event::Loaded(Err(format!("preview threads: {e}"))));
            return;
        }
    };
    let mut pending: Option<PreviewRequest> = None;
    loop {
        let req = match pending.take() {
            Some(r) => r,
            None => match requests.recv() {
                Ok(r) => r,
                Err(_) => return,
            },
        };
        // Only the newest request matters.
        let mut req = req;
        while let Ok(newer) = requests.try_recv() {
            req = newer;
        }
        let gen = req.generation;
        let stale = || current.load(Ordering::Relaxed) != gen;
        let (desc, options) = preview_desc(&req.desc, &req.toggles, req.width, req.height);
        let build_start = Instant::now();
        renderer.set_scene(&desc, &options);
        let build_s = build_start.elapsed().as_secs_f64();
        let mut film: Option<Film> = None;
        // The even passes apart: with the whole, they give the estimate of the relative
        // RMSE `render --target-error` uses.
        let mut even: Option<Film> = None;
        let mut curve: Vec<(f64, f64)> = Vec::new();
        let mut counters = Counters::default();
        let mut render_s = 0.0;
        let mut dynamic_pixels = 0;
        let mut pass = 0u32;
        let mut batch = 1u32;
        let mut active: Option<Vec<bool>> = None;
        let mut last_stats: Option<PreviewStats> = None;
        let mut converged = false;
        'passes: loop {
            if stale() {
                break;
            }
            if let Ok(newer) = requests.try_recv() {
                pending = Some(newer);
                break;
            }
            if pass > 0 && jobs_busy.load(Ordering::Relaxed) {
                // A full render runs: keep the first frame, refine later.
                match requests.recv_timeout(Duration::from_millis(100)) {
                    Ok(newer) => {
                        pending = Some(newer);
                        break;
                    }
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => continue,
                    Err(_) => return,
                }
            }
            let cancel = || stale();
            for _ in 0..batch {
                let job = RenderJob {
                    pass,
                    progress: None,
                    cancel: Some(&cancel),
                    crop: req.crop,
                    pixels: active.as_deref(),
                    ..RenderJob::default()
                };
                let Ok(out) = renderer.render(&job) else {
                    break 'passes;
                };
                if out.cancelled {
                    break 'passes;
                }
                counters += out.counters;
                render_s += out.render_s;
                dynamic_pixels = out.dynamic_pixels;
                if pass.is_multiple_of(2) {
                    match &mut even {
                        Some(f) => f.merge(&out.film),
                        None => even = Some(out.film.clone()),
                    }
                }
                match &mut film {
                    Some(f) => f.merge(&out.film),
                    None => film = Some(out.film),
                }
                pass += 1;
            }
            let (Some(f), Some(scene)) = (&film, renderer.scene()) else {
                break;
            };
            let spp = f.mean_spp();
            let stats_error = f.estimated_error();
            let relative_error = match (&even, pass >= 2) {
                (Some(e), true) => Some(progressive::relative_error(f, e)),
                _ => None,
            };
            if let Some(e) = relative_error {
                curve.push((render_s, e));
            }
            let stats = PreviewStats {
                counters,
                spp,
                error: stats_error,
                relative_error,
                curve: curve.clone(),
                calibration: None,
                render_s,
                build_s,
                accel: scene.world.surfaces.geom.stats(),
                builds: renderer.builds(),
                dynamic_pixels,
                pixels: f.pixels.len() as u64,
                passes: pass,
            };
            let ev = Event::Preview {
                generation: gen,
                image: PreviewImage::from_film(f),
                stats: Box::new(stats.clone()),
            };
            if events.send(ev).is_err() {
                return;
            }
            last_stats = Some(stats);
            // Done when the samples stop mattering: the estimated error is below half an
            // 8-bit step (a scene without random effects reaches 0 at once).
            if spp >= PREVIEW_MAX_SPP
                || pass >= PREVIEW_MAX_PASSES
                || (pass >= 4 && stats_error < PREVIEW_TARGET_ERROR)
            {
                converged = true;
                break;
            }
            batch = (batch * 2).min(16);
            if let (Some(ev), true) = (&even, pass >= PREVIEW_ADAPTIVE_FROM) {
                active = progressive::noisier_than_rms(f, ev);
            }
        }
        // Then the file's own settings, two passes at the preview's size, measure what a
        // queued render's samples cost and buy (the capped preview says neither).
        if let (true, Some(mut stats), Some(f)) = (converged, last_stats, &film) {
            if let Some(c) = calibrate(&mut renderer, &req, &current) {
                stats.calibration = Some(c);
                let ev = Event::Preview {
                    generation: gen,
                    image: PreviewImage::from_film(f),
                    stats: Box::new(stats),
                };
                if events.send(ev).is_err() {
                    return;
                }
            }
        }
    }
}

/// Passes of a job rendered to a target error at most.
pub const JOB_MAX_PASSES: u32 = 256;

/// Two passes of the file's own settings (uncapped) at the preview's size: their render
/// seconds and estimated relative RMSE, or None when stopped by a newer request.
fn calibrate(
    renderer: &mut Renderer,
    req: &PreviewRequest,
    current: &AtomicU64,
) -> Option<Calibration> {
    let (mut desc, options) = req.toggles.apply(&req.desc);
    desc.render.width = req.width.max(1);
    desc.render.height = req.height.max(1);
    renderer.set_scene(&desc, &options);
    let cancel = || current.load(Ordering::Relaxed) != req.generation;
    let mut halves = Vec::new();
    let mut seconds = 0.0;
    for pass in 0..2 {
        let job = RenderJob {
            pass,
            cancel: Some(&cancel),
            crop: req.crop,
            ..RenderJob::default()
        };
        let out = renderer.render(&job).ok()?;
        if out.cancelled {
            return None;
        }
        seconds += out.render_s;
        halves.push(out.film);
    }
    let mut total = halves[0].clone();
    total.merge(&halves[1]);
    Some(Calibration {
        seconds,
        error: progressive::relative_error(&total, &halves[0]),
        min_passes: progressive::default_min_passes(renderer.scene()?, false),
    })
}

/// The first `STEM-NNN.png` in `dir` that is neither on disk nor in `taken`.
pub fn free_output(dir: &Path, stem: &str, taken: &[PathBuf]) -> PathBuf {
    (1u32..)
        .map(|k| dir.join(format!("{stem}-{k:03}.png")))
        .find(|p| !p.exists() && !taken.contains(p))
        .unwrap_or_else(|| dir.join(format!("{stem}.png")))
}

/// A full-quality render to run.
pub struct JobRequest {
    pub id: u64,
    pub desc: Arc<SceneDesc>,
    pub toggles: Toggles,
    pub output: PathBuf,
    pub cancel: Arc<AtomicBool>,
    /// Render passes until the estimated relative RMSE is this (else the file's one pass).
    pub target_error: Option<f64>,
}

/// Runs queued jobs in order until the channel closes, on a renderer kept while the
/// jobs ask for the same number of threads.
pub fn job_loop(requests: Receiver<JobRequest>, busy: Arc<AtomicBool>, events: Sender<Event>) {
    let mut renderer: Option<Renderer> = None;
    while let Ok(job) = requests.recv() {
        if job.cancel.load(Ordering::Relaxed) {
            continue;
        }
        busy.store(true, Ordering::Relaxed);
        let state = run_job(&job, &mut renderer, &events);
        busy.store(false, Ordering::Relaxed);
        if events.send(Event::Job { id: job.id, state }).is_err() {
            return;
        }
    }
}

fn run_job(job: &JobRequest, renderer: &mut Option<Renderer>, events: &Sender<Event>) -> JobState {
    let start = Instant::now();
    let (desc, options) = job.toggles.apply(&job.desc);
    let threads = desc.render.threads as usize;
    if renderer
        .as_ref()
        .is_none_or(|r| threads != 0 && r.threads() != threads)
    {
        match Renderer::new(threads) {
            Ok(r) => *renderer = Some(r),
            Err(e) => return JobState::Failed(e),
        }
    }
    let Some(renderer) = renderer.as_mut() else {
        return JobState::Failed("no renderer".into());
    };
    renderer.set_scene(&desc, &options);
    let last = std::sync::Mutex::new(Instant::now() - Duration::from_secs(1));
    let progress = |done: usize, all: usize| {
        let mut l = last.lock().unwrap_or_else(|e| e.into_inner());
        if l.elapsed() < Duration::from_millis(200) && done < all {
            return;
        }
        *l = Instant::now();
        let frac = done as f64 / all.max(1) as f64;
        let el = start.elapsed().as_secs_f64();
        let eta_s = (frac > 0.0).then(|| el * (1.0 - frac) / frac);
        let _ = events.send(Event::Job {
            id: job.id,
            state: JobState::Running { done: frac, eta_s },
        });
    };
    let cancel = || job.cancel.load(Ordering::Relaxed);
    let (film, rays, error) = match job.target_error {
        None => {
            let rj = RenderJob {
                pass: 0,
                progress: Some(&progress),
                cancel: Some(&cancel),
                ..RenderJob::default()
            };
            match renderer.render(&rj) {
                Err(e) => return JobState::Failed(e),
                Ok(out) if out.cancelled => return JobState::Cancelled,
                Ok(out) => {
                    let error = sample_variance_error(&out.film);
                    (out.film, out.counters.total(), error)
                }
            }
        }
        Some(target) => {
            let t = ErrorTarget {
                target,
                min_passes: None,
                max_passes: JOB_MAX_PASSES,
                adaptive: false,
            };
            // Progress is the estimate's way to the target: error ∝ passes^−½.
            let after_pass = |passes: u32, error: Option<f64>| {
                let frac = match error {
                    Some(e) if e > 0.0 => (target / e).powi(2).min(1.0),
                    _ => 0.0,
                }
                .max(passes as f64 / JOB_MAX_PASSES as f64);
                let el = start.elapsed().as_secs_f64();
                let _ = events.send(Event::Job {
                    id: job.id,
                    state: JobState::Running {
                        done: frac,
                        eta_s: (frac > 0.0).then(|| el * (1.0 - frac) / frac),
                    },
                });
            };
            match progressive::render_to_error_with(renderer, &t, Some(&cancel), &after_pass) {
                Err(e) => return JobState::Failed(e),
                Ok(p) if p.cancelled => return JobState::Cancelled,
                Ok(p) => {
                    let error = p.error_by_pass.last().copied();
                    (p.film, p.counters.total(), error)
                }
            }
        }
    };
    let seconds = start.elapsed().as_secs_f64();
    let done = |path: PathBuf, moved| JobState::Done {
        path,
        seconds,
        rays,
        error,
        moved,
    };
    match turboray::film::output::save(&film, &job.output) {
        Ok(()) => done(job.output.clone(), None),
        // The render is not lost to a missing folder or a full disk: kept elsewhere.
        Err(e) => {
            let kept = fallback_output(&job.output);
            match turboray::film::output::save(&film, &kept) {
                Ok(()) => {
                    let why = format!("{e}; kept as {}", kept.display());
                    done(kept, Some(why))
                }
                Err(again) => JobState::Failed(format!("{e}; and {again}")),
            }
        }
    }
}

/// Where a render that cannot be written to `wanted` is kept: the temporary folder, under
/// the same name (or the first free one after it).
pub fn fallback_output(wanted: &Path) -> PathBuf {
    let dir = std::env::temp_dir();
    let name = wanted
        .file_name()
        .map_or("render.png".into(), |n| n.to_owned());
    let first = dir.join(&name);
    if !first.exists() {
        return first;
    }
    let path = Path::new(&name);
    let stem = path.file_stem().unwrap_or_default().to_string_lossy();
    let ext = path
        .extension()
        .map_or("png".into(), |e| e.to_string_lossy());
    free_output(&dir, &format!("{stem}-kept"), &[]).with_extension(ext.as_ref())
}

/// A one-pass image's relative error from its pixels' sample variance: the RMS standard
/// error of their mean luminance over the image's mean luminance (None when no pixel has
/// two samples or the image is black).
pub fn sample_variance_error(film: &turboray::film::Film) -> Option<f64> {
    let n = film.width as f64 * film.height as f64;
    if film.pixels.iter().all(|p| p.count < 2) || n == 0.0 {
        return None;
    }
    let mean = (0..film.height)
        .flat_map(|y| (0..film.width).map(move |x| (x, y)))
        .map(|(x, y)| turboray::film::luminance(film.get(x, y)) as f64)
        .sum::<f64>()
        / n;
    (mean > 0.0).then(|| film.estimated_error() / mean)
}
