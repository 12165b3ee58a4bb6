//! The subcommands of `turboray`, one module each: its arguments (clap) and what it does.

pub mod bench;
pub mod billiard;
pub mod merge;
pub mod overrides;
pub mod render;
pub mod shard;
pub mod studio;
pub mod trace;

use clap::{Parser, Subcommand};
use turboray::accel::AccelKind;

#[derive(Parser)]
#[command(
    name = "turboray",
    version,
    about = "A distributed ray tracer for RAY scene files"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Render a RAY file to PNG (8-bit) or EXR (linear float).
    Render(render::RenderArgs),
    /// Merge shards' partial .exr files into one image (bit-identical to the whole render
    /// when every shard is there).
    Merge(merge::MergeArgs),
    /// Trace a batch of rays against an OBJ mesh with the bare kernel.
    Trace(trace::TraceArgs),
    /// The terminal render studio: live preview of a RAY file, effect hotkeys, a render queue.
    Studio(studio::StudioArgs),
    /// The thesis's interactive mode: play billiards in the terminal and render any moment
    /// of the game with motion blur; or simulate a shot file headless.
    Billiard(billiard::BilliardArgs),
    /// Print the reference of the RAY format: every element, its attributes with their
    /// values and defaults, and its children (markdown, generated from the schema).
    Schema,
    /// Benchmarks: scene renders, structure builds, noise against time, studio latency.
    Bench {
        #[command(subcommand)]
        what: bench::BenchWhat,
    },
}

/// The subcommands' names (`turboray SCENE OUT` is `render` when SCENE is none of them).
pub const NAMES: [&str; 8] = [
    "render", "merge", "trace", "bench", "studio", "schema", "billiard", "help",
];

impl Command {
    pub fn run(self) -> Result<(), crate::Failure> {
        match self {
            Command::Render(a) => render::run(a),
            Command::Merge(a) => merge::run(a),
            Command::Trace(a) => trace::run(a),
            Command::Studio(a) => studio::run(a),
            Command::Billiard(a) => billiard::run(a),
            Command::Schema => {
                print!("{}", turboray::format::schema::reference());
                Ok(())
            }
            Command::Bench { what } => bench::run(what),
        }
    }
}

/// A structure named on the command line (`--accel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AccelArg {
    /// The wide BVH with AVX2 node and leaf tests (portable lanes without AVX2).
    #[value(alias = "bvh8")]
    Bvh,
    /// The thesis's SAH kd-tree (thesis 3.2).
    Kdtree,
    /// Every primitive tested.
    None,
}

impl AccelArg {
    pub fn kind(self) -> AccelKind {
        match self {
            AccelArg::Bvh => AccelKind::Bvh,
            AccelArg::Kdtree => AccelKind::KdTree,
            AccelArg::None => AccelKind::None,
        }
    }
}

/// The lower-case extension of an image to write, refused unless `.png` or `.exr` (before
/// any work is done).
pub fn image_extension(path: &std::path::Path) -> Result<String, crate::Failure> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("png") | Some("exr") => Ok(ext.unwrap_or_default()),
        _ => Err(crate::Failure::bad_input(format!(
            "{}: unsupported output format (use .png or .exr)",
            path.display()
        ))),
    }
}
