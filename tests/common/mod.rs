//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::Path;
use turboray::render::{self, RenderJob, RenderOutput, RenderOverrides, RenderScene};
use turboray::scene::SceneDesc;

pub fn parse(text: &str) -> SceneDesc {
    turboray::format::parse_str(Path::new("test.ray"), text).unwrap_or_else(|e| panic!("{e}"))
}

pub fn render_desc(desc: &SceneDesc, threads: usize) -> (RenderScene, RenderOutput) {
    let scene = RenderScene::build(desc, &RenderOverrides::default());
    let job = RenderJob {
        threads,
        ..RenderJob::default()
    };
    let out = render::render(&scene, &job).expect("render");
    (scene, out)
}

pub fn render_text(text: &str, threads: usize) -> RenderOutput {
    render_desc(&parse(text), threads).1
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
