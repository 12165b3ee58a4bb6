//! What goes into the game's state machine ([`Event`]) and what comes out ([`Effect`]).

use crate::studio::event::{JobState, PreviewStats};
use crate::studio::preview::PreviewImage;
use std::path::PathBuf;
use std::sync::Arc;
use turboray::scene::SceneDesc;

/// The keys the game understands, independent of the terminal library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Key {
    Char(char),
    Left,
    Right,
    Up,
    Down,
    Enter,
    Esc,
    Backspace,
    Delete,
}

/// A key press; `fine` when Shift was held (arrows then take small steps).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Press {
    pub key: Key,
    pub fine: bool,
}

impl Press {
    pub fn key(key: Key) -> Press {
        Press { key, fine: false }
    }

    pub fn char(c: char) -> Press {
        Press::key(Key::Char(c))
    }

    pub fn fine(key: Key) -> Press {
        Press { key, fine: true }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Event {
    Key(Press),
    /// The terminal's size in cells.
    Resize {
        width: u16,
        height: u16,
    },
    /// Wall-clock seconds since the last tick (playback advances by it).
    Tick(f64),
    /// The terminal went away (a closed window, a dropped link).
    TerminalClosed,
    /// A signal asked the game to stop: it ends now.
    Terminated,
    /// A preview pass of the render dialog (stale generations are ignored).
    Preview {
        generation: u64,
        image: PreviewImage,
        stats: Box<PreviewStats>,
        /// Wall-clock seconds from the request to this frame (the shell measures).
        since_asked_s: f64,
    },
    /// A preview scene that could not be built.
    PreviewFailed {
        generation: u64,
        message: String,
    },
    /// Where a queued job's image and scene go.
    JobNamed {
        id: u64,
        output: PathBuf,
        scene: PathBuf,
    },
    Job {
        id: u64,
        state: JobState,
    },
    /// A shot file was written (or not).
    Saved(Result<PathBuf, String>),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Effect {
    /// Render a half-block preview of this moment (cancels any older generation).
    RenderPreview {
        generation: u64,
        desc: Arc<SceneDesc>,
        width: u32,
        height: u32,
    },
    /// Write the moment's scene (and its balls' textures) next to a new image and render
    /// it at full quality, reported by `Event::JobNamed` and then `Event::Job`.
    QueueJob {
        id: u64,
        desc: Arc<SceneDesc>,
        scene_text: String,
        /// The marked balls' textures, to be written beside the scene.
        textures: turboray::billiard::markings::TextureFiles,
    },
    CancelJob(u64),
    /// Write this shot file under a new name, reported by `Event::Saved`.
    SaveShot {
        text: String,
    },
    Quit,
}
