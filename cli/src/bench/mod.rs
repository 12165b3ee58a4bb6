//! `turboray bench`: render times and ray counts of scenes, kd-tree build cost against
//! size, and kernel throughput. Speed is measured here, never in tests.

pub mod billiard;
pub mod error;

use crate::Failure;
use glam::Vec3;
use std::path::Path;
use std::time::Instant;
use turboray::geometry::TriVerts;
use turboray::render::phase::Phase;
use turboray::render::{RenderJob, RenderOptions, RenderOutput, RenderScene, Renderer};
use turboray::scene::Mesh;

/// The files of `dir` with extension `ext`, sorted.
fn files_with_ext(dir: &Path, ext: &str) -> Result<Vec<std::path::PathBuf>, Failure> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Failure::bad_input(format!("{}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    Ok(files)
}

/// Renders every `.ray` file of `dir` (sorted) and returns two markdown tables: times and
/// rays, and where the time goes (from a second render of the same image, timed by phase).
pub fn scenes(dir: &Path, threads: usize, only: Option<&str>) -> Result<String, Failure> {
    let renderer = Renderer::new(threads).map_err(Failure::failed)?;
    let files: Vec<_> = files_with_ext(dir, "ray")?
        .into_iter()
        .filter(|p| {
            only.is_none_or(|o| {
                p.file_stem()
                    .is_some_and(|s| s.to_string_lossy().contains(o))
            })
        })
        .collect();
    let mut out = String::from(
        "| scene | size | build s | render s | primary | shadow | by lists | probe | reflected | refracted | mask | total | reached geometry | Mrays/s |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let mut split = split_head();
    for f in files {
        let desc = turboray::format::load(&f)?;
        let scene = RenderScene::build(&desc, &RenderOptions::default());
        let job = RenderJob::default();
        let r = renderer
            .render_scene(&scene, &job)
            .map_err(Failure::failed)?;
        let c = r.counters;
        let row = format!(
            "| {} | {}×{} | {:.3} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.1} |\n",
            f.file_name().unwrap_or_default().to_string_lossy(),
            scene.camera.width,
            scene.camera.height,
            scene.build_s,
            r.render_s,
            c.primary,
            c.shadow,
            c.shadow_listed_clear,
            c.probe,
            c.reflected,
            c.refracted,
            c.mask,
            c.total(),
            c.reached_geometry(),
            c.reached_geometry() as f64 / r.render_s / 1e6
        );
        eprint!("{row}");
        out += &row;
        let timed = renderer
            .render_scene(
                &scene,
                &RenderJob {
                    time_phases: true,
                    ..RenderJob::default()
                },
            )
            .map_err(Failure::failed)?;
        split += &split_row(&f, &r, &timed);
    }
    Ok(format!("{out}\n{split}"))
}

/// A scene's row of the time split: each phase's share of the workers' time in the timed
/// render, that render's time against the untimed one's, and whether the images agree.
fn split_row(f: &Path, plain: &RenderOutput, timed: &RenderOutput) -> String {
    let shares = timed
        .phases
        .fractions()
        .map(|x| format!("{:.1}", x * 100.0));
    let same = plain.film == timed.film;
    let row = format!(
        "| {} | {:.3} | {:.3} ({:+.0} %) | {} | {} |\n",
        f.file_name().unwrap_or_default().to_string_lossy(),
        plain.render_s,
        timed.render_s,
        (timed.render_s / plain.render_s - 1.0) * 100.0,
        shares.join(" | "),
        if same { "yes" } else { "NO" }
    );
    eprint!("{row}");
    row
}

/// The head of the time-split table.
fn split_head() -> String {
    let names: Vec<&str> = Phase::ALL.iter().map(|p| p.name()).collect();
    format!(
        "| scene | render s | timed render s | {} % | same image |\n|---|---:|---:|{}---|\n",
        names.join(" % | "),
        "---:|".repeat(names.len())
    )
}

/// kd-tree and wide-BVH build time and memory per triangle, on icospheres of growing size and on
/// every `.obj` of `models` (if given).
pub fn build(models: Option<&Path>, threads: usize) -> Result<String, Failure> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::failed(e.to_string()))?;
    let mut out = String::from(
        "| mesh | triangles | structure | build s | µs / triangle | nodes | refs / triangle | bytes / triangle (all data traversal reads) |\n|---|---:|---|---:|---:|---:|---:|---:|\n",
    );
    let mut meshes: Vec<(String, Vec<TriVerts>)> = (5..=8)
        .map(|l| (format!("icosphere-{l}"), Mesh::icosphere(l).triangles()))
        .collect();
    if let Some(dir) = models {
        for f in files_with_ext(dir, "obj")? {
            let m = crate::trace::load_mesh(&f).map_err(Failure::bad_input)?;
            meshes.push((
                f.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                m.triangles(),
            ));
        }
    }
    for (name, tris) in meshes {
        let n = tris.len();
        let prims = turboray::accel::PrimSet {
            tris,
            spheres: Vec::new(),
        };
        let t = Instant::now();
        let tree = pool.install(|| turboray::accel::KdTree::build(&prims));
        let s = t.elapsed().as_secs_f64();
        let k = tree.stats();
        let mut row = format!(
            "| {name} | {n} | kd-tree | {s:.3} | {:.2} | {} | {:.2} | {:.1} |\n",
            s * 1e6 / n as f64,
            k.nodes,
            k.refs as f64 / n as f64,
            (k.bytes + n * std::mem::size_of::<TriVerts>()) as f64 / n as f64
        );
        drop(tree);
        let t = Instant::now();
        let bvh = pool.install(|| turboray::accel::bvh::Bvh8::build(&prims.tris, &[]));
        let s = t.elapsed().as_secs_f64();
        let b = bvh.stats();
        row += &format!(
            "| {name} | {n} | wide BVH | {s:.3} | {:.2} | {} | 1.00 | {:.1} |\n",
            s * 1e6 / n as f64,
            b.nodes,
            b.bytes as f64 / n as f64
        );
        eprint!("{row}");
        out += &row;
    }
    Ok(out)
}

/// Studio latency: for each scene, the time from a save to the first preview frame at
/// `width`×`height` (watcher notification + parse + build + first one-sample pass), and
/// the estimated error after each doubling of passes (refinement).
pub fn studio(dir: &Path, width: u32, height: u32, threads: usize) -> Result<String, Failure> {
    let renderer = Renderer::new(threads).map_err(Failure::failed)?;
    use crate::studio::toggles::Toggles;
    use crate::studio::worker::preview_desc;
    let files = files_with_ext(dir, "ray")?;
    // Watcher latency, measured on a scratch file in the same folder kind (a temp dir).
    let tmp = std::env::temp_dir().join(format!("turboray-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| Failure::failed(e.to_string()))?;
    let probe = tmp.join("probe.ray");
    std::fs::write(&probe, b"x").map_err(|e| Failure::failed(e.to_string()))?;
    let (tx, rx) = std::sync::mpsc::channel();
    let mut w = crate::studio::watch::SceneWatcher::new(move || {
        let _ = tx.send(());
    })
    .map_err(|e| Failure::failed(e.to_string()))?;
    w.set_files(std::slice::from_ref(&probe));
    std::thread::sleep(std::time::Duration::from_millis(200));
    while rx.try_recv().is_ok() {}
    let mut watch_ms = Vec::new();
    for k in 0..9 {
        let t = Instant::now();
        std::fs::write(&probe, format!("{k}")).map_err(|e| Failure::failed(e.to_string()))?;
        if rx.recv_timeout(std::time::Duration::from_secs(2)).is_ok() {
            watch_ms.push(t.elapsed().as_secs_f64() * 1e3);
        }
        std::thread::sleep(std::time::Duration::from_millis(60));
        while rx.try_recv().is_ok() {}
    }
    watch_ms.sort_by(|a, b| a.total_cmp(b));
    let watch_median = watch_ms
        .get(watch_ms.len() / 2)
        .copied()
        .unwrap_or(f64::NAN);
    let _ = std::fs::remove_dir_all(&tmp);
    let mut out = format!(
        "watcher: median {watch_median:.1} ms from write to notification ({} saves)\n\n| scene | parse+build ms | first pass ms | save → first frame ms (median of 5) | error after 1 / 4 / 16 / 64 passes (time s) |\n|---|---:|---:|---:|---|\n",
        watch_ms.len()
    );
    for f in files {
        let mut firsts = Vec::new();
        let (mut pb, mut fp) = (0.0, 0.0);
        for _ in 0..5 {
            let t = Instant::now();
            let desc = turboray::format::load(&f)?;
            let (d, o) = preview_desc(&desc, &Toggles::default(), width, height);
            let scene = RenderScene::build(&d, &o);
            pb = t.elapsed().as_secs_f64() * 1e3;
            let job = RenderJob::default();
            renderer
                .render_scene(&scene, &job)
                .map_err(Failure::failed)?;
            let total = t.elapsed().as_secs_f64() * 1e3;
            fp = total - pb;
            firsts.push(total + watch_median);
        }
        firsts.sort_by(|a, b| a.total_cmp(b));
        let desc = turboray::format::load(&f)?;
        let (d, o) = preview_desc(&desc, &Toggles::default(), width, height);
        let scene = RenderScene::build(&d, &o);
        let mut film: Option<turboray::film::Film> = None;
        let t = Instant::now();
        let mut curve = Vec::new();
        for pass in 0..64u32 {
            let job = RenderJob {
                pass,
                ..RenderJob::default()
            };
            let r = renderer
                .render_scene(&scene, &job)
                .map_err(Failure::failed)?;
            match &mut film {
                Some(fm) => fm.merge(&r.film),
                None => film = Some(r.film),
            }
            if [1, 4, 16, 64].contains(&(pass + 1)) {
                let e = film.as_ref().map_or(0.0, |f| f.estimated_error());
                curve.push(format!("{e:.4} ({:.2})", t.elapsed().as_secs_f64()));
            }
        }
        let row = format!(
            "| {} | {pb:.1} | {fp:.1} | {:.1} | {} |\n",
            f.file_name().unwrap_or_default().to_string_lossy(),
            firsts[2],
            curve.join(" / ")
        );
        eprint!("{row}");
        out += &row;
    }
    Ok(out)
}

/// Noise of one render configuration, measured on an even subset of pixels.
#[derive(Clone, Debug)]
pub struct NoiseMeasure {
    /// Means of the measured pixels (x, y multiples of the stride) for two seeds.
    pub a: Vec<Vec3>,
    pub b: Vec<Vec3>,
    /// RMS over those pixels and channels of the standard deviation of a pixel's value:
    /// for two independent unbiased renders E[(a − b)²] = 2σ², so σ² = mean((a − b)²) / 2.
    pub noise: f64,
    /// Rays cast per measured pixel (both seeds averaged).
    pub rays_per_pixel: f64,
    /// Wall time of one subset render, and the subset's share of the frame's pixels.
    pub subset_s: f64,
    pub subset_fraction: f64,
}

/// Renders `desc` twice (seeds `seed + first_seed` and the next) on the pixels whose x and
/// y are multiples of `stride`, and measures its noise.
pub fn measure_noise(
    desc: &turboray::scene::SceneDesc,
    first_seed: u64,
    stride: u32,
    threads: usize,
) -> Result<NoiseMeasure, Failure> {
    let renderer = Renderer::new(threads).map_err(Failure::failed)?;
    let stride = stride.max(1);
    let mut runs = Vec::new();
    for k in 0..2u64 {
        let mut d = desc.clone();
        d.render.seed = desc.render.seed.wrapping_add(first_seed + k);
        let scene = RenderScene::build(&d, &RenderOptions::default());
        let job = RenderJob {
            pixel_stride: stride,
            ..RenderJob::default()
        };
        let r = renderer
            .render_scene(&scene, &job)
            .map_err(Failure::failed)?;
        let (w, h) = (r.film.width, r.film.height);
        let px: Vec<Vec3> = (0..h)
            .step_by(stride as usize)
            .flat_map(|y| (0..w).step_by(stride as usize).map(move |x| (x, y)))
            .map(|(x, y)| r.film.get(x, y))
            .collect();
        runs.push((px, r.counters.total(), r.render_s, (w * h) as f64));
    }
    let (b, rays_b, s_b, _) = runs.pop().expect("two runs");
    let (a, rays_a, s_a, frame) = runs.pop().expect("two runs");
    let n = a.len().max(1) as f64;
    let sq: f64 = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (*p - *q).as_dvec3().length_squared())
        .sum();
    Ok(NoiseMeasure {
        noise: (sq / (2.0 * 3.0 * n)).sqrt(),
        rays_per_pixel: (rays_a + rays_b) as f64 / (2.0 * n),
        subset_s: 0.5 * (s_a + s_b),
        subset_fraction: n / frame,
        a,
        b,
    })
}

/// Noise against time: every candidate beside the reference configuration of the same
/// scene. Noise is measured on every `stride`-th pixel in x and y; each candidate is also
/// rendered whole once to time it. The check column compares the mean squared difference
/// between the two configurations' images with what their noise alone predicts: near 1
/// when both converge to the same image, far above 1 when one is biased.
pub fn noise(
    reference: &Path,
    candidates: &[std::path::PathBuf],
    stride: u32,
    threads: usize,
) -> Result<String, Failure> {
    let renderer = Renderer::new(threads).map_err(Failure::failed)?;
    let load = |p: &Path| turboray::format::load(p).map_err(Failure::from);
    let rdesc = load(reference)?;
    let r = measure_noise(&rdesc, 0, stride, threads)?;
    let mut out = format!(
        "Noise = RMS per-pixel standard deviation (linear RGB) over every {stride}th pixel in x and y, from two seeds.\n\n\
         | configuration | rays/pixel | noise | noise / reference | frame time s | check |\n|---|---:|---:|---:|---:|---:|\n"
    );
    let name = |p: &Path| {
        p.file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned()
    };
    let row = format!(
        "| {} (reference) | {:.0} | {:.5} | 1 | {:.1} (est.) | — |\n",
        name(reference),
        r.rays_per_pixel,
        r.noise,
        r.subset_s / r.subset_fraction
    );
    eprint!("{row}");
    out += &row;
    for c in candidates {
        let desc = load(c)?;
        // Other seeds than the reference's, so no sample stream is shared between them.
        let m = measure_noise(&desc, 2, stride, threads)?;
        if m.a.len() != r.a.len() {
            return Err(Failure::bad_input(format!(
                "{}: image size differs from the reference's",
                c.display()
            )));
        }
        let scene = RenderScene::build(&desc, &RenderOptions::default());
        let full = renderer
            .render_scene(&scene, &RenderJob::default())
            .map_err(Failure::failed)?;
        let mut diff = 0.0;
        let mut predicted = 0.0;
        for i in 0..m.a.len() {
            let mc = (m.a[i] + m.b[i]).as_dvec3() * 0.5;
            let mr = (r.a[i] + r.b[i]).as_dvec3() * 0.5;
            diff += (mc - mr).length_squared();
            predicted += 0.25 * (m.a[i] - m.b[i]).as_dvec3().length_squared()
                + 0.25 * (r.a[i] - r.b[i]).as_dvec3().length_squared();
        }
        let row = format!(
            "| {} | {:.0} | {:.5} | {:.3} | {:.1} | {:.2} |\n",
            name(c),
            m.rays_per_pixel,
            m.noise,
            m.noise / r.noise,
            full.render_s + scene.build_s,
            diff / predicted.max(f64::MIN_POSITIVE)
        );
        eprint!("{row}");
        out += &row;
    }
    Ok(out)
}
