//! The RAY format: every element parses to the right data, every error kind is refused
//! with the right line and column.

use glam::Vec3;
use std::path::Path;
use turboray::format::{parse_str, LoadError};
use turboray::sampling::SamplerKind;
use turboray::scene::*;

const MATS: &str =
    r#"<Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>"#;

fn doc(scene: &str, render: &str) -> String {
    format!("<TurboRAY>\n{MATS}\n<Scene>\n{scene}\n</Scene>\n{render}\n</TurboRAY>\n")
}

fn ok(text: &str) -> SceneDesc {
    parse_str(Path::new("t.ray"), text).unwrap_or_else(|e| panic!("{e}"))
}

fn err(text: &str) -> LoadError {
    parse_str(Path::new("t.ray"), text).expect_err("should be refused")
}

/// The error must be at (line, col) and mention `needle`.
fn assert_err(text: &str, line: usize, col: usize, needle: &str) {
    let e = err(text);
    assert_eq!(e.line_col(), Some((line, col)), "{e}");
    assert!(e.message().contains(needle), "`{needle}` not in: {e}");
    assert!(
        e.to_string().starts_with(&format!("t.ray:{line}:{col}: ")),
        "{e}"
    );
}

const RENDER: &str = r#"<Render width="8" height="6"/>"#;

#[test]
fn full_example_parses_every_element() {
    let text = r#"<?xml version="1.0"?>
<TurboRAY>
  <Materials>
    <Material name="ball">
      <Ambient  r="0.2" g="0.2" b="0.2"/>
      <Diffuse  r="0.6" g="0.6" b="0.6"/>
      <Specular r="0.5" g="0.5" b="0.5" exponent="16"/>
      <Reflection r="0.1" g="0.1" b="0.1" samples="16" dispersion="0.2" highlight="9"/>
      <Refraction r="0.3" g="0.2" b="0.1" index="1.5" samples="4" dispersion="0.1" highlight="2"/>
      <Checker scale="4"><Color r="1" g="0" b="0"/><Color r="0" g="0" b="1"/></Checker>
    </Material>
    <Material name="plain"/>
  </Materials>
  <Scene>
    <Sphere radius="5.3" material="ball"> <Translate x="86.3" y="5" z="9"/> <Scale s="2"/> </Sphere>
    <Triangle material="plain">
      <Vertex x="0" y="0" z="0"  nx="0" ny="0" nz="2"  u="0" v="0"/>
      <Vertex x="1" y="0" z="0"/>
      <Vertex x="0" y="1" z="0"/>
      <RotateX angle="10"/> <RotateY angle="20"/> <RotateZ angle="30"/>
    </Triangle>
    <PointLight> <Color r="1" g="1" b="1"/> <Translate x="0" y="50" z="0"/> </PointLight>
    <SphereLight radius="5" samples="32"> <Color r="2" g="2" b="2"/> <Translate x="1" y="2" z="3"/> </SphereLight>
    <RectangleLight samples="8">
      <Vertex x="-10" y="100" z="-10"/> <Vertex x="10" y="100" z="-10"/>
      <Vertex x="10"  y="100" z="10"/>  <Vertex x="-10" y="100" z="10"/>
      <Color r="1" g="1" b="1"/>
    </RectangleLight>
    <Sphere radius="2.85" material="ball">
      <Motion>
        <Key time="0.0"> <Translate x="0"  y="2.85" z="0"/> </Key>
        <Key time="0.4"> <Translate x="20" y="2.85" z="0"/> </Key>
        <Key time="1.0"> <Translate x="26" y="2.85" z="9"/> <RotateY angle="40"/> </Key>
      </Motion>
    </Sphere>
  </Scene>
  <Render width="800" height="600" aa="1" raytrace5d="1" samples="64" threads="2"
          depth="4" branching="2" kdtree="0" sampler="sobol" seed="42">
    <Camera fov="45" focal="5">
      <Position x="0" y="40" z="-120"/> <LookAt x="0" y="0" z="0"/> <Up x="0" y="1" z="0"/>
    </Camera>
    <Background r="0.1" g="0.2" b="0.3"/>
    <DepthOfField distance="50" samples="32" fnumber="11"/>
    <MotionBlur samples="64" open="0.1" close="0.9" ramp="0.25" fast="1"/>
    <SoftShadows prediction="0.5"/>
  </Render>
</TurboRAY>"#;
    let d = ok(text);
    assert_eq!(d.materials.len(), 2);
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
    assert_eq!(d.shapes.len(), 3);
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
    let keys = d.shapes[2].motion.as_ref().unwrap();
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
        (r.depth, r.branching, r.kdtree, r.sampler, r.seed),
        (4, 2, false, SamplerKind::Sobol, 42)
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
        (r.kdtree, r.sampler, r.seed),
        (true, SamplerKind::Stratified, 0)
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

#[test]
fn malformed_xml_is_refused_with_position() {
    assert_err("<TurboRAY>\n  <Scene>\n</TurboRAY>", 3, 1, "malformed XML");
    assert_err("<TurboRAY>\n  <Materials>\n", 2, 3, "never closed");
    assert_err("<TurboRAY a=\"1\" a=\"2\"/>", 1, 1, "malformed XML");
    assert_err("", 1, 1, "empty");
}

#[test]
fn unknown_element_names_the_nearest() {
    let t = doc(r#"<Sphree radius="1" material="m"/>"#, RENDER);
    assert_err(
        &t,
        4,
        1,
        "unknown element <Sphree> in <Scene> (did you mean <Sphere>?)",
    );
    let t = doc("", r#"<Render width="8" height="6"><Camra/></Render>"#);
    assert_err(&t, 6, 30, "did you mean <Camera>?");
    assert_err("<TurboRay/>", 1, 1, "did you mean <TurboRAY>?");
}

#[test]
fn unknown_attribute_names_the_nearest() {
    let t = doc(r#"<Sphere radiuss="1" material="m"/>"#, RENDER);
    assert_err(
        &t,
        4,
        9,
        "unknown attribute `radiuss` on <Sphere> (did you mean `radius`?)",
    );
    let t = doc("", r#"<Render width="8" heigth="6"/>"#);
    assert_err(&t, 6, 19, "did you mean `height`?");
}

#[test]
fn missing_required_attribute() {
    let t = doc(r#"<Sphere material="m"/>"#, RENDER);
    assert_err(&t, 4, 1, "missing the required attribute `radius`");
    let t = doc("", r#"<Render height="6"/>"#);
    assert_err(&t, 6, 1, "`width`");
    let t = doc(
        "",
        r#"<Render width="8" height="6"><DepthOfField distance="5"/></Render>"#,
    );
    assert_err(&t, 6, 30, "`fnumber`");
    let t = doc(
        "",
        r#"<Render width="8" height="6"><SoftShadows/></Render>"#,
    );
    assert_err(&t, 6, 30, "`prediction`");
}

#[test]
fn values_must_be_finite_numbers() {
    for bad in ["nan", "inf", "-inf", "1e999", "abc", "", "infinity", "NaN"] {
        let t = doc(&format!(r#"<Sphere radius="{bad}" material="m"/>"#), RENDER);
        assert_err(&t, 4, 9, "must be a finite number");
    }
}

#[test]
fn values_out_of_range() {
    let cases = [
        (r#"<Sphere radius="-1" material="m"/>"#, "`radius`"),
        (r#"<Sphere radius="0" material="m"/>"#, "`radius`"),
        (
            r#"<SphereLight radius="1" samples="0"><Color r="1" g="1" b="1"/></SphereLight>"#,
            "between 1 and 65536",
        ),
        (
            r#"<SphereLight radius="1" samples="65537"><Color r="1" g="1" b="1"/></SphereLight>"#,
            "between 1 and 65536",
        ),
        (
            r#"<SphereLight radius="1" samples="2.5"><Color r="1" g="1" b="1"/></SphereLight>"#,
            "whole number",
        ),
    ];
    for (shape, needle) in cases {
        let e = err(&doc(shape, RENDER));
        assert_eq!(e.line_col().unwrap().0, 4, "{e}");
        assert!(e.message().contains(needle), "{e}");
    }
    let renders = [
        (r#"<Render width="0" height="6"/>"#, "`width`"),
        (r#"<Render width="16385" height="6"/>"#, "`width`"),
        (
            r#"<Render width="8" height="6"><DepthOfField distance="5" fnumber="0"/></Render>"#,
            "`fnumber`",
        ),
        (
            r#"<Render width="8" height="6"><DepthOfField distance="5" fnumber="-2"/></Render>"#,
            "`fnumber`",
        ),
        (
            r#"<Render width="8" height="6"><MotionBlur ramp="0.6"/></Render>"#,
            "`ramp`",
        ),
        (
            r#"<Render width="8" height="6"><MotionBlur ramp="-0.1"/></Render>"#,
            "`ramp`",
        ),
        (
            r#"<Render width="8" height="6"><SoftShadows prediction="0"/></Render>"#,
            "`prediction`",
        ),
        (
            r#"<Render width="8" height="6"><SoftShadows prediction="1.5"/></Render>"#,
            "`prediction`",
        ),
        (r#"<Render width="8" height="6" samples="0"/>"#, "`samples`"),
        (r#"<Render width="8" height="6" aa="2"/>"#, "0 or 1"),
        (
            r#"<Render width="8" height="6" sampler="halton"/>"#,
            "unknown sampler",
        ),
        (r#"<Render width="8" height="6" depth="1000"/>"#, "`depth`"),
    ];
    for (render, needle) in renders {
        let e = err(&doc("", render));
        assert_eq!(e.line_col().unwrap().0, 6, "{e}");
        assert!(e.message().contains(needle), "{needle}: {e}");
    }
    let m = r#"<TurboRAY><Materials><Material name="g"><Refraction r="1" g="1" b="1" index="0"/></Material></Materials><Scene/><Render width="8" height="6"/></TurboRAY>"#;
    assert!(err(m).message().contains("`index`"));
}

#[test]
fn undefined_and_duplicate_materials() {
    let t = doc(r#"<Sphere radius="1" material="mm"/>"#, RENDER);
    assert_err(&t, 4, 20, "undefined material `mm` (did you mean `m`?)");
    let t = "<TurboRAY>\n<Materials>\n<Material name=\"a\"/>\n<Material name=\"a\"/>\n</Materials><Scene/><Render width=\"1\" height=\"1\"/></TurboRAY>";
    assert_err(
        t,
        4,
        11,
        "duplicate material `a` (first defined at line 3, column 1)",
    );
}

#[test]
fn missing_or_unreadable_files() {
    let t = doc(r#"<Model file="nope.obj" material="m"/>"#, RENDER);
    assert_err(&t, 4, 8, "model `nope.obj`: cannot read");
    let t = "<TurboRAY><Materials><Material name=\"t\"><Texture file=\"nope.png\"/></Material></Materials><Scene/><Render width=\"1\" height=\"1\"/></TurboRAY>";
    assert_err(t, 1, 50, "texture `nope.png`: cannot read");
    // A directory is not a model.
    let t = doc(r#"<Model file="." material="m"/>"#, RENDER);
    assert_err(&t, 4, 8, "is a directory");
}

#[test]
fn motion_keys_must_increase_and_be_rigid() {
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion>\n<Key time=\"0.5\"/>\n<Key time=\"0.5\"/></Motion></Sphere>",
        RENDER,
    );
    assert_err(&t, 6, 6, "out of time order");
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion><Key time=\"0\"/>\n<Key time=\"1\"><Scale s=\"2\"/></Key></Motion></Sphere>",
        RENDER,
    );
    assert_err(&t, 5, 15, "rigid");
    let t = doc(
        "<Sphere radius=\"1\" material=\"m\"><Motion><Key time=\"0\"/></Motion></Sphere>",
        RENDER,
    );
    assert!(err(&t).message().contains("two or more"));
}

#[test]
fn rectangle_light_must_be_a_parallelogram() {
    let bad = r#"<RectangleLight>
      <Vertex x="0" y="0" z="0"/> <Vertex x="1" y="0" z="0"/>
      <Vertex x="1" y="0" z="1.1"/> <Vertex x="0" y="0" z="1"/>
      <Color r="1" g="1" b="1"/></RectangleLight>"#;
    assert_err(&doc(bad, RENDER), 4, 1, "not a parallelogram");
    let good = bad.replace("1.1", "1.00001");
    assert_eq!(ok(&doc(&good, RENDER)).lights.len(), 1);
    let three = r#"<RectangleLight><Vertex x="0" y="0" z="0"/><Vertex x="1" y="0" z="0"/><Vertex x="1" y="0" z="1"/><Color r="1" g="1" b="1"/></RectangleLight>"#;
    assert!(err(&doc(three, RENDER)).message().contains("four <Vertex>"));
}

#[test]
fn structure_rules() {
    let no_scene = format!("<TurboRAY>{MATS}{RENDER}</TurboRAY>");
    assert!(err(&no_scene).message().contains("missing its <Scene>"));
    let two = format!("<TurboRAY>{MATS}<Scene/><Scene/>{RENDER}</TurboRAY>");
    assert!(err(&two).message().contains("only one <Scene>"));
    let t = doc(
        r#"<Triangle material="m"><Vertex x="0" y="0" z="0"/></Triangle>"#,
        RENDER,
    );
    assert!(err(&t).message().contains("exactly three"));
    let t = doc("<PointLight/>", RENDER);
    assert!(err(&t).message().contains("missing its <Color>"));
    let t = doc("hello", RENDER);
    assert!(err(&t).message().contains("unexpected text"));
    let t = "<!DOCTYPE x [<!ENTITY a \"b\">]><TurboRAY/>";
    assert!(err(t).message().contains("DOCTYPE"));
    let t = doc(r#"<Sphere radius="1" material="&foo;"/>"#, RENDER);
    assert!(err(&t).message().contains("malformed XML"));
    let cam = doc(
        "",
        r#"<Render width="8" height="6"><Camera><Position x="1" y="1" z="1"/><LookAt x="1" y="1" z="1"/></Camera></Render>"#,
    );
    assert!(err(&cam).message().contains("must differ"));
    let cam = doc(
        "",
        r#"<Render width="8" height="6"><Camera><LookAt x="0" y="5" z="0"/></Camera></Render>"#,
    );
    assert!(err(&cam).message().contains("parallel"));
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
    assert!(e.message().contains("UTF-8"));
}

#[test]
fn columns_count_characters_not_bytes() {
    let t = format!("<TurboRAY>\n<!-- é --> <Bad/>{MATS}<Scene/>{RENDER}</TurboRAY>");
    assert_err(&t, 2, 12, "unknown element <Bad>");
}
