//! The `--stats` JSON of a render (format of the engine issue).

use serde_json::json;
use turboray::render::{RenderOutput, RenderScene};

pub fn stats_json(scene: &RenderScene, out: &RenderOutput) -> serde_json::Value {
    let c = &out.counters;
    let accel = scene.world.surfaces.geom.stats();
    let (w, h) = (scene.camera.width as u64, scene.camera.height as u64);
    json!({
        "width": w,
        "height": h,
        "threads": out.threads,
        "seed": scene.settings.seed,
        "build_s": scene.build_s,
        "render_s": out.render_s,
        "rays": {
            "primary": c.primary,
            "shadow": c.shadow,
            "probe": c.probe,
            "reflected": c.reflected,
            "refracted": c.refracted,
            "mask": c.mask,
            "total": c.total(),
            "reached_geometry": c.reached_geometry(),
            "shadow_answered_by_lists": c.shadow_listed_clear,
            "light_samples_facing_away": c.shadow_facing_away,
            "light_samples_integrated": c.light_samples_integrated,
        },
        "mrays_per_s": c.reached_geometry() as f64 / out.render_s.max(1e-9) / 1e6,
        "shadow_prediction": {
            "probe_rays": c.probe,
            "saved_rays": c.saved,
            "lit": c.lit,
            "shadowed": c.shadowed,
            "penumbra": c.penumbra,
        },
        "motion_mask": {
            "dynamic_pixels": out.dynamic_pixels,
            "coverage": out.dynamic_pixels as f64 / (w * h) as f64,
        },
        "accel": {
            "kind": accel.kind.name(),
            "nodes": accel.nodes,
            "leaves": accel.leaves,
            "max_depth": accel.max_depth,
            "prims": accel.prims,
            "refs": accel.refs,
            "bytes": accel.bytes,
        },
        "invalid_samples": c.invalid,
        "dropped_triangles": scene.world.dropped_triangles,
    })
}
