//! The `turboray` binary as a user runs it: outputs, exit codes and messages.

#[path = "../../tests/common/mod.rs"]
mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_turboray"))
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("turboray-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn scene(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenes")
        .join(name)
}

#[test]
fn render_writes_png_and_stats() {
    let out = tmp("sharp.png");
    let stats = tmp("sharp.json");
    let o = bin()
        .args(["render"])
        .arg(scene("sharp-shadows.ray"))
        .arg("-o")
        .arg(&out)
        .arg("--stats")
        .arg(&stats)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (640, 480));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    for k in ["width", "height", "threads", "seed", "build_s", "render_s"] {
        assert!(s.get(k).is_some(), "{k}");
    }
    assert_eq!(s["rays"]["primary"], 640 * 480);
    let rays = &s["rays"];
    let sum: u64 = ["primary", "shadow", "reflected", "refracted", "mask"]
        .iter()
        .map(|k| rays[k].as_u64().unwrap())
        .sum();
    assert_eq!(rays["total"].as_u64().unwrap(), sum);
    for k in ["probe_rays", "saved_rays", "lit", "shadowed", "penumbra"] {
        assert!(s["shadow_prediction"][k].is_u64());
    }
    assert!(s["motion_mask"]["coverage"].is_number());
    assert_eq!(s["accel"]["kind"], "bvh");
    assert!(s["accel"]["nodes"].as_u64().unwrap() > 0);
    assert_eq!(s["threads"], 2);
    // The summary line names time, rays and Mrays/s.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("rays") && err.contains("Mrays/s"), "{err}");
    // No temporary file of this render is left next to the image (other tests write
    // their own into the same folder meanwhile).
    let leftovers: Vec<_> = std::fs::read_dir(out.parent().unwrap())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.contains(".tmp-") && name.starts_with(".sharp.")
        })
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn thesis_form_renders_like_render() {
    let a = tmp("a.png");
    let b = tmp("b.png");
    let o = bin()
        .arg(scene("mirror-spheres.ray"))
        .arg(&a)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .arg("render")
        .arg(scene("mirror-spheres.ray"))
        .arg("-o")
        .arg(&b)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(o.stderr.is_empty(), "--quiet prints nothing");
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
}

#[test]
fn exr_output_is_linear_float() {
    let out = tmp("g.exr");
    let o = bin()
        .arg("render")
        .arg(scene("glass-sphere.ray"))
        .arg("-o")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let img = image::open(&out).unwrap().to_rgb32f();
    assert_eq!(img.dimensions(), (640, 480));
}

#[test]
fn bad_scene_exits_2_with_file_line_col() {
    let bad = tmp("bad.ray");
    std::fs::write(&bad, "<TurboRAY>\n  <Materials/>\n  <Scene>\n    <Sphere radius=\"-1\" material=\"x\"/>\n  </Scene>\n  <Render width=\"4\" height=\"4\"/>\n</TurboRAY>\n").unwrap();
    let out = tmp("never.png");
    let o = bin()
        .arg("render")
        .arg(&bad)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    let first = err.lines().next().unwrap();
    assert_eq!(
        first,
        format!(
            "error: {}:4:13: `radius` of <Sphere> must be greater than 0, not -1",
            bad.display()
        )
    );
    assert!(!out.exists(), "no image for a refused scene");
}

#[test]
fn unreadable_inputs_exit_2() {
    let out = tmp("x.png");
    let o = bin()
        .arg("render")
        .arg("/nonexistent/scene.ray")
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr)
        .starts_with("error: /nonexistent/scene.ray: cannot read"));
    let o = bin()
        .arg("render")
        .arg(std::env::temp_dir())
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin()
        .arg("render")
        .arg(scene("sharp-shadows.ray"))
        .arg("-o")
        .arg(tmp("x.bmp"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin().arg("render").output().unwrap();
    assert_eq!(o.status.code(), Some(2), "usage error");
}

#[test]
fn trace_kernel_round_trip() {
    let mesh = tmp("quad.obj");
    std::fs::write(
        &mesh,
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let rays = tmp("q.rays");
    let mut bytes = Vec::new();
    // ox oy oz tmin dx dy dz tmax
    let recs: [[f32; 8]; 8] = [
        [0.75, 0.25, 1.0, 0.0, 0.0, 0.0, -2.0, 10.0], // hits triangle 0 at t = 0.5 (d not unit)
        [0.25, 0.75, 1.0, 0.0, 0.0, 0.0, -1.0, 10.0], // triangle 1 at t = 1
        [2.0, 2.0, 1.0, 0.0, 0.0, 0.0, -1.0, 10.0],   // miss
        [0.25, 0.75, 1.0, 0.0, 0.0, 0.0, -1.0, 0.5],  // beyond tmax: miss
        [0.25, 0.75, 1.0, 0.0, 0.0, 0.0, -1.0, 1.0],  // at tmax (the interval is closed): hit
        [0.25, 0.75, 1.0, 0.0, f32::NAN, 0.0, -1.0, 10.0], // NaN direction: miss
        [f32::INFINITY, 0.75, 1.0, 0.0, 0.0, 0.0, -1.0, 10.0], // infinite origin: miss
        [0.25, 0.75, 1.0, 2.0, 0.0, 0.0, -1.0, 1.0],  // tmin > tmax: miss
    ];
    for r in recs {
        for v in r {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(&rays, &bytes).unwrap();
    for accel in ["bvh8", "bvh", "kdtree", "none"] {
        let hits = tmp(&format!("q-{accel}.hits"));
        let o = bin()
            .arg("trace")
            .arg(&mesh)
            .arg(&rays)
            .arg(&hits)
            .args(["--accel", accel])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let line = String::from_utf8_lossy(&o.stdout);
        let j: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
        assert_eq!(j["tris"], 2);
        assert_eq!(j["rays"], 8);
        // bvh8 is the old name of bvh.
        assert_eq!(j["accel"], accel.trim_end_matches('8'));
        for k in [
            "build_s",
            "trace_s",
            "mrays_per_s",
            "threads",
            "nodes",
            "bytes_per_tri",
        ] {
            assert!(j.get(k).is_some(), "{k}");
        }
        let h = std::fs::read(&hits).unwrap();
        let rec = |i: usize| {
            let t = f32::from_le_bytes(h[8 * i..8 * i + 4].try_into().unwrap());
            let p = u32::from_le_bytes(h[8 * i + 4..8 * i + 8].try_into().unwrap());
            (t, p)
        };
        assert_eq!(rec(0), (0.5, 0), "{accel}");
        assert_eq!(rec(1), (1.0, 1), "{accel}");
        assert_eq!(rec(2), (f32::INFINITY, u32::MAX), "{accel}");
        assert_eq!(rec(3), (f32::INFINITY, u32::MAX), "{accel}");
        assert_eq!(rec(4), (1.0, 1), "{accel}");
        for i in 5..8 {
            assert_eq!(rec(i), (f32::INFINITY, u32::MAX), "{accel} ray {i}");
        }
        // One pass: no CPU share measured. Timed passes that got less CPU than asked are
        // timed again (here always: no process gets 5 CPU seconds per wall second per thread).
        assert!(j["cpu_util"].is_null(), "{accel}");
        assert_eq!(j["tries"], 1, "{accel}");
        let o = bin()
            .arg("trace")
            .arg(&mesh)
            .arg(&rays)
            .arg(&hits)
            .args([
                "--accel",
                accel,
                "--repeat",
                "2",
                "--min-util",
                "5",
                "--retries",
                "1",
            ])
            .output()
            .unwrap();
        assert!(o.status.success());
        let jr: serde_json::Value =
            serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
        assert_eq!(jr["tries"], 2, "{accel}");
        assert!(jr["kept_try"] == 1 || jr["kept_try"] == 2, "{accel}");
        assert!(jr["cpu_util"].as_f64().is_some_and(|u| u >= 0.0), "{accel}");
        // Unpinned threads give the same hits and say so.
        assert!(j["pinned"].is_boolean(), "{accel}");
        let first = h.clone();
        let o = bin()
            .arg("trace")
            .arg(&mesh)
            .arg(&rays)
            .arg(&hits)
            .args(["--accel", accel, "--no-pin"])
            .output()
            .unwrap();
        assert!(o.status.success());
        let j: serde_json::Value =
            serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
        assert_eq!(j["pinned"], false, "{accel}");
        assert_eq!(std::fs::read(&hits).unwrap(), first, "{accel}");
        let o = bin()
            .arg("trace")
            .arg(&mesh)
            .arg(&rays)
            .arg(&hits)
            .arg("--occlusion")
            .args(["--accel", accel])
            .output()
            .unwrap();
        assert!(o.status.success());
        let h = std::fs::read(&hits).unwrap();
        let t = |i: usize| f32::from_le_bytes(h[8 * i..8 * i + 4].try_into().unwrap());
        let inf = f32::INFINITY;
        assert_eq!(
            (0..8).map(t).collect::<Vec<_>>(),
            [0.0, 0.0, inf, inf, 0.0, inf, inf, inf],
            "{accel}"
        );
    }
    let hits = tmp("q.hits");
    // A truncated ray file is bad input.
    std::fs::write(&rays, &bytes[..31]).unwrap();
    let o = bin()
        .arg("trace")
        .arg(&mesh)
        .arg(&rays)
        .arg(&hits)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// The two structures behind `trace` write byte-identical hit files, on one thread and on
/// two, for closest hits and occlusion (random rays from around and inside the bunny).
#[test]
fn trace_bvh_and_kdtree_write_the_same_hits() {
    let mesh = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/bunny.obj");
    let mut rng = common::Rng(0x9e3779b97f4a7c15);
    let mut f = || rng.f();
    let mut bytes = Vec::new();
    for i in 0..20_000 {
        let c = [-0.017f32, 0.11, 0.0];
        let o: Vec<f32> = (0..3).map(|k| c[k] + (f() - 0.5) * 0.3).collect();
        let d: Vec<f32> = (0..3).map(|_| f() - 0.5).collect();
        let tmax = if i % 3 == 0 { 0.2 } else { f32::INFINITY };
        for v in [o[0], o[1], o[2], 0.0, d[0], d[1], d[2], tmax] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    let rays = tmp("bunny-mix.rays");
    std::fs::write(&rays, &bytes).unwrap();
    for occlusion in [false, true] {
        let mut outputs = Vec::new();
        for accel in ["bvh", "kdtree"] {
            for threads in ["1", "2"] {
                let hits = tmp(&format!("bunny-{accel}-{threads}-{occlusion}.hits"));
                let mut cmd = bin();
                cmd.arg("trace").arg(mesh).arg(&rays).arg(&hits);
                cmd.args(["--accel", accel, "--threads", threads]);
                if occlusion {
                    cmd.arg("--occlusion");
                }
                let o = cmd.output().unwrap();
                assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
                outputs.push(std::fs::read(&hits).unwrap());
            }
        }
        let hit_count = outputs[0]
            .chunks_exact(8)
            .filter(|r| f32::from_le_bytes(r[..4].try_into().unwrap()).is_finite())
            .count();
        assert!(hit_count > 1000, "only {hit_count} hits");
        for o in &outputs[1..] {
            assert!(o == &outputs[0], "occlusion {occlusion}: hit files differ");
        }
    }
}

#[test]
fn cli_exits_2_on_hostile_files() {
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("trunc.ray", b"<TurboRAY><Materials>".to_vec()),
        ("utf8.ray", b"<TurboRAY>\xff\xfe</TurboRAY>".to_vec()),
        (
            "nan.ray",
            br#"<TurboRAY><Materials/><Scene/><Render width="nan" height="4"/></TurboRAY>"#
                .to_vec(),
        ),
        (
            "big.ray",
            br#"<TurboRAY><Materials/><Scene/><Render width="100000" height="100000"/></TurboRAY>"#
                .to_vec(),
        ),
        ("empty.ray", Vec::new()),
    ];
    for (name, bytes) in cases {
        let p = tmp(name);
        std::fs::write(&p, &bytes).unwrap();
        let o = bin()
            .arg("render")
            .arg(&p)
            .arg("-o")
            .arg(tmp("hostile-x.png"))
            .output()
            .unwrap();
        assert_eq!(
            o.status.code(),
            Some(2),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with(&format!("error: {}:", p.display())),
            "{name}: {err}"
        );
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
}

#[test]
fn failures_that_are_not_bad_input_exit_1_with_their_cause() {
    // The studio without a terminal (stdin, stdout and stderr not a tty).
    let o = bin()
        .arg("studio")
        .arg(scene("sharp-shadows.ray"))
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: cannot set up the terminal: "),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    // An output that cannot be written.
    let o = bin()
        .arg("render")
        .arg(scene("sharp-shadows.ray"))
        .arg("-o")
        .arg("/nonexistent-dir/x.png")
        .arg("--quiet")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("cannot write /nonexistent-dir/x.png"));
}

#[test]
fn bad_input_to_the_studio_and_the_benchmarks_exits_2() {
    let o = bin().args(["studio", "/nonexistent.ray"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    // An output folder that cannot be made (under a file), said before the terminal is
    // taken; one that can be is made.
    let file = tmp("studio-out-file");
    std::fs::write(&file, "").unwrap();
    let studio = |out: &Path| {
        bin()
            .arg("studio")
            .arg(scene("sharp-shadows.ray"))
            .arg("--out-dir")
            .arg(out)
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap()
    };
    let o = studio(&file.join("renders"));
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--out-dir") && err.contains("cannot create it"),
        "{err}"
    );
    let made = tmp("studio-out-new").join("renders");
    let _ = std::fs::remove_dir_all(&made);
    assert_eq!(studio(&made).status.code(), Some(1), "no terminal");
    assert!(made.is_dir());
    let o = bin()
        .args(["bench", "scenes", "/nonexistent-dir"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let dir = tmp("bench-bad");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("b.ray"), "<TurboRAY>\n<Scene/>").unwrap();
    let o = bin().args(["bench", "scenes"]).arg(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("b.ray:"), "{err}");
}

/// soft-shadows.ray, small, with antialiasing, depth of field and a moving ball: every
/// pixel a Monte Carlo estimate of several effects.
fn stochastic_scene(name: &str) -> PathBuf {
    let text = std::fs::read_to_string(scene("soft-shadows.ray"))
        .unwrap()
        .replace(
            r#"<Render width="640" height="480" depth="3">"#,
            r#"<Render width="32" height="24" depth="3" aa="1">
    <DepthOfField distance="62" samples="2" fnumber="2"/>
    <MotionBlur samples="2"/>"#,
        )
        .replace(r#"samples="48""#, r#"samples="4""#)
        .replace(
            r#"<Sphere radius="2.85" material="red"> <Translate x="2" y="2.85" z="4"/> </Sphere>"#,
            r#"<Sphere radius="2.85" material="red"> <Motion><Key time="0"><Translate x="0" y="2.85" z="4"/></Key><Key time="1"><Translate x="4" y="2.85" z="4"/></Key></Motion> </Sphere>"#,
        );
    assert!(
        text.contains("<Motion>"),
        "the scene was edited as intended"
    );
    let p = tmp(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn render_to(scene: &Path, out: &Path, extra: &[&str]) -> Vec<u8> {
    let o = bin()
        .arg("render")
        .arg(scene)
        .arg("-o")
        .arg(out)
        .arg("--quiet")
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(out).unwrap()
}

#[test]
fn exr_holds_linear_unclamped_values_and_png_clamps_them() {
    // A background above 1 and an ambient-only sphere: every value is known exactly.
    let s = tmp("values.ray");
    std::fs::write(
        &s,
        r#"<TurboRAY><Materials><Material name="a"><Ambient r="0.3" g="0.7" b="1.5"/></Material></Materials>
  <Scene><Sphere radius="1" material="a"><Translate z="5"/></Sphere></Scene>
  <Render width="9" height="9"><Camera fov="40"/><Background r="2.5" g="0.25" b="0"/></Render></TurboRAY>"#,
    )
    .unwrap();
    render_to(&s, &tmp("values.exr"), &[]);
    render_to(&s, &tmp("values.png"), &[]);
    let exr = image::open(tmp("values.exr")).unwrap().to_rgb32f();
    let png = image::open(tmp("values.png")).unwrap().to_rgb8();
    assert_eq!(
        exr.get_pixel(0, 0).0,
        [2.5, 0.25, 0.0],
        "background, unclamped"
    );
    assert_eq!(exr.get_pixel(4, 4).0, [0.3, 0.7, 1.5], "sphere, linear");
    // 8-bit: clamp(c, 0, 1)·255 rounded, no transfer curve.
    assert_eq!(png.get_pixel(0, 0).0, [255, 64, 0]);
    assert_eq!(png.get_pixel(4, 4).0, [77, 179, 255]);
}

#[test]
fn the_seed_decides_the_noise_and_repeats_it_on_any_thread_count() {
    let s = stochastic_scene("seeded.ray");
    let a = render_to(&s, &tmp("seed-a.exr"), &["--seed", "7", "--threads", "1"]);
    let b = render_to(&s, &tmp("seed-b.exr"), &["--seed", "7", "--threads", "2"]);
    let c = render_to(&s, &tmp("seed-c.exr"), &["--seed", "8", "--threads", "2"]);
    assert!(a == b, "the same seed must give the same image");
    assert!(a != c, "another seed must give other noise");
    for threads in ["3", "7"] {
        let t = render_to(
            &s,
            &tmp(&format!("seed-{threads}.exr")),
            &["--seed", "7", "--threads", threads],
        );
        assert!(t == a, "{threads} threads give another image");
        let png1 = render_to(&s, &tmp("seed-1.png"), &["--seed", "7", "--threads", "1"]);
        let pngt = render_to(
            &s,
            &tmp(&format!("seed-{threads}.png")),
            &["--seed", "7", "--threads", threads],
        );
        assert!(png1 == pngt, "{threads} threads give another PNG");
    }
}

#[test]
fn throughput_counts_only_the_rays_that_reached_geometry() {
    let text = std::fs::read_to_string(scene("soft-shadows.ray"))
        .unwrap()
        .replace(
            r#"<Render width="640" height="480" depth="3">"#,
            r#"<Render width="40" height="30" depth="3">"#,
        );
    let s = tmp("throughput.ray");
    std::fs::write(&s, text).unwrap();
    let base = render_to(&s, &tmp("throughput.exr"), &[]);
    let mut answered = vec![];
    for accel in ["bvh", "kdtree", "none"] {
        let stats = tmp(&format!("throughput-{accel}.json"));
        let img = render_to(
            &s,
            &tmp(&format!("throughput-{accel}.exr")),
            &["--accel", accel, "--stats", stats.to_str().unwrap()],
        );
        assert!(img == base, "{accel} gives another image");
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        // Throughput counts what reached geometry: all rays but the shadow rays answered
        // without a test, by a light's clear cells (every structure has them) or an empty
        // occluder list (gathered from a structure: none has none).
        let rays = &j["rays"];
        let (total, listed) = (
            rays["total"].as_u64().unwrap(),
            rays["shadow_answered_by_lists"].as_u64().unwrap(),
        );
        assert_eq!(
            rays["reached_geometry"].as_u64().unwrap(),
            total - listed,
            "{accel}"
        );
        answered.push(listed);
        assert!(
            rays["light_samples_facing_away"].as_u64().unwrap() > 0,
            "{accel}"
        );
        let mrays = j["mrays_per_s"].as_f64().unwrap();
        let expect = (total - listed) as f64 / j["render_s"].as_f64().unwrap() / 1e6;
        assert!((mrays - expect).abs() <= 1e-6 * expect, "{mrays} {expect}");
    }
    assert!(
        answered[0] >= answered[2] && answered[1] >= answered[2] && answered[2] > 0,
        "answered without a test (bvh, kdtree, none): {answered:?}"
    );
}

#[test]
fn accel_on_the_command_line_overrides_the_file_and_changes_no_pixel() {
    let s = stochastic_scene("accel.ray");
    let base = render_to(&s, &tmp("accel-file.exr"), &[]);
    for accel in ["bvh", "kdtree", "none"] {
        let stats = tmp(&format!("accel-{accel}.json"));
        let img = render_to(
            &s,
            &tmp(&format!("accel-{accel}.exr")),
            &["--accel", accel, "--stats", stats.to_str().unwrap()],
        );
        assert!(img == base, "{accel} gives another image");
        let j: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(j["accel"]["kind"], accel);
    }
    let o = bin()
        .args(["render", "x.ray", "-o", "x.png", "--accel", "octree"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

/// `render` of a bundled scene with `args`, quiet, to `out` in the temporary folder; its
/// stats JSON (written to `json`).
fn render_stats(scene_name: &str, out: &str, json: &Path, args: &[&str]) -> serde_json::Value {
    let o = bin()
        .arg("render")
        .arg(scene(scene_name))
        .arg("-o")
        .arg(tmp(out))
        .arg("--quiet")
        .arg("--stats")
        .arg(json)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

#[test]
fn set_size_and_samples_override_the_file() {
    let stats = |args: &[&str], scene_name: &str| -> serde_json::Value {
        let json = tmp(&format!(
            "ov-{}.json",
            args.join("_").replace(['/', '='], "-")
        ));
        render_stats(scene_name, "ov.png", &json, args)
    };
    let spp = |j: &serde_json::Value| {
        j["rays"]["primary"].as_f64().unwrap()
            / (j["width"].as_f64().unwrap() * j["height"].as_f64().unwrap())
    };
    // --set: antialiasing on, 16 camera rays a pixel; --size keeps the aspect from one side.
    let j = stats(&["--set", "aa=1", "--size", "64x"], "sharp-shadows.ray");
    assert_eq!(
        (j["width"].as_u64(), j["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert_eq!(spp(&j), 16.0);
    // --samples: the 5D count; nested, the lens count scaled with the 4x4 grid kept.
    assert_eq!(
        spp(&stats(
            &["--samples", "8", "--size", "16x"],
            "motion-5d.ray"
        )),
        8.0
    );
    assert_eq!(
        spp(&stats(
            &["--samples", "64", "--size", "16x"],
            "dof-front.ray"
        )),
        64.0
    );
    // Overrides are checked as the file is, and named when refused.
    let refused = |args: &[&str], what: &str| {
        let o = bin()
            .arg("render")
            .arg(scene("sharp-shadows.ray"))
            .arg("-o")
            .arg(tmp("ov-bad.png"))
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(what), "{err}");
    };
    refused(
        &["--set", "aa=7"],
        "--set aa=7: `aa` of <Render> must be 0 or 1",
    );
    refused(&["--set", "aaa=1"], "nearest: `aa`");
    refused(&["--set", "DepthOfField.samples=4"], "no <DepthOfField>");
    refused(&["--set", "width"], "ATTR=VALUE");
    refused(&["--size", "0x10"], "width");
    refused(&["--samples", "4"], "exactly 1");
}

#[test]
fn target_error_adds_passes_until_the_estimate_is_reached() {
    let run = |extra: &[&str]| -> serde_json::Value {
        let json = tmp(&format!("te-{}.json", extra.len()));
        render_stats(
            "soft-shadows.ray",
            "te.png",
            &json,
            &[&["--size", "48x"], extra].concat(),
        )
    };
    let j = run(&["--target-error", "0.0005", "--min-passes", "2"]);
    let errors: Vec<f64> = j["error_by_pass"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_f64().unwrap())
        .collect();
    let last = *errors.last().unwrap();
    assert!(last <= 0.0005 && j["error_estimate"].as_f64() == Some(last));
    if errors.len() > 1 {
        assert!(errors[errors.len() - 2] > 0.0005, "{errors:?}");
    }
    assert_eq!(j["passes"].as_u64().unwrap() as usize, errors.len() + 1);
    // Adaptive: at least the minimum passes' samples everywhere.
    let a = run(&[
        "--target-error",
        "0.0002",
        "--adaptive",
        "--min-passes",
        "3",
    ]);
    assert!(a["samples_per_pixel"]["min"].as_u64().unwrap() >= 3);
    // Refused combinations.
    let o = bin()
        .arg("render")
        .arg(scene("soft-shadows.ray"))
        .args(["-o"])
        .arg(tmp("te.exr"))
        .args(["--target-error", "0.01", "--shard", "0/2"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}
