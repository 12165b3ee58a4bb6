//! What the RAY format's tests share: documents to parse and refuse, the refusal check,
//! and a document that uses every element of the schema.
#![allow(dead_code, unused_macros)]

use std::path::Path;
use turboray::format::{parse_str, LoadError};
use turboray::scene::SceneDesc;

pub const MATS: &str =
    r#"<Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>"#;

pub fn doc(scene: &str, render: &str) -> String {
    format!("<TurboRAY>\n{MATS}\n<Scene>\n{scene}\n</Scene>\n{render}\n</TurboRAY>\n")
}

pub fn ok(text: &str) -> SceneDesc {
    parse_str(Path::new("t.ray"), text).unwrap_or_else(|e| panic!("{e}"))
}

/// Parsed and its files read (models and textures relative to the test's folder).
pub fn err(text: &str) -> LoadError {
    turboray::format::load_str(Path::new("t.ray"), text).expect_err("should be refused")
}

/// Refused at (line, col) with an error of the given kind, and shown as `t.ray:LINE:COL: `.
macro_rules! refused {
    ($text:expr, ($line:expr, $col:expr), $pat:pat $(if $guard:expr)?) => {{
        let e = err(&$text);
        assert_eq!(e.line_col(), Some(($line, $col)), "{e}");
        assert!(matches!(e.kind(), $pat $(if $guard)?), "unexpected kind: {e:?}");
        assert!(
            e.to_string().starts_with(&format!("t.ray:{}:{}: ", $line, $col)),
            "{e}"
        );
        e
    }};
}

pub const RENDER: &str = r#"<Render width="8" height="6"/>"#;

/// A document that uses every element of the schema (the format page's example, with a
/// texture and a model, which the parser only refers to).
pub const FULL: &str = r#"<?xml version="1.0"?>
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
    <Material name="textured"><Diffuse r="1" g="1" b="1"/><Texture file="felt.png"/></Material>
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
    <Model file="room.obj" material="plain"> <RotateY angle="90"/> </Model>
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
