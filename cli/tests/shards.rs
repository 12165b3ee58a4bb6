//! Renders split into shards and merged: bit-identical to the whole render however split;
//! missing shards named; partials of something else refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_turboray"))
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("turboray-shards-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small scene with every effect: antialiasing, soft shadows with prediction, glossy
/// reflection, translucency, depth of field, motion blur with the motion mask.
fn every_effect(dir: &Path, seed: u64) -> PathBuf {
    let text = format!(
        r#"<TurboRAY>
  <Materials>
    <Material name="floor"><Ambient r="0.1" g="0.1" b="0.1"/><Diffuse r="0.5" g="0.6" b="0.5"/>
      <Reflection r="0.3" g="0.3" b="0.3" samples="3" dispersion="0.3"/></Material>
    <Material name="glass"><Diffuse r="0.1" g="0.1" b="0.1"/><Specular r="0.6" g="0.6" b="0.6" exponent="40"/>
      <Refraction r="0.7" g="0.7" b="0.7" index="1.5" samples="3" dispersion="0.2"/></Material>
    <Material name="red"><Ambient r="0.1" g="0" b="0"/><Diffuse r="0.8" g="0.1" b="0.1"/></Material>
  </Materials>
  <Scene>
    <Triangle material="floor"><Vertex x="-50" y="0" z="-50"/><Vertex x="-50" y="0" z="50"/><Vertex x="50" y="0" z="50"/></Triangle>
    <Triangle material="floor"><Vertex x="-50" y="0" z="-50"/><Vertex x="50" y="0" z="50"/><Vertex x="50" y="0" z="-50"/></Triangle>
    <Sphere radius="4" material="glass"><Translate x="-5" y="4" z="0"/></Sphere>
    <Sphere radius="3" material="red">
      <Motion><Key time="0"><Translate x="4" y="3" z="-2"/></Key><Key time="1"><Translate x="10" y="3" z="2"/></Key></Motion>
    </Sphere>
    <SphereLight radius="3" samples="6"><Color r="0.9" g="0.9" b="0.9"/><Translate x="0" y="30" z="-10"/></SphereLight>
  </Scene>
  <Render width="37" height="29" aa="1" depth="3" seed="{seed}">
    <Camera fov="50"><Position x="0" y="14" z="-30"/><LookAt x="0" y="3" z="0"/></Camera>
    <DepthOfField distance="30" samples="3" fnumber="4"/>
    <MotionBlur samples="3" open="0" close="1" fast="1"/>
    <SoftShadows prediction="0.5"/>
  </Render>
</TurboRAY>"#
    );
    let p = dir.join(format!("scene-{seed}.ray"));
    std::fs::write(&p, text).unwrap();
    p
}

fn run(c: &mut Command) -> Output {
    let o = c.output().unwrap();
    assert!(
        o.status.success(),
        "{:?}: {}",
        c,
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// The linear float pixels of an EXR.
fn floats(p: &Path) -> Vec<f32> {
    image::open(p).unwrap().to_rgb32f().into_raw()
}

fn shard(scene: &Path, i: u32, n: u32, by: &str, out: &Path) {
    run(bin()
        .arg("render")
        .arg(scene)
        .args([
            "--shard",
            &format!("{i}/{n}"),
            "--shard-by",
            by,
            "--quiet",
            "-o",
        ])
        .arg(out));
}

fn merge(parts: &[PathBuf], out: &Path) -> Output {
    bin()
        .arg("merge")
        .args(parts)
        .arg("-o")
        .arg(out)
        .output()
        .unwrap()
}

/// What `merge --stats` says of a merge: samples per pixel and the error estimate.
fn merged_stats(parts: &[PathBuf], d: &Path) -> serde_json::Value {
    let stats = d.join("stats.json");
    run(bin()
        .arg("merge")
        .args(parts)
        .arg("-o")
        .arg(d.join("stats.png"))
        .arg("--stats")
        .arg(&stats));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    serde_json::json!([j["samples_per_pixel"], j["error_estimate"]])
}

#[test]
fn every_split_merges_to_the_whole_render_bit_for_bit() {
    let d = dir("split");
    let scene = every_effect(&d, 3);
    let whole_exr = d.join("whole.exr");
    let whole_png = d.join("whole.png");
    run(bin()
        .arg("render")
        .arg(&scene)
        .arg("--quiet")
        .arg("-o")
        .arg(&whole_exr));
    run(bin()
        .arg("render")
        .arg(&scene)
        .arg("--quiet")
        .arg("-o")
        .arg(&whole_png));
    let whole = floats(&whole_exr);
    let mut one: Option<serde_json::Value> = None;
    for by in ["samples", "tiles"] {
        for n in [1u32, 2, 3, 7] {
            let parts: Vec<PathBuf> = (0..n)
                .map(|i| d.join(format!("{by}-{n}-{i}.exr")))
                .collect();
            for (i, p) in parts.iter().enumerate() {
                shard(&scene, i as u32, n, by, p);
            }
            // In any order.
            let mut shuffled = parts.clone();
            shuffled.reverse();
            let exr = d.join(format!("merged-{by}-{n}.exr"));
            let png = d.join(format!("merged-{by}-{n}.png"));
            assert!(merge(&shuffled, &exr).status.success());
            assert!(merge(&parts, &png).status.success());
            assert!(floats(&exr) == whole, "{by} {n}: the merged floats differ");
            assert_eq!(
                std::fs::read(&png).unwrap(),
                std::fs::read(&whole_png).unwrap(),
                "{by} {n}: the merged PNG differs"
            );
            // The same samples, not just the same means: counts and variance too.
            let st = merged_stats(&parts, &d);
            match &one {
                None => one = Some(st),
                Some(o) => assert_eq!(&st, o, "{by} {n}: other samples"),
            }
        }
    }
}

#[test]
fn a_missing_shard_is_named_and_the_rest_merge() {
    let d = dir("missing");
    let scene = every_effect(&d, 3);
    let parts: Vec<PathBuf> = (0..3).map(|i| d.join(format!("p{i}.exr"))).collect();
    for i in [0u32, 2] {
        shard(&scene, i, 3, "samples", &parts[i as usize]);
    }
    let out = d.join("m.png");
    let stats = d.join("m.json");
    let o = bin()
        .arg("merge")
        .arg(&parts[0])
        .arg(&parts[2])
        .arg("-o")
        .arg(&out)
        .arg("--stats")
        .arg(&stats)
        .output()
        .unwrap();
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("2 of 3") && err.contains("[1]"), "{err}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(j["shards"]["missing"], serde_json::json!([1]));
    assert!(j["samples_per_pixel"]["min"].as_u64().unwrap() > 0);
}

#[test]
fn partials_of_something_else_are_refused() {
    let d = dir("refused");
    let scene = every_effect(&d, 3);
    let a = d.join("a.exr");
    shard(&scene, 0, 2, "samples", &a);
    let refused = |other: &Path, what: &str| {
        let o = merge(&[a.clone(), other.to_path_buf()], &d.join("x.png"));
        assert_eq!(o.status.code(), Some(2), "{what}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(what), "{err}");
    };
    // Another seed of the same file.
    let b = d.join("b.exr");
    run(bin()
        .arg("render")
        .arg(&scene)
        .args(["--shard", "1/2", "--seed", "9", "--quiet", "-o"])
        .arg(&b));
    refused(&b, "another seed");
    // Another scene.
    let other = every_effect(&d, 4);
    let c = d.join("c.exr");
    shard(&other, 1, 2, "samples", &c);
    refused(&c, "another scene");
    // Another split.
    let e = d.join("e.exr");
    shard(&scene, 1, 3, "samples", &e);
    refused(&e, "another split");
    // The same shard twice.
    refused(&a, "twice");
    // Damaged files, and files that are not partials.
    let bytes = std::fs::read(&a).unwrap();
    let t = d.join("truncated.exr");
    std::fs::write(&t, &bytes[..bytes.len() / 3]).unwrap();
    refused(&t, "truncated.exr");
    let mut corrupt = bytes.clone();
    for b in corrupt.iter_mut().skip(400).step_by(7) {
        *b ^= 0x5a;
    }
    let c2 = d.join("corrupt.exr");
    std::fs::write(&c2, &corrupt).unwrap();
    let o = merge(&[a.clone(), c2.clone()], &d.join("x.png"));
    assert!(
        o.status.code() == Some(2) || o.status.success(),
        "no panic: {o:?}"
    );
    let plain = d.join("plain.exr");
    run(bin()
        .arg("render")
        .arg(&scene)
        .arg("--quiet")
        .arg("-o")
        .arg(&plain));
    refused(&plain, "not a turboray partial");
    // A shard must write a partial.
    let o = bin()
        .arg("render")
        .arg(&scene)
        .args(["--shard", "0/2", "-o"])
        .arg(d.join("p.png"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn shards_come_from_slurm_and_kubernetes_variables() {
    let d = dir("env");
    let scene = every_effect(&d, 3);
    // An array from 5 to 7: task 6 is shard 1 of 3.
    run(bin()
        .arg("render")
        .arg(&scene)
        .args(["--shard", "slurm", "--quiet", "-o"])
        .arg(d.join("s-{shard}.exr"))
        .env("SLURM_ARRAY_TASK_ID", "6")
        .env("SLURM_ARRAY_TASK_MIN", "5")
        .env("SLURM_ARRAY_TASK_COUNT", "3"));
    assert!(d.join("s-1.exr").exists());
    run(bin()
        .arg("render")
        .arg(&scene)
        .args(["--shard", "k8s/3", "--quiet", "-o"])
        .arg(d.join("k-{shard}.exr"))
        .env("JOB_COMPLETION_INDEX", "2"));
    assert!(d.join("k-2.exr").exists());
    let o = bin()
        .arg("render")
        .arg(&scene)
        .args(["--shard", "slurm", "-o"])
        .arg(d.join("x.exr"))
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn frames_move_the_shutter() {
    let d = dir("frames");
    let scene = every_effect(&d, 3);
    run(bin()
        .arg("render")
        .arg(&scene)
        .args(["--frames", "0..2", "--fps", "2", "--quiet", "-o"])
        .arg(d.join("f-{frame}.png")));
    let f: Vec<Vec<u8>> = (0..3)
        .map(|k| std::fs::read(d.join(format!("f-{k:04}.png"))).unwrap())
        .collect();
    // The ball moves: the frames differ; frame 0 is the file's own shutter.
    assert_ne!(f[0], f[1]);
    let whole = d.join("w.png");
    run(bin()
        .arg("render")
        .arg(&scene)
        .arg("--quiet")
        .arg("-o")
        .arg(&whole));
    assert_eq!(std::fs::read(&whole).unwrap(), f[0]);
}
