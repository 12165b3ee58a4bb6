//! Rendering: the render-time scene, the camera samples of a pixel, the integrator that
//! traces them, and the renderer that runs passes on its thread pool.

pub mod camera;
pub mod camera_samples;
pub mod counters;
pub mod integrator;
pub mod light_samples;
pub mod lights;
pub mod mask;
pub mod phase;
pub mod prediction;
pub mod progressive;
pub mod renderer;
pub mod surface;
pub mod unblocked;
pub mod world;

pub use counters::Counters;
pub use renderer::{Builds, Crop, RenderJob, RenderOutput, Renderer, TILE};
pub use world::{RenderOptions, RenderScene};
