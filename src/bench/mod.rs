//! `turboray bench`: render times and ray counts of scenes, kd-tree build cost against
//! size, and kernel throughput. Speed is measured here, never in tests.

use crate::geometry::TriVerts;
use crate::render::{self, RenderJob, RenderOverrides, RenderScene};
use glam::Vec3;
use std::path::Path;
use std::time::Instant;

/// The files of `dir` with extension `ext`, sorted.
fn files_with_ext(dir: &Path, ext: &str) -> Result<Vec<std::path::PathBuf>, String> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    files.sort();
    Ok(files)
}

/// Renders every `.ray` file of `dir` (sorted) and returns a markdown table.
pub fn scenes(dir: &Path, threads: usize, only: Option<&str>) -> Result<String, String> {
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
        "| scene | size | build s | render s | primary | shadow | probe | reflected | refracted | mask | total | Mrays/s |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for f in files {
        let desc = crate::format::load(&f).map_err(|e| e.to_string())?;
        let scene = RenderScene::build(&desc, &RenderOverrides::default());
        let job = RenderJob {
            threads,
            ..RenderJob::default()
        };
        let r = render::render(&scene, &job)?;
        let c = r.counters;
        let row = format!(
            "| {} | {}×{} | {:.3} | {:.2} | {} | {} | {} | {} | {} | {} | {} | {:.1} |\n",
            f.file_name().unwrap_or_default().to_string_lossy(),
            scene.camera.width,
            scene.camera.height,
            scene.build_s,
            r.render_s,
            c.primary,
            c.shadow,
            c.probe,
            c.reflected,
            c.refracted,
            c.mask,
            c.total(),
            c.total() as f64 / r.render_s / 1e6
        );
        eprint!("{row}");
        out += &row;
    }
    Ok(out)
}

/// A unit icosphere subdivided `level` times (20·4^level triangles).
pub fn icosphere(level: u32) -> Vec<TriVerts> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .map(|(x, y, z)| Vec3::new(x, y, z).normalize());
    let f = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = f.iter().map(|k| k.map(|i| v[i])).collect();
    for _ in 0..level {
        let mut next = Vec::with_capacity(tris.len() * 4);
        for [a, b, c] in tris {
            let (ab, bc, ca) = (
                (a + b).normalize(),
                (b + c).normalize(),
                (c + a).normalize(),
            );
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tris = next;
    }
    tris.into_iter().map(TriVerts).collect()
}

/// kd-tree build time and memory per triangle, on icospheres of growing size and on
/// every `.obj` of `models` (if given).
pub fn build(models: Option<&Path>) -> Result<String, String> {
    let mut out = String::from(
        "| mesh | triangles | build s | µs / triangle | nodes | refs / triangle | bytes / triangle (tree + vertices) |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    let mut meshes: Vec<(String, Vec<TriVerts>)> = (5..=8)
        .map(|l| (format!("icosphere-{l}"), icosphere(l)))
        .collect();
    if let Some(dir) = models {
        for f in files_with_ext(dir, "obj")? {
            let m = crate::kernel::load_mesh(&f)?;
            meshes.push((
                f.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                crate::kernel::mesh_triangles(&m),
            ));
        }
    }
    for (name, tris) in meshes {
        let n = tris.len();
        let prims = crate::accel::PrimSet {
            tris,
            spheres: Vec::new(),
        };
        let t = Instant::now();
        let tree = crate::accel::KdTree::build(&prims);
        let s = t.elapsed().as_secs_f64();
        let k = tree.stats();
        let row = format!(
            "| {name} | {n} | {s:.3} | {:.2} | {} | {:.2} | {:.1} |\n",
            s * 1e6 / n as f64,
            k.nodes,
            k.refs as f64 / n as f64,
            (k.bytes + n * std::mem::size_of::<TriVerts>()) as f64 / n as f64
        );
        eprint!("{row}");
        out += &row;
    }
    Ok(out)
}

/// Studio latency: for each scene, the time from a save to the first preview frame at
/// `width`×`height` (watcher notification + parse + build + first one-sample pass), and
/// the estimated error after each doubling of passes (refinement).
pub fn studio(dir: &Path, width: u32, height: u32, threads: usize) -> Result<String, String> {
    use crate::studio::toggles::Toggles;
    use crate::studio::worker::preview_desc;
    let files = files_with_ext(dir, "ray")?;
    // Watcher latency, measured on a scratch file in the same folder kind (a temp dir).
    let tmp = std::env::temp_dir().join(format!("turboray-bench-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).map_err(|e| e.to_string())?;
    let probe = tmp.join("probe.ray");
    std::fs::write(&probe, b"x").map_err(|e| e.to_string())?;
    let (tx, rx) = std::sync::mpsc::channel();
    let mut w = crate::studio::watch::SceneWatcher::new(tx).map_err(|e| e.to_string())?;
    w.set_files(std::slice::from_ref(&probe));
    std::thread::sleep(std::time::Duration::from_millis(200));
    while rx.try_recv().is_ok() {}
    let mut watch_ms = Vec::new();
    for k in 0..9 {
        let t = Instant::now();
        std::fs::write(&probe, format!("{k}")).map_err(|e| e.to_string())?;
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
            let desc = crate::format::load(&f).map_err(|e| e.to_string())?;
            let (d, o) = preview_desc(&desc, &Toggles::default(), width, height);
            let scene = RenderScene::build(&d, &o);
            pb = t.elapsed().as_secs_f64() * 1e3;
            let job = RenderJob {
                threads,
                ..RenderJob::default()
            };
            render::render(&scene, &job)?;
            let total = t.elapsed().as_secs_f64() * 1e3;
            fp = total - pb;
            firsts.push(total + watch_median);
        }
        firsts.sort_by(|a, b| a.total_cmp(b));
        let desc = crate::format::load(&f).map_err(|e| e.to_string())?;
        let (d, o) = preview_desc(&desc, &Toggles::default(), width, height);
        let scene = RenderScene::build(&d, &o);
        let mut film: Option<crate::film::Film> = None;
        let t = Instant::now();
        let mut curve = Vec::new();
        for pass in 0..64u32 {
            let job = RenderJob {
                threads,
                pass,
                ..RenderJob::default()
            };
            let r = render::render(&scene, &job)?;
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
