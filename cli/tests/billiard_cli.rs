//! `turboray billiard` without a terminal: shot file in, trajectory or moment scene out.

use std::path::PathBuf;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_turboray"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("turboray-billiard-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The README's example shot.
const SHOT: &str = r#"{"table": {"length": 2.54, "width": 1.27, "cushion_height": 0.0366, "pockets": false},
 "params": {"R": 0.028575, "m": 0.17, "g": 9.81, "mu_slide": 0.2, "mu_roll": 0.01,
            "mu_spin": 0.044, "e_ball": 0.95, "e_cushion": 0.85, "mu_ball": 0.05,
            "mu_cushion": 0.2},
 "balls": [{"id": "cue", "x": 0.6, "y": 0.635, "color": [1, 1, 1]}],
 "strike": {"ball": "cue", "speed": 1.5, "angle": 0, "a": 0, "b": 0},
 "sample_times": [0.5, 1.0]}"#;

fn simulate(text: &str, name: &str) -> (std::process::Output, PathBuf) {
    let shot = tmp(&format!("{name}.json"));
    std::fs::write(&shot, text).unwrap();
    let out = tmp(&format!("{name}-trajectory.json"));
    let o = bin()
        .args(["billiard", "--shot"])
        .arg(&shot)
        .arg("--trajectory")
        .arg(&out)
        .output()
        .unwrap();
    (o, out)
}

#[test]
fn the_example_shot_gives_the_documented_trajectory() {
    let (o, out) = simulate(SHOT, "example");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let kinds: Vec<&str> = v["events"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["kind"].as_str().unwrap())
        .collect();
    // 1.5 m/s rolls 5.9 m: it meets the far cushion, slides, rolls again, and stops.
    assert_eq!(kinds[..3], ["strike", "sliding_rolling", "ball_cushion"]);
    assert_eq!(*kinds.last().unwrap(), "rolling_stationary");
    let t1 = v["events"][1]["t"].as_f64().unwrap();
    let expect = 2.0 * 1.5 / (7.0 * 0.2 * 9.81);
    assert!((t1 - expect).abs() < 1e-12 * expect);
    // One state per event, the samples at the asked times.
    assert_eq!(v["states"].as_array().unwrap().len(), kinds.len());
    let s = &v["samples"][0];
    assert_eq!(s["t"], 0.5);
    let cue = &s["balls"]["cue"];
    assert_eq!(cue["state"], "rolling");
    assert_eq!(cue["pos"].as_array().unwrap().len(), 2);
    assert_eq!(cue["omega"].as_array().unwrap().len(), 3);
    // The same shot again: the same file, byte for byte.
    let (_, again) = simulate(SHOT, "example-again");
    assert_eq!(std::fs::read(&again).unwrap(), text.as_bytes());
}

#[test]
fn a_bad_shot_file_exits_2_naming_line_and_column() {
    let bad = SHOT.replace("\"mu_roll\": 0.01", "\"mu_roll\": -0.01");
    let (o, out) = simulate(&bad, "bad");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.contains("bad.json:2:") && err.contains("mu_roll"),
        "{err}"
    );
    assert!(!out.exists());
    let (o, _) = simulate("{\"balls\": [", "truncated");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("truncated.json:1:"));
    let overlap = SHOT.replace(
        r#"[{"id": "cue", "x": 0.6, "y": 0.635, "color": [1, 1, 1]}]"#,
        r#"[{"id": "cue", "x": 0.6, "y": 0.635}, {"id": "two", "x": 0.61, "y": 0.635}]"#,
    );
    let (o, _) = simulate(&overlap, "overlap");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("overlap"));
}

#[test]
fn an_exported_moment_renders() {
    let shot = tmp("moment.json");
    std::fs::write(&shot, SHOT).unwrap();
    let scene = tmp("moment.ray");
    let o = bin()
        .args(["billiard", "--shot"])
        .arg(&shot)
        .arg("--export")
        .arg(&scene)
        .args(["--moment", "0.4", "--shutter", "0.2", "--size", "64x40"])
        .args(["--motion-samples", "4", "--camera", "top"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(text.contains("<Motion>") && text.contains("<MotionBlur"));
    let png = tmp("moment.png");
    let r = bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&png)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(image::open(&png).unwrap().width(), 64);
    // A shutter longer than the moment is refused.
    let o = bin()
        .args(["billiard", "--shot"])
        .arg(&shot)
        .arg("--export")
        .arg(tmp("never.ray"))
        .args(["--moment", "0.1", "--shutter", "0.2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn without_a_terminal_the_game_explains_itself() {
    // No arguments: the help (the game opens only in a terminal).
    let o = bin().output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stdout).contains("billiard"));
    let o = bin().arg("billiard").output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("needs a terminal"));
}

#[test]
fn the_bundled_motion_figures_are_the_recorded_shot() {
    // scenes/billiard-figures.sh makes figures 55-58 from scenes/billiard-shot.json: the
    // bundled files are exactly what it writes.
    let scenes = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes"));
    let out = tmp("figures");
    std::fs::create_dir_all(&out).unwrap();
    let o = Command::new("sh")
        .arg(scenes.join("billiard-figures.sh"))
        .arg(env!("CARGO_BIN_EXE_turboray"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "motion-classic.ray",
        "motion-blur.ray",
        "motion-mask.ray",
        "motion-5d.ray",
    ] {
        let made = std::fs::read_to_string(out.join(f)).unwrap();
        let bundled = std::fs::read_to_string(scenes.join(f)).unwrap();
        assert!(
            made == bundled,
            "scenes/{f} is not what billiard-figures.sh writes"
        );
    }
}

#[test]
fn a_break_exports_its_balls_markings_beside_the_scene() {
    // The bundled break: fifteen numbered balls, events microseconds apart.
    let shot = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/billiard-break.json");
    let dir = tmp("break");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("break.ray");
    let o = bin()
        .args(["billiard", "--shot", shot, "--export"])
        .arg(&scene)
        .args(["--moment", "0.45", "--shutter", "0.1", "--size", "64x40"])
        .args(["--motion-samples", "2", "--light-samples", "1"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for n in 1..=15 {
        let png = dir.join(format!("billiard-ball-{n}.png"));
        let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert_eq!((img.width(), img.height()), (512, 256));
    }
    assert!(!dir.join("billiard-ball-cue.png").exists());
    let r = bin()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(dir.join("break.png"))
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}

#[test]
fn the_bundled_pot_drops_the_nine_into_a_corner_pocket() {
    // The README's pot: the 9 goes into the pocket at (length, 0) and lies in its cup.
    let shot = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenes/billiard-pot.json");
    let (o, out) = simulate(&std::fs::read_to_string(shot).unwrap(), "pot");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let tr: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let pots: Vec<_> = tr["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "pocket")
        .collect();
    assert_eq!(pots.len(), 1, "{pots:?}");
    assert_eq!(pots[0]["balls"], serde_json::json!(["9"]));
    // The file says where it lies: 12 cm down, a radius over the cup's floor.
    let drop = &tr["drops"][0];
    assert_eq!(drop["ball"], "9");
    assert_eq!(drop["t"], pots[0]["t"]);
    let rest_z = drop["rest"][2].as_f64().unwrap();
    assert!((rest_z - (0.028575 - 0.12)).abs() < 1e-9, "{drop}");
    let last = tr["states"].as_array().unwrap().last().unwrap();
    assert_eq!(last["balls"]["9"]["centre"], drop["rest"]);
    assert!(drop["at_rest"].as_f64().unwrap() > drop["t"].as_f64().unwrap());
    let dir = tmp("pot");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("pot.ray");
    let o = bin()
        .args(["billiard", "--shot", shot, "--export"])
        .arg(&scene)
        .args(["--moment", "3", "--size", "64x40"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // At rest in the cup, its centre a ball's radius over the cup's floor, 12 cm down.
    let text = std::fs::read_to_string(&scene).unwrap();
    let nine = text.split("<!-- 9 -->").nth(1).unwrap();
    let y = nine
        .split("y=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    assert!(
        (y.parse::<f64>().unwrap() - (2.8575 - 12.0)).abs() < 1e-4,
        "{y}"
    );
}
