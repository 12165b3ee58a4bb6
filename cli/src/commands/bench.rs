//! `turboray bench ...`: speed is measured here, never in tests.

use crate::Failure;
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum BenchWhat {
    /// Render every .ray file of a folder; prints a markdown table of times and rays.
    Scenes {
        #[arg(default_value = "scenes")]
        dir: PathBuf,
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Only scenes whose name contains this.
        #[arg(long)]
        only: Option<String>,
    },
    /// kd-tree and wide-BVH build time and bytes per triangle on icospheres (20k to 1.3M
    /// triangles) and on every .obj of MODELS.
    Build {
        models: Option<PathBuf>,
        /// Build threads (0 = one per core).
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
    /// Noise against time: candidate RAY files beside a reference configuration of the
    /// same scene (noise from two seeds on every STRIDE-th pixel; candidates timed whole).
    Noise {
        reference: PathBuf,
        candidates: Vec<PathBuf>,
        #[arg(long, default_value_t = 8)]
        stride: u32,
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Billiards: a 16-ball break simulated to rest, a table-view frame (time and bytes
    /// sent), the render dialog's first preview frame of a moment.
    Billiard {
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
    /// Studio latency: save to first preview frame, and error against time while refining.
    Studio {
        #[arg(default_value = "scenes")]
        dir: PathBuf,
        #[arg(long, default_value_t = 160)]
        width: u32,
        #[arg(long, default_value_t = 96)]
        height: u32,
        #[arg(long, default_value_t = 0)]
        threads: usize,
    },
}

pub fn run(what: BenchWhat) -> Result<(), Failure> {
    let table = match what {
        BenchWhat::Scenes { dir, threads, only } => {
            crate::bench::scenes(&dir, threads, only.as_deref())
        }
        BenchWhat::Build { models, threads } => crate::bench::build(models.as_deref(), threads),
        BenchWhat::Noise {
            reference,
            candidates,
            stride,
            threads,
        } => crate::bench::noise(&reference, &candidates, stride, threads),
        BenchWhat::Studio {
            dir,
            width,
            height,
            threads,
        } => crate::bench::studio(&dir, width, height, threads),
        BenchWhat::Billiard { threads } => crate::bench::billiard::run(threads),
    }?;
    print!("{table}");
    Ok(())
}
