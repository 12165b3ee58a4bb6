//! `turboray trace MESH RAYS HITS`: the bare kernel on a batch of rays, timed.

use super::AccelArg;
use crate::trace::{self as kernel, Timing};
use crate::Failure;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct TraceArgs {
    pub mesh: PathBuf,
    pub rays: PathBuf,
    pub output: PathBuf,
    /// Any-hit queries instead of closest hit.
    #[arg(long)]
    pub occlusion: bool,
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// The structure searched: the wide BVH (fastest), the thesis's kd-tree, or none.
    #[arg(long, value_enum, default_value = "bvh")]
    pub accel: AccelArg,
    /// Timed passes: with K > 1, one untimed warm-up pass, then K timed, the median
    /// reported (how the Embree side-by-side script times Embree).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Let the OS place the worker threads. By default worker i is pinned to the i-th
    /// CPU the process may use, as the Embree side-by-side script pins Embree
    /// (unpinned, a thread moved between CPUs varied one-thread runs by ±10 %).
    #[arg(long)]
    pub no_pin: bool,
    /// With --repeat K > 1: time the K passes again (after a pause, at most --retries
    /// times) when the process got less CPU than this fraction of wall time × threads,
    /// and report the attempt with the most CPU, as the Embree script does.
    #[arg(long, default_value_t = Timing::default().min_util)]
    pub min_util: f64,
    #[arg(long, default_value_t = Timing::default().retries)]
    pub retries: usize,
}

pub fn run(a: TraceArgs) -> Result<(), Failure> {
    let m = kernel::load_mesh(&a.mesh).map_err(Failure::bad_input)?;
    let bytes = std::fs::read(&a.rays)
        .map_err(|e| Failure::bad_input(format!("{}: cannot read: {e}", a.rays.display())))?;
    let batch = kernel::decode_rays(&bytes)
        .map_err(|e| Failure::bad_input(format!("{}: {e}", a.rays.display())))?;
    let timing = Timing {
        repeat: a.repeat,
        pin: !a.no_pin,
        min_util: a.min_util,
        retries: a.retries,
    };
    let report = kernel::run(
        m.triangles(),
        &batch,
        a.occlusion,
        a.threads,
        a.accel.kind(),
        timing,
    )
    .map_err(Failure::failed)?;
    turboray::film::output::write_atomic(&a.output, &report.hits)
        .map_err(|e| Failure::failed(format!("cannot write {}: {e}", a.output.display())))?;
    println!("{}", report.json());
    Ok(())
}
