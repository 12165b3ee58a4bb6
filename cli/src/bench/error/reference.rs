//! The reference a scene's errors are measured against: the scene without heuristics (no
//! shadow prediction, no motion mask), by 5D Sobol samples, many passes with fresh samples. It is
//! cached on disk as two partial films (its even and its odd passes, so its own noise is
//! known), keyed by the content of the scene and the files it reads, the settings that
//! decide its pixels, and the library's source hash; a later run with a larger budget adds
//! passes to it.

use super::variants::{self, SceneTraits, Variant};
use crate::commands::shard;
use crate::Failure;
use std::path::{Path, PathBuf};
use turboray::film::partial::{self, PartialInfo};
use turboray::film::{Film, Share};
use turboray::render::progressive;
use turboray::render::{RenderJob, RenderOptions, Renderer};
use turboray::sampling::SamplerKind;
use turboray::scene::SceneDesc;

/// Passes at most, whatever the budget.
const MAX_PASSES: u32 = 4096;

pub struct Reference {
    pub total: Film,
    pub passes: u32,
    /// Render time of all its passes, over every run that added to it.
    pub seconds: f64,
    /// Variance of its pixel means, averaged over pixels and channels.
    pub variance: f64,
    /// Its own estimated relative RMSE.
    pub relative_error: f64,
    /// Where it came from: "computed", "reused" or "refined".
    pub origin: &'static str,
    pub key: String,
}

/// Camera samples per pixel of one reference pass.
const PASS_SAMPLES: std::ops::RangeInclusive<u32> = 16..=256;

/// The scene as the reference renders it: the most efficient unbiased configuration the
/// sweep has (5D Sobol, one shadow ray a light, no heuristics), which integrates the same
/// image as every unbiased variant; the file's count of camera samples a pass, within
/// 16..=256.
pub fn reference_desc(desc: &SceneDesc) -> SceneDesc {
    let v = Variant {
        name: "reference".into(),
        five_d: true,
        sampler: SamplerKind::Sobol,
        prediction: None,
        mask: false,
        one_light_ray: true,
        exact_unblocked: true,
        to_target: None,
    };
    let n = SceneTraits::of(desc)
        .file_samples
        .clamp(*PASS_SAMPLES.start(), *PASS_SAMPLES.end());
    variants::configure(desc, &v, n).0
}

/// The cache key of the reference of `desc` (read from `scene`).
pub fn key(scene: &Path, desc: &SceneDesc) -> Result<String, Failure> {
    let r = reference_desc(desc);
    let mut h = shard::fnv1a(
        0xcbf2_9ce4_8422_2325,
        shard::scene_identity(scene, &r)?.as_bytes(),
    );
    h = shard::fnv1a(h, shard::settings_identity(&r).as_bytes());
    h = shard::fnv1a(h, &r.render.seed.to_le_bytes());
    h = shard::fnv1a(h, turboray::SOURCE_HASH.as_bytes());
    Ok(format!("{h:016x}"))
}

struct Files {
    even: PathBuf,
    odd: PathBuf,
    meta: PathBuf,
}

fn files(cache: &Path, key: &str) -> Files {
    Files {
        even: cache.join(format!("{key}-even.exr")),
        odd: cache.join(format!("{key}-odd.exr")),
        meta: cache.join(format!("{key}.json")),
    }
}

#[derive(serde::Serialize, serde::Deserialize)]
struct Meta {
    passes: u32,
    seconds: f64,
}

fn load(f: &Files) -> Option<(Film, Film, Meta)> {
    let meta: Meta = serde_json::from_slice(&std::fs::read(&f.meta).ok()?).ok()?;
    let (_, even) = partial::read(&f.even).ok()?;
    let (_, odd) = partial::read(&f.odd).ok()?;
    Some((even, odd, meta))
}

fn store(
    f: &Files,
    key: &str,
    desc: &SceneDesc,
    even: &Film,
    odd: &Film,
    meta: &Meta,
) -> Result<(), Failure> {
    let info = PartialInfo {
        scene: key.to_string(),
        settings: shard::settings_identity(desc),
        seed: desc.render.seed,
        share: Share::ALL,
        version: turboray::SOURCE_HASH.to_string(),
    };
    partial::save(&f.even, even, &info).map_err(Failure::failed)?;
    partial::save(&f.odd, odd, &info).map_err(Failure::failed)?;
    let text = serde_json::to_vec(meta).map_err(|e| Failure::failed(e.to_string()))?;
    turboray::film::output::write_atomic(&f.meta, &text)
        .map_err(|e| Failure::failed(format!("{}: {e}", f.meta.display())))
}

/// The reference of `desc`, from the cache when it holds one of at least `budget_s`
/// seconds, else rendered (or refined) until `budget_s` seconds of rendering in all.
pub fn obtain(
    renderer: &mut Renderer,
    scene: &Path,
    desc: &SceneDesc,
    cache: &Path,
    budget_s: f64,
    on_pass: &dyn Fn(u32, f64),
) -> Result<Reference, Failure> {
    let key = key(scene, desc)?;
    let f = files(cache, &key);
    let d = reference_desc(desc);
    let (mut even, mut odd, mut meta, mut origin) = match load(&f) {
        Some((e, o, m)) => (Some(e), Some(o), m, "reused"),
        None => (
            None,
            None,
            Meta {
                passes: 0,
                seconds: 0.0,
            },
            "computed",
        ),
    };
    if meta.seconds < budget_s && meta.passes < MAX_PASSES {
        renderer.set_scene(&d, &RenderOptions::default());
        if origin == "reused" {
            origin = "refined";
        }
        while (meta.seconds < budget_s || meta.passes < 4) && meta.passes < MAX_PASSES {
            let out = renderer
                .render(&RenderJob {
                    pass: meta.passes,
                    ..RenderJob::default()
                })
                .map_err(Failure::failed)?;
            let half = if meta.passes % 2 == 0 {
                &mut even
            } else {
                &mut odd
            };
            match half {
                Some(h) => h.merge(&out.film),
                None => *half = Some(out.film),
            }
            meta.passes += 1;
            meta.seconds += out.render_s;
            on_pass(meta.passes, meta.seconds);
            // Two equal passes: nothing in the scene draws a random number.
            if meta.passes == 2 && even.as_ref().map(|f| &f.sums) == odd.as_ref().map(|f| &f.sums) {
                break;
            }
        }
        std::fs::create_dir_all(cache)
            .map_err(|e| Failure::failed(format!("{}: {e}", cache.display())))?;
        let (e, o) = (even.as_ref(), odd.as_ref());
        if let (Some(e), Some(o)) = (e, o) {
            store(&f, &key, &d, e, o, &meta)?;
        }
    }
    let (Some(even), Some(odd)) = (even, odd) else {
        return Err(Failure::failed("the reference has fewer than two passes"));
    };
    let mut total = even.clone();
    total.merge(&odd);
    Ok(Reference {
        variance: progressive::mean_variance(&total, &even),
        relative_error: progressive::relative_error(&total, &even),
        total,
        passes: meta.passes,
        seconds: meta.seconds,
        origin,
        key,
    })
}
