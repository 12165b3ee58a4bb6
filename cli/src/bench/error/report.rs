//! The error benchmark's outputs: `REPORT.md` (a summary, then per scene its curves, the
//! biased techniques' bias, the speed-only rows and the plot), `results.csv` (every render)
//! and the README's Benchmarks section.

use super::{Curve, Options, Point, SceneResult};
use crate::Failure;
use std::fmt::Write as _;
use std::path::Path;

pub fn plot_name(scene: &str) -> String {
    let stem = scene.strip_suffix(".ray").unwrap_or(scene);
    format!("{stem}-error-vs-time.png")
}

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
    fn inverse(self) -> Mark {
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

fn thesis(r: &SceneResult) -> Option<&Curve> {
    r.curves.first()
}

/// The thesis's error at the file's own samples, and its time.
fn thesis_at_file(r: &SceneResult) -> Option<&Point> {
    let t = thesis(r)?;
    t.points
        .iter()
        .find(|p| p.samples >= r.file_samples)
        .or(t.points.last())
}

/// A curve's speed-up against the thesis's at the thesis's own error at the file's samples.
fn speedup_at_file_error(r: &SceneResult, c: &Curve) -> Option<(f64, Mark)> {
    let p = thesis_at_file(r)?;
    let (t, m) = interpolate(&c.points, p.cmp.relative_rmse, false)?;
    Some((p.seconds / t, m.inverse()))
}

/// A biased curve's speed-up as [`speedup_at_file_error`], or, where none of its points
/// comes down to that error, its lowest error: the bias it levels off at is no rate to
/// extrapolate along.
fn biased_speedup_at_file_error(r: &SceneResult, c: &Curve) -> Result<(f64, Mark), f64> {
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

/// A biased curve's summary: its speed-up, or that it does not reach the error.
fn fmt_biased(s: Result<(f64, Mark), f64>) -> String {
    match s {
        Ok(s) => fmt_speedup(Some(s)),
        Err(floor) if floor.is_finite() => format!("not reached (lowest {floor:.4})"),
        Err(_) => "—".into(),
    }
}

/// A point's speed-up against the thesis's curve at its own error.
fn speedup(r: &SceneResult, p: &Point) -> Option<(f64, Mark)> {
    let (t, m) = interpolate(&thesis(r)?.points, p.cmp.relative_rmse, false)?;
    Some((t / p.seconds, m))
}

fn fmt_speedup(s: Option<(f64, Mark)>) -> String {
    s.map_or("—".into(), |(v, m)| format!("{}{v:.2}×", m.prefix()))
}

/// The best unbiased variant (at doubling samples or to targets) by speed-up at the
/// thesis's error at the file's samples: among curves with a point at or below that
/// error (a curve whose fewest samples already beat it counts, by its rate), else among
/// all.
fn best(r: &SceneResult) -> Option<(&Curve, f64, Mark)> {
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

pub fn scene_summary(r: &SceneResult) -> String {
    if r.deterministic {
        return format!(
            "{}: deterministic (no random sample changes a pixel)\n",
            r.name
        );
    }
    let est = r
        .estimate
        .as_ref()
        .map_or("—".into(), |e| format!("{:.2}", e.estimate / e.measured));
    match best(r) {
        Some((c, s, ex)) => format!(
            "{}: best {} at {}{s:.2}× the thesis's method; estimate / measured {est}\n",
            r.name,
            c.variant.name,
            ex.prefix()
        ),
        None => format!("{}: estimate / measured {est}\n", r.name),
    }
}

/// Adaptive sampling's speed-ups at equal error over uniform sampling of the same
/// settings (uniform passes to targets where the sweep has them, else the curve at
/// doubling samples), at each adaptive point past the minimum passes (which are uniform
/// too).
fn adaptive_gains(r: &SceneResult) -> Vec<(f64, Mark)> {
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

/// The range of adaptive sampling's speed-ups, as text.
fn adaptive_range(r: &SceneResult) -> String {
    let g: Vec<f64> = adaptive_gains(r).iter().map(|g| g.0).collect();
    range(&g, "×").unwrap_or_else(|| "—".into())
}

/// One line per scene.
pub fn summary_table(results: &[SceneResult]) -> String {
    let mut s = String::from(
        "| scene | size | thesis's method at the file's samples: rel. RMSE, time | best unbiased variant | its speed-up at that error | estimate / measured | prediction (best): speed-up, bias / noise | motion mask: speed-up, coverage | adaptive over uniform |\n|---|---|---|---|---:|---:|---|---|---:|\n",
    );
    for r in results {
        if r.deterministic {
            let _ = writeln!(
                s,
                "| {} | {}×{} | deterministic | — | — | — | — | — | — |",
                r.name, r.width, r.height
            );
            continue;
        }
        let th = thesis_at_file(r).map_or("—".into(), |p| {
            format!(
                "{:.4}, {:.2} s ({} spp)",
                p.cmp.relative_rmse, p.seconds, p.samples
            )
        });
        let (bname, bs) = match best(r) {
            Some((c, s, e)) => (c.variant.name.clone(), fmt_speedup(Some((s, e)))),
            None => ("—".into(), "—".into()),
        };
        let est = r
            .estimate
            .as_ref()
            .map_or("—".into(), |e| format!("{:.2}", e.estimate / e.measured));
        let pred = r
            .curves
            .iter()
            .filter(|c| c.variant.prediction.is_some() && c.variant.to_target.is_none())
            .filter_map(|c| biased_speedup_at_file_error(r, c).ok().map(|s| (c, s)))
            .max_by(|a, b| a.1 .0.total_cmp(&b.1 .0))
            .map_or("—".into(), |(c, s)| {
                let b = c
                    .bias
                    .map_or("—".into(), |b| format!("{:.4} / {:.4}", b.bias, b.noise));
                format!(
                    "{} {}, {b}",
                    c.variant.name.trim_start_matches("prediction "),
                    fmt_speedup(Some(s))
                )
            });
        let mask = r
            .curves
            .iter()
            .find(|c| c.variant.mask && c.variant.to_target.is_none())
            .map_or("—".into(), |c| {
                let cov = c
                    .points
                    .last()
                    .and_then(|p| p.mask_coverage)
                    .map_or("—".into(), |v| format!("{:.1} %", v * 100.0));
                format!("{}, {cov}", fmt_biased(biased_speedup_at_file_error(r, c)))
            });
        let _ = writeln!(
            s,
            "| {} | {}×{} | {th} | {bname} | {bs} | {est} | {pred} | {mask} | {} |",
            r.name,
            r.width,
            r.height,
            adaptive_range(r)
        );
    }
    s
}

/// The thesis's time for a scene: the last column of its row in the table of the
/// `README.md` beside it (rows name their scenes in backticks), if there is one.
pub fn thesis_time(scene: &Path) -> Option<String> {
    let name = scene.file_name()?.to_string_lossy().into_owned();
    let text = std::fs::read_to_string(scene.with_file_name("README.md")).ok()?;
    text.lines()
        .filter(|l| l.starts_with("| `"))
        .find(|l| {
            l.split('|')
                .nth(1)
                .is_some_and(|c| c.contains(&format!("`{name}`")))
        })
        .and_then(|l| l.trim_end_matches('|').rsplit('|').next())
        .map(|t| t.trim().to_string())
        .filter(|t| !t.is_empty() && t != "—")
}

/// The unbiased curve that reaches relative error `e` soonest, with its time: among
/// curves whose points reach it, else (extrapolating) among all.
fn fastest_to(r: &SceneResult, e: f64) -> Option<(&Curve, f64, Mark)> {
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

/// Equal error on the full frame: per scene, the thesis's time, the thesis's method here
/// at its settings, and the fastest unbiased variant's time to the same error and to the
/// error of the file as written, scaled from the bench's size to the file's by pixels
/// (time per pixel and error per pixel do not depend on the frame's size); and the
/// fastest time to 1 %. A time whose variant is not the one named is followed by its
/// variant's name.
pub fn equal_error_table(results: &[SceneResult]) -> String {
    let mut s = String::from(
        "| scene | thesis (2009) | thesis's method here, its settings | fastest unbiased variant to that error | its time | file as written: rel. RMSE, time | fastest to that error | fastest to 1 % rel. RMSE (bench size) |\n|---|---:|---:|---|---:|---:|---:|---:|\n",
    );
    for r in results.iter().filter(|r| !r.deterministic) {
        let scale = r.file_pixels as f64 / (r.width as u64 * r.height as u64).max(1) as f64;
        let Some(th) = thesis_at_file(r) else {
            continue;
        };
        let Some((named, ..)) = fastest_to(r, th.cmp.relative_rmse) else {
            continue;
        };
        let at = |e: f64, scale: f64| {
            fastest_to(r, e).map_or("—".into(), |(c, t, m)| {
                let by = if c.variant.name == named.variant.name {
                    String::new()
                } else {
                    format!(" ({})", c.variant.name)
                };
                format!("{}{:.2} s{by}", m.prefix(), t * scale)
            })
        };
        let written = r.as_written.as_ref().map_or(("—".into(), "—".into()), |p| {
            (
                format!("{:.4}, {:.2} s", p.cmp.relative_rmse, p.seconds * scale),
                at(p.cmp.relative_rmse, scale),
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} s | {} | {} | {} | {} | {} |",
            r.name,
            r.thesis_time.as_deref().unwrap_or("—"),
            th.seconds * scale,
            named.variant.name,
            at(th.cmp.relative_rmse, scale),
            written.0,
            written.1,
            at(0.01, 1.0)
        );
    }
    s
}

fn scene_section(r: &SceneResult) -> String {
    let mut s = format!("## {} ({}×{})\n\n", r.name, r.width, r.height);
    let rf = &r.reference;
    let _ = writeln!(
        s,
        "Reference: {} passes, {:.1} s of rendering ({}), its own estimated relative RMSE {:.5} (taken out of every error below); key `{}`.\n",
        rf.passes, rf.seconds, rf.origin, rf.relative_error, rf.key
    );
    if r.deterministic {
        s += "Deterministic: its passes are identical, so every variant's error is 0; speed only.\n\n";
    }
    if let (Some(p), Some(e)) = (&r.as_written, &r.estimate) {
        let _ = writeln!(
            s,
            "As written ({} spp, one pass): relative RMSE {:.5} in {:.2} s. The estimate `render --target-error` uses, after {} passes: {:.5} against {:.5} measured (ratio {:.2}).\n",
            p.samples,
            p.cmp.relative_rmse,
            p.seconds,
            e.passes,
            e.estimate,
            e.measured,
            e.estimate / e.measured
        );
    }
    if !r.curves.is_empty() {
        let _ = writeln!(s, "![error against time]({})\n", plot_name(&r.name));
        s += "| variant | spp | time s | primary | shadow | probe | reflected | refracted | mask | reached geometry | Mrays/s | RMSE | rel. RMSE | PSNR dB | speed-up at equal error |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for c in &r.curves {
            for p in &c.points {
                let k = &p.counters;
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.3} | {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.5} | {:.5} | {:.1} | {} |",
                    c.variant.name,
                    p.samples,
                    p.seconds,
                    k.primary,
                    k.shadow,
                    k.probe,
                    k.reflected,
                    k.refracted,
                    k.mask,
                    k.reached_geometry(),
                    k.reached_geometry() as f64 / p.seconds.max(1e-9) / 1e6,
                    p.cmp.rmse,
                    p.cmp.relative_rmse,
                    p.cmp.psnr,
                    fmt_speedup(speedup(r, p))
                );
            }
        }
        s += "\n";
        let biased: Vec<_> = r.curves.iter().filter(|c| c.bias.is_some()).collect();
        if !biased.is_empty() {
            s += "Biased techniques at their most samples, two seeds: bias and noise (relative RMSE), beside the thesis's method's error at the same time.\n\n| variant | spp | bias | noise | thesis's error at that time |\n|---|---:|---:|---:|---:|\n";
            for c in biased {
                if let (Some(b), Some(p)) = (c.bias, c.points.last()) {
                    let th = thesis(r)
                        .and_then(|t| interpolate(&t.points, p.seconds, true))
                        .map_or("—".into(), |(e, x)| format!("{}{e:.5}", x.prefix()));
                    let _ = writeln!(
                        s,
                        "| {} | {} | {:.5} | {:.5} | {th} |",
                        c.variant.name, b.samples, b.bias, b.noise
                    );
                }
            }
            s += "\n";
        }
    }
    let _ = write!(
        s,
        "Speed only (the thesis's method at {} spp; the same image is checked):",
        r.speed_samples
    );
    s += "\n\n| configuration | build s | render s | reached geometry | Mrays/s | same image |\n|---|---:|---:|---:|---:|---|\n";
    for v in &r.speed {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {:.3} | {} | {:.1} | {} |",
            v.what,
            v.build_s,
            v.seconds,
            v.counters.reached_geometry(),
            v.counters.reached_geometry() as f64 / v.seconds.max(1e-9) / 1e6,
            if v.identical { "yes" } else { "**no**" }
        );
    }
    s + "\n"
}

fn csv(results: &[SceneResult]) -> String {
    let mut s = String::from(
        "scene,width,height,variant,samples,seconds,primary,shadow,probe,reflected,refracted,mask,reached_geometry,mrays_per_s,rmse,relative_rmse,psnr,speedup_at_equal_error,speedup_mark\n",
    );
    for r in results {
        for c in &r.curves {
            for p in &c.points {
                let k = &p.counters;
                let (sp, m) = speedup(r, p).map_or((f64::NAN, ""), |(v, m)| (v, m.prefix()));
                let _ = writeln!(
                    s,
                    "{},{},{},\"{}\",{},{:.6},{},{},{},{},{},{},{},{:.3},{:.8},{:.8},{:.4},{:.4},\"{}\"",
                    r.name,
                    r.width,
                    r.height,
                    c.variant.name,
                    p.samples,
                    p.seconds,
                    k.primary,
                    k.shadow,
                    k.probe,
                    k.reflected,
                    k.refracted,
                    k.mask,
                    k.reached_geometry(),
                    k.reached_geometry() as f64 / p.seconds.max(1e-9) / 1e6,
                    p.cmp.rmse,
                    p.cmp.relative_rmse,
                    p.cmp.psnr,
                    sp,
                    m
                );
            }
        }
    }
    s
}

fn command_line(o: &Options, threads: usize) -> String {
    let mut c = format!(
        "--budget {} --reference-budget {}",
        o.budget, o.reference_budget
    );
    if let Some(sz) = &o.size {
        let _ = write!(c, " --size {sz}");
    }
    for s in &o.set {
        let _ = write!(c, " --set {s}");
    }
    let _ = write!(c, ", {threads} thread(s)");
    c
}

const METHOD: &str = "Errors are relative RMSE against each scene's reference (RMSE over all pixels and channels of the linear image, over the reference's mean), with the reference's own noise taken out; PSNR has a peak of 1. Time is render time (scene build apart). Speed-up at equal error: the thesis's method's time to the same error (random samples, nested loops, no heuristics; interpolated on its log–log curve, `~` where extrapolated) over the variant's time. spp: camera samples per pixel (nested loops without lens or shutter take passes).";

const EQUAL: &str = "Times on the file's own frame size, scaled from the bench's by the count of pixels (`~` where a curve was extrapolated, `≤` where the variant's fewest samples already reach the error); each error's fastest unbiased variant, adaptive sampling included, named where it is not the one of the thesis's error; the thesis's times are from its AthlonXP 2600 of 2009.";

pub fn write(
    out: &Path,
    results: &[SceneResult],
    threads: usize,
    o: &Options,
) -> Result<(), Failure> {
    let mut s = format!(
        "# Speed against error\n\nMade by `turboray bench error` ({}).\n\n{METHOD}\n\n{}\n## Equal error on the full frame\n\n{EQUAL}\n\n{}\n",
        command_line(o, threads),
        summary_table(results),
        equal_error_table(results)
    );
    for r in results {
        s += &scene_section(r);
    }
    let put = |name: &str, text: &str| {
        let p = out.join(name);
        turboray::film::output::write_atomic(&p, text.as_bytes())
            .map_err(|e| Failure::failed(format!("{}: {e}", p.display())))
    };
    put("REPORT.md", &s)?;
    put("results.csv", &csv(results))
}

/// The range of a value over scenes, as text.
fn range(v: &[f64], unit: &str) -> Option<String> {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo <= hi).then(|| {
        if (hi - lo).abs() < 0.005 * hi.abs().max(1e-9) {
            format!("{lo:.2}{unit}")
        } else {
            format!("{lo:.2}–{hi:.2}{unit}")
        }
    })
}

/// Speed-ups at the file's error over scenes of the curves at doubling samples that
/// `pick` selects (adaptive sampling has its own paragraph).
fn speedups(results: &[SceneResult], pick: &dyn Fn(&Curve) -> bool) -> Vec<f64> {
    results
        .iter()
        .flat_map(|r| {
            r.curves
                .iter()
                .filter(|c| c.variant.to_target.is_none() && pick(c))
                .filter_map(move |c| speedup_at_file_error(r, c).map(|s| s.0))
        })
        .collect()
}

/// The README's Benchmarks section: the summary table and a paragraph per technique.
pub fn readme_section(out: &Path, results: &[SceneResult], o: &Options, threads: usize) -> String {
    let mut s = format!(
        "Speed against error, every bundled scene (`turboray bench error`, {}; the full report with curves and plots is [{}]({})).\n\n{METHOD}\n\n{}\n",
        command_line(o, threads),
        out.join("REPORT.md").display(),
        out.join("REPORT.md").display(),
        summary_table(results)
    );
    let _ = write!(
        s,
        "Equal error on the full frame. {EQUAL}\n\n{}\n",
        equal_error_table(results)
    );
    let para = |s: &mut String, title: &str, v: Vec<f64>, buys: &str, costs: &str| {
        if let Some(r) = range(&v, "×") {
            let _ = writeln!(s, "- **{title}**: {buys} {r} the thesis's method's speed at equal error ({} scene–variant pairs). {costs}", v.len());
        }
    };
    para(
        &mut s,
        "Stratified and Sobol samples (nested loops)",
        speedups(results, &|c| {
            !c.variant.five_d
                && !c.variant.biased()
                && c.variant.sampler != turboray::sampling::SamplerKind::Random
        }),
        "The same rays, spread evenly:",
        "Cost: none per ray.",
    );
    para(
        &mut s,
        "5D ray tracing",
        speedups(results, &|c| c.variant.five_d && !c.variant.one_light_ray),
        "Pixel, lens and shutter drawn as one 5D sample instead of nested loops:",
        "Cost: none per ray; it needs antialiasing or a lens or a shutter to act on.",
    );
    para(
        &mut s,
        "5D Sobol with one shadow ray a light",
        speedups(results, &|c| c.variant.one_light_ray),
        "The light spread over the camera samples too:",
        "Cost: more camera rays for the same shadow noise.",
    );
    let bias: Vec<f64> = results
        .iter()
        .flat_map(|r| r.curves.iter().filter(|c| c.variant.prediction.is_some()))
        .filter_map(|c| c.bias.map(|b| b.bias / b.noise.max(1e-12)))
        .collect();
    para(
        &mut s,
        "Shadow prediction (25, 50, 75 % probes)",
        speedups(results, &|c| c.variant.prediction.is_some()),
        "Fewer shadow rays where the probes agree:",
        &format!(
            "Cost: a bias (the error left at high samples) of {} of its own noise at its most samples.",
            range(&bias, "×").unwrap_or_else(|| "—".into())
        ),
    );
    let cov: Vec<f64> = results
        .iter()
        .flat_map(|r| {
            r.curves
                .iter()
                .filter(|c| c.variant.mask && c.variant.to_target.is_none())
        })
        .filter_map(|c| {
            c.points
                .last()
                .and_then(|p| p.mask_coverage)
                .map(|v| v * 100.0)
        })
        .collect();
    para(
        &mut s,
        "Motion mask",
        speedups(results, &|c| c.variant.mask),
        &format!(
            "Full time samples only for the pixels it marks moving ({} of the pixels):",
            range(&cov, " %").unwrap_or_else(|| "—".into())
        ),
        "Cost: its mask rays, and a bias where motion it cannot see (reflections, shadows) is cut to one time.",
    );
    let gains: Vec<f64> = results
        .iter()
        .flat_map(|r| adaptive_gains(r).into_iter().map(|g| g.0))
        .collect();
    if let Some(g) = range(&gains, "×") {
        let _ = writeln!(s, "- **Adaptive sampling** (`render --target-error E --adaptive`): further passes only for the pixels whose estimate (over their 3×3 neighbourhood) is above E, after 32 camera samples a pixel for all: {g} the speed of uniform passes to the same error, over its points. Cost: none per ray; the even/odd estimate per pixel.");
    }
    let ratio = |what: &str| -> Vec<f64> {
        results
            .iter()
            .filter_map(|r| {
                let b = r
                    .speed
                    .iter()
                    .find(|v| v.what.starts_with("accel bvh,") && !v.what.ends_with("1 thread"))?;
                let x = r.speed.iter().find(|v| v.what.starts_with(what))?;
                Some(x.seconds / b.seconds.max(1e-9))
            })
            .collect()
    };
    if let Some(k) = range(&ratio("accel kdtree"), "×") {
        let _ = writeln!(s, "- **Structures** (speed only; the images are identical): the kd-tree takes {k} the wide BVH's render time, no structure {}.", range(&ratio("accel none"), "×").unwrap_or_else(|| "—".into()));
    }
    if let Some(t) = range(&ratio("accel bvh, 1 thread"), "×") {
        let _ = writeln!(
            s,
            "- **Threads**: one thread takes {t} the time of {threads}."
        );
    }
    let est: Vec<f64> = results
        .iter()
        .filter_map(|r| r.estimate.as_ref().map(|e| e.estimate / e.measured))
        .collect();
    if let Some(e) = range(&est, "") {
        let _ = writeln!(s, "- **The error estimate** of `--target-error` and the studio, over the measured error: {e}.");
    }
    s
}

const BEGIN: &str = "<!-- bench error: begin -->";
const END: &str = "<!-- bench error: end -->";

/// Replaces the README's text between the markers with the section.
pub fn update_readme(
    readme: &Path,
    out: &Path,
    results: &[SceneResult],
    o: &Options,
) -> Result<(), Failure> {
    let text = std::fs::read_to_string(readme)
        .map_err(|e| Failure::bad_input(format!("{}: {e}", readme.display())))?;
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        return Err(Failure::bad_input(format!(
            "{}: no `{BEGIN}` … `{END}` markers to put the section between",
            readme.display()
        )));
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = if o.threads == 0 { threads } else { o.threads };
    let rel = out
        .strip_prefix(readme.parent().unwrap_or(Path::new("")))
        .unwrap_or(out);
    let new = format!(
        "{}{BEGIN}\n{}{END}{}",
        &text[..a],
        readme_section(rel, results, o, threads),
        &text[b + END.len()..]
    );
    turboray::film::output::write_atomic(readme, new.as_bytes())
        .map_err(|e| Failure::failed(format!("{}: {e}", readme.display())))
}

#[cfg(test)]
mod tests {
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
