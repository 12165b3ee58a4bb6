//! Rigidly moving objects: their geometry in their own frame, their path, and the box
//! they sweep over the shutter (which rays test before moving into the object's frame).

use super::surfaces::Surfaces;
use crate::accel::PrimBounds;
use crate::geometry::robust::{gamma, next_float_down, next_float_up};
use crate::geometry::{Aabb, Ray};
use crate::scene::transform::{MotionPath, Rigid};
use crate::scene::MotionKey;
use glam::Vec3;

/// A rigidly moving object: geometry in its static-transformed frame, moved by its keys.
#[derive(Debug)]
pub struct DynamicObject {
    pub surfaces: Surfaces,
    pub path: MotionPath,
    /// Conservative world-space bounds over the shutter interval.
    pub swept: Aabb,
}

/// The moving objects' swept boxes, as primitives of a kd-tree over them.
pub(super) struct SweptBoxes<'a>(pub(super) &'a [DynamicObject]);

impl PrimBounds for SweptBoxes<'_> {
    fn prim_count(&self) -> usize {
        self.0.len()
    }
    fn prim_bounds(&self, i: usize) -> Aabb {
        self.0[i].swept
    }
    fn clipped_bounds(&self, i: usize, b: &Aabb) -> Aabb {
        self.0[i].swept.intersection(b)
    }
}

/// From this many moving objects on, rays find them through a kd-tree over their swept
/// boxes instead of testing every box.
pub const MIN_DYNAMIC_FOR_TREE: usize = 4;

impl DynamicObject {
    /// The ray in the object's frame at the ray's time, and the transform back.
    #[inline]
    pub fn local_ray(&self, ray: &Ray) -> (Ray, Rigid) {
        let m = self.path.at(ray.time);
        let inv = m.rotation.inverse();
        (
            Ray::new(inv * (ray.o - m.translation), inv * ray.d, ray.time),
            m,
        )
    }
}

/// Conservative world bounds of `local` moved by `path` over `[t0, t1]`: every key
/// segment is split into steps; within a step the rotated box corners stay within
/// |c|·(1 − cos(δ/2)) of their chord and the translation is linear, so the Minkowski sum
/// of the two boxes, grown by that sag, contains the object.
pub fn swept_bounds(local: &Aabb, path: &MotionPath, t0: f32, t1: f32) -> Aabb {
    const STEPS: usize = 32;
    let corners: Vec<Vec3> = (0..8)
        .map(|k| {
            Vec3::new(
                if k & 1 == 0 { local.min.x } else { local.max.x },
                if k & 2 == 0 { local.min.y } else { local.max.y },
                if k & 4 == 0 { local.min.z } else { local.max.z },
            )
        })
        .collect();
    let radius = corners.iter().map(|c| c.length()).fold(0.0f32, f32::max);
    // Break points: shutter ends and the keys inside the shutter.
    let mut ts = vec![t0];
    ts.extend(path.times.iter().copied().filter(|&t| t > t0 && t < t1));
    ts.push(t1);
    let mut out = Aabb::EMPTY;
    for w in ts.windows(2) {
        for s in 0..STEPS {
            let ta = w[0] + (w[1] - w[0]) * s as f32 / STEPS as f32;
            let tb = w[0] + (w[1] - w[0]) * (s + 1) as f32 / STEPS as f32;
            let (ma, mb) = (path.at(ta), path.at(tb));
            let angle = ma.rotation.angle_between(mb.rotation);
            let sag = radius * (1.0 - (angle * 0.5).cos()) + radius * gamma(8) + 1e-30;
            let mut rot = Aabb::EMPTY;
            for c in &corners {
                rot.grow(ma.rotation * *c);
                rot.grow(mb.rotation * *c);
            }
            let mut tr = Aabb::from_point(ma.translation);
            tr.grow(mb.translation);
            let b = Aabb::new(
                rot.min + tr.min - Vec3::splat(sag),
                rot.max + tr.max + Vec3::splat(sag),
            );
            out = out.union(&b);
        }
    }
    let e = (out.min.abs().max(out.max.abs())) * gamma(4);
    Aabb::new(
        (out.min - e).to_array().map(next_float_down).into(),
        (out.max + e).to_array().map(next_float_up).into(),
    )
}

pub(super) fn motion_path(keys: &[MotionKey]) -> MotionPath {
    MotionPath {
        times: keys.iter().map(|k| k.time).collect(),
        keys: keys
            .iter()
            .map(|k| Rigid::from_list(&k.transforms))
            .collect(),
    }
}
