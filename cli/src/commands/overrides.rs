//! The usual overrides of a render, as pbrt's `--spp` and Mitsuba's `-D`: `--set ATTR=VALUE`
//! for any attribute of `<Render>` or of its children, `--size`, and `--samples`.

use crate::Failure;
use std::path::Path;
use turboray::format::Override;
use turboray::scene::SceneDesc;

/// The scene with `--set` (each `ATTR=VALUE`), `--size` and `--samples` applied, each
/// checked as the file is.
pub fn load(
    scene: &Path,
    set: &[String],
    size_spec: Option<&str>,
    samples_per_pixel: Option<u32>,
) -> Result<SceneDesc, Failure> {
    let mut list = Vec::new();
    for s in set {
        list.push(
            Override::parse(s).ok_or_else(|| {
                Failure::bad_input(format!("--set {s}: use ATTR=VALUE, e.g. aa=1"))
            })?,
        );
    }
    if size_spec.is_none() && samples_per_pixel.is_none() {
        return Ok(turboray::format::load_with(scene, &list)?);
    }
    let first = turboray::format::load_with(scene, &list)?;
    if let Some(s) = size_spec {
        list.extend(size(s, &first)?);
    }
    if let Some(n) = samples_per_pixel {
        list.extend(samples(n, &first)?);
    }
    Ok(turboray::format::load_with(scene, &list)?)
}

/// `WxH`, `Wx` or `xH` (the missing side from the file's aspect), as overrides.
pub fn size(spec: &str, desc: &SceneDesc) -> Result<Vec<Override>, Failure> {
    let bad = || {
        Failure::bad_input(format!(
            "--size {spec}: use WIDTHxHEIGHT, WIDTHx or xHEIGHT"
        ))
    };
    let (w, h) = spec.split_once('x').ok_or_else(bad)?;
    let num = |s: &str| -> Result<Option<u32>, Failure> {
        if s.is_empty() {
            Ok(None)
        } else {
            s.parse().map(Some).map_err(|_| bad())
        }
    };
    let aspect = desc.render.width as f64 / desc.render.height as f64;
    let (w, h) = match (num(w)?, num(h)?) {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, ((w as f64 / aspect).round() as u32).max(1)),
        (None, Some(h)) => (((h as f64 * aspect).round() as u32).max(1), h),
        (None, None) => return Err(bad()),
    };
    Ok(vec![
        Override {
            attr: "width".into(),
            value: w.to_string(),
        },
        Override {
            attr: "height".into(),
            value: h.to_string(),
        },
    ])
}

/// `--samples N`: camera samples per pixel. 5D: the `samples` count. Nested: antialiasing
/// keeps its 4×4 grid (or its single ray), and the lens and time counts are scaled by one
/// factor, keeping their ratio, so that grid × lens × time comes nearest N.
pub fn samples(n: u32, desc: &SceneDesc) -> Result<Vec<Override>, Failure> {
    let r = &desc.render;
    if r.raytrace5d {
        return Ok(vec![Override {
            attr: "samples".into(),
            value: n.to_string(),
        }]);
    }
    let grid = if r.aa { 16 } else { 1 };
    let lens = r.depth_of_field.as_ref().map(|d| d.samples);
    let time = r.motion_blur.as_ref().map(|m| m.samples);
    let per_pixel = n as f64 / grid as f64;
    let set = |attr: &str, v: f64| Override {
        attr: attr.into(),
        value: (v.round().max(1.0) as u32).to_string(),
    };
    let out = match (lens, time) {
        (None, None) => {
            if n != grid {
                return Err(Failure::bad_input(format!(
                    "--samples {n}: this scene casts exactly {grid} camera sample(s) a pixel in nested mode (no depth of field, no motion blur); set raytrace5d=1 for any count"
                )));
            }
            Vec::new()
        }
        (Some(_), None) => vec![set("DepthOfField.samples", per_pixel)],
        (None, Some(_)) => vec![set("MotionBlur.samples", per_pixel)],
        (Some(l), Some(t)) => {
            let f = (per_pixel / (l as f64 * t as f64)).sqrt();
            vec![
                set("DepthOfField.samples", l as f64 * f),
                set("MotionBlur.samples", t as f64 * f),
            ]
        }
    };
    if n < grid {
        return Err(Failure::bad_input(format!(
            "--samples {n}: fewer than the antialiasing grid's {grid}; set aa=0 first"
        )));
    }
    Ok(out)
}
