//! Reading the sweep's curves: the error at a time or the time to an error on a log–log
//! curve, and from them the speed-ups at equal error against the thesis's method, the best
//! variant, the fastest one to an error, and adaptive sampling against uniform.

use super::{Curve, Point, SceneResult};

/// How a value read off a curve was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    Interpolated,
    Extrapolated,
    /// An upper bound: the curve's first point was already past the error asked.
    AtMost,
    AtLeast,
}

impl Mark {
    pub fn prefix(self) -> &'static str {
        match self {
            Mark::Interpolated => "",
            Mark::Extrapolated => "~",
            Mark::AtMost => "≤",
            Mark::AtLeast => "≥",
        }
    }

    /// The mark of 1 / value.
    pub(super) fn inverse(self) -> Mark {
        match self {
            Mark::AtMost => Mark::AtLeast,
            Mark::AtLeast => Mark::AtMost,
            m => m,
        }
    }
}

/// On a curve of (time, error) points, log–log linear between neighbours, the error at
/// time `x` (with `by_time`) or the time to error `x` (without). Beyond the ends, the end
/// segment's slope if it falls, else the Monte Carlo rate (error ∝ time^−½): a rate, for
/// speed-ups at equal error, even where it is below the curve's first point.
pub fn interpolate(points: &[Point], x: f64, by_time: bool) -> Option<(f64, Mark)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.seconds > 0.0 && p.cmp.relative_rmse > 0.0)
        .map(|p| (p.seconds.ln(), p.cmp.relative_rmse.ln()))
        .collect();
    if pts.is_empty() || !(x > 0.0) {
        return None;
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let lx = x.ln();
    // As (input, output) pairs: time → error, or error → time.
    let pairs: Vec<(f64, f64)> = if by_time {
        pts
    } else {
        let mut p: Vec<_> = pts.into_iter().map(|(t, e)| (e, t)).collect();
        p.sort_by(|a, b| a.0.total_cmp(&b.0));
        p
    };
    let slope_of = |a: (f64, f64), b: (f64, f64)| {
        let s = (b.1 - a.1) / (b.0 - a.0);
        // log e against log t falls at −½ for plain Monte Carlo; log t against log e at −2.
        let mc = if by_time { -0.5 } else { -2.0 };
        if s.is_finite() && s < 0.0 {
            s
        } else {
            mc
        }
    };
    for w in pairs.windows(2) {
        if (w[0].0..=w[1].0).contains(&lx) {
            let f = if w[1].0 > w[0].0 {
                (lx - w[0].0) / (w[1].0 - w[0].0)
            } else {
                0.0
            };
            return Some(((w[0].1 + f * (w[1].1 - w[0].1)).exp(), Mark::Interpolated));
        }
    }
    let n = pairs.len();
    let (a, b) = if lx < pairs[0].0 {
        (pairs[0], if n > 1 { pairs[1] } else { pairs[0] })
    } else {
        (
            if n > 1 { pairs[n - 2] } else { pairs[n - 1] },
            pairs[n - 1],
        )
    };
    let s = if n > 1 {
        slope_of(a, b)
    } else if by_time {
        -0.5
    } else {
        -2.0
    };
    let anchor = if lx < pairs[0].0 { a } else { b };
    Some(((anchor.1 + s * (lx - anchor.0)).exp(), Mark::Extrapolated))
}

/// The time a curve takes to reach error `e`: as [`interpolate`], but an error above every
/// error of the curve is reached by its first point, whose time bounds it (a render
/// cannot take less than its fewest samples).
pub fn time_to(points: &[Point], e: f64) -> Option<(f64, Mark)> {
    let first = points
        .iter()
        .filter(|p| p.seconds > 0.0 && p.cmp.relative_rmse > 0.0)
        .max_by(|a, b| a.cmp.relative_rmse.total_cmp(&b.cmp.relative_rmse))?;
    if e > first.cmp.relative_rmse {
        return Some((first.seconds, Mark::AtMost));
    }
    interpolate(points, e, false)
}

pub(super) fn thesis(r: &SceneResult) -> Option<&Curve> {
    r.curves.first()
}

/// The thesis's error at the file's own samples, and its time.
pub(super) fn thesis_at_file(r: &SceneResult) -> Option<&Point> {
    let t = thesis(r)?;
    t.points
        .iter()
        .find(|p| p.samples >= r.file_samples)
        .or(t.points.last())
}

/// A curve's speed-up against the thesis's at the thesis's own error at the file's samples.
pub(super) fn speedup_at_file_error(r: &SceneResult, c: &Curve) -> Option<(f64, Mark)> {
    let p = thesis_at_file(r)?;
    let (t, m) = interpolate(&c.points, p.cmp.relative_rmse, false)?;
    Some((p.seconds / t, m.inverse()))
}

/// A biased curve's speed-up as [`speedup_at_file_error`], or, where none of its points
/// comes down to that error, its lowest error: the bias it levels off at is no rate to
/// extrapolate along.
pub(super) fn biased_speedup_at_file_error(r: &SceneResult, c: &Curve) -> Result<(f64, Mark), f64> {
    let e = thesis_at_file(r).map_or(0.0, |p| p.cmp.relative_rmse);
    let floor = c
        .points
        .iter()
        .map(|p| p.cmp.relative_rmse)
        .fold(f64::INFINITY, f64::min);
    if floor > e {
        return Err(floor);
    }
    speedup_at_file_error(r, c).ok_or(floor)
}

/// A point's speed-up against the thesis's curve at its own error.
pub(super) fn speedup(r: &SceneResult, p: &Point) -> Option<(f64, Mark)> {
    let (t, m) = interpolate(&thesis(r)?.points, p.cmp.relative_rmse, false)?;
    Some((t / p.seconds, m))
}

/// The best unbiased variant (at doubling samples or to targets) by speed-up at the
/// thesis's error at the file's samples: among curves with a point at or below that
/// error (a curve whose fewest samples already beat it counts, by its rate), else among
/// all.
pub(super) fn best(r: &SceneResult) -> Option<(&Curve, f64, Mark)> {
    let e = thesis_at_file(r)?.cmp.relative_rmse;
    let reaches = |c: &Curve| c.points.iter().any(|p| p.cmp.relative_rmse <= e);
    let all: Vec<_> = r
        .curves
        .iter()
        .filter(|c| !c.variant.biased())
        .filter_map(|c| speedup_at_file_error(r, c).map(|(s, m)| (c, s, m)))
        .collect();
    let reached = all.iter().any(|x| reaches(x.0));
    all.into_iter()
        .filter(|x| !reached || reaches(x.0))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// Adaptive sampling's speed-ups at equal error over uniform sampling of the same
/// settings (uniform passes to targets where the sweep has them, else the curve at
/// doubling samples), at each adaptive point past the minimum passes (which are uniform
/// too).
pub(super) fn adaptive_gains(r: &SceneResult) -> Vec<(f64, Mark)> {
    let uniform_twin = |a: &Curve| {
        let same = |c: &&Curve| c.variant.same_settings(&a.variant);
        let with = |target: Option<bool>| {
            r.curves
                .iter()
                .filter(same)
                .find(|c| c.variant.to_target == target)
        };
        with(Some(false)).or_else(|| with(None))
    };
    r.curves
        .iter()
        .filter(|c| c.variant.to_target == Some(true))
        .filter_map(|a| Some((a, uniform_twin(a)?)))
        .flat_map(|(a, u)| {
            a.points.iter().skip(1).filter_map(|p| {
                let (t, m) = interpolate(&u.points, p.cmp.relative_rmse, false)?;
                Some((t / p.seconds, m))
            })
        })
        .collect()
}

/// The unbiased curve that reaches relative error `e` soonest, with its time: among
/// curves whose points reach it, else (extrapolating) among all.
pub(super) fn fastest_to(r: &SceneResult, e: f64) -> Option<(&Curve, f64, Mark)> {
    let times: Vec<_> = r
        .curves
        .iter()
        .filter(|c| !c.variant.biased())
        .filter_map(|c| time_to(&c.points, e).map(|(t, m)| (c, t, m)))
        .collect();
    let reached = times.iter().any(|x| x.2 != Mark::Extrapolated);
    times
        .into_iter()
        .filter(|x| !reached || x.2 != Mark::Extrapolated)
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::super::report::{fmt_biased, summary_table};
    use super::super::variants::Variant;
    use super::*;
    use turboray::film::compare::Comparison;

    fn point(seconds: f64, e: f64) -> Point {
        Point {
            samples: 1,
            seconds,
            counters: Default::default(),
            mask_coverage: None,
            cmp: Comparison::from_mse(e * e, 1.0),
        }
    }

    #[test]
    fn equal_error_times_come_from_the_log_log_curve() {
        // error = 0.1 / sqrt(t): at 1 s 0.1, at 4 s 0.05, at 16 s 0.025.
        let c = [point(1.0, 0.1), point(4.0, 0.05), point(16.0, 0.025)];
        let (t, m) = interpolate(&c, 0.05 / 2f64.sqrt(), false).unwrap();
        assert!((t - 8.0).abs() < 1e-9 && m == Mark::Interpolated, "{t}");
        let (e, m) = interpolate(&c, 2.0, true).unwrap();
        assert!((e - 0.1 / 2f64.sqrt()).abs() < 1e-9 && m == Mark::Interpolated);
        // Beyond the end, the end segment's slope: 0.0125 at 64 s.
        let (t, m) = interpolate(&c, 0.0125, false).unwrap();
        assert!((t - 64.0).abs() < 1e-6 && m == Mark::Extrapolated, "{t}");
        // An error the first point already beats: a rate for speed-ups, a bound for times.
        let (t, m) = interpolate(&c, 0.2, false).unwrap();
        assert!((t - 0.25).abs() < 1e-9 && m == Mark::Extrapolated, "{t}");
        assert_eq!(time_to(&c, 0.2), Some((1.0, Mark::AtMost)));
        // A rising segment (noise) falls back to the Monte Carlo rate.
        let flat = [point(1.0, 0.1), point(2.0, 0.11)];
        let (t, _) = interpolate(&flat, 0.025, false).unwrap();
        assert_eq!(Mark::AtMost.inverse(), Mark::AtLeast);
        assert!((t - (0.1f64 / 0.025).powi(2)).abs() < 1e-6, "{t}");
    }

    fn curve(v: &Variant, name: &str, to_target: Option<bool>, pts: &[(f64, f64)]) -> Curve {
        Curve {
            variant: Variant {
                name: name.into(),
                to_target,
                ..v.clone()
            },
            points: pts.iter().map(|&(t, e)| point(t, e)).collect(),
            bias: None,
        }
    }

    fn result(curves: Vec<Curve>) -> SceneResult {
        SceneResult {
            name: "t.ray".into(),
            width: 4,
            height: 4,
            file_pixels: 16,
            thesis_time: None,
            file_samples: 16,
            reference: crate::bench::error::reference::Reference {
                total: turboray::film::Film::new(4, 4),
                passes: 1,
                seconds: 0.0,
                variance: 0.0,
                relative_error: 0.0,
                origin: "computed",
                key: String::new(),
            },
            deterministic: false,
            as_written: None,
            estimate: None,
            curves,
            speed: Vec::new(),
            speed_samples: 16,
        }
    }

    /// A biased curve that levels off above the thesis's error is reported as not reaching
    /// it, not by extrapolating its last, nearly flat segment.
    #[test]
    fn a_biased_curve_above_the_error_is_not_said_to_reach_it() {
        let thesis = Variant::thesis();
        // The thesis's method: 0.02 at its file's 16 samples (its last point here).
        let t = curve(&thesis, "thesis", None, &[(1.0, 0.04), (4.0, 0.02)]);
        let mask = Variant {
            mask: true,
            ..thesis.clone()
        };
        let flat = curve(
            &mask,
            "motion mask",
            None,
            &[(0.5, 0.04), (1.0, 0.031), (2.0, 0.030)],
        );
        let r = result(vec![t, flat]);
        assert_eq!(biased_speedup_at_file_error(&r, &r.curves[1]), Err(0.030));
        assert_eq!(fmt_biased(Err(0.030)), "not reached (lowest 0.0300)");
        let below = curve(&mask, "motion mask", None, &[(0.5, 0.04), (1.0, 0.02)]);
        let t = curve(&thesis, "thesis", None, &[(1.0, 0.04), (4.0, 0.02)]);
        let r = result(vec![t, below]);
        let (s, m) = biased_speedup_at_file_error(&r, &r.curves[1]).unwrap();
        assert!((s - 4.0).abs() < 1e-9 && m == Mark::Interpolated, "{s}");
    }

    #[test]
    fn adaptive_curves_are_set_against_uniform_sampling_of_their_own_settings() {
        let thesis = Variant::thesis();
        let mut written = thesis.clone();
        written.sampler = turboray::sampling::SamplerKind::Stratified;
        let mut fast = thesis.clone();
        (fast.five_d, fast.one_light_ray) = (true, true);
        // error = 0.1 / sqrt(t) for the thesis; the file's uniform passes twice as fast,
        // the fast settings' doubling curve four times.
        let r = result(vec![
            curve(
                &thesis,
                "thesis",
                None,
                &[(1.0, 0.1), (4.0, 0.05), (16.0, 0.025)],
            ),
            curve(
                &fast,
                "fast",
                None,
                &[(0.25, 0.1), (1.0, 0.05), (4.0, 0.025)],
            ),
            curve(
                &written,
                "to target",
                Some(false),
                &[(0.5, 0.1), (2.0, 0.05), (8.0, 0.025)],
            ),
            // The file's adaptive passes reach 0.05 in 1 s (2× its uniform passes); the
            // fast settings' in 0.25 s (4× their curve at doubling samples).
            curve(&written, "adaptive", Some(true), &[(0.5, 0.1), (1.0, 0.05)]),
            curve(
                &fast,
                "fast adaptive",
                Some(true),
                &[(0.25, 0.1), (0.25, 0.05)],
            ),
        ]);
        let gains: Vec<f64> = adaptive_gains(&r).iter().map(|g| g.0).collect();
        assert_eq!(gains.len(), 2, "{gains:?}");
        assert!((gains[0] - 2.0).abs() < 1e-9, "{gains:?}");
        assert!((gains[1] - 4.0).abs() < 1e-9, "{gains:?}");
    }

    #[test]
    fn the_fastest_curve_to_an_error_is_one_that_reaches_it_and_is_unbiased() {
        let thesis = Variant::thesis();
        let mut fast = thesis.clone();
        fast.five_d = true;
        let mut heuristic = thesis.clone();
        heuristic.prediction = Some(0.5);
        let r = result(vec![
            curve(&thesis, "thesis", None, &[(1.0, 0.1), (4.0, 0.05)]),
            // Reaches 0.05 in 2 s.
            curve(&fast, "uniform", None, &[(0.5, 0.1), (2.0, 0.05)]),
            // Reaches 0.05 in 1 s.
            curve(&fast, "adaptive", Some(true), &[(0.5, 0.1), (1.0, 0.05)]),
            // Would reach it in 0.5 s, but is biased.
            curve(&heuristic, "biased", None, &[(0.1, 0.1), (0.5, 0.05)]),
            // Extrapolated from far above: 0.2 s by its slope, not a measurement.
            curve(&fast, "short", None, &[(0.01, 0.5), (0.02, 0.2)]),
        ]);
        let (c, t, m) = fastest_to(&r, 0.05).expect("reached");
        assert_eq!(
            (c.variant.name.as_str(), m),
            ("adaptive", Mark::Interpolated)
        );
        assert!((t - 1.0).abs() < 1e-9, "{t}");
        // Past every curve's points, the extrapolations compete.
        let (c, _, m) = fastest_to(&r, 0.001).expect("extrapolated");
        assert_eq!(m, Mark::Extrapolated, "{}", c.variant.name);
    }

    #[test]
    fn the_summary_names_measured_bests_and_keeps_to_target_curves_out_of_the_heuristics() {
        let thesis = Variant::thesis();
        let mut fast = thesis.clone();
        fast.five_d = true;
        let mut predicted = thesis.clone();
        predicted.prediction = Some(0.5);
        // The file asks for more samples than any point has: the thesis's last point,
        // 0.025 at 16 s, is the error to reach.
        let r = result(vec![
            curve(&thesis, "thesis", None, &[(4.0, 0.05), (16.0, 0.025)]),
            // Reaches 0.025 in 4 s: 4×, measured.
            curve(&fast, "fast", None, &[(1.0, 0.05), (4.0, 0.025)]),
            // Far faster by extrapolation only.
            curve(&fast, "short", Some(false), &[(0.01, 0.5), (0.02, 0.2)]),
            curve(
                &predicted,
                "prediction 50 %",
                None,
                &[(2.0, 0.05), (8.0, 0.025)],
            ),
            // A file with prediction, rendered to targets: not a prediction variant's row.
            curve(
                &predicted,
                "as written, to target",
                Some(false),
                &[(0.1, 0.05), (0.4, 0.025)],
            ),
        ]);
        let (c, s, m) = best(&r).expect("a best");
        assert_eq!((c.variant.name.as_str(), m), ("fast", Mark::Interpolated));
        assert!((s - 4.0).abs() < 1e-9, "{s}");
        // A curve whose fewest samples already beat the error is named, by its rate
        // (0.02 at 2 s and 0.01 at 8 s: 0.025 at 1.28 s), not the thesis itself.
        let beats = result(vec![
            curve(&thesis, "thesis", None, &[(4.0, 0.05), (16.0, 0.025)]),
            curve(&fast, "beats", None, &[(2.0, 0.02), (8.0, 0.01)]),
        ]);
        let (c, s, m) = best(&beats).expect("a best");
        assert_eq!((c.variant.name.as_str(), m), ("beats", Mark::Extrapolated));
        assert!((s - 12.5).abs() < 1e-6, "{s}");
        let row = summary_table(&[r]);
        assert!(row.contains("| fast | 4.00×"), "{row}");
        assert!(row.contains("| 50 % 2.00×"), "{row}");
    }
}
