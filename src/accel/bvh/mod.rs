//! A wide bounding-volume hierarchy over triangles and spheres: a binned-SAH binary tree
//! collapsed to eight children per node (Wald, Benthin, Boulos 2008; Embree's layout). With
//! AVX2 a node's eight boxes are tested in one pass and a leaf's eight triangles run the
//! kd-tree's watertight test together, with its operations in its order (no fused
//! multiply-adds), so every value is bit-identical; lanes where that test takes its f64
//! fallback (an edge function exactly 0) are left to the scalar test. Spheres sit in their
//! own leaves and take the exact sphere test one by one. Hits (t, prim, barycentrics)
//! therefore equal brute force exactly.
//!
//! `build` makes the binary tree, `collapse` lays it out in wide nodes, `traverse` walks
//! them with a [`traverse::Kernel`] of node and leaf tests: `portable` (plain lanes) or
//! `avx2` (all the SIMD and `unsafe` code, behind a token that proves AVX2 was detected).

#[cfg(target_arch = "x86_64")]
mod avx2;
mod binning;
mod build;
mod collapse;
mod flat;
mod gather;
mod layout;
mod portable;
mod traverse;

use super::prims::Hit;
use crate::geometry::Ray;
use layout::{Node, Packet, SphereLeaf};
use portable::Portable;
use traverse::{Blocker, Closest, Timed, Walk};

#[cfg(target_arch = "x86_64")]
pub use avx2::Avx2;
pub use gather::Region;

/// Off x86-64 there is no AVX2 path: the token's type has no values.
#[cfg(not(target_arch = "x86_64"))]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Avx2 {}

#[cfg(not(target_arch = "x86_64"))]
impl Avx2 {
    /// Never a token off x86-64.
    pub fn detect() -> Option<Avx2> {
        None
    }
}

const WIDTH: usize = 8;
pub const LANES: usize = 8;
const LEAF: u32 = 1 << 31;
/// Marks a sphere leaf while the hierarchy is being written (see `build`).
const SPHERE_LEAF: u32 = 1 << 30;
const NO_CHILD: u32 = u32::MAX;

/// Size figures of a built hierarchy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BvhStats {
    pub nodes: usize,
    pub leaves: usize,
    pub prims: usize,
    pub max_depth: usize,
    pub bytes: usize,
}

/// The scratch stack of a traversal, kept by the caller so queries allocate nothing, and
/// whether its queries time their leaf tests (see `crate::timing`).
#[derive(Default)]
pub struct BvhStack {
    entries: Vec<(u32, f32)>,
    time_leaves: bool,
}

impl BvhStack {
    /// Queries on this stack add the ticks of their leaf tests to the thread's count.
    pub fn set_time_leaves(&mut self, on: bool) {
        self.time_leaves = on;
    }

    pub fn time_leaves(&self) -> bool {
        self.time_leaves
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Bvh8 {
    nodes: Vec<Node>,
    packets: Vec<Packet>,
    /// Leaf index `packets.len() + k` is sphere leaf k.
    sphere_leaves: Vec<SphereLeaf>,
    stats: BvhStats,
    /// Present when AVX2 was found on this CPU when the hierarchy was built.
    simd: Option<Avx2>,
    /// Present when the scene is small enough to be searched without the tree.
    flat: Option<flat::Flat>,
}

impl Bvh8 {
    pub fn stats(&self) -> BvhStats {
        self.stats
    }

    /// Uses the portable node and leaf tests even where AVX2 exists (for tests that compare
    /// the two paths).
    pub fn without_simd(mut self) -> Self {
        self.simd = None;
        self
    }

    pub fn uses_simd(&self) -> bool {
        self.simd.is_some()
    }

    /// True when queries test every primitive instead of walking the tree (a scene of a
    /// few primitives; see `flat`).
    pub fn is_flat(&self) -> bool {
        self.flat.is_some()
    }

    /// Closest hit with t in `[tmin, tmax)`; equal t goes to the lower prim index.
    pub fn closest(&self, r: &Ray, tmin: f32, tmax: f32, stack: &mut BvhStack) -> Option<Hit> {
        let mut answer = None;
        self.each(
            Closest,
            1,
            |_| Some((r, tmin, tmax)),
            |_, a| answer = a,
            stack,
        );
        answer
    }

    /// `closest` for each of up to [`LANES`] rays (camera rays of a pixel or of neighbours), `out[i]` ray
    /// i's hit, when they can be searched together: in a scene small enough for the flat
    /// search, with AVX2, each triangle is tested against the rays in lanes; the hits are
    /// `closest`'s bit for bit. False (and `out` untouched) when they cannot.
    pub fn closest_rays_together(
        &self,
        rays: &[Ray],
        tmin: f32,
        tmax: f32,
        out: &mut [Option<Hit>],
        stack: &BvhStack,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if let (Some(t), Some(flat), false, true) = (
            self.simd,
            &self.flat,
            stack.time_leaves,
            rays.len() <= LANES,
        ) {
            if flat.rays_together(self.packets.len(), rays.len()) {
                avx2::closest_flat_rays(t, self, flat, rays, tmin, tmax, out);
                return true;
            }
        }
        let _ = (rays, tmin, tmax, out, stack);
        false
    }

    /// True when a triangle other than `skip` is hit with t in `[tmin, tmax)`.
    pub fn occluded(&self, r: &Ray, tmin: f32, tmax: f32, skip: u32, stack: &mut BvhStack) -> bool {
        self.occluder(r, tmin, tmax, skip, stack).is_some()
    }

    /// A primitive other than `skip` hit with t in `[tmin, tmax)`, if any (the one the
    /// search met first, not the nearest).
    pub fn occluder(
        &self,
        r: &Ray,
        tmin: f32,
        tmax: f32,
        skip: u32,
        stack: &mut BvhStack,
    ) -> Option<u32> {
        let mut answer = None;
        let walk = Blocker { skip };
        self.each(walk, 1, |_| Some((r, tmin, tmax)), |_, a| answer = a, stack);
        answer
    }

    /// `closest` for each of `n` queries in order: `query(i)` gives ray i with its
    /// interval, or `None` for no query (reported as a miss), and `out(i, hit)` takes the
    /// answer. The answers are `closest`'s; the loop runs inside the SIMD code so the
    /// traversal inlines into it (no call and no argument spills per ray).
    pub fn closest_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        out: impl FnMut(usize, Option<Hit>),
        stack: &mut BvhStack,
    ) {
        self.each(Closest, n, query, out, stack)
    }

    /// `occluded` (skipping no triangle) for each of `n` queries, as `closest_each`.
    pub fn occluded_each<'q>(
        &self,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, bool),
        stack: &mut BvhStack,
    ) {
        let walk = Blocker { skip: u32::MAX };
        self.each(walk, n, query, |i, a| out(i, a.is_some()), stack)
    }

    /// The stream of queries on the AVX2 kernel when the CPU has it, else on the portable one.
    #[inline(always)]
    fn each<'q, W: Walk>(
        &self,
        walk: W,
        n: usize,
        query: impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
        mut out: impl FnMut(usize, W::Answer),
        stack: &mut BvhStack,
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(t) = self.simd {
            return if stack.time_leaves {
                avx2::each::<_, true>(t, walk, self, n, &query, &mut out, stack)
            } else {
                avx2::each::<_, false>(t, walk, self, n, &query, &mut out, stack)
            };
        }
        let timed = stack.time_leaves;
        for i in 0..n {
            let answer = match query(i) {
                None => walk.nothing(),
                Some((r, t0, t1)) => match (&self.flat, timed) {
                    (Some(f), true) => walk.flat(self, f, Timed(Portable), r, t0, t1),
                    (Some(f), false) => walk.flat(self, f, Portable, r, t0, t1),
                    (None, true) => walk.walk(self, Timed(Portable), r, t0, t1, stack),
                    (None, false) => walk.walk(self, Portable, r, t0, t1, stack),
                },
            };
            out(i, answer);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::robust::far_inflation;
    use crate::geometry::TriVerts;
    use glam::Vec3;

    fn grid(n: usize) -> Vec<TriVerts> {
        let mut t = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x, y) = (i as f32, j as f32);
                let a = Vec3::new(x, y, 0.0);
                let b = Vec3::new(x + 1.0, y, 0.0);
                let c = Vec3::new(x, y + 1.0, 0.0);
                let d = Vec3::new(x + 1.0, y + 1.0, 0.0);
                t.push(TriVerts([a, b, c]));
                t.push(TriVerts([b, d, c]));
            }
        }
        t
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_short_node_test_is_kept_for_rays_without_nan_distances() {
        let applies = |o: Vec3, d: Vec3| super::avx2::short_test_applies(&Ray::new(o, d, 0.0));
        assert!(applies(Vec3::ZERO, Vec3::new(0.3, -1.0, 2.0)));
        assert!(applies(Vec3::splat(1e20), Vec3::new(1e-10, -1e30, 1.0)));
        // 1/d infinite (zero or tiny components) or subnormal (huge ones).
        for d in [
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, -0.0, 1.0),
            Vec3::new(1.0, 1.0, 1e-40),
            Vec3::new(1.0, f32::MAX, 1.0),
        ] {
            assert!(!applies(Vec3::ZERO, d), "{d:?}");
        }
        // o·(1/d) overflows (with the far inflation too, just below f32::MAX).
        assert!(!applies(
            Vec3::new(1e30, 0.0, 0.0),
            Vec3::new(1e-10, 1.0, 1.0)
        ));
        assert!(!applies(Vec3::new(f32::MAX, 0.0, 0.0), Vec3::ONE));
    }

    /// The fused node test's addends pass the exact products (f64 holds a product of two
    /// f32 exactly) in the safe direction, by a few ulps at most.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn node_test_addends_pass_the_exact_product_the_safe_way() {
        use super::avx2::product_bounds;
        let mut state = 0x2545f4914f6cdd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let s = far_inflation();
        for i in 0..200_000 {
            // Log-uniform magnitudes over the whole range, both signs, and some zeros.
            let mut f = || {
                let r = next();
                let m = f32::from_bits(((r >> 9) as u32 & 0x007f_ffff) | 0x3f80_0000);
                let e = (r % 250) as i32 - 125;
                let v = m * 2f32.powi(e) * if r & 1 == 0 { 1.0 } else { -1.0 };
                if i % 97 == 0 {
                    0.0
                } else {
                    v
                }
            };
            let (o, inv) = ([f(), f(), f()], [f(), f(), f()]);
            let near = product_bounds(o, inv).0;
            let far = product_bounds(o, [inv[0] * s, inv[1] * s, inv[2] * s]).1;
            for a in 0..3 {
                let exact = f64::from(o[a]) * f64::from(inv[a]);
                let exact_far = f64::from(o[a]) * f64::from(inv[a] * s);
                if !exact_far.is_finite() || exact_far.abs() > f64::from(f32::MAX) {
                    continue;
                }
                assert!(
                    f64::from(near[a]) >= exact,
                    "{} {} -> {}",
                    o[a],
                    inv[a],
                    near[a]
                );
                assert!(
                    f64::from(far[a]) <= exact_far,
                    "{} {} -> {}",
                    o[a],
                    inv[a],
                    far[a]
                );
                // Not looser than needed: the product's rounding (ulp/2 ≤ |p|·2⁻²⁴), the pad
                // (|p|·2⁻²² + the smallest normal, rounded) and the sum's rounding
                // (≤ |p|·2⁻²³) add up to under |p|·2⁻²¹ plus twice the smallest normal.
                let slack = |e: f64| e.abs() * 2f64.powi(-21) + 2.0 * f64::from(f32::MIN_POSITIVE);
                assert!(
                    f64::from(near[a]) - exact <= slack(exact),
                    "{} {}",
                    o[a],
                    inv[a]
                );
                assert!(
                    exact_far - f64::from(far[a]) <= slack(exact_far),
                    "{} {}",
                    o[a],
                    inv[a]
                );
            }
        }
    }

    #[test]
    fn empty_and_tiny_inputs() {
        let mut s = BvhStack::default();
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0);
        let empty = Bvh8::build(&[], &[]);
        assert!(empty.closest(&r, 0.0, f32::INFINITY, &mut s).is_none());
        assert!(!empty.occluded(&r, 0.0, f32::INFINITY, u32::MAX, &mut s));
        let one = Bvh8::build(&grid(1)[..1], &[]);
        let h = one.closest(&r, 0.0, f32::INFINITY, &mut s).unwrap();
        assert_eq!((h.t, h.prim), (1.0, 0));
        assert!(one.occluded(&r, 0.0, f32::INFINITY, u32::MAX, &mut s));
        assert!(!one.occluded(&r, 0.0, f32::INFINITY, 0, &mut s));
        assert!(!one.occluded(&r, 0.0, 1.0, u32::MAX, &mut s));
    }

    #[test]
    fn wide_nodes_fill_up_and_every_triangle_is_reachable() {
        let tris = grid(40);
        let bvh = Bvh8::build(&tris, &[]);
        let st = bvh.stats();
        assert_eq!(st.prims, tris.len());
        assert!(st.leaves >= tris.len() / LANES);
        // Wide nodes: more than two leaves per node on average (a binary tree has one).
        assert!(st.nodes * 2 < st.leaves, "{st:?}");
        let mut seen = vec![false; tris.len()];
        for p in &bvh.packets {
            for &q in &p.prim {
                if q != u32::MAX {
                    assert!(!seen[q as usize]);
                    seen[q as usize] = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn coincident_triangles_build_shallow() {
        let t = TriVerts([Vec3::ZERO, Vec3::X, Vec3::Y]);
        let bvh = Bvh8::build(&vec![t; 1000], &[]);
        assert!(bvh.stats().max_depth <= 12, "{:?}", bvh.stats());
        let mut s = BvhStack::default();
        let r = Ray::new(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0);
        assert_eq!(bvh.closest(&r, 0.0, 5.0, &mut s).unwrap().prim, 0);
    }
}
