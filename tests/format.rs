//! The RAY format: every element parses to the right data, sections in any order, the
//! rules beyond the schema's table (malformed XML, names, materials, motion keys, lights,
//! positions); the parser reads no files, the loader does.

#[macro_use]
mod format_support;
use format_support::*;
use glam::Vec3;
use std::path::Path;
use turboray::accel::AccelKind;
use turboray::format::{parse_str, ErrorKind};
use turboray::sampling::SamplerKind;
use turboray::scene::*;

#[test]
fn full_example_parses_every_element() {
    let text = FULL;
    let d = ok(text);
    assert_eq!(d.materials.len(), 3);
    let m = &d.materials[0];
    assert_eq!(m.name, "ball");
    assert_eq!(m.ambient, Vec3::splat(0.2));
    assert_eq!(m.specular, Vec3::splat(0.5));
    assert_eq!(m.exponent, 16.0);
    assert_eq!(m.reflection.samples, 16);
    assert_eq!(m.reflection.dispersion, 0.2);
    assert_eq!(m.reflection.highlight, 9.0);
    assert_eq!(m.refraction.color, Vec3::new(0.3, 0.2, 0.1));
    assert_eq!(m.index, 1.5);
    assert_eq!(m.refraction.samples, 4);
    assert!(
        matches!(m.texture, Some(TextureDesc::Checker { scale, colors }) if scale == 4.0 && colors[1] == Vec3::Z)
    );
    // Defaults of an empty material: black, exponent 32, samples 1, highlight 1, index 1.
    let p = &d.materials[1];
    assert_eq!(p.diffuse, Vec3::ZERO);
    assert_eq!(
        (
            p.exponent,
            p.reflection.samples,
            p.reflection.highlight,
            p.index
        ),
        (32.0, 1, 1.0, 1.0)
    );
    assert_eq!(d.shapes.len(), 4);
    assert!(matches!(d.shapes[0].kind, ShapeKind::Sphere { radius } if radius == 5.3));
    assert_eq!(
        d.shapes[0].transforms,
        vec![
            Transform::Translate(Vec3::new(86.3, 5.0, 9.0)),
            Transform::Scale(2.0)
        ]
    );
    match &d.shapes[1].kind {
        ShapeKind::Triangle { vertices } => {
            assert_eq!(vertices[0].n, Some(Vec3::Z));
            assert_eq!(vertices[0].uv, Some([0.0, 0.0]));
            assert_eq!(vertices[1].n, None);
            assert_eq!(vertices[2].p, Vec3::Y);
        }
        k => panic!("{k:?}"),
    }
    assert_eq!(d.shapes[1].transforms.len(), 3);
    assert_eq!(d.shapes[1].material, 1);
    match &d.shapes[2].kind {
        ShapeKind::Model { file, mesh } => {
            assert_eq!(file.written, "room.obj");
            assert_eq!(file.path, Path::new("room.obj"));
            assert!(mesh.is_none(), "the parser reads no files");
        }
        k => panic!("{k:?}"),
    }
    assert!(
        matches!(&d.materials[2].texture, Some(TextureDesc::Image { file, image: None }) if file.written == "felt.png")
    );
    assert!(!d.assets_loaded());
    let keys = d.shapes[3].motion.as_ref().unwrap();
    assert_eq!(keys.len(), 3);
    assert_eq!(keys[2].transforms[1], Transform::RotateY(40.0));
    assert_eq!(d.lights.len(), 3);
    assert_eq!(d.lights[0].kind, LightKind::Point);
    assert!(matches!(d.lights[1].kind, LightKind::Sphere { radius, samples: 32 } if radius == 5.0));
    assert_eq!(d.lights[1].color, Vec3::splat(2.0));
    assert!(matches!(
        d.lights[2].kind,
        LightKind::Rectangle { samples: 8, .. }
    ));
    let r = &d.render;
    assert_eq!(
        (r.width, r.height, r.aa, r.raytrace5d, r.samples, r.threads),
        (800, 600, true, true, 64, 2)
    );
    assert_eq!(
        (r.depth, r.branching, r.accel, r.sampler, r.seed),
        (4, 2, AccelKind::None, SamplerKind::Sobol, 42)
    );
    assert_eq!(r.camera.fov, 45.0);
    assert_eq!(r.camera.focal, Some(5.0));
    assert_eq!(r.camera.position, Vec3::new(0.0, 40.0, -120.0));
    assert_eq!(r.background, Vec3::new(0.1, 0.2, 0.3));
    let dof = r.depth_of_field.as_ref().unwrap();
    assert_eq!((dof.distance, dof.samples, dof.fnumber), (50.0, 32, 11.0));
    let mb = r.motion_blur.as_ref().unwrap();
    assert_eq!(
        (mb.samples, mb.open, mb.close, mb.ramp, mb.fast),
        (64, 0.1, 0.9, 0.25, true)
    );
    assert_eq!(r.soft_shadows.as_ref().unwrap().prediction, 0.5);
}

#[test]
fn render_defaults_follow_the_format_page() {
    let d = ok(&doc(
        "",
        r#"<Render width="8" height="6"><DepthOfField distance="5" fnumber="2"/><MotionBlur/></Render>"#,
    ));
    let r = &d.render;
    assert_eq!(
        (
            r.aa,
            r.raytrace5d,
            r.samples,
            r.threads,
            r.depth,
            r.branching
        ),
        (false, false, 16, 0, 5, 1)
    );
    assert_eq!(
        (r.accel, r.sampler, r.seed),
        (AccelKind::Bvh, SamplerKind::Stratified, 0)
    );
    assert_eq!(r.camera.position, Vec3::ZERO);
    assert_eq!(r.camera.look_at, Vec3::Z);
    assert_eq!(r.camera.up, Vec3::Y);
    assert_eq!(r.camera.fov, 60.0);
    assert!((r.camera.focal_length() - 1.8 / 30f32.to_radians().tan()).abs() < 1e-6);
    assert_eq!(r.background, Vec3::ZERO);
    assert_eq!(r.depth_of_field.as_ref().unwrap().samples, 16);
    let mb = r.motion_blur.as_ref().unwrap();
    assert_eq!(
        (mb.samples, mb.open, mb.close, mb.ramp, mb.fast),
        (16, 0.0, 1.0, 0.0, false)
    );
    assert!(r.soft_shadows.is_none());
}

#[test]
fn sections_in_any_order() {
    let t = format!("<TurboRAY>{RENDER}<Scene/>{MATS}</TurboRAY>");
    assert_eq!(ok(&t).render.width, 8);
}

// ---- rules beyond the table ------------------------------------------------------------

#[test]
fn malformed_xml_is_refused_with_position() {
    refused!("<TurboRAY>\n  <Scene>\n</TurboRAY>", (3, 1), ErrorKind::Xml(m) if m.contains("malformed XML"));
    refused!("<TurboRAY>\n  <Materials>\n", (2, 3), ErrorKind::Xml(m) if m.contains("never closed"));
    refused!("<TurboRAY a=\"1\" a=\"2\"/>", (1, 1), ErrorKind::Xml(_));
    refused!("", (1, 1), ErrorKind::Xml(m) if m.contains("empty"));
    refused!(
        "<TurboRay/>",
        (1, 1),
        ErrorKind::WrongRoot { close: true, .. }
    );
    refused!(doc("hello", RENDER), (4, 1), ErrorKind::Xml(m) if m.contains("unexpected text"));
    refused!("<!DOCTYPE x [<!ENTITY a \"b\">]><TurboRAY/>", (1, 1), ErrorKind::Xml(m) if m.contains("DOCTYPE"));
    refused!(
        doc(r#"<Sphere radius="1" material="&foo;"/>"#, RENDER),
        (4, 20),
        ErrorKind::Xml(_)
    );
}

#[test]
fn messages_name_the_nearest_valid_name() {
    let e = refused!(
        doc(r#"<Sphree radius="1" material="m"/>"#, RENDER),
        (4, 1),
        ErrorKind::UnknownElement { .. }
    );
    assert_eq!(
        e.message(),
        "unknown element <Sphree> in <Scene> (did you mean <Sphere>?)"
    );
    let e = refused!(
        doc(r#"<Sphere radiuss="1" material="m"/>"#, RENDER),
        (4, 9),
        ErrorKind::UnknownAttribute { .. }
    );
    assert_eq!(
        e.message(),
        "unknown attribute `radiuss` on <Sphere> (did you mean `radius`?)"
    );
    let e = refused!(
        doc("", r#"<Render width="8" height="6" sampler="sobl"/>"#),
        (6, 30),
        ErrorKind::UnknownChoice { .. }
    );
    assert!(e.message().contains("(did you mean `sobol`?)"), "{e}");
    let e = refused!(
        doc("<PointLight/>", RENDER),
        (4, 1),
        ErrorKind::MissingChild { .. }
    );
    assert_eq!(e.message(), "<PointLight> is missing its <Color>");
    let no_scene = format!("<TurboRAY>{MATS}{RENDER}</TurboRAY>");
    let e = refused!(no_scene, (1, 1), ErrorKind::MissingChild { .. });
    assert_eq!(e.message(), "<TurboRAY> is missing its <Scene> section");
    let three = doc(
        r#"<Triangle material="m"><Vertex x="0" y="0" z="0"/></Triangle>"#,
        RENDER,
    );
    let e = refused!(three, (4, 1), ErrorKind::WrongCount { found: 1, .. });
    assert_eq!(
        e.message(),
        "<Triangle> needs exactly three <Vertex> elements, found 1"
    );
}

#[test]
fn undefined_and_duplicate_materials() {
    let e = refused!(doc(r#"<Sphere radius="1" material="mm"/>"#, RENDER), (4, 20), ErrorKind::UndefinedMaterial { name, nearest: Some(n) } if name == "mm" && n == "m");
    assert_eq!(e.message(), "undefined material `mm` (did you mean `m`?)");
    let t = "<TurboRAY>\n<Materials>\n<Material name=\"a\"/>\n<Material name=\"a\"/>\n</Materials><Scene/><Render width=\"1\" height=\"1\"/></TurboRAY>";
    refused!(t, (4, 11), ErrorKind::DuplicateMaterial { name, first: (3, 1) } if name == "a");
}

#[test]
fn the_parser_reads_no_files_and_the_loader_names_a_bad_one() {
    let model = doc(r#"<Model file="nope.obj" material="m"/>"#, RENDER);
    assert!(parse_str(Path::new("t.ray"), &model).is_ok());
    let e = refused!(model, (4, 8), ErrorKind::Model { file, reason } if file == "nope.obj" && reason.starts_with("cannot read"));
    assert!(
        e.message().starts_with("model `nope.obj`: cannot read"),
        "{e}"
    );
    let t = "<TurboRAY><Materials><Material name=\"t\"><Texture file=\"nope.png\"/></Material></Materials><Scene/><Render width=\"1\" height=\"1\"/></TurboRAY>";
    refused!(t, (1, 50), ErrorKind::Texture { file, .. } if file == "nope.png");
    // A directory is not a model.
    refused!(doc(r#"<Model file="." material="m"/>"#, RENDER), (4, 8), ErrorKind::Model { reason, .. } if reason.contains("is a directory"));
}

#[test]
fn the_loader_reads_a_file_used_twice_once() {
    let dir = std::env::temp_dir().join(format!("turboray-format-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("t.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let t = doc(
        r#"<Model file="t.obj" material="m"/><Model file="t.obj" material="m"/>"#,
        RENDER,
    );
    let d = turboray::format::load_str(&dir.join("s.ray"), &t).unwrap();
    assert!(d.assets_loaded());
    let meshes: Vec<_> = d
        .shapes
        .iter()
        .map(|s| match &s.kind {
            ShapeKind::Model { mesh: Some(m), .. } => m.clone(),
            k => panic!("{k:?}"),
        })
        .collect();
    assert!(std::sync::Arc::ptr_eq(&meshes[0], &meshes[1]));
    assert_eq!(d.referenced_files(), vec![dir.join("t.obj")]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_cache_reads_again_only_the_files_whose_contents_changed() {
    use std::sync::Arc;
    use turboray::format::{load, load_cached};
    use turboray::scene::loader::AssetCache;
    let dir = std::env::temp_dir().join(format!("turboray-cache-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (obj, scene) = (dir.join("t.obj"), dir.join("s.ray"));
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    image::RgbImage::from_pixel(2, 2, image::Rgb([10, 20, 30]))
        .save(dir.join("t.png"))
        .unwrap();
    let with_model = format!(
        r#"<TurboRAY><Materials><Material name="m"><Texture file="t.png"/></Material></Materials>
<Scene><Model file="t.obj" material="m"/></Scene>{RENDER}</TurboRAY>"#
    );
    let without_model = with_model.replace(r#"<Model file="t.obj" material="m"/>"#, "");
    std::fs::write(&scene, &with_model).unwrap();
    let parts = |d: &SceneDesc| {
        let mesh = match &d.shapes[0].kind {
            ShapeKind::Model { mesh: Some(m), .. } => m.clone(),
            k => panic!("{k:?}"),
        };
        match &d.materials[0].texture {
            Some(TextureDesc::Image { image: Some(i), .. }) => (mesh, i.clone()),
            t => panic!("{t:?}"),
        }
    };
    let mut cache = AssetCache::default();
    let (m1, t1) = parts(&load_cached(&scene, &mut cache).unwrap());
    let (m2, t2) = parts(&load_cached(&scene, &mut cache).unwrap());
    assert!(Arc::ptr_eq(&m1, &m2) && Arc::ptr_eq(&t1, &t2));
    // Without the cache every load reads the files again.
    let (m3, t3) = parts(&load(&scene).unwrap());
    assert!(!Arc::ptr_eq(&m1, &m3) && !Arc::ptr_eq(&t1, &t3));
    assert_eq!((&*m1, &*t1), (&*m3, &*t3));
    // New contents of the same length (as a quick save can leave the time too) are read.
    std::fs::write(&obj, "v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let (m4, t4) = parts(&load_cached(&scene, &mut cache).unwrap());
    assert_eq!(m4.positions[1], Vec3::new(2.0, 0.0, 0.0));
    assert!(Arc::ptr_eq(&t1, &t4));
    // A file the scene stopped using is dropped from the cache.
    std::fs::write(&scene, &without_model).unwrap();
    load_cached(&scene, &mut cache).unwrap();
    std::fs::write(&scene, &with_model).unwrap();
    let (m5, _) = parts(&load_cached(&scene, &mut cache).unwrap());
    assert!(!Arc::ptr_eq(&m4, &m5));
    assert_eq!(*m4, *m5);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn motion_keys_must_increase_and_be_rigid() {
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion>\n<Key time=\"0.5\"/>\n<Key time=\"0.5\"/></Motion></Sphere>",
        RENDER,
    );
    refused!(t, (6, 6), ErrorKind::KeysOutOfOrder { time, previous } if *time == 0.5 && *previous == 0.5);
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion><Key time=\"0\"/>\n<Key time=\"1\"><Scale s=\"2\"/></Key></Motion></Sphere>",
        RENDER,
    );
    let e = refused!(t, (5, 15), ErrorKind::ForbiddenElement { name, .. } if name == "Scale");
    assert!(e.message().contains("rigid"), "{e}");
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion><Key time=\"0\"/></Motion></Sphere>",
        RENDER,
    );
    let e = refused!(t, (4, 33), ErrorKind::WrongCount { found: 1, .. });
    assert!(e.message().contains("two or more"), "{e}");
}

#[test]
fn rectangle_light_must_be_a_parallelogram() {
    let bad = r#"<RectangleLight>
      <Vertex x="0" y="0" z="0"/> <Vertex x="1" y="0" z="0"/>
      <Vertex x="1" y="0" z="1.1"/> <Vertex x="0" y="0" z="1"/>
      <Color r="1" g="1" b="1"/></RectangleLight>"#;
    refused!(doc(bad, RENDER), (4, 1), ErrorKind::NotParallelogram(_));
    let good = bad.replace("1.1", "1.00001");
    assert_eq!(ok(&doc(&good, RENDER)).lights.len(), 1);
    let flat = bad
        .replace(r#"z="1.1""#, r#"z="0""#)
        .replace(r#"x="0" y="0" z="1""#, r#"x="0" y="0" z="0""#);
    refused!(doc(&flat, RENDER), (4, 1), ErrorKind::NotParallelogram(m) if m.contains("no area"));
}

#[test]
fn cross_attribute_rules() {
    let cam = doc(
        "",
        r#"<Render width="8" height="6"><Camera><Position x="1" y="1" z="1"/><LookAt x="1" y="1" z="1"/></Camera></Render>"#,
    );
    refused!(cam, (6, 30), ErrorKind::Invalid(m) if m.contains("must differ"));
    let cam = doc(
        "",
        r#"<Render width="8" height="6"><Camera><LookAt x="0" y="5" z="0"/></Camera></Render>"#,
    );
    refused!(cam, (6, 30), ErrorKind::Invalid(m) if m.contains("parallel"));
    let mb = doc(
        "",
        r#"<Render width="8" height="6"><MotionBlur open="1" close="1"/></Render>"#,
    );
    refused!(mb, (6, 51), ErrorKind::Invalid(m) if m.contains("close > open"));
    let both = "<TurboRAY><Materials><Material name=\"t\"><Texture file=\"a.png\"/><Checker><Color r=\"1\" g=\"1\" b=\"1\"/><Color r=\"0\" g=\"0\" b=\"0\"/></Checker></Material></Materials><Scene/><Render width=\"1\" height=\"1\"/></TurboRAY>";
    refused!(both, (1, 64), ErrorKind::Conflict(_));
    let half_normal = doc(
        r#"<Triangle material="m"><Vertex x="0" y="0" z="0" nx="1"/><Vertex x="1" y="0" z="0"/><Vertex x="0" y="1" z="0"/></Triangle>"#,
        RENDER,
    );
    refused!(half_normal, (4, 24), ErrorKind::MissingAttribute { attr, .. } if attr == "ny");
    let zero_normal = doc(
        r#"<Triangle material="m"><Vertex x="0" y="0" z="0" nx="0" ny="0" nz="0"/><Vertex x="1" y="0" z="0"/><Vertex x="0" y="1" z="0"/></Triangle>"#,
        RENDER,
    );
    refused!(zero_normal, (4, 50), ErrorKind::Invalid(m) if m.contains("normal"));
    let half_uv = doc(
        r#"<Triangle material="m"><Vertex x="0" y="0" z="0" v="1"/><Vertex x="1" y="0" z="0"/><Vertex x="0" y="1" z="0"/></Triangle>"#,
        RENDER,
    );
    refused!(half_uv, (4, 24), ErrorKind::MissingAttribute { attr, .. } if attr == "u");
}

#[test]
fn accel_and_the_theses_kdtree_switch() {
    let r = |attrs: &str| {
        ok(&doc(
            "",
            &format!(r#"<Render width="8" height="6" {attrs}/>"#),
        ))
        .render
    };
    assert_eq!(r("").accel, AccelKind::Bvh);
    assert_eq!(r(r#"accel="kdtree""#).accel, AccelKind::KdTree);
    assert_eq!(r(r#"accel="none""#).accel, AccelKind::None);
    assert_eq!(r(r#"kdtree="1""#).accel, AccelKind::Bvh);
    assert_eq!(r(r#"kdtree="0""#).accel, AccelKind::None);
    let both = doc(
        "",
        r#"<Render width="8" height="6" accel="bvh" kdtree="1"/>"#,
    );
    refused!(both, (6, 42), ErrorKind::Conflict(m) if m.contains("not both"));
}

#[test]
fn predefined_entities_and_comments_are_fine() {
    let t = format!(
        "<TurboRAY><!-- c --><Materials><Material name=\"a&amp;b\"/></Materials><Scene><Sphere radius=\"1\" material=\"a&amp;b\"/></Scene>{RENDER}</TurboRAY>"
    );
    assert_eq!(ok(&t).materials[0].name, "a&b");
}

#[test]
fn invalid_utf8_names_its_position() {
    let mut bytes = b"<TurboRAY>\n<Materials>\xff".to_vec();
    bytes.extend_from_slice(b"</Materials></TurboRAY>");
    let e = turboray::format::parse_bytes(Path::new("t.ray"), bytes).unwrap_err();
    assert_eq!(e.line_col(), Some((2, 12)));
    assert_eq!(e.kind(), &ErrorKind::InvalidUtf8);
}

#[test]
fn columns_count_characters_not_bytes() {
    let t = format!("<TurboRAY>\n<!-- é --> <Bad/>{MATS}<Scene/>{RENDER}</TurboRAY>");
    refused!(t, (2, 12), ErrorKind::UnknownElement { name, .. } if name == "Bad");
}
