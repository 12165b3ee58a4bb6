//! Shadow prediction (thesis 3.5) keeps, for one light at one shading point, every
//! sample point with whether it was a probe and whether that probe reached the light.
//! The buffer lives in the worker and is reused, so the hot path does not allocate.

use glam::Vec3;

#[derive(Clone, Copy, Debug, Default)]
pub struct LightSample {
    /// Point on the light, N·L and the Phong lobe's power (see `SampleBatch`); `valid`
    /// if it can light the point.
    pub point: Vec3,
    pub ndl: f32,
    pub lobe: f32,
    pub valid: bool,
    pub probe: bool,
    pub visible: bool,
}

#[derive(Default)]
pub struct SampleCache {
    pub samples: Vec<LightSample>,
    /// Indices of the probes among `samples`.
    pub probes: Vec<u32>,
}

impl SampleCache {
    /// Room for `n` samples, all reset.
    pub fn reset(&mut self, n: u32) {
        self.samples.clear();
        self.samples.resize(n as usize, LightSample::default());
    }
}
