//! Maps from the unit square to what the effects sample: lens disc, light disc and
//! rectangle, glossy lobe offsets and the trapezoid shutter (thesis 3.1).

use glam::{Vec3, Vec4};

/// sin and cos of |x| ≤ π/4 by the Cephes single-precision polynomials (error ≈ 1e-7),
/// several times cheaper than libm's range-reducing sincosf.
#[inline]
pub fn sincos_quarter(x: f32) -> (f32, f32) {
    let z = x * x;
    let s = x + x * z * (-1.666_665_5e-1 + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = 1.0 - 0.5 * z + z * z * (4.166_664_6e-2 + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (s, c)
}

/// `sincos_quarter` of four values in lanes, with the same operations in the same order,
/// so each lane is bit-identical to the scalar.
#[inline]
pub fn sincos_quarter4(x: Vec4) -> (Vec4, Vec4) {
    let z = x * x;
    let s = x + x * z * (Vec4::splat(-1.666_665_5e-1) + z * (8.332_161e-3 + z * -1.951_529_6e-4));
    let c = (Vec4::ONE - z * 0.5)
        + z * z * (Vec4::splat(4.166_664_6e-2) + z * (-1.388_731_6e-3 + z * 2.443_315_7e-5));
    (s, c)
}

/// `concentric_disc` of four points in lanes (`u0`, `u1` their coordinates), both branches
/// computed and selected, each lane bit-identical to the scalar.
#[inline]
pub fn concentric_disc4(u0: Vec4, u1: Vec4) -> (Vec4, Vec4) {
    let a = u0 * 2.0 - Vec4::ONE;
    let b = u1 * 2.0 - Vec4::ONE;
    let centre = a.cmpeq(Vec4::ZERO) & b.cmpeq(Vec4::ZERO);
    let by_a = a.abs().cmpgt(b.abs());
    let ratio = Vec4::select(by_a, b / a, a / b);
    let (s, c) = sincos_quarter4(ratio * std::f32::consts::FRAC_PI_4);
    let x = Vec4::select(by_a, a * c, b * s);
    let y = Vec4::select(by_a, a * s, b * c);
    (
        Vec4::select(centre, Vec4::ZERO, x),
        Vec4::select(centre, Vec4::ZERO, y),
    )
}

/// `concentric_disc` of each point of `u` into `out` (up to 8), four at a time in lanes
/// where there are more than one: the same bits as one by one.
#[inline]
pub fn concentric_discs(u: &[[f32; 2]], out: &mut [[f32; 2]; 8]) {
    let n = u.len().min(8);
    if n == 1 {
        out[0] = concentric_disc(u[0]);
        return;
    }
    for h in 0..n.div_ceil(4) {
        // Lanes past the end take the centre (their results are not read).
        let at = |l: usize, axis: usize| u.get(4 * h + l).map_or(0.5, |p| p[axis]);
        let (x, y) = concentric_disc4(
            Vec4::from_array([0, 1, 2, 3].map(|l| at(l, 0))),
            Vec4::from_array([0, 1, 2, 3].map(|l| at(l, 1))),
        );
        for l in 0..4 {
            out[4 * h + l] = [x[l], y[l]];
        }
    }
}

/// Uniform point on the unit disc (Shirley–Chiu concentric map: keeps strata compact).
#[inline]
pub fn concentric_disc(u: [f32; 2]) -> [f32; 2] {
    let a = 2.0 * u[0] - 1.0;
    let b = 2.0 * u[1] - 1.0;
    if a == 0.0 && b == 0.0 {
        return [0.0, 0.0];
    }
    if a.abs() > b.abs() {
        // φ = π/4 · b/a
        let (s, c) = sincos_quarter(std::f32::consts::FRAC_PI_4 * (b / a));
        [a * c, a * s]
    } else {
        // φ = π/2 − π/4 · a/b: cos φ = sin θ, sin φ = cos θ with θ = π/4 · a/b.
        let (s, c) = sincos_quarter(std::f32::consts::FRAC_PI_4 * (a / b));
        [b * s, b * c]
    }
}

/// Two unit vectors perpendicular to unit `n` and to each other (Duff et al. 2017).
#[inline]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        Vec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// The trapezoid shutter of thesis 3.1.3 over `[open, close]`: the weight ramps up over
/// the first `ramp` fraction, stays 1, and ramps down over the last `ramp` fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShutterCurve {
    pub open: f32,
    pub close: f32,
    pub ramp: f32,
}

impl ShutterCurve {
    /// Unnormalised weight at time `t`.
    pub fn weight(&self, t: f32) -> f32 {
        let len = self.close - self.open;
        let x = (t - self.open) / len;
        if !(0.0..=1.0).contains(&x) {
            return 0.0;
        }
        let r = self.ramp;
        if r <= 0.0 {
            1.0
        } else if x < r {
            x / r
        } else if x > 1.0 - r {
            (1.0 - x) / r
        } else {
            1.0
        }
    }

    /// Time with density ∝ weight, by inverting the trapezoid's CDF (the thesis draws the
    /// same density by rejection; the inverse keeps the sampler's stratification).
    pub fn sample(&self, u: f32) -> f32 {
        let r = self.ramp as f64;
        let u = u as f64;
        let x = if r <= 0.0 {
            u
        } else {
            let a = u * (1.0 - r);
            if a < 0.5 * r {
                (2.0 * r * a).sqrt()
            } else if a < 1.0 - 1.5 * r {
                a + 0.5 * r
            } else {
                1.0 - (2.0 * r * ((1.0 - r) - a).max(0.0)).sqrt()
            }
        };
        let t = self.open as f64 + (self.close - self.open) as f64 * x;
        (t as f32).clamp(self.open, self.close)
    }

    /// Fraction of the total shutter weight that falls in `[a, b]` (for tests and the mask).
    pub fn weight_between(&self, a: f32, b: f32) -> f64 {
        // Integrate the piecewise-linear weight exactly with enough midpoint steps per piece.
        let n = 20000;
        let (lo, hi) = (a.max(self.open) as f64, b.min(self.close) as f64);
        if hi <= lo {
            return 0.0;
        }
        let total = (self.close - self.open) as f64 * (1.0 - self.ramp as f64);
        let h = (hi - lo) / n as f64;
        let s: f64 = (0..n)
            .map(|k| self.weight((lo + (k as f64 + 0.5) * h) as f32) as f64)
            .sum();
        s * h / total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_disc_in_lanes_is_the_scalar_disc_bit_for_bit() {
        let mut u = Vec::new();
        let mut h = 0x9e37_79b9_7f4a_7c15u64;
        for _ in 0..20_000 {
            h = h
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            u.push([
                (h >> 40) as f32 / (1u64 << 24) as f32,
                (h & 0xff_ffff) as f32 / (1u64 << 24) as f32,
            ]);
        }
        // The centre, the diagonals, the edges.
        u.extend([
            [0.5, 0.5],
            [0.25, 0.25],
            [0.75, 0.25],
            [0.0, 0.0],
            [0.5, 0.0],
            [0.0, 0.999],
        ]);
        for q in u.chunks(4).filter(|q| q.len() == 4) {
            let (x, y) = concentric_disc4(
                Vec4::from_array([0, 1, 2, 3].map(|l| q[l][0])),
                Vec4::from_array([0, 1, 2, 3].map(|l| q[l][1])),
            );
            for l in 0..4 {
                let [sx, sy] = concentric_disc(q[l]);
                assert_eq!(
                    (x[l].to_bits(), y[l].to_bits()),
                    (sx.to_bits(), sy.to_bits()),
                    "{:?}",
                    q[l]
                );
            }
        }
    }

    #[test]
    fn discs_of_a_batch_are_each_points_disc_bit_for_bit() {
        let mut next = crate::sampling::test_uniforms(3);
        for trial in 0..2000 {
            let n = 1 + trial % 8;
            let u: Vec<[f32; 2]> = (0..n).map(|_| [next(), next()]).collect();
            let mut out = [[f32::NAN; 2]; 8];
            concentric_discs(&u, &mut out);
            for (p, got) in u.iter().zip(&out) {
                let want = concentric_disc(*p);
                assert_eq!(
                    got.map(f32::to_bits),
                    want.map(f32::to_bits),
                    "{p:?} of {n}"
                );
            }
        }
    }

    #[test]
    fn concentric_disc_stays_in_the_disc_and_maps_the_centre() {
        assert_eq!(concentric_disc([0.5, 0.5]), [0.0, 0.0]);
        for i in 0..=20 {
            for j in 0..=20 {
                let p = concentric_disc([i as f32 / 20.0, j as f32 / 20.0]);
                assert!(p[0] * p[0] + p[1] * p[1] <= 1.0 + 1e-6);
            }
        }
    }

    #[test]
    fn quarter_sincos_matches_libm() {
        for i in -1000..=1000 {
            let x = std::f32::consts::FRAC_PI_4 * i as f32 / 1000.0;
            let (s, c) = sincos_quarter(x);
            assert!((s as f64 - (x as f64).sin()).abs() < 2e-7, "{x}");
            assert!((c as f64 - (x as f64).cos()).abs() < 2e-7, "{x}");
        }
    }

    #[test]
    fn concentric_disc_follows_shirley_chiu() {
        // r = max(|a|, |b|) and φ = π/4·b/a (or π/2 − π/4·a/b): the area-preserving map.
        for i in 0..64 {
            for j in 0..64 {
                let u = [(i as f32 + 0.37) / 64.0, (j as f32 + 0.61) / 64.0];
                let (a, b) = (2.0 * u[0] as f64 - 1.0, 2.0 * u[1] as f64 - 1.0);
                let [x, y] = concentric_disc(u);
                let (r, phi) = if a.abs() > b.abs() {
                    (a, std::f64::consts::FRAC_PI_4 * b / a)
                } else {
                    (
                        b,
                        std::f64::consts::FRAC_PI_2 - std::f64::consts::FRAC_PI_4 * a / b,
                    )
                };
                assert!((x as f64 - r * phi.cos()).abs() < 1e-6);
                assert!((y as f64 - r * phi.sin()).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(1.0, 2.0, -3.0).normalize(),
        ] {
            let (a, b) = orthonormal_basis(n);
            assert!(a.dot(n).abs() < 1e-6 && b.dot(n).abs() < 1e-6 && a.dot(b).abs() < 1e-6);
            assert!((a.length() - 1.0).abs() < 1e-6 && (b.length() - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn shutter_sample_is_monotone_and_inside() {
        let s = ShutterCurve {
            open: 0.2,
            close: 1.4,
            ramp: 0.25,
        };
        let mut prev = s.open;
        for i in 0..1000 {
            let t = s.sample(i as f32 / 1000.0);
            assert!(t >= prev && t <= s.close);
            prev = t;
        }
        let b = ShutterCurve {
            open: 0.0,
            close: 1.0,
            ramp: 0.0,
        };
        assert!((b.sample(0.3) - 0.3).abs() < 1e-6);
    }
}
