//! Rays, boxes, primitives and their robust intersection tests.

pub mod aabb;
pub mod ray;
pub mod robust;
pub mod sphere;
pub mod triangle;

pub use aabb::Aabb;
pub use ray::{Ray, RayPrecomp};
pub use sphere::SphereGeom;
pub use triangle::{TriHit, TriVerts};
