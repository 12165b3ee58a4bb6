//! Scattering at a surface: the mirror and Snell directions, the Phong lobe's power, a
//! material's texture factor, and the thesis's perturbation of a direction (3.1.2).

use crate::sampling::warp::orthonormal_basis;
use crate::scene::{Color, TextureDesc};
use glam::Vec3;

/// Mirror of `d` about `n`.
#[inline]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * d.dot(n))
}

/// Snell refraction of unit `d` through a surface with unit normal `n` facing against `d`,
/// `eta` = n_incident / n_transmitted; None under total internal reflection (≥ critical).
#[inline]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = (-d.dot(n)).clamp(0.0, 1.0);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = eta * eta * sin2_i;
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    Some((d * eta + n * (eta * cos_i - cos_t)).normalize())
}

/// x^e for the Phong lobe: repeated squaring when e is a whole number (the usual case,
/// several times cheaper than powf), powf otherwise.
#[inline]
pub fn phong_power(x: f32, e: f32) -> f32 {
    if e.fract() == 0.0 && (0.0..=4096.0).contains(&e) {
        x.powi(e as i32)
    } else {
        x.powf(e)
    }
}

/// Texture factor at (u, v): bilinear texel lookup with wrap, or the checker.
pub fn texture_at(tex: &Option<TextureDesc>, uv: [f32; 2]) -> Color {
    match tex {
        None => Color::ONE,
        Some(TextureDesc::Checker { scale, colors }) => {
            let k = (uv[0] * scale).floor() as i64 + (uv[1] * scale).floor() as i64;
            colors[k.rem_euclid(2) as usize]
        }
        // An unread image (the loader was not run) leaves the colours as they are.
        Some(TextureDesc::Image { image: None, .. }) => Color::ONE,
        Some(TextureDesc::Image {
            image: Some(image), ..
        }) => {
            let (w, h) = (image.width as i64, image.height as i64);
            if w == 0 || h == 0 {
                return Color::ONE;
            }
            let fu = uv[0] - uv[0].floor();
            let fv = 1.0 - (uv[1] - uv[1].floor());
            let x = fu * w as f32 - 0.5;
            let y = fv * h as f32 - 0.5;
            let (x0, y0) = (x.floor(), y.floor());
            let (tx, ty) = (x - x0, y - y0);
            let at =
                |i: i64, j: i64| image.texels[(j.rem_euclid(h) * w + i.rem_euclid(w)) as usize];
            let (i, j) = (x0 as i64, y0 as i64);
            let top = at(i, j).lerp(at(i + 1, j), tx);
            let bottom = at(i, j + 1).lerp(at(i + 1, j + 1), tx);
            top.lerp(bottom, ty)
        }
    }
}

/// Perturbs unit direction `p` to normalize(p + dispersion·(x·Lx + y·Ly)) (thesis 3.1.2).
#[inline]
pub fn perturb(p: Vec3, dispersion: f32, u: [f32; 2]) -> Vec3 {
    let (lx, ly) = orthonormal_basis(p);
    (p + (lx * (u[0] - 0.5) + ly * (u[1] - 0.5)) * dispersion).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refraction_at_normal_incidence_goes_straight_through() {
        let n = Vec3::new(0.3, -0.4, 0.866).normalize();
        let t = refract(-n, n, 1.0 / 1.5).unwrap();
        assert!((t + n).length() < 1e-6);
    }

    #[test]
    fn critical_angle_is_total_internal_reflection() {
        // Leaving glass (eta 1.5) at the critical angle asin(1/1.5) = 41.8103°.
        let th = (1.0f32 / 1.5).asin();
        let d = Vec3::new(th.sin(), 0.0, -th.cos());
        assert!(refract(d, Vec3::Z, 1.5).is_none());
        let th = 41.0f32.to_radians();
        let d = Vec3::new(th.sin(), 0.0, -th.cos());
        assert!(refract(d, Vec3::Z, 1.5).is_some());
    }

    #[test]
    fn snell_law_holds() {
        let th = 30.0f32.to_radians();
        let d = Vec3::new(th.sin(), 0.0, -th.cos());
        let t = refract(d, Vec3::Z, 1.0 / 1.5).unwrap();
        let sin_t = t.x / t.length();
        assert!((sin_t - th.sin() / 1.5).abs() < 1e-6);
        // Through a slab (enter, then leave) the ray comes out parallel to its entry.
        let out = refract(t, Vec3::Z, 1.5).unwrap();
        assert!((out - d).length() < 1e-6);
    }

    #[test]
    fn phong_power_matches_powf() {
        for e in [0.0f32, 1.0, 2.0, 16.0, 32.0, 64.0, 128.0, 7.5] {
            for i in 0..=100 {
                let x = i as f32 / 100.0;
                let (a, b) = (phong_power(x, e), x.powf(e));
                assert!(
                    (a - b).abs() <= 1e-5 * b.max(1e-30) + 1e-30,
                    "{x}^{e}: {a} vs {b}"
                );
            }
        }
        assert_eq!(phong_power(0.0, 0.0), 1.0);
    }

    #[test]
    fn reflection_mirrors() {
        let r = reflect(Vec3::new(1.0, -1.0, 0.0), Vec3::Y);
        assert_eq!(r, Vec3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn perturbation_offsets_within_the_square() {
        let p = Vec3::new(0.0, 0.0, 1.0);
        let w = perturb(p, 0.2, [1.0, 0.0]);
        // normalize(p + 0.2·(0.5·Lx − 0.5·Ly)): the tangent part has length 0.2·√0.5.
        let tan = (w / w.z - p).length();
        assert!((tan - 0.2 * 0.5f32.sqrt()).abs() < 1e-5);
        assert_eq!(perturb(p, 0.0, [0.9, 0.1]), p);
    }

    #[test]
    fn checker_alternates() {
        let t = Some(TextureDesc::Checker {
            scale: 2.0,
            colors: [Vec3::ZERO, Vec3::ONE],
        });
        assert_eq!(texture_at(&t, [0.1, 0.1]), Vec3::ZERO);
        assert_eq!(texture_at(&t, [0.6, 0.1]), Vec3::ONE);
        assert_eq!(texture_at(&t, [0.6, 0.6]), Vec3::ZERO);
    }
}
