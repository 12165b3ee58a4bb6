//! The wide BVH and the kd-tree must return exactly what testing every primitive returns,
//! through the one query interface renders and `trace` use: same prim, same t and
//! barycentrics (closest hit) and the same answer for any-hit queries, one ray at a time
//! and as streams.

mod common;
use common::Rng;
use glam::Vec3;
use turboray::accel::bvh::{Bvh8, BvhStack};
use turboray::accel::{AccelKind, Geometry, PrimSet, QueryScratch};
use turboray::geometry::robust::{next_float_down, next_float_up};
use turboray::geometry::{Ray, SphereGeom, TriVerts};

/// The intervals each ray is checked with: from 0, and from just before, at and just after
/// the brute-force hit (a hit at exactly `tmin` counts: intervals are half-open).
fn tmins(brute: &Geometry, r: &Ray, s: &mut QueryScratch) -> Vec<f32> {
    let mut v = vec![0.0];
    if let Some(h) = brute.closest(r, 0.0, f32::INFINITY, s) {
        v.extend([next_float_down(h.t), h.t, next_float_up(h.t)]);
    }
    v
}

/// The ends of the occlusion queries from `tmin`: several from 0, one from the others.
fn tmaxes(tmin: f32) -> Vec<f32> {
    if tmin == 0.0 {
        vec![0.25, 1.0, 4.0]
    } else {
        vec![f32::INFINITY]
    }
}

/// Every structure (the wide BVH on its SIMD and its portable path, the kd-tree) against
/// testing every primitive, for closest hit (prim, t and barycentrics) and any hit, from
/// several `tmin` (see `tmins`), skipping the hit primitive, and as streams. Returns how
/// many rays hit from 0.
fn compare(prims: PrimSet, rays: &[Ray], min_hits: usize) -> usize {
    let brute = Geometry::new(prims.clone(), AccelKind::None);
    let kd = Geometry::new(prims.clone(), AccelKind::KdTree);
    let bvh = Geometry::new(prims.clone(), AccelKind::Bvh);
    let simd = Bvh8::build(&prims.tris, &prims.spheres);
    let portable = simd.clone().without_simd();
    // Where the CPU has AVX2 and FMA the BVH must take the SIMD path, or this would
    // compare the portable path with itself.
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        assert!(simd.uses_simd(), "AVX2 is here but the BVH does not use it");
    }
    assert!(!portable.uses_simd());
    let (mut s, mut stack) = (QueryScratch::default(), BvhStack::default());
    let mut hits = 0;
    for (i, r) in rays.iter().enumerate() {
        let first = brute.closest(r, 0.0, f32::INFINITY, &mut s);
        hits += first.is_some() as usize;
        for tmin in tmins(&brute, r, &mut s) {
            let want = brute.closest(r, tmin, f32::INFINITY, &mut s);
            for (name, got) in [
                ("kd-tree", kd.closest(r, tmin, f32::INFINITY, &mut s)),
                ("bvh", bvh.closest(r, tmin, f32::INFINITY, &mut s)),
                ("bvh simd", simd.closest(r, tmin, f32::INFINITY, &mut stack)),
                (
                    "bvh portable",
                    portable.closest(r, tmin, f32::INFINITY, &mut stack),
                ),
            ] {
                assert_eq!(got, want, "{name}: ray {i} from {tmin}: {r:?}");
            }
            for tmax in tmaxes(tmin) {
                let want = brute.occluded(r, tmin, tmax, u32::MAX, &mut s);
                for (name, got) in [
                    ("kd-tree", kd.occluded(r, tmin, tmax, u32::MAX, &mut s)),
                    ("bvh", bvh.occluded(r, tmin, tmax, u32::MAX, &mut s)),
                    (
                        "bvh portable",
                        portable.occluded(r, tmin, tmax, u32::MAX, &mut stack),
                    ),
                ] {
                    assert_eq!(got, want, "{name} occlusion: ray {i} [{tmin}, {tmax})");
                }
            }
        }
        if let Some(h) = first {
            // Skipping the closest primitive: blocked exactly when another one is hit.
            let want = brute.occluded(r, 0.0, f32::INFINITY, h.prim, &mut s);
            for (name, got) in [
                (
                    "kd-tree",
                    kd.occluded(r, 0.0, f32::INFINITY, h.prim, &mut s),
                ),
                ("bvh", bvh.occluded(r, 0.0, f32::INFINITY, h.prim, &mut s)),
                (
                    "bvh portable",
                    portable.occluded(r, 0.0, f32::INFINITY, h.prim, &mut stack),
                ),
            ] {
                assert_eq!(got, want, "{name} occlusion skipping {}: ray {i}", h.prim);
            }
        }
    }
    assert!(
        hits >= min_hits,
        "only {hits} hits: the comparison would be too weak"
    );
    for g in [&bvh, &kd, &brute] {
        compare_streams(g, rays);
    }
    hits
}

/// The stream queries answer as the single ones, in order; every third query is absent
/// and must come back a miss, and the others take different intervals (tmin > 0 too).
fn compare_streams(g: &Geometry, rays: &[Ray]) {
    let interval = |i: usize| ([0.0, 0.5, 0.0][i % 3], [f32::INFINITY, 4.0, 1.0][i % 3]);
    let query = |i: usize| (i % 3 != 2).then(|| (&rays[i], interval(i).0, interval(i).1));
    let mut s = QueryScratch::default();
    let mut seen = 0;
    g.closest_each(
        rays.len(),
        query,
        |i, got| {
            assert_eq!(i, seen, "stream answers out of order");
            seen += 1;
            let want =
                query(i).and_then(|(r, t0, t1)| g.closest(r, t0, t1, &mut QueryScratch::default()));
            assert_eq!(got, want, "{g:?} closest_each ray {i}");
        },
        &mut s,
    );
    assert_eq!(seen, rays.len());
    let mut seen = 0;
    g.occluded_each(
        rays.len(),
        query,
        |i, got| {
            assert_eq!(i, seen, "stream answers out of order");
            seen += 1;
            let want = query(i).is_some_and(|(r, t0, t1)| {
                g.occluded(r, t0, t1, u32::MAX, &mut QueryScratch::default())
            });
            assert_eq!(got, want, "{g:?} occluded_each ray {i}");
        },
        &mut s,
    );
    assert_eq!(seen, rays.len());
}

fn random_rays(rng: &mut Rng, n: usize, lo: f32, hi: f32) -> Vec<Ray> {
    (0..n)
        .map(|_| {
            let o = rng.v(lo, hi);
            let target = rng.v(lo * 0.5, hi * 0.5);
            Ray::new(o, target - o, 0.0)
        })
        .collect()
}

#[test]
fn random_triangles_and_spheres() {
    let mut rng = Rng(7);
    let mut prims = PrimSet::default();
    for _ in 0..3000 {
        let c = rng.v(-10.0, 10.0);
        let s = 0.2 + 2.0 * rng.f();
        prims
            .tris
            .push(TriVerts([c, c + rng.v(-s, s), c + rng.v(-s, s)]));
    }
    for _ in 0..200 {
        prims.spheres.push(SphereGeom {
            center: rng.v(-10.0, 10.0),
            radius: 0.05 + rng.f(),
        });
    }
    let rays = random_rays(&mut rng, 4000, -15.0, 15.0);
    compare(prims, &rays, 1000);
}

/// Scenes of a few primitives, which the BVH searches without its tree (every packet, and
/// the spheres through their lane filter), answer as brute force: closest hits with
/// their barycentrics, occlusion, skipping, tmin > 0, on both kernels and in streams.
#[test]
fn scenes_of_a_few_primitives_are_searched_flat_and_answer_as_brute_force() {
    let mut rng = Rng(23);
    let mut flat_scenes = 0;
    for (tris, spheres) in [
        (2, 4),
        (0, 3),
        (5, 0),
        (16, 16),
        (1, 1),
        (9, 12),
        (2, 16),
        (10, 2),
        (12, 0),
        (14, 1),
        (9, 0),
    ] {
        let mut prims = PrimSet::default();
        for _ in 0..tris {
            let c = rng.v(-3.0, 3.0);
            let s = 0.5 + 3.0 * rng.f();
            prims
                .tris
                .push(TriVerts([c, c + rng.v(-s, s), c + rng.v(-s, s)]));
        }
        for _ in 0..spheres {
            prims.spheres.push(SphereGeom {
                center: rng.v(-3.0, 3.0),
                radius: 0.1 + rng.f(),
            });
        }
        let bvh = Bvh8::build(&prims.tris, &prims.spheres);
        flat_scenes += bvh.is_flat() as usize;
        let mut rays = random_rays(&mut rng, 3000, -6.0, 6.0);
        // Lines grazing each sphere, just inside and just outside its radius.
        for s in &prims.spheres {
            for k in [-2.0f32, -1.0, 0.0, 1.0, 2.0] {
                let edge = s.radius * (1.0 + k * f32::EPSILON);
                let o = s.center + Vec3::new(-10.0, edge, 0.0);
                rays.push(Ray::new(o, Vec3::X, 0.0));
            }
        }
        compare(prims, &rays, 200);
    }
    assert!(
        flat_scenes >= 5,
        "only {flat_scenes} scenes took the flat search"
    );
}

/// A mesh large enough for the BVH builder to bin and partition its top nodes in chunks on
/// several threads, its faces in no spatial order (as an OBJ file may store them).
#[test]
fn a_large_mesh_in_no_spatial_order() {
    let mut rng = Rng(5);
    let mut tris = turboray::scene::Mesh::icosphere(6).triangles();
    for i in (1..tris.len()).rev() {
        tris.swap(i, (rng.next() % (i as u64 + 1)) as usize);
    }
    assert!(tris.len() > 1 << 16);
    let rays = random_rays(&mut rng, 300, -2.0, 2.0);
    let hits = compare(
        PrimSet {
            tris,
            spheres: Vec::new(),
        },
        &rays,
        100,
    );
    assert!(hits < rays.len(), "some rays miss");
}

#[test]
fn axis_parallel_and_signed_zero_directions() {
    let mut rng = Rng(11);
    let mut prims = PrimSet::default();
    // A grid of axis-aligned quads (flat boxes, shared edges on split planes).
    for i in 0..20 {
        for j in 0..20 {
            let (x, z) = (i as f32, j as f32);
            let y = ((i * 7 + j * 3) % 5) as f32;
            prims.tris.push(TriVerts([
                Vec3::new(x, y, z),
                Vec3::new(x + 1.0, y, z),
                Vec3::new(x + 1.0, y, z + 1.0),
            ]));
            prims.tris.push(TriVerts([
                Vec3::new(x, y, z),
                Vec3::new(x + 1.0, y, z + 1.0),
                Vec3::new(x, y, z + 1.0),
            ]));
        }
    }
    let mut rays = Vec::new();
    for _ in 0..3000 {
        let o = Vec3::new(rng.f() * 22.0 - 1.0, 8.0, rng.f() * 22.0 - 1.0);
        // Snap some origins to integer coordinates: exactly on split planes and edges.
        let o = if rng.f() < 0.5 { o.round() } else { o };
        let d = match rng.next() % 4 {
            0 => Vec3::new(0.0, -1.0, 0.0),
            1 => Vec3::new(-0.0, -1.0, 0.0),
            2 => Vec3::new(0.0, -1.0, -0.0),
            _ => Vec3::new(rng.f() - 0.5, -1.0, 0.0),
        };
        rays.push(Ray::new(o, d, 0.0));
    }
    // Rays lying in a split plane (y constant).
    for k in 0..500 {
        let y = (k % 5) as f32;
        rays.push(Ray::new(
            Vec3::new(-1.0, y, rng.f() * 20.0),
            Vec3::new(1.0, 0.0, 0.0),
            0.0,
        ));
    }
    compare(prims, &rays, 2000);
}

#[test]
fn oblique_rays_through_box_corners_and_shared_edges() {
    // A bumpy grid whose leaf boxes meet at integer coordinates; rays in general
    // directions (the BVH's shorter node test) aimed exactly at grid vertices and edge
    // midpoints graze box corners, edges and faces. Repeated far from the origin, where
    // one ulp is large.
    for offset in [0.0f32, 4096.0] {
        let mut rng = Rng(23);
        let base = Vec3::splat(offset);
        let height = |i: usize, j: usize| ((i * 5 + j * 11) % 7) as f32 * 0.25;
        let p = |i: usize, j: usize| base + Vec3::new(i as f32, height(i, j), j as f32);
        let mut tris = Vec::new();
        for i in 0..24 {
            for j in 0..24 {
                tris.push(TriVerts([p(i, j), p(i + 1, j), p(i + 1, j + 1)]));
                tris.push(TriVerts([p(i, j), p(i + 1, j + 1), p(i, j + 1)]));
            }
        }
        let mut rays = Vec::new();
        for _ in 0..2000 {
            // Inner vertices and edges only: a ray at the grid's rim may pass just outside.
            let (i, j) = (
                1 + (rng.next() % 22) as usize,
                1 + (rng.next() % 22) as usize,
            );
            let target = match rng.next() % 3 {
                0 => p(i, j),
                1 => (p(i, j) + p(i + 1, j)) * 0.5,
                _ => (p(i, j) + p(i, j + 1)) * 0.5,
            };
            // Steeper than any of the surface's triangles (slope at most 1.5·√2), so that a ray
            // missing its target by a rounding still meets the surface right there (a
            // grazing ray at a peak could pass over it and leave the grid).
            let off = rng.v(-6.0, 6.0);
            let o = target + Vec3::new(off.x, 20.0, off.z);
            rays.push(Ray::new(o, target - o, 0.0));
        }
        // Every ray is aimed at a point of the surface: every one must hit.
        let n = rays.len();
        let hits = compare(
            PrimSet {
                tris,
                spheres: Vec::new(),
            },
            &rays,
            n,
        );
        assert_eq!(hits, n, "offset {offset}");
    }
}

#[test]
fn rays_aimed_at_every_vertex_and_edge_of_a_closed_mesh_all_hit() {
    // Through cell corners and shared edges of the structures: from inside the sphere
    // every ray must hit; from outside, every ray at a front-facing point too.
    let tris = turboray::scene::Mesh::icosphere(3).triangles();
    for eye in [Vec3::new(0.1, 0.05, 0.0), Vec3::new(2.5, 1.3, -1.7)] {
        let mut rays = Vec::new();
        for t in &tris {
            let [a, b, c] = t.0;
            for target in [a, b, c, (a + b) * 0.5, (b + c) * 0.5, (c + a) * 0.5] {
                // Seen from outside, only points well inside the silhouette (a ray at a
                // silhouette point may graze past it).
                let d = (target - eye).normalize();
                if eye.length() > 1.0 && d.dot(target.normalize()) > -0.2 {
                    continue;
                }
                rays.push(Ray::new(eye, target - eye, 0.0));
            }
        }
        let n = rays.len();
        let hits = compare(
            PrimSet {
                tris: tris.clone(),
                spheres: Vec::new(),
            },
            &rays,
            n,
        );
        assert_eq!(hits, n, "from {eye}");
    }
}

#[test]
fn real_mesh_bunny() {
    let mesh = turboray::scene::Mesh::load_obj(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/bunny.obj"
    )))
    .unwrap();
    let tris = mesh.triangles();
    assert_eq!(tris.len(), 69451);
    let mut rng = Rng(3);
    let lo = Vec3::new(-0.095, 0.03, -0.062);
    let hi = Vec3::new(0.062, 0.188, 0.059);
    let mut rays = Vec::new();
    // Rays from outside towards random points in the bounding box.
    for _ in 0..600 {
        let o = (lo + hi) * 0.5 + (rng.v(-1.0, 1.0)).normalize() * 0.3;
        let t = lo + (hi - lo) * rng.v(0.0, 1.0);
        rays.push(Ray::new(o, t - o, 0.0));
    }
    // Rays from vertices of the mesh (on the surface) in random directions.
    for _ in 0..400 {
        let p = mesh.positions[(rng.next() % mesh.positions.len() as u64) as usize];
        rays.push(Ray::new(p, rng.v(-1.0, 1.0), 0.0));
    }
    compare(
        PrimSet {
            tris,
            spheres: Vec::new(),
        },
        &rays,
        400,
    );
}

#[test]
fn straddling_primitive_found_early_is_not_returned_before_a_closer_one() {
    // A crosses the ray beyond the first leaf's exit; B is closer (the classic kd-tree
    // early-exit bug: a hit outside the current cell may not end the search).
    let a = TriVerts([
        Vec3::new(-0.5, -1.0, -1.0),
        Vec3::new(1.5, -1.0, 1.0),
        Vec3::new(1.5, 1.0, 0.0),
    ]);
    let mut prims = PrimSet {
        tris: vec![a],
        spheres: vec![],
    };
    for k in 0..40 {
        // Clutter so the tree has several leaves along x.
        let x = -0.4 + k as f32 * 0.05;
        prims.tris.push(TriVerts([
            Vec3::new(x, 2.0, 0.0),
            Vec3::new(x + 0.01, 2.0, 0.0),
            Vec3::new(x, 2.1, 0.0),
        ]));
    }
    prims.tris.push(TriVerts([
        Vec3::new(0.5, -0.1, -0.1),
        Vec3::new(0.5, 0.1, -0.1),
        Vec3::new(0.5, 0.0, 0.1),
    ]));
    let b_index = prims.tris.len() as u32 - 1;
    let r = Ray::new(Vec3::new(-2.0, 0.0, 0.0), Vec3::X, 0.0);
    for kind in AccelKind::ALL {
        let g = Geometry::new(prims.clone(), kind);
        let hit = g.closest(&r, 0.0, f32::INFINITY, &mut QueryScratch::default());
        assert_eq!(hit.unwrap().prim, b_index, "{kind:?}");
    }
}

#[test]
fn the_parallel_build_gives_the_same_tree_on_any_thread_count() {
    let prims = PrimSet {
        tris: turboray::scene::Mesh::icosphere(5).triangles(),
        spheres: Vec::new(),
    };
    let build = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| turboray::accel::KdTree::build(&prims))
    };
    let one = build(1);
    assert!(
        one.stats().prims > 4096 * 4,
        "too small to split in parallel"
    );
    assert_eq!(one, build(2));
    assert_eq!(one, build(3));
    // The wide BVH's subtrees are built in parallel too.
    let bvh = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| Bvh8::build(&prims.tris, &prims.spheres))
    };
    // Empty packet lanes hold NaN, which is never equal to itself: compare the printed trees.
    let one = format!("{:?}", bvh(1));
    assert!(one.len() > 100_000);
    assert_eq!(one, format!("{:?}", bvh(2)));
    assert_eq!(one, format!("{:?}", bvh(3)));
}
