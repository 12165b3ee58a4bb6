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
