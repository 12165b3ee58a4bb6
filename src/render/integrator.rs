//! The thesis's shading (format page "Shading"): ambient, Phong diffuse and specular from
//! every light sample, reflection and refraction rays to `depth`, glossy reflection and
//! translucency by perturbing the ideal direction, area lights seen with `highlight`.

use super::counters::Counters;
use super::light_samples::{sample_at, sample_one, SampleBatch, SampleView, BATCH};
use super::lights::{Light, LightShape};
use super::phase::{Phase, PhaseClock};
use super::prediction::SampleCache;
use super::surface::{perturb, reflect, refract, texture_at};
use super::unblocked::{
    lobe_vanishes, rect_in_front, rect_mean_cosine_in_front, sphere_mean_cosine,
};
use super::world::{HitKind, Interaction, RenderScene, SceneHit};
use crate::accel::light_buffer::BufferAnswer;
use crate::accel::QueryScratch;
use crate::geometry::robust::offset_ray_origin;
use crate::geometry::{Ray, RayPrecomp};
use crate::sampling::SamplerKind;
use crate::sampling::{hash2, permute, unit, Pattern};
use crate::scene::{Color, Lobe, MaterialDesc};
use glam::{Vec3, Vec3A};

const TAG_LIGHT: u64 = 0x4c49_4748;
/// Keys the permutation of a pixel's stratified shadow-sample blocks.
const TAG_BLOCKS: u64 = 0x424c_4b53;
const TAG_REFLECT: u64 = 0x5245_464c;
const TAG_REFRACT: u64 = 0x5245_4652;
/// Redraws of a perturbed direction that left on the wrong side, before the ideal is used.
const MAX_REDRAWS: u32 = 8;

/// One worker's integrator: the scene, the sampler and its counters.
pub struct Tracer<'a> {
    pub scene: &'a RenderScene,
    pub sampler: SamplerKind,
    /// Fraction of each area light's samples cast as probes, when prediction is on.
    pub prediction: Option<f32>,
    pub counters: Counters,
    /// The camera sample being traced: (pixel key, index of the sample in its pixel, the
    /// pixel's number of camera samples). With the Sobol and stratified samplers, the
    /// shadow samples of the camera ray's hit are taken from one pattern per pixel and
    /// light, at this sample's block of indices (padding, Kollig & Keller 2002; stratified
    /// blocks permuted against the sample index, so that they do not follow the pixel's
    /// own strata), so a pixel's shadow samples are stratified over the light across all
    /// its camera samples rather than within each hit alone.
    pub camera_sample: Option<(u64, u32, u32)>,
    samples: SampleCache,
    /// Scratch list of the primitives that can block one light from one shading point.
    occluders: Vec<u32>,
    /// What the acceleration structure's queries reuse.
    scratch: QueryScratch,
    /// Per light, the primitive that blocked this worker's last shadow ray to it that went
    /// through the structure (u32::MAX: that ray was not blocked). Neighbouring points
    /// are usually shadowed by the same shape, so it is tested first (Haines and
    /// Greenberg's shadow cache); a ray it blocks is blocked whatever else the structure
    /// holds, so answers do not change.
    shadow_cache: Vec<u32>,
    /// Where the time goes, when the render is timed by phase.
    pub clock: PhaseClock,
}

impl<'a> Tracer<'a> {
    pub fn new(scene: &'a RenderScene) -> Self {
        Tracer {
            scene,
            sampler: scene.settings.sampler,
            prediction: scene.settings.soft_shadows.as_ref().map(|s| s.prediction),
            counters: Counters::default(),
            camera_sample: None,
            samples: SampleCache::default(),
            occluders: Vec::new(),
            scratch: QueryScratch::default(),
            shadow_cache: vec![u32::MAX; scene.lights.len()],
            clock: PhaseClock::new(false),
        }
    }

    /// Times this tracer's work by phase (see [`super::phase`]).
    pub fn time_phases(&mut self) {
        self.clock = PhaseClock::new(true);
        self.scratch.set_time_leaves(true);
    }

    /// Colour seen along `ray` (already counted by the caller). `highlight` scales light
    /// sources seen directly (1 for camera rays); `key` identifies the path for sampling.
    pub fn trace(&mut self, ray: &Ray, depth: u32, highlight: f32, key: u64) -> Color {
        self.clock.enter(Phase::Traversal);
        let hit = self.scene.intersect(ray, true, &mut self.scratch);
        self.trace_from(ray, hit, depth, highlight, key)
    }

    /// Camera rays, up to eight, of one pixel or of neighbours: `rays[i]` is camera sample
    /// `samples[i]` = (pixel key, index, the pixel's count), counted, searched together and
    /// then each shaded as [`Tracer::trace`] does, in order; `add` takes each colour with
    /// its ray's position in the batch.
    pub fn trace_camera_rays(
        &mut self,
        rays: &[Ray],
        samples: &[(u64, u32, u32)],
        mut add: impl FnMut(&mut Self, usize, Color),
    ) {
        self.clock.enter(Phase::Traversal);
        // One ray (a batch's last) has nothing to share.
        if let ([ray], [sample]) = (rays, samples) {
            let hit = self.scene.intersect(ray, true, &mut self.scratch);
            let c = self.shade_camera_ray(ray, hit, *sample);
            return add(self, 0, c);
        }
        let mut hits = [None; 8];
        let n = rays.len().min(hits.len());
        self.scene
            .intersect_rays(&rays[..n], true, &mut self.scratch, &mut hits[..n]);
        for i in 0..n {
            let c = self.shade_camera_ray(&rays[i], hits[i], samples[i]);
            add(self, i, c);
        }
    }

    /// Camera sample `index` of `count` of a pixel (`pixel` its key), counted and shaded
    /// from its hit.
    #[inline(always)]
    fn shade_camera_ray(
        &mut self,
        ray: &Ray,
        hit: Option<SceneHit>,
        (pixel, index, count): (u64, u32, u32),
    ) -> Color {
        self.counters.primary += 1;
        self.camera_sample = Some((pixel, index, count));
        let c = self.trace_from(ray, hit, 0, 1.0, hash2(pixel, index as u64));
        self.camera_sample = None;
        c
    }

    /// [`Tracer::trace`] from the ray's hit.
    #[inline(always)]
    fn trace_from(
        &mut self,
        ray: &Ray,
        hit: Option<SceneHit>,
        depth: u32,
        highlight: f32,
        key: u64,
    ) -> Color {
        let scene = self.scene;
        self.clock.enter(Phase::Shading);
        let Some(hit) = hit else {
            return scene.settings.background;
        };
        if let HitKind::Light(i) = hit.kind {
            return scene.lights[i as usize].color * highlight;
        }
        let it = scene.interaction(&hit, ray);
        self.shade(ray, &it, depth, key)
    }

    fn shade(&mut self, ray: &Ray, it: &Interaction, depth: u32, key: u64) -> Color {
        let scene = self.scene;
        let m: &MaterialDesc = &scene.materials[it.material as usize];
        let d = ray.d.normalize();
        // Both normals turned to face the incoming ray (two-sided shading).
        let front = d.dot(it.ng) < 0.0;
        let (ng, ns) = if front {
            (it.ng, it.ns)
        } else {
            (-it.ng, -it.ns)
        };
        let tex = match m.texture {
            None => Color::ONE,
            Some(_) => texture_at(&m.texture, it.uv()),
        };
        let mut c = m.ambient * tex;
        if m.diffuse != Vec3::ZERO || m.specular != Vec3::ZERO {
            let want_specular = m.specular != Vec3::ZERO;
            let (diffuse, specular) = self.direct(
                it,
                ng,
                ns,
                -d,
                m.exponent,
                want_specular,
                ray.time,
                key,
                depth,
            );
            c += m.diffuse * tex * diffuse + m.specular * specular;
        }
        if depth >= scene.settings.depth {
            return c;
        }
        if m.reflection.color != Vec3::ZERO {
            let ideal = {
                let r = reflect(d, ns);
                if r.dot(ng) > 0.0 {
                    r
                } else {
                    reflect(d, ng)
                }
            };
            let glossy = scene.distributed[it.material as usize][0];
            let avg = self.lobe(
                it,
                ng,
                ideal,
                true,
                &m.reflection,
                glossy,
                true,
                depth,
                hash2(key, TAG_REFLECT),
                ray.time,
            );
            c += m.reflection.color * avg;
        }
        if m.refraction.color != Vec3::ZERO {
            let eta = if front { 1.0 / m.index } else { m.index };
            let refracted = refract(d, ns, eta)
                .filter(|t| t.dot(ng) < 0.0)
                .or_else(|| refract(d, ng, eta));
            let (dir, through) = match refracted {
                Some(t) => (t, true),
                // Total internal reflection: the refracted ray becomes the mirror ray.
                None => {
                    let r = reflect(d, ns);
                    (if r.dot(ng) > 0.0 { r } else { reflect(d, ng) }, false)
                }
            };
            // Translucency perturbs only the ray that enters an object.
            let distribute = front && scene.distributed[it.material as usize][1];
            let avg = self.lobe(
                it,
                ng,
                dir,
                !through,
                &m.refraction,
                distribute,
                false,
                depth,
                hash2(key, TAG_REFRACT),
                ray.time,
            );
            c += m.refraction.color * avg;
        }
        c
    }

    /// Average colour of the rays of one reflection/refraction lobe around `ideal`;
    /// `same_side`: the rays must leave on the viewer's side of `ng` (else the far side).
    #[allow(clippy::too_many_arguments)]
    fn lobe(
        &mut self,
        it: &Interaction,
        ng: Vec3,
        ideal: Vec3,
        same_side: bool,
        lobe: &Lobe,
        may_distribute: bool,
        reflection: bool,
        depth: u32,
        key: u64,
        time: f32,
    ) -> Color {
        // Rays are counted by the component that casts them: a refraction ray turned into
        // the mirror ray by total internal reflection is still a refraction ray.
        let reflected = reflection;
        let ok = |w: Vec3| {
            if same_side {
                w.dot(ng) > 0.0
            } else {
                w.dot(ng) < 0.0
            }
        };
        let distributed = may_distribute && lobe.dispersion > 0.0;
        let n = if !distributed {
            1
        } else if depth < self.scene.settings.branching {
            lobe.samples
        } else {
            1
        };
        // Only a perturbed lobe draws directions (an ideal ray needs no pattern).
        let pattern = distributed.then(|| Pattern::new(self.sampler, key, n));
        let mut sum = Color::ZERO;
        for j in 0..n {
            self.clock.enter(Phase::SurfaceSampling);
            let dir = if let Some(pattern) = &pattern {
                let mut w = perturb(ideal, lobe.dispersion, pattern.get2(j, 0));
                let mut tries = 1;
                while !ok(w) && tries < MAX_REDRAWS {
                    let h = hash2(hash2(key, j as u64), tries as u64);
                    w = perturb(ideal, lobe.dispersion, [unit(h), unit(hash2(h, 1))]);
                    tries += 1;
                }
                if ok(w) {
                    w
                } else {
                    ideal
                }
            } else {
                ideal
            };
            self.clock.enter(Phase::Shading);
            let o = offset_ray_origin(it.p, it.err, ng, dir);
            let ray = Ray::new(o, dir, time);
            if reflected {
                self.counters.reflected += 1;
            } else {
                self.counters.refracted += 1;
            }
            sum += self.trace(&ray, depth + 1, lobe.highlight, hash2(key, j as u64));
        }
        sum / n as f32
    }

    /// Diffuse and specular light sums over every light sample point (each of the S
    /// samples of a light carries 1/S of its colour), with shadow prediction if on.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn direct(
        &mut self,
        it: &Interaction,
        ng: Vec3,
        ns: Vec3,
        v: Vec3,
        exponent: f32,
        want_specular: bool,
        time: f32,
        key: u64,
        depth: u32,
    ) -> (Color, Color) {
        let scene = self.scene;
        // Summed in SIMD lanes: each channel takes the same operations as in a Vec3.
        let mut diffuse = Vec3A::ZERO;
        let mut specular = Vec3A::ZERO;
        let view = SampleView {
            p: it.p,
            ns,
            ng,
            v,
            exponent,
            specular: want_specular,
        };
        // Every sample that is cast lies on the ng side, so one offset origin serves all.
        let origin = offset_ray_origin(it.p, it.err, ng, ng);
        for (li, light) in scene.lights.iter().enumerate() {
            self.clock.enter(Phase::SurfaceSampling);
            let shape = light.at(time);
            let area = light.is_area() && scene.soft_shadows;
            if !area {
                if let Some((ndl, lobe)) =
                    self.point_sample(li, shape.centre(), &view, origin, it.origin_triangle, time)
                {
                    diffuse += Vec3A::from(light.color) * ndl;
                    if want_specular {
                        specular += Vec3A::from(light.color) * lobe;
                    }
                }
                continue;
            }
            let clock = &self.clock;
            let s = light.samples;
            // Where it can, test each shadow ray against the few shapes that can block any
            // ray to this light (the same answers as the tree, see
            // `Geometry::occluders_in_cone`); with none, and nothing moving, every ray to
            // the light is clear without a test.
            let (centre, radius) = shape.bounding_ball();
            clock.enter(Phase::Traversal);
            // The cell of the origin may know already that nothing can (an empty list).
            let cell_clear = scene.clear_cells[li]
                .as_ref()
                .is_some_and(|c| c.is_clear(origin));
            let listed = if cell_clear {
                self.occluders.clear();
                true
            } else {
                scene.world.surfaces.geom.occluders_in_cone(
                    origin,
                    centre,
                    radius,
                    s,
                    it.origin_triangle,
                    &mut self.occluders,
                    &mut self.scratch,
                )
            };
            let clear = listed && self.occluders.is_empty() && scene.world.dynamic.is_empty();
            let integrated = self.unblocked_cosine(light, &shape, it, &view, origin, listed);
            if let Some(e) = integrated {
                // Each of the s samples would carry 1/s of the colour: their expectation.
                diffuse += Vec3A::from(light.color) * e;
                self.counters.light_samples_integrated += s as u64;
                continue;
            }
            // With Sobol or stratified, the camera ray's hit takes its block of the pixel's
            // pattern (see `camera_sample`); other hits draw their own pattern.
            let padded = match self.camera_sample {
                Some((pixel, i, n)) if depth == 0 => match self.sampler {
                    SamplerKind::Sobol => i
                        .checked_mul(s)
                        .filter(|first| first.checked_add(s).is_some_and(|end| end <= 1 << 16))
                        .map(|first| (pixel, first, s)),
                    // One shadow ray a hit: nothing to stratify within it, so across the
                    // pixel. (With more, a hit's block is a strip of the pixel's strata:
                    // measured 9 % less noise on no-dof.ray but 6 % more on dof-front.ray.)
                    SamplerKind::Stratified if s == 1 => n.checked_mul(s).map(|all| {
                        let block = permute(i, n, hash2(pixel, TAG_BLOCKS + li as u64));
                        (pixel, block * s, all)
                    }),
                    _ => None,
                },
                _ => None,
            };
            let (pattern_key, first, size) = padded.unwrap_or((key, 0, s));
            let pattern = Pattern::new(
                self.sampler,
                hash2(pattern_key, TAG_LIGHT + li as u64),
                size,
            );
            let w = Vec3A::from(light.color / s as f32);
            let ls = shape.sampler(it.p);
            // Samples `start..` (up to a batch of them): returns how many.
            let fill = |batch: &mut SampleBatch, start: u32| -> usize {
                clock.enter(Phase::SurfaceSampling);
                let n = (s - start).min(BATCH as u32) as usize;
                let mut u = [[0.0; BATCH]; 2];
                let [xs, ys] = &mut u;
                pattern.fill2(first + start, 0, &mut xs[..n], ys);
                batch.fill(&ls, &u, n, &view);
                clock.enter(Phase::Shading);
                n
            };
            let occluders = &self.occluders;
            let scratch = &mut self.scratch;
            let cached = &mut self.shadow_cache[li];
            // One ray at a time, for lights cast by one ray and for prediction's probes;
            // where the list is empty (`clear`) no ray is cast at all.
            let mut blocked = |lp: Vec3, c: &mut Counters, scratch: &mut QueryScratch| -> bool {
                c.shadow += 1;
                if clear {
                    c.shadow_listed_clear += 1;
                    return false;
                }
                let ray = Ray::new(origin, lp - origin, time);
                let blocked = if listed {
                    clock.enter(Phase::Intersection);
                    scene.occluded_by_listed(&ray, 1.0, occluders, scratch)
                } else {
                    clock.enter(Phase::Traversal);
                    shadow_through_structure(scene, &ray, it.origin_triangle, cached, scratch)
                };
                clock.enter(Phase::Shading);
                blocked
            };
            let mut add = |ndl: f32, lobe: f32| {
                diffuse += w * ndl;
                if want_specular {
                    specular += w * lobe;
                }
            };
            // Where nothing can block the light, every probe would see it and predict the
            // rest lit: the plain loop gives that image, bit for bit, without the probes.
            let prediction = self.prediction.filter(|_| s > 1 && !clear);
            let mut batch = SampleBatch::default();
            let Some(fraction) = prediction else {
                if s == 1 {
                    clock.enter(Phase::SurfaceSampling);
                    match sample_one(&ls, pattern.get2(first, 0), &view) {
                        None => self.counters.shadow_facing_away += 1,
                        Some((lp, ndl, lobe)) => {
                            if !blocked(lp, &mut self.counters, scratch) {
                                add(ndl, lobe);
                            }
                        }
                    }
                    continue;
                }
                let mut start = 0;
                while start < s {
                    let n = fill(&mut batch, start);
                    let cast = batch.valid.count_ones() as u64;
                    self.counters.shadow_facing_away += n as u64 - cast;
                    if clear {
                        // Every ray to the light is clear: counted, not cast.
                        self.counters.shadow += cast;
                        self.counters.shadow_listed_clear += cast;
                    }
                    // Listed rays are tested together, a sphere four rays at a time.
                    let listed_blocked = if listed && !clear {
                        self.counters.shadow += cast;
                        clock.enter(Phase::Intersection);
                        let m = scene.occluded_by_listed8(
                            origin,
                            &batch.axis,
                            batch.valid,
                            time,
                            occluders,
                            scratch,
                        );
                        clock.enter(Phase::Shading);
                        m
                    } else {
                        0
                    };
                    let mut lit = batch.valid;
                    while lit != 0 {
                        let k = lit.trailing_zeros() as usize;
                        lit &= lit - 1;
                        let shadowed = if clear {
                            false
                        } else if listed {
                            listed_blocked >> k & 1 != 0
                        } else {
                            blocked(batch.point(k), &mut self.counters, scratch)
                        };
                        if !shadowed {
                            add(batch.ndl[k], batch.lobe[k]);
                        }
                    }
                    start += n as u32;
                }
                continue;
            };
            // Shadow prediction (thesis 3.5): probes spread over the light decide first.
            let mut cache = std::mem::take(&mut self.samples);
            cache.reset(s);
            for (b, chunk) in cache.samples.chunks_mut(BATCH).enumerate() {
                fill(&mut batch, (b * BATCH) as u32);
                for (k, e) in chunk.iter_mut().enumerate() {
                    (e.point, e.ndl, e.lobe) = (batch.point(k), batch.ndl[k], batch.lobe[k]);
                    e.valid = batch.valid >> k & 1 == 1;
                    self.counters.shadow_facing_away += !e.valid as u64;
                }
            }
            let probes = ((fraction * s as f32).round() as u32).clamp(1, s);
            // Spread over the hit's own s samples (a padded pattern is larger).
            Pattern::new(self.sampler, pattern.key, s).spread_indices(probes, &mut cache.probes);
            let (mut lit, mut cast) = (0u32, 0u32);
            for &p in &cache.probes {
                let e = &mut cache.samples[p as usize];
                e.probe = true;
                if e.valid {
                    self.counters.probe += 1;
                    cast += 1;
                    e.visible = !blocked(e.point, &mut self.counters, scratch);
                    lit += e.visible as u32;
                }
            }
            let all_lit = cast > 0 && lit == cast;
            let all_shadowed = cast > 0 && lit == 0;
            if all_lit {
                self.counters.lit += 1;
            } else if all_shadowed {
                self.counters.shadowed += 1;
            } else {
                self.counters.penumbra += 1;
            }
            // Accumulate in sample order so that prediction="1" equals no prediction bit for bit.
            for e in cache.samples.iter().filter(|e| e.valid) {
                let visible = if e.probe {
                    e.visible
                } else if all_lit || all_shadowed {
                    self.counters.saved += 1;
                    all_lit
                } else {
                    !blocked(e.point, &mut self.counters, scratch)
                };
                if visible {
                    add(e.ndl, e.lobe);
                }
            }
            self.samples = cache;
        }
        self.clock.enter(Phase::Shading);
        (diffuse.into(), specular.into())
    }

    /// E[N·L] over an area light that nothing can block from `origin` (the offset shading
    /// point), where `Render unblocked="exact"` integrates it instead of sampling (see
    /// [`super::unblocked`]): only for a view whose light is diffuse alone (a matte
    /// material, or a highlight that no point of the light reaches), in a still scene
    /// small enough that every structure decides it alike (`listed`: the occluder list
    /// just gathered, empty when nothing can block; a light of one ray has none, and the
    /// boxes decide).
    #[inline]
    fn unblocked_cosine(
        &self,
        light: &Light,
        shape: &LightShape,
        it: &Interaction,
        view: &SampleView,
        origin: Vec3,
        listed: bool,
    ) -> Option<f32> {
        let scene = self.scene;
        if !light.integrable {
            return None;
        }
        let (ns, ng) = (view.ns, view.ng);
        let geom = &scene.world.surfaces.geom;
        let decided = scene.settings.exact_unblocked
            && scene.world.dynamic.is_empty()
            && geom.lists_from_boxes()
            && (!view.specular || lobe_vanishes(view, shape));
        if !decided {
            return None;
        }
        // The light's facing first: it is cheaper than the boxes' test, which it spares
        // where the light is below the horizon.
        let nothing_blocks = || {
            if listed {
                self.occluders.is_empty()
            } else {
                let (centre, radius) = shape.bounding_ball();
                geom.cone_is_clear(origin, centre, radius, it.origin_triangle)
            }
        };
        match *shape {
            LightShape::Sphere { center, radius } => {
                sphere_mean_cosine(it.p, ns, ng, center, radius).filter(|_| nothing_blocks())
            }
            // The closed form costs more than the boxes' test: it comes last.
            LightShape::Rect { a, ab, ad } => {
                if !(rect_in_front(it.p, ns, ng, a, ab, ad) && nothing_blocks()) {
                    return None;
                }
                rect_mean_cosine_in_front(it.p, ns, a, ab, ad)
            }
            LightShape::Point(_) => None,
        }
    }

    /// The one sample of light `li` taken as a point at `lp` (a point light, or an area
    /// light at its centre with soft shadows off): (N·L, lobe) when it lights the point.
    /// A point the light cannot reach casts no ray.
    #[inline]
    fn point_sample(
        &mut self,
        li: usize,
        lp: Vec3,
        view: &SampleView,
        origin: Vec3,
        origin_triangle: u32,
        time: f32,
    ) -> Option<(f32, f32)> {
        let scene = self.scene;
        let Some((lp, ndl, lobe)) = sample_at(lp, view) else {
            self.counters.shadow_facing_away += 1;
            return None;
        };
        self.counters.shadow += 1;
        let ray = Ray::new(origin, lp - origin, time);
        // The light buffer's cell lists what can block the ray, when it lists few enough;
        // else through the structure, which is cheaper for one ray than any occluder list
        // gathered for it (see `Geometry::occluders_in_cone`).
        self.clock.enter(Phase::Intersection);
        let geom = &scene.world.surfaces.geom;
        let answer = match &scene.light_buffers[li] {
            Some(b) => b.occluded(&geom.prims, &ray, origin_triangle),
            None => BufferAnswer::Unknown,
        };
        let blocked = match answer {
            BufferAnswer::Clear if scene.world.dynamic.is_empty() => {
                self.counters.shadow_listed_clear += 1;
                false
            }
            BufferAnswer::Clear | BufferAnswer::Tested(false) => {
                scene.occluded_by_dynamic(&ray, 1.0, &mut self.scratch)
            }
            BufferAnswer::Tested(true) => true,
            BufferAnswer::Unknown => {
                self.clock.enter(Phase::Traversal);
                let cached = &mut self.shadow_cache[li];
                shadow_through_structure(scene, &ray, origin_triangle, cached, &mut self.scratch)
            }
        };
        self.clock.enter(Phase::Shading);
        (!blocked).then_some((ndl, lobe))
    }
}

/// A shadow ray (to t = 1) through the scene's structure and its moving objects, the
/// primitive that blocked the last one to the same light (`cached`) tested first; `cached`
/// becomes this ray's blocker, or u32::MAX.
#[inline]
fn shadow_through_structure(
    scene: &RenderScene,
    ray: &Ray,
    origin_triangle: u32,
    cached: &mut u32,
    scratch: &mut QueryScratch,
) -> bool {
    let geom = &scene.world.surfaces.geom;
    if *cached != u32::MAX
        && *cached != origin_triangle
        && geom.prim_blocks(*cached, &RayPrecomp::new(*ray), 0.0, 1.0)
    {
        return true;
    }
    *cached = geom
        .occluder(ray, 0.0, 1.0, origin_triangle, scratch)
        .unwrap_or(u32::MAX);
    *cached != u32::MAX || scene.occluded_by_dynamic(ray, 1.0, scratch)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor of 2 triangles under a 9 × 9 grid of spheres (83 primitives: past the small
    /// scenes' lists, so shadow rays take the structure).
    fn sphere_grid(accel: &str) -> RenderScene {
        let mut spheres = String::new();
        for i in 0..9 {
            for j in 0..9 {
                let (x, z) = (i as f32 * 4.0 - 16.0, j as f32 * 4.0 - 16.0);
                spheres += &format!(
                    r#"<Sphere radius="1.3" material="m"><Translate x="{x}" y="2" z="{z}"/></Sphere>"#
                );
            }
        }
        let text = format!(
            r#"<TurboRAY><Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>
  <Scene>
    <Triangle material="m"><Vertex x="-30" y="0" z="-30"/><Vertex x="-30" y="0" z="30"/><Vertex x="30" y="0" z="30"/></Triangle>
    <Triangle material="m"><Vertex x="-30" y="0" z="-30"/><Vertex x="30" y="0" z="30"/><Vertex x="30" y="0" z="-30"/></Triangle>
    {spheres}
  </Scene><Render width="8" height="8" accel="{accel}"/></TurboRAY>"#
        );
        let desc = crate::format::parse_str(std::path::Path::new("grid.ray"), &text).unwrap();
        RenderScene::build(&desc, &crate::render::RenderOptions::default())
    }

    #[test]
    fn the_shadow_cache_gives_the_structures_answers() {
        for accel in ["bvh", "kdtree", "none"] {
            let scene = sphere_grid(accel);
            let mut scratch = QueryScratch::default();
            let (mut cached, mut from_cache, mut blocked) = (u32::MAX, 0, 0);
            let mut h = 11u64;
            let mut next = || {
                h = hash2(h, 1);
                unit(h)
            };
            // Points walked across the floor in rows, as a tile's pixels are, to one light.
            for k in 0..4000 {
                let p = Vec3::new((k % 100) as f32 * 0.4 - 20.0, 1e-3, (k / 100) as f32 - 20.0);
                let light = Vec3::new(5.0 + next(), 30.0, -3.0 + next());
                let ray = Ray::new(p, light - p, 0.0);
                let want =
                    scene
                        .world
                        .surfaces
                        .geom
                        .occluded(&ray, 0.0, 1.0, u32::MAX, &mut scratch);
                let before = cached;
                let got =
                    shadow_through_structure(&scene, &ray, u32::MAX, &mut cached, &mut scratch);
                assert_eq!(got, want, "{accel}: ray {k}");
                let geom = &scene.world.surfaces.geom;
                let rp = RayPrecomp::new(ray);
                from_cache +=
                    (before != u32::MAX && geom.prim_blocks(before, &rp, 0.0, 1.0)) as u32;
                blocked += got as u32;
            }
            // Most blocked rays were answered by the cached sphere.
            assert!(
                blocked > 400 && from_cache * 2 > blocked,
                "{accel}: {from_cache} of {blocked}"
            );
        }
    }
}
