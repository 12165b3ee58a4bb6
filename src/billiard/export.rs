//! A moment of a trajectory as a RAY scene: the billiard room (generated for the table, or
//! a user's room file), the balls as spheres, and a `<Motion>` on every ball that moves
//! while the shutter is open, its keys dense enough that the renderer's interpolation
//! (translation lerp, rotation slerp) stays within [`KEY_TOLERANCE`] of the simulated path,
//! rolling included.
//!
//! Frames: the simulation's table spans (0, 0)–(length, width), z up, in metres; the RAY
//! scene is in centimetres, y up, with the table's centre at the origin and its length along
//! x: (x, y, z) ↦ 100 · (x − L/2, z, W/2 − y), a rotation (no mirror), so spins keep their
//! sense.

use super::trajectory::Trajectory;
use super::{markings, Ball, Motion, Table};
use glam::{DMat3, DQuat, DVec3, EulerRot};
use std::fmt::Write;

pub use super::room::{room_ray, room_ray_with};

/// Largest distance, in metres, between a ball's surface as the keys give it and as
/// simulated, at any time of the shutter.
pub const KEY_TOLERANCE: f64 = 1e-4;

/// Keys are placed for half the tolerance, leaving the rest to the scene's f32 numbers.
const PLACEMENT_TOLERANCE: f64 = 0.5 * KEY_TOLERANCE;

/// The least time between two motion keys, s: keys written to the microsecond and read
/// as f32 must still come in order (for moments up to a minute).
pub const MIN_KEY_GAP: f64 = 1e-5;

/// Centimetres per metre.
pub(super) const CM: f64 = 100.0;

/// Scene point (cm, y up, table centred) of a simulation point (m, z up).
pub fn scene_point(t: &Table, p: DVec3) -> DVec3 {
    DVec3::new(
        CM * (p.x - 0.5 * t.length),
        CM * p.z,
        CM * (0.5 * t.width - p.y),
    )
}

/// The frame change as a rotation: scene vectors from simulation vectors.
fn frame() -> DMat3 {
    DMat3::from_cols(DVec3::X, DVec3::NEG_Z, DVec3::Y)
}

/// A simulation rotation expressed in the scene's frame.
pub fn scene_rotation(q: DQuat) -> DQuat {
    let m = frame();
    DQuat::from_mat3(&(m * DMat3::from_quat(q) * m.transpose())).normalize()
}

/// A pinhole camera in simulation coordinates (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: DVec3,
    pub target: DVec3,
    /// Horizontal field of view, degrees.
    pub fov: f64,
}

/// Cameras placed around the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// Over the head cushion, looking down the length.
    End,
    /// From a corner, high.
    Corner,
    /// From the long side.
    Side,
    /// Straight down.
    Top,
}

impl Preset {
    pub const ALL: [Preset; 4] = [Preset::End, Preset::Corner, Preset::Side, Preset::Top];

    pub fn name(self) -> &'static str {
        match self {
            Preset::End => "end",
            Preset::Corner => "corner",
            Preset::Side => "side",
            Preset::Top => "top",
        }
    }

    pub fn from_name(s: &str) -> Option<Preset> {
        Preset::ALL.into_iter().find(|p| p.name() == s)
    }

    pub fn camera(self, t: &Table) -> Camera {
        let c = DVec3::new(0.5 * t.length, 0.5 * t.width, 0.0);
        let (l, w) = (t.length, t.width);
        let (eye, fov) = match self {
            Preset::End => (DVec3::new(-0.55 * l, 0.5 * w, 0.9 * w), 55.0),
            Preset::Corner => (DVec3::new(-0.3 * l, -0.55 * w, 1.1 * w), 55.0),
            Preset::Side => (DVec3::new(0.5 * l, -w, 0.75 * w), 60.0),
            Preset::Top => (DVec3::new(0.5 * l, 0.5 * w, 1.05 * l), 60.0),
        };
        Camera {
            eye,
            target: c,
            fov,
        }
    }
}

impl Camera {
    /// Turned by `yaw` about the vertical through the target, raised by `pitch` (radians),
    /// and moved `zoom` times as far from it.
    pub fn orbit(&self, yaw: f64, pitch: f64, zoom: f64) -> Camera {
        let d = self.eye - self.target;
        let r = d.length();
        let horizontal = d.truncate().length();
        let az = d.y.atan2(d.x) + yaw;
        let el = (d.z.atan2(horizontal) + pitch).clamp(0.05, 0.5 * std::f64::consts::PI);
        let r = r * zoom;
        let dir = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        Camera {
            eye: self.target + dir * r,
            ..*self
        }
    }

    /// The up vector to give the scene: vertical, except looking (nearly) straight down,
    /// where it is the direction of the table's length.
    fn up(&self) -> DVec3 {
        let f = (self.target - self.eye).normalize_or_zero();
        if f.z.abs() > 0.999 {
            DVec3::X
        } else {
            DVec3::Z
        }
    }
}

/// What to render of a trajectory, and how.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moment {
    /// The instant shown: the shutter closes here (a still shows this instant).
    pub time: f64,
    /// How long the shutter was open before `time`, seconds (0: no motion blur).
    pub shutter: f64,
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
    pub aa: bool,
    /// Time samples per pixel sample (nested mode).
    pub motion_samples: u32,
    /// The motion mask (thesis 3.6).
    pub mask: bool,
    /// 5D ray tracing, with this many rays per pixel (0: nested).
    pub five_d: u32,
    /// Fraction of the shutter spent opening and again closing (thesis 3.1.3).
    pub ramp: f64,
}

impl Moment {
    /// Whether the shutter is open long enough to blur (at least two keys apart).
    pub fn blurred(&self) -> bool {
        self.shutter >= MIN_KEY_GAP && (self.motion_samples > 1 || self.five_d > 0)
    }
}

/// A motion key: scene time, translation (cm) and rotation of the scene's sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Key {
    pub time: f64,
    pub translation: DVec3,
    pub rotation: DQuat,
}

/// Where a point of the ball's surface is at a key, relative to where it is simulated:
/// the larger of the centre's and a surface point's displacement, in metres.
fn key_error(a: &Key, b: &Key, r: f64) -> f64 {
    let centre = (a.translation - b.translation).length() / CM;
    let angle = a.rotation.angle_between(b.rotation);
    centre + r * angle
}

fn lerp_key(a: &Key, b: &Key, s: f64) -> Key {
    Key {
        time: a.time + (b.time - a.time) * s,
        translation: a.translation.lerp(b.translation, s),
        rotation: a.rotation.slerp(b.rotation, s).normalize(),
    }
}

/// The keys of ball `ball` over [open, close]: at both ends, at every event of the ball
/// inside, and between them as many as the tolerance needs (tested at quarter points).
pub fn motion_keys(tr: &Trajectory, ball: usize, open: f64, close: f64) -> Vec<Key> {
    let r = tr.params.r;
    let key_at = |t: f64, q: DQuat| Key {
        time: t,
        translation: scene_point(&tr.table, tr.centre(ball, t)),
        rotation: scene_rotation(q),
    };
    // The ball's events, and a drop's leaving the rim, touching down and coming to rest.
    let drop_stops = tr.drops[ball]
        .iter()
        .flat_map(|d| [d.depart, d.landed, d.rest_after].map(|tau| d.t0 + tau));
    let mut stops: Vec<f64> = tr.segments[ball]
        .iter()
        .map(|s| s.t0)
        .chain(drop_stops)
        .filter(|&t| t > open && t < close)
        .collect();
    stops.sort_by(f64::total_cmp);
    stops.push(close);
    stops.dedup();
    let mut q = tr.orientation(ball, open);
    let mut now = open;
    let mut keys = vec![key_at(open, q)];
    let mut step = close - open;
    for &stop in &stops {
        // Events closer than the least gap to a key or to the shutter's close (frozen
        // balls pass impulses on within microseconds) are spanned by the next key.
        if stop < close && (stop - now < MIN_KEY_GAP || close - stop < MIN_KEY_GAP) {
            continue;
        }
        while now < stop {
            // A remainder under the least gap is taken into this step.
            let end = if stop - (now + step) < MIN_KEY_GAP {
                stop
            } else {
                now + step
            };
            let checks = [0.25, 0.5, 0.75, 1.0].map(|s| now + (end - now) * s);
            let mut qs = [q; 4];
            let mut qt = q;
            let mut from = now;
            for (k, &t) in checks.iter().enumerate() {
                qt = tr.rotate(ball, qt, from, t);
                qs[k] = qt;
                from = t;
            }
            let last = key_at(end, qs[3]);
            let start = *keys.last().unwrap_or(&last);
            let ok = checks[..3].iter().zip(&qs[..3]).all(|(&t, &qm)| {
                let s = (t - now) / (end - now);
                key_error(&lerp_key(&start, &last, s), &key_at(t, qm), r) <= PLACEMENT_TOLERANCE
            });
            if ok || step <= MIN_KEY_GAP {
                keys.push(last);
                q = qs[3];
                now = end;
                step *= 1.5;
            } else {
                step = (0.5 * (end - now)).max(MIN_KEY_GAP);
            }
        }
    }
    keys
}

fn material_name(id: &str) -> String {
    let safe: String = id
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    format!("ball-{safe}")
}

pub(super) fn rgb(c: [f64; 3], k: f64) -> String {
    format!(
        "r=\"{:.4}\" g=\"{:.4}\" b=\"{:.4}\"",
        c[0] * k,
        c[1] * k,
        c[2] * k
    )
}

fn transforms(translation: DVec3, rotation: DQuat) -> String {
    let (z, y, x) = rotation.to_euler(EulerRot::ZYX);
    format!(
        "<RotateX angle=\"{:.6}\"/> <RotateY angle=\"{:.6}\"/> <RotateZ angle=\"{:.6}\"/> <Translate x=\"{:.6}\" y=\"{:.6}\" z=\"{:.6}\"/>",
        x.to_degrees(),
        y.to_degrees(),
        z.to_degrees(),
        translation.x,
        translation.y,
        translation.z
    )
}

/// The balls' materials and spheres at the moment.
fn balls_xml(tr: &Trajectory, balls: &[Ball], m: &Moment) -> (String, String) {
    let mut materials = String::new();
    let mut shapes = String::new();
    let open = m.time - m.shutter;
    for (i, b) in balls.iter().enumerate() {
        let name = material_name(&b.id);
        // A marked ball's colours are its texture's (see `markings`).
        let texture = markings::texture_file(&b.id);
        let base = if texture.is_some() { [1.0; 3] } else { b.color };
        let _ = writeln!(
            materials,
            "    <Material name=\"{name}\">\n      <Ambient {}/>\n      <Diffuse {}/>\n      <Specular r=\"0.5\" g=\"0.5\" b=\"0.5\" exponent=\"80\"/>\n      <Reflection r=\"0.06\" g=\"0.06\" b=\"0.06\" highlight=\"4\"/>{}\n    </Material>",
            rgb(base, 0.12),
            rgb(base, 0.75),
            texture.map_or(String::new(), |f| format!("\n      <Texture file=\"{f}\"/>"))
        );
        if tr.state(i, open).motion == Motion::Pocketed && tr.drops[i].is_none() {
            continue;
        }
        let radius = CM * tr.params.r;
        let moving = m.blurred() && moves_during(tr, i, open, m.time);
        let _ = writeln!(shapes, "    <!-- {} -->", b.id.replace("--", "- -"));
        if moving {
            let _ = writeln!(
                shapes,
                "    <Sphere radius=\"{radius:.6}\" material=\"{name}\">\n      <Motion>"
            );
            for k in motion_keys(tr, i, open, m.time) {
                let _ = writeln!(
                    shapes,
                    "        <Key time=\"{:.6}\"> {} </Key>",
                    k.time,
                    transforms(k.translation, k.rotation)
                );
            }
            let _ = writeln!(shapes, "      </Motion>\n    </Sphere>");
        } else {
            let q = scene_rotation(tr.orientation(i, m.time));
            let c = scene_point(&tr.table, tr.centre(i, m.time));
            let _ = writeln!(
                shapes,
                "    <Sphere radius=\"{radius:.6}\" material=\"{name}\"> {} </Sphere>",
                transforms(c, q)
            );
        }
    }
    (materials, shapes)
}

/// Whether ball `i` moves or turns at some time in (open, close), on the cloth or
/// dropping into a pocket.
fn moves_during(tr: &Trajectory, i: usize, open: f64, close: f64) -> bool {
    let segs = &tr.segments[i];
    let dropping = tr.drops[i]
        .as_ref()
        .is_some_and(|d| d.t0 < close && d.t0 + d.rest_after > open);
    dropping
        || segs.iter().enumerate().any(|(k, s)| {
            let end = segs.get(k + 1).map_or(f64::INFINITY, |n| n.t0);
            let live = !matches!(s.start.motion, Motion::Stationary | Motion::Pocketed);
            live && s.t0 < close && end > open
        })
}

pub(super) fn render_xml(table: &Table, m: &Moment) -> String {
    let c = &m.camera;
    let eye = scene_point(table, c.eye);
    let at = scene_point(table, c.target);
    let up = frame() * c.up();
    let mut s = String::new();
    let five = if m.five_d > 0 {
        format!(" raytrace5d=\"1\" samples=\"{}\"", m.five_d)
    } else {
        String::new()
    };
    let _ = writeln!(
        s,
        "  <Render width=\"{}\" height=\"{}\" aa=\"{}\"{five} depth=\"3\">",
        m.width,
        m.height,
        u8::from(m.aa)
    );
    let _ = writeln!(
        s,
        "    <Camera fov=\"{:.3}\">\n      <Position x=\"{:.4}\" y=\"{:.4}\" z=\"{:.4}\"/> <LookAt x=\"{:.4}\" y=\"{:.4}\" z=\"{:.4}\"/> <Up x=\"{:.4}\" y=\"{:.4}\" z=\"{:.4}\"/>\n    </Camera>",
        c.fov, eye.x, eye.y, eye.z, at.x, at.y, at.z, up.x, up.y, up.z
    );
    let _ = writeln!(s, "    <Background r=\"0.02\" g=\"0.02\" b=\"0.03\"/>");
    if m.blurred() {
        let _ = writeln!(
            s,
            "    <MotionBlur samples=\"{}\" open=\"{:.6}\" close=\"{:.6}\" ramp=\"{}\" fast=\"{}\"/>",
            m.motion_samples.max(1),
            m.time - m.shutter,
            m.time,
            m.ramp,
            u8::from(m.mask)
        );
    }
    s.push_str("  </Render>\n");
    s
}

/// The RAY text of a moment: `room` (a RAY file whose `<Render>` is replaced) with the
/// balls added. Fails when the room lacks the sections to add them to.
pub fn moment_ray(
    room: &str,
    tr: &Trajectory,
    balls: &[Ball],
    m: &Moment,
) -> Result<String, String> {
    let (materials, shapes) = balls_xml(tr, balls, m);
    let mat_end = room
        .rfind("</Materials>")
        .ok_or("the room file has no </Materials>")?;
    let scene_end = room
        .rfind("</Scene>")
        .ok_or("the room file has no </Scene>")?;
    let render_start = room
        .find("<Render")
        .ok_or("the room file has no <Render>")?;
    let render_end = room
        .rfind("</Render>")
        .map(|i| i + "</Render>".len())
        .ok_or("the room file has no </Render>")?;
    let mut cuts = [
        (mat_end, mat_end, materials),
        (scene_end, scene_end, shapes),
        (
            render_start,
            render_end,
            render_xml(&tr.table, m).trim_start().to_string(),
        ),
    ];
    cuts.sort_by_key(|c| c.0);
    if cuts.windows(2).any(|w| w[0].1 > w[1].0) {
        return Err("the room file's <Render> overlaps its other sections".into());
    }
    let mut out = String::with_capacity(room.len() + 4096);
    // Say what the file is, before the document element.
    let head = room.find("<TurboRAY").filter(|&h| h < mat_end).unwrap_or(0);
    let moving = (0..balls.len())
        .filter(|&i| m.blurred() && moves_during(tr, i, m.time - m.shutter, m.time))
        .count();
    out.push_str(&room[..head]);
    let _ = writeln!(
        out,
        "<!-- The moment t = {:.4} s of a billiard shot (turboray billiard), shutter {:.4} s: {} balls, {moving} moving. -->",
        m.time,
        m.shutter,
        balls.len()
    );
    let mut at = head;
    for (start, end, text) in &cuts {
        out.push_str(&room[at..*start]);
        out.push_str(text);
        at = *end;
    }
    out.push_str(&room[at..]);
    Ok(out)
}
