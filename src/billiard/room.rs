//! The billiard room generated for a table: the playing surface (with round holes and
//! cups where the table has pockets), cushions, wooden rails and body, legs, a floor, two
//! walls and two rectangle lights, in the scene's frame (cm, y up, the table centred).

use super::export::{render_xml, rgb, scene_point, Moment, Preset, CM};
use super::{deck, drop, Params, Table};
use glam::DVec3;
use std::fmt::Write;

/// An interval along a cushion (from, to), cm.
type Stretch = (f64, f64);

/// Twelve triangles of an axis-aligned box in scene coordinates (cm).
fn cuboid(s: &mut String, material: &str, lo: DVec3, hi: DVec3) {
    let c = |x: bool, y: bool, z: bool| {
        DVec3::new(
            if x { hi.x } else { lo.x },
            if y { hi.y } else { lo.y },
            if z { hi.z } else { lo.z },
        )
    };
    let faces = [
        [
            c(false, true, false),
            c(false, true, true),
            c(true, true, true),
            c(true, true, false),
        ],
        [
            c(false, false, false),
            c(true, false, false),
            c(true, false, true),
            c(false, false, true),
        ],
        [
            c(false, false, false),
            c(false, false, true),
            c(false, true, true),
            c(false, true, false),
        ],
        [
            c(true, false, false),
            c(true, true, false),
            c(true, true, true),
            c(true, false, true),
        ],
        [
            c(false, false, false),
            c(false, true, false),
            c(true, true, false),
            c(true, false, false),
        ],
        [
            c(false, false, true),
            c(true, false, true),
            c(true, true, true),
            c(false, true, true),
        ],
    ];
    for f in faces {
        quad(s, material, f);
    }
}

/// A convex footprint (four corners in order, at y = 0) raised to `height`: twelve
/// triangles facing out.
fn prism(s: &mut String, material: &str, foot: [DVec3; 4], height: f64) {
    let up = DVec3::Y * height;
    let centre = foot.iter().sum::<DVec3>() / 4.0 + up * 0.5;
    let mut face = |q: [DVec3; 4]| {
        let out = q.iter().sum::<DVec3>() / 4.0 - centre;
        for t in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            triangle(s, material, deck::facing(t, out));
        }
    };
    face(foot.map(|v| v + up));
    face(foot);
    for k in 0..4 {
        let (a, b) = (foot[k], foot[(k + 1) % 4]);
        face([a, b, b + up, a + up]);
    }
}

/// What is left of [lo, hi] after taking out the intervals `cuts`, in order.
pub(super) fn spans(lo: f64, hi: f64, cuts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut cuts = cuts.to_vec();
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = Vec::new();
    let mut at = lo;
    for (a, b) in cuts {
        if a > at {
            out.push((at, a.min(hi)));
        }
        at = at.max(b);
    }
    if at < hi {
        out.push((at, hi));
    }
    out.retain(|(a, b)| b > a);
    out
}

fn quad(s: &mut String, material: &str, v: [DVec3; 4]) {
    triangle(s, material, [v[0], v[1], v[2]]);
    triangle(s, material, [v[0], v[2], v[3]]);
}

fn triangle(s: &mut String, material: &str, v: [DVec3; 3]) {
    let _ = write!(s, "    <Triangle material=\"{material}\">");
    for p in v {
        let _ = write!(
            s,
            " <Vertex x=\"{:.4}\" y=\"{:.4}\" z=\"{:.4}\"/>",
            p.x, p.y, p.z
        );
    }
    s.push_str(" </Triangle>\n");
}

/// The billiard room for a table: felt, cushions, wooden rails and body, legs, a floor and
/// two walls, and two rectangle lights over the table (16 shadow rays each); the camera at
/// the `End` preset.
pub fn room_ray(t: &Table, p: &Params) -> String {
    room_ray_with(t, p, 16)
}

/// [`room_ray`] with `light_samples` shadow rays per light.
pub fn room_ray_with(t: &Table, p: &Params, light_samples: u32) -> String {
    let (hl, hw) = (CM * 0.5 * t.length, CM * 0.5 * t.width);
    let h = CM * t.cushion_height;
    let (cushion, rail) = (5.0, 12.0);
    let floor = -76.0;
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    let _ = writeln!(
        s,
        "<!-- A billiard room for a {:.2} m x {:.2} m table (turboray billiard generates it; balls of R = {:.3} cm are added at y = R). Units: cm, y up, the table's centre at the origin, its length along x. -->",
        t.length,
        t.width,
        CM * p.r
    );
    s.push_str("<TurboRAY>\n  <Materials>\n");
    let mats = [
        ("felt", [0.02, 0.07, 0.03], [0.08, 0.42, 0.14], None),
        ("cushion", [0.02, 0.06, 0.03], [0.07, 0.34, 0.12], None),
        (
            "wood",
            [0.05, 0.025, 0.01],
            [0.35, 0.16, 0.06],
            Some((0.3, 40)),
        ),
        ("floor", [0.03, 0.03, 0.03], [0.30, 0.26, 0.22], None),
        ("wall", [0.04, 0.04, 0.04], [0.55, 0.50, 0.42], None),
        // Dark leather: the cup's wall shows where light falls in.
        ("pocket", [0.004, 0.003, 0.003], [0.06, 0.045, 0.035], None),
    ];
    let mats = mats.into_iter().filter(|m| m.0 != "pocket" || t.pockets);
    for (name, a, d, spec) in mats {
        let _ = writeln!(
            s,
            "    <Material name=\"{name}\">\n      <Ambient {}/>\n      <Diffuse {}/>",
            rgb(a, 1.0),
            rgb(d, 1.0)
        );
        if let Some((k, e)) = spec {
            let _ = writeln!(s, "      <Specular {} exponent=\"{e}\"/>", rgb([k; 3], 1.0));
        }
        s.push_str("    </Material>\n");
    }
    s.push_str("  </Materials>\n  <Scene>\n");
    let (ox, oz) = (hl + cushion, hw + cushion);
    // Pockets (scene x, z, radius, cm).
    let pockets: Vec<deck::Pocket> = t
        .pockets(p)
        .iter()
        .map(|(c, radius)| {
            let q = scene_point(t, c.extend(0.0));
            (q.x, q.z, CM * radius)
        })
        .collect();
    if pockets.is_empty() {
        quad(
            &mut s,
            "felt",
            [
                DVec3::new(-hl, 0.0, -hw),
                DVec3::new(-hl, 0.0, hw),
                DVec3::new(hl, 0.0, hw),
                DVec3::new(hl, 0.0, -hw),
            ],
        );
    } else {
        // The cloth reaches under the cushions to the rails, with a hole where each pocket
        // opens (its mouth between the cushions' ends too), and a dark cup below.
        for v in deck::surface(ox, oz, &pockets) {
            triangle(&mut s, "felt", v);
        }
        for &pocket in &pockets {
            for v in deck::cup(pocket, CM * drop::CUP_DEPTH) {
                triangle(&mut s, "pocket", v);
            }
        }
    }
    // Where a pocket's circle crosses the line at `across` of a cushion along x
    // (`along_x`) or z: the stretch it opens there.
    let crossing = |(x, z, radius): deck::Pocket, along_x: bool, across: f64| {
        let (along, at) = if along_x { (x, z) } else { (z, x) };
        let d = (at - across).abs();
        (d < radius).then(|| {
            let half = (radius * radius - d * d).sqrt();
            (along - half, along + half)
        })
    };
    // Cushions: their faces are the playing surface's edges. Each opens where a pocket's
    // circle crosses its face, and its end there runs to where the circle crosses its
    // back (the pocket's jaw: the throat narrower than the mouth).
    let cushion = |s: &mut String, along_x: bool, edge: f64, back: f64, extent: f64| {
        let cuts: Vec<(Stretch, Option<Stretch>)> = pockets
            .iter()
            .filter_map(|&p| Some((crossing(p, along_x, edge)?, crossing(p, along_x, back))))
            .collect();
        let nose: Vec<(f64, f64)> = cuts.iter().map(|c| c.0).collect();
        for (a, b) in spans(-extent, extent, &nose) {
            // The back ends where the circle that opened the face there crosses the back:
            // a span starts where an opening ends, and ends where the next one starts.
            let back_end = |e: f64, start: bool| {
                cuts.iter()
                    .find(|(n, _)| if start { n.1 == e } else { n.0 == e })
                    .and_then(|(_, back)| *back)
                    .map_or(e, |bk| if start { bk.1 } else { bk.0 })
            };
            let (ba, bb) = (back_end(a, true), back_end(b, false));
            let at = |along: f64, across: f64| {
                if along_x {
                    DVec3::new(along, 0.0, across)
                } else {
                    DVec3::new(across, 0.0, along)
                }
            };
            // Square ends: a plain box, as the rails are.
            if (ba, bb) == (a, b) {
                let (lo, hi) = (edge.min(back), edge.max(back));
                cuboid(s, "cushion", at(a, lo), at(b, hi) + DVec3::Y * h);
            } else {
                prism(
                    s,
                    "cushion",
                    [at(a, edge), at(b, edge), at(bb, back), at(ba, back)],
                    h,
                );
            }
        }
    };
    for (edge, back) in [(-hw, -oz), (hw, oz)] {
        cushion(&mut s, true, edge, back, ox);
    }
    for (edge, back) in [(-hl, -ox), (hl, ox)] {
        cushion(&mut s, false, edge, back, hw);
    }
    let (rx, rz) = (ox + rail, oz + rail);
    let top = h + 0.5;
    cuboid(
        &mut s,
        "wood",
        DVec3::new(-rx, -18.0, -rz),
        DVec3::new(rx, top, -oz),
    );
    cuboid(
        &mut s,
        "wood",
        DVec3::new(-rx, -18.0, oz),
        DVec3::new(rx, top, rz),
    );
    cuboid(
        &mut s,
        "wood",
        DVec3::new(-rx, -18.0, -oz),
        DVec3::new(-ox, top, oz),
    );
    cuboid(
        &mut s,
        "wood",
        DVec3::new(ox, -18.0, -oz),
        DVec3::new(rx, top, oz),
    );
    cuboid(
        &mut s,
        "wood",
        DVec3::new(-ox, -18.0, -oz),
        // Under the cups where there are pockets.
        DVec3::new(
            ox,
            if pockets.is_empty() {
                -0.01
            } else {
                -CM * drop::CUP_DEPTH - 0.5
            },
            oz,
        ),
    );
    for (sx, sz) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (x, z) = (sx * (rx - 12.0), sz * (rz - 12.0));
        cuboid(
            &mut s,
            "wood",
            DVec3::new(x - 6.0, floor, z - 6.0),
            DVec3::new(x + 6.0, -18.0, z + 6.0),
        );
    }
    let (fx, fz) = (rx + 250.0, rz + 250.0);
    quad(
        &mut s,
        "floor",
        [
            DVec3::new(-fx, floor, -fz),
            DVec3::new(-fx, floor, fz),
            DVec3::new(fx, floor, fz),
            DVec3::new(fx, floor, -fz),
        ],
    );
    let wall_top = floor + 300.0;
    quad(
        &mut s,
        "wall",
        [
            DVec3::new(fx, floor, -fz),
            DVec3::new(fx, floor, fz),
            DVec3::new(fx, wall_top, fz),
            DVec3::new(fx, wall_top, -fz),
        ],
    );
    quad(
        &mut s,
        "wall",
        [
            DVec3::new(-fx, floor, fz),
            DVec3::new(fx, floor, fz),
            DVec3::new(fx, wall_top, fz),
            DVec3::new(-fx, wall_top, fz),
        ],
    );
    for x in [-0.5 * hl, 0.5 * hl] {
        let (a, b) = (30.0, 22.0);
        let y = 110.0;
        let _ = writeln!(
            s,
            "    <RectangleLight samples=\"{light_samples}\">\n      <Vertex x=\"{:.2}\" y=\"{y}\" z=\"{:.2}\"/> <Vertex x=\"{:.2}\" y=\"{y}\" z=\"{:.2}\"/>\n      <Vertex x=\"{:.2}\" y=\"{y}\" z=\"{:.2}\"/> <Vertex x=\"{:.2}\" y=\"{y}\" z=\"{:.2}\"/>\n      <Color r=\"0.55\" g=\"0.52\" b=\"0.46\"/>\n    </RectangleLight>",
            x - a, -b, x + a, -b, x + a, b, x - a, b
        );
    }
    s.push_str("  </Scene>\n");
    let m = Moment {
        time: 0.0,
        shutter: 0.0,
        camera: Preset::End.camera(t),
        width: 640,
        height: 400,
        aa: false,
        motion_samples: 1,
        mask: false,
        five_d: 0,
        ramp: 0.0,
    };
    s.push_str(&render_xml(t, &m));
    s.push_str("</TurboRAY>\n");
    s
}
