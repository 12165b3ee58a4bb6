//! `turboray studio SCENE`: the terminal render studio.

use crate::studio::preview::ColorMode;
use crate::studio::{StudioError, StudioOptions};
use crate::Failure;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct StudioArgs {
    pub scene: PathBuf,
    /// Where queued renders are written (default: next to the scene).
    #[arg(long)]
    pub out_dir: Option<PathBuf>,
    /// Colour output: auto (from COLORTERM), truecolor or 256.
    #[arg(long, default_value = "auto")]
    pub color: String,
    /// Preview render threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Rely on file-system notifications alone (by default sizes and modification
    /// times are also polled every second, for file systems that do not notify).
    #[arg(long)]
    pub no_poll: bool,
    /// Queued renders add passes until their estimated relative RMSE is at most this
    /// (default: the file's one pass); the stats pane shows the time expected for it.
    #[arg(long)]
    pub target_error: Option<f64>,
    /// How the preview is drawn: auto (ask the terminal), kitty, sixel, iterm2 or
    /// halfblocks. A graphics protocol shows the preview at the pane's pixels.
    #[arg(long, default_value = "auto")]
    pub graphics: String,
    /// Redraws a second at most (default 60, or 15 over SSH and inside tmux).
    #[arg(long)]
    pub max_fps: Option<u32>,
    /// Leave the mouse to the terminal (its own text selection without Shift); by default
    /// dragging pans a zoomed preview and the wheel zooms.
    #[arg(long)]
    pub no_mouse: bool,
}

pub fn run(a: StudioArgs) -> Result<(), Failure> {
    let color = match a.color.as_str() {
        "auto" => None,
        "truecolor" | "24bit" => Some(ColorMode::TrueColor),
        "256" => Some(ColorMode::Ansi256),
        other => {
            return Err(Failure::bad_input(format!(
                "--color {other}: use auto, truecolor or 256"
            )))
        }
    };
    if let Some(e) = a.target_error {
        if !(e.is_finite() && e > 0.0) {
            return Err(Failure::bad_input("--target-error must be a number > 0"));
        }
    }
    let graphics = a
        .graphics
        .parse()
        .map_err(|e| Failure::bad_input(format!("--graphics {e}")))?;
    if a.max_fps == Some(0) {
        return Err(Failure::bad_input("--max-fps must be at least 1"));
    }
    crate::studio::run(StudioOptions {
        scene: a.scene,
        out_dir: a.out_dir,
        color,
        threads: a.threads,
        poll: !a.no_poll,
        target_error: a.target_error,
        graphics,
        max_fps: a.max_fps,
        mouse: !a.no_mouse,
    })
    .map_err(|e| match e {
        StudioError::BadInput(m) => Failure::bad_input(m),
        StudioError::Failed(m) => Failure::failed(m),
    })
}
