//! Monte Carlo estimators against analytic values, with tolerances from their variance
//! and fixed seeds.

mod common;
use common::*;
use glam::Vec3;
use turboray::render::surface::perturb;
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

/// Pixel (1, 1) of `scene(render attributes)`, lit by one light of 9 samples nothing can
/// block, whose N·L has mean `mean` and mean square `mean_sq`: exact gives the mean to
/// f32 rounding with no sample drawn; sampled draws all 81 and agrees within 4 σ.
fn exact_and_sampled_agree(scene: impl Fn(&str) -> String, mean: f64, mean_sq: f64) {
    let exact = render_text(&scene(r#"seed="5""#), 1);
    let got = exact.film.get(1, 1).x as f64;
    assert!((got - mean).abs() < 1e-5, "exact {got}, quadrature {mean}");
    let c = exact.counters;
    assert!(c.light_samples_integrated >= 9, "{c:?}");
    assert_eq!(c.shadow + c.shadow_facing_away, 0, "{c:?}");
    let sampled = render_text(
        &scene(r#"sampler="random" seed="5" unblocked="sampled""#),
        1,
    );
    let got = sampled.film.get(1, 1).x as f64;
    let sigma = ((mean_sq - mean * mean) / 9.0).sqrt();
    assert!(
        (got - mean).abs() < 4.0 * sigma + 1e-5,
        "sampled {got}, {mean} ± {sigma}"
    );
    assert_eq!(sampled.counters.light_samples_integrated, 0);
    assert_eq!(sampled.counters.shadow, 9 * 9, "{:?}", sampled.counters);
}

/// With the occluder taken out of the penumbra scene, nothing can block the light from P:
/// `unblocked="exact"` (the default) gives the sampled N·L's expectation there (the
/// quadrature's, to f32 rounding) without drawing a sample, and `unblocked="sampled"`
/// draws them and agrees within its noise.
#[test]
fn an_unblocked_sphere_light_is_integrated_to_the_sampled_mean() {
    let (r, hgt, h, _) = PENUMBRA;
    let f = |x: f64, z: f64| hgt / (hgt * hgt + x * x * r * r + z * z * r * r).sqrt();
    let (mean, mean_sq) = (
        disc_integral(f, 2000),
        disc_integral(|x, z| f(x, z).powi(2), 2000),
    );
    let without_occluder = |attrs: &str| -> String {
        let occluder = format!(r#"y="{h}""#);
        penumbra_scene(9, attrs)
            .lines()
            .filter(|l| !l.contains(&occluder))
            .collect::<Vec<_>>()
            .join("\n")
    };
    exact_and_sampled_agree(without_occluder, mean, mean_sq);
}

/// A rectangle light over P (4 × 2, off-centre and tilted): `unblocked="exact"` gives
/// the mean of N·L over its area (a midpoint rule at four million points) without a
/// sample; sampled, its samples agree within their noise. With one sample a point the
/// light is sampled even so (the closed form costs more than the ray it saves).
#[test]
fn an_unblocked_rectangle_light_is_integrated_to_the_sampled_mean() {
    let (a, ab, ad) = ([-1.0, 6.0, -0.5], [4.0, 1.0, 0.0], [0.0, 0.0, 2.0]);
    let point = |u: f64, v: f64| [0, 1, 2].map(|k| a[k] + ab[k] * u + ad[k] * v);
    let (mut mean, mut mean_sq, n) = (0.0, 0.0, 2000);
    for i in 0..n {
        for j in 0..n {
            let y = point((i as f64 + 0.5) / n as f64, (j as f64 + 0.5) / n as f64);
            let ndl = y[1] / (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
            mean += ndl;
            mean_sq += ndl * ndl;
        }
    }
    let cells = (n * n) as f64;
    let (mean, mean_sq) = (mean / cells, mean_sq / cells);
    let scene = |samples: u32, attrs: &str| {
        let v = |p: [f64; 3]| format!(r#"<Vertex x="{}" y="{}" z="{}"/>"#, p[0], p[1], p[2]);
        let corners = [
            point(0.0, 0.0),
            point(1.0, 0.0),
            point(1.0, 1.0),
            point(0.0, 1.0),
        ];
        let light: String = corners.map(v).concat();
        penumbra_scene(1, attrs)
            .lines()
            .filter(|l| !l.contains(r#"y="5""#))
            .map(|l| match l.contains("SphereLight") {
                true => format!(
                    r#"<RectangleLight samples="{samples}">{light}<Color r="1" g="1" b="1"/></RectangleLight>"#
                ),
                false => l.to_string(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    exact_and_sampled_agree(|attrs| scene(9, attrs), mean, mean_sq);
    let one = render_text(&scene(1, r#"seed="5""#), 1).counters;
    assert_eq!(
        (one.light_samples_integrated, one.shadow),
        (0, 9),
        "{one:?}"
    );
    // A light written with 9 samples, cut to one as the studio's preview cuts it, is
    // integrated as its render will be.
    let capped = turboray::render::RenderOptions {
        sample_cap: Some(1),
        ..Default::default()
    };
    let built = turboray::render::RenderScene::build(&parse(&scene(9, r#"seed="5""#)), &capped);
    let preview = turboray::render::Renderer::new(1)
        .and_then(|r| r.render_scene(&built, &turboray::render::RenderJob::default()))
        .expect("render");
    let got = preview.film.get(1, 1).x as f64;
    assert!(
        (got - mean).abs() < 1e-5,
        "preview {got}, quadrature {mean}"
    );
    let c = preview.counters;
    assert_eq!((c.light_samples_integrated, c.shadow), (9, 0), "{c:?}");
}

#[test]
fn depth_of_field_blurs_an_edge_by_the_thin_lens() {
    // The centre pixel (no AA) of a thin-lens camera focused at F looks at a white
    // half-plane at depth z whose edge is offset by e. Its ray from lens point l passes
    // through the focus point (0, 0, F), so at depth z it is at l·(1 − z/F): it hits the
    // plane iff l_x·(1 − z/F) > e. With l uniform on the lens disc of radius R the pixel
    // is the area of the disc segment beyond a = e/(1 − z/F), over πR²: in front of the
    // focus and behind it (where the image flips), and exactly 0 or 1 in focus.
    let (focal, fnum, f_dist) = (4.0f64, 1.0f64, 20.0f64);
    let r = focal / (2.0 * fnum);
    let segment = |a: f64| {
        let a = a.clamp(-r, r);
        (r * r * (a / r).acos() - a * (r * r - a * a).sqrt()) / (std::f64::consts::PI * r * r)
    };
    let n = 65536u32;
    for (z, e) in [
        (12.0f64, 0.3f64),
        (12.0, -0.5),
        (35.0, 0.4),
        (60.0, -1.0),
        (20.0, 0.01),
    ] {
        let s = 1.0 - z / f_dist;
        // The camera's right is −x (right = forward × up): the plane covering x < −e lies
        // at lens offsets l·s > e along the right.
        let text = format!(
            r#"<TurboRAY>
  <Materials><Material name="w"><Ambient r="1" g="1" b="1"/></Material></Materials>
  <Scene>
    <Triangle material="w"><Vertex x="{x0}" y="-500" z="{z}"/><Vertex x="-500" y="-500" z="{z}"/><Vertex x="-500" y="500" z="{z}"/></Triangle>
    <Triangle material="w"><Vertex x="{x0}" y="-500" z="{z}"/><Vertex x="-500" y="500" z="{z}"/><Vertex x="{x0}" y="500" z="{z}"/></Triangle>
  </Scene>
  <Render width="3" height="3" depth="0" sampler="random" seed="11">
    <Camera fov="20" focal="{focal}"/>
    <DepthOfField distance="{f_dist}" samples="{n}" fnumber="{fnum}"/>
  </Render>
</TurboRAY>"#,
            x0 = -e
        );
        let got = render_text(&text, 1).film.get(1, 1).x as f64;
        let p = if s.abs() < 1e-9 {
            if e < 0.0 {
                1.0
            } else {
                0.0
            }
        } else if s > 0.0 {
            segment(e / s)
        } else {
            1.0 - segment(e / s)
        };
        let sigma = (p * (1.0 - p) / n as f64).sqrt();
        assert!(
            (got - p).abs() < 4.0 * sigma + 1e-6,
            "z {z}, edge {e}: {got}, the thin lens gives {p} ± {sigma}"
        );
        assert!(
            z == f_dist || (p > 0.05 && p < 0.95),
            "z {z}: {p} tests too little"
        );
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
    let seeds = 12;
    let nested = seeded_mean(r#"aa="1" sampler="stratified""#, body, seeds);
    let five = seeded_mean(
        r#"aa="1" raytrace5d="1" samples="256" sampler="sobol""#,
        body,
        seeds,
    );
    // Per pixel, t = (a − b)/√(va + vb) has Welch's ν ≥ 11 degrees of freedom, so
    // E[t²] = ν/(ν − 2) and Var[t²] = 2ν²(ν − 1)/((ν − 2)²(ν − 4)); pixels are independent
    // (each draws its own samples), so the mean of t² over k pixels is compared with the
    // mean of those expectations, within 4 standard errors.
    let n = seeds as f64;
    let (mut z2, mut expect, mut var, mut k) = (0.0, 0.0, 0.0, 0.0f64);
    for ((a, va), (b, vb)) in nested.iter().zip(&five) {
        if va + vb > 1e-12 {
            let nu = (va + vb).powi(2) / (va * va / (n - 1.0) + vb * vb / (n - 1.0));
            z2 += (a - b).powi(2) / (va + vb);
            expect += nu / (nu - 2.0);
            var += 2.0 * nu * nu * (nu - 1.0) / ((nu - 2.0).powi(2) * (nu - 4.0));
            k += 1.0;
        } else {
            assert!(
                (a - b).abs() < 1e-4,
                "constant pixels must agree: {a} vs {b}"
            );
        }
    }
    let (mean_z2, expect, se) = (z2 / k, expect / k, var.sqrt() / k);
    eprintln!(
        "5D vs nested: mean t² = {mean_z2:.3}, expected {expect:.3} ± {se:.3} over {k} pixels"
    );
    // A bias of a few standard errors in many pixels would push the mean far above.
    assert!(k > 200.0, "{k} pixels");
    assert!(
        (mean_z2 - expect).abs() < 4.0 * se,
        "mean t² = {mean_z2}, expected {expect} ± {se}"
    );
}

/// Per-pixel variance of the value across `seeds` renders, pooled over pixels (with the
/// degrees of freedom of the pool), for one sampler.
fn pooled_variance(render_attrs: &str, body: &str, seeds: u64) -> (f64, f64) {
    let px = seeded_mean(render_attrs, body, seeds);
    let vars: Vec<f64> = px
        .iter()
        .map(|(_, v)| v * seeds as f64)
        .filter(|&v| v > 0.0)
        .collect();
    let pooled = vars.iter().sum::<f64>() / vars.len() as f64;
    (pooled, vars.len() as f64 * (seeds as f64 - 1.0))
}

#[test]
fn stratified_and_sobol_beat_random_at_equal_samples() {
    // The claim is a smaller variance at equal samples. Under equal variances the log of
    // the ratio of two pooled variances with d₁ and d₂ degrees of freedom is about
    // normal with variance 2/d₁ + 2/d₂; each better sampler must beat random by more than
    // 4 of those standard deviations.
    let body = r#"<DepthOfField distance="9" samples="16" fnumber="1.2"/><MotionBlur samples="16" ramp="0.2"/>"#;
    let attrs = |s: &str| format!(r#"aa="1" raytrace5d="1" samples="64" sampler="{s}""#);
    let seeds = 4;
    let (random, d_r) = pooled_variance(&attrs("random"), body, seeds);
    for sampler in ["stratified", "sobol"] {
        let (v, d) = pooled_variance(&attrs(sampler), body, seeds);
        let log_ratio = (v / random).ln();
        let sd = (2.0 / d + 2.0 / d_r).sqrt();
        eprintln!("{sampler}: variance {v:.3e} against random {random:.3e} (ratio {:.3}, ±{sd:.3} in log)", v / random);
        assert!(
            log_ratio < -4.0 * sd,
            "{sampler} variance {v:.3e} is not clearly below random's {random:.3e}"
        );
    }
}

#[test]
fn sobol_and_stratified_spread_a_pixels_shadow_samples_over_the_light_across_its_camera_samples() {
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
    let (m_strat, var_strat) = moments(&estimates("stratified"));
    let (m_random, var_random) = moments(&estimates("random"));
    // All unbiased: each mean within 4 standard errors of the analytic value.
    for (m, var) in [
        (m_sobol, var_sobol),
        (m_strat, var_strat),
        (m_random, var_random),
    ] {
        let se = (var / seeds as f64).sqrt();
        assert!((m - mean).abs() < 4.0 * se + 1e-4, "{m} vs {mean} ± {se}");
    }
    // Equal variances would put this ratio of two 47-dof sample variances below 1/3 with
    // probability < 1e-4; the padded patterns are expected near 1/8. (Stratified pads
    // only single shadow rays: 64 strata of the light, one a camera ray, in permuted order.)
    assert!(
        var_sobol < var_random / 3.0,
        "sobol variance {var_sobol:.3e}, random {var_random:.3e}"
    );
    assert!(
        var_strat < var_random / 3.0,
        "stratified variance {var_strat:.3e}, random {var_random:.3e}"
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
