//! Effect switches of the studio. They change a copy of the scene description, never the
//! file; an effect the file does not use cannot be switched on.

use turboray::accel::AccelKind;
use turboray::render::RenderOptions;
use turboray::scene::SceneDesc;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Effect {
    Antialiasing,
    SoftShadows,
    Prediction,
    Glossy,
    Translucency,
    DepthOfField,
    MotionBlur,
    MotionMask,
    FiveD,
    ExactLight,
    Accel,
}

impl Effect {
    pub const ALL: [Effect; 11] = [
        Effect::Antialiasing,
        Effect::SoftShadows,
        Effect::Prediction,
        Effect::Glossy,
        Effect::Translucency,
        Effect::DepthOfField,
        Effect::MotionBlur,
        Effect::MotionMask,
        Effect::FiveD,
        Effect::ExactLight,
        Effect::Accel,
    ];

    pub fn key(self) -> char {
        match self {
            Effect::Antialiasing => 'a',
            Effect::SoftShadows => 's',
            Effect::Prediction => 'p',
            Effect::Glossy => 'g',
            Effect::Translucency => 't',
            Effect::DepthOfField => 'd',
            Effect::MotionBlur => 'm',
            Effect::MotionMask => 'f',
            Effect::FiveD => '5',
            Effect::ExactLight => 'u',
            Effect::Accel => 'k',
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Effect::Antialiasing => "antialiasing",
            Effect::SoftShadows => "soft shadows",
            Effect::Prediction => "prediction",
            Effect::Glossy => "glossy",
            Effect::Translucency => "translucency",
            Effect::DepthOfField => "depth of field",
            Effect::MotionBlur => "motion blur",
            Effect::MotionMask => "motion mask",
            Effect::FiveD => "5D",
            Effect::ExactLight => "exact light",
            Effect::Accel => "structure",
        }
    }

    pub fn from_key(c: char) -> Option<Effect> {
        Effect::ALL.into_iter().find(|e| e.key() == c)
    }

    fn index(self) -> usize {
        Effect::ALL.iter().position(|&e| e == self).unwrap_or(0)
    }
}

/// Which effects the user has switched off (all on by default: the file decides), and how
/// many steps of bvh → kdtree → none the structure was moved from the file's choice.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Toggles {
    off: [bool; 11],
    accel_steps: u8,
}

impl Toggles {
    pub fn toggle(&mut self, e: Effect) {
        if e == Effect::Accel {
            self.accel_steps = (self.accel_steps + 1) % 3;
            return;
        }
        self.off[e.index()] = !self.off[e.index()];
    }

    /// The structure a render with these toggles uses.
    pub fn accel(&self, desc: &SceneDesc) -> AccelKind {
        (0..self.accel_steps).fold(desc.render.accel, |k, _| k.next())
    }

    pub fn is_on(&self, e: Effect) -> bool {
        !self.off[e.index()]
    }

    /// Does the scene use this effect at all (so that the switch means something)?
    pub fn available(desc: &SceneDesc, e: Effect) -> bool {
        let r = &desc.render;
        match e {
            Effect::Antialiasing => r.aa,
            Effect::SoftShadows => desc.lights.iter().any(|l| l.samples() > 1),
            Effect::Prediction => r.soft_shadows.is_some(),
            Effect::Glossy => desc.materials.iter().any(|m| m.reflection.is_distributed()),
            Effect::Translucency => desc.materials.iter().any(|m| m.refraction.is_distributed()),
            Effect::DepthOfField => r.depth_of_field.is_some(),
            Effect::MotionBlur => r.motion_blur.is_some(),
            Effect::MotionMask => r.motion_blur.as_ref().is_some_and(|m| m.fast),
            Effect::ExactLight => turboray::render::unblocked::exact_light_acts(desc),
            Effect::FiveD | Effect::Accel => true,
        }
    }

    /// The state shown for an effect: on, off, or not in this scene.
    pub fn state(&self, desc: &SceneDesc, e: Effect) -> &'static str {
        // 5D and exact light are modes, not effects: their switches flip the file's choice.
        let five_d_on = desc.render.raytrace5d == self.is_on(Effect::FiveD);
        let exact_on = desc.render.exact_unblocked == self.is_on(Effect::ExactLight);
        match (Self::available(desc, e), e) {
            (_, Effect::Accel) => self.accel(desc).name(),
            (_, Effect::FiveD) if five_d_on => "on",
            (_, Effect::FiveD) => "off",
            (true, Effect::ExactLight) if exact_on => "on",
            (true, Effect::ExactLight) => "off",
            (false, _) => "n/a",
            (true, _) if self.is_on(e) => "on",
            _ => "off",
        }
    }

    /// The description as rendered with these switches, and the overrides it needs.
    pub fn apply(&self, desc: &SceneDesc) -> (SceneDesc, RenderOptions) {
        let mut d = desc.clone();
        let mut o = RenderOptions::default();
        let r = &mut d.render;
        if !self.is_on(Effect::Antialiasing) {
            r.aa = false;
        }
        if !self.is_on(Effect::SoftShadows) {
            o.soft_shadows = false;
        }
        if !self.is_on(Effect::Prediction) {
            r.soft_shadows = None;
        }
        if !self.is_on(Effect::DepthOfField) {
            r.depth_of_field = None;
        }
        if !self.is_on(Effect::MotionMask) {
            if let Some(m) = &mut r.motion_blur {
                m.fast = false;
            }
        }
        if !self.is_on(Effect::MotionBlur) {
            r.motion_blur = None;
        }
        if !self.is_on(Effect::FiveD) {
            r.raytrace5d = !r.raytrace5d;
        }
        if !self.is_on(Effect::ExactLight) {
            r.exact_unblocked = !r.exact_unblocked;
        }
        r.accel = self.accel(desc);
        for m in &mut d.materials {
            if !self.is_on(Effect::Glossy) {
                m.reflection.samples = 1;
                m.reflection.dispersion = 0.0;
            }
            if !self.is_on(Effect::Translucency) {
                m.refraction.samples = 1;
                m.refraction.dispersion = 0.0;
            }
        }
        (d, o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(light: &str, render: &str) -> SceneDesc {
        let text = format!(
            r#"<TurboRAY>
  <Materials><Material name="m"><Diffuse r="0.8" g="0.8" b="0.8"/></Material></Materials>
  <Scene><Sphere radius="1" material="m"/>{light}</Scene>
  <Render width="8" height="6" {render}><Camera fov="45"><Position x="0" y="0" z="-5"/></Camera></Render>
</TurboRAY>"#
        );
        turboray::format::parse_str(std::path::Path::new("t.ray"), &text).unwrap()
    }

    #[test]
    fn u_flips_the_files_exact_light_where_a_sphere_light_is() {
        let sphere = r#"<SphereLight radius="1" samples="4"><Color r="1" g="1" b="1"/><Translate y="5"/></SphereLight>"#;
        for (render, file_exact) in [("", true), (r#"unblocked="sampled""#, false)] {
            let d = scene(sphere, render);
            let mut t = Toggles::default();
            assert_eq!(t.apply(&d).0.render.exact_unblocked, file_exact);
            assert_eq!(
                t.state(&d, Effect::ExactLight),
                if file_exact { "on" } else { "off" }
            );
            t.toggle(Effect::from_key('u').unwrap());
            assert_eq!(t.apply(&d).0.render.exact_unblocked, !file_exact);
            assert_eq!(
                t.state(&d, Effect::ExactLight),
                if file_exact { "off" } else { "on" }
            );
        }
        let point = r#"<PointLight><Color r="1" g="1" b="1"/><Translate y="5"/></PointLight>"#;
        assert_eq!(
            Toggles::default().state(&scene(point, ""), Effect::ExactLight),
            "n/a"
        );
    }
}
