//! How far an image is from a reference: RMSE, relative RMSE and PSNR over all pixels and
//! channels of the linear images, and the split of an error into bias and noise.

use super::Film;

/// The error of an image against a reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Root mean square over pixels and channels of (image − reference).
    pub rmse: f64,
    /// `rmse` over the reference's mean over pixels and channels.
    pub relative_rmse: f64,
    /// 10·log10(1 / MSE): a peak of 1, the white of the 8-bit output; infinite for equal
    /// images.
    pub psnr: f64,
}

impl Comparison {
    /// From a mean squared error (per channel) and the reference's mean.
    pub fn from_mse(mse: f64, reference_mean: f64) -> Comparison {
        let mse = mse.max(0.0);
        let rmse = mse.sqrt();
        Comparison {
            rmse,
            relative_rmse: if reference_mean > 0.0 {
                rmse / reference_mean
            } else {
                f64::INFINITY
            },
            psnr: -10.0 * mse.log10(),
        }
    }
}

/// Mean over pixels and channels.
pub fn mean(film: &Film) -> f64 {
    let n = (film.pixels.len() * 3).max(1) as f64;
    film.pixels
        .iter()
        .map(|p| p.mean.x as f64 + p.mean.y as f64 + p.mean.z as f64)
        .sum::<f64>()
        / n
}

/// Mean over pixels and channels of (a − b)²; the films must be of one size.
pub fn mse(a: &Film, b: &Film) -> f64 {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "films of different sizes"
    );
    let n = (a.pixels.len() * 3).max(1) as f64;
    a.pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| (p.mean - q.mean).as_dvec3().length_squared())
        .sum::<f64>()
        / n
}

/// `image` against `reference`, the reference's own noise taken out: for independent
/// renders E[(x − r)²] = E[(x − truth)²] + Var r, so `reference_variance` (the mean over
/// pixels and channels of the variance of the reference's pixel means) is subtracted.
pub fn compare(image: &Film, reference: &Film, reference_variance: f64) -> Comparison {
    Comparison::from_mse(mse(image, reference) - reference_variance, mean(reference))
}

/// Bias and noise of a technique from two renders with independent seeds, `a` and `b`:
/// E[(a − b)²] = 2σ² gives the noise σ of one render, and the mean of the two, off the
/// truth by bias + noise σ/√2, gives bias² = E[((a + b)/2 − r)²] − σ²/2 − Var r.
/// Returned as (bias, noise), each a mean-square root over pixels and channels.
pub fn bias_and_noise(a: &Film, b: &Film, reference: &Film, reference_variance: f64) -> (f64, f64) {
    let noise2 = mse(a, b) / 2.0;
    let n = (a.pixels.len() * 3).max(1) as f64;
    let mean_err: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .zip(&reference.pixels)
        .map(|((p, q), r)| {
            ((p.mean + q.mean).as_dvec3() * 0.5 - r.mean.as_dvec3()).length_squared()
        })
        .sum::<f64>()
        / n;
    let bias2 = mean_err - noise2 / 2.0 - reference_variance;
    (bias2.max(0.0).sqrt(), noise2.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::film::PixelSums;
    use glam::Vec3;

    fn film(w: u32, h: u32, f: impl Fn(u32, u32) -> Vec3) -> Film {
        let mut out = Film::new(w, h);
        for y in 0..h {
            for x in 0..w {
                let mut s = PixelSums::default();
                s.add(f(x, y));
                out.set((y * w + x) as usize, s);
            }
        }
        out
    }

    #[test]
    fn identical_images_have_no_error() {
        let a = film(7, 5, |x, y| Vec3::new(x as f32 * 0.1, y as f32 * 0.05, 0.3));
        let c = compare(&a, &a, 0.0);
        assert_eq!(c.rmse, 0.0);
        assert_eq!(c.relative_rmse, 0.0);
        assert_eq!(c.psnr, f64::INFINITY);
    }

    #[test]
    fn a_known_offset_gives_its_error() {
        let r = film(8, 4, |x, _| Vec3::splat(0.25 + 0.0625 * (x % 2) as f32));
        // +0.125 on red only: MSE = 0.125² / 3 over the three channels.
        let a = film(8, 4, |x, _| {
            Vec3::new(
                0.375 + 0.0625 * (x % 2) as f32,
                0.25 + 0.0625 * (x % 2) as f32,
                0.25 + 0.0625 * (x % 2) as f32,
            )
        });
        let c = compare(&a, &r, 0.0);
        let want = (0.125f64 * 0.125 / 3.0).sqrt();
        assert!((c.rmse - want).abs() < 1e-9, "{}", c.rmse);
        assert!((c.relative_rmse - want / 0.28125).abs() < 1e-9);
        assert!((c.psnr - (-10.0 * (want * want).log10())).abs() < 1e-9);
        // The reference's own variance is taken out of the square.
        let d = compare(&a, &r, 0.001);
        assert!((d.rmse - (want * want - 0.001).sqrt()).abs() < 1e-9);
    }

    #[test]
    fn bias_and_noise_come_apart() {
        // Two independent renders around a truth t, each off by a bias b and per-channel
        // noise of deviation σ (uniform on ±σ√3), over N = 3·200² channel values.
        let (w, h, bias, sigma) = (200u32, 200u32, 0.02f64, 0.05f64);
        let truth = |x: u32, y: u32| Vec3::splat(0.3 + 0.001 * ((x + y) % 50) as f32);
        let noisy = |seed: u64| {
            film(w, h, |x, y| {
                let u = |k: u64| {
                    let v = crate::sampling::hash2(seed, (y * w + x) as u64 * 3 + k);
                    (v >> 11) as f64 / (1u64 << 53) as f64
                };
                let n = |k| (2.0 * u(k) - 1.0) * sigma * 3f64.sqrt();
                truth(x, y)
                    + Vec3::new(n(0) as f32, n(1) as f32, n(2) as f32)
                    + Vec3::splat(bias as f32)
            })
        };
        let (a, b) = (noisy(1), noisy(2));
        let t = film(w, h, truth);
        let (bb, nn) = bias_and_noise(&a, &b, &t, 0.0);
        // Tolerances of five standard deviations of each estimate: the noise's square is a
        // mean of N terms (a − b)²/2 whose deviation is about σ²√(9/5) for uniform noise; the
        // bias's square, a mean of N terms of deviation about σ²/√2 (plus 2bσ/√2 from the
        // cross term), less that noise estimate.
        let n = 3.0 * (w * h) as f64;
        let tol_noise2 = 5.0 * sigma * sigma * (9.0f64 / 5.0).sqrt() / n.sqrt();
        assert!((nn * nn - sigma * sigma).abs() < tol_noise2, "{nn}");
        let tol_bias2 = 5.0 * (sigma * sigma + 2.0 * bias * sigma) / n.sqrt() + tol_noise2 / 2.0;
        assert!((bb * bb - bias * bias).abs() < tol_bias2, "{bb}");
        // Without a bias the estimate is near zero.
        let (b0, _) = bias_and_noise(
            &a,
            &b,
            &film(w, h, |x, y| truth(x, y) + Vec3::splat(bias as f32)),
            0.0,
        );
        assert!(b0 * b0 < tol_bias2, "{b0}");
    }
}
