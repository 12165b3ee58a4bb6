//! Acceleration: the kd-tree and the brute-force reference it must agree with.

pub mod bvh;
pub mod cache;
pub mod kdtree;
pub mod prims;

pub use kdtree::{KdStats, KdTree, PrimBounds};
pub use prims::{Accel, Hit, PrimSet, StaticGeometry};
