//! The README's Benchmarks section, made from the sweep's results and put between its
//! markers.

use super::curves::{adaptive_gains, speedup_at_file_error};
use super::report::{command_line, equal_error_table, range, summary_table, EQUAL, METHOD};
use super::{Curve, Options, SceneResult};
use crate::Failure;
use std::fmt::Write as _;
use std::path::Path;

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
    para(
        &mut s,
        "Exact light where nothing can block it",
        speedups(results, &|c| c.variant.exact_unblocked && c.variant.to_target.is_none()),
        "An area light's diffuse light integrated in closed form where the occluder test proves it unblocked and no highlight reaches it, no samples drawn there:",
        "Cost: the occluder test a point and light; none where the light may be blocked, which is sampled as before.",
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
