//! The error benchmark's report: `REPORT.md` (a summary, then per scene its curves, the
//! biased techniques' bias, the speed-only rows and the plot) and `results.csv` (every
//! render).

use super::curves::{
    adaptive_gains, best, biased_speedup_at_file_error, fastest_to, interpolate, speedup, thesis,
    thesis_at_file, Mark,
};
use super::{Options, SceneResult};
use crate::Failure;
use std::fmt::Write as _;
use std::path::Path;

pub fn plot_name(scene: &str) -> String {
    let stem = scene.strip_suffix(".ray").unwrap_or(scene);
    format!("{stem}-error-vs-time.png")
}

/// A biased curve's summary: its speed-up, or that it does not reach the error.
pub(super) fn fmt_biased(s: Result<(f64, Mark), f64>) -> String {
    match s {
        Ok(s) => fmt_speedup(Some(s)),
        Err(floor) if floor.is_finite() => format!("not reached (lowest {floor:.4})"),
        Err(_) => "—".into(),
    }
}

pub(super) fn fmt_speedup(s: Option<(f64, Mark)>) -> String {
    s.map_or("—".into(), |(v, m)| format!("{}{v:.2}×", m.prefix()))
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

pub(super) fn command_line(o: &Options, threads: usize) -> String {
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

pub(super) const METHOD: &str = "Errors are relative RMSE against each scene's reference (RMSE over all pixels and channels of the linear image, over the reference's mean), with the reference's own noise taken out; PSNR has a peak of 1. Time is render time (scene build apart). Speed-up at equal error: the thesis's method's time to the same error (random samples, nested loops, no heuristics; interpolated on its log–log curve, `~` where extrapolated) over the variant's time. spp: camera samples per pixel (nested loops without lens or shutter take passes).";

pub(super) const EQUAL: &str = "Times on the file's own frame size, scaled from the bench's by the count of pixels (`~` where a curve was extrapolated, `≤` where the variant's fewest samples already reach the error); each error's fastest unbiased variant, adaptive sampling included, named where it is not the one of the thesis's error; the thesis's times are from its AthlonXP 2600 of 2009.";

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
pub(super) fn range(v: &[f64], unit: &str) -> Option<String> {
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
