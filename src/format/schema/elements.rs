//! The table itself: every element of the RAY format, its attributes and its children.

use super::{AttrDefault, AttrSpec, ChildSpec, ElementSpec, Forbidden, Kind, Range};
use super::{MAX_DEPTH, MAX_IMAGE_SIDE, MAX_SAMPLES};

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
pub static ACCELS: [&str; 3] = ["bvh", "kdtree", "none"];
pub static UNBLOCKED: [&str; 2] = ["exact", "sampled"];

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
            "accel",
            Kind::Choice(&ACCELS),
            AttrDefault::Word("bvh"),
            "the structure that answers ray queries (every choice gives the same image)",
        ),
        attr(
            "kdtree",
            Kind::Flag,
            AttrDefault::Optional,
            "the thesis's switch: 1 the default accel, 0 accel=\"none\" (not with accel)",
        ),
        attr(
            "sampler",
            Kind::Choice(&SAMPLERS),
            AttrDefault::Word("stratified"),
            "how sample points are drawn",
        ),
        attr(
            "unblocked",
            Kind::Choice(&UNBLOCKED),
            AttrDefault::Word("exact"),
            "a sphere light nothing can block: its diffuse light integrated exactly, or sampled",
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
