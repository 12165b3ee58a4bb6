//! The RAY schema, declared once: every element with its attributes (kind, range, default)
//! and its children (how many). The validator, the builders' defaults, the error messages,
//! the generated reference (`turboray schema`) and the tests all read this table.

use std::fmt::Write;

/// The largest sample count any element takes.
pub const MAX_SAMPLES: u64 = 65536;
/// The largest image side.
pub const MAX_IMAGE_SIDE: u64 = 16384;
/// Recursion runs on the thread stack; deeper than this is refused.
pub const MAX_DEPTH: u64 = 64;

/// The values a number may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// Greater than 0.
    Positive,
    /// 0 or more.
    NonNegative,
    /// Strictly between the bounds.
    Open(f32, f32),
    /// From the first bound (excluded) to the second (included).
    LeftOpen(f32, f32),
    /// From the first bound to the second, both included.
    Closed(f32, f32),
}

impl Range {
    pub fn contains(self, v: f32) -> bool {
        match self {
            Range::Any => true,
            Range::Positive => v > 0.0,
            Range::NonNegative => v >= 0.0,
            Range::Open(a, b) => v > a && v < b,
            Range::LeftOpen(a, b) => v > a && v <= b,
            Range::Closed(a, b) => (a..=b).contains(&v),
        }
    }

    /// Completes "must be ...".
    pub fn describe(self) -> String {
        match self {
            Range::Any => "a finite number".into(),
            Range::Positive => "greater than 0".into(),
            Range::NonNegative => "0 or more".into(),
            Range::Open(a, b) => format!("in ({a}, {b})"),
            Range::LeftOpen(a, b) => format!("in ({a}, {b}]"),
            Range::Closed(a, b) => format!("in [{a}, {b}]"),
        }
    }
}

/// What an attribute's text must be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// A finite decimal number.
    Number(Range),
    /// A whole number from `lo` to `hi` (an integral decimal such as `16.0` is accepted).
    Whole { lo: u64, hi: u64 },
    /// `0`/`false` or `1`/`true`.
    Flag,
    /// One of the words.
    Choice(&'static [&'static str]),
    /// Any text but the empty one (names, file paths).
    Text,
}

/// An attribute's value when it is absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AttrDefault {
    Required,
    /// Absent means "not given" (the element's builder decides what that means).
    Optional,
    Number(f32),
    Whole(u64),
    Flag(bool),
    Word(&'static str),
}

#[derive(Clone, Copy, Debug)]
pub struct AttrSpec {
    pub name: &'static str,
    pub kind: Kind,
    pub default: AttrDefault,
    pub doc: &'static str,
}

/// How many of a child an element may hold.
#[derive(Clone, Copy, Debug)]
pub struct ChildSpec {
    pub element: &'static ElementSpec,
    pub min: u32,
    /// `None`: any number.
    pub max: Option<u32>,
}

/// An element that may not appear here, and why (a message better than "unknown").
#[derive(Debug)]
pub struct Forbidden {
    pub name: &'static str,
    pub reason: &'static str,
}

#[derive(Debug)]
pub struct ElementSpec {
    pub name: &'static str,
    pub attrs: &'static [AttrSpec],
    pub children: &'static [ChildSpec],
    pub forbidden: &'static [Forbidden],
    /// What an absent element means, for the reference.
    pub absent: &'static str,
    pub doc: &'static str,
}

impl ElementSpec {
    pub fn attr(&self, name: &str) -> Option<&'static AttrSpec> {
        self.attrs.iter().find(|a| a.name == name)
    }

    pub fn child(&self, name: &str) -> Option<&'static ChildSpec> {
        self.children.iter().find(|c| c.element.name == name)
    }

    fn declared(&self, name: &str) -> &'static AttrSpec {
        self.attr(name)
            .unwrap_or_else(|| panic!("<{}> declares no attribute `{name}`", self.name))
    }

    /// The declared default of a number attribute.
    pub fn default_number(&self, name: &str) -> f32 {
        match self.declared(name).default {
            AttrDefault::Number(v) => v,
            d => panic!("`{name}` of <{}> has no number default ({d:?})", self.name),
        }
    }

    /// The declared default of a whole-number attribute.
    pub fn default_whole(&self, name: &str) -> u64 {
        match self.declared(name).default {
            AttrDefault::Whole(v) => v,
            d => panic!("`{name}` of <{}> has no whole default ({d:?})", self.name),
        }
    }

    /// The declared default of a flag.
    pub fn default_flag(&self, name: &str) -> bool {
        match self.declared(name).default {
            AttrDefault::Flag(v) => v,
            d => panic!("`{name}` of <{}> has no flag default ({d:?})", self.name),
        }
    }

    /// The declared default of a choice.
    pub fn default_word(&self, name: &str) -> &'static str {
        match self.declared(name).default {
            AttrDefault::Word(v) => v,
            d => panic!("`{name}` of <{}> has no word default ({d:?})", self.name),
        }
    }
}

const fn attr(name: &'static str, kind: Kind, default: AttrDefault, doc: &'static str) -> AttrSpec {
    AttrSpec {
        name,
        kind,
        default,
        doc,
    }
}

const fn one(element: &'static ElementSpec) -> ChildSpec {
    ChildSpec {
        element,
        min: 1,
        max: Some(1),
    }
}

const fn optional(element: &'static ElementSpec) -> ChildSpec {
    ChildSpec {
        element,
        min: 0,
        max: Some(1),
    }
}

const fn exactly(element: &'static ElementSpec, n: u32) -> ChildSpec {
    ChildSpec {
        element,
        min: n,
        max: Some(n),
    }
}

const fn any(element: &'static ElementSpec) -> ChildSpec {
    ChildSpec {
        element,
        min: 0,
        max: None,
    }
}

const fn at_least(element: &'static ElementSpec, n: u32) -> ChildSpec {
    ChildSpec {
        element,
        min: n,
        max: None,
    }
}

const fn element(
    name: &'static str,
    attrs: &'static [AttrSpec],
    children: &'static [ChildSpec],
    doc: &'static str,
) -> ElementSpec {
    ElementSpec {
        name,
        attrs,
        children,
        forbidden: &[],
        absent: "",
        doc,
    }
}

const NUMBER: Kind = Kind::Number(Range::Any);
const POSITIVE: Kind = Kind::Number(Range::Positive);
const NON_NEGATIVE: Kind = Kind::Number(Range::NonNegative);
const SAMPLES: Kind = Kind::Whole {
    lo: 1,
    hi: MAX_SAMPLES,
};

const fn rgb(doc: &'static str) -> [AttrSpec; 3] {
    [
        attr("r", NON_NEGATIVE, AttrDefault::Required, doc),
        attr("g", NON_NEGATIVE, AttrDefault::Required, doc),
        attr("b", NON_NEGATIVE, AttrDefault::Required, doc),
    ]
}

const RGB: [AttrSpec; 3] = rgb("linear colour component");

pub static COLOR: ElementSpec = element("Color", &RGB, &[], "a linear RGB colour");

// ---- transforms and motion ---------------------------------------------------------------

pub static TRANSLATE: ElementSpec = element(
    "Translate",
    &[
        attr("x", NUMBER, AttrDefault::Number(0.0), "offset along x"),
        attr("y", NUMBER, AttrDefault::Number(0.0), "offset along y"),
        attr("z", NUMBER, AttrDefault::Number(0.0), "offset along z"),
    ],
    &[],
    "moves the object",
);

const ANGLE: [AttrSpec; 1] = [attr(
    "angle",
    NUMBER,
    AttrDefault::Required,
    "degrees, right-handed",
)];

pub static ROTATE_X: ElementSpec = element("RotateX", &ANGLE, &[], "rotates about x");
pub static ROTATE_Y: ElementSpec = element("RotateY", &ANGLE, &[], "rotates about y");
pub static ROTATE_Z: ElementSpec = element("RotateZ", &ANGLE, &[], "rotates about z");
pub static SCALE: ElementSpec = element(
    "Scale",
    &[attr("s", POSITIVE, AttrDefault::Required, "uniform factor")],
    &[],
    "scales the object uniformly",
);

/// The transform elements, in the order the reference lists them.
pub static TRANSFORMS: [&ElementSpec; 5] = [&TRANSLATE, &ROTATE_X, &ROTATE_Y, &ROTATE_Z, &SCALE];

pub static KEY: ElementSpec = ElementSpec {
    name: "Key",
    attrs: &[attr(
        "time",
        NUMBER,
        AttrDefault::Required,
        "scene time of the key",
    )],
    children: &[
        any(&TRANSLATE),
        any(&ROTATE_X),
        any(&ROTATE_Y),
        any(&ROTATE_Z),
    ],
    forbidden: &[Forbidden {
        name: "Scale",
        reason: "keys are rigid: Translate and Rotate only",
    }],
    absent: "",
    doc: "rigid transforms applied after the object's static ones; times increase",
};

pub static MOTION: ElementSpec = element(
    "Motion",
    &[],
    &[at_least(&KEY, 2)],
    "keys of a moving object (translation lerp, rotation slerp)",
);

const PLACEMENT: [ChildSpec; 6] = [
    any(&TRANSLATE),
    any(&ROTATE_X),
    any(&ROTATE_Y),
    any(&ROTATE_Z),
    any(&SCALE),
    optional(&MOTION),
];

// ---- materials ---------------------------------------------------------------------------

pub static AMBIENT: ElementSpec = ElementSpec {
    absent: "black",
    ..element("Ambient", &RGB, &[], "ambient colour (× texture)")
};
pub static DIFFUSE: ElementSpec = ElementSpec {
    absent: "black",
    ..element("Diffuse", &RGB, &[], "diffuse colour (× texture)")
};
pub static SPECULAR: ElementSpec = ElementSpec {
    absent: "black",
    ..element(
        "Specular",
        &[
            RGB[0],
            RGB[1],
            RGB[2],
            attr(
                "exponent",
                NON_NEGATIVE,
                AttrDefault::Number(32.0),
                "Phong exponent",
            ),
        ],
        &[],
        "Phong highlight",
    )
};

const LOBE_SAMPLES: AttrSpec = attr(
    "samples",
    SAMPLES,
    AttrDefault::Whole(1),
    "rays of a distributed lobe",
);
const DISPERSION: AttrSpec = attr(
    "dispersion",
    NON_NEGATIVE,
    AttrDefault::Number(0.0),
    "spread of the perturbed direction",
);
const HIGHLIGHT: AttrSpec = attr(
    "highlight",
    NON_NEGATIVE,
    AttrDefault::Number(1.0),
    "scales light sources seen through the lobe",
);

pub static REFLECTION: ElementSpec = ElementSpec {
    absent: "none",
    ..element(
        "Reflection",
        &[RGB[0], RGB[1], RGB[2], LOBE_SAMPLES, DISPERSION, HIGHLIGHT],
        &[],
        "mirror or (samples > 1, dispersion > 0) glossy reflection",
    )
};
pub static REFRACTION: ElementSpec = ElementSpec {
    absent: "none",
    ..element(
        "Refraction",
        &[
            RGB[0],
            RGB[1],
            RGB[2],
            LOBE_SAMPLES,
            DISPERSION,
            HIGHLIGHT,
            attr(
                "index",
                POSITIVE,
                AttrDefault::Number(1.0),
                "index of refraction",
            ),
        ],
        &[],
        "refraction or (samples > 1, dispersion > 0) translucency",
    )
};
pub static TEXTURE: ElementSpec = element(
    "Texture",
    &[attr(
        "file",
        Kind::Text,
        AttrDefault::Required,
        "PNG or JPEG, relative to the RAY file",
    )],
    &[],
    "multiplies Ambient and Diffuse by the texel at (u, v)",
);
pub static CHECKER: ElementSpec = element(
    "Checker",
    &[attr(
        "scale",
        POSITIVE,
        AttrDefault::Number(1.0),
        "squares per unit of (u, v)",
    )],
    &[exactly(&COLOR, 2)],
    "procedural checker multiplying Ambient and Diffuse",
);
pub static MATERIAL: ElementSpec = element(
    "Material",
    &[attr(
        "name",
        Kind::Text,
        AttrDefault::Required,
        "unique name",
    )],
    &[
        optional(&AMBIENT),
        optional(&DIFFUSE),
        optional(&SPECULAR),
        optional(&REFLECTION),
        optional(&REFRACTION),
        optional(&TEXTURE),
        optional(&CHECKER),
    ],
    "a named material (Texture and Checker exclude each other)",
);
pub static MATERIALS: ElementSpec = element("Materials", &[], &[any(&MATERIAL)], "the materials");

// ---- shapes and lights -------------------------------------------------------------------

const XYZ: [AttrSpec; 3] = [
    attr("x", NUMBER, AttrDefault::Required, "position"),
    attr("y", NUMBER, AttrDefault::Required, "position"),
    attr("z", NUMBER, AttrDefault::Required, "position"),
];

pub static TRIANGLE_VERTEX: ElementSpec = element(
    "Vertex",
    &[
        XYZ[0],
        XYZ[1],
        XYZ[2],
        attr(
            "nx",
            NUMBER,
            AttrDefault::Optional,
            "normal (all three or none)",
        ),
        attr(
            "ny",
            NUMBER,
            AttrDefault::Optional,
            "normal (all three or none)",
        ),
        attr(
            "nz",
            NUMBER,
            AttrDefault::Optional,
            "normal (all three or none)",
        ),
        attr(
            "u",
            NUMBER,
            AttrDefault::Optional,
            "texture coordinate (both or none)",
        ),
        attr(
            "v",
            NUMBER,
            AttrDefault::Optional,
            "texture coordinate (both or none)",
        ),
    ],
    &[],
    "a triangle corner",
);
pub static LIGHT_VERTEX: ElementSpec = element("Vertex", &XYZ, &[], "a corner: A, B, C, D");

const MATERIAL_REF: AttrSpec = attr(
    "material",
    Kind::Text,
    AttrDefault::Required,
    "a defined material",
);

pub static SPHERE: ElementSpec = element(
    "Sphere",
    &[
        attr(
            "radius",
            POSITIVE,
            AttrDefault::Required,
            "centred at the origin",
        ),
        MATERIAL_REF,
    ],
    &PLACEMENT,
    "a sphere",
);
pub static TRIANGLE: ElementSpec = element(
    "Triangle",
    &[MATERIAL_REF],
    &[
        exactly(&TRIANGLE_VERTEX, 3),
        PLACEMENT[0],
        PLACEMENT[1],
        PLACEMENT[2],
        PLACEMENT[3],
        PLACEMENT[4],
        PLACEMENT[5],
    ],
    "a two-sided triangle",
);
pub static MODEL: ElementSpec = element(
    "Model",
    &[
        attr(
            "file",
            Kind::Text,
            AttrDefault::Required,
            "Wavefront OBJ, relative to the RAY file",
        ),
        MATERIAL_REF,
    ],
    &PLACEMENT,
    "a triangle mesh",
);

const LIGHT_SAMPLES: AttrSpec = attr("samples", SAMPLES, AttrDefault::Whole(1), "shadow rays");

pub static POINT_LIGHT: ElementSpec = element(
    "PointLight",
    &[],
    &[
        one(&COLOR),
        PLACEMENT[0],
        PLACEMENT[1],
        PLACEMENT[2],
        PLACEMENT[3],
        PLACEMENT[4],
        PLACEMENT[5],
    ],
    "an invisible point light",
);
pub static SPHERE_LIGHT: ElementSpec = element(
    "SphereLight",
    &[
        attr(
            "radius",
            POSITIVE,
            AttrDefault::Required,
            "centred at the origin",
        ),
        LIGHT_SAMPLES,
    ],
    &[
        one(&COLOR),
        PLACEMENT[0],
        PLACEMENT[1],
        PLACEMENT[2],
        PLACEMENT[3],
        PLACEMENT[4],
        PLACEMENT[5],
    ],
    "a visible sphere light, sampled on the disc facing the shaded point",
);
pub static RECTANGLE_LIGHT: ElementSpec = element(
    "RectangleLight",
    &[LIGHT_SAMPLES],
    &[
        exactly(&LIGHT_VERTEX, 4),
        one(&COLOR),
        PLACEMENT[0],
        PLACEMENT[1],
        PLACEMENT[2],
        PLACEMENT[3],
        PLACEMENT[4],
        PLACEMENT[5],
    ],
    "a visible parallelogram light A, B, C, D (C = B + D − A)",
);
pub static SCENE: ElementSpec = element(
    "Scene",
    &[],
    &[
        any(&SPHERE),
        any(&TRIANGLE),
        any(&MODEL),
        any(&POINT_LIGHT),
        any(&SPHERE_LIGHT),
        any(&RECTANGLE_LIGHT),
    ],
    "the shapes and lights",
);

// ---- render ------------------------------------------------------------------------------

const POINT_XYZ: [AttrSpec; 3] = [
    attr("x", NUMBER, AttrDefault::Number(0.0), "coordinate"),
    attr("y", NUMBER, AttrDefault::Number(0.0), "coordinate"),
    attr("z", NUMBER, AttrDefault::Number(0.0), "coordinate"),
];

const fn point(name: &'static str, absent: &'static str, doc: &'static str) -> ElementSpec {
    ElementSpec {
        absent,
        ..element(name, &POINT_XYZ, &[], doc)
    }
}

pub static POSITION: ElementSpec = point("Position", "(0, 0, 0)", "the eye");
pub static LOOK_AT: ElementSpec = point("LookAt", "(0, 0, 1)", "the point looked at");
pub static UP: ElementSpec = point("Up", "(0, 1, 0)", "the up direction");
/// What the camera's points are when their elements are absent.
pub const POSITION_ABSENT: [f32; 3] = [0.0, 0.0, 0.0];
pub const LOOK_AT_ABSENT: [f32; 3] = [0.0, 0.0, 1.0];
pub const UP_ABSENT: [f32; 3] = [0.0, 1.0, 0.0];

pub static CAMERA: ElementSpec = ElementSpec {
    absent: "the defaults of its parts",
    ..element(
        "Camera",
        &[
            attr(
                "fov",
                Kind::Number(Range::Open(0.0, 180.0)),
                AttrDefault::Number(60.0),
                "horizontal field of view, degrees",
            ),
            attr(
                "focal",
                POSITIVE,
                AttrDefault::Optional,
                "lens focal length (depth of field); absent: 1.8 / tan(fov/2)",
            ),
        ],
        &[optional(&POSITION), optional(&LOOK_AT), optional(&UP)],
        "pinhole or thin-lens camera",
    )
};
pub static BACKGROUND: ElementSpec = ElementSpec {
    absent: "black",
    ..element(
        "Background",
        &RGB,
        &[],
        "colour of rays that leave the scene",
    )
};
pub static DEPTH_OF_FIELD: ElementSpec = ElementSpec {
    absent: "off",
    ..element(
        "DepthOfField",
        &[
            attr(
                "distance",
                POSITIVE,
                AttrDefault::Required,
                "lens to the plane of focus",
            ),
            attr(
                "samples",
                SAMPLES,
                AttrDefault::Whole(16),
                "lens rays per pixel sample",
            ),
            attr(
                "fnumber",
                POSITIVE,
                AttrDefault::Required,
                "lens radius = focal / (2 N)",
            ),
        ],
        &[],
        "thin-lens depth of field",
    )
};
pub static MOTION_BLUR: ElementSpec = ElementSpec {
    absent: "off: every ray sees time `close`",
    ..element(
        "MotionBlur",
        &[
            attr(
                "samples",
                SAMPLES,
                AttrDefault::Whole(16),
                "time rays per pixel sample",
            ),
            attr("open", NUMBER, AttrDefault::Number(0.0), "shutter opens"),
            attr(
                "close",
                NUMBER,
                AttrDefault::Number(1.0),
                "shutter closes (> open)",
            ),
            attr(
                "ramp",
                Kind::Number(Range::Closed(0.0, 0.5)),
                AttrDefault::Number(0.0),
                "fraction of the interval spent opening and closing",
            ),
            attr(
                "fast",
                Kind::Flag,
                AttrDefault::Flag(false),
                "the motion mask",
            ),
        ],
        &[],
        "motion blur over the shutter interval",
    )
};
pub static SOFT_SHADOWS: ElementSpec = ElementSpec {
    absent: "no prediction",
    ..element(
        "SoftShadows",
        &[attr(
            "prediction",
            Kind::Number(Range::LeftOpen(0.0, 1.0)),
            AttrDefault::Required,
            "fraction of each area light's samples cast as probes",
        )],
        &[],
        "shadow prediction",
    )
};
pub static SAMPLERS: [&str; 3] = ["random", "stratified", "sobol"];

pub static RENDER: ElementSpec = element(
    "Render",
    &[
        attr(
            "width",
            Kind::Whole {
                lo: 1,
                hi: MAX_IMAGE_SIDE,
            },
            AttrDefault::Required,
            "image width in pixels",
        ),
        attr(
            "height",
            Kind::Whole {
                lo: 1,
                hi: MAX_IMAGE_SIDE,
            },
            AttrDefault::Required,
            "image height in pixels",
        ),
        attr(
            "aa",
            Kind::Flag,
            AttrDefault::Flag(false),
            "4×4 antialiasing",
        ),
        attr(
            "raytrace5d",
            Kind::Flag,
            AttrDefault::Flag(false),
            "5D ray tracing",
        ),
        attr(
            "samples",
            SAMPLES,
            AttrDefault::Whole(16),
            "primary rays per pixel in 5D mode",
        ),
        attr(
            "threads",
            Kind::Whole { lo: 0, hi: 1024 },
            AttrDefault::Whole(0),
            "render threads (0: one per core)",
        ),
        attr(
            "depth",
            Kind::Whole {
                lo: 0,
                hi: MAX_DEPTH,
            },
            AttrDefault::Whole(5),
            "maximum reflection/refraction depth",
        ),
        attr(
            "branching",
            Kind::Whole {
                lo: 0,
                hi: MAX_DEPTH,
            },
            AttrDefault::Whole(1),
            "depth up to which distributed lobes branch",
        ),
        attr(
            "kdtree",
            Kind::Flag,
            AttrDefault::Flag(true),
            "0: test every object",
        ),
        attr(
            "sampler",
            Kind::Choice(&SAMPLERS),
            AttrDefault::Word("stratified"),
            "how sample points are drawn",
        ),
        attr(
            "seed",
            Kind::Whole {
                lo: 0,
                hi: u64::MAX,
            },
            AttrDefault::Whole(0),
            "seed of every random choice",
        ),
    ],
    &[
        optional(&CAMERA),
        optional(&BACKGROUND),
        optional(&DEPTH_OF_FIELD),
        optional(&MOTION_BLUR),
        optional(&SOFT_SHADOWS),
    ],
    "image size, camera and effects",
);

pub static TURBORAY: ElementSpec = element(
    "TurboRAY",
    &[],
    &[one(&MATERIALS), one(&SCENE), one(&RENDER)],
    "the document: three sections in any order",
);

/// Every element reachable from the root, each once, depth first in declaration order.
pub fn all_elements() -> Vec<&'static ElementSpec> {
    fn walk(e: &'static ElementSpec, out: &mut Vec<&'static ElementSpec>) {
        if out.iter().any(|o| std::ptr::eq(*o, e)) {
            return;
        }
        out.push(e);
        for c in e.children {
            walk(c.element, out);
        }
    }
    let mut out = Vec::new();
    walk(&TURBORAY, &mut out);
    out
}

fn kind_text(k: Kind) -> String {
    match k {
        Kind::Number(r) => match r {
            Range::Any => "number".into(),
            r => format!("number, {}", r.describe()),
        },
        Kind::Whole { lo, hi } if hi == u64::MAX => format!("whole number ≥ {lo}"),
        Kind::Whole { lo, hi } => format!("whole number {lo}–{hi}"),
        Kind::Flag => "0 or 1".into(),
        Kind::Choice(words) => words.join(" \\| "),
        Kind::Text => "text".into(),
    }
}

fn default_text(d: AttrDefault) -> String {
    match d {
        AttrDefault::Required => "required".into(),
        AttrDefault::Optional => "—".into(),
        AttrDefault::Number(v) => format!("{v}"),
        AttrDefault::Whole(v) => format!("{v}"),
        AttrDefault::Flag(v) => format!("{}", v as u8),
        AttrDefault::Word(w) => w.into(),
    }
}

/// The reference of every element, as markdown (what `turboray schema` prints).
pub fn reference() -> String {
    let mut out = String::new();
    for e in all_elements() {
        let _ = writeln!(out, "### `<{}>`: {}\n", e.name, e.doc);
        if !e.absent.is_empty() {
            let _ = writeln!(out, "Absent: {}.\n", e.absent);
        }
        if !e.children.is_empty() {
            let kids: Vec<String> = e
                .children
                .iter()
                .map(|c| {
                    let n = match (c.min, c.max) {
                        (1, Some(1)) => "one".to_string(),
                        (0, Some(1)) => "at most one".to_string(),
                        (a, Some(b)) if a == b => format!("exactly {a}"),
                        (0, None) => "any number".to_string(),
                        (a, None) => format!("{a} or more"),
                        (a, Some(b)) => format!("{a} to {b}"),
                    };
                    format!("`<{}>` ({n})", c.element.name)
                })
                .collect();
            let _ = writeln!(out, "Children: {}.\n", kids.join(", "));
        }
        if !e.attrs.is_empty() {
            out.push_str("| attribute | value | default | meaning |\n|---|---|---|---|\n");
            for a in e.attrs {
                let _ = writeln!(
                    out,
                    "| `{}` | {} | {} | {} |",
                    a.name,
                    kind_text(a.kind),
                    default_text(a.default),
                    a.doc
                );
            }
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_default_lies_in_its_range() {
        for e in all_elements() {
            for a in e.attrs {
                let ok = match (a.kind, a.default) {
                    (Kind::Number(r), AttrDefault::Number(v)) => r.contains(v),
                    (Kind::Whole { lo, hi }, AttrDefault::Whole(v)) => (lo..=hi).contains(&v),
                    (Kind::Flag, AttrDefault::Flag(_)) => true,
                    (Kind::Choice(w), AttrDefault::Word(d)) => w.contains(&d),
                    (_, AttrDefault::Required | AttrDefault::Optional) => true,
                    _ => false,
                };
                assert!(
                    ok,
                    "`{}` of <{}>: {:?} / {:?}",
                    a.name, e.name, a.kind, a.default
                );
            }
        }
    }

    #[test]
    fn names_are_unique_within_each_element() {
        for e in all_elements() {
            let mut a: Vec<_> = e.attrs.iter().map(|a| a.name).collect();
            a.sort();
            a.dedup();
            assert_eq!(a.len(), e.attrs.len(), "<{}>", e.name);
            let mut c: Vec<_> = e.children.iter().map(|c| c.element.name).collect();
            c.sort();
            c.dedup();
            assert_eq!(c.len(), e.children.len(), "<{}>", e.name);
        }
    }
}
