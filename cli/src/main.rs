//! The `turboray` command line: render, trace, bench, studio.

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use turboray::render::{self, RenderJob, RenderOptions, RenderScene};
use turboray_cli::Failure;

#[derive(Parser)]
#[command(
    name = "turboray",
    version,
    about = "A distributed ray tracer for RAY scene files"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a RAY file to PNG (8-bit) or EXR (linear float).
    Render {
        scene: PathBuf,
        /// Output image (.png or .exr).
        #[arg(short, long)]
        output: PathBuf,
        /// Render threads (0 = one per core); overrides the file's `threads`.
        #[arg(long)]
        threads: Option<u32>,
        /// Seed of every random choice; overrides the file's `seed`.
        #[arg(long)]
        seed: Option<u64>,
        /// Write render statistics as JSON.
        #[arg(long)]
        stats: Option<PathBuf>,
        /// No progress bar and no summary line.
        #[arg(long)]
        quiet: bool,
    },
    /// Trace a batch of rays against an OBJ mesh with the bare kernel.
    Trace {
        mesh: PathBuf,
        rays: PathBuf,
        output: PathBuf,
        /// Any-hit queries instead of closest hit.
        #[arg(long)]
        occlusion: bool,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// The structure searched: the wide BVH (fastest) or the renderer's kd-tree.
        #[arg(long, value_enum, default_value = "bvh8")]
        accel: turboray_cli::trace::KernelAccel,
        /// Timed passes: with K > 1, one untimed warm-up pass, then K timed, the median
        /// reported (how the Embree side-by-side script times Embree).
        #[arg(long, default_value_t = 1)]
        repeat: usize,
        /// Let the OS place the worker threads. By default worker i is pinned to the i-th
        /// CPU the process may use, as the Embree side-by-side script pins Embree
        /// (unpinned, a thread moved between CPUs varied one-thread runs by ±10 %).
        #[arg(long)]
        no_pin: bool,
        /// With --repeat K > 1: time the K passes again (after a pause, at most --retries
        /// times) when the process got less CPU than this fraction of wall time × threads,
        /// and report the attempt with the most CPU, as the Embree script does.
        #[arg(long, default_value_t = turboray_cli::trace::Timing::default().min_util)]
        min_util: f64,
        #[arg(long, default_value_t = turboray_cli::trace::Timing::default().retries)]
        retries: usize,
    },
    /// The terminal render studio: live preview of a RAY file, effect hotkeys, a render queue.
    Studio {
        scene: PathBuf,
        /// Where queued renders are written (default: next to the scene).
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Colour output: auto (from COLORTERM), truecolor or 256.
        #[arg(long, default_value = "auto")]
        color: String,
        /// Preview render threads (0 = one per core).
        #[arg(long, default_value_t = 0)]
        threads: usize,
        /// Rely on file-system notifications alone (by default sizes and modification
        /// times are also polled every second, for file systems that do not notify).
        #[arg(long)]
        no_poll: bool,
    },
    /// Print the reference of the RAY format: every element, its attributes with their
    /// values and defaults, and its children (markdown, generated from the schema).
    Schema,
    /// Benchmarks: `scenes` renders a folder of RAY files, `build` measures kd-tree builds.
    Bench {
        #[command(subcommand)]
        what: BenchWhat,
    },
}

#[derive(Subcommand)]
enum BenchWhat {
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
    /// kd-tree and wide-BVH build time and bytes per triangle on icospheres (20k to 1.3M triangles)
    /// and on every .obj of MODELS.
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

fn bad_input(message: impl Into<String>) -> Failure {
    Failure::bad_input(message)
}

fn other(message: impl Into<String>) -> Failure {
    Failure::failed(message)
}

/// `turboray SCENE.ray OUT.png` is the thesis's own form of `render`.
fn rewrite_thesis_form(args: Vec<String>) -> Vec<String> {
    let known = ["render", "trace", "bench", "studio", "schema", "help"];
    if args.len() == 3 && !args[1].starts_with('-') && !known.contains(&args[1].as_str()) {
        return vec![
            args[0].clone(),
            "render".into(),
            args[1].clone(),
            "-o".into(),
            args[2].clone(),
        ];
    }
    args
}

fn run_render(
    scene_path: &Path,
    output: &Path,
    threads: Option<u32>,
    seed: Option<u64>,
    stats: Option<&Path>,
    quiet: bool,
) -> Result<(), Failure> {
    // Refuse an unwritable format before any work is done.
    let ext = output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("png") | Some("exr")) {
        return Err(bad_input(format!(
            "{}: unsupported output format (use .png or .exr)",
            output.display()
        )));
    }
    let mut desc = turboray::format::load(scene_path).map_err(|e| bad_input(e.to_string()))?;
    if let Some(s) = seed {
        desc.render.seed = s;
    }
    if let Some(t) = threads {
        desc.render.threads = t;
    }
    let scene = RenderScene::build(&desc, &RenderOptions::default());
    let bar = (!quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(|| {
        let b = indicatif::ProgressBar::new(1);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} tiles  {elapsed} (eta {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let progress = |done: usize, all: usize| {
        if let Some(b) = &bar {
            b.set_length(all as u64);
            b.set_position(done as u64);
        }
    };
    let job = RenderJob {
        threads: desc.render.threads as usize,
        progress: Some(&progress),
        ..RenderJob::default()
    };
    let start = Instant::now();
    let out = render::render(&scene, &job).map_err(other)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    turboray::film::output::save(&out.film, output).map_err(other)?;
    if let Some(path) = stats {
        let json = turboray_cli::stats::stats_json(&scene, &out);
        let text = serde_json::to_string_pretty(&json).map_err(|e| other(e.to_string()))?;
        turboray::film::output::write_atomic(path, text.as_bytes())
            .map_err(|e| other(format!("cannot write {}: {e}", path.display())))?;
    }
    if !quiet {
        let rays = out.counters.total();
        let secs = out.render_s.max(1e-9);
        eprintln!(
            "{}: {}x{} in {:.3} s (build {:.3} s, render {:.3} s), {} rays, {:.2} Mrays/s, {} thread(s)",
            output.display(),
            scene.camera.width,
            scene.camera.height,
            start.elapsed().as_secs_f64() + scene.build_s,
            scene.build_s,
            out.render_s,
            rays,
            rays as f64 / secs / 1e6,
            out.threads
        );
    }
    Ok(())
}

/// `trace`'s options past its three paths.
struct TraceOptions {
    occlusion: bool,
    threads: usize,
    accel: turboray_cli::trace::KernelAccel,
    timing: turboray_cli::trace::Timing,
}

fn run_trace(mesh: &Path, rays: &Path, output: &Path, o: TraceOptions) -> Result<(), Failure> {
    let m = turboray_cli::trace::load_mesh(mesh).map_err(bad_input)?;
    let bytes = std::fs::read(rays)
        .map_err(|e| bad_input(format!("{}: cannot read: {e}", rays.display())))?;
    let batch = turboray_cli::trace::decode_rays(&bytes)
        .map_err(|e| bad_input(format!("{}: {e}", rays.display())))?;
    let report = turboray_cli::trace::run(
        m.triangles(),
        &batch,
        o.occlusion,
        o.threads,
        o.accel,
        o.timing,
    )
    .map_err(other)?;
    turboray::film::output::write_atomic(output, &report.hits)
        .map_err(|e| other(format!("cannot write {}: {e}", output.display())))?;
    println!("{}", report.json());
    Ok(())
}

fn main() -> ExitCode {
    let args = rewrite_thesis_form(std::env::args().collect());
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = std::panic::catch_unwind(|| match &cli.command {
        Command::Render {
            scene,
            output,
            threads,
            seed,
            stats,
            quiet,
        } => run_render(scene, output, *threads, *seed, stats.as_deref(), *quiet),
        Command::Trace {
            mesh,
            rays,
            output,
            occlusion,
            threads,
            accel,
            repeat,
            no_pin,
            min_util,
            retries,
        } => run_trace(
            mesh,
            rays,
            output,
            TraceOptions {
                occlusion: *occlusion,
                threads: *threads,
                accel: *accel,
                timing: turboray_cli::trace::Timing {
                    repeat: *repeat,
                    pin: !*no_pin,
                    min_util: *min_util,
                    retries: *retries,
                },
            },
        ),
        Command::Studio {
            scene,
            out_dir,
            color,
            threads,
            no_poll,
        } => {
            let color = match color.as_str() {
                "auto" => None,
                "truecolor" | "24bit" => Some(turboray_cli::studio::preview::ColorMode::TrueColor),
                "256" => Some(turboray_cli::studio::preview::ColorMode::Ansi256),
                other => {
                    return Err(bad_input(format!(
                        "--color {other}: use auto, truecolor or 256"
                    )))
                }
            };
            turboray_cli::studio::run(turboray_cli::studio::StudioOptions {
                scene: scene.clone(),
                out_dir: out_dir.clone(),
                color,
                threads: *threads,
                poll: !*no_poll,
            })
            .map_err(|e| match e {
                turboray_cli::studio::StudioError::NoScene(m) => bad_input(m),
                turboray_cli::studio::StudioError::Failed(m) => other(m),
            })
        }
        Command::Schema => {
            print!("{}", turboray::format::schema::reference());
            Ok(())
        }
        Command::Bench { what } => {
            let table = match what {
                BenchWhat::Scenes { dir, threads, only } => {
                    turboray_cli::bench::scenes(dir, *threads, only.as_deref())
                }
                BenchWhat::Build { models, threads } => {
                    turboray_cli::bench::build(models.as_deref(), *threads)
                }
                BenchWhat::Noise {
                    reference,
                    candidates,
                    stride,
                    threads,
                } => turboray_cli::bench::noise(reference, candidates, *stride, *threads),
                BenchWhat::Studio {
                    dir,
                    width,
                    height,
                    threads,
                } => turboray_cli::bench::studio(dir, *width, *height, *threads),
            };
            table.map(|t| print!("{t}"))
        }
    });
    match result {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(f)) => {
            eprintln!("error: {}", f.message);
            ExitCode::from(f.code)
        }
        Err(_) => {
            eprintln!(
                "error: internal error (a bug): please report it with the input that caused it"
            );
            ExitCode::from(1)
        }
    }
}
