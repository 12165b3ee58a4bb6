//! For a still area light, a grid over the still geometry whose cells remember whether any
//! primitive can block a segment from a shading point in the cell to the light's bounding
//! ball. Where none can, the point's rays to the light are clear without its own cone test
//! (`Geometry::occluders_in_cone`), which in a scene of a few primitives is most of the
//! work at a point that sees the light whole. A cell is decided the first time a point
//! falls in it; its answer depends on the cell alone, never on which thread or pass asked
//! first, so images stay the same on any number of threads and in any crop.
//!
//! A primitive P cannot block the rays from a cell when
//! - no other primitive's points lie in the cell (P's own rays never meet P: a triangle is
//!   skipped, a sphere is left by rays on its outer side, the only ones cast), or
//! - P is a triangle in a plane `x[a] = v`, the light lies wholly beyond that plane, and
//!   every ray that starts in the cell starts on the light's side of it or on it (a ray
//!   that starts on a floor and rises meets it only at t = 0, which no test reports), or
//! - P is a triangle and the cell's origins and the light lie strictly on one side of its
//!   plane, or
//! - P's bounding ball misses the convex hull of the light's ball and the ball around the
//!   origins (the union of the balls between them, centre and radius interpolated).

use super::prims::PrimSet;
use super::PrimBounds;
use crate::geometry::Aabb;
use glam::{DVec3, Vec3};
use std::sync::atomic::{AtomicU64, Ordering};

/// About this many cells in the coarse grid and the fine one (64 KiB of answers).
const COARSE_AND_FINE_CELLS: [f64; 2] = [(1u32 << 12) as f64, (1u32 << 18) as f64];

/// At most this many primitives (the scenes that decide from occluder lists).
const MAX_PRIMS: usize = super::geometry::MAX_PRIMS_FOR_OCCLUDER_LISTS;

/// A cell's answer, two bits of a word (0 while undecided).
const BLOCKABLE: u64 = 1;
const CLEAR: u64 = 2;

/// Relative slack of every comparison: far more than the rounding of hit points, offset
/// origins, light samples and the ray tests (a few ulps).
const SLACK: f64 = 1e-5;

/// What the cells' test needs of one primitive.
#[derive(Clone, Copy, Debug)]
struct Occupant {
    /// Where a ray from one of its points may start: its box grown by the bound on a hit
    /// point's error and offset (see `offset_ray_origin`).
    origins: [DVec3; 2],
    /// A triangle in the plane `x[axis] = v`, its normal along that axis: the rays its
    /// points cast to a light beyond the plane start at v exactly or beyond it.
    flat: Option<(usize, f64)>,
    /// A triangle's plane: unit normal and offset.
    plane: Option<(DVec3, f64)>,
    /// A ball holding it (a sphere's own).
    ball: (DVec3, f64),
}

/// The answers for one light.
pub struct ClearCells {
    lo: Vec3,
    /// The grid's corner in f64, for the cells' boxes.
    lo64: DVec3,
    /// A coarse grid, then a fine one: a point is clear when its cell in either is. The
    /// coarse cells answer most points of an open floor after a few decisions, which is
    /// what a pass of one sample a pixel can pay for; the fine ones, near what casts a
    /// shadow, what a render of hundreds can.
    levels: [Level; 2],
    light: (DVec3, f64),
    /// Coordinates' magnitude, for the slack.
    scale: f64,
    occupants: Vec<Occupant>,
}

/// One grid of cells over the geometry's box.
struct Level {
    inv: Vec3,
    dims: [u32; 3],
    /// `dims` as floats, for the lookup's bounds test.
    limit: Vec3,
    size: DVec3,
    /// Two bits per cell, 32 cells a word.
    cells: Vec<AtomicU64>,
}

impl Level {
    /// About `target` cells, cubic where the box allows; an axis the geometry is flat
    /// along takes one.
    fn new(extent: DVec3, target: f64) -> Level {
        let floor = extent.max_element() * 1e-3 + f64::MIN_POSITIVE;
        let e = extent.max(DVec3::splat(floor));
        let side = (e.x * e.y * e.z / target).cbrt();
        let dims = [0, 1, 2].map(|a| ((e[a] / side).round() as u32).clamp(1, 1024));
        let size = DVec3::new(
            e.x / dims[0] as f64,
            e.y / dims[1] as f64,
            e.z / dims[2] as f64,
        );
        let count = dims.iter().map(|&d| d as usize).product::<usize>();
        Level {
            inv: (1.0 / size).as_vec3(),
            dims,
            limit: Vec3::new(dims[0] as f32, dims[1] as f32, dims[2] as f32),
            size,
            cells: (0..count.div_ceil(32)).map(|_| AtomicU64::new(0)).collect(),
        }
    }
}

impl ClearCells {
    /// None when the scene has more than [`MAX_PRIMS`] primitives, nothing finite, or a
    /// light that is not finite.
    pub fn build(prims: &PrimSet, centre: Vec3, radius: f32) -> Option<ClearCells> {
        let n = prims.prim_count();
        if n > MAX_PRIMS || !centre.is_finite() || !radius.is_finite() {
            return None;
        }
        let occupants: Vec<Occupant> = (0..n).filter_map(|i| occupant(prims, i)).collect();
        let mut bounds = Aabb::EMPTY;
        for o in &occupants {
            bounds = bounds.union(&Aabb::new(o.origins[0].as_vec3(), o.origins[1].as_vec3()));
        }
        if occupants.is_empty() || !(bounds.min.is_finite() && bounds.max.is_finite()) {
            return None;
        }
        let (lo64, hi64) = (bounds.min.as_dvec3(), bounds.max.as_dvec3());
        let light = (centre.as_dvec3(), f64::from(radius));
        let scale =
            lo64.abs().max(hi64.abs()).max_element() + light.0.abs().max_element() + light.1;
        Some(ClearCells {
            lo: lo64.as_vec3(),
            lo64,
            levels: COARSE_AND_FINE_CELLS.map(|t| Level::new(hi64 - lo64, t)),
            light,
            scale,
            occupants,
        })
    }

    /// True when nothing can block a ray from `origin` (a shading point's offset origin on
    /// this geometry) to the light; false when something may, or `origin` lies outside
    /// the grid.
    #[inline]
    pub fn is_clear(&self, origin: Vec3) -> bool {
        self.levels.iter().any(|level| self.clear_in(level, origin))
    }

    #[inline]
    fn clear_in(&self, level: &Level, origin: Vec3) -> bool {
        let f = (origin - self.lo) * level.inv;
        let d = level.dims;
        // NaN fails both.
        if !(f.cmpge(Vec3::ZERO).all() && f.cmplt(level.limit).all()) {
            return false;
        }
        let [x, y, z] = cell_of(f);
        let i = x + d[0] as usize * (y + d[1] as usize * z);
        let (word, shift) = (i / 32, (i % 32) * 2);
        match level.cells[word].load(Ordering::Relaxed) >> shift & 3 {
            CLEAR => true,
            BLOCKABLE => false,
            _ => {
                let clear = self.decide(level.size, [x, y, z]);
                let bits = if clear { CLEAR } else { BLOCKABLE };
                // Every thread that decides a cell decides it alike: no order to keep.
                level.cells[word].fetch_or(bits << shift, Ordering::Relaxed);
                clear
            }
        }
    }

    /// The answer for cell `c`, from its box grown past the rounding of the lookup.
    fn decide(&self, size: DVec3, c: [usize; 3]) -> bool {
        let idx = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64);
        let grow = size * 1e-2 + DVec3::splat(self.scale * 1e-6);
        let cell_lo = self.lo64 + idx * size - grow;
        let cell_hi = self.lo64 + (idx + 1.0) * size + grow;
        let mut parts = [(0usize, [DVec3::ZERO; 2]); MAX_PRIMS];
        let mut k = 0;
        for (q, o) in self.occupants.iter().enumerate() {
            let lo = o.origins[0].max(cell_lo);
            let hi = o.origins[1].min(cell_hi);
            if lo.cmple(hi).all() {
                parts[k] = (q, [lo, hi]);
                k += 1;
            }
        }
        let parts = &parts[..k];
        !parts.is_empty() && (0..self.occupants.len()).all(|p| self.cannot_block(p, parts))
    }

    /// Whether occupant `p` surely blocks none of the rays that start in the cell's
    /// `parts` (occupant, its origins within the cell) and end on the light.
    fn cannot_block(&self, p: usize, parts: &[(usize, [DVec3; 2])]) -> bool {
        let blocker = &self.occupants[p];
        let margin = self.scale * SLACK;
        let (lc, lr) = self.light;
        let others = || parts.iter().filter(move |(q, _)| *q != p);
        let mut region: Option<[DVec3; 2]> = None;
        for (_, b) in others() {
            region = Some(match region {
                None => *b,
                Some([lo, hi]) => [lo.min(b[0]), hi.max(b[1])],
            });
        }
        let Some([lo, hi]) = region else {
            return true;
        };
        if let Some((a, v)) = blocker.flat {
            let beyond = lc[a] - lr > v + margin;
            let before = lc[a] + lr < v - margin;
            // A triangle in P's own plane casts rays to the light only from its side of
            // it, from v or beyond; any other primitive's rays start where its box says.
            let starts_on_light_side = |&(q, b): &(usize, [DVec3; 2])| {
                self.occupants[q].flat == Some((a, v))
                    || if beyond { b[0][a] >= v } else { b[1][a] <= v }
            };
            if (beyond || before) && others().all(starts_on_light_side) {
                return true;
            }
        }
        if let Some((n, c)) = blocker.plane {
            let centre = (lo + hi) * 0.5;
            let half = (hi - lo) * 0.5;
            let s = n.dot(centre) - c;
            let reach = n.abs().dot(half);
            let l = n.dot(lc) - c;
            let (min, max) = ((s - reach).min(l - lr), (s + reach).max(l + lr));
            if min > margin || max < -margin {
                return true;
            }
        }
        let origins = ((lo + hi) * 0.5, (hi - lo).length() * 0.5);
        hull_distance(origins, self.light, blocker.ball.0) > blocker.ball.1 + margin
    }
}

/// The cell of lookup coordinates `f` (each in [0, 1024)) without a float-to-int
/// conversion, whose saturating form takes about eight instructions a component: adding
/// 1.5·2²³ to f − ½ rounds it to an integer (ties to even) in the low mantissa bits. That
/// is ⌊f⌋, or ⌊f⌋ − 1 where f is an integer: a point on the face between two cells, which
/// both cells' grown boxes hold.
#[inline(always)]
fn cell_of(f: Vec3) -> [usize; 3] {
    const MAGIC: f32 = 12_582_912.0;
    let y = (glam::Vec3A::from(f) - glam::Vec3A::splat(0.5)) + glam::Vec3A::splat(MAGIC);
    y.to_array()
        .map(|v| ((v.to_bits() & 0x7f_ffff).wrapping_sub(0x40_0000)) as usize)
}

/// Primitive `i` as the cells see it; None when it is never hit (degenerate, not finite).
fn occupant(prims: &PrimSet, i: usize) -> Option<Occupant> {
    let b = prims.prim_bounds(i);
    if b.is_empty() || !(b.min.is_finite() && b.max.is_finite()) {
        return None;
    }
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    // A hit point's error and its offset are a few ulps of its coordinates.
    let g = lo.abs().max(hi.abs()).max_element() * 1e-4 + f64::from(f32::MIN_POSITIVE);
    let grown = [lo - DVec3::splat(g), hi + DVec3::splat(g)];
    let ntri = prims.tris.len();
    if i >= ntri {
        let s = &prims.spheres[i - ntri];
        return Some(Occupant {
            origins: grown,
            flat: None,
            plane: None,
            ball: (s.center.as_dvec3(), f64::from(s.radius)),
        });
    }
    let v = prims.tris[i].0.map(|p| p.as_dvec3());
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    let flat = (0..3).find(|&a| v[0][a] == v[1][a] && v[1][a] == v[2][a]);
    let centre = (lo + hi) * 0.5;
    let radius = v.iter().map(|p| (*p - centre).length()).fold(0.0, f64::max);
    Some(Occupant {
        origins: grown,
        flat: flat.map(|a| (a, v[0][a])),
        plane: n.is_finite().then(|| (n, n.dot(v[0]))),
        ball: (centre, radius),
    })
}

/// min over t ∈ [0, 1] of |q − c(t)| − r(t), with c and r interpolated from ball `a` to
/// ball `b`: how far `q` lies outside their convex hull (negative inside). The function is
/// convex in t, so its least value is at the stationary point clamped to [0, 1] or at an
/// end; all three are taken.
fn hull_distance(a: (DVec3, f64), b: (DVec3, f64), q: DVec3) -> f64 {
    let (c1, r1) = a;
    let (c2, r2) = b;
    let at_start = (q - c1).length() - r1;
    let at_end = (q - c2).length() - r2;
    let d = c2 - c1;
    let len = d.length();
    let mut best = at_start.min(at_end);
    if len > 0.0 && len.is_finite() {
        let u = d / len;
        let w = q - c1;
        let along = w.dot(u);
        let perp = (w - along * u).length();
        let k = (r2 - r1) / len;
        if k.abs() < 1.0 {
            let s = (along + k * perp / (1.0 - k * k).sqrt()).clamp(0.0, len);
            let inside = ((along - s).powi(2) + perp * perp).sqrt() - k * s - r1;
            best = best.min(inside);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{AccelKind, Geometry, QueryScratch};
    use crate::geometry::robust::offset_ray_origin;
    use crate::geometry::{Ray, SphereGeom, TriVerts};
    use crate::sampling::mix64;
    use std::cell::Cell;

    fn uniform(h: &Cell<u64>) -> f64 {
        h.set(mix64(h.get()));
        (h.get() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The closed form is the least value of the hull distance over a fine sweep of t,
    /// never above it: balls of every size, apart and nested, points inside and out.
    #[test]
    fn the_hull_distance_is_the_least_over_the_segment() {
        let h = Cell::new(7u64);
        let mut interior = 0;
        for _ in 0..2000 {
            let v = || DVec3::new(uniform(&h), uniform(&h), uniform(&h)) * 20.0 - 10.0;
            let (c1, c2, q) = (v(), v(), v());
            let (r1, r2) = (uniform(&h) * 6.0, uniform(&h) * 6.0);
            let exact = hull_distance((c1, r1), (c2, r2), q);
            let steps = 20000;
            let (mut swept, mut at) = (f64::INFINITY, 0);
            for i in 0..=steps {
                let t = i as f64 / steps as f64;
                let d = (q - c1.lerp(c2, t)).length() - (r1 + (r2 - r1) * t);
                if d < swept {
                    (swept, at) = (d, i);
                }
            }
            interior += (at != 0 && at != steps) as u32;
            assert!(exact <= swept + 1e-9, "{exact} above the sweep's {swept}");
            assert!(exact >= swept - 1e-5, "{exact} below the sweep's {swept}");
        }
        assert!(
            interior > 300,
            "only {interior} cases with an interior minimum"
        );
    }

    /// A random scene of the kind the cells serve: a floor of two triangles in a plane
    /// `y = floor`, a tilted triangle, balls above the floor, some resting on it, and one
    /// sunk half through it.
    fn scene(h: &Cell<u64>, floor: f32) -> PrimSet {
        let y = floor;
        let mut tris = vec![
            TriVerts([
                Vec3::new(-40.0, y, -40.0),
                Vec3::new(-40.0, y, 40.0),
                Vec3::new(40.0, y, 40.0),
            ]),
            TriVerts([
                Vec3::new(-40.0, y, -40.0),
                Vec3::new(40.0, y, 40.0),
                Vec3::new(40.0, y, -40.0),
            ]),
        ];
        let u = || uniform(h) as f32;
        let base = Vec3::new(u() * 30.0 - 15.0, y + u() * 3.0, u() * 30.0 - 15.0);
        tris.push(TriVerts([
            base,
            base + Vec3::new(4.0, 3.0, 0.5),
            base + Vec3::new(0.5, 2.0, 4.0),
        ]));
        let spheres = (0..5)
            .map(|i| {
                let radius = 0.5 + u() * 2.5;
                let lift = match i {
                    0 => -radius,
                    _ if i % 2 == 0 => 0.0,
                    _ => u() * 4.0,
                };
                SphereGeom {
                    center: Vec3::new(u() * 30.0 - 15.0, y + radius + lift, u() * 30.0 - 15.0),
                    radius,
                }
            })
            .collect();
        PrimSet { tris, spheres }
    }

    /// Wherever a cell says clear, no ray the integrator would cast from a point on the
    /// geometry (its offset origin, toward the side its normal faces the viewer) to any
    /// point of the light's ball is blocked; and the cells do say clear on most of the
    /// floor and not where a shadow falls, so the test is not passed by saying nothing.
    /// Seen from below, the sunk ball's lower half casts rays up through the floor.
    #[test]
    fn a_clear_cell_has_no_ray_to_the_light_blocked() {
        let h = Cell::new(11u64);
        let (mut clear, mut blocked_points, mut points) = (0, 0, 0);
        let mut scratch = QueryScratch::default();
        for round in 0..12 {
            let floor = [0.0, 1.37, -2.6][round % 3];
            let prims = scene(&h, floor);
            let light = (
                Vec3::new(
                    uniform(&h) as f32 * 40.0 - 20.0,
                    floor + 30.0,
                    uniform(&h) as f32 * 40.0 - 20.0,
                ),
                1.0 + uniform(&h) as f32 * 5.0,
            );
            let cells = ClearCells::build(&prims, light.0, light.1).unwrap();
            let ntri = prims.tris.len() as u32;
            let geom = Geometry::new(prims.clone(), AccelKind::None);
            for k in 0..3000 {
                // A quarter of the rays come from below the floor (it is two-sided).
                let below = k % 4 == 0;
                let eye = Vec3::new(0.0, floor + if below { -25.0 } else { 25.0 }, -60.0);
                let aim = Vec3::new(
                    uniform(&h) as f32 * 60.0 - 30.0,
                    floor + uniform(&h) as f32 * 6.0 - if below { 3.0 } else { 0.0 },
                    uniform(&h) as f32 * 60.0 - 30.0,
                );
                let ray = Ray::new(eye, aim - eye, 0.0);
                let Some(hit) = geom.closest(&ray, 0.0, f32::INFINITY, &mut scratch) else {
                    continue;
                };
                let (p, err, ng, skip) = if hit.prim < ntri {
                    let t = &prims.tris[hit.prim as usize];
                    let (p, err) = t.point_and_error(hit.b);
                    (p, err, t.cross().normalize(), hit.prim)
                } else {
                    let s = &prims.spheres[(hit.prim - ntri) as usize];
                    let (p, err, n) = s.point_error_normal(ray.o, ray.d, hit.t);
                    (p, err, n, u32::MAX)
                };
                let ng = if ray.d.dot(ng) < 0.0 { ng } else { -ng };
                let origin = offset_ray_origin(p, err, ng, ng);
                points += 1;
                let is_clear = cells.is_clear(origin);
                clear += is_clear as u32;
                let mut any_blocked = false;
                for _ in 0..48 {
                    let w = loop {
                        let w = DVec3::new(uniform(&h), uniform(&h), uniform(&h)) * 2.0 - 1.0;
                        if w.length_squared() <= 1.0 {
                            break w.as_vec3();
                        }
                    };
                    let lp = light.0 + w * light.1;
                    if (lp - origin).dot(ng) <= 0.0 {
                        continue;
                    }
                    let shadow = Ray::new(origin, lp - origin, 0.0);
                    if geom.occluded(&shadow, 0.0, 1.0, skip, &mut scratch) {
                        any_blocked = true;
                        assert!(
                            !is_clear,
                            "a clear cell at {origin} has a blocked ray to {lp}"
                        );
                    }
                }
                blocked_points += any_blocked as u32;
            }
        }
        let share = clear as f64 / points as f64;
        assert!(share > 0.5, "only {clear} of {points} points clear");
        assert!(
            blocked_points > 200,
            "only {blocked_points} points in shadow"
        );
    }

    /// The cell of a coordinate is its integer part, or the one below on an integer.
    #[test]
    fn a_coordinate_falls_in_the_cell_of_its_integer_part() {
        let h = Cell::new(9u64);
        let mut cases: Vec<f32> = (0..100_000)
            .map(|_| (uniform(&h) * 1024.0) as f32)
            .collect();
        for k in 0..1024 {
            let k = k as f32;
            cases.extend([k, k + 0.5, next_down(k + 1.0), k + 1e-3]);
        }
        cases.extend([0.0, f32::MIN_POSITIVE, 0.25, 0.49999997, next_down(1024.0)]);
        for &x in cases.iter().filter(|&&x| x < 1024.0) {
            let [c, ..] = cell_of(Vec3::new(x, 0.0, 0.0));
            let floor = x.floor() as usize;
            let on_face = x == x.floor() && x > 0.0;
            assert!(c == floor || (on_face && c == floor - 1), "{x} -> {c}");
        }
    }

    fn next_down(x: f32) -> f32 {
        f32::from_bits(x.to_bits() - 1)
    }

    /// A cell's answer does not depend on which points asked first, nor on how many times.
    #[test]
    fn answers_do_not_depend_on_the_order_of_asking() {
        let h = Cell::new(5u64);
        let prims = scene(&h, 0.0);
        let (centre, radius) = (Vec3::new(3.0, 25.0, -4.0), 3.0);
        let points: Vec<Vec3> = (0..4000)
            .map(|_| {
                let v = DVec3::new(uniform(&h), uniform(&h) * 0.12, uniform(&h));
                (v * DVec3::new(80.0, 50.0, 80.0) - DVec3::new(40.0, 0.5, 40.0)).as_vec3()
            })
            .collect();
        let forward = ClearCells::build(&prims, centre, radius).unwrap();
        let backward = ClearCells::build(&prims, centre, radius).unwrap();
        let a: Vec<bool> = points.iter().map(|&p| forward.is_clear(p)).collect();
        let mut b: Vec<bool> = points.iter().rev().map(|&p| backward.is_clear(p)).collect();
        b.reverse();
        assert_eq!(a, b);
        let again: Vec<bool> = points.iter().map(|&p| forward.is_clear(p)).collect();
        assert_eq!(a, again);
        assert!(a.iter().any(|&c| c) && a.iter().any(|&c| !c));
    }
}
