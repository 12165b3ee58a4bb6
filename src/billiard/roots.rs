//! Real roots of polynomials of degree ≤ 4 on an interval, by isolation: the roots of the
//! derivative split the interval into pieces on which the polynomial is monotone, and each
//! piece with a sign change holds exactly one root, found by Newton's method kept inside
//! its bracket (bisection when a step leaves it). No closed-form quartic: Ferrari's formula
//! loses all accuracy on the nearly-double roots that grazing and frozen balls produce.

/// A polynomial c[0] + c[1] t + … + c[4] t⁴.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poly(pub [f64; 5]);

impl Poly {
    pub fn eval(&self, t: f64) -> f64 {
        let c = &self.0;
        (((c[4] * t + c[3]) * t + c[2]) * t + c[1]) * t + c[0]
    }

    pub fn derivative(&self) -> Poly {
        let c = &self.0;
        Poly([c[1], 2.0 * c[2], 3.0 * c[3], 4.0 * c[4], 0.0])
    }

    fn degree(&self) -> usize {
        (0..5).rev().find(|&i| self.0[i] != 0.0).unwrap_or(0)
    }
}

/// Up to four sorted roots.
#[derive(Clone, Copy, Debug, Default)]
pub struct Roots {
    t: [f64; 4],
    n: usize,
}

impl Roots {
    pub fn as_slice(&self) -> &[f64] {
        &self.t[..self.n]
    }

    fn push(&mut self, t: f64) {
        if self.n < 4 && (self.n == 0 || t > self.t[self.n - 1]) {
            self.t[self.n] = t;
            self.n += 1;
        }
    }
}

/// The roots of `p` in the open interval (lo, hi), ascending; a root of even multiplicity
/// (where `p` touches zero without crossing) is reported only if it is found exactly.
pub fn roots_in(p: &Poly, lo: f64, hi: f64) -> Roots {
    let mut out = Roots::default();
    if !(hi > lo) {
        return out;
    }
    match p.degree() {
        0 => {}
        1 => {
            let t = -p.0[0] / p.0[1];
            if t > lo && t < hi {
                out.push(t);
            }
        }
        _ => {
            let crit = roots_in(&p.derivative(), lo, hi);
            let mut a = lo;
            for &c in crit.as_slice().iter().chain(std::iter::once(&hi)) {
                if let Some(t) = monotone_root(p, a, c) {
                    if t > lo && t < hi {
                        out.push(t);
                    }
                }
                a = c;
            }
        }
    }
    out
}

/// The root of `p` in [a, b] where `p` is monotone, if its values at the ends differ in
/// sign (or one is zero).
fn monotone_root(p: &Poly, a: f64, b: f64) -> Option<f64> {
    let (fa, fb) = (p.eval(a), p.eval(b));
    if fa == 0.0 {
        return Some(a);
    }
    if fb == 0.0 {
        return Some(b);
    }
    if (fa > 0.0) == (fb > 0.0) {
        return None;
    }
    Some(bracketed(p, a, b, fa).0)
}

/// Newton's method inside the bracket [a, b] (p(a) has the sign of `fa`, p(b) the other).
/// Returns the final bracket's ends: `p` has the sign of `fa` at the first.
fn bracketed(p: &Poly, mut a: f64, mut b: f64, fa: f64) -> (f64, f64) {
    let dp = p.derivative();
    let mut t = 0.5 * (a + b);
    for _ in 0..200 {
        let f = p.eval(t);
        if f == 0.0 {
            return (t, t);
        }
        if (f > 0.0) == (fa > 0.0) {
            a = t;
        } else {
            b = t;
        }
        let mid = 0.5 * (a + b);
        if mid <= a.min(b) || mid >= a.max(b) {
            break;
        }
        let d = dp.eval(t);
        let step = t - f / d;
        let inside = step > a.min(b) && step < a.max(b);
        t = if d != 0.0 && inside { step } else { mid };
        if (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300) {
            break;
        }
    }
    (a, b)
}

/// The first time in [0, t_max] at which `f` (a gap that is positive while two things are
/// apart) crosses to negative: a contact being made. At t = 0 a gap within `touch` of zero
/// counts as contact when it is closing (f' < 0, or f' = 0 and f'' < 0). The time returned is
/// the bracket's end where the gap is still ≥ 0, so the contact never starts overlapped.
pub fn first_contact(f: &Poly, t_max: f64, touch: f64) -> Option<f64> {
    let f0 = f.eval(0.0);
    let d = f.derivative();
    if f0 <= touch {
        let closing = d.0[0] < 0.0 || (d.0[0] == 0.0 && d.0[1] < 0.0);
        if closing {
            return Some(0.0);
        }
    }
    if !(t_max > 0.0) {
        return None;
    }
    let crit = roots_in(&d, 0.0, t_max);
    let mut a = 0.0;
    // Touching at the start: the gap must open past `touch` before a crossing counts;
    // closing again before that is the same contact, now (its values are rounding noise).
    let mut opened = f0 > touch;
    for &c in crit.as_slice().iter().chain(std::iter::once(&t_max)) {
        let (fa, fb) = (f.eval(a), f.eval(c));
        if !opened {
            if fb < 0.0 && fb.max(fa) <= touch {
                return Some(0.0);
            }
            opened = fb > touch;
            a = c;
            continue;
        }
        if fa >= 0.0 && fb < 0.0 {
            if fa == 0.0 {
                return Some(a);
            }
            return Some(bracketed(f, a, c, fa).0);
        }
        a = c;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_roots(r: &[f64]) -> Poly {
        // Expand ∏ (t − r_i).
        let mut c = [0.0; 5];
        c[0] = 1.0;
        for (k, &x) in r.iter().enumerate() {
            for i in (0..=k + 1).rev() {
                let lower = if i > 0 { c[i - 1] } else { 0.0 };
                c[i] = lower - x * c[i];
            }
        }
        Poly(c)
    }

    #[test]
    fn finds_all_four_roots() {
        let p = from_roots(&[0.1, 0.5, 2.0, 3.0]);
        let r = roots_in(&p, 0.0, 10.0);
        let got = r.as_slice();
        assert_eq!(got.len(), 4);
        for (g, e) in got.iter().zip([0.1, 0.5, 2.0, 3.0]) {
            assert!((g - e).abs() < 1e-12, "{g} vs {e}");
        }
    }

    #[test]
    fn close_roots_stay_apart() {
        // Nearly double roots, as a grazing contact makes: Ferrari loses them.
        let p = from_roots(&[1.0, 1.0 + 1e-7, 4.0, 5.0]);
        let r = roots_in(&p, 0.0, 10.0);
        let got = r.as_slice();
        assert_eq!(got.len(), 4, "{got:?}");
        // A root 1e-7 from another is only known to the conditioning limit: the rounding of
        // p's evaluation (eps · Σ|c_i| ≈ 3e-14) over |p'| there (1.2e-6), about 3e-8.
        assert!((got[0] - 1.0).abs() < 3e-8, "{got:?}");
        assert!((got[1] - (1.0 + 1e-7)).abs() < 3e-8, "{got:?}");
        assert!(got[0] < got[1]);
    }

    #[test]
    fn first_contact_takes_the_entering_root_and_stays_outside() {
        // Gap (t − 1)(t − 2): closes at 1, opens at 2.
        let p = Poly([2.0, -3.0, 1.0, 0.0, 0.0]);
        let t = first_contact(&p, 10.0, 0.0).unwrap();
        assert!((t - 1.0).abs() < 1e-14);
        assert!(p.eval(t) >= 0.0);
        // Opening first: -(t − 1)(t − 2) is negative until 1, so the contact is at 2.
        let q = Poly([-2.0, 3.0, -1.0, 0.0, 0.0]);
        assert!(first_contact(&q, 1.5, 0.0).is_none());
        // Touching and closing at once.
        let r = Poly([0.0, -1.0, 0.0, 0.0, 0.0]);
        assert_eq!(first_contact(&r, 1.0, 1e-15), Some(0.0));
        // Touching and opening: no contact.
        let s = Poly([0.0, 1.0, 0.0, 0.0, 0.0]);
        assert!(first_contact(&s, 1.0, 1e-15).is_none());
        // Beyond the horizon: none.
        assert!(first_contact(&p, 0.5, 0.0).is_none());
        // Touching, opening by less than rounding noise, then closing: the same contact,
        // now (it would otherwise pass unseen).
        let noise = Poly([0.0, 1e-18, -1.0, 0.0, 0.0]);
        assert_eq!(first_contact(&noise, 1.0, 1e-15), Some(0.0));
        // Opening for real first: the later crossing.
        let real = Poly([0.0, 1.0, -1.0, 0.0, 0.0]);
        let t = first_contact(&real, 2.0, 1e-15).unwrap();
        assert!((t - 1.0).abs() < 1e-12 && real.eval(t) >= 0.0);
    }

    #[test]
    fn quartic_of_two_decelerating_balls() {
        // Gap |d|² − (2R)² with d = 1 − t + ½·0.2·t²: contact where d = 0.1.
        let (r2, a) = (0.1f64, 0.2f64);
        let lin = Poly([1.0, -1.0, 0.5 * a, 0.0, 0.0]);
        let mut c = [0.0; 5];
        for i in 0..3 {
            for j in 0..3 {
                c[i + j] += lin.0[i] * lin.0[j];
            }
        }
        c[0] -= r2 * r2;
        let t = first_contact(&Poly(c), 10.0, 0.0).unwrap();
        // 1 − t + 0.1 t² = 0.1 → t = (1 − sqrt(1 − 0.36)) / 0.2.
        let expect = (1.0 - (1.0f64 - 0.36).sqrt()) / 0.2;
        assert!((t - expect).abs() < 1e-13, "{t} vs {expect}");
    }
}
