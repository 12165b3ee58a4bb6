//! `turboray render SCENE -o OUT`: one image, with a progress bar and a summary line.

use crate::Failure;
use std::path::PathBuf;
use std::time::Instant;
use turboray::render::{RenderJob, RenderOptions, Renderer};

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
    let ext = a
        .output
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("png") | Some("exr")) {
        return Err(Failure::bad_input(format!(
            "{}: unsupported output format (use .png or .exr)",
            a.output.display()
        )));
    }
    let mut desc = turboray::format::load(&a.scene)?;
    if let Some(s) = a.seed {
        desc.render.seed = s;
    }
    if let Some(k) = a.accel {
        desc.render.accel = k.kind();
    }
    if let Some(t) = a.threads {
        desc.render.threads = t;
    }
    let mut renderer = Renderer::new(desc.render.threads as usize).map_err(Failure::failed)?;
    let scene_start = Instant::now();
    renderer.set_scene(&desc, &RenderOptions::default());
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
        ..RenderJob::default()
    };
    let start = Instant::now();
    let out = renderer.render(&job).map_err(Failure::failed)?;
    let scene = renderer
        .scene()
        .ok_or_else(|| Failure::failed("no scene"))?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    turboray::film::output::save(&out.film, &a.output).map_err(Failure::failed)?;
    if let Some(path) = &a.stats {
        let json = crate::stats::stats_json(scene, &out);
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
            a.output.display(),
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
