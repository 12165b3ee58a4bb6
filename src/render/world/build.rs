//! Building the render-time scene from a description: the geometry (the costly part,
//! kept when only shading changes, see [`GeometryKey`]) and everything else.

use super::dynamic::{motion_path, swept_bounds, DynamicObject, SweptBoxes};
use super::surfaces::SurfaceBuilder;
use super::{RenderScene, World, MIN_DYNAMIC_FOR_TREE};
use crate::accel::clear_cells::ClearCells;
use crate::accel::light_buffer::MAX_PRIMS_FOR_LIGHT_BUFFER;
use crate::accel::{AccelKind, KdTree, LightBuffer};
use crate::geometry::Aabb;
use crate::render::camera::Camera;
use crate::render::lights::{Light, LightShape};
use crate::sampling::warp::ShutterCurve;
use crate::scene::transform::{compose, scale_of};
use crate::scene::{LightKind, Loc, SceneDesc, ShapeDesc};
use glam::Vec3;
use std::sync::Arc;
use std::time::Instant;

/// How a render departs from its file in ways the format cannot express (the studio's
/// toggles and quick passes; the default changes nothing).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// false: area lights cast one shadow ray to their centre.
    pub soft_shadows: bool,
    /// Cap on every effect's sample count (the studio's quick first frames).
    pub sample_cap: Option<u32>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            soft_shadows: true,
            sample_cap: None,
        }
    }
}

/// What a scene's geometry is built from: the shapes (not where the file writes them), the
/// structure, and the shutter (which objects move, over which interval, and the time
/// still objects are frozen at). Two descriptions with equal keys have the same geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct GeometryKey {
    shapes: Vec<ShapeDesc>,
    accel: AccelKind,
    /// (open, close) of the motion blur, if any.
    shutter: Option<(f32, f32)>,
}

impl GeometryKey {
    pub fn of(desc: &SceneDesc) -> GeometryKey {
        GeometryKey {
            shapes: desc
                .shapes
                .iter()
                .map(|s| ShapeDesc {
                    loc: Loc::default(),
                    ..s.clone()
                })
                .collect(),
            accel: desc.render.accel,
            shutter: desc.render.motion_blur.as_ref().map(|m| (m.open, m.close)),
        }
    }
}

fn cap(samples: u32, cap: Option<u32>) -> u32 {
    match cap {
        Some(c) => samples.min(c.max(1)),
        None => samples,
    }
}

/// The shutter a description renders with: present when motion blur is on and something
/// moves (motion blur of a still scene is the still image: model only that).
fn shutter_of(desc: &SceneDesc) -> Option<ShutterCurve> {
    let m = desc.render.motion_blur.as_ref()?;
    desc.has_dynamic_objects().then_some(ShutterCurve {
        open: m.open,
        close: m.close,
        ramp: m.ramp,
    })
}

/// The scene time of every ray when the shutter is absent.
fn static_time_of(desc: &SceneDesc) -> f32 {
    desc.render.motion_blur.as_ref().map_or(1.0, |m| m.close)
}

impl World {
    /// Builds the geometry of `desc` (the search structures on the current rayon pool).
    pub fn build(desc: &SceneDesc) -> World {
        let t0 = Instant::now();
        let accel = desc.render.accel;
        let shutter = shutter_of(desc);
        let static_time = static_time_of(desc);
        let mut statics = SurfaceBuilder::default();
        let mut dynamic = Vec::new();
        let mut dropped = 0;
        for shape in &desc.shapes {
            let object = compose(&shape.transforms);
            let scale = scale_of(&shape.transforms);
            match (&shape.motion, &shutter) {
                (Some(keys), Some(sh)) => {
                    let path = motion_path(keys);
                    let mut b = SurfaceBuilder::default();
                    b.add_shape(shape, object, scale);
                    let mut local = Aabb::EMPTY;
                    for t in &b.prims.tris {
                        local = local.union(&t.bounds());
                    }
                    for s in &b.prims.spheres {
                        local = local.union(&s.bounds());
                    }
                    let (surfaces, d) = b.finish(accel);
                    dropped += d;
                    if local.is_empty() {
                        continue;
                    }
                    let swept = swept_bounds(&local, &path, sh.open, sh.close);
                    dynamic.push(DynamicObject {
                        surfaces,
                        path,
                        swept,
                    });
                }
                (Some(keys), None) => {
                    let world = motion_path(keys).at(static_time).to_affine() * object;
                    statics.add_shape(shape, world, scale);
                }
                (None, _) => statics.add_shape(shape, object, scale),
            }
        }
        let (surfaces, d) = statics.finish(accel);
        dropped += d;
        let dynamic_tree = (accel != AccelKind::None && dynamic.len() >= MIN_DYNAMIC_FOR_TREE)
            .then(|| KdTree::build(&SweptBoxes(&dynamic)));
        World {
            surfaces,
            dynamic,
            dynamic_tree,
            dropped_triangles: dropped,
            build_s: t0.elapsed().as_secs_f64(),
            key: GeometryKey::of(desc),
        }
    }
}

impl RenderScene {
    /// Builds the render-time scene. Never fails on a parsed description; models and
    /// textures must have been read ([`crate::scene::loader::load_assets`]), or they are
    /// left out.
    pub fn build(desc: &SceneDesc, options: &RenderOptions) -> RenderScene {
        RenderScene::build_reusing(desc, options, None)
    }

    /// [`RenderScene::build`], taking the geometry from `previous` when it was built from
    /// the same [`GeometryKey`] (a shading change or a sample cap rebuilds nothing costly).
    pub fn build_reusing(
        desc: &SceneDesc,
        options: &RenderOptions,
        previous: Option<&Arc<World>>,
    ) -> RenderScene {
        debug_assert!(desc.assets_loaded(), "models and textures are not read");
        let t0 = Instant::now();
        let world = match previous {
            Some(w) if w.key == GeometryKey::of(desc) => Arc::clone(w),
            _ => Arc::new(World::build(desc)),
        };
        let mut settings = desc.render.clone();
        let c = options.sample_cap;
        settings.samples = cap(settings.samples, c);
        if let Some(d) = &mut settings.depth_of_field {
            d.samples = cap(d.samples, c);
        }
        if let Some(m) = &mut settings.motion_blur {
            m.samples = cap(m.samples, c);
        }
        let distributed = desc
            .materials
            .iter()
            .map(|m| [m.reflection.is_distributed(), m.refraction.is_distributed()])
            .collect();
        let mut materials = desc.materials.clone();
        for m in &mut materials {
            m.reflection.samples = cap(m.reflection.samples, c);
            m.refraction.samples = cap(m.refraction.samples, c);
        }
        let shutter = shutter_of(desc);
        let static_time = static_time_of(desc);
        let lights = desc
            .lights
            .iter()
            .map(|l| {
                let object = compose(&l.transforms);
                let scale = scale_of(&l.transforms);
                let path = l.motion.as_deref().map(motion_path);
                let (shape_object, path) = match (path, &shutter) {
                    (Some(p), Some(_)) => (object, Some(p)),
                    (Some(p), None) => (p.at(static_time).to_affine() * object, None),
                    (None, _) => (object, None),
                };
                let shape = match &l.kind {
                    LightKind::Point => {
                        LightShape::Point(shape_object.transform_point3(Vec3::ZERO))
                    }
                    LightKind::Sphere { radius, .. } => LightShape::Sphere {
                        center: shape_object.transform_point3(Vec3::ZERO),
                        radius: radius * scale,
                    },
                    LightKind::Rectangle { vertices, .. } => {
                        let v = vertices.map(|p| shape_object.transform_point3(p));
                        LightShape::Rect {
                            a: v[0],
                            ab: v[1] - v[0],
                            ad: v[3] - v[0],
                        }
                    }
                };
                Light::new(shape, l.color, cap(l.samples(), c), l.integrable(), path)
            })
            .collect::<Vec<Light>>();
        let geom = &world.surfaces.geom;
        let buffered =
            geom.kind() != AccelKind::None && geom.prims.len() <= MAX_PRIMS_FOR_LIGHT_BUFFER;
        let light_buffers = lights
            .iter()
            .map(|l| {
                let one_point = !l.is_area() || !options.soft_shadows;
                (buffered && one_point && l.path.is_none())
                    .then(|| LightBuffer::build(&geom.prims, l.shape.centre()))
                    .flatten()
            })
            .collect();
        // Still area lights in a still scene small enough to decide from boxes.
        let cells = options.soft_shadows && world.dynamic.is_empty() && geom.lists_from_boxes();
        let clear_cells = lights
            .iter()
            .map(|l| {
                let (centre, radius) = l.shape.bounding_ball();
                (cells && l.is_area() && l.path.is_none())
                    .then(|| ClearCells::build(&geom.prims, centre, radius))
                    .flatten()
            })
            .collect();
        RenderScene {
            light_buffers,
            clear_cells,
            world,
            camera: Camera::new(&settings),
            settings,
            materials,
            lights,
            shutter,
            static_time,
            soft_shadows: options.soft_shadows,
            aa_samples: cap(16, c),
            distributed,
            build_s: t0.elapsed().as_secs_f64(),
        }
    }
}
