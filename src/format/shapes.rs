//! `<Scene>`: shapes and lights with their transforms and motion keys.

use super::error::ErrorKind;
use super::materials::{file_ref, rgb};
use super::node::{nearest, Node, R};
use crate::scene::transform::Transform;
use crate::scene::{LightDesc, LightKind, MotionKey, ShapeDesc, ShapeKind, VertexDesc};
use glam::Vec3;
use std::collections::HashMap;
use std::path::Path;

/// Names of the defined materials and their indices.
pub struct MaterialIndex<'m> {
    pub index: HashMap<&'m str, usize>,
    pub names: Vec<&'m str>,
}

pub fn scene(
    section: &Node,
    materials: &MaterialIndex,
    base: &Path,
) -> R<(Vec<ShapeDesc>, Vec<LightDesc>)> {
    let mut shapes = Vec::new();
    let mut lights = Vec::new();
    for c in section.children() {
        match c.name() {
            "Sphere" | "Triangle" | "Model" => shapes.push(shape(&c, materials, base)?),
            _ => lights.push(light(&c)?),
        }
    }
    Ok((shapes, lights))
}

fn material_ref(n: &Node, materials: &MaterialIndex) -> R<usize> {
    let name = n.word("material");
    materials.index.get(name).copied().ok_or_else(|| {
        n.error(
            n.attr_pos("material"),
            ErrorKind::UndefinedMaterial {
                name: name.to_string(),
                nearest: nearest(name, materials.names.iter().copied()),
            },
        )
    })
}

fn xyz(n: &Node) -> Vec3 {
    Vec3::new(n.number("x"), n.number("y"), n.number("z"))
}

fn vertex(n: &Node) -> R<VertexDesc> {
    let p = xyz(n);
    let has = |names: &[&str]| names.iter().map(|k| n.has(k)).collect::<Vec<_>>();
    let all_or_none = |names: &[&str]| -> R<bool> {
        let h = has(names);
        if h.iter().all(|&x| x) {
            return Ok(true);
        }
        match names.iter().zip(&h).find(|(_, &x)| !x) {
            Some((missing, _)) if h.iter().any(|&x| x) => Err(n.error(
                n.pos(),
                ErrorKind::MissingAttribute {
                    element: n.name().to_string(),
                    attr: missing.to_string(),
                },
            )),
            _ => Ok(false),
        }
    };
    let n_vec = if n.spec.attr("nx").is_some() && all_or_none(&["nx", "ny", "nz"])? {
        let v = Vec3::new(n.number("nx"), n.number("ny"), n.number("nz"));
        if v.length_squared() == 0.0 || !v.length_squared().is_finite() {
            return Err(n.error(
                n.attr_pos("nx"),
                ErrorKind::Invalid("a vertex normal must have a finite, non-zero length".into()),
            ));
        }
        Some(v.normalize())
    } else {
        None
    };
    let uv = if n.spec.attr("u").is_some() && all_or_none(&["u", "v"])? {
        Some([n.number("u"), n.number("v")])
    } else {
        None
    };
    Ok(VertexDesc { p, n: n_vec, uv })
}

fn shape(n: &Node, materials: &MaterialIndex, base: &Path) -> R<ShapeDesc> {
    let kind = match n.name() {
        "Sphere" => ShapeKind::Sphere {
            radius: n.number("radius"),
        },
        "Triangle" => {
            let mut v = [VertexDesc {
                p: Vec3::ZERO,
                n: None,
                uv: None,
            }; 3];
            for (k, ve) in n.children_named("Vertex").enumerate() {
                v[k] = vertex(&ve)?;
            }
            ShapeKind::Triangle { vertices: v }
        }
        _ => ShapeKind::Model {
            file: file_ref(n, base),
            mesh: None,
        },
    };
    let material = material_ref(n, materials)?;
    let (transforms, motion) = placement(n)?;
    Ok(ShapeDesc {
        kind,
        material,
        transforms,
        motion,
        loc: n.loc(),
    })
}

fn light(n: &Node) -> R<LightDesc> {
    let kind = match n.name() {
        "PointLight" => LightKind::Point,
        "SphereLight" => LightKind::Sphere {
            radius: n.number("radius"),
            samples: n.whole("samples") as u32,
        },
        _ => {
            let mut v = [Vec3::ZERO; 4];
            for (k, ve) in n.children_named("Vertex").enumerate() {
                v[k] = xyz(&ve);
            }
            check_parallelogram(&v)
                .map_err(|m| n.error(n.pos(), ErrorKind::NotParallelogram(m)))?;
            LightKind::Rectangle {
                vertices: v,
                samples: n.whole("samples") as u32,
            }
        }
    };
    let color = n.child("Color").map_or(Vec3::ZERO, |c| rgb(&c));
    let (transforms, motion) = placement(n)?;
    Ok(LightDesc {
        kind,
        color,
        transforms,
        motion,
        loc: n.loc(),
    })
}

fn transform(n: &Node) -> Option<Transform> {
    Some(match n.name() {
        "Translate" => Transform::Translate(xyz(n)),
        "RotateX" => Transform::RotateX(n.number("angle")),
        "RotateY" => Transform::RotateY(n.number("angle")),
        "RotateZ" => Transform::RotateZ(n.number("angle")),
        "Scale" => Transform::Scale(n.number("s")),
        _ => return None,
    })
}

/// Transforms and the optional Motion of a shape or light, in document order.
fn placement(n: &Node) -> R<(Vec<Transform>, Option<Vec<MotionKey>>)> {
    let transforms = n.children().filter_map(|c| transform(&c)).collect();
    let motion = match n.child("Motion") {
        Some(m) => Some(motion(&m)?),
        None => None,
    };
    Ok((transforms, motion))
}

fn motion(m: &Node) -> R<Vec<MotionKey>> {
    let mut keys: Vec<MotionKey> = Vec::new();
    for k in m.children_named("Key") {
        let time = k.number("time");
        if let Some(prev) = keys.last() {
            if !(time > prev.time) {
                return Err(k.error(
                    k.attr_pos("time"),
                    ErrorKind::KeysOutOfOrder {
                        time,
                        previous: prev.time,
                    },
                ));
            }
        }
        let transforms = k.children().filter_map(|c| transform(&c)).collect();
        keys.push(MotionKey { time, transforms });
    }
    Ok(keys)
}

/// C must equal B + D − A within 1e-4 of the rectangle's size, and the sides must span an area.
pub fn check_parallelogram(v: &[Vec3; 4]) -> Result<(), String> {
    let [a, b, c, d] = v.map(|p| p.as_dvec3());
    let size = (b - a).length().max((d - a).length());
    let area = (b - a).cross(d - a).length();
    if !(size > 0.0) || !(area > 0.0) || !area.is_finite() {
        return Err("its sides A→B and A→D span no area".into());
    }
    let off = (c - (b + d - a)).length();
    if off > 1e-4 * size {
        return Err(format!(
            "C is {off:.6} away from B + D − A (allowed {:.6})",
            1e-4 * size
        ));
    }
    Ok(())
}
