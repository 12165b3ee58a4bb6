//! turboray: a distributed (stochastic) ray tracer for RAY scene files.
//!
//! Data flows one way: RAY text → [`scene::SceneDesc`] (plain data) → render-time
//! structures (acceleration, lights) → integrator → film → PNG/EXR. The library knows
//! nothing of terminals or command lines: those are the `turboray-cli` crate's.

// `!(x > y)` is how this code says "not greater, or NaN": the negation is deliberate.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod billiard;
pub mod film;
pub mod format;
pub mod geometry;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod timing;

/// A hash of this library's sources (see `build.rs`): what pixels a version makes, for
/// results cached on disk.
pub const SOURCE_HASH: &str = env!("TURBORAY_SOURCE_HASH");
