//! `turboray trace`: the bare intersection kernel on a batch of rays, for comparison with
//! other kernels on identical work (records of 8 little-endian f32: ox oy oz tmin dx dy dz
//! tmax; hits are (f32 t, u32 prim)).

use glam::Vec3;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;
use turboray::accel::{AccelKind, Geometry, PrimSet, QueryScratch};
use turboray::geometry::{Ray, TriVerts};
use turboray::scene::Mesh;

pub const RAY_RECORD_BYTES: usize = 32;
pub const HIT_RECORD_BYTES: usize = 8;

/// One ray of a batch with its interval.
#[derive(Clone, Copy, Debug)]
pub struct BatchRay {
    pub ray: Ray,
    pub tmin: f32,
    pub tmax: f32,
}

/// Decodes a ray batch; the length must be a whole number of records.
pub fn decode_rays(bytes: &[u8]) -> Result<Vec<BatchRay>, String> {
    if !bytes.len().is_multiple_of(RAY_RECORD_BYTES) {
        return Err(format!(
            "ray file size {} is not a multiple of {RAY_RECORD_BYTES} bytes",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(RAY_RECORD_BYTES)
        .map(|c| {
            let f =
                |k: usize| f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]);
            BatchRay {
                ray: Ray::new(
                    Vec3::new(f(0), f(1), f(2)),
                    Vec3::new(f(4), f(5), f(6)),
                    0.0,
                ),
                tmin: f(3),
                tmax: f(7),
            }
        })
        .collect())
}

/// Result of a kernel run.
#[derive(Clone, Debug)]
pub struct TraceReport {
    /// The worker threads were pinned to CPUs.
    pub pinned: bool,
    pub tris: usize,
    pub rays: usize,
    pub build_s: f64,
    /// Median over the timed passes (the only pass when `repeat` is 1).
    pub trace_s: f64,
    pub trace_s_min: f64,
    pub repeat: usize,
    /// Process CPU seconds / (wall seconds × threads) over the reported timed passes
    /// (with `repeat` > 1, where it can be read).
    pub cpu_util: Option<f64>,
    /// Attempts at the timed passes, and which one is reported.
    pub tries: usize,
    pub kept_try: usize,
    pub threads: usize,
    pub accel: AccelKind,
    pub nodes: usize,
    /// Bytes of everything the traversal reads (nodes, references, triangle data).
    pub bytes: usize,
    pub hits: Vec<u8>,
}

impl TraceReport {
    pub fn mrays_per_s(&self) -> f64 {
        if self.trace_s > 0.0 {
            self.rays as f64 / self.trace_s / 1e6
        } else {
            0.0
        }
    }

    pub fn bytes_per_triangle(&self) -> f64 {
        self.bytes as f64 / self.tris.max(1) as f64
    }

    pub fn json(&self) -> String {
        serde_json::json!({
            "tris": self.tris,
            "rays": self.rays,
            "build_s": self.build_s,
            "trace_s": self.trace_s,
            "trace_s_min": self.trace_s_min,
            "repeat": self.repeat,
            "cpu_util": self.cpu_util,
            "tries": self.tries,
            "kept_try": self.kept_try,
            "mrays_per_s": self.mrays_per_s(),
            "threads": self.threads,
            "pinned": self.pinned,
            "accel": self.accel.name(),
            "nodes": self.nodes,
            "bytes_per_tri": self.bytes_per_triangle(),
        })
        .to_string()
    }
}

/// How a kernel run is timed, as the Embree side-by-side script times Embree.
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    /// With K > 1: one untimed warm-up pass (warm caches), then K timed passes; the median
    /// pass is reported.
    pub repeat: usize,
    /// Worker i runs on the i-th CPU the process may use (when there are enough of them).
    pub pin: bool,
    /// With K > 1: when the process got less CPU than this fraction of wall time × threads
    /// over the timed passes (another process took a CPU), they are timed again after a
    /// pause, at most `retries` times, and the attempt with the most CPU is reported.
    pub min_util: f64,
    pub retries: usize,
}

impl Default for Timing {
    /// One pass, pinned; the script's 0.9 and 3 retries (used only with `repeat` > 1).
    fn default() -> Self {
        Timing {
            repeat: 1,
            pin: true,
            min_util: 0.9,
            retries: 3,
        }
    }
}

/// CPU seconds used by the whole process so far (None where it cannot be read).
fn process_cpu_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; the call only writes it.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) };
        (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// Builds the chosen structure over `tris` and traces every ray (closest hit or occlusion),
/// timed as `timing` says.
pub fn run(
    tris: Vec<TriVerts>,
    rays: &[BatchRay],
    occlusion: bool,
    threads: usize,
    accel: AccelKind,
    timing: Timing,
) -> Result<TraceReport, String> {
    let Timing {
        repeat,
        pin,
        min_util,
        retries,
    } = timing;
    let cores = if pin {
        core_affinity::get_core_ids().unwrap_or_default()
    } else {
        Vec::new()
    };
    let want_pin = threads >= 1 && cores.len() >= threads;
    // Cleared by any worker whose request is refused (it then stays where it is).
    let all_pinned = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(want_pin));
    let flag = all_pinned.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .start_handler(move |i| {
            if want_pin
                && !cores
                    .get(i)
                    .is_some_and(|&c| core_affinity::set_for_current(c))
            {
                flag.store(false, std::sync::atomic::Ordering::Relaxed);
            }
        })
        .build()
        .map_err(|e| e.to_string())?;
    // Every worker has run its start handler once this returns, so the flag is final.
    pool.broadcast(|_| ());
    let threads = pool.current_num_threads();
    let ntris = tris.len();
    let t0 = Instant::now();
    let geometry = pool.install(|| {
        let prims = PrimSet {
            tris,
            spheres: Vec::new(),
        };
        Geometry::new(prims, accel)
    });
    let build_s = t0.elapsed().as_secs_f64();
    let st = geometry.stats();
    // Everything traversal reads: the BVH's packets hold the triangles; the others read
    // the triangle array too.
    let bytes = match accel {
        AccelKind::Bvh => st.bytes,
        _ => st.bytes + ntris * std::mem::size_of::<TriVerts>(),
    };
    let nodes = st.nodes;
    // Written before the clock starts so first-touch page faults are not timed (every
    // byte is overwritten below).
    let mut hits = vec![0xFFu8; rays.len() * HIT_RECORD_BYTES];
    // Each ray as the query the structures answer, before the clock, as the Embree script
    // converts its rays before timing.
    let queries: Vec<BatchRay> = rays.iter().map(query_of).collect();
    const CHUNK: usize = 1024;
    let mut pass = || {
        let t1 = Instant::now();
        pool.install(|| {
            hits.par_chunks_mut(CHUNK * HIT_RECORD_BYTES)
                .zip(queries.par_chunks(CHUNK))
                .for_each(|(out, batch)| {
                    let mut scratch = QueryScratch::default();
                    let mut put = |i: usize, t: f32, prim: u32| {
                        let o = &mut out[i * HIT_RECORD_BYTES..][..HIT_RECORD_BYTES];
                        o[..4].copy_from_slice(&t.to_le_bytes());
                        o[4..].copy_from_slice(&prim.to_le_bytes());
                    };
                    let query = |i: usize| {
                        prefetch_ray(batch, i + RAY_PREFETCH_AHEAD);
                        let q = &batch[i];
                        Some((&q.ray, q.tmin, q.tmax))
                    };
                    if occlusion {
                        geometry.occluded_each(
                            batch.len(),
                            query,
                            |i, blocked| {
                                put(i, if blocked { 0.0 } else { f32::INFINITY }, u32::MAX)
                            },
                            &mut scratch,
                        )
                    } else {
                        geometry.closest_each(
                            batch.len(),
                            query,
                            |i, hit| match hit {
                                Some(h) => put(i, h.t, h.prim),
                                None => put(i, f32::INFINITY, u32::MAX),
                            },
                            &mut scratch,
                        )
                    }
                })
        });
        t1.elapsed().as_secs_f64()
    };
    let repeat = repeat.max(1);
    let mut times = Vec::new();
    let (mut cpu_util, mut tries, mut kept_try) = (None, 1, 1);
    if repeat == 1 {
        times.push(pass());
    } else {
        pass();
        let mut best_util = f64::NEG_INFINITY;
        for attempt in 1..=retries + 1 {
            tries = attempt;
            let (c0, w0) = (process_cpu_seconds(), Instant::now());
            let attempt_times: Vec<f64> = (0..repeat).map(|_| pass()).collect();
            let wall = w0.elapsed().as_secs_f64();
            let util = process_cpu_seconds()
                .zip(c0)
                .map(|(c1, c0)| (c1 - c0) / (wall * threads as f64).max(1e-12));
            let u = util.unwrap_or(f64::INFINITY);
            if u > best_util {
                (best_util, cpu_util, kept_try, times) = (u, util, attempt, attempt_times);
            }
            if u >= min_util || attempt > retries {
                break;
            }
            std::thread::sleep(std::time::Duration::from_secs(3 * attempt as u64));
        }
    }
    times.sort_by(f64::total_cmp);
    let trace_s = times[times.len() / 2];
    let trace_s_min = times[0];
    Ok(TraceReport {
        pinned: all_pinned.load(std::sync::atomic::Ordering::Relaxed),
        tris: ntris,
        rays: rays.len(),
        build_s,
        trace_s,
        trace_s_min,
        repeat,
        cpu_util,
        tries,
        kept_try,
        threads,
        accel,
        nodes,
        bytes,
        hits,
    })
}

/// How many rays ahead of the one being traced the batch is prefetched.
const RAY_PREFETCH_AHEAD: usize = 8;

/// Hints the cache to load ray `i` of the batch (none past its end). The hardware's
/// stream prefetcher did not keep up: a profile of primary rays had the loads of each
/// ray's fields among the hottest instructions of the loop.
#[inline(always)]
fn prefetch_ray(batch: &[BatchRay], i: usize) {
    if let Some(r) = batch.get(i) {
        turboray::accel::cache::prefetch(r);
    }
}

/// A batch ray as the query the structures answer, with t in the half-open [tmin, tmax):
/// the file's interval is closed, so tmax is lifted one ulp. A ray with a NaN or infinite
/// component or an empty interval becomes an empty query at the origin (a miss).
fn query_of(r: &BatchRay) -> BatchRay {
    let valid = r.ray.d.is_finite()
        && r.ray.o.is_finite()
        && !(r.tmin > r.tmax)
        && !r.tmin.is_nan()
        && !r.tmax.is_nan();
    if valid {
        BatchRay {
            tmax: turboray::geometry::robust::next_float_up(r.tmax),
            ..*r
        }
    } else {
        BatchRay {
            ray: Ray::new(Vec3::ZERO, Vec3::ZERO, 0.0),
            tmin: 0.0,
            tmax: 0.0,
        }
    }
}

/// Loads an OBJ mesh for the kernel.
pub fn load_mesh(path: &Path) -> Result<Mesh, String> {
    Mesh::load_obj(path).map_err(|e| format!("{}: {e}", path.display()))
}
