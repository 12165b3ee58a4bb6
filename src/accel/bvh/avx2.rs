//! The AVX2 node and leaf tests and the entry points compiled for AVX2 and FMA. Every
//! `unsafe` block and SIMD intrinsic of the wide BVH is in this file. The entry points
//! take an [`Avx2`] token, which only [`Avx2::detect`] makes, after the CPU reported both
//! features: that is what makes calling them safe.

use super::flat::{Flat, SphereRay, FILTER_ABS, FILTER_PAD, FILTER_SCALE_MAX, FILTER_SLACK};
use super::layout::{Node, Packet, SphereLanes};
use super::traverse::{Kernel, LeafOut, NodeRay, Timed, Walk};
use super::{Bvh8, BvhStack, WIDTH};
use crate::geometry::robust::{far_inflation, gamma};
use crate::geometry::Ray;
use glam::Vec3;
use std::arch::x86_64::*;

/// Proof that this CPU runs AVX2 and FMA instructions: only [`Avx2::detect`] makes one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Avx2(());

impl Avx2 {
    /// The token, when the CPU reports AVX2 and FMA.
    pub fn detect() -> Option<Avx2> {
        (is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")).then_some(Avx2(()))
    }
}

/// `SHORT`: the node test with the shorter dependency chain: one fused multiply-add per
/// distance, p·inv − o·inv, with the per-ray addend o·inv moved past the exact product
/// in the safe direction (`padded_product`), so each distance has one rounding where the
/// sequential test has two or three; the far inflation folded into the reciprocal; the
/// min/max reduced as trees. Valid when no slab distance can be NaN and no addend
/// overflows (`short_test_applies`). Other rays, axis parallel ones for instance, take
/// the sequential test, which ignores NaN distances. On hitting primary rays the chain
/// per node is what the time goes to (no cache misses to hide it behind).
#[derive(Clone, Copy)]
struct Kern<const SHORT: bool>(Avx2);

/// True when the short node test applies to a ray: 1/d finite and normal, and
/// o·(1/d) finite even with the far inflation (so no addend is infinite before its
/// padding, and no distance NaN). It divides again rather than take `NodeRay`'s 1/d:
/// sharing that one division measured 45 more instructions per incoherent ray (the
/// traversal's code came out differently), for 3 fewer.
#[inline(always)]
pub(super) fn short_test_applies(r: &Ray) -> bool {
    let inv = glam::Vec3A::ONE / glam::Vec3A::from(r.d);
    let far = glam::Vec3A::from(r.o) * (inv * far_inflation());
    inv.abs().cmpge(glam::Vec3A::splat(f32::MIN_POSITIVE)).all()
        && inv.is_finite()
        && far.is_finite()
}

/// Per axis, o·m rounded up and rounded down: the rounded product moved by at least
/// one ulp each way (|p|·2⁻²² plus the smallest normal, for zero and subnormal
/// products), so the exact product lies between them. A plane's distance
/// p·m − addend in one fused multiply-add then errs only by its one rounding, and by the
/// addend's error in the safe direction (up for entry planes, down for exit planes).
#[inline(always)]
pub(super) fn product_bounds(o: [f32; 3], m: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let p = glam::Vec3A::from_array(o) * glam::Vec3A::from_array(m);
    let pad = p.abs() * (2.0f32).powi(-22) + glam::Vec3A::splat(f32::MIN_POSITIVE);
    ((p + pad).to_array(), (p - pad).to_array())
}

/// The ray's constants in broadcast form, built once: broadcasting them per node from
/// a struct just written on the stack stalled on store forwarding.
pub(super) struct AvxRay {
    o: [__m256; 3],
    inv: [__m256; 3],
    /// `inv` times the far inflation (the short test only).
    inv_far: [__m256; 3],
    /// o·inv rounded up and o·inv_far rounded down (the short test only): subtracted in
    /// one fused multiply-add, they move each distance the safe way.
    o_inv_near: [__m256; 3],
    o_inv_far: [__m256; 3],
    near: [usize; 3],
    far: [usize; 3],
    tmin: __m256,
    scale: __m256,
}

/// Watertight test: origin in sheared axis order and the shear constants.
pub(super) struct AvxLeafRay {
    ok: [__m256; 3],
    axes: [usize; 3],
    shear: [__m256; 3],
}

impl<const SHORT: bool> Kernel for Kern<SHORT> {
    type Ray = AvxRay;
    type LeafRay = AvxLeafRay;

    #[inline(always)]
    fn prepare(self, r: &NodeRay, tmin: f32) -> AvxRay {
        // SAFETY: the kernel holds the token, so the CPU has AVX2 and FMA.
        unsafe { prepare_avx2::<SHORT>(r, tmin) }
    }

    #[inline(always)]
    fn inv(self, r: &AvxRay) -> [f32; 3] {
        // SAFETY: as for `prepare`.
        unsafe { r.inv.map(|v| _mm256_cvtss_f32(v)) }
    }

    #[inline(always)]
    fn prepare_leaf(self, r: &Ray, inv: [f32; 3]) -> AvxLeafRay {
        // SAFETY: as for `prepare`.
        unsafe { prepare_leaf_avx2(r, inv) }
    }

    #[inline(always)]
    fn node(self, n: &Node, r: &AvxRay, tmax: f32) -> (u32, [f32; WIDTH]) {
        // SAFETY: as for `prepare`.
        unsafe { node_avx2::<SHORT>(n, r, tmax) }
    }

    #[inline(always)]
    fn leaf(
        self,
        p: &Packet,
        r: &AvxLeafRay,
        tmin: f32,
        tmax: f32,
        out: &mut LeafOut,
    ) -> (u32, u32) {
        // SAFETY: as for `prepare`.
        unsafe { leaf_avx2(p, r, tmin, tmax, out) }
    }

    #[inline(always)]
    fn spheres(self, g: &SphereLanes, r: &SphereRay) -> u32 {
        // SAFETY: as for `prepare`.
        unsafe { spheres_avx2(g, r) }
    }
}

/// The sphere filter on eight lanes (for tests that compare it with the plain lanes').
#[cfg(test)]
pub(super) fn spheres_may_meet(t: Avx2, g: &SphereLanes, r: &SphereRay) -> u32 {
    Kern::<false>(t).spheres(g, r)
}

#[target_feature(enable = "avx2,fma")]
#[inline]
fn prepare_avx2<const SHORT: bool>(r: &NodeRay, tmin: f32) -> AvxRay {
    // Element by element: arrays built with `map` went through the stack and were read
    // back wider than written (a store-forwarding stall per ray).
    let (o, inv) = (r.o, r.inv);
    // The short test's constants (unused, and left out by the optimiser, otherwise).
    let bcast = |v: [f32; 3]| {
        if SHORT {
            [
                _mm256_set1_ps(v[0]),
                _mm256_set1_ps(v[1]),
                _mm256_set1_ps(v[2]),
            ]
        } else {
            [_mm256_setzero_ps(); 3]
        }
    };
    let s = far_inflation();
    let inv_far = [inv[0] * s, inv[1] * s, inv[2] * s];
    AvxRay {
        o: [
            _mm256_set1_ps(o[0]),
            _mm256_set1_ps(o[1]),
            _mm256_set1_ps(o[2]),
        ],
        inv: [
            _mm256_set1_ps(inv[0]),
            _mm256_set1_ps(inv[1]),
            _mm256_set1_ps(inv[2]),
        ],
        inv_far: bcast(inv_far),
        o_inv_near: bcast(product_bounds(o, inv).0),
        o_inv_far: bcast(product_bounds(o, inv_far).1),
        near: r.near,
        far: r.far,
        tmin: _mm256_set1_ps(tmin),
        scale: _mm256_set1_ps(far_inflation()),
    }
}

/// The watertight constants of `RayPrecomp` (the same function builds both), from the
/// 1/d the node test already has. Out of line: inlined, LLVM hoisted the set-up before
/// the traversal loop, where it held registers across every node (cachegrind, bunny:
/// primary 619 -> 574 instructions per ray, incoherent 1692 -> 1642).
#[target_feature(enable = "avx2,fma")]
#[inline(never)]
fn prepare_leaf_avx2(r: &Ray, inv: [f32; 3]) -> AvxLeafRay {
    let ([kx, ky, kz], [sx, sy, sz]) =
        crate::geometry::ray::shear_constants(r.d, Vec3::from_array(inv));
    let o = r.o.to_array();
    AvxLeafRay {
        ok: [
            _mm256_set1_ps(o[kx]),
            _mm256_set1_ps(o[ky]),
            _mm256_set1_ps(o[kz]),
        ],
        axes: [kx, ky, kz],
        shear: [_mm256_set1_ps(sx), _mm256_set1_ps(sy), _mm256_set1_ps(sz)],
    }
}

/// Every query of a stream with the node test its ray can take, the loop inside the code
/// compiled for AVX2 so that the traversal inlines into it (see [`Bvh8::closest_each`]).
pub(super) fn each<'q, W: Walk, const TIMED: bool>(
    t: Avx2,
    walk: W,
    bvh: &Bvh8,
    n: usize,
    query: &impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
    out: &mut impl FnMut(usize, W::Answer),
    stack: &mut BvhStack,
) {
    // SAFETY: the token proves the CPU has AVX2 and FMA, which the functions are compiled for.
    match &bvh.flat {
        Some(flat) => unsafe { each_flat_compiled::<W, TIMED>(t, walk, bvh, flat, n, query, out) },
        None => unsafe { each_compiled::<W, TIMED>(t, walk, bvh, n, query, out, stack) },
    }
}

/// The stream on the flat search, in a function of its own: inlined beside the tree's
/// walk, it changed that walk's code (glass, 320 px: 2.9 % more instructions).
#[target_feature(enable = "avx2,fma")]
fn each_flat_compiled<'q, W: Walk, const TIMED: bool>(
    t: Avx2,
    walk: W,
    bvh: &Bvh8,
    flat: &Flat,
    n: usize,
    query: &impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
    out: &mut impl FnMut(usize, W::Answer),
) {
    for i in 0..n {
        let answer = match query(i) {
            Some((r, tmin, tmax)) if TIMED => {
                walk.flat(bvh, flat, Timed(Kern::<false>(t)), r, tmin, tmax)
            }
            Some((r, tmin, tmax)) => walk.flat(bvh, flat, Kern::<false>(t), r, tmin, tmax),
            None => walk.nothing(),
        };
        out(i, answer);
    }
}

#[target_feature(enable = "avx2,fma")]
fn each_compiled<'q, W: Walk, const TIMED: bool>(
    t: Avx2,
    walk: W,
    bvh: &Bvh8,
    n: usize,
    query: &impl Fn(usize) -> Option<(&'q Ray, f32, f32)>,
    out: &mut impl FnMut(usize, W::Answer),
    stack: &mut BvhStack,
) {
    for i in 0..n {
        let answer = match query(i) {
            Some((r, tmin, tmax)) if TIMED && short_test_applies(r) => {
                walk.walk(bvh, Timed(Kern::<true>(t)), r, tmin, tmax, stack)
            }
            Some((r, tmin, tmax)) if TIMED => {
                walk.walk(bvh, Timed(Kern::<false>(t)), r, tmin, tmax, stack)
            }
            Some((r, tmin, tmax)) if short_test_applies(r) => {
                walk.walk(bvh, Kern::<true>(t), r, tmin, tmax, stack)
            }
            Some((r, tmin, tmax)) => walk.walk(bvh, Kern::<false>(t), r, tmin, tmax, stack),
            None => walk.nothing(),
        };
        out(i, answer);
    }
}

#[inline(always)]
fn load8(a: &[f32; WIDTH]) -> __m256 {
    // SAFETY: `a` is a reference to eight f32, so the unaligned 32-byte load is in bounds.
    unsafe { _mm256_loadu_ps(a.as_ptr()) }
}

/// Forced inline, without a `target_feature` attribute, for the reason given at
/// `leaf_avx2` (with two traversal instantiations LLVM stopped inlining it).
///
/// # Safety
/// The CPU must have AVX2 (a kernel holding the token calls it), and for speed the caller
/// should be compiled with AVX2 enabled (the entry points above are).
#[inline(always)]
unsafe fn node_avx2<const SHORT: bool>(n: &Node, r: &AvxRay, tmax: f32) -> (u32, [f32; WIDTH]) {
    // SAFETY: the caller guarantees AVX2 (see above).
    unsafe {
        let tmax = _mm256_set1_ps(tmax);
        if SHORT {
            // No NaN here (see `Avx2`), so the reductions may be trees: two steps of latency
            // each instead of three, and one multiply fewer on the far side.
            macro_rules! slab {
                ($a:expr) => {{
                    let (near, far) = (&n.planes[r.near[$a]], &n.planes[r.far[$a]]);
                    (
                        _mm256_fmsub_ps(load8(near), r.inv[$a], r.o_inv_near[$a]),
                        _mm256_fmsub_ps(load8(far), r.inv_far[$a], r.o_inv_far[$a]),
                    )
                }};
            }
            let ((nx, fx), (ny, fy), (nz, fz)) = (slab!(0), slab!(1), slab!(2));
            let tn = _mm256_max_ps(_mm256_max_ps(nx, ny), _mm256_max_ps(nz, r.tmin));
            let tf = _mm256_min_ps(_mm256_min_ps(fx, fy), _mm256_min_ps(fz, tmax));
            let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
            let mut out = [0.0f32; WIDTH];
            // (`out` holds eight f32, the size of the unaligned store.)
            _mm256_storeu_ps(out.as_mut_ptr(), tn);
            return (mask, out);
        }
        let scale = r.scale;
        let mut tn = r.tmin;
        let mut tf = tmax;
        for a in 0..3 {
            let (near, far) = (&n.planes[r.near[a]], &n.planes[r.far[a]]);
            let (o, inv) = (r.o[a], r.inv[a]);
            let t0 = _mm256_mul_ps(_mm256_sub_ps(load8(near), o), inv);
            let t1 = _mm256_mul_ps(_mm256_mul_ps(_mm256_sub_ps(load8(far), o), inv), scale);
            // max/min return the second operand when the first is NaN, so a NaN distance
            // constrains nothing (same as the portable test).
            tn = _mm256_max_ps(t0, tn);
            tf = _mm256_min_ps(t1, tf);
        }
        let mask = _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(tn, tf)) as u32;
        let mut out = [0.0f32; WIDTH];
        // (`out` holds eight f32, the size of the unaligned store.)
        _mm256_storeu_ps(out.as_mut_ptr(), tn);
        (mask, out)
    }
}

/// The scalar watertight test on eight triangles at once, with the same operations in
/// the same order (no fused multiply-adds), so every value it compares is bit-identical
/// to the scalar test's.
///
/// One function of 140 lines because it is one pass over the eight lanes: split, its parts
/// would pass the lane vectors through memory.
///
/// No `target_feature` attribute: stable Rust cannot force such a function inline, and
/// LLVM judged this one too big to inline by itself (a call per leaf with the ray's
/// constants spilled around it). Forced inline into the AVX2 traversal, its intrinsics
/// inline there.
///
/// # Safety
/// The CPU must have AVX2 (a kernel holding the token calls it), and for speed the caller
/// should be compiled with AVX2 enabled (the entry points above are).
#[inline(always)]
unsafe fn leaf_avx2(
    p: &Packet,
    r: &AvxLeafRay,
    tmin: f32,
    tmax: f32,
    out: &mut LeafOut,
) -> (u32, u32) {
    // SAFETY: the caller guarantees AVX2 (see above).
    unsafe {
        let [kx, ky, kz] = r.axes;
        let [ox, oy, oz] = r.ok;
        let [sx, sy, sz] = r.shear;
        // A macro, not a closure: the closure was not inlined.
        macro_rules! vert {
            ($k:expr) => {{
                let x = _mm256_sub_ps(load8(&p.v[$k][kx]), ox);
                let y = _mm256_sub_ps(load8(&p.v[$k][ky]), oy);
                let z = _mm256_sub_ps(load8(&p.v[$k][kz]), oz);
                (
                    _mm256_add_ps(x, _mm256_mul_ps(sx, z)),
                    _mm256_add_ps(y, _mm256_mul_ps(sy, z)),
                    _mm256_mul_ps(z, sz),
                )
            }};
        }
        let tm = (_mm256_set1_ps(tmin), _mm256_set1_ps(tmax));
        watertight_lanes([vert!(0), vert!(1), vert!(2)], tm, out)
    }
}

/// Eight rays in lanes for [`leaf_rays_avx2`], one triangle at a time against all of
/// them: each lane's origin in its ray's sheared axis order, its shear constants, and its
/// axes as lane indices (to pick each triangle's coordinates in that order).
pub(super) struct RayLanes {
    ok: [__m256; 3],
    shear: [__m256; 3],
    axes: [__m256i; 3],
    tmin: __m256,
}

/// The lanes of up to eight rays (unused lanes repeat the first), with the constants
/// the single ray's leaf test builds (`flat::leaf_state`, `prepare_leaf_avx2`).
#[target_feature(enable = "avx2,fma")]
#[inline]
fn ray_lanes(rays: &[Ray], tmin: f32) -> RayLanes {
    let mut ok = [[0.0f32; WIDTH]; 3];
    let mut shear = [[0.0f32; WIDTH]; 3];
    let mut axes = [[0i32; WIDTH]; 3];
    for l in 0..WIDTH {
        let r = &rays[if l < rays.len() { l } else { 0 }];
        let (inv, _) = crate::geometry::ray::reciprocal_and_signs(r.d);
        let (k, sh) = crate::geometry::ray::shear_constants(r.d, inv);
        let o = r.o.to_array();
        for a in 0..3 {
            ok[a][l] = o[k[a]];
            shear[a][l] = sh[a];
            axes[a][l] = k[a] as i32;
        }
    }
    // SAFETY: each array holds eight 32-bit values, the size of the unaligned loads.
    let iload = |a: &[i32; WIDTH]| unsafe { _mm256_loadu_si256(a.as_ptr().cast()) };
    RayLanes {
        ok: ok.each_ref().map(load8),
        shear: shear.each_ref().map(load8),
        axes: axes.each_ref().map(iload),
        tmin: _mm256_set1_ps(tmin),
    }
}

/// The watertight test of triangle `lane` of `p` against the rays of `r` in lanes, each
/// ray's interval ending at its `tmax`: per ray the operations of [`leaf_avx2`] on that
/// triangle, so the same hits, t and barycentrics bit for bit (`out` per ray lane).
///
/// # Safety
/// As [`leaf_avx2`].
#[inline(always)]
unsafe fn leaf_rays_avx2(
    p: &Packet,
    lane: usize,
    r: &RayLanes,
    tmax: &[f32; WIDTH],
    out: &mut LeafOut,
) -> (u32, u32) {
    // SAFETY: the caller guarantees AVX2 (see above).
    unsafe {
        let [kx, ky, kz] = r.axes;
        let [ox, oy, oz] = r.ok;
        let [sx, sy, sz] = r.shear;
        macro_rules! vert {
            ($k:expr) => {{
                let v = &p.v[$k];
                let c = _mm256_setr_ps(v[0][lane], v[1][lane], v[2][lane], 0.0, 0.0, 0.0, 0.0, 0.0);
                let x = _mm256_sub_ps(_mm256_permutevar8x32_ps(c, kx), ox);
                let y = _mm256_sub_ps(_mm256_permutevar8x32_ps(c, ky), oy);
                let z = _mm256_sub_ps(_mm256_permutevar8x32_ps(c, kz), oz);
                (
                    _mm256_add_ps(x, _mm256_mul_ps(sx, z)),
                    _mm256_add_ps(y, _mm256_mul_ps(sy, z)),
                    _mm256_mul_ps(z, sz),
                )
            }};
        }
        watertight_lanes([vert!(0), vert!(1), vert!(2)], (r.tmin, load8(tmax)), out)
    }
}

/// The closest hits of up to eight rays in a scene small enough for the flat search, as
/// `Bvh8::closest` finds each (see `Bvh8::closest_flat_rays`).
pub(super) fn closest_flat_rays(
    t: Avx2,
    bvh: &Bvh8,
    flat: &Flat,
    rays: &[Ray],
    tmin: f32,
    tmax: f32,
    out: &mut [Option<super::Hit>],
) {
    // SAFETY: the token proves the CPU has AVX2 and FMA, which the function is compiled for.
    unsafe { closest_flat_rays_compiled(t, bvh, flat, rays, tmin, tmax, out) }
}

#[target_feature(enable = "avx2,fma")]
fn closest_flat_rays_compiled(
    t: Avx2,
    bvh: &Bvh8,
    flat: &Flat,
    rays: &[Ray],
    tmin: f32,
    tmax: f32,
    out: &mut [Option<super::Hit>],
) {
    let lanes = ray_lanes(rays, tmin);
    let k = Kern::<false>(t);
    bvh.closest_flat_rays(flat, k, rays, tmin, tmax, out, |p, lane, tmax, o| {
        // SAFETY: compiled for AVX2, which the token proves.
        unsafe { leaf_rays_avx2(p, lane, &lanes, tmax, o) }
    });
}

/// The rest of the watertight test on eight lanes (triangles or rays), from the three
/// vertices sheared into the ray's frame: edge functions, determinant, t, its range
/// (`tm`: tmin and tmax per lane) and the conservative t > δt bound, in the scalar test's
/// order.
///
/// # Safety
/// As [`leaf_avx2`].
#[inline(always)]
unsafe fn watertight_lanes(
    v: [(__m256, __m256, __m256); 3],
    (tmin, tmax): (__m256, __m256),
    out: &mut LeafOut,
) -> (u32, u32) {
    // SAFETY: the caller guarantees AVX2 (see above).
    unsafe {
        let [(p0x, p0y, p0z), (p1x, p1y, p1z), (p2x, p2y, p2z)] = v;
        let e0 = _mm256_sub_ps(_mm256_mul_ps(p1x, p2y), _mm256_mul_ps(p1y, p2x));
        let e1 = _mm256_sub_ps(_mm256_mul_ps(p2x, p0y), _mm256_mul_ps(p2y, p0x));
        let e2 = _mm256_sub_ps(_mm256_mul_ps(p0x, p1y), _mm256_mul_ps(p0y, p1x));
        let zero = _mm256_setzero_ps();
        let or3 = |a, b, c| _mm256_or_ps(_mm256_or_ps(a, b), c);
        // A zero edge function sends the scalar test to its f64 fallback: keep the lane.
        let any_zero = or3(
            _mm256_cmp_ps::<_CMP_EQ_OQ>(e0, zero),
            _mm256_cmp_ps::<_CMP_EQ_OQ>(e1, zero),
            _mm256_cmp_ps::<_CMP_EQ_OQ>(e2, zero),
        );
        let any_neg = or3(
            _mm256_cmp_ps::<_CMP_LT_OQ>(e0, zero),
            _mm256_cmp_ps::<_CMP_LT_OQ>(e1, zero),
            _mm256_cmp_ps::<_CMP_LT_OQ>(e2, zero),
        );
        let any_pos = or3(
            _mm256_cmp_ps::<_CMP_GT_OQ>(e0, zero),
            _mm256_cmp_ps::<_CMP_GT_OQ>(e1, zero),
            _mm256_cmp_ps::<_CMP_GT_OQ>(e2, zero),
        );
        let det = _mm256_add_ps(_mm256_add_ps(e0, e1), e2);
        let ts = _mm256_add_ps(
            _mm256_add_ps(_mm256_mul_ps(e0, p0z), _mm256_mul_ps(e1, p1z)),
            _mm256_mul_ps(e2, p2z),
        );
        let tdet = _mm256_mul_ps(tmax, det);
        let behind_or_beyond_neg = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(det, zero),
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(ts, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(ts, tdet),
            ),
        );
        let behind_or_beyond_pos = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GT_OQ>(det, zero),
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_LE_OQ>(ts, zero),
                _mm256_cmp_ps::<_CMP_GT_OQ>(ts, tdet),
            ),
        );
        // (A NaN det is rejected by the scalar test too; unused lanes are NaN.)
        let reject = or3(
            _mm256_and_ps(any_neg, any_pos),
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(det, zero),
                _mm256_cmp_ps::<_CMP_UNORD_Q>(det, det),
            ),
            _mm256_or_ps(behind_or_beyond_neg, behind_or_beyond_pos),
        );
        let scalar = _mm256_movemask_ps(any_zero) as u32;
        let keep = !(_mm256_movemask_ps(_mm256_or_ps(reject, any_zero)) as u32) & 0xFF;
        if keep == 0 {
            return (0, scalar);
        }
        // The rest of the scalar test: t, its range, and the conservative t > δt bound.
        let inv_det = _mm256_div_ps(_mm256_set1_ps(1.0), det);
        let t = _mm256_mul_ps(ts, inv_det);
        let abs = |v| _mm256_andnot_ps(_mm256_set1_ps(-0.0), v);
        let max3 = |a, b, c| _mm256_max_ps(_mm256_max_ps(abs(a), abs(b)), abs(c));
        let max_zt = max3(p0z, p1z, p2z);
        let max_xt = max3(p0x, p1x, p2x);
        let max_yt = max3(p0y, p1y, p2y);
        let (g2, g3, g5) = (
            _mm256_set1_ps(gamma(2)),
            _mm256_set1_ps(gamma(3)),
            _mm256_set1_ps(gamma(5)),
        );
        let delta_z = _mm256_mul_ps(g3, max_zt);
        let delta_x = _mm256_mul_ps(g5, _mm256_add_ps(max_xt, max_zt));
        let delta_y = _mm256_mul_ps(g5, _mm256_add_ps(max_yt, max_zt));
        let delta_e = _mm256_mul_ps(
            _mm256_set1_ps(2.0),
            _mm256_add_ps(
                _mm256_add_ps(
                    _mm256_mul_ps(_mm256_mul_ps(g2, max_xt), max_yt),
                    _mm256_mul_ps(delta_y, max_xt),
                ),
                _mm256_mul_ps(delta_x, max_yt),
            ),
        );
        let max_e = max3(e0, e1, e2);
        let delta_t = _mm256_mul_ps(
            _mm256_mul_ps(
                _mm256_set1_ps(3.0),
                _mm256_add_ps(
                    _mm256_add_ps(
                        _mm256_mul_ps(_mm256_mul_ps(g3, max_e), max_zt),
                        _mm256_mul_ps(delta_e, max_zt),
                    ),
                    _mm256_mul_ps(delta_z, max_e),
                ),
            ),
            abs(inv_det),
        );
        let miss = or3(
            _mm256_cmp_ps::<_CMP_NLT_UQ>(abs(det), _mm256_set1_ps(f32::INFINITY)),
            _mm256_or_ps(
                _mm256_cmp_ps::<_CMP_LT_OQ>(t, tmin),
                _mm256_cmp_ps::<_CMP_GE_OQ>(t, tmax),
            ),
            _mm256_cmp_ps::<_CMP_LE_OQ>(t, delta_t),
        );
        let hit = keep & !(_mm256_movemask_ps(miss) as u32);
        if hit != 0 {
            // (Each destination holds eight f32, the size of the unaligned store.)
            _mm256_storeu_ps(out.t.as_mut_ptr(), t);
            _mm256_storeu_ps(out.b[0].as_mut_ptr(), _mm256_mul_ps(e0, inv_det));
            _mm256_storeu_ps(out.b[1].as_mut_ptr(), _mm256_mul_ps(e1, inv_det));
            _mm256_storeu_ps(out.b[2].as_mut_ptr(), _mm256_mul_ps(e2, inv_det));
        }
        (hit, scalar)
    }
}

/// [`super::flat::may_meet_portable`] on eight lanes, with its operations in its order.
///
/// # Safety
/// The CPU must have AVX2 (a kernel holding the token calls it).
#[inline(always)]
unsafe fn spheres_avx2(g: &SphereLanes, r: &SphereRay) -> u32 {
    // SAFETY: the caller guarantees AVX2 (see above).
    unsafe {
        // Element by element: `map` over intrinsics went through an out-of-line call.
        let d = [
            _mm256_set1_ps(r.d[0]),
            _mm256_set1_ps(r.d[1]),
            _mm256_set1_ps(r.d[2]),
        ];
        let f = [
            _mm256_sub_ps(_mm256_set1_ps(r.o[0]), load8(&g.c[0])),
            _mm256_sub_ps(_mm256_set1_ps(r.o[1]), load8(&g.c[1])),
            _mm256_sub_ps(_mm256_set1_ps(r.o[2]), load8(&g.c[2])),
        ];
        let dot = |x: [__m256; 3], y: [__m256; 3]| {
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(x[0], y[0]), _mm256_mul_ps(x[1], y[1])),
                _mm256_mul_ps(x[2], y[2]),
            )
        };
        let sign = _mm256_set1_ps(-0.0);
        let t = _mm256_mul_ps(_mm256_xor_ps(dot(f, d), sign), _mm256_set1_ps(r.inv_a));
        let q = [
            _mm256_add_ps(f[0], _mm256_mul_ps(d[0], t)),
            _mm256_add_ps(f[1], _mm256_mul_ps(d[1], t)),
            _mm256_add_ps(f[2], _mm256_mul_ps(d[2], t)),
        ];
        let q2 = dot(q, q);
        let abs = |v: __m256| _mm256_andnot_ps(sign, v);
        let rad = load8(&g.r);
        let s = _mm256_add_ps(
            _mm256_add_ps(_mm256_add_ps(abs(f[0]), abs(f[1])), abs(f[2])),
            rad,
        );
        let m = _mm256_add_ps(
            _mm256_mul_ps(
                _mm256_add_ps(rad, _mm256_mul_ps(s, _mm256_set1_ps(FILTER_SLACK))),
                _mm256_set1_ps(FILTER_PAD),
            ),
            _mm256_set1_ps(FILTER_ABS),
        );
        let cull = _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(s, _mm256_set1_ps(FILTER_SCALE_MAX)),
            _mm256_cmp_ps::<_CMP_GT_OQ>(q2, _mm256_mul_ps(m, m)),
        );
        !(_mm256_movemask_ps(cull) as u32) & g.valid
    }
}
