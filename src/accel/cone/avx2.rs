//! The cone's box test on eight lanes at once, for CPUs with AVX2: `reach4`'s operations in
//! its order, so each lane's answer is the four-lane test's bit for bit (the occluder lists,
//! and the images, do not depend on which one ran). Every `unsafe` line of the cone is here;
//! the entry point takes the token that only AVX2 detection makes.

use super::LightCone;
use crate::accel::bvh::{Avx2, LANES};
use std::arch::x86_64::*;

/// `LightCone::reach4` on the eight boxes `lo[axis][l]`–`hi[axis][l]`.
#[inline]
pub(super) fn reach8(
    _t: Avx2,
    c: &LightCone,
    lo: &[[f32; LANES]; 3],
    hi: &[[f32; LANES]; 3],
) -> u32 {
    // SAFETY: the token proves the CPU has AVX2, which the function is compiled for.
    unsafe { boxes_compiled(c, lo, hi) }
}

/// `LightCone::reach_triangles4` on the eight triangles `v[vertex][axis][l]`.
#[inline]
pub(super) fn reach_triangles8(_t: Avx2, c: &LightCone, v: &[[[f32; LANES]; 3]; 3]) -> u32 {
    // SAFETY: as for `reach8`.
    unsafe { triangles_compiled(c, v) }
}

#[inline(always)]
fn load(x: &[f32; LANES]) -> __m256 {
    // SAFETY: `x` is eight f32, the size of the unaligned load.
    unsafe { _mm256_loadu_ps(x.as_ptr()) }
}

#[target_feature(enable = "avx2")]
fn boxes_compiled(c: &LightCone, lo: &[[f32; LANES]; 3], hi: &[[f32; LANES]; 3]) -> u32 {
    let lo = [load(&lo[0]), load(&lo[1]), load(&lo[2])];
    let hi = [load(&hi[0]), load(&hi[1]), load(&hi[2])];
    reach(c, lo, hi)
}

#[target_feature(enable = "avx2")]
fn triangles_compiled(c: &LightCone, v: &[[[f32; LANES]; 3]; 3]) -> u32 {
    // The min and max in `reach_triangles4`'s order.
    let (mut lo, mut hi) = ([_mm256_setzero_ps(); 3], [_mm256_setzero_ps(); 3]);
    for a in 0..3 {
        let (p, q, r) = (load(&v[0][a]), load(&v[1][a]), load(&v[2][a]));
        lo[a] = _mm256_min_ps(_mm256_min_ps(p, q), r);
        hi[a] = _mm256_max_ps(_mm256_max_ps(p, q), r);
    }
    reach(c, lo, hi)
}

/// Forced inline into the two entry points above, which are compiled for AVX2.
#[inline(always)]
fn reach(c: &LightCone, lo: [__m256; 3], hi: [__m256; 3]) -> u32 {
    // SAFETY: only called from functions compiled for AVX2 (see above).
    unsafe { reach_lanes(c, lo, hi) }
}

#[inline(always)]
unsafe fn reach_lanes(c: &LightCone, lo: [__m256; 3], hi: [__m256; 3]) -> u32 {
    let splat = _mm256_set1_ps;
    let mut ok = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
    for a in 0..3 {
        ok = _mm256_and_ps(
            ok,
            _mm256_and_ps(
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(hi[a], splat(c.hull.min[a])),
                    _mm256_cmp_ps::<_CMP_LE_OQ>(lo[a], splat(c.hull.max[a])),
                ),
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(hi[a], splat(c.behind_below[a])),
                    _mm256_cmp_ps::<_CMP_LE_OQ>(lo[a], splat(c.behind_above[a])),
                ),
            ),
        );
        if c.heading[a] != 0 {
            let apex = splat(c.apex[a]);
            let flat = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_EQ_OQ>(lo[a], apex),
                _mm256_cmp_ps::<_CMP_EQ_OQ>(hi[a], apex),
            );
            ok = _mm256_andnot_ps(flat, ok);
        }
    }
    let (mul, add, sub) = (_mm256_mul_ps, _mm256_add_ps, _mm256_sub_ps);
    let e = [sub(hi[0], lo[0]), sub(hi[1], lo[1]), sub(hi[2], lo[2])];
    let half = splat(0.5);
    let r = mul(
        _mm256_sqrt_ps(add(add(mul(e[0], e[0]), mul(e[1], e[1])), mul(e[2], e[2]))),
        half,
    );
    let v = [
        sub(mul(add(lo[0], hi[0]), half), splat(c.apex[0])),
        sub(mul(add(lo[1], hi[1]), half), splat(c.apex[1])),
        sub(mul(add(lo[2], hi[2]), half), splat(c.apex[2])),
    ];
    let sign = splat(-0.0);
    let abs = |x: __m256| _mm256_andnot_ps(sign, x);
    let l1 = add(add(add(abs(v[0]), abs(v[1])), abs(v[2])), r);
    let r = add(add(r, mul(l1, splat(super::SLACK))), splat(1e-30));
    let t = add(
        add(mul(v[0], splat(c.axis.x)), mul(v[1], splat(c.axis.y))),
        mul(v[2], splat(c.axis.z)),
    );
    let len2 = add(add(mul(v[0], v[0]), mul(v[1], v[1])), mul(v[2], v[2]));
    let rhs = add(r, mul(t, splat(c.sin)));
    let perp2 = _mm256_max_ps(sub(len2, mul(t, t)), _mm256_setzero_ps());
    let off_cone = _mm256_or_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(rhs, _mm256_setzero_ps()),
        _mm256_cmp_ps::<_CMP_GT_OQ>(mul(perp2, splat(c.cos2)), mul(rhs, rhs)),
    );
    let holds_apex = _mm256_cmp_ps::<_CMP_LE_OQ>(len2, mul(r, r));
    let near = _mm256_cmp_ps::<_CMP_LE_OQ>(t, add(r, splat(c.reach)));
    let pass = _mm256_and_ps(
        _mm256_and_ps(ok, near),
        _mm256_or_ps(
            holds_apex,
            _mm256_andnot_ps(off_cone, _mm256_castsi256_ps(_mm256_set1_epi32(-1))),
        ),
    );
    _mm256_movemask_ps(pass) as u32
}
