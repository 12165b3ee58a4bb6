//! Acceleration: one query interface ([`Geometry`]) over the wide BVH, the thesis's kd-tree
//! and brute force, all of which answer exactly alike.

pub mod bvh;
pub mod cache;
pub mod clear_cells;
pub mod cone;
pub mod geometry;
pub mod kdtree;
pub mod light_buffer;
pub mod prims;

pub use geometry::{AccelKind, AccelStats, Geometry, QueryScratch};
pub use kdtree::{KdStats, KdTree, PrimBounds};
pub use light_buffer::LightBuffer;
pub use prims::{Hit, PrimSet};
