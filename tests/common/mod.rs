//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::Path;
use turboray::render::{RenderJob, RenderOptions, RenderOutput, RenderScene, Renderer};
use turboray::scene::SceneDesc;

pub fn parse(text: &str) -> SceneDesc {
    turboray::format::parse_str(Path::new("test.ray"), text).unwrap_or_else(|e| panic!("{e}"))
}

pub fn render_desc(desc: &SceneDesc, threads: usize) -> (RenderScene, RenderOutput) {
    let scene = RenderScene::build(desc, &RenderOptions::default());
    let out = Renderer::new(threads)
        .and_then(|r| r.render_scene(&scene, &RenderJob::default()))
        .expect("render");
    (scene, out)
}

pub fn render_text(text: &str, threads: usize) -> RenderOutput {
    render_desc(&parse(text), threads).1
}

/// The films of passes `passes` (at least one) of `r`'s scene, merged.
pub fn merged_passes(r: &Renderer, passes: impl IntoIterator<Item = u32>) -> turboray::film::Film {
    let mut film: Option<turboray::film::Film> = None;
    for pass in passes {
        let job = RenderJob {
            pass,
            ..RenderJob::default()
        };
        let out = r.render(&job).expect("render");
        match &mut film {
            Some(f) => f.merge(&out.film),
            None => film = Some(out.film),
        }
    }
    film.expect("at least one pass")
}

/// Deterministic generator for test data (splitmix64).
pub struct Rng(pub u64);
impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    pub fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn v(&mut self, lo: f32, hi: f32) -> glam::Vec3 {
        glam::Vec3::new(
            lo + (hi - lo) * self.f(),
            lo + (hi - lo) * self.f(),
            lo + (hi - lo) * self.f(),
        )
    }
}

/// A small scene with a checker floor, a moving and a still sphere and a sphere light;
/// `extra_render` goes into `<Render>`, `body` inside it (effect elements).
pub fn camera_effects_scene(extra_render: &str, body: &str) -> String {
    format!(
        r#"<TurboRAY>
  <Materials>
    <Material name="f"><Ambient r="0.05" g="0.05" b="0.05"/><Diffuse r="0.7" g="0.7" b="0.7"/>
      <Checker scale="6"><Color r="1" g="1" b="1"/><Color r="0.2" g="0.3" b="0.5"/></Checker></Material>
    <Material name="b"><Ambient r="0.1" g="0.0" b="0.0"/><Diffuse r="0.8" g="0.2" b="0.1"/></Material>
  </Materials>
  <Scene>
    <Triangle material="f"><Vertex x="-20" y="0" z="-20" u="0" v="0"/><Vertex x="-20" y="0" z="20" u="0" v="1"/><Vertex x="20" y="0" z="20" u="1" v="1"/></Triangle>
    <Triangle material="f"><Vertex x="-20" y="0" z="-20" u="0" v="0"/><Vertex x="20" y="0" z="20" u="1" v="1"/><Vertex x="20" y="0" z="-20" u="1" v="0"/></Triangle>
    <Sphere radius="1.2" material="b"><Motion><Key time="0"><Translate x="-2" y="1.2" z="1"/></Key><Key time="1"><Translate x="1.5" y="1.2" z="0"/></Key></Motion></Sphere>
    <Sphere radius="0.8" material="b"><Translate x="2.5" y="0.8" z="3"/></Sphere>
    <SphereLight radius="2" samples="4"><Color r="0.9" g="0.9" b="0.9"/><Translate x="-6" y="10" z="-6"/></SphereLight>
  </Scene>
  <Render width="24" height="18" depth="1" {extra_render}>
    <Camera fov="45"><Position x="0" y="4" z="-9"/><LookAt x="0" y="1" z="1"/></Camera>
    {body}
  </Render>
</TurboRAY>"#
    )
}
