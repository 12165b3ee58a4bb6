//! The diffuse light of a sphere light that nothing can block, integrated exactly instead
//! of sampled (`Render unblocked="exact"`).
//!
//! A sphere light is sampled on the disc through its centre facing the shaded point p
//! (see `LightShape::sampler`), uniformly by area. With the centre at distance D along the
//! unit axis a, and x a point of the disc (radius R, perpendicular to a), a sample's N·L is
//! n·(D·a + x) / √(D² + |x|²). Its n·x part is odd in x and the denominator even, so it
//! averages to 0; with ρ = |x|² uniform on [0, R²],
//!
//!   E[N·L] = (n·a)·D·(1/R²)·∫₀^{R²} (D² + ρ)^(−1/2) dρ = (n·a) · 2D / (√(D² + R²) + D).
//!
//! That is the expectation of every sample when all of them light p (both normals face
//! the whole disc), so the thesis's estimator (the mean of S samples) has it as its
//! expectation: only the noise goes, and the S samples need not be drawn.

use glam::Vec3;

/// The least cosine, over the disc, between a normal and the direction to the disc's
/// points (as a fraction of D) for the disc to count as wholly in front: far above the
/// rounding of the sampled test (which then never drops a sample), and samples that
/// close to the horizon add almost nothing.
const HORIZON_MARGIN: f32 = 1e-3;

/// E[N·L] over the sphere light (`center`, `radius`) seen from `p` with shading normal
/// `ns` and geometric normal `ng` (unit), when every point of its sampling disc lies in
/// front of both normals; None otherwise (or from inside the light), where the light is
/// sampled as usual.
#[inline]
pub fn sphere_mean_cosine(p: Vec3, ns: Vec3, ng: Vec3, center: Vec3, radius: f32) -> Option<f32> {
    let to = center - p;
    let d = to.length();
    if !(d > radius && d.is_finite()) {
        return None;
    }
    let a = to / d;
    // The least n·(D·a + x) over the disc is D·(n·a) − R·|n − (n·a)·a|.
    let in_front = |n: Vec3| {
        let c = n.dot(a);
        let across = (n.length_squared() - c * c).max(0.0).sqrt();
        c * d - radius * across > HORIZON_MARGIN * d
    };
    if !(in_front(ns) && in_front(ng)) {
        return None;
    }
    Some(ns.dot(a) * 2.0 * d / ((d * d + radius * radius).sqrt() + d))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::light_samples::{sample_one, SampleView};
    use crate::render::lights::LightShape;

    fn view(p: Vec3, n: Vec3) -> SampleView {
        SampleView {
            p,
            ns: n,
            ng: n,
            v: Vec3::Y,
            exponent: 1.0,
            specular: false,
        }
    }

    /// The closed form against the mean of the sampler's own N·L, within four standard
    /// errors of that mean (its spread measured from the same samples).
    #[test]
    fn the_closed_form_is_the_mean_of_the_sampled_cosine() {
        let mut next = crate::sampling::test_uniforms(11);
        let mut checked = 0;
        for trial in 0..40 {
            let center = Vec3::new(
                next() * 10.0 - 5.0,
                8.0 + next() * 20.0,
                next() * 10.0 - 5.0,
            );
            let radius = 0.5 + next() * 6.0;
            let p = Vec3::new(next() * 4.0 - 2.0, 0.0, next() * 4.0 - 2.0);
            let n = Vec3::new(next() - 0.5, 1.5, next() - 0.5).normalize();
            let Some(exact) = sphere_mean_cosine(p, n, n, center, radius) else {
                continue;
            };
            let sampler = LightShape::Sphere { center, radius }.sampler(p);
            let (mut sum, mut sum2, count) = (0.0f64, 0.0f64, 200_000);
            for _ in 0..count {
                let (_, ndl, _) = sample_one(&sampler, [next(), next()], &view(p, n))
                    .expect("a disc wholly in front lights p from every sample");
                sum += ndl as f64;
                sum2 += (ndl as f64).powi(2);
            }
            let mean = sum / count as f64;
            let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
            let err = (mean - exact as f64).abs();
            assert!(
                err <= 4.0 * sigma + 1e-6,
                "trial {trial}: {mean} vs {exact} (σ {sigma})"
            );
            checked += 1;
        }
        assert!(checked >= 30, "{checked} lights in front");
    }

    #[test]
    fn a_disc_across_either_horizon_or_around_the_point_is_sampled() {
        let c = Vec3::new(0.0, 10.0, 0.0);
        // Lit square on: the limit 2D/(√(D²+R²)+D) → 1 for a far light.
        let far = sphere_mean_cosine(Vec3::ZERO, Vec3::Y, Vec3::Y, c * 1e4, 1.0).unwrap();
        assert!((far - 1.0).abs() < 1e-6, "{far}");
        // The disc's rim dips below the shading normal's horizon.
        let tilted = Vec3::new(1.0, 0.1, 0.0).normalize();
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, tilted, Vec3::Y, c, 3.0),
            None
        );
        // The same with the geometric normal.
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, Vec3::Y, tilted, c, 3.0),
            None
        );
        // Behind the surface, and inside the light.
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, -Vec3::Y, -Vec3::Y, c, 3.0),
            None
        );
        assert_eq!(sphere_mean_cosine(c, Vec3::Y, Vec3::Y, c, 3.0), None);
        // Tilted but clear of the horizon: in front.
        let slight = Vec3::new(0.2, 1.0, 0.0).normalize();
        assert!(sphere_mean_cosine(Vec3::ZERO, slight, slight, c, 3.0).is_some());
    }
}
