//! The kd-tree must return exactly what testing every primitive returns: same prim, same t.

use glam::Vec3;
use turboray::accel::{PrimSet, StaticGeometry};
use turboray::geometry::{Ray, RayPrecomp, SphereGeom, TriVerts};

/// Small deterministic generator for test data (splitmix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(
            lo + (hi - lo) * self.f(),
            lo + (hi - lo) * self.f(),
            lo + (hi - lo) * self.f(),
        )
    }
}

fn compare(prims: PrimSet, rays: &[Ray]) {
    let kd = StaticGeometry::new(prims.clone(), true);
    let brute = StaticGeometry::new(prims, false);
    let mut hits = 0;
    for (i, r) in rays.iter().enumerate() {
        let rp = RayPrecomp::new(*r);
        let a = kd.closest(&rp, 0.0, f32::INFINITY);
        let b = brute.closest(&rp, 0.0, f32::INFINITY);
        assert_eq!(
            a.map(|h| (h.prim, h.t)),
            b.map(|h| (h.prim, h.t)),
            "ray {i}: {r:?}"
        );
        hits += b.is_some() as usize;
        for tmax in [0.5f32, 2.0, 10.0] {
            assert_eq!(
                kd.occluded(&rp, 0.0, tmax),
                brute.occluded(&rp, 0.0, tmax),
                "occlusion ray {i} tmax {tmax}"
            );
        }
    }
    assert!(
        hits > rays.len() / 20,
        "too few hits ({hits}) for a meaningful comparison"
    );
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
    compare(prims, &rays);
}

#[test]
fn debug_small() {
    for n in [2usize, 3, 5, 10, 30, 100] {
        let mut rng = Rng(7);
        let mut prims = PrimSet::default();
        for _ in 0..n {
            let c = rng.v(-10.0, 10.0);
            let s = 0.2 + 2.0 * rng.f();
            prims
                .tris
                .push(TriVerts([c, c + rng.v(-s, s), c + rng.v(-s, s)]));
        }
        let kd = StaticGeometry::new(prims.clone(), true);
        let brute = StaticGeometry::new(prims, false);
        let rays = random_rays(&mut rng, 20000, -15.0, 15.0);
        for r in &rays {
            let rp = RayPrecomp::new(*r);
            let a = kd.closest(&rp, 0.0, f32::INFINITY);
            let b = brute.closest(&rp, 0.0, f32::INFINITY);
            if a.map(|h| h.prim) != b.map(|h| h.prim) {
                let dump = match &kd.accel {
                    turboray::accel::Accel::KdTree(t) => t.debug_dump(),
                    _ => String::new(),
                };
                panic!(
                    "n={n} {:?} kd={a:?} brute={b:?} stats={:?}\n{dump}\n{:?}",
                    r,
                    kd.kd_stats(),
                    brute.prims.tris
                );
            }
        }
    }
}

#[test]
#[ignore]
fn print_bunny_stats() {
    let mesh =
        turboray::kernel::load_mesh(std::path::Path::new("/work/shared/models/bunny.obj")).unwrap();
    let prims = PrimSet {
        tris: turboray::kernel::mesh_triangles(&mesh),
        spheres: vec![],
    };
    let t = std::time::Instant::now();
    let kd = StaticGeometry::new(prims, true);
    println!("{:?} {:?}", kd.kd_stats(), t.elapsed());
}
