//! The shot file (a table, its balls, a strike, sample times) and the trajectory file, in
//! JSON and SI units: what `turboray billiard --shot` reads and `--trajectory` writes, and
//! what the game saves and loads.

use glam::{DVec2, DVec3};
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::path::Path;
use turboray::billiard::{Ball, BallState, Params, Shot, Strike, Table, Trajectory};

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct TableFile {
    length: f64,
    width: f64,
    cushion_height: f64,
    pockets: bool,
}

impl Default for TableFile {
    fn default() -> Self {
        let t = Table::default();
        TableFile {
            length: t.length,
            width: t.width,
            cushion_height: t.cushion_height,
            pockets: t.pockets,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ParamsFile {
    #[serde(rename = "R")]
    r: f64,
    m: f64,
    g: f64,
    mu_slide: f64,
    mu_roll: f64,
    mu_spin: f64,
    e_ball: f64,
    e_cushion: f64,
    mu_ball: f64,
    mu_cushion: f64,
}

impl Default for ParamsFile {
    fn default() -> Self {
        ParamsFile::from(&Params::default())
    }
}

impl From<&Params> for ParamsFile {
    fn from(p: &Params) -> Self {
        ParamsFile {
            r: p.r,
            m: p.m,
            g: p.g,
            mu_slide: p.mu_slide,
            mu_roll: p.mu_roll,
            mu_spin: p.mu_spin,
            e_ball: p.e_ball,
            e_cushion: p.e_cushion,
            mu_ball: p.mu_ball,
            mu_cushion: p.mu_cushion,
        }
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BallFile {
    id: String,
    x: f64,
    y: f64,
    #[serde(default = "white")]
    color: [f64; 3],
}

fn white() -> [f64; 3] {
    [1.0, 1.0, 1.0]
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct StrikeFile {
    ball: String,
    speed: f64,
    #[serde(default)]
    angle: f64,
    #[serde(default)]
    a: f64,
    #[serde(default)]
    b: f64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ShotFile {
    #[serde(default)]
    table: TableFile,
    #[serde(default)]
    params: ParamsFile,
    balls: Vec<BallFile>,
    strike: StrikeFile,
    #[serde(default)]
    sample_times: Vec<f64>,
}

/// A shot as read from a file, with the times the trajectory file should sample.
#[derive(Clone, Debug, PartialEq)]
pub struct ShotSpec {
    pub shot: Shot,
    pub sample_times: Vec<f64>,
}

/// Reads a shot file; errors are one line naming the file, and the line and column where
/// the problem is.
pub fn parse(path: &Path, text: &str) -> Result<ShotSpec, String> {
    let name = path.display();
    let f: ShotFile = serde_json::from_str(text).map_err(|e| {
        let what = e.to_string();
        let what = what.split(" at line ").next().unwrap_or(&what).to_string();
        format!("{name}:{}:{}: {what}", e.line(), e.column())
    })?;
    let at = |key: &str| match locate(text, key) {
        Some((l, c)) => format!("{name}:{l}:{c}"),
        None => name.to_string(),
    };
    let balls: Vec<Ball> = f
        .balls
        .iter()
        .map(|b| Ball {
            id: b.id.clone(),
            color: b.color,
            pos: DVec2::new(b.x, b.y),
        })
        .collect();
    let Some(ball) = balls.iter().position(|b| b.id == f.strike.ball) else {
        return Err(format!(
            "{}: strike.ball \"{}\" is not one of the balls' ids",
            at("\"strike\""),
            f.strike.ball
        ));
    };
    let shot = Shot {
        table: Table {
            length: f.table.length,
            width: f.table.width,
            cushion_height: f.table.cushion_height,
            pockets: f.table.pockets,
        },
        params: Params {
            r: f.params.r,
            m: f.params.m,
            g: f.params.g,
            mu_slide: f.params.mu_slide,
            mu_roll: f.params.mu_roll,
            mu_spin: f.params.mu_spin,
            e_ball: f.params.e_ball,
            e_cushion: f.params.e_cushion,
            mu_ball: f.params.mu_ball,
            mu_cushion: f.params.mu_cushion,
        },
        balls,
        strike: Strike {
            ball,
            speed: f.strike.speed,
            angle: f.strike.angle,
            a: f.strike.a,
            b: f.strike.b,
        },
    };
    if let Err(why) = shot.check() {
        return Err(format!("{}: {why}", at(&key_of(&why))));
    }
    if let Some(t) = f
        .sample_times
        .iter()
        .find(|t| !(t.is_finite() && **t >= 0.0))
    {
        return Err(format!(
            "{}: sample_times must be numbers >= 0 (got {t})",
            at("\"sample_times\"")
        ));
    }
    Ok(ShotSpec {
        shot,
        sample_times: f.sample_times,
    })
}

/// The JSON text that best locates a check's complaint: the key it names
/// (`params.mu_slide` → `"mu_slide"`), or the first ball id it quotes.
fn key_of(why: &str) -> String {
    for prefix in ["params.", "table.", "strike."] {
        if let Some(rest) = why.split(prefix).nth(1) {
            let key: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            return format!("\"{key}\"");
        }
    }
    match why.split('"').nth(1) {
        Some(id) => format!("\"{id}\""),
        None => "\"balls\"".into(),
    }
}

/// Line and column (1-based) of the first occurrence of `needle`.
fn locate(text: &str, needle: &str) -> Option<(usize, usize)> {
    let at = text.find(needle)?;
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
    Some((line, col))
}

/// The shot file of a table and strike (the game saves what it plays).
pub fn to_json(spec: &ShotSpec) -> String {
    let s = &spec.shot;
    let f = ShotFile {
        table: TableFile {
            length: s.table.length,
            width: s.table.width,
            cushion_height: s.table.cushion_height,
            pockets: s.table.pockets,
        },
        params: ParamsFile::from(&s.params),
        balls: s
            .balls
            .iter()
            .map(|b| BallFile {
                id: b.id.clone(),
                x: b.pos.x,
                y: b.pos.y,
                color: b.color,
            })
            .collect(),
        strike: StrikeFile {
            ball: s.balls[s.strike.ball].id.clone(),
            speed: s.strike.speed,
            angle: s.strike.angle,
            a: s.strike.a,
            b: s.strike.b,
        },
        sample_times: spec.sample_times.clone(),
    };
    let mut text = serde_json::to_string_pretty(&f).unwrap_or_default();
    text.push('\n');
    text
}

/// A ball's state, with its centre in 3D (over the cloth, or dropping into a pocket).
fn state_json(s: &BallState, centre: DVec3) -> Value {
    json!({
        "pos": [s.pos.x, s.pos.y],
        "centre": [centre.x, centre.y, centre.z],
        "vel": [s.vel.x, s.vel.y],
        "omega": [s.omega.x, s.omega.y, s.omega.z],
        "state": s.motion.name(),
    })
}

fn snapshot(t: f64, states: &[BallState], shot: &Shot, tr: &Trajectory) -> Value {
    let mut balls = Map::new();
    for (i, (b, s)) in shot.balls.iter().zip(states).enumerate() {
        balls.insert(b.id.clone(), state_json(s, tr.centre(i, t)));
    }
    json!({"t": t, "balls": balls})
}

/// The trajectory file: every event, every ball's state just after each event, and the
/// requested samples.
pub fn trajectory_json(spec: &ShotSpec, tr: &Trajectory) -> String {
    let shot = &spec.shot;
    let events: Vec<Value> = tr
        .events
        .iter()
        .map(|e| {
            let ids: Vec<&str> = e.balls.iter().map(|&i| shot.balls[i].id.as_str()).collect();
            let mut v = json!({"t": e.t, "kind": e.kind.name(), "balls": ids});
            if let turboray::billiard::EventKind::BallCushion(c) = e.kind {
                v["cushion"] = json!(c.name());
            }
            v
        })
        .collect();
    // Every ball's state after every event: the bulk of the file, so each snapshot is made
    // as it is written, never all held as values at once.
    let states = Lazy(tr.events.len(), |k: usize| {
        snapshot(tr.events[k].t, &tr.states_after(k), shot, tr)
    });
    let samples: Vec<Value> = spec
        .sample_times
        .iter()
        .map(|&t| snapshot(t, &tr.states(t), shot, tr))
        .collect();
    // Each potted ball's drop: when it went in, left the rim and came to rest, and where.
    let drops: Vec<Value> = tr
        .drops
        .iter()
        .enumerate()
        .filter_map(|(i, d)| {
            let d = d.as_ref()?;
            let rest = d.rest();
            Some(json!({
                "ball": shot.balls[i].id,
                "t": d.t0,
                "leaves_rim": d.t0 + d.depart,
                "at_rest": d.t0 + d.rest_after,
                "rest": [rest.x, rest.y, rest.z],
            }))
        })
        .collect();
    // The keys in the order a JSON object of them would have (sorted).
    #[derive(Serialize)]
    struct File<S: Serialize> {
        drops: Vec<Value>,
        events: Vec<Value>,
        samples: Vec<Value>,
        states: S,
    }
    let file = File {
        drops,
        events,
        samples,
        states,
    };
    let mut text = serde_json::to_string_pretty(&file).unwrap_or_default();
    text.push('\n');
    text
}

/// A JSON array of `.0` values, the k-th made by `.1(k)` when it is written.
struct Lazy<F>(usize, F);

impl<F: Fn(usize) -> Value> Serialize for Lazy<F> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeSeq;
        let mut seq = s.serialize_seq(Some(self.0))?;
        for k in 0..self.0 {
            seq.serialize_element(&(self.1)(k))?;
        }
        seq.end()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lazy_array_is_written_as_the_array_of_its_values() {
        let f = |k: usize| json!({"k": k, "half": k as f64 / 2.0});
        let all: Vec<Value> = (0..5).map(f).collect();
        for pretty in [false, true] {
            let (a, b) = if pretty {
                (
                    serde_json::to_string_pretty(&Lazy(5, f)).unwrap(),
                    serde_json::to_string_pretty(&all).unwrap(),
                )
            } else {
                (
                    serde_json::to_string(&Lazy(5, f)).unwrap(),
                    serde_json::to_string(&all).unwrap(),
                )
            };
            assert_eq!(a, b);
        }
        assert_eq!(serde_json::to_string(&Lazy(0, f)).unwrap(), "[]");
    }

    const EXAMPLE: &str = r#"{"table": {"length": 2.54, "width": 1.27, "cushion_height": 0.0366, "pockets": false},
 "params": {"R": 0.028575, "m": 0.17, "g": 9.81, "mu_slide": 0.2, "mu_roll": 0.01,
            "mu_spin": 0.044, "e_ball": 0.95, "e_cushion": 0.85, "mu_ball": 0.05,
            "mu_cushion": 0.2},
 "balls": [{"id": "cue", "x": 0.6, "y": 0.635, "color": [1, 1, 1]}],
 "strike": {"ball": "cue", "speed": 1.5, "angle": 0, "a": 0, "b": 0},
 "sample_times": [0.5, 1.0]}"#;

    #[test]
    fn the_documented_example_parses_to_the_defaults() {
        let s = parse(Path::new("shot.json"), EXAMPLE).unwrap();
        assert_eq!(s.shot.params, Params::default());
        assert_eq!(s.shot.table, Table::default());
        assert_eq!(s.sample_times, [0.5, 1.0]);
        // Only balls and strike are required.
        let short = r#"{"balls": [{"id": "cue", "x": 0.6, "y": 0.6}],
                        "strike": {"ball": "cue", "speed": 1}}"#;
        let t = parse(Path::new("s.json"), short).unwrap();
        assert_eq!(t.shot.params, Params::default());
        // Saved and read back: the same shot.
        let again = parse(Path::new("x.json"), &to_json(&s)).unwrap();
        assert_eq!(again, s);
    }

    #[test]
    fn bad_files_name_line_and_column() {
        let e = parse(Path::new("s.json"), "{\"balls\": [}").unwrap_err();
        assert!(e.starts_with("s.json:1:"), "{e}");
        let bad = EXAMPLE.replace("\"mu_roll\": 0.01", "\"mu_roll\": -1");
        let e = parse(Path::new("s.json"), &bad).unwrap_err();
        assert!(e.starts_with("s.json:2:"), "{e}");
        assert!(e.contains("mu_roll"), "{e}");
        let typo = EXAMPLE.replace("\"mu_spin\"", "\"mu_spun\"");
        let e = parse(Path::new("s.json"), &typo).unwrap_err();
        assert!(e.contains("mu_spun") && e.starts_with("s.json:3:"), "{e}");
        let off = EXAMPLE.replace("\"x\": 0.6", "\"x\": 3.0");
        let e = parse(Path::new("s.json"), &off).unwrap_err();
        assert!(
            e.contains("not on the table") && e.starts_with("s.json:5:"),
            "{e}"
        );
        let who = EXAMPLE.replace("\"ball\": \"cue\"", "\"ball\": \"eight\"");
        assert!(parse(Path::new("s.json"), &who)
            .unwrap_err()
            .contains("eight"));
    }
}
