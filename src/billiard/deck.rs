//! The playing surface of a table with pockets, as triangles: a rectangle with round holes
//! where the pockets open, and a cup below each hole. In the room's frame: y up, the
//! surface at y = 0, the pockets as (x, z, radius).
//!
//! Each pocket takes a square patch around it (clipped to the rectangle), cut as a band
//! between the hole's circle and the patch's sides along rays from the pocket's centre;
//! the rest of the rectangle is cut into strips between the patches.

use super::room::spans;
use glam::DVec3;

/// Segments of a hole's circle and of a cup's wall.
pub const SEGMENTS: usize = 64;

/// A pocket's patch reaches this many of its radii from its centre.
const PATCH: f64 = 1.3;

/// A pocket: its centre on the surface (x, z) and its radius.
pub type Pocket = (f64, f64, f64);

/// The rectangle [-ox, ox] × [-oz, oz] less the pockets' discs, as triangles facing +y.
/// The holes are polygons inscribed in their circles, whose corners lie on them.
pub fn surface(ox: f64, oz: f64, pockets: &[Pocket]) -> Vec<[DVec3; 3]> {
    let patches: Vec<[f64; 4]> = pockets
        .iter()
        .map(|&(x, z, r)| {
            let a = PATCH * r;
            [
                (x - a).max(-ox),
                (x + a).min(ox),
                (z - a).max(-oz),
                (z + a).min(oz),
            ]
        })
        .collect();
    let mut out = Vec::new();
    for (&pocket, patch) in pockets.iter().zip(&patches) {
        band(pocket, *patch, &mut out);
    }
    // Strips between the patches' x bounds, less the patches that span them.
    let mut xs: Vec<f64> = vec![-ox, ox];
    xs.extend(patches.iter().flat_map(|p| [p[0], p[1]]));
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    for w in xs.windows(2) {
        let (xa, xb) = (w[0], w[1]);
        let cuts: Vec<(f64, f64)> = patches
            .iter()
            .filter(|p| p[0] <= xa && p[1] >= xb)
            .map(|p| (p[2], p[3]))
            .collect();
        for (za, zb) in spans(-oz, oz, &cuts) {
            let v = |x: f64, z: f64| DVec3::new(x, 0.0, z);
            out.push(facing_up([v(xa, za), v(xa, zb), v(xb, zb)]));
            out.push(facing_up([v(xa, za), v(xb, zb), v(xb, za)]));
        }
    }
    out
}

/// The patch `[x0, x1, z0, z1]` less the pocket's disc: quads between the circle and the
/// patch's sides on neighbouring rays from the centre, at the circle's segments, the
/// patch's corners and where the circle crosses a side (there the band closes).
fn band((cx, cz, r): Pocket, [x0, x1, z0, z1]: [f64; 4], out: &mut Vec<[DVec3; 3]>) {
    let tau = std::f64::consts::TAU;
    let mut angles: Vec<f64> = (0..SEGMENTS)
        .map(|k| tau * k as f64 / SEGMENTS as f64)
        .collect();
    for (x, z) in [(x0, z0), (x1, z0), (x1, z1), (x0, z1)] {
        angles.push((z - cz).atan2(x - cx));
    }
    for x in [x0, x1] {
        let d = x - cx;
        if d.abs() < r {
            let h = (r * r - d * d).sqrt();
            angles.extend([cz - h, cz + h].map(|z| (z - cz).atan2(d)));
        }
    }
    for z in [z0, z1] {
        let d = z - cz;
        if d.abs() < r {
            let h = (r * r - d * d).sqrt();
            angles.extend([cx - h, cx + h].map(|x| d.atan2(x - cx)));
        }
    }
    let mut angles: Vec<f64> = angles.into_iter().map(|a| a.rem_euclid(tau)).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    angles.push(angles[0] + tau);
    // Distance from the centre along angle `a` to the patch's boundary.
    let reach = |a: f64| {
        let (ux, uz) = (a.cos(), a.sin());
        let along = |u: f64, lo: f64, hi: f64, c: f64| {
            if u > 0.0 {
                (hi - c) / u
            } else if u < 0.0 {
                (lo - c) / u
            } else {
                f64::INFINITY
            }
        };
        along(ux, x0, x1, cx).min(along(uz, z0, z1, cz))
    };
    let at = |a: f64, d: f64| DVec3::new(cx + d * a.cos(), 0.0, cz + d * a.sin());
    for w in angles.windows(2) {
        let (a, b) = (w[0], w[1]);
        // Where the circle leaves the patch (across the rectangle's edge) there is no band.
        if reach(0.5 * (a + b)) <= r {
            continue;
        }
        let (ra, rb) = (reach(a), reach(b));
        let (ia, ib) = (at(a, r.min(ra)), at(b, r.min(rb)));
        let (oa, ob) = (at(a, ra), at(b, rb));
        for t in [[ia, oa, ob], [ia, ob, ib]] {
            if (t[1] - t[0]).cross(t[2] - t[0]).length() > 1e-9 {
                out.push(facing_up(t));
            }
        }
    }
}

/// A pocket's cup under its hole: a wall from the surface down to `depth` and a bottom,
/// facing into the cup; the wall a hair outside the hole, so that the hole shows only it.
pub fn cup((cx, cz, r): Pocket, depth: f64) -> Vec<[DVec3; 3]> {
    let r = r * 1.01;
    let centre = DVec3::new(cx, -depth, cz);
    let rim = |k: usize, y: f64| {
        let a = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
        DVec3::new(cx + r * a.cos(), y, cz + r * a.sin())
    };
    let mut out = Vec::new();
    for k in 0..SEGMENTS {
        let (a, b) = (rim(k, 0.0), rim(k + 1, 0.0));
        let (c, d) = (rim(k + 1, -depth), rim(k, -depth));
        let inward = DVec3::new(cx, 0.0, cz) - 0.5 * (a + b);
        out.push(facing([a, b, c], inward));
        out.push(facing([a, c, d], inward));
        out.push(facing_up([centre, d, c]));
    }
    out
}

/// `t`, its corners reordered if need be so that its normal points along `towards`.
pub(super) fn facing(t: [DVec3; 3], towards: DVec3) -> [DVec3; 3] {
    if (t[1] - t[0]).cross(t[2] - t[0]).dot(towards) < 0.0 {
        [t[0], t[2], t[1]]
    } else {
        t
    }
}

fn facing_up(t: [DVec3; 3]) -> [DVec3; 3] {
    facing(t, DVec3::Y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table's pockets: four at the corners, two beyond the long sides' middles.
    fn table() -> (f64, f64, Vec<Pocket>) {
        let (hl, hw, r) = (127.0, 63.5, 2.86);
        let pockets = vec![
            (-hl, -hw, 2.0 * r),
            (hl, -hw, 2.0 * r),
            (-hl, hw, 2.0 * r),
            (hl, hw, 2.0 * r),
            (0.0, -hw - 0.4 * r, 2.2 * r),
            (0.0, hw + 0.4 * r, 2.2 * r),
        ];
        (hl + 5.0, hw + 5.0, pockets)
    }

    fn area(t: &[DVec3; 3]) -> f64 {
        0.5 * (t[1] - t[0]).cross(t[2] - t[0]).length()
    }

    /// Whether (x, z) lies inside `t`, off its edges' lines by more than rounding.
    fn covers(t: &[DVec3; 3], x: f64, z: f64) -> bool {
        let e = |a: DVec3, b: DVec3| (b.x - a.x) * (z - a.z) - (b.z - a.z) * (x - a.x);
        let s = [e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0])];
        s.iter().all(|&v| v > 1e-9) || s.iter().all(|&v| v < -1e-9)
    }

    #[test]
    fn the_surface_covers_the_rectangle_less_the_holes_once() {
        let (ox, oz, pockets) = table();
        let tris = surface(ox, oz, &pockets);
        for t in &tris {
            assert!(area(t) > 0.0);
            assert!(
                (t[1] - t[0]).cross(t[2] - t[0]).y > 0.0,
                "faces down: {t:?}"
            );
            assert!(t
                .iter()
                .all(|v| v.x.abs() <= ox && v.z.abs() <= oz && v.y == 0.0));
        }
        // An inscribed polygon of SEGMENTS sides stays within this of its circle.
        let sagitta = |r: f64| r * (1.0 - (std::f64::consts::PI / SEGMENTS as f64).cos());
        let mut seen = 0;
        let (mut x, n) = (0.1234f64, 400);
        for i in 0..n {
            for j in 0..n / 2 {
                // A jittered grid over the rectangle.
                x = (x * 9301.0 + 0.49297).fract();
                let px = -ox + 2.0 * ox * (i as f64 + x) / n as f64;
                let pz = -oz + 2.0 * oz * (j as f64 + (x * 7.0).fract()) / (n / 2) as f64;
                let d = pockets
                    .iter()
                    .map(|&(cx, cz, r)| ((px - cx).hypot(pz - cz) - r, sagitta(r)))
                    .fold((f64::INFINITY, 0.0), |a, b| if b.0 < a.0 { b } else { a });
                if d.0.abs() <= d.1 + 1e-6 {
                    continue; // between a hole's circle and its polygon
                }
                let count = tris.iter().filter(|t| covers(t, px, pz)).count();
                let on_edge = tris
                    .iter()
                    .any(|t| !covers(t, px, pz) && near_edge(t, px, pz));
                if on_edge {
                    continue;
                }
                let want = usize::from(d.0 > 0.0);
                assert_eq!(count, want, "({px}, {pz}) is {:.3} from a circle", d.0);
                seen += 1;
            }
        }
        assert!(seen > 70_000, "{seen}");
        // The area: at most the rectangle's, at least that less the whole discs.
        let total: f64 = tris.iter().map(area).sum();
        let discs: f64 = pockets
            .iter()
            .map(|p| std::f64::consts::PI * p.2 * p.2)
            .sum();
        let rect = 4.0 * ox * oz;
        assert!(total < rect && total > rect - discs, "{total} of {rect}");
    }

    fn near_edge(t: &[DVec3; 3], x: f64, z: f64) -> bool {
        (0..3).any(|k| {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let ab = DVec3::new(b.x - a.x, 0.0, b.z - a.z);
            let ap = DVec3::new(x - a.x, 0.0, z - a.z);
            let s = (ap.dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
            (ap - ab * s).length() < 1e-6
        })
    }

    #[test]
    fn a_cup_faces_in_and_reaches_its_depth() {
        let (cx, cz, r) = (3.0, -2.0, 5.0);
        let tris = cup((cx, cz, r), 10.0);
        assert_eq!(tris.len(), 3 * SEGMENTS);
        for t in &tris {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let mid = (t[0] + t[1] + t[2]) / 3.0;
            if n.y.abs() > 1e-9 {
                assert!(n.y > 0.0 && mid.y == -10.0);
            } else {
                assert!(n.dot(DVec3::new(cx, mid.y, cz) - mid) > 0.0, "faces out");
                let d = (mid - DVec3::new(cx, mid.y, cz)).length();
                assert!(d > r && d < r * 1.02);
            }
        }
    }
}
