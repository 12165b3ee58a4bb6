//! Background work of the studio: the preview renderer (progressive passes, restarted
//! by a generation counter checked at every tile) and the full-render job queue.

use super::event::{Event, JobState, PreviewStats};
use super::preview::PreviewImage;
use super::toggles::Toggles;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::Arc;
use std::time::{Duration, Instant};
use turboray::film::Film;
use turboray::render::{Counters, RenderJob, RenderOptions, Renderer};
use turboray::scene::SceneDesc;

/// A preview to render: the toggled description at the preview's size.
pub struct PreviewRequest {
    pub generation: u64,
    pub desc: Arc<SceneDesc>,
    pub toggles: Toggles,
    pub width: u32,
    pub height: u32,
}

/// Every effect's samples are cut to this for preview passes; passes then accumulate.
pub const PREVIEW_SAMPLE_CAP: u32 = 1;
/// Refinement stops here (samples per pixel)...
pub const PREVIEW_MAX_SPP: f64 = 4096.0;
/// ...or when the estimated error is below half an 8-bit step.
pub const PREVIEW_TARGET_ERROR: f64 = 0.5 / 255.0;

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
        let mut counters = Counters::default();
        let mut render_s = 0.0;
        let mut dynamic_pixels = 0;
        let mut pass = 0u32;
        let mut batch = 1u32;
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
            let stats = PreviewStats {
                counters,
                spp,
                error: stats_error,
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
                stats: Box::new(stats),
            };
            if events.send(ev).is_err() {
                return;
            }
            // Done when the samples stop mattering: the estimated error is below half an
            // 8-bit step (a scene without random effects reaches 0 at once).
            if spp >= PREVIEW_MAX_SPP || (pass >= 4 && stats_error < PREVIEW_TARGET_ERROR) {
                break;
            }
            batch = (batch * 2).min(16);
        }
    }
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
    let rj = RenderJob {
        pass: 0,
        progress: Some(&progress),
        cancel: Some(&cancel),
        ..RenderJob::default()
    };
    match renderer.render(&rj) {
        Err(e) => JobState::Failed(e),
        Ok(out) if out.cancelled => JobState::Cancelled,
        Ok(out) => match turboray::film::output::save(&out.film, &job.output) {
            Ok(()) => JobState::Done {
                path: job.output.clone(),
                seconds: start.elapsed().as_secs_f64(),
            },
            Err(e) => JobState::Failed(e),
        },
    }
}
