//! Renders whose pixel values or ray counts are known exactly.

mod common;
use common::*;
use glam::Vec3;

#[test]
fn analytic_pixel_is_ambient_plus_diffuse_times_n_dot_l() {
    let text = r#"<TurboRAY>
  <Materials><Material name="d">
    <Ambient r="0.1" g="0.05" b="0.02"/> <Diffuse r="0.5" g="0.6" b="0.7"/>
  </Material></Materials>
  <Scene>
    <Sphere radius="2" material="d"> <Translate x="0" y="0" z="10"/> </Sphere>
    <PointLight> <Color r="1" g="1" b="1"/> <Translate x="3" y="4" z="0"/> </PointLight>
  </Scene>
  <Render width="9" height="9"/>
</TurboRAY>"#;
    let out = render_text(text, 1);
    // The centre pixel's ray is exactly the view axis: it hits (0, 0, 8) with N = (0, 0, -1).
    let n_dot_l = 8.0 / 89f32.sqrt();
    let expect = Vec3::new(0.1, 0.05, 0.02) + Vec3::new(0.5, 0.6, 0.7) * n_dot_l;
    let got = out.film.get(4, 4);
    assert!(
        (got - expect).abs().max_element() < 1e-6,
        "{got} vs {expect}"
    );
    // A corner misses: background black.
    assert_eq!(out.film.get(0, 0), Vec3::ZERO);
    assert_eq!(out.counters.primary, 81);
}

#[test]
fn area_lights_are_seen_in_their_colour_and_point_lights_not_at_all() {
    // On the view axis: a point light, then a sphere light; to the left (+x, as in the
    // test below) a rectangle light facing the camera.
    let text = r#"<TurboRAY>
  <Materials/>
  <Scene>
    <PointLight> <Color r="1" g="1" b="1"/> <Translate x="0" y="0" z="5"/> </PointLight>
    <SphereLight radius="2" samples="4"> <Color r="0.7" g="0.5" b="0.3"/> <Translate x="0" y="0" z="10"/> </SphereLight>
    <RectangleLight samples="4">
      <Vertex x="4" y="-2" z="10"/> <Vertex x="8" y="-2" z="10"/>
      <Vertex x="8" y="2" z="10"/> <Vertex x="4" y="2" z="10"/>
      <Color r="0.2" g="0.4" b="0.6"/>
    </RectangleLight>
  </Scene>
  <Render width="9" height="9"><Background r="0.01" g="0.02" b="0.03"/><Camera fov="90"/></Render>
</TurboRAY>"#;
    let out = render_text(text, 1);
    // One sample a pixel: the film's fixed point (units of 2^-24) and the mean's f32
    // rounding leave under 1e-7; 1e-6 is well above that and far below any colour step.
    let near = |c: Vec3, want: [f32; 3]| (c - Vec3::from(want)).abs().max_element() < 1e-6;
    assert!(
        near(out.film.get(4, 4), [0.7, 0.5, 0.3]),
        "{}",
        out.film.get(4, 4)
    );
    let left: Vec<Vec3> = (0..4).map(|x| out.film.get(x, 4)).collect();
    assert!(left.iter().any(|&c| near(c, [0.2, 0.4, 0.6])), "{left:?}");
    assert!(near(out.film.get(4, 0), [0.01, 0.02, 0.03]));
}

#[test]
fn camera_frame_shows_plus_x_on_the_left_from_minus_z() {
    // Camera at −z looking at +z: a sphere at +x appears in the left half.
    let text = r#"<TurboRAY>
  <Materials><Material name="a"><Ambient r="1" g="1" b="1"/></Material></Materials>
  <Scene> <Sphere radius="1" material="a"> <Translate x="3" y="0" z="0"/> </Sphere> </Scene>
  <Render width="64" height="32"><Camera><Position x="0" y="0" z="-10"/><LookAt x="0" y="0" z="0"/></Camera></Render>
</TurboRAY>"#;
    let out = render_text(text, 1);
    let left: f32 = (0..32).map(|x| out.film.get(x, 16).x).sum();
    let right: f32 = (32..64).map(|x| out.film.get(x, 16).x).sum();
    assert!(left > 0.0 && right == 0.0, "left {left} right {right}");
}

fn effects_scene() -> String {
    r#"<TurboRAY>
  <Materials>
    <Material name="floor"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.6" g="0.6" b="0.6"/>
      <Checker scale="8"><Color r="1" g="1" b="1"/><Color r="0.3" g="0.3" b="0.3"/></Checker></Material>
    <Material name="gloss"><Diffuse r="0.2" g="0.1" b="0.1"/><Specular r="0.5" g="0.5" b="0.5"/>
      <Reflection r="0.5" g="0.5" b="0.5" samples="4" dispersion="0.2" highlight="3"/></Material>
    <Material name="glass"><Refraction r="0.9" g="0.9" b="0.9" index="1.5" samples="3" dispersion="0.1"/></Material>
  </Materials>
  <Scene>
    <Triangle material="floor"><Vertex x="-50" y="0" z="-50"/><Vertex x="-50" y="0" z="50"/><Vertex x="50" y="0" z="50"/></Triangle>
    <Triangle material="floor"><Vertex x="-50" y="0" z="-50"/><Vertex x="50" y="0" z="50"/><Vertex x="50" y="0" z="-50"/></Triangle>
    <Sphere radius="2" material="gloss"><Translate x="-3" y="2" z="0"/></Sphere>
    <Sphere radius="1.5" material="glass">
      <Motion><Key time="0"><Translate x="2" y="1.5" z="-2"/></Key><Key time="1"><Translate x="4" y="1.5" z="0"/><RotateY angle="30"/></Key></Motion>
    </Sphere>
    <SphereLight radius="2" samples="6"><Color r="0.8" g="0.8" b="0.8"/><Translate x="-10" y="20" z="-10"/></SphereLight>
    <RectangleLight samples="4"><Vertex x="5" y="15" z="-5"/><Vertex x="8" y="15" z="-5"/><Vertex x="8" y="15" z="-2"/><Vertex x="5" y="15" z="-2"/>
      <Color r="0.5" g="0.5" b="0.5"/></RectangleLight>
  </Scene>
  <Render width="48" height="36" aa="1" depth="3" SAMPLER>
    <Camera fov="50"><Position x="0" y="6" z="-16"/><LookAt x="0" y="1" z="0"/></Camera>
    <DepthOfField distance="16" samples="2" fnumber="2"/>
    <MotionBlur samples="3" ramp="0.2" fast="1"/>
    <SoftShadows prediction="0.5"/>
  </Render>
</TurboRAY>"#
        .to_string()
}

#[test]
fn images_are_bit_identical_for_one_and_two_threads() {
    for sampler in ["random", "stratified", "sobol"] {
        for five_d in ["0", "1"] {
            let text = effects_scene().replace(
                "SAMPLER",
                &format!(r#"sampler="{sampler}" raytrace5d="{five_d}" samples="8""#),
            );
            let a = render_text(&text, 1);
            let b = render_text(&text, 2);
            assert_eq!(a.film, b.film, "{sampler} 5d={five_d}");
            assert_eq!(a.counters, b.counters, "{sampler} 5d={five_d}");
            assert!(a.counters.reflected > 0 && a.counters.refracted > 0 && a.counters.probe > 0);
        }
    }
}

#[test]
fn seed_changes_the_noise_and_only_the_noise() {
    let text = effects_scene().replace("SAMPLER", "");
    let a = render_text(&text, 2);
    let b = render_text(&text.replace("depth=\"3\"", "depth=\"3\" seed=\"7\""), 2);
    assert_ne!(a.film, b.film);
    let mean = |f: &turboray::film::Film| {
        f.pixels.iter().map(|p| p.mean.x as f64).sum::<f64>() / f.pixels.len() as f64
    };
    assert!((mean(&a.film) - mean(&b.film)).abs() < 0.01);
}

/// Every pixel sees a floor lit by one rectangle light of S samples, all above the floor.
fn floor_scene(s: u32, extra: &str) -> String {
    format!(
        r#"<TurboRAY>
  <Materials><Material name="f"><Diffuse r="0.5" g="0.5" b="0.5"/></Material></Materials>
  <Scene>
    <Triangle material="f"><Vertex x="-1000" y="0" z="-1000"/><Vertex x="-1000" y="0" z="1000"/><Vertex x="1000" y="0" z="1000"/></Triangle>
    <Triangle material="f"><Vertex x="-1000" y="0" z="-1000"/><Vertex x="1000" y="0" z="1000"/><Vertex x="1000" y="0" z="-1000"/></Triangle>
    <Sphere radius="1" material="f"><Translate x="0" y="2" z="0"/></Sphere>
    <RectangleLight samples="{s}"><Vertex x="-2" y="10" z="-2"/><Vertex x="2" y="10" z="-2"/><Vertex x="2" y="10" z="2"/><Vertex x="-2" y="10" z="2"/>
      <Color r="1" g="1" b="1"/></RectangleLight>
  </Scene>
  <Render width="20" height="16" {extra}>
    <Camera fov="70"><Position x="0" y="9" z="-1"/><LookAt x="0" y="0" z="0"/></Camera>
  </Render>
</TurboRAY>"#
    )
}

/// [`floor_scene`] without the sphere: nothing can block the light.
fn open_floor_scene(s: u32, extra: &str) -> String {
    floor_scene(s, extra).replace(
        r#"<Sphere radius="1" material="f"><Translate x="0" y="2" z="0"/></Sphere>"#,
        "",
    )
}

#[test]
fn exact_shadow_ray_counts() {
    // The sphere hides part of the floor but is itself lit from above by every sample
    // only on its upper half; count rays on the floor alone instead.
    let exact = render_text(&open_floor_scene(9, ""), 2).counters;
    assert_eq!(exact.primary, 20 * 16);
    assert_eq!(
        (exact.shadow, exact.light_samples_integrated),
        (0, 20 * 16 * 9)
    );
    let text = open_floor_scene(9, r#"unblocked="sampled""#);
    let out = render_text(&text, 2);
    assert_eq!(out.counters.primary, 20 * 16);
    assert_eq!(out.counters.shadow, 20 * 16 * 9);
    let aa = render_text(&text.replace("height=\"16\"", "height=\"16\" aa=\"1\""), 2);
    assert_eq!(aa.counters.primary, 20 * 16 * 16);
    assert_eq!(aa.counters.shadow, 20 * 16 * 16 * 9);
    let five = render_text(
        &text.replace(
            "height=\"16\"",
            "height=\"16\" raytrace5d=\"1\" samples=\"5\"",
        ),
        2,
    );
    assert_eq!(five.counters.primary, 20 * 16 * 5);
    assert_eq!(five.counters.shadow, 20 * 16 * 5 * 9);
}

#[test]
fn prediction_of_one_equals_no_prediction_exactly() {
    // Sampled: where nothing can block it the exact light would draw no samples at all.
    let base = floor_scene(16, r#"unblocked="sampled""#);
    let with = base.replace("</Camera>", "</Camera><SoftShadows prediction=\"1\"/>");
    let a = render_text(&base, 2);
    let b = render_text(&with, 2);
    assert_eq!(a.film, b.film);
    assert_eq!(a.counters.shadow, b.counters.shadow);
    // Points whose light nothing can block decide nothing: their rays are answered by
    // the occluder lists; every other ray is a probe.
    let c = b.counters;
    assert!(c.probe > 0 && c.shadow_listed_clear > 0, "{c:?}");
    assert_eq!(c.probe + c.shadow_listed_clear, c.shadow);
    assert_eq!(c.saved, 0);
    assert!(c.lit + c.shadowed + c.penumbra < 20 * 16);
}

#[test]
fn prediction_casts_no_probes_where_nothing_can_block_the_light() {
    let text = open_floor_scene(16, r#"unblocked="sampled""#);
    let plain = render_text(&text, 2);
    let with = render_text(
        &text.replace("</Camera>", "</Camera><SoftShadows prediction=\"0.25\"/>"),
        2,
    );
    assert_eq!(plain.film, with.film);
    let c = with.counters;
    assert_eq!(
        (c.probe, c.saved, c.lit + c.shadowed + c.penumbra),
        (0, 0, 0)
    );
    assert_eq!(c.shadow, 20 * 16 * 16);
    assert_eq!(c.shadow_listed_clear, c.shadow);
}

#[test]
fn prediction_saves_rays_on_fully_lit_points() {
    let base = floor_scene(16, "");
    let half = base.replace("</Camera>", "</Camera><SoftShadows prediction=\"0.25\"/>");
    let a = render_text(&base, 2);
    let b = render_text(&half, 2);
    let c = b.counters;
    assert!(c.lit > 0 && c.penumbra > 0, "{c:?}");
    // Every decision casts at most 4 probes (fewer where samples face away, on the sphere);
    // what prediction saved plus what it cast is exactly what no prediction casts.
    let decisions = c.lit + c.shadowed + c.penumbra;
    assert!(decisions > 0 && decisions < 20 * 16, "{c:?}");
    assert!(
        c.probe <= 4 * decisions && c.probe >= 4 * decisions - 40,
        "{c:?}"
    );
    assert!(c.saved > 0);
    assert_eq!(c.shadow + c.saved, a.counters.shadow);
}

#[test]
fn prediction_leaves_fully_lit_and_fully_shadowed_points_exactly_as_they_were() {
    // Where every sample reaches the light (the pixel equals the render without the
    // occluder) or none does (black), the probes agree with the truth, and the predicted
    // pixel must be the unpredicted one bit for bit: the same samples, the same sums.
    // A floor under a 4×4 light, a square roof at height 1 with an umbra beneath it, and a
    // camera low enough to see under the roof.
    let roof = r#"<Triangle material="f"><Vertex x="-2" y="1" z="2"/><Vertex x="2" y="1" z="2"/><Vertex x="2" y="1" z="6"/></Triangle>
    <Triangle material="f"><Vertex x="-2" y="1" z="2"/><Vertex x="2" y="1" z="6"/><Vertex x="-2" y="1" z="6"/></Triangle>"#;
    let base = floor_scene(16, "")
        .replace(
            r#"<Sphere radius="1" material="f"><Translate x="0" y="2" z="0"/></Sphere>"#,
            roof,
        )
        .replace(
            r#"<Position x="0" y="9" z="-1"/><LookAt x="0" y="0" z="0"/>"#,
            r#"<Position x="0" y="0.6" z="-3"/><LookAt x="0" y="0.3" z="4"/>"#,
        );
    let open = base.replace(roof, "");
    let plain = render_text(&base, 2).film;
    let lit = render_text(&open, 2).film;
    for fraction in ["0.25", "0.5", "0.75"] {
        let predicted = render_text(
            &base.replace(
                "</Camera>",
                &format!("</Camera><SoftShadows prediction=\"{fraction}\"/>"),
            ),
            2,
        )
        .film;
        let (mut full, mut umbra) = (0, 0);
        for i in 0..plain.pixels.len() {
            let (a, c) = (plain.pixels[i].mean, lit.pixels[i].mean);
            if a == c || a == glam::Vec3::ZERO {
                assert_eq!(
                    predicted.pixels[i].mean, a,
                    "pixel {i}, prediction {fraction}"
                );
                full += (a == c) as usize;
                umbra += (a == glam::Vec3::ZERO) as usize;
            }
        }
        assert!(
            full > 100 && umbra > 5,
            "{full} lit, {umbra} shadowed pixels"
        );
    }
}

#[test]
fn every_structure_gives_the_same_image_on_any_thread_count() {
    let text = effects_scene().replace("SAMPLER", "");
    let a = render_text(&text, 2);
    for accel in ["bvh", "kdtree", "none"] {
        let with = text.replace("depth=\"3\"", &format!("depth=\"3\" accel=\"{accel}\""));
        for threads in [1, 3] {
            let b = render_text(&with, threads);
            assert_eq!(a.film, b.film, "{accel} on {threads} threads");
            assert_eq!(a.counters, b.counters, "{accel} on {threads} threads");
        }
    }
}

#[test]
fn no_nan_reaches_the_film() {
    let text = effects_scene().replace("SAMPLER", "");
    let out = render_text(&text, 2);
    assert_eq!(out.counters.invalid, 0);
    assert!(out.film.pixels.iter().all(|p| p.mean.is_finite()));
}

#[test]
fn a_pixel_stride_renders_exactly_those_pixels_of_the_full_image() {
    let text = effects_scene().replace("SAMPLER", r#"sampler="sobol""#);
    let desc = parse(&text);
    let mut r = turboray::render::Renderer::new(2).unwrap();
    r.set_scene(&desc, &Default::default());
    let job = |stride| turboray::render::RenderJob {
        pixel_stride: stride,
        ..Default::default()
    };
    let full = r.render(&job(1)).unwrap();
    let part = r.render(&job(5)).unwrap();
    for y in 0..full.film.height {
        for x in 0..full.film.width {
            let (f, p) = (
                full.film.pixels[(y * 48 + x) as usize],
                part.film.pixels[(y * 48 + x) as usize],
            );
            if x % 5 == 0 && y % 5 == 0 {
                assert_eq!(f, p, "pixel {x},{y}");
            } else {
                assert_eq!(p.count, 0, "pixel {x},{y} should be empty");
            }
        }
    }
    assert!(part.counters.primary * 20 < full.counters.primary);
}

#[test]
fn a_tree_over_moving_objects_gives_the_same_image_as_testing_each() {
    // Twelve moving spheres (enough for the kd-tree over swept boxes), two of them on the
    // same path so that their hits tie; kdtree="0" tests every swept box instead. Both
    // paths share the tie rule, so this checks that ties keep them equal, not the rule
    // itself (identical swept boxes always land in the same leaves, visited in index
    // order).
    let mut body = String::new();
    for i in 0..12 {
        let (x, z) = ((i % 4) as f32 * 3.0 - 4.5, (i / 4) as f32 * 3.0 - 3.0);
        let x = if i == 11 { -4.5 } else { x };
        let z = if i == 11 { -3.0 } else { z };
        // The twin of sphere 0 looks different, so a tie won differently would show.
        let m = if i == 11 { "f" } else { "b" };
        body += &format!(
            r#"<Sphere radius="1" material="{m}"><Motion><Key time="0"><Translate x="{x}" y="1" z="{z}"/></Key><Key time="1"><Translate x="{}" y="1.5" z="{z}"/><RotateY angle="40"/></Key></Motion></Sphere>"#,
            x + 1.2
        );
    }
    let text = format!(
        r#"<TurboRAY>
  <Materials>
    <Material name="f"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.6" g="0.6" b="0.6"/></Material>
    <Material name="b"><Diffuse r="0.7" g="0.2" b="0.1"/><Reflection r="0.3" g="0.3" b="0.3"/></Material>
  </Materials>
  <Scene>
    <Triangle material="f"><Vertex x="-50" y="0" z="-50"/><Vertex x="-50" y="0" z="50"/><Vertex x="50" y="0" z="50"/></Triangle>
    <Triangle material="f"><Vertex x="-50" y="0" z="-50"/><Vertex x="50" y="0" z="50"/><Vertex x="50" y="0" z="-50"/></Triangle>
    {body}
    <SphereLight radius="2" samples="4"><Color r="0.8" g="0.8" b="0.8"/><Translate x="-10" y="20" z="-10"/></SphereLight>
  </Scene>
  <Render width="40" height="30" depth="2" raytrace5d="1" samples="8" KD>
    <Camera fov="50"><Position x="0" y="10" z="-16"/><LookAt x="0" y="0" z="0"/></Camera>
    <MotionBlur samples="4" ramp="0.2"/>
  </Render>
</TurboRAY>"#
    );
    let desc = parse(&text.replace("KD", ""));
    let (scene, a) = render_desc(&desc, 2);
    assert!(scene.world.dynamic.len() == 12 && scene.world.dynamic_tree.is_some());
    let b = render_text(&text.replace("KD", r#"kdtree="0""#), 2);
    assert_eq!(a.film, b.film);
    assert_eq!(a.counters, b.counters);
}

/// The renderer keeps its pool and its geometry across scenes that differ only in shading
/// (materials, effects, sample caps, where shapes are written in the file), rebuilds the
/// geometry when a shape, the structure or the shutter changes, and renders a reused
/// geometry exactly as a fresh one.
#[test]
fn a_renderer_rebuilds_geometry_only_when_it_changes() {
    use turboray::render::{Builds, RenderJob, RenderOptions, Renderer};
    let text = effects_scene().replace("SAMPLER", "");
    let desc = parse(&text);
    let mut r = Renderer::new(2).unwrap();
    let builds = |r: &Renderer| (r.builds().pools, r.builds().worlds);
    r.set_scene(&desc, &RenderOptions::default());
    assert_eq!(builds(&r), (1, 1));
    let world = std::sync::Arc::clone(&r.scene().unwrap().world);
    // Shading-only changes: no AA, another diffuse colour, a sample cap, soft shadows off,
    // and a comment line that moves every shape down the file.
    let mut shading = parse(&text.replacen("<Scene>", "<Scene>\n<!-- moved -->", 1));
    shading.render.aa = false;
    shading.materials[0].diffuse = glam::Vec3::new(0.1, 0.9, 0.2);
    let capped = RenderOptions {
        sample_cap: Some(1),
        soft_shadows: false,
    };
    r.set_scene(&shading, &capped);
    assert_eq!(builds(&r), (1, 1));
    assert!(std::sync::Arc::ptr_eq(&world, &r.scene().unwrap().world));
    let reused = r.render(&RenderJob::default()).unwrap();
    let (_, fresh) = render_desc_with(&shading, &capped);
    assert!(reused.film == fresh.film && reused.counters == fresh.counters);
    // Geometry changes: the structure, a shape.
    let mut kd = desc.clone();
    kd.render.accel = turboray::accel::AccelKind::KdTree;
    r.set_scene(&kd, &RenderOptions::default());
    assert_eq!(builds(&r), (1, 2));
    let mut moved = kd.clone();
    moved.shapes[0]
        .transforms
        .push(turboray::scene::Transform::Translate(glam::Vec3::X));
    r.set_scene(&moved, &RenderOptions::default());
    assert_eq!(
        r.builds(),
        Builds {
            pools: 1,
            worlds: 3,
            scenes: 4
        }
    );
}

/// A pass over marked pixels (adaptive sampling's) renders exactly those pixels of the
/// whole pass, bit for bit, and leaves the rest empty: scattered pixels, a tile's last row
/// and column, the frame's corner, a tile with none, on 1 and 3 threads.
#[test]
fn a_pass_over_marked_pixels_renders_exactly_those_of_the_whole_pass() {
    use turboray::render::{RenderJob, Renderer};
    let text = effects_scene()
        .replace("SAMPLER", r#"sampler="sobol" raytrace5d="1" samples="4""#)
        .replace(r#"width="48" height="36""#, r#"width="70" height="40""#);
    let desc = parse(&text);
    let (w, h) = (70u32, 40u32);
    let marked: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            // The top-left tile holds none.
            let scattered = (x >= 32 || y >= 32) && (x * 7 + y * 13) % 11 == 0;
            scattered || x == 31 || y == 31 || (x, y) == (w - 1, h - 1)
        })
        .collect();
    for threads in [1, 3] {
        let mut r = Renderer::new(threads).unwrap();
        r.set_scene(&desc, &Default::default());
        let full = r
            .render(&RenderJob {
                pass: 3,
                ..Default::default()
            })
            .unwrap();
        let part = r
            .render(&RenderJob {
                pass: 3,
                pixels: Some(&marked),
                ..Default::default()
            })
            .unwrap();
        for (i, &m) in marked.iter().enumerate() {
            let (f, p) = (full.film.sums[i], part.film.sums[i]);
            if m {
                assert_eq!(f, p, "pixel {i} on {threads} threads");
            } else {
                assert_eq!(p.count, 0, "pixel {i} should be empty");
            }
        }
        let n = marked.iter().filter(|&&m| m).count() as u64;
        assert_eq!(part.counters.primary, n * 4);
    }
}

fn render_desc_with(
    desc: &turboray::scene::SceneDesc,
    o: &turboray::render::RenderOptions,
) -> (
    turboray::render::RenderScene,
    turboray::render::RenderOutput,
) {
    let scene = turboray::render::RenderScene::build(desc, o);
    let out = turboray::render::Renderer::new(2)
        .unwrap()
        .render_scene(&scene, &Default::default())
        .unwrap();
    (scene, out)
}

/// The studio's zoom renders a window of the frame: its pixels are the whole render's, bit
/// for bit, in nested and 5D mode (motion mask and prediction on), on 1 and 3 threads, for
/// windows across tile edges and at the frame's edge, and on a later pass.
#[test]
fn a_crop_window_renders_the_same_pixels_as_the_whole_frame() {
    use turboray::render::{Crop, RenderJob, Renderer};
    for five_d in ["0", "1"] {
        let text = effects_scene()
            .replace(
                "SAMPLER",
                &format!(r#"sampler="sobol" raytrace5d="{five_d}" samples="6""#),
            )
            .replace(r#"width="48" height="36""#, r#"width="70" height="40""#);
        let desc = parse(&text);
        for threads in [1, 3] {
            let mut r = Renderer::new(threads).unwrap();
            r.set_scene(&desc, &Default::default());
            for pass in [0, 3] {
                let full = r
                    .render(&RenderJob {
                        pass,
                        ..Default::default()
                    })
                    .unwrap()
                    .film;
                for c in [
                    Crop {
                        x: 5,
                        y: 3,
                        width: 11,
                        height: 7,
                    },
                    Crop {
                        x: 20,
                        y: 25,
                        width: 30,
                        height: 15,
                    },
                    Crop {
                        x: 60,
                        y: 30,
                        width: 40,
                        height: 40,
                    },
                ] {
                    let job = RenderJob {
                        pass,
                        crop: Some(c),
                        ..Default::default()
                    };
                    let part = r.render(&job).unwrap().film;
                    let c = c.within(70, 40);
                    assert_eq!((part.width, part.height), (c.width, c.height));
                    for y in 0..c.height {
                        for x in 0..c.width {
                            let want = full.sums[((y + c.y) * 70 + x + c.x) as usize];
                            assert_eq!(
                                part.sums[(y * c.width + x) as usize],
                                want,
                                "5d={five_d} threads={threads} pass={pass} {c:?} at {x},{y}"
                            );
                        }
                    }
                }
            }
        }
    }
}

/// 5D Sobol passes carry two sequences on: passes 0 and 2 of n samples make pass 0 of 2n
/// samples bit for bit (and 1 and 3 its odd twin), so progressive passes are as well
/// spread as one render of all their samples; the even and odd sequences differ. Other
/// samplers draw every pass afresh.
#[test]
fn five_d_sobol_passes_continue_one_sequence_per_half() {
    use turboray::film::Film;
    use turboray::render::Renderer;
    let passes = |sampler: &str, samples: u32, list: &[u32]| -> Film {
        let text = effects_scene().replace(
            "SAMPLER",
            &format!(r#"sampler="{sampler}" raytrace5d="1" samples="{samples}""#),
        );
        let mut r = Renderer::new(2).unwrap();
        r.set_scene(&parse(&text), &Default::default());
        merged_passes(&r, list.iter().copied())
    };
    let even = passes("sobol", 8, &[0]);
    assert!(
        passes("sobol", 4, &[0, 2]) == even,
        "passes 0 and 2 are not pass 0 of 8"
    );
    assert!(passes("sobol", 4, &[1, 3]) == passes("sobol", 8, &[1]));
    assert!(
        passes("sobol", 4, &[1, 3]) != even,
        "the odd passes repeat the even ones"
    );
    assert!(passes("stratified", 4, &[0, 2]) != passes("stratified", 8, &[0]));
}
