//! Rendering: camera samples around the integrator, 32×32 tiles pulled from a queue by
//! the workers of a rayon pool (thesis 3.8), counters per worker summed at the end.

pub mod camera;
pub mod counters;
pub mod integrator;
pub mod lights;
pub mod mask;
pub mod prediction;
pub mod world;

use crate::film::{Film, PixelAccumulator};
use crate::sampling::warp::concentric_disc;
use crate::sampling::SamplerKind;
use crate::sampling::{hash2, Pattern};
pub use counters::Counters;
use integrator::Tracer;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;
pub use world::{RenderOptions, RenderScene};

pub const TILE: u32 = 32;

const TAG_AA: u64 = 0xAA;
const TAG_LENS: u64 = 0x1E45;
const TAG_TIME: u64 = 0x7173;
const TAG_5D: u64 = 0x5D;

/// How one render is run (not what it renders).
#[derive(Default)]
pub struct RenderJob<'a> {
    pub threads: usize,
    /// Progressive pass number: each pass draws fresh samples (pass 0 is the CLI's image).
    pub pass: u32,
    /// Called with (tiles done, tiles in all) after every tile.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Checked before every tile; true stops the render (the result is then partial).
    pub cancel: Option<&'a (dyn Fn() -> bool + Sync)>,
    /// 0 or 1: every pixel. k > 1: only pixels whose x and y are multiples of k (an even
    /// sample of the frame for noise measurements); the rest stay empty (count 0).
    pub pixel_stride: u32,
}

pub struct RenderOutput {
    pub film: Film,
    pub counters: Counters,
    pub dynamic_pixels: u64,
    pub render_s: f64,
    pub threads: usize,
    pub cancelled: bool,
}

/// Camera-sample plan of one pixel.
struct PixelPlan {
    aa: u32,
    lens: u32,
    times: u32,
    five_d: Option<u32>,
}

fn plan(scene: &RenderScene, marked: bool) -> PixelPlan {
    let s = &scene.settings;
    let lens = s.depth_of_field.as_ref().map_or(1, |d| d.samples);
    let times = match (&scene.shutter, &s.motion_blur) {
        (Some(_), Some(m)) if marked => m.samples,
        _ => 1,
    };
    PixelPlan {
        aa: if s.aa { scene.aa_samples } else { 1 },
        lens,
        times,
        five_d: s.raytrace5d.then_some(s.samples),
    }
}

/// Renders one pixel: every camera sample of the plan, traced and averaged.
fn render_pixel(tr: &mut Tracer, x: u32, y: u32, marked: bool, base: u64) -> PixelAccumulator {
    let scene = tr.scene;
    let p = plan(scene, marked);
    let kind = tr.sampler;
    let pk = hash2(base, (y as u64) << 32 | x as u64);
    let cam = &scene.camera;
    let dof = scene.settings.depth_of_field.is_some();
    let shutter = scene.shutter;
    let time_of = |u: f32| shutter.map_or(scene.static_time, |s| s.sample(u));
    let mut acc = PixelAccumulator::default();
    let mut shoot = |tr: &mut Tracer, fx: f32, fy: f32, lens: [f32; 2], t: f32, s: u64| {
        let ray = cam.ray(x as f32 + fx, y as f32 + fy, lens, t);
        tr.counters.primary += 1;
        tr.camera_sample = Some((pk, s as u32));
        let c = tr.trace(&ray, 0, 1.0, hash2(pk, s));
        tr.camera_sample = None;
        if c.is_finite() {
            acc.add(c);
        } else {
            tr.counters.invalid += 1;
        }
    };
    if let Some(n) = p.five_d {
        // 5D (thesis 3.7): each primary ray has its own (xa, ya, xd, yd, t).
        let pat = Pattern::new(kind, hash2(pk, TAG_5D), n);
        let lens_pat = Pattern::new(kind, hash2(pk, TAG_LENS), n);
        let time_pat = Pattern::new(kind, hash2(pk, TAG_TIME), n);
        for s in 0..n {
            let (pix, lens, t) = match kind {
                // One jointly stratified 5-D Owen-scrambled Sobol point: padding (2+2+1) loses
                // the stratification once blur mixes the dimensions (Burley 2020).
                SamplerKind::Sobol => {
                    let q = pat.get4(s, 0);
                    let t = if shutter.is_some() {
                        pat.get1(s, 4)
                    } else {
                        0.0
                    };
                    ([q[0], q[1]], [q[2], q[3]], t)
                }
                // Stratified per effect, strata of lens and time shuffled against the pixel's.
                _ => (
                    pat.get2(s, 0),
                    lens_pat.get2(crate::sampling::permute(s, n, lens_pat.key), 0),
                    time_pat.get1(s, 0),
                ),
            };
            let (fx, fy) = if scene.settings.aa {
                (pix[0], pix[1])
            } else {
                (0.5, 0.5)
            };
            let lens = if dof {
                concentric_disc(lens)
            } else {
                [0.0, 0.0]
            };
            shoot(tr, fx, fy, lens, time_of(t), s as u64);
        }
        return acc;
    }
    // Nested (thesis 3.7): AA × lens × time.
    let jitter = Pattern::new(SamplerKind::Random, hash2(pk, TAG_AA), p.aa);
    for a in 0..p.aa {
        let (fx, fy) = if p.aa == 16 {
            let j = jitter.get2(a, 0);
            (((a % 4) as f32 + j[0]) / 4.0, ((a / 4) as f32 + j[1]) / 4.0)
        } else if scene.settings.aa {
            // Fewer than 16 (a sample cap): uniform over the pixel, still unbiased.
            let j = jitter.get2(a, 0);
            (j[0], j[1])
        } else {
            (0.5, 0.5)
        };
        let lens_pat = Pattern::new(kind, hash2(pk, TAG_LENS + ((a as u64) << 8)), p.lens);
        for d in 0..p.lens {
            let lens = if dof {
                concentric_disc(lens_pat.get2(d, 0))
            } else {
                [0.0, 0.0]
            };
            let idx = a * p.lens + d;
            let time_pat = Pattern::new(kind, hash2(pk, TAG_TIME + ((idx as u64) << 8)), p.times);
            for m in 0..p.times {
                let t = time_of(time_pat.get1(m, 0));
                shoot(tr, fx, fy, lens, t, (idx * p.times + m) as u64);
            }
        }
    }
    acc
}

/// Renders the scene into a film.
pub fn render(scene: &RenderScene, job: &RenderJob) -> Result<RenderOutput, String> {
    let threads = if job.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        job.threads
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("render-{i}"))
        .stack_size(16 << 20)
        .build()
        .map_err(|e| e.to_string())?;
    let start = Instant::now();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut counters = Counters::default();
    let use_mask = scene.settings.motion_blur.as_ref().is_some_and(|m| m.fast)
        && scene.shutter.is_some()
        && !scene.settings.raytrace5d;
    let mask = match (&scene.shutter, use_mask) {
        (Some(sh), true) => Some(pool.install(|| mask::build(scene, sh, &mut counters))),
        _ => None,
    };
    let tiles_x = w.div_ceil(TILE);
    let tiles_y = h.div_ceil(TILE);
    let ntiles = (tiles_x * tiles_y) as usize;
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let film = Mutex::new(Film::new(w, h));
    let totals = Mutex::new(Counters::default());
    let cancelled = std::sync::atomic::AtomicBool::new(false);
    let base = hash2(scene.settings.seed, job.pass as u64);
    let stride = job.pixel_stride.max(1);
    let in_stride = |x: u32, y: u32| x.is_multiple_of(stride) && y.is_multiple_of(stride);
    pool.scope(|s| {
        for _ in 0..threads {
            s.spawn(|_| {
                let mut tr = Tracer::new(scene);
                let mut buf = Vec::with_capacity((TILE * TILE) as usize);
                loop {
                    if job.cancel.is_some_and(|c| c()) {
                        cancelled.store(true, Ordering::Relaxed);
                        break;
                    }
                    let t = next.fetch_add(1, Ordering::Relaxed);
                    if t >= ntiles {
                        break;
                    }
                    let (tx, ty) = (t as u32 % tiles_x, t as u32 / tiles_x);
                    let (x0, y0) = (tx * TILE, ty * TILE);
                    let (x1, y1) = ((x0 + TILE).min(w), (y0 + TILE).min(h));
                    buf.clear();
                    for y in y0..y1 {
                        for x in x0..x1 {
                            if !in_stride(x, y) {
                                buf.push(Default::default());
                                continue;
                            }
                            let marked = mask.as_ref().is_none_or(|m| m.is_marked(x, y));
                            buf.push(render_pixel(&mut tr, x, y, marked, base).finish());
                        }
                    }
                    {
                        // One lock per finished tile, never per ray.
                        let mut f = film.lock().unwrap_or_else(|e| e.into_inner());
                        let mut k = 0;
                        for y in y0..y1 {
                            for x in x0..x1 {
                                f.pixels[(y * w + x) as usize] = buf[k];
                                k += 1;
                            }
                        }
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(p) = job.progress {
                        p(d, ntiles);
                    }
                }
                *totals.lock().unwrap_or_else(|e| e.into_inner()) += tr.counters;
            });
        }
    });
    counters += totals.into_inner().unwrap_or_else(|e| e.into_inner());
    Ok(RenderOutput {
        film: film.into_inner().unwrap_or_else(|e| e.into_inner()),
        counters,
        dynamic_pixels: mask.as_ref().map_or(0, |m| m.dynamic_pixels),
        render_s: start.elapsed().as_secs_f64(),
        threads,
        cancelled: cancelled.load(Ordering::Relaxed),
    })
}
