//! The camera samples of a pixel (thesis 3.7): nested, antialiasing × lens × time, each
//! effect stratified on its own; or 5D, every primary ray with its own joint (film, lens,
//! time) point.

use super::world::RenderScene;
use crate::sampling::warp::ShutterCurve;
use crate::sampling::{hash2, permute, Pattern, SamplerKind};

const TAG_AA: u64 = 0xAA;
const TAG_LENS: u64 = 0x1E45;
const TAG_TIME: u64 = 0x7173;
const TAG_5D: u64 = 0x5D;
/// The lens sample of a pinhole camera: the square's centre, which the disc map takes to
/// the disc's.
pub const LENS_CENTRE: [f32; 2] = [0.5, 0.5];

/// One camera sample: offset in the pixel, the point of the unit square the lens is
/// sampled at, scene time, and its index in the pixel (which keys everything sampled
/// along its path).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSample {
    pub film: [f32; 2],
    /// Mapped onto the unit lens disc by `concentric_disc` (the caller maps several at
    /// once in SIMD lanes); the square's centre, the disc's, without depth of field.
    pub lens: [f32; 2],
    pub time: f32,
    pub index: u32,
}

#[derive(Clone, Copy, Debug)]
enum Layout {
    Nested { aa: u32, lens: u32, times: u32 },
    FiveD { n: u32 },
}

/// How the camera samples of a pixel are drawn.
#[derive(Clone, Copy, Debug)]
pub struct SamplePlan {
    layout: Layout,
    kind: SamplerKind,
    aa: bool,
    dof: bool,
    shutter: Option<ShutterCurve>,
    static_time: f32,
    /// Index of the pixel's first sample in its 5D sequence (see [`SamplePlan::from_index`]).
    first: u32,
}

impl SamplePlan {
    /// The plan of a pixel; `marked`: the motion mask has the pixel (or there is no mask),
    /// so it takes every time sample.
    pub fn new(scene: &RenderScene, marked: bool) -> SamplePlan {
        let s = &scene.settings;
        let layout = if s.raytrace5d {
            Layout::FiveD { n: s.samples }
        } else {
            Layout::Nested {
                aa: if s.aa { scene.aa_samples } else { 1 },
                lens: s.depth_of_field.as_ref().map_or(1, |d| d.samples),
                times: match (&scene.shutter, &s.motion_blur) {
                    (Some(_), Some(m)) if marked => m.samples,
                    _ => 1,
                },
            }
        };
        SamplePlan {
            layout,
            kind: s.sampler,
            aa: s.aa,
            dof: s.depth_of_field.is_some(),
            shutter: scene.shutter,
            static_time: scene.static_time,
            first: 0,
        }
    }

    /// The plan whose samples are those from index `first` on of the pixel's 5D sequence
    /// (a later progressive pass carrying a Sobol sequence on); sample `s` of the plan has
    /// index `first + s`. Nested plans have no such sequence and ignore it.
    pub fn from_index(mut self, first: u32) -> SamplePlan {
        if matches!(self.layout, Layout::FiveD { .. }) {
            self.first = first;
        }
        self
    }

    /// Camera samples per pixel.
    pub fn count(&self) -> u32 {
        match self.layout {
            Layout::Nested { aa, lens, times } => aa * lens * times,
            Layout::FiveD { n } => n,
        }
    }

    fn time_of(&self, u: f32) -> f32 {
        self.shutter.map_or(self.static_time, |s| s.sample(u))
    }

    fn lens_of(&self, u: [f32; 2]) -> [f32; 2] {
        if self.dof {
            u
        } else {
            LENS_CENTRE
        }
    }

    /// Calls `f` with every sample of the pixel keyed `pixel_key`, in index order.
    pub fn for_each(&self, pixel_key: u64, f: impl FnMut(CameraSample)) {
        self.for_range(pixel_key, 0..self.count(), f)
    }

    /// Calls `f` with the samples whose index is in `range`, in index order: each the
    /// same sample as in the whole pixel.
    pub fn for_range(
        &self,
        pixel_key: u64,
        range: std::ops::Range<u32>,
        mut f: impl FnMut(CameraSample),
    ) {
        let kind = self.kind;
        match self.layout {
            Layout::FiveD { n } => {
                let pat = Pattern::new(kind, hash2(pixel_key, TAG_5D), n);
                let indices = (range.start..range.end.min(n)).map(|s| self.first + s);
                let sample = |s, pix, lens, t| CameraSample {
                    film: if self.aa { pix } else { [0.5, 0.5] },
                    lens: self.lens_of(lens),
                    time: self.time_of(t),
                    index: s,
                };
                if kind == SamplerKind::Sobol {
                    // One jointly stratified 5-D Owen-scrambled Sobol point: padding
                    // (2+2+1) loses the stratification once blur mixes the dimensions
                    // (Burley 2020).
                    for s in indices {
                        let q = pat.get4(s, 0);
                        let t = if self.shutter.is_some() {
                            pat.get1(s, 4)
                        } else {
                            0.0
                        };
                        f(sample(s, [q[0], q[1]], [q[2], q[3]], t));
                    }
                } else {
                    // Stratified per effect, strata of lens and time shuffled against
                    // the pixel's.
                    let lens_pat = Pattern::new(kind, hash2(pixel_key, TAG_LENS), n);
                    let time_pat = Pattern::new(kind, hash2(pixel_key, TAG_TIME), n);
                    for s in indices {
                        let lens = lens_pat.get2(permute(s, n, lens_pat.key), 0);
                        f(sample(s, pat.get2(s, 0), lens, time_pat.get1(s, 0)));
                    }
                }
            }
            // One sample at the pixel's centre, at the scene's one time (without a shutter
            // there is one time sample): what `nested` gives, without its patterns and loops.
            Layout::Nested { .. } if !self.aa && !self.dof && self.shutter.is_none() => {
                if range.contains(&0) {
                    f(CameraSample {
                        film: [0.5, 0.5],
                        lens: LENS_CENTRE,
                        time: self.static_time,
                        index: 0,
                    });
                }
            }
            Layout::Nested { aa, lens, times } => {
                self.nested(pixel_key, range, (aa, lens, times), f)
            }
        }
    }

    /// The nested samples (antialiasing × lens × time) whose index is in `range`.
    fn nested(
        &self,
        pixel_key: u64,
        range: std::ops::Range<u32>,
        (aa, lens, times): (u32, u32, u32),
        mut f: impl FnMut(CameraSample),
    ) {
        let kind = self.kind;
        let jitter = self
            .aa
            .then(|| Pattern::new(SamplerKind::Random, hash2(pixel_key, TAG_AA), aa));
        let per_aa = lens * times;
        for a in 0..aa {
            // Whole groups outside the range are skipped unsampled.
            if (a + 1) * per_aa <= range.start || a * per_aa >= range.end {
                continue;
            }
            let film = match jitter {
                Some(jitter) if aa == 16 => {
                    let j = jitter.get2(a, 0);
                    [((a % 4) as f32 + j[0]) / 4.0, ((a / 4) as f32 + j[1]) / 4.0]
                }
                // Fewer than 16 (a sample cap): uniform over the pixel, still unbiased.
                Some(jitter) => jitter.get2(a, 0),
                None => [0.5, 0.5],
            };
            // A pattern is drawn only for an effect the scene has (a pinhole camera
            // and a closed shutter take no lens or time samples).
            let lens_pat = self.dof.then(|| {
                let lens_key = hash2(pixel_key, TAG_LENS + ((a as u64) << 8));
                Pattern::new(kind, lens_key, lens)
            });
            for d in 0..lens {
                let idx = a * lens + d;
                if (idx + 1) * times <= range.start || idx * times >= range.end {
                    continue;
                }
                let lens_point = lens_pat.map_or(LENS_CENTRE, |p| self.lens_of(p.get2(d, 0)));
                let time_pat = self.shutter.map(|_| {
                    let time_key = hash2(pixel_key, TAG_TIME + ((idx as u64) << 8));
                    Pattern::new(kind, time_key, times)
                });
                for m in 0..times {
                    if !range.contains(&(idx * times + m)) {
                        continue;
                    }
                    f(CameraSample {
                        film,
                        lens: lens_point,
                        time: time_pat.map_or(self.static_time, |p| self.time_of(p.get1(m, 0))),
                        index: idx * times + m,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::RenderOptions;

    fn plan_of(render: &str) -> SamplePlan {
        let text = format!(
            r#"<TurboRAY><Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>
  <Scene><Sphere radius="1" material="m"/></Scene>{render}</TurboRAY>"#
        );
        let desc = crate::format::parse_str(std::path::Path::new("plan.ray"), &text).unwrap();
        SamplePlan::new(&RenderScene::build(&desc, &RenderOptions::default()), true)
    }

    fn listed(plan: &SamplePlan, key: u64, range: std::ops::Range<u32>) -> Vec<CameraSample> {
        let mut out = Vec::new();
        plan.for_range(key, range, |s| out.push(s));
        out
    }

    fn nested_listed(
        plan: &SamplePlan,
        key: u64,
        range: std::ops::Range<u32>,
    ) -> Vec<CameraSample> {
        let Layout::Nested { aa, lens, times } = plan.layout else {
            panic!("not a nested plan");
        };
        let mut out = Vec::new();
        plan.nested(key, range, (aa, lens, times), |s| out.push(s));
        out
    }

    #[test]
    fn a_plain_pixel_takes_the_nested_loops_one_sample() {
        let plan = plan_of(r#"<Render width="8" height="8"/>"#);
        assert_eq!(plan.count(), 1);
        for key in [0, 7, u64::MAX] {
            let one = listed(&plan, key, 0..1);
            assert_eq!(one, nested_listed(&plan, key, 0..1));
            assert_eq!(one.len(), 1);
            assert_eq!(
                (one[0].film, one[0].lens, one[0].index),
                ([0.5, 0.5], LENS_CENTRE, 0)
            );
            assert!(listed(&plan, key, 1..1).is_empty());
            assert!(nested_listed(&plan, key, 1..1).is_empty());
        }
    }

    #[test]
    fn a_range_takes_the_whole_pixels_samples_at_those_indices() {
        let renders = [
            r#"<Render width="8" height="8" aa="1"/>"#,
            r#"<Render width="8" height="8" aa="1" sampler="stratified"><DepthOfField distance="5" samples="6" fnumber="2"/></Render>"#,
            r#"<Render width="8" height="8" raytrace5d="1" samples="12" aa="1" sampler="sobol"><DepthOfField distance="5" samples="1" fnumber="2"/></Render>"#,
        ];
        for render in renders {
            let plan = plan_of(render);
            let n = plan.count();
            assert!(n > 1, "{render}");
            let whole = listed(&plan, 42, 0..n);
            assert_eq!(
                whole.iter().map(|s| s.index).collect::<Vec<_>>(),
                (0..n).collect::<Vec<_>>()
            );
            for (a, b) in [(0, 1), (1, n), (n / 3, n / 2 + 1), (n - 1, n)] {
                assert_eq!(
                    listed(&plan, 42, a..b),
                    whole[a as usize..b as usize],
                    "{render}"
                );
            }
        }
    }
}
