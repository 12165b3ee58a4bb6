//! The split of a render's time into phases (`RenderJob::time_phases`, `bench scenes`):
//! each kind of work lands in its own phase. (That a timed render makes the same image
//! as an untimed one is checked on every bundled scene in `hard_cases.rs`.)

use std::path::Path;
use turboray::accel::AccelKind;
use turboray::render::phase::{Phase, PhaseTimes};
use turboray::render::{RenderJob, RenderOptions, Renderer};

/// One timed render at a time: renders in parallel would share the two cores unevenly.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Phases of a bundled scene at 160×120, rendered timed on two threads.
///
/// A render this small takes a few milliseconds, of the order of the scheduler's time
/// slice: a worker preempted inside one phase adds a slice to it (seen: shares of 0.36–0.70
/// for a phase of 0.02–0.08, in one render of six under load). Preemption only ever adds
/// ticks, so each phase keeps its least ticks over five renders.
fn split(name: &str, accel: AccelKind) -> PhaseTimes {
    let mut least = PhaseTimes {
        ticks: [u64::MAX; 5],
    };
    for _ in 0..5 {
        let t = split_once(name, accel);
        for (l, t) in least.ticks.iter_mut().zip(t.ticks) {
            *l = (*l).min(t);
        }
    }
    least
}

fn split_once(name: &str, accel: AccelKind) -> PhaseTimes {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let mut desc = turboray::format::load(&path).unwrap();
    desc.render.width = 160;
    desc.render.height = 120;
    desc.render.accel = accel;
    // Every light sample drawn, as the thesis draws them: the phases of that work.
    desc.render.exact_unblocked = false;
    let mut r = Renderer::new(2).unwrap();
    r.set_scene(&desc, &RenderOptions::default());
    let job = RenderJob {
        time_phases: true,
        ..RenderJob::default()
    };
    r.render(&job).unwrap().phases
}

fn share(t: &PhaseTimes, p: Phase) -> f64 {
    t.fractions()[p as usize]
}

#[test]
fn the_shares_add_up_and_every_kind_of_work_is_seen() {
    let t = split("soft-shadows.ray", AccelKind::Bvh);
    let sum: f64 = t.fractions().iter().sum();
    assert!((sum - 1.0).abs() < 1e-9, "{sum}");
    for p in Phase::ALL {
        assert!(t.of(p) > 0, "{}: no time in {t:?}", p.name());
    }
    // An untimed render reports nothing.
    let mut desc = turboray::format::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sharp-shadows.ray"),
    )
    .unwrap();
    desc.render.width = 32;
    desc.render.height = 24;
    let mut r = Renderer::new(1).unwrap();
    r.set_scene(&desc, &RenderOptions::default());
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    assert_eq!(
        r.render(&RenderJob::default()).unwrap().phases,
        PhaseTimes::default()
    );
}

/// 48 samples on each of two sphere lights against one ray to each of two point lights,
/// on the same spheres and camera: light sampling takes most of the soft scene's time and
/// little of the sharp one's (measured at 160×120: 63–75 % against 5–6 %). Shares of the
/// whole, not ratios to camera sampling: a phase as short as a camera sample is of the
/// order of the clock's own cost taken off it, so its ticks are not a stable divisor.
#[test]
fn area_light_samples_are_surface_sampling() {
    let soft = share(
        &split("soft-shadows.ray", AccelKind::Bvh),
        Phase::SurfaceSampling,
    );
    let sharp = share(
        &split("sharp-shadows.ray", AccelKind::Bvh),
        Phase::SurfaceSampling,
    );
    assert!(
        soft > 0.3 && soft > 4.0 * sharp,
        "soft {soft:.3}, sharp {sharp:.3}"
    );
}

/// Without a structure every query is primitive tests; with the BVH part of it is the walk.
#[test]
fn primitive_tests_are_intersection_and_the_walk_is_traversal() {
    let none = split("billiard-room.ray", AccelKind::None);
    let (trav, int) = (
        share(&none, Phase::Traversal),
        share(&none, Phase::Intersection),
    );
    assert!(
        int > 0.5 && int > 4.0 * trav,
        "none: traversal {trav:.3}, intersection {int:.3}"
    );
    let bvh = split("billiard-room.ray", AccelKind::Bvh);
    let (trav, int) = (
        share(&bvh, Phase::Traversal),
        share(&bvh, Phase::Intersection),
    );
    assert!(
        trav > 0.05 && int > 0.02,
        "bvh: traversal {trav:.3}, intersection {int:.3}"
    );
}
