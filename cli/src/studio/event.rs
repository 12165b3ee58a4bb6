//! What goes into the studio's state machine ([`Event`]) and what comes out ([`Effect`]):
//! the loop in `studio::run` turns terminal input, file notifications, the clock and the
//! workers' reports into events, and carries out the effects.

use super::preview::PreviewImage;
use super::toggles::Toggles;
use std::path::PathBuf;
use std::sync::Arc;
use turboray::accel::AccelStats;
use turboray::render::{Builds, Counters, Crop};
use turboray::scene::SceneDesc;

/// The keys the studio understands, independent of the terminal library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KeyInput {
    Char(char),
    Enter,
    Esc,
    Up,
    Down,
    Left,
    Right,
}

/// Mouse actions the studio understands, at terminal cells (column, row from the top
/// left), independent of the terminal library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MouseInput {
    /// The left button went down.
    Press {
        col: u16,
        row: u16,
    },
    /// The mouse moved with the left button down.
    Drag {
        col: u16,
        row: u16,
    },
    Release,
    ScrollUp,
    ScrollDown,
}

/// What the latest preview frame measured.
/// What two passes of a file's own settings cost and reach, for the forecast.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Calibration {
    /// Their render seconds.
    pub seconds: f64,
    /// Their estimated relative RMSE.
    pub error: f64,
    /// The passes a job to a target error takes at least.
    pub min_passes: u32,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct PreviewStats {
    pub counters: Counters,
    pub spp: f64,
    /// Standard error of a pixel's mean luminance, RMS over pixels (refinement stops on it).
    pub error: f64,
    /// The estimated relative RMSE of the image (from its even and odd passes; from the
    /// second pass on).
    pub relative_error: Option<f64>,
    /// (render seconds, relative error) after each frame, for the convergence chart.
    pub curve: Vec<(f64, f64)>,
    /// Two passes of the file's own settings at the preview's size, once the preview has
    /// converged: what the forecast scales.
    pub calibration: Option<Calibration>,
    pub render_s: f64,
    pub build_s: f64,
    pub accel: AccelStats,
    /// What the preview's renderer has built so far (toggles of shading rebuild nothing).
    pub builds: Builds,
    pub dynamic_pixels: u64,
    pub pixels: u64,
    pub passes: u32,
}

#[derive(Clone, Debug, PartialEq)]
pub enum JobState {
    Queued,
    Running {
        done: f64,
        eta_s: Option<f64>,
    },
    Done {
        path: PathBuf,
        seconds: f64,
        /// Every ray the render cast.
        rays: u64,
        /// Its estimated relative RMSE: the two-half estimate of a render to a target, else
        /// from its pixels' sample variance (None with one sample a pixel).
        error: Option<f64>,
        /// Why `path` is not where the image was to go (it could not be written there).
        moved: Option<String>,
    },
    Failed(String),
    Cancelled,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    /// The loop has started: look at the files for the first time.
    Started,
    Key(KeyInput),
    Mouse(MouseInput),
    /// The terminal is gone (its input cannot be read): quit once the jobs are done.
    TerminalClosed,
    /// A signal asked the studio to stop: quit now (running renders are cancelled).
    Terminated,
    /// The terminal's size in cells.
    Resize {
        width: u16,
        height: u16,
    },
    /// A file-system notification about one of the watched files.
    FileChanged,
    /// The clock: timers (polling, retries, resize debounce) fire on ticks.
    Tick,
    /// The watched files' contents changed and the scene was read again.
    Loaded(Result<Arc<SceneDesc>, String>),
    /// A preview pass of a request (stale generations are ignored).
    Preview {
        generation: u64,
        image: PreviewImage,
        stats: Box<PreviewStats>,
    },
    /// The file a queued job will write.
    JobNamed {
        id: u64,
        output: PathBuf,
    },
    Job {
        id: u64,
        state: JobState,
    },
    /// A finished job's image, read for viewing.
    ImageLoaded {
        id: u64,
        image: Result<Arc<PreviewImage>, String>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Compare the watched files with what was last read and, if they changed, read the
    /// scene again and report `Event::Loaded`. `contents`: compare contents even when
    /// sizes and modification times are unchanged (after a notification).
    CheckFiles {
        contents: bool,
    },
    /// Watch (and compare) exactly these files from now on.
    Watch(Vec<PathBuf>),
    /// Render the preview of this description (cancels any older generation).
    RenderPreview {
        generation: u64,
        desc: Arc<SceneDesc>,
        toggles: Toggles,
        /// The frame rendered (larger than the pane when zoomed)...
        width: u32,
        height: u32,
        /// ...and the window of it shown, when zoomed.
        crop: Option<Crop>,
    },
    /// Render this snapshot at full quality, to a new file next to the scene (or in
    /// `--out-dir`), reported by `Event::JobNamed` and then `Event::Job`.
    QueueJob {
        id: u64,
        desc: Arc<SceneDesc>,
        toggles: Toggles,
    },
    CancelJob(u64),
    /// Read a finished job's image and report `Event::ImageLoaded`.
    LoadImage {
        id: u64,
        path: PathBuf,
    },
    Quit,
}
