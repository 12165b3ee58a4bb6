//! `turboray render SCENE -o OUT`: one image, with a progress bar and a summary line; or a
//! shard's partial of it (`--shard`), or a range of frames (`--frames`).

use super::shard;
use crate::Failure;
use std::path::{Path, PathBuf};
use std::time::Instant;
use turboray::film::partial::{self, PartialInfo};
use turboray::film::{Share, ShareBy};
use turboray::render::progressive::{render_to_error, ErrorTarget};
use turboray::render::{RenderJob, RenderOptions, Renderer};
use turboray::scene::SceneDesc;

#[derive(clap::Args)]
pub struct RenderArgs {
    pub scene: PathBuf,
    /// Output image (.png or .exr).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Render threads (0 = one per core); overrides the file's `threads`.
    #[arg(long)]
    pub threads: Option<u32>,
    /// The structure rays search; overrides the file's `accel` (every choice gives the
    /// same image).
    #[arg(long, value_enum)]
    pub accel: Option<super::AccelArg>,
    /// Seed of every random choice; overrides the file's `seed`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write render statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar and no summary line.
    #[arg(long)]
    pub quiet: bool,
    /// Render one shard of the image into a partial .exr for `turboray merge`: I/N (shard I,
    /// from 0, of N), `slurm` (from SLURM_ARRAY_TASK_ID, _MIN and _COUNT) or `k8s/N` (from
    /// JOB_COMPLETION_INDEX).
    #[arg(long)]
    pub shard: Option<String>,
    /// How shards split the work: each pixel's camera samples, or the tiles.
    #[arg(long, default_value = "samples", value_parser = ["samples", "tiles"])]
    pub shard_by: String,
    /// Render frames A..B: frame f's shutter is the file's <MotionBlur> interval moved f/fps
    /// seconds later; `{frame}` in the output name becomes the frame number (4 digits).
    #[arg(long)]
    pub frames: Option<String>,
    /// Frames per second for --frames.
    #[arg(long, default_value_t = 24.0)]
    pub fps: f64,
    /// Set an attribute of <Render> (`aa=1`) or of its children (`DepthOfField.samples=8`),
    /// checked as the file is; repeatable.
    #[arg(long = "set", value_name = "ATTR=VALUE")]
    pub set: Vec<String>,
    /// Image size: WxH, or Wx / xH keeping the file's aspect.
    #[arg(long)]
    pub size: Option<String>,
    /// Camera samples per pixel: the 5D count; in nested mode the lens and time counts
    /// scaled together (the 4×4 antialiasing grid kept).
    #[arg(long)]
    pub samples: Option<u32>,
    /// Add passes (each with the file's samples, fresh) until the estimated relative RMSE
    /// is at most this.
    #[arg(long)]
    pub target_error: Option<f64>,
    /// With --target-error: after --min-passes, render further passes only for the pixels
    /// whose estimate (over their 3×3 neighbourhood) is above the target.
    #[arg(long, requires = "target_error")]
    pub adaptive: bool,
    /// Passes before the estimate is trusted and before any pixel stops (at least 2); by
    /// default 2, and with --adaptive enough for 32 camera samples a pixel.
    #[arg(long)]
    pub min_passes: Option<u32>,
    /// Passes at most with --target-error.
    #[arg(long, default_value_t = 256)]
    pub max_passes: u32,
}

fn progress_bar() -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(1);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} tiles  {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

pub fn run(a: RenderArgs) -> Result<(), Failure> {
    // Refuse an unwritable format before any work is done.
    let ext = super::image_extension(&a.output)?;
    let mut desc = super::overrides::load(&a.scene, &a.set, a.size.as_deref(), a.samples)?;
    if let Some(s) = a.seed {
        desc.render.seed = s;
    }
    if let Some(k) = a.accel {
        desc.render.accel = k.kind();
    }
    if let Some(t) = a.threads {
        desc.render.threads = t;
    }
    let by = ShareBy::from_name(&a.shard_by).unwrap_or(ShareBy::Samples);
    let share = match &a.shard {
        Some(spec) => shard::parse_share(spec, by, |k| std::env::var(k).ok())?,
        None => Share::ALL,
    };
    if let Some(e) = a.target_error {
        if !(e.is_finite() && e > 0.0) {
            return Err(Failure::bad_input("--target-error must be a number > 0"));
        }
        if a.shard.is_some() {
            return Err(Failure::bad_input(
                "--target-error and --shard do not go together (a shard does its share of a fixed render)",
            ));
        }
        if a.min_passes.is_some_and(|m| m < 2 || a.max_passes < m) || a.max_passes < 2 {
            return Err(Failure::bad_input(
                "--min-passes must be at least 2 and --max-passes at least --min-passes",
            ));
        }
    }
    if a.shard.is_some() && ext != "exr" {
        return Err(Failure::bad_input(format!(
            "{}: a shard writes a partial .exr (merge the partials into a PNG)",
            a.output.display()
        )));
    }
    let frames = match &a.frames {
        Some(f) => {
            if !(a.fps.is_finite() && a.fps > 0.0) {
                return Err(Failure::bad_input("--fps must be a number > 0"));
            }
            let r = shard::parse_frames(f)?;
            if r.start() != r.end() && !a.output.to_string_lossy().contains("{frame}") {
                return Err(Failure::bad_input(
                    "-o: put {frame} in the output name of several frames",
                ));
            }
            Some(r)
        }
        None => None,
    };
    let identity = match a.shard {
        Some(_) => Some(shard::scene_identity(&a.scene, &desc)?),
        None => None,
    };
    let mut renderer = Renderer::new(desc.render.threads as usize).map_err(Failure::failed)?;
    let shard_index = a.shard.as_ref().map(|_| share.index);
    match frames {
        None => {
            let out = shard::output_path(&a.output, None, shard_index);
            render_one(&a, &desc, &mut renderer, share, identity.as_deref(), &out)
        }
        Some(range) => {
            for f in range {
                let d = shard::frame_of(&desc, f, a.fps)?;
                let out = shard::output_path(&a.output, Some(f), shard_index);
                render_one(&a, &d, &mut renderer, share, identity.as_deref(), &out)?;
            }
            Ok(())
        }
    }
}

/// Renders `desc` (or its share) to `output`.
fn render_one(
    a: &RenderArgs,
    desc: &SceneDesc,
    renderer: &mut Renderer,
    share: Share,
    identity: Option<&str>,
    output: &Path,
) -> Result<(), Failure> {
    let scene_start = Instant::now();
    renderer.set_scene(desc, &RenderOptions::default());
    let build_s = scene_start.elapsed().as_secs_f64();
    let bar = (!a.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr())).then(progress_bar);
    let progress = |done: usize, all: usize| {
        if let Some(b) = &bar {
            b.set_length(all as u64);
            b.set_position(done as u64);
        }
    };
    let job = RenderJob {
        progress: Some(&progress),
        share,
        ..RenderJob::default()
    };
    let start = Instant::now();
    let mut progressive = None;
    let out = match a.target_error {
        None => renderer.render(&job).map_err(Failure::failed)?,
        Some(target) => {
            let t = ErrorTarget {
                target,
                min_passes: a.min_passes,
                max_passes: a.max_passes,
                adaptive: a.adaptive,
            };
            let p = render_to_error(renderer, &t).map_err(Failure::failed)?;
            let out = turboray::render::RenderOutput {
                film: p.film,
                counters: p.counters,
                dynamic_pixels: 0,
                render_s: p.render_s,
                threads: renderer.threads(),
                cancelled: false,
                phases: Default::default(),
            };
            progressive = Some((p.passes, p.error_by_pass));
            out
        }
    };
    let scene = renderer
        .scene()
        .ok_or_else(|| Failure::failed("no scene"))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match identity {
        Some(scene) => {
            let info = PartialInfo {
                scene: scene.to_string(),
                settings: shard::settings_identity(desc),
                seed: desc.render.seed,
                share,
                version: env!("CARGO_PKG_VERSION").to_string(),
            };
            partial::save(output, &out.film, &info).map_err(Failure::failed)?;
        }
        None => turboray::film::output::save(&out.film, output).map_err(Failure::failed)?,
    }
    if let Some(path) = &a.stats {
        let mut json = crate::stats::stats_json(scene, &out);
        if let Some((passes, errors)) = &progressive {
            let counts: Vec<u32> = out.film.pixels.iter().map(|p| p.count).collect();
            json["passes"] = serde_json::json!(passes);
            json["error_estimate"] = serde_json::json!(errors.last());
            json["error_by_pass"] = serde_json::json!(errors);
            json["samples_per_pixel"] = serde_json::json!({
                "min": counts.iter().min(),
                "mean": out.film.mean_spp(),
                "max": counts.iter().max(),
            });
        }
        let text =
            serde_json::to_string_pretty(&json).map_err(|e| Failure::failed(e.to_string()))?;
        turboray::film::output::write_atomic(path, text.as_bytes())
            .map_err(|e| Failure::failed(format!("cannot write {}: {e}", path.display())))?;
    }
    if !a.quiet {
        let rays = out.counters.total();
        let reached = out.counters.reached_geometry();
        let secs = out.render_s.max(1e-9);
        eprintln!(
            "{}: {}x{} in {:.3} s (build {:.3} s, render {:.3} s), {} rays ({} reached geometry), {:.2} Mrays/s, {} thread(s)",
            output.display(),
            scene.camera.width,
            scene.camera.height,
            start.elapsed().as_secs_f64() + build_s,
            build_s,
            out.render_s,
            rays,
            reached,
            reached as f64 / secs / 1e6,
            out.threads
        );
    }
    Ok(())
}
