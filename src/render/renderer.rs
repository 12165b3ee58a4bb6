//! The renderer: a thread pool and the scene it renders, kept for as long as its user
//! wants (the CLI for one image, the studio for every preview pass). A pass splits the
//! film into 32×32 tiles pulled from a queue by the pool's workers (thesis 3.8); counters
//! are kept per worker and summed at the end.

use super::camera_samples::SamplePlan;
use super::counters::Counters;
use super::integrator::Tracer;
use super::mask;
use super::phase::{Phase, PhaseTimes};
use super::world::{RenderOptions, RenderScene};
use crate::film::{Film, PixelSums, Share};
use crate::geometry::Ray;
use crate::sampling::warp::concentric_discs;
use crate::sampling::{hash2, SamplerKind};
use crate::scene::SceneDesc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub const TILE: u32 = 32;

/// How one pass is run (not what it renders).
#[derive(Default)]
pub struct RenderJob<'a> {
    /// Progressive pass number: each pass draws fresh samples (pass 0 is the CLI's image).
    pub pass: u32,
    /// Called with (tiles done, tiles in all) after every tile.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Checked before every tile; true stops the render (the result is then partial).
    pub cancel: Option<&'a (dyn Fn() -> bool + Sync)>,
    /// 0 or 1: every pixel. k > 1: only pixels whose x and y are multiples of k (an even
    /// sample of the frame for noise measurements); the rest stay empty (count 0).
    pub pixel_stride: u32,
    /// The part of the render to do (a shard's): the whole by default.
    pub share: Share,
    /// Only the pixels marked here (row-major over the rendered window), when given
    /// (adaptive sampling's later passes).
    pub pixels: Option<&'a [bool]>,
    /// Only this window of the image, into a film of its size; its pixels are those of
    /// the whole render bit for bit (the studio's zoom).
    pub crop: Option<Crop>,
    /// Split the workers' time into phases (`RenderOutput::phases`); the image is the same.
    pub time_phases: bool,
}

/// A window of the image in the whole frame's pixel coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Crop {
    /// The whole of a `width` × `height` frame.
    pub fn whole(width: u32, height: u32) -> Crop {
        Crop {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// The part of this window inside a `width` × `height` frame.
    pub fn within(self, width: u32, height: u32) -> Crop {
        let x = self.x.min(width);
        let y = self.y.min(height);
        Crop {
            x,
            y,
            width: self.width.min(width - x),
            height: self.height.min(height - y),
        }
    }
}

pub struct RenderOutput {
    pub film: Film,
    pub counters: Counters,
    pub dynamic_pixels: u64,
    pub render_s: f64,
    pub threads: usize,
    pub cancelled: bool,
    /// The workers' time by phase, when the job asked for it (zeros otherwise).
    pub phases: PhaseTimes,
}

/// What a renderer has built in its life (the studio shows that toggles rebuild nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Builds {
    pub pools: u32,
    /// Geometry with its search structures (the costly part of a scene).
    pub worlds: u32,
    pub scenes: u32,
}

pub struct Renderer {
    pool: rayon::ThreadPool,
    threads: usize,
    scene: Option<RenderScene>,
    builds: Builds,
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, String> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("render-{i}"))
        .stack_size(16 << 20)
        .build()
        .map_err(|e| e.to_string())
}

impl Renderer {
    /// A renderer on `threads` workers (0: one per core).
    pub fn new(threads: usize) -> Result<Renderer, String> {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        Ok(Renderer {
            pool: pool(threads)?,
            threads,
            scene: None,
            builds: Builds {
                pools: 1,
                ..Builds::default()
            },
        })
    }

    /// Runs `f` in the renderer's thread pool (rayon's parallel iterators in it use its
    /// workers, not a global pool).
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }

    pub fn threads(&self) -> usize {
        self.threads
    }

    pub fn builds(&self) -> Builds {
        self.builds
    }

    pub fn scene(&self) -> Option<&RenderScene> {
        self.scene.as_ref()
    }

    /// Makes `desc` the scene of the following passes, keeping the current geometry when
    /// `desc` has the same (built on the pool's workers otherwise).
    pub fn set_scene(&mut self, desc: &SceneDesc, options: &RenderOptions) -> &RenderScene {
        let previous = self.scene.take().map(|s| s.world);
        let scene = self
            .pool
            .install(|| RenderScene::build_reusing(desc, options, previous.as_ref()));
        self.builds.scenes += 1;
        if previous.is_none_or(|p| !std::sync::Arc::ptr_eq(&p, &scene.world)) {
            self.builds.worlds += 1;
        }
        self.scene.insert(scene)
    }

    /// One pass of the current scene.
    pub fn render(&self, job: &RenderJob) -> Result<RenderOutput, String> {
        let scene = self.scene.as_ref().ok_or("no scene to render")?;
        self.render_scene(scene, job)
    }

    /// One pass of `scene` (built by the caller).
    pub fn render_scene(
        &self,
        scene: &RenderScene,
        job: &RenderJob,
    ) -> Result<RenderOutput, String> {
        let start = Instant::now();
        let mut counters = Counters::default();
        let use_mask = scene.settings.motion_blur.as_ref().is_some_and(|m| m.fast)
            && scene.shutter.is_some()
            && !scene.settings.raytrace5d;
        let mask = match (&scene.shutter, use_mask) {
            (Some(sh), true) => Some(self.pool.install(|| mask::build(scene, sh, &mut counters))),
            _ => None,
        };
        let frame = Crop::whole(scene.camera.width, scene.camera.height);
        let win = job
            .crop
            .map_or(frame, |c| c.within(frame.width, frame.height));
        let (w, h) = (win.width, win.height);
        let tiles_x = w.div_ceil(TILE);
        // The work of this share in row-major order over the window: its tiles, or, in a
        // pass over marked pixels (adaptive sampling's), each tile's rows that hold one,
        // since those are few and far between and whole tiles left a worker idle at the
        // end (the pixels are the same, whoever renders them).
        let mut tiles: Vec<Crop> = Vec::new();
        for t in (0..tiles_x * h.div_ceil(TILE)).filter(|&t| job.share.has_tile(t as usize)) {
            let (x, y) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
            let tile = Crop {
                x,
                y,
                width: TILE.min(w - x),
                height: TILE.min(h - y),
            };
            match job.pixels {
                None => tiles.push(tile),
                Some(m) => tiles.extend(
                    (y..y + tile.height)
                        .map(|y| Crop {
                            y,
                            height: 1,
                            ..tile
                        })
                        .filter(|r| {
                            let row = (r.y * w + r.x) as usize;
                            m.get(row..row + r.width as usize)
                                .is_some_and(|p| p.contains(&true))
                        }),
                ),
            }
        }
        let ntiles = tiles.len();
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let film = Mutex::new(self.pool.install(|| Film::new_parallel(w, h)));
        let totals = Mutex::new((Counters::default(), PhaseTimes::default()));
        let cancelled = AtomicBool::new(false);
        let (base, first) = pass_sequence(scene, job.pass);
        let stride = job.pixel_stride.max(1);
        // Most passes take every pixel: no division per pixel for them.
        let every_pixel = stride == 1 && job.pixels.is_none();
        // (x, y) in the window; the stride counts in the frame.
        let in_stride = |x: u32, y: u32| {
            every_pixel
                || (x + win.x).is_multiple_of(stride)
                    && (y + win.y).is_multiple_of(stride)
                    && job
                        .pixels
                        .is_none_or(|m| m.get((y * w + x) as usize) == Some(&true))
        };
        // The plans of a pixel the motion mask leaves out and of one it marks, and the
        // samples of each this share takes.
        let plans = [false, true].map(|marked| {
            let plan = SamplePlan::new(scene, marked).from_index(first);
            (plan, job.share.samples(plan.count()))
        });
        let worker = || {
            let mut tr = Tracer::new(scene);
            if job.time_phases {
                tr.time_phases();
            }
            let mut buf = Vec::with_capacity((TILE * TILE) as usize);
            let mut stats = Vec::with_capacity((TILE * TILE) as usize);
            let mut batch = CameraRays::new();
            loop {
                if job.cancel.is_some_and(|c| c()) {
                    cancelled.store(true, Ordering::Relaxed);
                    break;
                }
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(tile) = tiles.get(k) else {
                    break;
                };
                let pass = PassPixels {
                    win,
                    base,
                    plans: &plans,
                    mask: mask.as_ref(),
                };
                trace_tile(&mut tr, &mut batch, &mut buf, *tile, &pass, &in_stride);
                // The statistics are read before the lock, which is taken once per
                // finished tile, never per ray.
                stats.clear();
                stats.extend(buf.iter().map(|(_, s)| s.stats()));
                {
                    let mut f = film.lock().unwrap_or_else(|e| e.into_inner());
                    for (&(i, sums), &st) in buf.iter().zip(&stats) {
                        f.set_with_stats(i, (sums, st));
                    }
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(p) = job.progress {
                    p(d, ntiles);
                }
            }
            let mut t = totals.lock().unwrap_or_else(|e| e.into_inner());
            t.0 += tr.counters;
            t.1 += tr.clock.times();
        };
        self.pool.scope(|s| {
            for _ in 0..self.threads {
                s.spawn(|_| worker());
            }
        });
        let (worker_counters, phases) = totals.into_inner().unwrap_or_else(|e| e.into_inner());
        counters += worker_counters;
        Ok(RenderOutput {
            film: film.into_inner().unwrap_or_else(|e| e.into_inner()),
            counters,
            dynamic_pixels: mask.as_ref().map_or(0, |m| m.dynamic_pixels),
            render_s: start.elapsed().as_secs_f64(),
            threads: self.threads,
            cancelled: cancelled.load(Ordering::Relaxed),
            phases,
        })
    }
}

/// The key of a pass's samples and the index of its first sample in the pixel's sequence.
/// 5D Sobol passes carry two sequences on, the even passes one and the odd passes the
/// other: pass p takes n samples from index (p / 2)·n of sequence p mod 2. Passes of one
/// sequence then fill in each other's gaps (at 256 samples, 16-sample passes reach 17 %
/// less error on the Mitsuba peer scene than passes each scrambled anew), and the two
/// halves stay independent, as the error estimate needs. Other samplers draw each pass
/// afresh.
fn pass_sequence(scene: &RenderScene, pass: u32) -> (u64, u32) {
    let s = &scene.settings;
    let n = s.samples.max(1);
    if s.raytrace5d && s.sampler == SamplerKind::Sobol {
        if let Some(first) = (pass / 2)
            .checked_mul(n)
            .filter(|f| f.checked_add(n).is_some())
        {
            return (hash2(s.seed, (pass % 2) as u64), first);
        }
    }
    (hash2(s.seed, pass as u64), 0)
}

/// What the tiles of a pass share: the window (in the frame), the pass's key, the sample
/// plans (of a pixel the motion mask leaves out, of one it marks, each with the samples
/// of this share) and the mask.
struct PassPixels<'a> {
    win: Crop,
    base: u64,
    plans: &'a [(SamplePlan, std::ops::Range<u32>); 2],
    mask: Option<&'a mask::MotionMask>,
}

/// The pixels of `tile` (in the window) that `in_stride` takes, traced into `buf`: (index
/// in the window, sums). A function of its own rather than part of the worker's closure,
/// whose code it slowed.
#[inline(never)]
fn trace_tile(
    tr: &mut Tracer,
    batch: &mut CameraRays,
    buf: &mut Vec<(usize, PixelSums)>,
    tile: Crop,
    pass: &PassPixels,
    in_stride: &impl Fn(u32, u32) -> bool,
) {
    let win = pass.win;
    let (x0, y0) = (tile.x, tile.y);
    let (x1, y1) = (x0 + tile.width, y0 + tile.height);
    buf.clear();
    for y in y0..y1 {
        for x in x0..x1 {
            // Pixels left out stay empty, as the film starts.
            if !in_stride(x, y) {
                continue;
            }
            let (fx, fy) = (x + win.x, y + win.y);
            let marked = pass.mask.is_none_or(|m| m.is_marked(fx, fy));
            let (plan, range) = &pass.plans[marked as usize];
            buf.push(((y * win.width + x) as usize, PixelSums::default()));
            let slot = buf.len() - 1;
            let (pixel, range) = ((fx, fy), range.clone());
            queue_pixel(tr, batch, buf, slot, pixel, pass.base, plan, range);
        }
    }
    batch.trace(tr, buf);
    tr.clock.enter(Phase::Shading);
}

/// Queues the camera samples of pixel (x, y) in `range` (its plan's), traced as the batch
/// fills into the sums of `buf[slot]`.
#[allow(clippy::too_many_arguments)]
fn queue_pixel(
    tr: &mut Tracer,
    batch: &mut CameraRays,
    buf: &mut [(usize, PixelSums)],
    slot: usize,
    (x, y): (u32, u32),
    base: u64,
    plan: &SamplePlan,
    range: std::ops::Range<u32>,
) {
    tr.clock.enter(Phase::CameraSampling);
    let pk = hash2(base, (y as u64) << 32 | x as u64);
    let count = plan.count();
    plan.for_range(pk, range, |s| {
        let n = batch.n;
        batch.film[n] = [x as f32 + s.film[0], y as f32 + s.film[1]];
        batch.lens[n] = s.lens;
        batch.time[n] = s.time;
        batch.samples[n] = (pk, s.index, count);
        batch.slots[n] = slot as u32;
        batch.n += 1;
        if batch.n == CAMERA_BATCH {
            batch.trace(tr, buf);
        }
    });
}

/// Camera samples waiting to be traced together, of one pixel or of neighbours in a tile
/// (one per worker, reused): each with its point on the film (in pixels), on the lens
/// (the unit square's, see `CameraSample::lens`) and in time, its sample (pixel key,
/// index, the pixel's count) and the slot of its pixel's sums.
struct CameraRays {
    film: [[f32; 2]; CAMERA_BATCH],
    lens: [[f32; 2]; CAMERA_BATCH],
    time: [f32; CAMERA_BATCH],
    samples: [(u64, u32, u32); CAMERA_BATCH],
    slots: [u32; CAMERA_BATCH],
    n: usize,
    rays: [Ray; CAMERA_BATCH],
}

impl CameraRays {
    fn new() -> CameraRays {
        CameraRays {
            film: [[0.0; 2]; CAMERA_BATCH],
            lens: [[0.0; 2]; CAMERA_BATCH],
            time: [0.0; CAMERA_BATCH],
            samples: [(0, 0, 0); CAMERA_BATCH],
            slots: [0; CAMERA_BATCH],
            n: 0,
            rays: [Ray::new(glam::Vec3::ZERO, glam::Vec3::Z, 0.0); CAMERA_BATCH],
        }
    }

    /// Traces the waiting samples into their pixels' sums and empties the batch (their
    /// lens points mapped onto the disc together).
    fn trace(&mut self, tr: &mut Tracer, buf: &mut [(usize, PixelSums)]) {
        let n = self.n;
        if n == 0 {
            return;
        }
        let camera = &tr.scene.camera;
        let mut discs = [[0.0; 2]; CAMERA_BATCH];
        concentric_discs(&self.lens[..n], &mut discs);
        let points = self.film.iter().zip(&discs).zip(&self.time);
        for (ray, (([fx, fy], &lens), &time)) in self.rays[..n].iter_mut().zip(points) {
            *ray = camera.ray(*fx, *fy, lens, time);
        }
        let (rays, samples, slots) = (&self.rays[..n], &self.samples[..n], &self.slots[..n]);
        tr.trace_camera_rays(rays, samples, |tr, i, c| {
            if c.is_finite() {
                buf[slots[i] as usize].1.add(c);
            } else {
                tr.counters.invalid += 1;
            }
        });
        tr.clock.enter(Phase::CameraSampling);
        self.n = 0;
    }
}

/// Camera rays searched together (the SIMD lanes of the flat search): a pixel's, or those
/// of neighbouring pixels when each has fewer.
const CAMERA_BATCH: usize = 8;
