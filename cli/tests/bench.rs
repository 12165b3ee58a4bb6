//! The benchmarks' own measurements, checked against what they must find.

#[path = "../../tests/common/mod.rs"]
mod common;
use common::*;

#[test]
fn the_noise_benchmark_sees_independent_noise_fall_as_one_over_root_n() {
    // Random sampling: the variance of a pixel's mean is σ²/n, so 16 against 64 samples
    // per pixel must measure a variance ratio of 4, within 4 standard errors of the ratio
    // (propagated from the spread of the per-pixel squared differences).
    let text = |n: u32| {
        camera_effects_scene(
            &format!(r#"aa="1" raytrace5d="1" samples="{n}" sampler="random""#),
            r#"<DepthOfField distance="12" samples="1" fnumber="1.2"/>"#,
        )
        .replace(r#"width="24" height="18""#, r#"width="96" height="72""#)
    };
    let stats = |n: u32| {
        let m = turboray_cli::bench::measure_noise(&parse(&text(n)), 0, 1, 2).unwrap();
        let terms: Vec<f64> =
            m.a.iter()
                .zip(&m.b)
                .map(|(a, b)| (*a - *b).as_dvec3().length_squared() / 6.0)
                .collect();
        let k = terms.len() as f64;
        let mean = terms.iter().sum::<f64>() / k;
        let var = terms.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (k - 1.0);
        assert!((mean.sqrt() - m.noise).abs() < 1e-12 * m.noise.max(1.0));
        (mean, (var / k).sqrt())
    };
    let (v16, se16) = stats(16);
    let (v64, se64) = stats(64);
    let ratio = v16 / v64;
    let se = ratio * ((se16 / v16).powi(2) + (se64 / v64).powi(2)).sqrt();
    assert!(
        (ratio - 4.0).abs() < 4.0 * se && se < 0.25,
        "variance ratio {ratio:.3} ± {se:.3}"
    );
}

mod error_report {
    use super::common::camera_effects_scene;
    use std::path::{Path, PathBuf};
    use std::process::Command;

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!(
            "turboray-bench-error-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn scene(dir: &Path, colour: &str) -> PathBuf {
        let text = camera_effects_scene(
            r#"aa="1""#,
            r#"<DepthOfField distance="9" samples="2" fnumber="2"/><MotionBlur samples="2" fast="1"/>"#,
        )
        .replace(r#"<Diffuse r="0.8" g="0.2" b="0.1"/>"#, colour);
        let p = dir.join("tiny.ray");
        std::fs::write(&p, text).unwrap();
        p
    }

    fn bench(scene: &Path, out: &Path, cache: &Path, extra: &[&str]) -> std::process::Output {
        bench_with(scene, out, cache, "0.3", extra)
    }

    fn bench_with(
        scene: &Path,
        out: &Path,
        cache: &Path,
        reference_s: &str,
        extra: &[&str],
    ) -> std::process::Output {
        Command::new(env!("CARGO_BIN_EXE_turboray"))
            .args(["bench", "error"])
            .arg(scene)
            .arg("--out")
            .arg(out)
            .arg("--cache")
            .arg(cache)
            .args([
                "--budget",
                "0.4",
                "--reference-budget",
                reference_s,
                "--threads",
                "2",
            ])
            .args(extra)
            .output()
            .unwrap()
    }

    fn report(out: &Path) -> String {
        std::fs::read_to_string(out.join("REPORT.md")).unwrap()
    }

    #[test]
    fn the_error_report_caches_its_reference_and_measures_every_technique() {
        let d = dir("cache");
        let (out, cache) = (d.join("out"), d.join("cache"));
        let s = scene(&d, r#"<Diffuse r="0.8" g="0.2" b="0.1"/>"#);
        let o = bench(&s, &out, &cache, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let first = report(&out);
        assert!(first.contains("(computed)"), "{first}");
        for v in [
            "thesis: random, nested",
            "5D sobol",
            "prediction 50 %",
            "motion mask",
            "accel kdtree",
        ] {
            assert!(first.contains(v), "{v} missing from the report");
        }
        // Every row of the CSV has its measurements; the plot is a real image.
        let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        assert!(rows.len() >= 9, "{csv}");
        for r in &rows {
            let rel: f64 = r.rsplit(',').nth(4).unwrap().parse().unwrap();
            assert!(rel.is_finite() && rel > 0.0, "{r}");
        }
        let png = image::open(out.join("tiny-error-vs-time.png")).unwrap();
        assert_eq!((png.width(), png.height()), (900, 600));
        // The second run reuses the reference; a changed scene has another.
        let o = bench(&s, &out, &cache, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(report(&out).contains("(reused)"), "{}", report(&out));
        let key = |r: &str| {
            r.split("key `")
                .nth(1)
                .map(|k| k[..16].to_string())
                .unwrap()
        };
        scene(&d, r#"<Diffuse r="0.2" g="0.8" b="0.1"/>"#);
        let o = bench(&s, &out, &cache, &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let changed = report(&out);
        assert!(changed.contains("(computed)"), "{changed}");
        assert_ne!(key(&first), key(&changed));
        // A larger budget refines the cached reference rather than starting again.
        let o = bench_with(&s, &out, &cache, "0.6", &[]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(report(&out).contains("(refined)"));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn the_readme_section_goes_between_its_markers() {
        let d = dir("readme");
        let (out, cache) = (d.join("out"), d.join("cache"));
        let s = scene(&d, r#"<Diffuse r="0.8" g="0.2" b="0.1"/>"#);
        let readme = d.join("README.md");
        std::fs::write(
            &readme,
            "# T\n\nbefore\n<!-- bench error: begin -->\nold\n<!-- bench error: end -->\nafter\n",
        )
        .unwrap();
        let o = bench(&s, &out, &cache, &["--readme", readme.to_str().unwrap()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&readme).unwrap();
        assert!(text.starts_with("# T\n\nbefore\n<!-- bench error: begin -->\n"));
        assert!(text.ends_with("<!-- bench error: end -->\nafter\n"));
        assert!(
            !text.contains("old")
                && text.contains("tiny.ray")
                && text.contains("**5D ray tracing**"),
            "{text}"
        );
        // Without markers: bad input, the file left as it was.
        std::fs::write(&readme, "no markers\n").unwrap();
        let o = bench(&s, &out, &cache, &["--readme", readme.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(std::fs::read_to_string(&readme).unwrap(), "no markers\n");
        let _ = std::fs::remove_dir_all(&d);
    }
}
