//! A light's samples seen from one shading point, eight at a time in SIMD lanes: the point
//! on the light, N·L, whether it can light the point at all, and the Phong lobe's power.
//! Every lane computes what the one-sample formulas compute, with the same operations in
//! the same order, so images do not depend on the batching (the integrator accumulates the
//! samples one by one, in order).

use super::lights::LightSampler;
use super::surface::phong_power;
use glam::{Vec3, Vec4};

/// Samples per batch.
pub const BATCH: usize = 8;

/// What the shading of one point needs from its light samples.
#[derive(Clone, Copy, Debug)]
pub struct SampleView {
    /// The shaded point, its shading and geometric normals, the unit direction to the
    /// viewer; the Phong exponent, and whether the lobe is wanted at all.
    pub p: Vec3,
    pub ns: Vec3,
    pub ng: Vec3,
    pub v: Vec3,
    pub exponent: f32,
    pub specular: bool,
}

/// Up to [`BATCH`] samples of one light.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleBatch {
    /// The points on the light, one array per axis (see [`SampleBatch::point`]).
    pub axis: [[f32; BATCH]; 3],
    pub ndl: [f32; BATCH],
    /// (max(R·V, 0))^exponent, with R the mirrored direction to the light (0 when the
    /// lobe is not wanted).
    pub lobe: [f32; BATCH],
    /// Bit k set when sample k lies on the lit side of both normals (N·L > 0, Ng·L > 0)
    /// with a finite direction: only those are cast.
    pub valid: u32,
}

impl SampleBatch {
    /// Sample `k`'s point on the light.
    #[inline]
    pub fn point(&self, k: usize) -> Vec3 {
        Vec3::new(self.axis[0][k], self.axis[1][k], self.axis[2][k])
    }

    /// The samples of unit-square points `(u[0][k], u[1][k])`, k < `n`, on `light` as seen
    /// by `view`.
    #[inline]
    pub fn fill(
        &mut self,
        light: &LightSampler,
        u: &[[f32; BATCH]; 2],
        n: usize,
        view: &SampleView,
    ) {
        self.valid = 0;
        if n == 1 {
            // One sample (the ninth of nine, say): the scalar formulas, which every lane
            // reproduces, cost less than a half of four lanes. One that cannot light the
            // point takes the lanes, which give its terms too.
            if let Some((lp, ndl, lobe)) = sample_one(light, [u[0][0], u[1][0]], view) {
                for a in 0..3 {
                    self.axis[a][0] = lp[a];
                }
                (self.ndl[0], self.lobe[0], self.valid) = (ndl, lobe, 1);
                return;
            }
        }
        // Only the halves that hold samples.
        for h in 0..n.div_ceil(4).min(BATCH / 4) {
            let lanes = |c: &[f32; BATCH]| Vec4::from_slice(&c[4 * h..4 * h + 4]);
            let point = light.points4(lanes(&u[0]), lanes(&u[1]));
            let d = [0, 1, 2].map(|a| point[a] - view.p[a]);
            // Vec3::normalize: d · (1 / sqrt(d·d)), the dot product summed x, y, then z.
            let inv = Vec4::ONE / (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let l = d.map(|x| x * inv);
            let dot = |n: Vec3, w: &[Vec4; 3]| w[0] * n.x + w[1] * n.y + w[2] * n.z;
            let ndl = dot(view.ns, &l);
            let finite = l[0].is_finite_mask() & l[1].is_finite_mask() & l[2].is_finite_mask();
            let lit = ndl.cmpgt(Vec4::ZERO) & dot(view.ng, &l).cmpgt(Vec4::ZERO) & finite;
            let lobe = if view.specular {
                let twice = ndl * 2.0;
                let r = [0, 1, 2].map(|a| twice * view.ns[a] - l[a]);
                let rv = (r[0] * view.v.x + r[1] * view.v.y + r[2] * view.v.z).max(Vec4::ZERO);
                phong_power4(rv, view.exponent)
            } else {
                Vec4::ZERO
            };
            self.valid |= lit.bitmask() << (4 * h);
            let at = 4 * h..4 * h + 4;
            for (a, p) in point.iter().enumerate() {
                self.axis[a][at.clone()].copy_from_slice(&p.to_array());
            }
            self.ndl[at.clone()].copy_from_slice(&ndl.to_array());
            self.lobe[at].copy_from_slice(&lobe.to_array());
        }
        self.valid &= (1u32 << n) - 1;
    }
}

/// One sample by the scalar formulas, which every lane of [`SampleBatch::fill`]
/// reproduces: (point, N·L, lobe) when it can light the point (cheaper than a batch for a
/// light cast by one ray).
#[inline]
pub fn sample_one(
    light: &LightSampler,
    u: [f32; 2],
    view: &SampleView,
) -> Option<(Vec3, f32, f32)> {
    sample_at(light.point(u), view)
}

/// [`sample_one`] at the light point `lp`.
#[inline]
pub fn sample_at(lp: Vec3, view: &SampleView) -> Option<(Vec3, f32, f32)> {
    let l = (lp - view.p).normalize();
    let ndl = view.ns.dot(l);
    if !(ndl > 0.0 && view.ng.dot(l) > 0.0 && l.is_finite()) {
        return None;
    }
    let lobe = if view.specular {
        let r = view.ns * (2.0 * ndl) - l;
        phong_power(r.dot(view.v).max(0.0), view.exponent)
    } else {
        0.0
    };
    Some((lp, ndl, lobe))
}

/// `phong_power` of four values: x^e by the squarings `f32::powi` makes (compiler-builtins'
/// loop, so each lane is bit-identical to it) when e is a whole number up to 4096, else
/// `powf` lane by lane.
#[inline]
pub fn phong_power4(x: Vec4, e: f32) -> Vec4 {
    if e.fract() == 0.0 && (0.0..=4096.0).contains(&e) {
        let mut n = e as u32;
        let (mut base, mut acc) = (x, Vec4::ONE);
        loop {
            if n & 1 != 0 {
                acc *= base;
            }
            n >>= 1;
            if n == 0 {
                break;
            }
            base *= base;
        }
        acc
    } else {
        Vec4::from_array(x.to_array().map(|v| v.powf(e)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::lights::LightShape;

    #[test]
    fn phong_power_in_lanes_is_powi_bit_for_bit() {
        for e in [0.0, 1.0, 2.0, 7.0, 40.0, 64.0, 80.0, 1000.0, 4096.0, 12.5] {
            for i in 0..2000 {
                let x = i as f32 / 1999.0;
                let got = phong_power4(Vec4::splat(x), e)[0];
                assert_eq!(got.to_bits(), phong_power(x, e).to_bits(), "{x}^{e}");
            }
        }
    }

    #[test]
    fn a_batch_is_the_one_sample_formulas_bit_for_bit() {
        let shapes = [
            LightShape::Sphere {
                center: Vec3::new(3.0, 40.0, -7.0),
                radius: 6.0,
            },
            LightShape::Rect {
                a: Vec3::new(-5.0, 30.0, -5.0),
                ab: Vec3::new(10.0, 0.0, 0.0),
                ad: Vec3::new(0.0, 1.0, 10.0),
            },
        ];
        let mut next = crate::sampling::test_uniforms(7);
        let mut lit = 0;
        for shape in shapes {
            for trial in 0..500 {
                let p = Vec3::new(next() * 20.0 - 10.0, next() * 2.0, next() * 20.0 - 10.0);
                let ns = Vec3::new(next() - 0.5, 1.0, next() - 0.5).normalize();
                let ng = Vec3::new(next() - 0.5, 1.0, next() - 0.5).normalize();
                let v = Vec3::new(next() - 0.5, next(), -1.0).normalize();
                let view = SampleView {
                    p,
                    ns,
                    ng,
                    v,
                    exponent: 40.0,
                    specular: true,
                };
                let sampler = shape.sampler(p);
                let u = [0; BATCH].map(|_| [next(), next()]);
                let mut batch = SampleBatch::default();
                // Every count: one half of the lanes or both.
                let n = 1 + trial % BATCH;
                batch.fill(&sampler, &[u.map(|p| p[0]), u.map(|p| p[1])], n, &view);
                assert_eq!(batch.valid >> n, 0, "lanes past n are never valid");
                for (k, &uk) in u.iter().enumerate().take(n) {
                    let lp = sampler.point(uk);
                    let l = (lp - p).normalize();
                    let ndl = ns.dot(l);
                    let valid = ndl > 0.0 && ng.dot(l) > 0.0 && l.is_finite();
                    assert_eq!(batch.valid >> k & 1 == 1, valid);
                    assert_eq!(
                        batch.point(k).to_array().map(f32::to_bits),
                        lp.to_array().map(f32::to_bits)
                    );
                    assert_eq!(batch.ndl[k].to_bits(), ndl.to_bits());
                    let r = ns * (2.0 * ndl) - l;
                    let lobe = phong_power(r.dot(v).max(0.0), 40.0);
                    assert_eq!(batch.lobe[k].to_bits(), lobe.to_bits(), "{k}");
                    let one = sample_one(&sampler, uk, &view);
                    let bits = |(p, n, l): (Vec3, f32, f32)| {
                        (p.to_array().map(f32::to_bits), n.to_bits(), l.to_bits())
                    };
                    assert_eq!(one.map(bits), valid.then_some(bits((lp, ndl, lobe))));
                    lit += valid as u32;
                }
            }
        }
        assert!(lit > 800, "{lit} lit samples");
    }
}
