//! Monte Carlo estimators against analytic values, with tolerances from their variance
//! and fixed seeds.

mod common;
use common::*;
use glam::Vec3;
use turboray::render::integrator::perturb;
use turboray::sampling::warp::ShutterCurve;
use turboray::sampling::SamplerKind;
use turboray::sampling::{unit, Pattern};

/// Quadrature over the unit disc in polar coordinates (midpoint rule, f64).
fn disc_integral(f: impl Fn(f64, f64) -> f64, n: usize) -> f64 {
    let mut s = 0.0;
    for i in 0..n {
        let r = (i as f64 + 0.5) / n as f64;
        for j in 0..n {
            let th = (j as f64 + 0.5) / n as f64 * std::f64::consts::TAU;
            s += f(r * th.cos(), r * th.sin()) * r;
        }
    }
    s * (1.0 / n as f64) * (std::f64::consts::TAU / n as f64) / std::f64::consts::PI
}

/// A floor point P at the origin (N = +y) under a sphere light of radius R at height H;
/// from P the light's sample disc is horizontal. An occluder at height h covers z < c, so
/// the sample (x, H, z) is hidden iff z·h/H < c. P's pixel value is Kd·C·E[vis·N·L].
const PENUMBRA: (f64, f64, f64, f64) = (2.0, 10.0, 5.0, 0.4);

/// E[vis·N·L], E[(vis·N·L)²] and E[N·L] (no occluder) at the penumbra point, by quadrature.
fn penumbra_moments() -> (f64, f64, f64) {
    let (r, hgt, h, c) = PENUMBRA;
    let z0 = c * hgt / h;
    let f = |x: f64, z: f64| hgt / (hgt * hgt + x * x + z * z).sqrt();
    let g = |x: f64, z: f64| if z * r >= z0 { f(x * r, z * r) } else { 0.0 };
    (
        disc_integral(g, 2000),
        disc_integral(|x, z| g(x, z).powi(2), 2000),
        disc_integral(|x, z| f(x * r, z * r), 2000),
    )
}

/// The penumbra scene: its centre pixel (1, 1) sees P.
fn penumbra_scene(light_samples: u32, render_attrs: &str) -> String {
    let (r, hgt, h, c) = PENUMBRA;
    format!(
        r#"<TurboRAY>
  <Materials><Material name="d"><Diffuse r="1" g="1" b="1"/></Material></Materials>
  <Scene>
    <Triangle material="d"><Vertex x="-100" y="0" z="-100"/><Vertex x="-100" y="0" z="100"/><Vertex x="100" y="0" z="100"/></Triangle>
    <Triangle material="d"><Vertex x="-100" y="0" z="-100"/><Vertex x="100" y="0" z="100"/><Vertex x="100" y="0" z="-100"/></Triangle>
    <Triangle material="d"><Vertex x="-50" y="{h}" z="-50"/><Vertex x="50" y="{h}" z="-50"/><Vertex x="0" y="{h}" z="{c}"/></Triangle>
    <Triangle material="d"><Vertex x="-50" y="{h}" z="-50"/><Vertex x="-50" y="{h}" z="{c}"/><Vertex x="0" y="{h}" z="{c}"/></Triangle>
    <Triangle material="d"><Vertex x="50" y="{h}" z="-50"/><Vertex x="50" y="{h}" z="{c}"/><Vertex x="0" y="{h}" z="{c}"/></Triangle>
    <SphereLight radius="{r}" samples="{light_samples}"><Color r="1" g="1" b="1"/><Translate x="0" y="{hgt}" z="0"/></SphereLight>
  </Scene>
  <Render width="3" height="3" depth="0" {render_attrs}>
    <Camera fov="10"><Position x="0" y="1" z="4"/><LookAt x="0" y="0" z="0"/></Camera>
  </Render>
</TurboRAY>"#
    )
}

#[test]
fn partly_hidden_sphere_light_matches_the_analytic_value() {
    let (mean, mean_sq, unblocked) = penumbra_moments();
    let var = mean_sq - mean * mean;
    let samples = 65536u32;
    let text = penumbra_scene(samples, r#"sampler="random" seed="5""#);
    let out = render_text(&text, 1);
    let got = out.film.get(1, 1).x as f64;
    let sigma = (var / samples as f64).sqrt();
    assert!(
        (got - mean).abs() < 4.0 * sigma + 1e-5,
        "estimate {got}, analytic {mean} ± {sigma}"
    );
    // The occluder really hides part of the light (not a trivial 0 or 1).
    assert!(mean < 0.8 * unblocked && mean > 0.2 * unblocked);
}

/// Intensity-weighted second moment (about the centroid) of a film, in pixels².
fn spread(film: &turboray::film::Film) -> (f64, f64, f64) {
    let (mut s, mut sx, mut sy, mut sxx) = (0.0, 0.0, 0.0, 0.0);
    for y in 0..film.height {
        for x in 0..film.width {
            let v = film.get(x, y).x as f64;
            let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
            s += v;
            sx += v * fx;
            sy += v * fy;
            sxx += v * (fx * fx + fy * fy);
        }
    }
    let (cx, cy) = (sx / s, sy / s);
    (sxx / s - cx * cx - cy * cy, cx, cy)
}

#[test]
fn depth_of_field_circle_of_confusion() {
    // A tiny white sphere on the axis at distance Z; focus at F; lens radius R = focal/(2N).
    // Its image is a disc of radius ρ = R·|1/F − 1/Z|·W/(2·tan(fov/2)) pixels, whose
    // second moment about the centre is ρ²/2.
    let (w, fov, focal, fnum, f_dist) = (81u32, 20.0f64, 4.0f64, 1.0f64, 20.0f64);
    let lens_r = focal / (2.0 * fnum);
    let sr = 0.15f64;
    let scene = |z: f64| {
        format!(
            r#"<TurboRAY>
  <Materials><Material name="w"><Ambient r="1" g="1" b="1"/></Material></Materials>
  <Scene><Sphere radius="{sr}" material="w"><Translate x="0" y="0" z="{z}"/></Sphere></Scene>
  <Render width="{w}" height="{w}" aa="1" sampler="sobol" depth="0">
    <Camera fov="{fov}" focal="{focal}"/>
    <DepthOfField distance="{f_dist}" samples="256" fnumber="{fnum}"/>
  </Render>
</TurboRAY>"#
        )
    };
    let px = w as f64 / (2.0 * (fov.to_radians() / 2.0).tan());
    for z in [f_dist, 14.0, 30.0] {
        let film = render_text(&scene(z), 2).film;
        let (m2, cx, cy) = spread(&film);
        let rho = lens_r * (1.0 / f_dist - 1.0 / z).abs() * px;
        // The sphere's own image and the pixel footprint add a small known spread.
        let sphere_px = sr / z * px;
        let expect = rho * rho / 2.0 + sphere_px * sphere_px / 2.0 + 1.0 / 6.0;
        assert!(
            (cx - w as f64 / 2.0).abs() < 0.05 && (cy - w as f64 / 2.0).abs() < 0.05,
            "centroid {cx},{cy}"
        );
        if z == f_dist {
            assert!(
                (m2 / expect - 1.0).abs() < 0.1,
                "in focus: second moment {m2}, expected {expect} px²"
            );
        } else {
            assert!(rho > 4.0, "the test needs a visible blur, ρ = {rho}");
            assert!(
                (m2 / expect - 1.0).abs() < 0.05,
                "z={z}: second moment {m2}, thin lens predicts {expect}"
            );
        }
    }
}

#[test]
fn moving_sphere_covers_a_pixel_for_its_shutter_weight() {
    // The sphere moves along x from −L to +L over [0, 1]; the centre pixel's ray is covered
    // while |x(t)| < r, i.e. for t in ((L − r)/2L, (L + r)/2L).
    let (l, r, ramp) = (4.0f32, 1.0f32, 0.3f32);
    let n = 4096u32;
    let text = format!(
        r#"<TurboRAY>
  <Materials><Material name="w"><Ambient r="1" g="1" b="1"/></Material></Materials>
  <Scene><Sphere radius="{r}" material="w"><Motion>
    <Key time="0"><Translate x="{}" y="0" z="10"/></Key><Key time="1"><Translate x="{l}" y="0" z="10"/></Key>
  </Motion></Sphere></Scene>
  <Render width="3" height="3" depth="0" sampler="random" seed="9">
    <MotionBlur samples="{n}" open="0" close="1" ramp="{ramp}"/>
  </Render>
</TurboRAY>"#,
        -l
    );
    let got = render_text(&text, 1).film.get(1, 1).x as f64;
    let curve = ShutterCurve {
        open: 0.0,
        close: 1.0,
        ramp,
    };
    let p = curve.weight_between((l - r) / (2.0 * l), (l + r) / (2.0 * l));
    let sigma = (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (got - p).abs() < 4.0 * sigma,
        "covered {got}, trapezoid predicts {p} ± {sigma}"
    );
    // The ramp matters here: a box shutter would predict r/L.
    assert!((p - (r / l) as f64).abs() > 4.0 * sigma);
}

#[test]
fn shutter_samples_fit_the_trapezoid() {
    let curve = ShutterCurve {
        open: 0.5,
        close: 2.5,
        ramp: 0.25,
    };
    let n = 200_000u32;
    let bins = 40usize;
    let mut hist = vec![0u32; bins];
    let pat = Pattern::new(SamplerKind::Random, 1234, n);
    for i in 0..n {
        let t = curve.sample(pat.get1(i, 0));
        let b = (((t - 0.5) / 2.0) * bins as f32) as usize;
        hist[b.min(bins - 1)] += 1;
    }
    let mut chi2 = 0.0;
    for (k, &h) in hist.iter().enumerate() {
        let a = 0.5 + 2.0 * k as f32 / bins as f32;
        let b = 0.5 + 2.0 * (k + 1) as f32 / bins as f32;
        let e = curve.weight_between(a, b) * n as f64;
        chi2 += (h as f64 - e).powi(2) / e;
    }
    // χ² critical value for 39 degrees of freedom at p = 0.001.
    assert!(chi2 < 72.05, "chi-square {chi2}");
}

#[test]
fn glossy_lobe_has_the_dispersion_of_the_format() {
    // P' = normalize(P + d·(x·Lx + y·Ly)), x, y uniform in [−½, ½]: the tangent offsets of
    // P'/(P'·P) are d·x and d·y, with variance d²/12 each.
    let p = Vec3::new(0.3, -0.5, 0.81).normalize();
    let (lx, ly) = turboray::sampling::warp::orthonormal_basis(p);
    let d = 0.5f32;
    let n = 100_000;
    let (mut sx, mut sxx, mut sy, mut syy) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let h = turboray::sampling::hash2(77, i);
        let w = perturb(p, d, [unit(h), unit(turboray::sampling::hash2(h, 1))]);
        let q = w / w.dot(p) - p;
        let (x, y) = (q.dot(lx) as f64, q.dot(ly) as f64);
        assert!(x.abs() <= d as f64 / 2.0 + 1e-5 && y.abs() <= d as f64 / 2.0 + 1e-5);
        sx += x;
        sxx += x * x;
        sy += y;
        syy += y * y;
    }
    let var = (d * d) as f64 / 12.0;
    // Standard error of a sample variance of a uniform: sqrt((μ4 − σ⁴)/n), μ4 = d⁴/80.
    let se = (((d as f64).powi(4) / 80.0 - var * var) / n as f64).sqrt();
    for (s, ss) in [(sx, sxx), (sy, syy)] {
        let m = s / n as f64;
        let v = ss / n as f64 - m * m;
        assert!(m.abs() < 4.0 * (var / n as f64).sqrt());
        assert!((v - var).abs() < 4.0 * se, "variance {v}, expected {var}");
    }
}

/// Per-pixel mean luminance and the variance of that mean, from independent seeds.
fn seeded_mean(render_attrs: &str, body: &str, seeds: u64) -> Vec<(f64, f64)> {
    let films: Vec<_> = (0..seeds)
        .map(|seed| {
            render_text(
                &camera_effects_scene(&format!(r#"{render_attrs} seed="{seed}""#), body),
                2,
            )
            .film
        })
        .collect();
    (0..films[0].pixels.len())
        .map(|i| {
            let v: Vec<f64> = films
                .iter()
                .map(|f| turboray::film::luminance(f.pixels[i].mean) as f64)
                .collect();
            let m = v.iter().sum::<f64>() / seeds as f64;
            let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (seeds as f64 - 1.0);
            (m, var / seeds as f64)
        })
        .collect()
}

#[test]
fn five_d_and_nested_converge_to_the_same_image() {
    // Nested samples of one pixel are correlated (time samples share their AA and lens
    // sample), so error bars come from independent seeds, not from one render's variance.
    let body = r#"<DepthOfField distance="9" samples="4" fnumber="1.2"/><MotionBlur samples="4" ramp="0.2"/>"#;
    let nested = seeded_mean(r#"aa="1" sampler="stratified""#, body, 16);
    let five = seeded_mean(
        r#"aa="1" raytrace5d="1" samples="1024" sampler="sobol""#,
        body,
        4,
    );
    let (mut z2, mut k) = (0.0, 0);
    for ((a, va), (b, vb)) in nested.iter().zip(&five) {
        if va + vb > 1e-12 {
            z2 += (a - b).powi(2) / (va + vb);
            k += 1;
        } else {
            assert!(
                (a - b).abs() < 1e-4,
                "constant pixels must agree: {a} vs {b}"
            );
        }
    }
    let mean_z2 = z2 / k as f64;
    eprintln!("5D vs nested: mean z² = {mean_z2:.3} over {k} pixels");
    // Unbiased: E[z²] ≈ 15/13 for a t statistic with 15 degrees of freedom. A bias of a
    // few standard errors in many pixels would push it far above 1.6.
    assert!(
        k > 200 && mean_z2 < 1.6,
        "mean z² = {mean_z2} over {k} pixels"
    );
}

fn rmse(a: &turboray::film::Film, b: &turboray::film::Film) -> f64 {
    let s: f64 = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(p, q)| ((p.mean - q.mean).length_squared()) as f64)
        .sum();
    (s / a.pixels.len() as f64).sqrt()
}

#[test]
fn stratified_and_sobol_beat_random_at_equal_samples() {
    let body = r#"<DepthOfField distance="9" samples="16" fnumber="1.2"/><MotionBlur samples="16" ramp="0.2"/>"#;
    let reference = render_text(
        &camera_effects_scene(
            r#"aa="1" raytrace5d="1" samples="4096" sampler="sobol" seed="99""#,
            body,
        ),
        2,
    )
    .film;
    let err = |sampler: &str| {
        // Average over seeds so that one lucky seed cannot decide.
        let mut e = 0.0;
        for seed in 0..3 {
            let f = render_text(
                &camera_effects_scene(
                    &format!(
                        r#"aa="1" raytrace5d="1" samples="64" sampler="{sampler}" seed="{seed}""#
                    ),
                    body,
                ),
                2,
            )
            .film;
            e += rmse(&f, &reference);
        }
        e / 3.0
    };
    let (random, stratified, sobol) = (err("random"), err("stratified"), err("sobol"));
    eprintln!("RMSE at 64 spp: random {random:.5}, stratified {stratified:.5}, sobol {sobol:.5}");
    assert!(
        stratified < random * 0.9,
        "stratified {stratified} vs random {random}"
    );
    assert!(sobol < random * 0.8, "sobol {sobol} vs random {random}");
}

#[test]
fn sobol_spreads_a_pixels_shadow_samples_over_the_light_across_its_camera_samples() {
    // The penumbra point of the test above, seen by 64 identical camera rays (no AA) with
    // one shadow sample each. Independent samples give the binomial variance; with Sobol
    // the 64 samples are one padded sequence over the light, so the variance across seeds
    // must fall far below (a stratified 2-D estimate of an edge: about n^-1.5 against n^-1).
    let (mean, _, _) = penumbra_moments();
    let scene = |sampler: &str, seed: u64| {
        penumbra_scene(
            1,
            &format!(r#"raytrace5d="1" samples="64" sampler="{sampler}" seed="{seed}""#),
        )
    };
    let seeds = 48u64;
    let estimates = |sampler: &str| -> Vec<f64> {
        (0..seeds)
            .map(|s| render_text(&scene(sampler, s), 1).film.get(1, 1).x as f64)
            .collect()
    };
    let moments = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
        (m, var)
    };
    let (m_sobol, var_sobol) = moments(&estimates("sobol"));
    let (m_random, var_random) = moments(&estimates("random"));
    // Both unbiased: each mean within 4 standard errors of the analytic value.
    for (m, var) in [(m_sobol, var_sobol), (m_random, var_random)] {
        let se = (var / seeds as f64).sqrt();
        assert!((m - mean).abs() < 4.0 * se + 1e-4, "{m} vs {mean} ± {se}");
    }
    // Equal variances would put this ratio of two 47-dof sample variances below 1/3 with
    // probability < 1e-4; the padded sequence is expected near 1/8.
    assert!(
        var_sobol < var_random / 3.0,
        "sobol variance {var_sobol:.3e}, random {var_random:.3e}"
    );
}

/// A floor point P at the origin (N = +y) under a square rectangle light [−R, R]² at height
/// H (A→B along x, A→D along z); an occluder at height h hides the samples (x, H, z) with
/// x < x0. P's pixel value is Kd·C·E[vis·N·L], N·L = H/|L|.
const RECT: (f64, f64, f64) = (2.0, 10.0, 5.0);

/// E[vis·N·L], E[(vis·N·L)²] and E[N·L] at P, by quadrature over the light's square.
fn rect_moments(x0: f64) -> (f64, f64, f64) {
    let (r, hgt, _) = RECT;
    let n = 2000;
    let (mut m, mut m2, mut all) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let x = -r + 2.0 * r * (i as f64 + 0.5) / n as f64;
        for j in 0..n {
            let z = -r + 2.0 * r * (j as f64 + 0.5) / n as f64;
            let f = hgt / (hgt * hgt + x * x + z * z).sqrt();
            all += f;
            if x >= x0 {
                m += f;
                m2 += f * f;
            }
        }
    }
    let k = (n * n) as f64;
    (m / k, m2 / k, all / k)
}

/// The rectangle-light scene: its centre pixel (1, 1) sees P. The occluder's edge lies
/// over x = x0·h/H, so it hides exactly the samples with x < x0.
fn rect_scene(x0: f64, light_samples: u32, render_attrs: &str) -> String {
    let (r, hgt, h) = RECT;
    let e = x0 * h / hgt;
    format!(
        r#"<TurboRAY>
  <Materials><Material name="d"><Diffuse r="1" g="1" b="1"/></Material></Materials>
  <Scene>
    <Triangle material="d"><Vertex x="-100" y="0" z="-100"/><Vertex x="-100" y="0" z="100"/><Vertex x="100" y="0" z="100"/></Triangle>
    <Triangle material="d"><Vertex x="-100" y="0" z="-100"/><Vertex x="100" y="0" z="100"/><Vertex x="100" y="0" z="-100"/></Triangle>
    <Triangle material="d"><Vertex x="{e}" y="{h}" z="-50"/><Vertex x="-50" y="{h}" z="-50"/><Vertex x="{e}" y="{h}" z="50"/></Triangle>
    <Triangle material="d"><Vertex x="-50" y="{h}" z="-50"/><Vertex x="-50" y="{h}" z="50"/><Vertex x="{e}" y="{h}" z="50"/></Triangle>
    <RectangleLight samples="{light_samples}"><Vertex x="-{r}" y="{hgt}" z="-{r}"/><Vertex x="{r}" y="{hgt}" z="-{r}"/><Vertex x="{r}" y="{hgt}" z="{r}"/><Vertex x="-{r}" y="{hgt}" z="{r}"/><Color r="1" g="1" b="1"/></RectangleLight>
  </Scene>
  <Render width="3" height="3" depth="0" {render_attrs}>
    <Camera fov="10"><Position x="0" y="1" z="4"/><LookAt x="0" y="0" z="0"/></Camera>
  </Render>
</TurboRAY>"#
    )
}

/// Mean and standard error over seeds of the centre pixel of `scene(seed)`.
fn over_seeds(seeds: u64, scene: impl Fn(u64) -> String) -> (f64, f64) {
    let v: Vec<f64> = (0..seeds)
        .map(|s| render_text(&scene(s), 1).film.get(1, 1).x as f64)
        .collect();
    let m = v.iter().sum::<f64>() / seeds as f64;
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
    (m, (var / seeds as f64).sqrt())
}

#[test]
fn partly_hidden_rectangle_light_matches_the_analytic_value() {
    let (mean, mean_sq, unblocked) = rect_moments(0.3);
    let var = mean_sq - mean * mean;
    // One render with many independent samples: the binomial-like variance is known.
    let samples = 65536u32;
    let got = render_text(&rect_scene(0.3, samples, r#"sampler="random" seed="3""#), 1)
        .film
        .get(1, 1)
        .x as f64;
    let sigma = (var / samples as f64).sqrt();
    assert!(
        (got - mean).abs() < 4.0 * sigma + 1e-5,
        "estimate {got}, analytic {mean} ± {sigma}"
    );
    assert!(mean < 0.8 * unblocked && mean > 0.2 * unblocked);
    // Stratified and Sobol samples over the rectangle are unbiased too (error bars from
    // independent seeds).
    for sampler in ["stratified", "sobol"] {
        let (m, se) = over_seeds(64, |s| {
            rect_scene(0.3, 16, &format!(r#"sampler="{sampler}" seed="{s}""#))
        });
        assert!(
            (m - mean).abs() < 4.0 * se + 1e-4,
            "{sampler}: {m} ± {se}, analytic {mean}"
        );
    }
}

#[test]
fn shadow_prediction_is_unbiased_where_the_light_is_partly_hidden() {
    // At P the occluder hides the light's samples with x < x0 (here along the grid's
    // columns): the probes must straddle that edge, so that the point is found to be in
    // penumbra and every sample is cast. Probes lined up along the edge would all see
    // the light (or none), and the point would be taken as fully lit (or shadowed).
    for x0 in [0.0, 0.3, -1.0, 1.0] {
        let (mean, _, _) = rect_moments(x0);
        for (samples, prediction) in [(16u32, 0.25f32), (16, 0.5), (48, 0.25), (48, 0.5), (9, 0.5)]
        {
            for sampler in ["stratified", "sobol", "random"] {
                let (m, se) = over_seeds(48, |s| {
                    rect_scene(
                        x0,
                        samples,
                        &format!(
                            r#"sampler="{sampler}" seed="{s}">
    <SoftShadows prediction="{prediction}"/><X"#
                        ),
                    )
                    .replace("<X>", "")
                });
                assert!(
                (m - mean).abs() < 4.0 * se + 1e-4,
                "x0 {x0}, {samples} samples, prediction {prediction}, {sampler}: {m} ± {se}, analytic {mean}"
            );
            }
        }
    }
}

/// A floor at the origin seen by the centre pixel along d = (0, −1, 4)/√17, with a lobe
/// (reflection or refraction of index 1) of `n` rays and dispersion `disp`, and a white
/// wall perpendicular to the lobe's ideal direction P at distance `dist`, covering the
/// lateral offsets u ≥ `edge` along Lx (the basis the perturbation uses). A lobe ray
/// normalize(P + disp·(x·Lx + y·Ly)) meets that plane at offsets dist·disp·(x, y), so the
/// pixel is the fraction of rays with x ≥ edge/(dist·disp): ½ − edge/(dist·disp).
fn lobe_scene(refraction: bool, n: u32, disp: f32, dist: f32, edge: f32, attrs: &str) -> String {
    let d = Vec3::new(0.0, -1.0, 4.0).normalize();
    let p = if refraction {
        d
    } else {
        Vec3::new(d.x, -d.y, d.z)
    };
    let (lx, ly) = turboray::sampling::warp::orthonormal_basis(p);
    let c = p * dist;
    let corner = |u: f32, v: f32| {
        let q = c + lx * u + ly * v;
        format!(r#"<Vertex x="{}" y="{}" z="{}"/>"#, q.x, q.y, q.z)
    };
    let (far, side) = (200.0, 200.0);
    let wall = format!(
        r#"<Triangle material="w">{}{}{}</Triangle><Triangle material="w">{}{}{}</Triangle>"#,
        corner(edge, -side),
        corner(far, -side),
        corner(far, side),
        corner(edge, -side),
        corner(far, side),
        corner(edge, side)
    );
    let lobe = if refraction {
        format!(r#"<Refraction r="1" g="1" b="1" index="1" samples="{n}" dispersion="{disp}"/>"#)
    } else {
        format!(r#"<Reflection r="1" g="1" b="1" samples="{n}" dispersion="{disp}"/>"#)
    };
    format!(
        r#"<TurboRAY>
  <Materials><Material name="m">{lobe}</Material><Material name="w"><Ambient r="1" g="1" b="1"/></Material></Materials>
  <Scene>
    <Triangle material="m"><Vertex x="-500" y="0" z="-500"/><Vertex x="-500" y="0" z="500"/><Vertex x="500" y="0" z="500"/></Triangle>
    <Triangle material="m"><Vertex x="-500" y="0" z="-500"/><Vertex x="500" y="0" z="500"/><Vertex x="500" y="0" z="-500"/></Triangle>
    {wall}
  </Scene>
  <Render width="3" height="3" depth="1" {attrs}>
    <Camera fov="10"><Position x="0" y="1" z="-4"/><LookAt x="0" y="0" z="0"/></Camera>
  </Render>
</TurboRAY>"#
    )
}

#[test]
fn glossy_and_translucent_lobes_in_a_render_follow_the_format() {
    let (disp, dist, edge) = (0.3f32, 10.0f32, 0.5f32);
    let p = 0.5 - (edge / (dist * disp)) as f64;
    for refraction in [false, true] {
        // One render, many independent rays: a binomial proportion.
        let n = 65536u32;
        let got = render_text(
            &lobe_scene(
                refraction,
                n,
                disp,
                dist,
                edge,
                r#"sampler="random" seed="4""#,
            ),
            1,
        )
        .film
        .get(1, 1)
        .x as f64;
        let sigma = (p * (1.0 - p) / n as f64).sqrt();
        assert!(
            (got - p).abs() < 4.0 * sigma,
            "refraction {refraction}: {got}, the format's lobe gives {p} ± {sigma}"
        );
        // Stratified and Sobol lobes are unbiased too (error bars from seeds).
        for sampler in ["stratified", "sobol"] {
            let (m, se) = over_seeds(48, |s| {
                lobe_scene(
                    refraction,
                    64,
                    disp,
                    dist,
                    edge,
                    &format!(r#"sampler="{sampler}" seed="{s}""#),
                )
            });
            assert!(
                (m - p).abs() < 4.0 * se + 1e-4,
                "refraction {refraction}, {sampler}: {m} ± {se}, expected {p}"
            );
        }
    }
}
