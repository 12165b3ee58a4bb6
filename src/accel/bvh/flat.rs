//! The search of a scene too small for a tree (one node, at most [`FLAT_PACKETS`] triangle
//! packets and [`FLAT_SPHERES`] spheres): every packet is tested, and the spheres eight at
//! a time with a conservative f32 test of the line's distance from their centres before
//! the exact f64 test of those it may meet. The node test, the stack and the per-ray node
//! constants cost more than they cull there. The tests and the merge rule are the tree's,
//! so the hits are the same bit for bit.

use super::layout::{Packet, SphereLanes};
use super::traverse::{
    blocker_in_packet, closest_in_packet, closest_in_sphere, Kernel, LeafOut, LeafState,
};
use super::{Bvh8, Hit, LANES};
use crate::geometry::robust::next_float_up;
use crate::geometry::{Ray, RayPrecomp, SphereGeom};

/// Triangle packets a flat search takes at most: each one costs every ray a leaf test that
/// the node test might have spared it.
const FLAT_PACKETS: usize = 2;
/// Spheres a flat search takes at most.
const FLAT_SPHERES: usize = 16;

/// The spheres of a flat search in lanes.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Flat {
    spheres: Vec<SphereLanes>,
    /// Triangles in the packets.
    triangles: usize,
}

impl Flat {
    /// The flat layout of a hierarchy small enough for one, else None.
    pub(super) fn of(bvh: &Bvh8) -> Option<Flat> {
        let spheres: Vec<(u32, SphereGeom)> = bvh
            .sphere_leaves
            .iter()
            .flat_map(|l| l.spheres.iter().copied())
            .collect();
        if bvh.nodes.len() != 1 || bvh.packets.len() > FLAT_PACKETS || spheres.len() > FLAT_SPHERES
        {
            return None;
        }
        let lanes = spheres
            .chunks(LANES)
            .map(|chunk| {
                let mut g = SphereLanes {
                    c: [[0.0; LANES]; 3],
                    r: [0.0; LANES],
                    prim: [u32::MAX; LANES],
                    valid: 0,
                };
                for (l, &(prim, s)) in chunk.iter().enumerate() {
                    for a in 0..3 {
                        g.c[a][l] = s.center[a];
                    }
                    g.r[l] = s.radius;
                    g.prim[l] = prim;
                    g.valid |= 1 << l;
                }
                g
            })
            .collect();
        let triangles = bvh
            .packets
            .iter()
            .map(|p| p.valid_lanes().count_ones())
            .sum::<u32>();
        Some(Flat {
            spheres: lanes,
            triangles: triangles as usize,
        })
    }

    /// Whether `n` rays are searched faster together, one triangle against the rays in
    /// lanes, than one by one, each ray against a packet's triangles in lanes.
    pub(super) fn rays_together(&self, packets: usize, n: usize) -> bool {
        self.triangles < n * packets
    }
}

/// What the sphere filter needs of a ray: its origin and direction, and 1/(d·d), or None
/// when d·d is outside the range where the filter's bound holds (no lane is then culled).
#[derive(Clone, Copy)]
pub(super) struct SphereRay {
    pub(super) o: [f32; 3],
    pub(super) d: [f32; 3],
    pub(super) inv_a: f32,
}

impl SphereRay {
    fn new(ray: &Ray) -> Option<SphereRay> {
        let d = ray.d;
        let a = d.x * d.x + d.y * d.y + d.z * d.z;
        (a > 1e-30 && a < 1e30).then(|| SphereRay {
            o: ray.o.to_array(),
            d: d.to_array(),
            inv_a: 1.0 / a,
        })
    }
}

/// Below this sum of |f| (f the origin minus the centre) and r no f32 value of the filter
/// can overflow (d·d is in (1e-30, 1e30)).
pub(super) const FILTER_SCALE_MAX: f32 = 1e18;

/// The lanes of `g` whose sphere the ray's line may meet, in plain lanes (the AVX2 kernel
/// has the same operations in SIMD). With f = o − c, q = f − d (f·d)/(d·d) is the line's
/// closest point to the centre; in f32, |q̃ − q| ≤ 20u|f| (u = 2⁻²⁴: the rounding of f,
/// of f·d, d·d and its reciprocal, of d·t and of the sums), so a lane is culled only when
/// |q̃|² > m² with m = (r + 32u(|f|₁ + r))(1 + 2⁻²⁰) + 10⁻¹⁸, far enough past r that
/// the exact test (which meets the sphere only when |q| ≤ r, to f64 precision) cannot.
/// Lanes whose values could overflow, or are NaN, are kept.
#[inline(always)]
pub(super) fn may_meet_portable(g: &SphereLanes, r: &SphereRay) -> u32 {
    let (o, d) = (r.o, r.d);
    let mut keep = 0;
    for l in 0..LANES {
        let f = [o[0] - g.c[0][l], o[1] - g.c[1][l], o[2] - g.c[2][l]];
        let fd = f[0] * d[0] + f[1] * d[1] + f[2] * d[2];
        let t = -fd * r.inv_a;
        let q = [f[0] + d[0] * t, f[1] + d[1] * t, f[2] + d[2] * t];
        let q2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        let s = f[0].abs() + f[1].abs() + f[2].abs() + g.r[l];
        let m = (g.r[l] + s * FILTER_SLACK) * FILTER_PAD + FILTER_ABS;
        let cull = s < FILTER_SCALE_MAX && q2 > m * m;
        keep |= (!cull as u32) << l;
    }
    keep & g.valid
}

/// 32u, the relative slack of the filter's radius.
pub(super) const FILTER_SLACK: f32 = 1.0 / (1u32 << 19) as f32;
/// 1 + 2⁻²⁰, for the roundings of m and of the comparison.
pub(super) const FILTER_PAD: f32 = 1.0 + 1.0 / (1u32 << 20) as f32;
/// An absolute slack far above any f32 underflow error of the squares.
pub(super) const FILTER_ABS: f32 = 1e-18;

/// The leaf tests' constants, from the 1/d the tree walk's node ray would have.
#[inline(always)]
fn leaf_state<K: Kernel>(k: K, ray: &Ray) -> LeafState<K> {
    let (inv, _) = crate::geometry::ray::reciprocal_and_signs(ray.d);
    LeafState::new(k, ray, inv.to_array())
}

impl Bvh8 {
    /// The closest hit, as `closest_with` finds it, by testing every primitive.
    #[inline(always)]
    pub(super) fn closest_flat<K: Kernel>(
        &self,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
    ) -> Option<Hit> {
        if self.stats.prims == 0 || !(tmin < tmax) {
            return None;
        }
        let clock = k.leaf_start();
        let mut best = Hit {
            t: tmax,
            prim: u32::MAX,
            b: [0.0; 3],
        };
        let mut limit = tmax;
        if !self.packets.is_empty() {
            let mut st = leaf_state(k, ray);
            for p in &self.packets {
                closest_in_packet(k, p, ray, &mut st, tmin, &mut best, &mut limit);
            }
        }
        // The kept lanes walked in place, here and in `blocker_flat`: as an iterator the
        // SIMD filter went out of line (shadows_point: 50 % more instructions).
        let sr = SphereRay::new(ray);
        for g in &flat.spheres {
            let mut lanes = sr.map_or(g.valid, |sr| k.spheres(g, &sr));
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                closest_in_sphere(g.prim[l], &g.sphere(l), ray, tmin, &mut best, &mut limit);
            }
        }
        k.leaf_end(clock);
        (best.prim != u32::MAX).then_some(best)
    }

    /// The closest hits of up to [`LANES`] rays (`out[i]` ray i's), each the one
    /// [`Bvh8::closest_flat`] finds: `tri(p, lane, tmax, out)` tests triangle `lane` of
    /// packet `p` against every ray at once, each ray's interval ending at its limit as the
    /// packet began (what the single ray's packet test takes), and each ray merges the
    /// hits in lane order, then its scalar fallbacks, then its spheres, as the single ray
    /// does. So the hits are the same bit for bit, and a packet's set-up and its lanes'
    /// arithmetic are shared by the rays instead of the triangles (two in most flat
    /// scenes: a floor).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn closest_flat_rays<K: Kernel>(
        &self,
        flat: &Flat,
        k: K,
        rays: &[Ray],
        tmin: f32,
        tmax: f32,
        out: &mut [Option<Hit>],
        tri: impl Fn(&Packet, usize, &[f32; LANES], &mut LeafOut) -> (u32, u32),
    ) {
        let n = rays.len().min(LANES).min(out.len());
        if self.stats.prims == 0 || !(tmin < tmax) {
            out.fill(None);
            return;
        }
        let none = Hit {
            t: tmax,
            prim: u32::MAX,
            b: [0.0; 3],
        };
        let mut best = [none; LANES];
        let mut limit = [tmax; LANES];
        let used = (1u32 << n) - 1;
        let mut lane_out = LeafOut::default();
        let mut precomp: [Option<RayPrecomp>; LANES] = [None; LANES];
        for p in &self.packets {
            let start = limit;
            let mut scalar = [0u32; LANES];
            let mut lanes = p.valid_lanes();
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let (hit, fallback) = tri(p, l, &start, &mut lane_out);
                scalar[l] = fallback & used;
                let mut hit = hit & used;
                let prim = p.prim[l];
                while hit != 0 {
                    let i = hit.trailing_zeros() as usize;
                    hit &= hit - 1;
                    let t = lane_out.t[i];
                    let b = || [lane_out.b[0][i], lane_out.b[1][i], lane_out.b[2][i]];
                    if best[i].take_closer(t, prim, b) {
                        limit[i] = next_float_up(t);
                    }
                }
            }
            for (l, &mask) in scalar.iter().enumerate() {
                let mut cand = mask;
                while cand != 0 {
                    let i = cand.trailing_zeros() as usize;
                    cand &= cand - 1;
                    let r = precomp[i].get_or_insert_with(|| RayPrecomp::new(rays[i]));
                    if let Some(h) = p.tri(l).intersect(r, tmin, limit[i]) {
                        let prim = p.prim[l];
                        if best[i].take_closer(h.t, prim, || h.b) {
                            limit[i] = next_float_up(h.t);
                        }
                    }
                }
            }
        }
        for i in 0..n {
            let ray = &rays[i];
            let sr = SphereRay::new(ray);
            for g in &flat.spheres {
                let mut lanes = sr.map_or(g.valid, |sr| k.spheres(g, &sr));
                while lanes != 0 {
                    let l = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    let s = g.sphere(l);
                    closest_in_sphere(g.prim[l], &s, ray, tmin, &mut best[i], &mut limit[i]);
                }
            }
            out[i] = (best[i].prim != u32::MAX).then_some(best[i]);
        }
    }

    /// A primitive other than `skip` that blocks the ray, as `occluded_with` answers, by
    /// testing the spheres (eight to a filter) and then the packets.
    #[inline(always)]
    pub(super) fn occluded_flat<K: Kernel>(
        &self,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
    ) -> Option<u32> {
        if self.stats.prims == 0 || !(tmin < tmax) {
            return None;
        }
        let clock = k.leaf_start();
        let found = self.blocker_flat(flat, k, ray, tmin, tmax, skip);
        k.leaf_end(clock);
        found
    }

    #[inline(always)]
    fn blocker_flat<K: Kernel>(
        &self,
        flat: &Flat,
        k: K,
        ray: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
    ) -> Option<u32> {
        let sr = SphereRay::new(ray);
        for g in &flat.spheres {
            let mut lanes = sr.map_or(g.valid, |sr| k.spheres(g, &sr));
            while lanes != 0 {
                let l = lanes.trailing_zeros() as usize;
                lanes &= lanes - 1;
                let prim = g.prim[l];
                if prim != skip && g.sphere(l).intersect(ray.o, ray.d, tmin, tmax).is_some() {
                    return Some(prim);
                }
            }
        }
        if self.packets.is_empty() {
            return None;
        }
        let mut st = leaf_state(k, ray);
        self.packets
            .iter()
            .find_map(|p| blocker_in_packet(k, p, ray, &mut st, tmin, tmax, skip))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::mix64;
    use glam::Vec3;

    fn unit(h: &mut u64) -> f32 {
        *h = mix64(*h);
        (*h >> 40) as f32 / (1u64 << 24) as f32
    }

    /// Up to eight rays searched together hit what each hits alone, bit for bit (t,
    /// primitive, barycentrics): flat scenes of random triangles (one or two packets, a
    /// floor of two sharing an edge, integer grids whose edges rays meet exactly, for the
    /// scalar fallback) and spheres, rays from one point (a camera) or anywhere, random,
    /// axis parallel and through vertices, tmin 0 or above, tmax finite or not.
    #[test]
    fn rays_searched_together_hit_what_each_ray_hits_alone() {
        use super::super::{BvhStack, Hit};
        use crate::geometry::TriVerts;
        let mut h = 5u64;
        let (mut flats, mut hits, mut fallbacks, mut together) = (0, 0, 0, 0);
        let mut simd = false;
        let bits = |x: Option<Hit>| x.map(|x| (x.t.to_bits(), x.prim, x.b.map(f32::to_bits)));
        let mut stack = BvhStack::default();
        for scene in 0..400 {
            let scale = 10f32.powf(unit(&mut h) * 4.0 - 2.0);
            let v =
                |h: &mut u64| Vec3::new(unit(h), unit(h), unit(h)) * (4.0 * scale) - 2.0 * scale;
            let mut tris = Vec::new();
            match scene % 3 {
                0 => {
                    // A floor, and a few triangles above it.
                    let (a, b, c, d) = (
                        Vec3::new(-3.0, 0.0, -3.0) * scale,
                        Vec3::new(3.0, 0.0, -3.0) * scale,
                        Vec3::new(3.0, 0.0, 3.0) * scale,
                        Vec3::new(-3.0, 0.0, 3.0) * scale,
                    );
                    tris.push(TriVerts([a, b, c]));
                    tris.push(TriVerts([a, c, d]));
                    for _ in 0..(h >> 7) % 4 {
                        tris.push(TriVerts([v(&mut h), v(&mut h), v(&mut h)]));
                    }
                }
                1 => {
                    // Integer triangles in z = 0 (exactly zero edge functions below).
                    for i in 0..(1 + (h >> 9) % 8) as i32 {
                        let (x, y) = ((i % 3) as f32, (i / 3) as f32);
                        let a = Vec3::new(x, y, 0.0);
                        tris.push(TriVerts([a, a + Vec3::X, a + Vec3::Y]));
                        tris.push(TriVerts([
                            a + Vec3::X,
                            a + Vec3::ONE - Vec3::Z,
                            a + Vec3::Y,
                        ]));
                    }
                }
                _ => {
                    for _ in 0..(h >> 5) % 17 {
                        tris.push(TriVerts([v(&mut h), v(&mut h), v(&mut h)]));
                    }
                }
            }
            h = mix64(h);
            let spheres: Vec<SphereGeom> = (0..(h >> 11) % 5)
                .map(|_| SphereGeom {
                    center: v(&mut h),
                    radius: scale * (0.1 + unit(&mut h)),
                })
                .collect();
            let bvh = Bvh8::build(&tris, &spheres);
            if bvh.flat.is_none() {
                continue;
            }
            flats += 1;
            simd |= bvh.uses_simd();
            for q in 0..24 {
                let n = 1 + (mix64(h ^ q) % 8) as usize;
                let eye = v(&mut h) + Vec3::Y * (3.0 * scale);
                let rays: Vec<Ray> = (0..n)
                    .map(|_| {
                        h = mix64(h);
                        let o = if q % 2 == 0 { eye } else { v(&mut h) };
                        let d = match (h >> 3) % 4 {
                            0 => Vec3::new(0.0, 0.0, if h & 1 == 0 { 1.0 } else { -1.0 }),
                            1 => tris
                                .get((h >> 13) as usize % tris.len().max(1))
                                .map_or(Vec3::NEG_Y, |t| t.0[(h >> 20) as usize % 3] - o),
                            _ => v(&mut h) - o,
                        };
                        if scene % 3 == 1 && (h >> 30).is_multiple_of(2) {
                            // Straight down onto the grid at whole and half units.
                            let p = Vec3::new(
                                ((h >> 33) % 7) as f32 * 0.5,
                                ((h >> 37) % 7) as f32 * 0.5,
                                2.0,
                            );
                            return Ray::new(p, Vec3::NEG_Z, 0.0);
                        }
                        Ray::new(o, d, 0.0)
                    })
                    .collect();
                let tmin = if q % 3 == 0 {
                    unit(&mut h) * scale
                } else {
                    0.0
                };
                let tmax = if q % 5 == 0 {
                    unit(&mut h) * 4.0
                } else {
                    f32::INFINITY
                };
                let mut out = [None; LANES];
                if !bvh.closest_rays_together(&rays, tmin, tmax, &mut out[..n], &stack) {
                    continue;
                }
                together += 1;
                for (r, &got) in rays.iter().zip(&out) {
                    let alone = bvh.closest(r, tmin, tmax, &mut stack);
                    assert_eq!(
                        bits(got),
                        bits(alone),
                        "scene {scene}, query {q}, ray {r:?}"
                    );
                    hits += alone.is_some() as u32;
                    fallbacks += (scene % 3 == 1 && r.d == Vec3::NEG_Z && alone.is_some()) as u32;
                }
            }
        }
        assert!(
            flats > 300 && hits > 3000 && fallbacks > 300,
            "{flats} {hits} {fallbacks}"
        );
        // Without AVX2 nothing is searched together, and nothing was compared.
        assert!(
            !simd || together > 2000,
            "{together} batches searched together"
        );
    }

    /// A lane the exact test meets is never culled, on lines at every scale passing just
    /// inside, on and just outside the sphere (grazing to the ulp), from far away, from
    /// near and from inside; and every lane the line passes 1 % clear of is culled from
    /// within a thousand radii (the slack grows with the distance).
    #[test]
    fn the_sphere_filter_keeps_every_sphere_the_exact_test_meets() {
        let mut h = 11u64;
        let (mut met, mut clear, mut clear_culled) = (0, 0, 0);
        for _ in 0..200_000 {
            let scale = 10f32.powf(unit(&mut h) * 16.0 - 8.0);
            let r = scale * (0.01 + unit(&mut h));
            let c = Vec3::new(unit(&mut h), unit(&mut h), unit(&mut h)) * scale * 4.0 - scale * 2.0;
            // A unit direction and a perpendicular one, the line passing at distance
            // `b` from the centre, the origin `along` the line from the closest point.
            let dir = (Vec3::new(unit(&mut h), unit(&mut h), unit(&mut h)) - 0.5).normalize();
            let perp = dir.any_orthonormal_vector();
            let ratio = match (h >> 3) % 4 {
                0 => 1.0 + (unit(&mut h) - 0.5) * 1e-5,
                1 => 1.0 + (unit(&mut h) - 0.5) * 1e-2,
                2 => unit(&mut h) * 3.0,
                _ => 1.0,
            };
            let b = r * ratio;
            let along = (unit(&mut h) - 0.5) * scale * 10f32.powf(unit(&mut h) * 6.0);
            let o = c + perp * b - dir * along;
            let len = 10f32.powf(unit(&mut h) * 8.0 - 4.0);
            let d = dir * len;
            let ray = Ray::new(o, d, 0.0);
            let s = SphereGeom {
                center: c,
                radius: r,
            };
            let hit = s.intersect(o, d, 0.0, f32::INFINITY).is_some()
                || s.intersect(o, -d, 0.0, f32::INFINITY).is_some();
            let mut g = SphereLanes {
                c: [[0.0; LANES]; 3],
                r: [0.0; LANES],
                prim: [u32::MAX; LANES],
                valid: 1 << 3,
            };
            for a in 0..3 {
                g.c[a][3] = c[a];
            }
            g.r[3] = r;
            g.prim[3] = 0;
            let sr = SphereRay::new(&ray).expect("d·d in range");
            let keep = may_meet_portable(&g, &sr) != 0;
            #[cfg(target_arch = "x86_64")]
            if let Some(t) = super::super::Avx2::detect() {
                assert_eq!(keep, super::super::avx2::spheres_may_meet(t, &g, &sr) != 0);
            }
            if hit {
                met += 1;
                assert!(keep, "culled a met sphere: o {o:?} d {d:?} c {c:?} r {r}");
            } else if ratio > 1.01 && (o - c).length() < 1000.0 * r {
                clear += 1;
                clear_culled += !keep as u32;
            }
        }
        assert!(met > 40_000 && clear > 10_000, "{met} met, {clear} clear");
        // Within a thousand radii the slack, 2^-19 (|f|_1 + r) ≤ 0.0034 r, and the error of
        // the closest point, 20u|f| ≤ 0.0012 r, leave a line 1 % clear culled every time.
        assert_eq!(clear_culled, clear);
    }
}
