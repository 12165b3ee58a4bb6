//! Floating-point robustness in one place: error bounds, next-up/next-down, ray-origin
//! offsets and NaN-aware min/max (pbrt-v4 §6.8; Woop et al. 2013; Ize 2013). No other
//! module may use a raw epsilon.

use glam::Vec3;

/// Unit roundoff of f32 (half an ulp of 1.0).
pub const MACHINE_EPSILON: f32 = f32::EPSILON * 0.5;

/// γ(n) = nε/(1−nε): bound on the relative error of n chained f32 operations.
#[inline]
pub fn gamma(n: i32) -> f32 {
    let ne = n as f32 * MACHINE_EPSILON;
    ne / (1.0 - ne)
}

/// The factor a slab test's far distance is multiplied by so that no box a ray touches is
/// missed (Ize 2013). A near distance (p − o)·(1/d) carries three roundings; a far one
/// also that of this product (or of 1/d times the factor, when it is folded into the
/// reciprocal): four. The factor must reach (1 + u)³ / (1 − u)⁴ ≈ 1 + 7u, so pbrt's
/// 1 + 2γ(3) = 1 + 6u falls an ulp short; 1 + 2γ(4) rounds to 1 + 8u.
#[inline]
pub fn far_inflation() -> f32 {
    1.0 + 2.0 * gamma(4)
}

/// Smallest f32 strictly greater than `v` (identity on +inf and NaN).
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    if v.is_infinite() && v > 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == -0.0 { 0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v >= 0.0 { bits + 1 } else { bits - 1 };
    f32::from_bits(bits)
}

/// Largest f32 strictly smaller than `v` (identity on -inf and NaN).
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    if v.is_infinite() && v < 0.0 || v.is_nan() {
        return v;
    }
    let v = if v == 0.0 { -0.0 } else { v };
    let bits = v.to_bits();
    let bits = if v > 0.0 { bits - 1 } else { bits + 1 };
    f32::from_bits(bits)
}

/// min that ignores neither operand's NaN silently: returns `b` only when `b < a`.
/// Used in slab updates so that a NaN candidate leaves the interval unchanged.
#[inline]
pub fn min_keep(a: f32, b: f32) -> f32 {
    if b < a {
        b
    } else {
        a
    }
}

/// max counterpart of [`min_keep`].
#[inline]
pub fn max_keep(a: f32, b: f32) -> f32 {
    if b > a {
        b
    } else {
        a
    }
}

/// Moves `p` (with absolute error bound `err` per axis) off its surface (geometric normal
/// `n`) to the side that `w` points to, far enough that a ray from the result cannot hit the
/// same surface again (pbrt-v4 `OffsetRayOrigin`). Every component is then stepped one
/// more float away from `p`, so the result is strictly on the `w` side.
#[inline]
pub fn offset_ray_origin(p: Vec3, err: Vec3, n: Vec3, w: Vec3) -> Vec3 {
    let d = n.abs().dot(err);
    let mut offset = n * d;
    if w.dot(n) < 0.0 {
        offset = -offset;
    }
    let mut po = p + offset;
    for i in 0..3 {
        if offset[i] > 0.0 {
            po[i] = next_float_up(po[i]);
        } else if offset[i] < 0.0 {
            po[i] = next_float_down(po[i]);
        }
    }
    po
}

/// Largest absolute component, treating NaN as 0 (an error bound is never NaN).
#[inline]
pub fn max_abs_component(v: Vec3) -> f32 {
    let a = v.abs();
    max_keep(max_keep(max_keep(0.0, a.x), a.y), a.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_is_slightly_more_than_n_epsilon() {
        assert!(gamma(1) > MACHINE_EPSILON);
        assert!(gamma(3) < 3.0 * MACHINE_EPSILON * 1.0001);
        assert_eq!(gamma(0), 0.0);
    }

    #[test]
    fn far_inflation_covers_three_near_and_four_far_roundings() {
        let u = f64::from(MACHINE_EPSILON);
        let need = (1.0 + u).powi(3) / (1.0 - u).powi(4);
        assert!(f64::from(far_inflation()) >= need);
        // The bound pbrt uses would not.
        assert!(f64::from(1.0 + 2.0 * gamma(3)) < need);
    }

    #[test]
    fn next_float_steps_one_ulp_and_crosses_zero() {
        assert!(next_float_up(1.0) > 1.0);
        assert_eq!(next_float_up(1.0) - 1.0, f32::EPSILON);
        assert!(next_float_down(1.0) < 1.0);
        assert_eq!(next_float_up(-0.0), f32::from_bits(1));
        assert_eq!(next_float_up(0.0), f32::from_bits(1));
        assert_eq!(next_float_down(0.0), -f32::from_bits(1));
        assert_eq!(next_float_up(f32::INFINITY), f32::INFINITY);
        assert_eq!(next_float_down(f32::NEG_INFINITY), f32::NEG_INFINITY);
        assert_eq!(next_float_up(-f32::from_bits(1)), -0.0);
    }

    #[test]
    fn nan_aware_min_max_keep_the_interval() {
        assert_eq!(min_keep(5.0, f32::NAN), 5.0);
        assert_eq!(max_keep(5.0, f32::NAN), 5.0);
        assert_eq!(min_keep(5.0, 3.0), 3.0);
        assert_eq!(max_keep(5.0, 7.0), 7.0);
    }

    #[test]
    fn offset_lands_strictly_on_the_side_of_w() {
        // Magnitude sweep from 1e-30 to 1e30 with several normals (Falcor ComputeRayOrigin).
        let normals = [
            Vec3::new(1.0, 2.0, 3.0).normalize(),
            Vec3::new(-0.3, 0.9, -0.1).normalize(),
            Vec3::Z,
            Vec3::new(0.0, -1.0, 0.0),
        ];
        let mut e = -30i32;
        while e <= 30 {
            let s = 10f32.powi(e);
            for n in normals {
                let p = Vec3::new(0.7, -0.2, 0.4) * s;
                let err = p.abs() * gamma(7);
                for w in [n, -n] {
                    let o = offset_ray_origin(p, err, n, w);
                    let side = ((o - p).as_dvec3()).dot(n.as_dvec3()) * w.dot(n).signum() as f64;
                    assert!(side > 0.0, "s={s} n={n} w={w}");
                }
            }
            e += 2;
        }
    }
}
