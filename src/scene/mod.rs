//! The scene description: a RAY file as plain data (what the parser returns, what the
//! studio overrides, what tests build by hand). No render-time structures here.

pub mod loader;
pub mod mesh;
pub mod transform;

use crate::accel::AccelKind;
use crate::sampling::SamplerKind;
use glam::Vec3;
use std::path::PathBuf;
use std::sync::Arc;

pub use mesh::Mesh;
pub use transform::Transform;

/// Where an element stands in its file (1-based line and column), for later messages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Loc {
    pub line: usize,
    pub col: usize,
}

/// Linear RGB.
pub type Color = Vec3;

/// A reflection or refraction component of a material.
#[derive(Clone, Debug, PartialEq)]
pub struct Lobe {
    pub color: Color,
    pub samples: u32,
    pub dispersion: f32,
    pub highlight: f32,
}

impl Lobe {
    /// Distributed (glossy or translucent) when it casts several perturbed rays.
    pub fn is_distributed(&self) -> bool {
        self.samples > 1 && self.dispersion > 0.0
    }
}

/// An 8-bit image decoded to linear floats (no transfer curve, as the format says).
#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<Color>,
}

/// A file the scene refers to: its path resolved against the RAY file's folder, the text
/// as written, and where (the `file` attribute), for messages.
#[derive(Clone, Debug, PartialEq)]
pub struct FileRef {
    pub path: PathBuf,
    pub written: String,
    pub loc: Loc,
}

/// What multiplies Ambient and Diffuse.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureDesc {
    /// `image` is None until the loader has read the file (`format::load` does).
    Image {
        file: FileRef,
        image: Option<Arc<TextureImage>>,
    },
    Checker {
        scale: f32,
        colors: [Color; 2],
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct MaterialDesc {
    pub name: String,
    pub ambient: Color,
    pub diffuse: Color,
    pub specular: Color,
    pub exponent: f32,
    pub reflection: Lobe,
    pub refraction: Lobe,
    pub index: f32,
    pub texture: Option<TextureDesc>,
    pub loc: Loc,
}

/// A triangle vertex as written: position, optional normal and (u, v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VertexDesc {
    pub p: Vec3,
    pub n: Option<Vec3>,
    pub uv: Option<[f32; 2]>,
}

/// One key of a `<Motion>`: rigid transforms applied after the static ones.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionKey {
    pub time: f32,
    pub transforms: Vec<Transform>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ShapeKind {
    Sphere {
        radius: f32,
    },
    Triangle {
        vertices: [VertexDesc; 3],
    },
    /// `mesh` is None until the loader has read the file (`format::load` does).
    Model {
        file: FileRef,
        mesh: Option<Arc<Mesh>>,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShapeDesc {
    pub kind: ShapeKind,
    /// Index into `SceneDesc::materials`.
    pub material: usize,
    pub transforms: Vec<Transform>,
    /// Two or more keys at increasing times; `None` for a static shape.
    pub motion: Option<Vec<MotionKey>>,
    pub loc: Loc,
}

#[derive(Clone, Debug, PartialEq)]
pub enum LightKind {
    Point,
    Sphere {
        radius: f32,
        samples: u32,
    },
    /// Vertices A, B, C, D as written (C = B + D − A).
    Rectangle {
        vertices: [Vec3; 4],
        samples: u32,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct LightDesc {
    pub kind: LightKind,
    pub color: Color,
    pub transforms: Vec<Transform>,
    pub motion: Option<Vec<MotionKey>>,
    pub loc: Loc,
}

impl LightDesc {
    /// Shadow samples the format asks of this light (1 for a point light).
    pub fn samples(&self) -> u32 {
        match self.kind {
            LightKind::Point => 1,
            LightKind::Sphere { samples, .. } | LightKind::Rectangle { samples, .. } => samples,
        }
    }

    /// True when `Render unblocked="exact"` integrates this light where nothing can block
    /// it: a sphere light, or a rectangle light written with several samples (for one of
    /// one sample the closed form costs more than the ray it saves; previews that cut
    /// the samples to one still integrate a light written with more, as its render will).
    pub fn integrable(&self) -> bool {
        match self.kind {
            LightKind::Sphere { .. } => true,
            LightKind::Rectangle { samples, .. } => samples > 1,
            LightKind::Point => false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct CameraDesc {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    /// Horizontal field of view, degrees.
    pub fov: f32,
    /// Lens focal length in scene units; `None` means 1.8 / tan(fov/2).
    pub focal: Option<f32>,
    pub loc: Loc,
}

impl CameraDesc {
    pub fn focal_length(&self) -> f32 {
        self.focal
            .unwrap_or_else(|| 1.8 / (self.fov.to_radians() * 0.5).tan())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct DepthOfFieldDesc {
    pub distance: f32,
    pub samples: u32,
    pub fnumber: f32,
    pub loc: Loc,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MotionBlurDesc {
    pub samples: u32,
    pub open: f32,
    pub close: f32,
    pub ramp: f32,
    pub fast: bool,
    pub loc: Loc,
}

#[derive(Clone, Debug, PartialEq)]
pub struct SoftShadowsDesc {
    pub prediction: f32,
    pub loc: Loc,
}

#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    pub width: u32,
    pub height: u32,
    pub aa: bool,
    pub raytrace5d: bool,
    pub samples: u32,
    pub threads: u32,
    pub depth: u32,
    pub branching: u32,
    pub accel: AccelKind,
    pub sampler: SamplerKind,
    /// `unblocked="exact"`: where nothing can block a sphere light, its diffuse light is
    /// the sampled estimator's expectation, computed (see `render::unblocked`).
    pub exact_unblocked: bool,
    pub seed: u64,
    pub camera: CameraDesc,
    pub background: Color,
    pub depth_of_field: Option<DepthOfFieldDesc>,
    pub motion_blur: Option<MotionBlurDesc>,
    pub soft_shadows: Option<SoftShadowsDesc>,
    pub loc: Loc,
}

/// A whole RAY file as data.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneDesc {
    /// The RAY file this came from (relative paths inside it resolve against its folder).
    pub source: PathBuf,
    pub materials: Vec<MaterialDesc>,
    pub shapes: Vec<ShapeDesc>,
    pub lights: Vec<LightDesc>,
    pub render: RenderSettings,
}

impl SceneDesc {
    /// Every file the scene reads besides itself (models, textures), for the studio's watcher.
    pub fn referenced_files(&self) -> Vec<PathBuf> {
        let mut out: Vec<PathBuf> = self.file_refs().map(|f| f.path.clone()).collect();
        out.sort();
        out.dedup();
        out
    }

    /// The references to models and textures, in document order (models first).
    pub fn file_refs(&self) -> impl Iterator<Item = &FileRef> {
        let models = self.shapes.iter().filter_map(|s| match &s.kind {
            ShapeKind::Model { file, .. } => Some(file),
            _ => None,
        });
        let textures = self.materials.iter().filter_map(|m| match &m.texture {
            Some(TextureDesc::Image { file, .. }) => Some(file),
            _ => None,
        });
        models.chain(textures)
    }

    /// True when every model and texture has been read.
    pub fn assets_loaded(&self) -> bool {
        let models = self.shapes.iter().all(|s| match &s.kind {
            ShapeKind::Model { mesh, .. } => mesh.is_some(),
            _ => true,
        });
        let textures = self.materials.iter().all(|m| match &m.texture {
            Some(TextureDesc::Image { image, .. }) => image.is_some(),
            _ => true,
        });
        models && textures
    }

    /// The primitives its shapes make, at most: a sphere or a triangle one each, a model
    /// one per face of its mesh (none while unread). Degenerate triangles, dropped when
    /// the scene is built, are counted.
    pub fn primitive_count(&self) -> usize {
        self.shapes
            .iter()
            .map(|s| match &s.kind {
                ShapeKind::Sphere { .. } | ShapeKind::Triangle { .. } => 1,
                ShapeKind::Model { mesh, .. } => mesh.as_ref().map_or(0, |m| m.faces.len()),
            })
            .sum()
    }

    /// True when some shape or light has a `<Motion>`.
    pub fn has_dynamic_objects(&self) -> bool {
        self.shapes.iter().any(|s| s.motion.is_some())
            || self.lights.iter().any(|l| l.motion.is_some())
    }
}
