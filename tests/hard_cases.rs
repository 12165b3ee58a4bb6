//! Numerically hard geometry and hostile input: each case asserts the correct result.

mod common;
use common::*;
use glam::Vec3;
use std::path::Path;
use turboray::accel::{AccelKind, Geometry, PrimSet, QueryScratch};
use turboray::geometry::{Ray, TriVerts};
use turboray::render::{RenderJob, RenderOptions, Renderer};

fn tri_xml(t: &TriVerts, mat: &str) -> String {
    let v = |p: Vec3| format!(r#"<Vertex x="{}" y="{}" z="{}"/>"#, p.x, p.y, p.z);
    format!(
        r#"<Triangle material="{mat}">{}{}{}</Triangle>"#,
        v(t.0[0]),
        v(t.0[1]),
        v(t.0[2])
    )
}

fn doc(mats: &str, scene: &str, render: &str) -> String {
    format!("<TurboRAY><Materials>{mats}</Materials><Scene>{scene}</Scene>{render}</TurboRAY>")
}

const WHITE: &str = r#"<Material name="w"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.8" g="0.8" b="0.8"/></Material>"#;

fn background_pixels(f: &turboray::film::Film, bg: Vec3) -> usize {
    f.pixels.iter().filter(|p| p.mean == bg).count()
}

/// The grid of unit quads (two triangles each, split along the diagonal from (x, z) to
/// (x+1, z+1)) over [-62, 62]², seen from straight above by a camera whose pixel centres
/// fall on its inner vertices (`width` odd) or on its diagonals' midpoints (`width` even).
fn grid_scene(width: u32) -> String {
    let mut grid = String::new();
    for i in -62..62 {
        for j in -62..62 {
            let (x, z) = (i as f32, j as f32);
            let q = [
                Vec3::new(x, 0.0, z),
                Vec3::new(x + 1.0, 0.0, z),
                Vec3::new(x + 1.0, 0.0, z + 1.0),
                Vec3::new(x, 0.0, z + 1.0),
            ];
            grid += &tri_xml(&TriVerts([q[0], q[1], q[2]]), "w");
            grid += &tri_xml(&TriVerts([q[0], q[2], q[3]]), "w");
        }
    }
    // Pixel i's centre is at x = h·tan(fov/2)·((2i + 1)/W − 1); with h·tan(fov/2) = W/2
    // that is i + ½ − W/2: whole for odd W, halves for even W. fov 90° makes tan exact.
    let h = width as f32 / 2.0;
    doc(
        WHITE,
        &format!(
            "{grid}<PointLight><Color r=\"1\" g=\"1\" b=\"1\"/><Translate y=\"100\"/></PointLight>"
        ),
        &format!(
            r#"<Render width="{width}" height="{width}" depth="0"><Camera fov="90"><Position x="0" y="{h}" z="0"/><LookAt x="0" y="0" z="0"/><Up x="0" y="0" z="1"/></Camera><Background r="1" g="0" b="0"/></Render>"#
        ),
    )
}

#[test]
fn closed_mesh_and_fine_grid_never_leak() {
    // Camera inside a closed icosphere, one ray per pixel centre: every ray must hit a
    // triangle, so no pixel shows the (red) background.
    let tris = turboray::scene::Mesh::icosphere(4).triangles();
    let scene: String = tris.iter().map(|t| tri_xml(t, "w")).collect();
    let bg = r#"<Background r="1" g="0" b="0"/>"#;
    let eye = Vec3::new(0.1, 0.05, 0.0);
    let text = doc(
        WHITE,
        &format!("{scene}<PointLight><Color r=\"1\" g=\"1\" b=\"1\"/></PointLight>"),
        &format!(
            r#"<Render width="96" height="96" depth="0"><Camera fov="120"><Position x="{}" y="{}" z="{}"/><LookAt x="1" y="0.3" z="0.2"/></Camera>{bg}</Render>"#,
            eye.x, eye.y, eye.z
        ),
    );
    let (rs, out) = render_desc(&parse(&text), 2);
    assert_eq!(background_pixels(&out.film, Vec3::X), 0);
    // Rays aimed exactly at every vertex and every edge's midpoint, through the render's
    // own query: none may slip between the triangles that share them.
    let mut aimed = 0;
    for t in &tris {
        let [a, b, c] = t.0;
        for target in [a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5] {
            let ray = Ray::new(eye, target - eye, 0.0);
            assert!(
                rs.intersect(&ray, false, &mut QueryScratch::default())
                    .is_some(),
                "leak towards {target:?}"
            );
            aimed += 1;
        }
    }
    assert_eq!(aimed, 6 * tris.len());
    // The grid, one ray per pixel centre, every centre on a vertex (121²) or on a shared
    // diagonal edge (120²).
    for width in [121, 120] {
        let out = render_text(&grid_scene(width), 2);
        assert_eq!(
            background_pixels(&out.film, Vec3::X),
            0,
            "{width}×{width}: rays through shared vertices or edges leak"
        );
    }
}

/// A lit square plane of half-size `s` around `c`, seen from above: every pixel sees the
/// plane and every point of it is lit, so no pixel may be ambient only (acne).
fn lit_plane(c: Vec3, s: f32) -> turboray::film::Film {
    let p = |x: f32, z: f32| c + Vec3::new(x * s, 0.0, z * s);
    let (a, b, cc, d) = (p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0));
    let scene = format!(
        "{}{}<PointLight><Color r=\"1\" g=\"1\" b=\"1\"/><Translate x=\"{}\" y=\"{}\" z=\"{}\"/></PointLight>",
        tri_xml(&TriVerts([a, b, cc]), "w"),
        tri_xml(&TriVerts([a, cc, d]), "w"),
        c.x,
        c.y + 3.0 * s,
        c.z + 0.5 * s
    );
    let eye = c + Vec3::new(0.1 * s, 1.5 * s, -0.2 * s);
    let render = format!(
        r#"<Render width="48" height="48" depth="0"><Camera fov="40"><Position x="{}" y="{}" z="{}"/><LookAt x="{}" y="{}" z="{}"/></Camera></Render>"#,
        eye.x, eye.y, eye.z, c.x, c.y, c.z
    );
    render_text(&doc(WHITE, &scene, &render), 2).film
}

#[test]
fn far_and_tiny_planes_have_no_acne() {
    let reference = lit_plane(Vec3::ZERO, 10.0);
    for (c, s) in [
        (Vec3::new(1e5, 0.0, 0.0), 10.0),
        (Vec3::new(1e7, 2e6, -3e6), 1e4),
        (Vec3::new(0.0, 0.0, 0.0), 1e-4),
        (Vec3::new(1e-3, 2e-3, 0.0), 1e-4),
    ] {
        let f = lit_plane(c, s);
        let min = f
            .pixels
            .iter()
            .map(|p| p.mean.x)
            .fold(f32::INFINITY, f32::min);
        assert!(
            min > 0.1 + 0.05,
            "c={c} s={s}: a plane pixel is unlit (acne), min {min}"
        );
        // Same picture as at the origin, up to the rounding of coordinates.
        let diff = f
            .pixels
            .iter()
            .zip(&reference.pixels)
            .map(|(a, b)| (a.mean - b.mean).abs().max_element())
            .fold(0.0, f32::max);
        assert!(
            diff < 0.02,
            "c={c} s={s}: differs from the plane at the origin by {diff}"
        );
    }
}

#[test]
fn huge_floor_sphere_and_tiny_far_sphere() {
    // A sphere of the Earth's radius as a floor, lit from above: no acne anywhere.
    let r = 6.4e6;
    let text = doc(
        WHITE,
        &format!(
            r#"<Sphere radius="{r}" material="w"><Translate y="-{r}"/></Sphere><PointLight><Color r="1" g="1" b="1"/><Translate y="100"/></PointLight>"#
        ),
        r#"<Render width="48" height="48" depth="0"><Camera fov="60"><Position x="0" y="10" z="0"/><LookAt x="0" y="0" z="20"/></Camera><Background r="1" g="0" b="0"/></Render>"#,
    );
    let f = render_text(&text, 2).film;
    // The lower half of the view sees the floor within 20 units, where N·L > 0.95.
    let lower = &f.pixels[(24 * 48) as usize..];
    assert!(
        lower.iter().all(|p| p.mean.x > 0.1 + 0.8 * 0.95),
        "acne on the huge sphere"
    );
    // A unit sphere 1e5 away fills the pixels the pinhole predicts.
    let text = doc(
        r#"<Material name="a"><Ambient r="1" g="1" b="1"/></Material>"#,
        r#"<Sphere radius="1" material="a"><Translate z="100000"/></Sphere>"#,
        r#"<Render width="101" height="101"><Camera fov="0.01"/></Render>"#,
    );
    let f = render_text(&text, 1).film;
    let lit = f.pixels.iter().filter(|p| p.mean.x > 0.5).count() as f64;
    // Angular radius 1e-5 rad; the view is 0.01° = 1.745e-4 rad across 101 pixels.
    let rad_px = 1e-5 / ((0.005f64).to_radians().tan() / 50.5);
    let expect = std::f64::consts::PI * rad_px * rad_px;
    assert!(
        (lit - expect).abs() < 0.1 * expect + 8.0,
        "{lit} pixels lit, {expect:.0} expected"
    );
}

#[test]
fn degenerate_builds_terminate_and_match_brute_force() {
    let mut rng = Rng(21);
    let mut cases: Vec<(&str, Vec<TriVerts>)> = Vec::new();
    // Zero-area and sliver triangles among normal ones.
    let mut v = Vec::new();
    for _ in 0..500 {
        let a = rng.v(-5.0, 5.0);
        v.push(TriVerts([a, a + rng.v(-1.0, 1.0), a + rng.v(-1.0, 1.0)]));
        v.push(TriVerts([a, a, a + Vec3::X]));
        v.push(TriVerts([
            a,
            a + Vec3::new(1e-7, 0.0, 0.0),
            a + Vec3::new(2.0, 1e-7, 0.0),
        ]));
    }
    cases.push(("slivers", v));
    // 1,000 coincident copies plus a few distinct triangles (a build must stop splitting).
    let mut v = vec![TriVerts([Vec3::ZERO, Vec3::X, Vec3::Y]); 1000];
    for k in 2..12 {
        let x = k as f32;
        v.push(TriVerts([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + 0.5, 0.0, 0.0),
            Vec3::new(x, 0.5, 0.0),
        ]));
    }
    cases.push(("coincident", v));
    // Everything in one plane.
    let v = (0..2000)
        .map(|_| {
            let a = rng.v(-5.0, 5.0) * Vec3::new(1.0, 0.0, 1.0);
            TriVerts([
                a,
                a + Vec3::new(rng.f(), 0.0, 0.0),
                a + Vec3::new(0.0, 0.0, rng.f()),
            ])
        })
        .collect();
    cases.push(("one plane", v));
    // Thousands of tiny triangles in one point.
    let p = Vec3::new(0.3, 0.3, 0.3);
    let e = f32::EPSILON;
    let v = (0..3000)
        .map(|k| {
            TriVerts([
                p,
                p + Vec3::new(e * (k % 3) as f32, e, 0.0),
                p + Vec3::new(0.0, e, e),
            ])
        })
        .collect();
    cases.push(("one point", v));
    for (name, tris) in cases {
        let n = tris.len();
        let t = std::time::Instant::now();
        let prims = PrimSet {
            tris,
            spheres: vec![],
        };
        let kd = Geometry::new(prims.clone(), AccelKind::KdTree);
        let bvh = Geometry::new(prims.clone(), AccelKind::Bvh);
        assert!(
            t.elapsed().as_secs_f64() < 5.0,
            "{name}: build took too long"
        );
        let s = kd.stats();
        let bound = (8.0 + 1.3 * (n as f64).log2()).round() as usize;
        assert!(
            s.max_depth <= bound,
            "{name}: depth {} > {bound}",
            s.max_depth
        );
        assert!(
            s.refs <= 64 * n,
            "{name}: {} references for {n} triangles",
            s.refs
        );
        assert!(
            bvh.stats().max_depth <= 64,
            "{name}: BVH depth {}",
            bvh.stats().max_depth
        );
        let brute = Geometry::new(prims, AccelKind::None);
        let mut q = QueryScratch::default();
        for _ in 0..2000 {
            let o = rng.v(-8.0, 8.0);
            let r = Ray::new(o, rng.v(-3.0, 3.0) - o, 0.0);
            let want = brute.closest(&r, 0.0, f32::INFINITY, &mut q);
            assert_eq!(kd.closest(&r, 0.0, f32::INFINITY, &mut q), want, "{name}");
            assert_eq!(bvh.closest(&r, 0.0, f32::INFINITY, &mut q), want, "{name}");
        }
    }
}

fn glass_and_env(extra: &str, render: &str) -> String {
    doc(
        r#"<Material name="env"><Ambient r="0.6" g="0.6" b="0.6"/><Checker scale="12"><Color r="1" g="0.8" b="0.5"/><Color r="0.3" g="0.5" b="1"/></Checker></Material>
           <Material name="glass"><Refraction r="1" g="1" b="1" index="1.5"/></Material>"#,
        &format!(r#"<Sphere radius="100" material="env"/>{extra}"#),
        render,
    )
}

#[test]
fn camera_inside_glass_sees_no_black() {
    // From inside a glass sphere, rays leave by refraction or bounce by total internal
    // reflection; with enough depth the mirror ray carries the light on: nothing is black.
    let text = glass_and_env(
        r#"<Sphere radius="2" material="glass"/>"#,
        r#"<Render width="48" height="48" depth="12"><Camera fov="100"><Position x="0.5" y="0.3" z="0"/><LookAt x="1" y="0.3" z="1"/></Camera></Render>"#,
    );
    let out = render_text(&text, 2);
    assert_eq!(out.counters.invalid, 0);
    let black = out
        .film
        .pixels
        .iter()
        .filter(|p| p.mean.max_element() < 0.05)
        .count();
    assert!(black <= 48 * 48 / 100, "{black} black pixels");
    assert!(out.counters.refracted >= 48 * 48);
}

#[test]
fn whispering_gallery_stays_inside_until_max_depth() {
    // From (0.9, 0, 0) going +y inside a glass sphere every bounce is total internal
    // reflection (the whispering gallery).
    use turboray::render::surface::{reflect, refract};
    let mut p = glam::DVec3::new(0.9, 0.0, 0.0);
    let mut d = Vec3::Y;
    for _ in 0..1000 {
        // Next intersection with the unit sphere from inside.
        let b = p.dot(d.as_dvec3());
        let c = p.length_squared() - 1.0;
        let t = -b + (b * b - c).sqrt();
        p += d.as_dvec3() * t;
        let n = p.normalize().as_vec3();
        assert!(
            refract(d, -n, 1.5).is_none(),
            "must be total internal reflection"
        );
        d = reflect(d, -n).normalize();
        assert!((p.length() - 1.0).abs() < 1e-6);
    }
    // The renderer terminates: a camera looking along that path inside glass renders.
    let text = glass_and_env(
        r#"<Sphere radius="1" material="glass"/>"#,
        r#"<Render width="8" height="8" depth="64"><Camera fov="1"><Position x="0.9" y="0" z="0"/><LookAt x="0.9" y="1" z="0"/><Up x="0" y="0" z="1"/></Camera></Render>"#,
    );
    let out = render_text(&text, 1);
    assert!(
        out.counters.refracted >= 64 * 60,
        "TIR continues to max depth: {}",
        out.counters.refracted
    );
}

#[test]
fn shading_normals_facing_away_give_no_black_or_nan() {
    // Vertex normals opposite to the winding, and strongly tilted ones, on a mirror quad.
    let quad = |n: &str| {
        format!(
            r#"<Triangle material="m"><Vertex x="-5" y="0" z="-5" {n}/><Vertex x="5" y="0" z="-5" {n}/><Vertex x="5" y="0" z="5" {n}/></Triangle>
               <Triangle material="m"><Vertex x="-5" y="0" z="-5" {n}/><Vertex x="5" y="0" z="5" {n}/><Vertex x="-5" y="0" z="5" {n}/></Triangle>"#
        )
    };
    for n in [
        r#"nx="0" ny="-1" nz="0""#,
        r#"nx="0.99" ny="0.1" nz="0""#,
        r#"nx="0" ny="0.05" nz="-1""#,
    ] {
        let text = doc(
            r#"<Material name="m"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.5" g="0.5" b="0.5"/><Reflection r="0.5" g="0.5" b="0.5"/></Material>"#,
            &format!(
                r#"{}<PointLight><Color r="1" g="1" b="1"/><Translate y="10"/></PointLight>"#,
                quad(n)
            ),
            r#"<Render width="32" height="32" depth="3"><Camera fov="40"><Position x="0" y="3" z="-8"/><LookAt x="0" y="0" z="0"/></Camera><Background r="0.5" g="0.7" b="1"/></Render>"#,
        );
        let out = render_text(&text, 2);
        assert_eq!(out.counters.invalid, 0);
        assert!(
            out.film
                .pixels
                .iter()
                .all(|p| p.mean.is_finite() && p.mean.x >= 0.1 - 1e-6),
            "{n}: black pixel"
        );
    }
}

/// Every bundled scene (at 48×36, two samples per effect) renders to the same film and the
/// same counters with every structure on 1, 2 and 3 threads, and timed by phase, with no
/// NaN anywhere.
#[test]
fn bundled_scenes_are_bit_identical_across_structures_and_threads_and_never_nan() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut renderers: Vec<Renderer> = [1, 2, 3]
        .into_iter()
        .map(|t| Renderer::new(t).unwrap())
        .collect();
    let options = RenderOptions {
        sample_cap: Some(2),
        ..RenderOptions::default()
    };
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "ray") {
            continue;
        }
        let mut desc = turboray::format::load(&p).unwrap();
        desc.render.width = 48;
        desc.render.height = 36;
        let mut first = None;
        for accel in AccelKind::ALL {
            desc.render.accel = accel;
            // Which shadow rays a list answers depends on the structure, nothing else does.
            let mut listed_clear = None;
            for r in &mut renderers {
                r.set_scene(&desc, &options);
                // Two threads also render timed by phase: the clock must not change a pixel.
                let modes: &[bool] = if r.threads() == 2 {
                    &[false, true]
                } else {
                    &[false]
                };
                for &time_phases in modes {
                    let job = RenderJob {
                        time_phases,
                        ..RenderJob::default()
                    };
                    let out = r.render(&job).unwrap();
                    let what = format!(
                        "{} with {} on {} threads{}",
                        p.display(),
                        accel.name(),
                        r.threads(),
                        if time_phases { ", timed" } else { "" }
                    );
                    assert_eq!(out.counters.invalid, 0, "{what}");
                    assert!(
                        out.film.pixels.iter().all(|px| px.mean.is_finite()),
                        "{what}"
                    );
                    let listed = *listed_clear.get_or_insert(out.counters.shadow_listed_clear);
                    assert_eq!(listed, out.counters.shadow_listed_clear, "{what}");
                    let counters = out.counters.structure_independent();
                    match &first {
                        None => first = Some((out.film, counters)),
                        Some((film, c)) => {
                            assert!(film == &out.film, "{what}: another image");
                            assert_eq!(c, &counters, "{what}");
                        }
                    }
                }
            }
        }
        n += 1;
    }
    // Every bundled scene, and no fewer: a scene that stopped loading would not be skipped.
    assert_eq!(n, 21, "bundled scenes rendered");
}

#[test]
fn extreme_sizes_are_refused_or_rendered_never_nan() {
    for (radius, scale) in [
        ("1e30", "1"),
        ("1e-30", "1"),
        ("1", "1e30"),
        ("1", "1e-30"),
        ("3e38", "10"),
    ] {
        let text = doc(
            WHITE,
            &format!(
                r#"<Sphere radius="{radius}" material="w"><Scale s="{scale}"/><Translate z="10"/></Sphere><PointLight><Color r="1" g="1" b="1"/><Translate y="5"/></PointLight>"#
            ),
            r#"<Render width="16" height="16"/>"#,
        );
        match turboray::format::parse_str(Path::new("t.ray"), &text) {
            Err(e) => assert!(e.line_col().is_some()),
            Ok(desc) => {
                let (_, out) = render_desc(&desc, 1);
                assert_eq!(out.counters.invalid, 0, "radius {radius} scale {scale}");
                assert!(out.film.pixels.iter().all(|p| p.mean.is_finite()));
            }
        }
    }
}

#[test]
fn rays_starting_exactly_on_split_planes_match_brute_force() {
    let mut rng = Rng(31);
    let mut tris = turboray::scene::Mesh::icosphere(3).triangles();
    for _ in 0..400 {
        let c = rng.v(-2.0, 2.0);
        tris.push(TriVerts([c, c + rng.v(-0.3, 0.3), c + rng.v(-0.3, 0.3)]));
    }
    let prims = PrimSet {
        tris,
        spheres: vec![],
    };
    // The planes of the tree the kd-tree structure builds (the build is deterministic).
    let planes = turboray::accel::KdTree::build(&prims).split_planes();
    let kd = Geometry::new(prims.clone(), AccelKind::KdTree);
    let bvh = Geometry::new(prims.clone(), AccelKind::Bvh);
    let brute = Geometry::new(prims, AccelKind::None);
    let mut q = QueryScratch::default();
    assert!(planes.len() > 50);
    for k in 0..6000 {
        let (axis, pos) = planes[k % planes.len()];
        let mut o = rng.v(-2.5, 2.5);
        o[axis] = pos;
        let mut d = rng.v(-1.0, 1.0);
        // A third of the rays lie in the plane (zero component, either sign of zero).
        match k % 3 {
            0 => d[axis] = 0.0,
            1 => d[axis] = -0.0,
            _ => {}
        }
        let r = Ray::new(o, d, 0.0);
        let want = brute.closest(&r, 0.0, f32::INFINITY, &mut q);
        for g in [&kd, &bvh] {
            let got = g.closest(&r, 0.0, f32::INFINITY, &mut q);
            assert_eq!(
                got, want,
                "{g:?} ray {k} from {o} dir {d} (plane {axis} at {pos})"
            );
        }
    }
}

#[test]
fn total_internal_reflection_inside_a_glass_cube() {
    // Camera inside a glass cube looking at a face obliquely: many rays undergo TIR and
    // must carry on as mirror rays (no black where the environment is bright).
    let mut cube = String::new();
    let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z) * 2.0;
    let faces = [
        [
            c(-1.0, -1.0, -1.0),
            c(1.0, -1.0, -1.0),
            c(1.0, 1.0, -1.0),
            c(-1.0, 1.0, -1.0),
        ],
        [
            c(-1.0, -1.0, 1.0),
            c(-1.0, 1.0, 1.0),
            c(1.0, 1.0, 1.0),
            c(1.0, -1.0, 1.0),
        ],
        [
            c(-1.0, -1.0, -1.0),
            c(-1.0, 1.0, -1.0),
            c(-1.0, 1.0, 1.0),
            c(-1.0, -1.0, 1.0),
        ],
        [
            c(1.0, -1.0, -1.0),
            c(1.0, -1.0, 1.0),
            c(1.0, 1.0, 1.0),
            c(1.0, 1.0, -1.0),
        ],
        [
            c(-1.0, -1.0, -1.0),
            c(-1.0, -1.0, 1.0),
            c(1.0, -1.0, 1.0),
            c(1.0, -1.0, -1.0),
        ],
        [
            c(-1.0, 1.0, -1.0),
            c(1.0, 1.0, -1.0),
            c(1.0, 1.0, 1.0),
            c(-1.0, 1.0, 1.0),
        ],
    ];
    for q in faces {
        // Outward winding (counter-clockwise seen from outside).
        cube += &tri_xml(&TriVerts([q[0], q[2], q[1]]), "glass");
        cube += &tri_xml(&TriVerts([q[0], q[3], q[2]]), "glass");
    }
    let text = glass_and_env(
        &cube,
        r#"<Render width="48" height="48" depth="40"><Camera fov="90"><Position x="0.3" y="0.2" z="-0.5"/><LookAt x="1.5" y="1" z="1"/></Camera></Render>"#,
    );
    let desc = parse(&text);
    let (scene, out) = render_desc(&desc, 2);
    assert_eq!(out.counters.invalid, 0);
    // In a cube, reflections only flip signs of the direction's components, so a ray leaves
    // exactly when its largest |component| exceeds cos θc = √(1 − 1/1.5²) ≈ 0.745 (the
    // face it then reaches refracts it out); the others are trapped for ever and go black
    // at the depth limit, as they would in glass.
    let cos_c = (1.0f32 - 1.0 / 2.25).sqrt();
    let (mut lit_ok, mut dark_ok) = (0, 0);
    for y in 0..48 {
        for x in 0..48 {
            let d = scene
                .camera
                .direction(x as f32 + 0.5, y as f32 + 0.5)
                .normalize();
            let m = d.abs().max_element();
            let v = out.film.get(x, y).max_element();
            if m > cos_c + 0.01 {
                assert!(
                    v > 0.05,
                    "pixel {x},{y} escapes (max |d| = {m}) but is black"
                );
                lit_ok += 1;
            } else if m < cos_c - 0.01 {
                assert!(
                    v < 0.05,
                    "pixel {x},{y} is trapped (max |d| = {m}) but shows {v}"
                );
                dark_ok += 1;
            }
        }
    }
    assert!(
        lit_ok > 500 && dark_ok > 100,
        "{lit_ok} escaping, {dark_ok} trapped pixels checked"
    );
    // TIR really happened: more refraction rays than the camera's rays.
    assert!(out.counters.refracted > 2 * 48 * 48, "{:?}", out.counters);
}

#[test]
fn hard_case_scene_files_render_cleanly() {
    // The scenes under tests/scenes/: each renders with no invalid sample, and every pixel
    // is lit (no acne on the far plane or the Earth-sized floor, no black seen from
    // inside the glass sphere).
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/scenes");
    let cases = [
        ("far-plane-1e7.ray", 0..48),
        ("huge-floor-sphere.ray", 24..48),
        ("glass-sphere-inside.ray", 0..48),
    ];
    // Exactly these: a hard case added to the folder must say here what it checks.
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".ray"))
        .collect();
    files.sort();
    let mut named: Vec<String> = cases.iter().map(|c| c.0.to_string()).collect();
    named.sort();
    assert_eq!(files, named);
    for (name, rows) in cases {
        let desc = turboray::format::load(&dir.join(name)).unwrap();
        let (_, out) = render_desc(&desc, 2);
        assert_eq!(out.counters.invalid, 0, "{name}");
        for y in rows {
            for x in 0..48 {
                let v = out.film.get(x, y);
                assert!(
                    v.is_finite() && v.max_element() > 0.15,
                    "{name}: pixel {x},{y} = {v}"
                );
            }
        }
    }
}
