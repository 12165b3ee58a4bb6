//! turboray: a distributed (stochastic) ray tracer for RAY scene files.
//!
//! Data flows one way: RAY text → [`scene::SceneDesc`] (plain data) → render-time
//! structures (kd-tree, lights) → integrator → film → PNG/EXR or the studio's preview.

// `!(x > y)` is how this code says "not greater, or NaN": the negation is deliberate.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod accel;
pub mod bench;
pub mod film;
pub mod format;
pub mod geometry;
pub mod kernel;
pub mod render;
pub mod report;
pub mod sampling;
pub mod scene;
pub mod studio;
