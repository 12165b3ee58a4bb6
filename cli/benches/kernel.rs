//! `cargo bench --bench kernel`: the bare kernel (`turboray trace`) on the bundled bunny,
//! with both structures, on three ray batches made the way the Embree side-by-side's
//! make_rays.py makes them (a pinhole camera framing the mesh; random surface points in
//! random directions; surface points to a rectangle light above). Prints Mrays/s per
//! batch, structure and thread count: one warm-up pass, then the median of five. The
//! figures against Embree itself come from `benches/side_by_side_rounds.sh`.

#[path = "../../tests/common/mod.rs"]
mod common;

use common::Rng;
use glam::Vec3;
use turboray::accel::AccelKind;
use turboray::geometry::{Ray, TriVerts};
use turboray_cli::trace::{self as kernel, BatchRay};

/// A point uniformly distributed on the surface, with its triangle's unit normal.
fn surface_point(tris: &[TriVerts], cdf: &[f32], rng: &mut Rng) -> (Vec3, Vec3) {
    let u = rng.f() * cdf[cdf.len() - 1];
    let i = cdf.partition_point(|&c| c <= u).min(tris.len() - 1);
    let [a, b, c] = tris[i].0;
    let (r1, r2) = (rng.f().sqrt(), rng.f());
    let p = a + (b - a) * (r1 * (1.0 - r2)) + (c - a) * (r1 * r2);
    (p, (b - a).cross(c - a).normalize_or_zero())
}

fn batches(tris: &[TriVerts], n: usize) -> Vec<(&'static str, bool, Vec<BatchRay>)> {
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for t in tris {
        for v in t.0 {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let (centre, diag) = ((lo + hi) * 0.5, (hi - lo).length());
    let eps = 1e-4 * diag;
    let mut acc = 0.0;
    let cdf: Vec<f32> = tris
        .iter()
        .map(|t| {
            acc += t.cross().length();
            acc
        })
        .collect();
    let mut rng = Rng(0x2545f4914f6cdd1d);
    let ray = |o: Vec3, d: Vec3, tmax: f32| BatchRay {
        ray: Ray::new(o, d, 0.0),
        tmin: 0.0,
        tmax,
    };
    // Primary: a square image, 40° field of view, looking at the centre from +x+y+z.
    let w = (n as f64).sqrt() as usize;
    let back = Vec3::ONE.normalize();
    let eye = centre + back * (diag * 0.5 / 20f32.to_radians().sin());
    let right = (-back).cross(Vec3::Y).normalize();
    let up = right.cross(-back);
    let th = 20f32.to_radians().tan();
    let mut primary = Vec::with_capacity(w * w);
    for row in 0..w {
        for col in 0..w {
            let sx = ((col as f32 + 0.5) / w as f32 * 2.0 - 1.0) * th;
            let sy = (1.0 - (row as f32 + 0.5) / w as f32 * 2.0) * th;
            primary.push(ray(eye, -back + right * sx + up * sy, f32::INFINITY));
        }
    }
    let mut incoherent = Vec::with_capacity(n);
    for _ in 0..n {
        let (p, nrm) = surface_point(tris, &cdf, &mut rng);
        let z = 1.0 - 2.0 * rng.f();
        let phi = std::f32::consts::TAU * rng.f();
        let s = (1.0 - z * z).max(0.0).sqrt();
        let d = Vec3::new(s * phi.cos(), s * phi.sin(), z);
        let side = if d.dot(nrm) >= 0.0 { 1.0 } else { -1.0 };
        incoherent.push(ray(p + nrm * (side * eps), d, f32::INFINITY));
    }
    let mut shadow = Vec::with_capacity(n);
    let ext = hi - lo;
    for _ in 0..n {
        let (p, nrm) = surface_point(tris, &cdf, &mut rng);
        let l = Vec3::new(
            centre.x + (2.0 * rng.f() - 1.0) * 0.25 * ext.x,
            hi.y + 0.25 * diag,
            centre.z + (2.0 * rng.f() - 1.0) * 0.25 * ext.z,
        );
        let side = if (l - p).dot(nrm) >= 0.0 { 1.0 } else { -1.0 };
        let o = p + nrm * (side * eps);
        shadow.push(ray(o, l - o, 0.999));
    }
    vec![
        ("primary", false, primary),
        ("incoherent", false, incoherent),
        ("shadow (any hit)", true, shadow),
    ]
}

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/bunny.obj");
    let mesh = kernel::load_mesh(std::path::Path::new(path)).expect("bundled bunny");
    let tris = mesh.triangles();
    let n = 1_000_000;
    println!(
        "bunny, {} triangles, {n} rays per batch, warm-up pass then median of 5 (Mrays/s)",
        tris.len()
    );
    println!("| rays | threads | wide BVH | kd-tree | ratio |");
    println!("|---|---:|---:|---:|---:|");
    for (name, occlusion, rays) in batches(&tris, n) {
        for threads in [1, 2] {
            let mut mrays = [0.0f64; 2];
            for (k, accel) in [AccelKind::Bvh, AccelKind::KdTree].into_iter().enumerate() {
                let r = kernel::run(
                    tris.clone(),
                    &rays,
                    occlusion,
                    threads,
                    accel,
                    kernel::Timing {
                        repeat: 5,
                        ..Default::default()
                    },
                )
                .expect("kernel run");
                mrays[k] = r.mrays_per_s();
            }
            println!(
                "| {name} | {threads} | {:.2} | {:.2} | {:.2} |",
                mrays[0],
                mrays[1],
                mrays[0] / mrays[1]
            );
        }
    }
}
