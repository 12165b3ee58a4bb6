//! A moment of a shot as a RAY scene: it parses, renders, and its motion keys follow the
//! simulated path (rolling included) within the tolerance.

mod common;

use glam::{DQuat, DVec2, DVec3, Quat};
use std::path::Path;
use turboray::billiard::export::{
    moment_ray, room_ray, scene_point, scene_rotation, Moment, Preset, KEY_TOLERANCE, MIN_KEY_GAP,
};
use turboray::billiard::{simulate, Ball, Params, Shot, Strike, Table, Trajectory};
use turboray::scene::transform::{MotionPath, Rigid, Transform};
use turboray::scene::SceneDesc;

fn ball(id: &str, x: f64, y: f64, c: [f64; 3]) -> Ball {
    Ball {
        id: id.into(),
        color: c,
        pos: DVec2::new(x, y),
    }
}

/// A draw shot into a ball, which then runs into a third: sliding, rolling, spin, events
/// inside the shutter.
fn played() -> (Shot, Trajectory) {
    let shot = Shot {
        table: Table::default(),
        params: Params::default(),
        balls: vec![
            ball("cue", 0.6, 0.635, [1.0, 1.0, 1.0]),
            ball("purple", 1.5, 0.66, [0.45, 0.08, 0.6]),
            ball("red", 1.9, 0.3, [0.85, 0.05, 0.05]),
        ],
        strike: Strike {
            ball: 0,
            speed: 2.5,
            angle: 0.0,
            a: 0.2,
            b: -0.3,
        },
    };
    let tr = simulate(&shot).unwrap();
    (shot, tr)
}

fn moment(time: f64, shutter: f64) -> Moment {
    Moment {
        time,
        shutter,
        camera: Preset::Corner.camera(&Table::default()),
        width: 48,
        height: 30,
        aa: false,
        motion_samples: 4,
        mask: false,
        five_d: 0,
        ramp: 0.0,
    }
}

fn export(shot: &Shot, tr: &Trajectory, m: &Moment) -> SceneDesc {
    let room = room_ray(&shot.table, &shot.params);
    let text = moment_ray(&room, tr, &shot.balls, m).unwrap();
    turboray::format::parse_str(Path::new("moment.ray"), &text).unwrap_or_else(|e| panic!("{e}"))
}

fn path_of(desc: &SceneDesc, id: &str) -> Option<MotionPath> {
    let shape = desc
        .shapes
        .iter()
        .find(|s| desc.materials[s.material].name == format!("ball-{id}"))?;
    let keys = shape.motion.as_ref()?;
    Some(MotionPath {
        times: keys.iter().map(|k| k.time).collect(),
        keys: keys
            .iter()
            .map(|k| Rigid::from_list(&k.transforms))
            .collect(),
    })
}

fn to_d(q: Quat) -> DQuat {
    DQuat::from_xyzw(q.x as f64, q.y as f64, q.z as f64, q.w as f64)
}

#[test]
fn motion_keys_follow_the_simulated_path_within_the_tolerance() {
    let (shot, tr) = played();
    let collision = tr
        .events
        .iter()
        .find(|e| e.balls.len() == 2)
        .map(|e| e.t)
        .unwrap();
    // The shutter spans the first collision.
    let m = moment(collision + 0.15, 0.3);
    let desc = export(&shot, &tr, &m);
    let r = shot.params.r;
    let mut checked = 0;
    for (i, b) in shot.balls.iter().enumerate().take(2) {
        let path = path_of(&desc, &b.id).expect("a moving ball has keys");
        for k in 0..=600 {
            let t = m.time - m.shutter + m.shutter * k as f64 / 600.0;
            let key = path.at(t as f32);
            let want = scene_point(&tr.table, tr.state(i, t).pos.extend(r));
            let centre = (key.translation.as_dvec3() - want).length() / 100.0;
            let q = scene_rotation(tr.orientation(i, t));
            let turn = to_d(key.rotation).angle_between(q) * r;
            assert!(
                centre + turn <= KEY_TOLERANCE,
                "{} at {t}: centre off by {centre} m, surface by {turn} m",
                b.id
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 1202);
    // The ball at rest all along has no keys.
    assert!(path_of(&desc, "red").is_none());
}

#[test]
fn a_moment_with_nothing_moving_is_the_same_with_and_without_blur() {
    let (shot, tr) = played();
    let after = tr.end_time() + 1.0;
    let blurred = export(&shot, &tr, &moment(after, 0.5));
    let still = export(&shot, &tr, &moment(after, 0.0));
    assert!(!blurred.has_dynamic_objects());
    let a = common::render_desc(&blurred, 2).1;
    let b = common::render_desc(&still, 2).1;
    assert_eq!(a.film.to_rgb8(), b.film.to_rgb8());
}

#[test]
fn moving_balls_are_blurred() {
    let (shot, tr) = played();
    let top = |shutter: f64| Moment {
        camera: Preset::Top.camera(&shot.table),
        width: 128,
        height: 72,
        ..moment(0.3, shutter)
    };
    let render = |m: &Moment| {
        common::render_desc(&export(&shot, &tr, m), 2)
            .1
            .film
            .to_rgb8()
    };
    let (blurred, still) = (render(&top(0.25)), render(&top(0.0)));
    // The cue ball covers 0.5 m of its path while the shutter is open, some 25 pixels of
    // this view: its light is spread along a streak where the still shows felt. The same
    // shutter over a table at rest differs only by the soft shadows' noise.
    let spread =
        |a: &[u8], b: &[u8]| -> u64 { a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as u64).sum() };
    let moving = spread(&blurred, &still);
    let later = |shutter: f64| Moment {
        time: tr.end_time() + 1.0,
        ..top(shutter)
    };
    let resting = spread(&render(&later(0.25)), &render(&later(0.0)));
    assert!(
        moving > 2000 && moving > 10 * resting,
        "moving {moving}, at rest {resting}"
    );
}

#[test]
fn the_bundled_room_is_the_generated_one() {
    let t = Table::default();
    let text = room_ray(&t, &Params::default());
    let bundled = std::fs::read_to_string("scenes/billiard-room.ray").unwrap();
    if std::env::var_os("UPDATE_SCENES").is_some() {
        std::fs::write("scenes/billiard-room.ray", &text).unwrap();
    } else {
        assert_eq!(
            bundled, text,
            "scenes/billiard-room.ray is out of date: UPDATE_SCENES=1 cargo test --test billiard_export"
        );
    }
    let desc = turboray::format::parse_str(Path::new("room.ray"), &text).unwrap();
    assert!(desc.lights.len() >= 2);
    // The felt's corners are the playing surface's.
    let c = scene_point(&t, DVec3::ZERO);
    assert_eq!(c, DVec3::new(-127.0, 0.0, 63.5));
}

#[test]
fn the_frame_change_is_a_rotation_keeping_spin_senses() {
    // A ball rolling along +x (simulation) turns about +y; in the scene +x stays +x and the
    // turn's axis is the scene's −z.
    let q = DQuat::from_axis_angle(DVec3::Y, 0.3);
    let s = scene_rotation(q);
    let (axis, angle) = s.to_axis_angle();
    assert!((angle - 0.3).abs() < 1e-12);
    assert!((axis - DVec3::NEG_Z).length() < 1e-12);
    // The transforms written for a key rebuild its rotation.
    let list = [
        Transform::RotateX(10.0),
        Transform::RotateY(-20.0),
        Transform::RotateZ(30.0),
    ];
    let r = Rigid::from_list(&list).rotation;
    let (z, y, x) = r.to_euler(glam::EulerRot::ZYX);
    assert!((x.to_degrees() - 10.0).abs() < 1e-4);
    assert!((y.to_degrees() + 20.0).abs() < 1e-4);
    assert!((z.to_degrees() - 30.0).abs() < 1e-4);
}

/// The fifteen-ball break: frozen balls pass impulses on within microseconds, so events
/// crowd the shutter.
fn break_shot() -> (Shot, Trajectory) {
    let table = Table::default();
    let params = Params::default();
    let shot = Shot {
        balls: turboray::billiard::layouts::rack(&table, &params),
        table,
        params,
        strike: Strike {
            ball: 0,
            speed: 3.5,
            angle: 0.0,
            a: 0.0,
            b: 0.0,
        },
    };
    let tr = simulate(&shot).unwrap();
    (shot, tr)
}

#[test]
fn crowded_events_still_give_keys_in_order_on_the_path() {
    let (shot, tr) = break_shot();
    let first = tr
        .events
        .iter()
        .find(|e| e.balls.len() == 2)
        .map(|e| e.t)
        .unwrap();
    let r = shot.params.r;
    let mut checked = 0;
    for (after, shutter) in [(0.0, 0.1), (0.05, 0.1), (0.3, 0.3), (1.0, 0.5)] {
        let m = moment(first + after, shutter);
        // It parses: keys come in time order as written (to the microsecond) and read.
        let desc = export(&shot, &tr, &m);
        for (i, b) in shot.balls.iter().enumerate() {
            let Some(path) = path_of(&desc, &b.id) else {
                continue;
            };
            for w in path.times.windows(2) {
                let gap = f64::from(w[1] - w[0]);
                assert!(gap >= 0.99 * MIN_KEY_GAP, "{} keys {gap} s apart", b.id);
            }
            for k in 0..=100 {
                let t = m.time - m.shutter + m.shutter * k as f64 / 100.0;
                let key = path.at(t as f32);
                let want = scene_point(&tr.table, tr.state(i, t).pos.extend(r));
                let centre = (key.translation.as_dvec3() - want).length() / 100.0;
                let turn =
                    to_d(key.rotation).angle_between(scene_rotation(tr.orientation(i, t))) * r;
                assert!(
                    centre + turn <= KEY_TOLERANCE,
                    "{} at {t}: centre off by {centre} m, surface by {turn} m",
                    b.id
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 2000, "{checked} checks");
}

#[test]
fn numbered_balls_carry_their_markings_and_named_ones_stay_plain() {
    let (shot, tr) = break_shot();
    let room = room_ray(&shot.table, &shot.params);
    let text = moment_ray(&room, &tr, &shot.balls, &moment(0.0, 0.0)).unwrap();
    let desc = turboray::format::parse_str(Path::new("moment.ray"), &text).unwrap();
    let texture = |id: &str| {
        let m = desc
            .materials
            .iter()
            .find(|m| m.name == format!("ball-{id}"))
            .expect("the ball's material");
        match &m.texture {
            Some(turboray::scene::TextureDesc::Image { file, .. }) => Some(file.written.clone()),
            _ => None,
        }
    };
    assert_eq!(texture("cue"), None);
    for n in 1..=15 {
        assert_eq!(
            texture(&n.to_string()).as_deref(),
            Some(format!("billiard-ball-{n}.png").as_str())
        );
    }
    let (plain, plain_tr) = played();
    let text = moment_ray(&room, &plain_tr, &plain.balls, &moment(0.0, 0.0));
    assert!(!text.unwrap().contains("<Texture"));
}

#[test]
fn pockets_open_the_cloth_and_the_cushions_over_cups() {
    let params = Params::default();
    let table = Table {
        pockets: true,
        ..Default::default()
    };
    let desc =
        turboray::format::parse_str(Path::new("room.ray"), &room_ray(&table, &params)).unwrap();
    let material = |name: &str| desc.materials.iter().position(|m| m.name == name).unwrap();
    let (pocket, cushion) = (material("pocket"), material("cushion"));
    let triangles = |m: usize| -> Vec<[glam::Vec3; 3]> {
        desc.shapes
            .iter()
            .filter(|s| s.material == m)
            .filter_map(|s| match &s.kind {
                turboray::scene::ShapeKind::Triangle { vertices } => Some(vertices.map(|v| v.p)),
                _ => None,
            })
            .collect()
    };
    let holes: Vec<(DVec3, f64)> = table
        .pockets(&params)
        .iter()
        .map(|(c, r)| (scene_point(&table, c.extend(0.0)), 100.0 * r))
        .collect();
    assert_eq!(holes.len(), 6);
    // Each hole is open in the cloth, over a cup 12 cm deep hugging its circle.
    let felt = triangles(material("felt"));
    let covers = |t: &[glam::Vec3; 3], x: f64, z: f64| {
        let e = |a: glam::Vec3, b: glam::Vec3| {
            (b.x as f64 - a.x as f64) * (z - a.z as f64)
                - (b.z as f64 - a.z as f64) * (x - a.x as f64)
        };
        let s = [e(t[0], t[1]), e(t[1], t[2]), e(t[2], t[0])];
        s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0)
    };
    let cups = triangles(pocket);
    assert_eq!(cups.len(), 6 * 3 * turboray::billiard::deck::SEGMENTS);
    for (c, r) in &holes {
        for k in 0..24 {
            let a = std::f64::consts::TAU * k as f64 / 24.0;
            for f in [0.0, 0.5, 0.95] {
                let (x, z) = (c.x + f * r * a.cos(), c.z + f * r * a.sin());
                assert!(
                    !felt.iter().any(|t| covers(t, x, z)),
                    "cloth over the pocket at {c}, at ({x}, {z})"
                );
            }
        }
        let own: Vec<_> = cups
            .iter()
            .filter(|t| {
                t.iter()
                    .all(|v| (v.as_dvec3() - *c).with_y(0.0).length() < 1.02 * r)
            })
            .collect();
        assert_eq!(
            own.len(),
            3 * turboray::billiard::deck::SEGMENTS,
            "the cup at {c}"
        );
        let depth = own
            .iter()
            .flat_map(|t| t.iter())
            .map(|v| v.y)
            .fold(0.0f32, f32::min);
        assert!((depth + 12.0).abs() < 1e-4, "{depth}");
    }
    // No cushion reaches into a pocket's circle, and the cushions are cut into six.
    for t in triangles(cushion) {
        for v in t {
            for (c, r) in &holes {
                let d = (DVec3::new(v.x as f64, c.y, v.z as f64) - *c).length();
                assert!(
                    d >= r - 1e-3,
                    "a cushion corner {v} inside the pocket at {c}"
                );
            }
        }
    }
    assert_eq!(triangles(cushion).len(), 6 * 12);
    // At each pocket both cushion ends run along its circle, from the face to the back
    // (the jaws), at the bottom and the top: eight corners on the circle.
    for (c, r) in &holes {
        let mut on: Vec<[i64; 3]> = triangles(cushion)
            .iter()
            .flatten()
            .filter(|v| ((v.as_dvec3() - *c).with_y(0.0).length() - r).abs() < 1e-3)
            .map(|v| [v.x, v.y, v.z].map(|x| (x * 1e3).round() as i64))
            .collect();
        on.sort();
        on.dedup();
        assert_eq!(on.len(), 8, "the jaws at {c}: {on:?}");
    }
}

/// A shot that pots ball "9" in the corner pocket at (length, 0).
fn pot_shot() -> (Shot, Trajectory) {
    let p = Params::default();
    let table = Table {
        pockets: true,
        ..Table::default()
    };
    let (pocket, object, cue) = (
        DVec2::new(table.length, 0.0),
        DVec2::new(2.2, 0.3),
        DVec2::new(1.5, 0.62),
    );
    let ghost = object - 2.0 * p.r * (pocket - object).normalize();
    let aim = ghost - cue;
    let shot = Shot {
        table,
        params: p,
        balls: vec![
            ball("cue", cue.x, cue.y, [1.0, 1.0, 1.0]),
            ball("9", object.x, object.y, [0.9, 0.7, 0.1]),
        ],
        strike: Strike {
            ball: 0,
            speed: 1.6,
            angle: aim.y.atan2(aim.x).to_degrees(),
            a: 0.0,
            b: 0.0,
        },
    };
    let tr = simulate(&shot).unwrap();
    (shot, tr)
}

#[test]
fn a_potted_ball_drops_into_its_cup_and_stays_there() {
    let (shot, tr) = pot_shot();
    let r = shot.params.r;
    let d = tr.drops[1].clone().expect("the 9 goes in");
    assert!(tr.drops[0].is_none(), "the cue ball stays on the table");
    // A shutter from before the capture to after the rest: keys follow the drop.
    let m = moment(d.t0 + d.rest_after + 0.02, d.rest_after + 0.05);
    let desc = export(&shot, &tr, &m);
    let path = path_of(&desc, "9").expect("a dropping ball has keys");
    let mut lowest = f64::INFINITY;
    for k in 0..=600 {
        let t = m.time - m.shutter + m.shutter * k as f64 / 600.0;
        let key = path.at(t as f32);
        let want = scene_point(&tr.table, tr.centre(1, t));
        let centre = (key.translation.as_dvec3() - want).length() / 100.0;
        let turn = to_d(key.rotation).angle_between(scene_rotation(tr.orientation(1, t))) * r;
        assert!(
            centre + turn <= KEY_TOLERANCE,
            "at {t}: centre off by {centre} m, surface by {turn} m"
        );
        lowest = lowest.min(want.y);
    }
    let floor = 100.0 * (r - turboray::billiard::drop::CUP_DEPTH);
    assert!(
        (lowest - floor).abs() < 1e-6,
        "lowest {lowest} cm, floor at {floor}"
    );
    // It turned as it went over the rim.
    let (before, after) = (
        tr.orientation(1, d.t0),
        tr.orientation(1, d.t0 + d.rest_after),
    );
    assert!(before.angle_between(after) > 0.5);
    // Later, still, on the cup's floor.
    let later = export(&shot, &tr, &moment(d.t0 + 5.0, 0.0));
    let sphere = later
        .shapes
        .iter()
        .find(|s| later.materials[s.material].name == "ball-9")
        .expect("a ball in a cup is drawn");
    let at = Rigid::from_list(&sphere.transforms).translation.as_dvec3();
    let want = scene_point(&tr.table, d.rest());
    assert!(
        (at - want).length() < 1e-4 && (at.y - floor).abs() < 1e-4,
        "{at}"
    );
}
