//! The diffuse light of an area light (sphere or rectangle) that nothing can block,
//! integrated exactly instead of sampled (`Render unblocked="exact"`).
//!
//! A sphere light is sampled on the disc through its centre facing the shaded point p
//! (see `LightShape::sampler`), uniformly by area. With the centre at distance D along the
//! unit axis a, and x a point of the disc (radius R, perpendicular to a), a sample's N·L is
//! n·(D·a + x) / √(D² + |x|²). Its n·x part is odd in x and the denominator even, so it
//! averages to 0; with ρ = |x|² uniform on [0, R²],
//!
//!   E[N·L] = (n·a)·D·(1/R²)·∫₀^{R²} (D² + ρ)^(−1/2) dρ = (n·a) · 2D / (√(D² + R²) + D).
//!
//! That is the expectation of every sample when all of them light p (both normals face
//! the whole disc), so the thesis's estimator (the mean of S samples) has it as its
//! expectation: only the noise goes, and the S samples need not be drawn. A specular
//! point takes it too where its Phong lobe is zero at every point of the light
//! ([`lobe_vanishes`]): its samples then carry their N·L alone.
//!
//! A rectangle light (a parallelogram P of area A, unit normal m) is sampled uniformly by
//! area too, so E[N·L] = (1/A)·∫_P n·(y − p)/|y − p| dA. With h = m·(p − a) the height of
//! p over the light's plane, p' its foot there, ρ = y − p' and r = |y − p| = √(|ρ|² + h²),
//! n·(y − p) = n∥·ρ − h·(n·m), where n∥ is n's part along the plane. Since ρ/r is the
//! in-plane gradient of r, the first part is n∥·∮ r ν ds over the edges (ν their outward
//! normals in the plane); along an edge at distance d from p', with q² = d² + h² and s the
//! length along it, ∫ r ds = [s·r/2 + (q²/2)·ln(s + r)]. The second needs ∫_P dA/r, the
//! potential of a uniform plate: Σ_edges d·[ln(s + r)] − |h|·Ω, Ω the solid angle of P
//! from p (two triangles, Van Oosterom and Strackee). It is evaluated in f64 because the
//! edges' terms cancel: at distance D they are about D²/A times the result.

use super::light_samples::SampleView;
use super::lights::LightShape;
use crate::accel::geometry::MAX_PRIMS_FOR_OCCLUDER_LISTS;
use crate::scene::{LightDesc, SceneDesc};
use glam::{DVec3, Vec3};

/// True when `Render unblocked="exact"` can act on the scene: it has an
/// [`LightDesc::integrable`] light, no shape moves in the shutter (it acts only where
/// nothing does), and it is small enough that every structure decides from boxes where
/// nothing can block a light (see `Geometry::lists_from_boxes`).
pub fn exact_light_acts(desc: &SceneDesc) -> bool {
    let moving =
        desc.render.motion_blur.is_some() && desc.shapes.iter().any(|s| s.motion.is_some());
    !moving
        && desc.lights.iter().any(LightDesc::integrable)
        && desc.primitive_count() <= MAX_PRIMS_FOR_OCCLUDER_LISTS
}

/// The least cosine, over the disc, between a normal and the direction to the disc's
/// points (as a fraction of D) for the disc to count as wholly in front: far above the
/// rounding of the sampled test (which then never drops a sample), and samples that
/// close to the horizon add almost nothing.
const HORIZON_MARGIN: f32 = 1e-3;

/// A sphere light's sampling disc seen from a point: the unit axis `a` from the point to
/// the centre, the centre's distance `d` and the disc's radius.
struct Disc {
    a: Vec3,
    d: f32,
    radius: f32,
}

impl Disc {
    /// None from inside the light (or for a point or light not finite).
    #[inline]
    fn new(p: Vec3, center: Vec3, radius: f32) -> Option<Disc> {
        let to = center - p;
        let d = to.length();
        (d > radius && d.is_finite()).then(|| Disc {
            a: to / d,
            d,
            radius,
        })
    }

    /// The least n·(D·a + x) over the disc: D·(n·a) − R·|n − (n·a)·a|.
    #[inline]
    fn least(&self, n: Vec3) -> f32 {
        let c = n.dot(self.a);
        let across = (n.length_squared() - c * c).max(0.0).sqrt();
        c * self.d - self.radius * across
    }
}

/// A rectangle light's corners seen from a point, and the farthest one's squared distance.
struct Corners {
    c: [Vec3; 4],
    far2: f32,
}

impl Corners {
    #[inline]
    fn new(p: Vec3, a: Vec3, ab: Vec3, ad: Vec3) -> Corners {
        let c0 = a - p;
        let c = [c0, c0 + ab, c0 + ab + ad, c0 + ad];
        let far2 = c.iter().map(|c| c.length_squared()).fold(0.0, f32::max);
        Corners { c, far2 }
    }

    /// The least n·(y − p) over the light: it is linear there, so least at a corner.
    #[inline]
    fn least(&self, n: Vec3) -> f32 {
        self.c
            .iter()
            .map(|c| n.dot(*c))
            .fold(f32::INFINITY, f32::min)
    }
}

/// E[N·L] over the sphere light (`center`, `radius`) seen from `p` with shading normal
/// `ns` and geometric normal `ng` (unit), when every point of its sampling disc lies in
/// front of both normals; None otherwise (or from inside the light), where the light is
/// sampled as usual.
#[inline]
pub fn sphere_mean_cosine(p: Vec3, ns: Vec3, ng: Vec3, center: Vec3, radius: f32) -> Option<f32> {
    let disc = Disc::new(p, center, radius)?;
    let (a, d) = (disc.a, disc.d);
    let in_front = |n: Vec3| disc.least(n) > HORIZON_MARGIN * d;
    if !(in_front(ns) && in_front(ng)) {
        return None;
    }
    Some(ns.dot(a) * 2.0 * d / ((d * d + radius * radius).sqrt() + d))
}

/// True when the Phong lobe is zero at every sample point of the light, by
/// [`HORIZON_MARGIN`]: the lobe is max(r·v, 0)^e with r the light direction l mirrored
/// about `ns`, and r·v = l·m for m = 2(ns·v)·ns − v, so it vanishes where every point of
/// the light lies behind the plane normal to m (the margin keeps the sampled r·v negative
/// through rounding). There a specular material's light is its diffuse light alone, which
/// the exact light integrates as a matte one's. Never with exponent 0, whose lobe is 1.
pub fn lobe_vanishes(view: &SampleView, shape: &LightShape) -> bool {
    if !(view.exponent > 0.0) {
        return false;
    }
    let (p, ns, v) = (view.p, view.ns, view.v);
    let m = ns * (2.0 * ns.dot(v)) - v;
    let scale = m.length();
    // Every point of the light lies behind the plane normal to m where −m has it in front.
    match *shape {
        LightShape::Sphere { center, radius } => Disc::new(p, center, radius)
            .is_some_and(|disc| disc.least(-m) > HORIZON_MARGIN * disc.d * scale),
        LightShape::Rect { a, ab, ad } => {
            let corners = Corners::new(p, a, ab, ad);
            corners.least(-m) > HORIZON_MARGIN * corners.far2.sqrt() * scale
        }
        LightShape::Point(_) => false,
    }
}

/// E[N·L] over the rectangle light `a + α·ab + β·ad` seen from `p` with shading normal
/// `ns` and geometric normal `ng` (unit), when the whole light lies in front of both
/// normals and p lies off the light's plane (the edges' logarithms degenerate in it);
/// None otherwise, where it is sampled.
#[inline]
pub fn rect_mean_cosine(p: Vec3, ns: Vec3, ng: Vec3, a: Vec3, ab: Vec3, ad: Vec3) -> Option<f32> {
    if !rect_in_front(p, ns, ng, a, ab, ad) {
        return None;
    }
    rect_mean_cosine_in_front(p, ns, a, ab, ad)
}

/// True when every point of the rectangle light lies in front of both normals at `p`, by
/// [`HORIZON_MARGIN`]: n·(y − p) is linear over the light, so its least value is at a
/// corner, and every point of the light is as near to p as its farthest corner.
#[inline]
pub fn rect_in_front(p: Vec3, ns: Vec3, ng: Vec3, a: Vec3, ab: Vec3, ad: Vec3) -> bool {
    let corners = Corners::new(p, a, ab, ad);
    let margin = HORIZON_MARGIN * corners.far2.sqrt();
    // Written so that NaN (a degenerate light or point) answers false.
    corners.least(ns) > margin && corners.least(ng) > margin && corners.far2.is_finite()
}

/// [`rect_mean_cosine`] where [`rect_in_front`] holds (cheaper, so tested first).
#[inline]
pub fn rect_mean_cosine_in_front(p: Vec3, ns: Vec3, a: Vec3, ab: Vec3, ad: Vec3) -> Option<f32> {
    let (ab, ad) = (ab.as_dvec3(), ad.as_dvec3());
    let c0 = a.as_dvec3() - p.as_dvec3();
    // The corners from p, in order around the light.
    let corners = [c0, c0 + ab, c0 + ab + ad, c0 + ad];
    let dist = corners.map(DVec3::length);
    let far = dist.iter().copied().fold(0.0, f64::max);
    let normal = ab.cross(ad);
    let area = normal.length();
    if !(far.is_finite() && area > 0.0) {
        return None;
    }
    let m = normal / area;
    let h = -m.dot(c0);
    if h.abs() <= 1e-4 * far {
        return None;
    }
    let n = ns.as_dvec3();
    let along = n - m * n.dot(m);
    let (mut flux, mut plate) = (0.0, 0.0);
    for e in 0..4 {
        let (k0, k1) = (e, (e + 1) % 4);
        let (rho0, rho1) = (corners[k0] + m * h, corners[k1] + m * h);
        let edge = rho1 - rho0;
        let t = edge / edge.length();
        let nu = t.cross(m);
        let (s0, s1) = (t.dot(rho0), t.dot(rho1));
        let d = nu.dot(rho0);
        let q2 = d * d + h * h;
        // s + r, taken as q²/(r − s) where s < 0 would cancel it.
        let up = |s: f64, r: f64| if s >= 0.0 { s + r } else { q2 / (r - s) };
        let log = (up(s1, dist[k1]) / up(s0, dist[k0])).ln();
        plate += d * log;
        flux += along.dot(nu) * 0.5 * (s1 * dist[k1] - s0 * dist[k0] + q2 * log);
    }
    let solid = |x: DVec3, y: DVec3, z: DVec3, (lx, ly, lz): (f64, f64, f64)| {
        let num = x.dot(y.cross(z)).abs();
        let den = lx * ly * lz + x.dot(y) * lz + x.dot(z) * ly + y.dot(z) * lx;
        2.0 * num.atan2(den)
    };
    let [x, y, z, w] = corners;
    let omega =
        solid(x, y, z, (dist[0], dist[1], dist[2])) + solid(x, z, w, (dist[0], dist[2], dist[3]));
    plate -= h.abs() * omega;
    Some(((flux - h * n.dot(m) * plate) / area) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::light_samples::sample_one;

    fn view(p: Vec3, n: Vec3) -> SampleView {
        SampleView {
            p,
            ns: n,
            ng: n,
            v: Vec3::Y,
            exponent: 1.0,
            specular: false,
        }
    }

    /// A scene of `tris` triangles and a ball lit by `light`, the ball moving in the
    /// shutter when `moving`.
    fn scene_of(tris: usize, light: &str, moving: bool) -> SceneDesc {
        let tri = r#"<Triangle material="m"><Vertex x="0" y="0" z="0"/><Vertex x="1" y="0" z="0"/><Vertex x="0" y="0" z="1"/></Triangle>"#;
        let motion = if moving {
            r#"<Motion><Key time="0"/><Key time="1"><Translate x="1" y="0" z="0"/></Key></Motion>"#
        } else {
            ""
        };
        let blur = if moving {
            r#"<MotionBlur samples="4"/>"#
        } else {
            ""
        };
        let text = format!(
            r#"<TurboRAY><Materials><Material name="m"><Diffuse r="1" g="1" b="1"/></Material></Materials>
            <Scene>{}<Sphere radius="1" material="m">{motion}<Translate x="0" y="2" z="0"/></Sphere>{light}</Scene>
            <Render width="8" height="8"><Camera><Position x="0" y="3" z="-9"/><LookAt x="0" y="0" z="0"/></Camera>{blur}</Render></TurboRAY>"#,
            tri.repeat(tris)
        );
        crate::format::parse_str(std::path::Path::new("t.ray"), &text).unwrap()
    }

    /// The exact light is offered where it acts: an integrable light, nothing moving, and
    /// few enough primitives for every structure to decide from boxes.
    #[test]
    fn the_exact_light_acts_on_small_still_scenes_with_an_integrable_light() {
        let white = r#"<Color r="1" g="1" b="1"/>"#;
        let sphere = format!(
            r#"<SphereLight radius="1" samples="4">{white}<Translate x="0" y="9" z="0"/></SphereLight>"#
        );
        let rect = |s: u32| {
            format!(
                r#"<RectangleLight samples="{s}"><Vertex x="0" y="9" z="0"/><Vertex x="1" y="9" z="0"/><Vertex x="1" y="9" z="1"/><Vertex x="0" y="9" z="1"/>{white}</RectangleLight>"#
            )
        };
        let point = format!(r#"<PointLight>{white}<Translate x="0" y="9" z="0"/></PointLight>"#);
        let n = MAX_PRIMS_FOR_OCCLUDER_LISTS;
        let options = crate::render::RenderOptions::default();
        for (tris, acts) in [(n - 1, true), (n, false)] {
            let desc = scene_of(tris, &sphere, false);
            assert_eq!(exact_light_acts(&desc), acts, "{tris} triangles");
            let built = crate::render::RenderScene::build(&desc, &options);
            assert_eq!(built.world.surfaces.geom.lists_from_boxes(), acts);
        }
        assert!(!exact_light_acts(&scene_of(3, &sphere, true)));
        assert!(exact_light_acts(&scene_of(3, &rect(4), false)));
        assert!(!exact_light_acts(&scene_of(3, &rect(1), false)));
        assert!(!exact_light_acts(&scene_of(3, &point, false)));
    }

    /// The closed form against the mean of the sampler's own N·L, within four standard
    /// errors of that mean (its spread measured from the same samples).
    #[test]
    fn the_closed_form_is_the_mean_of_the_sampled_cosine() {
        let mut next = crate::sampling::test_uniforms(11);
        let mut checked = 0;
        for trial in 0..40 {
            let center = Vec3::new(
                next() * 10.0 - 5.0,
                8.0 + next() * 20.0,
                next() * 10.0 - 5.0,
            );
            let radius = 0.5 + next() * 6.0;
            let p = Vec3::new(next() * 4.0 - 2.0, 0.0, next() * 4.0 - 2.0);
            let n = Vec3::new(next() - 0.5, 1.5, next() - 0.5).normalize();
            let Some(exact) = sphere_mean_cosine(p, n, n, center, radius) else {
                continue;
            };
            let sampler = LightShape::Sphere { center, radius }.sampler(p);
            let (mut sum, mut sum2, count) = (0.0f64, 0.0f64, 200_000);
            for _ in 0..count {
                let (_, ndl, _) = sample_one(&sampler, [next(), next()], &view(p, n))
                    .expect("a disc wholly in front lights p from every sample");
                sum += ndl as f64;
                sum2 += (ndl as f64).powi(2);
            }
            let mean = sum / count as f64;
            let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
            let err = (mean - exact as f64).abs();
            assert!(
                err <= 4.0 * sigma + 1e-6,
                "trial {trial}: {mean} vs {exact} (σ {sigma})"
            );
            checked += 1;
        }
        assert!(checked >= 30, "{checked} lights in front");
    }

    #[test]
    fn a_disc_across_either_horizon_or_around_the_point_is_sampled() {
        let c = Vec3::new(0.0, 10.0, 0.0);
        // Lit square on: the limit 2D/(√(D²+R²)+D) → 1 for a far light.
        let far = sphere_mean_cosine(Vec3::ZERO, Vec3::Y, Vec3::Y, c * 1e4, 1.0).unwrap();
        assert!((far - 1.0).abs() < 1e-6, "{far}");
        // The disc's rim dips below the shading normal's horizon.
        let tilted = Vec3::new(1.0, 0.1, 0.0).normalize();
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, tilted, Vec3::Y, c, 3.0),
            None
        );
        // The same with the geometric normal.
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, Vec3::Y, tilted, c, 3.0),
            None
        );
        // Behind the surface, and inside the light.
        assert_eq!(
            sphere_mean_cosine(Vec3::ZERO, -Vec3::Y, -Vec3::Y, c, 3.0),
            None
        );
        assert_eq!(sphere_mean_cosine(c, Vec3::Y, Vec3::Y, c, 3.0), None);
        // Tilted but clear of the horizon: in front.
        let slight = Vec3::new(0.2, 1.0, 0.0).normalize();
        assert!(sphere_mean_cosine(Vec3::ZERO, slight, slight, c, 3.0).is_some());
    }

    /// The mean of N·L over the parallelogram by the midpoint rule (f64, n × n points).
    fn rect_quadrature(p: Vec3, n: Vec3, a: Vec3, ab: Vec3, ad: Vec3, k: usize) -> f64 {
        let (p, n, a, ab, ad) = (
            p.as_dvec3(),
            n.as_dvec3(),
            a.as_dvec3(),
            ab.as_dvec3(),
            ad.as_dvec3(),
        );
        let mut sum = 0.0;
        for i in 0..k {
            for j in 0..k {
                let (u, v) = ((i as f64 + 0.5) / k as f64, (j as f64 + 0.5) / k as f64);
                let l = (a + ab * u + ad * v - p).normalize();
                sum += n.dot(l).max(0.0);
            }
        }
        sum / (k * k) as f64
    }

    /// Parallelograms of every shape above and beside the point, near and far, its foot on
    /// the light's plane inside the light and outside it: the closed form against the
    /// midpoint rule at a million points.
    #[test]
    fn the_rectangle_closed_form_is_the_quadrature() {
        let mut next = crate::sampling::test_uniforms(23);
        let mut checked = 0;
        let mut outside = 0;
        for trial in 0..60 {
            let a = Vec3::new(next() * 8.0 - 4.0, 2.0 + next() * 10.0, next() * 8.0 - 4.0);
            let ab = Vec3::new(0.5 + next() * 3.0, next() * 0.6 - 0.3, next() - 0.5);
            let ad = Vec3::new(next() * 2.0 - 1.0, next() * 0.6 - 0.3, 0.5 + next() * 3.0);
            // Every other point straight below a point of the light, the rest anywhere.
            let p = if trial % 2 == 0 {
                let under = a + ab * next() + ad * next();
                Vec3::new(under.x, 0.0, under.z)
            } else {
                Vec3::new(next() * 4.0 - 2.0, 0.0, next() * 4.0 - 2.0)
            };
            let n = Vec3::new(next() - 0.5, 2.0, next() - 0.5).normalize();
            let Some(exact) = rect_mean_cosine(p, n, n, a, ab, ad) else {
                continue;
            };
            // 2e-6: above the f32 rounding of the result (about 1e-7) and the midpoint
            // rule's error (h²/24 of the integrand's curvature, h = 1e-3); a 0.1 % slip
            // in the formula is 1e-3.
            let want = rect_quadrature(p, n, a, ab, ad, 1000);
            assert!(
                (exact as f64 - want).abs() < 2e-6,
                "trial {trial}: {exact} vs {want}"
            );
            // The foot of p on the light's plane, as a + α·ab + β·ad: outside the light
            // when α or β leaves [0, 1].
            let m = ab.cross(ad);
            let foot = p - m * (m.dot(p - a) / m.length_squared()) - a;
            let coord = |u: Vec3, w: Vec3| u.cross(w).dot(m) / m.length_squared();
            let (alpha, beta) = (coord(foot, ad), coord(ab, foot));
            if !((0.0..=1.0).contains(&alpha) && (0.0..=1.0).contains(&beta)) {
                outside += 1;
            }
            checked += 1;
        }
        assert!(
            checked >= 40 && outside >= 5 && checked - outside >= 5,
            "{checked} in front, {outside} outside"
        );
    }

    /// The closed form against the mean of the sampler's own N·L, within four standard
    /// errors (the sampler's points, not the quadrature's).
    #[test]
    fn the_rectangle_closed_form_is_the_mean_of_the_sampled_cosine() {
        let mut next = crate::sampling::test_uniforms(5);
        let (a, ab, ad) = (
            Vec3::new(-1.0, 5.0, -1.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
        );
        for p in [
            Vec3::ZERO,
            Vec3::new(3.0, 0.0, 1.0),
            Vec3::new(0.5, 4.0, -0.2),
        ] {
            let n = Vec3::new(0.2, 1.0, -0.1).normalize();
            let exact = rect_mean_cosine(p, n, n, a, ab, ad).expect("in front");
            let sampler = LightShape::Rect { a, ab, ad }.sampler(p);
            let (mut sum, mut sum2, count) = (0.0f64, 0.0f64, 200_000);
            for _ in 0..count {
                let (_, ndl, _) = sample_one(&sampler, [next(), next()], &view(p, n)).expect("lit");
                sum += ndl as f64;
                sum2 += (ndl as f64).powi(2);
            }
            let mean = sum / count as f64;
            let sigma = ((sum2 / count as f64 - mean * mean).max(0.0) / count as f64).sqrt();
            assert!(
                (mean - exact as f64).abs() <= 4.0 * sigma + 1e-6,
                "{p}: {mean} vs {exact} (σ {sigma})"
            );
        }
    }

    #[test]
    fn a_rectangle_across_a_horizon_or_in_the_points_plane_is_sampled() {
        let (a, ab, ad) = (
            Vec3::new(-1.0, 5.0, -1.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0),
        );
        // Far away straight above: the cosine to its centre, 1.
        let far = rect_mean_cosine(Vec3::new(0.0, -5e4, 0.0), Vec3::Y, Vec3::Y, a, ab, ad).unwrap();
        assert!((far - 1.0).abs() < 1e-6, "{far}");
        // A corner below the shading normal's horizon, then the geometric normal's.
        let tilted = Vec3::new(1.0, 0.1, 0.0).normalize();
        assert_eq!(
            rect_mean_cosine(Vec3::ZERO, tilted, Vec3::Y, a, ab, ad),
            None
        );
        assert_eq!(
            rect_mean_cosine(Vec3::ZERO, Vec3::Y, tilted, a, ab, ad),
            None
        );
        // Behind the surface; in the light's plane, facing it edge on.
        assert_eq!(
            rect_mean_cosine(Vec3::ZERO, -Vec3::Y, -Vec3::Y, a, ab, ad),
            None
        );
        let beside = Vec3::new(4.0, 5.0, 0.0);
        assert_eq!(
            rect_mean_cosine(beside, -Vec3::X, -Vec3::X, a, ab, ad),
            None
        );
        // Either side of the light: it lights both ways.
        let under =
            rect_mean_cosine(Vec3::new(0.3, 0.0, 0.2), Vec3::Y, Vec3::Y, a, ab, ad).unwrap();
        let over =
            rect_mean_cosine(Vec3::new(0.3, 10.0, 0.2), -Vec3::Y, -Vec3::Y, a, ab, ad).unwrap();
        assert!((under - over).abs() < 1e-6, "{under} {over}");
    }

    #[test]
    fn a_vanishing_lobe_is_zero_at_every_sample_and_found_where_clearly_so() {
        let mut next = crate::sampling::test_uniforms(11);
        let (mut vanished, mut sharp) = (0, 0);
        for trial in 0..3000 {
            let shape = if trial % 2 == 0 {
                LightShape::Sphere {
                    center: Vec3::new(
                        next() * 40.0 - 20.0,
                        10.0 + next() * 40.0,
                        next() * 40.0 - 20.0,
                    ),
                    radius: 0.5 + next() * 6.0,
                }
            } else {
                LightShape::Rect {
                    a: Vec3::new(
                        next() * 20.0 - 10.0,
                        8.0 + next() * 20.0,
                        next() * 20.0 - 10.0,
                    ),
                    ab: Vec3::new(2.0 + next() * 8.0, 0.0, next()),
                    ad: Vec3::new(next(), next(), 2.0 + next() * 8.0),
                }
            };
            let p = Vec3::new(next() * 4.0 - 2.0, next(), next() * 4.0 - 2.0);
            let ns =
                Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 0.5, next() * 2.0 - 1.0).normalize();
            let v =
                Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0).normalize();
            let view = SampleView {
                p,
                ns,
                ng: ns,
                v,
                exponent: [1.0, 8.0, 64.0, 0.5][trial % 4],
                specular: true,
            };
            let vanishes = lobe_vanishes(&view, &shape);
            let sampler = shape.sampler(p);
            let m = (ns * (2.0 * ns.dot(v)) - v).normalize();
            let mut most = f32::NEG_INFINITY;
            // A grid over the unit square, its edges included (the disc's rim, the corners).
            for i in 0..=40 {
                for j in 0..=40 {
                    let u = [i as f32 / 40.0, j as f32 / 40.0].map(|x| x.min(1.0 - 1e-7));
                    let lp = sampler.point(u);
                    most = most.max(m.dot((lp - p).normalize()));
                    if vanishes {
                        if let Some((_, _, lobe)) = sample_one(&sampler, u, &view) {
                            assert_eq!(lobe, 0.0, "{trial}: {shape:?}");
                        }
                    }
                }
            }
            if vanishes {
                vanished += 1;
                assert!(most < 0.0, "{trial}: {most}");
            } else if most < -0.01 {
                panic!("{trial}: every point {most} behind, not found");
            } else if most < 0.0 {
                sharp += 1;
            }
        }
        assert!(vanished > 600, "{vanished} of 3000 vanish");
        assert!(sharp < 60, "{sharp} near misses");
        // A lobe of exponent 0 is 1 everywhere.
        let flat = SampleView {
            p: Vec3::ZERO,
            ns: Vec3::Y,
            ng: Vec3::Y,
            v: Vec3::new(0.0, 1.0, 1.0).normalize(),
            exponent: 0.0,
            specular: true,
        };
        let behind = LightShape::Sphere {
            center: Vec3::new(0.0, 10.0, 30.0),
            radius: 1.0,
        };
        assert!(!lobe_vanishes(&flat, &behind));
        assert!(lobe_vanishes(
            &SampleView {
                exponent: 2.0,
                ..flat
            },
            &behind
        ));
    }
}
