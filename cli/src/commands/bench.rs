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
    /// Speed against error: per scene a reference (cached), then every technique the scene
    /// can use at doubling samples, against it; writes OUT/REPORT.md, OUT/results.csv and
    /// OUT/SCENE-error-vs-time.png.
    Error {
        #[arg(required = true)]
        scenes: Vec<PathBuf>,
        #[arg(long, default_value = "bench-error")]
        out: PathBuf,
        /// Seconds of sweep rendering per scene.
        #[arg(long, default_value_t = 60.0)]
        budget: f64,
        /// Seconds of reference rendering per scene (default: the budget); a cached
        /// reference of fewer seconds is refined.
        #[arg(long)]
        reference_budget: Option<f64>,
        /// Where references are kept (default: $XDG_CACHE_HOME/turboray/references).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// Image size for every scene: WxH, or Wx / xH keeping the file's aspect.
        #[arg(long)]
        size: Option<String>,
        /// Set a <Render> attribute of every scene (as `render --set`); repeatable.
        #[arg(long = "set", value_name = "ATTR=VALUE")]
        set: Vec<String>,
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Put the summary and a paragraph per technique into this README, between its
        /// `<!-- bench error: begin -->` and `<!-- bench error: end -->` lines.
        #[arg(long)]
        readme: Option<PathBuf>,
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
        BenchWhat::Error {
            scenes,
            out,
            budget,
            reference_budget,
            cache,
            size,
            set,
            threads,
            readme,
        } => crate::bench::error::run(
            &scenes,
            &crate::bench::error::Options {
                out,
                cache: cache.unwrap_or_else(crate::bench::error::default_cache),
                budget,
                reference_budget: reference_budget.unwrap_or(budget),
                size,
                set,
                threads,
                readme,
            },
        ),
        BenchWhat::Billiard { threads } => crate::bench::billiard::run(threads),
    }?;
    print!("{table}");
    Ok(())
}
