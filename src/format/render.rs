//! `<Render>`: image size, sampling, camera and the distributed effects.

use super::error::ErrorKind;
use super::materials::rgb;
use super::node::{Node, R};
use super::schema;
use crate::accel::AccelKind;
use crate::sampling::SamplerKind;
use crate::scene::{
    CameraDesc, Color, DepthOfFieldDesc, MotionBlurDesc, RenderSettings, SoftShadowsDesc,
};
use glam::Vec3;

/// `accel`, or the thesis's `kdtree` switch (1: the default structure, 0: none); not both.
fn accel(n: &Node) -> R<AccelKind> {
    match (n.has("accel"), n.opt_flag("kdtree")) {
        (true, Some(_)) => Err(n.error(
            n.attr_pos("kdtree"),
            ErrorKind::Conflict("<Render> takes `accel` or the thesis's `kdtree`, not both".into()),
        )),
        (false, Some(false)) => Ok(AccelKind::None),
        _ => Ok(AccelKind::from_name(n.word("accel")).unwrap_or_default()),
    }
}

pub fn render(n: &Node) -> R<RenderSettings> {
    let sampler = match n.word("sampler") {
        "random" => SamplerKind::Random,
        "sobol" => SamplerKind::Sobol,
        _ => SamplerKind::Stratified,
    };
    let camera = camera(n.child("Camera"), n)?;
    let depth_of_field = n.child("DepthOfField").map(|d| DepthOfFieldDesc {
        distance: d.number("distance"),
        samples: d.whole("samples") as u32,
        fnumber: d.number("fnumber"),
        loc: d.loc(),
    });
    let motion_blur = match n.child("MotionBlur") {
        Some(m) => {
            let (open, close) = (m.number("open"), m.number("close"));
            if !(close > open) {
                let pos = if m.has("close") {
                    m.attr_pos("close")
                } else {
                    m.attr_pos("open")
                };
                return Err(m.error(
                    pos,
                    ErrorKind::Invalid(format!(
                        "<MotionBlur> needs close > open, not open={open} close={close}"
                    )),
                ));
            }
            Some(MotionBlurDesc {
                samples: m.whole("samples") as u32,
                open,
                close,
                ramp: m.number("ramp"),
                fast: m.flag("fast"),
                loc: m.loc(),
            })
        }
        None => None,
    };
    Ok(RenderSettings {
        width: n.whole("width") as u32,
        height: n.whole("height") as u32,
        aa: n.flag("aa"),
        raytrace5d: n.flag("raytrace5d"),
        samples: n.whole("samples") as u32,
        threads: n.whole("threads") as u32,
        depth: n.whole("depth") as u32,
        branching: n.whole("branching") as u32,
        accel: accel(n)?,
        sampler,
        exact_unblocked: n.word("unblocked") == "exact",
        seed: n.whole("seed"),
        camera,
        background: n.child("Background").map_or(Color::ZERO, |b| rgb(&b)),
        depth_of_field,
        motion_blur,
        soft_shadows: n.child("SoftShadows").map(|s| SoftShadowsDesc {
            prediction: s.number("prediction"),
            loc: s.loc(),
        }),
        loc: n.loc(),
    })
}

/// A camera point: its element's coordinates, or the schema's value when it is absent.
fn point(cam: Option<&Node>, name: &str, absent: [f32; 3]) -> Vec3 {
    match cam.and_then(|c| c.child(name)) {
        Some(p) => Vec3::new(p.number("x"), p.number("y"), p.number("z")),
        None => Vec3::from(absent),
    }
}

fn camera(c: Option<Node>, render: &Node) -> R<CameraDesc> {
    let cam = c.as_ref();
    let spec = &schema::CAMERA;
    let d = CameraDesc {
        position: point(cam, "Position", schema::POSITION_ABSENT),
        look_at: point(cam, "LookAt", schema::LOOK_AT_ABSENT),
        up: point(cam, "Up", schema::UP_ABSENT),
        fov: cam.map_or(spec.default_number("fov"), |c| c.number("fov")),
        focal: cam.and_then(|c| c.opt_number("focal")),
        loc: cam.map_or(render.loc(), |c| c.loc()),
    };
    let pos = cam.map_or(render.pos(), |c| c.pos());
    let f = d.look_at - d.position;
    if f.length_squared() == 0.0 || !f.length_squared().is_finite() {
        return Err(render.error(
            pos,
            ErrorKind::Invalid("<Camera> Position and LookAt must differ".into()),
        ));
    }
    let right = f.normalize().cross(d.up);
    if right.length_squared() < 1e-12 || !right.is_finite() {
        return Err(render.error(
            pos,
            ErrorKind::Invalid("<Camera> Up must not be parallel to the view direction".into()),
        ));
    }
    Ok(d)
}
