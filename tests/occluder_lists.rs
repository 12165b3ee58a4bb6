//! Occluder lists and light buffers must answer every shadow ray exactly as testing every
//! primitive does: each primitive that can block a segment from a shading point to a
//! light is listed (the floor a point lies on and nothing needed left out), small scenes'
//! lane lists equal the cone's test of each primitive, and eight rays tested together
//! against a list answer as each ray alone.

mod common;
use common::Rng;
use glam::Vec3;
use turboray::accel::{AccelKind, Geometry, PrimSet, QueryScratch};
use turboray::geometry::robust::next_float_up;
use turboray::geometry::{Ray, SphereGeom, TriVerts};

/// Checks the occluder lists of `geom` from random apexes (`apex()`, with the primitive it
/// lies on, if any, to skip) to random balls: every primitive that blocks a segment from
/// the apex to a point of the ball is listed, so the listed answer equals the tree's.
/// Returns (trials listed, lists shorter than half the scene, blocking tests, segments).
fn check_occluder_lists(
    geom: &Geometry,
    rng: &mut Rng,
    trials: usize,
    rays: u32,
    mut apex: impl FnMut(&mut Rng) -> (Vec3, u32),
    mut light: impl FnMut(&mut Rng) -> (Vec3, f32),
) -> (u32, u32, u32, u32) {
    let n = geom.prims.len() as u32;
    let mut scratch = QueryScratch::default();
    let mut list = Vec::new();
    let (mut listed, mut short_lists, mut blocked, mut segments) = (0, 0, 0, 0);
    for trial in 0..trials {
        let (apex, skip) = apex(rng);
        let (centre, radius) = light(rng);
        if !geom.occluders_in_cone(apex, centre, radius, rays, skip, &mut list, &mut scratch) {
            continue;
        }
        listed += 1;
        short_lists += (list.len() < n as usize / 2) as u32;
        for _ in 0..48 {
            // A point of the ball (rejection sampling of the unit ball).
            let q = loop {
                let u = rng.v(-1.0, 1.0);
                if u.length_squared() <= 1.0 {
                    break centre + u * radius;
                }
            };
            let ray = Ray::new(apex, q - apex, 0.0);
            for p in (0..n).filter(|&p| p != skip) {
                if geom.occluded_by_any_of(&ray, 0.0, 1.0, &[p]) {
                    blocked += 1;
                    assert!(
                        list.contains(&p),
                        "trial {trial}: prim {p} blocks {ray:?} but is not listed"
                    );
                }
            }
            assert_eq!(
                geom.occluded(&ray, 0.0, 1.0, skip, &mut scratch),
                geom.occluded_by_any_of(&ray, 0.0, 1.0, &list)
            );
            segments += 1;
        }
    }
    (listed, short_lists, blocked, segments)
}

fn random_prims(rng: &mut Rng, tris: usize, spheres: usize, size: f32) -> PrimSet {
    let mut prims = PrimSet::default();
    for _ in 0..tris {
        let c = rng.v(-6.0, 6.0);
        let s = 0.1 + size * rng.f();
        prims
            .tris
            .push(TriVerts([c, c + rng.v(-s, s), c + rng.v(-s, s)]));
    }
    for _ in 0..spheres {
        prims.spheres.push(SphereGeom {
            center: rng.v(-6.0, 6.0),
            radius: 0.05 + size * rng.f() / 1.5,
        });
    }
    prims
}

#[test]
fn occluder_lists_hold_every_primitive_that_blocks_a_segment_to_the_light() {
    // Small scenes list from every primitive's box, larger ones gather from the BVH (and
    // give up past a few candidates).
    let mut rng = Rng(11);
    for (tris, spheres, size, rays, min_listed) in [
        (40, 20, 1.5, 48, 300),
        (40, 20, 1.5, 2, 300),
        (600, 60, 0.3, 48, 150),
    ] {
        let geom = Geometry::new(random_prims(&mut rng, tris, spheres, size), AccelKind::Bvh);
        let n = geom.prims.len() as u32;
        let (listed, short, blocked, segments) = check_occluder_lists(
            &geom,
            &mut rng,
            400,
            rays,
            |rng| {
                let skip = if rng.next() % 3 == 0 {
                    rng.next() as u32 % n
                } else {
                    u32::MAX
                };
                (rng.v(-7.0, 7.0), skip)
            },
            |rng| (rng.v(-12.0, 12.0), 0.05 + 4.0 * rng.f()),
        );
        assert!(
            listed > min_listed && short * 4 > listed * 3,
            "{n} prims: {listed} listed, {short} short"
        );
        assert!(
            blocked > segments / 40,
            "{blocked} blocking tests of {segments} segments"
        );
    }
}

#[test]
fn a_light_cast_by_one_ray_takes_the_tree() {
    // One ray is cheaper through the structure than listed, in a small scene too.
    let mut rng = Rng(3);
    let geom = Geometry::new(random_prims(&mut rng, 10, 5, 1.0), AccelKind::Bvh);
    let (mut out, mut scratch) = (Vec::new(), QueryScratch::default());
    let far = Vec3::new(0.0, 40.0, 0.0);
    assert!(!geom.occluders_in_cone(Vec3::ZERO, far, 2.0, 1, u32::MAX, &mut out, &mut scratch));
    assert!(geom.occluders_in_cone(Vec3::ZERO, far, 2.0, 2, u32::MAX, &mut out, &mut scratch));
}

#[test]
fn occluder_lists_leave_out_the_floor_and_the_sphere_a_point_lies_on_and_nothing_else() {
    // A tiled floor at y = 0 with walls and spheres resting on it (touching it); apexes exactly on the floor (a floor's hit points have no error, so shadow
    // rays start on the plane) or just outside a sphere, lights above and beside: the
    // coplanar tiles and the sphere itself are left out of the lists, which must still
    // hold every blocker.
    let mut rng = Rng(5);
    let mut prims = PrimSet::default();
    for i in -6..6 {
        for k in -6..6 {
            let (x, z) = (i as f32 * 1.5, k as f32 * 1.5);
            let a = Vec3::new(x, 0.0, z);
            let b = Vec3::new(x + 1.5, 0.0, z);
            let c = Vec3::new(x + 1.5, 0.0, z + 1.5);
            let d = Vec3::new(x, 0.0, z + 1.5);
            prims.tris.push(TriVerts([a, b, c]));
            prims.tris.push(TriVerts([a, c, d]));
        }
    }
    // Walls flat across x or z, which do block (a flat box is left out only in the apex's
    // plane).
    for k in 0..6 {
        let c = rng.v(-7.0, 7.0);
        let (h, w) = (1.0 + 2.0 * rng.f(), 1.0 + 2.0 * rng.f());
        let e = if k % 2 == 0 { Vec3::Z * w } else { Vec3::X * w };
        let (a, b) = (Vec3::new(c.x, 0.0, c.z), Vec3::new(c.x, 0.0, c.z) + e);
        let up = Vec3::Y * h;
        prims.tris.push(TriVerts([a, b, b + up]));
        prims.tris.push(TriVerts([a, b + up, a + up]));
    }
    for _ in 0..12 {
        let r = 0.2 + rng.f();
        let c = rng.v(-8.0, 8.0);
        prims.spheres.push(SphereGeom {
            center: Vec3::new(c.x, r, c.z),
            radius: r,
        });
    }
    let spheres = prims.spheres.clone();
    for kind in [AccelKind::Bvh, AccelKind::KdTree] {
        let geom = Geometry::new(prims.clone(), kind);
        let (listed, short, blocked, _) = check_occluder_lists(
            &geom,
            &mut rng,
            400,
            48,
            |rng| {
                if rng.next() % 2 == 0 {
                    let p = rng.v(-9.0, 9.0);
                    let (i, k) = (((p.x + 9.0) / 1.5) as u32, ((p.z + 9.0) / 1.5) as u32);
                    let tile = (i.min(11) * 12 + k.min(11)) * 2;
                    (Vec3::new(p.x, 0.0, p.z), tile + (rng.next() % 2) as u32)
                } else {
                    let k = rng.next() as usize % spheres.len();
                    let s = spheres[k];
                    let n = rng.v(-1.0, 1.0).normalize();
                    let p = s.center + n * (s.radius * (1.0 + 1e-6));
                    (p, u32::MAX)
                }
            },
            |rng| {
                let c = rng.v(-20.0, 20.0);
                (
                    Vec3::new(c.x, 2.0 + c.y.abs() * 3.0, c.z),
                    0.1 + 3.0 * rng.f(),
                )
            },
        );
        // Lists are made by the BVH alone above 64 primitives (and the floor makes 288).
        if kind != AccelKind::Bvh {
            assert_eq!(listed, 0);
            continue;
        }
        assert!(
            listed > 250 && short == listed,
            "{listed} listed, {short} short"
        );
        assert!(blocked > 100, "{blocked} blocking tests");
    }
}

/// A small scene's occluder list (its boxes tested eight to a lane group) is the list the
/// cone's test of each primitive on its own gives, in index order: for triangles and
/// spheres, degenerate triangles, a skipped primitive, and every group size up to 64.
#[test]
fn small_scene_lists_are_each_primitive_tested_on_its_own() {
    use turboray::accel::bvh::Region;
    use turboray::accel::cone::LightCone;
    let mut rng = Rng(0x5ca1);
    let mut compared = 0;
    for n in [1usize, 5, 8, 9, 17, 64] {
        let mut prims = PrimSet {
            tris: Vec::new(),
            spheres: Vec::new(),
        };
        for k in 0..n {
            if k % 3 == 2 {
                prims.spheres.push(SphereGeom {
                    center: rng.v(-6.0, 6.0),
                    radius: 0.05 + rng.f(),
                });
            } else {
                let a = rng.v(-6.0, 6.0);
                let d = rng.v(-3.0, 3.0);
                // Every fourth is degenerate: three points on a line.
                let c = if k % 4 == 1 {
                    a + d * 2.0
                } else {
                    a + rng.v(-3.0, 3.0)
                };
                prims.tris.push(TriVerts([a, a + d, c]));
            }
        }
        let geom = Geometry::new(prims.clone(), AccelKind::Bvh);
        let mut scratch = QueryScratch::default();
        let mut list = Vec::new();
        for trial in 0..600 {
            let apex = rng.v(-8.0, 8.0);
            let centre = rng.v(-8.0, 8.0) + Vec3::new(0.0, 20.0, 0.0);
            let radius = 0.1 + 3.0 * rng.f();
            let skip = if trial % 4 == 0 {
                (trial % n) as u32
            } else {
                u32::MAX
            };
            if !geom.occluders_in_cone(apex, centre, radius, 9, skip, &mut list, &mut scratch) {
                continue;
            }
            let cone = LightCone::new(apex, centre, radius).unwrap();
            let want: Vec<u32> = (0..n)
                .filter(|&i| {
                    i as u32 != skip
                        && match prims.tris.get(i) {
                            Some(t) => !t.is_degenerate() && cone.may_reach_triangle(t),
                            None => cone.may_reach_sphere(&prims.spheres[i - prims.tris.len()]),
                        }
                })
                .map(|i| i as u32)
                .collect();
            assert_eq!(list, want, "{n} prims, trial {trial}");
            compared += 1;
        }
    }
    assert!(compared > 2000, "{compared} lists compared");
}

/// A light just above the shelf of `light_buffer_scene`, nearer than any face of its
/// buffer reaches: the shelf must be listed in every cell.
const SHELF_LIGHT: Vec3 = Vec3::new(0.5, 5.0001, 0.25);

/// A scene for light buffers: a floor of axis-aligned tiles at y = 0 (the case the
/// buffer's plane rule serves), a wall across x, random triangles (every fifth degenerate)
/// and spheres.
fn light_buffer_scene(rng: &mut Rng, tiles: usize, others: usize) -> PrimSet {
    let mut prims = PrimSet::default();
    for i in 0..tiles {
        for k in 0..tiles {
            let (x, z) = (i as f32 * 2.0 - tiles as f32, k as f32 * 2.0 - tiles as f32);
            let p = |dx: f32, dz: f32| Vec3::new(x + dx, 0.0, z + dz);
            prims
                .tris
                .push(TriVerts([p(0.0, 0.0), p(0.0, 2.0), p(2.0, 2.0)]));
            prims
                .tris
                .push(TriVerts([p(0.0, 0.0), p(2.0, 2.0), p(2.0, 0.0)]));
        }
    }
    let w = |y: f32, z: f32| Vec3::new(-3.0, y, z);
    prims
        .tris
        .push(TriVerts([w(0.0, -4.0), w(4.0, -4.0), w(4.0, 4.0)]));
    // A shelf at y = 5 (`SHELF_LIGHT` hangs just above it).
    let h = |x: f32, z: f32| Vec3::new(x, 5.0, z);
    prims
        .tris
        .push(TriVerts([h(-4.0, -4.0), h(4.0, -4.0), h(0.0, 4.0)]));
    for k in 0..others {
        let a = rng.v(-5.0, 5.0) + Vec3::new(0.0, 4.0, 0.0);
        if k % 2 == 0 {
            let d = rng.v(-2.0, 2.0);
            let c = if k % 5 == 0 {
                a + d * 3.0
            } else {
                a + rng.v(-2.0, 2.0)
            };
            prims.tris.push(TriVerts([a, a + d, c]));
        } else {
            prims.spheres.push(SphereGeom {
                center: a,
                radius: 0.05 + rng.f(),
            });
        }
    }
    prims
}

/// A light buffer's answer for a shadow ray (from a point to the light: t in (0, 1)) is
/// testing every primitive's: for points anywhere, on the floor's plane (their tile
/// skipped, as the renderer skips the triangle a ray leaves), just above and below it, in
/// directions on the cells' edges and on the faces' edges, with lights above, below and
/// in the floor's plane, in the wall's, next to a sphere and just above a shelf.
#[test]
fn light_buffers_answer_as_testing_every_primitive() {
    use turboray::accel::light_buffer::{BufferAnswer, LightBuffer};
    let mut rng = Rng(0x11b0);
    let mut s = QueryScratch::default();
    let (mut tested, mut clear, mut blocked) = (0, 0, 0);
    for (tiles, others) in [(2, 4), (4, 12), (6, 40), (1, 0)] {
        let prims = light_buffer_scene(&mut rng, tiles, others);
        let brute = Geometry::new(prims.clone(), AccelKind::None);
        let first_sphere = prims
            .spheres
            .first()
            .map(|s| s.center + Vec3::X * s.radius * 1.01);
        let mut lights = vec![
            Vec3::new(1.5, 20.0, -2.5),
            Vec3::new(-0.3, 6.0, 0.7),
            Vec3::new(2.0, -7.0, 1.0),
            Vec3::new(9.0, 0.0, 1.0),
            Vec3::new(-3.0, 1.0, 0.5),
            SHELF_LIGHT,
        ];
        lights.extend(first_sphere);
        for light in lights {
            let buf = LightBuffer::build(&prims, light).expect("a finite scene has a buffer");
            let mut origins: Vec<(Vec3, u32)> = Vec::new();
            for _ in 0..3000 {
                origins.push((rng.v(-8.0, 8.0) + Vec3::Y * 3.0, u32::MAX));
            }
            // On the floor and just off it, the tile it lies on skipped.
            for _ in 0..3000 {
                let (x, z) = (rng.f(), rng.f());
                let (i, k) = ((x * tiles as f32) as usize, (z * tiles as f32) as usize);
                let (i, k) = (i.min(tiles - 1), k.min(tiles - 1));
                let (x, z) = (x * 2.0 * tiles as f32, z * 2.0 * tiles as f32);
                let p = Vec3::new(x - tiles as f32, 0.0, z - tiles as f32);
                let (fx, fz) = (x - 2.0 * i as f32, z - 2.0 * k as f32);
                let tri = (2 * (i * tiles + k) + (fx > fz) as usize) as u32;
                for y in [0.0, next_float_up(0.0), 1e-6, -1e-6] {
                    origins.push((p + Vec3::Y * y, tri));
                }
            }
            // Directions on cells' and faces' edges: u and v at multiples of 1/16.
            for _ in 0..1500 {
                let u = (rng.next() % 33) as f32 / 16.0 - 1.0;
                let v = (rng.next() % 33) as f32 / 16.0 - 1.0;
                let axis = (rng.next() % 3) as usize;
                let sign = if rng.next().is_multiple_of(2) {
                    1.0
                } else {
                    -1.0
                };
                let mut d = Vec3::ZERO;
                d[axis] = sign;
                d[(axis + 1) % 3] = u;
                d[(axis + 2) % 3] = v;
                origins.push((light + d * (0.5 + 12.0 * rng.f()), u32::MAX));
            }
            for (o, skip) in origins {
                let ray = Ray::new(o, light - o, 0.0);
                let want = brute.occluded(&ray, 0.0, 1.0, skip, &mut s);
                match buf.occluded(&prims, &ray, skip) {
                    BufferAnswer::Unknown => continue,
                    BufferAnswer::Clear => {
                        assert!(!want, "{o} to {light}: clear, but blocked");
                        clear += 1;
                    }
                    BufferAnswer::Tested(got) => {
                        assert_eq!(got, want, "{o} to {light}, skipping {skip}");
                        tested += 1;
                        blocked += got as usize;
                    }
                }
            }
        }
    }
    assert!(
        tested > 20_000 && clear > 20_000 && blocked > 5_000,
        "{tested} tested, {clear} clear, {blocked} blocked"
    );
}

/// Eight shadow rays from one origin tested together against a list (a sphere four rays
/// at a time) answer as each ray tested alone: random origins and light points among
/// random triangles and spheres, some origins on a sphere, every subset of lanes, lists
/// of every length.
#[test]
#[allow(clippy::needless_range_loop)] // rays index every axis's array
fn eight_rays_against_a_list_answer_as_each_ray_alone() {
    let mut rng = Rng(0x8ea7);
    let geom = Geometry::new(random_prims(&mut rng, 30, 30, 1.5), AccelKind::Bvh);
    let n = geom.prims.len() as u32;
    let (mut blocked, mut rays) = (0, 0);
    for trial in 0..3000 {
        let origin = if trial % 4 == 0 {
            let s = geom.prims.spheres[rng.next() as usize % geom.prims.spheres.len()];
            s.center + rng.v(-1.0, 1.0).normalize() * s.radius
        } else {
            rng.v(-7.0, 7.0)
        };
        let light = rng.v(-12.0, 12.0);
        let mut ends = [[0.0f32; 8]; 3];
        for k in 0..8 {
            let p = light + rng.v(-2.0, 2.0);
            for a in 0..3 {
                ends[a][k] = p[a];
            }
        }
        let lanes = (rng.next() % 256) as u32;
        let candidates: Vec<u32> = (0..n).filter(|_| rng.next().is_multiple_of(3)).collect();
        let got = geom.occluded_by_any_of8(origin, &ends, lanes, 0.0, 1.0, &candidates);
        for k in 0..8 {
            let end = Vec3::new(ends[0][k], ends[1][k], ends[2][k]);
            let ray = Ray::new(origin, end - origin, 0.0);
            let want = lanes >> k & 1 == 1 && geom.occluded_by_any_of(&ray, 0.0, 1.0, &candidates);
            assert_eq!(got >> k & 1 == 1, want, "trial {trial} ray {k}");
            blocked += want as u32;
            rays += lanes >> k & 1;
        }
    }
    assert!(
        blocked > rays / 10 && blocked < rays * 9 / 10,
        "{blocked} of {rays}"
    );
}

/// `unblocked="exact"` integrates a sphere light where nothing can block it, decided from
/// the scene's boxes: the same decision in every structure, so the image is the same bit
/// for bit. Past 64 primitives (where the BVH gathers lists and the others have none) it
/// decides nothing, so no structure integrates. Balls in a row on a floor under a sphere
/// light and a rectangle light of 4 samples, and of one: with 8 balls the floor's
/// unblocked points are integrated (not for the rectangle of one sample, which is always
/// sampled), with 80 none are.
#[test]
fn exact_unblocked_light_is_decided_alike_in_every_structure() {
    let sphere = |samples: u32| {
        format!(
            r#"<SphereLight radius="1" samples="{samples}"><Color r="1" g="1" b="1"/><Translate x="2" y="6" z="1"/></SphereLight>"#
        )
    };
    let rect = |samples: u32| {
        format!(
            r#"<RectangleLight samples="{samples}"><Vertex x="1" y="6" z="0"/><Vertex x="3" y="6" z="0"/><Vertex x="3" y="6.5" z="2"/><Vertex x="1" y="6.5" z="2"/><Color r="1" g="1" b="1"/></RectangleLight>"#
        )
    };
    let scene = |balls: usize, light: &str| {
        let spheres: String = (0..balls)
            .map(|i| {
                let x = (i % 10) as f32 * 0.6 - 3.0;
                let z = (i / 10) as f32 * 0.6 - 2.0;
                format!(r#"<Sphere radius="0.25" material="d"><Translate x="{x}" y="0.25" z="{z}"/></Sphere>"#)
            })
            .collect();
        format!(
            r#"<TurboRAY>
  <Materials><Material name="d"><Diffuse r="0.8" g="0.8" b="0.8"/></Material></Materials>
  <Scene>
    <Triangle material="d"><Vertex x="-20" y="0" z="-20"/><Vertex x="-20" y="0" z="20"/><Vertex x="20" y="0" z="20"/></Triangle>
    <Triangle material="d"><Vertex x="-20" y="0" z="-20"/><Vertex x="20" y="0" z="20"/><Vertex x="20" y="0" z="-20"/></Triangle>
    {spheres}
    {light}
  </Scene>
  <Render width="24" height="18" depth="0">
    <Camera fov="60"><Position x="0" y="5" z="-8"/><LookAt x="0" y="0" z="0"/></Camera>
  </Render>
</TurboRAY>"#
        )
    };
    let lights = [
        (sphere(4), true),
        (sphere(1), true),
        (rect(4), true),
        (rect(1), false),
    ];
    for ((light, integrates), balls) in lights.iter().flat_map(|l| [(l, 8), (l, 80)]) {
        let mut desc = common::parse(&scene(balls, light));
        let mut first = None;
        for accel in AccelKind::ALL {
            desc.render.accel = accel;
            let (_, out) = common::render_desc(&desc, 2);
            let integrated = out.counters.light_samples_integrated;
            assert_eq!(
                integrated > 0,
                balls < 64 && *integrates,
                "{balls} balls, {light}, {}",
                accel.name()
            );
            match &first {
                None => first = Some(out.film),
                Some(film) => assert!(film == &out.film, "{balls} balls: {} differs", accel.name()),
            }
        }
    }
}
