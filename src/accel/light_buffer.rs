//! The light buffer of Haines and Greenberg (1986) for a light that is one point: a cube of
//! direction cells around the light, each listing the primitives whose boxes can be seen
//! from the light through it. Whatever blocks a shadow ray from a point to the light lies
//! on the segment between them, in the direction of the point as seen from the light, so
//! it is listed in that direction's cell: testing the cell's few primitives gives the
//! structure's answer without walking it.

use super::prims::PrimSet;
use super::PrimBounds;
use crate::geometry::{Ray, RayPrecomp};
use glam::{DVec3, Vec3};

/// A cell listing more primitives than this that need a test (see [`Entry`]) sends its
/// rays through the structure instead: each costs a ray one test, a walk about this many.
pub const MAX_CELL_TESTS: usize = 6;

/// Nor may a cell list more than this in all.
pub const MAX_CELL_ENTRIES: usize = 24;

/// Scenes of more primitives build no light buffer: a pass over every primitive per light,
/// which on the 69 k-triangle bunny saved no time (the same instructions).
pub const MAX_PRIMS_FOR_LIGHT_BUFFER: usize = 16384;

/// A cell's list is `lists[start..start + len]`; `len == FULL` marks a cell whose rays take
/// the structure.
const FULL: u32 = u32::MAX;

/// Cells along each edge of a cube face: about four per square root of the primitives
/// (on a scene of 242 primitives, 64 took 1.8 % fewer instructions than 32; on one of 6,
/// 16 as few as 32 and 64 took 1.4 % more, its build).
fn resolution(prims: usize) -> usize {
    ((prims as f64).sqrt() * 4.0).clamp(16.0, 64.0) as usize
}

#[derive(Clone, Debug)]
pub struct LightBuffer {
    light: Vec3,
    /// The farthest a ray's origin may lie from the light (in the max norm) for the cells'
    /// slack to cover its rounding: a point of a moving object can lie beyond the static
    /// scene the slack was made for.
    reach: f32,
    /// Cells along each edge of a face.
    res: usize,
    /// (start, len) per cell: face-major (+x, −x, +y, −y, +z, −z), then v, then u.
    cells: Vec<[u32; 2]>,
    lists: Vec<Entry>,
}

/// A listed primitive. A triangle in a plane across an axis (`axis < 3`: every vertex at
/// `at` along it) with the light well off that plane, on the side `above` says, can only
/// block a ray that starts across its plane from the light: a ray starting on the plane
/// or on the light's side moves away from it (it meets the plane at t ≤ 0 if at all, and
/// the triangle test reports no hit there), so such rays skip it on one exact comparison.
/// Floors and walls are such triangles, and every point on a floor lists its neighbours.
#[derive(Clone, Copy, Debug)]
struct Entry {
    prim: u32,
    axis: u32,
    at: f32,
    above: bool,
}

/// What a light buffer says of a shadow ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BufferAnswer {
    /// Its cell lists too many: the structure must answer.
    Unknown,
    /// Clear, no primitive needing a test.
    Clear,
    /// The listed primitives were tested: blocked or not.
    Tested(bool),
}

/// Rounding slack of a hit point and of a shadow ray's direction, relative to the scene's
/// magnitude: far more than the few units in the last place either carries (2^-24 each).
const REL_SLACK: f64 = 1.0 / (1u64 << 16) as f64;

impl LightBuffer {
    /// The buffer of a light at `light` over `prims`; None when the light or the scene is
    /// not finite.
    pub fn build(prims: &PrimSet, light: Vec3) -> Option<LightBuffer> {
        if !light.is_finite() {
            return None;
        }
        let l = light.as_dvec3();
        let boxes: Vec<Option<(DVec3, DVec3)>> = (0..prims.len())
            .map(|i| {
                let b = prims.prim_bounds(i);
                // Empty: a degenerate triangle, which no structure can hit.
                (!b.is_empty()).then(|| (b.min.as_dvec3(), b.max.as_dvec3()))
            })
            .collect();
        // The magnitude of every coordinate a query or a hit point can carry.
        let magnitude = boxes
            .iter()
            .flatten()
            .map(|(lo, hi)| lo.abs().max(hi.abs()).max_element())
            .fold(l.abs().max_element(), f64::max);
        if !magnitude.is_finite() {
            return None;
        }
        // Hit points stray from their primitive's box by rounding: grow each box by this.
        let grow = magnitude * REL_SLACK;
        // Within this of the light (in the max norm), a box is listed in every cell.
        let near = magnitude * 1e-3 + f64::MIN_POSITIVE;
        let res = resolution(prims.len());
        let ncells = 6 * res * res;
        let entries: Vec<Entry> = (0..prims.len())
            .map(|i| plane_entry(prims, i, light, near as f32))
            .collect();
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (i, b) in boxes.iter().enumerate() {
            let Some((lo, hi)) = b else { continue };
            let (lo, hi) = (*lo - l - grow, *hi - l + grow);
            let around_light =
                (lo - near).cmple(DVec3::ZERO).all() && (hi + near).cmpge(DVec3::ZERO).all();
            if around_light {
                pairs.extend((0..ncells as u32).map(|c| (c, i as u32)));
                continue;
            }
            for face in 0..6 {
                if let Some([u0, u1, v0, v1]) =
                    face_window(lo, hi, face, near * 0.5, magnitude, res)
                {
                    for v in v0..=v1 {
                        for u in u0..=u1 {
                            pairs.push((((face * res + v) * res + u) as u32, i as u32));
                        }
                    }
                }
            }
        }
        // Counting sort by cell; each cell's primitives stay in index order.
        let mut counts = vec![[0u32; 2]; ncells];
        for &(c, p) in &pairs {
            counts[c as usize][0] += 1;
            counts[c as usize][1] += (entries[p as usize].axis == NO_AXIS) as u32;
        }
        let mut cells = Vec::with_capacity(ncells);
        let mut start = 0u32;
        for &[n, tests] in &counts {
            if n as usize > MAX_CELL_ENTRIES || tests as usize > MAX_CELL_TESTS {
                cells.push([0, FULL]);
            } else {
                cells.push([start, n]);
                start += n;
            }
        }
        let mut lists = vec![Entry::NONE; start as usize];
        let mut fill: Vec<u32> = cells.iter().map(|c| c[0]).collect();
        for &(c, p) in &pairs {
            if cells[c as usize][1] != FULL {
                lists[fill[c as usize] as usize] = entries[p as usize];
                fill[c as usize] += 1;
            }
        }
        Some(LightBuffer {
            light,
            reach: (magnitude * 16.0) as f32,
            res,
            cells,
            lists,
        })
    }

    /// Whether a static primitive other than `skip` blocks `ray` for t in (0, 1): a shadow
    /// ray whose end (origin + direction) is this buffer's light. The structure's answer,
    /// from the primitives listed in the cell of the ray's origin as seen from the light.
    #[inline]
    pub fn occluded(&self, prims: &PrimSet, ray: &Ray, skip: u32) -> BufferAnswer {
        let o = ray.o;
        let d = o - self.light;
        if !d.is_finite() {
            return BufferAnswer::Unknown;
        }
        let m = d.abs();
        // The axis of the largest component picks the face; the other two, in cyclic
        // order, its coordinates.
        let (major, u, v, face) = if m.x >= m.y && m.x >= m.z {
            (m.x, d.y, d.z, (d.x < 0.0) as usize)
        } else if m.y >= m.z {
            (m.y, d.z, d.x, 2 + (d.y < 0.0) as usize)
        } else {
            (m.z, d.x, d.y, 4 + (d.z < 0.0) as usize)
        };
        if !(major > 0.0 && major <= self.reach) {
            return BufferAnswer::Unknown;
        }
        let res = self.res;
        let half = res as f32 * 0.5;
        let scale = half / major;
        // Through i32, whose conversion is cheaper than usize's; |x| ≤ major, so
        // x · scale + half lies in [0, res] bar rounding.
        let cell = |x: f32| ((x * scale + half) as i32).clamp(0, res as i32 - 1) as usize;
        let [start, len] = self.cells[(face * res + cell(v)) * res + cell(u)];
        if len == FULL {
            return BufferAnswer::Unknown;
        }
        let ntris = prims.tris.len();
        let mut rp: Option<RayPrecomp> = None;
        let mut tested = false;
        for e in &self.lists[start as usize..(start + len) as usize] {
            let light_side = e.axis != NO_AXIS && {
                let x = o[e.axis as usize];
                if e.above {
                    x >= e.at
                } else {
                    x <= e.at
                }
            };
            if e.prim == skip || light_side {
                continue;
            }
            tested = true;
            let p = e.prim as usize;
            let blocks = if p < ntris {
                let r = rp.get_or_insert_with(|| RayPrecomp::new(*ray));
                prims.blocks(e.prim, r, 0.0, 1.0)
            } else {
                prims.spheres[p - ntris]
                    .intersect(ray.o, ray.d, 0.0, 1.0)
                    .is_some()
            };
            if blocks {
                return BufferAnswer::Tested(true);
            }
        }
        if tested {
            BufferAnswer::Tested(false)
        } else {
            BufferAnswer::Clear
        }
    }
}

/// The cells `[u0, u1] × [v0, v1]` of face `face` (axis `face / 2`, toward − when odd)
/// through which the box `[lo, hi]` (relative to the light) can be seen, or None. Only
/// the part of the box at least `clip` along the face's axis counts: a direction that
/// takes this face has its largest component there, and a box point in it lies at least
/// twice that far from the light.
fn face_window(
    lo: DVec3,
    hi: DVec3,
    face: usize,
    clip: f64,
    magnitude: f64,
    res: usize,
) -> Option<[usize; 4]> {
    let a = face / 2;
    let (a0, a1) = if face.is_multiple_of(2) {
        (lo[a], hi[a])
    } else {
        (-hi[a], -lo[a])
    };
    if a1 < clip {
        return None;
    }
    let a0 = a0.max(clip);
    // A direction's coordinate x / a over the box's part, and the slack of the query's
    // rounding, larger the closer the box comes to the light.
    let slack = magnitude * REL_SLACK / a0;
    let range = |b: usize| -> Option<[usize; 2]> {
        let x0 = (lo[b] / a0).min(lo[b] / a1) - slack;
        let x1 = (hi[b] / a0).max(hi[b] / a1) + slack;
        if x0 > 1.0 || x1 < -1.0 {
            return None;
        }
        let cell = |x: f64| (((x.clamp(-1.0, 1.0) + 1.0) * 0.5 * res as f64) as usize).min(res - 1);
        Some([cell(x0), cell(x1)])
    };
    let [u0, u1] = range((a + 1) % 3)?;
    let [v0, v1] = range((a + 2) % 3)?;
    Some([u0, u1, v0, v1])
}

const NO_AXIS: u32 = 3;

impl Entry {
    const NONE: Entry = Entry {
        prim: u32::MAX,
        axis: NO_AXIS,
        at: 0.0,
        above: false,
    };
}

/// Primitive `i`'s entry: with its plane when it is a triangle across an axis and the
/// light lies more than `near` off that plane.
fn plane_entry(prims: &PrimSet, i: usize, light: Vec3, near: f32) -> Entry {
    let plain = Entry {
        prim: i as u32,
        ..Entry::NONE
    };
    let Some(t) = prims.tris.get(i) else {
        return plain;
    };
    let [a, b, c] = t.0;
    (0..3)
        .find(|&k| a[k] == b[k] && b[k] == c[k] && (light[k] - a[k]).abs() > near)
        .map_or(plain, |k| Entry {
            axis: k as u32,
            at: a[k],
            above: light[k] > a[k],
            ..plain
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TriVerts;

    #[test]
    fn rays_from_beyond_the_scene_or_from_the_light_are_left_to_the_structure() {
        let prims = PrimSet {
            tris: vec![TriVerts([Vec3::ZERO, Vec3::X, Vec3::Z])],
            spheres: Vec::new(),
        };
        let light = Vec3::new(0.2, 4.0, 0.2);
        let buf = LightBuffer::build(&prims, light).unwrap();
        let ask = |o: Vec3| buf.occluded(&prims, &Ray::new(o, light - o, 0.0), u32::MAX);
        assert_eq!(ask(Vec3::new(0.2, -1.0, 0.2)), BufferAnswer::Tested(true));
        assert_eq!(ask(Vec3::new(0.2, 1.0, 0.2)), BufferAnswer::Clear);
        assert_eq!(ask(Vec3::new(0.2, -1e3, 0.2)), BufferAnswer::Unknown);
        assert_eq!(ask(light), BufferAnswer::Unknown);
        assert_eq!(ask(Vec3::NAN), BufferAnswer::Unknown);
    }
}
