//! The techniques the error benchmark sweeps, each as a change to the scene at a number
//! of camera samples per pixel, offered only where the scene has what the technique acts
//! on (soft shadows for prediction, motion for the mask, antialiasing or lens or shutter
//! for 5D).

use turboray::sampling::SamplerKind;
use turboray::scene::{LightKind, SceneDesc, SoftShadowsDesc};

/// One configuration of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    pub name: String,
    pub five_d: bool,
    pub sampler: SamplerKind,
    /// Shadow prediction's probe share, if on.
    pub prediction: Option<f32>,
    pub mask: bool,
    /// One shadow ray per area light and hit (5D spreads the light over camera samples).
    pub one_light_ray: bool,
    /// An area light nothing can block integrated exactly (`Render unblocked="exact"`).
    pub exact_unblocked: bool,
    /// Rendered in passes to a sequence of target errors (`render --target-error`),
    /// adaptively (`Some(true)`) or not, instead of at doubling samples.
    pub to_target: Option<bool>,
}

impl Variant {
    /// The thesis's own method: independent uniform samples, nested loops, no heuristics.
    pub fn thesis() -> Variant {
        Variant {
            name: "thesis: random, nested".into(),
            five_d: false,
            sampler: SamplerKind::Random,
            prediction: None,
            mask: false,
            one_light_ray: false,
            exact_unblocked: false,
            to_target: None,
        }
    }

    /// The file's own configuration.
    pub fn as_written(desc: &SceneDesc) -> Variant {
        let r = &desc.render;
        Variant {
            name: "as written".into(),
            five_d: r.raytrace5d,
            sampler: r.sampler,
            prediction: r.soft_shadows.as_ref().map(|s| s.prediction),
            mask: r.motion_blur.as_ref().is_some_and(|m| m.fast),
            one_light_ray: false,
            exact_unblocked: r.exact_unblocked,
            to_target: None,
        }
    }

    /// True when the technique changes the image's expectation (a heuristic).
    pub fn biased(&self) -> bool {
        self.prediction.is_some() || self.mask
    }

    /// The same image settings, however the samples are spent.
    pub fn same_settings(&self, o: &Variant) -> bool {
        (
            self.five_d,
            self.sampler,
            self.prediction,
            self.mask,
            self.one_light_ray,
            self.exact_unblocked,
        ) == (
            o.five_d,
            o.sampler,
            o.prediction,
            o.mask,
            o.one_light_ray,
            o.exact_unblocked,
        )
    }
}

/// What of a scene the sweep depends on.
#[derive(Clone, Copy, Debug)]
pub struct SceneTraits {
    pub aa: bool,
    pub lens: Option<u32>,
    pub time: Option<u32>,
    pub area_lights: bool,
    /// A scene `unblocked="exact"` acts on (see `exact_light_acts`).
    pub integrable_lights: bool,
    /// Camera samples per pixel as the file asks (5D count, or grid × lens × time).
    pub file_samples: u32,
}

impl SceneTraits {
    pub fn of(desc: &SceneDesc) -> SceneTraits {
        let r = &desc.render;
        let lens = r.depth_of_field.as_ref().map(|d| d.samples);
        let time = r.motion_blur.as_ref().map(|m| m.samples);
        let grid = if r.aa { 16 } else { 1 };
        SceneTraits {
            aa: r.aa,
            lens,
            time,
            area_lights: desc.lights.iter().any(|l| l.samples() > 1),
            integrable_lights: turboray::render::unblocked::exact_light_acts(desc),
            file_samples: if r.raytrace5d {
                r.samples
            } else {
                grid * lens.unwrap_or(1) * time.unwrap_or(1)
            },
        }
    }

    /// 5D spreads the pixel (with antialiasing), lens and shutter over one set of samples,
    /// integrating the same image as the nested loops; without any of the three it would
    /// only repeat one camera ray.
    pub fn five_d_applies(&self) -> bool {
        self.aa || self.lens.is_some() || self.time.is_some()
    }

    /// The fewest camera samples per pixel the nested loops can cast.
    pub fn nested_minimum(&self) -> u32 {
        if self.aa {
            16
        } else {
            1
        }
    }
}

/// The sweep of a scene: the thesis's method first.
pub fn sweep(desc: &SceneDesc) -> Vec<Variant> {
    let t = &SceneTraits::of(desc);
    let mut out = vec![Variant::thesis()];
    let named = |name: &str, f: &dyn Fn(&mut Variant)| {
        let mut v = Variant::thesis();
        v.name = name.into();
        f(&mut v);
        v
    };
    out.push(named("stratified, nested", &|v| {
        v.sampler = SamplerKind::Stratified
    }));
    out.push(named("sobol, nested", &|v| v.sampler = SamplerKind::Sobol));
    if t.five_d_applies() {
        for s in [
            SamplerKind::Random,
            SamplerKind::Stratified,
            SamplerKind::Sobol,
        ] {
            out.push(named(&format!("5D {}", s.name()), &|v| {
                v.five_d = true;
                v.sampler = s;
            }));
        }
        if t.area_lights {
            out.push(named("5D sobol, 1 shadow ray", &|v| {
                v.five_d = true;
                v.sampler = SamplerKind::Sobol;
                v.one_light_ray = true;
            }));
        }
    }
    if t.area_lights {
        for p in [0.25f32, 0.5, 0.75] {
            out.push(named(&format!("prediction {:.0} %", p * 100.0), &|v| {
                v.prediction = Some(p)
            }));
        }
    }
    if t.integrable_lights {
        out.push(named("exact unblocked light", &|v| {
            v.exact_unblocked = true
        }));
    }
    if t.time.is_some() {
        out.push(named("motion mask", &|v| v.mask = true));
    }
    let written = Variant::as_written(desc);
    for (name, adaptive) in [
        ("as written, to target", false),
        ("as written, adaptive", true),
    ] {
        out.push(Variant {
            name: name.into(),
            to_target: Some(adaptive),
            ..written.clone()
        });
    }
    // The unbiased settings that are usually fastest, with adaptive sampling on top.
    if t.five_d_applies() {
        let one = t.area_lights;
        out.push(named(
            if one {
                "5D sobol, 1 shadow ray, adaptive"
            } else {
                "5D sobol, adaptive"
            },
            &|v| {
                v.five_d = true;
                v.sampler = SamplerKind::Sobol;
                v.one_light_ray = one;
                v.to_target = Some(true);
            },
        ));
    }
    out
}

/// How a variant casts `samples` camera samples per pixel: the scene to render and the
/// number of passes of it (passes only where nested loops have no lens or time count to
/// scale).
pub fn configure(desc: &SceneDesc, v: &Variant, samples: u32) -> (SceneDesc, u32) {
    let t = SceneTraits::of(desc);
    let mut d = desc.clone();
    let r = &mut d.render;
    r.sampler = v.sampler;
    r.exact_unblocked = v.exact_unblocked;
    r.soft_shadows = v.prediction.map(|p| SoftShadowsDesc {
        prediction: p,
        loc: Default::default(),
    });
    if let Some(m) = &mut r.motion_blur {
        m.fast = v.mask;
    }
    if v.one_light_ray {
        for l in &mut d.lights {
            match &mut l.kind {
                LightKind::Sphere { samples, .. } | LightKind::Rectangle { samples, .. } => {
                    *samples = 1
                }
                LightKind::Point => {}
            }
        }
    }
    let r = &mut d.render;
    let mut passes = 1;
    if v.five_d {
        r.raytrace5d = true;
        r.samples = samples.max(1);
    } else {
        r.raytrace5d = false;
        let grid = if r.aa { 16 } else { 1 };
        let per_grid = (samples / grid).max(1);
        match (&mut r.depth_of_field, &mut r.motion_blur) {
            (Some(dof), None) => dof.samples = per_grid,
            (None, Some(m)) => m.samples = per_grid,
            (Some(dof), Some(m)) => {
                // Keep the file's ratio of lens to time samples.
                let (l, tm) = (t.lens.unwrap_or(1) as f64, t.time.unwrap_or(1) as f64);
                let f = (per_grid as f64 / (l * tm)).sqrt();
                dof.samples = ((l * f).round() as u32).clamp(1, per_grid);
                m.samples = (per_grid / dof.samples).max(1);
            }
            (None, None) => passes = per_grid,
        }
    }
    (d, passes)
}

/// Camera samples per pixel a configured scene casts in all its passes.
pub fn cast_samples(d: &SceneDesc, passes: u32) -> u32 {
    SceneTraits::of(d).file_samples * passes
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(extra: &str, lights: &str) -> SceneDesc {
        let text = format!(
            r#"<TurboRAY>
  <Materials><Material name="m"><Diffuse r="0.8" g="0.8" b="0.8"/></Material></Materials>
  <Scene>
    <Sphere radius="1" material="m"/>
    {lights}
  </Scene>
  <Render width="8" height="6" aa="1">
    <Camera fov="45"><Position x="0" y="0" z="-5"/><LookAt x="0" y="0" z="0"/></Camera>
    {extra}
  </Render>
</TurboRAY>"#
        );
        turboray::format::parse_str(std::path::Path::new("t.ray"), &text).expect("valid")
    }

    #[test]
    fn the_sweep_offers_what_the_scene_has() {
        let plain = scene(
            "",
            r#"<PointLight><Color r="1" g="1" b="1"/><Translate x="0" y="5" z="-5"/></PointLight>"#,
        );
        let names: Vec<_> = sweep(&plain).into_iter().map(|v| v.name).collect();
        assert_eq!(names[0], "thesis: random, nested");
        assert!(names.iter().any(|n| n == "5D sobol"));
        assert!(!names.iter().any(|n| n.starts_with("prediction")
            || n == "motion mask"
            || n == "exact unblocked light"));
        assert!(names.iter().any(|n| n == "5D sobol, adaptive"));
        let soft = scene(
            r#"<MotionBlur samples="4"/>"#,
            r#"<SphereLight radius="1" samples="8"><Color r="1" g="1" b="1"/></SphereLight>"#,
        );
        let names: Vec<_> = sweep(&soft).into_iter().map(|v| v.name).collect();
        assert!(names.iter().any(|n| n == "prediction 50 %"));
        assert!(names.iter().any(|n| n == "exact unblocked light"));
        assert!(names.iter().any(|n| n == "motion mask"));
        assert!(names.iter().any(|n| n == "5D sobol, 1 shadow ray"));
        assert!(names
            .iter()
            .any(|n| n == "5D sobol, 1 shadow ray, adaptive"));
        // A rectangle light of several samples is integrated, one of one ray is not, and
        // nothing is where a shape moves.
        let rect = |samples: u32| {
            format!(
                r#"<RectangleLight samples="{samples}"><Vertex x="-1" y="5" z="-1"/><Vertex x="1" y="5" z="-1"/><Vertex x="1" y="5" z="1"/><Vertex x="-1" y="5" z="1"/><Color r="1" g="1" b="1"/></RectangleLight>"#
            )
        };
        let offers = |d: &SceneDesc| sweep(d).iter().any(|v| v.name == "exact unblocked light");
        assert!(offers(&scene("", &rect(4))));
        assert!(!offers(&scene("", &rect(1))));
        let mut moving = scene(r#"<MotionBlur samples="4"/>"#, &rect(4));
        moving.shapes[0].motion = Some(Vec::new());
        assert!(!offers(&moving));
        // Rendered to targets, the file keeps its own settings.
        let written = sweep(&soft)
            .into_iter()
            .find(|v| v.name == "as written, adaptive")
            .expect("offered");
        assert!(written.same_settings(&Variant::as_written(&soft)));
        assert_eq!(written.to_target, Some(true));
    }

    #[test]
    fn a_variant_casts_the_samples_asked() {
        let d = scene(
            r#"<DepthOfField distance="5" samples="8" fnumber="4"/><MotionBlur samples="2"/>"#,
            "",
        );
        for v in sweep(&d) {
            for n in [16u32, 64, 256] {
                let (c, passes) = configure(&d, &v, n);
                assert_eq!(cast_samples(&c, passes), n, "{} at {n}", v.name);
                assert_eq!(c.render.raytrace5d, v.five_d);
            }
        }
        // Without lens or shutter, nested loops take passes.
        let p = scene("", "");
        let (c, passes) = configure(&p, &Variant::thesis(), 64);
        assert_eq!((passes, cast_samples(&c, passes)), (4, 64));
    }
}
