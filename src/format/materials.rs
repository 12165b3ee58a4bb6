//! `<Materials>`: named materials with their colours, lobes and textures.

use super::error::ErrorKind;
use super::node::{Node, R};
use super::schema;
use crate::scene::{Color, FileRef, Lobe, MaterialDesc, TextureDesc};
use glam::Vec3;
use std::path::Path;

/// r, g, b of a colour element (validated: finite, not negative).
pub fn rgb(n: &Node) -> Color {
    Vec3::new(n.number("r"), n.number("g"), n.number("b"))
}

/// A `file` attribute resolved against the RAY file's folder.
pub fn file_ref(n: &Node, base: &Path) -> FileRef {
    let written = n.word("file").to_string();
    let p = Path::new(&written);
    let path = if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    };
    let (line, col) = n.src.line_col(n.attr_pos("file"));
    FileRef {
        path,
        written,
        loc: crate::scene::Loc { line, col },
    }
}

pub fn materials(section: &Node, base: &Path) -> R<Vec<MaterialDesc>> {
    let mut out: Vec<MaterialDesc> = Vec::new();
    for m in section.children_named("Material") {
        let mat = material(&m, base)?;
        if let Some(prev) = out.iter().find(|p| p.name == mat.name) {
            return Err(m.error(
                m.attr_pos("name"),
                ErrorKind::DuplicateMaterial {
                    name: mat.name,
                    first: (prev.loc.line, prev.loc.col),
                },
            ));
        }
        out.push(mat);
    }
    Ok(out)
}

/// A reflection or refraction lobe; an absent element is a black lobe with the defaults.
fn lobe(n: Option<Node>, spec: &schema::ElementSpec) -> Lobe {
    match n {
        Some(n) => Lobe {
            color: rgb(&n),
            samples: n.whole("samples") as u32,
            dispersion: n.number("dispersion"),
            highlight: n.number("highlight"),
        },
        None => Lobe {
            color: Color::ZERO,
            samples: spec.default_whole("samples") as u32,
            dispersion: spec.default_number("dispersion"),
            highlight: spec.default_number("highlight"),
        },
    }
}

fn material(m: &Node, base: &Path) -> R<MaterialDesc> {
    let colour = |name: &str| m.child(name).map_or(Color::ZERO, |c| rgb(&c));
    let specular = m.child("Specular");
    let refraction = m.child("Refraction");
    let texture = match (m.child("Texture"), m.child("Checker")) {
        (Some(t), Some(c)) => {
            let second = if t.pos() > c.pos() { t } else { c };
            return Err(m.error(
                second.pos(),
                ErrorKind::Conflict(
                    "a material may have a <Texture> or a <Checker>, not both".into(),
                ),
            ));
        }
        (Some(t), None) => Some(TextureDesc::Image {
            file: file_ref(&t, base),
            image: None,
        }),
        (None, Some(c)) => {
            let mut colours = c.children_named("Color");
            let (a, b) = (colours.next(), colours.next());
            Some(TextureDesc::Checker {
                scale: c.number("scale"),
                colors: [a, b].map(|n| n.map_or(Color::ZERO, |n| rgb(&n))),
            })
        }
        (None, None) => None,
    };
    Ok(MaterialDesc {
        name: m.word("name").to_string(),
        ambient: colour("Ambient"),
        diffuse: colour("Diffuse"),
        specular: colour("Specular"),
        exponent: specular.map_or(schema::SPECULAR.default_number("exponent"), |s| {
            s.number("exponent")
        }),
        reflection: lobe(m.child("Reflection"), &schema::REFLECTION),
        refraction: lobe(refraction, &schema::REFRACTION),
        index: refraction.map_or(schema::REFRACTION.default_number("index"), |r| {
            r.number("index")
        }),
        texture,
        loc: m.loc(),
    })
}
